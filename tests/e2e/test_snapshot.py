"""Snapshots (reference-semantics 5.7, 5.8): with `dcc --snapshot`, `-s N` writes the
state of the strands after creation (0000) and after every N steps (file NNNN is the
state after NNNN steps), to `-sp PREFIX` / `-sp-<name> PREFIX` (default: the output's
name) + `-NNNN.nrrd`, and `-len-NNNN` / `-data-NNNN` for dynamic sequences.  The programs'
states evolve in closed form, computed here per step."""

from __future__ import annotations

import nrrd
import numpy as np
import pytest

from tests.e2e.conftest import Compiled, dcc

GRID = """#version 2.0
strand S (int i) {
  output real x = real(i);
  output real[] h = {};
  int n = 0;
  update {
    x = 2.0 * x + 1.0;
    h = h @ x;
    n += 1;
    if (n >= 7) { stabilize; }
  }
}
create_array { S(i) | i in 0..2 }
"""


def build(tmp_path, text: str, name: str, *flags: str) -> Compiled:
    src = tmp_path / f"{name}.diderot"
    src.write_text(text)
    exe = tmp_path / name
    r = dcc(src, "-o", exe, "--check-ir", *flags)
    assert r.returncode == 0, r.stderr
    return Compiled(exe, tmp_path)


def x_after(i: int, k: int) -> float:
    """x_{k} = 2 x_{k-1} + 1 from x_0 = i: 2^k (i + 1) - 1."""
    return 2.0 ** k * (i + 1) - 1


def read(exe: Compiled, name: str):
    return nrrd.read(str(exe.workdir / name), index_order="C")[0]


def test_grid_snapshots_every_three_steps(tmp_path) -> None:
    exe = build(tmp_path, GRID, "grid", "--double", "--snapshot")
    r = exe.run("-s", "3", "-o-x", "x.nrrd", "-o-h", "h", "-sp-x", "xs")
    names = sorted(p.name for p in tmp_path.glob("*-0*.nrrd"))
    assert names == ["h-data-0003.nrrd", "h-data-0006.nrrd", "h-len-0000.nrrd", "h-len-0003.nrrd",
                     "h-len-0006.nrrd", "xs-0000.nrrd", "xs-0003.nrrd", "xs-0006.nrrd"]
    assert "h-data-0000.nrrd is not written" in r.stderr      # every sequence empty at creation
    for k in (0, 3, 6):
        np.testing.assert_array_equal(read(exe, f"xs-{k:04d}.nrrd"), [x_after(i, k) for i in range(3)])
        lens = read(exe, f"h-len-{k:04d}.nrrd")
        assert lens.tolist() == [[i * k, k] for i in range(3)]
        if k:
            data = read(exe, f"h-data-{k:04d}.nrrd")
            assert data.tolist() == [x_after(i, j) for i in range(3) for j in range(1, k + 1)]
    np.testing.assert_array_equal(read(exe, "x.nrrd"), [x_after(i, 7) for i in range(3)])


def test_limit_and_period(tmp_path) -> None:
    """-l 5 -s 2: 0000, 0002, 0004; the final outputs are the state after 5 steps."""
    exe = build(tmp_path, GRID, "grid_l", "--double", "--snapshot")
    exe.run("-s", "2", "-l", "5", "-o-x", "x.nrrd", "-o-h", "h")
    assert sorted(p.name for p in tmp_path.glob("x-*.nrrd")) == ["x-0000.nrrd", "x-0002.nrrd", "x-0004.nrrd"]
    np.testing.assert_array_equal(read(exe, "x-0004.nrrd"), [x_after(i, 4) for i in range(3)])
    np.testing.assert_array_equal(read(exe, "x.nrrd"), [x_after(i, 5) for i in range(3)])


def test_period_that_is_the_run_length(tmp_path) -> None:
    """A snapshot at the step where the last strand stabilizes (7): the state after 7 steps;
    at least four digits: 0007."""
    exe = build(tmp_path, GRID, "grid_7", "--double", "--snapshot")
    exe.run("-s", "7", "-o-x", "x.nrrd", "-o-h", "h")
    assert sorted(p.name for p in tmp_path.glob("x-*.nrrd")) == ["x-0000.nrrd", "x-0007.nrrd"]
    np.testing.assert_array_equal(read(exe, "x-0007.nrrd"), read(exe, "x.nrrd"))


PLAIN = """strand S (int i) {
  output vec2 p = [real(i), 0.0];
  int n = 0;
  update {
    p = p + [0.5, real(n)];
    n += 1;
    if (n >= 4 + i) { stabilize; }
  }
}
initially [ S(i) | i in 0..3 ];
"""


def test_independent_strands_one_output(tmp_path) -> None:
    """A program without supersteps (strands run on their own), 1.0 syntax, one output:
    -sp PREFIX; strand i stops after 4 + i steps, so later snapshots hold its final state."""
    exe = build(tmp_path, PLAIN, "plain", "--double", "--snapshot")
    exe.run("-s", "2", "-sp", "snap", "-o", "p.nrrd")
    assert sorted(p.name for p in tmp_path.glob("snap-*.nrrd")) == [f"snap-{k:04d}.nrrd" for k in (0, 2, 4, 6)]

    def p_after(i: int, k: int) -> list[float]:
        m = min(k, 4 + i)                    # steps strand i has taken
        return [i + 0.5 * m, m * (m - 1) / 2]
    for k in (0, 2, 4, 6):
        np.testing.assert_array_equal(read(exe, f"snap-{k:04d}.nrrd"), [p_after(i, k) for i in range(4)])
    np.testing.assert_array_equal(read(exe, "p.nrrd"), [p_after(i, 7) for i in range(4)])


COLLECTION = """#version 2.0
strand P (int i) {
  output real x = real(i);
  output int[] steps = {};
  int n = 0;
  update {
    n += 1;
    x = x + 0.25;
    steps = steps @ n;
    if (n == i) {
      if (i % 2 == 0) { stabilize; } else { die; }
    }
  }
}
create_collection { P(i) | i in 1..6 }
"""


def test_collection_snapshots_hold_the_alive_strands(tmp_path) -> None:
    """Strand i stops after i steps: stabilizes when i is even, dies when odd.  A snapshot
    holds every alive strand (active or stable) in strand order; the output the stable ones."""
    exe = build(tmp_path, COLLECTION, "coll", "--double", "--snapshot")
    files = {}
    for nw in (1, 2):
        exe.run("-s", "1", "-o-x", f"x{nw}.nrrd", "-o-steps", f"s{nw}", "-sp-x", f"x{nw}", "-sp-steps",
                f"s{nw}", "-n", str(nw))
        files[nw] = {p.name[len(f"x{nw}"):]: p.read_bytes() for p in tmp_path.glob(f"[xs]{nw}*.nrrd")}
    assert files[1] == files[2] and len(files[1]) > 20          # byte-identical for 1 and 2 workers

    def alive(k: int) -> list[int]:
        return [i for i in range(1, 7) if not (i % 2 == 1 and i <= k)]
    for k in range(0, 7):
        ids = alive(k)
        np.testing.assert_array_equal(read(exe, f"x1-{k:04d}.nrrd"), [i + 0.25 * min(k, i) for i in ids])
        lens = read(exe, f"s1-len-{k:04d}.nrrd")
        assert lens[:, 1].tolist() == [min(k, i) for i in ids]
        if k:
            assert read(exe, f"s1-data-{k:04d}.nrrd").tolist() == [j for i in ids for j in range(1, min(k, i) + 1)]
    np.testing.assert_array_equal(read(exe, "x1.nrrd"), [i + 0.25 * i for i in (2, 4, 6)])


def test_without_snapshot_flag_s_is_unknown(tmp_path) -> None:
    exe = build(tmp_path, GRID, "nosnap")
    r = exe.run("-s", "3", "-o-x", "x.nrrd", "-o-h", "h", check=False)
    assert r.returncode == 1 and "unknown option '-s'" in r.stderr
    r = exe.run("-sp-x", "a", check=False)
    assert r.returncode == 1 and "unknown option '-sp-x'" in r.stderr
    assert "-s,--snapshot" not in exe.run("-h").stdout
    assert "-s,--snapshot N" in build(tmp_path, GRID, "withsnap", "--snapshot").run("-h").stdout


@pytest.mark.parametrize("bad", ["-1", "x"])
def test_bad_period(tmp_path, bad) -> None:
    exe = build(tmp_path, GRID, "badp", "--snapshot")
    r = exe.run("-s", bad, check=False)
    assert r.returncode == 1 and "-s" in r.stderr and "Traceback" not in r.stderr
