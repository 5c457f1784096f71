"""Reconstruction kernels of reference-semantics section 3, typed in independently.

This module is an oracle: it must not import ``dcc.kernels``. Each kernel is a
piecewise polynomial in the absolute offset x with 2s unit pieces on
[-s, -s+1], ..., [s-1, s] and zero outside [-s, s]. Coefficients are exact
rationals listed for increasing powers; derivatives come from differentiating the
coefficient arrays exactly (c_j -> (j+1) c_{j+1}) before converting to float64.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction as Q

import numpy as np

Poly = tuple[Q, ...]


def _p(*coeffs: int | str) -> Poly:
    """One polynomial piece from integer or "a/b" string coefficients."""
    return tuple(Q(c) for c in coeffs)


def poly_derivative(poly: Poly) -> Poly:
    """Exact derivative of c0 + c1 x + c2 x^2 + ... ."""
    if len(poly) <= 1:
        return (Q(0),)
    return tuple(Q(j) * poly[j] for j in range(1, len(poly)))


@dataclass(frozen=True)
class Kernel:
    """A piecewise-polynomial kernel: support s, continuity k, 2s pieces."""

    name: str
    support: int
    continuity: int
    pieces: tuple[Poly, ...]

    def piece_coeffs(self, deriv: int = 0) -> np.ndarray:
        """float64 array (2s, degree+1) of the deriv-th derivative's pieces."""
        pieces = list(self.pieces)
        for _ in range(deriv):
            pieces = [poly_derivative(p) for p in pieces]
        width = max(len(p) for p in pieces)
        out = np.zeros((len(pieces), width))
        for i, p in enumerate(pieces):
            out[i, : len(p)] = [float(c) for c in p]
        return out

    def __call__(self, x: np.ndarray | float, deriv: int = 0) -> np.ndarray:
        """Evaluate the deriv-th derivative at x (any shape), zero outside [-s, s]."""
        x = np.asarray(x, dtype=np.float64)
        s = self.support
        coeffs = self.piece_coeffs(deriv)
        piece = np.clip(np.floor(np.nan_to_num(x) + s), 0, 2 * s - 1).astype(np.int64)
        acc = np.zeros_like(x)
        for j in range(coeffs.shape[1] - 1, -1, -1):  # Horner
            acc = acc * x + coeffs[piece, j]
        return np.where(np.abs(x) > s, 0.0, acc)  # NaN x stays NaN

    def exact(self, x: Q, deriv: int = 0) -> Q:
        """Exact rational value of the deriv-th derivative at rational x."""
        s = self.support
        if abs(x) > s:
            return Q(0)
        poly = self.pieces[min(max(int(np.floor(x + s)), 0), 2 * s - 1)]
        for _ in range(deriv):
            poly = poly_derivative(poly)
        return sum((c * x**j for j, c in enumerate(poly)), Q(0))


_TENT = (_p(1, 1), _p(1, -1))

_CTMR = (
    _p(2, 4, "5/2", "1/2"),
    _p(1, 0, "-5/2", "-3/2"),
    _p(1, 0, "-5/2", "3/2"),
    _p(2, -4, "5/2", "-1/2"),
)

_BSPLN3 = (
    _p("4/3", 2, 1, "1/6"),
    _p("2/3", 0, -1, "-1/2"),
    _p("2/3", 0, -1, "1/2"),
    _p("4/3", -2, 1, "-1/6"),
)

_BSPLN5 = (
    _p("81/40", "27/8", "9/4", "3/4", "1/8", "1/120"),
    _p("17/40", "-5/8", "-7/4", "-5/4", "-3/8", "-1/24"),
    _p("11/20", 0, "-1/2", 0, "1/4", "1/12"),
    _p("11/20", 0, "-1/2", 0, "1/4", "-1/12"),
    _p("17/40", "5/8", "-7/4", "5/4", "-3/8", "1/24"),
    _p("81/40", "-27/8", "9/4", "-3/4", "1/8", "-1/120"),
)

_C4HEXIC = (
    _p("1539/160", "189/8", "747/32", 12, "109/32", "61/120", "1/32"),
    _p("3/160", "-35/8", "-341/32", -10, "-147/32", "-25/24", "-3/32"),
    _p("69/80", 0, "-23/16", 0, "19/16", "7/12", "1/16"),
    _p("69/80", 0, "-23/16", 0, "19/16", "-7/12", "1/16"),
    _p("3/160", "35/8", "-341/32", 10, "-147/32", "25/24", "-3/32"),
    _p("1539/160", "-189/8", "747/32", -12, "109/32", "-61/120", "1/32"),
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


def get_kernel(kernel: str | Kernel) -> Kernel:
    """Look a kernel up by name (a Kernel passes through unchanged)."""
    if isinstance(kernel, Kernel):
        return kernel
    try:
        return KERNELS[kernel]
    except KeyError:
        raise ValueError(f"unknown kernel {kernel!r}; known: {sorted(KERNELS)}") from None
