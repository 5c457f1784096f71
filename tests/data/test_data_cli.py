"""``python -m dcc.data``: files are written; errors are one line with exit status 1."""

import os
import subprocess
import sys
from pathlib import Path

import nrrd
import numpy as np

ROOT = Path(__file__).resolve().parents[2]


def _run(*args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.run(
        [sys.executable, "-m", "dcc.data", *args], capture_output=True, text=True, env=env, cwd=ROOT, check=False
    )


def test_mobius_and_png_commands(tmp_path: Path) -> None:
    vol = tmp_path / "vol.nrrd"
    assert _run("mobius", "-o", str(vol), "--raw").returncode == 0
    data, header = nrrd.read(str(vol))
    assert data.shape == (64, 64, 32) and header["encoding"] == "raw"
    img = tmp_path / "img.nrrd"
    nrrd.write(str(img), np.ones((4, 5, 6), np.float32))
    result = _run("png", str(img), str(tmp_path / "img.png"), "--background", "0", "0", "1")
    assert result.returncode == 0 and (tmp_path / "img.png").read_bytes()[:4] == b"\x89PNG"


def test_analytic_commands(tmp_path: Path) -> None:
    assert _run("sphere", "-o", str(tmp_path / "s.nrrd"), "--size", "12", "--oblique").returncode == 0
    assert _run("torus", "-o", str(tmp_path / "t.nrrd"), "--size", "12").returncode == 0
    data, header = nrrd.read(str(tmp_path / "s.nrrd"))
    assert data.shape == (12, 12, 12) and abs(np.linalg.det(header["space directions"])) > 0
    assert nrrd.read(str(tmp_path / "t.nrrd"))[0].shape == (12, 12, 6)


def test_camera_prints_fig2_flags() -> None:
    out = _run("camera").stdout.split()
    assert out[:4] == ["-camEye", "4", "6", "6"] and "-v0" in out


def _assert_clean_error(result: subprocess.CompletedProcess) -> None:
    assert result.returncode == 1
    assert "Traceback" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1 and result.stderr.startswith("dcc.data: error:")


def test_errors_are_one_line(tmp_path: Path) -> None:
    _assert_clean_error(_run("png", str(tmp_path / "missing.nrrd"), str(tmp_path / "x.png")))
    (tmp_path / "junk.nrrd").write_text("not an nrrd\n")
    _assert_clean_error(_run("png", str(tmp_path / "junk.nrrd"), str(tmp_path / "x.png")))
    _assert_clean_error(_run("bogus"))
    _assert_clean_error(_run("sphere", "-o", str(tmp_path / "s.nrrd"), "--size", "two"))
    _assert_clean_error(_run("mobius"))
    _assert_clean_error(_run("mobius", "-o", str(tmp_path / "no" / "dir" / "v.nrrd")))
    _assert_clean_error(_run())
