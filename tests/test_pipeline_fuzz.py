"""Mutated paper programs never crash the compiler: every phase up to C emission
either succeeds or reports a user error (CompileError) — never an internal error."""

from __future__ import annotations

import re
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dcc.diagnostics import CompileError
from dcc.driver import compile_program
from dcc.options import Options
from tests.fuzz.mutate import KINDS, apply_mutation

ROOT = Path(__file__).resolve().parents[1]
TOKEN = re.compile(r"\s+|//[^\n]*|\"[^\"]*\"|[A-Za-z_][A-Za-z_0-9']*|\d+\.\d+|\d+|\S")
SOURCES = {p.name: p.read_text() for p in (ROOT / "programs/paper").glob("*.diderot")
           if p.name in ("fig2.diderot", "appC.diderot", "sec41_critical.diderot", "fig4.diderot",
                         "appD2.diderot")}


REPLACEMENTS = ["+", "-", "*", "•", "⊗", "∇", "1", "0.5", "x", "(", ")", "[", "]", ";", "F", "pos", "if",
                "else", "|", "sphere", "new", "die", "stabilize", "P", "{", "}", "sum", "in"]


def tokens(text: str) -> list[str]:
    return TOKEN.findall(text)


@st.composite
def mutated(draw):
    name = draw(st.sampled_from(sorted(SOURCES)))
    toks = tokens(SOURCES[name])
    for _ in range(draw(st.integers(1, 3))):
        i = draw(st.integers(0, len(toks) - 1))
        kind = draw(st.sampled_from(KINDS))
        j = draw(st.integers(0, len(toks) - 1))
        apply_mutation(toks, kind, i, j, draw(st.sampled_from(REPLACEMENTS)))
    return "".join(toks)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mutated())
def test_mutations_give_diagnostics_not_crashes(tmp_path_factory, text):
    path = tmp_path_factory.mktemp("fuzz") / "m.diderot"
    path.write_text(text)
    try:
        compile_program(Options(source=str(path), emit_c=str(path.with_suffix(".c")), check_ir=True))
    except CompileError:
        pass


def test_mutation_campaign_slice(tmp_path):
    """A fixed slice of `python -m tests.fuzz.campaign mutate`: 2000 mutants of every
    program in programs/paper, paper2 and v2 through the front end in process, every
    25th that type-checks through gcc; no internal error, traceback, C warning or
    malformed diagnostic."""
    import random

    from tests.fuzz.mutate import check_mutant, mutant
    rng = random.Random(2026)
    findings, outcomes, typed = [], {}, 0
    for k in range(2000):
        name, text = mutant(rng)
        outcome, finding = check_mutant(text, tmp_path / "m.diderot", build=False)
        if outcome == "checked":
            typed += 1
            if typed % 25 == 0:
                outcome, finding = check_mutant(text, tmp_path / "m.diderot", build=True)
        outcomes[outcome] = outcomes.get(outcome, 0) + 1
        if finding:
            findings.append(f"mutant {k} of {name}: {finding}\n{text}")
    assert not findings, findings[0]
    assert outcomes.get("rejected", 0) > 1000 and outcomes.get("built", 0) >= 3, outcomes
