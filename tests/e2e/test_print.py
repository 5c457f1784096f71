"""print in strands: the original's formatting (9/17 significant digits, tensors as
[a,b]) and a deterministic order (strand order) whatever the number of workers."""

from __future__ import annotations

import pytest

PROG = """
strand s(int i) {
  output real v = 0;
  int n = 0;
  update {
    n += 1;
    print("s", i, " n=", n, " x=", 0.1*real(i), " t=", [real(i), 0.5], " b=", n > 1, "\\n");
    if (n >= 3) { v = real(i); stabilize; }
  }
}
initially [ s(i) | i in 0..20 ];
"""


@pytest.mark.parametrize("double,tenth", [(False, "0.100000001"), (True, "0.10000000000000001")])
def test_print_format_and_order(compile_program, double, tenth):
    exe = compile_program(PROG, double=double)
    one = exe.run("-n", 1).stdout
    two = exe.run("-n", 2).stdout
    assert one == two
    lines = one.splitlines()
    assert len(lines) == 21 * 3
    assert lines[0] == "s0 n=1 x=0 t=[0,0.5] b=false"
    assert lines[3 + 1] == f"s1 n=2 x={tenth} t=[1,0.5] b=true"


def test_long_int_outputs_64_bit_ints(tmp_path):
    from tests.e2e.conftest import Compiled, dcc
    src = tmp_path / "big.diderot"
    src.write_text("strand s(int i) {\n  output int n = 3000000000 + i;\n  update { stabilize; }\n}\n"
                   "initially [ s(i) | i in 0..2 ];\n")
    assert dcc(src, "-o", tmp_path / "big", "--long-int").returncode == 0
    exe = Compiled(tmp_path / "big", tmp_path)
    exe.run("-o", "n.nrrd")
    n = exe.output("n.nrrd")
    assert n.dtype.itemsize == 8 and list(n) == [3000000000, 3000000001, 3000000002]
