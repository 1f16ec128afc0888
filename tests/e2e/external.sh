#!/usr/bin/env bash
# external.sh RENDERER TOONKIT OUT_DIR THRESHOLDS -- SCENE_ARGS...
# Renders the scene with toonkit, exports it to RENDERER (pov or blender) and renders it
# there, then holds the pair to THRESHOLDS with toonkit diff. Without the renderer installed
# the test is skipped (exit 77) with a message that says so.
set -u
renderer=$1 toonkit=$2 out=$3 thresholds=$4
shift 4
[[ $1 == -- ]] && shift
program=$renderer
[[ $renderer == pov ]] && program=povray
if ! command -v "$program" >/dev/null; then
  echo "SKIPPED: $program is not installed (tools/install-deps.sh installs it)"
  exit 77
fi
mkdir -p "$out"
ext=py
[[ $renderer == pov ]] && ext=pov
set -e
"$toonkit" render "$@" -o "$out/toonkit.png"
"$toonkit" export "$renderer" "$@" -o "$out/scene.$ext" --render "$out/$renderer.png"
exec "$toonkit" diff "$out/toonkit.png" "$out/$renderer.png" --report "$out/report" --thresholds "$thresholds"
