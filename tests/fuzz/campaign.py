"""Fuzzing campaigns: generated programs against the oracle, and mutated paper programs.

    python -m tests.fuzz.campaign generate --programs 1000 --seed 0 [--save DIR]
    python -m tests.fuzz.campaign mutate --mutants 100000 --seed 0 --build-every 50 [--save DIR]

`generate` checks program seeds S, S+1, ... (tests/fuzz/run.py: float and double
builds with --check-ir, every output against the numpy oracle); `mutate` runs the
front end on each mutant in process and, for every K-th mutant that type-checks,
the whole pipeline with gcc.  Each prints a progress line now and then, a summary
at the end (counts, findings, time, throughput), and saves each finding's program
and message under --save.  Exit status 1 when anything was found.  Run long
campaigns under `nice -n 19`; the C builds use a private cache ($DCC_CACHE_DIR,
default a temporary directory) whose executables are cleared as it goes.
"""

from __future__ import annotations

import argparse
import os
import random
import shutil
import sys
import tempfile
import time
import traceback
from collections import Counter
from pathlib import Path


def _save(save: Path | None, tag: str, text: str, message: str) -> None:
    if save is None:
        return
    save.mkdir(parents=True, exist_ok=True)
    (save / f"{tag}.diderot").write_text(text)
    (save / f"{tag}.txt").write_text(message + "\n")


def _clear_executables() -> None:
    from dcc.codegen_c.build import cache_dir
    for p in cache_dir().glob("exe-*"):
        p.unlink(missing_ok=True)


def _found(save: Path | None, tag: str, text: str, message: str, what: str) -> None:
    """A finding: saved (program and message) and one line on stderr."""
    _save(save, tag, text, message)
    print(f"{what}: {message[:300]}", file=sys.stderr)


def _progress(k: int, every: int, line: str, quiet: bool) -> None:
    """After every `every` items: the cached executables cleared, a progress line."""
    if k % every == every - 1:
        _clear_executables()
        if not quiet:
            print(f"  {k + 1} {line}", flush=True)


def generate(n: int, seed: int, save: Path | None, max_exprs: int, quiet: bool = False) -> int:
    from .gen import generate as gen
    from .run import check_program
    from .text import program_text
    t0, totals, findings = time.time(), Counter(), 0
    with tempfile.TemporaryDirectory(prefix="dcc-fuzz-") as td:
        for k in range(n):
            s = seed + k
            prog = gen(s, max_exprs)
            work = Path(td) / f"p{s}"
            try:
                rep = check_program(prog, work, s, determinism=k % 5 == 0)
                msgs = rep.findings
                totals.update(compared=rep.compared, fragile=rep.fragile, strands=rep.strands)
            except Exception:  # noqa: BLE001 - an oracle or harness failure is reported too
                msgs = ["harness: " + traceback.format_exc(limit=5)]
            if msgs:
                findings += 1
                _found(save, f"gen-{s}", program_text(prog), "\n".join(msgs), f"seed {s}")
            shutil.rmtree(work, ignore_errors=True)
            _progress(k, 50, f"programs, {findings} with findings, {time.time() - t0:.0f} s", quiet)
    dt = time.time() - t0
    print(f"generated programs: {n} (seeds {seed}..{seed + n - 1}), {totals['strands']} strands, "
          f"{totals['compared']} output values compared, {totals['fragile']} left out near ties; "
          f"programs with findings: {findings}; {dt:.0f} s ({n / dt:.2f} programs/s)")
    return 1 if findings else 0


def mutate(n: int, seed: int, build_every: int, save: Path | None, quiet: bool = False) -> int:
    from .mutate import check_mutant, mutant
    rng = random.Random(seed)
    t0, outcomes, findings, typed = time.time(), Counter(), 0, 0
    with tempfile.TemporaryDirectory(prefix="dcc-mut-") as td:
        path = Path(td) / "m.diderot"
        for k in range(n):
            name, text = mutant(rng)
            outcome, finding = check_mutant(text, path, build=False)
            if outcome == "checked":
                typed += 1
                if build_every and typed % build_every == 0:
                    outcome, finding = check_mutant(text, path, build=True)
            outcomes[outcome] += 1
            if finding:
                findings += 1
                _found(save, f"mut-{seed}-{k}", text, f"{name}: {finding}", f"mutant {k}")
            _progress(k, 5000, f"mutants, {findings} findings, {time.time() - t0:.0f} s", quiet)
    dt = time.time() - t0
    print(f"mutated programs: {n} (seed {seed}): {outcomes['rejected']} rejected with diagnostics, "
          f"{typed} type-checked, {outcomes['built']} of them built with gcc; findings: {findings}; "
          f"{dt:.0f} s ({n / dt:.1f} mutants/s)")
    return 1 if findings else 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tests.fuzz.campaign", description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="mode", required=True)
    g = sub.add_parser("generate", help="generated programs against the numpy oracle")
    g.add_argument("--programs", type=int, default=100)
    g.add_argument("--max-exprs", type=int, default=12, help="outputs per program (at most)")
    m = sub.add_parser("mutate", help="token mutants of the paper's programs")
    m.add_argument("--mutants", type=int, default=10000)
    m.add_argument("--build-every", type=int, default=50,
                   help="compile every K-th mutant that type-checks with gcc (0: never)")
    for p in (g, m):
        p.add_argument("--seed", type=int, default=0)
        p.add_argument("--save", type=Path, default=None, help="directory for the findings")
        p.add_argument("--quiet", action="store_true")
    a = ap.parse_args(argv)
    own_cache = "DCC_CACHE_DIR" not in os.environ
    if own_cache:
        os.environ["DCC_CACHE_DIR"] = tempfile.mkdtemp(prefix="dcc-fuzz-cache-")
    try:
        if a.mode == "generate":
            return generate(a.programs, a.seed, a.save, a.max_exprs, a.quiet)
        return mutate(a.mutants, a.seed, a.build_every, a.save, a.quiet)
    finally:
        if own_cache:
            shutil.rmtree(os.environ["DCC_CACHE_DIR"], ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
