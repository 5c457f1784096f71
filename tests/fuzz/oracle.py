"""The numpy oracle for generated programs (tests/fuzz/gen.py), written from the math.

Tensors are float64 arrays.  A field is evaluated at a point as a *jet*
[J0, J1, J2]: its value (shape σ), world gradient (σ, d) and Hessian (σ, d, d)
(None beyond the derivatives the field has).  Images convolved with kernels come
from tests/oracles/probe_np.py; every field operator is forward-mode
differentiation of its definition (sums, the product rule for •, ⊗, ×, *, the chain
rule for |F|, normalize, sqrt, ...), independent of dcc's EIN normalization.

The strand is interpreted statement by statement (update until stabilize or die,
continue, the initialize/start/stabilize methods).  Values that the compiled program
may legitimately round to a different result are *fragile* and are not compared:
comparisons (and floor/round/fmod) within a relative 1e-3 of their tie, normalize
and |x| near 0, inv of a matrix of condition number above 100, evals/evecs with
eigenvalues within 5% of each other, and a probe outside its image (NaN) that is not
the whole value assigned (algebra such as F − F = 0 or ε·∇∇F = 0 may drop the NaN, as
the original's simplifications do).  Fragility taints the variables assigned from
it; a fragile `if` condition drops the strand.  Each variable carries `mag`, the
largest magnitude of any intermediate value it was computed from: the comparison
tolerance is rtol·max(1, mag).
"""

from __future__ import annotations

import math

import numpy as np

from tests.oracles.probe_np import probe_derivs, to_index

from .gen import KERNELS, Node, Program, Stmt

TIE = 1e-3
EPS3 = np.zeros((3, 3, 3))
for _i, _j, _k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
    EPS3[_i, _j, _k], EPS3[_i, _k, _j] = 1.0, -1.0
EPS2 = np.array([[0.0, 1.0], [-1.0, 0.0]])


class StrandFragile(Exception):
    """A control-flow decision too close to its tie to predict."""


# ---------------------------------------------------------------- jets

def _lin(spec: str, J: list, *consts) -> list:
    """A linear map on the value axes, carried through the derivative axes (`...`)."""
    return [None if j is None else np.einsum(spec, *consts, j) for j in J]


def _bil(sa: str, sb: str, so: str, A: list, B: list) -> list:
    """Product rule for the bilinear product einsum(sa, sb -> so)."""
    e = lambda s, a, b: np.einsum(s, a, b)
    out = [e(f"{sa},{sb}->{so}", A[0], B[0]), None, None]
    if A[1] is not None and B[1] is not None:
        out[1] = e(f"{sa}x,{sb}->{so}x", A[1], B[0]) + e(f"{sa},{sb}x->{so}x", A[0], B[1])
        if A[2] is not None and B[2] is not None:
            out[2] = (e(f"{sa}xy,{sb}->{so}xy", A[2], B[0]) + e(f"{sa}x,{sb}y->{so}xy", A[1], B[1])
                      + e(f"{sa}y,{sb}x->{so}xy", A[1], B[1]) + e(f"{sa},{sb}xy->{so}xy", A[0], B[2]))
    return out


def _chain(J: list, f, f1, f2) -> list:
    """Chain rule for a scalar function of a scalar field."""
    u = J[0]
    out = [f(u), None, None]
    if J[1] is not None:
        out[1] = f1(u) * J[1]
        if J[2] is not None:
            out[2] = f2(u) * np.outer(J[1], J[1]) + f1(u) * J[2]
    return out


def _comp(J: list, idx: tuple) -> list:
    return [None if j is None else j[idx] for j in J]


def _mul(A: list, B: list) -> list:
    return _bil("", "", "", A, B)


def _shift(J: list, p: int, d: int) -> list:
    """The jet of a derivative: J(k+1) with its first derivative axis as a value axis."""
    out = [J[1], J[2], None]
    if d == 1:
        out = [None if j is None else np.take(j, 0, axis=p) for j in out]
    return out


FN1 = {"sqrt": (np.sqrt, lambda u: 0.5 / np.sqrt(u), lambda u: -0.25 * u ** -1.5),
       "exp": (np.exp, np.exp, np.exp),
       "sin": (np.sin, np.cos, lambda u: -np.sin(u)),
       "cos": (np.cos, lambda u: -np.sin(u), lambda u: -np.cos(u)),
       "atan": (np.arctan, lambda u: 1 / (1 + u * u), lambda u: -2 * u / (1 + u * u) ** 2)}


class Oracle:
    def __init__(self, prog: Program, images: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]],
                 inputs: dict[str, float]):
        self.p, self.images, self.inputs = prog, images, inputs
        self.fields = {f.name: f.node for f in prog.fields}
        self.cache: dict = {}

    # ------------------------------------------------------------ fields

    def jet(self, name: str, x: np.ndarray) -> list:
        key = (name, x.tobytes())
        if key not in self.cache:
            self.cache[key] = self._jet(self.fields[name], x)
        return self.cache[key]

    def _jet(self, n: Node, x: np.ndarray) -> list:
        d, a = self.p.dim, n.args
        J = lambda i: self.jet(a[i], x)
        p = len(n.ty[2])
        match n.op:
            case "conv":
                data, M, t = self.images[a[0]]
                order = n.ty[3]
                xi = to_index(M, t, np.atleast_1d(x))
                if np.min(np.abs(xi - np.round(xi))) < 1e-4:   # floor(xi) decides the support test
                    self.fragile = True
                pts = np.atleast_1d(x)[None, :]
                js = probe_derivs(data, M, t, n.attr("kernel"), pts, max_deriv=order)
                return [np.asarray(j[0]) for j in js] + [None] * (3 - len(js))
            case "add" if isinstance(a[1], Node):   # F + constant tensor
                F = J(0)
                return [F[0] + self.value(a[1]), F[1], F[2]]
            case "add":
                return [None if u is None or v is None else u + v for u, v in zip(J(0), J(1))]
            case "sub":
                return [None if u is None or v is None else u - v for u, v in zip(J(0), J(1))]
            case "neg":
                return [None if u is None else -u for u in J(0)]
            case "scale" if isinstance(a[0], float):
                return [None if u is None else a[0] * u for u in J(1)]
            case "div":
                return [None if u is None else u / a[0] for u in J(1)]
            case "scale":
                s = "abc"[:p]
                return _bil("", s, s, J(0), J(1))
            case "inner":
                pa, pb = len(self.fields[a[0]].ty[2]), len(self.fields[a[1]].ty[2])
                sa, sb = "ab"[:pa - 1] + "z", "z" + "cd"[:pb - 1]
                return _bil(sa, sb, sa[:-1] + sb[1:], J(0), J(1))
            case "outer":
                return _bil("a", "b", "ab", J(0), J(1))
            case "cross":
                o = _bil("a", "b", "ab", J(0), J(1))
                return _lin("ijk,jk...->i...", o, EPS3) if d == 3 else _lin("jk,jk...->...", o, EPS2)
            case "grad" | "diff_outer":
                return _shift(J(0), len(self.fields[a[0]].ty[2]), d)
            case "divergence":
                q = len(self.fields[a[0]].ty[2])
                return [None if j is None else np.trace(j, axis1=q - 1, axis2=q) for j in J(0)[1:]] + [None]
            case "curl":
                D = J(0)[1:] + [None]
                return _lin("ijk,kj...->i...", D, EPS3) if d == 3 else _lin("jk,kj...->...", D, EPS2)
            case "norm" | "normalize":
                F = J(0)
                q = len(self.fields[a[0]].ty[2])
                s = "abc"[:q]
                sq = _bil(s, s, "", F, F)
                if abs(float(sq[0])) < (TIE * 10) ** 2:
                    self.fragile = True
                if n.op == "norm":
                    return _chain(sq, *FN1["sqrt"])
                inv = _chain(sq, lambda u: u ** -0.5, lambda u: -0.5 * u ** -1.5, lambda u: 0.75 * u ** -2.5)
                return _bil("", "a", "a", inv, F)
            case "trace":
                return _lin("ii...->...", J(0))
            case "transpose":
                return _lin("ij...->ji...", J(0))
            case "det":
                F = J(0)
                m = lambda i, j: _comp(F, (i, j))
                if d == 2:
                    return [None if u is None or v is None else u - v
                            for u, v in zip(_mul(m(0, 0), m(1, 1)), _mul(m(0, 1), m(1, 0)))]
                total = [0.0, 0.0, 0.0]
                for (i, j, k), sgn in ((p3, s3) for p3, s3 in _perms3()):
                    term = _mul(_mul(m(0, i), m(1, j)), m(2, k))
                    total = [None if t is None or u is None else t + sgn * u for t, u in zip(total, term)]
                return total
            case "fn1":
                F = J(0)
                if n.attr("fn") == "sqrt" and float(F[0]) < TIE:
                    self.fragile = True
                return _chain(F, *FN1[n.attr("fn")])
        raise ValueError(f"oracle: no field rule for {n.op}")

    def inside(self, name: str, x: np.ndarray) -> bool:
        """inside(x, F): x inside the support of every image F is built from."""
        ok = True
        for img, kern in _leaves(self.fields, name):
            data, M, t = self.images[img]
            s = KERNELS[kern][1]
            xi = to_index(M, t, x)
            size = np.asarray(data.shape[:self.p.dim], dtype=np.float64)
            margin = np.minimum(xi - (s - 1), size - s - xi)
            if np.min(np.abs(margin)) < TIE:
                self.fragile = True
            ok = ok and bool(np.all(margin > 0))
        return ok

    # ------------------------------------------------------------ tensors

    def value(self, n: Node):
        v = self._value(n)
        if isinstance(v, np.ndarray | float):
            m = np.abs(np.asarray(v))
            self.mag = max(self.mag, float(np.max(m, where=np.isfinite(m), initial=0.0)))
        return v

    def tie(self, x: float) -> None:
        if abs(x) <= TIE * max(1.0, self.mag):
            self.fragile = True

    def _value(self, n: Node):
        a, v = n.args, self.value
        match n.op:
            case "real":
                return float(n.attr("v"))
            case "int":
                return int(n.attr("v"))
            case "bool":
                return bool(n.attr("v"))
            case "var":
                name = a[0]
                if name in self.env:
                    if name in self.taint:
                        self.fragile = True
                    self.mag = max(self.mag, self.mags.get(name, 0.0))
                    return self.env[name]
                return self.inputs[name]
            case "zeros":
                return np.zeros(n.ty[1]) if n.ty[1] else 0.0
            case "identity":
                return np.eye(n.ty[1][0])
            case "cons":
                return np.stack([np.asarray(v(x), dtype=np.float64) for x in a])
            case "add":
                return v(a[0]) + v(a[1])
            case "sub":
                return v(a[0]) - v(a[1])
            case "mul" | "scale":
                return v(a[0]) * v(a[1])
            case "div":
                return v(a[0]) / v(a[1])
            case "neg":
                return -v(a[0])
            case "inner":
                return _f(np.tensordot(v(a[0]), v(a[1]), axes=1))
            case "outer":
                return np.multiply.outer(v(a[0]), v(a[1]))
            case "colon":
                return _f(np.tensordot(v(a[0]), v(a[1]), axes=2))
            case "cross":
                x, y = v(a[0]), v(a[1])
                return np.cross(x, y) if len(x) == 3 else float(x[0] * y[1] - x[1] * y[0])
            case "norm":
                return float(np.sqrt(np.sum(np.square(v(a[0])))))
            case "normalize":
                x = v(a[0])
                nx = float(np.sqrt(np.sum(x * x)))
                if nx < 10 * TIE * max(1.0, self.mag):
                    self.fragile = True
                return x / nx if nx > 0 else x
            case "trace":
                return float(np.trace(v(a[0])))
            case "det":
                m = v(a[0])
                # the cofactor expansion's products are intermediates too: float rounds
                # each, so a det that cancels (a rank-1 m) is off by eps times their sum
                am = np.abs(m)
                terms = am[0, 0] * am[1, 1] + am[0, 1] * am[1, 0] if len(m) == 2 else sum(
                    am[0, i] * am[1, j] * am[2, k] for (i, j, k), _ in _perms3())
                if np.isfinite(terms):
                    self.mag = max(self.mag, float(terms))
                return float(np.linalg.det(m))
            case "inv":
                m = v(a[0])
                # rounding moves m's entries by about eps * max(1, mag), so inv(m) moves by
                # about |inv m|^2 times that: left out when cond(m) or |inv m| max(1, mag)
                # exceeds 100 (a well-conditioned but small m, e.g. F(x) * identity[2]
                # near a zero of F, amplifies a probe's rounding as much as a singular one)
                if not np.all(np.isfinite(m)) or np.linalg.cond(m) > 100:
                    self.fragile = True
                    return np.zeros_like(m)
                mi = np.linalg.inv(m)
                if np.linalg.norm(mi, 2) * max(1.0, self.mag) > 100:
                    self.fragile = True
                return mi
            case "transpose":
                return v(a[0]).T
            case "modulate":
                return v(a[0]) * v(a[1])
            case "evals" | "evecs_outer":
                m = v(a[0])
                if not np.all(np.isfinite(m)):
                    self.fragile = True
                    m = np.eye(len(m))
                w, vec = np.linalg.eigh(m)
                w, vec = w[::-1], vec[:, ::-1]
                gap = np.min(np.abs(np.diff(w)))
                if gap < 0.05 * max(1.0, float(np.max(np.abs(w)))):
                    self.fragile = True
                j = n.attr("j")
                return float(w[j]) if n.op == "evals" else np.outer(vec[:, j], vec[:, j])
            case "pow_int":
                return v(a[0]) ** n.attr("n")
            case "pow":
                return float(v(a[0]) ** v(a[1]))
            case "fn1":
                return self._fn1(n.attr("fn"), v(a[0]))
            case "fn2":
                x, y = v(a[0]), v(a[1])
                fn = n.attr("fn")
                if fn == "fmod":
                    r = math.fmod(x, y)
                    self.tie(min(abs(r), abs(y) - abs(r)))
                    return r
                if fn == "min":         # as C's (x < y ? x : y), NaN included
                    return min(y, x)    # x if x < y else y
                if fn == "max":
                    return max(y, x)
                return math.atan2(x, y)
            case "clamp":
                lo, hi, x = v(a[0]), v(a[1]), v(a[2])   # clamp(lo, hi, NaN) = lo (docs/design.md)
                return _f(np.where(np.asarray(x) > lo, np.where(np.asarray(x) < hi, x, hi), lo))
            case "lerp3":
                x, y, t = v(a[0]), v(a[1]), v(a[2])
                return x + t * (y - x)
            case "lerp5":
                x, y, x0, t, x1 = (v(b) for b in a)
                return x + ((t - x0) / (x1 - x0)) * (y - x)
            case "cond":
                c = v(a[0])
                seen = self.nan_probe
                x, fx = v(a[1]), self.nan_probe
                self.nan_probe = seen
                y, fy = v(a[2]), self.nan_probe   # both evaluated: their magnitudes bound rounding
                self.nan_probe = fx if c else fy
                return x if c else y
            case "int2real":
                return float(v(a[0]))
            case "index":
                idx = tuple(slice(None) if i is None else i for i in n.attr("idx"))
                return _f(np.asarray(v(a[0]))[idx])
            case "probe":
                x = np.asarray(v(a[1]), dtype=np.float64)
                val = np.array(self.jet(a[0], x)[0], dtype=np.float64)
                self.nan_probe = self.nan_probe or bool(np.any(np.isnan(val)))
                return _f(val)
            case "inside":
                return self.inside(a[1], np.asarray(v(a[0]), dtype=np.float64))
            case "iadd" | "isub" | "imul" | "imin" | "imax":
                x, y = v(a[0]), v(a[1])
                return {"iadd": x + y, "isub": x - y, "imul": x * y, "imin": min(x, y), "imax": max(x, y)}[n.op]
            case "idiv" | "imod":
                x, y = v(a[0]), v(a[1])
                q = abs(x) // abs(y) * (1 if (x >= 0) == (y > 0) else -1)   # C: toward zero
                return q if n.op == "idiv" else x - y * q
            case "ineg":
                return -v(a[0])
            case "iabs":
                return abs(v(a[0]))
            case "rlt" | "rle" | "rgt" | "rge":
                x, y = v(a[0]), v(a[1])
                self.tie(x - y)
                return {"rlt": x < y, "rle": x <= y, "rgt": x > y, "rge": x >= y}[n.op]
            case "ilt" | "ige" | "ieq" | "ine":
                x, y = v(a[0]), v(a[1])
                return {"ilt": x < y, "ige": x >= y, "ieq": x == y, "ine": x != y}[n.op]
            case "and":      # short-circuit, as in C
                return bool(v(a[0])) and bool(v(a[1]))
            case "or":
                return bool(v(a[0])) or bool(v(a[1]))
            case "not":
                return not v(a[0])
        raise ValueError(f"oracle: no rule for {n.op}")

    def _fn1(self, fn: str, x: float) -> float:
        if math.isnan(x):
            return x
        if fn in ("floor", "ceil", "trunc"):
            self.tie(x - round(x))
        if fn == "round":
            self.tie(abs(x - math.floor(x)) - 0.5)
        f = {"sqrt": math.sqrt, "sin": math.sin, "cos": math.cos, "atan": math.atan, "exp": math.exp,
             "log": math.log, "log2": math.log2, "log10": math.log10, "asin": math.asin, "acos": math.acos,
             "tan": math.tan, "erf": math.erf, "erfc": math.erfc, "floor": math.floor, "ceil": math.ceil,
             "trunc": math.trunc, "round": lambda u: math.copysign(math.floor(abs(u) + 0.5), u)}[fn]
        return float(f(x))

    # ------------------------------------------------------------ strands

    def run_strand(self, i: int, p0) -> dict | None:
        """The outputs of strand i ({name: (value, mag, fragile)}), None if it dies."""
        p = self.p
        self.env, self.taint, self.mags = {"i": i}, set(), {}
        self.env["pos"] = self._grid_pos(i) if p.grid else p0
        self.mags["pos"] = float(np.max(np.abs(self.env["pos"])))
        for name, _, init, _ in p.state:
            self._assign(name, "=", init)
        self._block(p.initialize)
        self._block(p.start)
        for _ in range(p.steps + 1):
            r = self._block(p.update)
            if r == "die":
                return None
            if r == "stabilize":
                self._block(p.stabilize)
                return {name: (self.env[name], self.mags.get(name, 0.0), name in self.taint)
                        for name, _, _, out in p.state if out}
        raise AssertionError("generated strand does not stabilize")

    def _grid_pos(self, i: int):
        p = self.p
        pos = np.array(p.origin, dtype=np.float64)
        for a, (c, amp, f, ph) in enumerate(p.wave):
            lo, hi = 2.2, p.sizes[a] - 3.2
            u = lo + (hi - lo) * (c + amp * math.sin(f * i + ph))
            pos = pos + u * np.array(p.directions[a])
        return float(pos[0]) if p.dim == 1 else pos

    def _assign(self, name: str, op: str, e: Node) -> None:
        self.fragile, self.mag, self.nan_probe = False, 0.0, False
        val = self.value(e)
        if self.nan_probe and not (e.op == "probe" and self.fields[e.args[0]].op == "conv"):
            self.fragile = True   # F − F, ∇×∇F, clamp(NaN), ...: algebra may drop the NaN
        if op != "=":
            old = self.env[name]
            val = {"+=": lambda: old + val, "-=": lambda: old - val}[op]()
            self.mag = max(self.mag, self.mags.get(name, 0.0))
            self.fragile = self.fragile or name in self.taint
        if isinstance(val, np.ndarray):
            val = val.astype(np.float64)
        self.env[name] = val
        self.mags[name] = self.mag
        (self.taint.add if self.fragile else self.taint.discard)(name)

    def _block(self, body: list[Stmt]) -> str | None:
        for s in body:
            match s.kind:
                case "assign":
                    self._assign(s.name, s.op, s.expr)
                case "if":
                    self.fragile, self.mag, self.nan_probe = False, 0.0, False
                    c = self.value(s.expr)
                    if self.fragile or self.nan_probe:
                        raise StrandFragile()
                    r = self._block(s.then if c else s.other)
                    if r is not None:
                        return r
                case kind:
                    return kind
        return None


def _f(x):
    x = np.asarray(x, dtype=np.float64)
    return float(x) if x.ndim == 0 else x


def _perms3():
    return (((0, 1, 2), 1), ((1, 2, 0), 1), ((2, 0, 1), 1), ((0, 2, 1), -1), ((2, 1, 0), -1), ((1, 0, 2), -1))


def _leaves(fields: dict, name: str) -> list[tuple[str, str]]:
    n = fields[name]
    if n.op == "conv":
        return [(n.args[0], n.attr("kernel"))]
    return [leaf for a in n.args if isinstance(a, str) for leaf in _leaves(fields, a)]
