#!/usr/bin/env bash
# Installs dcc, compiles the paper's Fig. 2 volume renderer, generates the bundled
# synthetic Möbius-strip volume, renders it and writes out/fig2.png.
set -euo pipefail
cd "$(dirname "$0")"
python3 -m pip install -q -e . 2>&1 | grep -v -E "WARNING: Running pip as|^$" || true
mkdir -p out
python3 -m dcc.data mobius -o out/mobius.nrrd
python3 -m dcc programs/paper/fig2.diderot -o out/fig2
./out/fig2 -camEye 4 6 6 -camDepth 3 -camFOV 12 -imgRes 512 -rayStep 0.005 \
    -thick 0.03 -v0 0.3 -vol out/mobius.nrrd -o out/fig2-rgba.nrrd -t
python3 -m dcc.data png out/fig2-rgba.nrrd out/fig2.png
echo "wrote out/fig2.png"
