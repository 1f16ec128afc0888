#!/usr/bin/env bash
# Installs everything toonkit builds and tests with, by Debian 12 package name.
set -euo pipefail
packages=(
  build-essential cmake ninja-build pkg-config
  libglm-dev libtinygltf-dev libpng-dev libopenimageio-dev openimageio-tools
  libyaml-cpp-dev nlohmann-json3-dev libcli11-dev libjemalloc-dev
  libgtest-dev libgmock-dev libbenchmark-dev libdraco-dev draco libmeshoptimizer-dev
  povray blender python3 time bubblewrap clang-format
  slurm-wlm munge  # tests/slurm: a single-node cluster for toonkit validate --slurm
  python3-jsonschema  # tests/e2e/plan.sh checks plans against schemas/plan.schema.json
  python3-numpy  # Blender's glTF exporter needs it (tools/blender_headline.py, for tools/bench.sh)
)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "toonkit: installing ${missing[*]}" >&2
  SUDO=""
  [[ $(id -u) == 0 ]] || SUDO=sudo
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
