"""`dcc --print-ir text|unicode|latex --ir-stage high|mid|low`: readable dumps in index notation."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PROG = ROOT / "tests/golden/probe_grad.diderot"


def dump(style: str, stage: str, prog: Path = PROG) -> str:
    r = subprocess.run([sys.executable, "-m", "dcc", str(prog), "--print-ir", style, "--ir-stage", stage],
                       capture_output=True, text=True, cwd=ROOT, check=False)
    assert r.returncode == 0, r.stderr
    return r.stdout


def test_unicode_high_shows_convolution_and_pushed_derivative():
    text = dump("unicode", "high")
    assert "⊛" in text and "Probe(" in text
    assert "∂" in text  # ∇F(x): the derivative sits on the kernel after normalization
    assert "λ(" in text and "⟨" in text


def test_mid_shows_probe_expansion_with_sums():
    text = dump("unicode", "mid")
    for op in ("w2i(", "floor_ivec(", "load_nbhd(", "kernel_weights(", "w2i_transpose("):
        assert op in text
    assert "Σ" in text


def test_latex_is_math_markup():
    text = dump("latex", "mid")
    assert text.startswith("%") and "\\begin{alltt}" in text and "\\end{alltt}" in text
    assert "\\sum_{" in text and "\\lambda" in text


def test_low_is_scalar_code():
    """Scalar ops and the short-vector rows of voxels (the probe is unguarded:
    its rows are border-controlled, clamped)."""
    text = dump("text", "low")
    assert "vload_row(" in text and "ctl=safe" in text and "radd(" in text and "ein(" not in text


@pytest.mark.parametrize("stage", ["high", "mid", "low"])
def test_appendix_c_program_dumps(stage):
    text = dump("text", stage, ROOT / "programs/paper/appC.diderot")
    assert "update()" in text or "strand_init(" in text
