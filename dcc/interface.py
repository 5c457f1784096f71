"""What a compiled program takes and gives: its inputs, outputs and strand state.

Read from the typed AST (so `dcc --json` needs only the front end) and
written as the JSON description a library ships with (`dcc --library` writes
it as prog.json, `dcc --json` prints the same text).  The shape follows the
original compiler's `--json` (reference-semantics 5.9) where it has one:

    {"program", "source-file", "namespace", "version", "float-size", "int-size",
     "target", "strands": "array" | "collection", "grid": [iterator names],
     "inputs":  [{"name", "type", "type-text", "shape", "description",
                  "has-default", "default", "default-expr", "set", "get"}],
     "outputs": [{"name", "type", "type-text", "shape", "get", "write", "snapshot"}],
     "state":   [{"name", "type", "type-text", "shape", "output"}]}

Types are "int", "bool", "string", {"kind": "tensor", "shape"} (real is the
tensor of shape []), {"kind": "image", "dimension", "shape"} (the voxel
shape), {"kind": "seq", "elem-ty", "size"} or {"kind": "dynseq", "elem-ty"}.
"shape" is the numpy shape of a value (a dynamic sequence's length is null;
an image's is its voxel shape).  "default" is the default's value when it is
a constant (for an image or a sequence the file name of `image("f")`), else
null with the source text in "default-expr".
"""

from __future__ import annotations

import json
import re
from typing import Any

from dcc import __version__
from dcc import ast as A
from dcc.types import BoolTy, ImageTy, IntTy, SeqTy, StringTy, TensorTy, Type

RESERVED_NAMESPACE = "dcc"


def sanitize_namespace(stem: str) -> str:
    """A C identifier from a file stem: other characters become '_', a leading digit
    gets a 'p' in front, and the runtime's own prefix 'dcc' gets 'prog_' in front."""
    ns = re.sub(r"[^A-Za-z0-9_]", "_", stem) or "prog"
    if ns[0].isdigit():
        ns = "p" + ns
    if ns.lower().startswith(RESERVED_NAMESPACE):
        ns = "prog_" + ns
    return ns


def namespace_error(ns: str) -> str | None:
    """Why ns cannot be a namespace (None when it can)."""
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", ns):
        return f"namespace '{ns}' is not a C identifier"
    if ns.lower().startswith(RESERVED_NAMESPACE):
        return f"namespace '{ns}' is reserved (names starting with 'dcc' belong to the runtime)"
    return None


def type_json(ty: Type) -> Any:
    match ty:
        case IntTy():
            return "int"
        case BoolTy():
            return "bool"
        case StringTy():
            return "string"
        case TensorTy(shape=s):
            return {"kind": "tensor", "shape": list(s)}
        case ImageTy(dim=d, shape=s):
            return {"kind": "image", "dimension": d, "shape": list(s)}
        case SeqTy(elem=e, n=None):
            return {"kind": "dynseq", "elem-ty": type_json(e)}
        case SeqTy(elem=e, n=n):
            return {"kind": "seq", "elem-ty": type_json(e), "size": n}
    return str(ty)


def value_shape(ty: Type) -> list[int | None]:
    match ty:
        case TensorTy(shape=s) | ImageTy(shape=s):
            return list(s)
        case SeqTy(elem=e, n=n):
            return [n, *value_shape(e)]
    return []


def constant(e: A.Expr | None) -> Any:
    """The value of a constant default (numbers, nested lists for tensors), else None."""
    match e:
        case A.IntLit(value=v) | A.BoolLit(value=v) | A.StringLit(value=v):
            return v
        case A.RealLit(value=v):
            return float(v)
        case A.TensorCons(elems=es) | A.SeqCons(elems=es):
            vals = [constant(x) for x in es]
            return None if any(v is None for v in vals) else vals
        case A.LoadImage(path=p):
            return p
        case A.Prim(op="int2real", args=(x,)):
            v = constant(x)
            return None if v is None else float(v)
        case A.Prim(op="neg" | "ineg", args=(x,)):
            v = constant(x)
            return None if v is None else _negate(v)
    return None


def _negate(v: Any) -> Any:
    return [_negate(x) for x in v] if isinstance(v, list) else -v


def _source_text(text: str, span) -> str:
    lines = text.splitlines()
    if span.line == span.end_line:
        return lines[span.line - 1][span.col - 1:span.end_col - 1]
    body = [lines[span.line - 1][span.col - 1:], *lines[span.line:span.end_line - 1],
            lines[span.end_line - 1][:span.end_col - 1]]
    return "\n".join(body)


def describe(typed: A.Program, source_file: str, source_text: str, namespace: str,
             double: bool, long_int: bool, snapshot: bool = False) -> dict:
    """The JSON description (a dict) of a type-checked program."""
    ns = namespace
    inputs = []
    for d in typed.decls:
        if not isinstance(d, A.InputDecl):
            continue
        value = constant(d.default)
        file_like = isinstance(d.ty, ImageTy) or (isinstance(d.ty, SeqTy) and d.ty.n is None)
        setters = ([f"{ns}_input_set_by_name_{d.name}", f"{ns}_input_set_{d.name}"] if file_like
                   else f"{ns}_input_set_{d.name}")
        inputs.append({
            "name": d.name, "type": type_json(d.ty), "type-text": str(d.ty),
            "shape": value_shape(d.ty), "description": d.desc or "",
            "has-default": d.default is not None, "default": value,
            "default-expr": (None if d.default is None or value is not None
                             else _source_text(source_text, d.default.span)),
            "set": setters, "get": None if file_like else f"{ns}_input_get_{d.name}",
        })
    strand = typed.strands[0]
    state = [{"name": s.name, "type": type_json(s.ty), "type-text": str(s.ty),
              "shape": value_shape(s.ty), "output": s.output} for s in strand.state]
    outputs = [{"name": s["name"], "type": s["type"], "type-text": s["type-text"], "shape": s["shape"],
                "get": f"{ns}_output_get_{s['name']}", "write": f"{ns}_output_write_{s['name']}",
                "snapshot": f"{ns}_snapshot_{s['name']}" if snapshot else None}
               for s in state if s["output"]]
    init = typed.initially
    return {
        "program": source_file.rsplit("/", 1)[-1].rsplit(".", 1)[0],
        "source-file": source_file,
        "namespace": ns,
        "version": f"dcc {__version__}",
        "float-size": 64 if double else 32,
        "int-size": 64 if long_int else 32,
        "target": "pthread",
        "strands": init.kind if init is not None else "array",
        "grid": [it.var for it in init.iters] if init is not None else [],
        "inputs": inputs,
        "outputs": outputs,
        "state": state,
    }


def to_json(desc: dict) -> str:
    return json.dumps(desc, indent=2, ensure_ascii=False) + "\n"
