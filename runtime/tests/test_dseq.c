/* test_dseq.c - dynamic sequences as values (runtime/src/dseq.c): the operations
 * against values written out by hand, the collector's mark and sweep, and the two
 * files of a dynamic-sequence output read back with dcc_seq_load. */
#define _POSIX_C_SOURCE 200809L
#include "dcc/runtime.h"
#include "check.h"

#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static int equal_reals(const dcc_seq *s, const dcc_real *want, uint32_t n, int ncomp)
{
  if (dcc_seq_length(s) != (dcc_int)n)
    return 0;
  for (uint32_t k = 0; k < n * (uint32_t)ncomp; k++)
    if (((const dcc_real *)s->data)[k] != want[k])
      return 0;
  return 1;
}

/* the first n elements of the int sequence s are 0, 1, ..., n-1 */
static int iota_prefix(const dcc_seq *s, dcc_int n)
{
  int ok = dcc_seq_length(s) >= n;
  for (dcc_int k = 0; ok && k < n; k++)
    ok = ((const dcc_int *)s->data)[k] == k;
  return ok;
}

static int is_iota(const dcc_seq *s, dcc_int n) { return dcc_seq_length(s) == n && iota_prefix(s, n); }

int main(void)
{
  dcc_ctx X;
  memset(&X, 0, sizeof X);

  /* NULL and the static empty sequence are empty; neither is on a heap */
  CHECK(dcc_seq_length(NULL) == 0, "NULL length");
  CHECK(dcc_seq_length(&dcc_seq_empty) == 0 && dcc_seq_empty.gc == 0, "empty");

  /* make, append, prepend (vec2 elements) */
  const dcc_real ab[4] = {1, 2, 3, 4};
  const dcc_seq *s = dcc_seq_make(&X, 2, 2, DCC_SEQ_REAL, ab);
  CHECK(equal_reals(s, ab, 2, 2), "make");
  const dcc_real e[2] = {5, 6};
  const dcc_seq *t = dcc_seq_append(&X, s, e, 2, DCC_SEQ_REAL);
  const dcc_real want_t[6] = {1, 2, 3, 4, 5, 6};
  CHECK(equal_reals(t, want_t, 3, 2), "append");
  CHECK(equal_reals(s, ab, 2, 2), "append leaves its operand alone");
  const dcc_seq *u = dcc_seq_prepend(&X, e, s, 2, DCC_SEQ_REAL);
  const dcc_real want_u[6] = {5, 6, 1, 2, 3, 4};
  CHECK(equal_reals(u, want_u, 3, 2), "prepend");
  const dcc_seq *a1 = dcc_seq_append(&X, NULL, e, 2, DCC_SEQ_REAL);
  CHECK(equal_reals(a1, e, 1, 2), "append to NULL");

  /* concatenation; an empty operand gives the other one back (values are immutable) */
  const dcc_seq *c = dcc_seq_concat(&X, t, u, 2, DCC_SEQ_REAL);
  const dcc_real want_c[12] = {1, 2, 3, 4, 5, 6, 5, 6, 1, 2, 3, 4};
  CHECK(equal_reals(c, want_c, 6, 2), "concat");
  CHECK(dcc_seq_concat(&X, t, &dcc_seq_empty, 2, DCC_SEQ_REAL) == t, "s @ {}");
  CHECK(dcc_seq_concat(&X, NULL, u, 2, DCC_SEQ_REAL) == u, "{} @ s");
  CHECK(dcc_seq_length(dcc_seq_concat(&X, NULL, NULL, 2, DCC_SEQ_REAL)) == 0, "{} @ {}");

  /* a comprehension's accumulator grows in place */
  const dcc_seq *acc = &dcc_seq_empty;
  for (dcc_int k = 0; k < 1000; k++)
    acc = dcc_seq_push(&X, acc, &k, 1, DCC_SEQ_INT);
  CHECK(is_iota(acc, 1000), "push 0..999");
  CHECK(!X.failed, "no error");

  /* 6 sequences on the heap (make, append x2, prepend, concat, one push accumulator) */
  uint64_t n0 = dcc_seq_heap_count(X.seq_heap);
  CHECK(n0 == 6, "heap holds %llu", (unsigned long long)n0);
  dcc_seq_mark(t);
  dcc_seq_mark(acc);
  dcc_seq_mark(&dcc_seq_empty); /* not on a heap: ignored */
  dcc_seq_mark(NULL);
  uint64_t kept = dcc_seq_sweep(&X.seq_heap);
  CHECK(kept == 2 && dcc_seq_heap_count(X.seq_heap) == 2, "kept %llu", (unsigned long long)kept);
  CHECK(equal_reals(t, want_t, 3, 2), "a marked sequence survives");
  CHECK(dcc_seq_sweep(&X.seq_heap) == 0 && X.seq_heap == NULL, "unmarked after a sweep: freed by the next");

  /* appends share a buffer: amortized O(1), and every value keeps exactly its elements */
  {
    const dcc_seq *v = &dcc_seq_empty;
    for (dcc_int k = 0; k < 10000; k++)
      v = dcc_seq_append(&X, v, &k, 1, DCC_SEQ_INT);
    CHECK(is_iota(v, 10000), "10000 appends");
    /* the heap: 10000 headers, and about log_1.5(10000) buffers (each copied once) */
    uint64_t objs = dcc_seq_heap_count(X.seq_heap);
    CHECK(objs < 10000 + 40, "%llu objects for 10000 appends", (unsigned long long)objs);
    dcc_int a = 7, b = 8, c = 9;
    const dcc_seq *t1 = dcc_seq_append(&X, v, &a, 1, DCC_SEQ_INT);   /* in place: v is the longest */
    const dcc_seq *t2 = dcc_seq_append(&X, v, &b, 1, DCC_SEQ_INT);   /* v again: a copy */
    const dcc_seq *t3 = dcc_seq_append(&X, t1, &c, 1, DCC_SEQ_INT);  /* t1 is the longest: in place */
    CHECK(t1->data == v->data && t2->data != v->data && t3->data == v->data, "shared where it may be");
    CHECK(dcc_seq_length(v) == 10000 && dcc_seq_length(t1) == 10001 && dcc_seq_length(t2) == 10001 &&
          dcc_seq_length(t3) == 10002, "lengths");
    CHECK(((const dcc_int *)t1->data)[10000] == 7 && ((const dcc_int *)t2->data)[10000] == 8 &&
          ((const dcc_int *)t3->data)[10001] == 9 && ((const dcc_int *)t3->data)[10000] == 7, "elements");
    /* s @ t extends in place the same way; s @ s too (its elements are never overwritten) */
    const dcc_int pair[2] = {-1, -2};
    const dcc_seq *p2 = dcc_seq_make(&X, 2, 1, DCC_SEQ_INT, pair);
    const dcc_seq *c1 = dcc_seq_concat(&X, t3, p2, 1, DCC_SEQ_INT);
    CHECK(c1->data == t3->data && dcc_seq_length(c1) == 10004 && iota_prefix(c1, 10000) &&
          ((const dcc_int *)c1->data)[10003] == -2, "concat in place");
    const dcc_seq *c2 = dcc_seq_concat(&X, t3, p2, 1, DCC_SEQ_INT);   /* t3 again: a copy */
    CHECK(c2->data != t3->data && dcc_seq_length(c2) == 10004 && iota_prefix(c2, 10000), "concat copy");
    const dcc_seq *ss = dcc_seq_append(&X, dcc_seq_make(&X, 2, 1, DCC_SEQ_INT, pair), &a, 1, DCC_SEQ_INT);
    const dcc_seq *sss = dcc_seq_concat(&X, ss, ss, 1, DCC_SEQ_INT);
    const dcc_int want_sss[6] = {-1, -2, 7, -1, -2, 7};
    CHECK(sss->data == ss->data && dcc_seq_length(sss) == 6 && dcc_seq_length(ss) == 3 &&
          memcmp(sss->data, want_sss, sizeof want_sss) == 0, "s @ s in place");
    /* a marked view keeps its buffer; the rest goes */
    dcc_seq_mark(t1);
    dcc_seq_mark(t2);
    uint64_t left = dcc_seq_sweep(&X.seq_heap);
    CHECK(left == 3, "view, its buffer and the copy kept: %llu", (unsigned long long)left);
    CHECK(dcc_seq_length(t1) == 10001 && dcc_seq_length(t2) == 10001 && iota_prefix(t1, 10000) &&
          iota_prefix(t2, 10000), "the kept sequences are intact");   /* (v itself was collected) */
    /* position 10001 was claimed by t3 (now collected): appending to t1 copies */
    const dcc_seq *t4 = dcc_seq_append(&X, t1, &b, 1, DCC_SEQ_INT);
    CHECK(t4->data != t1->data && ((const dcc_int *)t4->data)[10001] == 8, "claimed position: copy");
    CHECK(!X.failed, "no error");
    dcc_seq_heap_free(&X.seq_heap);
  }

  /* an output: sequences of lengths 2, 0, 3 written and read back */
  const dcc_seq *seqs[3] = {dcc_seq_make(&X, 2, 2, DCC_SEQ_REAL, ab), &dcc_seq_empty,
                            dcc_seq_make(&X, 3, 2, DCC_SEQ_REAL, want_t)};
  char dir[] = "/tmp/dcc_dseq_XXXXXX";
  CHECK(mkdtemp(dir) != NULL, "mkdtemp");
  char prefix[64], path[96], err[512];
  snprintf(prefix, sizeof prefix, "%s/out", dir);
  int sizes[1] = {3}, skipped = -1;
  const char *kinds[1] = {"list"};
  int rc = dcc_seq_write_output(prefix, "-0007", seqs, 3, 1, sizes, kinds, 2, "2-vector",
#ifdef DCC_DOUBLE
                                DCC_NRRD_DOUBLE,
#else
                                DCC_NRRD_FLOAT,
#endif
                                DCC_NRRD_INT32, &skipped, err, sizeof err);
  CHECK(rc == 0 && skipped == 0, "write: %s", err);
  dcc_seq lens, data;
  snprintf(path, sizeof path, "%s-len-0007.nrrd", prefix);
  CHECK(dcc_seq_load(&lens, "len", path, 2, DCC_SEQ_INT, err, sizeof err) == 0, "%s", err);
  const dcc_int want_len[6] = {0, 2, 2, 0, 2, 3};
  CHECK(lens.n == 3 && memcmp(lens.data, want_len, sizeof want_len) == 0, "lengths");
  snprintf(path, sizeof path, "%s-data-0007.nrrd", prefix);
  CHECK(dcc_seq_load(&data, "data", path, 2, DCC_SEQ_REAL, err, sizeof err) == 0, "%s", err);
  const dcc_real want_d[10] = {1, 2, 3, 4, 1, 2, 3, 4, 5, 6};
  CHECK(equal_reals(&data, want_d, 5, 2), "data");
  dcc_seq_free(&lens);
  dcc_seq_free(&data);
  CHECK(dcc_seq_remove_output(prefix, "-0007") == 0, "remove");

  /* every sequence empty: no data file */
  const dcc_seq *none[2] = {NULL, &dcc_seq_empty};
  rc = dcc_seq_write_output(prefix, "", none, 2, 1, (int[]){2}, kinds, 1, NULL, DCC_NRRD_INT32,
                            DCC_NRRD_INT32, &skipped, err, sizeof err);
  snprintf(path, sizeof path, "%s-data.nrrd", prefix);
  CHECK(rc == 0 && skipped == 1 && access(path, F_OK) != 0, "empty: data skipped");
  CHECK(dcc_seq_remove_output(prefix, "") == 0, "remove");
  /* "-" is no prefix */
  rc = dcc_seq_write_output("-", "", none, 2, 1, (int[]){2}, kinds, 1, NULL, DCC_NRRD_INT32,
                            DCC_NRRD_INT32, &skipped, err, sizeof err);
  CHECK(rc == -1 && strstr(err, "prefix") != NULL, "'-' refused");
  rmdir(dir);
  dcc_seq_heap_free(&X.seq_heap);
  return check_report("test_dseq");
}
