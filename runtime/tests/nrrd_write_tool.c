/* nrrd_write_tool.c - write one NRRD of each output type into a directory.
 *
 * usage: nrrd_write_tool DIR
 * Files (sizes fastest first; sample k of each is given by the formula,
 * which tests/runtime/test_nrrd_write.py reproduces):
 *   u8.nrrd   uint8  [5,4]     no kinds          (37k) mod 256
 *   i32.nrrd  int32  [3,7]     3-vector list     1000k - 5000
 *   i64.nrrd  int64  [2,3,4]   2-vector space space  (k-10) * 2^40
 *   f32.nrrd  float  [9,2,3]   3D-matrix space space 0.25k - 1
 *   f64.nrrd  double [4,6]     2D-matrix ???     sin(k)
 * Exit 0 when every write returned 0. */
#include "dcc/runtime.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static int write_one(const char *dir, const char *file, int type, int naxes, const int *sizes,
                     const char *const *kinds, const void *data)
{
  char path[4096], err[512];
  snprintf(path, sizeof path, "%s/%s", dir, file);
  if (dcc_nrrd_write(path, type, naxes, sizes, kinds, data, err, sizeof err) != 0) {
    fprintf(stderr, "%s\n", err);
    return 1;
  }
  return 0;
}

int main(int argc, char **argv)
{
  if (argc != 2)
    return 2;
  const char *dir = argv[1];
  uint8_t u8[20];
  int32_t i32[21];
  int64_t i64[24];
  float f32[54];
  double f64[24];
  for (int k = 0; k < 20; k++)
    u8[k] = (uint8_t)((37 * k) % 256);
  for (int k = 0; k < 21; k++)
    i32[k] = 1000 * k - 5000;
  for (int k = 0; k < 24; k++)
    i64[k] = (int64_t)(k - 10) * ((int64_t)1 << 40);
  for (int k = 0; k < 54; k++)
    f32[k] = 0.25f * (float)k - 1.0f;
  for (int k = 0; k < 24; k++)
    f64[k] = sin((double)k);
  int bad = 0;
  bad += write_one(dir, "u8.nrrd", DCC_NRRD_UINT8, 2, (const int[]){5, 4}, NULL, u8);
  bad += write_one(dir, "i32.nrrd", DCC_NRRD_INT32, 2, (const int[]){3, 7},
                   (const char *const[]){"3-vector", "list"}, i32);
  bad += write_one(dir, "i64.nrrd", DCC_NRRD_INT64, 3, (const int[]){2, 3, 4},
                   (const char *const[]){"2-vector", "space", "space"}, i64);
  bad += write_one(dir, "f32.nrrd", DCC_NRRD_FLOAT, 3, (const int[]){9, 2, 3},
                   (const char *const[]){"3D-matrix", "space", "space"}, f32);
  bad += write_one(dir, "f64.nrrd", DCC_NRRD_DOUBLE, 2, (const int[]){4, 6},
                   (const char *const[]){"2D-matrix", NULL}, f64);
  return bad ? 1 : 0;
}
