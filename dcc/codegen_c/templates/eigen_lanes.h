/* ---- evecs/evals of symmetric 3x3 matrices in the lanes (dcc/codegen_c/templates/eigen_lanes.h) ----
 * runtime/src/eigen.c's common path, lane by lane in double vectors: the
 * closed form (deflate3) and the one sweep that finishes it (finish3), with
 * every branch of the scalar code a select on the lanes, in the same order of
 * operations, so each lane gets dcc_evecs3's bits.  A lane that takes any other
 * path of eigen.c (an entry NaN or infinite; entries that need rescaling; at
 * most one nonzero off-diagonal pair, the Jacobi path; an entry left above
 * ACCEPT after the sweep, the fallback) is recomputed by dcc_evecs3 itself.
 * out: the eigenvalues (descending), then the eigenvectors as rows. */

/* The double vectors of the solver are the target's own width (DCC_EL lanes: 4
 * with AVX, 8 with AVX-512, 2 with SSE2); DCC_LANES lanes are DCC_LANES / DCC_EL
 * calls of it.  gcc keeps wider generic vectors in memory and turns their
 * compares and selects into scalar code (8 doubles without AVX-512 measured
 * slower than dcc_evecs3 itself). */
#if defined(__AVX512F__)
#define DCC_EL 8
#elif defined(__AVX__)
#define DCC_EL 4
#else
#define DCC_EL 2
#endif
#if DCC_EL > DCC_LANES
#undef DCC_EL
#define DCC_EL DCC_LANES
#endif
typedef double dcc_ew __attribute__((vector_size(DCC_EL * sizeof(double))));
typedef int64_t dcc_ewm __attribute__((vector_size(DCC_EL * sizeof(int64_t))));
static inline dcc_ew dcc_e_splat(double x)
{
    return (dcc_ew){0} + x;
}
static inline dcc_ew dcc_e_abs(dcc_ew x) /* fabs: the sign bit cleared */
{
    return (dcc_ew)((dcc_ewm)x & ((dcc_ewm){0} + INT64_MAX));
}
static inline dcc_ew dcc_e_sqrt(dcc_ew x)
{
    dcc_ew r = x;
    for (int l = 0; l < DCC_EL; l++) r[l] = sqrt(x[l]);
    return r;
}

static inline dcc_ew dcc_le_sel(dcc_ewm m, dcc_ew a, dcc_ew b)
{
    return (dcc_ew)(((dcc_ewm)a & m) | ((dcc_ewm)b & ~m));
}
static inline dcc_ew dcc_le_max(dcc_ew x, dcc_ew big) /* x > big ? x : big */
{
    return dcc_le_sel(x > big, x, big);
}
static inline dcc_ew dcc_le_dot(const dcc_ew x[3], const dcc_ew y[3])
{
    return x[0] * y[0] + x[1] * y[1] + x[2] * y[2];
}
static inline void dcc_le_cross(const dcc_ew x[3], const dcc_ew y[3], dcc_ew z[3])
{
    z[0] = x[1] * y[2] - x[2] * y[1];
    z[1] = x[2] * y[0] - x[0] * y[2];
    z[2] = x[0] * y[1] - x[1] * y[0];
}

/* rotate(3, a, v, p, q) of eigen.c in the lanes of `on` (the others unchanged) */
static inline void dcc_le_rotate(dcc_ew a[3][3], dcc_ew v[3][3], int p, int q, dcc_ewm on)
{
    dcc_ew apq = a[p][q], d = a[q][q] - a[p][p], h = 2.0 * apq;
    dcc_ewm small = dcc_e_abs(h) < 0x1p-26 * dcc_e_abs(d);
    dcc_ew hs = dcc_le_sel(d >= 0, h, -h), root = dcc_e_sqrt(d * d + h * h), dr = dcc_e_abs(d) + root;
    dcc_ew w = dcc_e_sqrt(2.0 * root * dr);
    dcc_ew t1 = apq / d;
    dcc_ew t = dcc_le_sel(small, t1, hs / dr), c = dcc_le_sel(small, dcc_e_splat(1.0), dr / w);
    dcc_ew s = dcc_le_sel(small, t1, hs / w);
    a[p][p] = dcc_le_sel(on, a[p][p] - t * apq, a[p][p]);
    a[q][q] = dcc_le_sel(on, a[q][q] + t * apq, a[q][q]);
    a[p][q] = a[q][p] = dcc_le_sel(on, dcc_e_splat(0.0), a[p][q]);
    dcc_ew ns = -s;
    for (int r = 0; r < 3; r++) {
        if (r != p && r != q) {
            dcc_ew arp = a[r][p], arq = a[r][q];
            a[r][p] = a[p][r] = dcc_le_sel(on, c * arp + ns * arq, arp);
            a[r][q] = a[q][r] = dcc_le_sel(on, s * arp + c * arq, arq);
        }
        dcc_ew vrp = v[r][p], vrq = v[r][q];
        v[r][p] = dcc_le_sel(on, c * vrp + ns * vrq, vrp);
        v[r][q] = dcc_le_sel(on, s * vrp + c * vrq, vrq);
    }
}

/* DCC_EL lanes of dcc_evecs3_lanes: the matrices m (row-major), the eigenvalues and
 * vectors into out; returns the lanes that must be recomputed by dcc_evecs3. */
static inline dcc_ewm dcc_evecs3_part(const dcc_ew *m, dcc_ew *out)
{
    dcc_ew a[3][3];
    for (int i = 0; i < 3; i++)
        for (int j = i; j < 3; j++)
            a[i][j] = a[j][i] = m[3 * i + j];
    /* load(): the largest magnitude; which lanes leave the common path */
    dcc_ew big = dcc_e_splat(0.0);
    dcc_ewm odd = (dcc_ewm){0};
    for (int i = 0; i < 3; i++)
        for (int j = i; j < 3; j++) {
            dcc_ew x = dcc_e_abs(a[i][j]);
            odd |= ~(x <= 1.79769313486231570815e308);        /* NaN or infinite */
            big = dcc_le_max(x, big);
        }
    odd |= (big > 0.0) & ((big < 0x1p-400) | (big > 0x1p400));
    dcc_ew negligible = 0x1p-53 * big;
    dcc_ewm z01 = a[0][1] == 0.0, z02 = a[0][2] == 0.0, z12 = a[1][2] == 0.0;
    odd |= (z01 & z02) | (z01 & z12) | (z02 & z12);       /* two zero pairs: Jacobi */
    /* deflate3 */
    dcc_ew mean = (a[0][0] + a[1][1] + a[2][2]) * (1.0 / 3.0);
    dcc_ew b[3][3] = {{a[0][0] - mean, a[0][1], a[0][2]}, {a[0][1], a[1][1] - mean, a[1][2]},
                      {a[0][2], a[1][2], a[2][2] - mean}};
    dcc_ew s = dcc_e_splat(0.0);
    for (int i = 0; i < 3; i++)
        for (int j = i; j < 3; j++)
            s = dcc_le_max(dcc_e_abs(b[i][j]), s);
    odd |= (s < 0x1p-100) | (s > 0x1p100);                /* rescaled: unit != 1 */
    dcc_ew p2 = (b[0][0] * b[0][0] + b[1][1] * b[1][1] + b[2][2] * b[2][2] +
                 2.0 * (b[0][1] * b[0][1] + b[0][2] * b[0][2] + b[1][2] * b[1][2])) * (1.0 / 6.0);
    dcc_ew p = dcc_e_sqrt(p2);
    dcc_ew det = b[0][0] * (b[1][1] * b[2][2] - b[1][2] * b[1][2]) -
                 b[0][1] * (b[0][1] * b[2][2] - b[1][2] * b[0][2]) +
                 b[0][2] * (b[0][1] * b[1][2] - b[1][1] * b[0][2]);
    dcc_ew r = det / (2.0 * p2 * p2) * p, ar = dcc_e_abs(r);
    dcc_ew rho = dcc_le_sel(ar < 1.0, ar, dcc_e_splat(1.0));
    dcc_ew r2 = rho * rho, r4 = r2 * r2;
    dcc_ew x0 = ((1.7320508635388678 + 0.3333291150422969 * rho) +
                 (-0.0961466743288906 + 0.04875851804850336 * rho) * r2) +
                ((-0.028543577120085775 + 0.015318279792939959 * rho) +
                 (-0.005862072860504234 + 0.0010955891225792943 * rho) * r2) * r4;
    dcc_ew x02 = x0 * x0;
    dcc_ew root = x0 - (x0 * (x02 - 3.0) - 2.0 * rho) / (3.0 * x02 - 3.0);
    dcc_ew mag = root * p;                                /* copysign(mag, r) */
    dcc_ewm sign = (dcc_ewm)r & ((dcc_ewm){0} - INT64_MAX - 1);
    dcc_ew mu = (dcc_ew)(((dcc_ewm)mag & ((dcc_ewm){0} + INT64_MAX)) | sign);
    dcc_ew c[3][3] = {{b[0][0] - mu, b[0][1], b[0][2]}, {b[0][1], b[1][1] - mu, b[1][2]},
                      {b[0][2], b[1][2], b[2][2] - mu}};
    dcc_ew x01[3], x02v[3], x12[3];
    dcc_le_cross(c[0], c[1], x01);
    dcc_le_cross(c[0], c[2], x02v);
    dcc_le_cross(c[1], c[2], x12);
    dcc_ew n01 = dcc_le_dot(x01, x01), n02 = dcc_le_dot(x02v, x02v), n12 = dcc_le_dot(x12, x12);
    dcc_ewm g = n01 > n02;
    dcc_ew x[3], nx = dcc_le_sel(g, n01, n02);
    for (int i = 0; i < 3; i++)
        x[i] = dcc_le_sel(g, x01[i], x02v[i]);
    dcc_ewm g2 = n12 > nx;
    for (int i = 0; i < 3; i++)
        x[i] = dcc_le_sel(g2, x12[i], x[i]);
    nx = dcc_le_sel(g2, n12, nx);
    dcc_ewm zbig = ~(dcc_e_abs(x[0]) > dcc_e_abs(x[2]));
    dcc_ew zero = dcc_e_splat(0.0);
    dcc_ew y[3] = {dcc_le_sel(zbig, zero, -x[1]), dcc_le_sel(zbig, -x[2], x[0]), dcc_le_sel(zbig, x[1], zero)};
    dcc_ew ny = dcc_le_sel(zbig, x[1] * x[1] + x[2] * x[2], x[0] * x[0] + x[1] * x[1]), z[3];
    dcc_le_cross(x, y, z);
    dcc_ew k = 1.0 / dcc_e_sqrt(nx), l = 1.0 / dcc_e_sqrt(ny), kl = k * l;
    dcc_ew bx[3], by[3], bz[3];
    for (int i = 0; i < 3; i++) {
        bx[i] = b[i][0] * x[0] + b[i][1] * x[1] + b[i][2] * x[2];
        by[i] = b[i][0] * y[0] + b[i][1] * y[1] + b[i][2] * y[2];
        bz[i] = b[i][0] * z[0] + b[i][1] * z[1] + b[i][2] * z[2];
    }
    dcc_ew t[3][3], v[3][3];
    t[0][0] = dcc_le_dot(x, bx) * k * k;
    t[1][1] = dcc_le_dot(y, by) * l * l;
    t[2][2] = dcc_le_dot(z, bz) * kl * kl;
    t[0][1] = t[1][0] = dcc_le_dot(x, by) * kl;
    t[0][2] = t[2][0] = dcc_le_dot(x, bz) * k * kl;
    t[1][2] = t[2][1] = dcc_le_dot(y, bz) * l * kl;
    for (int i = 0; i < 3; i++)
        v[i][0] = x[i] * k, v[i][1] = y[i] * l, v[i][2] = z[i] * kl;
    /* finish3 (unit 1): accept = ACCEPT / NEGLIGIBLE * negligible / unit */
    dcc_ew accept = 128.0 * negligible / 1.0, negl = negligible / 1.0;
    dcc_le_rotate(t, v, 1, 2, dcc_e_abs(t[1][2]) > negl);
    dcc_le_rotate(t, v, 0, 1, dcc_e_abs(t[0][1]) > accept);
    dcc_le_rotate(t, v, 0, 2, dcc_e_abs(t[0][2]) > accept);
    odd |= (dcc_e_abs(t[0][1]) > accept) | (dcc_e_abs(t[0][2]) > accept) | (dcc_e_abs(t[1][2]) > accept);
    dcc_ew dd[3];
    for (int i = 0; i < 3; i++)
        dd[i] = t[i][i] * 1.0 + mean;
    /* sort_desc: the same selects on values and on indices */
    dcc_ew sx[3] = {dd[0], dd[1], dd[2]}, so[3] = {zero, dcc_e_splat(1.0), dcc_e_splat(2.0)};
    for (int pass = 0; pass < 2; pass++)
        for (int i = 0; i + 1 < 3 - pass; i++) {
            dcc_ewm sw = sx[i + 1] > sx[i];
            dcc_ew lo = dcc_le_sel(sw, sx[i], sx[i + 1]), hi = dcc_le_sel(sw, sx[i + 1], sx[i]);
            dcc_ew olo = dcc_le_sel(sw, so[i], so[i + 1]), ohi = dcc_le_sel(sw, so[i + 1], so[i]);
            sx[i] = hi, sx[i + 1] = lo, so[i] = ohi, so[i + 1] = olo;
        }
    dcc_ew e[3][3];
    for (int i = 0; i < 3; i++) {
        dcc_ewm o0 = so[i] == 0.0, o1 = so[i] == 1.0;
        out[i] = dcc_le_sel(o0, dd[0], dcc_le_sel(o1, dd[1], dd[2]));
        for (int kk = 0; kk < 3; kk++)
            e[i][kk] = dcc_le_sel(o0, v[kk][0], dcc_le_sel(o1, v[kk][1], v[kk][2]));
    }
    for (int i = 0; i < 2; i++) {                         /* orient e0, e1 */
        dcc_ew bg = e[i][0];
        for (int kk = 1; kk < 3; kk++)
            bg = dcc_le_sel(dcc_e_abs(e[i][kk]) > dcc_e_abs(bg), e[i][kk], bg);
        dcc_ew sg = dcc_le_sel(bg < 0, dcc_e_splat(-1.0), dcc_e_splat(1.0));
        for (int kk = 0; kk < 3; kk++)
            e[i][kk] *= sg;
    }
    e[2][0] = e[0][1] * e[1][2] - e[0][2] * e[1][1];
    e[2][1] = e[0][2] * e[1][0] - e[0][0] * e[1][2];
    e[2][2] = e[0][0] * e[1][1] - e[0][1] * e[1][0];
    for (int i = 0; i < 3; i++)
        for (int kk = 0; kk < 3; kk++)
            out[3 + 3 * i + kk] = e[i][kk];
    return odd;
}

static inline void dcc_evecs3_lanes(const dcc_lr *m, dcc_lm em, dcc_lr *out)
{
    dcc_lm redo = (dcc_lm){0};
    for (int h = 0; h < DCC_LANES; h += DCC_EL) {
        dcc_ew mh[9], oh[12];
        for (int k = 0; k < 9; k++)
            for (int l = 0; l < DCC_EL; l++)
                mh[k][l] = m[k][h + l];
        dcc_ewm odd = dcc_evecs3_part(mh, oh);
        for (int k = 0; k < 12; k++)
            for (int l = 0; l < DCC_EL; l++)
                out[k][h + l] = (dcc_real)oh[k][l];
        for (int l = 0; l < DCC_EL; l++)
            redo[h + l] = odd[l] ? -1 : 0;
    }
    /* the lanes of the other paths: eigen.c itself */
    redo &= em;
    if (dcc_any(redo))
        for (int ln = 0; ln < DCC_LANES; ln++)
            if (redo[ln]) {
                dcc_real mm[9], o[12];
                for (int kk = 0; kk < 9; kk++) mm[kk] = m[kk][ln];
                dcc_evecs3(mm, o, o + 3);
                for (int kk = 0; kk < 12; kk++) out[kk][ln] = o[kk];
            }
}
