"""Building executables from generated C with the platform C compiler (phase `build`).

The runtime (runtime/src/*.c) is compiled once per flag set and cached as
object files; a program's executable is cached under the hash of its C text,
the flags and the runtime, so recompiling an unchanged program only copies
the cached binary.  Cache location: $DCC_CACHE_DIR, else ~/.cache/dcc.
"""

from __future__ import annotations

import functools
import hashlib
import os
import re
import shlex
import shutil
import subprocess
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from dcc.diagnostics import InternalError, UsageError

ROOT = Path(__file__).resolve().parents[2]
RUNTIME = ROOT / "runtime"
BASE_FLAGS = ["-O3", "-std=c11", "-Wall", "-Wextra", "-Wno-psabi", "-pthread", "-ffp-contract=off",
              "-fno-math-errno"]
# -Wno-psabi: the short-vector helpers are static inline, so the note that passing
# 32-byte vectors (double, 4 lanes) changes the ABI without AVX does not apply
LIBS = ["-lz", "-lm", "-pthread"]


def cc() -> str:
    return os.environ.get("CC") or "cc"


def cc_command(compiler: str) -> list[str]:
    """The words of a compiler command ($CC), split as a shell would ("ccache gcc",
    "gcc -fsanitize=address"); a UsageError when the program it names is not found."""
    try:
        words = shlex.split(compiler)
    except ValueError as e:
        raise UsageError(f"cannot split the C compiler command '{compiler}': {e}") from None
    if not words or shutil.which(words[0]) is None:
        where = "$CC is" if os.environ.get("CC") else "the default C compiler is"
        raise UsageError(f"no C compiler found: {where} '{compiler}', and "
                         f"'{words[0] if words else compiler}' is not on the PATH "
                         "(install gcc or clang, or set CC)")
    return words


def cache_dir() -> Path:
    d = Path(os.environ.get("DCC_CACHE_DIR") or Path.home() / ".cache" / "dcc")
    d.mkdir(parents=True, exist_ok=True)
    return d


def _driver_options(compiler: str, opts: tuple[str, ...]) -> str | None:
    """What the compiler driver makes of `opts` (`cc OPTS -###`: the options it passes
    on, -march=rocketlake -mavx2 ... / -target-cpu ..., without paths, which change
    from run to run), or None when it rejects or warns about them."""
    try:
        r = subprocess.run([*cc_command(compiler), *opts, "-###", "-x", "c", "-c", os.devnull, "-o", os.devnull],
                           capture_output=True, text=True, timeout=60, check=False)
    except (OSError, subprocess.SubprocessError, UsageError):
        return None
    if r.returncode != 0 or "warning" in r.stderr:
        return None
    return " ".join(t for t in re.findall(r'"([^"]*)"', r.stderr) if "/" not in t and t != os.devnull)


@functools.lru_cache(maxsize=None)
def host_target(compiler: str) -> tuple[tuple[str, ...], str, tuple[str, ...]]:
    """(-march=native,); what it means on this machine (part of every cache key: a
    cache shared by machines with different CPUs never hands one the other's code);
    and (-mtune=generic,), the scheduling for generated programs, when the compiler
    takes it.  ((), "", ()) when it does not accept -march=native: portable code.

    Generated programs get the host's instructions with generic scheduling, the
    runtime the host's tuning.  Measured on the 2-core Rocket Lake machine this
    project is tested on (128² renders, bench/bench_float.py's cameras, medians of
    7): -mtune=native made Appendix A's renderer 15% slower than portable code; with
    -mtune=generic Fig. 2 is 8%, Appendix A 6%, Hessian mode 7%, Q 10% and crease 25%
    faster than portable code, the Sec. 4.1 ridge lines the same (within 2%); the
    ridge renderers' eigensolver (runtime) prefers the host's tuning.  Results are
    bit-identical either way.  One driver call in the usual case."""
    for tune in (("-mtune=generic",), ()):
        meaning = _driver_options(compiler, ("-march=native", *tune))
        if meaning is not None:
            return ("-march=native",), meaning, tune
    return (), "", ()


def flags(double: bool, long_int: bool = False, extra: tuple[str, ...] = (), portable: bool = False) -> list[str]:
    """The C compiler's flags.  Unless `portable`, code is for the host CPU
    (-march=native, as the original compiler does: wider vectors, AVX); with
    -ffp-contract=off and no -ffast-math the compiler may not fuse or reassociate
    floating-point operations, so results are bit-identical to portable builds
    (tests/e2e/test_portable.py)."""
    f = BASE_FLAGS + ["-I", str(RUNTIME / "include")]
    if not portable:
        f += host_target(cc())[0]
    if double:
        f.append("-DDCC_DOUBLE")
    if long_int:
        f.append("-DDCC_LONG_INT")
    return f + list(extra)


def _hash(*parts: bytes | str) -> str:
    h = hashlib.sha256()
    for p in parts:
        h.update(p.encode() if isinstance(p, str) else p)
        h.update(b"\0")
    return h.hexdigest()[:24]


def runtime_sources() -> list[Path]:
    return sorted((RUNTIME / "src").glob("*.c"))


def runtime_hash(fl: list[str]) -> str:
    files = runtime_sources() + sorted((RUNTIME / "include").rglob("*.h")) + sorted((RUNTIME / "src").glob("*.h"))
    target = host_target(cc())[1] if "-march=native" in fl else ""
    return _hash(cc(), " ".join(fl), target, *[f.name.encode() + f.read_bytes() for f in files])


def _run(cmd: list[str], what: str) -> None:
    """Runs a compiler command whose first word is $CC as given (split here)."""
    r = subprocess.run([*cc_command(cmd[0]), *cmd[1:]], capture_output=True, text=True, check=False)
    if r.returncode != 0 or (r.stderr.strip() and "warning" in r.stderr):
        raise InternalError(f"C compiler failed on {what}:\n{r.stderr.strip()}")


def runtime_objects(fl: list[str]) -> list[Path]:
    d = cache_dir() / f"rt-{runtime_hash(fl)}"
    srcs = runtime_sources()
    objs = [d / (s.stem + ".o") for s in srcs]
    if all(o.exists() for o in objs):
        return objs
    tmp = Path(tempfile.mkdtemp(dir=cache_dir(), prefix="rt-tmp-"))
    with ThreadPoolExecutor(max_workers=os.cpu_count() or 2) as pool:
        list(pool.map(lambda s: _run([cc(), *fl, "-c", str(s), "-o", str(tmp / (s.stem + ".o"))],
                                     f"runtime/{s.name}"), srcs))
    try:
        tmp.rename(d)
    except OSError:  # another process won the race
        shutil.rmtree(tmp, ignore_errors=True)
    return objs


def sanitizer_flags(sanitize: str | None) -> tuple[str, ...]:
    """-fsanitize=LIST for the program and the runtime alike (their objects are cached
    under these flags too); every finding is fatal, with frames in the report."""
    if not sanitize:
        return ()
    return (f"-fsanitize={sanitize}", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer", "-g")


def build_executable(c_text: str, out: Path, double: bool, use_cache: bool = True,
                     long_int: bool = False, portable: bool = False, sanitize: str | None = None) -> bool:
    """Compile and link; returns True when the executable came from the cache."""
    fl = flags(double, long_int, sanitizer_flags(sanitize), portable=portable)
    pfl = fl + list(host_target(cc())[2] if "-march=native" in fl else ())   # the program's own flags
    if sanitize and "address" in sanitize:
        # gcc's use-after-scope instrumentation of the lanes' many short-vector arrays
        # takes minutes (fig2: 79 s instead of 1 s); generated temps live for the
        # whole function, so the check has nothing to find there (the runtime keeps it)
        pfl.append("-fno-sanitize-address-use-after-scope")
    key = _hash(c_text, " ".join(pfl), runtime_hash(fl), str(build_jobs()))
    cached = cache_dir() / f"exe-{key}"
    if use_cache and cached.exists():
        _install(cached, out)
        return True
    objs = runtime_objects(fl)
    with tempfile.TemporaryDirectory(dir=cache_dir()) as td:
        exe = Path(td) / "prog"
        units = split_units(c_text, build_jobs())
        if units is None:
            src = Path(td) / "prog.c"
            src.write_text(c_text)
            _run([cc(), *pfl, str(src), *map(str, objs), "-o", str(exe), *LIBS], "the generated program")
        else:
            srcs = [Path(td) / f"prog{i}.c" for i in range(len(units))]
            for p, text in zip(srcs, units):
                p.write_text(text)
            with ThreadPoolExecutor(max_workers=len(srcs)) as pool:
                list(pool.map(lambda p: _run([cc(), *pfl, "-c", str(p), "-o", str(p.with_suffix(".o"))],
                                             "the generated program"), srcs))
            _run([cc(), *pfl, *(str(p.with_suffix(".o")) for p in srcs), *map(str, objs), "-o", str(exe),
                  *LIBS], "the generated program")
        os.replace(exe, cached) if use_cache else shutil.copy2(exe, cached)
    _install(cached, out)
    return False


SPLIT_MIN_LINES = 6000    # smaller programs build faster as one translation unit


def build_jobs() -> int:
    """How many C compilers a build runs at once: $DCC_BUILD_JOBS, else the CPUs this
    process may use, at most 4."""
    v = os.environ.get("DCC_BUILD_JOBS", "")
    if v:
        if not v.isdigit() or int(v) < 1:
            raise UsageError(f"DCC_BUILD_JOBS must be a positive whole number, not '{v}'")
        return int(v)
    try:
        n = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        n = os.cpu_count() or 1
    return max(1, min(4, n))


def split_units(c_text: str, n: int) -> list[str] | None:
    """The generated functions of c_text spread over n translation units (compiled
    at once, then linked), or None to build it as one.  The C text marks each
    function (dcc.codegen_c.emit.UNIT_MARK) and the tables and main after them
    (MAIN_MARK); every unit gets the text before the first function (prelude, types,
    prototypes) and compiles with DCC_SPLIT, which makes the functions extern with
    hidden visibility instead of static; the first also gets main and the strand
    update.  The other functions go to the least loaded unit, largest first (by
    lines): deterministic for a given n.
    The arithmetic is the same C: the results are the same bits."""
    from dcc.codegen_c.emit import MAIN_MARK, UNIT_MARK
    if n < 2 or c_text.count("\n") < SPLIT_MIN_LINES or MAIN_MARK not in c_text:
        return None
    body, tail = c_text.split(MAIN_MARK + "\n", 1)
    head, *funcs = body.split(UNIT_MARK + "\n")
    if len(funcs) < 2:
        return None
    n = min(n, len(funcs))
    load = [head.count("\n")] * n
    load[0] += tail.count("\n")
    bins: list[list[int]] = [[] for _ in range(n)]
    # the strand update stays with the scheduler loop that calls it (main's unit),
    # which may inline it: its state then stays in registers across the steps
    update = [i for i, f in enumerate(funcs) if f.startswith("DCC_FN int dcc_strand_update(")]
    for i in update + sorted((i for i in range(len(funcs)) if i not in update),
                             key=lambda i: (-funcs[i].count("\n"), i)):
        k = 0 if i in update else min(range(n), key=lambda k: (load[k], k))
        bins[k].append(i)
        load[k] += funcs[i].count("\n")
    units = []
    for k, b in enumerate(bins):
        text = "#define DCC_SPLIT 1\n" + head + "".join(funcs[i] for i in sorted(b))
        units.append(text + (tail if k == 0 else ""))
    return units


def _install(src: Path, out: Path) -> None:
    """Copies src to out: atomically (a temporary file renamed over it) when out is
    new or a regular file, after following symbolic links (the link stays); streamed
    into anything else (/dev/null, a FIFO), which is never replaced.  A UsageError
    'cannot write' when that fails."""
    real = Path(os.path.realpath(out))
    tmp = real.with_name(f".{real.name}.tmp{os.getpid()}")
    try:
        if real.is_dir():
            raise IsADirectoryError(21, "it is a directory")
        if real.exists() and not real.is_file():
            with open(src, "rb") as f, open(real, "wb") as g:
                shutil.copyfileobj(f, g)
            return
        shutil.copy2(src, tmp)
        os.replace(tmp, real)
    except OSError as e:
        tmp.unlink(missing_ok=True)
        raise UsageError(f"cannot write '{out}': {e.strerror or e}") from None
    except BaseException:           # interrupted (Ctrl-C): no half-copied temporary left behind
        tmp.unlink(missing_ok=True)
        raise
