"""Robustness: mutated paper programs either check or raise CompileError.

Token deletions, swaps, duplications and replacements (and stray characters)
applied to valid programs must never surface as any other exception (a
Python traceback would be a compiler bug shown to a user)."""

from __future__ import annotations

import re

from helpers import PAPER
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dcc.diagnostics import CompileError, render
from dcc.parser import parse
from dcc.typecheck import check

TOKEN = re.compile(r'"(?:[^"\\\n]|\\.)*"|//[^\n]*|/\*.*?\*/|\s+|[A-Za-z_][A-Za-z0-9_\']*'
                   r"|\d+\.\d+|\d+|∇\s*[⊗•×]?|\.\.|&&|\|\||[<>=!+\-*/%]=|.", re.DOTALL)
SOURCES = {p.stem: p.read_text(encoding="utf-8") for p in sorted(PAPER.glob("*.diderot"))}
TOKENS = {k: TOKEN.findall(v) for k, v in SOURCES.items()}
EXTRA = ["@", "`", '"', "/*", "{", "}", "(", ")", "[", "]", ";", "|", "∇", "#", "..", "if",
         "else", "die", "new", "0", "1.5", "real", "vec3", "field#0(3)[]", "x", "π", "'"]


def run(text: str) -> None:
    try:
        prog = parse(text, "mutant.diderot")
        check(prog, text)
    except CompileError as e:
        assert e.diags
        for d in e.diags:
            render(e.source, d)  # type: ignore[attr-defined]


@st.composite
def mutants(draw) -> str:
    name = draw(st.sampled_from(sorted(TOKENS)))
    toks = list(TOKENS[name])
    for _ in range(draw(st.integers(1, 3))):
        i = draw(st.integers(0, len(toks) - 1))
        kind = draw(st.sampled_from(["delete", "swap", "dup", "replace", "insert"]))
        if kind == "delete":
            del toks[i]
        elif kind == "swap":
            j = draw(st.integers(0, len(toks) - 1))
            toks[i], toks[j] = toks[j], toks[i]
        elif kind == "dup":
            toks.insert(i, toks[i])
        elif kind == "replace":
            toks[i] = draw(st.sampled_from(toks))
        else:
            toks.insert(i, draw(st.sampled_from(EXTRA)))
        if not toks:
            break
    return "".join(toks)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mutants())
def test_mutated_programs_fail_cleanly(text: str) -> None:
    run(text)


def test_every_prefix_of_a_program_fails_cleanly() -> None:
    toks = TOKENS["fig4"]
    for n in range(0, len(toks), 7):
        run("".join(toks[:n]))
