#!/usr/bin/env bash
# Set-up, build, then super-resolve a generated textured scan (30,000 points, 4x) and say what it did.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
mkdir -p example_data
build/generate_shape knurled-torus example_data/torus_scan.xyz --points 30000 --period 0.02 --amplitude 0.002
build/super_resolve example_data/torus_scan.xyz -o example_data/torus_super_resolved.ply --output-size 120000
