/* seq.c - load a NRRD file as a Diderot dynamic sequence (input T{} and
 * load("f.nrrd")).
 *
 * As in the original Diderot runtime, a sequence file carries no space
 * information ("space dimension must be 0"): no "space", "space dimension",
 * "space directions" or "space origin" field.  Its layout is
 *   - scalar elements (ncomp == 1): a 1-D NRRD of N samples, or a 2-D one
 *     whose axis 0 has size 1;
 *   - ncomp > 1 values per element: a 2-D NRRD, axis 0 (fastest) of size
 *     ncomp, axis 1 of size N;
 * with any axis kinds, and N >= 0 (an empty sequence is valid, so the header
 * is parsed with NRRD_ALLOW_EMPTY).  The samples are element-major, exactly
 * the order of the file.
 *
 * Conversion to the element kind: real sequences decode every sample type to
 * dcc_real as images do.  Int sequences must be exact, which dcc_real (float)
 * cannot promise above 2^24, so the samples are decoded in the file's own type
 * (nrrd_read_data_native) and converted here: integers when within dcc_int's
 * range, float/double samples only when integral and within range.
 */
#include "nrrd_read.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#ifdef DCC_LONG_INT
#define SEQ_INT_BITS 64
#define SEQ_INT_MIN INT64_MIN
#define SEQ_INT_MAX INT64_MAX
#define SEQ_INT_LIMIT 9223372036854775808.0 /* 2^63 */
#else
#define SEQ_INT_BITS 32
#define SEQ_INT_MIN INT32_MIN
#define SEQ_INT_MAX INT32_MAX
#define SEQ_INT_LIMIT 2147483648.0 /* 2^31 */
#endif

/* ---- layout ---- */

/* Checks the header against the layout of a sequence of `ncomp`-value
 * elements; sets *n to the number of elements. */
static int seq_layout(const nrrd_ctx *c, const nrrd_header *h, int ncomp, size_t *n)
{
  if (h->space_dim)
    return nrrd_fail_file(c, "has space dimension %d, but a sequence must have none (no 'space', "
                          "'space dimension', 'space directions' or 'space origin' field)",
                          h->space_dim);
  if (ncomp == 1 && h->dim == 1) {
    *n = h->size[0];
  } else if (h->dim == 2) {
    if (h->size[0] != (size_t)ncomp)
      return nrrd_fail_file(c, "has %zu values per element (axis 0), expected %d", h->size[0],
                            ncomp);
    *n = h->size[1];
  } else if (ncomp == 1) {
    return nrrd_fail_file(c, "has dimension %d, expected 1 or 2 (a sequence of scalars)", h->dim);
  } else {
    return nrrd_fail_file(c, "has dimension %d, expected 2 (axis 0: the %d values of each "
                          "element, axis 1: the elements)", h->dim, ncomp);
  }
  if (*n > (size_t)UINT32_MAX - 1)
    return nrrd_fail_file(c, "has %zu elements, more than a sequence can hold (%lu)", *n,
                          (unsigned long)UINT32_MAX - 1);
  return 0;
}

/* ---- exact conversion to dcc_int ---- */

/* " component K" for multi-value elements, else "". */
static const char *component(char *buf, size_t len, size_t k, int ncomp)
{
  buf[0] = '\0';
  if (ncomp > 1)
    snprintf(buf, len, " component %zu", k % (size_t)ncomp);
  return buf;
}

static int out_of_range(const nrrd_ctx *c, const char *value, size_t k, int ncomp)
{
  char comp[48];
  return nrrd_fail_file(c, "has value %s at element %zu%s, outside the range of int (%d-bit)",
                        value, k / (size_t)ncomp, component(comp, sizeof comp, k, ncomp),
                        SEQ_INT_BITS);
}

static int from_signed(const nrrd_ctx *c, int64_t v, size_t k, int ncomp, dcc_int *out)
{
  if (v < SEQ_INT_MIN || v > SEQ_INT_MAX) {
    char buf[32];
    snprintf(buf, sizeof buf, "%lld", (long long)v);
    return out_of_range(c, buf, k, ncomp);
  }
  *out = (dcc_int)v;
  return 0;
}

static int from_unsigned(const nrrd_ctx *c, uint64_t v, size_t k, int ncomp, dcc_int *out)
{
  if (v > (uint64_t)SEQ_INT_MAX) {
    char buf[32];
    snprintf(buf, sizeof buf, "%llu", (unsigned long long)v);
    return out_of_range(c, buf, k, ncomp);
  }
  *out = (dcc_int)v;
  return 0;
}

/* digits: 9 for float samples, 17 for double (both print the value exactly). */
static int from_real(const nrrd_ctx *c, double v, int digits, size_t k, int ncomp, dcc_int *out)
{
  char buf[64], comp[48];
  if (!isfinite(v) || v != floor(v)) {
    snprintf(buf, sizeof buf, "%.*g", digits, v);
    return nrrd_fail_file(c, "has non-integer value %s at element %zu%s (an int sequence needs "
                          "integral values)", buf, k / (size_t)ncomp,
                          component(comp, sizeof comp, k, ncomp));
  }
  if (v < -SEQ_INT_LIMIT || v >= SEQ_INT_LIMIT) {
    snprintf(buf, sizeof buf, "%.*g", digits, v);
    return out_of_range(c, buf, k, ncomp);
  }
  *out = (dcc_int)v;
  return 0;
}

/* Converts count native samples of type t at src to dcc_int. */
static int convert_ints(const nrrd_ctx *c, nrrd_type t, const unsigned char *src, size_t count,
                        int ncomp, dcc_int *out)
{
  size_t sz = nrrd_type_size(t);
  for (size_t k = 0; k < count; k++) {
    const unsigned char *p = src + k * sz;
    int r = 0;
    switch (t) {
    case NT_INT8: { int8_t v; memcpy(&v, p, sizeof v); r = from_signed(c, v, k, ncomp, &out[k]); break; }
    case NT_UINT8: { uint8_t v; memcpy(&v, p, sizeof v); r = from_unsigned(c, v, k, ncomp, &out[k]); break; }
    case NT_INT16: { int16_t v; memcpy(&v, p, sizeof v); r = from_signed(c, v, k, ncomp, &out[k]); break; }
    case NT_UINT16: { uint16_t v; memcpy(&v, p, sizeof v); r = from_unsigned(c, v, k, ncomp, &out[k]); break; }
    case NT_INT32: { int32_t v; memcpy(&v, p, sizeof v); r = from_signed(c, v, k, ncomp, &out[k]); break; }
    case NT_UINT32: { uint32_t v; memcpy(&v, p, sizeof v); r = from_unsigned(c, v, k, ncomp, &out[k]); break; }
    case NT_INT64: { int64_t v; memcpy(&v, p, sizeof v); r = from_signed(c, v, k, ncomp, &out[k]); break; }
    case NT_UINT64: { uint64_t v; memcpy(&v, p, sizeof v); r = from_unsigned(c, v, k, ncomp, &out[k]); break; }
    case NT_FLOAT: { float v; memcpy(&v, p, sizeof v); r = from_real(c, v, 9, k, ncomp, &out[k]); break; }
    case NT_DOUBLE: { double v; memcpy(&v, p, sizeof v); r = from_real(c, v, 17, k, ncomp, &out[k]); break; }
    }
    if (r)
      return -1;
  }
  return 0;
}

/* ---- loading ---- */

static int load_parsed(const nrrd_ctx *c, const nrrd_header *h, const unsigned char *file,
                       size_t len, int ncomp, int kind, dcc_seq *s)
{
  size_t n = 0;
  if (seq_layout(c, h, ncomp, &n))
    return -1;
  size_t count = n * (size_t)ncomp; /* the header's sample count, at most SIZE_MAX / 8 */
  size_t esize = kind == DCC_SEQ_INT ? sizeof(dcc_int) : sizeof(dcc_real);
  if (nrrd_check_data_size(c, h, len))
    return -1;
  void *data = malloc(count ? count * esize : 1); /* an empty file is still read and checked */
  if (!data)
    return nrrd_fail_file(c, "is too large to load (%zu values)", count);
  int r;
  if (kind == DCC_SEQ_REAL) {
    r = nrrd_read_data(c, h, file, len, count, data);
  } else {
    size_t tsize = nrrd_type_size(h->type);
    unsigned char *raw = malloc(count ? count * tsize : 1);
    if (!raw)
      r = nrrd_fail_file(c, "is too large to load (%zu values)", count);
    else
      r = nrrd_read_data_native(c, h, file, len, count, raw);
    if (r == 0)
      r = convert_ints(c, h->type, raw, count, ncomp, data);
    free(raw);
  }
  if (r != 0 || count == 0) {
    free(data);
    data = NULL;
  }
  if (r == 0) {
    s->n = (uint32_t)n;
    s->ncomp = ncomp;
    s->kind = kind;
    s->data = data;
  }
  return r;
}

int dcc_seq_load(dcc_seq *s, const char *input_name, const char *path, int ncomp, int kind,
                 char *err, size_t errlen)
{
  nrrd_ctx c = {input_name, path, err, errlen};
  memset(s, 0, sizeof *s);
  if (err && errlen)
    err[0] = '\0';
  if (!path)
    return nrrd_fail(&c, "no file given for the sequence");
  if (ncomp < 1 || (kind != DCC_SEQ_REAL && kind != DCC_SEQ_INT))
    return nrrd_fail(&c, "cannot load '%s' as a sequence of kind %d with %d values per element",
                     path, kind, ncomp);
  unsigned char *file = NULL;
  size_t len = 0;
  int r = strcmp(path, "-") == 0 ? nrrd_read_stdin(&c, &file, &len)
                                 : nrrd_read_file(&c, path, 0, &file, &len);
  if (r)
    return -1;
  nrrd_header h;
  r = nrrd_parse_header_opts(&c, file, len, &h, NRRD_ALLOW_EMPTY);
  if (r == 0)
    r = load_parsed(&c, &h, file, len, ncomp, kind, s);
  nrrd_header_free(&h);
  free(file);
  if (r != 0)
    dcc_seq_free(s);
  return r;
}

void dcc_seq_free(dcc_seq *s)
{
  if (!s)
    return;
  free(s->data);
  memset(s, 0, sizeof *s);
}

int dcc_seq_from_memory(dcc_seq *s, const char *input_name, uint32_t n, int ncomp, int kind,
                        const void *data, char *err, size_t errlen)
{
  nrrd_ctx c = {input_name, NULL, err, errlen};
  memset(s, 0, sizeof *s);
  if (err && errlen)
    err[0] = '\0';
  if (ncomp < 1 || (kind != DCC_SEQ_REAL && kind != DCC_SEQ_INT))
    return nrrd_fail(&c, "cannot make a sequence of kind %d with %d values per element", kind, ncomp);
  if (n == UINT32_MAX)
    return nrrd_fail(&c, "the sequence has too many elements (%u)", n);
  size_t esize = kind == DCC_SEQ_INT ? sizeof(dcc_int) : sizeof(dcc_real);
  size_t count = (size_t)n * (size_t)ncomp;
  if (count) {
    s->data = malloc(count * esize);
    if (!s->data)
      return nrrd_fail(&c, "the sequence is too large to copy (%zu values)", count);
    memcpy(s->data, data, count * esize);
  }
  s->n = n;
  s->ncomp = ncomp;
  s->kind = kind;
  return 0;
}
