"""Particle positions: random seeds inside a volume's domain, PLY and PNG point clouds.

A particle program (the paper's Appendix B) reads its initial positions ``ipos``
and writes its particles' ``pos`` as an NRRD of sizes ``3 N``: axis 0 holds the
three components (fastest), axis 1 the particles (kinds ``3-vector list``).

Seeding (:func:`seed_points`) follows the runtime's world-space rules
(runtime/src/image.c): world = A idx + o with sample i at index i, A's column j
the space direction of space axis j; without a space, axis mins/maxs (node or
cell centring), else spacings (missing: 1), origin 0. Seeds are uniform in the
index box [margin, size - 1 - margin] of every axis, mapped to world space; the
map is affine, so they are uniform in the world-space parallelepiped too. The
default margin 2 is the support of bspln3 / c4hexic, whose ``inside`` needs
s - 1 < idx < size - s.

Pictures (:func:`render_points`): a perspective view of the points as shaded
discs (sphere impostors), z-buffered, fading towards the white background with
depth; numpy only, written with :func:`dcc.data.png.write_png`.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

import nrrd
import numpy as np

from . import png

DEFAULT_MARGIN = 2.0
DEFAULT_DIRECTION = (4.0, 3.0, 2.5)  # default view direction (from the look-at point to the eye)
POINT_RGB = np.array([0.15, 0.3, 0.65])  # colour of the nearest, fully lit discs
FOG = 0.6  # fraction of white mixed into the farthest discs
_LIGHT = np.array([-0.35, 0.45, -1.0]) / np.linalg.norm([-0.35, 0.45, -1.0])  # camera frame, towards the light
_SPACE_KINDS = {"domain", "space", "time"}
_NO_KIND = {"???", "none"}
_SPACE_DIM = {
    "right-anterior-superior": 3, "ras": 3, "left-anterior-superior": 3, "las": 3,
    "left-posterior-superior": 3, "lps": 3, "scanner-xyz": 3, "3d-right-handed": 3, "3d-left-handed": 3,
    "right-anterior-superior-time": 4, "rast": 4, "left-anterior-superior-time": 4, "last": 4,
    "left-posterior-superior-time": 4, "lpst": 4, "scanner-xyz-time": 4,
    "3d-right-handed-time": 4, "3d-left-handed-time": 4,
}  # fmt: skip


class Frame(NamedTuple):
    """A volume's space axes: samples per axis, index-to-world matrix, origin."""

    sizes: np.ndarray  # (3,) int
    A: np.ndarray  # (3, 3), column j = world step of space axis j
    origin: np.ndarray  # (3,) world position of sample [0, 0, 0]

    def to_world(self, idx: np.ndarray) -> np.ndarray:
        """World positions (..., 3) of index-space positions (..., 3)."""
        return np.asarray(idx, dtype=np.float64) @ self.A.T + self.origin


# ------------------------------------------------------------------- seeding


def _header_list(header: dict, *names: str) -> list | None:
    for name in names:
        if header.get(name) is not None:
            return list(header[name])
    return None


def volume_frame(header: dict, name: str = "volume") -> Frame:
    """The world frame of a 3-D (scalar or vector) volume from its pynrrd header."""
    dim = int(header.get("dimension", len(header["sizes"])))
    sizes = [int(s) for s in header["sizes"]]
    kinds = _header_list(header, "kinds") or [None] * dim
    kinds = [None if k is None or str(k).lower() in _NO_KIND else str(k).lower() for k in kinds]
    space = [i for i, k in enumerate(kinds) if k is None or k in _SPACE_KINDS]
    other = [i for i in range(dim) if i not in space]
    if other and other != [0]:
        bad = other[-1]
        raise ValueError(f"{name}: axis {bad} has kind '{kinds[bad]}'; only axis 0 may hold voxel components")
    if len(space) != 3:
        hint = " (axis 0 needs a vector kind to hold components)" if dim == 4 and not other else ""
        raise ValueError(f"{name}: is not a 3-D volume ({len(space)} space axes){hint}")
    space_dim = header.get("space dimension")
    if space_dim is None and header.get("space") is not None:
        key = str(header["space"]).lower()
        if key not in _SPACE_DIM:
            raise ValueError(f"{name}: unknown space '{header['space']}'")
        space_dim = _SPACE_DIM[key]
    A, origin = np.eye(3), np.zeros(3)
    if space_dim is not None:
        if int(space_dim) != 3:
            raise ValueError(f"{name}: has space dimension {space_dim} but 3 space axes")
        dirs = header.get("space directions")
        for j, ax in enumerate(space):
            row = None if dirs is None else np.asarray(dirs[ax], dtype=np.float64)
            if row is not None and row.shape == (3,) and not np.all(np.isnan(row)):
                A[:, j] = row
        if header.get("space origin") is not None:
            origin = np.asarray(header["space origin"], dtype=np.float64).reshape(3)
    else:
        mins = _header_list(header, "axis mins", "axismins")
        maxs = _header_list(header, "axis maxs", "axismaxs")
        centers = _header_list(header, "centerings", "centers") or ["???"] * dim
        if mins and maxs and all(np.isfinite(mins[a]) and np.isfinite(maxs[a]) for a in space):
            for j, ax in enumerate(space):
                lo, hi, n = float(mins[ax]), float(maxs[ax]), sizes[ax]
                if str(centers[ax]).lower() == "node":
                    A[j, j], origin[j] = ((hi - lo) / (n - 1) if n > 1 else 1.0), lo
                else:
                    A[j, j], origin[j] = (hi - lo) / n, lo + (hi - lo) / (2 * n)
        else:
            spacings = _header_list(header, "spacings")
            for j, ax in enumerate(space):
                s = float(spacings[ax]) if spacings else float("nan")
                A[j, j] = s if np.isfinite(s) else 1.0
    if not np.all(np.isfinite(origin)):
        raise ValueError(f"{name}: has a non-finite space origin")
    det = np.linalg.det(A) if np.all(np.isfinite(A)) else 0.0
    if det == 0.0 or not np.isfinite(det):
        raise ValueError(f"{name}: has singular or non-finite space directions")
    return Frame(np.array([sizes[a] for a in space]), A, origin)


def read_frame(path: str | Path) -> Frame:
    """The world frame of the 3-D volume in an NRRD file (header only)."""
    return volume_frame(nrrd.read_header(str(path)), str(path))


def seed_points(
    frame: Frame, n: int, margin: float = DEFAULT_MARGIN, seed: int = 0, dtype: type = np.float32
) -> np.ndarray:
    """n points (n, 3) of `dtype`, uniform in the index box [margin, size - 1 - margin]^3.

    Points whose rounding to `dtype` leaves the box (only within rounding error of
    its faces) are drawn again, so the stored positions satisfy the bound exactly
    (in float64 arithmetic). Deterministic for a given seed (numpy default_rng).
    """
    if n < 1:
        raise ValueError(f"need at least one point, got {n}")
    if not margin >= 0:
        raise ValueError(f"margin must be >= 0, got {margin:g}")
    lo = float(margin)
    hi = frame.sizes.astype(np.float64) - 1.0 - lo
    if np.any(hi <= lo):
        shape = "x".join(str(s) for s in frame.sizes)
        limit = (min(frame.sizes) - 1) / 2
        raise ValueError(f"margin {margin:g} is too big for a {shape} volume (need margin < {limit:g})")
    rng = np.random.default_rng(seed)
    M = np.linalg.inv(frame.A)
    out = np.empty((n, 3), dtype=dtype)
    todo = np.arange(n)
    for _ in range(100):
        idx = lo + rng.random((todo.size, 3)) * (hi - lo)
        world = frame.to_world(idx).astype(dtype)
        back = (world.astype(np.float64) - frame.origin) @ M.T
        ok = np.all((back >= lo) & (back <= hi), axis=1)
        out[todo[ok]] = world[ok]
        todo = todo[~ok]
        if todo.size == 0:
            return out
    raise ValueError(f"cannot place seeds inside the box at {np.dtype(dtype).name} precision (try --double)")


def points_header(dtype: type = np.float32, encoding: str = "gzip") -> dict:
    """pynrrd header of a 3 x N position list."""
    if encoding not in ("gzip", "raw"):
        raise ValueError(f"encoding must be 'gzip' or 'raw', not {encoding!r}")
    return {"type": "double" if np.dtype(dtype) == np.float64 else "float", "encoding": encoding,
            "kinds": ["3-vector", "list"]}  # fmt: skip


def write_points(points: np.ndarray, path: str | Path, encoding: str = "gzip") -> None:
    """Write points (N, 3) (float32 or float64) as an NRRD of sizes 3 N."""
    pts = np.asarray(points)
    if pts.dtype != np.float64:
        pts = pts.astype(np.float32)
    data = np.asfortranarray(pts.reshape(-1, 3).T)
    nrrd.write(str(path), data, points_header(pts.dtype, encoding), index_order="F")


def write_seeds(
    volume: str | Path,
    out: str | Path,
    n: int,
    margin: float = DEFAULT_MARGIN,
    seed: int = 0,
    double: bool = False,
    encoding: str = "gzip",
) -> np.ndarray:
    """`seeds` command: n random positions inside `volume`'s domain, written to `out`."""
    pts = seed_points(read_frame(volume), n, margin, seed, np.float64 if double else np.float32)
    write_points(pts, out, encoding)
    return pts


# ------------------------------------------------------------ reading points


def read_points(path: str | Path) -> tuple[np.ndarray, int, int]:
    """Points (N, 3) of an NRRD with sizes `3 N` (or `2 N`: z = 0), the count dropped
    for not being finite, and the component count (3 or 2). Axes after the first
    are flattened in file order; float32 stays float32, anything else is float64."""
    data, _ = nrrd.read(str(path), index_order="F")
    if data.ndim == 1:
        data = data[:, None]
    if data.shape[0] not in (2, 3):
        sizes = " ".join(str(s) for s in data.shape)
        raise ValueError(f"{path}: expected positions with sizes '3 N' (or '2 N'), got sizes '{sizes}'")
    ncomp = data.shape[0]
    pts = data.reshape(ncomp, -1, order="F").T
    if pts.dtype != np.float32:
        pts = pts.astype(np.float64)
    if ncomp == 2:
        pts = np.concatenate([pts, np.zeros((len(pts), 1), pts.dtype)], axis=1)
    finite = np.all(np.isfinite(pts), axis=1)
    return np.ascontiguousarray(pts[finite]), int(np.count_nonzero(~finite)), ncomp


# ------------------------------------------------------------------------ PLY


def ply_text(points: np.ndarray, comment: str | None = None) -> str:
    """ASCII PLY point cloud; values round-trip exactly (shortest repr of their type)."""
    pts = np.asarray(points)
    ptype = "float" if pts.dtype == np.float32 else "double"
    if pts.dtype not in (np.float32, np.float64):
        pts = pts.astype(np.float64)
    lines = ["ply", "format ascii 1.0"]
    if comment:
        lines.append("comment " + " ".join(comment.split()))
    lines += [f"element vertex {len(pts)}"] + [f"property {ptype} {c}" for c in "xyz"] + ["end_header"]
    if pts.dtype == np.float32:
        rows = (" ".join(str(v) for v in row) for row in pts)  # numpy's shortest float32 repr
    else:
        rows = (" ".join(repr(v) for v in row) for row in pts.tolist())
    return "\n".join([*lines, *rows]) + "\n"


def write_ply(points: np.ndarray, path: str | Path, comment: str | None = None) -> None:
    """Write points (N, 3) as an ASCII PLY file."""
    Path(path).write_text(ply_text(points, comment), encoding="ascii")


# -------------------------------------------------------------------- render


class Camera(NamedTuple):
    eye: np.ndarray
    at: np.ndarray
    up: np.ndarray
    fov: float  # vertical field of view, degrees


def median_nn_distance(points: np.ndarray, work: int = 20_000_000) -> float:
    """Median distance from a point to its nearest other point (0 for < 2 points).

    Exact while N^2 <= `work` (N <= 4472 by default), else estimated from
    max(512, work / N) evenly spaced query points, each against all points.
    """
    pts = np.asarray(points, dtype=np.float64)
    if len(pts) < 2:
        return 0.0
    pts = pts - pts.mean(axis=0)
    scale = float(np.max(np.abs(pts)))
    if scale == 0.0:
        return 0.0
    pts = pts / scale  # in [-1, 1]: no overflow, little cancellation below
    queries = np.unique(np.linspace(0, len(pts) - 1, min(len(pts), max(512, work // len(pts)))).astype(np.int64))
    sq = np.sum(pts**2, axis=1)
    best = np.empty(len(queries))
    chunk = max(1, 2_000_000 // len(pts))  # rows of at most ~16 MB of distances
    for start in range(0, len(queries), chunk):
        q = queries[start : start + chunk]
        d2 = sq[q, None] + sq[None, :] - 2.0 * (pts[q] @ pts.T)
        d2[np.arange(len(q)), q] = np.inf
        nearest = np.argmin(d2, axis=1)
        best[start : start + len(q)] = np.linalg.norm(pts[q] - pts[nearest], axis=1)  # re-measured exactly
    return float(np.median(best)) * scale


def _unit(v: Sequence[float] | np.ndarray, what: str) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    norm = np.linalg.norm(v)
    if not norm > 0 or not np.isfinite(norm):
        raise ValueError(f"{what} must be a non-zero finite vector")
    return v / norm


def choose_camera(
    points: np.ndarray,
    size: tuple[int, int],
    eye: Sequence[float] | None = None,
    at: Sequence[float] | None = None,
    up: Sequence[float] | None = None,
    fov: float = 30.0,
    radius: float = 0.0,
    planar: bool = False,
) -> Camera:
    """Camera with defaults: look at the centroid from DEFAULT_DIRECTION (planar: from +z,
    up +y) at the distance that frames the bounding sphere (grown by `radius`)."""
    if not 0.0 < fov < 180.0:
        raise ValueError(f"fov must be between 0 and 180 degrees, got {fov:g}")
    pts = np.asarray(points, dtype=np.float64)
    at_v = np.asarray(at, dtype=np.float64) if at is not None else (pts.mean(axis=0) if len(pts) else np.zeros(3))
    if eye is None:
        direction = _unit((0.0, 0.0, 1.0) if planar else DEFAULT_DIRECTION, "direction")
        extent = float(np.max(np.linalg.norm(pts - at_v, axis=1))) if len(pts) else 0.0
        extent = (extent + radius) or 1.0
        w, h = size
        half = np.arctan(np.tan(np.radians(fov) / 2) * min(w, h) / h)  # the narrower half-angle
        eye_v = at_v + direction * (1.05 * extent / np.sin(half))
    else:
        eye_v = np.asarray(eye, dtype=np.float64)
        if np.array_equal(eye_v, at_v):
            raise ValueError("eye and at must differ")
    forward = _unit(at_v - eye_v, "at - eye")
    if up is None:
        candidates = [(0.0, 1.0, 0.0)] if planar else [(0.0, 0.0, 1.0), (0.0, 1.0, 0.0)]
        fits = [np.array(c) for c in candidates if np.linalg.norm(np.cross(forward, c)) > 1e-6]
        up_v = fits[0] if fits else np.array([1.0, 0.0, 0.0])
    else:
        up_v = _unit(up, "up")
        if np.linalg.norm(np.cross(forward, up_v)) < 1e-6:
            raise ValueError("up is parallel to the viewing direction")
    return Camera(eye_v, at_v, up_v, float(fov))


def _stamp_fragments(cx, cy, rp, k, width, height):
    """Pixels (flat index) and disc offsets of discs of centre (cx, cy), radius rp (px).

    Each disc is stamped with a (2k+1)^2 box around the pixel holding its centre; only pixels
    inside the image and the disc are kept. Returns (point, pixel, a, b) with (a, b)
    the pixel centre's offset from the disc centre in radii (b positive down).
    """
    off = np.arange(-k, k + 1)
    ix = np.floor(cx).astype(np.int64)[:, None, None] + off[None, None, :]
    iy = np.floor(cy).astype(np.int64)[:, None, None] + off[None, :, None]
    a = (ix + 0.5 - cx[:, None, None]) / rp[:, None, None]
    b = (iy + 0.5 - cy[:, None, None]) / rp[:, None, None]
    keep = (a * a + b * b < 1.0) & (ix >= 0) & (ix < width) & (iy >= 0) & (iy < height)
    point = np.broadcast_to(np.arange(len(cx))[:, None, None], keep.shape)[keep]
    pixel = (iy * width + ix)[keep]
    return point, pixel, np.broadcast_to(a, keep.shape)[keep], np.broadcast_to(b, keep.shape)[keep]


def render_points(
    points: np.ndarray,
    size: tuple[int, int] = (512, 512),
    eye: Sequence[float] | None = None,
    at: Sequence[float] | None = None,
    up: Sequence[float] | None = None,
    fov: float = 30.0,
    radius: float | None = None,
    planar: bool = False,
) -> tuple[np.ndarray, int]:
    """RGB uint8 image (H, W, 3) of the points as shaded discs, and how many are in view.

    `radius` is the disc radius in world units (default half the median
    nearest-neighbour distance). Row 0 is the top of the view.
    """
    width, height = int(size[0]), int(size[1])
    if width < 1 or height < 1:
        raise ValueError(f"image size must be positive, got {width} x {height}")
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if radius is None:
        nn = median_nn_distance(pts)
        extent = float(np.max(np.ptp(pts, axis=0))) if len(pts) else 0.0
        radius = 0.5 * nn if nn > 0 else 0.02 * (extent or 1.0)
    elif not radius > 0:
        raise ValueError(f"radius must be positive, got {radius:g}")
    cam = choose_camera(pts, (width, height), eye, at, up, fov, radius, planar)
    image = np.ones((height * width, 3))
    if len(pts) == 0:
        return png.to_uint8(image.reshape(height, width, 3)), 0
    forward = _unit(cam.at - cam.eye, "at - eye")
    right = _unit(np.cross(forward, cam.up), "right")
    true_up = np.cross(right, forward)
    rel = pts - cam.eye
    xc, yc, zc = rel @ right, rel @ true_up, rel @ forward
    focal = (height / 2.0) / np.tan(np.radians(cam.fov) / 2.0)
    front = zc > radius  # the whole sphere lies in front of the eye
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        cx = width / 2.0 + focal * xc / zc
        cy = height / 2.0 - focal * yc / zc
        rp = np.maximum(focal * radius / zc, 0.75)  # >= 0.75 px: every disc covers a pixel centre
    vis = front & np.isfinite(cx) & np.isfinite(cy)
    vis &= (cx + rp > 0) & (cx - rp < width) & (cy + rp > 0) & (cy - rp < height)
    sel = np.flatnonzero(vis)
    if sel.size == 0:
        return png.to_uint8(image.reshape(height, width, 3)), 0
    z = zc[sel]
    zmin, zmax = z.min(), z.max()
    fog = FOG * (z - zmin) / (zmax - zmin) if zmax > zmin else np.zeros_like(z)
    zbuf = np.full(height * width, np.inf)
    seen = np.zeros(sel.size, dtype=bool)

    def splat(point: np.ndarray, pixel: np.ndarray, a: np.ndarray, b: np.ndarray) -> None:
        """Shade fragments (sel index, flat pixel, offsets in radii) and z-buffer them."""
        seen[point] = True
        nz = np.sqrt(np.maximum(1.0 - a * a - b * b, 0.0))
        depth = z[point] - radius * nz  # the sphere's visible surface
        order = np.lexsort((depth, pixel))
        first = np.ones(order.size, dtype=bool)
        first[1:] = pixel[order][1:] != pixel[order][:-1]
        win = order[first]  # the nearest fragment of each pixel in this batch
        win = win[depth[win] < zbuf[pixel[win]]]
        normal = np.stack([a[win], -b[win], -nz[win]], axis=1)  # camera frame: right, up, forward
        shade = 0.3 + 0.7 * np.clip(normal @ _LIGHT, 0.0, 1.0)
        f = fog[point[win]][:, None]
        zbuf[pixel[win]] = depth[win]
        image[pixel[win]] = (POINT_RGB * shade[:, None]) * (1.0 - f) + f

    # discs grouped by stamp half-width k; batches of about a million stamp pixels
    k_all = np.ceil(rp[sel]).astype(np.int64) + 1
    for k in np.unique(k_all):
        group = np.flatnonzero(k_all == k)
        if k > 32:  # big discs: one at a time over the visible part of their box
            for g in group:
                i = sel[g]
                x0, x1 = max(int(np.floor(cx[i] - rp[i])), 0), min(int(np.ceil(cx[i] + rp[i])), width - 1)
                y0, y1 = max(int(np.floor(cy[i] - rp[i])), 0), min(int(np.ceil(cy[i] + rp[i])), height - 1)
                ix, iy = np.meshgrid(np.arange(x0, x1 + 1), np.arange(y0, y1 + 1))
                a, b = (ix + 0.5 - cx[i]) / rp[i], (iy + 0.5 - cy[i]) / rp[i]
                keep = a * a + b * b < 1.0
                splat(np.full(np.count_nonzero(keep), g), (iy * width + ix)[keep], a[keep], b[keep])
            continue
        step = max(1, 1_000_000 // (2 * int(k) + 1) ** 2)
        for start in range(0, group.size, step):
            batch = group[start : start + step]
            i = sel[batch]
            p, pix, a, b = _stamp_fragments(cx[i], cy[i], rp[i], int(k), width, height)
            splat(batch[p], pix, a, b)
    return png.to_uint8(image.reshape(height, width, 3)), int(np.count_nonzero(seen))


def export_points(
    in_path: str | Path,
    out_path: str | Path,
    size: tuple[int, int] = (512, 512),
    eye: Sequence[float] | None = None,
    at: Sequence[float] | None = None,
    up: Sequence[float] | None = None,
    fov: float = 30.0,
    radius: float | None = None,
) -> list[str]:
    """`points` command: POS.nrrd to a .ply point cloud or a .png picture.

    Returns notes for stderr (empty input, dropped non-finite points, nothing in view).
    """
    suffix = Path(out_path).suffix.lower()
    if suffix not in (".png", ".ply"):
        raise ValueError(f"{out_path}: output must end in .png or .ply")
    pts, dropped, ncomp = read_points(in_path)
    notes = [f"{in_path}: dropped {dropped} non-finite position(s)"] if dropped else []
    if suffix == ".ply":
        write_ply(pts, out_path, f"{len(pts)} points from {Path(in_path).name} (dcc.data points)")
        if len(pts) == 0:
            notes.append(f"{in_path}: no points; wrote an empty point cloud")
        return notes
    image, drawn = render_points(pts, size, eye, at, up, fov, radius, planar=ncomp == 2)
    png.write_png(out_path, image)
    if len(pts) == 0:
        notes.append(f"{in_path}: no points; wrote a blank image")
    elif drawn == 0:
        notes.append(f"{in_path}: no point is in view; wrote a blank image")
    return notes
