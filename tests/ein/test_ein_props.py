"""Property tests: normalisation is idempotent and value preserving; print/parse round-trips."""

from __future__ import annotations

import pickle

import numpy as np
from ein_helpers import SHAPES, raw_terms, tensor_args, tensor_ein
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from dcc.ein import (
    ONE,
    Add,
    Const,
    Div,
    Ein,
    Neg,
    Op1,
    PowInt,
    Prod,
    Sub,
    TenParam,
    Tensor,
    check_ein,
    evaluate,
    normal_form_violations,
    normalize,
)
from dcc.ein.parser import parse_ein, parse_term
from dcc.ein.printer import to_latex, to_text, to_unicode

PROPS = settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _close(a: np.ndarray, b: np.ndarray) -> bool:
    scale = 1.0 + float(np.max(np.abs(a), initial=0.0))
    return bool(np.allclose(a, b, rtol=1e-8, atol=1e-9 * scale))


@PROPS
@given(st.sampled_from(SHAPES).flatmap(lambda s: tensor_ein(s)), st.integers(0, 2**32 - 1))
def test_normalize_tensor_eins(ein: Ein, seed: int) -> None:
    assert check_ein(ein) == []
    norm = normalize(ein)
    assert normalize(norm) == norm
    assert normal_form_violations(norm) == [] and check_ein(norm) == []
    args = tensor_args(ein, seed)
    before = evaluate(ein, args)
    assume(np.all(np.isfinite(before)) and np.max(np.abs(before), initial=0) < 1e6)
    assert _close(before, evaluate(norm, args)), (before, evaluate(norm, args))


# Scalar arithmetic over four scalar parameters; denominators kept >= 1.
_scalars = st.one_of(
    st.builds(Tensor, st.integers(0, 3), st.just(())),
    st.builds(Const, st.fractions(min_value=-3, max_value=3, max_denominator=4)),
)


def _arith(kids):
    many = st.lists(kids, min_size=2, max_size=3).map(tuple)
    safe_den = kids.map(lambda d: Add((ONE, PowInt(d, 2))))
    return st.one_of(
        st.builds(Add, many), st.builds(Prod, many), st.builds(Neg, kids), st.builds(Sub, kids, kids),
        st.builds(Div, kids, safe_den), st.builds(PowInt, kids, st.integers(0, 3)),
        st.builds(Op1, st.sampled_from(["sin", "cos", "atan", "abs"]), kids),
        st.builds(lambda e: Op1("sqrt", PowInt(e, 2)), kids),
    )


@PROPS
@given(st.recursive(_scalars, _arith, max_leaves=10), st.integers(0, 2**32 - 1))
def test_normalize_scalar_arithmetic(body, seed: int) -> None:
    ein = Ein((TenParam(()),) * 4, (), body)
    norm = normalize(ein)
    assert normalize(norm) == norm
    args = list(np.random.default_rng(seed).uniform(-2, 2, size=4))
    before = evaluate(ein, args)
    assume(np.isfinite(before) and abs(before) < 1e6)
    assert _close(before, evaluate(norm, args))


@settings(max_examples=300, deadline=None)
@given(raw_terms)
def test_print_parse_round_trip_terms(t) -> None:
    assert parse_term(to_text(t)) == t
    assert to_unicode(t) and to_latex(t)
    assert pickle.loads(pickle.dumps(t)) == t


@PROPS
@given(st.sampled_from(SHAPES).flatmap(lambda s: tensor_ein(s)))
def test_print_parse_round_trip_eins(ein: Ein) -> None:
    for e in (ein, normalize(ein)):
        assert parse_ein(to_text(e)) == e
