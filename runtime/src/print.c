/* print.c - print values the way the original's generated code does.
 *
 * The original prints through C++ iostreams in default float style with
 * precision 9 (float) or 17 (double, --double); that is printf's %.9g /
 * %.17g (shortest of %e/%f, trailing zeros dropped), e.g. 0.1f prints as
 * 0.100000001.  Booleans print as true/false; tensors as [a,b,c], nested
 * row-major: [[a,b],[c,d]] (reference-semantics 5.6).
 */
#include "dcc/runtime.h"

#include <inttypes.h>

#ifdef DCC_DOUBLE
#define REAL_DIGITS 17
#else
#define REAL_DIGITS 9
#endif

void dcc_print_real(FILE *f, dcc_real x)
{
  fprintf(f, "%.*g", REAL_DIGITS, (double)x);
}

void dcc_print_int(FILE *f, dcc_int x)
{
  fprintf(f, "%" PRId64, (int64_t)x);
}

void dcc_print_bool(FILE *f, int b)
{
  fputs(b ? "true" : "false", f);
}

/* Prints the sub-tensor at v of the given rank; returns the next element. */
static const dcc_real *print_level(FILE *f, const dcc_real *v, int rank, const int *shape)
{
  if (rank == 0) {
    dcc_print_real(f, *v);
    return v + 1;
  }
  fputc('[', f);
  for (int i = 0; i < shape[0]; i++) {
    if (i > 0)
      fputc(',', f);
    v = print_level(f, v, rank - 1, shape + 1);
  }
  fputc(']', f);
  return v;
}

void dcc_print_tensor(FILE *f, const dcc_real *v, int rank, const int *shape)
{
  print_level(f, v, rank, shape);
}
