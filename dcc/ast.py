"""The Diderot abstract syntax tree (surface and typed forms).

Every node is a frozen, slotted dataclass with a `span` (dcc.diagnostics.Span)
as its first field.  The parser builds the *surface* tree (BinOp, UnaryOp,
Call, ...) with `ty=None`.  The type checker returns a new tree, the *typed*
tree, in which

* every expression has `ty` set to a dcc.types type;
* every operator application and builtin call is a `Prim` node whose `op` is a
  resolved name from `PRIM_OPS` (docs/design.md) — BinOp, UnaryOp, Norm, Diff
  and builtin Calls do not occur any more;
* coercions are explicit (`Prim("int2real", (e,))`, `Prim("lift", (tensor,))`);
* calls of user functions are `FuncCall`, probes of fields are `Probe`;
* names are `Var` with `kind` set ("input", "global", "state", "param", "local",
  "func", "strand", "iter").

Both the 1.0 (paper) and 2.0 syntaxes produce this same tree.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from dcc.diagnostics import Span
from dcc.types import Type

# ---------------------------------------------------------------- type syntax


@dataclass(frozen=True, slots=True)
class TypeExpr:
    """A type as written.  `name` is one of bool int string real vec2 vec3 vec4
    mat2 mat3 mat4 tensor field image kernel, or a strand name; `shape` is None
    for a bare `tensor` (Fig. 4's inferred return type); `k`, `dim` for fields,
    images and kernels; `seq` is None (no sequence), or ("fixed", n) /
    ("dynamic", None) for `T{n}` / `T{}` / `T[]` (nesting through `elem`)."""

    span: Span
    name: str
    shape: tuple[int, ...] | None = ()
    k: int | None = None
    dim: int | None = None
    seq: tuple[str, int | None] | None = None
    elem: TypeExpr | None = None


# ---------------------------------------------------------------- expressions


@dataclass(frozen=True, slots=True)
class IntLit:
    span: Span
    value: int
    ty: Type | None = None


@dataclass(frozen=True, slots=True)
class RealLit:
    """Real literal; `text` keeps the source spelling (π, ∞, nan, 1.5e3)."""

    span: Span
    value: float
    text: str = ""
    ty: Type | None = None


@dataclass(frozen=True, slots=True)
class BoolLit:
    span: Span
    value: bool
    ty: Type | None = None


@dataclass(frozen=True, slots=True)
class StringLit:
    span: Span
    value: str
    ty: Type | None = None


@dataclass(frozen=True, slots=True)
class Var:
    span: Span
    name: str
    kind: str = ""
    ty: Type | None = None


@dataclass(frozen=True, slots=True)
class BinOp:
    """Surface only.  op is the operator as a canonical glyph:
    + - * / % ^ • ⊗ × : ⊛ == != < <= > >= && || (`@`, `⋅` and OCR variants are
    mapped by the parser)."""

    span: Span
    op: str
    left: Expr
    right: Expr
    ty: Type | None = None


@dataclass(frozen=True, slots=True)
class UnaryOp:
    """Surface only: op is '-' or '!'."""

    span: Span
    op: str
    arg: Expr
    ty: Type | None = None


@dataclass(frozen=True, slots=True)
class Norm:
    """Surface only: |e|."""

    span: Span
    arg: Expr
    ty: Type | None = None


@dataclass(frozen=True, slots=True)
class Diff:
    """Surface only: op is '∇', '∇⊗', '∇•' or '∇×' applied to a field expression."""

    span: Span
    op: str
    arg: Expr
    ty: Type | None = None


@dataclass(frozen=True, slots=True)
class Call:
    """Surface only: f(args) — a user function, a builtin, or a field probe."""

    span: Span
    func: Expr
    args: tuple[Expr, ...]
    ty: Type | None = None


@dataclass(frozen=True, slots=True)
class Index:
    """e[i, j, :] on tensors and fields; a slice ':' is None.  In the typed tree
    it is `Prim("index", (e,), attrs=(("indices", (i or None, ...)),))` with
    constant indices, or `Prim("index_dyn", (e, i, ...))` for run-time ints."""

    span: Span
    arg: Expr
    indices: tuple[Expr | None, ...]
    ty: Type | None = None


@dataclass(frozen=True, slots=True)
class SeqIndex:
    """s{i} (1.0) — also used for s[i] when s is a sequence (2.0 syntax)."""

    span: Span
    seq: Expr
    index: Expr
    ty: Type | None = None


@dataclass(frozen=True, slots=True)
class Select:
    """P.field — state variable of another strand."""

    span: Span
    arg: Expr
    field: str
    ty: Type | None = None


@dataclass(frozen=True, slots=True)
class Cond:
    """`then if cond else other`."""

    span: Span
    cond: Expr
    then: Expr
    other: Expr
    ty: Type | None = None


@dataclass(frozen=True, slots=True)
class TensorCons:
    """[a, b, c]: a tensor (or field) with a new first index."""

    span: Span
    elems: tuple[Expr, ...]
    ty: Type | None = None


@dataclass(frozen=True, slots=True)
class SeqCons:
    """{a, b}: a fixed sequence."""

    span: Span
    elems: tuple[Expr, ...]
    ty: Type | None = None


@dataclass(frozen=True, slots=True)
class StrandSet:
    """S.all / S.active / S.stable."""

    span: Span
    strand: str
    which: str
    ty: Type | None = None


@dataclass(frozen=True, slots=True)
class Comprehension:
    """`red { body | var in domain }` where red is '' (a sequence comprehension
    `{e | x in s}`) or one of all exists max min sum mean product."""

    span: Span
    red: str
    body: Expr
    var: str
    domain: Expr
    ty: Type | None = None


@dataclass(frozen=True, slots=True)
class Identity:
    """identity[d]."""

    span: Span
    dim: int
    ty: Type | None = None


@dataclass(frozen=True, slots=True)
class Zeros:
    """zeros[shape] (2.0)."""

    span: Span
    shape: tuple[int, ...]
    ty: Type | None = None


@dataclass(frozen=True, slots=True)
class LoadImage:
    """image("f.nrrd") / load_image("f.nrrd") — `what` is 'image'; load("f") /
    load_sequence("f") — `what` is 'sequence'."""

    span: Span
    what: str
    path: str
    ty: Type | None = None


@dataclass(frozen=True, slots=True)
class Range:
    """lo .. hi (inclusive), only as an iteration domain."""

    span: Span
    lo: Expr
    hi: Expr
    ty: Type | None = None


# typed-tree-only nodes


@dataclass(frozen=True, slots=True)
class Prim:
    """A resolved operator/builtin application (typed tree).  `op` is a name from
    docs/design.md's table; `attrs` holds static extras as (key, value) pairs,
    e.g. (("kernel", "bspln3"),) or (("indices", (0, None)),) or (("n", 2),)."""

    span: Span
    op: str
    args: tuple[Expr, ...]
    attrs: tuple[tuple[str, object], ...] = ()
    ty: Type | None = None

    def attr(self, key: str, default: object = None) -> object:
        for k, v in self.attrs:
            if k == key:
                return v
        return default


@dataclass(frozen=True, slots=True)
class FuncCall:
    """Call of a user function (typed tree)."""

    span: Span
    name: str
    args: tuple[Expr, ...]
    ty: Type | None = None


@dataclass(frozen=True, slots=True)
class Probe:
    """F(x): probe field F at position x (typed tree)."""

    span: Span
    field: Expr
    pos: Expr
    ty: Type | None = None


Expr = (
    IntLit | RealLit | BoolLit | StringLit | Var | BinOp | UnaryOp | Norm | Diff | Call | Index
    | SeqIndex | Select | Cond | TensorCons | SeqCons | StrandSet | Comprehension | Identity
    | Zeros | LoadImage | Range | Prim | FuncCall | Probe
)

# ---------------------------------------------------------------- statements


@dataclass(frozen=True, slots=True)
class Block:
    span: Span
    stmts: tuple[Stmt, ...]


@dataclass(frozen=True, slots=True)
class VarDecl:
    """`T x = e;` / `T x;` — a local, or (at strand level) a state variable."""

    span: Span
    type: TypeExpr
    name: str
    init: Expr | None
    ty: Type | None = None


@dataclass(frozen=True, slots=True)
class Assign:
    """x = e, x += e, ... (op is '=', '+=', '-=', '*=', '/=', '%=')."""

    span: Span
    name: str
    op: str
    value: Expr


@dataclass(frozen=True, slots=True)
class If:
    span: Span
    cond: Expr
    then: Stmt
    other: Stmt | None


@dataclass(frozen=True, slots=True)
class Foreach:
    """foreach (T x in domain) body — domain is a Range, a sequence or sphere(...)."""

    span: Span
    type: TypeExpr
    var: str
    domain: Expr
    body: Stmt


@dataclass(frozen=True, slots=True)
class Stabilize:
    span: Span


@dataclass(frozen=True, slots=True)
class Die:
    span: Span


@dataclass(frozen=True, slots=True)
class Continue:
    span: Span


@dataclass(frozen=True, slots=True)
class Return:
    span: Span
    value: Expr


@dataclass(frozen=True, slots=True)
class New:
    """new S(args);"""

    span: Span
    strand: str
    args: tuple[Expr, ...]


@dataclass(frozen=True, slots=True)
class Print:
    span: Span
    args: tuple[Expr, ...]


Stmt = Block | VarDecl | Assign | If | Foreach | Stabilize | Die | Continue | Return | New | Print

# ---------------------------------------------------------------- declarations


@dataclass(frozen=True, slots=True)
class InputDecl:
    span: Span
    type: TypeExpr
    name: str
    desc: str | None
    default: Expr | None
    ty: Type | None = None


@dataclass(frozen=True, slots=True)
class GlobalDecl:
    """A global variable, field or constant: `field#2(3)[] F = bspln3 ⊛ vol;`
    (`const` in 2.0 sets is_const).  A 2.0 closed-form field function
    `field#k(d)[s] F(vec3 x) = e;` has its parameter in `param` and e in `init`."""

    span: Span
    type: TypeExpr
    name: str
    init: Expr | None
    is_const: bool = False
    ty: Type | None = None
    param: Param | None = None


@dataclass(frozen=True, slots=True)
class Param:
    span: Span
    type: TypeExpr
    name: str
    ty: Type | None = None


@dataclass(frozen=True, slots=True)
class FuncDecl:
    """`function T f(params) = e;` (body is an Expr) or `{ ... return e; }` (a Block)."""

    span: Span
    ret: TypeExpr
    name: str
    params: tuple[Param, ...]
    body: Expr | Block
    ty: Type | None = None  # typed tree: the (possibly inferred) return type


@dataclass(frozen=True, slots=True)
class StateDecl:
    """A strand state variable; `output` marks outputs."""

    span: Span
    output: bool
    type: TypeExpr
    name: str
    init: Expr | None
    ty: Type | None = None


@dataclass(frozen=True, slots=True)
class Method:
    """name is 'update', 'stabilize', 'initialize' or 'start'."""

    span: Span
    name: str
    body: Block


@dataclass(frozen=True, slots=True)
class StrandDecl:
    span: Span
    name: str
    params: tuple[Param, ...]
    state: tuple[StateDecl, ...]
    methods: tuple[Method, ...]

    def method(self, name: str) -> Method | None:
        return next((m for m in self.methods if m.name == name), None)


@dataclass(frozen=True, slots=True)
class Iterator:
    span: Span
    var: str
    lo: Expr
    hi: Expr


@dataclass(frozen=True, slots=True)
class Initially:
    """`initially [S(args) | i in a..b, ...]` (kind 'array') or `{...}` ('collection').
    Iterators are listed outermost first (the last one varies fastest)."""

    span: Span
    kind: str
    strand: str
    args: tuple[Expr, ...]
    iters: tuple[Iterator, ...]


@dataclass(frozen=True, slots=True)
class GlobalBlock:
    """`global { ... }` (1.0) / `update { ... }` (2.0); also 2.0 `initialize`/`start`
    (kind 'update', 'initialize', 'start')."""

    span: Span
    kind: str
    body: Block


Decl = InputDecl | GlobalDecl | FuncDecl | StrandDecl | Initially | GlobalBlock


@dataclass(frozen=True, slots=True)
class Program:
    span: Span
    version: str  # "1.0" or "2.0"
    decls: tuple[Decl, ...]
    path: str = field(default="")
    # typed tree: properties the checker recorded (reference-semantics §1.1), e.g.
    # HasInputs StrandArray StrandsMayDie NewStrands StrandCommunication GlobalUpdate
    # GlobalReduce KillAll StabilizeAll HasStartMethod NeedsBSP
    props: frozenset[str] = field(default=frozenset())

    @property
    def strands(self) -> tuple[StrandDecl, ...]:
        return tuple(d for d in self.decls if isinstance(d, StrandDecl))

    @property
    def initially(self) -> Initially | None:
        return next((d for d in self.decls if isinstance(d, Initially)), None)
