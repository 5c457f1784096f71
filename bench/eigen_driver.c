/* eigen_driver.c - ns per call of two builds of runtime/src/eigen.c ("old", its
 * entry points renamed old_dcc_*, and "new"), alternating in one process.
 *
 *   eigen_driver FILE.f64 ROUNDS
 * FILE.f64: raw float64 matrices, 9 values each (row-major; 2x2 calls take the
 * leading block).  Prints, per entry point and build, the median over ROUNDS of
 * the thread CPU time of one pass over all matrices, divided by their number. */
#include "dcc/runtime.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

void old_dcc_evals2(const dcc_real m[4], dcc_real evals[2]);
void old_dcc_evecs2(const dcc_real m[4], dcc_real evals[2], dcc_real vecs[4]);
void old_dcc_evals3(const dcc_real m[9], dcc_real evals[3]);
void old_dcc_evecs3(const dcc_real m[9], dcc_real evals[3], dcc_real vecs[9]);

typedef struct {
  const char *name;
  int n, vectors;
  void (*fn[2])(void);
} entry;

static double now(void)
{
  struct timespec t;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static int cmp(const void *a, const void *b)
{
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

/* One pass: seconds per call. */
static double pass(const entry *e, int which, const dcc_real *m2, const dcc_real *m3, long count,
                   volatile double *sink)
{
  dcc_real ev[3], vec[9];
  double acc = 0, t0 = now();
  for (long k = 0; k < count; k++) {
    if (e->n == 2 && e->vectors)
      ((void (*)(const dcc_real *, dcc_real *, dcc_real *))e->fn[which])(m2 + 4 * k, ev, vec), acc += vec[1];
    else if (e->n == 2)
      ((void (*)(const dcc_real *, dcc_real *))e->fn[which])(m2 + 4 * k, ev);
    else if (e->vectors)
      ((void (*)(const dcc_real *, dcc_real *, dcc_real *))e->fn[which])(m3 + 9 * k, ev, vec), acc += vec[1];
    else
      ((void (*)(const dcc_real *, dcc_real *))e->fn[which])(m3 + 9 * k, ev);
    acc += ev[0];
  }
  double t = now() - t0;
  *sink += acc;
  return t / (double)count;
}

int main(int argc, char **argv)
{
  if (argc != 3)
    return fprintf(stderr, "usage: %s FILE.f64 ROUNDS\n", argv[0]), 2;
  FILE *f = fopen(argv[1], "rb");
  if (!f)
    return perror(argv[1]), 1;
  fseek(f, 0, SEEK_END);
  long count = ftell(f) / (9 * (long)sizeof(double));
  rewind(f);
  double *raw = malloc((size_t)count * 9 * sizeof *raw);
  dcc_real *m3 = malloc((size_t)count * 9 * sizeof *m3), *m2 = malloc((size_t)count * 4 * sizeof *m2);
  if (!raw || !m3 || !m2 || fread(raw, sizeof *raw, (size_t)count * 9, f) != (size_t)count * 9)
    return fprintf(stderr, "%s: short read\n", argv[1]), 1;
  fclose(f);
  for (long k = 0; k < count; k++) {
    for (int i = 0; i < 9; i++)
      m3[9 * k + i] = (dcc_real)raw[9 * k + i];
    m2[4 * k] = m3[9 * k], m2[4 * k + 1] = m3[9 * k + 1];
    m2[4 * k + 2] = m3[9 * k + 3], m2[4 * k + 3] = m3[9 * k + 4];
  }
  const entry entries[] = {
      {"evals2", 2, 0, {(void (*)(void))old_dcc_evals2, (void (*)(void))dcc_evals2}},
      {"evecs2", 2, 1, {(void (*)(void))old_dcc_evecs2, (void (*)(void))dcc_evecs2}},
      {"evals3", 3, 0, {(void (*)(void))old_dcc_evals3, (void (*)(void))dcc_evals3}},
      {"evecs3", 3, 1, {(void (*)(void))old_dcc_evecs3, (void (*)(void))dcc_evecs3}},
  };
  int rounds = atoi(argv[2]);
  double *t = malloc(2 * (size_t)rounds * sizeof *t);
  volatile double sink = 0;
  for (int k = 0; k < 4; k++) {
    for (int r = 0; r < rounds; r++)
      for (int which = 0; which < 2; which++)
        t[which * rounds + r] = pass(&entries[k], (r + which) % 2, m2, m3, count, &sink);
    /* t[0..rounds) alternate old/new: sort each build's own times */
    double own[2][64];
    int c[2] = {0, 0};
    for (int r = 0; r < rounds; r++)
      for (int which = 0; which < 2; which++) {
        int b = (r + which) % 2;
        if (c[b] < 64)
          own[b][c[b]++] = t[which * rounds + r];
      }
    for (int b = 0; b < 2; b++)
      qsort(own[b], (size_t)c[b], sizeof own[b][0], cmp);
    printf("%s old %.1f new %.1f ns/call\n", entries[k].name, 1e9 * own[0][c[0] / 2], 1e9 * own[1][c[1] / 2]);
  }
  free(t), free(raw), free(m3), free(m2);
  return 0;
}
