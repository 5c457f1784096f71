"""Which EIN formulas LowIR evaluates in the wide real type (C `double`).

In a float build (dcc_real = float) the normalizing field formulas run out of
range and cancel: Sec. 5.2's mode F = 3√6 det(E/|E|) differentiates into terms
of |E|^±10 (float underflow below |E| ≈ 1e-4, overflow above ≈ 7e3), and
∇F = 3√6 ∇det(E)/|E|³ − 9√6 det(E)(E:∇E)/|E|⁵ cancels as F → 1, exactly on the
ridge lines the renderer looks for.  Sujudi-Haimes (V/|V|)•(J•V/|J•V|), crease
curvature and FA √(3/2)|D|/|T| have the same shape.  Such an EIN is unrolled in
double: its arguments converted once, constants double literals, one rounding
to dcc_real per result component (docs/design.md, "Numerical decisions").

The rule: the body divides by a term that holds a square root, or a power of
degree ≥ 2, of something that depends on the EIN's arguments — a/b where b
contains √x or x^n (|n| ≥ 2) with x argument-dependent, or x^n with n ≤ −2.
Plain polynomial formulas (Appendix A's, Sec. 5.4's Q) and quotients by a
linear term stay in dcc_real: promoting them gains nothing measurable and costs
Appendix A 20% of its time.  In a --double build wide and dcc_real are the same
type, so the rule changes no value there.
"""

from __future__ import annotations

from dcc import ein as E
from dcc import ir
from dcc.ein.traverse import children

WREAL = ("wreal",)      # the LowIR type of wide reals: C `double` in every build


def wide_formula(e: E.Ein) -> bool:
    """True when e's body divides by a root or a power ≥ 2 of an argument-dependent term."""
    dep: dict[int, bool] = {}      # id(term) -> depends on an argument
    rooted: dict[int, bool] = {}   # id(term) -> contains √x or x^n (|n| ≥ 2), x dependent
    order = _postorder(e.body)
    for t in order:
        kids = children(t)
        dep[id(t)] = isinstance(t, E.Tensor) or any(dep[id(k)] for k in kids)
        own = (isinstance(t, E.Op1) and t.fn == "sqrt" or isinstance(t, E.PowInt) and abs(t.n) >= 2) \
            and dep[id(kids[0])]
        rooted[id(t)] = own or any(rooted[id(k)] for k in kids)
    for t in order:
        if isinstance(t, E.Div) and rooted[id(t.b)]:
            return True
        if isinstance(t, E.PowInt) and t.n < 0 and (t.n <= -2 and dep[id(t.e)] or rooted[id(t.e)]):
            return True
    return False


def _postorder(root: E.Term) -> list[E.Term]:
    """The distinct subterms of root (shared ones once), children before parents."""
    out: list[E.Term] = []
    seen: set[int] = set()
    stack: list[tuple[E.Term, bool]] = [(root, False)]
    while stack:
        t, done = stack.pop()
        if done:
            out.append(t)
            continue
        if id(t) in seen:
            continue
        seen.add(id(t))
        stack.append((t, True))
        stack.extend((k, False) for k in children(t) if id(k) not in seen)
    return out


def wide_probes(body: ir.Body) -> set[ir.Temp]:
    """The MidIR probe pieces computed wide: the separable sums of every field
    (image ⊛ kernel) some probe of which feeds a wide formula (found backwards from
    the formula's arguments through world-space steps, tensor construction, copies
    and NaN guards), at any position, and their kernel weights.  A field's probes
    are all wide or all dcc_real, so LowIR never computes one sum in both types."""
    defs: dict[ir.Temp, ir.Stmt] = {s.dst: s for s in ir.walk(body) if isinstance(s, ir.Let | ir.GetSlot)}
    todo = [a for s in defs.values() if isinstance(s, ir.Let) and s.op == "ein"
            and not (s.attr("sep") or s.attr("world")) and wide_formula(s.attr("ein")) for a in s.args]
    fields: set[object] = set()
    seen: set[ir.Temp] = set()
    while todo:
        t = todo.pop()
        s = defs.get(t)
        if t in seen or not isinstance(s, ir.Let):
            continue
        seen.add(t)
        if s.op == "ein" and s.attr("sep"):
            fields.add(_field(s, defs))
        elif (s.op == "ein" and s.attr("world")) or s.op in PASS_THROUGH:
            todo.extend(s.args)
    seps = [s for s in defs.values() if isinstance(s, ir.Let) and s.op == "ein" and s.attr("sep")
            and _field(s, defs) in fields]
    weights = {a for s in seps for a in s.args[1:] if _op(defs.get(a)) == "kernel_weights"}
    return {s.dst for s in seps} | weights


def _field(sep: ir.Let, defs: dict) -> object:
    """(image slot, kernel) of a separable sum Σ w.. V[..]: its neighbourhood's image
    and its first weights' kernel (the sum itself where they are not found)."""
    load = defs.get(sep.args[0])
    img = defs.get(load.args[0]) if _op(load) == "load_nbhd" else None
    kw = defs.get(sep.args[1]) if len(sep.args) > 1 else None
    kern = defs.get(kw.args[0]) if _op(kw) == "kernel_weights" else None
    if isinstance(img, ir.GetSlot) and _op(kern) == "kernel":
        return (img.slot.name, kern.attr("name"))
    return sep.dst


def _op(s: ir.Stmt | None) -> str | None:
    return s.op if isinstance(s, ir.Let) else None


PASS_THROUGH = {"cons", "copy", "nan_unless"}
