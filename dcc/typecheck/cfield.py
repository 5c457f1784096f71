"""Closed-form field functions (Diderot 2.0): `field#k(d)[σ] F(vecd x) = e;`
(or `F(x) = e;`, the original compiler's spelling, x of type vecd, real when d = 1).

The declaration is a global field F whose value at x is the tensor expression
e (type tensor[σ]); `#k` omitted means infinitely differentiable.  e may use its
parameter, globals, inputs and constants (evaluated per probe), never strand
state.  Its derivatives are symbolic (the EIN derivative rules on the position
field, dcc/ein/derivative.py), so every operation e applies to a value that
depends on x must be one EIN can differentiate: the tensor algebra, `^` with a
constant int and sqrt, exp, sin, cos, tan, asin, acos, atan, abs, sgn.

`check_cfield` returns the typed GlobalDecl: `ty` the field type, `param` typed,
`init` the typed body (tensor-typed; the back end reads it as a field of x).
"""

from __future__ import annotations

from dataclasses import replace

from dcc import ast as A
from dcc.ein.terms import OP1_FUNCS
from dcc.typecheck.env import ERR, Ctx, ErrTy
from dcc.types import REAL, FieldTy, TensorTy

# typed-tree ops with a field form that the EIN rules differentiate
DIFFERENTIABLE = frozenset({
    "add", "sub", "neg", "mul", "scale", "div", "inner", "outer", "colon", "cross", "norm",
    "normalize", "trace", "det", "transpose", "modulate", "pow_int", "index", "int2real",
})
_NAMES = {"fn1": None, "fn2": None, "pow": "'^' with a real exponent", "inv": "inv",
          "lerp3": "lerp", "lerp5": "lerp", "clamp": "clamp", "evals": "evals", "evecs": "evecs"}


def has_field_form(op: str, attrs: dict) -> bool:
    """Whether the typed-tree op, applied to a value depending on x, is differentiable."""
    return op in DIFFERENTIABLE or (op == "fn1" and str(attrs.get("fn")) in OP1_FUNCS)


def check_cfield(ck, d: A.GlobalDecl) -> A.GlobalDecl:
    """Type-check a closed-form field function declaration (ck: the Checker)."""
    assert d.param is not None and d.init is not None
    if ck.prog.version != "2.0":
        ck.error(d.param.span, f"closed-form field function '{d.name}' needs Diderot 2.0: "
                               "put '#version 2.0' on the program's first line")
    ty = ck.type_of(d.type)
    if not isinstance(ty, FieldTy | ErrTy):
        ck.error(d.type.span, f"closed-form function '{d.name}' must have a field type "
                              f"(field#k(d)[shape]), not {ty}")
        ty = ERR
    want = (REAL if ty.dim == 1 else TensorTy((ty.dim,))) if isinstance(ty, FieldTy) else ERR
    pty = want if d.param.type is None else ck.type_of(d.param.type)   # F(x): implied
    if isinstance(ty, FieldTy) and not isinstance(pty, ErrTy) and pty != want:
        ck.error(d.param.type.span, f"the parameter '{d.param.name}' of {ty.dim}-D field "
                                    f"'{d.name}' must have type {want}, not {pty}")
        pty = ERR
    param = replace(d.param, ty=pty)
    body = d.init
    state = _state_names(ck.prog)
    bad = [v for v in _ast_nodes(d.init) if isinstance(v, A.Var) and v.name in state
           and v.name != d.param.name and ck.scopes.lookup(v.name) is None]
    if bad:
        ck.error(bad[0].span, f"closed-form field '{d.name}' cannot use strand state "
                              f"'{bad[0].name}': its expression may use only its parameter "
                              f"'{d.param.name}', globals, inputs and constants")
        body = replace(d.init, ty=ERR)  # type: ignore[arg-type]
    elif isinstance(ty, FieldTy) and not isinstance(pty, ErrTy):
        ck.scopes.push()
        ck.declare(param.name, "param", pty, param.span)
        ck.ctx = Ctx("global")
        ck.defining = d.name
        want_ty = TensorTy(ty.shape)
        body = ck.typed(d.init, want_ty, lambda got: f"type mismatch in closed-form field "
                                                     f"'{d.name}': its expression must be "
                                                     f"{want_ty} but is {got}")
        ck.defining = ""
        ck.scopes.pop()
        ck.ctx = Ctx()
        if not isinstance(body.ty, ErrTy):
            _check_differentiable(ck, d.name, param.name, body)
    ck.declare(d.name, "global", ty, d.span)
    return replace(d, param=param, init=body, ty=ty)


def _ast_nodes(node: object):
    """Every AST node under node (pre-order), node included."""
    stack = [node]
    while stack:
        n = stack.pop()
        if isinstance(n, tuple):
            stack.extend(reversed(n))
        elif hasattr(n, "__dataclass_fields__"):
            yield n
            stack.extend(reversed([getattr(n, f) for f in n.__dataclass_fields__
                                   if f not in ("span", "ty")]))


def _state_names(prog: A.Program) -> set[str]:
    """Names of the strands' state variables and parameters."""
    out: set[str] = set()
    for s in prog.decls:
        if isinstance(s, A.StrandDecl):
            out |= {v.name for v in s.state} | {p.name for p in s.params}
    return out


def _check_differentiable(ck, fname: str, x: str, body: A.Expr) -> None:
    """One diagnostic at the first (innermost) operation on a value depending on x
    that has no symbolic derivative."""
    def depends(e: object) -> bool:
        match e:
            case A.Var(name=n):
                return n == x
            case A.Prim(args=args) | A.FuncCall(args=args):
                return any(depends(a) for a in args)
            case A.Probe(field=f, pos=p):
                return depends(f) or depends(p)
            case A.Cond(cond=c, then=t, other=o):
                return depends(c) or depends(t) or depends(o)
            case A.TensorCons(elems=es):
                return any(depends(a) for a in es)
        return False

    def visit(e: object) -> bool:
        """False (after one diagnostic) where e is not differentiable."""
        if not all(visit(c) for c in _children(e)):
            return False
        if not depends(e) or isinstance(e, A.Var | A.TensorCons):
            return True
        what = _what(e, ck.prog)
        if what is None:
            return True
        if isinstance(e, A.FuncCall):
            ck.error(e.span, f"closed-form field '{fname}': function '{e.name}' has a block body; "
                             f"only functions defined as '= expression;' can be applied to a value "
                             f"that depends on '{x}'")
        else:
            ck.error(e.span, f"closed-form field '{fname}': {what} of a value that depends on "
                             f"'{x}' cannot be differentiated symbolically")
        return False

    visit(body)


def _children(e: object) -> list:
    match e:
        case A.Prim(args=args) | A.FuncCall(args=args):
            return list(args)
        case A.Probe(field=f, pos=p):
            return [f, p]
        case A.Cond(cond=c, then=t, other=o):
            return [c, t, o]
        case A.TensorCons(elems=es):
            return list(es)
    return []


def _what(e: object, prog: A.Program) -> str | None:
    """How a diagnostic names e when it is not differentiable, None when it is."""
    match e:
        case A.Prim(op=op, attrs=attrs) if has_field_form(op, dict(attrs)):
            return None
        case A.Prim(op="fn1" | "fn2", attrs=attrs):
            return f"'{dict(attrs).get('fn')}'"
        case A.Prim(op=op) if op[1:] in ("lt", "le", "gt", "ge", "eq", "ne"):
            return "a comparison"
        case A.Prim(op=op):
            return _NAMES.get(op) or f"'{op}'"
        case A.FuncCall(name=n):      # inlined: its expression body is checked when translated
            fd = next((f for f in prog.decls if isinstance(f, A.FuncDecl) and f.name == n), None)
            return "a block" if fd is None or isinstance(fd.body, A.Block) else None
        case A.Probe():
            return "a probe"
        case A.Cond():
            return "a conditional expression"
    return "this expression"
