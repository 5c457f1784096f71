"""Benchmark: float against --double builds of every feature renderer of programs/paper
(printed, never asserted).

For each renderer, on the Möbius volume (dcc.data.synth.mobius; the Sec. 5.4 flow
renderers on a flow made from its gradient), at the Appendix A camera used in
tests/e2e/test_float_accuracy.py: the fraction of pixels whose rgba differs by more
than 0.01 (max over channels) between the float and the --double build, and the
median CPU time (user + system, one worker thread, --repeat runs) of each build and
their ratio.  The goal (issue 6): every renderer within 0.2% of pixels of its double
build, at no more than 20% extra time over the float build before the fix.  Built with
the dcc of this checkout, or taken from --exe-dir (DIR/NAME and DIR/NAME_d).  With
--before DIR (DIR/NAME: float executables built by another commit, e.g. with
`--before-commit REV`, which builds them from a temporary git worktree of REV), their
pixels and CPU time are reported too: "before" differing fraction against this
double build, and the time ratio float now / float before.

    python3 bench/bench_float.py [--res 128] [--repeat 5] [--exe-dir DIR]
                                 [--before DIR | --before-commit REV] [renderer ...]
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import nrrd

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.e2e.test_float_accuracy import (
    RENDERERS,
    differing_fraction,
    renderer_args,
    write_inputs,
)


def build(name: str, d: Path, root: Path = ROOT, variants: tuple = ("", "_d"), suffix: str = "") -> None:
    for v in variants:
        exe = d / (name + v + suffix)
        subprocess.run([sys.executable, "-m", "dcc", str(root / "programs/paper" / f"{name}.diderot"),
                        "-o", str(exe), *(["--double"] if v == "_d" else [])], check=True, cwd=root)


def cpu_run(cmd: list[str], cwd: Path) -> float:
    """CPU seconds (user + system) of one run of cmd."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run(cmd, cwd=cwd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def differing(a: Path, b: Path) -> float:
    return differing_fraction(nrrd.read(str(a))[0], nrrd.read(str(b))[0])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--res", type=int, default=128)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--exe-dir", type=Path, help="take NAME and NAME_d from here instead of building")
    ap.add_argument("--before", type=Path, help="float executables DIR/NAME of another commit")
    ap.add_argument("--before-commit", help="build the --before executables from this git revision")
    ap.add_argument("renderers", nargs="*", default=list(RENDERERS))
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as td:
        d = Path(td)
        write_inputs(d)
        exe_dir = a.exe_dir.resolve() if a.exe_dir else d
        jobs = []
        if not a.exe_dir:
            jobs += [lambda n=n: build(n, d) for n in a.renderers]
        before = {}
        if a.before_commit:
            wt = d / "before-src"
            subprocess.run(["git", "worktree", "add", "--detach", str(wt), a.before_commit], cwd=ROOT,
                           check=True, capture_output=True)
            jobs += [lambda n=n: build(n, d, wt, ("",), "_before") for n in a.renderers]
            before = {n: d / (n + "_before") for n in a.renderers}
        elif a.before:
            before = {n: a.before.resolve() / n for n in a.renderers}
        try:
            with ThreadPoolExecutor(os.cpu_count() or 1) as pool:
                list(pool.map(lambda j: j(), jobs))
        finally:
            if a.before_commit:
                subprocess.run(["git", "worktree", "remove", "--force", str(d / "before-src")], check=False, cwd=ROOT)
        print(f"{a.res}x{a.res} images, CPU time of -n 1 runs, median of {a.repeat}; "
              "differing: pixels with max_c |float - double| > 0.01")
        head = f"{'renderer':22s} {'differing':>10s} {'float':>8s} {'double':>8s} {'f/d':>6s}"
        if before:
            head += f" {'before:diff':>11s} {'time':>8s} {'now/before':>10s}"
        print(head)
        for name in a.renderers:
            exes = {"": exe_dir / name, "_d": exe_dir / (name + "_d")}
            if before:
                exes["_b"] = before[name]
            runs: dict[str, list[float]] = {suf: [] for suf in exes}
            for _ in range(a.repeat):          # interleaved, so that load drifts hit all
                for suf, exe in exes.items():
                    cmd = [str(exe), *renderer_args(name, a.res), "-o", f"out{suf}.nrrd", "-n", "1"]
                    runs[suf].append(cpu_run(cmd, d))
            times = {suf: statistics.median(r) for suf, r in runs.items()}
            frac = differing(d / "out.nrrd", d / "out_d.nrrd")
            line = (f"{name:22s} {100 * frac:9.3f}% {times['']:7.3f}s {times['_d']:7.3f}s "
                    f"{times[''] / times['_d']:6.2f}")
            if before:
                fb = differing(d / "out_b.nrrd", d / "out_d.nrrd")
                line += f" {100 * fb:10.3f}% {times['_b']:7.3f}s {times[''] / times['_b']:10.2f}"
            print(line, flush=True)


if __name__ == "__main__":
    main()
