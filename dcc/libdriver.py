"""`dcc --library` and `dcc --json`: the phases after `low` for a library.

    ... -> low -> c (program without main, then the C API) -> build (lib<ns>.so)

`describe` is the JSON description, made from the typed AST (so `--json`
stops after typecheck).  `finish_library` runs phase c (dcc.codegen_c.library)
and, with an output stem DIR/prog, writes DIR/prog.h, DIR/prog.json and
DIR/libprog.so (phase build, dcc.codegen_c.build_shared).  The Python API
(dcc.api) calls it without an output and links the C into its extension.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from dcc.diagnostics import Source
from dcc.interface import describe, sanitize_namespace, to_json
from dcc.options import Options


def namespace_of(opts: Options) -> str:
    return opts.namespace or sanitize_namespace(Path(opts.source).stem)


def description(opts: Options, res: dict) -> dict:
    src: Source = res["source"]
    return describe(res["typed"], opts.source, src.text, namespace_of(opts), opts.double, opts.long_int,
                    opts.snapshot)


def json_text(opts: Options, res: dict) -> str:
    return to_json(description(opts, res))


def library_paths(stem: Path, ns: str) -> tuple[Path, Path, Path]:
    """(header, json, shared library) beside the output stem DIR/prog."""
    return stem.with_name(stem.name + ".h"), stem.with_name(stem.name + ".json"), stem.with_name(f"lib{stem.name}.so")


def finish_library(opts: Options, res: dict, low, timings: dict, run_phase: Callable) -> dict:
    from dcc.codegen_c.emit import emit_module
    from dcc.codegen_c.library import emit_library
    desc = description(opts, res)
    res["json"] = to_json(desc)
    res["description"] = desc

    def emit():
        program = emit_module(low, Path(opts.source).name, with_main=False)
        return emit_library(low, program, desc, opts.double, opts.long_int)
    lib = run_phase("c", timings, emit)
    res["library"] = lib
    res["c"] = lib.c
    if opts.emit_c:
        Path(opts.emit_c).write_text(lib.c)
    if opts.output is None:
        return res
    from dcc.codegen_c.build_shared import build_shared
    stem = Path(opts.output)
    stem.parent.mkdir(parents=True, exist_ok=True)
    header, js, so = library_paths(stem, desc["namespace"])
    res["cached"] = run_phase("build", timings, build_shared, lib.c, so, so.name, opts.double,
                              opts.use_cache, opts.long_int, opts.portable)
    header.write_text(lib.header)
    js.write_text(res["json"])
    return res
