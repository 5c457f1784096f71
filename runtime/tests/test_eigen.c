/* test_eigen.c - eigensystems of symmetric 2x2 and 3x3 matrices.
 *
 * Without arguments: checks random and near-degenerate matrices (repeated
 * roots, tiny, subnormal and huge scales, diagonal, zero, non-finite) for
 * descending eigenvalues, orthonormal right-handed eigenvector frames, small
 * residuals |M v - lambda v| relative to |M|, eigenvalues of dcc_evalsN equal
 * bit for bit to those of dcc_evecsN, and the defined all-NaN result for
 * non-finite input.
 * With "stdin": reads lines "n m00 m01 ... m(n-1)(n-1)" and prints one line
 * per matrix, "evals e0 .. | evecs v00 v01 .. | evalsonly e0 ..", the last
 * from dcc_evalsN, so the Python tests can compare with numpy.linalg.eigh.
 * With "time [calls]": prints the time per call of the four entry points on
 * random matrices with entries uniform in [-1, 1) (a measurement only). */
#include "dcc/runtime.h"
#include "check.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#ifdef DCC_DOUBLE
#define TOL 1e-13
#define ORTHO 1e-14
#define FMT "%.17g"
#define TINY 1e-300 /* smallest normal test scale */
#define HUGE_SCALE 1e300
#define REAL_MAX DBL_MAX
#define DENORM_MIN 4.9406564584124654e-324
#else
#define TOL 1e-5
#define ORTHO 1e-6
#define FMT "%.9g"
#define TINY 1e-30
#define HUGE_SCALE 1e30
#define REAL_MAX FLT_MAX
#define DENORM_MIN 1.40129846e-45
#endif

static void decompose(int n, const dcc_real *m, dcc_real *evals, dcc_real *vecs)
{
  if (n == 2)
    dcc_evecs2(m, evals, vecs);
  else
    dcc_evecs3(m, evals, vecs);
}

static void values_only(int n, const dcc_real *m, dcc_real *evals)
{
  if (n == 2)
    dcc_evals2(m, evals);
  else
    dcc_evals3(m, evals);
}

/* |M|_F of the matrix the solver sees (upper triangle mirrored), in long
 * double so that neither 1e300^2 nor subnormal^2 leaves the range. */
static long double frobenius(int n, const dcc_real *m)
{
  long double s = 0;
  for (int i = 0; i < n; i++)
    for (int j = 0; j < n; j++) {
      long double x = m[i <= j ? n * i + j : n * j + i];
      s += x * x;
    }
  return sqrtl(s);
}

static double det_rows(int n, const dcc_real *v)
{
  if (n == 2)
    return (double)v[0] * v[3] - (double)v[1] * v[2];
  return v[0] * ((double)v[4] * v[8] - (double)v[5] * v[7]) -
         v[1] * ((double)v[3] * v[8] - (double)v[5] * v[6]) +
         v[2] * ((double)v[3] * v[7] - (double)v[4] * v[6]);
}

/* All properties of one decomposition of a finite matrix whose eigenvalues
 * stay in range; `what` names the case.  The residual bound is
 * 2 TOL |M| (+ the rounding of a subnormal result): |lambda - lambda_hat|
 * <= TOL |M| and rounding the vector to dcc_real adds |M - lambda I| sqrt(n) u
 * < TOL |M| (the Python tests compare against numpy as well). */
static void check_matrix(int n, const dcc_real *m, const char *what)
{
  dcc_real ev[3], vec[9], ev_only[3], ev2[3], vec2[9];
  decompose(n, m, ev, vec);
  values_only(n, m, ev_only);
  decompose(n, m, ev2, vec2);
  CHECK(memcmp(ev, ev_only, n * sizeof *ev) == 0, "%s: evals bit-equal to evecs' evals", what);
  CHECK(memcmp(ev, ev2, n * sizeof *ev) == 0 && memcmp(vec, vec2, n * n * sizeof *vec) == 0,
        "%s: deterministic", what);
  long double norm = frobenius(n, m);
  for (int i = 0; i < n; i++)
    CHECK(isfinite(ev[i]), "%s: finite eigenvalue %d", what, i);
  for (int i = 0; i < n * n; i++)
    CHECK(isfinite(vec[i]), "%s: finite eigenvector entry %d", what, i);
  for (int i = 0; i + 1 < n; i++)
    CHECK(ev[i] >= ev[i + 1], "%s: descending", what);
  long double trace = 0, sum = 0;
  for (int i = 0; i < n; i++)
    trace += m[n * i + i], sum += ev[i];
  CHECK(fabsl(trace - sum) <= n * (TOL * norm + DENORM_MIN), "%s: trace %Lg vs %Lg", what, trace, sum);
  for (int i = 0; i < n; i++) {
    long double r2 = 0;
    for (int r = 0; r < n; r++) {
      long double mv = 0;
      for (int c = 0; c < n; c++)
        mv += (long double)m[r <= c ? n * r + c : n * c + r] * vec[n * i + c];
      long double d = mv - (long double)ev[i] * vec[n * i + r];
      r2 += d * d;
    }
    long double res = sqrtl(r2);
    CHECK(res <= 2 * TOL * norm + DENORM_MIN, "%s: residual %Lg (|M| %Lg) of eigenpair %d", what, res,
          norm, i);
    for (int j = 0; j < n; j++) {
      double d = 0;
      for (int k = 0; k < n; k++)
        d += (double)vec[n * i + k] * vec[n * j + k];
      CHECK(fabs(d - (i == j)) <= ORTHO, "%s: v%d.v%d = %.17g", what, i, j, d);
    }
  }
  CHECK(fabs(det_rows(n, vec) - 1) <= ORTHO, "%s: det = %.17g", what, det_rows(n, vec));
}

static unsigned long long rng = 88172645463325252ull;
static double uniform(void) /* xorshift64, in [-1, 1) */
{
  rng ^= rng << 13, rng ^= rng >> 7, rng ^= rng << 17;
  return (double)(rng >> 11) / 4503599627370496.0 - 1.0;
}

/* R diag(l) R^T for a random rotation R (product of Givens rotations),
 * computed in long double (no overflow for l near the top of the range). */
static void with_spectrum(int n, const double *l, dcc_real *m)
{
  long double R[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  for (int p = 0; p < n; p++)
    for (int q = p + 1; q < n; q++) {
      double a = 3.2 * uniform(), c = cos(a), s = sin(a);
      for (int r = 0; r < n; r++) {
        long double x = R[r][p], y = R[r][q];
        R[r][p] = c * x - s * y, R[r][q] = s * x + c * y;
      }
    }
  for (int i = 0; i < n; i++)
    for (int j = 0; j < n; j++) {
      long double s = 0;
      for (int k = 0; k < n; k++)
        s += R[i][k] * l[k] * R[j][k];
      m[n * i + j] = (dcc_real)s;
    }
}

/* Every output NaN: the defined result for a non-finite entry. */
static void check_all_nan(int n, const dcc_real *m, const char *what)
{
  dcc_real ev[3], vec[9], ev_only[3];
  decompose(n, m, ev, vec);
  values_only(n, m, ev_only);
  int all_nan = 1;
  for (int i = 0; i < n; i++)
    all_nan &= isnan(ev[i]) && isnan(ev_only[i]);
  for (int i = 0; i < n * n; i++)
    all_nan &= isnan(vec[i]) != 0;
  CHECK(all_nan, "%s: every output NaN (evals %g %g)", what, (double)ev[0], (double)ev[1]);
}

static void self_check(void)
{
  char what[96];
  for (int n = 2; n <= 3; n++) {
    for (int t = 0; t < 2000; t++) {
      dcc_real m[9];
      for (int i = 0; i < n; i++)
        for (int j = i; j < n; j++)
          m[n * i + j] = m[n * j + i] = (dcc_real)uniform();
      snprintf(what, sizeof what, "random %dx%d #%d", n, n, t);
      check_matrix(n, m, what);
    }
    const double spectra[][3] = {{1, 1, 1},         {2, 2, -1},         {-1, 3, 3},
                                 {1, 1 + 1e-9, -2}, {5, 5 - 1e-7, 5 + 1e-7}, {0, 0, 1},
                                 {1e-8, -1e-8, 0},  {1, -1, 0.5}};
    const int nspectra = sizeof spectra / sizeof spectra[0];
    const double scales[] = {1, 1e-20, 1e20, TINY, HUGE_SCALE, REAL_MAX / 16, 1e-39, 1e-310};
    for (int s = 0; s < nspectra; s++)
      for (int k = 0; k < (int)(sizeof scales / sizeof scales[0]); k++) {
        double l[3];
        for (int i = 0; i < 3; i++)
          l[i] = spectra[s][i] * scales[k];
        dcc_real m[9];
        with_spectrum(n, l, m);
        snprintf(what, sizeof what, "spectrum %d scale %g %dx%d", s, scales[k], n, n);
        check_matrix(n, m, what);
      }
    dcc_real zero[9] = {0}, diag[9] = {0}, sub[9];
    check_matrix(n, zero, "zero");
    for (int i = 0; i < n; i++)
      diag[n * i + i] = (dcc_real)(i - 1);
    check_matrix(n, diag, "diagonal");
    for (int i = 0; i < n * n; i++) /* small multiples of the smallest subnormal */
      sub[i] = (dcc_real)(DENORM_MIN * (double)(i % 3 == 0 ? 3 : i % 3 - 1));
    check_matrix(n, sub, "subnormal");

    /* non-finite: NaN or +-inf in any upper position gives all NaN;
     * the lower triangle is never read */
    const dcc_real bad[3] = {(dcc_real)NAN, (dcc_real)INFINITY, (dcc_real)-INFINITY};
    for (int b = 0; b < 3; b++)
      for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) {
          dcc_real m[9];
          with_spectrum(n, (const double[]){3, -1, 0.5}, m);
          m[n * i + j] = bad[b];
          snprintf(what, sizeof what, "non-finite %g at (%d,%d) %dx%d", (double)bad[b], i, j, n, n);
          if (i <= j) {
            check_all_nan(n, m, what);
          } else {
            dcc_real mirrored[9];
            memcpy(mirrored, m, sizeof mirrored);
            mirrored[n * i + j] = m[n * j + i];
            dcc_real e1[3], v1[9], e2[3], v2[9];
            decompose(n, m, e1, v1);
            decompose(n, mirrored, e2, v2);
            CHECK(memcmp(e1, e2, n * sizeof *e1) == 0 && memcmp(v1, v2, n * n * sizeof *v1) == 0,
                  "%s: lower triangle ignored", what);
          }
        }

    /* eigenvalues beyond the range overflow to inf (unavoidable); the frame
     * is still a valid one */
    dcc_real full[9];
    for (int i = 0; i < n * n; i++)
      full[i] = REAL_MAX;
    dcc_real ev[3], vec[9];
    decompose(n, full, ev, vec);
    CHECK(ev[0] == INFINITY, "overflow %dx%d: %g", n, n, (double)ev[0]);
    for (int i = 1; i < n; i++)
      CHECK(fabs((double)ev[i]) <= TOL * REAL_MAX, "overflow %dx%d: ev%d %g", n, n, i, (double)ev[i]);
    for (int i = 0; i < n * n; i++)
      CHECK(isfinite(vec[i]), "overflow %dx%d: finite vectors", n, n);
    CHECK(fabs(det_rows(n, vec) - 1) <= ORTHO, "overflow %dx%d: det", n, n);
  }
  /* exact answers: identity vectors for the zero matrix and multiples of the
   * identity, order for diagonals, at every scale */
  dcc_real z[9] = {0}, ev[3], v[9];
  dcc_evecs3(z, ev, v);
  CHECK(ev[0] == 0 && ev[1] == 0 && ev[2] == 0 && v[0] == 1 && v[4] == 1 && v[8] == 1, "zero 3x3");
  const double diag_scales[] = {1, TINY, HUGE_SCALE, DENORM_MIN, REAL_MAX / 4};
  for (int k = 0; k < 5; k++) {
    dcc_real s = (dcc_real)diag_scales[k];
    dcc_real d3[9] = {1 * s, 0, 0, 0, 3 * s, 0, 0, 0, 2 * s}, id[9] = {s, 0, 0, 0, s, 0, 0, 0, s};
    dcc_evecs3(d3, ev, v);
    CHECK(ev[0] == 3 * s && ev[1] == 2 * s && ev[2] == 1 * s && v[1] == 1 && v[5] == 1 && v[6] == 1,
          "diag(1,3,2) * %g", (double)s);
    dcc_evecs3(id, ev, v);
    CHECK(ev[0] == s && ev[1] == s && ev[2] == s && v[0] == 1 && v[4] == 1 && v[8] == 1, "%g I",
          (double)s);
  }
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
}

static int from_stdin(void)
{
  int n;
  while (scanf("%d", &n) == 1) {
    if (n != 2 && n != 3)
      return 2;
    dcc_real m[9], ev[3], vec[9], ev_only[3];
    for (int i = 0; i < n * n; i++) {
      double x;
      if (scanf("%lf", &x) != 1)
        return 2;
      m[i] = (dcc_real)x;
    }
    decompose(n, m, ev, vec);
    values_only(n, m, ev_only);
    print_row("evals", n, ev);
    print_row(" | evecs", n * n, vec);
    print_row(" | evalsonly", n, ev_only);
    printf("\n");
  }
  return 0;
}

/* Time per call on K random matrices cycled through `calls` times. */
#define K 4096
static int timing(long calls)
{
  static dcc_real ms[K][9];
  for (int k = 0; k < K; k++)
    for (int i = 0; i < 3; i++)
      for (int j = i; j < 3; j++)
        ms[k][3 * i + j] = ms[k][3 * j + i] = (dcc_real)uniform();
  static dcc_real m2[K][4];
  for (int k = 0; k < K; k++)
    m2[k][0] = ms[k][0], m2[k][1] = ms[k][1], m2[k][2] = ms[k][3], m2[k][3] = ms[k][4];
  volatile double sink = 0;
  for (int which = 0; which < 4; which++) {
    dcc_real ev[3], vec[9];
    double best = 1e30;
    for (int rep = 0; rep < 5; rep++) {
      double t0 = dcc_time_now(), acc = 0;
      for (long c = 0; c < calls; c++) {
        int k = (int)(c % K);
        switch (which) {
        case 0: dcc_evals2(m2[k], ev); break;
        case 1: dcc_evecs2(m2[k], ev, vec), acc += vec[1]; break;
        case 2: dcc_evals3(ms[k], ev); break;
        default: dcc_evecs3(ms[k], ev, vec), acc += vec[1]; break;
        }
        acc += ev[0];
      }
      double t = dcc_time_now() - t0;
      sink += acc;
      best = t < best ? t : best;
    }
    static const char *names[] = {"dcc_evals2", "dcc_evecs2", "dcc_evals3", "dcc_evecs3"};
    printf("%s: %.1f ns/call\n", names[which], 1e9 * best / (double)calls);
  }
  (void)sink;
  return 0;
}

int main(int argc, char **argv)
{
  if (argc > 1 && strcmp(argv[1], "stdin") == 0)
    return from_stdin();
  if (argc > 1 && strcmp(argv[1], "time") == 0)
    return timing(argc > 2 ? atol(argv[2]) : 1000000);
  self_check();
  return check_report("test_eigen");
}
