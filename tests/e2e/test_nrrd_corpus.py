"""Hostile volumes given to a program (issue 9): Fig. 2 built with
`--sanitize=address,undefined`, run on a corpus of broken and odd NRRD files.

Every broken file gets a one-line message on stderr naming the input (`-vol`), the
file and the problem; a nonzero exit; no output file; no sanitizer finding; and it
ends within the time limit (no hang).  Well-formed files with odd contents (NaN
and infinite samples) are valid data: the run succeeds, with no finding."""

from __future__ import annotations

import gzip
import subprocess

import numpy as np
import pytest

from tests.e2e.conftest import ROOT, dcc, sanitizer_findings

ARGS = "-camEye 4 6 6 -camDepth 3 -camFOV 12 -imgRes 8 -rayStep 0.05 -thick 0.03 -v0 0.3".split()
SHAPE = (6, 5, 4)                                  # x, y, z sizes


def header(**kw) -> str:
    f = {"type": "float", "dimension": "3", "sizes": " ".join(map(str, SHAPE)), "encoding": "raw",
         "endian": "little", "kinds": "space space space", "space_dimension": "3",
         "space_directions": "(0.2,0,0) (0,0.2,0) (0,0,0.2)", "space_origin": "(-0.5,-0.4,-0.3)", **kw}
    lines = ["NRRD0004"] + [f"{k.replace('_', ' ')}: {v}" for k, v in f.items() if v is not None]
    return "\n".join(lines) + "\n"


def data(n: int = int(np.prod(SHAPE)), dtype=np.float32) -> bytes:
    return np.linspace(0, 1, n).astype(dtype).tobytes()


RAW = data()
BROKEN = {
    "empty_file": b"",
    "not_nrrd": b"P6\n6 5\n255\n" + bytes(90),
    "magic_only": b"NRRD0004\n",
    "no_blank_line": header().encode()[:-1],
    "truncated_raw": header().encode() + b"\n" + RAW[:50],
    "one_sample_short": header().encode() + b"\n" + RAW[:-4],
    "zero_size": header(sizes="6 0 4").encode() + b"\n",
    "negative_size": header(sizes="6 -5 4").encode() + b"\n" + RAW,
    "size_not_a_number": header(sizes="6 five 4").encode() + b"\n" + RAW,
    "too_few_sizes": header(sizes="6 5").encode() + b"\n" + RAW,
    "too_many_sizes": header(sizes="6 5 4 2").encode() + b"\n" + RAW + RAW,
    "dimension_2": header(dimension="2", sizes="6 5", kinds="space space").encode() + b"\n" + RAW,
    "dimension_huge": header(dimension="99999").encode() + b"\n" + RAW,
    "dimension_zero": header(dimension="0").encode() + b"\n" + RAW,
    "sizes_overflow_64bit": header(sizes="4294967296 4294967296 4294967296").encode() + b"\n" + RAW,
    "sizes_petabytes": header(sizes="100000 100000 100000").encode() + b"\n" + RAW,
    "unknown_type": header(type="quaternion").encode() + b"\n" + RAW,
    "unknown_encoding": header(encoding="zstd").encode() + b"\n" + RAW,
    "gzip_garbage": header(encoding="gzip").encode() + b"\n" + b"\x1f\x8b\x08\x00garbage" * 10,
    "gzip_truncated": header(encoding="gzip").encode() + b"\n" + gzip.compress(RAW)[:40],
    "gzip_too_short": header(encoding="gzip").encode() + b"\n" + gzip.compress(RAW[:100]),
    "gzip_not_gzip": header(encoding="gzip").encode() + b"\n" + RAW,
    "hex_bad_digits": header(encoding="hex").encode() + b"\n" + b"zz" * 480,
    "hex_odd_length": header(encoding="hex").encode() + b"\n" + RAW.hex().encode()[:-1],
    "hex_short": header(encoding="hex").encode() + b"\n" + RAW.hex().encode()[:100],
    "ascii_garbage": header(encoding="ascii").encode() + b"\n" + b"1 2 three 4\n" * 40,
    "ascii_short": header(encoding="ascii").encode() + b"\n" + b"0.5 " * 20,
    "endian_unknown": header(endian="middle").encode() + b"\n" + RAW,
    "kinds_list": header(kinds="list space space").encode() + b"\n" + RAW,
    "vector_volume": header(dimension="4", sizes="3 6 5 4", kinds="3-vector space space space",
                            space_directions="none (0.2,0,0) (0,0.2,0) (0,0,0.2)").encode()
    + b"\n" + data(3 * int(np.prod(SHAPE))),
    "singular_directions": header(space_directions="(0.2,0,0) (0.4,0,0) (0,0,0.2)").encode() + b"\n" + RAW,
    "nan_directions": header(space_directions="(nan,0,0) (0,0.2,0) (0,0,0.2)").encode() + b"\n" + RAW,
    "inf_origin": header(space_origin="(inf,0,0)").encode() + b"\n" + RAW,
    "directions_malformed": header(space_directions="(0.2,0,0) (0,0.2 (0,0,0.2)").encode() + b"\n" + RAW,
    "detached_missing": header(data_file="nowhere.raw").encode() + b"\n",
    "detached_directory": header(data_file=".").encode() + b"\n",
    "detached_short": header(data_file="short.raw").encode() + b"\n",
    "binary_garbage": bytes(range(256)) * 8,
}
VALID = {
    "long_comment": header().encode() + b"# " + b"x" * 200000 + b"\n\n" + RAW,
    "nan_samples": header().encode() + b"\n" + np.where(np.arange(120) % 7 == 0, np.nan,
                                                         np.linspace(0, 1, 120)).astype(np.float32).tobytes(),
    "inf_samples": header().encode() + b"\n" + np.where(np.arange(120) % 5 == 0, np.inf,
                                                         np.linspace(0, 1, 120)).astype(np.float32).tobytes(),
}


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    d = tmp_path_factory.mktemp("nrrd_corpus")
    for name, text in {**BROKEN, **VALID}.items():
        (d / f"{name}.nrrd").write_bytes(text)
    (d / "short.raw").write_bytes(RAW[:100])
    (d / "a_directory.nrrd").mkdir()
    exe = d / "fig2_asan"
    r = dcc(ROOT / "programs" / "paper" / "fig2.diderot", "-o", exe, "--sanitize=address,undefined")
    assert r.returncode == 0, r.stderr
    return d, exe


def run(corpus, name: str):
    d, exe = corpus
    out = d / f"out-{name}.nrrd"
    r = subprocess.run([str(exe), *ARGS, "-vol", f"{name}.nrrd", "-o", out.name, "-n", "2"], cwd=d,
                       capture_output=True, text=True, timeout=120, check=False)
    assert not sanitizer_findings(r.stderr), r.stderr[-3000:]
    return r, out


def test_the_corpus_is_large():
    assert len(BROKEN) + 2 >= 40      # + the missing file and the directory below
    assert len(VALID) == 3


@pytest.mark.parametrize("name", sorted(BROKEN) + ["missing_file", "a_directory"])
def test_broken_volume_is_one_line_and_nonzero(corpus, name):
    r, out = run(corpus, name)
    lines = r.stderr.strip().splitlines()
    assert r.returncode != 0, f"{name}: accepted\n{r.stderr}"
    assert len(lines) == 1, r.stderr
    # the input, and the file (or, for a detached header, its data file)
    assert "input 'vol'" in lines[0], lines[0]
    assert f"{name}.nrrd" in lines[0] or "data file" in lines[0] or ".raw" in lines[0], lines[0]
    assert not out.exists()


@pytest.mark.parametrize("name", sorted(VALID))
def test_odd_but_valid_samples_run(corpus, name):
    r, out = run(corpus, name)
    assert r.returncode == 0, r.stderr
    assert out.exists()
