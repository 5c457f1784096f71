"""IR checker run after each phase with `--check-ir` (and always in the tests).

Checks, for every stage: each temp is defined once, before its uses, in a
body that encloses the use (structured dominance); phi operands come from
their own branch; `Exit` appears only in strand methods.  Per stage:

* high-normalize: no EIN keeps a field parameter, every probe is
  `Probe(Conv(...), x)` (dcc.ein.normal_form_violations);
* mid: no EIN contains a probe, field or convolution;
* low: every Let is a scalar op the C emitter knows, every value scalar; real
  arithmetic never mixes dcc_real (REAL) and double (WREAL) values, the two
  meet only through r2w / w2r, and a slot keeps one type in the whole module.

A failure is an InternalError naming the phase (a compiler bug).
"""

from __future__ import annotations

from dcc import ein as E
from dcc import ir
from dcc.diagnostics import InternalError
from dcc.ein.traverse import walk as walk_term
from dcc.lowir.wide import WREAL
from dcc.types import REAL, FieldTy

LOW_OPS = {
    "const", "radd", "rsub", "rmul", "rdiv", "rneg", "rsqrt", "rabs", "rsgn", "rfn", "rfn2",
    "rmin", "rmax", "rclamp", "select", "int2real", "ifloor", "iadd", "isub", "imul", "idiv",
    "imod", "ineg", "iabs", "imin", "imax", "rlt", "rle", "rgt", "rge", "req", "rne", "ilt", "ile",
    "igt", "ige", "ieq", "ine", "beq", "bne", "and", "or", "not", "seq_str", "sne_str", "img_M",
    "img_t", "img_size", "ictl", "img_load", "pack", "eigen2", "eigen3", "aget",
    "vconst", "vsplat", "vmul", "vadd", "vdot", "vdott", "vload_row",
    "strand_get", "dseq_len", "dseq_get", "dseq_empty", "dseq_make", "dseq_append",
    "dseq_prepend", "dseq_concat", "dseq_push", "aget_dyn", "num_active", "num_stable", "num_strands",
    "int_extreme", "nbhd_load", "sepdot", "vlane", "call", "r2w", "w2r", "awiden",
}
# real arithmetic: the result and every real argument have one real type
REAL_ARITH = {"radd", "rsub", "rmul", "rdiv", "rneg", "rsqrt", "rabs", "rsgn", "rfn", "rfn2",
              "rmin", "rmax", "rclamp"}
CONVERT = {"r2w": (REAL, WREAL), "w2r": (WREAL, REAL)}
METHODS = {"update", "stabilize", "global_update", "global_start"}


def check_module(mod: ir.Module, phase: str) -> None:
    slot_types: dict[tuple[str, str], object] = {}
    for f in mod.funcs:
        try:
            _check_body(f.body, set(f.params), f.name in METHODS, set(f.params))
            for s in ir.walk(f.body):
                _check_stage(s, phase)
                if phase == "low" and isinstance(s, ir.GetSlot | ir.SetSlot):
                    _check_slot(s, slot_types)
        except InternalError as e:
            raise InternalError(f"IR check after {phase} failed in {f.name}: {e}") from None


def _check_slot(s: ir.GetSlot | ir.SetSlot, slot_types: dict) -> None:
    """A LowIR component slot has one type everywhere, and so do the values read from
    or written to it (a state variable kept in double is read and written in double)."""
    key = (s.slot.kind, s.slot.name)
    ty = slot_types.setdefault(key, s.slot.ty)
    if ty != s.slot.ty:
        raise InternalError(f"slot {s.slot} used with types {ty} and {s.slot.ty}")
    val = s.dst if isinstance(s, ir.GetSlot) else s.value
    if WREAL in (val.ty, s.slot.ty) and val.ty != s.slot.ty:
        raise InternalError(f"t{val.id} : {val.ty} read from or written to {s.slot} : {s.slot.ty}")


def _check_body(body: ir.Body, visible: set[ir.Temp], in_method: bool, seen: set[ir.Temp]) -> None:
    """`seen` accumulates every definition so far in program order (for If.exports)."""
    defined = set(visible)

    def use(t: ir.Temp, where: object) -> None:
        if t not in defined:
            raise InternalError(f"t{t.id} used before its definition in {where}")

    def define(t: ir.Temp) -> None:
        if t in defined or t in seen:
            raise InternalError(f"t{t.id} defined twice")
        defined.add(t)
        seen.add(t)

    for s in body:
        match s:
            case ir.If(cond=c, then=t, other=o, phis=phis, exports=ex, imports=im):
                use(c, "if")
                for x in im:
                    if x not in seen:
                        raise InternalError(f"imported t{x.id} is not defined before its If")
                _check_body(t, defined | set(im), in_method, seen)
                _check_body(o, defined | set(im), in_method, seen)
                # a branch may pass on a value it imported (computed on every path into it)
                then_defs = _defs(t) | defined | set(im)
                other_defs = _defs(o) | defined | set(im)
                for p in phis:
                    if p.then not in then_defs or p.other not in other_defs:
                        raise InternalError(f"phi t{p.dst.id} has an operand from outside its branch")
                    define(p.dst)
                if ex and not (ir.always_exits(t) or ir.always_exits(o)):
                    raise InternalError("an If exports values but neither branch always exits")
                for x in ex:
                    if x not in seen:
                        raise InternalError(f"exported t{x.id} is not defined before the end of its If")
                    defined.add(x)
            case ir.Loop(var=v, lo=lo, hi=hi, body=b):
                use(lo, "loop")
                use(hi, "loop")
                seen.add(v)
                _check_body(b, defined | {v}, in_method, seen)
            case ir.StrandLoop(var=v, args=a, body=b):
                for t in a:
                    use(t, "strand loop")
                seen.add(v)
                _check_body(b, defined | {v}, in_method, seen)
            case ir.Exit(kind=k):
                if not in_method:
                    raise InternalError(f"'{k}' outside a strand method")
            case _:
                for t in ir.uses(s):
                    use(t, type(s).__name__)
                if isinstance(s, ir.Let | ir.GetSlot):
                    define(s.dst)


def _defs(body: ir.Body) -> set[ir.Temp]:
    out = set()
    for s in body:
        if isinstance(s, ir.Let | ir.GetSlot):
            out.add(s.dst)
        elif isinstance(s, ir.If):
            out.update(p.dst for p in s.phis)
    return out


def _check_stage(s: ir.Stmt, phase: str) -> None:
    if not isinstance(s, ir.Let):
        return
    if phase == "low":
        if s.op not in LOW_OPS:
            raise InternalError(f"op '{s.op}' is not a LowIR op")
        if s.op in REAL_ARITH and any(a.ty in (REAL, WREAL) and a.ty != s.dst.ty for a in s.args):
            raise InternalError(f"t{s.dst.id} = {s.op} mixes real types {[str(a.ty) for a in s.args]} -> {s.dst.ty}")
        if s.op in ("vmul", "vadd") and any(a.ty != s.dst.ty for a in s.args):
            raise InternalError(f"t{s.dst.id} = {s.op} mixes vector types {[str(a.ty) for a in s.args]} -> {s.dst.ty}")
        if s.op in CONVERT and (s.args[0].ty, s.dst.ty) != CONVERT[s.op]:
            raise InternalError(f"t{s.dst.id} = {s.op} of a {s.args[0].ty} to a {s.dst.ty}")
        return
    if s.op != "ein":
        return
    e: E.Ein = s.attr("ein")
    if len(e.params) != len(s.args):
        raise InternalError(f"t{s.dst.id}: EIN has {len(e.params)} params but {len(s.args)} arguments")
    if phase == "high-normalize" and not isinstance(s.dst.ty, FieldTy):
        bad = E.normal_form_violations(e) + [
            type(t).__name__ for t in walk_term(e.body) if isinstance(t, E.Field | E.Apply)]
        if any(isinstance(p, E.FldParam) for p in e.params):
            bad.append("field parameter")
        if bad:
            raise InternalError(f"t{s.dst.id} is not in normal form: {bad}")
    if phase == "mid":
        for t in walk_term(e.body):
            if isinstance(t, E.Probe | E.Field | E.Conv | E.Apply | E.Lift):
                raise InternalError(f"t{s.dst.id}: {type(t).__name__} survived probe expansion")
