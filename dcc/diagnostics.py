"""One diagnostic format for every user-facing compile error.

    vr.diderot:41:13: error: cannot add tensor[3] and tensor[2]
        vec3 p = pos + dir2;
                 ^~~~~~~~~~

`Span` is attached to every AST node; `CompileError` carries one or more
diagnostics and is what the driver turns into exit status 1.  `InternalError`
is a compiler bug: the driver reports the phase and exits 2.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True, slots=True)
class Span:
    """1-based line/column of the first character; end is exclusive (same line or later)."""

    line: int
    col: int
    end_line: int
    end_col: int

    @staticmethod
    def point(line: int, col: int) -> Span:
        return Span(line, col, line, col + 1)

    def to(self, other: Span) -> Span:
        return Span(self.line, self.col, other.end_line, other.end_col)


NO_SPAN = Span(0, 0, 0, 0)


@dataclass(frozen=True, slots=True)
class Diagnostic:
    span: Span
    message: str
    severity: str = "error"
    code: str = ""


@dataclass
class Source:
    """A source file's name and text, for rendering carets."""

    path: str
    text: str
    _lines: list[str] = field(default_factory=list, repr=False)

    def line(self, n: int) -> str:
        if not self._lines:
            self._lines = self.text.splitlines()
        return self._lines[n - 1] if 1 <= n <= len(self._lines) else ""


def render(src: Source, d: Diagnostic) -> str:
    """Format a diagnostic as `file:line:col: severity: message`, source line, caret."""
    head = f"{src.path}:{d.span.line}:{d.span.col}: {d.severity}: {d.message}"
    if d.span.line <= 0:
        return head
    text = src.line(d.span.line).expandtabs(1)
    width = d.span.end_col - d.span.col if d.span.end_line == d.span.line else len(text) - d.span.col + 1
    width = max(1, min(width, max(1, len(text) - d.span.col + 1)))
    caret = " " * (d.span.col - 1) + "^" + "~" * (width - 1)
    return f"{head}\n    {text}\n    {caret}"


class CompileError(Exception):
    """A user's mistake in a program (exit 1)."""

    def __init__(self, diags: list[Diagnostic] | Diagnostic):
        self.diags = [diags] if isinstance(diags, Diagnostic) else list(diags)
        super().__init__("; ".join(d.message for d in self.diags))


def error(span: Span, message: str, code: str = "") -> CompileError:
    return CompileError(Diagnostic(span, message, "error", code))


class UsageError(Exception):
    """A problem outside the program (a path that cannot be read or written, no C
    compiler): the driver prints 'dcc: error: <message>' and exits 1."""


class InternalError(Exception):
    """A compiler bug; the driver prints 'internal compiler error in phase X' and exits 2."""
