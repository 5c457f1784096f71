"""Code for the host CPU (the default, -march=native) and `--portable` code give
bit-identical images: with -ffp-contract=off and no fast-math flags the C compiler
may use wider vectors but may not fuse (FMA) or reassociate floating-point
operations.  Checked on Fig. 2, Appendix A's isosurface renderer, the ridge-line
renderer (eigenvectors, runtime/src/eigen.c) and Appendix B's particles, float and
double."""

from __future__ import annotations

import numpy as np
import pytest

from dcc.codegen_c.build import cc, host_target
from dcc.data import points, synth
from tests.e2e.conftest import ROOT, Compiled, dcc
from tests.e2e.test_float_accuracy import renderer_args, write_inputs

PAPER = ROOT / "programs" / "paper"


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    d = tmp_path_factory.mktemp("portable")
    write_inputs(d)
    return d


def _build(d, prog: str, *extra: str) -> Compiled:
    exe = d / (prog + "".join(e.strip("-") for e in extra))
    r = dcc(PAPER / f"{prog}.diderot", "-o", exe, *extra)
    assert r.returncode == 0, r.stderr
    return Compiled(exe, d)


def test_host_target_is_detected():
    """On the machines dcc is tested on (gcc or clang on x86-64), -march=native works;
    its meaning is part of the cache key."""
    flags, meaning, tune = host_target(cc())
    assert flags == ("-march=native",) and tune == ("-mtune=generic",)
    assert "march" in meaning or "target-cpu" in meaning


@pytest.mark.parametrize("prog", ["fig2", "appA", "sec41_ridge_line"])
@pytest.mark.parametrize("double", [False, True])
def test_native_and_portable_renders_are_identical(inputs, prog, double):
    extra = ("--double",) if double else ()
    native, portable = _build(inputs, prog, *extra), _build(inputs, prog, *extra, "--portable")
    assert native.exe.read_bytes() != portable.exe.read_bytes()     # different machine code
    images = []
    for exe in (native, portable):
        out = f"{exe.exe.name}.nrrd"
        exe.run(*renderer_args(prog, 48), "-o", out, "-n", "2")
        images.append(exe.output(out))
    assert images[0].shape == (48, 48, 4) and np.isfinite(images[0]).all()
    assert (images[0] > 0).any()
    assert images[0].tobytes() == images[1].tobytes()


def test_native_and_portable_particles_are_identical(tmp_path):
    vol = tmp_path / "sphere.nrrd"
    synth.write_nrrd(synth.sphere(), vol)              # |x|: the isosurface 0.5 is a sphere
    points.write_seeds(vol, tmp_path / "ipos.nrrd", 200, seed=3, double=True)
    outs = []
    for extra in ((), ("--portable",)):
        exe = _build(tmp_path, "appB", "--double", *extra)
        out = f"pos{len(extra)}.nrrd"
        exe.run("-vol", "sphere.nrrd", "-ipos", "ipos.nrrd", "-isoval", "0.5", "-fStrTh", "0.01", "-tipd", "0.1", "-fsEps", "0.05",
                "-o", out, "-n", "2")
        outs.append(exe.output(out))
    r = np.linalg.norm(outs[0].reshape(-1, 3), axis=-1)
    assert len(r) > 100 and np.abs(r - 0.5).max() < 0.01   # on the sphere (B-spline shift 0.0017)
    assert outs[0].tobytes() == outs[1].tobytes()
