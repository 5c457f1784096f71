"""LowIR clean-up (phase `low-opt`): dead-code elimination.

Value numbering already happened while LowIR was built (dcc.lowir.builder);
here every Let, GetSlot and phi whose value no statement needs is removed,
so nothing is evaluated for dead outputs (unused derivative orders, kernel
weights of unused probes, components never read).
"""

from __future__ import annotations

from dcc import ir


def optimize(mod: ir.Module) -> ir.Module:
    funcs = tuple(ir.Func(f.name, f.params, ir.eliminate_dead_code(f.body)) for f in mod.funcs)
    out = mod.with_funcs(funcs, "low", mod.next_temp)
    return out
