/* eigen.c - eigenvalues and eigenvectors of symmetric 2x2 and 3x3 matrices.
 *
 * The original uses closed forms (quadratic formula, Cardano/trigonometric
 * cubic) with absolute thresholds, which lose accuracy near repeated roots
 * and collapse small matrices to a repeated root (reference-semantics 6).
 * dcc uses a closed form where it is well conditioned and the cyclic Jacobi
 * method where it is not (decisions.md 7).
 *
 * 3x3 with two or three nonzero off-diagonal entries (deflate3, finish3):
 *   - B = (A - mean I), scaled by a power of two only when its largest entry
 *     is outside [2^-100, 2^100]; its eigenvalues are p x, 6 p^2 = |B|_F^2,
 *     x the roots of x^3 - 3x - 2r, r = det B / (2 p^3) (Smith 1961).  The
 *     root farthest from the other two (the largest if r >= 0, else the
 *     smallest) is at least sqrt(3) p from them, so it and its eigenvector
 *     are well conditioned whatever the other two do, and it depends smoothly
 *     on r (dx/dr <= 1/3): x = sign(r) X(|r|), X from a degree-7 fit and one
 *     Newton step (no acos/cos), accurate to 3e-15;
 *   - its eigenvector: the longest cross product of two rows of B - p x I
 *     (length >= sqrt(3) p^2); with a vector y orthogonal to it (from its two
 *     larger components) and z = x X y, Q = [x y z] normalized, and
 *     T = Q^T B Q, whose entries (0,1), (0,2) are rounding (at most ~2^-49 of
 *     the largest entry on a million random matrices);
 *   - one Jacobi sweep on T in the order (1,2), (0,1), (0,2): (1,2) where
 *     above Jacobi's threshold (below), which diagonalizes the 2x2 block as
 *     Jacobi would, so the other two roots may coincide at no loss of
 *     accuracy; (0,1), (0,2) only where above ACCEPT = 2^-46 of the largest
 *     entry;
 *   - a posteriori test: an off-diagonal entry of T still above ACCEPT (not
 *     seen on random matrices) sends T and Q on to cyclic Jacobi, below.
 *   Eigenvalues T_ii + mean (Rayleigh quotients), vectors Q.  Leaving the
 *   entries below ACCEPT off moves eigenvalues and residuals by at most
 *   2^-45.5 (2e-14) of the largest entry, in practice 2^-49 (the double
 *   build's bound is 1e-13 |M|).  About 2.2x faster than Jacobi from scratch
 *   (its sqrt-sqrt-div chain per rotation, 9 rotations; bench/bench_eigen.py).
 *   The closed form in float (for float builds) leaves entries of ~1e-7 |M|,
 *   so it would need the fallback or extra rotations: measured slower.
 * Otherwise (2x2, diagonal, one nonzero off-diagonal pair: results as
 * before, exact where they were; and the fallback) cyclic Jacobi:
 *   - thresholds are relative to the largest entry, and a matrix whose
 *     largest entry is outside [2^-400, 2^400] is rescaled by a power of two
 *     (exact) so that it lies in [1/2, 1): the rotations are scale
 *     invariant, so nothing overflows or underflows at any scale, subnormal
 *     included, and the results are those of the scaled problem;
 *   - each rotation J(p,q,phi) zeroes a[p][q]; with d = a_qq - a_pp,
 *     h = 2 a_pq (so cot 2phi = d / h), r = sqrt(d^2 + h^2) and
 *     w = sqrt(2 r (|d| + r)),
 *       t = tan phi = sgn(d) h / (|d| + r),  c = cos phi = (|d| + r) / w,
 *       s = sin phi = sgn(d) h / w
 *     (|phi| <= pi/4; c^2 + s^2 = 1 exactly in real arithmetic, and the
 *     three divisions are independent), a_pp -= t a_pq, a_qq += t a_pq, and
 *     rows p, q of the rest and columns p, q of the eigenvectors rotate by
 *     (c, s).  When
 *     |h| < 2^-26 |d| the rotation is t = a_pq / d, c = 1, s = t, which is
 *     the same to working precision (no square root);
 *   - sweeps over all (p,q) repeat until every off-diagonal entry is at
 *     most 2^-53 of the largest entry (convergence is quadratic: 3-4 sweeps
 *     with rotations, about 9 rotations for a random 3x3).  Leaving such
 *     entries off perturbs the eigenvalues and residuals by about an ulp of
 *     the norm at most.
 * Jacobi is backward stable, so every eigenvalue is accurate to a few ulps
 * of the matrix norm, the residuals |M v - lambda v| are a few ulps of the
 * norm, and the eigenvectors are orthonormal to working precision, repeated
 * roots included.  The work is done in double even when dcc_real is float.
 * A matrix that needs no rotation (diagonal) returns its diagonal exactly.
 * Results: eigenvalues descending; eigenvector rows with their largest
 * component positive, the last row completing a right-handed frame
 * (e1 = rot90(e0) in 2-D, e2 = e0 x e1 in 3-D).  dcc_evalsN performs the
 * same operations on the matrix as dcc_evecsN (the eigenvector updates
 * never feed back), so their eigenvalues are equal bit for bit.
 * Defined results at the edges:
 *   - a NaN or infinite entry in the upper triangle makes every eigenvalue
 *     and every eigenvector component NaN (an eigensystem of such a matrix
 *     is not defined; NaN propagates instead of a plausible-looking frame);
 *   - an eigenvalue whose magnitude exceeds the range of dcc_real (possible
 *     only when entries are within a factor n of the largest finite value)
 *     becomes +-inf; the eigenvectors stay a valid frame;
 *   - an eigenvalue below the normal range is rounded to a subnormal (or 0),
 *     so its absolute error includes half the smallest subnormal.
 */
#include "dcc/runtime.h"

#include <math.h>

#define MAX_SWEEPS 50
#define NEGLIGIBLE 0x1p-53  /* off-diagonal entries left alone, relative to the largest */
#define ACCEPT 0x1p-46     /* closed-form off-diagonal entries accepted, relative to the largest */
#define SMALL_ANGLE 0x1p-26 /* |h| / |d| below which tan phi = a_pq / d exactly */

/* Applies the rotation that zeroes a[p][q] to a (n x n) and to columns of v. */
static inline void rotate(int n, double a[3][3], double v[3][3], int p, int q)
{
  double apq = a[p][q], d = a[q][q] - a[p][p], h = 2.0 * apq, t, c, s;
  if (fabs(h) < SMALL_ANGLE * fabs(d)) {
    t = apq / d, c = 1.0, s = t;
  } else {
    double hs = d >= 0 ? h : -h, root = sqrt(d * d + h * h), dr = fabs(d) + root;
    double w = sqrt(2.0 * root * dr);
    t = hs / dr, c = dr / w, s = hs / w;
  }
  a[p][p] -= t * apq;
  a[q][q] += t * apq;
  a[p][q] = a[q][p] = 0.0;
  /* c x - s y written as c x + (-s) y (the same value): GCC 12 fuses a
   * vectorized subtract/add pair of products into vfmaddsub even under
   * -ffp-contract=off, which would make -march=native results differ */
  double ns = -s;
  for (int r = 0; r < n; r++) {
    if (r != p && r != q) {
      double arp = a[r][p], arq = a[r][q];
      a[r][p] = a[p][r] = c * arp + ns * arq;
      a[r][q] = a[q][r] = s * arp + c * arq;
    }
    if (v) {
      double vrp = v[r][p], vrq = v[r][q];
      v[r][p] = c * vrp + ns * vrq;
      v[r][q] = s * vrp + c * vrq;
    }
  }
}

/* Diagonalizes the symmetric n x n matrix a in place; v (if not NULL)
 * accumulates the rotations, so its columns are the eigenvectors.  Entries
 * of magnitude <= negligible are left alone.  Returns the number of
 * rotations. */
static inline int jacobi(int n, double a[3][3], double v[3][3], double negligible)
{
  int rotations = 0;
  for (int sweep = 0; sweep < MAX_SWEEPS; sweep++) {
    int rotated = 0;
    for (int p = 0; p < n; p++)
      for (int q = p + 1; q < n; q++)
        if (fabs(a[p][q]) > negligible) {
          rotate(n, a, v, p, q);
          rotated++;
        }
    if (!rotated)
      break;
    rotations += rotated;
  }
  return rotations;
}

/* x * 2^e, correctly rounded (ldexp: 2^e need not be a normal number). */
static inline double scale2(double x, int e)
{
  return e ? ldexp(x, e) : x;
}

/* Loads the upper triangle of m (row-major n x n) into a as a full
 * symmetric matrix.  Where the largest magnitude lies outside
 * [SAFE_LO, SAFE_HI] the copy is scaled by 2^-e, e the exponent of the
 * largest entry (exact, except for entries 2^-1022 below the largest), so
 * that no square in rotate() overflows or underflows; elsewhere e = 0 (the
 * rotations are scale invariant).  Sets *e and *negligible = NEGLIGIBLE times
 * the largest entry of a.  Returns 0 when an entry is NaN or infinite. */
#define SAFE_LO 0x1p-400
#define SAFE_HI 0x1p400
static inline int load(int n, const dcc_real *m, double a[3][3], int *e, double *negligible)
{
  double big = 0.0;
  int finite = 1;
  for (int i = 0; i < n; i++)
    for (int j = i; j < n; j++) {
      double x = fabs((double)m[n * i + j]);
      finite &= isfinite(x) != 0;
      big = x > big ? x : big;
    }
  *e = 0;
  if (!finite)
    return 0;
  if (big > 0.0 && (big < SAFE_LO || big > SAFE_HI))
    big = frexp(big, e);
  for (int i = 0; i < n; i++)
    for (int j = i; j < n; j++)
      a[i][j] = a[j][i] = scale2((double)m[n * i + j], -*e);
  *negligible = NEGLIGIBLE * big;
  return 1;
}

/* Order of the eigenvalues d[0..n), descending (stable): bubble sort with
 * strict comparisons, as selects (no data-dependent branch). */
static inline void sort_desc(int n, const double *d, int *order)
{
  double x[3] = {d[0], d[1], n == 3 ? d[2] : 0.0};
  for (int i = 0; i < n; i++)
    order[i] = i;
  for (int pass = 0; pass < n - 1; pass++)
    for (int i = 0; i + 1 < n - pass; i++) {
      int swap = x[i + 1] > x[i];
      double lo = swap ? x[i] : x[i + 1], hi = swap ? x[i + 1] : x[i];
      int olo = swap ? order[i] : order[i + 1], ohi = swap ? order[i + 1] : order[i];
      x[i] = hi, x[i + 1] = lo, order[i] = ohi, order[i + 1] = olo;
    }
}

/* Flips the n-vector so its largest-magnitude component (the first of
 * equals) is positive, by selects. */
static inline void orient(int n, double *e)
{
  double big = e[0];
  for (int k = 1; k < n; k++)
    big = fabs(e[k]) > fabs(big) ? e[k] : big;
  double sign = big < 0 ? -1.0 : 1.0;
  for (int k = 0; k < n; k++)
    e[k] *= sign;
}

/* The largest root x of x^3 - 3x - 2 rho = 0 for rho in [0, 1], x = 2 cos(acos(rho)/3)
 * in [sqrt 3, 2]: a degree-7 fit (error 5.6e-8; Chebyshev, on [0, 1]) and one Newton
 * step (the root is simple, f' = 3x^2 - 3 >= 6; error 2.9e-15). */
static inline double extreme_root(double rho)
{
  double r2 = rho * rho, r4 = r2 * r2;
  double x = ((1.7320508635388678 + 0.3333291150422969 * rho) +
              (-0.0961466743288906 + 0.04875851804850336 * rho) * r2) +
             ((-0.028543577120085775 + 0.015318279792939959 * rho) +
              (-0.005862072860504234 + 0.0010955891225792943 * rho) * r2) * r4;
  double x2 = x * x;
  return x - (x * (x2 - 3.0) - 2.0 * rho) / (3.0 * x2 - 3.0);
}

static inline double dot3(const double x[3], const double y[3])
{
  return x[0] * y[0] + x[1] * y[1] + x[2] * y[2];
}

static inline void cross3(const double x[3], const double y[3], double z[3])
{
  z[0] = x[1] * y[2] - x[2] * y[1];
  z[1] = x[2] * y[0] - x[0] * y[2];
  z[2] = x[0] * y[1] - x[1] * y[0];
}

static inline void matvec3(const double b[3][3], const double x[3], double y[3])
{
  for (int i = 0; i < 3; i++)
    y[i] = b[i][0] * x[0] + b[i][1] * x[1] + b[i][2] * x[2];
}

/* Closed form for the 3x3 a (at least two nonzero off-diagonal entries):
 * writes t = Q^T B Q, B = (a - mean I) / unit, for an orthonormal Q (columns)
 * whose first column is the eigenvector of the eigenvalue of B farthest from
 * the others, so t is diagonal but for rounding and for t[1][2]. */
static inline void deflate3(const double a[3][3], double t[3][3], double q[3][3], double *mean,
                            double *unit)
{
  double m = (a[0][0] + a[1][1] + a[2][2]) * (1.0 / 3.0);
  double b[3][3] = {{a[0][0] - m, a[0][1], a[0][2]}, {a[0][1], a[1][1] - m, a[1][2]},
                    {a[0][2], a[1][2], a[2][2] - m}};
  double s = 0.0;
  for (int i = 0; i < 3; i++)
    for (int j = i; j < 3; j++)
      s = fabs(b[i][j]) > s ? fabs(b[i][j]) : s;
  *unit = 1.0;
  if (s < 0x1p-100 || s > 0x1p100) { /* the ninth powers below stay in range */
    int e;
    frexp(s, &e);
    *unit = scale2(1.0, e);
    for (int i = 0; i < 3; i++)
      for (int j = 0; j < 3; j++)
        b[i][j] = scale2(b[i][j], -e);
  }
  /* trace-free B: eigenvalues p x with x^3 - 3x - 2r = 0, 6 p^2 = |B|^2 */
  double p2 = (b[0][0] * b[0][0] + b[1][1] * b[1][1] + b[2][2] * b[2][2] +
               2.0 * (b[0][1] * b[0][1] + b[0][2] * b[0][2] + b[1][2] * b[1][2])) * (1.0 / 6.0);
  double p = sqrt(p2);
  double det = b[0][0] * (b[1][1] * b[2][2] - b[1][2] * b[1][2]) -
               b[0][1] * (b[0][1] * b[2][2] - b[1][2] * b[0][2]) +
               b[0][2] * (b[0][1] * b[1][2] - b[1][1] * b[0][2]);
  double r = det / (2.0 * p2 * p2) * p, rho = fabs(r) < 1.0 ? fabs(r) : 1.0;
  double mu = copysign(extreme_root(rho) * p, r);
  /* its eigenvector: the largest cross product x of two rows of B - mu I;
   * y, z = x y complete the frame: y from the two larger components of x */
  double c[3][3] = {{b[0][0] - mu, b[0][1], b[0][2]}, {b[0][1], b[1][1] - mu, b[1][2]},
                    {b[0][2], b[1][2], b[2][2] - mu}};
  double x01[3], x02[3], x12[3];
  cross3(c[0], c[1], x01);
  cross3(c[0], c[2], x02);
  cross3(c[1], c[2], x12);
  double n01 = dot3(x01, x01), n02 = dot3(x02, x02), n12 = dot3(x12, x12);
  double x[3], nx = n01 > n02 ? n01 : n02;
  for (int i = 0; i < 3; i++)
    x[i] = n01 > n02 ? x01[i] : x02[i];
  for (int i = 0; i < 3; i++)
    x[i] = n12 > nx ? x12[i] : x[i];
  nx = n12 > nx ? n12 : nx;
  int zbig = !(fabs(x[0]) > fabs(x[2]));
  double y[3] = {zbig ? 0.0 : -x[1], zbig ? -x[2] : x[0], zbig ? x[1] : 0.0}, z[3];
  double ny = zbig ? x[1] * x[1] + x[2] * x[2] : x[0] * x[0] + x[1] * x[1];
  cross3(x, y, z);
  /* the unit vectors are k x, l y, k l z (|z| = |x| |y|); t = Q^T B Q */
  double k = 1.0 / sqrt(nx), l = 1.0 / sqrt(ny), kl = k * l;
  double bx[3], by[3], bz[3];
  matvec3(b, x, bx);
  matvec3(b, y, by);
  matvec3(b, z, bz);
  t[0][0] = dot3(x, bx) * k * k;
  t[1][1] = dot3(y, by) * l * l;
  t[2][2] = dot3(z, bz) * kl * kl;
  t[0][1] = t[1][0] = dot3(x, by) * kl;
  t[0][2] = t[2][0] = dot3(x, bz) * k * kl;
  t[1][2] = t[2][1] = dot3(y, bz) * l * kl;
  for (int i = 0; i < 3; i++)
    q[i][0] = x[i] * k, q[i][1] = y[i] * l, q[i][2] = z[i] * kl;
  *mean = m;
}

/* Finishes the nearly diagonal t of deflate3 with one Jacobi sweep in the
 * order (1,2), (0,1), (0,2), rotating only entries above `accept`; if an
 * entry above `accept` is left, cyclic Jacobi to convergence. */
static inline void finish3(double t[3][3], double q[3][3], double accept, double negligible)
{
#ifdef DCC_EIGEN_FORCE_FALLBACK /* the tests' build of the fallback alone */
  jacobi(3, t, q, negligible);
  (void)accept;
  return;
#endif
  if (fabs(t[1][2]) > negligible)
    rotate(3, t, q, 1, 2);
  if (fabs(t[0][1]) > accept)
    rotate(3, t, q, 0, 1);
  if (fabs(t[0][2]) > accept)
    rotate(3, t, q, 0, 2);
  if (fabs(t[0][1]) > accept || fabs(t[0][2]) > accept || fabs(t[1][2]) > accept)
    jacobi(3, t, q, negligible);
}

/* Eigen-decomposition shared by the 2x2 and 3x3 entry points. */
static inline void eigen(int n, const dcc_real *m, dcc_real *evals, dcc_real *vecs)
{
  double a[3][3], v[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}, d[3], e[3][3];
  int ex;
  double negligible;
  if (!load(n, m, a, &ex, &negligible)) {
    for (int i = 0; i < n; i++)
      evals[i] = (dcc_real)NAN;
    if (vecs)
      for (int i = 0; i < n * n; i++)
        vecs[i] = (dcc_real)NAN;
    return;
  }
  int zeros = (a[0][1] == 0.0) + (n == 3 && a[0][2] == 0.0) + (n == 3 && a[1][2] == 0.0);
  if (n == 3 && zeros < 2) {
    double t[3][3], mean, unit;
    deflate3(a, t, v, &mean, &unit);
    finish3(t, v, ACCEPT / NEGLIGIBLE * negligible / unit, negligible / unit);
    for (int i = 0; i < n; i++)
      d[i] = scale2(t[i][i] * unit + mean, ex);
  } else {
    int rotations = jacobi(n, a, vecs ? v : NULL, negligible);
    for (int i = 0; i < n; i++) /* a diagonal matrix: its own eigenvalues, exactly */
      d[i] = rotations ? scale2(a[i][i], ex) : (double)m[n * i + i];
  }
  int order[3];
  sort_desc(n, d, order);
  for (int i = 0; i < n; i++)
    evals[i] = (dcc_real)d[order[i]];
  if (!vecs)
    return;
  for (int i = 0; i < n; i++)
    for (int k = 0; k < n; k++)
      e[i][k] = v[k][order[i]];
  orient(n, e[0]);
  if (n == 2) {
    e[1][0] = -e[0][1], e[1][1] = e[0][0];
  } else {
    orient(n, e[1]);
    e[2][0] = e[0][1] * e[1][2] - e[0][2] * e[1][1];
    e[2][1] = e[0][2] * e[1][0] - e[0][0] * e[1][2];
    e[2][2] = e[0][0] * e[1][1] - e[0][1] * e[1][0];
  }
  for (int i = 0; i < n; i++)
    for (int k = 0; k < n; k++)
      vecs[n * i + k] = (dcc_real)e[i][k];
}

void dcc_evals2(const dcc_real m[4], dcc_real evals[2])
{
  eigen(2, m, evals, NULL);
}

void dcc_evecs2(const dcc_real m[4], dcc_real evals[2], dcc_real vecs[4])
{
  eigen(2, m, evals, vecs);
}

void dcc_evals3(const dcc_real m[9], dcc_real evals[3])
{
  eigen(3, m, evals, NULL);
}

void dcc_evecs3(const dcc_real m[9], dcc_real evals[3], dcc_real vecs[9])
{
  eigen(3, m, evals, vecs);
}
