"""Control flow through inlining: early returns in block-bodied functions, foreach
over ranges with loop-carried variables, conditional expressions, short-circuit
&& and || (their right operand must not run when the left decides)."""

from __future__ import annotations

PROG = """
function real f(real x) {
  if (x == 0) return 0;
  real y = x * 2;
  if (y > 5) { return 100; }
  return y + 1;
}
function int g(int n) {
  int acc = 0;
  foreach (int k in 0..n) { acc += k*k; }
  return acc;
}
function bool loud(real x) { print("evaluated ", x, "\\n"); return x > 2; }
strand s(int i) {
  output real v = f(real(i));
  output int w = g(i);
  output real c = 1.5 if i % 2 == 0 else -1.5;
  output bool a = i > 1 && loud(real(i));
  output bool o = i > 1 || loud(real(i));
  update { stabilize; }
}
initially [ s(i) | i in 0..4 ];
"""


def test_functions_loops_and_short_circuit(compile_program):
    exe = compile_program(PROG)
    r = exe.run(*[x for n in "vwcao" for x in (f"-o-{n}", f"{n}.nrrd")])
    assert list(exe.output("v.nrrd")) == [0, 3, 5, 100, 100]
    assert list(exe.output("w.nrrd")) == [sum(k * k for k in range(i + 1)) for i in range(5)]
    assert list(exe.output("c.nrrd")) == [1.5, -1.5, 1.5, -1.5, 1.5]
    assert list(exe.output("a.nrrd")) == [0, 0, 0, 1, 1]
    assert list(exe.output("o.nrrd")) == [0, 0, 1, 1, 1]
    # && calls loud() only when i > 1, || only when i <= 1: once per strand, in strand order
    assert r.stdout.splitlines() == [f"evaluated {i}" for i in range(5)]
