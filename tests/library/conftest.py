"""Fixtures of the library tests: small inputs, the executables they are checked
against, libraries built with `dcc --library` and programs loaded with dcc.compile.

Fig. 2 renders the synthetic Möbius volume at 24x24 (the executable's output
file is the oracle, bit for bit); Appendix B samples the radius-0.5 sphere
isosurface of the analytic distance volume from 120 seeds, in double as in
tests/e2e/test_particles.py.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from dcc.data import points, synth
from tests.e2e.conftest import ROOT, Compiled, dcc

PAPER = ROOT / "programs" / "paper"
CAM = synth.MOBIUS_CAMERA
RES = 24


def fig2_args(vol, res: int = RES, eye=CAM.camEye) -> list:
    return ["-camEye", *eye, "-camDepth", CAM.camDepth, "-camFOV", CAM.camFOV, "-imgRes", res,
            "-rayStep", CAM.rayStep, "-thick", CAM.thick, "-v0", CAM.v0, "-vol", vol]


def fig2_inputs(res: int = RES, eye=CAM.camEye) -> dict:
    return {"camEye": eye, "camDepth": CAM.camDepth, "camFOV": CAM.camFOV, "imgRes": res,
            "rayStep": CAM.rayStep, "thick": CAM.thick, "v0": CAM.v0}


APPB_ISO = 0.5
APPB_ARGS = ["-isoval", APPB_ISO, "-fStrTh", 0.01, "-tipd", 0.1, "-fsEps", 0.05]


@pytest.fixture(scope="session")
def data(tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("libdata")
    synth.write_nrrd(synth.mobius(), d / "mobius.nrrd")
    sphere = synth.sphere()
    synth.write_nrrd(sphere, d / "sphere.nrrd")
    points.write_seeds(d / "sphere.nrrd", d / "seeds.nrrd", 120, seed=1, double=True)
    return {"dir": d, "mobius": d / "mobius.nrrd", "sphere": d / "sphere.nrrd", "seeds": d / "seeds.nrrd"}


def _exe(tmp_path_factory, name: str, *flags: str) -> Compiled:
    d = tmp_path_factory.mktemp(f"exe-{name}")
    r = dcc(PAPER / f"{name}.diderot", "-o", d / name, *flags)
    assert r.returncode == 0, r.stderr
    return Compiled(d / name, d)


@pytest.fixture(scope="session")
def fig2_exe(tmp_path_factory) -> Compiled:
    return _exe(tmp_path_factory, "fig2")


@pytest.fixture(scope="session")
def appB_exe(tmp_path_factory) -> Compiled:
    return _exe(tmp_path_factory, "appB", "--double")


def build_library(tmp_path_factory, name: str, *flags: str) -> Path:
    d = tmp_path_factory.mktemp(f"lib-{name}")
    r = dcc("--library", PAPER / f"{name}.diderot", "-o", d / name, *flags)
    assert r.returncode == 0, r.stderr
    return d


def build_app(libdir: Path, name: str) -> Path:
    """Compile tests/library/apps/<name>_app.c against the header, link it with the library."""
    exe = libdir / f"{name}_app"
    src = Path(__file__).parent / "apps" / f"{name}_app.c"
    r = subprocess.run(["cc", "-std=c11", "-Wall", "-Wextra", "-Werror", "-I", str(libdir), str(src),
                        "-L", str(libdir), f"-l{name}", f"-Wl,-rpath,{libdir}", "-o", str(exe)],
                       capture_output=True, text=True, check=False)
    assert r.returncode == 0, r.stderr
    return exe


def run(*cmd, cwd=None) -> subprocess.CompletedProcess:
    r = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, timeout=300, check=False, cwd=cwd)
    assert r.returncode == 0, r.stderr
    return r


@pytest.fixture(scope="session")
def fig2_prog():
    import dcc as api
    return api.compile(PAPER / "fig2.diderot")


@pytest.fixture(scope="session")
def appB_prog():
    import dcc as api
    return api.compile(PAPER / "appB.diderot", double=True)
