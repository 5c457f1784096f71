"""Every feature type of the paper, rendered (Appendix A) and sampled with particles
(Appendix B), on analytic fields whose feature is known in closed form
(programs/features/, written by programs/features/generate.py).

Data: 40^3 samples at spacing h = 0.05; Gaussians of width 0.12-0.15 (2.4-3 voxels)
around a sphere, a circle or an axis, two Gaussian blobs (maxima and a saddle), a
cubic with a degenerate-Hessian axis (Sec. 5.2's mode), an elliptic cylinder (its
isosurface's crease lines run along the ends of the major axis), Burgers-type vortices
(Q and Sujudi-Haimes cores on the z axis), and diagonal tensor fields whose FA peaks
on a sphere, a plane or an axis.  Lines and planes are also sampled on an oblique,
rotated grid, so they do not lie along the grid.

Known answers:
* particles: every converged particle is within TOL voxel of the analytic feature.
  c4hexic is 4th-order accurate (it reproduces cubics), so a feature located by
  derivatives up to the 2nd is off by O((h/s)^4) of the data's scale s; measured
  <= 0.01 voxel here (1e-6 for the cubic, 1e-15 where symmetry pins the feature to
  the grid), TOL = 0.05 voxel.  The isosurface renderer/sampler uses bspln3, whose
  smoothing moves |x| = 0.5 by h/(3r) = 0.0333 voxel (test_particles.py); the
  nearest-neighbour distances are uniform (CoV < 0.1), and closed features hold
  length/tipd or area/(sqrt(3)/2 tipd^2) particles within 15%;
* renderers: orthographic views; every pixel whose ray passes within thick/2 of the
  feature is opaque (alpha > 0.5), every pixel whose ray stays 3 thick away is
  transparent (alpha < 0.02): the opacity peaks at the feature.
"""

from __future__ import annotations

import math
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

import nrrd
import numpy as np
import pytest
from scipy.optimize import brentq, root
from scipy.spatial import cKDTree

from dcc.data import points, synth
from tests.e2e.conftest import ROOT

FEATURES_DIR = ROOT / "programs" / "features"
SHAPE, H = (40, 40, 40), 0.05
TOL = 0.05          # voxels
THICK = 0.04


def unit(v):
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


def dist_circle(p, R=0.5):
    return np.hypot(np.hypot(p[..., 0], p[..., 1]) - R, p[..., 2])


def axis_dist(p):
    return np.hypot(p[..., 0], p[..., 1])


def sphere_dist(p, r=0.5):
    return np.abs(np.linalg.norm(p, axis=-1) - r)


BLOBS = ((np.array([-0.3, 0.0, 0.0]), 1.0), (np.array([0.3, 0.1, 0.05]), 0.8))
SB = 0.15


def blobs(p):
    return sum(w * np.exp(-np.sum((p - c) ** 2, -1) / (2 * SB ** 2)) for c, w in BLOBS)


def blobs_grad(p):
    return sum(-w * np.exp(-np.sum((p - c) ** 2) / (2 * SB ** 2)) * (p - c) / SB ** 2 for c, w in BLOBS)


def blob_critical_points():
    """The blobs' two maxima and their saddle, by Newton on the analytic gradient."""
    out = []
    for start in (BLOBS[0][0], BLOBS[1][0], (BLOBS[0][0] + BLOBS[1][0]) / 2):
        sol = root(blobs_grad, start, tol=1e-12)
        assert np.linalg.norm(blobs_grad(sol.x)) < 1e-10, sol.message
        out.append(sol.x)
    return np.array(out)


def burgers(p, a=1.0, gam=0.3, r02=0.3, z0=0.0):
    """Burgers-type vortex about the z axis: strain -a/2 (x, y), axial a (z + z0),
    swirl gam (1 - exp(-r^2/r02))/r^2."""
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    r2 = x * x + y * y + 1e-300
    sw = gam * (1 - np.exp(-r2 / r02)) / r2
    return np.stack([-0.5 * a * x - y * sw, -0.5 * a * y + x * sw, a * (z + z0)], -1)


def diag_tensor(fn):
    def f(p):
        d = fn(p)
        out = np.zeros(p.shape[:-1] + (3, 3))
        for i in range(3):
            out[..., i, i] = d[i]
        return out
    return f


def ones(p):
    return np.ones(p.shape[:-1])


def fa_of_peak(A):
    """FA of diag(1, 1, 1 + A)."""
    return A / np.sqrt(2 + (1 + A) ** 2)


FA_ISO = 0.3
FA_R = math.sqrt(-2 * 0.3 ** 2 * math.log(brentq(lambda A: fa_of_peak(A) - FA_ISO, 0, 2) / 2))


# elliptic cylinder x^2/a^2 + y^2/b^2 = 1: its larger curvature K1 (that of the ellipse,
# K2 = 0) has its maxima along d1 on the lines x = +-a, y = 0 (the crease lines)
CYL_A, CYL_B = 0.6, 0.35


def gshell(p):
    return np.exp(-sphere_dist(p) ** 2 / (2 * 0.12 ** 2))


def gtube(p):
    return np.exp(-dist_circle(p) ** 2 / (2 * 0.12 ** 2))


# Masks: a Gaussian's Newton step -H^-1 grad F shrinks like s^2/r in its tails (critical points
# "at infinity"), so critical points are masked to F >= 0.05; ridges of a Gaussian shell or tube
# are masked inside its inflection (F >= 0.7), where the step is no longer a ridge step.
# feature: (data, oblique grid too, particle seeds, program inputs, distance to the feature or
#           None for points, closed-feature size (length or area) or None)
CASES = {
    "iso": (lambda p: np.linalg.norm(p, axis=-1), False, 300, ["-isoval", "0.5"], sphere_dist, None),
    "critical": (blobs, False, 3000, ["-sfs", "1", "-fMaskTh", "0.05"], None, None),
    "maxima": (blobs, False, 3000, ["-sfs", "1"], None, None),
    "ridge_surface": (gshell, True, 300, ["-fMaskTh", "0.7"], sphere_dist, 4 * math.pi * 0.25),
    "valley_surface": (lambda p: -gshell(p), False, 300, ["-fMaskTh", "0.7"], sphere_dist, 4 * math.pi * 0.25),
    "ridge_line": (gtube, True, 300, ["-fMaskTh", "0.7"], dist_circle, 2 * math.pi * 0.5),
    "valley_line": (lambda p: -gtube(p), False, 300, ["-fMaskTh", "0.7"], dist_circle, 2 * math.pi * 0.5),
    "mode_ridge_line": (lambda p: -0.5 * (p[..., 0] ** 2 + p[..., 1] ** 2)
                        - 0.1 * (p[..., 0] ** 3 - 3 * p[..., 0] * p[..., 1] ** 2), True, 300, [], axis_dist, None),
    "crease_line": (lambda p: -(p[..., 0] ** 2 / CYL_A ** 2 + p[..., 1] ** 2 / CYL_B ** 2), True, 300,
                    ["-isoval", "-1"], lambda p: np.hypot(np.abs(p[..., 0]) - CYL_A, p[..., 1]), None),
    "q_ridge_line": (burgers, True, 300, [], axis_dist, None),
    "sujudi_haimes": (lambda p: burgers(p, z0=2.0), True, 1000, [], axis_dist, None),
    "fa_iso": (diag_tensor(lambda p: (ones(p), ones(p), 1 + 2 * np.exp(-np.sum(p ** 2, -1) / (2 * 0.3 ** 2)))),
               False, 300, ["-isoval", str(FA_ISO)], lambda p: sphere_dist(p, FA_R), 4 * math.pi * FA_R ** 2),
    "fa_ridge_surface": (diag_tensor(lambda p: (ones(p), ones(p), 1 + 2 * np.exp(-p[..., 2] ** 2 / (2 * 0.15 ** 2)))),
                         True, 300, ["-fMaskTh", "0.3"], lambda p: np.abs(p[..., 2]), None),
    "fa_ridge_line": (diag_tensor(lambda p: (ones(p), ones(p),
                                             1 + 2 * np.exp(-axis_dist(p) ** 2 / (2 * 0.15 ** 2)))),
                      True, 300, ["-fMaskTh", "0.3"], axis_dist, None),
    "fa_maximal_line": (diag_tensor(lambda p: (ones(p), 1.3 * ones(p),
                                               1.6 + 2 * np.exp(-axis_dist(p) ** 2 / (2 * 0.15 ** 2)))),
                        True, 300, ["-fMaskTh", "0.3"], axis_dist, None),
    "fa_minimal_surface": (diag_tensor(lambda p: (1 + 0.3 * np.exp(-p[..., 0] ** 2 / (2 * 0.15 ** 2)),
                                                  1.5 * ones(p), 2.5 * ones(p))),
                           False, 300, [], lambda p: np.abs(p[..., 0]), None),
}


def test_generated_programs_are_up_to_date():
    sys.path.insert(0, str(FEATURES_DIR))
    import generate
    for name, text in generate.programs().items():
        assert (FEATURES_DIR / name).read_text() == text, f"{name}: run programs/features/generate.py"
    assert len(generate.programs()) == 2 * len(CASES)


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """Every renderer (float) and particle system (--double), compiled two at a time."""
    d = tmp_path_factory.mktemp("features")

    def build(stem: str) -> tuple[str, str]:
        cmd = [sys.executable, "-m", "dcc", str(FEATURES_DIR / f"{stem}.diderot"), "-o", str(d / stem)]
        if stem.startswith("particles_"):
            cmd.append("--double")
        r = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, check=False)
        return stem, r.stderr if r.returncode else ""
    stems = [f"{k}_{n}" for n in CASES for k in ("render", "particles")]
    with ThreadPoolExecutor(2) as pool:
        errors = [e for e in pool.map(build, stems) if e[1]]
    assert not errors, errors
    nrrd.write(str(d / "cmap.nrrd"), np.ones((3, 8), np.float32),
               {"kinds": ["3-vector", "domain"], "spacings": [np.nan, 1 / 7.0]}, index_order="F")
    return d


def volume(d, name: str, oblique: bool):
    path = d / f"{name}{'-oblique' if oblique else ''}.nrrd"
    if not path.exists():
        rot = synth.OBLIQUE_ROTATION if oblique else None
        synth.write_nrrd(synth.sample(CASES[name][0], SHAPE, H, rot, (0, 0, 0)), path)
    return path


def run(exe, *args):
    r = subprocess.run([str(exe), *map(str, args)], capture_output=True, text=True, timeout=300, check=False)
    assert r.returncode == 0, r.stderr
    return r


def grids():
    return [(n, ob) for n, c in CASES.items() for ob in ((False, True) if c[1] else (False,))]


@pytest.mark.parametrize("name,oblique", grids())
def test_particles_converge_onto_the_feature(built, name, oblique):
    _, _, nseeds, args, dist, size = CASES[name]
    vol = volume(built, name, oblique)
    seeds = built / f"seeds-{name}-{oblique}.nrrd"
    points.write_seeds(vol, seeds, nseeds, double=True)
    out = built / f"pos-{name}-{oblique}.nrrd"
    run(built / f"particles_{name}", "-vol", vol, "-ipos", seeds, "-tipd", 0.1, "-fsEps", 0.05,
        "-fStrTh", 0.01, "-o", out, *args)
    x = points.read_points(out)[0]
    if dist is None:                 # 0-D features: each particle at an analytic critical point
        cps = blob_critical_points()
        d = np.min(np.linalg.norm(x[:, None] - cps[None], axis=-1), axis=1) / H
        assert d.max() < TOL, d.max()
        hit = {int(i) for i in np.argmin(np.linalg.norm(x[:, None] - cps[None], axis=-1), axis=1)}
        assert hit == ({0, 1, 2} if name == "critical" else {0, 1})   # maxima only: no saddle
        return
    assert len(x) > 10
    d = dist(x) / H
    tol = 0.0333 + 0.002 if name == "iso" else TOL           # bspln3's smoothing, see the docstring
    assert d.max() < tol, d.max()
    nn, _ = cKDTree(x).query(x, 2)
    assert nn[:, 1].std() / nn[:, 1].mean() < 0.1
    if size is not None:
        per = 0.1 if "line" in name else math.sqrt(3) / 2 * 0.1 ** 2
        assert abs(len(x) * per / size - 1) < 0.15, (len(x), size / per)


def rays(eye, res, fov, near, far, step=0.002):
    """Sample points along the orthographic rays of Appendix A's camera (look-at 0, up +z)."""
    eye = np.asarray(eye, float)
    n = unit(-eye)
    u = unit(np.cross(n, [0, 0, 1]))
    v = np.cross(n, u)
    dist = np.linalg.norm(eye)
    vmax = math.tan(math.radians(fov) / 2) * dist
    uu = np.interp(np.arange(res), [-0.5, res - 0.5], [-vmax, vmax])
    orig = eye + uu[None, :, None] * u + uu[:, None, None] * v        # [vi, ui]
    ts = np.arange(near + dist, far + dist, step)
    return orig[..., None, :] + ts[:, None] * n


def renderer_args(args):
    """The renderers have no particle-system inputs (-sfs: system-wide step)."""
    return [a for i, a in enumerate(args) if a != "-sfs" and (i == 0 or args[i - 1] != "-sfs")]


@pytest.mark.parametrize("name", sorted(CASES))
def test_renderer_opacity_peaks_at_the_feature(built, name):
    _, _, _, args, dist, _ = CASES[name]
    vol = volume(built, name, False)
    res, fov, eye = 40, 30, (2.2, 1.6, 1.2)
    out = built / f"img-{name}.nrrd"
    run(built / f"render_{name}", "-vol", vol, "-cmap", built / "cmap.nrrd", "-camEye", *eye, "-camAt", 0, 0, 0,
        "-camUp", 0, 0, 1, "-camNear", -1, "-camFar", 1, "-camFOV", fov, "-camOrtho", "true", "-iresU", res,
        "-iresV", res, "-rayStep", 0.005, "-refStep", 0.01, "-thick", THICK, "-fStrTh", 0.01, "-maxAlpha", 1,
        "-isoval", 0.5, *renderer_args(args), "-o", out)
    alpha = nrrd.read(str(out), index_order="C")[0][..., 3]
    P = rays(eye, res, fov, -1, 1)
    if dist is None:
        cps = blob_critical_points()
        if name == "maxima":
            cps = cps[:2]
        dist = lambda p: np.min(np.linalg.norm(p[..., None, :] - cps, axis=-1), axis=-1)
    d = dist(P.reshape(-1, 3)).reshape(P.shape[:3])
    box = np.abs(P).max(-1)              # the data cover |x| < 0.975, c4hexic probes |x| < 0.875
    near = np.where(box < 0.8, d, np.inf).min(-1) < THICK / 2
    far = np.where(box < 0.9, d, np.inf).min(-1) > 3 * THICK
    assert near.sum() >= 1 and (near | far).sum() > res * res / 4
    assert alpha[near].min() > 0.5, (alpha[near].min(), int((alpha[near] <= 0.5).sum()))
    if far.any():
        assert alpha[far].max() < 0.02, (alpha[far].max(), int((alpha[far] >= 0.02).sum()))
