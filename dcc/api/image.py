"""dcc.Image: an image input, from a NRRD file or from a numpy array.

    dcc.Image.load("vol.nrrd")                 # given to the world as the file name:
                                               # loaded by the runtime, as the executable does
    dcc.Image(array, spacing=0.05)             # axis-aligned, origin 0
    dcc.Image(array, origin=(-1, -1, -1), directions=[[h, 0, 0], [0, h, 0], [0, 0, h]])

An array is indexed as pynrrd reads a NRRD with index_order="C": the space
axes slowest first, then the voxel components, so a 3-D scalar volume of
sizes (nx, ny, nz) is array[z, y, x] and a 1-D colormap of 3-vectors is
array[x, c]; with index_order="F" (pynrrd's default) the order is reversed,
components first: array[x, y, z] or array[c, x].  World position = origin + sum_j idx_j * directions[j], where
idx_0 is the fastest axis (x) and directions[j] the world-space step along
axis j (NRRD's "space directions", one row per axis, fastest first).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np


class Image:
    """An image input: data, spacing/orientation, or a NRRD file name."""

    def __init__(self, data, spacing: float | Sequence[float] | None = None,
                 origin: Sequence[float] | None = None, directions=None, dim: int | None = None,
                 index_order: str = "C"):
        if index_order not in ("C", "F"):
            raise ValueError(f"index_order must be 'C' or 'F', got {index_order!r}")
        self.path: str | None = None
        self._data = np.asarray(data) if index_order == "C" else np.asarray(data).T
        if self._data.dtype.kind not in "biuf":
            raise TypeError(f"image data must be numbers, got dtype {self._data.dtype}")
        given = [len(np.atleast_1d(x)) for x in (spacing, origin) if x is not None and np.ndim(x) > 0]
        if directions is not None:
            given.append(np.shape(directions)[0])
        self.dim = dim or (given[0] if given else None)
        self.spacing, self.origin, self.directions = spacing, origin, directions

    @classmethod
    def load(cls, path: str | Path) -> Image:
        """An image file; the world loads it with the runtime's NRRD reader."""
        img = cls.__new__(cls)
        img.path, img._data, img.dim = str(path), None, None
        img.spacing = img.origin = img.directions = None
        if not Path(path).is_file():
            raise FileNotFoundError(f"no image file '{path}'")
        return img

    @property
    def data(self) -> np.ndarray:
        """The samples (read with pynrrd for a file, in C index order)."""
        if self._data is None:
            import nrrd
            self._data, _ = nrrd.read(self.path, index_order="C")
        return self._data

    def frame(self, dim: int) -> tuple[np.ndarray, np.ndarray]:
        """(origin[dim], directions[dim, dim]) in float64, checked."""
        origin = np.zeros(dim) if self.origin is None else np.asarray(self.origin, np.float64).reshape(-1)
        if self.directions is not None:
            dirs = np.asarray(self.directions, np.float64)
        else:
            sp = np.ones(dim) if self.spacing is None else np.broadcast_to(
                np.asarray(self.spacing, np.float64), (dim,))
            dirs = np.diag(sp)
        if origin.shape != (dim,) or dirs.shape != (dim, dim):
            raise ValueError(f"a {dim}-D image needs {dim} origin values and {dim}x{dim} directions, "
                             f"got origin of shape {origin.shape} and directions of shape {dirs.shape}")
        return origin, dirs

    def __repr__(self) -> str:
        if self.path is not None:
            return f"Image.load({self.path!r})"
        return f"Image(shape={self._data.shape}, dtype={self._data.dtype})"
