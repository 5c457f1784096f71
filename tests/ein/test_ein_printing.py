"""Printers, parser errors and the well-formedness checker."""

from __future__ import annotations

import pytest

from dcc.ein import (
    EinSyntaxError,
    check_ein,
    compose,
    normal_form_violations,
    normalize,
    ops,
    parse_ein,
    parse_term,
    to_latex,
    to_text,
    to_unicode,
)

GRAD_PROBE = compose(ops.probe(3, (3,)), [compose(ops.grad(3), [ops.conv(3, ())]), None])


def test_text_form() -> None:
    assert to_text(ops.inner((3, 3), (3,))) == "lam(T0[3,3], T1[3]) <sum[i1=0..2](T0[i0,i1] * T1[i1])>_[3]"
    assert to_text(GRAD_PROBE) == "lam(V0(3)[], H1, T2![3]) <probe(D[i0](conv(V0, H1, [])), T2)>_[3]"
    assert to_text(normalize(GRAD_PROBE)) == "lam(V0(3)[], H1, T2![3]) <probe(conv(V0, H1, [i0]), T2)>_[3]"


def test_unicode_form_like_ein_pp() -> None:
    assert to_unicode(ops.inner((3,), (3,), 3)) == "λ(F0[3],F1[3])⟨Σ(i0=0..2)⟨F0_{i0} * F1_{i0}⟩⟩_{}"
    assert to_unicode(normalize(GRAD_PROBE)) == "λ(V0[],H1,T2[3])⟨Probe(V0⊛∂_{i0}H1, T2)⟩_{3}"
    assert to_unicode(ops.grad(3)) == "λ(F0[])⟨∂/∂x_{i0}(F0)⟩_{3}"
    assert to_unicode(ops.identity(3)) == "λ()⟨δ_{i0,i1}⟩_{3,3}"
    assert "ε_{i0,i1,i2}" in to_unicode(ops.cross(3))


def test_latex_form() -> None:
    tex = to_latex(compose(ops.normalize((3,)), [ops.param((3,))]))
    assert "\\frac{" in tex and "\\sum_{i_{1}=0}^{2}" in tex and "\\sqrt{" in tex
    assert "\\delta_{i_{0} i_{1}}" in to_latex(ops.identity(3))
    assert "\\circledast \\partial_{i_{0}}" in to_latex(normalize(GRAD_PROBE))
    assert "\\frac{\\partial}{\\partial x_{i_{0}}}" in to_latex(ops.grad(3))


@pytest.mark.parametrize(
    "text,tree",
    [
        ("-2", "Const(value=Fraction(-2, 1))"),
        ("-(2)", "Neg(e=Const(value=Fraction(2, 1)))"),
        ("3/4", "Const(value=Fraction(3, 4))"),
        ("3 / 4", "Div("),
        ("0.5", "Const(value=Fraction(1, 2))"),
        ("T0 - T1 - T2", "Sub(a=Sub("),
        ("T0 + T1 + T2", "Add(terms=(Tensor(p=0, alpha=()), Tensor(p=1, alpha=()), Tensor(p=2"),
        ("T0^-2", "PowInt(e=Tensor(p=0, alpha=()), n=-2)"),
    ],
)
def test_parse_details(text: str, tree: str) -> None:
    assert repr(parse_term(text)).startswith(tree)


@pytest.mark.parametrize(
    "bad", ["T0 +", "foo(T0)", "sum[x=0..2](T0)", "T0[i0", "lam(T1[3]) <T0>_[]", "conv(T0, H1)", "T0 T1"]
)
def test_parse_errors(bad: str) -> None:
    with pytest.raises(EinSyntaxError):
        parse_ein(bad) if bad.startswith("lam") else parse_term(bad)


def test_check_ein_reports_problems() -> None:
    bad = parse_ein("lam(T0[3], V1(3)[], H2) <T0[i0] + T0[i1] + T0[3] + T3 + sum[i0=0..3](T0[i0])"
                    " + probe(conv(V1, H2, [i0]), T0) + conv(V1[i0], H2, [])>_[3]")
    msgs = " | ".join(check_ein(bad))
    for part in ("unbound index variable i1", "overruns parameter 0", "missing parameter 3",
                 "bound twice", "1 indices for parameter 1"):
        assert part in msgs, msgs
    assert check_ein(GRAD_PROBE) == [] and check_ein(normalize(GRAD_PROBE)) == []
    wrong_dim = parse_ein("lam(V0(2)[], H1, T2![3]) <probe(conv(V0, H1, []), T2)>_[]")
    assert "dimension" in " ".join(check_ein(wrong_dim))


def test_normal_form_violations_detects_unnormalised_terms() -> None:
    assert normal_form_violations(GRAD_PROBE) == ["Probe of Apply", "Apply of Conv"]
    assert "Sub" in normal_form_violations(parse_term("T0 - T1"))
    assert normal_form_violations(parse_term("sum[i0=0..2](T1 * T0[i0])")) == ["Sum not pushed into a product"]
    assert normal_form_violations(normalize(GRAD_PROBE)) == []
