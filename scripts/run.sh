#!/usr/bin/env bash
# The main job: install the dependencies, build the end-to-end example and run it —
# examples/g1_motion_policy trains a tiny WB-WAM MoT on the shipped G1 motion clips and evaluates it
# on held-out windows against a hold-the-pose baseline (about 1.5 minutes on 2 cores).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
export CCACHE_BASEDIR="$PWD" CCACHE_NOHASHDIR=true
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER_LAUNCHER=ccache >/dev/null
cmake --build build -j"$(nproc)" --target g1_motion_policy
./build/examples/g1_motion_policy/g1_motion_policy "$@"
