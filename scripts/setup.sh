#!/usr/bin/env bash
# One command from a fresh Debian machine: install the dependencies, build cdpm (Release,
# into build/), and run the main job on a bundled case.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install_deps.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release
cmake --build build -j "$(nproc)"
echo
echo "== cdpm_static data/fast50m.yaml (FAST 50 m scaled model at q1, elastic catenaries) =="
./build/apps/cdpm_static data/fast50m.yaml
