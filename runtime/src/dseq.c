/* dseq.c - dynamic sequences as values: the immutable sequences a program
 * makes (`@`, literals used as T[], comprehensions), allocated per context and
 * collected by the world (dcc/world.h, "dynamic sequences as values"), and the
 * two files of a dynamic-sequence output. */
#define _POSIX_C_SOURCE 200809L
#include "dcc/runtime.h"
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

const dcc_seq dcc_seq_empty = {0, 1, DCC_SEQ_REAL, NULL, 0};

/* A heap sequence: header, then its data, in one allocation; `next` chains the
 * sequences of one context.
 *
 * Appending (s @ e, and s @ t) is amortized O(1) without changing value semantics: an append
 * makes a buffer (SEQ_BUF) with room to grow, holding its first `used` elements;
 * appending to a sequence whose n elements are the first n of a buffer writes the
 * new element in place when n == used (no other sequence has seen position n) and
 * there is room, and returns a view (SEQ_VIEW: a header of n + 1 elements on the
 * same data); otherwise it copies into a new buffer.  Every sequence still sees
 * exactly its elements: a buffer's first `used` elements are never written again.
 * `used` is claimed with a compare-and-swap (strands on two workers may append to
 * one shared sequence).  A marked view keeps its buffer. */
typedef struct seq_obj {
  dcc_seq s;
  struct seq_obj *next;
  uint32_t cap;       /* SEQ_OWN (a comprehension's accumulator) or SEQ_BUF: room for cap elements */
  _Atomic uint32_t used; /* SEQ_BUF: elements written to data */
  struct seq_obj *buf;   /* SEQ_VIEW: the buffer whose data this sequence shares */
} seq_obj;

#define SEQ_HEAP 1u   /* dcc_seq.gc: owned by a heap */
#define SEQ_MARK 2u   /* reachable (during a collection) */
#define SEQ_OWN 4u    /* data is a separate allocation (dcc_seq_push) */
#define SEQ_BUF 8u    /* data (inline) has room for cap elements, `used` written */
#define SEQ_VIEW 16u  /* data is buf's */

static size_t esize(int kind) { return kind == DCC_SEQ_INT ? sizeof(dcc_int) : sizeof(dcc_real); }

/* n elements with room for cap >= n (a buffer when cap > 0), or NULL (and an error
 * when too large or out of memory) */
static seq_obj *obj_alloc(dcc_ctx *X, uint64_t n, uint64_t cap, int ncomp, int kind)
{
  if (n == 0)
    return NULL;
  if (n >= UINT32_MAX) {
    dcc_fail(X, "a sequence would have %llu elements (at most %u)", (unsigned long long)n, UINT32_MAX - 1);
    return NULL;
  }
  uint64_t room = cap > n ? cap : n;
  if (room >= UINT32_MAX)
    room = UINT32_MAX - 1;
  seq_obj *o = malloc(sizeof *o + (size_t)room * (size_t)ncomp * esize(kind));
  if (!o) {
    dcc_fail(X, "out of memory for a sequence of %llu elements", (unsigned long long)room);
    return NULL;
  }
  o->s.n = (uint32_t)n;
  o->s.ncomp = ncomp;
  o->s.kind = kind;
  o->s.data = (void *)(o + 1);
  o->s.gc = SEQ_HEAP | (cap ? SEQ_BUF : 0u);
  o->cap = (uint32_t)room;
  atomic_init(&o->used, (uint32_t)n);
  o->buf = NULL;
  o->next = X->seq_heap;
  X->seq_heap = o;
  return o;
}

/* room for n elements, or the empty sequence (and an error) when too large or out of memory */
static dcc_seq *seq_alloc(dcc_ctx *X, uint64_t n, int ncomp, int kind)
{
  seq_obj *o = obj_alloc(X, n, 0, ncomp, kind);
  return o ? &o->s : NULL;
}

static const dcc_seq *or_empty(const dcc_seq *s) { return s ? s : &dcc_seq_empty; }

const dcc_seq *dcc_seq_make(dcc_ctx *X, uint32_t n, int ncomp, int kind, const void *data)
{
  dcc_seq *s = seq_alloc(X, n, ncomp, kind);
  if (s)
    memcpy(s->data, data, (size_t)n * (size_t)ncomp * esize(kind));
  return or_empty(s);
}

static uint32_t len(const dcc_seq *s) { return s ? s->n : 0; }

/* s followed by the count elements at src (count >= 1): in place when s is the
 * longest sequence of its buffer and there is room (a view of the buffer), else a
 * new buffer with room for half as many again (at least 8 more) */
static const dcc_seq *extend(dcc_ctx *X, const dcc_seq *s, const void *src, uint32_t count, int ncomp, int kind)
{
  uint32_t n = len(s);
  size_t es = (size_t)ncomp * esize(kind);
  uint64_t total = (uint64_t)n + count;
  if (n && (s->gc & (SEQ_BUF | SEQ_VIEW))) {
    seq_obj *b = (s->gc & SEQ_VIEW) ? ((const seq_obj *)(const void *)s)->buf : (seq_obj *)(void *)s;
    uint32_t expect = n;
    if (total <= b->cap && atomic_compare_exchange_strong(&b->used, &expect, (uint32_t)total)) {
      /* positions n .. total-1 are this call's: write them, and return a view */
      memcpy((char *)b->s.data + (size_t)n * es, src, (size_t)count * es);
      seq_obj *v = malloc(sizeof *v);
      if (!v) {
        dcc_fail(X, "out of memory for a sequence");
        return or_empty(NULL);
      }
      v->s = (dcc_seq){(uint32_t)total, ncomp, kind, b->s.data, SEQ_HEAP | SEQ_VIEW};
      v->cap = 0;
      atomic_init(&v->used, 0);
      v->buf = b;
      v->next = X->seq_heap;
      X->seq_heap = v;
      return &v->s;
    }
  }
  seq_obj *r = obj_alloc(X, total, total + (total / 2 > 8 ? total / 2 : 8), ncomp, kind);
  if (!r)
    return or_empty(NULL);
  if (n)
    memcpy(r->s.data, s->data, (size_t)n * es);
  memcpy((char *)r->s.data + (size_t)n * es, src, (size_t)count * es);
  return &r->s;
}

const dcc_seq *dcc_seq_append(dcc_ctx *X, const dcc_seq *s, const void *elem, int ncomp, int kind)
{
  return extend(X, s, elem, 1, ncomp, kind);
}

const dcc_seq *dcc_seq_prepend(dcc_ctx *X, const void *elem, const dcc_seq *s, int ncomp, int kind)
{
  uint32_t n = len(s);
  size_t es = (size_t)ncomp * esize(kind);
  dcc_seq *r = seq_alloc(X, (uint64_t)n + 1, ncomp, kind);
  if (!r)
    return or_empty(NULL);
  memcpy(r->data, elem, es);
  if (n)
    memcpy((char *)r->data + es, s->data, (size_t)n * es);
  return r;
}

const dcc_seq *dcc_seq_concat(dcc_ctx *X, const dcc_seq *a, const dcc_seq *b, int ncomp, int kind)
{
  uint32_t na = len(a), nb = len(b);
  if (nb == 0)
    return or_empty(a); /* immutable: the operand itself is the result */
  if (na == 0)
    return b;
  return extend(X, a, b->data, nb, ncomp, kind);   /* b's elements are never overwritten */
}

const dcc_seq *dcc_seq_push(dcc_ctx *X, const dcc_seq *acc, const void *elem, int ncomp, int kind)
{
  size_t es = (size_t)ncomp * esize(kind);
  seq_obj *o;
  if (acc && (acc->gc & SEQ_OWN)) {
    o = (seq_obj *)(void *)acc;
  } else { /* the first element: a new accumulator (acc is the empty sequence) */
    o = malloc(sizeof *o);
    if (!o) {
      dcc_fail(X, "out of memory for a sequence");
      return &dcc_seq_empty;
    }
    o->s = (dcc_seq){0, ncomp, kind, NULL, SEQ_HEAP | SEQ_OWN};
    o->cap = 0;
    atomic_init(&o->used, 0);
    o->buf = NULL;
    o->next = X->seq_heap;
    X->seq_heap = o;
  }
  if (o->s.n == o->cap) {
    if (o->cap >= UINT32_MAX / 2) {
      dcc_fail(X, "a sequence would have more than %u elements", o->cap);
      return &o->s;
    }
    uint32_t cap = o->cap ? 2 * o->cap : 8;
    void *d = realloc(o->s.data, (size_t)cap * es);
    if (!d) {
      dcc_fail(X, "out of memory for a sequence of %u elements", cap);
      return &o->s;
    }
    o->s.data = d, o->cap = cap;
  }
  memcpy((char *)o->s.data + (size_t)o->s.n * es, elem, es);
  o->s.n++;
  return &o->s;
}

/* ---- collection (the world calls these; dcc_world_collect is in world.c) ---- */

void dcc_seq_mark(const dcc_seq *s)
{
  if (s && (s->gc & SEQ_HEAP)) {
    ((dcc_seq *)s)->gc |= SEQ_MARK;
    if (s->gc & SEQ_VIEW)
      ((const seq_obj *)(const void *)s)->buf->s.gc |= SEQ_MARK;
  }
}

/* Frees the unmarked sequences of a context's list and unmarks the others;
 * returns how many are left. */
uint64_t dcc_seq_sweep(void **heap)
{
  uint64_t kept = 0;
  seq_obj **link = (seq_obj **)heap;
  while (*link) {
    seq_obj *o = *link;
    if (o->s.gc & SEQ_MARK) {
      o->s.gc &= ~SEQ_MARK;
      kept++;
      link = &o->next;
    } else {
      *link = o->next;
      if (o->s.gc & SEQ_OWN)
        free(o->s.data);
      free(o);
    }
  }
  return kept;
}

uint64_t dcc_seq_heap_count(void *heap)
{
  uint64_t n = 0;
  for (seq_obj *o = heap; o; o = o->next)
    n++;
  return n;
}

void dcc_seq_heap_free(void **heap)
{
  seq_obj *o = *heap;
  while (o) {
    seq_obj *next = o->next;
    if (o->s.gc & SEQ_OWN)
      free(o->s.data);
    free(o);
    o = next;
  }
  *heap = NULL;
}

/* ---- outputs ---- */

static int write_data(const char *path, const dcc_seq *const *seqs, uint32_t nseq, uint64_t total,
                      int ncomp, const char *comp_kind, int type, char *err, size_t errlen)
{
  size_t ts = dcc_nrrd_type_size(type);
  unsigned char *buf = malloc((size_t)total * (size_t)ncomp * ts);
  if (!buf) {
    snprintf(err, errlen, "out of memory writing '%s'", path);
    return -1;
  }
  size_t k = 0;
  for (uint32_t i = 0; i < nseq; i++) {
    const dcc_seq *s = seqs[i];
    size_t m = (size_t)len(s) * (size_t)ncomp;
    for (size_t j = 0; j < m; j++, k++) {
      if (s->kind == DCC_SEQ_INT) {
        dcc_int v = ((const dcc_int *)s->data)[j];
        switch (type) {
        case DCC_NRRD_UINT8: buf[k] = v != 0; break;
        case DCC_NRRD_INT32: ((int32_t *)buf)[k] = (int32_t)v; break;
        case DCC_NRRD_INT64: ((int64_t *)buf)[k] = (int64_t)v; break;
        case DCC_NRRD_FLOAT: ((float *)buf)[k] = (float)v; break;
        default: ((double *)buf)[k] = (double)v; break;
        }
      } else {
        dcc_real v = ((const dcc_real *)s->data)[j];
        if (type == DCC_NRRD_FLOAT)
          ((float *)buf)[k] = (float)v;
        else
          ((double *)buf)[k] = (double)v;
      }
    }
  }
  int sizes[2], na = 0;
  const char *kinds[2];
  if (comp_kind) {
    sizes[na] = ncomp, kinds[na] = comp_kind, na++;
  }
  sizes[na] = (int)total, kinds[na] = "list", na++;
  int rc = dcc_nrrd_write(path, type, na, sizes, kinds, buf, err, errlen);
  free(buf);
  return rc;
}

int dcc_seq_write_output(const char *prefix, const char *suffix, const dcc_seq *const *seqs,
                         uint32_t nseq, int naxes, const int *sizes, const char *const *kinds,
                         int ncomp, const char *comp_kind, int type, int int_type, int *data_skipped,
                         char *err, size_t errlen)
{
  *data_skipped = 0;
  if (strcmp(prefix, "-") == 0) {
    snprintf(err, errlen, "a dynamic-sequence output is two files, <prefix>-len.nrrd and "
                          "<prefix>-data.nrrd: give a prefix, not '-'");
    return -1;
  }
  if (naxes < 0 || naxes > 15) {
    snprintf(err, errlen, "too many strand axes (%d)", naxes);
    return -1;
  }
  size_t plen = strlen(prefix) + strlen(suffix) + 16;
  char *lpath = malloc(plen), *dpath = malloc(plen);
  size_t isz = int_type == DCC_NRRD_INT64 ? 8 : 4;
  unsigned char *lens = malloc(2 * isz * (nseq ? nseq : 1));
  int rc = -1;
  if (!lpath || !dpath || !lens) {
    snprintf(err, errlen, "out of memory writing the output '%s'", prefix);
    goto out;
  }
  snprintf(lpath, plen, "%s-len%s.nrrd", prefix, suffix);
  snprintf(dpath, plen, "%s-data%s.nrrd", prefix, suffix);
  uint64_t total = 0;
  for (uint32_t i = 0; i < nseq; i++) {
    uint64_t n = len(seqs[i]);
    if (isz == 8) {
      ((int64_t *)lens)[2 * i] = (int64_t)total, ((int64_t *)lens)[2 * i + 1] = (int64_t)n;
    } else {
      if (total + n > INT32_MAX) {
        snprintf(err, errlen, "the output '%s' has more than %d elements (use --long-int)", prefix, INT32_MAX);
        goto out;
      }
      ((int32_t *)lens)[2 * i] = (int32_t)total, ((int32_t *)lens)[2 * i + 1] = (int32_t)n;
    }
    total += n;
  }
  if (total > (uint64_t)INT32_MAX) {
    snprintf(err, errlen, "the output '%s' has too many elements (%llu)", prefix, (unsigned long long)total);
    goto out;
  }
  int lsizes[16];
  const char *lkinds[16];
  lsizes[0] = 2, lkinds[0] = "2-vector";
  for (int a = 0; a < naxes; a++)
    lsizes[a + 1] = sizes[a], lkinds[a + 1] = kinds ? kinds[a] : NULL;
  if (dcc_nrrd_write(lpath, int_type, naxes + 1, lsizes, lkinds, lens, err, errlen) != 0)
    goto out;
  if (total == 0) {
    *data_skipped = 1;
    rc = 0;
    goto out;
  }
  if (write_data(dpath, seqs, nseq, total, ncomp, comp_kind, type, err, errlen) != 0) {
    dcc_remove_output(lpath);
    goto out;
  }
  rc = 0;
out:
  free(lpath);
  free(dpath);
  free(lens);
  return rc;
}

int dcc_seq_remove_output(const char *prefix, const char *suffix)
{
  size_t plen = strlen(prefix) + strlen(suffix) + 16;
  char *p = malloc(plen);
  if (!p)
    return -1;
  snprintf(p, plen, "%s-len%s.nrrd", prefix, suffix);
  int rc = dcc_remove_output(p);
  snprintf(p, plen, "%s-data%s.nrrd", prefix, suffix);
  rc |= dcc_remove_output(p);
  free(p);
  return rc;
}

char *dcc_snapshot_name(const char *prefix, const char *suffix)
{
  size_t n = strlen(prefix) + strlen(suffix) + 6;
  char *p = malloc(n);
  if (p)
    snprintf(p, n, "%s%s.nrrd", prefix, suffix);
  return p;
}

/* ---- print ---- */

static void sb_elem(dcc_strbuf *b, const dcc_seq *s, int kind, size_t off, int level, int ndim,
                    const int *dims, const char *nest)
{
  if (level == ndim) {
    if (kind == 0)
      dcc_sb_real(b, ((const dcc_real *)s->data)[off]);
    else if (kind == 1)
      dcc_sb_int(b, ((const dcc_int *)s->data)[off]);
    else
      dcc_sb_bool(b, ((const dcc_int *)s->data)[off] != 0);
    return;
  }
  size_t stride = 1;
  for (int d = level + 1; d < ndim; d++)
    stride *= (size_t)dims[d];
  dcc_sb_puts(b, nest[level] == '{' ? "{" : "[");
  for (int j = 0; j < dims[level]; j++) {
    if (j)
      dcc_sb_puts(b, ",");
    sb_elem(b, s, kind, off + (size_t)j * stride, level + 1, ndim, dims, nest);
  }
  dcc_sb_puts(b, nest[level] == '{' ? "}" : "]");
}

void dcc_sb_seq(dcc_strbuf *b, const dcc_seq *s, int kind, int ndim, const int *dims, const char *nest)
{
  size_t per = 1;
  for (int d = 0; d < ndim; d++)
    per *= (size_t)dims[d];
  dcc_sb_puts(b, "{");
  for (uint32_t i = 0; i < len(s); i++) {
    if (i)
      dcc_sb_puts(b, ",");
    sb_elem(b, s, kind, (size_t)i * per, 0, ndim, dims, nest);
  }
  dcc_sb_puts(b, "}");
}
