#!/usr/bin/env bash
# convert.sh TOONKIT BATCH_DIR OUT_DIR [SEED_DIR]
# The batch holds 8 good materials (one library of two, two names that clash once
# sanitised, one out-of-range value) and 2 bad ones. Checks the summary, the exit status with
# and without --keep-going, the JSON files, that the POV-Ray include parses and that the
# Blender library holds every material. With SEED_DIR (the original Unity project's
# materials, when present): 27 converted and Wavy.mat refused.
set -u
toonkit=$1 batch=$2 out=$3 seed=${4:-}
fails=0 passes=0
check() { if eval "$2"; then passes=$((passes + 1)); else echo "FAILED: $1"; fails=$((fails + 1)); fi; }
rm -rf "$out"
mkdir -p "$(dirname "$out")"
"$toonkit" convert "$batch" -o "$out/a" > "$out.a.txt" 2> "$out.a.err"; status=$?
cat "$out.a.txt"
check "exit 1 when something is refused" "[[ $status == 1 ]]"
check "summary counts" "grep -q 'converted 8 materials, 1 warning, refused 2' '$out.a.txt'"
check "refusals name their files" "grep -q 'refused: .*nan.mat' '$out.a.txt' && grep -q 'refused: .*other_shader.mat' '$out.a.txt'"
clash=$(sed -n "s/^  renamed: .* is '\\(Flat_Toon_[0-9a-f]\\{8\\}\\)'.*/\\1/p" "$out.a.txt")
check "clash made unique with a short hash and reported (got '$clash')" "[[ -n '$clash' && -f '$out/a/json/$clash.json' ]]"
check "8 JSON files" "[[ \$(ls '$out/a/json' | wc -l) == 8 ]]"
check "no temporary files left" "! ls -a '$out/a' '$out/a/json' | grep -q '^.tmp-'"
"$toonkit" convert "$batch" -o "$out/b" --keep-going --to json > /dev/null 2>&1
check "--keep-going exits 0" "[[ $? == 0 ]]"
check "--to json writes JSON only" "[[ -d '$out/b/json' && ! -e '$out/b/hbtoon_library.py' ]]"
"$toonkit" convert "$batch/nan.mat" -o "$out/c" > /dev/null 2>&1
check "nothing written when all are refused" "[[ ! -e '$out/c' ]]"
if command -v povray >/dev/null; then
  cat > "$out/a/scene.pov" <<'POV'
#version 3.6;
global_settings { ambient_light 1 }
#declare HBToon_LightDir = <0.45, 0.8, 0.35>;
#include "hbtoon_materials.inc"
camera { location <0, 1, -4> look_at <0, 1, 0> }
light_source { HBToon_LightDir * 1000 color rgb 1 parallel point_at 0 }
sphere { <0, 1, 0>, 1 texture { HBToon_Mat_ToonFull } }
POV
  (cd "$out/a" && povray +Iscene.pov +Oscene.png +W40 +H30 -D -GS -GR > pov.log 2>&1)
  check "POV-Ray parses the include" "[[ -s '$out/a/scene.png' ]]"
else
  echo "skipped the POV-Ray check: povray is not installed"
fi
count_py="import bpy; print('count:', sum(1 for m in bpy.data.materials if m.node_tree and any(n.type == 'GROUP' and n.node_tree and n.node_tree.name == 'HBToon' for n in m.node_tree.nodes)))"
if command -v blender >/dev/null; then
  blender -b --factory-startup --python-exit-code 1 -P "$out/a/hbtoon_library.py" -- --save "$out/a/lib.blend" > "$out/a/blender.log" 2>&1
  n=$(blender -b --factory-startup "$out/a/lib.blend" --python-expr "$count_py" 2>/dev/null | sed -n 's/^count: //p')
  check "the Blender library holds 8 HBToon materials (got '$n')" "[[ '$n' == 8 ]]"
else
  echo "skipped the Blender check: blender is not installed"
fi
if [[ -n $seed && -d $seed ]]; then
  "$toonkit" convert "$seed" -o "$out/seed" > "$out.seed.txt" 2>/dev/null
  check "seed corpus: 27 converted, Wavy.mat refused" "grep -q 'converted 27 materials, .* refused 1' '$out.seed.txt' && grep -q 'refused: .*Wavy.mat' '$out.seed.txt'"
  if command -v blender >/dev/null; then
    blender -b --factory-startup --python-exit-code 1 -P "$out/seed/hbtoon_library.py" -- --save "$out/seed/lib.blend" > /dev/null 2>&1
    n=$(blender -b --factory-startup "$out/seed/lib.blend" --python-expr "$count_py" 2>/dev/null | sed -n 's/^count: //p')
    check "seed library holds 27 materials (got '$n')" "[[ '$n' == 27 ]]"
  fi
else
  echo "no seed corpus here; skipped that part"
fi
echo "$passes passed, $fails failed"
((fails == 0))
