/* eigen.c - eigenvalues and eigenvectors of symmetric 2x2 and 3x3 matrices.
 *
 * The original uses closed forms (quadratic formula, Cardano/trigonometric
 * cubic) with absolute thresholds, which lose accuracy near repeated roots
 * and collapse small matrices to a repeated root (reference-semantics 6).
 * dcc instead uses the cyclic Jacobi method (decisions.md 7):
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
  for (int r = 0; r < n; r++) {
    if (r != p && r != q) {
      double arp = a[r][p], arq = a[r][q];
      a[r][p] = a[p][r] = c * arp - s * arq;
      a[r][q] = a[q][r] = s * arp + c * arq;
    }
    if (v) {
      double vrp = v[r][p], vrq = v[r][q];
      v[r][p] = c * vrp - s * vrq;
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

/* Order of the eigenvalues d[0..n), descending (stable). */
static inline void sort_desc(int n, const double *d, int *order)
{
  for (int i = 0; i < n; i++)
    order[i] = i;
  for (int i = 1; i < n; i++)
    for (int k = i; k > 0 && d[order[k]] > d[order[k - 1]]; k--) {
      int tmp = order[k];
      order[k] = order[k - 1];
      order[k - 1] = tmp;
    }
}

/* Flips the n-vector so its largest-magnitude component is positive. */
static inline void orient(int n, double *e)
{
  int big = 0;
  for (int k = 1; k < n; k++)
    if (fabs(e[k]) > fabs(e[big]))
      big = k;
  if (e[big] < 0)
    for (int k = 0; k < n; k++)
      e[k] = -e[k];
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
  int rotations = jacobi(n, a, vecs ? v : NULL, negligible);
  for (int i = 0; i < n; i++) /* a diagonal matrix: its own eigenvalues, exactly */
    d[i] = rotations ? scale2(a[i][i], ex) : (double)m[n * i + i];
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
