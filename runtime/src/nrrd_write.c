/* nrrd_write.c - write program outputs as raw little-endian NRRD files.
 *
 * The header is the minimal NRRD0004 one the original writes for outputs
 * (reference-semantics 5.7): type, dimension, sizes, optional kinds, endian
 * and encoding, then a blank line and the samples.  The file is first
 * written under a fresh temporary name in the same directory ("<path>.tmp-
 * <pid>-<n>", created with O_EXCL) and renamed over `path` only when every
 * byte is written, so readers never see a partial file and a failed write
 * leaves nothing behind.  That is for regular files (or new names); a
 * symbolic link is followed (its target is replaced, not the link), and
 * anything else that exists - /dev/null, a FIFO, a terminal - is written to
 * directly, never replaced.  Every write error (ENOSPC, /dev/full) fails.
 * The path "-" is standard output.  A signal that ends the run while a
 * temporary file exists (SIGINT, SIGTERM, SIGHUP, SIGXFSZ) removes it first.
 */
#define _XOPEN_SOURCE 700 /* realpath, lstat */
#include "dcc/runtime.h"

#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

static const char *const type_names[] = {"uint8", "int32", "int64", "float", "double"};

size_t dcc_nrrd_type_size(int type)
{
  static const size_t sizes[] = {1, 4, 8, 4, 8};
  return (type >= DCC_NRRD_UINT8 && type <= DCC_NRRD_DOUBLE) ? sizes[type] : 0;
}

#ifdef __GNUC__
__attribute__((format(printf, 3, 4)))
#endif
static int fail(char *err, size_t errlen, const char *fmt, ...)
{
  if (err && errlen) {
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(err, errlen, fmt, ap);
    va_end(ap);
  }
  return -1;
}

static int host_is_big_endian(void)
{
  const uint16_t one = 1;
  unsigned char b;
  memcpy(&b, &one, 1);
  return b == 0;
}

/* Writes n samples of `tsize` bytes, byte-swapping on big-endian hosts. */
static int write_samples(FILE *f, const unsigned char *data, size_t n, size_t tsize)
{
  if (tsize == 1 || !host_is_big_endian())
    return fwrite(data, tsize, n, f) == n ? 0 : -1;
  unsigned char chunk[4096];
  size_t per = sizeof chunk / tsize;
  for (size_t i = 0; i < n; i += per) {
    size_t m = n - i < per ? n - i : per;
    for (size_t k = 0; k < m; k++)
      for (size_t b = 0; b < tsize; b++)
        chunk[k * tsize + b] = data[(i + k) * tsize + tsize - 1 - b];
    if (fwrite(chunk, tsize, m, f) != m)
      return -1;
  }
  return 0;
}

static void write_header(FILE *f, int type, int naxes, const int *sizes, const char *const *kinds)
{
  fprintf(f, "NRRD0004\n");
  fprintf(f, "# Complete NRRD file format specification at:\n");
  fprintf(f, "# http://teem.sourceforge.net/nrrd/format.html\n");
  fprintf(f, "type: %s\ndimension: %d\nsizes:", type_names[type], naxes);
  for (int i = 0; i < naxes; i++)
    fprintf(f, " %d", sizes[i]);
  int any_kind = 0;
  for (int i = 0; kinds && i < naxes; i++)
    any_kind |= kinds[i] != NULL;
  if (any_kind) {
    fprintf(f, "\nkinds:");
    for (int i = 0; i < naxes; i++)
      fprintf(f, " %s", kinds[i] ? kinds[i] : "???");
  }
  fprintf(f, "\nendian: little\nencoding: raw\n\n");
}

/* A kind is one word of visible characters. */
static int valid_kind(const char *k)
{
  if (!*k)
    return 0;
  for (; *k; k++)
    if (*k <= ' ' || *k >= 127)
      return 0;
  return 1;
}

static int check_args(const char *path, int type, int naxes, const int *sizes,
                      const char *const *kinds, size_t *count, char *err, size_t errlen)
{
  if (dcc_nrrd_type_size(type) == 0)
    return fail(err, errlen, "cannot write '%s': unknown sample type %d", path, type);
  if (naxes < 1 || naxes > 16)
    return fail(err, errlen, "cannot write '%s': %d axes (must be 1..16)", path, naxes);
  size_t n = 1;
  for (int i = 0; i < naxes; i++) {
    if (sizes[i] < 0)
      return fail(err, errlen, "cannot write '%s': axis %d has size %d", path, i, sizes[i]);
    if (n && (size_t)sizes[i] > SIZE_MAX / 8 / n)
      return fail(err, errlen, "cannot write '%s': sizes too large", path);
    n *= (size_t)sizes[i];
    if (kinds && kinds[i] && !valid_kind(kinds[i]))
      return fail(err, errlen, "cannot write '%s': axis %d has a bad kind", path, i);
  }
  *count = n;
  return 0;
}

/* ---- the temporary file, removed by a signal that ends the run ---- */

static char *volatile pending_tmp;
static const int guard_signals[] = {SIGINT, SIGTERM, SIGHUP, SIGXFSZ};
#define NGUARD ((int)(sizeof guard_signals / sizeof guard_signals[0]))

static void remove_pending(int sig)
{
  char *t = pending_tmp;
  if (t)
    unlink(t);
  raise(sig); /* SA_RESETHAND: the default action (termination) once this returns */
}

/* Installs remove_pending for the signals whose action is the default one. */
static void guard_begin(struct sigaction *old)
{
  struct sigaction sa;
  memset(&sa, 0, sizeof sa);
  sa.sa_handler = remove_pending;
  sa.sa_flags = SA_RESETHAND;
  sigemptyset(&sa.sa_mask);
  for (int k = 0; k < NGUARD; k++) {
    sigaction(guard_signals[k], NULL, &old[k]);
    if (old[k].sa_handler == SIG_DFL)
      sigaction(guard_signals[k], &sa, NULL);
  }
}

static void guard_end(const struct sigaction *old)
{
  for (int k = 0; k < NGUARD; k++)
    if (old[k].sa_handler == SIG_DFL)
      sigaction(guard_signals[k], &old[k], NULL);
}

/* Creates a fresh temporary file next to path; *tmp is malloc'd. */
static FILE *open_temp(const char *path, char **tmp)
{
  static atomic_int counter = 0;
  size_t len = strlen(path) + 48;
  *tmp = malloc(len);
  if (!*tmp)
    return NULL;
  for (int tries = 0; tries < 100; tries++) {
    snprintf(*tmp, len, "%s.tmp-%ld-%d", path, (long)getpid(), atomic_fetch_add(&counter, 1));
    pending_tmp = *tmp;
    int fd = open(*tmp, O_WRONLY | O_CREAT | O_EXCL, 0666);
    if (fd < 0)
      pending_tmp = NULL;
    if (fd >= 0) {
      FILE *f = fdopen(fd, "wb");
      if (!f) {
        close(fd);
        unlink(*tmp);
      }
      return f;
    }
    if (errno != EEXIST)
      break;
  }
  return NULL;
}

/* Header and samples to an open stream; 0, or -1 with errno set. */
static int write_all(FILE *f, int type, int naxes, const int *sizes, const char *const *kinds,
                     const void *data, size_t count)
{
  write_header(f, type, naxes, sizes, kinds);
  if (write_samples(f, data, count, dcc_nrrd_type_size(type)) != 0 || fflush(f) != 0 || ferror(f))
    return -1;
  return 0;
}

/* Writes to standard output ("-o -"). */
static int write_stdout(int type, int naxes, const int *sizes, const char *const *kinds, const void *data,
                        size_t count, char *err, size_t errlen)
{
  if (write_all(stdout, type, naxes, sizes, kinds, data, count) != 0)
    return fail(err, errlen, "cannot write to standard output: %s", strerror(errno));
  return 0;
}

/* Writes straight into an existing non-regular file (a device or a FIFO). */
static int write_stream(const char *path, int type, int naxes, const int *sizes,
                        const char *const *kinds, const void *data, size_t count, char *err, size_t errlen)
{
  FILE *f = fopen(path, "wb");
  if (!f)
    return fail(err, errlen, "cannot write '%s': %s", path, strerror(errno));
  int bad = write_all(f, type, naxes, sizes, kinds, data, count);
  int e = errno;
  if (fclose(f) != 0 && !bad)
    bad = 1, e = errno;
  return bad ? fail(err, errlen, "cannot write '%s': %s", path, strerror(e)) : 0;
}

int dcc_nrrd_write(const char *path, int type, int naxes, const int *sizes,
                   const char *const *kinds, const void *data, char *err, size_t errlen)
{
  size_t count = 0;
  if (check_args(path, type, naxes, sizes, kinds, &count, err, errlen))
    return -1;
  if (strcmp(path, "-") == 0)
    return write_stdout(type, naxes, sizes, kinds, data, count, err, errlen);
  struct stat st;
  if (stat(path, &st) == 0) {
    if (S_ISDIR(st.st_mode))
      return fail(err, errlen, "cannot write '%s': it is a directory", path);
    if (!S_ISREG(st.st_mode))
      return write_stream(path, type, naxes, sizes, kinds, data, count, err, errlen);
  }
  /* a symbolic link to a regular file: replace the file it names */
  char *target = NULL;
  struct stat lst;
  if (lstat(path, &lst) == 0 && S_ISLNK(lst.st_mode)) {
    target = realpath(path, NULL);
    if (!target) /* a dangling link: create its target through it */
      return write_stream(path, type, naxes, sizes, kinds, data, count, err, errlen);
    path = target;
  }
  char *tmp = NULL;
  struct sigaction old[NGUARD];
  guard_begin(old);
  FILE *f = open_temp(path, &tmp);
  if (!f) {
    int e = errno;
    pending_tmp = NULL;
    guard_end(old);
    free(tmp);
    int rc = fail(err, errlen, "cannot write '%s': %s", path, strerror(e));
    free(target);
    return rc;
  }
  int bad = write_all(f, type, naxes, sizes, kinds, data, count);
  int e = errno;
  if (fclose(f) != 0 && !bad)
    bad = 1, e = errno;
  if (!bad && rename(tmp, path) != 0)
    bad = 1, e = errno;
  if (bad)
    unlink(tmp);
  pending_tmp = NULL;
  guard_end(old);
  free(tmp);
  int rc = bad ? fail(err, errlen, "cannot write '%s': %s", path, strerror(e)) : 0;
  free(target);
  return rc;
}

int dcc_remove_output(const char *path)
{
  struct stat st;
  if (strcmp(path, "-") == 0 || lstat(path, &st) != 0 || !S_ISREG(st.st_mode))
    return 0; /* only regular files this program wrote are removed */
  return remove(path);
}
