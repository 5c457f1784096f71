"""Benchmark: ns per call of dcc_evals2/evecs2/evals3/evecs3 (runtime/src/eigen.c),
this checkout's solver against an older commit's, in one process, alternating
(printed, never asserted).

Matrices: random symmetric ones (entries uniform in [-1, 1)) and the Hessians of
bspln3 ⊛ Möbius (`python -m dcc.data mobius`) on a 40³ grid over its domain
(bench/eigen_hessians.diderot, the points inside the field), the matrices the
ridge renderers decompose; the 2×2 calls take their leading blocks.  Both builds
use the flags of generated programs (dcc.codegen_c.build.flags: -O3,
-march=native, ...), float and --double.  Each figure is the median over
--rounds passes of the thread CPU time per call.

    python3 bench/bench_eigen.py [--old REV] [--rounds 15]
    python3 bench/bench_eigen.py --render [--res 256] [--runs 5] [--old REV] [--all]

REV defaults to 6a0ab86, the last commit with the Jacobi-only solver.  --render
times the Sec. 4.1 ridge renderers (programs/paper/sec41_ridge_{line,surface}) end to
end instead, Fig. 2 settings (-camEye 4 6 6 -camDepth 3 -camFOV 12 -rayStep 0.005
-thick 0.03 -v0 0.3) at --res², one worker thread: executables from this checkout
and from its HEAD with REV's runtime/src/eigen.c (from `git archive`), runs alternating, median
user CPU time of --runs runs each (resource.getrusage of the children), and the
largest difference between their images; --all adds every other renderer of programs/
that calls evals/evecs, at tests/e2e/test_float_accuracy.py's Appendix A camera.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from dcc.codegen_c.build import LIBS, cc, flags

RENAMES = [f"-Ddcc_{f}=old_dcc_{f}" for f in ("evals2", "evecs2", "evals3", "evecs3")]


def build(tmp: Path, old_source: Path, double: bool) -> Path:
    fl = flags(double)
    exe = tmp / ("driver_d" if double else "driver_f")
    old_obj = tmp / f"old_{double}.o"
    subprocess.run([cc(), *fl, *RENAMES, "-c", str(old_source), "-o", str(old_obj)], check=True)
    subprocess.run([cc(), *fl, str(ROOT / "bench" / "eigen_driver.c"), str(ROOT / "runtime/src/eigen.c"),
                    str(old_obj), "-o", str(exe), *LIBS], check=True)
    return exe


def mobius_hessians(tmp: Path) -> np.ndarray:
    import nrrd

    vol, exe, out = tmp / "mobius.nrrd", tmp / "hess", tmp / "h.nrrd"
    subprocess.run([sys.executable, "-m", "dcc.data", "mobius", "-o", str(vol)], check=True, cwd=ROOT)
    subprocess.run([sys.executable, "-m", "dcc", "--double", "bench/eigen_hessians.diderot", "-o", str(exe)],
                   check=True, cwd=ROOT)
    subprocess.run([str(exe), "-vol", str(vol), "-o", str(out)], check=True, capture_output=True)
    h, _ = nrrd.read(str(out), index_order="C")
    h = h.reshape(-1, 3, 3)
    return h[np.abs(h).sum(axis=(1, 2)) > 0]


FIG2 = ["-camEye", "4", "6", "6", "-camDepth", "3", "-camFOV", "12", "-rayStep", "0.005", "-thick", "0.03",
        "-v0", "0.3"]
SEC41 = ("paper/sec41_ridge_line", "paper/sec41_ridge_surface")
# the other renderers of programs/ that call evals/evecs (Appendix A camera, fStrTh 0;
# the FA renderers, which need tensor data, are left out)
OTHERS = ("paper/sec52_mode", "paper/sec53_crease", "paper/sec54_q", "paper/sec54_sh",
          *(f"features/render_{f}" for f in (
              "ridge_line", "ridge_surface", "valley_line", "valley_surface", "maxima", "mode_ridge_line",
              "crease_line", "q_ridge_line", "sujudi_haimes")))


def user_time(cmd: list[str], cwd: Path) -> float:
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_utime
    subprocess.run(cmd, check=True, capture_output=True, cwd=cwd)
    return resource.getrusage(resource.RUSAGE_CHILDREN).ru_utime - before


def render_args(prog: str, res: int) -> list[str]:
    from tests.e2e.test_float_accuracy import renderer_args

    if prog in SEC41:
        return [*FIG2, "-imgRes", str(res), "-vol", "mobius.nrrd"]
    if prog.startswith("paper/"):
        return renderer_args(Path(prog).name, res)
    flow = {"render_q_ridge_line": "sec54_q", "render_sujudi_haimes": "sec54_sh"}
    args = renderer_args(flow.get(Path(prog).name, "sec52_mode"), res)
    return ["-vol" if a == "-img" else a for a in args]  # features/ name the data "vol"


def render(tmp: Path, rev: str, res: int, runs: int, progs: tuple[str, ...]) -> None:
    import nrrd

    from tests.e2e.test_float_accuracy import write_inputs

    old_tree = tmp / "old"  # this checkout's HEAD with REV's eigen.c: only the solver differs
    old_tree.mkdir()
    archive = subprocess.run(["git", "archive", "HEAD"], check=True, capture_output=True, cwd=ROOT).stdout
    subprocess.run(["tar", "-x", "-C", str(old_tree)], input=archive, check=True)
    (old_tree / "runtime/src/eigen.c").write_text(subprocess.run(
        ["git", "show", f"{rev}:runtime/src/eigen.c"], check=True, capture_output=True, text=True,
        cwd=ROOT).stdout)
    write_inputs(tmp)
    for prog in progs:
        name = Path(prog).name
        exes = {}
        for variant, tree in (("old", old_tree), ("new", ROOT)):
            exes[variant] = tmp / f"{name}_{variant}"
            env = dict(os.environ, PYTHONPATH=str(tree))
            subprocess.run([sys.executable, "-m", "dcc", f"programs/{prog}.diderot", "-o",
                            str(exes[variant])], check=True, cwd=tree, env=env)
        times: dict[str, list[float]] = {"old": [], "new": []}
        for k in range(runs):
            for variant in (("old", "new") if k % 2 == 0 else ("new", "old")):
                cmd = [str(exes[variant]), *render_args(prog, res), "-n", "1", "-o", f"{name}_{variant}.nrrd"]
                times[variant].append(user_time(cmd, tmp))
        a = nrrd.read(str(tmp / f"{name}_old.nrrd"))[0].astype(float)
        b = nrrd.read(str(tmp / f"{name}_new.nrrd"))[0].astype(float)
        diff = np.abs(a - b).max(axis=0)
        old_t, new_t = statistics.median(times["old"]), statistics.median(times["new"])
        print(f"{name} {res}²: old {old_t:.2f} s, new {new_t:.2f} s (new/old {new_t / old_t:.2f}); "
              f"image max |difference| {diff.max():.3g}, pixels differing: {int((diff > 0).sum())} "
              f"(> 0.01: {int((diff > 0.01).sum())}) of {diff.size}", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--old", default="6a0ab86", help="commit of the solver to compare with")
    ap.add_argument("--rounds", type=int, default=15)
    ap.add_argument("--render", action="store_true", help="time the Sec. 4.1 ridge renderers instead")
    ap.add_argument("--res", type=int, default=256)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--all", action="store_true",
                    help="with --render: also every other renderer that calls evals/evecs (Appendix A camera)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        if args.render:
            render(tmp, args.old, args.res, args.runs, SEC41 + (OTHERS if args.all else ()))
            return
        old = tmp / "eigen_old.c"
        old.write_text(subprocess.run(["git", "show", f"{args.old}:runtime/src/eigen.c"], check=True,
                                      capture_output=True, text=True, cwd=ROOT).stdout)
        rng = np.random.default_rng(1)
        a = rng.uniform(-1, 1, (4096, 3, 3))
        sets = {"random": np.triu(a) + np.swapaxes(np.triu(a, 1), 1, 2), "Möbius Hessians": mobius_hessians(tmp)}
        for double in (False, True):
            exe = build(tmp, old, double)
            for name, mats in sets.items():
                path = tmp / "m.f64"
                np.ascontiguousarray(mats, np.float64).tofile(path)
                out = subprocess.run([str(exe), str(path), str(args.rounds)], check=True, capture_output=True,
                                     text=True).stdout
                print(f"{'double' if double else 'float'}, {name} ({len(mats)} matrices), old = {args.old}:")
                print("".join(f"  {line}\n" for line in out.splitlines()), end="")


if __name__ == "__main__":
    main()
