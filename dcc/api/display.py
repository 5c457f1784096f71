"""How outputs show themselves in Jupyter: images as pictures, point sets as plots.

An OutputArray is a numpy array (a view of the copied output) that remembers
what it is: a grid output with two grid axes and 1, 3 or 4 components is a
picture (rgba is composited over black, as `python3 -m dcc.data png` does;
one component is gray, scaled min..max); a collection output of 2- or 3-D
points is drawn as shaded discs (dcc.data.points.render_points).  Anything
else, including arrays sliced out of one, shows as numbers.
"""

from __future__ import annotations

import numpy as np


class OutputArray(np.ndarray):
    """A numpy array of an output, with `_repr_png_` for pictures and point sets."""

    output: str = ""
    layout: str = "grid"      # 'grid' or 'collection'
    comp_rank: int = 0        # rank of the output's type (0 for scalars)
    grid_rank: int = 0        # number of grid axes

    @classmethod
    def wrap(cls, arr: np.ndarray, name: str, layout: str, comp_rank: int, grid_rank: int) -> OutputArray:
        out = arr.view(cls)
        out.output, out.layout, out.comp_rank, out.grid_rank = name, layout, comp_rank, grid_rank
        return out

    def __array_finalize__(self, obj) -> None:
        if obj is None:
            return
        for k in ("output", "layout", "comp_rank", "grid_rank"):
            setattr(self, k, getattr(obj, k, getattr(OutputArray, k)))

    def _picture(self) -> np.ndarray | None:
        """uint8 pixels (rows, cols[, 3]) when this is an image-like grid output."""
        from dcc.data import png
        a = np.asarray(self, dtype=np.float64)
        if self.layout != "grid" or self.grid_rank != 2 or a.ndim != 2 + self.comp_rank or self.comp_rank > 1:
            return None
        if a.ndim == 2:
            finite = a[np.isfinite(a)]
            lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
            return png.to_uint8((a - lo) / (hi - lo) if hi > lo else np.zeros_like(a))
        channels = a.shape[-1]
        if channels == 4:
            return png.to_uint8(png.composite(a))
        if channels == 3:
            return png.to_uint8(a)
        if channels == 1:
            return self._gray(a[..., 0])
        return None

    @staticmethod
    def _gray(a: np.ndarray) -> np.ndarray:
        from dcc.data import png
        finite = a[np.isfinite(a)]
        lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
        return png.to_uint8((a - lo) / (hi - lo) if hi > lo else np.zeros_like(a))

    def _points(self) -> np.ndarray | None:
        from dcc.data import points
        a = np.asarray(self, dtype=np.float64)
        if self.layout != "collection" or a.ndim != 2 or a.shape[1] not in (2, 3):
            return None
        pts = a[np.all(np.isfinite(a), axis=1)]
        if a.shape[1] == 2:
            pts = np.concatenate([pts, np.zeros((len(pts), 1))], axis=1)
        pixels, _ = points.render_points(pts, size=(320, 320), planar=a.shape[1] == 2)
        return pixels

    def _repr_png_(self) -> bytes | None:
        from dcc.data import png
        pixels = self._picture()
        if pixels is None:
            pixels = self._points()
        return None if pixels is None else png.encode_png(pixels)
