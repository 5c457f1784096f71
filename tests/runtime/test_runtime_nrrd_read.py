"""dcc_image_load against pynrrd and numpy (reference-semantics 4).

Files are written with pynrrd (or by hand, for header features pynrrd does
not produce) and loaded by runtime/tests/nrrd_probe.c, which prints the
samples and the world-to-index transform. The oracle: samples are the array
in Fortran order (component fastest) converted to the real type; the
transform is M = inv(A), t = -M o with A's columns the space directions.
"""

from __future__ import annotations

import gzip
from pathlib import Path

import nrrd
import numpy as np
import pytest

REAL = {"float": np.float32, "double": np.float64}
RTOL = {"float": 2e-6, "double": 1e-13}
RNG = np.random.default_rng(20240611)


def probe(builds, run, precision, path, dim, ncomp, name="img"):
    """Loads path with the C loader; returns a dict, or the error line."""
    proc = run(
        builds.exe("nrrd_probe", precision), str(dim), str(ncomp), str(path), name
    )
    if proc.returncode == 3:
        assert proc.stdout.startswith("error ") and proc.stdout.count("\n") == 1
        return proc.stdout[len("error ") : -1]
    assert proc.returncode == 0, proc.stdout + proc.stderr
    rows = {line.split()[0]: line.split()[1:] for line in proc.stdout.splitlines()}
    head = rows["dim"]  # D ncomp C size X Y Z
    return {
        "dim": int(head[0]),
        "ncomp": int(head[2]),
        "size": [int(x) for x in head[4:7]],
        "M": np.array(rows["M"], float).reshape(3, 3),
        "t": np.array(rows["t"], float),
        "MT": np.array(rows["MT"], float).reshape(3, 3),
        "data": np.array(rows["data"], float),
    }


def expected_transform(A, origin):
    """M = A^-1 and t = -A^-1 o, padded to 3x3 storage (identity outside)."""
    d = A.shape[0]
    M, t = np.eye(3), np.zeros(3)
    M[:d, :d] = np.linalg.inv(A)
    t[:d] = -M[:d, :d] @ origin
    return M, t


def assert_transform(got, A, origin, precision):
    M, t = expected_transform(np.asarray(A, float), np.asarray(origin, float))
    scale = max(1.0, np.abs(M).max(), np.abs(t).max())
    np.testing.assert_allclose(got["M"], M, rtol=0, atol=RTOL[precision] * scale)
    np.testing.assert_allclose(got["t"], t, rtol=0, atol=RTOL[precision] * scale)
    np.testing.assert_array_equal(got["MT"], got["M"].T)


def assert_samples(got, data, precision):
    want = np.asarray(data).ravel(order="F").astype(REAL[precision])
    np.testing.assert_array_equal(got["data"], want.astype(np.float64))


def random_frame(d):
    """A well-conditioned, non-axis-aligned direction matrix and an origin."""
    A = np.eye(d) * RNG.uniform(0.5, 2.0, d) + RNG.uniform(-0.3, 0.3, (d, d))
    return A, RNG.uniform(-10, 10, d)


def random_samples(dtype, shape):
    dtype = np.dtype(dtype)
    native = dtype.newbyteorder("=")
    if dtype.kind == "f":
        return RNG.normal(0, 100, shape).astype(dtype)
    info = np.iinfo(native)
    return RNG.integers(info.min, info.max, shape, endpoint=True, dtype=native).astype(
        dtype
    )


# ---- pynrrd-written files ----

# ascii data has no byte order, so it is written little-endian only
VOLUME_CASES = [
    (enc, dtype, endian)
    for enc in ("raw", "ascii", "gzip")
    for dtype in ("uint8", "int16", "float32", "float64")
    for endian in ("<", ">")
    if not (enc == "ascii" and endian == ">")
]


@pytest.mark.parametrize("encoding,dtype,endian", VOLUME_CASES)
def test_oblique_scalar_volume(
    builds, run, precision, tmp_path, encoding, dtype, endian
):
    data = random_samples(dtype, (4, 3, 5)).astype(np.dtype(dtype).newbyteorder(endian))
    A, o = random_frame(3)
    path = tmp_path / "vol.nrrd"
    nrrd.write(
        str(path),
        data,
        {
            "encoding": encoding,
            "space": "right-anterior-superior",
            "space directions": A.T,
            "space origin": o,
        },
    )
    got = probe(builds, run, precision, path, 3, 1)
    assert got["dim"] == 3 and got["ncomp"] == 1 and got["size"] == [4, 3, 5]
    assert_samples(got, data, precision)
    assert_transform(got, A, o, precision)


@pytest.mark.parametrize("encoding", ["raw", "gzip"])
def test_vector_volume_component_axis_first(builds, run, precision, tmp_path, encoding):
    data = random_samples("float32", (3, 4, 2, 3))
    A, o = random_frame(3)
    directions = np.vstack([np.full(3, np.nan), A.T])
    path = tmp_path / "vec.nrrd"
    nrrd.write(
        str(path),
        data,
        {
            "encoding": encoding,
            "space": "left-posterior-superior",
            "kinds": ["3-vector", "space", "space", "space"],
            "space directions": directions,
            "space origin": o,
        },
    )
    got = probe(builds, run, precision, path, 3, 3)
    assert got["ncomp"] == 3 and got["size"] == [4, 2, 3]
    assert_samples(got, data, precision)
    assert_transform(got, A, o, precision)
    # sample (c, x, y, z) sits at c + 3*(x + 4*(y + 2*z))
    assert got["data"][1 + 3 * (2 + 4 * (1 + 2 * 2))] == REAL[precision](
        data[1, 2, 1, 2]
    )


def test_matrix_image_2d(builds, run, precision, tmp_path):
    data = random_samples("float64", (4, 5, 6))
    A, o = random_frame(2)
    path = tmp_path / "mat.nrrd"
    nrrd.write(
        str(path),
        data,
        {
            "encoding": "raw",
            "space dimension": 2,
            "kinds": ["2D-matrix", "space", "space"],
            "space directions": np.vstack([np.full(2, np.nan), A.T]),
            "space origin": o,
        },
    )
    got = probe(builds, run, precision, path, 2, 4)
    assert got["dim"] == 2 and got["ncomp"] == 4 and got["size"] == [5, 6, 1]
    assert_samples(got, data, precision)
    assert_transform(got, A, o, precision)


def test_one_dimensional_big_endian(builds, run, precision, tmp_path):
    data = random_samples(">f8", (7,))
    path = tmp_path / "line.nrrd"
    nrrd.write(
        str(path),
        data,
        {
            "encoding": "raw",
            "space dimension": 1,
            "space directions": np.array([[2.5]]),
            "space origin": np.array([1.0]),
        },
    )
    got = probe(builds, run, precision, path, 1, 1)
    assert got["size"] == [7, 1, 1]
    assert_samples(got, data, precision)
    assert got["M"][0, 0] == pytest.approx(0.4, rel=RTOL[precision])
    assert got["t"][0] == pytest.approx(-0.4, rel=RTOL[precision])


@pytest.mark.parametrize("encoding", ["raw", "gzip"])
def test_detached_header(builds, run, precision, tmp_path, encoding):
    data = random_samples("int16", (3, 5, 4, 2))
    path = tmp_path / "sub" / "vol.nhdr"
    path.parent.mkdir()
    nrrd.write(
        str(path),
        data,
        {"encoding": encoding, "kinds": ["RGB-color", "space", "space", "space"]},
        detached_header=True,
    )
    assert len(list(path.parent.iterdir())) == 2
    got = probe(builds, run, precision, path, 3, 3)
    assert got["size"] == [5, 4, 2]
    assert_samples(got, data, precision)
    assert_transform(got, np.eye(3), np.zeros(3), precision)


def test_spacings_without_space(builds, run, precision, tmp_path):
    data = random_samples("uint8", (3, 4))
    path = tmp_path / "sp.nrrd"
    nrrd.write(str(path), data, {"encoding": "raw", "spacings": [0.5, 4.0]})
    got = probe(builds, run, precision, path, 2, 1)
    assert_samples(got, data, precision)
    assert_transform(got, np.diag([0.5, 4.0]), np.zeros(2), precision)


@pytest.mark.parametrize("center", ["cell", "node", None])
def test_axis_mins_and_maxs(builds, run, precision, tmp_path, center):
    """Node: origin min, spacing (max-min)/(N-1); cell/unknown: min + (max-min)/2N, (max-min)/N."""
    sizes, lo, hi = np.array([4, 6]), np.array([-1.0, 2.0]), np.array([3.0, 5.0])
    header = {"encoding": "raw", "axis mins": lo, "axis maxs": hi}
    if center:
        header["centerings"] = [center, center]
    path = tmp_path / "mm.nrrd"
    nrrd.write(str(path), random_samples("float32", tuple(sizes)), header)
    if center == "node":
        spacing, origin = (hi - lo) / (sizes - 1), lo
    else:
        spacing, origin = (hi - lo) / sizes, lo + (hi - lo) / (2 * sizes)
    assert_transform(
        probe(builds, run, precision, path, 2, 1), np.diag(spacing), origin, precision
    )


# ---- hand-written headers ----


def write_nrrd(
    path: Path, fields: list[str], payload: bytes, magic="NRRD0004", eol="\n"
):
    text = eol.join([magic, "# written by hand", *fields]) + eol + eol
    path.write_bytes(text.encode() + payload)
    return path


INT_TYPES = [
    ("signed char", "i1"),
    ("unsigned short", "u2"),
    ("int", "i4"),
    ("uint32", "u4"),
    ("long long", "i8"),
    ("unsigned long long int", "u8"),
    ("short", "i2"),
    ("uchar", "u1"),
]


@pytest.mark.parametrize("type_name,code", INT_TYPES)
@pytest.mark.parametrize("endian", ["little", "big"])
def test_integer_types_with_byte_skip(
    builds, run, precision, tmp_path, type_name, code, endian
):
    dtype = np.dtype(code).newbyteorder("<" if endian == "little" else ">")
    data = random_samples(dtype, (5, 2))
    path = write_nrrd(
        tmp_path / "i.nrrd",
        [
            f"type: {type_name}",
            "dimension: 2",
            "sizes: 5 2",
            f"endian: {endian}",
            "encoding: raw",
            "byte skip: 3",
        ],
        b"xyz" + data.tobytes(order="F"),
    )
    got = probe(builds, run, precision, path, 2, 1)
    assert_samples(got, data, precision)


def test_byte_skip_minus_one_line_skip_and_crlf(builds, run, precision, tmp_path):
    data = random_samples("<f4", (3, 3))
    path = write_nrrd(
        tmp_path / "a.nrrd",
        [
            "type: float",
            "dimension: 2",
            "sizes: 3 3",
            "endian: little",
            "encoding: raw",
            "line skip: 2",
            "byte skip: -1",
            "content:=key value pair",
            "space dimension: 2",
            "space directions: (2,0) none",
            "space origin: (1, 1)",
        ],
        b"junk line\nmore junk\n" + b"\x01\x02" + data.tobytes(order="F"),
        eol="\r\n",
    )
    got = probe(builds, run, precision, path, 2, 1)
    assert_samples(got, data, precision)
    # a "none" direction on a space axis is the unit vector along its own axis
    assert_transform(
        got, np.array([[2.0, 0.0], [0.0, 1.0]]), np.array([1.0, 1.0]), precision
    )


def test_detached_absolute_path_and_unknown_origin(builds, run, precision, tmp_path):
    data = random_samples(">f8", (2, 3))
    (tmp_path / "elsewhere").mkdir()
    raw = tmp_path / "elsewhere" / "payload.bin"
    raw.write_bytes(data.tobytes(order="F"))
    path = write_nrrd(
        tmp_path / "d.nhdr",
        [
            "type: double",
            "dimension: 2",
            "sizes: 2 3",
            "endian: big",
            "encoding: raw",
            "space dimension: 2",
            "space directions: (0,3) (0.5,0)",
            "space origin: (nan, nan)",
            f"data file: {raw}",
        ],
        b"",
    )
    got = probe(builds, run, precision, path, 2, 1)
    assert_samples(got, data, precision)
    # an all-NaN origin is teem's "unknown": it becomes 0
    assert_transform(got, np.array([[0.0, 0.5], [3.0, 0.0]]), np.zeros(2), precision)


def test_hex_and_ascii_with_commas(builds, run, precision, tmp_path):
    data = random_samples(">u2", (2, 2, 2))
    hexed = data.tobytes(order="F").hex()
    hexed = "\n".join(hexed[i : i + 6] for i in range(0, len(hexed), 6)).encode()
    path = write_nrrd(
        tmp_path / "h.nrrd",
        [
            "type: ushort",
            "dimension: 3",
            "sizes: 2 2 2",
            "endian: big",
            "encoding: hex",
        ],
        hexed,
        magic="NRRD0001",
    )
    assert_samples(probe(builds, run, precision, path, 3, 1), data, precision)
    values = [0.5, -1.25, 3e-3, 7.0]
    path = write_nrrd(
        tmp_path / "t.nrrd",
        ["type: double", "dimension: 1", "sizes: 4", "encoding: text"],
        b"0.5, -1.25,\n 3e-3 \t7",
    )
    assert_samples(
        probe(builds, run, precision, path, 1, 1), np.array(values), precision
    )


def test_gzip_concatenated_members_and_byte_skip(builds, run, precision, tmp_path):
    data = random_samples("<i4", (6, 4))
    raw = b"HDRX" + data.tobytes(order="F")
    payload = gzip.compress(raw[:41]) + gzip.compress(raw[41:])
    path = write_nrrd(
        tmp_path / "g.nrrd",
        [
            "type: int32",
            "dimension: 2",
            "sizes: 6 4",
            "endian: little",
            "encoding: gz",
            "byte skip: 4",
        ],
        payload,
    )
    assert_samples(probe(builds, run, precision, path, 2, 1), data, precision)


# ---- errors: one line naming input, file and problem ----


def test_missing_file_message(builds, run, precision, tmp_path):
    path = tmp_path / "x.nrrd"
    msg = probe(builds, run, precision, path, 3, 1, name="vol")
    assert msg == f"input 'vol': cannot open '{path}': No such file or directory"


def test_wrong_dimension_and_components(builds, run, precision, tmp_path):
    path = tmp_path / "x.nrrd"
    nrrd.write(
        str(path),
        random_samples("float32", (3, 4, 5)),
        {"kinds": ["3-vector", "space", "space"]},
    )
    assert (
        probe(builds, run, precision, path, 3, 3, "vol")
        == f"input 'vol': '{path}' has dimension 2, expected 3"
    )
    assert (
        probe(builds, run, precision, path, 2, 1, "vol")
        == f"input 'vol': '{path}' has 3 values per voxel, expected 1"
    )
    sym = tmp_path / "sym.nrrd"
    nrrd.write(
        str(sym),
        random_samples("float32", (6, 2, 2, 2)),
        {"kinds": ["3D-symmetric-matrix", "space", "space", "space"]},
    )
    assert (
        probe(builds, run, precision, sym, 3, 9)
        == f"input 'img': '{sym}' has 6 values per voxel, expected 9"
    )


def test_component_axis_without_kind_counts_as_space(builds, run, precision, tmp_path):
    path = tmp_path / "x.nrrd"
    nrrd.write(str(path), random_samples("float32", (3, 4, 5, 6)))
    msg = probe(builds, run, precision, path, 3, 3)
    assert msg.startswith(
        f"input 'img': '{path}' has dimension 4, expected 3 (axis 0 needs a vector"
    )


@pytest.mark.parametrize("encoding,cut", [("raw", 7), ("gzip", 30), ("ascii", 3)])
def test_truncated_data(builds, run, precision, tmp_path, encoding, cut):
    path = tmp_path / "x.nrrd"
    data = (
        random_samples("<f4", (4, 4, 4))
        if encoding != "ascii"
        else np.arange(64, dtype=np.float32).reshape(4, 4, 4)
    )
    nrrd.write(str(path), data, {"encoding": encoding})
    whole = path.read_bytes()
    path.write_bytes(whole[:-cut])
    msg = probe(builds, run, precision, path, 3, 1)
    assert msg.startswith(
        f"input 'img': '{path}' has truncated data: expected 64 values, got "
    )
    got = int(msg.rsplit(" ", 1)[1])
    if encoding == "raw":
        assert got == (256 - cut) // 4
    else:
        assert 0 <= got < 64


def _header(*extra, sizes="2 2", dimension=2, type_="float", encoding="raw"):
    base = [
        f"type: {type_}",
        f"dimension: {dimension}",
        f"sizes: {sizes}",
        "endian: little",
        f"encoding: {encoding}",
    ]
    return base + list(extra)


BAD_HEADERS = [
    ("no magic", None, b"P5\n2 2\n255\n", "is not a NRRD file"),
    (
        "bad sizes",
        [
            "type: float",
            "dimension: 2",
            "sizes: 2 -3",
            "encoding: raw",
            "endian: little",
        ],
        b"",
        "bad 'sizes' field",
    ),
    (
        "sizes count",
        ["type: float", "dimension: 2", "sizes: 2", "encoding: raw", "endian: little"],
        b"",
        "expected 2 values",
    ),
    (
        "sizes before dimension",
        ["type: float", "sizes: 2 2", "dimension: 2"],
        b"",
        "'sizes' before 'dimension'",
    ),
    ("unknown type", _header(type_="quaternion"), b"", "bad 'type' field"),
    (
        "no sizes",
        ["type: float", "dimension: 2", "encoding: raw", "endian: little"],
        b"",
        "has no 'sizes' field",
    ),
    (
        "no endian",
        ["type: float", "dimension: 1", "sizes: 2", "encoding: raw"],
        b"\0" * 8,
        "no 'endian' field",
    ),
    ("bzip2", _header(encoding="bzip2"), b"", "bzip2 encoding is not supported"),
    ("bad byte skip", _header("byte skip: -2"), b"", "bad 'byte skip' field"),
    (
        "byte skip -1 gzip",
        _header("byte skip: -1", encoding="gzip"),
        b"",
        "needs raw encoding",
    ),
    ("repeated", _header("sizes: 2 2"), b"", "repeated 'sizes' field"),
    ("line skip past end", _header("line skip: 3"), b"one line\n", "fewer data lines"),
    (
        "directions before space",
        _header("space directions: (1,0) (0,1)"),
        b"",
        "before 'space'",
    ),
    (
        "bad direction",
        _header("space dimension: 2", "space directions: (1,0) (0,x)"),
        b"",
        "bad 'space directions'",
    ),
    (
        "singular",
        _header("space dimension: 2", "space directions: (1,2) (2,4)"),
        b"\0" * 16,
        "singular",
    ),
    (
        "list kind",
        _header("kinds: list space", sizes="2 2"),
        b"\0" * 16,
        "of kind 'list'",
    ),
    (
        "component not first",
        _header("kinds: space 2-vector"),
        b"\0" * 16,
        "only axis 0 may hold voxel components",
    ),
    ("kind size", _header("kinds: 3-vector space"), b"\0" * 16, "the kind needs 3"),
    ("unknown kind", _header("kinds: wibble space"), b"", "unknown kind"),
    (
        "space mismatch",
        _header("space: RAS"),
        b"\0" * 16,
        "space dimension 3 but 2 space axes",
    ),
    ("bad line", _header("this line has no colon"), b"", "bad header line"),
    ("multi-file", _header("data file: LIST"), b"", "multi-file data is not supported"),
    (
        "missing data file",
        _header("data file: nowhere.raw"),
        b"",
        "cannot open data file '",
    ),
    ("bad ascii", _header(encoding="ascii"), b"1 2 x 4", "bad ascii value at value 2"),
    ("bad hex", _header(encoding="hex"), b"0000zz", "bad hex digit"),
    (
        "corrupt gzip",
        _header(encoding="gzip"),
        b"\x1f\x8b\x08\x00garbage-garbage",
        "corrupt gzip data",
    ),
]


@pytest.mark.parametrize(
    "what,fields,payload,fragment", BAD_HEADERS, ids=[b[0] for b in BAD_HEADERS]
)
def test_bad_files_give_one_line_errors(
    builds, run, tmp_path, what, fields, payload, fragment
):
    path = tmp_path / "bad.nrrd"
    if fields is None:
        path.write_bytes(payload)
    else:
        write_nrrd(path, fields, payload)
    msg = probe(builds, run, "float", path, 2, 1, name="field")
    assert isinstance(msg, str), f"{what}: loaded without error"
    assert msg.startswith("input 'field': ") and fragment in msg, msg


def test_mutated_files_never_crash(builds, run, tmp_path):
    """Random header/data damage yields a clean load or a one-line error, never a crash."""
    rng = np.random.default_rng(99)
    seeds = []
    for encoding in ("raw", "ascii", "gzip"):
        path = tmp_path / f"seed-{encoding}.nrrd"
        nrrd.write(
            str(path),
            np.arange(24, dtype=np.float32).reshape(3, 2, 4),
            {
                "encoding": encoding,
                "kinds": ["3-vector", "space", "space"],
                "space dimension": 2,
                "space directions": np.array([[np.nan, np.nan], [1, 0.5], [0, 2]]),
                "space origin": np.array([1.0, 2.0]),
            },
        )
        seeds.append(path.read_bytes())
    inserts = [
        b" ",
        b"\n",
        b"-1",
        b"99999999999",
        b"(",
        b",",
        b"none",
        b"nan",
        b"\0",
        b": ",
        b"0",
    ]
    path = tmp_path / "mutant.nrrd"
    for trial in range(120):
        data = bytearray(seeds[trial % 3])
        for _ in range(rng.integers(1, 4)):
            i = int(rng.integers(0, len(data) + 1))
            choice = rng.integers(0, 4)
            if choice == 0 and i < len(data):
                data[i] = int(rng.integers(0, 256))
            elif choice == 1:
                del data[i:]
            elif choice == 2:
                data[i:i] = inserts[int(rng.integers(0, len(inserts)))]
            else:
                del data[i : i + int(rng.integers(1, 12))]
        path.write_bytes(bytes(data))
        proc = run(builds.exe("nrrd_probe", "float"), "2", "3", str(path))
        assert proc.returncode in (0, 3), (trial, proc.returncode, bytes(data[:300]))
        if proc.returncode == 3:
            assert (
                proc.stdout.startswith("error input 'img': ")
                and proc.stdout.count("\n") == 1
            )
