"""A compiled program as a library: its C header and the C API around it.

Expects the LowIR module and the program's description (dcc.interface).  The
library's C is the program's C without `main` (emit_module(with_main=False):
block functions and the dcc_prog descriptor of templates/program.c), then the
header, then templates/library.c with its `@@NAME@@` holes filled from here:
one setter (and getter) per input, one copy function per strand state
variable, three functions per output.  Every world owns its globals and grid
(dcc_world_data) and its inputs' data, so worlds are independent.  The API
follows the original compiler's library (reference-semantics 5.9): names
carry the namespace prefix, bool results are true on error.

`cdef_text(header)` is the part of the header cffi reads (between the cdef
markers, without the export macro): the Python API is built from the header.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from dcc import ir
from dcc.codegen_c.emit import _cname, c_string, is_dynseq, seq_layout, seq_literal
from dcc.lowir.from_mid import scalar_of, shape_of
from dcc.types import BoolTy, ImageTy, IntTy, SeqTy, StringTy, TensorTy

TEMPLATES = Path(__file__).parent / "templates"
CDEF_BEGIN = "/* ---- cdef begin (the declarations that cffi reads) ---- */"
CDEF_END = "/* ---- cdef end ---- */"

COMPONENT_KINDS = {(2,): "2-vector", (3,): "3-vector", (4,): "4-vector", (2, 2): "2D-matrix",
                   (3, 3): "3D-matrix"}


@dataclass(frozen=True)
class LibraryText:
    header: str      # NS.h
    c: str           # the whole translation unit of libNS.so


def _fill(tpl: str, repl: dict[str, str]) -> str:
    for k, v in repl.items():
        tpl = tpl.replace(f"@@{k}@@", v)
    return tpl


def _value_types(ty: object, ns: str) -> tuple[str, str]:
    """(C type inside the program, type in the API) of one component of a value."""
    match scalar_of(ty):
        case IntTy():
            return "dcc_int", f"{ns}_int_t"
        case BoolTy():
            return "bool", "bool"
        case StringTy():
            return "const char *", "const char *"
    return "dcc_real", f"{ns}_real_t"


def _state_types(ty: object, ns: str) -> tuple[str, str, str]:
    """(C type of a copied value, its API type, DCC_NRRD_* type) of state, as outputs store it."""
    match scalar_of(ty):
        case BoolTy():
            return "uint8_t", "uint8_t", "DCC_NRRD_UINT8"
        case IntTy():
            return "dcc_int", f"{ns}_int_t", "DCC_NRRD_INT32_OR_64"
    return "dcc_real", f"{ns}_real_t", "DCC_NRRD_REAL"


def _comment(text: str) -> str:
    return text.replace("*/", "* /")


class _Inputs:
    """The C of the inputs: setters and getters, defaults, loads, frees."""

    def __init__(self, mod: ir.Module, ns: str):
        self.mod, self.ns = mod, ns
        self.img_defaults: dict[str, str] = mod.info.get("image_defaults", {})
        self.seq_defaults: dict[str, tuple] = mod.info.get("seq_defaults", {})
        self.decls: list[str] = []
        self.funcs: list[str] = []
        self.defaults: list[str] = []
        self.loads: list[str] = []
        self.frees: list[str] = []
        for k, inp in enumerate(mod.inputs):
            self.add(k, inp)

    def add(self, k: int, inp: ir.InputInfo) -> None:
        n, ty, ns = _cname(inp.slot.name), inp.slot.ty, self.ns
        doc = f"/* {inp.type_text} {inp.slot.name}: {_comment(inp.desc)} */" if inp.desc else \
            f"/* {inp.type_text} {inp.slot.name} */"
        self.decls.append(doc)
        if isinstance(ty, ImageTy) or is_dynseq(ty):
            self.add_file(k, inp, n, ty)
            return
        if inp.has_default:
            self.defaults.append(f"    w->is_set[{k}] = 1;")
        inner, api = _value_types(ty, ns)
        shape = shape_of(ty)
        count = math.prod(shape) if shape else 0
        sig = f"bool {ns}_input_set_{n}({ns}_world_t *w, "
        gsig = f"bool {ns}_input_get_{n}({ns}_world_t *w, "
        field = f"w->D.G.in_{n}"
        if count:
            sig += f"const {api} *v)"
            gsig += f"{api} *v)"
            body = f"    for (int c = 0; c < {count}; c++) {field}[c] = ({inner})v[c];"
            gbody = f"    for (int c = 0; c < {count}; c++) v[c] = ({api}){field}[c];"
            self.decls[-1] = self.decls[-1][:-3] + f" ({count} values) */"
        elif isinstance(ty, StringTy):
            sig += "const char *v)"
            gsig += "const char **v)"
            body = (f"    if (!v)\n        return dcc_lib_fail(w, \"input '%s': no string given\", {c_string(inp.slot.name)});\n"
                    f"    size_t len = strlen(v) + 1;\n    char *copy = malloc(len);\n"
                    f"    if (!copy)\n        return dcc_lib_fail(w, \"out of memory\");\n"
                    f"    memcpy(copy, v, len);\n"
                    f"    free(w->strs[{k}]);\n    w->strs[{k}] = copy;\n    {field} = copy;")
            gbody = f"    *v = {field};"
        else:
            sig += f"{api} v)"
            gsig += f"{api} *v)"
            body = f"    {field} = ({inner})v;"
            gbody = f"    *v = ({api}){field};"
        self.decls += [f"{ns}_API {sig};", f"{ns}_API {gsig};"]
        self.funcs.append(f"{sig}\n{{\n    w->err[0] = 0;\n{body}\n    w->is_set[{k}] = 1;\n    return false;\n}}\n")
        unset = "input '%s' is not set (it has no default)"
        self.funcs.append(f"{gsig}\n{{\n    w->err[0] = 0;\n    if (!w->is_set[{k}])\n"
                          f"        return dcc_lib_fail(w, \"{unset}\", {c_string(inp.slot.name)});\n"
                          f"{gbody}\n    return false;\n}}\n")

    def add_file(self, k: int, inp: ir.InputInfo, n: str, ty: object) -> None:
        ns, name = self.ns, c_string(inp.slot.name)
        field = f"G->in_{n}"
        if isinstance(ty, ImageTy):
            ncomp = math.prod(ty.shape) if ty.shape else 1
            load = f"dcc_image_load(&img, {name}, path, {ty.dim}, {ncomp}, err, sizeof err)"
            mem_sig = (f"bool {ns}_input_set_{n}({ns}_world_t *w, const uint32_t *sizes, "
                       f"const {ns}_real_t *data, const double *origin, const double *dirs)")
            mem = f"dcc_image_from_memory(&img, {name}, {ty.dim}, {ncomp}, sizes, data, origin, dirs, err, sizeof err)"
            var, free = "dcc_image img;", f"dcc_image_free(&{field});"
            self.decls[-1] = self.decls[-1][:-3] + f" (image({ty.dim}), {ncomp} value{'s' if ncomp > 1 else ''} per voxel) */"
        else:
            assert isinstance(ty, SeqTy)
            ncomp, kind = seq_layout(ty)
            api = f"{ns}_real_t" if kind == "DCC_SEQ_REAL" else f"{ns}_int_t"
            load = f"dcc_seq_load(&img, {name}, path, {ncomp}, {kind}, err, sizeof err)"
            mem_sig = f"bool {ns}_input_set_{n}({ns}_world_t *w, uint32_t n, const {api} *data)"
            mem = f"dcc_seq_from_memory(&img, {name}, n, {ncomp}, {kind}, data, err, sizeof err)"
            var, free = "dcc_seq img;", f"dcc_seq_free(&{field});"
            self.decls[-1] = self.decls[-1][:-3] + f" (dynamic sequence, {ncomp} value{'s' if ncomp > 1 else ''} per element) */"
        by_name = f"bool {ns}_input_set_by_name_{n}({ns}_world_t *w, const char *path)"
        self.decls += [f"{ns}_API {by_name};", f"{ns}_API {mem_sig};"]
        store = (f"    dcc_globals_t *G = &w->D.G;\n    {free}\n    {field} = img;\n"
                 f"    w->loaded[{k}] = w->is_set[{k}] = 1;\n    return false;\n")
        self.funcs.append(f"{by_name}\n{{\n    {var}\n    char err[1024];\n    w->err[0] = 0;\n"
                          f"    if (!path)\n        return dcc_lib_fail(w, \"input '%s': no file name given\", {name});\n"
                          f"    if ({load} != 0)\n        return dcc_lib_fail(w, \"%s\", err);\n{store}}}\n")
        self.funcs.append(f"{mem_sig}\n{{\n    {var}\n    char err[1024];\n    w->err[0] = 0;\n"
                          f"    if ({mem} != 0)\n        return dcc_lib_fail(w, \"%s\", err);\n{store}}}\n")
        lit = self.seq_defaults.get(inp.slot.name)
        if lit is not None:      # a literal default: used unless the input is set
            table, data, count = seq_literal("vals", lit, ty, "        ")
            mem = f"dcc_seq_from_memory(&img, {name}, {count}, {ncomp}, {kind}, {data}, err, sizeof err)"
            self.loads.append(
                f"    if (!w->loaded[{k}]) {{\n{table}        {var}\n        if ({mem} != 0)\n"
                f"            return dcc_lib_fail(w, \"%s\", err);\n"
                f"        {field} = img;\n        w->loaded[{k}] = w->is_set[{k}] = 1;\n    }}")
        if inp.slot.name in self.img_defaults:
            self.defaults.append(f"    {field}_path = {c_string(self.img_defaults[inp.slot.name])};")
            self.loads.append(
                f"    if (!w->loaded[{k}] && {field}_path) {{\n        const char *path = {field}_path;\n"
                f"        {var}\n        if ({load} != 0)\n            return dcc_lib_fail(w, \"%s\", err);\n"
                f"        {field} = img;\n        w->loaded[{k}] = w->is_set[{k}] = 1;\n    }}")
        self.frees.append(f"    {free}")


def _wrappers(funcs: list[str], decls: list[str], ns: str, pairs: list[tuple[str, str]]) -> None:
    """Public functions `sig { return call; }`, one per (sig, call), and their declarations."""
    funcs.append("\n".join(f"{sig}\n{{\n    return {call};\n}}\n" for sig, call in pairs))
    decls += [f"{ns}_API {sig};" for sig, _ in pairs]


def _state_vars(mod: ir.Module, declared: list[str]) -> list[ir.StateInfo]:
    """The declared strand state variables whose values can be copied out."""
    by_name = {st.slot.name: st for st in mod.state}
    out = []
    for name in declared:
        st = by_name.get(name)
        if st is not None and isinstance(scalar_of(st.slot.ty), TensorTy | IntTy | BoolTy) \
                and not is_dynseq(st.slot.ty):
            out.append(st)
    return out


def _state_parts(mod: ir.Module, declared: list[str], ns: str) -> dict[str, str]:
    copies, table, decls, funcs = [], [], [], []
    for j, st in enumerate(_state_vars(mod, declared)):
        n, ty = _cname(st.slot.name), st.slot.ty
        shape = shape_of(ty)
        ncomp = math.prod(shape) if shape else 1
        inner, api, nt = _state_types(ty, ns)
        kind = c_string(COMPONENT_KINDS.get(shape, "list")) if shape else "NULL"
        src = f"s->sv_{n}[c]" if shape else f"s->sv_{n}"
        copies.append(f"static void dcc_lib_copy_{j}(const dcc_strand_t *S, const uint32_t *sel, size_t n, void *vbuf)\n"
                      f"{{\n    {inner} *buf = vbuf;\n    for (size_t k = 0; k < n; k++) {{\n"
                      f"        const dcc_strand_t *s = &S[sel ? sel[k] : k];\n"
                      f"        for (int c = 0; c < {ncomp}; c++) buf[k * {ncomp} + c] = ({inner})({src});\n"
                      f"    }}\n}}\n")
        table.append(f"    {{{c_string(st.slot.name)}, {ncomp}, {kind}, {nt}, sizeof({inner}), dcc_lib_copy_{j}}},")
        sget = f"bool {ns}_state_get_{n}({ns}_world_t *w, {api} *buf)"
        decls.append(f"{ns}_API {sget};")
        funcs.append(f"{sget}\n{{\n    return dcc_lib_state_get(w, {j}, buf);\n}}\n")
    outputs: list[str] = []
    modes = ("output", "snapshot") if mod.info.get("snapshot") else ("output",)
    for j, st in enumerate(_state_vars(mod, declared)):
        if not st.output:
            continue
        n = _cname(st.slot.name)
        api = _state_types(st.slot.ty, ns)[1]
        outputs.append(f"/* output {st.slot.name} */")
        for m in modes:
            snap = int(m == "snapshot")
            _wrappers(funcs, outputs, ns, [
                (f"int {ns}_{m}_shape_{n}({ns}_world_t *w, uint32_t *sizes)",
                 f"dcc_lib_output_shape(w, {j}, sizes, {snap})"),
                (f"bool {ns}_{m}_get_{n}({ns}_world_t *w, {api} *buf)", f"dcc_lib_output_get(w, {j}, buf, {snap})"),
                (f"bool {ns}_{m}_write_{n}({ns}_world_t *w, const char *path)",
                 f"dcc_lib_output_write(w, {j}, path, {snap})")])
        if snap:
            _wrappers(funcs, outputs, ns, [(f"bool {ns}_snapshot_{n}({ns}_world_t *w, const char *path)",
                                            f"dcc_lib_output_write(w, {j}, path, 1)")])
    seq_table = []
    for j, st in enumerate(st for st in mod.state if st.output and is_dynseq(st.slot.ty)
                           and st.slot.name in declared):
        n = _cname(st.slot.name)
        ety = st.slot.ty.elem
        shape = shape_of(ety)
        ncomp = math.prod(shape) if shape else 1
        _, api, nt = _state_types(ety, ns)
        kind = c_string(COMPONENT_KINDS.get(shape, "list")) if shape else "NULL"
        seq_table.append(f"    {{{c_string(st.slot.name)}, offsetof(dcc_strand_t, sv_{n}), {ncomp}, {kind}, {nt}}},")
        outputs.append(f"/* output {st.slot.name}: a dynamic sequence per strand */")
        for m in modes:
            snap = int(m == "snapshot")
            _wrappers(funcs, outputs, ns, [
                (f"int {ns}_{m}_shape_{n}({ns}_world_t *w, uint32_t *sizes)",
                 f"dcc_lib_seq_shape(w, {j}, sizes, {snap})"),
                (f"int64_t {ns}_{m}_count_{n}({ns}_world_t *w)", f"dcc_lib_seq_count(w, {j}, {snap})"),
                (f"bool {ns}_{m}_get_{n}({ns}_world_t *w, {ns}_int_t *lengths, {api} *data)",
                 f"dcc_lib_seq_get(w, {j}, lengths, data, {snap})"),
                (f"bool {ns}_{m}_write_{n}({ns}_world_t *w, const char *prefix)",
                 f"dcc_lib_seq_write(w, {j}, prefix, {snap})")])
        if snap:
            _wrappers(funcs, outputs, ns, [(f"bool {ns}_snapshot_{n}({ns}_world_t *w, const char *prefix)",
                                            f"dcc_lib_seq_write(w, {j}, prefix, 1)")])
    return {"STATE_COPIES": "\n".join(copies), "STATE_TABLE": "\n".join(table),
            "NSTATE": str(len(table)), "STATE_DECLS": "\n".join(decls),
            "SEQ_TABLE": "\n".join(seq_table), "NSEQVARS": str(len(seq_table)),
            "OUTPUT_FUNCS": "\n".join(funcs), "OUTPUT_DECLS": "\n".join(outputs)}


def emit_header(mod: ir.Module, desc: dict, double: bool, long_int: bool) -> str:
    ns = desc["namespace"]
    inputs = _Inputs(mod, ns)
    parts = _state_parts(mod, [s["name"] for s in desc["state"]], ns)
    return _fill((TEMPLATES / "library.h").read_text(), {
        "SOURCE": desc["source-file"].rsplit("/", 1)[-1].replace("*/", "* /"),
        "GUARD": f"{ns.upper()}_H_DCC",
        "REAL": "double" if double else "float",
        "INT": "int64_t" if long_int else "int32_t",
        "INPUT_DECLS": "\n".join(inputs.decls),
        "OUTPUT_DECLS": parts["OUTPUT_DECLS"],
        "STATE_DECLS": parts["STATE_DECLS"],
        "NS": ns,
    })


def emit_library(mod: ir.Module, program_c: str, desc: dict, double: bool, long_int: bool) -> LibraryText:
    """The header and the library's C (program_c: emit_module(mod, ..., with_main=False))."""
    ns = desc["namespace"]
    header = emit_header(mod, desc, double, long_int)
    inputs = _Inputs(mod, ns)
    parts = _state_parts(mod, [s["name"] for s in desc["state"]], ns)
    names = ", ".join(c_string(i.slot.name) for i in mod.inputs) or "NULL"
    resets = [f"    memset(&G->gv_{_cname(g.name)}, 0, sizeof G->gv_{_cname(g.name)});" for g in mod.globals]
    wrapper = _fill((TEMPLATES / "library.c").read_text(), {
        **{k: v for k, v in parts.items() if k not in ("OUTPUT_DECLS", "STATE_DECLS")},
        "NINPUTS": str(len(mod.inputs)),
        "COLLECTION": "1" if mod.kind == "collection" else "0",
        "SOURCE": c_string(desc["program"]),
        "INPUT_FUNCS": "\n".join(inputs.funcs),
        "INPUT_NAMES": names,
        "LOAD_DEFAULTS": "\n".join(inputs.loads),
        "DEFAULTS_SET": "\n".join(inputs.defaults),
        "RESET_GLOBALS": "\n".join(resets),
        "FREE_INPUTS": "\n".join(inputs.frees),
        "NS": ns,
    })
    export = f'#define {ns}_API __attribute__((visibility("default")))'
    c = f"{program_c}\n/* ---- the library's header ---- */\n{export}\n{header}\n{wrapper}"
    return LibraryText(header, c)


def cdef_text(header: str, ns: str) -> str:
    """The declarations of the header that cffi's cdef reads."""
    body = header.split(CDEF_BEGIN, 1)[1].split(CDEF_END, 1)[0]
    return body.replace(f"{ns}_API ", "")
