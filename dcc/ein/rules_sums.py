"""Summation rules: push Σ inward, reduce δ, contract ε·ε (`ein-sums.sml`, `normalize-ein.sml`).

Expects children normalised. Guarantees for every remaining `Sum`: one binder,
its variable occurs in the body, the body is not an Add, Neg or Sub; a product
body has only factors that mention the variable, and no δ binding it to another
index; a quotient body has a denominator that mentions it.

The ε_ijk·T_jk → 0 quirk of the reference is *not* applied in general: only where
T is a second derivative ∂_j∂_k of one convolution or field (symmetric, so the
contraction with the antisymmetric ε vanishes).
"""

from __future__ import annotations

from functools import lru_cache

from .build import add, neg, num, prod
from .rulebook import rule
from .rules_algebra import rotate_first
from .terms import (
    ZERO,
    Add,
    Apply,
    C,
    Conv,
    Delta,
    Div,
    Eps2,
    Epsilon,
    Field,
    Neg,
    Probe,
    Prod,
    Sum,
    Term,
    V,
)
from .traverse import children, fresh_var, mentions, rename_all_binders, subst_index, walk


@rule(Sum)
def sum_split(t: Sum) -> Term | None:
    """Σ_{i,j} e = Σ_i Σ_j e."""
    if len(t.binds) <= 1:
        return None if t.binds else t.e
    return Sum(t.binds[:1], Sum(t.binds[1:], t.e))


@rule(Sum)
def sum_unused(t: Sum) -> Term | None:
    """Σ_{i=lo..hi} e = (hi-lo+1)·e when e does not mention i."""
    var, lo, hi = t.binds[0]
    if mentions(t.e, var):
        return ZERO if hi < lo else None
    return prod((num(max(hi - lo + 1, 0)), t.e))


@rule(Sum)
def sum_linear(t: Sum) -> Term | None:
    """Σ(a + b) = Σa + Σb; Σ(-e) = -Σe."""
    match t.e:
        case Add(ts):
            return add(Sum(t.binds, x) for x in ts)
        case Neg(e):
            return Neg(Sum(t.binds, e))
    return None


@rule(Sum)
def sum_hoist(t: Sum) -> Term | None:
    """Σ_i a·b_i = a·Σ_i b_i; Σ_i a_i/b = (Σ_i a_i)/b; Σ_i a/b_i = a·Σ_i 1/b_i."""
    var = t.binds[0][0]
    match t.e:
        case Prod(ts) if any(not mentions(x, var) for x in ts):
            outside = [x for x in ts if not mentions(x, var)]
            inside = [x for x in ts if mentions(x, var)]
            return prod(outside + [Sum(t.binds, prod(inside))])
        case Div(a, b) if not mentions(b, var):
            return Div(Sum(t.binds, a), b)
        case Div(a, b) if not mentions(a, var) and a != num(1):
            return prod((a, Sum(t.binds, Div(num(1), b))))
    return None


@rule(Sum)
def delta_reduce(t: Sum) -> Term | None:
    """Σ_i δ_iμ·e = e[i := μ] (0 if μ is a constant outside the range of i)."""
    var, lo, hi = t.binds[0]
    fs = list(t.e.terms) if isinstance(t.e, Prod) else [t.e]
    for k, f in enumerate(fs):
        if isinstance(f, Delta) and V(var) in (f.i, f.j):
            mu = f.j if f.i == V(var) else f.i
            if isinstance(mu, C) and not lo <= mu.k <= hi:
                return ZERO
            return subst_index(prod(fs[:k] + fs[k + 1:]), {var: mu})
    return None


def _flatten(t: Term, nxt: int) -> tuple[list, list[Term], int]:
    """Pull Σs out of a Π, renaming binders from nxt: Π(a, Σ_j b) = Σ_j Π(a, b)."""
    match t:
        case Sum(binds, e):
            renamed, nxt = rename_all_binders(Sum(binds, e), nxt)
            inner_binds, fs, nxt = _flatten(renamed.e, nxt)
            return list(renamed.binds) + inner_binds, fs, nxt
        case Prod(ts):
            binds: list = []
            fs: list[Term] = []
            for x in ts:
                b, f, nxt = _flatten(x, nxt)
                binds += b
                fs += f
            return binds, fs, nxt
    return [], [t], nxt


@rule(Sum)
def eps_contract(t: Sum) -> Term | None:
    """Σ_i ε_ijk ε_ilm = δ_jl δ_km - δ_jm δ_kl; Σ_i ε_ij ε_ik = δ_jk (through nested Σ·Π)."""
    var, lo, hi = t.binds[0]
    # cheap tests first: flattening renames every binder, so only do it when two ε use
    # var; most sums hold no ε at all, which _eps_vars (memoized per term) says at once
    if V(var) not in _eps_vars(t.e):
        return None
    if sum(1 for f in walk(t.e) if isinstance(f, (Epsilon, Eps2)) and mentions(f, var)) < 2:
        return None
    binds, fs, _ = _flatten(t.e, fresh_var(t))
    hits = [k for k, f in enumerate(fs) if isinstance(f, (Epsilon, Eps2)) and mentions(f, var)]
    if len(hits) != 2 or type(fs[hits[0]]) is not type(fs[hits[1]]):
        return None
    rest = [f for k, f in enumerate(fs) if k not in hits]
    is3 = isinstance(fs[hits[0]], Epsilon)
    if (lo, hi) != (0, 2 if is3 else 1) or any(mentions(f, var) for f in rest):
        return None
    (s1, (_, j, k)), (s2, (_, l, m)) = (_rot(fs[h], var, is3) for h in hits)
    if is3:
        body = add((prod([Delta(j, l), Delta(k, m)] + rest), neg(prod([Delta(j, m), Delta(k, l)] + rest))))
    else:
        body = prod([Delta(j, l)] + rest)
    body = body if s1 * s2 > 0 else neg(body)
    return Sum(tuple(binds), body) if binds else body


@lru_cache(maxsize=1 << 16)
def _eps_vars(t: Term) -> frozenset:
    """The index variables of every ε (Epsilon, Eps2) in t (terms are interned and
    hash in O(1), so the memo costs one lookup per node)."""
    if isinstance(t, Epsilon):
        return frozenset(x for x in (t.i, t.j, t.k) if isinstance(x, V))
    if isinstance(t, Eps2):
        return frozenset(x for x in (t.i, t.j) if isinstance(x, V))
    out: frozenset = frozenset()
    for c in children(t):
        out |= _eps_vars(c)
    return out


def _rot(f: Term, var: int, is3: bool) -> tuple[int, tuple]:
    """rotate_first, padded so 2-D indices unpack like 3-D ones."""
    sign, ix = rotate_first(f, var)
    return sign, ix if is3 else ix + (None,)


@rule(Sum)
def eps_symmetric(t: Sum) -> Term | None:
    """Σ_j Σ.. Σ_k ε_{..j..k..} ∂_j∂_k F = 0: antisymmetric ε against a symmetric second derivative."""
    j = t.binds[0]
    chain, body = [], t.e
    while isinstance(body, Sum) and len(body.binds) == 1:
        chain.append(body.binds[0])
        body = body.e
    match body:
        case Prod((Epsilon() | Eps2() as eps, other)):
            pass
        case _:
            return None
    for k, lo, hi in chain:
        if (lo, hi) == j[1:] and mentions(eps, j[0]) and mentions(eps, k) and _symmetric_in(other, j[0], k):
            return ZERO
    return None


def _symmetric_in(t: Term, j: int, k: int) -> bool:
    """Whether t is ∂_j∂_k of one Conv or Field (probed or not), its components free of j, k."""
    match t:
        case Probe(e, _):
            return _symmetric_in(e, j, k)
        case Conv(_, alpha, _, dx) | Apply(dx, Field(_, alpha)):
            in_alpha = {V(j), V(k)} & set(alpha)
            return not in_alpha and dx.count(V(j)) == 1 and dx.count(V(k)) == 1
    return False
