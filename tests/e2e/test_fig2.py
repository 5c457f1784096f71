"""The paper's Fig. 2 volume renderer compiled by dcc, against an independent numpy ray caster.

The oracle (tests/oracles/raycast_np.py) marches the same sample positions in
float64.  With --double the images agree to 1e-12; in float (the default) the
bound is on the mean error (tight) and the maximum (looser: a sample whose
opacity sits at the atent cut-off can flip in float32).
"""

from __future__ import annotations

import numpy as np
import pytest

from dcc.data import synth
from tests.e2e.conftest import ROOT
from tests.oracles.raycast_np import render_file

CAM = synth.MOBIUS_CAMERA
RES = 40


@pytest.fixture(scope="module")
def mobius(tmp_path_factory):
    path = tmp_path_factory.mktemp("vol") / "mobius.nrrd"
    synth.write_nrrd(synth.mobius(), path)
    return path


def render_args(vol, res=RES, out="rgba.nrrd"):
    return ["-camEye", *CAM.camEye, "-camDepth", CAM.camDepth, "-camFOV", CAM.camFOV,
            "-imgRes", res, "-rayStep", CAM.rayStep, "-thick", CAM.thick, "-v0", CAM.v0,
            "-vol", vol, "-o", out]


def oracle(vol, res=RES):
    return render_file(vol, camEye=CAM.camEye, camDepth=CAM.camDepth, camFOV=CAM.camFOV,
                       imgRes=res, rayStep=CAM.rayStep, thick=CAM.thick, v0=CAM.v0)


def fig2_text() -> str:
    return (ROOT / "programs/paper/fig2.diderot").read_text()


def test_fig2_double_matches_numpy(compile_program, mobius):
    exe = compile_program(fig2_text(), "fig2", double=True)
    exe.run(*render_args(mobius))
    got = exe.output("rgba.nrrd")          # C order: [vi, ui, channel]
    want = oracle(mobius)
    assert got.shape == (RES, RES, 4)
    assert np.count_nonzero(want[..., 3] > 0.05) > RES * RES // 20, "the strip must be visible"
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


def test_fig2_float_matches_numpy(compile_program, mobius):
    exe = compile_program(fig2_text(), "fig2")
    exe.run(*render_args(mobius))
    got = exe.output("rgba.nrrd").astype(np.float64)
    want = oracle(mobius)
    diff = np.abs(got - want)
    # measured at 64x64: max 3.0e-4, mean 1.9e-6 (float32 arithmetic, float64 oracle)
    assert diff.mean() < 2e-5
    assert diff.max() < 5e-3


def test_fig2_threads_bitwise_identical(compile_program, mobius):
    exe = compile_program(fig2_text(), "fig2")
    exe.run(*render_args(mobius, 64, "one.nrrd"), "-n", 1)
    exe.run(*render_args(mobius, 64, "two.nrrd"), "-n", 2)
    a, b = exe.output("one.nrrd"), exe.output("two.nrrd")
    assert a.tobytes() == b.tobytes()


def test_step_limit_leaves_rays_unfinished(compile_program, mobius):
    """-l N stops every strand after N updates; unfinished rays are still written
    (an array writes every alive strand), with their initial rgba [0,0,0,0]."""
    exe = compile_program(fig2_text(), "fig2")
    exe.run(*render_args(mobius, 16, "short.nrrd"), "-l", 5)
    assert not np.any(exe.output("short.nrrd"))
    exe.run(*render_args(mobius, 16, "full.nrrd"), "-v")
    assert np.any(exe.output("full.nrrd"))
