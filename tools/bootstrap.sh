#!/usr/bin/env bash
# The README's first command: install, build, and run the main job on the bundled demo scene:
# render it with toonkit, Blender and POV-Ray, and write the validation report.
set -euo pipefail
cd "$(dirname "$0")/.."
tools/install-deps.sh
tools/build.sh
mkdir -p out
./build/toonkit render assets/sphere_ground.gltf \
  --material Ball=assets/materials/ball.json --material Ground=assets/materials/ground.json \
  --width 640 --height 480 --samples 4 -o out/demo.png
./build/toonkit validate assets/sphere_ground.gltf \
  --material Ball=assets/materials/ball.json --material Ground=assets/materials/ground.json \
  --report out/demo-report
echo "toonkit: the demo render is $(pwd)/out/demo.png"
echo "toonkit: the validation report is $(pwd)/out/demo-report/index.html"
