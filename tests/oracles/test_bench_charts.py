"""bench/charts.py's data pipeline at tiny sizes: the probe program and its reader give
c4hexic's Hessian of a cubic at rounding level, the analytic truth's derivatives match
finite differences, and the advisor picks the cheapest record within the budget."""

import sys
from pathlib import Path

import numpy as np

from dcc.data import synth

BENCH = Path(__file__).resolve().parents[2] / "bench"
sys.path.insert(0, str(BENCH))

import charts
import charts_probe


def test_probe_program_reproduces_cubic(tmp_path):
    coeffs = {(3, 0, 0): 0.5, (1, 2, 0): -0.7, (0, 1, 1): 1.1, (0, 0, 2): 0.3, (0, 0, 0): 0.4}
    vol = synth.polynomial(coeffs, shape=(16, 16, 16), spacing=2.0 / 15)
    path = tmp_path / "cubic.nrrd"
    synth.write_nrrd(vol, path, encoding="raw")
    exe = charts_probe.build(tmp_path, "c4hexic", 2, True)
    import subprocess
    subprocess.run([str(exe), *charts_probe.args(path, 3, tmp_path)], check=True, cwd=tmp_path)
    x = charts_probe.read(tmp_path / "x.nrrd").reshape(-1, 3)
    want = synth.eval_polynomial(coeffs, x, deriv=2)
    got = charts_probe.read(tmp_path / "v.nrrd").reshape(want.shape)
    assert len(x) == charts_probe.GRID ** 3
    assert charts_probe.rel_rms(got, want) < 1e-5      # float32 samples, /h²: rounding level (bspln3: 1e-2)


def test_truth_derivatives_match_finite_differences():
    rng = np.random.default_rng(0)
    x = rng.uniform(-0.5, 0.5, (50, 3))
    eps = 1e-5
    for order in (1, 2):
        want = charts_probe.truth(x, order)
        for a in range(3):
            e = np.zeros(3)
            e[a] = eps
            fd = (charts_probe.truth(x + e, order - 1) - charts_probe.truth(x - e, order - 1)) / (2 * eps)
            assert np.max(np.abs(fd - want[..., a])) < 1e-6


def test_pareto_and_advice(tmp_path):
    recs = [{"ns": 10, "err": 1e-1}, {"ns": 20, "err": 1e-3}, {"ns": 30, "err": 1e-2}, {"ns": 40, "err": 1e-5}]
    assert [r["ns"] for r in charts.pareto(recs, "ns", "err")] == [10, 20, 40]
    probes = [dict(r, kernel=f"k{r['ns']}", precision="float", order="gradient", N=16, h=0.13) for r in recs]
    prog = tmp_path / "p.diderot"
    prog.write_text("input real rayStep (\"step\");\nfield#2(3)[] F = bspln3 ⊛ img;\nreal g = |∇F([0,0,0])|;\n")
    fronts = {"date": "today", "machine": "here", "probes": probes,
              "render": [{"program": "fig2", "kernel": "ctmr", "step": 0.01, "precision": "float",
                          "seconds": 1.0, "err": 5e-4, "res": 96}], "render_floor": {"fig2": 1e-4}}
    text = "\n".join(charts.advise(prog, 2e-3, fronts))
    assert "probes up to the gradient" in text and "k20, float: 20 ns/probe" in text
    assert "ctmr, rayStep 0.01, float" in text
