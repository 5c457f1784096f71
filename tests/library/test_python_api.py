"""The Python API (dcc.compile, worlds, inputs, outputs) against the executables.

Oracles: the executable's output files (the same arrays, bit for bit), the
physical facts (image shape and opacity range; particles on the sphere), and
the executable's own errors for the same mistakes."""

from __future__ import annotations

import pydoc
import struct
import threading
import time

import nrrd
import numpy as np
import pytest

import dcc
from dcc.data import synth
from tests.library.conftest import (
    APPB_ARGS,
    APPB_ISO,
    PAPER,
    RES,
    fig2_args,
    fig2_inputs,
)


def exe_output(exe, args, name="out.nrrd"):
    exe.run(*args, "-o", name)
    data, _ = nrrd.read(str(exe.workdir / name), index_order="C")
    return data


def fig2_world(prog, vol, **kw):
    w = prog.world(**kw)
    for k, v in fig2_inputs().items():
        setattr(w.inputs, k, v)
    w.inputs.vol = dcc.Image.load(vol)
    return w


def test_fig2_same_arrays_as_the_executable(fig2_prog, fig2_exe, data, tmp_path):
    w = fig2_world(fig2_prog, data["mobius"], workers=2)
    assert w.run() > 100
    rgba = w.outputs["rgba"]
    want = exe_output(fig2_exe, fig2_args(data["mobius"]))
    assert rgba.shape == (RES, RES, 4) and rgba.dtype == np.float32
    assert np.array_equal(rgba, want, equal_nan=True)
    assert np.all((rgba[..., 3] >= 0) & (rgba[..., 3] <= 1))
    w.outputs.write("rgba", tmp_path / "rgba.nrrd")
    assert (tmp_path / "rgba.nrrd").read_bytes() == (fig2_exe.workdir / "out.nrrd").read_bytes()
    assert (w.num_strands, w.num_stable, w.num_active) == (RES * RES, RES * RES, 0)
    assert w.workers == 2 and w.done


def test_image_from_memory_equals_the_file(fig2_prog, data):
    vol = synth.mobius()
    a = fig2_world(fig2_prog, data["mobius"])
    b = fig2_world(fig2_prog, data["mobius"])
    b.inputs.vol = dcc.Image(vol.data, origin=vol.origin, directions=vol.directions, index_order="F")
    a.run()
    b.run()
    assert np.array_equal(a.outputs.rgba, b.outputs.rgba, equal_nan=True)
    # C index order, float64 samples (rounded to float as the NRRD reader rounds them)
    c = fig2_world(fig2_prog, data["mobius"])
    c.inputs.vol = dcc.Image(np.asarray(vol.data, np.float64).transpose(2, 1, 0), origin=vol.origin,
                             directions=vol.directions)
    c.run()
    assert np.array_equal(a.outputs.rgba, c.outputs.rgba, equal_nan=True)


def test_stepping_and_inputs_start_the_world_over(fig2_prog, data):
    w = fig2_world(fig2_prog, data["mobius"], workers=1)
    assert w.step() == 1 and w.steps == 1
    assert w.run(limit=10) == 10 and w.steps == 11 and w.num_active == RES * RES
    st = w.state()
    assert st["rayN"].shape == (RES * RES,) and st["rgba"].shape == (RES * RES, 4)
    assert np.all(w.status() == dcc.ACTIVE)
    w.run()
    whole = fig2_world(fig2_prog, data["mobius"])
    whole.run()
    assert np.array_equal(w.outputs.rgba, whole.outputs.rgba, equal_nan=True)
    assert np.all(w.status() == dcc.STABLE)
    w.inputs.imgRes = 8                      # a new input: the next run starts over
    w.run()
    assert w.outputs.rgba.shape == (8, 8, 4) and w.num_strands == 64


def test_appB_same_arrays_as_the_executable(appB_prog, appB_exe, data, capsys):
    w = appB_prog.world(workers=2, vol=dcc.Image.load(data["sphere"]), ipos=str(data["seeds"]), isoval=APPB_ISO,
                        fStrTh=0.01, tipd=0.1, fsEps=0.05)
    w.run()
    pos = w.outputs["pos"]
    want = exe_output(appB_exe, ["-vol", data["sphere"], "-ipos", data["seeds"], *APPB_ARGS])
    assert pos.shape == want.shape and pos.dtype == np.float64 and len(pos) > 100
    assert np.array_equal(pos, want)
    assert np.abs(np.linalg.norm(pos, axis=1) - 0.5).max() < 0.003       # on the sphere
    assert "==== Stabilizing" in capsys.readouterr().out                 # the global block's print


def test_appB_watched_step_by_step(appB_prog, data, capsys):
    seeds, _ = nrrd.read(str(data["seeds"]), index_order="C")
    w = appB_prog.world(workers=1, vol=str(data["sphere"]), ipos=seeds, isoval=APPB_ISO, fStrTh=0.01,
                        tipd=0.1, fsEps=0.05)
    dist = []
    while not w.done:
        w.step()
        st = w.state()
        assert st["pos"].shape == (w.num_strands, 3) == (len(w.status()), 3)
        dist.append(np.abs(np.linalg.norm(st["pos"], axis=1) - 0.5).mean())
    assert len(dist) > 10 and dist[-1] < 0.003 < dist[0]
    assert np.all(w.status() == dcc.STABLE)
    whole = appB_prog.world(vol=str(data["sphere"]), ipos=str(data["seeds"]), isoval=APPB_ISO, fStrTh=0.01,
                            tipd=0.1, fsEps=0.05)
    whole.run()
    assert np.array_equal(whole.outputs.pos, w.outputs.pos)
    assert w.inputs.mabd == 0.75 and w.inputs.pcp == 5            # defaults read back
    capsys.readouterr()


def test_two_worlds_from_two_threads(fig2_prog, data):
    eyes = [(4.0, 6.0, 6.0), (-6.0, 4.0, 5.0)]
    alone = []
    for eye in eyes:
        w = fig2_world(fig2_prog, data["mobius"], workers=1)
        w.inputs.camEye = eye
        w.run()
        alone.append(w.outputs.rgba.copy())
    worlds = [fig2_world(fig2_prog, data["mobius"], workers=1) for _ in eyes]
    for w, eye in zip(worlds, eyes, strict=True):
        w.inputs.camEye = eye
    errors = []

    def go(w):
        try:
            w.run()
        except Exception as e:           # noqa: BLE001 - reported below
            errors.append(e)
    threads = [threading.Thread(target=go, args=(w,)) for w in worlds]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors
    for w, want in zip(worlds, alone, strict=True):
        assert np.array_equal(w.outputs.rgba, want, equal_nan=True)
    assert not np.array_equal(alone[0], alone[1], equal_nan=True)


def test_runs_release_the_gil(fig2_prog, data):
    """While one thread is inside run(), another keeps running Python."""
    w = fig2_world(fig2_prog, data["mobius"], workers=1)
    w.inputs.imgRes = 128
    started = threading.Event()

    def go():
        started.set()
        w.run()
    t = threading.Thread(target=go)
    t.start()
    started.wait()
    ticks = 0
    while t.is_alive():
        ticks += 1
        time.sleep(0.001)
    t.join()
    assert w.num_stable == 128 * 128
    assert ticks >= 20, ticks        # held GIL: the loop could not run during the render


def test_bad_inputs_raise_clear_exceptions(fig2_prog, data):
    w = fig2_prog.world()
    with pytest.raises(dcc.InputError, match=r"no input 'camEyes' \(its inputs: camEye, camDepth"):
        w.inputs.camEyes = (1, 2, 3)
    with pytest.raises(AttributeError):
        w.inputs["nope"] = 1
    with pytest.raises(dcc.InputError, match=r"input 'camEye' \(vec3\) expects 3 reals"):
        w.inputs.camEye = (1, 2)
    with pytest.raises(dcc.InputError, match=r"input 'camEye' \(vec3\) expects 3 reals"):
        w.inputs.camEye = "1 2 3"
    with pytest.raises(dcc.InputError, match=r"input 'imgRes' \(int\) expects an int"):
        w.inputs.imgRes = 2.5
    with pytest.raises(dcc.InputError, match=r"input 'thick' \(real\) expects a real number, got str"):
        w.inputs.thick = "0.1"
    with pytest.raises(dcc.InputError, match=r"input 'vol' \(image\(3\)\[\]\) expects .*dimension 3"):
        w.inputs.vol = dcc.Image(np.zeros((4, 4)))
    with pytest.raises(dcc.InputError, match=r"input 'vol'.*missing\.nrrd"):
        w.inputs.vol = "missing.nrrd"
    flat = data["dir"] / "flat.nrrd"
    nrrd.write(str(flat), np.zeros((8, 8), np.float32))
    with pytest.raises(dcc.InputError, match=r"input 'vol'.*has dimension 2, expected 3"):
        w.inputs.vol = str(flat)
    with pytest.raises(dcc.InputError, match=r"inputs 'camEye' \(vec3\), 'camDepth' \(real\).*not set"):
        w.run()
    with pytest.raises(dcc.RunError, match="run the world first"):
        w.outputs["rgba"]
    with pytest.raises(KeyError, match="no output 'rgb'"):
        w.outputs["rgb"]
    # the world survives all of it
    for k, v in fig2_inputs(res=6).items():
        setattr(w.inputs, k, v)
    w.inputs.vol = str(data["mobius"])
    w.run()
    assert w.outputs.rgba.shape == (6, 6, 4)
    assert np.allclose(w.inputs.camEye, (4, 6, 6)) and w.inputs.imgRes == 6


SEQ_OOB = """
input int off ("index offset") = 2;
input int{} idx ("indices");
strand s (int i) {
  output int v = 0;
  update { v = idx{i + off}; stabilize; }
}
initially { s(i) | i in 0 .. length(idx)-1 };
"""


def test_a_world_survives_a_run_time_error(tmp_path):
    src = tmp_path / "oob.diderot"
    src.write_text(SEQ_OOB)
    prog = dcc.compile(src)
    w = prog.world(idx=np.array([5, 6, 7, 8]))
    with pytest.raises(dcc.RunError, match=r"strand 2 .*index 4 is out of range for a sequence of length 4"):
        w.run()
    with pytest.raises(dcc.RunError, match="run failed"):
        w.outputs["v"]
    w.inputs.off = 0
    w.run()
    assert list(w.outputs.v) == [5, 6, 7, 8] and w.outputs.v.dtype == np.int32
    with pytest.raises(dcc.InputError, match=r"input 'idx' \(int\{\}\) expects .*shape \(n,\) of integers"):
        w.inputs.idx = [1.5, 2]


def test_no_leak_over_1000_cycles(fig2_prog):
    import resource  # noqa: F401 - Linux only, like the RSS read below
    vol = dcc.Image(np.linspace(0, 1, 16 ** 3, dtype=np.float32).reshape(16, 16, 16), spacing=0.125,
                    origin=(-1, -1, -1))

    def cycle():
        with fig2_prog.world(workers=1, vol=vol, **fig2_inputs(res=3)) as w:
            w.run()
            assert w.num_stable == 9

    def rss_kib():
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * 4
    for _ in range(200):
        cycle()
    before = rss_kib()
    for _ in range(1000):
        cycle()
    grown = rss_kib() - before
    assert grown < 4096, grown       # a leaked volume copy alone would be 16 MiB


def test_help_and_completion_show_the_inputs(fig2_prog):
    text = pydoc.render_doc(fig2_prog, renderer=pydoc.plaintext)
    assert "vec3 camEye: Camera look-from point" in text and "image(3)[] vol: data to render" in text
    w = fig2_prog.world()
    assert {"camEye", "vol", "imgRes"} <= set(dir(w.inputs))
    assert "Resolution on edge of square output image" in pydoc.render_doc(w.inputs, renderer=pydoc.plaintext)
    assert list(w.outputs) == ["rgba"]
    assert fig2_prog.inputs["camEye"].shape == (3,) and fig2_prog.inputs["vol"].kind == "image"


def png_size(b: bytes) -> tuple[int, int]:
    assert b[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", b[16:24])


def test_outputs_show_as_pictures(fig2_prog, appB_prog, data):
    w = fig2_world(fig2_prog, data["mobius"])
    w.run()
    assert png_size(w.outputs.rgba._repr_png_()) == (RES, RES)
    assert w.outputs.rgba[..., 0]._repr_png_() is None
    p = appB_prog.world(vol=str(data["sphere"]), ipos=str(data["seeds"]), isoval=APPB_ISO, fStrTh=0.01,
                        tipd=0.1, fsEps=0.05)
    p.run()
    assert png_size(p.outputs.pos._repr_png_()) == (320, 320)


def test_different_programs_side_by_side(fig2_prog, fig2_exe, data):
    double = dcc.compile(PAPER / "fig2.diderot", double=True)
    assert double.lib is not fig2_prog.lib and double.real == np.float64
    a, b = fig2_world(fig2_prog, data["mobius"]), fig2_world(double, data["mobius"])
    a.run()
    b.run()
    assert b.outputs.rgba.dtype == np.float64
    assert np.abs(b.outputs.rgba - a.outputs.rgba).max() < 1e-2
    # the float library still binds to its own (float) runtime
    assert np.array_equal(a.outputs.rgba, exe_output(fig2_exe, fig2_args(data["mobius"]), "side.nrrd"),
                          equal_nan=True)


def test_compile_reuses_the_cache(fig2_prog, monkeypatch):
    import dcc.driver

    def no_phases(*a, **k):
        raise AssertionError("compiled again")
    monkeypatch.setattr(dcc.driver, "compile_program", no_phases)
    again = dcc.compile(PAPER / "fig2.diderot")
    assert again.lib is fig2_prog.lib


def test_program_errors(tmp_path):
    bad = tmp_path / "bad.diderot"
    bad.write_text("input real x;\nstrand s(int i) { output real y = x + [1,2]; update { stabilize; } }\n"
                   "initially [ s(i) | i in 0..1 ];\n")
    with pytest.raises(dcc.ProgramError, match=r"bad\.diderot:2:\d+: error:"):
        dcc.compile(bad)
    with pytest.raises(FileNotFoundError):
        dcc.compile(tmp_path / "none.diderot")
    with pytest.raises(ValueError, match="not a C identifier"):
        dcc.compile(PAPER / "fig2.diderot", namespace="no-dash")
