#!/usr/bin/env bash
# Installs wbwam's build and test dependencies from Debian 12 packages (run as root).
set -euo pipefail
packages=(
  build-essential cmake ccache clang libclang-rt-14-dev
  libeigen3-dev nlohmann-json3-dev liburdfdom-dev
  libgtest-dev libbenchmark-dev
  liborocos-kdl-dev libkdl-parser-dev
  python3-torch python3-numpy zlib1g-dev libopenblas0-pthread
  libcli11-dev libyaml-cpp-dev libmujoco-dev
  librsvg2-bin
  libopenmpi-dev openmpi-bin
)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
