/* test_seq.c - dcc_seq_load, the loader of dynamic-sequence inputs.
 *
 * usage: test_seq                            self-test (prints "test_seq: ok")
 *        test_seq NCOMP real|int FILE [NAME]  probe, driven by tests/runtime/test_runtime_seq.py
 * Probe output (exit 0): "n N ncomp C kind real|int", then "data ..." with every value
 * (%.17g for reals, decimal for ints).  Failure (exit 3): one line "error <message>".
 * Exit 4 if the loader broke its contract (a message with a newline or unterminated, or
 * a sequence left non-empty after an error, or data/n disagreeing). */
#define _POSIX_C_SOURCE 200809L
#include "dcc/runtime.h"
#include "check.h"

#include <dirent.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/* ---- probe mode ---- */

static int is_empty(const dcc_seq *s)
{
  return s->n == 0 && s->ncomp == 0 && s->kind == 0 && s->data == NULL;
}

static int probe(int argc, char **argv)
{
  int ncomp = atoi(argv[1]);
  int kind = strcmp(argv[2], "int") == 0 ? DCC_SEQ_INT : DCC_SEQ_REAL;
  const char *name = argc > 4 ? argv[4] : "seq";
  dcc_seq s;
  char err[512];
  memset(err, 'x', sizeof err);
  memset(&s, 0x5a, sizeof s);
  if (dcc_seq_load(&s, name, argv[3], ncomp, kind, err, sizeof err) != 0) {
    if (!memchr(err, '\0', sizeof err) || strchr(err, '\n') || !is_empty(&s))
      return 4;
    printf("error %s\n", err);
    return 3;
  }
  if (s.ncomp != ncomp || s.kind != kind || (s.n == 0) != (s.data == NULL))
    return 4;
  printf("n %u ncomp %d kind %s\n", (unsigned)s.n, s.ncomp, kind == DCC_SEQ_INT ? "int" : "real");
  printf("data");
  size_t count = (size_t)s.n * (size_t)s.ncomp;
  for (size_t i = 0; i < count; i++) {
    if (kind == DCC_SEQ_INT)
      printf(" %lld", (long long)((const dcc_int *)s.data)[i]);
    else
      printf(" %.17g", (double)((const dcc_real *)s.data)[i]);
  }
  printf("\n");
  dcc_seq_free(&s);
  return is_empty(&s) ? 0 : 4;
}

/* ---- self-test ---- */

static char dir[4096];

static const char *in_dir(const char *file)
{
  static char path[8192];
  snprintf(path, sizeof path, "%s/%s", dir, file);
  return path;
}

/* Writes a hand-made NRRD: header lines (joined by newlines), a blank line, then payload. */
static void write_file(const char *file, const char *header, const void *payload, size_t n)
{
  FILE *f = fopen(in_dir(file), "wb");
  CHECK(f != NULL, "cannot create %s", file);
  if (!f)
    return;
  fprintf(f, "NRRD0004\n%s\n\n", header);
  if (n)
    fwrite(payload, 1, n, f);
  fclose(f);
}

/* Loads and expects success with n elements. */
static int load_ok(dcc_seq *s, const char *file, int ncomp, int kind, uint32_t n)
{
  char err[512];
  int rc = dcc_seq_load(s, "q", in_dir(file), ncomp, kind, err, sizeof err);
  CHECK(rc == 0, "load %s: %s", file, err);
  if (rc != 0)
    return -1;
  CHECK(s->n == n && s->ncomp == ncomp && s->kind == kind, "%s: n %u ncomp %d kind %d", file,
        (unsigned)s->n, s->ncomp, s->kind);
  CHECK((s->n == 0) == (s->data == NULL), "%s: data %p with n %u", file, s->data, (unsigned)s->n);
  return s->n == n ? 0 : -1;
}

/* Loads and expects an error containing every fragment (NULL-terminated list). */
static void load_fails(const char *file, int ncomp, int kind, const char *const *fragments)
{
  dcc_seq s;
  char err[512];
  memset(&s, 0x5a, sizeof s);
  int rc = dcc_seq_load(&s, "q", file[0] == '/' || file[0] == '-' ? file : in_dir(file), ncomp,
                        kind, err, sizeof err);
  CHECK(rc == -1, "%s loaded, expected an error", file);
  if (rc == 0) {
    dcc_seq_free(&s);
    return;
  }
  CHECK(is_empty(&s), "%s: sequence not left empty", file);
  CHECK(strncmp(err, "input 'q': ", 11) == 0 && !strchr(err, '\n'), "%s: message '%s'", file, err);
  for (const char *const *f = fragments; *f; f++)
    CHECK(strstr(err, *f) != NULL, "%s: '%s' lacks '%s'", file, err, *f);
}

#define FAILS(file, ncomp, kind, ...) load_fails(file, ncomp, kind, (const char *const[]){__VA_ARGS__, NULL})

static void check_vec3_real(void)
{
  float f[3 * 4];
  for (int k = 0; k < 12; k++)
    f[k] = 0.25f * (float)k - 1.0f;
  char err[256];
  int rc = dcc_nrrd_write(in_dir("vec.nrrd"), DCC_NRRD_FLOAT, 2, (const int[]){3, 4},
                          (const char *const[]){"3-vector", "list"}, f, err, sizeof err);
  CHECK(rc == 0, "write vec.nrrd: %s", err);
  dcc_seq s;
  if (load_ok(&s, "vec.nrrd", 3, DCC_SEQ_REAL, 4) == 0) {
    for (int k = 0; k < 12; k++)
      CHECK(((dcc_real *)s.data)[k] == (dcc_real)f[k], "vec sample %d", k);
    dcc_seq_free(&s);
    CHECK(is_empty(&s), "freed");
  }
  /* the same file is not a sequence of scalars, nor of 2-vectors */
  FAILS("vec.nrrd", 1, DCC_SEQ_REAL, "has 3 values per element", "expected 1");
  FAILS("vec.nrrd", 2, DCC_SEQ_REAL, "has 3 values per element", "expected 2");
  /* ints from floats: 0.25 steps are not integral (element 0 is -1, element 0 comp 1 is -0.75) */
  FAILS("vec.nrrd", 3, DCC_SEQ_INT, "non-integer value -0.75 at element 0 component 1");
}

static void check_int_exact(void)
{
  int32_t v[] = {16777217, -16777217, INT32_MAX, INT32_MIN, 0, 7};
  char err[256];
  int rc = dcc_nrrd_write(in_dir("i32.nrrd"), DCC_NRRD_INT32, 1, (const int[]){6}, NULL, v, err,
                          sizeof err);
  CHECK(rc == 0, "write i32.nrrd: %s", err);
  dcc_seq s;
  if (load_ok(&s, "i32.nrrd", 1, DCC_SEQ_INT, 6) == 0) {
    for (int k = 0; k < 6; k++)
      CHECK(((dcc_int *)s.data)[k] == v[k], "int sample %d: %lld", k,
            (long long)((dcc_int *)s.data)[k]);
    dcc_seq_free(&s);
  }
  /* as reals, the same samples are converted (rounded in float builds) */
  if (load_ok(&s, "i32.nrrd", 1, DCC_SEQ_REAL, 6) == 0) {
    for (int k = 0; k < 6; k++)
      CHECK(((dcc_real *)s.data)[k] == (dcc_real)v[k], "real sample %d", k);
    dcc_seq_free(&s);
  }
  /* 2-D scalar sequence: axis 0 of size 1 */
  rc = dcc_nrrd_write(in_dir("i32x1.nrrd"), DCC_NRRD_INT32, 2, (const int[]){1, 6}, NULL, v, err,
                      sizeof err);
  CHECK(rc == 0, "write i32x1.nrrd: %s", err);
  if (load_ok(&s, "i32x1.nrrd", 1, DCC_SEQ_INT, 6) == 0) {
    CHECK(((dcc_int *)s.data)[3] == INT32_MIN, "2-D scalar");
    dcc_seq_free(&s);
  }
  int64_t w[] = {((int64_t)1 << 40) + 1, -((int64_t)1 << 53) - 1, INT64_MIN, INT64_MAX};
  rc = dcc_nrrd_write(in_dir("i64.nrrd"), DCC_NRRD_INT64, 2, (const int[]){2, 2}, NULL, w, err,
                      sizeof err);
  CHECK(rc == 0, "write i64.nrrd: %s", err);
#ifdef DCC_LONG_INT
  if (load_ok(&s, "i64.nrrd", 2, DCC_SEQ_INT, 2) == 0) {
    for (int k = 0; k < 4; k++)
      CHECK(((dcc_int *)s.data)[k] == w[k], "int64 sample %d", k);
    dcc_seq_free(&s);
  }
#else
  FAILS("i64.nrrd", 2, DCC_SEQ_INT, "has value 1099511627777 at element 0 component 0",
        "outside the range of int (32-bit)");
#endif
}

static void check_exact_ascii_and_conversions(void)
{
  dcc_seq s;
  /* ascii integers are parsed exactly, not through strtod */
  const char *big = "9007199254740993 -9223372036854775808 3.0 1e3";
  write_file("a64.nrrd", "type: int64\ndimension: 1\nsizes: 4\nencoding: ascii", big, strlen(big));
#ifdef DCC_LONG_INT
  if (load_ok(&s, "a64.nrrd", 1, DCC_SEQ_INT, 4) == 0) {
    dcc_int *d = s.data;
    CHECK(d[0] == (int64_t)9007199254740993LL && d[1] == INT64_MIN && d[2] == 3 && d[3] == 1000,
          "ascii int64 %lld %lld %lld %lld", (long long)d[0], (long long)d[1], (long long)d[2],
          (long long)d[3]);
    dcc_seq_free(&s);
  }
#else
  FAILS("a64.nrrd", 1, DCC_SEQ_INT, "has value 9007199254740993 at element 0,", "32-bit");
#endif
  write_file("a8.nrrd", "type: uchar\ndimension: 1\nsizes: 3\nencoding: ascii", "1 -1 2", 6);
  FAILS("a8.nrrd", 1, DCC_SEQ_INT, "ascii value 1 '-1' out of range for type uint8");
  if (load_ok(&s, "a8.nrrd", 1, DCC_SEQ_REAL, 3) == 0) { /* reals read ascii as images do */
    CHECK(((dcc_real *)s.data)[1] == -1, "real ascii");
    dcc_seq_free(&s);
  }
  write_file("ah.nrrd", "type: short\ndimension: 1\nsizes: 2\nencoding: ascii", "4 4.5", 5);
  FAILS("ah.nrrd", 1, DCC_SEQ_INT, "ascii value 1 '4.5' that is not an integer (type int16)");
  write_file("ab.nrrd", "type: int\ndimension: 1\nsizes: 2\nencoding: ascii", "4 four", 6);
  FAILS("ab.nrrd", 1, DCC_SEQ_INT, "bad ascii value at value 1");
  /* float/double samples in int sequences: integral values only, within range */
  double dv[] = {3.0, -2.0, 2.5};
  char err[256];
  int rc = dcc_nrrd_write(in_dir("d.nrrd"), DCC_NRRD_DOUBLE, 1, (const int[]){3}, NULL, dv, err,
                          sizeof err);
  CHECK(rc == 0, "write d.nrrd: %s", err);
  FAILS("d.nrrd", 1, DCC_SEQ_INT, "has non-integer value 2.5 at element 2 (an int sequence");
  double nan_inf[] = {NAN, 1.0};
  rc = dcc_nrrd_write(in_dir("nan.nrrd"), DCC_NRRD_DOUBLE, 1, (const int[]){2}, NULL, nan_inf,
                      err, sizeof err);
  CHECK(rc == 0, "write nan.nrrd: %s", err);
  FAILS("nan.nrrd", 1, DCC_SEQ_INT, "non-integer value nan at element 0");
  double huge[] = {1.0, 1e19};
  rc = dcc_nrrd_write(in_dir("huge.nrrd"), DCC_NRRD_DOUBLE, 1, (const int[]){2}, NULL, huge, err,
                      sizeof err);
  CHECK(rc == 0, "write huge.nrrd: %s", err);
  FAILS("huge.nrrd", 1, DCC_SEQ_INT, "has value 1e+19 at element 1, outside the range of int");
  double edge[] = {2147483647.0, -2147483648.0};
  rc = dcc_nrrd_write(in_dir("edge.nrrd"), DCC_NRRD_DOUBLE, 1, (const int[]){2}, NULL, edge, err,
                      sizeof err);
  CHECK(rc == 0, "write edge.nrrd: %s", err);
  if (load_ok(&s, "edge.nrrd", 1, DCC_SEQ_INT, 2) == 0) {
    CHECK(((dcc_int *)s.data)[0] == INT32_MAX && ((dcc_int *)s.data)[1] == INT32_MIN, "edges");
    dcc_seq_free(&s);
  }
  /* uint64 above INT64_MAX never fits */
  const char *u = "18446744073709551615";
  write_file("u64.nrrd", "type: uint64\ndimension: 1\nsizes: 1\nencoding: ascii", u, strlen(u));
  FAILS("u64.nrrd", 1, DCC_SEQ_INT, "has value 18446744073709551615 at element 0");
}

static void check_empty(void)
{
  dcc_seq s;
  write_file("e3.nrrd", "type: float\ndimension: 2\nsizes: 3 0\nendian: little\nencoding: raw\n"
             "kinds: 3-vector list", NULL, 0);
  if (load_ok(&s, "e3.nrrd", 3, DCC_SEQ_REAL, 0) == 0)
    dcc_seq_free(&s);
  if (load_ok(&s, "e3.nrrd", 3, DCC_SEQ_INT, 0) == 0)
    dcc_seq_free(&s);
  write_file("e1.nrrd", "type: int\ndimension: 1\nsizes: 0\nencoding: ascii", NULL, 0);
  if (load_ok(&s, "e1.nrrd", 1, DCC_SEQ_INT, 0) == 0)
    dcc_seq_free(&s);
  write_file("e1g.nrrd", "type: int\ndimension: 1\nsizes: 0\nencoding: gzip\nendian: big", NULL, 0);
  if (load_ok(&s, "e1g.nrrd", 1, DCC_SEQ_REAL, 0) == 0)
    dcc_seq_free(&s);
  FAILS("e3.nrrd", 2, DCC_SEQ_REAL, "has 3 values per element (axis 0), expected 2");
  write_file("e0.nrrd", "type: float\ndimension: 2\nsizes: 0 4\nendian: little\nencoding: raw",
             NULL, 0);
  FAILS("e0.nrrd", 1, DCC_SEQ_REAL, "has 0 values per element");
  /* images still reject empty axes */
  dcc_image img;
  char err[256];
  int rc = dcc_image_load(&img, "im", in_dir("e1.nrrd"), 1, 1, err, sizeof err);
  CHECK(rc == -1 && strstr(err, "axis 0 size must be a positive integer"), "image: %s", err);
  CHECK(img.data == NULL, "image left empty");
}

static void check_errors(void)
{
  write_file("sp.nrrd", "type: float\ndimension: 1\nsizes: 2\nendian: little\nencoding: raw\n"
             "space dimension: 1", "\0\0\0\0\0\0\0\0", 8);
  FAILS("sp.nrrd", 1, DCC_SEQ_REAL, "has space dimension 1", "must have none");
  write_file("ras.nrrd", "type: float\ndimension: 2\nsizes: 3 1\nendian: little\nencoding: raw\n"
             "space: RAS\nspace directions: none (1,0,0)\nspace origin: (0,0,0)",
             "\0\0\0\0\0\0\0\0\0\0\0\0", 12);
  FAILS("ras.nrrd", 3, DCC_SEQ_REAL, "has space dimension 3", "'space origin'");
  write_file("d3.nrrd", "type: uchar\ndimension: 3\nsizes: 1 1 1\nencoding: raw", "\1", 1);
  FAILS("d3.nrrd", 1, DCC_SEQ_INT, "has dimension 3, expected 1 or 2");
  FAILS("d3.nrrd", 4, DCC_SEQ_INT, "has dimension 3, expected 2");
  write_file("d1.nrrd", "type: uchar\ndimension: 1\nsizes: 3\nencoding: raw", "\1\2\3", 3);
  FAILS("d1.nrrd", 3, DCC_SEQ_REAL, "has dimension 1, expected 2", "the 3 values of each element");
  write_file("big.nrrd", "type: uchar\ndimension: 1\nsizes: 4294967295\nencoding: raw", NULL, 0);
  FAILS("big.nrrd", 1, DCC_SEQ_INT, "has 4294967295 elements, more than a sequence can hold");
  write_file("short.nrrd", "type: uchar\ndimension: 2\nsizes: 2 3\nencoding: raw", "\1\2\3", 3);
  FAILS("short.nrrd", 2, DCC_SEQ_INT, "truncated data: expected 6 values, got 3");
  FAILS("nowhere.nrrd", 1, DCC_SEQ_REAL, "cannot open '", "nowhere.nrrd': No such file");
  FAILS("d1.nrrd", 0, DCC_SEQ_REAL, "cannot load '", "with 0 values per element");
  FAILS("d1.nrrd", 1, 7, "as a sequence of kind 7");
  /* err may be NULL */
  dcc_seq s;
  CHECK(dcc_seq_load(&s, "q", in_dir("nowhere.nrrd"), 1, DCC_SEQ_INT, NULL, 0) == -1, "NULL err");
  CHECK(is_empty(&s), "NULL err: empty");
  /* a short buffer truncates the message, still NUL-terminated */
  char err[16];
  CHECK(dcc_seq_load(&s, "q", in_dir("sp.nrrd"), 1, DCC_SEQ_INT, err, sizeof err) == -1, "short");
  CHECK(strlen(err) == sizeof err - 1, "short message '%s'", err);
}

static void check_stdin(void)
{
  int32_t v[] = {1 << 25 | 1, -3, 5};
  char err[256];
  int rc = dcc_nrrd_write(in_dir("in.nrrd"), DCC_NRRD_INT32, 1, (const int[]){3}, NULL, v, err,
                          sizeof err);
  CHECK(rc == 0, "write in.nrrd: %s", err);
  if (!freopen(in_dir("in.nrrd"), "rb", stdin)) {
    CHECK(0, "freopen stdin");
    return;
  }
  dcc_seq s;
  rc = dcc_seq_load(&s, "q", "-", 1, DCC_SEQ_INT, err, sizeof err);
  CHECK(rc == 0, "stdin: %s", err);
  if (rc == 0) {
    CHECK(s.n == 3 && ((dcc_int *)s.data)[0] == v[0] && ((dcc_int *)s.data)[2] == 5, "stdin data");
    dcc_seq_free(&s);
  }
  /* stdin is now at its end: an empty input is not a NRRD file, named as "-" */
  FAILS("-", 1, DCC_SEQ_INT, "'-' is not a NRRD file");
}

static void check_detached(void)
{
  FILE *f = fopen(in_dir("seq.raw"), "wb");
  CHECK(f != NULL, "seq.raw");
  if (!f)
    return;
  unsigned char bytes[] = {0, 1, 0, 2, 0xff, 0xff}; /* big-endian 1, 2, 65535 */
  fwrite(bytes, 1, sizeof bytes, f);
  fclose(f);
  write_file("seq.nhdr", "type: ushort\ndimension: 1\nsizes: 3\nendian: big\nencoding: raw\n"
             "data file: seq.raw", NULL, 0);
  dcc_seq s;
  if (load_ok(&s, "seq.nhdr", 1, DCC_SEQ_INT, 3) == 0) {
    dcc_int *d = s.data;
    CHECK(d[0] == 1 && d[1] == 2 && d[2] == 65535, "detached %lld %lld %lld", (long long)d[0],
          (long long)d[1], (long long)d[2]);
    dcc_seq_free(&s);
  }
}

/* Removes the files written into dir, then dir. */
static void remove_dir(void)
{
  DIR *d = opendir(dir);
  for (struct dirent *e; d && (e = readdir(d));)
    if (strcmp(e->d_name, ".") != 0 && strcmp(e->d_name, "..") != 0)
      unlink(in_dir(e->d_name));
  if (d)
    closedir(d);
  CHECK(rmdir(dir) == 0, "cannot remove %s", dir);
}

int main(int argc, char **argv)
{
  if (argc >= 4)
    return probe(argc, argv);
  if (argc != 1) {
    fprintf(stderr, "usage: test_seq [NCOMP real|int FILE [NAME]]\n");
    return 2;
  }
  const char *tmp = getenv("TMPDIR");
  snprintf(dir, sizeof dir, "%s/test_seq.XXXXXX", tmp && *tmp ? tmp : "/tmp");
  if (!mkdtemp(dir)) {
    perror("mkdtemp");
    return 1;
  }
  check_vec3_real();
  check_int_exact();
  check_exact_ascii_and_conversions();
  check_empty();
  check_errors();
  check_detached();
  check_stdin();
  remove_dir();
  return check_report("test_seq");
}
