"""dcc.compile: a Diderot program as a cffi extension module, cached.

The program goes through the compiler in library mode (dcc.libdriver): the
library's C, its header and its JSON description.  The extension is built
with cffi's out-of-line API mode: `cdef` reads the header's declarations
(dcc.codegen_c.library.cdef_text), `set_source` includes the header and links
the library's position-independent object and the runtime's
(dcc.codegen_c.build_shared), so the module holds the whole program and
depends on no other shared library.  Calls into it release the GIL (cffi's
API mode does so for every call), so worlds run in parallel from threads.

Cache: <cache_dir()>/py-<key>/ holds <ns>.h, <ns>.json and the module, keyed
by the source path and text, the options, dcc itself (the driver's quick key:
every compiler, grammar and runtime file) and the Python and cffi versions,
so an unchanged program loads without running any phase.
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib.util
import io
import json
import os
import shutil
import sys
import tempfile
import threading
from pathlib import Path
from types import ModuleType

from dcc.interface import namespace_error, sanitize_namespace
from dcc.options import Options

_loaded: dict[str, ModuleType] = {}
_lock = threading.Lock()


class ProgramError(Exception):
    """The program does not compile: the message holds the diagnostics (file:line:col: error: ...)."""


def _key(path: Path, text: str, opts: Options, ns: str) -> str:
    import cffi

    from dcc.driver import _quick_key
    h = hashlib.sha256(_quick_key(text, opts).encode())
    h.update(f"{path.resolve()}|{ns}|{sys.implementation.cache_tag}|{cffi.__version__}|pyext1".encode())
    return h.hexdigest()[:24]


def _front(opts: Options) -> dict:
    """Run the compiler in library mode; user mistakes become ProgramError."""
    from dcc.diagnostics import CompileError, Source, render
    from dcc.driver import PhaseFailure, compile_program
    try:
        return compile_program(opts)
    except CompileError as e:
        src = Source(opts.source, Path(opts.source).read_text(encoding="utf-8"))
        raise ProgramError("\n".join(render(src, d) for d in e.diags)) from None
    except PhaseFailure as f:
        raise ProgramError(f"internal compiler error in phase {f.phase}: {type(f.err).__name__}: {f.err}") from None


def _build(opts: Options, ns: str, key: str, dest: Path) -> None:
    import cffi

    from dcc.codegen_c.build import cache_dir
    from dcc.codegen_c.build_shared import library_object, link_objects
    from dcc.codegen_c.library import cdef_text
    res = _front(opts)
    lib = res["library"]
    obj = library_object(lib.c, opts.double, opts.long_int, opts.portable)
    rt = link_objects(opts.double, opts.long_int, opts.portable)
    tmp = Path(tempfile.mkdtemp(dir=cache_dir(), prefix="py-tmp-"))
    try:
        (tmp / f"{ns}.h").write_text(lib.header)
        (tmp / f"{ns}.json").write_text(res["json"])
        ffi = cffi.FFI()
        ffi.cdef(cdef_text(lib.header, ns))
        ffi.set_source(f"_dcc_{ns}_{key}", f'#include "{ns}.h"', include_dirs=[str(tmp)],
                       extra_objects=[str(obj), *map(str, rt)], libraries=["z", "m"],
                       extra_link_args=["-pthread"])
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            so = Path(ffi.compile(tmpdir=str(tmp / "build"), verbose=False))
        os.replace(so, tmp / so.name)
        shutil.rmtree(tmp / "build", ignore_errors=True)
        try:
            tmp.rename(dest)
        except OSError:          # another process built it first
            shutil.rmtree(tmp, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def _load(dest: Path, ns: str, key: str) -> ModuleType:
    name = f"_dcc_{ns}_{key}"
    if name in _loaded:
        return _loaded[name]
    so = next(dest.glob(f"{name}.*.so"), None) or next(dest.glob(f"{name}*.so"))
    spec = importlib.util.spec_from_file_location(name, so)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    _loaded[name] = mod
    return mod


def compile(source: str | os.PathLike, double: bool = False, long_int: bool = False,
            namespace: str | None = None, use_cache: bool = True, portable: bool = False,
            snapshot: bool = False):
    """Compile a Diderot program (cached) and load it: a dcc.Program.

    The options are the command line's (--double, --long-int, --namespace,
    --no-cache, --portable, --snapshot: worlds get snapshot()).

    Raises FileNotFoundError for a missing file, ProgramError (with the
    file:line:col: diagnostics) when the program does not compile."""
    from dcc.api.world import make_program
    from dcc.codegen_c.build import cache_dir
    path = Path(source)
    if not path.is_file():
        raise FileNotFoundError(f"no Diderot program '{source}'")
    ns = namespace or sanitize_namespace(path.stem)
    why = namespace_error(ns)
    if why:
        raise ValueError(why)
    text = path.read_text(encoding="utf-8")
    opts = Options(source=str(path), library=True, namespace=ns, double=double, long_int=long_int,
                   use_cache=use_cache, portable=portable, snapshot=snapshot)
    key = _key(path, text, opts, ns)
    dest = cache_dir() / f"py-{key}"
    with _lock:
        if not use_cache and dest.exists() and f"_dcc_{ns}_{key}" not in _loaded:
            shutil.rmtree(dest, ignore_errors=True)
        if not dest.exists():
            _build(opts, ns, key, dest)
        mod = _load(dest, ns, key)
    desc = json.loads((dest / f"{ns}.json").read_text())
    return make_program(mod, desc)
