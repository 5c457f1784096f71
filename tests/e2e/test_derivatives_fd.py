"""dcc's symbolic derivatives, up to 4th order, for every field expression of the
paper's programs: against central finite differences of the compiled program's own
lower-order probes, and against closed forms on data the kernels reproduce.

Fields (the definitions are read from programs/paper/*.diderot, so they are the
paper's text):

* basic: F, ∇F, ..., ∇⊗∇⊗∇⊗∇F of c4hexic and bspln5 scalar fields, up to ∇⊗∇F
  of bspln3, and V, ∇⊗V, ..., ∇⊗∇⊗∇⊗∇⊗V of a c4hexic vector field;
* Sec. 5.2 Hessian mode (sec52_mode): F0 to 3rd order, E and
  F = 3√6 det(E/|E|) to 2nd;
* Sec. 5.3 curvature (sec53_crease): N to 3rd order, P, G to 2nd, discrim, K1,
  K2, KT to 1st (their Hessians and ∇⊗∇⊗∇P are left out: each takes dcc
  15-25 s to compile);
* Sec. 5.4 Q-criterion (sec54_q): J = ∇⊗V and F = (tr(J)² − tr(J•J))/2, to 3rd;
* Sec. 5.4 Sujudi-Haimes (sec54_sh): J, F = (V/|V|)•(J•V/|J•V|), A, B, C,
  discrim, to 2nd;
* Appendix C PVO (appC, appC_hessian): a, b and P = (a/|a|)•(b/|b|), to 2nd;
* Sec. 4.1 feature functions (sec41_*): the steps and strengths built on ∇F,
  ∇⊗∇F, evecs, evals and inv.

Finite differences: each program probes, at every point of an `input vec3{}`
sequence, fields and their derivatives up to the order the continuity allows.
For each base point x (chosen so that the whole stencil stays inside one voxel
cell of every image, in index space: every probe is then one polynomial piece
of the kernel and the differenced probes are smooth across the stencil) the
points x ± s h e_k, s = 1, 1/2, 1/4, are probed too; the symbolic k-th
derivative S is compared with the central differences D_s of the (k−1)-th:

* D_s = S + c s²h² + O(h⁴), so the errors |D_s − S| must shrink by 4 ± 0.5 per
  halving of the step (a wrong S gives ratios near 1), wherever they are well
  above the Richardson/rounding level below;
* the Richardson value R = (4 D_{1/4} − D_{1/2})/3 = S + O(h⁴) must match S to
  within its own error estimate |R' − R| (R' = (4 D_{1/2} − D_1)/3, whose error
  is 16 times R's, so |R' − R| ≈ 15 |R − S|) plus a rounding allowance
  ROUND_K · ε · max|lower-order probe| / (h/4), and to RICH_RTOL relative to
  max |S| in any case.

Everything is built with --double and reads float64 NRRDs, on smooth analytic
data sampled on rotated, anisotropic grids (spacing 0.075-0.1).

Closed forms: c4hexic reproduces cubics exactly; bspln3 and bspln5, whose
moments Σ h(x−n)(x−n)^j are constant for j ≤ 3 resp. j ≤ 5 (checked below),
reproduce a polynomial p of degree ≤ 3 resp. ≤ 5 up to a polynomial of degree
deg(p) − 2, so their derivatives of order ≥ deg(p) − 1 are exact.  On such data
the outputs are compared, to EXACT_RTOL, with exact polynomial derivatives (a
small polynomial class below), with complex-step derivatives of the composite
formulas (exact to rounding), and with hand-derived formulas (curvature of a
cylinder, Sec. 4.1 steps on a quadratic).  tests/e2e/test_probe.py already
covers F, ∇F, ∇⊗∇F of c4hexic on float32 samples of a cubic; this file adds
float64 samples, 3rd and 4th derivatives, bspln3/bspln5, and composite fields.
The basic fields are also compared, to 4th order, with the numpy convolution
sums of tests/oracles/probe_np.py at arbitrary points.
"""

from __future__ import annotations

import itertools
import os
import re
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path

import nrrd
import numpy as np
import pytest

from dcc.data import synth
from dcc.kernels import get_kernel
from tests.e2e.conftest import ROOT, Compiled, dcc
from tests.oracles import probe_np

PAPER = ROOT / "programs" / "paper"
EPS = np.finfo(np.float64).eps
RICH_RTOL = 1e-5       # Richardson value vs S, relative to max |S| (measured: <= 3.1e-6, sh ∇⊗∇F)
ROUND_K = 1e3          # rounding allowance: ROUND_K * eps * max|lower-order probe| / smallest step
RATE_BAND = (3.5, 4.5)  # |D_s - S| / |D_{s/2} - S| for an O(h²) central difference
EXACT_RTOL = 1e-10     # closed forms, relative to max |want| (or to a stated reference scale)
INDEX_STEP = 0.08      # largest index-space displacement of the FD stencil (voxels)
FRACTION = (0.3, 0.7)  # base points' fractional index coordinates: the stencil stays in one cell

# --------------------------------------------------------------------------- data


def sample64(func: Callable[[np.ndarray], np.ndarray], shape, spacing, rotation=None, center=(0, 0, 0)):
    """synth.sample, but keeping float64 samples."""
    directions, origin = synth.centered_orientation(shape, spacing, rotation, center)
    values = func(synth.grid_positions(shape, directions, origin))
    return synth.Volume(np.ascontiguousarray(values, dtype=np.float64), directions, origin)


def write_volume64(vol: synth.Volume, path: Path) -> None:
    """A float64 NRRD of the volume (synth.write_nrrd always stores float32)."""
    data = np.asarray(vol.data, dtype=np.float64)
    if data.ndim > 3:
        data = np.moveaxis(data.reshape(*data.shape[:3], -1), -1, 0)
    header = synth.nrrd_header(vol, encoding="raw")
    header["type"] = "double"
    nrrd.write(str(path), np.asfortranarray(data), header, index_order="F")


def write_points(path: Path, x: np.ndarray) -> None:
    """A vec3{} dynamic sequence, float64 (axis 0 = components)."""
    nrrd.write(str(path), np.ascontiguousarray(np.asarray(x, dtype=np.float64).T),
               {"kinds": ["3-vector", "list"], "encoding": "raw"}, index_order="F")


def world_to_index(vol: synth.Volume) -> np.ndarray:
    return np.linalg.inv(vol.A)


def cell_points(vol: synth.Volume, n: int, rng: np.random.Generator, margin: int = 4) -> np.ndarray:
    """n world points at index i + f, f in FRACTION, at least `margin` voxels from the border."""
    size = np.array(vol.data.shape[:3])
    idx = rng.integers(margin, size - margin - 1, size=(n, 3)) + rng.uniform(*FRACTION, size=(n, 3))
    return idx @ vol.directions + vol.origin


def in_cells(vol: synth.Volume, x: np.ndarray, margin: int = 4) -> np.ndarray:
    """Which points lie in the FRACTION core of a cell of vol, `margin` voxels inside."""
    idx = (x - vol.origin) @ world_to_index(vol).T
    frac = idx % 1.0
    size = np.array(vol.data.shape[:3])
    return np.all((frac > FRACTION[0]) & (frac < FRACTION[1]) & (idx > margin) & (idx < size - margin - 1), axis=1)


def fd_points(vols: Sequence[synth.Volume], n: int, rng: np.random.Generator) -> np.ndarray:
    """n base points in the cores of cells of every volume."""
    x = cell_points(vols[0], 200 * n if len(vols) > 1 else n, rng)
    for v in vols[1:]:
        x = x[in_cells(v, x)]
    assert len(x) >= n, len(x)
    return x[:n]


def ball_points(n: int, radius: float, rng: np.random.Generator) -> np.ndarray:
    """n random points in the ball |x| < radius (inside every grid below: margin > 3 voxels)."""
    d = rng.normal(size=(n, 3))
    return d / np.linalg.norm(d, axis=1, keepdims=True) * radius * rng.uniform(0, 1, size=(n, 1)) ** (1 / 3)


def fd_step(*vols: synth.Volume) -> float:
    """World step h whose stencil moves at most INDEX_STEP voxels along any index axis."""
    return INDEX_STEP / max(np.abs(world_to_index(v)).max() for v in vols)


R_OBLIQUE = synth.rotation_matrix([1.0, -2.0, 0.7], 0.8)
R_OTHER = synth.rotation_matrix([0.3, 1.0, 1.6], 0.5)
SHAPE = (22, 20, 24)
SPACING = (0.09, 0.075, 0.085)


def smooth_scalar(p: np.ndarray) -> np.ndarray:
    """Sum of anisotropic Gaussians plus a sine product: generic (no symmetry), O(1)."""
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    f = 0.3 * np.sin(2.1 * x + 0.4) * np.cos(1.7 * y - 0.8 * z) + 0.2 * x * y - 0.15 * z
    for c, s, a in (((0.2, -0.1, 0.15), (0.35, 0.45, 0.3), 1.0),
                    ((-0.3, 0.25, -0.2), (0.5, 0.3, 0.4), -0.7),
                    ((0.1, 0.35, -0.3), (0.3, 0.4, 0.5), 0.5)):
        d = (p - np.array(c)) / np.array(s)
        f = f + a * np.exp(-0.5 * np.sum(d * d, axis=-1))
    return f


def smooth_vector(p: np.ndarray, seed: int = 0) -> np.ndarray:
    """A swirling vector field with a drift (|V| and |J•V| stay away from 0)."""
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    g = np.exp(-0.5 * ((x - 0.1) ** 2 + (y + 0.1) ** 2 + z ** 2) / 0.4 ** 2)
    k = 1.0 + 0.3 * seed
    return np.stack([-(y + 0.1) * g + 0.3 * np.sin(1.3 * k * z + 0.2) + 0.1 * x,
                     (x - 0.1) * g + 0.25 * np.cos(1.1 * x - 0.7 * k * z),
                     0.6 + 0.3 * np.sin(1.2 * x + 0.9 * y) * g - 0.2 * z * k + 0.1 * y * y], axis=-1)


# ----------------------------------------------------------- exact polynomials


class Poly:
    """A polynomial in world x, y, z: {(i, j, k): c} for c x^i y^j z^k (float64 or
    complex evaluation, exact derivatives)."""

    __slots__ = ("t",)

    def __init__(self, t=None):
        self.t = {k: v for k, v in (t or {}).items() if v != 0}

    @staticmethod
    def lift(o) -> Poly:
        return o if isinstance(o, Poly) else Poly({(0, 0, 0): float(o)})

    def __add__(self, o):
        t = dict(self.t)
        for k, v in Poly.lift(o).t.items():
            t[k] = t.get(k, 0.0) + v
        return Poly(t)

    __radd__ = __add__

    def __neg__(self):
        return Poly({k: -v for k, v in self.t.items()})

    def __sub__(self, o):
        return self + (-Poly.lift(o))

    def __rsub__(self, o):
        return Poly.lift(o) - self

    def __mul__(self, o):
        t: dict = {}
        for k1, v1 in self.t.items():
            for k2, v2 in Poly.lift(o).t.items():
                k = (k1[0] + k2[0], k1[1] + k2[1], k1[2] + k2[2])
                t[k] = t.get(k, 0.0) + v1 * v2
        return Poly(t)

    __rmul__ = __mul__

    def __truediv__(self, c: float):
        return self * (1.0 / c)

    def __pow__(self, n: int):
        out = Poly.lift(1.0)
        for _ in range(n):
            out = out * self
        return out

    def diff(self, a: int) -> Poly:
        t: dict = {}
        for k, v in self.t.items():
            if k[a]:
                e = list(k)
                e[a] -= 1
                t[tuple(e)] = t.get(tuple(e), 0.0) + v * k[a]
        return Poly(t)

    @property
    def degree(self) -> int:
        return max((sum(k) for k in self.t), default=0)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x)
        out = np.zeros(x.shape[:-1], dtype=np.result_type(x.dtype, np.float64))
        for (i, j, k), c in self.t.items():
            out = out + c * x[..., 0] ** i * x[..., 1] ** j * x[..., 2] ** k
        return out


def ptensor(polys, shape) -> np.ndarray:
    """An object array of Polys."""
    out = np.empty(shape, dtype=object)
    for i, p in zip(itertools.product(*map(range, shape)), polys):
        out[i] = Poly.lift(p)
    return out


def pgrad(T: np.ndarray, order: int = 1) -> np.ndarray:
    """∇⊗ applied `order` times to a tensor of Polys (new index last, as in Diderot)."""
    for _ in range(order):
        T = ptensor([p.diff(a) for p in T.flat for a in range(3)], T.shape + (3,))
    return T


def peval(T: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Tensor of Polys at points x (n, 3): shape (n, *T.shape)."""
    vals = [p(x) for p in T.flat]
    return np.stack(vals, axis=-1).reshape(x.shape[:-1] + T.shape)


def random_poly(rng: np.random.Generator, degree: int, scale: float = 1.0) -> Poly:
    """A polynomial with every monomial of total degree <= `degree`."""
    return Poly({e: scale * rng.uniform(-1, 1) for e in itertools.product(range(degree + 1), repeat=3)
                 if sum(e) <= degree})


def poly_volume(polys: np.ndarray, shape, spacing, rotation) -> synth.Volume:
    """float64 samples of a scalar Poly (shape ()) or a vector of Polys (shape (3,))."""
    return sample64(lambda p: peval(polys, p.reshape(-1, 3)).reshape(p.shape[:-1] + polys.shape),
                    shape, spacing, rotation)


def complex_step_grad(f: Callable[[np.ndarray], np.ndarray], x: np.ndarray) -> np.ndarray:
    """Exact-to-rounding gradient of an analytic f (complex-evaluable) at points x (n, 3):
    (n, *shape, 3)."""
    hc = 1e-30
    cols = [np.imag(f(x + 1j * hc * np.eye(3)[k])) / hc for k in range(3)]
    return np.stack(cols, axis=-1)


def cdot(u, v):
    """Σ u_i v_i over the last axis, without conjugation (complex-step safe)."""
    return np.sum(u * v, axis=-1)


def cnorm(u):
    return np.sqrt(cdot(u, u))


def det3(m):
    return (m[..., 0, 0] * (m[..., 1, 1] * m[..., 2, 2] - m[..., 1, 2] * m[..., 2, 1])
            - m[..., 0, 1] * (m[..., 1, 0] * m[..., 2, 2] - m[..., 1, 2] * m[..., 2, 0])
            + m[..., 0, 2] * (m[..., 1, 0] * m[..., 2, 1] - m[..., 1, 1] * m[..., 2, 0]))


# ----------------------------------------------------------------- programs


def tensor_type(shape: tuple[int, ...]) -> str:
    if not shape:
        return "real"
    if shape == (3,):
        return "vec3"
    return f"tensor[{','.join(map(str, shape))}]"


@dataclass
class Probe:
    name: str
    expr: str
    shape: tuple[int, ...]


def derivs(fld: str, shape: tuple[int, ...], top: int, low: int = 0) -> list[Probe]:
    """Probes of fld and its derivatives, orders low..top, named fld_d<k>."""
    out = []
    for k in range(low, top + 1):
        if not shape and k:
            expr = "∇⊗" * (k - 1) + f"∇{fld}(x0)"
        else:
            expr = "∇⊗" * k + f"{fld}(x0)"
        out.append(Probe(f"{fld}_d{k}", expr, shape + (3,) * k))
    return out


def paper_fields(program: str) -> str:
    """The field definitions of a paper program (without the colormap fields)."""
    text = (PAPER / f"{program}.diderot").read_text()
    stmts = re.findall(r"^field#[^;]*;", text, flags=re.M)
    stmts = [s for s in stmts if "cmap" not in s and " Fcm " not in s]
    assert stmts, program
    return "\n".join(stmts)


@dataclass
class Family:
    images: dict[str, tuple[int, ...]]          # input image name -> voxel shape
    fields: str
    probes: list[Probe]
    inside: tuple[str, ...]                      # fields whose domain must hold every point
    functions: str = ""
    extra_inputs: str = ""
    pairs: list[tuple[str, str]] = field(default_factory=list)   # (lower, higher) for FD

    def __post_init__(self):
        names = {p.name for p in self.probes}
        for p in self.probes:
            m = re.fullmatch(r"(.*)_d(\d+)", p.name)
            if m and int(m.group(2)) > 0 and f"{m.group(1)}_d{int(m.group(2)) - 1}" in names:
                self.pairs.append((f"{m.group(1)}_d{int(m.group(2)) - 1}", p.name))

    def source(self) -> str:
        imgs = "\n".join(f'input image(3)[{",".join(map(str, s))}] {n} ("volume {n}");'
                         for n, s in self.images.items())
        outs = "\n".join(f"  output {tensor_type(p.shape)} {p.name} = {p.expr};" for p in self.probes)
        ins = " && ".join(f"inside(x0, {f})" for f in self.inside)
        return f"""{imgs}
{self.extra_inputs}
input vec3{{}} xs ("probe positions");
{self.fields}
{self.functions}
strand probe(vec3 x0) {{
  output vec3 pos = x0;
  output bool ins = {ins};
{outs}
  update {{ stabilize; }}
}}
initially [ probe(xs{{i}}) | i in 0..length(xs)-1 ];
"""


def sec41_functions() -> str:
    """The Sec. 4.1 fStep/fStrength of the three sec41 programs, renamed fStepC/L/S."""
    out = []
    for prog, tag in (("sec41_critical", "C"), ("sec41_ridge_line", "L"), ("sec41_ridge_surface", "S")):
        text = (PAPER / f"{prog}.diderot").read_text()
        body = text[text.index("// Sec. 4.1"):text.index("// Computing ray")]
        out.append(body.replace("fStep", f"fStep{tag}").replace("fStrength", f"fStrength{tag}"))
    return "\n".join(out)


def scalars(names: Sequence[str], top: int) -> list[Probe]:
    return [p for f in names for p in derivs(f, (), top)]


FAMILIES: dict[str, Family] = {
    "basic": Family(
        images={"img": (), "vimg": (3,)},
        fields="field#4(3)[] F = c4hexic ⊛ img;\nfield#4(3)[] Fb = bspln5 ⊛ img;\n"
               "field#2(3)[] Fc = bspln3 ⊛ img;\nfield#4(3)[3] V = c4hexic ⊛ vimg;",
        probes=derivs("F", (), 4) + derivs("Fb", (), 4) + derivs("Fc", (), 2) + derivs("V", (3,), 4),
        inside=("F", "V")),
    "mode": Family(
        images={"img": ()}, fields=paper_fields("sec52_mode"),
        probes=derivs("F0", (), 3) + derivs("E", (3, 3), 2) + derivs("F", (), 2), inside=("F",)),
    "crease": Family(
        images={"img": ()}, fields=paper_fields("sec53_crease"),
        probes=derivs("F", (), 2) + derivs("N", (3,), 3) + derivs("P", (3, 3), 2) + derivs("G", (3, 3), 2)
        + scalars(("discrim", "K1", "K2", "KT"), 1), inside=("F",)),
    "q": Family(
        images={"img": (3,)}, fields=paper_fields("sec54_q"),
        probes=derivs("V", (3,), 1) + derivs("J", (3, 3), 3) + derivs("F", (), 3), inside=("F",)),
    "sh": Family(
        images={"img": (3,)}, fields=paper_fields("sec54_sh"),
        probes=derivs("V", (3,), 1) + derivs("J", (3, 3), 2) + scalars(("F", "A", "B", "C", "discrim"), 2),
        inside=("F",)),
    "pvo": Family(
        images={"A": (3,), "B": (3,)}, fields=paper_fields("appC"),
        probes=derivs("a", (3,), 2) + derivs("b", (3,), 2) + derivs("P", (), 2), inside=("a", "b")),
    "sec41": Family(
        images={"vol": ()}, fields=paper_fields("sec41_critical"),
        extra_inputs='input real fBias ("Bias in feature strength computing") = 0.0;',
        functions=sec41_functions(),
        probes=derivs("F", (), 2) + [Probe(f"step{t}", f"fStep{t}(x0)", (3,)) for t in "CLS"]
        + [Probe(f"strength{t}", f"fStrength{t}(x0)", ()) for t in "CLS"], inside=("F",)),
}
# the paper's definitions, as the FD families also check them: J = ∇⊗V
FAMILIES["q"].pairs.append(("V_d0", "J_d0"))
FAMILIES["sh"].pairs.append(("V_d0", "J_d0"))


@pytest.fixture(scope="module")
def build(tmp_path_factory):
    """get(name): the family's executable (--double, --check-ir).  All programs are compiled
    once per module, concurrently (a few are slow to compile), on the first request."""
    d = tmp_path_factory.mktemp("deriv_fd")

    def compile_one(name: str) -> Compiled:
        src = d / f"{name}.diderot"
        src.write_text(FAMILIES[name].source())
        r = dcc(src, "-o", d / name, "--check-ir", "--double")
        assert r.returncode == 0, f"dcc failed on {name}:\n{r.stderr}\n{src.read_text()}"
        return Compiled(d / name, d)

    order = sorted(FAMILIES, key=lambda n: n != "crease")     # the slowest first
    pool = ThreadPoolExecutor(max_workers=max(2, os.cpu_count() or 2))
    futures = {n: pool.submit(compile_one, n) for n in order}
    yield lambda name: futures[name].result()
    pool.shutdown(wait=True, cancel_futures=True)


def run_family(exe: Compiled, fam: Family, workdir: Path, vols: dict[str, synth.Volume],
               x: np.ndarray, args: Sequence = ()) -> dict[str, np.ndarray]:
    """Run at points x (n, 3); {probe name: (n, *shape)}, plus 'pos' and 'ins'."""
    argv: list = []
    for name, vol in vols.items():
        write_volume64(vol, workdir / f"{name}.nrrd")
        argv += [f"-{name}", workdir / f"{name}.nrrd"]
    write_points(workdir / "xs.nrrd", x)
    argv += ["-xs", workdir / "xs.nrrd", *args]
    shapes = {"pos": (3,), "ins": (), **{p.name: p.shape for p in fam.probes}}
    for n in shapes:
        argv += [f"-o-{n}", workdir / f"out-{n}.nrrd"]
    exe.run(*argv)
    out = {}
    for n, s in shapes.items():
        data, _ = nrrd.read(str(workdir / f"out-{n}.nrrd"), index_order="C")
        out[n] = np.asarray(data).reshape((len(x),) + s)
    np.testing.assert_array_equal(out["pos"], x)
    assert np.all(out["ins"]), "probe points must be inside the fields' domains"
    return out


# ------------------------------------------------------------ finite differences

STEPS = (1.0, 0.5, 0.25)     # the stencil's steps, in units of h
NSTENCIL = 1 + 6 * len(STEPS)


def stencil(x0: np.ndarray, h: float) -> np.ndarray:
    """(n, NSTENCIL, 3): x0, then x0 ± s h e_k for s in STEPS and k = 0, 1, 2."""
    offs = [np.zeros(3)] + [sgn * s * h * np.eye(3)[k] for s in STEPS for k in range(3) for sgn in (1, -1)]
    return x0[:, None, :] + np.array(offs)[None]


@dataclass
class FDResult:
    lower: str
    higher: str
    scale: float        # max |S| (S: the symbolic derivative)
    errs: list[float]   # max |D_s - S| for the central differences at the steps s in STEPS
    err_rich: float     # max |R - S|, R = (4 D_{1/4} - D_{1/2}) / 3
    est_rich: float     # max |R' - R|, R' = (4 D_{1/2} - D_1) / 3: about 15 |R - S|
    floor: float        # rounding allowance at the smallest step

    @property
    def ratios(self) -> list[float]:
        return [a / b if b > 0 else np.inf for a, b in zip(self.errs, self.errs[1:])]

    @property
    def allowed(self) -> float:
        return min(self.est_rich + self.floor, RICH_RTOL * self.scale)

    def __str__(self):
        errs = " ".join(f"{e / self.scale:8.2e}" for e in self.errs)
        ratios = " ".join(f"{r:5.2f}" for r in self.ratios)
        return (f"{self.lower:>9} -> {self.higher:<9} max|S| {self.scale:9.3g}  rel. FD err {errs}"
                f"  ratios {ratios}  Richardson {self.err_rich / self.scale:8.2e}"
                f" (allowed {self.allowed / self.scale:8.2e})")


def fd_compare(out: dict[str, np.ndarray], n: int, lower: str, higher: str, h: float,
               keep: np.ndarray | None = None) -> FDResult:
    """out[...] holds probes at stencil(x0, h) (n * NSTENCIL points, flattened)."""
    lo = out[lower].reshape((n, NSTENCIL) + out[lower].shape[1:])
    hi = out[higher].reshape((n, NSTENCIL) + out[higher].shape[1:])
    if keep is not None:
        lo, hi = lo[keep], hi[keep]
    sym = hi[:, 0]

    def central(j: int) -> np.ndarray:
        first, step = 1 + 6 * j, STEPS[j] * h
        return np.stack([(lo[:, first + 2 * k] - lo[:, first + 2 * k + 1]) / (2 * step) for k in range(3)], axis=-1)

    d = [central(j) for j in range(len(STEPS))]
    rich = [(4 * b - a) / 3 for a, b in zip(d, d[1:])]
    return FDResult(lower, higher, float(np.max(np.abs(sym))), [float(np.max(np.abs(x - sym))) for x in d],
                    float(np.max(np.abs(rich[-1] - sym))), float(np.max(np.abs(rich[-1] - rich[-2]))),
                    ROUND_K * EPS * float(np.max(np.abs(lo))) / (STEPS[-1] * h))


def check_fd(res: FDResult) -> None:
    print(res)
    assert np.isfinite(res.err_rich) and res.scale > 0, res
    assert res.err_rich <= res.allowed, f"symbolic derivative disagrees with FD: {res}"
    for err, ratio in zip(res.errs[1:], res.ratios):
        if err > 100 * res.allowed:
            assert RATE_BAND[0] <= ratio <= RATE_BAND[1], f"FD error does not shrink like h^2: {res}"


def fd_data(name: str) -> tuple[dict[str, synth.Volume], int]:
    """Smooth analytic volumes for a family, and the number of base points."""
    scalar = sample64(smooth_scalar, SHAPE, SPACING, R_OBLIQUE)
    vector = sample64(smooth_vector, SHAPE, SPACING, R_OBLIQUE)
    if name == "basic":   # the vector field on a second, differently oriented grid
        return {"img": scalar, "vimg": sample64(smooth_vector, (20, 22, 21), (0.08, 0.1, 0.07), R_OTHER)}, 16
    if name in ("mode", "crease"):
        return {"img": scalar}, 24
    if name in ("q", "sh"):
        return {"img": vector}, 24
    if name == "pvo":
        return {"A": vector,
                "B": sample64(lambda p: smooth_vector(p[..., ::-1], seed=2), (20, 22, 21), (0.08, 0.1, 0.07),
                              R_OTHER)}, 24
    raise KeyError(name)


def well_conditioned(name: str, base: dict[str, np.ndarray]) -> np.ndarray:
    """Base points away from the composite fields' singular sets (|E| = 0, |∇F| = 0,
    umbilics, |V| = 0, |J•V| = 0, |a| = 0, |b| = 0), where higher derivatives blow up."""
    n = len(base["pos"])

    def norm(v):
        return np.linalg.norm(v.reshape(n, -1), axis=1)

    def big(v, frac=0.3):
        return norm(v) > frac * np.median(norm(v))
    keep = np.ones(n, dtype=bool)
    if name == "mode":
        keep &= big(base["E_d0"])
    if name == "crease":
        keep &= big(base["F_d1"]) & big(base["discrim_d0"])
    if name == "sh":
        keep &= big(base["V_d0"]) & big(np.einsum("nij,nj->ni", base["J_d0"], base["V_d0"]))
    if name == "pvo":
        keep &= big(base["a_d0"]) & big(base["b_d0"])
    return keep


@pytest.mark.parametrize("name", ["basic", "mode", "crease", "q", "sh", "pvo"])
def test_symbolic_derivatives_match_finite_differences(build, tmp_path, name):
    fam = FAMILIES[name]
    vols, n = fd_data(name)
    x0 = fd_points(list(vols.values()), n, np.random.default_rng(7))
    h = fd_step(*vols.values())
    out = run_family(build(name), fam, tmp_path, vols, stencil(x0, h).reshape(-1, 3))
    base = {k: v.reshape((n, NSTENCIL) + v.shape[1:])[:, 0] for k, v in out.items()}
    keep = well_conditioned(name, base)
    assert keep.sum() >= n // 2, keep
    print(f"{name}: {keep.sum()} base points, h = {h:.4g}")
    for lower, higher in fam.pairs:
        check_fd(fd_compare(out, n, lower, higher, h, keep))
    if "J_d0" in base:      # J = ∇⊗V probes the same as ∇⊗V
        np.testing.assert_allclose(base["J_d0"], base["V_d1"], rtol=0, atol=1e-14 * np.abs(base["V_d1"]).max())


# ------------------------------------------------------------------- closed forms


def oracle_derivs(path: Path, kernel: str, x: np.ndarray, top: int) -> list[np.ndarray]:
    """World derivatives of orders 0..top from tests/oracles/probe_np.py's convolution sums."""
    data, M, t = probe_np.load_nrrd_world(path)
    return probe_np.probe_derivs(data, M, t, kernel, x, max_deriv=top)


def test_basic_probes_match_convolution_oracle(build, tmp_path):
    """Orders 0-4 (c4hexic, bspln5, and the c4hexic vector field) and 0-2 (bspln3) at arbitrary
    points (not only cell cores: the kernel pieces switch between points) against the numpy
    convolution sums; test_probe.py covers orders 0-2 of scalar fields only."""
    vols, _ = fd_data("basic")
    x = ball_points(40, 0.45, np.random.default_rng(23))
    out = run_family(build("basic"), FAMILIES["basic"], tmp_path, vols, x)
    for fld, kernel, top, img in (("F", "c4hexic", 4, "img"), ("Fb", "bspln5", 4, "img"),
                                  ("Fc", "bspln3", 2, "img"), ("V", "c4hexic", 4, "vimg")):
        want = oracle_derivs(tmp_path / f"{img}.nrrd", kernel, x, top)
        for k in range(top + 1):
            compare_exact(out[f"{fld}_d{k}"], want[k], f"oracle: {fld} ({kernel}) order {k}")



def test_kernel_moments_behind_the_exactness_claims():
    """Σ_n h(x−n)(x−n)^j, in exact arithmetic, is constant in x for j ≤ 3 (bspln3: 1, 0, 1/3,
    0; c4hexic: 1, 0, 0, 0) and j ≤ 5 (bspln5: 1, 0, 1/2, 0, 7/10, 0), and not for the next
    even j."""
    xs = [Fraction(k, 7) for k in range(7)]
    for name, const in (("bspln3", ["1", "0", "1/3", "0"]), ("bspln5", ["1", "0", "1/2", "0", "7/10", "0"]),
                        ("c4hexic", ["1", "0", "0", "0"])):
        k = get_kernel(name)
        offsets = range(-k.support, k.support + 1)

        def moment(x, j):
            return sum(k.value(x - n) * (x - n) ** j for n in offsets)
        for j, c in enumerate(const):
            assert all(moment(x, j) == Fraction(c) for x in xs), (name, j)
        assert len({moment(x, len(const)) for x in xs}) > 1, name


def compare_exact(got: np.ndarray, want: np.ndarray, what, ref: float = 0.0) -> float:
    """max |got − want| ≤ EXACT_RTOL · max(max|want|, ref); ref: the scale for a want that is 0."""
    scale = max(float(np.max(np.abs(want))), ref)
    err = float(np.max(np.abs(got - want)))
    print(f"{what:<36} max|want| {float(np.max(np.abs(want))):9.3g}  max err {err:9.2e}  rel {err / scale:8.2e}")
    assert np.all(np.isfinite(got)), what
    assert err <= EXACT_RTOL * scale, (what, err, scale)
    return err


def zero_ref(lower: np.ndarray, *vols: synth.Volume) -> float:
    """Scale for a derivative that should be 0: the order below's scale times the largest
    world-to-index factor (one more derivative)."""
    return float(np.max(np.abs(lower))) * max(np.abs(world_to_index(v)).max() for v in vols)


EXACT_ORDERS = {            # data degree -> {scalar field: derivative orders that are exact}
    3: {"F": range(0, 5), "Fb": range(2, 5), "Fc": range(2, 3)},
    4: {"Fb": range(3, 5)},
    5: {"Fb": range(4, 5)},
}


@pytest.mark.parametrize("degree", [3, 4, 5])
def test_reproduced_polynomials_scalar_and_vector(build, tmp_path, degree):
    """Scalar fields of a degree-3/4/5 polynomial (c4hexic, bspln5, bspln3): the orders the
    kernels reproduce match the polynomial's derivatives; the c4hexic vector field of a cubic
    vector polynomial matches at orders 0-4 (the 4th derivative is 0)."""
    rng = np.random.default_rng(degree)
    p = ptensor([random_poly(rng, degree)], ())
    pv = ptensor([random_poly(rng, 3) for _ in range(3)], (3,))
    vols = {"img": poly_volume(p, SHAPE, SPACING, R_OBLIQUE),
            "vimg": poly_volume(pv, (20, 22, 21), (0.08, 0.1, 0.07), R_OTHER)}
    x = ball_points(40, 0.45, rng)
    out = run_family(build("basic"), FAMILIES["basic"], tmp_path, vols, x)
    for fld, orders in EXACT_ORDERS[degree].items():
        for k in orders:
            ref = zero_ref(peval(pgrad(p, k - 1), x), vols["img"]) if k > degree else 0.0
            compare_exact(out[f"{fld}_d{k}"], peval(pgrad(p, k), x), f"{fld} order {k}, degree {degree}", ref)
    if degree == 3:
        for k in range(5):
            ref = zero_ref(peval(pgrad(pv, 3), x), vols["vimg"]) if k == 4 else 0.0
            compare_exact(out[f"V_d{k}"], peval(pgrad(pv, k), x), f"V order {k}, cubic", ref)


def test_q_and_sh_of_cubic_vector_field(build, tmp_path):
    """Sec. 5.4 on V a cubic (c4hexic reproduces it): J = ∇⊗V is quadratic, so Q, A, B, C and
    the discriminant are polynomials: J and Q to their 3rd derivatives, A, B, C, discrim to
    their 2nd; the Sujudi-Haimes F and ∇F by complex step."""
    rng = np.random.default_rng(11)
    V = ptensor([random_poly(rng, 3, 0.8) + (0.5 if c == 2 else 0.0) for c in range(3)], (3,))
    J = pgrad(V)
    trJ = np.trace(J)
    Q = (trJ ** 2 - np.trace(J @ J)) / 2
    A, B, C = -trJ, Q, -det3(J)
    disc = A ** 2 * B ** 2 - 4 * B ** 3 - 4 * A ** 3 * C + 18 * A * B * C - 27 * C ** 2
    vol = poly_volume(V, SHAPE, SPACING, R_OBLIQUE)
    x = ball_points(30, 0.45, rng)
    out = run_family(build("q"), FAMILIES["q"], tmp_path, {"img": vol}, x)
    for k in range(4):
        ref = zero_ref(peval(pgrad(J, 2), x), vol) if k == 3 else 0.0
        compare_exact(out[f"J_d{k}"], peval(pgrad(J, k), x), f"q: J order {k}", ref)
        compare_exact(out[f"F_d{k}"], peval(pgrad(ptensor([Q], ()), k), x), f"q: Q order {k}")
    out = run_family(build("sh"), FAMILIES["sh"], tmp_path, {"img": vol}, x)
    for nm, poly in (("A", A), ("B", B), ("C", C), ("discrim", disc)):
        for k in range(3):
            compare_exact(out[f"{nm}_d{k}"], peval(pgrad(ptensor([poly], ()), k), x), f"sh: {nm} order {k}")

    def sh(xx):     # Sujudi-Haimes F = (V/|V|)•(J•V/|J•V|)
        v, j = peval(V, xx), peval(J, xx)
        jv = np.einsum("...ij,...j->...i", j, v)
        return cdot(v / cnorm(v)[..., None], jv / cnorm(jv)[..., None])
    compare_exact(out["F_d0"], sh(x), "sh: F order 0")
    compare_exact(out["F_d1"], complex_step_grad(sh, x), "sh: F order 1")


def test_hessian_mode_of_cubic(build, tmp_path):
    """Sec. 5.2 on a cubic F0 (exact): F0 to 3rd order and E to 2nd (0) are polynomials; the mode
    F = 3√6 det(E/|E|) and its gradient by complex step."""
    rng = np.random.default_rng(5)
    F0 = ptensor([random_poly(rng, 3)], ())
    H = pgrad(F0, 2)
    tr = np.trace(H)
    E = ptensor([H[i, j] - (tr / 3 if i == j else 0.0) for i in range(3) for j in range(3)], (3, 3))
    vol = poly_volume(F0, SHAPE, SPACING, R_OBLIQUE)
    x = ball_points(30, 0.45, rng)
    out = run_family(build("mode"), FAMILIES["mode"], tmp_path, {"img": vol}, x)
    for k in range(4):
        compare_exact(out[f"F0_d{k}"], peval(pgrad(F0, k), x), f"mode: F0 order {k}")
    for k in range(3):
        ref = zero_ref(peval(pgrad(E, 1), x), vol) if k == 2 else 0.0
        compare_exact(out[f"E_d{k}"], peval(pgrad(E, k), x), f"mode: E order {k}", ref)

    def mode(xx):
        e = peval(E, xx)
        return 3 * np.sqrt(6) * det3(e / np.sqrt(np.sum(e * e, axis=(-2, -1)))[..., None, None])
    compare_exact(out["F_d0"], mode(x), "mode: F order 0")
    compare_exact(out["F_d1"], complex_step_grad(mode, x), "mode: F order 1")


def curvature_formulas(g: np.ndarray, H: np.ndarray) -> dict[str, np.ndarray]:
    """Sec. 5.3's N, P, G, discrim, K1, K2, KT from a gradient g (n, 3) and Hessian H (n, 3, 3),
    written out by hand (∇⊗N = −(H/|g| − g⊗(g•H)/|g|³)); complex-step safe."""
    gn = cnorm(g)
    N = -g / gn[:, None]
    gH = np.einsum("ni,nij->nj", g, H)
    dN = -(H / gn[:, None, None] - np.einsum("ni,nj->nij", g, gH) / gn[:, None, None] ** 3)
    P = np.eye(3) - np.einsum("ni,nj->nij", N, N)
    G = P @ dN @ P
    trG = np.trace(G, axis1=1, axis2=2)
    disc = np.sqrt(2 * np.sum(G * G, axis=(1, 2)) - trG * trG)
    K1, K2 = (trG + disc) / 2, (trG - disc) / 2
    return {"N": N, "P": P, "G": G, "discrim": disc, "K1": K1, "K2": K2, "KT": np.sqrt(K1 ** 2 + K2 ** 2)}


def test_curvature_of_cubic_and_cylinder(build, tmp_path):
    """Sec. 5.3 on a generic cubic F (exact): every curvature field and its gradient against
    formulas on the exact polynomial (gradients by complex step); on the cylinder F = x² + y²
    (ρ = |(x, y)|, n = (x, y, 0)/ρ, t = (−y, x, 0)/ρ): N = −n, ∇⊗N = −(I₂ − n⊗n)/ρ,
    P = I − n⊗n, G = −t⊗t/ρ, ∇⊗G (by hand below), K1 = 0, K2 = −1/ρ, KT = discrim = 1/ρ
    and their gradients ±(x, y, 0)/ρ³."""
    rng = np.random.default_rng(3)
    F = ptensor([random_poly(rng, 3) + Poly({(1, 0, 0): 2.0})], ())   # |∇F| stays away from 0
    g, H = pgrad(F, 1), pgrad(F, 2)
    vol = poly_volume(F, SHAPE, SPACING, R_OBLIQUE)
    x = ball_points(40, 0.45, rng)
    want = curvature_formulas(peval(g, x), peval(H, x))
    x = x[(want["discrim"] > 0.1 * np.median(want["discrim"])) & (np.linalg.norm(peval(g, x), axis=1) > 0.5)]
    assert len(x) >= 20
    out = run_family(build("crease"), FAMILIES["crease"], tmp_path, {"img": vol}, x)
    for k in range(3):
        compare_exact(out[f"F_d{k}"], peval(pgrad(F, k), x), f"crease cubic: F order {k}")
    for nm in ("N", "P", "G", "discrim", "K1", "K2", "KT"):
        compare_exact(out[f"{nm}_d0"], curvature_formulas(peval(g, x), peval(H, x))[nm], f"crease cubic: {nm}")
        grad = complex_step_grad(lambda xx, nm=nm: curvature_formulas(peval(g, xx), peval(H, xx))[nm], x)
        compare_exact(out[f"{nm}_d1"], grad, f"crease cubic: ∇{nm}")

    cyl = ptensor([Poly({(2, 0, 0): 1.0, (0, 2, 0): 1.0})], ())
    vol = poly_volume(cyl, SHAPE, SPACING, R_OTHER)
    x = ball_points(80, 0.45, rng)
    x = x[np.hypot(x[:, 0], x[:, 1]) > 0.25]
    out = run_family(build("crease"), FAMILIES["crease"], tmp_path, {"img": vol}, x)
    rho = np.hypot(x[:, 0], x[:, 1])
    r = np.concatenate([x[:, :2], np.zeros((len(x), 1))], axis=1)
    n = r / rho[:, None]
    t = np.stack([-n[:, 1], n[:, 0], np.zeros(len(x))], axis=1)
    I2 = np.diag([1.0, 1.0, 0.0])

    def outer(u, v):
        return np.einsum("ni,nj->nij", u, v)
    # ∂_k t_i = −n_i t_k/ρ and ∂_k ρ = n_k, so
    # ∂_k G_ij = −(∂_k t_i t_j + t_i ∂_k t_j)/ρ + t_i t_j n_k/ρ²
    dt = -np.einsum("ni,nk->nik", n, t) / rho[:, None, None]
    rho4 = rho[:, None, None, None]
    dG = -(np.einsum("nik,nj->nijk", dt, t) + np.einsum("ni,njk->nijk", t, dt)) / rho4 \
        + np.einsum("nij,nk->nijk", outer(t, t), n) / rho4 ** 2
    exact = {
        "N_d0": -n, "N_d1": -(I2 - outer(n, n)) / rho[:, None, None], "P_d0": np.eye(3) - outer(n, n),
        "G_d0": -outer(t, t) / rho[:, None, None], "G_d1": dG,
        "K2_d0": -1 / rho, "K2_d1": r / rho[:, None] ** 3,
        "KT_d0": 1 / rho, "KT_d1": -r / rho[:, None] ** 3,
        "discrim_d0": 1 / rho, "discrim_d1": -r / rho[:, None] ** 3,
    }
    for nm, w in exact.items():
        compare_exact(out[nm], w, f"cylinder: {nm}")
    compare_exact(out["K1_d0"], 0 * rho, "cylinder: K1_d0", ref=float(np.max(1 / rho)))
    compare_exact(out["K1_d1"], 0 * r, "cylinder: K1_d1", ref=float(np.max(1 / rho ** 2)))


def test_pvo_of_affine_fields(build, tmp_path):
    """Appendix C: a, b affine (bspln3 reproduces them) on two grids; P = (a/|a|)•(b/|b|):
    P and ∇P by complex step and by the paper's formula (27), ∇⊗∇P by complex step of (27)."""
    rng = np.random.default_rng(13)

    def affine(const):
        return ptensor([Poly({(0, 0, 0): const[c], (1, 0, 0): rng.uniform(-1, 1), (0, 1, 0): rng.uniform(-1, 1),
                              (0, 0, 1): rng.uniform(-1, 1)}) for c in range(3)], (3,))
    a, b = affine([1.5, 0.2, -0.3]), affine([-0.4, 1.2, 0.5])
    ja, jb = pgrad(a), pgrad(b)
    vols = {"A": poly_volume(a, SHAPE, SPACING, R_OBLIQUE),
            "B": poly_volume(b, (20, 22, 21), (0.08, 0.1, 0.07), R_OTHER)}
    x = ball_points(80, 0.45, rng)
    x = x[(np.linalg.norm(peval(a, x), axis=1) > 0.4) & (np.linalg.norm(peval(b, x), axis=1) > 0.4)]
    assert len(x) >= 20
    out = run_family(build("pvo"), FAMILIES["pvo"], tmp_path, vols, x)

    def P(xx):
        u, v = peval(a, xx), peval(b, xx)
        return cdot(u / cnorm(u)[..., None], v / cnorm(v)[..., None])

    def gradP(xx):   # the paper's (27)
        u, v, Ju, Jv = peval(a, xx), peval(b, xx), peval(ja, xx), peval(jb, xx)
        a_jb, b_ja = np.einsum("...c,...ci->...i", u, Jv), np.einsum("...c,...ci->...i", v, Ju)
        a_ja, b_jb = np.einsum("...c,...ci->...i", u, Ju), np.einsum("...c,...ci->...i", v, Jv)
        ab, aa, bb = cdot(u, v), cdot(u, u), cdot(v, v)
        return (a_jb + b_ja - ab[..., None] * (a_ja / aa[..., None] + b_jb / bb[..., None])) \
            / np.sqrt(aa * bb)[..., None]
    for nm, f in (("a", a), ("b", b)):
        for k in range(2):
            compare_exact(out[f"{nm}_d{k}"], peval(pgrad(f, k), x), f"pvo: {nm} order {k}")
        compare_exact(out[f"{nm}_d2"], 0 * out[f"{nm}_d2"], f"pvo: {nm} order 2",
                      ref=zero_ref(peval(pgrad(f, 1), x), *vols.values()))
    compare_exact(out["P_d0"], P(x), "pvo: P")
    compare_exact(out["P_d1"], complex_step_grad(P, x), "pvo: ∇P")
    compare_exact(out["P_d1"], gradP(x), "pvo: ∇P, formula (27)")
    compare_exact(out["P_d2"], complex_step_grad(gradP, x), "pvo: ∇⊗∇P")


def test_sec41_feature_steps_on_quadratic(build, tmp_path):
    """Sec. 4.1 with bspln3 as in the paper, on F = ½(x−c)ᵀH(x−c) with eigenvalues
    λ0 > λ1 > λ2 (all < 0): bspln3 ⊛ quadratic is the quadratic plus a constant, so ∇F and
    ∇⊗∇F are exact and so are the steps: critical point x + fStep(x) = c; ridge line
    x + fStep(x) = c + ((x−c)•e0) e0; ridge surface x + fStep(x) = x − ((x−c)•e2) e2;
    strengths |∇⊗∇F|, −λ1/(fBias + |∇F|), −λ2/(fBias + |∇F|)."""
    rng = np.random.default_rng(17)
    R = synth.rotation_matrix([0.4, -0.3, 1.0], 0.9)
    lam = np.array([-0.4, -1.3, -2.9])
    Hm = R @ np.diag(lam) @ R.T
    c = np.array([0.05, -0.1, 0.08])
    X = [Poly({e: 1.0}) - c[a] for a, e in enumerate(((1, 0, 0), (0, 1, 0), (0, 0, 1)))]
    F = ptensor([sum(0.5 * Hm[i, j] * X[i] * X[j] for i in range(3) for j in range(3))], ())
    vol = poly_volume(F, SHAPE, SPACING, R_OBLIQUE)
    x = ball_points(30, 0.45, rng)
    bias = 0.1
    out = run_family(build("sec41"), FAMILIES["sec41"], tmp_path, {"vol": vol}, x, ("-fBias", bias))
    d = x - c
    g = d @ Hm.T
    compare_exact(out["F_d1"], g, "sec41: ∇F")
    compare_exact(out["F_d2"], np.broadcast_to(Hm, (len(x), 3, 3)), "sec41: ∇⊗∇F")
    e = R.T    # rows: unit eigenvectors of λ0, λ1, λ2
    compare_exact(out["stepC"] + d, 0 * d, "sec41: critical, x + step − c", ref=float(np.abs(d).max()))
    compare_exact(out["stepL"] + d, np.outer(d @ e[0], e[0]), "sec41: ridge line, x + step − c")
    compare_exact(out["stepS"] + d, d - np.outer(d @ e[2], e[2]), "sec41: ridge surface, x + step − c")
    gn = np.linalg.norm(g, axis=1)
    compare_exact(out["strengthC"], np.full(len(x), np.linalg.norm(Hm)), "sec41: |∇⊗∇F|")
    compare_exact(out["strengthL"], -lam[1] / (bias + gn), "sec41: ridge line strength")
    compare_exact(out["strengthS"], -lam[2] / (bias + gn), "sec41: ridge surface strength")
