"""`dcc --json` and `dcc --library` on the command line: the JSON description
(what prog.json holds), namespaces, and user mistakes (one line or
file:line:col diagnostics, exit 1, never a traceback)."""

from __future__ import annotations

import json

from tests.e2e.conftest import dcc
from tests.library.conftest import PAPER


def test_json_is_prog_json(tmp_path):
    r = dcc("--json", PAPER / "appA.diderot")
    assert r.returncode == 0, r.stderr
    lib = dcc("--library", PAPER / "appA.diderot", "-o", tmp_path / "out" / "appA")
    assert lib.returncode == 0, lib.stderr
    assert (tmp_path / "out" / "appA.json").read_text() == r.stdout
    assert {p.name for p in (tmp_path / "out").iterdir()} == {"appA.h", "appA.json", "libappA.so"}
    desc = json.loads(r.stdout)
    assert desc["namespace"] == "appA" and desc["strands"] == "array" and desc["grid"] == ["vi", "ui"]
    assert desc["float-size"] == 32 and desc["int-size"] == 32
    ins = {i["name"]: i for i in desc["inputs"]}
    assert ins["camEye"]["type"] == {"kind": "tensor", "shape": [3]} and ins["camEye"]["shape"] == [3]
    assert ins["camEye"]["description"] == "camera look-from point" and not ins["camEye"]["has-default"]
    assert ins["phong"]["default"] == [0.1, 0.7, 0.2, 100.0]
    assert ins["litdir"]["default"] == [-1.0, -2.0, -1.0]
    assert ins["camOrtho"]["type"] == "bool" and ins["camOrtho"]["default"] is False
    assert ins["iresU"]["type"] == "int" and ins["iresU"]["set"] == "appA_input_set_iresU"
    assert ins["cmap"]["type"] == {"kind": "image", "dimension": 1, "shape": [3]}
    assert ins["cmap"]["default"] == "cmap.nrrd"
    assert ins["vol"]["set"] == ["appA_input_set_by_name_vol", "appA_input_set_vol"]
    assert desc["outputs"] == [{"name": "rgba", "type": {"kind": "tensor", "shape": [4]}, "type-text": "vec4",
                                "shape": [4], "get": "appA_output_get_rgba", "write": "appA_output_write_rgba",
                                "snapshot": None}]


def test_json_of_a_collection_and_options():
    desc = json.loads(dcc("--json", "--double", "--namespace", "particles", PAPER / "fig4.diderot").stdout)
    assert desc["strands"] == "collection" and desc["float-size"] == 64 and desc["namespace"] == "particles"
    ipos = next(i for i in desc["inputs"] if i["name"] == "ipos")
    assert ipos["type"] == {"kind": "dynseq", "elem-ty": {"kind": "tensor", "shape": [3]}}
    assert ipos["shape"] == [None, 3]
    assert [o["name"] for o in desc["outputs"]] == ["pos"]


def test_non_constant_default_keeps_its_text(tmp_path):
    src = tmp_path / "2nd-try.diderot"
    src.write_text("input real a (\"a\") = 2;\ninput real b (\"b\") = 3*a;\n"
                   "strand s(int i) { output real y = b; update { stabilize; } }\ninitially [ s(i) | i in 0..1 ];\n")
    desc = json.loads(dcc("--json", src).stdout)
    b = desc["inputs"][1]
    assert b["default"] is None and b["default-expr"] == "3*a" and b["has-default"]
    assert desc["namespace"] == "p2nd_try"              # from the file stem, a C identifier


def test_library_user_mistakes(tmp_path):
    for ns in ("no-dash", "dccx"):
        r = dcc("--library", "--namespace", ns, PAPER / "fig2.diderot", "-o", tmp_path / "x")
        assert r.returncode == 1 and "Traceback" not in r.stderr
        assert r.stderr.count("\n") == 1 and f"namespace '{ns}'" in r.stderr
    bad = tmp_path / "bad.diderot"
    bad.write_text("input real x;\nstrand s(int i) { output real y = x + [1,2]; update { stabilize; } }\n"
                   "initially [ s(i) | i in 0..1 ];\n")
    for args in (("--library", bad, "-o", tmp_path / "b"), ("--json", bad)):
        r = dcc(*args)
        assert r.returncode == 1 and "bad.diderot:2:" in r.stderr and "error:" in r.stderr
        assert "Traceback" not in r.stderr
    assert not (tmp_path / "libb.so").exists()
