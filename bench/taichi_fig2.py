"""Speed baseline: Fig. 2 and the Sec. 4.1 ridge-line renderer transcribed into Taichi.

The Taichi counterpart of bench/numba_fig2.py, line for line: one ``@ti.kernel``
per program, its outermost loop over the image's pixels (Taichi runs the
outermost ``for`` of a kernel in parallel, over the CPU backend's thread pool),
each ray marched sample by sample exactly as the strand's ``update`` does (the
same rayN sequence, the same ``inside`` test, the same skips, the same
compositing), float32 throughout (``default_fp=ti.f32``, like dcc's default
build) and ``fast_math=False``. The float operations are numba_fig2.py's, in its
order, so the images agree with Numba's and dcc's to rounding. Written to be as
fast as plain Taichi gets without changing what is computed:

* separable bspln3 probes as in numba_fig2.py: floor/fraction and the 4 kernel
  weights per axis (Horner), 16 x rows of 4 contiguous voxels reduced once and
  shared by the value, gradient and Hessian sums;
* every helper a ``@ti.func`` (inlined), the 4-point loops unrolled with
  ``ti.static``, the weights ``ti.Vector``s indexed only by static indices (so
  Taichi scalarizes them: registers, no matrix objects);
* voxels read from a flat float32 ``ti.field`` (built once per ``ti.init``), with
  i32 offsets; the output written once per ray into a numpy array passed as a
  ``ti.types.ndarray`` (no copy);
* per-ray constants (the camera, M, t, rayVec) loaded into locals before the
  sample loop.

The ridge renderer's ``evecs``/``evals`` of the Hessian: numba_eigen.py's
``jacobi64``, the cyclic Jacobi eigensolver in float64 (rotations from Numerical
Recipes, sweeps until every off-diagonal entry is <= 2^-52 of the largest
entry, eigenvalues sorted descending with their vectors), as ``ti.func``s over
f64 scalars; one decomposition serves the strength and the step.

The loop-carried rayN and gray are float64, as dcc keeps them (baseline_common).

Taichi fixes its thread count at ``ti.init`` (``cpu_max_num_threads``), so
``Renderer.set_threads`` re-initializes Taichi, re-uploads the volume and
compiles the kernels again on their next call (``warm_up`` does that call).

    python bench/taichi_fig2.py [--program fig2|ridge] [--res 384] [--threads 2] [--repeat 3]
        [--vol mob.nrrd] [-o out.nrrd]

Prints the JIT compile time and render times; benchmarks never assert on time.
Needs ``taichi`` (``pip install -e '.[bench]'``); the kernels are compiled from
this file's source, so it must be imported from a file, not typed at a prompt.
"""

# no `from __future__ import annotations`: Taichi reads the kernels' annotations as objects
import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import taichi as ti

sys.path.insert(0, str(Path(__file__).resolve().parent))
from baseline_common import (  # noqa: E402
    Camera,
    RenderInputs,
    Volume,
    camera,
    load_volume,
    write_rgba,
)

F32 = np.float32
# Python floats in a kernel are f32 constants (default_fp): the same values as
# numba_fig2.py's F32 constants.
Z, ONE, TWO, HALF = 0.0, 1.0, 2.0, 0.5
SIXTH, TWO3, ONE5, AMB, DIF = float(F32(1 / 6)), float(F32(2 / 3)), 1.5, float(F32(0.2)), float(F32(0.8))
THREE = 3.0

# params: the per-image float32 constants, one flat array (see Renderer._params)
P_M, P_T, P_EYE, P_CAM = 0, 9, 12, 15  # M (row-major 3x3), t, eye, cam rows N, U, V
P_UVMAX, P_NEAR, P_FAR, P_STEP, P_THICK, P_ARG = 24, 25, 26, 27, 28, 29  # P_ARG: v0 or fBias
N_PARAMS = 30

Params = ti.types.ndarray(dtype=ti.f32, ndim=1)
Image = ti.types.ndarray(dtype=ti.f32, ndim=3)


@ti.func
def _weights(f):
    """bspln3 weights h(f - o), o = -1, 0, 1, 2, and their first derivatives."""
    w0 = ((-SIXTH * f + HALF) * f - HALF) * f + SIXTH
    w1 = ((HALF * f - ONE) * f) * f + TWO3
    w2 = ((-HALF * f + HALF) * f + HALF) * f + SIXTH
    w3 = ((SIXTH * f) * f) * f
    d0 = (-HALF * f + ONE) * f - HALF
    d1 = (ONE5 * f - TWO) * f
    d2 = (-ONE5 * f + ONE) * f + HALF
    d3 = (HALF * f) * f
    return ti.Vector([w0, w1, w2, w3]), ti.Vector([d0, d1, d2, d3])


@ti.func
def _weights2(f):
    """Second derivatives h''(f - o), o = -1, 0, 1, 2."""
    return ti.Vector([ONE - f, THREE * f - TWO, ONE - THREE * f, f])


@ti.func
def _mat(p: ti.template(), o):
    """p[o:o+9] as a 3x3 (row-major), scalarized."""
    return ti.Matrix([[p[o + 0], p[o + 1], p[o + 2]], [p[o + 3], p[o + 4], p[o + 5]], [p[o + 6], p[o + 7], p[o + 8]]])


@ti.func
def _vec(p: ti.template(), o):
    return ti.Vector([p[o], p[o + 1], p[o + 2]])


@ti.func
def _index(M, t, px, py, pz):
    """World position to index space, x_idx = M x + t."""
    return (t[0] + M[0, 0] * px + M[0, 1] * py + M[0, 2] * pz,
            t[1] + M[1, 0] * px + M[1, 1] * py + M[1, 2] * pz,
            t[2] + M[2, 0] * px + M[2, 1] * py + M[2, 2] * pz)


@ti.func
def _inside(xi, yi, zi, bx, by, bz):
    """inside(pos, F) for bspln3: the 4-voxel support fits on every axis."""
    return ONE < xi < bx and ONE < yi < by and ONE < zi < bz


@ti.func
def _ray_vec(cam, ui, vi, res, uv_max, dist):
    """rayVec = camN + (rayU camU + rayV camV)/|camEye| (cam rows: N, U, V), with
    rayU, rayV in float32 and the rest in double, rounded once (as dcc does)."""
    denom = (ti.cast(res, ti.f32) - HALF) + HALF
    ru = ti.cast(-uv_max + (TWO * uv_max * (ti.cast(ui, ti.f32) + HALF)) / denom, ti.f64)
    rv = ti.cast(-uv_max + (TWO * uv_max * (ti.cast(vi, ti.f32) + HALF)) / denom, ti.f64)
    return (ti.cast(cam[0, 0] + (ru * cam[1, 0] + rv * cam[2, 0]) / dist, ti.f32),
            ti.cast(cam[0, 1] + (ru * cam[1, 1] + rv * cam[2, 1]) / dist, ti.f32),
            ti.cast(cam[0, 2] + (ru * cam[1, 2] + rv * cam[2, 2]) / dist, ti.f32))


@ti.func
def _norm64(x, y, z):
    """|(x, y, z)| in double."""
    x64, y64, z64 = ti.cast(x, ti.f64), ti.cast(y, ti.f64), ti.cast(z, ti.f64)
    return ti.sqrt((x64 * x64 + y64 * y64) + z64 * z64)


@ti.func
def _clamp01(x):
    """clamp(0, 1, x), with NaN to 0 as in dcc."""
    r = Z
    if x > Z:
        r = ti.min(ONE, x)
    return r


@ti.func
def _finish(out: ti.template(), vi, ui, gray, tt):
    """The stabilize branch: un-pre-multiplied gray and opacity."""
    q = ONE
    if tt < ONE:
        q = ONE - tt
    g = ti.cast(gray, ti.f32) / q
    out[vi, ui, 0] = g
    out[vi, ui, 1] = g
    out[vi, ui, 2] = g
    out[vi, ui, 3] = ONE - tt


@ti.func
def _base(fx, fy, fz, sy, sz):
    """Offset of voxel (fx - 1, fy - 1, fz - 1) in the flat volume."""
    return (ti.cast(fz, ti.i32) - 1) * sz + (ti.cast(fy, ti.i32) - 1) * sy + ti.cast(fx, ti.i32) - 1


@ti.kernel
def render_fig2(vol: ti.template(), nx: ti.i32, ny: ti.i32, nz: ti.i32, p: Params, res: ti.i32, out: Image):
    """Fig. 2: the v0 isosurface of bspln3 * vol, out[vi, ui] = rgba."""
    for vi, ui in ti.ndrange(res, res):
        M, t, eye, cam = _mat(p, P_M), _vec(p, P_T), _vec(p, P_EYE), _mat(p, P_CAM)
        near, far, step, thick, v0 = p[P_NEAR], p[P_FAR], p[P_STEP], p[P_THICK], p[P_ARG]
        dist64 = _norm64(eye[0], eye[1], eye[2])
        bx, by, bz = ti.cast(nx - 2, ti.f32), ti.cast(ny - 2, ti.f32), ti.cast(nz - 2, ti.f32)
        sy, sz = nx, nx * ny
        rx, ry, rz = _ray_vec(cam, ui, vi, res, p[P_UVMAX], dist64)
        acc = ti.cast(near - step, ti.f64)
        step64 = ti.cast(step, ti.f64)
        gray, tt = ti.f64(0.0), ONE
        while True:
            acc += step64
            rayN = ti.cast(acc, ti.f32)
            if rayN > far:
                break
            xi, yi, zi = _index(M, t, eye[0] + rayN * rx, eye[1] + rayN * ry, eye[2] + rayN * rz)
            if not _inside(xi, yi, zi, bx, by, bz):
                continue
            fx, fy, fz = ti.floor(xi), ti.floor(yi), ti.floor(zi)
            wx, dx = _weights(xi - fx)
            wy, dy = _weights(yi - fy)
            wz, dz = _weights(zi - fz)
            base = _base(fx, fy, fz, sy, sz)
            val, gxi, gyi, gzi = Z, Z, Z, Z
            for k in ti.static(range(4)):
                s00, s10, s01 = Z, Z, Z  # (x, y) derivative orders
                for j in ti.static(range(4)):
                    q = base + k * sz + j * sy
                    v0_, v1_, v2_, v3_ = vol[q], vol[q + 1], vol[q + 2], vol[q + 3]
                    rw = wx[0] * v0_ + wx[1] * v1_ + wx[2] * v2_ + wx[3] * v3_
                    rd = dx[0] * v0_ + dx[1] * v1_ + dx[2] * v2_ + dx[3] * v3_
                    s00 += wy[j] * rw
                    s10 += wy[j] * rd
                    s01 += dy[j] * rw
                val += wz[k] * s00
                gxi += wz[k] * s10
                gyi += wz[k] * s01
                gzi += dz[k] * s00
            # world gradient M^T g
            gx = M[0, 0] * gxi + M[1, 0] * gyi + M[2, 0] * gzi
            gy = M[0, 1] * gxi + M[1, 1] * gyi + M[2, 1] * gzi
            gz = M[0, 2] * gxi + M[1, 2] * gyi + M[2, 2] * gzi
            gg = gx * gx + gy * gy + gz * gz
            if ti.sqrt(gg) == Z:  # fStrength(pos) == 0
                continue
            c = (v0 - val) / gg
            stx, sty, stz = c * gx, c * gy, c * gz
            slen2 = stx * stx + sty * sty + stz * stz
            slen = ti.sqrt(slen2)
            aa = _clamp01(ONE5 * (ONE - slen / thick))
            if aa == Z:
                continue
            nz_ = Z
            if slen2 != Z:
                nz_ = stz / slen
            gray += ti.cast(tt * aa * (AMB + DIF * nz_ * nz_), ti.f64)
            tt *= ONE - aa
        _finish(out, vi, ui, gray, tt)


@ti.func
def _probe_ridge(vol: ti.template(), sy, sz, M, xi, yi, zi):
    """World gradient and Hessian (upper triangle) of bspln3 * vol at index (xi, yi, zi)."""
    fx, fy, fz = ti.floor(xi), ti.floor(yi), ti.floor(zi)
    wx, dx = _weights(xi - fx)
    hx = _weights2(xi - fx)
    wy, dy = _weights(yi - fy)
    ddy = _weights2(yi - fy)
    wz, dz = _weights(zi - fz)
    ddz = _weights2(zi - fz)
    base = _base(fx, fy, fz, sy, sz)
    gxi, gyi, gzi, hxx, hyy, hzz, hxy, hxz, hyz = Z, Z, Z, Z, Z, Z, Z, Z, Z
    for k in ti.static(range(4)):
        s00, s10, s01, s20, s02, s11 = Z, Z, Z, Z, Z, Z  # (x, y) derivative orders
        for j in ti.static(range(4)):
            q = base + k * sz + j * sy
            v0_, v1_, v2_, v3_ = vol[q], vol[q + 1], vol[q + 2], vol[q + 3]
            rw = wx[0] * v0_ + wx[1] * v1_ + wx[2] * v2_ + wx[3] * v3_
            rd = dx[0] * v0_ + dx[1] * v1_ + dx[2] * v2_ + dx[3] * v3_
            rh = hx[0] * v0_ + hx[1] * v1_ + hx[2] * v2_ + hx[3] * v3_
            s00 += wy[j] * rw
            s10 += wy[j] * rd
            s01 += dy[j] * rw
            s20 += wy[j] * rh
            s02 += ddy[j] * rw
            s11 += dy[j] * rd
        gxi += wz[k] * s10
        gyi += wz[k] * s01
        gzi += dz[k] * s00
        hxx += wz[k] * s20
        hyy += wz[k] * s02
        hzz += ddz[k] * s00
        hxy += wz[k] * s11
        hxz += dz[k] * s10
        hyz += dz[k] * s01
    # world space: g = M^T g_idx, H = M^T H_idx M
    gx = M[0, 0] * gxi + M[1, 0] * gyi + M[2, 0] * gzi
    gy = M[0, 1] * gxi + M[1, 1] * gyi + M[2, 1] * gzi
    gz = M[0, 2] * gxi + M[1, 2] * gyi + M[2, 2] * gzi
    b00 = hxx * M[0, 0] + hxy * M[1, 0] + hxz * M[2, 0]  # B = H_idx M
    b01 = hxx * M[0, 1] + hxy * M[1, 1] + hxz * M[2, 1]
    b02 = hxx * M[0, 2] + hxy * M[1, 2] + hxz * M[2, 2]
    b10 = hxy * M[0, 0] + hyy * M[1, 0] + hyz * M[2, 0]
    b11 = hxy * M[0, 1] + hyy * M[1, 1] + hyz * M[2, 1]
    b12 = hxy * M[0, 2] + hyy * M[1, 2] + hyz * M[2, 2]
    b20 = hxz * M[0, 0] + hyz * M[1, 0] + hzz * M[2, 0]
    b21 = hxz * M[0, 1] + hyz * M[1, 1] + hzz * M[2, 1]
    b22 = hxz * M[0, 2] + hyz * M[1, 2] + hzz * M[2, 2]
    return (gx, gy, gz,
            M[0, 0] * b00 + M[1, 0] * b10 + M[2, 0] * b20, M[0, 0] * b01 + M[1, 0] * b11 + M[2, 0] * b21,
            M[0, 0] * b02 + M[1, 0] * b12 + M[2, 0] * b22, M[0, 1] * b01 + M[1, 1] * b11 + M[2, 1] * b21,
            M[0, 1] * b02 + M[1, 1] * b12 + M[2, 1] * b22, M[0, 2] * b02 + M[1, 2] * b12 + M[2, 2] * b22)


# numba_eigen.jacobi64: cyclic Jacobi in float64, tolerance 2^-52 of the largest entry
EPS64, SMALL64 = 2.0**-52, 2.0**-26


@ti.func
def _rotate(app, aqq, apq, arp, arq, v0p, v0q, v1p, v1q, v2p, v2q):
    """One rotation zeroing a_pq (r the third index; v columns p, q), float64."""
    d = aqq - app
    h = ti.f64(2.0) * apq
    tn, c, s = ti.f64(0.0), ti.f64(1.0), ti.f64(0.0)
    if abs(h) < ti.f64(SMALL64) * abs(d):  # tan phi = a_pq / d to working precision
        tn = apq / d
        c = ti.f64(1.0)
        s = tn
    else:
        hs = h
        if d < ti.f64(0.0):
            hs = -h
        root = ti.sqrt(d * d + h * h)
        dr = abs(d) + root
        w = ti.sqrt(ti.f64(2.0) * root * dr)
        tn, c, s = hs / dr, dr / w, hs / w
    return (app - tn * apq, aqq + tn * apq, c * arp - s * arq, s * arp + c * arq,
            c * v0p - s * v0q, s * v0p + c * v0q, c * v1p - s * v1q, s * v1p + c * v1q,
            c * v2p - s * v2q, s * v2p + c * v2q)


@ti.func
def _jacobi64(h00, h01, h02, h11, h12, h22):
    """(l1, l2, e1, e2): the middle and smallest eigenpairs, eigenvalues descending, f32 out."""
    a00, a01, a02 = ti.cast(h00, ti.f64), ti.cast(h01, ti.f64), ti.cast(h02, ti.f64)
    a11, a12, a22 = ti.cast(h11, ti.f64), ti.cast(h12, ti.f64), ti.cast(h22, ti.f64)
    zero, one = ti.f64(0.0), ti.f64(1.0)
    v00, v01, v02, v10, v11, v12, v20, v21, v22 = one, zero, zero, zero, one, zero, zero, zero, one
    tol = ti.f64(EPS64) * max(abs(a00), abs(a01), abs(a02), abs(a11), abs(a12), abs(a22))
    for _ in range(50):
        done = True
        if abs(a01) > tol:  # (p, q, r) = (0, 1, 2)
            a00, a11, a02, a12, v00, v01, v10, v11, v20, v21 = _rotate(
                a00, a11, a01, a02, a12, v00, v01, v10, v11, v20, v21)
            a01, done = zero, False
        if abs(a02) > tol:  # (0, 2, 1)
            a00, a22, a01, a12, v00, v02, v10, v12, v20, v22 = _rotate(
                a00, a22, a02, a01, a12, v00, v02, v10, v12, v20, v22)
            a02, done = zero, False
        if abs(a12) > tol:  # (1, 2, 0)
            a11, a22, a01, a02, v01, v02, v11, v12, v21, v22 = _rotate(
                a11, a22, a12, a01, a02, v01, v02, v11, v12, v21, v22)
            a12, done = zero, False
        if done:
            break
    # sort descending, carrying the columns along
    l0, l1, l2 = a00, a11, a22
    e0, e1, e2 = ti.Vector([v00, v10, v20]), ti.Vector([v01, v11, v21]), ti.Vector([v02, v12, v22])
    if l1 > l0:
        l0, l1, e0, e1 = l1, l0, e1, e0
    if l2 > l1:
        l1, l2, e1, e2 = l2, l1, e2, e1
        if l1 > l0:
            l0, l1, e0, e1 = l1, l0, e1, e0
    return ti.cast(l1, ti.f32), ti.cast(l2, ti.f32), ti.cast(e1, ti.f32), ti.cast(e2, ti.f32)


@ti.kernel
def render_ridge(vol: ti.template(), nx: ti.i32, ny: ti.i32, nz: ti.i32, p: Params, res: ti.i32, out: Image):
    """Ridge lines of bspln3 * vol (Fig. 2 with the Sec. 4.1 fStep, fStrength)."""
    for vi, ui in ti.ndrange(res, res):
        M, t, eye, cam = _mat(p, P_M), _vec(p, P_T), _vec(p, P_EYE), _mat(p, P_CAM)
        near, far, step, thick, fbias = p[P_NEAR], p[P_FAR], p[P_STEP], p[P_THICK], p[P_ARG]
        dist64 = _norm64(eye[0], eye[1], eye[2])
        bx, by, bz = ti.cast(nx - 2, ti.f32), ti.cast(ny - 2, ti.f32), ti.cast(nz - 2, ti.f32)
        sy, sz = nx, nx * ny
        rx, ry, rz = _ray_vec(cam, ui, vi, res, p[P_UVMAX], dist64)
        acc = ti.cast(near - step, ti.f64)
        step64 = ti.cast(step, ti.f64)
        gray, tt = ti.f64(0.0), ONE
        while True:
            acc += step64
            rayN = ti.cast(acc, ti.f32)
            if rayN > far:
                break
            xi, yi, zi = _index(M, t, eye[0] + rayN * rx, eye[1] + rayN * ry, eye[2] + rayN * rz)
            if not _inside(xi, yi, zi, bx, by, bz):
                continue
            gx, gy, gz, h00, h01, h02, h11, h12, h22 = _probe_ridge(vol, sy, sz, M, xi, yi, zi)
            l1, l2, e1, e2 = _jacobi64(h00, h01, h02, h11, h12, h22)
            if -l1 / (fbias + ti.sqrt(gx * gx + gy * gy + gz * gz)) == Z:  # fStrength(pos) == 0
                continue
            # fStep = -(E2 (E2 . g)/L2 + E1 (E1 . g)/L1)
            c2 = (e2[0] * gx + e2[1] * gy + e2[2] * gz) / l2
            c1 = (e1[0] * gx + e1[1] * gy + e1[2] * gz) / l1
            stx = -(c2 * e2[0] + c1 * e1[0])
            sty = -(c2 * e2[1] + c1 * e1[1])
            stz = -(c2 * e2[2] + c1 * e1[2])
            slen2 = stx * stx + sty * sty + stz * stz
            slen = ti.sqrt(slen2)
            aa = _clamp01(ONE5 * (ONE - slen / thick))
            if aa == Z:
                continue
            nz_ = Z
            if slen2 != Z:
                nz_ = stz / slen
            gray += ti.cast(tt * aa * (AMB + DIF * nz_ * nz_), ti.f64)
            tt *= ONE - aa
        _finish(out, vi, ui, gray, tt)


@ti.kernel
def count_inside(nx: ti.i32, ny: ti.i32, nz: ti.i32, p: Params, res: ti.i32,
                 rows: ti.types.ndarray(dtype=ti.i64, ndim=1)):
    """How many samples pass inside(pos, F) (the probed ones), per image row."""
    for vi in range(res):
        M, t, eye, cam = _mat(p, P_M), _vec(p, P_T), _vec(p, P_EYE), _mat(p, P_CAM)
        near, far, step = p[P_NEAR], p[P_FAR], p[P_STEP]
        dist64 = _norm64(eye[0], eye[1], eye[2])
        bx, by, bz = ti.cast(nx - 2, ti.f32), ti.cast(ny - 2, ti.f32), ti.cast(nz - 2, ti.f32)
        n = ti.i64(0)
        for ui in range(res):
            rx, ry, rz = _ray_vec(cam, ui, vi, res, p[P_UVMAX], dist64)
            acc = ti.cast(near - step, ti.f64)
            while True:
                acc += ti.cast(step, ti.f64)
                rayN = ti.cast(acc, ti.f32)
                if rayN > far:
                    break
                xi, yi, zi = _index(M, t, eye[0] + rayN * rx, eye[1] + rayN * ry, eye[2] + rayN * rz)
                if _inside(xi, yi, zi, bx, by, bz):
                    n += 1
        rows[vi] = n


def init(threads: int) -> None:
    """(Re-)initialize Taichi: CPU backend, fast_math off, f32 reals, `threads` workers."""
    ti.reset()
    ti.init(arch=ti.cpu, fast_math=False, default_fp=ti.f32, default_ip=ti.i32,
            cpu_max_num_threads=threads, log_level=ti.WARN)


class Renderer:
    """Holds a loaded volume; ``render(program, inputs)`` returns [vi, ui, rgba].

    ``set_threads(n)`` re-initializes Taichi with n threads (kernels compile again
    on their next call). Construction initializes it with ``threads``."""

    PROGRAMS = ("fig2", "sec41_ridge_line")

    def __init__(self, vol_path: str | Path, threads: int | None = None) -> None:
        self.vol: Volume = load_volume(vol_path)
        self.threads = 0
        self.set_threads(threads or os.cpu_count() or 1)

    def set_threads(self, n: int) -> None:
        if n == self.threads:
            return
        init(n)
        self.threads = n
        flat = self.vol.data.reshape(-1)
        self.field = ti.field(ti.f32, shape=flat.size)
        self.field.from_numpy(flat)

    def _params(self, cam: Camera, arg: float) -> tuple:
        v = self.vol
        p = np.zeros(N_PARAMS, F32)
        p[P_M:P_M + 9] = v.M.reshape(-1)
        p[P_T:P_T + 3] = v.t
        p[P_EYE:P_EYE + 3] = cam.eye
        p[P_CAM:P_CAM + 9] = np.stack([cam.camN, cam.camU, cam.camV]).reshape(-1)
        p[P_UVMAX], p[P_NEAR], p[P_FAR], p[P_STEP] = cam.uv_max, cam.near, cam.far, cam.step
        p[P_ARG] = arg
        return int(v.size[0]), int(v.size[1]), int(v.size[2]), p

    def render(self, program: str, inp: RenderInputs) -> np.ndarray:
        cam = camera(inp)
        out = np.empty((inp.imgRes, inp.imgRes, 4), F32)
        if program == "fig2":
            nx, ny, nz, p = self._params(cam, inp.v0)
            kernel = render_fig2
        elif program == "sec41_ridge_line":
            nx, ny, nz, p = self._params(cam, inp.fBias)
            kernel = render_ridge
        else:
            raise ValueError(f"unknown program {program!r}")
        p[P_THICK] = inp.thick
        kernel(self.field, nx, ny, nz, p, inp.imgRes, out)
        ti.sync()
        return out

    def warm_up(self, program: str, inp: RenderInputs) -> float:
        """Compiles `program`'s kernel (a 2x2 render); returns the seconds it took."""
        t0 = time.perf_counter()
        self.render(program, inp.with_(imgRes=2))
        return time.perf_counter() - t0

    def probed_samples(self, inp: RenderInputs) -> int:
        nx, ny, nz, p = self._params(camera(inp), 0.0)
        rows = np.zeros(inp.imgRes, np.int64)
        count_inside(nx, ny, nz, p, inp.imgRes, rows)
        ti.sync()
        return int(rows.sum())


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--program", choices=["fig2", "ridge"], default="fig2")
    ap.add_argument("--vol", help="scalar NRRD (default: the Möbius volume)")
    ap.add_argument("--res", type=int, default=384)
    ap.add_argument("--threads", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("-o", "--output", help="also write the image as an rgba NRRD (dcc's layout)")
    a = ap.parse_args(argv)
    program = "fig2" if a.program == "fig2" else "sec41_ridge_line"
    with tempfile.TemporaryDirectory() as tmp:
        path = a.vol
        if path is None:
            sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
            from dcc.data import synth

            path = str(Path(tmp) / "mobius.nrrd")
            synth.write_nrrd(synth.mobius(), path)
        r = Renderer(path, a.threads)
    inp = RenderInputs(imgRes=a.res)
    jit = r.warm_up(program, inp)
    times = []
    for _ in range(a.repeat):
        t0 = time.perf_counter()
        img = r.render(program, inp)
        times.append(time.perf_counter() - t0)
    print(f"taichi {'.'.join(map(str, ti.__version__))} {program} (jacobi64): {a.res}x{a.res}, {a.threads} thread(s), cpu: "
          f"JIT {jit:.2f} s, render median {sorted(times)[len(times) // 2]:.3f} s, best {min(times):.3f} s")
    if a.output:
        write_rgba(img, a.output)
    return 0


if __name__ == "__main__":
    sys.exit(main())
