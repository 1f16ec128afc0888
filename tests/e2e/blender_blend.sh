#!/usr/bin/env bash
# blender_blend.sh TOONKIT OUT_DIR CHECK_PY -- SCENE_ARGS: exports the scene, saves a .blend, then opens
# it in Blender and checks (CHECK_PY) that the HBToon group is there and that changing one of
# its inputs changes the render.
set -eu
command -v blender >/dev/null || { echo "SKIPPED: blender is not installed"; exit 77; }
toonkit=$1 out=$2 check=$3
shift 3
[[ $1 == -- ]] && shift
mkdir -p "$out"
"$toonkit" export blender "$@" --width 96 --height 72 -o "$out/scene.py"
blender -b --factory-startup --python-exit-code 1 -P "$out/scene.py" -- --save "$out/scene.blend" > "$out/save.log" 2>&1 \
  || { tail -20 "$out/save.log"; exit 1; }
# The .blend alone: textures written beside the script must have been packed into it.
rm -f "$out"/scene_tex*
blender -b --factory-startup --python-exit-code 1 "$out/scene.blend" -P "$check" -- "$out" > "$out/check.log" 2>&1 \
  || { tail -30 "$out/check.log"; exit 1; }
grep "check_blend:" "$out/check.log"
