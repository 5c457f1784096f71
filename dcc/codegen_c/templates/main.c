/* ---- main of a dcc executable (dcc/codegen_c/templates/main.c), after program.c ----
 * Sets the inputs from the command line, runs the world and writes every
 * output as one NRRD file: the whole grid for `initially [...]`, the stable
 * strands in strand order for `initially {...}`. */

#define DCC_SNAPSHOT @@SNAPSHOT@@

@@OUTPUT_FUNCS@@
/* Writes every output (suffix NULL: to its path) or a snapshot of every output
 * (suffix "-NNNN": to its snapshot prefix, default the output's name, + suffix):
 * the strands of a grid, the stable strands of a collection (a snapshot: the alive
 * ones).  Counts the outputs written in *nwritten; 0 or -1 (message printed). */
static int dcc_write_outputs(dcc_world *W, const char *prog, const int64_t *ext,
                             const dcc_output_arg *outputs, int noutputs, const char *suffix, int *nwritten)
{
    uint32_t nall = dcc_world_nstrands(W), nout = 0;
    const uint8_t *status = dcc_world_status(W);
    uint32_t *sel = malloc(sizeof(uint32_t) * (nall ? nall : 1));
    if (!sel) { fprintf(stderr, "%s: out of memory writing outputs\n", prog); return -1; }
    for (uint32_t k = 0; k < nall; k++)
        if (!@@COLLECTION@@ || (suffix ? status[k] != DCC_ST_DEAD
                                       : status[k] == DCC_ST_STABLE || status[k] == DCC_ST_STABLE_SYNC))
            sel[nout++] = k;
    const dcc_strand_t *S = dcc_world_states(W);
    int rc = 0;
    for (int i = 0; i < noutputs && rc == 0; i++) {
        const char *path = !suffix ? outputs[i].path : outputs[i].snap ? outputs[i].snap : outputs[i].name;
        int r = -1;
        switch (i) {
@@WRITE_CALLS@@
        default: break;
        }
        if (r != 0) rc = -1;
        else (*nwritten)++;
    }
    (void)S; (void)ext;
    free(sel);
    return rc;
}

#if DCC_SNAPSHOT
/* -s N: snapshot 0000 after creation, then the state after every N steps. */
static int dcc_run_with_snapshots(dcc_world *W, const char *prog, const int64_t *ext,
                                  const dcc_output_arg *outputs, int noutputs, uint32_t every, uint32_t limit)
{
    char suffix[16];
    int nw = 0;
    snprintf(suffix, sizeof suffix, "-%04u", dcc_world_steps(W));
    if (dcc_write_outputs(W, prog, ext, outputs, noutputs, suffix, &nw) != 0) return 1;
    uint32_t start = dcc_world_steps(W);
    while (dcc_world_num_active(W) > 0 && (limit == 0 || dcc_world_steps(W) - start < limit)) {
        uint32_t taken = dcc_world_steps(W) - start, k = every - dcc_world_steps(W) % every;
        if (limit && limit - taken < k) k = limit - taken;
        uint32_t before = dcc_world_steps(W);
        if (dcc_world_run(W, k) != 0) return -1;
        uint32_t now = dcc_world_steps(W);
        if (now == before) break;
        if (now % every == 0) {
            snprintf(suffix, sizeof suffix, "-%04u", now);
            if (dcc_write_outputs(W, prog, ext, outputs, noutputs, suffix, &nw) != 0) return 1;
        }
    }
    return 0;
}
#endif

int main(int argc, char **argv)
{
    static dcc_world_data Ds;
    dcc_globals_t *G = &Ds.G;
    int64_t *const dcc_lo = Ds.lo, *const dcc_extent = Ds.extent;
    const char *prog = argv[0];
    char err[1024];
    (void)err;
    int rc = 0;
    FILE *print_out = stdout;
    dcc_world *W = dcc_world_new(&dcc_prog, &Ds, NULL);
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
        {NULL, NULL, NULL}
    };
    dcc_run_opts opts;
    memset(&opts, 0, sizeof opts);
    int pr = dcc_parse_args_snap(argc, argv, prog, "compiled by dcc from " @@SOURCE@@,
                                 inputs, @@NINPUTS_REAL@@, outputs, @@NOUTPUTS@@, &opts, DCC_SNAPSHOT);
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
#if DCC_SNAPSHOT
    if (opts.snapshot > 0) {
        int sr = dcc_run_with_snapshots(W, prog, dcc_extent, outputs, @@NOUTPUTS@@, opts.snapshot, opts.limit);
        if (sr < 0) goto failed;
        if (sr > 0) { rc = 1; goto done; }
    } else
#endif
    if (dcc_world_run(W, opts.limit) != 0) goto failed;
    if (opts.verbose && !DCC_BSP)
        fprintf(stderr, "%s: done after %u steps\n", prog, dcc_world_steps(W));

    uint32_t nout = dcc_world_num_stable(W);
    if (@@COLLECTION@@) {
        uint32_t nact = dcc_world_num_active(W);
        if (nact > 0)
            fprintf(stderr, "%s: stopped at the step limit with %u active strand%s, which the outputs "
                            "leave out (they hold the %u stable strand%s)\n",
                    prog, nact, nact == 1 ? "" : "s", nout, nout == 1 ? "" : "s");
        if (nout == 0)
            fprintf(stderr, "%s: no stable strands at the end: the outputs are empty\n", prog);
    }
    int nwritten = 0;
    if (dcc_write_outputs(W, prog, dcc_extent, outputs, @@NOUTPUTS@@, NULL, &nwritten) != 0) {
        rc = 1;
        goto unwrite;
    }
    if (opts.timing) printf("usr=%f\n", dcc_time_now() - t0);
    goto done;
unwrite:
    /* an output could not be written: remove the ones that were, so no partial
     * set of results is left behind */
@@UNWRITE@@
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
