/* intops.c - the checked int arithmetic of generated programs (dcc/intops.h). */
#include "dcc/runtime.h"

__attribute__((cold))
static dcc_int fail2(dcc_ctx *X, const char *site, const char *what, dcc_int a, const char *op, dcc_int b)
{
  dcc_fail(X, "%s: integer %s in %lld %s %lld", site, what, (long long)a, op, (long long)b);
  return 0;
}

static dcc_int fail1(dcc_ctx *X, const char *site, const char *op, dcc_int a)
{
  dcc_fail(X, "%s: integer overflow in %s(%lld)", site, op, (long long)a);
  return 0;
}

dcc_int dcc_iadd_ck(dcc_ctx *X, const char *site, dcc_int a, dcc_int b)
{
  dcc_int r;
  return __builtin_expect(__builtin_add_overflow(a, b, &r), 0) ? fail2(X, site, "overflow", a, "+", b) : r;
}

dcc_int dcc_isub_ck(dcc_ctx *X, const char *site, dcc_int a, dcc_int b)
{
  dcc_int r;
  return __builtin_expect(__builtin_sub_overflow(a, b, &r), 0) ? fail2(X, site, "overflow", a, "-", b) : r;
}

dcc_int dcc_imul_ck(dcc_ctx *X, const char *site, dcc_int a, dcc_int b)
{
  dcc_int r;
  return __builtin_expect(__builtin_mul_overflow(a, b, &r), 0) ? fail2(X, site, "overflow", a, "*", b) : r;
}

dcc_int dcc_idiv_ck(dcc_ctx *X, const char *site, dcc_int a, dcc_int b)
{
  if (__builtin_expect(b == 0, 0))
    return fail2(X, site, "division by zero", a, "/", b);
  if (__builtin_expect(b == -1 && a == DCC_INT_MIN, 0))
    return fail2(X, site, "overflow", a, "/", b);
  return a / b;
}

dcc_int dcc_imod_ck(dcc_ctx *X, const char *site, dcc_int a, dcc_int b)
{
  if (__builtin_expect(b == 0, 0))
    return fail2(X, site, "division by zero", a, "%", b);
  return b == -1 ? 0 : a % b;
}

dcc_int dcc_ineg_ck(dcc_ctx *X, const char *site, dcc_int a)
{
  return __builtin_expect(a == DCC_INT_MIN, 0) ? fail1(X, site, "-", a) : -a;
}

dcc_int dcc_iabs_ck(dcc_ctx *X, const char *site, dcc_int a)
{
  return __builtin_expect(a == DCC_INT_MIN, 0) ? fail1(X, site, "abs", a) : (a < 0 ? -a : a);
}
