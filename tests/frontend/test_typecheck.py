"""Typed tree: types of key expressions, Prim names, coercions, overloads, continuity."""

from __future__ import annotations

import pytest
from helpers import PAPER, STRAND, expr_error, typed_expr, walk

from dcc import ast as A
from dcc.diagnostics import CompileError
from dcc.parser import parse
from dcc.typecheck import check, check_file
from dcc.types import (
    BOOL,
    INT,
    REAL,
    VEC2,
    VEC3,
    FieldTy,
    ImageTy,
    KernelTy,
    SeqTy,
    StrandTy,
    TensorTy,
)

IMG = "input image(3)[] img;\ninput image(3)[3] vimg;\ninput vec3 x;\ninput vec2 y;\ninput real r;\ninput int n;\n"
FLD = IMG + ("field#2(3)[] F = bspln3 ⊛ img;\nfield#1(3)[] G = ctmr ⊛ img;\n"
             "field#2(3)[3] V = bspln3 ⊛ vimg;\n")


def decl(prog: A.Program, name: str) -> A.Decl:
    return next(d for d in prog.decls if getattr(d, "name", None) == name)


def ops(e: A.Expr) -> list[str]:
    return [n.op for n in walk(e) if isinstance(n, A.Prim)]


# ------------------------------------------------------------------ paper programs

def test_fig2_key_types() -> None:
    prog = check_file(PAPER / "fig2.diderot")
    f = decl(prog, "F")
    assert f.ty == FieldTy(2, 3, ()) and f.init.op == "conv" and f.init.attr("kernel") == "bspln3"
    assert f.init.args[0].ty == ImageTy(3, ()) and f.init.args[1].ty == KernelTy(2)
    fstep = decl(prog, "fStep")
    probes = [n for n in walk(fstep.body) if isinstance(n, A.Probe)]
    grads = [p for p in probes if isinstance(p.field, A.Prim) and p.field.op == "grad"]
    assert grads and all(p.ty == VEC3 for p in grads)          # ∇F(x) is vec3
    assert grads[0].field.ty == FieldTy(1, 3, (3,))            # ∇F is field#1(3)[3]
    assert any(p.ty == REAL and isinstance(p.field, A.Var) for p in probes)  # F(x) is real
    assert fstep.body.op == "div" and fstep.body.args[0].op == "scale"
    assert decl(prog, "fStrength").body.op == "norm"
    camu = decl(prog, "camU")
    assert ops(camu.init)[:2] == ["normalize", "cross"] and camu.ty == VEC3
    strand = prog.strands[0]
    assert strand.state[0].name == "UVmax" and strand.state[0].ty == REAL
    assert prog.initially.args[0].ty == INT


def test_fig4_inferred_tensor_return_type() -> None:
    prog = check_file(PAPER / "fig4.diderot")
    fperp = decl(prog, "fPerp")
    assert fperp.ty == TensorTy((3, 3))
    ret = fperp.body.stmts[-1].value
    assert ret.op == "sub" and [a.op if isinstance(a, A.Prim) else type(a).__name__
                                 for a in ret.args] == ["Identity", "outer"]
    # the int literal 1 passed for `real hh0` is coerced explicitly
    arg = prog.initially.args[1]
    assert isinstance(arg, A.Prim) and arg.op == "int2real" and arg.ty == REAL
    assert prog.initially.args[0].op == "seq_index"
    assert {"StrandsMayDie", "NewStrands", "StrandCommunication", "GlobalReduce"} <= prog.props


def test_fig4_comprehensions_and_strand_sets() -> None:
    prog = check_file(PAPER / "fig4.diderot")
    gblock = next(d for d in prog.decls if isinstance(d, A.GlobalBlock))
    allfound = gblock.body.stmts[0].init
    assert isinstance(allfound, A.Comprehension) and allfound.red == "all" and allfound.ty == BOOL
    assert isinstance(allfound.domain, A.StrandSet) and allfound.domain.which == "all"
    assert allfound.body.ty == BOOL and allfound.body.arg.kind == "iter"
    assert allfound.body.arg.ty == StrandTy("point")
    maxstep = gblock.body.stmts[1].init
    assert maxstep.red == "max" and maxstep.body.op == "norm"
    upd = prog.strands[0].method("update")
    newE = next(n for n in walk(upd) if isinstance(n, A.VarDecl) and n.name == "newE")
    assert newE.init.red == "sum" and newE.init.domain.op == "sphere"
    assert newE.init.domain.ty == SeqTy(StrandTy("point"), None)
    sel = next(n for n in walk(newE.init.body) if isinstance(n, A.Select))
    assert sel.field == "pos" and sel.ty == VEC3


def test_var_kinds() -> None:
    prog = check_file(PAPER / "fig4.diderot")
    kinds = {(n.name, n.kind) for n in walk(prog) if isinstance(n, A.Var)}
    for pair in [("rad", "input"), ("F", "global"), ("pos", "state"), ("x", "param"),
                 ("pos0", "param"), ("force", "local"), ("P", "iter"), ("ii", "iter"),
                 ("bspln3", "kernel")]:
        assert pair in kinds, pair


def test_compound_assignment_is_resolved() -> None:
    prog = check_file(PAPER / "fig4.diderot")
    upd = prog.strands[0].method("update")
    assigns = [n for n in walk(upd) if isinstance(n, A.Assign)]
    assert all(a.op == "=" for a in assigns)
    nfs = next(a for a in assigns if a.name == "nfs")
    assert nfs.value.op == "iadd"
    hh = next(a for a in assigns if a.name == "hh" and a.value.op == "mul")
    assert hh.value.args[0].kind == "state"


def test_app_b_and_sections() -> None:
    b = check_file(PAPER / "appB.diderot")
    assert decl(b, "fPerp").ty == TensorTy((3, 3)) and decl(b, "pcIter").ty == INT
    assert decl(b, "phi'").ty == REAL
    sec = check_file(PAPER / "sec53_crease.diderot")
    assert decl(sec, "N").ty == FieldTy(3, 3, (3,)) and decl(sec, "G").init.ty == FieldTy(2, 3, (3, 3))
    mode = check_file(PAPER / "sec52_mode.diderot")
    assert decl(mode, "E").init.ty == FieldTy(2, 3, (3, 3))


# ------------------------------------------------------------------ overloads and coercion

@pytest.mark.parametrize("src, op, ty", [
    ("1 + 2", "iadd", INT), ("1 + 2.0", "add", REAL), ("x - x", "sub", VEC3),
    ("r * x", "scale", VEC3), ("x * r", "scale", VEC3), ("n * r", "mul", REAL),
    ("x / n", "div", VEC3), ("7 / 2", "idiv", INT), ("7 % 2", "imod", INT),
    ("x • x", "inner", REAL), ("x ⊗ x", "outer", TensorTy((3, 3))), ("x × x", "cross", VEC3),
    ("y × y", "cross", REAL), ("(x ⊗ x) : (x ⊗ x)", "colon", REAL),
    ("min(1, 2)", "imin", INT), ("min(1, 2.0)", "fn2", REAL), ("max(r, r)", "fn2", REAL),
    ("|n|", "iabs", INT), ("|r|", "norm", REAL), ("|x|", "norm", REAL),
    ("r^2", "pow_int", REAL), ("r^-1", "pow_int", REAL), ("r^r", "pow", REAL),
    ("2^20", "pow_int", REAL), ("n < 2", "ilt", BOOL), ("r <= 2", "rle", BOOL),
    ('"a" == "b"', "seq_str", BOOL), ("true != false", "bne", BOOL), ("!true", "not", BOOL),
    ("lerp(x, x, 0.5)", "lerp3", VEC3), ("lerp(0, 1, 0, n, 10)", "lerp5", REAL),
    ("clamp(0, 1, r)", "clamp", REAL), ("normalize(x)", "normalize", VEC3),
    ("trace(x ⊗ x)", "trace", REAL), ("det(x ⊗ x)", "det", REAL),
    ("inv(x ⊗ x)", "inv", TensorTy((3, 3))), ("transpose(x ⊗ x)", "transpose", TensorTy((3, 3))),
    ("modulate(x, x)", "modulate", VEC3), ("evals(x ⊗ x)", "evals", SeqTy(REAL, 3)),
    ("evecs(x ⊗ x)", "evecs", SeqTy(VEC3, 3)), ("real(n)", "int2real", REAL),
    ("sqrt(2)", "fn1", REAL), ("atan2(r, 1)", "fn2", REAL), ("-n", "ineg", INT), ("-x", "neg", VEC3),
    ("x[1]", "index", REAL), ("(x ⊗ x)[:, 1]", "index", VEC3), ("x[n]", "index_dyn", REAL),
    ("clamp(img)", "border", ImageTy(3, ())), ("inside(x, F)", "inside", BOOL),
])
def test_overloads(src: str, op: str, ty) -> None:
    e = typed_expr(src, FLD)
    assert isinstance(e, A.Prim) and e.op == op and e.ty == ty, e


def test_coercions_are_explicit() -> None:
    e = typed_expr("1 + 2.0")
    assert e.args[0].op == "int2real" and e.args[1].ty == REAL
    e = typed_expr("[0, 0, 1]")
    assert e.ty == VEC3 and all(a.op == "int2real" for a in e.elems)
    e = typed_expr("x * r", FLD)  # T * s is normalised to scale(s, T)
    assert [a.ty for a in e.args] == [REAL, VEC3]
    e = typed_expr("r^2", FLD)
    assert e.attr("n") == 2 and e.args[0].ty == REAL
    e = typed_expr("-3")
    assert isinstance(e, A.IntLit) and e.value == -3
    e = typed_expr("1 if true else 2.5")
    assert isinstance(e, A.Cond) and e.ty == REAL and e.then.op == "int2real"
    e = typed_expr("F(1)", FLD.replace("field#2(3)[] F", "field#2(3)[] Fx") +
                   "input image(1)[] c;\nfield#2(1)[] F = bspln3 ⊛ c;\n")
    assert isinstance(e, A.Probe) and e.pos.op == "int2real" and e.ty == REAL


def test_fields_lift_and_continuity_min() -> None:
    e = typed_expr("F + x • x", FLD)
    assert e.op == "add" and e.args[1].op == "lift" and e.args[1].attr("dim") == 3
    assert e.args[1].ty == FieldTy(None, 3, ())
    assert typed_expr("F + G", FLD).ty == FieldTy(1, 3, ())
    assert typed_expr("G + F", FLD).ty == FieldTy(1, 3, ())   # min, whatever the order
    assert typed_expr("F * G", FLD).op == "mul"
    s = typed_expr("r * F", FLD)
    assert s.op == "scale" and s.args[0].ty == REAL and s.ty == FieldTy(2, 3, ())
    s = typed_expr("F * x", FLD)  # scalar field times tensor: the tensor is lifted
    assert s.op == "scale" and s.args[1].op == "lift" and s.ty == FieldTy(2, 3, (3,))
    d = typed_expr("V / |V|", FLD)
    assert d.op == "div" and d.args[1].op == "norm" and d.ty == FieldTy(2, 3, (3,))
    assert typed_expr("F^2", FLD).ty == FieldTy(2, 3, ())
    assert typed_expr("sqrt(F)", FLD).ty == FieldTy(2, 3, ())
    assert typed_expr("(V ⊗ V)[0, :]", FLD).ty == FieldTy(2, 3, (3,))


def test_differentiation_lowers_continuity() -> None:
    assert typed_expr("∇F", FLD).ty == FieldTy(1, 3, (3,))
    assert typed_expr("∇⊗∇F", FLD).ty == FieldTy(0, 3, (3, 3))
    assert typed_expr("∇⊗V", FLD).ty == FieldTy(1, 3, (3, 3))
    assert typed_expr("∇•V", FLD).ty == FieldTy(1, 3, ())
    assert typed_expr("∇×V", FLD).ty == FieldTy(1, 3, (3,))
    assert typed_expr("∇⊗∇F(x)", FLD).ty == TensorTy((3, 3))
    assert "cannot differentiate field#0(3)[3] (continuity 0)" in expr_error("∇⊗∇G", FLD)
    assert "cannot differentiate field#0(3)[]" in expr_error(
        "∇H", IMG + "field#0(3)[] H = tent ⊛ img;\n")


@pytest.mark.parametrize("kernel, k", [("tent", 0), ("ctmr", 1), ("bspln3", 2), ("bspln5", 4),
                                       ("c4hexic", 4), ("c1tent", 1), ("c2tent", 2),
                                       ("c2ctmr", 2)])
def test_kernel_continuity(kernel: str, k: int) -> None:
    e = typed_expr(f"{kernel} ⊛ img", IMG)
    assert e.op == "conv" and e.ty == FieldTy(k, 3, ())
    e2 = typed_expr(f"{kernel} ⊛ clamp(img)", IMG)  # kernel first: arguments normalised
    assert e2.args[0].op == "border" and e2.args[0].attr("ctl") == "clamp"
    assert typed_expr(f"img ⊛ {kernel}", IMG).ty == FieldTy(k, 3, ())
    assert typed_expr("ctmr#2 ⊛ img", IMG).ty == FieldTy(2, 3, ())
    e3 = typed_expr("h ⊛ img", IMG + f"kernel#{k} h = {kernel};")
    assert e3.attr("kernel") == kernel and e3.ty == FieldTy(k, 3, ())


def test_tensor_and_sequence_construction() -> None:
    assert typed_expr("[[1,0],[0,1]]").ty == TensorTy((2, 2))
    assert typed_expr("{1, 2.0}").ty == SeqTy(REAL, 2)
    assert typed_expr("identity[3]").ty == TensorTy((3, 3))
    e = typed_expr("{ p • p | p in ps }", "input vec3{} ps;")
    assert e.ty == SeqTy(REAL, None) and e.domain.ty == SeqTy(VEC3, None)
    assert typed_expr("length(ps)", "input vec3{} ps;").op == "length"
    assert typed_expr("ps{0}", "input vec3{} ps;").op == "seq_index"
    assert typed_expr("evals(identity[2]){1}").ty == REAL
    assert typed_expr("[F, G]", FLD).ty == FieldTy(1, 3, (2,))


def test_user_function_calls() -> None:
    e = typed_expr("f(1, x)", FLD + "function vec3 f(real a, vec3 b) = a*b;")
    assert isinstance(e, A.FuncCall) and e.ty == VEC3 and e.args[0].op == "int2real"
    assert "function 'f' expects 2 arguments but got 1" in expr_error(
        "f(1)", FLD + "function vec3 f(real a, vec3 b) = a*b;")
    assert "argument 2 of function 'f' must be vec3, not vec2" in expr_error(
        "f(1, y)", FLD + "function vec3 f(real a, vec3 b) = a*b;")


def test_error_messages_name_both_types() -> None:
    assert expr_error("x + y", FLD) == "cannot add vec3 and vec2"
    assert expr_error("F + V", FLD) == "cannot add field#2(3)[] and field#2(3)[3]"
    assert "no matching overload of 'normalize' for argument types (real)" in expr_error(
        "normalize(r)", FLD)
    assert "probe of field#2(3)[] needs a vec3 position, not vec2" in expr_error("F(y)", FLD)


def test_program_level_rules() -> None:
    with pytest.raises(CompileError, match="no strand definition"):
        check(parse("input real x;"))
    src = STRAND.replace("update { stabilize; }", "update { new S(1); die; continue; }")
    with pytest.raises(CompileError, match="'new' needs a strand collection"):
        check(parse(src))
    prog = check(parse(src.replace("initially [", "initially {").replace("];", "};")))
    assert {"NewStrands", "StrandsMayDie"} <= prog.props and "StrandArray" not in prog.props
    ok = "real g = 0;\n" + STRAND + "global { g += 1; stabilize; }\n"
    assert "StabilizeAll" in check(parse(ok)).props
    two = STRAND.replace("strand S", "strand T").replace("S(i)", "T(i)")
    with pytest.raises(CompileError, match="only one strand"):
        check(parse(STRAND.split("initially")[0] + two))


def test_typed_tree_has_no_surface_nodes() -> None:
    surface = (A.BinOp, A.UnaryOp, A.Norm, A.Diff, A.Call, A.Index, A.SeqIndex)
    for path in sorted(PAPER.glob("*.diderot")):
        prog = check_file(path)
        for n in walk(prog):
            assert not isinstance(n, surface), (path.name, n)
            if isinstance(n, (A.Prim, A.Var, A.Probe, A.FuncCall, A.Cond, A.TensorCons,
                              A.SeqCons, A.Comprehension, A.IntLit, A.RealLit)):
                assert n.ty is not None, (path.name, n)
            if isinstance(n, A.Prim):
                assert n.op, n


def test_version_2_program() -> None:
    src = """#version 2.0
const int N = 3;
input real[] xs = load_sequence("x.nrrd");
input image(2)[] img = load_image("i.nrrd");
field#1(2)[] F = ctmr ⊛ clamp(img);
real total = 0;
vec2[2] corners = {[0.5, 0.5], [1, 1]};
initialize { total = 1; }
strand S(int i) {
  output real o = 0;
  initialize { o = real(i); }
  start { o += 1; }
  update {
    o += xs[i];
    if (inside(corners[0], F)) { o += F(corners[0]); }
    stabilize;
  }
}
update { total += numActive(); }
create_array { S(i) | i in 0..N-1 }
"""
    prog = check(parse(src, "v2.diderot"), src)
    assert prog.version == "2.0" and "HasStartMethod" in prog.props
    assert decl(prog, "corners").ty == SeqTy(VEC2, 2)
    assert decl(prog, "xs").default.ty == SeqTy(REAL, None)
    upd = prog.strands[0].method("update")
    assert any(isinstance(n, A.Prim) and n.op == "seq_index" for n in walk(upd))
    bad = src.replace("initialize { o = real(i); }", "initialize { o = sum { P.o | P in S.all }; }")
    with pytest.raises(CompileError, match="only allowed in the global update block"):
        check(parse(bad, "v2.diderot"), bad)
