"""Field probes written directly from the convolution formula (reference sections 2-4).

An oracle for compiled probes. For an image V of dimension d with world-to-index
transform (M, t) and a kernel h of support s:

    x_idx = M x + t,  n = floor(x_idx),  f = x_idx - n
    F(x)  = sum_{o in [1-s, s]^d} V[n + o] prod_a h^(k_a)(f_a - o_a)

with k_a = 0 for the value and k_a = the number of derivatives taken along index
axis a otherwise. World derivatives take one factor of M per derivative index:
gradient = M^T grad_idx, Hessian = M^T H_idx M (new indices appended at the end,
as Diderot's nabla-otimes does). Points whose support leaves the image give NaN
(dcc's memory-safety decision 3). Everything is float64 and vectorized over points.

Data layout: ``data`` is indexed [x, y, z, *component_shape] (spatial axes
first, fastest NRRD axis first), as returned by :func:`load_nrrd_world`.
"""

from __future__ import annotations

import itertools
from collections import Counter
from pathlib import Path

import nrrd
import numpy as np

from .kernels_np import Kernel, get_kernel

_COMPONENT_KINDS = {
    "2-vector": (2,),
    "3-vector": (3,),
    "4-vector": (4,),
    "3-color": (3,),
    "rgb-color": (3,),
    "4-color": (4,),
    "rgba-color": (4,),
    "2d-matrix": (2, 2),
    "3d-matrix": (3, 3),
}


def _as_transform(M: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World-to-index (M, t) as a d x d float64 matrix and a d vector."""
    M = np.atleast_2d(np.asarray(M, dtype=np.float64))
    t = np.atleast_1d(np.asarray(t, dtype=np.float64))
    if M.shape[0] != M.shape[1] or t.shape != (M.shape[0],):
        raise ValueError(f"bad transform shapes M{M.shape} t{t.shape}")
    return M, t


def _as_points(x: np.ndarray, d: int) -> tuple[np.ndarray, tuple[int, ...]]:
    """Positions as an (N, d) array plus the leading shape to restore."""
    x = np.asarray(x, dtype=np.float64)
    if d == 1 and (x.ndim == 0 or x.shape[-1] != 1):
        x = x[..., None]
    if x.shape[-1] != d:
        raise ValueError(f"positions must end in an axis of length {d}, got {x.shape}")
    return x.reshape(-1, d), x.shape[:-1]


def to_index(M: np.ndarray, t: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Index-space positions x_idx = M x + t for points x (..., d)."""
    M, t = _as_transform(M, t)
    pts, lead = _as_points(x, M.shape[0])
    return (pts @ M.T + t).reshape(*lead, M.shape[0])


def inside(data: np.ndarray, M: np.ndarray, t: np.ndarray, s: int, x: np.ndarray) -> np.ndarray:
    """Reference "inside": (s-1) < x_idx_a < size_a - s on every axis a."""
    M, t = _as_transform(M, t)
    d = M.shape[0]
    xi = to_index(M, t, x)
    size = np.asarray(data.shape[:d], dtype=np.float64)
    return np.all((xi > s - 1) & (xi < size - s), axis=-1)


def _weights(kernel: Kernel, frac: np.ndarray, max_deriv: int) -> list[np.ndarray]:
    """Per derivative order k: array (N, d, 2s) of h^(k)(f_a - o), o = 1-s..s."""
    s = kernel.support
    offsets = np.arange(1 - s, s + 1, dtype=np.float64)
    args = frac[:, :, None] - offsets
    return [kernel(args, deriv=k) for k in range(max_deriv + 1)]


def _gather(data: np.ndarray, base: np.ndarray, s: int) -> np.ndarray:
    """Neighbourhood values (N, 2s, ..., 2s, *comp) around base indices (N, d)."""
    n_pts, d = base.shape
    offsets = np.arange(1 - s, s + 1)
    index = []
    for a in range(d):
        shape = [n_pts] + [1] * d
        shape[1 + a] = 2 * s
        index.append((base[:, a][:, None] + offsets).reshape(shape))
    return data[tuple(index)]


def _contract(vals: np.ndarray, weights: list[np.ndarray], counts: tuple[int, ...]) -> np.ndarray:
    """Sum the neighbourhood against prod_a h^(counts[a]) along each spatial axis."""
    out = vals
    for a, k in enumerate(counts):
        out = np.einsum("nk...,nk->n...", out, weights[k][:, a, :])
    return out


def _index_derivative(vals: np.ndarray, weights: list[np.ndarray], d: int, order: int) -> np.ndarray:
    """Index-space derivative tensor (N, *comp, d, ..., d) of the given order."""
    by_counts: dict[tuple[int, ...], np.ndarray] = {}   # keyed by derivatives per axis only
    entries = []
    for multi in itertools.product(range(d), repeat=order):
        hits = Counter(multi)
        counts = tuple(hits.get(a, 0) for a in range(d))
        if counts not in by_counts:
            by_counts[counts] = _contract(vals, weights, counts)
        entries.append(by_counts[counts])
    stacked = np.stack(entries, axis=-1)
    return stacked.reshape(*stacked.shape[:-1], *([d] * order))


def _to_world(tensor: np.ndarray, M: np.ndarray, order: int) -> np.ndarray:
    """Apply one factor of M^T to each of the trailing `order` index-space axes."""
    out = tensor
    for axis in range(order):
        out = np.moveaxis(np.tensordot(out, M, axes=([out.ndim - order + axis], [0])), -1, out.ndim - order + axis)
    return out


def probe_derivs(
    data: np.ndarray,
    M: np.ndarray,
    t: np.ndarray,
    kernel: str | Kernel,
    x: np.ndarray,
    max_deriv: int = 1,
) -> list[np.ndarray]:
    """[value, world gradient, world Hessian, ...] up to max_deriv, sharing one gather.

    Shapes: order m gives (*lead, *comp, d^m) for positions x of shape (*lead, d).
    NaN wherever the kernel support around x leaves the image.
    """
    ker = get_kernel(kernel)
    M, t = _as_transform(M, t)
    d, s = M.shape[0], ker.support
    data = np.asarray(data, dtype=np.float64)
    pts, lead = _as_points(x, d)
    xi = pts @ M.T + t
    finite = np.all(np.isfinite(xi), axis=1)
    xi = np.where(finite[:, None], xi, 0.0)
    base = np.floor(xi).astype(np.int64)
    size = np.asarray(data.shape[:d])
    valid = finite & np.all((base + 1 - s >= 0) & (base + s <= size - 1), axis=1)
    base = np.where(valid[:, None], base, s - 1)
    weights = _weights(ker, xi - np.floor(xi), max_deriv)
    vals = _gather(data, base, s)
    results = []
    for order in range(max_deriv + 1):
        world = _to_world(_index_derivative(vals, weights, d, order), M, order)
        mask = valid.reshape(-1, *([1] * (world.ndim - 1)))
        world = np.where(mask, world, np.nan)
        results.append(world.reshape(*lead, *world.shape[1:]))
    return results


def probe(
    data: np.ndarray,
    M: np.ndarray,
    t: np.ndarray,
    kernel: str | Kernel,
    x: np.ndarray,
    deriv: int = 0,
) -> np.ndarray:
    """Value (deriv=0), world gradient (1) or world Hessian (2) of kernel (*) data at x."""
    return probe_derivs(data, M, t, kernel, x, max_deriv=deriv)[deriv]


def world_transform(directions: np.ndarray, origin: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(M, t) from axis directions (row a = world step of index axis a) and origin."""
    A = np.atleast_2d(np.asarray(directions, dtype=np.float64)).T
    M = np.linalg.inv(A)
    return M, -M @ np.atleast_1d(np.asarray(origin, dtype=np.float64))


def _domain_axes(header: dict, ndim: int) -> tuple[list[int], tuple[int, ...]]:
    """Domain axis numbers and the component shape (only axis 0 may be non-domain)."""
    kinds = [str(k).lower() for k in header.get("kinds", ["domain"] * ndim)]
    comp = [a for a, k in enumerate(kinds) if k in _COMPONENT_KINDS]
    if not comp:
        return list(range(ndim)), ()
    if comp != [0]:
        raise ValueError(f"only axis 0 may be a component axis, kinds {kinds}")
    return list(range(1, ndim)), _COMPONENT_KINDS[kinds[0]]


def _fallback_orientation(header: dict, axes: list[int], sizes: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """Directions/origin from axis mins/maxs or spacings (teem's normalization rules)."""
    d = len(axes)
    mins, maxs = header.get("axis mins"), header.get("axis maxs")
    if mins is not None and maxs is not None:
        cents = header.get("centerings", ["cell"] * len(sizes))
        origin, steps = np.zeros(d), np.zeros(d)
        for j, a in enumerate(axes):
            lo, hi, n = float(mins[a]), float(maxs[a]), sizes[a]
            if str(cents[a]) == "node":
                origin[j], steps[j] = lo, (hi - lo) / (n - 1)
            else:
                origin[j], steps[j] = lo + (hi - lo) / (2 * n), (hi - lo) / n
        return np.diag(steps), origin
    spacings = header.get("spacings")
    steps = [1.0 if spacings is None or not np.isfinite(spacings[a]) else float(spacings[a]) for a in axes]
    return np.diag(steps), np.zeros(d)


def load_nrrd_world(path: str | Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Read an NRRD: data [x, y, z, *comp] float64, world-to-index M and t.

    M is the inverse of A (column j = space direction of domain axis j) and
    t = -M o for the space origin o; a missing origin is 0.
    """
    raw, header = nrrd.read(str(path), index_order="F")
    axes, comp_shape = _domain_axes(header, raw.ndim)
    data = np.asarray(raw, dtype=np.float64)
    if comp_shape:
        data = np.moveaxis(data, 0, -1)
        data = data.reshape(*data.shape[:-1], *comp_shape)
    dirs = header.get("space directions")
    if dirs is not None:
        rows = np.asarray(dirs, dtype=np.float64)[axes]
        origin = np.asarray(header.get("space origin", np.zeros(rows.shape[1])), dtype=np.float64)
        if rows.shape != (len(axes), len(axes)):
            raise ValueError(f"{path}: space directions {rows.shape} do not match {len(axes)} domain axes")
    else:
        A, origin = _fallback_orientation(header, axes, list(raw.shape))
        rows = A.T
    M, t = world_transform(rows, origin)
    return data, M, t
