"""Build the C runtime's test programs (runtime/tests/*.c) once per session.

Every program is compiled in both precisions exactly as generated code is
(``gcc -O3 -std=c11 -Wall -Wextra -pthread -I runtime/include [-DDCC_DOUBLE]
prog.c runtime/src/*.c -lz -lm``), plus ``-Werror`` so that a warning fails
the build. The builds run in parallel, one per core.
"""

from __future__ import annotations

import os
import subprocess
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
RUNTIME = ROOT / "runtime"
PROGRAMS = sorted(p.stem for p in (RUNTIME / "tests").glob("*.c"))
PRECISIONS = ("float", "double")
CFLAGS = ["-O3", "-std=c11", "-Wall", "-Wextra", "-Werror", "-pthread", "-I", str(RUNTIME / "include")]


def compile_command(source: Path, exe: Path, precision: str) -> list[str]:
    """The generated-code build command for one program."""
    defines = ["-DDCC_DOUBLE"] if precision == "double" else []
    sources = sorted(str(p) for p in (RUNTIME / "src").glob("*.c"))
    return ["gcc", *CFLAGS, *defines, str(source), *sources, "-o", str(exe), "-lz", "-lm"]


@dataclass(frozen=True)
class Build:
    exe: Path
    ok: bool
    log: str


class Builds:
    """The compiled programs, keyed by (program name, precision)."""

    def __init__(self, out: Path):
        keys = [(name, prec) for name in PROGRAMS for prec in PRECISIONS]
        with ThreadPoolExecutor(max_workers=os.cpu_count() or 2) as pool:
            self._builds = dict(zip(keys, pool.map(lambda k: self._compile(out, *k), keys)))

    @staticmethod
    def _compile(out: Path, name: str, precision: str) -> Build:
        exe = out / f"{name}-{precision}"
        cmd = compile_command(RUNTIME / "tests" / f"{name}.c", exe, precision)
        proc = subprocess.run(cmd, capture_output=True, text=True)
        return Build(exe, proc.returncode == 0 and not proc.stderr, " ".join(cmd) + "\n" + proc.stderr)

    def exe(self, name: str, precision: str) -> Path:
        build = self._builds[(name, precision)]
        if not build.ok:
            pytest.fail(f"building {name} ({precision}) failed or warned:\n{build.log}")
        return build.exe


@pytest.fixture(scope="session")
def builds(tmp_path_factory) -> Builds:
    return Builds(tmp_path_factory.mktemp("runtime-build"))


@pytest.fixture(params=PRECISIONS)
def precision(request) -> str:
    return request.param


def _run(exe: Path, *args: str, input: str | None = None, env: dict | None = None,
         cwd: Path | None = None) -> subprocess.CompletedProcess:
    """Runs a test program with a time limit, capturing text output."""
    full_env = dict(os.environ, **(env or {}))
    return subprocess.run([str(exe), *args], input=input, capture_output=True, text=True,
                          timeout=60, env=full_env, cwd=cwd)


@pytest.fixture(scope="session")
def run():
    """``run(exe, *args, input=, env=, cwd=)`` -> CompletedProcess."""
    return _run
