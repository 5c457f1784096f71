"""Readable tensor notation for normalized EIN operators (Appendix C of the paper).

`readable(ein, names, style)` turns a normalized EIN whose leaves are probes of
image fields, Probe(Conv(V, α, h, dx), x), into operator notation: A, ∇⊗A,
∇⊗∇⊗A for the probed field of image A and its derivatives; a • b for a
contraction of the last index of a with the first of b (a^T • b when it is the
first index of both); |A| for √(A•A); u ⊗ v for an outer product.  It works
in three steps:

1. the body is expanded into monomials: a rational coefficient, scalar atoms
   with rational exponents (contractions such as A•A, A•B; √ and division give
   exponents ±1/2, -1), and a tensor part (the factors that carry the result's
   free indices);
2. like monomials are collected, then common factors are pulled out: first the
   factor every monomial shares (for example 1/(|A||B|)), then, repeatedly, the
   scalar atom shared by the most remaining monomials;
3. the result is printed (LaTeX or Unicode), numerators over denominators.

It is a printer: it returns None for terms it does not recognise (the caller then
prints index notation) and is never used to compute.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from fractions import Fraction

from .terms import Add, Const, Conv, Div, Ein, Neg, Op1, PowInt, Probe, Prod, Sub, Sum, Term, V


class Unreadable(Exception):
    pass


# ---------------------------------------------------------------- atoms


@dataclass(frozen=True)
class Fld:
    """The probed field of image parameter `img`, differentiated `order` times."""

    img: int
    order: int


@dataclass(frozen=True)
class Factor:
    """A tensor factor: a field (or a contraction of two) with its index labels
    (index variables by number; constants as ('c', k))."""

    kind: str                     # 'fld' or 'dot'
    parts: tuple                  # ('fld': Fld) or ('dot': (Factor, Factor, transpose_left))
    idx: tuple


def _ix(i) -> object:
    return i.i if isinstance(i, V) else ("c", i.k)


def _leaf(t: Probe) -> Factor:
    e = t.e
    if not isinstance(e, Conv) or len(e.alpha) > 1:
        raise Unreadable("probe")
    dx = tuple(sorted((_ix(i) for i in e.dx), key=repr))   # derivatives commute
    return Factor("fld", (Fld(e.img, len(e.dx)),), tuple(_ix(i) for i in e.alpha) + dx)


def _contract(x: Factor, y: Factor, v: int) -> Factor:
    """Σ_v x y with v once in each: x•y (v last of x, first of y) or x^T•y (v first
    of both, x a matrix); the result's indices are x's others then y's others.  The
    contracted index is renamed "•" inside, so equal contractions are equal values
    whatever variable the normal form bound."""
    if x.idx.count(v) != 1 or y.idx.count(v) != 1:
        raise Unreadable("contraction")
    for p, q in sorted(((x, y), (y, x)), key=repr):       # a•b and b•a alike: order-free
        if p.idx[-1] == v and q.idx[0] == v:
            x, y, tr = p, q, False
            break
    else:
        for p, q in sorted(((x, y), (y, x)), key=repr):
            if p.idx[0] == v and q.idx[0] == v and len(p.idx) == 2:
                x, y, tr = p, q, True
                break
        else:
            raise Unreadable("contraction")
    rest = tuple(i for i in x.idx if i != v) + tuple(i for i in y.idx if i != v)
    mark = lambda f: Factor(f.kind, f.parts, tuple("•" if i == v else i for i in f.idx))  # noqa: E731
    return Factor("dot", (mark(x), mark(y), tr), rest)


# ---------------------------------------------------------------- monomials

# a monomial: (coefficient, scalar atoms {key: exponent}, tensor part (Factor, ...))
Mono = tuple[Fraction, tuple, tuple]


def _mono(coef: Fraction, atoms: dict, tensors: tuple) -> Mono:
    return (coef, tuple(sorted(((k, e) for k, e in atoms.items() if e != 0), key=lambda kv: repr(kv[0]))),
            tuple(sorted(tensors, key=repr)))


def _mul(a: list[Mono], b: list[Mono]) -> list[Mono]:
    out = []
    for ca, sa, ta in a:
        for cb, sb, tb in b:
            atoms = Counter()
            for k, e in sa + sb:
                atoms[k] += e
            out.append(_mono(ca * cb, atoms, ta + tb))
    return out


def _power(m: list[Mono], p: Fraction) -> list[Mono]:
    """A power of a single scalar monomial; anything else is an opaque atom."""
    if len(m) == 1 and not m[0][2]:
        c, s, _ = m[0]
        if c > 0 and (p.denominator == 1 or _is_square(c)):
            cc = c ** int(p) if p.denominator == 1 else Fraction(_isqrt(c.numerator), _isqrt(c.denominator)) ** int(2 * p)
            return [_mono(cc, {k: e * p for k, e in s}, ())]
    if any(t for _, _, t in m):
        raise Unreadable("power of a tensor")
    return [_mono(Fraction(1), {("sum", _freeze(m)): p}, ())]


def _freeze(m: list[Mono]) -> tuple:
    return tuple(sorted(m, key=repr))


def _isqrt(n: int) -> int:
    r = int(n ** 0.5)
    while r * r > n:
        r -= 1
    while (r + 1) ** 2 <= n:
        r += 1
    return r


def _is_square(c: Fraction) -> bool:
    return _isqrt(c.numerator) ** 2 == c.numerator and _isqrt(c.denominator) ** 2 == c.denominator


def _expand(t: Term) -> list[Mono]:
    match t:
        case Const(value=v):
            return [_mono(Fraction(v), {}, ())] if v != 0 else []
        case Probe():
            f = _leaf(t)
            return [_mono(Fraction(1), {}, (f,))]
        case Add(terms=ts):
            return [m for x in ts for m in _expand(x)]
        case Sub(a=a, b=b):
            return _expand(a) + [(-c, s, tt) for c, s, tt in _expand(b)]
        case Neg(e=e):
            return [(-c, s, tt) for c, s, tt in _expand(e)]
        case Prod(terms=ts):
            acc = [_mono(Fraction(1), {}, ())]
            for x in ts:
                acc = _mul(acc, _expand(x))
            return acc
        case Div(a=a, b=b):
            return _mul(_expand(a), _power(_expand(b), Fraction(-1)))
        case PowInt(e=e, n=n):
            m = _expand(e)
            if len(m) == 1 and not m[0][2]:
                return _power(m, Fraction(n))
            acc = [_mono(Fraction(1), {}, ())]
            for _ in range(n):
                acc = _mul(acc, m)
            return acc
        case Op1(fn="sqrt", e=e):
            return _power(_expand(e), Fraction(1, 2))
        case Sum(binds=((v, 0, _),), e=e):
            return _sum(v, e)
    raise Unreadable(type(t).__name__)


def _sum(v: int, e: Term) -> list[Mono]:
    """Σ_v of a body: each monomial must hold the bound index in exactly two tensor
    factors, which contract into one."""
    out = []
    for c, s, tt in _expand(e):
        holders = [f for f in tt if v in f.idx]
        others = tuple(f for f in tt if v not in f.idx)
        if len(holders) == 1 and holders[0].idx.count(v) == 2:   # x_v x_v of one factor
            raise Unreadable("trace")
        if len(holders) != 2:
            raise Unreadable("sum")
        d = _contract(holders[0], holders[1], v)
        if d.idx:
            out.append(_mono(c, dict(s), others + (d,)))
        else:                                   # a scalar: a scalar atom
            atoms = Counter(dict(s))
            atoms[("dot", d)] += 1
            out.append(_mono(c, atoms, others))
    return out


# ---------------------------------------------------------------- simplification


def _collect(ms: list[Mono]) -> list[Mono]:
    acc: dict = {}
    for c, s, t in ms:
        acc[(s, t)] = acc.get((s, t), Fraction(0)) + c
    return [(c, s, t) for (s, t), c in acc.items() if c != 0]


@dataclass
class Group:
    """±(Σ terms) times `factor` (scalar atoms with exponents)."""

    factor: dict
    terms: list  # of Mono or Group
    neg: bool = False


def _group(ms: list[Mono]) -> Group:
    """Pull out the factor every monomial shares, then group by shared atoms."""
    common: dict = {}
    keys = {k for _, s, _ in ms for k, _ in s}
    for k in keys:
        exps = [dict(s).get(k, Fraction(0)) for _, s, _ in ms]
        if all(e < 0 for e in exps):
            common[k] = max(exps)
        elif all(e > 0 for e in exps):
            common[k] = min(exps)
    rest = [_divide(m, common) for m in ms]
    return Group(common, _subgroups(rest))


def _divide(m: Mono, f: dict) -> Mono:
    c, s, t = m
    atoms = Counter(dict(s))
    for k, e in f.items():
        atoms[k] -= e
    return _mono(c, atoms, t)


def _subgroups(ms: list[Mono]) -> list:
    """Greedily factor out the scalar atom (a numerator or a denominator) shared by
    the most monomials (at least 2, not all), then group what is left alike."""
    if len(ms) < 2:
        return ms
    count = Counter((k, e > 0) for _, s, _ in ms for k, e in s)
    best = max(count.items(), key=lambda kv: (kv[1], kv[0][1], repr(kv[0][0])), default=None)
    if best is None or best[1] < 2 or best[1] == len(ms):
        return ms
    (k, pos), _ = best
    has = lambda m: (dict(m[1]).get(k, 0) > 0) == pos and dict(m[1]).get(k, 0) != 0  # noqa: E731
    inside = [m for m in ms if has(m)]
    outside = [m for m in ms if not has(m)]
    exps = [dict(m[1])[k] for m in inside]
    e = min(exps) if pos else max(exps)
    inside = [_divide(m, {k: e}) for m in inside]
    neg = all(c < 0 for c, _, _ in inside)
    if neg:
        inside = [(-c, s, t) for c, s, t in inside]
    g = Group({k: e}, _subgroups(inside), neg)
    return _subgroups(outside) + [g]


def _top_space(x: str) -> bool:
    depth = 0
    for ch in x:
        depth += ch == "(" or ch == "{"
        depth -= ch == ")" or ch == "}"
        if ch == " " and depth == 0:
            return True
    return False


# ---------------------------------------------------------------- printing


@dataclass
class Style:
    latex: bool
    names: dict[int, str]
    out_idx: tuple[int, ...]

    def fld(self, f: Fld) -> str:
        n = self.names.get(f.img, f"V_{f.img}")
        base = f"\\mathbf{{{n}}}" if self.latex else n
        nab = ("\\nabla\\otimes " if self.latex else "∇⊗") * f.order
        return nab + base

    def dot(self) -> str:
        return " \\bullet " if self.latex else " • "

    def outer(self) -> str:
        return " \\otimes " if self.latex else " ⊗ "

    def factor(self, f: Factor, paren: bool = False) -> str:
        if f.kind == "fld":
            return self.fld(f.parts[0])
        x, y, tr = f.parts
        xs = self.factor(x, True)
        if tr:
            xs = f"({self.factor(x)})^{{T}}" if self.latex else f"({self.factor(x)})ᵀ"
        s = xs + self.dot() + self.factor(y, True)
        return f"({s})" if paren else s

    def tensor(self, ts: tuple) -> str:
        """The factors carrying the free output indices, in output-index order."""
        if not ts:
            return ""
        if len(ts) == 1:
            f = ts[0]
            if f.idx == self.out_idx:
                return self.factor(f)
            if sorted(f.idx) == sorted(self.out_idx) and len(f.idx) == 2:
                if f.kind == "dot" and f.parts[2] and len(f.parts[1].idx) == 2:
                    x, y, _ = f.parts                  # (xᵀ•y)ᵀ = yᵀ•x
                    return self.factor(Factor("dot", (y, x, True), f.idx[::-1]))
                return (f"({self.factor(f)})^{{T}}" if self.latex else f"({self.factor(f)})ᵀ")
            raise Unreadable("tensor order")
        order = sorted(ts, key=lambda f: [self.out_idx.index(i) for i in f.idx])
        flat = [i for f in order for i in f.idx]
        if tuple(flat) != self.out_idx:
            raise Unreadable("tensor order")
        return self.outer().join(self.factor(f, True) for f in order)

    def atom(self, k: tuple, e: Fraction) -> str:
        """A scalar atom to a positive power."""
        if k[0] == "dot":
            d = k[1]
            x, y, _ = d.parts
            if x == y and len(x.idx) == 1 and e.denominator == 2:
                base = f"|{self.factor(Factor(x.kind, x.parts, ()))}|"
                n = e * 2
                return base if n == 1 else f"{base}^{{{n}}}"
            base = f"({self.factor(d)})"
        else:
            base = "(" + self.terms(list(k[1])) + ")"
        if e == 1:
            return base
        if e.denominator == 2:
            inner = base if e.numerator == 1 else f"{base}^{{{e.numerator}}}"
            return f"\\sqrt{{{inner}}}" if self.latex else f"√{inner}"
        return f"{base}^{{{e}}}" if self.latex else f"{base}^{e}"

    def product(self, atoms: list[tuple], tens: str) -> str:
        sep = " "
        parts = sorted(self.atom(k, e) for k, e in atoms)
        if tens:
            parts.append(tens)
        return sep.join(parts) if parts else "1"

    def frac(self, num: str, den: str) -> str:
        if not den:
            return num
        if self.latex:
            return f"\\frac{{{num}}}{{{den}}}"
        num = f"({num})" if _top_space(num) and (" + " in num or " - " in num) else num
        return f"{num}/({den})" if _top_space(den) else f"{num}/{den}"

    def mono(self, m: Mono) -> tuple[bool, str]:
        c, s, t = m
        num = [(k, e) for k, e in s if e > 0]
        den = [(k, -e) for k, e in s if e < 0]
        neg = c < 0
        c = abs(c)
        top = self.product(num, self.tensor(t))
        if c.numerator != 1:
            top = f"{c.numerator} {top}" if top != "1" else str(c.numerator)
        bottom = self.product(den, "") if den else ""
        if c.denominator != 1:
            bottom = f"{c.denominator} {bottom}".strip()
        return neg, self.frac(top, bottom)

    def group(self, g: Group) -> str:
        body = self.terms(g.terms)
        num = [(k, e) for k, e in g.factor.items() if e > 0]
        den = [(k, -e) for k, e in g.factor.items() if e < 0]
        if num:
            body = self.product(num, "") + (" \\left(" + body + "\\right)" if self.latex else f" ({body})")
        return self.frac(body, self.product(den, "") if den else "")

    def terms(self, ts: list) -> str:
        out = ""
        for i, t in enumerate(ts):
            if isinstance(t, Group):
                neg, s = t.neg, self.group(t)
            else:
                neg, s = self.mono(t)
            out += (" - " if neg else (" + " if i else "")) + s if (i or neg) else s
        return out.strip()


def readable_form(ein: Ein) -> Group | None:
    """The simplified operator form of a normalized EIN, or None."""
    try:
        return _group(_collect(_expand(ein.body)))
    except Unreadable:
        return None


def readable(ein: Ein, names: dict[int, str], latex: bool = True) -> str | None:
    """Operator notation of a normalized EIN over image-field probes, or None.
    `names` maps image parameters to the names printed for their fields."""
    g = readable_form(ein)
    if g is None:
        return None
    if not g.terms:
        return "0"
    try:
        return Style(latex, names, tuple(range(len(ein.index)))).group(g)
    except Unreadable:
        return None


# ---------------------------------------------------------------- value (for tests)


def form_value(g: Group, nidx: int, field):
    """The numeric value of a readable form: field(img, order) gives the probed field
    as a numpy array [component, derivative indices...].  Tests compare it with
    closed forms (the paper's eq. 27 and 30), which checks the simplification."""
    import numpy as np

    def factor(f: Factor):
        if f.kind == "fld":
            return field(f.parts[0].img, f.parts[0].order), list(f.idx)
        x, y, _ = f.parts
        (ax, lx), (ay, ly) = factor(x), factor(y)
        letters = {}
        lab = lambda ls: "".join(letters.setdefault(repr(i), chr(97 + len(letters))) for i in ls)  # noqa: E731
        out = [i for i in lx if i != "•"] + [i for i in ly if i != "•"]
        return np.einsum(f"{lab(lx)},{lab(ly)}->{lab(out)}", ax, ay), out

    def atom(k, e):
        if k[0] == "dot":
            return float(factor(k[1])[0]) ** float(e)
        return float(terms(list(k[1]))) ** float(e)

    def mono(m):
        c, s, t = m
        val = float(c)
        for k, e in s:
            val *= atom(k, e)
        if not t:
            return val * np.ones((3,) * nidx)
        letters = {i: chr(65 + i) for i in range(nidx)}
        arrs, subs = [], []
        for f in t:
            a, ls = factor(f)
            arrs.append(a)
            subs.append("".join(letters[i] for i in ls))
        return val * np.einsum(",".join(subs) + "->" + "".join(letters[i] for i in range(nidx)), *arrs)

    def terms(ts):
        return sum((group(x) if isinstance(x, Group) else mono(x)) for x in ts)

    def group(x: Group):
        v = terms(x.terms)
        for k, e in x.factor.items():
            v = v * atom(k, e)
        return -v if x.neg else v

    return group(g)
