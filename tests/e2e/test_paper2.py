"""Every paper program in its 2.0 spelling (programs/paper2, made by convert.py) runs to
bitwise the same output files and the same stdout as the 1.0 original (programs/paper):
the renderers on the Möbius data at a small resolution, the particle systems on an
analytic sphere, D.1 on its default matrix, Appendix C on two vector volumes.
The 1.0 run is the oracle; each comparison also checks that the output is not trivial."""

from __future__ import annotations

import nrrd
import numpy as np
import pytest

from dcc.data import points, synth
from tests.e2e.conftest import ROOT, Compiled, dcc
from tests.e2e.test_float_accuracy import RENDERERS, renderer_args, write_inputs

PAPER, PAPER2 = ROOT / "programs" / "paper", ROOT / "programs" / "paper2"
RES = 20


def words(s: str) -> list[str]:
    return s.split()


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    d = tmp_path_factory.mktemp("paper2")
    write_inputs(d)
    synth.write_nrrd(synth.sphere(), d / "sphere.nrrd")
    points.write_seeds(d / "sphere.nrrd", d / "seeds.nrrd", 60, seed=3, double=True)
    rng = np.random.default_rng(5)
    p = 0.5 * rng.normal(size=(40, 3))
    points.write_points(p.astype(np.float32), d / "pts.nrrd", "raw")
    nrrd.write(str(d / "edg.nrrd"), np.array([0, 1, 2, 3], np.int32), {"encoding": "ascii"})
    nrrd.write(str(d / "tri.nrrd"), np.array([4, 5, 6], np.int32), {"encoding": "ascii"})
    for name, seed in (("A", 1), ("B", 2)):
        r = np.random.default_rng(seed)
        c = r.normal(size=(3, 4))
        vol = synth.sample(lambda x, c=c: np.stack([c[i, 0] + x @ c[i, 1:] + 0.3 * np.sin(2 * x[..., i])
                                                    for i in range(3)], axis=-1), (16, 16, 16), 0.1,
                           None, (0, 0, 0))
        synth.write_nrrd(vol, d / f"{name}.nrrd")
    return d


ARGS = {name: renderer_args(name, RES) for name in RENDERERS}
ARGS |= {
    "fig4": words("-vol sphere.nrrd -ipos seeds.nrrd -v0 0.5 -rad 0.15 -eps 0.01"),
    "appB": words("-vol sphere.nrrd -ipos seeds.nrrd -isoval 0.5 -fStrTh 0.01 -tipd 0.1 -fsEps 0.05"),
    "appD2": words("-ipos pts.nrrd -rad 0.4"),
    "appD3": words("-ipos pts.nrrd -edg edg.nrrd -tri tri.nrrd -img sphere.nrrd -crd 0.02 -drd 0.015 "
                   "-feat FEAT-ISO -camEye 3 2 1"),
    "appD1": [], "appC": words("-A A.nrrd -B B.nrrd"), "appC_hessian": words("-A A.nrrd -B B.nrrd"),
}
PRINTERS = {"appD2", "appD3"}  # their results are what they print
DOUBLE = {"fig4", "appB"}     # urnd() and the paper's step sizes want 64-bit reals (programs/paper/README)


def test_every_paper_program_is_run() -> None:
    assert set(ARGS) == {p.stem for p in PAPER.glob("*.diderot")}


def run(d, src, tag: str, name: str) -> tuple[bytes, str]:
    exe = d / f"{name}_{tag}"
    r = dcc(src, "-o", exe, *(["--double"] if name in DOUBLE else []))
    assert r.returncode == 0, r.stderr
    out = f"{name}_{tag}.nrrd"
    res = Compiled(exe, d).run(*ARGS[name], "-o", out, "-n", "2")
    return (d / out).read_bytes(), res.stdout


@pytest.mark.parametrize("name", sorted(ARGS))
def test_2_0_version_gives_the_same_bits(inputs, name) -> None:
    v2 = (PAPER2 / f"{name}.diderot").read_text(encoding="utf-8")
    assert v2.startswith("#version 2.0\n") and "initially" not in v2
    out1, text1 = run(inputs, PAPER / f"{name}.diderot", "v1", name)
    out2, text2 = run(inputs, PAPER2 / f"{name}.diderot", "v2", name)
    assert out1 == out2 and text1 == text2
    if name in PRINTERS:
        assert len(text1.splitlines()) >= 4, text1
    else:
        data = nrrd.read(str(inputs / f"{name}_v1.nrrd"))[0]
        assert data.size > 0 and np.isfinite(data).any() and np.any(data != 0), name
