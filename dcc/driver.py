"""The dcc command line and the phase ladder.

    parse -> typecheck -> high -> high-normalize -> mid -> low -> c -> build

`run_phase` times each phase, turns unexpected exceptions into an internal
error naming the phase, and stops early for `--check`, `--print-ir` and
`--emit-c`.  A user's mistake (CompileError) exits 1 with `file:line:col:`
diagnostics; a compiler bug exits 2.
"""

from __future__ import annotations

import argparse
import gc
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

from dcc.diagnostics import CompileError, InternalError, Source, UsageError, render
from dcc.options import Options

T = TypeVar("T")

PHASES = ("parse", "typecheck", "high", "high-normalize", "mid", "low", "c", "build")
IR_STAGES = {"high": "high-normalize", "mid": "mid", "low": "low"}


class PhaseFailure(Exception):
    def __init__(self, phase: str, err: BaseException):
        self.phase, self.err = phase, err


def run_phase(name: str, timings: dict[str, float], fn: Callable[..., T], *args) -> T:
    t0 = time.perf_counter()
    try:
        return fn(*args)
    except (CompileError, UsageError):
        raise
    except RecursionError as e:
        raise PhaseFailure(name, e) from e
    except Exception as e:  # a compiler bug, never a user's mistake
        raise PhaseFailure(name, e) from e
    finally:
        timings[name] = time.perf_counter() - t0


def after(opts: Options, phase: str, mod):
    """Check (--check-ir) and dump (--dump-after) the IR a phase produced."""
    from dcc import irprint
    from dcc.ircheck import check_module
    if opts.check_ir:
        try:
            check_module(mod, phase)
        except InternalError as e:
            raise PhaseFailure(phase, e) from e
    if opts.dump_after in (phase, "all"):
        sys.stderr.write(irprint.print_module(mod, "unicode"))
    return mod


def compile_program(opts: Options, timings: dict[str, float] | None = None) -> dict:
    """Run the phases opts asks for; returns what they produced (keyed by phase).
    Runs on a thread with a deep stack (dcc.deepstack): deeply nested expressions
    recurse deeply in every phase."""
    from dcc.deepstack import call_deep
    return call_deep(_compile_program, opts, {} if timings is None else timings)


def _compile_program(opts: Options, timings: dict[str, float]) -> dict:
    text = _read_source(opts.source)
    _check_outputs(opts)
    src = Source(opts.source, text)
    res: dict = {"source": src}
    quick = (_quick_key(text, opts) if opts.output and opts.use_cache
             and not (opts.emit_c or opts.check_ir or opts.library) else None)
    if quick is not None and _install_cached(quick, Path(opts.output)):
        res["cached"] = True
        return res
    # the phases are imported only when a program is really compiled
    from dcc import irprint
    from dcc.codegen_c.build import build_executable
    from dcc.codegen_c.emit import emit_module
    from dcc.highir.from_ast import translate
    from dcc.highir.normalize import normalize_module
    from dcc.lowir.from_mid import lower
    from dcc.lowir.optimize import optimize
    from dcc.midir.from_high import expand_probes
    from dcc.parser import parse
    from dcc.typecheck import check
    from dcc.typecheck.ranges import check_int_literals
    from dcc.ein.terms import clear_intern
    clear_intern()
    prog = run_phase("parse", timings, parse, text, opts.source)
    if opts.consts:
        from dcc.parser.consts import override_consts
        prog = override_consts(prog, opts.consts)
    typed = run_phase("typecheck", timings, check, prog, src)
    check_int_literals(typed, 64 if opts.long_int else 32)
    res["typed"] = typed
    if opts.check_only:
        return res
    if opts.json and not opts.library:
        from dcc.libdriver import json_text
        res["json"] = json_text(opts, res)
        return res
    high = after(opts, "high", run_phase("high", timings, translate, typed))
    high = after(opts, "high-normalize", run_phase("high-normalize", timings, normalize_module, high))
    res["high"] = high
    if opts.stop_after in ("high", "high-normalize"):
        return res
    mid = after(opts, "mid", run_phase("mid", timings, expand_probes, high))
    res["mid"] = mid
    if opts.stop_after == "mid":
        return res
    low = after(opts, "low", run_phase("low", timings, lambda m: optimize(lower(m)), mid))
    res["low"] = low
    if opts.stop_after == "low":
        return res
    if opts.print_ir:
        stage = {"high": high, "mid": mid, "low": low}[opts.ir_stage]
        res["ir_text"] = irprint.print_module(stage, opts.print_ir)
        return res
    low.info["snapshot"] = opts.snapshot
    low.info["no_lanes"] = not opts.lanes
    if opts.library:
        from dcc.libdriver import finish_library
        return finish_library(opts, res, low, timings, run_phase)
    c_text = run_phase("c", timings, emit_module, low, Path(opts.source).name)
    res["c"] = c_text
    if opts.emit_c:
        try:
            Path(opts.emit_c).write_text(c_text)
        except OSError as e:
            raise UsageError(f"cannot write '{opts.emit_c}': {e.strerror or e}") from None
    if opts.output is None:
        return res
    res["cached"] = run_phase("build", timings, build_executable, c_text, Path(opts.output),
                              opts.double, opts.use_cache, opts.long_int, opts.portable, opts.sanitize)
    if quick is not None:
        _remember(quick, Path(opts.output))
    return res


def _read_source(path: str) -> str:
    """The program's text (a UTF-8 byte-order mark dropped); a UsageError naming the
    path when it cannot be read.  /dev/null reads as an empty program."""
    p = Path(path)
    if p.is_dir():
        raise UsageError(f"cannot read '{path}': it is a directory")
    try:
        return p.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise UsageError(f"cannot read '{path}': no such file") from None
    except OSError as e:
        raise UsageError(f"cannot read '{path}': {e.strerror or e}") from None


def _check_outputs(opts: Options) -> None:
    """Refuse, before any phase runs, an executable or C file that would replace the
    source, that names a directory, or whose directory does not exist."""
    import os
    paths = [("", opts.emit_c)] + ([] if getattr(opts, "library", False) else [("", opts.output)])
    for _, path in paths:
        if path is None:
            continue
        p = Path(path)
        if p.exists() and os.path.samefile(p, opts.source):
            raise UsageError(f"cannot write '{path}': it is the source file")
        if p.is_dir():
            raise UsageError(f"cannot write '{path}': it is a directory")
        if not p.parent.is_dir():
            raise UsageError(f"cannot write '{path}': no such directory '{p.parent}'")


def _quick_key(text: str, opts: Options) -> str:
    """Hash of the source, the options that shape the C, and dcc itself (compiler,
    grammar, runtime): an unchanged program is found without running any phase."""
    import hashlib
    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha256(text.encode())
    import os
    h.update(f"double={opts.double} long_int={opts.long_int} portable={opts.portable} "
             f"cc={os.environ.get('CC', 'cc')} name={Path(opts.source).name}".encode())
    h.update(repr(opts.consts).encode())
    h.update(f"sanitize={opts.sanitize} snapshot={opts.snapshot} lanes={opts.lanes}".encode())
    if not opts.portable:
        from dcc.codegen_c.build import cc, host_target
        h.update(host_target(cc())[1].encode())
    for sub in ("dcc", "grammar", "runtime"):
        for f in sorted((root / sub).rglob("*")):
            if f.suffix in (".py", ".lark", ".c", ".h") and f.is_file():
                st = f.stat()
                h.update(f"{f.relative_to(root)}:{st.st_size}:{st.st_mtime_ns}".encode())
    return h.hexdigest()[:24]


def _install_cached(key: str, out: Path) -> bool:
    from dcc.codegen_c.build import _install, cache_dir
    exe = cache_dir() / f"src-{key}"
    if not exe.exists():
        return False
    _install(exe, out)
    return True


def _remember(key: str, out: Path) -> None:
    import os
    import shutil

    from dcc.codegen_c.build import cache_dir
    if not out.is_file():        # streamed into a device or FIFO: nothing to copy back
        return
    dst = cache_dir() / f"src-{key}"
    tmp = dst.with_name(dst.name + f".tmp{os.getpid()}")
    shutil.copy2(out, tmp)
    os.replace(tmp, dst)


SANITIZERS = ("address", "undefined", "thread")


def parse_args(argv: list[str]) -> Options:
    ap = argparse.ArgumentParser(prog="dcc", description="Compile a Diderot program to a native executable.")
    ap.epilog = "--C<name>=<value>: the value of the program's 'const' global <name> (an expression)"
    ap.add_argument("source", help="the .diderot program")
    ap.add_argument("-o", "--output", help="executable to write (default: the program's stem)")
    ap.add_argument("--check", action="store_true", help="parse and type-check only")
    ap.add_argument("--print-ir", choices=("text", "unicode", "latex"), help="print an IR stage and stop")
    ap.add_argument("--ir-stage", choices=tuple(IR_STAGES), default="high", help="IR stage for --print-ir")
    ap.add_argument("--emit-c", metavar="FILE", help="also write the generated C to FILE")
    ap.add_argument("--double", action="store_true", help="64-bit reals (default: 32-bit float)")
    ap.add_argument("--long-int", action="store_true", help="64-bit ints (default: 32-bit)")
    ap.add_argument("--portable", action="store_true",
                    help="generate code for any CPU of this architecture (default: for this machine's "
                         "CPU, -march=native; results are bit-identical either way)")
    ap.add_argument("--sanitize", metavar="LIST", default=os.environ.get("DCC_SANITIZE") or None,
                    help="build the executable and its runtime with the C compiler's sanitizers: "
                         "address,undefined (or a subset) or thread; any finding stops the run with "
                         "the sanitizer's report (default: $DCC_SANITIZE)")
    ap.add_argument("--snapshot", action="store_true",
                    help="executables take -s N (write the state of every strand after creation and "
                         "every N steps) and -sp PREFIX / -sp-<name> PREFIX; libraries get "
                         "NS_snapshot_<output>")
    ap.add_argument("--no-lanes", action="store_true",
                    help="run one strand at a time (by default, strands that run independently run "
                         "several at once, one per SIMD lane: the same results, bit for bit)")
    ap.add_argument("--no-cache", action="store_true", help="do not use the compilation cache")
    ap.add_argument("--timings", action="store_true", help="print the time each phase took")
    ap.add_argument("--stats", action="store_true",
                    help="print each phase's time and the size of each IR and of the C (stderr)")
    ap.add_argument("--check-ir", action="store_true", help="check the IR after every phase")
    ap.add_argument("--dump-after", metavar="PHASE", choices=PHASES[2:6] + ("all",),
                    help="print the IR after PHASE (or all) to stderr")
    ap.add_argument("--stop-after", metavar="PHASE", choices=PHASES[:7], help="stop after PHASE")
    ap.add_argument("--library", action="store_true",
                    help="build a library: -o DIR/prog writes DIR/prog.h, DIR/libprog.so and DIR/prog.json")
    ap.add_argument("--namespace", metavar="NAME", help="prefix of the library's C names (default: the file stem)")
    ap.add_argument("--json", action="store_true", help="print the program's JSON description (inputs, outputs)")
    from dcc.parser.consts import split_const_flags
    argv, consts = split_const_flags(argv)
    a = ap.parse_args(argv)
    if a.namespace is not None:
        from dcc.interface import namespace_error
        why = namespace_error(a.namespace)
        if why:
            ap.exit(1, f"dcc: error: {why}\n")
    if a.sanitize is not None:
        kinds = a.sanitize.split(",")
        if not kinds or any(k not in SANITIZERS for k in kinds) or ("thread" in kinds and len(kinds) > 1):
            ap.exit(1, f"dcc: error: --sanitize takes address, undefined or both (address,undefined), or "
                       f"thread; got '{a.sanitize}'\n")
        if a.library:
            ap.exit(1, "dcc: error: --sanitize builds executables only (a sanitized library needs the "
                       "sanitizer's runtime preloaded into the application)\n")
    out = a.output
    if out is None and not (a.check or a.print_ir):
        out = str(Path(a.source).with_suffix(""))
        if out == a.source:
            out += ".exe"
    if a.check or a.print_ir or a.stop_after or (a.json and not a.library):
        out = None
    return Options(source=a.source, output=out, check_only=a.check or a.stop_after in ("parse", "typecheck"),
                   print_ir=a.print_ir, ir_stage=a.ir_stage, emit_c=a.emit_c, double=a.double,
                   long_int=a.long_int, portable=a.portable, sanitize=a.sanitize,
                   use_cache=not (a.no_cache or a.stats), timings=a.timings or a.stats,
                   stats=a.stats, check_ir=a.check_ir,
                   dump_after=a.dump_after, stop_after=a.stop_after,
                   library=a.library, namespace=a.namespace, json=a.json, consts=consts,
                   snapshot=a.snapshot, lanes=not a.no_lanes)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    opts = parse_args(argv)
    # a compilation allocates millions of small objects and few cycles: collecting
    # the youngest generation every 100k allocations instead of 700 saves 7% of the
    # Python phases of the largest programs (bench/bench_compile.py)
    gc.set_threshold(100_000, 50, 100)
    timings: dict[str, float] = {}
    try:
        res = compile_program(opts, timings)
    except UsageError as e:
        print(f"dcc: error: {e}", file=sys.stderr)
        return 1
    except CompileError as e:
        src = Source(opts.source, _read(opts.source))
        for d in e.diags:
            print(render(src, d), file=sys.stderr)
        return 1
    except PhaseFailure as f:
        detail = f"{type(f.err).__name__}: {f.err}" if not isinstance(f.err, InternalError) else str(f.err)
        print(f"dcc: internal compiler error in phase {f.phase}: {detail}", file=sys.stderr)
        return 2
    except UnicodeDecodeError:
        print(f"dcc: error: '{opts.source}' is not UTF-8 text", file=sys.stderr)
        return 1
    except KeyboardInterrupt:       # Ctrl-C: no traceback, the shell's status for SIGINT
        print("dcc: interrupted", file=sys.stderr)
        return 130
    if "ir_text" in res:
        sys.stdout.write(res["ir_text"])
    if opts.json and "json" in res:
        sys.stdout.write(res["json"])
    if opts.stats:
        print(ir_stats(res), file=sys.stderr)
    if opts.timings:
        for k, v in timings.items():
            print(f"{k:16s} {v * 1000:8.1f} ms", file=sys.stderr)
    return 0


def ir_stats(res: dict) -> str:
    """Sizes of the IRs a compilation produced: statements, EIN term nodes, C lines."""
    from dcc import ir
    from dcc.ein.traverse import walk
    lines = []
    for stage in ("high", "mid", "low"):
        mod = res.get(stage)
        if mod is None:
            continue
        stmts = [s for f in mod.funcs for s in ir.walk(f.body)]
        lets = [s for s in stmts if isinstance(s, ir.Let)]
        terms = sum(sum(1 for _ in walk(s.attr("ein").body)) for s in lets if s.op == "ein")
        biggest = max(((len(list(ir.walk(f.body))), f.name) for f in mod.funcs), default=(0, "-"))
        lines.append(f"{stage:16s} {len(stmts):7d} statements, {len(lets):7d} lets, {terms:8d} EIN term nodes "
                     f"(largest function: {biggest[1]}, {biggest[0]} statements)")
    if "c" in res:
        lines.append(f"{'c':16s} {res['c'].count(chr(10)):7d} lines")
    return "\n".join(lines)


def _read(path: str) -> str:
    try:
        return Path(path).read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError):
        return ""


if __name__ == "__main__":
    sys.exit(main())
