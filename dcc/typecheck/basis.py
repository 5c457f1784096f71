"""The basis: Diderot's overloaded operators and builtin functions, as data.

Each name maps to a list of `Sig`s tried in order, first with exact argument
types, then allowing int -> real coercion (reference-semantics §2).  A
signature is written in a small pattern language:

    int bool string            those types
    real vec2 vec3             tensor[] tensor[2] tensor[3]
    T[σ,d]                     a tensor; σ τ (Greek) match any run of
                               dimensions, latin letters one dimension
    F(d)[σ]  I(d)[σ]  K        field, image, kernel
    seq                        any sequence;  T[]{d}  T[d]{d}  fixed sequences

A `fields=True` signature is "polymorphic over fields" (docs/design.md): if
any argument is a field, the tensor patterns are matched against the
fields' shapes, every field must have the same dimension, the result is a
field whose continuity is the minimum of the arguments' (decisions.md 4)
less `diff`, and tensor arguments are lifted to constant fields (`lift`),
except those listed in `keep_real` (the scalar of `scale`/`div`).  With
`lift=False` tensors and fields may not be mixed at all.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cache

from dcc.types import (
    BOOL,
    INT,
    STRING,
    BoolTy,
    FieldTy,
    ImageTy,
    IntTy,
    KernelTy,
    SeqTy,
    StringTy,
    TensorTy,
    Type,
)

KERNELS = {"tent": 0, "ctmr": 1, "bspln3": 2, "bspln5": 4, "c4hexic": 4, "c1tent": 1,
           "c2tent": 2, "c2ctmr": 2}


@dataclass(frozen=True)
class Sig:
    params: tuple[str, ...]
    result: str
    op: str
    attrs: tuple[tuple[str, object], ...] = ()
    fields: bool = False
    lift: bool = True
    keep_real: frozenset[int] = frozenset()
    order: tuple[int, ...] | None = None  # permutation of the arguments in the Prim
    diff: int = 0
    where: Callable[[dict], bool] | None = field(default=None, compare=False)


@dataclass(frozen=True)
class Resolution:
    sig: Sig
    ty: Type
    coerce: tuple[bool, ...]  # int -> real on this argument
    lift: tuple[bool, ...]    # tensor -> constant field on this argument
    dim: int | None           # field dimension in field mode


class ContinuityError(Exception):
    """Differentiating a field whose continuity is already 0."""

    def __init__(self, ty: FieldTy):
        self.ty = ty


def S(params: str, result: str, op: str, **kw) -> Sig:
    ps = tuple(p.strip() for p in params.split(";")) if params else ()
    if "attrs" in kw:
        kw["attrs"] = tuple(kw["attrs"].items())
    if "keep_real" in kw:
        kw["keep_real"] = frozenset(kw["keep_real"])
    return Sig(ps, result, op, **kw)


def _fn1(fn: str, fields: bool) -> list[Sig]:
    return [S("real", "real", "fn1", attrs={"fn": fn}, fields=fields)]


def _d23(b: dict) -> bool:
    return b["d"] in (2, 3)


BINOPS: dict[str, list[Sig]] = {
    "+": [S("int; int", "int", "iadd"), S("T[σ]; T[σ]", "T[σ]", "add", fields=True)],
    "-": [S("int; int", "int", "isub"), S("T[σ]; T[σ]", "T[σ]", "sub", fields=True)],
    "*": [S("int; int", "int", "imul"),
          S("real; real", "real", "mul", fields=True, lift=False),
          S("real; T[σ]", "T[σ]", "scale", fields=True, keep_real={0}),
          S("T[σ]; real", "T[σ]", "scale", fields=True, keep_real={1}, order=(1, 0))],
    "/": [S("int; int", "int", "idiv"),
          S("T[σ]; real", "T[σ]", "div", fields=True, keep_real={1})],
    "%": [S("int; int", "int", "imod")],
    "•": [S("T[σ,d]; T[d,τ]", "T[σ,τ]", "inner", fields=True)],
    "⊗": [S("T[σ,d]; T[e,τ]", "T[σ,d,e,τ]", "outer", fields=True)],
    ":": [S("T[σ,a,b]; T[a,b,τ]", "T[σ,τ]", "colon", fields=True)],
    "×": [S("vec3; vec3", "vec3", "cross", fields=True),
          S("vec2; vec2", "real", "cross", fields=True)],
    "⊛": [S("I(d)[σ]; K", "F(d)[σ]", "conv"), S("K; I(d)[σ]", "F(d)[σ]", "conv", order=(1, 0))],
    "&&": [S("bool; bool", "bool", "and")],
    "||": [S("bool; bool", "bool", "or")],
}
for _op, _i, _r in (("<", "ilt", "rlt"), ("<=", "ile", "rle"), (">", "igt", "rgt"),
                    (">=", "ige", "rge")):
    BINOPS[_op] = [S("int; int", "bool", _i), S("real; real", "bool", _r)]
for _op, _i, _r, _b, _s in (("==", "ieq", "req", "beq", "seq_str"),
                            ("!=", "ine", "rne", "bne", "sne_str")):
    BINOPS[_op] = [S("int; int", "bool", _i), S("real; real", "bool", _r),
                   S("bool; bool", "bool", _b), S("string; string", "bool", _s)]

UNOPS: dict[str, list[Sig]] = {
    "-": [S("int", "int", "ineg"), S("T[σ]", "T[σ]", "neg", fields=True)],
    "!": [S("bool", "bool", "not")],
    "|": [S("int", "int", "iabs"), S("T[σ]", "real", "norm", fields=True)],
}

DIFFOPS: dict[str, list[Sig]] = {
    "∇": [S("F(d)[]", "F(d)[d]", "grad", diff=1)],
    "∇⊗": [S("F(d)[σ]", "F(d)[σ,d]", "diff_outer", diff=1)],
    "∇•": [S("F(d)[σ,d]", "F(d)[σ]", "divergence", diff=1)],
    "∇×": [S("F(3)[3]", "F(3)[3]", "curl", diff=1), S("F(2)[2]", "F(2)[]", "curl", diff=1)],
}

FUNCTIONS: dict[str, list[Sig]] = {
    "atan2": [S("real; real", "real", "fn2", attrs={"fn": "atan2"})],
    "fmod": [S("real; real", "real", "fn2", attrs={"fn": "fmod"})],
    "min": [S("int; int", "int", "imin"), S("real; real", "real", "fn2", attrs={"fn": "min"})],
    "max": [S("int; int", "int", "imax"), S("real; real", "real", "fn2", attrs={"fn": "max"})],
    "pow": [S("real; real", "real", "pow")],
    "clamp": [S("real; real; T[σ]", "T[σ]", "clamp"), S("T[σ]; T[σ]; T[σ]", "T[σ]", "clamp"),
              S("I(d)[σ]", "I(d)[σ]", "border", attrs={"ctl": "clamp"})],
    "mirror": [S("I(d)[σ]", "I(d)[σ]", "border", attrs={"ctl": "mirror"})],
    "wrap": [S("I(d)[σ]", "I(d)[σ]", "border", attrs={"ctl": "wrap"})],
    "lerp": [S("T[σ]; T[σ]; real", "T[σ]", "lerp3"),
             S("T[σ]; T[σ]; real; real; real", "T[σ]", "lerp5")],
    "clerp": [S("T[σ]; T[σ]; real", "T[σ]", "clerp3"),
              S("T[σ]; T[σ]; real; real; real", "T[σ]", "clerp5")],
    "inner": BINOPS["•"],     # inner(u, v) = u • v and outer(u, v) = u ⊗ v, fields too
    "outer": BINOPS["⊗"],
    "normalize": [S("T[d]", "T[d]", "normalize", fields=True)],
    "trace": [S("T[d,d]", "real", "trace", fields=True)],
    "det": [S("T[d,d]", "real", "det", fields=True, where=_d23)],
    "inv": [S("T[d,d]", "T[d,d]", "inv", where=_d23)],
    "transpose": [S("T[a,b]", "T[b,a]", "transpose", fields=True)],
    "modulate": [S("T[σ]; T[σ]", "T[σ]", "modulate", fields=True)],
    "evals": [S("T[d,d]", "T[]{d}", "evals", where=_d23)],
    "evecs": [S("T[d,d]", "T[d]{d}", "evecs", where=_d23)],
    "length": [S("seq", "int", "length")],
    "size": [S("I(d)[σ]", "int{d}", "img_size")],     # 2.0: the sizes of an image's axes, x first
    "numActive": [S("", "int", "num_active")],
    "numStrands": [S("", "int", "num_strands")],
    "numStable": [S("", "int", "num_stable")],
    "real": [S("int", "real", "int2real"), S("real", "real", "")],
}
for _fn in ("sqrt", "cos", "acos", "sin", "asin", "tan", "atan", "exp"):
    FUNCTIONS[_fn] = _fn1(_fn, True)
for _fn in ("log", "log10", "log2", "ceil", "floor", "round", "trunc", "erf", "erfc"):
    FUNCTIONS[_fn] = _fn1(_fn, False)

# builtins checked by hand in dcc/typecheck/exprs.py (they depend on context)
SPECIAL = {"inside", "sphere"}

# ---------------------------------------------------------------- pattern matching

Pat = tuple


@cache
def parse_pat(s: str) -> Pat:
    named = {"real": "T[]", "vec2": "T[2]", "vec3": "T[3]", "vec4": "T[4]"}
    s = named.get(s, s)
    if s in ("int", "bool", "string", "K", "seq"):
        return (s,)
    if "{" in s:
        elem, n = s[:-1].split("{")
        return ("S", parse_pat(elem), _item(n) if n else None)
    if s.startswith("T["):
        return ("T", _items(s[2:-1]))
    kind, rest = s[0], s[2:]
    dim, shape = rest.split(")[")
    return (kind, _item(dim), _items(shape[:-1]))


def _item(x: str) -> int | str:
    return int(x) if x.isdigit() else x


def _items(s: str) -> tuple:
    return tuple(_item(x.strip()) for x in s.split(",")) if s.strip() else ()


def _is_run(x: object) -> bool:
    return isinstance(x, str) and x in "στυ"


def match_shape(items: tuple, shape: tuple[int, ...], b: dict) -> bool:
    runs = [i for i, x in enumerate(items) if _is_run(x)]
    if not runs:
        return len(items) == len(shape) and all(_bind(x, d, b) for x, d in zip(items, shape))
    r = runs[0]
    tail = len(items) - r - 1
    if len(shape) < len(items) - 1:
        return False
    mid = shape[r:len(shape) - tail]
    return (all(_bind(x, d, b) for x, d in zip(items[:r], shape[:r]))
            and all(_bind(x, d, b) for x, d in zip(items[r + 1:], shape[len(shape) - tail:]))
            and _bind(items[r], mid, b))


def _bind(x: object, v: object, b: dict) -> bool:
    if isinstance(x, int):
        return x == v
    if x in b:
        return b[x] == v
    b[x] = v
    return True


def subst_shape(items: tuple, b: dict) -> tuple[int, ...]:
    out: list[int] = []
    for x in items:
        if isinstance(x, int):
            out.append(x)
        elif _is_run(x):
            out.extend(b[x])
        else:
            out.append(b[x])
    return tuple(out)


def match(p: Pat, t: Type, b: dict, coerce: bool) -> tuple[bool, bool]:
    """(matches, needs int->real coercion)."""
    kind = p[0]
    if kind == "T":
        if isinstance(t, IntTy) and coerce:
            return match_shape(p[1], (), b), True
        return isinstance(t, TensorTy) and match_shape(p[1], t.shape, b), False
    if kind == "int":
        return isinstance(t, IntTy), False
    if kind == "bool":
        return isinstance(t, BoolTy), False
    if kind == "string":
        return isinstance(t, StringTy), False
    if kind == "K":
        return isinstance(t, KernelTy), False
    if kind == "seq":
        return isinstance(t, SeqTy), False
    if kind in ("F", "I"):
        cls = FieldTy if kind == "F" else ImageTy
        return (isinstance(t, cls) and _bind(p[1], t.dim, b) and match_shape(p[2], t.shape, b)), False
    return False, False


def build(p: Pat, b: dict, k: int | None) -> Type:
    kind = p[0]
    if kind == "T":
        return TensorTy(subst_shape(p[1], b))
    if kind == "int":
        return INT
    if kind == "bool":
        return BOOL
    if kind == "string":
        return STRING
    if kind == "S":
        n = p[2] if isinstance(p[2], int) or p[2] is None else b[p[2]]
        return SeqTy(build(p[1], b, k), n)
    dim = p[1] if isinstance(p[1], int) else b[p[1]]
    shape = subst_shape(p[2], b)
    if kind == "F":
        if dim == 1 and shape[-1:] == (1,):  # 1-D derivatives are scalars (§1.5)
            shape = shape[:-1]
        return FieldTy(k, dim, shape)
    return ImageTy(dim, shape)


def _min_k(ks: list[int | None]) -> int | None:
    real = [k for k in ks if k is not None]
    return min(real) if real else None


def try_sig(sig: Sig, args: list[Type], coerce: bool) -> Resolution | None:
    if len(sig.params) != len(args):
        return None
    pats = [parse_pat(p) for p in sig.params]
    fld = [t for t in args if isinstance(t, FieldTy)]
    b: dict = {}
    if sig.fields and fld:
        dims = {t.dim for t in fld}
        if len(dims) != 1:
            return None
        views = [TensorTy(t.shape) if isinstance(t, FieldTy) else t for t in args]
        flags = [match(p, t, b, coerce) for p, t in zip(pats, views)]
        if not all(ok for ok, _ in flags):
            return None
        lift = []
        for i, t in enumerate(args):
            is_tensor = not isinstance(t, FieldTy)
            if is_tensor and i not in sig.keep_real and not sig.lift:
                return None
            lift.append(is_tensor and i not in sig.keep_real)
        if sig.where and not sig.where(b):
            return None
        res = build(parse_pat(sig.result), b, None)
        assert isinstance(res, TensorTy)
        k, dim = _min_k([t.k for t in fld]), dims.pop()
        return Resolution(sig, FieldTy(k, dim, res.shape), tuple(c for _, c in flags),
                          tuple(lift), dim)
    flags = [match(p, t, b, coerce) for p, t in zip(pats, args)]
    if not all(ok for ok, _ in flags):
        return None
    if sig.where and not sig.where(b):
        return None
    k = _min_k([t.k for t in args if isinstance(t, (FieldTy, KernelTy))])
    if sig.diff and k is not None:
        if k - sig.diff < 0:
            raise ContinuityError(next(t for t in args if isinstance(t, FieldTy)))
        k -= sig.diff
    return Resolution(sig, build(parse_pat(sig.result), b, k), tuple(c for _, c in flags),
                      tuple(False for _ in args), None)


def resolve(sigs: list[Sig], args: list[Type]) -> Resolution | None:
    """The first signature matching `args` exactly, else the first matching with coercion."""
    for coerce in (False, True):
        for sig in sigs:
            r = try_sig(sig, args, coerce)
            if r is not None:
                return r
    return None


def arities(sigs: list[Sig]) -> list[int]:
    return sorted({len(s.params) for s in sigs})
