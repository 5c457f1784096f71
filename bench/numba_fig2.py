"""Speed baseline: Fig. 2 and the Sec. 4.1 ridge-line renderer transcribed into Numba.

What a Python user would write instead of Diderot: one ``@njit(parallel=True)``
kernel per program, image rows over ``prange``, each ray marched sample by sample
exactly as the strand's ``update`` does (the same rayN sequence, the same
``inside`` test, the same skips, the same compositing), float32 throughout (like
dcc's default build) and ``fastmath=False``. Written to be as fast as plain Numba
gets without changing what is computed:

* separable bspln3 probes: per sample, floor/fraction and the 4 kernel weights per
  axis (Horner, derivative weights from the same cubic), then 16 x rows of 4
  contiguous voxels reduced once and shared by the value, gradient and Hessian
  sums (fig2: 3 partial sums per row, ridge: 3, then 3 resp. 6 per y slab);
* voxels read from a flat float32 array with unsigned offsets (no negative-index
  wraparound branch), weights kept in registers (the 4-point loops are unrolled);
* world-space derivatives M^T g, M^T H M with the volume's full 3x3 M;
* per-ray constants (rayVec, the ray's first sample) hoisted out of the sample loop;
* no allocation inside the kernels; the output row is written once per ray.

The ridge renderer's ``evecs``/``evals`` of the Hessian: one cyclic Jacobi
eigensolver per probed sample, in float64 (as dcc's runtime does, so both solve
the same problem to the same accuracy), scalars only: rotations
t = sgn(theta)/(|theta| + sqrt(theta^2 + 1)), theta = (a_qq - a_pp)/(2 a_pq)
(Numerical Recipes' jacobi), sweeps until every off-diagonal entry is <= 2^-52 of
the largest entry, then eigenvalues sorted descending with their vectors. The
strength and the step use one decomposition (the program's two ``evals`` and one
``evecs`` of the same matrix; dcc also shares them).

The loop-carried rayN and gray are float64, as dcc keeps them (baseline_common).

    python3 bench/numba_fig2.py [--program fig2|ridge] [--res 384] [--threads 2] [--repeat 3]
        [--vol mob.nrrd] [-o out.nrrd]

Prints the JIT compile time and render times; benchmarks never assert on time.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np
from numba import njit, prange

sys.path.insert(0, str(Path(__file__).resolve().parent))
from baseline_common import (
    Camera,
    RenderInputs,
    Volume,
    camera,
    load_volume,
    write_rgba,
)
from numba_eigen import SOLVERS

F32 = np.float32
Z, ONE, TWO, HALF = F32(0.0), F32(1.0), F32(2.0), F32(0.5)
SIXTH, TWO3, ONE5, AMB, DIF = F32(1 / 6), F32(2 / 3), F32(1.5), F32(0.2), F32(0.8)
EPS_JACOBI = 2.0**-52
JIT = {"fastmath": False, "error_model": "numpy", "cache": False}


@njit(inline="always", **JIT)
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
    return w0, w1, w2, w3, d0, d1, d2, d3


@njit(inline="always", **JIT)
def _weights2(f):
    """Second derivatives h''(f - o), o = -1, 0, 1, 2."""
    return ONE - f, F32(3.0) * f - TWO, ONE - F32(3.0) * f, f


@njit(inline="always", **JIT)
def _index(M, t, px, py, pz):
    """World position to index space, x_idx = M x + t."""
    return (t[0] + M[0, 0] * px + M[0, 1] * py + M[0, 2] * pz,
            t[1] + M[1, 0] * px + M[1, 1] * py + M[1, 2] * pz,
            t[2] + M[2, 0] * px + M[2, 1] * py + M[2, 2] * pz)


@njit(inline="always", **JIT)
def _inside(xi, yi, zi, bx, by, bz):
    """inside(pos, F) for bspln3: the 4-voxel support fits on every axis."""
    return ONE < xi < bx and ONE < yi < by and ONE < zi < bz


@njit(inline="always", **JIT)
def _ray_vec(cam, ui, vi, res, uv_max, dist):
    """rayVec = camN + (rayU camU + rayV camV)/|camEye| (cam rows: N, U, V), with
    rayU, rayV in float32 and the rest in double, rounded once (as dcc does)."""
    denom = (F32(res) - HALF) + HALF
    ru = np.float64(-uv_max + (TWO * uv_max * (F32(ui) + HALF)) / denom)
    rv = np.float64(-uv_max + (TWO * uv_max * (F32(vi) + HALF)) / denom)
    return (F32(cam[0, 0] + (ru * cam[1, 0] + rv * cam[2, 0]) / dist),
            F32(cam[0, 1] + (ru * cam[1, 1] + rv * cam[2, 1]) / dist),
            F32(cam[0, 2] + (ru * cam[1, 2] + rv * cam[2, 2]) / dist))


@njit(inline="always", **JIT)
def _norm64(x, y, z):
    """|(x, y, z)| in double."""
    x, y, z = np.float64(x), np.float64(y), np.float64(z)
    return math.sqrt((x * x + y * y) + z * z)


@njit(inline="always", **JIT)
def _clamp01(x):
    """clamp(0, 1, x), with NaN to 0 as in dcc."""
    return (min(ONE, x)) if x > Z else Z


@njit(inline="always", **JIT)
def _finish(out, vi, ui, gray, tt):
    """The stabilize branch: un-pre-multiplied gray and opacity."""
    q = ONE - tt if tt < ONE else ONE
    g = F32(gray) / q
    out[vi, ui, 0] = g
    out[vi, ui, 1] = g
    out[vi, ui, 2] = g
    out[vi, ui, 3] = ONE - tt


@njit(parallel=True, **JIT)
def render_fig2(vol, nx, ny, nz, M, t, eye, cam, uv_max, dist, near, far, step, res, thick, v0, out):
    """Fig. 2: the v0 isosurface of bspln3 * vol, out[vi, ui] = rgba."""
    dist64 = _norm64(eye[0], eye[1], eye[2])
    bx, by, bz = F32(nx - 2), F32(ny - 2), F32(nz - 2)
    sy, sz = np.uint64(nx), np.uint64(nx * ny)
    for vi in prange(res):
        for ui in range(res):
            rx, ry, rz = _ray_vec(cam, ui, vi, res, uv_max, dist64)
            acc = np.float64(near - step)
            gray, tt = 0.0, ONE
            while True:
                acc += np.float64(step)
                rayN = F32(acc)
                if rayN > far:
                    break
                xi, yi, zi = _index(M, t, eye[0] + rayN * rx, eye[1] + rayN * ry, eye[2] + rayN * rz)
                if not _inside(xi, yi, zi, bx, by, bz):
                    continue
                fx, fy, fz = np.floor(xi), np.floor(yi), np.floor(zi)
                wx0, wx1, wx2, wx3, dx0, dx1, dx2, dx3 = _weights(xi - fx)
                wy0, wy1, wy2, wy3, dy0, dy1, dy2, dy3 = _weights(yi - fy)
                wz0, wz1, wz2, wz3, dz0, dz1, dz2, dz3 = _weights(zi - fz)
                wy, dy = (wy0, wy1, wy2, wy3), (dy0, dy1, dy2, dy3)
                wz, dz = (wz0, wz1, wz2, wz3), (dz0, dz1, dz2, dz3)
                base = (np.uint64(fz) - np.uint64(1)) * sz + (np.uint64(fy) - np.uint64(1)) * sy \
                    + np.uint64(fx) - np.uint64(1)
                val, gxi, gyi, gzi = Z, Z, Z, Z
                for k in range(4):
                    s00, s10, s01 = Z, Z, Z  # (x, y) derivative orders
                    for j in range(4):
                        p = base + np.uint64(k) * sz + np.uint64(j) * sy
                        v0_, v1_, v2_, v3_ = vol[p], vol[p + np.uint64(1)], vol[p + np.uint64(2)], vol[p + np.uint64(3)]
                        rw = wx0 * v0_ + wx1 * v1_ + wx2 * v2_ + wx3 * v3_
                        rd = dx0 * v0_ + dx1 * v1_ + dx2 * v2_ + dx3 * v3_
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
                if math.sqrt(gg) == Z:  # fStrength(pos) == 0
                    continue
                c = (v0 - val) / gg
                stx, sty, stz = c * gx, c * gy, c * gz
                slen2 = stx * stx + sty * sty + stz * stz
                slen = math.sqrt(slen2)
                aa = _clamp01(ONE5 * (ONE - slen / thick))
                if aa == Z:
                    continue
                nz_ = Z if slen2 == Z else stz / slen
                gray += np.float64(tt * aa * (AMB + DIF * nz_ * nz_))
                tt *= ONE - aa
            _finish(out, vi, ui, gray, tt)


@njit(inline="always", **JIT)
def _probe_ridge(vol, sy, sz, M, xi, yi, zi):
    """World gradient and Hessian (upper triangle) of bspln3 * vol at index (xi, yi, zi)."""
    fx, fy, fz = np.floor(xi), np.floor(yi), np.floor(zi)
    wx0, wx1, wx2, wx3, dx0, dx1, dx2, dx3 = _weights(xi - fx)
    hx0, hx1, hx2, hx3 = _weights2(xi - fx)
    wy0, wy1, wy2, wy3, dy0, dy1, dy2, dy3 = _weights(yi - fy)
    hy0, hy1, hy2, hy3 = _weights2(yi - fy)
    wz0, wz1, wz2, wz3, dz0, dz1, dz2, dz3 = _weights(zi - fz)
    hz0, hz1, hz2, hz3 = _weights2(zi - fz)
    wy, dy, ddy = (wy0, wy1, wy2, wy3), (dy0, dy1, dy2, dy3), (hy0, hy1, hy2, hy3)
    wz, dz, ddz = (wz0, wz1, wz2, wz3), (dz0, dz1, dz2, dz3), (hz0, hz1, hz2, hz3)
    base = (np.uint64(fz) - np.uint64(1)) * sz + (np.uint64(fy) - np.uint64(1)) * sy + np.uint64(fx) - np.uint64(1)
    gxi, gyi, gzi, hxx, hyy, hzz, hxy, hxz, hyz = Z, Z, Z, Z, Z, Z, Z, Z, Z
    for k in range(4):
        s00, s10, s01, s20, s02, s11 = Z, Z, Z, Z, Z, Z  # (x, y) derivative orders
        for j in range(4):
            p = base + np.uint64(k) * sz + np.uint64(j) * sy
            v0_, v1_, v2_, v3_ = vol[p], vol[p + np.uint64(1)], vol[p + np.uint64(2)], vol[p + np.uint64(3)]
            rw = wx0 * v0_ + wx1 * v1_ + wx2 * v2_ + wx3 * v3_
            rd = dx0 * v0_ + dx1 * v1_ + dx2 * v2_ + dx3 * v3_
            rh = hx0 * v0_ + hx1 * v1_ + hx2 * v2_ + hx3 * v3_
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


def make_render_ridge(eigen):
    """The Sec. 4.1 ridge-line kernel with one of numba_eigen.SOLVERS."""

    @njit(parallel=True, **JIT)
    def render_ridge(vol, nx, ny, nz, M, t, eye, cam, uv_max, dist, near, far, step, res, thick, fbias, out):
        """Ridge lines of bspln3 * vol (Fig. 2 with the Sec. 4.1 fStep, fStrength)."""
        dist64 = _norm64(eye[0], eye[1], eye[2])
        bx, by, bz = F32(nx - 2), F32(ny - 2), F32(nz - 2)
        sy, sz = np.uint64(nx), np.uint64(nx * ny)
        for vi in prange(res):
            for ui in range(res):
                rx, ry, rz = _ray_vec(cam, ui, vi, res, uv_max, dist64)
                acc = np.float64(near - step)
                gray, tt = 0.0, ONE
                while True:
                    acc += np.float64(step)
                    rayN = F32(acc)
                    if rayN > far:
                        break
                    xi, yi, zi = _index(M, t, eye[0] + rayN * rx, eye[1] + rayN * ry, eye[2] + rayN * rz)
                    if not _inside(xi, yi, zi, bx, by, bz):
                        continue
                    gx, gy, gz, h00, h01, h02, h11, h12, h22 = _probe_ridge(vol, sy, sz, M, xi, yi, zi)
                    l1, l2, e1, e2 = eigen(h00, h01, h02, h11, h12, h22)
                    if -l1 / (fbias + math.sqrt(gx * gx + gy * gy + gz * gz)) == Z:  # fStrength(pos) == 0
                        continue
                    # fStep = -(E2 (E2 . g)/L2 + E1 (E1 . g)/L1)
                    c2 = (e2[0] * gx + e2[1] * gy + e2[2] * gz) / l2
                    c1 = (e1[0] * gx + e1[1] * gy + e1[2] * gz) / l1
                    stx = -(c2 * e2[0] + c1 * e1[0])
                    sty = -(c2 * e2[1] + c1 * e1[1])
                    stz = -(c2 * e2[2] + c1 * e1[2])
                    slen2 = stx * stx + sty * sty + stz * stz
                    slen = math.sqrt(slen2)
                    aa = _clamp01(ONE5 * (ONE - slen / thick))
                    if aa == Z:
                        continue
                    nz_ = Z if slen2 == Z else stz / slen
                    gray += np.float64(tt * aa * (AMB + DIF * nz_ * nz_))
                    tt *= ONE - aa
                _finish(out, vi, ui, gray, tt)

    return render_ridge



@njit(parallel=True, **JIT)
def count_inside(nx, ny, nz, M, t, eye, cam, uv_max, dist, near, far, step, res):
    """How many samples pass inside(pos, F) (the probed ones), per image row."""
    dist64 = _norm64(eye[0], eye[1], eye[2])
    bx, by, bz = F32(nx - 2), F32(ny - 2), F32(nz - 2)
    rows = np.zeros(res, np.int64)
    for vi in prange(res):
        n = 0
        for ui in range(res):
            rx, ry, rz = _ray_vec(cam, ui, vi, res, uv_max, dist64)
            acc = np.float64(near - step)
            while True:
                acc += np.float64(step)
                rayN = F32(acc)
                if rayN > far:
                    break
                xi, yi, zi = _index(M, t, eye[0] + rayN * rx, eye[1] + rayN * ry, eye[2] + rayN * rz)
                if _inside(xi, yi, zi, bx, by, bz):
                    n += 1
        rows[vi] = n
    return rows


class Renderer:
    """Holds a loaded volume; ``render(program, inputs)`` returns [vi, ui, rgba]."""

    PROGRAMS = ("fig2", "sec41_ridge_line")

    def __init__(self, vol_path: str | Path, eigen: str = "jacobi64") -> None:
        self.vol: Volume = load_volume(vol_path)
        self.flat = self.vol.data.reshape(-1)
        self.render_ridge = make_render_ridge(SOLVERS[eigen])

    def _args(self, cam: Camera) -> tuple:
        v = self.vol
        rows = np.stack([cam.camN, cam.camU, cam.camV]).astype(F32)
        return (int(v.size[0]), int(v.size[1]), int(v.size[2]), v.M, v.t, cam.eye, rows,
                cam.uv_max, cam.dist, cam.near, cam.far, cam.step)

    def render(self, program: str, inp: RenderInputs) -> np.ndarray:
        cam = camera(inp)
        out = np.empty((inp.imgRes, inp.imgRes, 4), F32)
        if program == "fig2":
            render_fig2(self.flat, *self._args(cam), inp.imgRes, F32(inp.thick), F32(inp.v0), out)
        elif program == "sec41_ridge_line":
            self.render_ridge(self.flat, *self._args(cam), inp.imgRes, F32(inp.thick), F32(inp.fBias), out)
        else:
            raise ValueError(f"unknown program {program!r}")
        return out

    def probed_samples(self, inp: RenderInputs) -> int:
        return int(count_inside(*self._args(camera(inp)), inp.imgRes).sum())


def set_threads(n: int) -> None:
    numba.set_num_threads(n)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--program", choices=["fig2", "ridge"], default="fig2")
    ap.add_argument("--vol", help="scalar NRRD (default: the Möbius volume)")
    ap.add_argument("--res", type=int, default=384)
    ap.add_argument("--threads", type=int, default=numba.config.NUMBA_NUM_THREADS)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--eigen", choices=sorted(SOLVERS), default="jacobi64", help="the ridge renderer's eigensolver")
    ap.add_argument("-o", "--output", help="also write the image as an rgba NRRD (dcc's layout)")
    a = ap.parse_args(argv)
    program = "fig2" if a.program == "fig2" else "sec41_ridge_line"
    set_threads(a.threads)
    with tempfile.TemporaryDirectory() as tmp:
        path = a.vol
        if path is None:
            sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
            from dcc.data import synth

            path = str(Path(tmp) / "mobius.nrrd")
            synth.write_nrrd(synth.mobius(), path)
        r = Renderer(path, a.eigen)
    inp = RenderInputs(imgRes=a.res)
    t0 = time.perf_counter()
    r.render(program, inp.with_(imgRes=2))
    jit = time.perf_counter() - t0
    times = []
    for _ in range(a.repeat):
        t0 = time.perf_counter()
        img = r.render(program, inp)
        times.append(time.perf_counter() - t0)
    print(f"numba {program} ({a.eigen}): {a.res}x{a.res}, {a.threads} thread(s), layer {numba.threading_layer()}: "
          f"JIT {jit:.2f} s, render median {sorted(times)[len(times) // 2]:.3f} s, best {min(times):.3f} s")
    if a.output:
        write_rgba(img, a.output)
    return 0


if __name__ == "__main__":
    sys.exit(main())
