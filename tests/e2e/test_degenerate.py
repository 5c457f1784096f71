"""Where feature methods fail: every feature renderer of programs/paper/ on fields
with zero gradients, zero or singular Hessians, repeated eigenvalues and umbilic
points writes finite images (never a NaN pixel), in float, the default precision.

The causes found and fixed (docs/design.md, "Numerical decisions"):
* a sample exactly on the feature has step 0, and the renderers shade with
  normalize(step): normalize(0) is now the zero vector (the original: NaN);
* an undefined feature step (0/0) fed clamp(0, 1, NaN) = NaN into the opacity:
  clamp now maps NaN to its lower bound, so the renderer skips the sample;
* the 3x3 inverse by Cayley-Hamilton (the original's) cancels catastrophically
  when one Hessian eigenvalue is tiny (a cylinder's axis, a saddle's origin) and
  gave inv = 0 there, hence a step of exactly 0 at full opacity: inv is now the
  cofactor adjugate over the determinant;
* on an axis-aligned superquadric the crease renderer (Sec. 5.3) reaches umbilic
  points (k1 = k2), where G - k2 P = 0, collspan returns normalize(0) and the
  crease step is 0/0."""

from __future__ import annotations

import nrrd
import numpy as np
import pytest

from dcc.data import synth
from tests.e2e.conftest import ROOT

PAPER = ROOT / "programs" / "paper"
SHAPE, H = (32, 32, 32), 0.06

SCALAR = {
    "gauss": lambda p: np.exp(-np.sum(p ** 2, -1) / 0.18),        # ∇F = 0 and λ0 = λ1 = λ2 at 0
    "cylinder": lambda p: np.exp(-(p[..., 0] ** 2 + p[..., 1] ** 2) / 0.1),  # singular H on the axis
    "linear": lambda p: p[..., 0] + 0.5 * p[..., 1],               # H = 0 everywhere
    "constant": lambda p: 0 * p[..., 0],                          # ∇F = 0 everywhere
    "saddle": lambda p: p[..., 0] ** 2 - p[..., 1] ** 2,           # singular H, ∇F = 0 at 0
    "superquadric": lambda p: (np.abs(p[..., 0]) ** 2.5 + np.abs(p[..., 1]) ** 2.5
                               + np.abs(p[..., 2]) ** 2.5) ** 0.4,   # umbilic points, flat regions
}
VECTOR = {
    "rotation": lambda p: np.stack([-p[..., 1], p[..., 0], 0 * p[..., 0]], -1),   # J constant: ∇Q = 0
    "zero": lambda p: 0 * p,                                                       # |V| = 0
}
FIG2 = "-camEye 3 2 1.5 -camDepth 2 -camFOV 30 -imgRes 24 -rayStep 0.02 -thick 0.05 -v0 0.5".split()
APPA = ("-camEye 3 2 1.5 -camAt 0 0 0 -camUp 0 0 1 -camNear -1 -camFar 1 -camFOV 30 -iresU 24 -iresV 24 "
        "-rayStep 0.02 -refStep 0.02 -thick 0.05 -fStrTh 0 -maxAlpha 1 -isoval 0.5").split()
RENDERERS = {  # program: (image input, arguments, volumes)
    "fig2": ("vol", FIG2, SCALAR), "sec41_critical": ("vol", FIG2, SCALAR),
    "sec41_ridge_surface": ("vol", FIG2, SCALAR), "sec41_ridge_line": ("vol", FIG2, SCALAR),
    "appA": ("vol", APPA, SCALAR), "sec52_mode": ("img", APPA, SCALAR), "sec53_crease": ("img", APPA, SCALAR),
    "sec54_q": ("img", APPA, VECTOR), "sec54_sh": ("img", APPA, VECTOR),
}


@pytest.fixture(scope="module")
def volumes(tmp_path_factory):
    d = tmp_path_factory.mktemp("degenerate")
    for name, f in {**SCALAR, **VECTOR}.items():
        synth.write_nrrd(synth.sample(f, SHAPE, H, None, (0, 0, 0)), d / f"{name}.nrrd")
    nrrd.write(str(d / "cmap.nrrd"), np.ones((3, 8), np.float32),
               {"kinds": ["3-vector", "domain"], "spacings": [np.nan, 1 / 7.0]}, index_order="F")
    return d


@pytest.mark.parametrize("prog", sorted(RENDERERS))
def test_renderers_write_no_nan_pixels(volumes, prog):
    from tests.e2e.conftest import Compiled, dcc
    vin, args, vols = RENDERERS[prog]
    r = dcc(PAPER / f"{prog}.diderot", "-o", volumes / prog)
    assert r.returncode == 0, r.stderr
    exe = Compiled(volumes / prog, volumes)
    extra = [] if prog.startswith(("fig2", "sec41")) else ["-cmap", "cmap.nrrd"]
    for v in vols:
        exe.run(*args, *extra, f"-{vin}", f"{v}.nrrd", "-o", f"{prog}-{v}.nrrd")
        img = exe.output(f"{prog}-{v}.nrrd")
        assert np.isfinite(img).all(), (prog, v, int((~np.isfinite(img)).sum()))


def test_normalize_clamp_and_inverse_at_degeneracies(compile_program):
    """normalize(0) = 0, clamp(lo, hi, NaN) = lo, and inv of a nearly singular
    matrix (eigenvalues 0.27, -0.02, 1.6e-8) as accurate as numpy's."""
    exe = compile_program("""
input tensor[3,3] M ("matrix");
input real neg ("a negative number") = -1;
strand s(int i) {
  output vec3 n = normalize([0.0, 0.0, 0.0]);
  output vec3 m = normalize([3.0, 0.0, 4.0]);
  output real c = clamp(0.0, 1.0, sqrt(neg));
  output tensor[3,3] r = inv(M);
  update { stabilize; }
}
initially [ s(i) | i in 0..0 ];
""", "degen")
    M = np.array([[0.123447254, 0.144602776, 0], [0.144602776, 0.123937145, 0], [0, 0, 1.61687943e-08]])
    exe.run("-M", *(repr(float(x)) for x in M.ravel()), "-o-n", "n.nrrd", "-o-m", "m.nrrd", "-o-c", "c.nrrd", "-o-r", "r.nrrd")
    assert list(exe.output("n.nrrd").ravel()) == [0, 0, 0]
    assert np.allclose(exe.output("m.nrrd").ravel(), [0.6, 0, 0.8])
    assert float(exe.output("c.nrrd").ravel()[0]) == 0.0
    want = np.linalg.inv(M.astype(np.float32).astype(np.float64))
    np.testing.assert_allclose(exe.output("r.nrrd").reshape(3, 3), want, rtol=1e-5, atol=1e-5 * abs(want).max())
