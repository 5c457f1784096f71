"""Building a program's library (phase `build` of `dcc --library`) and the
objects the Python API links into its extension modules.

Everything is compiled with the executable's flags (dcc.codegen_c.build.flags)
plus -fPIC -fvisibility=hidden: the same code, position independent, and only
the API's functions (marked visibility("default") by the library's C)
exported, so that two libraries in one process - say a float and a double
build, each with its own copy of the runtime - never bind to each other's
runtime functions.  The runtime objects for these flags are a cache entry of
their own (rt-<hash>); the program's object and shared library are cached
under the hash of the library C, the flags and the runtime.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

from dcc.codegen_c.build import (
    LIBS,
    _hash,
    _install,
    _run,
    cache_dir,
    cc,
    flags,
    runtime_hash,
    runtime_objects,
)

PIC = ("-fPIC", "-fvisibility=hidden")


def pic_flags(double: bool, long_int: bool = False, portable: bool = False) -> list[str]:
    return flags(double, long_int, PIC, portable)


def library_object(c_text: str, double: bool, long_int: bool = False, portable: bool = False) -> Path:
    """The cached position-independent object of a library's C."""
    fl = pic_flags(double, long_int, portable)
    obj = cache_dir() / f"libobj-{_hash(c_text, ' '.join(fl), runtime_hash(fl))}.o"
    if obj.exists():
        return obj
    with tempfile.TemporaryDirectory(dir=cache_dir()) as td:
        src = Path(td) / "lib.c"
        src.write_text(c_text)
        tmp = Path(td) / "lib.o"
        _run([cc(), *fl, "-c", str(src), "-o", str(tmp)], "the generated library")
        os.replace(tmp, obj)
    return obj


def link_objects(double: bool, long_int: bool = False, portable: bool = False) -> list[Path]:
    """The runtime's position-independent objects (cached)."""
    return runtime_objects(pic_flags(double, long_int, portable))


def build_shared(c_text: str, out: Path, soname: str, double: bool, use_cache: bool = True,
                 long_int: bool = False, portable: bool = False) -> bool:
    """Compile and link lib<ns>.so; returns True when it came from the cache."""
    fl = pic_flags(double, long_int, portable)
    key = _hash(c_text, " ".join(fl), runtime_hash(fl), soname)
    cached = cache_dir() / f"so-{key}.so"
    if use_cache and cached.exists():
        _install(cached, out)
        return True
    obj = library_object(c_text, double, long_int, portable)
    objs = link_objects(double, long_int, portable)
    with tempfile.TemporaryDirectory(dir=cache_dir()) as td:
        so = Path(td) / soname
        _run([cc(), "-shared", *fl, f"-Wl,-soname,{soname}", str(obj), *map(str, objs), "-o", str(so), *LIBS],
             "the library")
        os.replace(so, cached) if use_cache else shutil.copy2(so, cached)
    _install(cached, out)
    return False
