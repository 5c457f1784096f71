"""Accumulated strand state in double (part of phase `low`, before dead code).

A renderer's `rayN += rayStep` adds a small step to a growing sum: in float
each superstep rounds the sum again (+0.12 ulp per step on average, 5.5e-5
after 480 steps of 0.005), so float and double rays sample different points
and a few pixels on sharp features differ.  A real state variable is kept in
double when `update` stores into it a sum chain rooted at its own old value,

    SetSlot(v, s)   with   s = GetSlot(v) | radd(s, e) | radd(e, s) | rsub(s, e),

(`v += e`, `v = v + a + b`, `v -= e`).  All its components are then stored as
C `double` in the strand struct, the chain is evaluated in double (each e
widened once, r2w), every other write is widened and every read is rounded to
dcc_real (w2r), as are the chain's intermediate values where other code uses
them.  Outputs keep their dcc_real file layout (the writer converts).  State
that the runtime or other strands read (a collection's `pos`, `P.field`) keeps
dcc_real storage.  In a --double build the wide type is dcc_real: same values.
"""

from __future__ import annotations

from dcc import ir
from dcc.lowir.wide import WREAL
from dcc.types import REAL


def widen_state(mod: ir.Module) -> ir.Module:
    update = mod.func("update")
    if update is None:
        return mod
    wide = accumulated(update.body) - shared_state(mod)
    if not wide:
        return mod
    counter = [mod.next_temp]
    funcs = tuple(ir.Func(f.name, f.params, _Rewrite(wide, counter, f.body).body(f.body)) for f in mod.funcs)
    return mod.with_funcs(funcs, mod.stage, counter[0])


def base(name: str) -> str:
    return name.partition("#")[0]


def accumulated(body: ir.Body) -> set[str]:
    """Names of the real state variables some component of which `body` updates
    by a sum chain rooted at its old value."""
    defs: dict[ir.Temp, ir.Stmt] = {s.dst: s for s in ir.walk(body) if isinstance(s, ir.Let | ir.GetSlot)}
    out = set()
    for s in ir.walk(body):
        if (isinstance(s, ir.SetSlot) and s.slot.kind == "state" and s.slot.ty == REAL
                and _chain(s.value, s.slot, defs, set())):
            out.add(base(s.slot.name))
    return out


def _chain(t: ir.Temp, slot: ir.Slot, defs: dict, chain: set[ir.Temp]) -> bool:
    """Is t a sum chain rooted at a read of slot?  Collects the chain's adds in `chain`."""
    d = defs.get(t)
    match d:
        case ir.GetSlot(slot=s):
            return s == slot
        case ir.Let(op="radd", args=(a, b)):
            found = _chain(a, slot, defs, chain) | _chain(b, slot, defs, chain)
        case ir.Let(op="rsub", args=(a, _)):
            found = _chain(a, slot, defs, chain)
        case _:
            return False
    if found:
        chain.add(t)
    return found


def shared_state(mod: ir.Module) -> set[str]:
    """State whose dcc_real storage others read: a collection's positions (the
    spatial queries) and fields read by other strands (`P.field`)."""
    out = {"pos"} if mod.info.get("pos_dim") else set()
    for f in mod.funcs:
        out |= {base(str(s.attr("name"))) for s in ir.walk(f.body)
                if isinstance(s, ir.Let) and s.op == "strand_get"}
    return out


class _Rewrite:
    """Rewrites one function: reads and writes of the wide state variables, and
    the sum chains that update them, in double.  The double value of a wide read
    or of a chain add is defined where its dcc_real value was (so it dominates
    the same uses); any other value is widened (r2w) where it is needed."""

    def __init__(self, wide: set[str], counter: list[int], body: ir.Body):
        self.wide, self.counter = wide, counter
        self.wval: dict[ir.Temp, ir.Temp] = {}    # dcc_real temp -> its double value
        self.scopes: list[dict[ir.Temp, ir.Temp]] = []   # r2w conversions made in each open body
        defs = {s.dst: s for s in ir.walk(body) if isinstance(s, ir.Let | ir.GetSlot)}
        self.chains: set[ir.Temp] = set()
        for s in ir.walk(body):
            if isinstance(s, ir.SetSlot) and self.is_wide(s.slot):
                _chain(s.value, s.slot, defs, self.chains)

    def temp(self, ty: object) -> ir.Temp:
        self.counter[0] += 1
        return ir.Temp(self.counter[0], ty)

    def is_wide(self, slot: ir.Slot) -> bool:
        return slot.kind == "state" and slot.ty == REAL and base(slot.name) in self.wide

    def widened(self, t: ir.Temp, out: list[ir.Stmt]) -> ir.Temp:
        """t in double: its wide value, or one r2w per value in each body (a
        conversion made in an enclosing body is reused: it dominates this one)."""
        w = self.wval.get(t)
        if w is None:
            w = next((sc[t] for sc in reversed(self.scopes) if t in sc), None)
        if w is None:
            w = self.scopes[-1][t] = self.temp(WREAL)
            out.append(ir.Let(w, "r2w", (t,)))
        return w

    def body(self, body: ir.Body) -> ir.Body:
        out: list[ir.Stmt] = []
        self.scopes.append({})
        try:
            for s in body:
                out.extend(self.stmt(s))
        finally:
            self.scopes.pop()
        return tuple(out)

    def stmt(self, s: ir.Stmt) -> list[ir.Stmt]:
        out: list[ir.Stmt] = []
        match s:
            case ir.GetSlot(dst=d, slot=slot) if self.is_wide(slot):
                w = self.wval[d] = self.temp(WREAL)
                return [ir.GetSlot(w, ir.Slot(slot.kind, slot.name, WREAL)), ir.Let(d, "w2r", (w,))]
            case ir.SetSlot(slot=slot, value=v) if self.is_wide(slot):
                w = self.widened(v, out)
                return out + [ir.SetSlot(ir.Slot(slot.kind, slot.name, WREAL), w)]
            case ir.Let(dst=d, op=op, args=args) if d in self.chains:
                wargs = tuple(self.widened(a, out) for a in args)
                w = self.wval[d] = self.temp(WREAL)
                return out + [ir.Let(w, op, wargs), ir.Let(d, "w2r", (w,))]
            case ir.If(then=t, other=o, exports=ex):
                then, other = self.body(t), self.body(o)
                ex2 = tuple(sorted(set(ex) | {self.wval[x] for x in ex if x in self.wval}, key=lambda x: x.id))
                im2 = tuple(sorted(set(s.imports) | {self.wval[x] for x in s.imports if x in self.wval},
                                   key=lambda x: x.id))
                return [ir.If(s.cond, then, other, s.phis, ex2, im2)]
            case ir.Loop(body=b):
                return [ir.Loop(s.var, s.lo, s.hi, self.body(b))]
            case ir.StrandLoop(body=b):
                return [ir.StrandLoop(s.var, s.source, s.args, self.body(b))]
        return [s]
