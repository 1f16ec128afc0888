#!/usr/bin/env bash
# Configures and builds toonkit in ./build (Release).
set -euo pipefail
cd "$(dirname "$0")/.."
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DTOONKIT_WERROR=ON >/dev/null
cmake --build build
