"""EIN: the tensor-index term language at the centre of dcc (reference section 1.6).

Terms (`terms`), operator templates (`ops`), beta reduction (`substitute`,
`compose`), normalisation to the probe-only normal form (`normalize`), printers
(`to_text`, `to_unicode`, `to_latex`), the parser of the ASCII form
(`parse_ein`, `parse_term`) and the numpy evaluator used as the test oracle
(`evaluate`, `ImageValue`).
"""

from . import ops
from .evaluate import ImageValue, evaluate
from .normalize import normal_form_violations, normalize, normalize_term, normalize_with_stats
from .substitute import compose, substitute
from .terms import (
    C, OP1_FUNCS, ONE, ZERO, Add, Apply, Clamp, Const, Conv, Delta, Div, Ein, Eps2, Epsilon,
    Field, FldParam, ImgParam, Index, KrnParam, Lift, Neg, Op1, Param, PowInt, Probe, Prod, Sub,
    Sum, TenParam, Tensor, Term, V,
)

__all__ = [
    "ops", "evaluate", "ImageValue", "normalize", "normalize_term", "normalize_with_stats",
    "normal_form_violations", "substitute", "compose",
    "V", "C", "Index", "TenParam", "FldParam", "ImgParam", "KrnParam", "Param", "Const",
    "Tensor", "Field", "Delta", "Epsilon", "Eps2", "Lift", "Conv", "Apply", "Probe", "Sum", "Neg",
    "Op1", "PowInt", "Sub", "Div", "Clamp", "Add", "Prod", "Ein", "Term", "ZERO", "ONE",
    "OP1_FUNCS",
]
