"""A dynamic-sequence input with a literal default (`input real{} xs = {1.0, -2.5};`).

Without a file on the command line (or a value set through the library), the input
is the literal's sequence; a file replaces it.  The expected values are the literals
written in the program text, element by element; `-h` shows the default as written.
Scalars, vectors, ints, bools and the empty sequence, in float and double builds,
from the executable and from the Python API.
"""

from __future__ import annotations

import nrrd
import numpy as np
import pytest

import dcc as dccapi
from tests.e2e.conftest import Compiled, dcc

PROG = """
input real{} xs ("reals") = {1.0, -2.5, 4};
input vec3{} ps ("points") = {[1, 2, 3], -[0.5, 0, 1]};
input int{} ks ("ints") = {3, -4};
input bool{} bs ("bools") = {true, false};
input real{} none ("nothing") = {};
strand s (int i) {
  output real x = 0;
  output vec3 p = [0, 0, 0];
  output int k = 0;
  output int b = 0;
  output int n = 0;
  update {
    x = xs{i} + xs{2};
    p = ps{i};
    k = ks{i};
    b = 1 if bs{i} else 0;
    n = length(none) + 10*length(xs);
    stabilize;
  }
}
initially [ s(i) | i in 0..1 ];
"""

OUTS = ("x", "p", "k", "b", "n")


def outputs(exe: Compiled, *args: str) -> dict[str, np.ndarray]:
    exe.run(*args, *[a for o in OUTS for a in (f"-o-{o}", f"{o}.nrrd")])
    return {o: nrrd.read(str(exe.workdir / f"{o}.nrrd"), index_order="C")[0] for o in OUTS}


@pytest.fixture(scope="module", params=["float", "double"])
def built(request, tmp_path_factory):
    d = tmp_path_factory.mktemp(f"seqdef_{request.param}")
    (d / "p.diderot").write_text(PROG)
    extra = ("--double",) if request.param == "double" else ()
    r = dcc(d / "p.diderot", "-o", d / "p", "--check-ir", *extra)
    assert r.returncode == 0, r.stderr
    return Compiled(d / "p", d), request.param


def test_the_literal_is_the_input_when_no_file_is_given(built):
    exe, _ = built
    got = outputs(exe)
    np.testing.assert_array_equal(got["x"], [1.0 + 4.0, -2.5 + 4.0])
    np.testing.assert_array_equal(got["p"], [[1, 2, 3], [-0.5, 0, -1]])
    np.testing.assert_array_equal(got["k"], [3, -4])
    np.testing.assert_array_equal(got["b"], [1, 0])
    np.testing.assert_array_equal(got["n"], [30, 30])


def test_a_file_replaces_the_literal(built):
    exe, precision = built
    nrrd.write(str(exe.workdir / "xs.nrrd"), np.array([0.25, 8.0, -1.0, 2.0], np.float64))
    nrrd.write(str(exe.workdir / "ks.nrrd"), np.array([7, 9], np.int32))
    got = outputs(exe, "-xs", "xs.nrrd", "-ks", "ks.nrrd")
    np.testing.assert_array_equal(got["x"], [0.25 - 1.0, 8.0 - 1.0])
    np.testing.assert_array_equal(got["k"], [7, 9])
    np.testing.assert_array_equal(got["n"], [40, 40])
    np.testing.assert_array_equal(got["p"], [[1, 2, 3], [-0.5, 0, -1]])     # still the literal


def test_usage_shows_the_literal(built):
    exe, _ = built
    text = exe.run("-h").stdout
    # -[0.5, 0, 1] negates each component: its second is -0, as the program computes it
    for flag, shown in (("-xs <real{}>", "{1, -2.5, 4}"), ("-ps <vec3{}>", "{[1, 2, 3], [-0.5, -0, -1]}"),
                        ("-ks <int{}>", "{3, -4}"), ("-bs <bool{}>", "{true, false}"), ("-none <real{}>", "{}")):
        line = next(x for x in text.splitlines() if x.lstrip().startswith(flag))
        assert line.endswith(f"(default: {shown})"), line


def test_the_library_uses_the_literal_unless_the_input_is_set(built):
    exe, precision = built
    prog = dccapi.compile(exe.workdir / "p.diderot", double=precision == "double")
    w = prog.world()
    w.run()
    np.testing.assert_array_equal(w.outputs.x, [5.0, 1.5])
    np.testing.assert_array_equal(w.outputs.b, [1, 0])
    w2 = prog.world(xs=np.array([2.0, 3.0, 0.5]))
    w2.run()
    np.testing.assert_array_equal(w2.outputs.x, [2.5, 3.5])
    np.testing.assert_array_equal(w2.outputs.n, [30, 30])


def test_a_default_that_is_not_a_literal_is_diagnosed(tmp_path):
    src = tmp_path / "q.diderot"
    src.write_text("input real a (\"a\") = 1.0;\ninput real{} xs (\"xs\") = {a, 2.0};\n"
                   "strand s (int i) { output real x = 0; update { x = xs{i}; stabilize; } }\n"
                   "initially [ s(i) | i in 0..1 ];\n")
    r = dcc(src, "-o", tmp_path / "q")
    assert r.returncode == 1
    assert "q.diderot:2:26: error: a dynamic-sequence input's default other than a file" in r.stderr
    assert "or a sequence of literals" in r.stderr and "Traceback" not in r.stderr
