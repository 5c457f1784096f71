"""Rendering front for bench/charts.py: image error against a converged reference
versus CPU render time, over kernel × ray step × precision, for Fig. 2
(programs/paper/fig2.diderot, an isosurface) and the Sec. 4.1 ridge-line renderer
(programs/paper/sec41_ridge_line.diderot, Fig. 2 with Hessian eigenvectors).

The data are float32 samples of f = −d², d the distance to the circle of radius
R_TUBE in the z = 0 plane, on the Möbius grid (64×64×32, h = 1/32): its
isosurface f = V0 is the torus of minor radius sqrt(−V0), and its ridge line is the
circle itself (Hessian eigenvalues −2, −2 across it, −2u/ρ along it, u = ρ − R_TUBE,
so the ridge-line fStep is the exact offset to the circle and only a tube of radius
about `thick` is drawn).  The
reference image is c4hexic, --double, rayStep REF_STEP, on the same samples.
The error is the RMS over pixels and rgba channels of (image − reference), rgba
in [0, 1].  Kernels are swapped in the program text (`bspln3 ⊛` → `K ⊛`); tent
and ctmr enter as c2tent and c2ctmr (same pieces, declared C², §3 of the
reference semantics), so the field keeps its `field#2` type.
"""

from __future__ import annotations

import statistics
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import nrrd
import numpy as np
from bench_float import cpu_run

from dcc.data import synth

ROOT = Path(__file__).resolve().parents[1]
PROGRAMS = {"fig2": "fig2.diderot", "ridge_line": "sec41_ridge_line.diderot"}
KERNELS = {"tent": "c2tent", "ctmr": "c2ctmr", "bspln3": "bspln3", "bspln5": "bspln5", "c4hexic": "c4hexic"}
RENDER_KERNELS = {"fig2": ("tent", "ctmr", "bspln3", "bspln5", "c4hexic"),
                  "ridge_line": ("ctmr", "bspln3", "bspln5", "c4hexic")}
R_TUBE, V0 = 0.55, -0.04
REF_STEP = 0.0005
PAPER = {"kernel": "bspln3", "precision": "float", "step": 0.005}   # the printed program; step: see README


def tube(p: np.ndarray) -> np.ndarray:
    return -((np.hypot(p[..., 0], p[..., 1]) - R_TUBE) ** 2 + p[..., 2] ** 2)


def build(td: Path, prog: str, kernel: str, double: bool) -> Path:
    text = (ROOT / "programs/paper" / PROGRAMS[prog]).read_text()
    assert "bspln3 ⊛" in text
    tag = f"{prog}_{kernel}_{'d' if double else 'f'}"
    src = td / f"{tag}.diderot"
    src.write_text(text.replace("bspln3 ⊛", f"{KERNELS[kernel]} ⊛"))
    exe = td / tag
    subprocess.run([sys.executable, "-m", "dcc", str(src), "-o", str(exe), *(["--double"] if double else [])],
                   check=True, capture_output=True)
    return exe


def args(vol: Path, res: int, step: float, out: Path) -> list[str]:
    cam = synth.MOBIUS_CAMERA
    return ["-camEye", *map(str, cam.camEye), "-camDepth", str(cam.camDepth), "-camFOV", str(cam.camFOV),
            "-imgRes", str(res), "-rayStep", str(step), "-thick", str(cam.thick), "-v0", str(V0),
            "-vol", str(vol), "-o", str(out), "-n", "1"]


def rms(a: Path, b: Path) -> float:
    x, y = (nrrd.read(str(p))[0].astype(np.float64) for p in (a, b))
    return float(np.sqrt(np.mean((x - y) ** 2)))


def measure(td: Path, res: int, steps: list[float], repeat: int, log=print) -> tuple[list[dict], dict]:
    """Records {program, kernel, precision, step, seconds, err, res} of every variant, and
    per program the reference's own error (RMS against the render at twice its step)."""
    vol = td / "tube.nrrd"
    synth.write_nrrd(synth.sample(tube, synth.MOBIUS_SHAPE, synth.MOBIUS_SPACING), vol)
    variants = [(p, k, d) for p in PROGRAMS for k in RENDER_KERNELS[p] for d in (False, True)]
    with ThreadPoolExecutor(2) as pool:
        exes = dict(zip(variants, pool.map(lambda v: build(td, *v), variants)))
    refs, floor = {}, {}
    for p in PROGRAMS:               # the reference, and its own error: against twice its step
        refs[p], half = td / f"{p}_ref.nrrd", td / f"{p}_ref2.nrrd"
        for step, out in ((REF_STEP, refs[p]), (2 * REF_STEP, half)):
            subprocess.run([str(exes[(p, "c4hexic", True)]), *args(vol, res, step, out)],
                           check=True, capture_output=True)
        floor[p] = rms(half, refs[p])
    runs = {(v, s): [] for v in variants for s in steps}
    for r in range(repeat):            # rounds over all variants: load drifts hit all alike
        for (v, s), times in runs.items():
            out = td / f"{'_'.join(map(str, v))}_{s}.nrrd"
            times.append(cpu_run([str(exes[v]), *args(vol, res, s, out)], td))
        log(f"  render timing round {r + 1}/{repeat}")
    recs = []
    for ((p, k, d), s), t in runs.items():
        out = td / f"{p}_{k}_{d}_{s}.nrrd"
        recs.append({"program": p, "kernel": k, "precision": "double" if d else "float", "step": s,
                         "seconds": statistics.median(t), "err": rms(out, refs[p]), "res": res})
    return recs, floor

