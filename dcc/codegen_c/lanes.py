"""SIMD across strands: the strand update for DCC_LANES strands at once.

A program whose strands run independently (no BSP: no neighbour queries, no
changing globals) gets, next to its one-strand `dcc_strand_update`, a function
`dcc_strand_update_lanes` that runs the same update for DCC_LANES strands, one
per lane of GCC vector-extension values, as ISPC does:

* A value is *uniform* when it depends on inputs, globals and constants only (it
  is the same for every strand); it stays a scalar, emitted by the scalar
  emitter.  Every other value (it reads strand state or a varying value) is
  *varying*: one vector of lanes (`dcc_lr` reals, `dcc_lw` doubles, `dcc_li`
  ints, `dcc_lm` masks for bools), or an array of them for short vectors and
  arrays.
* Control flow whose condition is varying runs both branches under the mask
  `em` of the lanes that take them (a branch no lane takes is skipped); phis
  and writes to state and locals blend under the mask.  `stabilize`/`die` set
  the lane's status and `continue` ends its update; either removes it from
  `em`.  Uniform conditions stay C `if`s.
* Loads (voxels, neighbourhoods) and calls (libm, eigensolver) that must not see
  the values of lanes that do not execute them run per lane under `em`.

Every lane performs the scalar code's IEEE operations in the same order (no
contraction, no reassociation), so the results are bit-identical to the
one-strand update; tests/e2e/test_lanes.py checks that on every renderer.
`dcc_run_block_lanes` keeps DCC_LANES strands in the lanes and refills a lane
as soon as its strand finishes.  A program the lanes do not cover (an op
listed nowhere below, strings, sequences, prints, very long updates, an update
that every strand runs once) keeps the one-strand scheduler: `lanes_code`
returns None.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from dcc import ir
from dcc.codegen_c import cast as C
from dcc.codegen_c.emit import (
    BINOPS,
    TEMPLATES,
    FuncEmitter,
    _cname,
    c_string,
    ctype,
    index_control,
    slot_field,
    wide_state,
)
from dcc.lowir.from_mid import shape_of
from dcc.lowir.wide import WREAL
from dcc.types import BoolTy, ImageTy, IntTy, TensorTy

# Longer updates keep the one-strand code: C compile time.  With 8 lanes of
# widened doubles (AVX2: twice its width), the lanes update of Sec. 5.2's mode
# renderer (2,900 LowIR operations) took gcc 4.5 s, over the 5 s every program of
# programs/ compiles in (issue 6); with 4 lanes (DCC_WIDE_LANES) the whole cold
# compile takes 3.2 s, Sujudi-Haimes' (3,070) 3.8-4.1 s, and Sec. 5.3's crease
# renderer's (8,300) 7.5 s, which keeps one strand at a time
MAX_LETS = 3500
# Array probes (dcc_load_nbhd + sepdot: 6-wide kernels, scalar, vector and tensor
# images) stay lane by lane up to their first separable sums: each lane loads its
# neighbourhood with dcc_load_nbhd into its own row of a lane-major array and
# reduces it over the first axis with the one-strand dcc_sepdot (itself
# vectorized along the rows); only the reduced values become lane vectors.
# Gathering whole neighbourhoods into lane vectors (8 of 648 values for a vector
# image, twice that widened to double) left L1: 0.64-0.9x of one strand at a time
# on Sec. 5's renderers, and on c4hexic scalar renderers 0.7-1.1x of this.
# Lane by lane, DCC_LANES neighbourhoods of a tensor image (1944 values) are more
# than L1 holds; copied in the image's layout (rows along x whole), the FA
# renderers still ran as fast as one strand at a time (isosurfaces) or 1.35x
# faster (ridge lines), where the transposed copy had made them 1.25x slower.
# Larger neighbourhoods (more than MAX_NBHD values) keep one strand at a time.
MAX_NBHD = 1944


def clamp_index(x: str, size: str) -> str:
    """dcc_clamp_index of lanes x (i < 0 ? 0 : (i >= size ? size - 1 : i))."""
    n = f"dcc_splat_i({size})"
    return (f"dcc_bl_i(__builtin_convertvector({x} < 0, dcc_lm), dcc_splat_i(0), "
            f"dcc_bl_i(__builtin_convertvector({x} >= {n}, dcc_lm), {n} - 1, {x}))")


class NoLanes(Exception):
    """The update uses something the lanes do not cover."""


LANE_TYPE = {"r": "dcc_lr", "w": "dcc_lw", "i": "dcc_li", "b": "dcc_lm"}
SPLAT = {"r": "dcc_splat_r", "w": "dcc_splat_w", "i": "dcc_splat_i", "b": "dcc_splat_b"}
BLEND = {"r": "dcc_bl_r", "w": "dcc_bl_w", "i": "dcc_bl_i", "b": "dcc_bl_b"}
ARITH = {"radd", "rsub", "rmul", "rdiv", "iadd", "isub", "imul"}
UNARY = {"not": "~{x}", "rneg": "-{x}", "ineg": "-{x}", "rsqrt": "dcc_lsqrt_{k}({x})", "rabs": "dcc_labs_{k}({x})"}
COMPARE = {"rlt", "rle", "rgt", "rge", "req", "rne", "ilt", "ile", "igt", "ige", "ieq", "ine"}


def lane_kind(ty: object) -> tuple[str, int]:
    """(element kind r/w/i/b, components; 0 for a scalar) of a LowIR type."""
    match ty:
        case ("wreal",):
            return "w", 0
        case TensorTy() if not shape_of(ty):
            return "r", 0
        case IntTy():
            return "i", 0
        case BoolTy():
            return "b", 0
        case ("vec", n) | ("rarray", n):
            return "r", n
        case ("wvec", n) | ("warray", n):
            return "w", n
        case ("iarray", n):
            return "i", n
        case ("barray", n):
            return "b", n
    raise NoLanes(f"type {ty}")


def state_fields(mod: ir.Module) -> list[tuple[str, str, int]]:
    """(C member, kind, components) of each strand state variable."""
    wide = wide_state(mod)
    out = []
    for st in mod.state:
        ty, name = st.slot.ty, st.slot.name
        shape = shape_of(ty) if isinstance(ty, TensorTy) else ()
        n = math.prod(shape) if shape else 0
        if isinstance(ty, TensorTy):
            kind = "w" if name in wide else "r"
        elif isinstance(ty, IntTy):
            kind = "i"
        elif isinstance(ty, BoolTy):
            kind = "b"
        else:
            raise NoLanes(f"state {name}")
        out.append((slot_field(name), kind, n))
    return out


class LaneEmitter:
    def __init__(self) -> None:
        self.sc = FuncEmitter("update")          # uniform values: the scalar emitter
        self.varying: set[ir.Temp] = set()
        self.kinds: dict[ir.Temp, tuple[str, int]] = {}
        self.decls: dict[str, str] = {}
        self.locals: dict[str, tuple[str, int]] = {}
        self.labels = 0
        self.gotos: set[str] = set()
        self.eigen3 = False
        # neighbourhoods stored lane by lane (dcc_real t[DCC_LANES][n]), and their
        # widenings to double (not stored: the sums widen each value as they read it)
        self.per_lane: set[ir.Temp] = set()
        self.widened: dict[ir.Temp, ir.Temp] = {}

    def lane_major(self, t: ir.Temp) -> bool:
        """A neighbourhood stored lane by lane, or its widening."""
        return t in self.per_lane or t in self.widened

    # ------------------------------------------------------------ values

    def vary(self, t: ir.Temp) -> str:
        k, n = self.kinds[t] = lane_kind(t.ty)
        name = f"t{t.id}"
        self.varying.add(t)
        self.decls[name] = f"{LANE_TYPE[k]} {name}[{n}];" if n else f"{LANE_TYPE[k]} {name} = {{0}};"
        return name

    def v(self, t: ir.Temp, kind: str | None = None) -> str:
        """A scalar operand as lanes (a uniform one splatted)."""
        name = f"t{t.id}"
        if t in self.varying:
            return name
        k = kind or lane_kind(t.ty)[0]
        return f"{SPLAT[k]}({name})"

    def c(self, t: ir.Temp, i: int | str) -> str:
        """Component i (a number or a C expression) of a short vector or array
        operand, as lanes."""
        if t in self.varying:
            return f"t{t.id}[{i}]"
        return f"{SPLAT[lane_kind(t.ty)[0]]}(t{t.id}[{i}])"

    # ------------------------------------------------------------ bodies

    def body(self, body: ir.Body, end: str) -> list[C.CStmt]:
        out: list[C.CStmt] = []
        for s in body:
            out.extend(self.stmt(s, end))
        return out

    def stmt(self, s: ir.Stmt, end: str) -> list[C.CStmt]:
        match s:
            case ir.Let(args=args):
                if not any(a in self.varying or self.lane_major(a) for a in args):
                    if s.op in ("strand_get", "aget_dyn") or s.op.startswith(("dseq", "num_")):
                        raise NoLanes(s.op)
                    return self.sc.stmt(s)
                return self.let(s)
            case ir.GetSlot(dst=d, slot=slot):
                if slot.kind in ("input", "global"):
                    return self.sc.stmt(s)
                name = self.vary(d)
                if slot.kind == "state":
                    return [C.Line(f"{name} = L->sv_{slot_field(slot.name)};")]
                return [C.Line(f"{name} = {self.local(slot)};")]
            case ir.SetSlot(slot=slot, value=val):
                if slot.kind == "state":
                    dest = f"L->sv_{slot_field(slot.name)}"
                elif slot.kind == "local":
                    dest = self.local(slot)
                else:
                    raise NoLanes(f"write of {slot}")
                k = lane_kind(val.ty)[0]
                return [C.Line(f"{dest} = {BLEND[k]}(em, {self.v(val)}, {dest});")]
            case ir.If():
                return self.if_(s, end)
            case ir.Loop(var=var, lo=lo, hi=hi, body=b):
                if lo in self.varying or hi in self.varying:
                    raise NoLanes("loop bounds")
                self.sc.declare(var, "dcc_int")
                head = f"t{var.id} = t{lo.id}; t{var.id} <= t{hi.id}; t{var.id}++"
                return [C.ForStmt(head, C.Block(tuple(self.body(b, end))))]
            case ir.Exit(kind=k):
                if k == "continue":
                    return [C.Line("em = dcc_splat_b(0);")]
                code = "DCC_STABILIZE" if k == "stabilize" else "DCC_DIE"
                return [C.Line(f"rs = dcc_bl_i(em, dcc_splat_i({code}), rs);"), C.Line("em = dcc_splat_b(0);")]
        raise NoLanes(type(s).__name__)

    def local(self, slot: ir.Slot) -> str:
        base, _, comp = slot.name.partition("#")
        k, _ = lane_kind(slot.ty)
        n = int(comp or 0) + 1
        prev = self.locals.get(base)
        self.locals[base] = (k, max(n, prev[1] if prev else 0) if comp else 0)
        return "lv_" + slot_field(slot.name)

    def if_(self, s: ir.If, end: str) -> list[C.CStmt]:
        exits = any(isinstance(x, ir.Exit) for x in ir.walk(s.then + s.other))
        if s.cond not in self.varying:
            tb = self.body(s.then, end)
            ob = self.body(s.other, end)
            for p in s.phis:          # varying when a branch's value is
                if p.then in self.varying or p.other in self.varying:
                    self.vary(p.dst)
                else:
                    self.sc.declare(p.dst, ctype(p.dst.ty))
            tb += self.phi_moves(s.phis, "then")
            ob += self.phi_moves(s.phis, "other")
            out: list[C.CStmt] = [C.IfStmt(f"t{s.cond.id}", C.Block(tuple(tb)), C.Block(tuple(ob)))]
        else:
            n = self.labels
            self.labels += 1
            cond = f"t{s.cond.id}"
            for p in s.phis:
                self.vary(p.dst)
            # each branch under its own mask; a branch no lane takes is skipped
            tb = self.body(s.then, f"dcc_l{n}a")
            ob = self.body(s.other, f"dcc_l{n}b")
            out = [C.Line(f"dcc_lm m{n} = em;"),
                   C.Line(f"em = m{n} & {cond};"),
                   C.IfStmt("dcc_any(em)", C.Block(tuple(tb)), None),
                   *([C.Line(f"dcc_l{n}a:;")] if f"dcc_l{n}a" in self.gotos else []),
                   C.Line(f"dcc_lm r{n} = em;"),
                   C.Line(f"em = m{n} & ~{cond};"),
                   C.IfStmt("dcc_any(em)", C.Block(tuple(ob)), None),
                   *([C.Line(f"dcc_l{n}b:;")] if f"dcc_l{n}b" in self.gotos else []),
                   C.Line(f"em = em | r{n};")]
            for p in s.phis:
                k = lane_kind(p.dst.ty)[0]
                out.append(C.Line(f"t{p.dst.id} = {BLEND[k]}({cond}, {self.v(p.then)}, {self.v(p.other)});"))
            out = [C.Block(tuple(out))]
        if exits:
            self.gotos.add(end)
            out.append(C.IfStmt("!dcc_any(em)", C.Block((C.Line(f"goto {end};"),)), None))
        return out

    def phi_moves(self, phis: tuple[ir.Phi, ...], side: str) -> list[C.CStmt]:
        out = []
        for p in phis:
            src = p.then if side == "then" else p.other
            out.append(C.Line(f"t{p.dst.id} = {self.v(src) if p.dst in self.varying else f't{src.id}'};"))
        return out

    # ------------------------------------------------------------ operations

    def let(self, s: ir.Let) -> list[C.CStmt]:
        op, a = s.op, s.args
        if any(self.lane_major(x) for x in a):
            return self.per_lane_use(s)
        if op == "nbhd_load":
            return self.per_lane_nbhd_load(s)
        d = self.vary(s.dst)
        k, n = self.kinds[s.dst]
        L = lambda text: [C.Line(f"{d} = {text};")]
        if s.attr("site") is not None:
            # checked int arithmetic (runtime/src/intops.c): its error names the strand
            xs = "".join(f", {self.v(x)}[l]" for x in a)
            call = f"dcc_{op}_ck(X, {c_string(str(s.attr('site')))}{xs})"
            # a lane whose operation fails stops (as one strand stops at its first error)
            return [C.ForStmt("int l = 0; l < DCC_LANES; l++", C.Block((
                C.IfStmt("em[l]", C.Block((
                    C.Line("X->self = ids[l];"), C.Line("int was = X->failed;"), C.Line("X->failed = 0;"),
                    C.Line(f"{d}[l] = {call};"),
                    C.IfStmt("X->failed", C.Block((C.Line("(*fl)[l] = -1;"),)), None),
                    C.Line("X->failed |= was;"))), None),))),
                    C.Line("em &= ~*fl;")]
        if op in ARITH:
            return L(f"{self.v(a[0])} {BINOPS[op]} {self.v(a[1])}")
        if op in COMPARE:
            return L(f"__builtin_convertvector({self.v(a[0])} {BINOPS[op]} {self.v(a[1])}, dcc_lm)")
        if op in ("idiv", "imod"):
            x, y = self.v(a[0]), self.v(a[1])
            return [C.Line(f"for (int l = 0; l < DCC_LANES; l++) {d}[l] = em[l] ? {x}[l] {BINOPS[op]} {y}[l] : 0;")]
        match op:
            case "and" | "or":
                return L(f"{self.v(a[0])} {'&' if op == 'and' else '|'} {self.v(a[1])}")
            case "beq" | "bne":
                return L(f"__builtin_convertvector({self.v(a[0])} {BINOPS[op]} {self.v(a[1])}, dcc_lm)")
            case "not" | "rneg" | "ineg" | "rsqrt" | "rabs":
                return L(UNARY[op].format(x=self.v(a[0]), k=k))
            case "rfn" | "rfn2":
                fn = str(s.attr("fn"))
                fn = fn if s.dst.ty == WREAL else f"DCC_MATH({fn})"
                xs = ", ".join(f"{self.v(x)}[l]" for x in a)
                return [C.Line(f"for (int l = 0; l < DCC_LANES; l++) {d}[l] = em[l] ? {fn}({xs}) : 0;")]
            case "rsgn":
                x = self.v(a[0])
                return L(f"dcc_bl_{k}(__builtin_convertvector({x} > 0, dcc_lm), dcc_splat_{k}(1), "
                         f"dcc_bl_{k}(__builtin_convertvector({x} < 0, dcc_lm), dcc_splat_{k}(-1), dcc_splat_{k}(0)))")
            case "r2w":
                return L(f"__builtin_convertvector({self.v(a[0])}, dcc_lw)")
            case "w2r" | "int2real":
                return L(f"__builtin_convertvector({self.v(a[0])}, dcc_lr)")
            case "rmin" | "imin" | "rmax" | "imax":
                x, y = self.v(a[0]), self.v(a[1])
                cmp = "<" if op.endswith("min") else ">"
                return L(f"{BLEND[k]}(__builtin_convertvector({x} {cmp} {y}, dcc_lm), {x}, {y})")
            case "iabs":
                x = self.v(a[0])
                return L(f"dcc_bl_i(__builtin_convertvector({x} < 0, dcc_lm), -{x}, {x})")
            case "rclamp":
                lo, hi, x = (self.v(t) for t in a)
                return L(f"dcc_bl_{k}(__builtin_convertvector({x} > {lo}, dcc_lm), "
                         f"dcc_bl_{k}(__builtin_convertvector({x} < {hi}, dcc_lm), {x}, {hi}), {lo})")
            case "select":
                if n:
                    raise NoLanes("select of arrays")
                if a[0] not in self.varying:
                    return L(f"t{a[0].id} ? {self.v(a[1], k)} : {self.v(a[2], k)}")
                return L(f"{BLEND[k]}({self.v(a[0])}, {self.v(a[1], k)}, {self.v(a[2], k)})")
            case "ifloor":
                if lane_kind(a[0].ty)[0] != "r":
                    raise NoLanes("ifloor of a wide value")
                return L(f"dcc_lifloor({self.v(a[0])})")
            case "ictl":
                ctl = index_control(s.attr("ctl"))
                axis = int(s.attr("axis"))
                x = self.v(a[1])
                if ctl == "clamp":
                    return L(clamp_index(x, f"t{a[0].id}->size[{axis}]"))
                return [C.Line(f"for (int l = 0; l < DCC_LANES; l++) "
                               f"{d}[l] = dcc_{ctl}_index({x}[l], t{a[0].id}->size[{axis}]);")]
            case "img_load":
                return self.img_load(s, d)
            case "vload_row":
                return self.vload_row(s, d, n)
            case "aget" | "vlane":
                return L(self.c(a[0], int(s.attr("i"))))
            case "pack":
                return [C.Line(f"{d}[{i}] = {self.v(x, k)};") for i, x in enumerate(a)]
            case "vsplat":
                return [C.Line(f"{d}[{i}] = {self.v(a[0])};") for i in range(n)]
            case "vmul" | "vadd":
                o = "*" if op == "vmul" else "+"
                return [C.Line(f"{d}[{i}] = {self.c(a[0], i)} {o} {self.c(a[1], i)};") for i in range(n)]
            case "vdot":
                return L(self.dot(a[0], a[1], a[0].ty[1]))
            case "vdott":
                w, *rows = a
                return [C.Line(f"{d}[{i}] = {self.dot(w, r, n)};") for i, r in enumerate(rows)]
            case "sepdot":
                return self.sepdot(s, d, n)
            case "eigen2" | "eigen3":
                return self.eigen(s, d)
        raise NoLanes(op)

    def dot(self, a: ir.Temp, b: ir.Temp, n: int) -> str:
        """dcc_vdot{n}: the lane products summed left to right."""
        total = f"{self.c(a, 0)} * {self.c(b, 0)}"
        for i in range(1, n):
            total = f"({total}) + {self.c(a, i)} * {self.c(b, i)}"
        return total

    def offset(self, img: str, ix: str, iy: str, iz: str) -> str:
        """The voxel offsets of the lanes (dcc_lanes_ok: every image has fewer than
        2^31 values, so dcc_int lanes hold them); 0 where a lane does not load."""
        return (f"dcc_bl_i(em, (({iz} * dcc_splat_i({img}->size[1]) + {iy}) * dcc_splat_i({img}->size[0]) + {ix}), "
                f"dcc_splat_i(0))")

    def img_load(self, s: ir.Let, d: str) -> list[C.CStmt]:
        img, ix, iy, iz = s.args
        nc = img.ty.shape
        ncomp = math.prod(nc) if nc else 1
        off = self.offset(f"t{img.id}", self.v(ix), self.v(iy), self.v(iz))
        if ncomp > 1:
            off = f"({off}) * {ncomp} + {int(s.attr('comp'))}"
        return [C.Line(f"{d} = dcc_lgather(t{img.id}->data, {off}, em);")]

    def vload_row(self, s: ir.Let, d: str, n: int) -> list[C.CStmt]:
        """A row of n voxels along x per lane: row loads (or gathers); with border
        control, those where every lane's row is inside the image, else a gather
        per voxel at its controlled index."""
        img, ix, iy, iz = s.args
        im = f"t{img.id}"
        off = self.offset(im, self.v(ix), self.v(iy), self.v(iz))
        if n in (2, 4):
            whole = C.Line(f"dcc_lrows{n}({im}->data, {off}, em, {d});")
        else:
            whole = C.Line(f"dcc_lgathers({im}->data, {off}, em, {n}, {d});")
        ctl = s.attr("ctl")
        if ctl is None:
            return [whole]
        # where a lane's row crosses the border, each voxel is a gather at its
        # controlled index (vector code: a loop over the lanes writing voxels one by
        # one into the rows took gcc 2x as long on Appendix A's update)
        c = index_control(ctl)
        x, size = self.v(ix), f"{im}->size[0]"
        each: list[C.CStmt] = []
        for k in range(n):
            xk = f"({x} + {k})"
            if c == "clamp":
                ik = clamp_index(xk, size)
            else:
                ik = f"ix{k}"
                each += [C.Line(f"dcc_li {ik};"),
                         C.Line(f"for (int l = 0; l < DCC_LANES; l++) {ik}[l] = dcc_{c}_index({xk}[l], {size});")]
            each.append(C.Line(f"{d}[{k}] = dcc_lgather({im}->data, {self.offset(im, ik, self.v(iy), self.v(iz))}, em);"))
        inside = f"__builtin_convertvector(({x} >= 0) & ({x} <= dcc_splat_i({size} - {n})), dcc_lm)"
        return [C.IfStmt(f"!dcc_any(em & ~{inside})", C.Block((whole,)), C.Block(tuple(each)))]

    def sepdot(self, s: ir.Let, d: str, m: int) -> list[C.CStmt]:
        src, w = s.args
        ln = int(s.attr("len"))
        inner = f"{d}[j] = {d}[j] + {self.c(w, 'i')} * {self.c(src, f'i * {m} + j')};"
        return [C.ForStmt(f"int j = 0; j < {m}; j++",
                          C.Block((C.Line(f"{d}[j] = {self.c(w, '0')} * {self.c(src, 'j')};"),))),
                C.ForStmt(f"int i = 1; i < {ln}; i++",
                          C.Block((C.ForStmt(f"int j = 0; j < {m}; j++", C.Block((C.Line(inner),))),)))]

    def per_lane_nbhd_load(self, s: ir.Let) -> list[C.CStmt]:
        """Each lane's neighbourhood with dcc_load_nbhd, into its own row of
        t[DCC_LANES][n] (lanes that do not load leave theirs unset)."""
        img, *corner = s.args
        name = f"t{s.dst.id}"
        self.per_lane.add(s.dst)
        self.decls[name] = f"dcc_real {name}[DCC_LANES][{s.dst.ty[1]}];"
        cs = [f"{self.v(c)}[l]" for c in corner] + ["0"] * (3 - len(corner))
        ctl = "DCC_CTL_" + str(s.attr("ctl")).upper()
        call = (f"dcc_load_nbhd(t{img.id}, {len(corner)}, {int(s.attr('w'))}, {int(s.attr('ncomp'))}, {ctl}, "
                f"{', '.join(cs)}, {name}[l]);")
        return [C.ForStmt("int l = 0; l < DCC_LANES; l++", C.Block((C.IfStmt("em[l]", C.Block((C.Line(call),)), None),)))]

    def per_lane_use(self, s: ir.Let) -> list[C.CStmt]:
        """An operation on a lane-by-lane array: its widening (recorded, no code),
        a component of it, or its first separable sum (the one-strand dcc_sepdot
        per lane, with that lane's weights; the m sums become lane vectors)."""
        src = s.args[0]
        if s.op == "awiden" and src in self.per_lane:
            self.widened[s.dst] = src
            return []
        base = self.widened.get(src, src)
        wide = src in self.widened
        if s.op == "aget":
            d = self.vary(s.dst)
            cast = "(double)" if wide else ""
            return [C.Line(f"for (int l = 0; l < DCC_LANES; l++) "
                           f"{d}[l] = em[l] ? {cast}t{base.id}[l][{int(s.attr('i'))}] : 0;")]
        if s.op != "sepdot" or any(self.lane_major(x) for x in s.args[1:]):
            raise NoLanes(f"{s.op} of a neighbourhood")
        w = s.args[1]
        d = self.vary(s.dst)
        m, ln = s.dst.ty[1], int(s.attr("len"))
        et = "double" if s.dst.ty[0] == "warray" else "dcc_real"
        fn = "dcc_sepdot_widen" if wide else ("dcc_sepdot_wide" if et == "double" else "dcc_sepdot")
        wl = f"t{w.id}[i][l]" if w in self.varying else f"t{w.id}[i]"
        return [C.ForStmt("int l = 0; l < DCC_LANES; l++", C.Block((C.IfStmt("em[l]", C.Block((
            C.Line(f"{et} wl[{ln}], sl[{m}];"),
            C.Line(f"for (int i = 0; i < {ln}; i++) wl[i] = {wl};"),
            C.Line(f"{fn}(t{base.id}[l], wl, {m}, {ln}, sl);"),
            C.Line(f"for (int j = 0; j < {m}; j++) {d}[j][l] = sl[j];"))), None),)))]

    def eigen(self, s: ir.Let, d: str) -> list[C.CStmt]:
        nd = 2 if s.op == "eigen2" else 3
        m = s.args[0]
        mn = m.ty[1]
        mk = lane_kind(m.ty)[0]
        if mk != "r":
            raise NoLanes("eigen of wide values")
        if nd == 3 and mn == 9 and m in self.varying:
            self.eigen3 = True                # templates/eigen_lanes.h
            return [C.Line(f"dcc_evecs3_lanes(t{m.id}, em, {d});")]
        src = f"t{m.id}[k][l]" if m in self.varying else f"t{m.id}[k]"
        return [C.ForStmt("int l = 0; l < DCC_LANES; l++", C.Block((
            C.IfStmt("em[l]", C.Block((
                C.Line(f"dcc_real mm[{mn}], v[{nd + nd * nd}];"),
                C.Line(f"for (int k = 0; k < {mn}; k++) mm[k] = {src};"),
                C.Line(f"dcc_evecs{nd}(mm, v, v + {nd});"),
                C.Line(f"for (int k = 0; k < {nd + nd * nd}; k++) {d}[k][l] = v[k];"))), None),)))]


def lanes_code(mod: ir.Module) -> LanesCode | None:
    """The lanes' C text, or None where the one-strand scheduler stays."""
    f = mod.func("update")
    if f is None or mod.info.get("bsp") or mod.info.get("no_lanes"):
        return None
    stab = mod.func("stabilize")
    for fn in (f, stab):
        if fn is not None and any(isinstance(s, ir.Print | ir.StrandLoop | ir.New | ir.Action) for s in ir.walk(fn.body)):
            return None
    lets = [s for s in ir.walk(f.body) if isinstance(s, ir.Let)]
    if len(lets) > MAX_LETS or ir.always_exits(f.body, ("stabilize", "die")) \
            or any(s.op == "nbhd_load" and s.dst.ty[1] > MAX_NBHD for s in lets):
        return None
    try:
        fields = state_fields(mod)
        le = LaneEmitter()
        stmts = le.body(f.body, "dcc_lend")
    except NoLanes:
        return None
    images = sorted({s.slot.name for s in ir.walk(f.body) if isinstance(s, ir.GetSlot) and s.slot.kind == "input"
                     and isinstance(s.slot.ty, ImageTy)})
    struct = ["typedef struct {"]
    for member, k, n in fields:
        struct.append(f"    {LANE_TYPE[k]} sv_{member}{f'[{n}]' if n else ''};")
    struct.append("    int dcc_unused;")
    struct.append("} dcc_lanes_t;")
    put, get = [], []
    for member, k, n in fields:
        for i in range(n) if n else [None]:
            m = f"sv_{member}" + (f"[{i}]" if i is not None else "")
            if k == "b":
                put.append(f"    L->{m}[l] = s->{m} ? -1 : 0;")
                get.append(f"    s->{m} = L->{m}[l] != 0;")
            else:
                put.append(f"    L->{m}[l] = s->{m};")
                get.append(f"    s->{m} = L->{m}[l];")
    locals_ = []
    for base, (k, n) in sorted(le.locals.items()):
        name = "lv_" + _cname(base)
        locals_.append(C.Line(f"{LANE_TYPE[k]} {name}[{n}];" if n else f"{LANE_TYPE[k]} {name} = {{0}};"))
        if n:
            locals_.append(C.Line(f"memset({name}, 0, sizeof {name});"))
    decls = [C.Line(d) for _, d in sorted({**le.sc.decls, **le.decls}.items(), key=lambda kv: int(kv[0][1:]))]
    body = ([C.Line("(void)G;"), C.Line("(void)X;"), C.Line("(void)ids;"), C.Line("(void)fl;"), C.Line("(void)L;"), C.Line("dcc_li rs = dcc_splat_i(DCC_ACTIVE);")]
            + locals_ + decls + stmts + ([C.Line("dcc_lend:;")] if "dcc_lend" in le.gotos else [])
            + [C.Line("return rs;")])
    sig = ("static inline __attribute__((always_inline)) dcc_li dcc_strand_update_lanes("
           "const dcc_globals_t *restrict G, dcc_lanes_t *restrict L, dcc_ctx *X, dcc_lm em, "
           "const uint32_t *restrict ids, dcc_lm *restrict fl)")
    ok = " && ".join(f"dcc_image_fits_lanes(&G->in_{_cname(n)})" for n in images) or "1"
    # sums widened to double in a float build (formulas evaluated in double): as many
    # lanes as the target's vectors hold doubles (lanes.h), so that each double
    # value is one native vector.  A few double values (the ray distances that
    # accumulate in double: dcc.lowir.widen_state) keep the float lanes: with 4
    # lanes Appendix A's renderer ran as fast as one strand at a time
    wide = any(s.op == "awiden" for s in lets)
    head = [
        *(["#define DCC_WIDE_LANES 1"] if wide else []),
        (TEMPLATES / "lanes.h").read_text(),
        *([(TEMPLATES / "eigen_lanes.h").read_text()] if le.eigen3 else []),
        "/* ---- SIMD across strands (dcc/codegen_c/lanes.py) ---- */",
        "\n".join(struct),
        "DCC_FN void dcc_run_block_lanes(dcc_ctx *X, uint32_t begin, uint32_t end, uint32_t limit);",
        "DCC_FN void dcc_run_block(dcc_ctx *X, uint32_t begin, uint32_t end, uint32_t limit);",
    ]
    unit = [
        "static inline void dcc_lanes_put(dcc_lanes_t *L, int l, const dcc_strand_t *s)\n{",
        *put, "}",
        "static inline void dcc_lanes_get(const dcc_lanes_t *L, int l, dcc_strand_t *s)\n{",
        *get, "}",
        f"static int dcc_lanes_ok(const dcc_globals_t *G)\n{{\n    (void)G;\n    return {ok};\n}}",
        # a value a masked branch computes is read only in the lanes that ran the
        # branch; gcc cannot see that (it would warn of the other lanes)
        '#pragma GCC diagnostic push',
        '#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"',
        '#pragma GCC diagnostic ignored "-Wuninitialized"',
        C.print_func(C.Func(sig, C.Block(tuple(body)))),
        '#pragma GCC diagnostic pop',
        (TEMPLATES / "lanes_run.c").read_text(),
    ]
    return LanesCode("\n".join(head), "\n".join(unit))


@dataclass(frozen=True)
class LanesCode:
    """The lanes' C text in the two places dcc.codegen_c.emit puts it: `head`
    (lane types and helpers, the lanes' state struct, the schedulers' prototypes:
    before the generated functions, in every translation unit of a split build)
    and `unit` (the transfers of state, the lanes update and the lanes scheduler,
    which inlines it: a function of its own, which a split build compiles beside
    the one-strand update, gcc's other large function)."""
    head: str
    unit: str
