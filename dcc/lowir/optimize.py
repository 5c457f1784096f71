"""LowIR clean-up (phase `low-opt`): dead-code elimination.

Value numbering already happened while LowIR was built (dcc.lowir.builder);
here every Let, GetSlot and phi whose value no statement needs is removed,
so nothing is evaluated for dead outputs (unused derivative orders, kernel
weights of unused probes, components never read).
"""

from __future__ import annotations

from dcc import ir


def drop_unread_locals(body: ir.Body) -> ir.Body:
    """Writes to local slots that nothing reads are dead (values flow through temps)."""
    read = {s.slot for s in ir.walk(body) if isinstance(s, ir.GetSlot) and s.slot.kind == "local"}
    return ir.map_bodies(body, lambda b: tuple(
        s for s in b if not (isinstance(s, ir.SetSlot) and s.slot.kind == "local" and s.slot not in read)))


def optimize(mod: ir.Module) -> ir.Module:
    funcs = tuple(ir.Func(f.name, f.params, ir.eliminate_dead_code(drop_unread_locals(f.body)))
                  for f in mod.funcs)
    out = mod.with_funcs(funcs, "low", mod.next_temp)
    return out
