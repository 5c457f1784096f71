"""Sphere queries (dcc_kdtree_sphere, dcc_brute_sphere) against a numpy oracle.

The oracle is reference-semantics 5.5 with dcc's determinism decision: every
alive point other than `self` whose squared distance to the centre is strictly
below r*r, in ascending index order, none for r <= 0. It computes the
distance in the runtime's real type with the runtime's operation order,
((d0*d0 + d1*d1) + d2*d2), so it agrees bit for bit, boundary included. The
test_kdtree program (stdin mode) builds one tree per dimension, rebuilding it
for each cloud, and prints both searches' results; rebuilding with n no larger
than before must not allocate. runtime/tests/test_kdtree.c covers the rest
(clouds up to 10^5 points, concurrent queries); its timing mode is bench/bench_kdtree.py
here.
"""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

REAL = {"float": np.float32, "double": np.float64}
PROPS = settings(
    max_examples=60,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)


def hexreal(x) -> str:
    return float(x).hex()


def oracle(pos, alive, center, r, self, dtype) -> list[int]:
    """Ids of the alive points j != self with dist2 < r*r, ascending."""
    pos, r = np.asarray(pos, dtype), dtype(r)
    if not r > 0 or len(pos) == 0:
        return []
    with np.errstate(all="ignore"):
        d2 = np.zeros(len(pos), dtype)
        for k in range(pos.shape[1]):
            d = pos[:, k] - dtype(center[k])
            d2 = d2 + d * d
        hit = d2 < r * r
    if alive is not None:
        hit &= alive != 0
    if 0 <= self < len(pos):
        hit[self] = False
    return np.flatnonzero(hit).tolist()


def build_command(pos, alive) -> str:
    n, dim = pos.shape
    words = ["build", str(dim), str(n), "0" if alive is None else "1"]
    if alive is not None:
        words += map(str, alive.tolist())
    words += map(hexreal, pos.ravel())
    return " ".join(words)


def query_command(center, r, self) -> str:
    return " ".join(["query", str(self), *map(hexreal, center), hexreal(r)])


def run_cases(builds, run, precision, cases):
    """cases: [(pos, alive, [(center, r, self), ...])]; checks every query."""
    dtype = REAL[precision]
    lines = []
    for pos, alive, queries in cases:
        lines.append(build_command(pos, alive))
        lines += [query_command(c, r, s) for c, r, s in queries]
    proc = run(
        builds.exe("test_kdtree", precision), "stdin", input="\n".join(lines) + "\n"
    )
    assert proc.returncode == 0, proc.stderr
    out = iter(proc.stdout.splitlines())
    tree_dim, nmax, before = 0, -1, 0  # the driver's tree: largest n built, allocations
    for pos, alive, queries in cases:
        n, dim = pos.shape
        if dim != tree_dim:  # the driver starts a new tree
            tree_dim, nmax = dim, -1
        size, allocs = next(out).split()[1::2]
        with np.errstate(invalid="ignore"):
            finite = np.isfinite(pos).all(axis=1)
        want_size = int((finite & (alive != 0 if alive is not None else True)).sum())
        assert int(size) == want_size
        if n <= nmax:
            assert int(allocs) == before, f"rebuild with n={n} <= {nmax} allocated"
        nmax, before = max(n, nmax), int(allocs)
        for center, r, self in queries:
            tree, brute = (list(map(int, next(out).split()[2:])) for _ in range(2))
            want = oracle(pos, alive, center, r, self, dtype)
            assert brute == want, (dim, n, center, r, self)
            assert tree == want, (dim, n, center, r, self)


# ---- random clouds from hypothesis ----
COORD = st.one_of(
    st.integers(-4, 4).map(float),  # lattice: many duplicates, exact distances
    st.floats(-2, 2, width=32),
    st.sampled_from([0.0, -0.0, 0.5, float("inf"), float("nan")]),
)


@st.composite
def clouds(draw):
    dim = draw(st.integers(1, 3))
    n = draw(st.sampled_from([0, 1, 2, 19, 20, 21, 22, 41, 64, 200]))
    distinct = draw(st.lists(st.tuples(*[COORD] * dim), min_size=1, max_size=max(1, n)))
    picks = draw(st.lists(st.integers(0, len(distinct) - 1), min_size=n, max_size=n))
    pos = np.array([distinct[i] for i in picks], float).reshape(n, dim)
    alive = draw(
        st.one_of(
            st.none(),
            st.lists(st.integers(0, 1), min_size=n, max_size=n).map(
                lambda a: np.array(a, np.uint8)
            ),
        )
    )
    nq = draw(st.integers(1, 12))
    queries = []
    for _ in range(nq):
        self = draw(st.integers(-1, n)) if n else -1
        if n and draw(st.booleans()):
            center = pos[draw(st.integers(0, n - 1))]
        else:
            center = np.array(draw(st.tuples(*[COORD] * dim)), float)
        radius = draw(
            st.one_of(
                st.sampled_from(
                    [0.0, -1.0, 1.0, 2.0, 3.0, 5.0, float("inf"), float("nan")]
                ),
                st.floats(0, 4, width=32),
            )
        )
        queries.append((center, radius, self))
    return pos, alive, queries


@PROPS
@given(st.lists(clouds(), min_size=1, max_size=4))
def test_sphere_matches_oracle(builds, run, precision, cases):
    dtype = REAL[precision]
    run_cases(
        builds,
        run,
        precision,
        [(pos.astype(dtype), alive, qs) for pos, alive, qs in cases],
    )


def test_boundary_distances_are_excluded(builds, run, precision):
    """Points at exactly distance r (3-4-5 triangles) are out; just inside are in."""
    pos = np.array([[0, 0], [3, 4], [-4, 3], [0, 5], [5, 0], [0, 4.5], [3, 3.9]], float)
    queries = [((0.0, 0.0), 5.0, 0), ((0.0, 0.0), 5.0, -1), ((3.0, 4.0), 5.0, 1)]
    run_cases(builds, run, precision, [(pos, None, queries)])
    assert oracle(pos, None, (0, 0), 5.0, 0, np.float64) == [5, 6]


def test_large_clouds_and_rebuilds(builds, run, precision):
    """Thousands of points (uniform, clustered, duplicated), rebuilt as they move and die."""
    dtype = REAL[precision]
    rng = np.random.default_rng(5)
    cases = []
    for dim in (1, 2, 3):
        pos = rng.uniform(-1, 1, (6000, dim))
        for step in range(4):
            alive = (rng.uniform(size=len(pos)) < 0.8).astype(np.uint8)
            if step == 2:  # clustered
                pos = rng.normal(0, 0.02, pos.shape) + rng.integers(0, 4, (len(pos), 1))
            if step == 3:  # heavy duplication, fewer points
                pos = rng.integers(0, 6, (4000, dim)).astype(float) / 4
                alive = alive[:4000]
            p = pos.astype(dtype)
            queries = []
            for _ in range(40):
                j = int(rng.integers(len(p)))
                c = p[j] if rng.uniform() < 0.7 else rng.uniform(-1, 4, dim)
                d = np.sqrt(((p[int(rng.integers(len(p)))] - c) ** 2).sum())
                r = [rng.uniform(0, 0.2), d, 0.25, 0.0][int(rng.integers(4))]
                queries.append((c, r, j if rng.uniform() < 0.5 else -1))
            cases.append((p, alive, queries))
            pos = pos + rng.normal(0, 0.01, pos.shape)
    run_cases(builds, run, precision, cases)
