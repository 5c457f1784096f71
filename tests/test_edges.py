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


# ---- paths the compiler reads and writes ----

SIMPLE = grid("real(i)")


def test_output_that_is_the_source_is_refused(tmp_path):
    src = tmp_path / "p.diderot"
    src.write_text(SIMPLE)
    (tmp_path / "link").symlink_to(src)
    for out in (src, tmp_path / "link"):
        r = dcc(src, "-o", out)
        no_traceback(r)
        assert r.returncode == 1
        assert r.stderr.strip() == f"dcc: error: cannot write '{out}': it is the source file"
        assert src.read_text() == SIMPLE
    r = dcc(src, "--emit-c", src, "--stop-after", "c")
    assert r.returncode == 1 and "it is the source file" in r.stderr and src.read_text() == SIMPLE


def test_outputs_that_cannot_be_written(tmp_path):
    src = tmp_path / "p.diderot"
    src.write_text(SIMPLE)
    cases = {("-o", tmp_path / "no/such/x"): f"no such directory '{tmp_path / 'no/such'}'",
             ("-o", tmp_path): "it is a directory",
             ("--emit-c", tmp_path / "no/x.c"): f"no such directory '{tmp_path / 'no'}'"}
    for (flag, path), why in cases.items():
        r = dcc(src, flag, path)
        no_traceback(r)
        assert r.returncode == 1, r.stderr
        assert r.stderr.strip() == f"dcc: error: cannot write '{path}': {why}"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.diderot"]
    import os
    import stat
    if os.path.exists("/dev/full"):      # streamed into (never replaced), and the write error said
        r = dcc(src, "-o", "/dev/full")
        assert r.returncode == 1
        assert r.stderr.strip() == "dcc: error: cannot write '/dev/full': No space left on device"
        assert stat.S_ISCHR(os.stat("/dev/full").st_mode)


def test_sources_that_cannot_be_read(tmp_path):
    r = dcc("-o", tmp_path / "x", tmp_path)
    assert r.returncode == 1 and r.stderr.strip() == f"dcc: error: cannot read '{tmp_path}': it is a directory"
    r = dcc("--check", tmp_path / "none.diderot")
    assert r.returncode == 1 and "no such file" in r.stderr
    r = dcc("--check", "/dev/null")       # an empty program, not a missing file
    no_traceback(r)
    assert r.returncode == 1 and r.stderr.startswith("/dev/null:1:1: error: the program has no strand")


def test_executable_into_a_fifo_and_through_a_symlink(tmp_path):
    """Written into what is there (a FIFO gets the bytes and stays a FIFO); a link is
    followed (the link stays, its target becomes the executable)."""
    import os
    import stat
    import threading
    src = tmp_path / "p.diderot"
    src.write_text(SIMPLE)
    assert dcc(src, "-o", tmp_path / "p").returncode == 0
    target = tmp_path / "target"
    target.write_text("old")
    (tmp_path / "link").symlink_to(target)
    r = dcc(src, "-o", tmp_path / "link")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "link").is_symlink() and target.read_bytes() == (tmp_path / "p").read_bytes()
    assert run(tmp_path / "link", "-o", "l.nrrd").returncode == 0
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    got = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_bytes()))
    reader.start()
    r = dcc(src, "-o", fifo)
    reader.join(60)
    assert r.returncode == 0, r.stderr
    assert got == [(tmp_path / "p").read_bytes()] and stat.S_ISFIFO(os.stat(fifo).st_mode)


def test_byte_order_mark_is_ignored(tmp_path):
    src = tmp_path / "bom.diderot"
    src.write_bytes(b"\xef\xbb\xbf" + SIMPLE.encode())
    assert list(compile_and_run(tmp_path, "\ufeff" + SIMPLE, "bom")) == [0, 1, 2, 3]
    src.write_bytes(b"\xef\xbb\xbfreal x = true;\n" + SIMPLE.encode())
    r = dcc("--check", src)
    assert r.returncode == 1 and r.stderr.startswith(f"{src}:1:10: error: type mismatch")
    assert r.stderr.splitlines()[1].strip() == "real x = true;"


# ---- the C compiler ----

def test_cc_with_words_is_split_as_a_shell_would(tmp_path):
    """CC="wrapper gcc -DX" (as ccache is used): every compile goes through the
    wrapper with the extra flag, and the program works."""
    import os
    import stat
    log = tmp_path / "log"
    wrap = tmp_path / "wrap"
    wrap.write_text(f'#!/bin/sh\necho "$@" >> {log}\nexec "$@"\n')
    wrap.chmod(wrap.stat().st_mode | stat.S_IXUSR)
    src = tmp_path / "p.diderot"
    src.write_text(SIMPLE)
    env = dict(os.environ, CC=f"{wrap} cc -DDCC_TEST_FROM_CC=1", DCC_CACHE_DIR=str(tmp_path / "cache"))
    r = dcc(src, "-o", tmp_path / "p", env=env)
    assert r.returncode == 0, r.stderr
    calls = log.read_text().splitlines()
    assert any("prog.c" in c for c in calls) and any("world.c" in c for c in calls)
    assert all(c.startswith("cc -DDCC_TEST_FROM_CC=1 ") for c in calls)
    assert run(tmp_path / "p", "-o", "p.nrrd").returncode == 0


def test_missing_c_compiler_is_said_clearly(tmp_path):
    import os
    src = tmp_path / "p.diderot"
    src.write_text(SIMPLE)
    r = dcc(src, "-o", tmp_path / "p", "--no-cache", env=dict(os.environ, CC="no-such-cc -O2"))
    no_traceback(r)
    assert r.returncode == 1
    assert r.stderr.strip() == ("dcc: error: no C compiler found: $CC is 'no-such-cc -O2', and 'no-such-cc' "
                                "is not on the PATH (install gcc or clang, or set CC)")
    assert not (tmp_path / "p").exists()


# ---- names that reach C text, and the cache ----

def test_trigraph_in_the_file_name(tmp_path):
    src = tmp_path / "a??=b??!c??-.diderot"
    src.write_text(SIMPLE)
    r = dcc(src, "-o", tmp_path / "tri")
    assert r.returncode == 0, r.stderr
    h = run(tmp_path / "tri", "-h")
    assert h.returncode == 0 and "compiled by dcc from a??=b??!c??-.diderot" in h.stdout


def test_source_cache_tells_files_apart_by_name(tmp_path):
    text = grid("real(i) + 0.25")       # the same text under two names, compiled with the cache
    for name in ("first", "second"):
        (tmp_path / f"{name}.diderot").write_text(text)
        assert dcc(tmp_path / f"{name}.diderot", "-o", tmp_path / name).returncode == 0
    for name in ("first", "second"):
        assert f"compiled by dcc from {name}.diderot" in run(tmp_path / name, "-h").stdout


# ---- integers: C's results, overflow and division by zero are errors ----

def c_div(a: int, b: int) -> int:
    q = abs(a) // abs(b)
    return q if (a < 0) == (b < 0) else -q


@pytest.mark.parametrize("expr, message", [
    ("7 / 0", "integer division by zero: 7 / 0"),
    ("7 % (2 - 2)", "integer division by zero: 7 % 0"),
    ("2147483647 + 1", "integer overflow: 2147483647 + 1 = 2147483648 does not fit in a 32-bit int"),
    ("-2147483647 - 2", "integer overflow: -2147483647 - 2 = -2147483649 does not fit in a 32-bit int"),
    ("65536 * 65536", "integer overflow: 65536 * 65536 = 4294967296 does not fit in a 32-bit int"),
    ("(-2147483647 - 1) / -1", "integer overflow: -2147483648 / -1 = 2147483648 does not fit"),
    ("|-2147483647 - 1|", "integer overflow: abs(-2147483648) = 2147483648 does not fit"),
])
def test_constant_int_errors_are_diagnosed(tmp_path, expr, message):
    src = tmp_path / "c.diderot"
    src.write_text(grid(f"i + ({expr})", "int"))
    r = dcc(src, "-o", tmp_path / "c")
    no_traceback(r)
    assert r.returncode == 1
    head, line, caret = r.stderr.splitlines()[:3]
    assert head.startswith(f"{src}:3:20: error: {message}")
    assert line.strip().startswith("update { o = i + (") and caret.strip().startswith("^~")
    assert not (tmp_path / "c").exists()


def test_constant_ints_that_fit_compile_to_c_results(tmp_path):
    """-7 / 2 = -3 and -7 % 3 = -1 (truncation, as C); 64-bit constants with --long-int."""
    got = compile_and_run(tmp_path, grid("i + (-7 / 2) * 100 + 10 * (-7 % 3) + (-2147483647 - 1) % -1", "int"))
    assert list(got) == [i - 300 - 10 for i in range(4)]
    src = tmp_path / "l.diderot"
    src.write_text(grid("i + 2147483647 * 4", "int"))
    assert dcc(src, "-o", tmp_path / "l", "--long-int").returncode == 0
    assert run(tmp_path / "l", "-o", "l.nrrd").returncode == 0
    assert list(nrrd.read(str(tmp_path / "l.nrrd"))[0]) == [i + 2147483647 * 4 for i in range(4)]


INTS = """input int a = 0;
input int b = 1;
strand s(int i) {
  output int q = 0;
  output int r = 0;
  output int p = 0;
  output int n = 0;
  update { q = (a + i) / b; r = (a - i) % b; p = a * (i + 1); n = -|a - i|; stabilize; }
}
initially [ s(i) | i in 0..3 ];
"""
OUTS = ("-o-q", "q.nrrd", "-o-r", "r.nrrd", "-o-p", "p.nrrd", "-o-n", "n.nrrd")


@pytest.fixture(scope="module")
def ints_ubsan(tmp_path_factory):
    """INTS built with UBSan (the runtime too), every finding fatal."""
    import os
    d = tmp_path_factory.mktemp("ints")
    (d / "ints.diderot").write_text(INTS)
    env = dict(os.environ, CC="cc -fsanitize=undefined -fno-sanitize-recover=all",
               DCC_CACHE_DIR=str(d / "cache"))
    r = dcc(d / "ints.diderot", "-o", d / "ints", env=env)
    assert r.returncode == 0, r.stderr
    return d / "ints"


@pytest.mark.parametrize("a, b", [(-7, 2), (7, -2), (-1000003, 7), (1000003, -13), (0, -5), (536870911, 3),
                                  (-536870912, -1)])
def test_run_time_ints_follow_c(ints_ubsan, a, b):
    r = run(ints_ubsan, "-a", a, "-b", b, *OUTS)
    assert r.returncode == 0 and "runtime error" not in r.stderr, r.stderr
    out = {k: list(nrrd.read(str(ints_ubsan.parent / f"{k}.nrrd"))[0]) for k in "qrpn"}
    rng = range(4)
    assert out["q"] == [c_div(a + i, b) for i in rng]
    assert out["r"] == [(a - i) - b * c_div(a - i, b) for i in rng]
    assert out["p"] == [a * (i + 1) for i in rng]
    assert out["n"] == [-abs(a - i) for i in rng]


@pytest.mark.parametrize("a, b, strand, what", [
    (5, 0, 0, "8:16: integer division by zero in 5 / 0"),
    (2147483647, 1, 1, "8:16: integer overflow in 2147483647 + 1"),
    (-2147483648, -1, 0, "8:16: integer overflow in -2147483648 / -1"),
    (3, 0, 0, "8:16: integer division by zero in 3 / 0"),
    (-2147483647, 1, 1, "8:50: integer overflow in -2147483647 * 2"),
])
def test_run_time_int_errors_are_reported(ints_ubsan, a, b, strand, what):
    for f in "qrpn":
        (ints_ubsan.parent / f"{f}.nrrd").unlink(missing_ok=True)
    r = run(ints_ubsan, "-a", a, "-b", b, *OUTS)
    assert r.returncode == 1 and "runtime error" not in r.stderr
    assert r.stderr.strip() == f"{ints_ubsan}: error in strand {strand} (update, superstep 0): ints.diderot:{what}"
    assert not any((ints_ubsan.parent / f"{f}.nrrd").exists() for f in "qrpn")


# ---- executables: inputs, outputs, signals ----

@pytest.fixture(scope="module")
def exes(tmp_path_factory):
    """fig2, a two-output grid, a program with real defaults (float and --double),
    one with an empty grid and one whose output is large, in one directory."""
    d = tmp_path_factory.mktemp("exes")
    progs = {
        "fig2": (ROOT / "programs/paper/fig2.diderot").read_text(),
        "two": "strand s(int i) {\n  output real a = real(i);\n  output real b = 2.0*real(i);\n"
               "  update { stabilize; }\n}\ninitially [ s(i) | i in 0..3 ];\n",
        "defs": "input real step = 0.005;\ninput vec3 v = [0.1, 1.0/3.0, 1e-7];\n"
                "input vec3 w = [10, 1000000, 2.5e20];\n"
                "strand s(int i) { output real o = step + v[0]; update { stabilize; } }\n"
                "initially [ s(i) | i in 0..1 ];\n",
        "empty": "input int n = 0;\nstrand s(int i, int j) {\n  output vec2 o = [0, 0];\n"
                 "  update { o = [real(i), real(j)]; stabilize; }\n}\n"
                 "initially [ s(i, j) | i in 0..n-1, j in 0..2 ];\n",
        "big": "strand s(int i) {\n  output vec4 o = [0, 0, 0, 0];\n  update { o = [real(i), 1, 2, 3]; "
               "stabilize; }\n}\ninitially [ s(i) | i in 0..(1 << 23) - 1 ];\n".replace("(1 << 23)", "8388608"),
    }
    for name, text in progs.items():
        (d / f"{name}.diderot").write_text(text)
        r = dcc(d / f"{name}.diderot", "-o", d / name)
        assert r.returncode == 0, r.stderr
    r = dcc(d / "defs.diderot", "-o", d / "defs_d", "--double")
    assert r.returncode == 0, r.stderr
    from dcc.data import synth
    synth.write_nrrd(synth.sphere(), d / "vol.nrrd", encoding="raw")
    return d


FIG2 = ["-camEye", "5", "0", "0", "-camDepth", "6", "-camFOV", "20", "-rayStep", "0.05", "-thick", "0.1",
        "-v0", "0.3", "-vol", "vol.nrrd"]


def one_line(r: subprocess.CompletedProcess) -> str:
    assert r.returncode == 1, (r.returncode, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    return lines[0]


@pytest.mark.parametrize("flag, values", [("-rayStep", ["nan"]), ("-thick", ["inf"]), ("-v0", ["-inf"]),
                                          ("-camEye", ["1", "nan", "2"]), ("-rayStep", ["1e999"])])
def test_real_inputs_refuse_nan_and_inf(exes, flag, values):
    args = list(FIG2)
    i = args.index(flag)
    args[i + 1:i + 1 + len(values)] = values
    bad = next(v for v in values if v not in ("1", "2"))
    r = run(exes / "fig2", *args, "-imgRes", "4", "-o", "nan.nrrd")
    assert one_line(r) == f"{exes / 'fig2'}: bad value '{bad}' for {flag} (expected a finite real)"
    assert not (exes / "nan.nrrd").exists()


@pytest.mark.parametrize("value", ["nan", "4.0", "1e3", "3000000000", "four", ""])
def test_sizes_must_be_ints(exes, value):
    r = run(exes / "fig2", *FIG2, "-imgRes", value, "-o", "size.nrrd")
    assert one_line(r) == f"{exes / 'fig2'}: bad value '{value}' for -imgRes (expected int)"
    assert not (exes / "size.nrrd").exists()


def test_worker_counts_zero_and_huge_give_the_same_image(exes):
    """-n 0 is one worker per core; -n 10000 is capped (1024 workers); same pixels as -n 1."""
    images = []
    for n in ("1", "0", "10000"):
        r = run(exes / "fig2", *FIG2, "-imgRes", "6", "-n", n, "-o", f"n{n}.nrrd")
        assert r.returncode == 0, r.stderr
        images.append((exes / f"n{n}.nrrd").read_bytes())
    assert images[0] == images[1] == images[2]


def test_help_shows_defaults_in_shortest_form(exes):
    out = run(exes / "defs", "-h").stdout
    assert "(default: 0.005)" in out and "(default: 0.1 0.33333334 1e-07)" in out
    assert "(default: 10 1000000 2.5e+20)" in out         # not 1e+01, 1e+06
    out = run(exes / "defs_d", "-h").stdout
    assert "(default: 0.005)" in out and "(default: 0.1 0.3333333333333333 1e-07)" in out
    assert "(default: 10 1000000 2.5e+20)" in out


def test_output_dash_is_standard_output(exes):
    r = subprocess.run([str(exes / "two"), "-o-a", "-", "-o-b", "b.nrrd"], cwd=exes, capture_output=True,
                       check=False, timeout=60)
    assert r.returncode == 0, r.stderr
    assert not (exes / "-").exists()
    assert run(exes / "two", "-o-a", "a.nrrd", "-o-b", "b.nrrd").returncode == 0
    assert r.stdout == (exes / "a.nrrd").read_bytes()


@pytest.mark.parametrize("a, b", [("x.nrrd", "x.nrrd"), ("x.nrrd", "./x.nrrd"), ("-", "-"),
                                  ("sub/../x.nrrd", "x.nrrd")])
def test_two_outputs_may_not_share_a_file(exes, a, b):
    (exes / "sub").mkdir(exist_ok=True)
    (exes / "x.nrrd").unlink(missing_ok=True)
    r = run(exes / "two", "-o-a", a, "-o-b", b)
    assert one_line(r) == f"{exes / 'two'}: outputs 'a' and 'b' are both written to '{b}'"
    assert not (exes / "x.nrrd").exists()
    assert run(exes / "two", "-o-a", "/dev/null", "-o-b", "/dev/null").returncode == 0


def test_empty_grids_write_empty_outputs(exes):
    r = run(exes / "empty", "-o", "e.nrrd")
    assert r.returncode == 0, r.stderr
    data, hdr = nrrd.read(str(exes / "e.nrrd"))
    assert list(hdr["sizes"]) == [2, 3, 0] and data.size == 0
    r = run(exes / "fig2", *FIG2, "-imgRes", "0", "-o", "e0.nrrd")
    assert r.returncode == 0, r.stderr
    data, hdr = nrrd.read(str(exes / "e0.nrrd"))
    assert list(hdr["sizes"]) == [4, 0, 0] and data.size == 0


def test_volume_header_claiming_petabytes_is_refused_before_allocating(exes):
    """10 bytes of data claiming 10^15 floats (and 40 GB in gzip, under a 2 GB address
    space limit): 'truncated' at once, not an allocation of the claim."""
    import resource
    for enc, payload, claim in (("raw", b"\0" * 10, (100000, 100000, 100000)),
                                ("gzip", __import__("gzip").compress(b"\0" * 64), (1000, 1000, 10000))):
        path = exes / f"huge-{enc}.nrrd"
        path.write_bytes(b"NRRD0004\ntype: float\ndimension: 3\nsizes: %d %d %d\nencoding: %s\n"
                         b"endian: little\n\n" % (*claim, enc.encode()) + payload)
        args = list(FIG2)
        args[args.index("-vol") + 1] = path.name

        def cap():
            resource.setrlimit(resource.RLIMIT_AS, (2 << 30, 2 << 30))
        r = subprocess.run([str(exes / "fig2"), *args, "-imgRes", "4", "-o", "h.nrrd"], cwd=exes,
                           capture_output=True, text=True, check=False, timeout=60, preexec_fn=cap)
        n = claim[0] * claim[1] * claim[2]
        assert one_line(r).startswith(f"{exes / 'fig2'}: input 'vol': '{path.name}' has truncated data: "
                                      f"expected {n} values, but its {len(payload)} bytes of data hold at most")
        assert not (exes / "h.nrrd").exists()


def _leftovers(d: Path) -> list[str]:
    return sorted(p.name for p in d.iterdir() if ".tmp-" in p.name)


def test_file_size_limit_during_the_write_leaves_no_temporary(exes):
    """SIGXFSZ (RLIMIT_FSIZE of 1 MB, a 128 MB output) ends the run mid-write: the
    temporary file is removed, the previous output stays as it was."""
    import resource
    import signal
    (exes / "big.nrrd").write_text("previous")

    def cap():
        resource.setrlimit(resource.RLIMIT_FSIZE, (1 << 20, 1 << 20))
    r = subprocess.run([str(exes / "big"), "-o", "big.nrrd"], cwd=exes, capture_output=True, check=False,
                       timeout=120, preexec_fn=cap)
    assert r.returncode == -signal.SIGXFSZ
    assert _leftovers(exes) == [] and (exes / "big.nrrd").read_text() == "previous"


@pytest.mark.parametrize("sig", ["SIGINT", "SIGTERM"])
def test_signal_during_the_write_leaves_no_temporary(exes, sig):
    """The signal is sent as soon as the temporary file appears; whether it lands
    during the write or after the rename, no temporary file is left."""
    import os
    import signal
    import time
    out = exes / f"sig-{sig}"
    out.mkdir()
    p = subprocess.Popen([str(exes / "big"), "-o", "big.nrrd"], cwd=out, stdout=subprocess.DEVNULL,
                         stderr=subprocess.PIPE)
    while p.poll() is None and not _leftovers(out):
        time.sleep(0.0005)
    if p.poll() is None:
        os.kill(p.pid, getattr(signal, sig))
    rc = p.wait(timeout=120)
    assert _leftovers(out) == []
    assert rc in (-getattr(signal, sig), 0)
    if rc != 0:
        assert not (out / "big.nrrd").exists()


# ---- strands that never stabilize ----

def test_strands_that_only_die_or_run_to_the_limit_compile(tmp_path):
    """No reachable `stabilize`: once an internal error (an unused dcc_strand_stabilize
    warning in build).  A collection whose strands all die writes empty outputs;
    strands stopped by -l hold the state of their last update."""
    src = tmp_path / "dies.diderot"
    src.write_text("strand s(int i) {\n  output real o = 0;\n  update { o = real(i); die; }\n}\n"
                   "initially { s(i) | i in 0..3 };\n")
    r = dcc(src, "-o", tmp_path / "dies")
    assert r.returncode == 0, r.stderr
    r = run(tmp_path / "dies", "-o", "dies.nrrd")
    assert r.returncode == 0 and "no stable strands" in r.stderr
    assert nrrd.read(str(tmp_path / "dies.nrrd"))[0].size == 0
    got = compile_and_run(tmp_path, "strand s(int i) {\n  output real o = 0;\n"
                          "  update { o += 1.0 + real(i); }\n}\ninitially [ s(i) | i in 0..3 ];\n",
                          "limit", "-l", "5")
    assert list(got) == [5.0 * (1 + i) for i in range(4)]
