"""Hash-consing LowIR builder: value numbering over the structured dominator tree.

Every pure scalar operation is looked up in a scoped table keyed by
(op, args, attrs) before it is emitted, so an equal computation in the same
body, or in a body that encloses it, is computed once.  Two-argument
commutative operations are keyed with sorted arguments (exact in IEEE
arithmetic).  Algebraic identities that EIN produces structurally are folded:
x·1 = x, x + 0 = x, x·0 = 0 (EIN zeros come from δ and ε), −(−x) = x, min(x, x) = x,
x < x = false, (c ? x : x) = x (C compilers warn on self-comparisons); integer
operations on constants are folded exactly.  Real arithmetic on constants is
not folded, so float results match what C computes at run time.  Reals are
dcc_real (REAL) or, in the formulas dcc.lowir.wide picks, double (WREAL); an
arithmetic op's arguments and result have one real type, and the conversions
r2w / w2r are explicit (w2r of a constant is the dcc_real constant: exact).
"""

from __future__ import annotations

import math
from collections import ChainMap

from dcc import ir
from dcc.types import BOOL, INT, REAL

COMMUTATIVE = {"radd", "rmul", "iadd", "imul", "and", "or", "req", "rne", "ieq", "ine", "rmin", "rmax"}
INT_FOLD = {
    "iadd": lambda a, b: a + b, "isub": lambda a, b: a - b, "imul": lambda a, b: a * b,
}
INT_COMPARE = {
    "ilt": lambda a, b: a < b, "ile": lambda a, b: a <= b, "igt": lambda a, b: a > b,
    "ige": lambda a, b: a >= b, "ieq": lambda a, b: a == b, "ine": lambda a, b: a != b,
}


_REAL_ARITH = frozenset({"rmul", "radd", "rsub", "rdiv"})


class LowBuilder:
    def __init__(self, counter: list[int], table: ChainMap | None = None,
                 consts: dict | None = None):
        self.counter = counter
        self.stmts: list[ir.Stmt] = []
        self.table: ChainMap = table if table is not None else ChainMap()
        self.consts: dict = consts if consts is not None else {}

    def nested(self) -> LowBuilder:
        return LowBuilder(self.counter, self.table.new_child(), self.consts)

    def temp(self, ty: object) -> ir.Temp:
        self.counter[0] += 1
        return ir.Temp(self.counter[0], ty)

    def emit(self, s: ir.Stmt) -> None:
        self.stmts.append(s)

    def body(self) -> ir.Body:
        return tuple(self.stmts)

    # ------------------------------------------------------------ values

    def const(self, ty: object, value: object) -> ir.Temp:
        key = ("const", ty, "nan" if isinstance(value, float) and math.isnan(value) else value)
        if key in self.table:
            return self.table[key]
        t = self.temp(ty)
        self.stmts.append(ir.Let(t, "const", (), (("value", value),)))
        self.table[key] = t
        self.consts[t] = value
        return t

    def real(self, v: float) -> ir.Temp:
        return self.const(REAL, float(v))

    def int(self, v: int) -> ir.Temp:
        return self.const(INT, int(v))

    def is_const(self, t: ir.Temp, v: object) -> bool:
        c = self.consts.get(t)
        return c is not None and type(c) is not bool and c == v

    def op(self, ty: object, op: str, args: tuple[ir.Temp, ...], attrs: tuple = ()) -> ir.Temp:
        # real arithmetic folds only with a constant operand: most calls skip fold
        c = self.consts
        if op not in _REAL_ARITH or args[0] in c or args[-1] in c:   # (binary ops)
            folded = self.fold(op, args)
            if folded is not None:
                return folded
        key_args = tuple(sorted(args, key=lambda t: t.id)) if op in COMMUTATIVE and len(args) == 2 else args
        key = (op, key_args, attrs, ty)   # the type too: vconst has no arguments (vec/wvec)
        for m in self.table.maps:
            hit = m.get(key)
            if hit is not None:
                return hit
        t = self.temp(ty)
        self.stmts.append(ir.Let(t, op, tuple(args), tuple(attrs)))
        self.table[key] = t
        if op == "rsqrt":
            self.table[("sqrt_of", t)] = args[0]
        return t

    def _sqrt_arg(self, t: ir.Temp) -> ir.Temp | None:
        """x when t is sqrt(x) in this scope."""
        for m in self.table.maps:
            x = m.get(("sqrt_of", t))
            if x is not None:
                return x
        return None

    def fold(self, op: str, args: tuple[ir.Temp, ...]) -> ir.Temp | None:
        c = self.consts
        match op, args:
            case "rmul", (a, b):
                if self.is_const(a, 0.0) or self.is_const(b, 0.0):
                    return self.const(a.ty, 0.0)
                if self.is_const(a, 1.0):
                    return b
                if self.is_const(b, 1.0):
                    return a
            case "radd", (a, b):
                if self.is_const(a, 0.0):
                    return b
                if self.is_const(b, 0.0):
                    return a
            case "rsub", (a, b) if self.is_const(b, 0.0):
                return a
            case "rdiv", (a, b) if self.is_const(b, 1.0):
                return a
            case "iadd", (a, b) if self.is_const(b, 0) and b not in () and type(c.get(b)) is int:
                return a
            case ("iadd" | "isub" | "imul"), (a, b) if (
                    a in c and b in c and -2**31 <= INT_FOLD[op](c[a], c[b]) < 2**31):
                # a result beyond 32 bits is left to the run-time check (or to 64-bit ints)
                return self.int(INT_FOLD[op](c[a], c[b]))
            case ("ilt" | "ile" | "igt" | "ige" | "ieq" | "ine"), (a, b) if (
                    type(c.get(a)) is int and type(c.get(b)) is int):
                return self.const(BOOL, INT_COMPARE[op](c[a], c[b]))
            case ("ile" | "ige" | "ieq"), (a, b) if a == b and a.ty == INT:
                return self.const(BOOL, True)
            case ("ilt" | "igt" | "ine"), (a, b) if a == b and a.ty == INT:
                return self.const(BOOL, False)
            case ("rmin" | "rmax" | "imin" | "imax"), (a, b) if a == b:
                return a                      # min(x, x) = x, NaN too (no self-comparison in C)
            case ("rlt" | "rgt"), (a, b) if a == b:
                return self.const(BOOL, False)   # x < x is false, NaN too
            case ("req" | "rne" | "rgt" | "rge" | "rle"), (a, b) if (
                    self.is_const(b, 0.0) and (x := self._sqrt_arg(a)) is not None):
                # sqrt(x) compared with 0 is x compared with 0 (IEEE: sqrt(±0) = ±0, the
                # sqrt of a negative or NaN is NaN, unordered, as the negative is not
                # > or >= 0 and not == 0), except sqrt(x) <= 0, which is x == 0: the
                # square root leaves the branch's dependency chain (|∇F| == 0)
                return self.op(BOOL, "req" if op == "rle" else op, (x, b))
            case ("rlt" | "rle"), (a, b) if (
                    self.is_const(a, 0.0) and (x := self._sqrt_arg(b)) is not None):
                return self.op(BOOL, "rlt" if op == "rlt" else "rle", (a, x))   # 0 < sqrt(x), 0 <= sqrt(x)
            case "select", (_, a, b) if a == b:
                return a
            case "int2real", (a,) if a in c:
                return self.real(float(c[a]))
            case "w2r", (a,) if type(c.get(a)) is float:
                return self.real(c[a])
        return None

    # convenience
    def add(self, a, b):
        return self.op(REAL, "radd", (a, b))

    def mul(self, a, b):
        return self.op(REAL, "rmul", (a, b))

    def sub(self, a, b):
        return self.op(REAL, "rsub", (a, b))

    def iadd(self, a, b):
        return self.op(INT, "iadd", (a, b))

    def and_(self, a, b):
        return self.op(BOOL, "and", (a, b))
