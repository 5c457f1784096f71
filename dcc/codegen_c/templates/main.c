/* ---- fixed part of every dcc executable (dcc/codegen_c/templates/main.c) ----
 * Strands of an `initially [...]` grid are created in iterator order (the last
 * iterator fastest), each is updated until it stabilizes or dies or the step
 * limit is reached (no strand reads another's state or a global that changes,
 * so strands run independently on the worker pool, in blocks handed out
 * dynamically), and every output is written as one NRRD file. */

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

enum { DCC_ST_ACTIVE = 0, DCC_ST_STABLE = 1, DCC_ST_DEAD = 2 };

typedef struct {
    const dcc_globals_t *G;
    dcc_strand_t *S;
    uint8_t *status;
    uint32_t *steps;
    int64_t lo[@@NITERS@@ + 1];
    int64_t extent[@@NITERS@@ + 1];
    uint32_t limit;
} dcc_run_ctx;

static void dcc_init_block(void *vctx, uint32_t begin, uint32_t end, int worker)
{
    dcc_run_ctx *ctx = vctx;
    const dcc_globals_t *G = ctx->G;
    (void)worker;
    for (uint32_t i = begin; i < end; i++) {
        int64_t idx[@@NITERS@@ + 1];
        uint64_t r = i;
        for (int a = @@NITERS@@ - 1; a >= 0; a--) {
            idx[a] = ctx->lo[a] + (int64_t)(r % (uint64_t)ctx->extent[a]);
            r /= (uint64_t)ctx->extent[a];
        }
        (void)idx;
        dcc_strand_t *s = &ctx->S[i];
        @@INIT_CALL@@
        ctx->status[i] = DCC_ST_ACTIVE;
    }
}

static void dcc_update_block(void *vctx, uint32_t begin, uint32_t end, int worker)
{
    dcc_run_ctx *ctx = vctx;
    (void)worker;
    for (uint32_t i = begin; i < end; i++) {
        if (ctx->status[i] != DCC_ST_ACTIVE) continue;
        uint32_t n = ctx->steps[i];
        /* a private copy of the state: nothing else can alias it, so the compiler
         * keeps it in registers across the strand's whole run */
        dcc_strand_t st = ctx->S[i];
        while (ctx->limit == 0 || n < ctx->limit) {
            int r = dcc_strand_update(ctx->G, &st);
            n++;
            if (r == DCC_STABILIZE) { ctx->status[i] = DCC_ST_STABLE; break; }
            if (r == DCC_DIE) { ctx->status[i] = DCC_ST_DEAD; break; }
        }
        ctx->S[i] = st;
        ctx->steps[i] = n;
    }
}

int main(int argc, char **argv)
{
    static dcc_globals_t Gs;
    dcc_globals_t *G = &Gs;
    const char *prog = argv[0];
    char err[1024];
    int rc = 0;
    dcc_out = stdout;
    dcc_input_defaults(G);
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
    if (pr == 1) return 0;
    if (pr != 0) return 1;
@@BOOL_POST@@
    if (opts.print_file) {
        dcc_out = fopen(opts.print_file, "w");
        if (!dcc_out) { fprintf(stderr, "%s: cannot open print file '%s'\n", prog, opts.print_file); return 1; }
    }
@@IMAGE_LOADS@@
    double t0 = dcc_time_now();
    dcc_global_init(G);

    dcc_run_ctx ctx;
    memset(&ctx, 0, sizeof ctx);
    dcc_int bounds[2 * @@NITERS@@ + 2];
    dcc_grid(G, bounds);
    size_t nstrands = 1;
    int64_t extent[@@NITERS@@ + 1];
    for (int a = 0; a < @@NITERS@@; a++) {
        int64_t lo = bounds[2 * a], hi = bounds[2 * a + 1];
        extent[a] = hi >= lo ? hi - lo + 1 : 0;
        ctx.lo[a] = lo;
        ctx.extent[a] = extent[a];
        nstrands *= (size_t)extent[a];
    }
    if (nstrands > UINT32_MAX) { fprintf(stderr, "%s: too many strands (%zu)\n", prog, nstrands); return 1; }
    ctx.G = G;
    ctx.S = calloc(nstrands ? nstrands : 1, sizeof(dcc_strand_t));
    ctx.status = calloc(nstrands ? nstrands : 1, 1);
    ctx.steps = calloc(nstrands ? nstrands : 1, sizeof(uint32_t));
    ctx.limit = opts.limit;
    if (!ctx.S || !ctx.status || !ctx.steps) { fprintf(stderr, "%s: out of memory for %zu strands\n", prog, nstrands); return 1; }
    /* Strands that print run one after another, each to completion, so the text
     * appears in strand order whatever -n says (deterministic, as the reference's
     * sequential target prints). */
    dcc_pool *pool = dcc_pool_new(@@PRINTS@@ ? 1 : opts.nworkers);
    if (!pool) { fprintf(stderr, "%s: cannot start worker threads\n", prog); return 1; }
    if (opts.verbose) fprintf(stderr, "%s: %zu strands, %d workers\n", prog, nstrands, dcc_pool_nworkers(pool));
    dcc_pool_for(pool, (uint32_t)nstrands, 0, dcc_init_block, &ctx);
    dcc_pool_for(pool, (uint32_t)nstrands, 0, dcc_update_block, &ctx);
    dcc_pool_free(pool);
    dcc_strand_t *S = ctx.S;
    if (opts.verbose) {
        uint32_t maxs = 0;
        for (size_t k = 0; k < nstrands; k++) if (ctx.steps[k] > maxs) maxs = ctx.steps[k];
        fprintf(stderr, "%s: done after %u steps\n", prog, maxs);
    }
    int nwritten = 0;
@@WRITE_OUTPUTS@@
    if (opts.timing) printf("usr=%f\n", dcc_time_now() - t0);
    goto done;
unwrite:
    /* an output could not be written: remove the ones that were, so no partial
     * set of results is left behind */
    for (int k = 0; k < nwritten; k++) remove(outputs[k].path);
done:
    free(ctx.S); free(ctx.status); free(ctx.steps);
@@IMAGE_FREES@@
    if (dcc_out && dcc_out != stdout) fclose(dcc_out);
    return rc;
}
