"""The paper's particle systems (Fig. 4, Appendix B, D.2, D.3) on analytic data.

Known answers:
* every converged particle lies on the isosurface of the program's own field:
  the first-order distance |F(x) - v| / |grad F(x)|, with F and grad F
  evaluated by the numpy convolution oracle (tests/oracles/probe_np.py), is
  below 1e-3 voxel (bspln3) and tighter with c4hexic;
* the sampling is uniform: the coefficient of variation of nearest-neighbour
  distances is below 0.1;
* Appendix B's density is the hexagonal packing at its target distance tipd
  (the potential well): the count is within 15% of area / (sqrt(3)/2 tipd^2);
* D.2's edges are exactly the pairs a brute-force search finds.
Every run is repeated with 1 and 2 workers and must give identical bytes.
"""

from __future__ import annotations

import math
import re
import shutil

import nrrd
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.spatial import cKDTree

from dcc.data import points, synth
from tests.e2e.conftest import ROOT
from tests.oracles.probe_np import load_nrrd_world, probe_derivs

PAPER = ROOT / "programs" / "paper"
SPACING = 0.05   # of the analytic volumes below (synth defaults)


def volume(tmp_path, kind: str):
    """(path, isovalue, true surface area, distance-to-surface function) of an analytic volume."""
    if kind == "sphere":            # f = |x|, isosurface f = 0.5: a sphere of radius 0.5
        vol, v, area = synth.sphere(), 0.5, 4 * math.pi * 0.25
    elif kind == "torus":           # f = distance to a circle of radius 0.7; tube radius 0.3
        vol, v, area = synth.torus(), 0.3, 4 * math.pi ** 2 * 0.7 * 0.3
    elif kind == "gauss":            # a Gaussian blob: Newton steps converge at different speeds
        sig = 0.4
        vol = synth.sample(lambda p: np.exp(-np.sum(p ** 2, axis=-1) / (2 * sig ** 2)), (40, 40, 40),
                           SPACING, None, (0, 0, 0))
        v, area = math.exp(-0.25 / (2 * sig ** 2)), 4 * math.pi * 0.25
    else:                            # a Gaussian tube around the circle of radius 0.7
        sig = 0.25

        def tube(p):
            return np.exp(-np.hypot(np.hypot(p[..., 0], p[..., 1]) - 0.7, p[..., 2]) ** 2 / (2 * sig ** 2))
        vol = synth.sample(tube, (48, 48, 24), SPACING, None, (0, 0, 0))
        v, area = math.exp(-0.09 / (2 * sig ** 2)), 4 * math.pi ** 2 * 0.7 * 0.3
    path = tmp_path / f"{kind}.nrrd"
    synth.write_nrrd(vol, path)
    return path, v, area


def seeds(tmp_path, vol, n: int, seed: int = 0):
    path = tmp_path / f"seeds-{n}-{seed}.nrrd"
    points.write_seeds(vol, path, n, seed=seed, double=True)
    return path


def feature_distance_voxels(vol, kernel: str, x: np.ndarray, v: float) -> np.ndarray:
    """|F(x) - v| / |grad F(x)| in voxels, F reconstructed by the oracle."""
    data, M, t = load_nrrd_world(vol)
    f, g = probe_derivs(data, M, t, kernel, x, max_deriv=1)
    return np.abs(f - v) / np.linalg.norm(g, axis=-1) / SPACING


def nn_cov(x: np.ndarray) -> float:
    d, _ = cKDTree(x).query(x, 2)
    return float(d[:, 1].std() / d[:, 1].mean())


def run_twice(exe, *args) -> tuple[str, np.ndarray]:
    """Run with -n 1 and -n 2: identical stdout and output bytes; returns (stdout, pos)."""
    r1 = exe.run(*args, "-o", "pos1.nrrd", "-n", 1)
    r2 = exe.run(*args, "-o", "pos2.nrrd", "-n", 2)
    assert r1.stdout == r2.stdout
    assert (exe.workdir / "pos1.nrrd").read_bytes() == (exe.workdir / "pos2.nrrd").read_bytes()
    return r1.stdout, exe.output("pos1.nrrd")


@pytest.fixture(scope="module")
def appB(tmp_path_factory):
    from tests.e2e.conftest import Compiled, dcc
    d = tmp_path_factory.mktemp("appB")
    exes = {}
    for kernel in ("bspln3", "c4hexic"):
        text = (PAPER / "appB.diderot").read_text()
        if kernel == "c4hexic":
            text = text.replace("field#2(3)[] F = bspln3", "field#4(3)[] F = c4hexic")
        src = d / f"appB_{kernel}.diderot"
        src.write_text(text)
        r = dcc(src, "-o", d / f"appB_{kernel}", "--double", "--check-ir")
        assert r.returncode == 0, r.stderr
        exes[kernel] = Compiled(d / f"appB_{kernel}", d)
    return exes


def true_distance_voxels(kind: str, x: np.ndarray) -> np.ndarray:
    if kind == "sphere":
        e = np.linalg.norm(x, axis=1) - 0.5
    else:
        e = np.hypot(np.hypot(x[:, 0], x[:, 1]) - 0.7, x[:, 2]) - 0.3
    return np.abs(e) / SPACING


@pytest.mark.parametrize("kind,kernel,tol,true_tol", [("sphere", "bspln3", 1e-3, 0.05),
                                                      ("torus", "bspln3", 1e-3, 0.05),
                                                      ("sphere", "c4hexic", 1e-4, 1e-3)])
def test_appB_samples_isosurfaces(appB, kind, kernel, tol, true_tol):
    vol, v, area = volume(appB[kernel].workdir, kind)
    ipos = seeds(appB[kernel].workdir, vol, 300)
    out, x = run_twice(appB[kernel], "-vol", vol, "-ipos", ipos, "-isoval", v, "-fStrTh", 0.01,
                       "-tipd", 0.1, "-fsEps", 0.05)
    assert "==== Stabilizing" in out
    # on the program's own isosurface (measured: ~1e-5 voxel, set by the convergence tests)
    dist = feature_distance_voxels(vol, kernel, x, v)
    assert dist.max() < tol, dist.max()
    # on the true surface: bspln3 approximates, B3*f = f + (h^2/6) lap f + O(h^4), and
    # lap |x| = 2/r moves the sphere by h^2/(3r) = h/(3r) voxels = 0.0333 at r = 0.5;
    # c4hexic is 4th-order accurate (measured 1e-4 voxel)
    true = true_distance_voxels(kind, x)
    assert true.max() < true_tol, true.max()
    if kind == "sphere" and kernel == "bspln3":
        assert abs(true.mean() - SPACING / (3 * 0.5)) < 0.002
    assert nn_cov(x) < 0.1
    hexagonal = area / (math.sqrt(3) / 2 * 0.1 ** 2)
    assert abs(len(x) / hexagonal - 1) < 0.15, (len(x), hexagonal)
    # the global block's report agrees with the output
    n = int(re.search(r"==== Stabilizing (\d+)", out).group(1))
    assert n == len(x)


@pytest.fixture(scope="module")
def fig4(tmp_path_factory):
    from tests.e2e.conftest import Compiled, dcc
    d = tmp_path_factory.mktemp("fig4")
    r = dcc(PAPER / "fig4.diderot", "-o", d / "fig4", "--double", "--check-ir")
    assert r.returncode == 0, r.stderr
    return Compiled(d / "fig4", d)


@pytest.mark.parametrize("kind", ["gauss", "gauss_torus"])
def test_fig4_samples_an_isosurface(fig4, kind):
    """Fig. 4 on Gaussians' spheres and tori, from 20 random seeds: the
    feature steps converge at different speeds, so the found particles interact
    and breed (a new neighbour whenever one has fewer than 5 within rad) until
    the global test holds.  Its packing density comes from that birth rule, not
    from a target distance, so the count is checked against the hexagonal packing
    of the distances the particles actually keep."""
    vol, v, area = volume(fig4.workdir, kind)
    ipos = seeds(fig4.workdir, vol, 20)
    rad = 0.15
    _, x = run_twice(fig4, "-vol", vol, "-ipos", ipos, "-v0", v, "-rad", rad, "-eps", 0.01)
    assert len(x) > 100
    dist = feature_distance_voxels(vol, "bspln3", x, v)
    assert dist.max() < 1e-3, dist.max()
    assert nn_cov(x) < 0.1
    d, _ = cKDTree(x).query(x, 7)
    spacing = d[:, 1:].mean()        # mean distance to the six nearest neighbours
    hexagonal = area / (math.sqrt(3) / 2 * spacing ** 2)
    assert abs(len(x) / hexagonal - 1) < 0.15, (len(x), hexagonal)
    # the birth rule: (nearly) every particle has at least 5 neighbours within rad
    counts = np.array([len(n) - 1 for n in cKDTree(x).query_ball_point(x, rad)])
    assert np.mean(counts >= 5) > 0.95


def test_fig4_on_a_distance_field_stops_once_all_are_found(fig4):
    """On |x| the first Newton step lands every seed on the sphere, so all are found
    in the same superstep with tiny steps, and Fig. 4's global test (all found,
    max step/rad < eps) stabilizes the system right away: 300 particles, on the
    surface, none added.  (Appendix B's convergence test is the demanding one.)"""
    vol, v, _ = volume(fig4.workdir, "sphere")
    ipos = seeds(fig4.workdir, vol, 300)
    _, x = run_twice(fig4, "-vol", vol, "-ipos", ipos, "-v0", v, "-rad", 0.15, "-eps", 0.01)
    assert len(x) == 300
    assert feature_distance_voxels(vol, "bspln3", x, v).max() < 1e-3


# ---------------------------------------------------------------- D.2, D.3


@pytest.fixture(scope="module")
def appD2(tmp_path_factory):
    from tests.e2e.conftest import Compiled, dcc
    d = tmp_path_factory.mktemp("appD2")
    r = dcc(PAPER / "appD2.diderot", "-o", d / "edge", "--check-ir")
    assert r.returncode == 0, r.stderr
    return Compiled(d / "edge", d)


def brute_edges(p: np.ndarray, rad: float) -> list[tuple[int, int]]:
    """Pairs i < j with squared distance < rad^2, computed in float32 in the
    runtime's order ((d0*d0 + d1*d1) + d2*d2); non-finite points have none."""
    p = p.astype(np.float32)
    r2 = np.float32(rad) * np.float32(rad)
    out = []
    with np.errstate(all="ignore"):
        for i in range(len(p)):
            d = p - p[i]
            d2 = (d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]) + d[:, 2] * d[:, 2]
            ok = (d2 < r2) & np.all(np.isfinite(p), axis=1) & np.all(np.isfinite(p[i]))
            out += [(i, int(j)) for j in np.flatnonzero(ok) if j > i]
    return out


def d2_edges(exe, p: np.ndarray, rad: float) -> list[tuple[int, int]]:
    path = exe.workdir / "pos.nrrd"
    points.write_points(p.astype(np.float32), path, "raw")
    r1 = exe.run("-ipos", path, "-rad", repr(float(np.float32(rad))), "-o", "foo.nrrd", "-n", 1)
    r2 = exe.run("-ipos", path, "-rad", repr(float(np.float32(rad))), "-o", "foo.nrrd", "-n", 2)
    assert r1.stdout == r2.stdout
    ids = [int(w) for w in r1.stdout.split()]
    return list(zip(ids[0::2], ids[1::2]))


def test_appD2_edges_equal_brute_force(appD2):
    rng = np.random.default_rng(7)
    p = rng.uniform(-1, 1, (400, 3))
    got = d2_edges(appD2, p, 0.2)
    assert len(got) > 250
    assert got == brute_edges(p, 0.2)     # same pairs, same order (strand order, then ascending)


def test_appD2_default_input_loads_pos_nrrd(appD2):
    """`input vec3{} ipos = load("pos.nrrd");`: without -ipos the default file is read."""
    p = np.array([[0, 0, 0], [0.1, 0, 0], [1, 1, 1], [1.05, 1, 1]], dtype=np.float32)
    points.write_points(p, appD2.workdir / "pos.nrrd", "raw")
    r = appD2.run("-rad", 0.2, "-o", "foo.nrrd")
    assert r.stdout.split() == ["0", "1", "2", "3"]
    r = appD2.run("-rad", 0.2, "-o", "foo.nrrd", "-ipos", "missing.nrrd", check=False)
    assert r.returncode == 1 and "ipos" in r.stderr and "missing.nrrd" in r.stderr


coord = st.one_of(st.floats(-2, 2, width=32), st.sampled_from([0.0, 0.5, 1e6, -1e6]),
                  st.integers(-2, 2).map(float))


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(pts=st.lists(st.tuples(coord, coord, coord), min_size=1, max_size=60),
       extra=st.sampled_from(["none", "duplicates", "plane", "nan"]),
       rad=st.sampled_from([0.25, 0.5, 1.0, 1.5]))
def test_appD2_sphere_queries_equal_brute_force(appD2, pts, extra, rad):
    """sphere() through a compiled program against brute force: lattice points at exact
    distances, duplicates, points on a plane, far away or at NaN/inf positions."""
    p = np.array(pts, dtype=np.float64)
    if extra == "duplicates":
        p = np.concatenate([p, p[: len(p) // 2 + 1]])
    elif extra == "plane":
        p[:, 2] = 0.25
    elif extra == "nan":
        p[::3, 1] = np.nan
        p[1::4, 0] = np.inf
    assert d2_edges(appD2, p, rad) == brute_edges(p, rad)


def test_appD3_draws_every_point(tmp_path):
    """D.3 (epsdraw) turns particles into PostScript: the prologue once, one glyph
    per visible point, in strand order, whatever the number of workers."""
    from tests.e2e.conftest import Compiled, dcc
    r = dcc(PAPER / "appD3.diderot", "-o", tmp_path / "epsdraw", "--check-ir")
    assert r.returncode == 0, r.stderr
    exe = Compiled(tmp_path / "epsdraw", tmp_path)
    vol, _, _ = volume(tmp_path, "sphere")
    rng = np.random.default_rng(1)
    p = rng.normal(size=(50, 3))
    p = 0.5 * p / np.linalg.norm(p, axis=1, keepdims=True)     # on the sphere of radius 0.5
    nrrd.write(str(tmp_path / "p.nrrd"), np.ascontiguousarray(p.astype(np.float32).T),
               {"kinds": ["3-vector", "list"]}, index_order="F")
    # FEAT-ISO draws an edge when both ends face the eye: snorm = normalize(-grad F) = -p/|p|
    facing = np.einsum("ij,ij->i", -p, (np.array([3, 2, 1]) - p) / np.linalg.norm([3, 2, 1] - p, axis=1,
                                                                                  keepdims=True))
    front, back = np.flatnonzero(facing > 0.1), np.flatnonzero(facing < -0.1)
    edges = [front[0], front[1], front[2], back[0], back[1], back[2], front[3], front[4]]
    nrrd.write(str(tmp_path / "e.nrrd"), np.array(edges, dtype=np.int32), {"encoding": "ascii"})
    nrrd.write(str(tmp_path / "t.nrrd"), np.array([0, 0, 0], dtype=np.int32), {"encoding": "ascii"})
    args = ["-ipos", "p.nrrd", "-edg", "e.nrrd", "-tri", "t.nrrd", "-img", vol, "-crd", 0.02, "-drd", 0.015,
            "-feat", "FEAT-ISO", "-camEye", 3, 2, 1, "-o", "foo.nrrd"]
    one, two = exe.run(*args, "-n", 1).stdout, exe.run(*args, "-n", 2).stdout
    assert one == two
    lines = one.splitlines()
    assert lines[0] == "%!PS-Adobe-3.0 EPSF-3.0" and lines[-1] == "-2 pop grestore grestore"
    vis = [int(m) for m in re.findall(r"% vi=(\d+)", one)]
    # FEAT-ISO with back-vertex culling off: every point in front of the near plane is drawn
    assert vis == list(range(50))
    assert re.findall(r"% ei=(\d+)", one) == ["0", "3"]


@pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc for -fsanitize=thread")
def test_appB_is_tsan_clean(appB, tmp_path):
    """Appendix B built with ThreadSanitizer runs with 2 workers without a report."""
    import subprocess
    import sys
    c = tmp_path / "appB.c"
    r = subprocess.run([sys.executable, "-m", "dcc", str(PAPER / "appB.diderot"), "--double",
                        "--emit-c", str(c), "--stop-after", "c"], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    rt = sorted((ROOT / "runtime" / "src").glob("*.c"))
    exe = tmp_path / "appB-tsan"
    r = subprocess.run(["gcc", "-O1", "-g", "-fsanitize=thread", "-std=c11", "-pthread", "-DDCC_DOUBLE",
                        "-I", str(ROOT / "runtime" / "include"), str(c), *map(str, rt), "-o", str(exe),
                        "-lz", "-lm"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    vol, v, _ = volume(tmp_path, "sphere")
    ipos = seeds(tmp_path, vol, 100)
    r = subprocess.run([str(exe), "-vol", str(vol), "-ipos", str(ipos), "-isoval", str(v), "-fStrTh", "0.01",
                        "-tipd", "0.1", "-fsEps", "0.05", "-o", str(tmp_path / "pos.nrrd"), "-n", "2"],
                       capture_output=True, text=True, env={"TSAN_OPTIONS": "halt_on_error=1 exitcode=66"})
    assert r.returncode == 0, r.stderr[-3000:]
    assert "ThreadSanitizer" not in r.stderr
