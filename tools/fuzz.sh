#!/usr/bin/env bash
# tools/fuzz.sh [SECONDS] [TARGET...]
# Builds the libFuzzer targets with clang (ASan + UBSan) in build-fuzz, seeds each corpus from
# tests/ and assets/, and runs each target for SECONDS (default 600). Findings (crash-*,
# timeout-*, leak-*) land in build-fuzz/findings/<target>/; each one fixed becomes a
# regression input in tests/data/fuzz_regressions/<target>/, which the unit tests replay.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-600}
shift || true
targets=("$@")
((${#targets[@]})) || targets=(fuzz_unity_mat fuzz_json_material fuzz_gltf fuzz_image)
# TOONKIT_FUZZ_NO_BUILD=1: use the targets already built (to run several scripts at once).
if [[ ${TOONKIT_FUZZ_NO_BUILD:-0} != 1 ]]; then
  cmake -S . -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++ \
    -DTOONKIT_FUZZ=ON -DTOONKIT_BUILD_TESTS=OFF -DTOONKIT_BUILD_BENCH=OFF >/dev/null
  cmake --build build-fuzz --target "${targets[@]}"
fi
for t in "${targets[@]}"; do
  corpus=build-fuzz/corpus/$t findings=build-fuzz/findings/$t
  mkdir -p "$corpus" "$findings"
  case $t in
    fuzz_unity_mat) cp tests/data/materials/*.mat "$corpus/" ;;
    fuzz_json_material) cp tests/data/materials/*.json assets/materials/*.json schemas/*.json "$corpus/" ;;
    fuzz_gltf) for f in assets/*.gltf; do { printf '\0'; cat "$f"; } > "$corpus/$(basename "$f")"; done ;;
    fuzz_image) cp tests/golden/*/ref.png "$corpus/" 2>/dev/null || true
                for g in tests/golden/*/; do cp "$g/ref.png" "$corpus/$(basename "$g").png"; done ;;
  esac
  [[ -d tests/data/fuzz_regressions/$t ]] && cp tests/data/fuzz_regressions/$t/* "$corpus/" 2>/dev/null || true
  echo "toonkit fuzz: $t for $seconds s"
  start=$(date +%s)
  # -rss_limit_mb: toonkit caps what one input may take; a run over the cap is a finding.
  ASAN_OPTIONS=detect_leaks=1 LSAN_OPTIONS=suppressions=$PWD/fuzz/lsan.supp "build-fuzz/fuzz/$t" "$corpus" -max_total_time="$seconds" -timeout=10 \
    -rss_limit_mb=2048 -artifact_prefix="$findings/" -print_final_stats=1 > "build-fuzz/$t.log" 2>&1 || true
  echo "toonkit fuzz: $t ran $(( $(date +%s) - start )) s: $(grep -E '^stat::number_of_executed_units' "build-fuzz/$t.log" | awk '{print $2}') inputs, $(ls "$findings" | wc -l) findings"
done
