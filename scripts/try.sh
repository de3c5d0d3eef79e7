#!/usr/bin/env bash
# Set-up, build, then super-resolve a generated textured scan (10,000 points, 4x; about 45 s on 2 cores)
# and say what it did.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
mkdir -p example_data
build/generate_shape knurled-torus example_data/torus_scan.xyz --points 10000 --period 0.035 --amplitude 0.0035
build/super_resolve example_data/torus_scan.xyz -o example_data/torus_super_resolved.ply --output-size 40000
