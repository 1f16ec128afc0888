#!/usr/bin/env bash
# check-format.sh [--fix]: every C++ file the repository tracks (src/, tests/, bench/, tools/,
# fuzz/) is formatted as .clang-format says. Without --fix it changes nothing and exits 1,
# naming the files, when one is not; with --fix it formats them in place.
# CTest runs it as the test "format" when configured with -DTOONKIT_CHECK_FORMAT=ON.
set -euo pipefail
cd "$(dirname "$0")/.."
clang_format=${CLANG_FORMAT:-clang-format}
command -v "$clang_format" >/dev/null || { echo "check-format.sh: $clang_format is not installed (Debian package clang-format)"; exit 77; }
mapfile -t files < <(git ls-files -- '*.cpp' '*.h' '*.hpp' '*.inl' | grep -v '^tests/data/')
if [[ ${1:-} == --fix ]]; then
  "$clang_format" -i -- "${files[@]}"
  echo "check-format.sh: formatted ${#files[@]} files"
  exit 0
fi
bad=()
for f in "${files[@]}"; do
  "$clang_format" --dry-run -Werror -- "$f" >/dev/null 2>&1 || bad+=("$f")
done
if ((${#bad[@]})); then
  printf '%s: not formatted as .clang-format says\n' "${bad[@]}"
  echo "FAILURE: ${#bad[@]} of ${#files[@]} files; tools/check-format.sh --fix formats them"
  exit 1
fi
echo "PASS: ${#files[@]} files formatted as .clang-format says"
