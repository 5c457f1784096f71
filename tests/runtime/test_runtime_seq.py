"""dcc_seq_load (dynamic-sequence inputs) against pynrrd and numpy.

Files are written with pynrrd (or by hand, for headers pynrrd does not
produce) and loaded by runtime/tests/test_seq.c in its probe mode, which
prints n, ncomp and every value. The oracle: the values are the array in
Fortran order (component fastest, then element), converted to dcc_real for
real sequences, and exact integers for int sequences. Three builds: float
and double reals with 32-bit ints, and "long" (float reals, 64-bit ints).
"""

from __future__ import annotations

import gzip
import subprocess
from pathlib import Path

import nrrd
import numpy as np
import pytest

CONFIGS = ("float", "double", "long")
REAL = {"float": np.float32, "double": np.float64, "long": np.float32}
INT_BITS = {"float": 32, "double": 32, "long": 64}
RNG = np.random.default_rng(20240917)


@pytest.fixture(params=CONFIGS)
def config(request) -> str:
    return request.param


def parse(proc: subprocess.CompletedProcess | subprocess.CompletedProcess[bytes]):
    out = proc.stdout if isinstance(proc.stdout, str) else proc.stdout.decode()
    if proc.returncode == 3:
        assert out.startswith("error ") and out.count("\n") == 1, out
        return out[len("error ") : -1]
    assert proc.returncode == 0, out + str(proc.stderr)
    head, data = out.splitlines()
    h = head.split()  # n N ncomp C kind K
    assert h[0] == "n" and h[2] == "ncomp" and h[4] == "kind"
    kind = h[5]
    values = data.split()[1:]
    assert data.split()[0] == "data"
    return {
        "n": int(h[1]),
        "ncomp": int(h[3]),
        "kind": kind,
        "data": [int(v) for v in values] if kind == "int" else [float(v) for v in values],
    }


def load(builds, run, config, path, ncomp, kind, name="seq"):
    """Loads path as a sequence; returns a dict, or the one-line error."""
    exe = builds.exe("test_seq", config)
    return parse(run(exe, str(ncomp), kind, str(path), name))


def load_stdin(builds, config, payload: bytes, ncomp, kind, name="seq"):
    exe = builds.exe("test_seq", config)
    proc = subprocess.run(
        [str(exe), str(ncomp), kind, "-", name],
        input=payload,
        capture_output=True,
        timeout=60,
        check=False,
    )
    return parse(proc)


def expect_reals(got, data, config, ncomp):
    want = np.asarray(data).ravel(order="F").astype(REAL[config]).astype(np.float64)
    assert isinstance(got, dict), got
    assert got["kind"] == "real" and got["ncomp"] == ncomp
    assert got["n"] * ncomp == want.size
    np.testing.assert_array_equal(np.array(got["data"], dtype=np.float64), want)


def expect_ints(got, data, ncomp):
    want = [int(v) for v in np.asarray(data).ravel(order="F")]
    assert isinstance(got, dict), got
    assert got["kind"] == "int" and got["ncomp"] == ncomp
    assert got["n"] * ncomp == len(want)
    assert got["data"] == want


def samples(dtype, shape, lo=None, hi=None):
    dtype = np.dtype(dtype)
    native = dtype.newbyteorder("=")
    if dtype.kind == "f":
        return RNG.normal(0, 100, shape).astype(dtype)
    info = np.iinfo(native)
    lo = info.min if lo is None else max(lo, info.min)
    hi = info.max if hi is None else min(hi, info.max)
    return RNG.integers(lo, hi, shape, endpoint=True, dtype=native).astype(dtype)


def write_nrrd(path: Path, fields: list[str], payload: bytes = b"") -> Path:
    text = "\n".join(["NRRD0004", "# written by hand", *fields]) + "\n\n"
    path.write_bytes(text.encode() + payload)
    return path


NRRD_TYPES = {"i1": "int8", "u1": "uint8", "i2": "int16", "u2": "uint16", "i4": "int32",
              "u4": "uint32", "i8": "int64", "u8": "uint64"}


def write_ints(path: Path, data: np.ndarray, encoding: str) -> Path:
    """Writes integer samples; ascii by hand, since pynrrd formats 64-bit
    integers through doubles (2**53 + 1 becomes 9007199254740992)."""
    if encoding != "ascii":
        nrrd.write(str(path), data, {"encoding": encoding})
        return path
    text = " ".join(str(int(v)) for v in data.ravel(order="F"))
    return write_nrrd(
        path,
        [f"type: {NRRD_TYPES[data.dtype.str[1:]]}", f"dimension: {data.ndim}",
         "sizes: " + " ".join(map(str, data.shape)), "encoding: ascii"],
        text.encode() + b"\n",
    )


# ---- real sequences ----

ENCODED = [
    (enc, dtype, endian)
    for enc in ("raw", "ascii", "gzip")
    for dtype in ("float32", "float64", "int16", "uint8")
    for endian in ("<", ">")
    if not (enc == "ascii" and endian == ">")
]


@pytest.mark.parametrize("encoding,dtype,endian", ENCODED)
def test_vec3_real_sequence(builds, run, config, tmp_path, encoding, dtype, endian):
    data = samples(dtype, (3, 7)).astype(np.dtype(dtype).newbyteorder(endian))
    path = tmp_path / "ipos.nrrd"
    nrrd.write(str(path), data, {"encoding": encoding, "kinds": ["3-vector", "list"]})
    got = load(builds, run, config, path, 3, "real", "ipos")
    expect_reals(got, data, config, 3)
    assert got["n"] == 7
    # element i's components are [3i, 3i+1, 3i+2]
    assert got["data"][3 * 4 + 2] == float(REAL[config](data[2, 4]))


@pytest.mark.parametrize("kinds", [None, ["none", "none"], ["vector", "domain"]])
def test_any_axis_kinds(builds, run, config, tmp_path, kinds):
    data = samples("float64", (9, 4))  # mat3 elements
    path = tmp_path / "m.nrrd"
    header = {"encoding": "raw"} if kinds is None else {"encoding": "raw", "kinds": kinds}
    nrrd.write(str(path), data, header)
    expect_reals(load(builds, run, config, path, 9, "real"), data, config, 9)


@pytest.mark.parametrize("shape", [(6,), (1, 6)])
def test_scalar_real_sequence(builds, run, config, tmp_path, shape):
    data = samples("float64", shape)
    path = tmp_path / "r.nrrd"
    nrrd.write(str(path), data, {"encoding": "gzip"})
    got = load(builds, run, config, path, 1, "real")
    expect_reals(got, data, config, 1)
    assert got["n"] == 6


def test_real_sequence_of_large_ints_is_converted(builds, run, config, tmp_path):
    data = np.array([2**24 + 1, -(2**31), 2**31 - 1, 3], dtype=np.int32)
    path = tmp_path / "r.nrrd"
    nrrd.write(str(path), data, {"encoding": "raw"})
    expect_reals(load(builds, run, config, path, 1, "real"), data, config, 1)


@pytest.mark.parametrize("encoding", ["raw", "gzip"])
def test_detached_header(builds, run, config, tmp_path, encoding):
    data = samples("<f4", (2, 5))
    path = tmp_path / "sub" / "s.nhdr"
    path.parent.mkdir()
    nrrd.write(str(path), data, {"encoding": encoding}, detached_header=True)
    expect_reals(load(builds, run, config, path, 2, "real"), data, config, 2)


def test_hex_encoding_and_byte_skip(builds, run, config, tmp_path):
    data = samples(">f8", (4,))
    path = write_nrrd(
        tmp_path / "h.nrrd",
        ["type: double", "dimension: 1", "sizes: 4", "endian: big", "encoding: hex",
         "byte skip: 2"],
        b"zz" + data.tobytes().hex().encode(),
    )
    expect_reals(load(builds, run, config, path, 1, "real"), data, config, 1)


# ---- int sequences: exact ----

INT_TYPES = ["int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64"]


@pytest.mark.parametrize("dtype", INT_TYPES)
@pytest.mark.parametrize("encoding", ["raw", "ascii", "gzip"])
def test_scalar_int_sequence(builds, run, config, tmp_path, dtype, encoding):
    bits = INT_BITS[config]
    data = samples(dtype, (11,), lo=-(2 ** (bits - 1)), hi=2 ** (bits - 1) - 1)
    data = data.astype(np.dtype(dtype).newbyteorder(">"))
    path = write_ints(tmp_path / "edges.nrrd", data, encoding)
    expect_ints(load(builds, run, config, path, 1, "int", "edg"), data, 1)


@pytest.mark.parametrize("encoding", ["raw", "ascii", "gzip"])
def test_ints_above_2_24_are_exact(builds, run, config, tmp_path, encoding):
    data = np.array(
        [[2**24 + 1, -(2**24) - 1], [2**31 - 1, -(2**31)], [16777219, 123456789]],
        dtype=np.int32,
    ).T  # 2 values per element, 3 elements
    path = write_ints(tmp_path / "i.nrrd", data, encoding)
    got = load(builds, run, config, path, 2, "int")
    expect_ints(got, data, 2)
    assert got["data"][0] == 16777217  # float would round this to 16777216


@pytest.mark.parametrize("encoding", ["raw", "ascii", "gzip"])
def test_int64_sequence(builds, run, config, tmp_path, encoding):
    data = np.array([2**53 + 1, -(2**63), 2**63 - 1, 5], dtype=np.int64)
    path = write_ints(tmp_path / "i.nrrd", data, encoding)
    got = load(builds, run, config, path, 1, "int", "edg")
    if INT_BITS[config] == 64:
        expect_ints(got, data, 1)
    else:
        assert got == (
            f"input 'edg': '{path}' has value 9007199254740993 at element 0, "
            "outside the range of int (32-bit)"
        )


def test_uint64_above_int64_is_out_of_range(builds, run, config, tmp_path):
    data = np.array([1, 2**64 - 1], dtype=np.uint64)
    path = tmp_path / "u.nrrd"
    nrrd.write(str(path), data, {"encoding": "raw"})
    got = load(builds, run, config, path, 1, "int")
    assert "has value 18446744073709551615 at element 1, outside the range of int" in got


@pytest.mark.parametrize("dtype", ["float32", "float64"])
def test_integral_floats_in_int_sequence(builds, run, config, tmp_path, dtype):
    data = np.array([[0.0, -3.0, 2.0**24], [7.0, -0.0, 1e6]], dtype=dtype).T
    path = tmp_path / "f.nrrd"
    nrrd.write(str(path), data, {"encoding": "raw"})
    expect_ints(load(builds, run, config, path, 3, "int"), data.astype(np.int64), 3)


def test_int_range_edges_from_doubles(builds, run, config, tmp_path):
    bits = INT_BITS[config]
    inside = [-(2.0 ** (bits - 1)), 2.0**31 - 1 if bits == 32 else 2.0**62]
    path = tmp_path / "f.nrrd"
    nrrd.write(str(path), np.array(inside), {"encoding": "raw"})
    expect_ints(load(builds, run, config, path, 1, "int"), np.array(inside, np.int64), 1)
    nrrd.write(str(path), np.array([1.0, 2.0 ** (bits - 1)]), {"encoding": "raw"})
    msg = load(builds, run, config, path, 1, "int", "edg")
    assert msg.startswith(f"input 'edg': '{path}' has value ")
    assert msg.endswith(f" at element 1, outside the range of int ({bits}-bit)")


# ---- stdin ----


@pytest.mark.parametrize("encoding", ["raw", "ascii", "gzip"])
def test_stdin(builds, config, tmp_path, encoding):
    data = samples("<f4", (3, 5))
    path = tmp_path / "s.nrrd"
    nrrd.write(str(path), data, {"encoding": encoding, "kinds": ["3-vector", "list"]})
    got = load_stdin(builds, config, path.read_bytes(), 3, "real")
    expect_reals(got, data, config, 3)
    ints = np.array([2**24 + 3, -1, 0], dtype="<i4")
    write_ints(path, ints, encoding)
    expect_ints(load_stdin(builds, config, path.read_bytes(), 1, "int"), ints, 1)


def test_stdin_errors_name_dash(builds, config):
    assert (
        load_stdin(builds, config, b"", 1, "int", "edg")
        == "input 'edg': '-' is not a NRRD file (no NRRD000x magic)"
    )
    payload = b"NRRD0004\ntype: int\ndimension: 1\nsizes: 2\nencoding: ascii\n\n1 2.5\n"
    assert "'-' has ascii value 1 '2.5' that is not an integer" in load_stdin(
        builds, config, payload, 1, "int"
    )


# ---- empty sequences ----

EMPTY = [
    ("sizes: 3 0", 3, ["kinds: 3-vector list"], "raw"),
    ("sizes: 0", 1, [], "ascii"),
    ("sizes: 0", 1, [], "gzip"),
    ("sizes: 1 0", 1, [], "raw"),
    ("sizes: 9 0", 9, [], "hex"),
]


@pytest.mark.parametrize("sizes,ncomp,extra,encoding", EMPTY)
@pytest.mark.parametrize("kind", ["real", "int"])
def test_empty_sequence(builds, run, config, tmp_path, sizes, ncomp, extra, encoding, kind):
    dim = len(sizes.split()) - 1
    path = write_nrrd(
        tmp_path / "e.nrrd",
        ["type: float", f"dimension: {dim}", sizes, "endian: little",
         f"encoding: {encoding}", *extra],
    )
    got = load(builds, run, config, path, ncomp, kind)
    assert got == {"n": 0, "ncomp": ncomp, "kind": kind, "data": []}


def test_empty_sequence_from_pynrrd(builds, run, config, tmp_path):
    path = tmp_path / "e.nrrd"
    nrrd.write(str(path), np.zeros((3, 0), dtype=np.float32), {"encoding": "raw"})
    assert load(builds, run, config, path, 3, "real")["n"] == 0


def test_images_still_reject_empty_axes(builds, run, tmp_path):
    path = write_nrrd(
        tmp_path / "e.nrrd",
        ["type: float", "dimension: 1", "sizes: 0", "endian: little", "encoding: raw"],
    )
    proc = run(builds.exe("nrrd_probe", "float"), "1", "1", str(path), "img")
    assert proc.returncode == 3
    assert proc.stdout == (
        f"error input 'img': '{path}' has a bad 'sizes' field '0': "
        "axis 0 size must be a positive integer\n"
    )


def test_negative_size_is_still_rejected(builds, run, tmp_path):
    path = write_nrrd(
        tmp_path / "e.nrrd",
        ["type: float", "dimension: 2", "sizes: 3 -1", "endian: little", "encoding: raw"],
    )
    msg = load(builds, run, "float", path, 3, "real")
    assert "axis 1 size must be a non-negative integer" in msg


# ---- errors: one line naming input, file and problem ----


def test_missing_file(builds, run, config, tmp_path):
    path = tmp_path / "nowhere.nrrd"
    assert (
        load(builds, run, config, path, 3, "real", "ipos")
        == f"input 'ipos': cannot open '{path}': No such file or directory"
    )


@pytest.mark.parametrize(
    "space",
    [
        {"space": "right-anterior-superior"},
        {"space dimension": 2},
        {
            "space": "left-posterior-superior",
            "space directions": np.array([[np.nan] * 3, [1.0, 0, 0]]),
            "space origin": np.zeros(3),
        },
    ],
    ids=["space", "space dimension", "directions and origin"],
)
def test_space_fields_are_rejected(builds, run, config, tmp_path, space):
    path = tmp_path / "s.nrrd"
    nrrd.write(str(path), samples("float32", (3, 4)), {"encoding": "raw", **space})
    msg = load(builds, run, config, path, 3, "real", "ipos")
    dim = 2 if "space dimension" in space else 3
    assert msg == (
        f"input 'ipos': '{path}' has space dimension {dim}, but a sequence must have none "
        "(no 'space', 'space dimension', 'space directions' or 'space origin' field)"
    )


def test_wrong_component_count(builds, run, config, tmp_path):
    path = tmp_path / "v.nrrd"
    nrrd.write(str(path), samples("float32", (2, 5)), {"encoding": "raw"})
    assert load(builds, run, config, path, 3, "real", "ipos") == (
        f"input 'ipos': '{path}' has 2 values per element (axis 0), expected 3"
    )
    assert "has 2 values per element (axis 0), expected 1" in load(
        builds, run, config, path, 1, "int"
    )


def test_wrong_dimension(builds, run, config, tmp_path):
    path = tmp_path / "v.nrrd"
    nrrd.write(str(path), samples("float32", (6,)), {"encoding": "raw"})
    assert load(builds, run, config, path, 3, "real", "ipos") == (
        f"input 'ipos': '{path}' has dimension 1, expected 2 "
        "(axis 0: the 3 values of each element, axis 1: the elements)"
    )
    nrrd.write(str(path), samples("float32", (3, 2, 2)), {"encoding": "raw"})
    assert load(builds, run, config, path, 3, "real") == (
        f"input 'seq': '{path}' has dimension 3, expected 2 "
        "(axis 0: the 3 values of each element, axis 1: the elements)"
    )
    assert load(builds, run, config, path, 1, "int") == (
        f"input 'seq': '{path}' has dimension 3, expected 1 or 2 (a sequence of scalars)"
    )


@pytest.mark.parametrize("dtype", ["float32", "float64"])
def test_non_integral_value_in_int_sequence(builds, run, config, tmp_path, dtype):
    data = np.array([[1, 2, 3], [4, 5.5, 6]], dtype=dtype).T  # element 1, component 1
    path = tmp_path / "f.nrrd"
    nrrd.write(str(path), data, {"encoding": "gzip"})
    assert load(builds, run, config, path, 3, "int", "edg") == (
        f"input 'edg': '{path}' has non-integer value 5.5 at element 1 component 1 "
        "(an int sequence needs integral values)"
    )
    nrrd.write(str(path), np.array([0.0, np.inf], dtype=dtype), {"encoding": "raw"})
    assert "has non-integer value inf at element 1 " in load(
        builds, run, config, path, 1, "int"
    )


def test_ascii_int_file_values_checked(builds, run, config, tmp_path):
    path = write_nrrd(
        tmp_path / "a.nrrd",
        ["type: uint8", "dimension: 1", "sizes: 3", "encoding: ascii"],
        b"1 256 3",
    )
    assert load(builds, run, config, path, 1, "int") == (
        f"input 'seq': '{path}' has ascii value 1 '256' out of range for type uint8"
    )
    path = write_nrrd(
        tmp_path / "a.nrrd",
        ["type: short", "dimension: 1", "sizes: 3", "encoding: ascii"],
        b"1e2, -7.0, +12",
    )
    expect_ints(load(builds, run, config, path, 1, "int"), [100, -7, 12], 1)


def test_too_many_elements(builds, run, config, tmp_path):
    path = write_nrrd(
        tmp_path / "big.nrrd",
        ["type: uchar", "dimension: 2", "sizes: 1 4294967295", "encoding: raw"],
    )
    assert load(builds, run, config, path, 1, "int") == (
        f"input 'seq': '{path}' has 4294967295 elements, more than a sequence can hold "
        "(4294967294)"
    )


def test_truncated_and_corrupt_data(builds, run, config, tmp_path):
    path = tmp_path / "t.nrrd"
    nrrd.write(str(path), samples("<f4", (3, 4)), {"encoding": "raw"})
    path.write_bytes(path.read_bytes()[:-5])
    assert load(builds, run, config, path, 3, "real").startswith(
        f"input 'seq': '{path}' has truncated data: expected 12 values, got 10"
    )
    path = write_nrrd(
        tmp_path / "g.nrrd",
        ["type: int", "dimension: 1", "sizes: 2", "endian: little", "encoding: gzip"],
        gzip.compress(b"\1\0\0\0")[:-3] + b"garbage",
    )
    msg = load(builds, run, config, path, 1, "int")
    assert msg.startswith(f"input 'seq': '{path}' has ")


def test_self_test_in_long_build(builds, run):
    proc = run(builds.exe("test_seq", "long"))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "test_seq: ok" in proc.stdout
