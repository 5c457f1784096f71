"""HighIR EIN fusion and normalization (phase `high-normalize`).

Expects HighIR from `high`.  For every `ein` Let, in program order:

* each field-valued argument defined by another `ein` Let is substituted
  (beta reduction, dcc.ein.substitute) — always, so fields vanish into the
  probes that use them;
* a tensor argument defined by an `ein` Let in the same body and used only
  here is substituted too (fusion without duplicating work or moving it into
  a loop), while the fused operator stays below FUSE_LIMIT term nodes (a sum
  of 3000 terms written by a tool is fused in chunks, not re-normalized whole
  at each of its 3000 additions: linear time, not quadratic);
* the fused operator is normalized (dcc.ein.normalize): probes are pushed
  through arithmetic and derivatives onto the kernels.

Then dead Lets are removed.  Guarantees: no EIN has a field parameter, every
probe is `Probe(Conv(img, α, h, dx), x)`.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import replace

from dcc import ein as E
from dcc import ir
from dcc.diagnostics import InternalError
from dcc.ein.traverse import map_params
from dcc.types import FieldTy

FUSE_LIMIT = 256   # term nodes; the paper's programs fuse tensor operators of at most 30


def _count_uses(body: ir.Body, counts: Counter) -> None:
    for s in ir.walk(body):
        counts.update(ir.uses(s))


class Fuser:
    def __init__(self, func: ir.Func, stats: Counter, memo: dict):
        self.memo = memo
        self.uses: Counter = Counter()
        _count_uses(func.body, self.uses)
        self.defs: dict[ir.Temp, tuple[ir.Let, int]] = {}
        self.stats = stats
        self.dtail: dict[ir.Temp, int] = {}     # field temp -> k: its last k indices are derivatives

    def body(self, body: ir.Body, depth: int) -> ir.Body:
        out: list[ir.Stmt] = []
        for s in body:
            match s:
                case ir.Let(op="ein"):
                    s = self.fuse(s, depth)
                    self.defs[s.dst] = (s, depth)
                case ir.Let():
                    self.defs[s.dst] = (s, depth)
                case ir.If():
                    s = replace(s, then=self.body(s.then, depth + 1), other=self.body(s.other, depth + 1))
                case ir.Loop() | ir.StrandLoop():
                    s = replace(s, body=self.body(s.body, depth + 1))
            out.append(s)
        return tuple(out)

    def fuse(self, s: ir.Let, depth: int) -> ir.Let:
        e: E.Ein = s.attr("ein")
        args = list(s.args)
        sym = self.derivative_tail(e, args)
        if isinstance(s.dst.ty, FieldTy):
            if sym:
                self.dtail[s.dst] = sym
            sym = 0
        changed = True
        while changed:
            changed = False
            for i, a in enumerate(args):
                d = self.defs.get(a)
                if d is None or d[0].op != "ein" or not self.substitutable(e, i, a, d, depth):
                    continue
                inner = d[0]
                key = ("substitute", e, i, inner.attr("ein"))   # inlined functions repeat them
                hit = self.memo.get(key)
                if hit is None:
                    hit = self.memo[key] = E.substitute(e, i, inner.attr("ein"))
                e = hit
                args = args[:i] + list(inner.args) + args[i + 1:]
                self.uses[a] -= 1
                self.uses.update(inner.args)
                self.stats["substitute"] += 1
                changed = True
                break
        e = E.normalize(e, memo=self.memo)
        e, args = self.merge_params(e, args)
        for p in e.params:
            if isinstance(p, E.FldParam):
                raise InternalError("high-normalize: a field argument has no static definition")
        attrs = tuple((k, v) for k, v in s.attrs if k not in ("ein", "sym"))
        if sym:
            attrs += (("sym", sym),)
            self.stats["symmetric"] += 1
        return ir.Let(s.dst, "ein", tuple(args), (("ein", e),) + attrs)

    def derivative_tail(self, e: E.Ein, args: list[ir.Temp]) -> int:
        """k when the last k output indices of e are derivative indices (∇⊗ applied k
        times, to a field that does not depend on them), before substitution: then
        they are interchangeable, since derivatives commute.  For a field Let this is
        recorded (self.dtail); for a probe of such a field it becomes the Let's "sym"
        attribute, and lowering computes one component per sorted index tuple."""
        n = len(e.index)
        t = e.body
        probe = isinstance(t, E.Probe)
        if probe:
            t = t.e
        dx: list = []
        while isinstance(t, E.Apply):
            dx = list(t.dx) + dx
            t = t.e
        if not isinstance(t, E.Field) or (probe and dx):
            return 0
        m = len(t.alpha)
        if tuple(t.alpha) != tuple(E.V(i) for i in range(m)) or tuple(dx) != tuple(E.V(i) for i in range(m, n)):
            return 0
        k = len(dx) + self.dtail.get(args[t.p], 0)   # the field's own tail: at most m indices
        if k < (2 if probe else 1) or len(set(e.index[n - k:])) != 1:
            return 0
        return k

    def merge_params(self, e: E.Ein, args: list[ir.Temp]) -> tuple[E.Ein, list[ir.Temp]]:
        """One parameter per distinct argument: after substitution the same image (or
        an equal kernel) is often bound to several parameters, e.g. a in a/|a|.
        Arguments are equal when they are the same temp or equal argument-free Lets
        (kernels, constants); the normalized body is then normalized once more, as
        terms that differed only in their parameter may now cancel or combine."""
        keys: dict[object, int] = {}
        ren: dict[int, int] = {}
        for i, a in enumerate(args):
            d = self.defs.get(a)
            key = (d[0].op, d[0].attrs) if d is not None and not d[0].args and d[0].op != "ein" else a
            key = (key, e.params[i])
            ren[i] = keys.setdefault(key, len(keys))
        if len(keys) == len(args):
            return e, args
        params, new_args = [None] * len(keys), [None] * len(keys)
        for i, j in ren.items():
            params[j], new_args[j] = e.params[i], args[i]
        body = E.normalize_term(map_params(e.body, lambda p: ren[p]), memo=self.memo)
        self.stats["merge-params"] += 1
        return E.Ein(tuple(params), e.index, body), new_args

    def substitutable(self, e: E.Ein, i: int, a: ir.Temp, d: tuple[ir.Let, int], depth: int) -> bool:
        p = e.params[i]
        if isinstance(p, E.FldParam) or isinstance(a.ty, FieldTy):
            return True
        if not isinstance(p, E.TenParam) or not p.subst:
            return False
        inner = d[0].attr("ein")
        return (d[1] == depth and self.uses[a] == 1 and not _has_probe(inner)
                and _size(e.body, FUSE_LIMIT) + _size(inner.body, FUSE_LIMIT) <= FUSE_LIMIT)


def _size(t: E.Term, limit: int) -> int:
    """The number of nodes of t, counted up to limit + 1."""
    from dcc.ein.traverse import walk
    n = 0
    for _ in walk(t):
        n += 1
        if n > limit:
            break
    return n


def _has_probe(e: E.Ein) -> bool:
    from dcc.ein.traverse import walk
    return any(isinstance(t, E.Probe) for t in walk(e.body))


def normalize_module(mod: ir.Module) -> ir.Module:
    stats: Counter = Counter()
    memo: dict = {}          # normal forms and substitutions, shared by every EIN of the program
    funcs = []
    for f in mod.funcs:
        body = Fuser(f, stats, memo).body(f.body, 0)
        funcs.append(ir.Func(f.name, f.params, ir.eliminate_dead_code(body)))
    out = mod.with_funcs(tuple(funcs), "high-normalize", mod.next_temp)
    out.info.update(mod.info)
    out.info["normalize_stats"] = stats
    return out
