"""Random field expressions over the paper's field operators, compiled by dcc and
checked against an independent numpy evaluation (a hypothesis property test).

Each example draws a kernel for each of five data fields and one to three field
expressions, wraps them in a small program that probes every expression E (and
∇E / ∇⊗E when its continuity allows) at the positions of an `input vec3{} xs`
sequence, compiles it with --double --check-ir, runs it and compares.

Grammar (types are dimension-3 fields of shape s = [], v = [3], m = [3,3]; `p` is a
scalar expected to stay positive; `c`, `cv`, `cm` are real, vec3 and tensor[3,3]
constants; depth <= 3, one production per level):

    s ::= F | G | s+s | s-s | -s | s*s | c*s | s/p | s/c | s+c | c-s | s^2 | s^3
        | v•v | cv•v | v•cv | m:m | trace(m) | det(m) | |v| | |m| | ∇•v | p
    p ::= F | p+p | p*p | p/p | sqrt(p) | p^2 | p^-1 | |v| | |m| | s*s+c | p+c   (c > 0)
    v ::= U | W | v+v | v-v | -v | s*v | v*s | c*v | v/p | v/c | v+cv | cv-v
        | m•v | v•m | cm•v | m•cv | cv•m | v•cm | v×v | cv×v | v×cv | normalize(v)
        | ∇s | ∇⊗s | ∇×v | ∇•m
    m ::= M | m+m | m-m | -m | s*m | m*s | c*m | m/p | m/c | m+cm | cm-m | identity[3]-m
        | s*identity[3] | m•m | cm•m | m•cm | v⊗v | cv⊗v | v⊗cv | transpose(m) | ∇⊗v

(every `x` is a subexpression one level deeper, `∇...` only where the operand's
continuity allows; a subexpression is bound to a global field of its own, e.g.
`field#2(3)[3] T0 = ...;`, one time in four, equal ones sharing one binding.)

F = K_F ⊛ simg (values in [1, 2]), G = K_G ⊛ gimg (changes sign), U, W = K ⊛ uimg,
wimg (|U|, |W| >= 0.5), M = K_M ⊛ mimg (identity plus a perturbation); each K is
drawn from bspln3 (C2), bspln5 (C4) and c4hexic (C4), so one expression mixes
continuities (the result has the least, minus one per derivative).  The
generator tracks how many derivatives each subexpression must survive: a leaf
is used only if its kernel allows that many (else it is lifted from a leaf
that does, e.g. s -> s*cv for a vector), and a derivative operator is drawn
only while some kernel still allows one more.  Probe points (1 to 5 per example)
are random in [-0.4, 0.4]^3, sample positions (where the kernels' pieces meet)
or points within 1e-3 to 0.5 voxels of a face of the support-3 domain.

Oracle: a small numpy interpreter of the same AST over truncated multivariate
Taylor polynomials ("jets") in the displacement δ around each probe point.
Leaves come from tests/oracles/probe_np.py (the convolution sums, written
independently of dcc): the coefficient of δ^α is ∂^α F(x) / α!, from the world
derivatives up to the order the expression needs.  Every operator acts on jets
exactly: linear ones coefficient-wise, bilinear ones by the Cauchy product of the
polynomials (the product rule to all orders), sqrt and 1/x by their binomial
series around the value (the chain rule to all orders); ∇⊗ differentiates the
polynomial in δ (lowering its valid degree by one, as ∇ lowers continuity).  So
the oracle is exact up to float64 rounding, and no finite differences are
needed.  The value of E is the δ^0 coefficient and ∇⊗E the δ^1 coefficients.

Soundness of the domain: the data keep F >= 1 and |U|, |W| >= 0.5, positive
scalars come from `p`, and every point where an argument of sqrt is below
GUARD, a divisor below GUARD in magnitude or a norm below sqrt(GUARD) (all
recorded by the oracle) is dropped before the program runs; an example left
with no point is rejected (hypothesis.assume; rare).

Tolerance: both sides compute the same exact function in float64 in different
orders (kernel pieces, sums, the chain rule), so they differ by rounding only.
Each output must match to RTOL = 1e-9 of a scale (`node_scale`, >= 1): the
largest coefficient, of the orders the output involves, of any subexpression at
any kept point, so cancellation inside the expression is covered.  The rounding
is dominated by the leaves' high derivatives: an order-m derivative is a sum of
(2s)^3 = 216 terms V·h^(m) times |M|^m ≈ 11^m (spacing 0.09-0.11), which cancel
by about (spacing · frequency)^m, and the guards bound the amplification by 1/x
and sqrt(x).  Measured over ~1900 random examples (depth <= 5, up to 4th
derivatives): max error / scale = 2.7e-11 compiled and 7e-12 for the EINs
(4th derivatives of c4hexic reach 1.4e-11).  RTOL leaves >= 35x headroom over
that, while single-precision leaks (a constant or kernel coefficient rounded to
float: ~6e-8 relative) and wrong operators or derivative rules fail: mutations
of the oracle (ε_ijk negated, v•m transposed, every derivative scaled by
1 + 1e-7) were each caught within the examples run here.

Besides the hypothesis test, every production is applied once to leaves, and
the paper's composite fields (Q-criterion, Sujudi-Haimes, PVO, Hessian mode,
curvature N, P, G) are probed with their derivatives, in five fixed programs.
Both tests also evaluate the program's HighIR EINs with dcc's own numpy EIN
evaluator (dcc/ein/numpy_eval.py) at the first points: see `ein_outputs`.
"""

from __future__ import annotations

import itertools
import math
import tempfile
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from dcc.data import points as dpoints
from dcc.data import synth
from tests.e2e.conftest import Compiled, dcc
from tests.oracles.probe_np import load_nrrd_world, probe_derivs

RTOL = 1e-9
GUARD = 0.05
KERNELS = {"bspln3": 2, "bspln5": 4, "c4hexic": 4}
S, V, M = (), (3,), (3, 3)
TYPE_NAME = {S: "real", V: "vec3", M: "tensor[3,3]"}

# leaf field -> (input image, voxel shape)
LEAVES = {"F": ("simg", S), "G": ("gimg", S), "U": ("uimg", V), "W": ("wimg", V), "M": ("mimg", M)}

# ------------------------------------------------------------------------ data

GRID = (24, 24, 24)
SPACING = (0.09, 0.1, 0.11)
COORD = 0.4   # points in [-COORD, COORD]^3: >= 2 voxels inside every support-3 neighbourhood


def data_f(p):
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    return (1.5 + 0.3 * np.sin(2.1 * x + 0.4) * np.cos(1.7 * y - 0.8 * z) + 0.2 * x * y - 0.15 * z
            + 0.2 * np.exp(-((x - 0.2) ** 2 + (y + 0.1) ** 2 + z ** 2) / 0.18))


def data_g(p):
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    return 0.6 * np.sin(1.9 * x - 0.5) + 0.4 * np.cos(1.3 * y + 1.1 * z) - 0.3 * x * z


def data_u(p):
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    return np.stack([0.3 * np.sin(1.3 * z + 0.2) + 0.1 * x + 0.2,
                     0.25 * np.cos(1.1 * x - 0.7 * z) - 0.3 * y,
                     1.2 + 0.3 * np.sin(1.2 * x + 0.9 * y) - 0.2 * z], axis=-1)


def data_w(p):
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    return np.stack([0.8 + 0.3 * np.sin(1.7 * y - 0.4 * z),
                     0.4 * np.cos(1.4 * x + 0.6 * y) + 0.2 * z,
                     -0.3 + 0.2 * x + 0.25 * np.sin(2.0 * z + 1.0)], axis=-1)


def data_m(p):
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    out = np.empty(p.shape[:-1] + (3, 3))
    for i, j in itertools.product(range(3), repeat=2):
        out[..., i, j] = float(i == j) + 0.3 * np.sin((i + 1) * x - (j + 0.5) * y + 0.3 * (i - j) * z + i * j)
    return out


DATA_FUNCS = {"simg": data_f, "gimg": data_g, "uimg": data_u, "wimg": data_w, "mimg": data_m}


@pytest.fixture(scope="module")
def volumes(tmp_path_factory):
    """The five images (float32 NRRDs on an oblique anisotropic grid) and their oracle views."""
    d = tmp_path_factory.mktemp("field_props")
    out = {}
    for name, fn in DATA_FUNCS.items():
        path = d / f"{name}.nrrd"
        synth.write_nrrd(synth.sample(fn, GRID, SPACING, synth.OBLIQUE_ROTATION), path)
        out[name] = (path, load_nrrd_world(path))
    return out


# ------------------------------------------------------------------ expressions


@dataclass(frozen=True)
class Ex:
    op: str
    shape: tuple[int, ...]
    args: tuple = ()
    val: object = None     # leaf name, constant value, exponent


def const(value) -> Ex:
    a = np.asarray(value, dtype=np.float64)
    return Ex("const", a.shape, val=tuple(a.reshape(-1)))


IDENTITY = Ex("identity", M)


def _lit(x: float) -> str:
    s = repr(float(x))
    return f"({s})" if x < 0 else s


def show(e: Ex, name_of=None) -> str:
    """Diderot text, fully parenthesised; name_of(e) gives the global field bound to a
    `named` node (default: inline it)."""
    if e.op == "named":
        return name_of(e) if name_of else show(e.args[0])
    a = [show(x, name_of) for x in e.args]
    op = e.op
    if op == "leaf":
        return e.val
    if op == "const":
        v = np.array(e.val).reshape(e.shape)
        if e.shape == S:
            return _lit(float(v))
        if e.shape == V:
            return "[" + ", ".join(map(_lit, v)) + "]"
        return "[" + ", ".join("[" + ", ".join(map(_lit, row)) + "]" for row in v) + "]"
    if op == "identity":
        return "identity[3]"
    binop = {"add": "+", "sub": "-", "mul": "*", "scale": "*", "rscale": "*", "div": "/", "inner": "•",
             "outer": "⊗", "colon": ":", "cross": "×"}
    if op in binop:
        return f"({a[0]} {binop[op]} {a[1]})"
    if op == "neg":
        return f"(-{a[0]})"
    if op == "norm":
        return f"|{a[0]}|"
    if op in ("normalize", "trace", "det", "transpose", "sqrt"):
        return f"{op}({a[0]})"
    if op == "pow":
        return f"({a[0]}^{e.val})"
    prefix = {"grad": "∇", "dout": "∇⊗", "divg": "∇•", "curl": "∇×"}
    if op in prefix:
        return f"({prefix[op]}({a[0]}))"   # ∇trace(M) would parse as (∇trace)(M)
    raise ValueError(op)


def continuity(e: Ex, kern: dict[str, str]) -> int | None:
    """The continuity the type checker gives e (None: a constant)."""
    if e.op == "leaf":
        return KERNELS[kern[e.val]]
    ks = [k for k in (continuity(x, kern) for x in e.args) if k is not None]
    k = min(ks) if ks else None
    if e.op in ("grad", "dout", "divg", "curl") and k is not None:
        k -= 1
    return k


def leaves_of(e: Ex) -> set[str]:
    out = {e.val} if e.op == "leaf" else set()
    for x in e.args:
        out |= leaves_of(x)
    return out


SCAL = st.sampled_from([0.5, 2.0, -1.5, 0.75, -0.25, 3.0])
POSC = st.sampled_from([0.5, 1.0, 2.5])
COMP = st.sampled_from([1.0, -0.5, 0.25, 2.0, -1.25, 0.0])


@st.composite
def const_of(draw, shape):
    if shape == S:
        return const(draw(SCAL))
    return const(np.array(draw(st.lists(COMP, min_size=math.prod(shape), max_size=math.prod(shape))))
                 .reshape(shape))


class Gen:
    """Typed random expressions; `need` = derivatives the subexpression must survive."""

    def __init__(self, draw, kern: dict[str, str]):
        self.draw, self.kern = draw, kern
        self.maxk = max(KERNELS[k] for k in kern.values())

    def ok_leaves(self, shape, need):
        return [n for n, (_, sh) in LEAVES.items() if sh == shape and KERNELS[self.kern[n]] >= need]

    def leaf(self, shape, need) -> Ex:
        names = self.ok_leaves(shape, need)
        if names:
            return Ex("leaf", shape, val=self.draw(st.sampled_from(names)))
        # lift a leaf of another shape whose kernel allows `need` derivatives
        other = [n for n, (_, sh) in LEAVES.items() if KERNELS[self.kern[n]] >= need]
        src = self.draw(st.sampled_from(other))
        x = Ex("leaf", LEAVES[src][1], val=src)
        if shape == S:
            return Ex("trace", S, (x,)) if x.shape == M else Ex("inner", S, (x, self.draw(const_of(V))))
        if shape == V:
            return (Ex("scale", V, (x, self.draw(const_of(V)))) if x.shape == S
                    else Ex("inner", V, (x, self.draw(const_of(V)))))
        return (Ex("scale", M, (x, IDENTITY)) if x.shape == S
                else Ex("outer", M, (x, self.draw(const_of(V)))))

    def pos(self, depth, need) -> Ex:
        if depth <= 0:
            if "F" in self.ok_leaves(S, need):
                return Ex("leaf", S, val="F")
            s = self.leaf(S, need)
            return Ex("add", S, (Ex("mul", S, (s, s)), const(0.5)))
        prods = ["F", "add", "mul", "div", "sqrt", "pow", "norm", "sqplus", "plusc"]
        p = self.draw(st.sampled_from(prods))
        sub = lambda: self.pos(depth - 1, need)
        if p == "F":
            return self.pos(0, need)
        if p in ("add", "mul", "div"):
            return Ex(p, S, (sub(), sub()))
        if p == "sqrt":
            return Ex("sqrt", S, (sub(),))
        if p == "pow":
            return Ex("pow", S, (sub(),), val=self.draw(st.sampled_from([2, -1])))
        if p == "norm":
            return Ex("norm", S, (self.expr(self.draw(st.sampled_from([V, M])), depth - 1, need),))
        if p == "sqplus":
            s = self.expr(S, depth - 1, need)
            return Ex("add", S, (Ex("mul", S, (s, s)), const(self.draw(POSC))))
        return Ex("add", S, (sub(), const(self.draw(POSC))))

    def expr(self, shape, depth, need) -> Ex:
        e = self._expr(shape, depth, need)
        if e.op != "leaf" and self.draw(st.integers(0, 3)) == 3:
            return Ex("named", e.shape, (e,))     # bound to a global field of its own
        return e

    def _expr(self, shape, depth, need) -> Ex:
        if depth <= 0:
            return self.leaf(shape, need)
        can_diff = need + 1 <= self.maxk
        sub = lambda sh, n=need: self.expr(sh, depth - 1, n)
        common = ["leaf", "add", "sub", "neg", "scale", "div", "mixc", "tmix", "divc"]
        if shape == S:
            prods = common + ["mul", "pow", "inner", "colon", "trace", "det", "norm", "pos"]
            prods += ["divg"] if can_diff else []
        elif shape == V:
            prods = common + ["rscale", "mv", "vm", "cross", "normalize"]
            prods += ["grad", "dout", "curl", "divg"] if can_diff else []
        else:
            prods = common + ["rscale", "mm", "outer", "transpose", "idmix"]
            prods += ["dout"] if can_diff else []
        p = self.draw(st.sampled_from(prods))
        if p == "leaf":
            return self.leaf(shape, need)
        if p in ("add", "sub"):
            return Ex(p, shape, (sub(shape), sub(shape)))
        if p == "neg":
            return Ex("neg", shape, (sub(shape),))
        if p == "scale":
            c = self.draw(st.booleans())
            return Ex("scale" if shape else "mul", shape, (const(self.draw(SCAL)) if c else sub(S), sub(shape)))
        if p == "rscale":
            return Ex("rscale", shape, (sub(shape), sub(S)))
        if p == "div":
            return Ex("div", shape, (sub(shape), self.pos(depth - 1, need)))
        if p == "divc":
            return Ex("div", shape, (sub(shape), const(self.draw(POSC))))
        if p == "tmix":     # a tensor constant (lifted to a constant field) times a field
            forms = {S: [("inner", V, V)], V: [("inner", M, V), ("inner", V, M), ("cross", V, V)],
                     M: [("inner", M, M), ("outer", V, V)]}[shape]
            op, sa, sb = self.draw(st.sampled_from(forms))
            if self.draw(st.booleans()):
                return Ex(op, shape, (self.draw(const_of(sa)), sub(sb)))
            return Ex(op, shape, (sub(sa), self.draw(const_of(sb))))
        if p == "mixc":
            c = self.draw(const_of(shape))
            return Ex("add", shape, (sub(shape), c)) if self.draw(st.booleans()) else Ex("sub", shape, (c, sub(shape)))
        if p == "mul":
            return Ex("mul", S, (sub(S), sub(S)))
        if p == "pow":
            return Ex("pow", S, (sub(S),), val=self.draw(st.sampled_from([2, 3])))
        if p == "inner":
            return Ex("inner", S, (sub(V), sub(V)))
        if p == "colon":
            return Ex("colon", S, (sub(M), sub(M)))
        if p in ("trace", "det"):
            return Ex(p, S, (sub(M),))
        if p == "norm":
            return Ex("norm", S, (sub(self.draw(st.sampled_from([V, M]))),))
        if p == "pos":
            return self.pos(depth - 1, need)
        if p == "mv":
            return Ex("inner", V, (sub(M), sub(V)))
        if p == "vm":
            return Ex("inner", V, (sub(V), sub(M)))
        if p == "cross":
            return Ex("cross", V, (sub(V), sub(V)))
        if p == "normalize":
            return Ex("normalize", V, (sub(V),))
        if p == "mm":
            return Ex("inner", M, (sub(M), sub(M)))
        if p == "outer":
            return Ex("outer", M, (sub(V), sub(V)))
        if p == "transpose":
            return Ex("transpose", M, (sub(M),))
        if p == "idmix":
            if self.draw(st.booleans()):
                return Ex("sub", M, (IDENTITY, sub(M)))
            return Ex("scale", M, (sub(S), IDENTITY))
        # derivatives
        if p == "grad":
            return Ex("grad", V, (sub(S, need + 1),))
        if p == "dout":
            return Ex("dout", shape, (sub(shape[:-1], need + 1),))
        if p == "curl":
            return Ex("curl", V, (sub(V, need + 1),))
        if p == "divg":
            return Ex("divg", shape, (sub(shape + (3,), need + 1),))
        raise AssertionError(p)


@dataclass
class Case:
    kern: dict[str, str]
    exprs: list[tuple[Ex, bool]]       # (expression, probe its derivative too)
    xs: np.ndarray

    def fields(self) -> set[str]:
        out: set[str] = set()
        for e, _ in self.exprs:
            out |= leaves_of(e)
        return out

    def source(self) -> str:
        used = sorted(self.fields())
        lines = [f'input image(3)[{",".join(map(str, LEAVES[n][1]))}] {LEAVES[n][0]};' for n in used]
        lines.append('input vec3{} xs ("probe positions");')
        lines += [f"field#{KERNELS[self.kern[n]]}(3)[{','.join(map(str, LEAVES[n][1]))}] {n} = "
                  f"{self.kern[n]} ⊛ {LEAVES[n][0]};" for n in used]
        names: dict[Ex, str] = {}     # equal subexpressions share one global field

        def decl(name: str | None, e: Ex) -> str:
            body = show(e, name_of)    # declares the subfields first
            name = name or f"T{len(names)}"
            return f"field#{continuity(e, self.kern)}(3)[{','.join(map(str, e.shape))}] {name} = {body};"

        def name_of(e: Ex) -> str:
            if e not in names:
                text = decl(None, e.args[0])
                names[e] = text.split()[1]
                lines.append(text)
            return names[e]

        outs = ["  output vec3 pos = x0;"]
        for i, (e, deriv) in enumerate(self.exprs):
            lines.append(decl(f"E{i}", e))
            outs.append(f"  output {TYPE_NAME[e.shape]} v{i} = E{i}(x0);")
            if deriv:
                dshape = e.shape + (3,)
                ty = TYPE_NAME.get(dshape, f"tensor[{','.join(map(str, dshape))}]")
                outs.append(f"  output {ty} d{i} = {'∇' if e.shape == S else '∇⊗'}E{i}(x0);")
        body = "\n".join(outs)
        return ("\n".join(lines) + "\nstrand probe(vec3 x0) {\n" + body
                + "\n  update { stabilize; }\n}\ninitially { probe(xs{i}) | i in 0 .. length(xs)-1 };\n")


COORDS = st.floats(-COORD, COORD, allow_nan=False, allow_infinity=False)
_DIRS, _ORIGIN = synth.centered_orientation(GRID, SPACING, synth.OBLIQUE_ROTATION)


def _world(idx) -> tuple[float, float, float]:
    return tuple(np.asarray(idx, dtype=np.float64) @ _DIRS + _ORIGIN)


def _edge(axis: int, high: bool, off: float, a: float, b: float) -> tuple[float, float, float]:
    """A point `off` voxels inside the domain of support-3 kernels ((s-1) < x_idx < size-s)
    along one index axis, central along the others."""
    idx = [a, b]
    idx.insert(axis, GRID[axis] - 3 - off if high else 2 + off)
    return _world(idx)


# sample positions (every kernel's pieces meet there), and points near the domain's faces
KNOTS = st.tuples(*[st.integers(9, 14)] * 3).map(_world)
EDGES = st.builds(_edge, st.integers(0, 2), st.booleans(), st.floats(1e-3, 0.5), st.floats(8, 15), st.floats(8, 15))
POINTS = st.lists(st.one_of(st.tuples(COORDS, COORDS, COORDS), KNOTS, EDGES), min_size=1, max_size=5)


@st.composite
def cases(draw) -> Case:
    kern = {n: draw(st.sampled_from(list(KERNELS))) for n in LEAVES}
    gen = Gen(draw, kern)
    exprs = []
    for _ in range(draw(st.integers(1, 3))):
        shape = draw(st.sampled_from([S, V, M]))
        deriv = draw(st.booleans())
        e = gen.expr(shape, draw(st.integers(1, 3)), int(deriv))
        exprs.append((e, deriv))
    xs = np.array(draw(POINTS), dtype=np.float64)
    return Case(kern, exprs, xs)


# ----------------------------------------------------------------------- oracle


@cache
def monomials(K: int) -> tuple[list[tuple[int, int, int]], dict, tuple[np.ndarray, ...]]:
    """Exponents of degree <= K (by degree), their index, and the Cauchy-product table."""
    monos = sorted((a for a in itertools.product(range(K + 1), repeat=3) if sum(a) <= K),
                   key=lambda a: (sum(a), [-x for x in a]))
    index = {a: i for i, a in enumerate(monos)}
    I, J, P = [], [], []
    for i, a in enumerate(monos):
        for j, b in enumerate(monos):
            c = (a[0] + b[0], a[1] + b[1], a[2] + b[2])
            if c in index:
                I.append(i), J.append(j), P.append(index[c])
    return monos, index, (np.array(I), np.array(J), np.array(P))


class Jet:
    """Σ_α c[α] δ^α per point: c has shape (monomials, N, *shape); valid to degree `deg`."""

    def __init__(self, ctx: Oracle, c: np.ndarray, deg: int):
        self.ctx, self.c, self.deg = ctx, c, deg
        self.c[ctx.degrees > deg] = 0.0

    @property
    def shape(self):
        return self.c.shape[2:]

    def lin(self, f) -> Jet:
        P, N = self.c.shape[:2]
        r = f(self.c.reshape(P * N, *self.shape))
        return Jet(self.ctx, r.reshape(P, N, *r.shape[1:]), self.deg)

    def bil(self, other: Jet, f) -> Jet:
        I, J, Pm = self.ctx.table
        a, b = self.c[I], other.c[J]
        Q, N = a.shape[:2]
        r = f(a.reshape(Q * N, *a.shape[2:]), b.reshape(Q * N, *b.shape[2:]))
        r = r.reshape(Q, N, *r.shape[1:])
        out = np.zeros((self.c.shape[0],) + r.shape[1:])
        np.add.at(out, Pm, r)
        return Jet(self.ctx, out, min(self.deg, other.deg))

    def value(self) -> np.ndarray:
        return self.c[0]

    def power(self, p: float) -> Jet:
        """u^p = Σ_n binom(p, n) u0^(p-n) (u - u0)^n, truncated at the valid degree."""
        u0 = self.c[0]
        du = Jet(self.ctx, self.c.copy(), self.deg)
        du.c[0] = 0.0
        out = np.zeros_like(self.c)
        term = self.ctx.constant(np.ones_like(u0), per_point=True)
        binom = 1.0
        for n in range(self.deg + 1):
            with np.errstate(divide="ignore", invalid="ignore"):   # guarded points are dropped
                out += binom * u0 ** (p - n) * term.c
            term = term.bil(du, lambda x, y: x * y)
            binom *= (p - n) / (n + 1)
        return Jet(self.ctx, out, self.deg)

    def diff(self) -> Jet:
        """∇⊗: ∂/∂δ_k of the polynomial, new index last."""
        monos, index = self.ctx.monos, self.ctx.index
        out = np.zeros(self.c.shape + (3,))
        for i, a in enumerate(monos):
            for k in range(3):
                up = list(a)
                up[k] += 1
                j = index.get(tuple(up))
                if j is not None:
                    out[i, ..., k] = (a[k] + 1) * self.c[j]
        return Jet(self.ctx, out, self.deg - 1)


def _scale(s, t):
    return s.reshape(s.shape + (1,) * (t.ndim - 1)) * t


_INNER = {(1, 1): "ni,ni->n", (2, 1): "nij,nj->ni", (1, 2): "ni,nij->nj", (2, 2): "nij,njk->nik"}
EPS3 = np.zeros((3, 3, 3))
for _i, _j, _k in itertools.permutations(range(3)):
    EPS3[_i, _j, _k] = np.linalg.det(np.eye(3)[[_i, _j, _k]])


class Oracle:
    def __init__(self, volumes, kern: dict[str, str], xs: np.ndarray, K: int):
        self.monos, self.index, self.table = monomials(K)
        self.degrees = np.array([sum(a) for a in self.monos])
        self.K, self.N = K, len(xs)
        self.guards: list[np.ndarray] = []     # per guarded operation: (N,) margin, must be >= 0
        self.nodes: list[Jet] = []
        self.leaf_jets = {}
        for name, (img, shape) in LEAVES.items():
            _, (data, Mw, t) = volumes[img]
            ders = probe_derivs(data, Mw, t, kern[name], xs, max_deriv=K)
            c = np.zeros((len(self.monos), len(xs)) + shape)
            for i, a in enumerate(self.monos):
                idx = tuple(k for k in range(3) for _ in range(a[k]))
                c[i] = ders[sum(a)][(Ellipsis,) + idx] / math.prod(math.factorial(x) for x in a)
            self.leaf_jets[name] = Jet(self, c, K)

    def constant(self, value, per_point: bool = False) -> Jet:
        value = np.asarray(value, dtype=np.float64)
        if not per_point:
            value = np.broadcast_to(value, (self.N,) + value.shape)
        c = np.zeros((len(self.monos),) + value.shape)
        c[0] = value
        return Jet(self, c, self.K)

    def guard(self, margin: np.ndarray) -> None:
        self.guards.append(np.asarray(margin))

    def eval(self, e: Ex) -> Jet:
        j = self._eval(e)
        self.nodes.append(j)
        return j

    def _eval(self, e: Ex) -> Jet:
        op = e.op
        if op == "leaf":
            return self.leaf_jets[e.val]
        if op == "named":
            return self.eval(e.args[0])
        if op == "const":
            return self.constant(np.array(e.val).reshape(e.shape))
        if op == "identity":
            return self.constant(np.eye(3))
        a = [self.eval(x) for x in e.args]
        if op == "add":
            return Jet(self, a[0].c + a[1].c, min(a[0].deg, a[1].deg))
        if op == "sub":
            return Jet(self, a[0].c - a[1].c, min(a[0].deg, a[1].deg))
        if op == "neg":
            return Jet(self, -a[0].c, a[0].deg)
        if op == "mul":
            return a[0].bil(a[1], lambda x, y: x * y)
        if op == "scale":
            return a[0].bil(a[1], _scale)
        if op == "rscale":
            return a[1].bil(a[0], _scale)
        if op == "div":
            return self.recip(a[1]).bil(a[0], _scale)
        if op == "inner":
            spec = _INNER[(len(a[0].shape), len(a[1].shape))]
            return a[0].bil(a[1], lambda x, y: np.einsum(spec, x, y))
        if op == "outer":
            return a[0].bil(a[1], lambda x, y: np.einsum("ni,nj->nij", x, y))
        if op == "colon":
            return a[0].bil(a[1], lambda x, y: np.einsum("nij,nij->n", x, y))
        if op == "cross":
            return a[0].bil(a[1], lambda x, y: np.einsum("ijk,nj,nk->ni", EPS3, x, y))
        if op == "trace":
            return a[0].lin(lambda x: np.einsum("nii->n", x))
        if op == "transpose":
            return a[0].lin(lambda x: np.swapaxes(x, 1, 2))
        if op == "det":
            r0, r1, r2 = (a[0].lin(lambda x, r=r: x[:, r, :]) for r in range(3))
            c12 = r1.bil(r2, lambda x, y: np.einsum("ijk,nj,nk->ni", EPS3, x, y))
            return r0.bil(c12, lambda x, y: np.einsum("ni,ni->n", x, y))
        if op == "norm":
            return self.norm(a[0])
        if op == "normalize":
            return self.recip(self.norm(a[0])).bil(a[0], _scale)
        if op == "sqrt":
            self.guard(a[0].value() - GUARD)
            return a[0].power(0.5)
        if op == "pow":
            if e.val < 0:
                return self.recip(a[0]).power(-e.val)
            return a[0].power(e.val)
        if op in ("grad", "dout"):
            return a[0].diff()
        if op == "divg":
            return a[0].diff().lin(lambda x: np.einsum("n...ii->n...", x))
        if op == "curl":
            return a[0].diff().lin(lambda x: np.einsum("ijk,nkj->ni", EPS3, x))
        raise ValueError(op)

    def recip(self, j: Jet) -> Jet:
        self.guard(np.abs(j.value()) - GUARD)
        return j.power(-1.0)

    def norm(self, j: Jet) -> Jet:
        ax = "ij"[: len(j.shape)]
        sq = j.bil(j, lambda x, y: np.einsum(f"n{ax},n{ax}->n", x, y))
        self.guard(sq.value() - GUARD)
        return sq.power(0.5)


def needed_order(e: Ex, need: int) -> int:
    """Derivatives of the leaves the oracle needs (need at the root, +1 under each ∇)."""
    if e.op == "leaf":
        return need
    inc = 1 if e.op in ("grad", "dout", "divg", "curl") else 0
    return max([need] + [needed_order(x, need + inc) for x in e.args])


def node_scale(nodes: list[Jet], keep: np.ndarray, order: int) -> float:
    """Largest |coefficient| of degree <= order over every subexpression and kept point."""
    m = 1.0
    for j in nodes:
        deg = j.ctx.degrees
        c = j.c[deg <= order][:, keep]
        if c.size:
            m = max(m, float(np.max(np.abs(c))))
    return m


# ------------------------------------------------------- dcc's own EIN evaluator
#
# A second opinion that localises a disagreement: the strand_init of the program's
# HighIR (after high-normalize) is interpreted here, each `ein` Let evaluated by
# dcc.ein.evaluate (dcc/ein/numpy_eval.py) on the same images.  If the compiled
# program disagrees with the jet oracle but the EIN agrees, the bug is after
# HighIR (probe expansion, MidIR/LowIR, C); if both disagree it is in HighIR
# (operator templates, derivative rules, normalization).  The EIN evaluator walks
# terms index by index, so it is run at the first EIN_POINTS kept points only.

EIN_POINTS = 2


class NoEin(Exception):
    """The HighIR uses an operation this small interpreter does not know."""


def ein_outputs(path: Path, xs: np.ndarray, volumes) -> dict[str, np.ndarray]:
    from dcc import ein as E
    from dcc import ir
    from dcc.driver import compile_program
    from dcc.kernels import get_kernel
    from dcc.options import Options
    high = compile_program(Options(source=str(path), stop_after="high-normalize"))["high"]
    body = high.func("strand_init").body
    images = {n: E.ImageValue(*volumes[n][1]) for n in DATA_FUNCS}
    outs: dict[str, list] = {}
    for x in xs:
        env: dict = {}
        for st_ in body:
            if isinstance(st_, ir.GetSlot) and st_.slot.kind == "input":
                env[st_.dst] = images.get(st_.slot.name)
            elif isinstance(st_, ir.SetSlot) and st_.slot.kind == "state":
                outs.setdefault(st_.slot.name, []).append(env[st_.value])
            elif isinstance(st_, ir.Let) and st_.op == "seq_index":
                env[st_.dst] = x
            elif isinstance(st_, ir.Let) and st_.op == "kernel":
                env[st_.dst] = get_kernel(st_.attr("name"))
            elif isinstance(st_, ir.Let) and st_.op == "const":
                env[st_.dst] = np.asarray(st_.attr("value"), dtype=np.float64)
            elif isinstance(st_, ir.Let) and st_.op == "cons":
                env[st_.dst] = np.stack([env[a] for a in st_.args])
            elif isinstance(st_, ir.Let) and st_.op == "ein":
                env[st_.dst] = E.evaluate(st_.attr("ein"), [env[a] for a in st_.args])
            else:
                raise NoEin(str(st_))
    return {k: np.array(v, dtype=np.float64) for k, v in outs.items()}


# ------------------------------------------------------------------------ test

_stats = {"examples": 0, "max_ratio": 0.0, "max_ein_ratio": 0.0, "no_ein": 0}
_compiled: dict[str, tuple[Path, Path]] = {}    # program text -> (source, executable)


def check_case(case: Case, volumes, min_kept: int = 1, ein_points: int = EIN_POINTS,
               require_ein: bool = False) -> None:
    """Compile and run the case's program at the points the guards keep; compare its
    outputs (and the HighIR EINs at the first ein_points points) with the oracle."""
    src = case.source()
    K = max(needed_order(e, int(d)) for e, d in case.exprs)
    oracle = Oracle(volumes, case.kern, case.xs, K)
    roots = [oracle.eval(e) for e, _ in case.exprs]
    keep = np.ones(len(case.xs), dtype=bool)
    for g in oracle.guards:
        keep &= g >= 0
    if min_kept == 1:
        assume(keep.any())
    else:
        assert keep.sum() >= min_kept, (keep, src)
    xs = case.xs[keep]
    work = Path(tempfile.mkdtemp(prefix="fprop", dir=volumes["simg"][0].parent))
    if src not in _compiled:    # hypothesis often varies only the points: compile each program once
        (work / "p.diderot").write_text(src)
        r = dcc(work / "p.diderot", "-o", work / "p", "--check-ir", "--double")
        assert r.returncode == 0, f"dcc failed ({r.returncode}) on\n{src}\n{r.stderr}"
        _compiled[src] = (work / "p.diderot", work / "p")
    src_path, exe_path = _compiled[src]
    dpoints.write_points(xs, work / "xs.nrrd", encoding="raw")
    exe = Compiled(exe_path, work)
    args = [a for n in sorted(case.fields()) for a in (f"-{LEAVES[n][0]}", volumes[LEAVES[n][0]][0])]
    exe.run(*args, "-xs", "xs.nrrd")
    pos = exe.output("pos.nrrd").reshape(-1, 3)
    np.testing.assert_array_equal(pos, xs)   # strands come back in the order of xs
    try:
        eins = ein_outputs(src_path, xs[:ein_points], volumes) if ein_points else None
    except NoEin as why:
        assert not require_ein, f"ein_outputs cannot interpret the HighIR statement {why}: extend it"
        eins = None
        _stats["no_ein"] += 1
    for i, ((e, deriv), root) in enumerate(zip(case.exprs, roots)):
        checks = [("v", root.c[0][keep], 0)]
        if deriv:
            checks.append(("d", root.diff().c[0][keep], 1))
        for tag, want, order in checks:
            got = exe.output(f"{tag}{i}.nrrd").astype(np.float64).reshape(want.shape)
            assert np.all(np.isfinite(want)), (tag, i)
            scale = node_scale(oracle.nodes, keep, order)
            err = float(np.max(np.abs(got - want)))
            _stats["max_ratio"] = max(_stats["max_ratio"], err / scale)
            ein_err = None
            if eins is not None:
                ein = eins[f"{tag}{i}"].reshape(want[:ein_points].shape)
                ein_err = float(np.max(np.abs(ein - want[:ein_points])))
                _stats["max_ein_ratio"] = max(_stats["max_ein_ratio"], ein_err / scale)
            what = f"{tag}{i} = {'∇⊗' if order else ''}E{i}"
            detail = (f"(tolerance {RTOL * scale:.3g}; HighIR EIN vs oracle: "
                      f"{'n/a' if ein_err is None else f'{ein_err:.3g}'})\nprogram:\n{src}\n"
                      f"points: {xs.tolist()}\n")
            assert err <= RTOL * scale, (
                f"compiled {what} differs from the oracle: max |got - want| = {err:.3g} {detail}"
                f"got:  {got.tolist()}\nwant: {want.tolist()}")
            assert ein_err is None or ein_err <= RTOL * scale, (
                f"HighIR EIN of {what} differs from the oracle: max |ein - want| = {ein_err:.3g} {detail}")
    _stats["examples"] += 1


@settings(max_examples=60, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(case=cases())
def test_random_field_expressions_match_numpy(volumes, case):
    check_case(case, volumes)


# ------------------------------------------- every production once, and the paper's fields
#
# With a few dozen examples hypothesis does not reach every operator (nor every
# derivative rule) reliably, so each production of the grammar is also applied once
# to leaves, and the paper's composite fields are written out, probed with their
# derivatives in a few programs.


def _leaf(n: str) -> Ex:
    return Ex("leaf", LEAVES[n][1], val=n)


Fl, Gl, Ul, Wl, Ml = (_leaf(n) for n in "FGUWM")


def _op(op: str, shape, *args, val=None) -> Ex:
    return Ex(op, shape, tuple(args), val)


def _s(op, *args, val=None):
    return _op(op, S, *args, val=val)


def _v(op, *args):
    return _op(op, V, *args)


def _m(op, *args):
    return _op(op, M, *args)


CV, CM = const([0.5, -1.25, 2.0]), const([[1.0, 0.25, -0.5], [0.0, 2.0, 1.0], [-1.25, 0.5, 1.0]])
J = _m("dout", Ul)                                   # ∇⊗V of Sec. 5.4
H = _m("dout", _v("grad", Fl))                       # ∇⊗∇F
E52 = _m("sub", H, _m("div", _m("scale", _s("trace", H), IDENTITY), const(3.0)))
N53 = _v("neg", _v("div", _v("grad", Fl), _s("norm", _v("grad", Fl))))
P53 = _m("sub", IDENTITY, _m("outer", N53, N53))
G53 = _m("inner", _m("inner", P53, _m("dout", N53)), P53)

CATALOGUE = {
    "scalar": [_s("add", Fl, Gl), _s("sub", Gl, Fl), _s("neg", Gl), _s("mul", Fl, Gl), _s("div", Gl, Fl),
               _s("mul", const(2.0), Gl), _s("add", Gl, const(0.5)), _s("sub", const(0.75), Gl),
               _s("pow", Gl, val=2), _s("pow", Gl, val=3), _s("pow", Fl, val=-1), _s("pow", Fl, val=-2),
               _s("sqrt", Fl), _s("add", _s("mul", Gl, Gl), const(0.5))],
    "scalar-from-tensors": [_s("inner", Ul, Wl), _s("inner", CV, Wl), _s("colon", Ml, Ml), _s("trace", Ml), _s("det", Ml),
                            _s("norm", Ul), _s("norm", Ml), _s("divg", Ul)],
    "vector": [_v("add", Ul, Wl), _v("sub", Ul, Wl), _v("neg", Ul), _v("scale", Gl, Ul), _v("rscale", Ul, Gl),
               _v("scale", const(-1.5), Wl), _v("div", Ul, Fl), _v("add", Ul, CV), _v("sub", CV, Wl),
               _v("inner", Ml, Ul), _v("inner", Wl, Ml), _v("cross", Ul, Wl), _v("normalize", Wl),
               _v("grad", Gl), _v("dout", Fl), _v("curl", Wl), _v("divg", Ml),
               _v("inner", CM, Ul), _v("inner", CV, Ml), _v("cross", CV, Ul), _v("div", Wl, const(2.5))],
    "matrix": [_m("add", Ml, J), _m("sub", Ml, J), _m("neg", Ml), _m("scale", Gl, Ml), _m("rscale", Ml, Gl),
               _m("scale", const(0.5), Ml), _m("div", Ml, Fl), _m("add", Ml, CM), _m("sub", IDENTITY, Ml),
               _m("scale", Gl, IDENTITY), _m("inner", Ml, Ml), _m("outer", Ul, Wl), _m("transpose", Ml),
               _m("dout", Wl), _m("inner", Ml, CM), _m("outer", CV, Wl)],
    # Sec. 5.4 Q-criterion and Sujudi-Haimes F, App. C PVO, Sec. 5.2 mode, Sec. 5.3 N, P, G
    "paper": [_s("div", _s("sub", _s("pow", _s("trace", J), val=2), _s("trace", _m("inner", J, J))), const(2.0)),
              _s("inner", _v("div", Ul, _s("norm", Ul)),
                 _v("div", _v("inner", J, Ul), _s("norm", _v("inner", J, Ul)))),
              _s("inner", _v("div", Ul, _s("norm", Ul)), _v("div", Wl, _s("norm", Wl))),
              _s("mul", const(3 * math.sqrt(6)), _s("det", _m("div", E52, _s("norm", E52)))),
              N53, P53, G53],
}
CATALOGUE_KERNELS = {"F": "c4hexic", "G": "bspln5", "U": "c4hexic", "W": "bspln3", "M": "bspln5"}


@pytest.mark.parametrize("group", list(CATALOGUE))
def test_each_operator_and_the_papers_fields_match_numpy(volumes, group):
    rng = np.random.default_rng(len(group))
    xs = rng.uniform(-COORD, COORD, size=(6, 3))
    exprs = [(e, (continuity(e, CATALOGUE_KERNELS) or 0) >= 1) for e in CATALOGUE[group]]
    check_case(Case(CATALOGUE_KERNELS, exprs, xs), volumes, min_kept=len(xs),
               ein_points=1 if group == "paper" else EIN_POINTS, require_ein=True)


FD_H = 2e-5       # world units; the voxel spacing is about 0.1


@pytest.mark.parametrize("group", list(CATALOGUE))
def test_each_operators_derivative_matches_central_differences(volumes, group):
    """The compiled ∇E / ∇⊗E of every catalogue expression against central
    differences of the same program's compiled E at x ± h e_k.  h = 2e-5: the
    truncation error h²/6 |E'''| is 7e-11 |E'''| (the mode field's |E'''| reaches a
    few thousand), the rounding error ε|E|/h is 1e-11 |E|; the tolerance is 1e-7 of
    the values' scale (measured errors <= 1e-9 of it)."""
    rng = np.random.default_rng(100 + len(group))
    base = rng.uniform(-COORD, COORD, size=(3, 3))
    offs = np.concatenate([np.zeros((1, 3)), FD_H * np.eye(3), -FD_H * np.eye(3)])
    xs = (base[:, None, :] + offs[None]).reshape(-1, 3)
    exprs = [(e, (continuity(e, CATALOGUE_KERNELS) or 0) >= 1) for e in CATALOGUE[group]]
    case = Case(CATALOGUE_KERNELS, exprs, xs)
    src = case.source()
    work = Path(tempfile.mkdtemp(prefix="fpfd", dir=volumes["simg"][0].parent))
    if src not in _compiled:
        (work / "p.diderot").write_text(src)
        r = dcc(work / "p.diderot", "-o", work / "p", "--check-ir", "--double")
        assert r.returncode == 0, r.stderr
        _compiled[src] = (work / "p.diderot", work / "p")
    exe = Compiled(_compiled[src][1], work)
    dpoints.write_points(xs, work / "xs.nrrd", encoding="raw")
    args = [a for n in sorted(case.fields()) for a in (f"-{LEAVES[n][0]}", volumes[LEAVES[n][0]][0])]
    exe.run(*args, "-xs", "xs.nrrd")
    checked = 0
    for i, (e, deriv) in enumerate(exprs):
        if not deriv:
            continue
        v = exe.output(f"v{i}.nrrd").astype(np.float64).reshape((3, 7) + e.shape)
        d = exe.output(f"d{i}.nrrd").astype(np.float64).reshape((3,) + (7,) + e.shape + (3,))[:, 0]
        fd = np.stack([(v[:, 1 + k] - v[:, 4 + k]) / (2 * FD_H) for k in range(3)], axis=-1)
        scale = max(1.0, float(np.abs(v).max()), float(np.abs(d).max()))
        err = float(np.abs(d - fd).max())
        assert err <= 1e-7 * scale, (f"∇E{i} of {show(e)} differs from central differences by {err:.3g} "
                                     f"(scale {scale:.3g})")
        checked += 1
    assert checked >= 1
