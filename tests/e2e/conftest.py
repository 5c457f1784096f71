"""Helpers for end-to-end tests: compile a Diderot program with dcc, run it, read outputs."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import nrrd
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))


class Compiled:
    def __init__(self, exe: Path, workdir: Path):
        self.exe, self.workdir = exe, workdir

    def run(self, *args: str, check: bool = True) -> subprocess.CompletedProcess:
        r = subprocess.run([str(self.exe), *map(str, args)], cwd=self.workdir,
                           capture_output=True, text=True, timeout=300, check=False)
        if check and r.returncode != 0:
            raise AssertionError(f"{self.exe.name} failed ({r.returncode}):\n{r.stderr}")
        return r

    def output(self, name: str) -> np.ndarray:
        data, _ = nrrd.read(str(self.workdir / name), index_order="C")
        return data


SANITIZER_REPORTS = ("ERROR: AddressSanitizer", "runtime error:", "WARNING: ThreadSanitizer", "ERROR: LeakSanitizer")


def sanitizer_findings(stderr: str) -> list[str]:
    """The sanitizer reports (dcc --sanitize=...) in a run's stderr."""
    return [f for f in SANITIZER_REPORTS if f in stderr]


def dcc(*args: str, cwd: Path | None = None, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "dcc", *map(str, args)], cwd=cwd or ROOT, env=env,
                          capture_output=True, text=True, timeout=300, check=False)


@pytest.fixture
def compile_program(tmp_path: Path):
    def build(text: str, name: str = "prog", double: bool = False) -> Compiled:
        src = tmp_path / f"{name}.diderot"
        src.write_text(text)
        exe = tmp_path / name
        r = dcc(src, "-o", exe, "--check-ir", *(["--double"] if double else []))
        if r.returncode != 0:
            raise AssertionError(f"dcc failed ({r.returncode}):\n{r.stderr}")
        return Compiled(exe, tmp_path)
    return build
