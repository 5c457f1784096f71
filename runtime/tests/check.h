/* check.h - a minimal assertion helper for the runtime's C tests. */
#ifndef DCC_TEST_CHECK_H
#define DCC_TEST_CHECK_H

#include <stdio.h>

static int check_failures = 0;

/* Records (and reports) a failed condition without stopping the test. */
#define CHECK(cond, ...)                                                  \
  do {                                                                    \
    if (!(cond)) {                                                        \
      fprintf(stderr, "%s:%d: check failed: %s: ", __FILE__, __LINE__, #cond); \
      fprintf(stderr, __VA_ARGS__);                                       \
      fputc('\n', stderr);                                                \
      check_failures++;                                                   \
    }                                                                     \
  } while (0)

/* Exit status of a test: 0 when every check held. */
static int check_report(const char *name)
{
  if (check_failures)
    fprintf(stderr, "%s: %d check(s) failed\n", name, check_failures);
  else
    printf("%s: ok\n", name);
  return check_failures ? 1 : 0;
}

#endif
