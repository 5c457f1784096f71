/* dcc/probe.h - loop kernels for large probe neighbourhoods (generated code).
 *
 * A probe of an image with a (2s)^d neighbourhood of nc-valued voxels loads
 * the neighbourhood into an array laid out [z][y][x][c], as in the image, and
 * evaluates the separable sum  sum_z w_z sum_y w_y sum_x w_x V[z][y][x][c]  as
 * d reductions over the fastest spatial axis.  Each reduction sums left to
 * right, w[0]*v[0] + w[1]*v[1] + ..., the order of dcc's unrolled scalar code.
 * Included at the end of dcc/runtime.h (which defines dcc_real and dcc_image).
 */
#ifndef DCC_PROBE_H
#define DCC_PROBE_H

#include "dcc/runtime.h"
#include <stddef.h>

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
 * axes 0) into out[w^d * nc], laid out [z][y][x][c]. */
static __attribute__((noinline, unused)) void dcc_load_nbhd(const dcc_image *restrict img, int d, int w, int nc, int ctl,
                                 int c0, int c1, int c2, dcc_real *restrict out)
{
  int ix[8], iy[8], iz[8];
  int wy = d > 1 ? w : 1, wz = d > 2 ? w : 1;
  for (int k = 0; k < w; k++) {
    ix[k] = dcc_ctl_index(ctl, c0 + k, img->size[0]);
    iy[k] = d > 1 ? dcc_ctl_index(ctl, c1 + k, img->size[1]) : 0;
    iz[k] = d > 2 ? dcc_ctl_index(ctl, c2 + k, img->size[2]) : 0;
  }
  size_t sy = (size_t)nc * (size_t)img->size[0], sz = sy * (size_t)img->size[1];
  for (int z = 0; z < wz; z++)
    for (int y = 0; y < wy; y++) {
      const dcc_real *row = img->data + (size_t)iz[z] * sz + (size_t)iy[y] * sy;
      for (int x = 0; x < w; x++)
        for (int c = 0; c < nc; c++)
          *out++ = row[(size_t)ix[x] * (size_t)nc + (size_t)c];
    }
}

/* out[o][c] = sum_i w[i] * in[o][i][c] for o < outer, c < nc, i < len. */
static __attribute__((noinline, unused)) void dcc_sepdot(const dcc_real *restrict in, const dcc_real *restrict w, int nc, int len,
                              int outer, dcc_real *restrict out)
{
  for (int o = 0; o < outer; o++) {
    const dcc_real *p = in + (size_t)o * (size_t)len * (size_t)nc;
    for (int c = 0; c < nc; c++) {
      dcc_real acc = w[0] * p[c];
      for (int i = 1; i < len; i++) {
        dcc_real t = w[i] * p[(size_t)i * (size_t)nc + (size_t)c];
        acc = acc + t;
      }
      out[(size_t)o * (size_t)nc + (size_t)c] = acc;
    }
  }
}

#endif /* DCC_PROBE_H */
