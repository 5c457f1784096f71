#!/usr/bin/env bash
# Installs dcc, then runs two of the paper's programs on the bundled synthetic
# Möbius-strip volume:
#   - the Fig. 2 volume renderer            -> out/fig2.png
#   - the Appendix B particle system, sampling the isosurface 0.3 from 500
#     random seeds                          -> out/appB-mobius.png and .ply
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

# Appendix B needs 64-bit reals (its urnd() reads low bits of the significand)
python3 -m dcc programs/paper/appB.diderot -o out/appB --double
python3 -m dcc.data seeds out/mobius.nrrd -n 500 -o out/seeds.nrrd --double
./out/appB -vol out/mobius.nrrd -ipos out/seeds.nrrd -isoval 0.3 -fStrTh 0.01 -tipd 0.05 \
    -fsEps 0.05 -o out/appB-mobius.nrrd -t | tail -n 2
python3 -m dcc.data points out/appB-mobius.nrrd -o out/appB-mobius.png
python3 -m dcc.data points out/appB-mobius.nrrd -o out/appB-mobius.ply
echo "wrote out/appB-mobius.png and out/appB-mobius.ply"
