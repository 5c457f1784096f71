"""Type checking of `@` and of sequence values (reference-semantics 2): what each
form becomes in the typed AST, the coercions it applies, and the mistakes it refuses."""

from __future__ import annotations

import pytest

from dcc import ast as A
from dcc.diagnostics import CompileError
from dcc.parser import parse
from dcc.typecheck import check


def typed_init(decls: str, expr: str, ty: str = "real[]") -> A.Expr:
    """The typed initialiser of a global `ty g = expr;` (2.0 syntax)."""
    src = (f"#version 2.0\n{decls}{ty} g = {expr};\nstrand S(int i) {{\n  output real o = 0;\n"
           f"  update {{ stabilize; }}\n}}\ncreate_array {{ S(i) | i in 0..1 }}\n")
    t = check(parse(src), src)
    return next(d for d in t.decls if isinstance(d, A.GlobalDecl) and d.name == "g").init


@pytest.mark.parametrize("expr, op, argtypes", [
    ("s @ 1.0", "dseq_append", ["real{}", "real"]),
    ("s @ 2", "dseq_append", ["real{}", "real"]),            # int -> real
    ("2.5 @ s", "dseq_prepend", ["real", "real{}"]),
    ("s @ s", "dseq_concat", ["real{}", "real{}"]),
    ("s @ {1, 2}", "dseq_concat", ["real{}", "real{}"]),     # fixed literal, ints -> reals, as T[]
    ("{} @ s", "dseq_concat", ["real{}", "real{}"]),
    ("s @ {}", "dseq_concat", ["real{}", "real{}"]),
    ("{} @ 1.5", "dseq_append", ["real{}", "real"]),
])
def test_at_forms(expr, op, argtypes) -> None:
    e = typed_init("real[] s = {0.5};\n", expr)
    assert isinstance(e, A.Prim) and e.op == op and str(e.ty) == "real{}"
    assert [str(a.ty) for a in e.args] == argtypes
    assert all(not (isinstance(a, A.SeqCons) and a.ty.n is not None) for a in e.args)


def test_fixed_sequence_becomes_dynamic_explicitly() -> None:
    e = typed_init("real[2] f = {1.0, 2.0};\n", "f @ 3.0")
    assert e.args[0].op == "seq_to_dyn" and str(e.args[0].args[0].ty) == "real{2}"


def test_vector_elements_and_sequences_of_sequences() -> None:
    e = typed_init("vec3[] ps = {};\n", "ps @ [1, 2, 3]", "vec3[]")
    assert e.op == "dseq_append" and str(e.args[1].ty) == "vec3"
    e = typed_init("real[2][] qs = {};\nreal[2] q = {1.0, 2.0};\n", "qs @ q", "real[2][]")
    assert e.op == "dseq_append" and str(e.ty) == "real{2}{}"        # append, not concatenation


def test_comprehension_is_a_dynamic_sequence() -> None:
    e = typed_init("", "{ real(i) * 0.5 | i in 0..3 }")
    assert isinstance(e, A.Comprehension) and e.red == "" and str(e.ty) == "real{}"
    e = typed_init("int[] ks = {1, 2};\n", "{ k * k | k in ks }", "int[]")
    assert str(e.ty) == "int{}"


@pytest.mark.parametrize("decls, expr, ty, msg", [
    ("real[] a = {1.0};\nint[] b = {1};\n", "a @ b", "real[]",
     "cannot concatenate ('@') sequences of different element types: real[] and int[]"),
    ("vec3[] a = {};\n", "a @ 1.0", "vec3[]", "cannot append ('@') a value of type real to a sequence of vec3"),
    ("int[] a = {};\n", "1.5 @ a", "int[]", "cannot prepend ('@') a value of type real to a sequence of int"),
    ("", "1 @ 2", "real[]", "'@' needs a sequence operand, not int and int"),
    ("", "{} @ {}", "real[]", "cannot infer the element type of '{} @ {}'"),
    ("real[] a = {};\n", "a @ 1.0", "int[]", "real[]"),            # the result's type is checked too
])
def test_at_mistakes(decls, expr, ty, msg) -> None:
    with pytest.raises(CompileError) as info:
        typed_init(decls, expr, ty)
    assert any(msg in d.message for d in info.value.diags), [d.message for d in info.value.diags]


def test_one_point_oh_spelling() -> None:
    src = ("real{} s = {1.0};\nreal{} g = s @ 2.0 @ s;\nstrand S(int i) {\n  output real o = s{0};\n"
           "  update { stabilize; }\n}\ninitially [ S(i) | i in 0..1 ];\n")
    t = check(parse(src), src)
    g = next(d for d in t.decls if isinstance(d, A.GlobalDecl) and d.name == "g").init
    assert g.op == "dseq_concat" and g.args[0].op == "dseq_append"     # left-associative, as + and -
