#!/usr/bin/env bash
# The README's second command: build and run the whole test suite (CTest), then the unit
# tests again under AddressSanitizer and UndefinedBehaviorSanitizer.
set -euo pipefail
cd "$(dirname "$0")/.."
tools/build.sh
if command -v npm >/dev/null && [[ ! -d build/npm/node_modules/gltf-validator ]]; then
  npm install --silent --prefix build/npm gltf-validator >/dev/null 2>&1 || echo "toonkit: could not install gltf-validator; its test will skip"
fi
(cd build && ctest --output-on-failure -j2)
cmake -S . -B build-asan -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DTOONKIT_SANITIZE=ON -DTOONKIT_BUILD_BENCH=OFF >/dev/null
cmake --build build-asan --target toonkit_tests toonkit toonkit_gen_test_scenes toonkit_gen_textured_scenes
(cd build-asan && ctest --output-on-failure -j2 -E '^(pov|blender|pipeline)\.')
