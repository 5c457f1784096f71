"""Generic traversal of EIN terms: children, index and parameter maps, predicates.

One child-mapping helper (`map_children`) replaces visitor classes. Index
substitution (`subst_index`) is capture-avoiding: a `Sum` binder that would
capture a variable of the replacement is renamed to a fresh variable first.
Every rebuilding function returns the same object when nothing changed.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from functools import lru_cache

from .terms import (
    Add,
    Apply,
    C,
    Clamp,
    Conv,
    Coord,
    Delta,
    Div,
    Eps2,
    Epsilon,
    Field,
    Index,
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
    V,
)


def children(t: Term) -> tuple[Term, ...]:
    """The direct sub-terms of t."""
    f = _CHILDREN.get(t.__class__)
    return f(t) if f is not None else ()


_CHILDREN: dict[type, Callable[[Term], tuple[Term, ...]]] = {
    Lift: lambda t: (t.e,), Apply: lambda t: (t.e,), Probe: lambda t: (t.e,),
    Sum: lambda t: (t.e,), Neg: lambda t: (t.e,), Op1: lambda t: (t.e,), PowInt: lambda t: (t.e,),
    Sub: lambda t: (t.a, t.b), Div: lambda t: (t.a, t.b), Clamp: lambda t: (t.lo, t.hi, t.x),
    Add: lambda t: t.terms, Prod: lambda t: t.terms,
}


def with_children(t: Term, kids: tuple[Term, ...]) -> Term:
    """t with its sub-terms replaced by kids (t itself if they are identical)."""
    old = children(t)
    if len(old) == len(kids) and all(a is b for a, b in zip(old, kids)):
        return t
    match t:
        case Lift():
            return Lift(kids[0])
        case Apply(dx, _):
            return Apply(dx, kids[0])
        case Probe(_, pos):
            return Probe(kids[0], pos)
        case Sum(binds, _):
            return Sum(binds, kids[0])
        case Neg():
            return Neg(kids[0])
        case Op1(fn, _):
            return Op1(fn, kids[0])
        case PowInt(_, n):
            return PowInt(kids[0], n)
        case Sub():
            return Sub(kids[0], kids[1])
        case Div():
            return Div(kids[0], kids[1])
        case Clamp():
            return Clamp(kids[0], kids[1], kids[2])
        case Add():
            return Add(tuple(kids))
        case Prod():
            return Prod(tuple(kids))
    raise TypeError(f"{type(t).__name__} has no children")


def map_children(t: Term, fn: Callable[[Term], Term]) -> Term:
    """t with fn applied to each direct sub-term."""
    kids = children(t)
    if not kids:
        return t
    return with_children(t, tuple(fn(k) for k in kids))


def walk(t: Term) -> Iterator[Term]:
    """All sub-terms of t, pre-order, t first."""
    stack = [t]
    get = _CHILDREN.get
    while stack:
        x = stack.pop()
        yield x
        f = get(x.__class__)
        if f is not None:
            stack.extend(reversed(f(x)))


# ---- indices -------------------------------------------------------------------


def own_indices(t: Term) -> tuple[Index, ...]:
    """The index terms held directly by t (not by its children, not binders)."""
    match t:
        case Tensor(_, alpha) | Field(_, alpha):
            return alpha
        case Conv(_, alpha, _, dx):
            return alpha + dx
        case Apply(dx, _):
            return dx
        case Coord(_, i):
            return (i,)
        case Delta(i, j) | Eps2(i, j):
            return (i, j)
        case Epsilon(i, j, k):
            return (i, j, k)
        case _:
            return ()


def map_own_indices(t: Term, fn: Callable[[Index], Index]) -> Term:
    """t with fn applied to the indices it holds directly."""
    old = own_indices(t)
    if not old:
        return t
    new = tuple(fn(i) for i in old)
    if new == old:
        return t
    match t:
        case Tensor(p, _):
            return Tensor(p, new)
        case Field(p, _):
            return Field(p, new)
        case Conv(img, alpha, krn, _):
            return Conv(img, new[: len(alpha)], krn, new[len(alpha):])
        case Apply(_, e):
            return Apply(new, e)
        case Coord(dim, _):
            return Coord(dim, new[0])
        case Delta():
            return Delta(*new)
        case Eps2():
            return Eps2(*new)
        case Epsilon():
            return Epsilon(*new)
    raise AssertionError(t)


def _vars_of(idx: tuple[Index, ...]) -> frozenset[int]:
    return frozenset(i.i for i in idx if isinstance(i, V))


@lru_cache(maxsize=1 << 16)
def free_vars(t: Term) -> frozenset[int]:
    """Index variables occurring free in t."""
    own = _vars_of(own_indices(t))
    kids = frozenset().union(*(free_vars(k) for k in children(t)))
    if isinstance(t, Sum):
        kids -= {b[0] for b in t.binds}
    return own | kids


@lru_cache(maxsize=1 << 16)
def all_vars(t: Term) -> frozenset[int]:
    """Every index variable in t, free or bound."""
    own = _vars_of(own_indices(t))
    if isinstance(t, Sum):
        own |= {b[0] for b in t.binds}
    return own.union(*(all_vars(k) for k in children(t)))


def fresh_var(*terms: Term, extra: frozenset[int] | set[int] = frozenset()) -> int:
    """A variable number above every variable of terms and extra."""
    used = frozenset(extra).union(*(all_vars(t) for t in terms))
    return max(used, default=-1) + 1


def mentions(t: Term, var: int) -> bool:
    """Whether variable var occurs free in t."""
    return var in free_vars(t)


def subst_index(t: Term, mapping: Mapping[int, Index]) -> Term:
    """Replace free variables by indices (capture-avoiding).  Each distinct sub-term
    is rewritten once (the result of a shared sub-term is shared)."""
    memo: dict[Term, Term] = {}

    def go(x: Term, m: Mapping[int, Index]) -> Term:
        r = memo.get(x)
        if r is not None:
            return r
        fv = free_vars(x)
        m = {k: v for k, v in m.items() if k in fv}
        if not m:
            r = x
        elif isinstance(x, Sum):
            r = _subst_sum(x, m)
        else:
            y = map_own_indices(x, lambda i: m.get(i.i, i) if isinstance(i, V) else i)
            r = map_children(y, lambda k: go(k, m))
        memo[x] = r
        return r
    return go(t, mapping)


def _subst_sum(t: Sum, mapping: Mapping[int, Index]) -> Term:
    """subst_index under a binder, renaming binders that would capture."""
    targets = _vars_of(tuple(mapping.values()))
    clash = [b[0] for b in t.binds if b[0] in targets]
    if clash:
        t = rename_binders(t, clash, extra=targets | set(mapping))
    return Sum(t.binds, subst_index(t.e, mapping))


def rename_binders(t: Sum, which: list[int], extra: frozenset[int] | set[int] = frozenset()) -> Sum:
    """Alpha-convert the binders `which` of t to fresh variables."""
    nxt = fresh_var(t, extra=extra)
    ren: dict[int, Index] = {}
    binds = []
    for var, lo, hi in t.binds:
        if var in which:
            ren[var] = V(nxt)
            var, nxt = nxt, nxt + 1
        binds.append((var, lo, hi))
    return Sum(tuple(binds), subst_index(t.e, ren))


def rename_all_binders(t: Term, start: int) -> tuple[Term, int]:
    """Give every Sum binder in t a distinct fresh variable >= start; returns next free."""
    if isinstance(t, Sum):
        ren = {}
        binds = []
        for var, lo, hi in t.binds:
            ren[var] = V(start)
            binds.append((start, lo, hi))
            start += 1
        body, start = rename_all_binders(subst_index(t.e, ren), start)
        return Sum(tuple(binds), body), start
    kids = []
    for k in children(t):
        k, start = rename_all_binders(k, start)
        kids.append(k)
    return (with_children(t, tuple(kids)) if kids else t), start


def shift_bound(t: Term, n: int, off: int) -> Term:
    """Every variable >= n of t (its Sum binders, when its free variables are below n)
    raised by off.  Each distinct sub-term is rewritten once, so sub-terms shared by
    interning stay shared, and a variable still is bound at most once on a path."""
    if off == 0:
        return t
    memo: dict[Term, Term] = {}

    def index(i: Index) -> Index:
        return V(i.i + off) if isinstance(i, V) and i.i >= n else i

    def go(x: Term) -> Term:
        r = memo.get(x)
        if r is None:
            if isinstance(x, Sum):
                y = map_children(x, go)
                binds = tuple((v + off if v >= n else v, lo, hi) for v, lo, hi in x.binds)
                r = Sum(binds, y.e)
            else:
                r = map_own_indices(map_children(x, go), index)
            memo[x] = r
        return r
    return go(t)


def map_params(t: Term, fn: Callable[[int], int]) -> Term:
    """Renumber parameter references (tensor, field, image, kernel, probe position).
    Each distinct sub-term is rewritten once."""
    memo: dict[Term, Term] = {}

    def go(x: Term) -> Term:
        r = memo.get(x)
        if r is None:
            match x:
                case Tensor(p, alpha):
                    r = x if fn(p) == p else Tensor(fn(p), alpha)
                case Field(p, alpha):
                    r = x if fn(p) == p else Field(fn(p), alpha)
                case Conv(img, alpha, krn, dx):
                    r = x if (fn(img), fn(krn)) == (img, krn) else Conv(fn(img), alpha, fn(krn), dx)
                case Probe(e, pos):
                    e2 = go(e)
                    r = x if (e2 is e and fn(pos) == pos) else Probe(e2, fn(pos))
                case _:
                    r = map_children(x, go)
            memo[x] = r
        return r
    return go(t)


def sort_key(i: Index) -> tuple[int, int]:
    """Canonical order of indices: constants first, then variables, by number."""
    return (0, i.k) if isinstance(i, C) else (1, i.i)


# ---- predicates ------------------------------------------------------------------


@lru_cache(maxsize=1 << 16)
def varies(t: Term) -> bool:
    """Whether t depends on the position: a Field/Conv/Coord/Apply outside any Probe or Lift."""
    match t:
        case Field() | Conv() | Coord() | Apply():
            return True
        case Probe() | Lift():
            return False
    return any(varies(k) for k in children(t))


@lru_cache(maxsize=1 << 16)
def is_field_term(t: Term) -> bool:
    """Whether t is field-valued: it holds a Field/Conv/Coord/Lift/Apply outside any Probe."""
    match t:
        case Field() | Conv() | Coord() | Apply() | Lift():
            return True
        case Probe():
            return False
    return any(is_field_term(k) for k in children(t))

