/* test_kdtree.c - the k-d tree's sphere queries equal the brute-force search exactly.
 *
 * Without arguments: for 1-, 2- and 3-D point clouds (uniform, clustered,
 * many duplicates, all equal, an integer lattice, a few non-finite points)
 * of 0, 1, 2, 19, 20, 21, ... 10^5 points under several alive masks, random
 * centres (points themselves, dead points, anywhere) and radii (0, negative,
 * NaN, tiny, random, exactly a pairwise distance, infinite), the tree's
 * result is the brute force's, id for id; results are strictly ascending,
 * appended after what the buffer held, and exclude `self` and dead points.
 * One tree per dimension is rebuilt for every case, and rebuilding with n no
 * larger than before must not allocate.  Four threads querying one tree get
 * the single-threaded results.  Ends with a timing line (no assertion).
 *
 * "timing": only the timing comparison at 10^5 points.
 * "stdin": reads "build DIM N HAS_ALIVE [ALIVE...] COORD..." and
 * "query SELF C... R" commands (reals in any strtod syntax, SELF -1 for
 * none) and prints "size S allocs A" per build and two lines per query,
 * "tree K id..." and "brute K id...", for the Python oracle.
 */
#define _POSIX_C_SOURCE 200809L
#include "dcc/runtime.h"
#include "check.h"

#include <math.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

#ifdef DCC_DOUBLE
#define NEXTUP(x) nextafter(x, INFINITY)
#else
#define NEXTUP(x) nextafterf(x, INFINITY)
#endif

/* ---- deterministic random numbers (splitmix64) ---- */
static uint64_t rng_state = 0x2545F4914F6CDD1Dull;

static uint64_t rnd_u64(void)
{
  uint64_t z = (rng_state += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

static double rnd01(void) { return (double)(rnd_u64() >> 11) * 0x1p-53; }
static uint32_t rnd_below(uint32_t n) { return n ? (uint32_t)(rnd_u64() % n) : 0; }
static double rnd_range(double a, double b) { return a + (b - a) * rnd01(); }

/* ---- point clouds ---- */
enum { UNIFORM, CLUSTERED, DUPLICATES, ALL_EQUAL, LATTICE, NONFINITE, NKINDS };
static const char *const kind_names[NKINDS] = {"uniform", "clustered", "duplicates",
                                                "all-equal", "lattice", "nonfinite"};

static void make_points(dcc_real *pos, uint32_t n, int dim, int kind)
{
  double centers[5][3];
  for (int c = 0; c < 5; c++)
    for (int k = 0; k < 3; k++)
      centers[c][k] = rnd_range(-1, 1);
  for (uint32_t i = 0; i < n; i++) {
    int c = (int)rnd_below(5);
    for (int k = 0; k < dim; k++) {
      double v;
      switch (kind) {
      case CLUSTERED: /* sum of uniforms: a bump of width ~0.02 */
        v = centers[c][k] + 0.01 * (rnd01() + rnd01() + rnd01() - 1.5);
        break;
      case DUPLICATES: /* 5 values per axis: at most 125 distinct points */
        v = 0.25 * rnd_below(5);
        break;
      case ALL_EQUAL:
        v = 0.3 - 0.5 * k;
        break;
      case LATTICE:
        v = (double)rnd_below(10);
        break;
      default:
        v = rnd_range(-1, 1);
        break;
      }
      pos[(size_t)i * dim + k] = (dcc_real)v;
    }
    if (kind == NONFINITE && rnd_below(8) == 0) {
      const dcc_real bad[3] = {(dcc_real)NAN, (dcc_real)INFINITY, -(dcc_real)INFINITY};
      pos[(size_t)i * dim + rnd_below((uint32_t)dim)] = bad[rnd_below(3)];
    }
  }
}

enum { ALIVE_NULL, ALIVE_ALL, ALIVE_RANDOM, ALIVE_NONE, ALIVE_ONE, NMASKS };

/* Fills alive by mask kind; returns alive or NULL. */
static uint8_t *make_alive(uint8_t *alive, uint32_t n, int mask)
{
  uint32_t one = rnd_below(n);
  for (uint32_t i = 0; i < n; i++)
    alive[i] = mask == ALIVE_ALL      ? 1
               : mask == ALIVE_RANDOM ? (uint8_t)(rnd_below(10) < 7)
               : mask == ALIVE_ONE    ? (uint8_t)(i == one)
                                      : 0;
  return mask == ALIVE_NULL ? NULL : alive;
}

/* ---- comparing one query ---- */
typedef struct {
  const dcc_real *pos;
  const uint8_t *alive;
  uint32_t n;
  int dim;
} cloud;

static long queries_checked, nonempty_results;

/* Sets b to `pre` marker ids. */
static void prefill(dcc_idbuf *b, uint32_t pre)
{
  if (b->cap < pre) {
    b->ids = realloc(b->ids, pre * sizeof *b->ids);
    b->cap = pre;
  }
  for (uint32_t i = 0; i < pre; i++)
    b->ids[i] = 0xDEADBEEFu - i;
  b->len = pre;
}

/* Runs the query both ways (into buffers already holding some ids) and checks them. */
static void check_query(const dcc_kdtree *t, const cloud *cl, const dcc_real *c, dcc_real r,
                        uint32_t self, const char *what)
{
  static dcc_idbuf tb, bb;
  uint32_t pre = rnd_below(4); /* appending must keep what the buffers held */
  prefill(&tb, pre);
  prefill(&bb, pre);
  int rt = dcc_kdtree_sphere(t, c, r, self, &tb);
  int rb = dcc_brute_sphere(cl->pos, cl->n, cl->alive, cl->dim, c, r, self, &bb);
  queries_checked++;
  CHECK(rt == 0 && rb == 0, "%s: return codes %d %d", what, rt, rb);
  int same = tb.len == bb.len && !memcmp(tb.ids, bb.ids, (size_t)tb.len * sizeof *tb.ids);
  CHECK(same, "%s: r=%.9g self=%u: tree found %u, brute force %u", what, (double)r, self,
        tb.len - pre, bb.len - pre);
  for (uint32_t i = 0; i < pre; i++)
    CHECK(tb.ids[i] == 0xDEADBEEFu - i, "%s: prefix overwritten", what);
  int ok = 1;
  dcc_real rr = r * r;
  for (uint32_t i = pre; i < bb.len; i++) {
    uint32_t id = bb.ids[i];
    ok &= id < cl->n && id != self && (!cl->alive || cl->alive[id]) &&
          (i == pre || bb.ids[i - 1] < id) && r > 0 &&
          dcc_kd_dist2(cl->pos + (size_t)id * cl->dim, c, cl->dim) < rr;
  }
  CHECK(ok, "%s: brute-force result malformed", what);
  if (!(r > 0))
    CHECK(bb.len == pre, "%s: r=%g must give none", what, (double)r);
  nonempty_results += bb.len > pre;
}

/* A random radius of one of several sorts, for a cloud of extent `ext`. */
static dcc_real pick_radius(const cloud *cl, const dcc_real *c, double ext)
{
  uint32_t j = rnd_below(cl->n);
  switch (rnd_below(12)) {
  case 0:
    return 0;
  case 1:
    return -(dcc_real)rnd_range(0, ext);
  case 2:
    return (dcc_real)NAN;
  case 3:
    return (dcc_real)1e-30;
  case 4: /* exactly the distance to a point (where sqrt rounds back) */
  case 5:
    if (cl->n)
      return (dcc_real)sqrt((double)dcc_kd_dist2(cl->pos + (size_t)j * cl->dim, c, cl->dim));
    return 1;
  case 6: /* the next real above that distance */
    if (cl->n) {
      dcc_real d = (dcc_real)sqrt((double)dcc_kd_dist2(cl->pos + (size_t)j * cl->dim, c, cl->dim));
      return NEXTUP(d);
    }
    return 1;
  case 7:
  { /* everything: r*r infinite, overflowing (in float) or just large */
    const dcc_real big[3] = {(dcc_real)INFINITY, (dcc_real)1e30, (dcc_real)100};
    return big[rnd_below(3)];
  }
  case 8: /* a whole number: exact pairwise distances on the lattice */
    return (dcc_real)(1 + rnd_below(5));
  default:
    return (dcc_real)(ext * pow(rnd01(), 2) * 0.5);
  }
}

static void run_queries(const dcc_kdtree *t, const cloud *cl, int nq, const char *what)
{
  dcc_real c[3];
  for (int q = 0; q < nq; q++) {
    uint32_t self = UINT32_MAX, j = rnd_below(cl->n), how = rnd_below(5);
    for (int k = 0; k < cl->dim; k++) /* anywhere, or at a lattice site */
      c[k] = how == 4 ? (dcc_real)rnd_below(12) - 1 : (dcc_real)rnd_range(-1.2, 1.2);
    if (cl->n && how < 3) { /* centred at a point: excluded, included, or another one excluded */
      memcpy(c, cl->pos + (size_t)j * cl->dim, (size_t)cl->dim * sizeof *c);
      self = how == 0 ? j : how == 1 ? UINT32_MAX : rnd_below(cl->n);
    }
    check_query(t, cl, c, pick_radius(cl, c, 2), self, what);
  }
}

/* ---- the correctness sweep ---- */
static void sweep(void)
{
  static const uint32_t sizes[] = {0, 1, 2, 19, 20, 21, 22, 40, 41, 100, 1000, 5000};
  uint32_t nmax = 100000;
  dcc_real *pos = malloc((size_t)nmax * 3 * sizeof *pos);
  uint8_t *alive = malloc(nmax);
  for (int dim = 1; dim <= 3; dim++) {
    dcc_kdtree *t = dcc_kdtree_new(dim); /* one tree, rebuilt for every case */
    CHECK(t != NULL, "new tree of dim %d", dim);
    uint32_t built_max = 0;
    for (size_t s = 0; s < sizeof sizes / sizeof *sizes + 1; s++) {
      uint32_t n = s < sizeof sizes / sizeof *sizes ? sizes[s] : nmax;
      for (int kind = 0; kind < NKINDS; kind++)
        for (int mask = 0; mask < NMASKS; mask++) {
          if (n == nmax && mask != ALIVE_RANDOM && mask != ALIVE_NULL)
            continue;
          make_points(pos, n, dim, kind);
          cloud cl = {pos, make_alive(alive, n, mask), n, dim};
          uint64_t allocs = dcc_kdtree_num_allocs(t);
          CHECK(dcc_kdtree_build(t, pos, n, cl.alive) == 1, "build");
          if (n <= built_max)
            CHECK(dcc_kdtree_num_allocs(t) == allocs, "rebuild with n=%u <= %u allocated", n,
                  built_max);
          built_max = n > built_max ? n : built_max;
          uint32_t want = 0;
          for (uint32_t i = 0; i < n; i++) {
            int fin = 1;
            for (int k = 0; k < dim; k++)
              fin &= isfinite(pos[(size_t)i * dim + k]) != 0;
            want += fin && (!cl.alive || cl.alive[i]);
          }
          CHECK(dcc_kdtree_size(t) == want, "tree size %u, want %u", dcc_kdtree_size(t), want);
          char what[96];
          snprintf(what, sizeof what, "dim %d, %u %s points, mask %d", dim, n, kind_names[kind],
                   mask);
          run_queries(t, &cl, n == nmax ? 50 : 40, what);
        }
    }
    dcc_kdtree_free(t);
  }
  free(pos);
  free(alive);
}

/* ---- repeated rebuilds of one tree, as in a run of supersteps ---- */
static void rebuilds(void)
{
  uint32_t n = 5000;
  dcc_real *pos = malloc((size_t)n * 3 * sizeof *pos);
  uint8_t *alive = malloc(n);
  dcc_kdtree *t = dcc_kdtree_new(3);
  make_points(pos, n, 3, UNIFORM);
  memset(alive, 1, n);
  CHECK(dcc_kdtree_build(t, pos, n, alive) == 1, "first build");
  uint64_t allocs = dcc_kdtree_num_allocs(t);
  for (int step = 0; step < 20; step++) {
    for (uint32_t i = 0; i < 3 * n; i++) /* strands move */
      pos[i] += (dcc_real)rnd_range(-0.05, 0.05);
    for (uint32_t i = 0; i < n; i++) /* and some die */
      if (rnd_below(20) == 0)
        alive[i] = 0;
    uint32_t m = n - rnd_below(100); /* fewer strands in use */
    CHECK(dcc_kdtree_build(t, pos, m, alive) == 1, "rebuild");
    cloud cl = {pos, alive, m, 3};
    run_queries(t, &cl, 30, "rebuild");
  }
  CHECK(dcc_kdtree_num_allocs(t) == allocs, "rebuilds allocated: %llu -> %llu",
        (unsigned long long)allocs, (unsigned long long)dcc_kdtree_num_allocs(t));
  dcc_kdtree_free(t);
  free(pos);
  free(alive);
}

/* ---- boundary cases with exact arithmetic ---- */
static void boundary(void)
{
  /* (0,0) to (3,4) is exactly 5: not strictly inside r = 5 */
  const dcc_real pos[] = {0, 0, 3, 4, -3, 4, 0, 5, 0, 4.5f, 5, 0};
  const dcc_real origin[2] = {0, 0};
  dcc_kdtree *t = dcc_kdtree_new(2);
  dcc_idbuf b = {0};
  CHECK(dcc_kdtree_build(t, pos, 6, NULL) == 1, "build");
  CHECK(dcc_kdtree_sphere(t, origin, 5, 0, &b) == 0 && b.len == 1 && b.ids[0] == 4,
        "r = 5 keeps only the point at distance 4.5 (got %u)", b.len);
  b.len = 0;
  CHECK(dcc_kdtree_sphere(t, origin, NEXTUP((dcc_real)5), 0, &b) == 0 && b.len == 5,
        "just above 5: all five others (got %u)", b.len);
  b.len = 0;
  CHECK(dcc_kdtree_sphere(t, origin, 5, UINT32_MAX, &b) == 0 && b.len == 2 && b.ids[0] == 0,
        "without self the centre point is included");
  dcc_idbuf_free(&b);
  CHECK(b.ids == NULL && b.len == 0 && b.cap == 0, "idbuf_free resets");
  dcc_kdtree_free(t);
  CHECK(dcc_kdtree_new(0) == NULL && dcc_kdtree_new(4) == NULL, "dim must be 1..3");
  CHECK(dcc_brute_sphere(pos, 6, NULL, 4, origin, 1, 0, &b) == -1, "brute force dim 4");
  dcc_kdtree_free(NULL);
}

/* ---- concurrent queries ---- */
#define NTHREADS 4
typedef struct {
  const dcc_kdtree *t;
  const dcc_real *centers, *radii;
  const uint32_t *selves;
  int nq, dim;
  dcc_idbuf out;
  pthread_barrier_t *start;
  int failed;
} worker;

static void *query_all(void *arg)
{
  worker *w = arg;
  if (w->start)
    pthread_barrier_wait(w->start);
  for (int q = 0; q < w->nq; q++)
    w->failed |= dcc_kdtree_sphere(w->t, w->centers + q * w->dim, w->radii[q], w->selves[q],
                                   &w->out) != 0;
  return NULL;
}

static void concurrency(void)
{
  uint32_t n = 30000;
  int nq = 3000, dim = 3;
  dcc_real *pos = malloc((size_t)n * dim * sizeof *pos);
  dcc_real *centers = malloc((size_t)nq * dim * sizeof *centers);
  dcc_real *radii = malloc((size_t)nq * sizeof *radii);
  uint32_t *selves = malloc((size_t)nq * sizeof *selves);
  make_points(pos, n, dim, UNIFORM);
  for (int q = 0; q < nq; q++) {
    selves[q] = rnd_below(n);
    memcpy(centers + q * dim, pos + (size_t)selves[q] * dim, (size_t)dim * sizeof *pos);
    radii[q] = (dcc_real)rnd_range(0, 0.15);
  }
  dcc_kdtree *t = dcc_kdtree_new(dim);
  CHECK(dcc_kdtree_build(t, pos, n, NULL) == 1, "build");
  worker ref = {t, centers, radii, selves, nq, dim, {0}, NULL, 0}, w[NTHREADS];
  query_all(&ref);
  pthread_barrier_t start;
  pthread_barrier_init(&start, NULL, NTHREADS);
  pthread_t th[NTHREADS];
  for (int i = 0; i < NTHREADS; i++) {
    w[i] = ref;
    w[i].out = (dcc_idbuf){0};
    w[i].start = &start;
    pthread_create(&th[i], NULL, query_all, &w[i]);
  }
  for (int i = 0; i < NTHREADS; i++) {
    pthread_join(th[i], NULL);
    CHECK(!w[i].failed && w[i].out.len == ref.out.len &&
              !memcmp(w[i].out.ids, ref.out.ids, (size_t)ref.out.len * sizeof *ref.out.ids),
          "thread %d: %u ids, single-threaded %u", i, w[i].out.len, ref.out.len);
    dcc_idbuf_free(&w[i].out);
  }
  CHECK(ref.out.len > (uint32_t)nq, "concurrency test found neighbours (%u)", ref.out.len);
  pthread_barrier_destroy(&start);
  dcc_idbuf_free(&ref.out);
  dcc_kdtree_free(t);
  free(pos);
  free(centers);
  free(radii);
  free(selves);
}

/* ---- timing: every point queries its neighbourhood, as sphere(r) in each strand ---- */
static void timing(void)
{
  uint32_t n = 100000, nbrute = 1000;
  int dim = 3;
  dcc_real r = 0.083f; /* about 30 neighbours in [-1,1]^3 */
  dcc_real *pos = malloc((size_t)n * dim * sizeof *pos);
  make_points(pos, n, dim, UNIFORM);
  dcc_kdtree *t = dcc_kdtree_new(dim);
  dcc_idbuf b = {0};
  double t0 = dcc_time_now();
  CHECK(dcc_kdtree_build(t, pos, n, NULL) == 1, "build");
  double t1 = dcc_time_now();
  for (uint32_t i = 0; i < n; i++) {
    b.len = 0;
    CHECK(dcc_kdtree_sphere(t, pos + (size_t)i * dim, r, i, &b) == 0, "tree query");
  }
  double t2 = dcc_time_now();
  uint64_t found = 0;
  for (uint32_t i = 0; i < nbrute; i++) {
    b.len = 0;
    CHECK(dcc_brute_sphere(pos, n, NULL, dim, pos + (size_t)i * dim, r, i, &b) == 0, "brute");
    found += b.len;
  }
  double t3 = dcc_time_now();
  double tree_us = (t2 - t1) / n * 1e6, brute_us = (t3 - t2) / nbrute * 1e6;
  printf("timing (n=%u, 3-D, ~%.0f neighbours): build %.2f ms; per query: tree %.3f us, "
         "brute force %.1f us (%.0fx faster)\n",
         n, (double)found / nbrute, (t1 - t0) * 1e3, tree_us, brute_us, brute_us / tree_us);
  dcc_idbuf_free(&b);
  dcc_kdtree_free(t);
  free(pos);
}

/* ---- stdin driver for the Python oracle ---- */
static int next_token(char *buf, size_t len)
{
  char fmt[16];
  snprintf(fmt, sizeof fmt, "%%%zus", len - 1);
  return scanf(fmt, buf) == 1;
}

static double next_number(void)
{
  char buf[128];
  return next_token(buf, sizeof buf) ? strtod(buf, NULL) : NAN;
}

static void print_ids(const char *label, const dcc_idbuf *b)
{
  printf("%s %u", label, b->len);
  for (uint32_t i = 0; i < b->len; i++)
    printf(" %u", b->ids[i]);
  putchar('\n');
}

static int stdin_driver(void)
{
  char cmd[32];
  dcc_kdtree *t = NULL;
  dcc_real *pos = NULL;
  uint8_t *alive = NULL;
  uint32_t n = 0;
  int dim = 0, has_alive = 0;
  dcc_idbuf tb = {0}, bb = {0};
  while (next_token(cmd, sizeof cmd)) {
    if (!strcmp(cmd, "build")) {
      int d = (int)next_number();
      n = (uint32_t)next_number();
      has_alive = (int)next_number();
      if (d != dim) {
        dcc_kdtree_free(t);
        t = dcc_kdtree_new(d);
        dim = d;
      }
      pos = realloc(pos, ((size_t)n * dim + 1) * sizeof *pos);
      alive = realloc(alive, (size_t)n + 1);
      for (uint32_t i = 0; has_alive && i < n; i++)
        alive[i] = (uint8_t)next_number();
      for (size_t i = 0; i < (size_t)n * dim; i++)
        pos[i] = (dcc_real)next_number();
      if (!t || dcc_kdtree_build(t, pos, n, has_alive ? alive : NULL) != 1)
        return 1;
      printf("size %u allocs %llu\n", dcc_kdtree_size(t),
             (unsigned long long)dcc_kdtree_num_allocs(t));
    } else if (!strcmp(cmd, "query") && t) {
      double s = next_number();
      dcc_real c[3];
      for (int k = 0; k < dim; k++)
        c[k] = (dcc_real)next_number();
      dcc_real r = (dcc_real)next_number();
      uint32_t self = s < 0 ? UINT32_MAX : (uint32_t)s;
      tb.len = bb.len = 0;
      if (dcc_kdtree_sphere(t, c, r, self, &tb) ||
          dcc_brute_sphere(pos, n, has_alive ? alive : NULL, dim, c, r, self, &bb))
        return 1;
      print_ids("tree", &tb);
      print_ids("brute", &bb);
    } else {
      fprintf(stderr, "bad command %s\n", cmd);
      return 1;
    }
  }
  dcc_idbuf_free(&tb);
  dcc_idbuf_free(&bb);
  dcc_kdtree_free(t);
  free(pos);
  free(alive);
  return 0;
}

int main(int argc, char **argv)
{
  if (argc > 1 && !strcmp(argv[1], "stdin"))
    return stdin_driver();
  if (argc > 1 && !strcmp(argv[1], "timing")) {
    timing();
    return check_report("test_kdtree");
  }
  boundary();
  sweep();
  rebuilds();
  concurrency();
  CHECK(nonempty_results > queries_checked / 4, "%ld of %ld queries found points",
        nonempty_results, queries_checked);
  printf("%ld queries checked, %ld nonempty\n", queries_checked, nonempty_results);
  timing();
  return check_report("test_kdtree");
}
