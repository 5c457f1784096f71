"""Symmetric 3x3 eigensolvers for the Numba ridge-line baseline, written as a Numba
user would: scalars only (no arrays, so nothing is allocated per sample).

Each returns the middle and smallest eigenpairs (l1, l2, e1, e2), eigenvalues
descending l0 >= l1 >= l2, unit eigenvectors as 3-tuples, float32 out; the
ridge-line fStep and fStrength need nothing else (evals(H){1}, evecs(H){1,2}).

* ``jacobi64``: cyclic Jacobi in float64 (what dcc's runtime does, runtime/src/
  eigen.c, there with a different rotation formula): rotations from Numerical
  Recipes' jacobi, theta = (a_qq - a_pp)/(2 a_pq), t = sgn(theta)/(|theta| +
  sqrt(theta^2 + 1)), c = 1/sqrt(t^2 + 1), s = t c; sweeps until every
  off-diagonal entry is <= 2^-52 of the largest entry (3-4 sweeps, ~9 rotations).
* ``jacobi32``: the same in float32, to 2^-23 of the largest entry (2-3 sweeps).
* ``cardano32``: closed form in float32 (Smith 1961 / Kopp 2008, "trigonometric"):
  eigenvalues m + 2 sqrt(p) cos(phi + 2 pi k/3) of the scaled, trace-free matrix,
  eigenvectors as the largest cross product of two rows of (A - l I). Cheapest,
  least accurate where eigenvalues nearly coincide.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

F32 = np.float32
JIT = {"fastmath": False, "error_model": "numpy", "cache": False}


def _make_jacobi(ftype, eps: float, small: float):
    """A cyclic Jacobi solver in floating type ftype (np.float32 or np.float64)."""
    ZERO, ONE_, HALF_, TWO_ = ftype(0), ftype(1), ftype(0.5), ftype(2)
    EPS, SMALL = ftype(eps), ftype(small)

    @njit(inline="always", **JIT)
    def rotate(app, aqq, apq, arp, arq, v0p, v0q, v1p, v1q, v2p, v2q):
        """One rotation zeroing a_pq (r the third index; v columns p, q)."""
        d = aqq - app
        h = TWO_ * apq
        if abs(h) < SMALL * abs(d):  # tan phi = a_pq / d to working precision
            tn = apq / d
            c = ONE_
            s = tn
        else:
            hs = h if d >= ZERO else -h
            root = math.sqrt(d * d + h * h)
            dr = abs(d) + root
            w = math.sqrt(TWO_ * root * dr)
            tn, c, s = hs / dr, dr / w, hs / w
        return (app - tn * apq, aqq + tn * apq, c * arp - s * arq, s * arp + c * arq,
                c * v0p - s * v0q, s * v0p + c * v0q, c * v1p - s * v1q, s * v1p + c * v1q,
                c * v2p - s * v2q, s * v2p + c * v2q)

    @njit(**JIT)
    def jacobi(a00, a01, a02, a11, a12, a22):
        a00, a01, a02, a11, a12, a22 = ftype(a00), ftype(a01), ftype(a02), ftype(a11), ftype(a12), ftype(a22)
        v00, v01, v02, v10, v11, v12, v20, v21, v22 = ONE_, ZERO, ZERO, ZERO, ONE_, ZERO, ZERO, ZERO, ONE_
        tol = EPS * max(abs(a00), abs(a01), abs(a02), abs(a11), abs(a12), abs(a22))
        for _ in range(50):
            done = True
            if abs(a01) > tol:  # (p, q, r) = (0, 1, 2)
                a00, a11, a02, a12, v00, v01, v10, v11, v20, v21 = rotate(
                    a00, a11, a01, a02, a12, v00, v01, v10, v11, v20, v21)
                a01, done = ZERO, False
            if abs(a02) > tol:  # (0, 2, 1)
                a00, a22, a01, a12, v00, v02, v10, v12, v20, v22 = rotate(
                    a00, a22, a02, a01, a12, v00, v02, v10, v12, v20, v22)
                a02, done = ZERO, False
            if abs(a12) > tol:  # (1, 2, 0)
                a11, a22, a01, a02, v01, v02, v11, v12, v21, v22 = rotate(
                    a11, a22, a12, a01, a02, v01, v02, v11, v12, v21, v22)
                a12, done = ZERO, False
            if done:
                break
        # sort descending, carrying the columns along
        l0, l1, l2 = a00, a11, a22
        e0, e1, e2 = (v00, v10, v20), (v01, v11, v21), (v02, v12, v22)
        if l1 > l0:
            l0, l1, e0, e1 = l1, l0, e1, e0
        if l2 > l1:
            l1, l2, e1, e2 = l2, l1, e2, e1
            if l1 > l0:
                l0, l1, e0, e1 = l1, l0, e1, e0
        return (F32(l1), F32(l2), (F32(e1[0]), F32(e1[1]), F32(e1[2])),
                (F32(e2[0]), F32(e2[1]), F32(e2[2])))

    return jacobi


jacobi64 = _make_jacobi(np.float64, 2.0**-52, 2.0**-26)
jacobi32 = _make_jacobi(np.float32, 2.0**-23, 2.0**-12)

Z, ONE, THIRD, SIXTH = F32(0), F32(1), F32(1 / 3), F32(1 / 6)
SQRT3, HALF = F32(math.sqrt(3.0)), F32(0.5)


@njit(inline="always", **JIT)
def _null_vector(a00, a01, a02, a11, a12, a22, lam):
    """A unit vector spanning the null space of (A - lam I) (largest row cross product)."""
    r0x, r0y, r0z = a00 - lam, a01, a02
    r1x, r1y, r1z = a01, a11 - lam, a12
    r2x, r2y, r2z = a02, a12, a22 - lam
    c0x, c0y, c0z = r0y * r1z - r0z * r1y, r0z * r1x - r0x * r1z, r0x * r1y - r0y * r1x
    c1x, c1y, c1z = r0y * r2z - r0z * r2y, r0z * r2x - r0x * r2z, r0x * r2y - r0y * r2x
    c2x, c2y, c2z = r1y * r2z - r1z * r2y, r1z * r2x - r1x * r2z, r1x * r2y - r1y * r2x
    n0, n1, n2 = c0x * c0x + c0y * c0y + c0z * c0z, c1x * c1x + c1y * c1y + c1z * c1z, \
        c2x * c2x + c2y * c2y + c2z * c2z
    if n0 >= n1 and n0 >= n2:
        x, y, z, n = c0x, c0y, c0z, n0
    elif n1 >= n2:
        x, y, z, n = c1x, c1y, c1z, n1
    else:
        x, y, z, n = c2x, c2y, c2z, n2
    if n == Z:
        return Z, Z, Z
    inv = ONE / math.sqrt(n)
    return x * inv, y * inv, z * inv


@njit(**JIT)
def cardano32(a00, a01, a02, a11, a12, a22):
    a00, a01, a02, a11, a12, a22 = F32(a00), F32(a01), F32(a02), F32(a11), F32(a12), F32(a22)
    scale = max(abs(a00), abs(a01), abs(a02), abs(a11), abs(a12), abs(a22))
    if scale == Z:
        return Z, Z, (Z, Z, Z), (Z, Z, Z)
    inv = ONE / scale
    b00, b01, b02, b11, b12, b22 = a00 * inv, a01 * inv, a02 * inv, a11 * inv, a12 * inv, a22 * inv
    m = (b00 + b11 + b22) * THIRD
    k00, k11, k22 = b00 - m, b11 - m, b22 - m
    off = b01 * b01 + b02 * b02 + b12 * b12
    p = (k00 * k00 + k11 * k11 + k22 * k22 + F32(2) * off) * SIXTH
    q = HALF * (k00 * (k11 * k22 - b12 * b12) - b01 * (b01 * k22 - b12 * b02) + b02 * (b01 * b12 - k11 * b02))
    sp = math.sqrt(p)
    disc = p * p * p - q * q
    phi = math.atan2(math.sqrt(max(Z, disc)), q) * THIRD
    c, s = math.cos(phi), math.sin(phi)
    l1 = m - sp * (c - SQRT3 * s)
    l2 = m - sp * (c + SQRT3 * s)
    e1 = _null_vector(b00, b01, b02, b11, b12, b22, l1)
    e2 = _null_vector(b00, b01, b02, b11, b12, b22, l2)
    return l1 * scale, l2 * scale, e1, e2


SOLVERS = {"jacobi64": jacobi64, "jacobi32": jacobi32, "cardano32": cardano32}
