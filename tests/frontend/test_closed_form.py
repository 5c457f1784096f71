"""Closed-form field functions (2.0): parsing, the typed declaration, types and
continuity of the expressions built on them, and the checks of their bodies."""

from __future__ import annotations

import pytest
from helpers import expr_error, typed_expr

from dcc import ast as A
from dcc.diagnostics import CompileError
from dcc.parser import parse
from dcc.typecheck import check
from dcc.types import REAL, VEC3, FieldTy, TensorTy

V2 = "#version 2.0\n"
DECLS = V2 + ("input image(3)[] img;\ninput real s;\nfield#2(3)[] G = bspln3 ⊛ img;\n"
              "field(3)[] F(vec3 x) = exp(-(x•x)/s);\n"
              "field#1(3)[] F1(vec3 x) = x[0]*x[1];\n"
              "field(3)[3] V(vec3 x) = [x[1], -x[0], sin(x[2])];\n"
              "field(2)[2,2] M(vec2 x) = x ⊗ x;\n"
              "field(1)[] Q(real x) = x^3/(1 + x*x);\n")
STRAND2 = "strand S(int i) {\n  output real o = 0;\n  update { stabilize; }\n}\ncreate_array { S(i) | i in 0..1 };\n"


def test_parsed_as_a_global_with_a_parameter() -> None:
    prog = parse(V2 + "field#2(3)[3] V(vec3 p) = p * 2;\n", "p.diderot")
    d = prog.decls[0]
    assert isinstance(d, A.GlobalDecl) and d.name == "V" and d.type.k == 2 and d.type.dim == 3
    assert d.param is not None and d.param.name == "p" and d.param.type.name == "vec3"
    assert isinstance(d.init, A.BinOp) and d.init.op == "*"
    inf = parse(V2 + "field(1)[] Q(real x) = x;\n", "p.diderot").decls[0]
    assert inf.type.k is None and inf.param.type.name == "real"


def test_parameter_type_may_be_left_out() -> None:
    """The original compiler's spelling F(x): x is vecd (real in 1-D)."""
    prog = check(parse(V2 + "field#2(3)[] F(x) = x•x;\nfield(1)[] Q(t) = t*t;\n" + STRAND2, "p.diderot"))
    f, q = prog.decls[0], prog.decls[1]
    assert f.param.type is None and f.param.ty == VEC3 and f.ty == FieldTy(2, 3, ())
    assert q.param.ty == REAL and q.init.ty == REAL


def test_typed_declaration() -> None:
    prog = check(parse(DECLS + STRAND2, "p.diderot"))
    decls = {getattr(d, "name", None): d for d in prog.decls}
    assert decls["F"].ty == FieldTy(None, 3, ()) and decls["F"].param.ty == VEC3
    assert decls["F"].init.ty == REAL and decls["F"].init.op == "fn1"
    assert decls["V"].ty == FieldTy(None, 3, (3,)) and decls["V"].init.ty == TensorTy((3,))
    assert decls["Q"].ty == FieldTy(None, 1, ()) and decls["Q"].param.ty == REAL
    assert decls["M"].ty == FieldTy(None, 2, (2, 2))


@pytest.mark.parametrize("src, ty", [
    ("F", FieldTy(None, 3, ())),
    ("∇F", FieldTy(None, 3, (3,))),
    ("∇⊗∇⊗∇F", FieldTy(None, 3, (3, 3, 3))),
    ("∇F1", FieldTy(0, 3, (3,))),
    ("F + G", FieldTy(2, 3, ())),          # continuity: the minimum (decisions.md 4)
    ("2 * F", FieldTy(None, 3, ())),
    ("|∇F|", FieldTy(None, 3, ())),
    ("F * G", FieldTy(2, 3, ())),
    ("V • ∇G", FieldTy(1, 3, ())),
    ("∇×V", FieldTy(None, 3, (3,))),
    ("∇•V", FieldTy(None, 3, ())),
    ("normalize(∇F)", FieldTy(None, 3, (3,))),
    ("∇⊗M", FieldTy(None, 2, (2, 2, 2))),
    ("∇Q", FieldTy(None, 1, ())),
    ("F([0.1, 0.2, 0.3])", REAL),
    ("∇⊗∇F([0.1, 0.2, 0.3])", TensorTy((3, 3))),
    ("Q(0.5)", REAL),
])
def test_expression_types(src: str, ty) -> None:
    assert typed_expr(src, DECLS).ty == ty


def test_inside_and_continuity_errors() -> None:
    assert typed_expr("inside([0.1, 0.2, 0.3], F)", DECLS).ty.__class__.__name__ == "BoolTy"
    assert "cannot differentiate field#0(3)[3] (continuity 0)" in expr_error("∇⊗∇F1", DECLS)


def _errors(body: str, version: str = V2) -> list[str]:
    with pytest.raises(CompileError) as info:
        check(parse(version + body + "\n" + STRAND2, "p.diderot"))
    return [f"{d.span.line}:{d.span.col}: {d.message}" for d in info.value.diags]


@pytest.mark.parametrize("body, want", [
    ("field(3)[] F(real x) = x;", "2:14: the parameter 'x' of 3-D field 'F' must have type vec3, not real"),
    ("field(2)[] F(vec3 x) = x[0];", "2:14: the parameter 'x' of 2-D field 'F' must have type vec2"),
    ("field(3)[] F(vec3 x) = x[0] + o;", "2:31: closed-form field 'F' cannot use strand state 'o'"),
    ("field(3)[] F(vec3 x) = i * x[0];", "2:24: closed-form field 'F' cannot use strand state 'i'"),
    ("field(3)[] F(vec3 x) = x;", ("2:24: type mismatch in closed-form field 'F': its expression "
                                   "must be real but is vec3")),
    ("field(3)[] F(vec3 x) = log(x[0]);", "2:24: closed-form field 'F': 'log' of a value"),
    ("field(3)[] F(vec3 x) = x[0]^x[1];", "2:24: closed-form field 'F': '^' with a real exponent"),
    ("field(3)[] F(vec3 x) = max(x[0], 1);", "2:24: closed-form field 'F': 'max' of a value"),
    ("field(3)[] F(vec3 x) = 1 if x[0] > 0 else 2;", "2:29: closed-form field 'F': a comparison"),
    ("real F(vec3 x) = x[0];", "2:1: closed-form function 'F' must have a field type"),
    ("function real g(vec3 p) { return p[0]; }\nfield(3)[] F(vec3 x) = g(x);",
     "3:24: closed-form field 'F': function 'g' has a block body"),
    ("field(4)[] F(vec3 x) = x[0];", "2:1: field dimension must be 1, 2 or 3"),
])
def test_body_errors(body: str, want: str) -> None:
    got = _errors(body)
    assert len(got) == 1 and got[0].startswith(want), got


def test_needs_version_2() -> None:
    with pytest.raises(CompileError) as info:
        check(parse("field(3)[] F(vec3 x) = x[0];\n" + STRAND2.replace(
            "create_array { S(i) | i in 0..1 };", "initially [ S(i) | i in 0..1 ];"), "p.diderot"))
    (d,) = info.value.diags
    assert (d.span.line, d.span.col) == (1, 14)
    assert "needs Diderot 2.0: put '#version 2.0' on the program's first line" in d.message


def test_expression_functions_may_be_called() -> None:
    prog = check(parse(V2 + "function real g(vec3 p) = p•p;\nfield(3)[] F(vec3 x) = sqrt(1 + g(x));\n"
                       + STRAND2, "p.diderot"))
    assert prog.decls[1].ty == FieldTy(None, 3, ())


def test_uses_globals_inputs_and_consts() -> None:
    prog = check(parse(V2 + "const real a = 2;\ninput vec3 c = [1, 2, 3];\nreal b = a + 1;\n"
                       "field(3)[] F(vec3 x) = a * b * (x - c) • (x - c);\n" + STRAND2, "p.diderot"))
    f = next(d for d in prog.decls if getattr(d, "name", None) == "F")
    assert f.ty == FieldTy(None, 3, ())
