/* ---- fixed part of every dcc program (dcc/codegen_c/templates/program.c) ----
 * The runtime's world (dcc/world.h) holds the strands and runs the
 * supersteps; this part gives it the block functions that run the strand
 * methods (so they inline) and creates the initial strands in iterator order
 * (the last iterator fastest).  An executable adds templates/main.c, a
 * library the C API of dcc/codegen_c/library.py.  Nothing here is global
 * state: what a world needs is in its dcc_world_data. */

#ifdef DCC_DOUBLE
#define DCC_NRRD_REAL DCC_NRRD_DOUBLE
#else
#define DCC_NRRD_REAL DCC_NRRD_FLOAT
#endif
#ifdef DCC_LONG_INT
#define DCC_NRRD_INT32_OR_64 DCC_NRRD_INT64
#else
#define DCC_NRRD_INT32_OR_64 DCC_NRRD_INT32
#endif

#define DCC_NITERS @@NITERS@@
#define DCC_BSP @@BSP@@
/* The world's globals (first, so the runtime's `G` points at them) and the
 * strand grid: index bounds lo .. lo+extent-1 of each iterator. */
typedef struct {
    dcc_globals_t G;
    int64_t lo[DCC_NITERS + 1], extent[DCC_NITERS + 1];
} dcc_world_data;

static void dcc_init_block(dcc_ctx *X, uint32_t begin, uint32_t end)
{
    const dcc_world_data *D = X->G;
    const dcc_globals_t *G = &D->G;
    dcc_strand_t *S = X->out;
    for (uint32_t i = begin; i < end && !X->failed; i++) {
        int64_t idx[DCC_NITERS + 1];
        uint64_t r = i;
        for (int a = DCC_NITERS - 1; a >= 0; a--) {
            idx[a] = D->lo[a] + (int64_t)(r % (uint64_t)D->extent[a]);
            r /= (uint64_t)D->extent[a];
        }
        (void)idx;
        X->self = i;
        dcc_strand_t *s = &S[i];
        @@INIT_CALL@@
    }
}

#if DCC_BSP
/* One superstep of the active strands in [begin, end): each reads its state
 * from `in` (what neighbours see too) and writes it to `out`; a strand that
 * stabilized last superstep gets its final state copied to the other buffer. */
static void dcc_step_block(dcc_ctx *X, uint32_t begin, uint32_t end)
{
    const dcc_globals_t *G = X->G;
    const dcc_strand_t *in = X->in;
    dcc_strand_t *out = X->out;
    uint8_t *status = X->status;
    for (uint32_t i = begin; i < end && !X->failed; i++) {
        if (status[i] == DCC_ST_ACTIVE) {
            dcc_strand_t st = in[i];
            X->self = i;
            int r = dcc_strand_update(G, &st, X);
            out[i] = st;
            if (r == DCC_STABILIZE) status[i] = DCC_ST_STABLE_SYNC;
            else if (r == DCC_DIE) status[i] = DCC_ST_DEAD;
        } else if (status[i] == DCC_ST_STABLE_SYNC) {
            out[i] = in[i];
            status[i] = DCC_ST_STABLE;
        }
    }
}
#define DCC_STEP_BLOCK dcc_step_block
#define DCC_RUN_BLOCK NULL
#else
/* Strands that read no other strand's state and no changing global run each
 * to completion (or the step limit), independently. */
DCC_FN void dcc_run_block(dcc_ctx *X, uint32_t begin, uint32_t end, uint32_t limit)
{
    const dcc_globals_t *G = X->G;
    dcc_strand_t *S = X->out;
    uint8_t *status = X->status;
    for (uint32_t i = begin; i < end && !X->failed; i++) {
        if (status[i] != DCC_ST_ACTIVE) continue;
        uint32_t n = 0;
        /* a private copy of the state: nothing else can alias it, so the compiler
         * keeps it in registers across the strand's whole run */
        dcc_strand_t st = S[i];
        X->self = i;
        while (limit == 0 || n < limit) {
            int r = dcc_strand_update(G, &st, X);
            n++;
            if (r == DCC_STABILIZE) { status[i] = DCC_ST_STABLE; break; }
            if (r == DCC_DIE) { status[i] = DCC_ST_DEAD; break; }
            if (X->failed) break;
        }
        S[i] = st;
        if (n > X->maxsteps) X->maxsteps = n;
    }
}
#define DCC_STEP_BLOCK NULL
#define DCC_RUN_BLOCK @@RUN_BLOCK@@
#endif

static void dcc_stabilize_cb(dcc_ctx *X, void *s)
{
    dcc_strand_stabilize(X->G, s, X);
}

@@GLOBAL_CB@@

/* where the state and the globals hold dynamic-sequence values (the roots of the
 * runtime's sequence collection) */
@@SEQ_ROOTS@@

static const dcc_program dcc_prog = {
    .strand_size = sizeof(dcc_strand_t),
    .bsp = DCC_BSP,
    .collection = @@COLLECTION@@,
    .prints = @@PRINTS@@,
    .pos_dim = @@POS_DIM@@,
    .pos_offset = @@POS_OFFSET@@,
    .run_block = DCC_RUN_BLOCK,
    .step_block = DCC_STEP_BLOCK,
    .stabilize = dcc_stabilize_cb,
    .global_update = @@GLOBAL_UPDATE@@,
    .global_start = @@GLOBAL_START@@,
    .seq_state = @@SEQ_STATE@@,
    .nseq_state = @@NSEQ_STATE@@,
    .seq_globals = @@SEQ_GLOBALS@@,
    .nseq_globals = @@NSEQ_GLOBALS@@,
};

