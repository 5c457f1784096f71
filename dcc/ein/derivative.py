"""Derivative pushing: rules for Apply(∂_dx, e) (reference section 1.7, `derivative.sml`).

Expects children normalised. Each rule moves one derivative index one level
down: onto a convolution's kernel (∂ Conv(V,α,H,d) = Conv(V,α,H,d·dx)), onto the
position of a closed-form field (∂_j x_i = δ_ij), through
the linear operators, and by the product, quotient and chain rules. Terms that do
not vary with the position (constants, δ, ε, tensors, lifted tensors, probes)
have derivative 0. Guarantees: the only Apply left is Apply(dx, Field(p, α)), a
derivative of an unsubstituted field parameter, with all indices merged into one
node; an Ein whose fields are all substituted has no Apply.
"""

from __future__ import annotations

from fractions import Fraction

from .build import add, neg, num, prod
from .rulebook import rule
from .terms import (
    ONE,
    ZERO,
    Add,
    Apply,
    Clamp,
    Conv,
    Coord,
    Delta,
    Div,
    Field,
    Neg,
    Op1,
    PowInt,
    Prod,
    Sub,
    Sum,
    Term,
    V,
)
from .traverse import rename_binders, varies

HALF = num(Fraction(1, 2))


@rule(Apply)
def apply_trivial(t: Apply) -> Term | None:
    """∂_[] e = e; ∂ c = 0 for position-independent c; ∂_dx Conv_d = Conv_{d·dx}; ∂_a ∂_b F = ∂_{ba} F;
    ∂_j x_i = δ_ij."""
    match t:
        case Apply((), e):
            return e
        case Apply(_, e) if not varies(e):
            return ZERO
        case Apply(dx, Conv(img, alpha, krn, d)):
            return Conv(img, alpha, krn, d + dx)
        case Apply(dx, Apply(d, Field() as f)):
            return Apply(d + dx, f)
        case Apply((j,), Coord(_, i)):
            return Delta(i, j)
    return None


@rule(Apply)
def apply_split(t: Apply) -> Term | None:
    """∂_{a,b..} e = ∂_{b..}(∂_a e), except on a bare field."""
    if len(t.dx) <= 1 or isinstance(t.e, Field):
        return None
    return Apply(t.dx[1:], Apply(t.dx[:1], t.e))


@rule(Apply)
def apply_linear(t: Apply) -> Term | None:
    """∂(a + b) = ∂a + ∂b; ∂(a - b) = ∂a - ∂b; ∂(-e) = -∂e; ∂Σ_i e = Σ_i ∂e."""
    d = t.dx
    match t.e:
        case Add(ts):
            return add(Apply(d, x) for x in ts)
        case Sub(a, b):
            return Sub(Apply(d, a), Apply(d, b))
        case Neg(e):
            return Neg(Apply(d, e))
        case Sum(binds, _):
            clash = [b[0] for b in binds if V(b[0]) in d]
            s = rename_binders(t.e, clash, extra={i.i for i in d if isinstance(i, V)}) if clash else t.e
            return Sum(s.binds, Apply(d, s.e))
    return None


@rule(Apply)
def apply_product(t: Apply) -> Term | None:
    """∂(Π f_k) = Σ_k ∂f_k Π_{j≠k} f_j over the varying factors."""
    if not isinstance(t.e, Prod):
        return None
    ts = t.e.terms
    return add(
        prod(ts[:k] + (Apply(t.dx, f),) + ts[k + 1:]) for k, f in enumerate(ts) if varies(f)
    )


@rule(Apply)
def apply_quotient(t: Apply) -> Term | None:
    """∂(a/b) = ∂a/b - a·∂b/b² (∂a/b when b is constant, -a·∂b/b² when a is)."""
    if not isinstance(t.e, Div):
        return None
    a, b, d = t.e.a, t.e.b, t.dx
    if not varies(b):
        return Div(Apply(d, a), b)
    second = Div(prod((a, Apply(d, b))), PowInt(b, 2))
    return neg(second) if not varies(a) else add((Div(Apply(d, a), b), neg(second)))


def _chain(fn: str, e: Term, de: Term) -> Term:
    """f'(e)·∂e for f in OP1_FUNCS."""
    one_minus_sq = add((ONE, neg(PowInt(e, 2))))
    match fn:
        case "exp":
            return prod((de, Op1("exp", e)))
        case "sqrt":
            return Div(de, prod((num(2), Op1("sqrt", e))))
        case "cos":
            return neg(prod((Op1("sin", e), de)))
        case "acos":
            return neg(Div(de, Op1("sqrt", one_minus_sq)))
        case "sin":
            return prod((Op1("cos", e), de))
        case "asin":
            return Div(de, Op1("sqrt", one_minus_sq))
        case "tan":
            return Div(de, PowInt(Op1("cos", e), 2))
        case "atan":
            return Div(de, add((ONE, PowInt(e, 2))))
        case "abs":
            return prod((de, Op1("sgn", e)))
        case "sgn":
            return ZERO
    raise ValueError(f"no derivative for {fn}")


@rule(Apply)
def apply_chain(t: Apply) -> Term | None:
    """∂f(e) = f'(e)·∂e (table of reference 1.7); ∂e^n = n·e^(n-1)·∂e."""
    match t.e:
        case Op1(fn, e):
            return _chain(fn, e, Apply(t.dx, e))
        case PowInt(e, n):
            return prod((num(n), PowInt(e, n - 1), Apply(t.dx, e)))
    return None


@rule(Apply)
def apply_clamp(t: Apply) -> Term | None:
    """∂clamp(lo,hi,x) = ∂x·[lo<x<hi] + ∂lo·[x<lo] + ∂hi·[x>hi], [a<b] = (1 + sgn(b-a))/2."""
    if not isinstance(t.e, Clamp):
        return None
    lo, hi, x = t.e.lo, t.e.hi, t.e.x
    below = Op1("sgn", add((x, neg(lo))))  # sgn(x - lo)
    above = Op1("sgn", add((hi, neg(x))))  # sgn(hi - x)
    parts = []
    if varies(x):
        parts.append(prod((HALF, add((below, above)), Apply(t.dx, x))))
    if varies(lo):
        parts.append(prod((HALF, add((ONE, neg(below))), Apply(t.dx, lo))))
    if varies(hi):
        parts.append(prod((HALF, add((ONE, neg(above))), Apply(t.dx, hi))))
    return add(parts)
