"""2.0 programs end to end: the global `initialize { }` block and the strand
`initialize { }` block run where the original runs them (values computed by hand
below), the strand start method and the global start block; constructs the back end
lacks are refused with a diagnostic, never ignored."""

from __future__ import annotations

import numpy as np
import pytest

from tests.e2e.conftest import dcc

INIT = """#version 2.0
const int N = 4;
input real a = 2;
real g = 1;
initialize { g = 5 * a; if (a > 3) { g = -g; } }
real h = g + 1;
strand S(int i) {
  output real o = 0;
  real p = 1;
  output int k = i;
  initialize {
    o = real(i) + h;
    if (i % 2 == 1) { p = 10; k = -i; }
  }
  update { o = o * p; stabilize; }
}
create_array { S(i) | i in 0..N-1 }
"""


def expected(a: float) -> tuple[np.ndarray, np.ndarray]:
    g = 5 * a
    g = -g if a > 3 else g
    h = g + 1
    o = np.array([(i + h) * (10 if i % 2 else 1) for i in range(4)])
    k = np.array([-i if i % 2 else i for i in range(4)])
    return o, k


@pytest.mark.parametrize("a", [2.0, 1.0, 4.5])
def test_initialize_blocks(compile_program, a) -> None:
    exe = compile_program(INIT, "init", double=True)
    exe.run("-a", a, "-o-o", "o.nrrd", "-o-k", "k.nrrd")
    o, k = expected(a)
    np.testing.assert_array_equal(exe.output("o.nrrd"), o)
    np.testing.assert_array_equal(exe.output("k.nrrd"), k)


def test_initialize_block_of_a_collection_and_new_strands(compile_program) -> None:
    """A strand made by `new` runs the initialize block too."""
    src = """#version 2.0
strand P(int i) {
  output int v = 0;
  initialize { v = 100 * i; }
  update { if (i < 3) { new P(i + 1); } stabilize; }
}
create_collection { P(i) | i in 0..0 }
"""
    exe = compile_program(src, "coll")
    exe.run("-o", "v.nrrd")
    assert sorted(exe.output("v.nrrd").tolist()) == [0, 100, 200, 300]


START = """#version 2.0
strand S(int i) {
  output real o = 0;
  int n = 0;
  start {
    o = 10 * real(i);
    if (i == 3) { stabilize; }
    if (i == 4) { die; }
  }
  update {
    n += 1;
    o += 1;
    if (n >= 2) { stabilize; }
  }
  stabilize { o = o + 0.5; }
}
create_collection { S(i) | i in 0..5 }
"""


@pytest.mark.parametrize("limit, want", [
    (0, [2.5, 12.5, 22.5, 30.5, 52.5]),    # two updates, then the stabilize method
    (1, [30.5]),                            # -l 1: one update after start; only 3 is stable
    (2, [2.5, 12.5, 22.5, 30.5, 52.5]),    # start does not count against the limit
])
def test_strand_start_method(compile_program, limit, want) -> None:
    """start runs once before the first update (its stabilize calls the stabilize
    method, its die removes the strand), and is not a step of its own."""
    exe = compile_program(START, "start")
    exe.run("-o", "o.nrrd", *(["-l", limit] if limit else []))
    np.testing.assert_array_equal(exe.output("o.nrrd"), want)


def test_strand_start_in_supersteps(compile_program) -> None:
    """With supersteps, what start sets is seen by the neighbours one superstep later
    (in superstep 1 they see the initial state); strands made by `new` run start before
    their first update too."""
    src = """#version 2.0
strand P(int i) {
  vec2 pos = [real(i), 0];
  real v = 0;
  output real s1 = -1;
  output real s2 = -1;
  int n = 0;
  start { v = 100 + real(i); }
  update {
    n += 1;
    real seen = sum { Q.v | Q in sphere(1.5) };
    if (n == 1) { s1 = seen; if (i == 3) { new P(9); } }
    if (n == 2) { s2 = seen + v; stabilize; }
  }
}
create_collection { P(i) | i in 0..3 }
"""
    exe = compile_program(src, "startbsp")
    exe.run("-o-s1", "s1.nrrd", "-o-s2", "s2.nrrd")
    # strand 9 (at x = 9) sees nobody; its own v comes from its start method
    np.testing.assert_array_equal(exe.output("s1.nrrd"), [0, 0, 0, 0, 0])
    np.testing.assert_array_equal(exe.output("s2.nrrd"), [101 + 100, 202 + 101, 204 + 102, 102 + 103, 109])


def test_create_collection_over_a_sequence(compile_program) -> None:
    """`P(ip, 7) | ip in ipos`: one strand per element of the input sequence, in order."""
    import nrrd
    src = """#version 2.0
input vec2[] ipos ("initial positions");
input real s = 2;
strand P (vec2 p0, int k) {
  output vec2 pos = s * p0 + [real(k), 0];
  update { stabilize; }
}
create_collection { P(ip, 7) | ip in ipos }
"""
    exe = compile_program(src, "seqit", double=True)
    p = np.array([[1, 2], [3, 4], [5, 6.5], [-1, 0.25]])
    nrrd.write(str(exe.workdir / "ipos.nrrd"), np.asfortranarray(p.T), {"kinds": ["2-vector", "list"]},
               index_order="F")
    exe.run("-ipos", "ipos.nrrd", "-s", 0.5, "-o", "pos.nrrd")
    np.testing.assert_array_equal(exe.output("pos.nrrd"), 0.5 * p + [7, 0])


def test_sequence_of_ints_as_reals(compile_program) -> None:
    src = """#version 2.0
strand S(int i) {
  int k = 2;
  output real[3] st = {i, k, 0.5};
  update { st = {k * i, i, i + k}; stabilize; }
}
create_array { S(i) | i in 0..2 }
"""
    exe = compile_program(src, "seqint")
    exe.run("-o", "st.nrrd")
    np.testing.assert_array_equal(exe.output("st.nrrd"), [[2 * i, i, i + 2] for i in range(3)])


def test_constants_as_sizes_end_to_end(compile_program) -> None:
    src = """#version 2.0
const int D = 3;
const int N = D + 1;
real[N] xs = {1.0, 2, 3, 4};
tensor[D,D] M = 2 * identity[D] + zeros[D,D];
strand S(int i) {
  output tensor[D] o = M•[1, 2, real(i)];
  output real s = xs[N-1-i];
  update { stabilize; }
}
create_array { S(i) | i in 0..N-1 }
"""
    exe = compile_program(src, "dims")
    exe.run("-o-o", "o.nrrd", "-o-s", "s.nrrd")
    np.testing.assert_array_equal(exe.output("o.nrrd"), [[2, 4, 2 * i] for i in range(4)])
    np.testing.assert_array_equal(exe.output("s.nrrd"), [4, 3, 2, 1])


def test_size_of_an_image(compile_program) -> None:
    """size(img) is int[d], the sizes of the axes with x first, usable anywhere (here in a
    global, a strand and the grid's bounds)."""
    from dcc.data import synth
    src = """#version 2.0
input image(3)[] img;
int[3] sz = size(img);
strand S(int i, int j) {
  output int k = sz[0] * 100 + i * 10 + j;
  output real t = real(size(img)[1] * 1000 + size(img)[2]);
  update { stabilize; }
}
create_array { S(i, j) | j in 0..sz[1]-1, i in 0..size(img)[2]-1 }
"""
    exe = compile_program(src, "size")
    synth.write_nrrd(synth.sample(lambda p: p[..., 0], (5, 3, 2), 0.1, None, (0, 0, 0)),
                     exe.workdir / "small.nrrd")
    exe.run("-img", "small.nrrd", "-o-k", "k.nrrd", "-o-t", "t.nrrd")
    np.testing.assert_array_equal(exe.output("k.nrrd"), [[500 + 10 * i + j for i in range(2)] for j in range(3)])
    np.testing.assert_array_equal(exe.output("t.nrrd"), np.full((3, 2), 3002.0))


GSTART = """#version 2.0
real g = 0;
int nst = 0;
strand S(int i) {
  output real o = 0;
  real v = real(i);
  update { o = v + g; stabilize; }
}
start {
  g = 10 * sum { P.v | P in S.all };
  nst = numActive();
  print("start ", g, " ", nst, "\\n");
}
create_array { S(i) | i in 0..3 }
"""


def test_global_start_block(compile_program) -> None:
    """The global start block runs once, after strand creation and before any update:
    it sees every strand (a reduction over S.all), and what it assigns the strands read."""
    exe = compile_program(GSTART, "gstart")
    r = exe.run("-o", "o.nrrd")
    assert r.stdout == "start 60 4\n"
    np.testing.assert_array_equal(exe.output("o.nrrd"), [60, 61, 62, 63])


@pytest.mark.parametrize("n, want, steps", [(3, [30, 31, 32], 3), (5, [0, 0, 0, 0, 0], 0)])
def test_global_start_stabilizes_all(compile_program, n, want, steps) -> None:
    """`stabilize` in the global start block stabilizes every strand before any update."""
    src = """#version 2.0
int steps = 0;
strand S(int i) {
  output real o = 0;
  int n = 0;
  update { n += 1; o = real(n * 10 + i); if (n >= 3) { stabilize; } }
}
start { if (numActive() > 3) { stabilize; } }
update { steps += 1; print("step ", steps, "\\n"); }
create_collection { S(i) | i in 0..N }
""".replace("N }", f"{n - 1} }}")
    exe = compile_program(src, f"gstab{n}")
    r = exe.run("-o", "o.nrrd")
    assert r.stdout == "".join(f"step {k}\n" for k in range(1, steps + 1))
    np.testing.assert_array_equal(exe.output("o.nrrd"), want)


def test_int_and_bool_sequence_outputs_keep_their_type(compile_program) -> None:
    """An int[3] output is written as ints and a bool[2] as uint8 (as the library writes
    them, and as int and bool outputs are), not converted to reals."""
    src = """#version 2.0
strand S(int i) {
  output int[3] s = {i, 2 * i, -i};
  output bool[2] b = {i > 0, true};
  update { stabilize; }
}
create_array { S(i) | i in 0..2 }
"""
    exe = compile_program(src, "seqout")
    exe.run("-o-s", "s.nrrd", "-o-b", "b.nrrd")
    s, b = exe.output("s.nrrd"), exe.output("b.nrrd")
    assert s.dtype == np.int32 and b.dtype == np.uint8
    np.testing.assert_array_equal(s, [[i, 2 * i, -i] for i in range(3)])
    np.testing.assert_array_equal(b, [[i > 0, 1] for i in range(3)])
