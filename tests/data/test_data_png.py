"""PNG output: decode with zlib in the test and compare pixels (row 0 = vi = 0)."""

import struct
import zlib
from pathlib import Path

import nrrd
import numpy as np
import pytest

from dcc.data.png import encode_png, gray_to_png, nrrd_to_png, rgba_nrrd_to_png

COLOR_CHANNELS = {0: 1, 2: 3, 4: 2, 6: 4}


def decode_png(blob: bytes) -> np.ndarray:
    """Minimal decoder for our own output (8-bit, no interlace, filter type 0)."""
    assert blob[:8] == b"\x89PNG\r\n\x1a\n"
    pos, idat, kinds = 8, b"", []
    while pos < len(blob):
        (length,) = struct.unpack(">I", blob[pos : pos + 4])
        kind, body = blob[pos + 4 : pos + 8], blob[pos + 8 : pos + 8 + length]
        (crc,) = struct.unpack(">I", blob[pos + 8 + length : pos + 12 + length])
        assert crc == zlib.crc32(kind + body) & 0xFFFFFFFF
        if kind == b"IHDR":
            width, height, depth, color, comp, filt, lace = struct.unpack(">IIBBBBB", body)
            assert (depth, comp, filt, lace) == (8, 0, 0, 0)
        elif kind == b"IDAT":
            idat += body
        kinds.append(kind)
        pos += 12 + length
    assert kinds[0] == b"IHDR" and kinds[-1] == b"IEND"
    ch = COLOR_CHANNELS[color]
    rows = np.frombuffer(zlib.decompress(idat), np.uint8).reshape(height, 1 + width * ch)
    assert np.all(rows[:, 0] == 0)
    return rows[:, 1:].reshape(height, width, ch)


def _rgba_image() -> np.ndarray:
    """[channel, ui, vi] with distinctive pixels: 3 wide (ui), 2 tall (vi)."""
    rgba = np.zeros((4, 3, 2), np.float32)
    rgba[:, 0, 0] = [1.0, 0.5, 0.0, 1.0]  # ui=0, vi=0: opaque orange
    rgba[:, 2, 0] = [1.0, 1.0, 1.0, 0.5]  # ui=2, vi=0: half-transparent white
    rgba[:, 1, 1] = [0.2, 0.4, 0.6, 0.0]  # ui=1, vi=1: fully transparent
    rgba[:, 0, 1] = [np.nan, 2.0, -1.0, 1.0]  # clipped / NaN
    return rgba


def test_rgba_nrrd_to_png_composites_over_black(tmp_path: Path) -> None:
    nrrd.write(str(tmp_path / "img.nrrd"), _rgba_image(), {"kinds": ["RGBA-color", "space", "space"]})
    rgba_nrrd_to_png(tmp_path / "img.nrrd", tmp_path / "img.png")
    pix = decode_png((tmp_path / "img.png").read_bytes())
    assert pix.shape == (2, 3, 3)  # rows = vi, columns = ui, RGB
    np.testing.assert_array_equal(pix[0, 0], [255, 128, 0])
    np.testing.assert_array_equal(pix[0, 2], [128, 128, 128])
    np.testing.assert_array_equal(pix[1, 1], [0, 0, 0])
    np.testing.assert_array_equal(pix[1, 0], [0, 255, 0])


def test_background_and_alpha_options(tmp_path: Path) -> None:
    nrrd.write(str(tmp_path / "img.nrrd"), _rgba_image())
    rgba_nrrd_to_png(tmp_path / "img.nrrd", tmp_path / "bg.png", background=(0.0, 0.0, 1.0))
    pix = decode_png((tmp_path / "bg.png").read_bytes())
    np.testing.assert_array_equal(pix[1, 1], [0, 0, 255])
    np.testing.assert_array_equal(pix[0, 2], [128, 128, 255])
    rgba_nrrd_to_png(tmp_path / "img.nrrd", tmp_path / "a.png", keep_alpha=True)
    pix = decode_png((tmp_path / "a.png").read_bytes())
    assert pix.shape == (2, 3, 4)
    np.testing.assert_array_equal(pix[0, 2], [255, 255, 255, 128])
    np.testing.assert_array_equal(pix[1, 1], [51, 102, 153, 0])


def test_gray_to_png_scales_min_to_max(tmp_path: Path) -> None:
    img = np.array([[0.0, 1.0], [2.0, 4.0], [4.0, np.nan]])  # [x, y]: 3 wide, 2 tall
    gray_to_png(img, tmp_path / "g.png")
    pix = decode_png((tmp_path / "g.png").read_bytes())[..., 0]
    np.testing.assert_array_equal(pix, [[0, 128, 255], [64, 255, 0]])
    gray_to_png(img, tmp_path / "g2.png", lo=0.0, hi=8.0)
    np.testing.assert_array_equal(decode_png((tmp_path / "g2.png").read_bytes())[0, :, 0], [0, 64, 128])


def test_nrrd_to_png_dispatches_on_dimension(tmp_path: Path) -> None:
    nrrd.write(str(tmp_path / "g.nrrd"), np.arange(6, dtype=np.float32).reshape(3, 2, order="F"))
    nrrd_to_png(tmp_path / "g.nrrd", tmp_path / "g.png")
    assert decode_png((tmp_path / "g.png").read_bytes()).shape == (2, 3, 1)
    nrrd.write(str(tmp_path / "bad.nrrd"), np.zeros((5, 2, 2), np.float32))
    with pytest.raises(ValueError, match="channels"):
        nrrd_to_png(tmp_path / "bad.nrrd", tmp_path / "bad.png")


def test_encode_larger_random_image() -> None:
    pix = np.random.default_rng(0).integers(0, 256, size=(37, 53, 4), dtype=np.uint8)
    np.testing.assert_array_equal(decode_png(encode_png(pix)), pix)
