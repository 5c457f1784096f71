"""Particle front for bench/charts.py: Appendix B (programs/paper/appB.diderot,
--double, as urnd() needs) on the torus distance field of bench/bench_particles.py
(R 0.7, r 0.3), mean distance of the converged particles to the true surface versus
CPU time to convergence (-n 1), for kernels × volume spacing, against scikit-image
marching cubes on the analytic field at an equal vertex count (bench_particles'
search; its time is the CPU time of the one marching-cubes call at that spacing,
sampling included).  Settings are bench_particles' torus run: 600 seeds,
-fStrTh 0.01 -tipd 0.069 -fsEps 0.05 (about 2000 particles).
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from bench_float import cpu_run
from bench_particles import (
    APPB,
    R_MAJOR,
    R_MINOR,
    marching_cubes,
    read_points,
    torus_distance,
)

from dcc.data import points, synth

KERNELS = ("bspln3", "bspln5", "c4hexic")
SPACINGS = (0.05, 0.1)


def build(td: Path, kernel: str) -> Path:
    text = APPB.read_text()
    assert "bspln3 ⊛" in text
    src = td / f"appB_{kernel}.diderot"
    src.write_text(text.replace("bspln3 ⊛", f"{kernel} ⊛"))
    exe = td / f"appB_{kernel}"
    subprocess.run([sys.executable, "-m", "dcc", str(src), "-o", str(exe), "--double"], check=True,
                   capture_output=True)
    return exe


def volume(td: Path, h: float) -> tuple[Path, Path]:
    """The torus distance volume at spacing h over bench_particles' box, and its seeds."""
    shape = (round(2.4 / h), round(2.4 / h), round(1.2 / h))
    vol, seeds = td / f"torus{h}.nrrd", td / f"seeds{h}.nrrd"
    synth.write_nrrd(synth.torus(shape=shape, spacing=h, major=R_MAJOR), vol)
    points.write_seeds(vol, seeds, 600, double=True)
    return vol, seeds


def args(vol: Path, seeds: Path, out: Path) -> list[str]:
    return ["-vol", str(vol), "-ipos", str(seeds), "-isoval", str(R_MINOR), "-fStrTh", "0.01",
            "-tipd", "0.069", "-fsEps", "0.05", "-o", str(out), "-n", "1"]


def mc_time(h: float) -> float:
    """CPU seconds of sampling the analytic field at spacing h and marching cubes on it."""
    from skimage.measure import marching_cubes as mc
    t0 = time.process_time()
    lo = np.array([-1.1, -1.1, -0.45])
    g = [lo[a] + h * np.arange(int(np.ceil(-2 * lo[a] / h)) + 1) for a in range(3)]
    X, Y, Z = np.meshgrid(*g, indexing="ij")
    mc(np.hypot(np.hypot(X, Y) - R_MAJOR, Z), level=R_MINOR, spacing=(h, h, h))
    return time.process_time() - t0


def measure(td: Path, repeat: int, log=print) -> list[dict]:
    """Records {method, kernel, h, seconds, points, mean, max} (distances in world units)."""
    exes = {k: build(td, k) for k in KERNELS}
    vols = {h: volume(td, h) for h in SPACINGS}
    runs = {(k, h): [] for k in KERNELS for h in SPACINGS}
    for r in range(repeat):
        for (k, h), times in runs.items():
            times.append(cpu_run([str(exes[k]), *args(*vols[h], td / f"p_{k}_{h}.nrrd")], td))
        log(f"  particle timing round {r + 1}/{repeat}")
    recs = []
    for (k, h), t in runs.items():
        x = read_points(td / f"p_{k}_{h}.nrrd")
        d = torus_distance(x)
        recs.append({"method": "appB", "kernel": k, "h": h, "seconds": statistics.median(t), "points": len(x),
                         "mean": float(d.mean()), "max": float(d.max())})
    target = round(statistics.median(r["points"] for r in recs))
    m = marching_cubes(target)
    if m is None:
        log("  (scikit-image not installed: no marching-cubes point)")
    else:
        d = torus_distance(m[0])
        recs.append({"method": "marching cubes", "kernel": None, "h": m[1],
                         "seconds": statistics.median(mc_time(m[1]) for _ in range(repeat)),
                         "points": len(m[0]), "mean": float(d.mean()), "max": float(d.max())})
    return recs
