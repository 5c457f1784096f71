/* test_eigen.c - eigensystems of symmetric 2x2 and 3x3 matrices.
 *
 * Without arguments: checks random and near-degenerate matrices (repeated
 * roots, tiny and huge scales, diagonal, zero) for descending eigenvalues,
 * orthonormal right-handed eigenvector frames and small residuals
 * |M v - lambda v| relative to |M|.  With "stdin": reads lines
 * "n m00 m01 ... m(n-1)(n-1)" and prints "evals ..." and "evecs ..." lines,
 * so the Python tests can compare with numpy.linalg.eigh. */
#include "dcc/runtime.h"
#include "check.h"

#include <math.h>
#include <string.h>

#ifdef DCC_DOUBLE
#define TOL 1e-12
#define FMT "%.17g"
#define TINY 1e-290 /* smallest test scale: results stay normal numbers */
#else
#define TOL 1e-5
#define FMT "%.9g"
#define TINY 1e-25
#endif

static void decompose(int n, const dcc_real *m, dcc_real *evals, dcc_real *vecs)
{
  if (n == 2)
    dcc_evecs2(m, evals, vecs);
  else
    dcc_evecs3(m, evals, vecs);
}

static double frobenius(int n, const dcc_real *m)
{
  double s = 0;
  for (int i = 0; i < n * n; i++)
    s += (double)m[i] * m[i];
  return sqrt(s);
}

static double det_rows(int n, const dcc_real *v)
{
  if (n == 2)
    return (double)v[0] * v[3] - (double)v[1] * v[2];
  return v[0] * ((double)v[4] * v[8] - (double)v[5] * v[7]) -
         v[1] * ((double)v[3] * v[8] - (double)v[5] * v[6]) +
         v[2] * ((double)v[3] * v[7] - (double)v[4] * v[6]);
}

/* All properties of one decomposition; `what` names the case. */
static void check_matrix(int n, const dcc_real *m, const char *what)
{
  dcc_real ev[3], vec[9], ev_only[3];
  decompose(n, m, ev, vec);
  if (n == 2)
    dcc_evals2(m, ev_only);
  else
    dcc_evals3(m, ev_only);
  double norm = frobenius(n, m), scale = norm > 0 ? norm : 1;
  for (int i = 0; i < n; i++)
    CHECK(fabs((double)ev[i] - ev_only[i]) <= 4 * TOL * scale, "%s: evals == evecs' evals", what);
  for (int i = 0; i + 1 < n; i++)
    CHECK(ev[i] >= ev[i + 1], "%s: descending", what);
  for (int i = 0; i < n; i++) {
    double r2 = 0;
    for (int r = 0; r < n; r++) {
      double mv = 0;
      for (int c = 0; c < n; c++)
        mv += (double)m[n * r + c] * vec[n * i + c];
      r2 += (mv - ev[i] * (double)vec[n * i + r]) * (mv - ev[i] * (double)vec[n * i + r]);
    }
    CHECK(sqrt(r2) <= 10 * TOL * scale, "%s: residual %g of eigenpair %d", what, sqrt(r2), i);
    for (int j = 0; j < n; j++) {
      double d = 0;
      for (int k = 0; k < n; k++)
        d += (double)vec[n * i + k] * vec[n * j + k];
      CHECK(fabs(d - (i == j)) <= 10 * TOL, "%s: v%d.v%d = %g", what, i, j, d);
    }
  }
  CHECK(fabs(det_rows(n, vec) - 1) <= 10 * TOL, "%s: det = %g", what, det_rows(n, vec));
}

static unsigned long long rng = 88172645463325252ull;
static double uniform(void) /* xorshift64, in [-1, 1) */
{
  rng ^= rng << 13, rng ^= rng >> 7, rng ^= rng << 17;
  return (double)(rng >> 11) / 4503599627370496.0 - 1.0;
}

/* R diag(l) R^T for a random rotation R (product of Givens rotations). */
static void with_spectrum(int n, const double *l, dcc_real *m)
{
  double R[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  for (int p = 0; p < n; p++)
    for (int q = p + 1; q < n; q++) {
      double a = 3.2 * uniform(), c = cos(a), s = sin(a);
      for (int r = 0; r < n; r++) {
        double x = R[r][p], y = R[r][q];
        R[r][p] = c * x - s * y, R[r][q] = s * x + c * y;
      }
    }
  for (int i = 0; i < n; i++)
    for (int j = 0; j < n; j++) {
      double s = 0;
      for (int k = 0; k < n; k++)
        s += R[i][k] * l[k] * R[j][k];
      m[n * i + j] = (dcc_real)s;
    }
}

static void self_check(void)
{
  char what[64];
  for (int n = 2; n <= 3; n++) {
    for (int t = 0; t < 2000; t++) {
      dcc_real m[9];
      for (int i = 0; i < n; i++)
        for (int j = i; j < n; j++)
          m[n * i + j] = m[n * j + i] = (dcc_real)uniform();
      snprintf(what, sizeof what, "random %dx%d #%d", n, n, t);
      check_matrix(n, m, what);
    }
    const double spectra[][3] = {{1, 1, 1}, {2, 2, -1}, {-1, 3, 3}, {1, 1 + 1e-9, -2},
                                 {5, 5 - 1e-7, 5 + 1e-7}, {0, 0, 1}, {1e-8, -1e-8, 0}};
    const double scales[] = {1, 1e-20, 1e20, TINY};
    for (int s = 0; s < 7; s++)
      for (int k = 0; k < 4; k++) {
        double l[3];
        for (int i = 0; i < 3; i++)
          l[i] = spectra[s][i] * scales[k];
        dcc_real m[9];
        with_spectrum(n, l, m);
        snprintf(what, sizeof what, "spectrum %d scale %g %dx%d", s, scales[k], n, n);
        check_matrix(n, m, what);
      }
    dcc_real zero[9] = {0}, diag[9] = {0};
    check_matrix(n, zero, "zero");
    for (int i = 0; i < n; i++)
      diag[n * i + i] = (dcc_real)(i - 1);
    check_matrix(n, diag, "diagonal");
  }
  /* exact answers: identity vectors for the zero matrix, order for diagonals */
  dcc_real z[9] = {0}, ev[3], v[9];
  dcc_evecs3(z, ev, v);
  CHECK(ev[0] == 0 && ev[1] == 0 && ev[2] == 0 && v[0] == 1 && v[4] == 1 && v[8] == 1, "zero 3x3");
  dcc_real d3[9] = {1, 0, 0, 0, 3, 0, 0, 0, 2};
  dcc_evecs3(d3, ev, v);
  CHECK(ev[0] == 3 && ev[1] == 2 && ev[2] == 1 && v[1] == 1 && v[5] == 1, "diag(1,3,2)");
  /* only the upper triangle is read */
  dcc_real up[4] = {2, 1, 99, 2};
  dcc_evals2(up, ev);
  CHECK(fabs(ev[0] - 3) < 1e-6 && fabs(ev[1] - 1) < 1e-6, "upper triangle 2x2: %g %g", ev[0], ev[1]);
}

static void print_row(const char *tag, int k, const dcc_real *v)
{
  printf("%s", tag);
  for (int i = 0; i < k; i++)
    printf(" " FMT, (double)v[i]);
  printf("\n");
}

static int from_stdin(void)
{
  int n;
  while (scanf("%d", &n) == 1) {
    if (n != 2 && n != 3)
      return 2;
    dcc_real m[9], ev[3], vec[9];
    for (int i = 0; i < n * n; i++) {
      double x;
      if (scanf("%lf", &x) != 1)
        return 2;
      m[i] = (dcc_real)x;
    }
    decompose(n, m, ev, vec);
    print_row("evals", n, ev);
    print_row("evecs", n * n, vec);
  }
  return 0;
}

int main(int argc, char **argv)
{
  if (argc > 1 && strcmp(argv[1], "stdin") == 0)
    return from_stdin();
  self_check();
  return check_report("test_eigen");
}
