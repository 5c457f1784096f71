"""MidIR -> LowIR (phase `low`): every tensor operation becomes scalar code.

A MidIR value of shape σ becomes a `LV` (its shape and the row-major tuple of
scalar LowIR temps).  EIN operators are unrolled over their output index
space (sums fully unrolled, δ/ε as constants), the probe pieces of MidIR
(w2i, floor, neighbourhood loads, kernel weights) become scalar loads and
Horner polynomials (short vectors for the x rows of guarded probes with 2- or
4-voxel supports), and tensor slots become one slot per component
(`name#i`).  All pure operations go through the hash-consing LowBuilder, so
shared subexpressions (the separable partial sums of F, ∇F and ∇⊗∇F at one
position, repeated kernel weights) are computed once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction
from itertools import product

from dcc import ein as E
from dcc import ir
from dcc.diagnostics import InternalError
from dcc.ein.traverse import free_vars
from dcc.kernels import KERNELS
from dcc.lowir.builder import LowBuilder
from dcc.lowir.wide import WREAL, wide_formula, wide_probes
from dcc.types import BOOL, INT, REAL, STRING, ImageTy, KernelTy, SeqTy, TensorTy


@dataclass(frozen=True, slots=True)
class LV:
    shape: tuple[int, ...]
    elems: tuple[ir.Temp, ...]

    def at(self, idx: tuple[int, ...]) -> ir.Temp:
        flat = 0
        for i, n in zip(idx, self.shape):
            flat = flat * n + i
        return self.elems[flat]


def shape_of(ty: object) -> tuple[int, ...]:
    match ty:
        case TensorTy(shape=s):
            return s
        case SeqTy(elem=e, n=n) if n is not None:
            return (n,) + shape_of(e)
        case _:
            return ()


def scalar_of(ty: object) -> object:
    """The type of each component; a dynamic sequence stays one opaque value."""
    match ty:
        case TensorTy():
            return REAL
        case SeqTy(elem=e, n=n) if n is not None:
            return scalar_of(e)
        case _:
            return ty


def component_slots(slot: ir.Slot) -> list[ir.Slot]:
    shape = shape_of(slot.ty)
    if not shape:
        return [ir.Slot(slot.kind, slot.name, scalar_of(slot.ty))]
    n = math.prod(shape)
    return [ir.Slot(slot.kind, f"{slot.name}#{i}", scalar_of(slot.ty)) for i in range(n)]


FN1 = {"sqrt": "rsqrt", "abs": "rabs", "sgn": "rsgn"}
# neighbourhoods of more values than this (bspln5/c4hexic, vector and tensor images)
# are arrays with loop-based separable sums; smaller ones (Fig. 2's bspln3) stay
# unrolled scalar (and short-vector) code
ARRAY_PROBE_MIN = 64


class Lowerer:
    def __init__(self, counter: list[int]):
        self.counter = counter
        self.taken: dict[ir.Temp, tuple[bool, list[dict]]] = {}
        self.free: dict[int, tuple[int, ...]] = {}
        self.memo: dict = {}
        # what separable sums need to use short vectors, keyed by the LV that
        # load_nbhd / kernel_weights returned
        self.nbhd: dict[LV, tuple] = {}
        self.wsrc: dict[LV, tuple] = {}
        self.nbhd_arr: dict[LV, tuple] = {}     # array neighbourhoods (load_nbhd_array)
        self.rty: object = REAL                 # the real type EIN terms are unrolled in
        self.wide_of: dict[ir.Temp, ir.Temp] = {}   # w2r(w) -> w: wide consumers use w itself
        self.wide_lets: set[ir.Temp] = set()    # MidIR probe pieces lowered wide (wide_probes)

    # ------------------------------------------------------------ bodies

    def body(self, body: ir.Body, env: dict, lb: LowBuilder) -> None:
        for s in body:
            self.stmt(s, env, lb)

    def stmt(self, s: ir.Stmt, env: dict, lb: LowBuilder) -> None:
        match s:
            case ir.Let(dst=d) if isinstance(d.ty, KernelTy):
                env[d] = LV((), ())   # static: kernel_weights reads its name
            case ir.Let():
                env[s.dst] = self.let(s, env, lb)
            case ir.GetSlot(dst=d, slot=slot):
                temps = []
                for cs in component_slots(slot):
                    t = lb.temp(cs.ty)
                    lb.emit(ir.GetSlot(t, cs))
                    temps.append(t)
                env[d] = LV(shape_of(slot.ty), tuple(temps))
            case ir.SetSlot(slot=slot, value=v):
                for cs, t in zip(component_slots(slot), env[v].elems):
                    lb.emit(ir.SetSlot(cs, t))
            case ir.If():
                self.if_stmt(s, env, lb)
            case ir.Loop(var=v, lo=lo, hi=hi, body=b):
                bb = lb.nested()
                iv = bb.temp(INT)
                e2 = dict(env)
                e2[v] = LV((), (iv,))
                self.body(b, e2, bb)
                lb.emit(ir.Loop(iv, env[lo].elems[0], env[hi].elems[0], bb.body()))
            case ir.StrandLoop(var=v, source=src, args=a, body=b):
                bb = lb.nested()
                pv = bb.temp(v.ty)
                e2 = dict(env)
                e2[v] = LV((), (pv,))
                self.body(b, e2, bb)
                lb.emit(ir.StrandLoop(pv, src, tuple(t for x in a for t in env[x].elems), bb.body()))
            case ir.New(args=a):
                lb.emit(ir.New(tuple(t for x in a for t in env[x].elems)))
            case ir.Exit() | ir.Action():
                lb.emit(s)
            case ir.Return(values=vs):
                lb.emit(ir.Return(tuple(t for v in vs for t in env[v].elems)))
            case ir.Print(args=args):
                lb.emit(ir.Print(tuple(t for a in args for t in self.print_items(env[a], lb, a.ty))))
            case _:
                raise InternalError(f"low: unexpected statement {s}")

    def if_stmt(self, s: ir.If, env: dict, lb: LowBuilder) -> None:
        """Lower an If, sharing values across branches that are known to have run.

        `taken[b] = (truth, tables)`: when boolean b has value `truth`, the
        hash-cons tables `tables` (of finished branches, never mutated again) hold
        values computed on every path that got here.  It is recorded for phis
        φ(b, false) (truth true: the then-branch ran, and b was true) and
        φ(true, b) (truth false: the other branch ran), and `not` flips it.  So
        * a branch entered when its condition has that truth imports the tables
          (`If.imports`): in `a && b && c` the probes of b are reused by c;
        * when one branch always exits, the values of the other (and what its
          condition implies) dominate the code after the If and are exported, so
          ∇F(pos) computed inside `if (!inside(pos, F) || |∇F(pos)| == 0) continue;`
          is reused later."""
        cond = env[s.cond].elems[0]
        known = self.taken.get(cond)
        bt, bo = lb.nested(), lb.nested()
        imported: list[ir.Temp] = []
        for branch, truth in ((bt, True), (bo, False)):
            if known is not None and known[0] == truth:
                layer = _merge(known[1])
                branch.table.maps.insert(1, layer)
                imported += layer.values()
        et, eo = dict(env), dict(env)
        self.body(s.then, et, bt)
        self.body(s.other, eo, bo)
        lphis = []
        for p in s.phis:
            vt, vo = et[p.then], eo[p.other]
            if p.dst.ty == BOOL and lb.consts.get(vt.elems[0]) is True and lb.consts.get(vo.elems[0]) is False:
                env[p.dst] = LV((), (cond,))        # φ(true, false) is the condition itself
                continue
            dsts = tuple(lb.temp(x.ty) for x in vt.elems)
            lphis += [ir.Phi(dd, a, b) for dd, a, b in zip(dsts, vt.elems, vo.elems)]
            env[p.dst] = LV(vt.shape, dsts)
            if p.dst.ty == BOOL:
                if lb.consts.get(vt.elems[0]) is True:
                    self.taken[dsts[0]] = (False, self.ran(bo, known, False, vo.elems[0]))
                elif lb.consts.get(vo.elems[0]) is False:
                    self.taken[dsts[0]] = (True, self.ran(bt, known, True, vt.elems[0]))
        merged: dict = {}
        for exits, other, truth in ((s.then, bo, False), (s.other, bt, True)):
            if ir.always_exits(exits):
                merged.update(_merge(self.ran(other, known, truth, None)))
        for k, v in merged.items():
            lb.table.maps[0].setdefault(k, v)
        exports = tuple(sorted(set(merged.values()), key=lambda t: t.id))
        imports = tuple(sorted(set(imported), key=lambda t: t.id))
        lb.emit(ir.If(cond, bt.body(), bo.body(), tuple(lphis), exports, imports))

    def ran(self, branch: LowBuilder, known, truth: bool, value: ir.Temp | None) -> list[dict]:
        """The tables of values computed whenever `branch` ran (entered with the
        condition == truth): its own, what it imported, and what its result
        `value` (a boolean that must have been `truth` too) implies."""
        tables = [branch.table.maps[0]]
        if known is not None and known[0] == truth:
            tables += known[1]
        inner = self.taken.get(value) if value is not None else None
        if inner is not None and inner[0] == truth:
            tables += inner[1]
        return tables

    def print_items(self, v: LV, lb: LowBuilder, ty: object = None) -> list[ir.Temp]:
        """A tensor prints as [a,b,c] (nested for higher order), a fixed sequence as
        {a,b,c} (of tensors: {[a,b],[c,d]})."""
        if not v.shape:
            return [v.elems[0]]
        out: list[ir.Temp] = []
        seqs = 0                  # the outermost levels that are sequences
        while isinstance(ty, SeqTy) and ty.n is not None:
            seqs, ty = seqs + 1, ty.elem

        def rec(shape: tuple[int, ...], elems: tuple) -> None:
            seq = len(v.shape) - len(shape) < seqs
            out.append(lb.const(STRING, "{" if seq else "["))
            step = len(elems) // shape[0]
            for i in range(shape[0]):
                if i:
                    out.append(lb.const(STRING, ","))
                part = elems[i * step:(i + 1) * step]
                if len(shape) > 1:
                    rec(shape[1:], part)
                else:
                    out.append(part[0])
            out.append(lb.const(STRING, "}" if seq else "]"))
        rec(v.shape, v.elems)
        return out

    # ------------------------------------------------------------ operations

    def let(self, s: ir.Let, env: dict, lb: LowBuilder) -> LV:
        args = [env[a] for a in s.args]
        sc = [a.elems[0] if a.elems else None for a in args]
        ty = s.dst.ty
        match s.op:
            case "const":
                return LV((), (lb.const(scalar_of(ty), s.attr("value")),))
            case "copy":
                return args[0]
            case "ein" if s.attr("sep") and s.dst in self.wide_lets:
                if args[0] in self.nbhd_arr:
                    return self.sep_sum_array(args, lb, wide=True)
                return self.ein(s.attr("ein"), args, lb, WREAL)
            case "ein" if s.attr("sep") and args[0] in self.nbhd and args[1] in self.wsrc:
                return self.sep_sum(args, lb)
            case "ein" if s.attr("sep") and args[0] in self.nbhd_arr:
                return self.sep_sum_array(args, lb)
            case "ein" if s.attr("world"):
                return self.world_step(s.attr("world"), args[0], args[1], s.dst.ty, lb)
            case "ein":
                e = s.attr("ein")
                return self.ein(e, args, lb, WREAL if wide_formula(e) else REAL, s.attr("sym") or 0)
            case "cons" | "seq_cons":
                shape = (len(args),) + args[0].shape
                return LV(shape, tuple(t for a in args for t in a.elems))
            case "seq_index":
                return self.seq_index(s, args[0], sc[1], lb)
            case "length":
                return LV((), (lb.op(INT, "dseq_len", (sc[0],)),))
            case "seq_to_dyn" | "dseq_append" | "dseq_prepend" | "dseq_concat" | "dseq_push":
                return LV((), (self.dseq(s.op, ty, args, lb),))
            case "img_size":            # size(img): int{d}, the sizes of the axes, x first
                n = ty.n
                return LV((n,), tuple(lb.op(INT, "img_size", (sc[0],), (("axis", a),)) for a in range(n)))
            case "strand_field":
                name = str(s.attr("name"))
                comps = component_slots(ir.Slot("state", name, ty))
                return LV(shape_of(ty), tuple(lb.op(cs.ty, "strand_get", (sc[0],), (("name", cs.name),))
                                              for cs in comps))
            case "not":
                t = lb.op(BOOL, "not", (sc[0],))
                known = self.taken.get(sc[0])
                if known is not None:
                    self.taken.setdefault(t, (not known[0], known[1]))
                return LV((), (t,))
            case "num_active" | "num_stable" | "num_strands":
                t = lb.temp(INT)       # not hash-consed: the counts change in the global block
                lb.emit(ir.Let(t, s.op, ()))
                return LV((), (t,))
            case "evals" | "evecs":
                return self.eigen(s.op, args[0], lb)
            case "call":
                # an outlined user function: its C function writes the result's
                # components to an array; equal calls (same arguments) are one call
                shape, sty = shape_of(ty), scalar_of(ty)
                n = math.prod(shape) if shape else 1
                kind = {BOOL: "barray", INT: "iarray"}.get(sty, "rarray")
                res = lb.op((kind, n), "call", tuple(t for a in args for t in a.elems), s.attrs)
                return LV(shape, tuple(lb.op(sty, "aget", (res,), (("i", i),)) for i in range(n)))
            case "normalize":
                v = args[0]
                ss = None
                for x in v.elems:
                    sq = lb.mul(x, x)
                    ss = sq if ss is None else lb.add(ss, sq)
                n = lb.op(REAL, "rsqrt", (ss,))
                zero = lb.real(0.0)
                is0 = lb.op(BOOL, "req", (ss, zero))
                return LV(v.shape, tuple(lb.op(REAL, "select", (is0, zero, lb.op(REAL, "rdiv", (x, n))))
                                         for x in v.elems))
            case "fn1":
                fn = s.attr("fn")
                return LV((), (lb.op(REAL, FN1.get(fn, "rfn"), (sc[0],), () if fn in FN1 else (("fn", fn),)),))
            case "fn2":
                fn = s.attr("fn")
                op = {"min": "rmin", "max": "rmax"}.get(fn, "rfn2")
                return LV((), (lb.op(REAL, op, tuple(sc), () if op != "rfn2" else (("fn", fn),)),))
            case "pow":
                return LV((), (lb.op(REAL, "rfn2", tuple(sc), (("fn", "pow"),)),))
            case "w2i":
                return self.w2i(args[0], args[1], lb)
            case "floor_ivec":
                return LV(args[0].shape or (1,), tuple(lb.op(INT, "ifloor", (t,)) for t in args[0].elems))
            case "frac":
                return LV(args[0].shape, tuple(lb.sub(x, lb.op(REAL, "int2real", (n,)))
                                               for x, n in zip(args[0].elems, args[1].elems)))
            case "load_nbhd":
                return self.load_nbhd(s, args[0], args[1], lb)
            case "kernel_weights":
                return self.kernel_weights(s, args[1], lb)
            case "inside_idx":
                return LV((), (self.inside_idx(args[0], args[1], int(s.attr("s")), lb),))
            case "probe_ok":
                return LV((), (self.probe_ok(args[0], args[1], int(s.attr("s")), lb),))
            case "nan_unless":
                nan = lb.real(float("nan"))
                return LV(args[1].shape, tuple(lb.op(REAL, "select", (sc[0], t, nan)) for t in args[1].elems))
            case "w2i_transpose":
                img = sc[0]
                d = img.ty.dim
                return LV((d, d) if d > 1 else (), tuple(
                    lb.op(REAL, "img_M", (img,), (("i", j), ("j", i))) for i in range(d) for j in range(d)))
            case "load_image":
                raise InternalError("low: image loading in strand code")
            case _:
                return LV((), (lb.op(scalar_of(ty), s.op, tuple(sc), s.attrs),))

    def dseq(self, op: str, ty: SeqTy, args: list[LV], lb: LowBuilder) -> ir.Temp:
        """A dynamic-sequence value (one opaque, immutable runtime object): `{}`, a fixed
        sequence's elements copied (`dseq_make`), or `@`; elements are passed as their
        components, `ncomp` values of `kind` (real or int; bool as int)."""
        eshape = shape_of(ty.elem)
        attrs = (("ncomp", math.prod(eshape) if eshape else 1),
                 ("kind", "int" if scalar_of(ty.elem) in (INT, BOOL) else "real"))
        match op:
            case "seq_to_dyn" if not args or not args[0].elems:
                return lb.op(ty, "dseq_empty", ())
            case "seq_to_dyn":
                n = args[0].shape[0]
                return lb.op(ty, "dseq_make", args[0].elems, (("n", n),) + attrs)
            case "dseq_append" | "dseq_push":
                return lb.op(ty, op, (args[0].elems[0],) + args[1].elems, attrs)
            case "dseq_prepend":
                return lb.op(ty, "dseq_prepend", (args[1].elems[0],) + args[0].elems, attrs)
            case _:
                return lb.op(ty, "dseq_concat", (args[0].elems[0], args[1].elems[0]), attrs)

    def seq_index(self, s: ir.Let, seq: LV, i: ir.Temp, lb: LowBuilder) -> LV:
        """Element i of a sequence: a slice of a fixed sequence when i is a constant,
        else a bounds-checked load (a run-time error names the source position)."""
        ety = s.dst.ty
        eshape = shape_of(ety)
        m = math.prod(eshape) if eshape else 1
        site = (("site", s.attr("site") or "?"),)
        if isinstance(seq.elems[0].ty, SeqTy):       # dynamic: one opaque value
            return LV(eshape, tuple(lb.op(scalar_of(ety), "dseq_get", (seq.elems[0], i),
                                          (("comp", c),) + site) for c in range(m)))
        idx = lb.consts.get(i)
        n = seq.shape[0]
        if idx is not None and type(idx) is int and 0 <= idx < n:
            return LV(seq.shape[1:], seq.elems[idx * m:(idx + 1) * m])
        kind = "rarray" if scalar_of(ety) == REAL else "iarray"
        arr = lb.op((kind, n * m), "pack", seq.elems)
        return LV(eshape, tuple(lb.op(scalar_of(ety), "aget_dyn", (arr, i), (("comp", c), ("n", n), ("ncomp", m))
                                      + site) for c in range(m)))

    # ------------------------------------------------------------ EIN

    def ein(self, e: E.Ein, args: list[LV], lb: LowBuilder, rty: object = REAL, sym: int = 0) -> LV:
        """Unroll e over its index space in the real type rty (dcc.lowir.wide):
        for WREAL, arguments are converted once (r2w, hash-consed) and each
        result component is rounded to dcc_real once (w2r).  With sym = k, the last
        k indices are interchangeable (dcc.highir.normalize._symmetric_tail): a
        component whose last k indices are not sorted is the sorted one's value."""
        out = []
        self.memo, self.free = {}, {}   # keyed by id(): the terms of e stay alive meanwhile
        self.rty = rty
        first: dict[tuple, int] = {}
        try:
            for idx in product(*(range(n) for n in e.index)):
                if sym:
                    canon = idx[:len(idx) - sym] + tuple(sorted(idx[len(idx) - sym:]))
                    if canon != idx:
                        out.append(out[first[canon]])
                        continue
                    first[idx] = len(out)
                env = dict(enumerate(idx))
                v = self.term(e.body, env, args, lb)
                out.append(v if rty == REAL else self.narrow(v, lb))
        finally:
            self.rty = REAL
        return LV(tuple(e.index), tuple(out))

    def narrow(self, w: ir.Temp, lb: LowBuilder) -> ir.Temp:
        """w rounded to dcc_real, for dcc_real consumers; wide ones use w (self.arg)."""
        t = lb.op(REAL, "w2r", (w,))
        if t != w:
            self.wide_of[t] = w
        return t

    def rconst(self, v: float, lb: LowBuilder) -> ir.Temp:
        return lb.const(self.rty, float(v))

    def arg(self, t: ir.Temp, lb: LowBuilder) -> ir.Temp:
        """An argument component in the unrolling's real type.  A constant becomes
        the wide literal of the same source value (not the widened float)."""
        if self.rty == REAL or t.ty != REAL:
            return t
        w = self.wide_of.get(t)
        if w is not None:
            return w
        c = lb.consts.get(t)
        if type(c) is float:
            return lb.const(WREAL, c)
        return lb.op(WREAL, "r2w", (t,))

    def term(self, t: E.Term, env: dict[int, int], args: list[LV], lb: LowBuilder) -> ir.Temp:
        """Scalar value of term t at the index values env (memoized on t and the
        values of its free index variables, so shared subterms are walked once)."""
        fv = self.free.get(id(t))
        if fv is None:
            fv = self.free[id(t)] = tuple(sorted(free_vars(t)))
        if not fv:
            key = id(t)
        elif len(fv) == 1:
            key = (id(t), env[fv[0]])
        else:
            key = (id(t), *map(env.__getitem__, fv))
        hit = self.memo.get(key)
        if hit is None:
            f = _TERM_VALUE.get(t.__class__)
            if f is None:
                raise InternalError(f"low: EIN term {type(t).__name__} survived to LowIR")
            hit = self.memo[key] = f(self, t, env, args, lb)
        return hit

    # one method per EIN term class, dispatched on the class (_TERM_VALUE)

    def _chain(self, ts: tuple[E.Term, ...], op: str, env: dict, args: list[LV], lb: LowBuilder) -> ir.Temp:
        """((t0 op t1) op t2) ..., left to right."""
        ty, term = self.rty, self.term
        acc = term(ts[0], env, args, lb)
        for x in ts[1:]:
            acc = lb.op(ty, op, (acc, term(x, env, args, lb)))
        return acc

    def _prod(self, t: E.Prod, env: dict, args: list[LV], lb: LowBuilder) -> ir.Temp:
        return self._chain(t.terms, "rmul", env, args, lb)

    def _add(self, t: E.Add, env: dict, args: list[LV], lb: LowBuilder) -> ir.Temp:
        return self._chain(t.terms, "radd", env, args, lb)

    def _tensor(self, t: E.Tensor, env: dict, args: list[LV], lb: LowBuilder) -> ir.Temp:
        return self.arg(args[t.p].at(tuple(env[i.i] if isinstance(i, E.V) else i.k for i in t.alpha)), lb)

    def _const(self, t: E.Const, env: dict, args: list[LV], lb: LowBuilder) -> ir.Temp:
        return self.rconst(t.value, lb)

    def _delta(self, t: E.Delta, env: dict, args: list[LV], lb: LowBuilder) -> ir.Temp:
        return self.rconst(1.0 if _ix(t.i, env) == _ix(t.j, env) else 0.0, lb)

    def _epsilon(self, t: E.Epsilon, env: dict, args: list[LV], lb: LowBuilder) -> ir.Temp:
        return self.rconst(_perm_sign((_ix(t.i, env), _ix(t.j, env), _ix(t.k, env))), lb)

    def _eps2(self, t: E.Eps2, env: dict, args: list[LV], lb: LowBuilder) -> ir.Temp:
        a, b = _ix(t.i, env), _ix(t.j, env)
        return self.rconst(0.0 if a == b else (1.0 if (a, b) == (0, 1) else -1.0), lb)

    def _sum(self, t: E.Sum, env: dict, args: list[LV], lb: LowBuilder) -> ir.Temp:
        binds, body, ty = t.binds, t.e, self.rty
        acc = None
        for vals in product(*(range(lo, hi + 1) for _, lo, hi in binds)):
            env2 = dict(env)
            env2.update({v: x for (v, _, _), x in zip(binds, vals)})
            val = self.term(body, env2, args, lb)
            acc = val if acc is None else lb.op(ty, "radd", (acc, val))
        return acc if acc is not None else self.rconst(0.0, lb)

    def _neg(self, t: E.Neg, env: dict, args: list[LV], lb: LowBuilder) -> ir.Temp:
        v = self.term(t.e, env, args, lb)
        return self.rconst(0.0, lb) if lb.is_const(v, 0.0) else lb.op(self.rty, "rneg", (v,))

    def _sub(self, t: E.Sub, env: dict, args: list[LV], lb: LowBuilder) -> ir.Temp:
        return lb.op(self.rty, "rsub", (self.term(t.a, env, args, lb), self.term(t.b, env, args, lb)))

    def _div(self, t: E.Div, env: dict, args: list[LV], lb: LowBuilder) -> ir.Temp:
        return lb.op(self.rty, "rdiv", (self.term(t.a, env, args, lb), self.term(t.b, env, args, lb)))

    def _op1(self, t: E.Op1, env: dict, args: list[LV], lb: LowBuilder) -> ir.Temp:
        v, fn = self.term(t.e, env, args, lb), t.fn
        return lb.op(self.rty, FN1.get(fn, "rfn"), (v,), () if fn in FN1 else (("fn", fn),))

    def _powint(self, t: E.PowInt, env: dict, args: list[LV], lb: LowBuilder) -> ir.Temp:
        return self.pow_int(self.term(t.e, env, args, lb), t.n, lb)

    def _clamp(self, t: E.Clamp, env: dict, args: list[LV], lb: LowBuilder) -> ir.Temp:
        return lb.op(self.rty, "rclamp", (self.term(t.lo, env, args, lb), self.term(t.hi, env, args, lb),
                                          self.term(t.x, env, args, lb)))

    def pow_int(self, x: ir.Temp, n: int, lb: LowBuilder) -> ir.Temp:
        """x^n by repeated squaring; x^-n = 1/x^n."""
        ty = self.rty
        if n == 0:
            return self.rconst(1.0, lb)
        if n < 0:
            return lb.op(ty, "rdiv", (self.rconst(1.0, lb), self.pow_int(x, -n, lb)))
        result, base = None, x
        while n:
            if n & 1:
                result = base if result is None else lb.op(ty, "rmul", (result, base))
            n >>= 1
            if n:
                base = lb.op(ty, "rmul", (base, base))
        return result

    # ------------------------------------------------------------ probes

    def w2i(self, img: LV, x: LV, lb: LowBuilder) -> LV:
        im = img.elems[0]
        d = im.ty.dim
        out = []
        for a in range(d):
            acc = lb.op(REAL, "img_t", (im,), (("i", a),))
            for b in range(d):
                acc = lb.add(acc, lb.mul(lb.op(REAL, "img_M", (im,), (("i", a), ("j", b))), x.elems[b]))
            out.append(acc)
        return LV((d,) if d > 1 else (), tuple(out))

    def load_nbhd(self, s: ir.Let, img: LV, n: LV, lb: LowBuilder) -> LV:
        im = img.elems[0]
        ity: ImageTy = im.ty
        d, sup, ctl = ity.dim, int(s.attr("s")), str(s.attr("ctl"))
        shape = ity.shape
        ncomp = math.prod(shape)
        w = 2 * sup
        if ncomp * w ** d > ARRAY_PROBE_MIN:
            return self.load_nbhd_array(im, n, sup, ctl, ncomp, d, shape, lb)
        idx, x0 = [], None              # the indices of each axis; x's first before control
        for a in range(d):
            row = []
            for o in range(1 - sup, sup + 1):
                i = lb.iadd(n.elems[a], lb.int(o))
                x0 = i if x0 is None else x0
                if ctl != "none":
                    i = lb.op(INT, "ictl", (im, i), (("ctl", ctl), ("axis", a)))
                row.append(i)
            idx.append(row)
        zero = lb.int(0)
        elems = []
        for c in range(ncomp):
            for lanes in product(range(2 * sup), repeat=d):
                # lanes are (i0, i1, i2) with i0 (x) fastest in memory but first in the index
                coords = [idx[a][lanes[a]] for a in range(d)] + [zero] * (3 - d)
                elems.append(lb.op(REAL, "img_load", (im, *coords), (("comp", c),)))
        lv = LV(shape + (2 * sup,) * d, tuple(elems))
        if ncomp == 1 and sup <= 2:
            # x rows are contiguous: 2- and 4-lane rows map onto SSE registers (6-lane rows
            # of bspln5/c4hexic measured over 2x slower as vectors, so they stay scalar).
            # With border control a row starts at the x index before control and
            # loads whole where it is inside the image, value by value where not
            self.nbhd[lv] = (im, idx, sup, d, x0, (("ctl", ctl),) if ctl != "none" else ())
        return lv

    def load_nbhd_array(self, im: ir.Temp, n: LV, sup: int, ctl: str, ncomp: int, d: int,
                        shape: tuple, lb: LowBuilder) -> LV:
        """A large neighbourhood ((2s)^d voxels of ncomp values, more than
        ARRAY_PROBE_MIN) is one array, filled by a loop in C: layout [z][y][x][c]
        (the image's own order: rows of voxels along x are copied whole,
        dcc/probe.h).  Its separable sums are loops too
        (sep_sum_array); the scalar elements exist only for other uses (and are
        dead otherwise)."""
        w = 2 * sup
        corner = tuple(lb.iadd(n.elems[a], lb.int(1 - sup)) for a in range(d))
        arr = lb.op(("rarray", ncomp * w ** d), "nbhd_load", (im, *corner),
                    (("w", w), ("ctl", ctl), ("ncomp", ncomp)))
        elems = []
        for c in range(ncomp):
            for lanes in product(range(w), repeat=d):
                flat = 0
                for a in reversed(range(d)):
                    flat = flat * w + lanes[a]
                elems.append(lb.op(REAL, "aget", (arr,), (("i", flat * ncomp + c),)))
        lv = LV(shape + (w,) * d, tuple(elems))
        self.nbhd_arr[lv] = (arr, ncomp, w, d)
        return lv

    def sep_sum_array(self, args: list[LV], lb: LowBuilder, wide: bool = False) -> LV:
        """Σ_x w_x Σ_y w_y Σ_z w_z V[z][y][x][c] as d array reductions, each over the
        slowest axis left (z, then y, then x: contiguous vectors of outputs), each
        sum left to right; partial arrays are hash-consed, so F, ∇F, ∇⊗∇F ... at one
        position share the reductions over z (and y) of each derivative order.  (The
        scalar unrolling of smaller probes sums x innermost: the two orders round
        differently, so an array probe is not the bits of the same probe unrolled.)"""
        cur, nc, w, d = self.nbhd_arr[args[0]]
        count = nc * w ** d
        kind, self.rty = ("warray", WREAL) if wide else ("rarray", REAL)
        try:
            if wide:
                cur = lb.op((kind, count), "awiden", (cur,))
            for a in reversed(range(d)):
                warr = lb.op((kind, w), "pack", tuple(self.arg(t, lb) for t in args[1 + a].elems))
                count //= w
                cur = lb.op((kind, count), "sepdot", (cur, warr), (("nc", nc), ("len", w)))
        finally:
            self.rty = REAL
        res = tuple(lb.op(WREAL if wide else REAL, "aget", (cur,), (("i", c),)) for c in range(nc))
        return LV(args[0].shape[:-d], tuple(self.narrow(t, lb) for t in res) if wide else res)

    def world_step(self, attr: tuple, mt: LV, c: LV, ty: TensorTy, lb: LowBuilder) -> LV:
        """One derivative index of a probe to world space (MidIR _world_step):
        R[j.., α, i.., i] = Σ_j MT[i, j] C[j, j.., α, i..].  Derivatives commute, so R
        is symmetric in its unconverted indices j.. and in its converted ones i..;
        each entry is computed once for sorted index tuples and shared by their
        permutations (a 4th derivative has 15 distinct entries of 81)."""
        k, step, na = attr
        d = mt.shape[0]
        rest = k - step - 1
        shape = ty.shape
        seen: dict[tuple, ir.Temp] = {}
        out = []
        for idx in product(*(range(n) for n in shape)):
            js, alpha, iis = idx[:rest], idx[rest:rest + na], idx[rest + na:]
            key = (tuple(sorted(js)), alpha, tuple(sorted(iis)))
            if key not in seen:
                sj, si = key[0], key[2]
                acc = None
                for j in range(d):
                    val = lb.mul(mt.at((si[-1], j)), c.at((j,) + sj + alpha + si[:-1]))
                    acc = val if acc is None else lb.add(acc, val)
                seen[key] = acc
            out.append(seen[key])
        return LV(shape, tuple(out))

    def kernel_weights(self, s: ir.Let, f: LV, lb: LowBuilder) -> LV:
        kern = KERNELS[self.kernel_of[s.args[0]]]
        axis, order = int(s.attr("axis")), int(s.attr("order"))
        fa = f.elems[axis]
        lanes = lane_polynomials(kern, order)
        if s.dst in self.wide_lets:
            # weights of a probe that feeds a wide formula (dcc.lowir.wide.wide_probes):
            # the same Horner evaluations in double
            self.rty = WREAL
            try:
                fw = self.arg(fa, lb)
                if len(lanes) > 4:
                    v = self.vpoly(lanes, fw, lb)
                    ws = tuple(lb.op(WREAL, "vlane", (v,), (("i", i),)) for i in range(len(lanes)))
                else:
                    ws = tuple(self.horner(c, fw, lb) for c in lanes)
            finally:
                self.rty = REAL
            lv = LV((len(lanes),), tuple(self.narrow(t, lb) for t in ws))
            self.wsrc[lv] = (lanes, fa)
            return lv
        if len(lanes) > 4:
            # 6 lanes (bspln5, c4hexic): one short-vector Horner evaluation, lane by lane
            # the arithmetic of the scalar form
            v = self.vpoly(lanes, fa, lb)
            lv = LV((len(lanes),), tuple(lb.op(REAL, "vlane", (v,), (("i", i),)) for i in range(len(lanes))))
            self.wsrc[lv] = (lanes, fa)
            return lv
        lv = LV((len(lanes),), tuple(self.horner(c, fa, lb) for c in lanes))
        self.wsrc[lv] = (lanes, fa)
        return lv

    # ------------------------------------------------------------ short vectors

    def sep_sum(self, args: list[LV], lb: LowBuilder) -> LV:
        """Σ_{i_{d-1}} w_{d-1}[i] … Σ_{i0} w0[i0] V[i0, …] for a scalar image whose
        support is known to be inside it: each x row is one 2s-wide vector load,
        dotted with the x weights (one 2s-wide Horner evaluation, lane i holding the
        polynomial piece of offset i + 1 − s); the y and z sums stay scalar.  Lane by
        lane and sum by sum this is the arithmetic of the scalar EIN unrolling, so the
        results are the same bits."""
        im, idx, sup, d, x0, rattrs = self.nbhd[args[0]]
        n = 2 * sup
        lanes, fx = self.wsrc[args[1]]
        wx = self.vpoly(lanes, fx, lb)
        zero = lb.int(0)
        if n in (2, 4) and d >= 2 and all(w in self.wsrc for w in args[2:1 + d]):
            return LV((), (self.sep_sum_transposed(im, idx, d, n, wx, x0, rattrs, args, lb),))

        def rows(fixed: dict[int, int]) -> ir.Temp:
            """The sum over the axes not yet fixed, outermost (z) first, x innermost."""
            axis = max((a for a in range(1, d) if a not in fixed), default=None)
            if axis is None:
                coords = (x0,) + tuple(idx[a][fixed[a]] for a in range(1, d)) + (zero,) * (3 - d)
                row = lb.op(("vec", n), "vload_row", (im, *coords), rattrs)
                return lb.op(REAL, "vdot", (wx, row))
            acc = None
            for i in range(n):
                val = lb.mul(args[1 + axis].elems[i], rows({**fixed, axis: i}))
                acc = val if acc is None else lb.add(acc, val)
            return acc

        return LV((), (rows({}),))

    def sep_sum_transposed(self, im: ir.Temp, idx: tuple, d: int, n: int, wx: ir.Temp, x0: ir.Temp,
                           rattrs: tuple, args: list[LV], lb: LowBuilder) -> ir.Temp:
        """sep_sum with n (2 or 4) rows at a time: `vdott(w, r_0 .. r_{n-1})` is the
        vector of the n dots w·r_i (each lane the products summed left to right,
        computed as n vector products, a transpose and n − 1 vector sums), so the x
        dots of the n rows of a z slab come out as one vector, the y sums of the n
        slabs as one more, and the z sum is one dot with the z weights.  Every lane
        is the same expression in the same order as in the scalar sums (Σ_z w_z
        (Σ_y w_y (w_x · row))), so the results are the same bits, with a third of
        the instructions and none of the horizontal additions per row."""
        zero = lb.int(0)
        ws = [wx] + [self.vpoly(*self.wsrc[args[1 + a]], lb) for a in range(1, d)]
        vty = ("vec", n)

        def level(axis: int, fixed: dict[int, int]) -> ir.Temp:
            """Lane i: the sum over the axes below `axis`, with `axis` at offset i."""
            if axis == 1:
                def row(i: int) -> ir.Temp:
                    at = {**fixed, 1: i}
                    coords = (x0,) + tuple(idx[a][at[a]] for a in range(1, d)) + (zero,) * (3 - d)
                    return lb.op(vty, "vload_row", (im, *coords), rattrs)
                parts = [row(i) for i in range(n)]
            else:
                parts = [level(axis - 1, {**fixed, axis: i}) for i in range(n)]
            return lb.op(vty, "vdott", (ws[axis - 1], *parts))

        return lb.op(REAL, "vdot", (ws[d - 1], level(d - 1, {})))

    def vpoly(self, lanes: list[list[Fraction]], x: ir.Temp, lb: LowBuilder) -> ir.Temp:
        """Horner evaluation of one polynomial per lane as one short-vector value
        (shorter polynomials padded with leading zero coefficients)."""
        n = len(lanes)
        deg = max(len(c) for c in lanes)
        padded = [list(c) + [Fraction(0)] * (deg - len(c)) for c in lanes]
        ty = ("vec", n) if x.ty == REAL else ("wvec", n)

        def coef(k: int) -> ir.Temp:
            return lb.op(ty, "vconst", (), (("values", tuple(float(c[k]) for c in padded)),))
        acc = coef(deg - 1)
        xs = lb.op(ty, "vsplat", (x,))
        for k in range(deg - 2, -1, -1):
            acc = lb.op(ty, "vadd", (lb.op(ty, "vmul", (acc, xs)), coef(k)))
        return acc

    def horner(self, coeffs: list[Fraction], x: ir.Temp, lb: LowBuilder) -> ir.Temp:
        while len(coeffs) > 1 and coeffs[-1] == 0:
            coeffs = coeffs[:-1]
        ty = self.rty
        acc = self.rconst(float(coeffs[-1]), lb)
        for c in reversed(coeffs[:-1]):
            acc = lb.op(ty, "rmul", (acc, x))
            if c != 0:
                acc = lb.op(ty, "radd", (acc, self.rconst(float(c), lb)))
        return acc

    def inside_idx(self, img: LV, xi: LV, s: int, lb: LowBuilder) -> ir.Temp:
        """(s−1) < xi_a < size_a − s on every axis (reference §2 `inside`)."""
        im = img.elems[0]
        acc = None
        for a, x in enumerate(xi.elems):
            size = lb.op(INT, "img_size", (im,), (("axis", a),))
            hi = lb.op(REAL, "int2real", (lb.op(INT, "isub", (size, lb.int(s))),))
            t = lb.and_(lb.op(BOOL, "rlt", (lb.real(s - 1), x)), lb.op(BOOL, "rlt", (x, hi)))
            acc = t if acc is None else lb.and_(acc, t)
        return acc

    def probe_ok(self, img: LV, n: LV, s: int, lb: LowBuilder) -> ir.Temp:
        """Every voxel n+1−s .. n+s of the support lies in the image."""
        im = img.elems[0]
        acc = None
        for a, na in enumerate(n.elems):
            size = lb.op(INT, "img_size", (im,), (("axis", a),))
            lo = lb.op(BOOL, "ige", (lb.iadd(na, lb.int(1 - s)), lb.int(0)))
            hi = lb.op(BOOL, "ilt", (lb.iadd(na, lb.int(s)), size))
            t = lb.and_(lo, hi)
            acc = t if acc is None else lb.and_(acc, t)
        return acc

    def eigen(self, op: str, m: LV, lb: LowBuilder) -> LV:
        d = m.shape[0]
        arr = lb.op(("rarray", d * d), "pack", m.elems)
        res = lb.op(("rarray", d + d * d), f"eigen{d}", (arr,))
        if op == "evals":
            return LV((d,), tuple(lb.op(REAL, "aget", (res,), (("i", i),)) for i in range(d)))
        return LV((d, d), tuple(lb.op(REAL, "aget", (res,), (("i", d + i),)) for i in range(d * d)))


def _merge(tables: list[dict]) -> dict:
    """One dict of the entries of several hash-cons tables (the first wins)."""
    out: dict = {}
    for t in tables:
        for k, v in t.items():
            out.setdefault(k, v)
    return out


def _ix(i: E.Index, env: dict[int, int]) -> int:
    return env[i.i] if isinstance(i, E.V) else i.k


_TERM_VALUE = {
    E.Prod: Lowerer._prod, E.Add: Lowerer._add, E.Tensor: Lowerer._tensor, E.Const: Lowerer._const,
    E.Delta: Lowerer._delta, E.Epsilon: Lowerer._epsilon, E.Eps2: Lowerer._eps2, E.Sum: Lowerer._sum,
    E.Neg: Lowerer._neg, E.Sub: Lowerer._sub, E.Div: Lowerer._div, E.Op1: Lowerer._op1,
    E.PowInt: Lowerer._powint, E.Clamp: Lowerer._clamp,
}


def _perm_sign(p: tuple[int, int, int]) -> float:
    if len(set(p)) < 3:
        return 0.0
    return 1.0 if p in ((0, 1, 2), (1, 2, 0), (2, 0, 1)) else -1.0


def lane_polynomials(kern, order: int) -> list[list[Fraction]]:
    """For lane i (offset o = i + 1 − s), the coefficients in f of h^(order)(f − o),
    trailing zero coefficients removed."""
    s = kern.support
    out = []
    for lane in range(2 * s):
        c = _recenter(kern.coeffs(order)[2 * s - 1 - lane], -(lane + 1 - s))
        while len(c) > 1 and c[-1] == 0:
            c = c[:-1]
        out.append(c)
    return out


def _recenter(coeffs: tuple[Fraction, ...], shift: int) -> list[Fraction]:
    """Coefficients of q(f) = p(f + shift) from those of p (increasing powers)."""
    out = [Fraction(0)] * len(coeffs)
    for m, c in enumerate(coeffs):
        for j in range(m + 1):
            out[j] += c * math.comb(m, j) * Fraction(shift) ** (m - j)
    return out


def lower(mod: ir.Module) -> ir.Module:
    counter = [mod.next_temp]
    lw = Lowerer(counter)
    lw.kernel_of = {}
    funcs = []
    for f in mod.funcs:
        for s in ir.walk(f.body):
            if isinstance(s, ir.Let) and s.op == "kernel":
                lw.kernel_of[s.dst] = s.attr("name")
        lb = LowBuilder(counter)
        lw.wide_lets = wide_probes(f.body)
        env: dict = {}
        params = []
        for p in f.params:
            ts = tuple(lb.temp(cs.ty) for cs in component_slots(ir.Slot("local", "p", p.ty)))
            params.extend(ts)
            env[p] = LV(shape_of(p.ty), ts)
        lw.body(f.body, env, lb)
        funcs.append(ir.Func(f.name, tuple(params), lb.body()))
    return mod.with_funcs(tuple(funcs), "low", counter[0])
