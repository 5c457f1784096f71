"""Border control of voxel indices against a Python transcription of reference-semantics 3."""


def c_rem(a: int, b: int) -> int:
    """C's truncating remainder (Python's % floors)."""
    r = abs(a) % abs(b)
    return -r if a < 0 else r


def clamp(i: int, size: int) -> int:
    return min(max(i, 0), size - 1)


def mirror(i: int, size: int) -> int:
    if i < 0:
        i = -1 - i
    if i >= size:
        q, r = divmod(i, size)
        i = r if q % 2 == 0 else size - 1 - r
    return i


def wrap(i: int, size: int) -> int:
    if i < 0:
        return (size - 1) + c_rem(i + 1, size)
    return i % size if i >= size else i


def test_examples_from_the_reference():
    assert [mirror(i, 4) for i in (-1, -2, 4, 5, 8)] == [0, 1, 3, 2, 0]
    assert [wrap(i, 4) for i in (-1, -4, -5, 4, 9)] == [3, 0, 3, 0, 1]


def test_index_functions_match_python(builds, run, precision):
    proc = run(builds.exe("test_border", precision), "table")
    assert proc.returncode == 0, proc.stderr
    rows = [tuple(map(int, line.split())) for line in proc.stdout.splitlines()]
    assert len(rows) == 6 * 51
    for size, i, c, m, w in rows:
        assert (c, m, w) == (clamp(i, size), mirror(i, size), wrap(i, size)), (size, i)
