"""The dcc command line: --check on every paper program, diagnostics and exit codes."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from dcc import driver

ROOT = Path(__file__).resolve().parents[1]
PAPER = sorted((ROOT / "programs/paper").glob("*.diderot"))


def dcc(*args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "dcc", *map(str, args)], capture_output=True,
                          text=True, cwd=ROOT, check=False)


def test_paper_programs_all_check():
    assert len(PAPER) >= 9
    for p in PAPER:
        r = dcc("--check", p)
        assert r.returncode == 0 and r.stderr == "", (p.name, r.stderr)


def test_user_error_exits_1_with_location_and_caret(tmp_path):
    bad = tmp_path / "bad.diderot"
    bad.write_text("input vec3 a;\nvec3 b = a + 1.5;\nstrand s(int i) { output real o = 0; "
                   "update { stabilize; } }\ninitially [ s(i) | i in 0..1 ];\n")
    r = dcc("--check", bad)
    assert r.returncode == 1
    first, src, caret = r.stderr.splitlines()[:3]
    assert first.startswith(f"{bad}:2:10: error:")
    assert "vec3" in first and "real" in first
    assert src.strip() == "vec3 b = a + 1.5;" and caret.strip().startswith("^")
    assert "Traceback" not in r.stderr


def test_missing_source_file():
    r = dcc("--check", "no/such/file.diderot")
    assert r.returncode == 1 and "cannot read" in r.stderr and "Traceback" not in r.stderr


def test_compiler_bug_is_an_internal_error_naming_the_phase(monkeypatch, capsys):
    import dcc.midir.from_high as mid

    def broken(mod):
        raise KeyError("boom")
    monkeypatch.setattr(mid, "expand_probes", broken)
    rc = driver.main([str(ROOT / "programs/paper/fig2.diderot"), "--print-ir", "text", "--ir-stage", "low"])
    err = capsys.readouterr().err
    assert rc == 2
    assert "internal compiler error in phase mid" in err and "Traceback" not in err


@pytest.mark.parametrize("style", ["text", "unicode", "latex"])
def test_print_ir_every_style_on_fig2(style):
    r = dcc("--print-ir", style, "--ir-stage", "mid", ROOT / "programs/paper/fig2.diderot")
    assert r.returncode == 0 and "load_nbhd" in r.stdout


@pytest.mark.parametrize("name", ["fig2.diderot", "appC_hessian.diderot"])
def test_generated_c_is_deterministic_across_processes(tmp_path, name):
    import os
    texts = []
    for seed in ("1", "2"):
        out = tmp_path / f"{seed}.c"
        r = subprocess.run([sys.executable, "-m", "dcc", str(ROOT / "programs/paper" / name),
                            "--emit-c", str(out), "--stop-after", "c"], capture_output=True, text=True,
                           cwd=ROOT, check=False, env=dict(os.environ, PYTHONHASHSEED=seed))
        assert r.returncode == 0, r.stderr
        texts.append(out.read_text())
    assert texts[0] == texts[1]


def test_int_literal_out_of_range(tmp_path):
    src = tmp_path / "big.diderot"
    src.write_text("strand s(int i) {\n  output int n = 3000000000 + i;\n  update { stabilize; }\n}\n"
                   "initially [ s(i) | i in 0..2 ];\n")
    r = dcc(src, "-o", tmp_path / "big")
    assert r.returncode == 1
    assert f"{src}:2:18: error: integer literal 3000000000 does not fit in a 32-bit int" in r.stderr


UNSUPPORTED = {
    "sphere_value": "strand s(vec3 p) { output vec3 pos = p; update { s{} nb = sphere(1.0); "
                    "stabilize; } }\ninitially { s([real(i), 0, 0]) | i in 0..3 };\n",
    "global_image": "image(3)[] img = image(\"x.nrrd\");\nfield#2(3)[] F = bspln3 ⊛ img;\n"
                    "strand s(int i) { output real o = F([0,0,0]); update { stabilize; } }\n"
                    "initially [ s(i) | i in 0..2 ];\n",
}


@pytest.mark.parametrize("name", sorted(UNSUPPORTED))
def test_valid_but_unsupported_programs_are_user_errors(tmp_path, name):
    """What the back end cannot do yet is a diagnostic at the construct (exit 1), never exit 2."""
    src = tmp_path / f"{name}.diderot"
    src.write_text(UNSUPPORTED[name])
    r = dcc(src, "-o", tmp_path / name)
    assert r.returncode == 1, r.stderr
    assert f"{src}:" in r.stderr and "error:" in r.stderr
    assert "internal compiler error" not in r.stderr and "Traceback" not in r.stderr


def test_ctrl_c_during_a_compile_is_no_traceback(tmp_path):
    """SIGINT while dcc compiles (the crease-line renderer: seconds of work): the
    message 'dcc: interrupted', status 130, no traceback, no executable and no
    temporary file left in the output directory."""
    import signal
    import time
    src = Path(__file__).resolve().parents[1] / "programs" / "features" / "render_crease_line.diderot"
    p = subprocess.Popen([sys.executable, "-m", "dcc", str(src), "-o", str(tmp_path / "prog"), "--no-cache"],
                         stderr=subprocess.PIPE, text=True)
    time.sleep(1.5)
    p.send_signal(signal.SIGINT)
    err = p.communicate(timeout=120)[1]
    assert p.returncode == 130, err
    assert "dcc: interrupted" in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []
