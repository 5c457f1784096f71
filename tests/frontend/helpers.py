"""Small helpers for front-end tests: parse or type-check a lone expression."""

from __future__ import annotations

from pathlib import Path

from dcc import ast as A
from dcc.parser import parse
from dcc.typecheck.checker import Checker
from dcc.typecheck.env import Ctx

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "programs" / "paper"

STRAND = "strand S(int i) {\n  output real o = 0;\n  update { stabilize; }\n}\ninitially [ S(i) | i in 0..1 ];\n"


def parse_expr(src: str) -> A.Expr:
    prog = parse(f"real t = {src};\n", "expr.diderot")
    decl = prog.decls[0]
    assert isinstance(decl, A.GlobalDecl)
    return decl.init


def typed_expr(src: str, decls: str = "", where: str = "global") -> A.Expr:
    """`src` type-checked after the declarations `decls` (no diagnostics allowed)."""
    prog = parse(decls + "\n", "decls.diderot")
    ch = Checker(prog)
    for d in prog.decls:
        getattr(ch, "d_" + type(d).__name__)(d)
    ch.ctx = Ctx(where)
    e = ch.expr(parse_expr(src))
    assert not ch.diags, [d.message for d in ch.diags]
    return e


def expr_error(src: str, decls: str = "") -> str:
    prog = parse(decls + "\n", "decls.diderot")
    ch = Checker(prog)
    for d in prog.decls:
        getattr(ch, "d_" + type(d).__name__)(d)
    ch.expr(parse_expr(src))
    assert ch.diags, "expected a diagnostic"
    return ch.diags[0].message


def walk(node: object):
    """Every AST node below (and including) `node`."""
    stack = [node]
    while stack:
        n = stack.pop()
        if isinstance(n, tuple):
            stack.extend(n)
        elif hasattr(n, "__dataclass_fields__") and hasattr(n, "span"):
            yield n
            for f in n.__dataclass_fields__:
                if f not in ("span", "ty"):
                    stack.append(getattr(n, f))
