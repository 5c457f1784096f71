"""print's text, byte for byte, against the original's rules (reference-semantics §5.6)
computed independently in Python: reals with 9 significant digits (float) or 17
(--double) in iostream's default style (C's %g), ints in decimal, booleans true/false,
tensors [a,b,c] nested, fixed sequences {a,b} (of tensors {[a,b],[c,d]}); the 2.0
spelling of the program prints the same bytes."""

from __future__ import annotations

import numpy as np
import pytest

VALUES = [1 / 3, 0.1, 1e20, 2.0, 1e8, 1e-7, -2.5e-300, 123456789.0, 0.0, 1 / 7, 3e38, -1e-30]

PROG1 = """real third = 1.0/3.0;
strand S(int i) {
  output real o = 0;
  update {
    print(%(reals)s, "\\n");
    print(true, " ", false, " ", 1 < 2, " ", i - 7, " ", -2147483647, "\\n");
    print([1.5, 2, third], " ", [[1,2],[3,4]], " ", [[[1,2],[3,4]],[[5,6],[7,8]]], "\\n");
    print({1, 2, 3}, " ", {[1.0,2.0],[3.0,0.5]}, " ", {true, false}, " ", {third}, "\\n");
    real{2} s = {0.25, third};
    print(s{1}, "|", "text", "\\n");
    stabilize;
  }
}
initially [ S(i) | i in 0..0 ];
"""


def reals_src() -> str:
    return ', " ", '.join(repr(v) for v in VALUES)


def g(x: float, double: bool) -> str:
    """The original's real formatting: %.9g of the float value, %.17g of the double."""
    return f"{x:.17g}" if double else f"{float(np.float32(x)):.9g}"


def expected(double: bool) -> str:
    t = g(1 / 3, double)
    return "".join([
        " ".join(g(v, double) for v in VALUES) + "\n",
        "true false true -7 -2147483647\n",
        f"[1.5,2,{t}] [[1,2],[3,4]] [[[1,2],[3,4]],[[5,6],[7,8]]]\n",
        f"{{1,2,3}} {{[1,2],[3,0.5]}} {{true,false}} {{{t}}}\n",
        f"{t}|text\n",
    ])


@pytest.mark.parametrize("double", [False, True])
def test_print_bytes(compile_program, double) -> None:
    src = PROG1 % {"reals": reals_src()}
    exe = compile_program(src, "pr1", double=double)
    out = exe.run("-o", "o.nrrd").stdout
    assert out == expected(double)
    # the same program in the 2.0 syntax prints the same bytes
    v2 = ("#version 2.0\n" + src.replace("real{2} s", "real[2] s").replace("s{1}", "s[1]")
          .replace("initially [ S(i) | i in 0..0 ];", "create_array { S(i) | i in 0..0 }"))
    exe2 = compile_program(v2, "pr2", double=double)
    assert exe2.run("-o", "o.nrrd").stdout == out


def test_print_file_option(compile_program) -> None:
    """-print FILE writes the same bytes to FILE instead of stdout."""
    exe = compile_program(PROG1 % {"reals": reals_src()}, "pr3")
    r = exe.run("-o", "o.nrrd", "-print", "p.txt")
    assert r.stdout == "" and (exe.workdir / "p.txt").read_text() == expected(False)
