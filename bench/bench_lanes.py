"""Benchmark: SIMD across strands against one strand at a time, and against the
original compiler's recorded times (printed, never asserted).

Each program is built twice from programs/paper/ (float, this CPU): with the lanes
(dcc's default) and with --no-lanes; the two executables run alternating in this
script, wall time of the whole command, with 1 and 2 threads, and must write the
same bytes.  The settings are those of issue 10's table, for which the original
compiler's generated code was timed on this project's 2-core build machine (its
seconds are printed next to dcc's; they were not measured by this script, so the
ratio is only as good as the machine's being the same and as quiet):

* fig2: the demo's settings at 512x512 (-camEye 4 6 6 -camDepth 3 -camFOV 12
  -rayStep 0.005 -thick 0.03 -v0 0.3); original 5.50 s / 2.79 s (-n 1 / -n 2);
* appA: -camEye 4 3 2.5 -camAt 0 0 0 -camUp 0 0 1 -camNear -1.2 -camFar 1.2
  -camFOV 24 -iresU 400 -iresV 400 -rayStep 0.005 -refStep 0.01 -thick 0.03
  -fStrTh 0.01 -maxAlpha 1 -isoval 0.3 -cmmm 0 1, a 64-entry colormap;
  original 2.74 s / 1.41 s;
* sec41_ridge_line, sec41_ridge_surface: Fig. 2's settings at 400x400;
  original 9.76 s and 9.15 s (-n 1).

The other renderers of programs/paper (--all) run at Fig. 2's or Appendix A's
camera at 256x256 (tests/e2e/test_float_accuracy.renderer_args, no original time).

    python3 bench/bench_lanes.py [--repeat 3] [--threads 1,2] [--all] [programs...]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import nrrd
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from dcc.data import synth

FIG2 = "-camEye 4 6 6 -camDepth 3 -camFOV 12 -rayStep 0.005 -thick 0.03 -v0 0.3 -vol mobius.nrrd"
APPA = ("-camEye 4 3 2.5 -camAt 0 0 0 -camUp 0 0 1 -camNear -1.2 -camFar 1.2 -camFOV 24 -iresU 400 "
        "-iresV 400 -rayStep 0.005 -refStep 0.01 -thick 0.03 -fStrTh 0.01 -maxAlpha 1 -isoval 0.3 "
        "-cmmm 0 1 -cmap cmap64.nrrd -vol mobius.nrrd")
# program -> (arguments, the original's seconds with 1 and 2 threads, from issue 10)
ISSUE = {
    "fig2": (f"{FIG2} -imgRes 512", (5.50, 2.79)),
    "appA": (APPA, (2.74, 1.41)),
    "sec41_ridge_line": (f"{FIG2} -imgRes 400", (9.76, None)),
    "sec41_ridge_surface": (f"{FIG2} -imgRes 400", (9.15, None)),
}
OTHERS = ("sec41_critical", "sec52_mode", "sec53_crease", "sec54_q", "sec54_sh")


def write_inputs(d: Path) -> None:
    synth.write_nrrd(synth.mobius(), d / "mobius.nrrd")
    synth.write_nrrd(synth.mobius_flow(), d / "flow.nrrd")
    u = np.linspace(0, 1, 64, dtype=np.float32)
    cmap = np.stack([u, 1 - np.abs(2 * u - 1), 1 - u])          # [rgb][64]
    nrrd.write(str(d / "cmap64.nrrd"), cmap, {"kinds": ["3-vector", "domain"], "spacings": [np.nan, 1 / 63]},
               index_order="F")
    nrrd.write(str(d / "cmap.nrrd"), np.ones((3, 8), np.float32),
               {"kinds": ["3-vector", "domain"], "spacings": [np.nan, 1 / 7.0]}, index_order="F")


def args_for(prog: str) -> tuple[list[str], tuple]:
    if prog in ISSUE:
        a, orig = ISSUE[prog]
        return a.split(), orig
    from tests.e2e.test_float_accuracy import renderer_args
    return renderer_args(prog, 256), (None, None)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--all", action="store_true", help="also the other renderers of programs/paper")
    ap.add_argument("programs", nargs="*")
    a = ap.parse_args()
    progs = a.programs or list(ISSUE) + (list(OTHERS) if a.all else [])
    threads = [int(t) for t in a.threads.split(",")]
    with tempfile.TemporaryDirectory() as td:
        d = Path(td)
        write_inputs(d)
        print(f"medians of {a.repeat}, runs alternating; wall seconds")
        print(f"{'program':20s} {'thr':>3s} {'lanes':>7s} {'one':>7s} {'one/lanes':>9s} "
              f"{'original':>8s} {'orig/lanes':>10s}")
        for prog in progs:
            exes = {}
            for v, extra in (("lanes", []), ("one", ["--no-lanes"])):
                exes[v] = d / f"{prog}_{v}"
                subprocess.run([sys.executable, "-m", "dcc", str(ROOT / "programs/paper" / f"{prog}.diderot"),
                                "-o", str(exes[v]), *extra], check=True, capture_output=True)
            args, orig = args_for(prog)
            for nt in threads:
                times: dict[str, list[float]] = {v: [] for v in exes}
                for _ in range(a.repeat):
                    for v, exe in exes.items():
                        t0 = time.perf_counter()
                        subprocess.run([str(exe), *args, "-o", f"{v}.nrrd", "-n", str(nt)], cwd=d, check=True,
                                       capture_output=True)
                        times[v].append(time.perf_counter() - t0)
                same = (d / "lanes.nrrd").read_bytes() == (d / "one.nrrd").read_bytes()
                m = {v: statistics.median(ts) for v, ts in times.items()}
                o = {1: orig[0], 2: orig[1]}.get(nt)
                o_txt = f"{o:8.2f} {o / m['lanes']:10.2f}" if o else f"{'-':>8s} {'-':>10s}"
                print(f"{prog:20s} {nt:3d} {m['lanes']:7.3f} {m['one']:7.3f} {m['one'] / m['lanes']:9.2f} "
                      f"{o_txt}{'' if same else '  IMAGES DIFFER'}", flush=True)


if __name__ == "__main__":
    main()
