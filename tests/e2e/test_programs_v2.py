"""programs/v2: programs written in the 2.0 syntax, run against what they must compute.

circle_points: points repelling along the unit circle end evenly spaced (the
coefficient of variation of the angular gaps, computed here from the output, is at
most the program's tolerance plus a margin), every point on the circle, the same
bytes with 1 and 2 workers."""

from __future__ import annotations

import nrrd
import numpy as np
import pytest

from tests.e2e.conftest import ROOT, Compiled, dcc

V2 = ROOT / "programs" / "v2"


@pytest.mark.parametrize("n, seed", [(40, 7), (25, 3)])
def test_circle_points_end_evenly_spaced(tmp_path, n, seed) -> None:
    r = dcc(V2 / "circle_points.diderot", "-o", tmp_path / "cp", "--double")
    assert r.returncode == 0, r.stderr
    exe = Compiled(tmp_path / "cp", tmp_path)
    p = np.random.default_rng(seed).normal(size=(n, 2))
    nrrd.write(str(tmp_path / "seeds.nrrd"), np.asfortranarray(p.T), {"kinds": ["2-vector", "list"]},
               index_order="F")
    rad = 2.0 * (2 * np.pi / n)      # about two neighbours on each side
    for workers in (1, 2):
        exe.run("-seeds", "seeds.nrrd", "-rad", rad, "-l", 20000, "-n", workers, "-o", f"pos{workers}.nrrd")
    assert (tmp_path / "pos1.nrrd").read_bytes() == (tmp_path / "pos2.nrrd").read_bytes()
    x = exe.output("pos1.nrrd")
    assert x.shape == (n, 2)         # every point stabilized (a collection outputs the stable ones)
    np.testing.assert_allclose(np.linalg.norm(x, axis=1), 1, atol=1e-12)
    a = np.sort(np.arctan2(x[:, 1], x[:, 0]))
    gaps = np.diff(np.r_[a, a[0] + 2 * np.pi])
    assert gaps.std() / gaps.mean() < 0.015
    start = np.sort(np.arctan2(p[:, 1], p[:, 0]))
    g0 = np.diff(np.r_[start, start[0] + 2 * np.pi])
    assert g0.std() / g0.mean() > 0.3  # the seeds were far from even
