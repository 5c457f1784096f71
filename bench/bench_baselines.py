"""Benchmark: dcc against what a Python user would write instead (printed, never asserted).

Fig. 2 and the Sec. 4.1 ridge-line renderer (evecs/evals of the Hessian), on the
Möbius volume at Fig. 2's camera (bench/baseline_common.RenderInputs: camEye 4 6 6,
camDepth 3, camFOV 12, rayStep 0.005, thick 0.03, v0 0.3), rendered in one script,
runs alternating, with 1 and 2 threads:

* dcc: the executable built from programs/paper/<program>.diderot (float), wall time
  of the whole command (process start, NRRD read, render, NRRD write), `-n T`
  (built for this CPU, dcc's default: SIMD across strands); `one`: the same program
  built with --no-lanes (one strand at a time); with --portable also the
  `dcc --portable` build;
* numba: bench/numba_fig2.py, the straightforward transcription (rows over prange,
  separable weights, float32, fastmath off), render call only (JIT excluded,
  measured once before), `numba.set_num_threads(T)`;
* taichi: bench/taichi_fig2.py, the same transcription in Taichi (CPU backend,
  fast_math off, f32, pixels over the kernel's parallel outer loop), render call
  only; Taichi takes its thread count at `ti.init`, so it is re-initialized for
  each thread count and its kernel compiled before the timed runs (not counted).
  Skipped, with a line saying so, where taichi does not import.

Printed per program and thread count: median seconds, ns per probed sample
(samples inside the volume, counted by the baseline: wall time x threads / samples),
each variant's time over numba's and over taichi's, and the largest |difference|
between each image and the numba one and the taichi one (the transcriptions
follow dcc's float operation order: differences are rounding; the taichi row's
`max|diff|` is Taichi against Numba).

    python bench/bench_baselines.py [--res 384] [--repeat 5] [--threads 1,2] [--portable]

(run with a python that has taichi, e.g. after `pip install -e '.[bench]'`, to get
the taichi rows).
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from baseline_common import RenderInputs, compare, read_rgba  # noqa: E402
from numba_fig2 import Renderer, set_threads  # noqa: E402

try:
    import taichi_fig2
except ImportError as e:  # taichi is optional (the bench extra)
    taichi_fig2, TAICHI_ERROR = None, e

from dcc.data import synth  # noqa: E402

PROGRAMS = ("fig2", "sec41_ridge_line")


def build(program: str, out: Path, extra: list[str]) -> bool:
    r = subprocess.run([sys.executable, "-m", "dcc", str(ROOT / "programs/paper" / f"{program}.diderot"),
                        "-o", str(out), *extra], capture_output=True, text=True, check=False)
    if r.returncode != 0:
        print(f"(dcc {' '.join(extra)} failed for {program}: {r.stderr.strip().splitlines()[-1]})")
    return r.returncode == 0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--res", type=int, default=384)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--portable", action="store_true", help="also time dcc's --portable build")
    ap.add_argument("programs", nargs="*", default=list(PROGRAMS))
    a = ap.parse_args()
    threads = [int(t) for t in a.threads.split(",")]
    inp = RenderInputs(imgRes=a.res)
    with tempfile.TemporaryDirectory() as td:
        d = Path(td)
        vol = d / "mobius.nrrd"
        synth.write_nrrd(synth.mobius(), vol)
        renderer = Renderer(vol)
        tai = None
        if taichi_fig2 is None:
            print(f"(taichi not importable ({TAICHI_ERROR}): Taichi baseline skipped)")
        else:
            tai = taichi_fig2.Renderer(vol, threads[0])
        print(f"{a.res}x{a.res}, Fig. 2 camera, rayStep {inp.rayStep}; medians of {a.repeat}")
        print(f"{'program':18s} {'thr':>3s} {'variant':8s} {'seconds':>8s} {'ns/sample':>10s} "
              f"{'/numba':>7s}{' /taichi' if tai else ''} {'max|diff|':>10s}{'  vs taichi' if tai else ''}")
        for prog in a.programs:
            variants = {"dcc": []}
            if not build(prog, d / prog, []):
                continue
            if build(prog, d / f"{prog}_one", ["--no-lanes"]):
                variants["one"] = ["--no-lanes"]
            if a.portable and build(prog, d / f"{prog}_portable", ["--portable"]):
                variants["portable"] = ["--portable"]
            samples = renderer.probed_samples(inp)
            t0 = time.perf_counter()
            renderer.render(prog, inp.with_(imgRes=2))
            jit = time.perf_counter() - t0
            tjit = []
            for nt in threads:
                set_threads(nt)
                baselines = ("numba", "taichi") if tai else ("numba",)
                if tai:
                    tai.set_threads(nt)
                    tjit.append(tai.warm_up(prog, inp))
                times: dict[str, list[float]] = {v: [] for v in (*variants, *baselines)}
                img = timg = None
                for _ in range(a.repeat):
                    for v in variants:
                        exe = d / (prog if v == "dcc" else f"{prog}_{v}")
                        cmd = [str(exe), *inp.dcc_args(prog), "-vol", str(vol), "-o", str(d / f"{v}.nrrd"),
                               "-n", str(nt)]
                        t0 = time.perf_counter()
                        subprocess.run(cmd, check=True, capture_output=True)
                        times[v].append(time.perf_counter() - t0)
                    t0 = time.perf_counter()
                    img = renderer.render(prog, inp)
                    times["numba"].append(time.perf_counter() - t0)
                    if tai:
                        t0 = time.perf_counter()
                        timg = tai.render(prog, inp)
                        times["taichi"].append(time.perf_counter() - t0)
                med = {v: statistics.median(ts) for v, ts in times.items()}
                for v, s in med.items():
                    out = {"numba": img, "taichi": timg}.get(v)
                    if out is None:
                        out = read_rgba(d / f"{v}.nrrd")
                    diff = "" if v == "numba" else f"{compare(out, img)['max']:10.2e}"
                    row = f"{prog:18s} {nt:3d} {v:8s} {s:8.3f} {s * nt / samples * 1e9:10.1f} {s / med['numba']:7.2f}"
                    if tai:
                        tdiff = "" if v == "taichi" else f"{compare(out, timg)['max']:10.2e}"
                        row += f" {s / med['taichi']:7.2f} {diff:>10s}  {tdiff}"
                    else:
                        row += f" {diff}"
                    print(row, flush=True)
            tj = f"; taichi JIT {', '.join(f'{t:.1f}' for t in tjit)} s (one per thread count)" if tai else ""
            print(f"({prog}: {samples} probed samples; numba JIT {jit:.1f} s{tj}, not counted)")


if __name__ == "__main__":
    main()
