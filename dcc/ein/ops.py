"""Operator templates: the EIN operators of the basis (reference section 1.6, mk-operators).

Each function returns an `Ein`. Operators defined for tensors and fields take
`field_dim`: None builds the tensor operator; an integer d builds the same
operator on fields of dimension d (every `TenParam` becomes `FldParam(d, shape)`
and every `Tensor` reference a `Field`). Mixed tensor/field operands are made by
composing with `lift` (see `substitute.compose`).

Index conventions: the result's free indices are V0 .. Vn-1 in order; summed
indices are numbered from n. `∇⊗` appends the new derivative index last, so
J[c][i] = ∂V_c/∂x_i and the Hessian is ∇⊗∇F. On 1-D fields the derivative index
is the constant C(0) and adds no axis (∇F is a scalar field).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from .terms import (
    OP1_FUNCS,
    ZERO,
    Add,
    Alpha,
    Apply,
    C,
    Clamp,
    Conv,
    Coord,
    Delta,
    Div,
    Ein,
    Eps2,
    Epsilon,
    Field,
    FldParam,
    ImgParam,
    KrnParam,
    Lift,
    Neg,
    Op1,
    Param,
    PowInt,
    Probe,
    Prod,
    Sub,
    Sum,
    TenParam,
    Tensor,
    Term,
    V,
    free_alpha,
)
from .traverse import map_children

Shape = tuple[int, ...]


def _fieldify(t: Term) -> Term:
    """Tensor references -> field references."""
    if isinstance(t, Tensor):
        return Field(t.p, t.alpha)
    return map_children(t, _fieldify)


def _mk(params: Sequence[Param], index: Shape, body: Term, field_dim: int | None) -> Ein:
    """An Ein; with field_dim, the same operator on fields of that dimension."""
    if field_dim is None:
        return Ein(tuple(params), tuple(index), body)
    fparams = tuple(FldParam(field_dim, p.shape) if isinstance(p, TenParam) else p for p in params)
    return Ein(fparams, tuple(index), _fieldify(body))


def _ten(shape: Shape) -> TenParam:
    return TenParam(tuple(shape))


def _sum(vars_and_ranges: Sequence[tuple[int, int]], e: Term) -> Term:
    """Σ over (var, range) pairs, bounds 0 .. range-1; no Sum when empty."""
    if not vars_and_ranges:
        return e
    return Sum(tuple((v, 0, n - 1) for v, n in vars_and_ranges), e)


# ---- arithmetic ------------------------------------------------------------------------


def param(shape: Shape, field_dim: int | None = None) -> Ein:
    """λ(T)⟨T_α⟩: the identity operator (a leaf when composing)."""
    a = free_alpha(len(shape))
    return _mk([_ten(shape)], shape, Tensor(0, a), field_dim)


def add(shape: Shape, field_dim: int | None = None) -> Ein:
    """λ(A,B)⟨A_α + B_α⟩."""
    a = free_alpha(len(shape))
    return _mk([_ten(shape), _ten(shape)], shape, Add((Tensor(0, a), Tensor(1, a))), field_dim)


def sub(shape: Shape, field_dim: int | None = None) -> Ein:
    """λ(A,B)⟨A_α - B_α⟩."""
    a = free_alpha(len(shape))
    return _mk([_ten(shape), _ten(shape)], shape, Sub(Tensor(0, a), Tensor(1, a)), field_dim)


def neg(shape: Shape, field_dim: int | None = None) -> Ein:
    """λ(A)⟨-A_α⟩."""
    a = free_alpha(len(shape))
    return _mk([_ten(shape)], shape, Neg(Tensor(0, a)), field_dim)


def scale(shape: Shape, field_dim: int | None = None) -> Ein:
    """λ(s,T)⟨s·T_α⟩ with s a scalar."""
    a = free_alpha(len(shape))
    return _mk([_ten(()), _ten(shape)], shape, Prod((Tensor(0, ()), Tensor(1, a))), field_dim)


def div_scalar(shape: Shape, field_dim: int | None = None) -> Ein:
    """λ(T,s)⟨T_α / s⟩ with s a scalar."""
    a = free_alpha(len(shape))
    return _mk([_ten(shape), _ten(())], shape, Div(Tensor(0, a), Tensor(1, ())), field_dim)


def mul(field_dim: int | None = None) -> Ein:
    """λ(a,b)⟨a·b⟩ on scalars."""
    return scale((), field_dim)


def modulate(shape: Shape, field_dim: int | None = None) -> Ein:
    """λ(A,B)⟨A_α·B_α⟩ (element-wise product)."""
    a = free_alpha(len(shape))
    return _mk([_ten(shape), _ten(shape)], shape, Prod((Tensor(0, a), Tensor(1, a))), field_dim)


def pow_int(n: int, field_dim: int | None = None) -> Ein:
    """λ(a)⟨a^n⟩ on scalars."""
    return _mk([_ten(())], (), PowInt(Tensor(0, ()), n), field_dim)


def op1(fn: str, field_dim: int | None = None) -> Ein:
    """λ(a)⟨fn(a)⟩ on scalars, fn in OP1_FUNCS."""
    if fn not in OP1_FUNCS:
        raise ValueError(f"unknown function {fn!r}")
    return _mk([_ten(())], (), Op1(fn, Tensor(0, ())), field_dim)


def clamp(shape: Shape, field_dim: int | None = None) -> Ein:
    """λ(lo,hi,T)⟨clamp(lo, hi, T_α)⟩ with scalar bounds."""
    a = free_alpha(len(shape))
    body = Clamp(Tensor(0, ()), Tensor(1, ()), Tensor(2, a))
    return _mk([_ten(()), _ten(()), _ten(shape)], shape, body, field_dim)


def zeros(shape: Shape) -> Ein:
    """λ()⟨0⟩_shape."""
    return Ein((), tuple(shape), ZERO)


def identity(d: int) -> Ein:
    """λ()⟨δ_ij⟩_{d,d}."""
    return Ein((), (d, d), Delta(V(0), V(1)))


# ---- products ----------------------------------------------------------------------------


def inner(shape_a: Shape, shape_b: Shape, field_dim: int | None = None) -> Ein:
    """A•B = Σ_s A_{σs} B_{sτ}: last index of A with first of B."""
    if not shape_a or not shape_b or shape_a[-1] != shape_b[0]:
        raise ValueError(f"inner: shapes {shape_a} and {shape_b} do not contract")
    ns, nt = len(shape_a) - 1, len(shape_b) - 1
    s = V(ns + nt)
    body = Prod((Tensor(0, free_alpha(ns) + (s,)), Tensor(1, (s,) + free_alpha(nt, ns))))
    index = shape_a[:-1] + shape_b[1:]
    return _mk([_ten(shape_a), _ten(shape_b)], index, _sum([(s.i, shape_b[0])], body), field_dim)


def outer(shape_a: Shape, shape_b: Shape, field_dim: int | None = None) -> Ein:
    """A⊗B = A_σ B_τ."""
    na, nb = len(shape_a), len(shape_b)
    body = Prod((Tensor(0, free_alpha(na)), Tensor(1, free_alpha(nb, na))))
    return _mk([_ten(shape_a), _ten(shape_b)], shape_a + shape_b, body, field_dim)


def colon(shape_a: Shape, shape_b: Shape, field_dim: int | None = None) -> Ein:
    """A:B = Σ_{s,t} A_{σst} B_{stτ}."""
    if len(shape_a) < 2 or len(shape_b) < 2 or shape_a[-2:] != shape_b[:2]:
        raise ValueError(f"colon: shapes {shape_a} and {shape_b} do not contract")
    ns, nt = len(shape_a) - 2, len(shape_b) - 2
    s, t = V(ns + nt), V(ns + nt + 1)
    body = Prod((Tensor(0, free_alpha(ns) + (s, t)), Tensor(1, (s, t) + free_alpha(nt, ns))))
    index = shape_a[:-2] + shape_b[2:]
    binds = [(s.i, shape_b[0]), (t.i, shape_b[1])]
    return _mk([_ten(shape_a), _ten(shape_b)], index, _sum(binds, body), field_dim)


def cross(dim: int, field_dim: int | None = None) -> Ein:
    """3-D: Σ_{j,k} ε_ijk u_j v_k (vec3); 2-D: Σ_{i,j} ε_ij u_i v_j (scalar)."""
    if dim == 3:
        body = Prod((Epsilon(V(0), V(1), V(2)), Tensor(0, (V(1),)), Tensor(1, (V(2),))))
        return _mk([_ten((3,)), _ten((3,))], (3,), _sum([(1, 3), (2, 3)], body), field_dim)
    if dim == 2:
        body = Prod((Eps2(V(0), V(1)), Tensor(0, (V(0),)), Tensor(1, (V(1),))))
        return _mk([_ten((2,)), _ten((2,))], (), _sum([(0, 2), (1, 2)], body), field_dim)
    raise ValueError(f"cross: dimension {dim}")


def _sum_squares(shape: Shape, start: int, p: int = 0) -> Term:
    """Σ_β T_β T_β over all indices of parameter p, binders from start."""
    b = free_alpha(len(shape), start)
    binds = [(start + i, n) for i, n in enumerate(shape)]
    return _sum(binds, Prod((Tensor(p, b), Tensor(p, b))))


def norm(shape: Shape, field_dim: int | None = None) -> Ein:
    """|T| = sqrt(Σ T_α T_α); |s| = abs(s) on scalars."""
    if not shape:
        return _mk([_ten(())], (), Op1("abs", Tensor(0, ())), field_dim)
    return _mk([_ten(shape)], (), Op1("sqrt", _sum_squares(shape, 0)), field_dim)


def normalize(shape: Shape, field_dim: int | None = None) -> Ein:
    """T_α / sqrt(Σ T_β T_β); s / |s| on scalars."""
    n = len(shape)
    if not shape:
        return _mk([_ten(())], (), Div(Tensor(0, ()), Op1("abs", Tensor(0, ()))), field_dim)
    body = Div(Tensor(0, free_alpha(n)), Op1("sqrt", _sum_squares(shape, n)))
    return _mk([_ten(shape)], shape, body, field_dim)


def trace(d: int, field_dim: int | None = None) -> Ein:
    """Σ_i M_ii."""
    return _mk([_ten((d, d))], (), _sum([(0, d)], Tensor(0, (V(0), V(0)))), field_dim)


def det(d: int, field_dim: int | None = None) -> Ein:
    """Σ ε_{ij(k)} M_0i M_1j (M_2k); the tensor parameter is not substitutable (as in mk-operators)."""
    if d == 2:
        body = Prod((Eps2(V(0), V(1)), Tensor(0, (C(0), V(0))), Tensor(0, (C(1), V(1)))))
    elif d == 3:
        rows = tuple(Tensor(0, (C(r), V(r))) for r in range(3))
        body = Prod((Epsilon(V(0), V(1), V(2)),) + rows)
    else:
        raise ValueError(f"det: dimension {d}")
    binds = [(i, d) for i in range(d)]
    return _mk([TenParam((d, d), subst=False)], (), _sum(binds, body), field_dim)


def transpose(m: int, n: int, field_dim: int | None = None) -> Ein:
    """λ(M)⟨M_ji⟩_{n,m} for M of shape [m, n]."""
    return _mk([_ten((m, n))], (n, m), Tensor(0, (V(1), V(0))), field_dim)


def select(shape: Shape, spec: Sequence[int | None], field_dim: int | None = None) -> Ein:
    """Slicing with constant indices: spec has an int per fixed axis, None per kept axis.

    select((3, 3), (None, 0)) is m[:,0]; select((3,), (2,)) is v[2].
    """
    if len(spec) != len(shape):
        raise ValueError(f"select: {len(spec)} indices for shape {shape}")
    alpha: list = []
    index: list[int] = []
    for n, k in zip(shape, spec):
        if k is None:
            alpha.append(V(len(index)))
            index.append(n)
        elif 0 <= k < n:
            alpha.append(C(k))
        else:
            raise ValueError(f"select: index {k} out of range {n}")
    return _mk([_ten(shape)], tuple(index), Tensor(0, tuple(alpha)), field_dim)


def cons(n: int, shape: Shape, field_dim: int | None = None) -> Ein:
    """λ(A_0..A_{n-1})⟨Σ_k δ_{i,k}·A_k α⟩_[n,σ]: [A_0, ..., A_{n-1}], the new index first."""
    a = free_alpha(len(shape), 1)
    body = Add(tuple(Prod((Delta(V(0), C(k)), Tensor(k, a))) for k in range(n)))
    return _mk([_ten(shape)] * n, (n, *shape), body, field_dim)


# ---- fields --------------------------------------------------------------------------------


def lift(shape: Shape, dim: int) -> Ein:
    """λ(T)⟨Lift(T_α)⟩: a tensor as a constant field of dimension dim."""
    del dim  # the dimension is carried by the consumer's FldParam
    a = free_alpha(len(shape))
    return Ein((_ten(shape),), tuple(shape), Lift(Tensor(0, a)))


def coord(dim: int) -> Ein:
    """λ()⟨x_i⟩_[d]: the position as a field (closed-form fields); a scalar in 1-D."""
    if dim == 1:
        return Ein((), (), Coord(1, C(0)))
    return Ein((), (dim,), Coord(dim, V(0)))


def conv(dim: int, shape: Shape) -> Ein:
    """λ(V,H)⟨V_α ⊛ H⟩: image ⊛ kernel."""
    a = free_alpha(len(shape))
    return Ein((ImgParam(dim, tuple(shape)), KrnParam()), tuple(shape), Conv(0, a, 1, ()))


def _dx(dim: int, var: int) -> Alpha:
    """The derivative index: V(var), or C(0) on 1-D fields."""
    return (C(0),) if dim == 1 else (V(var),)


def grad(dim: int) -> Ein:
    """∇F for a scalar field: ⟨∂/∂x_i F⟩_[d] (a scalar on 1-D fields)."""
    index = () if dim == 1 else (dim,)
    return Ein((FldParam(dim, ()),), index, Apply(_dx(dim, 0), Field(0, ())))


def diff_outer(dim: int, shape: Shape) -> Ein:
    """∇⊗F: ⟨∂/∂x_i F_α⟩_{σ,d}, the new index last."""
    n = len(shape)
    index = tuple(shape) + (() if dim == 1 else (dim,))
    body = Apply(_dx(dim, n), Field(0, free_alpha(n)))
    return Ein((FldParam(dim, tuple(shape)),), index, body)


def divergence(dim: int, shape: Shape) -> Ein:
    """∇•F = Σ_i ∂/∂x_i F_{σi} for F of shape σ+[d]."""
    if not shape or shape[-1] != dim:
        raise ValueError(f"divergence: shape {shape} does not end in {dim}")
    n = len(shape) - 1
    i = V(n)
    body = Apply((i,), Field(0, free_alpha(n) + (i,)))
    return Ein((FldParam(dim, tuple(shape)),), tuple(shape[:-1]), _sum([(i.i, dim)], body))


def curl(dim: int) -> Ein:
    """2-D: Σ ε_ij ∂_i F_j (scalar); 3-D: Σ ε_ijk ∂_j F_k (vector)."""
    if dim == 2:
        body = Prod((Eps2(V(0), V(1)), Apply((V(0),), Field(0, (V(1),)))))
        return Ein((FldParam(2, (2,)),), (), _sum([(0, 2), (1, 2)], body))
    if dim == 3:
        body = Prod((Epsilon(V(0), V(1), V(2)), Apply((V(1),), Field(0, (V(2),)))))
        return Ein((FldParam(3, (3,)),), (3,), _sum([(1, 3), (2, 3)], body))
    raise ValueError(f"curl: dimension {dim}")


def probe(dim: int, shape: Shape) -> Ein:
    """λ(F,x)⟨Probe(F_α, x)⟩; x is tensor[d] (a scalar in 1-D), never substituted."""
    pos = TenParam(() if dim == 1 else (dim,), subst=False)
    a = free_alpha(len(shape))
    return Ein((FldParam(dim, tuple(shape)), pos), tuple(shape), Probe(Field(0, a), 1))


TEMPLATES: dict[str, Callable[..., Ein]] = {
    f.__name__: f
    for f in (
        param, add, sub, neg, cons, scale, div_scalar, mul, modulate, pow_int, op1, clamp, zeros,
        identity, inner, outer, colon, cross, norm, normalize, trace, det, transpose, select,
        lift, coord, conv, grad, diff_outer, divergence, curl, probe,
    )
}
