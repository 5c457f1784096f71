"""The Python API: a compiled Diderot program as a module, its worlds driven from Python.

    import dcc
    prog = dcc.compile("fig2.diderot")          # cached; a cffi extension module
    w = prog.world(workers=2)
    w.inputs.vol = dcc.Image.load("mobius.nrrd")
    w.inputs.camEye = (6, 3, 2)
    w.run()
    rgba = w.outputs["rgba"]

See dcc.api.world (Program, World), dcc.api.image (Image) and docs/design.md.
"""

from dcc.api.build import ProgramError, compile
from dcc.api.image import Image
from dcc.api.world import (
    ACTIVE,
    DEAD,
    STABLE,
    InputError,
    Program,
    RunError,
    UnknownInputError,
    World,
)

__all__ = ["ACTIVE", "DEAD", "STABLE", "Image", "InputError", "Program", "ProgramError", "RunError",
           "UnknownInputError", "World", "compile"]
