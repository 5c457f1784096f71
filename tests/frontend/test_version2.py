"""The 2.0 syntax: each construct gives the same AST as its 1.0 spelling (up to spans),
and every paper program rewritten in 2.0 (programs/paper2) the same typed AST."""

from __future__ import annotations

import dataclasses
import math
import re
import subprocess
import sys

import pytest
from helpers import PAPER, ROOT, walk

from dcc import ast as A
from dcc.diagnostics import CompileError, Span
from dcc.parser import parse
from dcc.typecheck import check
from dcc.types import REAL

PAPER2 = ROOT / "programs" / "paper2"


def strip(node: object) -> object:
    """`node` as nested tuples without spans, source paths and versions (NaN == NaN)."""
    if isinstance(node, Span):
        return None
    if isinstance(node, float) and math.isnan(node):
        return "nan"
    if isinstance(node, tuple):
        return tuple(strip(x) for x in node)
    if isinstance(node, frozenset):
        return frozenset(strip(x) for x in node)
    if dataclasses.is_dataclass(node) and not isinstance(node, type):
        return (type(node).__name__,) + tuple(
            (f.name, strip(getattr(node, f.name))) for f in dataclasses.fields(node)
            if f.name not in ("span", "path", "version"))
    return node


def same(v1: str, v2: str, surface: bool = True) -> A.Program:
    """The typed ASTs of v1 and v2 are equal up to spans (and so are the parses, unless
    `surface` is false: `s[i]` is a tensor index until the checker sees a sequence)."""
    p1, p2 = parse(v1, "v1.diderot"), parse(v2, "v2.diderot")
    assert p1.version == "1.0" and p2.version == "2.0"
    assert not surface or strip(p1) == strip(p2)
    t1, t2 = check(p1, v1), check(p2, v2)
    assert strip(t1) == strip(t2)
    return t2


def test_strip_sees_differences() -> None:
    """The comparison can fail: a changed literal or operator is a different AST."""
    a, b, c = (parse(f"real x = {e};\n") for e in ("1 + 2", "1 + 3", "1 - 2"))
    assert strip(a) != strip(b) and strip(a) != strip(c)
    assert strip(parse("real x = 1;\n", "a")) == strip(parse("\n\nreal   x=1 ;", "b"))


STRAND = "strand S(int i) {{\n  output real o = 0;\n{body}\n  update {{ stabilize; }}\n}}\n"
ARRAY1 = "initially [ S(i) | i in 0..3 ];\n"
ARRAY2 = "create_array { S(i) | i in 0..3 }\n"


def program(decls: str = "", body: str = "", v: int = 1, tail: str = "") -> str:
    create = ARRAY1 if v == 1 else ARRAY2
    head = "" if v == 1 else "#version 2.0\n"
    return head + decls + STRAND.format(body=body) + tail + create


@pytest.mark.parametrize("v1, v2", [
    # creation of strands
    (ARRAY1, ARRAY2),
    ("initially { S(i) | i in 0..3 };\n", "create_collection { S(i) | i in 0..3 }\n"),
    ("initially [ S(i) | i in 0..3, j in 1..2 ];\n",
     "create_array { S(i) | i in 0..3, j in 1..2 };\n"),
], ids=["create_array", "create_collection", "create_array_2d"])
def test_creation(v1: str, v2: str) -> None:
    same(STRAND.format(body="") + v1, "#version 2.0\n" + STRAND.format(body="") + v2)


@pytest.mark.parametrize("d1, d2", [
    ("input real{} xs;\n", "input real[] xs;\n"),
    ("real{3} xs = {1.0, 2.0, 3.5};\n", "real[3] xs = {1.0, 2.0, 3.5};\n"),
    ("vec3{2}{} xs;\n", "vec3[2][] xs;\n"),
    ("real{3} xs = {1.0, 2.0, 3.5};\nreal y = xs{1};\n", "real[3] xs = {1.0, 2.0, 3.5};\nreal y = xs[1];\n"),
    ("input real{} xs;\nint n = length(xs);\nreal y = xs{n-1};\n",
     "input real[] xs;\nint n = length(xs);\nreal y = xs[n-1];\n"),
    ('input image(3)[] img = image("v.nrrd");\n', 'input image(3)[] img = load_image("v.nrrd");\n'),
    ('input vec3{} p = load("p.nrrd");\n', 'input vec3[] p = load_sequence("p.nrrd");\n'),
], ids=["dyn_seq_type", "fixed_seq_type", "nested_seq_type", "subscript", "length_subscript",
        "load_image", "load_sequence"])
def test_sequences_and_loading(d1: str, d2: str) -> None:
    t = same(program(d1), program(d2, v=2), surface="xs{" not in d1)
    if "xs[" in d2:
        assert any(isinstance(n, A.Prim) and n.op == "seq_index" for n in walk(t))


def test_global_update_block() -> None:
    g1, g2 = "global { int n = numActive(); }\n", "update { int n = numActive(); }\n"
    same(program(tail=g1), program(tail=g2, v=2))


def test_nan_identity_zeros() -> None:
    """nan[shape] is the tensor of NaNs; identity[d] and zeros[shape] have the right types."""
    assert strip(parse("real t = nan[2,2];\n")) == strip(parse("real t = [[nan, nan], [nan, nan]];\n"))
    src = program("mat3 a = identity[3];\ntensor[2,3] b = zeros[2,3];\nvec2 c = nan[2];\n", v=2)
    t = check(parse(src), src)
    assert [str(d.init.ty) for d in t.decls[:3]] == ["tensor[3,3]", "tensor[2,3]", "vec2"]
    bad = program("vec3 c = nan[2];\n", v=2)
    with pytest.raises(CompileError, match="expected vec3 but got vec2"):
        check(parse(bad), bad)


@pytest.mark.parametrize("d1, d2", [
    ("tensor[4] v = [1, 2, 3, 4];\n", "vec4 v = [1, 2, 3, 4];\n"),
    ("tensor[2,2] m = [[1, 2], [3, 4]];\n", "mat2 m = [[1, 2], [3, 4]];\n"),
    ("tensor[3,3] m = identity[3];\n", "mat3 m = identity[3];\n"),
    ("tensor[4,4] m = zeros[4,4];\n", "mat4 m = zeros[4,4];\n"),
], ids=["vec4", "mat2", "mat3", "mat4"])
def test_named_tensor_types(d1: str, d2: str) -> None:
    p1, p2 = check(parse(program(d1))), check(parse(program(d2, v=2)))
    assert strip(p1.decls[0].ty) == strip(p2.decls[0].ty) and strip(p1.decls[0].init) == strip(
        p2.decls[0].init)


def test_conditional_expression_and_ranges() -> None:
    """`e1 if c else e2` binds loosest; `lo..hi` ranges are inclusive in both syntaxes."""
    src = "real a = 1;\nreal b = a + 1 if a > 0 || a < -1 else a - 1;\n"
    t = same(program(src), program(src, v=2))
    cond = t.decls[1].init
    assert isinstance(cond, A.Cond) and cond.cond.op == "or"
    assert t.initially.iters[0].hi.value == 3  # 0..3: four strands (checked end to end)


def test_initialize_and_start_blocks_parse() -> None:
    src = program("real g = 1;\ninitialize { g = 2; }\n",
                  "  initialize { o = real(i); }\n  start { o += 1; }", v=2,
                  tail="start { g = 3; }\nupdate { g = 4; }\n")
    t = check(parse(src, "v2.diderot"), src)
    kinds = [d.kind for d in t.decls if isinstance(d, A.GlobalBlock)]
    assert kinds == ["initialize", "start", "update"]
    assert [m.name for m in t.strands[0].methods] == ["initialize", "start", "update"]


def test_const_declaration() -> None:
    t = check(parse(program("const int N = 3;\n", v=2)))
    assert t.decls[0].is_const and t.decls[0].init.value == 3
    bad = program("const int N = 3;\ninitialize { N = 4; }\n", v=2)
    with pytest.raises(CompileError, match="cannot assign to constant 'N'"):
        check(parse(bad), bad)


# ---------------------------------------------------------------- the paper's programs

PROGRAMS = sorted(PAPER.glob("*.diderot"))


@pytest.mark.parametrize("path", PROGRAMS, ids=lambda p: p.stem)
def test_paper_program_in_2_0_has_the_same_typed_ast(path) -> None:
    v1, v2 = path.read_text(encoding="utf-8"), (PAPER2 / path.name).read_text(encoding="utf-8")
    assert v2.startswith("#version 2.0\n")
    for old in ("initially", "global {", '= image("', 'load("'):
        assert old not in v2, (path.name, old)
    t1, t2 = check(parse(v1, str(path)), v1), check(parse(v2, path.name), v2)
    assert t2.version == "2.0"
    assert strip(t1) == strip(t2)


def test_paper2_is_up_to_date() -> None:
    """programs/paper2 is programs/paper through convert.py (rerun it after editing paper/)."""
    r = subprocess.run([sys.executable, str(PAPER2 / "convert.py"), "--check",
                        *map(str, PROGRAMS)], capture_output=True, text=True, check=False)
    assert r.returncode == 0, r.stderr


def test_diagnostics_spell_types_in_the_programs_syntax() -> None:
    """A 2.0 program's messages write sequence types as 2.0 does (real[3], vec3[2][])."""
    body = "real{3} xs = {true, false, true};\nvec3{2}{} ys = 1;\n"
    for v, want in ((1, ("real{3}", "bool{3}", "vec3{2}{}")), (2, ("real[3]", "bool[3]", "vec3[2][]"))):
        src = program(body if v == 1 else body.replace("{3}", "[3]").replace("{2}{}", "[2][]"), v=v)
        with pytest.raises(CompileError) as info:
            check(parse(src), src)
        text = " ".join(d.message for d in info.value.diags)
        assert all(w in text for w in want), text


def test_creation_over_a_sequence() -> None:
    """`S(x) | x in seq` is `S(seq{i}) | i in 0..length(seq)-1` (an index the program
    cannot name), with x free in the arguments but not under a comprehension binding x."""
    head = "input real{} xs;\nstrand S(real a, real b) {\n  output real o = a + b;\n  update { stabilize; }\n}\n"
    v1 = head + "initially { S(xs{x__index}, 2 * xs{x__index}) | x__index in 0..length(xs)-1 };\n"
    v2 = ("#version 2.0\n" + head.replace("real{}", "real[]")
          + "create_collection { S(x, 2 * x) | x in xs }\n")
    same(v1, v2)
    shadow = v2.replace("S(x, 2 * x)", "S(x, sum { x | x in {1.0, 2.0} })")
    t = check(parse(shadow), shadow)
    red = t.initially.args[1]
    assert isinstance(red, A.Comprehension) and isinstance(red.body, A.Var) and red.body.name == "x"


def test_sequence_literal_coerces_its_ints() -> None:
    """`real[3] s = {i, k, 0.5}` with int i, k (the original's steps example does this)."""
    src = program("int k = 2;\nreal[3] s = {k, 1, 0.5};\nreal[] d = {k, 3};\n", v=2)
    t = check(parse(src), src)
    s = t.decls[1].init
    assert str(s.ty) == "real{3}" and [e.ty == REAL for e in s.elems] == [True] * 3
    assert isinstance(s.elems[0], A.Prim) and s.elems[0].op == "int2real"
    d = t.decls[2].init        # fixed -> dynamic is an explicit seq_to_dyn
    assert str(d.ty) == "real{}" and d.op == "seq_to_dyn" and str(d.args[0].ty) == "real{2}"
    bad = program("real[2] s = {1, 2, 3};\n", v=2)
    with pytest.raises(CompileError, match=r"expected real\[2\] but got int\[3\]"):
        check(parse(bad), bad)


DIMS = """#version 2.0
const int D = 3;
const int N = D*2 - (7 / 2) + (-7 % 4) + 4;
input image(D)[D] img;
field#1(D)[D] F = ctmr ⊛ img;
real[N] xs = {1.0, 2, 3, 4};
tensor[D,D] M = identity[D] + zeros[D,D];
strand S(int i) {
  output tensor[D] o = M•[1, 2, 3];
  output real s = xs[N-1];
  update { stabilize; }
}
create_array { S(i) | i in 0..N-1 }
"""


def test_constants_as_sizes() -> None:
    """A const int's name stands for its value in sizes: N = 6 - 3 + (-3) + 4 = 4 (C's / and %)."""
    lit = (DIMS.replace("image(D)[D]", "image(3)[3]").replace("field#1(D)[D]", "field#1(3)[3]")
           .replace("real[N]", "real[4]").replace("tensor[D,D]", "tensor[3,3]")
           .replace("identity[D] + zeros[D,D]", "identity[3] + zeros[3,3]")
           .replace("tensor[D] o", "tensor[3] o"))
    assert "[D" not in lit and "(D)" not in lit
    bad = DIMS.replace("real[N] xs = {1.0, 2, 3, 4}", "real[N] xs = {1.0, 2}")
    with pytest.raises(CompileError, match=r"expected real\[4\] but got real\[2\]"):
        check(parse(bad), bad)
    good = DIMS.replace("D*2 - (7 / 2) + (-7 % 4) + 2", "D*2 - (7 / 2) + (-7 % 4) + 4")
    assert strip(check(parse(good), good)) == strip(check(parse(lit), lit))


@pytest.mark.parametrize("edit, msg", [
    (("const int D = 3;", "int D = 3;"), "size 'D' is not an int constant"),
    (("const int D = 3;", "const real D = 3;"), "size 'D' is not an int constant"),
    (("const int D = 3;", "input int D = 3;"), "size 'D' is not an int constant"),
    (("tensor[D,D] M", "tensor[Q,D] M"), "size 'Q' is not declared"),
    (("identity[D] + zeros[D,D]", "nan[D,D]"), "the sizes of 'nan[...]' must be int literals"),
])
def test_bad_sizes(edit, msg) -> None:
    src = DIMS.replace(*edit)
    with pytest.raises(CompileError, match=re.escape(msg)):
        check(parse(src), src)


def test_size_type() -> None:
    src = program("input image(2)[3] img;\nint[2] s = size(img);\n", v=2)
    t = check(parse(src), src)
    assert str(t.decls[1].init.ty) == "int{2}" and t.decls[1].init.op == "img_size"
    bad = program("input image(2)[3] img;\nint[3] s = size(img);\n", v=2)
    with pytest.raises(CompileError, match=r"expected int\[3\] but got int\[2\]"):
        check(parse(bad), bad)


def test_version_1_0_line() -> None:
    """`#version 1.0` is the default spelled out: the same program as without the line."""
    p0 = parse(program(), "a.diderot")
    p1 = parse("#version 1.0\n" + program(), "b.diderot")
    assert p1.version == "1.0" and strip(p0) == strip(p1)
