"""Synthetic volumes for dcc's examples, tests and benchmarks, and an NRRD writer.

Every generator returns a :class:`Volume` ``(data, directions, origin)``:

* ``data``: float32 samples indexed [x, y, z] (fastest NRRD axis first), with any
  component axes *last* ([x, y, z, c]); the writer moves them to NRRD axis 0;
* ``directions``: (3, 3) float64, row a = world-space step of index axis a (the
  order of the NRRD ``space directions`` field); the reference's A = directions.T;
* ``origin``: (3,) float64 world position of sample [0, 0, 0].

World position of sample i is ``A @ i + origin`` (reference section 4: no half-voxel
shift). Grids are centred on a chosen world point; orientation is a rotation times
an (optionally anisotropic) diagonal spacing.

The Möbius volume (Sec. 4.1 of the seed paper; 64 x 64 x 32, cells of side 1/32
tiling the world box [-1,1] x [-1,1] x [-0.5,0.5], sample centres at +-(1 - 1/64)
and +-(0.5 - 1/64), axis-aligned directions diag(1/32)):
    f = (1 - b) band + b blobs,   b = 0.6
    band  = exp(-n^2 / (2 sn^2)) exp(-(s / w)^4),          sn = 0.045, w = 0.33
    blobs = sum_k exp(-|x - c_k|^2 / (2 sb^2)),            sb = 0.12
    c_k = R (cos 2 pi k/7, sin 2 pi k/7, 0),               R = 0.55, k = 0..6
At azimuth th with half-plane coordinates (u, v) = (rho - R, z), the strip's
cross-section direction d = cos(th/2) r^ + sin(th/2) z^ (a half twist per turn)
gives the in-band coordinate s = (u, v).d and the normal offset n = (u, v).d_perp.
Only s^2 and n^2 enter, and they are single-valued under th -> th + 2 pi, so f is
smooth away from the z axis (where it is ~exp(-R^2 / 2 sn^2) ~ 0). The core circle
has f = 0.4, blob centres f ~ 1.0, the far field 0 (samples span ~[0, 0.988]).
Isovalue 0.3 shows the twisted band as a thin slab with seven blobs; ridge surfaces
lie on the band's midsurface n = 0 (|s| < w); the seven local maxima sit at the c_k.
The recommended Fig. 2 camera is :data:`MOBIUS_CAMERA`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import nrrd
import numpy as np

MOBIUS_SHAPE = (64, 64, 32)
MOBIUS_SPACING = 1.0 / 32.0
MOBIUS_EXTENT = ((-1.0, 1.0), (-1.0, 1.0), (-0.5, 0.5))
MOBIUS_ISOVALUE = 0.3


@dataclass(frozen=True)
class Fig2Camera:
    """Inputs of the paper's Fig. 2 renderer (look-at is the origin, up is +z)."""

    camEye: tuple[float, float, float] = (4.0, 6.0, 6.0)
    camDepth: float = 3.0
    camFOV: float = 12.0
    rayStep: float = 0.01
    thick: float = 0.03
    v0: float = MOBIUS_ISOVALUE


MOBIUS_CAMERA = Fig2Camera()

_COMPONENT_KIND = {(2,): "2-vector", (3,): "3-vector", (4,): "4-vector", (2, 2): "2D-matrix", (3, 3): "3D-matrix"}


class Volume(NamedTuple):
    """Samples plus world orientation; unpacks as (data, directions, origin)."""

    data: np.ndarray
    directions: np.ndarray
    origin: np.ndarray

    @property
    def A(self) -> np.ndarray:
        """Index-to-world matrix (column j = direction of index axis j)."""
        return self.directions.T

    def world_positions(self) -> np.ndarray:
        """World position of every sample, shape (*spatial_shape, 3)."""
        return grid_positions(self.data.shape[:3], self.directions, self.origin)


def rotation_matrix(axis: Sequence[float], angle: float) -> np.ndarray:
    """Right-handed rotation by `angle` radians about `axis` (Rodrigues)."""
    k = np.asarray(axis, dtype=np.float64)
    k = k / np.linalg.norm(k)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * (K @ K)


OBLIQUE_ROTATION = rotation_matrix((1.0, 2.0, 3.0), 0.7)


def centered_orientation(
    shape: Sequence[int],
    spacing: Sequence[float] | float,
    rotation: np.ndarray | None = None,
    center: Sequence[float] = (0.0, 0.0, 0.0),
) -> tuple[np.ndarray, np.ndarray]:
    """(directions, origin) of a grid with the given spacing, rotated, centred on `center`."""
    steps = np.broadcast_to(np.asarray(spacing, dtype=np.float64), (3,))
    R = np.eye(3) if rotation is None else np.asarray(rotation, dtype=np.float64)
    A = R @ np.diag(steps)
    mid = (np.asarray(shape, dtype=np.float64) - 1.0) / 2.0
    return A.T.copy(), np.asarray(center, dtype=np.float64) - A @ mid


def grid_positions(shape: Sequence[int], directions: np.ndarray, origin: np.ndarray) -> np.ndarray:
    """World positions (*shape, 3) of all samples: A @ idx + origin."""
    idx = np.stack(np.meshgrid(*[np.arange(n, dtype=np.float64) for n in shape], indexing="ij"), axis=-1)
    return idx @ np.asarray(directions, dtype=np.float64) + np.asarray(origin, dtype=np.float64)


def sample(
    func: Callable[[np.ndarray], np.ndarray],
    shape: Sequence[int],
    spacing: Sequence[float] | float,
    rotation: np.ndarray | None = None,
    center: Sequence[float] = (0.0, 0.0, 0.0),
) -> Volume:
    """Sample func(world points (..., 3)) on a centred, oriented grid as float32."""
    directions, origin = centered_orientation(shape, spacing, rotation, center)
    values = func(grid_positions(shape, directions, origin))
    return Volume(np.ascontiguousarray(values, dtype=np.float32), directions, origin)


# ---------------------------------------------------------------- Möbius strip


def mobius_field(
    x: np.ndarray,
    R: float = 0.55,
    w: float = 0.33,
    sigma_n: float = 0.045,
    sigma_b: float = 0.12,
    n_blobs: int = 7,
    blob_weight: float = 0.6,
) -> np.ndarray:
    """The Möbius strip + blobs scalar field at world points x (..., 3)."""
    px, py, pz = x[..., 0], x[..., 1], x[..., 2]
    rho = np.hypot(px, py)
    safe = np.maximum(rho, 1e-300)
    cos_t, sin_t = np.where(rho > 0, px / safe, 1.0), np.where(rho > 0, py / safe, 0.0)
    u, v = rho - R, pz
    s2 = 0.5 * (1 + cos_t) * u**2 + 0.5 * (1 - cos_t) * v**2 + sin_t * u * v
    n2 = 0.5 * (1 - cos_t) * u**2 + 0.5 * (1 + cos_t) * v**2 - sin_t * u * v
    band = np.exp(-np.maximum(n2, 0.0) / (2 * sigma_n**2) - (np.maximum(s2, 0.0) / w**2) ** 2)
    blobs = _blobs(x, mobius_blob_centers(R, n_blobs), sigma_b)
    return (1.0 - blob_weight) * band + blob_weight * blobs


def mobius_blob_centers(R: float = 0.55, n_blobs: int = 7) -> np.ndarray:
    """Blob centres c_k = R (cos 2 pi k/n, sin 2 pi k/n, 0), shape (n, 3)."""
    theta = 2 * np.pi * np.arange(n_blobs) / n_blobs
    return np.stack([R * np.cos(theta), R * np.sin(theta), np.zeros(n_blobs)], axis=-1)


def _blobs(x: np.ndarray, centers: np.ndarray, sigma: float) -> np.ndarray:
    """Sum of unit-height isotropic Gaussians at the given centres."""
    total = np.zeros(x.shape[:-1])
    for c in centers:
        total += np.exp(-np.sum((x - c) ** 2, axis=-1) / (2 * sigma**2))
    return total


def mobius(shape: Sequence[int] = MOBIUS_SHAPE, spacing: float = MOBIUS_SPACING, **params: float) -> Volume:
    """The paper's 64x64x32 Möbius-strip volume: cells of side 1/32 tiling
    [-1,1]x[-1,1]x[-0.5,0.5] (sample centres at +-(1 - 1/64), +-(0.5 - 1/64))."""
    return sample(lambda p: mobius_field(p, **params), shape, spacing)


def mobius_flow(shape: Sequence[int] = MOBIUS_SHAPE, spacing: float = MOBIUS_SPACING) -> Volume:
    """A 3-vector flow on the Möbius grid for the Sec. 5.4 vortex renderers:
    V = (0.3 fx - fy, fx + 0.3 fy, fz) from the central differences g = (fx, fy, fz)
    of the Möbius field's float64 samples (a rotated, slightly expanding gradient:
    swirls around the band with vortex cores where V is parallel to its Jacobian's
    real eigenvector)."""
    m = mobius(shape, spacing)
    f = mobius_field(grid_positions(shape, m.directions, m.origin))
    g = np.gradient(f, spacing)
    flow = np.stack([0.3 * g[0] - g[1], g[0] + 0.3 * g[1], g[2]], -1)
    return Volume(np.ascontiguousarray(flow, np.float32), m.directions, m.origin)


# ------------------------------------------------------------ analytic volumes


def sphere(
    shape: Sequence[int] = (40, 40, 40),
    spacing: Sequence[float] | float = 0.05,
    rotation: np.ndarray | None = None,
    center: Sequence[float] = (0.0, 0.0, 0.0),
) -> Volume:
    """f = |x - center|: the isosurface f = r is a sphere of radius r."""
    c = np.asarray(center, dtype=np.float64)
    return sample(lambda p: np.linalg.norm(p - c, axis=-1), shape, spacing, rotation, center)


def torus(
    shape: Sequence[int] = (48, 48, 24),
    spacing: Sequence[float] | float = 0.05,
    rotation: np.ndarray | None = None,
    major: float = 0.7,
) -> Volume:
    """f = distance to the circle of radius `major` in the z = 0 plane."""

    def field(p: np.ndarray) -> np.ndarray:
        return np.hypot(np.hypot(p[..., 0], p[..., 1]) - major, p[..., 2])

    return sample(field, shape, spacing, rotation)


Coeffs = Mapping[tuple[int, int, int], float]


def eval_polynomial(coeffs: Coeffs, x: np.ndarray, deriv: int = 0) -> np.ndarray:
    """Analytic value (..), gradient (.., 3) or Hessian (.., 3, 3) of
    sum c_ijk x^i y^j z^k at points x (..., 3)."""
    x = np.asarray(x, dtype=np.float64)
    out = np.zeros(x.shape[:-1] + (3,) * deriv)
    for powers, c in coeffs.items():
        for slot, orders in _derivative_slots(deriv):
            term = c * np.ones(x.shape[:-1])
            for a in range(3):
                term = term * _monomial_derivative(x[..., a], powers[a], orders[a])
            out[(...,) + slot] += term
    return out


def _derivative_slots(deriv: int) -> list[tuple[tuple[int, ...], tuple[int, int, int]]]:
    """(output index, per-axis derivative counts) for each component of the order."""
    if deriv == 0:
        return [((), (0, 0, 0))]
    if deriv == 1:
        return [((a,), tuple(int(a == b) for b in range(3))) for a in range(3)]
    if deriv == 2:
        return [((a, b), tuple(int(a == c) + int(b == c) for c in range(3))) for a in range(3) for b in range(3)]
    raise ValueError("deriv must be 0, 1 or 2")


def _monomial_derivative(x: np.ndarray, power: int, order: int) -> np.ndarray:
    """d^order/dx^order of x^power."""
    if order > power:
        return np.zeros_like(x)
    factor = float(np.prod(np.arange(power - order + 1, power + 1))) if order else 1.0
    return factor * x ** (power - order)


def polynomial(
    coeffs: Coeffs,
    shape: Sequence[int] = (16, 16, 16),
    spacing: Sequence[float] | float = 0.1,
    rotation: np.ndarray | None = None,
    center: Sequence[float] = (0.0, 0.0, 0.0),
    dtype: type = np.float32,
) -> Volume:
    """Samples of the polynomial sum c_ijk x^i y^j z^k (world coordinates).

    A kernel that reproduces cubics (e.g. c4hexic) reconstructs it exactly when
    its total degree is <= 3 (for any orientation). Use dtype=np.float64 for
    oracle-precision tests; the NRRD writer always stores float32.
    """
    directions, origin = centered_orientation(shape, spacing, rotation, center)
    values = eval_polynomial(coeffs, grid_positions(shape, directions, origin))
    return Volume(np.ascontiguousarray(values, dtype=dtype), directions, origin)


# --------------------------------------------------------------------- writer


def nrrd_header(vol: Volume, encoding: str = "gzip") -> dict:
    """pynrrd header: float, space RAS, directions, origin, kinds (components first)."""
    comp = tuple(vol.data.shape[3:])
    dirs = np.asarray(vol.directions, dtype=np.float64)
    kinds = ["space"] * 3
    if comp:
        if comp not in _COMPONENT_KIND:
            raise ValueError(f"no NRRD kind for voxel components of shape {comp}")
        kinds = [_COMPONENT_KIND[comp]] + kinds
        dirs = np.vstack([np.full((1, 3), np.nan), dirs])
    return {
        "type": "float",
        "encoding": encoding,
        "space": "right-anterior-superior",
        "space directions": dirs,
        "space origin": np.asarray(vol.origin, dtype=np.float64),
        "kinds": kinds,
    }


def write_nrrd(vol: Volume, path: str | Path, encoding: str = "gzip") -> None:
    """Write a volume as a float32 NRRD (encoding 'gzip' or 'raw')."""
    if encoding not in ("gzip", "raw"):
        raise ValueError(f"encoding must be 'gzip' or 'raw', not {encoding!r}")
    data = np.asarray(vol.data, dtype=np.float32)
    comp = data.shape[3:]
    if comp:
        data = np.moveaxis(data.reshape(*data.shape[:3], -1), -1, 0)
    header = nrrd_header(vol, encoding)
    nrrd.write(str(path), np.asfortranarray(data), header, index_order="F")
