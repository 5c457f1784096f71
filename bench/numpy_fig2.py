"""Speed baseline: the seed paper's Fig. 2 isosurface ray caster in vectorized numpy.

Computes the same thing as the Diderot program (and tests/oracles/raycast_np.py):
the same rayN sequence (repeated addition), the same sample positions, the same
bspln3 convolution sums over the 4x4x4 voxel neighbourhood (no prefiltering), the
same inside / fStrength / aa == 0 skips and the same compositing order. Speed comes
from:

* clipping each ray to the parameter interval where it can pass the inside test
  (a slab test in index space), then re-checking inside exactly per sample;
* a table of every cell's 4x4x4 neighbourhood (one contiguous 64-value row per
  cell, built once with sliding_window_view), so a probe is one row gather; a
  flat 64-offset gather is used instead when the table would exceed 1 GiB;
* separable contraction (z, then y, then x) sharing partial sums between the
  value and the three gradient components;
* compositing with cumprod/cumsum along each ray (sequential, as the strand does);
* chunks of rays sized to a sample budget, so memory stays bounded.

Precision follows ``dtype`` (float32 by default, like dcc without --double).

    python bench/numpy_fig2.py [--vol vol.nrrd] [--res 256] [--repeat 3] [--dtype float64]

Prints timings only (benchmarks never assert on time).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

import nrrd
import numpy as np

SUPPORT = 2  # bspln3


def load_volume(path: str | Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Scalar NRRD -> (data [x,y,z] float64, M, t) with M = A^-1, t = -M origin."""
    data, header = nrrd.read(str(path), index_order="F")
    if data.ndim != 3:
        raise ValueError(f"{path}: expected a scalar 3-D volume, got {data.ndim} axes")
    dirs = header.get("space directions")
    if dirs is None:
        spacings = header.get("spacings", [1.0, 1.0, 1.0])
        dirs = np.diag([s if np.isfinite(s) else 1.0 for s in spacings])
    origin = np.asarray(header.get("space origin", np.zeros(3)), dtype=np.float64)
    M = np.linalg.inv(np.asarray(dirs, dtype=np.float64).T)
    return np.asarray(data, dtype=np.float64), M, -M @ origin


def bspln3_weights(frac: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Weights h(f - o) and h'(f - o) for o = -1, 0, 1, 2: each (..., 4)."""
    f = frac
    f2, f3 = f * f, f * f * f
    w0 = np.stack([(1 - f) ** 3 / 6, 2 / 3 - f2 + f3 / 2, (1 + 3 * f + 3 * f2 - 3 * f3) / 6, f3 / 6], axis=-1)
    d0 = np.stack([-((1 - f) ** 2) / 2, -2 * f + 1.5 * f2, (1 + 2 * f - 3 * f2) / 2, f2 / 2], axis=-1)
    return w0, d0


def camera_rays(camEye: np.ndarray, camFOV: float, imgRes: int) -> np.ndarray:
    """rayVec per strand, (imgRes * imgRes, 3) in [vi, ui] order (ui fastest)."""
    dist = np.linalg.norm(camEye)
    camN = -camEye / dist
    cross = np.cross(camN, [0.0, 0.0, 1.0])
    camU = cross / np.linalg.norm(cross)
    camV = np.cross(camN, camU)
    uv_max = np.tan(camFOV * np.pi / 360.0) * dist
    coord = -uv_max + ((np.arange(imgRes) + 0.5) / imgRes) * (2 * uv_max)
    rays = camN + (coord[None, :, None] * camU + coord[:, None, None] * camV) / dist
    return rays.reshape(-1, 3)


def ray_distances(dist: float, camDepth: float, rayStep: float) -> np.ndarray:
    """rayN values sampled by every strand (repeated addition, stop past camFar)."""
    far, values, rayN = dist + camDepth / 2.0, [], dist - camDepth / 2.0 - rayStep
    while True:
        rayN += rayStep
        if rayN > far:
            return np.asarray(values)
        values.append(rayN)


def clip_rays(
    eye_idx: np.ndarray, dir_idx: np.ndarray, size: np.ndarray, distances: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Per ray, the [first, last) sample numbers that may be inside (slab test, widened)."""
    lo, hi = np.full(len(dir_idx), -np.inf), np.full(len(dir_idx), np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        for a in range(3):
            r0 = (SUPPORT - 1 - eye_idx[a]) / dir_idx[:, a]
            r1 = (size[a] - SUPPORT - eye_idx[a]) / dir_idx[:, a]
            flat = dir_idx[:, a] == 0
            outside = flat & ~((eye_idx[a] > SUPPORT - 1) & (eye_idx[a] < size[a] - SUPPORT))
            near, far = np.where(flat, -np.inf, np.minimum(r0, r1)), np.where(flat, np.inf, np.maximum(r0, r1))
            lo, hi = np.maximum(lo, near), np.where(outside, -np.inf, np.minimum(hi, far))
    first = np.searchsorted(distances, lo, side="left") - 1
    last = np.searchsorted(distances, hi, side="right") + 1
    first, last = np.clip(first, 0, len(distances)), np.clip(last, 0, len(distances))
    return first, np.maximum(last, first)


def neighbourhood_table(data: np.ndarray, budget_bytes: int = 1 << 30) -> np.ndarray | None:
    """Per cell n - 1 (n = floor of an inside position), its 4x4x4 values as one row:
    shape (cells, 64), so a probe gathers one contiguous row. None if over budget."""
    cells = int(np.prod(np.asarray(data.shape) - 3))
    if cells * 64 * data.itemsize > budget_bytes:
        return None
    windows = np.lib.stride_tricks.sliding_window_view(data, (4, 4, 4))
    return np.ascontiguousarray(windows).reshape(cells, 64)


def gather(data: np.ndarray, table: np.ndarray | None, corner: np.ndarray) -> np.ndarray:
    """(N, 4, 4, 4) neighbourhood values [ox, oy, oz] starting at index corner (N, 3)."""
    if table is not None:
        cell = np.ravel_multi_index(tuple(corner.T), tuple(np.asarray(data.shape) - 3))
        return np.take(table, cell, axis=0).reshape(-1, 4, 4, 4)
    data = np.ascontiguousarray(data)  # render_array passes C order: no copy there
    strides = np.asarray(data.strides) // data.itemsize
    grid = np.stack(np.meshgrid(*[np.arange(4)] * 3, indexing="ij"), axis=-1).reshape(-1, 3)
    return np.take(data.reshape(-1), (corner @ strides)[:, None] + grid @ strides).reshape(-1, 4, 4, 4)


def probe_value_gradient(
    data: np.ndarray, table: np.ndarray | None, xi: np.ndarray, M: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """bspln3 value and world gradient at index positions xi (N, 3), all inside."""
    base = np.floor(xi)
    (wx, dx), (wy, dy), (wz, dz) = (bspln3_weights(xi[:, a] - base[:, a]) for a in range(3))
    vals = gather(data, table, base.astype(np.int64) - 1)
    z0 = np.einsum("nijk,nk->nij", vals, wz)
    z1 = np.einsum("nijk,nk->nij", vals, dz)
    y00, y10, y01 = np.einsum("nij,nj->ni", z0, wy), np.einsum("nij,nj->ni", z0, dy), np.einsum("nij,nj->ni", z1, wy)
    value = np.einsum("ni,ni->n", y00, wx)
    grad_idx = np.stack([np.einsum("ni,ni->n", y00, dx), np.einsum("ni,ni->n", y10, wx),
                         np.einsum("ni,ni->n", y01, wx)], axis=-1)
    return value, grad_idx @ M


def shade(value: np.ndarray, grad: np.ndarray, v0: float, thick: float) -> tuple[np.ndarray, np.ndarray]:
    """Per-sample opacity aa and lit intensity; skipped samples get aa = 0, light = 0."""
    gg2 = np.sum(grad * grad, axis=-1)
    strong = np.sqrt(gg2) != 0
    with np.errstate(divide="ignore", invalid="ignore"):
        step = ((v0 - value) / gg2)[:, None] * grad
        length = np.sqrt(np.sum(step * step, axis=-1))
        aa = np.clip(1.5 * (1.0 - length / thick), 0.0, 1.0)
        unit_z = step[:, 2] * (1.0 / length)
    aa = np.where(strong, aa, 0.0)
    light = np.where(aa != 0, 0.2 + 0.8 * unit_z * unit_z, 0.0)
    return aa, light


def composite(aa: np.ndarray, light: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(gray, tt) per ray from (rays, samples) arrays, in strand order."""
    trans = np.cumprod(1.0 - aa, axis=1)
    before = np.concatenate([np.ones((len(aa), 1), aa.dtype), trans[:, :-1]], axis=1)
    gray = np.cumsum(before * aa * light, axis=1)[:, -1] if aa.shape[1] else np.zeros(len(aa))
    tt = trans[:, -1] if aa.shape[1] else np.ones(len(aa))
    return gray, tt


def _march_chunk(
    vol: tuple[np.ndarray, np.ndarray | None, np.ndarray, np.ndarray],
    eye: np.ndarray, rays: np.ndarray, distances: np.ndarray,
    first: np.ndarray, last: np.ndarray, v0: float, thick: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Gray and tt for one chunk of rays, evaluating only candidate samples."""
    data, table, M, t = vol
    size = np.asarray(data.shape, dtype=data.dtype)
    width = int((last - first).max(initial=0))
    k = first[:, None] + np.arange(width)
    valid = k < last[:, None]
    rayN = distances[np.minimum(k, len(distances) - 1)].astype(data.dtype)
    pos = eye + rayN[..., None] * rays[:, None, :]
    xi = pos @ M.T + t
    valid &= np.all((xi > SUPPORT - 1) & (xi < size - SUPPORT), axis=-1)
    aa, light = np.zeros(k.shape, data.dtype), np.zeros(k.shape, data.dtype)
    if valid.any():
        value, grad = probe_value_gradient(data, table, xi[valid], M)
        aa[valid], light[valid] = shade(value, grad, v0, thick)
    return composite(aa, light)


def render_array(
    data: np.ndarray, M: np.ndarray, t: np.ndarray,
    camEye: Sequence[float], camDepth: float, camFOV: float, imgRes: int,
    rayStep: float, thick: float, v0: float,
    dtype: type = np.float32, chunk_samples: int = 1 << 15,
) -> np.ndarray:
    """Fig. 2 image (imgRes, imgRes, 4) indexed [vi, ui, channel] of a loaded volume."""
    data = np.ascontiguousarray(data, dtype=dtype)
    eye = np.asarray(camEye, dtype=np.float64)
    rays = camera_rays(eye, camFOV, imgRes)
    distances = ray_distances(float(np.linalg.norm(eye)), camDepth, rayStep)
    first, last = clip_rays(M @ eye + t, rays @ M.T, np.asarray(data.shape, float), distances)
    vol = (data, neighbourhood_table(data), M.astype(dtype), t.astype(dtype))
    gray, tt = np.zeros(len(rays)), np.ones(len(rays))
    per_ray = max(int((last - first).max(initial=1)), 1)
    step = max(chunk_samples // per_ray, 1)
    for lo in range(0, len(rays), step):
        sl = slice(lo, lo + step)
        gray[sl], tt[sl] = _march_chunk(vol, eye.astype(dtype), rays[sl].astype(dtype), distances,
                                        first[sl], last[sl], dtype(v0), dtype(thick))
    q = np.where(tt < 1, 1.0 - tt, 1.0)
    rgba = np.stack([gray / q, gray / q, gray / q, 1.0 - tt], axis=-1)
    return rgba.reshape(imgRes, imgRes, 4).astype(dtype)


def render(
    vol_path: str | Path, camEye: Sequence[float], camDepth: float, camFOV: float,
    imgRes: int, rayStep: float, thick: float, v0: float, dtype: type = np.float32,
) -> np.ndarray:
    """Render the NRRD at vol_path; returns (imgRes, imgRes, 4) indexed [vi, ui, channel]."""
    data, M, t = load_volume(vol_path)
    return render_array(data, M, t, camEye, camDepth, camFOV, imgRes, rayStep, thick, v0, dtype)


def _default_volume(tmp: Path) -> Path:
    """Write the Möbius volume (needs the repository root importable)."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from dcc.data import synth

    path = tmp / "mobius.nrrd"
    synth.write_nrrd(synth.mobius(), path)
    return path


def main(argv: Sequence[str] | None = None) -> int:
    """Time the renderer; prints seconds per image and samples per second."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vol", help="scalar NRRD (default: the Möbius volume)")
    ap.add_argument("--res", type=int, default=256)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--dtype", choices=["float32", "float64"], default="float32")
    ap.add_argument("--camEye", type=float, nargs=3, default=[4.0, 6.0, 6.0])
    ap.add_argument("--camDepth", type=float, default=3.0)
    ap.add_argument("--camFOV", type=float, default=12.0)
    ap.add_argument("--rayStep", type=float, default=0.01)
    ap.add_argument("--thick", type=float, default=0.03)
    ap.add_argument("--v0", type=float, default=0.3)
    ap.add_argument("-o", "--output", help="also write the image as an rgba NRRD")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(args.vol) if args.vol else _default_volume(Path(tmp))
        inputs = {
            "camEye": args.camEye, "camDepth": args.camDepth, "camFOV": args.camFOV, "imgRes": args.res,
            "rayStep": args.rayStep, "thick": args.thick, "v0": args.v0, "dtype": np.dtype(args.dtype).type,
        }
        times = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            img = render(path, **inputs)
            times.append(time.perf_counter() - t0)
    n_steps = len(ray_distances(float(np.linalg.norm(args.camEye)), args.camDepth, args.rayStep))
    best = min(times)
    print(f"numpy_fig2: {args.res}x{args.res} rays, {n_steps} steps/ray, {args.dtype}: "
          f"best {best:.3f} s, median {sorted(times)[len(times) // 2]:.3f} s "
          f"({args.res * args.res * n_steps / best / 1e6:.1f} M nominal samples/s)")
    if args.output:
        nrrd.write(args.output, np.ascontiguousarray(img.transpose(2, 1, 0), dtype=np.float32),
                   {"kinds": ["4-vector", "space", "space"]}, index_order="F")
    return 0


if __name__ == "__main__":
    sys.exit(main())
