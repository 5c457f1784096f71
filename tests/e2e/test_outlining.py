"""Outlined user functions (dcc.highir.from_ast.plan_outlining) compute what the
inlined ones do, against the analytic derivatives of a cubic: c4hexic reproduces
cubics exactly, and at spacing 1/8 the samples of this cubic are exact in float32,
so in double the probes are exact to rounding.

A function that probes a field and that the strand methods call at two or more
places becomes one C function (`dcc_fn_<name>`); calls with equal arguments are
one call; functions that probe nothing, or are called once, are inlined.
"""

from __future__ import annotations

import subprocess

import nrrd
import numpy as np

from dcc.data import synth
from tests.e2e.conftest import ROOT, dcc

H = 0.125
SHAPE = (16, 16, 16)


def cubic(p):
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    return x - 2 * y * y + x * y * z + 0.5 * z ** 3


def cubic_hess(p):
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    h = np.zeros(p.shape[:-1] + (3, 3))
    h[..., 1, 1] = -4
    h[..., 2, 2] = 3 * z
    h[..., 0, 1] = h[..., 1, 0] = z
    h[..., 0, 2] = h[..., 2, 0] = y
    h[..., 1, 2] = h[..., 2, 1] = x
    return h


PROGRAM = """
input image(3)[] img ("volume") = image("f.nrrd");
field#4(3)[] F = c4hexic ⊛ clamp(img);

function tensor[3,3] hess(vec3 x) = ∇⊗∇F(x);
function real mag(vec3 x) {          // early return, and a local
  real v = F(x);
  if (v > 0) { return v; }
  return -v;
}
function bool above(vec3 x, real t) = F(x) > t;
function int side(vec3 x) = 1 if F(x) > 0 else -1;
function real twice(real a) = 2*a;   // probes nothing: inlined
function vec3 grad(vec3 x) = ∇F(x);  // called once: inlined

strand s(int i) {
  vec3 p0 = [-0.3 + 0.05*real(i), 0.2, -0.1];
  vec3 p1 = [0.1, -0.25 + 0.04*real(i), 0.3];
  output tensor[3,3] h0 = zeros[3,3];
  output tensor[3,3] h1 = zeros[3,3];
  output real m = 0;
  output int sd = 0;
  output vec3 g = [0,0,0];
  output real t = 0;
  update {
    h0 = hess(p0);
    h1 = hess(p1) + hess(p0) - hess(p0);
    m = mag(p0) + twice(mag(p1));
    if (above(p0, 0.0) && !above(p1, 0.0)) { sd = 10; }
    sd += side(p0) + 3*side(p1);
    g = grad(p1);
    t = twice(1.5);
    stabilize;
  }
}
initially [ s(i) | i in 0..9 ];
"""


def test_outlined_functions_compute_the_analytic_values(tmp_path):
    vol = synth.sample(cubic, SHAPE, H, None, (0, 0, 0))
    synth.write_nrrd(vol, tmp_path / "f.nrrd")
    (tmp_path / "p.diderot").write_text(PROGRAM)
    r = dcc(tmp_path / "p.diderot", "-o", tmp_path / "p", "--double", "--check-ir",
            "--emit-c", tmp_path / "p.c", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    c = (tmp_path / "p.c").read_text()
    for f in ("hess", "mag", "above", "side"):
        assert f"void dcc_fn_{f}(" in c, f
    assert "dcc_fn_twice" not in c and "dcc_fn_grad" not in c
    update = c[c.index("dcc_ctx *X)\n{", c.index("DCC_FN int dcc_strand_update(const", c.index("dcc_fn_side(") + 1)):]
    update = update[:update.index("\n}\n")]
    assert update.count("dcc_fn_hess(G, X") == 2          # hess(p0) three times: one call
    outs = ["h0", "h1", "m", "sd", "g", "t"]
    run = subprocess.run(
        [str(tmp_path / "p"), *[a for n in outs for a in (f"-o-{n}", f"{n}.nrrd")]],
        cwd=tmp_path, capture_output=True, text=True, timeout=60, check=False)
    assert run.returncode == 0, run.stderr
    got = {n: nrrd.read(str(tmp_path / f"{n}.nrrd"), index_order="C")[0] for n in outs}
    i = np.arange(10)
    p0 = np.stack([-0.3 + 0.05 * i, np.full(10, 0.2), np.full(10, -0.1)], -1)
    p1 = np.stack([np.full(10, 0.1), -0.25 + 0.04 * i, np.full(10, 0.3)], -1)
    np.testing.assert_allclose(got["h0"].reshape(10, 3, 3), cubic_hess(p0), atol=1e-9)
    np.testing.assert_allclose(got["h1"].reshape(10, 3, 3), cubic_hess(p1), atol=1e-9)
    f0, f1 = cubic(p0), cubic(p1)
    np.testing.assert_allclose(got["m"].reshape(10), np.abs(f0) + 2 * np.abs(f1), atol=1e-9)
    sd = np.where((f0 > 0) & ~(f1 > 0), 10, 0) + np.where(f0 > 0, 1, -1) + 3 * np.where(f1 > 0, 1, -1)
    assert (got["sd"].reshape(10) == sd).all()
    assert len(set(np.sign(f0))) == len(set(np.sign(f1))) == 2      # both branches are taken
    x, y, z = p1.T
    np.testing.assert_allclose(got["g"].reshape(10, 3), np.stack([1 + y * z, -4 * y + x * z, x * y + 1.5 * z * z], -1),
                               atol=1e-9)
    assert (got["t"] == 3.0).all()


def test_appendix_b_outlines_its_feature_functions(tmp_path):
    """Appendix B calls fStep at six places and posTest at three: each is one C
    function, so the update method is a fraction of its inlined size."""
    r = dcc(ROOT / "programs/paper/appB.diderot", "-o", tmp_path / "b", "--double", "--emit-c", tmp_path / "b.c",
            "--stats")
    assert r.returncode == 0, r.stderr
    c = (tmp_path / "b.c").read_text()
    for f in ("fStep", "posTest", "fPerp"):
        assert f"void dcc_fn_{f}(" in c, f
    # phi (no probe) and fStrength (called only from posTest) are inlined
    assert "dcc_fn_phi" not in c and "dcc_fn_fStrength" not in c
