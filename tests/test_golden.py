"""Golden tests of the IR dumps (`dcc --print-ir text --ir-stage S`) of small programs.

Regenerate with `pytest tests/test_golden.py --update-golden` and review the diff.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from dcc.driver import compile_program
from dcc.options import Options

GOLDEN = Path(__file__).parent / "golden"
# LowIR dumps are long (every tensor op unrolled): one program is kept at that stage
CASES = [(p, stage) for p in sorted(GOLDEN.glob("*.diderot")) for stage in ("high", "mid", "low")
         if stage != "low" or p.stem == "probe_grad"]


@pytest.mark.parametrize("path,stage", CASES, ids=[f"{p.stem}-{s}" for p, s in CASES])
def test_ir_dump_matches_golden(path: Path, stage: str, request):
    res = compile_program(Options(source=str(path), print_ir="text", ir_stage=stage))
    text = res["ir_text"]
    want = GOLDEN / f"{path.stem}.{stage}.txt"
    if request.config.getoption("--update-golden"):
        want.write_text(text)
    assert want.exists(), f"missing golden file {want.name}: run with --update-golden"
    assert text == want.read_text()


def test_ir_dump_is_deterministic():
    path = GOLDEN / "probe_grad.diderot"
    a = compile_program(Options(source=str(path), print_ir="text", ir_stage="low"))["ir_text"]
    b = compile_program(Options(source=str(path), print_ir="text", ir_stage="low"))["ir_text"]
    assert a == b


def _mid(name: str) -> str:
    return compile_program(Options(source=str(GOLDEN / name), print_ir="text", ir_stage="mid"))["ir_text"]


def test_value_and_gradient_share_loads_and_weights():
    mid = _mid("probe_grad.diderot")
    assert mid.count("= load_nbhd(") == 1
    assert mid.count("= w2i(") == 1
    # orders 0 and 1 on each of 3 axes, each weight vector computed once
    assert mid.count("= kernel_weights(") == 6
    assert "probe_ok" in mid  # unguarded: the support test is there


def test_guarded_probe_has_no_bounds_test():
    mid = _mid("hessian_guarded.diderot")
    assert "probe_ok" not in mid and "nan_unless" not in mid
    assert mid.count("= load_nbhd(") == 1
    # a Hessian needs orders 0..2 on every axis and no more
    assert mid.count("= kernel_weights(") == 9
    assert "order=3" not in mid


def test_inside_on_another_image_or_smaller_support_keeps_the_bounds_test(tmp_path):
    """inside(x, G) says nothing about F's image, and inside with a tent (support 1)
    does not cover a bspln3 probe (support 2): both probes keep their test."""
    src = tmp_path / "p.diderot"
    src.write_text("""
input image(3)[] a ("a");
input image(3)[] b ("b");
field#2(3)[] F = bspln3 ⊛ a;
field#0(3)[] G = tent ⊛ b;
field#0(3)[] H = tent ⊛ a;
strand s(int i) {
  output real v = 0;
  update {
    vec3 x = [0.1*real(i), 0, 0];
    if (inside(x, G)) { v = F(x); }
    if (inside(x, H)) { v += F(x); }
    stabilize;
  }
}
initially [ s(i) | i in 0..1 ];
""")
    mid = compile_program(Options(source=str(src), print_ir="text", ir_stage="mid"))["ir_text"]
    assert mid.count("= probe_ok(") == 2


def test_state_nothing_reads_gets_no_storage():
    """Fig. 2's UVmax, rayU and rayV only initialize rayVec: the strand keeps just
    what its methods read and its output."""
    low = compile_program(Options(source=str(GOLDEN.parent.parent / "programs/paper/fig2.diderot"),
                                  print_ir="text", ir_stage="low"))["low"]
    assert sorted(st.slot.name for st in low.state) == ["gray", "rayN", "rayVec", "rgba", "tt"]


def test_guarded_probe_uses_short_vectors(tmp_path):
    """Under inside(), a bspln3 Hessian probe loads its 4x4 x-rows of 4 voxels once each as
    vectors and no scalar voxel loads remain.  Four rows at a time (a z slab) are dotted
    with each of the three x-weight vectors (orders 0, 1, 2) by one transposed dot
    (vdott: 3 x 4 = 12), the four slabs' y sums for the 6 (x, y) order pairs with sum
    <= 2 by 6 more, and the z sum of each of the 6 second derivatives is one dot.  A c4hexic neighbourhood (216 voxels) is one array filled by a
    loop, reduced over x by 3 weight vectors (orders 0-2), over y for the 6 order pairs
    with sum <= 2 and over z for the 6 derivative combinations of order 2 (15 reductions,
    the unrolled form's 216-voxel row sums included)."""
    src = tmp_path / "b3.diderot"
    src.write_text((GOLDEN / "hessian_guarded.diderot").read_text()
                   .replace("field#4(3)[] F = c4hexic", "field#2(3)[] F = bspln3"))
    for path, rows, dots, tdots, loads, arrays, sepdots in ((src, 16, 6, 18, 0, 0, 0),
                                                            (GOLDEN / "hessian_guarded.diderot", 0, 0, 0, 0, 1, 15)):
        low = compile_program(Options(source=str(path), print_ir="text", ir_stage="low"))["ir_text"]
        update = low[low.index("update()"):]
        assert update.count("= vload_row(") == rows
        assert update.count("= vdot(") == dots
        assert update.count("= vdott(") == tdots
        assert update.count("= img_load(") == loads
        assert update.count("= nbhd_load(") == arrays
        assert update.count("= sepdot(") == sepdots
