/* intops.h - the program's int arithmetic (+ - * / %, unary -, abs), checked.
 *
 * Results are C's (two's complement, `/` truncating toward zero, `%` taking the
 * sign of the dividend) wherever C defines them.  Where C does not - overflow of
 * the int type, division or remainder by zero, -INT_MIN - the operation stops the
 * run with a run-time error naming it, its operands and its source position
 * (dcc_fail: "error in strand 3 (update, superstep 0): p.diderot:4:12: integer
 * division by zero in 7 / 0"), and yields 0 meanwhile.  INT_MIN % -1 is 0.
 * Included by dcc/runtime.h after dcc/world.h (dcc_ctx, dcc_fail). */
#ifndef DCC_INTOPS_H
#define DCC_INTOPS_H

static inline dcc_int dcc_int_fail(dcc_ctx *X, const char *site, const char *what, dcc_int a, const char *op,
                                   dcc_int b)
{
  dcc_fail(X, "%s: integer %s in %lld %s %lld", site, what, (long long)a, op, (long long)b);
  return 0;
}

static inline dcc_int dcc_int_fail1(dcc_ctx *X, const char *site, const char *op, dcc_int a)
{
  dcc_fail(X, "%s: integer overflow in %s(%lld)", site, op, (long long)a);
  return 0;
}

static inline dcc_int dcc_iadd_ck(dcc_ctx *X, const char *site, dcc_int a, dcc_int b)
{
  dcc_int r;
  return __builtin_expect(__builtin_add_overflow(a, b, &r), 0) ? dcc_int_fail(X, site, "overflow", a, "+", b) : r;
}

static inline dcc_int dcc_isub_ck(dcc_ctx *X, const char *site, dcc_int a, dcc_int b)
{
  dcc_int r;
  return __builtin_expect(__builtin_sub_overflow(a, b, &r), 0) ? dcc_int_fail(X, site, "overflow", a, "-", b) : r;
}

static inline dcc_int dcc_imul_ck(dcc_ctx *X, const char *site, dcc_int a, dcc_int b)
{
  dcc_int r;
  return __builtin_expect(__builtin_mul_overflow(a, b, &r), 0) ? dcc_int_fail(X, site, "overflow", a, "*", b) : r;
}

static inline dcc_int dcc_idiv_ck(dcc_ctx *X, const char *site, dcc_int a, dcc_int b)
{
  if (__builtin_expect(b == 0, 0))
    return dcc_int_fail(X, site, "division by zero", a, "/", b);
  if (__builtin_expect(b == -1 && a == DCC_INT_MIN, 0))
    return dcc_int_fail(X, site, "overflow", a, "/", b);
  return a / b;
}

static inline dcc_int dcc_imod_ck(dcc_ctx *X, const char *site, dcc_int a, dcc_int b)
{
  if (__builtin_expect(b == 0, 0))
    return dcc_int_fail(X, site, "division by zero", a, "%", b);
  return b == -1 ? 0 : a % b;
}

static inline dcc_int dcc_ineg_ck(dcc_ctx *X, const char *site, dcc_int a)
{
  return __builtin_expect(a == DCC_INT_MIN, 0) ? dcc_int_fail1(X, site, "-", a) : -a;
}

static inline dcc_int dcc_iabs_ck(dcc_ctx *X, const char *site, dcc_int a)
{
  return __builtin_expect(a == DCC_INT_MIN, 0) ? dcc_int_fail1(X, site, "abs", a) : (a < 0 ? -a : a);
}

#endif
