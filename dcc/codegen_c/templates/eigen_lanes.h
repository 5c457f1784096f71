/* ---- evecs/evals of symmetric 3x3 matrices in the lanes (dcc/codegen_c/templates/eigen_lanes.h) ----
 * runtime/src/eigen.c's common path, lane by lane in double vectors: the
 * closed form (deflate3) and the one sweep that finishes it (finish3), with
 * every branch of the scalar code a select on the lanes, in the same order of
 * operations, so each lane gets dcc_evecs3's bits.  A lane that takes any other
 * path of eigen.c (an entry NaN or infinite; entries that need rescaling; at
 * most one nonzero off-diagonal pair, the Jacobi path; an entry left above
 * ACCEPT after the sweep, the fallback) is recomputed by dcc_evecs3 itself.
 * out: the eigenvalues (descending), then the eigenvectors as rows. */

static inline dcc_lw dcc_le_sel(dcc_lwm m, dcc_lw a, dcc_lw b)
{
    return (dcc_lw)(((dcc_lwm)a & m) | ((dcc_lwm)b & ~m));
}
static inline dcc_lw dcc_le_max(dcc_lw x, dcc_lw big) /* x > big ? x : big */
{
    return dcc_le_sel(x > big, x, big);
}
static inline dcc_lw dcc_le_dot(const dcc_lw x[3], const dcc_lw y[3])
{
    return x[0] * y[0] + x[1] * y[1] + x[2] * y[2];
}
static inline void dcc_le_cross(const dcc_lw x[3], const dcc_lw y[3], dcc_lw z[3])
{
    z[0] = x[1] * y[2] - x[2] * y[1];
    z[1] = x[2] * y[0] - x[0] * y[2];
    z[2] = x[0] * y[1] - x[1] * y[0];
}

/* rotate(3, a, v, p, q) of eigen.c in the lanes of `on` (the others unchanged) */
static inline void dcc_le_rotate(dcc_lw a[3][3], dcc_lw v[3][3], int p, int q, dcc_lwm on)
{
    dcc_lw apq = a[p][q], d = a[q][q] - a[p][p], h = 2.0 * apq;
    dcc_lwm small = dcc_labs_w(h) < 0x1p-26 * dcc_labs_w(d);
    dcc_lw hs = dcc_le_sel(d >= 0, h, -h), root = dcc_lsqrt_w(d * d + h * h), dr = dcc_labs_w(d) + root;
    dcc_lw w = dcc_lsqrt_w(2.0 * root * dr);
    dcc_lw t1 = apq / d;
    dcc_lw t = dcc_le_sel(small, t1, hs / dr), c = dcc_le_sel(small, dcc_splat_w(1.0), dr / w);
    dcc_lw s = dcc_le_sel(small, t1, hs / w);
    a[p][p] = dcc_le_sel(on, a[p][p] - t * apq, a[p][p]);
    a[q][q] = dcc_le_sel(on, a[q][q] + t * apq, a[q][q]);
    a[p][q] = a[q][p] = dcc_le_sel(on, dcc_splat_w(0.0), a[p][q]);
    dcc_lw ns = -s;
    for (int r = 0; r < 3; r++) {
        if (r != p && r != q) {
            dcc_lw arp = a[r][p], arq = a[r][q];
            a[r][p] = a[p][r] = dcc_le_sel(on, c * arp + ns * arq, arp);
            a[r][q] = a[q][r] = dcc_le_sel(on, s * arp + c * arq, arq);
        }
        dcc_lw vrp = v[r][p], vrq = v[r][q];
        v[r][p] = dcc_le_sel(on, c * vrp + ns * vrq, vrp);
        v[r][q] = dcc_le_sel(on, s * vrp + c * vrq, vrq);
    }
}

static inline void dcc_evecs3_lanes(const dcc_lr *m, dcc_lm em, dcc_lr *out)
{
    dcc_lw a[3][3];
    for (int i = 0; i < 3; i++)
        for (int j = i; j < 3; j++)
            a[i][j] = a[j][i] = __builtin_convertvector(m[3 * i + j], dcc_lw);
    /* load(): the largest magnitude; which lanes leave the common path */
    dcc_lw big = dcc_splat_w(0.0);
    dcc_lwm odd = (dcc_lwm){0};
    for (int i = 0; i < 3; i++)
        for (int j = i; j < 3; j++) {
            dcc_lw x = dcc_labs_w(a[i][j]);
            odd |= ~(x <= 1.79769313486231570815e308);        /* NaN or infinite */
            big = dcc_le_max(x, big);
        }
    odd |= (big > 0.0) & ((big < 0x1p-400) | (big > 0x1p400));
    dcc_lw negligible = 0x1p-53 * big;
    dcc_lwm z01 = a[0][1] == 0.0, z02 = a[0][2] == 0.0, z12 = a[1][2] == 0.0;
    odd |= (z01 & z02) | (z01 & z12) | (z02 & z12);       /* two zero pairs: Jacobi */
    /* deflate3 */
    dcc_lw mean = (a[0][0] + a[1][1] + a[2][2]) * (1.0 / 3.0);
    dcc_lw b[3][3] = {{a[0][0] - mean, a[0][1], a[0][2]}, {a[0][1], a[1][1] - mean, a[1][2]},
                      {a[0][2], a[1][2], a[2][2] - mean}};
    dcc_lw s = dcc_splat_w(0.0);
    for (int i = 0; i < 3; i++)
        for (int j = i; j < 3; j++)
            s = dcc_le_max(dcc_labs_w(b[i][j]), s);
    odd |= (s < 0x1p-100) | (s > 0x1p100);                /* rescaled: unit != 1 */
    dcc_lw p2 = (b[0][0] * b[0][0] + b[1][1] * b[1][1] + b[2][2] * b[2][2] +
                 2.0 * (b[0][1] * b[0][1] + b[0][2] * b[0][2] + b[1][2] * b[1][2])) * (1.0 / 6.0);
    dcc_lw p = dcc_lsqrt_w(p2);
    dcc_lw det = b[0][0] * (b[1][1] * b[2][2] - b[1][2] * b[1][2]) -
                 b[0][1] * (b[0][1] * b[2][2] - b[1][2] * b[0][2]) +
                 b[0][2] * (b[0][1] * b[1][2] - b[1][1] * b[0][2]);
    dcc_lw r = det / (2.0 * p2 * p2) * p, ar = dcc_labs_w(r);
    dcc_lw rho = dcc_le_sel(ar < 1.0, ar, dcc_splat_w(1.0));
    dcc_lw r2 = rho * rho, r4 = r2 * r2;
    dcc_lw x0 = ((1.7320508635388678 + 0.3333291150422969 * rho) +
                 (-0.0961466743288906 + 0.04875851804850336 * rho) * r2) +
                ((-0.028543577120085775 + 0.015318279792939959 * rho) +
                 (-0.005862072860504234 + 0.0010955891225792943 * rho) * r2) * r4;
    dcc_lw x02 = x0 * x0;
    dcc_lw root = x0 - (x0 * (x02 - 3.0) - 2.0 * rho) / (3.0 * x02 - 3.0);
    dcc_lw mag = root * p;                                /* copysign(mag, r) */
    dcc_lwm sign = (dcc_lwm)r & ((dcc_lwm){0} - INT64_MAX - 1);
    dcc_lw mu = (dcc_lw)(((dcc_lwm)mag & ((dcc_lwm){0} + INT64_MAX)) | sign);
    dcc_lw c[3][3] = {{b[0][0] - mu, b[0][1], b[0][2]}, {b[0][1], b[1][1] - mu, b[1][2]},
                      {b[0][2], b[1][2], b[2][2] - mu}};
    dcc_lw x01[3], x02v[3], x12[3];
    dcc_le_cross(c[0], c[1], x01);
    dcc_le_cross(c[0], c[2], x02v);
    dcc_le_cross(c[1], c[2], x12);
    dcc_lw n01 = dcc_le_dot(x01, x01), n02 = dcc_le_dot(x02v, x02v), n12 = dcc_le_dot(x12, x12);
    dcc_lwm g = n01 > n02;
    dcc_lw x[3], nx = dcc_le_sel(g, n01, n02);
    for (int i = 0; i < 3; i++)
        x[i] = dcc_le_sel(g, x01[i], x02v[i]);
    dcc_lwm g2 = n12 > nx;
    for (int i = 0; i < 3; i++)
        x[i] = dcc_le_sel(g2, x12[i], x[i]);
    nx = dcc_le_sel(g2, n12, nx);
    dcc_lwm zbig = ~(dcc_labs_w(x[0]) > dcc_labs_w(x[2]));
    dcc_lw zero = dcc_splat_w(0.0);
    dcc_lw y[3] = {dcc_le_sel(zbig, zero, -x[1]), dcc_le_sel(zbig, -x[2], x[0]), dcc_le_sel(zbig, x[1], zero)};
    dcc_lw ny = dcc_le_sel(zbig, x[1] * x[1] + x[2] * x[2], x[0] * x[0] + x[1] * x[1]), z[3];
    dcc_le_cross(x, y, z);
    dcc_lw k = 1.0 / dcc_lsqrt_w(nx), l = 1.0 / dcc_lsqrt_w(ny), kl = k * l;
    dcc_lw bx[3], by[3], bz[3];
    for (int i = 0; i < 3; i++) {
        bx[i] = b[i][0] * x[0] + b[i][1] * x[1] + b[i][2] * x[2];
        by[i] = b[i][0] * y[0] + b[i][1] * y[1] + b[i][2] * y[2];
        bz[i] = b[i][0] * z[0] + b[i][1] * z[1] + b[i][2] * z[2];
    }
    dcc_lw t[3][3], v[3][3];
    t[0][0] = dcc_le_dot(x, bx) * k * k;
    t[1][1] = dcc_le_dot(y, by) * l * l;
    t[2][2] = dcc_le_dot(z, bz) * kl * kl;
    t[0][1] = t[1][0] = dcc_le_dot(x, by) * kl;
    t[0][2] = t[2][0] = dcc_le_dot(x, bz) * k * kl;
    t[1][2] = t[2][1] = dcc_le_dot(y, bz) * l * kl;
    for (int i = 0; i < 3; i++)
        v[i][0] = x[i] * k, v[i][1] = y[i] * l, v[i][2] = z[i] * kl;
    /* finish3 (unit 1): accept = ACCEPT / NEGLIGIBLE * negligible / unit */
    dcc_lw accept = 128.0 * negligible / 1.0, negl = negligible / 1.0;
    dcc_le_rotate(t, v, 1, 2, dcc_labs_w(t[1][2]) > negl);
    dcc_le_rotate(t, v, 0, 1, dcc_labs_w(t[0][1]) > accept);
    dcc_le_rotate(t, v, 0, 2, dcc_labs_w(t[0][2]) > accept);
    odd |= (dcc_labs_w(t[0][1]) > accept) | (dcc_labs_w(t[0][2]) > accept) | (dcc_labs_w(t[1][2]) > accept);
    dcc_lw dd[3];
    for (int i = 0; i < 3; i++)
        dd[i] = t[i][i] * 1.0 + mean;
    /* sort_desc: the same selects on values and on indices */
    dcc_lw sx[3] = {dd[0], dd[1], dd[2]}, so[3] = {zero, dcc_splat_w(1.0), dcc_splat_w(2.0)};
    for (int pass = 0; pass < 2; pass++)
        for (int i = 0; i + 1 < 3 - pass; i++) {
            dcc_lwm sw = sx[i + 1] > sx[i];
            dcc_lw lo = dcc_le_sel(sw, sx[i], sx[i + 1]), hi = dcc_le_sel(sw, sx[i + 1], sx[i]);
            dcc_lw olo = dcc_le_sel(sw, so[i], so[i + 1]), ohi = dcc_le_sel(sw, so[i + 1], so[i]);
            sx[i] = hi, sx[i + 1] = lo, so[i] = ohi, so[i + 1] = olo;
        }
    dcc_lw e[3][3];
    for (int i = 0; i < 3; i++) {
        dcc_lwm o0 = so[i] == 0.0, o1 = so[i] == 1.0;
        out[i] = __builtin_convertvector(dcc_le_sel(o0, dd[0], dcc_le_sel(o1, dd[1], dd[2])), dcc_lr);
        for (int kk = 0; kk < 3; kk++)
            e[i][kk] = dcc_le_sel(o0, v[kk][0], dcc_le_sel(o1, v[kk][1], v[kk][2]));
    }
    for (int i = 0; i < 2; i++) {                         /* orient e0, e1 */
        dcc_lw bg = e[i][0];
        for (int kk = 1; kk < 3; kk++)
            bg = dcc_le_sel(dcc_labs_w(e[i][kk]) > dcc_labs_w(bg), e[i][kk], bg);
        dcc_lw sg = dcc_le_sel(bg < 0, dcc_splat_w(-1.0), dcc_splat_w(1.0));
        for (int kk = 0; kk < 3; kk++)
            e[i][kk] *= sg;
    }
    e[2][0] = e[0][1] * e[1][2] - e[0][2] * e[1][1];
    e[2][1] = e[0][2] * e[1][0] - e[0][0] * e[1][2];
    e[2][2] = e[0][0] * e[1][1] - e[0][1] * e[1][0];
    for (int i = 0; i < 3; i++)
        for (int kk = 0; kk < 3; kk++)
            out[3 + 3 * i + kk] = __builtin_convertvector(e[i][kk], dcc_lr);
    /* the lanes of the other paths: eigen.c itself */
    dcc_lm redo = em & __builtin_convertvector(odd, dcc_lm);
    if (dcc_any(redo))
        for (int ln = 0; ln < DCC_LANES; ln++)
            if (redo[ln]) {
                dcc_real mm[9], o[12];
                for (int kk = 0; kk < 9; kk++) mm[kk] = m[kk][ln];
                dcc_evecs3(mm, o, o + 3);
                for (int kk = 0; kk < 12; kk++) out[kk][ln] = o[kk];
            }
}
