"""EIN operators for the typed tree's tensor and field Prims (docs/design.md table).

`ein_for(op, arg_types, attrs, result_type)` returns the EIN operator (from
dcc.ein.ops) that computes a Prim.  An op whose result is a field uses the
field form of the template; a tensor argument fed to a field parameter is
lifted to a constant field (composing with the identity operator, which
substitution lifts).  `field_images` lists the (image, kernel support) pairs a
field expression is built from, for `inside`.
"""

from __future__ import annotations

from fractions import Fraction

from dcc import ast as A
from dcc import ein as E
from dcc.diagnostics import CompileError, Diagnostic, Span
from dcc.ein import ops
from dcc.kernels import KERNELS
from dcc.types import FieldTy, TensorTy

Shape = tuple[int, ...]


def shape(t: object) -> Shape:
    if isinstance(t, TensorTy | FieldTy):
        return t.shape
    return ()


def _fd(t: object) -> int | None:
    return t.dim if isinstance(t, FieldTy) else None


def ein_for(op: str, arg_tys: list, attrs: dict, res_ty: object, span: Span) -> E.Ein:
    fd = _fd(res_ty)
    if fd is None and op in ("norm", "trace", "det") and arg_tys and isinstance(arg_tys[0], FieldTy):
        fd = arg_tys[0].dim
    s = [shape(t) for t in arg_tys]
    rs = shape(res_ty)
    match op:
        case "add":
            e = ops.add(rs, fd)
        case "sub":
            e = ops.sub(rs, fd)
        case "neg":
            e = ops.neg(rs, fd)
        case "mul":
            e = ops.mul(fd)
        case "scale":
            e = ops.scale(s[1], fd)
        case "div":
            e = ops.div_scalar(s[0], fd)
        case "modulate":
            e = ops.modulate(rs, fd)
        case "inner":
            e = ops.inner(s[0], s[1], fd)
        case "outer":
            e = ops.outer(s[0], s[1], fd)
        case "colon":
            e = ops.colon(s[0], s[1], fd)
        case "cross":
            e = ops.cross(s[0][0], fd)
        case "norm":
            e = ops.norm(s[0], fd)
        case "normalize":
            e = ops.normalize(s[0], fd)
        case "trace":
            e = ops.trace(s[0][0], fd)
        case "det":
            e = ops.det(s[0][0], fd)
        case "transpose":
            e = ops.transpose(s[0][0], s[0][1], fd)
        case "inv":
            if fd is not None:
                raise _unsupported(span, "inv of a field")
            e = inverse(s[0][0])
        case "pow_int":
            e = ops.pow_int(int(attrs["n"]), fd)
        case "fn1":
            e = ops.op1(str(attrs["fn"]), fd)
        case "clamp":
            e = clamp(s[0], s[1], s[2]) if fd is None else ops.clamp(rs, fd)
        case "lerp3":
            e = lerp3(rs, s[2])
        case "lerp5":
            e = lerp5(rs)
        case "clerp3":
            e = clerp(lerp3(rs, s[2]))
        case "clerp5":
            e = clerp(lerp5(rs))
        case "index":
            e = ops.select(s[0], tuple(attrs["indices"]), fd)
        case "identity":
            e = ops.identity(int(attrs["dim"]))
        case "zeros":
            e = ops.zeros(rs)
        case "field_cons":
            e = ops.cons(len(arg_tys), rs[1:], fd)
        case "coord":
            e = ops.coord(int(attrs["dim"]))
        case "conv":
            e = ops.conv(res_ty.dim, rs)
        case "grad":
            e = ops.grad(arg_tys[0].dim)
        case "diff_outer":
            e = ops.diff_outer(arg_tys[0].dim, s[0])
        case "divergence":
            e = ops.divergence(arg_tys[0].dim, s[0])
        case "curl":
            e = ops.curl(arg_tys[0].dim)
        case "lift":
            e = ops.lift(s[0], res_ty.dim)
        case "probe":
            e = ops.probe(arg_tys[0].dim, rs)
        case _:
            raise _unsupported(span, f"the operator '{op}'")
    return _lift_tensor_args(e, arg_tys)


def _lift_tensor_args(e: E.Ein, arg_tys: list) -> E.Ein:
    """Tensor arguments fed to field parameters become constant fields."""
    for i in reversed(range(min(len(e.params), len(arg_tys)))):
        if isinstance(e.params[i], E.FldParam) and isinstance(arg_tys[i], TensorTy):
            e = E.substitute(e, i, ops.param(arg_tys[i].shape))
    return e


def _unsupported(span: Span, what: str) -> CompileError:
    return CompileError(Diagnostic(span, f"{what} is not supported by dcc's back end yet", "error", "E900"))


# ---------------------------------------------------------------- extra templates


def _alpha(n: int, start: int = 0) -> tuple:
    return tuple(E.V(start + i) for i in range(n))


def clamp(lo: Shape, hi: Shape, x: Shape) -> E.Ein:
    """clamp(lo, hi, x) element-wise; lo, hi scalars or of x's shape."""
    a = _alpha(len(x))
    body = E.Clamp(E.Tensor(0, a if lo else ()), E.Tensor(1, a if hi else ()), E.Tensor(2, a))
    return E.Ein((E.TenParam(lo), E.TenParam(hi), E.TenParam(x)), x, body)


def lerp3(sh: Shape, t_shape: Shape) -> E.Ein:
    """lerp(a, b, t) = a + t(b − a)."""
    a = _alpha(len(sh))
    t = E.Tensor(2, a if t_shape else ())
    body = E.Add((E.Tensor(0, a), E.Prod((t, E.Sub(E.Tensor(1, a), E.Tensor(0, a))))))
    return E.Ein((E.TenParam(sh), E.TenParam(sh), E.TenParam(t_shape)), sh, body)


def lerp5(sh: Shape) -> E.Ein:
    """lerp(a, b, x0, x, x1) = a + ((x − x0)/(x1 − x0))(b − a)."""
    a = _alpha(len(sh))
    frac = E.Div(E.Sub(E.Tensor(3, ()), E.Tensor(2, ())), E.Sub(E.Tensor(4, ()), E.Tensor(2, ())))
    body = E.Add((E.Tensor(0, a), E.Prod((frac, E.Sub(E.Tensor(1, a), E.Tensor(0, a))))))
    params = (E.TenParam(sh), E.TenParam(sh), E.TenParam(()), E.TenParam(()), E.TenParam(()))
    return E.Ein(params, sh, body)


def clerp(lerp: E.Ein) -> E.Ein:
    """clerp: the lerp, then clamped element-wise to [a, b] (clamp(a, b, lerp(...)),
    so a NaN passes through, as clamp does)."""
    a = _alpha(len(lerp.shape))
    return E.Ein(lerp.params, lerp.shape, E.Clamp(E.Tensor(0, a), E.Tensor(1, a), lerp.body))


def inverse(d: int) -> E.Ein:
    """adj(A)/det A with the adjugate from cofactors: 2×2 adj_ij = ε_im ε_jn A_nm,
    3×3 adj_ij = ½ ε_imn ε_jpq A_pm A_qn, det by cofactor expansion along row 0.
    (The original's forms, (tr A·I − A)/det and Cayley–Hamilton, cancel badly when
    the eigenvalues differ widely in size: near a singular Hessian they lose every
    digit of the large block.)"""
    A_ = lambda i, j: E.Tensor(0, (i, j))  # noqa: E731
    i, j = E.V(0), E.V(1)
    if d == 2:
        m, n = E.V(2), E.V(3)
        adj = E.Sum(((2, 0, 1), (3, 0, 1)), E.Prod((E.Eps2(i, m), E.Eps2(j, n), A_(n, m))))
        det = E.Sub(E.Prod((A_(E.C(0), E.C(0)), A_(E.C(1), E.C(1)))),
                    E.Prod((A_(E.C(0), E.C(1)), A_(E.C(1), E.C(0)))))
        return E.Ein((E.TenParam((2, 2)),), (2, 2), E.Div(adj, det))
    m, n, p, q = (E.V(k) for k in (2, 3, 4, 5))
    adj = E.Prod((E.Const(Fraction(1, 2)),
                  E.Sum(((2, 0, 2), (3, 0, 2), (4, 0, 2), (5, 0, 2)),
                        E.Prod((E.Epsilon(i, m, n), E.Epsilon(j, p, q), A_(p, m), A_(q, n))))))
    det = E.Sum(((6, 0, 2), (7, 0, 2), (8, 0, 2)),
                E.Prod((E.Epsilon(E.V(6), E.V(7), E.V(8)), A_(E.C(0), E.V(6)),
                        A_(E.C(1), E.V(7)), A_(E.C(2), E.V(8)))))
    return E.Ein((E.TenParam((3, 3)),), (3, 3), E.Div(adj, det))


# ---------------------------------------------------------------- inside


def field_images(e: A.Expr, field_defs: dict[str, A.Expr]) -> tuple[tuple[str, int], ...]:
    """(image name, kernel support) for every convolution a field expression uses."""
    out: list[tuple[str, int]] = []

    def visit(x: object) -> None:
        match x:
            case A.Var(name=n) if n in field_defs:
                visit(field_defs[n])
            case A.Prim(op="conv", args=args):
                img = args[0] if not (args[0].ty is None) else args[1]
                kern = next((str(v) for k, v in x.attrs if k == "kernel"), None)
                if kern is None:
                    kv = next(a for a in args if isinstance(a, A.Var) and a.name in KERNELS)
                    kern = kv.name
                    img = next(a for a in args if a is not kv)
                out.append((_image_name(img, field_defs), KERNELS[kern].support))
            case A.Prim(args=args):
                for a in args:
                    visit(a)
            case A.Probe():
                pass
            case A.Cond(then=t, other=o):
                visit(t)
                visit(o)
            case A.TensorCons(elems=es):
                for a in es:
                    visit(a)
    visit(e)
    return tuple(dict.fromkeys(out))


def _image_name(e: A.Expr, field_defs: dict[str, A.Expr]) -> str:
    match e:
        case A.Var(name=n):
            return n
        case A.Prim(op="border", args=(inner,)):
            return _image_name(inner, field_defs)
    raise CompileError(Diagnostic(e.span, "convolution of an image expression is not supported", "error"))
