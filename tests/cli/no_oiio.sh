#!/usr/bin/env bash
# no_oiio.sh -- COMMAND...
# Runs COMMAND (a toonkit command that reads and writes only PNGs) and checks that it succeeds
# without loading OpenImageIO or toonkit's module for it (issue 18: start-up cost).
set -u
[[ $1 == -- ]] && shift
loaded=$(LD_DEBUG=files "$@" 2>&1 >/dev/null)
got=$?
status=0
if [[ $got != 0 ]]; then echo "exit $got, expected 0"; status=1; fi
if ! grep -q 'file=libstdc++' <<<"$loaded"; then echo "LD_DEBUG printed no libraries"; status=1; fi
if grep -E 'file=[^ ]*(OpenImageIO|toonkit_oiio)' <<<"$loaded"; then
  echo "OpenImageIO was loaded"
  status=1
fi
exit $status
