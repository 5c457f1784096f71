"""Strand collections end to end: supersteps, new/die/stabilize, strand-set
reductions, the global update block, sphere() queries and dynamic-sequence
inputs, each checked against an independent computation of what the
reference semantics say (reference-semantics §5.1-5.5, decisions.md 5)."""

from __future__ import annotations

import math

import nrrd
import numpy as np
import pytest


def write_seq(path, values, dtype=np.float32) -> None:
    """A dynamic-sequence input: axis 0 = components (omitted for scalars)."""
    a = np.asarray(values, dtype=dtype)
    if a.ndim == 1:
        nrrd.write(str(path), a, {"encoding": "raw"})
    else:
        nrrd.write(str(path), np.ascontiguousarray(a.T), {"kinds": ["3-vector" if a.shape[1] == 3 else "list",
                                                                 "list"], "encoding": "raw"},
                   index_order="F")


def runs_alike(exe, *args):
    """Run with 1 and 2 workers; outputs (stdout and every file) must be identical."""
    r1 = exe.run(*args, "-n", 1)
    files1 = {p.name: p.read_bytes() for p in exe.workdir.glob("*.nrrd")}
    r2 = exe.run(*args, "-n", 2)
    files2 = {p.name: p.read_bytes() for p in exe.workdir.glob("*.nrrd")}
    assert r1.stdout == r2.stdout
    assert files1 == files2
    return r1


REDUCTIONS = """
int step = 0;
strand s(int i) {
  output real v = real(i);
  update {
    if (step >= 1 && i == 0) stabilize;
    if (step >= 2) stabilize;
  }
}
global {
  print(step, ": stable ", numStable(), " active ", numActive(), " strands ", numStrands(),
        " | sum ", sum { P.v | P in s.stable }, " prod ", product { P.v + 2 | P in s.stable },
        " max ", max { P.v | P in s.stable }, " min ", min { P.v | P in s.stable },
        " mean ", mean { P.v | P in s.stable },
        " all ", all { P.v > 10 | P in s.stable }, " exists ", exists { P.v > -1 | P in s.stable },
        " imax ", max { 2 | P in s.stable }, " imin ", min { 2 | P in s.stable },
        " isum ", sum { 1 | P in s.all }, " amean ", mean { P.v | P in s.active }, "\\n");
  step += 1;
}
initially { s(i) | i in 0..2 };
"""


@pytest.mark.parametrize("long_int", [False, True])
def test_reductions_over_empty_one_and_many(tmp_path, compile_program, long_int):
    """Empty set: sum 0, product 1, max -inf (least int), min +inf (greatest int),
    mean NaN, all true, exists false; then one and three strands."""
    from tests.e2e.conftest import Compiled, dcc
    if long_int:
        src = tmp_path / "red.diderot"
        src.write_text(REDUCTIONS)
        assert dcc(src, "-o", tmp_path / "red", "--long-int").returncode == 0
        exe = Compiled(tmp_path / "red", tmp_path)
    else:
        exe = compile_program(REDUCTIONS, "red")
    # 0/0 is the platform's default NaN (negative on x86, printed -nan as the original does)
    lines = runs_alike(exe, "-o", "v.nrrd").stdout.replace("-nan", "nan").splitlines()
    imin, imax = (-2**63, 2**63 - 1) if long_int else (-2**31, 2**31 - 1)
    assert lines[0] == (f"0: stable 0 active 3 strands 3 | sum 0 prod 1 max -inf min inf mean nan "
                        f"all true exists false imax {imin} imin {imax} isum 3 amean 1")
    # after step 2 strand 0 is stable (v = 0); mean over the active strands 1, 2 is 1.5
    assert lines[1] == ("1: stable 1 active 2 strands 3 | sum 0 prod 2 max 0 min 0 mean 0 "
                        "all false exists true imax 2 imin 2 isum 3 amean 1.5")
    assert lines[2] == ("2: stable 3 active 0 strands 3 | sum 3 prod 24 max 2 min 0 mean 1 "
                        "all false exists true imax 2 imin 2 isum 3 amean nan")
    assert len(lines) == 3
    assert list(exe.output("v.nrrd")) == [0, 1, 2]


JACOBI = """
input real{} x0 ("initial values");
int n = length(x0);
strand cell (int i) {
  output real pos = real(i);
  output real x = x0{i};
  int steps = 0;
  update {
    real s = 0;
    int k = 0;
    foreach (cell P in sphere(1.5)) { s += P.x; k += 1; }
    x = 0.5 * x + 0.5 * s / real(k);
    steps += 1;
    if (steps == 7) stabilize;
  }
}
initially { cell(i) | i in 0 .. n-1 };
"""


def test_neighbours_see_the_previous_superstep(tmp_path, compile_program):
    """Each strand averages its neighbours' x: with double-buffered state this is a
    Jacobi iteration (all strands read the values of the previous superstep); an
    in-place update would be Gauss-Seidel and give different numbers."""
    rng = np.random.default_rng(3)
    x = rng.uniform(-1, 1, 17)
    write_seq(tmp_path / "x0.nrrd", x, np.float64)
    exe = compile_program(JACOBI, "jac", double=True)
    runs_alike(exe, "-x0", "x0.nrrd", "-o-x", "x.nrrd", "-o-pos", "pos.nrrd")
    want = x.copy()
    for _ in range(7):
        s = np.zeros_like(want)
        k = np.zeros_like(want)
        s[1:] += want[:-1]
        k[1:] += 1
        s[:-1] += want[1:]
        k[:-1] += 1
        want = 0.5 * want + 0.5 * s / k
    assert np.allclose(exe.output("x.nrrd"), want, rtol=0, atol=1e-14)
    assert list(exe.output("pos.nrrd")) == list(range(17))


BIRTHS = """
strand s (int id, int gen) {
  output int oid = id;
  output int ogen = gen;
  update {
    if (gen < 3) {
      new s(10 * id + 1, gen + 1);
      new s(10 * id + 2, gen + 1);
    }
    if (id == 2) die;           // a strand can give birth and die in the same superstep
    stabilize;
  }
}
global { print("strands ", numStrands(), " active ", numActive(), "\\n"); }
initially { s(i, 0) | i in 1..3 };
"""


def test_new_order_parent_then_creation_and_die_with_children(compile_program):
    """New strands join after the superstep, ordered by (parent's index, creation
    order), and start updating in the next superstep; the global block sees them
    as active.  Strand 2 dies but its children live."""
    exe = compile_program(BIRTHS, "births")
    out = runs_alike(exe, "-o-oid", "id.nrrd", "-o-ogen", "gen.nrrd").stdout
    ids, gens = list(exe.output("id.nrrd")), list(exe.output("gen.nrrd"))
    order, frontier = [], [1, 2, 3]
    order += frontier
    for _ in range(3):
        frontier = [10 * p + c for p in frontier for c in (1, 2)]
        order += frontier
    assert ids == [i for i in order if i != 2]
    assert gens == [len(str(i)) - 1 for i in ids]
    # supersteps: 3 strands -> 2 stable + 6 new (one died), then 12, 24 new, 0
    assert out.splitlines() == ["strands 8 active 6", "strands 20 active 12", "strands 44 active 24",
                                "strands 44 active 0"]


ALLDIE = """
strand s (int i) {
  output real v = real(i);
  update { if (i >= 0) die; stabilize; }
}
initially { s(i) | i in 0..9 };
"""


def test_every_strand_dies(compile_program):
    """No stable strand at the end: exit 0, an empty but valid output, a note."""
    exe = compile_program(ALLDIE, "alldie")
    r = exe.run("-o", "v.nrrd")
    assert "no stable strands" in r.stderr
    v = exe.output("v.nrrd")
    assert v.shape == (0,)


GLOBAL_STAB = """
int iter = 0;
strand s (int i) {
  output real v = 0;
  output int how = 0;
  update { v += 1; if (i == 0) { how = 1; stabilize; } }
  stabilize { if (how == 0) how = 2; }
}
global {
  iter += 1;
  if (iter == 4) stabilize;
}
initially { s(i) | i in 0..4 };
"""


def test_global_stabilize_runs_stabilize_methods(compile_program):
    """`stabilize;` in the global block stabilizes every active strand and runs its
    stabilize method; strand 0 stabilized itself in the first superstep."""
    exe = compile_program(GLOBAL_STAB, "gstab")
    r = runs_alike(exe, "-o-v", "v.nrrd", "-o-how", "how.nrrd", "-v")
    assert list(exe.output("v.nrrd")) == [1, 4, 4, 4, 4]
    assert list(exe.output("how.nrrd")) == [1, 2, 2, 2, 2]
    assert "superstep 4: 0 active, 5 stable" in r.stderr


def test_step_limit_keeps_only_stable_strands(compile_program):
    """-l stops after N supersteps; a collection's outputs hold the stable strands
    only, and stderr says how many active strands were left out."""
    exe = compile_program(GLOBAL_STAB.replace("iter == 4", "iter == 40"), "limit")
    r = exe.run("-o-v", "v.nrrd", "-o-how", "how.nrrd", "-l", 3)
    assert list(exe.output("v.nrrd")) == [1]
    assert "4 active strands" in r.stderr


CAP = """
strand s (int i) {
  output real v = 0;
  update { new s(i + 1); new s(i + 2); }
}
initially { s(i) | i in 0..0 };
"""


def test_population_cap(compile_program):
    """A program that keeps calling new stops at the cap with a message, exit 1,
    and no output file."""
    exe = compile_program(CAP, "cap")
    r = exe.run("-o", "v.nrrd", "-maxstrands", 1000, check=False)
    assert r.returncode == 1
    assert "population cap" in r.stderr and "1000" in r.stderr
    assert not (exe.workdir / "v.nrrd").exists()


NANPOS = """
input vec3{} p ("positions");
strand s (int i, vec3 p0) {
  output vec3 pos = p0;
  output int nn = -1;
  update {
    nn = 0;
    foreach (s P in sphere(10.0)) { nn += 1; }
    stabilize;
  }
}
initially { s(i, p{i}) | i in 0 .. length(p)-1 };
"""


def test_non_finite_positions_have_no_neighbours(tmp_path, compile_program):
    """Strands at NaN or infinite positions find no neighbours and no query finds them."""
    pts = [[0, 0, 0], [1, 0, 0], [math.nan, 0, 0], [0, math.inf, 0], [0, 2, 0], [-math.inf, 0, math.nan]]
    write_seq(tmp_path / "p.nrrd", pts)
    exe = compile_program(NANPOS, "nanpos")
    runs_alike(exe, "-p", "p.nrrd", "-o-nn", "nn.nrrd", "-o-pos", "pos.nrrd")
    assert list(exe.output("nn.nrrd")) == [2, 2, 0, 0, 2, 0]


SEQ_OOB = """
input int{} idx ("indices");
strand s (int i) {
  output int v = 0;
  update { v = idx{i + 2}; stabilize; }
}
initially { s(i) | i in 0 .. length(idx)-1 };
"""


def test_sequence_index_out_of_range_is_a_run_time_error(tmp_path, compile_program):
    write_seq(tmp_path / "idx.nrrd", [5, 6, 7, 8], np.int32)
    exe = compile_program(SEQ_OOB, "oob")
    r = exe.run("-idx", "idx.nrrd", "-o", "v.nrrd", check=False)
    assert r.returncode == 1
    assert "strand 2" in r.stderr and "index 4 is out of range for a sequence of length 4" in r.stderr
    assert "oob.diderot:5:16:" in r.stderr
    assert not (exe.workdir / "v.nrrd").exists()


PRINTS = """
int iter = 0;
strand s (int i) {
  output real v = 0;
  update {
    v += 1;
    print("strand ", i, " step ", iter, "\\n");
    if (v >= 3 || i % 3 == 0 && v >= 2) stabilize;
    if (i < 300 && i % 4 == 1 && v == 1) new s(1000 + i);
  }
}
global { print("global ", iter, " active ", numActive(), "\\n"); iter += 1; }
initially { s(i) | i in 0..299 };
"""


def test_print_order_is_strand_order_in_each_superstep(compile_program):
    """With several workers and hundreds of strands, print output comes out in
    strand order within each superstep, then the global block's."""
    exe = compile_program(PRINTS, "prints")
    lines = runs_alike(exe, "-o", "v.nrrd").stdout.splitlines()
    # simulate: ids in strand order, each superstep
    alive = list(range(300))
    v = dict.fromkeys(alive, 0)
    want = []
    for it in range(10):
        if not alive:
            break
        born, stay = [], []
        for i in alive:
            v[i] += 1
            want.append(f"strand {i} step {it}")
            if v[i] >= 3 or (i % 3 == 0 and v[i] >= 2):
                continue
            stay.append(i)
            if i < 300 and i % 4 == 1 and v[i] == 1:
                born.append(1000 + i)
        for b in born:
            v[b] = 0
        alive = stay + born
        want.append(f"global {it} active {len(alive)}")
    assert not alive
    assert lines == want


NEIGHBOURS_2D = """
input vec2{} p ("positions");
input real r ("radius");
strand s (vec2 p0) {
  output vec2 pos = p0;
  output int nn = 0;
  output real far = 0;
  update {
    nn = sum { 1 | P in sphere(r) };
    far = max { |P.pos - pos| | P in sphere(pos + [0.25, 0], r) };
    stabilize;
  }
}
initially { s(p{i}) | i in 0 .. length(p)-1 };
"""


def test_vec2_positions(tmp_path, compile_program):
    """sphere(r) and sphere(centre, r) with a vec2 `pos`, against brute force in
    float32 with the runtime's operation order."""
    rng = np.random.default_rng(5)
    pts = rng.uniform(-1, 1, (300, 2)).astype(np.float32)
    a = np.ascontiguousarray(pts.T)
    nrrd.write(str(tmp_path / "p.nrrd"), a, {"kinds": ["2-vector", "list"], "encoding": "raw"}, index_order="F")
    exe = compile_program(NEIGHBOURS_2D, "nb2")
    runs_alike(exe, "-p", "p.nrrd", "-r", 0.2, "-o-nn", "nn.nrrd", "-o-pos", "pos.nrrd", "-o-far", "far.nrrd")
    r2 = np.float32(0.2) * np.float32(0.2)

    def within(c):
        d = pts - c
        return (d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]) < r2
    nn = [int(np.sum(within(q))) - 1 for q in pts]
    far = []
    for i, q in enumerate(pts):
        hit = within(q + np.array([0.25, 0], np.float32))
        hit[i] = False
        far.append(np.max(np.linalg.norm(pts[hit] - q, axis=1)) if hit.any() else -np.inf)
    assert list(exe.output("nn.nrrd")) == nn
    assert np.allclose(exe.output("far.nrrd"), far, rtol=1e-6)
    assert np.array_equal(exe.output("pos.nrrd"), pts)


def test_independent_strands_report_their_steps(compile_program):
    """Without supersteps each strand runs to completion; -v reports the most steps
    any strand took, and a collection still outputs only its stable strands."""
    exe = compile_program("strand s(int i) {\n  output int v = 0;\n  update { v += 1; if (v > i) stabilize;"
                          " if (i == 2) die; }\n}\ninitially { s(i) | i in 0..4 };\n", "indep")
    r = exe.run("-o", "v.nrrd", "-v")
    assert "done after 5 steps" in r.stderr
    assert list(exe.output("v.nrrd")) == [1, 2, 4, 5]
