#!/usr/bin/env bash
# One command from a fresh Debian machine: install the dependencies, build cdpm (Release,
# into build/), and run the main job on a bundled case: the FAST 50 m scaled model's line
# motion (Du et al. Sec. 5.2) with cdpm_dyn, plotted into out/fast50m/*.png.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install_deps.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release
cmake --build build -j "$(nproc)"
echo
echo "== cdpm_dyn data/fast50m.yaml (FAST 50 m, line motion q1 -> q2 in 10 s, 14 s) =="
./build/apps/cdpm_dyn data/fast50m.yaml --out out/fast50m --profiles-every 100
# Debian's python3 has python3-matplotlib; a python3 earlier on PATH may not.
py=/usr/bin/python3
[ -x "$py" ] || py=python3
"$py" scripts/plot_dyn.py out/fast50m --title "FAST 50 m line motion"
