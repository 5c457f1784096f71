/* nrrd_probe.c - load a NRRD with dcc_image_load and print what it holds.
 *
 * usage: nrrd_probe DIM NCOMP FILE [INPUT-NAME]
 * Success (exit 0): lines "dim D ncomp C size X Y Z", "M ..." (9 values),
 * "t ..." (3), "MT ..." (9) and "data ..." (every sample), %.17g.
 * Failure (exit 3): one line "error <message>".  Exit 4 if the loader broke
 * its contract (message with a newline, or an image left non-empty). */
#include "dcc/runtime.h"

#include <stdlib.h>
#include <string.h>

static void print_reals(const char *tag, const dcc_real *v, size_t n)
{
  printf("%s", tag);
  for (size_t i = 0; i < n; i++)
    printf(" %.17g", (double)v[i]);
  printf("\n");
}

int main(int argc, char **argv)
{
  if (argc < 4) {
    fprintf(stderr, "usage: nrrd_probe DIM NCOMP FILE [INPUT-NAME]\n");
    return 2;
  }
  dcc_image img;
  char err[512];
  memset(err, 'x', sizeof err);
  const char *name = argc > 4 ? argv[4] : "img";
  if (dcc_image_load(&img, name, argv[3], atoi(argv[1]), atoi(argv[2]), err, sizeof err) != 0) {
    if (!memchr(err, '\0', sizeof err) || strchr(err, '\n') || img.data || img.dim)
      return 4;
    printf("error %s\n", err);
    return 3;
  }
  printf("dim %d ncomp %d size %d %d %d\n", img.dim, img.ncomp, img.size[0], img.size[1], img.size[2]);
  print_reals("M", img.w2i, 9);
  print_reals("t", img.w2i_t, 3);
  print_reals("MT", img.w2i_MT, 9);
  print_reals("data", img.data, (size_t)img.ncomp * img.size[0] * img.size[1] * img.size[2]);
  dcc_image_free(&img);
  return img.data == NULL ? 0 : 4;
}
