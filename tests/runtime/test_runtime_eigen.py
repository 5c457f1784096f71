"""dcc_evecs2/dcc_evecs3 against numpy.linalg.eigh (decisions.md 7).

Eigenvalues must be descending and accurate to 1e-5 (float) / 1e-12 (double)
of the matrix norm; eigenvectors orthonormal, right-handed, with small
residuals, and equal (up to sign) to numpy's where the eigenvalues are well
separated. The C side reads only the upper triangle.
"""

import numpy as np
import pytest

TOL = {"float": 1e-5, "double": 1e-12}
REAL = {"float": np.float32, "double": np.float64}
RNG = np.random.default_rng(7)


def rotation(n):
    q, r = np.linalg.qr(RNG.normal(size=(n, n)))
    return q * np.sign(np.diag(r))


def with_spectrum(values):
    q = rotation(len(values))
    return q @ np.diag(values) @ q.T


def cases(n, precision):
    tiny = 1e-290 if precision == "double" else 1e-25
    out = [RNG.uniform(-1, 1, (n, n)) for _ in range(300)]
    out = [(m + m.T) / 2 for m in out]
    spectra = [
        [1, 1, 2],
        [3, 3, 3],
        [1, 1 + 1e-10, 5],
        [-2, 0, 0],
        [4, -4, 1e-9],
        [0, 0, 0],
    ]
    for s in spectra:
        for scale in (1.0, 1e-20, 1e20, tiny):
            out.append(with_spectrum(np.array(s[:n], float) * scale))
    out += [
        np.diag(RNG.uniform(-3, 3, n)),
        np.zeros((n, n)),
        np.eye(n) * 1e-20,
        1e-20 * out[0],
        1e15 * out[1],
    ]
    return out


def run_eigen(builds, run, precision, matrices):
    text = "".join(
        f"{len(m)} " + " ".join(f"{x:.17g}" for x in m.ravel()) + "\n" for m in matrices
    )
    proc = run(builds.exe("test_eigen", precision), "stdin", input=text)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert len(lines) == 2 * len(matrices)
    for m, ev_line, vec_line in zip(matrices, lines[::2], lines[1::2]):
        n = len(m)
        evals = np.array(ev_line.split()[1:], float)
        vecs = np.array(vec_line.split()[1:], float).reshape(n, n)
        yield m, evals, vecs


def upper_symmetric(m, precision):
    """The matrix the C code sees: real-typed, upper triangle mirrored."""
    r = m.astype(REAL[precision]).astype(np.float64)
    return np.triu(r) + np.triu(r, 1).T


def frobenius(a):
    """|a|_F without underflow for tiny matrices (scaled by the largest entry)."""
    big = np.abs(a).max()
    return big * np.linalg.norm(a / big) if big > 0 else 0.0


@pytest.mark.parametrize("n", [2, 3])
def test_against_numpy_eigh(builds, run, precision, n):
    tol = TOL[precision]
    checked_vectors = 0
    for m, evals, vecs in run_eigen(builds, run, precision, cases(n, precision)):
        a = upper_symmetric(m, precision)
        norm = frobenius(a)
        want_vals, want_vecs = np.linalg.eigh(a)
        want_vals, want_vecs = want_vals[::-1], want_vecs[:, ::-1]
        assert np.all(np.diff(evals) <= 0), evals
        np.testing.assert_allclose(evals, want_vals, rtol=0, atol=tol * norm)
        np.testing.assert_allclose(vecs @ vecs.T, np.eye(n), rtol=0, atol=10 * tol)
        assert np.linalg.det(vecs) == pytest.approx(1.0, abs=10 * tol)
        residual = a @ vecs.T - vecs.T * evals
        assert np.abs(residual).max() <= 10 * tol * norm
        gaps = np.abs(np.diff(want_vals))
        if norm > 0 and gaps.min() > 1e-3 * norm:
            np.testing.assert_allclose(
                np.abs(np.sum(vecs * want_vecs.T, axis=1)), 1.0, atol=100 * tol
            )
            checked_vectors += 1
    assert checked_vectors > 250


def test_only_upper_triangle_is_read(builds, run, precision):
    m = with_spectrum(np.array([3.0, 1.0, -2.0]))
    garbage = m.copy()
    garbage[np.tril_indices(3, -1)] = [100.0, -50.0, 7.0]
    (_, e1, v1), (_, e2, v2) = run_eigen(builds, run, precision, [m, garbage])
    np.testing.assert_array_equal(e1, e2)
    np.testing.assert_array_equal(v1, v2)
    np.testing.assert_allclose(e1, [3.0, 1.0, -2.0], atol=10 * TOL[precision])


def test_degenerate_exact_answers(builds, run, precision):
    zero, ident = np.zeros((3, 3)), np.eye(3) * 2
    diag = np.diag([1.0, 3.0, 2.0])
    (_, ez, vz), (_, ei, vi), (_, ed, vd) = run_eigen(
        builds, run, precision, [zero, ident, diag]
    )
    assert list(ez) == [0, 0, 0] and (vz == np.eye(3)).all()
    assert list(ei) == [2, 2, 2] and (vi == np.eye(3)).all()
    assert list(ed) == [3, 2, 1] and (vd == np.eye(3)[[1, 2, 0]]).all()
