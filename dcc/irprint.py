"""Readable dumps of HighIR, MidIR and LowIR (`--print-ir text|unicode|latex`).

One printer serves every stage: statements print as `tN = op(args) [attrs]`,
EIN operators in index notation through dcc.ein's printers (ASCII, Unicode
with Σ δ ε ∂/∂x ⊛, or LaTeX).  The LaTeX form is a complete document body
(an `alltt` listing with each EIN as display math), suitable for Appendix C
style figures.
"""

from __future__ import annotations

from dcc import ein as E
from dcc import ir
from dcc.ein import printer as P


def _ein_text(e: E.Ein, style: str) -> str:
    if style == "latex":
        return P.to_latex(e)
    if style == "unicode":
        return P.to_unicode(e)
    return P.to_text(e)


def _attrs(s: ir.Let, style: str) -> str:
    parts = []
    for k, v in s.attrs:
        if k == "ein":
            continue
        if k == "facts":
            v = "{" + ", ".join(f"inside(t{p}, {img}, s={sup})" for p, img, sup in sorted(v)) + "}"
        parts.append(f"{k}={v}")
    return f" [{', '.join(parts)}]" if parts else ""


def _readable(s: ir.Let, style: str, defs: dict) -> str | None:
    """Operator notation (dcc.ein.readable) of an EIN over probes of image fields,
    the fields named after their images; None when it has no probe or no such form."""
    from dcc.ein.readable import readable
    from dcc.ein.traverse import walk
    e: E.Ein = s.attr("ein")
    if style == "text" or not any(isinstance(t, E.Probe) for t in walk(e.body)):
        return None
    names = {}
    for i, (p, a) in enumerate(zip(e.params, s.args)):
        d = defs.get(a)
        if isinstance(p, E.ImgParam) and isinstance(d, ir.GetSlot):
            names[i] = d.slot.name
    return readable(e, names, latex=style == "latex")


def _ty(ty: object) -> str:
    """A type as text; LowIR's own types (wreal, rarray of n, vec of n) as `wreal`, `rarray[n]`."""
    if isinstance(ty, tuple):
        return ty[0] + "".join(f"[{x}]" for x in ty[1:])
    return str(ty)


def _stmt(s: ir.Stmt, style: str, pad: str, out: list[str], defs: dict | None = None) -> None:
    match s:
        case ir.Let(dst=d, op="ein"):
            args = ", ".join(map(str, s.args))
            out.append(f"{pad}{d} : {_ty(d.ty)} = ein({args}){_attrs(s, style)}")
            text = _ein_text(s.attr("ein"), style)
            if style == "latex":
                out.append(f"{pad}\\[ {text} \\]")
            else:
                out.append(f"{pad}    {text}")
            nice = _readable(s, style, defs or {})
            if nice is not None:
                out.append(f"{pad}\\[ t_{{{d.id}}} = {nice} \\]" if style == "latex" else f"{pad}  = {nice}")
        case ir.Let(dst=d):
            args = ", ".join(map(str, s.args))
            out.append(f"{pad}{d} : {_ty(d.ty)} = {s.op}({args}){_attrs(s, style)}")
        case ir.GetSlot(dst=d, slot=sl):
            out.append(f"{pad}{d} : {_ty(d.ty)} = {sl}")
        case ir.SetSlot(slot=sl, value=v):
            out.append(f"{pad}{sl} := {v}")
        case ir.If(cond=c, then=t, other=o, phis=phis):
            out.append(f"{pad}if {c} {{")
            for x in t:
                _stmt(x, style, pad + "  ", out, defs)
            out.append(f"{pad}}} else {{")
            for x in o:
                _stmt(x, style, pad + "  ", out, defs)
            out.append(f"{pad}}}")
            for p in phis:
                out.append(f"{pad}{p.dst} = phi({p.then}, {p.other})")
        case ir.Loop(var=v, lo=lo, hi=hi, body=b):
            out.append(f"{pad}for {v} in {lo}..{hi} {{")
            for x in b:
                _stmt(x, style, pad + "  ", out, defs)
            out.append(f"{pad}}}")
        case ir.StrandLoop(var=v, source=src, args=a, body=b):
            dom = f"sphere({', '.join(map(str, a))})" if src == "sphere" else src
            out.append(f"{pad}for {v} in {dom} {{")
            for x in b:
                _stmt(x, style, pad + "  ", out, defs)
            out.append(f"{pad}}}")
        case ir.New(args=a):
            out.append(f"{pad}new({', '.join(map(str, a))})")
        case ir.Action(kind=k):
            out.append(f"{pad}{k}")
        case ir.Exit(kind=k):
            out.append(f"{pad}{k}")
        case ir.Return(values=v):
            out.append(f"{pad}return ({', '.join(map(str, v))})")
        case ir.Print(args=a):
            out.append(f"{pad}print({', '.join(map(str, a))})")


def print_module(mod: ir.Module, style: str = "text") -> str:
    out: list[str] = []
    if style == "latex":
        out.append(f"% dcc {mod.stage} IR of {mod.name}")
        out.append("\\begin{alltt}")
    else:
        out.append(f"// dcc {mod.stage} IR of {mod.name}")
    for f in mod.funcs:
        if not f.body:
            continue
        params = ", ".join(f"{p} : {p.ty}" for p in f.params)
        out.append(f"{f.name}({params}) {{")
        defs = {s.dst: s for s in ir.walk(f.body) if isinstance(s, ir.Let | ir.GetSlot)}
        for s in f.body:
            _stmt(s, style, "  ", out, defs)
        out.append("}")
    if style == "latex":
        out.append("\\end{alltt}")
    return "\n".join(out) + "\n"
