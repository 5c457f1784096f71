"""EIN: the tensor-index term language at the centre of dcc (reference section 1.6).

Terms (`terms`), operator templates (`ops`, table `TEMPLATES`), beta reduction
(`substitute`, `compose`), normalisation to the probe-only normal form
(`normalize`), the well-formedness checker (`check_ein`), printers (`to_text`,
`to_unicode`, `to_latex`), the parser of the ASCII form (`parse_ein`,
`parse_term`) and the numpy evaluator used as the test oracle (`evaluate`,
`ImageValue`, in numpy_eval: imported on first use, so compiling a program does
not import numpy).
"""

from . import ops
from .check import check_ein
from .normalize import (
    normal_form_violations,
    normalize,
    normalize_term,
    normalize_with_stats,
)
from .ops import TEMPLATES
from .parser import EinSyntaxError, parse_ein, parse_term
from .printer import to_latex, to_text, to_unicode
from .substitute import compose, substitute
from .terms import (
    ONE,
    OP1_FUNCS,
    ZERO,
    Add,
    Apply,
    C,
    Clamp,
    Const,
    Conv,
    Coord,
    Delta,
    Div,
    Ein,
    Eps2,
    Epsilon,
    Field,
    FldParam,
    ImgParam,
    Index,
    KrnParam,
    Lift,
    Neg,
    Op1,
    Param,
    PowInt,
    Probe,
    Prod,
    Sub,
    Sum,
    TenParam,
    Tensor,
    Term,
    V,
)

__all__ = [
    "ONE",
    "OP1_FUNCS",
    "TEMPLATES",
    "ZERO",
    "Add",
    "Apply",
    "C",
    "Clamp",
    "Const",
    "Conv",
    "Coord",
    "Delta",
    "Div",
    "Ein",
    "EinSyntaxError",
    "Eps2",
    "Epsilon",
    "Field",
    "FldParam",
    "ImageValue",
    "ImgParam",
    "Index",
    "KrnParam",
    "Lift",
    "Neg",
    "Op1",
    "Param",
    "PowInt",
    "Probe",
    "Prod",
    "Sub",
    "Sum",
    "TenParam",
    "Tensor",
    "Term",
    "V",
    "check_ein",
    "compose",
    "evaluate",
    "normal_form_violations",
    "normalize",
    "normalize_term",
    "normalize_with_stats",
    "ops",
    "parse_ein",
    "parse_term",
    "substitute",
    "to_latex",
    "to_text",
    "to_unicode",
]


def __getattr__(name: str):
    if name in ("evaluate", "ImageValue"):
        from . import numpy_eval
        return getattr(numpy_eval, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
