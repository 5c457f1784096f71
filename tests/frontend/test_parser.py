"""Surface syntax: precedence, glyph variants, 1.0/2.0 forms, spans, syntax errors."""

from __future__ import annotations

import math

import pytest
from helpers import PAPER, STRAND, parse_expr, walk

from dcc import ast as A
from dcc.diagnostics import CompileError, Span
from dcc.parser import parse


def test_conditional_is_loosest_and_right_nested() -> None:
    e = parse_expr("6 if a else 2 if b else 0")
    assert isinstance(e, A.Cond) and isinstance(e.other, A.Cond)
    assert e.then == A.IntLit(e.then.span, 6)
    e = parse_expr("a || b if c else d")
    assert isinstance(e, A.Cond) and isinstance(e.then, A.BinOp) and e.then.op == "||"


def test_arithmetic_precedence() -> None:
    e = parse_expr("a + b * c - d")
    assert e.op == "-" and e.left.op == "+" and e.left.right.op == "*"
    e = parse_expr("-x^2")  # prefix minus is looser than ^
    assert isinstance(e, A.UnaryOp) and e.arg.op == "^"
    e = parse_expr("a^b^c")  # ^ is right associative
    assert e.op == "^" and e.right.op == "^"
    e = parse_expr("a • b ⊗ c * d")  # one left-associative level
    assert e.op == "*" and e.left.op == "⊗" and e.left.left.op == "•"
    e = parse_expr("a < b && c == d || !e")
    assert e.op == "||" and e.left.op == "&&" and isinstance(e.right, A.UnaryOp)


def test_nabla_binds_tighter_than_application() -> None:
    e = parse_expr("∇F(x)")
    assert isinstance(e, A.Call) and isinstance(e.func, A.Diff) and e.func.op == "∇"
    e = parse_expr("∇ ⊗ ∇F(x)")
    assert isinstance(e, A.Call) and e.func.op == "∇⊗" and e.func.arg.op == "∇"
    for glyph, op in (("∇•", "∇•"), ("∇⋅", "∇•"), ("∇×", "∇×")):
        assert parse_expr(f"{glyph}V").op == op


def test_glyph_variants() -> None:
    assert parse_expr("a ⋅ b").op == "•"
    assert parse_expr("h ⊛ img").op == "⊛"
    assert parse_expr("a × b").op == "×"
    assert parse_expr("G : G").op == ":"


def test_literals() -> None:
    assert parse_expr("π").value == pytest.approx(math.pi)
    assert parse_expr("∞").value == math.inf
    assert math.isnan(parse_expr("nan").value)
    t = parse_expr("nan[2,3]")
    assert isinstance(t, A.TensorCons) and len(t.elems) == 2 and len(t.elems[0].elems) == 3
    assert parse_expr('"a\\tb\\n\\"q\\""').value == 'a\tb\n"q"'
    assert parse_expr("2.0/3").left.value == 2.0
    assert parse_expr("1.5e3").value == 1500.0
    assert parse_expr("identity[3]") == A.Identity(parse_expr("identity[3]").span, 3)
    assert parse_expr("true").value is True


def test_names_with_primes_and_greek() -> None:
    assert parse_expr("phi'(r)").func.name == "phi'"
    assert parse_expr("k1'' / k1'").left.name == "k1''"
    assert parse_expr("α + βγ").left.name == "α"


def test_norm_and_reduction_bars() -> None:
    e = parse_expr("max { |P.step| | P in point.all }")
    assert isinstance(e, A.Comprehension) and e.red == "max" and isinstance(e.body, A.Norm)
    assert isinstance(e.domain, A.Select) and e.domain.field == "all"
    e = parse_expr("sum { enr(pos - P.pos) | P in sphere(rad) }")
    assert e.red == "sum" and isinstance(e.domain, A.Call)
    e = parse_expr("{ x * 2 | x in s }")
    assert isinstance(e, A.Comprehension) and e.red == ""
    assert isinstance(parse_expr("max(a, b)"), A.Call)
    with pytest.raises(CompileError, match="expected a reduction"):
        parse_expr("foo { x | x in s }")


def test_sequences_and_indexing() -> None:
    e = parse_expr("E{2}")
    assert isinstance(e, A.SeqIndex)
    e = parse_expr("evals(H){1}")
    assert isinstance(e, A.SeqIndex) and isinstance(e.seq, A.Call)
    e = parse_expr("m[:,0]")
    assert isinstance(e, A.Index) and e.indices[0] is None and e.indices[1].value == 0
    assert isinstance(parse_expr("{1, 2, 3}"), A.SeqCons)
    assert isinstance(parse_expr("[[1,0],[0,1]]").elems[0], A.TensorCons)


def test_types() -> None:
    prog = parse("input vec3{} a; input real{3} b; input vec3[] c; input tensor[3,3] d;"
                 "input image(3)[2] e; field#2(3)[] f = bspln3 ⊛ e; field(2)[] g = h;"
                 "kernel#1 k = ctmr; input int{}{4} z;")
    ts = [d.type for d in prog.decls]
    assert ts[0].seq == ("dynamic", None) and ts[0].elem.name == "vec3"
    assert ts[1].seq == ("fixed", 3) and ts[1].elem.shape == ()
    assert ts[2].seq == ("dynamic", None)
    assert ts[3].name == "tensor" and ts[3].shape == (3, 3)
    assert (ts[4].name, ts[4].dim, ts[4].shape) == ("image", 3, (2,))
    assert (ts[5].name, ts[5].k, ts[5].dim, ts[5].shape) == ("field", 2, 3, ())
    assert ts[6].k is None and ts[7].k == 1
    assert ts[8].seq == ("fixed", 4) and ts[8].elem.seq == ("dynamic", None)


def test_declarations_and_statements() -> None:
    prog = parse((PAPER / "fig4.diderot").read_text(encoding="utf-8"), "fig4.diderot")
    kinds = [type(d).__name__ for d in prog.decls]
    assert kinds[:5] == ["InputDecl"] * 5
    fperp = prog.decls[7]
    assert isinstance(fperp, A.FuncDecl) and fperp.ret.shape is None and isinstance(fperp.body, A.Block)
    strand = prog.strands[0]
    assert strand.name == "point" and [p.name for p in strand.params] == ["pos0", "hh0"]
    assert strand.state[0].output and strand.method("update") is not None
    assert isinstance(prog.decls[-2], A.GlobalBlock) and prog.decls[-2].kind == "update"
    init = prog.initially
    assert init.kind == "collection" and init.iters[0].var == "ii"


def test_version_and_2_0_keywords() -> None:
    prog = parse("#version 2.0\nconst real c = 2;\ninput vec3[] p = load_sequence(\"p.nrrd\");\n"
                 "strand S(int i) { output real o = 0; initialize { o = 1; } update { stabilize; } }\n"
                 "update { stabilize; }\ncreate_array { S(i) | i in 0..3 }")
    assert prog.version == "2.0"
    assert prog.decls[0].is_const and prog.decls[1].default.what == "sequence"
    assert prog.decls[2].methods[0].name == "initialize"
    assert prog.decls[3].kind == "update" and prog.initially.kind == "array"
    assert parse(STRAND).version == "1.0"


def test_comments_are_ignored() -> None:
    prog = parse("// line comment\n/* block\n comment */ input real x; // trailing\n")
    assert len(prog.decls) == 1 and prog.decls[0].span == Span(3, 13, 3, 26)


def test_spans_on_a_sample() -> None:
    prog = parse((PAPER / "fig2.diderot").read_text(encoding="utf-8"), "fig2.diderot")
    fstep = prog.decls[9]
    assert fstep.name == "fStep" and fstep.span == Span(11, 1, 11, 63)
    body = fstep.body  # (v0 - F(x))*∇F(x)/(∇F(x)•∇F(x))
    assert body.op == "/" and body.span == Span(11, 31, 11, 62)
    assert body.left.left.span == Span(11, 31, 11, 42)  # parentheses included
    grad = body.left.right
    assert isinstance(grad, A.Call) and grad.span == Span(11, 43, 11, 48)
    assert grad.func.span == Span(11, 43, 11, 45) and grad.args[0].span == Span(11, 46, 11, 47)
    init = prog.initially
    assert init.span == Span(50, 1, 50, 63)
    assert init.iters[1].span == Span(50, 44, 50, 61)


@pytest.mark.parametrize("path", sorted(PAPER.glob("*.diderot")), ids=lambda p: p.stem)
def test_every_node_has_a_sane_span(path) -> None:
    prog = parse(path.read_text(encoding="utf-8"), str(path))
    lines = path.read_text(encoding="utf-8").splitlines()
    for n in walk(prog):
        s = n.span
        assert s.line >= 1 and s.col >= 1, n
        assert (s.end_line, s.end_col) > (s.line, s.col), n
        assert s.col <= len(lines[s.line - 1]), n
        for child in walk_children(n):
            c = child.span
            assert (c.line, c.col) >= (s.line, s.col) and (c.end_line, c.end_col) <= (
                s.end_line, s.end_col), (n, child)


def walk_children(n):
    for f in n.__dataclass_fields__:
        if f in ("span", "ty"):
            continue
        v = getattr(n, f)
        for x in (v if isinstance(v, tuple) else (v,)):
            if hasattr(x, "span") and hasattr(x, "__dataclass_fields__"):
                yield x


@pytest.mark.parametrize("src, line, col, msg", [
    ("input real x\nreal y = 1;", 1, 13,
     "expected ';' or '=' after input declaration (found 'real' on line 2)"),
    ("strand S(int i) { output real o = 0\n update { } }", 1, 36,
     "expected ';' after declaration (found 'update' on line 2)"),
    ("real x = f(1,\n 2)\nreal y;", 2, 4, "expected ';' (found 'real' on line 3)"),
    ("real x = 1 real y;", 1, 12, "expected ';' after declaration, found 'real'"),
    ("real y = (1 + 2;", 1, 16, "expected ')'"),
    ("real y = 1 +;", 1, 13, "expected an expression"),
    ('real y = "abc;', 1, 10, "unterminated string literal"),
    ("real y = 1; /* open", 1, 13, "unterminated comment"),
    ("real y = 1 ` 2;", 1, 12, "unexpected character '`'"),
    ("real update = 1;", 1, 6, "expected identifier, found 'update'"),
    ("real y = 1", 1, 11, "unexpected end of input: expected ';'"),
    ("#version 3.0\n", 1, 1, "unsupported Diderot version"),
])
def test_syntax_errors(src: str, line: int, col: int, msg: str) -> None:
    with pytest.raises(CompileError) as info:
        parse(src, "bad.diderot")
    d = info.value.diags[0]
    assert (d.span.line, d.span.col) == (line, col) and msg in d.message, d
