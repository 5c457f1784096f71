"""Reconstruction kernels (reference-semantics section 3).

A kernel is a piecewise polynomial in the absolute offset x with 2s unit pieces:
piece j covers [j - s, j - s + 1] (j = 0 .. 2s-1) and the kernel is zero outside
[-s, s]. Coefficients are exact `Fraction`s for increasing powers
(c0 + c1 x + c2 x^2 + ...). Derivatives are exact symbolic derivatives of each
piece; coefficients become floats only in `Kernel.eval` (and in emitted code).

`continuity` is the *declared* `#k` of the kernel; c1tent, c2tent and c2ctmr
declare more continuity than their pieces have (reference section 3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction
from functools import cache


Poly = tuple[Fraction, ...]


def _p(*coeffs: int | str) -> Poly:
    """A polynomial from integer or "a/b" coefficients, increasing powers."""
    return tuple(Fraction(c) for c in coeffs)


def poly_derivative(poly: Poly) -> Poly:
    """d/dx (c0 + c1 x + ...) = c1 + 2 c2 x + ...; the zero polynomial is (0,)."""
    if len(poly) <= 1:
        return (Fraction(0),)
    return tuple(j * poly[j] for j in range(1, len(poly)))


def poly_eval(poly: Poly, x: Fraction) -> Fraction:
    """Exact Horner evaluation of a piece at a rational point."""
    acc = Fraction(0)
    for c in reversed(poly):
        acc = acc * x + c
    return acc


@dataclass(frozen=True, slots=True)
class Kernel:
    """A piecewise-polynomial kernel: support s, declared continuity k, 2s pieces."""

    name: str
    support: int
    continuity: int
    pieces: tuple[Poly, ...]

    def __post_init__(self) -> None:
        if len(self.pieces) != 2 * self.support:
            raise ValueError(f"kernel {self.name}: need {2 * self.support} pieces")

    def derivative(self, n: int = 1) -> Kernel:
        """The n-th derivative as a kernel of the same support (exact pieces)."""
        return _derivative(self, n)

    def coeffs(self, n: int = 0) -> tuple[Poly, ...]:
        """Piece table of the n-th derivative, piece j on [j - s, j - s + 1]."""
        return self.derivative(n).pieces

    def value(self, x: Fraction, n: int = 0) -> Fraction:
        """Exact h^(n)(x), using the piece to the right of a knot; 0 outside [-s, s)."""
        s = self.support
        j = math.floor(x) + s
        if not 0 <= j < 2 * s:
            return Fraction(0)
        return poly_eval(self.coeffs(n)[j], Fraction(x))

    def eval(self, x, n: int = 0):
        """h^(n)(x) in float64, elementwise (numpy, imported here: the compiler itself
        does not need it); zero outside [-s, s)."""
        import numpy as np
        x = np.asarray(x, dtype=np.float64)
        s = self.support
        j = np.floor(x).astype(np.int64) + s
        inside = (j >= 0) & (j < 2 * s)
        jj = np.where(inside, j, 0)
        table = _float_table(self, n)
        acc = np.zeros_like(x)
        for c in range(table.shape[1] - 1, -1, -1):
            acc = acc * x + table[jj, c]
        return np.where(inside, acc, 0.0)


@cache
def _derivative(kernel: Kernel, n: int) -> Kernel:
    """Cached exact n-th derivative of every piece."""
    if n < 0:
        raise ValueError("derivative order must be >= 0")
    if n == 0:
        return kernel
    prev = _derivative(kernel, n - 1)
    pieces = tuple(poly_derivative(p) for p in prev.pieces)
    return Kernel(kernel.name + "'" * n, kernel.support, kernel.continuity - n, pieces)


@cache
def _float_table(kernel: Kernel, n: int):
    """Float64 coefficients of h^(n), one row per piece, padded with zeros."""
    import numpy as np
    pieces = kernel.coeffs(n)
    width = max(len(p) for p in pieces)
    table = np.zeros((len(pieces), width))
    for j, p in enumerate(pieces):
        table[j, : len(p)] = [float(c) for c in p]
    return table


def _mirror(right: tuple[Poly, ...]) -> tuple[Poly, ...]:
    """Full piece table of an even kernel from its pieces on [0,1], [1,2], ...: h(-x) = h(x)."""
    left = tuple(tuple(c if k % 2 == 0 else -c for k, c in enumerate(p)) for p in reversed(right))
    return left + right


_TENT = _mirror((_p(1, -1),))
_CTMR = _mirror((_p(1, 0, "-5/2", "3/2"), _p(2, -4, "5/2", "-1/2")))
_BSPLN3 = _mirror((_p("2/3", 0, -1, "1/2"), _p("4/3", -2, 1, "-1/6")))
_BSPLN5 = _mirror(
    (
        _p("11/20", 0, "-1/2", 0, "1/4", "-1/12"),
        _p("17/40", "5/8", "-7/4", "5/4", "-3/8", "1/24"),
        _p("81/40", "-27/8", "9/4", "-3/4", "1/8", "-1/120"),
    )
)
_C4HEXIC = _mirror(
    (
        _p("69/80", 0, "-23/16", 0, "19/16", "-7/12", "1/16"),
        _p("3/160", "35/8", "-341/32", 10, "-147/32", "25/24", "-3/32"),
        _p("1539/160", "-189/8", "747/32", -12, "109/32", "-61/120", "1/32"),
    )
)

KERNELS: dict[str, Kernel] = {
    k.name: k
    for k in (
        Kernel("tent", 1, 0, _TENT),
        Kernel("ctmr", 2, 1, _CTMR),
        Kernel("bspln3", 2, 2, _BSPLN3),
        Kernel("bspln5", 3, 4, _BSPLN5),
        Kernel("c4hexic", 3, 4, _C4HEXIC),
        Kernel("c1tent", 1, 1, _TENT),
        Kernel("c2tent", 1, 2, _TENT),
        Kernel("c2ctmr", 2, 2, _CTMR),
    )
}


def get_kernel(name: str) -> Kernel:
    """The kernel called `name`; KeyError lists the known names."""
    try:
        return KERNELS[name]
    except KeyError:
        raise KeyError(f"unknown kernel {name!r}; known: {', '.join(KERNELS)}") from None
