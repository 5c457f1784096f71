"""Code size measures that must not change what is computed.

* Chunking (dcc.codegen_c.emit, CHUNK_MIN/CHUNK): a straight-line run of more than
  CHUNK_MIN LowIR statements is emitted as calls of noinline functions, which keeps the
  C compiler's register allocation linear in the program.  A long recurrence written
  out statement by statement is chunked, compiles warning-free with -Wall -Wextra, and
  computes what numpy computes from the same recurrence.
* Symmetric derivatives (dcc.highir.normalize.Fuser.derivative_tail): a probe of
  ∇⊗∇ of a scalar field (or ∇⊗∇⊗∇, or ∇⊗∇ of a vector field) carries `sym`, and
  lowering computes one component per sorted index tuple; ∇⊗ of a vector field (a
  Jacobian, not symmetric) does not.  The values are checked against the analytic
  Hessian of a product of cubics, which c4hexic reproduces exactly.
"""

from __future__ import annotations

import os
import re
import subprocess

import nrrd
import numpy as np

from dcc.codegen_c.build import SPLIT_MIN_LINES, split_units
from dcc.codegen_c.emit import CHUNK_MIN
from dcc.data import synth
from tests.e2e.conftest import ROOT, dcc
from tests.e2e.test_outlining import SHAPE, H, cubic, cubic_hess

STEPS = 1500     # each step is several LowIR statements: the run is well over CHUNK_MIN


def recurrence_program(n: int) -> str:
    lines = ["input real a (\"start\") = 0.3;", "input real b (\"second\") = -0.7;",
             "strand s(int i) {", "  output real r = 0;", "  update {",
             "    real x0 = a + 0.01*real(i);", "    real x1 = b;"]
    for k in range(2, n):
        lines.append(f"    real x{k} = x{k - 1} + 0.001*sin(x{k - 2}*x{k - 1} + {k % 7}.0);")
    lines += [f"    r = x{n - 1} + x{n // 2};", "    stabilize;", "  }", "}", "initially [ s(i) | i in 0..3 ];"]
    return "\n".join(lines) + "\n"


def recurrence_numpy(a: float, b: float, n: int) -> np.ndarray:
    x0 = a + 0.01 * np.arange(4)
    xs = [x0, np.full(4, b)]
    for k in range(2, n):
        xs.append(xs[k - 1] + 0.001 * np.sin(xs[k - 2] * xs[k - 1] + (k % 7)))
    return xs[n - 1] + xs[n // 2]


def test_long_straight_line_code_is_chunked_and_exact(tmp_path):
    assert 3 * STEPS > CHUNK_MIN
    (tmp_path / "p.diderot").write_text(recurrence_program(STEPS))
    r = dcc(tmp_path / "p.diderot", "-o", tmp_path / "p", "--double", "--emit-c", tmp_path / "p.c")
    assert r.returncode == 0, r.stderr
    c = (tmp_path / "p.c").read_text()
    assert len(re.findall(r"^DCC_FN __attribute__\(\(noinline\)\) void dcc_chunk\d+\(.*\)$", c, re.MULTILINE)) >= 2
    include = str(ROOT / "runtime" / "include")
    w = subprocess.run(["cc", "-std=c11", "-O1", "-Wall", "-Wextra", "-Wno-psabi", "-Werror", "-DDCC_DOUBLE",
                        "-I", include, "-c", str(tmp_path / "p.c"), "-o", str(tmp_path / "p.o")],
                       capture_output=True, text=True, check=False)
    assert w.returncode == 0, w.stderr[:3000]
    run = subprocess.run([str(tmp_path / "p"), "-a", "0.3", "-b", "-0.7", "-o", "r.nrrd"], cwd=tmp_path,
                         capture_output=True, text=True, timeout=60, check=False)
    assert run.returncode == 0, run.stderr
    got = nrrd.read(str(tmp_path / "r.nrrd"))[0].reshape(4)
    want = recurrence_numpy(0.3, -0.7, STEPS)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
    assert np.ptp(want) > 1e-6            # the strands computed different values (1e6 x the tolerance)


def test_split_build_compiles_each_unit_cleanly_and_computes_the_same_bits(tmp_path):
    """A large program's functions are compiled as several translation units at once
    (DCC_BUILD_JOBS, dcc.codegen_c.build.split_units): each unit compiles warning-free
    on its own, and the executable computes what the one-unit build and numpy compute."""
    (tmp_path / "p.diderot").write_text(recurrence_program(STEPS))
    outs = {}
    for jobs in ("1", "3"):
        d = tmp_path / f"j{jobs}"
        d.mkdir()
        r = dcc(tmp_path / "p.diderot", "-o", d / "p", "--double", "--emit-c", d / "p.c", "--no-cache",
                env={**os.environ, "DCC_BUILD_JOBS": jobs})
        assert r.returncode == 0, r.stderr
        run = subprocess.run([str(d / "p"), "-a", "0.3", "-b", "-0.7", "-o", "r.nrrd"], cwd=d,
                             capture_output=True, text=True, timeout=60, check=False)
        assert run.returncode == 0, run.stderr
        outs[jobs] = nrrd.read(str(d / "r.nrrd"))[0].reshape(4)
    c = (tmp_path / "j3" / "p.c").read_text()
    assert c == (tmp_path / "j1" / "p.c").read_text()      # the C text does not depend on the jobs
    assert c.count("\n") >= SPLIT_MIN_LINES
    units = split_units(c, 3)
    assert units is not None and len(units) == 3
    # every function is defined in exactly one unit, main in the first only
    defs = re.findall(r"^DCC_FN .*\)$", c, re.MULTILINE)
    assert defs and all(sum(u.count(x + "\n{") for u in units) == 1 for x in defs)
    assert [u.count("int main(") for u in units] == [1, 0, 0]
    assert [u.count("int dcc_strand_update(const dcc_globals_t *restrict G, dcc_strand_t *restrict self, "
                    "dcc_ctx *X)\n{") for u in units] == [1, 0, 0]
    include = str(ROOT / "runtime" / "include")
    for k, u in enumerate(units):
        (tmp_path / f"u{k}.c").write_text(u)
        w = subprocess.run(["cc", "-std=c11", "-O1", "-Wall", "-Wextra", "-Wno-psabi", "-Werror", "-DDCC_DOUBLE",
                            "-I", include, "-c", str(tmp_path / f"u{k}.c"), "-o", str(tmp_path / f"u{k}.o")],
                           capture_output=True, text=True, check=False)
        assert w.returncode == 0, w.stderr[:3000]
    assert outs["1"].tobytes() == outs["3"].tobytes()
    np.testing.assert_allclose(outs["3"], recurrence_numpy(0.3, -0.7, STEPS), rtol=1e-12, atol=1e-12)


SYM_PROGRAM = """
input image(3)[] img ("volume") = image("f.nrrd");
field#4(3)[] F = c4hexic ⊛ clamp(img);
field#4(3)[] Q = F*F;
field#3(3)[3] V = ∇Q;
strand s(int i) {
  vec3 p = [-0.3 + 0.05*real(i), 0.2 - 0.03*real(i), -0.1];
  output tensor[3,3] hq = ∇⊗∇Q(p);
  output tensor[3,3] jv = ∇⊗V(p);
  output tensor[3,3] jg = ∇⊗(F*∇F)(p);
  update { stabilize; }
}
initially [ s(i) | i in 0..9 ];
"""


def _hq(p):
    """Hessian of F² for the cubic F: 2(∇F ⊗ ∇F + F ∇∇F)."""
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    g = np.stack([1 + y * z, -4 * y + x * z, x * y + 1.5 * z * z], -1)
    return 2 * (g[..., :, None] * g[..., None, :] + cubic(p)[..., None, None] * cubic_hess(p))


def test_symmetric_derivatives_are_marked_and_exact(tmp_path):
    from dcc import ir
    from dcc.driver import compile_program
    from dcc.options import Options

    vol = synth.sample(cubic, SHAPE, H, None, (0, 0, 0))
    synth.write_nrrd(vol, tmp_path / "f.nrrd")
    src = tmp_path / "p.diderot"
    src.write_text(SYM_PROGRAM)
    res = compile_program(Options(source=str(src), stop_after="high-normalize"))
    init = next(f for f in res["high"].funcs if f.name == "strand_init")
    probes = [s for s in ir.walk(init.body) if isinstance(s, ir.Let) and s.op == "ein"
              and getattr(s.dst.ty, "shape", None) == (3, 3)]
    syms = sorted(s.attr("sym") or 0 for s in probes)
    # ∇⊗∇Q and ∇⊗V = ∇⊗∇Q are symmetric; ∇⊗(F ∇F) is also a Hessian (of F²/2), but
    # written as the Jacobian of a vector field, which is not marked
    assert syms.count(2) == 2 and syms.count(0) >= 1, syms
    r = dcc(src, "-o", tmp_path / "p", "--double", "--check-ir", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    outs = ("hq", "jv", "jg")
    run = subprocess.run([str(tmp_path / "p"), *[a for n in outs for a in (f"-o-{n}", f"{n}.nrrd")]],
                         cwd=tmp_path, capture_output=True, text=True, timeout=60, check=False)
    assert run.returncode == 0, run.stderr
    i = np.arange(10)
    p = np.stack([-0.3 + 0.05 * i, 0.2 - 0.03 * i, np.full(10, -0.1)], -1)
    want = _hq(p)
    for n, w in (("hq", want), ("jv", want), ("jg", want / 2)):
        got = nrrd.read(str(tmp_path / f"{n}.nrrd"), index_order="C")[0].reshape(10, 3, 3)
        np.testing.assert_allclose(got, w, atol=1e-9, err_msg=n)
