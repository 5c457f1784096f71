"""Float that holds up (issue 6): every feature renderer of programs/paper/, built in
float (the default), renders the Möbius data within 0.2% of pixels of its own
--double build (a pixel differs when some rgba channel differs by more than 0.01).

The double build is the reference: the same program, inputs and operation order,
with 53-bit instead of 24-bit reals.  Before dcc evaluated normalizing formulas
and accumulated ray state in double (dcc.lowir.wide, dcc.lowir.widen_state;
docs/design.md, "Numerical decisions"), Sec. 5.2's Hessian-mode renderer differed
in 10.0% of these pixels and Sujudi-Haimes in 16.5% (bench/bench_float.py, which
also reports the time each costs).  The Sec. 5.4 renderers run on
dcc.data.synth.mobius_flow, the others on the Möbius volume, at the Fig. 2 camera
(fig2, sec41_*) or an Appendix A camera with fStrTh 0 (every sample shaded)."""

from __future__ import annotations

import nrrd
import numpy as np
import pytest

from dcc.data import synth
from tests.e2e.conftest import ROOT, Compiled, dcc

PAPER = ROOT / "programs" / "paper"
RES = 128
RENDERERS = ("fig2", "sec41_critical", "sec41_ridge_surface", "sec41_ridge_line", "appA",
             "sec52_mode", "sec53_crease", "sec54_q", "sec54_sh")


def renderer_args(name: str, res: int) -> list[str]:
    """Fig. 2's camera for fig2/sec41_*, Appendix A's for the rest (fStrTh 0: every sample)."""
    if name.startswith(("fig2", "sec41")):
        return (f"-camEye 4 6 6 -camDepth 3 -camFOV 12 -imgRes {res} -rayStep 0.01 -thick 0.03 "
                "-v0 0.3 -vol mobius.nrrd").split()
    vol = {"appA": "-vol mobius.nrrd -isoval 0.3", "sec53_crease": "-img mobius.nrrd -isoval 0.3",
           "sec54_q": "-img flow.nrrd -isoval 0", "sec54_sh": "-img flow.nrrd -isoval 0"}.get(
        name, "-img mobius.nrrd -isoval 0")
    return (f"-cmap cmap.nrrd -camEye 4 6 6 -camAt 0 0 0 -camUp 0 0 1 -camNear -1.2 -camFar 1.2 "
            f"-camFOV 14 -iresU {res} -iresV {res} -rayStep 0.005 -refStep 0.01 -thick 0.03 "
            f"-maxAlpha 1 -fStrTh 0 {vol}").split()


def write_inputs(d) -> None:
    synth.write_nrrd(synth.mobius(), d / "mobius.nrrd")
    synth.write_nrrd(synth.mobius_flow(), d / "flow.nrrd")
    nrrd.write(str(d / "cmap.nrrd"), np.ones((3, 8), np.float32),
               {"kinds": ["3-vector", "domain"], "spacings": [np.nan, 1 / 7.0]}, index_order="F")


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    d = tmp_path_factory.mktemp("float_accuracy")
    write_inputs(d)
    return d


def differing_fraction(a: np.ndarray, b: np.ndarray) -> float:
    """Fraction of pixels (axis 0 = rgba) where some channel differs by more than 0.01."""
    return float(np.mean(np.abs(a.astype(np.float64) - b.astype(np.float64)).max(axis=0) > 0.01))


@pytest.mark.parametrize("prog", RENDERERS)
def test_float_build_matches_double_build(inputs, prog):
    images = {}
    for suffix, extra in (("", ()), ("_d", ("--double",))):
        exe = inputs / f"{prog}{suffix}"
        r = dcc(PAPER / f"{prog}.diderot", "-o", exe, *extra)
        assert r.returncode == 0, r.stderr
        out = f"{prog}{suffix}.nrrd"
        Compiled(exe, inputs).run(*renderer_args(prog, RES), "-o", out, "-n", "2")
        images[suffix] = nrrd.read(str(inputs / out))[0]
    f, d = images[""], images["_d"]
    assert f.dtype == np.float32 and d.dtype == np.float64 and f.shape == d.shape == (4, RES, RES)
    assert np.isfinite(f).all() and np.isfinite(d).all()
    # the scene shows the feature: a renderer that draws nothing would pass trivially
    assert np.mean(d[3] > 0.05) > 0.01, "the double image is (nearly) empty"
    frac = differing_fraction(f, d)
    assert frac <= 0.002, f"{prog}: {100 * frac:.3f}% of pixels differ by more than 0.01"
