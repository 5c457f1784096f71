/* dcc/probe.h - loop kernels for large probe neighbourhoods (generated code).
 *
 * A probe of an image with a (2s)^d neighbourhood of nc-valued voxels loads
 * the neighbourhood into an array laid out [z][y][x][c] (z slowest, as in the
 * image), and evaluates the separable sum  sum_x w_x sum_y w_y sum_z w_z
 * V[z][y][x][c]  as d reductions, each over the slowest axis left (z, then y,
 * then x): every output element is one contiguous-stride sum, so the loops run
 * on whole vectors of elements.  Each element's sum is left to right,
 * w[0]*v[0] + w[1]*v[1] + ... (dcc's unrolled scalar code of smaller probes sums
 * the axes the other way round, x innermost).
 * Included at the end of dcc/runtime.h (which defines dcc_real and dcc_image).
 */
#ifndef DCC_PROBE_H
#define DCC_PROBE_H

#include "dcc/runtime.h"
#include <stddef.h>
#include <string.h>

/* Index control of probe loads: none (the caller proved the support inside),
 * safe (clamped; the caller turns the result into NaN when outside), clamp,
 * mirror, wrap (border control). */
enum { DCC_CTL_NONE, DCC_CTL_SAFE, DCC_CTL_CLAMP, DCC_CTL_MIRROR, DCC_CTL_WRAP };

static inline int dcc_ctl_index(int ctl, int i, int size)
{
  switch (ctl) {
  case DCC_CTL_NONE: return i;
  case DCC_CTL_MIRROR: return dcc_mirror_index(i, size);
  case DCC_CTL_WRAP: return dcc_wrap_index(i, size);
  default: return dcc_clamp_index(i, size);
  }
}

/* The w^d neighbourhood (w <= 8) whose lowest corner is (c0, c1, c2) (unused
 * axes 0) into out[w^d * nc], laid out [z][y][x][c], the image's own order: a
 * row of w voxels along x is one memcpy where its indices are consecutive (the
 * transposed layout [x][y][z][c], voxel by voxel, took 18-41% of the time of
 * the c4hexic renderers), voxel by voxel where border control breaks it. */
static __attribute__((noinline, unused)) void dcc_load_nbhd(const dcc_image *restrict img, int d, int w, int nc,
                                                           int ctl, int c0, int c1, int c2, dcc_real *restrict out)
{
  int ix[8], iy[8], iz[8];
  int wy = d > 1 ? w : 1, wz = d > 2 ? w : 1;
  int whole = 1;
  for (int k = 0; k < w; k++) {
    ix[k] = dcc_ctl_index(ctl, c0 + k, img->size[0]);
    iy[k] = d > 1 ? dcc_ctl_index(ctl, c1 + k, img->size[1]) : 0;
    iz[k] = d > 2 ? dcc_ctl_index(ctl, c2 + k, img->size[2]) : 0;
    whole &= ix[k] == ix[0] + k;
  }
  size_t sy = (size_t)nc * (size_t)img->size[0], sz = sy * (size_t)img->size[1];
  size_t rw = (size_t)w * (size_t)nc;
  for (int z = 0; z < wz; z++)
    for (int y = 0; y < wy; y++) {
      const dcc_real *row = img->data + (size_t)iz[z] * sz + (size_t)iy[y] * sy;
      dcc_real *o = out + (size_t)(z * wy + y) * rw;
      if (whole)
        memcpy(o, row + (size_t)ix[0] * (size_t)nc, rw * sizeof(dcc_real));
      else
        for (int x = 0; x < w; x++)
          memcpy(o + (size_t)x * (size_t)nc, row + (size_t)ix[x] * (size_t)nc, (size_t)nc * sizeof(dcc_real));
    }
}

/* out[j] = sum_i w[i] * in[i][j] for j < m, i < len (the reduction over the
 * slowest axis of in[len][m]), each sum left to right: dcc_sepdot in dcc_real,
 * dcc_sepdot_wide in double (the probes that feed formulas evaluated in double). */
#define DCC_SEPDOT(name, S, T)                                                                 \
  static __attribute__((noinline, unused)) void name(const S *restrict in, const T *restrict w, \
                                                     int m, int len, T *restrict out)           \
  {                                                                                            \
    const T w0 = w[0];                                                                         \
    for (int j = 0; j < m; j++)                                                                \
      out[j] = w0 * (T)in[j];                                                                  \
    for (int i = 1; i < len; i++) {                                                            \
      const T wi = w[i];                                                                       \
      const S *p = in + (size_t)i * (size_t)m;                                                 \
      for (int j = 0; j < m; j++) {                                                            \
        T t = wi * (T)p[j];                                                                    \
        out[j] = out[j] + t;                                                                   \
      }                                                                                        \
    }                                                                                          \
  }
DCC_SEPDOT(dcc_sepdot, dcc_real, dcc_real)
DCC_SEPDOT(dcc_sepdot_wide, double, double)
/* dcc_sepdot_wide of the neighbourhood widened to double, each value widened as it
 * is read (exact: the same sums as widening the array first). */
DCC_SEPDOT(dcc_sepdot_widen, dcc_real, double)

#endif /* DCC_PROBE_H */
