"""Smart constructors for rewrite results: n-ary nodes without degenerate cases.

They keep rule bodies to one line of math: `add([])` is 0, `prod([x])` is x,
`neg(Const c)` is Const(-c). They do not normalise; `normalize` does that.
"""

from __future__ import annotations

from collections.abc import Iterable
from fractions import Fraction

from .terms import ONE, ZERO, Add, Const, Div, Neg, Prod, Term


def add(terms: Iterable[Term]) -> Term:
    """Σ terms; 0 when empty, the term itself when single."""
    ts = tuple(terms)
    return ZERO if not ts else ts[0] if len(ts) == 1 else Add(ts)


def prod(terms: Iterable[Term]) -> Term:
    """Π terms; 1 when empty, the term itself when single."""
    ts = tuple(terms)
    return ONE if not ts else ts[0] if len(ts) == 1 else Prod(ts)


def neg(t: Term) -> Term:
    """-t, folding constants and double negation."""
    match t:
        case Const(v):
            return Const(-v)
        case Neg(e):
            return e
    return Neg(t)


def div(a: Term, b: Term) -> Term:
    """a / b, or a when b is 1."""
    return a if b == ONE else Div(a, b)


def num(v: int | Fraction) -> Const:
    """A constant."""
    return Const(Fraction(v))


def factors(t: Term) -> tuple[Term, ...]:
    """The factors of t (t itself unless it is a product)."""
    return t.terms if isinstance(t, Prod) else (t,)


def split_coef(t: Term) -> tuple[Fraction, Term]:
    """t = c · core with c rational: (c, core); the core of a constant is 1."""
    match t:
        case Const(v):
            return v, ONE
        case Neg(e):
            c, core = split_coef(e)
            return -c, core
        case Prod((Const(v), *rest)):
            return v, prod(rest)
    return Fraction(1), t


def with_coef(c: Fraction, core: Term) -> Term:
    """c · core, in the form split_coef takes apart."""
    if c == 0:
        return ZERO
    if core == ONE:
        return Const(c)
    if c == 1:
        return core
    if c == -1:
        return Neg(core)
    return Prod((Const(c),) + factors(core))
