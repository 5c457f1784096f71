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


def _build(tmp_path, name: str, *flags: str) -> Compiled:
    r = dcc(V2 / f"{name}.diderot", "-o", tmp_path / name, "--check-ir", *flags)
    assert r.returncode == 0, r.stderr
    return Compiled(tmp_path / name, tmp_path)


def _life_step(a: np.ndarray) -> np.ndarray:
    """One generation of Conway's rule, cells outside the grid dead."""
    p = np.pad(a, 1).astype(int)
    n = sum(p[1 + di:p.shape[0] - 1 + di, 1 + dj:p.shape[1] - 1 + dj]
            for di in (-1, 0, 1) for dj in (-1, 0, 1) if (di, dj) != (0, 0))
    return (n == 3) | (a & (n == 2))


def test_life_matches_numpy_generations(tmp_path) -> None:
    """life.diderot: a random 24x20 pattern after 0, 1 and 7 generations, and a glider
    (which after 4 generations is itself moved one cell diagonally), equal a numpy
    simulation of the rule; the age output counts consecutive live generations."""
    exe = _build(tmp_path, "life")
    a0 = np.random.default_rng(5).random((24, 20)) < 0.35
    nrrd.write(str(tmp_path / "r.nrrd"), a0.astype(np.float32))
    a, age = a0.copy(), np.zeros(a0.shape, int)
    for gens in range(8):
        if gens in (0, 1, 7):
            for workers in (1, 2):
                exe.run("-init", "r.nrrd", "-gens", gens, "-n", workers,
                        "-o-alive", f"a{workers}.nrrd", "-o-age", f"g{workers}.nrrd")
            assert (tmp_path / "a1.nrrd").read_bytes() == (tmp_path / "a2.nrrd").read_bytes()
            got = exe.output("a1.nrrd")
            assert got.shape == a0.shape and got.dtype == np.uint8
            np.testing.assert_array_equal(got.astype(bool), a, err_msg=f"generation {gens}")
            np.testing.assert_array_equal(exe.output("g1.nrrd"), age)
        a = _life_step(a)
        age = np.where(a, age + 1, 0)
    assert 40 < a.sum() < 200      # the pattern neither died nor filled the grid
    g = np.zeros((10, 10), np.float32)
    for i, j in [(1, 2), (2, 3), (3, 1), (3, 2), (3, 3)]:
        g[i, j] = 1
    nrrd.write(str(tmp_path / "glider.nrrd"), g)
    exe.run("-init", "glider.nrrd", "-gens", 4, "-o-alive", "ga.nrrd", "-o-age", "gg.nrrd")
    np.testing.assert_array_equal(exe.output("ga.nrrd").astype(bool), np.roll(g > 0, (1, 1), (0, 1)))


def test_plot1d_samples_the_kernel_and_its_derivatives(tmp_path) -> None:
    """plot1d.diderot on a unit impulse plots c4hexic and its first three derivatives
    (the oracle: the kernel's polynomial pieces from reference-semantics, in
    tests/oracles/kernels_np.py), here on a world axis with spacing 0.5, where the
    k-th derivative gains a factor 2^k; outside the domain it writes 0."""
    from tests.oracles.kernels_np import get_kernel
    exe = _build(tmp_path, "plot1d", "--double")
    d = np.zeros(17)
    d[8] = 1.0
    nrrd.write(str(tmp_path / "imp.nrrd"), d, {"space dimension": 1, "space directions": [[0.5]],
                                               "space origin": [-4.0], "kinds": ["space"]})
    exe.run("-data", "imp.nrrd", "-xmin", -2.1, "-xmax", 2.1, "-n", 211,
            *[a for n in ("x", "f", "df", "ddf", "dddf") for a in (f"-o-{n}", f"{n}.nrrd")])
    x = exe.output("x.nrrd")
    np.testing.assert_allclose(x, np.linspace(-2.1, 2.1, 211), atol=1e-14)
    k = get_kernel("c4hexic")
    for deriv, name in enumerate(("f", "df", "ddf", "dddf")):
        want = k(x / 0.5, deriv=deriv) * 2.0 ** deriv
        got = exe.output(f"{name}.nrrd")
        assert np.max(np.abs(got - want)) <= 1e-12 * max(1.0, np.max(np.abs(want))), name
    # a window wider than the domain: 0 outside, the kernel inside
    exe.run("-data", "imp.nrrd", "-xmin", -6, "-xmax", 6, "-n", 25, "-o-x", "x2.nrrd", "-o-f", "f2.nrrd")
    x2, f2 = exe.output("x2.nrrd"), exe.output("f2.nrrd")
    out = (x2 <= -4 + 0.5 * 2) | (x2 >= 4 - 0.5 * 3)   # inside: (s-1) < index < size - s, s = 3
    assert np.all(f2[out] == 0) and np.any(f2[~out] != 0)
    np.testing.assert_allclose(f2[~out], k(x2[~out] / 0.5), atol=1e-12)


def _canny_np(img: np.ndarray, lo: float, hi: float) -> tuple[np.ndarray, np.ndarray]:
    """The program's Canny written with the probe oracle: strength, non-maximum
    suppression along the gradient one pixel either side, hysteresis over the
    8-neighbourhood until nothing changes."""
    from tests.oracles.probe_np import inside, probe
    M, t = np.eye(2), np.zeros(2)
    ii, jj = np.meshgrid(np.arange(img.shape[0]), np.arange(img.shape[1]), indexing="ij")
    p = np.stack([ii, jj], -1).astype(float)
    ins = inside(img, M, t, 2, p)
    gp = probe(img, M, t, "bspln3", p, 1)
    g = np.linalg.norm(gp, axis=-1)
    n = np.where(g[..., None] > 0, gp / np.where(g > 0, g, 1)[..., None], 0)
    gplus = np.linalg.norm(probe(img, M, t, "bspln3", p + n, 1), axis=-1)
    gminus = np.linalg.norm(probe(img, M, t, "bspln3", p - n, 1), axis=-1)
    with np.errstate(invalid="ignore"):
        cand = ins & (g > lo) & (g >= gplus) & (g >= gminus) \
            & inside(img, M, t, 2, p + n) & inside(img, M, t, 2, p - n)
    edge = cand & (g > hi)
    while True:
        q = np.pad(edge, 1)
        near = np.zeros_like(edge)
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                if (di, dj) != (0, 0):
                    near |= q[1 + di:q.shape[0] - 1 + di, 1 + dj:q.shape[1] - 1 + dj]
        grown = edge | (cand & near)
        if (grown == edge).all():
            return np.where(ins, g, 0), edge
        edge = grown


def test_canny2d_finds_the_disk_edge(tmp_path) -> None:
    """canny2d.diderot on a noisy disk of radius 18 whose contrast falls from 1 to 0.4
    across it: the edge map equals the numpy Canny written from the same
    definition, every edge pixel is within 1.25 px of the true circle
    (pixel centres either side of it, plus the noise), and the edge goes
    all the way round (every 8-degree sector, 2.5 px of arc), the low-contrast part only through
    hysteresis."""
    exe = _build(tmp_path, "canny2d", "--double")
    n, c = 64, np.array([31.3, 29.7])
    ii, jj = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    r = np.hypot(ii - c[0], jj - c[1])
    contrast = 0.7 + 0.3 * (ii - c[0]) / 18       # 1 on one side, 0.4 on the other
    img = contrast * 0.5 * (1 + np.tanh((18 - r) / 1.5)) + 0.02 * np.random.default_rng(1).normal(size=r.shape)
    nrrd.write(str(tmp_path / "disk.nrrd"), img)
    for workers in (1, 2):
        exe.run("-img", "disk.nrrd", "-lo", 0.1, "-hi", 0.25, "-n", workers,
                "-o-edge", f"e{workers}.nrrd", "-o-strength", "s.nrrd", "-o-pos", "p.nrrd")
    assert (tmp_path / "e1.nrrd").read_bytes() == (tmp_path / "e2.nrrd").read_bytes()
    edge = exe.output("e1.nrrd").astype(bool)
    strength, want = _canny_np(img, 0.1, 0.25)
    np.testing.assert_allclose(exe.output("s.nrrd"), strength, atol=1e-12)
    np.testing.assert_array_equal(edge, want)
    ei, ej = np.nonzero(edge)
    re = np.hypot(ei - c[0], ej - c[1])
    assert np.all(np.abs(re - 18) < 1.25), np.abs(re - 18).max()
    sector = np.floor((np.arctan2(ej - c[1], ei - c[0]) + np.pi) / (2 * np.pi) * 45)
    assert len(np.unique(sector)) == 45
    # hysteresis matters here: the weak candidates joined to strong ones are edges too
    _, strong_only = _canny_np(img, 0.25, 0.25)
    assert strong_only.sum() < 0.7 * edge.sum()


def test_isocontour2d_samples_an_ellipse(tmp_path) -> None:
    """isocontour2d.diderot (Appendix B in 2-D, fDim = 1) from 5 seeds on the
    isocontour F = 1 of x²/a² + y²/b² sampled at spacing h: bspln3 reproduces the
    quadratic up to the constant h²/3·(1/a² + 1/b²) (the B-spline's variance), so the
    particles must end on that known ellipse (|F - 1|/|∇F| < 1e-5), fill it (largest
    gap between neighbours along the curve below 1.6 tipd, count within 15% of
    perimeter/tipd), and give the same bytes with 1 and 2 workers."""
    h, n, a, b = 0.05, 81, 1.2, 0.7
    ax = (np.arange(n) - (n - 1) / 2) * h
    X, Y = np.meshgrid(ax, ax, indexing="ij")
    nrrd.write(str(tmp_path / "ell.nrrd"), X**2 / a**2 + Y**2 / b**2,
               {"space dimension": 2, "space directions": np.diag([h, h]),
                "space origin": np.array([ax[0], ax[0]]), "kinds": ["space", "space"]})
    t = np.linspace(0, 2 * np.pi, 5, endpoint=False)
    nrrd.write(str(tmp_path / "seeds.nrrd"), np.stack([1.1 * a * np.cos(t), 0.9 * b * np.sin(t)]),
               {"kinds": ["2-vector", "list"]})
    exe = _build(tmp_path, "isocontour2d", "--double")
    tipd = 0.1
    for workers in (1, 2):
        exe.run("-img", "ell.nrrd", "-ipos", "seeds.nrrd", "-isoval", 1, "-fStrTh", 0.01, "-tipd", tipd,
                "-fsEps", 0.05, "-l", 3000, "-n", workers, "-o", f"pos{workers}.nrrd")
    assert (tmp_path / "pos1.nrrd").read_bytes() == (tmp_path / "pos2.nrrd").read_bytes()
    x = exe.output("pos1.nrrd")
    c = h**2 / 3 * (1 / a**2 + 1 / b**2)
    F = x[:, 0]**2 / a**2 + x[:, 1]**2 / b**2 + c
    gF = np.hypot(2 * x[:, 0] / a**2, 2 * x[:, 1] / b**2)
    assert np.max(np.abs(F - 1) / gF) < 1e-5
    s = np.sqrt(1 - c)                        # the contour: x = s a cos θ, y = s b sin θ
    theta = np.sort(np.arctan2(x[:, 1] / b, x[:, 0] / a))
    fine = np.linspace(0, 2 * np.pi, 20001)
    arc = np.concatenate([[0], np.cumsum(np.hypot(np.diff(s * a * np.cos(fine)), np.diff(s * b * np.sin(fine))))])
    perimeter = arc[-1]
    at = np.interp(np.mod(theta, 2 * np.pi), fine, arc)
    at.sort()
    gaps = np.diff(np.r_[at, at[0] + perimeter])
    assert gaps.max() < 1.6 * tipd
    assert abs(len(x) / (perimeter / tipd) - 1) < 0.15
