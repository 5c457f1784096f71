"""The Fig. 2 ray-caster oracle: lockstep marching equals a plain per-ray loop,
camera geometry puts silhouettes and off-centre objects where projection says."""

import math

import numpy as np
import pytest

from dcc.data import synth
from tests.oracles.probe_np import inside, probe, world_transform
from tests.oracles.raycast_np import camera_basis, ray_distances, render

SPHERE_CAM = {"camEye": (1.0, -5.0, 2.0), "camDepth": 2.5, "camFOV": 15.0, "rayStep": 0.01, "thick": 0.05, "v0": 0.5}


def _one_ray(data, M, t, ui: int, vi: int, cam: dict, imgRes: int) -> list[float]:
    """Fig. 2's strand, transcribed statement by statement for one ray."""
    eye = np.asarray(cam["camEye"], float)
    dist = math.sqrt(float(eye @ eye))
    camN = -eye / dist
    camU = np.cross(camN, [0.0, 0.0, 1.0])
    camU = camU / math.sqrt(float(camU @ camU))
    camV = np.cross(camN, camU)
    near, far = dist - cam["camDepth"] / 2, dist + cam["camDepth"] / 2
    uv_max = math.tan(cam["camFOV"] * math.pi / 360) * dist
    ray_u = -uv_max + (ui + 0.5) / imgRes * (2 * uv_max)  # lerp(-UVmax, UVmax, -0.5, ui, imgRes-0.5)
    ray_v = -uv_max + (vi + 0.5) / imgRes * (2 * uv_max)
    ray_vec = camN + (ray_u * camU + ray_v * camV) / dist
    rayN, gray, tt = near - cam["rayStep"], 0.0, 1.0
    while True:
        rayN += cam["rayStep"]
        if rayN > far:
            q = 1 - tt if tt < 1 else 1.0
            return [gray / q, gray / q, gray / q, 1 - tt]
        pos = (eye + rayN * ray_vec)[None]
        if not inside(data, M, t, 2, pos)[0]:
            continue
        f, g = probe(data, M, t, "bspln3", pos)[0], probe(data, M, t, "bspln3", pos, 1)[0]
        if math.sqrt(float(g @ g)) == 0:
            continue
        step = (cam["v0"] - f) * g / float(g @ g)
        aa = min(max(1.5 * (1 - math.sqrt(float(step @ step)) / cam["thick"]), 0.0), 1.0)
        if aa == 0:
            continue
        gg = (step[2] / math.sqrt(float(step @ step))) ** 2
        gray += tt * aa * (0.2 + 0.8 * gg)
        tt *= 1 - aa


@pytest.fixture(scope="module")
def mobius_small() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    vol = synth.mobius()
    M, t = world_transform(vol.directions, vol.origin)
    cam = {k: v for k, v in vars(synth.MOBIUS_CAMERA).items()}
    img = render(vol.data, M, t, imgRes=16, **cam)
    return vol.data.astype(np.float64), M, t, img


def test_lockstep_matches_per_ray_loop(mobius_small) -> None:
    data, M, t, img = mobius_small
    cam = dict(vars(synth.MOBIUS_CAMERA))
    assert img.shape == (16, 16, 4)
    for vi, ui in [(8, 3), (5, 10), (12, 7), (0, 0), (8, 8), (10, 12)]:
        np.testing.assert_allclose(img[vi, ui], _one_ray(data, M, t, ui, vi, cam, 16), rtol=0, atol=1e-12)


def test_mobius_image_is_framed(mobius_small) -> None:
    alpha = mobius_small[3][..., 3]
    assert alpha.max() > 0.99 and np.all(alpha >= 0) and np.all(alpha <= 1)
    edge = np.concatenate([alpha[0], alpha[-1], alpha[:, 0], alpha[:, -1]])
    assert edge.max() == 0.0  # the strip lies inside the frame
    assert 0.2 < (alpha > 0.5).mean() < 0.8


def _pixel_of(point: np.ndarray, cam: dict, imgRes: int) -> tuple[float, float]:
    """Continuous (ui, vi) of the ray through a world point (inverse of lines 23-26)."""
    eye = np.asarray(cam["camEye"], float)
    dist = np.linalg.norm(eye)
    camN, camU, camV = camera_basis(eye)
    d = point - eye
    d = d / (d @ camN)
    uv_max = np.tan(cam["camFOV"] * np.pi / 360) * dist
    u, v = dist * (d @ camU), dist * (d @ camV)
    return (u + uv_max) / (2 * uv_max) * imgRes - 0.5, (v + uv_max) / (2 * uv_max) * imgRes - 0.5


def test_sphere_silhouette_and_position() -> None:
    center = np.array([0.3, 0.2, -0.25])
    vol = synth.sphere((36, 36, 36), 0.05, center=center)
    M, t = world_transform(vol.directions, vol.origin)
    img = render(vol.data, M, t, imgRes=32, **SPHERE_CAM)
    alpha = img[..., 3]
    eye = np.asarray(SPHERE_CAM["camEye"])
    camN, camU, camV = camera_basis(eye)
    # distance from the sphere centre to each pixel's ray line
    coord = (np.arange(32) + 0.5) / 32 * 2 - 1
    uv_max = np.tan(SPHERE_CAM["camFOV"] * np.pi / 360) * np.linalg.norm(eye)
    rays = camN + (uv_max * (coord[None, :, None] * camU + coord[:, None, None] * camV)) / np.linalg.norm(eye)
    rays = rays / np.linalg.norm(rays, axis=-1, keepdims=True)
    rel = center - eye
    miss = np.linalg.norm(rel - (rays @ rel)[..., None] * rays, axis=-1)
    assert np.all(alpha[miss < 0.5 - 0.03] > 0.99)
    assert np.all(alpha[miss > 0.5 + 0.06] == 0)
    pu, pv = _pixel_of(center, SPHERE_CAM, 32)
    assert pu > 20 and pv > 17  # right of and below the image centre
    assert alpha[round(pv), round(pu)] > 0.99
    assert alpha[round(31 - pv), round(31 - pu)] == 0


def test_camera_basis_is_right_handed_with_v_down() -> None:
    camN, camU, camV = camera_basis((4.0, 6.0, 6.0))
    np.testing.assert_allclose(np.cross(camU, camV), camN, atol=1e-15)
    assert camV[2] < 0  # V points down
    np.testing.assert_allclose([camN @ camU, camN @ camV, camU @ camV], 0, atol=1e-15)


def test_flat_volume_gives_transparent_black() -> None:
    data = np.full((20, 20, 20), 0.7)
    M, t = np.eye(3) * 10, np.full(3, 9.5)
    img = render(data, M, t, camEye=(0, -3, 0.5), camDepth=2, camFOV=20, imgRes=4, rayStep=0.05, thick=0.1, v0=0.5)
    np.testing.assert_array_equal(img, 0.0)


def test_ray_distances_follow_repeated_addition() -> None:
    d = ray_distances((0.0, 3.0, 4.0), 2.0, 0.1)
    assert d[0] == 4.0 and d[-1] <= 6.0 and d[-1] + 0.1 > 6.0
    np.testing.assert_allclose(np.diff(d), 0.1, atol=1e-12)
