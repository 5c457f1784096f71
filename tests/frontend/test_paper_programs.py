"""Every transcription in programs/paper parses and type-checks, fast enough."""

from __future__ import annotations

import pytest
from helpers import PAPER

from dcc import ast as A
from dcc.parser import parse, parse_file
from dcc.typecheck import check_file

PROGRAMS = sorted(PAPER.glob("*.diderot"))
REQUIRED = ["fig2", "fig4", "appA", "appB", "appC", "appD1", "appD2", "appD3", "sec41_critical",
            "sec41_ridge_surface", "sec41_ridge_line", "sec52_mode", "sec53_crease", "sec54_q",
            "sec54_sh"]


def test_all_transcriptions_present() -> None:
    names = {p.stem for p in PROGRAMS}
    assert set(REQUIRED) <= names
    assert (PAPER / "README.md").exists()


@pytest.mark.parametrize("path", PROGRAMS, ids=lambda p: p.stem)
def test_paper_program_checks(path) -> None:
    prog = check_file(path)
    assert isinstance(prog, A.Program) and prog.path == str(path)
    assert len(prog.strands) == 1 and prog.initially is not None
    assert any(s.output for s in prog.strands[0].state)


def test_line_counts_match_the_paper() -> None:
    # listings keep the paper's line numbering (fixes never add or remove lines)
    expect = {"fig2": 50, "fig4": 83, "appA": 124, "appB": 296, "appC": 14, "appD2": 22,
              "appD3": 264}
    for stem, n in expect.items():
        assert len((PAPER / f"{stem}.diderot").read_text(encoding="utf-8").splitlines()) == n, stem


def test_parse_file_matches_parse() -> None:
    p = PAPER / "appD2.diderot"
    assert parse_file(p) == parse(p.read_text(encoding="utf-8"), str(p))
