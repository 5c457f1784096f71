/* args.c - the command line of generated executables (reference-semantics 5.8).
 *
 * Follows the hest conventions of the original Diderot executables:
 *   -<input> V...          one option per program input, taking `count` words
 *   -o,--output FILE       with one output; -o-<name>,--output-<name> with several
 *   -l,--limit N  -n,--nworkers N  -v,--verbose  -t,--timing  -print FILE  -h,--help
 *   -s,--snapshot N, -sp PREFIX / -sp-<name> PREFIX   (executables built with dcc --snapshot)
 * Inputs also answer to --<input>.  A single-dash word names an input before
 * a run option, a double-dash word a run option's long name before an
 * input, so programs with an input called `n` or `l` keep working.  Values
 * are collected from the following words until `count` are read or a word
 * is itself an option; a negative number is not an option.
 */
#define _POSIX_C_SOURCE 200809L /* stat */
#include "dcc/runtime.h"

#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

typedef enum { OPT_NONE, OPT_INPUT, OPT_OUTPUT, OPT_HELP, OPT_LIMIT, OPT_NWORKERS,
               OPT_VERBOSE, OPT_TIMING, OPT_PRINT, OPT_MAXSTRANDS, OPT_SNAPSHOT, OPT_SNAP_PREFIX } opt_kind;

/* Run options: short (single-dash) name, long name, value placeholder, help. */
static const struct { opt_kind kind; const char *shrt, *lng, *meta, *help; } run_opts[] = {
  {OPT_LIMIT, "l", "limit", "N", "superstep limit, 0 = unlimited"},
  {OPT_NWORKERS, "n", "nworkers", "N", "number of worker threads, 0 = number of cores"},
  {OPT_VERBOSE, "v", "verbose", NULL, "print progress messages"},
  {OPT_TIMING, "t", "timing", NULL, "print the execution time as usr=<seconds>"},
  {OPT_PRINT, "print", "print", "FILE", "send print output to FILE instead of stdout"},
  {OPT_MAXSTRANDS, "maxstrands", "maxstrands", "N",
   "population cap: fail when 'new' would make more strands (0 = from the memory size)"},
  {OPT_SNAPSHOT, "s", "snapshot", "N", "write a snapshot of every strand after creation and every N steps"},
  {OPT_HELP, "h", "help", NULL, "print this usage message and exit"},
};
#define NRUN ((int)(sizeof run_opts / sizeof run_opts[0]))

typedef struct {
  const char *prog;
  dcc_arg *inputs;
  int ninputs;
  dcc_output_arg *outputs;
  int noutputs;
  dcc_run_opts *opts;
  int argc;
  char **argv;
  int snapshots;  /* -s and -sp are options (dcc --snapshot) */
} parser;

typedef struct {
  opt_kind kind;
  int index;   /* input or output index */
} option;

#ifdef __GNUC__
__attribute__((format(printf, 2, 3)))
#endif
static int fail(const parser *P, const char *fmt, ...)
{
  va_list ap;
  fprintf(stderr, "%s: ", P->prog);
  va_start(ap, fmt);
  vfprintf(stderr, fmt, ap);
  va_end(ap);
  fputc('\n', stderr);
  return -1;
}

/* ---- recognizing options ---- */

static option find_input(const parser *P, const char *name)
{
  for (int i = 0; i < P->ninputs; i++)
    if (strcmp(name, P->inputs[i].name) == 0)
      return (option){OPT_INPUT, i};
  return (option){OPT_NONE, 0};
}

/* -o/--output with one output; -o-NAME/--output-NAME with several. */
static option find_output(const parser *P, const char *name, int dashes)
{
  const char *base = dashes == 1 ? "o" : "output";
  size_t n = strlen(base);
  if (strncmp(name, base, n) != 0)
    return (option){OPT_NONE, 0};
  if (P->noutputs == 1 && name[n] == '\0')
    return (option){OPT_OUTPUT, 0};
  for (int i = 0; P->noutputs > 1 && i < P->noutputs; i++)
    if (name[n] == '-' && strcmp(name + n + 1, P->outputs[i].name) == 0)
      return (option){OPT_OUTPUT, i};
  return (option){OPT_NONE, 0};
}

/* -sp with one output, -sp-NAME with several (single dash only, as the original). */
static option find_snap_prefix(const parser *P, const char *name, int dashes)
{
  if (!P->snapshots || dashes != 1 || strncmp(name, "sp", 2) != 0)
    return (option){OPT_NONE, 0};
  if (P->noutputs == 1 && name[2] == '\0')
    return (option){OPT_SNAP_PREFIX, 0};
  for (int i = 0; P->noutputs > 1 && i < P->noutputs; i++)
    if (name[2] == '-' && strcmp(name + 3, P->outputs[i].name) == 0)
      return (option){OPT_SNAP_PREFIX, i};
  return (option){OPT_NONE, 0};
}

static option find_run_opt(const parser *P, const char *name, int dashes)
{
  for (int i = 0; i < NRUN; i++)
    if (strcmp(name, run_opts[i].lng) == 0 || (dashes == 1 && strcmp(name, run_opts[i].shrt) == 0))
      return (option){run_opts[i].kind == OPT_SNAPSHOT && !P->snapshots ? OPT_NONE : run_opts[i].kind, 0};
  return (option){OPT_NONE, 0};
}

static option find_option(const parser *P, const char *word)
{
  option none = {OPT_NONE, 0};
  if (word[0] != '-')
    return none;
  int dashes = word[1] == '-' ? 2 : 1;
  const char *name = word + dashes;
  if (!*name)
    return none;
  option o = dashes == 1 ? find_input(P, name) : find_run_opt(P, name, 2);
  if (o.kind == OPT_NONE)
    o = dashes == 1 ? find_run_opt(P, name, 1) : find_input(P, name);
  if (o.kind == OPT_NONE)
    o = find_output(P, name, dashes);
  if (o.kind == OPT_NONE)
    o = find_snap_prefix(P, name, dashes);
  return o;
}

/* ---- values ---- */

static int parse_bool(const char *s, int32_t *out)
{
  static const char *const yes[] = {"true", "yes", "on", "1"}, *const no[] = {"false", "no", "off", "0"};
  for (int i = 0; i < 4; i++) {
    if (strcmp(s, yes[i]) == 0)
      return *out = 1, 0;
    if (strcmp(s, no[i]) == 0)
      return *out = 0, 0;
  }
  return -1;
}

static int parse_int(const char *s, long long lo, long long hi, long long *out)
{
  char *end;
  errno = 0;
  long long v = strtoll(s, &end, 10);
  if (end == s || *end || errno == ERANGE || v < lo || v > hi)
    return -1;
  *out = v;
  return 0;
}

static int parse_real(const char *s, dcc_real *out)
{
  char *end;
  errno = 0;
  double v = strtod(s, &end);
  /* nan and inf are refused: no program can take them for a size, a step or a
   * threshold (Fig. 2 with -rayStep nan would never end) */
  if (end == s || *end || !isfinite(v) || isinf((dcc_real)v))
    return -1;
  *out = (dcc_real)v;
  return 0;
}

static const char *kind_name(dcc_arg_kind k)
{
  static const char *const names[] = {"bool", "int", "real", "string", "file name"};
  return names[k];
}

/* The shortest decimal that reads back as x: 0.005, not 0.00499999989. */
static void print_shortest(FILE *f, dcc_real x)
{
  char buf[40];
  int digits = 1;
  for (; digits <= 17; digits++) {
    snprintf(buf, sizeof buf, "%.*g", digits, (double)x);
    if ((dcc_real)strtod(buf, NULL) == x)
      break;
  }
  /* %g switches to an exponent once the decimal exponent reaches the precision:
     10 would print as 1e+01.  Whole numbers below 1e15 print in full instead. */
  double a = fabs((double)x);
  if (strchr(buf, 'e') != NULL && a >= 1 && a < 1e15) {
    int e = (int)floor(log10(a));
    snprintf(buf, sizeof buf, "%.*g", (e + 1 > digits ? e + 1 : digits), (double)x);
  }
  fputs(buf, f);
}

/* Stores word as value k of input a. */
static int store_value(dcc_arg *a, int k, const char *word)
{
  long long v;
  switch (a->kind) {
  case DCC_ARG_BOOL:
    return parse_bool(word, (int32_t *)a->dest + k);
  case DCC_ARG_INT:
    if (parse_int(word, sizeof(dcc_int) == 8 ? INT64_MIN : INT32_MIN,
                  sizeof(dcc_int) == 8 ? INT64_MAX : INT32_MAX, &v))
      return -1;
    ((dcc_int *)a->dest)[k] = (dcc_int)v;
    return 0;
  case DCC_ARG_REAL:
    return parse_real(word, (dcc_real *)a->dest + k);
  case DCC_ARG_STRING:
  case DCC_ARG_FILE:
    ((const char **)a->dest)[k] = word;
    return 0;
  }
  return -1;
}

/* Number of value words available after argv[i] (at most want). */
static int count_values(const parser *P, int i, int want)
{
  int n = 0;
  while (n < want && i + 1 + n < P->argc && find_option(P, P->argv[i + 1 + n]).kind == OPT_NONE)
    n++;
  return n;
}

static int too_few(const parser *P, int i, int want, int got)
{
  return fail(P, "option %s expects %d value%s, got %d", P->argv[i], want, want == 1 ? "" : "s", got);
}

/* Takes the value words of the option at argv[*i]; advances *i past them. */
static int take_values(const parser *P, int *i, int want, const char **vals)
{
  int n = count_values(P, *i, want);
  if (n < want)
    return too_few(P, *i, want, n);
  for (int k = 0; k < n; k++)
    vals[k] = P->argv[*i + 1 + k];
  *i += n;
  return 0;
}

static int set_input(const parser *P, int *i, dcc_arg *a)
{
  int want = a->count > 0 ? a->count : 1, got = count_values(P, *i, want);
  if (got < want)
    return too_few(P, *i, want, got);
  for (int k = 0; k < want; k++) {
    const char *word = P->argv[*i + 1 + k];
    if (store_value(a, k, word))
      return fail(P, "bad value '%s' for %s (expected %s)", word, P->argv[*i],
                  a->kind == DCC_ARG_REAL ? "a finite real" : kind_name(a->kind));
  }
  *i += want;
  a->is_set = 1;
  return 0;
}

static int set_run_opt(const parser *P, int *i, opt_kind kind)
{
  const char *opt = P->argv[*i], *val;
  long long v;
  switch (kind) {
  case OPT_VERBOSE: P->opts->verbose = 1; return 0;
  case OPT_TIMING: P->opts->timing = 1; return 0;
  default: break;
  }
  if (take_values(P, i, 1, &val))
    return -1;
  if (kind == OPT_PRINT) {
    P->opts->print_file = val;
  } else if (kind == OPT_LIMIT) {
    if (parse_int(val, 0, UINT32_MAX, &v))
      return fail(P, "bad value '%s' for %s (expected a step count >= 0)", val, opt);
    P->opts->limit = (uint32_t)v;
  } else if (kind == OPT_MAXSTRANDS) {
    if (parse_int(val, 0, UINT32_MAX - 1, &v))
      return fail(P, "bad value '%s' for %s (expected a strand count >= 0)", val, opt);
    P->opts->max_strands = (uint64_t)v;
  } else if (kind == OPT_SNAPSHOT) {
    if (parse_int(val, 0, UINT32_MAX, &v))
      return fail(P, "bad value '%s' for %s (expected a step count >= 0)", val, opt);
    P->opts->snapshot = (uint32_t)v;
  } else if (kind == OPT_NWORKERS) {
    if (parse_int(val, 0, 1 << 20, &v))
      return fail(P, "bad value '%s' for %s (expected a worker count >= 0)", val, opt);
    P->opts->nworkers = (int)v;
  }
  return 0;
}

/* ---- usage ---- */

static void print_values(FILE *f, const dcc_arg *a)
{
  if (a->default_text) {
    fputs(a->default_text, f);
    return;
  }
  for (int k = 0; k < (a->count > 0 ? a->count : 1); k++) {
    if (k > 0)
      fputc(' ', f);
    switch (a->kind) {
    case DCC_ARG_BOOL: dcc_print_bool(f, ((const int32_t *)a->dest)[k]); break;
    case DCC_ARG_INT: dcc_print_int(f, ((const dcc_int *)a->dest)[k]); break;
    case DCC_ARG_REAL: print_shortest(f, ((const dcc_real *)a->dest)[k]); break;
    case DCC_ARG_STRING:
    case DCC_ARG_FILE: {
      const char *s = ((const char *const *)a->dest)[k];
      fprintf(f, "\"%s\"", s ? s : "");
      break;
    }
    }
  }
}

static void print_row(FILE *f, const char *flag, const char *help)
{
  int w = fprintf(f, "  %s", flag);
  fprintf(f, "%*s%s", w < 30 ? 30 - w : 1, "", help ? help : "");
}

static void usage(const parser *P, const char *summary)
{
  char flag[256];
  printf("usage: %s [options]\n", P->prog);
  if (summary && *summary)
    printf("\n%s\n", summary);
  if (P->ninputs > 0)
    printf("\nInputs:\n");
  for (int i = 0; i < P->ninputs; i++) {
    const dcc_arg *a = &P->inputs[i];
    snprintf(flag, sizeof flag, "-%s <%s>", a->name, a->type ? a->type : kind_name(a->kind));
    print_row(stdout, flag, a->help);
    fputs(a->help && *a->help ? " " : "", stdout);
    if (a->has_default) {
      printf("(default: ");
      print_values(stdout, a);
      printf(")\n");
    } else {
      printf("(required)\n");
    }
  }
  if (P->noutputs > 0)
    printf("\nOutputs:\n");
  for (int i = 0; i < P->noutputs; i++) {
    const dcc_output_arg *o = &P->outputs[i];
    if (P->noutputs == 1)
      snprintf(flag, sizeof flag, "-o,--output FILE");
    else
      snprintf(flag, sizeof flag, "-o-%s,--output-%s FILE", o->name, o->name);
    print_row(stdout, flag, "");
    printf("output '%s' (default: \"%s\")\n", o->name, o->path ? o->path : "");
    if (P->snapshots) {
      if (P->noutputs == 1)
        snprintf(flag, sizeof flag, "-sp PREFIX");
      else
        snprintf(flag, sizeof flag, "-sp-%s PREFIX", o->name);
      print_row(stdout, flag, "");
      printf("snapshots of '%s' as PREFIX-NNNN.nrrd (default: \"%s\")\n", o->name, o->name);
    }
  }
  printf("\nOptions:\n");
  for (int i = 0; i < NRUN; i++) {
    const char *s = run_opts[i].shrt, *l = run_opts[i].lng, *m = run_opts[i].meta;
    if (run_opts[i].kind == OPT_SNAPSHOT && !P->snapshots)
      continue;
    if (strcmp(s, l) == 0)
      snprintf(flag, sizeof flag, "-%s%s%s", s, m ? " " : "", m ? m : "");
    else if (find_input(P, s).kind == OPT_INPUT) /* -s names an input */
      snprintf(flag, sizeof flag, "--%s%s%s", l, m ? " " : "", m ? m : "");
    else
      snprintf(flag, sizeof flag, "-%s,--%s%s%s", s, l, m ? " " : "", m ? m : "");
    print_row(stdout, flag, run_opts[i].help);
    printf("\n");
  }
  fflush(stdout);
}

/* ---- driver ---- */

/* Handles the option at argv[*i]: 0, or 1 for -h (stop), or -1 on error. */

static int check_required(const parser *P)
{
  char names[1024] = "";
  int missing = 0;
  for (int i = 0; i < P->ninputs; i++) {
    const dcc_arg *a = &P->inputs[i];
    if (a->is_set || a->has_default)
      continue;
    size_t len = strlen(names);
    snprintf(names + len, sizeof names - len, "%s-%s", missing ? ", " : "", a->name);
    missing++;
  }
  if (missing)
    return fail(P, "missing required input%s: %s", missing == 1 ? "" : "s", names);
  return 0;
}

/* Whether the directory parts of paths a and b (up to their last '/') are one. */
static int same_dir(const char *a, const char *b)
{
  char da[4096], db[4096];
  const char *sa = strrchr(a, '/'), *sb = strrchr(b, '/');
  snprintf(da, sizeof da, "%.*s", sa ? (int)(sa - a) + 1 : 1, sa ? a : ".");
  snprintf(db, sizeof db, "%.*s", sb ? (int)(sb - b) + 1 : 1, sb ? b : ".");
  struct stat x, y;
  return stat(da, &x) == 0 && stat(db, &y) == 0 && x.st_dev == y.st_dev && x.st_ino == y.st_ino;
}

/* Two outputs may not name one regular file (the second would silently replace
 * the first): the same name, the same existing file, or the same new name in
 * the same directory.  Devices (/dev/null) may take several. */
static int same_file(const char *a, const char *b)
{
  struct stat sa, sb;
  int ea = stat(a, &sa) == 0, eb = stat(b, &sb) == 0;
  if (strcmp(a, b) == 0)
    return !ea || S_ISREG(sa.st_mode);
  if (ea && eb)
    return sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino && S_ISREG(sa.st_mode);
  if (ea || eb)
    return 0;
  const char *na = strrchr(a, '/'), *nb = strrchr(b, '/');
  return strcmp(na ? na + 1 : a, nb ? nb + 1 : b) == 0 && same_dir(a, b);
}

static int check_outputs(const parser *P)
{
  for (int i = 0; i < P->noutputs; i++)
    for (int j = i + 1; j < P->noutputs; j++)
      if (P->outputs[i].path && P->outputs[j].path && same_file(P->outputs[i].path, P->outputs[j].path))
        return fail(P, "outputs '%s' and '%s' are both written to '%s'", P->outputs[i].name,
                    P->outputs[j].name, P->outputs[j].path);
  return 0;
}

static int handle_word(const parser *P, int *i, int *help)
{
  const char *w = P->argv[*i];
  option o = find_option(P, w);
  switch (o.kind) {
  case OPT_NONE:
    if (w[0] == '-' && w[1] != '\0')
      return fail(P, "unknown option '%s' (try -h)", w);
    return fail(P, "unexpected argument '%s' (try -h)", w);
  case OPT_INPUT:
    return set_input(P, i, &P->inputs[o.index]);
  case OPT_OUTPUT:
  case OPT_SNAP_PREFIX: {
    const char *val;
    if (take_values(P, i, 1, &val))
      return -1;
    *(o.kind == OPT_OUTPUT ? &P->outputs[o.index].path : &P->outputs[o.index].snap) = val;
    return 0;
  }
  case OPT_HELP:
    *help = 1;
    return 1;
  default:
    return set_run_opt(P, i, o.kind);
  }
}

int dcc_parse_args(int argc, char **argv, const char *prog, const char *summary,
                   dcc_arg *inputs, int ninputs, dcc_output_arg *outputs, int noutputs,
                   dcc_run_opts *opts)
{
  return dcc_parse_args_snap(argc, argv, prog, summary, inputs, ninputs, outputs, noutputs, opts, 0);
}

int dcc_parse_args_snap(int argc, char **argv, const char *prog, const char *summary,
                        dcc_arg *inputs, int ninputs, dcc_output_arg *outputs, int noutputs,
                        dcc_run_opts *opts, int snapshots)
{
  parser P = {prog, inputs, ninputs, outputs, noutputs, opts, argc, argv, snapshots};
  *opts = (dcc_run_opts){0, 0, 0, 0, NULL, 0, 0};
  for (int i = 0; i < noutputs; i++)
    outputs[i].snap = NULL;
  for (int i = 0; i < ninputs; i++)
    inputs[i].is_set = 0;
  int help = 0;
  for (int i = 1; i < argc && !help; i++)
    if (handle_word(&P, &i, &help) < 0)
      return -1;
  if (help) {
    usage(&P, summary);
    return 1;
  }
  if (check_required(&P) || check_outputs(&P))
    return -1;
  return 0;
}
