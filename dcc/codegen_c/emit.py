"""LowIR -> C text (phase `c`).

Expects a LowIR module: scalar temps, component slots (`name#i`), structured
If/Loop/Exit.  Each temp becomes a C local declared at the top of its function
(a value computed in one branch may be reused after an If that exports it) and
assigned once where LowIR defines it; phis are assigned in both branches; slots
become fields
of the globals struct `G` (inputs `in_*`, globals `gv_*`), of the strand
struct `self` (`sv_*`), or C locals (`lv_*`).  Generated names come from temp
numbers and source names only, so the text is deterministic.  The fixed parts
(block functions, the program descriptor) live in templates/program.c, an
executable's main (argument table use, output writing) in templates/main.c;
this module fills in their `@@NAME@@` holes.  With `with_main=False` the text
stops after program.c, for dcc.codegen_c.library to add the library API.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from dcc import ir
from dcc.codegen_c import cast as C
from dcc.diagnostics import InternalError
from dcc.lowir.from_mid import scalar_of, shape_of
from dcc.lowir.wide import WREAL
from dcc.types import (
    BOOL,
    INT,
    STRING,
    BoolTy,
    ImageTy,
    IntTy,
    SeqTy,
    StrandTy,
    StringTy,
    TensorTy,
)

TEMPLATES = Path(__file__).parent / "templates"

BINOPS = {
    "radd": "+", "rsub": "-", "rmul": "*", "rdiv": "/",
    "iadd": "+", "isub": "-", "imul": "*", "idiv": "/", "imod": "%",
    "rlt": "<", "rle": "<=", "rgt": ">", "rge": ">=", "req": "==", "rne": "!=",
    "ilt": "<", "ile": "<=", "igt": ">", "ige": ">=", "ieq": "==", "ine": "!=",
    "beq": "==", "bne": "!=", "and": "&&", "or": "||",
}
MATH1 = {"rsqrt": "sqrt", "rabs": "fabs"}
# the program's int arithmetic, with a "site" attribute: checked (runtime/include/dcc/intops.h)
CHECKED_INT_OPS = frozenset({"iadd", "isub", "imul", "idiv", "imod", "ineg", "iabs"})


def ctype(ty: object) -> str:
    match ty:
        case SeqTy(n=None):
            return "const dcc_seq *"
        case TensorTy() | SeqTy():
            return "dcc_real"
        case StrandTy():
            return "uint32_t"
        case ("iarray", _):
            return "dcc_int"
        case IntTy():
            return "dcc_int"
        case BoolTy():
            return "bool"
        case StringTy():
            return "const char *"
        case ImageTy():
            return "const dcc_image *"
        case ("rarray", _):
            return "dcc_real"
        case ("warray", _):
            return "double"
        case ("barray", _):
            return "bool"
        case ("vec", n):
            return f"dcc_vec{vec_width(n)}"
        case ("wvec", n):
            return f"dcc_wvec{vec_width(n)}"
        case ("wreal",):
            return "double"
    raise InternalError(f"c: no C type for {ty}")


def vec_width(n: int) -> int:
    """Storage width of an n-lane short vector: the next power of two (unused lanes are 0)."""
    w = 2
    while w < n:
        w *= 2
    return w


def _vdot(n: int) -> str:
    """Lane products summed left to right, as the scalar code adds them."""
    w = vec_width(n)
    total = "p[0]"
    for i in range(1, n):
        total = f"({total} + p[{i}])" if i < n - 1 else f"{total} + p[{i}]"
    return (f"static inline dcc_real dcc_vdot{n}(dcc_vec{w} a, dcc_vec{w} b)\n{{\n"
            f"    dcc_vec{w} p = a * b;\n    return {total};\n}}")


def _vdott(n: int) -> str:
    """dcc_vdott{n}(w, r_0 .. r_{n-1}): lane i = dcc_vdot{n}(w, r_i), the same sums in
    the same order, vertically: the products are transposed (lane j of column c_j
    holds p_i[j]) and the columns added left to right."""
    rs = ", ".join(f"dcc_vec{n} r{i}" for i in range(n))
    body = [f"    dcc_vec{n} " + ", ".join(f"p{i} = w * r{i}" for i in range(n)) + ";"]
    if n == 2:
        body += ["    dcc_vec2 c0 = DCC_SHUF2(p0, p1, 0, 2), c1 = DCC_SHUF2(p0, p1, 1, 3);",
                 "    return c0 + c1;"]
    else:
        body += ["    dcc_vec4 t0 = DCC_SHUF4(p0, p1, 0, 4, 1, 5), t1 = DCC_SHUF4(p2, p3, 0, 4, 1, 5);",
                 "    dcc_vec4 t2 = DCC_SHUF4(p0, p1, 2, 6, 3, 7), t3 = DCC_SHUF4(p2, p3, 2, 6, 3, 7);",
                 "    dcc_vec4 c0 = DCC_SHUF4(t0, t1, 0, 1, 4, 5), c1 = DCC_SHUF4(t0, t1, 2, 3, 6, 7);",
                 "    dcc_vec4 c2 = DCC_SHUF4(t2, t3, 0, 1, 4, 5), c3 = DCC_SHUF4(t2, t3, 2, 3, 6, 7);",
                 "    return ((c0 + c1) + c2) + c3;"]
    return (f"static inline dcc_vec{n} dcc_vdott{n}(dcc_vec{n} w, {rs})\n{{\n" + "\n".join(body) + "\n}")


SHUFFLE_MACROS = [
    "#if defined(__clang__) || __GNUC__ >= 12",
    "#define DCC_SHUF2(a, b, i, j) __builtin_shufflevector(a, b, i, j)",
    "#define DCC_SHUF4(a, b, i, j, k, l) __builtin_shufflevector(a, b, i, j, k, l)",
    "#else /* older GCC: __builtin_shuffle with an integer mask of the lane size */",
    "#ifdef DCC_DOUBLE",
    "typedef long long dcc_lane_t;",
    "#else",
    "typedef int dcc_lane_t;",
    "#endif",
    "typedef dcc_lane_t dcc_mask2 __attribute__((vector_size(2 * sizeof(dcc_lane_t))));",
    "typedef dcc_lane_t dcc_mask4 __attribute__((vector_size(4 * sizeof(dcc_lane_t))));",
    "#define DCC_SHUF2(a, b, i, j) __builtin_shuffle(a, b, (dcc_mask2){i, j})",
    "#define DCC_SHUF4(a, b, i, j, k, l) __builtin_shuffle(a, b, (dcc_mask4){i, j, k, l})",
    "#endif",
]


VECTOR_PRELUDE = [
    "/* short vectors (GCC vector extension) for kernel weights and voxel rows */",
    *(f"typedef dcc_real dcc_vec{w} __attribute__((vector_size({w} * sizeof(dcc_real))));" for w in (2, 4, 8)),
    *(f"typedef double dcc_wvec{w} __attribute__((vector_size({w} * sizeof(double))));" for w in (2, 4, 8)),
    *(_vdot(n) for n in (2, 4, 6)),
    *SHUFFLE_MACROS,
    *(_vdott(n) for n in (2, 4)),
    *(f"static inline dcc_vec{w} dcc_vload{w}(const dcc_real *p)\n{{\n"
      f"    dcc_vec{w} v;\n    __builtin_memcpy(&v, p, sizeof v);\n    return v;\n}}" for w in (2, 4)),
    "",
]


def real_lit(v: float, cty: str = "dcc_real") -> str:
    if math.isnan(v):
        return f"(({cty})NAN)"
    if math.isinf(v):
        return f"(({cty})INFINITY)" if v > 0 else f"(-({cty})INFINITY)"
    text = repr(float(v))
    return f"(({cty}){text})"


def index_control(ctl: object) -> str:
    """The dcc_<ctl>_index function of a LowIR `ctl` attribute (safe: clamped)."""
    return {"safe": "clamp"}.get(str(ctl), str(ctl))


def c_string(s: str) -> str:
    out = []
    for ch in s:
        if ch in '"\\?':       # \? so that no ??= (or other trigraph) reaches the C compiler
            out.append("\\" + ch)
        elif ch == "\n":
            out.append("\\n")
        elif ch == "\t":
            out.append("\\t")
        elif ord(ch) < 32 or ord(ch) > 126:
            out.extend(f"\\{b:03o}" for b in ch.encode())
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def slot_field(name: str) -> str:
    """C member (and component index) of a slot name such as `pos#2`."""
    base, _, comp = name.partition("#")
    return base.replace("'", "_p").replace("$", "_") + (f"[{comp}]" if comp else "")


def slot_lvalue(s: ir.Slot) -> str:
    prefix = {"input": "G->in_", "global": "G->gv_", "state": "self->sv_", "local": "lv_"}[s.kind]
    return prefix + slot_field(s.name)


def is_dynseq(ty: object) -> bool:
    return isinstance(ty, SeqTy) and ty.n is None


SETS = {"all": "DCC_SET_ALL", "active": "DCC_SET_ACTIVE", "stable": "DCC_SET_STABLE"}


@dataclass
class FuncEmitter:
    kind: str                      # 'update', 'global', 'plain', 'grid'
    depth: int = 0                 # nesting depth of sphere() loops
    consts: dict[ir.Temp, object] = field(default_factory=dict)
    locals: dict[str, object] = field(default_factory=dict)
    # every temp is declared at the top of its function: values computed in a
    # branch may be reused after it (If.exports), so C block scoping cannot follow
    # the IR's; the zero initializers keep -Wmaybe-uninitialized quiet and cost nothing
    decls: dict[str, str] = field(default_factory=dict)
    ctypes: dict[str, tuple[str, int]] = field(default_factory=dict)   # name -> (C type, array length or 0)
    uses: dict[ir.Temp, int] | None = None       # use counts over the whole function (chunking)
    chunks: list[str] | None = None              # chunk functions made while emitting (C text)
    protos: list[str] = field(default_factory=list)  # their prototypes
    params: dict[ir.Temp, str] = field(default_factory=dict)   # the function's parameters, C types

    def declare(self, t: ir.Temp, ctype_: str, n: int = 0) -> str:
        name = self.name(t)
        self.ctypes[name] = (ctype_, n)
        if n:
            self.decls[name] = f"{ctype_} {name}[{n}];"
        elif ctype_.endswith("*"):
            self.decls[name] = f"{ctype_}{name} = NULL;"
        elif ctype_.startswith(("dcc_vec", "dcc_wvec")):
            self.decls[name] = f"{ctype_} {name} = {{0}};"
        else:
            self.decls[name] = f"{ctype_} {name} = 0;"
        return name

    def temp_decls(self) -> list[C.CStmt]:
        return [C.Line(d) for _, d in sorted(self.decls.items(), key=lambda kv: int(kv[0][1:]))]

    def name(self, t: ir.Temp) -> str:
        return f"t{t.id}"

    def body(self, body: ir.Body) -> list[C.CStmt]:
        out: list[C.CStmt] = []
        run: list[ir.Let] = []
        for s in body:
            if isinstance(s, ir.Let) and self.chunks is not None:
                run.append(s)
                continue
            out.extend(self.let_run(run))
            run = []
            out.extend(self.stmt(s))
        out.extend(self.let_run(run))
        return out

    # ------------------------------------------------------------ chunking
    # A C compiler's register allocation costs more than linearly in the length of
    # straight-line code (gcc's LRA: 2.1 of the 4 s of the crease renderer's build,
    # one 9,000-statement block).  A run of more than CHUNK_MIN Lets is therefore
    # emitted as calls of noinline functions of about CHUNK Lets each: the values a
    # piece needs are its parameters, the values later code needs come back through
    # pointers.  The arithmetic is the same, in the same order: bit-identical results.

    def let_run(self, run: list[ir.Let]) -> list[C.CStmt]:
        if len(run) < CHUNK_MIN:
            return [c for s in run for c in self.stmt(s)]
        out: list[C.CStmt] = []
        pieces = -(-len(run) // CHUNK)
        size = -(-len(run) // pieces)
        for k in range(0, len(run), size):
            out.extend(self.chunk(run[k:k + size]))
        return out

    def chunk(self, piece: list[ir.Let]) -> list[C.CStmt]:
        defined = {s.dst for s in piece}
        inner: dict[ir.Temp, int] = {}
        for s in piece:
            for a in s.args:
                inner[a] = inner.get(a, 0) + 1
        imports = sorted({a for s in piece for a in s.args if a not in defined}, key=lambda t: t.id)
        exports = [s.dst for s in piece if self.uses.get(s.dst, 0) > inner.get(s.dst, 0)]
        sub = FuncEmitter(self.kind, depth=self.depth)
        stmts = [c for s in piece for c in sub.stmt(s)]
        name = f"dcc_chunk{len(self.chunks)}"
        params = ["const dcc_globals_t *restrict G", "dcc_ctx *X"]
        call = ["G", "X"]
        for t in imports:
            params.append(self._param(t))
            call.append(self.name(t))
        # scalar exports come back through one array per C type, local to the call
        # (copied into the caller's temps after it), so the caller's temps never have
        # their address taken; array exports are written into the caller's array
        groups: dict[str, list[str]] = {}
        after: list[C.CStmt] = []
        for t in exports:
            n = self.name(t)
            self.decls[n] = sub.decls[n]
            self.ctypes[n] = ty, size = sub.ctypes[n]
            if size:
                params.append(f"{ty} *restrict o_{n}")
                stmts.append(C.Line(f"memcpy(o_{n}, {n}, sizeof {n});"))
                call.append(n)
                continue
            g = groups.setdefault(ty, [])
            gi = list(groups).index(ty)
            after.append(C.Line(f"{n} = cx{len(self.chunks)}_{gi}[{len(g)}];"))
            stmts.append(C.Line(f"o_{gi}[{len(g)}] = {n};"))
            g.append(n)
        decls = []
        for i, (ty, names) in enumerate(groups.items()):
            arr = f"cx{len(self.chunks)}_{i}"
            params.append(f"{ty} *restrict o_{i}")
            call.append(arr)
            decls.append(C.Line(f"{ty} {arr}[{len(names)}];"))
        body = [C.Line("(void)G;"), C.Line("(void)X;")] + sub.temp_decls() + stmts
        sig = f"DCC_FN __attribute__((noinline)) void {name}({', '.join(params)})"
        self.chunks.append(C.print_func(C.Func(sig, C.Block(tuple(body)))))
        self.protos.append(sig + ";")
        return [C.Block(tuple(decls) + (C.Line(f"{name}({', '.join(call)});"),) + tuple(after))]

    def _param(self, t: ir.Temp) -> str:
        n = self.name(t)
        if t in self.params:
            return f"{self.params[t]} {n}"
        if n not in self.ctypes:
            raise InternalError(f"c: chunk import {n} has no declaration")
        ty, size = self.ctypes[n]
        if size:
            return f"const {ty} *restrict {n}"
        return f"{ty}{'' if ty.endswith('*') else ' '}{n}"

    def stmt(self, s: ir.Stmt) -> list[C.CStmt]:
        match s:
            case ir.Let(dst=d, op=op):
                if op == "pack":
                    t = self.declare(d, ctype(d.ty), len(s.args))
                    return [C.Line(f"{t}[{i}] = {self.name(a)};") for i, a in enumerate(s.args)]
                if op == "nbhd_load":
                    t = self.declare(d, "dcc_real", d.ty[1])
                    img, *corner = (self.name(a) for a in s.args)
                    corner += ["0"] * (3 - len(corner))
                    ctl = "DCC_CTL_" + str(s.attr("ctl")).upper()
                    return [C.Line(f"dcc_load_nbhd({img}, {len(s.args) - 1}, {int(s.attr('w'))}, "
                                   f"{int(s.attr('ncomp'))}, {ctl}, {', '.join(corner)}, {t});")]
                if op == "sepdot":
                    t = self.declare(d, ctype(d.ty), d.ty[1])
                    nc, ln = int(s.attr("nc")), int(s.attr("len"))
                    src, w = (self.name(a) for a in s.args)
                    fn = "dcc_sepdot_wide" if d.ty[0] == "warray" else "dcc_sepdot"
                    return [C.Line(f"{fn}({src}, {w}, {d.ty[1]}, {ln}, {t});")]
                if op == "awiden":
                    t = self.declare(d, "double", d.ty[1])
                    return [C.Line(f"for (int k = 0; k < {d.ty[1]}; k++) {t}[k] = (double){self.name(s.args[0])}[k];")]
                if op == "call":
                    t = self.declare(d, ctype(d.ty), d.ty[1])
                    args = "".join(f", {self.name(a)}" for a in s.args)
                    return [C.Line(f"{func_cname(str(s.attr('func')))}(G, X{args}, {t});")]
                if op in ("eigen2", "eigen3"):
                    n = 2 if op == "eigen2" else 3
                    t = self.declare(d, "dcc_real", n + n * n)
                    return [C.Line(f"dcc_evecs{n}({self.name(s.args[0])}, {t}, {t} + {n});")]
                if op == "const":
                    self.consts[d] = s.attr("value")
                return [C.Line(f"{self.declare(d, ctype(d.ty))} = {self.expr(s)};")]
            case ir.GetSlot(dst=d, slot=slot):
                self.note_local(slot)
                ty = "const dcc_image *" if isinstance(slot.ty, ImageTy) else ctype(d.ty)
                # images and sequence inputs are stored in G; sequence values are pointers to them
                ref = "&" if isinstance(slot.ty, ImageTy) or (is_dynseq(slot.ty) and slot.kind == "input") else ""
                return [C.Line(f"{self.declare(d, ty)} = {ref}{slot_lvalue(slot)};")]
            case ir.SetSlot(slot=slot, value=v):
                self.note_local(slot)
                return [C.Line(f"{slot_lvalue(slot)} = {self.name(v)};")]
            case ir.If(cond=c, then=t, other=o, phis=phis):
                for p in phis:
                    self.declare(p.dst, ctype(p.dst.ty))
                tb = self.body(t) + [C.Line(f"{self.name(p.dst)} = {self.name(p.then)};") for p in phis]
                ob = self.body(o) + [C.Line(f"{self.name(p.dst)} = {self.name(p.other)};") for p in phis]
                return [C.IfStmt(self.name(c), C.Block(tuple(tb)), C.Block(tuple(ob)))]
            case ir.Loop(var=v, lo=lo, hi=hi, body=b):
                self.declare(v, "dcc_int")
                head = f"{self.name(v)} = {self.name(lo)}; {self.name(v)} <= {self.name(hi)}; {self.name(v)}++"
                return [C.ForStmt(head, C.Block(tuple(self.body(b))))]
            case ir.StrandLoop():
                return self.strand_loop(s)
            case ir.New(args=args):
                call = ", ".join(["G", "nb", "X"] + [self.name(a) for a in args])
                return [C.Block((C.Line("dcc_strand_t *nb = dcc_spawn(X);"),
                                 C.IfStmt("nb", C.Block((C.Line(f"dcc_strand_new({call});"),)), None)))]
            case ir.Action(kind=k):
                return [C.Line(f"dcc_{k}(X);")]
            case ir.Exit(kind=k):
                if self.kind == "global" and k == "continue":
                    return [C.Line("return;")]
                if self.kind != "update":
                    raise InternalError(f"c: '{k}' outside a strand update")
                if k == "stabilize":
                    return [C.Line("dcc_strand_stabilize(G, self, X);"), C.Line("return DCC_STABILIZE;")]
                return [C.Line("return DCC_DIE;" if k == "die" else "return DCC_ACTIVE;")]
            case ir.Return(values=vs):
                return [C.Line(f"out[{i}] = {self.name(v)};") for i, v in enumerate(vs)] + [C.Line("return;")]
            case ir.Print(args=args):
                return [C.Line(self.print_call(a)) for a in args] + [C.Line("dcc_print_end(X);")]
        raise InternalError(f"c: unexpected statement {s}")

    def strand_loop(self, s: ir.StrandLoop) -> list[C.CStmt]:
        """sphere(): the ids the runtime found, ascending; a strand set: the array in
        order, filtered by status.  The loop variable is the strand's index."""
        v = self.declare(s.var, "uint32_t")
        if s.source != "sphere":
            body = C.IfStmt(f"dcc_in_set(X->status[{v}], {SETS[s.source]})",
                            C.Block((C.Line(f"(void){v};"), *self.body(s.body))), None)
            return [C.ForStmt(f"{v} = 0; {v} < X->n; {v}++", C.Block((body,)))]
        *centre, r = (self.name(a) for a in s.args)
        d = self.depth
        if d >= 8:
            raise InternalError("c: sphere() loops nested more than 8 deep")
        self.depth += 1
        body = self.body(s.body)
        self.depth -= 1
        k = f"qk{d}"
        return [C.Line(f"dcc_sphere(X, (const dcc_real[]){{{', '.join(centre)}}}, {r}, {d});"),
                C.ForStmt(f"uint32_t {k} = 0; {k} < X->nbr[{d}].len; {k}++",
                          C.Block((C.Line(f"{v} = X->nbr[{d}].ids[{k}];"), C.Line(f"(void){v};"), *body)))]

    def note_local(self, slot: ir.Slot) -> None:
        if slot.kind == "local":
            base = slot.name.partition("#")[0]
            n = int(slot.name.partition("#")[2] or 0) + 1
            prev = self.locals.get(base)
            self.locals[base] = (slot.ty, max(n, prev[1] if prev else 0), "#" in slot.name)

    def local_decls(self) -> list[C.CStmt]:
        out = []
        for base, (ty, n, is_arr) in sorted(self.locals.items()):
            name = "lv_" + base.replace("'", "_p").replace("$", "_")
            init = "0" if ty != STRING else '""'
            out.append(C.Line(f"{ctype(ty)} {name}{f'[{n}]' if is_arr else ''}"
                              f"{' = {0}' if is_arr else f' = {init}'};"))
        return out

    def print_call(self, a: ir.Temp) -> str:
        n = self.name(a)
        if is_dynseq(a.ty):
            ety, nest, dims = a.ty.elem, "", []
            while isinstance(ety, SeqTy) and ety.n is not None:
                nest, dims, ety = nest + "{", dims + [ety.n], ety.elem
            if isinstance(ety, TensorTy):
                nest, dims = nest + "[" * len(ety.shape), dims + list(ety.shape)
            kind = 1 if isinstance(ety, IntTy) else 2 if isinstance(ety, BoolTy) else 0
            return (f"dcc_sb_seq(X->pr, {n}, {kind}, {len(dims)}, (const int[]){{{', '.join(map(str, dims)) or '0'}}}, "
                    f"{c_string(nest)});")
        match a.ty:
            case StringTy():
                return f"dcc_sb_puts(X->pr, {n});"
            case IntTy():
                return f"dcc_sb_int(X->pr, {n});"
            case BoolTy():
                return f"dcc_sb_bool(X->pr, {n});"
            case _:
                return f"dcc_sb_real(X->pr, {n});"

    def dseq(self, s: ir.Let, a: list[str]) -> str:
        """A new dynamic sequence (runtime/src/dseq.c); elements are compound literals of
        dcc_real or dcc_int (bools become 0/1)."""
        ncomp, int_kind = int(s.attr("ncomp")), s.attr("kind") == "int"
        kind = "DCC_SEQ_INT" if int_kind else "DCC_SEQ_REAL"
        ety = "dcc_int" if int_kind else "dcc_real"

        def lit(vals: list[str]) -> str:
            return f"(const {ety}[]){{{', '.join(f'({ety}){v}' for v in vals)}}}"
        match s.op:
            case "dseq_make":
                return f"dcc_seq_make(X, {int(s.attr('n'))}, {ncomp}, {kind}, {lit(a)})"
            case "dseq_append" | "dseq_push":
                fn = "dcc_seq_append" if s.op == "dseq_append" else "dcc_seq_push"
                return f"{fn}(X, {a[0]}, {lit(a[1:])}, {ncomp}, {kind})"
            case "dseq_prepend":
                return f"dcc_seq_prepend(X, {lit(a[1:])}, {a[0]}, {ncomp}, {kind})"
        return f"dcc_seq_concat(X, {a[0]}, {a[1]}, {ncomp}, {kind})"

    def expr(self, s: ir.Let) -> str:
        a = [self.name(x) for x in s.args]
        op = s.op
        if op in CHECKED_INT_OPS and s.attr("site") is not None:   # dcc/intops.h
            return f"dcc_{op}_ck(X, {c_string(str(s.attr('site')))}, {', '.join(a)})"
        if op in BINOPS:
            return f"{a[0]} {BINOPS[op]} {a[1]}"
        match op:
            case "const":
                v = s.attr("value")
                if s.dst.ty == BOOL:
                    return "true" if v else "false"
                if s.dst.ty == INT:
                    return str(int(v))
                if s.dst.ty == STRING:
                    return c_string(str(v))
                return real_lit(float(v), ctype(s.dst.ty))
            case "rneg" | "ineg":
                return f"-{a[0]}"
            case "not":
                return f"!{a[0]}"
            case "rsqrt" | "rabs" | "rfn" | "rfn2":
                # wide reals call the double libm functions, dcc_real ones the build's
                fn = MATH1[op] if op in MATH1 else str(s.attr("fn"))
                return f"{fn if s.dst.ty == WREAL else f'DCC_MATH({fn})'}({', '.join(a)})"
            case "rsgn":
                return f"({ctype(s.dst.ty)})(({a[0]} > 0) - ({a[0]} < 0))"
            case "r2w":
                return f"(double){a[0]}"
            case "w2r":
                return f"(dcc_real){a[0]}"
            case "rmin" | "imin":
                return f"({a[0]} < {a[1]} ? {a[0]} : {a[1]})"
            case "rmax" | "imax":
                return f"({a[0]} > {a[1]} ? {a[0]} : {a[1]})"
            case "iabs":
                return f"({a[0]} < 0 ? -{a[0]} : {a[0]})"
            case "rclamp":
                # clamp(lo, hi, x); a NaN x gives lo (the original lets NaN through):
                # an opacity clamp(0, 1, ...) of an undefined feature step is 0
                lo, hi, x = a
                return f"({x} > {lo} ? ({x} < {hi} ? {x} : {hi}) : {lo})"
            case "select":
                return f"{a[0]} ? {a[1]} : {a[2]}"
            case "int2real":
                return f"(dcc_real){a[0]}"
            case "ifloor":
                return f"dcc_ifloor({a[0]})"
            case "seq_str":
                return f"strcmp({a[0]}, {a[1]}) == 0"
            case "sne_str":
                return f"strcmp({a[0]}, {a[1]}) != 0"
            case "img_M":
                return f"{a[0]}->w2i[{3 * int(s.attr('i')) + int(s.attr('j'))}]"
            case "img_t":
                return f"{a[0]}->w2i_t[{int(s.attr('i'))}]"
            case "img_size":
                return f"{a[0]}->size[{int(s.attr('axis'))}]"
            case "ictl":
                return f"dcc_{index_control(s.attr('ctl'))}_index({a[1]}, {a[0]}->size[{int(s.attr('axis'))}])"
            case "img_load":
                img, ix, iy, iz = a
                nc = s.args[0].ty.shape
                ncomp = math.prod(nc) if nc else 1
                addr = f"((size_t)({iz}) * {img}->size[1] + (size_t)({iy})) * {img}->size[0] + (size_t)({ix})"
                if ncomp > 1:
                    addr = f"({addr}) * {ncomp} + {int(s.attr('comp'))}"
                return f"{img}->data[{addr}]"
            case "aget":
                return f"{a[0]}[{int(s.attr('i'))}]"
            case "aget_dyn":
                n, m, c = int(s.attr("n")), int(s.attr("ncomp")), int(s.attr("comp"))
                site = c_string(str(s.attr("site")))
                return (f"dcc_index_ok(X, {site}, (int64_t){a[1]}, {n}) ? "
                        f"{a[0]}[(size_t){a[1]} * {m} + {c}] : 0")
            case "strand_get":
                return f"((const dcc_strand_t *)X->in)[{a[0]}].sv_{slot_field(str(s.attr('name')))}"
            case "dseq_len":
                return f"dcc_seq_length({a[0]})"
            case "dseq_empty":
                return "&dcc_seq_empty"
            case "dseq_make" | "dseq_append" | "dseq_prepend" | "dseq_concat" | "dseq_push":
                return self.dseq(s, a)
            case "dseq_get":
                site = c_string(str(s.attr("site")))
                fn = "dcc_seq_real" if s.dst.ty not in (INT, BOOL) else "dcc_seq_int"
                call = f"{fn}({a[0]}, {a[1]}, {int(s.attr('comp'))}, X, {site})"
                return f"({call} != 0)" if s.dst.ty == BOOL else call
            case "num_active" | "num_stable" | "num_strands":
                return f"(dcc_int)dcc_{op}(X)"
            case "int_extreme":
                return "DCC_INT_MIN" if s.attr("which") == "min" else "DCC_INT_MAX"
            case "vconst":
                lane = "double" if s.dst.ty[0] == "wvec" else "dcc_real"
                vals = ", ".join(real_lit(v, lane) for v in s.attr("values"))
                return f"({ctype(s.dst.ty)}){{{vals}}}"
            case "vsplat":
                return f"({ctype(s.dst.ty)}){{{', '.join([a[0]] * s.dst.ty[1])}}}"
            case "vmul" | "vadd":
                return f"{a[0]} {'*' if op == 'vmul' else '+'} {a[1]}"
            case "vlane":
                return f"{a[0]}[{int(s.attr('i'))}]"
            case "vdot":
                return f"dcc_vdot{s.args[0].ty[1]}({a[0]}, {a[1]})"
            case "vdott":
                return f"dcc_vdott{s.dst.ty[1]}({', '.join(a)})"
            case "vload_row":
                img, ix, iy, iz = a
                n = s.dst.ty[1]
                row = f"((size_t)({iz}) * {img}->size[1] + (size_t)({iy})) * {img}->size[0]"
                addr = f"{row} + (size_t)({ix})"
                if n == vec_width(n):
                    whole = f"dcc_vload{n}(&{img}->data[{addr}])"
                else:
                    whole = f"(dcc_vec{vec_width(n)}){{{', '.join(f'{img}->data[{addr} + {k}]' for k in range(n))}}}"
                ctl = s.attr("ctl")
                if ctl is None:
                    return whole
                # border control: whole where the row is inside the image, else value by value
                fn = f"dcc_{index_control(ctl)}_index"
                each = ", ".join(f"{img}->data[{row} + (size_t){fn}({ix} + {k}, {img}->size[0])]" for k in range(n))
                return f"({ix} >= 0 && {ix} <= {img}->size[0] - {n} ? {whole} : (dcc_vec{vec_width(n)}){{{each}}})"
        raise InternalError(f"c: no C form for LowIR op '{op}'")


# ---------------------------------------------------------------- module


def _decl(ty: object, name: str) -> str:
    shape = shape_of(ty)
    n = math.prod(shape) if shape else 0
    if isinstance(ty, ImageTy):
        return f"dcc_image {name};\n    const char *{name}_path;"
    if is_dynseq(ty):
        if name.startswith("in_"):
            return f"dcc_seq {name};\n    const char *{name}_path;"
        return f"const dcc_seq *{name};"
    return f"{ctype(scalar_of(ty))} {name}{f'[{n}]' if n else ''};"


CHUNK_MIN = 1000   # straight-line Lets before a run is split into functions
CHUNK = 500       # Lets per function


def wide_state(mod: ir.Module) -> set[str]:
    """State variables stored in double (dcc.lowir.widen_state): their LowIR
    component slots have the wide real type."""
    return {s.slot.name.partition("#")[0] for f in mod.funcs for s in ir.walk(f.body)
            if isinstance(s, ir.GetSlot | ir.SetSlot) and s.slot.kind == "state" and s.slot.ty == WREAL}


def _params(f: ir.Func) -> str:
    return "".join(f", {ctype(p.ty)} t{p.id}" for p in f.params)


def _signatures(mod: ir.Module) -> dict[str, tuple[str, str]]:
    """name -> (emitter kind, C signature) of each generated function."""
    sigs = {
        "input_defaults": ("plain", "DCC_FN void dcc_input_defaults(dcc_globals_t *G, dcc_ctx *X)"),
        "global_init": ("plain", "DCC_FN void dcc_global_init(dcc_globals_t *G, dcc_ctx *X)"),
        "grid": ("grid", "DCC_FN void dcc_grid(const dcc_globals_t *G, dcc_ctx *X, dcc_int *out)"),
        "update": ("update", "DCC_FN int dcc_strand_update(const dcc_globals_t *restrict G, "
                             "dcc_strand_t *restrict self, dcc_ctx *X)"),
        "stabilize": ("plain", "DCC_FN void dcc_strand_stabilize(const dcc_globals_t *restrict G, "
                               "dcc_strand_t *restrict self, dcc_ctx *X)"),
        "global_update": ("global", "DCC_FN void dcc_global_update(dcc_globals_t *G, dcc_ctx *X)"),
        "global_start": ("global", "DCC_FN void dcc_global_start(dcc_globals_t *G, dcc_ctx *X)"),
    }
    for f in mod.funcs:
        if f.name in ("strand_init", "strand_new"):
            sigs[f.name] = ("plain", f"DCC_FN void dcc_{f.name}(const dcc_globals_t *G, dcc_strand_t *self, "
                                     f"dcc_ctx *X{_params(f)})")
        elif f.name.startswith("fn:"):
            # an outlined user function (dcc.highir.from_ast.plan_outlining); kept out
            # of line so that each of its call sites costs the C compiler a call only
            out = ctype(f.body[-1].values[0].ty) if f.body and isinstance(f.body[-1], ir.Return) else "dcc_real"
            sigs[f.name] = ("grid", f"DCC_FN __attribute__((noinline)) void {func_cname(f.name)}"
                                    f"(const dcc_globals_t *restrict G, dcc_ctx *X{_params(f)}, "
                                    f"{out} *restrict out)")
    return sigs


def func_cname(name: str) -> str:
    """C name of the outlined user function `fn:<name>`."""
    return "dcc_fn_" + _cname(name.removeprefix("fn:"))


PRELUDE = [
    '#include "dcc/runtime.h"',
    "/* compiled as one translation unit, or split in several (DCC_SPLIT) */",
    "#ifdef DCC_SPLIT", '#define DCC_FN __attribute__((visibility("hidden")))', "#else",
    "#define DCC_FN static", "#endif", "#include <math.h>", "#include <stdbool.h>",
    "#include <stddef.h>", "#include <stdlib.h>", "#include <string.h>", "",
    "#ifdef DCC_DOUBLE", "#define DCC_MATH(fn) fn", "#else", "#define DCC_MATH(fn) fn##f", "#endif",
    *VECTOR_PRELUDE,
    "/* floor to int; NaN and far-out positions map to an index no probe accepts */",
    "static inline dcc_int dcc_ifloor(dcc_real x)",
    "{",
    "    dcc_real f = DCC_MATH(floor)(x);",
    "    return (f >= (dcc_real)-1e8 && f <= (dcc_real)1e8) ? (dcc_int)f : (dcc_int)-100000000;",
    "}", "",
]


def emit_module(mod: ir.Module, source_name: str, with_main: bool = True) -> str:
    """The whole C translation unit for an executable (without main: for a library)."""
    parts = [f"/* Generated by dcc from {source_name}. Do not edit. */", *PRELUDE]
    parts.append("typedef struct {")
    for inp in mod.inputs:
        parts.append("    " + _decl(inp.slot.ty, "in_" + _cname(inp.slot.name)))
        if isinstance(inp.slot.ty, BoolTy):
            parts.append(f"    int32_t in_{_cname(inp.slot.name)}_b;")
    for g in mod.globals:
        parts.append("    " + _decl(g.ty, "gv_" + _cname(g.name)))
    parts.append("    int dcc_unused;")
    parts.append("} dcc_globals_t;")
    parts.append("")
    parts.append("typedef struct {")
    wide = wide_state(mod)
    for st in mod.state:
        decl = _decl(st.slot.ty, "sv_" + _cname(st.slot.name))
        parts.append("    " + (decl.replace("dcc_real ", "double ", 1) if st.slot.name in wide else decl))
    parts.append("} dcc_strand_t;")
    parts.append("")
    sigs = _signatures(mod)
    defined = [f for f in mod.funcs if f.name in sigs]
    parts += [sigs[f.name][1] + ";" for f in defined]
    protos_at = len(parts)
    parts.append("")
    chunks: list[str] = []
    protos: list[str] = []
    for f in defined:
        kind, sig = sigs[f.name]
        uses: dict[ir.Temp, int] = {}
        for st in ir.walk(f.body):
            for a in ir.uses(st):
                uses[a] = uses.get(a, 0) + 1
        first = len(chunks)
        fe = FuncEmitter(kind, uses=uses, chunks=chunks, protos=protos,
                         params={p: ctype(p.ty) for p in f.params})
        stmts = fe.body(f.body)
        for c in chunks[first:]:
            parts.append(UNIT_MARK)
            parts.append(c)
            parts.append("")
        if kind == "update":
            stmts.append(C.Line("return DCC_ACTIVE;"))
        body = fe.local_decls() + fe.temp_decls() + stmts
        unused = ["(void)G;", "(void)X;"] + (["(void)self;"] if "self" in sig else []) \
            + (["(void)out;"] if "out" in sig else [])
        unused += [f"(void)t{p.id};" for p in f.params]
        parts.append(UNIT_MARK)
        parts.append(C.print_func(C.Func(sig, C.Block(tuple(C.Line(u) for u in unused) + tuple(body)))))
        parts.append("")
    from dcc.codegen_c.lanes import lanes_code
    lanes = lanes_code(mod)
    if lanes is not None:
        protos.append(lanes.head)
        parts += [UNIT_MARK, lanes.unit, ""]
    parts[protos_at:protos_at] = protos
    parts.append(MAIN_MARK)
    parts.append(_main(mod, source_name, with_main, lanes is not None))
    return "\n".join(parts) + "\n"


# Every generated function is preceded by UNIT_MARK and the rest (the program's
# tables and main) by MAIN_MARK: dcc.codegen_c.build may compile the functions of a
# large program as several translation units at once (DCC_SPLIT, see split_units).
# The text itself is one valid translation unit, where every function is static.
UNIT_MARK = "/* dcc: unit */"
MAIN_MARK = "/* dcc: main */"


def _cname(n: str) -> str:
    return n.replace("'", "_p").replace("$", "_")


ARG_KIND = {BoolTy: "DCC_ARG_BOOL", IntTy: "DCC_ARG_INT", StringTy: "DCC_ARG_STRING"}


def _main(mod: ir.Module, source_name: str, with_main: bool = True, lanes: bool = False) -> str:
    img_defaults: dict[str, str] = mod.info.get("image_defaults", {})
    seq_defaults: dict[str, tuple] = mod.info.get("seq_defaults", {})
    loads = [(_cname(i.slot.name), i.slot.ty, i.slot.name in img_defaults, i)
             for i in mod.inputs if isinstance(i.slot.ty, ImageTy) or is_dynseq(i.slot.ty)]
    table = []
    for inp in mod.inputs:
        n, ty = _cname(inp.slot.name), inp.slot.ty
        if isinstance(ty, ImageTy) or is_dynseq(ty):
            lit = seq_defaults.get(inp.slot.name)
            has = 1 if inp.slot.name in img_defaults or lit is not None else 0
            text = c_string(_seq_text(lit, ty)) if lit is not None else "NULL"
            table.append(f'        {{"{inp.slot.name}", {c_string(inp.desc)}, {c_string(inp.type_text)}, '
                         f"DCC_ARG_FILE, 1, {has}, &G->in_{n}_path, 0, {text}}},")
            continue
        shape = shape_of(ty)
        count = math.prod(shape) if shape else 1
        kind = ARG_KIND.get(type(ty), "DCC_ARG_REAL")
        dest = f"G->in_{n}" if shape else f"&G->in_{n}"
        if isinstance(ty, BoolTy):
            dest = f"&G->in_{n}_b"
        table.append(f'        {{"{inp.slot.name}", {c_string(inp.desc)}, {c_string(inp.type_text)}, '
                     f"{kind}, {count}, {int(inp.has_default)}, {dest}, 0, NULL}},")
    bool_inputs = [inp for inp in mod.inputs if isinstance(inp.slot.ty, BoolTy)]
    outputs = [st for st in mod.state if st.output]
    collection = mod.kind == "collection"
    pos_dim = int(mod.info.get("pos_dim", 0))
    has_global = mod.func("global_update") is not None
    has_start = mod.func("global_start") is not None
    tpl = (TEMPLATES / "program.c").read_text() + ((TEMPLATES / "main.c").read_text() if with_main else "")
    repl = {
        "SOURCE": c_string(source_name),
        "NINPUTS": str(max(1, len(table))),
        "INPUT_TABLE": "\n".join(table) if table else '        {NULL, NULL, NULL, DCC_ARG_INT, 0, 0, NULL, 0, NULL},',
        "NINPUTS_REAL": str(len(table)),
        "BOOL_PRE": "\n".join(f"    G->in_{_cname(i.slot.name)}_b = G->in_{_cname(i.slot.name)};" for i in bool_inputs),
        "BOOL_POST": "\n".join(f"    G->in_{_cname(i.slot.name)} = G->in_{_cname(i.slot.name)}_b != 0;" for i in bool_inputs),
        "IMAGE_DEFAULTS": "\n".join(f"    G->in_{n}_path = {c_string(img_defaults[inp.slot.name])};"
                                    for n, _, has, inp in loads if has),
        "IMAGE_LOADS": "\n".join(_image_load(n, ty) for n, ty, _, _ in loads if isinstance(ty, ImageTy)),
        "SEQ_LOADS": "\n".join(_seq_load(n, ty, seq_defaults.get(inp.slot.name))
                               for n, ty, _, inp in loads if is_dynseq(ty)),
        "IMAGE_FREES": "\n".join(f"    dcc_{'image' if isinstance(ty, ImageTy) else 'seq'}_free(&G->in_{n});"
                                 for n, ty, _, _ in loads),
        "NOUTPUTS": str(len(outputs)),
        # a dynamic-sequence output's path is the prefix of its -len/-data files
        "OUTPUT_TABLE": "\n".join(f'        {{"{st.slot.name}", "{st.slot.name}'
                                  f'{"" if is_dynseq(st.slot.ty) else ".nrrd"}", NULL}},' for st in outputs),
        "UNWRITE": "\n".join(f"    if (nwritten > {i}) "
                             + (f'dcc_seq_remove_output(outputs[{i}].path, "");' if is_dynseq(st.slot.ty)
                                else f"dcc_remove_output(outputs[{i}].path);")
                             for i, st in enumerate(outputs)),
        "NITERS": str(len(mod.iter_names)),
        "BSP": "1" if mod.info.get("bsp") else "0",
        "COLLECTION": "1" if collection else "0",
        "POS_DIM": str(pos_dim),
        "POS_OFFSET": "offsetof(dcc_strand_t, sv_pos)" if pos_dim else "0",
        "GLOBAL_CB": ("static void dcc_global_cb(dcc_ctx *X)\n{\n    dcc_global_update(X->G, X);\n}"
                      if has_global else "") + (
            "\nstatic void dcc_global_start_cb(dcc_ctx *X)\n{\n    dcc_global_start(X->G, X);\n}"
            if has_start else ""),
        "GLOBAL_UPDATE": "dcc_global_cb" if has_global else "NULL",
        "GLOBAL_START": "dcc_global_start_cb" if has_start else "NULL",
        "PRINTS": "1" if _strands_print(mod) else "0",
        **_seq_roots(mod),
        "INIT_CALL": _init_call(len(mod.iter_names)),
        "OUTPUT_FUNCS": "\n".join(_write_output(i, st, len(mod.iter_names), collection)
                                  for i, st in enumerate(outputs)),
        "WRITE_CALLS": "\n".join(f"        case {i}: r = dcc_write_output_{i}(prog, S, sel, nout, ext, path, suffix); break;"
                                 for i in range(len(outputs))),
        "SNAPSHOT": "1" if mod.info.get("snapshot") else "0",
        "RUN_BLOCK": "dcc_run_block_lanes" if lanes else "dcc_run_block",
    }
    for k, v in repl.items():
        tpl = tpl.replace(f"@@{k}@@", v)
    return tpl


def _seq_roots(mod: ir.Module) -> dict[str, str]:
    """offsetof lists of the state variables and globals holding dynamic sequences."""
    st = [f"offsetof(dcc_strand_t, sv_{_cname(i.slot.name)})" for i in mod.state if is_dynseq(i.slot.ty)]
    gl = [f"offsetof(dcc_globals_t, gv_{_cname(g.name)})" for g in mod.globals if is_dynseq(g.ty)]
    decls = []
    if st:
        decls.append(f"static const size_t dcc_seq_state[] = {{{', '.join(st)}}};")
    if gl:
        decls.append(f"static const size_t dcc_seq_globals[] = {{{', '.join(gl)}}};")
    return {"SEQ_ROOTS": "\n".join(decls), "SEQ_STATE": "dcc_seq_state" if st else "NULL",
            "NSEQ_STATE": str(len(st)), "SEQ_GLOBALS": "dcc_seq_globals" if gl else "NULL",
            "NSEQ_GLOBALS": str(len(gl))}


def _strands_print(mod: ir.Module) -> bool:
    return any(isinstance(s, ir.Print) for f in mod.funcs
               if f.name in ("strand_init", "strand_new", "update", "stabilize") for s in ir.walk(f.body))


def _image_load(n: str, ty: ImageTy) -> str:
    ncomp = math.prod(ty.shape) if ty.shape else 1
    return (f"    if (dcc_image_load(&G->in_{n}, \"{n}\", G->in_{n}_path, {ty.dim}, {ncomp}, err, sizeof err) != 0) {{\n"
            f"        fprintf(stderr, \"%s: %s\\n\", prog, err);\n        rc = 1;\n        goto done;\n    }}")


def seq_layout(ty: SeqTy) -> tuple[int, str]:
    """(values per element, DCC_SEQ_REAL or DCC_SEQ_INT): the layout of a sequence's data."""
    shape = shape_of(ty.elem)
    return (math.prod(shape) if shape else 1), ("DCC_SEQ_REAL" if isinstance(ty.elem, TensorTy) else "DCC_SEQ_INT")


def seq_literal(name: str, lit: tuple, ty: SeqTy, indent: str) -> tuple[str, str, int]:
    """A literal sequence's values as C: (the declaration of a static array `name`,
    "" when empty; the data pointer, name or NULL; the number of elements)."""
    ncomp, kind = seq_layout(ty)
    if not lit:
        return "", "NULL", 0
    cty, vals = ("dcc_real", [real_lit(v) for v in lit]) if kind == "DCC_SEQ_REAL" else \
        ("dcc_int", [str(int(v)) for v in lit])
    return f"{indent}static const {cty} {name}[{len(vals)}] = {{{', '.join(vals)}}};\n", name, len(vals) // ncomp


def _seq_load(n: str, ty: SeqTy, lit: tuple | None = None) -> str:
    """Loading a dynamic-sequence input from its file, or (no file given) from its
    literal default's values."""
    ncomp, kind = seq_layout(ty)
    load = f"dcc_seq_load(&G->in_{n}, \"{n}\", G->in_{n}_path, {ncomp}, {kind}, err, sizeof err)"
    pre = ""
    if lit is not None:
        pre, data, count = seq_literal(f"dcc_default_{n}", lit, ty, "    ")
        load = (f"(G->in_{n}_path ? {load}\n         : dcc_seq_from_memory(&G->in_{n}, \"{n}\", "
                f"{count}, {ncomp}, {kind}, {data}, err, sizeof err))")
    return (f"{pre}    if ({load} != 0) {{\n"
            f"        fprintf(stderr, \"%s: %s\\n\", prog, err);\n        rc = 1;\n        goto done;\n    }}")


def _seq_text(values: tuple, ty: SeqTy) -> str:
    """A literal default as the usage text shows it: {1, 2.5}, {[1, 0, 0]}, {true}."""
    shape = shape_of(ty.elem)
    ncomp = seq_layout(ty)[0]

    def one(v: object) -> str:
        if isinstance(ty.elem, BoolTy):
            return "true" if v else "false"
        if isinstance(v, float):
            return repr(v).removesuffix(".0") if v.is_integer() and abs(v) < 1e16 else repr(v)
        return str(v)

    def elem(vs: tuple, shp: tuple) -> str:
        if not shp:
            return one(vs[0])
        k = len(vs) // shp[0]
        return "[" + ", ".join(elem(vs[i * k:(i + 1) * k], shp[1:]) for i in range(shp[0])) + "]"
    return "{" + ", ".join(elem(values[i:i + ncomp], shape) for i in range(0, len(values), ncomp)) + "}"


def _init_call(niters: int) -> str:
    args = "".join(f", (dcc_int)(idx[{k}])" for k in range(niters))
    return f"dcc_strand_init(G, s, X{args});"


def _write_output(i: int, st: ir.StateInfo, niters: int, collection: bool) -> str:
    """The C function writing output i: one NRRD, components first, then the grid axes
    (last iterator fastest) or, for a collection, one list axis of the selected strands;
    to `path`, or for a snapshot (suffix "-NNNN") to path + suffix + ".nrrd"."""
    ty = st.slot.ty
    head = (f"/* output '{st.slot.name}' */\n"
            f"static int dcc_write_output_{i}(const char *prog, const dcc_strand_t *S, const uint32_t *sel, "
            f"size_t nout, const int64_t *dcc_extent, const char *path, const char *suffix)\n{{\n"
            f"    char err[1024];\n    int rc = 0;\n    (void)dcc_extent;\n")
    if collection:
        axes = 'sizes[na] = (int)nout; kinds[na] = "list"; na++;'
    else:
        axes = (f'for (int a = {niters} - 1; a >= 0; a--) {{ sizes[na] = (int)dcc_extent[a]; '
                f'kinds[na] = "space"; na++; }}')
    if is_dynseq(ty):
        return head + _write_seq_output(st, axes) + "    return rc;\n}\n"
    shape = shape_of(ty)
    nt, ncomp, kind = _elem_nrrd(ty)
    ctype_ = {"DCC_NRRD_UINT8": "uint8_t", "DCC_NRRD_INT32_OR_64": "dcc_int"}.get(nt, "dcc_real")
    name = "sv_" + _cname(st.slot.name)
    src = f"S[sel[k]].{name}[c]" if shape else f"S[sel[k]].{name}"
    comp_axes = f"sizes[na] = {ncomp}; kinds[na] = {c_string(kind)}; na++;" if shape else ""
    return head + f"""    int sizes[8]; const char *kinds[8]; int na = 0;
    {comp_axes}
    {axes}
    char *fpath = suffix ? dcc_snapshot_name(path, suffix) : NULL;
    {ctype_} *buf = malloc(sizeof({ctype_}) * (size_t){ncomp} * (nout ? nout : 1));
    if (!buf || (suffix && !fpath)) {{
        fprintf(stderr, "%s: out of memory writing output '{st.slot.name}'\\n", prog);
        free(buf); free(fpath);
        return -1;
    }}
    for (size_t k = 0; k < nout; k++)
        for (int c = 0; c < {ncomp}; c++) buf[k * {ncomp} + c] = ({ctype_})({src});
    if (dcc_nrrd_write(fpath ? fpath : path, {nt}, na, sizes, kinds, buf, err, sizeof err) != 0) {{
        fprintf(stderr, "%s: %s\\n", prog, err); rc = -1;
    }}
    free(buf);
    free(fpath);
    return rc;
}}
"""


def _elem_nrrd(ty: object) -> tuple[str, int, str | None]:
    """NRRD type, values per element and component-axis kind of an output's values."""
    shape = shape_of(ty)
    sc = scalar_of(ty)
    nt = ("DCC_NRRD_UINT8" if isinstance(sc, BoolTy) else
          "DCC_NRRD_INT32_OR_64" if isinstance(sc, IntTy) else "DCC_NRRD_REAL")
    kind = {(2,): "2-vector", (3,): "3-vector", (4,): "4-vector", (2, 2): "2D-matrix",
            (3, 3): "3D-matrix"}.get(shape, "list" if shape else None)
    return nt, math.prod(shape) if shape else 1, kind


def _write_seq_output(st: ir.StateInfo, axes: str) -> str:
    """A dynamic-sequence output: <prefix>-len.nrrd ((offset, length) per strand) and
    <prefix>-data.nrrd (the elements), skipped with a warning when all are empty."""
    nt, ncomp, kind = _elem_nrrd(st.slot.ty.elem)
    name = "sv_" + _cname(st.slot.name)
    return f"""    int sizes[8]; const char *kinds[8]; int na = 0, skipped = 0;
    {axes}
    const dcc_seq **seqs = malloc(sizeof(*seqs) * (nout ? nout : 1));
    if (!seqs) {{ fprintf(stderr, "%s: out of memory writing output '{st.slot.name}'\\n", prog); return -1; }}
    for (size_t k = 0; k < nout; k++) seqs[k] = S[sel[k]].{name};
    if (dcc_seq_write_output(path, suffix ? suffix : "", seqs, (uint32_t)nout, na, sizes, kinds, {ncomp},
                             {c_string(kind) if kind else "NULL"}, {nt}, DCC_NRRD_INT32_OR_64, &skipped, err, sizeof err) != 0) {{
        fprintf(stderr, "%s: %s\\n", prog, err); rc = -1;
    }} else if (skipped) {{
        fprintf(stderr, "%s: every sequence of the output '{st.slot.name}' is empty: "
                        "%s-data%s.nrrd is not written\\n", prog, path, suffix ? suffix : "");
    }}
    free(seqs);
"""
