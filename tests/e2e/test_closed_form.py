"""Closed-form field functions (Diderot 2.0, `field#k(d)[s] F(vecd x) = e;`), compiled
by dcc, against numpy formulas for their values and derivatives written from the
math, and against central finite differences (in --double) of dcc's own values,
gradients and Hessians.

Tolerances, relative to the largest |value| of each quantity over the points
(floored at 1): --double symbolic vs numpy 1e-11; finite differences with step
h = 1e-4 (truncation error ~h²·f''' ≈ 1e-8) 1e-6; float builds vs numpy 2e-5.
"""

from __future__ import annotations

import nrrd
import numpy as np
import pytest

from tests.e2e.conftest import dcc
from tests.oracles.probe_np import load_nrrd_world, probe_derivs

H_FD = 1e-4
S_GAUSS = 0.7
W_SQRT = np.diag([1.0, 2.0, 0.5])

# five scalar 3-D fields: Diderot body, value, gradient, Hessian (numpy, by hand)
FIELDS3 = {
    "Fpoly": "x[0]*x[0]*x[1] + 3*x[1]*x[2]^3 - 2*x[0] + 1",
    "Fgauss": "exp(-(x•x)/s)",
    "Fsincos": "sin(x[0])*cos(x[1])*x[2]",
    "Fquot": "x[0]/(1 + x•x)",
    "Fsqrt": "sqrt(1 + x[0]*x[0] + 2*x[1]^2 + 0.5*x[2]*x[2])",
}


def poly(x):
    a, b, c = x
    v = a * a * b + 3 * b * c ** 3 - 2 * a + 1
    g = np.array([2 * a * b - 2, a * a + 3 * c ** 3, 9 * b * c * c])
    h = np.array([[2 * b, 2 * a, 0], [2 * a, 0, 9 * c * c], [0, 9 * c * c, 18 * b * c]])
    return v, g, h


def poly_third(x):
    _, b, c = x
    t = np.zeros((3, 3, 3))
    for i, j, k in {(0, 0, 1), (0, 1, 0), (1, 0, 0)}:
        t[i, j, k] = 2
    for i, j, k in {(1, 2, 2), (2, 1, 2), (2, 2, 1)}:
        t[i, j, k] = 18 * c
    t[2, 2, 2] = 18 * b
    return t


def gauss(x):
    f = np.exp(-(x @ x) / S_GAUSS)
    return f, -2 * x / S_GAUSS * f, f * (4 * np.outer(x, x) / S_GAUSS ** 2 - 2 * np.eye(3) / S_GAUSS)


def sincos(x):
    a, b, c = x
    sa, ca, sb, cb = np.sin(a), np.cos(a), np.sin(b), np.cos(b)
    g = np.array([ca * cb * c, -sa * sb * c, sa * cb])
    h = np.array([[-sa * cb * c, -ca * sb * c, ca * cb],
                  [-ca * sb * c, -sa * cb * c, -sa * sb],
                  [ca * cb, -sa * sb, 0.0]])
    return sa * cb * c, g, h


def quot(x):
    a = x[0]
    D = 1 + x @ x
    e0 = np.eye(3)[0]
    g = e0 / D - 2 * a * x / D ** 2
    h = (-2 * (np.outer(e0, x) + np.outer(x, e0)) / D ** 2 - 2 * a * np.eye(3) / D ** 2
         + 8 * a * np.outer(x, x) / D ** 3)
    return a / D, g, h


def sqrt_sum(x):
    f = np.sqrt(1 + x @ W_SQRT @ x)
    wx = W_SQRT @ x
    return f, wx / f, W_SQRT / f - np.outer(wx, wx) / f ** 3


ORACLES3 = {"Fpoly": poly, "Fgauss": gauss, "Fsincos": sincos, "Fquot": quot, "Fsqrt": sqrt_sum}


def third_fd(fn, x):
    """Third derivatives of fn's analytic Hessian by central differences (numpy)."""
    return np.stack([(fn(x + H_FD * e)[2] - fn(x - H_FD * e)[2]) / (2 * H_FD) for e in np.eye(3)])


def positions3():
    return np.array([[-0.4 + 0.27 * i, -0.3 + 0.23 * j, 0.35 - 0.19 * i + 0.05 * j]
                     for i in range(4) for j in range(3)])


def pos_decl(dim: int) -> str:
    if dim == 1:
        return "real p = -0.8 + 0.3*real(i) + 0.07*real(j);"
    if dim == 2:
        return "vec2 p = [-0.5 + 0.3*real(i), 0.4 - 0.25*real(j)];"
    return "vec3 p = [-0.4 + 0.27*real(i), -0.3 + 0.23*real(j), 0.35 - 0.19*real(i) + 0.05*real(j)];"


def scalar_program(fields: dict[str, str], dim: int) -> str:
    """Outputs, per field N: v = N(p), g = ∇N, hh = ∇⊗∇N, t = ∇⊗∇⊗∇N, and central
    differences (step h, first index the direction) of N, ∇N, ∇⊗∇N: fg, fh, ft."""
    ptype = {1: "real", 2: "vec2", 3: "vec3"}[dim]
    names = list(fields)
    n, d = len(names), dim
    units = ["1.0"] if dim == 1 else [f"[{', '.join('1' if k == j else '0' for k in range(d))}]"
                                      for j in range(d)]
    sh = lambda *ax: "tensor[" + ",".join(map(str, (n, *ax))) + "]" if ax else f"tensor[{n}]"
    dims = () if dim == 1 else (d,)

    def fd(expr: str) -> str:     # central difference of expr (a function of p) per direction
        parts = [f"({expr.replace('@', f'(p + h*{u})')} - {expr.replace('@', f'(p - h*{u})')})/(2*h)"
                 for u in units]
        return parts[0] if dim == 1 else "[" + ", ".join(parts) + "]"

    cons = lambda f: "[" + ", ".join(f(nm) for nm in names) + "]"
    decls = "\n".join(f"field({dim})[] {nm}({ptype} x) = {body};" for nm, body in fields.items())
    return f"""#version 2.0
input real s = {S_GAUSS};
real h = {H_FD};
{decls}
strand S(int i, int j) {{
  {pos_decl(dim)}
  output {sh()} v = {cons(lambda nm: f"{nm}(p)")};
  output {sh(*dims)} g = {cons(lambda nm: f"∇{nm}(p)")};
  output {sh(*dims, *dims)} hh = {cons(lambda nm: f"∇⊗∇{nm}(p)")};
  output {sh(*dims, *dims, *dims)} t = {cons(lambda nm: f"∇⊗∇⊗∇{nm}(p)")};
  output {sh(*dims)} fg = {cons(lambda nm: fd(f"{nm}@"))};
  output {sh(*dims, *dims)} fh = {cons(lambda nm: fd(f"∇{nm}@"))};
  output {sh(*dims, *dims, *dims)} ft = {cons(lambda nm: fd(f"∇⊗∇{nm}@"))};
  update {{ stabilize; }}
}}
create_array {{ S(i, j) | i in 0..3, j in 0..2 }};
"""


def run_scalar(compile_program, fields, dim, double, name):
    prog = scalar_program(fields, dim)
    exe = compile_program(prog, name=name, double=double)
    outs = ("v", "g", "hh", "t", "fg", "fh", "ft")
    exe.run(*[a for o in outs for a in (f"-o-{o}", f"{name}-{o}.nrrd")])
    n = len(fields)
    return {o: exe.output(f"{name}-{o}.nrrd").reshape((12, n, *(dim,) * k) if dim > 1 else (12, n))
            for o, k in zip(outs, (0, 1, 2, 3, 1, 2, 3))}


def close(got, want, rtol, what):
    scale = max(1.0, float(np.max(np.abs(want))))
    err = float(np.max(np.abs(np.asarray(got, dtype=np.float64) - want)))
    assert err <= rtol * scale, f"{what}: max error {err:.3g} > {rtol:g} × {scale:.3g}"


@pytest.mark.parametrize("double", [True, False], ids=["double", "float"])
def test_scalar_3d_derivatives(compile_program, double):
    out = run_scalar(compile_program, FIELDS3, 3, double, "cf3" + ("d" if double else "f"))
    xs = positions3()
    rtol = 1e-11 if double else 2e-5
    for k, nm in enumerate(FIELDS3):
        fn = ORACLES3[nm]
        want = [fn(x) for x in xs]
        for q, o in enumerate(("v", "g", "hh")):
            close(out[o][:, k], np.array([w[q] for w in want]), rtol, f"{nm} {o}")
        third = np.array([poly_third(x) if nm == "Fpoly" else third_fd(fn, x) for x in xs])
        close(out["t"][:, k], third, 1e-11 if nm == "Fpoly" and double else 1e-6 if double else 2e-5,
              f"{nm} third derivatives")
        if double:   # dcc's symbolic derivatives against central differences of its own lower ones
            for sym, fd in (("g", "fg"), ("hh", "fh"), ("t", "ft")):
                close(out[sym][:, k], out[fd][:, k], 1e-6, f"{nm} {sym} vs differences")


FIELDS2 = {"P": "x[0]*x[1]^2 + sin(x[0] + x[1])", "Pg": "exp(-(x•x)/s)"}
FIELDS1 = {"Q": "x^3/(1 + x*x)", "Qc": "cos(2*x)*x"}


def p2(x):
    a, b = x
    sn, cs = np.sin(a + b), np.cos(a + b)
    return (a * b * b + sn, np.array([b * b + cs, 2 * a * b + cs]),
            np.array([[-sn, 2 * b - sn], [2 * b - sn, 2 * a - sn]]))


def p2g(x):
    f = np.exp(-(x @ x) / S_GAUSS)
    return f, -2 * x / S_GAUSS * f, f * (4 * np.outer(x, x) / S_GAUSS ** 2 - 2 * np.eye(2) / S_GAUSS)


def q1(x):   # x³/(1+x²) = x - x/(1+x²)
    D = 1 + x * x
    return x ** 3 / D, 1 - (1 - x * x) / D ** 2, (6 * x - 2 * x ** 3) / D ** 3


def q1c(x):
    return (np.cos(2 * x) * x, np.cos(2 * x) - 2 * x * np.sin(2 * x),
            -4 * np.sin(2 * x) - 4 * x * np.cos(2 * x))


@pytest.mark.parametrize("double", [True, False], ids=["double", "float"])
def test_2d_and_1d(compile_program, double):
    tag = "d" if double else "f"
    rtol = 1e-11 if double else 2e-5
    out2 = run_scalar(compile_program, FIELDS2, 2, double, "cf2" + tag)
    xs2 = np.array([[-0.5 + 0.3 * i, 0.4 - 0.25 * j] for i in range(4) for j in range(3)])
    for k, fn in enumerate((p2, p2g)):
        for q, o in enumerate(("v", "g", "hh")):
            close(out2[o][:, k], np.array([fn(x)[q] for x in xs2]), rtol, f"2-D field {k} {o}")
        t = np.array([np.stack([(fn(x + H_FD * e)[2] - fn(x - H_FD * e)[2]) / (2 * H_FD)
                                for e in np.eye(2)]) for x in xs2])
        close(out2["t"][:, k], t, 1e-6 if double else 2e-5, f"2-D field {k} third")
    out1 = run_scalar(compile_program, FIELDS1, 1, double, "cf1" + tag)
    xs1 = np.array([-0.8 + 0.3 * i + 0.07 * j for i in range(4) for j in range(3)])
    for k, fn in enumerate((q1, q1c)):
        for q, o in enumerate(("v", "g", "hh")):
            close(out1[o][:, k], np.array([fn(x)[q] for x in xs1]), rtol, f"1-D field {k} {o}")
        t = np.array([(fn(x + H_FD)[2] - fn(x - H_FD)[2]) / (2 * H_FD) for x in xs1])
        close(out1["t"][:, k], t, 1e-6 if double else 2e-5, f"1-D field {k} third")
    if double:
        for out, nf in ((out2, 2), (out1, 2)):
            for k in range(nf):
                for sym, fd in (("g", "fg"), ("hh", "fh"), ("t", "ft")):
                    close(out[sym][:, k], out[fd][:, k], 1e-6, f"field {k} {sym} vs differences")


VEC_PROG = """#version 2.0
field(3)[3] V(vec3 x) = [x[1]*x[2] + x[0]*x[0], sin(x[0]), x[0]*x[0]*x[1]*x[2]];
field#1(3)[3] W(vec3 x) = 2*x + [1, 0, -1];
field(2)[2] U(vec2 x) = [x[1]*x[1], x[0]*x[1]];
field(3)[3,3] M(vec3 x) = x ⊗ [x[1], 1, x[0]];
field(3)[] K(vec3 x) = 2.5;
strand S(int i, int j) {
  POS
  vec2 q = [p[0], p[1]];
  output vec3 v = V(p);
  output tensor[3,3] jac = ∇⊗V(p);
  output vec3 curl = (∇×V)(p);
  output real div = (∇•V)(p);
  output real vw = (V•W)(p);
  output vec3 gvw = ∇(V•W)(p);
  output vec3 cw = (V×W)(p);
  output real curl2 = (∇×U)(q);
  output real div2 = (∇•U)(q);
  output tensor[3,3,3] dm = ∇⊗M(p);
  output real trm = trace(M)(p);
  output real tdv = trace(∇⊗V)(p);
  output vec4 k = [K(p), (∇K)(p)[0], (∇K)(p)[1], (∇K)(p)[2]];
  update { stabilize; }
}
create_array { S(i, j) | i in 0..3, j in 0..2 };
"""


@pytest.mark.parametrize("double", [True, False], ids=["double", "float"])
def test_vector_field_curl_divergence(compile_program, double):
    exe = compile_program(VEC_PROG.replace("POS", pos_decl(3)), name="cfv", double=double)
    outs = ("v", "jac", "curl", "div", "vw", "gvw", "cw", "curl2", "div2", "dm", "trm", "tdv", "k")
    exe.run(*[a for o in outs for a in (f"-o-{o}", f"cfv-{o}.nrrd")])
    got = {o: exe.output(f"cfv-{o}.nrrd").reshape(12, -1) for o in outs}
    rtol = 1e-11 if double else 2e-5
    want: dict[str, list] = {o: [] for o in outs}
    for a, b, c in positions3():
        v = np.array([b * c + a * a, np.sin(a), a * a * b * c])
        J = np.array([[2 * a, c, b], [np.cos(a), 0, 0], [2 * a * b * c, a * a * c, a * a * b]])
        w = 2 * np.array([a, b, c]) + np.array([1, 0, -1])
        want["v"].append(v)
        want["jac"].append(J.ravel())
        want["curl"].append([J[2, 1] - J[1, 2], J[0, 2] - J[2, 0], J[1, 0] - J[0, 1]])
        want["div"].append([np.trace(J)])
        want["vw"].append([v @ w])
        want["gvw"].append(J.T @ w + 2 * v)          # ∇(V•W) = Jᵀw + (∇W)ᵀv, ∇W = 2I
        want["cw"].append(np.cross(v, w))
        want["curl2"].append([b - 2 * b])             # ∂U1/∂x0 - ∂U0/∂x1 = x1 - 2x1
        want["div2"].append([a])                      # 0 + x0
        x, u = np.array([a, b, c]), np.array([b, 1, a])
        du = np.array([[0, 1, 0], [0, 0, 0], [1, 0, 0]])   # du[j, k] = ∂u_j/∂x_k
        want["dm"].append((np.einsum("ik,j->ijk", np.eye(3), u) + np.einsum("i,jk->ijk", x, du)).ravel())
        want["trm"].append([x @ u])
        want["tdv"].append([np.trace(J)])
        want["k"].append([2.5, 0, 0, 0])
    for o in outs:
        close(got[o], np.array(want[o], dtype=np.float64), rtol, o)


MIX_PROG = """#version 2.0
input image(3)[] img ("a 3-D image");
input real s = 0.7;
field#2(3)[] G = bspln3 ⊛ img;
field(3)[] F(vec3 x) = exp(-(x•x)/s);
field(3)[] Fpoly(x) = x[0]*x[0]*x[1] + 3*x[1]*x[2]^3 - 2*x[0] + 1;
field(3)[3] V(vec3 x) = [x[1], -x[0], x[2]*x[2]];
strand S(int i, int j) {
  POS
  output real sum = (F + G)(p);
  output real twice = (2*F)(p);
  output real gnorm = |∇F|(p);
  output vec3 gprod = ∇(F*G)(p);
  output real vg = (V•∇G)(p);
  output vec3 nrm = normalize(∇F)(p);
  output tensor[3,3] hsum = ∇⊗∇(Fpoly - 3*G)(p);
  output tensor[3,3] ev = [evecs(∇⊗∇Fpoly(p)){0}, evecs(∇⊗∇Fpoly(p)){1}, evecs(∇⊗∇Fpoly(p)){2}];
  output vec3 inside = [1.0 if inside(p, F) else 0.0, 1.0 if inside([50.0, -80.0, 9.0], F) else 0.0,
                        1.0 if inside([50.0, -80.0, 9.0], F + G) else 0.0];
  update { stabilize; }
}
create_array { S(i, j) | i in 0..3, j in 0..2 };
"""


def test_mixed_with_image_field(compile_program, tmp_path):
    rng = np.random.default_rng(8)
    A = np.diag([0.1, 0.09, 0.11])
    path = tmp_path / "img.nrrd"
    nrrd.write(str(path), rng.normal(size=(16, 17, 15)).astype(np.float32),
               {"space dimension": 3, "space directions": A.T, "space origin": np.array([-0.8, -0.75, -0.8]),
                "kinds": ["space"] * 3})
    exe = compile_program(MIX_PROG.replace("POS", pos_decl(3)), name="cfmix", double=True)
    outs = ("sum", "twice", "gnorm", "gprod", "vg", "nrm", "hsum", "ev", "inside")
    s = 1.3     # an input the closed-form field reads, given at run time
    exe.run("-img", path, "-s", s, *[a for o in outs for a in (f"-o-{o}", f"cfmix-{o}.nrrd")])
    got = {o: exe.output(f"cfmix-{o}.nrrd").reshape(12, -1) for o in outs}
    xs = positions3()
    data, M, t = load_nrrd_world(path)
    gv, gg, gh = probe_derivs(data, M, t, "bspln3", xs, max_deriv=2)
    assert np.all(np.isfinite(gv))
    want: dict[str, list] = {o: [] for o in outs}
    for x, g0, g1, g2 in zip(xs, gv, gg, gh):
        f = np.exp(-(x @ x) / s)
        fg = -2 * x / s * f
        want["sum"].append([f + g0])
        want["twice"].append([2 * f])
        want["gnorm"].append([np.linalg.norm(fg)])
        want["gprod"].append(fg * g0 + f * g1)
        want["vg"].append([x[1] * g1[0] - x[0] * g1[1] + x[2] ** 2 * g1[2]])
        want["nrm"].append(fg / np.linalg.norm(fg))
        want["hsum"].append((poly(x)[2] - 3 * g2).ravel())
        want["inside"].append([1, 1, 0])
    for o in outs:
        if o != "ev":
            close(got[o], np.array(want[o], dtype=np.float64), 1e-9, o)
    for x, ev in zip(xs, got["ev"].reshape(12, 3, 3)):   # eigenvectors, descending eigenvalues
        _, vecs = np.linalg.eigh(poly(x)[2])
        for k in range(3):
            assert abs(abs(ev[k] @ vecs[:, 2 - k]) - 1) < 1e-9


def test_print_ir_and_deterministic_c(tmp_path):
    """The closed forms are EIN fields of the position x in the HighIR; --print-ir
    shows their symbolic derivatives after high-normalize (unicode and LaTeX), every
    IR checks, and the C text is the same twice."""
    src = tmp_path / "pir.diderot"
    src.write_text(VEC_PROG.replace("POS", pos_decl(3)))
    r = dcc("--dump-after", "high", "--stop-after", "high", src)
    assert r.returncode == 0 and "λ()⟨x_{i0}⟩_{3}" in r.stderr, r.stderr
    for style, cos in (("unicode", "cos(T"), ("latex", "\\cos\\left(T")):
        for stage in ("high", "mid", "low"):
            r = dcc("--print-ir", style, "--ir-stage", stage, "--check-ir", src)
            assert r.returncode == 0, r.stderr
            if stage == "high":
                assert cos in r.stdout          # ∂ sin(x0) = cos(x0), probed at the position
    texts = []
    for k in range(2):
        r = dcc(src, "--emit-c", tmp_path / f"p{k}.c", "-o", tmp_path / f"p{k}")
        assert r.returncode == 0, r.stderr
        texts.append((tmp_path / f"p{k}.c").read_text())
    assert texts[0] == texts[1]


FUNC_PROG = """#version 2.0
function real h(vec3 p) = p[0]*p[1];
function real g(vec3 p) = h(2*p) + p•p;
field(3)[] F(vec3 x) = exp(-g(x)/4);
strand S(int i, int j) {
  POS
  output real v = F(p);
  output vec3 gr = ∇F(p);
  update { stabilize; }
}
create_array { S(i, j) | i in 0..3, j in 0..2 };
"""


def test_expression_functions_inlined(compile_program):
    """A closed form may call functions defined by an expression (inlined, differentiated
    through): F = exp(-(4·x0·x1 + x•x)/4)."""
    exe = compile_program(FUNC_PROG.replace("POS", pos_decl(3)), name="cffn", double=True)
    exe.run("-o-v", "cffn-v.nrrd", "-o-gr", "cffn-gr.nrrd")
    xs = positions3()
    q = 4 * xs[:, 0] * xs[:, 1] + np.sum(xs * xs, axis=1)
    f = np.exp(-q / 4)
    dq = 2 * xs + 4 * np.stack([xs[:, 1], xs[:, 0], 0 * xs[:, 0]], axis=1)
    close(exe.output("cffn-v.nrrd").reshape(12), f, 1e-11, "value")
    close(exe.output("cffn-gr.nrrd").reshape(12, 3), -dq / 4 * f[:, None], 1e-11, "gradient")


@pytest.mark.parametrize("pre, line, col, msg", [
    ("function real g(vec3 p) = log(p[0]);\nfield(3)[] F(vec3 x) = g(x);", 2, 27,
     "'log' of a value that depends on a closed-form field's position cannot be differentiated"),
    ("bool fl = true;\nfunction real g(vec3 p) = p[0] if fl else p[1];\nfield(3)[] F(vec3 x) = g(x);",
     3, 27, "a conditional expression of a value that depends on a closed-form field's position"),
    (("function real h(vec3 p) { return p[0]; }\nfunction real g(vec3 p) = h(p);\n"
      "field(3)[] F(vec3 x) = g(x);"), 3, 27, "function 'h' has a block body"),
])
def test_function_body_errors(tmp_path, pre, line, col, msg):
    """Mistakes inside a function a closed form calls are found when it is inlined:
    file:line:col, the source line and a caret, exit 1."""
    src = tmp_path / "bad.diderot"
    src.write_text(f"#version 2.0\n{pre}\nstrand S(int i) {{ output real o = 0; update {{ "
                   "o = F([0.1, 0.2, 0.3]); stabilize; } }\ncreate_array { S(i) | i in 0..0 };\n")
    r = dcc(src, "-o", tmp_path / "bad")
    assert r.returncode == 1 and "Traceback" not in r.stderr, r.stderr
    head, _, caret = r.stderr.splitlines()[:3]
    assert head.startswith(f"{src}:{line}:{col}: error: ") and msg in head, r.stderr
    assert "^" in caret
