"""bench/numpy_fig2.py (the speed baseline) renders what the Fig. 2 oracle renders."""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from dcc.data import synth
from tests.oracles.probe_np import load_nrrd_world
from tests.oracles.raycast_np import render

BENCH = Path(__file__).resolve().parents[2] / "bench" / "numpy_fig2.py"


@pytest.fixture(scope="module")
def bench():
    spec = importlib.util.spec_from_file_location("numpy_fig2", BENCH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def mobius_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("vol") / "mobius.nrrd"
    synth.write_nrrd(synth.mobius(), path)
    return path


def test_bench_matches_oracle(bench, mobius_file: Path) -> None:
    cam = dict(vars(synth.MOBIUS_CAMERA))
    ref = render(*load_nrrd_world(mobius_file), imgRes=24, **cam)
    np.testing.assert_allclose(bench.render(mobius_file, imgRes=24, dtype=np.float64, **cam), ref, atol=1e-12)
    np.testing.assert_allclose(bench.render(mobius_file, imgRes=24, **cam), ref, atol=2e-3)


def test_bench_flat_gather_equals_table(bench, mobius_file: Path) -> None:
    data, M, _ = bench.load_volume(mobius_file)
    xi = np.array([[10.3, 20.7, 5.5], [40.01, 33.9, 20.2]])
    table = bench.neighbourhood_table(data)
    assert bench.neighbourhood_table(data, budget_bytes=0) is None
    for a, b in zip(bench.probe_value_gradient(data, table, xi, M), bench.probe_value_gradient(data, None, xi, M)):
        np.testing.assert_array_equal(a, b)


def test_bench_weights_are_bspln3(bench) -> None:
    from tests.oracles.kernels_np import KERNELS

    f = np.linspace(0, 1, 11, endpoint=False)
    w, d = bench.bspln3_weights(f)
    offsets = np.arange(-1, 3)
    np.testing.assert_allclose(w, KERNELS["bspln3"](f[:, None] - offsets), atol=1e-15)
    np.testing.assert_allclose(d, KERNELS["bspln3"](f[:, None] - offsets, 1), atol=1e-15)
