/* test_print.c - value printing like the original (reference-semantics 5.6). */
#include "dcc/runtime.h"
#include "check.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Runs the printer into a memory buffer and compares with want. */
#define EXPECT_PRINT(want, stmt)                                   \
  do {                                                             \
    char buf[512] = "";                                            \
    FILE *f = tmpfile();                                           \
    stmt;                                                          \
    rewind(f);                                                     \
    size_t n = fread(buf, 1, sizeof buf - 1, f);                   \
    buf[n] = '\0';                                                 \
    fclose(f);                                                     \
    CHECK(strcmp(buf, want) == 0, "got '%s', want '%s'", buf, want); \
  } while (0)

int main(void)
{
#ifdef DCC_DOUBLE
  EXPECT_PRINT("0.10000000000000001", dcc_print_real(f, 0.1));
  EXPECT_PRINT("0.33333333333333331", dcc_print_real(f, 1.0 / 3.0));
  EXPECT_PRINT("10000000000", dcc_print_real(f, 1e10)); /* 11 digits: fixed */
  EXPECT_PRINT("1e+20", dcc_print_real(f, 1e20));
#else
  EXPECT_PRINT("0.100000001", dcc_print_real(f, 0.1f));
  EXPECT_PRINT("0.333333343", dcc_print_real(f, 1.0f / 3.0f));
  EXPECT_PRINT("1e+10", dcc_print_real(f, 1e10f)); /* more than 9 digits: exponent */
#endif
  EXPECT_PRINT("1", dcc_print_real(f, 1));
  EXPECT_PRINT("-2.5", dcc_print_real(f, -2.5));
  EXPECT_PRINT("inf", dcc_print_real(f, (dcc_real)INFINITY));
  EXPECT_PRINT("true", dcc_print_bool(f, 1));
  EXPECT_PRINT("false", dcc_print_bool(f, 0));
  EXPECT_PRINT("-42", dcc_print_int(f, -42));
  dcc_real v[6] = {1, 2, 3, 4, 5.5, -6};
  int shape3[1] = {3}, shape23[2] = {2, 3}, shape32[2] = {3, 2};
  EXPECT_PRINT("[1,2,3]", dcc_print_tensor(f, v, 1, shape3));
  EXPECT_PRINT("[[1,2,3],[4,5.5,-6]]", dcc_print_tensor(f, v, 2, shape23));
  EXPECT_PRINT("[[1,2],[3,4],[5.5,-6]]", dcc_print_tensor(f, v, 2, shape32));
  EXPECT_PRINT("5.5", dcc_print_tensor(f, v + 4, 0, NULL));
  double t0 = dcc_time_now();
  CHECK(dcc_time_now() >= t0, "monotonic clock");
  CHECK(dcc_cpu_time() >= 0.0, "cpu clock");
  return check_report("test_print");
}
