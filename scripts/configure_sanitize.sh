#!/usr/bin/env bash
# Configures build-sanitize, shared by scripts/sanitize.sh (the tests) and scripts/fuzz.sh (the fuzz
# targets): clang, AddressSanitizer and UndefinedBehaviorSanitizer, libFuzzer's coverage, so that the
# pipeline is compiled once for both.
set -euo pipefail
cd "$(dirname "$0")/.."
# after scripts/setup.sh, which installs the rest
# -O1 with line tables only (what the sanitizers' reports need): at -O2 test_stages.cpp took 3.6 times as
# long to compile under the sanitizers (372 s against 104 s, line tables in both; -g instead of line
# tables adds 10 to 15%), and this build was the longest step of CI
bash scripts/install_missing.sh clang libclang-rt-14-dev libomp-dev
cmake -S . -B build-sanitize -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -gline-tables-only -DNDEBUG" -DPSR_SANITIZE=ON \
  -DPSR_BUILD_FUZZERS=ON -DPSR_BUILD_BENCHMARK=OFF -DPSR_END_TO_END_TIMEOUT=900 \
  > build-sanitize.log 2>&1 || { cat build-sanitize.log; exit 1; }
