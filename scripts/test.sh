#!/usr/bin/env bash
# Every test: g++ (Release, -Werror; the tests at -O1, docs/build.md) with the benchmarks compiled,
# clang++ (-Werror) under AddressSanitizer + UBSan, and the libFuzzer targets for a short time each.
# Prints the time of each stage at the end.
set -euo pipefail
cd "$(dirname "$0")/.."
jobs=$(nproc)
launcher=-DCMAKE_CXX_COMPILER_LAUNCHER=ccache
# Let ccache share objects between clones of the repository (paths relative to the checkout).
export CCACHE_BASEDIR="$PWD" CCACHE_NOHASHDIR=true
start=$SECONDS
stage_name="" stage_start=$SECONDS summary=""
# stage NAME: ends the running stage (its time goes to the summary) and starts NAME.
stage() {
  if [[ -n $stage_name ]]; then summary+="  $stage_name: $((SECONDS - stage_start)) s"$'\n'; fi
  stage_name=$1 stage_start=$SECONDS
  if [[ -n $1 ]]; then echo "== $1 == (at $((SECONDS - start)) s)"; fi
}

stage "Debian packages (scripts/install-deps.sh)"
bash scripts/install-deps.sh

stage "g++ Release"
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DWBWAM_BUILD_BENCHMARKS=ON $launcher >/dev/null
cmake --build build -j"$jobs"
(cd build && ctest -j"$jobs" --output-on-failure)

stage "clang++ AddressSanitizer + UBSan"
# One clang++ build with both sanitizers stands for what were two stages (a clang++ Release build
# and a g++ sanitizer build; docs/build.md "CI time"): clang++'s warnings (-Werror) and every test,
# the compile-fail ones included, under ASan, LSan and UBSan. -O1 -g1 (line tables: enough for the
# sanitizers' stack traces); the kinematics tests at -O0 (see WBWAM_KINEMATICS_TESTS_O0); only the
# examples that a ctest runs (WBWAM_EXAMPLES_UNDER_TEST_ONLY).
san="-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer"
cmake -S . -B build-asan -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_FLAGS_DEBUG="" \
  -DCMAKE_CXX_FLAGS="-O1 -g1 $san" -DCMAKE_EXE_LINKER_FLAGS="$san" -DWBWAM_KINEMATICS_TESTS_O0=ON \
  -DWBWAM_EXAMPLES_UNDER_TEST_ONLY=ON $launcher >/dev/null
cmake --build build-asan -j"$jobs"
(cd build-asan && ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 \
  LSAN_OPTIONS=suppressions="$PWD/../scripts/lsan.supp" \
  ctest -j"$jobs" --output-on-failure -LE packaging)

stage "clang++ libFuzzer"
cmake -S . -B build-fuzz -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=Release -DWBWAM_BUILD_FUZZERS=ON \
  -DWBWAM_BUILD_TESTS=OFF -DWBWAM_BUILD_EXAMPLES=OFF -DWBWAM_BUILD_INSTANCES=OFF -DWBWAM_FUZZ_SECONDS="${WBWAM_FUZZ_SECONDS:-20}" $launcher >/dev/null
cmake --build build-fuzz -j"$jobs"
(cd build-fuzz && ctest -j"$jobs" --output-on-failure -L fuzz)  # one process per fuzzer
stage ""
printf 'stage times:\n%s' "$summary"
echo "all test stages passed in $((SECONDS - start)) s"
