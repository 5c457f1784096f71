"""Derived fields through the whole pipeline (symbolic derivative rules, EIN fusion,
probe expansion) against formulas evaluated on the numpy probe oracle.

* ∇(F·F) = 2F∇F and the Laplacian trace(∇⊗∇F) for a scalar field;
* the Jacobian ∇⊗a of a vector field;
* Appendix C: ∇P for P = (a/|a|)•(b/|b|), against the paper's formula (27)
  ∇P = (a•∇⊗b + b•∇⊗a − (a•b)(a•∇⊗a/(a•a) + b•∇⊗b/(b•b))) / (|a||b|).
"""

from __future__ import annotations

import numpy as np
import pytest

from dcc.data import synth
from tests.oracles.probe_np import load_nrrd_world, probe_derivs

PROG = """
input image(3)[] img ("scalar volume");
input image(3)[3] A ("vector volume a");
input image(3)[3] B ("vector volume b");
input vec3 org ("first position");
field#4(3)[] F = bspln5 ⊛ img;
field#2(3)[3] a = bspln3 ⊛ A;
field#2(3)[3] b = bspln3 ⊛ B;
field#2(3)[] P = (a/|a|) • (b/|b|);
field#4(3)[] FF = F*F;
strand s(int i, int j) {
  output vec3 x = org + [0.07*real(i), 0.05*real(j), 0.03*real(i+j)];
  output vec3 gff = ∇FF(x);
  output real lap = trace(∇⊗∇F(x));
  output tensor[3,3] jac = ∇⊗a(x);
  output vec3 gp = ∇P(x);
  update { stabilize; }
}
initially [ s(i, j) | j in 0..3, i in 0..4 ];
"""


def vector_volume(seed: int) -> synth.Volume:
    rng = np.random.default_rng(seed)
    R = synth.rotation_matrix([0.2, 1.0, -0.4], 0.5)
    directions, origin = synth.centered_orientation((18, 18, 18), (0.1, 0.11, 0.09), R)
    x = synth.grid_positions((18, 18, 18), directions, origin)
    k = rng.normal(size=(3, 3))
    data = np.stack([np.sin(x @ k[c]) + 1.5 * (c == seed % 3) for c in range(3)], axis=-1)
    return synth.Volume(data.astype(np.float32), directions, origin)


@pytest.mark.parametrize("double", [False, True], ids=["float", "double"])
def test_derived_fields_match_formulas(compile_program, tmp_path, double):
    paths = {}
    R = synth.rotation_matrix([1.0, 0.3, 0.2], 0.3)
    vols = {"img": synth.polynomial({(2, 0, 0): 0.7, (0, 1, 1): -0.4, (0, 0, 3): 0.2, (1, 1, 1): 0.3},
                                    shape=(18, 18, 18), spacing=0.1, rotation=R),
            "A": vector_volume(1), "B": vector_volume(2)}
    for name, vol in vols.items():
        paths[name] = tmp_path / f"{name}.nrrd"
        synth.write_nrrd(vol, paths[name])
    exe = compile_program(PROG, double=double)
    exe.run("-img", paths["img"], "-A", paths["A"], "-B", paths["B"], "-org", -0.2, -0.15, -0.1,
            *[a for n in ("x", "gff", "lap", "jac", "gp") for a in (f"-o-{n}", f"{n}.nrrd")])
    x = exe.output("x.nrrd").reshape(-1, 3).astype(np.float64)

    d, M, t = load_nrrd_world(paths["img"])
    f, g, h = probe_derivs(d, M, t, "bspln5", x, max_deriv=2)
    da, Ma, ta = load_nrrd_world(paths["A"])
    av, aj = probe_derivs(da, Ma, ta, "bspln3", x, max_deriv=1)
    db, Mb, tb = load_nrrd_world(paths["B"])
    bv, bj = probe_derivs(db, Mb, tb, "bspln3", x, max_deriv=1)
    # a•∇⊗b: Σ_c a_c J_b[c, :]
    a_jb, b_ja = np.einsum("nc,nci->ni", av, bj), np.einsum("nc,nci->ni", bv, aj)
    a_ja, b_jb = np.einsum("nc,nci->ni", av, aj), np.einsum("nc,nci->ni", bv, bj)
    ab, aa, bb = (av * bv).sum(1), (av * av).sum(1), (bv * bv).sum(1)
    grad_p = (a_jb + b_ja - ab[:, None] * (a_ja / aa[:, None] + b_jb / bb[:, None])) \
        / np.sqrt(aa * bb)[:, None]
    want = {"gff": 2 * f[:, None] * g, "lap": np.trace(h, axis1=1, axis2=2), "jac": aj, "gp": grad_p}
    rtol = 1e-12 if double else 2e-5   # measured: 2e-15 and 2e-6 at most
    for name, w in want.items():
        got = exe.output(f"{name}.nrrd").astype(np.float64).reshape(w.shape)
        assert np.all(np.isfinite(w))
        err = np.max(np.abs(got - w)) / np.max(np.abs(w))
        assert err <= rtol, (name, err)
