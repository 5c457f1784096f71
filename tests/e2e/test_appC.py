"""Appendix C: the gradient and Hessian of the parallel-vectors operator
P = (a/|a|)•(b/|b|), compiled by dcc, against the paper's closed forms, eq. 27 and
eq. 30, evaluated in numpy from a, b and their derivatives (the convolution
oracle, tests/oracles/probe_np.py), at many points of random smooth fields."""

from __future__ import annotations

import numpy as np
import pytest

from dcc.data import points, synth
from tests.e2e.conftest import ROOT
from tests.oracles.probe_np import load_nrrd_world, probe_derivs

PAPER = ROOT / "programs" / "paper"


def eq27(a, b, Ja, Jb):
    """∇P = (a•∇⊗b + b•∇⊗a − a•b (a•∇⊗a/(a•a) + b•∇⊗b/(b•b))) / (|a||b|)."""
    return (a @ Jb + b @ Ja - (a @ b) * ((a @ Ja) / (a @ a) + (b @ Jb) / (b @ b))) / (
        np.linalg.norm(a) * np.linalg.norm(b))


def eq30(a, b, Ja, Jb, Ha, Hb):
    """∇⊗∇P, the paper's eq. 30 (J[i][j] = ∂a_i/∂x_j, H[i][j][k] = ∂²a_i/∂x_j∂x_k)."""
    o = np.outer
    aJa, bJb, s = a @ Ja, b @ Jb, a @ Jb + b @ Ja
    ab, aa, bb = a @ b, a @ a, b @ b
    aHa, bHb = np.einsum("i,ijk->jk", a, Ha), np.einsum("i,ijk->jk", b, Hb)
    aHb, bHa = np.einsum("i,ijk->jk", a, Hb), np.einsum("i,ijk->jk", b, Ha)
    n = (Jb.T @ Ja + Ja.T @ Jb + aHb + bHa
         + ab * (3 * o(bJb, bJb) / bb ** 2 + 3 * o(aJa, aJa) / aa ** 2 + (o(aJa, bJb) + o(bJb, aJa)) / (aa * bb))
         - (ab * (bHb + Jb.T @ Jb) + o(s, bJb) + o(bJb, s)) / bb
         - (ab * (aHa + Ja.T @ Ja) + o(s, aJa) + o(aJa, s)) / aa)
    return n / (np.sqrt(aa) * np.sqrt(bb))


def random_field(rng, seed_shift=0):
    """A smooth random vector field: a few sinusoids plus a constant (never near 0)."""
    k = rng.normal(size=(4, 3)) * 2.5
    ph = rng.uniform(0, 2 * np.pi, size=(4,))
    amp = rng.normal(size=(4, 3))
    base = rng.normal(size=3) * 2

    def f(p):
        out = np.broadcast_to(base, p.shape).copy()
        for m in range(4):
            out = out + amp[m] * np.sin(p @ k[m] + ph[m])[..., None]
        return out
    return f


def variant(name: str, expr: str) -> str:
    """Appendix C with the probe at each of the positions of an input sequence."""
    text = (PAPER / name).read_text()
    text = text.replace("strand f(int i) {", "input vec3{} xs (\"probe positions\");\nstrand f(int i) {")
    text = text.replace(f"{expr}([0,0,0])", f"{expr}(xs{{i}})")
    return text.replace("initially [ f(i) | i in 0..0];", "initially { f(i) | i in 0 .. length(xs)-1 };")


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    d = tmp_path_factory.mktemp("appC")
    rng = np.random.default_rng(27)
    for name in ("A", "B"):
        vol = synth.sample(random_field(rng), (24, 24, 24), 0.1, synth.OBLIQUE_ROTATION, (0, 0, 0))
        synth.write_nrrd(vol, d / f"{name}.nrrd")
    xs = rng.uniform(-0.6, 0.6, size=(200, 3))
    points.write_points(xs, d / "xs.nrrd")
    return d, xs


@pytest.mark.parametrize("prog,expr,order", [("appC.diderot", "∇P", 1),
                                             ("appC_hessian.diderot", "∇⊗∇P", 2)])
def test_pvo_derivatives_match_the_papers_formulas(compile_program, data, prog, expr, order):
    d, xs = data
    text = variant(prog, expr)
    assert "xs{i}" in text
    exe = compile_program(text, "pvo" + str(order), double=True)
    exe.workdir = d
    exe.run("-A", "A.nrrd", "-B", "B.nrrd", "-xs", "xs.nrrd", "-o", f"r{order}.nrrd")
    r = exe.output(f"r{order}.nrrd")
    fa = [probe_derivs(*load_nrrd_world(d / "A.nrrd"), "bspln3", xs, max_deriv=2),
          probe_derivs(*load_nrrd_world(d / "B.nrrd"), "bspln3", xs, max_deriv=2)]
    for k in range(len(xs)):
        a, Ja, Ha = (x[k] for x in fa[0])
        b, Jb, Hb = (x[k] for x in fa[1])
        want = eq27(a, b, Ja, Jb) if order == 1 else eq30(a, b, Ja, Jb, Ha, Hb)
        np.testing.assert_allclose(r[k].reshape(want.shape), want, rtol=1e-9, atol=1e-9 * np.abs(want).max())


def _pvo_ein(prog: str):
    from dcc import ir
    from dcc.driver import compile_program
    from dcc.options import Options
    res = compile_program(Options(source=str(PAPER / prog), stop_after="high-normalize"))
    f = res["high"].func("strand_init")
    return next(s for s in ir.walk(f.body) if isinstance(s, ir.Let) and s.op == "ein")


@pytest.mark.parametrize("prog,order", [("appC.diderot", 1), ("appC_hessian.diderot", 2)])
def test_printed_form_is_each_image_once_and_equals_the_paper(prog, order):
    """The EIN binds each image once; its readable form (what --print-ir prints),
    evaluated from random a, b and derivatives, equals eq. 27 / eq. 30."""
    from dcc import ein as E
    from dcc.ein.readable import form_value, readable_form
    let = _pvo_ein(prog)
    e = let.attr("ein")
    imgs = [p for p in e.params if isinstance(p, E.ImgParam)]
    assert len(imgs) == 2 and len(set(let.args[i] for i, p in enumerate(e.params)
                                       if isinstance(p, E.ImgParam))) == 2
    g = readable_form(e)
    assert g is not None
    img_a, img_b = (i for i, p in enumerate(e.params) if isinstance(p, E.ImgParam))
    rng = np.random.default_rng(30)
    for _ in range(50):
        a, b = rng.normal(size=3), rng.normal(size=3)
        Ja, Jb = rng.normal(size=(3, 3)), rng.normal(size=(3, 3))
        Ha, Hb = rng.normal(size=(3, 3, 3)), rng.normal(size=(3, 3, 3))
        Ha, Hb = Ha + Ha.transpose(0, 2, 1), Hb + Hb.transpose(0, 2, 1)   # derivatives commute
        vals = {img_a: (a, Ja, Ha), img_b: (b, Jb, Hb)}
        got = form_value(g, order, lambda img, k: vals[img][k])
        want = eq27(a, b, Ja, Jb) if order == 1 else eq30(a, b, Ja, Jb, Ha, Hb)
        np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-10 * np.abs(want).max())


def test_latex_of_appendix_C_is_readable_and_compiles(tmp_path):
    """--print-ir latex shows ∇P in operator notation (fields, •, ⊗, |A|) and the
    document compiles with pdflatex when one is installed (else: braces balance
    and only known macros are used)."""
    import re
    import shutil
    import subprocess
    import sys
    r = subprocess.run([sys.executable, "-m", "dcc", str(PAPER / "appC.diderot"), "--print-ir", "latex"],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    line = next(ln for ln in r.stdout.splitlines() if "t_{" in ln and "\\bullet" in ln)
    assert "|\\mathbf{A}| |\\mathbf{B}|" in line and "\\nabla\\otimes \\mathbf{B}" in line
    assert line.count("{") == line.count("}")
    macros = set(re.findall(r"\\[a-zA-Z]+", r.stdout))
    known = {"\\begin", "\\end", "\\frac", "\\mathbf", "\\bullet", "\\nabla", "\\otimes", "\\left", "\\right",
             "\\lambda", "\\langle", "\\rangle", "\\sum", "\\sqrt", "\\circledast", "\\partial", "\\delta",
             "\\epsilon", "\\varepsilon", "\\cdot", "\\operatorname", "\\mathrm", "\\quad", "\\lfloor", "\\rfloor",
             "\\text", "\\ldots", "\\infty", "\\pi", "\\,", "\\;"}
    assert macros <= known, macros - known
    if shutil.which("pdflatex"):
        doc = tmp_path / "appC.tex"
        doc.write_text("\\documentclass{article}\\usepackage{amsmath,amssymb,alltt}\\begin{document}\n"
                       + r.stdout + "\n\\end{document}\n")
        p = subprocess.run(["pdflatex", "-interaction=nonstopmode", "-halt-on-error", doc.name],
                           cwd=tmp_path, capture_output=True, text=True, timeout=120)
        assert p.returncode == 0, p.stdout[-2000:]
