"""Algebraic clean-up rules (reference section 1.7, `normalize-ein.sml`, `ein-filter.sml`).

Expects children already normalised; each rule rewrites one node. Together they
guarantee: Add and Prod are flat with at least two terms; an Add has no zero and
collects like terms (c·x + d·x = (c+d)·x, constants last); a Prod has at most one
constant, first, never 0, 1 or -1, no Neg or Div factor, repeated factors merged
into powers, and its factors ordered constant, ε, δ, leaves, rest; Sub is gone
(a - b = a + -b); a Div has no constant, Div or Neg operand, exponents of PowInt
are >= 2; δ and ε with constant or repeated indices are evaluated and their
indices sorted.
"""

from __future__ import annotations

import math
from fractions import Fraction
from itertools import combinations

from .build import add, div, factors, neg, num, prod, split_coef, with_coef
from .rulebook import rule
from .terms import (
    ONE,
    ZERO,
    Add,
    C,
    Clamp,
    Const,
    Conv,
    Delta,
    Div,
    Eps2,
    Epsilon,
    Field,
    Neg,
    Op1,
    PowInt,
    Probe,
    Prod,
    Sub,
    Tensor,
    Term,
    V,
)
from .traverse import own_indices, sort_key

# ---- Add ---------------------------------------------------------------------------------


@rule(Add)
def add_flatten(t: Add) -> Term | None:
    """a + (b + c) = a + b + c."""
    if not any(isinstance(x, Add) for x in t.terms):
        return None
    return add(y for x in t.terms for y in (x.terms if isinstance(x, Add) else (x,)))


@rule(Add)
def add_collect(t: Add) -> Term | None:
    """c·x + d·x = (c+d)·x; 0 dropped; constants summed and put last."""
    groups: dict[Term, Fraction] = {}
    for x in t.terms:
        c, core = split_coef(x)
        groups[core] = groups.get(core, Fraction(0)) + c
    konst = groups.pop(ONE, Fraction(0))
    terms = [with_coef(c, core) for core, c in groups.items() if c != 0]
    if konst != 0:
        terms.append(num(konst))
    out = add(terms)
    return None if out == t else out


# ---- Prod ----------------------------------------------------------------------------------


@rule(Prod)
def prod_flatten(t: Prod) -> Term | None:
    """a·(b·c) = a·b·c."""
    if not any(isinstance(x, Prod) for x in t.terms):
        return None
    return prod(y for x in t.terms for y in factors(x))


@rule(Prod)
def prod_zero(t: Prod) -> Term | None:
    """0·x = 0."""
    return ZERO if any(x == ZERO for x in t.terms) else None


@rule(Prod)
def prod_neg(t: Prod) -> Term | None:
    """a·(-b) = -(a·b)."""
    if not any(isinstance(x, Neg) for x in t.terms):
        return None
    sign = sum(isinstance(x, Neg) for x in t.terms) % 2
    body = prod(x.e if isinstance(x, Neg) else x for x in t.terms)
    return Neg(body) if sign else body


@rule(Prod)
def prod_div(t: Prod) -> Term | None:
    """a·(b/c) = (a·b)/c."""
    if not any(isinstance(x, Div) for x in t.terms):
        return None
    nums = [x.a if isinstance(x, Div) else x for x in t.terms]
    dens = [x.b for x in t.terms if isinstance(x, Div)]
    return Div(prod(nums), prod(dens))


@rule(Prod)
def prod_powers(t: Prod) -> Term | None:
    """x·x = x^2, x^m·x^n = x^(m+n) (not for δ and ε, which other rules contract)."""
    counts: dict[Term, int] = {}
    order: list[Term] = []
    for x in t.terms:
        base, n = (x.e, x.n) if isinstance(x, PowInt) else (x, 1)
        if isinstance(base, (Const, Delta, Epsilon, Eps2)):
            base, n = x, 1
        if base not in counts:
            order.append(base)
            counts[base] = 0
        counts[base] += n
    if len(order) == len(t.terms):
        return None
    return prod(b if counts[b] == 1 else PowInt(b, counts[b]) for b in order)


@rule(Prod)
def prod_canon(t: Prod) -> Term | None:
    """Constants multiplied and put first; then ε, δ, leaves by key, rest; ±1 dropped."""
    c = math.prod((x.value for x in t.terms if isinstance(x, Const)), start=Fraction(1))
    others = sorted((x for x in t.terms if not isinstance(x, Const)), key=factor_key)
    if c == 0:
        return ZERO
    body = prod(others)
    out = body if c == 1 else neg(body) if c == -1 else prod((num(c), *others))
    return None if out == t else out


def _alpha_key(alpha: tuple) -> tuple:
    return tuple(sort_key(i) for i in alpha)


def factor_key(x: Term) -> tuple:
    """Sort key of product factors: ε, δ, tensors, fields, convolutions, probes, rest."""
    match x:
        case Epsilon() | Eps2():
            return (1, _alpha_key(own_indices(x)))
        case Delta():
            return (2, _alpha_key(own_indices(x)))
        case Tensor(p, alpha):
            return (3, p, _alpha_key(alpha))
        case Field(p, alpha):
            return (4, p, _alpha_key(alpha))
        case Conv(img, alpha, krn, dx):
            return (5, img, krn, len(dx), _alpha_key(alpha), _alpha_key(dx))
        case Probe(e, pos) if isinstance(e, (Conv, Field)):
            return (6, pos, factor_key(e))
    return (9,)


# ---- Neg, Sub ----------------------------------------------------------------------------------


@rule(Neg)
def neg_fold(t: Neg) -> Term | None:
    """-(-e) = e; -(c) = (-c)."""
    return t.e.e if isinstance(t.e, Neg) else Const(-t.e.value) if isinstance(t.e, Const) else None


@rule(Neg)
def neg_add(t: Neg) -> Term | None:
    """-(a + b) = -a + -b."""
    return add(neg(x) for x in t.e.terms) if isinstance(t.e, Add) else None


@rule(Neg)
def neg_coef(t: Neg) -> Term | None:
    """-(c·x) = (-c)·x."""
    match t.e:
        case Prod((Const(v), *rest)):
            return with_coef(-v, prod(rest))
    return None


@rule(Sub)
def sub_to_add(t: Sub) -> Term | None:
    """a - b = a + -b."""
    return add((t.a, neg(t.b)))


# ---- Div --------------------------------------------------------------------------------------


@rule(Div)
def div_trivial(t: Div) -> Term | None:
    """0/b = 0; a/1 = a; a/c = (1/c)·a; c/d folded."""
    match t:
        case Div(Const(0), _):
            return ZERO
        case Div(a, Const(v)) if v != 0:
            return prod((num(1 / v), a)) if a != ONE else num(1 / v)
    return None


@rule(Div)
def div_neg(t: Div) -> Term | None:
    """(-a)/b = a/(-b) = -(a/b)."""
    if isinstance(t.a, Neg):
        return Neg(Div(t.a.e, t.b))
    if isinstance(t.b, Neg):
        return Neg(Div(t.a, t.b.e))
    return None


@rule(Div)
def div_nested(t: Div) -> Term | None:
    """(a/b)/c = a/(b·c); a/(b/c) = (a·c)/b."""
    match t:
        case Div(Div(a, b), c):
            return Div(a, prod((b, c)))
        case Div(a, Div(b, c)):
            return div(prod((a, c)), b)
    return None


@rule(Div)
def div_coef(t: Div) -> Term | None:
    """a/(c·b) = ((1/c)·a)/b; (c·a)/b = c·(a/b) is left to prod_div's inverse: never."""
    match t.b:
        case Prod((Const(v), *rest)):
            return div(prod((num(1 / v), t.a)), prod(rest))
    return None


@rule(Div)
def div_cancel(t: Div) -> Term | None:
    """(x·a)/(x·b) = a/b, factor by factor (with powers); a/a = 1."""
    nums, dens = _powers(t.a), _powers(t.b)
    common = {b: min(n, dens[b]) for b, n in nums.items() if b in dens and b != ONE}
    if not common:
        return None
    a = prod(_from_powers({b: n - common.get(b, 0) for b, n in nums.items()}))
    b = prod(_from_powers({b: n - common.get(b, 0) for b, n in dens.items()}))
    return div(a, b)


def _powers(t: Term) -> dict[Term, int]:
    """Factors of t as base -> exponent, in order."""
    out: dict[Term, int] = {}
    for x in factors(t):
        base, n = (x.e, x.n) if isinstance(x, PowInt) else (x, 1)
        out[base] = out.get(base, 0) + n
    return out


def _from_powers(p: dict[Term, int]) -> list[Term]:
    return [b if n == 1 else PowInt(b, n) for b, n in p.items() if n > 0]


# ---- PowInt, Op1, Clamp ---------------------------------------------------------------------------


@rule(PowInt)
def pow_trivial(t: PowInt) -> Term | None:
    """e^0 = 1; e^1 = e; c^n folded; e^-n = 1/e^n; (e^m)^n = e^(mn); (-e)^n = ±e^n."""
    match t:
        case PowInt(_, 0):
            return ONE
        case PowInt(e, 1):
            return e
        case PowInt(Const(v), n) if v != 0 or n > 0:
            return Const(v**n)
        case PowInt(e, n) if n < 0:
            return Div(ONE, PowInt(e, -n))
        case PowInt(PowInt(e, m), n):
            return PowInt(e, m * n)
        case PowInt(Neg(e), n):
            return PowInt(e, n) if n % 2 == 0 else Neg(PowInt(e, n))
    return None


@rule(PowInt)
def pow_sqrt(t: PowInt) -> Term | None:
    """sqrt(e)^(2k) = e^k."""
    match t:
        case PowInt(Op1("sqrt", e), n) if n % 2 == 0:
            return PowInt(e, n // 2)
    return None


@rule(PowInt)
def pow_prod(t: PowInt) -> Term | None:
    """(a·b)^n = a^n·b^n."""
    match t:
        case PowInt(Prod(ts), n):
            return prod(PowInt(x, n) for x in ts)
    return None


_AT_ZERO = {"exp": 1, "sqrt": 0, "cos": 1, "sin": 0, "asin": 0, "tan": 0, "atan": 0, "abs": 0, "sgn": 0}


@rule(Op1)
def op1_fold(t: Op1) -> Term | None:
    """f(0) for f with a rational value there; |c|, sgn c; sqrt of a rational square."""
    match t:
        case Op1(fn, Const(0)) if fn in _AT_ZERO:
            return num(_AT_ZERO[fn])
        case Op1("abs", Const(v)):
            return Const(abs(v))
        case Op1("sgn", Const(v)):
            return num((v > 0) - (v < 0))
        case Op1("sqrt", Const(v)) if v > 0 and _is_square(v):
            return Const(Fraction(math.isqrt(v.numerator), math.isqrt(v.denominator)))
    return None


def _is_square(v: Fraction) -> bool:
    return all(math.isqrt(n) ** 2 == n for n in (v.numerator, v.denominator))


@rule(Op1)
def op1_odd_even(t: Op1) -> Term | None:
    """|-e| = |e|; sgn(-e) = -sgn e; f(-e) = -f(e) for odd f; cos(-e) = cos e."""
    match t:
        case Op1("abs" | "cos" as fn, Neg(e)):
            return Op1(fn, e)
        case Op1("sgn" | "sin" | "tan" | "atan" | "asin" as fn, Neg(e)):
            return Neg(Op1(fn, e))
    return None


@rule(Clamp)
def clamp_fold(t: Clamp) -> Term | None:
    """clamp(lo, hi, x) of constants folded."""
    match t:
        case Clamp(Const(lo), Const(hi), Const(x)):
            return Const(min(max(x, lo), hi))
    return None


# ---- δ and ε ------------------------------------------------------------------------------------


@rule(Delta)
def delta_eval(t: Delta) -> Term | None:
    """δ_ii = 1; δ_ab = [a = b] for constants; δ_ji = δ_ij (sorted)."""
    if t.i == t.j:
        return ONE
    if isinstance(t.i, C) and isinstance(t.j, C):
        return ZERO
    return Delta(t.j, t.i) if sort_key(t.j) < sort_key(t.i) else None


@rule(Epsilon, Eps2)
def eps_eval(t: Epsilon | Eps2) -> Term | None:
    """ε with a repeated index is 0; ε of constants is ±1; ε_π(ijk) = sgn(π)·ε_ijk (sorted)."""
    ix = own_indices(t)
    if len(set(ix)) < len(ix):
        return ZERO
    order = sorted(range(len(ix)), key=lambda a: sort_key(ix[a]))
    sign = 1
    for a, b in combinations(range(len(ix)), 2):
        if order[a] > order[b]:
            sign = -sign
    if all(isinstance(i, C) for i in ix):
        return num(sign)
    if order == list(range(len(ix))):
        return None
    srt = tuple(ix[a] for a in order)
    out = Epsilon(*srt) if isinstance(t, Epsilon) else Eps2(*srt)
    return out if sign > 0 else Neg(out)


def rotate_first(t: Epsilon | Eps2, var: int) -> tuple[int, tuple]:
    """(sign, indices) with V(var) moved first: cyclic for ε_ijk, a swap (sign -1) for ε_ij."""
    ix = own_indices(t)
    p = ix.index(V(var))
    if isinstance(t, Epsilon):
        return 1, ix[p:] + ix[:p]
    return (1 if p == 0 else -1), (ix[p], ix[1 - p])
