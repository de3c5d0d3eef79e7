#!/usr/bin/env bash
# Installs what is missing (Debian 12 packages) and builds the project in Release in ./build.
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(g++ make cmake libcgal-dev libeigen3-dev libboost-dev libgmp-dev libmpfr-dev libgtest-dev)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "installing: ${missing[*]}"
  sudo=""
  [ "$(id -u)" -eq 0 ] || sudo="sudo"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq "${missing[@]}" > /dev/null
fi

cmake -S . -B build -DCMAKE_BUILD_TYPE=Release > build.log 2>&1 || { cat build.log; exit 1; }
echo "building in Release (a few minutes the first time; log in build.log)"
cmake --build build -j "$(nproc)" >> build.log 2>&1 || { tail -n 50 build.log; exit 1; }
