"""Probe front for bench/charts.py: error of F, ∇F, ∇⊗∇F against the analytic truth
versus CPU ns per probe, for every kernel, derivative order and precision.

The volume samples (as float32, the NRRD type every dcc input uses)
    f(x, y, z) = sin(3x + 0.3) cos(2y − 0.2) cos(2.5z + 0.1)
on N³ grids tiling [−1, 1]³ (h = 2/(N−1)); the shortest wavelength, 2π/3, is
about 1.05 (N−1)/... samples: 16³ has ~16 samples per wavelength.  Each probe
program has a 20³ grid of strands at positions x0 in [−0.55, 0.55]³ that output
x0 and the probe there (the error), then probe `reps` more times in update at
x0 + (n mod 8)·jit under `if (inside(p, F))`, as renderers do, summing every
component into `acc` (the cost).  An "empty probe" program of the same shape
(acc += p[0]) is the baseline: ns/probe = Δ(prog) − Δ(empty), with
Δ = (CPU(reps) − CPU(0)) / (strands · reps), so start-up, loading and output cost
nothing.  Kernels whose continuity is below the order are probed through the
same-piece kernels with a declared higher continuity (c1tent, c2tent, c2ctmr:
reference-semantics §3), marked "*".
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

KERNELS = ("tent", "ctmr", "bspln3", "bspln5", "c4hexic")
ORDERS = ("value", "gradient", "hessian")
CONTINUITY = {"tent": 0, "ctmr": 1, "bspln3": 2, "bspln5": 4, "c4hexic": 4}
STAND_IN = {("tent", 1): "c1tent", ("tent", 2): "c2tent", ("ctmr", 2): "c2ctmr"}
FREQ, PHASE = np.array([3.0, 2.0, 2.5]), np.array([0.3, -0.2, 0.1])
GRID, LO, HI = 20, -0.55, 0.55
JIT = (0.011, 0.007, 0.013)
_TYPES = ("real", "vec3", "tensor[3,3]")
_SUMS = ("F(p)", "∇F(p)•[1,1,1]", "∇⊗∇F(p):[[1,1,1],[1,1,1],[1,1,1]]")
_EXPRS = ("F(x0)", "∇F(x0)", "∇⊗∇F(x0)")


def program(kernel: str, order: int | None) -> str:
    """The probe program; order None is the empty-probe baseline (value output kept)."""
    name = STAND_IN.get((kernel, order or 0), kernel)
    k = max(CONTINUITY[kernel], order or 0)
    o = order or 0
    acc = "p[0]" if order is None else _SUMS[o]
    return f"""input image(3)[] img ("volume");
input vec3 org ("first position");
input real step ("spacing of the positions");
input int reps ("probes per strand in update");
input vec3 jit ("offset between a strand's probes");
field#{k}(3)[] F = {name} ⊛ img;
strand probe(int i, int j, int k) {{
  vec3 x0 = org + step*[real(i), real(j), real(k)];
  output vec3 x = x0;
  output {_TYPES[o]} v = {_EXPRS[o]};
  output real acc = 0;
  int n = 0;
  update {{
    if (n >= reps) {{ stabilize; }}
    vec3 p = x0 + real(n % 8)*jit;
    if (inside(p, F)) {{ acc += {acc}; }}
    n += 1;
  }}
}}
initially [ probe(i, j, k) | k in 0..{GRID - 1}, j in 0..{GRID - 1}, i in 0..{GRID - 1} ];
"""


def truth(x: np.ndarray, order: int) -> np.ndarray:
    """f, ∇f or ∇⊗∇f of the analytic product of sines at points x (n, 3)."""
    a = FREQ * x + PHASE
    fac = [np.sin(a[:, 0]), np.cos(a[:, 1]), np.cos(a[:, 2])]
    d1 = [FREQ[0] * np.cos(a[:, 0]), -FREQ[1] * np.sin(a[:, 1]), -FREQ[2] * np.sin(a[:, 2])]
    d2 = [-FREQ[i] ** 2 * fac[i] for i in range(3)]

    def term(counts: list[int]) -> np.ndarray:
        out = np.ones(len(x))
        for i, c in enumerate(counts):
            out = out * (fac[i], d1[i], d2[i])[c]
        return out
    if order == 0:
        return term([0, 0, 0])
    if order == 1:
        return np.stack([term([int(i == j) for j in range(3)]) for i in range(3)], -1)
    H = np.empty((len(x), 3, 3))
    for i in range(3):
        for j in range(3):
            c = [0, 0, 0]
            c[i] += 1
            c[j] += 1
            H[:, i, j] = term(c)
    return H


def rel_rms(got: np.ndarray, want: np.ndarray) -> float:
    """RMS error relative to the RMS of the truth."""
    return float(np.sqrt(np.mean((got - want) ** 2) / np.mean(want ** 2)))


def build(td: Path, kernel: str, order: int | None, double: bool) -> Path:
    tag = f"{kernel}_{'empty' if order is None else ORDERS[order]}_{'d' if double else 'f'}"
    src = td / f"{tag}.diderot"
    src.write_text(program(kernel, order))
    exe = td / tag
    subprocess.run([sys.executable, "-m", "dcc", str(src), "-o", str(exe), *(["--double"] if double else [])],
                   check=True, capture_output=True)
    return exe


def args(vol: Path, reps: int, out: Path) -> list[str]:
    step = (HI - LO) / (GRID - 1)
    return ["-img", str(vol), "-org", *[str(LO)] * 3, "-step", str(step), "-reps", str(reps),
            "-jit", *map(str, JIT), "-o-x", str(out / "x.nrrd"), "-o-v", str(out / "v.nrrd"),
            "-o-acc", str(out / "acc.nrrd"), "-n", "1"]


def read(path: Path) -> np.ndarray:
    """An output as float64, components last (symmetric Hessians: either order)."""
    return np.asarray(nrrd.read(str(path), index_order="C")[0], dtype=np.float64)


def measure(td: Path, resolutions: list[int], repeat: int, reps: int, log=print) -> list[dict]:
    """Records {kernel, order, precision, N, h, ns, err} of every variant."""
    variants = [(k, o, d) for d in (False, True) for k in KERNELS for o in (None, 0, 1, 2)]
    with ThreadPoolExecutor(2) as pool:
        exes = dict(zip(variants, pool.map(lambda v: build(td, *v), variants)))
    vols = {}
    for n in resolutions:
        vols[n] = td / f"vol{n}.nrrd"
        synth.write_nrrd(synth.sample(lambda p: truth(p.reshape(-1, 3), 0).reshape(p.shape[:-1]),
                                      (n,) * 3, 2.0 / (n - 1)), vols[n])
    timing = max(resolutions)
    per: dict = {v: [] for v in variants}
    for r in range(repeat):            # rounds over all variants: load drifts hit all alike
        for v, exe in exes.items():
            long = cpu_run([str(exe), *args(vols[timing], reps, td)], td)
            short = cpu_run([str(exe), *args(vols[timing], 0, td)], td)
            per[v].append((long - short) / (GRID ** 3 * reps))
        log(f"  probe timing round {r + 1}/{repeat}")
    recs = []
    for (k, o, d), exe in exes.items():
        if o is None:
            continue
        ns = 1e9 * (statistics.median(per[(k, o, d)]) - statistics.median(per[(k, None, d)]))
        for n in resolutions:
            subprocess.run([str(exe), *args(vols[n], 0, td)], check=True, capture_output=True, cwd=td)
            x = read(td / "x.nrrd").reshape(-1, 3)
            want = truth(x, o)
            got = read(td / "v.nrrd").reshape(want.shape)
            recs.append({"kernel": k, "stand_in": STAND_IN.get((k, o)), "order": ORDERS[o],
                             "precision": "double" if d else "float", "N": n, "h": 2.0 / (n - 1), "ns": ns,
                             "err": rel_rms(got, want)})
    return recs
