#!/usr/bin/env bash
# expect.sh EXIT REGEX OUTPUT -- COMMAND...
# Runs COMMAND and checks that it exits with EXIT, that its stderr (one line is enough)
# matches REGEX, and that OUTPUT (a path, or "-" for none) was not created or changed.
set -u
want_exit=$1 regex=$2 output=$3
shift 3
[[ $1 == -- ]] && shift
before=""
if [[ $output != - && -e $output ]]; then before=$(sha256sum "$output"); fi
err=$("$@" 2>&1 >/dev/null)
got=$?
status=0
if [[ $got != "$want_exit" ]]; then echo "exit $got, expected $want_exit"; status=1; fi
if ! grep -Eq -- "$regex" <<<"$err"; then echo "stderr does not match /$regex/"; status=1; fi
if [[ $output != - ]]; then
  if [[ -n $before ]]; then
    [[ $(sha256sum "$output") == "$before" ]] || { echo "$output was changed"; status=1; }
  elif [[ -e $output ]]; then
    echo "$output was written"; status=1
  fi
  if ls "$(dirname "$output")"/.tmp-* >/dev/null 2>&1; then echo "a temporary file was left behind"; status=1; fi
fi
if ((got > 2)); then echo "exit status $got is not 1 or 2 (a crash?)"; status=1; fi
echo "--- stderr:"; echo "$err"
exit $status
