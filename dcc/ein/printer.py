"""Printers for EIN: ASCII (parseable), Unicode (like ein-pp) and LaTeX.

All three are total. `to_text` output is read back by `parser.parse_ein` /
`parse_term` to an equal term (round trip). Its grammar, loosest first:

    ein    lam(T0[3], T1![], F2(3)[3], V3(3)[], H4) <expr>_[3]
    expr   a + b + c  |  a - b          (a chain of one operator; mixed chains are parenthesised)
    term   a * b * c  |  a / b
    unary  -u  |  power                 (-2 is a constant, -(2) the negation of one)
    power  atom ^ n  |  atom ^ -n
    atom   2  3/4  T0[i0,1]  F1  conv(V0[i0], H1, [i2])  X3[i0]  delta(i0,i1)  eps(i0,i1,i2)
           eps2(i0,i1)  lift(e)  D[i0,i1](e)  probe(e, T2)  sum[i3=0..2](e)
           sqrt(e) ... sgn(e)  clamp(lo, hi, x)  (expr)

Index variables print as i<n>, constant indices as integers. Parameter
references carry their kind letter: T tensor, F field, V image, H kernel;
X<d>[i] is component i of the position of a closed-form field of dimension d
(x_i in Unicode and LaTeX).
"""

from __future__ import annotations

from fractions import Fraction
from typing import ClassVar

from .terms import (
    Add,
    Apply,
    C,
    Clamp,
    Const,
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
    Index,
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
)

ADD, MUL, UNARY, POW, ATOM = 1, 2, 3, 4, 5


def level(t: Term) -> int:
    """Binding strength of t's outermost operator."""
    match t:
        case Add() | Sub():
            return ADD
        case Prod() | Div():
            return MUL
        case Neg():
            return UNARY
        case PowInt():
            return POW
        case Const(v) if v < 0 or v.denominator != 1:
            return UNARY
    return ATOM


class Style:
    """ASCII glyphs; subclasses override what differs."""

    def index(self, i: Index) -> str:
        return str(i.k) if isinstance(i, C) else f"i{i.i}"

    def alpha(self, alpha: tuple) -> str:
        return "[" + ",".join(self.index(i) for i in alpha) + "]" if alpha else ""

    def const(self, v: Fraction) -> str:
        return str(v)

    def ref(self, kind: str, p: int, alpha: tuple) -> str:
        return f"{kind}{p}{self.alpha(alpha)}"

    def conv(self, t: Conv) -> str:
        dx = ", ".join(self.index(i) for i in t.dx)
        return f"conv({self.ref('V', t.img, t.alpha)}, H{t.krn}, [{dx}])"

    def call(self, name: str, *args: str) -> str:
        return f"{name}({', '.join(args)})"

    def coord(self, t: Coord) -> str:
        return f"X{t.dim}[{self.index(t.i)}]"

    def indices(self, name: str, ix: tuple) -> str:
        return f"{name}({','.join(self.index(i) for i in ix)})"

    def apply(self, dx: tuple, e: str) -> str:
        return f"D[{','.join(self.index(i) for i in dx)}]({e})"

    def sum(self, binds: tuple, e: str) -> str:
        return "sum[" + ", ".join(f"i{v}={lo}..{hi}" for v, lo, hi in binds) + f"]({e})"

    def op1(self, fn: str, e: str) -> str:
        return f"{fn}({e})"

    def power(self, base: str, n: int) -> str:
        return f"{base}^{n}"

    def neg(self, e: str) -> str:
        return f"-{e}"

    def paren(self, s: str) -> str:
        return f"({s})"

    def nary(self, op: str, parts: list[str]) -> str:
        return f" {op} ".join(parts)

    def div(self, a: str, b: str, ta: Term, tb: Term) -> str:
        return f"{a} / {b}"

    def lift(self, e: str) -> str:
        return f"lift({e})"

    def probe(self, e: str, pos: int) -> str:
        return f"probe({e}, T{pos})"

    def ein(self, params: list[str], body: str, index: tuple) -> str:
        return f"lam({', '.join(params)}) <{body}>_[{','.join(map(str, index))}]"

    def param(self, k: int, p: Param) -> str:
        shape = lambda s: "[" + ",".join(map(str, s)) + "]"
        match p:
            case TenParam(s, subst):
                return f"T{k}{'' if subst else '!'}{shape(s)}"
            case FldParam(d, s):
                return f"F{k}({d}){shape(s)}"
            case ImgParam(d, s):
                return f"V{k}({d}){shape(s)}"
            case KrnParam():
                return f"H{k}"
        raise TypeError(p)

    OPS: ClassVar[dict[str, str]] = {"add": "+", "sub": "-", "mul": "*"}
    PAREN_DIV: ClassVar[bool] = True  # whether Div operands need parentheses at MUL level


class UnicodeStyle(Style):
    """Glyphs of the reference's ein-pp: λ ⟨⟩ Σ δ ε ∂ ⊛."""

    def alpha(self, alpha: tuple) -> str:
        return "_{" + ",".join(self.index(i) for i in alpha) + "}" if alpha else ""

    def conv(self, t: Conv) -> str:
        d = "∂_{" + ",".join(self.index(i) for i in t.dx) + "}" if t.dx else ""
        return f"{self.ref('V', t.img, t.alpha)}⊛{d}H{t.krn}"

    def coord(self, t: Coord) -> str:
        return f"x_{{{self.index(t.i)}}}"

    def indices(self, name: str, ix: tuple) -> str:
        glyph = {"delta": "δ", "eps": "ε", "eps2": "ε"}[name]
        return glyph + "_{" + ",".join(self.index(i) for i in ix) + "}"

    def apply(self, dx: tuple, e: str) -> str:
        return "∂/∂x_{" + ",".join(self.index(i) for i in dx) + f"}}({e})"

    def sum(self, binds: tuple, e: str) -> str:
        return "Σ(" + ",".join(f"i{v}={lo}..{hi}" for v, lo, hi in binds) + f")⟨{e}⟩"

    def op1(self, fn: str, e: str) -> str:
        return {"sqrt": f"√({e})", "abs": f"|{e}|"}.get(fn, f"{fn}({e})")

    def power(self, base: str, n: int) -> str:
        return f"{base}^{{{n}}}"

    def lift(self, e: str) -> str:
        return f"«{e}»"

    def probe(self, e: str, pos: int) -> str:
        return f"Probe({e}, T{pos})"

    def ein(self, params: list[str], body: str, index: tuple) -> str:
        return f"λ({','.join(params)})⟨{body}⟩_{{{','.join(map(str, index))}}}"

    def param(self, k: int, p: Param) -> str:
        if isinstance(p, KrnParam):
            return f"H{k}"
        kind = {TenParam: "T", FldParam: "F", ImgParam: "V"}[type(p)]
        return f"{kind}{k}[{','.join(map(str, p.shape))}]"


class LatexStyle(Style):
    """LaTeX: \\sum, \\delta, \\frac, \\partial, \\circledast."""

    def index(self, i: Index) -> str:
        return str(i.k) if isinstance(i, C) else f"i_{{{i.i}}}"

    def alpha(self, alpha: tuple) -> str:
        return "_{" + " ".join(self.index(i) for i in alpha) + "}" if alpha else ""

    def const(self, v: Fraction) -> str:
        if v.denominator == 1:
            return str(v)
        sign = "-" if v < 0 else ""
        return f"{sign}\\frac{{{abs(v.numerator)}}}{{{v.denominator}}}"

    def ref(self, kind: str, p: int, alpha: tuple) -> str:
        return f"{kind}_{{{p}}}" + (f"{{}}{self.alpha(alpha)}" if alpha else "")

    def conv(self, t: Conv) -> str:
        d = "\\partial_{" + " ".join(self.index(i) for i in t.dx) + "}" if t.dx else ""
        return f"({self.ref('V', t.img, t.alpha)} \\circledast {d}H_{{{t.krn}}})"

    def coord(self, t: Coord) -> str:
        return f"x_{{{self.index(t.i)}}}"

    def call(self, name: str, *args: str) -> str:
        return f"\\mathrm{{{name}}}\\left({', '.join(args)}\\right)"

    def indices(self, name: str, ix: tuple) -> str:
        glyph = {"delta": "\\delta", "eps": "\\varepsilon", "eps2": "\\varepsilon"}[name]
        return glyph + "_{" + " ".join(self.index(i) for i in ix) + "}"

    def apply(self, dx: tuple, e: str) -> str:
        n = len(dx)
        top = "\\partial" if n == 1 else f"\\partial^{{{n}}}"
        den = " ".join(f"\\partial x_{{{self.index(i)}}}" for i in dx)
        return f"\\frac{{{top}}}{{{den}}}\\left({e}\\right)"

    def sum(self, binds: tuple, e: str) -> str:
        heads = "".join(f"\\sum_{{i_{{{v}}}={lo}}}^{{{hi}}}" for v, lo, hi in binds)
        return f"{heads} \\left({e}\\right)"

    def op1(self, fn: str, e: str) -> str:
        if fn == "sqrt":
            return f"\\sqrt{{{e}}}"
        if fn == "abs":
            return f"\\left|{e}\\right|"
        name = {"acos": "\\arccos", "asin": "\\arcsin", "atan": "\\arctan", "sgn": "\\operatorname{sgn}"}
        return f"{name.get(fn, chr(92) + fn)}\\left({e}\\right)"

    def power(self, base: str, n: int) -> str:
        return f"{{{base}}}^{{{n}}}"

    def paren(self, s: str) -> str:
        return f"\\left({s}\\right)"

    def div(self, a: str, b: str, ta: Term, tb: Term) -> str:
        return f"\\frac{{{a}}}{{{b}}}"

    def lift(self, e: str) -> str:
        return f"\\mathrm{{lift}}\\left({e}\\right)"

    def probe(self, e: str, pos: int) -> str:
        return f"\\left.{e}\\right|_{{T_{{{pos}}}}}"

    def param(self, k: int, p: Param) -> str:
        if isinstance(p, KrnParam):
            return f"H_{{{k}}}"
        kind = {TenParam: "T", FldParam: "F", ImgParam: "V"}[type(p)]
        return f"{kind}_{{{k}}}[{','.join(map(str, p.shape))}]"

    def ein(self, params: list[str], body: str, index: tuple) -> str:
        return f"\\lambda({', '.join(params)})\\langle {body} \\rangle_{{{','.join(map(str, index))}}}"

    OPS: ClassVar[dict[str, str]] = {"add": "+", "sub": "-", "mul": "\\,"}
    PAREN_DIV: ClassVar[bool] = False


def _render(t: Term, st: Style) -> str:
    """t in style st, parenthesising by operator level."""
    r = lambda e: _render(e, st)

    def at(e: Term, need: int) -> str:
        s = r(e)
        return st.paren(s) if level(e) < need else s

    match t:
        case Const(v):
            return st.const(v)
        case Tensor(p, alpha):
            return st.ref("T", p, alpha)
        case Field(p, alpha):
            return st.ref("F", p, alpha)
        case Conv():
            return st.conv(t)
        case Coord():
            return st.coord(t)
        case Delta(i, j):
            return st.indices("delta", (i, j))
        case Epsilon(i, j, k):
            return st.indices("eps", (i, j, k))
        case Eps2(i, j):
            return st.indices("eps2", (i, j))
        case Lift(e):
            return st.lift(r(e))
        case Apply(dx, e):
            return st.apply(dx, r(e))
        case Probe(e, pos):
            return st.probe(r(e), pos)
        case Sum(binds, e):
            return st.sum(binds, r(e))
        case Op1(fn, e):
            return st.op1(fn, r(e))
        case Clamp(lo, hi, x):
            return st.call("clamp", r(lo), r(hi), r(x))
        case PowInt(e, n):
            return st.power(at(e, ATOM), n)
        case Neg(e):
            s = at(e, UNARY)
            return st.neg(st.paren(s) if s[:1].isdigit() else s)
        case Add(ts):
            return st.nary(st.OPS["add"], [at(e, MUL) for e in ts])
        case Sub(a, b):
            return st.nary(st.OPS["sub"], [at(a, MUL), at(b, MUL)])
        case Prod(ts):
            return st.nary(st.OPS["mul"], [at(e, UNARY) for e in ts])
        case Div(a, b):
            need = UNARY if st.PAREN_DIV else ADD
            return st.div(at(a, need), at(b, need), a, b)
    raise TypeError(f"not an EIN term: {t!r}")


def _render_ein(ein: Ein | Term, st: Style) -> str:
    if not isinstance(ein, Ein):
        return _render(ein, st)
    params = [st.param(k, p) for k, p in enumerate(ein.params)]
    return st.ein(params, _render(ein.body, st), ein.index)


def to_text(ein: Ein | Term) -> str:
    """ASCII form, parseable by parse_ein / parse_term."""
    return _render_ein(ein, Style())


def to_unicode(ein: Ein | Term) -> str:
    """Unicode form in the manner of the reference's ein-pp."""
    return _render_ein(ein, UnicodeStyle())


def to_latex(ein: Ein | Term) -> str:
    """LaTeX form (math mode)."""
    return _render_ein(ein, LatexStyle())
