"""Parse Diderot source text into the surface AST (dcc.ast.Program).

    parse(text, path) -> Program      syntax errors raise CompileError
    parse_file(path)  -> Program

The Lark LALR parser is built once per process from grammar/diderot.lark
(the table is cached by Lark between processes) and runs the AST builder
inline, so no parse tree is materialised.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from lark import Lark, Token
from lark.exceptions import UnexpectedInput

from dcc import ast as A
from dcc.diagnostics import CompileError, Source, error
from dcc.parser.build import AstBuilder
from dcc.parser.errors import syntax_error

__all__ = ["MAX_NESTING", "grammar_path", "parse", "parse_file"]

# Deepest nesting of the syntax tree a program may have: the phases recurse once
# or a few times per level, and dcc.deepstack gives them room for ten times this.
MAX_NESTING = 10_000

_ROOT = Path(__file__).resolve().parents[2]
_parser: Lark | None = None
_terminals: dict[str, str] = {}
_keywords: dict[str, str] = {}


def grammar_path() -> Path:
    """grammar/diderot.lark at the repository top (or shipped inside the package)."""
    for p in (_ROOT / "grammar" / "diderot.lark", Path(__file__).resolve().parents[1] / "grammar"
              / "diderot.lark"):
        if p.exists():
            return p
    raise FileNotFoundError("grammar/diderot.lark not found")


def _get_parser() -> Lark:
    global _parser
    if _parser is None:
        _parser = Lark(grammar_path().read_text(encoding="utf-8"), parser="lalr",
                       lexer="contextual", keep_all_tokens=True, transformer=AstBuilder(),
                       cache=True, maybe_placeholders=False,
                       lexer_callbacks={"NAME": _reserved})
        for t in _parser.terminals:
            if t.pattern.type == "str":
                _terminals[t.name] = t.pattern.value
                if t.pattern.value.isidentifier():
                    _keywords[t.pattern.value] = t.name
    return _parser


def _reserved(tok: Token) -> Token:
    """A keyword is never an identifier, even where the contextual lexer would
    accept one (so `real update = 1;` reports 'update', not a later token)."""
    kw = _keywords.get(tok.value)
    if kw is not None:
        tok.type = kw
    return tok


def parse(text: str, path: str = "<input>") -> A.Program:
    """The surface AST of `text`; a CompileError (carrying `.source`) on a syntax error."""
    parser = _get_parser()
    text = text.removeprefix("\ufeff")  # a UTF-8 byte-order mark is not part of the program
    try:
        prog = parser.parse(text)
    except UnexpectedInput as e:
        err = syntax_error(e, text, _terminals)
        err.source = Source(path, text)  # type: ignore[attr-defined]
        raise err from None
    except CompileError as err:
        err.source = Source(path, text)  # type: ignore[attr-defined]
        raise
    deep = _too_deep(prog, MAX_NESTING)
    if deep is not None:
        err = error(deep.span, f"expression nested too deeply (more than {MAX_NESTING} levels)")
        err.source = Source(path, text)  # type: ignore[attr-defined]
        raise err
    return replace(prog, path=path)


def _too_deep(root: object, limit: int) -> object | None:
    """The first AST node nested deeper than limit (iteratively), or None."""
    stack = [(root, 1)]
    while stack:
        node, d = stack.pop()
        if d > limit:
            return node
        for name in getattr(node, "__slots__", ()):
            v = getattr(node, name)
            kids = v if isinstance(v, tuple) else (v,)
            stack.extend((k, d + 1) for k in kids if type(k).__module__ == "dcc.ast")
    return None


def parse_file(path: str | Path) -> A.Program:
    p = Path(path)
    return parse(p.read_text(encoding="utf-8"), str(path))
