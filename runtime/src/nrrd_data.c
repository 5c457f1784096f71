/* nrrd_data.c - read the samples a NRRD header describes, as dcc_real (or,
 * for nrrd_read_data_native, as the file's own sample type).
 *
 * Order of operations (as in teem): the data source is the rest of the
 * header file after the blank line, or the detached data file; "line skip"
 * lines are skipped first; then "byte skip" bytes - in the file for raw,
 * hex and ascii data, in the decompressed stream for gzip.  Byte skip -1
 * (raw only) means the data are the last bytes of the file.  Every read is
 * bounded by the buffer it was given: a short source is reported as
 * "truncated data", never read past.
 */
#define _POSIX_C_SOURCE 200809L
#include "nrrd_read.h"

#include <errno.h>
#include <sys/stat.h>
#include <limits.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define ZLIB_CONST
#include <zlib.h>

/* ---- files ---- */

/* Reads all of f into a malloc'd buffer (sized by fstat for regular files). */
static unsigned char *slurp(FILE *f, size_t *len)
{
  struct stat st;
  size_t cap = 1 << 16, n = 0;
  if (fstat(fileno(f), &st) == 0 && S_ISREG(st.st_mode) && (uintmax_t)st.st_size < SIZE_MAX - 1)
    cap = (size_t)st.st_size + 1; /* + 1: end of file is seen without growing */
  unsigned char *buf = malloc(cap);
  while (buf) {
    n += fread(buf + n, 1, cap - n, f);
    if (n < cap || ferror(f))
      break;
    unsigned char *bigger = cap <= SIZE_MAX / 2 ? realloc(buf, cap * 2) : NULL;
    if (!bigger)
      free(buf);
    buf = bigger;
    cap *= 2;
  }
  *len = n;
  return buf;
}

int nrrd_read_stdin(const nrrd_ctx *c, unsigned char **bytes, size_t *len)
{
  unsigned char *buf = slurp(stdin, len);
  if (!buf)
    return nrrd_fail(c, "cannot read standard input: out of memory");
  if (ferror(stdin)) {
    int saved = errno;
    free(buf);
    return nrrd_fail(c, "cannot read standard input: %s", strerror(saved));
  }
  *bytes = buf;
  return 0;
}

int nrrd_read_file(const nrrd_ctx *c, const char *path, int data, unsigned char **bytes, size_t *len)
{
  const char *what = data ? "data file " : "";
  FILE *f = fopen(path, "rb");
  if (!f && data)
    return nrrd_fail(c, "cannot open data file '%s' of '%s': %s", path, c->path, strerror(errno));
  if (!f)
    return nrrd_fail(c, "cannot open '%s': %s", path, strerror(errno));
  unsigned char *buf = slurp(f, len);
  int bad = buf && ferror(f);
  int saved = errno;
  fclose(f);
  if (!buf)
    return nrrd_fail(c, "cannot read %s'%s': out of memory", what, path);
  if (bad) {
    free(buf);
    return nrrd_fail(c, "cannot read %s'%s': %s", what, path, strerror(saved));
  }
  *bytes = buf;
  return 0;
}

/* ---- sample decoding ---- */

/* The sz-byte unsigned integer at p in the file's byte order. */
static inline uint64_t load_bits(const unsigned char *p, size_t sz, int big)
{
  uint64_t bits = 0;
  for (size_t k = 0; k < sz; k++)
    bits = (bits << 8) | p[big ? k : sz - 1 - k];
  return bits;
}

/* Reinterprets the bits as the sample type (two's complement / IEEE 754). */
#define DECODE_LOOP(UT, T)                                   \
  for (size_t i = 0; i < count; i++) {                       \
    UT u = (UT)load_bits(src + i * sizeof(UT), sizeof(UT), big); \
    T v;                                                     \
    memcpy(&v, &u, sizeof v);                                \
    out[i] = (dcc_real)v;                                    \
  }                                                          \
  break

static void decode_binary(const unsigned char *src, size_t count, nrrd_type type, int big,
                          dcc_real *out)
{
  switch (type) {
  case NT_INT8: DECODE_LOOP(uint8_t, int8_t);
  case NT_UINT8: DECODE_LOOP(uint8_t, uint8_t);
  case NT_INT16: DECODE_LOOP(uint16_t, int16_t);
  case NT_UINT16: DECODE_LOOP(uint16_t, uint16_t);
  case NT_INT32: DECODE_LOOP(uint32_t, int32_t);
  case NT_UINT32: DECODE_LOOP(uint32_t, uint32_t);
  case NT_INT64: DECODE_LOOP(uint64_t, int64_t);
  case NT_UINT64: DECODE_LOOP(uint64_t, uint64_t);
  case NT_FLOAT: DECODE_LOOP(uint32_t, float);
  case NT_DOUBLE: DECODE_LOOP(uint64_t, double);
  }
}

/* Native samples: the bytes of each sample in host order. */
static void decode_native(const unsigned char *src, size_t count, size_t sz, int big, void *out)
{
  const uint16_t one = 1;
  int host_big = *(const unsigned char *)&one == 0;
  unsigned char *dst = out;
  if (count == 0)
    return;
  if (sz == 1 || big == host_big) {
    memcpy(dst, src, count * sz);
    return;
  }
  for (size_t i = 0; i < count; i++)
    for (size_t k = 0; k < sz; k++)
      dst[i * sz + k] = src[i * sz + sz - 1 - k];
}

static int truncated(const nrrd_ctx *c, size_t expected, size_t got)
{
  return nrrd_fail_file(c, "has truncated data: expected %zu values, got %zu", expected, got);
}

/* ---- encodings: each decodes `count` samples from src[0..n) ---- */

typedef struct {
  const nrrd_ctx *c;
  const nrrd_header *h;
  size_t count;
  void *out;   /* dcc_real[count], or with `native` count samples of the header's type */
  int native;
} decode_job;

/* Decodes the job's samples from the binary bytes at src. */
static void decode(const decode_job *j, const unsigned char *src)
{
  int big = j->h->endian == NEND_BIG;
  if (j->native)
    decode_native(src, j->count, nrrd_type_size(j->h->type), big, j->out);
  else
    decode_binary(src, j->count, j->h->type, big, j->out);
}

static int skip_bytes(const decode_job *j, const unsigned char **src, size_t *n)
{
  if ((unsigned long long)j->h->byte_skip > *n)
    return truncated(j->c, j->count, 0);
  *src += j->h->byte_skip;
  *n -= (size_t)j->h->byte_skip;
  return 0;
}

static int read_raw(const decode_job *j, const unsigned char *src, size_t n)
{
  size_t tsize = nrrd_type_size(j->h->type), need = j->count * tsize;
  if (j->h->byte_skip == -1) {
    if (n >= need)
      src += n - need, n = need;
  } else if (skip_bytes(j, &src, &n)) {
    return -1;
  }
  if (n < need)
    return truncated(j->c, j->count, n / tsize);
  decode(j, src);
  return 0;
}

static int hex_digit(int ch)
{
  if (ch >= '0' && ch <= '9')
    return ch - '0';
  if (ch >= 'a' && ch <= 'f')
    return ch - 'a' + 10;
  if (ch >= 'A' && ch <= 'F')
    return ch - 'A' + 10;
  return -1;
}

static int is_blank(int ch) { return ch == ' ' || ch == '\t' || ch == '\n' || ch == '\r' || ch == '\v' || ch == '\f'; }

/* Hex: two digits per byte, whitespace between bytes ignored. */
static int read_hex(const decode_job *j, const unsigned char *src, size_t n)
{
  if (skip_bytes(j, &src, &n))
    return -1;
  size_t tsize = nrrd_type_size(j->h->type), need = j->count * tsize, got = 0;
  unsigned char *bytes = malloc(need ? need : 1);
  if (!bytes)
    return nrrd_fail(j->c, "out of memory reading '%s'", j->c->path);
  int half = -1;
  for (size_t i = 0; i < n && got < need; i++) {
    if (is_blank(src[i]))
      continue;
    int d = hex_digit(src[i]);
    if (d < 0) {
      free(bytes);
      return nrrd_fail_file(j->c, "has a bad hex digit at data byte %zu", i);
    }
    if (half < 0)
      half = d;
    else
      bytes[got++] = (unsigned char)(half * 16 + d), half = -1;
  }
  if (got < need) {
    free(bytes);
    return truncated(j->c, j->count, got / tsize);
  }
  decode(j, bytes);
  free(bytes);
  return 0;
}

static int is_signed_int(nrrd_type t)
{
  return t == NT_INT8 || t == NT_INT16 || t == NT_INT32 || t == NT_INT64;
}

/* Ranges of the integer types, as magnitudes: [-neg_max, pos_max]. */
static void int_range(nrrd_type t, uint64_t *neg_max, uint64_t *pos_max)
{
  static const uint64_t pos[] = {INT8_MAX, UINT8_MAX, INT16_MAX, UINT16_MAX, INT32_MAX,
                                 UINT32_MAX, INT64_MAX, UINT64_MAX};
  *pos_max = pos[t];
  *neg_max = is_signed_int(t) ? pos[t] + 1 : 0;
}

/* Parses an ascii integer sample tok of integer type t exactly: a decimal
 * integer, or failing that a number (strtod) with an integral value.  Sets
 * *neg and the magnitude *mag; returns 0, -1 (not a number), -2 (not an
 * integer) or -3 (out of the type's range). */
static int parse_ascii_int(const char *tok, nrrd_type t, int *neg, uint64_t *mag)
{
  char *end;
  const char *p = tok + (tok[0] == '+' || tok[0] == '-');
  *neg = tok[0] == '-';
  int r = 0;
  if (*p >= '0' && *p <= '9') {
    errno = 0;
    unsigned long long v = strtoull(p, &end, 10);
    if (*end == '\0') {
      if (errno == ERANGE)
        return -3;
      *mag = v;
      r = 1;
    }
  }
  if (!r) {
    double v = strtod(tok, &end);
    if (end == tok || *end)
      return -1;
    if (!isfinite(v) || v != floor(v))
      return -2;
    if (fabs(v) >= 18446744073709551616.0) /* 2^64 */
      return -3;
    *mag = (uint64_t)fabs(v);
  }
  if (*mag == 0)
    *neg = 0; /* -0 */
  uint64_t neg_max, pos_max;
  int_range(t, &neg_max, &pos_max);
  return *mag > (*neg ? neg_max : pos_max) ? -3 : 0;
}

/* Stores ascii value number `i` (text tok) into the job's output. */
static int store_ascii(const decode_job *j, size_t i, const char *tok)
{
  nrrd_type t = j->h->type;
  if (!j->native || t == NT_FLOAT || t == NT_DOUBLE) {
    char *end;
    double v = strtod(tok, &end);
    if (end == tok || *end)
      return nrrd_fail_file(j->c, "has a bad ascii value at value %zu", i);
    if (!j->native)
      ((dcc_real *)j->out)[i] = (dcc_real)v;
    else if (t == NT_FLOAT)
      ((float *)j->out)[i] = (float)v;
    else
      ((double *)j->out)[i] = v;
    return 0;
  }
  int neg;
  uint64_t mag;
  int r = parse_ascii_int(tok, t, &neg, &mag);
  if (r == -1)
    return nrrd_fail_file(j->c, "has a bad ascii value at value %zu", i);
  if (r == -2)
    return nrrd_fail_file(j->c, "has ascii value %zu '%s' that is not an integer (type %s)", i, tok,
                          nrrd_type_name(t));
  if (r == -3)
    return nrrd_fail_file(j->c, "has ascii value %zu '%s' out of range for type %s", i, tok,
                          nrrd_type_name(t));
  unsigned char *dst = (unsigned char *)j->out + i * nrrd_type_size(t);
  if (is_signed_int(t)) { /* signed: mag <= -INT_MIN of the type, so no overflow */
    int64_t v = neg ? -(int64_t)(mag - 1) - 1 : (int64_t)mag;
    int8_t v8 = (int8_t)v;
    int16_t v16 = (int16_t)v;
    int32_t v32 = (int32_t)v;
    memcpy(dst, t == NT_INT8 ? (void *)&v8 : t == NT_INT16 ? (void *)&v16
                : t == NT_INT32 ? (void *)&v32 : (void *)&v, nrrd_type_size(t));
  } else { /* unsigned: neg only for -0, so mag is the value */
    uint8_t v8 = (uint8_t)mag;
    uint16_t v16 = (uint16_t)mag;
    uint32_t v32 = (uint32_t)mag;
    memcpy(dst, t == NT_UINT8 ? (void *)&v8 : t == NT_UINT16 ? (void *)&v16
                : t == NT_UINT32 ? (void *)&v32 : (void *)&mag, nrrd_type_size(t));
  }
  return 0;
}

/* Ascii: numbers separated by whitespace or commas, parsed with strtod
 * (integer types in native mode: exactly, see store_ascii). */
static int read_ascii(const decode_job *j, const unsigned char *src, size_t n)
{
  if (skip_bytes(j, &src, &n))
    return -1;
  size_t i = 0, got = 0;
  while (got < j->count) {
    while (i < n && (is_blank(src[i]) || src[i] == ','))
      i++;
    if (i == n)
      return truncated(j->c, j->count, got);
    char tok[128];
    size_t k = 0;
    while (i < n && !is_blank(src[i]) && src[i] != ',' && k + 1 < sizeof tok)
      tok[k++] = (char)src[i++];
    tok[k] = '\0';
    if (i < n && !is_blank(src[i]) && src[i] != ',')
      return nrrd_fail_file(j->c, "has a bad ascii value at value %zu", got);
    if (store_ascii(j, got, tok))
      return -1;
    got++;
  }
  return 0;
}

/* Inflates gzip (or zlib, or concatenated gzip members) from src[0..n)
 * into dst[0..need); *got is the number of bytes produced. */
static int gunzip(const decode_job *j, const unsigned char *src, size_t n, unsigned char *dst,
                  size_t need, size_t *got)
{
  z_stream zs;
  memset(&zs, 0, sizeof zs);
  if (inflateInit2(&zs, 15 + 32) != Z_OK)
    return nrrd_fail(j->c, "cannot start zlib for '%s'", j->c->path);
  size_t in = 0, out = 0;
  int r = Z_OK;
  while (out < need) {
    if (zs.avail_in == 0) {
      if (in == n)
        break;
      size_t chunk = n - in < UINT_MAX ? n - in : UINT_MAX;
      zs.next_in = src + in, zs.avail_in = (uInt)chunk, in += chunk;
    }
    size_t room = need - out < UINT_MAX ? need - out : UINT_MAX;
    zs.next_out = dst + out, zs.avail_out = (uInt)room;
    r = inflate(&zs, Z_NO_FLUSH);
    out += room - zs.avail_out;
    if (r == Z_STREAM_END && (zs.avail_in > 0 || in < n))
      r = inflateReset(&zs); /* another gzip member follows */
    else if (r == Z_STREAM_END)
      break;
    if (r == Z_BUF_ERROR && zs.avail_in == 0)
      r = Z_OK;
    if (r != Z_OK)
      break;
  }
  inflateEnd(&zs);
  *got = out;
  if (r != Z_OK && r != Z_STREAM_END && out < need)
    return nrrd_fail_file(j->c, "has corrupt gzip data (%s)", zs.msg ? zs.msg : zError(r));
  return 0;
}

static int read_gzip(const decode_job *j, const unsigned char *src, size_t n)
{
  size_t tsize = nrrd_type_size(j->h->type);
  size_t skip = (size_t)j->h->byte_skip, need = j->count * tsize;
  if (skip > SIZE_MAX - need)
    return nrrd_fail_file(j->c, "has a 'byte skip' too large");
  unsigned char *bytes = malloc(skip + need ? skip + need : 1);
  if (!bytes)
    return nrrd_fail(j->c, "out of memory reading '%s'", j->c->path);
  size_t got = 0;
  int r = gunzip(j, src, n, bytes, skip + need, &got);
  if (r == 0 && got < skip + need)
    r = truncated(j->c, j->count, got > skip ? (got - skip) / tsize : 0);
  if (r == 0)
    decode(j, bytes + skip);
  free(bytes);
  return r;
}

/* Skips "line skip" lines at the start of the data source. */
static int skip_lines(const decode_job *j, const unsigned char **src, size_t *n)
{
  for (long long k = 0; k < j->h->line_skip; k++) {
    const unsigned char *eol = memchr(*src, '\n', *n);
    if (!eol)
      return nrrd_fail_file(j->c, "has fewer data lines than 'line skip: %lld'", j->h->line_skip);
    *n -= (size_t)(eol + 1 - *src);
    *src = eol + 1;
  }
  return 0;
}

static int read_data(const nrrd_ctx *c, const nrrd_header *h, const unsigned char *file,
                     size_t len, size_t count, void *out, int native)
{
  nrrd_ctx dc = *c;   /* messages about the data name the file that holds it */
  unsigned char *detached = NULL;
  const unsigned char *src = file + h->data_offset;
  size_t n = len - h->data_offset;
  if (h->data_file) {
    if (nrrd_read_file(c, h->data_file, 1, &detached, &n))
      return -1;
    src = detached;
    dc.path = h->data_file;
  }
  decode_job j = {&dc, h, count, out, native};
  int r = skip_lines(&j, &src, &n);
  if (r == 0) {
    switch (h->encoding) {
    case NE_RAW: r = read_raw(&j, src, n); break;
    case NE_HEX: r = read_hex(&j, src, n); break;
    case NE_ASCII: r = read_ascii(&j, src, n); break;
    case NE_GZIP: r = read_gzip(&j, src, n); break;
    }
  }
  free(detached);
  return r;
}

int nrrd_read_data(const nrrd_ctx *c, const nrrd_header *h, const unsigned char *file,
                   size_t len, size_t count, dcc_real *out)
{
  return read_data(c, h, file, len, count, out, 0);
}

int nrrd_read_data_native(const nrrd_ctx *c, const nrrd_header *h, const unsigned char *file,
                          size_t len, size_t count, void *out)
{
  return read_data(c, h, file, len, count, out, 1);
}
