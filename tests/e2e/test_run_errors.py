"""Bad run-time input to a dcc executable: one line naming the input and the problem,
nonzero exit status, and no output file left behind."""

from __future__ import annotations

import numpy as np
import pytest

from dcc.data import synth
from tests.e2e.test_fig2 import fig2_text, render_args


@pytest.fixture(scope="module")
def fig2(tmp_path_factory):
    from tests.e2e.conftest import Compiled, dcc
    d = tmp_path_factory.mktemp("fig2")
    (d / "fig2.diderot").write_text(fig2_text())
    r = dcc(d / "fig2.diderot", "-o", d / "fig2")
    assert r.returncode == 0, r.stderr
    return Compiled(d / "fig2", d)


def one_line_error(r) -> str:
    assert r.returncode != 0
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, r.stderr
    return lines[0]


def test_missing_volume_file(fig2):
    r = fig2.run(*render_args("nope.nrrd", 8, "out.nrrd"), check=False)
    msg = one_line_error(r)
    assert "vol" in msg and "nope.nrrd" in msg
    assert not (fig2.workdir / "out.nrrd").exists()


def test_wrong_dimension_volume(fig2):
    import nrrd
    path = fig2.workdir / "flat.nrrd"
    nrrd.write(str(path), np.zeros((8, 8), np.float32))
    r = fig2.run(*render_args(path, 8, "out.nrrd"), check=False)
    msg = one_line_error(r)
    assert "vol" in msg and "dimension" in msg
    assert not (fig2.workdir / "out.nrrd").exists()


def test_truncated_volume(fig2):
    path = fig2.workdir / "cut.nrrd"
    synth.write_nrrd(synth.sphere(), path, encoding="raw")
    raw = path.read_bytes()
    path.write_bytes(raw[: len(raw) - 1000])
    msg = one_line_error(fig2.run(*render_args(path, 8, "out.nrrd"), check=False))
    assert "vol" in msg
    assert not (fig2.workdir / "out.nrrd").exists()


def test_missing_required_input_is_named(fig2):
    r = fig2.run("-vol", "x.nrrd", check=False)
    msg = one_line_error(r)
    for name in ("camEye", "imgRes", "thick"):
        assert name in msg


def test_unparsable_value(fig2):
    args = render_args("x.nrrd", 8)
    args[args.index("-imgRes") + 1] = "many"
    msg = one_line_error(fig2.run(*args, check=False))
    assert "imgRes" in msg


def test_help_lists_inputs_with_descriptions(fig2):
    r = fig2.run("-h")
    assert r.returncode == 0
    assert "camEye" in r.stdout and "Camera look-from point" in r.stdout
    assert "rayStep" in r.stdout and "Sampling distance on central ray" in r.stdout


def test_failed_output_leaves_no_partial_results(compile_program):
    exe = compile_program("strand s(int i) {\n  output real a = real(i);\n  output real b = 2.0*real(i);\n"
                          "  update { stabilize; }\n}\ninitially [ s(i) | i in 0..3 ];\n", "two")
    r = exe.run("-o-a", "a.nrrd", "-o-b", "no/such/dir/b.nrrd", check=False)
    assert "b.nrrd" in one_line_error(r)
    assert not (exe.workdir / "a.nrrd").exists()
    exe.run("-o-a", "a.nrrd", "-o-b", "b.nrrd")
    assert list(exe.output("b.nrrd")) == [0.0, 2.0, 4.0, 6.0]
