#!/usr/bin/env bash
# validate_pass.sh TOONKIT OUT_DIR -- SCENE_ARGS...
# toonkit validate on the scene with all three renderers exits 0 and says PASS for Blender and
# POV-Ray. Without the renderers installed the test is skipped (exit 77).
set -u
toonkit=$1 out=$2
shift 2
[[ $1 == -- ]] && shift
for p in blender povray; do
  command -v $p >/dev/null || { echo "SKIPPED: $p is not installed"; exit 77; }
done
rm -rf "$out"
mkdir -p "$out"
"$toonkit" validate "$@" --report "$out" 2>&1 | tee "$out/validate.txt"
status=${PIPESTATUS[0]}
fails=0
for r in blender pov; do
  grep -q "toonkit vs $r: PASS" "$out/validate.txt" || { echo "FAILED: toonkit vs $r is not PASS"; fails=1; }
done
[[ $status == 0 ]] || { echo "FAILED: validate exited $status"; fails=1; }
exit $fails
