/* test_pool.c - the worker pool hands every index to exactly one worker.
 *
 * For 1, 2 and 4 workers and ranges from empty to 10^6: every index is
 * visited exactly once (per-index atomic counters), blocks are aligned and
 * no longer than the block size, worker ids are in range, and the number of
 * calls is ceil(n / block).  Also checks that the helpers really run
 * concurrently and that the automatic block size follows its rule. */
#include "dcc/runtime.h"
#include "check.h"

#include <stdatomic.h>
#include <stdlib.h>

#define NMAX 1000000u

typedef struct {
  atomic_uint *count;
  atomic_uint calls;
  atomic_uint bad;
  atomic_ullong sum;
  uint32_t n, block;
  int nworkers;
} visit_ctx;

static void visit(void *arg, uint32_t begin, uint32_t end, int worker)
{
  visit_ctx *c = arg;
  atomic_fetch_add(&c->calls, 1);
  if (begin % c->block != 0 || end <= begin || end - begin > c->block || end > c->n ||
      (end - begin < c->block && end != c->n) || worker < 0 || worker >= c->nworkers)
    atomic_fetch_add(&c->bad, 1);
  unsigned long long s = 0;
  for (uint32_t i = begin; i < end; i++) {
    atomic_fetch_add_explicit(&c->count[i], 1, memory_order_relaxed);
    s += i;
  }
  atomic_fetch_add(&c->sum, s);
}

static void run_case(dcc_pool *p, atomic_uint *count, uint32_t n, uint32_t block)
{
  visit_ctx c;
  c.count = count;
  atomic_init(&c.calls, 0);
  atomic_init(&c.bad, 0);
  atomic_init(&c.sum, 0);
  c.n = n;
  c.block = block ? block : dcc_pool_block_size(p, n);
  c.nworkers = dcc_pool_nworkers(p);
  for (uint32_t i = 0; i < n; i++)
    atomic_init(&count[i], 0);
  dcc_pool_for(p, n, block, visit, &c);
  uint32_t wrong = 0;
  for (uint32_t i = 0; i < n; i++)
    wrong += atomic_load(&count[i]) != 1;
  unsigned long long want_sum = n ? (unsigned long long)n * (n - 1) / 2 : 0;
  uint32_t want_calls = n ? (n + c.block - 1) / c.block : 0;
  CHECK(wrong == 0, "n=%u block=%u workers=%d: %u indices not visited once", n, block, c.nworkers, wrong);
  CHECK(atomic_load(&c.sum) == want_sum, "n=%u block=%u: index sum", n, block);
  CHECK(atomic_load(&c.calls) == want_calls, "n=%u block=%u: %u calls, want %u", n, block,
        atomic_load(&c.calls), want_calls);
  CHECK(atomic_load(&c.bad) == 0, "n=%u block=%u: malformed block", n, block);
}

/* Each block waits until all workers hold a block: only possible if the
 * pool really runs nworkers blocks at the same time. */
typedef struct {
  atomic_int arrived;
  atomic_int timed_out;
  int nworkers;
} gather_ctx;

static void gather(void *arg, uint32_t begin, uint32_t end, int worker)
{
  (void)begin, (void)end, (void)worker;
  gather_ctx *g = arg;
  atomic_fetch_add(&g->arrived, 1);
  double t0 = dcc_time_now();
  while (atomic_load(&g->arrived) < g->nworkers)
    if (dcc_time_now() - t0 > 10.0) {
      atomic_store(&g->timed_out, 1);
      return;
    }
}

static void check_concurrency(dcc_pool *p)
{
  gather_ctx g;
  atomic_init(&g.arrived, 0);
  atomic_init(&g.timed_out, 0);
  g.nworkers = dcc_pool_nworkers(p);
  dcc_pool_for(p, (uint32_t)g.nworkers, 1, gather, &g);
  CHECK(!atomic_load(&g.timed_out), "%d workers did not run concurrently", g.nworkers);
}

static void check_block_size(dcc_pool *p)
{
  int nw = dcc_pool_nworkers(p);
  CHECK(dcc_pool_block_size(p, 0) == 64, "block size for n=0");
  CHECK(dcc_pool_block_size(p, 100) == 64, "block size for n=100");
  CHECK(dcc_pool_block_size(p, 4000000000u) == 4096, "block size cap");
  uint32_t n = 100000, b = dcc_pool_block_size(p, n), target = n / (32u * (uint32_t)nw);
  CHECK(b >= 64 && b <= 4096 && (b & (b - 1)) == 0, "block size %u is a power of two", b);
  CHECK(b <= target && (b == 4096 || 2 * b > target), "block size %u for target %u", b, target);
}

int main(void)
{
  atomic_uint *count = malloc(NMAX * sizeof *count);
  const uint32_t sizes[] = {0, 1, 5, 63, 64, 65, 1000, 4097, 100000, NMAX};
  const uint32_t blocks[] = {0, 1, 7, 64, 4096, 5000};
  const int workers[] = {1, 2, 4};
  for (int w = 0; w < 3; w++) {
    dcc_pool *p = dcc_pool_new(workers[w]);
    CHECK(p && dcc_pool_nworkers(p) == workers[w], "pool of %d workers", workers[w]);
    for (int s = 0; s < 10; s++)
      for (int b = 0; b < 6; b++)
        if (!(blocks[b] == 1 && sizes[s] > 100000))
          run_case(p, count, sizes[s], blocks[b]);
    run_case(p, count, NMAX, 1);  /* a million one-index blocks */
    for (int rep = 0; rep < 300; rep++) /* many short jobs on the same workers */
      run_case(p, count, 200, 16);
    check_concurrency(p);
    check_block_size(p);
    dcc_pool_free(p);
  }
  dcc_pool *dflt = dcc_pool_new(0);
  CHECK(dflt && dcc_pool_nworkers(dflt) == dcc_num_cores(), "default pool size");
  run_case(dflt, count, 12345, 0);
  dcc_pool_free(dflt);
  free(count);
  return check_report("test_pool");
}
