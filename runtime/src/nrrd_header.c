/* nrrd_header.c - parse and validate a NRRD text header.
 *
 * Format (teem's NRRD0001..NRRD0005): a magic line "NRRD000N", then lines
 * that are comments ("#..."), key/value pairs ("key:=value", ignored) or
 * fields ("name: value"); an empty line ends the header and attached data
 * follows.  A detached header (.nhdr) names its data with "data file" and
 * may end at the end of the file.  Per-axis fields need "dimension" first,
 * and "space directions"/"space origin" need "space" or "space dimension"
 * first.  Every field recorded here is validated; fields the loader does not
 * use (content, labels, units, measurement frame, ...) are skipped.
 */
#define _POSIX_C_SOURCE 200809L /* stat */
#include "nrrd_read.h"

#include <errno.h>
#include <sys/stat.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

/* ---- error messages ---- */

static void vformat(const nrrd_ctx *c, const char *prefix_path, const char *fmt, va_list ap)
{
  if (!c->err || c->errlen == 0)
    return;
  int n = prefix_path ? snprintf(c->err, c->errlen, "input '%s': '%s' ", c->input, prefix_path)
                      : snprintf(c->err, c->errlen, "input '%s': ", c->input);
  if (n >= 0 && (size_t)n < c->errlen)
    vsnprintf(c->err + n, c->errlen - (size_t)n, fmt, ap);
}

int nrrd_fail(const nrrd_ctx *c, const char *fmt, ...)
{
  va_list ap;
  va_start(ap, fmt);
  vformat(c, NULL, fmt, ap);
  va_end(ap);
  return -1;
}

int nrrd_fail_file(const nrrd_ctx *c, const char *fmt, ...)
{
  va_list ap;
  va_start(ap, fmt);
  vformat(c, c->path, fmt, ap);
  va_end(ap);
  return -1;
}

/* A printable excerpt of untrusted header text, for messages. */
static const char *excerpt(const char *s, char *buf, size_t n)
{
  size_t k = 0;
  for (; s[k] && k + 4 < n && k < 40; k++)
    buf[k] = (s[k] >= 32 && s[k] < 127) ? s[k] : '?';
  if (s[k] && k + 4 <= n)
    memcpy(buf + k, "...", 3), k += 3;
  buf[k] = '\0';
  return buf;
}

/* ---- small text helpers ---- */

static int lower(int ch) { return (ch >= 'A' && ch <= 'Z') ? ch - 'A' + 'a' : ch; }

static int str_ieq(const char *a, const char *b)
{
  for (; *a && *b; a++, b++)
    if (lower((unsigned char)*a) != lower((unsigned char)*b))
      return 0;
  return *a == *b;
}

static int is_space(int ch) { return ch == ' ' || ch == '\t' || ch == '\r' || ch == '\v' || ch == '\f'; }

static char *trim(char *s)
{
  while (is_space((unsigned char)*s))
    s++;
  size_t n = strlen(s);
  while (n > 0 && is_space((unsigned char)s[n - 1]))
    s[--n] = '\0';
  return s;
}

/* Splits s in place at whitespace; returns the number of tokens (up to max+1,
 * so that callers can detect too many). */
static int split(char *s, char **tok, int max)
{
  int n = 0;
  char *p = s;
  while (*p) {
    while (is_space((unsigned char)*p))
      p++;
    if (!*p)
      break;
    if (n == max)
      return max + 1;
    tok[n++] = p;
    while (*p && !is_space((unsigned char)*p))
      p++;
    if (*p)
      *p++ = '\0';
  }
  return n;
}

static int parse_real(const char *s, double *out)
{
  char *end;
  errno = 0;
  double v = strtod(s, &end);
  if (end == s || *end || (errno == ERANGE && isinf(v)))
    return -1;
  *out = v;
  return 0;
}

static int parse_int(const char *s, long long *out)
{
  char *end;
  errno = 0;
  long long v = strtoll(s, &end, 10);
  if (end == s || *end || errno == ERANGE)
    return -1;
  *out = v;
  return 0;
}

/* ---- tables ---- */

static const struct { const char *name; nrrd_type type; } type_names[] = {
  {"signed char", NT_INT8}, {"int8", NT_INT8}, {"int8_t", NT_INT8},
  {"uchar", NT_UINT8}, {"unsigned char", NT_UINT8}, {"uint8", NT_UINT8}, {"uint8_t", NT_UINT8},
  {"short", NT_INT16}, {"short int", NT_INT16}, {"signed short", NT_INT16},
  {"signed short int", NT_INT16}, {"int16", NT_INT16}, {"int16_t", NT_INT16},
  {"ushort", NT_UINT16}, {"unsigned short", NT_UINT16}, {"unsigned short int", NT_UINT16},
  {"uint16", NT_UINT16}, {"uint16_t", NT_UINT16},
  {"int", NT_INT32}, {"signed int", NT_INT32}, {"int32", NT_INT32}, {"int32_t", NT_INT32},
  {"uint", NT_UINT32}, {"unsigned int", NT_UINT32}, {"uint32", NT_UINT32}, {"uint32_t", NT_UINT32},
  {"longlong", NT_INT64}, {"long long", NT_INT64}, {"long long int", NT_INT64},
  {"signed long long", NT_INT64}, {"signed long long int", NT_INT64},
  {"int64", NT_INT64}, {"int64_t", NT_INT64},
  {"ulonglong", NT_UINT64}, {"unsigned long long", NT_UINT64},
  {"unsigned long long int", NT_UINT64}, {"uint64", NT_UINT64}, {"uint64_t", NT_UINT64},
  {"float", NT_FLOAT}, {"double", NT_DOUBLE},
};

size_t nrrd_type_size(nrrd_type t)
{
  static const size_t sz[] = {1, 1, 2, 2, 4, 4, 8, 8, 4, 8};
  return sz[t];
}

const char *nrrd_type_name(nrrd_type t)
{
  static const char *const names[] = {"int8", "uint8", "int16", "uint16", "int32",
                                      "uint32", "int64", "uint64", "float", "double"};
  return names[t];
}

/* The kinds of teem's nrrdKind enum.  Component kinds follow
 * reference-semantics 4 (vector, matrix and color kinds). */
static const nrrd_kind kinds[] = {
  {"domain", 1, 0, 0}, {"space", 1, 0, 0}, {"time", 1, 0, 0},
  {"list", 0, 0, 0}, {"point", 0, 0, 0}, {"vector", 0, 0, 0},
  {"covariant-vector", 0, 0, 0}, {"normal", 0, 0, 0}, {"stub", 0, 1, 0},
  {"scalar", 0, 1, 0}, {"complex", 0, 2, 0}, {"2-vector", 0, 2, 1},
  {"3-color", 0, 3, 1}, {"RGB-color", 0, 3, 1}, {"HSV-color", 0, 3, 0},
  {"XYZ-color", 0, 3, 0}, {"4-color", 0, 4, 1}, {"RGBA-color", 0, 4, 1},
  {"3-vector", 0, 3, 1}, {"3-gradient", 0, 3, 0}, {"3-normal", 0, 3, 0},
  {"4-vector", 0, 4, 1}, {"quaternion", 0, 4, 0},
  {"2D-symmetric-matrix", 0, 3, 1}, {"2D-masked-symmetric-matrix", 0, 4, 0},
  {"2D-matrix", 0, 4, 1}, {"2D-masked-matrix", 0, 5, 0},
  {"3D-symmetric-matrix", 0, 6, 1}, {"3D-masked-symmetric-matrix", 0, 7, 0},
  {"3D-matrix", 0, 9, 1}, {"3D-masked-matrix", 0, 10, 0},
};

/* Named spaces and their dimensions. */
static const struct { const char *name; int dim; } spaces[] = {
  {"right-anterior-superior", 3}, {"RAS", 3}, {"left-anterior-superior", 3}, {"LAS", 3},
  {"left-posterior-superior", 3}, {"LPS", 3}, {"scanner-xyz", 3},
  {"3D-right-handed", 3}, {"3D-left-handed", 3},
  {"right-anterior-superior-time", 4}, {"RAST", 4}, {"left-anterior-superior-time", 4},
  {"LAST", 4}, {"left-posterior-superior-time", 4}, {"LPST", 4}, {"scanner-xyz-time", 4},
  {"3D-right-handed-time", 4}, {"3D-left-handed-time", 4},
};

#define COUNT(a) ((int)(sizeof(a) / sizeof((a)[0])))

/* ---- field handlers: each returns 0, or -1 with a reason in why ---- */

typedef int (*field_fn)(nrrd_header *h, char *value, char *why, size_t n);

static int f_dimension(nrrd_header *h, char *v, char *why, size_t n)
{
  long long d;
  if (parse_int(v, &d) || d < 1 || d > NRRD_DIM_MAX)
    return snprintf(why, n, "expected an integer 1..%d", NRRD_DIM_MAX), -1;
  h->dim = (int)d;
  return 0;
}

static int f_type(nrrd_header *h, char *v, char *why, size_t n)
{
  for (int i = 0; i < COUNT(type_names); i++)
    if (str_ieq(v, type_names[i].name))
      return h->type = type_names[i].type, 0;
  if (str_ieq(v, "block"))
    return snprintf(why, n, "type 'block' is not supported"), -1;
  return snprintf(why, n, "unknown type"), -1;
}

static int f_encoding(nrrd_header *h, char *v, char *why, size_t n)
{
  if (str_ieq(v, "raw"))
    h->encoding = NE_RAW;
  else if (str_ieq(v, "txt") || str_ieq(v, "text") || str_ieq(v, "ascii"))
    h->encoding = NE_ASCII;
  else if (str_ieq(v, "hex"))
    h->encoding = NE_HEX;
  else if (str_ieq(v, "gz") || str_ieq(v, "gzip"))
    h->encoding = NE_GZIP;
  else if (str_ieq(v, "bz2") || str_ieq(v, "bzip2"))
    return snprintf(why, n, "bzip2 encoding is not supported"), -1;
  else
    return snprintf(why, n, "unknown encoding"), -1;
  return 0;
}

static int f_endian(nrrd_header *h, char *v, char *why, size_t n)
{
  if (str_ieq(v, "little"))
    h->endian = NEND_LITTLE;
  else if (str_ieq(v, "big"))
    h->endian = NEND_BIG;
  else
    return snprintf(why, n, "expected 'little' or 'big'"), -1;
  return 0;
}

/* Splits a per-axis field into exactly h->dim tokens. */
static int axis_tokens(const nrrd_header *h, char *v, char **tok, char *why, size_t n)
{
  int k = split(v, tok, h->dim);
  if (k != h->dim)
    return snprintf(why, n, "expected %d values (one per axis)", h->dim), -1;
  return 0;
}

static int f_sizes(nrrd_header *h, char *v, char *why, size_t n)
{
  char *tok[NRRD_DIM_MAX + 1];
  if (axis_tokens(h, v, tok, why, n))
    return -1;
  for (int i = 0; i < h->dim; i++) {
    long long s;
    if (parse_int(tok[i], &s) || s < (h->allow_empty ? 0 : 1) || (unsigned long long)s > SIZE_MAX)
      return snprintf(why, n, "axis %d size must be a %s integer", i,
                      h->allow_empty ? "non-negative" : "positive"), -1;
    h->size[i] = (size_t)s;
  }
  return 0;
}

/* spacings, axis mins, axis maxs: one real (or nan) per axis. */
static int axis_reals(nrrd_header *h, char *v, double *out, char *why, size_t n)
{
  char *tok[NRRD_DIM_MAX + 1];
  if (axis_tokens(h, v, tok, why, n))
    return -1;
  for (int i = 0; i < h->dim; i++)
    if (parse_real(tok[i], &out[i]))
      return snprintf(why, n, "axis %d value is not a number", i), -1;
  return 0;
}

static int f_spacings(nrrd_header *h, char *v, char *why, size_t n)
{
  return axis_reals(h, v, h->spacing, why, n);
}

static int f_mins(nrrd_header *h, char *v, char *why, size_t n)
{
  return axis_reals(h, v, h->min, why, n);
}

static int f_maxs(nrrd_header *h, char *v, char *why, size_t n)
{
  return axis_reals(h, v, h->max, why, n);
}

static int f_centers(nrrd_header *h, char *v, char *why, size_t n)
{
  char *tok[NRRD_DIM_MAX + 1];
  if (axis_tokens(h, v, tok, why, n))
    return -1;
  for (int i = 0; i < h->dim; i++) {
    if (str_ieq(tok[i], "cell"))
      h->center[i] = NC_CELL;
    else if (str_ieq(tok[i], "node"))
      h->center[i] = NC_NODE;
    else if (str_ieq(tok[i], "???") || str_ieq(tok[i], "none"))
      h->center[i] = NC_UNKNOWN;
    else
      return snprintf(why, n, "axis %d centering must be cell, node, ??? or none", i), -1;
  }
  return 0;
}

static int f_kinds(nrrd_header *h, char *v, char *why, size_t n)
{
  char *tok[NRRD_DIM_MAX + 1];
  if (axis_tokens(h, v, tok, why, n))
    return -1;
  for (int i = 0; i < h->dim; i++) {
    h->kind[i] = NULL;
    if (str_ieq(tok[i], "???") || str_ieq(tok[i], "none"))
      continue;
    for (int k = 0; k < COUNT(kinds) && !h->kind[i]; k++)
      if (str_ieq(tok[i], kinds[k].name))
        h->kind[i] = &kinds[k];
    if (!h->kind[i])
      return snprintf(why, n, "axis %d has an unknown kind", i), -1;
  }
  return 0;
}

static int f_space(nrrd_header *h, char *v, char *why, size_t n)
{
  for (int i = 0; i < COUNT(spaces); i++)
    if (str_ieq(v, spaces[i].name))
      return h->space_dim = spaces[i].dim, 0;
  return snprintf(why, n, "unknown space"), -1;
}

static int f_space_dim(nrrd_header *h, char *v, char *why, size_t n)
{
  long long d;
  if (parse_int(v, &d) || d < 1 || d > NRRD_SPACE_DIM_MAX)
    return snprintf(why, n, "expected an integer 1..%d", NRRD_SPACE_DIM_MAX), -1;
  h->space_dim = (int)d;
  return 0;
}

static char *skip_ws(char *p)
{
  while (is_space((unsigned char)*p))
    p++;
  return p;
}

/* Parses "(x1,...,xd)" with d = space_dim at *cur, or "none" (returns 1). */
static int parse_vector(char **cur, int d, double *v)
{
  char *p = skip_ws(*cur);
  if (strncmp(p, "none", 4) == 0) {
    *cur = p + 4;
    return 1;
  }
  if (*p++ != '(')
    return -1;
  for (int k = 0; k < d; k++) {
    char *end;
    v[k] = strtod(p, &end);
    if (end == p)
      return -1;
    p = skip_ws(end);
    if (*p++ != (k + 1 < d ? ',' : ')'))
      return -1;
  }
  *cur = p;
  return 0;
}

static int f_directions(nrrd_header *h, char *v, char *why, size_t n)
{
  char *p = v;
  for (int i = 0; i < h->dim; i++) {
    int r = parse_vector(&p, h->space_dim, h->dir[i]);
    if (r < 0)
      return snprintf(why, n, "axis %d: expected none or a %d-vector (x,...)", i, h->space_dim), -1;
    h->has_dir[i] = (r == 0);
  }
  if (*skip_ws(p))
    return snprintf(why, n, "expected %d directions (one per axis)", h->dim), -1;
  return 0;
}

static int f_origin(nrrd_header *h, char *v, char *why, size_t n)
{
  char *p = v;
  int r = parse_vector(&p, h->space_dim, h->origin);
  if (r < 0 || *skip_ws(p))
    return snprintf(why, n, "expected none or a %d-vector (x,...)", h->space_dim), -1;
  int all_nan = 1; /* teem's encoding of an unknown origin */
  for (int k = 0; k < h->space_dim; k++)
    all_nan &= isnan(h->origin[k]) != 0;
  h->has_origin = (r == 0) && !all_nan;
  return 0;
}

static int f_byte_skip(nrrd_header *h, char *v, char *why, size_t n)
{
  if (parse_int(v, &h->byte_skip) || h->byte_skip < -1)
    return snprintf(why, n, "expected an integer >= -1"), -1;
  return 0;
}

static int f_line_skip(nrrd_header *h, char *v, char *why, size_t n)
{
  if (parse_int(v, &h->line_skip) || h->line_skip < 0)
    return snprintf(why, n, "expected an integer >= 0"), -1;
  return 0;
}

/* Single detached data file; the LIST and "format min max step" forms that
 * spread data over several files are rejected.  The name is kept as written
 * and resolved against the header's directory after parsing. */
static int f_data_file(nrrd_header *h, char *v, char *why, size_t n)
{
  char *copy = malloc(strlen(v) + 1);
  if (!copy)
    return snprintf(why, n, "out of memory"), -1;
  strcpy(copy, v);
  char *tok[5];
  int k = split(copy, tok, 4);
  int multi = (k >= 1 && strcmp(tok[0], "LIST") == 0) || (k >= 4 && strchr(tok[0], '%'));
  free(copy);
  if (multi)
    return snprintf(why, n, "multi-file data is not supported"), -1;
  if (!*v)
    return snprintf(why, n, "empty file name"), -1;
  h->data_file = malloc(strlen(v) + 1);
  if (!h->data_file)
    return snprintf(why, n, "out of memory"), -1;
  strcpy(h->data_file, v);
  return 0;
}

enum { NEED_NONE, NEED_DIM, NEED_SPACE };

typedef struct {
  const char *name;
  int id;      /* aliases share an id: a field may appear once */
  int needs;   /* field that must come first */
  field_fn fn;
} field_def;

static const field_def fields[] = {
  {"dimension", 0, NEED_NONE, f_dimension}, {"type", 1, NEED_NONE, f_type},
  {"encoding", 2, NEED_NONE, f_encoding}, {"endian", 3, NEED_NONE, f_endian},
  {"sizes", 4, NEED_DIM, f_sizes}, {"spacings", 5, NEED_DIM, f_spacings},
  {"axis mins", 6, NEED_DIM, f_mins}, {"axismins", 6, NEED_DIM, f_mins},
  {"axis maxs", 7, NEED_DIM, f_maxs}, {"axismaxs", 7, NEED_DIM, f_maxs},
  {"centers", 8, NEED_DIM, f_centers}, {"centerings", 8, NEED_DIM, f_centers},
  {"kinds", 9, NEED_DIM, f_kinds}, {"space", 10, NEED_NONE, f_space},
  {"space dimension", 10, NEED_NONE, f_space_dim},
  {"space directions", 11, NEED_SPACE, f_directions},
  {"space origin", 12, NEED_SPACE, f_origin},
  {"byte skip", 13, NEED_NONE, f_byte_skip}, {"byteskip", 13, NEED_NONE, f_byte_skip},
  {"line skip", 14, NEED_NONE, f_line_skip}, {"lineskip", 14, NEED_NONE, f_line_skip},
  {"data file", 15, NEED_NONE, f_data_file}, {"datafile", 15, NEED_NONE, f_data_file},
};

#define SEEN(h, id) (((h)->seen >> (id)) & 1u)

/* Handles one "name: value" line (NUL-terminated, mutable). */
static int parse_field(const nrrd_ctx *c, nrrd_header *h, char *line, int lineno)
{
  char buf[64], why[128];
  char *colon = strchr(line, ':');
  if (!colon)
    return nrrd_fail_file(c, "has a bad header line %d: '%s'", lineno, excerpt(line, buf, sizeof buf));
  if (colon[1] == '=')
    return 0; /* key/value pair */
  *colon = '\0';
  char *name = trim(line), *value = trim(colon + 1);
  for (int i = 0; i < COUNT(fields); i++) {
    const field_def *f = &fields[i];
    if (!str_ieq(name, f->name))
      continue;
    if (SEEN(h, f->id))
      return nrrd_fail_file(c, "has a repeated '%s' field", f->name);
    if (f->needs == NEED_DIM && !SEEN(h, 0))
      return nrrd_fail_file(c, "has '%s' before 'dimension'", f->name);
    if (f->needs == NEED_SPACE && !SEEN(h, 10))
      return nrrd_fail_file(c, "has '%s' before 'space' or 'space dimension'", f->name);
    if (f->fn(h, value, why, sizeof why))
      return nrrd_fail_file(c, "has a bad '%s' field '%s': %s", f->name,
                            excerpt(value, buf, sizeof buf), why);
    h->seen |= 1u << f->id;
    return 0;
  }
  return 0; /* a field the loader does not use */
}

static void header_init(nrrd_header *h)
{
  memset(h, 0, sizeof *h);
  for (int i = 0; i < NRRD_DIM_MAX; i++)
    h->spacing[i] = h->min[i] = h->max[i] = NAN;
}

/* Line 1 must be NRRD0001 .. NRRD0009. */
static int check_magic(const unsigned char *buf, size_t len)
{
  if (len < 8 || memcmp(buf, "NRRD000", 7) != 0 || buf[7] < '1' || buf[7] > '9')
    return -1;
  return (len == 8 || buf[8] == '\n' || buf[8] == '\r') ? 0 : -1;
}

size_t nrrd_header_count(const nrrd_header *h)
{
  size_t n = 1;
  for (int i = 0; i < h->dim; i++)
    n *= h->size[i];
  return n;
}

/* Cross-field rules, checked after the whole header is read. */
static int check_fields(const nrrd_ctx *c, nrrd_header *h)
{
  static const char *const required[] = {"dimension", "type", "encoding", NULL, "sizes"};
  for (int id = 0; id <= 4; id++)
    if (required[id] && !SEEN(h, id))
      return nrrd_fail_file(c, "has no '%s' field", required[id]);
  size_t tsize = nrrd_type_size(h->type);
  if (tsize > 1 && h->encoding != NE_ASCII && h->endian == NEND_UNSET)
    return nrrd_fail_file(c, "has no 'endian' field (needed for %s data)", nrrd_type_name(h->type));
  if (h->byte_skip == -1 && h->encoding != NE_RAW)
    return nrrd_fail_file(c, "has 'byte skip: -1', which needs raw encoding");
  size_t limit = SIZE_MAX / 8;
  size_t n = 1;
  for (int i = 0; i < h->dim; i++) {
    if (n > 0 && h->size[i] > limit / n) /* n == 0: an empty axis (allow_empty) */
      return nrrd_fail_file(c, "has sizes too large for memory");
    n *= h->size[i];
  }
  for (int i = 0; i < h->dim; i++)
    if (h->kind[i] && h->kind[i]->size && (size_t)h->kind[i]->size != h->size[i])
      return nrrd_fail_file(c, "has axis %d of kind '%s' with size %zu (the kind needs %d)", i,
                            h->kind[i]->name, h->size[i], h->kind[i]->size);
  return 0;
}

/* A header that claims far more samples than its data can hold fails here, before
 * anything is allocated for them (a few bytes claiming petabytes; the loaders call
 * this after their own checks of the header, before they allocate).  The bound is
 * generous - raw: a sample per type size, hex: per two digits, ascii: per two
 * characters, gzip: deflate's best ratio, 1032:1 - and applies only to claims of
 * more than 64 MiB, so smaller truncated files are reported by the decoder, which
 * counts what is there. */
int nrrd_check_data_size(const nrrd_ctx *c, const nrrd_header *h, size_t len)
{
  uint64_t avail = len - h->data_offset;
  if (h->data_file) {
    struct stat st;
    if (stat(h->data_file, &st) != 0 || !S_ISREG(st.st_mode))
      return 0; /* reading it reports the problem */
    avail = (uint64_t)st.st_size;
  }
  size_t tsize = nrrd_type_size(h->type), count = nrrd_header_count(h);
  if (count <= ((size_t)64 << 20) / 8)
    return 0;
  uint64_t most = h->encoding == NE_RAW ? avail / tsize
                : h->encoding == NE_HEX ? avail / 2 / tsize
                : h->encoding == NE_ASCII ? avail / 2 + 1
                : (avail / tsize + 1) * 1032;
  if (count > most)
    return nrrd_fail_file(c, "has truncated data: expected %zu values, but its %llu bytes of data hold "
                             "at most %llu", count, (unsigned long long)avail, (unsigned long long)most);
  return 0;
}

/* A detached data file name is relative to the header's directory. */
static int resolve_data_file(const nrrd_ctx *c, nrrd_header *h)
{
  const char *slash = strrchr(c->path, '/');
  if (!h->data_file || h->data_file[0] == '/' || !slash)
    return 0;
  size_t dlen = (size_t)(slash - c->path) + 1;
  char *full = malloc(dlen + strlen(h->data_file) + 1);
  if (!full)
    return nrrd_fail(c, "out of memory");
  memcpy(full, c->path, dlen);
  strcpy(full + dlen, h->data_file);
  free(h->data_file);
  h->data_file = full;
  return 0;
}

/* Handles one header line buf[0..n) (no newline); 1 at the blank line. */
static int header_line(const nrrd_ctx *c, nrrd_header *h, const unsigned char *p, size_t n, int lineno)
{
  if (n > 0 && p[n - 1] == '\r')
    n--;
  if (n == 0)
    return 1;
  if (memchr(p, '\0', n))
    return nrrd_fail_file(c, "has binary data in its header (line %d)", lineno);
  if (p[0] == '#')
    return 0;
  char *line = malloc(n + 1);
  if (!line)
    return nrrd_fail(c, "out of memory");
  memcpy(line, p, n);
  line[n] = '\0';
  int r = parse_field(c, h, line, lineno);
  free(line);
  return r;
}

int nrrd_parse_header(const nrrd_ctx *c, const unsigned char *buf, size_t len, nrrd_header *h)
{
  return nrrd_parse_header_opts(c, buf, len, h, 0);
}

int nrrd_parse_header_opts(const nrrd_ctx *c, const unsigned char *buf, size_t len, nrrd_header *h,
                           unsigned flags)
{
  header_init(h);
  h->allow_empty = (flags & NRRD_ALLOW_EMPTY) != 0;
  if (check_magic(buf, len))
    return nrrd_fail_file(c, "is not a NRRD file (no NRRD000x magic)");
  size_t pos = 0;
  h->data_offset = len;
  for (int lineno = 1; pos < len; lineno++) {
    const unsigned char *eol = memchr(buf + pos, '\n', len - pos);
    size_t end = eol ? (size_t)(eol - buf) : len;
    size_t next = eol ? end + 1 : len;
    int r = lineno == 1 ? 0 : header_line(c, h, buf + pos, end - pos, lineno);
    if (r < 0)
      return -1;
    pos = next;
    if (r == 1) {
      h->data_offset = next;
      break;
    }
  }
  if (check_fields(c, h))
    return -1;
  return resolve_data_file(c, h);
}

void nrrd_header_free(nrrd_header *h)
{
  free(h->data_file);
  h->data_file = NULL;
}
