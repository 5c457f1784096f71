/* test_nrrd_roundtrip.c - NRRD writer and reader against each other.
 *
 * Writes outputs with dcc_nrrd_write into a fresh directory, loads them back
 * with dcc_image_load and compares; checks the writer's and reader's error
 * messages and that no temporary file is ever left behind. */
#define _POSIX_C_SOURCE 200809L
#include "dcc/runtime.h"
#include "check.h"

#include <dirent.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static char dir[4096];

static const char *in_dir(const char *file)
{
  static char path[8192];
  snprintf(path, sizeof path, "%s/%s", dir, file);
  return path;
}

/* Number of directory entries other than . and .. */
static int dir_entries(void)
{
  DIR *d = opendir(dir);
  int n = 0;
  for (struct dirent *e; d && (e = readdir(d));)
    n += strcmp(e->d_name, ".") != 0 && strcmp(e->d_name, "..") != 0;
  if (d)
    closedir(d);
  return n;
}

static void check_vector_image(void)
{
  float f[3 * 4 * 5];
  for (int k = 0; k < 60; k++)
    f[k] = 0.5f * (float)k - 7.0f;
  char err[256];
  int rc = dcc_nrrd_write(in_dir("vec.nrrd"), DCC_NRRD_FLOAT, 3, (const int[]){3, 4, 5},
                          (const char *const[]){"3-vector", "space", "space"}, f, err, sizeof err);
  CHECK(rc == 0, "write vec.nrrd: %s", err);
  dcc_image img;
  rc = dcc_image_load(&img, "v", in_dir("vec.nrrd"), 2, 3, err, sizeof err);
  CHECK(rc == 0, "load vec.nrrd: %s", err);
  if (rc != 0)
    return;
  CHECK(img.dim == 2 && img.ncomp == 3 && img.size[0] == 4 && img.size[1] == 5 && img.size[2] == 1,
        "layout %d %d %d %d", img.dim, img.ncomp, img.size[0], img.size[1]);
  for (int k = 0; k < 60; k++)
    CHECK(img.data[k] == (dcc_real)f[k], "sample %d", k);
  for (int i = 0; i < 9; i++)
    CHECK(img.w2i[i] == (i % 4 == 0) && img.w2i_MT[i] == (i % 4 == 0), "identity M");
  dcc_image_free(&img);
  CHECK(img.data == NULL, "freed");
}

static void check_types(void)
{
  int32_t i32[6] = {-3, 0, 7, 2147483647, -2147483647, 12};
  int64_t i64[6] = {-5, 1, 1 << 20, 3, 4, -1000000};
  uint8_t u8[6] = {0, 1, 127, 128, 254, 255};
  double f64[6] = {0.1, -2.5, 1e-300, 3, 4, 5};
  const void *data[] = {u8, i32, i64, f64};
  int types[] = {DCC_NRRD_UINT8, DCC_NRRD_INT32, DCC_NRRD_INT64, DCC_NRRD_DOUBLE};
  for (int t = 0; t < 4; t++) {
    char err[256];
    CHECK(dcc_nrrd_write(in_dir("t.nrrd"), types[t], 1, (const int[]){6}, NULL, data[t], err,
                         sizeof err) == 0, "write type %d: %s", t, err);
    dcc_image img;
    if (dcc_image_load(&img, "t", in_dir("t.nrrd"), 1, 1, err, sizeof err) != 0) {
      CHECK(0, "load type %d: %s", t, err);
      continue;
    }
    for (int k = 0; k < 6; k++) {
      double want = t == 0 ? u8[k] : t == 1 ? i32[k] : t == 2 ? (double)i64[k] : f64[k];
      CHECK(img.data[k] == (dcc_real)want, "type %d sample %d: %g", t, k, (double)img.data[k]);
    }
    dcc_image_free(&img);
  }
}

static void check_errors(void)
{
  char err[512], want[16384];
  float x = 1;
  int rc = dcc_nrrd_write("/nonexistent-dir-dcc/out.nrrd", DCC_NRRD_FLOAT, 1, (const int[]){1},
                          NULL, &x, err, sizeof err);
  CHECK(rc == -1 && strcmp(err, "cannot write '/nonexistent-dir-dcc/out.nrrd': No such file or directory") == 0,
        "writer error: %s", err);
  rc = dcc_nrrd_write(in_dir("zero.nrrd"), DCC_NRRD_FLOAT, 2, (const int[]){3, 0}, NULL, &x, err, sizeof err);
  CHECK(rc == 0, "size 0 (an empty list of 3-vectors): %s", err);
  rc = dcc_nrrd_write(in_dir("neg.nrrd"), DCC_NRRD_FLOAT, 2, (const int[]){3, -1}, NULL, &x, err, sizeof err);
  CHECK(rc == -1 && strstr(err, "axis 1 has size -1"), "size -1: %s", err);
  rc = dcc_nrrd_write(in_dir("bad.nrrd"), 99, 1, (const int[]){1}, NULL, &x, err, sizeof err);
  CHECK(rc == -1 && strstr(err, "unknown sample type"), "bad type: %s", err);
  rc = dcc_nrrd_write(in_dir("bad.nrrd"), DCC_NRRD_FLOAT, 1, (const int[]){1},
                      (const char *const[]){"two words"}, &x, err, sizeof err);
  CHECK(rc == -1 && strstr(err, "bad kind"), "bad kind: %s", err);
  dcc_image img;
  rc = dcc_image_load(&img, "vol", in_dir("missing.nrrd"), 3, 1, err, sizeof err);
  snprintf(want, sizeof want, "input 'vol': cannot open '%s': No such file or directory", in_dir("missing.nrrd"));
  CHECK(rc == -1 && strcmp(err, want) == 0 && img.data == NULL, "missing file: %s", err);
  rc = dcc_image_load(&img, "vol", in_dir("vec.nrrd"), 3, 1, err, sizeof err);
  snprintf(want, sizeof want, "input 'vol': '%s' has dimension 2, expected 3", in_dir("vec.nrrd"));
  CHECK(rc == -1 && strcmp(err, want) == 0, "dimension: %s", err);
  rc = dcc_image_load(&img, "vol", in_dir("vec.nrrd"), 2, 1, err, sizeof err);
  snprintf(want, sizeof want, "input 'vol': '%s' has 3 values per voxel, expected 1", in_dir("vec.nrrd"));
  CHECK(rc == -1 && strcmp(err, want) == 0, "components: %s", err);
  /* a tiny error buffer is truncated, never overrun */
  char tiny[8];
  rc = dcc_image_load(&img, "vol", in_dir("missing.nrrd"), 3, 1, tiny, sizeof tiny);
  CHECK(rc == -1 && strlen(tiny) == 7, "tiny buffer");
  CHECK(dcc_image_load(&img, "vol", in_dir("missing.nrrd"), 3, 1, NULL, 0) == -1, "no buffer");
}

/* Overwriting replaces the file whole. */
static void check_overwrite(void)
{
  double a[4] = {1, 2, 3, 4}, b[2] = {9, 8};
  char err[256];
  CHECK(dcc_nrrd_write(in_dir("o.nrrd"), DCC_NRRD_DOUBLE, 1, (const int[]){4}, NULL, a, err, sizeof err) == 0, "%s", err);
  CHECK(dcc_nrrd_write(in_dir("o.nrrd"), DCC_NRRD_DOUBLE, 1, (const int[]){2}, NULL, b, err, sizeof err) == 0, "%s", err);
  dcc_image img;
  if (dcc_image_load(&img, "o", in_dir("o.nrrd"), 1, 1, err, sizeof err) == 0) {
    CHECK(img.size[0] == 2 && img.data[0] == 9 && img.data[1] == 8, "overwritten");
    dcc_image_free(&img);
  } else {
    CHECK(0, "%s", err);
  }
}

int main(void)
{
  const char *tmp = getenv("TMPDIR") ? getenv("TMPDIR") : "/tmp";
  snprintf(dir, sizeof dir, "%s/dcc-nrrd-XXXXXX", tmp);
  if (!mkdtemp(dir)) {
    perror("mkdtemp");
    return 1;
  }
  check_vector_image();
  check_types();
  check_errors();
  check_overwrite();
  /* vec.nrrd, t.nrrd, o.nrrd, zero.nrrd and nothing else (no temporaries, no failed outputs) */
  CHECK(dir_entries() == 4, "%d files left in %s", dir_entries(), dir);
  unlink(in_dir("vec.nrrd")), unlink(in_dir("t.nrrd")), unlink(in_dir("o.nrrd")), unlink(in_dir("zero.nrrd"));
  rmdir(dir);
  return check_report("test_nrrd_roundtrip");
}
