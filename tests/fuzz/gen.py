"""A generator of well-typed Diderot programs (Csmith-style, for dcc's differential tests).

A program is built as data first (`Program`: images, named fields, inputs, a strand
with state, methods and outputs), then printed as Diderot text; tests/fuzz/oracle.py
evaluates the same data with numpy.  Every choice goes through a `Chooser`, so the
generator runs from a seeded `random.Random` (campaigns) or from hypothesis draws
(property tests that shrink).

Types, as tuples:  ('t', shape)  a real tensor;  ('f', k, shape, order)  a field of
continuity k whose derivatives up to `order` (≤ 2) the oracle's jets carry;
('int',);  ('bool',).  Expressions are `Node(op, args, ty, attrs)` trees; a field
node's arguments are names of earlier global fields or tensor constants, so fields
are global definitions `field#k(d)[σ] Fn = ...;` (as users write them).

Generated values stay well conditioned by construction: divisors are 1.5 + x·x,
sqrt/log arguments are shifted away from 0, asin/acos/tan/exp arguments clamped;
what is left (ties of comparisons, near-zero normalize, close eigenvalues) the
oracle detects and leaves out of the comparison.
"""

from __future__ import annotations

import random
from dataclasses import dataclass, field

KERNELS = {"tent": (0, 1), "ctmr": (1, 2), "bspln3": (2, 2), "bspln5": (4, 3), "c4hexic": (4, 3)}
# the images' axis sizes per dimension (room for support 3 on both sides)
SIZES = {1: (20, 32), 2: (9, 14), 3: (8, 10)}


class Chooser:
    """Random choices from a seeded random.Random."""

    def __init__(self, seed: int):
        self.r = random.Random(seed)

    def int(self, lo: int, hi: int) -> int:
        return self.r.randint(lo, hi)

    def real(self, lo: float, hi: float) -> float:
        return round(self.r.uniform(lo, hi), 3)

    def pick(self, xs):
        return xs[self.int(0, len(xs) - 1)]

    def chance(self, p: float) -> bool:
        return self.int(0, 999) < p * 1000


class DrawChooser(Chooser):
    """Choices drawn from hypothesis (st.data()), so failing programs shrink."""

    def __init__(self, draw):
        from hypothesis import strategies as st
        self.draw, self.st = draw, st

    def int(self, lo: int, hi: int) -> int:
        return self.draw(self.st.integers(lo, hi))

    def real(self, lo: float, hi: float) -> float:
        return lo + (hi - lo) * self.int(0, 1000) / 1000


@dataclass(frozen=True)
class Node:
    op: str
    args: tuple = ()
    ty: tuple = ("t", ())
    attrs: tuple = ()

    def attr(self, key: str):
        return dict(self.attrs)[key]


def T(*shape: int) -> tuple:
    return ("t", tuple(shape))


INT, BOOL, REAL = ("int",), ("bool",), T()


@dataclass
class Image:
    name: str
    shape: tuple[int, ...]


@dataclass
class FieldDef:
    name: str
    node: Node           # op over names of earlier fields / images


@dataclass
class Stmt:
    kind: str            # assign, if, stabilize, die, continue
    name: str = ""
    op: str = "="
    expr: Node | None = None
    then: list = field(default_factory=list)
    other: list = field(default_factory=list)


@dataclass
class Program:
    dim: int
    sizes: tuple[int, ...]
    directions: list[list[float]]    # row a: world step of index axis a
    origin: list[float]
    images: list[Image]
    fields: list[FieldDef]
    inputs: list[tuple[str, float, float]]   # name, default, value given on the command line
    grid: bool                      # initially [...] (else a collection over positions)
    count: int                      # strands
    wave: list[tuple[float, float, float, float]]  # per axis: centre, amplitude, freq, phase (index space)
    state: list[tuple[str, tuple, Node, bool]]     # name, type, initial value, is output
    initialize: list[Stmt]
    start: list[Stmt]
    update: list[Stmt]
    stabilize: list[Stmt]
    steps: int                      # the update stabilizes at step >= steps
    version2: bool


def shapes_for(d: int) -> list[tuple[int, ...]]:
    return [()] if d == 1 else [(), (d,), (d, d)]


class Generator:
    def __init__(self, c: Chooser, max_exprs: int = 12):
        self.c, self.max_exprs = c, max_exprs

    # ------------------------------------------------------------------ program

    def program(self) -> Program:
        c = self.c
        d = c.pick([1, 2, 2, 3, 3])
        self.d = d
        lo, hi = SIZES[d]
        sizes = tuple(c.int(lo, hi) for _ in range(d))
        dirs = [[0.0] * d for _ in range(d)]
        for a in range(d):
            dirs[a][a] = c.real(0.3, 1.2)
        if d >= 2 and c.chance(0.5):                # a sheared (non-orthogonal) grid
            dirs[0][1] = c.real(-0.1, 0.1)
        origin = [c.real(-3, 3) for _ in range(d)]
        self.images = [Image(f"img{j}", c.pick(shapes_for(d))) for j in range(c.int(1, 3))]
        self.fields: list[FieldDef] = []
        for im in self.images:
            self._conv(im)
        for _ in range(c.int(1, 6)):
            self._derived_field()
        self.inputs = [(f"a{j}", c.real(-1, 1), c.real(-1, 1)) for j in range(c.int(0, 2))]
        self.vars: list[tuple[str, tuple]] = [("pos", self.pos_ty), ("id", INT)]
        self.version2 = c.chance(0.3)
        grid = c.chance(0.6) or d == 1
        steps = c.int(1, 4)
        state: list[tuple[str, tuple, Node, bool]] = [
            ("id", INT, Node("var", ("i",), INT), False),
            ("step", INT, Node("int", (), INT, (("v", 0),)), False)]
        self.vars.append(("step", INT))
        outs = []
        for j in range(c.int(2, self.max_exprs)):
            ty = c.pick([REAL, REAL, INT] + [T(*s) for s in shapes_for(d) if s])
            outs.append((f"o{j}", ty))
            state.append((f"o{j}", ty, self.zero(ty), True))
        state.append(("acc", REAL, Node("real", (), REAL, (("v", 0.0),)), True))
        update = [Stmt("assign", "step", "+=", Node("int", (), INT, (("v", 1),)))]
        self.depth = 3
        for name, ty in outs:
            update.append(Stmt("assign", name, "=", self.expr(ty, self.depth)))
        self.vars += [(n, t) for n, t in outs] + [("acc", REAL)]
        update.append(Stmt("assign", "acc", c.pick(["+=", "-=", "="]), self.expr(REAL, 2)))
        for _ in range(c.int(0, 2)):
            update.append(self._control(grid, steps))
        update.append(Stmt("if", expr=Node("ige", (self._var("step", INT), self._int(steps)), BOOL),
                           then=[Stmt("stabilize")]))
        stab = [Stmt("assign", "acc", "+=", self.expr(REAL, 1))] if c.chance(0.5) else []
        init = [Stmt("assign", "acc", "=", self.expr(REAL, 1))] if self.version2 and c.chance(0.5) else []
        start = [Stmt("assign", "acc", "+=", self.expr(REAL, 1))] if self.version2 and c.chance(0.5) else []
        wave = [(c.real(0.4, 0.6), c.real(0.1, 0.39), c.real(0.3, 2.9), c.real(-3, 3)) for _ in range(d)]
        return Program(d, sizes, dirs, origin, self.images, self.fields, self.inputs, grid,
                       c.int(3, 12), wave, state, init, start, update, stab, steps, self.version2)

    @property
    def pos_ty(self) -> tuple:
        return REAL if self.d == 1 else T(self.d)

    def zero(self, ty: tuple) -> Node:
        return self._int(0) if ty == INT else Node("zeros", (), ty)

    def _control(self, grid: bool, steps: int) -> Stmt:
        """An if/else in update: assignments, maybe continue, stabilize or die."""
        c = self.c
        cond = self.expr(BOOL, 2)
        then = [Stmt("assign", "acc", "+=", self.expr(REAL, 1))]
        other = [Stmt("assign", "acc", "-=", self.expr(REAL, 1))] if c.chance(0.5) else []
        k = c.pick(["none", "continue", "stabilize", "die"])
        if k == "continue":   # guarded so that the final stabilize is reached at the last step
            cond = Node("and", (Node("ilt", (self._var("step", INT), self._int(steps)), BOOL), cond), BOOL)
            then.append(Stmt("continue"))
        elif k == "stabilize":
            then.append(Stmt("stabilize"))
        elif k == "die" and not grid:
            then.append(Stmt("die"))
        return Stmt("if", expr=cond, then=then, other=other)

    # ------------------------------------------------------------------ fields

    def _add_field(self, node: Node) -> str:
        name = f"F{len(self.fields)}"
        self.fields.append(FieldDef(name, node))
        return name

    def _conv(self, im: Image) -> str:
        kern = self.c.pick(sorted(KERNELS))
        k = KERNELS[kern][0]
        return self._add_field(Node("conv", (im.name,), ("f", k, im.shape, min(k, 2)), (("kernel", kern),)))

    def _fields(self, pred) -> list[FieldDef]:
        return [f for f in self.fields if pred(f.node.ty)]

    def _derived_field(self) -> None:
        c, d = self.c, self.d
        for _ in range(20):
            f = c.pick(self.fields)
            _, k, sh, order = f.node.ty
            g = self._fields(lambda t, sh=sh: t[2] == sh)
            g = c.pick(g) if g else f
            op = c.pick(["add", "sub", "neg", "scale", "div", "mul", "lift", "inner", "outer", "cross",
                         "grad", "diff_outer", "divergence", "curl", "norm", "normalize", "trace",
                         "det", "transpose", "fn1"])
            gk, go = min(k, g.node.ty[1]), min(order, g.node.ty[3])
            if op in ("add", "sub"):
                node = Node(op, (f.name, g.name), ("f", gk, sh, go))
            elif op == "neg":
                node = Node(op, (f.name,), f.node.ty)
            elif op in ("scale", "div"):
                node = Node(op, (c.real(0.5, 2.0), f.name), f.node.ty)
            elif op == "lift":
                node = Node("add", (f.name, self._const(T(*sh))), f.node.ty)
            elif op == "mul":
                s = self._fields(lambda t: t[2] == ())
                if not s:
                    continue
                s = c.pick(s)
                node = Node("scale", (s.name, f.name), ("f", min(k, s.node.ty[1]), sh, min(order, s.node.ty[3])))
            elif op == "inner" and sh:
                h = self._fields(lambda t, sh=sh: t[2] and t[2][0] == sh[-1] and len(t[2]) + len(sh) <= 3)
                if not h:
                    continue
                h = c.pick(h)
                node = Node(op, (f.name, h.name), ("f", min(k, h.node.ty[1]), sh[:-1] + h.node.ty[2][1:],
                                                   min(order, h.node.ty[3])))
            elif op == "outer" and len(sh) == 1:
                node = Node(op, (f.name, g.name), ("f", gk, sh + sh, go))
            elif op == "cross" and len(sh) == 1:
                node = Node(op, (f.name, g.name), ("f", gk, () if d == 2 else sh, go))
            elif op in ("grad", "diff_outer") and order >= 1 and len(sh) <= 1 and (op == "diff_outer" or not sh):
                node = Node(op, (f.name,), ("f", k - 1, sh + (d,) if d > 1 else sh, order - 1))
            elif op == "divergence" and order >= 1 and sh and sh[-1] == d:
                node = Node(op, (f.name,), ("f", k - 1, sh[:-1], order - 1))
            elif op == "curl" and order >= 1 and sh == (d,):
                node = Node(op, (f.name,), ("f", k - 1, sh if d == 3 else (), order - 1))
            elif op == "norm":
                node = Node(op, (f.name,), ("f", k, (), order))
            elif op == "normalize" and len(sh) == 1:
                node = Node(op, (f.name,), f.node.ty)
            elif op in ("trace", "det") and len(sh) == 2:
                node = Node(op, (f.name,), ("f", k, (), order))
            elif op == "transpose" and len(sh) == 2:
                node = Node(op, (f.name,), f.node.ty)
            elif op == "fn1" and sh == ():
                fn = c.pick(["sqrt", "exp", "sin", "cos", "atan"])
                arg = f.name
                if fn == "sqrt":   # sqrt(F*F + 0.5): smooth, never negative
                    arg = self._add_field(Node("add", (self._add_field(Node("scale", (f.name, f.name),
                                                                             f.node.ty)),
                                                       Node("real", (), REAL, (("v", 0.5),))), f.node.ty))
                node = Node(op, (arg,), f.node.ty, (("fn", fn),))
            else:
                continue
            self._add_field(node)
            return

    # ------------------------------------------------------------------ expressions

    def _const(self, ty: tuple) -> Node:
        if ty == INT:
            return self._int(self.c.int(-5, 9))
        if ty[1] == ():
            return Node("real", (), REAL, (("v", self.c.real(-2, 2)),))
        return Node("cons", tuple(self._const(T(*ty[1][1:])) for _ in range(ty[1][0])), ty)

    def _int(self, v: int) -> Node:
        return Node("int", (), INT, (("v", v),))

    def _var(self, name: str, ty: tuple) -> Node:
        return Node("var", (name,), ty)

    def _real(self, v: float) -> Node:
        return Node("real", (), REAL, (("v", v),))

    def _safe_div(self, x: Node) -> Node:
        """1.5 + x·x: a divisor ≥ 1.5."""
        return Node("add", (self._real(1.5), Node("mul", (x, x), REAL)), REAL)

    def leaf(self, ty: tuple) -> Node:
        c = self.c
        opts = [v for v, t in self.vars if t == ty]
        probes = [f for f in self.fields if ty[0] == "t" and f.node.ty[2] == ty[1]]
        r = c.int(0, 9)
        if probes and r < 5:
            return Node("probe", (c.pick(probes).name, self._var("pos", self.pos_ty)), ty)
        if ty == REAL and self.inputs and r < 6:
            return self._var(c.pick(self.inputs)[0], REAL)
        if opts and r < 8:
            return self._var(c.pick(opts), ty)
        if ty == BOOL:
            return Node("bool", (), BOOL, (("v", c.chance(0.5)),))
        if ty[0] == "t" and len(ty[1]) == 2 and c.chance(0.3):
            return Node("identity", (), ty)
        return self._const(ty)

    def expr(self, ty: tuple, depth: int) -> Node:
        if depth <= 0 or self.c.chance(0.2):
            return self.leaf(ty)
        if ty == INT:
            return self._int_expr(depth)
        if ty == BOOL:
            return self._bool_expr(depth)
        shape = ty[1]
        for _ in range(10):
            n = self._tensor_expr(shape, depth)
            if n is not None:
                return n
        return self.leaf(ty)

    def _sym(self, d: int, depth: int) -> Node:
        """A symmetric d×d matrix."""
        m = self.expr(T(d, d), depth - 1)
        if self.c.chance(0.5):
            return Node("add", (m, Node("transpose", (m,), T(d, d))), T(d, d))
        return Node("inner", (m, Node("transpose", (m,), T(d, d))), T(d, d))

    def _tensor_expr(self, shape: tuple, depth: int) -> Node | None:
        c, d, e = self.c, self.d, lambda ty: self.expr(ty, depth - 1)
        ty = T(*shape)
        dd = d if d > 1 else 2
        op = c.pick(["add", "sub", "neg", "scale", "div", "cond", "lerp", "clamp", "probe_at", "probe_far", "inner",
                     "outer", "cross", "index", "cons"] + (["fn1", "fn2", "pow", "norm", "trace", "det",
                                                              "evals", "colon", "int2real", "modulate"]
                                                             if not shape else
                                                             ["normalize", "modulate", "transpose", "inv",
                                                              "evecs", "mslice"]))
        if op in ("add", "sub"):
            return Node(op, (e(ty), e(ty)), ty)
        if op == "neg":
            return Node(op, (e(ty),), ty)
        if op == "scale":
            return Node("mul" if not shape else "scale", (e(REAL), e(ty)), ty)
        if op == "div":
            return Node("div", (e(ty), self._safe_div(e(REAL))), ty)
        if op == "cond":
            return Node("cond", (self.expr(BOOL, depth - 1), e(ty), e(ty)), ty)
        if op == "lerp":
            if c.chance(0.5):
                return Node("lerp3", (e(ty), e(ty), e(REAL)), ty)
            x0 = c.real(-2, 0)
            return Node("lerp5", (e(ty), e(ty), self._real(x0), e(REAL), self._real(x0 + c.real(0.5, 2))), ty)
        if op == "clamp":
            lo = c.real(-1.5, 0)
            return Node("clamp", (self._real(lo), self._real(lo + c.real(0.2, 2)), e(ty)), ty)
        if op == "probe_at":   # a probe at a position near pos
            fs = [f for f in self.fields if f.node.ty[2] == shape]
            if not fs:
                return None
            p = Node("add", (self._var("pos", self.pos_ty), Node("scale", (self._real(0.02), Node(
                "clamp", (self._real(-1), self._real(1), e(self.pos_ty)), self.pos_ty)), self.pos_ty)),
                self.pos_ty)
            return Node("probe", (c.pick(fs).name, p), ty)
        if op == "probe_far":   # a probe that may leave the image (NaN), maybe guarded by inside
            fs = [f for f in self.fields if f.node.ty[2] == shape]
            if not fs:
                return None
            f = c.pick(fs).name
            off = self._real(c.real(-2.5, 2.5)) if d == 1 else Node(
                "cons", tuple(self._real(c.real(-2.5, 2.5)) for _ in range(d)), self.pos_ty)
            p = Node("add", (self._var("pos", self.pos_ty), off), self.pos_ty)
            probe = Node("probe", (f, p), ty)
            if c.chance(0.5):
                return probe
            return Node("cond", (Node("inside", (p, f), BOOL), probe, e(ty)), ty)
        if op == "inner" and len(shape) <= 1:
            if shape == ():
                v = T(dd)
                return Node("inner", (e(v), e(v)), REAL)
            return Node("inner", (e(T(shape[0], shape[0])), e(ty)), ty)
        if op == "inner" and len(shape) == 2:
            return Node("inner", (e(ty), e(ty)), ty)
        if op == "outer" and len(shape) == 2:
            return Node("outer", (e(T(shape[0])), e(T(shape[1]))), ty)
        if op == "cross" and shape in ((), (3,)):
            v = T(3) if shape else T(2)
            return Node("cross", (e(v), e(v)), ty)
        if op == "index" and len(shape) <= 1:
            n = shape[0] if shape else dd
            big = T(n, n) if shape else T(n)
            if shape:
                return Node("index", (e(big),), ty, (("idx", (c.int(0, n - 1), None)),))
            return Node("index", (e(big),), ty, (("idx", (c.int(0, n - 1),)),))
        if op == "mslice" and len(shape) == 1:
            n = shape[0]
            return Node("index", (e(T(n, n)),), ty, (("idx", (None, c.int(0, n - 1))),))
        if op == "cons" and shape:
            return Node("cons", tuple(e(T(*shape[1:])) for _ in range(shape[0])), ty)
        if op == "fn1":
            fn = c.pick(["sqrt", "sin", "cos", "atan", "exp", "log", "asin", "acos", "tan", "erf", "erfc",
                         "floor", "ceil", "round", "trunc", "sgn", "log2", "log10"])
            x = e(REAL)
            if fn in ("sqrt", "log", "log2", "log10"):
                x = Node("add", (self._real(0.25), Node("norm", (x,), REAL)), REAL)
            elif fn in ("asin", "acos"):
                x = Node("clamp", (self._real(-0.9), self._real(0.9), x), REAL)
            elif fn in ("tan", "exp"):
                x = Node("clamp", (self._real(-1.2), self._real(1.2), x), REAL)
            if fn == "sgn":
                return None   # not in the basis
            return Node("fn1", (x,), REAL, (("fn", fn),))
        if op == "fn2":
            fn = c.pick(["min", "max", "atan2", "fmod", "pow"])
            if fn == "atan2":
                return Node("fn2", (e(REAL), Node("add", (self._real(1.0), Node("norm", (e(REAL),), REAL)),
                                                   REAL)), REAL, (("fn", fn),))
            if fn == "fmod":
                return Node("fn2", (e(REAL), Node("add", (self._real(0.7), Node("norm", (e(REAL),), REAL)),
                                                   REAL)), REAL, (("fn", fn),))
            if fn == "pow":
                return Node("pow", (Node("add", (self._real(0.5), Node("norm", (e(REAL),), REAL)), REAL),
                                    Node("clamp", (self._real(-2), self._real(2), e(REAL)), REAL)), REAL)
            return Node("fn2", (e(REAL), e(REAL)), REAL, (("fn", fn),))
        if op == "pow":
            return Node("pow_int", (e(REAL),), REAL, (("n", c.int(2, 3)),))
        if op == "norm":
            return Node("norm", (e(c.pick([REAL, T(dd), T(dd, dd)])),), REAL)
        if op == "trace":
            return Node("trace", (e(T(dd, dd)),), REAL)
        if op == "det":
            return Node("det", (e(T(dd, dd)),), REAL)
        if op == "colon":
            return Node("colon", (e(T(dd, dd)), e(T(dd, dd))), REAL)
        if op == "evals":
            return Node("evals", (self._sym(dd, depth),), REAL, (("j", c.int(0, dd - 1)),))
        if op == "int2real":
            return Node("int2real", (self.expr(INT, depth - 1),), REAL)
        if op == "modulate" and len(shape) <= 1:
            v = ty if shape else T(dd)
            m = Node("modulate", (e(v), e(v)), v)
            return m if shape else Node("index", (m,), REAL, (("idx", (0,)),))
        if op == "normalize" and len(shape) == 1:
            return Node("normalize", (e(ty),), ty)
        if op == "transpose" and len(shape) == 2:
            return Node("transpose", (e(ty),), ty)
        if op == "inv" and len(shape) == 2:
            return Node("inv", (e(ty),), ty)
        if op == "evecs" and len(shape) == 2:
            return Node("evecs_outer", (self._sym(shape[0], depth),), ty, (("j", c.int(0, shape[0] - 1)),))
        return None

    def _int_expr(self, depth: int) -> Node:
        c, e = self.c, lambda: self.expr(INT, depth - 1)
        op = c.pick(["iadd", "isub", "imul", "idiv", "imod", "ineg", "iabs", "imin", "imax", "cond"])
        if op in ("idiv", "imod"):
            return Node(op, (e(), self._int(c.pick([-3, -2, 2, 3, 5, 7]))), INT)
        if op in ("ineg", "iabs"):
            return Node(op, (e(),), INT)
        if op == "cond":
            return Node("cond", (self.expr(BOOL, depth - 1), e(), e()), INT)
        return Node(op, (e(), e()), INT)

    def _bool_expr(self, depth: int) -> Node:
        c = self.c
        op = c.pick(["rlt", "rle", "rgt", "rge", "ilt", "ige", "ieq", "ine", "and", "or", "not", "inside"])
        if op[0] == "r":
            return Node(op, (self.expr(REAL, depth - 1), self.expr(REAL, depth - 1)), BOOL)
        if op[0] == "i" and op != "inside":
            return Node(op, (self.expr(INT, depth - 1), self.expr(INT, depth - 1)), BOOL)
        if op in ("and", "or"):
            return Node(op, (self.expr(BOOL, depth - 1), self.expr(BOOL, depth - 1)), BOOL)
        if op == "not":
            return Node(op, (self.expr(BOOL, depth - 1),), BOOL)
        return Node("inside", (self._var("pos", self.pos_ty), c.pick(self.fields).name), BOOL)


def generate(seed: int, max_exprs: int = 12) -> Program:
    return Generator(Chooser(seed), max_exprs).program()


def programs(max_exprs: int = 12):
    """A hypothesis strategy of generated programs (they shrink towards small choices)."""
    from hypothesis import strategies as st

    @st.composite
    def build(draw):
        return Generator(DrawChooser(draw), max_exprs).program()
    return build()
