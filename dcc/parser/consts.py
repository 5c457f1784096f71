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

__all__ = ["override_consts", "split_const_flags"]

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
