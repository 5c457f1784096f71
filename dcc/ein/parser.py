"""Parser for the ASCII form of EIN written by `printer.to_text` (grammar there).

Hand-written recursive descent over a regex tokenizer. `parse_ein` reads a whole
operator, `parse_term` a body term. Chains of one operator build one node
(`a + b + c` is a 3-term Add, `a - b - c` is Sub(Sub(a, b), c)); a chain that
mixes operators associates to the left. Errors raise `EinSyntaxError` with the
offending position.
"""

from __future__ import annotations

import re
from fractions import Fraction

from .terms import (
    OP1_FUNCS,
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
    V,
)

_TOKEN = re.compile(r"\s*(?:(\d+(?:\.\d+)?(?:/\d+)?)|([A-Za-z][A-Za-z0-9]*)|(\.\.|[-+*/^()\[\],<>_=!]))")
_REF = re.compile(r"([TFVH])(\d+)$")
_VAR = re.compile(r"i(\d+)$")
_COORD = re.compile(r"X(\d)$")


class EinSyntaxError(ValueError):
    """A malformed EIN text; the message names the position."""


class _Parser:
    def __init__(self, text: str) -> None:
        self.text = text
        self.toks: list[tuple[str, str, int]] = []
        pos = 0
        while pos < len(text):
            m = _TOKEN.match(text, pos)
            if not m:
                if text[pos:].strip() == "":
                    break
                raise EinSyntaxError(f"unexpected character at {pos}: {text[pos:pos + 10]!r}")
            kind = "num" if m.group(1) else "name" if m.group(2) else "op"
            self.toks.append((kind, m.group(m.lastindex), m.start(m.lastindex)))
            pos = m.end()
        self.i = 0

    # -- token helpers --
    def peek(self, ahead: int = 0) -> str | None:
        k = self.i + ahead
        return self.toks[k][1] if k < len(self.toks) else None

    def kind(self) -> str | None:
        return self.toks[self.i][0] if self.i < len(self.toks) else None

    def next(self) -> str:
        if self.i >= len(self.toks):
            raise EinSyntaxError("unexpected end of input")
        tok = self.toks[self.i][1]
        self.i += 1
        return tok

    def expect(self, tok: str) -> None:
        got = self.next()
        if got != tok:
            at = self.toks[self.i - 1][2]
            raise EinSyntaxError(f"expected {tok!r} at {at}, got {got!r}")

    def accept(self, tok: str) -> bool:
        if self.peek() == tok:
            self.i += 1
            return True
        return False

    def done(self) -> None:
        if self.i != len(self.toks):
            raise EinSyntaxError(f"trailing input at {self.toks[self.i][2]}: {self.peek()!r}")

    def int_(self) -> int:
        sign = -1 if self.accept("-") else 1
        tok = self.next()
        if not tok.isdigit():
            raise EinSyntaxError(f"expected an integer, got {tok!r}")
        return sign * int(tok)

    def int_list(self, close: str) -> tuple[int, ...]:
        out = []
        while not self.accept(close):
            out.append(self.int_())
            if self.peek() != close:
                self.expect(",")
        return tuple(out)

    # -- Ein and params --
    def ein(self) -> Ein:
        self.expect("lam")
        self.expect("(")
        params: list[Param] = []
        while not self.accept(")"):
            params.append(self.param(len(params)))
            if self.peek() != ")":
                self.expect(",")
        self.expect("<")
        body = self.expr()
        self.expect(">")
        self.expect("_")
        self.expect("[")
        return Ein(tuple(params), self.int_list("]"), body)

    def param(self, k: int) -> Param:
        tok = self.next()
        m = _REF.match(tok)
        if not m or int(m.group(2)) != k:
            raise EinSyntaxError(f"expected parameter {k}, got {tok!r}")
        kind = m.group(1)
        if kind == "H":
            return KrnParam()
        subst = not (kind == "T" and self.accept("!"))
        dim = None
        if kind in "FV":
            self.expect("(")
            dim = self.int_()
            self.expect(")")
        self.expect("[")
        shape = self.int_list("]")
        if kind == "T":
            return TenParam(shape, subst)
        return FldParam(dim, shape) if kind == "F" else ImgParam(dim, shape)

    # -- expressions --
    def expr(self) -> Term:
        t = self.term()
        chain: list[Term] | None = None
        while self.peek() in ("+", "-"):
            op = self.next()
            rhs = self.term()
            if op == "+":
                chain = (chain or [t]) + [rhs]
                t = Add(tuple(chain))
            else:
                chain, t = None, Sub(t, rhs)
        return t

    def term(self) -> Term:
        t = self.unary()
        chain: list[Term] | None = None
        while self.peek() in ("*", "/"):
            op = self.next()
            rhs = self.unary()
            if op == "*":
                chain = (chain or [t]) + [rhs]
                t = Prod(tuple(chain))
            else:
                chain, t = None, Div(t, rhs)
        return t

    def unary(self) -> Term:
        if self.accept("-"):
            if self.kind() == "num":
                return self.power(Const(-Fraction(self.next())))
            return Neg(self.unary())
        return self.power(self.atom())

    def power(self, base: Term) -> Term:
        while self.accept("^"):
            base = PowInt(base, self.int_())
        return base

    def atom(self) -> Term:
        if self.kind() == "num":
            return Const(Fraction(self.next()))
        tok = self.next()
        if tok == "(":
            t = self.expr()
            self.expect(")")
            return t
        m = _REF.match(tok)
        if m and m.group(1) in "TF":
            p = int(m.group(2))
            alpha = self.alpha() if self.peek() == "[" else ()
            return Tensor(p, alpha) if m.group(1) == "T" else Field(p, alpha)
        m = _COORD.match(tok)
        if m:
            (i,) = self.alpha()
            return Coord(int(m.group(1)), i)
        return self.call(tok)

    def call(self, name: str) -> Term:
        if name == "D":
            dx = self.alpha()
            return Apply(dx, self.paren_expr())
        if name == "sum":
            return self.sum()
        self.expect("(")
        match name:
            case "conv":
                t = self.conv()
            case "delta" | "eps" | "eps2":
                ix = [self.index()]
                while self.accept(","):
                    ix.append(self.index())
                t = {"delta": Delta, "eps": Epsilon, "eps2": Eps2}[name](*ix)
            case "lift":
                t = Lift(self.expr())
            case "probe":
                e = self.expr()
                self.expect(",")
                t = Probe(e, self.ref("T"))
            case "clamp":
                lo = self.expr()
                self.expect(",")
                hi = self.expr()
                self.expect(",")
                t = Clamp(lo, hi, self.expr())
            case _ if name in OP1_FUNCS:
                t = Op1(name, self.expr())
            case _:
                raise EinSyntaxError(f"unknown name {name!r}")
        self.expect(")")
        return t

    def conv(self) -> Conv:
        img = self.ref("V")
        alpha = self.alpha() if self.peek() == "[" else ()
        self.expect(",")
        krn = self.ref("H")
        dx: tuple[Index, ...] = ()
        if self.accept(","):
            dx = self.alpha()
        return Conv(img, alpha, krn, dx)

    def sum(self) -> Sum:
        self.expect("[")
        binds = []
        while True:
            var = _VAR.match(self.next())
            if not var:
                raise EinSyntaxError("expected a summation variable i<n>")
            self.expect("=")
            lo = self.int_()
            self.expect("..")
            binds.append((int(var.group(1)), lo, self.int_()))
            if not self.accept(","):
                break
        self.expect("]")
        return Sum(tuple(binds), self.paren_expr())

    def paren_expr(self) -> Term:
        self.expect("(")
        t = self.expr()
        self.expect(")")
        return t

    def ref(self, kind: str) -> int:
        tok = self.next()
        m = _REF.match(tok)
        if not m or m.group(1) != kind:
            raise EinSyntaxError(f"expected a {kind} parameter, got {tok!r}")
        return int(m.group(2))

    def alpha(self) -> tuple[Index, ...]:
        self.expect("[")
        out: list[Index] = []
        while not self.accept("]"):
            out.append(self.index())
            if self.peek() != "]":
                self.expect(",")
        return tuple(out)

    def index(self) -> Index:
        tok = self.next()
        if tok.isdigit():
            return C(int(tok))
        m = _VAR.match(tok)
        if not m:
            raise EinSyntaxError(f"expected an index, got {tok!r}")
        return V(int(m.group(1)))


def parse_ein(text: str) -> Ein:
    """The Ein written in ASCII form."""
    p = _Parser(text)
    e = p.ein()
    p.done()
    return e


def parse_term(text: str) -> Term:
    """The body term written in ASCII form."""
    p = _Parser(text)
    t = p.expr()
    p.done()
    return t
