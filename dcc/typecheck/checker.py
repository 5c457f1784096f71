"""Declaration and statement checking (the typed tree's top half).

Names resolve in declaration order: inputs, globals and functions are
visible after their declaration; strand parameters in state initialisers and
methods; state variables (in order) in later initialisers and in methods;
locals until the end of their block.  Side conditions from
reference-semantics §1.2 are checked here: where `die`, `new`, `stabilize`,
`continue` and `return` may appear, who may assign what, value types for
state and outputs, at least one output, every path of a block-bodied
function returning.
"""

from __future__ import annotations

from dataclasses import replace

from dcc import ast as A
from dcc.diagnostics import CompileError, Diagnostic, Span
from dcc.typecheck import basis as B
from dcc.typecheck.cfield import check_cfield
from dcc.typecheck.env import ERR, Binding, Ctx, ErrTy, FuncInfo, Scopes, StrandInfo
from dcc.typecheck.exprs import ExprChecker
from dcc.types import (
    BOOL,
    INT,
    REAL,
    STRING,
    FieldTy,
    ImageTy,
    KernelTy,
    SeqTy,
    StrandTy,
    TensorTy,
    Type,
    is_value_type,
)

_SIMPLE = {"bool": BOOL, "int": INT, "string": STRING}
_KIND_WORDS = {"input": "input", "global": "global", "state": "state variable",
               "param": "parameter", "local": "variable", "iter": "iteration variable",
               "func": "function", "strand": "strand"}


def returns(s: A.Stmt) -> bool:
    """Does every path through `s` end in a return?"""
    match s:
        case A.Return():
            return True
        case A.Block(stmts=ss):
            return any(returns(x) for x in ss)
        case A.If(then=t, other=o):
            return o is not None and returns(t) and returns(o)
    return False


def closing(span: Span) -> Span:
    return Span(span.end_line, max(1, span.end_col - 1), span.end_line, span.end_col)


class Checker(ExprChecker):
    def __init__(self, prog: A.Program):
        self.prog = prog
        self.diags: list[Diagnostic] = []
        self.scopes = Scopes()
        self.ctx = Ctx()
        self.funcs: dict[str, FuncInfo] = {}
        self.strand: StrandInfo | None = None
        self.strand_names: set[str] = set()
        self.props: set[str] = set()
        self.defining = ""
        self.kernel_alias: dict[str, str] = {}
        self.new_spans: list[Span] = []
        self.die_spans: list[Span] = []      # `die` (and global `die`): not in a grid program

    # ------------------------------------------------------------ types

    def type_of(self, te: A.TypeExpr, what: str = "") -> Type | ErrTy:
        if te.seq is not None:
            assert te.elem is not None
            elem = self.type_of(te.elem, what)
            if isinstance(elem, ErrTy):
                return ERR
            if not (is_value_type(elem) or isinstance(elem, StrandTy)):
                self.error(te.span, f"a sequence cannot hold values of type {elem}")
                return ERR
            return SeqTy(elem, te.seq[1] if te.seq[0] == "fixed" else None)
        name = te.name
        if name in _SIMPLE:
            return _SIMPLE[name]
        if name in ("real", "vec2", "vec3", "vec4", "mat2", "mat3", "mat4", "tensor"):
            if te.shape is None:
                self.error(te.span, "a bare 'tensor' type is only allowed as a function's "
                                    "return type")
                return ERR
            return self.shape_ok(te, te.shape) and TensorTy(te.shape) or ERR
        if name == "field":
            if te.dim not in (1, 2, 3):
                self.error(te.span, f"field dimension must be 1, 2 or 3, not {te.dim}")
                return ERR
            return self.shape_ok(te, te.shape) and FieldTy(te.k, te.dim, te.shape) or ERR
        if name == "image":
            if te.dim not in (1, 2, 3):
                self.error(te.span, f"image dimension must be 1, 2 or 3, not {te.dim}")
                return ERR
            return self.shape_ok(te, te.shape) and ImageTy(te.dim, te.shape) or ERR
        if name == "kernel":
            return KernelTy(te.k or 0)
        b = self.scopes.lookup(name)
        if b is not None and b.kind == "strand":
            return StrandTy(name)
        self.error(te.span, f"unknown type '{name}'")
        return ERR

    def shape_ok(self, te: A.TypeExpr, shape: tuple[int, ...] | None) -> bool:
        if shape and any(d < 2 for d in shape):
            self.error(te.span, "tensor dimensions must be at least 2")
            return False
        return True

    # ------------------------------------------------------------ names

    def declare(self, name: str, kind: str, ty: Type | ErrTy, span: Span) -> None:
        prev = self.scopes.local(name)
        if prev is not None:
            self.error(span, f"duplicate definition of '{name}' (previous definition at line "
                             f"{prev.span.line})")
            return
        self.scopes.add(name, Binding(kind, ty, span))

    # ------------------------------------------------------------ program

    def run(self) -> A.Program:
        decls = []
        for d in self.prog.decls:
            decls.append(getattr(self, "d_" + type(d).__name__)(d))
        strands = [d for d in decls if isinstance(d, A.StrandDecl)]
        inits = [d for d in decls if isinstance(d, A.Initially)]
        if not strands:
            self.error(self.end_span(), "the program has no strand definition")
        for s in strands[1:]:
            self.error(s.span, "only one strand definition is allowed")
        create = "'create_array' or 'create_collection'" if self.prog.version == "2.0" else "'initially'"
        if not inits and strands:
            self.error(self.end_span(), f"the program has no {create} (strand creation)")
        for i in inits[1:]:
            self.error(i.span, f"only one {create} is allowed")
        if inits and inits[0].kind == "array":
            grid, coll = (("create_array { ... }", "create_collection { ... }")
                          if self.prog.version == "2.0" else ("initially [ ... ]", "initially { ... }"))
            for sp in self.new_spans:
                self.error(sp, "'new' needs a strand collection: this program creates its strands as "
                               f"a grid ('{grid}'), whose shape is fixed; use '{coll}'")
            for sp in self.die_spans:
                self.error(sp, "'die' needs a strand collection: this program creates its strands as "
                               f"a grid ('{grid}'), where every strand has its place in the output; "
                               f"use '{coll}'")
        blocks: dict[str, A.GlobalBlock] = {}
        for g in (d for d in decls if isinstance(d, A.GlobalBlock)):
            if g.kind in blocks:
                self.error(g.span, f"duplicate global {g.kind} block")
            blocks[g.kind] = g
        if self.diags:
            self.diags.sort(key=lambda d: (d.span.line, d.span.col))
            raise CompileError(self.diags)
        return replace(self.prog, decls=tuple(decls), props=frozenset(self.props))

    def end_span(self) -> Span:
        s = self.prog.span
        return Span(s.end_line, s.end_col, s.end_line, s.end_col + 1) if s.line else Span(1, 1, 1, 2)

    # ------------------------------------------------------------ declarations

    def d_InputDecl(self, d: A.InputDecl) -> A.Decl:
        ty = self.type_of(d.type)
        if not isinstance(ty, ErrTy) and not (is_value_type(ty) or isinstance(ty, ImageTy)):
            self.error(d.type.span, f"input '{d.name}' cannot have type {ty}")
            ty = ERR
        default = None
        if d.default is not None:
            self.ctx = Ctx("global")
            default = self.typed(d.default, ty, lambda got: f"type mismatch in the default of "
                                                            f"input '{d.name}': expected {ty} but "
                                                            f"got {got}")
        self.props.add("HasInputs")
        self.declare(d.name, "input", ty, d.span)
        return replace(d, default=default, ty=ty)

    def d_GlobalDecl(self, d: A.GlobalDecl) -> A.Decl:
        if d.param is not None:
            return check_cfield(self, d)
        ty = self.type_of(d.type)
        init = None
        if d.init is None:
            if isinstance(ty, (FieldTy, ImageTy, KernelTy)) or d.is_const:
                self.error(d.span, f"'{d.name}' must be initialized")
        else:
            self.ctx = Ctx("global")
            init = self.typed(d.init, ty, lambda got: f"type mismatch in initialization of "
                                                      f"'{d.name}': expected {ty} but got {got}")
        if isinstance(ty, StrandTy):
            self.error(d.type.span, f"global '{d.name}' cannot have strand type {ty}")
        if isinstance(ty, KernelTy) and init is not None:
            self.kernel_alias[d.name] = self.kernel_name(init)
        self.declare(d.name, "global", ty, d.span)
        if d.is_const:
            b = self.scopes.local(d.name)
            if b is not None:
                self.scopes.add(d.name, replace(b, const=True))
        return replace(d, init=init, ty=ty)

    def params(self, ps: tuple[A.Param, ...], what: str) -> tuple[A.Param, ...]:
        out = []
        for p in ps:
            ty = self.type_of(p.type)
            if not isinstance(ty, ErrTy) and not is_value_type(ty):
                self.error(p.type.span, f"parameter '{p.name}' of {what} must have a value type, "
                                        f"not {ty}")
                ty = ERR
            self.declare(p.name, "param", ty, p.span)
            out.append(replace(p, ty=ty))
        return tuple(out)

    def d_FuncDecl(self, d: A.FuncDecl) -> A.Decl:
        infer = d.ret.name == "tensor" and d.ret.shape is None
        ret: Type | ErrTy | None = None if infer else self.type_of(d.ret)
        if ret is not None and not isinstance(ret, ErrTy) and not is_value_type(ret):
            self.error(d.ret.span, f"function '{d.name}' cannot return {ret}")
            ret = ERR
        self.scopes.push()
        params = self.params(d.params, f"function '{d.name}'")
        self.ctx = Ctx("function", func=d.name, ret=ret)
        self.defining = d.name
        if isinstance(d.body, A.Block):
            body: A.Expr | A.Block = self.block(d.body, push=False)
            if not returns(body):
                self.error(closing(d.body.span), f"missing return in function '{d.name}': not "
                                                 "every path returns a value")
            if infer:
                ret = self.infer_ret(d, self.ctx.returns)
        else:
            if infer:
                body = self.expr(d.body)
                ret = self.infer_ret(d, [body.ty])
            else:
                body = self.typed(d.body, ret, lambda got: f"return type mismatch in function "
                                                           f"'{d.name}': expected {ret} but got {got}")
        self.defining = ""
        self.scopes.pop()
        self.ctx = Ctx()
        assert ret is not None
        self.declare(d.name, "func", ret, d.span)
        if self.scopes.local(d.name) is not None and d.name not in self.funcs:
            self.funcs[d.name] = FuncInfo(tuple(p.ty for p in params), ret)
        return replace(d, params=params, body=body, ty=ret)

    def infer_ret(self, d: A.FuncDecl, tys: list) -> Type | ErrTy:
        tys = [t for t in tys if not isinstance(t, ErrTy)]
        if not tys:
            return ERR
        t = tys[0]
        if t == INT:
            t = REAL
        if not isinstance(t, TensorTy):
            self.error(d.ret.span, f"function '{d.name}' is declared to return a tensor but "
                                   f"returns {t}")
            return ERR
        for other in tys[1:]:
            if other != t and not (other == INT and t == REAL):
                self.error(d.ret.span, f"function '{d.name}' returns both {t} and {other}")
                return ERR
        return t

    def d_StrandDecl(self, d: A.StrandDecl) -> A.Decl:
        self.declare(d.name, "strand", StrandTy(d.name), d.span)
        self.strand_names.add(d.name)
        self.scopes.push()
        params = self.params(d.params, f"strand '{d.name}'")
        info = StrandInfo(d.name, tuple(p.ty for p in params))
        self.strand = info
        state = []
        for s in d.state:
            ty = self.type_of(s.type)
            if not isinstance(ty, ErrTy) and not is_value_type(ty):
                what = "output variable" if s.output else "state variable"
                self.error(s.type.span, f"{what} '{s.name}' must have a value type, not {ty}")
                ty = ERR
            init = None
            if s.init is not None:
                self.ctx = Ctx("state")
                init = self.typed(s.init, ty, lambda got, s=s, ty=ty: f"type mismatch in "
                                  f"initialization of '{s.name}': expected {ty} but got {got}")
            self.declare(s.name, "state", ty, s.span)
            info.state.setdefault(s.name, ty)
            state.append(replace(s, init=init, ty=ty))
        if not any(s.output for s in d.state):
            self.error(Span(d.span.line, d.span.col, d.span.line, d.span.col + 6),
                       f"strand '{d.name}' has no output variable (mark a state variable "
                       "'output')")
        methods = []
        seen: set[str] = set()
        for m in d.methods:
            if m.name in seen:
                self.error(m.span, f"duplicate '{m.name}' method in strand '{d.name}'")
            seen.add(m.name)
            if m.name == "start":
                self.props.add("HasStartMethod")
            self.ctx = Ctx("method", method=m.name)
            methods.append(replace(m, body=self.block(m.body)))
        self.ctx = Ctx()
        self.scopes.pop()
        return replace(d, params=params, state=tuple(state), methods=tuple(methods))

    def d_Initially(self, d: A.Initially) -> A.Decl:
        self.ctx = Ctx("initially")
        self.scopes.push()
        iters = []
        for it in d.iters:
            lo, hi = self.int_expr(it.lo, "range bound"), self.int_expr(it.hi, "range bound")
            self.declare(it.var, "iter", INT, it.span)
            iters.append(replace(it, lo=lo, hi=hi))
        args = self.strand_args(d.span, d.strand, d.args, "initially")
        self.scopes.pop()
        self.ctx = Ctx()
        if d.kind == "array":
            self.props.add("StrandArray")
        return replace(d, args=args, iters=tuple(iters))

    def strand_args(self, span: Span, name: str, args: tuple, what: str) -> tuple:
        b = self.scopes.lookup(name)
        if b is None or b.kind != "strand":
            self.error(span, f"unknown strand '{name}'")
            return tuple(self.expr(a) for a in args)
        info = self.strand
        assert info is not None
        if len(args) != len(info.params):
            self.error(span, f"strand '{name}' expects {len(info.params)} argument"
                             f"{'s' if len(info.params) != 1 else ''} but got {len(args)}")
            return tuple(self.expr(a) for a in args)
        return tuple(self.typed(a, pt, lambda got, i=i, pt=pt: f"argument {i} of strand "
                                f"'{name}' must be {pt}, not {got}")
                     for i, (a, pt) in enumerate(zip(args, info.params), 1))

    def int_expr(self, e: A.Expr, what: str) -> A.Expr:
        te = self.expr(e)
        if not isinstance(te.ty, (ErrTy, type(INT))):
            return self.err(te, te.span, f"{what} must be an int, not {te.ty}")
        return te

    def d_GlobalBlock(self, d: A.GlobalBlock) -> A.Decl:
        self.ctx = Ctx("block", method=d.kind)
        if d.kind == "update":
            self.props.add("GlobalUpdate")
        body = self.block(d.body)
        self.ctx = Ctx()
        return replace(d, body=body)

    # ------------------------------------------------------------ statements

    def block(self, b: A.Block, push: bool = True) -> A.Block:
        if push:
            self.scopes.push()
        out = tuple(self.stmt(s) for s in b.stmts)
        if push:
            self.scopes.pop()
        return replace(b, stmts=out)

    def stmt(self, s: A.Stmt) -> A.Stmt:
        return getattr(self, "s_" + type(s).__name__)(s)

    def s_Block(self, s: A.Block) -> A.Stmt:
        return self.block(s)

    def s_VarDecl(self, s: A.VarDecl) -> A.Stmt:
        ty = self.type_of(s.type)
        if isinstance(ty, StrandTy):
            self.error(s.type.span, f"variable '{s.name}' cannot have strand type {ty}")
            ty = ERR
        init = None
        if s.init is not None:
            init = self.typed(s.init, ty, lambda got: f"type mismatch in initialization of "
                                                      f"'{s.name}': expected {ty} but got {got}")
        elif not isinstance(ty, ErrTy) and not is_value_type(ty):
            self.error(s.span, f"'{s.name}' must be initialized")
        self.declare(s.name, "local", ty, s.span)
        return replace(s, init=init, ty=ty)

    def s_Assign(self, s: A.Assign) -> A.Stmt:
        b = self.scopes.lookup(s.name)
        value = s.value
        if b is None:
            self.expr(value)
            self.error(Span(s.span.line, s.span.col, s.span.line, s.span.col + len(s.name)),
                       f"unknown variable '{s.name}'")
            return s
        if not self.assignable(s, b):
            self.expr(value)
            return s
        target = A.Var(Span(s.span.line, s.span.col, s.span.line, s.span.col + len(s.name)),
                       s.name, b.kind, b.ty)  # type: ignore[arg-type]
        what = lambda got: (f"type mismatch in assignment to '{s.name}': expected {b.ty} but "
                            f"got {got}")
        if s.op == "=":
            return replace(s, value=self.typed(value, b.ty, what))
        rhs = self.expr(value)
        if isinstance(rhs.ty, ErrTy) or isinstance(b.ty, ErrTy):
            return s
        op = s.op[0]
        r = self.resolve(B.BINOPS[op], [target, rhs], s.span)
        if r is None:
            self.error(s.span, f"cannot apply '{s.op}' to {b.ty} and {rhs.ty}")
            return s
        combined = self.apply(s.span, r, [target, rhs])
        out = self.coerce(combined, b.ty)
        if out is None:
            self.error(s.span, what(combined.ty))
            return s
        return A.Assign(s.span, s.name, "=", out)

    def assignable(self, s: A.Assign, b: Binding) -> bool:
        word = _KIND_WORDS.get(b.kind, b.kind)
        if isinstance(b.ty, (FieldTy, ImageTy, KernelTy)):
            self.error(s.span, f"cannot assign to {word} '{s.name}' of type {b.ty} (fields, "
                               "images and kernels are never assignable)")
            return False
        if b.kind in ("input", "global"):
            if b.const:
                self.error(s.span, f"cannot assign to constant '{s.name}'")
                return False
            if self.ctx.where != "block":
                self.error(s.span, f"cannot assign to {word} '{s.name}' outside the global block")
                return False
            return True
        if b.kind in ("param", "iter", "func", "strand"):
            self.error(s.span, f"cannot assign to {word} '{s.name}'")
            return False
        return True

    def s_If(self, s: A.If) -> A.Stmt:
        c = self.expr(s.cond)
        if not isinstance(c.ty, (ErrTy, type(BOOL))):
            self.error(s.cond.span, f"the condition of 'if' must be bool, not {c.ty}")
        then = self.scoped(s.then)
        other = self.scoped(s.other) if s.other is not None else None
        return replace(s, cond=c, then=then, other=other)

    def scoped(self, s: A.Stmt) -> A.Stmt:
        """A branch or loop body is a scope of its own even without braces."""
        self.scopes.push()
        out = self.stmt(s)
        self.scopes.pop()
        return out

    def s_Foreach(self, s: A.Foreach) -> A.Stmt:
        ty = self.type_of(s.type)
        dom, elem = self.domain(s.domain, "'foreach'")
        if not isinstance(ty, ErrTy) and not isinstance(elem, ErrTy) and ty != elem:
            self.error(s.type.span, f"foreach variable '{s.var}' is declared {ty} but the domain "
                                    f"holds {elem}")
        self.scopes.push()
        self.declare(s.var, "iter", ty, s.span)
        self.ctx.loops += 1
        body = self.scoped(s.body)
        self.ctx.loops -= 1
        self.scopes.pop()
        return replace(s, domain=dom, body=body)

    def in_update(self) -> bool:
        return self.ctx.where == "method" and self.ctx.method in ("update", "start")

    def in_global_update(self) -> bool:
        return self.ctx.where == "block" and self.ctx.method in ("update", "start")

    def s_Stabilize(self, s: A.Stabilize) -> A.Stmt:
        if self.in_global_update():
            self.props.add("StabilizeAll")
        elif not self.in_update():
            self.error(s.span, "'stabilize' is only allowed in a strand's update method or the "
                               "global update block")
        return s

    def s_Die(self, s: A.Die) -> A.Stmt:
        if self.in_global_update() or self.in_update():
            self.die_spans.append(Span(s.span.line, s.span.col, s.span.line, s.span.col + 3))
        if self.in_global_update():
            self.props.add("KillAll")
        elif self.in_update():
            self.props.add("StrandsMayDie")
        else:
            self.error(s.span, "'die' is only allowed in a strand's update method (or the global "
                               "update block)")
        return s

    def s_Continue(self, s: A.Continue) -> A.Stmt:
        if self.ctx.method != "update" or self.ctx.where not in ("method", "block"):
            self.error(s.span, "'continue' is only allowed in a strand's update method or the "
                               "global update block")
        return s

    def s_Return(self, s: A.Return) -> A.Stmt:
        if self.ctx.where != "function":
            self.expr(s.value)
            self.error(s.span, "'return' is only allowed in a function body")
            return s
        if self.ctx.ret is None:
            v = self.expr(s.value)
            self.ctx.returns.append(v.ty)
            return replace(s, value=v)
        ret, name = self.ctx.ret, self.ctx.func
        return replace(s, value=self.typed(s.value, ret, lambda got: f"return type mismatch in "
                                           f"function '{name}': expected {ret} but got {got}"))

    def s_New(self, s: A.New) -> A.Stmt:
        if not self.in_update():
            self.error(s.span, "'new' is only allowed in a strand's update method")
        self.props.add("NewStrands")
        self.new_spans.append(Span(s.span.line, s.span.col, s.span.line, s.span.col + 3))
        return replace(s, args=self.strand_args(s.span, s.strand, s.args, "new"))

    def s_Print(self, s: A.Print) -> A.Stmt:
        args = []
        for a in s.args:
            t = self.expr(a)
            if not isinstance(t.ty, ErrTy) and not is_value_type(t.ty):
                self.error(a.span, f"cannot print a value of type {t.ty}")
            args.append(t)
        return replace(s, args=tuple(args))

