#!/usr/bin/env bash
# run_case.sh TOONKIT CASE_DIR OUT_DIR -- RENDER_ARGS...
# Renders with toonkit and diffs against CASE_DIR/ref.png (thresholds: golden/thresholds.json).
# With TOONKIT_UPDATE_GOLDEN=1 it writes the new image over the reference instead: look at it
# before committing.
set -eu
toonkit=$1 case_dir=$2 out_dir=$3
shift 3
[[ $1 == -- ]] && shift
mkdir -p "$out_dir"
"$toonkit" render "$@" -o "$out_dir/new.png"
if [[ ${TOONKIT_UPDATE_GOLDEN:-0} == 1 ]]; then
  mkdir -p "$case_dir"
  cp "$out_dir/new.png" "$case_dir/ref.png"
  echo "updated $case_dir/ref.png"
  exit 0
fi
exec "$toonkit" diff "$case_dir/ref.png" "$out_dir/new.png" --report "$out_dir/report" \
  --thresholds "$(dirname "$0")/thresholds.json"
