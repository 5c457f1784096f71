"""Turn Lark's parse failures into one-line diagnostics a person can act on.

Lark reports the offending token and the set of terminal names the LALR
table would have accepted.  We name the token as written ("found 'update'"),
collapse the accepted set into categories ("an expression", "a type", "a
statement") and drop binary operators when something more useful (';', ')')
is also acceptable.  The value stack of the interrupted parse tells what
construct was just finished ("after declaration").
"""

from __future__ import annotations

import contextlib

from lark import Token
from lark.exceptions import UnexpectedCharacters, UnexpectedInput, UnexpectedToken

from dcc import ast as A
from dcc.diagnostics import CompileError, Diagnostic, Span
from dcc.parser.build import Items, Marker

_FRIENDLY = {
    "NAME": "identifier", "INT": "integer", "REAL": "real number", "STRING": "string",
    "DIFF_OP": "'∇'", "VERSION": "'#version'", "ASSIGN_OP": "'='", "CMP_OP": "comparison",
    "ADD_OP": "'+'", "MUL_OP": "'*'", "PREFIX_OP": "'-'", "OUTPUT": "'output'", "PI": "'π'",
    "INF": "'∞'", "$END": "end of input",
}
_EXPR_START = {"NAME", "INT", "REAL", "STRING", "π", "∞", "PREFIX_OP", "DIFF_OP", "(", "[",
               "{", "|", "true", "false", "nan", "identity", "zeros", "real", "image", "load",
               "load_image", "load_sequence"}
_TYPE_START = {"tensor", "vec2", "vec3", "vec4", "mat2", "mat3", "mat4", "bool", "int", "real",
               "string", "field", "image", "kernel"}
_STMT_START = {"if", "foreach", "return", "print", "new", "die", "continue", "stabilize"}
_OPERATORS = {"CMP_OP", "ADD_OP", "MUL_OP", "||", "&&", "^", ".", "#", "if", "(", "[", "{"}
_FIRST = ["';'", "')'", "']'", "'}'", "','", "'='", "'|'"]


def _describe_expected(names: set[str], terminals: dict[str, str]) -> str:
    """`names` (Lark terminal names) as words: "';' or ')'", "an expression" ..."""
    keys = {terminals.get(n, n) for n in names}
    words: list[str] = []
    if {"if", "foreach", "return"} <= keys:
        words.append("a statement")
        keys -= _STMT_START | _TYPE_START | _EXPR_START
    if len(keys & _TYPE_START) >= 4:
        words.append("a type")
        keys -= _TYPE_START
    if {"NAME", "INT", "("} <= keys:
        words.append("an expression")
        keys -= _EXPR_START
    rest = keys - _OPERATORS
    if rest or words:
        keys = rest
    shown = sorted((_show_key(k) for k in keys), key=lambda w: (
        _FIRST.index(w) if w in _FIRST else len(_FIRST), w))
    words = list(dict.fromkeys(words + shown))
    if not words:
        return "something else"
    if len(words) > 6:
        words = words[:6] + ["..."]
    return words[0] if len(words) == 1 else ", ".join(words[:-1]) + " or " + words[-1]


def _show_key(key: str) -> str:
    return _FRIENDLY.get(key, f"'{key}'")


def _show_token(tok: Token) -> str:
    if tok.type == "$END":
        return "end of input"
    if tok.type == "NAME":
        return f"identifier '{tok.value}'"
    if tok.type in ("INT", "REAL"):
        return f"number '{tok.value}'"
    if tok.type == "STRING":
        return f"string {tok.value}"
    return f"'{tok.value}'"


def _context(stack: list) -> str:
    """The construct being parsed, from the top of the parser's value stack
    ("declaration", "return statement", ...), or ""."""
    vals = [v for v in stack if not isinstance(v, Marker)]

    def last_kw(*words: str) -> str | None:
        for v in reversed(vals):
            if isinstance(v, Token) and v.value in words:
                return v.value
            if isinstance(v, (A.Block, A.FuncDecl, A.StrandDecl, A.GlobalDecl, A.InputDecl)):
                return None
        return None

    if not vals or isinstance(vals[-1], (A.Stabilize, A.Die, A.Continue)):
        return ""
    kw = last_kw("return", "print", "new", "input", "function", "initially", "die", "stabilize",
                 "continue", "create_array", "create_collection", "const", "foreach")
    nouns = {"return": "return statement", "print": "'print' statement", "new": "'new' statement",
             "input": "input declaration", "const": "const declaration",
             "function": "function definition"}
    if kw in nouns:
        return nouns[kw]
    if kw is not None:
        return f"'{kw}'"
    # declarations and assignments: [... TypeExpr NAME '=' Expr] / [... NAME op Expr]
    for i in range(len(vals) - 1, 0, -1):
        v = vals[i]
        if isinstance(v, Token) and v.type == "NAME" and isinstance(vals[i - 1], A.TypeExpr):
            return "declaration"
        if isinstance(v, Token) and v.type == "ASSIGN_OP":
            return "assignment"
        if isinstance(v, (A.Block, A.Stmt.__args__, Items)) or (isinstance(v, Token)
                                                                and v.value in ("{", "}", ";")):
            break
    return ""


def syntax_error(e: UnexpectedInput, text: str, terminals: dict[str, str]) -> CompileError:
    """A CompileError for Lark exception `e` raised while parsing `text`."""
    comment = _unterminated_comment(text)
    if isinstance(e, UnexpectedCharacters):
        if comment is not None and comment <= _offset(text, e.line, e.column):
            return _at_offset(text, comment, 2, "unterminated comment (missing '*/')")
        ch = text[e.pos_in_stream] if e.pos_in_stream < len(text) else ""
        span = Span.point(e.line, e.column)
        if ch == '"':
            return CompileError(Diagnostic(span, "unterminated string literal", "error", "E001"))
        return CompileError(Diagnostic(span, f"unexpected character '{ch}'", "error", "E001"))
    assert isinstance(e, UnexpectedToken)
    tok = e.token
    if comment is not None and (tok.type == "$END" or comment <= _offset(text, tok.line, tok.column)):
        return _at_offset(text, comment, 2, "unterminated comment (missing '*/')")
    stack: list = []
    names = set(e.expected or e.accepts or ())
    ip = getattr(e, "interactive_parser", None)
    if ip is not None:
        stack = list(ip.parser_state.value_stack)
        with contextlib.suppress(Exception):  # fall back to Lark's own set
            names = set(ip.accepts()) or names  # exact, unlike LALR's merged lookaheads
    expected = _describe_expected(names, terminals)
    ctx = _context(stack)
    if ctx:  # "expected ';' after declaration", "expected ')' in assignment"
        ctx = (" after " if expected.startswith("';'") else " in ") + ctx
    if tok.type == "$END":
        span = _end_span(text)
        if tok.end_line and tok.end_column:
            span = Span(tok.end_line, tok.end_column, tok.end_line, tok.end_column + 1)
        return CompileError(Diagnostic(span, f"unexpected end of input: expected {expected}{ctx}",
                                       "error", "E002"))
    span = Span(tok.line, tok.column, tok.end_line or tok.line,
                tok.end_column or tok.column + max(1, len(tok.value)))
    msg = f"expected {expected}{ctx}, found {_show_token(tok)}"
    prev = _previous_end(stack)
    if expected.startswith("';'") and prev is not None and prev.line < tok.line:
        # a ';' missing at the end of a line: point just after its last token, as clang does
        span = prev
        msg = f"expected {expected}{ctx} (found {_show_token(tok)} on line {tok.line})"
    return CompileError(Diagnostic(span, msg, "error", "E002"))


def _previous_end(stack: list) -> Span | None:
    """The one-column span just after the last thing the parser has consumed."""
    for v in reversed(stack):
        sp = getattr(v, "span", None) if not isinstance(v, Token) else Span(
            v.line, v.column, v.end_line or v.line, v.end_column or v.column + len(v.value))
        if sp is not None and sp.line:
            return Span(sp.end_line, sp.end_col, sp.end_line, sp.end_col + 1)
    return None


def _offset(text: str, line: int, col: int) -> int:
    pos = 0
    for _ in range(line - 1):
        pos = text.index("\n", pos) + 1
    return pos + col - 1


def _at_offset(text: str, off: int, width: int, msg: str) -> CompileError:
    line = text.count("\n", 0, off) + 1
    col = off - (text.rfind("\n", 0, off) + 1) + 1
    return CompileError(Diagnostic(Span(line, col, line, col + width), msg, "error", "E001"))


def _end_span(text: str) -> Span:
    stripped = text.rstrip()
    line = stripped.count("\n") + 1
    col = len(stripped) - (stripped.rfind("\n") + 1) + 1
    return Span(line, col, line, col + 1)


def _unterminated_comment(text: str) -> int | None:
    """Offset of a `/*` that has no closing `*/` (outside strings and // comments)."""
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if c == '"':
            j = i + 1
            while j < n and text[j] not in '"\n':
                j += 2 if text[j] == "\\" else 1
            i = j + 1
        elif text.startswith("//", i):
            j = text.find("\n", i)
            i = n if j < 0 else j + 1
        elif text.startswith("/*", i):
            j = text.find("*/", i + 2)
            if j < 0:
                return i
            i = j + 2
        else:
            i += 1
    return None
