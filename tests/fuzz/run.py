"""Differential check of one generated program: data, float and double builds, oracle.

`check_program(prog, workdir)` writes the program's images (random samples, the
program's orientation) and positions as NRRD files, compiles the program with
`--check-ir` in float and in double (in process, through dcc.driver), runs both,
and compares every output of every strand with the oracle (tests/fuzz/oracle.py):
double to RTOL_DOUBLE·max(1, mag), float to RTOL_FLOAT·max(1, mag), and float
against double to RTOL_FLOAT·max(1, mag), ints exactly, NaN where the oracle says
NaN.  It returns a `Report`; a compiler failure of any kind is a finding too.
"""

from __future__ import annotations

import os
import subprocess
import sys
import traceback
from dataclasses import dataclass, field
from pathlib import Path

import nrrd
import numpy as np

from tests.oracles.probe_np import load_nrrd_world

from .gen import Program
from .oracle import Oracle, StrandFragile
from .text import program_text

ROOT = Path(__file__).resolve().parents[2]
RTOL_DOUBLE = 1e-9
RTOL_FLOAT = 2e-4
FLOAT_MAX_MAG = 1e30    # values whose computation went beyond this are compared in double only
KINDS = {(2,): "2-vector", (3,): "3-vector", (2, 2): "2d-matrix", (3, 3): "3d-matrix"}


@dataclass
class Report:
    compared: int = 0          # output values compared (per strand, per output, per build)
    fragile: int = 0           # values left out (near a tie)
    strands: int = 0
    findings: list[str] = field(default_factory=list)


def write_inputs(prog: Program, work: Path, seed: int) -> tuple[dict, list]:
    """Image files and (collections) the positions file; returns the oracle's images and positions."""
    rng = np.random.default_rng(seed)
    d = prog.dim
    images = {}
    for im in prog.images:
        comps = int(np.prod(im.shape)) if im.shape else 0
        shape = ((comps,) if comps else ()) + tuple(prog.sizes)
        arr = rng.uniform(-1, 1, size=shape).astype(np.float32)
        dirs = [list(r) for r in prog.directions]
        hdr = {"space dimension": d, "space origin": np.array(prog.origin),
               "space directions": ([[np.nan] * d] if comps else []) + dirs,
               "kinds": ([KINDS[im.shape]] if comps else []) + ["space"] * d}
        path = work / f"{im.name}.nrrd"
        nrrd.write(str(path), arr, hdr)
        images[im.name] = load_nrrd_world(path)
    positions = []
    if not prog.grid:
        A = np.array(prog.directions).T
        for _ in range(prog.count):
            u = [rng.uniform(2.2, n - 3.2) for n in prog.sizes]
            positions.append(np.array(prog.origin) + A @ np.array(u))
        nrrd.write(str(work / "ipos.nrrd"), np.array(positions).T.astype(np.float64))
    return images, positions


def expected(prog: Program, images: dict, positions: list) -> tuple[list, int]:
    """Per strand that survives: its outputs (None where the strand was left out)."""
    oracle = Oracle(prog, images, {n: v for n, _, v in prog.inputs})
    out, dropped = [], 0
    for i in range(prog.count):
        try:
            with np.errstate(all="ignore"):
                r = oracle.run_strand(i, positions[i] if positions else None)
        except StrandFragile:
            r, dropped = "fragile", dropped + 1
        if r is not None:
            out.append(r)
    return out, dropped


def compile_and_run(prog: Program, work: Path, double: bool,
                    again: bool = False) -> tuple[dict | None, str | None]:
    """Build (in process) and run; (outputs by name, None) or (None, what went wrong).
    `again`: compile again in another process with another hash seed: the same C text."""
    from dcc.diagnostics import CompileError
    from dcc.driver import PhaseFailure, compile_program
    from dcc.options import Options
    src = work / "prog.diderot"
    exe = work / ("prog_d" if double else "prog_f")
    try:
        res = compile_program(Options(source=str(src), output=str(exe), check_ir=True, double=double))
        if again and _c_text_elsewhere(src, double) != res["c"]:
            return None, "nondeterministic: another process (PYTHONHASHSEED=12345) emitted other C text"
    except CompileError as e:
        return None, f"rejected ({'double' if double else 'float'}): {[d.message for d in e.diags]}"
    except PhaseFailure as f:
        return None, f"internal error in {f.phase}: {type(f.err).__name__}: {f.err}"
    except Exception:  # noqa: BLE001 - a traceback is a finding
        return None, "traceback: " + traceback.format_exc(limit=4)
    tag = "d" if double else "f"
    names = [n for n, _, _, o in prog.state if o]
    args = [a for im in prog.images for a in (f"-{im.name}", f"{im.name}.nrrd")]
    args += [a for n, _, v in prog.inputs for a in (f"-{n}", repr(v))]
    args += ["-ipos", "ipos.nrrd"] if not prog.grid else []
    args += [a for n in names for a in (f"-o-{n}", f"{n}.{tag}.nrrd")]
    r = subprocess.run([str(exe), "-n", "1", *args], cwd=work, capture_output=True, text=True, timeout=120,
                       check=False)
    if r.returncode != 0:
        return None, f"run failed ({tag}, {r.returncode}): {r.stderr.strip()[:400]}"
    outs = {}
    for n in names:
        data, _ = nrrd.read(str(work / f"{n}.{tag}.nrrd"), index_order="C")
        outs[n] = np.asarray(data, dtype=np.float64)
    return outs, None


def _c_text_elsewhere(src: Path, double: bool) -> str:
    out = src.with_suffix(".again.c")
    env = {**os.environ, "PYTHONHASHSEED": "12345"}
    subprocess.run([sys.executable, "-m", "dcc", str(src), "--emit-c", str(out), *(["--double"] if double else [])],
                   cwd=ROOT, env=env, capture_output=True, timeout=300, check=False)
    return out.read_text() if out.exists() else ""


def _close(got, want, tol: float) -> bool:
    got, want = np.asarray(got, dtype=np.float64), np.asarray(want, dtype=np.float64)
    if got.shape != want.shape:
        return False
    nan = np.isnan(want)
    return bool(np.array_equal(nan, np.isnan(got)) and np.all(np.abs(got[~nan] - want[~nan]) <= tol))


def check_program(prog: Program, work: Path, seed: int = 0, text: str | None = None,
                  determinism: bool = False) -> Report:
    """`text`: compile this instead of the program's own text (to test the harness)."""
    rep = Report()
    work.mkdir(parents=True, exist_ok=True)
    (work / "prog.diderot").write_text(program_text(prog) if text is None else text)
    images, positions = write_inputs(prog, work, seed)
    want, dropped = expected(prog, images, positions)
    if dropped and _dies(prog.update):   # which strands a fragile one would leave is unknown
        want = None
    rep.strands = len(want or [])
    builds = {}
    for double in (False, True):
        outs, err = compile_and_run(prog, work, double, determinism and not double)
        if err:
            rep.findings.append(err)
            return rep
        builds[double] = outs
    if want is None:
        rep.fragile += 1
        return rep
    for name, ty, _, is_out in prog.state:
        if not is_out:
            continue
        got_f, got_d = builds[False][name], builds[True][name]
        if len(got_f) != len(want) or len(got_d) != len(want):
            rep.findings.append(f"{name}: {len(got_d)} strands written, the oracle has {len(want)}")
            continue
        for s, w in enumerate(want):
            if w == "fragile":
                continue
            val, mag, fragile = w[name]
            if fragile:
                rep.fragile += 1
                continue
            scale = max(1.0, mag)
            shape = np.shape(val)
            gf, gd = got_f[s].reshape(shape), got_d[s].reshape(shape)
            exact = ty == ("int",)
            in_float = exact or mag < FLOAT_MAX_MAG    # else float may overflow on the way
            rep.fragile += not in_float
            for tag, got, tol in (("double", gd, 0 if exact else RTOL_DOUBLE * scale),
                                  ("float", gf, 0 if exact else RTOL_FLOAT * scale)):
                if tag == "float" and not in_float:
                    continue
                rep.compared += 1
                if not _close(got, val, tol):
                    rep.findings.append(f"{name} strand {s} ({tag}): got {got.tolist()}, want "
                                        f"{np.asarray(val).tolist()} (tol {tol:.3g})")
            if in_float and not _close(gf, gd, 0 if exact else RTOL_FLOAT * scale):
                rep.findings.append(f"{name} strand {s}: float {gf.tolist()} vs double {gd.tolist()}")
    return rep


def _dies(body) -> bool:
    return any(s.kind == "die" or _dies(s.then) or _dies(s.other) for s in body)
