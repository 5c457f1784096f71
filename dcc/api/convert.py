"""Python values to the C API's input setters, checked against the input's type.

Every mistake raises InputError naming the input, its Diderot type and what
was given.  Reals are converted as the executable's command line and NRRD
reader convert them (to the program's real type, rounding to nearest), so
the same values give the same bits.
"""

from __future__ import annotations

import math
import numbers
import os
from typing import Any

import numpy as np

from dcc.api.image import Image


def _fail(spec, want: str, value: Any):
    from dcc.api.world import InputError
    got = type(value).__name__
    if isinstance(value, np.ndarray):
        got = f"an array of shape {value.shape} and dtype {value.dtype}"
    elif isinstance(value, list | tuple):
        got = f"a {got} of {len(value)} items"
    raise InputError(f"input '{spec.name}' ({spec.type}) expects {want}, got {got}")


def _is_int(v) -> bool:
    return isinstance(v, numbers.Integral) and not isinstance(v, bool | np.bool_)


def _is_real(v) -> bool:
    return isinstance(v, numbers.Real) and not isinstance(v, bool | np.bool_)


def _array(spec, value, shape: tuple, want: str, elem: str) -> np.ndarray:
    if isinstance(value, str | bytes) or value is None:
        _fail(spec, want, value)
    try:
        arr = np.asarray(value)
    except (ValueError, TypeError):
        _fail(spec, want, value)
    if arr.dtype.kind not in ("biuf" if elem == "bool" else "iuf"):
        _fail(spec, want, value)
    if arr.shape != shape and not (arr.ndim == 1 and arr.size == math.prod(shape)):
        _fail(spec, want, value)
    return arr.reshape(-1)


def _limits(w) -> tuple[int, int]:
    bits = 64 if w.program.long_int else 32
    return -(1 << (bits - 1)), (1 << (bits - 1)) - 1


def _value(w, spec, value):
    """The C argument for a value input (not image or dynamic sequence)."""
    ffi, ns = w.program.ffi, w.program.namespace
    if spec.kind == "int":
        lo, hi = _limits(w)
        if not _is_int(value) or not lo <= int(value) <= hi:
            _fail(spec, f"an int in [{lo}, {hi}]", value)
        return int(value)
    if spec.kind == "bool":
        if not isinstance(value, bool | np.bool_):
            _fail(spec, "a bool", value)
        return bool(value)
    if spec.kind == "string":
        if not isinstance(value, str):
            _fail(spec, "a str", value)
        return ffi.new("char[]", value.encode())
    if spec.kind == "real":
        if not _is_real(value):
            _fail(spec, "a real number", value)
        return float(value)
    # tensors and fixed sequences: an array of the input's shape (or flat, of its size)
    shape = tuple(spec.shape)
    n = math.prod(shape)
    want = f"{n} {spec.elem}s (shape {shape})"
    flat = _array(spec, value, shape, want, spec.elem)
    if spec.elem == "int":
        if flat.dtype.kind == "f" and not np.all(flat == np.round(flat)):
            _fail(spec, want, value)
        return ffi.new(f"{ns}_int_t[]", [int(x) for x in flat])
    if spec.elem == "bool":
        return ffi.new("bool[]", [bool(x) for x in flat])
    return ffi.new(f"{ns}_real_t[]", flat.astype(np.float64).tolist())


def set_input(w, spec, value) -> None:
    from dcc.api.world import InputError
    fn = w.program.fn
    if spec.kind in ("image", "dynseq"):
        failed = _set_file(w, spec, value)
    else:
        failed = fn(f"input_set_{spec.name}")(w._w, _value(w, spec, value))
    if failed:
        raise InputError(w._error())


def _set_file(w, spec, value) -> bool:
    fn = w.program.fn
    if isinstance(value, Image) and value.path is not None:
        value = value.path
    if isinstance(value, str | os.PathLike):
        failed = fn(f"input_set_by_name_{spec.name}")(w._w, os.fsencode(value))
        if not failed:
            w._files[spec.name] = Image.load(value) if spec.kind == "image" else os.fspath(value)
        return failed
    if spec.kind == "image":
        return _set_image(w, spec, value)
    return _set_dynseq(w, spec, value)


def _set_image(w, spec, value) -> bool:
    prog, ffi = w.program, w.program.ffi
    ty = prog.description["inputs"][list(prog.inputs).index(spec.name)]["type"]
    dim, vshape = ty["dimension"], tuple(ty["shape"])
    want = (f"a dcc.Image (or a NRRD file name) of dimension {dim} with "
            f"{'scalar voxels' if not vshape else f'voxels of shape {vshape}'}")
    if isinstance(value, np.ndarray):
        value = Image(value)
    if not isinstance(value, Image):
        _fail(spec, want, value)
    data = value.data
    if (value.dim is not None and value.dim != dim) or data.ndim != dim + len(vshape) \
            or data.shape[dim:] != vshape or data.dtype.kind not in "biuf":
        from dcc.api.world import InputError
        raise InputError(f"input '{spec.name}' ({spec.type}) expects {want}, got an image of shape "
                         f"{data.shape} and dtype {data.dtype}"
                         + (f" (dimension {value.dim})" if value.dim is not None else ""))
    try:
        origin, dirs = value.frame(dim)
    except ValueError as e:
        from dcc.api.world import InputError
        raise InputError(f"input '{spec.name}' ({spec.type}): {e}") from None
    samples = np.ascontiguousarray(data, dtype=prog.real)
    sizes = ffi.new("uint32_t[]", list(data.shape[:dim][::-1]))
    o = ffi.new("double[]", origin.tolist())
    d = ffi.new("double[]", np.ascontiguousarray(dirs).reshape(-1).tolist())
    buf = ffi.cast(f"{prog.namespace}_real_t *", ffi.from_buffer(samples))
    failed = prog.fn(f"input_set_{spec.name}")(w._w, sizes, buf, o, d)
    if not failed:
        w._files[spec.name] = value
    return failed


def _set_dynseq(w, spec, value) -> bool:
    prog, ffi = w.program, w.program.ffi
    eshape = tuple(spec.shape[1:])
    want = f"a NRRD file name or an array of shape (n, {', '.join(map(str, eshape))})" if eshape else \
        "a NRRD file name or an array of shape (n,)"
    if isinstance(value, bytes) or value is None:
        _fail(spec, want, value)
    try:
        arr = np.asarray(value)
    except (ValueError, TypeError):
        _fail(spec, want, value)
    if arr.size == 0:
        arr = arr.reshape((0, *eshape))
    if arr.dtype.kind not in "biuf" or arr.ndim != 1 + len(eshape) or arr.shape[1:] != eshape:
        _fail(spec, want, value)
    if spec.elem == "real":
        data = np.ascontiguousarray(arr, dtype=prog.real)
        ctype = f"{prog.namespace}_real_t *"
    else:
        if arr.dtype.kind == "f" and not np.all(arr == np.round(arr)):
            _fail(spec, want + " of integers", value)
        data = np.ascontiguousarray(arr, dtype=prog.int)
        ctype = f"{prog.namespace}_int_t *"
    n = len(data)
    buf = ffi.cast(ctype, ffi.from_buffer(data)) if data.size else ffi.NULL
    failed = prog.fn(f"input_set_{spec.name}")(w._w, n, buf)
    if not failed:
        w._files[spec.name] = arr
    return failed


def get_input(w, spec):
    """The current value of a value input (Python scalar, str, or numpy array)."""
    prog, ffi = w.program, w.program.ffi
    ns = prog.namespace
    get = prog.fn(f"input_get_{spec.name}")
    if spec.kind in ("int", "bool", "real", "string"):
        ctype = {"int": f"{ns}_int_t *", "bool": "bool *", "real": f"{ns}_real_t *",
                 "string": "const char **"}[spec.kind]
        out = ffi.new(ctype)
        if get(w._w, out):
            return None
        v = out[0]
        if spec.kind == "string":
            return ffi.string(v).decode()
        return {"int": int, "bool": bool, "real": float}[spec.kind](v)
    n = math.prod(spec.shape)
    ctype = {"int": f"{ns}_int_t[]", "bool": "bool[]"}.get(spec.elem, f"{ns}_real_t[]")
    out = ffi.new(ctype, n)
    if get(w._w, out):
        return None
    dtype = {"int": prog.int, "bool": np.bool_}.get(spec.elem, prog.real)
    return np.array(list(out), dtype=dtype).reshape(spec.shape)
