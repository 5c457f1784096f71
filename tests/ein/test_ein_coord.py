"""The position field Coord (closed-form field functions): derivative and probe rules,
printing and parsing, and symbolic derivatives of closed-form EIN fields against
central differences of the numpy evaluator and against formulas from the math."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dcc.ein import (
    ZERO,
    Add,
    Apply,
    C,
    Const,
    Coord,
    Delta,
    Div,
    Ein,
    Lift,
    Op1,
    PowInt,
    Prod,
    Tensor,
    V,
    check_ein,
    evaluate,
    normal_form_violations,
    normalize,
    ops,
    substitute,
    to_latex,
    to_text,
    to_unicode,
)
from dcc.ein.parser import parse_ein, parse_term
from dcc.ein.traverse import is_field_term, varies, walk


def gaussian(dim: int) -> Ein:
    """exp(-(x•x)) as an EIN field of dimension dim."""
    x = ops.coord(dim)
    if dim == 1:
        xx = substitute(substitute(ops.mul(1), 0, x), 0, x)
    else:
        xx = substitute(substitute(ops.inner((dim,), (dim,), dim), 0, x), 0, x)
    return substitute(ops.op1("exp", dim), 0, substitute(ops.neg((), dim), 0, xx))


def probed(field: Ein, order: int) -> Ein:
    """Probe of the order-th derivative (∇, then ∇⊗ ...) of a scalar field."""
    dim = _dim(field)
    f, shape = field, ()
    for k in range(order):
        f = substitute(ops.grad(dim) if k == 0 else ops.diff_outer(dim, shape), 0, f)
        shape = shape + ((dim,) if dim > 1 else ())
    return substitute(ops.probe(dim, shape), 0, f)


def _dim(field: Ein) -> int:
    return next(x.dim for x in walk(field.body) if isinstance(x, Coord))


def test_coord_rules() -> None:
    x = Coord(3, V(0))
    assert varies(x) and is_field_term(x)
    assert normalize(Ein((), (3, 3), Apply((V(1),), x))).body == Delta(V(0), V(1))
    assert normalize(Ein((), (3, 3, 3), Apply((V(1), V(2)), x))).body == ZERO
    p = normalize(substitute(ops.probe(3, (3,)), 0, ops.coord(3)))
    assert p.body == Tensor(0, (V(0),)) and not normal_form_violations(p)
    p1 = normalize(substitute(ops.probe(1, ()), 0, ops.coord(1)))
    assert p1.body == Tensor(0, ())


def test_coord_printing_round_trip() -> None:
    g = substitute(ops.grad(3), 0, gaussian(3))
    text = to_text(g)
    assert "X3[" in text and parse_ein(text) == g
    assert parse_term("X1[0]") == Coord(1, C(0))
    assert "x_{i0}" in to_unicode(ops.coord(3)) and "x_{i_{0}}" in to_latex(ops.coord(3))
    assert check_ein(g) == []
    assert check_ein(Ein((), (4,), Coord(3, V(0))))  # index 0..3 overruns a 3-D position


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_gaussian_derivatives(dim: int) -> None:
    """∇ⁿ exp(-|x|²): value, gradient -2x f, Hessian (4xxᵀ - 2I) f; third derivative
    against central differences of the evaluated Hessian (h = 1e-5, tolerance 1e-7)."""
    rng = np.random.default_rng(dim)
    f = gaussian(dim)
    for _ in range(5):
        x = rng.uniform(-0.8, 0.8, size=dim)
        arg = x if dim > 1 else float(x[0])
        val = np.exp(-(x @ x))
        want = [val, -2 * x * val, (4 * np.outer(x, x) - 2 * np.eye(dim)) * val]
        got = []
        for order in range(4):
            e = normalize(probed(f, order))
            assert not normal_form_violations(e) and check_ein(e) == []
            got.append(evaluate(e, [arg]))
        for order in range(3):
            np.testing.assert_allclose(np.reshape(got[order], np.shape(want[order]) if dim > 1 else ()),
                                       want[order] if dim > 1 else np.ravel(want[order])[0],
                                       rtol=1e-12, atol=1e-14)
        h = 1e-5
        hess = normalize(probed(f, 2))
        fd = []
        for e in np.eye(dim):
            plus = evaluate(hess, [x + h * e if dim > 1 else float(x[0] + h)])
            minus = evaluate(hess, [x - h * e if dim > 1 else float(x[0] - h)])
            fd.append((plus - minus) / (2 * h))
        fd = np.stack(fd, axis=-1) if dim > 1 else fd[0]
        np.testing.assert_allclose(got[3], fd, rtol=0, atol=1e-7)


# ---- property: random closed-form scalar fields of x in 3-D ----------------------------------

_leaves = st.one_of(
    st.integers(0, 2).map(lambda i: Coord(3, C(i))),
    st.integers(-3, 3).map(lambda n: Lift(Const(n))),
)


def _node(children):
    smooth = st.sampled_from(["sin", "cos", "atan"])
    return st.one_of(
        st.tuples(children, children).map(lambda ab: Add(ab)),
        st.tuples(children, children).map(lambda ab: Prod(ab)),
        st.tuples(children, children).map(lambda ab: Div(ab[0], Add((Lift(Const(2)), PowInt(ab[1], 2))))),
        st.tuples(smooth, children).map(lambda fe: Op1(fe[0], fe[1])),
        children.map(lambda e: Op1("sqrt", Add((Lift(Const(1)), PowInt(e, 2))))),
        children.map(lambda e: Op1("exp", Op1("sin", e))),
    )


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.recursive(_leaves, _node, max_leaves=8), st.integers(0, 2**32 - 1))
def test_random_closed_forms_match_differences(body, seed) -> None:
    """∇ and ∇⊗∇ of a random smooth closed form (normalized, then evaluated) equal
    central differences (h = 1e-5) of its value and gradient; normalizing is idempotent."""
    f = Ein((), (), body)
    rng = np.random.default_rng(seed)
    x = rng.uniform(-1, 1, size=3)
    val, grad, hess = (normalize(probed(f, k)) if any(isinstance(t, Coord) for t in walk(body))
                       else None for k in range(3))
    if val is None:
        return
    assert normalize(grad) == grad and not normal_form_violations(hess)
    h = 1e-5
    fd_g = [(evaluate(val, [x + h * e]) - evaluate(val, [x - h * e])) / (2 * h) for e in np.eye(3)]
    fd_h = [(evaluate(grad, [x + h * e]) - evaluate(grad, [x - h * e])) / (2 * h) for e in np.eye(3)]
    g, H = evaluate(grad, [x]), evaluate(hess, [x])
    scale = 1 + np.max(np.abs(H))
    np.testing.assert_allclose(g, np.ravel(fd_g), rtol=0, atol=1e-6 * scale)
    np.testing.assert_allclose(H, np.stack(fd_h, axis=-1), rtol=0, atol=1e-6 * scale)
