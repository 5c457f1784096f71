"""Normalized HighIR -> MidIR (phase `mid`): fields disappear, probes are expanded.

Expects every `ein` Let to be normalized (dcc.ein.normalize): each probe is
`Probe(Conv(img, α, h, dx), x)`.  For each distinct probe (image, kernel,
position, derivative count k) of an EIN this pass emits (reference §1.8)

    xi = w2i(img, x)                 M·x + t, index space
    n  = floor_ivec(xi)              integer voxel coordinates
    f  = frac(xi, n)                 xi − n
    V  = load_nbhd(img, n)           the (2s)^d neighbourhood with corner n+1−s
    w_a^(j) = kernel_weights(h, f)   h^(j)(f_a − o) for o = 1−s..s, per axis and order
    D[j1..jk] = Σ V·Π_a w_a          separable sum per index-space derivative combination
    W = (Mᵀ)^k · D                   world-space derivatives, one index at a time

and replaces the probe by `Tensor(W, α + dx)` in the EIN, which is then an
ordinary tensor expression.  Loads, weights and transforms are shared through
a per-body table, so F(x), ∇F(x) and ∇⊗∇F(x) at one x share everything.
An unguarded probe (no border control, no dominating `inside`) gets a
`probe_ok` index test and yields NaN when its support leaves the image.  A
probe of a border-controlled image that a dominating `inside` covers loads its
neighbourhood without border control (every index is in range).
Field-, kernel- and image-valued Lets that remain are dead and dropped.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import cache
from itertools import product

from dcc import ein as E
from dcc import ir
from dcc.ein.traverse import children, map_children, map_params
from dcc.ein.traverse import walk as walk_term
from dcc.kernels import KERNELS
from dcc.types import BOOL, INT, FieldTy, ImageTy, KernelTy, SeqTy, TensorTy


@dataclass
class ProbeSite:
    img: ir.Temp        # the image temp (underlying, without border control)
    ctl: str            # 'none', 'clamp', 'mirror', 'wrap'
    kernel: str
    pos: ir.Temp
    guarded: bool


@dataclass
class Expander:
    counter: list[int]
    defs: dict[ir.Temp, ir.Stmt] = field(default_factory=dict)
    img_slots: dict[str, ir.Slot] = field(default_factory=dict)
    canon: dict[ir.Temp, ir.Temp] = field(default_factory=dict)   # repeated image reads

    # ------------------------------------------------------------ helpers

    def c(self, t: ir.Temp) -> ir.Temp:
        return self.canon.get(t, t)

    def image_of(self, t: ir.Temp) -> tuple[ir.Temp, str]:
        d = self.defs.get(t)
        if isinstance(d, ir.Let) and d.op == "border":
            return d.args[0], str(d.attr("ctl"))
        return t, "none"

    def image_name(self, t: ir.Temp) -> str:
        d = self.defs.get(t)
        return d.slot.name if isinstance(d, ir.GetSlot) else f"t{t.id}"

    def kernel_of(self, t: ir.Temp) -> str:
        d = self.defs.get(t)
        assert isinstance(d, ir.Let) and d.op == "kernel", f"kernel argument t{t.id} is not a kernel"
        return str(d.attr("name"))

    # ------------------------------------------------------------ bodies

    def body(self, body: ir.Body, memo: dict) -> ir.Body:
        b = ir.Builder(self.counter)
        for s in body:
            self.stmt(s, b, memo)
        return b.body()

    def stmt(self, s: ir.Stmt, b: ir.Builder, memo: dict) -> None:
        match s:
            case ir.Let(dst=d) if isinstance(d.ty, FieldTy | KernelTy) or s.op == "border":
                self.defs[d] = replace(s, args=tuple(self.c(a) for a in s.args))  # static, not emitted
            case ir.Let(op="ein"):
                self.defs[s.dst] = s
                self.expand_ein(s, b, memo)
            case ir.Let(op="inside"):
                s = replace(s, args=tuple(self.c(a) for a in s.args))
                self.defs[s.dst] = s
                self.expand_inside(s, b, memo)
            case ir.GetSlot(dst=d, slot=slot) if isinstance(slot.ty, ImageTy):
                key = ("get", slot)
                if key in memo:            # one read of an image per scope
                    self.canon[d] = memo[key]
                else:
                    memo[key] = d
                    self.defs[d] = s
                    b.emit(s)
            case ir.GetSlot(dst=d):
                self.defs[d] = s
                b.emit(s)
            case ir.Let():
                s = replace(s, args=tuple(self.c(a) for a in s.args))
                self.defs[s.dst] = s
                b.emit(s)
            case ir.If():
                b.emit(replace(s, then=self.body(s.then, dict(memo)), other=self.body(s.other, dict(memo))))
            case ir.Loop() | ir.StrandLoop():
                b.emit(replace(s, body=self.body(s.body, dict(memo))))
            case _:
                b.emit(s)

    def shared(self, b: ir.Builder, memo: dict, ty, op: str, args: tuple, attrs: tuple = ()) -> ir.Temp:
        """Emit op once per (op, args, attrs) in this body and the bodies it dominates."""
        key = (op, args, attrs)
        if key not in memo:
            memo[key] = b.let(ty, op, args, attrs)
        return memo[key]

    # ------------------------------------------------------------ inside

    def expand_inside(self, s: ir.Let, b: ir.Builder, memo: dict) -> None:
        pos = s.args[0]
        tests = []
        for name, support in s.attr("images"):
            img = self.image_temp(name, b, memo)
            d = img.ty.dim
            xi = self.shared(b, memo, TensorTy((d,)) if d > 1 else TensorTy(()), "w2i", (img, pos))
            tests.append(self.shared(b, memo, BOOL, "inside_idx", (img, xi), (("s", support),)))
        acc = tests[0] if tests else b.let(BOOL, "const", (), (("value", True),))
        for t in tests[1:]:
            acc = b.let(BOOL, "and", (acc, t))
        b.emit(ir.Let(s.dst, "copy", (acc,)))

    def image_temp(self, name: str, b: ir.Builder, memo: dict) -> ir.Temp:
        slot = self.img_slots[name]
        key = ("get", slot)
        if key not in memo:
            t = b.temp(slot.ty)
            g = ir.GetSlot(t, slot)
            b.emit(g)
            self.defs[t] = g
            memo[key] = t
        return memo[key]

    # ------------------------------------------------------------ probes

    def expand_ein(self, s: ir.Let, b: ir.Builder, memo: dict) -> None:
        if isinstance(s.dst.ty, FieldTy):
            return
        e: E.Ein = s.attr("ein")
        facts = s.attr("facts") or frozenset()
        args = [self.c(a) for a in s.args]
        params = list(e.params)
        repl: dict[tuple, tuple[int, bool]] = {}   # probe key -> (new param, 1-D)
        for pr in _probes(e.body):
            key = (pr.e.img, pr.e.krn, pr.pos, len(pr.e.dx))
            if key in repl:
                continue
            img, ctl = self.image_of(args[pr.e.img])
            kname = self.kernel_of(args[pr.e.krn])
            pos = args[pr.pos]
            support = KERNELS[kname].support
            name = self.image_name(img)
            # covered by inside(pos, …) on this image with support >= ours: every voxel
            # of the support is in the image, and border control changes no index
            # (the original's mid-opt/border-ctl: a plain load); or by border control
            inside = any(p == pos.id and i == name and sup >= support for p, i, sup in facts)
            site = ProbeSite(img, "none" if inside else ctl, kname, pos, inside or ctl != "none")
            w = self.probe(site, len(pr.e.dx), b, memo)
            params.append(E.TenParam(w.ty.shape))
            args.append(w)
            repl[key] = (len(params) - 1, img.ty.dim == 1)
        body = _replace_probes(e.body, repl)
        e2 = _compact(E.Ein(tuple(params), e.index, body), args)
        sym = (("sym", s.attr("sym")),) if s.attr("sym") else ()
        b.emit(ir.Let(s.dst, "ein", tuple(e2[1]), (("ein", e2[0]),) + sym))

    def probe(self, site: ProbeSite, k: int, b: ir.Builder, memo: dict) -> ir.Temp:
        img, kern = site.img, KERNELS[site.kernel]
        d, shape, s = img.ty.dim, img.ty.shape, kern.support
        vty = TensorTy((d,)) if d > 1 else TensorTy(())
        xi = self.shared(b, memo, vty, "w2i", (img, site.pos))
        n = self.shared(b, memo, SeqTy(INT, d), "floor_ivec", (xi,))
        f = self.shared(b, memo, vty, "frac", (xi, n))
        ctl = site.ctl if site.ctl != "none" else ("none" if site.guarded else "safe")
        vox = self.shared(b, memo, TensorTy(shape + (2 * s,) * d), "load_nbhd", (img, n),
                          (("s", s), ("ctl", ctl)))
        kt = self.shared(b, memo, KernelTy(kern.continuity), "kernel", (), (("name", site.kernel),))
        weights = {}
        for axis, order in product(range(d), range(k + 1)):
            weights[axis, order] = self.shared(
                b, memo, TensorTy((2 * s,)), "kernel_weights", (kt, f),
                (("axis", axis), ("order", order)))
        # index-space derivative tensor, derivative indices first: D[j1..jk, α]
        combos = {}
        for js in product(range(d), repeat=k):
            orders = tuple(js.count(a) for a in range(d))
            if orders not in combos:
                ws = tuple(weights[a, orders[a]] for a in range(d))
                combos[orders] = self.shared(b, memo, TensorTy(shape), "ein", (vox,) + ws,
                                             (("ein", _sep_sum(shape, d, s)), ("sep", True)))
        dt = self.cons_derivs(combos, d, k, shape, b, memo)
        if k > 0:
            mt = self.shared(b, memo, TensorTy((d, d)) if d > 1 else TensorTy(()), "w2i_transpose", (img,))
            dt = self.to_world(dt, mt, d, k, shape, b, memo)
        if not site.guarded and site.ctl == "none":
            ok = self.shared(b, memo, BOOL, "probe_ok", (img, n), (("s", s),))
            dt = self.shared(b, memo, dt.ty, "nan_unless", (ok, dt))
        return dt

    def cons_derivs(self, combos: dict, d: int, k: int, shape: tuple, b, memo) -> ir.Temp:
        """Arrange per-combination values into D[j1..jk, α] (derivative indices first)."""
        def build(prefix: tuple[int, ...]) -> ir.Temp:
            if len(prefix) == k:
                return combos[tuple(prefix.count(a) for a in range(d))]
            parts = tuple(build(prefix + (j,)) for j in range(d))
            if d == 1:
                return parts[0]
            return self.shared(b, memo, TensorTy((d,) * (k - len(prefix)) + shape), "cons", parts)
        return build(())

    def to_world(self, dt: ir.Temp, mt: ir.Temp, d: int, k: int, shape: tuple, b, memo) -> ir.Temp:
        """W[α, i1..ik] = Σ_j MT[i1,j1]…MT[ik,jk] D[j1..jk, α], one index per step."""
        if d == 1:  # 1-D: each derivative scales by the scalar 1/spacing
            for _ in range(k):
                dt = self.shared(b, memo, dt.ty, "ein", (mt, dt), (("ein", _scale1(shape)),))
            return dt
        cur = dt
        for step in range(k):
            cur = self.shared(b, memo, TensorTy((d,) * (k - step - 1) + shape + (d,) * (step + 1)),
                              "ein", (mt, cur), (("ein", _world_step(d, k, step, shape)),
                                                 ("world", (k, step, len(shape)))))
        return cur


# ---------------------------------------------------------------- EIN helpers


def _probes(t: E.Term):
    """Every Probe term in t (pre-order)."""
    stack = [t]
    while stack:
        x = stack.pop()
        if isinstance(x, E.Probe):
            yield x
            continue
        stack.extend(reversed(children(x)))


def _replace_probes(t: E.Term, repl: dict) -> E.Term:
    def fn(x: E.Term) -> E.Term:
        if isinstance(x, E.Probe):
            p, one_d = repl[(x.e.img, x.e.krn, x.pos, len(x.e.dx))]
            return E.Tensor(p, tuple(x.e.alpha) + (() if one_d else tuple(x.e.dx)))
        return x
    memo: dict[E.Term, E.Term] = {}

    def rec(x: E.Term) -> E.Term:
        r = memo.get(x)
        if r is None:
            r = memo[x] = fn(x) if isinstance(x, E.Probe) else map_children(x, rec)
        return r
    return rec(t)


def _compact(e: E.Ein, args: list[ir.Temp]) -> tuple[E.Ein, list[ir.Temp]]:
    """Drop parameters the body no longer references, renumbering the rest."""
    used = sorted(_params_used(e.body))
    ren = {old: new for new, old in enumerate(used)}
    body = map_params(e.body, lambda p: ren[p])
    return E.Ein(tuple(e.params[i] for i in used), e.index, body), [args[i] for i in used]


def _params_used(t: E.Term) -> set[int]:
    out: set[int] = set()
    for x in walk_term(t):
        match x:
            case E.Tensor(p=p) | E.Field(p=p):
                out.add(p)
            case E.Conv(img=i, krn=k):
                out |= {i, k}
            case E.Probe(pos=p):
                out.add(p)
    return out


@cache
def _sep_sum(shape: tuple[int, ...], d: int, s: int) -> E.Ein:
    """λ(V, w0..w_{d-1})⟨Σ_{i_{d-1}} w_{d-1}[i] … Σ_{i0} w0[i0] V[α, i0, …]⟩_α, x innermost."""
    na = len(shape)
    alpha = tuple(E.V(i) for i in range(na))
    ivars = [E.V(na + a) for a in range(d)]
    term: E.Term = E.Tensor(0, alpha + tuple(ivars))
    for a in range(d):
        term = E.Sum(((na + a, 0, 2 * s - 1),), E.Prod((E.Tensor(1 + a, (ivars[a],)), term)))
    params = (E.TenParam(shape + (2 * s,) * d),) + tuple(E.TenParam((2 * s,)) for _ in range(d))
    return E.Ein(params, shape, term)


def _scale1(shape: tuple[int, ...]) -> E.Ein:
    alpha = tuple(E.V(i) for i in range(len(shape)))
    return E.Ein((E.TenParam(()), E.TenParam(shape)), shape,
                 E.Prod((E.Tensor(0, ()), E.Tensor(1, alpha))))


def _world_step(d: int, k: int, step: int, shape: tuple[int, ...]) -> E.Ein:
    """One derivative index to world space.

    C has shape (d,)*(k-step) + shape + (d,)*step; its first index is the next
    index-space derivative j.  The converted index i goes last:
    R[rest, α, i_prev…, i] = Σ_j MT[i, j] C[j, rest, α, i_prev…].
    """
    rest = k - step - 1
    n_out = rest + len(shape) + step + 1
    out = tuple(E.V(i) for i in range(n_out))
    j = E.V(n_out)
    body = E.Sum(((n_out, 0, d - 1),),
                 E.Prod((E.Tensor(0, (out[-1], j)), E.Tensor(1, (j,) + out[:-1]))))
    cshape = (d,) * (k - step) + shape + (d,) * step
    rshape = (d,) * rest + shape + (d,) * (step + 1)
    return E.Ein((E.TenParam((d, d)), E.TenParam(cshape)), rshape, body)


def expand_probes(mod: ir.Module) -> ir.Module:
    counter = [mod.next_temp]
    ex = Expander(counter)
    for inp in mod.inputs:
        if isinstance(inp.slot.ty, ImageTy):
            ex.img_slots[inp.slot.name] = inp.slot
    for g in mod.globals:
        if isinstance(g.ty, ImageTy):
            ex.img_slots[g.name] = g
    funcs = tuple(ir.Func(f.name, f.params, ex.body(f.body, {})) for f in mod.funcs)
    return mod.with_funcs(funcs, "mid", counter[0])


