"""Compiler options: one frozen value passed down the phases (never globals)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class Options:
    source: str
    output: str | None = None
    check_only: bool = False
    print_ir: str | None = None      # 'text', 'unicode' or 'latex'
    ir_stage: str = "high"           # 'high', 'mid' or 'low'
    emit_c: str | None = None
    double: bool = False
    long_int: bool = False           # 64-bit int (default 32-bit)
    portable: bool = False           # code for any CPU of the architecture (default: this host's)
    sanitize: str | None = None      # e.g. 'address,undefined' or 'thread': sanitizer build
    use_cache: bool = True
    timings: bool = False
    stats: bool = False              # print IR sizes (and timings)
    check_ir: bool = False           # run the IR checker after every phase
    dump_after: str | None = None    # phase name or 'all': print that IR to stderr
    stop_after: str | None = None    # phase name: stop there
    library: bool = False            # --library: DIR/prog.h, DIR/libprog.so, DIR/prog.json
    namespace: str | None = None     # the library's C prefix (default: from the file stem)
    json: bool = False               # --json: print the program's JSON description
    consts: tuple[tuple[str, str], ...] = ()  # --C<name>=<value>: values of `const` globals
    snapshot: bool = False           # --snapshot: executables take -s N / -sp, libraries get NS_snapshot_<x>
    lanes: bool = True               # SIMD across strands (--no-lanes: one strand at a time)
