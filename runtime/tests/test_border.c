/* test_border.c - border control of voxel indices (reference-semantics 3).
 *
 * Without arguments: checks the documented examples and the invariants
 * (results in range, identity inside, periodicity).  With "table": prints
 * "size i clamp mirror wrap" lines for the Python oracle to compare. */
#include "dcc/runtime.h"
#include "check.h"

#include <string.h>

static void print_table(void)
{
  for (int size = 1; size <= 6; size++)
    for (int i = -25; i <= 25; i++)
      printf("%d %d %d %d %d\n", size, i, dcc_clamp_index(i, size), dcc_mirror_index(i, size),
             dcc_wrap_index(i, size));
}

static void check_examples(void)
{
  /* mirror reflects about -1/2: -1 -> 0, -2 -> 1; and about size - 1/2 */
  CHECK(dcc_mirror_index(-1, 5) == 0, "mirror(-1,5)");
  CHECK(dcc_mirror_index(-2, 5) == 1, "mirror(-2,5)");
  CHECK(dcc_mirror_index(5, 5) == 4, "mirror(5,5)");
  CHECK(dcc_mirror_index(6, 5) == 3, "mirror(6,5)");
  CHECK(dcc_mirror_index(10, 5) == 0, "mirror(10,5)");
  CHECK(dcc_wrap_index(-1, 5) == 4, "wrap(-1,5)");
  CHECK(dcc_wrap_index(-5, 5) == 0, "wrap(-5,5)");
  CHECK(dcc_wrap_index(-6, 5) == 4, "wrap(-6,5)");
  CHECK(dcc_wrap_index(7, 5) == 2, "wrap(7,5)");
  CHECK(dcc_clamp_index(-3, 5) == 0 && dcc_clamp_index(9, 5) == 4, "clamp");
}

static void check_invariants(void)
{
  for (int size = 1; size <= 9; size++) {
    for (int i = -40; i <= 40; i++) {
      int c = dcc_clamp_index(i, size), m = dcc_mirror_index(i, size), w = dcc_wrap_index(i, size);
      CHECK(c >= 0 && c < size && m >= 0 && m < size && w >= 0 && w < size, "range i=%d size=%d", i, size);
      if (i >= 0 && i < size)
        CHECK(c == i && m == i && w == i, "identity inside i=%d size=%d", i, size);
      CHECK(w == dcc_wrap_index(i + size, size), "wrap period i=%d size=%d", i, size);
      CHECK(m == dcc_mirror_index(i + 2 * size, size), "mirror period i=%d size=%d", i, size);
      CHECK(m == dcc_mirror_index(-1 - i, size), "mirror symmetry i=%d size=%d", i, size);
    }
  }
}

int main(int argc, char **argv)
{
  if (argc > 1 && strcmp(argv[1], "table") == 0) {
    print_table();
    return 0;
  }
  check_examples();
  check_invariants();
  return check_report("test_border");
}
