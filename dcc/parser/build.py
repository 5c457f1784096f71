"""Lark callbacks that build the surface AST (dcc.ast) while the LALR parser runs.

The grammar (grammar/diderot.lark) is parsed with `keep_all_tokens`, so every
callback sees its keyword and punctuation tokens too; a node's span runs from
its first child to its last (1-based columns, end exclusive, as Lark's tokens).
No parse tree is ever built.  Glyph variants are canonicalised here: `⋅` is
`•`, `∇ ⊗` (with blanks) is `∇⊗`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from lark import Token, Transformer

from dcc import ast as A
from dcc.diagnostics import Span, error

REDUCTIONS = ("all", "exists", "max", "min", "sum", "mean", "product")
_SHAPES = {"vec2": (2,), "vec3": (3,), "vec4": (4,), "mat2": (2, 2), "mat3": (3, 3), "mat4": (4, 4)}
_ESCAPES = {"n": "\n", "t": "\t", "\\": "\\", '"': '"', "a": "\a", "b": "\b", "f": "\f",
            "r": "\r", "v": "\v"}
_BLOCK_KINDS = {"global": "update", "update": "update", "initialize": "initialize", "start": "start"}


@dataclass(frozen=True, slots=True)
class Items:
    """A list-valued grammar rule (args, params, iterators ...) with its span."""

    span: Span
    items: tuple


@dataclass(frozen=True, slots=True)
class Marker:
    """A small piece of syntax that is not an AST node (shape, `{n}`, `:`, ("desc"))."""

    span: Span
    what: str
    value: object = None


@dataclass(frozen=True, slots=True)
class SeqIterator:
    """`x in seq` in a strand-creation comprehension: the strands of seq's elements, in order."""

    span: Span
    var: str
    seq: A.Expr

    @property
    def index(self) -> str:
        return f"{self.var}__index"  # the hidden index (a name programs do not use)

    def iterator(self) -> A.Iterator:
        s = self.seq.span
        length = A.Call(s, A.Var(s, "length"), (self.seq,))
        return A.Iterator(self.span, self.index, A.IntLit(s, 0),
                          A.BinOp(s, "-", length, A.IntLit(s, 1)))


def _subst(node: object, name: str, by: A.Expr) -> object:
    """`node` with the free occurrences of variable `name` replaced by `by`."""
    if isinstance(node, A.Var):
        return by if node.name == name else node
    if isinstance(node, A.Comprehension) and node.var == name:
        return replace(node, domain=_subst(node.domain, name, by))
    if isinstance(node, tuple):
        return tuple(_subst(x, name, by) for x in node)
    if type(node).__module__ != "dcc.ast":
        return node
    changes = {f: _subst(getattr(node, f), name, by) for f in node.__slots__ if f != "span"}
    return replace(node, **changes)


def dim(t: Token) -> int | str:
    """A size in a type, `identity[d]` or `zeros[...]`: an int, or the name of an int
    constant (2.0), which dcc.parser.consts.resolve_dims replaces by its value."""
    return int(t) if t.type == "INT" else t.value


def tspan(t: Token) -> Span:
    return Span(t.line, t.column, t.end_line, t.end_column)


def span_of(x: object) -> Span:
    return tspan(x) if isinstance(x, Token) else x.span  # type: ignore[attr-defined]


def cover(children: list) -> Span:
    return span_of(children[0]).to(span_of(children[-1]))


def nodes(children: list) -> list:
    """The children that are not tokens."""
    return [c for c in children if not isinstance(c, Token)]


def items(children: list) -> tuple:
    """Contents of an optional Items child (args?, params?)."""
    return next((c.items for c in children if isinstance(c, Items)), ())


def after(children: list, tok: str) -> object | None:
    """The child following the first token whose text is `tok`."""
    for i, c in enumerate(children):
        if isinstance(c, Token) and c.value == tok and i + 1 < len(children):
            return children[i + 1]
    return None


def unescape(tok: Token) -> str:
    body, out, i = tok.value[1:-1], [], 0
    while i < len(body):
        c = body[i]
        if c != "\\":
            out.append(c)
            i += 1
            continue
        nxt = body[i + 1]
        if nxt in _ESCAPES:
            out.append(_ESCAPES[nxt])
            i += 2
        elif body[i + 1:i + 4].isdigit() and len(body[i + 1:i + 4]) == 3:
            out.append(chr(int(body[i + 1:i + 4])))
            i += 4
        else:
            col = tok.column + 1 + i
            raise error(Span(tok.line, col, tok.line, col + 2),
                        f"unknown escape sequence '\\{nxt}' in string literal")
    return "".join(out)


class AstBuilder(Transformer):
    """One method per aliased grammar rule; each returns a dcc.ast node."""

    # ---------------------------------------------------------------- program

    def start(self, c: list) -> A.Program:
        version = "1.0"
        decls = []
        for x in c:
            if isinstance(x, Marker) and x.what == "version":
                version = x.value  # type: ignore[assignment]
            else:
                decls.append(x)
        span = cover(c) if c else Span(1, 1, 1, 1)
        return A.Program(span, version, tuple(decls))

    def version(self, c: list) -> Marker:
        tok = c[0]
        nums = tok.value.split()[-1].split(".")
        major, minor = int(nums[0]), int(nums[1]) if len(nums) > 1 else 0
        if (major, minor) not in ((1, 0), (2, 0)):
            raise error(tspan(tok), f"unsupported Diderot version '{major}.{minor}' "
                                    "(dcc accepts 1.0 and 2.0)")
        return Marker(tspan(tok), "version", f"{major}.{minor}")

    # ---------------------------------------------------------------- declarations

    def input_decl(self, c: list) -> A.InputDecl:
        desc = next((x.value for x in c if isinstance(x, Marker) and x.what == "desc"), None)
        return A.InputDecl(cover(c), c[1], c[2].value, desc, after(c, "="))

    def desc(self, c: list) -> Marker:
        return Marker(cover(c), "desc", unescape(c[1]))

    def global_decl(self, c: list) -> A.GlobalDecl:
        return A.GlobalDecl(cover(c), c[0], c[1].value, after(c, "="))

    def cfield_decl(self, c: list) -> A.GlobalDecl:
        return A.GlobalDecl(cover(c), c[0], c[1].value, after(c, "="), param=c[3])

    def cfield_decl_bare(self, c: list) -> A.GlobalDecl:
        """`F(x) = e`: the parameter's type (vecd, or real) follows from the field's."""
        param = A.Param(tspan(c[3]), None, c[3].value)  # type: ignore[arg-type]
        return A.GlobalDecl(cover(c), c[0], c[1].value, after(c, "="), param=param)

    def const_decl(self, c: list) -> A.GlobalDecl:
        return A.GlobalDecl(cover(c), c[1], c[2].value, after(c, "="), is_const=True)

    def func_decl(self, c: list) -> A.FuncDecl:
        body = c[-1]
        return A.FuncDecl(cover(c), c[1], c[2].value, items(c[:-1]), body.items[0])

    def ret_type(self, c: list) -> A.TypeExpr:
        return c[0]

    def bare_tensor(self, c: list) -> A.TypeExpr:
        return A.TypeExpr(tspan(c[0]), "tensor", shape=None)

    def expr_body(self, c: list) -> Items:
        return Items(cover(c), (c[1],))

    def block_body(self, c: list) -> Items:
        return Items(cover(c), (c[0],))

    def params(self, c: list) -> Items:
        return Items(cover(c), tuple(nodes(c)))

    def param(self, c: list) -> A.Param:
        return A.Param(cover(c), c[0], c[1].value)

    def strand_decl(self, c: list) -> A.StrandDecl:
        state = tuple(x for x in c if isinstance(x, A.StateDecl))
        methods = tuple(x for x in c if isinstance(x, A.Method))
        return A.StrandDecl(cover(c), c[1].value, items(c), state, methods)

    def state_decl(self, c: list) -> A.StateDecl:
        out = isinstance(c[0], Token) and c[0].value == "output"
        rest = c[1:] if out else c
        return A.StateDecl(cover(c), out, rest[0], rest[1].value, after(rest, "="))

    def method(self, c: list) -> A.Method:
        return A.Method(cover(c), c[0].value, c[1])

    def method_name(self, c: list) -> Token:
        return c[0]

    def _initially(self, kind: str, c: list) -> A.Initially:
        strand, args = next(x for x in c if isinstance(x, tuple))
        iters = next(x.items for x in c if isinstance(x, Items))
        for it in iters:  # `x in seq` (2.0): x is seq{i} for a hidden index i in 0..length(seq)-1
            if isinstance(it, SeqIterator):
                args = tuple(_subst(a, it.var, A.SeqIndex(it.seq.span, it.seq, A.Var(it.span, it.index)))
                             for a in args)
        iters = tuple(x.iterator() if isinstance(x, SeqIterator) else x for x in iters)
        return A.Initially(cover(c), kind, strand, args, iters)

    def initially_array(self, c: list) -> A.Initially:
        return self._initially("array", c)

    def initially_collection(self, c: list) -> A.Initially:
        return self._initially("collection", c)

    def create_app(self, c: list) -> tuple:
        return (c[0].value, items(c))

    def iters(self, c: list) -> Items:
        return Items(cover(c), tuple(nodes(c)))

    def iterator(self, c: list) -> A.Iterator:
        return A.Iterator(cover(c), c[0].value, c[2], c[4])

    def seq_iterator(self, c: list) -> SeqIterator:
        return SeqIterator(cover(c), c[0].value, c[2])

    def global_block(self, c: list) -> A.GlobalBlock:
        return A.GlobalBlock(cover(c), _BLOCK_KINDS[c[0].value], c[1])

    def block_kw(self, c: list) -> Token:
        return c[0]

    # ---------------------------------------------------------------- types

    def type(self, c: list) -> A.TypeExpr:
        t = c[0]
        for sd in c[1:]:
            seq = ("dynamic", None) if sd.value is None else ("fixed", sd.value)
            t = A.TypeExpr(t.span.to(sd.span), t.name, t.shape, t.k, t.dim, seq, t)
        return t

    def image_type(self, c: list) -> A.TypeExpr:
        return A.TypeExpr(cover(c), "image", c[4].value, dim=dim(c[2]))

    def field_type(self, c: list) -> A.TypeExpr:
        return A.TypeExpr(cover(c), "field", c[6].value, k=int(c[2]), dim=dim(c[4]))

    def field_type_inf(self, c: list) -> A.TypeExpr:
        return A.TypeExpr(cover(c), "field", c[4].value, k=None, dim=dim(c[2]))

    def kernel_type(self, c: list) -> A.TypeExpr:
        return A.TypeExpr(cover(c), "kernel", (), k=int(c[2]))

    def tensor_type(self, c: list) -> A.TypeExpr:
        return A.TypeExpr(cover(c), "tensor", c[1].value)

    def simple_type(self, c: list) -> A.TypeExpr:
        name = c[0].value
        return A.TypeExpr(tspan(c[0]), name, _SHAPES.get(name, ()))

    def base_type(self, c: list) -> A.TypeExpr:
        return c[0]

    def named_type(self, c: list) -> A.TypeExpr:
        return A.TypeExpr(tspan(c[0]), c[0].value)

    def shape(self, c: list) -> Marker:
        return Marker(cover(c), "shape", tuple(dim(x) for x in c if x.type in ("INT", "NAME")))

    def seq_dim(self, c: list) -> Marker:
        n = dim(c[1]) if len(c) == 3 else None
        return Marker(cover(c), "seq", n)

    # ---------------------------------------------------------------- statements

    def block(self, c: list) -> A.Block:
        return A.Block(cover(c), tuple(c[1:-1]))

    def var_decl(self, c: list) -> A.VarDecl:
        return A.VarDecl(cover(c), c[0], c[1].value, after(c, "="))

    def assign(self, c: list) -> A.Assign:
        return A.Assign(cover(c), c[0].value, c[1].value, c[2])

    def if_stmt(self, c: list) -> A.If:
        return A.If(cover(c), c[2], c[4], c[6] if len(c) > 5 else None)

    def foreach(self, c: list) -> A.Foreach:
        return A.Foreach(cover(c), c[2], c[3].value, c[5], c[7])

    def simple_stmt(self, c: list) -> A.Stmt:
        cls = {"stabilize": A.Stabilize, "die": A.Die, "continue": A.Continue}[c[0].value]
        return cls(cover(c))

    def simple_kw(self, c: list) -> Token:
        return c[0]

    def return_stmt(self, c: list) -> A.Return:
        return A.Return(cover(c), c[1])

    def new_stmt(self, c: list) -> A.New:
        return A.New(cover(c), c[1].value, items(c))

    def print_stmt(self, c: list) -> A.Print:
        return A.Print(cover(c), items(c))

    # ---------------------------------------------------------------- expressions

    def cond(self, c: list) -> A.Cond:
        return A.Cond(cover(c), c[2], c[0], c[4])

    def binop(self, c: list) -> A.BinOp:
        op = "•" if c[1].value == "⋅" else c[1].value
        return A.BinOp(cover(c), op, c[0], c[2])

    def power(self, c: list) -> A.BinOp:
        return A.BinOp(cover(c), "^", c[0], c[2])

    def unop(self, c: list) -> A.UnaryOp:
        return A.UnaryOp(cover(c), c[0].value, c[1])

    def diff(self, c: list) -> A.Diff:
        op = "".join(c[0].value.split()).replace("⋅", "•")
        return A.Diff(cover(c), op, c[1])

    def call(self, c: list) -> A.Call:
        return A.Call(cover(c), c[0], items(c))

    def index(self, c: list) -> A.Index:
        idx = tuple(None if isinstance(x, Marker) else x for x in c[2].items)
        return A.Index(cover(c), c[0], idx)

    def select(self, c: list) -> A.Select:
        return A.Select(cover(c), c[0], c[2].value)

    def seq_index(self, c: list) -> A.SeqIndex:
        return A.SeqIndex(cover(c), c[0], c[2])

    def reduction(self, c: list) -> A.Comprehension:
        red = c[0]
        if not (isinstance(red, A.Var) and red.name in REDUCTIONS):
            raise error(red.span, "expected a reduction (" + ", ".join(REDUCTIONS)
                        + ") before '{ ... | ... }'")
        return A.Comprehension(cover(c), red.name, c[2], c[4].value, c[6])

    def seq_comp(self, c: list) -> A.Comprehension:
        return A.Comprehension(cover(c), "", c[1], c[3].value, c[5])

    def var(self, c: list) -> A.Var:
        return A.Var(tspan(c[0]), c[0].value)

    def kernel_var(self, c: list) -> A.Var:
        return A.Var(cover(c), f"{c[0].value}#{int(c[2])}")

    def int_lit(self, c: list) -> A.IntLit:
        return A.IntLit(tspan(c[0]), int(c[0].value))

    def real_lit(self, c: list) -> A.RealLit:
        t = c[0]
        value = {"π": math.pi, "∞": math.inf}.get(t.value)
        return A.RealLit(tspan(t), float(t.value) if value is None else value, t.value)

    def string_lit(self, c: list) -> A.StringLit:
        return A.StringLit(tspan(c[0]), unescape(c[0]))

    def bool_lit(self, c: list) -> A.BoolLit:
        return A.BoolLit(tspan(c[0]), c[0].value == "true")

    def nan_lit(self, c: list) -> A.RealLit:
        return A.RealLit(tspan(c[0]), math.nan, "nan")

    def nan_tensor(self, c: list) -> A.Expr:
        span = cover(c)

        def build(shape: tuple[int, ...]) -> A.Expr:
            if not shape:
                return A.RealLit(span, math.nan, "nan")
            return A.TensorCons(span, tuple(build(shape[1:]) for _ in range(shape[0])))

        if any(isinstance(d, str) for d in c[1].value):
            raise error(c[1].span, "the sizes of 'nan[...]' must be int literals")
        return build(c[1].value)

    def paren(self, c: list) -> A.Expr:
        return replace(c[1], span=cover(c))  # the caret covers the parentheses

    def tensor_cons(self, c: list) -> A.TensorCons:
        return A.TensorCons(cover(c), tuple(nodes(c)))

    def seq_cons(self, c: list) -> A.SeqCons:
        return A.SeqCons(cover(c), tuple(nodes(c)))

    def norm(self, c: list) -> A.Norm:
        return A.Norm(cover(c), c[1])

    def identity(self, c: list) -> A.Identity:
        return A.Identity(cover(c), dim(c[2]))

    def zeros(self, c: list) -> A.Zeros:
        return A.Zeros(cover(c), c[1].value)

    def conversion(self, c: list) -> A.Call:
        return A.Call(cover(c), A.Var(tspan(c[0]), c[0].value), (c[2],))

    def load(self, c: list) -> A.LoadImage:
        what = "image" if c[0].value in ("image", "load_image") else "sequence"
        return A.LoadImage(cover(c), what, unescape(c[2]))

    def load_kw(self, c: list) -> Token:
        return c[0]

    def args(self, c: list) -> Items:
        return Items(cover(c), tuple(nodes(c)))

    def indices(self, c: list) -> Items:
        return Items(cover(c), tuple(x for x in c if not isinstance(x, Token)))

    def slice(self, c: list) -> Marker:
        return Marker(tspan(c[0]), "slice")

    def domain(self, c: list) -> A.Expr:
        return c[0] if len(c) == 1 else A.Range(cover(c), c[0], c[2])
