#!/usr/bin/env bash
# validate.sh TOONKIT OUT_DIR -- SCENE_ARGS...
# 1. toonkit validate on the scene passes and writes a complete report: report.json naming all
#    three renderers, index.html whose images all exist.
# 2. A Blender that crashes, and one that hangs, count as failures that the report explains,
#    while POV-Ray's result is kept.
set -u
toonkit=$1 out=$2
shift 2
[[ $1 == -- ]] && shift
for p in blender povray; do
  command -v $p >/dev/null || { echo "SKIPPED: $p is not installed"; exit 77; }
done
fails=0 passes=0
check() { if eval "$2"; then passes=$((passes + 1)); else echo "FAILED: $1"; fails=$((fails + 1)); fi; }
rm -rf "$out"
mkdir -p "$(dirname "$out")"
"$toonkit" validate "$@" --report "$out/ok" > "$out.ok.txt" 2> "$out.ok.err"; status=$?
cat "$out.ok.txt" "$out.ok.err"
check "validate exits 0" "[[ $status == 0 ]]"
for r in toonkit blender pov; do
  check "report.json names $r" "grep -q '\"name\": \"$r\"' '$out/ok/report.json'"
done
check "progress lines with elapsed time" "grep -q '^toonkit validate: \[[0-9.]* s\] blender: PASS' '$out.ok.err'"
missing=0
for img in $(grep -o 'src="[^"]*"' "$out/ok/index.html" | sed 's/src="//;s/"$//' | sort -u); do
  [[ -s "$out/ok/$img" ]] || { echo "missing image $img"; missing=1; }
done
check "every image index.html shows exists" "[[ $missing == 0 ]]"
check "reproduce commands in the report" "grep -q 'povray +Iscene.pov' '$out/ok/index.html'"

fake=$out/fakebin
mkdir -p "$fake"
printf '#!/bin/sh\necho "Fake Blender: segmentation fault in render" >&2\nkill -SEGV $$\n' > "$fake/blender"
chmod +x "$fake/blender"
PATH="$fake:$PATH" "$toonkit" validate "$@" --report "$out/crash" > "$out.crash.txt" 2>&1; status=$?
check "a crashing Blender fails validate" "[[ $status == 1 ]]"
check "the report says Blender crashed and shows its log" "grep -q 'blender crashed' '$out/crash/report.json' && grep -q 'Fake Blender: segmentation fault' '$out/crash/report.json'"
check "POV-Ray's result is kept" "grep -q 'toonkit vs pov: PASS' '$out.crash.txt'"
printf '#!/bin/sh\necho "Fake Blender: thinking forever"\nsleep 600\n' > "$fake/blender"
PATH="$fake:$PATH" "$toonkit" validate "$@" --renderers toonkit,blender --timeout 2 --report "$out/hang" > "$out.hang.txt" 2>&1; status=$?
check "a hanging Blender is stopped and fails validate" "[[ $status == 1 ]] && grep -q 'did not finish within' '$out/hang/report.json'"
check "no Blender left running" "! pgrep -f 'Fake Blender: thinking' >/dev/null"
echo "$passes passed, $fails failed"
((fails == 0))
