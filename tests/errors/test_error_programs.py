"""Every tests/errors/*.diderot program must fail with exactly the diagnostics it
lists inline as `// ERROR: <line>:<col>: <message substring>` (no more: one
mistake, one message), each rendered as `file:line:col: error: ...` + caret."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from dcc.diagnostics import CompileError, render
from dcc.typecheck import check_file

HERE = Path(__file__).parent
PROGRAMS = sorted(HERE.glob("*.diderot"))
EXPECT = re.compile(r"//\s*ERROR:\s*(\d+):(\d+):\s*(.*?)\s*$", re.MULTILINE)


def expectations(path: Path) -> list[tuple[int, int, str]]:
    return [(int(a), int(b), m) for a, b, m in EXPECT.findall(path.read_text(encoding="utf-8"))]


def test_corpus_is_large_enough() -> None:
    assert len(PROGRAMS) >= 35
    assert all(expectations(p) for p in PROGRAMS), "every error program needs an ERROR line"


@pytest.mark.parametrize("path", PROGRAMS, ids=lambda p: p.stem)
def test_error_program(path: Path) -> None:
    with pytest.raises(CompileError) as info:
        check_file(path)
    diags = info.value.diags
    got = [(d.span.line, d.span.col, d.message) for d in diags]
    for line, col, msg in expectations(path):
        assert any(ln == line and c == col and msg in m for ln, c, m in got), (
            f"expected {line}:{col}: {msg!r}; got {got}")
    assert len(diags) == len(expectations(path)), f"unexpected extra diagnostics: {got}"
    src = info.value.source  # type: ignore[attr-defined]
    for d in diags:
        text = render(src, d)
        head = text.splitlines()[0]
        assert head.startswith(f"{path}:{d.span.line}:{d.span.col}: error: ")
        assert "^" in text.splitlines()[-1]
