/* ---- fixed part of every dcc executable (dcc/codegen_c/templates/main.c) ----
 * The runtime's world (dcc/world.h) holds the strands and runs the
 * supersteps; this part gives it the block functions that run the strand
 * methods (so they inline), creates the initial strands in iterator order
 * (the last iterator fastest), and writes every output as one NRRD file:
 * the whole grid for `initially [...]`, the stable strands in strand order
 * for `initially {...}`. */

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
static int64_t dcc_lo[DCC_NITERS + 1], dcc_extent[DCC_NITERS + 1];

static void dcc_init_block(dcc_ctx *X, uint32_t begin, uint32_t end)
{
    const dcc_globals_t *G = X->G;
    dcc_strand_t *S = X->out;
    for (uint32_t i = begin; i < end && !X->failed; i++) {
        int64_t idx[DCC_NITERS + 1];
        uint64_t r = i;
        for (int a = DCC_NITERS - 1; a >= 0; a--) {
            idx[a] = dcc_lo[a] + (int64_t)(r % (uint64_t)dcc_extent[a]);
            r /= (uint64_t)dcc_extent[a];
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
static void dcc_run_block(dcc_ctx *X, uint32_t begin, uint32_t end, uint32_t limit)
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
#define DCC_RUN_BLOCK dcc_run_block
#endif

static void dcc_stabilize_cb(dcc_ctx *X, void *s)
{
    dcc_strand_stabilize(X->G, s, X);
}

@@GLOBAL_CB@@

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
};

int main(int argc, char **argv)
{
    static dcc_globals_t Gs;
    dcc_globals_t *G = &Gs;
    const char *prog = argv[0];
    char err[1024];
    int rc = 0;
    FILE *print_out = stdout;
    dcc_world *W = dcc_world_new(&dcc_prog, G, NULL);
    if (!W) { fprintf(stderr, "%s: out of memory\n", prog); return 1; }
    dcc_world_set_name(W, prog);
    dcc_ctx *X0 = dcc_world_ctx(W);
    dcc_input_defaults(G, X0);
@@IMAGE_DEFAULTS@@
@@BOOL_PRE@@
    dcc_arg inputs[@@NINPUTS@@] = {
@@INPUT_TABLE@@
    };
    dcc_output_arg outputs[@@NOUTPUTS@@ + 1] = {
@@OUTPUT_TABLE@@
        {NULL, NULL}
    };
    dcc_run_opts opts;
    memset(&opts, 0, sizeof opts);
    int pr = dcc_parse_args(argc, argv, prog, "compiled by dcc from " @@SOURCE@@,
                            inputs, @@NINPUTS_REAL@@, outputs, @@NOUTPUTS@@, &opts);
    if (pr == 1) { dcc_world_free(W); return 0; }
    if (pr != 0) { dcc_world_free(W); return 1; }
@@BOOL_POST@@
    if (opts.print_file) {
        print_out = fopen(opts.print_file, "w");
        if (!print_out) {
            fprintf(stderr, "%s: cannot open print file '%s'\n", prog, opts.print_file);
            dcc_world_free(W);
            return 1;
        }
    }
    dcc_world_set_output(W, print_out);
    dcc_world_set_verbose(W, opts.verbose);
    dcc_world_set_max_strands(W, opts.max_strands);
@@IMAGE_LOADS@@
@@SEQ_LOADS@@
    double t0 = dcc_time_now();
    if (dcc_world_start(W, opts.nworkers) != 0) {
        fprintf(stderr, "%s: %s\n", prog, dcc_world_error(W));
        rc = 1;
        goto done;
    }
    X0 = dcc_world_ctx(W);
    dcc_global_init(G, X0);
    if (dcc_world_sync(W) != 0) goto failed;

    dcc_int bounds[2 * DCC_NITERS + 2];
    dcc_grid(G, X0, bounds);
    if (dcc_world_sync(W) != 0) goto failed;
    uint64_t nstrands = 1;
    for (int a = 0; a < DCC_NITERS; a++) {
        int64_t lo = bounds[2 * a], hi = bounds[2 * a + 1];
        dcc_extent[a] = hi >= lo ? hi - lo + 1 : 0;
        dcc_lo[a] = lo;
        nstrands *= (uint64_t)dcc_extent[a];
    }
    if (dcc_world_alloc(W, nstrands) != 0) goto failed;
    if (opts.verbose)
        fprintf(stderr, "%s: %llu strands of %zu bytes, %d workers\n", prog, (unsigned long long)nstrands,
                sizeof(dcc_strand_t), dcc_world_nworkers(W));
    if (dcc_world_init_strands(W, dcc_init_block) != 0) goto failed;
    if (dcc_world_run(W, opts.limit) != 0) goto failed;
    if (opts.verbose && !DCC_BSP)
        fprintf(stderr, "%s: done after %u steps\n", prog, dcc_world_steps(W));

    /* the strands to write, in order */
    uint32_t nall = dcc_world_nstrands(W), nout = 0;
    const uint8_t *status = dcc_world_status(W);
    uint32_t *sel = malloc(sizeof(uint32_t) * (nall ? nall : 1));
    if (!sel) { fprintf(stderr, "%s: out of memory writing outputs\n", prog); rc = 1; goto done; }
    for (uint32_t k = 0; k < nall; k++)
        if (!@@COLLECTION@@ || status[k] == DCC_ST_STABLE || status[k] == DCC_ST_STABLE_SYNC)
            sel[nout++] = k;
    if (@@COLLECTION@@) {
        uint32_t nact = dcc_world_num_active(W);
        if (nact > 0)
            fprintf(stderr, "%s: stopped at the step limit with %u active strand%s, which the outputs "
                            "leave out (they hold the %u stable strand%s)\n",
                    prog, nact, nact == 1 ? "" : "s", nout, nout == 1 ? "" : "s");
        if (nout == 0)
            fprintf(stderr, "%s: no stable strands at the end: the outputs are empty\n", prog);
    }
    const dcc_strand_t *S = dcc_world_states(W);
    int nwritten = 0;
@@WRITE_OUTPUTS@@
    free(sel);
    if (opts.timing) printf("usr=%f\n", dcc_time_now() - t0);
    goto done;
unwrite:
    /* an output could not be written: remove the ones that were, so no partial
     * set of results is left behind */
    free(sel);
    for (int k = 0; k < nwritten; k++) dcc_remove_output(outputs[k].path);
    goto done;
failed:
    fprintf(stderr, "%s: %s\n", prog, dcc_world_error(W));
    rc = 1;
done:
    dcc_world_free(W);
@@IMAGE_FREES@@
    if (print_out != stdout) fclose(print_out);
    return rc;
}
