"""Expression checking: surface expressions -> typed expressions.

Operators and builtins are resolved through the basis (dcc/typecheck/basis.py)
into `Prim` nodes; probes become `Probe`, user calls `FuncCall`.  Every
expression that fails gets one diagnostic and the type ERR, and any
operation on an ERR operand is silently ERR too, so one mistake gives one
message.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import replace

from dcc import ast as A
from dcc.diagnostics import Diagnostic, Span
from dcc.typecheck import basis as B
from dcc.typecheck.env import ERR, Binding, Ctx, ErrTy, FuncInfo, Scopes, StrandInfo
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
    is_value_type,
)

_VERBS = {"+": "add", "-": "subtract", "*": "multiply", "/": "divide", "%": "take '%' of",
          "•": "take the inner product (•) of", "⊗": "take the outer product (⊗) of",
          ":": "take the double-dot product (:) of", "×": "take the cross product (×) of",
          "⊛": "convolve", "&&": "apply '&&' to", "||": "apply '||' to"}
_STRAND_SETS = ("all", "active", "stable")
_SEQ_DIM = re.compile(r"(?<=[\w\]}])\{(\d*)\}")  # the {n} of a type printed as real{n}


def show(ty: object) -> str:
    return str(ty)


def prim(span: Span, op: str, args: tuple, ty: Type, attrs: tuple = ()) -> A.Prim:
    return A.Prim(span, op, args, attrs, ty)


def int2real(e: A.Expr) -> A.Expr:
    return A.Prim(e.span, "int2real", (e,), (), REAL)


def const_int(e: A.Expr) -> int | None:
    """The value of an integer literal (possibly negated), else None."""
    if isinstance(e, A.IntLit):
        return e.value
    if isinstance(e, A.UnaryOp) and e.op == "-" and isinstance(e.arg, A.IntLit):
        return -e.arg.value
    return None


class ExprChecker:
    """Mixin: the expression half of dcc.typecheck.checker.Checker."""

    diags: list[Diagnostic]
    scopes: Scopes
    ctx: Ctx
    funcs: dict[str, FuncInfo]
    strand: StrandInfo | None
    strand_names: set[str]
    props: set[str]
    defining: str
    kernel_alias: dict[str, str]

    # ------------------------------------------------------------ plumbing

    def error(self, span: Span, msg: str, code: str = "E100") -> None:
        if self.prog.version == "2.0":  # sequence types as a 2.0 program spells them: real[3]
            msg = _SEQ_DIM.sub(r"[\1]", msg)
        d = Diagnostic(span, msg, "error", code)
        if d not in self.diags:
            self.diags.append(d)

    def err(self, e: A.Expr, span: Span | None = None, msg: str | None = None) -> A.Expr:
        if msg is not None:
            self.error(span or e.span, msg)
        return replace(e, ty=ERR)  # type: ignore[arg-type]

    def expr(self, e: A.Expr) -> A.Expr:
        return getattr(self, "e_" + type(e).__name__)(e)

    def coerce(self, e: A.Expr, target: Type | ErrTy) -> A.Expr | None:
        """`e` (typed) converted to `target`, or None when it cannot be."""
        t = e.ty
        if t == target or isinstance(t, ErrTy) or isinstance(target, ErrTy):
            return e
        if isinstance(t, IntTy) and target == REAL:
            return int2real(e)
        if (isinstance(t, FieldTy) and isinstance(target, FieldTy)
                and (t.dim, t.shape) == (target.dim, target.shape)
                and (t.k is None or (target.k is not None and t.k >= target.k))):
            return e  # continuity is only ever lowered, with no node
        if (isinstance(t, SeqTy) and isinstance(target, SeqTy) and target.n is None
                and t.n is not None and t.elem == target.elem):
            return to_dynamic(e)  # fixed -> dynamic sequence
        if (isinstance(e, A.SeqCons) and isinstance(t, SeqTy) and isinstance(target, SeqTy)
                and t.n is not None and target.n in (None, t.n)):
            elems = [self.coerce(x, target.elem) for x in e.elems]  # {i, j} as real[2]: element-wise
            if all(x is not None for x in elems):
                return self.coerce(replace(e, elems=tuple(elems), ty=SeqTy(target.elem, t.n)), target)
        return None

    def typed(self, e: A.Expr, target: Type | ErrTy, msg: Callable[[object], str]) -> A.Expr:
        """Check `e` where a value of type `target` is required (declarations,
        assignments, arguments, returns); `msg(actual)` words the mismatch."""
        if isinstance(e, A.LoadImage):
            return self.load(e, target, msg)
        if isinstance(e, A.SeqCons) and not e.elems:
            if isinstance(target, SeqTy):
                return replace(e, ty=target)
            return self.err(e, e.span, msg("{}"))
        te = self.expr(e)
        out = self.coerce(te, target)
        if out is None:
            return self.err(te, te.span, msg(te.ty))
        return out

    def load(self, e: A.LoadImage, target: Type | ErrTy, msg: Callable[[object], str]) -> A.Expr:
        if isinstance(target, ErrTy):
            return self.err(e)
        want = ImageTy if e.what == "image" else SeqTy
        if not isinstance(target, want) or (isinstance(target, SeqTy) and target.n is not None):
            what = "an image" if e.what == "image" else "a dynamic sequence"
            return self.err(e, e.span, msg(f"{what} loaded from \"{e.path}\""))
        return replace(e, ty=target)

    # ------------------------------------------------------------ atoms

    def e_IntLit(self, e: A.IntLit) -> A.Expr:
        return replace(e, ty=INT)

    def e_RealLit(self, e: A.RealLit) -> A.Expr:
        return replace(e, ty=REAL)

    def e_BoolLit(self, e: A.BoolLit) -> A.Expr:
        return replace(e, ty=BOOL)

    def e_StringLit(self, e: A.StringLit) -> A.Expr:
        return replace(e, ty=STRING)

    def e_Identity(self, e: A.Identity) -> A.Expr:
        if e.dim < 2:
            return self.err(e, e.span, f"identity[{e.dim}]: the dimension must be at least 2")
        return replace(e, ty=TensorTy((e.dim, e.dim)))

    def e_Zeros(self, e: A.Zeros) -> A.Expr:
        if any(d < 2 for d in e.shape):
            return self.err(e, e.span, "tensor dimensions must be at least 2")
        return replace(e, ty=TensorTy(e.shape))

    def e_LoadImage(self, e: A.LoadImage) -> A.Expr:
        kind = "image" if e.what == "image" else "sequence"
        return self.err(e, e.span, f"the type of the {kind} loaded from \"{e.path}\" is unknown "
                                   "here: bind it to a declared input or global first")

    def e_Range(self, e: A.Range) -> A.Expr:
        return self.err(e, e.span, "a range 'lo .. hi' can only be an iteration domain")

    def e_Var(self, e: A.Var) -> A.Expr:
        name = e.name
        if "#" in name:
            base, k = name.split("#")
            if base not in B.KERNELS:
                return self.err(e, e.span, f"unknown kernel '{base}'")
            return A.Var(e.span, base, "kernel", KernelTy(int(k)))
        b = self.scopes.lookup(name)
        if b is None:
            if name in B.KERNELS:
                return A.Var(e.span, name, "kernel", KernelTy(B.KERNELS[name]))
            if name in B.FUNCTIONS or name in B.SPECIAL:
                return self.err(e, e.span, f"builtin function '{name}' must be called")
            if name == self.defining:
                return self.err(e, e.span, f"function '{name}' cannot refer to itself")
            return self.err(e, e.span, f"unknown variable '{name}'")
        if b.kind == "func":
            return self.err(e, e.span, f"function '{name}' is used as a value (call it)")
        if b.kind == "strand":
            return self.err(e, e.span, f"strand '{name}' is used as a value")
        return A.Var(e.span, name, b.kind, b.ty)  # type: ignore[arg-type]

    # ------------------------------------------------------------ operators

    def apply(self, span: Span, r: B.Resolution, args: list[A.Expr]) -> A.Expr:
        out = []
        dim = r.ty.dim if isinstance(r.ty, FieldTy) else None
        for a, c, lift in zip(args, r.coerce, r.lift):
            if c:
                a = int2real(a)
            if lift:
                a = A.Prim(a.span, "lift", (a,), (("dim", dim),), FieldTy(None, dim, a.ty.shape))
            out.append(a)
        if r.sig.order:
            out = [out[i] for i in r.sig.order]
        if r.sig.op == "":
            return out[0]
        attrs = r.sig.attrs
        if r.sig.op == "conv":
            attrs = (("kernel", self.kernel_name(out[1])),)
        return A.Prim(span, r.sig.op, tuple(out), attrs, r.ty)

    def kernel_name(self, e: A.Expr) -> str:
        """The kernel a kernel-typed expression denotes (through `kernel#k h = ...` globals)."""
        if isinstance(e, A.Var):
            return self.kernel_alias.get(e.name, e.name) if e.kind != "kernel" else e.name
        return ""

    def resolve(self, sigs: list[B.Sig], args: list[A.Expr], span: Span) -> B.Resolution | None:
        try:
            return B.resolve(sigs, [a.ty for a in args])
        except B.ContinuityError as ce:
            self.error(span, f"cannot differentiate {ce.ty} (continuity {ce.ty.k})")
            return None

    def e_BinOp(self, e: A.BinOp) -> A.Expr:
        if e.op == "^":
            return self.power(e)
        if e.op == "@":
            return self.seq_at(e)
        left, right = self.expr(e.left), self.expr(e.right)
        if isinstance(left.ty, ErrTy) or isinstance(right.ty, ErrTy):
            return self.err(e)
        r = self.resolve(B.BINOPS[e.op], [left, right], e.span)
        if r is None:
            lt, rt = show(left.ty), show(right.ty)
            verb = _VERBS.get(e.op, f"compare ('{e.op}')")
            hint = ""
            if e.op == "*" and all(isinstance(x.ty, (TensorTy, FieldTy)) and x.ty.shape
                                   for x in (left, right)):
                hint = " (use • for the inner product or ⊗ for the outer product)"
            if {type(left.ty), type(right.ty)} == {FieldTy} and left.ty.dim != right.ty.dim:
                hint = " (the fields have different dimensions)"
            return self.err(e, e.span, f"cannot {verb} {lt} and {rt}{hint}")
        return self.apply(e.span, r, [left, right])

    def seq_at(self, e: A.BinOp) -> A.Expr:
        """`@` (reference-semantics 2): `s @ t` concatenates two sequences of one element
        type, `s @ x` appends and `x @ s` prepends an element (coerced to the element
        type, int -> real); fixed sequences are coerced to dynamic ones and `{}` takes the
        other operand's type.  The result is a dynamic sequence `T[]`."""
        def empty(x: A.Expr) -> bool:
            return isinstance(x, A.SeqCons) and not x.elems
        if empty(e.left) and empty(e.right):
            return self.err(e, e.span, "cannot infer the element type of '{} @ {}'")
        left = None if empty(e.left) else self.expr(e.left)
        right = None if empty(e.right) else self.expr(e.right)
        if any(x is not None and isinstance(x.ty, ErrTy) for x in (left, right)):
            return self.err(e)
        lt = left.ty if left is not None else None
        rt = right.ty if right is not None else None

        def elem_ok(t: Type) -> bool:
            return is_value_type(t)

        def seq(x: A.Expr | None, elem: Type, span: Span) -> A.Expr:
            if x is None:
                return A.SeqCons(span, (), SeqTy(elem, None))
            c = self.coerce(x, SeqTy(elem, None))
            assert c is not None
            return c

        def result(op: str, args: tuple, elem: Type) -> A.Expr:
            if not elem_ok(elem):
                return self.err(e, e.span, f"'@' cannot build a sequence of {show(elem)}")
            return A.Prim(e.span, op, args, (), SeqTy(elem, None))
        if left is None:                       # {} @ t, {} @ x
            if isinstance(rt, SeqTy):
                return result("dseq_concat", (seq(None, rt.elem, e.left.span), seq(right, rt.elem, e.span)),
                              rt.elem)
            return result("dseq_append", (seq(None, rt, e.left.span), right), rt)
        if right is None:                      # s @ {}, x @ {}
            if isinstance(lt, SeqTy):
                return result("dseq_concat", (seq(left, lt.elem, e.span), seq(None, lt.elem, e.right.span)),
                              lt.elem)
            return result("dseq_prepend", (left, seq(None, lt, e.right.span)), lt)
        if isinstance(lt, SeqTy):
            if isinstance(rt, SeqTy):
                r2 = self.coerce(right, SeqTy(lt.elem, rt.n))
                if r2 is not None and isinstance(r2.ty, SeqTy) and r2.ty.elem == lt.elem:
                    return result("dseq_concat", (seq(left, lt.elem, e.span), seq(r2, lt.elem, e.span)),
                                  lt.elem)
                l2 = self.coerce(left, SeqTy(rt.elem, lt.n))
                if l2 is not None and isinstance(l2.ty, SeqTy) and l2.ty.elem == rt.elem:
                    return result("dseq_concat", (seq(l2, rt.elem, e.span), seq(right, rt.elem, e.span)),
                                  rt.elem)
            x = self.coerce(right, lt.elem)
            if x is not None:
                return result("dseq_append", (seq(left, lt.elem, e.span), x), lt.elem)
        if isinstance(rt, SeqTy):
            x = self.coerce(left, rt.elem)
            if x is not None:
                return result("dseq_prepend", (x, seq(right, rt.elem, e.span)), rt.elem)
        if isinstance(lt, SeqTy) and isinstance(rt, SeqTy):
            return self.err(e, e.span, f"cannot concatenate ('@') sequences of different element "
                                       f"types: {show(lt)} and {show(rt)}")
        if isinstance(lt, SeqTy) or isinstance(rt, SeqTy):
            s_ty, x_ty = (lt, rt) if isinstance(lt, SeqTy) else (rt, lt)
            return self.err(e, e.span, f"cannot {'append' if s_ty is lt else 'prepend'} ('@') a "
                                       f"value of type {show(x_ty)} to a sequence of {show(s_ty.elem)}")
        return self.err(e, e.span, f"'@' needs a sequence operand, not {show(lt)} and {show(rt)}")

    def power(self, e: A.BinOp) -> A.Expr:
        base = self.expr(e.left)
        n = const_int(e.right)
        if isinstance(base.ty, ErrTy):
            return self.err(e)
        if n is not None:
            if isinstance(base.ty, IntTy):
                base = int2real(base)
            if base.ty == REAL or (isinstance(base.ty, FieldTy) and base.ty.shape == ()):
                return A.Prim(e.span, "pow_int", (base,), (("n", n),), base.ty)
            return self.err(e, e.span, f"cannot raise {base.ty} to a power")
        exp = self.expr(e.right)
        if isinstance(exp.ty, ErrTy):
            return self.err(e)
        if isinstance(base.ty, FieldTy):
            return self.err(e, e.right.span, "a field can only be raised to a constant integer power")
        r = self.resolve(B.FUNCTIONS["pow"], [base, exp], e.span)
        if r is None:
            return self.err(e, e.span, f"cannot raise {base.ty} to the power {exp.ty}")
        return self.apply(e.span, r, [base, exp])

    def e_UnaryOp(self, e: A.UnaryOp) -> A.Expr:
        if e.op == "-" and isinstance(e.arg, (A.IntLit, A.RealLit)):
            lit = e.arg
            text = "-" + lit.text if isinstance(lit, A.RealLit) else ""
            neg = replace(lit, span=e.span, value=-lit.value)
            return self.expr(replace(neg, text=text) if text else neg)
        arg = self.expr(e.arg)
        if isinstance(arg.ty, ErrTy):
            return self.err(e)
        r = self.resolve(B.UNOPS[e.op], [arg], e.span)
        if r is None:
            what = "negate" if e.op == "-" else "apply '!' to"
            return self.err(e, e.span, f"cannot {what} {arg.ty}")
        return self.apply(e.span, r, [arg])

    def e_Norm(self, e: A.Norm) -> A.Expr:
        arg = self.expr(e.arg)
        if isinstance(arg.ty, ErrTy):
            return self.err(e)
        r = self.resolve(B.UNOPS["|"], [arg], e.span)
        if r is None:
            return self.err(e, e.span, f"cannot take the norm |x| of {arg.ty}")
        return self.apply(e.span, r, [arg])

    def e_Diff(self, e: A.Diff) -> A.Expr:
        arg = self.expr(e.arg)
        if isinstance(arg.ty, ErrTy):
            return self.err(e)
        if not isinstance(arg.ty, FieldTy):
            return self.err(e, e.span, f"cannot apply {e.op} to {arg.ty}: {e.op} needs a field "
                                       "(note ∇F(x) means (∇F)(x))")
        r = self.resolve(B.DIFFOPS[e.op], [arg], e.span)
        if r is None:
            if any(d.span == e.span for d in self.diags):
                return self.err(e)
            hint = " (use ∇⊗ for non-scalar fields)" if e.op == "∇" and arg.ty.shape else ""
            return self.err(e, e.span, f"cannot apply {e.op} to {arg.ty}{hint}")
        return self.apply(e.span, r, [arg])

    # ------------------------------------------------------------ calls and probes

    def e_Call(self, e: A.Call) -> A.Expr:
        f = e.func
        if isinstance(f, A.Var) and "#" not in f.name:
            b = self.scopes.lookup(f.name)
            if b is not None and b.kind == "func":
                return self.call_user(e, f.name)
            if b is not None and b.kind == "strand":
                self.check_args(e)
                return self.err(e, f.span, f"strand '{f.name}' cannot be called: create strands "
                                           "with 'new' or 'initially'")
            if b is None and (f.name in B.FUNCTIONS or f.name in B.SPECIAL):
                return self.call_builtin(e, f.name)
            if b is None and f.name not in B.KERNELS:
                self.check_args(e)
                if f.name == self.defining:
                    return self.err(e, f.span, f"function '{f.name}' cannot call itself "
                                               "(recursion is not supported)")
                return self.err(e, f.span, f"unknown function '{f.name}'")
        fe = self.expr(f)
        if isinstance(fe.ty, ErrTy):
            self.check_args(e)
            return self.err(e)
        if not isinstance(fe.ty, FieldTy):
            self.check_args(e)
            what = f"'{f.name}'" if isinstance(f, A.Var) else "this expression"
            return self.err(e, f.span, f"{what} has type {fe.ty} and cannot be called")
        return self.probe(e, fe)

    def check_args(self, e: A.Call) -> list[A.Expr]:
        return [self.expr(a) for a in e.args]

    def probe(self, e: A.Call, fe: A.Expr) -> A.Expr:
        fty = fe.ty
        assert isinstance(fty, FieldTy)
        want = REAL if fty.dim == 1 else TensorTy((fty.dim,))
        if len(e.args) != 1:
            self.check_args(e)
            return self.err(e, e.span, f"a probe of {fty} takes one position argument, "
                                       f"not {len(e.args)}")
        pos = self.expr(e.args[0])
        if isinstance(pos.ty, ErrTy):
            return self.err(e)
        cpos = self.coerce(pos, want)
        if cpos is None:
            return self.err(e, pos.span, f"probe of {fty} needs a {want} position, not {pos.ty}")
        return A.Probe(e.span, fe, cpos, TensorTy(fty.shape))

    def call_user(self, e: A.Call, name: str) -> A.Expr:
        info = self.funcs[name]
        if len(e.args) != len(info.params):
            self.check_args(e)
            return self.err(e, e.span, f"function '{name}' expects {len(info.params)} "
                                       f"argument{'s' if len(info.params) != 1 else ''} "
                                       f"but got {len(e.args)}")
        args = []
        for i, (a, pt) in enumerate(zip(e.args, info.params), 1):
            args.append(self.typed(a, pt, lambda got, i=i, pt=pt:
                                   f"argument {i} of function '{name}' must be {pt}, not {got}"))
        if any(isinstance(a.ty, ErrTy) for a in args) or isinstance(info.ret, ErrTy):
            return self.err(e)
        return A.FuncCall(e.span, name, tuple(args), info.ret)

    def call_builtin(self, e: A.Call, name: str) -> A.Expr:
        args = self.check_args(e)
        if any(isinstance(a.ty, ErrTy) for a in args):
            return self.err(e)
        if name == "inside":
            return self.inside(e, args)
        if name == "sphere":
            return self.sphere(e, args)
        sigs = B.FUNCTIONS[name]
        ar = B.arities(sigs)
        if len(args) not in ar:
            n = " or ".join(map(str, ar))
            return self.err(e, e.span, f"function '{name}' expects {n} argument"
                                       f"{'' if ar == [1] else 's'} but got {len(args)}")
        r = self.resolve(sigs, args, e.span)
        if r is None:
            if any(d.span == e.span for d in self.diags):
                return self.err(e)
            tys = ", ".join(show(a.ty) for a in args)
            return self.err(e, e.span, f"no matching overload of '{name}' for argument types ({tys})")
        if name in ("numActive", "numStrands", "numStable") and self.ctx.where in ("method", "state"):
            self.props.add("NeedsBSP")
        return self.apply(e.span, r, args)

    def inside(self, e: A.Call, args: list[A.Expr]) -> A.Expr:
        if len(args) != 2:
            return self.err(e, e.span, f"function 'inside' expects 2 arguments but got {len(args)}")
        pos, fld = args
        if not isinstance(fld.ty, FieldTy):
            return self.err(e, fld.span, f"the second argument of inside() must be a field, "
                                         f"not {fld.ty}")
        want = REAL if fld.ty.dim == 1 else TensorTy((fld.ty.dim,))
        cpos = self.coerce(pos, want)
        if cpos is None:
            return self.err(e, pos.span, f"inside() needs a {want} position for {fld.ty}, "
                                         f"not {pos.ty}")
        return A.Prim(e.span, "inside", (cpos, fld), (), BOOL)

    def sphere(self, e: A.Call, args: list[A.Expr]) -> A.Expr:
        s = self.strand
        if s is None or self.ctx.where not in ("method",):
            return self.err(e, e.span, "sphere() can only be used in a strand method")
        pos = s.state.get("pos")
        if pos not in (REAL, TensorTy((2,)), TensorTy((3,))):
            return self.err(e, e.span, f"sphere() needs a state variable named 'pos' of type "
                                       f"real, vec2 or vec3 in strand '{s.name}'")
        if len(args) not in (1, 2):
            return self.err(e, e.span, f"function 'sphere' expects 1 or 2 arguments but got "
                                       f"{len(args)}")
        out = []
        if len(args) == 2:
            c = self.coerce(args[0], pos)
            if c is None:
                return self.err(e, args[0].span, f"the centre of sphere() must be {pos} (the "
                                                 f"type of 'pos'), not {args[0].ty}")
            out.append(c)
        r = self.coerce(args[-1], REAL)
        if r is None:
            return self.err(e, args[-1].span, f"the radius of sphere() must be real, "
                                              f"not {args[-1].ty}")
        out.append(r)
        self.props.add("StrandCommunication")
        return A.Prim(e.span, "sphere", tuple(out), (), SeqTy(StrandTy(s.name), None))

    # ------------------------------------------------------------ indexing, selection

    def e_Index(self, e: A.Index) -> A.Expr:
        arg = self.expr(e.arg)
        t = arg.ty
        if isinstance(t, ErrTy):
            [self.expr(i) for i in e.indices if i is not None]
            return self.err(e)
        if isinstance(t, SeqTy):
            if len(e.indices) != 1 or e.indices[0] is None:
                return self.err(e, e.span, f"a sequence {t} takes a single index")
            return self.seq_index(e, arg, e.indices[0])
        if not isinstance(t, (TensorTy, FieldTy)):
            return self.err(e, e.span, f"cannot index a value of type {t}")
        if len(e.indices) != len(t.shape):
            n = len(t.shape)
            if n == 0:
                return self.err(e, e.span, f"cannot index a value of type {t}")
            return self.err(e, e.span, f"{t} needs {n} ind{'ex' if n == 1 else 'ices'} "
                                       f"but got {len(e.indices)}")
        consts: list[int | None] = []
        dyn: list[A.Expr] = []
        for j, i in enumerate(e.indices):
            if i is None:
                consts.append(None)
                continue
            ti = self.expr(i)
            if isinstance(ti.ty, ErrTy):
                return self.err(e)
            if not isinstance(ti.ty, IntTy):
                return self.err(e, i.span, f"an index must be an int, not {ti.ty}")
            v = ti.value if isinstance(ti, A.IntLit) else None
            if v is not None and not 0 <= v < t.shape[j]:
                return self.err(e, i.span, f"index {v} is out of range for {t} (valid: 0 to "
                                           f"{t.shape[j] - 1})")
            consts.append(v)
            dyn.append(ti)
        shape = tuple(d for d, i in zip(t.shape, e.indices) if i is None)
        rty: Type = TensorTy(shape) if isinstance(t, TensorTy) else FieldTy(t.k, t.dim, shape)
        if all(v is not None or i is None for v, i in zip(consts, e.indices)):
            return A.Prim(e.span, "index", (arg,), (("indices", tuple(consts)),), rty)
        if None in e.indices:
            return self.err(e, e.span, "non-constant index in a slice: slice indices must be "
                                       "integer constants")
        if isinstance(t, FieldTy):
            return self.err(e, e.span, "non-constant index of a field: field indices must be "
                                       "integer constants")
        return A.Prim(e.span, "index_dyn", (arg, *dyn), (), rty)

    def seq_index(self, e: A.Expr, seq: A.Expr, index: A.Expr) -> A.Expr:
        t = seq.ty
        assert isinstance(t, SeqTy)
        i = self.expr(index)
        if isinstance(i.ty, ErrTy):
            return self.err(e)
        if not isinstance(i.ty, IntTy):
            return self.err(e, index.span, f"a sequence index must be an int, not {i.ty}")
        if isinstance(i, A.IntLit) and t.n is not None and not 0 <= i.value < t.n:
            return self.err(e, index.span, f"index {i.value} is out of range for {t}")
        return A.Prim(e.span, "seq_index", (seq, i), (), t.elem)

    def e_SeqIndex(self, e: A.SeqIndex) -> A.Expr:
        seq = self.expr(e.seq)
        if isinstance(seq.ty, ErrTy):
            return self.err(e)
        if not isinstance(seq.ty, SeqTy):
            return self.err(e, e.span, f"'{{i}}' indexes sequences, not {seq.ty} (use [i])")
        return self.seq_index(e, seq, e.index)

    def e_Select(self, e: A.Select) -> A.Expr:
        if isinstance(e.arg, A.Var) and e.arg.name in self.strand_names \
                and self.scopes.lookup(e.arg.name) is not None \
                and self.scopes.lookup(e.arg.name).kind == "strand":
            return self.err(e, e.span, f"the strand set '{e.arg.name}.{e.field}' can only be the "
                                       "domain of a reduction such as 'sum { ... | P in S.all }'")
        arg = self.expr(e.arg)
        t = arg.ty
        if isinstance(t, ErrTy):
            return self.err(e)
        if not isinstance(t, StrandTy):
            return self.err(e, e.span, f"cannot select '.{e.field}' from a value of type {t}")
        info = self.strand
        if info is None or info.name != t.name or e.field not in info.state:
            return self.err(e, e.span, f"strand '{t.name}' has no state variable '{e.field}'")
        self.props.add("StrandCommunication")
        return A.Select(e.span, arg, e.field, info.state[e.field])  # type: ignore[arg-type]

    # ------------------------------------------------------------ compound values

    def e_Cond(self, e: A.Cond) -> A.Expr:
        c = self.expr(e.cond)
        then, other = self.expr(e.then), self.expr(e.other)
        if any(isinstance(x.ty, ErrTy) for x in (c, then, other)):
            return self.err(e)
        if not isinstance(c.ty, BoolTy):
            return self.err(e, e.cond.span, f"the condition of 'if ... else' must be bool, "
                                            f"not {c.ty}")
        t = self.unify(then, other)
        if t is None:
            return self.err(e, e.span, f"the branches of 'if ... else' have different types: "
                                       f"{then.ty} and {other.ty}")
        then, other, ty = t
        if not is_value_type(ty):
            return self.err(e, e.span, f"a conditional expression cannot have type {ty}")
        return A.Cond(e.span, c, then, other, ty)

    def unify(self, a: A.Expr, b: A.Expr) -> tuple[A.Expr, A.Expr, Type] | None:
        if a.ty == b.ty:
            return a, b, a.ty
        ca = self.coerce(a, b.ty)
        if ca is not None:
            return ca, b, b.ty
        cb = self.coerce(b, a.ty)
        if cb is not None:
            return a, cb, a.ty
        return None

    def e_TensorCons(self, e: A.TensorCons) -> A.Expr:
        elems = [self.expr(x) for x in e.elems]
        if any(isinstance(x.ty, ErrTy) for x in elems):
            return self.err(e)
        for x in elems:
            if not isinstance(x.ty, (IntTy, TensorTy, FieldTy)):
                return self.err(e, x.span, f"tensor elements must be numbers, tensors or fields, "
                                           f"not {x.ty}")
        fields = [x.ty for x in elems if isinstance(x.ty, FieldTy)]
        shapes = {x.ty.shape for x in elems if not isinstance(x.ty, IntTy)}
        if len(shapes) > 1 or (shapes and shapes != {()} and any(isinstance(x.ty, IntTy)
                                                                  for x in elems)):
            a = next(x for x in elems if x.ty != elems[0].ty)
            return self.err(e, a.span, f"tensor elements have different types: {elems[0].ty} "
                                       f"and {a.ty}")
        shape = shapes.pop() if shapes else ()
        out = [int2real(x) if isinstance(x.ty, IntTy) else x for x in elems]
        full = (len(out),) + shape
        if not fields:
            return A.TensorCons(e.span, tuple(out), TensorTy(full))
        dims = {f.dim for f in fields}
        if len(dims) != 1:
            return self.err(e, e.span, "tensor elements are fields of different dimensions")
        d = dims.pop()
        out = [x if isinstance(x.ty, FieldTy) else A.Prim(x.span, "lift", (x,), (("dim", d),),
                                                          FieldTy(None, d, shape)) for x in out]
        k = B._min_k([f.k for f in fields])
        return A.TensorCons(e.span, tuple(out), FieldTy(k, d, full))

    def e_SeqCons(self, e: A.SeqCons) -> A.Expr:
        if not e.elems:
            return self.err(e, e.span, "cannot infer the element type of the empty sequence '{}'")
        elems = [self.expr(x) for x in e.elems]
        if any(isinstance(x.ty, ErrTy) for x in elems):
            return self.err(e)
        ty = next((x.ty for x in elems if not isinstance(x.ty, IntTy)), INT)
        out = []
        for x in elems:
            c = self.coerce(x, ty)
            if c is None:
                return self.err(e, x.span, f"sequence elements have different types: {ty} and "
                                           f"{x.ty}")
            out.append(c)
        if not is_value_type(ty) and not isinstance(ty, StrandTy):
            return self.err(e, e.span, f"a sequence cannot hold values of type {ty}")
        return A.SeqCons(e.span, tuple(out), SeqTy(ty, len(out)))

    def e_StrandSet(self, e: A.StrandSet) -> A.Expr:
        return replace(e, ty=SeqTy(StrandTy(e.strand), None))

    # ------------------------------------------------------------ comprehensions

    def domain(self, d: A.Expr, where: str) -> tuple[A.Expr, Type | ErrTy]:
        """Typed iteration domain and its element type; `where` names the construct."""
        if isinstance(d, A.Select) and isinstance(d.arg, A.Var) and d.field in _STRAND_SETS:
            b = self.scopes.lookup(d.arg.name)
            if b is not None and b.kind == "strand":
                if self.ctx.where != "block" or self.ctx.method == "initialize":
                    self.error(d.span, f"{where} over the strand set '{d.arg.name}.{d.field}' is "
                                       "only allowed in the global update block")
                elif self.ctx.loops:
                    self.error(d.span, f"{where} over a strand set cannot be inside a loop")
                self.props.add("GlobalReduce")
                ty = SeqTy(StrandTy(d.arg.name), None)
                return A.StrandSet(d.span, d.arg.name, d.field, ty), StrandTy(d.arg.name)
        if isinstance(d, A.Range):
            lo, hi = self.expr(d.lo), self.expr(d.hi)
            for x in (lo, hi):
                if not isinstance(x.ty, (IntTy, ErrTy)):
                    self.error(x.span, f"range bounds must be int, not {x.ty}")
                    return self.err(d), ERR
            return A.Range(d.span, lo, hi, SeqTy(INT, None)), INT
        td = self.expr(d)
        if isinstance(td.ty, ErrTy):
            return td, ERR
        if not isinstance(td.ty, SeqTy):
            self.error(d.span, f"cannot iterate over a value of type {td.ty}")
            return self.err(td), ERR
        return td, td.ty.elem

    def e_Comprehension(self, e: A.Comprehension) -> A.Expr:
        what = f"'{e.red}'" if e.red else "a sequence comprehension"
        dom, elem = self.domain(e.domain, f"{what}")
        self.scopes.push()
        self.scopes.add(e.var, Binding("iter", elem, e.domain.span))
        body = self.expr(e.body)
        self.scopes.pop()
        if isinstance(elem, ErrTy) or isinstance(body.ty, ErrTy):
            return self.err(e)
        bt = body.ty
        if e.red == "":
            if not is_value_type(bt):
                return self.err(e, e.body.span, f"a sequence cannot hold values of type {bt}")
            ty: Type = SeqTy(bt, None)
        elif e.red in ("all", "exists"):
            if not isinstance(bt, BoolTy):
                return self.err(e, e.body.span, f"the body of '{e.red}' must be bool, not {bt}")
            ty = BOOL
        else:
            if bt not in (INT, REAL):
                return self.err(e, e.body.span, f"the body of '{e.red}' must be int or real, "
                                                f"not {bt}")
            if e.red == "mean" and bt == INT:
                body, bt = int2real(body), REAL
            ty = bt
        return A.Comprehension(e.span, e.red, body, e.var, dom, ty)


def to_dynamic(e: A.Expr) -> A.Expr:
    """A fixed sequence used where a dynamic one `T[]` is needed (reference-semantics 2:
    fixed -> dynamic, element-wise): an explicit `seq_to_dyn`."""
    assert isinstance(e.ty, SeqTy) and e.ty.n is not None
    if isinstance(e, A.SeqCons) and not e.elems:
        return replace(e, ty=SeqTy(e.ty.elem, None))
    return A.Prim(e.span, "seq_to_dyn", (e,), (), SeqTy(e.ty.elem, None))
