"""dcc.kernels against reference-semantics section 3, checked with exact rationals."""

from __future__ import annotations

from fractions import Fraction as Q

import numpy as np
import pytest

from dcc.kernels import KERNELS, get_kernel


def P(*cs: str | int) -> tuple[Q, ...]:
    return tuple(Q(c) for c in cs)


# The table of reference section 3, typed in verbatim (pieces from [-s,-s+1] upwards).
REFERENCE = {
    "tent": (P(1, 1), P(1, -1)),
    "ctmr": (
        P(2, 4, "5/2", "1/2"), P(1, 0, "-5/2", "-3/2"), P(1, 0, "-5/2", "3/2"), P(2, -4, "5/2", "-1/2"),
    ),
    "bspln3": (
        P("4/3", 2, 1, "1/6"), P("2/3", 0, -1, "-1/2"), P("2/3", 0, -1, "1/2"), P("4/3", -2, 1, "-1/6"),
    ),
    "bspln5": (
        P("81/40", "27/8", "9/4", "3/4", "1/8", "1/120"),
        P("17/40", "-5/8", "-7/4", "-5/4", "-3/8", "-1/24"),
        P("11/20", 0, "-1/2", 0, "1/4", "1/12"),
        P("11/20", 0, "-1/2", 0, "1/4", "-1/12"),
        P("17/40", "5/8", "-7/4", "5/4", "-3/8", "1/24"),
        P("81/40", "-27/8", "9/4", "-3/4", "1/8", "-1/120"),
    ),
    "c4hexic": (
        P("1539/160", "189/8", "747/32", 12, "109/32", "61/120", "1/32"),
        P("3/160", "-35/8", "-341/32", -10, "-147/32", "-25/24", "-3/32"),
        P("69/80", 0, "-23/16", 0, "19/16", "7/12", "1/16"),
        P("69/80", 0, "-23/16", 0, "19/16", "-7/12", "1/16"),
        P("3/160", "35/8", "-341/32", 10, "-147/32", "25/24", "-3/32"),
        P("1539/160", "-189/8", "747/32", -12, "109/32", "-61/120", "1/32"),
    ),
}
REFERENCE["c1tent"] = REFERENCE["c2tent"] = REFERENCE["tent"]
REFERENCE["c2ctmr"] = REFERENCE["ctmr"]
DECLARED = {"tent": (1, 0), "ctmr": (2, 1), "bspln3": (2, 2), "bspln5": (3, 4), "c4hexic": (3, 4),
            "c1tent": (1, 1), "c2tent": (1, 2), "c2ctmr": (2, 2)}
TRUE_CONTINUITY = {"tent": 0, "ctmr": 1, "bspln3": 2, "bspln5": 4, "c4hexic": 4,
                   "c1tent": 0, "c2tent": 0, "c2ctmr": 1}
SAMPLES = [Q(k, 7) for k in range(7)] + [Q(1, 3), Q(5, 11)]


def test_all_eight_kernels_with_reference_coefficients() -> None:
    assert set(KERNELS) == set(REFERENCE)
    for name, pieces in REFERENCE.items():
        k = KERNELS[name]
        assert (k.support, k.continuity) == DECLARED[name]
        assert k.pieces == pieces, name


def _shifted(name: str, x: Q, power: int) -> Q:
    """Σ_i i^power h(x - i) over all integers i, exactly."""
    k = KERNELS[name]
    return sum((Q(i) ** power * k.value(x - i) for i in range(-k.support - 1, k.support + 2)), Q(0))


@pytest.mark.parametrize("name", sorted(REFERENCE))
def test_partition_of_unity_and_linear_reproduction(name: str) -> None:
    for x in SAMPLES:
        assert _shifted(name, x, 0) == 1
        assert _shifted(name, x, 1) == x


def test_c4hexic_reproduces_cubics_exactly() -> None:
    for x in SAMPLES:
        for p in (2, 3):
            assert _shifted("c4hexic", x, p) == x**p


def test_values_at_zero() -> None:
    expect = {"tent": 1, "ctmr": 1, "bspln3": Q(2, 3), "bspln5": Q(11, 20), "c4hexic": Q(69, 80)}
    for name, v in expect.items():
        assert KERNELS[name].value(Q(0)) == v
    for name in ("tent", "ctmr"):  # interpolating: zero at the other integers
        k = KERNELS[name]
        assert all(k.value(Q(i)) == 0 for i in range(1 - k.support, k.support) if i != 0)


def _jumps(name: str, n: int) -> list[Q]:
    """Jump of h^(n) at each knot -s .. s (outside the support h is 0)."""
    k = KERNELS[name]
    pieces = k.coeffs(n)
    out = []
    for j in range(2 * k.support + 1):
        x = Q(j - k.support)
        left = _peval(pieces[j - 1], x) if j > 0 else Q(0)
        right = _peval(pieces[j], x) if j < 2 * k.support else Q(0)
        out.append(right - left)
    return out


def _peval(p: tuple[Q, ...], x: Q) -> Q:
    return sum((c * x**i for i, c in enumerate(p)), Q(0))


@pytest.mark.parametrize("name", sorted(REFERENCE))
def test_true_continuity_at_knots(name: str) -> None:
    c = TRUE_CONTINUITY[name]
    for n in range(c + 1):
        assert all(j == 0 for j in _jumps(name, n)), (name, n)
    assert any(j != 0 for j in _jumps(name, c + 1)), name


def test_fake_continuity_is_fake() -> None:
    for name in ("c1tent", "c2tent", "c2ctmr"):
        assert KERNELS[name].continuity > TRUE_CONTINUITY[name]
    assert KERNELS["tent"].coeffs(1) == (P(1), P(-1))


def test_derivative_is_exact_and_cached() -> None:
    k = KERNELS["bspln3"]
    assert k.derivative(2).pieces == tuple(
        tuple(Q(i * (i - 1)) * p[i] for i in range(2, len(p))) for p in k.pieces
    )
    assert k.derivative(2) is k.derivative(2)
    assert k.derivative(0) is k
    assert k.derivative(4).pieces == ((Q(0),),) * 4


@pytest.mark.parametrize("name", sorted(REFERENCE))
def test_numpy_eval_matches_exact_values(name: str) -> None:
    k = KERNELS[name]
    xs = [Q(i, 5) - k.support - 1 for i in range(10 * (k.support + 1) + 1)]
    for n in range(3):
        got = k.eval(np.array([float(x) for x in xs]), n)
        want = [float(k.value(x, n)) for x in xs]
        np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-13)
    assert k.eval(np.array([-k.support - 0.5, k.support + 0.5])).tolist() == [0.0, 0.0]


def test_eval_derivative_matches_finite_differences() -> None:
    k = KERNELS["c4hexic"]
    x = np.linspace(-2.9, 2.9, 37)
    h = 1e-5
    fd = (k.eval(x + h) - k.eval(x - h)) / (2 * h)
    np.testing.assert_allclose(k.eval(x, 1), fd, atol=1e-7)


def test_get_kernel_names_unknown() -> None:
    assert get_kernel("ctmr") is KERNELS["ctmr"]
    with pytest.raises(KeyError, match="known"):
        get_kernel("gauss")
