"""dcc_evals2/3 and dcc_evecs2/3 where eigensolvers fail (decisions.md 7).

runtime/tests/test_eigen.c ("stdin" mode) decomposes batches of matrices;
the oracle is numpy.linalg.eigh in float64 refined in long double (a few
Jacobi sweeps on Q^T A Q), so its eigenvalues are good to ~1e-19 |M| and its
eigenvectors to ~1e-19 |M| / gap: far below what is asserted.  All bounds are
relative to the Frobenius norm |M| of the matrix the C code sees (dcc_real
entries, upper triangle mirrored), in both builds:

- eigenvalues: |lambda_hat - lambda| <= TOL |M| + FLOOR, TOL = 1e-5 (float)
  or 1e-13 (double); FLOOR is half the smallest subnormal of dcc_real, the
  unavoidable rounding of an eigenvalue below the normal range;
- residuals |M v_hat - lambda_hat v_hat| <= 2 TOL |M| + FLOOR for every
  eigenpair, repeated roots included.  The factor 2: with v_hat = v + dv,
  (M - lambda_hat) v_hat = (lambda - lambda_hat) v + (M - lambda_hat) dv, at
  most TOL |M| + 2 |M| |dv|, and rounding a unit vector to dcc_real gives
  |dv| <= sqrt(3) 2^-24 < TOL / 2 (in double dv is the solver's own error,
  ~1e-16).  For a repeated root any orthonormal basis of the eigenspace has
  this residual, so it is the property demanded there;
- a separated eigenvalue (gap > SEP |M| = 1e-3 |M| to the others, plus twice
  the eigenvalue bound) has its vector within sin(angle) <= residual bound /
  (gap - TOL |M|) of numpy's (Davis-Kahan); a cluster of k close eigenvalues,
  separated so from the rest, spans numpy's invariant subspace:
  |P_hat - P|_F <= sqrt(2k) residual bound / gap (each plus the slack of
  the orthonormality tolerance);
- rows orthonormal to ORTHO (1e-6 / 1e-14), det within ORTHO of +1;
- eigenvalues descending, every output finite, dcc_evalsN's eigenvalues
  equal to dcc_evecsN's bit for bit, the same output for the same input;
- a NaN or infinite entry in the upper triangle: every output NaN (the
  defined result, runtime/src/eigen.c); the lower triangle is never read;
- eigenvalues beyond the range of dcc_real overflow to +-inf (only possible
  with entries within a factor n of the largest finite value).
Diagonal matrices, multiples of the identity and the zero matrix come out
exactly.  Run with -s to see the worst errors per category.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

TOL = {"float": 1e-5, "double": 1e-13}
ORTHO = {"float": 1e-6, "double": 1e-14}
RESIDUAL_FACTOR = 2
SEP = 1e-3
REAL = {"float": np.float32, "double": np.float64}
PRECISIONS = ("float", "double")
LD = np.longdouble
GAPS = (1e-3, 1e-6, 1e-9, 1e-12)


def floor(precision):
    return LD(np.finfo(REAL[precision]).smallest_subnormal) / 2


def real_max(precision):
    return float(np.finfo(REAL[precision]).max)


# ---- running the C driver ----


def run_eigen(builds, run, precision, matrices, config=None):
    """[(evals, vecs, evals_only, raw evals, raw evals_only)] per matrix, from
    the build of `config` (default: `precision`'s)."""
    text = "".join(
        f"{len(m)} " + " ".join(f"{x:.17g}" for x in np.ravel(m)) + "\n"
        for m in matrices
    )
    proc = run(builds.exe("test_eigen", config or precision), "stdin", input=text)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert len(lines) == len(matrices)
    def parse(tokens):  # %.9g / %.17g round-trip through dcc_real exactly
        return np.array(tokens, float).astype(REAL[precision]).astype(np.float64)

    out = []
    for m, line in zip(matrices, lines):
        n = len(m)
        ev, vec, only = (part.split()[1:] for part in line.split("|"))
        assert len(ev) == len(only) == n and len(vec) == n * n, line
        out.append(
            (
                parse(ev),
                parse(vec).reshape(n, n),
                parse(only),
                ev,
                only,
            )
        )
    return out


def seen(m, precision):
    """The matrix the C code sees: dcc_real entries, upper triangle mirrored."""
    r = np.asarray(m, np.float64).astype(REAL[precision]).astype(np.float64)
    return np.triu(r) + np.swapaxes(np.triu(r, 1), -1, -2)


# ---- the oracle ----


def oracle(a):
    """Eigenvalues (descending) and eigenvector rows of the stack a (N,n,n)
    of finite symmetric float64 matrices, in long double: eigh on a power-of
    -two rescaled copy, its vectors re-orthonormalized and Q^T A Q cleaned up
    by Jacobi sweeps in long double."""
    n = a.shape[-1]
    big = np.abs(a).max(axis=(1, 2))
    _, e = np.frexp(big)
    al = a.astype(LD) * np.ldexp(LD(1), -e)[:, None, None]
    _, q = np.linalg.eigh(al.astype(np.float64))
    q = q.astype(LD)
    eye = np.eye(n, dtype=LD)
    for _ in range(2):  # Newton-Schulz: q^T q = I to long double precision
        q = q @ (1.5 * eye - 0.5 * np.swapaxes(q, 1, 2) @ q)
    b = np.swapaxes(q, 1, 2) @ al @ q
    pairs = [(p, r) for p in range(n) for r in range(p + 1, n)]
    with np.errstate(all="ignore"):
        for _ in range(3):
            for p, r in pairs:
                apq = b[:, p, r]
                d = b[:, r, r] - b[:, p, p]
                h = 2 * apq
                hs = np.where(d >= 0, h, -h)
                t = np.where(apq != 0, hs / (np.abs(d) + np.sqrt(d * d + h * h)), 0)
                c = 1 / np.sqrt(1 + t * t)
                s = t * c
                g = np.broadcast_to(eye, b.shape).copy()
                g[:, p, p] = c
                g[:, r, r] = c
                g[:, p, r] = s
                g[:, r, p] = -s
                b = np.swapaxes(g, 1, 2) @ b @ g
                b = (b + np.swapaxes(b, 1, 2)) / 2
                q = q @ g
    lam = np.diagonal(b, axis1=1, axis2=2) * np.ldexp(LD(1), e)[:, None]
    order = np.argsort(-lam, axis=1, kind="stable")
    lam = np.take_along_axis(lam, order, axis=1)
    rows = np.take_along_axis(np.swapaxes(q, 1, 2), order[:, :, None], axis=1)
    norm = np.sqrt((a.astype(LD) ** 2).sum(axis=(1, 2)))
    return lam, rows, norm


def det_rows(v):
    if v.shape[-1] == 2:
        return v[:, 0, 0] * v[:, 1, 1] - v[:, 0, 1] * v[:, 1, 0]
    return np.einsum("ni,ni->n", v[:, 0], np.cross(v[:, 1], v[:, 2]))


# ---- the checks ----


def fail_if(bad, what, matrices, **columns):
    """Fails naming the first matrix where the boolean array `bad` holds."""
    bad = np.asarray(bad).reshape(len(matrices), -1).any(axis=1)
    if bad.any():
        k = int(np.argmax(bad))
        detail = "\n".join(f"  {name}: {np.asarray(col)[k]}" for name, col in columns.items())
        pytest.fail(
            f"{what}: {int(bad.sum())} of {len(bad)} matrices, first #{k}:\n"
            f"  matrix: {np.asarray(matrices[k]).tolist()}\n{detail}"
        )


def check_eigensystems(precision, matrices, results, labels=None):
    """Asserts every requirement on finite matrices (whose eigenvalues are
    within range); returns {label: {metric: worst value}}."""
    n = len(matrices[0])
    a = seen(np.array(matrices, np.float64), precision)
    evals = np.array([r[0] for r in results])
    vecs = np.array([r[1] for r in results])
    fail_if(
        np.array([r[3] != r[4] for r in results]),
        "dcc_evals and dcc_evecs eigenvalues differ",
        matrices,
        evecs=[r[3] for r in results],
        evals=[r[4] for r in results],
    )
    fail_if(~np.isfinite(evals), "non-finite eigenvalue", matrices, evals=evals)
    fail_if(~np.isfinite(vecs), "non-finite eigenvector", matrices, vecs=vecs)
    fail_if(evals[:, 1:] > evals[:, :-1], "not descending", matrices, evals=evals)

    tol, fl = TOL[precision], floor(precision)
    lam, want, norm = oracle(a)
    ev, v, al = evals.astype(LD), vecs.astype(LD), a.astype(LD)
    eval_err = np.abs(ev - lam).max(axis=1)
    fail_if(
        eval_err > tol * norm + fl,
        "eigenvalue error",
        matrices,
        evals=evals,
        want=lam,
        err_over_norm=eval_err / np.where(norm > 0, norm, 1),
    )

    ortho = np.abs(v @ np.swapaxes(v, 1, 2) - np.eye(n, dtype=LD)).max(axis=(1, 2))
    det_err = np.abs(det_rows(v) - 1)
    fail_if(ortho > ORTHO[precision], "rows not orthonormal", matrices, vecs=vecs, err=ortho)
    fail_if(det_err > ORTHO[precision], "det != +1", matrices, vecs=vecs, err=det_err)

    # residual of pair i: M v_i - lambda_i v_i, columns of R
    res_bound = RESIDUAL_FACTOR * tol * norm + fl
    r = al @ np.swapaxes(v, 1, 2) - np.swapaxes(v, 1, 2) * ev[:, None, :]
    residual = np.sqrt((r * r).sum(axis=1))
    fail_if(
        residual > res_bound[:, None],
        "eigenpair residual",
        matrices,
        evals=evals,
        vecs=vecs,
        residual=residual,
        bound=res_bound,
    )

    # separated eigenvalues: the vector itself (up to sign)
    diffs = np.abs(lam[:, :, None] - lam[:, None, :])
    diffs[:, np.arange(n), np.arange(n)] = np.inf
    gap = diffs.min(axis=2)
    # separated: further apart than SEP |M| plus what the eigenvalues may be
    # off by (which matters where the floor dominates: subnormal outputs)
    sep = SEP * norm + 2 * (tol * norm + fl)
    separated = gap > sep[:, None]
    dot = np.einsum("nij,nij->ni", v, want)
    sin = np.sqrt((((v - dot[:, :, None] * want)) ** 2).sum(axis=2))
    with np.errstate(divide="ignore", invalid="ignore"):
        sin_bound = res_bound[:, None] / (gap - tol * norm[:, None] - fl) + ORTHO[precision]
    fail_if(
        separated & (sin > sin_bound),
        "eigenvector of a separated eigenvalue",
        matrices,
        vecs=vecs,
        want=want,
        sin=sin,
        bound=sin_bound,
    )

    # clusters of close eigenvalues, separated from the rest: the subspace
    proj_err = np.zeros(len(matrices), dtype=LD)
    for k in np.flatnonzero(~separated.all(axis=1)):
        breaks = [0] + [i + 1 for i in range(n - 1) if lam[k, i] - lam[k, i + 1] > sep[k]]
        for lo, hi in zip(breaks, breaks[1:] + [n]):
            size = hi - lo
            if size < 2 or size == n:
                continue
            rest = [j for j in range(n) if not lo <= j < hi]
            gap_rest = min(abs(lam[k, i] - lam[k, j]) for i in range(lo, hi) for j in rest)
            p_hat = v[k, lo:hi].T @ v[k, lo:hi]
            p = want[k, lo:hi].T @ want[k, lo:hi]
            err = np.sqrt(((p_hat - p) ** 2).sum())
            bound = np.sqrt(2 * size) * res_bound[k] / (gap_rest - tol * norm[k] - fl) + 4 * ORTHO[
                precision
            ]
            if err > bound:
                fail_if(
                    np.arange(len(matrices)) == k,
                    f"invariant subspace of eigenvalues {lo}..{hi - 1}: |P - P_hat| {err} > {bound}",
                    matrices,
                    evals=evals,
                    want=lam,
                    vecs=vecs,
                )
            proj_err[k] = max(proj_err[k], err)

    # worst errors per label, relative to |M|
    safe = np.where(norm > 0, norm, 1)
    metrics = {
        "eval": eval_err / safe,
        "residual": residual.max(axis=1) / safe,
        "ortho": ortho,
        "det": det_err,
        "sin": np.where(separated, sin, 0).max(axis=1),
        "subspace": proj_err,
    }
    labels = labels if labels is not None else ["all"] * len(matrices)
    worst: dict[str, dict[str, float]] = {}
    for i, label in enumerate(labels):
        w = worst.setdefault(label, {name: 0.0 for name in metrics})
        for name, col in metrics.items():
            w[name] = max(w[name], float(col[i]))
    return worst


def report(category, precision, n, worst):
    for label, w in worst.items():
        print(
            f"[eigen {precision} {n}x{n} {category} {label}] "
            + " ".join(f"{name}={value:.2e}" for name, value in w.items())
        )


# ---- the cases ----


def sym(m):
    return (m + np.swapaxes(m, -1, -2)) / 2


def rotation(rng, n):
    q, r = np.linalg.qr(rng.normal(size=(n, n)))
    return q * np.sign(np.diag(r))


def with_spectrum(rng, values):
    """Q diag(values) Q^T for a random orthogonal Q (long double, no overflow)."""
    q = rotation(rng, len(values)).astype(LD)
    return (q @ np.diag(np.array(values, LD)) @ q.T).astype(np.float64)


def random_cases(rng, n, precision):
    out = [("uniform", m) for m in sym(rng.uniform(-1, 1, (1500, n, n)))]
    out += [("normal", m) for m in sym(rng.normal(size=(500, n, n)))]
    return out


def repeated_cases(rng, n, precision):
    out = []
    for _ in range(60):  # rotated double roots: exact in the spectrum, rounded entries
        a, b = rng.uniform(-2, 2, 2)
        out.append(("Q diag(a,a,b) Q^T", with_spectrum(rng, [a, a, b][:n] if n == 3 else [a, a])))
    for _ in range(20):  # rotated triple roots
        out.append(("Q aI Q^T", with_spectrum(rng, [rng.uniform(-2, 2)] * n)))
    eye = np.eye(n)
    if n == 3:  # exact double roots in exactly representable matrices: cI + k u u^T
        for _ in range(40):
            c, k = rng.integers(-5, 6), rng.integers(-3, 4)
            u = rng.integers(-3, 4, n)
            out.append(("cI + k uu^T", c * eye + k * np.outer(u, u)))
        out += [("cI + k uu^T", np.ones((3, 3)) + eye), ("cI + k uu^T", 6 * eye - np.ones((3, 3)))]
    for c in (1, -1, 0.5, 3, -7.25, 1e-20, 1e20):
        out.append(("aI", c * eye))
    for a, b in rng.uniform(-2, 2, (10, 2)):
        for diag in ([a, a, b], [a, b, a], [b, a, a])[: 3 if n == 3 else 1]:
            out.append(("diag repeated", np.diag(diag[:n])))
    return out


def near_cases(gap):
    def cases(rng, n, precision):
        out = []
        for _ in range(20):
            f = rng.uniform(0.5, 2) * rng.choice([-1, 1])
            if n == 2:
                spectra = [[1, 1 + gap], [1, 1 - gap]]
            else:
                b = rng.uniform(-1, 0.5)
                spectra = [[1, 1 + gap, b], [1, 1 + gap, 1 + 2 * gap], [1, 1 - gap, -1]]
            out += [(f"gap {gap:g}", with_spectrum(rng, np.array(s) * f)) for s in spectra]
        return out

    return cases


def base_matrices(rng, n):
    """A mix of random, repeated and nearly repeated matrices of size ~1."""
    out = list(sym(rng.uniform(-1, 1, (20, n, n))))
    out += [with_spectrum(rng, ([1, 1, -0.5] if n == 3 else [1, 1])) for _ in range(5)]
    out += [with_spectrum(rng, ([1, 1 + 1e-6, 0.3] if n == 3 else [1, 1 + 1e-6])) for _ in range(5)]
    out += [with_spectrum(rng, ([2, -1, 0] if n == 3 else [2, 0])) for _ in range(5)]
    return out


def scaled_cases(rng, n, precision):
    base = base_matrices(rng, n)
    scales = [1e-30, 1e-20, 1e-10, 1e10, 1e20, 1e30]
    return [(f"scale {s:g}", s * m) for s in scales for m in base]


def extreme_cases(rng, n, precision):
    """Scales at the ends of the range of dcc_real (eigenvalues stay finite)."""
    base = base_matrices(rng, n)
    top = real_max(precision) / 8  # |lambda| <= 2 * 3/8 max
    if precision == "double":
        scales = [1e-300, 1e-200, 1e-100, 1e100, 1e200, 1e300, top]
    else:
        scales = [1e-37, 1e35, top]
    out = [(f"scale {s:g}", s * m) for s in scales for m in base]
    # entries at the top of the range (>= 2^1023 in double), eigenvalues finite
    big = 0.9 * real_max(precision)
    out.append(("near max", np.diag([big, -big, big / 3][:n])))
    for _ in range(20):
        out.append(("near max", with_spectrum(rng, np.array([1, -1, 0.3][:n]) * big)))
    return out


def subnormal_cases(rng, n, precision):
    tiny = np.finfo(REAL[precision]).smallest_subnormal
    base = base_matrices(rng, n)
    scales = [1e-39, 1e-41, 1e-43] if precision == "float" else [1e-310, 1e-315, 1e-320]
    out = [(f"scale {s:g}", s * m) for s in scales for m in base]
    for _ in range(40):  # small multiples of the smallest subnormal
        out.append(("k * denorm_min", float(tiny) * sym(rng.integers(-40, 41, (n, n)) * 2.0)))
    normal = float(np.finfo(REAL[precision]).smallest_normal)
    for m in base:  # normal and subnormal entries mixed
        m = 100 * normal * m
        m[0, -1] = m[-1, 0] = float(tiny) * 7
        out.append(("normal and subnormal", m))
    return out


def mixed_cases(rng, n, precision):
    out = []
    lo, hi = (-30, 30) if precision == "float" else (-300, 300)
    for span in [(-30, 30), (lo, hi), (-10, 10)]:
        for _ in range(100):
            mag = 10.0 ** rng.uniform(*span, (n, n))
            out.append((f"log-uniform 1e{span[0]}..1e{span[1]}", sym(mag * rng.choice([-1, 1], (n, n)))))
    for _ in range(50):  # graded: s_i s_j r_ij
        s = 10.0 ** np.array([15, 0, -15][:n])
        out.append(("graded", s[:, None] * s[None, :] * sym(rng.uniform(-1, 1, (n, n)))))
    for _ in range(50):  # one huge entry, the others tiny
        m = sym(rng.uniform(-1, 1, (n, n))) * 1e-25
        i, j = rng.integers(0, n, 2)
        m[i, j] = m[j, i] = rng.uniform(-1, 1) * 1e25
        out.append(("one huge entry", m))
    for _ in range(50):  # large diagonal, tiny coupling
        m = np.diag(rng.uniform(-1, 1, n)) + 1e-20 * sym(rng.uniform(-1, 1, (n, n)))
        out.append(("diag + 1e-20", m))
    return out


def diagonal_cases(rng, n, precision):
    out = [("random", np.diag(d)) for d in rng.uniform(-3, 3, (50, n))]
    out += [("integers with repeats", np.diag(d)) for d in rng.integers(-2, 3, (50, n)).astype(float)]
    scales = [1e30, 1, 1e-30, 1e-40] + ([1e300, 1e-300, 1e-320] if precision == "double" else [])
    for _ in range(50):
        out.append(("mixed scales", np.diag(rng.choice(scales, n) * rng.uniform(-1, 1, n))))
    out.append(("signed zeros", np.diag([-0.0, 0.0, -0.0][:n])))
    return out


def rank_deficient_cases(rng, n, precision):
    out = [("rank 0", np.zeros((n, n))), ("rank 0", -np.zeros((n, n)))]
    for _ in range(40):
        u = rng.normal(size=n)
        out.append(("rank 1", rng.choice([-1, 1]) * np.outer(u, u)))
        k = rng.integers(-4, 5, n).astype(float)
        out.append(("rank 1 exact", rng.choice([-1.0, 1.0]) * np.outer(k, k)))
    if n == 3:
        for _ in range(40):
            a, b = rng.uniform(-2, 2, 2)
            out.append(("rank 2", with_spectrum(rng, [a, b, 0])))
            u, w = rng.integers(-4, 5, (2, 3)).astype(float)
            out.append(("rank 2 exact", np.outer(u, u) - np.outer(w, w)))
    out.append(("rank 1 exact", np.ones((n, n))))
    return out


CATEGORIES = {
    "random": random_cases,
    "repeated": repeated_cases,
    **{f"near-repeated {g:g}": near_cases(g) for g in GAPS},
    "scaled 1e-30..1e30": scaled_cases,
    "extreme scales": extreme_cases,
    "subnormal": subnormal_cases,
    "mixed magnitudes": mixed_cases,
    "diagonal": diagonal_cases,
    "rank-deficient": rank_deficient_cases,
}


@pytest.mark.parametrize("n", [2, 3])
@pytest.mark.parametrize("category", list(CATEGORIES))
def test_eigensystems(builds, run, precision, n, category):
    seed = sorted(CATEGORIES).index(category) * 100 + n * 10 + PRECISIONS.index(precision)
    cases = CATEGORIES[category](np.random.default_rng(seed), n, precision)
    labels = [label for label, _ in cases]
    matrices = [m for _, m in cases]
    results = run_eigen(builds, run, precision, matrices)
    report(category, precision, n, check_eigensystems(precision, matrices, results, labels))


@pytest.mark.parametrize("category", list(CATEGORIES))
def test_eigensystems_fallback(builds, run, precision, category):
    """The fallback alone (runtime/src/eigen.c: cyclic Jacobi on the closed
    form's T = Q^T B Q, which no test matrix needs) meets the same bounds."""
    seed = sorted(CATEGORIES).index(category) * 100 + 30 + PRECISIONS.index(precision)
    cases = CATEGORIES[category](np.random.default_rng(seed), 3, precision)
    matrices = [m for _, m in cases]
    results = run_eigen(builds, run, precision, matrices, config=f"fallback-{precision}")
    check_eigensystems(precision, matrices, results, [label for label, _ in cases])


def test_fallback_self_check(builds, run, precision):
    proc = run(builds.exe("test_eigen", f"fallback-{precision}"))
    assert proc.returncode == 0 and "test_eigen: ok" in proc.stdout, proc.stdout + proc.stderr


def test_native_build_gives_the_same_bits(builds, run, precision):
    """eigen.c built for the host CPU (-march=native, generated programs' default)
    gives the bits of the portable build on every category's matrices (GCC 12 fused
    a vectorized c x - s y, s x + c y into vfmaddsub despite -ffp-contract=off)."""
    matrices = [m for n in (2, 3) for k, f in enumerate(CATEGORIES.values())
                for _, m in f(np.random.default_rng(k), n, precision)]
    portable = run_eigen(builds, run, precision, matrices)
    native = run_eigen(builds, run, precision, matrices, config=f"native-{precision}")
    differ = [k for k, (a, b) in enumerate(zip(portable, native))
              if (a[3], a[1].tobytes(), a[4]) != (b[3], b[1].tobytes(), b[4])]
    assert not differ, f"{len(differ)} of {len(matrices)} differ, first {matrices[differ[0]].tolist()}"


def entries(precision):
    """Every finite dcc_real up to max/4 (so no eigenvalue can overflow)."""
    width = 32 if precision == "float" else 64
    limit = real_max(precision) / 4
    return st.floats(-limit, limit, width=width)


@st.composite
def batches(draw, precision):
    n = draw(st.sampled_from([2, 3]))
    count = draw(st.integers(1, 12))
    flat = draw(st.lists(entries(precision), min_size=count * n * n, max_size=count * n * n))
    scale = draw(st.sampled_from([1.0, 1e-3, 1e-20]))  # also matrices that are all small
    return [np.array(flat[k * n * n : (k + 1) * n * n]).reshape(n, n) * scale for k in range(count)]


@pytest.mark.parametrize("prec", PRECISIONS)
def test_hypothesis_finite_matrices(builds, run, prec):
    @settings(
        max_examples=60,
        derandomize=True,
        database=None,
        deadline=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    )
    @given(batches(prec))
    def check(matrices):
        check_eigensystems(prec, matrices, run_eigen(builds, run, prec, matrices))

    check()


# ---- exact answers, edges ----


def test_diagonal_exact(builds, run, precision):
    rng = np.random.default_rng(3)
    scales = [1, 1e30, 1e-30, 1e-40] + ([1e300, 1e-300, 1e-320] if precision == "double" else [])
    mats = [np.diag(rng.choice(scales, 3) * rng.integers(-3, 4, 3)) for _ in range(100)]
    mats += [np.diag(rng.integers(-3, 4, 2) * rng.choice(scales, 2)) for _ in range(50)]
    for m, (evals, vecs, *_) in zip(mats, run_eigen(builds, run, precision, mats)):
        n = len(m)
        d = seen(m, precision).diagonal()
        assert list(evals) == sorted(d, reverse=True), (d, evals)
        # rows are signed unit vectors e_k with d[k] == evals[i], a permutation
        ks = np.argmax(np.abs(vecs), axis=1)
        assert sorted(ks) == list(range(n)), vecs
        assert (np.abs(vecs) == np.eye(n)[ks]).all(), vecs
        assert all(d[k] == ev for k, ev in zip(ks, evals)), (d, evals, vecs)
        assert np.linalg.det(vecs) == 1.0


def test_multiples_of_identity_exact(builds, run, precision):
    tiny = float(np.finfo(REAL[precision]).smallest_subnormal)
    values = [0.0, -0.0, 1.0, -2.5, 1e-30, 1e30, tiny, real_max(precision)]
    mats = [c * np.eye(n) for n in (2, 3) for c in values]
    for m, (evals, vecs, *_) in zip(mats, run_eigen(builds, run, precision, mats)):
        n = len(m)
        assert (evals == seen(m, precision)[0, 0]).all(), (m, evals)
        assert (vecs == np.eye(n)).all(), (m, vecs)


def test_only_upper_triangle_is_read(builds, run, precision):
    rng = np.random.default_rng(5)
    mats, garbage = [], []
    for n in (2, 3):
        for _ in range(20):
            m = with_spectrum(rng, [3.0, 1.0, -2.0][:n])
            g = m.copy()
            g[np.tril_indices(n, -1)] = rng.choice([100.0, -50.0, np.nan, np.inf, -np.inf], n * (n - 1) // 2)
            mats.append(m)
            garbage.append(g)
    for a, b in zip(run_eigen(builds, run, precision, mats), run_eigen(builds, run, precision, garbage)):
        assert a[3] == b[3]
        np.testing.assert_array_equal(a[1], b[1])


def test_degenerate_exact_answers(builds, run, precision):
    zero, ident = np.zeros((3, 3)), np.eye(3) * 2
    diag = np.diag([1.0, 3.0, 2.0])
    (ez, vz, *_), (ei, vi, *_), (ed, vd, *_) = run_eigen(builds, run, precision, [zero, ident, diag])
    assert list(ez) == [0, 0, 0] and (vz == np.eye(3)).all()
    assert list(ei) == [2, 2, 2] and (vi == np.eye(3)).all()
    assert list(ed) == [3, 2, 1] and (vd == np.eye(3)[[1, 2, 0]]).all()


def test_non_finite_entries_give_nan(builds, run, precision):
    """A NaN or +-inf anywhere in the upper triangle: every output NaN."""
    rng = np.random.default_rng(11)
    mats = []
    for n in (2, 3):
        for bad in (np.nan, np.inf, -np.inf):
            for i, j in zip(*np.triu_indices(n)):
                for base in (with_spectrum(rng, [3.0, 1.0, -2.0][:n]), np.zeros((n, n)), np.eye(n)):
                    m = base.copy()
                    m[i, j] = bad
                    mats.append(m)
        for _ in range(30):  # several bad entries, huge and tiny finite ones
            m = sym(rng.uniform(-1, 1, (n, n))) * rng.choice([1.0, 1e-30, 1e30])
            k = rng.integers(1, n * (n + 1) // 2 + 1)
            sel = rng.permutation(n * (n + 1) // 2)[:k]
            iu = np.triu_indices(n)
            m[iu[0][sel], iu[1][sel]] = rng.choice([np.nan, np.inf, -np.inf], k)
            mats.append(m)
    for m, (evals, vecs, only, *_) in zip(mats, run_eigen(builds, run, precision, mats)):
        assert np.isnan(evals).all() and np.isnan(only).all(), (m, evals, only)
        assert np.isnan(vecs).all(), (m, vecs)


def test_overflowing_eigenvalues(builds, run, precision):
    """Eigenvalues beyond the range become +-inf; everything else stays valid."""
    top = real_max(precision)
    mats = [np.full((2, 2), top), np.full((3, 3), top), -np.full((3, 3), top)]
    mats.append(np.array([[top, top, 0], [top, top, 0], [0, 0, 1.0]]))
    for m, (evals, vecs, *_) in zip(mats, run_eigen(builds, run, precision, mats)):
        n = len(m)
        lam, want, norm = oracle(seen(m[None], precision))
        big = np.abs(lam[0]) > top
        assert big.any()
        assert (evals[big] == np.where(lam[0][big] > 0, np.inf, -np.inf)).all(), (m, evals)
        assert (np.abs(evals[~big] - lam[0][~big]) <= TOL[precision] * norm[0]).all(), (evals, lam)
        assert np.isfinite(vecs).all()
        np.testing.assert_allclose(vecs @ vecs.T, np.eye(n), rtol=0, atol=ORTHO[precision])
        assert abs(np.linalg.det(vecs) - 1) <= ORTHO[precision]
        # the overflowing eigenvalue is separated from the rest: its vector is numpy's
        for i in np.flatnonzero(big):
            assert abs(abs(vecs[i] @ want[0][i].astype(float)) - 1) <= 10 * ORTHO[precision]


def test_deterministic(builds, run, precision):
    rng = np.random.default_rng(13)
    mats = list(sym(rng.uniform(-1, 1, (50, 3, 3)))) + list(sym(rng.uniform(-1, 1, (50, 2, 2))))
    first = run_eigen(builds, run, precision, mats)
    second = run_eigen(builds, run, precision, mats[::-1])[::-1]
    for a, b in zip(first, second):
        assert a[3] == b[3] and (a[1] == b[1]).all()


def test_timing_mode_runs(builds, run, precision):
    """The driver's timing mode (a measurement, never asserted)."""
    proc = run(builds.exe("test_eigen", precision), "time", "1000")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.count("ns/call") == 4
