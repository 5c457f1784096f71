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

REV defaults to 6a0ab86, the last commit with the Jacobi-only solver.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from dcc.codegen_c.build import LIBS, cc, flags  # noqa: E402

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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--old", default="6a0ab86", help="commit of the solver to compare with")
    ap.add_argument("--rounds", type=int, default=15)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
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
