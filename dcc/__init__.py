"""dcc: a standalone compiler for the Diderot language, emitting C.

`dcc.compile(path)` and the names of dcc.api (Image, Program, World, the
errors) are imported on first use, so the command-line compiler does not
load numpy or cffi.
"""

__version__ = "0.1.0"

_API = {"compile", "Image", "Program", "World", "InputError", "UnknownInputError", "RunError",
        "ProgramError", "ACTIVE", "STABLE", "DEAD"}


def __getattr__(name: str):
    if name in _API:
        from dcc import api
        return getattr(api, name)
    raise AttributeError(f"module 'dcc' has no attribute '{name}'")


def __dir__():
    return sorted([*globals(), *_API])
