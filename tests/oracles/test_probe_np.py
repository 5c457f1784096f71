"""The probe oracle against analytic truth: exact cubic reproduction, finite
differences, bounds (NaN / inside), vector images, NRRD world-space loading."""

from pathlib import Path

import nrrd
import numpy as np
import pytest

from dcc.data import synth
from tests.oracles.probe_np import (
    inside,
    load_nrrd_world,
    probe,
    probe_derivs,
    to_index,
    world_transform,
)

ORIENTATIONS = {
    "axis": (None, 0.1),
    "oblique": (synth.OBLIQUE_ROTATION, (0.1, 0.13, 0.08)),
}


def _random_cubic(seed: int) -> dict[tuple[int, int, int], float]:
    """All 20 monomials of total degree <= 3 with random coefficients."""
    rng = np.random.default_rng(seed)
    powers = [(i, j, k) for i in range(4) for j in range(4) for k in range(4) if i + j + k <= 3]
    return {p: float(rng.uniform(-1, 1)) for p in powers}


def _inside_points(vol: synth.Volume, s: int, n: int, seed: int) -> np.ndarray:
    """n random world points that pass the inside test for support s."""
    rng = np.random.default_rng(seed)
    M, t = world_transform(vol.directions, vol.origin)
    corner = vol.world_positions().reshape(-1, 3)
    lo, hi = corner.min(axis=0), corner.max(axis=0)
    pts = rng.uniform(lo, hi, size=(20 * n, 3))
    return pts[inside(vol.data, M, t, s, pts)][:n]


@pytest.mark.parametrize("orient", sorted(ORIENTATIONS))
def test_c4hexic_reproduces_cubic_value_gradient_hessian(orient: str) -> None:
    rotation, spacing = ORIENTATIONS[orient]
    coeffs = _random_cubic(1)
    vol = synth.polynomial(coeffs, (16, 17, 18), spacing, rotation, center=(0.2, -0.1, 0.3), dtype=np.float64)
    M, t = world_transform(vol.directions, vol.origin)
    x = _inside_points(vol, 3, 200, seed=2)
    assert len(x) == 200
    value, grad, hess = probe_derivs(vol.data, M, t, "c4hexic", x, max_deriv=2)
    for order, got in enumerate((value, grad, hess)):
        np.testing.assert_allclose(got, synth.eval_polynomial(coeffs, x, order), rtol=0, atol=1e-10)


def test_probe_matches_probe_derivs() -> None:
    vol = synth.sphere((12, 12, 12), 0.1, synth.OBLIQUE_ROTATION)
    M, t = world_transform(vol.directions, vol.origin)
    x = _inside_points(vol, 2, 10, seed=3)
    both = probe_derivs(vol.data, M, t, "bspln3", x, max_deriv=2)
    for order in range(3):
        np.testing.assert_array_equal(probe(vol.data, M, t, "bspln3", x, deriv=order), both[order])


def _central_difference(func, x: np.ndarray, h: float) -> np.ndarray:
    """Derivative tensor with the new world index appended last."""
    cols = []
    for a in range(3):
        e = np.zeros(3)
        e[a] = h
        cols.append((func(x + e) - func(x - e)) / (2 * h))
    return np.stack(cols, axis=-1)


@pytest.mark.parametrize("orient", sorted(ORIENTATIONS))
def test_bspln3_derivatives_match_finite_differences(orient: str) -> None:
    rotation, _ = ORIENTATIONS[orient]
    vol = synth.sample(lambda p: synth.mobius_field(p), (24, 24, 16), (0.07, 0.08, 0.06), rotation)
    M, t = world_transform(vol.directions, vol.origin)
    x = _inside_points(vol, 2, 100, seed=4)
    grad = probe(vol.data, M, t, "bspln3", x, deriv=1)
    hess = probe(vol.data, M, t, "bspln3", x, deriv=2)
    fd_grad = _central_difference(lambda p: probe(vol.data, M, t, "bspln3", p), x, 1e-5)
    fd_hess = _central_difference(lambda p: probe(vol.data, M, t, "bspln3", p, deriv=1), x, 1e-5)
    scale = np.abs(grad).max()
    np.testing.assert_allclose(grad, fd_grad, rtol=0, atol=1e-6 * scale)
    np.testing.assert_allclose(hess, fd_hess, rtol=0, atol=1e-5 * np.abs(hess).max())
    np.testing.assert_allclose(hess, np.swapaxes(hess, -1, -2), atol=1e-12 * np.abs(hess).max())


def test_tent_interpolates_samples_in_world_space() -> None:
    vol = synth.sphere((8, 9, 10), (0.1, 0.2, 0.15), synth.OBLIQUE_ROTATION, center=(1.0, 2.0, 3.0))
    M, t = world_transform(vol.directions, vol.origin)
    pos = vol.world_positions()[1:-1, 1:-1, 1:-1]
    np.testing.assert_allclose(to_index(M, t, vol.world_positions()[2, 3, 4]), [2, 3, 4], atol=1e-12)
    np.testing.assert_allclose(probe(vol.data, M, t, "tent", pos), vol.data[1:-1, 1:-1, 1:-1], atol=1e-6)


def test_inside_and_nan_outside_support() -> None:
    data = np.ones((10, 10, 10))
    M, t = np.eye(3), np.zeros(3)
    along = np.linspace(0.0, 9.0, 91)
    x = np.stack([along, np.full_like(along, 4.5), np.full_like(along, 4.5)], axis=-1)
    ins = inside(data, M, t, 2, x)
    np.testing.assert_array_equal(ins, (along > 1) & (along < 8))
    value = probe(data, M, t, "bspln3", x)
    in_support = (along >= 1) & (along < 8)  # floor(x) - 1 >= 0 and floor(x) + 2 <= 9
    np.testing.assert_array_equal(np.isfinite(value), in_support)
    np.testing.assert_allclose(value[in_support], 1.0)
    assert np.all(np.isnan(probe(data, M, t, "bspln3", x[~in_support], deriv=2)))
    assert np.isnan(probe(data, M, t, "bspln3", np.array([[np.nan, 4.0, 4.0]])))[0]


def test_vector_image_jacobian_has_derivative_index_last() -> None:
    comps = [{(1, 0, 0): 1.0, (0, 1, 1): 2.0}, {(0, 0, 2): 1.0}, {(1, 1, 1): 1.0, (0, 0, 0): 3.0}]
    parts = [synth.polynomial(c, (12, 12, 12), 0.1, synth.OBLIQUE_ROTATION, dtype=np.float64) for c in comps]
    data = np.stack([p.data for p in parts], axis=-1)
    M, t = world_transform(parts[0].directions, parts[0].origin)
    x = _inside_points(parts[0], 3, 20, seed=5)
    jac = probe(data, M, t, "c4hexic", x, deriv=1)
    assert jac.shape == (20, 3, 3)
    for c, coeffs in enumerate(comps):
        np.testing.assert_allclose(jac[:, c, :], synth.eval_polynomial(coeffs, x, 1), atol=1e-10)


def test_two_dimensional_image_with_ctmr_reproduces_quadratics() -> None:
    A = np.array([[0.1, 0.02], [-0.03, 0.12]])
    origin = np.array([0.5, -0.2])
    idx = np.stack(np.meshgrid(np.arange(10.0), np.arange(11.0), indexing="ij"), axis=-1)
    world = idx @ A.T + origin
    data = world[..., 0] ** 2 - 3 * world[..., 0] * world[..., 1] + world[..., 1]
    M, t = world_transform(A.T, origin)
    x = (np.array([[4.3, 5.6], [6.1, 2.7]])) @ A.T + origin
    value, grad, hess = probe_derivs(data, M, t, "ctmr", x, max_deriv=2)
    np.testing.assert_allclose(value, x[:, 0] ** 2 - 3 * x[:, 0] * x[:, 1] + x[:, 1], atol=1e-12)
    np.testing.assert_allclose(grad, np.stack([2 * x[:, 0] - 3 * x[:, 1], 1 - 3 * x[:, 0]], -1), atol=1e-12)
    np.testing.assert_allclose(hess, np.broadcast_to([[2.0, -3.0], [-3.0, 0.0]], (2, 2, 2)), atol=1e-10)


def test_load_nrrd_world_round_trip(tmp_path: Path) -> None:
    coeffs = {(1, 0, 0): 0.5, (0, 2, 0): -1.0, (0, 0, 3): 0.25}
    vol = synth.polynomial(coeffs, (14, 15, 16), (0.1, 0.12, 0.09), synth.OBLIQUE_ROTATION, (0.3, 0.1, -0.2))
    path = tmp_path / "poly.nrrd"
    synth.write_nrrd(vol, path)
    data, M, t = load_nrrd_world(path)
    M0, t0 = world_transform(vol.directions, vol.origin)
    np.testing.assert_allclose(M, M0, atol=1e-12)
    np.testing.assert_allclose(t, t0, atol=1e-12)
    np.testing.assert_array_equal(data, vol.data)
    x = _inside_points(vol, 3, 30, seed=6)
    np.testing.assert_allclose(probe(data, M, t, "c4hexic", x), synth.eval_polynomial(coeffs, x), atol=2e-6)


def test_load_vector_nrrd_moves_components_last(tmp_path: Path) -> None:
    base = synth.sphere((6, 7, 8), 0.2)
    vec = synth.Volume(np.stack([base.data, 2 * base.data, 3 * base.data], axis=-1), base.directions, base.origin)
    path = tmp_path / "vec.nrrd"
    synth.write_nrrd(vec, path, encoding="raw")
    raw, header = nrrd.read(str(path), index_order="F")
    assert raw.shape == (3, 6, 7, 8) and header["kinds"][0] == "3-vector"
    data, M, _ = load_nrrd_world(path)
    np.testing.assert_array_equal(data, vec.data)
    np.testing.assert_allclose(M, np.eye(3) / 0.2)


def test_load_nrrd_without_orientation_uses_spacings(tmp_path: Path) -> None:
    path = tmp_path / "plain.nrrd"
    nrrd.write(str(path), np.zeros((4, 5, 6), np.float32), {"spacings": [2.0, 4.0, 0.5]}, index_order="F")
    _, M, t = load_nrrd_world(path)
    np.testing.assert_allclose(M, np.diag([0.5, 0.25, 2.0]))
    np.testing.assert_allclose(t, 0.0)
