"""A numpy evaluator for EIN operators: the oracle of the EIN tests.

`evaluate(ein, args)` returns an ndarray of shape `ein.index`. Arguments, one per
parameter:

* `TenParam(shape)`: an array-like of that shape (a float for shape ());
* `ImgParam(dim, shape)`: an `ImageValue` whose `data` is indexed
  [x, y, z, *components] (index-space axes first, fastest NRRD axis first, then
  the voxel shape), with the world-to-index matrix `M` (dim x dim) and
  translation `t` (dim,), so x_idx = M·x + t;
* `KrnParam`: a `dcc.kernels.Kernel`;
* `FldParam`: not allowed; fields must be substituted first.

A `Probe(e, pos)` evaluates the field term e pointwise at the world position
held by parameter `pos` (a closed-form field's `Coord(d, i)` is its component
i). `Conv(img, α, krn, dx)` at x is computed from the kernel formula in index
space:

    n = floor(x_idx), f = x_idx - n,
    F(x) = Σ_{o ∈ [1-s, s]^d} V[n + o]_α Π_a h^(k_a)(f_a - o_a),

and each world derivative index i becomes Σ_j M[j, i] ∂/∂idx_j (one factor of M
per derivative index; k_a counts the index-space derivatives along axis a). A
probe whose (2s)^d neighbourhood leaves the image raises ValueError.

`Apply` cannot be evaluated pointwise: an Ein containing one is normalised first
(`dcc.ein.normalize`), which moves every derivative onto a `Conv`.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from ..kernels import Kernel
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
from .traverse import free_vars, walk


@dataclass(frozen=True, eq=False)
class ImageValue:
    """Image data [x, y, z, *components] with world-to-index transform x_idx = M x + t."""

    data: np.ndarray
    M: np.ndarray
    t: np.ndarray

    @property
    def dim(self) -> int:
        return int(np.asarray(self.M).shape[0])


_OP1 = {
    "exp": np.exp, "sqrt": np.sqrt, "cos": np.cos, "acos": np.arccos, "sin": np.sin,
    "asin": np.arcsin, "tan": np.tan, "atan": np.arctan, "abs": np.abs, "sgn": np.sign,
}


def evaluate(ein: Ein, args: Sequence[Any]) -> np.ndarray:
    """The value of ein applied to args, shape ein.index (float64)."""
    if any(isinstance(t, Apply) for t in walk(ein.body)):
        from .normalize import normalize

        ein = normalize(ein)
    vals = _check_args(ein.params, args)
    ev = _Evaluator(vals)
    out = np.empty(ein.index, dtype=np.float64)
    with np.errstate(all="ignore"):
        for idx in np.ndindex(*ein.index):
            out[idx] = ev.term(ein.body, dict(enumerate(idx)), None)
    return out


def _check_args(params: Sequence[Param], args: Sequence[Any]) -> list[Any]:
    """Arguments converted to float arrays, after checking them against params."""
    if len(args) != len(params):
        raise ValueError(f"evaluate: {len(args)} arguments for {len(params)} parameters")
    out: list[Any] = []
    for i, (p, a) in enumerate(zip(params, args)):
        match p:
            case TenParam(shape):
                a = np.asarray(a, dtype=np.float64)
                if a.shape != tuple(shape):
                    raise ValueError(f"argument {i}: shape {a.shape}, expected {shape}")
            case ImgParam(dim, shape):
                if not isinstance(a, ImageValue) or a.dim != dim:
                    raise TypeError(f"argument {i}: expected a {dim}-D ImageValue")
                if a.data.shape[dim:] != tuple(shape):
                    raise ValueError(f"argument {i}: voxel shape {a.data.shape[dim:]} != {shape}")
            case KrnParam():
                if not isinstance(a, Kernel):
                    raise TypeError(f"argument {i}: expected a Kernel")
            case FldParam():
                raise TypeError(f"argument {i}: field parameters must be substituted first")
        out.append(a)
    return out


@lru_cache(maxsize=1 << 16)
def _key_vars(t: Term) -> tuple[int, ...]:
    return tuple(sorted(free_vars(t)))


def _levi_civita(ix: Sequence[int]) -> float:
    """Sign of the permutation ix of 0..n-1, 0 if an index repeats."""
    if len(set(ix)) != len(ix):
        return 0.0
    sign = 1.0
    for a, b in itertools.combinations(range(len(ix)), 2):
        if ix[a] > ix[b]:
            sign = -sign
    return sign


class _Evaluator:
    """Recursive evaluation with an index environment and a memo per (term, indices, point)."""

    def __init__(self, args: list[Any]) -> None:
        self.args = args
        self.memo: dict[tuple, np.float64] = {}

    def term(self, t: Term, env: dict[int, int], point: int | None) -> np.float64:
        key = (t, tuple(env[v] for v in _key_vars(t)), point)
        val = self.memo.get(key)
        if val is None:
            val = np.float64(self._eval(t, env, point))
            self.memo[key] = val
        return val

    def _eval(self, t: Term, env: dict[int, int], point: int | None) -> Any:
        ix = lambda alpha: tuple(_resolve(a, env) for a in alpha)
        ev = lambda e: self.term(e, env, point)
        match t:
            case Const(v):
                return float(v)
            case Tensor(p, alpha):
                return self.args[p][ix(alpha)]
            case Delta(i, j):
                return 1.0 if _resolve(i, env) == _resolve(j, env) else 0.0
            case Epsilon() | Eps2():
                return _levi_civita(ix((t.i, t.j, t.k) if isinstance(t, Epsilon) else (t.i, t.j)))
            case Lift(e):
                return self.term(e, env, None)
            case Probe(e, pos):
                return self.term(e, env, pos)
            case Coord(_, i):
                if point is None:
                    raise ValueError("evaluate: a closed-form position outside any Probe")
                return np.atleast_1d(self.args[point])[_resolve(i, env)]
            case Conv(img, alpha, krn, dx):
                if point is None:
                    raise ValueError("evaluate: a Conv outside any Probe")
                return self._conv(img, ix(alpha), krn, ix(dx), point)
            case Sum(binds, e):
                return self._sum(binds, e, env, point)
            case Neg(e):
                return -ev(e)
            case Op1(fn, e):
                return _OP1[fn](ev(e))
            case PowInt(e, n):
                return ev(e) ** n
            case Sub(a, b):
                return ev(a) - ev(b)
            case Div(a, b):
                return ev(a) / ev(b)
            case Clamp(lo, hi, x):
                xv, lv, hv = ev(x), ev(lo), ev(hi)
                return (xv if xv < hv else hv) if xv > lv else lv    # NaN -> lo
            case Add(ts):
                return sum((ev(e) for e in ts), np.float64(0.0))
            case Prod(ts):
                return math.prod((ev(e) for e in ts), start=np.float64(1.0))
            case Field() | Apply():
                raise ValueError(f"evaluate: unsubstituted or unnormalised {type(t).__name__}")
        raise TypeError(f"evaluate: not a term: {t!r}")

    def _sum(self, binds: tuple, e: Term, env: dict[int, int], point: int | None) -> np.float64:
        total = np.float64(0.0)
        ranges = [range(lo, hi + 1) for _, lo, hi in binds]
        for vals in itertools.product(*ranges):
            inner = dict(env)
            inner.update((b[0], v) for b, v in zip(binds, vals))
            total += self.term(e, inner, point)
        return total

    def _conv(self, img: int, alpha: tuple, krn: int, dx: tuple, pos: int) -> float:
        """World-space derivative dx of component alpha of image ⊛ kernel at args[pos]."""
        image: ImageValue = self.args[img]
        h: Kernel = self.args[krn]
        M = np.atleast_2d(np.asarray(image.M, dtype=np.float64))
        x = np.atleast_1d(self.args[pos])
        return world_derivative(image, h, alpha, dx, M @ x + np.asarray(image.t, dtype=np.float64))


def _resolve(i: Index, env: dict[int, int]) -> int:
    return i.k if isinstance(i, C) else env[i.i]


def world_derivative(image: ImageValue, h: Kernel, alpha: tuple, dx: tuple, xi: np.ndarray) -> float:
    """Σ_{j_1..j_m} Π_r M[j_r, i_r] ∂^m F/∂idx_{j_1}..∂idx_{j_m} at index position xi."""
    M = np.atleast_2d(np.asarray(image.M, dtype=np.float64))
    d = M.shape[0]
    n = np.floor(xi).astype(np.int64)
    f = xi - n
    s = h.support
    sizes = image.data.shape[:d]
    if any(n[a] + 1 - s < 0 or n[a] + s > sizes[a] - 1 for a in range(d)):
        raise ValueError(f"evaluate: probe at index position {xi} leaves the image")
    region = image.data[tuple(slice(n[a] + 1 - s, n[a] + s + 1) for a in range(d)) + tuple(alpha)]
    offsets = np.arange(1 - s, s + 1)
    total = 0.0
    cache: dict[tuple[int, ...], float] = {}
    for js in itertools.product(range(d), repeat=len(dx)):
        coef = math.prod(M[j, i] for j, i in zip(js, dx))
        if coef == 0.0:
            continue
        counts = tuple(js.count(a) for a in range(d))
        if counts not in cache:
            vals = np.asarray(region, dtype=np.float64)
            for a in range(d):
                w = h.eval(f[a] - offsets, counts[a])
                vals = np.tensordot(w, vals, axes=(0, 0))
            cache[counts] = float(vals)
        total += coef * cache[counts]
    return total
