/* eigen.c - eigenvalues and eigenvectors of symmetric 2x2 and 3x3 matrices.
 *
 * The original uses closed forms (quadratic formula, Cardano/trigonometric
 * cubic) with absolute thresholds, which lose accuracy near repeated roots
 * and collapse small matrices to a repeated root (reference-semantics 6).
 * dcc instead uses the cyclic Jacobi method (decisions.md 7):
 *   - the matrix is rescaled by a power of two (exact) so that its largest
 *     entry lies in [1/2, 1): thresholds are then relative to its size;
 *   - each rotation J(p,q,theta) zeroes a[p][q]; with
 *       theta = (a_qq - a_pp) / (2 a_pq),  t = sgn(theta) / (|theta| + sqrt(theta^2 + 1)),
 *       c = 1/sqrt(t^2 + 1),  s = t c,  tau = s / (1 + c)
 *     the updates a_pp -= t a_pq, a_qq += t a_pq and the rotated rows use
 *     the numerically stable forms of Rutishauser (Numerical Recipes 11.1);
 *   - sweeps over all (p,q) repeat until no entry needs a rotation
 *     (convergence is quadratic: 3-5 sweeps in double).
 * Jacobi is backward stable, so every eigenvalue is accurate to a few ulps
 * of the matrix norm and the eigenvectors are orthonormal to working
 * precision, repeated roots included.  The work is done in double even when
 * dcc_real is float.  Results: eigenvalues descending; eigenvector rows
 * with their largest component positive, the last row completing a
 * right-handed frame (e1 = rot90(e0) in 2-D, e2 = e0 x e1 in 3-D).
 */
#include "dcc/runtime.h"

#include <math.h>

#define MAX_SWEEPS 50

/* Applies the rotation that zeroes a[p][q] to a (n x n) and to columns of v. */
static void rotate(int n, double a[3][3], double v[3][3], int p, int q)
{
  double apq = a[p][q];
  double theta = (a[q][q] - a[p][p]) / (2.0 * apq);
  double t = fabs(theta) > 1e150 ? 0.5 / theta
                                 : (theta >= 0 ? 1.0 : -1.0) / (fabs(theta) + sqrt(theta * theta + 1.0));
  double c = 1.0 / sqrt(t * t + 1.0), s = t * c, tau = s / (1.0 + c);
  a[p][p] -= t * apq;
  a[q][q] += t * apq;
  a[p][q] = a[q][p] = 0.0;
  for (int r = 0; r < n; r++) {
    if (r != p && r != q) {
      double arp = a[r][p], arq = a[r][q];
      a[r][p] = a[p][r] = arp - s * (arq + tau * arp);
      a[r][q] = a[q][r] = arq + s * (arp - tau * arq);
    }
    if (v) {
      double vrp = v[r][p], vrq = v[r][q];
      v[r][p] = vrp - s * (vrq + tau * vrp);
      v[r][q] = vrq + s * (vrp - tau * vrq);
    }
  }
}

/* Diagonalizes the symmetric n x n matrix a in place; v (if not NULL)
 * accumulates the rotations, so its columns are the eigenvectors.  The
 * matrix is scaled so its largest entry is about 1: an off-diagonal entry
 * below NEGLIGIBLE perturbs the eigenvalues by far less than an ulp of the
 * norm, and entries negligible next to both diagonal entries (the test of
 * Numerical Recipes) are dropped as well. */
#define NEGLIGIBLE 0x1p-64
static void jacobi(int n, double a[3][3], double v[3][3])
{
  for (int sweep = 0; sweep < MAX_SWEEPS; sweep++) {
    int rotated = 0;
    for (int p = 0; p < n; p++) {
      for (int q = p + 1; q < n; q++) {
        double g = 100.0 * fabs(a[p][q]);
        if (fabs(a[p][q]) < NEGLIGIBLE ||
            (fabs(a[p][p]) + g == fabs(a[p][p]) && fabs(a[q][q]) + g == fabs(a[q][q]))) {
          a[p][q] = a[q][p] = 0.0;
        } else {
          rotate(n, a, v, p, q);
          rotated = 1;
        }
      }
    }
    if (!rotated)
      return;
  }
}

/* Loads the upper triangle of m (row-major n x n) as a full symmetric
 * matrix scaled by 2^-e, where e is the exponent of the largest entry
 * (an exact scaling); returns 2^e. */
static double load_scaled(int n, const dcc_real *m, double a[3][3])
{
  double big = 0.0;
  for (int i = 0; i < n; i++)
    for (int j = i; j < n; j++)
      big = fmax(big, fabs((double)m[n * i + j]));
  int e = 0;
  if (big > 0.0 && isfinite(big))
    frexp(big, &e);
  double down = ldexp(1.0, -e); /* inexact below 2^-1000: fall back to ldexp */
  for (int i = 0; i < n; i++)
    for (int j = i; j < n; j++)
      a[i][j] = a[j][i] = e >= -1000 ? (double)m[n * i + j] * down : ldexp((double)m[n * i + j], -e);
  return ldexp(1.0, e);
}

/* Order of the eigenvalues d[0..n), descending. */
static void sort_desc(int n, const double *d, int *order)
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
static void orient(int n, double *e)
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
static void eigen(int n, const dcc_real *m, dcc_real *evals, dcc_real *vecs)
{
  double a[3][3], v[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}, d[3], e[3][3];
  double scale = load_scaled(n, m, a);
  jacobi(n, a, vecs ? v : NULL);
  for (int i = 0; i < n; i++)
    d[i] = a[i][i];
  int order[3];
  sort_desc(n, d, order);
  for (int i = 0; i < n; i++)
    evals[i] = (dcc_real)(d[order[i]] * scale);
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
