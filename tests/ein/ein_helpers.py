"""Shared builders and hypothesis strategies for the EIN tests."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

from dcc.ein import (
    OP1_FUNCS,
    Add,
    Apply,
    C,
    Clamp,
    Const,
    Conv,
    Delta,
    Div,
    Ein,
    Eps2,
    Epsilon,
    Field,
    ImageValue,
    Lift,
    Neg,
    Op1,
    PowInt,
    Probe,
    Prod,
    Sub,
    Sum,
    Tensor,
    V,
    compose,
    evaluate,
    ops,
)
from dcc.kernels import KERNELS

# ---- tensor EINs built from templates -------------------------------------------------------

SHAPES = [(), (2,), (3,), (2, 2), (3, 3)]


def leaf(shape: tuple[int, ...]) -> Ein:
    return ops.param(shape)


@st.composite
def tensor_ein(draw, shape: tuple[int, ...], depth: int = 3) -> Ein:
    """A random composition of tensor templates with result `shape`."""
    if depth <= 0 or draw(st.integers(0, 4)) == 0:
        return leaf(shape)
    sub = lambda s: tensor_ein(s, depth - 1)
    choices = _choices(shape)
    _name, arg_shapes, op = draw(st.sampled_from(choices))
    args = [draw(sub(s)) if s is not None else None for s in arg_shapes]
    return compose(op, args)


def _pos_scalar() -> Ein:
    """exp(s): a scalar that is never zero (safe denominator)."""
    return ops.op1("exp")


def _choices(shape: tuple[int, ...]) -> list:
    """(name, argument shapes, template) producing `shape`; None = keep the parameter."""
    out = [
        ("add", [shape, shape], ops.add(shape)),
        ("sub", [shape, shape], ops.sub(shape)),
        ("neg", [shape], ops.neg(shape)),
        ("scale", [(), shape], ops.scale(shape)),
        ("modulate", [shape, shape], ops.modulate(shape)),
        ("clamp", [(), (), shape], ops.clamp(shape)),
    ]
    div = compose(ops.div_scalar(shape), [None, _pos_scalar()])
    out.append(("div", [shape, ()], div))
    if shape == ():
        out += [
            ("inner3", [(3,), (3,)], ops.inner((3,), (3,))),
            ("norm3", [(3,)], ops.norm((3,))),
            ("normM", [(3, 3)], ops.norm((3, 3))),
            ("abs", [()], ops.norm(())),
            ("trace", [(3, 3)], ops.trace(3)),
            ("det2", [None], ops.det(2)),
            ("det3", [None], ops.det(3)),
            ("cross2", [(2,), (2,)], ops.cross(2)),
            ("colon", [(3, 3), (3, 3)], ops.colon((3, 3), (3, 3))),
            ("pow", [()], ops.pow_int(3)),
            ("sin", [()], ops.op1("sin")),
            ("atan", [()], ops.op1("atan")),
            ("sgn", [()], ops.op1("sgn")),
            ("vi", [(3,)], ops.select((3,), (1,))),
        ]
    elif shape in ((2,), (3,)):
        d = shape[0]
        out += [
            ("mv", [(d, d), shape], ops.inner((d, d), shape)),
            ("vm", [shape, (d, d)], ops.inner(shape, (d, d))),
            ("normalize", [shape], ops.normalize(shape)),
            ("column", [(d, d)], ops.select((d, d), (None, 0))),
            ("row", [(d, d)], ops.select((d, d), (d - 1, None))),
        ]
        if d == 3:
            out.append(("cross", [shape, shape], ops.cross(3)))
    else:
        d = shape[0]
        out += [
            ("outer", [(d,), (d,)], ops.outer((d,), (d,))),
            ("mm", [shape, shape], ops.inner(shape, shape)),
            ("transpose", [shape], ops.transpose(d, d)),
            ("plus_id", [shape], compose(ops.add(shape), [None, ops.identity(d)])),
        ]
    return out


def tensor_args(ein: Ein, seed: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [rng.uniform(-1.5, 1.5, size=p.shape) for p in ein.params]


# ---- raw terms (printing) --------------------------------------------------------------------

_idx = st.one_of(st.builds(V, st.integers(0, 6)), st.builds(C, st.integers(0, 2)))
_alpha = st.lists(_idx, max_size=3).map(tuple)
_fracs = st.fractions(min_value=-5, max_value=5, max_denominator=7)
_leaves = st.one_of(
    st.builds(Const, _fracs),
    st.builds(Tensor, st.integers(0, 4), _alpha),
    st.builds(Field, st.integers(0, 4), _alpha),
    st.builds(Conv, st.integers(0, 4), _alpha, st.integers(0, 4), _alpha),
    st.builds(Delta, _idx, _idx),
    st.builds(Epsilon, _idx, _idx, _idx),
    st.builds(Eps2, _idx, _idx),
)
_binds = st.lists(st.tuples(st.integers(3, 9), st.integers(0, 1), st.integers(1, 3)), min_size=1, max_size=2)


def _compound(kids):
    many = st.lists(kids, min_size=2, max_size=4).map(tuple)
    return st.one_of(
        st.builds(Add, many), st.builds(Prod, many), st.builds(Neg, kids),
        st.builds(Sub, kids, kids), st.builds(Div, kids, kids),
        st.builds(PowInt, kids, st.integers(-3, 4)), st.builds(Op1, st.sampled_from(OP1_FUNCS), kids),
        st.builds(Clamp, kids, kids, kids), st.builds(Lift, kids),
        st.builds(Apply, _alpha, kids), st.builds(Probe, kids, st.integers(0, 5)),
        st.builds(Sum, _binds.map(tuple), kids),
    )


raw_terms = st.recursive(_leaves, _compound, max_leaves=12)

# ---- images and fields ----------------------------------------------------------------------------


def rotation(rng: np.random.Generator, d: int) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(d, d)))
    return q * np.sign(np.diag(r))


def random_image(rng: np.random.Generator, dim: int, shape: tuple[int, ...] = (), size: int = 9,
                 skew: bool = True) -> ImageValue:
    """Random voxels; M a rotation times anisotropic scales (world -> index), centre at x = 0."""
    data = rng.normal(size=(size,) * dim + tuple(shape))
    scales = rng.uniform(0.8, 1.4, size=dim)
    M = (np.diag(scales) @ rotation(rng, dim)) if skew else np.eye(dim)
    return ImageValue(data, M, np.full(dim, (size - 1) / 2))


def field(kernel: str, dim: int, shape: tuple[int, ...], image: ImageValue) -> tuple[Ein, list]:
    """conv(image, kernel) as a field Ein with its argument list."""
    return ops.conv(dim, shape), [image, KERNELS[kernel]]


def probe_of(f: Ein, dim: int) -> Ein:
    """λ(f's params, x)⟨Probe(f)⟩."""
    return compose(ops.probe(dim, f.index), [f, None])


def central_diff(ein: Ein, args: list, x: np.ndarray, h: float = 1e-5) -> np.ndarray:
    """Central differences of evaluate(ein, args[:-1] + [x]); derivative index appended last."""
    x = np.atleast_1d(np.asarray(x, dtype=float))
    cols = []
    for e in np.eye(len(x)):
        hi = evaluate(ein, args[:-1] + [_pos(x + h * e)])
        lo = evaluate(ein, args[:-1] + [_pos(x - h * e)])
        cols.append((hi - lo) / (2 * h))
    return np.stack(cols, axis=-1) if len(x) > 1 else cols[0]


def _pos(x: np.ndarray) -> np.ndarray:
    return x if len(x) > 1 else x[0]

