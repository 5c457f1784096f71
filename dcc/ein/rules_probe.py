"""Probe distribution (reference section 1.7): a probe of an expression is the expression of probes.

Expects children normalised (so every derivative under a probe already sits on a
Conv or a bare Field). Probing is evaluation at one point, so it commutes with
every pointwise operator and with Σ; a lifted tensor, and any term that is not a
field, is its own probe; the position field of a closed-form field probed at x is
x. Guarantees: every Probe left is Probe(Conv(..), pos), or,
for an unsubstituted field parameter, Probe(Field(..), pos) or
Probe(Apply(dx, Field(..)), pos).
"""

from __future__ import annotations

from .rulebook import rule
from .terms import (
    Add,
    Clamp,
    Coord,
    Div,
    Lift,
    Neg,
    Op1,
    PowInt,
    Probe,
    Prod,
    Sub,
    Sum,
    Tensor,
    Term,
)
from .traverse import is_field_term


@rule(Probe)
def probe_static(t: Probe) -> Term | None:
    """Probe(Lift e, x) = e; Probe(x_i, x) = x_i; Probe(c, x) = c for a term c that is not a field."""
    if isinstance(t.e, Lift):
        return t.e.e
    if isinstance(t.e, Coord):
        return Tensor(t.pos, (t.e.i,) if t.e.dim > 1 else ())
    return None if is_field_term(t.e) else t.e


@rule(Probe)
def probe_distribute(t: Probe) -> Term | None:
    """Probe(f(a, b..), x) = f(Probe(a, x), Probe(b, x)..) for pointwise f and Σ."""
    p = lambda e: Probe(e, t.pos)
    match t.e:
        case Add(ts):
            return Add(tuple(p(e) for e in ts))
        case Prod(ts):
            return Prod(tuple(p(e) for e in ts))
        case Neg(e):
            return Neg(p(e))
        case Sub(a, b):
            return Sub(p(a), p(b))
        case Div(a, b):
            return Div(p(a), p(b))
        case Op1(fn, e):
            return Op1(fn, p(e))
        case PowInt(e, n):
            return PowInt(p(e), n)
        case Clamp(lo, hi, x):
            return Clamp(p(lo), p(hi), p(x))
        case Sum(binds, e):
            return Sum(binds, p(e))
    return None
