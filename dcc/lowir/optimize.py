"""LowIR clean-up (phase `low-opt`): dead-code elimination, accumulated state in
double (dcc.lowir.widen_state).

Value numbering already happened while LowIR was built (dcc.lowir.builder);
here every Let, GetSlot and phi whose value no statement needs is removed,
so nothing is evaluated for dead outputs (unused derivative orders, kernel
weights of unused probes, components never read).
"""

from __future__ import annotations

from dataclasses import replace

from dcc import ir
from dcc.lowir.widen_state import shared_state, widen_state


def drop_unread_locals(body: ir.Body) -> ir.Body:
    """Writes to local slots that nothing reads are dead (values flow through temps)."""
    read = {s.slot for s in ir.walk(body) if isinstance(s, ir.GetSlot) and s.slot.kind == "local"}
    return ir.map_bodies(body, lambda b: tuple(
        s for s in b if not (isinstance(s, ir.SetSlot) and s.slot.kind == "local" and s.slot not in read)))


def drop_dead_state(mod: ir.Module) -> ir.Module:
    """A state variable that is not an output and that no method reads (Fig. 2's
    UVmax, rayU, rayV: used only to initialize rayVec) needs no storage."""
    read = {s.slot.name.partition("#")[0] for f in mod.funcs for s in ir.walk(f.body)
            if isinstance(s, ir.GetSlot) and s.slot.kind == "state"}
    read |= shared_state(mod)       # other strands' reads (P.field), the spatial queries' positions
    keep = {st.slot.name for st in mod.state if st.output or st.slot.name in read}

    def live(s: ir.Stmt) -> bool:
        return not (isinstance(s, ir.SetSlot) and s.slot.kind == "state"
                    and s.slot.name.partition("#")[0] not in keep)
    funcs = tuple(ir.Func(f.name, f.params, ir.map_bodies(f.body, lambda b: tuple(filter(live, b))))
                  for f in mod.funcs)
    out = replace(mod.with_funcs(funcs, mod.stage, mod.next_temp),
                  state=tuple(st for st in mod.state if st.slot.name in keep))
    out.info.update(mod.info)
    return out


def optimize(mod: ir.Module) -> ir.Module:
    mod = widen_state(drop_dead_state(mod))
    funcs = tuple(ir.Func(f.name, f.params, ir.eliminate_dead_code(drop_unread_locals(f.body)))
                  for f in mod.funcs)
    return mod.with_funcs(funcs, "low", mod.next_temp)
