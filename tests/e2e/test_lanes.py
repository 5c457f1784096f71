"""SIMD across strands (dcc/codegen_c/lanes.py) gives the one-strand code's bits.

Every renderer of programs/paper/ and programs/features/ that gets the lanes is
built twice, with the lanes (the default) and with --no-lanes
(one strand at a time, the code every other test checks against numpy oracles),
and must write byte-identical images: the lanes perform the same IEEE operations
in the same order.  The scenes shade many samples (fStrTh 0 for the Appendix A
style renderers) so that every branch of the update runs in some lanes and not
in others.  Also covered: double builds (4 lanes with AVX), the portable
(SSE2) builds (4 float lanes, 2 double lanes, 2 lanes where sums widen to
double), two threads, the step limit of
snapshots, strands that die, and a program the lanes do not cover (it keeps the
one-strand scheduler)."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import nrrd
import numpy as np
import pytest

from dcc.data import synth
from tests.e2e.conftest import ROOT, Compiled, dcc
from tests.e2e.test_features import CASES, SHAPE, H
from tests.e2e.test_float_accuracy import renderer_args, write_inputs

PAPER = ROOT / "programs" / "paper"
FEATURES = ROOT / "programs" / "features"
PAPER_RENDERERS = ("fig2", "sec41_critical", "sec41_ridge_surface", "sec41_ridge_line", "appA", "sec54_q",
                   "sec52_mode", "sec54_sh")
# the feature renderers of scalar images, the Q-criterion, Hessian mode and
# Sujudi-Haimes ones (c4hexic neighbourhoods of 216 and 648 values; the last two
# sum in double: 4 lanes with AVX2) and two of tensor images (FA: 1944 values);
# the crease lines' updates of more than 3,500 operations keep one strand at a
# time (dcc.codegen_c.lanes.MAX_LETS)
FEATURE_RENDERERS = ("critical", "iso", "maxima", "ridge_line", "ridge_surface", "valley_line", "valley_surface",
                     "q_ridge_line", "mode_ridge_line", "sujudi_haimes", "fa_iso", "fa_ridge_line")
RES = 48


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    d = tmp_path_factory.mktemp("lanes")
    write_inputs(d)
    return d


def build_pair(src, d, name, *extra):
    """(lanes executable, one-strand executable); the first must really use the lanes."""
    c_text = d / f"{name}.c"
    with ThreadPoolExecutor(2) as pool:         # the two builds at once
        runs = list(pool.map(lambda a: dcc(src, *a, *extra), [("-o", d / name, "--emit-c", c_text),
                                                              ("-o", d / f"{name}_1", "--no-lanes")]))
    for r in runs:
        assert r.returncode == 0, r.stderr
    assert "dcc_run_block_lanes" in c_text.read_text(), f"{name}: no lanes code"
    return Compiled(d / name, d), Compiled(d / f"{name}_1", d)


def same_outputs(pair, d, name, args, outputs=("o",)):
    imgs = []
    for exe, tag in zip(pair, ("lanes", "one")):
        flags = [x for o in outputs for x in (f"-{o}", f"{name}-{tag}-{o}.nrrd")]
        exe.run(*args, *flags)
        imgs.append([nrrd.read(str(d / f"{name}-{tag}-{o}.nrrd"))[0] for o in outputs])
    for a, b in zip(*imgs):
        assert a.shape == b.shape and a.dtype == b.dtype
        assert a.tobytes() == b.tobytes(), f"{name}: {np.sum(a != b)} values differ"
    return imgs[0]


@pytest.mark.parametrize("prog", PAPER_RENDERERS)
def test_paper_renderers_give_the_same_bits(inputs, prog):
    pair = build_pair(PAPER / f"{prog}.diderot", inputs, prog)
    (img,) = same_outputs(pair, inputs, prog, renderer_args(prog, RES) + ["-n", "2"])
    # a scene that shows the feature, so the comparison covers the shading branches
    assert np.mean(img[3] > 0.05) > 0.01, "the image is (nearly) empty"


@pytest.mark.parametrize("name", FEATURE_RENDERERS)
def test_feature_renderers_give_the_same_bits(inputs, name):
    vol = inputs / f"vol-{name}.nrrd"
    synth.write_nrrd(synth.sample(CASES[name][0], SHAPE, H, None, (0, 0, 0)), vol)
    pair = build_pair(FEATURES / f"render_{name}.diderot", inputs, f"render_{name}")
    extra = [a for i, a in enumerate(CASES[name][3]) if a != "-sfs" and (i == 0 or CASES[name][3][i - 1] != "-sfs")]
    args = ["-vol", vol, "-cmap", "cmap.nrrd", "-camEye", 2.2, 1.6, 1.2, "-camAt", 0, 0, 0, "-camUp", 0, 0, 1,
            "-camNear", -1, "-camFar", 1, "-camFOV", 30, "-camOrtho", "true", "-iresU", 40, "-iresV", 36,
            "-rayStep", 0.005, "-refStep", 0.01, "-thick", 0.04, "-fStrTh", 0, "-maxAlpha", 1,
            "-isoval", 0.5, *extra]
    (img,) = same_outputs(pair, inputs, f"render_{name}", args)
    assert np.sum(img[3] > 0.05) >= 3, "the image is empty"   # critical points, maxima: a few pixels


@pytest.mark.parametrize("prog,extra", [("fig2", ("--double",)), ("sec41_ridge_line", ("--double",)),
                                        ("fig2", ("--portable",)), ("appA", ("--double",)),
                                        ("sec41_ridge_line", ("--double", "--portable"))])
def test_double_and_portable_builds_give_the_same_bits(inputs, prog, extra):
    tag = prog + "".join(e.strip("-") for e in extra)
    pair = build_pair(PAPER / f"{prog}.diderot", inputs, tag, *extra)
    same_outputs(pair, inputs, tag, renderer_args(prog, RES))


def test_step_limit_of_snapshots(inputs):
    """-s N stops every strand after N steps and resumes it: the lanes must stop
    each lane at its own count and write the same intermediate states."""
    pair = build_pair(PAPER / "fig2.diderot", inputs, "fig2snap", "--snapshot")
    args = renderer_args("fig2", 24)
    for exe, tag in zip(pair, ("lanes", "one")):
        exe.run(*args, "-o", f"snap-{tag}.nrrd", "-s", 37, "-sp", f"snap-{tag}-")
    names = sorted(p.name.removeprefix("snap-lanes-") for p in inputs.glob("snap-lanes-*.nrrd"))
    assert len(names) >= 5, names
    for n in names:
        a = nrrd.read(str(inputs / f"snap-lanes-{n}"))[0]
        b = nrrd.read(str(inputs / f"snap-one-{n}"))[0]
        assert a.tobytes() == b.tobytes(), n
    a, b = (nrrd.read(str(inputs / f"snap-{t}.nrrd"))[0] for t in ("lanes", "one"))
    assert a.tobytes() == b.tobytes()


DYING = """
input int n = 37;
strand s(int i) {
  output real y = 0;
  int k = 0;
  real x = i;
  update {
    k += 1;
    if (i % 5 == 0 && k > i % 7) { die; }
    x = x * 0.5 + (1 if x > 3 else -2) + sqrt(|x|);
    if (k >= 3 + i % 11) { y = x + real(k); stabilize; }
  }
}
initially { s(i) | i in 0..n-1 };
"""


def test_strands_that_die_and_stabilize_at_different_steps(tmp_path):
    """Lanes finish at different steps and are refilled; dead strands leave the
    collection.  The oracle is the loop written in Python."""
    src = tmp_path / "dying.diderot"
    src.write_text(DYING)
    pair = build_pair(src, tmp_path, "dying", "--double")
    y = same_outputs(pair, tmp_path, "dying", [])[0]
    assert len(y) == 37 - 8
    want = []
    for i in range(37):
        x, k = float(i), 0
        while True:
            k += 1
            if i % 5 == 0 and k > i % 7:
                break
            x = x * 0.5 + (1 if x > 3 else -2) + np.sqrt(abs(x))
            if k >= 3 + i % 11:
                want.append(x + k)
                break
    assert np.allclose(y, want, rtol=1e-15, atol=0)


WIDE = """
input image(3)[] img = image("mobius.nrrd");
field#4(3)[] F = c4hexic ⊛ img;
field#2(3)[3,3] E = ∇⊗∇F - identity[3]*trace(∇⊗∇F)/3;
field#2(3)[] M = 3*sqrt(6)*det(E/|E|);
strand s(int i, int j) {
  output real m = 0;
  output real n = 0;
  vec3 x = [-0.6 + 0.04*i, -0.5 + 0.035*j, -0.3];
  int k = 0;
  update {
    k += 1;
    x += [0.013, -0.007, 0.021];
    if (!inside(x, F)) { stabilize; }
    if (|∇F(x)| > 0.5 && k % 3 == 0) { m += M(x); n += 1; }
    if (k > 20 + (i + j) % 7) { stabilize; }
  }
}
initially [ s(i, j) | j in 0..29, i in 0..29 ];
"""


@pytest.mark.parametrize("extra", [(), ("--portable",)])
def test_sums_widened_to_double(inputs, extra):
    """Sec. 5.2's mode (4th derivatives, c4hexic) is a formula evaluated in double:
    its probe's sums over x are widened as each lane reads its neighbourhood
    (dcc_sepdot_widen), and the update runs as many lanes as the target's vectors
    hold doubles (DCC_WIDE_LANES: 4 with AVX, 2 with SSE2).  Strands march a few
    steps, leave the volume or stop at different steps, and sum the mode where the
    gradient is large; each mode is in [-1, 1]."""
    src = inputs / "wide.diderot"
    src.write_text(WIDE)
    tag = "wide" + "".join(e.strip("-") for e in extra)
    pair = build_pair(src, inputs, tag, *extra)
    assert "#define DCC_WIDE_LANES" in (inputs / f"{tag}.c").read_text()
    m, n = same_outputs(pair, inputs, tag, [], outputs=("o-m", "o-n"))
    assert n.sum() > 300 and np.all(np.abs(m) <= n + 1e-6)
    assert np.any(np.abs(m) > 0.5 * n)


def test_program_the_lanes_do_not_cover_keeps_one_strand(tmp_path):
    """print in an update: the lanes would interleave the strands' lines."""
    src = tmp_path / "p.diderot"
    src.write_text("strand s(int i) { output real y = 0; update { print(i, \"\\n\"); y += 1; "
                   "if (y > 1) { stabilize; } } }\ninitially [s(i) | i in 0..2];\n")
    r = dcc(src, "-o", tmp_path / "p", "--emit-c", tmp_path / "p.c")
    assert r.returncode == 0, r.stderr
    assert "dcc_run_block_lanes" not in (tmp_path / "p.c").read_text()
    out = Compiled(tmp_path / "p", tmp_path).run("-o", "y.nrrd").stdout
    assert out == "0\n0\n1\n1\n2\n2\n"


OVERFLOW = """
strand s(int i) {
  output int y = 1;
  int k = 0;
  update {
    k += 1;
    y = y * (2 if i == 13 else 1);
    if (k > 40) { stabilize; }
  }
}
initially [s(i) | i in 0..19];
"""


def test_checked_int_error_names_its_strand(tmp_path):
    """Checked int arithmetic runs per lane: the overflow (2^30 * 2 at step 31) is
    reported for strand 13, as one strand at a time reports it, and no output is written."""
    src = tmp_path / "ov.diderot"
    src.write_text(OVERFLOW)
    for exe in build_pair(src, tmp_path, "ov"):
        r = exe.run("-o", "y.nrrd", check=False)
        assert r.returncode == 1
        assert "error in strand 13 " in r.stderr and "integer overflow in 1073741824 * 2" in r.stderr, r.stderr
        assert not (tmp_path / "y.nrrd").exists()
