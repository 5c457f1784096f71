"""Beta reduction of EIN operators (reference-semantics section 1.7, `apply.sml`).

`substitute(outer, pos, inner)` expects that the argument at parameter position
`pos` of `outer` is the result of `inner`: its shape equals `inner.index`, and a
field parameter is fed a field-valued `inner` (a tensor-valued one is lifted).
It guarantees:

* result params = outer.params[:pos] + inner.params + outer.params[pos+1:], so the
  caller builds the argument list the same way;
* every `Tensor(pos, α)` / `Field(pos, α)` of outer is replaced by inner's body
  with inner's free index Vi mapped to α[i] and inner's binders shifted above every
  variable of outer (no capture, no variable bound twice on a path; sub-terms that
  inner shares stay shared);
* parameter references are renumbered to match the new parameter list.

A `TenParam(subst=False)` (probe positions, det) is never substituted: asking is
a ValueError, as is substituting into an image or kernel parameter.
"""

from __future__ import annotations

from collections.abc import Sequence

from .terms import Ein, Field, FldParam, ImgParam, Lift, Probe, TenParam, Tensor, Term
from .traverse import (
    fresh_var,
    is_field_term,
    map_children,
    map_params,
    shift_bound,
    subst_index,
)


def substitute(outer: Ein, pos: int, inner: Ein) -> Ein:
    """Splice `inner` into `outer` at parameter position `pos`."""
    param = _check(outer, pos, inner)
    body = inner.body
    if isinstance(param, FldParam) and not is_field_term(body):
        body = Lift(body)
    body = map_params(body, lambda q: q + pos)
    start = fresh_var(outer.body, extra=set(range(len(outer.index))))
    body = shift_bound(body, len(inner.index), max(0, start - len(inner.index)))
    shift = len(inner.params) - 1
    renumbered = map_params(outer.body, lambda p: p if p < pos else _HOLE if p == pos else p + shift)
    new_body = _splice(renumbered, body)
    params = outer.params[:pos] + inner.params + outer.params[pos + 1:]
    return Ein(params, outer.index, new_body)


def compose(outer: Ein, args: Sequence[Ein | None]) -> Ein:
    """Substitute args[i] for parameter i of outer (None keeps the parameter).

    The result's params are the concatenation, in order, of each args[i].params
    (or outer.params[i] where args[i] is None).
    """
    if len(args) != len(outer.params):
        raise ValueError(f"compose: {len(args)} arguments for {len(outer.params)} parameters")
    for pos in reversed(range(len(args))):
        arg = args[pos]
        if arg is not None:
            outer = substitute(outer, pos, arg)
    return outer


def _check(outer: Ein, pos: int, inner: Ein) -> TenParam | FldParam:
    """The parameter at pos, after checking it may receive inner."""
    if not 0 <= pos < len(outer.params):
        raise ValueError(f"substitute: no parameter {pos}")
    param = outer.params[pos]
    match param:
        case TenParam(shape, subst):
            if not subst:
                raise ValueError(f"substitute: parameter {pos} is not substitutable")
            if is_field_term(inner.body):
                raise ValueError(f"substitute: field-valued argument for tensor parameter {pos}")
        case FldParam(dim, shape):
            dims = {q.dim for q in inner.params if isinstance(q, (FldParam, ImgParam))}
            if dims - {dim}:
                raise ValueError(f"substitute: a {sorted(dims)}-D field for {dim}-D field parameter {pos}")
        case _:
            raise ValueError(f"substitute: cannot substitute into {type(param).__name__} {pos}")
    if tuple(shape) != tuple(inner.index):
        raise ValueError(f"substitute: shape {inner.index} for parameter {pos} of shape {shape}")
    return param


_HOLE = -1  # the substituted parameter's number while outer is renumbered


def _splice(t: Term, body: Term) -> Term:
    """Replace each Tensor/Field reference to the hole by body at its indices
    (each distinct sub-term of t once)."""
    memo: dict[Term, Term] = {}

    def go(x: Term) -> Term:
        r = memo.get(x)
        if r is None:
            match x:
                case Tensor(p, alpha) | Field(p, alpha) if p == _HOLE:
                    r = subst_index(body, {i: a for i, a in enumerate(alpha)})
                case Probe(_, p) if p == _HOLE:
                    raise ValueError("substitute: the probe position parameter is not substitutable")
                case _:
                    r = map_children(x, go)
            memo[x] = r
        return r
    return go(t)
