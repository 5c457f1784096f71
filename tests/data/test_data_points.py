"""``python -m dcc.data seeds`` and ``points``: random initial particle positions inside
a volume's domain, and position lists as PLY point clouds or PNG pictures.

Oracles are independent of dcc/data/points.py: index positions come from inverting
the world map the test itself built (A = directions^T, origin), uniformity from a
per-axis Kolmogorov-Smirnov bound and a chi-square bound on a fixed seed, PLY values
from parsing the text back, and pictures from decoding the PNG (test_data_png's
decoder) and the pinhole formula r_px = (H / 2) / tan(fov / 2) * r / depth.
"""

import os
import subprocess
import sys
import time
from pathlib import Path

import nrrd
import numpy as np
import pytest

from dcc.data import points, synth
from dcc.data.__main__ import main
from tests.data.test_data_png import decode_png

ROOT = Path(__file__).resolve().parents[2]
MARGIN = 2.0


def _cli(capsys: pytest.CaptureFixture, *args: str) -> tuple[int, str]:
    """Run the command line in-process: (exit status, stderr)."""
    try:
        rc = main([str(a) for a in args])
    except SystemExit as exc:  # argparse errors
        rc = exc.code
    return rc, capsys.readouterr().err


def _assert_one_line_error(rc: int, err: str) -> None:
    assert rc == 1 and len(err.strip().splitlines()) == 1 and err.startswith("dcc.data: error:"), err


def _write_nrrd(path: Path, data: np.ndarray, header: dict) -> Path:
    nrrd.write(str(path), np.asfortranarray(data), header, index_order="F")
    return path


def _index_positions(pts: np.ndarray, A: np.ndarray, origin: np.ndarray) -> np.ndarray:
    """Index-space positions of world points: solve A idx = x - o."""
    return np.linalg.solve(A, (np.asarray(pts, np.float64) - origin).T).T


# ------------------------------------------------------------ volumes with known frames


def _oblique_volume(tmp_path: Path) -> tuple[Path, np.ndarray, np.ndarray, np.ndarray]:
    """synth's --oblique sphere (rotated, anisotropic): path, sizes, A, origin."""
    h = 0.05
    vol = synth.sphere((14, 12, 10), (h, 1.2 * h, 0.9 * h), synth.OBLIQUE_ROTATION, center=(0.3, -0.2, 0.1))
    path = tmp_path / "oblique.nrrd"
    synth.write_nrrd(vol, path)
    R = synth.OBLIQUE_ROTATION
    A = R @ np.diag([h, 1.2 * h, 0.9 * h])  # built here, not read from the file
    origin = np.array([0.3, -0.2, 0.1]) - A @ ((np.array([14, 12, 10]) - 1) / 2)
    return path, np.array([14, 12, 10]), A, origin


def _volumes(tmp_path: Path) -> dict[str, tuple[Path, np.ndarray, np.ndarray, np.ndarray]]:
    """Volumes covering the runtime's world-frame rules, with their frames built by hand."""
    cases = {"oblique": _oblique_volume(tmp_path)}
    box = synth.sphere((9, 10, 11), 0.1)
    synth.write_nrrd(box, tmp_path / "aligned.nrrd", "raw")
    cases["aligned"] = (tmp_path / "aligned.nrrd", np.array([9, 10, 11]), np.eye(3) * 0.1, box.origin)
    vec = synth.Volume(np.zeros((10, 9, 11, 3), np.float32), box.directions * 2, np.array([1.0, 2.0, 3.0]))
    synth.write_nrrd(vec, tmp_path / "vector.nrrd")  # 3-vector axis 0, then three space axes
    cases["vector"] = (tmp_path / "vector.nrrd", np.array([10, 9, 11]), np.eye(3) * 0.2, np.array([1.0, 2.0, 3.0]))
    data = np.zeros((9, 10, 11), np.float32)
    _write_nrrd(tmp_path / "spacings.nrrd", data, {"spacings": [0.5, 2.0, float("nan")]})
    cases["spacings"] = (tmp_path / "spacings.nrrd", np.array([9, 10, 11]), np.diag([0.5, 2.0, 1.0]), np.zeros(3))
    _write_nrrd(tmp_path / "bare.nrrd", data, {})
    cases["bare"] = (tmp_path / "bare.nrrd", np.array([9, 10, 11]), np.eye(3), np.zeros(3))
    mins, maxs = [-1.0, 0.0, 2.0], [1.0, 4.0, 2.9]
    _write_nrrd(tmp_path / "minmax.nrrd", data,
                {"axis mins": mins, "axis maxs": maxs, "centerings": ["node", "cell", "???"]})  # fmt: skip
    steps = np.array([2.0 / 8, 4.0 / 10, 0.9 / 11])  # node: (max-min)/(N-1); cell/unknown: (max-min)/N
    origin = np.array([-1.0, 0.0 + 4.0 / 20, 2.0 + 0.9 / 22])
    cases["minmax"] = (tmp_path / "minmax.nrrd", np.array([9, 10, 11]), np.diag(steps), origin)
    return cases


# ------------------------------------------------------------------------ seeds


def test_seeds_file_layout_and_dtype(tmp_path: Path) -> None:
    vol, *_ = _oblique_volume(tmp_path)
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    out = tmp_path / "ipos.nrrd"
    result = subprocess.run([sys.executable, "-m", "dcc.data", "seeds", str(vol), "-n", "300", "-o", str(out)],
                            capture_output=True, text=True, env=env, cwd=ROOT, check=False)  # fmt: skip
    assert result.returncode == 0 and result.stderr == ""
    data, header = nrrd.read(str(out), index_order="F")
    assert data.shape == (3, 300) and data.dtype == np.float32
    assert list(header["sizes"]) == [3, 300] and header["kinds"] == ["3-vector", "list"]
    assert header["type"] == "float" and header["encoding"] == "gzip" and header["dimension"] == 2
    assert b"sizes: 3 300\n" in out.read_bytes() and b"kinds: 3-vector list\n" in out.read_bytes()


def test_seeds_double_and_raw(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    vol, *_ = _oblique_volume(tmp_path)
    out = tmp_path / "ipos.nrrd"
    assert _cli(capsys, "seeds", vol, "-n", 5, "-o", out, "--double", "--raw") == (0, "")
    data, header = nrrd.read(str(out), index_order="F")
    assert data.shape == (3, 5) and data.dtype == np.float64
    assert header["type"] == "double" and header["encoding"] == "raw"
    assert _cli(capsys, "seeds", vol, "-n", 1, "-o", out)[0] == 0
    assert nrrd.read(str(out), index_order="F")[0].shape == (3, 1)


def test_seeds_deterministic_per_seed(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    vol, *_ = _oblique_volume(tmp_path)

    def seeds(name: str, *extra: str) -> np.ndarray:
        assert _cli(capsys, "seeds", vol, "-n", 200, "-o", tmp_path / name, *extra)[0] == 0
        return nrrd.read(str(tmp_path / name), index_order="F")[0]

    default, zero = seeds("a.nrrd"), seeds("b.nrrd", "--seed", "0")
    np.testing.assert_array_equal(default, zero)  # the default seed is 0
    np.testing.assert_array_equal(seeds("c.nrrd", "--seed", "7"), seeds("d.nrrd", "--seed", "7"))
    other = seeds("e.nrrd", "--seed", "8")
    assert not np.any(np.all(other == seeds("c.nrrd", "--seed", "7"), axis=0))  # no point in common
    assert not np.any(np.all(default == other, axis=0))


@pytest.mark.parametrize("margin", [2.0, 0.0, 3.5])
def test_seeds_inside_the_index_box(tmp_path: Path, capsys: pytest.CaptureFixture, margin: float) -> None:
    for name, (vol, sizes, A, origin) in _volumes(tmp_path).items():
        out = tmp_path / f"{name}.seeds.nrrd"
        assert _cli(capsys, "seeds", vol, "-n", 2000, "-o", out, "--margin", margin, "--seed", 3)[0] == 0, name
        pts = nrrd.read(str(out), index_order="F")[0].T
        idx = _index_positions(pts, A, origin)
        lo, hi = margin, sizes - 1 - margin
        assert np.all(idx >= lo - 1e-9) and np.all(idx <= hi + 1e-9), name
        width = hi - lo  # and the whole box is used, not a smaller one
        assert np.all(idx.min(axis=0) < lo + 0.01 * width) and np.all(idx.max(axis=0) > hi - 0.01 * width), name
        if margin == 2.0:  # Diderot's inside(x, F) for a support-2 kernel: 1 < idx < size - 2
            assert np.all(idx > 1) and np.all(idx < sizes - 2), name


def test_seeds_are_uniform(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    vol, sizes, A, origin = _oblique_volume(tmp_path)
    n = 8000
    out = tmp_path / "ipos.nrrd"
    assert _cli(capsys, "seeds", vol, "-n", n, "-o", out, "--seed", 11, "--double")[0] == 0
    u = (_index_positions(nrrd.read(str(out), index_order="F")[0].T, A, origin) - MARGIN) / (sizes - 1 - 2 * MARGIN)
    for axis in range(3):  # Kolmogorov-Smirnov against U(0, 1); 1.63 / sqrt(n) is the 1% critical value
        s = np.sort(u[:, axis])
        ks = max(np.max(np.arange(1, n + 1) / n - s), np.max(s - np.arange(n) / n))
        assert ks < 1.63 / np.sqrt(n), (axis, ks)
    counts = np.histogramdd(u, bins=4, range=[(0, 1)] * 3)[0]  # 64 cells, 125 expected in each
    chi2 = np.sum((counts - n / 64) ** 2 / (n / 64))
    assert chi2 < 103.4, chi2  # chi-square, 63 degrees of freedom, 0.1% critical value
    # in world space: any plane through the box's centre halves the (centrally symmetric) box
    x = nrrd.read(str(out), index_order="F")[0].T
    centre = A @ ((sizes - 1) / 2) + origin
    for normal in ([1.0, 0.0, 0.0], [0.3, -1.0, 0.5], [0.0, 0.2, 1.0]):
        above = np.count_nonzero((x - centre) @ np.array(normal) > 0)
        assert abs(above - n / 2) < 3.3 * np.sqrt(n / 4), (normal, above)  # 0.1% two-sided


def test_seeds_float32_stay_inside(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    """Rounding to float32 must not push a seed across the box's faces: a far-off origin."""
    vol = synth.Volume(np.zeros((6, 6, 6), np.float32), np.eye(3) * 1e-3, np.array([1000.0, -500.0, 250.0]))
    synth.write_nrrd(vol, tmp_path / "far.nrrd")
    assert _cli(capsys, "seeds", tmp_path / "far.nrrd", "-n", 3000, "-o", tmp_path / "s.nrrd", "--margin", 0)[0] == 0
    idx = _index_positions(nrrd.read(str(tmp_path / "s.nrrd"), index_order="F")[0].T, np.eye(3) * 1e-3, vol.origin)
    assert np.all(idx >= -1e-9) and np.all(idx <= 5 + 1e-9)


def test_seeds_errors_are_one_line(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    vol, *_ = _oblique_volume(tmp_path)
    out = tmp_path / "s.nrrd"
    _assert_one_line_error(*_cli(capsys, "seeds", tmp_path / "missing.nrrd", "-n", 5, "-o", out))
    (tmp_path / "junk.nrrd").write_text("not an nrrd\n")
    _assert_one_line_error(*_cli(capsys, "seeds", tmp_path / "junk.nrrd", "-n", 5, "-o", out))
    flat = _write_nrrd(tmp_path / "flat.nrrd", np.zeros((6, 7), np.float32), {})
    rc, err = _cli(capsys, "seeds", flat, "-n", 5, "-o", out)
    _assert_one_line_error(rc, err)
    assert "3-D" in err
    four = _write_nrrd(tmp_path / "four.nrrd", np.zeros((3, 6, 6, 6), np.float32), {})  # no kind on axis 0
    _assert_one_line_error(*_cli(capsys, "seeds", four, "-n", 5, "-o", out))
    for n in ("0", "-3", "many"):
        _assert_one_line_error(*_cli(capsys, "seeds", vol, "-n", n, "-o", out))
    rc, err = _cli(capsys, "seeds", vol, "-n", 5, "-o", out, "--margin", 4.5)  # smallest axis: 10 samples
    _assert_one_line_error(rc, err)
    assert "margin" in err
    assert _cli(capsys, "seeds", vol, "-n", 5, "-o", out, "--margin", 4.4)[0] == 0
    _assert_one_line_error(*_cli(capsys, "seeds", vol, "-n", 5, "-o", out, "--margin", -1))
    _assert_one_line_error(*_cli(capsys, "seeds", vol, "-n", 5))
    _assert_one_line_error(*_cli(capsys, "seeds", vol, "-n", 5, "-o", tmp_path / "no" / "dir" / "s.nrrd"))


# -------------------------------------------------------------------------- PLY


def _parse_ply(path: Path) -> tuple[list[str], list[list[str]]]:
    lines = path.read_text(encoding="ascii").splitlines()
    end = lines.index("end_header")
    return lines[: end + 1], [line.split() for line in lines[end + 1 :]]


def _positions(path: Path, pts: np.ndarray) -> Path:
    """Write points (N, k) as a sizes `k N` NRRD, as a Diderot program would."""
    kind = {2: "2-vector", 3: "3-vector"}[pts.shape[1]]
    return _write_nrrd(path, np.asarray(pts).T, {"kinds": [kind, "list"], "encoding": "raw"})


AWKWARD = [[0.1, -1e-8, 1.0 / 3.0], [3.4028235e38, -2.5e-42, 0.0], [-0.0, 123456.789, 7.0]]


def test_ply_float32_values_exact(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    pts = np.array(AWKWARD, np.float32)
    src = _positions(tmp_path / "pos.nrrd", pts)
    assert _cli(capsys, "points", src, "-o", tmp_path / "pos.ply") == (0, "")
    header, rows = _parse_ply(tmp_path / "pos.ply")
    assert header[:2] == ["ply", "format ascii 1.0"] and header[-1] == "end_header"
    body = [h for h in header if not h.startswith("comment")]
    assert body == ["ply", "format ascii 1.0", "element vertex 3",
                    "property float x", "property float y", "property float z", "end_header"]  # fmt: skip
    back = np.array([[np.float32(v) for v in row] for row in rows])
    assert back.dtype == np.float32 and back.shape == (3, 3)
    np.testing.assert_array_equal(back, pts)
    assert np.signbit(back[2, 0])  # -0.0 kept


def test_ply_float64_and_vec2(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    pts = np.array(AWKWARD, np.float64)
    pts[1, 0] = 1.7976931348623157e308
    assert _cli(capsys, "points", _positions(tmp_path / "d.nrrd", pts), "-o", tmp_path / "d.ply")[0] == 0
    header, rows = _parse_ply(tmp_path / "d.ply")
    assert [h for h in header if h.startswith("property")] == [f"property double {c}" for c in "xyz"]
    np.testing.assert_array_equal(np.array([[float(v) for v in row] for row in rows]), pts)
    flat = np.array([[0.25, -1.5], [2.0, 3.0]], np.float32)
    assert _cli(capsys, "points", _positions(tmp_path / "v2.nrrd", flat), "-o", tmp_path / "v2.PLY")[0] == 0
    header, rows = _parse_ply(tmp_path / "v2.PLY")
    assert "element vertex 2" in header
    np.testing.assert_array_equal(np.array(rows, dtype=np.float32), np.c_[flat, np.zeros(2, np.float32)])


def test_ply_of_seeds_round_trips(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    vol, *_ = _oblique_volume(tmp_path)
    assert _cli(capsys, "seeds", vol, "-n", 500, "-o", tmp_path / "ipos.nrrd")[0] == 0
    assert _cli(capsys, "points", tmp_path / "ipos.nrrd", "-o", tmp_path / "ipos.ply")[0] == 0
    header, rows = _parse_ply(tmp_path / "ipos.ply")
    assert "element vertex 500" in header and len(rows) == 500
    expected = nrrd.read(str(tmp_path / "ipos.nrrd"), index_order="F")[0].T  # file order kept
    np.testing.assert_array_equal(np.array(rows, dtype=np.float32), expected)


def test_empty_input(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    empty = tmp_path / "empty.nrrd"
    empty.write_bytes(b"NRRD0004\ntype: float\ndimension: 2\nsizes: 3 0\nkinds: 3-vector list\n"
                      b"endian: little\nencoding: raw\n\n")  # fmt: skip
    rc, err = _cli(capsys, "points", empty, "-o", tmp_path / "e.ply")
    assert rc == 0 and "no points" in err and err.startswith("dcc.data: note:")
    header, rows = _parse_ply(tmp_path / "e.ply")
    assert "element vertex 0" in header and rows == []
    rc, err = _cli(capsys, "points", empty, "-o", tmp_path / "e.png", "--size", 40, 30)
    assert rc == 0 and "no points" in err
    img = decode_png((tmp_path / "e.png").read_bytes())
    assert img.shape == (30, 40, 3) and np.all(img == 255)


def test_points_errors_are_one_line(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    src = _positions(tmp_path / "p.nrrd", np.array(AWKWARD[:1], np.float32))
    _assert_one_line_error(*_cli(capsys, "points", src, "-o", tmp_path / "p.jpg"))
    _assert_one_line_error(*_cli(capsys, "points", tmp_path / "missing.nrrd", "-o", tmp_path / "p.png"))
    vol = _write_nrrd(tmp_path / "vol.nrrd", np.zeros((5, 6, 7), np.float32), {})
    rc, err = _cli(capsys, "points", vol, "-o", tmp_path / "p.png")
    _assert_one_line_error(rc, err)
    assert "3 N" in err
    _assert_one_line_error(*_cli(capsys, "points", src, "-o", tmp_path / "p.png", "--eye", 1, 1, 1, "--at", 1, 1, 1))
    _assert_one_line_error(*_cli(capsys, "points", src, "-o", tmp_path / "p.png", "--size", 0, 10))
    _assert_one_line_error(*_cli(capsys, "points", src, "-o", tmp_path / "p.png", "--radius", 0))
    _assert_one_line_error(*_cli(capsys, "points", src, "-o", tmp_path / "p.png", "--fov", 180))
    _assert_one_line_error(*_cli(capsys, "points", src, "-o", tmp_path / "p.png", "--eye", 0, 0, 5,
                                 "--at", 0, 0, 0, "--up", 0, 0, 1))  # fmt: skip


# -------------------------------------------------------------------------- PNG


def _picture(tmp_path: Path, capsys: pytest.CaptureFixture, pts, *args) -> tuple[np.ndarray, str]:
    src = _positions(tmp_path / "pic.nrrd", np.atleast_2d(np.asarray(pts, np.float64)))
    rc, err = _cli(capsys, "points", src, "-o", tmp_path / "pic.png", *args)
    assert rc == 0, err
    return decode_png((tmp_path / "pic.png").read_bytes()), err


def test_single_point_is_a_dark_disc_at_the_centre(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    W, H, fov, r, dist = 64, 48, 30.0, 0.5, 5.0
    img, err = _picture(tmp_path, capsys, [1.0, 2.0, 3.0], "--size", W, H, "--fov", fov, "--radius", r,
                        "--at", 1, 2, 3, "--eye", 1 + dist, 2, 3)  # fmt: skip
    assert err == "" and img.shape == (H, W, 3)
    gray = img.astype(float).mean(axis=2)
    assert gray[H // 2 - 1 : H // 2 + 1, W // 2 - 1 : W // 2 + 1].max() < 128  # dark centre
    rp = (H / 2) / np.tan(np.radians(fov) / 2) * r / dist  # expected disc radius in pixels (~9)
    rows, cols = np.nonzero(gray < 255)
    cy, cx = rows.mean() + 0.5, cols.mean() + 0.5
    assert abs(cx - W / 2) < 0.5 and abs(cy - H / 2) < 0.5
    assert abs(rows.size - np.pi * rp**2) < 0.1 * np.pi * rp**2
    dist_px = np.hypot(cols + 0.5 - W / 2, rows + 0.5 - H / 2)
    assert dist_px.max() < rp + 1e-9 and gray[0, 0] == 255


def test_depth_fades_and_z_buffer(capsys: pytest.CaptureFixture) -> None:
    cam = dict(size=(80, 60), eye=(10.0, 0.0, 0.0), at=(0.0, 0.0, 0.0), fov=30.0, radius=0.5)
    near, far = [2.0, 0.0, 0.0], [-2.0, 0.0, 0.0]  # on the view axis: the near one hides the far one
    alone, drawn = points.render_points(np.array([near]), **cam)
    assert drawn == 1
    both, _ = points.render_points(np.array([near, far]), **cam)
    np.testing.assert_array_equal(both, alone)
    np.testing.assert_array_equal(points.render_points(np.array([far, near]), **cam)[0], alone)
    # right = +y for this view: near point left of centre at depth 7, far one right at depth 13
    img, drawn = points.render_points(np.array([[3.0, -0.8, 0.0], [-3.0, 0.8, 0.0]]), **cam)
    assert drawn == 2
    f = 30 / np.tan(np.radians(15))
    near_px = img[30, int(40 - f * 0.8 / 7)].astype(float).mean()
    far_px = img[30, int(40 + f * 0.8 / 13)].astype(float).mean()
    assert near_px < 128 and far_px > near_px + 40  # farther discs are paler


def test_hidden_points_do_not_crash(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    eye = ["--eye", 0, 0, 0, "--at", 1, 0, 0, "--radius", 0.1, "--size", 50, 40]
    unseen = [[-1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [1.0, 1e6, 0.0], [1.0, 0.0, -50.0], [0.05, 0.0, 0.0]]
    img, err = _picture(tmp_path, capsys, unseen, *eye)  # behind, at the eye, off-screen, too near
    assert np.all(img == 255) and "no point is in view" in err
    img, err = _picture(tmp_path, capsys, unseen + [[2.0, 0.0, 0.0], [0.3, 0.0, 0.05]], *eye)
    assert err == "" and np.any(img < 255)  # a visible one and one filling much of the view
    assert np.mean(img < 255) > 0.3


def test_default_camera_frames_a_cloud(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    rng = np.random.default_rng(5)
    t, p = rng.random((2, 3000)) * 2 * np.pi
    torus = np.stack([(0.7 + 0.25 * np.cos(p)) * np.cos(t), (0.7 + 0.25 * np.cos(p)) * np.sin(t), 0.25 * np.sin(p)], 1)
    start = time.perf_counter()
    img, drawn = points.render_points(torus + [5.0, -3.0, 1.0])
    assert time.perf_counter() - start < 2.0  # typically ~0.05 s
    assert img.shape == (512, 512, 3) and drawn == 3000
    ink = img.astype(float).mean(axis=2) < 250
    assert not ink[[0, -1]].any() and not ink[:, [0, -1]].any()  # framed: nothing touches the border
    assert 0.15 < ink.mean() < 0.8
    # the default radius is half the median nearest-neighbour distance (brute force here)
    sub = torus[:400]
    d = np.linalg.norm(sub[:, None] - sub[None], axis=-1)
    np.fill_diagonal(d, np.inf)
    assert points.median_nn_distance(sub) == pytest.approx(np.median(d.min(axis=1)), rel=1e-12)
    default, _ = points.render_points(sub, size=(96, 96))
    explicit, _ = points.render_points(sub, size=(96, 96), radius=0.5 * np.median(d.min(axis=1)))
    assert np.mean(default != explicit) < 1e-3  # equal up to rounding at disc edges


def test_vec2_points_are_drawn_in_the_plane(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    flat = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])  # centroid (1/3, 1/3) at the image centre
    img, err = _picture(tmp_path, capsys, flat, "--size", 60, 60, "--radius", 0.08)
    assert err == ""
    ink = img.astype(float).mean(axis=2) < 200
    # seen from +z with +y up: (0, 0) lower left, (1, 0) lower right, (0, 1) upper left
    quadrants = {"o": ink[30:, :30], "x": ink[30:, 30:], "y": ink[:30, :30], "none": ink[:30, 30:]}
    assert all(quadrants[q].sum() > 10 for q in "oxy") and not quadrants["none"].any()
    assert np.array_equal(img[:, :, 0] == 255, img[:, :, 2] == 255)  # every disc pixel is coloured
