"""Probes compiled by dcc against an independent numpy implementation of the kernel sums.

Each program outputs the probe position x and F(x), ∇F(x), ∇⊗∇F(x) (as far as
the kernel's continuity allows) on a grid of positions that is not aligned
with the voxels.  The oracle (tests/oracles/probe_np.py) evaluates
Σ V[n+o] Π h^(k)(f − o) from the kernel formulas at the positions the
program actually used, in float64.
"""

from __future__ import annotations

import numpy as np
import pytest

from dcc.data import synth
from tests.oracles.probe_np import load_nrrd_world, probe_derivs

KERNELS = {"tent": 0, "ctmr": 1, "bspln3": 2, "bspln5": 2, "c4hexic": 2}
CONTINUITY = {"tent": 0, "ctmr": 1, "bspln3": 2, "bspln5": 4, "c4hexic": 4}


def probe_program(kernel: str, nderiv: int, guarded: bool = False) -> str:
    """Outputs x, F(x), ∇F(x), ∇⊗∇F(x).  guarded: the probes run in update under
    `if (inside(x, F))`, which compiles to the unchecked (short-vector) load path."""
    exprs = [("real", "v", "F(x)"), ("vec3", "g", "∇F(x)"), ("tensor[3,3]", "h", "∇⊗∇F(x)")][:nderiv + 1]
    if guarded:
        decls = "\n".join(f"  output {t} {n} = {'0' if t == 'real' else 'zeros'};" for t, n, _ in exprs)
        decls = decls.replace("vec3 g = zeros", "vec3 g = [0,0,0]").replace(
            "tensor[3,3] h = zeros", "tensor[3,3] h = [[0,0,0],[0,0,0],[0,0,0]]")
        sets = " ".join(f"{n} = {e};" for _, n, e in exprs)
        body = decls + f"\n  update {{ if (inside(x, F)) {{ {sets} }} stabilize; }}"
    else:
        body = "\n".join(f"  output {t} {n} = {e};" for t, n, e in exprs) + "\n  update { stabilize; }"
    return f"""
input image(3)[] img ("volume");
input vec3 org ("first probe position");
input vec3 step ("position spacing");
field#{CONTINUITY[kernel]}(3)[] F = {kernel} ⊛ img;
strand probe(int i, int j, int k) {{
  output vec3 x = org + [real(i)*step[0], real(j)*step[1], real(k)*step[2]];
{body}
}}
initially [ probe(i, j, k) | k in 0..4, j in 0..5, i in 0..6 ];
"""


def rotated_volume(seed: int = 1) -> synth.Volume:
    """A smooth random-ish volume with a rotated, anisotropic orientation."""
    rng = np.random.default_rng(seed)
    shape = (20, 18, 16)
    R = synth.rotation_matrix([1.0, 2.0, 0.5], 0.7)
    directions = (R @ np.diag([0.11, 0.09, 0.13])).T
    origin = np.array([-1.0, -0.8, -0.9])
    idx = np.stack(np.meshgrid(*[np.arange(n) for n in shape], indexing="ij"), axis=-1)
    x = idx @ directions + origin
    data = np.sin(1.3 * x[..., 0]) * np.cos(0.7 * x[..., 1]) + 0.3 * x[..., 2] ** 2
    data += 0.05 * rng.standard_normal(shape)
    return synth.Volume(data.astype(np.float32), directions, origin)


def run_probe(compile_program, tmp_path, vol, kernel, nderiv, double, guarded=False):
    path = tmp_path / "vol.nrrd"
    synth.write_nrrd(vol, path)
    data, M, t = load_nrrd_world(path)
    center = vol.origin + np.array(vol.data.shape) @ vol.directions / 2
    exe = compile_program(probe_program(kernel, nderiv, guarded), double=double)
    org = center - np.array([0.3, 0.25, 0.2])
    outs = [a for n in "xvgh"[:2 + nderiv] for a in (f"-o-{n}", f"{n}.nrrd")]
    exe.run("-img", path, "-org", *org, "-step", 0.1, 0.1, 0.1, *outs)
    x = exe.output("x.nrrd").reshape(-1, 3).astype(np.float64)
    want = probe_derivs(data, M, t, kernel, x, max_deriv=nderiv)
    got = [exe.output("v.nrrd").reshape(-1)]
    if nderiv >= 1:
        got.append(exe.output("g.nrrd").reshape(-1, 3))
    if nderiv >= 2:
        got.append(exe.output("h.nrrd").reshape(-1, 3, 3))
    return got, want


@pytest.mark.parametrize("guarded", [False, True], ids=["checked", "guarded"])
@pytest.mark.parametrize("double", [False, True], ids=["float", "double"])
@pytest.mark.parametrize("kernel", list(KERNELS))
def test_probe_matches_numpy(compile_program, tmp_path, kernel, double, guarded):
    nderiv = KERNELS[kernel]
    got, want = run_probe(compile_program, tmp_path, rotated_volume(), kernel, nderiv, double, guarded)
    rtol = 1e-11 if double else 1e-5
    for order, (g, w) in enumerate(zip(got, want)):
        assert np.all(np.isfinite(w)), "test positions must be inside the image"
        scale = np.max(np.abs(w))
        err = np.max(np.abs(g.astype(np.float64) - w)) / scale
        assert err <= rtol, (kernel, order, err)


def test_c4hexic_reproduces_cubic(compile_program, tmp_path):
    """c4hexic reconstructs cubics exactly: value, gradient and Hessian to rounding."""
    coeffs = {(3, 0, 0): 0.5, (1, 2, 0): -0.7, (0, 1, 1): 1.1, (0, 0, 2): 0.3, (1, 0, 0): 0.2,
              (0, 0, 0): 0.4}
    R = synth.rotation_matrix([0.3, -1.0, 0.8], 0.4)
    vol = synth.polynomial(coeffs, shape=(16, 16, 16), spacing=(0.1, 0.12, 0.08), rotation=R)
    path = tmp_path / "vol.nrrd"
    synth.write_nrrd(vol, path, encoding="raw")
    exe = compile_program(probe_program("c4hexic", 2), double=True)
    center = vol.origin + np.array(vol.data.shape) @ vol.directions / 2
    exe.run("-img", path, "-org", *(center - 0.3), "-step", 0.1, 0.1, 0.1,
            "-o-x", "x.nrrd", "-o-v", "v.nrrd", "-o-g", "g.nrrd", "-o-h", "h.nrrd")
    x = exe.output("x.nrrd").reshape(-1, 3)
    for deriv, name in enumerate(("v", "g", "h")):
        want = synth.eval_polynomial(coeffs, x, deriv=deriv)
        got = exe.output(f"{name}.nrrd").reshape(want.shape)
        # samples are float32, so "exact" means float32 rounding of the samples
        assert np.max(np.abs(got - want)) <= 2e-5 * max(1.0, np.max(np.abs(want))), (name, deriv)


def test_unguarded_probe_outside_is_nan(compile_program, tmp_path):
    vol = rotated_volume()
    path = tmp_path / "vol.nrrd"
    synth.write_nrrd(vol, path)
    exe = compile_program(probe_program("bspln3", 1))
    exe.run("-img", path, "-org", 50, 50, 50, "-step", 0.1, 0.1, 0.1,
            "-o-x", "x.nrrd", "-o-v", "v.nrrd", "-o-g", "g.nrrd")
    assert np.all(np.isnan(exe.output("v.nrrd")))
    assert np.all(np.isnan(exe.output("g.nrrd")))
