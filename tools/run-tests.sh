#!/usr/bin/env bash
# The README's second command: build and run the whole test suite (CTest), then the unit
# tests again under AddressSanitizer and UndefinedBehaviorSanitizer, and, where the main build
# is for x86-64-v4, the rasterizer's tests and the golden images built for x86-64-v3: the
# 8-wide AVX2 binning that such a binary runs, which a v4 build leaves to remainders.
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
if [[ $(build/toonkit --version) == *x86-64-v4* ]]; then
  cmake -S . -B build-v3 -G Ninja -DCMAKE_BUILD_TYPE=Release -DTOONKIT_ARCH=x86-64-v3 -DTOONKIT_BUILD_BENCH=OFF >/dev/null
  cmake --build build-v3 --target toonkit_tests toonkit toonkit_gen_test_scenes toonkit_gen_textured_scenes
  (cd build-v3 && ctest --output-on-failure -j2 -R '^(Raster|Renderer|Cluster|Seam|Topology|golden)\.')
fi
