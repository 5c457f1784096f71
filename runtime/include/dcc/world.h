/* dcc/world.h - strands and supersteps: the execution model of a dcc program
 * (reference-semantics 5.1-5.5, decisions.md 5).
 *
 * A world holds the program's strands in one array (or two, for programs
 * with bulk-synchronous supersteps) of fixed-size states, a status byte per
 * strand, the worker pool and the k-d tree.  Generated code supplies a
 * dcc_program: the state size, where `pos` lives, and block functions that
 * run the strand methods over a range of strands; the runtime does the rest.
 *
 *  - Without supersteps (no communication, no `new`, no global update), each
 *    strand runs to completion on its own (dcc_program.run_block).
 *  - With supersteps, every active strand is updated once per superstep
 *    (dcc_program.step_block) from the "in" states into the "out" states, so a
 *    strand reading its neighbours (sphere() queries, P.field) always sees the
 *    state as of the end of the previous superstep.  Then, sequentially: the
 *    print output of the superstep is written in strand order, in and out are
 *    swapped, dead strands are removed (order kept), strands made by `new`
 *    join at the end ordered by (parent's index, creation order), and the
 *    global update block runs.  So results never depend on the number of
 *    workers.
 *
 * Strand order is creation order: initial strands in iteration order, then
 * each superstep's newborns.  Indices are positions in that order among the
 * strands still alive; they are what sphere() returns (ascending).
 */
#ifndef DCC_WORLD_H
#define DCC_WORLD_H

#include "dcc/runtime.h" /* a no-op when included from there */
#include <stdbool.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* strand status */
enum { DCC_ST_ACTIVE = 0, DCC_ST_STABLE = 1, DCC_ST_STABLE_SYNC = 2, DCC_ST_DEAD = 3 };
/* what an update method returns */
enum { DCC_ACTIVE = 0, DCC_STABILIZE = 1, DCC_DIE = 2 };
/* strand sets of reductions: S.all (alive), S.active, S.stable */
enum { DCC_SET_ALL = 0, DCC_SET_ACTIVE = 1, DCC_SET_STABLE = 2 };
#define DCC_MAX_QUERY_DEPTH 8 /* sphere() loops nested in one another */

/* ---- growable text buffers (print output of a block of strands) ---- */
typedef struct {
  char *buf;
  size_t len, cap;
  int failed; /* out of memory: text was lost */
} dcc_strbuf;
void dcc_sb_puts(dcc_strbuf *b, const char *s);
void dcc_sb_real(dcc_strbuf *b, dcc_real x); /* 9 (float) / 17 (double) significant digits */
void dcc_sb_int(dcc_strbuf *b, dcc_int x);
void dcc_sb_bool(dcc_strbuf *b, int v);      /* true / false */
void dcc_sb_free(dcc_strbuf *b);

typedef struct dcc_world dcc_world;
typedef struct dcc_block dcc_block;

/* What the generated code of a strand method sees of the world.  One per
 * worker (and one for the sequential parts); the runtime sets the fields
 * before calling generated code. */
typedef struct dcc_ctx {
  dcc_world *W;
  void *G;              /* the program's globals */
  const void *in;       /* strand states of the previous superstep (neighbour reads) */
  void *out;            /* where a superstep writes the updated states (== in without supersteps) */
  uint8_t *status;
  uint32_t n;           /* strands in the array */
  uint32_t self;        /* index of the strand being run (UINT32_MAX: none) */
  dcc_strbuf *pr;       /* print output goes here */
  dcc_block *blk;       /* the block of strands being run */
  int worker;
  int failed;           /* a run-time error was recorded in this block: stop it */
  uint32_t maxsteps;    /* without supersteps: the most steps a strand of this worker took */
  dcc_idbuf nbr[DCC_MAX_QUERY_DEPTH]; /* sphere() results, one buffer per loop depth */
  void *seq_heap;       /* the dynamic sequences this context made (runtime/src/dseq.c) */
} dcc_ctx;

typedef struct {
  size_t strand_size;   /* sizeof the generated dcc_strand_t */
  int bsp;              /* bulk-synchronous supersteps with double-buffered state */
  int collection;       /* initially { ... }: outputs hold the stable strands */
  int prints;           /* strand methods print */
  int pos_dim;          /* 1..3: sphere() queries over `pos`; 0: none */
  size_t pos_offset;    /* offset of the strand's dcc_real pos[pos_dim] */
  /* without supersteps: run strands [begin,end) to completion or the step limit */
  void (*run_block)(dcc_ctx *X, uint32_t begin, uint32_t end, uint32_t limit);
  /* with supersteps: one update of every active strand in [begin,end) */
  void (*step_block)(dcc_ctx *X, uint32_t begin, uint32_t end);
  /* the strand's stabilize method (for stabilize in the global block) */
  void (*stabilize)(dcc_ctx *X, void *strand);
  /* the global update block, or NULL */
  void (*global_update)(dcc_ctx *X);
  /* the global start block (2.0), run once right after strand creation, or NULL */
  void (*global_start)(dcc_ctx *X);
  /* where the strand state and the globals hold dynamic-sequence values (const
   * dcc_seq *): offsets in dcc_strand_t and in the globals; the roots of the
   * sequence heap's collection */
  const size_t *seq_state;
  int nseq_state;
  const size_t *seq_globals;
  int nseq_globals;
} dcc_program;

/* A world for prog with globals G (owned by the caller).  Output of print goes
 * to `out` (stdout if NULL).  NULL when out of memory. */
dcc_world *dcc_world_new(const dcc_program *prog, void *G, FILE *out);
/* Starts nworkers workers (<= 0: one per core).  0 or -1 (message in the
 * world's error). */
int dcc_world_start(dcc_world *W, int nworkers);
int dcc_world_nworkers(const dcc_world *W);
void dcc_world_set_verbose(dcc_world *W, int verbose);
void dcc_world_set_name(dcc_world *W, const char *name); /* prefix of progress messages */
void dcc_world_set_output(dcc_world *W, FILE *out);      /* where print goes (stdout if NULL) */
/* Population cap: `new` beyond max strands (alive + born this superstep) is an
 * error.  0 selects the default, derived from the physical memory. */
void dcc_world_set_max_strands(dcc_world *W, uint64_t max);
uint64_t dcc_world_max_strands(const dcc_world *W);
/* The context for sequential generated code (global init, global update). */
dcc_ctx *dcc_world_ctx(dcc_world *W);
dcc_pool *dcc_world_pool(dcc_world *W);
/* Makes n initial strands (status active, state zeroed: the caller
 * initializes them, e.g. with dcc_pool_for over dcc_world_states).  -1 when
 * n exceeds the cap or memory. */
int dcc_world_alloc(dcc_world *W, uint64_t n);
/* Runs init_block over blocks of the strands [0, n) on the workers (creation
 * of the initial strands); 0, or -1 when one failed. */
int dcc_world_init_strands(dcc_world *W, void (*init_block)(dcc_ctx *X, uint32_t begin, uint32_t end));
/* Runs until no strand is active or after `limit` more supersteps (0: no
 * limit); without supersteps, every active strand takes up to `limit` more
 * steps.  May be called again to go on.  Returns 0, or -1 when a strand
 * failed (dcc_world_error says why). */
int dcc_world_run(dcc_world *W, uint32_t limit);
/* Forgets the strands, the step count and the error, keeping the workers and
 * the memory, so that the world can be initialized and run again from the
 * start (the library's create_strands). */
void dcc_world_reset(dcc_world *W);
/* Flushes what sequential code printed through dcc_world_ctx and reports a
 * failure it recorded: 0 or -1. */
int dcc_world_sync(dcc_world *W);

uint32_t dcc_world_nstrands(const dcc_world *W);    /* in the array: alive, and dead not yet removed */
void *dcc_world_states(dcc_world *W);                /* the current states */
const uint8_t *dcc_world_status(const dcc_world *W);
uint32_t dcc_world_num_active(const dcc_world *W);
uint32_t dcc_world_num_stable(const dcc_world *W);
uint32_t dcc_world_steps(const dcc_world *W);       /* supersteps taken (without supersteps: the sum over
                                                        runs of the most steps a strand took in each) */
const char *dcc_world_error(const dcc_world *W);    /* "" when none */
void dcc_world_free(dcc_world *W);

/* ---- called by generated code ---- */
/* Records a run-time error of the strand being run (the first one of the
 * block wins, and the first block in strand order is reported). */
void dcc_fail(dcc_ctx *X, const char *fmt, ...)
#ifdef __GNUC__
    __attribute__((format(printf, 2, 3)))
#endif
    ;
/* 0 <= i < n, else records "index i out of range" at site and returns false. */
bool dcc_index_fail(dcc_ctx *X, const char *site, int64_t i, uint64_t n);
static inline bool dcc_index_ok(dcc_ctx *X, const char *site, int64_t i, uint64_t n)
{
  return (uint64_t)i < n ? true : dcc_index_fail(X, site, i, n);
}
/* Room for a strand made by `new` (to be initialized by the caller), or NULL
 * after recording an error when the population cap is reached. */
void *dcc_spawn(dcc_ctx *X);
/* The ids of the strands within radius r of centre (other than the caller),
 * ascending, into X->nbr[depth]. */
void dcc_sphere(dcc_ctx *X, const dcc_real *centre, dcc_real r, int depth);
/* stabilize; / die; in the global update block: every active strand. */
void dcc_stabilize_all(dcc_ctx *X);
void dcc_die_all(dcc_ctx *X);
uint32_t dcc_num_active(const dcc_ctx *X);
uint32_t dcc_num_stable(const dcc_ctx *X);
uint32_t dcc_num_strands(const dcc_ctx *X);   /* alive: active + stable */
/* Ends a print statement (streams the text when the world prints directly). */
void dcc_print_end(dcc_ctx *X);

static inline bool dcc_in_set(uint8_t status, int set)
{
  switch (set) {
  case DCC_SET_ACTIVE: return status == DCC_ST_ACTIVE;
  case DCC_SET_STABLE: return status == DCC_ST_STABLE || status == DCC_ST_STABLE_SYNC;
  default: return status != DCC_ST_DEAD;
  }
}

/* ---- dynamic sequences as values (runtime/src/dseq.c) ----
 * Sequence values made by the program (`s @ e`, `e @ s`, `s @ t`, `{a, b}` used
 * as T[], comprehensions `{e | x in s}`) are immutable dcc_seq objects, so a
 * state copy (the double-buffered in/out states, a stabilized strand copied
 * back, newborns appended) may share them.  Each context allocates into its own
 * list (no locks); the world collects: after strand creation and after every
 * superstep, the sequences reachable from the current states (every strand in
 * the array) and from the globals are kept, the others freed; the rest at
 * dcc_world_free.  So memory is the live sequences plus one superstep's
 * temporaries.  A NULL pointer (a state never assigned) is the empty sequence.
 * On running out of memory an allocator records a run-time error and returns
 * the empty sequence. */
extern const dcc_seq dcc_seq_empty;
static inline dcc_int dcc_seq_length(const dcc_seq *s) { return s ? (dcc_int)s->n : 0; }
/* print: {e0,e1,...} with elements of kind 0 (real), 1 (int) or 2 (bool) of ndim axes of
 * sizes dims, axis a printed as nest[a]: '[' (a tensor, [a,b]) or '{' (a fixed sequence). */
void dcc_sb_seq(dcc_strbuf *b, const dcc_seq *s, int kind, int ndim, const int *dims, const char *nest);
/* n elements of ncomp values of the kind (DCC_SEQ_REAL: dcc_real, DCC_SEQ_INT: dcc_int) */
const dcc_seq *dcc_seq_make(dcc_ctx *X, uint32_t n, int ncomp, int kind, const void *data);
const dcc_seq *dcc_seq_append(dcc_ctx *X, const dcc_seq *s, const void *elem, int ncomp, int kind);
const dcc_seq *dcc_seq_prepend(dcc_ctx *X, const void *elem, const dcc_seq *s, int ncomp, int kind);
const dcc_seq *dcc_seq_concat(dcc_ctx *X, const dcc_seq *a, const dcc_seq *b, int ncomp, int kind);
/* A comprehension's accumulator with elem appended in place (amortized O(1)): acc is
 * the empty sequence or what the previous push returned, and nothing else holds it. */
const dcc_seq *dcc_seq_push(dcc_ctx *X, const dcc_seq *acc, const void *elem, int ncomp, int kind);
/* Frees every heap sequence not reachable from the world's states and globals
 * (called by the world itself after creation and each superstep; sequential). */
void dcc_world_collect(dcc_world *W);
/* Heap sequences alive (made and not freed) in the world: for tests. */
uint64_t dcc_world_seq_count(const dcc_world *W);
/* (the collector's parts, for world.c) */
void dcc_seq_mark(const dcc_seq *s);
uint64_t dcc_seq_sweep(void **heap);
uint64_t dcc_seq_heap_count(void *heap);
void dcc_seq_heap_free(void **heap);
/* A dynamic-sequence output (reference-semantics 5.7): <prefix>-len<suffix>.nrrd, of
 * int_type (DCC_NRRD_INT32/INT64), axes 2 (offset, length of each strand's sequence,
 * in elements) x the strand axes (naxes sizes and kinds: the grid, or one list axis),
 * and <prefix>-data<suffix>.nrrd, of `type`, axes ncomp (kind comp_kind; no axis when
 * comp_kind is NULL) x the total number of elements, the sequences one after the other.
 * When every sequence is empty the data file is not written and *data_skipped is set.
 * 0, or -1 with one line in err (and no file left behind). */
int dcc_seq_write_output(const char *prefix, const char *suffix, const dcc_seq *const *seqs,
                         uint32_t nseq, int naxes, const int *sizes, const char *const *kinds,
                         int ncomp, const char *comp_kind, int type, int int_type, int *data_skipped,
                         char *err, size_t errlen);
/* Removes the two files written by dcc_seq_write_output (regular files only). */
int dcc_seq_remove_output(const char *prefix, const char *suffix);

/* Element c of element i of a dynamic sequence (bounds checked). */
static inline dcc_real dcc_seq_real(const dcc_seq *s, dcc_int i, int c, dcc_ctx *X, const char *site)
{
  return dcc_index_ok(X, site, (int64_t)i, s ? s->n : 0) ? ((const dcc_real *)s->data)[(size_t)i * (size_t)s->ncomp + (size_t)c]
                                                 : 0;
}
static inline dcc_int dcc_seq_int(const dcc_seq *s, dcc_int i, int c, dcc_ctx *X, const char *site)
{
  return dcc_index_ok(X, site, (int64_t)i, s ? s->n : 0) ? ((const dcc_int *)s->data)[(size_t)i * (size_t)s->ncomp + (size_t)c]
                                                 : 0;
}

#ifdef __cplusplus
}
#endif

#endif /* DCC_WORLD_H */
