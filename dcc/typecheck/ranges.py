"""Integer literals must fit the program's int type (32-bit, or 64-bit with --long-int)."""

from __future__ import annotations

from dcc import ast as A
from dcc.diagnostics import CompileError, Diagnostic


def check_int_literals(prog: A.Program, bits: int) -> None:
    lo, hi = -(2 ** (bits - 1)), 2 ** (bits - 1) - 1
    bad: list[Diagnostic] = []
    stack: list[object] = [prog]
    while stack:
        n = stack.pop()
        if isinstance(n, A.IntLit) and not lo <= n.value <= hi:
            hint = " (compile with --long-int for 64-bit ints)" if bits == 32 else ""
            bad.append(Diagnostic(n.span, f"integer literal {n.value} does not fit in a {bits}-bit int{hint}"))
        if isinstance(n, tuple):
            stack.extend(n)
        elif hasattr(n, "__dataclass_fields__"):
            stack.extend(getattr(n, f) for f in n.__dataclass_fields__ if f not in ("span", "ty"))
    if bad:
        raise CompileError(sorted(bad, key=lambda d: (d.span.line, d.span.col)))
