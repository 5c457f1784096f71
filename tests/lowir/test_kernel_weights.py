"""Kernel weights as emitted in LowIR (recentred Horner polynomials) against the
independent numpy kernel table of tests/oracles, evaluated by a tiny LowIR
interpreter for the arithmetic ops involved."""

import numpy as np
import pytest

from dcc import ir
from dcc.lowir.builder import LowBuilder
from dcc.lowir.from_mid import LV, Lowerer
from dcc.types import REAL, KernelTy, TensorTy
from tests.oracles.kernels_np import get_kernel

OPS = {"radd": lambda a, b: a + b, "rmul": lambda a, b: a * b, "rsub": lambda a, b: a - b,
       "vadd": lambda a, b: a + b, "vmul": lambda a, b: a * b,
       "vsplat": lambda x, n: np.full(n, x)}


def run(stmts, env):
    """Scalars as floats, short vectors (6-lane kernels) as numpy arrays."""
    for s in stmts:
        assert isinstance(s, ir.Let)
        if s.op == "const":
            env[s.dst] = s.attr("value")
        elif s.op == "vconst":
            env[s.dst] = np.array(s.attr("values"))
        elif s.op == "vsplat":
            env[s.dst] = np.full(s.dst.ty[1], env[s.args[0]])
        elif s.op == "vlane":
            env[s.dst] = float(env[s.args[0]][s.attr("i")])
        else:
            env[s.dst] = OPS[s.op](*(env[x] for x in s.args))
    return env


@pytest.mark.parametrize("name", ["tent", "ctmr", "bspln3", "bspln5", "c4hexic"])
@pytest.mark.parametrize("order", [0, 1, 2])
def test_weights_match_kernel_formula(name, order):
    lw = Lowerer([100])
    kt = ir.Temp(1, KernelTy(0))
    lw.kernel_of = {kt: name}
    f = ir.Temp(2, REAL)
    lb = LowBuilder([100])
    let = ir.Let(ir.Temp(3, TensorTy((6,))), "kernel_weights", (kt, f), (("axis", 0), ("order", order)))
    w = lw.kernel_weights(let, LV((1,), (f,)), lb)
    ker = get_kernel(name)
    s = ker.support
    for fv in (0.0, 0.13, 0.5, 0.77, 0.999):
        env = run(lb.stmts, {f: fv})
        got = np.array([env[t] for t in w.elems])
        offsets = np.arange(1 - s, s + 1)
        want = ker(fv - offsets, order)
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
