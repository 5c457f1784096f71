"""The library's dynamic-sequence outputs and snapshots (C API through dcc.api, and the
NS_..._write / NS_snapshot_<x> files against the executable's, byte for byte)."""

from __future__ import annotations

import numpy as np
import pytest

import dcc as dccapi
from tests.e2e.conftest import Compiled, dcc

PROG = """#version 2.0
strand P (int i) {
  output real x = real(i);
  output vec2[] steps = {};
  int n = 0;
  update {
    n += 1;
    x = 2.0 * x + 1.0;
    steps = steps @ [real(n), x];
    if (n == i) {
      if (i % 2 == 0) { stabilize; } else { die; }
    }
  }
}
create_collection { P(i) | i in 1..6 }
"""


def x_after(i: int, k: int) -> float:
    return 2.0 ** k * (i + 1) - 1


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    d = tmp_path_factory.mktemp("dynseq_lib")
    src = d / "ds.diderot"
    src.write_text(PROG)
    r = dcc(src, "-o", d / "ds", "--double", "--snapshot")
    assert r.returncode == 0, r.stderr
    return d, src


def test_dynseq_output_and_snapshots_from_python(built) -> None:
    d, src = built
    prog = dccapi.compile(src, double=True, snapshot=True)
    assert next(o for o in prog.description["outputs"] if o["name"] == "steps")["snapshot"] == "ds_snapshot_steps"
    w = prog.world(workers=2)
    w.run(limit=3)
    snap = w.snapshot()
    alive = [i for i in range(1, 7) if not (i % 2 == 1 and i <= 3)]
    np.testing.assert_array_equal(snap["x"], [x_after(i, min(3, i)) for i in alive])
    assert [s.tolist() for s in snap["steps"]] == [[[float(k), x_after(i, k)] for k in range(1, min(3, i) + 1)]
                                                    for i in alive]
    w.run()
    out = w.outputs["steps"]
    assert [s.tolist() for s in out] == [[[float(k), x_after(i, k)] for k in range(1, i + 1)] for i in (2, 4, 6)]
    # the library's files are the executable's, byte for byte
    exe = Compiled(d / "ds", d)
    exe.run("-s", "3", "-l", "3", "-o-x", "ex.nrrd", "-o-steps", "es", "-sp-x", "sx", "-sp-steps", "ss")
    w2 = prog.world(workers=1)
    w2.run(limit=3)
    lib = prog.lib
    assert not lib.ds_snapshot_steps(w2._w, str(d / "ls-0003").encode())
    assert not lib.ds_snapshot_x(w2._w, str(d / "lx-0003.nrrd").encode())
    for a, b in (("ss-len-0003", "ls-0003-len"), ("ss-data-0003", "ls-0003-data"), ("sx-0003", "lx-0003")):
        assert (d / f"{a}.nrrd").read_bytes() == (d / f"{b}.nrrd").read_bytes()
    w2.outputs.write("steps", d / "lo")
    for part in ("len", "data"):
        assert (d / f"lo-{part}.nrrd").read_bytes() == (d / f"es-{part}.nrrd").read_bytes()


def test_snapshot_needs_the_option(built) -> None:
    _, src = built
    w = dccapi.compile(src, double=True).world()
    w.run()
    with pytest.raises(dccapi.RunError, match="snapshot=True"):
        w.snapshot()
    assert [len(s) for s in w.outputs["steps"]] == [2, 4, 6]
