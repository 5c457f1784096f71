"""Terms, templates and substitution, checked against numpy written from the math."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from dcc.ein import (
    Add,
    C,
    Const,
    Conv,
    Ein,
    FldParam,
    ImgParam,
    KrnParam,
    Probe,
    Prod,
    Sum,
    TenParam,
    Tensor,
    V,
    compose,
    evaluate,
    normalize,
    ops,
    substitute,
)
from dcc.ein.parser import parse_ein
from dcc.ein.printer import to_text

RNG = np.random.default_rng(7)


def rand(*shape: int) -> np.ndarray:
    return RNG.uniform(-1, 1, size=shape)


def check(ein: Ein, args: list, want: np.ndarray) -> None:
    got = evaluate(ein, args)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(evaluate(normalize(ein), args), want, rtol=1e-12, atol=1e-12)


def test_structural_equality_and_hash() -> None:
    a = Add((Tensor(0, (V(0),)), Const(2)))
    b = Add([Tensor(0, [V(0)]), Const(2)])
    assert a == b and hash(a) == hash(b) and {a: 1}[b] == 1
    assert a != Add((Tensor(0, (V(1),)), Const(2)))
    assert Sum([[1, 0, 2]], a).binds == ((1, 0, 2),)
    assert TenParam((3,)) != TenParam((3,), subst=False)
    assert KrnParam() == KrnParam()
    with pytest.raises(ValueError):
        from dcc.ein import Op1

        Op1("log", a)


@pytest.mark.parametrize(
    "sa,sb", [((3,), (3,)), ((3, 3), (3,)), ((3,), (3, 3)), ((3, 3), (3, 3)), ((2, 3), (3, 2)), ((2, 3, 2), (2,))]
)
def test_inner(sa: tuple, sb: tuple) -> None:
    A, B = rand(*sa), rand(*sb)
    check(ops.inner(sa, sb), [A, B], np.tensordot(A, B, axes=1))


@pytest.mark.parametrize("sa,sb", [((), (3,)), ((3,), (2,)), ((2, 2), (3,))])
def test_outer(sa: tuple, sb: tuple) -> None:
    A, B = rand(*sa), rand(*sb)
    check(ops.outer(sa, sb), [A, B], np.multiply.outer(A, B))


def test_colon_cross_norm_normalize_trace_det_transpose() -> None:
    M, N, T3 = rand(3, 3), rand(3, 3), rand(2, 3, 3)
    check(ops.colon((3, 3), (3, 3)), [M, N], np.tensordot(M, N, axes=2))
    check(ops.colon((2, 3, 3), (3, 3)), [T3, N], np.tensordot(T3, N, axes=2))
    u, v = rand(3), rand(3)
    check(ops.cross(3), [u, v], np.cross(u, v))
    check(ops.cross(2), [u[:2], v[:2]], np.float64(u[0] * v[1] - u[1] * v[0]))
    check(ops.norm((3,)), [u], np.linalg.norm(u))
    check(ops.norm((3, 3)), [M], np.linalg.norm(M))
    check(ops.norm(()), [np.float64(-0.5)], np.float64(0.5))
    check(ops.normalize((3,)), [u], u / np.linalg.norm(u))
    check(ops.trace(3), [M], np.trace(M))
    check(ops.det(3), [M], np.linalg.det(M))
    check(ops.det(2), [M[:2, :2]], np.linalg.det(M[:2, :2]))
    A = rand(2, 3)
    check(ops.transpose(2, 3), [A], A.T)


def test_elementwise_templates() -> None:
    A, B, s = rand(3, 3), rand(3, 3), np.float64(0.7)
    check(ops.add((3, 3)), [A, B], A + B)
    check(ops.sub((3, 3)), [A, B], A - B)
    check(ops.neg((3, 3)), [A], -A)
    check(ops.scale((3, 3)), [s, A], s * A)
    check(ops.div_scalar((3, 3)), [A, s], A / s)
    check(ops.modulate((3, 3)), [A, B], A * B)
    check(ops.mul(), [s, np.float64(3.0)], s * 3.0)
    check(ops.pow_int(3), [s], s**3)
    check(ops.pow_int(-2), [s], s**-2)
    check(ops.clamp((3, 3)), [np.float64(-0.2), np.float64(0.3), A], np.clip(A, -0.2, 0.3))
    check(ops.identity(3), [], np.eye(3))
    check(ops.zeros((2, 3)), [], np.zeros((2, 3)))


@pytest.mark.parametrize("fn", ["exp", "sqrt", "cos", "acos", "sin", "asin", "tan", "atan", "abs", "sgn"])
def test_op1(fn: str) -> None:
    x = np.float64(0.37)
    want = {"acos": np.arccos, "asin": np.arcsin, "atan": np.arctan, "sgn": np.sign}.get(fn) or getattr(np, fn)
    check(ops.op1(fn), [x], want(x))


def test_select_slices_and_indexes() -> None:
    M, v = rand(3, 3), rand(3)
    check(ops.select((3, 3), (None, 0)), [M], M[:, 0])
    check(ops.select((3, 3), (2, None)), [M], M[2, :])
    check(ops.select((3,), (2,)), [v], v[2])
    assert ops.select((3, 3), (None, 0)).body == Tensor(0, (V(0), C(0)))
    with pytest.raises(ValueError):
        ops.select((3,), (3,))


def test_field_templates_switch_params_and_references() -> None:
    e = ops.inner((3,), (3,), field_dim=3)
    assert e.params == (FldParam(3, (3,)), FldParam(3, (3,)))
    assert "T0" not in to_text(e) and "F0" in to_text(e)
    assert ops.grad(1).index == () and ops.grad(1).body.dx == (C(0),)
    assert ops.diff_outer(3, (3,)).index == (3, 3)
    assert ops.probe(3, (3,)).params[1] == TenParam((3,), subst=False)
    assert ops.conv(2, (2,)).params == (ImgParam(2, (2,)), KrnParam())
    assert ops.det(3, field_dim=3).params == (FldParam(3, (3, 3)),)


# ---- substitution ------------------------------------------------------------------------


def test_substitute_param_order_and_indices() -> None:
    outer = ops.outer((3,), (3,))
    col = ops.select((3, 3), (None, 0))
    e = substitute(col, 0, outer)
    assert e == parse_ein("lam(T0[3], T1[3]) <T0[i0] * T1[0]>_[3]")
    e2 = compose(ops.add((3,)), [ops.neg((3,)), ops.scale((3,))])
    assert e2.params == (TenParam((3,)), TenParam(()), TenParam((3,)))
    a, s, b = rand(3), np.float64(2.0), rand(3)
    np.testing.assert_allclose(evaluate(e2, [a, s, b]), -a + s * b)


def test_substitute_renames_bound_variables() -> None:
    v = ops.param((3,))
    n = ops.normalize((3,))
    e = compose(ops.inner((3,), (3,)), [compose(n, [v]), compose(n, [v])])
    used = [b[0] for t in _walk(e.body) if isinstance(t, Sum) for b in t.binds]
    assert len(used) == len(set(used))
    a, b = rand(3), rand(3)
    want = np.dot(a / np.linalg.norm(a), b / np.linalg.norm(b))
    np.testing.assert_allclose(evaluate(e, [a, b]), want)


def _walk(t):
    from dcc.ein.traverse import walk

    return walk(t)


def test_substitute_nested_shapes_match_numpy() -> None:
    M, N, u = rand(3, 3), rand(3, 3), rand(3)
    mm = compose(ops.inner((3, 3), (3, 3)), [ops.transpose(3, 3), None])
    e = compose(ops.inner((3, 3), (3,)), [mm, ops.normalize((3,))])
    np.testing.assert_allclose(evaluate(e, [M, N, u]), M.T @ N @ (u / np.linalg.norm(u)))


def test_substitute_errors() -> None:
    with pytest.raises(ValueError, match="not substitutable"):
        substitute(ops.det(3), 0, ops.param((3, 3)))
    with pytest.raises(ValueError, match="not substitutable"):
        substitute(ops.probe(3, ()), 1, ops.param((3,)))
    with pytest.raises(ValueError, match="shape"):
        substitute(ops.norm((3,)), 0, ops.param((2,)))
    with pytest.raises(ValueError, match="field-valued"):
        substitute(ops.norm((3,)), 0, ops.conv(3, (3,)))
    with pytest.raises(ValueError, match="cannot substitute"):
        substitute(ops.conv(3, ()), 0, ops.param(()))


def test_tensor_into_field_parameter_is_lifted() -> None:
    e = compose(ops.add((), 3), [ops.conv(3, ()), ops.param(())])
    assert "lift(T2)" in to_text(e)
    assert normalize(compose(ops.grad(3), [compose(ops.lift((), 3), [ops.param(())])])).body == Const(0)


def test_compose_probe_keeps_position() -> None:
    e = compose(ops.probe(3, ()), [ops.conv(3, ()), None])
    assert e.params == (ImgParam(3, ()), KrnParam(), TenParam((3,), subst=False))
    assert e.body == Probe(Conv(0, (), 1, ()), 2)
    assert isinstance(normalize(e).body, Probe)


def test_compose_many_levels_all_variables_distinct_per_path() -> None:
    v = ops.param((3,))
    e = v
    for _ in range(4):
        e = compose(ops.cross(3), [compose(ops.normalize((3,)), [e]), v])
    for path in _paths(e.body):
        assert len(path) == len(set(path))
    a, b = rand(3), rand(3)
    x = a
    for _ in range(4):
        x = np.cross(x / np.linalg.norm(x), b)
    args = [a] + [b] * 4
    np.testing.assert_allclose(evaluate(e, args), x)
    np.testing.assert_allclose(evaluate(normalize(e), args), x)


def _paths(t, bound=()):
    from dcc.ein.traverse import children

    if isinstance(t, Sum):
        bound = bound + tuple(b[0] for b in t.binds)
    kids = children(t)
    if not kids:
        yield bound
    for k in kids:
        yield from _paths(k, bound)


def test_prod_flat_after_normalize() -> None:
    e = normalize(compose(ops.modulate((3,)), [ops.modulate((3,)), ops.param((3,))]))
    assert isinstance(e.body, Prod) and len(e.body.terms) == 3
    assert list(itertools.chain(e.params)) == [TenParam((3,))] * 3
