"""Compiler bugs the program generator (tests/fuzz) found, each reduced to a program."""

from __future__ import annotations

import numpy as np


def test_min_max_of_equal_operands(compile_program):
    """min(x, x) and max(x, x) after value numbering were printed as the C self-comparison
    `t < t ? t : t`, which gcc -Wall warns about (an internal error in build)."""
    exe = compile_program("""
strand S(int i) {
  real s = 0.5 * real(i) - 1.0;
  output real a = max(s, s) + 2.0 * min(s, s);
  output int b = max(i, i) + min(i - 1, i - 1);
  output real c = (s if (s < s) else 3.0) + (s if (s > s) else 4.0);
  update { stabilize; }
}
initially [ S(i) | i in 0..4 ];
""")
    exe.run("-o-a", "a.nrrd", "-o-b", "b.nrrd", "-o-c", "c.nrrd")
    s = 0.5 * np.arange(5) - 1.0
    np.testing.assert_array_equal(exe.output("a.nrrd"), 3 * s)
    np.testing.assert_array_equal(exe.output("b.nrrd"), 2 * np.arange(5) - 1)
    np.testing.assert_array_equal(exe.output("c.nrrd"), np.full(5, 7.0))


def test_phi_of_an_imported_value(compile_program):
    """`(false || true) || (true || false)`: the inner `true` was value-numbered to the
    constant the first `||` computed (imported: it ran on every path there), which
    --check-ir rejected as a phi operand from outside its branch."""
    exe = compile_program("""
strand S(int i) {
  output real acc = 0.0;
  update {
    if ((false || true) || (true || false)) { acc += 1.0 + real(i); }
    if ((true && false) && (false && true)) { acc += 10.0; }
    stabilize;
  }
}
initially [ S(i) | i in 0..3 ];
""")
    exe.run("-o", "acc.nrrd")
    np.testing.assert_array_equal(exe.output("acc.nrrd"), 1.0 + np.arange(4))
