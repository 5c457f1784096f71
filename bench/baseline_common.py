"""What the Numba and Taichi baselines share: inputs, volume, camera, image checks.

Everything here runs once per render, outside the timed kernels' inner loops, and
follows dcc's build of the programs (float32 ``real``) operation for operation:

* the volume is read with pynrrd; world space is the reference semantics' (sec. 4):
  A = the space directions as columns, o = the space origin, M = A^-1 and
  t = -M o computed in double, then rounded to float32 (as dcc's runtime does);
* the camera globals camN, camU, camV, camNear, camFar and the per-image UVmax are
  the programs' global definitions evaluated in float32 in the same order;
* dcc keeps the loop-carried ``rayN += rayStep`` and ``gray += ...`` in double
  (rounding rayN to float32 at each use), so the kernels do too: a float32 rayN
  drifts by up to ~1e-4 world units over 600 steps, enough to move a pixel by
  a few 1e-3 (``ray_distances`` is that sequence, for counting samples).

Images are (imgRes, imgRes, 4) float32 indexed [vi, ui, channel], which is how
pynrrd (C order) reads dcc's rgba output (axis 0 = components, then ui fastest).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import nrrd
import numpy as np

F32 = np.float32


@dataclass(frozen=True)
class RenderInputs:
    """Inputs shared by fig2 and sec41_ridge_line (fBias only read by the latter)."""

    camEye: tuple[float, float, float] = (4.0, 6.0, 6.0)
    camDepth: float = 3.0
    camFOV: float = 12.0
    imgRes: int = 384
    rayStep: float = 0.005
    thick: float = 0.03
    v0: float = 0.3
    fBias: float = 0.0

    def with_(self, **kw: float) -> RenderInputs:
        return replace(self, **kw)

    def dcc_args(self, program: str) -> list[str]:
        """The executable's command line for these inputs (no -vol, -o, -n)."""
        args = ["-camEye", *map(str, self.camEye), "-camDepth", str(self.camDepth),
                "-camFOV", str(self.camFOV), "-imgRes", str(self.imgRes), "-rayStep", str(self.rayStep),
                "-thick", str(self.thick), "-v0", str(self.v0)]
        if program == "sec41_ridge_line":
            args += ["-fBias", str(self.fBias)]
        return args


@dataclass(frozen=True)
class Volume:
    """A scalar volume as the kernels read it."""

    data: np.ndarray  # float32, C-contiguous, indexed [z, y, x] (x fastest, as in the file)
    M: np.ndarray  # float32 (3, 3): index = M @ world + t
    t: np.ndarray  # float32 (3,)
    size: np.ndarray  # int32 (3,): sizes along x, y, z


def load_volume(path: str | Path) -> Volume:
    """A scalar 3-D NRRD, with world space from its space directions and origin."""
    data, header = nrrd.read(str(path), index_order="C")
    if data.ndim != 3:
        raise ValueError(f"{path}: expected a scalar 3-D volume, got {data.ndim} axes")
    dirs = header.get("space directions")
    if dirs is None:
        dirs = np.diag([s if np.isfinite(s) else 1.0 for s in header.get("spacings", [1.0] * 3)])
    A = np.asarray(dirs, dtype=np.float64).T  # column j = direction of index axis j
    origin = np.asarray(header.get("space origin", np.zeros(3)), dtype=np.float64)
    M = np.linalg.inv(A)
    return Volume(np.ascontiguousarray(data, dtype=F32), M.astype(F32), (-M @ origin).astype(F32),
                  np.asarray(data.shape[::-1], dtype=np.int32))


@dataclass(frozen=True)
class Camera:
    """The programs' globals and per-image constants, float32."""

    eye: np.ndarray  # (3,)
    camN: np.ndarray
    camU: np.ndarray
    camV: np.ndarray
    dist: np.float32  # |camEye|
    uv_max: np.float32
    near: np.float32  # camNear
    far: np.float32  # camFar
    step: np.float32  # rayStep

    def samples_per_ray(self) -> int:
        return len(ray_distances(self.near, self.far, self.step))


def _normalize(v: np.ndarray) -> np.ndarray:
    n2 = F32(v[0] * v[0] + v[1] * v[1]) + v[2] * v[2]
    return np.zeros(3, F32) if n2 == 0 else (v / np.sqrt(n2)).astype(F32)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]], F32)


def ray_distances(near: np.float32, far: np.float32, step: np.float32) -> np.ndarray:
    """rayN at each update that samples (rayN <= camFar), as dcc computes it."""
    out, acc = [], float(F32(near - step))  # the initial rayN, float32, then a double accumulator
    while True:
        acc += float(step)
        r = F32(acc)
        if r > far:
            return np.asarray(out, dtype=F32)
        out.append(r)


def camera(inp: RenderInputs) -> Camera:
    """Evaluates the programs' global definitions in float32."""
    eye = np.asarray(inp.camEye, dtype=F32)
    camN = _normalize(-eye)
    camU = _normalize(_cross(camN, np.array([0, 0, 1], F32)))
    camV = _cross(camN, camU)
    dist = np.sqrt(F32(eye[0] * eye[0] + eye[1] * eye[1]) + eye[2] * eye[2])
    half = F32(inp.camDepth) / F32(2)
    near, far = F32(dist - half), F32(dist + half)
    uv_max = F32(F32(math.tan(F32(F32(inp.camFOV) * F32(math.pi)) / F32(360)))) * dist
    return Camera(eye, camN, camU, camV, dist, F32(uv_max), near, far, F32(inp.rayStep))


def read_rgba(path: str | Path) -> np.ndarray:
    """dcc's rgba output as (imgRes, imgRes, 4) [vi, ui, c]."""
    data, _ = nrrd.read(str(path), index_order="C")
    return np.asarray(data, dtype=F32)


def write_rgba(img: np.ndarray, path: str | Path) -> None:
    """An image in dcc's output layout (so `python3 -m dcc.data png` reads it)."""
    nrrd.write(str(path), np.ascontiguousarray(img, dtype=F32),
               {"kinds": ["space", "space", "4-vector"]}, index_order="C")


def compare(img: np.ndarray, ref: np.ndarray) -> dict[str, float]:
    """Max and mean |difference| over rgba, and how many pixels differ by > 1e-3."""
    d = np.abs(img.astype(np.float64) - ref.astype(np.float64))
    return {"max": float(d.max()), "mean": float(d.mean()), "over_1e-3": int((d.max(axis=-1) > 1e-3).sum()),
            "nan": int(np.isnan(img).sum())}
