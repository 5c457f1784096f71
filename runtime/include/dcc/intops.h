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

/* Each returns C's result, or fails (dcc_fail) and returns 0.  Out of line
 * (runtime/src/intops.c): a tool-written sum of 3000 ints then builds in seconds,
 * not minutes (GCC -O3 on 3000 inlined overflow branches in one function). */
dcc_int dcc_iadd_ck(dcc_ctx *X, const char *site, dcc_int a, dcc_int b);
dcc_int dcc_isub_ck(dcc_ctx *X, const char *site, dcc_int a, dcc_int b);
dcc_int dcc_imul_ck(dcc_ctx *X, const char *site, dcc_int a, dcc_int b);
dcc_int dcc_idiv_ck(dcc_ctx *X, const char *site, dcc_int a, dcc_int b);
dcc_int dcc_imod_ck(dcc_ctx *X, const char *site, dcc_int a, dcc_int b);
dcc_int dcc_ineg_ck(dcc_ctx *X, const char *site, dcc_int a);
dcc_int dcc_iabs_ck(dcc_ctx *X, const char *site, dcc_int a);

#endif
