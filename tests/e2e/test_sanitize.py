"""Sanitizer builds (`dcc --sanitize=address,undefined`, `--sanitize=thread`): the
program and the runtime compiled with the C compiler's sanitizers, every finding fatal.

A reduced set that covers each code path of the generated code and the runtime runs in
the default suite: short-vector probes (Fig. 2, bspln3), array probes of a vector image
(Sec. 5.4 Q, c4hexic), wide formulas (Sec. 5.2 mode), the eigensolver (Sec. 4.1 ridge
lines), Appendix A's colormap and root refinement, and the particle runtime (Appendix B:
new/die, sphere() queries, the k-d tree; D.2 with NaN positions among its points).  Each
run must report nothing, exit 0 and write the same bytes as the unsanitized build.
The whole end-to-end suite under sanitizers: `DCC_SANITIZE=address,undefined python3 -m
pytest tests/e2e` (every executable the tests build is then sanitized)."""

from __future__ import annotations

import subprocess

import nrrd
import numpy as np
import pytest

from dcc.data import points, synth
from tests.e2e.conftest import ROOT, dcc, sanitizer_findings
from tests.e2e.test_float_accuracy import renderer_args, write_inputs

PAPER = ROOT / "programs" / "paper"


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    d = tmp_path_factory.mktemp("sanitize")
    write_inputs(d)
    synth.write_nrrd(synth.sphere(), d / "sphere.nrrd")
    points.write_seeds(d / "sphere.nrrd", d / "ipos.nrrd", 60, seed=5, double=True)
    pts = np.random.default_rng(2).uniform(-1, 1, (40, 3))
    pts[[3, 17]] = np.nan
    nrrd.write(str(d / "pts.nrrd"), pts.T.astype(np.float32), index_order="F")
    return d


def build(d, prog: str, *extra: str):
    exe = d / (prog + "".join(e.replace("=", "_").replace(",", "_").strip("-") for e in extra))
    r = dcc(PAPER / f"{prog}.diderot", "-o", exe, *extra)
    assert r.returncode == 0, r.stderr
    return exe


def run(d, exe, args: list[str], out: str, workers: int = 2, env: dict | None = None):
    r = subprocess.run([str(exe), *args, "-o", out, "-n", str(workers)], cwd=d, capture_output=True,
                       text=True, timeout=600, check=False, env=env)
    found = sanitizer_findings(r.stderr)
    assert r.returncode == 0 and not found, f"{exe.name}: rc {r.returncode}, {found}\n{r.stderr[-3000:]}"
    return (d / out).read_bytes()


CASES = {
    "fig2": (renderer_args("fig2", 24), ()),
    "appA": (renderer_args("appA", 16), ()),
    "sec41_ridge_line": (renderer_args("sec41_ridge_line", 16), ()),
    "sec52_mode": (renderer_args("sec52_mode", 12), ()),
    "sec54_q": (renderer_args("sec54_q", 12), ()),
    "appB": ("-vol sphere.nrrd -ipos ipos.nrrd -isoval 0.5 -fStrTh 0.01 -tipd 0.15 -fsEps 0.05".split(),
             ("--double",)),
    "appD2": ("-ipos pts.nrrd -rad 0.4".split(), ()),
}


@pytest.mark.parametrize("prog", sorted(CASES))
def test_address_and_undefined_sanitizers_find_nothing(inputs, prog):
    args, extra = CASES[prog]
    plain = run(inputs, build(inputs, prog, *extra), args, f"{prog}.nrrd")
    exe = build(inputs, prog, *extra, "--sanitize=address,undefined")
    syms = subprocess.run(["nm", "-D", str(exe)], capture_output=True, text=True, check=True).stdout
    assert "__asan_init" in syms and "__ubsan_handle" in syms     # really instrumented
    assert run(inputs, exe, args, f"{prog}-asan.nrrd") == plain


@pytest.mark.parametrize("prog", ["fig2", "appB"])
def test_thread_sanitizer_finds_no_race_with_two_workers(inputs, prog):
    args, extra = CASES[prog]
    plain = run(inputs, build(inputs, prog, *extra), args, f"{prog}.nrrd")
    exe = build(inputs, prog, *extra, "--sanitize=thread")
    syms = subprocess.run(["nm", "-D", str(exe)], capture_output=True, text=True, check=True).stdout
    assert "__tsan_init" in syms
    assert run(inputs, exe, args, f"{prog}-tsan.nrrd", workers=2) == plain


def test_sanitize_mistakes_are_usage_errors(tmp_path):
    for bad, why in (("memory", "--sanitize takes"), ("address,thread", "--sanitize takes")):
        r = dcc(PAPER / "fig2.diderot", "-o", tmp_path / "x", f"--sanitize={bad}")
        assert r.returncode == 1 and why in r.stderr and "Traceback" not in r.stderr
    r = dcc(PAPER / "fig2.diderot", "--library", "-o", tmp_path / "lib" / "fig2", "--sanitize=address")
    assert r.returncode == 1 and "executables only" in r.stderr
