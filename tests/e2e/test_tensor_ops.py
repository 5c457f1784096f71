"""Tensor operators compiled by dcc against numpy written from their definitions.

One program takes a vector u, v and a matrix m as inputs and outputs many
operators applied to them; numpy computes each from the math."""

from __future__ import annotations

import math

import numpy as np
import pytest

PROG = """
input vec3 u ("u");
input vec3 v ("v");
input tensor[3,3] m ("m");
input real s ("s");
input int k ("k");
strand t(int i) {
  output real dot = u•v;
  output vec3 crs = u×v;
  output tensor[3,3] out = u⊗v;
  output vec3 mv = m•u;
  output tensor[3,3] mm = m•m;
  output real col = m:m;
  output real tr = trace(m);
  output real dt = det(m);
  output tensor[3,3] iv = inv(m);
  output tensor[3,3] tp = transpose(m);
  output real nrm = |u|;
  output vec3 nz = normalize(u);
  output vec3 md = modulate(u, v);
  output vec3 lp = lerp(u, v, s);
  output vec3 lp5 = lerp(u, v, 1.0, s, 3.0);
  output vec3 cl = clamp(-0.5, 0.5, u);
  output real pw = s^3 + s^-2;
  output vec3 sl = m[:,1];
  output real el = m[2,0];
  output vec3 cond = u if s > 1 else v;
  output real mx = max(s, 2.0) + min(s, 2.0) + atan2(s, 2.0) + fmod(7.5, s) + sqrt(s);
  output vec3 clp = clerp(u, v, s);
  output vec3 clp5 = clerp(u, v, 1.0, s, 2.0);
  output real inr = inner(u, v);
  output tensor[3,3] otr = outer(u, v);
  output real crs2 = [u[0], u[1]] × [v[0], v[1]];
  output tensor[8] tr1 = [erf(s - 1), erfc(s - 1), exp(-s), log(s), log10(s), pow(s, 1.7), log2(s), π];
  output tensor[7] tr2 = [sin(s), cos(s), tan(s), asin(s/3), acos(s/3), atan(s), real(max(k, 2))];
  output tensor[4] rnd = [ceil(2*s*u[0]), floor(2*s*u[0]), round(2*s*u[0]), trunc(2*s*u[0])];
  output tensor[3] rnd5 = [round(-2.5), round(2.5), round(0.5 - s + s)];
  output int idv = k / 3 + 10 * (k % 3) + 100 * min(k, -1) + 1000 * |k|;
  update { stabilize; }
}
initially [ t(i) | i in 0..0 ];
"""


def expected(u, v, m, s, k):
    return {
        "dot": u @ v, "crs": np.cross(u, v), "out": np.outer(u, v), "mv": m @ u, "mm": m @ m,
        "col": np.sum(m * m), "tr": np.trace(m), "dt": np.linalg.det(m), "iv": np.linalg.inv(m),
        "tp": m.T, "nrm": np.linalg.norm(u), "nz": u / np.linalg.norm(u), "md": u * v,
        "lp": u + s * (v - u), "lp5": u + ((s - 1.0) / (3.0 - 1.0)) * (v - u),
        "cl": np.clip(u, -0.5, 0.5), "pw": s ** 3 + s ** -2, "sl": m[:, 1], "el": m[2, 0],
        "cond": u if s > 1 else v,
        "mx": max(s, 2.0) + min(s, 2.0) + np.arctan2(s, 2.0) + np.fmod(7.5, s) + np.sqrt(s),
        "clp": _clamp(u, v, u + s * (v - u)), "clp5": _clamp(u, v, u + (s - 1.0) * (v - u)),
        "inr": u @ v, "otr": np.outer(u, v), "crs2": u[0] * v[1] - u[1] * v[0],
        "tr1": [math.erf(s - 1), math.erfc(s - 1), math.exp(-s), math.log(s), math.log10(s), s ** 1.7,
                math.log2(s), math.pi],
        "tr2": [math.sin(s), math.cos(s), math.tan(s), math.asin(s / 3), math.acos(s / 3), math.atan(s),
                max(k, 2)],
        "rnd": [math.ceil(2 * s * u[0]), math.floor(2 * s * u[0]), _round(2 * s * u[0]), math.trunc(2 * s * u[0])],
        "rnd5": [-3.0, 3.0, 1.0],           # C's round: halves away from zero
        "idv": int(k / 3) + 10 * int(math.fmod(k, 3)) + 100 * min(k, -1) + 1000 * abs(k),
    }


def _clamp(lo, hi, x):
    """Diderot's clamp(lo, hi, x): x <= lo ? lo : (hi <= x ? hi : x), element-wise."""
    return np.where(x <= lo, lo, np.where(hi <= x, hi, x))


def _round(x):
    return math.copysign(math.floor(abs(x) + 0.5), x)


@pytest.mark.parametrize("double", [False, True], ids=["float", "double"])
def test_tensor_operators_match_numpy(compile_program, double):
    rng = np.random.default_rng(7)
    exe = compile_program(PROG, double=double)
    for trial in range(3):
        u, v = rng.normal(size=3), rng.normal(size=3)
        m = rng.normal(size=(3, 3)) + 2 * np.eye(3)
        s = float(rng.uniform(0.5, 2.5))
        k = int(rng.integers(-20, 20))
        want = expected(u, v, m, s, k)
        outs = [a for name in want for a in (f"-o-{name}", f"{name}.nrrd")]
        exe.run("-u", *u, "-v", *v, "-m", *m.reshape(-1), "-s", s, "-k", k, *outs)
        for name, w in want.items():
            got = exe.output(f"{name}.nrrd").astype(np.float64).reshape(np.shape(w))
            tol = 1e-12 if double else 2e-5
            scale = max(1.0, float(np.max(np.abs(w))))
            assert np.max(np.abs(got - w)) <= tol * scale * (50 if name == "iv" else 1), (trial, name)
