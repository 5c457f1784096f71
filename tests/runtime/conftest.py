"""Build the C runtime's test programs (runtime/tests/*.c) once per session.

Generated code is built with ``gcc -O3 -std=c11 -Wall -Wextra -pthread
-I runtime/include [-DDCC_DOUBLE] gen.c runtime/src/*.c -lz -lm``. gcc
compiles each of those files as a separate translation unit, so the session
compiles runtime/src/*.c once per precision with exactly these flags (plus
``-Werror``: a warning fails the build) and links every test program against
the objects. One program per precision is also built with the literal
one-shot command (``oneshot_build``). Builds run in parallel, one per core.
"""

from __future__ import annotations

import os
import subprocess
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import pytest

from dcc.codegen_c.build import cc, host_target

ROOT = Path(__file__).resolve().parents[2]
RUNTIME = ROOT / "runtime"
SOURCES = sorted((RUNTIME / "src").glob("*.c"))
PROGRAMS = sorted(p.stem for p in (RUNTIME / "tests").glob("*.c"))
PRECISIONS = ("float", "double")
# Extra configurations: name -> defines, and the programs built in them.
DEFINES = {"float": [], "double": ["-DDCC_DOUBLE"], "long": ["-DDCC_LONG_INT"]}
# Configurations that differ from a base one in a few runtime sources only:
# name -> (base configuration, extra defines, the sources compiled with them).
# "fallback-*": eigen.c sends every 3x3 matrix of its closed form on to Jacobi;
# "native-*": eigen.c for the host CPU, as generated programs build it by default
# (dcc.codegen_c.build.flags), whose results must not differ.
VARIANTS = {
    **{f"fallback-{prec}": (prec, ["-DDCC_EIGEN_FORCE_FALLBACK"], ["eigen.c"]) for prec in PRECISIONS},
    **{f"native-{prec}": (prec, [*host_target(cc())[0], "-ffp-contract=off", "-fno-math-errno"], ["eigen.c"])
       for prec in PRECISIONS},
}
EXTRA_BUILDS = [("args_tool", "long"), ("test_seq", "long"),
                *(("test_eigen", f"{v}-{prec}") for v in ("fallback", "native") for prec in PRECISIONS)]
CFLAGS = [
    "-O3",
    "-std=c11",
    "-Wall",
    "-Wextra",
    "-Werror",
    "-pthread",
    "-I",
    str(RUNTIME / "include"),
]
LIBS = ["-lz", "-lm"]
ONESHOT_PROGRAM = "test_print"


def defines(config: str) -> list[str]:
    if config in VARIANTS:
        base, extra, _ = VARIANTS[config]
        return DEFINES[base] + extra
    return DEFINES[config]


def objects_config(src: Path, config: str) -> str:
    """The configuration whose object of `src` a program of `config` links."""
    if config in VARIANTS and src.name not in VARIANTS[config][2]:
        return VARIANTS[config][0]
    return config


def oneshot_command(source: Path, exe: Path, precision: str) -> list[str]:
    """The generated-code build command, verbatim (plus -Werror)."""
    return [
        "gcc",
        *CFLAGS,
        *defines(precision),
        str(source),
        *map(str, SOURCES),
        "-o",
        str(exe),
        *LIBS,
    ]


@dataclass(frozen=True)
class Build:
    exe: Path
    ok: bool
    log: str


def _gcc(args: list[str], target: Path) -> Build:
    proc = subprocess.run(["gcc", *args], capture_output=True, text=True, check=False)
    return Build(
        target,
        proc.returncode == 0 and not proc.stderr,
        "gcc " + " ".join(args) + "\n" + proc.stderr,
    )


class Builds:
    """The compiled programs, keyed by (program name, configuration)."""

    def __init__(self, out: Path):
        with ThreadPoolExecutor(max_workers=os.cpu_count() or 2) as pool:
            objects = {
                (src, prec): pool.submit(self._object, out, src, prec)
                for src in SOURCES
                for prec in [*DEFINES, *VARIANTS]
                if objects_config(src, prec) == prec
            }
            oneshot = {
                prec: pool.submit(self._oneshot, out, prec) for prec in PRECISIONS
            }
            self._objects = {key: f.result() for key, f in objects.items()}
            keys = [
                (name, prec) for name in PROGRAMS for prec in PRECISIONS
            ] + EXTRA_BUILDS
            programs = {key: pool.submit(self._program, out, *key) for key in keys}
            self._programs = {key: f.result() for key, f in programs.items()}
            self._oneshot = {prec: f.result() for prec, f in oneshot.items()}

    @staticmethod
    def _object(out: Path, src: Path, precision: str) -> Build:
        obj = out / f"{src.stem}-{precision}.o"
        return _gcc([*CFLAGS, *defines(precision), "-c", str(src), "-o", str(obj)], obj)

    @staticmethod
    def _oneshot(out: Path, precision: str) -> Build:
        exe = out / f"oneshot-{precision}"
        cmd = oneshot_command(
            RUNTIME / "tests" / f"{ONESHOT_PROGRAM}.c", exe, precision
        )
        return _gcc(cmd[1:], exe)

    def _program(self, out: Path, name: str, precision: str) -> Build:
        mine = [self._objects[(src, objects_config(src, precision))] for src in SOURCES]
        failed = [b for b in mine if not b.ok]
        if failed:
            return Build(out / name, False, "".join(b.log for b in failed))
        exe = out / f"{name}-{precision}"
        objs = [str(b.exe) for b in mine]
        return _gcc(
            [
                *CFLAGS,
                *defines(precision),
                str(RUNTIME / "tests" / f"{name}.c"),
                *objs,
                "-o",
                str(exe),
                *LIBS,
            ],
            exe,
        )

    @staticmethod
    def _checked(build: Build, what: str) -> Path:
        if not build.ok:
            pytest.fail(f"building {what} failed or warned:\n{build.log}")
        return build.exe

    def exe(self, name: str, precision: str) -> Path:
        return self._checked(self._programs[(name, precision)], f"{name} ({precision})")

    def oneshot(self, precision: str) -> Path:
        return self._checked(
            self._oneshot[precision], f"one-shot {ONESHOT_PROGRAM} ({precision})"
        )


@pytest.fixture(scope="session")
def builds(tmp_path_factory) -> Builds:
    return Builds(tmp_path_factory.mktemp("runtime-build"))


@pytest.fixture(params=PRECISIONS)
def precision(request) -> str:
    return request.param


def _run(
    exe: Path,
    *args: str,
    input: str | None = None,
    env: dict | None = None,
    cwd: Path | None = None,
) -> subprocess.CompletedProcess:
    """Runs a test program with a time limit, capturing text output."""
    full_env = dict(os.environ, **(env or {}))
    return subprocess.run(
        [str(exe), *args],
        input=input,
        capture_output=True,
        text=True,
        timeout=60,
        env=full_env,
        cwd=cwd,
        check=False,
    )


@pytest.fixture(scope="session")
def run():
    """``run(exe, *args, input=, env=, cwd=)`` -> CompletedProcess."""
    return _run
