"""`const` globals and their compile-time values, `dcc --C<name>=<value>` (2.0): the value
replaces the initialiser (ints, reals, tensors, strings), each build caches separately,
and a wrong flag is a diagnostic at the declaration (exit 1, no traceback)."""

from __future__ import annotations

import numpy as np
import pytest

from dcc.parser.consts import split_const_flags
from tests.e2e.conftest import Compiled, dcc

SRC = """#version 2.0
const int N = 3;
const real s = 0.5;
const string tag = "a";
const vec2 d = [1, 2];
input real notc = 1;
strand S(int i) {
  output real o = real(i) * s + d[1];
  update { print(tag, "\\n"); stabilize; }
}
create_array { S(i) | i in 0..N-1 }
"""


def build(tmp_path, *flags: str) -> Compiled:
    src = tmp_path / "c.diderot"
    src.write_text(SRC)
    r = dcc(src, "-o", tmp_path / "c", "--double", *flags)
    assert r.returncode == 0, r.stderr
    return Compiled(tmp_path / "c", tmp_path)


def test_split_const_flags() -> None:
    assert split_const_flags(["a.diderot", "--CN=4", "-o", "x", "--Cs=1e-3", "--CN=5"]) == (
        ["a.diderot", "-o", "x"], (("s", "1e-3"), ("N", "5")))
    assert split_const_flags(["--C=1", "--CN", "-C", "--Cx=a=b"]) == (["--C=1", "--CN", "-C"],
                                                                       (("x", "a=b"),))


@pytest.mark.parametrize("flags, n, s, d1, tag", [
    ((), 3, 0.5, 2, "a"),
    (("--CN=5", "--Cs=2", "--Cd=[0,10]", "--Ctag=zz"), 5, 2.0, 10, "zz"),
    (("--CN=2*3", "--Cs=-0.25", '--Ctag="x y"'), 6, -0.25, 2, "x y"),
])
def test_const_values(tmp_path, flags, n, s, d1, tag) -> None:
    exe = build(tmp_path, *flags)
    r = exe.run("-o", "o.nrrd")
    np.testing.assert_array_equal(exe.output("o.nrrd"), np.arange(n) * s + d1)
    assert r.stdout == f"{tag}\n" * n


def test_each_value_is_its_own_build(tmp_path) -> None:
    """The compilation cache keys on the values: rebuilding with another value is not stale."""
    for n in (4, 2, 4):
        exe = build(tmp_path, f"--CN={n}")
        exe.run("-o", "o.nrrd")
        assert exe.output("o.nrrd").shape == (n,)


@pytest.mark.parametrize("flag, where, msg", [
    ("--CN=1.5", "c.diderot:2:15:", "type mismatch in initialization of 'N': expected int but got real"),
    ("--Cnotc=2", "c.diderot:6:1:", "--Cnotc=2: 'notc' is an input; only 'const' declarations"),
    ("--Cq=1", "c.diderot:11:", "--Cq=1: the program has no constant 'q'"),
    ("--CN=1 +", "c.diderot:2:15:", "--CN=1 +: '1 +' is not an expression"),
])
def test_bad_values_are_diagnostics(tmp_path, flag, where, msg) -> None:
    src = tmp_path / "c.diderot"
    src.write_text(SRC)
    r = dcc(src, "--check", flag)
    assert r.returncode == 1 and where in r.stderr and msg in r.stderr, r.stderr
    assert "Traceback" not in r.stderr


def test_override_changes_sizes(tmp_path) -> None:
    """--CN also changes the sizes that name N (tensor[N], zeros[N], the grid)."""
    src = tmp_path / "z.diderot"
    src.write_text("#version 2.0\nconst int N = 3;\nstrand S(int i) {\n  output tensor[N] v = zeros[N];\n"
                   "  update { stabilize; }\n}\ncreate_array { S(i) | i in 0..N-1 }\n")
    for n in (3, 5):
        r = dcc(src, "-o", tmp_path / "z", f"--CN={n}")
        assert r.returncode == 0, r.stderr
        exe = Compiled(tmp_path / "z", tmp_path)
        exe.run("-o", "v.nrrd")
        assert exe.output("v.nrrd").shape == (n, n)
