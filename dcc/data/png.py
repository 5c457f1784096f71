"""NRRD images to 8-bit PNG with numpy, zlib and struct only (no Pillow).

Arrays follow NRRD axis order: a colour image read with pynrrd is indexed
[channel, x, y] (x = ui fastest, then y = vi), a gray image [x, y]. PNG row 0 is
y = 0 (for the Fig. 2 renderer, vi = 0 is the top of the view since camV points
down). Values are clipped to [0, 1], NaN becomes 0, then scaled to 0..255.

Fig. 2's rgba is un-premultiplied colour plus alpha, so compositing over a
background b is rgb * a + b * (1 - a).
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Sequence
from pathlib import Path

import nrrd
import numpy as np


def _chunk(kind: bytes, payload: bytes) -> bytes:
    """One PNG chunk: length, type, data, CRC of type + data."""
    crc = zlib.crc32(kind + payload) & 0xFFFFFFFF
    return struct.pack(">I", len(payload)) + kind + payload + struct.pack(">I", crc)


def encode_png(pixels: np.ndarray) -> bytes:
    """PNG bytes of uint8 pixels shaped (rows, cols) gray, (rows, cols, 3) RGB or (.., 4) RGBA."""
    pixels = np.ascontiguousarray(pixels, dtype=np.uint8)
    if pixels.ndim == 2:
        pixels = pixels[:, :, None]
    rows, cols, channels = pixels.shape
    color_type = {1: 0, 2: 4, 3: 2, 4: 6}[channels]
    header = struct.pack(">IIBBBBB", cols, rows, 8, color_type, 0, 0, 0)
    scanlines = np.concatenate([np.zeros((rows, 1), np.uint8), pixels.reshape(rows, -1)], axis=1)
    return b"".join(
        [
            b"\x89PNG\r\n\x1a\n",
            _chunk(b"IHDR", header),
            _chunk(b"IDAT", zlib.compress(scanlines.tobytes(), 6)),
            _chunk(b"IEND", b""),
        ]
    )


def to_uint8(values: np.ndarray) -> np.ndarray:
    """[0, 1] floats to 0..255 (clipped, NaN -> 0, rounded to nearest)."""
    v = np.nan_to_num(np.asarray(values, dtype=np.float64), nan=0.0, posinf=1.0, neginf=0.0)
    return np.round(np.clip(v, 0.0, 1.0) * 255.0).astype(np.uint8)


def composite(rgba: np.ndarray, background: Sequence[float] | None = None) -> np.ndarray:
    """Un-premultiplied rgba (..., 4) over an opaque background colour (default black)."""
    bg = np.zeros(3) if background is None else np.broadcast_to(np.asarray(background, np.float64), (3,))
    rgb, alpha = np.nan_to_num(rgba[..., :3]), np.clip(np.nan_to_num(rgba[..., 3:4]), 0.0, 1.0)
    return rgb * alpha + bg * (1.0 - alpha)


def write_png(path: str | Path, pixels: np.ndarray) -> None:
    """Write uint8 pixels (rows, cols[, channels]) to a PNG file."""
    Path(path).write_bytes(encode_png(pixels))


def rgba_to_png(
    data: np.ndarray,
    out_path: str | Path,
    background: Sequence[float] | None = None,
    keep_alpha: bool = False,
) -> None:
    """Colour array [channel, x, y] (4 channels; 3 = rgb, 1 = gray) to a PNG.

    With keep_alpha (and 4 channels) the PNG is RGBA, un-composited; otherwise the
    image is composited over the background and written as RGB.
    """
    pix = np.moveaxis(np.asarray(data, dtype=np.float64), 0, -1).transpose(1, 0, 2)  # [y, x, c]
    channels = pix.shape[-1]
    if channels == 1:
        pix = np.repeat(pix, 3, axis=-1)
    elif channels not in (3, 4):
        raise ValueError(f"expected 1, 3 or 4 channels on axis 0, got {channels}")
    if channels == 4 and not keep_alpha:
        pix = composite(pix, background)
    write_png(out_path, to_uint8(pix))


def rgba_nrrd_to_png(
    in_path: str | Path,
    out_path: str | Path,
    background: Sequence[float] | None = None,
    keep_alpha: bool = False,
) -> None:
    """A renderer's rgba output NRRD (axis 0 = 4 channels, then ui, vi) to a PNG."""
    data, _ = nrrd.read(str(in_path), index_order="F")
    if data.ndim != 3:
        raise ValueError(f"{in_path}: expected a 3-axis colour image, got {data.ndim} axes")
    rgba_to_png(data, out_path, background, keep_alpha)


def gray_to_png(
    data: np.ndarray,
    out_path: str | Path,
    lo: float | None = None,
    hi: float | None = None,
) -> None:
    """Gray image [x, y] to an 8-bit gray PNG, mapping [lo, hi] (default min..max) to 0..255."""
    img = np.asarray(data, dtype=np.float64)
    if img.ndim != 2:
        raise ValueError(f"expected a 2-D gray image, got shape {img.shape}")
    finite = img[np.isfinite(img)]
    lo = float(finite.min()) if lo is None and finite.size else (0.0 if lo is None else lo)
    hi = float(finite.max()) if hi is None and finite.size else (1.0 if hi is None else hi)
    scaled = (img - lo) / (hi - lo) if hi > lo else np.zeros_like(img)
    write_png(out_path, to_uint8(scaled.T))


def nrrd_to_png(
    in_path: str | Path,
    out_path: str | Path,
    background: Sequence[float] | None = None,
    keep_alpha: bool = False,
) -> None:
    """Any 2-D gray or [channel, x, y] colour NRRD to a PNG (gray is min..max scaled)."""
    data, _ = nrrd.read(str(in_path), index_order="F")
    if data.ndim == 2:
        gray_to_png(data, out_path)
    elif data.ndim == 3:
        rgba_to_png(data, out_path, background, keep_alpha)
    else:
        raise ValueError(f"{in_path}: expected a 2-D image, got {data.ndim} axes")
