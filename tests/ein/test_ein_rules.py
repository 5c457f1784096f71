"""Rewrite rules as a table: normalize(parse(src)) == parse(dst), dst itself normal."""

from __future__ import annotations

import pytest

from dcc.ein import compose, normalize, normalize_term, normalize_with_stats, ops
from dcc.ein.parser import parse_ein, parse_term
from dcc.ein.printer import to_text

RULES = [
    # Add, Sub, Neg
    ("T0 - 0", "T0"),
    ("0 - T0", "-T0"),
    ("--T0", "T0"),
    ("-(2)", "-2"),
    ("T0 - T0", "0"),
    ("(T0 + T1) + T2", "T0 + T1 + T2"),
    ("2 * T0 + 3 * T0 - T1", "5 * T0 + -T1"),
    ("T0 + 1 + T1 + 2", "T0 + T1 + 3"),
    ("-(T0 + T1)", "-T0 + -T1"),
    ("-(2 * T0)", "-2 * T0"),
    # Prod
    ("T0 * 1 * T1", "T0 * T1"),
    ("T0 * 0 * T1", "0"),
    ("T1 * (2 * T0) * 3", "6 * T0 * T1"),
    ("T0 * -T1", "-(T0 * T1)"),
    ("-1 * T0", "-T0"),
    ("T0 * T0 * T0", "T0^3"),
    ("T0^2 * T0", "T0^3"),
    ("sqrt(T0) * sqrt(T0)", "T0"),
    ("T0 * (T1 / T2)", "(T0 * T1) / T2"),
    # Div
    ("0 / T0", "0"),
    ("T0 / 1", "T0"),
    ("T0 / 2", "1/2 * T0"),
    ("(T0 / T1) / T2", "T0 / (T1 * T2)"),
    ("T0 / (T1 / T2)", "(T0 * T2) / T1"),
    ("(T0 / T1) / (T2 / T3)", "(T0 * T3) / (T1 * T2)"),
    ("-T0 / T1", "-(T0 / T1)"),
    ("T0 / (3 * T1)", "(1/3 * T0) / T1"),
    ("(T0 * T1) / (T1 * T2)", "T0 / T2"),
    ("T0 / T0", "1"),
    # PowInt, Op1, Clamp
    ("T0^0", "1"),
    ("T0^1", "T0"),
    ("(2/3)^2", "4/9"),
    ("T0^-2", "1 / T0^2"),
    ("(T0^2)^3", "T0^6"),
    ("(-T0)^3", "-T0^3"),
    ("(2 * T0)^2", "4 * T0^2"),
    ("sqrt(T0)^4", "T0^2"),
    ("sqrt(9/4)", "3/2"),
    ("cos(0) + sin(0)", "1"),
    ("abs(-T0)", "abs(T0)"),
    ("sgn(-3)", "-1"),
    ("clamp(0, 1, 3/2)", "1"),
    # δ and ε
    ("delta(0,0)", "1"),
    ("delta(0,1)", "0"),
    ("delta(i1,i1)", "1"),
    ("delta(i1,i0)", "delta(i0,i1)"),
    ("delta(2,i0)", "delta(2,i0)"),
    ("eps(i0,i0,i1)", "0"),
    ("eps(0,1,2) + eps(1,0,2)", "0"),
    ("eps(i1,i0,i2)", "-eps(i0,i1,i2)"),
    ("eps2(1,0)", "-1"),
    # Σ pushed inward, δ reduced
    ("sum[i1=0..2](T1 * T0[i1])", "T1 * sum[i1=0..2](T0[i1])"),
    ("sum[i1=0..2](T1)", "3 * T1"),
    ("sum[i1=0..2](T0[i1] + T1[i1])", "sum[i1=0..2](T0[i1]) + sum[i1=0..2](T1[i1])"),
    ("sum[i1=0..2](-T0[i1])", "-sum[i1=0..2](T0[i1])"),
    ("sum[i1=0..2](T0[i1] / T1)", "sum[i1=0..2](T0[i1]) / T1"),
    ("sum[i1=0..2, i2=0..2](T0[i1] * T1[i2])", "sum[i2=0..2](T1[i2]) * sum[i1=0..2](T0[i1])"),
    ("sum[i1=0..2](delta(i0,i1) * T0[i1])", "T0[i0]"),
    ("sum[i1=0..2](delta(i1,2) * T0[i1,i1])", "T0[2,2]"),
    ("sum[i1=0..1](delta(i1,2) * T0[i1])", "0"),
    ("sum[i1=0..2](delta(i1,i0))", "1"),
    ("sum[i1=0..2](delta(i1,i1))", "3"),
    # ε·ε = δδ - δδ
    ("sum[i2=0..2](eps(i2,i0,i1) * eps(i2,i3,i4))",
     "delta(i0,i3) * delta(i1,i4) + -(delta(i0,i4) * delta(i1,i3))"),
    ("sum[i5=0..2](eps(i0,i1,i5) * eps(i5,i3,i4))",
     "delta(i0,i3) * delta(i1,i4) + -(delta(i0,i4) * delta(i1,i3))"),
    ("sum[i1=0..2](sum[i2=0..2](eps(i1,i2,i0) * eps(i1,i2,i3)))", "2 * delta(i0,i3)"),
    ("sum[i1=0..1](eps2(i1,i0) * eps2(i1,i2))", "delta(i0,i2)"),
    ("sum[i1=0..1](eps2(i0,i1) * eps2(i1,i2))", "-delta(i0,i2)"),
    # ε·T is not 0 for a general T (the reference's quirk is not applied) ...
    ("sum[i1=0..2](sum[i2=0..2](eps(i0,i1,i2) * T0[i1,i2]))",
     "sum[i1=0..2](sum[i2=0..2](eps(i0,i1,i2) * T0[i1,i2]))"),
    # ... but it is for a second derivative of one convolution (symmetric).
    ("sum[i1=0..2](sum[i2=0..2](eps(i0,i1,i2) * conv(V0[i3], H1, [i1,i2])))", "0"),
    ("sum[i1=0..2](sum[i2=0..2](eps(i0,i1,i2) * probe(conv(V0, H1, [i2,i1]), T2)))", "0"),
    ("sum[i1=0..2](sum[i2=0..2](eps(i0,i1,i2) * conv(V0[i2], H1, [i1,i1])))",
     "sum[i1=0..2](sum[i2=0..2](eps(i0,i1,i2) * conv(V0[i2], H1, [i1,i1])))"),
    # derivatives
    ("D[](F0)", "F0"),
    ("D[i0](T0)", "0"),
    ("D[i0](lift(T0 * T1))", "0"),
    ("D[i0](delta(i0,i1) + 2)", "0"),
    ("D[i1](conv(V0[i0], H1, [i2]))", "conv(V0[i0], H1, [i2,i1])"),
    ("D[i1](D[i0](F0))", "D[i0,i1](F0)"),
    ("D[i0,i1](conv(V0, H1, []))", "conv(V0, H1, [i0,i1])"),
    ("D[i0](F0 + -F1)", "D[i0](F0) + -D[i0](F1)"),
    ("D[i0](F0 - F1)", "D[i0](F0) + -D[i0](F1)"),
    ("D[i0](T1 * F0)", "T1 * D[i0](F0)"),
    ("D[i0](F0 * F1)", "F1 * D[i0](F0) + F0 * D[i0](F1)"),
    ("D[i0](F0 / T1)", "D[i0](F0) / T1"),
    ("D[i0](2 / F0)", "-((2 * D[i0](F0)) / F0^2)"),
    ("D[i0](F0 / F1)", "D[i0](F0) / F1 + -((F0 * D[i0](F1)) / F1^2)"),
    ("D[i0](sqrt(F0))", "(1/2 * D[i0](F0)) / sqrt(F0)"),
    ("D[i0](exp(F0))", "D[i0](F0) * exp(F0)"),
    ("D[i0](cos(F0))", "-(sin(F0) * D[i0](F0))"),
    ("D[i0](sin(F0))", "cos(F0) * D[i0](F0)"),
    ("D[i0](tan(F0))", "D[i0](F0) / cos(F0)^2"),
    ("D[i0](atan(F0))", "D[i0](F0) / (F0^2 + 1)"),
    ("D[i0](asin(F0))", "D[i0](F0) / sqrt(-F0^2 + 1)"),
    ("D[i0](acos(F0))", "-(D[i0](F0) / sqrt(-F0^2 + 1))"),
    ("D[i0](abs(F0))", "D[i0](F0) * sgn(F0)"),
    ("D[i0](sgn(F0))", "0"),
    ("D[i0](F0^3)", "3 * F0^2 * D[i0](F0)"),
    ("D[i0](sum[i1=0..2](F0[i1] * T1[i1]))", "sum[i1=0..2](T1[i1] * D[i0](F0[i1]))"),
    ("D[i0](clamp(T1, T2, F0))",
     "1/2 * (sgn(F0 + -T1) + sgn(T2 + -F0)) * D[i0](F0)"),
    # probes
    ("probe(2, T0)", "2"),
    ("probe(lift(T0[i0]), T1)", "T0[i0]"),
    ("probe(delta(i0,i1), T1)", "delta(i0,i1)"),
    ("probe(conv(V0, H1, []) + lift(T2), T3)", "probe(conv(V0, H1, []), T3) + T2"),
    ("probe(sqrt(conv(V0, H1, [])), T2)", "sqrt(probe(conv(V0, H1, []), T2))"),
    ("probe(sum[i1=0..2](conv(V0[i1], H1, []) * lift(T2[i1])), T3)",
     "sum[i1=0..2](T2[i1] * probe(conv(V0[i1], H1, []), T3))"),
    ("probe(D[i0](conv(V0, H1, []) * conv(V2, H3, [])), T4)",
     ("probe(conv(V0, H1, [i0]), T4) * probe(conv(V2, H3, []), T4)"
      " + probe(conv(V0, H1, []), T4) * probe(conv(V2, H3, [i0]), T4)")),
    ("probe(D[i0](F0), T1)", "probe(D[i0](F0), T1)"),
    # binders are renamed rather than capture an index moved under them
    ("D[i1](sum[i1=0..2](F0[i1]))", "sum[i2=0..2](D[i1](F0[i2]))"),
    ("sum[i1=0..2](delta(i1,i2) * sum[i2=0..2](T0[i1,i2]))", "sum[i3=0..2](T0[i2,i3])"),
]


@pytest.mark.parametrize("src,dst", RULES)
def test_rule(src: str, dst: str) -> None:
    want = parse_term(dst)
    got = normalize_term(parse_term(src))
    assert got == want, f"{src}  ->  {to_text(got)}  (expected {dst})"
    assert normalize_term(want) == want, f"expected form {dst} is not normal"


def test_ein_level_text_and_stats() -> None:
    src = parse_ein("lam(T0[3], T1[3]) <sum[i1=0..2](delta(i0,i1) * T0[i1]) + T1[i0] - 0>_[3]")
    out, stats = normalize_with_stats(src)
    assert out == parse_ein("lam(T0[3], T1[3]) <T0[i0] + T1[i0]>_[3]")
    assert stats["delta_reduce"] == 1 and stats["rounds"] >= 1
    assert normalize(out) is out


def test_curl_of_gradient_and_divergence_of_curl_vanish() -> None:
    f = ops.conv(3, ())
    curl_grad = compose(ops.curl(3), [compose(ops.grad(3), [f])])
    assert normalize(curl_grad).body == parse_term("0")
    v = ops.conv(3, (3,))
    div_curl = compose(ops.divergence(3, (3,)), [compose(ops.curl(3), [v])])
    assert normalize(div_curl).body == parse_term("0")
    curl2_grad = compose(ops.curl(2), [compose(ops.grad(2), [ops.conv(2, ())])])
    assert normalize(curl2_grad).body == parse_term("0")


def test_cross_dot_cross_contracts_epsilons() -> None:
    v = ops.param((3,))
    cross = ops.cross(3)
    e = compose(ops.inner((3,), (3,)), [compose(cross, [v, v]), compose(cross, [v, v])])
    out = normalize(e)
    assert "eps" not in to_text(out)


def test_normalize_returns_same_object_when_normal() -> None:
    e = parse_ein("lam(T0[3]) <T0[i0]>_[3]")
    assert normalize(e) is e
