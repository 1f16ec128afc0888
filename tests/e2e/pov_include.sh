#!/usr/bin/env bash
# pov_include.sh HBTOON_INC SCENE OUT_DIR: renders a hand-written scene that includes
# hbtoon.inc, and checks that it parses and that the HBToon look is there: a lit ball colour
# and its shadowed ambient colour both appear.
set -eu
command -v povray >/dev/null || { echo "SKIPPED: povray is not installed"; exit 77; }
inc=$1 scene=$2 out=$3
mkdir -p "$out"
cp "$inc" "$scene" "$out/"
cd "$out"
povray "+I$(basename "$scene")" +Oout.png +W160 +H120 -D -A -GS -GR 2> povray.log || { tail -20 povray.log; exit 1; }
grep -q "Parse Error" povray.log && { tail -20 povray.log; exit 1; }
# The lit ball is _Color (1, 0.74, 0.46) + ambient (0.35, 0.13, 0.22), clamped: (255, 222, 173).
oiiotool --dumpdata out.png > pixels.txt
grep -c ": 255 222 173 " pixels.txt > lit.txt || true
grep -c ": 89 33 56 " pixels.txt > dark.txt || true
echo "lit pixels: $(cat lit.txt), shadowed pixels: $(cat dark.txt)"
[[ $(cat lit.txt) -gt 100 && $(cat dark.txt) -gt 10 ]]
