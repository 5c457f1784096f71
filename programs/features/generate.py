"""Writes programs/features/*.diderot: the paper's Appendix A renderer and Appendix B
particle system with the feature functions of Sec. 3-5 swapped in.

The paper's claim (Sec. 4, 5) is that only the field F and a few feature functions
(fStep, fStrength, fMask, fTest, and for particles fPerp and fDim) make the two
programs specific to a feature; the functions are shared by both.  Each feature
below gives its data type, its fields and those functions, in the paper's
notation; `render_<name>.diderot` is Appendix A and `particles_<name>.diderot`
Appendix B with them in place of the isosurface ones.  tests/e2e/test_features.py
checks that the files are up to date and runs them on data with known features.

    python3 programs/features/generate.py
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

HERE = Path(__file__).resolve().parent
PAPER = HERE.parent / "paper"

DATA = {  # data kind -> (image type, description)
    "scalar": ("image(3)[]", "scalar data"),
    "vector": ("image(3)[3]", "vector data"),
    "tensor": ("image(3)[3,3]", "tensor data"),
}


@dataclass(frozen=True)
class Feature:
    title: str          # what it is, with the paper's equations
    data: str           # 'scalar', 'vector' or 'tensor'
    fields: str         # field definitions; F is the scalar field whose feature is sought
    funcs: str          # fDim, fStep, fPerp, fStrength, fMask, fTest


ISO = """int fDim = 2;
function vec3 fStep(vec3 x) = (isoval - F(x))*∇F(x)/(∇F(x)•∇F(x));
function tensor[3,3] fPerp(vec3 x) {
  vec3 norm = normalize(∇F(x));
  return identity[3] - norm⊗norm;
}
function real fStrength(vec3 x) = |∇F(x)|;
function real fMask(vec3 x) = F(x);
function bool fTest(vec3 x) = true;
"""

CRITICAL = """int fDim = 0;
function vec3 fStep(vec3 x) = // critical points
  -inv(∇⊗∇F(x))•∇F(x);
function tensor[3,3] fPerp(vec3 x) = zeros[3,3];
function real fStrength(vec3 x) = |∇⊗∇F(x)|;
function real fMask(vec3 x) = F(x);
function bool fTest(vec3 x) = true;
"""

MAXIMA = """int fDim = 0;
function vec3 fStep(vec3 x) = // critical points ...
  -inv(∇⊗∇F(x))•∇F(x);
function tensor[3,3] fPerp(vec3 x) = zeros[3,3];
// ... that are local maxima: every Hessian eigenvalue negative
function real fStrength(vec3 x) = -evals(∇⊗∇F(x)){0};
function real fMask(vec3 x) = F(x);
function bool fTest(vec3 x) = evals(∇⊗∇F(x)){0} < 0;
"""

RIDGE_SURFACE = """int fDim = 2;
function vec3 fStep(vec3 x) { // ridge surfaces
  vec3{3} E = evecs(∇⊗∇F(x));
  real{3} L = evals(∇⊗∇F(x));
  return -(1/L{2})*E{2}⊗E{2}•∇F(x);
}
function tensor[3,3] fPerp(vec3 x) {
  vec3{3} E = evecs(∇⊗∇F(x));
  return identity[3] - E{2}⊗E{2};
}
function real fStrength(vec3 x) = // ridge surfaces
  -evals(∇⊗∇F(x)){2}/(fBias + |∇F(x)|);
function real fMask(vec3 x) = F(x);
function bool fTest(vec3 x) = true;
"""

RIDGE_LINE = """int fDim = 1;
function vec3 fStep(vec3 x) { // ridge lines
  vec3{3} E = evecs(∇⊗∇F(x));
  real{3} L = evals(∇⊗∇F(x));
  return -(E{2}⊗E{2}/L{2} + E{1}⊗E{1}/L{1})•∇F(x);
}
function tensor[3,3] fPerp(vec3 x) {
  vec3{3} E = evecs(∇⊗∇F(x));
  return E{0}⊗E{0};
}
function real fStrength(vec3 x) = // ridge lines
  -evals(∇⊗∇F(x)){1}/(fBias + |∇F(x)|);
function real fMask(vec3 x) = F(x);
function bool fTest(vec3 x) = true;
"""

VALLEY_SURFACE = """int fDim = 2;
function vec3 fStep(vec3 x) { // valley surfaces (eqs. 9, 12)
  vec3{3} E = evecs(∇⊗∇F(x));
  real{3} L = evals(∇⊗∇F(x));
  return -(1/L{0})*E{0}⊗E{0}•∇F(x);
}
function tensor[3,3] fPerp(vec3 x) {
  vec3{3} E = evecs(∇⊗∇F(x));
  return identity[3] - E{0}⊗E{0};
}
function real fStrength(vec3 x) = // valley surfaces (eq. 20)
  evals(∇⊗∇F(x)){0}/(fBias + |∇F(x)|);
function real fMask(vec3 x) = -F(x);
function bool fTest(vec3 x) = true;
"""

VALLEY_LINE = """int fDim = 1;
function vec3 fStep(vec3 x) { // valley lines (eqs. 9, 12)
  vec3{3} E = evecs(∇⊗∇F(x));
  real{3} L = evals(∇⊗∇F(x));
  return -(E{0}⊗E{0}/L{0} + E{1}⊗E{1}/L{1})•∇F(x);
}
function tensor[3,3] fPerp(vec3 x) {
  vec3{3} E = evecs(∇⊗∇F(x));
  return E{2}⊗E{2};
}
function real fStrength(vec3 x) = // valley lines (eq. 20)
  evals(∇⊗∇F(x)){1}/(fBias + |∇F(x)|);
function real fMask(vec3 x) = -F(x);
function bool fTest(vec3 x) = true;
"""

# Maximal lines of F with respect to the medium and minor eigenvectors of the
# tensor data T itself (eqs. 16-18, strength eq. 22), and minimal surfaces of F
# with respect to T's minor eigenvector (eqs. 14-15, strength eq. 21).
MAXIMAL_LINE = """int fDim = 1;
function vec3 fStep(vec3 x) { // maximal lines w.r.t. T's medium, minor eigenvectors
  vec3{3} C = evecs(T(x));
  vec3 c0 = C{1};
  vec3 c1 = C{2};
  vec2 g = [c0•∇F(x), c1•∇F(x)];
  tensor[2,2] H = [[c0•∇⊗∇F(x)•c0, c0•∇⊗∇F(x)•c1],
                   [c1•∇⊗∇F(x)•c0, c1•∇⊗∇F(x)•c1]];
  vec2 s = -inv(H)•g;
  return s[0]*c0 + s[1]*c1;
}
function tensor[3,3] fPerp(vec3 x) {
  vec3{3} C = evecs(T(x));
  return C{0}⊗C{0};
}
function real fStrength(vec3 x) { // -rho_1 / (r_0 + |grad F|)
  vec3{3} C = evecs(T(x));
  vec3 c0 = C{1};
  vec3 c1 = C{2};
  tensor[2,2] H = [[c0•∇⊗∇F(x)•c0, c0•∇⊗∇F(x)•c1],
                   [c1•∇⊗∇F(x)•c0, c1•∇⊗∇F(x)•c1]];
  return -evals(H){1}/(fBias + |∇F(x)|);
}
function real fMask(vec3 x) = F(x);
function bool fTest(vec3 x) = true;
"""

MINIMAL_SURFACE = """int fDim = 2;
function vec3 fStep(vec3 x) { // minimal surfaces w.r.t. T's minor eigenvector
  vec3 c = evecs(T(x)){2};
  real f1 = ∇F(x)•c;
  real f2 = c•∇⊗∇F(x)•c;
  return -(f1/f2)*c;
}
function tensor[3,3] fPerp(vec3 x) {
  vec3 c = evecs(T(x)){2};
  return identity[3] - c⊗c;
}
function real fStrength(vec3 x) { // f'' / (r_0 + |grad F|)
  vec3 c = evecs(T(x)){2};
  return (c•∇⊗∇F(x)•c)/(fBias + |∇F(x)|);
}
function real fMask(vec3 x) = F(x);
function bool fTest(vec3 x) = true;
"""

# Crease lines of an isosurface of F (Sec. 5.3): ridge lines of the larger principal
# curvature K1 along its own principal direction d1 (App. D.1's collspan of G - K2 P),
# sampled on the isosurface F = isoval.  fStep is the isosurface step (along the normal)
# plus the 1-D Newton step of K1 along d1 (a direction in the tangent plane); the line
# runs along N x d1.
CREASE = """// Sec. 5.3: fields of surface curvature
field#4(3)[] F = c4hexic ⊛ clamp(vol); // C^4 scalar field
field#3(3)[3] N = -∇F/|∇F|;
field#3(3)[3,3] P = identity[3] - N⊗N; // evals=1,1,0
field#2(3)[3,3] G = P•(∇⊗N)•P; // evals=k1,k2,0
field#2(3)[] discrim = sqrt(2*G:G - trace(G)*trace(G));
field#2(3)[] K1 = (trace(G) + discrim)/2;
field#2(3)[] K2 = (trace(G) - discrim)/2;
field#2(3)[] KT = sqrt(K1^2 + K2^2);
"""
CREASE_FUNCS = """int fDim = 1;
// App. D.1: finds vector spanning 1D columnspace
function vec3 collspan(tensor[3,3] m) {
  vec3 ret = [0,0,0];
  vec3 c0 = m[:,0]; // extract columns
  vec3 c1 = m[:,1];
  vec3 c2 = m[:,2];
  vec3 c = c0;
  // learn which column is longest
  int which = 0;
  if (|c1| > |c|) { c = c1; which = 1; }
  if (|c2| > |c1|) { c = c2; which = 2; }
  // starting with longest column, add in other columns,
  // negating as needed to get longest (most accurate) sum
  if (0 == which) {
    ret = c0;
    ret += c1 if c1•c0 > 0 else -c1;
    ret += c2 if c2•c0 > 0 else -c2;
  } else if (1 == which) {
    ret = c1;
    ret += c0 if c0•c1 > 0 else -c0;
    ret += c2 if c2•c1 > 0 else -c2;
  } else { // 2 == which
    ret = c2;
    ret += c0 if c0•c2 > 0 else -c0;
    ret += c1 if c1•c2 > 0 else -c1;
  }
  // normalize result if possible
  return normalize(ret) if |ret|>0 else [0,0,0];
}
function vec3 fStep(vec3 x) { // onto the isosurface, then along d1 to the K1 maximum
  vec3 d1 = collspan(G(x) - K2(x)*P(x));
  real k1' = d1•∇K1(x);
  real k1'' = d1•(∇⊗∇K1(x))•d1;
  return (isoval - F(x))*∇F(x)/(∇F(x)•∇F(x)) - (k1'/k1'')*d1;
}
function tensor[3,3] fPerp(vec3 x) { // the crease line's tangent N x d1
  vec3 t = normalize(N(x) × collspan(G(x) - K2(x)*P(x)));
  return t⊗t;
}
function real fStrength(vec3 x) { // K1's ridge strength along d1
  vec3 d1 = collspan(G(x) - K2(x)*P(x));
  return -d1•(∇⊗∇K1(x))•d1;
}
function real fMask(vec3 x) = KT(x); // total curvature, as in Sec. 5.3's renderer
function bool fTest(vec3 x) = |∇F(x)| > 0;
"""

SCALAR_C4 = "field#4(3)[] F = c4hexic ⊛ clamp(vol);\n"
MODE = """// Sec. 5.2: the mode of the Hessian of the data
field#4(3)[] F0 = c4hexic ⊛ clamp(vol);
field#2(3)[3,3] E = ∇⊗∇F0 - identity[3]*trace(∇⊗∇F0)/3;
field#2(3)[] F = 3*sqrt(6)*det(E/|E|);
"""
Q = """// Sec. 5.4: the Q-criterion of a 3D flow
field#4(3)[3] V = c4hexic ⊛ clamp(vol);
field#3(3)[3,3] J = ∇⊗V;
field#3(3)[] F = (trace(J)^2 - trace(J•J))/2;
"""
SUJUDI_HAIMES = """// Sec. 5.4: the Sujudi-Haimes parallel vectors of V and J•V, with the
// discriminant of J (complex eigenvalues where it is negative) as the mask
field#4(3)[3] V = c4hexic ⊛ clamp(vol);
field#3(3)[3,3] J = ∇⊗V;
field#2(3)[] F = (V/|V|) • (J•V/|J•V|);
field#2(3)[] A = -trace(J);
field#2(3)[] B = (trace(J)^2 - trace(J•J))/2;
field#2(3)[] C = -det(J);
field#2(3)[] discrim = A^2*B^2 - 4*B^3 - 4*A^3*C + 18*A*B*C - 27*C^2;
"""
FA = """// Sec. 5.5: fractional anisotropy of the tensor field T
field#4(3)[3,3] T = c4hexic ⊛ clamp(vol);
field#4(3)[3,3] D = T - identity[3]*trace(T)/3;
field#4(3)[] F = sqrt(3.0/2.0)*|D|/|T|;
"""
SH_FUNCS = RIDGE_LINE.replace("function real fMask(vec3 x) = F(x);", "function real fMask(vec3 x) = -discrim(x);")

FEATURES = {
    "iso": Feature("isosurfaces (eq. 3)", "scalar", "field#2(3)[] F = bspln3 ⊛ clamp(vol);\n", ISO),
    "critical": Feature("critical points (eq. 8)", "scalar", SCALAR_C4, CRITICAL),
    "maxima": Feature("local maxima (Sec. 5.1)", "scalar", SCALAR_C4, MAXIMA),
    "ridge_surface": Feature("ridge surfaces (eqs. 9, 13, 20)", "scalar", SCALAR_C4, RIDGE_SURFACE),
    "ridge_line": Feature("ridge lines (eqs. 9, 12, 20)", "scalar", SCALAR_C4, RIDGE_LINE),
    "valley_surface": Feature("valley surfaces (eqs. 9, 12, 20)", "scalar", SCALAR_C4, VALLEY_SURFACE),
    "valley_line": Feature("valley lines (eqs. 9, 12, 20)", "scalar", SCALAR_C4, VALLEY_LINE),
    "mode_ridge_line": Feature("ridge lines of the Hessian's mode (Sec. 5.2)", "scalar", MODE, RIDGE_LINE),
    "crease_line": Feature("crease lines of isosurfaces (Sec. 5.3, App. D.1)", "scalar", CREASE, CREASE_FUNCS),
    "q_ridge_line": Feature("vortex cores: ridge lines of Q (Sec. 5.4)", "vector", Q, RIDGE_LINE),
    "sujudi_haimes": Feature("vortex cores: Sujudi-Haimes parallel vectors (Sec. 5.4)", "vector", SUJUDI_HAIMES,
                             SH_FUNCS),
    "fa_iso": Feature("isosurfaces of FA (Sec. 5.5)", "tensor", FA, ISO),
    "fa_ridge_surface": Feature("ridge surfaces of FA (Sec. 5.5)", "tensor", FA, RIDGE_SURFACE),
    "fa_ridge_line": Feature("ridge lines of FA (Sec. 5.5)", "tensor", FA, RIDGE_LINE),
    "fa_maximal_line": Feature("maximal lines of FA w.r.t. the tensor's eigenvectors (eqs. 16-18, 22)",
                               "tensor", FA, MAXIMAL_LINE),
    "fa_minimal_surface": Feature("minimal surfaces of FA w.r.t. the minor eigenvector (eqs. 14-15, 21)",
                                  "tensor", FA, MINIMAL_SURFACE),
}


def _swap(text: str, start: str, end: str, new: str) -> str:
    """text with the lines from the one starting with `start` through the one
    starting with `end` replaced by new."""
    lines = text.splitlines(keepends=True)
    i = next(k for k, ln in enumerate(lines) if ln.startswith(start))
    j = next(k for k, ln in enumerate(lines) if k >= i and ln.startswith(end))
    return "".join(lines[:i]) + new + "".join(lines[j + 1:])


def renderer(name: str, f: Feature) -> str:
    ty, what = DATA[f.data]
    text = (PAPER / "appA.diderot").read_text()
    text = text.replace('input image(3)[] vol ("data to render")', f'input {ty} vol ("{what} to render")')
    block = (f.fields + "field#0(3)[] Fcm = F; // colormap scalar field itself\n"
             "field#0(1)[3] CM = tent ⊛ clamp(cmap); // 1-D colormap field\n\n"
             f"// Specific to {f.title}:\n" + f.funcs)
    text = _swap(text, "field#2(3)[] F = bspln3", "function bool fTest", block)
    return _header(name, f, "Appendix A (volume renderer)") + text


def particles(name: str, f: Feature) -> str:
    ty, what = DATA[f.data]
    text = (PAPER / "appB.diderot").read_text()
    text = text.replace('input image(3)[] vol ("data to analyze")', f'input {ty} vol ("{what} to analyze")')
    block = f.fields + f"\n// Specific to {f.title}:\n" + f.funcs
    text = _swap(text, "field#2(3)[] F = bspln3", "function bool fTest", block)
    return _header(name, f, "Appendix B (particle system; needs --double)") + text


def _header(name: str, f: Feature, what: str) -> str:
    return (f"// {what}, sampling {f.title}.\n"
            f"// Generated by programs/features/generate.py ('{name}'): edit that, not this file.\n")


def programs() -> dict[str, str]:
    out = {}
    for name, f in FEATURES.items():
        out[f"render_{name}.diderot"] = renderer(name, f)
        out[f"particles_{name}.diderot"] = particles(name, f)
    return out


def main() -> None:
    for fname, text in programs().items():
        (HERE / fname).write_text(text)
    print(f"wrote {len(FEATURES) * 2} programs in {HERE}")


if __name__ == "__main__":
    main()
