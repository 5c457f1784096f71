"""Fields: the evaluator against an independent oracle, symbolic derivatives against
central differences, cubic reproduction of c4hexic, and the paper's Appendix C example."""

from __future__ import annotations

import numpy as np
import pytest
from ein_helpers import central_diff, probe_of, random_image
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dcc.ein import (
    Apply,
    Conv,
    Ein,
    Field,
    ImgParam,
    KrnParam,
    Lift,
    Probe,
    check_ein,
    compose,
    evaluate,
    normal_form_violations,
    normalize,
    ops,
)
from dcc.ein.parser import parse_ein
from dcc.ein.printer import to_latex, to_unicode
from dcc.ein.traverse import walk
from dcc.kernels import KERNELS

SMOOTH = ("bspln3", "bspln5", "c4hexic")


def _args_for(ein: Ein, rng: np.random.Generator, kernels=SMOOTH, dim: int = 3) -> list:
    """An image per ImgParam, a kernel per KrnParam (cycling through `kernels`)."""
    out, k = [], 0
    for p in ein.params:
        if isinstance(p, ImgParam):
            out.append(random_image(rng, p.dim, p.shape))
        elif isinstance(p, KrnParam):
            out.append(KERNELS[kernels[k % len(kernels)]])
            k += 1
    return out


def _point(rng: np.random.Generator, dim: int) -> np.ndarray | float:
    x = rng.uniform(-0.3, 0.3, size=dim)
    return x if dim > 1 else float(x[0])


def check_derivative(f: Ein, args: list, x, dim: int, tol: float = 1e-6) -> np.ndarray:
    """normalize(probe(∇⊗f)) at x equals central differences of probe(f); returns the value."""
    d = compose(ops.diff_outer(dim, f.index), [f])
    assert check_ein(d) == []
    sym = normalize(probe_of(d, dim))
    assert normal_form_violations(sym) == [] and check_ein(sym) == []
    for t in walk(sym.body):
        assert not isinstance(t, (Apply, Field, Lift))
        if isinstance(t, Probe):
            assert isinstance(t.e, Conv)
    got = evaluate(sym, args + [x])
    want = central_diff(probe_of(f, dim), args + [x], x)
    np.testing.assert_allclose(got, want, rtol=tol, atol=tol * (1 + np.max(np.abs(want))))
    return got


# ---- the evaluator against tests/oracles (written independently) ---------------------------------


@pytest.mark.parametrize("kernel", ["tent", "ctmr", "bspln3", "bspln5", "c4hexic"])
def test_evaluator_matches_independent_probe_oracle(kernel: str) -> None:
    probe_np = pytest.importorskip("tests.oracles.probe_np")
    rng = np.random.default_rng(3)
    img = random_image(rng, 3, (3,))
    x = np.array([0.21, -0.13, 0.3])
    v = ops.conv(3, (3,))
    args = [img, KERNELS[kernel], x]
    jac = compose(ops.diff_outer(3, (3,)), [v])
    hess = compose(ops.diff_outer(3, (3, 3)), [jac])
    for order, f in enumerate((v, jac, hess)):
        got = evaluate(probe_of(f, 3), args)
        want = probe_np.probe(img.data, img.M, img.t, kernel, x, deriv=order)
        np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-10)


def test_evaluator_raises_outside_the_image() -> None:
    rng = np.random.default_rng(0)
    e = probe_of(ops.conv(3, ()), 3)
    with pytest.raises(ValueError, match="leaves the image"):
        evaluate(e, [random_image(rng, 3), KERNELS["bspln3"], np.array([9.0, 0, 0])])
    with pytest.raises(TypeError, match="substituted"):
        evaluate(ops.probe(3, ()), [None, np.zeros(3)])


# ---- symbolic derivatives against central differences ------------------------------------------

FIELD_EXPRS = {
    "product": "lam(V0(3)[], H1, V2(3)[], H3) <conv(V0, H1, []) * conv(V2, H3, [])>_[]",
    "quotient": "lam(V0(3)[], H1, V2(3)[], H3) <conv(V0, H1, []) / sqrt(1 + conv(V2, H3, [])^2)>_[]",
    "chain": "lam(V0(3)[], H1, V2(3)[], H3) <exp(sin(conv(V0, H1, []))) * atan(conv(V2, H3, []))"
             " + abs(conv(V0, H1, [])) * cos(conv(V2, H3, []))>_[]",
    "powers": "lam(V0(3)[], H1, V2(3)[], H3) <conv(V0, H1, [])^3 / (2 + conv(V2, H3, [])^2)^2>_[]",
    "vector": "lam(V0(3)[3], H1) <conv(V0[i0], H1, []) * sum[i1=0..2](conv(V0[i1], H1, [])^2)>_[3]",
}


@pytest.mark.parametrize("name", sorted(FIELD_EXPRS))
def test_text_field_derivatives(name: str) -> None:
    f = parse_ein(FIELD_EXPRS[name])
    rng = np.random.default_rng(11)
    args = _args_for(f, rng)
    check_derivative(f, args, _point(rng, 3), 3)


def _unit(f: Ein, d: int = 3) -> Ein:
    return compose(ops.normalize(f.index, d), [f])


def _templated() -> dict[str, Ein]:
    u, v, s = ops.conv(3, (3,)), ops.conv(3, (3,)), ops.conv(3, ())
    return {
        "norm": compose(ops.norm((3,), 3), [u]),
        "inner": compose(ops.inner((3,), (3,), 3), [u, v]),
        "normalize": _unit(u),
        "cross": compose(ops.cross(3, 3), [u, v]),
        "scale_div": compose(ops.div_scalar((3,), 3), [compose(ops.scale((3,), 3), [s, u]),
                                                      compose(ops.norm((3,), 3), [v])]),
        "gradient_magnitude": compose(ops.norm((3,), 3), [compose(ops.grad(3), [s])]),
        "laplacian": compose(ops.trace(3, 3), [compose(ops.diff_outer(3, (3,)), [compose(ops.grad(3), [s])])]),
        "det_jacobian": compose(ops.det(3, 3), [compose(ops.diff_outer(3, (3,)), [u])]),
        "divergence": compose(ops.divergence(3, (3,)), [u]),
        "curl": compose(ops.curl(3), [u]),
        "jacobian_times_v": compose(ops.inner((3, 3), (3,), 3), [compose(ops.diff_outer(3, (3,)), [u]), u]),
    }


@pytest.mark.parametrize("name", sorted(_templated()))
def test_template_field_derivatives(name: str) -> None:
    f = _templated()[name]
    rng = np.random.default_rng(5)
    check_derivative(f, _args_for(f, rng), _point(rng, 3), 3)


def test_second_derivatives_match_differences_of_first() -> None:
    f = parse_ein(FIELD_EXPRS["quotient"])
    rng = np.random.default_rng(2)
    args, x = _args_for(f, rng), _point(rng, 3)
    g = compose(ops.diff_outer(3, ()), [f])
    check_derivative(g, args, x, 3)


def test_2d_and_1d_fields() -> None:
    rng = np.random.default_rng(8)
    f2 = compose(ops.mul(2), [ops.conv(2, ()), compose(ops.curl(2), [ops.conv(2, (2,))])])
    check_derivative(f2, _args_for(f2, rng, dim=2), _point(rng, 2), 2)
    f1 = compose(ops.op1("sqrt", 1), [parse_ein("lam(V0(1)[], H1) <1 + conv(V0, H1, [])^2>_[]")])
    args = _args_for(f1, rng, dim=1)
    grad1 = compose(ops.grad(1), [f1])
    assert grad1.index == ()
    x = _point(rng, 1)
    got = evaluate(normalize(probe_of(grad1, 1)), args + [x])
    np.testing.assert_allclose(got, central_diff(probe_of(f1, 1), args + [x], x), rtol=1e-6)


# Random field expressions over convolutions, composed from field templates.
_SCALAR_OPS = [
    ("mul", lambda a, b: compose(ops.mul(3), [a, b])),
    ("add", lambda a, b: compose(ops.add((), 3), [a, b])),
    ("soft_div", lambda a, b: compose(parse_ein("lam(F0(3)[], F1(3)[]) <F0 / (1 + F1^2)>_[]"), [a, b])),
]
_UNARY = [
    ("sqrt1p", lambda a: compose(parse_ein("lam(F0(3)[]) <sqrt(1 + F0^2)>_[]"), [a])),
    ("sin", lambda a: compose(ops.op1("sin", 3), [a])),
    ("pow", lambda a: compose(ops.pow_int(2, 3), [a])),
]


@st.composite
def scalar_field(draw, depth: int = 2) -> Ein:
    if depth == 0 or draw(st.booleans()):
        kind = draw(st.sampled_from(["conv", "norm", "inner"]))
        if kind == "conv":
            return ops.conv(3, ())
        if kind == "norm":
            return compose(ops.norm((3,), 3), [ops.conv(3, (3,))])
        return compose(ops.inner((3,), (3,), 3), [ops.conv(3, (3,)), ops.conv(3, (3,))])
    if draw(st.booleans()):
        _, op = draw(st.sampled_from(_UNARY))
        return op(draw(scalar_field(depth - 1)))
    _, op = draw(st.sampled_from(_SCALAR_OPS))
    return op(draw(scalar_field(depth - 1)), draw(scalar_field(depth - 1)))


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scalar_field(), st.integers(0, 2**32 - 1))
def test_random_field_gradients(f: Ein, seed: int) -> None:
    rng = np.random.default_rng(seed)
    check_derivative(f, _args_for(f, rng), _point(rng, 3), 3, tol=1e-5)


# ---- c4hexic reproduces cubics -----------------------------------------------------------------------


def test_c4hexic_reproduces_cubic_value_gradient_hessian() -> None:
    rng = np.random.default_rng(4)
    img = random_image(rng, 3, (), size=10)
    a, b = rng.normal(), rng.normal(size=3)
    C = rng.normal(size=(3, 3))
    C = C + C.T
    D = rng.normal(size=(3, 3, 3))
    D = sum(D.transpose(p) for p in [(0, 1, 2), (0, 2, 1), (1, 0, 2), (1, 2, 0), (2, 0, 1), (2, 1, 0)]) / 6

    def poly(w):
        return a + b @ w + w @ C @ w + np.einsum("ijk,i,j,k", D, w, w, w)

    Minv = np.linalg.inv(img.M)
    for idx in np.ndindex(img.data.shape):
        img.data[idx] = poly(Minv @ (np.array(idx, dtype=float) - img.t))
    x = np.array([0.17, -0.25, 0.08])
    f = ops.conv(3, ())
    g = compose(ops.grad(3), [f])
    h = compose(ops.diff_outer(3, (3,)), [g])
    args = [img, KERNELS["c4hexic"], x]
    np.testing.assert_allclose(evaluate(probe_of(f, 3), args), poly(x), atol=1e-9)
    grad = b + 2 * C @ x + 3 * np.einsum("ijk,j,k->i", D, x, x)
    np.testing.assert_allclose(evaluate(normalize(probe_of(g, 3)), args), grad, atol=1e-9)
    hess = 2 * C + 6 * np.einsum("ijk,k->ij", D, x)
    np.testing.assert_allclose(evaluate(normalize(probe_of(h, 3)), args), hess, atol=1e-8)


# ---- Appendix C: P = (a/|a|)•(b/|b|) ---------------------------------------------------------------


def test_appendix_c_gradient_of_parallel_vector_operator() -> None:
    a, b = ops.conv(3, (3,)), ops.conv(3, (3,))
    P = compose(ops.inner((3,), (3,), 3), [_unit(a), _unit(b)])
    grad_p = normalize(probe_of(compose(ops.grad(3), [P]), 3))
    probes = [t for t in walk(grad_p.body) if isinstance(t, Probe)]
    assert probes and all(isinstance(t.e, Conv) for t in probes)
    assert normal_form_violations(grad_p) == []
    assert normalize(grad_p) == grad_p
    assert "∂" in to_unicode(grad_p) and "\\circledast" in to_latex(grad_p)

    rng = np.random.default_rng(24)
    A, B = random_image(rng, 3, (3,)), random_image(rng, 3, (3,))
    h = KERNELS["bspln3"]
    assert grad_p.params[:4] == (ImgParam(3, (3,)), KrnParam()) * 2  # a, then b, then x
    args = [A, h, B, h]
    x = _point(rng, 3)
    got = evaluate(grad_p, args + [x])
    want = central_diff(probe_of(P, 3), args + [x], x)
    np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-8)
    check_derivative(compose(ops.grad(3), [P]), args, x, 3)  # the Hessian, ∇⊗∇P
