/* world.c - strand storage, supersteps and what generated strand code calls
 * (see dcc/world.h for the model).
 *
 * Storage: S[cur] holds the current states ("in"), S[1-cur] the states a
 * superstep writes ("out"); programs without supersteps use S[0] only.  A
 * strand that stabilizes is written to "out" in its superstep and, after the
 * swap, copied back the next superstep (status STABLE_SYNC), so both copies
 * hold its final state from then on and neighbours keep seeing it.
 *
 * A superstep hands out blocks of strands to the workers; each block has its
 * own print text, newborn list and first error, and blocks are contiguous
 * and ascending, so concatenating them in block order gives strand order
 * whatever worker ran them.
 */
#define _POSIX_C_SOURCE 200809L
#include "dcc/runtime.h"

#include <math.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <unistd.h>

struct dcc_block {
  dcc_strbuf pr;
  unsigned char *born; /* states of strands made by `new`, in creation order */
  uint32_t nborn, born_cap;
  char err[512];       /* first error of the block ("" none) */
  uint32_t err_strand; /* the strand that err names (UINT32_MAX: none) */
};

struct dcc_world {
  dcc_program prog;
  void *G;
  FILE *out;
  const char *name;
  dcc_pool *pool;
  int nworkers;
  dcc_ctx *ctx;        /* one per worker, then one for sequential code */
  unsigned char *S[2];
  int cur;
  uint8_t *status;
  uint32_t n;
  uint64_t cap;        /* allocated states in S[0], S[1], status */
  uint32_t nactive, nstable;
  uint64_t max_strands;
  atomic_uint_fast64_t nborn; /* spawned this superstep, all blocks */
  uint32_t nalive0;    /* alive at the start of the superstep */
  dcc_block *blocks;
  uint32_t nblocks, blocks_cap, block_size;
  dcc_block gblk;      /* sequential code's block */
  dcc_kdtree *tree;
  dcc_real *posbuf;
  uint8_t *alive;
  uint64_t posbuf_cap;
  uint32_t steps;
  int verbose;
  int stream;          /* print straight to out (strands run one at a time) */
  double t_start, t_report;
  const char *phase;   /* for error messages */
  char err[1024];
};

/* ---- text buffers ---- */

static int sb_reserve(dcc_strbuf *b, size_t extra)
{
  if (b->len + extra + 1 <= b->cap)
    return 0;
  size_t cap = b->cap ? b->cap : 256;
  while (cap < b->len + extra + 1)
    cap *= 2;
  char *p = realloc(b->buf, cap);
  if (!p) {
    b->failed = 1;
    return -1;
  }
  b->buf = p, b->cap = cap;
  return 0;
}

static void sb_printf(dcc_strbuf *b, const char *fmt, ...)
#ifdef __GNUC__
    __attribute__((format(printf, 2, 3)))
#endif
    ;
static void sb_printf(dcc_strbuf *b, const char *fmt, ...)
{
  va_list ap;
  va_start(ap, fmt);
  char small[64];
  int k = vsnprintf(small, sizeof small, fmt, ap);
  va_end(ap);
  if (k < 0 || sb_reserve(b, (size_t)k))
    return;
  if ((size_t)k < sizeof small) {
    memcpy(b->buf + b->len, small, (size_t)k + 1);
  } else {
    va_start(ap, fmt);
    vsnprintf(b->buf + b->len, (size_t)k + 1, fmt, ap);
    va_end(ap);
  }
  b->len += (size_t)k;
}

void dcc_sb_puts(dcc_strbuf *b, const char *s)
{
  size_t k = strlen(s);
  if (sb_reserve(b, k))
    return;
  memcpy(b->buf + b->len, s, k + 1);
  b->len += k;
}

#ifdef DCC_DOUBLE
#define REAL_DIGITS 17
#else
#define REAL_DIGITS 9
#endif

void dcc_sb_real(dcc_strbuf *b, dcc_real x) { sb_printf(b, "%.*g", REAL_DIGITS, (double)x); }
void dcc_sb_int(dcc_strbuf *b, dcc_int x) { sb_printf(b, "%lld", (long long)x); }
void dcc_sb_bool(dcc_strbuf *b, int v) { dcc_sb_puts(b, v ? "true" : "false"); }

void dcc_sb_free(dcc_strbuf *b)
{
  free(b->buf);
  memset(b, 0, sizeof *b);
}

/* ---- the world ---- */

static uint64_t default_max_strands(const dcc_program *p)
{
  long pages = sysconf(_SC_PHYS_PAGES), psize = sysconf(_SC_PAGESIZE);
  double mem = (pages > 0 && psize > 0) ? (double)pages * (double)psize : 4e9;
  /* both state copies, a newborn copy, status, and the k-d tree's point, id and mask */
  double per = 3.0 * (double)p->strand_size + 1 + (p->pos_dim ? 4.0 * sizeof(dcc_real) + 12 : 0);
  double n = 0.5 * mem / per;
  return n > (double)(UINT32_MAX - 1) ? (uint64_t)(UINT32_MAX - 1) : (uint64_t)n;
}

dcc_world *dcc_world_new(const dcc_program *prog, void *G, FILE *out)
{
  dcc_world *W = calloc(1, sizeof *W);
  if (!W)
    return NULL;
  W->prog = *prog;
  W->G = G;
  W->out = out ? out : stdout;
  W->name = "dcc";
  W->max_strands = default_max_strands(prog);
  W->phase = "global initialization";
  atomic_init(&W->nborn, 0);
  W->ctx = calloc(1, sizeof *W->ctx); /* the sequential context; workers come with start */
  if (!W->ctx) {
    free(W);
    return NULL;
  }
  W->nworkers = 0;
  dcc_ctx *X = &W->ctx[0];
  X->W = W, X->G = G, X->self = UINT32_MAX, X->blk = &W->gblk, X->pr = &W->gblk.pr;
  X->worker = -1;
  W->stream = prog->prints && !prog->bsp;
  W->t_start = dcc_time_now();
  return W;
}

void dcc_world_set_name(dcc_world *W, const char *name) { W->name = name; }
void dcc_world_set_output(dcc_world *W, FILE *out) { W->out = out ? out : stdout; }
void dcc_world_set_verbose(dcc_world *W, int verbose) { W->verbose = verbose; }
void dcc_world_set_max_strands(dcc_world *W, uint64_t max)
{
  W->max_strands = max ? (max > UINT32_MAX - 1 ? UINT32_MAX - 1 : max) : default_max_strands(&W->prog);
}
uint64_t dcc_world_max_strands(const dcc_world *W) { return W->max_strands; }
int dcc_world_nworkers(const dcc_world *W) { return W->nworkers; }
dcc_pool *dcc_world_pool(dcc_world *W) { return W->pool; }

static dcc_ctx *seq_ctx(dcc_world *W) { return &W->ctx[W->nworkers]; }
dcc_ctx *dcc_world_ctx(dcc_world *W) { return seq_ctx(W); }

int dcc_world_start(dcc_world *W, int nworkers)
{
  /* strands that print run one at a time, so the text streams out in strand order */
  W->pool = dcc_pool_new(W->stream ? 1 : nworkers);
  if (!W->pool) {
    snprintf(W->err, sizeof W->err, "cannot start worker threads");
    return -1;
  }
  int nw = dcc_pool_nworkers(W->pool);
  dcc_ctx *ctx = calloc((size_t)nw + 1, sizeof *ctx);
  if (!ctx) {
    snprintf(W->err, sizeof W->err, "out of memory");
    return -1;
  }
  ctx[nw] = W->ctx[0];
  free(W->ctx);
  W->ctx = ctx;
  W->nworkers = nw;
  for (int w = 0; w < nw; w++) {
    ctx[w].W = W, ctx[w].G = W->G, ctx[w].worker = w, ctx[w].self = UINT32_MAX;
  }
  return 0;
}

static int grow(dcc_world *W, uint64_t need)
{
  if (need <= W->cap)
    return 0;
  uint64_t cap = W->cap ? W->cap : 64;
  while (cap < need)
    cap *= 2;
  size_t sz = W->prog.strand_size;
  for (int k = 0; k < (W->prog.bsp ? 2 : 1); k++) {
    unsigned char *p = realloc(W->S[k], (size_t)cap * sz);
    if (!p)
      return -1;
    W->S[k] = p;
  }
  uint8_t *st = realloc(W->status, (size_t)cap);
  if (!st)
    return -1;
  W->status = st;
  W->cap = cap;
  return 0;
}

int dcc_world_alloc(dcc_world *W, uint64_t n)
{
  if (n > W->max_strands) {
    snprintf(W->err, sizeof W->err, "too many strands (%llu; the limit is %llu, set with -maxstrands)",
             (unsigned long long)n, (unsigned long long)W->max_strands);
    return -1;
  }
  if (grow(W, n ? n : 1)) {
    snprintf(W->err, sizeof W->err, "out of memory for %llu strands", (unsigned long long)n);
    return -1;
  }
  memset(W->S[W->cur], 0, (size_t)n * W->prog.strand_size);
  memset(W->status, DCC_ST_ACTIVE, (size_t)n);
  W->n = (uint32_t)n;
  W->nactive = (uint32_t)n;
  W->nstable = 0;
  W->phase = "strand creation";
  return 0;
}

void dcc_world_reset(dcc_world *W)
{
  W->n = 0, W->nactive = 0, W->nstable = 0, W->steps = 0, W->cur = 0;
  W->err[0] = 0;
  W->gblk.err[0] = 0, W->gblk.pr.len = 0;
  for (int w = 0; w <= W->nworkers; w++)
    W->ctx[w].failed = 0, W->ctx[w].maxsteps = 0;
  W->phase = "global initialization";
}

uint32_t dcc_world_nstrands(const dcc_world *W) { return W->n; }
void *dcc_world_states(dcc_world *W) { return W->S[W->cur]; }
const uint8_t *dcc_world_status(const dcc_world *W) { return W->status; }
uint32_t dcc_world_num_active(const dcc_world *W) { return W->nactive; }
uint32_t dcc_world_num_stable(const dcc_world *W) { return W->nstable; }
uint32_t dcc_world_steps(const dcc_world *W) { return W->steps; }
const char *dcc_world_error(const dcc_world *W) { return W->err; }

static void block_free(dcc_block *b)
{
  dcc_sb_free(&b->pr);
  free(b->born);
}

void dcc_world_free(dcc_world *W)
{
  if (!W)
    return;
  dcc_pool_free(W->pool);
  for (int w = 0; w <= W->nworkers; w++)
    for (int d = 0; d < DCC_MAX_QUERY_DEPTH; d++)
      dcc_idbuf_free(&W->ctx[w].nbr[d]);
  for (int w = 0; w <= W->nworkers; w++)
    dcc_seq_heap_free(&W->ctx[w].seq_heap);
  free(W->ctx);
  for (uint32_t b = 0; b < W->blocks_cap; b++)
    block_free(&W->blocks[b]);
  free(W->blocks);
  block_free(&W->gblk);
  free(W->S[0]);
  free(W->S[1]);
  free(W->status);
  dcc_kdtree_free(W->tree);
  free(W->posbuf);
  free(W->alive);
  free(W);
}

/* ---- the sequence heap ---- */
void dcc_world_collect(dcc_world *W)
{
  const dcc_program *p = &W->prog;
  int any = 0;
  for (int w = 0; w <= W->nworkers; w++)
    any |= W->ctx[w].seq_heap != NULL;
  if (!any)
    return;
  size_t sz = p->strand_size;
  const unsigned char *in = W->S[W->cur];
  for (uint32_t i = 0; i < W->n; i++)
    for (int k = 0; k < p->nseq_state; k++) {
      const dcc_seq *s;
      memcpy(&s, in + (size_t)i * sz + p->seq_state[k], sizeof s);
      dcc_seq_mark(s);
    }
  for (int k = 0; k < p->nseq_globals; k++) {
    const dcc_seq *s;
    memcpy(&s, (const unsigned char *)W->G + p->seq_globals[k], sizeof s);
    dcc_seq_mark(s);
  }
  for (int w = 0; w <= W->nworkers; w++)
    dcc_seq_sweep(&W->ctx[w].seq_heap);
}
uint64_t dcc_world_seq_count(const dcc_world *W)
{
  uint64_t n = 0;
  for (int w = 0; w <= W->nworkers; w++)
    n += dcc_seq_heap_count(W->ctx[w].seq_heap);
  return n;
}
/* ---- errors and output ---- */

void dcc_fail(dcc_ctx *X, const char *fmt, ...)
{
  dcc_block *b = X->blk;
  X->failed = 1;
  /* a block's error is its lowest strand's: one strand at a time, strands run in
   * order and the block stops at the first error; in the lanes (SIMD across
   * strands) a later strand may fail first, and the lower ones run on */
  if (!b || (b->err[0] && !(X->self < b->err_strand)))
    return;
  char msg[400];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(msg, sizeof msg, fmt, ap);
  va_end(ap);
  dcc_world *W = X->W;
  b->err_strand = X->self;
  if (X->self != UINT32_MAX)
    snprintf(b->err, sizeof b->err, "error in strand %u (%s, superstep %u): %s", X->self, W->phase,
             W->steps, msg);
  else
    snprintf(b->err, sizeof b->err, "error in %s: %s", W->phase, msg);
}

bool dcc_index_fail(dcc_ctx *X, const char *site, int64_t i, uint64_t n)
{
  dcc_fail(X, "%s: index %lld is out of range for a sequence of length %llu", site, (long long)i,
           (unsigned long long)n);
  return false;
}

/* Writes a block's print text (in order) and takes its error; 0 or -1. */
static int drain(dcc_world *W, dcc_block *b)
{
  if (b->pr.len)
    fwrite(b->pr.buf, 1, b->pr.len, W->out);
  b->pr.len = 0;
  if (b->pr.failed) {
    b->pr.failed = 0;
    if (!b->err[0])
      snprintf(b->err, sizeof b->err, "out of memory for print output"), b->err_strand = 0;
  }
  if (b->err[0]) {
    if (!W->err[0])
      snprintf(W->err, sizeof W->err, "%s", b->err);
    b->err[0] = 0;
    return -1;
  }
  return 0;
}

void dcc_print_end(dcc_ctx *X)
{
  dcc_world *W = X->W;
  if (W->stream && X->pr->len) {
    fwrite(X->pr->buf, 1, X->pr->len, W->out);
    X->pr->len = 0;
    fflush(W->out);
  }
}

int dcc_world_sync(dcc_world *W)
{
  int rc = drain(W, &W->gblk);
  fflush(W->out);
  seq_ctx(W)->failed = 0;
  return rc;
}

/* ---- blocks ---- */

typedef struct {
  dcc_world *W;
  void (*fn)(dcc_ctx *X, uint32_t begin, uint32_t end);
  void (*run)(dcc_ctx *X, uint32_t begin, uint32_t end, uint32_t limit);
  uint32_t limit;
} block_job;

static void trampoline(void *vjob, uint32_t begin, uint32_t end, int worker)
{
  block_job *job = vjob;
  dcc_world *W = job->W;
  dcc_ctx *X = &W->ctx[worker];
  X->blk = &W->blocks[begin / W->block_size];
  X->pr = &X->blk->pr;
  X->failed = 0;
  if (job->fn)
    job->fn(X, begin, end);
  else
    job->run(X, begin, end, job->limit);
  X->self = UINT32_MAX;
}

/* Runs job over [0, n) in blocks, then writes the blocks' text and reports the
 * first error in strand order.  A superstep writes "out"; everything else
 * writes the current states (X->out == X->in). */
static int run_blocks(dcc_world *W, block_job *job, int superstep)
{
  uint32_t n = W->n;
  W->block_size = n ? dcc_pool_block_size(W->pool, n) : 1;
  uint32_t nb = n ? (n + W->block_size - 1) / W->block_size : 0;
  if (nb > W->blocks_cap) {
    dcc_block *b = realloc(W->blocks, (size_t)nb * sizeof *b);
    if (!b) {
      snprintf(W->err, sizeof W->err, "out of memory");
      return -1;
    }
    memset(b + W->blocks_cap, 0, (size_t)(nb - W->blocks_cap) * sizeof *b);
    W->blocks = b, W->blocks_cap = nb;
  }
  W->nblocks = nb;
  for (uint32_t b = 0; b < nb; b++)
    W->blocks[b].nborn = 0, W->blocks[b].err[0] = 0, W->blocks[b].pr.len = 0;
  for (int w = 0; w < W->nworkers; w++) {
    dcc_ctx *X = &W->ctx[w];
    X->in = W->S[W->cur];
    X->out = superstep ? W->S[1 - W->cur] : W->S[W->cur];
    X->status = W->status;
    X->n = n;
  }
  dcc_pool_for(W->pool, n, W->block_size, trampoline, job);
  int rc = 0;
  for (uint32_t b = 0; b < nb; b++)
    if (drain(W, &W->blocks[b]))
      rc = -1;
  fflush(W->out);
  return rc;
}

int dcc_world_init_strands(dcc_world *W, void (*init_block)(dcc_ctx *X, uint32_t begin, uint32_t end))
{
  block_job job = {W, init_block, NULL, 0};
  W->phase = "strand creation";
  int rc = run_blocks(W, &job, 0);
  if (rc == 0 && W->prog.global_start) { /* 2.0 `start { }`: once, before any update */
    dcc_ctx *X = seq_ctx(W);
    X->in = X->out = W->S[W->cur];
    X->status = W->status;
    X->n = W->n;
    W->phase = "the global start";
    W->prog.global_start(X);
    rc = dcc_world_sync(W);
  }
  if (rc == 0)
    dcc_world_collect(W);
  return rc;
}

static void recount(dcc_world *W)
{
  uint32_t na = 0, ns = 0;
  for (uint32_t i = 0; i < W->n; i++) {
    uint8_t s = W->status[i];
    na += s == DCC_ST_ACTIVE;
    ns += s == DCC_ST_STABLE || s == DCC_ST_STABLE_SYNC;
  }
  W->nactive = na, W->nstable = ns;
}

/* ---- what strand code calls ---- */

void *dcc_spawn(dcc_ctx *X)
{
  dcc_world *W = X->W;
  dcc_block *b = X->blk;
  uint64_t k = atomic_fetch_add(&W->nborn, 1);
  if ((uint64_t)W->nalive0 + k + 1 > W->max_strands) {
    dcc_fail(X, "population cap reached: a 'new' strand would make %llu strands (the limit is %llu, "
                "set with -maxstrands)",
             (unsigned long long)W->nalive0 + k + 1, (unsigned long long)W->max_strands);
    return NULL;
  }
  size_t sz = W->prog.strand_size;
  if (b->nborn == b->born_cap) {
    uint32_t cap = b->born_cap ? 2 * b->born_cap : 8;
    unsigned char *p = realloc(b->born, (size_t)cap * sz);
    if (!p) {
      dcc_fail(X, "out of memory for a 'new' strand");
      return NULL;
    }
    b->born = p, b->born_cap = cap;
  }
  void *s = b->born + (size_t)b->nborn++ * sz;
  memset(s, 0, sz);
  return s;
}

void dcc_sphere(dcc_ctx *X, const dcc_real *centre, dcc_real r, int depth)
{
  dcc_idbuf *b = &X->nbr[depth];
  b->len = 0;
  if (dcc_kdtree_sphere(X->W->tree, centre, r, X->self, b) != 0)
    dcc_fail(X, "out of memory in a sphere() query");
}

void dcc_stabilize_all(dcc_ctx *X)
{
  dcc_world *W = X->W;
  size_t sz = W->prog.strand_size;
  unsigned char *in = W->S[W->cur];
  for (uint32_t i = 0; i < W->n; i++) {
    if (W->status[i] != DCC_ST_ACTIVE)
      continue;
    X->self = i;
    W->prog.stabilize(X, in + (size_t)i * sz);
    W->status[i] = W->prog.bsp ? DCC_ST_STABLE_SYNC : DCC_ST_STABLE;
  }
  X->self = UINT32_MAX;
  W->nstable += W->nactive;
  W->nactive = 0;
}

void dcc_die_all(dcc_ctx *X)
{
  dcc_world *W = X->W;
  for (uint32_t i = 0; i < W->n; i++)
    if (W->status[i] == DCC_ST_ACTIVE)
      W->status[i] = DCC_ST_DEAD;
  W->nactive = 0;
}

uint32_t dcc_num_active(const dcc_ctx *X) { return X->W->nactive; }
uint32_t dcc_num_stable(const dcc_ctx *X) { return X->W->nstable; }
uint32_t dcc_num_strands(const dcc_ctx *X) { return X->W->nactive + X->W->nstable; }

/* ---- supersteps ---- */

static int build_tree(dcc_world *W)
{
  int d = W->prog.pos_dim;
  uint32_t n = W->n;
  if (!W->tree && !(W->tree = dcc_kdtree_new(d)))
    return -1;
  if ((uint64_t)n * d > W->posbuf_cap) {
    uint64_t cap = (uint64_t)n * d * 2;
    dcc_real *p = realloc(W->posbuf, (size_t)cap * sizeof *p);
    uint8_t *a = realloc(W->alive, (size_t)cap);
    if (p)
      W->posbuf = p;
    if (a)
      W->alive = a;
    if (!p || !a)
      return -1;
    W->posbuf_cap = cap;
  }
  size_t sz = W->prog.strand_size;
  const unsigned char *in = W->S[W->cur] + W->prog.pos_offset;
  for (uint32_t i = 0; i < n; i++) {
    memcpy(W->posbuf + (size_t)i * d, in + (size_t)i * sz, (size_t)d * sizeof(dcc_real));
    W->alive[i] = W->status[i] != DCC_ST_DEAD;
  }
  return dcc_kdtree_build(W->tree, W->posbuf, n, W->alive) ? 0 : -1;
}

/* Removes dead strands, keeping the order of the others. */
static void compact(dcc_world *W)
{
  size_t sz = W->prog.strand_size;
  unsigned char *in = W->S[W->cur], *out = W->S[1 - W->cur];
  uint32_t j = 0;
  for (uint32_t i = 0; i < W->n; i++) {
    uint8_t s = W->status[i];
    if (s == DCC_ST_DEAD)
      continue;
    if (i != j) {
      memcpy(in + (size_t)j * sz, in + (size_t)i * sz, sz);
      if (s == DCC_ST_STABLE)
        memcpy(out + (size_t)j * sz, in + (size_t)j * sz, sz);
      W->status[j] = s;
    }
    j++;
  }
  W->n = j;
}

/* Newborns join at the end, in block order = (parent index, creation order). */
static int add_newborns(dcc_world *W)
{
  uint64_t k = 0;
  for (uint32_t b = 0; b < W->nblocks; b++)
    k += W->blocks[b].nborn;
  if (!k)
    return 0;
  if (grow(W, (uint64_t)W->n + k)) {
    snprintf(W->err, sizeof W->err, "out of memory for %llu strands", (unsigned long long)(W->n + k));
    return -1;
  }
  size_t sz = W->prog.strand_size;
  unsigned char *in = W->S[W->cur];
  for (uint32_t b = 0; b < W->nblocks; b++) {
    dcc_block *B = &W->blocks[b];
    if (!B->nborn)
      continue; /* (a block that made none may have no buffer: memcpy from NULL is undefined) */
    memcpy(in + (size_t)W->n * sz, B->born, (size_t)B->nborn * sz);
    memset(W->status + W->n, DCC_ST_ACTIVE, B->nborn);
    W->n += B->nborn;
    B->nborn = 0;
  }
  return 0;
}

/* Peak resident memory in MiB: VmHWM of this program's own address space (Linux;
 * unlike getrusage's ru_maxrss it does not count a parent's memory from before exec). */
static double peak_memory_mib(void)
{
  FILE *f = fopen("/proc/self/status", "r");
  char line[256];
  double kb = -1;
  while (f && fgets(line, sizeof line, f))
    if (strncmp(line, "VmHWM:", 6) == 0)
      kb = atof(line + 6);
  if (f)
    fclose(f);
  struct rusage ru;
  if (kb < 0 && getrusage(RUSAGE_SELF, &ru) == 0)
    kb = (double)ru.ru_maxrss;
  return kb / 1024.0;
}

/* -v: at most two progress lines a second, and a last one with the peak memory. */
static void report(dcc_world *W, int last)
{
  double now = dcc_time_now();
  if (!W->verbose || (!last && now - W->t_report < 0.5))
    return;
  fprintf(stderr, "%s: superstep %u: %u active, %u stable, %u strands (%.3f s, %.3f ms/superstep)",
          W->name, W->steps, W->nactive, W->nstable, W->n, now - W->t_start,
          W->steps ? 1e3 * (now - W->t_start) / W->steps : 0.0);
  if (last)
    fprintf(stderr, ", peak memory %.1f MiB", peak_memory_mib());
  fputc('\n', stderr);
  W->t_report = now;
}

static int superstep(dcc_world *W)
{
  W->phase = "update";
  if (W->prog.pos_dim && build_tree(W)) {
    snprintf(W->err, sizeof W->err, "out of memory building the k-d tree over %u strands", W->n);
    return -1;
  }
  atomic_store(&W->nborn, 0);
  W->nalive0 = W->nactive + W->nstable;
  block_job job = {W, W->prog.step_block, NULL, 0};
  int rc = run_blocks(W, &job, 1);
  if (rc)
    return -1;
  W->cur = 1 - W->cur;
  recount(W);
  if (W->prog.collection && W->nactive + W->nstable < W->n)
    compact(W);
  if (add_newborns(W))
    return -1;
  recount(W);
  W->steps++;
  if (W->prog.global_update) {
    dcc_ctx *X = seq_ctx(W);
    X->in = X->out = W->S[W->cur];
    X->status = W->status;
    X->n = W->n;
    W->phase = "the global update";
    W->prog.global_update(X);
    if (dcc_world_sync(W))
      return -1;
  }
  dcc_world_collect(W);
  return 0;
}

int dcc_world_run(dcc_world *W, uint32_t limit)
{
  W->t_start = W->t_report = dcc_time_now();
  if (!W->prog.bsp) {
    W->phase = "update";
    for (int w = 0; w < W->nworkers; w++)
      W->ctx[w].maxsteps = 0;
    block_job job = {W, NULL, W->prog.run_block, limit};
    int rc = run_blocks(W, &job, 0);
    recount(W);
    uint32_t most = 0; /* this run's steps: the most any strand took */
    for (int w = 0; w < W->nworkers; w++)
      if (W->ctx[w].maxsteps > most)
        most = W->ctx[w].maxsteps;
    W->steps += most;
    if (rc == 0)
      dcc_world_collect(W);
    return rc;
  }
  uint32_t start = W->steps;
  while (W->nactive > 0 && (limit == 0 || W->steps - start < limit)) {
    if (superstep(W))
      return -1;
    report(W, 0);
  }
  report(W, 1);
  return 0;
}
