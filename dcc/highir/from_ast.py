"""Typed AST -> HighIR (phase `high`).

Expects the type checker's typed tree (dcc/ast.py, docs/design.md).  Produces a
`dcc.ir.Module` in which

* tensor and field operators are `ein` Lets (attrs `ein`) built from the
  operator templates; int/bool/string operations and math functions on reals
  are plain ops;
* fields are values: a field-valued global is rematerialized (its definition
  translated again) wherever it is used, so every field temp is defined in
  the body that probes it and normalization can substitute it statically;
* user functions are inlined (locals renamed per call site), except those that
  probe fields and would be instantiated more than once in the strand methods
  (Appendix B calls fStep at six places): these are outlined, translated once
  into a module function `fn:<name>` (params, a body ending in `Return`) that
  the methods `call` (see `plan_outlining`);
* `&&`, `||` and `e1 if c else e2` are `If`s with phis (short-circuit);
* every probe records the `inside` facts that hold where it is evaluated
  (attrs `facts`: (position temp id, image name, support)), so the middle end
  can drop bounds checks that a dominating `inside(x, F)` already implies.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field, replace
from pathlib import Path

from dcc import ast as A
from dcc import ir
from dcc.diagnostics import CompileError, Diagnostic, Span
from dcc.highir.templates import ein_for, field_images
from dcc.typecheck.cfield import has_field_form
from dcc.typecheck.checker import returns
from dcc.types import (
    BOOL,
    INT,
    REAL,
    STRING,
    BoolTy,
    FieldTy,
    ImageTy,
    IntTy,
    KernelTy,
    SeqTy,
    StrandTy,
    TensorTy,
    Type,
)

Fact = tuple[int, str, int]  # (position temp id, image name, kernel support)
# properties that need bulk-synchronous supersteps (reference-semantics §5.1)
# int operations the program writes: C's results, checked for overflow and division by
# zero at run time (a Let with a "site" attribute; runtime/include/dcc/intops.h)
CHECKED_INT_OPS = frozenset({"iadd", "isub", "imul", "idiv", "imod", "ineg", "iabs"})
BSP_PROPS = frozenset({"NewStrands", "StrandCommunication", "GlobalUpdate", "GlobalReduce", "NeedsBSP"})


def literal_values(e: A.Expr) -> tuple | None:
    """The values of a constant sequence literal (a dynamic-sequence input's default,
    `{1.0, -2.5}`, `{[1, 2, 3], -[0, 0, 1]}`, `{true}`, `{}`), flattened element by
    element, each element's components in C order (bool as 0/1): the layout of a
    sequence's data (runtime.h, dcc_seq); None when it is not made of literals."""
    match e:
        case A.IntLit(value=v) | A.BoolLit(value=v):
            return (int(v),)
        case A.RealLit(value=v):
            return (float(v),)
        case A.Prim(op="int2real", args=(x,)):
            vs = literal_values(x)
            return None if vs is None else tuple(float(v) for v in vs)
        case A.Prim(op="neg", args=(x,)):
            vs = literal_values(x)
            return None if vs is None else tuple(-v for v in vs)
        case A.Prim(op="seq_to_dyn", args=(x,)):
            return literal_values(x)
        case A.TensorCons(elems=es) | A.SeqCons(elems=es):
            parts = [literal_values(x) for x in es]
            return None if any(p is None for p in parts) else tuple(v for p in parts for v in p)
    return None


def unsupported(span: Span, what: str) -> CompileError:
    return CompileError(Diagnostic(span, f"{what} is not supported by dcc's back end yet", "error", "E900"))


@dataclass
class Ctx:
    """Per-body translation context (copied for nested bodies)."""

    env: dict[str, object]                  # name -> Temp (immutable) or ir.Slot
    cache: dict[ir.Slot, ir.Temp]           # current value of slots in this body
    facts: frozenset[Fact] = frozenset()
    func_depth: int = 0
    block: str = ""                         # 'global' in the global update block
    sphere_depth: int = 0                   # sphere() loops around this code
    outline: bool = False                   # calls of outlined functions are calls here

    def child(self, facts: frozenset[Fact] = frozenset()) -> Ctx:
        return Ctx(dict(self.env), dict(self.cache), self.facts | facts, self.func_depth, self.block,
                   self.sphere_depth, self.outline)


@dataclass
class Translator:
    prog: A.Program
    counter: list[int] = field(default_factory=lambda: [0])
    inputs: dict[str, ir.Slot] = field(default_factory=dict)
    globals: dict[str, ir.Slot] = field(default_factory=dict)
    field_defs: dict[str, A.Expr] = field(default_factory=dict)
    closed_forms: dict[str, A.GlobalDecl] = field(default_factory=dict)  # field F(x) = e;
    funcs: dict[str, A.FuncDecl] = field(default_factory=dict)
    state: dict[str, ir.Slot] = field(default_factory=dict)
    bool_defs: dict[ir.Temp, tuple] = field(default_factory=dict)
    local_names: dict[str, int] = field(default_factory=dict)
    outlined: set[str] = field(default_factory=set)         # functions called, not inlined
    outlined_funcs: dict[str, ir.Func] = field(default_factory=dict)

    # ------------------------------------------------------------ helpers

    def local_slot(self, name: str, ty: Type) -> ir.Slot:
        n = self.local_names.get(name, 0)
        self.local_names[name] = n + 1
        return ir.Slot("local", name if n == 0 else f"{name}_{n}", ty)

    def read_slot(self, slot: ir.Slot, b: ir.Builder, ctx: Ctx) -> ir.Temp:
        if slot in ctx.cache:
            return ctx.cache[slot]
        t = b.temp(slot.ty)
        b.emit(ir.GetSlot(t, slot))
        ctx.cache[slot] = t
        return t

    def write_slot(self, slot: ir.Slot, v: ir.Temp, b: ir.Builder, ctx: Ctx) -> None:
        b.emit(ir.SetSlot(slot, v))
        ctx.cache[slot] = v

    def const(self, b: ir.Builder, ty: Type, value: object) -> ir.Temp:
        return b.let(ty, "const", (), (("value", value),))

    def ein(self, b: ir.Builder, op: str, args: list[ir.Temp], attrs: dict, ty: Type,
            ctx: Ctx, span: Span) -> ir.Temp:
        e = ein_for(op, [a.ty for a in args], attrs, ty, span)
        extra: tuple = ()
        if ctx.facts:
            extra = (("facts", ctx.facts),)
        return b.let(ty, "ein", tuple(args), (("ein", e),) + extra)

    # ------------------------------------------------------------ facts

    def facts_of(self, t: ir.Temp, truth: bool) -> frozenset[Fact]:
        """inside-facts implied by boolean temp t having value `truth`."""
        d = self.bool_defs.get(t)
        match d:
            case ("not", a):
                return self.facts_of(a, not truth)
            case ("and", x, y) if truth:
                return self.facts_of(x, True) | self.facts_of(y, True)
            case ("or", x, y) if not truth:
                return self.facts_of(x, False) | self.facts_of(y, False)
            case ("inside", pos, imgs) if truth:
                return frozenset((pos.id, name, s) for name, s in imgs)
        return frozenset()

    # ------------------------------------------------------------ expressions

    def expr(self, e: A.Expr, b: ir.Builder, ctx: Ctx) -> ir.Temp:
        match e:
            case A.IntLit(value=v):
                return self.const(b, INT, v)
            case A.RealLit(value=v):
                return self.const(b, REAL, float(v))
            case A.BoolLit(value=v):
                return self.const(b, BOOL, bool(v))
            case A.StringLit(value=v):
                return self.const(b, STRING, v)
            case A.Var():
                return self.var(e, b, ctx)
            case A.Prim():
                return self.prim(e, b, ctx)
            case A.FuncCall():
                return self.call(e, b, ctx)
            case A.Probe(field=f, pos=p):
                ft = self.expr(f, b, ctx)
                pt = self.expr(p, b, ctx)
                if isinstance(pt.ty, FieldTy):
                    raise _not_differentiable(e.span, "a probe")
                return self.ein(b, "probe", [ft, pt], {}, e.ty, ctx, e.span)
            case A.Cond(cond=c, then=t, other=o):
                ct = self.expr(c, b, ctx)
                v = self.branch_value(ct, lambda bb, cc: self.expr(t, bb, cc),
                                      lambda bb, cc: self.expr(o, bb, cc), e.ty, b, ctx)
                phi = b.stmts[-1].phis[0]
                if not isinstance(e.ty, FieldTy) and _field_args([phi.then, phi.other]):
                    raise _not_differentiable(e.span, "a conditional expression")
                return v
            case A.TensorCons(elems=es):
                args = [self.expr(x, b, ctx) for x in es]
                fty = e.ty if isinstance(e.ty, FieldTy) else _field_result(e.ty, args)
                if fty is not None:
                    return self.ein(b, "field_cons", args, {}, fty, ctx, e.span)
                return b.let(e.ty, "cons", tuple(args))
            case A.SeqCons(elems=es):
                args = [self.expr(x, b, ctx) for x in es]
                if isinstance(e.ty, SeqTy) and e.ty.n is None:     # `{}` / `{a, b}` as T[]
                    fixed = b.let(SeqTy(e.ty.elem, len(args)), "seq_cons", tuple(args)) if args else None
                    return b.let(e.ty, "seq_to_dyn", (fixed,) if fixed else ())
                return b.let(e.ty, "seq_cons", tuple(args))
            case A.Identity(dim=d):
                return self.ein(b, "identity", [], {"dim": d}, e.ty, ctx, e.span)
            case A.Zeros():
                return self.ein(b, "zeros", [], {}, e.ty, ctx, e.span)
            case A.Select(arg=a, field=f):
                return b.let(e.ty, "strand_field", (self.expr(a, b, ctx),), (("name", f),))
            case A.Comprehension():
                return self.reduction(e, b, ctx)
            case A.StrandSet():
                raise unsupported(e.span, "a strand set used other than as the domain of a reduction "
                                          "or a 'foreach'")
            case A.LoadImage():
                raise unsupported(e.span, "loading a file other than as an input's default")
            case _:
                raise unsupported(e.span, type(e).__name__)

    def var(self, e: A.Var, b: ir.Builder, ctx: Ctx) -> ir.Temp:
        if isinstance(e.ty, KernelTy):
            return b.let(e.ty, "kernel", (), (("name", e.name),))
        if e.name in ctx.env:
            v = ctx.env[e.name]
            return self.read_slot(v, b, ctx) if isinstance(v, ir.Slot) else v
        if e.name in self.field_defs:
            # rematerialize the field's definition in the global scope
            gctx = Ctx(self.global_env(), ctx.cache, ctx.facts)   # slot values are shared
            cf = self.closed_forms.get(e.name)
            if cf is not None:
                return self.closed_form(cf, b, gctx)
            return self.expr(self.field_defs[e.name], b, gctx)
        slot = self.globals.get(e.name) or self.inputs.get(e.name)
        if slot is None:
            raise unsupported(e.span, f"variable '{e.name}' of kind '{e.kind}'")
        return self.read_slot(slot, b, ctx)

    def closed_form(self, d: A.GlobalDecl, b: ir.Builder, ctx: Ctx) -> ir.Temp:
        """A closed-form field function as a field: its body with the parameter bound
        to the position field x (EIN `Coord`); every operation on a value that depends
        on x is the field form of its operator (see `prim`), other values are lifted."""
        assert isinstance(d.ty, FieldTy) and d.param is not None and d.init is not None
        dim = d.ty.dim
        xty = FieldTy(None, dim, (dim,) if dim > 1 else ())
        ctx.env[d.param.name] = self.ein(b, "coord", [], {"dim": dim}, xty, ctx, d.span)
        v = self.expr(d.init, b, ctx)
        if not isinstance(v.ty, FieldTy):       # a body that does not depend on x
            v = self.ein(b, "lift", [v], {"dim": dim}, d.ty, ctx, d.span)
        return v

    def global_env(self) -> dict[str, object]:
        env: dict[str, object] = {}
        env.update(self.inputs)
        env.update(self.globals)
        return env

    def branch_value(self, cond: ir.Temp, then_fn, other_fn, ty: Type, b: ir.Builder,
                     ctx: Ctx) -> ir.Temp:
        bt, bo = b.nested(), b.nested()
        ct = ctx.child(self.facts_of(cond, True))
        co = ctx.child(self.facts_of(cond, False))
        vt = then_fn(bt, ct)
        vo = other_fn(bo, co)
        dst = b.temp(ty)
        b.emit(ir.If(cond, bt.body(), bo.body(), (ir.Phi(dst, vt, vo),)))
        self.forget_assigned(bt.body() + bo.body(), ctx)
        return dst

    def forget_assigned(self, body: ir.Body, ctx: Ctx) -> None:
        for s in ir.walk(body):
            if isinstance(s, ir.SetSlot):
                ctx.cache.pop(s.slot, None)

    SCALAR_OPS = frozenset({
        "iadd", "isub", "imul", "idiv", "imod", "ineg", "iabs", "imin", "imax",
        "ilt", "ile", "igt", "ige", "ieq", "ine", "rlt", "rle", "rgt", "rge", "req", "rne",
        "beq", "bne", "seq_str", "sne_str", "int2real", "pow", "fn2", "length",
        "num_active", "num_strands", "num_stable",
    })
    TENSOR_OPS = frozenset({
        "add", "sub", "neg", "mul", "scale", "div", "inner", "outer", "colon", "cross", "norm",
        "normalize", "trace", "det", "inv", "transpose", "modulate", "pow_int", "clamp",
        "lerp3", "lerp5", "clerp3", "clerp5", "index", "conv", "grad", "diff_outer", "divergence", "curl", "lift",
    })

    def prim(self, e: A.Prim, b: ir.Builder, ctx: Ctx) -> ir.Temp:
        op = e.op
        attrs = dict(e.attrs)
        if op in ("and", "or"):
            return self.logical(e, b, ctx)
        if op == "border":
            img = self.expr(e.args[0], b, ctx)
            return b.let(e.ty, "border", (img,), (("ctl", attrs["ctl"]),))
        args = [self.expr(a, b, ctx) for a in e.args]
        if op != "inside" and not isinstance(e.ty, FieldTy) and _field_args(args) \
                and not has_field_form(op, attrs):
            raise _not_differentiable(e.span, _OP_WORDS.get(op) or f"'{attrs.get('fn', op)}'")
        if op == "not":
            t = b.let(BOOL, "not", tuple(args))
            self.bool_defs[t] = ("not", args[0])
            return t
        if op == "inside":
            # a closed-form field is built from no image (its body's names are tensors)
            imgs = field_images(e.args[1], {n: v for n, v in self.field_defs.items()
                                            if n not in self.closed_forms})
            t = b.let(BOOL, "inside", tuple(args), (("images", imgs),))
            self.bool_defs[t] = ("inside", args[0], imgs)
            return t
        if op in ("evals", "evecs"):
            return b.let(e.ty, op, tuple(args))
        if op == "normalize" and not isinstance(args[0].ty, FieldTy) and args[0].ty.shape:
            # normalize(v) = v/|v|, and the zero vector for v = 0 (the original: NaN)
            return b.let(e.ty, "normalize", tuple(args))
        if op == "seq_index":
            if isinstance(e.args[1], A.IntLit) and e.args[0].ty.n is not None:
                return b.let(e.ty, "seq_index", tuple(args))
            return b.let(e.ty, "seq_index", tuple(args), (("site", self.site(e.span)),))
        if op == "length":
            n = e.args[0].ty.n if isinstance(e.args[0].ty, SeqTy) else None
            if n is None:
                return b.let(INT, "length", tuple(args))
            return self.const(b, INT, n)
        if op in ("num_active", "num_strands", "num_stable"):
            return b.let(INT, op, ())
        if op in DSEQ_OPS:              # dynamic sequences as values (immutable, runtime-owned)
            return b.let(e.ty, op, tuple(args))
        if op == "img_size":            # int{d}: one img_size per axis in LowIR
            return b.let(e.ty, "img_size", tuple(args))
        if op == "sphere":
            raise unsupported(e.span, "a sphere() query other than as the domain of a 'foreach' or "
                                      "a reduction")
        if op == "fn1":
            if isinstance(args[0].ty, FieldTy):
                return self.ein(b, "fn1", args, attrs, _field_result(e.ty, args) or e.ty, ctx, e.span)
            return b.let(e.ty, "fn1", tuple(args), tuple(sorted(attrs.items())))
        if op in self.SCALAR_OPS:
            # int arithmetic is checked at run time (overflow, division by zero): its site names it
            site = (("site", self.site(e.span)),) if op in CHECKED_INT_OPS else ()
            return b.let(e.ty, op, tuple(args), tuple(sorted(attrs.items())) + site)
        if op in self.TENSOR_OPS:
            return self.ein(b, op, args, attrs, _field_result(e.ty, args) or e.ty, ctx, e.span)
        raise unsupported(e.span, f"operator '{op}'")

    def logical(self, e: A.Prim, b: ir.Builder, ctx: Ctx) -> ir.Temp:
        """a && b = (b if a else false); a || b = (true if a else b)."""
        a = self.expr(e.args[0], b, ctx)
        rhs = e.args[1]
        if e.op == "and":
            t = self.branch_value(a, lambda bb, cc: self.expr(rhs, bb, cc),
                                  lambda bb, cc: self.const(bb, BOOL, False), BOOL, b, ctx)
        else:
            t = self.branch_value(a, lambda bb, cc: self.const(bb, BOOL, True),
                                  lambda bb, cc: self.expr(rhs, bb, cc), BOOL, b, ctx)
        phi = b.stmts[-1].phis[0]
        self.bool_defs[t] = (e.op, a, phi.then if e.op == "and" else phi.other)
        return t

    # ------------------------------------------------------------ functions

    def call(self, e: A.FuncCall, b: ir.Builder, ctx: Ctx) -> ir.Temp:
        fd = self.funcs[e.name]
        if ctx.func_depth > 64:
            raise unsupported(e.span, "recursion")
        args = [self.expr(a, b, ctx) for a in e.args]
        if isinstance(fd.body, A.Block) and _field_args(args):
            raise CompileError(Diagnostic(e.span, f"function '{e.name}' has a block body; only "
                                                  "functions defined as '= expression;' can be applied "
                                                  "to a value that depends on a closed-form field's "
                                                  "position", "error"))
        if ctx.outline and e.name in self.outlined:
            name = "fn:" + e.name
            if name not in self.outlined_funcs:
                self.outlined_funcs[name] = self.outlined_func(fd, e.ty, ctx.func_depth + 1)
            return b.let(e.ty, "call", tuple(args), (("func", name),))
        # the callee sees only globals, but shares the caller's slot cache (its locals
        # are slots of their own, so nothing of the caller's can be shadowed)
        fctx = Ctx(self.global_env(), ctx.cache, ctx.facts, ctx.func_depth + 1, outline=ctx.outline)
        for p, a in zip(fd.params, args):
            fctx.env[p.name] = a
        ret_ty = e.ty
        if isinstance(fd.body, A.Block):
            v = self.func_block(fd.body, ret_ty, b, fctx)
        else:
            v = self.expr(fd.body, b, fctx)
        return v

    def outlined_func(self, fd: A.FuncDecl, ret_ty: Type, depth: int) -> ir.Func:
        """fd translated once, on its own: it sees the globals and its parameters
        (no slot values or inside-facts of a caller)."""
        b = ir.Builder(self.counter)
        fctx = Ctx(self.global_env(), {}, frozenset(), depth, outline=True)
        params = tuple(b.temp(p.ty) for p in fd.params)
        for p, t in zip(fd.params, params):
            fctx.env[p.name] = t
        if isinstance(fd.body, A.Block):
            v = self.func_block(fd.body, ret_ty, b, fctx)
        else:
            v = self.expr(fd.body, b, fctx)
        b.emit(ir.Return((v,)))
        return ir.Func("fn:" + fd.name, params, b.body())

    def plan_outlining(self, strand: A.StrandDecl) -> None:
        """Choose the functions to outline: those that probe a field (directly or
        through the functions they call), whose parameters and result are values
        (no fields, images, strings or dynamic sequences), and that inlining would
        instantiate at two or more places of the strand methods.  Callers are
        decided before callees, so a function called only from an outlined one
        is inlined into it once.  Functions that probe nothing are always inlined
        (their copies cost little and share everything with their caller), and
        every function is inlined outside update and stabilize."""
        calls = {n: Counter(c.name for c in _nodes(fd.body) if isinstance(c, A.FuncCall))
                 for n, fd in self.funcs.items()}
        in_methods = Counter(c.name for m in strand.methods if m.name in ("update", "stabilize")
                             for c in _nodes(m.body) if isinstance(c, A.FuncCall))
        probes: dict[str, bool] = {}

        def probing(n: str) -> bool:
            if n not in probes:
                probes[n] = False
                probes[n] = any(isinstance(x, A.Probe) for x in _nodes(self.funcs[n].body)) \
                    or any(probing(c) for c in calls[n])
            return probes[n]
        order: list[str] = []
        seen: set[str] = set()

        def visit(n: str) -> None:          # post-order: callees first
            if n in seen:
                return
            seen.add(n)
            for c in sorted(calls[n]):
                visit(c)
            order.append(n)
        for n in sorted(self.funcs):
            visit(n)
        count: Counter = Counter(in_methods)
        for n in reversed(order):           # callers first
            fd = self.funcs[n]
            if count[n] >= 2 and probing(n) and all(_value_type(p.ty) for p in fd.params) \
                    and _value_type(fd.ty):
                self.outlined.add(n)
            inst = 1 if n in self.outlined else count[n]
            for c, k in calls[n].items():
                count[c] += k * inst

    def func_block(self, body: A.Block, ty: Type, b: ir.Builder, ctx: Ctx) -> ir.Temp:
        stmts = list(body.stmts)
        if stmts and isinstance(stmts[-1], A.Return) and not any(_has_return(s) for s in stmts[:-1]):
            for s in stmts[:-1]:
                self.stmt(s, b, ctx)
            return self.expr(stmts[-1].value, b, ctx)
        ret = self.local_slot("$ret", ty)
        done = self.local_slot("$done", BOOL)
        self.write_slot(done, self.const(b, BOOL, False), b, ctx)
        ctx.env["$ret"], ctx.env["$done"] = ret, done
        self.guarded_stmts(stmts, b, ctx)
        return self.read_slot(ret, b, ctx)

    def guarded_stmts(self, stmts: list[A.Stmt], b: ir.Builder, ctx: Ctx) -> None:
        """Translate statements; after one that may return, the rest runs under !done."""
        for i, s in enumerate(stmts):
            self.stmt(s, b, ctx)
            if returns(s):
                return
            if _has_return(s) and i + 1 < len(stmts):
                done = self.read_slot(ctx.env["$done"], b, ctx)
                bt = b.nested()
                cctx = ctx.child()
                self.guarded_stmts(stmts[i + 1:], bt, cctx)
                b.emit(ir.If(done, (), bt.body()))
                self.forget_assigned(bt.body(), ctx)
                return

    # ------------------------------------------------------------ loops and reductions

    def site(self, span: Span) -> str:
        """Where a run-time check sits in the source, for its error message."""
        return f"{Path(self.prog.path).name or 'program'}:{span.line}:{span.col}"

    def for_each(self, var: str, dom: A.Expr, body_fn, assigned: set[str], b: ir.Builder, ctx: Ctx,
                 drop: tuple[ir.Slot, ...] = ()) -> None:
        """Run body_fn(builder, ctx) once per element of dom with `var` bound to it:
        an int range, a sequence, a strand set (global block) or a sphere() query.
        Slot values cached before the loop stay valid inside it unless the body
        assigns them (`assigned` names, `drop` slots)."""
        bb = b.nested()
        cctx = ctx.child()
        stale = set(drop) | {ctx.env[n] for n in assigned if isinstance(ctx.env.get(n), ir.Slot)}
        stale |= {sl for n in assigned for sl in (self.state.get(n), self.globals.get(n),
                                                   self.inputs.get(n)) if sl is not None}
        cctx.cache = {k: t for k, t in ctx.cache.items() if k not in stale}
        match dom:
            case A.Range(lo=lo, hi=hi):
                lo_t, hi_t = self.expr(lo, b, ctx), self.expr(hi, b, ctx)
                it = bb.temp(INT)
                cctx.env[var] = it
                body_fn(bb, cctx)
                loop: ir.Stmt = ir.Loop(it, lo_t, hi_t, bb.body())
            case A.StrandSet(strand=st, which=which):
                it = bb.temp(StrandTy(st))
                cctx.env[var] = it
                body_fn(bb, cctx)
                loop = ir.StrandLoop(it, which, (), bb.body())
            case A.Prim(op="sphere", args=args):
                if ctx.sphere_depth >= 8:
                    raise unsupported(dom.span, "a sphere() loop inside 8 others")
                cctx.sphere_depth += 1
                targs = [self.expr(a, b, ctx) for a in args]
                if len(targs) == 1:
                    targs.insert(0, self.read_slot(self.state["pos"], b, ctx))
                it = bb.temp(dom.ty.elem)
                cctx.env[var] = it
                body_fn(bb, cctx)
                loop = ir.StrandLoop(it, "sphere", tuple(targs), bb.body())
            case _:
                seq = self.expr(dom, b, ctx)
                n = dom.ty.n
                count = self.const(b, INT, n) if n is not None else b.let(INT, "length", (seq,))
                lo_t = self.const(b, INT, 0)
                hi_t = b.let(INT, "isub", (count, self.const(b, INT, 1)))
                it = bb.temp(INT)
                cctx.env[var] = bb.let(dom.ty.elem, "seq_index", (seq, it), (("site", self.site(dom.span)),))
                body_fn(bb, cctx)
                loop = ir.Loop(it, lo_t, hi_t, bb.body())
        b.emit(loop)
        self.forget_assigned(bb.body(), ctx)

    REDUCTION_IDENTITY = {"sum": 0, "product": 1, "all": True, "exists": False}

    def reduction(self, e: A.Comprehension, b: ir.Builder, ctx: Ctx) -> ir.Temp:
        """red { body | var in domain } as a loop over the domain with an accumulator.
        Over an empty domain: sum 0, product 1, all true, exists false, max -∞
        (the least int for ints), min +∞ (the greatest int), mean NaN (0/0)."""
        if not e.red:
            return self.seq_comprehension(e, b, ctx)
        ty = e.ty
        acc = self.local_slot(f"${e.red}", ty)
        if e.red in ("max", "min"):
            if ty == INT:
                init = b.let(INT, "int_extreme", (), (("which", "min" if e.red == "max" else "max"),))
            else:
                init = self.const(b, REAL, float("-inf") if e.red == "max" else float("inf"))
        elif e.red == "mean":
            init = self.const(b, REAL, 0.0)
        else:
            v0 = self.REDUCTION_IDENTITY[e.red]
            init = self.const(b, ty, float(v0) if ty == REAL else v0)
        self.write_slot(acc, init, b, ctx)
        cnt = None
        if e.red == "mean":
            cnt = self.local_slot("$count", INT)
            self.write_slot(cnt, self.const(b, INT, 0), b, ctx)

        def body(bb: ir.Builder, cc: Ctx) -> None:
            v = self.expr(e.body, bb, cc)
            a = self.read_slot(acc, bb, cc)
            self.write_slot(acc, self.combine(e.red, a, v, bb, cc, e.span), bb, cc)
            if cnt is not None:
                c = self.read_slot(cnt, bb, cc)
                self.write_slot(cnt, bb.let(INT, "iadd", (c, self.const(bb, INT, 1))), bb, cc)

        self.for_each(e.var, e.domain, body, set(), b, ctx, tuple(x for x in (acc, cnt) if x))
        r = self.read_slot(acc, b, ctx)
        if cnt is not None:
            n = b.let(REAL, "int2real", (self.read_slot(cnt, b, ctx),))
            r = self.ein(b, "div", [r, n], {}, REAL, ctx, e.span)
        return r

    def seq_comprehension(self, e: A.Comprehension, b: ir.Builder, ctx: Ctx) -> ir.Temp:
        """{ body | var in domain } as a value (reference-semantics 1.3): a loop over the
        domain that appends each body value to an accumulator starting at `{}`."""
        acc = self.local_slot("$seq", e.ty)
        self.write_slot(acc, b.let(e.ty, "seq_to_dyn", ()), b, ctx)

        def body(bb: ir.Builder, cc: Ctx) -> None:
            v = self.expr(e.body, bb, cc)
            a = self.read_slot(acc, bb, cc)
            # the accumulator is the comprehension's own (no other name can hold it), so
            # the element is appended in place
            self.write_slot(acc, bb.let(e.ty, "dseq_push", (a, v)), bb, cc)

        self.for_each(e.var, e.domain, body, set(), b, ctx, (acc,))
        return self.read_slot(acc, b, ctx)

    def combine(self, red: str, a: ir.Temp, v: ir.Temp, b: ir.Builder, ctx: Ctx, span: Span) -> ir.Temp:
        if red in ("all", "exists"):
            return b.let(BOOL, "and" if red == "all" else "or", (a, v))
        if a.ty == INT:
            op = {"sum": "iadd", "product": "imul", "max": "imax", "min": "imin"}[red]
            return b.let(INT, op, (a, v), (("site", self.site(span)),) if op in CHECKED_INT_OPS else ())
        if red in ("max", "min"):
            return b.let(REAL, "fn2", (a, v), (("fn", red),))
        return self.ein(b, "mul" if red == "product" else "add", [a, v], {}, REAL, ctx, span)

    # ------------------------------------------------------------ statements

    def stmt(self, s: A.Stmt, b: ir.Builder, ctx: Ctx) -> None:
        match s:
            case A.Block(stmts=ss):
                # a block scopes names, but slot values and facts flow on (straight-line code)
                inner = ctx.child()
                for x in ss:
                    self.stmt(x, b, inner)
                ctx.cache, ctx.facts = inner.cache, inner.facts
            case A.VarDecl(name=n, init=init):
                slot = self.local_slot(n, s.ty)
                ctx.env[n] = slot
                if init is not None:
                    self.write_slot(slot, self.expr(init, b, ctx), b, ctx)
            case A.Assign():
                self.assign(s, b, ctx)
            case A.If(cond=c, then=t, other=o):
                self.if_stmt(c, t, o, b, ctx)
            case A.Stabilize():
                b.emit(ir.Action("stabilize_all") if ctx.block == "global" else ir.Exit("stabilize"))
            case A.Die():
                b.emit(ir.Action("die_all") if ctx.block == "global" else ir.Exit("die"))
            case A.New(args=args):
                b.emit(ir.New(tuple(self.expr(a, b, ctx) for a in args)))
            case A.Continue():
                b.emit(ir.Exit("continue"))
            case A.Return(value=v):
                if "$ret" not in ctx.env:
                    raise unsupported(s.span, "return outside a function")
                self.write_slot(ctx.env["$ret"], self.expr(v, b, ctx), b, ctx)
                self.write_slot(ctx.env["$done"], self.const(b, BOOL, True), b, ctx)
            case A.Print(args=args):
                b.emit(ir.Print(tuple(self.expr(a, b, ctx) for a in args)))
            case A.Foreach(var=v, domain=dom, body=body):
                self.for_each(v, dom, lambda bb, cc: self.stmt(body, bb, cc), _assigned(body), b, ctx)
            case _:
                raise unsupported(s.span, f"the statement '{type(s).__name__}'")

    def if_stmt(self, c: A.Expr, t: A.Stmt, o: A.Stmt | None, b: ir.Builder, ctx: Ctx) -> None:
        ct = self.expr(c, b, ctx)
        f_true, f_false = self.facts_of(ct, True), self.facts_of(ct, False)
        bt, bo = b.nested(), b.nested()
        self.stmt(t, bt, ctx.child(f_true))
        if o is not None:
            self.stmt(o, bo, ctx.child(f_false))
        b.emit(ir.If(ct, bt.body(), bo.body()))
        self.forget_assigned(bt.body() + bo.body(), ctx)
        if ir.always_exits(bt.body()):
            ctx.facts = ctx.facts | f_false
        if o is not None and ir.always_exits(bo.body()):
            ctx.facts = ctx.facts | f_true

    def assign(self, s: A.Assign, b: ir.Builder, ctx: Ctx) -> None:
        """x = e (the checker has already desugared x op= e into x = x op e)."""
        slot = ctx.env.get(s.name) or self.state.get(s.name) or self.globals.get(s.name) \
            or self.inputs.get(s.name)
        if not isinstance(slot, ir.Slot) or s.op != "=":
            raise unsupported(s.span, f"assignment '{s.op}' to '{s.name}'")
        self.write_slot(slot, self.expr(s.value, b, ctx), b, ctx)

    # ------------------------------------------------------------ program

    def module(self) -> ir.Module:
        p = self.prog
        infos: list[ir.InputInfo] = []
        image_defaults: dict[str, str] = {}
        seq_defaults: dict[str, tuple] = {}     # dynamic-sequence input -> its literal default's values
        defaults = ir.Builder(self.counter)
        dctx = Ctx({}, {})
        for d in p.decls:
            match d:
                case A.InputDecl():
                    slot = ir.Slot("input", d.name, d.ty)
                    self.inputs[d.name] = slot
                    has_def = d.default is not None
                    if has_def and isinstance(d.ty, ImageTy | SeqTy) and isinstance(d.default, A.LoadImage):
                        image_defaults[d.name] = d.default.path
                    elif has_def and isinstance(d.ty, SeqTy) and d.ty.n is None:
                        values = literal_values(d.default)
                        if values is None:
                            raise unsupported(d.default.span, "a dynamic-sequence input's default other "
                                                              "than a file (load_sequence(\"f.nrrd\")) or "
                                                              "a sequence of literals ({1.0, -2.5})")
                        seq_defaults[d.name] = values
                    elif has_def:
                        self.write_slot(slot, self.expr(d.default, defaults, dctx), defaults, dctx)
                    infos.append(ir.InputInfo(slot, d.desc or "", has_def, str(d.ty)))
                case A.FuncDecl():
                    self.funcs[d.name] = d
        ginit = ir.Builder(self.counter)
        gctx = Ctx(self.global_env(), {})
        for d in p.decls:
            if isinstance(d, A.GlobalDecl):
                if isinstance(d.ty, FieldTy | KernelTy):
                    self.field_defs[d.name] = d.init
                    if d.param is not None:
                        self.closed_forms[d.name] = d
                    continue
                slot = ir.Slot("global", d.name, d.ty)
                self.globals[d.name] = slot
                gctx.env[d.name] = slot
                if d.init is not None:
                    self.write_slot(slot, self.expr(d.init, ginit, gctx), ginit, gctx)
            elif isinstance(d, A.GlobalBlock) and d.kind == "initialize":
                # 2.0 `initialize { ... }`: part of global initialisation, where it stands
                self.stmt(d.body, ginit, gctx)
        strand = p.strands[0] if p.strands else None
        init = p.initially
        if strand is None or init is None:
            raise CompileError(Diagnostic(p.span, "program has no strand or no initially", "error"))
        funcs = [ir.Func("input_defaults", (), defaults.body()), ir.Func("global_init", (), ginit.body())]
        funcs.append(self.grid_func(init))
        funcs.append(self.strand_init(strand, init))
        if "NewStrands" in p.props:
            funcs.append(self.strand_new(strand))
        self.plan_outlining(strand)
        for m in ("update", "stabilize"):
            funcs.append(self.method(strand, m))
        for gb in (d for d in p.decls if isinstance(d, A.GlobalBlock)):
            if gb.kind != "initialize":   # initialize is part of global_init
                funcs.append(self.global_block(gb))
        funcs += [self.outlined_funcs[n] for n in sorted(self.outlined_funcs)]
        states = tuple(ir.StateInfo(self.state[sd.name], sd.output) for sd in strand.state)
        extra = tuple(ir.StateInfo(s, False) for n, s in self.state.items()
                      if n not in {sd.name for sd in strand.state})
        mod = ir.Module("high", _stem(p.path), strand.name, tuple(infos),
                        tuple(self.globals.values()), states + extra, tuple(funcs),
                        init.kind, tuple(i.var for i in init.iters), self.counter[0])
        mod.info["image_defaults"] = image_defaults
        mod.info["seq_defaults"] = seq_defaults
        # strand methods that make dynamic sequences run in supersteps: the runtime frees
        # the sequences no state holds any more after each one (runtime/src/dseq.c)
        makes_seqs = any(isinstance(s, ir.Let) and s.op in DSEQ_OPS for f in funcs
                         if f.name in ("update", "stabilize") for s in ir.walk(f.body))
        mod.info["bsp"] = bool(p.props & BSP_PROPS) or makes_seqs
        pos = self.state.get("pos")          # real, vec2 or vec3 (checked by the type checker)
        queries = pos is not None and "StrandCommunication" in p.props
        mod.info["pos_dim"] = (pos.ty.shape[0] if pos.ty.shape else 1) if queries else 0
        return mod

    def grid_func(self, init: A.Initially) -> ir.Func:
        b = ir.Builder(self.counter)
        ctx = Ctx(self.global_env(), {})
        vals: list[ir.Temp] = []
        for it in init.iters:
            vals += [self.expr(it.lo, b, ctx), self.expr(it.hi, b, ctx)]
        b.emit(ir.Return(tuple(vals)))
        return ir.Func("grid", (), b.body())

    def strand_init(self, strand: A.StrandDecl, init: A.Initially) -> ir.Func:
        """The initial strands: params are the iteration values (outermost first)."""
        b = ir.Builder(self.counter)
        ctx = Ctx(self.global_env(), {})
        params = tuple(b.temp(INT) for _ in init.iters)
        for it, t in zip(init.iters, params):
            ctx.env[it.var] = t
        args = [self.expr(a, b, ctx) for a in init.args]
        self.init_state(strand, args, b, ctx)
        return ir.Func("strand_init", params, b.body())

    def strand_new(self, strand: A.StrandDecl) -> ir.Func:
        """A strand made by `new S(args)`: params are the strand's parameters."""
        b = ir.Builder(self.counter)
        ctx = Ctx(self.global_env(), {})
        params = tuple(b.temp(p.ty) for p in strand.params)
        self.init_state(strand, list(params), b, ctx)
        return ir.Func("strand_new", params, b.body())

    def init_state(self, strand: A.StrandDecl, args: list[ir.Temp], b: ir.Builder, ctx: Ctx) -> None:
        """Parameters read by methods become state; then the state initialisers, in order."""
        used_in_methods = _names_used(tuple(m.body for m in strand.methods if m.name != "initialize"))
        for p, a in zip(strand.params, args):
            if p.name in used_in_methods:
                slot = self.state.setdefault(p.name, ir.Slot("state", p.name, p.ty))
                self.write_slot(slot, a, b, ctx)
            ctx.env[p.name] = a
        for sd in strand.state:
            slot = self.state.setdefault(sd.name, ir.Slot("state", sd.name, sd.ty))
            ctx.env[sd.name] = slot
            if sd.init is not None:
                self.write_slot(slot, self.expr(sd.init, b, ctx), b, ctx)
        init_block = strand.method("initialize")  # 2.0: runs after the state initialisers
        if init_block is not None:
            self.stmt(init_block.body, b, ctx)
        if strand.method("start") is not None:
            slot = self.state.setdefault(STARTED, ir.Slot("state", STARTED, BOOL))
            self.write_slot(slot, self.const(b, BOOL, False), b, ctx)

    def global_block(self, gb: A.GlobalBlock) -> ir.Func:
        """The global update block (runs after every superstep) or the 2.0 global start
        block (once, right after strand creation): may assign globals and inputs,
        reduce over strand sets, and stabilize or kill all active strands."""
        b = ir.Builder(self.counter)
        self.stmt(gb.body, b, Ctx(self.global_env(), {}, block="global"))
        return ir.Func("global_" + gb.kind, (), b.body())

    def method(self, strand: A.StrandDecl, name: str) -> ir.Func:
        m = strand.method(name)
        b = ir.Builder(self.counter)
        start = strand.method("start") if name == "update" else None
        if m is None and start is None:
            return ir.Func(name, (), ())
        env = self.global_env()
        env.update(self.state)
        body = m.body if m is not None else A.Block(start.span, ())
        if start is not None:
            body = replace(body, stmts=(_run_start_first(start),) + body.stmts)
        self.stmt(body, b, Ctx(env, {}, outline=True))
        return ir.Func(name, (), b.body())


STARTED = "dcc$started"  # hidden state: the strand's start method has run
# dynamic sequences as values: `s @ e`, `e @ s`, `s @ t`, and a fixed sequence (or none: `{}`) as T[]
DSEQ_OPS = frozenset({"dseq_append", "dseq_prepend", "dseq_concat", "seq_to_dyn", "dseq_push"})


def _run_start_first(start: A.Method) -> A.Stmt:
    """`if (!started) { started = true; <start> }`, put before the update method's body:
    a strand runs its start method once, right before its first update and in the same
    step (it neither counts against the step limit nor shows to neighbours before the
    next superstep, as in the original).  stabilize/die in start end the step; the
    checker allows no `continue` there."""
    sp = start.span
    flag = A.Var(sp, STARTED, "state", BOOL)
    set_flag = A.Assign(sp, STARTED, "=", A.BoolLit(sp, True, BOOL))
    return A.If(sp, A.Prim(sp, "not", (flag,), (), BOOL), A.Block(sp, (set_flag, start.body)), None)


_OP_WORDS = {"pow": "'^' with a real exponent", "lerp3": "lerp", "lerp5": "lerp"}


def _field_args(args: list[ir.Temp]) -> bool:
    return any(isinstance(a.ty, FieldTy) for a in args)


def _not_differentiable(span: Span, what: str) -> CompileError:
    """A closed-form field's body (through a function it calls) applies an operation
    with no symbolic derivative to a value that depends on the position."""
    return CompileError(Diagnostic(span, f"{what} of a value that depends on a closed-form "
                                         "field's position cannot be differentiated symbolically",
                                   "error"))


def _field_result(ty: Type, args: list[ir.Temp]) -> FieldTy | None:
    """In a closed-form field's body, an operation typed tensor[σ] with a field
    argument (one that depends on the position) computes a field(d)[σ]."""
    if isinstance(ty, TensorTy):
        dims = [a.ty.dim for a in args if isinstance(a.ty, FieldTy)]
        if dims:
            return FieldTy(None, dims[0], ty.shape)
    return None


def _nodes(node: object):
    """Every AST node under node (pre-order), node included."""
    stack = [node]
    while stack:
        n = stack.pop()
        if isinstance(n, tuple):
            stack.extend(n)
        elif hasattr(n, "__dataclass_fields__"):
            yield n
            stack.extend(getattr(n, f) for f in n.__dataclass_fields__ if f not in ("span", "ty"))


def _assigned(node: object) -> set[str]:
    """Names assigned anywhere under an AST statement."""
    return {n.name for n in _nodes(node) if isinstance(n, A.Assign)}


def _value_type(ty: Type | None) -> bool:
    """Types an outlined function passes and returns: reals, tensors, ints, bools
    and fixed sequences of them."""
    match ty:
        case TensorTy() | BoolTy() | IntTy():
            return True
        case SeqTy(elem=e, n=n):
            return n is not None and _value_type(e)
    return False


def _has_return(s: A.Stmt) -> bool:
    match s:
        case A.Return():
            return True
        case A.Block(stmts=ss):
            return any(_has_return(x) for x in ss)
        case A.If(then=t, other=o):
            return _has_return(t) or (o is not None and _has_return(o))
        case A.Foreach(body=bd):
            return _has_return(bd)
    return False


def _names_used(node: object) -> set[str]:
    """Every Var name occurring anywhere under node."""
    return {n.name for n in _nodes(node) if isinstance(n, A.Var)}


def _stem(path: str) -> str:
    return Path(path).stem or "program"


def translate(prog: A.Program) -> ir.Module:
    return Translator(prog).module()

