/* ---- SIMD across strands: lane types and helpers (dcc/codegen_c/templates/lanes.h) ----
 * DCC_LANES strands, one per lane of a GCC vector-extension value: dcc_lr reals,
 * dcc_lw doubles, dcc_li ints, dcc_lm masks (-1 in a lane that is on, 0 off) of
 * the width of dcc_real.  Every helper does per lane what the one-strand code
 * does (the same IEEE operation), so the lanes give the same bits. */
#ifndef DCC_LANES
/* as many lanes of dcc_real as the target's vectors hold (at most 8): wider
 * generic vectors live in memory and their compares become scalar code (8 double
 * lanes with AVX2 and 4 with SSE2 ran slower than one strand at a time).  An
 * update with double values in a float build (DCC_WIDE_LANES: sums widened to
 * double) gets as many lanes as the vectors hold doubles: Sec. 5.2's mode
 * renderer ran 0.71 s with 4 lanes and AVX2, 0.78 s with 8, and gcc took 3.2 s
 * instead of 4.7 s to compile it */
#if defined(__AVX512F__) || (defined(__AVX__) && !defined(DCC_DOUBLE) && !defined(DCC_WIDE_LANES))
#define DCC_LANES 8
#elif defined(__AVX__) || (!defined(DCC_DOUBLE) && !defined(DCC_WIDE_LANES))
#define DCC_LANES 4
#else
#define DCC_LANES 2
#endif
#endif
#include <stdint.h>
#ifdef DCC_DOUBLE
typedef int64_t dcc_lmask_t;
#else
typedef int32_t dcc_lmask_t;
#endif
typedef dcc_real dcc_lr __attribute__((vector_size(DCC_LANES * sizeof(dcc_real))));
typedef double dcc_lw __attribute__((vector_size(DCC_LANES * sizeof(double))));
typedef dcc_int dcc_li __attribute__((vector_size(DCC_LANES * sizeof(dcc_int))));
typedef dcc_lmask_t dcc_lm __attribute__((vector_size(DCC_LANES * sizeof(dcc_lmask_t))));
typedef int64_t dcc_lwm __attribute__((vector_size(DCC_LANES * sizeof(int64_t))));
#ifdef DCC_DOUBLE
typedef int64_t dcc_lrm __attribute__((vector_size(DCC_LANES * sizeof(int64_t))));
#else
typedef int32_t dcc_lrm __attribute__((vector_size(DCC_LANES * sizeof(int32_t))));
#endif

/* Target primitives: float lanes with AVX (ptest, round, AVX2 gather) through
 * GCC's builtins (immintrin.h alone costs 0.12 s per compile), clang's through
 * immintrin.h; double lanes with AVX-512 through immintrin.h.  Elsewhere the
 * helpers below are loops over the lanes. */
#if DCC_LANES == 8 && !defined(DCC_DOUBLE) && defined(__AVX__)
#ifdef __clang__
#include <immintrin.h>
#define DCC_TESTZ(m) _mm256_testz_si256((__m256i)(m), (__m256i)(m))
#define DCC_FLOOR(a) ((dcc_lr)_mm256_floor_ps((__m256)(a)))
#if defined(__AVX2__) && !defined(DCC_LONG_INT)
#define DCC_GATHER(d, o, m) ((dcc_lr)_mm256_mask_i32gather_ps(_mm256_setzero_ps(), (d), (__m256i)(o), (__m256)(m), 4))
#endif
#else
typedef float dcc_v8sf __attribute__((vector_size(32)));
typedef int dcc_v8si __attribute__((vector_size(32)));
typedef long long dcc_v4di __attribute__((vector_size(32)));
#define DCC_TESTZ(m) __builtin_ia32_ptestz256((dcc_v4di)(m), (dcc_v4di)(m))
#define DCC_FLOOR(a) ((dcc_lr)__builtin_ia32_roundps256((dcc_v8sf)(a), 0x01))
#if defined(__AVX2__) && !defined(DCC_LONG_INT)
#define DCC_GATHER(d, o, m) ((dcc_lr)__builtin_ia32_gathersiv8sf((dcc_v8sf){0}, (d), (dcc_v8si)(o), (dcc_v8sf)(m), 4))
#endif
#endif
#elif DCC_LANES == 8 && defined(DCC_DOUBLE) && defined(__AVX512F__)
#include <immintrin.h>
#define DCC_TESTZ(m) (_mm512_test_epi64_mask((__m512i)(m), (__m512i)(m)) == 0)
#define DCC_FLOOR(a) ((dcc_lr)_mm512_roundscale_pd((__m512d)(a), _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC))
#ifndef DCC_LONG_INT
#define DCC_GATHER(d, o, m) ((dcc_lr)_mm512_mask_i32gather_pd(_mm512_setzero_pd(), \
    _mm512_test_epi64_mask((__m512i)(m), (__m512i)(m)), (__m256i)(o), (d), 8))
#endif
#endif

static inline dcc_lr dcc_splat_r(dcc_real x)
{
    dcc_lr v = {0};
    for (int l = 0; l < DCC_LANES; l++) v[l] = x;
    return v;
}
static inline dcc_lw dcc_splat_w(double x)
{
    dcc_lw v = {0};
    for (int l = 0; l < DCC_LANES; l++) v[l] = x;
    return v;
}
static inline dcc_li dcc_splat_i(dcc_int x)
{
    dcc_li v = {0};
    for (int l = 0; l < DCC_LANES; l++) v[l] = x;
    return v;
}
static inline dcc_lm dcc_splat_b(int x)
{
    return (dcc_lm){0} - (dcc_lmask_t)(x != 0);
}
/* m ? a : b, lane by lane (bit selection: exact for every value, NaNs included) */
static inline dcc_lr dcc_bl_r(dcc_lm m, dcc_lr a, dcc_lr b)
{
    dcc_lrm k = (dcc_lrm)m;
    return (dcc_lr)(((dcc_lrm)a & k) | ((dcc_lrm)b & ~k));
}
static inline dcc_lw dcc_bl_w(dcc_lm m, dcc_lw a, dcc_lw b)
{
    dcc_lwm k = __builtin_convertvector(m, dcc_lwm);
    return (dcc_lw)(((dcc_lwm)a & k) | ((dcc_lwm)b & ~k));
}
static inline dcc_li dcc_bl_i(dcc_lm m, dcc_li a, dcc_li b)
{
    dcc_li k = __builtin_convertvector(m, dcc_li);
    return (a & k) | (b & ~k);
}
static inline dcc_lm dcc_bl_b(dcc_lm m, dcc_lm a, dcc_lm b)
{
    return (a & m) | (b & ~m);
}
#ifdef DCC_TESTZ
static inline int dcc_any(dcc_lm m)
{
    return !DCC_TESTZ(m);
}
#else
static inline int dcc_any(dcc_lm m)
{
    dcc_lmask_t acc = 0;
    for (int l = 0; l < DCC_LANES; l++) acc |= m[l];
    return acc != 0;
}
#endif
/* a libm function per lane (gcc makes sqrt and fabs vector instructions) */
#define DCC_LANE_FN(name, T, fn)                                                 \
    static inline T name(T a)                                                    \
    {                                                                            \
        T r = a;                                                                 \
        for (int l = 0; l < DCC_LANES; l++) r[l] = fn(a[l]);                     \
        return r;                                                                \
    }
DCC_LANE_FN(dcc_lsqrt_r, dcc_lr, DCC_MATH(sqrt))
DCC_LANE_FN(dcc_lsqrt_w, dcc_lw, sqrt)
DCC_LANE_FN(dcc_labs_r, dcc_lr, DCC_MATH(fabs))
DCC_LANE_FN(dcc_labs_w, dcc_lw, fabs)
#ifdef DCC_FLOOR
static inline dcc_lr dcc_lfloor(dcc_lr a)
{
    return DCC_FLOOR(a);
}
#else
static inline dcc_lr dcc_lfloor(dcc_lr a)
{
    dcc_lr r = a;
    for (int l = 0; l < DCC_LANES; l++) r[l] = DCC_MATH(floor)(a[l]);
    return r;
}
#endif
/* dcc_ifloor per lane: NaN and far-out positions map to an index no probe accepts */
static inline dcc_li dcc_lifloor(dcc_lr a)
{
    dcc_lr f = dcc_lfloor(a);
    dcc_lm ok = (f >= (dcc_real)-1e8) & (f <= (dcc_real)1e8);
    dcc_li i = __builtin_convertvector(dcc_bl_r(ok, f, dcc_splat_r(0)), dcc_li);
    return dcc_bl_i(ok, i, dcc_splat_i(-100000000));
}
/* data[off] in the lanes of m, 0 elsewhere */
#ifdef DCC_GATHER
static inline dcc_lr dcc_lgather(const dcc_real *data, dcc_li off, dcc_lm m)
{
    return DCC_GATHER(data, off, m);
}
#else
static inline dcc_lr dcc_lgather(const dcc_real *data, dcc_li off, dcc_lm m)
{
    dcc_lr r = {0};
    for (int l = 0; l < DCC_LANES; l++) r[l] = m[l] ? data[off[l]] : (dcc_real)0;
    return r;
}
#endif
/* The rows of n voxel values at off[l] as n lane vectors, by n gathers */
static inline void dcc_lgathers(const dcc_real *data, dcc_li off, dcc_lm m, int n, dcc_lr *out)
{
    for (int k = 0; k < n; k++) out[k] = dcc_lgather(data + k, off, m);
}
/* The rows of n (2 or 4) voxel values at off[l] as n lane vectors: with 8 float
 * lanes, eight row loads and a transposition (the row's gathers are microcoded
 * on AMD's cores; the lanes that do not load have offset 0 and read the image's
 * first values, which no lane uses), elsewhere n gathers. */
#if DCC_LANES == 8 && !defined(DCC_DOUBLE) && defined(__has_builtin)
#if __has_builtin(__builtin_shufflevector)
#define DCC_ROWS 1
#endif
#endif
#ifdef DCC_ROWS
typedef float dcc_f4 __attribute__((vector_size(16)));
typedef float dcc_f2 __attribute__((vector_size(8)));
static inline void dcc_lrows4(const dcc_real *data, dcc_li off, dcc_lm m, dcc_lr *out)
{
    (void)m;
    dcc_f4 r[8];
    for (int l = 0; l < 8; l++) memcpy(&r[l], data + off[l], sizeof r[l]);
    dcc_lr a0 = __builtin_shufflevector(r[0], r[4], 0, 1, 2, 3, 4, 5, 6, 7);
    dcc_lr a1 = __builtin_shufflevector(r[1], r[5], 0, 1, 2, 3, 4, 5, 6, 7);
    dcc_lr a2 = __builtin_shufflevector(r[2], r[6], 0, 1, 2, 3, 4, 5, 6, 7);
    dcc_lr a3 = __builtin_shufflevector(r[3], r[7], 0, 1, 2, 3, 4, 5, 6, 7);
    dcc_lr t0 = __builtin_shufflevector(a0, a1, 0, 8, 1, 9, 4, 12, 5, 13);
    dcc_lr t1 = __builtin_shufflevector(a0, a1, 2, 10, 3, 11, 6, 14, 7, 15);
    dcc_lr t2 = __builtin_shufflevector(a2, a3, 0, 8, 1, 9, 4, 12, 5, 13);
    dcc_lr t3 = __builtin_shufflevector(a2, a3, 2, 10, 3, 11, 6, 14, 7, 15);
    out[0] = __builtin_shufflevector(t0, t2, 0, 1, 8, 9, 4, 5, 12, 13);
    out[1] = __builtin_shufflevector(t0, t2, 2, 3, 10, 11, 6, 7, 14, 15);
    out[2] = __builtin_shufflevector(t1, t3, 0, 1, 8, 9, 4, 5, 12, 13);
    out[3] = __builtin_shufflevector(t1, t3, 2, 3, 10, 11, 6, 7, 14, 15);
}
static inline void dcc_lrows2(const dcc_real *data, dcc_li off, dcc_lm m, dcc_lr *out)
{
    (void)m;
    dcc_f2 r[8];
    for (int l = 0; l < 8; l++) memcpy(&r[l], data + off[l], sizeof r[l]);
    dcc_f4 p0 = __builtin_shufflevector(r[0], r[1], 0, 1, 2, 3), p1 = __builtin_shufflevector(r[2], r[3], 0, 1, 2, 3);
    dcc_f4 p2 = __builtin_shufflevector(r[4], r[5], 0, 1, 2, 3), p3 = __builtin_shufflevector(r[6], r[7], 0, 1, 2, 3);
    dcc_lr a = __builtin_shufflevector(p0, p1, 0, 1, 2, 3, 4, 5, 6, 7);
    dcc_lr b = __builtin_shufflevector(p2, p3, 0, 1, 2, 3, 4, 5, 6, 7);
    out[0] = __builtin_shufflevector(a, b, 0, 2, 4, 6, 8, 10, 12, 14);
    out[1] = __builtin_shufflevector(a, b, 1, 3, 5, 7, 9, 11, 13, 15);
}
#else
#define dcc_lrows4(data, off, m, out) dcc_lgathers(data, off, m, 4, out)
#define dcc_lrows2(data, off, m, out) dcc_lgathers(data, off, m, 2, out)
#endif
/* the lanes compute voxel offsets in dcc_int: an image of 2^31 values or more
 * runs one strand at a time */
static inline int dcc_image_fits_lanes(const dcc_image *img)
{
    return (double)img->ncomp * img->size[0] * img->size[1] * img->size[2] < 2147483647.0;
}
