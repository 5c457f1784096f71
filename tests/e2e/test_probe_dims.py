"""Probes of 2-D images (value, gradient, Hessian; rotated, anisotropic) and of a
1-D vector-valued colormap with border control, against numpy."""

from __future__ import annotations

import nrrd
import numpy as np

from tests.oracles.probe_np import load_nrrd_world, probe_derivs

PROG = """
input image(2)[] img ("2-D image");
input image(1)[3] cm ("1-D colormap");
field#2(2)[] F = bspln3 ⊛ img;
field#0(1)[3] C = tent ⊛ clamp(cm);
strand s(int i, int j) {
  output vec2 x = [0.11*real(i) - 0.3, 0.07*real(j) - 0.2];
  output real v = F(x);
  output vec2 g = ∇F(x);
  output tensor[2,2] h = ∇⊗∇F(x);
  output real p = 0.13*real(i) - 0.6 + 0.2*real(j);
  output vec3 c = C(p);
  update { stabilize; }
}
initially [ s(i, j) | j in 0..4, i in 0..5 ];
"""


def test_2d_and_1d_probes(compile_program, tmp_path):
    rng = np.random.default_rng(3)
    A = np.array([[np.cos(0.4), -np.sin(0.4)], [np.sin(0.4), np.cos(0.4)]]) @ np.diag([0.05, 0.07])
    img = tmp_path / "img2.nrrd"
    nrrd.write(str(img), rng.normal(size=(24, 20)).astype(np.float32),
               {"space dimension": 2, "space directions": A.T, "space origin": np.array([-0.6, -0.5]),
                "kinds": ["space", "space"]})
    cmap = rng.uniform(size=(3, 16)).astype(np.float32)
    cm = tmp_path / "cm.nrrd"
    nrrd.write(str(cm), cmap, {"space dimension": 1, "space directions": [[np.nan], [0.05]],
                               "space origin": [-0.4], "kinds": ["3-vector", "space"]})
    exe = compile_program(PROG, double=True)
    exe.run("-img", img, "-cm", cm, *[a for n in "xvghpc" for a in (f"-o-{n}", f"{n}.nrrd")])
    x = exe.output("x.nrrd").reshape(-1, 2)
    data, M, t = load_nrrd_world(img)
    want = probe_derivs(data, M, t, "bspln3", x, max_deriv=2)
    for name, w in zip("vgh", want):
        got = exe.output(f"{name}.nrrd").reshape(w.shape)
        assert np.array_equal(np.isnan(got), np.isnan(w)), name   # the same positions are outside
        assert np.any(np.isnan(w)) and np.any(np.isfinite(w))
        ok = np.isfinite(w)
        assert np.max(np.abs(got[ok] - w[ok])) <= 1e-12 * np.max(np.abs(w[ok])), name
    # tent with clamp: linear interpolation between clamped neighbours, index = (p + 0.4)/0.05
    p = exe.output("p.nrrd").reshape(-1)
    xi = (p + 0.4) / 0.05
    n = np.floor(xi).astype(int)
    f = xi - n
    lo, hi = np.clip(n, 0, 15), np.clip(n + 1, 0, 15)
    want_c = (1 - f)[:, None] * cmap[:, lo].T + f[:, None] * cmap[:, hi].T
    assert np.any(xi < 0) and np.any(xi > 15)  # border control is exercised
    np.testing.assert_allclose(exe.output("c.nrrd").reshape(-1, 3), want_c, rtol=0, atol=1e-12)
