"""Synthetic volumes: the Möbius volume's documented shape and features, analytic
fixtures (sphere, torus, polynomial) and the NRRD writer's header."""

from pathlib import Path

import nrrd
import numpy as np
import pytest
from scipy import ndimage

from dcc.data import synth
from tests.oracles.probe_np import load_nrrd_world, probe, probe_derivs, world_transform

H = synth.MOBIUS_SPACING


@pytest.fixture(scope="module")
def mob() -> synth.Volume:
    return synth.mobius()


def test_mobius_shape_extent_and_range(mob: synth.Volume) -> None:
    assert mob.data.shape == (64, 64, 32) and mob.data.dtype == np.float32
    np.testing.assert_array_equal(mob.directions, np.eye(3) * H)
    pos = mob.world_positions()
    for axis, (lo, hi) in enumerate(synth.MOBIUS_EXTENT):  # cell-centred samples tile the box
        assert pos[..., axis].min() == lo + H / 2 and pos[..., axis].max() == hi - H / 2
    assert mob.data.min() >= 0 and 0.97 < mob.data.max() <= 1.0
    faces = [mob.data[[0, -1]], mob.data[:, [0, -1]], mob.data[:, :, [0, -1]]]
    assert max(f.max() for f in faces) < 0.1 * synth.MOBIUS_ISOVALUE  # little at the border


def test_mobius_has_seven_maxima_at_blob_centres(mob: synth.Volume) -> None:
    peaks = (mob.data == ndimage.maximum_filter(mob.data, size=3)) & (mob.data > 0.5)
    where = mob.world_positions()[peaks]
    centres = synth.mobius_blob_centers()
    dist = np.linalg.norm(where[:, None] - centres[None], axis=-1)
    assert dist.min(axis=1).max() < H  # every sample maximum is next to a blob centre
    assert dist.min(axis=0).max() < H  # every blob centre has a sample maximum next to it
    assert len(where) <= 14  # z = 0 lies between samples: at most a tied pair per blob
    M, t = world_transform(mob.directions, mob.origin)
    grad, hess = probe_derivs(mob.data, M, t, "bspln3", centres, max_deriv=2)[1:]
    assert np.abs(grad).max() < 0.02 * np.abs(probe(mob.data, M, t, "bspln3", centres + 0.05, 1)).max()
    assert np.all(np.linalg.eigvalsh(hess) < 0)  # the reconstructed field peaks there too


def test_mobius_midsurface_is_a_ridge_surface(mob: synth.Volume) -> None:
    M, t = world_transform(mob.directions, mob.origin)
    theta = 2 * np.pi * (np.arange(7) + 0.5) / 7  # half-way between blobs
    s, R = 0.1, np.linalg.norm(synth.mobius_blob_centers()[0])
    radial = np.stack([np.cos(theta), np.sin(theta), np.zeros(7)], -1)
    across = np.cos(theta / 2)[:, None] * radial + np.sin(theta / 2)[:, None] * [0, 0, 1]
    normal = -np.sin(theta / 2)[:, None] * radial + np.cos(theta / 2)[:, None] * [0, 0, 1]
    x = R * radial + s * across
    grad, hess = probe_derivs(mob.data, M, t, "bspln3", x, max_deriv=2)[1:]
    evals, evecs = np.linalg.eigh(hess)
    e2 = evecs[:, :, 0]  # most negative eigenvalue
    assert np.all(evals[:, 0] < -20) and np.all(evals[:, 0] < 5 * evals[:, 1])
    assert np.all(np.abs(np.sum(e2 * normal, axis=1)) > 0.99)
    ridge_step = np.abs(np.sum(grad * e2, axis=1) / evals[:, 0])  # Newton step to the ridge
    assert np.all(ridge_step < 0.2 * H)


def test_mobius_isovalue_separates_band_from_background(mob: synth.Volume) -> None:
    M, t = world_transform(mob.directions, mob.origin)
    theta = 2 * np.pi * (np.arange(7) + 0.5) / 7
    R = np.linalg.norm(synth.mobius_blob_centers()[0])
    core = R * np.stack([np.cos(theta), np.sin(theta), np.zeros(7)], -1)
    assert np.all(probe(mob.data, M, t, "bspln3", core) > synth.MOBIUS_ISOVALUE + 0.05)
    assert np.all(probe(mob.data, M, t, "bspln3", 0.3 * core) < 0.1 * synth.MOBIUS_ISOVALUE)


def _iso_radius(vol: synth.Volume, kernel: str, r0: float, centre: np.ndarray, dirs: np.ndarray) -> np.ndarray:
    """Radius along each direction where the probed field crosses r0 (bisection)."""
    M, t = world_transform(vol.directions, vol.origin)
    lo, hi = np.full(len(dirs), 0.5 * r0), np.full(len(dirs), 1.5 * r0)
    for _ in range(45):
        mid = (lo + hi) / 2
        below = probe(vol.data, M, t, kernel, centre + dirs * mid[:, None]) < r0
        lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
    return lo


@pytest.mark.parametrize("rotation", [None, synth.OBLIQUE_ROTATION], ids=["axis", "oblique"])
def test_sphere_isosurface_radius(rotation) -> None:
    h, r0, centre = 0.05, 0.6, np.array([0.1, -0.05, 0.02])
    vol = synth.sphere((40, 40, 40), h, rotation, centre)
    dirs = np.random.default_rng(7).normal(size=(60, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    # bspln3 blurs by variance h^2/3 per axis: F ~ |x| + h^2/(3|x|)
    np.testing.assert_allclose(_iso_radius(vol, "bspln3", r0, centre, dirs), r0 - h**2 / (3 * r0), atol=1e-4)
    np.testing.assert_allclose(_iso_radius(vol, "c4hexic", r0, centre, dirs), r0, atol=2e-5)


def test_torus_values_and_isosurface() -> None:
    vol = synth.torus((56, 56, 48), rotation=synth.OBLIQUE_ROTATION)
    pos = vol.world_positions()
    expect = np.hypot(np.hypot(pos[..., 0], pos[..., 1]) - 0.7, pos[..., 2])
    np.testing.assert_allclose(vol.data, expect, atol=1e-6)
    phi = np.linspace(0, 2 * np.pi, 9)[:-1]
    core = 0.7 * np.stack([np.cos(phi), np.sin(phi), np.zeros(8)], -1)
    up = np.tile([0.0, 0.0, 1.0], (8, 1))
    np.testing.assert_allclose(_iso_radius(vol, "c4hexic", 0.25, core, up), 0.25, atol=1e-4)


def test_polynomial_samples_exactly() -> None:
    coeffs = {(0, 0, 0): 1.0, (1, 1, 0): -2.0, (0, 0, 3): 0.5}
    vol = synth.polynomial(coeffs, (5, 6, 7), (0.1, 0.2, 0.3), synth.OBLIQUE_ROTATION, (1, 2, 3), np.float64)
    p = vol.world_positions()
    np.testing.assert_allclose(vol.data, 1 - 2 * p[..., 0] * p[..., 1] + 0.5 * p[..., 2] ** 3, atol=1e-13)
    np.testing.assert_allclose(p.reshape(-1, 3).mean(axis=0), [1, 2, 3], atol=1e-12)
    np.testing.assert_allclose(synth.eval_polynomial(coeffs, p[1, 2, 3], 2), [[0, -2, 0], [-2, 0, 0], [0, 0, 3 * p[1, 2, 3, 2]]])


def test_orientation_is_rotation_times_spacing() -> None:
    dirs, _ = synth.centered_orientation((3, 4, 5), (0.1, 0.2, 0.3), synth.OBLIQUE_ROTATION, (1, 1, 1))
    np.testing.assert_allclose(np.linalg.norm(dirs, axis=1), [0.1, 0.2, 0.3])
    np.testing.assert_allclose(dirs @ dirs.T, np.diag([0.01, 0.04, 0.09]), atol=1e-15)
    np.testing.assert_allclose(synth.OBLIQUE_ROTATION @ synth.OBLIQUE_ROTATION.T, np.eye(3), atol=1e-15)
    assert np.linalg.det(synth.OBLIQUE_ROTATION) == pytest.approx(1.0)


@pytest.mark.parametrize("encoding", ["gzip", "raw"])
def test_written_header(tmp_path: Path, mob: synth.Volume, encoding: str) -> None:
    path = tmp_path / "mob.nrrd"
    synth.write_nrrd(mob, path, encoding)
    data, header = nrrd.read(str(path), index_order="F")
    assert header["type"] == "float" and header["encoding"] == encoding
    assert header["space"] == "right-anterior-superior" and header["kinds"] == ["space"] * 3
    np.testing.assert_array_equal(header["space directions"], mob.directions)
    np.testing.assert_array_equal(header["space origin"], mob.origin)
    np.testing.assert_array_equal(data, mob.data)
    back, M, t = load_nrrd_world(path)
    np.testing.assert_allclose(M @ mob.origin + t, 0, atol=1e-12)
    assert back.shape == (64, 64, 32)


def test_vector_volume_header(tmp_path: Path) -> None:
    base = synth.sphere((5, 6, 7), 0.1)
    vec = synth.Volume(np.stack([base.data] * 3, -1), base.directions, base.origin)
    synth.write_nrrd(vec, tmp_path / "v.nrrd")
    text = (tmp_path / "v.nrrd").read_bytes().split(b"\n\n")[0].decode()
    assert "kinds: 3-vector space space space" in text
    assert "space directions: none (0.10000000000000001,0,0)" in text or "space directions: none (0.1,0,0)" in text
    mat = synth.Volume(np.zeros((5, 6, 7, 2, 2), np.float32), base.directions, base.origin)
    synth.write_nrrd(mat, tmp_path / "m.nrrd")
    assert nrrd.read_header(str(tmp_path / "m.nrrd"))["kinds"][0].lower() == "2d-matrix"
    with pytest.raises(ValueError, match="components"):
        synth.write_nrrd(synth.Volume(np.zeros((5, 6, 7, 5)), base.directions, base.origin), tmp_path / "bad.nrrd")
    with pytest.raises(ValueError, match="encoding"):
        synth.write_nrrd(base, tmp_path / "bad.nrrd", encoding="bzip2")
