/* pool.c - a pthread worker pool with dynamic load balancing, and clocks.
 *
 * Workers are created once by dcc_pool_new and sleep on a condition
 * variable between jobs.  dcc_pool_for publishes a job (function, context,
 * range, block size) under the pool mutex, bumps a generation counter and
 * wakes the workers; every worker, the calling thread included (worker 0),
 * then claims blocks [begin, begin+block) by an atomic fetch-and-add on a
 * shared cursor until the cursor passes n.  So each block goes to exactly
 * one worker, and fast workers take more blocks (cf. reference-semantics
 * 5.3).  The caller returns once every helper has reported the job done.
 */
#define _POSIX_C_SOURCE 200809L
#include "dcc/runtime.h"

#include <pthread.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <time.h>
#include <unistd.h>

#define DCC_MAX_WORKERS 1024

typedef struct {
  dcc_pool *pool;
  int index;
} worker_arg;

struct dcc_pool {
  int nworkers;               /* the caller plus the helper threads */
  pthread_t *threads;         /* nworkers - 1 helpers */
  worker_arg *args;
  pthread_mutex_t lock;
  pthread_cond_t wake;        /* a new job or shutdown */
  pthread_cond_t idle;        /* the last helper finished the job */
  unsigned generation;        /* job number, guarded by lock */
  int busy;                   /* helpers still running the job */
  int shutdown;
  /* the current job (written under lock before the generation bump) */
  dcc_block_fn fn;
  void *ctx;
  uint32_t n, block;
  atomic_uint_fast64_t cursor; /* next unclaimed index; 64-bit so it cannot wrap */
};

int dcc_num_cores(void)
{
  long n = sysconf(_SC_NPROCESSORS_ONLN);
  return n > 0 ? (int)n : 1;
}

/* Claims and runs blocks until the range is exhausted. */
static void run_blocks(dcc_pool *p, int worker)
{
  for (;;) {
    uint64_t begin = atomic_fetch_add(&p->cursor, p->block);
    if (begin >= p->n)
      return;
    uint64_t end = begin + p->block < p->n ? begin + p->block : p->n;
    p->fn(p->ctx, (uint32_t)begin, (uint32_t)end, worker);
  }
}

static void *worker_main(void *arg)
{
  worker_arg *w = arg;
  dcc_pool *p = w->pool;
  unsigned seen = 0; /* jobs are numbered from 1; job 1 may start before we run */
  pthread_mutex_lock(&p->lock);
  for (;;) {
    while (!p->shutdown && p->generation == seen)
      pthread_cond_wait(&p->wake, &p->lock);
    if (p->shutdown)
      break;
    seen = p->generation;
    pthread_mutex_unlock(&p->lock);
    run_blocks(p, w->index);
    pthread_mutex_lock(&p->lock);
    if (--p->busy == 0)
      pthread_cond_signal(&p->idle);
  }
  pthread_mutex_unlock(&p->lock);
  return NULL;
}

dcc_pool *dcc_pool_new(int nworkers)
{
  if (nworkers <= 0)
    nworkers = dcc_num_cores();
  if (nworkers > DCC_MAX_WORKERS)
    nworkers = DCC_MAX_WORKERS;
  dcc_pool *p = calloc(1, sizeof *p);
  if (!p)
    return NULL;
  p->threads = calloc((size_t)nworkers, sizeof *p->threads);
  p->args = calloc((size_t)nworkers, sizeof *p->args);
  if (!p->threads || !p->args) {
    free(p->threads), free(p->args), free(p);
    return NULL;
  }
  pthread_mutex_init(&p->lock, NULL);
  pthread_cond_init(&p->wake, NULL);
  pthread_cond_init(&p->idle, NULL);
  atomic_init(&p->cursor, 0);
  p->nworkers = 1;
  /* Helpers that cannot be created are simply not used. */
  for (int i = 1; i < nworkers; i++) {
    p->args[i] = (worker_arg){p, i};
    if (pthread_create(&p->threads[i - 1], NULL, worker_main, &p->args[i]) != 0)
      break;
    p->nworkers++;
  }
  return p;
}

int dcc_pool_nworkers(const dcc_pool *p)
{
  return p->nworkers;
}

uint32_t dcc_pool_block_size(const dcc_pool *p, uint32_t n)
{
  uint32_t target = n / (32u * (uint32_t)p->nworkers), b = 64;
  while (b < 4096 && 2 * b <= target)
    b *= 2;
  return b;
}

void dcc_pool_for(dcc_pool *p, uint32_t n, uint32_t block, dcc_block_fn fn, void *ctx)
{
  if (n == 0)
    return;
  if (block == 0)
    block = dcc_pool_block_size(p, n);
  if (p->nworkers == 1 || n <= block) {
    /* one worker or one block: no need to wake anyone */
    for (uint64_t b = 0; b < n; b += block)
      fn(ctx, (uint32_t)b, (uint32_t)(b + block < n ? b + block : n), 0);
    return;
  }
  pthread_mutex_lock(&p->lock);
  p->fn = fn, p->ctx = ctx, p->n = n, p->block = block;
  atomic_store(&p->cursor, 0);
  p->busy = p->nworkers - 1;
  p->generation++;
  pthread_cond_broadcast(&p->wake);
  pthread_mutex_unlock(&p->lock);
  run_blocks(p, 0);
  pthread_mutex_lock(&p->lock);
  while (p->busy > 0)
    pthread_cond_wait(&p->idle, &p->lock);
  pthread_mutex_unlock(&p->lock);
}

void dcc_pool_free(dcc_pool *p)
{
  if (!p)
    return;
  pthread_mutex_lock(&p->lock);
  p->shutdown = 1;
  pthread_cond_broadcast(&p->wake);
  pthread_mutex_unlock(&p->lock);
  for (int i = 0; i < p->nworkers - 1; i++)
    pthread_join(p->threads[i], NULL);
  pthread_cond_destroy(&p->idle);
  pthread_cond_destroy(&p->wake);
  pthread_mutex_destroy(&p->lock);
  free(p->threads);
  free(p->args);
  free(p);
}

/* ---- clocks ---- */

static double seconds(clockid_t id)
{
  struct timespec ts;
  if (clock_gettime(id, &ts) != 0)
    return 0.0;
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

double dcc_time_now(void)
{
  return seconds(CLOCK_MONOTONIC);
}

double dcc_cpu_time(void)
{
  return seconds(CLOCK_PROCESS_CPUTIME_ID);
}
