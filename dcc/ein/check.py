"""Well-formedness checker for EIN operators (the IR checker's EIN part).

`check_ein(ein)` returns a list of problems (empty when well formed):

* every parameter reference names a parameter of the right kind (Tensor -> TenParam,
  Field -> FldParam, Conv -> ImgParam and KrnParam, Probe position -> TenParam of
  shape [d], or [] in 1-D); a closed-form position's index fits its dimension;
* component indices match the parameter's rank, and every index fits the axis it
  indexes: a constant is in range, a variable's range (free: `index`, bound: its
  Sum) lies inside the axis; derivative indices fit the field dimension; ε and δ
  indices fit 3, 2 or the other index;
* every variable is free (< len(index)) or bound by an enclosing Sum, and no
  variable is bound twice on one path.
"""

from __future__ import annotations

from .terms import (
    Apply,
    C,
    Conv,
    Coord,
    Delta,
    Ein,
    Eps2,
    Epsilon,
    Field,
    FldParam,
    ImgParam,
    Index,
    KrnParam,
    Probe,
    Sum,
    TenParam,
    Tensor,
    Term,
    V,
)
from .traverse import children, own_indices, walk

Ranges = dict[int, tuple[int, int]]


def check_ein(ein: Ein) -> list[str]:
    """Problems with ein, as messages."""
    errors: list[str] = []
    ranges = {i: (0, n - 1) for i, n in enumerate(ein.index)}
    _check(ein.body, ein, ranges, errors, None)
    return errors


def _check(t: Term, ein: Ein, ranges: Ranges, errors: list[str], dim: int | None) -> None:
    for i in own_indices(t):
        if isinstance(i, V) and i.i not in ranges:
            errors.append(f"unbound index variable i{i.i}")
    match t:
        case Sum(binds, _):
            ranges = dict(ranges)
            for var, lo, hi in binds:
                if var in ranges:
                    errors.append(f"i{var} bound twice on one path")
                ranges[var] = (lo, hi)
        case Tensor(p, alpha):
            _ref(ein, p, TenParam, alpha, ranges, errors)
        case Field(p, alpha):
            param = _ref(ein, p, FldParam, alpha, ranges, errors)
            if param is not None and dim is not None and param.dim != dim:
                errors.append(f"field F{p} of dimension {param.dim} probed in dimension {dim}")
        case Conv(img, alpha, krn, dx):
            param = _ref(ein, img, ImgParam, alpha, ranges, errors)
            _kind(ein, krn, KrnParam, errors)
            if param is not None:
                if dim is not None and param.dim != dim:
                    errors.append(f"image V{img} of dimension {param.dim} probed in dimension {dim}")
                for i in dx:
                    _fits(i, param.dim, ranges, errors, f"derivative of V{img}")
        case Coord(d, i):
            _fits(i, d, ranges, errors, "the position")
            if dim is not None and d != dim:
                errors.append(f"a {d}-D position probed in dimension {dim}")
        case Apply(dx, e):
            for d in _field_dims(ein, e):
                for i in dx:
                    _fits(i, d, ranges, errors, "a derivative")
        case Probe(_, pos):
            p = _kind(ein, pos, TenParam, errors)
            dim = (p.shape[0] if p.shape else 1) if p is not None else None
        case Delta(i, j):
            _delta(i, j, ranges, errors)
        case Epsilon() | Eps2():
            n = 3 if isinstance(t, Epsilon) else 2
            for i in own_indices(t):
                _fits(i, n, ranges, errors, "ε")
    for k in children(t):
        _check(k, ein, ranges, errors, dim)


def _field_dims(ein: Ein, t: Term) -> set[int]:
    """Dimensions of the fields and images referenced in t."""
    refs = [x.p for x in walk(t) if isinstance(x, Field)] + [x.img for x in walk(t) if isinstance(x, Conv)]
    dims = {ein.params[p].dim for p in refs if 0 <= p < len(ein.params) and hasattr(ein.params[p], "dim")}
    return dims | {x.dim for x in walk(t) if isinstance(x, Coord)}


def _kind(ein: Ein, p: int, cls: type, errors: list[str]):
    if not 0 <= p < len(ein.params):
        errors.append(f"reference to missing parameter {p}")
        return None
    if not isinstance(ein.params[p], cls):
        errors.append(f"parameter {p} is {type(ein.params[p]).__name__}, expected {cls.__name__}")
        return None
    return ein.params[p]


def _ref(ein: Ein, p: int, cls: type, alpha: tuple, ranges: Ranges, errors: list[str]):
    param = _kind(ein, p, cls, errors)
    if param is None:
        return None
    if len(alpha) != len(param.shape):
        errors.append(f"{len(alpha)} indices for parameter {p} of shape {list(param.shape)}")
        return param
    for i, n in zip(alpha, param.shape):
        _fits(i, n, ranges, errors, f"parameter {p}")
    return param


def _range(i: Index, ranges: Ranges) -> tuple[int, int] | None:
    if isinstance(i, C):
        return (i.k, i.k)
    return ranges.get(i.i)


def _fits(i: Index, n: int, ranges: Ranges, errors: list[str], what: str) -> None:
    r = _range(i, ranges)
    if r is not None and not (0 <= r[0] and r[1] < n):
        errors.append(f"index {_name(i)} with range {r[0]}..{r[1]} overruns {what} (size {n})")


def _delta(i: Index, j: Index, ranges: Ranges, errors: list[str]) -> None:
    ri, rj = _range(i, ranges), _range(j, ranges)
    if ri is not None and rj is not None and (ri[0] < 0 or rj[0] < 0):
        errors.append(f"negative index in δ({_name(i)},{_name(j)})")


def _name(i: Index) -> str:
    return str(i.k) if isinstance(i, C) else f"i{i.i}"
