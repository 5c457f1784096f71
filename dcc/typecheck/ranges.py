"""Integer literals must fit the program's int type (32-bit, or 64-bit with --long-int),
and so must int expressions whose operands are all constants.

dcc's ints follow C (two's complement, `/` truncating toward zero, `%` with the
sign of the dividend) where C defines the result; overflow and division by zero
are errors: diagnosed here when the operands are constants (`7 / 0`,
`2147483647 + 1`), stopped with a run-time error otherwise (dcc/intops.h).
"""

from __future__ import annotations

from dcc import ast as A
from dcc.diagnostics import CompileError, Diagnostic

_SYMBOL = {"iadd": "+", "isub": "-", "imul": "*", "idiv": "/", "imod": "%"}


def check_int_literals(prog: A.Program, bits: int) -> None:
    lo, hi = -(2 ** (bits - 1)), 2 ** (bits - 1) - 1
    bad: list[Diagnostic] = []
    order: list[object] = []        # every node, parents before children
    stack: list[object] = [prog]
    while stack:
        n = stack.pop()
        order.append(n)
        if isinstance(n, A.IntLit) and not lo <= n.value <= hi:
            hint = " (compile with --long-int for 64-bit ints)" if bits == 32 else ""
            bad.append(Diagnostic(n.span, f"integer literal {n.value} does not fit in a {bits}-bit int{hint}"))
        if isinstance(n, tuple):
            stack.extend(n)
        elif hasattr(n, "__dataclass_fields__"):
            stack.extend(getattr(n, f) for f in n.__dataclass_fields__ if f not in ("span", "ty"))
    if not bad:
        bad = _constant_errors(order, bits)
    if bad:
        raise CompileError(sorted(bad, key=lambda d: (d.span.line, d.span.col)))


def _constant_errors(order: list[object], bits: int) -> list[Diagnostic]:
    """Evaluates the constant int expressions, children first; one diagnostic per
    operation that overflows or divides by zero (its enclosing expressions are then
    not constants)."""
    lo, hi = -(2 ** (bits - 1)), 2 ** (bits - 1) - 1
    vals: dict[int, int] = {}
    bad: list[Diagnostic] = []
    for n in reversed(order):
        if isinstance(n, A.IntLit):
            vals[id(n)] = n.value
        elif isinstance(n, A.Prim) and n.op in (*_SYMBOL, "ineg", "iabs") and all(id(a) in vals for a in n.args):
            args = [vals[id(a)] for a in n.args]
            v, why = _evaluate(n.op, args)
            if why is None and not lo <= v <= hi:
                text = f"{args[0]} {_SYMBOL[n.op]} {args[1]}" if len(args) == 2 else \
                    f"{'-' if n.op == 'ineg' else 'abs'}({args[0]})"
                why = f"integer overflow: {text} = {v} does not fit in a {bits}-bit int"
            if why is not None:
                bad.append(Diagnostic(n.span, why))
            else:
                vals[id(n)] = v
    return bad


def _evaluate(op: str, args: list[int]) -> tuple[int, str | None]:
    """C's result of op on exact integers, or a reason why there is none."""
    if op == "ineg":
        return -args[0], None
    if op == "iabs":
        return abs(args[0]), None
    a, b = args
    if op in ("idiv", "imod") and b == 0:
        return 0, f"integer division by zero: {a} {_SYMBOL[op]} {b}"
    if op == "idiv":
        q = abs(a) // abs(b)
        return (q if (a < 0) == (b < 0) else -q), None
    if op == "imod":
        q = abs(a) // abs(b)
        return a - b * (q if (a < 0) == (b < 0) else -q), None
    return {"iadd": a + b, "isub": a - b, "imul": a * b}[op], None
