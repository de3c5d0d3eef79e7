#!/usr/bin/env bash
# Installs what is missing (Debian 12 packages) and builds the project in Release in ./build.
set -euo pipefail
cd "$(dirname "$0")/.."

bash scripts/install_missing.sh g++ make cmake libcgal-dev libeigen3-dev libboost-dev libgmp-dev libmpfr-dev libgtest-dev

cmake -S . -B build -DCMAKE_BUILD_TYPE=Release > build.log 2>&1 || { cat build.log; exit 1; }
echo "building in Release (a few minutes the first time; log in build.log)"
cmake --build build -j "$(nproc)" >> build.log 2>&1 || { tail -n 50 build.log; exit 1; }
