"""The oracle kernels against the exact facts listed in reference section 3."""

from fractions import Fraction as Q

import numpy as np
import pytest

from tests.oracles.kernels_np import KERNELS, get_kernel

SAMPLES = [Q(0), Q(1, 7), Q(3, 10), Q(1, 2), Q(9, 10)]
# degree of polynomials reproduced exactly by sum_i i^p h(x - i)
REPRODUCES = {"tent": 1, "ctmr": 2, "bspln3": 1, "bspln5": 1, "c4hexic": 3, "c1tent": 1, "c2tent": 1, "c2ctmr": 2}
TRUE_CONTINUITY = {"tent": 0, "ctmr": 1, "bspln3": 2, "bspln5": 4, "c4hexic": 4, "c1tent": 0, "c2tent": 0, "c2ctmr": 1}


def _moment(name: str, x: Q, power: int) -> Q:
    """sum over integer shifts i of i^power h(x - i), exactly."""
    k = KERNELS[name]
    return sum((k.exact(x - i) * Q(i) ** power for i in range(-k.support - 1, k.support + 2)), Q(0))


@pytest.mark.parametrize("name", sorted(KERNELS))
def test_partition_of_unity_and_polynomial_reproduction(name: str) -> None:
    for x in SAMPLES:
        for power in range(REPRODUCES[name] + 1):
            assert _moment(name, x, power) == x**power


@pytest.mark.parametrize("name", ["bspln3", "bspln5"])
def test_bsplines_do_not_reproduce_quadratics(name: str) -> None:
    assert _moment(name, Q(3, 10), 2) != Q(9, 100)


def test_values_at_zero() -> None:
    expected = {"tent": Q(1), "ctmr": Q(1), "bspln3": Q(2, 3), "bspln5": Q(11, 20), "c4hexic": Q(69, 80)}
    for name, value in expected.items():
        assert KERNELS[name].exact(Q(0)) == value


@pytest.mark.parametrize("name", ["tent", "ctmr"])
def test_interpolating_kernels_vanish_at_other_integers(name: str) -> None:
    k = KERNELS[name]
    assert all(k.exact(Q(i)) == 0 for i in range(-k.support, k.support + 1) if i != 0)


def _jump(name: str, knot: int, deriv: int) -> Q:
    """Jump of the deriv-th derivative across an integer knot (pieces evaluated exactly)."""
    k = KERNELS[name]
    s = k.support
    if knot in (-s, s):
        inner = k.pieces[0] if knot == -s else k.pieces[-1]
        return _eval_poly(inner, Q(knot), deriv)
    left, right = k.pieces[knot + s - 1], k.pieces[knot + s]
    return _eval_poly(right, Q(knot), deriv) - _eval_poly(left, Q(knot), deriv)


def _eval_poly(poly: tuple[Q, ...], x: Q, deriv: int) -> Q:
    from tests.oracles.kernels_np import poly_derivative

    for _ in range(deriv):
        poly = poly_derivative(poly)
    return sum((c * x**j for j, c in enumerate(poly)), Q(0))


@pytest.mark.parametrize("name", sorted(KERNELS))
def test_true_continuity(name: str) -> None:
    k = KERNELS[name]
    knots = range(-k.support, k.support + 1)
    cont = TRUE_CONTINUITY[name]
    for deriv in range(cont + 1):
        assert all(_jump(name, knot, deriv) == 0 for knot in knots)
    assert any(_jump(name, knot, cont + 1) != 0 for knot in knots)


@pytest.mark.parametrize("name", sorted(KERNELS))
def test_float_evaluation_matches_exact(name: str) -> None:
    k = KERNELS[name]
    xs = [Q(n, 8) for n in range(-8 * k.support - 4, 8 * k.support + 5)]
    for deriv in range(3):
        got = k(np.array([float(x) for x in xs]), deriv=deriv)
        want = np.array([float(k.exact(x, deriv)) for x in xs])
        # at knots the two one-sided pieces may differ for non-smooth derivatives
        smooth = deriv <= TRUE_CONTINUITY[name]
        mask = np.ones(len(xs), bool) if smooth else np.array([x.denominator != 1 for x in xs])
        np.testing.assert_allclose(got[mask], want[mask], rtol=0, atol=1e-13)


def test_zero_outside_support_and_symmetry() -> None:
    x = np.linspace(-4, 4, 161)
    for k in KERNELS.values():
        assert np.all(k(x[np.abs(x) > k.support]) == 0)
        np.testing.assert_allclose(k(x), k(-x), atol=1e-14)
        off_knot = x != np.round(x)  # tent derivatives jump at the knots
        np.testing.assert_allclose(k(x[off_knot], 1), -k(-x[off_knot], 1), atol=1e-13)


def test_derivative_is_differentiated_coefficients() -> None:
    c = KERNELS["bspln3"].piece_coeffs(1)
    np.testing.assert_allclose(c[2], [0.0, -2.0, 1.5])  # d/dx (2/3 - x^2 + x^3/2)


def test_get_kernel_rejects_unknown_names() -> None:
    assert get_kernel("bspln3") is KERNELS["bspln3"]
    with pytest.raises(ValueError, match="unknown kernel"):
        get_kernel("gauss")
