#!/usr/bin/env bash
# pov_exact_highlight.sh TOONKIT HBTOON_INC THRESHOLDS OUT_DIR: hbtoon.inc's per-point
# highlight (HBToon_TextureAt) on a sphere primitive from close matches the model evaluated
# analytically (pov_exact_highlight.py); one half vector for the sphere, as before issue #17,
# must not (the case is sensitive to what it tests).
set -u
command -v povray >/dev/null || { echo "SKIPPED: povray is not installed"; exit 77; }
toonkit=$1 inc=$2 thresholds=$3 out=$4
here=$(cd "$(dirname "$0")" && pwd)
fails=0
for mode in exact half; do
  mkdir -p "$out/$mode"
  cp "$inc" "$out/$mode/"
  python3 "$here/pov_exact_highlight.py" "$out/$mode" $mode || exit 1
  (cd "$out/$mode" && povray +Iscene.pov +Opov.png +W320 +H320 -D -A 2> povray.log) || { tail -20 "$out/$mode/povray.log"; exit 1; }
  "$toonkit" diff "$out/$mode/ref.png" "$out/$mode/pov.png" --report "$out/$mode/report" --thresholds "$thresholds" \
    > "$out/$mode/diff.txt"
  status=$?
  cat "$out/$mode/diff.txt"
  verdict=$(tail -1 "$out/$mode/diff.txt")
  if [[ $mode == exact && $verdict != PASS ]]; then echo "FAILED: the per-point highlight is not PASS"; fails=1; fi
  if [[ $mode == half && $verdict != FAILURE ]]; then echo "FAILED: one half vector passes, the case tests nothing"; fails=1; fi
done
exit $fails
