"""Type checking: surface AST -> typed AST (docs/design.md, "Typed AST contract").

    check(prog, src=None) -> Program    the typed tree; CompileError on mistakes
    check_file(path)      -> Program    parse + check

A CompileError raised here carries `.source` (a dcc.diagnostics.Source) so
the driver can render carets with dcc.diagnostics.render.
"""

from __future__ import annotations

from pathlib import Path

from dcc import ast as A
from dcc.diagnostics import CompileError, Source
from dcc.parser import parse
from dcc.parser.consts import resolve_dims
from dcc.typecheck.checker import Checker

__all__ = ["check", "check_file"]


def check(prog: A.Program, src: Source | str | None = None) -> A.Program:
    try:
        return Checker(resolve_dims(prog)).run()  # const names in sizes first (2.0)
    except CompileError as err:
        if isinstance(src, Source):
            err.source = src  # type: ignore[attr-defined]
        elif isinstance(src, str):
            err.source = Source(prog.path, src)  # type: ignore[attr-defined]
        raise


def check_file(path: str | Path) -> A.Program:
    text = Path(path).read_text(encoding="utf-8")
    return check(parse(text, str(path)), Source(str(path), text))
