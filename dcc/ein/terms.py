"""EIN terms: λ(params)⟨body⟩_index (reference-semantics section 1.6).

An `Ein` is an operator: positional parameters (tensors, fields, images, kernels),
an `index` tuple giving the ranges of the free output indices V0 .. Vn-1, and a
body evaluated once per index tuple. The body is built from the term classes
below. Index variables bound by `Sum` are numbered from n upwards; a variable is
never bound twice on one path from the root (substitute and the rewrite rules
keep this, renaming binders where a term moves under a `Sum`).

Every class is a frozen, slotted dataclass with tuple fields. Hashes are cached
on first use and equality short-circuits on identity and hash, so terms are cheap
dictionary keys (CSE, memoised normalisation). Lists passed to constructors are
converted to tuples.
"""

from __future__ import annotations

import dataclasses
from fractions import Fraction
from typing import Any, TypeAlias

OP1_FUNCS = ("exp", "sqrt", "cos", "acos", "sin", "asin", "tan", "atan", "abs", "sgn")


# Interning: every child of a node is replaced, when the node is made, by the one
# canonical instance of its structure, so children of equal terms are the same
# objects and __eq__ never descends more than one level.  The table lives for one
# compilation (clear_intern).
_INTERN: dict = {}
_NODE_TYPES: set[type] = set()


def clear_intern() -> None:
    _INTERN.clear()


def _canon(v: Any) -> Any:
    t = type(v)
    if t in _NODE_TYPES:
        return _INTERN.setdefault(v, v)
    if t is tuple and v:
        out = tuple(_canon(x) for x in v)
        return out if any(a is not b for a, b in zip(out, v)) else v
    return v


def _interned_post_init(own):
    """__post_init__: the class's own check (if any), then list fields become
    tuples and children are interned, in one pass over the fields."""
    def post(self: Any) -> None:
        if own is not None:
            own(self)
        for n in self.__class__._child_names:
            v = getattr(self, n)
            c = _canon(tuple(tuple(x) if isinstance(x, list) else x for x in v) if isinstance(v, list) else v)
            if c is not v:
                object.__setattr__(self, n, c)
    return post


def node(cls: type) -> type:
    """Frozen slotted dataclass with a cached structural hash and a fast __eq__;
    its children are interned."""
    cls.__annotations__ = {**cls.__annotations__, "_h": "int"}
    cls._h = dataclasses.field(default=-1, init=False, repr=False, compare=False)
    cls.__post_init__ = _interned_post_init(cls.__dict__.get("__post_init__"))
    cls = dataclasses.dataclass(frozen=True, slots=True)(cls)
    _NODE_TYPES.add(cls)
    cls._child_names = tuple(f.name for f in dataclasses.fields(cls) if f.name != "_h")
    names = tuple(f.name for f in dataclasses.fields(cls) if f.name != "_h")
    tag = cls.__name__

    def __hash__(self: Any) -> int:
        h = self._h
        if h == -1:
            h = hash((tag, *(getattr(self, n) for n in names)))
            object.__setattr__(self, "_h", h)
        return h

    def __eq__(self: Any, other: object) -> bool:
        if self is other:
            return True
        if other.__class__ is not self.__class__:
            return NotImplemented
        if hash(self) != hash(other):
            return False
        return all(getattr(self, n) == getattr(other, n) for n in names)

    def __reduce__(self: Any) -> tuple:
        return (cls, tuple(getattr(self, n) for n in names))  # the cached hash is not pickled

    cls.__hash__ = __hash__
    cls.__eq__ = __eq__
    cls.__reduce__ = __reduce__
    return cls


# ---- indices ---------------------------------------------------------------


@node
class V:
    """Index variable i (free if i < len(index), else bound by a Sum)."""

    i: int


@node
class C:
    """Constant index k."""

    k: int


Index: TypeAlias = V | C
Alpha: TypeAlias = tuple[Index, ...]
Bind: TypeAlias = tuple[int, int, int]  # (variable, lo, hi), bounds inclusive

# ---- parameters --------------------------------------------------------------


@node
class TenParam:
    """A tensor argument; subst=False marks it as never beta-reduced."""

    shape: tuple[int, ...]
    subst: bool = True


@node
class FldParam:
    """A field argument field(dim)[shape]; always substituted before code generation."""

    dim: int
    shape: tuple[int, ...]


@node
class ImgParam:
    """An image argument image(dim)[shape]."""

    dim: int
    shape: tuple[int, ...]


@node
class KrnParam:
    """A kernel argument."""


Param: TypeAlias = TenParam | FldParam | ImgParam | KrnParam

# ---- body terms --------------------------------------------------------------


@node
class Const:
    """A rational constant."""

    value: Fraction

    def __post_init__(self) -> None:
        if not isinstance(self.value, Fraction):
            object.__setattr__(self, "value", Fraction(self.value))


@node
class Tensor:
    """Component alpha of tensor parameter p."""

    p: int
    alpha: Alpha


@node
class Field:
    """Component alpha of field parameter p (a field-valued term)."""

    p: int
    alpha: Alpha


@node
class Delta:
    """Kronecker δ_ij."""

    i: Index
    j: Index


@node
class Epsilon:
    """3-D Levi-Civita ε_ijk."""

    i: Index
    j: Index
    k: Index


@node
class Eps2:
    """2-D Levi-Civita ε_ij."""

    i: Index
    j: Index


@node
class Lift:
    """Tensor term e viewed as a constant field."""

    e: Term


@node
class Conv:
    """Component alpha of image param img ⊛ kernel param krn, with world derivatives dx."""

    img: int
    alpha: Alpha
    krn: int
    dx: Alpha


@node
class Coord:
    """Component i of the position x, as a field of dimension dim: the identity
    field x ↦ x_i that closed-form field functions are built from (i is C(0) in 1-D)."""

    dim: int
    i: Index


@node
class Apply:
    """∂/∂x_{dx} of the field term e (one derivative per index in dx)."""

    dx: Alpha
    e: Term


@node
class Probe:
    """Field term e probed at the position held by tensor parameter pos."""

    e: Term
    pos: int


@node
class Sum:
    """Σ over binds ((var, lo, hi), ...) of e, bounds inclusive."""

    binds: tuple[Bind, ...]
    e: Term


@node
class Neg:
    """-e."""

    e: Term


@node
class Op1:
    """fn(e), fn one of OP1_FUNCS."""

    fn: str
    e: Term

    def __post_init__(self) -> None:
        if self.fn not in OP1_FUNCS:
            raise ValueError(f"unknown Op1 function {self.fn!r}")


@node
class PowInt:
    """e^n for an integer n."""

    e: Term
    n: int


@node
class Sub:
    """a - b."""

    a: Term
    b: Term


@node
class Div:
    """a / b (pointwise)."""

    a: Term
    b: Term


@node
class Clamp:
    """min(max(x, lo), hi)."""

    lo: Term
    hi: Term
    x: Term


@node
class Add:
    """Σ terms (n-ary)."""

    terms: tuple[Term, ...]


@node
class Prod:
    """Π terms (n-ary)."""

    terms: tuple[Term, ...]


Term: TypeAlias = (
    Const | Tensor | Field | Delta | Epsilon | Eps2 | Lift | Conv | Coord | Apply | Probe | Sum
    | Neg | Op1 | PowInt | Sub | Div | Clamp | Add | Prod
)


@node
class Ein:
    """λ(params)⟨body⟩_index; the result has shape `index`."""

    params: tuple[Param, ...]
    index: tuple[int, ...]
    body: Term

    @property
    def shape(self) -> tuple[int, ...]:
        """The result shape (the ranges of V0 .. Vn-1)."""
        return self.index


ZERO = Const(Fraction(0))
ONE = Const(Fraction(1))


def const(value: int | Fraction | str) -> Const:
    """A constant from an int, Fraction or "a/b" string."""
    return Const(Fraction(value))


def free_alpha(n: int, start: int = 0) -> Alpha:
    """(V start, ..., V start+n-1)."""
    return tuple(V(start + i) for i in range(n))
