"""Compile-time values for `const` globals: `dcc --C<name>=<value>` (2.0).

    split_const_flags(argv) -> (argv without the flags, ((name, value text), ...))
    override_consts(prog, consts, source_text) -> prog with each named const's
        initialiser replaced by its value, parsed as a Diderot expression

The value is an expression in the program's syntax (`--CN=16`, `--Ceps=1e-3`,
`--Cdir=[0,0,1]`); for a `string` constant a bare word is the string itself
(`--Cname=foo` is `"foo"`).  The new initialiser carries the span of the old one,
so a value of the wrong type is reported at the declaration it replaces.  Naming
something that is not a constant of the program is an error there too.
"""

from __future__ import annotations

import re
from dataclasses import replace

from dcc import ast as A
from dcc.diagnostics import CompileError, Diagnostic, Span

__all__ = ["override_consts", "resolve_dims", "split_const_flags"]

_FLAG = re.compile(r"--C([A-Za-z_\u0370-\u03ff][A-Za-z0-9_'\u0370-\u03ff]*)=(.*)", re.DOTALL)


def split_const_flags(argv: list[str]) -> tuple[list[str], tuple[tuple[str, str], ...]]:
    """Take the `--C<name>=<value>` arguments out of argv (the last one of a name wins)."""
    rest, consts = [], {}
    for a in argv:
        m = _FLAG.fullmatch(a)
        if m is None:
            rest.append(a)
        else:
            consts.pop(m[1], None)
            consts[m[1]] = m[2]
    return rest, tuple(consts.items())


def _value(text: str, decl: A.GlobalDecl, flag: str) -> A.Expr:
    from dcc.parser import parse
    if decl.type.name == "string" and decl.type.seq is None and not text.startswith('"'):
        return A.StringLit(decl.init.span, text)
    try:
        e = parse(f"real _ = {text};\n", flag).decls[0].init
    except (CompileError, IndexError, AttributeError):
        raise CompileError(Diagnostic(decl.init.span, f"{flag}: '{text}' is not an expression",
                                      "error", "E003")) from None
    return _respan(e, decl.init.span)


def _respan(node: object, span: Span) -> object:
    """`node` with every span set to `span` (the value has no place in the source)."""
    if isinstance(node, tuple):
        return tuple(_respan(x, span) for x in node)
    if type(node).__module__ != "dcc.ast":
        return node
    changes = {n: _respan(getattr(node, n), span) for n in node.__slots__ if n != "span"}
    return replace(node, span=span, **changes)


def override_consts(prog: A.Program, consts: tuple[tuple[str, str], ...]) -> A.Program:
    if not consts:
        return prog
    want = dict(consts)
    decls, diags = [], []
    for d in prog.decls:
        if isinstance(d, A.GlobalDecl | A.InputDecl) and d.name in want:
            flag = f"--C{d.name}={want.pop(d.name)}"
            if not (isinstance(d, A.GlobalDecl) and d.is_const and d.init is not None):
                what = "an input" if isinstance(d, A.InputDecl) else "not a 'const'"
                diags.append(Diagnostic(d.span, f"{flag}: '{d.name}' is {what}; only 'const' "
                                                "declarations take compile-time values", "error", "E003"))
            else:
                try:
                    d = replace(d, init=_value(flag.split("=", 1)[1], d, flag))
                except CompileError as e:
                    diags += e.diags
        decls.append(d)
    end = Span(prog.span.end_line, prog.span.end_col, prog.span.end_line, prog.span.end_col + 1)
    for name, text in want.items():
        diags.append(Diagnostic(end if prog.span.line else Span(1, 1, 1, 2),
                                f"--C{name}={text}: the program has no constant '{name}'", "error", "E003"))
    if diags:
        raise CompileError(diags)
    return replace(prog, decls=tuple(decls))


def _int_value(e: A.Expr, known: dict[str, int]) -> int | None:
    """The value of an int constant expression, or None."""
    match e:
        case A.IntLit(value=v):
            return v
        case A.Var(name=n):
            return known.get(n)
        case A.UnaryOp(op="-", arg=a):
            v = _int_value(a, known)
            return None if v is None else -v
        case A.BinOp(op=op, left=l, right=r) if op in ("+", "-", "*", "/", "%"):
            a, b = _int_value(l, known), _int_value(r, known)
            if a is None or b is None or (op in ("/", "%") and b == 0):
                return None
            if op in ("/", "%"):  # C: the quotient truncates toward zero
                q = abs(a) // abs(b) * (1 if (a < 0) == (b < 0) else -1)
                return q if op == "/" else a - q * b
            return {"+": a + b, "-": a - b, "*": a * b}[op]
    return None


def resolve_dims(prog: A.Program) -> A.Program:
    known: dict[str, int] = {}
    others: set[str] = set()         # names that are declared but not int constants
    diags: list[Diagnostic] = []

    def size(d: object, span: Span) -> object:
        if not isinstance(d, str):
            return d
        if d in known:
            return known[d]
        why = ("is not an int constant" if d in others else "is not declared (before this use)")
        diags.append(Diagnostic(span, f"size '{d}' {why}: a size is an int literal or the name of "
                                      "a 'const int' with a constant value", "error", "E003"))
        return 2

    def fix(node: object) -> object:
        """`node` with its sizes resolved (the same object when none is a name)."""
        if isinstance(node, tuple):
            out = tuple(fix(x) for x in node)
            return node if all(a is b for a, b in zip(out, node)) else out
        if type(node).__module__ != "dcc.ast":
            return node
        changes = {f: fix(getattr(node, f)) for f in node.__slots__ if f != "span"}
        if not isinstance(node, A.TypeExpr | A.Zeros | A.Identity) and all(
                v is getattr(node, f) for f, v in changes.items()):
            return node
        if isinstance(node, A.TypeExpr):
            if changes["shape"] is not None:
                changes["shape"] = tuple(size(d, node.span) for d in changes["shape"])
            changes["dim"] = size(changes["dim"], node.span)
            if node.seq is not None and node.seq[1] is not None:
                changes["seq"] = (node.seq[0], size(node.seq[1], node.span))
        elif isinstance(node, A.Zeros):
            changes["shape"] = tuple(size(d, node.span) for d in changes["shape"])
        elif isinstance(node, A.Identity):
            changes["dim"] = size(changes["dim"], node.span)
        return replace(node, **changes)

    decls = []
    for d in prog.decls:
        d = fix(d)
        if isinstance(d, A.GlobalDecl | A.InputDecl | A.FuncDecl):
            v = (_int_value(d.init, known) if isinstance(d, A.GlobalDecl) and d.is_const
                 and d.type.name == "int" and d.type.seq is None and d.init is not None else None)
            if v is None:
                others.add(d.name)
            else:
                known[d.name] = v
        decls.append(d)
    if diags:
        raise CompileError(diags)
    return replace(prog, decls=tuple(decls))
