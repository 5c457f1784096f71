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


TWO = ("strand s(int i) {\n  output real a = real(i);\n  output real b = 2.0*real(i);\n"
       "  update { stabilize; }\n}\ninitially [ s(i) | i in 0..3 ];\n")


def test_outputs_to_special_files_are_streamed_not_replaced(compile_program, tmp_path):
    """-o /dev/null writes into the device (never replaces it, even as root); a FIFO
    gets the data; a symbolic link is followed (its target is written, the link
    stays); /dev/full is a write error, exit 1."""
    import os
    import stat
    import threading
    exe = compile_program(TWO, "two")
    exe.run("-o-a", "/dev/null", "-o-b", "b.nrrd")
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)
    target = tmp_path / "target.nrrd"
    target.write_text("old")
    (tmp_path / "link.nrrd").symlink_to(target)
    exe.run("-o-a", "link.nrrd", "-o-b", "b.nrrd")
    assert (tmp_path / "link.nrrd").is_symlink()
    assert list(exe.output("target.nrrd")) == [0.0, 1.0, 2.0, 3.0]
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    got = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_bytes()))
    reader.start()
    exe.run("-o-a", "fifo", "-o-b", "b.nrrd")
    reader.join(10)
    assert got and got[0].startswith(b"NRRD0004") and got[0].endswith(np.arange(4, dtype="<f4").tobytes())
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)
    if os.path.exists("/dev/full"):
        r = exe.run("-o-a", "a.nrrd", "-o-b", "/dev/full", check=False)
        assert "/dev/full" in one_line_error(r) and "No space left" in r.stderr
        assert not (tmp_path / "a.nrrd").exists()     # a.nrrd was written first, then removed
        assert stat.S_ISCHR(os.stat("/dev/full").st_mode)
