"""Compiler bugs the program generator (tests/fuzz) found, each reduced to a program."""

from __future__ import annotations

import numpy as np


def test_min_max_of_equal_operands(compile_program):
    """min(x, x) and max(x, x) after value numbering were printed as the C self-comparison
    `t < t ? t : t`, which gcc -Wall warns about (an internal error in build)."""
    exe = compile_program("""
strand S(int i) {
  real s = 0.5 * real(i) - 1.0;
  output real a = max(s, s) + 2.0 * min(s, s);
  output int b = max(i, i) + min(i - 1, i - 1);
  output real c = (s if (s < s) else 3.0) + (s if (s > s) else 4.0);
  update { stabilize; }
}
initially [ S(i) | i in 0..4 ];
""")
    exe.run("-o-a", "a.nrrd", "-o-b", "b.nrrd", "-o-c", "c.nrrd")
    s = 0.5 * np.arange(5) - 1.0
    np.testing.assert_array_equal(exe.output("a.nrrd"), 3 * s)
    np.testing.assert_array_equal(exe.output("b.nrrd"), 2 * np.arange(5) - 1)
    np.testing.assert_array_equal(exe.output("c.nrrd"), np.full(5, 7.0))


def test_phi_of_an_imported_value(compile_program):
    """`(false || true) || (true || false)`: the inner `true` was value-numbered to the
    constant the first `||` computed (imported: it ran on every path there), which
    --check-ir rejected as a phi operand from outside its branch."""
    exe = compile_program("""
strand S(int i) {
  output real acc = 0.0;
  update {
    if ((false || true) || (true || false)) { acc += 1.0 + real(i); }
    if ((true && false) && (false && true)) { acc += 10.0; }
    stabilize;
  }
}
initially [ S(i) | i in 0..3 ];
""")
    exe.run("-o", "acc.nrrd")
    np.testing.assert_array_equal(exe.output("acc.nrrd"), 1.0 + np.arange(4))


def test_wide_and_float_probes_with_six_lane_kernels(compile_program, tmp_path):
    """A c4hexic probe computed in double (it feeds normalize) and a bspln5 probe in
    float at one position: their x-weight polynomials share coefficient vectors,
    and hash-consing `vconst` without its type gave the float probe a double
    vector (gcc: invalid operands to binary +)."""
    import nrrd

    from tests.oracles.probe_np import load_nrrd_world, probe_derivs
    rng = np.random.default_rng(5)
    hdr = {"space dimension": 3, "space origin": np.zeros(3), "kinds": ["space"] * 3,
           "space directions": np.diag([0.5, 0.6, 0.7])}
    nrrd.write(str(tmp_path / "s.nrrd"), rng.uniform(-1, 1, (9, 9, 9)).astype(np.float32), hdr)
    nrrd.write(str(tmp_path / "v.nrrd"), rng.uniform(-1, 1, (3, 9, 9, 9)).astype(np.float32),
               {**hdr, "kinds": ["3-vector"] + ["space"] * 3,
                "space directions": [[np.nan] * 3] + list(np.diag([0.5, 0.6, 0.7]))})
    exe = compile_program("""
input image(3)[3] vimg ("vector image");
input image(3)[] simg ("scalar image");
field#4(3)[3] V = c4hexic ⊛ vimg;
field#4(3)[] S = bspln5 ⊛ simg;
field#3(3)[3] N = normalize(∇×V);
strand P(int i) {
  output vec3 pos = [1.7 + 0.3 * real(i), 2.1, 2.3 + 0.1 * real(i)];
  output vec3 n = N(pos);
  output real s = S(pos);
  update { stabilize; }
}
initially [ P(i) | i in 0..4 ];
""")
    exe.run("-vimg", "v.nrrd", "-simg", "s.nrrd", "-o-pos", "pos.nrrd", "-o-n", "n.nrrd", "-o-s", "out_s.nrrd")
    pos = exe.output("pos.nrrd").astype(np.float64)
    data, M, t = load_nrrd_world(tmp_path / "s.nrrd")
    np.testing.assert_allclose(exe.output("out_s.nrrd"), probe_derivs(data, M, t, "bspln5", pos, 0)[0],
                               rtol=0, atol=1e-5)
    data, M, t = load_nrrd_world(tmp_path / "v.nrrd")
    J = probe_derivs(data, M, t, "c4hexic", pos, 1)[1]          # J[p, k, j] = ∂_j V_k
    curl = np.stack([J[:, 2, 1] - J[:, 1, 2], J[:, 0, 2] - J[:, 2, 0], J[:, 1, 0] - J[:, 0, 1]], axis=1)
    want = curl / np.linalg.norm(curl, axis=1, keepdims=True)
    np.testing.assert_allclose(exe.output("n.nrrd"), want, rtol=0, atol=1e-5)
