"""Benchmark: compile time of every program in programs/ (printed, never asserted).

Each program is compiled cold by a fresh `python -m dcc --stats` (which bypasses
the program cache), with the runtime's object files already built (they are
built once per machine and compiler flags; their build time is printed first).
The table gives the wall time of the whole command, the front and middle end
(parse .. c, Python), the C compiler (build), and the size of the LowIR and of the
generated C.  Programs whose name contains "appB" or "particles_" (the particle systems)
are built with --double, as they are run.  Programs of more than 6000 lines of C are
compiled as several translation units at once (dcc.codegen_c.build.split_units: as many
as the CPUs, at most 4, or $DCC_BUILD_JOBS).  A last line sums up: the median, how many
take at most 5 s and 0.5 s, the slowest.

    python3 bench/bench_compile.py [--repeat 1] [programs ...]
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from dcc.codegen_c.build import build_jobs  # noqa: E402
DOUBLE = ("appB", "particles_")


def compile_once(src: Path, td: Path) -> tuple[float, dict[str, float], int, int]:
    env = dict(os.environ, DCC_CACHE_DIR=str(td / "cache"))
    cmd = [sys.executable, "-m", "dcc", str(src), "-o", str(td / src.stem), "--stats"]
    if any(k in src.stem for k in DOUBLE):
        cmd.append("--double")
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True, env=env, check=True)
    wall = time.perf_counter() - t0
    phases = {m[0]: float(m[1]) / 1e3 for m in re.findall(r"^(\S+)\s+([0-9.]+) ms$", r.stderr, re.M)}
    low = int(re.search(r"^low\s+(\d+) statements", r.stderr, re.M).group(1))
    clines = int(re.search(r"^c\s+(\d+) lines", r.stderr, re.M).group(1))
    return wall, phases, low, clines


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("programs", nargs="*")
    a = ap.parse_args()
    progs = [Path(p) for p in a.programs] or sorted((ROOT / "programs").rglob("*.diderot"))
    print(f"{'program':34s} {'total':>7s} {'python':>7s} {'gcc':>7s} {'LowIR':>7s} {'C lines':>8s}")
    with tempfile.TemporaryDirectory() as td:
        t0 = time.perf_counter()
        for double in ("", "--double"):
            subprocess.run([sys.executable, "-m", "dcc", str(ROOT / "programs/paper/appD2.diderot"), "-o",
                            str(Path(td) / "warm"), *([double] if double else [])], check=True,
                           env=dict(os.environ, DCC_CACHE_DIR=str(Path(td) / "cache")))
        print(f"(runtime objects, float and double, with a small program: {time.perf_counter() - t0:.2f} s)")
        walls: list[tuple[float, str]] = []
        for src in progs:
            runs = [compile_once(src, Path(td)) for _ in range(a.repeat)]
            wall = statistics.median(r[0] for r in runs)
            ph = runs[0][1]
            py = sum(v for k, v in ph.items() if k != "build")
            full = src.resolve()
            name = (full.relative_to(ROOT / "programs").with_suffix("").as_posix()
                    if full.is_relative_to(ROOT / "programs") else src.stem)
            print(f"{name:34s} {wall:6.2f}s {py:6.2f}s {ph.get('build', 0):6.2f}s {runs[0][2]:7d} "
                  f"{runs[0][3]:8d}")
            walls.append((wall, name))
    if walls:
        walls.sort()
        print(f"{len(walls)} programs: median {statistics.median(w for w, _ in walls):.2f} s, "
              f"{sum(w <= 5 for w, _ in walls)} at most 5 s, {sum(w <= 0.5 for w, _ in walls)} at most 0.5 s; "
              f"slowest {walls[-1][1]} {walls[-1][0]:.2f} s; {os.cpu_count()} CPUs "
              f"(C builds: dcc.codegen_c.build.build_jobs() = {build_jobs()})")


if __name__ == "__main__":
    main()
