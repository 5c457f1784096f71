"""dcc_nrrd_write, read back with pynrrd (runtime/tests/nrrd_write_tool.c writes the files)."""

import nrrd
import numpy as np
import pytest

K = np.arange(64)
EXPECTED = {  # file: (numpy type, sizes fastest first, kinds or None, sample formula)
    "u8.nrrd": ("uint8", [5, 4], None, (37 * K) % 256),
    "i32.nrrd": ("int32", [3, 7], ["3-vector", "list"], 1000 * K - 5000),
    "i64.nrrd": ("int64", [2, 3, 4], ["2-vector", "space", "space"], (K - 10) * 2**40),
    "f32.nrrd": ("float32", [9, 2, 3], ["3D-matrix", "space", "space"], 0.25 * K - 1),
    "f64.nrrd": ("float64", [4, 6], ["2D-matrix", "???"], np.sin(K)),
}
NRRD_TYPES = {
    "uint8": "uint8",
    "int32": "int32",
    "int64": "int64",
    "float32": "float",
    "float64": "double",
}


@pytest.fixture
def written(builds, run, precision, tmp_path):
    proc = run(builds.exe("nrrd_write_tool", precision), str(tmp_path))
    assert proc.returncode == 0, proc.stderr
    return tmp_path


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_pynrrd_reads_back_data_and_header(written, name):
    dtype, sizes, kinds, formula = EXPECTED[name]
    data, header = nrrd.read(str(written / name), index_order="F")
    assert header["type"] == NRRD_TYPES[dtype]
    assert list(header["sizes"]) == sizes and header["dimension"] == len(sizes)
    assert header["encoding"] == "raw"
    assert header.get("kinds") == kinds
    assert data.dtype == np.dtype(dtype) and list(data.shape) == sizes
    count = int(np.prod(sizes))
    np.testing.assert_array_equal(data.ravel(order="F"), formula[:count].astype(dtype))


def test_raw_little_endian_layout(written):
    raw = (written / "i32.nrrd").read_bytes()
    header, _, payload = raw.partition(b"\n\n")
    assert header.startswith(b"NRRD0004\n")
    assert b"\nendian: little" in header and b"\nencoding: raw" in header
    assert payload == (1000 * K[:21] - 5000).astype("<i4").tobytes()


def test_no_temporary_files_left(written):
    assert sorted(p.name for p in written.iterdir()) == sorted(EXPECTED)


def test_unwritable_directory_leaves_nothing(builds, run, tmp_path):
    target = tmp_path / "missing"
    proc = run(builds.exe("nrrd_write_tool", "float"), str(target))
    assert proc.returncode == 1
    first = proc.stderr.splitlines()[0]
    assert first == f"cannot write '{target}/u8.nrrd': No such file or directory"
    assert list(tmp_path.iterdir()) == []
