"""Dynamic sequences as values (reference-semantics 2, 1.3, 5.7): `@` (append, prepend,
concatenation), `{}` / `{a, b}` as T[], `length`, subscripts, iteration, comprehensions
`{e | x in s}` as values, dynamic-sequence state and outputs (<prefix>-len.nrrd,
<prefix>-data.nrrd).  Every expected value is computed here in Python from the
semantics (lists, numpy brute force), never by dcc."""

from __future__ import annotations

import re
import subprocess
from types import SimpleNamespace

import nrrd
import numpy as np
import pytest

from tests.e2e.conftest import dcc, sanitizer_findings


def seq_output(exe, prefix: str) -> tuple[np.ndarray, np.ndarray | None]:
    """(len array in C order: [..., 2], data array or None when not written)."""
    lens, h = nrrd.read(str(exe.workdir / f"{prefix}-len.nrrd"), index_order="C")
    assert h["sizes"][0] == 2
    data_path = exe.workdir / f"{prefix}-data.nrrd"
    data = nrrd.read(str(data_path), index_order="C")[0] if data_path.exists() else None
    return lens, data


def split(lens: np.ndarray, data: np.ndarray | None) -> list[list]:
    """Each strand's sequence (strand order = C order of the len array's strand axes)."""
    flat = lens.reshape(-1, 2)
    return [[] if n == 0 else data[o:o + n].tolist() for o, n in flat]


def expect_offsets(lens: np.ndarray) -> None:
    flat = lens.reshape(-1, 2)
    assert flat[0, 0] == 0 and all(flat[k + 1, 0] == flat[k, 0] + flat[k, 1] for k in range(len(flat) - 1))


OPS = """#version 2.0
strand S (int i) {
  output real[] v = {};
  output int[] w = { j * j | j in 0..i };
  output vec2[] p = {[1.0, 2.0]};
  update {
    v = v @ real(i);            // append (int coerced to real)
    v = 0.5 @ v;                // prepend
    v = v @ {1, 2.5};           // concatenation with a fixed sequence literal
    v = {} @ v @ {};            // {} on either side
    real[] e = {};
    v = e @ v;
    p = p @ [real(i), -1.0];
    p = [0.0, real(length(w))] @ p;
    stabilize;
  }
}
create_array { S(i) | i in 0..3 }
"""


def test_append_prepend_concat_and_literals(compile_program) -> None:
    exe = compile_program(OPS, "ops")
    exe.run("-o-v", "v", "-o-w", "w", "-o-p", "p")
    v = split(*seq_output(exe, "v"))
    w = split(*seq_output(exe, "w"))
    p = split(*seq_output(exe, "p"))
    assert v == [[0.5, float(i), 1.0, 2.5] for i in range(4)]
    assert w == [[j * j for j in range(i + 1)] for i in range(4)]
    assert p == [[[0.0, i + 1.0], [1.0, 2.0], [float(i), -1.0]] for i in range(4)]
    for name in ("v", "w", "p"):
        expect_offsets(seq_output(exe, name)[0])


def test_output_files_types_and_axes(compile_program) -> None:
    """len: int32, 2 x the grid; data: components x elements, the element's type."""
    exe = compile_program(OPS, "ops_axes")
    exe.run("-o-v", "v", "-o-w", "w", "-o-p", "p")
    hl = nrrd.read_header(str(exe.workdir / "p-len.nrrd"))
    hd = nrrd.read_header(str(exe.workdir / "p-data.nrrd"))
    assert hl["type"] == "int32" and list(hl["sizes"]) == [2, 4]
    assert list(hl["kinds"]) == ["2-vector", "space"]
    assert hd["type"] == "float" and list(hd["sizes"]) == [2, 12] and list(hd["kinds"]) == ["2-vector", "list"]
    assert nrrd.read_header(str(exe.workdir / "w-data.nrrd"))["type"] == "int32"


V1 = """strand S (int i) {
  output real{} v = {};
  update {
    v = v @ real(i);
    v = v @ 2.0;
    real x = v{0} + v{length(v) - 1};
    v = x @ v;
    stabilize;
  }
}
initially [ S(i) | i in 0..2 ];
"""


def test_one_point_oh_syntax(compile_program) -> None:
    exe = compile_program(V1, "v1")
    exe.run("-o", "v")
    assert split(*seq_output(exe, "v")) == [[i + 2.0, float(i), 2.0] for i in range(3)]


GRID = """#version 2.0
input int[] ks;
strand S (int i, int j) {
  output vec3[] v = {};
  output int[] evens = {};
  update {
    foreach (int k in ks) {
      if ((k * i + j) % 6 == 0) { v = v @ [real(i), real(j), real(k)]; }
    }
    evens = { 2 * k | k in ks };
    evens = { x | x in evens };
    if (i == j) { evens = {}; }
    stabilize;
  }
}
create_array { S(i, j) | i in 0..2, j in 0..3 }
"""


def test_grid_of_varying_lengths_including_empty(compile_program, tmp_path) -> None:
    ks = [1, 2, 4, 5, 7, 9, 12]
    nrrd.write(str(tmp_path / "ks.nrrd"), np.array(ks, np.int32))
    exe = compile_program(GRID, "grid")
    exe.run("-ks", "ks.nrrd", "-o-v", "v", "-o-evens", "e")
    lens, data = seq_output(exe, "v")
    assert lens.shape == (3, 4, 2)      # grid axes (last iterator fastest), then (offset, length)
    expect_offsets(lens)
    want = [[[i, j, k] for k in ks if (k * i + j) % 6 == 0] for i in range(3) for j in range(4)]
    assert [] in want and len({len(w) for w in want}) >= 3     # empty ones, and lengths vary
    assert split(lens, data) == want
    got_e = split(*seq_output(exe, "e"))
    assert got_e == [[] if i == j else [2 * k for k in ks] for i in range(3) for j in range(4)]


def test_every_sequence_empty_skips_the_data_file(compile_program, tmp_path) -> None:
    nrrd.write(str(tmp_path / "ks.nrrd"), np.zeros(0, np.int32))
    exe = compile_program(GRID, "grid_empty")
    r = exe.run("-ks", "ks.nrrd", "-o-v", "v", "-o-evens", "e")
    lens, data = seq_output(exe, "v")
    assert data is None and not (tmp_path / "v-data.nrrd").exists()
    assert (lens[..., 1] == 0).all() and (lens[..., 0] == 0).all()
    assert "every sequence of the output 'v' is empty" in r.stderr
    assert "v-data.nrrd is not written" in r.stderr


def test_dash_is_no_prefix(compile_program, tmp_path) -> None:
    nrrd.write(str(tmp_path / "ks.nrrd"), np.array([1], np.int32))
    exe = compile_program(GRID, "grid_dash")
    r = exe.run("-ks", "ks.nrrd", "-o-v", "-", "-o-evens", "e", check=False)
    assert r.returncode == 1 and "give a prefix, not '-'" in r.stderr
    assert not (tmp_path / "e-len.nrrd").exists()


GLOBAL = """#version 2.0
input real[] xs;
real[] halves = { 0.5 * x | x in xs };
real[] both = xs @ halves;
strand S (int i) {
  output real[] o = {};
  output real t = 0;
  update {
    o = { y + real(i) | y in both } @ real(length(both));
    t = sum { y | y in o };
    stabilize;
  }
}
create_array { S(i) | i in 0..1 }
"""


def test_globals_and_inputs_as_sequences(compile_program, tmp_path) -> None:
    xs = [1.5, -2.0, 4.0]
    nrrd.write(str(tmp_path / "xs.nrrd"), np.array(xs))
    exe = compile_program(GLOBAL, "glob", double=True)
    exe.run("-xs", "xs.nrrd", "-o-o", "o", "-o-t", "t.nrrd")
    both = xs + [0.5 * x for x in xs]
    want = [[y + i for y in both] + [6.0] for i in range(2)]
    assert split(*seq_output(exe, "o")) == want
    np.testing.assert_allclose(exe.output("t.nrrd"), [sum(w) for w in want], rtol=1e-15)


def test_index_out_of_range_is_a_runtime_error(compile_program) -> None:
    src = """#version 2.0
strand S (int i) {
  output real o = 0;
  update {
    real[] s = { real(k) | k in 0..i };
    o = s[i + 1];
    stabilize;
  }
}
create_array { S(i) | i in 0..2 }
"""
    exe = compile_program(src, "oob")
    r = exe.run("-o", "o.nrrd", check=False)
    assert r.returncode == 1 and not (exe.workdir / "o.nrrd").exists()
    assert re.search(r"error in strand 0 \(update, superstep 0\): oob.diderot:6:9: index 1 is out of "
                     r"range for a sequence of length 1", r.stderr), r.stderr


PARTICLES = """#version 2.0
input vec2[] ipos;
input real r = 0.3;
strand P (vec2 p0, int id0) {
  vec2 pos = p0;
  int id = id0;
  int step = 0;
  output vec2[] seen = {};
  output int[] ids = {};
  output int[] nlen = {};
  update {
    foreach (P q in sphere(r)) {
      seen = seen @ q.pos;
      ids = ids @ q.id;
      nlen = nlen @ length(q.ids);
    }
    pos = pos + [0.05 * real(id % 3), 0.0];
    step += 1;
    if (step >= 3) { stabilize; }
  }
}
create_collection { P(ipos[i], i) | i in 0..length(ipos)-1 }
"""


def particle_oracle(p0: np.ndarray, r: float, steps: int):
    """Brute force: at superstep k every strand sees the others' positions and id
    sequences as of the end of superstep k-1 (squared distance < r², ascending id)."""
    n = len(p0)
    d = np.array([[0.05 * (i % 3), 0.0] for i in range(n)])
    seen = [[] for _ in range(n)]
    ids = [[] for _ in range(n)]
    nlen = [[] for _ in range(n)]
    for k in range(steps):
        pos = p0 + k * d
        prev_len = [len(x) for x in ids]
        for i in range(n):
            for j in range(n):
                if j != i and ((pos[j] - pos[i]) ** 2).sum() < r * r:
                    seen[i].append(pos[j].tolist())
                    ids[i].append(j)
                    nlen[i].append(prev_len[j])
    return seen, ids, nlen


def test_particles_accumulate_neighbours(compile_program, tmp_path) -> None:
    p0 = np.random.default_rng(3).uniform(0, 1, (40, 2))
    nrrd.write(str(tmp_path / "ipos.nrrd"), p0.T.copy(), index_order="F")
    exe = compile_program(PARTICLES, "parts", double=True)
    files = {}
    for nw in (1, 2):
        exe.run("-ipos", "ipos.nrrd", "-o-seen", f"s{nw}", "-o-ids", f"i{nw}", "-o-nlen", f"l{nw}",
                "-n", str(nw))
        files[nw] = [(tmp_path / f"{x}{nw}-{y}.nrrd").read_bytes() for x in "sil" for y in ("len", "data")]
    assert files[1] == files[2]
    seen, ids, nlen = particle_oracle(p0, 0.3, 3)
    assert split(*seq_output(exe, "i1")) == ids
    assert split(*seq_output(exe, "l1")) == nlen
    got = split(*seq_output(exe, "s1"))
    assert [len(g) for g in got] == [len(s) for s in seen]
    for g, s in zip(got, seen):
        if s:
            np.testing.assert_allclose(g, s, rtol=0, atol=1e-15)
    assert sum(len(x) for x in ids) > 200       # the test means something: many neighbours


CHURN = """#version 2.0
strand S (int i) {
  int step = 0;
  output real[] last = {};
  output real total = 0;
  update {
    real[] big = { real(k + step) | k in 0..999 };
    last = { big[k] | k in 0..i };
    total += sum { x | x in last };
    step += 1;
    if (step >= 200) { stabilize; }
  }
}
create_array { S(i) | i in 0..99 }
"""


def test_memory_is_bounded_and_values_right(compile_program) -> None:
    """Each superstep makes 100 strands x 1000-element temporaries (200 supersteps:
    160 MB if nothing were freed); the runtime frees what no state holds after each
    superstep, so the peak stays small."""
    exe = compile_program(CHURN, "churn", double=True)
    r = exe.run("-o-last", "last", "-o-total", "total.nrrd", "-v", "-n", "2")
    peak = float(re.search(r"peak memory ([\d.]+) MiB", r.stderr).group(1))
    assert peak < 16, r.stderr
    last = split(*seq_output(exe, "last"))
    assert last == [[float(k + 199) for k in range(i + 1)] for i in range(100)]
    want = [sum(k + s for s in range(200) for k in range(i + 1)) for i in range(100)]
    np.testing.assert_array_equal(exe.output("total.nrrd"), want)


@pytest.mark.parametrize("prog, san", [("particles", "address,undefined"), ("churn", "address,undefined"),
                                       ("particles", "thread")])
def test_sanitized_no_findings_no_leaks(tmp_path, prog, san) -> None:
    """ASan + UBSan (LeakSanitizer included), and TSan with 2 workers: no finding, the
    same bytes as the plain build."""
    p0 = np.random.default_rng(3).uniform(0, 1, (40, 2))
    nrrd.write(str(tmp_path / "ipos.nrrd"), p0.T.copy(), index_order="F")
    src = tmp_path / f"{prog}.diderot"
    src.write_text(PARTICLES if prog == "particles" else CHURN.replace("200", "20"))
    outs = {}
    for flags in ((), (f"--sanitize={san}",)):
        exe = tmp_path / (prog + ("_asan" if flags else ""))
        r = dcc(src, "-o", exe, *flags)
        assert r.returncode == 0, r.stderr
        names = ("seen", "ids") if prog == "particles" else ("last",)
        args = ["-ipos", "ipos.nrrd"] if prog == "particles" else ["-o-total", f"t{len(flags)}.nrrd"]
        for nm in names:
            args += [f"-o-{nm}", f"{nm}{len(flags)}"]
        if prog == "particles":
            args += ["-o-nlen", f"nlen{len(flags)}"]
        rr = subprocess.run([str(exe), *args, "-n", "2"], cwd=tmp_path, capture_output=True, text=True,
                            timeout=600, check=False)
        assert rr.returncode == 0 and not sanitizer_findings(rr.stderr), rr.stderr[-3000:]
        outs[flags] = sorted((f.name.replace(str(len(flags)), "", 1), f.read_bytes())
                             for f in tmp_path.glob(f"*{len(flags)}-*.nrrd"))
    assert outs[()] == outs[(f"--sanitize={san}",)] and outs[()]


PRINT = """#version 2.0
input real[] xs;
strand S (int i) {
  output real o = 0;
  update {
    print(xs, " ", { j * j | j in 0..i }, " ", {} @ [real(i), 0.5], " ", {{1, i}} @ {2, 3}, " ",
          {i > 0} @ true, " ", {} @ {0.25}, "\\n");
    stabilize;
  }
}
create_array { S(i) | i in 0..2 }
"""


def test_print_dynamic_sequences(compile_program, tmp_path) -> None:
    """{a,b}: reals with 9 significant digits, tensors [a,b], fixed sequences {a,b},
    booleans true/false, the empty sequence {} (reference-semantics 5.6)."""
    xs = np.array([0.1, 2.0, -3.5], np.float32)
    nrrd.write(str(tmp_path / "xs.nrrd"), xs)
    exe = compile_program(PRINT, "pr")
    out = exe.run("-xs", "xs.nrrd", "-o", "o.nrrd").stdout

    def real(x: float) -> str:
        return "%.9g" % float(np.float32(x))
    want = "".join(
        "{" + ",".join(real(x) for x in xs) + "} "
        + "{" + ",".join(str(j * j) for j in range(i + 1)) + "} "
        + "{[" + real(i) + "," + real(0.5) + "]} "
        + "{{1," + str(i) + "},{2,3}} "
        + "{" + ("true" if i > 0 else "false") + ",true} "
        + "{" + real(0.25) + "}\n" for i in range(3))
    assert out == want


APPEND = """#version 2.0
input int count ("appends per strand") = 20000;
strand S (int i) {
  output real[] hist = {};
  output real last = 0;
  output int len = 0;
  output real t1 = 0;
  output real u1 = 0;
  output real total = 0;
  int step = 0;
  update {
    real[] s = {};
    foreach (int k in 0..count-1) { s = s @ real(k * (i + 1)); }
    real[] t = s @ 1.5;          // s is the longest view: in place
    real[] u = s @ 2.5;          // s again: a copy, t keeps its 1.5
    last = s[count - 1];
    len = length(s) + 10 * length(t) + 100 * length(u);
    t1 = t[count];
    u1 = u[count];
    total = sum { x | x in t };
    hist = hist @ real(step * 10 + i);   // state: grows over the supersteps
    step += 1;
    if (step >= 30) { stabilize; }
  }
}
create_array { S(i) | i in 0..3 }
"""


def test_appending_in_a_loop_is_linear_and_keeps_values(tmp_path) -> None:
    """s = s @ e in a loop writes in place when s is the longest sequence of its buffer
    (runtime/src/dseq.c): 30 supersteps x 4 strands x 20000 appends peak at a few MiB
    (copying each time: 1.6 GB per strand and superstep in double).  The values are the
    loop's, t and u (two appends to the same s) keep their own last elements, and the
    state sequence built over the supersteps is intact; ASan + UBSan and TSan (2
    workers) find nothing and give the same bytes."""
    src = tmp_path / "app.diderot"
    src.write_text(APPEND)
    n = 20000
    outs = {}
    for flags in ((), ("--sanitize=address,undefined",), ("--sanitize=thread",)):
        exe = tmp_path / ("app" + "".join(f.split("=")[1][0] for f in flags))
        r = dcc(src, "-o", exe, "--double", *flags)
        assert r.returncode == 0, r.stderr
        tag = len(outs)
        args = ["-o-hist", f"h{tag}", *[a for o in ("last", "len", "t1", "u1", "total")
                                         for a in (f"-o-{o}", f"{o}{tag}.nrrd")], "-n", "2"]
        if not flags:
            args.append("-v")      # the peak memory line
        rr = subprocess.run([str(exe), *args], cwd=tmp_path, capture_output=True, text=True,
                            timeout=600, check=False)
        assert rr.returncode == 0 and not sanitizer_findings(rr.stderr), rr.stderr[-3000:]
        if not flags:
            peak = float(re.search(r"peak memory ([\d.]+) MiB", rr.stderr).group(1))
            assert peak < 64, rr.stderr
        outs[flags] = {o: (tmp_path / f"{o}{tag}.nrrd").read_bytes() for o in ("last", "len", "t1", "u1", "total")}
        outs[flags]["hist"] = [(tmp_path / f"h{tag}-{p}.nrrd").read_bytes() for p in ("len", "data")]
    assert outs[()] == outs[("--sanitize=address,undefined",)] == outs[("--sanitize=thread",)]
    read = lambda o: nrrd.read(str(tmp_path / f"{o}0.nrrd"))[0]  # noqa: E731
    i = np.arange(4)
    np.testing.assert_array_equal(read("last"), (n - 1) * (i + 1))
    np.testing.assert_array_equal(read("len"), [n + 10 * (n + 1) + 100 * (n + 1)] * 4)
    np.testing.assert_array_equal(read("t1"), [1.5] * 4)
    np.testing.assert_array_equal(read("u1"), [2.5] * 4)
    np.testing.assert_array_equal(read("total"), (i + 1) * n * (n - 1) / 2 + 1.5)
    assert split(*seq_output(SimpleNamespace(workdir=tmp_path), "h0")) == [[float(s * 10 + k) for s in range(30)] for k in range(4)]
