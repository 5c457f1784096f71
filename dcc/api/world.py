"""Programs and worlds of the Python API (the C API of dcc.codegen_c.library).

    prog = dcc.compile("fig2.diderot")
    w = prog.world(workers=2)
    w.inputs.vol = dcc.Image.load("mobius.nrrd")
    w.inputs.camEye = (6, 3, 2)
    w.run()                      # or w.run(limit=100), w.step()
    w.outputs["rgba"]            # numpy array, as the executable's NRRD file reads in C order

A world creates its strands at the first run after a change of its inputs
(so changing an input starts it over), and after a run that failed.  Each
program gets its own Program and Inputs classes, whose docstrings and
properties are the program's inputs, so help() and tab completion show them.
"""

from __future__ import annotations

import math
import sys
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Self

import numpy as np

from dcc.api.display import OutputArray

ACTIVE, STABLE, DEAD = 0, 1, 2


class InputError(ValueError):
    """An input was given a value of the wrong type or shape, or is missing."""


class UnknownInputError(InputError, AttributeError):
    """The program has no input of that name."""


class RunError(RuntimeError):
    """The program failed while it ran (the runtime's message)."""


@dataclass(frozen=True)
class InputSpec:
    name: str
    type: str                 # the Diderot type, e.g. "vec3", "image(3)[]"
    shape: tuple              # numpy shape of a value (None: a sequence's length)
    description: str
    has_default: bool
    default: Any
    kind: str                 # int bool string real tensor image dynseq seq
    elem: str = "real"        # component kind: real int bool string


def _kind(ty: Any) -> tuple[str, str]:
    if isinstance(ty, str):
        return ty, ty
    if ty["kind"] == "tensor":
        return ("real" if not ty["shape"] else "tensor"), "real"
    if ty["kind"] in ("seq", "dynseq"):
        return ty["kind"], _kind(ty["elem-ty"])[1]
    return ty["kind"], "real"


def _spec(d: dict) -> InputSpec:
    kind, elem = _kind(d["type"])
    return InputSpec(d["name"], d["type-text"], tuple(d["shape"]), d["description"], d["has-default"],
                     d["default"], kind, elem)


def _describe(spec: InputSpec) -> str:
    dflt = f" = {spec.default!r}" if spec.default is not None else (" (has a default)" if spec.has_default else "")
    return f"{spec.type} {spec.name}{dflt}: {spec.description}"


class Program:
    """A compiled Diderot program; `world()` makes an independent instance."""

    def __init__(self, module, description: dict):
        self.ffi, self.lib = module.ffi, module.lib
        self.description = description
        self.name: str = description["program"]
        self.namespace: str = description["namespace"]
        self.double = description["float-size"] == 64
        self.long_int = description["int-size"] == 64
        self.collection = description["strands"] == "collection"
        self.inputs = {d["name"]: _spec(d) for d in description["inputs"]}
        self.outputs = {d["name"]: d for d in description["outputs"]}
        self.state_vars = {d["name"]: d for d in description["state"]}
        self.real = np.float64 if self.double else np.float32
        self.int = np.int64 if self.long_int else np.int32
        self._inputs_class = _inputs_class(self)

    def fn(self, what: str):
        return getattr(self.lib, f"{self.namespace}_{what}")

    def world(self, workers: int | None = None, verbose: bool = False, echo: bool = True, **inputs) -> World:
        """A new world (`workers` threads, default one per core), with the given inputs set.

        The program's print output goes to sys.stdout after each call (so a
        notebook shows it), or with echo=False is collected in `w.printed`."""
        w = World(self, workers, verbose, echo)
        for k, v in inputs.items():
            setattr(w.inputs, k, v)
        return w

    def __repr__(self) -> str:
        return f"<dcc.Program {self.name} ({len(self.inputs)} inputs, outputs {', '.join(self.outputs)})>"


def make_program(module, description: dict) -> Program:
    """A Program of a class of its own, whose docstring lists the inputs and outputs (help(prog))."""
    ins = "\n".join(f"    {_describe(_spec(d))}" for d in description["inputs"])
    outs = "\n".join(f"    {d['type-text']} {d['name']}" for d in description["outputs"])
    doc = (f"Diderot program {description['program']} ({description['source-file']}), "
           f"{'a collection' if description['strands'] == 'collection' else 'a grid'} of strands.\n\n"
           f"prog.world(workers=None, verbose=False, echo=True, **inputs) makes a world.\n\n"
           f"Inputs (w.inputs.NAME = value):\n{ins}\n\nOutputs (w.outputs[NAME]):\n{outs}\n")
    cls = type(f"Program_{description['namespace']}", (Program,), {"__doc__": doc})
    return cls(module, description)


def _inputs_class(prog: Program) -> type:
    def prop(spec: InputSpec) -> property:
        return property(lambda self: self._world._get_input(spec.name),
                        lambda self, v: self._world._set_input(spec.name, v), doc=_describe(spec))
    attrs = {name: prop(spec) for name, spec in prog.inputs.items()}
    attrs["__doc__"] = f"Inputs of {prog.name}:\n" + "\n".join(f"  {_describe(s)}" for s in prog.inputs.values())
    return type(f"Inputs_{prog.namespace}", (Inputs,), attrs)


class Inputs:
    """w.inputs.NAME = value (or w.inputs["NAME"]); reading gives the current value."""

    __slots__ = ("_world",)

    def __init__(self, world: World):
        object.__setattr__(self, "_world", world)

    def __setattr__(self, name: str, value) -> None:
        if name not in self._world.program.inputs:
            self._world._unknown(name)
        object.__setattr__(self, name, value)

    def __getattr__(self, name: str):
        self._world._unknown(name)

    def __getitem__(self, name: str):
        return getattr(self, name)

    def __setitem__(self, name: str, value) -> None:
        setattr(self, name, value)

    def __dir__(self):
        return list(self._world.program.inputs)


class Outputs:
    """w.outputs["NAME"] / w.outputs.NAME: an output as a numpy array; write(NAME, path): its NRRD file."""

    def __init__(self, world: World):
        self._world = world

    def __getitem__(self, name: str) -> np.ndarray:
        return self._world._output(name)

    def __getattr__(self, name: str) -> np.ndarray:
        if name.startswith("_"):
            raise AttributeError(name)
        return self._world._output(name)

    def __iter__(self):
        return iter(self._world.program.outputs)

    def keys(self):
        return list(self._world.program.outputs)

    def __dir__(self):
        return [*self._world.program.outputs, "write", "keys"]

    def write(self, name: str, path: str | Path) -> None:
        self._world._write_output(name, path)


class World:
    """One instance of a program: inputs, strands, runs, outputs."""

    def __init__(self, program: Program, workers: int | None, verbose: bool, echo: bool = True):
        self.program = program
        self.echo, self.printed = echo, ""
        ffi, fn = program.ffi, program.fn
        raw = fn("new_world")()
        if raw == ffi.NULL:
            raise MemoryError("cannot make a world")
        self._w = ffi.gc(raw, fn("shutdown"))
        self._lock = threading.RLock()
        self._set = {n for n, s in program.inputs.items() if s.has_default}
        self._files: dict[str, Any] = {n: s.default for n, s in program.inputs.items()
                                       if s.kind in ("image", "dynseq") and s.default is not None}
        self._dirty, self._failed = True, False
        if workers is not None and (not isinstance(workers, int) or workers < 0):
            raise ValueError(f"workers must be a non-negative int, got {workers!r}")
        fn("set_num_workers")(self._w, workers or 0)
        fn("set_verbose")(self._w, bool(verbose))
        self._check(fn("init_world")(self._w), RunError)
        self._check(fn("capture_print")(self._w), RunError)
        self.inputs = program._inputs_class(self)
        self.outputs = Outputs(self)

    # ---- plumbing

    def _error(self) -> str:
        return self.program.ffi.string(self.program.fn("get_errors")(self._w)).decode("utf-8", "replace")

    def _check(self, failed: bool, exc: type = RunError) -> None:
        if failed:
            raise exc(self._error())

    def _flush_print(self) -> None:
        fn = self.program.fn
        text = self.program.ffi.string(fn("get_print")(self._w))
        if text:
            fn("clear_print")(self._w)
            if not self.echo:
                self.printed += text.decode("utf-8", "replace")
                return
            sys.stdout.write(text.decode("utf-8", "replace"))
            sys.stdout.flush()

    def _unknown(self, name: str):
        known = ", ".join(self.program.inputs) or "none"
        raise UnknownInputError(f"{self.program.name} has no input '{name}' (its inputs: {known})")

    # ---- inputs

    def _set_input(self, name: str, value) -> None:
        from dcc.api.convert import set_input
        spec = self.program.inputs[name]
        with self._lock:
            set_input(self, spec, value)
            self._set.add(name)
            self._dirty = True

    def _get_input(self, name: str):
        spec = self.program.inputs[name]
        if spec.kind in ("image", "dynseq"):
            return self._files.get(name)
        if name not in self._set:
            return None
        from dcc.api.convert import get_input
        with self._lock:
            return get_input(self, spec)

    # ---- running

    def _create(self) -> None:
        missing = [n for n in self.program.inputs if n not in self._set]
        if missing:
            names = ", ".join(f"'{n}' ({self.program.inputs[n].type})" for n in missing)
            raise InputError(f"{self.program.name}: input{'s' if len(missing) > 1 else ''} {names} "
                             f"not set (no default)")
        failed = self.program.fn("create_strands")(self._w)
        self._flush_print()
        self._check(failed, RunError)
        self._dirty, self._failed = False, False

    def create(self) -> None:
        """Create the strands now (global initialization, initial strands); run() does it when needed."""
        with self._lock:
            self._create()

    reset = create

    def run(self, limit: int | None = None) -> int:
        """Run until no strand is active, or for at most `limit` more supersteps; returns the steps taken.

        Raises RunError with the runtime's message when a strand fails; the
        next run then starts over."""
        if limit is not None and (not isinstance(limit, int) or limit < 0):
            raise ValueError(f"limit must be a non-negative int, got {limit!r}")
        with self._lock:
            if self._dirty or self._failed:
                self._create()
            steps = self.program.fn("run")(self._w, limit or 0)
            self._flush_print()
            if self.program.fn("any_errors")(self._w):
                self._failed = True
                raise RunError(self._error())
            return int(steps)

    def step(self) -> int:
        """One superstep (without supersteps: one update of every active strand)."""
        return self.run(1)

    @property
    def done(self) -> bool:
        return not self._dirty and not self._failed and self.num_active == 0

    @property
    def num_strands(self) -> int:
        return int(self.program.fn("num_strands")(self._w))

    @property
    def num_active(self) -> int:
        return int(self.program.fn("num_active_strands")(self._w))

    @property
    def num_stable(self) -> int:
        return int(self.program.fn("num_stable_strands")(self._w))

    @property
    def steps(self) -> int:
        return int(self.program.fn("num_steps")(self._w))

    @property
    def workers(self) -> int:
        return int(self.program.fn("get_num_workers")(self._w))

    # ---- outputs and state

    def _dtype(self, d: dict):
        kind = _kind(d["type"])[1]
        return {"real": self.program.real, "int": self.program.int, "bool": np.uint8}[kind]

    def _output(self, name: str, mode: str = "output"):
        """An output (mode "snapshot": of every alive strand, as a snapshot holds them).
        A dynamic-sequence output is a list with one array (elements, *element shape) per
        strand, in strand order (a grid's in C order)."""
        prog = self.program
        if name not in prog.outputs:
            raise KeyError(f"{prog.name} has no output '{name}' (its outputs: {', '.join(prog.outputs)})")
        ffi = prog.ffi
        d = prog.outputs[name]
        with self._lock:
            if self._dirty:
                raise RunError(f"{prog.name}: no outputs yet: run the world first")
            sizes = ffi.new("uint32_t[8]")
            na = prog.fn(f"{mode}_shape_{name}")(self._w, sizes)
            self._check(na < 0, RunError)
            shape = tuple(int(sizes[a]) for a in range(na))[::-1]
            get = prog.fn(f"{mode}_get_{name}")
            if isinstance(d["type"], dict) and d["type"]["kind"] == "dynseq":
                total = int(prog.fn(f"{mode}_count_{name}")(self._w))
                self._check(total < 0, RunError)
                lens = np.empty(shape, prog.int)
                eshape = tuple(d["shape"][1:])
                data = np.empty((total, *eshape), self._dtype(d))
                self._check(get(self._w, ffi.cast(ffi.typeof(get).args[1], ffi.from_buffer(lens)),
                                ffi.cast(ffi.typeof(get).args[2], ffi.from_buffer(data))), RunError)
                return [data[o:o + n].copy() for o, n in lens.reshape(-1, 2)]
            arr = np.empty(shape, self._dtype(d))
            self._check(get(self._w, ffi.cast(ffi.typeof(get).args[1], ffi.from_buffer(arr))), RunError)
        grid = 0 if prog.collection else len(prog.description["grid"])
        return OutputArray.wrap(arr, name, "collection" if prog.collection else "grid", len(d["shape"]), grid)

    def snapshot(self) -> dict:
        """Every output as a snapshot holds it, between runs: the strands of a grid,
        every alive (active or stable) strand of a collection; dynamic sequences as lists
        of arrays.  Needs dcc.compile(..., snapshot=True), as the C API's NS_snapshot_<x>."""
        prog = self.program
        if getattr(prog.lib, f"{prog.namespace}_snapshot_shape_{next(iter(prog.outputs))}", None) is None:
            raise RunError(f"{prog.name}: compiled without snapshots: use dcc.compile(..., snapshot=True)")
        return {name: self._output(name, "snapshot") for name in prog.outputs}

    def _write_output(self, name: str, path) -> None:
        prog = self.program
        if name not in prog.outputs:
            raise KeyError(f"{prog.name} has no output '{name}'")
        with self._lock:
            self._check(prog.fn(f"output_write_{name}")(self._w, str(path).encode()), RunError)

    def status(self) -> np.ndarray:
        """Status of every strand in the array (strand order): dcc.ACTIVE, dcc.STABLE or dcc.DEAD."""
        with self._lock:
            n = int(self.program.fn("state_count")(self._w))
            arr = np.empty(n, np.uint8)
            self.program.fn("state_status")(self._w, self.program.ffi.from_buffer("uint8_t[]", arr))
            return arr

    def state(self) -> dict[str, np.ndarray]:
        """Every strand's state variables, in strand order: name -> array (strands, *shape)."""
        prog, ffi = self.program, self.program.ffi
        out = {}
        with self._lock:
            n = int(prog.fn("state_count")(self._w))
            for name, d in prog.state_vars.items():
                f = getattr(prog.lib, f"{prog.namespace}_state_get_{name}", None)
                if f is None:
                    continue
                arr = np.empty((n, *d["shape"]), self._dtype(d))
                f(self._w, ffi.cast(ffi.typeof(f).args[1], ffi.from_buffer(arr)))
                out[name] = arr
        return out

    def close(self) -> None:
        """Free the world now (it is freed anyway when garbage collected)."""
        with self._lock:
            if self._w is not None:
                self.program.ffi.release(self._w)
                self._w = None

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __repr__(self) -> str:
        state = "not created" if self._dirty else ("failed" if self._failed else
                                                     f"{self.num_active} active, {self.num_stable} stable")
        return f"<dcc.World of {self.program.name}: {state}, {self.steps} steps>"


def _count(shape: tuple) -> int:
    return math.prod(s for s in shape if s is not None)
