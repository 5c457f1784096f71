"""Appendix A (colour volume renderer with Phong shading, a 1-D colormap, input
defaults including bool and vec4) compiles and renders the Möbius volume: the
feature is covered, shading stays in range, and the colormap varies with F."""

from __future__ import annotations

import nrrd
import numpy as np

from dcc.data import synth
from tests.e2e.conftest import ROOT


def test_appendix_a_renders(compile_program, tmp_path):
    vol = tmp_path / "vol.nrrd"
    synth.write_nrrd(synth.mobius(), vol)
    t = np.linspace(0, 1, 32)
    cmap = np.stack([t, 0.5 + 0 * t, 1 - t]).astype(np.float32)   # red grows with F, blue falls
    nrrd.write(str(tmp_path / "cmap.nrrd"), cmap, {"space dimension": 1, "space directions": [[np.nan], [1 / 31]],
                                                   "space origin": [0.0], "kinds": ["3-vector", "space"]})
    exe = compile_program((ROOT / "programs/paper/appA.diderot").read_text(), "appA")
    exe.run("-camEye", 4, 6, 6, "-camAt", 0, 0, 0, "-camUp", 0, 0, 1, "-camNear", -1.5, "-camFar", 1.5,
            "-camFOV", 12, "-iresU", 48, "-iresV", 40, "-rayStep", 0.01, "-refStep", 0.01, "-thick", 0.03,
            "-fStrTh", 0.05, "-maxAlpha", 0.9, "-isoval", 0.3, "-cmmm", 0, 1, "-o", "rgba.nrrd")
    img = exe.output("rgba.nrrd")            # [v, u, channel]
    assert img.shape == (40, 48, 4)
    assert not np.any(np.isnan(img))
    alpha = img[..., 3]
    assert 0.1 < np.mean(alpha > 0.05) < 0.9
    rgb = img[..., :3][alpha > 0.5]
    assert rgb.min() >= 0 and rgb.max() < 1.5
    # the colormap is probed at F(pos + step) on the isosurface (F ≈ 0.3): mostly blue
    assert np.median(rgb[:, 2]) > np.median(rgb[:, 0])
