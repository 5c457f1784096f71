/* ---- library API (dcc/codegen_c/templates/library.c), after program.c and @@NS@@.h ----
 * The same steps as an executable's main (templates/main.c), one call each,
 * on a world that owns everything it uses: its globals and grid
 * (dcc_world_data), the runtime's world, its inputs' images and sequences. */

#include <stdarg.h>

#define DCC_NINPUTS @@NINPUTS@@
#define DCC_COLLECTION @@COLLECTION@@

/* a strand state variable, as outputs and state copies see it */
typedef struct {
    const char *name;
    int ncomp;              /* values per strand */
    const char *kind;       /* kind of the component axis; NULL: a scalar (no component axis) */
    int type;               /* DCC_NRRD_* of the values */
    size_t esize;           /* bytes per value */
    /* copies strands S[sel[k]] (S[k] when sel is NULL), k < n, into buf */
    void (*copy)(const dcc_strand_t *S, const uint32_t *sel, size_t n, void *buf);
} dcc_lib_var;

struct @@NS@@_world {
    dcc_world_data D;       /* first: the runtime's G points here */
    dcc_world *W;
    uint32_t nworkers;
    int started, created, failed, verbose;
    FILE *print;            /* print's file when set by name (else stdout) */
    FILE *capture;          /* captured print text */
    char *print_text;
    size_t print_cap;
    uint8_t is_set[DCC_NINPUTS + 1];
    uint8_t loaded[DCC_NINPUTS + 1];   /* images and sequences: data present */
    char *strs[DCC_NINPUTS + 1];       /* string inputs: the world's copies */
    char err[1024];
};

#ifdef __GNUC__
__attribute__((format(printf, 2, 3)))
#endif
static bool dcc_lib_fail(@@NS@@_world_t *w, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(w->err, sizeof w->err, fmt, ap);
    va_end(ap);
    return true;
}

static bool dcc_lib_world_fail(@@NS@@_world_t *w)
{
    return dcc_lib_fail(w, "%s", dcc_world_error(w->W));
}

@@STATE_COPIES@@

static const dcc_lib_var dcc_lib_vars[@@NSTATE@@ + 1] = {
@@STATE_TABLE@@
    {NULL, 0, NULL, 0, 0, NULL}
};

/* a dynamic-sequence output: where the strand holds it, and its elements */
typedef struct {
    const char *name;
    size_t offset;          /* of the const dcc_seq * in dcc_strand_t */
    int ncomp;              /* values per element */
    const char *kind;       /* kind of the data's component axis; NULL: scalar elements */
    int type;               /* DCC_NRRD_* of the values */
} dcc_lib_seqvar;

#define DCC_NSEQVARS @@NSEQVARS@@
#if DCC_NSEQVARS > 0
static const dcc_lib_seqvar dcc_lib_seqvars[DCC_NSEQVARS + 1] = {
@@SEQ_TABLE@@
    {NULL, 0, 0, NULL, 0}
};
#endif

@@INPUT_FUNCS@@

/* Loads images and sequences left at their default file; names the inputs still unset. */
static bool dcc_lib_check_inputs(@@NS@@_world_t *w)
{
    dcc_globals_t *G = &w->D.G;
    char err[1024];
    (void)G, (void)err;
@@LOAD_DEFAULTS@@
    static const char *const names[DCC_NINPUTS + 1] = {@@INPUT_NAMES@@};
    char missing[512] = "";
    int nmissing = 0;
    for (int k = 0; k < DCC_NINPUTS; k++) {
        if (w->is_set[k])
            continue;
        size_t len = strlen(missing);
        snprintf(missing + len, sizeof missing - len, "%s'%s'", nmissing ? ", " : "", names[k]);
        nmissing++;
    }
    if (nmissing)
        return dcc_lib_fail(w, "%s %s not set (no default)", nmissing == 1 ? "input" : "inputs", missing);
    return false;
}

@@NS@@_world_t *@@NS@@_new_world(void)
{
    @@NS@@_world_t *w = calloc(1, sizeof *w);
    if (!w)
        return NULL;
    w->W = dcc_world_new(&dcc_prog, &w->D, NULL);
    if (!w->W) {
        free(w);
        return NULL;
    }
    dcc_world_set_name(w->W, @@SOURCE@@);
    dcc_globals_t *G = &w->D.G;
    dcc_input_defaults(G, dcc_world_ctx(w->W));
@@DEFAULTS_SET@@
    return w;
}

bool @@NS@@_init_world(@@NS@@_world_t *w)
{
    w->err[0] = 0;
    if (w->started)
        return dcc_lib_fail(w, "the world is already initialized");
    if (dcc_world_start(w->W, (int)w->nworkers) != 0)
        return dcc_lib_world_fail(w);
    w->started = 1;
    return false;
}

static void dcc_lib_flush_print(@@NS@@_world_t *w)
{
    fflush(w->capture ? w->capture : w->print ? w->print : stdout);
}

bool @@NS@@_create_strands(@@NS@@_world_t *w)
{
    w->err[0] = 0;
    if (!w->started && @@NS@@_init_world(w))
        return true;
    if (dcc_lib_check_inputs(w))
        return true;
    dcc_globals_t *G = &w->D.G;
    dcc_world *W = w->W;
    /* start over: no strands, no steps, the globals as before their initialization */
    dcc_world_reset(W);
@@RESET_GLOBALS@@
    w->created = 0, w->failed = 0;
    dcc_world_set_verbose(W, w->verbose);
    dcc_ctx *X0 = dcc_world_ctx(W);
    dcc_global_init(G, X0);
    if (dcc_world_sync(W) != 0)
        return dcc_lib_world_fail(w);
    dcc_int bounds[2 * DCC_NITERS + 2];
    dcc_grid(G, X0, bounds);
    if (dcc_world_sync(W) != 0)
        return dcc_lib_world_fail(w);
    uint64_t nstrands = 1;
    for (int a = 0; a < DCC_NITERS; a++) {
        int64_t lo = bounds[2 * a], hi = bounds[2 * a + 1];
        w->D.extent[a] = hi >= lo ? hi - lo + 1 : 0;
        w->D.lo[a] = lo;
        nstrands *= (uint64_t)w->D.extent[a];
    }
    if (dcc_world_alloc(W, nstrands) != 0 || dcc_world_init_strands(W, dcc_init_block) != 0) {
        dcc_lib_flush_print(w);
        return dcc_lib_world_fail(w);
    }
    dcc_lib_flush_print(w);
    w->created = 1;
    return false;
}

uint32_t @@NS@@_run(@@NS@@_world_t *w, uint32_t max_steps)
{
    w->err[0] = 0;
    if (w->failed) {
        dcc_lib_fail(w, "an earlier run failed: create the strands again");
        return 0;
    }
    if (!w->created && @@NS@@_create_strands(w))
        return 0;
    uint32_t s0 = dcc_world_steps(w->W);
    int rc = dcc_world_run(w->W, max_steps);
    dcc_lib_flush_print(w);
    if (rc != 0) {
        w->failed = 1;
        dcc_lib_world_fail(w);
    }
    return dcc_world_steps(w->W) - s0;
}

void @@NS@@_shutdown(@@NS@@_world_t *w)
{
    if (!w)
        return;
    dcc_world_free(w->W);
    dcc_globals_t *G = &w->D.G;
    (void)G;
@@FREE_INPUTS@@
    for (int k = 0; k < DCC_NINPUTS; k++)
        free(w->strs[k]);
    if (w->print)
        fclose(w->print);
    if (w->capture)
        fclose(w->capture);
    free(w->print_text);
    free(w);
}

bool @@NS@@_any_errors(const @@NS@@_world_t *w) { return w->err[0] != 0; }
const char *@@NS@@_get_errors(const @@NS@@_world_t *w) { return w->err; }
uint32_t @@NS@@_num_strands(const @@NS@@_world_t *w)
{
    return dcc_world_num_active(w->W) + dcc_world_num_stable(w->W);
}
uint32_t @@NS@@_num_active_strands(const @@NS@@_world_t *w) { return dcc_world_num_active(w->W); }
uint32_t @@NS@@_num_stable_strands(const @@NS@@_world_t *w) { return dcc_world_num_stable(w->W); }
uint32_t @@NS@@_num_steps(const @@NS@@_world_t *w) { return dcc_world_steps(w->W); }
int @@NS@@_get_num_cores(void) { return dcc_num_cores(); }

bool @@NS@@_set_num_workers(@@NS@@_world_t *w, uint32_t n)
{
    if (w->started)
        return dcc_lib_fail(w, "the number of workers is set before the world is initialized");
    w->nworkers = n;
    return false;
}

uint32_t @@NS@@_get_num_workers(const @@NS@@_world_t *w)
{
    return w->started ? (uint32_t)dcc_world_nworkers(w->W) : w->nworkers;
}

void @@NS@@_set_verbose(@@NS@@_world_t *w, bool verbose)
{
    w->verbose = verbose;
    dcc_world_set_verbose(w->W, verbose);
}
bool @@NS@@_get_verbose(const @@NS@@_world_t *w) { return w->verbose != 0; }
void @@NS@@_set_max_strands(@@NS@@_world_t *w, uint64_t n) { dcc_world_set_max_strands(w->W, n); }

/* ---- print ---- */

bool @@NS@@_set_print_file(@@NS@@_world_t *w, const char *path)
{
    FILE *f = NULL;
    if (path && !(f = fopen(path, "w")))
        return dcc_lib_fail(w, "cannot open print file '%s'", path);
    if (w->print)
        fclose(w->print);
    if (w->capture)
        fclose(w->capture);
    w->print = f, w->capture = NULL;
    dcc_world_set_output(w->W, f);
    return false;
}

bool @@NS@@_capture_print(@@NS@@_world_t *w)
{
    if (w->capture)
        return false;
    FILE *f = tmpfile();
    if (!f)
        return dcc_lib_fail(w, "cannot make a temporary file for print output");
    if (w->print)
        fclose(w->print);
    w->print = NULL, w->capture = f;
    dcc_world_set_output(w->W, f);
    return false;
}

const char *@@NS@@_get_print(@@NS@@_world_t *w)
{
    if (!w->capture)
        return "";
    fflush(w->capture);
    long len = ftell(w->capture);
    if (len < 0 || (size_t)len + 1 > SIZE_MAX / 2)
        return "";
    if ((size_t)len + 1 > w->print_cap) {
        char *p = realloc(w->print_text, (size_t)len + 1);
        if (!p)
            return "";
        w->print_text = p, w->print_cap = (size_t)len + 1;
    }
    rewind(w->capture);
    size_t got = fread(w->print_text, 1, (size_t)len, w->capture);
    w->print_text[got] = 0;
    fseek(w->capture, len, SEEK_SET);
    return w->print_text;
}

void @@NS@@_clear_print(@@NS@@_world_t *w)
{
    if (w->capture)
        rewind(w->capture);
}

/* ---- outputs and state ---- */

/* The strands an output holds, as the executable writes them: every strand of
 * a grid, the stable strands of a collection (snap: a snapshot's, the alive
 * ones).  Clears the world's error first; -1 (and the error) before the strands
 * exist. */
static int dcc_lib_select(@@NS@@_world_t *w, uint32_t **sel, size_t *nout, int snap)
{
    w->err[0] = 0;
    if (w->failed)
        return dcc_lib_fail(w, "the last run failed, so there are no outputs (%s)", dcc_world_error(w->W)), -1;
    if (!w->created)
        return dcc_lib_fail(w, "there are no strands yet: create them first"), -1;
    uint32_t nall = dcc_world_nstrands(w->W);
    const uint8_t *status = dcc_world_status(w->W);
    *sel = malloc(sizeof(uint32_t) * (nall ? nall : 1));
    if (!*sel)
        return dcc_lib_fail(w, "out of memory"), -1;
    size_t n = 0;
    for (uint32_t k = 0; k < nall; k++)
        if (!DCC_COLLECTION || (snap ? status[k] != DCC_ST_DEAD
                                     : status[k] == DCC_ST_STABLE || status[k] == DCC_ST_STABLE_SYNC))
            (*sel)[n++] = k;
    *nout = n;
    return 0;
}

/* The output's axes, fastest first (components, then the grid or the strand list). */
static int dcc_lib_axes(const @@NS@@_world_t *w, const char *kind, int ncomp, size_t nout, int sizes[8],
                        const char *kinds[8])
{
    int na = 0;
    if (kind)
        sizes[na] = ncomp, kinds[na] = kind, na++;
    if (DCC_COLLECTION) {
        sizes[na] = (int)nout, kinds[na] = "list", na++;
    } else {
        for (int a = DCC_NITERS - 1; a >= 0; a--)
            sizes[na] = (int)w->D.extent[a], kinds[na] = "space", na++;
    }
    return na;
}

/* the axis sizes of an output of ncomp components (kind: of axis 0) */
static int dcc_lib_shape(@@NS@@_world_t *w, const char *kind, int ncomp, uint32_t *out, int snap)
{
    uint32_t *sel;
    size_t nout;
    if (dcc_lib_select(w, &sel, &nout, snap))
        return -1;
    free(sel);
    int sizes[8];
    const char *kinds[8];
    int na = dcc_lib_axes(w, kind, ncomp, nout, sizes, kinds);
    for (int a = 0; a < na; a++)
        out[a] = (uint32_t)sizes[a];
    return na;
}

static int dcc_lib_output_shape(@@NS@@_world_t *w, int i, uint32_t *out, int snap)
{
    return dcc_lib_shape(w, dcc_lib_vars[i].kind, dcc_lib_vars[i].ncomp, out, snap);
}

static bool dcc_lib_output_get(@@NS@@_world_t *w, int i, void *buf, int snap)
{
    uint32_t *sel;
    size_t nout;
    if (dcc_lib_select(w, &sel, &nout, snap))
        return true;
    dcc_lib_vars[i].copy(dcc_world_states(w->W), sel, nout, buf);
    free(sel);
    return false;
}

static bool dcc_lib_output_write(@@NS@@_world_t *w, int i, const char *path, int snap)
{
    const dcc_lib_var *v = &dcc_lib_vars[i];
    uint32_t *sel;
    size_t nout;
    if (dcc_lib_select(w, &sel, &nout, snap))
        return true;
    int sizes[8];
    const char *kinds[8];
    int na = dcc_lib_axes(w, v->kind, v->ncomp, nout, sizes, kinds);
    void *buf = malloc(v->esize * (size_t)v->ncomp * (nout ? nout : 1));
    if (!buf) {
        free(sel);
        return dcc_lib_fail(w, "out of memory writing output '%s'", v->name);
    }
    v->copy(dcc_world_states(w->W), sel, nout, buf);
    free(sel);
    char err[1024];
    int rc = dcc_nrrd_write(path, v->type, na, sizes, kinds, buf, err, sizeof err);
    free(buf);
    return rc != 0 ? dcc_lib_fail(w, "%s", err) : false;
}

/* ---- dynamic-sequence outputs: (offset, length) per strand, and the elements ---- */
#if DCC_NSEQVARS > 0

static const dcc_seq *dcc_lib_seq_of(const dcc_strand_t *S, uint32_t k, const dcc_lib_seqvar *v)
{
    const dcc_seq *s;
    memcpy(&s, (const unsigned char *)&S[k] + v->offset, sizeof s);
    return s;
}

/* the lengths array's axes: 2, then the grid or the strand list */
static int dcc_lib_seq_shape(@@NS@@_world_t *w, int i, uint32_t *out, int snap)
{
    (void)i;
    return dcc_lib_shape(w, "2-vector", 2, out, snap);
}

static int64_t dcc_lib_seq_count(@@NS@@_world_t *w, int i, int snap)
{
    uint32_t *sel;
    size_t nout;
    if (dcc_lib_select(w, &sel, &nout, snap))
        return -1;
    const dcc_strand_t *S = dcc_world_states(w->W);
    int64_t total = 0;
    for (size_t k = 0; k < nout; k++)
        total += dcc_seq_length(dcc_lib_seq_of(S, sel[k], &dcc_lib_seqvars[i]));
    free(sel);
    return total;
}

static bool dcc_lib_seq_get(@@NS@@_world_t *w, int i, @@NS@@_int_t *lengths, void *data, int snap)
{
    const dcc_lib_seqvar *v = &dcc_lib_seqvars[i];
    uint32_t *sel;
    size_t nout;
    if (dcc_lib_select(w, &sel, &nout, snap))
        return true;
    const dcc_strand_t *S = dcc_world_states(w->W);
    size_t elems = 0, at = 0;    /* elements and values copied so far */
    for (size_t k = 0; k < nout; k++) {
        const dcc_seq *s = dcc_lib_seq_of(S, sel[k], v);
        size_t n = (size_t)dcc_seq_length(s), m = n * (size_t)v->ncomp;
        lengths[2 * k] = (@@NS@@_int_t)elems, lengths[2 * k + 1] = (@@NS@@_int_t)n;
        elems += n;
        for (size_t j = 0; j < m; j++, at++) {
            if (v->type == DCC_NRRD_UINT8)
                ((uint8_t *)data)[at] = ((const dcc_int *)s->data)[j] != 0;
            else if (v->type == DCC_NRRD_REAL)
                ((dcc_real *)data)[at] = ((const dcc_real *)s->data)[j];
            else
                ((dcc_int *)data)[at] = ((const dcc_int *)s->data)[j];
        }
    }
    free(sel);
    return false;
}

static bool dcc_lib_seq_write(@@NS@@_world_t *w, int i, const char *prefix, int snap)
{
    const dcc_lib_seqvar *v = &dcc_lib_seqvars[i];
    uint32_t *sel;
    size_t nout;
    if (dcc_lib_select(w, &sel, &nout, snap))
        return true;
    int sizes[8];
    const char *kinds[8];
    int na = dcc_lib_axes(w, NULL, 0, nout, sizes, kinds), skipped = 0;
    const dcc_seq **seqs = malloc(sizeof(*seqs) * (nout ? nout : 1));
    if (!seqs) {
        free(sel);
        return dcc_lib_fail(w, "out of memory writing output '%s'", v->name);
    }
    const dcc_strand_t *S = dcc_world_states(w->W);
    for (size_t k = 0; k < nout; k++)
        seqs[k] = dcc_lib_seq_of(S, sel[k], v);
    char err[1024];
    int rc = dcc_seq_write_output(prefix, "", seqs, (uint32_t)nout, na, sizes, kinds, v->ncomp, v->kind,
                                  v->type, DCC_NRRD_INT32_OR_64, &skipped, err, sizeof err);
    free(seqs);
    free(sel);
    return rc != 0 ? dcc_lib_fail(w, "%s", err) : false;
}
#endif

uint32_t @@NS@@_state_count(const @@NS@@_world_t *w)
{
    return (w->created || w->failed) ? dcc_world_nstrands(w->W) : 0;
}

bool @@NS@@_state_status(@@NS@@_world_t *w, uint8_t *buf)
{
    const uint8_t *status = dcc_world_status(w->W);
    uint32_t n = @@NS@@_state_count(w);
    for (uint32_t k = 0; k < n; k++)
        buf[k] = status[k] == DCC_ST_ACTIVE ? @@NS@@_STRAND_ACTIVE
               : status[k] == DCC_ST_DEAD ? @@NS@@_STRAND_DEAD : @@NS@@_STRAND_STABLE;
    return false;
}

static bool dcc_lib_state_get(@@NS@@_world_t *w, int i, void *buf)
{
    dcc_lib_vars[i].copy(dcc_world_states(w->W), NULL, @@NS@@_state_count(w), buf);
    return false;
}

@@OUTPUT_FUNCS@@
