"""Edges a new user meets (issue 9): deep and long programs, the integer semantics,
paths the compiler cannot read or write, the C compiler from $CC, names in C text."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import nrrd
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


def dcc(*args, env=None, cwd=ROOT) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "dcc", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, check=False, env=env, timeout=600)


def run(exe: Path, *args, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run([str(exe), *map(str, args)], capture_output=True, text=True,
                          cwd=cwd or exe.parent, check=False, timeout=120)


def no_traceback(r: subprocess.CompletedProcess) -> None:
    assert "Traceback" not in r.stderr and "internal compiler error" not in r.stderr, r.stderr


def grid(expr: str, ty: str = "real", n: int = 3) -> str:
    return (f"strand s(int i) {{\n  output {ty} o = 0;\n  update {{ o = {expr}; stabilize; }}\n}}\n"
            f"initially [ s(i) | i in 0..{n} ];\n")


def compile_and_run(tmp_path: Path, text: str, name: str = "p", *run_args) -> np.ndarray:
    src = tmp_path / f"{name}.diderot"
    src.write_text(text)
    r = dcc(src, "-o", tmp_path / name)
    no_traceback(r)
    assert r.returncode == 0, r.stderr
    r = run(tmp_path / name, "-o", f"{name}.nrrd", *run_args)
    assert r.returncode == 0, r.stderr
    return nrrd.read(str(tmp_path / f"{name}.nrrd"))[0]


# ---- deep and long expressions compile (the phases run on a deep stack) ----

@pytest.mark.parametrize("case", ["sum340", "parens400", "neg1000"])
def test_deep_expressions_compile_and_compute(tmp_path, case):
    expr = {"sum340": " + ".join(f"real(i)*{k}.0" for k in range(340)),
            "parens400": "(" * 400 + "real(i)" + ")" * 400,
            "neg1000": "-" * 1000 + "real(i)"}[case]
    got = compile_and_run(tmp_path, grid(expr), case)
    scale = sum(range(340)) if case == "sum340" else 1
    assert list(got) == [scale * i for i in range(4)]


def test_3000_term_sums_compile(tmp_path):
    """A long sum written by a tool: ints exactly, reals to float rounding."""
    got = compile_and_run(tmp_path, grid(" + ".join(f"i*{k}" for k in range(3000)), "int"), "isum")
    assert list(got) == [i * (2999 * 3000 // 2) for i in range(4)]
    got = compile_and_run(tmp_path, grid(" + ".join(f"real(i)*{k % 7}.5" for k in range(3000))), "rsum")
    want = np.array([i * sum(k % 7 + 0.5 for k in range(3000)) for i in range(4)])
    assert np.allclose(got, want, rtol=1e-5)


def test_nesting_beyond_the_limit_is_a_diagnostic(tmp_path):
    from dcc.parser import MAX_NESTING
    src = tmp_path / "deep.diderot"
    src.write_text(grid("-" * (MAX_NESTING + 1) + "real(i)"))
    r = dcc("--check", src)
    no_traceback(r)
    assert r.returncode == 1
    head = r.stderr.splitlines()[0]
    assert head.startswith(f"{src}:3:") and f"nested too deeply (more than {MAX_NESTING} levels)" in head
    assert r.stderr.splitlines()[2].strip().startswith("^")
