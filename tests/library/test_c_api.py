"""The C library: a small C application compiled against prog.h and linked with
libprog.so gives the executable's outputs bit for bit (Fig. 2, Appendix B),
with two worlds in one process; bad inputs are reported and the world goes on;
1000 create/run/destroy cycles do not grow the resident memory."""

from __future__ import annotations

import subprocess

import nrrd
import numpy as np
import pytest

from tests.library.conftest import (
    APPB_ARGS,
    APPB_ISO,
    RES,
    build_app,
    build_library,
    fig2_args,
    run,
)


@pytest.fixture(scope="module")
def fig2_app(tmp_path_factory):
    return build_app(build_library(tmp_path_factory, "fig2"), "fig2")


@pytest.fixture(scope="module")
def appB_app(tmp_path_factory):
    return build_app(build_library(tmp_path_factory, "appB", "--double"), "appB")


def test_only_the_api_is_exported(fig2_app):
    syms = subprocess.run(["nm", "-D", "--defined-only", str(fig2_app.parent / "libfig2.so")],
                          capture_output=True, text=True, check=True).stdout.split()
    names = [s for s in syms if s.isidentifier() and not s.isupper() and len(s) > 2]
    assert "fig2_new_world" in names and "fig2_output_get_rgba" in names
    assert not [n for n in names if n.startswith("dcc_")], "runtime symbols must stay hidden"


def test_fig2_app_matches_the_executable(fig2_app, fig2_exe, data):
    d = fig2_app.parent
    out = run(fig2_app, "render", data["mobius"], RES, d / "a.nrrd", d / "b.nrrd", d / "a.raw").stdout
    assert f"strands {RES * RES} {(RES // 2) ** 2}" in out and f"stable {RES * RES} active 0 workers 2" in out
    assert f"axes 3: 4 {RES} {RES}" in out
    fig2_exe.run(*fig2_args(data["mobius"]), "-o", "a.nrrd")
    fig2_exe.run(*fig2_args(data["mobius"], RES // 2, (-6, 4, 5)), "-o", "b.nrrd")
    assert (d / "a.nrrd").read_bytes() == (fig2_exe.workdir / "a.nrrd").read_bytes()
    assert (d / "b.nrrd").read_bytes() == (fig2_exe.workdir / "b.nrrd").read_bytes()
    # the copy into memory holds the file's samples
    img, hdr = nrrd.read(str(d / "a.nrrd"), index_order="C")
    raw = np.fromfile(d / "a.raw", np.float32).reshape(RES, RES, 4)
    assert np.array_equal(raw, img, equal_nan=True)
    assert hdr["kinds"] == ["4-vector", "space", "space"]
    assert np.count_nonzero(img[..., 3] > 0.05) > RES * RES // 20   # the strip is visible
    assert np.all((img[..., 3] >= 0) & (img[..., 3] <= 1))


def test_fig2_app_bad_inputs_and_recovery(fig2_app, data):
    out = run(fig2_app, "errors", data["mobius"]).stdout
    assert "missing: inputs 'camEye', 'camDepth'" in out and "'vol' not set" in out
    assert "bad file: input 'vol'" in out and "no-such-file.nrrd" in out
    assert "bad frame: input 'vol': the image has singular" in out
    assert "recovered: 64 stable" in out


def test_no_leak_over_1000_cycles(fig2_app):
    before, after = map(int, run(fig2_app, "cycles", 1000).stdout.split()[1:])
    assert after - before < 256, (before, after)     # KiB; a leaked world or image would be far more


def test_appB_app_matches_the_executable(appB_app, appB_exe, data):
    d = appB_app.parent
    out = run(appB_app, data["sphere"], data["seeds"], APPB_ISO, d / "run.nrrd", d / "steps.nrrd").stdout
    appB_exe.run("-vol", data["sphere"], "-ipos", data["seeds"], *APPB_ARGS, "-o", "pos.nrrd")
    want = (appB_exe.workdir / "pos.nrrd").read_bytes()
    assert (d / "run.nrrd").read_bytes() == want
    assert (d / "steps.nrrd").read_bytes() == want       # one superstep per call: the same system
    fields = out.split()
    steps, stepped, stable1, stable2 = (int(fields[k]) for k in (1, 2, 4, 5))
    assert steps == stepped > 10 and stable1 == stable2 > 100
    assert "==== Stabilizing" in out                   # the global block's print, captured
    pos, _ = nrrd.read(str(d / "run.nrrd"), index_order="C")
    assert pos.shape == (stable1, 3)
    # on the sphere of radius 0.5 (bspln3 moves it outward by h^2/(3r), h = 0.05)
    assert np.abs(np.linalg.norm(pos, axis=1) - 0.5).max() < 0.003
