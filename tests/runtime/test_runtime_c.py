"""The runtime's self-checking C tests (runtime/tests/test_*.c), in both precisions.

Each program checks its own results and exits nonzero on any failed check.
The other programs in runtime/tests are tools driven by the Python tests.
"""

from pathlib import Path

import pytest

TESTS_DIR = Path(__file__).resolve().parents[2] / "runtime" / "tests"
SELF_TESTS = sorted(p.stem for p in TESTS_DIR.glob("test_*.c"))
ALL_PROGRAMS = sorted(p.stem for p in TESTS_DIR.glob("*.c"))


def test_self_tests_found():
    assert {
        "test_border",
        "test_eigen",
        "test_nrrd_roundtrip",
        "test_pool",
        "test_print",
    } <= set(SELF_TESTS)


@pytest.mark.parametrize("name", SELF_TESTS)
def test_c_program(builds, run, precision, name):
    proc = run(builds.exe(name, precision))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert f"{name}: ok" in proc.stdout


@pytest.mark.parametrize("name", ALL_PROGRAMS)
def test_builds_warning_free(builds, precision, name):
    assert builds.exe(name, precision).exists()


def test_oneshot_generated_code_command(builds, run, precision):
    """The literal generated-code command (all sources in one gcc call) builds and runs."""
    proc = run(builds.oneshot(precision))
    assert proc.returncode == 0, proc.stdout + proc.stderr
