#!/usr/bin/env bash
# The main job: install the dependencies, build the end-to-end example and run it —
# examples/wbwam_stages runs WB-WAM's three training stages at miniature size on the task suite
# (Stage I on the pool of other clips, Stage II on PICO demonstrations, Stage III on robot
# demonstrations with the FK loss) and evaluates the Stage III policy on held-out demonstrations
# against three baselines; it writes evaluation.json beside the checkpoints and prints its path on
# the last line (a few minutes on 2 cores; --quick for a smoke run). The older example on the tails
# of the clips (the hard generalisation benchmark) is examples/g1_motion_policy.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
export CCACHE_BASEDIR="$PWD" CCACHE_NOHASHDIR=true
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER_LAUNCHER=ccache >/dev/null
cmake --build build -j"$(nproc)" --target wbwam_stages
./build/examples/wbwam_stages/wbwam_stages --out build/wbwam_stages_out "$@"
