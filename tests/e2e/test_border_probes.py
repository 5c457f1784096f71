"""Probes of border-controlled images (clamp, mirror, wrap) everywhere: inside,
across the border and far outside, against numpy.

The oracle pads the image the way each border control extends it (np.pad 'edge'
for clamp, 'symmetric' for mirror, 'wrap' for wrap: reference-semantics 3,
whose index functions tests/runtime/test_runtime_border.py checks) and probes
the padded image with the convolution formula (tests/oracles/probe_np.py), where
every support is inside.  The strands' positions form a grid over 1.8 times the
image's extent, x fastest, so neighbouring strands (the lanes of one vector)
are all inside, all across the border, or mixed: voxel rows that the generated
code loads whole where they are inside and voxel by voxel where they cross it
(for every lane, where one lane's row crosses it).
"""

from __future__ import annotations

import nrrd
import numpy as np
import pytest

from tests.oracles.probe_np import probe_derivs, world_transform

SIZE = (12, 9, 8)
DIRS = np.diag([0.5, 0.4, 0.3])
ORIGIN = np.array([-1.0, -1.2, -0.6])
N = (40, 11, 9)             # positions along x (fastest), y, z
PAD = 12                    # more than the farthest position's distance from the image, in voxels

PROGRAM = """
input image(3)[] img = image("vol.nrrd");
field#{k}(3)[] F = {kernel} ⊛ {ctl}(img);
strand s(int i, int j, int k) {{
  output real v = 0;
  output vec3 g = [0, 0, 0];
  vec3 x = [{x0} + {dx}*i, {y0} + {dy}*j, {z0} + {dz}*k];
  int n = 0;
  update {{
    if (n > 0) {{ stabilize; }}
    {body}
    n += 1;
  }}
}}
initially [ s(i, j, k) | k in 0..{nz}, j in 0..{ny}, i in 0..{nx} ];
"""


def positions() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(lower corner, steps, points (nz, ny, nx, 3)) of the grid over 1.8 times the extent."""
    extent = DIRS.diagonal() * (np.array(SIZE) - 1)
    lo = ORIGIN - 0.4 * extent
    step = 1.8 * extent / (np.array(N) - 1)
    k, j, i = np.meshgrid(*(np.arange(n) for n in N[::-1]), indexing="ij")
    pts = lo + np.stack([i, j, k], axis=-1) * step
    return lo, step, pts


@pytest.mark.parametrize("kernel,ctl,extra,guarded", [
    ("bspln3", "clamp", (), False), ("bspln3", "clamp", ("--no-lanes",), False), ("ctmr", "clamp", (), False),
    ("tent", "clamp", (), False), ("bspln3", "mirror", (), False), ("bspln3", "wrap", (), False),
    ("bspln3", "wrap", ("--double",), False), ("bspln3", "clamp", (), True), ("bspln3", "mirror", ("--no-lanes",), True),
])
def test_border_controlled_probes_match_numpy(tmp_path, kernel, ctl, extra, guarded):
    """guarded: the same probes in both branches of `if (inside(x, F))`; in the
    first, every index is in range and the neighbourhood loads without border
    control (voxel rows loaded whole, as for an image without it)."""
    from tests.e2e.conftest import Compiled, dcc
    rng = np.random.default_rng(7)
    data = rng.uniform(-1, 1, SIZE)                      # [x, y, z]
    nrrd.write(str(tmp_path / "vol.nrrd"), data.astype(np.float64 if "--double" in extra else np.float32),
               {"space dimension": 3, "space directions": DIRS, "space origin": ORIGIN,
                "kinds": ["space"] * 3}, index_order="F")
    lo, step, pts = positions()
    smooth = kernel != "tent"
    probes = "v = F(x);" + (" g = ∇F(x);" if smooth else "")
    body = f"if (inside(x, F)) {{ {probes} }} else {{ {probes} }}" if guarded else probes
    src = tmp_path / "p.diderot"
    src.write_text(PROGRAM.format(
        k=2 if kernel == "bspln3" else (1 if smooth else 0), kernel=kernel, ctl=ctl,
        x0=repr(float(lo[0])), y0=repr(float(lo[1])), z0=repr(float(lo[2])),
        dx=repr(float(step[0])), dy=repr(float(step[1])), dz=repr(float(step[2])),
        body=body, nx=N[0] - 1, ny=N[1] - 1, nz=N[2] - 1))
    c_file = tmp_path / "p.c"
    r = dcc(src, "-o", tmp_path / "p", "--emit-c", c_file, *extra)
    assert r.returncode == 0, r.stderr
    lanes = "dcc_run_block_lanes" in c_file.read_text()
    assert lanes == ("--no-lanes" not in extra)
    # rows of voxels along x load whole where they are inside (the calls, not the
    # helpers); in the one-strand update (every build has it) a row under border
    # control tests its x range first, and only the covered probes' rows do not
    c_text = c_file.read_text()
    w = 2 if kernel == "tent" else 4
    assert (f"dcc_lrows{w}(t" if lanes else f"dcc_vload{w}(&t") in c_text
    plain = c_text.count(f"dcc_vload{w}(&t") - c_text.count(f"->size[0] - {w} ? dcc_vload{w}(&t")
    assert (plain > 0) == guarded, plain
    exe = Compiled(tmp_path / "p", tmp_path)
    exe.run("-o-v", "v.nrrd", "-o-g", "g.nrrd")
    v = exe.output("v.nrrd").reshape(N[::-1])
    g = exe.output("g.nrrd").reshape(*N[::-1], 3)

    mode = {"clamp": "edge", "mirror": "symmetric", "wrap": "wrap"}[ctl]
    padded = np.pad(data, PAD, mode=mode)
    M, t = world_transform(DIRS, ORIGIN)
    want_v, want_g = probe_derivs(padded, M, t + PAD, kernel, pts, max_deriv=1 if smooth else 0) + [None] * (not smooth)
    assert not np.any(np.isnan(want_v)), "PAD too small"
    tol = 1e-12 if "--double" in extra else 2e-6
    assert np.max(np.abs(v - want_v)) < tol * 4
    if smooth:
        assert np.max(np.abs(g - want_g)) < tol * 40
    else:
        assert np.all(g == 0)
    # the grid covers all three cases: supports inside, across the border, outside
    xi = (pts - ORIGIN) / DIRS.diagonal()
    n = np.floor(xi)
    inside = np.all((n - 1 >= 0) & (n + 2 <= np.array(SIZE) - 1), axis=-1)
    outside = np.any((xi < -2) | (xi > np.array(SIZE) + 1), axis=-1)
    assert inside.sum() > 100 and outside.sum() > 100 and (~inside & ~outside).sum() > 100
