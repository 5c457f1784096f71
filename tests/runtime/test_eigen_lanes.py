"""The lanes' eigensolver (dcc/codegen_c/templates/eigen_lanes.h) gives dcc_evecs3's bits.

Generated code with SIMD across strands computes evecs/evals of 3x3 matrices for
DCC_LANES strands at once: runtime/src/eigen.c's closed form and finishing sweep
as selects on double vectors, and dcc_evecs3 itself for the lanes that take
another path.  A small C driver, built as generated programs are (this CPU and
portable, float and double), reads batches of matrices, decomposes them in the
lanes under a mask that leaves some lanes off, and compares every lane that is
on with dcc_evecs3 on the same matrix, bit for bit (dcc_evecs3 is checked against
numpy in test_runtime_eigen.py).  The matrices are test_runtime_eigen.py's
categories (random, repeated and nearly repeated roots, extreme and subnormal
scales, mixed magnitudes, diagonal, rank-deficient) and matrices with NaN and
infinite entries."""

from __future__ import annotations

import subprocess

import numpy as np
import pytest

from dcc.codegen_c import build as B
from tests.runtime.test_runtime_eigen import CATEGORIES

TEMPLATES = B.Path(B.__file__).parent / "templates"

DRIVER = r"""
#include "dcc/runtime.h"
#include <math.h>
#include <stdio.h>
#include <string.h>
#ifdef DCC_DOUBLE
#define DCC_MATH(fn) fn
#else
#define DCC_MATH(fn) fn##f
#endif
@@LANES@@
@@EIGEN@@
int main(void)
{
    long groups = 0, compared = 0, differ = 0;
    for (;;) {
        dcc_lr m[9];
        dcc_lm em;
        int got = 1;
        for (int l = 0; l < DCC_LANES && got; l++) {
            int on;
            if (scanf("%d", &on) != 1) { got = 0; break; }
            em[l] = on ? -1 : 0;
            for (int k = 0; k < 9; k++) {
                double x;
                if (scanf("%lf", &x) != 1) return 2;
                m[k][l] = (dcc_real)x;
            }
        }
        if (!got) break;
        dcc_lr out[12];
        for (int k = 0; k < 12; k++) out[k] = dcc_splat_r(0);
        dcc_evecs3_lanes(m, em, out);
        groups++;
        for (int l = 0; l < DCC_LANES; l++) {
            if (!em[l]) continue;
            dcc_real mm[9], o[12];
            for (int k = 0; k < 9; k++) mm[k] = m[k][l];
            dcc_evecs3(mm, o, o + 3);
            compared++;
            int same = 1;
            for (int k = 0; k < 12; k++) {
                dcc_real a = out[k][l];
                same &= memcmp(&a, &o[k], sizeof a) == 0;
            }
            if (!same) {
                if (differ < 5) {
                    printf("differ:");
                    for (int k = 0; k < 9; k++) printf(" %.17g", (double)mm[k]);
                    printf("\n");
                }
                differ++;
            }
        }
    }
    printf("groups %ld compared %ld differ %ld lanes %d\n", groups, compared, differ, DCC_LANES);
    return 0;
}
"""


def matrices(precision: str) -> list[np.ndarray]:
    out = []
    for k, f in enumerate(CATEGORIES.values()):
        out += [m for _, m in f(np.random.default_rng(100 + k), 3, precision)]
    rng = np.random.default_rng(7)
    for _ in range(40):                      # undefined entries: the NaN result, from eigen.c
        m = rng.uniform(-1, 1, (3, 3))
        m[rng.integers(3), rng.integers(3)] = rng.choice([np.nan, np.inf, -np.inf])
        out.append(m)
    return out


@pytest.fixture(scope="module", params=[("float", False), ("double", False), ("float", True), ("double", True)],
                ids=["float", "double", "float-portable", "double-portable"])
def driver(request, tmp_path_factory):
    precision, portable = request.param
    d = tmp_path_factory.mktemp("eigen_lanes")
    src = d / "drv.c"
    src.write_text(DRIVER.replace("@@LANES@@", (TEMPLATES / "lanes.h").read_text())
                   .replace("@@EIGEN@@", (TEMPLATES / "eigen_lanes.h").read_text()))
    fl = B.flags(precision == "double", False, (), portable=portable)
    pfl = fl + list(B.host_target(B.cc())[2] if "-march=native" in fl else ())
    exe = d / "drv"
    subprocess.run([B.cc(), *pfl, "-Werror", str(src), *map(str, B.runtime_objects(fl)), "-o", str(exe), *B.LIBS],
                   check=True, capture_output=True, text=True)
    return precision, exe


def test_lanes_eigensolver_gives_the_scalar_bits(driver):
    precision, exe = driver
    ms = matrices(precision)
    rng = np.random.default_rng(3)
    lines, on_count = [], 0
    # each batch of lanes (float/double: 8/4 with AVX, 4/2 in the portable build)
    # mixes categories;
    # about one lane in six is off
    order = rng.permutation(len(ms))
    for g in range(0, len(order) - 7, 8):
        for k in order[g:g + 8]:
            on = int(rng.random() > 1 / 6)
            on_count += on
            lines.append(f"{on} " + " ".join(f"{x:.17g}" for x in np.ravel(ms[k])))
    r = subprocess.run([str(exe)], input="\n".join(lines) + "\n", capture_output=True, text=True, check=True)
    last = r.stdout.strip().splitlines()[-1].split()
    groups, compared, differ, lanes = int(last[1]), int(last[3]), int(last[5]), int(last[7])
    assert lanes in (2, 4, 8) and groups == len(lines) // lanes and compared == on_count and compared > 500
    assert differ == 0, r.stdout
