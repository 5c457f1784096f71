"""Independent numpy version of the seed paper's Fig. 2 isosurface ray caster.

Same sample positions and arithmetic as the Diderot program, in float64:

    camN = normalize(-camEye); camU = normalize(camN x [0,0,1]); camV = camN x camU
    camNear, camFar = |camEye| -+ camDepth/2;  UVmax = tan(camFOV pi/360) |camEye|
    rayU = lerp(-UVmax, UVmax, -0.5, ui, imgRes-0.5)   (rayV likewise with vi)
    rayVec = camN + (rayU camU + rayV camV)/|camEye|
    rayN = camNear - rayStep, then per update: rayN += rayStep; stop once rayN > camFar
    pos = camEye + rayN rayVec; skip unless inside(pos, F) and |grad F| != 0
    step = (v0 - F) grad F / (grad F . grad F); aa = clamp(0, 1, 1.5 (1 - |step|/thick))
    skip if aa == 0; gg = (normalize(step) . [0,0,1])^2
    gray += tt aa (0.2 + 0.8 gg); tt *= 1 - aa
    rgba = [gray/q, gray/q, gray/q, 1 - tt] with q = 1 - tt if tt < 1 else 1

with F = bspln3 (*) vol and no border control. All rays march in lockstep (their
rayN sequences are identical, built by repeated float64 addition as the strand
does). normalize(0) is NaN, as in the reference (quirk 5).

Output: array (imgRes, imgRes, 4) indexed [vi, ui, channel]; this is the C-order
memory layout of the Diderot output NRRD (axis 0 = channel, then ui, then vi), i.e.
out[vi, ui, c] == nrrd.read(path)[0][c, ui, vi].
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .kernels_np import get_kernel
from .probe_np import inside, load_nrrd_world, probe_derivs


def camera_basis(camEye: Sequence[float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(camN, camU, camV) of Fig. 2 lines 14-16: look-at origin, pseudo-up +z."""
    eye = np.asarray(camEye, dtype=np.float64)
    camN = -eye / np.linalg.norm(eye)
    cross = np.cross(camN, [0.0, 0.0, 1.0])
    camU = cross / np.linalg.norm(cross)
    return camN, camU, np.cross(camN, camU)


def ray_vectors(camEye: Sequence[float], camFOV: float, imgRes: int) -> np.ndarray:
    """rayVec for every strand, shape (imgRes, imgRes, 3) indexed [vi, ui]."""
    eye = np.asarray(camEye, dtype=np.float64)
    dist = np.linalg.norm(eye)
    camN, camU, camV = camera_basis(eye)
    uv_max = np.tan(camFOV * np.pi / 360.0) * dist
    coord = -uv_max + ((np.arange(imgRes) + 0.5) / imgRes) * (2 * uv_max)
    rayU, rayV = coord[None, :, None], coord[:, None, None]
    return camN + (rayU * camU + rayV * camV) / dist


def ray_distances(camEye: Sequence[float], camDepth: float, rayStep: float) -> np.ndarray:
    """The rayN values at which a strand samples (repeated addition, <= camFar)."""
    dist = float(np.linalg.norm(np.asarray(camEye, dtype=np.float64)))
    near, far = dist - camDepth / 2.0, dist + camDepth / 2.0
    values, rayN = [], near - rayStep
    while True:
        rayN += rayStep
        if rayN > far:
            return np.asarray(values)
        values.append(rayN)


def atent(d: np.ndarray, thick: float) -> np.ndarray:
    """Capped tent opacity clamp(0, 1, 1.5 (1 - |d|/thick))."""
    return np.clip(1.5 * (1.0 - np.abs(d) / thick), 0.0, 1.0)


def shade_samples(value: np.ndarray, grad: np.ndarray, v0: float, thick: float) -> tuple[np.ndarray, np.ndarray]:
    """Opacity aa and lit intensity (0.2 + 0.8 gg) of samples with nonzero gradient."""
    gg2 = np.sum(grad * grad, axis=-1)
    step = ((v0 - value) / gg2)[:, None] * grad
    length = np.sqrt(np.sum(step * step, axis=-1))
    aa = atent(length, thick)
    with np.errstate(divide="ignore", invalid="ignore"):
        unit_z = step[:, 2] * (1.0 / length)
    return aa, 0.2 + 0.8 * unit_z * unit_z


def _march(
    data: np.ndarray,
    M: np.ndarray,
    t: np.ndarray,
    eye: np.ndarray,
    rays: np.ndarray,
    distances: np.ndarray,
    v0: float,
    thick: float,
    kernel: str,
) -> tuple[np.ndarray, np.ndarray]:
    """Lockstep march of rays (P, 3): final (gray, tt) per ray."""
    support = get_kernel(kernel).support
    gray, tt = np.zeros(len(rays)), np.ones(len(rays))
    for rayN in distances:
        pos = eye + rayN * rays
        live = np.flatnonzero(inside(data, M, t, support, pos))
        if live.size == 0:
            continue
        value, grad = probe_derivs(data, M, t, kernel, pos[live], max_deriv=1)
        strong = np.sqrt(np.sum(grad * grad, axis=-1)) != 0
        live, value, grad = live[strong], value[strong], grad[strong]
        aa, light = shade_samples(value, grad, v0, thick)
        hit = aa != 0
        live, aa, light = live[hit], aa[hit], light[hit]
        gray[live] += tt[live] * aa * light
        tt[live] *= 1.0 - aa
    return gray, tt


def final_rgba(gray: np.ndarray, tt: np.ndarray) -> np.ndarray:
    """Un-premultiplied [gray/q, gray/q, gray/q, 1 - tt], shape (..., 4)."""
    q = np.where(tt < 1, 1.0 - tt, 1.0)
    g = gray / q
    return np.stack([g, g, g, 1.0 - tt], axis=-1)


def render(
    data: np.ndarray,
    M: np.ndarray,
    t: np.ndarray,
    camEye: Sequence[float],
    camDepth: float,
    camFOV: float,
    imgRes: int,
    rayStep: float,
    thick: float,
    v0: float,
    kernel: str = "bspln3",
) -> np.ndarray:
    """Fig. 2 image of the volume data (indexed [x,y,z]) with world-to-index (M, t).

    Returns (imgRes, imgRes, 4) float64 indexed [vi, ui, channel].
    """
    eye = np.asarray(camEye, dtype=np.float64)
    rays = ray_vectors(eye, camFOV, imgRes).reshape(-1, 3)
    gray, tt = _march(
        np.asarray(data, dtype=np.float64), M, t, eye, rays,
        ray_distances(eye, camDepth, rayStep), v0, thick, kernel,
    )
    return final_rgba(gray, tt).reshape(imgRes, imgRes, 4)


def render_file(path: str | Path, **inputs: float | Sequence[float]) -> np.ndarray:
    """render() on an NRRD file; inputs are the Fig. 2 inputs by name."""
    data, M, t = load_nrrd_world(path)
    return render(data, M, t, **inputs)  # type: ignore[arg-type]
