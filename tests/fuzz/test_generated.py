"""A fixed slice of the program generator's campaign (tests/fuzz/campaign.py):
generated programs built in float and double with --check-ir, every output against
the numpy oracle, and a check that the harness sees a miscompile."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings

from tests.fuzz.gen import generate, programs
from tests.fuzz.run import check_program
from tests.fuzz.text import program_text

SEEDS = range(30)
# seeds a campaign flagged, each an oracle tolerance fixed since (the README's table):
# 100130: det((M•p) ⊗ (p + p)) is 0, float's cofactor products (~1e4) leave 0.05;
# 81512: inv(F(x) * identity[2]) near a zero of F; 80744, 102349 and 62055: inv of a
# small but well-conditioned matrix, its rounding amplified into later sums; 82385:
# inv(F0 × (F0/1.621) * identity[2]), exactly singular in dcc (ε antisymmetry: 0, so
# inf and NaN), 1e-17 in numpy's unsimplified arithmetic
FOUND = (100130, 81512, 80744, 62055, 102349, 82385)


@pytest.mark.parametrize("seed", SEEDS)
def test_generated_program_matches_oracle(tmp_path: Path, seed: int):
    rep = check_program(generate(seed), tmp_path, seed, determinism=seed % 3 == 0)
    assert not rep.findings, "\n".join(rep.findings[:5])


@pytest.mark.parametrize("seed", FOUND)
def test_campaign_findings_stay_fixed(tmp_path: Path, seed: int):
    rep = check_program(generate(seed), tmp_path, seed)
    assert not rep.findings, "\n".join(rep.findings[:5])


def test_slice_compares_values():
    """The fixed slice is not vacuous: its programs have outputs, strands and fields."""
    progs = [generate(s) for s in SEEDS]
    assert {p.dim for p in progs} == {1, 2, 3} and any(not p.grid for p in progs)
    assert sum(len(p.fields) for p in progs) > 60
    assert any(p.version2 for p in progs) and any(p.stabilize for p in progs)


def test_harness_reports_a_miscompile(tmp_path: Path):
    """Compiling a program whose text differs from the oracle's (one '+' made '-' in an
    output) is reported: the oracle's comparison can fail."""
    for seed in range(40):
        prog = generate(seed)
        text = program_text(prog)
        lines = text.split("\n")
        hits = [i for i, ln in enumerate(lines) if ln.strip().startswith("o") and " + F" in ln]
        if hits:
            lines[hits[0]] = lines[hits[0]].replace(" + F", " - F", 1)
            rep = check_program(prog, tmp_path / str(seed), seed, text="\n".join(lines))
            assert rep.findings and "want" in rep.findings[0]
            return
    pytest.fail("no program with a field sum in an output")


@settings(max_examples=4, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(programs(max_exprs=6))
def test_hypothesis_programs_match_oracle(tmp_path_factory, prog):
    rep = check_program(prog, tmp_path_factory.mktemp("hyp"), 0)
    assert not rep.findings, "\n".join(rep.findings[:5])
