"""Diderot text of a generated program (tests/fuzz/gen.py): every compound expression
parenthesized, so the text's parse is the tree whatever the precedences."""

from __future__ import annotations

from .gen import KERNELS, Node, Program, Stmt

INFIX = {"add": "+", "sub": "-", "mul": "*", "scale": "*", "div": "/", "inner": "•", "outer": "⊗",
         "colon": ":", "cross": "×", "iadd": "+", "isub": "-", "imul": "*", "idiv": "/", "imod": "%",
         "rlt": "<", "rle": "<=", "rgt": ">", "rge": ">=", "ilt": "<", "ige": ">=", "ieq": "==",
         "ine": "!=", "and": "&&", "or": "||"}
CALL = {"normalize", "trace", "det", "inv", "transpose", "modulate", "clamp", "pow"}
DIFF = {"grad": "∇", "diff_outer": "∇⊗", "divergence": "∇•", "curl": "∇×"}


def real_lit(v: float) -> str:
    s = repr(float(v))
    return f"({s})" if v < 0 else s


def type_text(ty: tuple) -> str:
    if ty[0] in ("int", "bool"):
        return ty[0]
    shape = ty[1] if ty[0] == "t" else ty[2]
    if ty[0] == "f":
        return f"field#{ty[1]}(%d)[{','.join(map(str, shape))}]"
    return "real" if shape == () else f"tensor[{','.join(map(str, shape))}]"


def expr(n: Node | str | float, v2: bool = False) -> str:
    if isinstance(n, str):
        return n
    if isinstance(n, float):
        return real_lit(n)
    e = lambda a: expr(a, v2)
    a = n.args
    match n.op:
        case "real":
            return real_lit(n.attr("v"))
        case "int":
            v = n.attr("v")
            return f"({v})" if v < 0 else str(v)
        case "bool":
            return "true" if n.attr("v") else "false"
        case "var":
            return a[0]
        case "zeros":
            return "0.0" if n.ty[1] == () else f"zeros[{','.join(map(str, n.ty[1]))}]"
        case "identity":
            return f"identity[{n.ty[1][0]}]"
        case "cons":
            return "[" + ", ".join(e(x) for x in a) + "]"
        case "conv":
            return f"{n.attr('kernel')} ⊛ {a[0]}"
        case "neg" | "ineg":
            return f"(-{e(a[0])})"
        case "not":
            return f"(!{e(a[0])})"
        case "norm" | "iabs":       # |(|x|)|: `||` is the or-operator token
            x = e(a[0])
            return f"|({x})|" if x.startswith("|") or x.endswith("|") else f"|{x}|"
        case "cond":
            return f"({e(a[1])} if {e(a[0])} else {e(a[2])})"
        case "int2real":
            return f"real({e(a[0])})"
        case "pow_int":
            return f"({e(a[0])}^{n.attr('n')})"
        case "fn1" | "fn2":
            return f"{n.attr('fn')}(" + ", ".join(e(x) for x in a) + ")"
        case "imin" | "imax":
            return f"{n.op[1:]}({e(a[0])}, {e(a[1])})"
        case "lerp3" | "lerp5":
            return "lerp(" + ", ".join(e(x) for x in a) + ")"
        case "evals":
            return f"evals({e(a[0])}){_sub(n.attr('j'), v2)}"
        case "evecs_outer":
            ev = f"evecs({e(a[0])}){_sub(n.attr('j'), v2)}"
            return f"({ev} ⊗ {ev})"
        case "index":
            idx = ", ".join(":" if i is None else str(i) for i in n.attr("idx"))
            return f"({e(a[0])})[{idx}]"
        case "probe":
            return f"{a[0]}({e(a[1])})"
        case "inside":
            return f"inside({e(a[0])}, {a[1]})"
        case op if op in DIFF:
            return f"{DIFF[op]}{a[0]}"
        case "div" if n.ty[0] == "f":
            return f"({a[1]} / {e(a[0])})"
        case op if op in INFIX:
            return f"({e(a[0])} {INFIX[op]} {e(a[1])})"
        case op if op in CALL:
            return f"{op}(" + ", ".join(e(x) for x in a) + ")"
    raise ValueError(f"no text for {n.op}")


def _sub(j: int, v2: bool) -> str:
    return f"[{j}]" if v2 else f"{{{j}}}"


def stmts(body: list[Stmt], ind: str, v2: bool) -> list[str]:
    out = []
    for s in body:
        match s.kind:
            case "assign":
                out.append(f"{ind}{s.name} {s.op} {expr(s.expr, v2)};")
            case "if":
                out.append(f"{ind}if ({expr(s.expr, v2)}) {{")
                out += stmts(s.then, ind + "  ", v2)
                if s.other:
                    out.append(f"{ind}}} else {{")
                    out += stmts(s.other, ind + "  ", v2)
                out.append(f"{ind}}}")
            case kind:
                out.append(f"{ind}{kind};")
    return out


def position_text(p: Program) -> str:
    """World position of strand i: origin + Σ_a u_a(i)·dir_a, u_a a sine wave in index space."""
    terms = [_vec(p.origin, p.dim)]
    for a, (c, amp, f, ph) in enumerate(p.wave):
        lo, hi = 2.2, p.sizes[a] - 3.2
        u = f"({real_lit(lo)} + {real_lit(hi - lo)} * ({real_lit(c)} + {real_lit(amp)} * " \
            f"sin({real_lit(f)} * real(i) + {real_lit(ph)})))"
        terms.append(f"{u} * {_vec(p.directions[a], p.dim)}")
    return " + ".join(terms)


def _vec(v: list[float], d: int) -> str:
    return real_lit(v[0]) if d == 1 else "[" + ", ".join(real_lit(x) for x in v) + "]"


def program_text(p: Program) -> str:
    v2, d = p.version2, p.dim
    pos_ty = "real" if d == 1 else f"vec{d}"
    out = ["#version 2.0"] if v2 else []
    for im in p.images:
        out.append(f"input image({d})[{','.join(map(str, im.shape))}] {im.name} (\"{im.name}\");")
    for f in p.fields:
        _, k, shape, _ = f.node.ty
        out.append(f"field#{k}({d})[{','.join(map(str, shape))}] {f.name} = {expr(f.node, v2)};")
    for name, default, _ in p.inputs:
        out.append(f"input real {name} (\"{name}\") = {real_lit(default)};")
    if not p.grid:
        out.append(f"input {pos_ty}{{}} ipos (\"initial positions\");")
    params = "int i" if p.grid else f"int i, {pos_ty} p0"
    out.append(f"strand S({params}) {{")
    out.append(f"  {pos_ty} pos = {position_text(p) if p.grid else 'p0'};")
    for name, ty, init, is_out in p.state:
        t = type_text(ty) if ty[0] != "t" or ty[1] == () or len(ty[1]) == 2 else f"vec{ty[1][0]}"
        out.append(f"  {'output ' if is_out else ''}{t} {name} = {expr(init, v2)};")
    for meth, body in (("initialize", p.initialize), ("start", p.start), ("update", p.update),
                       ("stabilize", p.stabilize)):
        if body:
            out.append(f"  {meth} {{")
            out += stmts(body, "    ", v2)
            out.append("  }")
    out.append("}")
    if p.grid:
        out.append(f"create_array {{ S(i) | i in 0..{p.count - 1} }}" if v2
                   else f"initially [ S(i) | i in 0..{p.count - 1} ];")
    else:
        out.append("create_collection { S(i, ipos[i]) | i in 0..length(ipos)-1 }" if v2
                   else "initially { S(i, ipos{i}) | i in 0..length(ipos)-1 };")
    return "\n".join(out) + "\n"


__all__ = ["KERNELS", "program_text"]
