/* image.c - load a NRRD file as a Diderot image (reference-semantics 4).
 *
 * After the header is parsed (nrrd_header.c) its axes are normalized the
 * way teem's nrrdMetaDataNormalize does for the original runtime:
 *   - axes of kind domain/space/time, or of no kind, are space axes; at most
 *     one other axis may exist, it must be axis 0 (fastest) and have a
 *     vector, matrix or color kind; it holds the voxel components;
 *   - the number of space axes must equal the input's dimension, and the
 *     component count the product of the voxel shape.
 * World space: A is the d x d matrix whose column j is the direction of
 * space axis j, o the origin, and world = A*idx + o with sample i at index
 * i.  The image stores M = A^-1, t = -A^-1 o and M^T.  A and o come from
 *   1. "space directions"/"space origin" when a space is given (a missing
 *      origin is 0, a "none" direction the unit vector of its own axis);
 *   2. else, when every space axis has axis min and max, from those: node
 *      centering gives origin min and spacing (max-min)/(N-1), cell or
 *      unknown centering origin min + (max-min)/(2N) and spacing (max-min)/N;
 *   3. else origin 0 and A = diag(spacing), a missing spacing counting as 1.
 * Unlike the original, a singular or non-finite A is rejected.
 */
#include "nrrd_read.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Space axes and the component axis of a header. */
typedef struct {
  int nspace;
  int axis[NRRD_DIM_MAX];  /* header axis of space axis j */
  int comp_axis;           /* -1: scalar voxels */
  size_t ncomp;
} axis_layout;

static int is_space_axis(const nrrd_header *h, int i)
{
  return !h->kind[i] || h->kind[i]->domain;
}

static int find_layout(const nrrd_ctx *c, const nrrd_header *h, axis_layout *L)
{
  L->nspace = 0, L->comp_axis = -1, L->ncomp = 1;
  for (int i = 0; i < h->dim; i++) {
    if (is_space_axis(h, i)) {
      L->axis[L->nspace++] = i;
      continue;
    }
    if (L->comp_axis >= 0)
      return nrrd_fail_file(c, "has more than one non-space axis (axes %d and %d)", L->comp_axis, i);
    if (i != 0)
      return nrrd_fail_file(c, "has non-space axis %d (kind '%s'); only axis 0 may hold voxel components",
                            i, h->kind[i]->name);
    if (!h->kind[i]->component)
      return nrrd_fail_file(c, "has axis 0 of kind '%s'; voxel components need a 2-/3-/4-vector, "
                            "2D/3D-(symmetric-)matrix or color kind", h->kind[i]->name);
    if (h->has_dir[i])
      return nrrd_fail_file(c, "has a space direction on its component axis 0");
    L->comp_axis = i;
    L->ncomp = h->size[i];
  }
  return 0;
}

static int check_layout(const nrrd_ctx *c, const nrrd_header *h, const axis_layout *L, int dim,
                        int ncomp)
{
  if (L->nspace != dim) {
    int hint = L->comp_axis < 0 && !h->kind[0] && L->nspace == dim + 1 && ncomp > 1;
    return nrrd_fail_file(c, "has dimension %d, expected %d%s", L->nspace, dim,
                          hint ? " (axis 0 needs a vector or matrix kind to hold components)" : "");
  }
  if (L->ncomp != (size_t)ncomp)
    return nrrd_fail_file(c, "has %zu values per voxel, expected %d", L->ncomp, ncomp);
  if (h->space_dim && h->space_dim != dim)
    return nrrd_fail_file(c, "has space dimension %d but %d space axes", h->space_dim, dim);
  for (int j = 0; j < dim; j++)
    if (h->size[L->axis[j]] > (size_t)INT32_MAX)
      return nrrd_fail_file(c, "has axis %d too large (%zu samples)", L->axis[j], h->size[L->axis[j]]);
  return 0;
}

/* ---- world frame: A (column j = direction of space axis j) and o ---- */

typedef struct {
  double A[3][3];
  double o[3];
} frame;

static int all_have_min_max(const nrrd_header *h, const axis_layout *L)
{
  for (int j = 0; j < L->nspace; j++)
    if (!isfinite(h->min[L->axis[j]]) || !isfinite(h->max[L->axis[j]]))
      return 0;
  return 1;
}

static void frame_from_space(const nrrd_header *h, const axis_layout *L, frame *F)
{
  for (int j = 0; j < L->nspace; j++) {
    int ax = L->axis[j];
    for (int i = 0; i < L->nspace; i++)
      F->A[i][j] = h->has_dir[ax] ? h->dir[ax][i] : (i == j);
    F->o[j] = h->has_origin ? h->origin[j] : 0.0;
  }
}

static void frame_from_min_max(const nrrd_header *h, const axis_layout *L, frame *F)
{
  for (int j = 0; j < L->nspace; j++) {
    int ax = L->axis[j];
    double lo = h->min[ax], hi = h->max[ax], N = (double)h->size[ax];
    if (h->center[ax] == NC_NODE) {
      F->A[j][j] = N > 1 ? (hi - lo) / (N - 1) : 1.0;  /* one node: spacing undefined */
      F->o[j] = lo;
    } else {
      F->A[j][j] = (hi - lo) / N;
      F->o[j] = lo + (hi - lo) / (2 * N);
    }
  }
}

static void frame_from_spacings(const nrrd_header *h, const axis_layout *L, frame *F)
{
  for (int j = 0; j < L->nspace; j++) {
    double s = h->spacing[L->axis[j]];
    F->A[j][j] = isfinite(s) ? s : 1.0;
    F->o[j] = 0.0;
  }
}

/* Inverse of the d x d matrix A by adjugate / determinant; -1 if singular. */
static int invert(int d, double A[3][3], double M[3][3])
{
  double det;
  if (d == 1) {
    det = A[0][0];
    M[0][0] = 1.0 / det;
  } else if (d == 2) {
    det = A[0][0] * A[1][1] - A[0][1] * A[1][0];
    M[0][0] = A[1][1] / det, M[0][1] = -A[0][1] / det;
    M[1][0] = -A[1][0] / det, M[1][1] = A[0][0] / det;
  } else {
    double c00 = A[1][1] * A[2][2] - A[1][2] * A[2][1];
    double c01 = A[1][2] * A[2][0] - A[1][0] * A[2][2];
    double c02 = A[1][0] * A[2][1] - A[1][1] * A[2][0];
    det = A[0][0] * c00 + A[0][1] * c01 + A[0][2] * c02;
    /* M = adj(A)/det, adj(A)[i][j] = cofactor(A)[j][i] */
    M[0][0] = c00 / det, M[1][0] = c01 / det, M[2][0] = c02 / det;
    M[0][1] = (A[0][2] * A[2][1] - A[0][1] * A[2][2]) / det;
    M[1][1] = (A[0][0] * A[2][2] - A[0][2] * A[2][0]) / det;
    M[2][1] = (A[0][1] * A[2][0] - A[0][0] * A[2][1]) / det;
    M[0][2] = (A[0][1] * A[1][2] - A[0][2] * A[1][1]) / det;
    M[1][2] = (A[0][2] * A[1][0] - A[0][0] * A[1][2]) / det;
    M[2][2] = (A[0][0] * A[1][1] - A[0][1] * A[1][0]) / det;
  }
  if (det == 0.0 || !isfinite(det))
    return -1;
  for (int i = 0; i < d; i++)
    for (int j = 0; j < d; j++)
      if (!isfinite(M[i][j]))
        return -1;
  return 0;
}

enum { FRAME_OK = 0, FRAME_BAD_ORIGIN = -1, FRAME_SINGULAR = -2 };

/* Computes M, t and M^T of the d-dimensional frame F into img (3x3 storage,
 * identity outside d x d). */
static int frame_to_image(int d, frame *F, dcc_image *img)
{
  for (int i = 0; i < d; i++)
    if (!isfinite(F->o[i]))
      return FRAME_BAD_ORIGIN;
  double M[3][3];
  if (invert(d, F->A, M))
    return FRAME_SINGULAR;
  for (int i = 0; i < 3; i++) {
    double t = 0.0;
    for (int j = 0; j < 3; j++) {
      double m = (i < d && j < d) ? M[i][j] + 0.0 : (i == j); /* + 0.0: no -0 */
      img->w2i[3 * i + j] = (dcc_real)m;
      img->w2i_MT[3 * j + i] = (dcc_real)m;
      if (i < d && j < d)
        t -= m * F->o[j];
    }
    img->w2i_t[i] = (dcc_real)t;
  }
  return FRAME_OK;
}

static int set_world_to_index(const nrrd_ctx *c, const nrrd_header *h, const axis_layout *L,
                              dcc_image *img)
{
  frame F;
  memset(&F, 0, sizeof F);
  if (h->space_dim)
    frame_from_space(h, L, &F);
  else if (all_have_min_max(h, L))
    frame_from_min_max(h, L, &F);
  else
    frame_from_spacings(h, L, &F);
  switch (frame_to_image(L->nspace, &F, img)) {
  case FRAME_BAD_ORIGIN:
    return nrrd_fail_file(c, "has a non-finite space origin");
  case FRAME_SINGULAR:
    return nrrd_fail_file(c, "has singular or non-finite space directions");
  default:
    return 0;
  }
}

/* ---- public API ---- */

static int load_parsed(const nrrd_ctx *c, const nrrd_header *h, const unsigned char *file,
                       size_t len, int dim, int ncomp, dcc_image *img)
{
  axis_layout L;
  if (find_layout(c, h, &L) || check_layout(c, h, &L, dim, ncomp) ||
      set_world_to_index(c, h, &L, img))
    return -1;
  img->dim = dim;
  img->ncomp = ncomp;
  for (int j = 0; j < 3; j++)
    img->size[j] = j < dim ? (int)h->size[L.axis[j]] : 1;
  size_t count = nrrd_header_count(h);
  if (nrrd_check_data_size(c, h, len))
    return -1;
  img->data = malloc(count * sizeof(dcc_real));
  if (!img->data)
    return nrrd_fail_file(c, "is too large to load (%zu values)", count);
  return nrrd_read_data(c, h, file, len, count, img->data);
}

int dcc_image_load(dcc_image *img, const char *input_name, const char *path, int dim, int ncomp,
                   char *err, size_t errlen)
{
  nrrd_ctx c = {input_name, path, err, errlen};
  memset(img, 0, sizeof *img);
  if (err && errlen)
    err[0] = '\0';
  if (dim < 1 || dim > 3 || ncomp < 1)
    return nrrd_fail(&c, "cannot load '%s' as an image of dimension %d with %d values per voxel",
                     path, dim, ncomp);
  unsigned char *file = NULL;
  size_t len = 0;
  if (nrrd_read_file(&c, path, 0, &file, &len))
    return -1;
  nrrd_header h;
  int r = nrrd_parse_header(&c, file, len, &h);
  if (r == 0)
    r = load_parsed(&c, &h, file, len, dim, ncomp, img);
  nrrd_header_free(&h);
  free(file);
  if (r != 0)
    dcc_image_free(img);
  return r;
}

void dcc_image_free(dcc_image *img)
{
  free(img->data);
  memset(img, 0, sizeof *img);
}

int dcc_image_from_memory(dcc_image *img, const char *input_name, int dim, int ncomp,
                          const uint32_t *sizes, const dcc_real *data, const double *origin,
                          const double *dirs, char *err, size_t errlen)
{
  nrrd_ctx c = {input_name, NULL, err, errlen};
  memset(img, 0, sizeof *img);
  if (err && errlen)
    err[0] = '\0';
  if (dim < 1 || dim > 3 || ncomp < 1)
    return nrrd_fail(&c, "cannot make an image of dimension %d with %d values per voxel", dim, ncomp);
  size_t count = (size_t)ncomp;
  for (int j = 0; j < dim; j++) {
    if (sizes[j] < 1 || sizes[j] > (uint32_t)INT32_MAX)
      return nrrd_fail(&c, "image axis %d has %u samples (at least 1, at most %d)", j, sizes[j],
                       INT32_MAX);
    if (count > SIZE_MAX / sizeof(dcc_real) / sizes[j])
      return nrrd_fail(&c, "the image is too large");
    count *= sizes[j];
  }
  frame F;
  memset(&F, 0, sizeof F);
  for (int j = 0; j < dim; j++) {
    F.o[j] = origin ? origin[j] : 0.0;
    for (int i = 0; i < dim; i++)
      F.A[i][j] = dirs ? dirs[(size_t)j * (size_t)dim + (size_t)i] : (i == j);
  }
  switch (frame_to_image(dim, &F, img)) {
  case FRAME_BAD_ORIGIN:
    return nrrd_fail(&c, "the image has a non-finite origin");
  case FRAME_SINGULAR:
    return nrrd_fail(&c, "the image has singular or non-finite axis directions");
  default:
    break;
  }
  img->data = malloc(count * sizeof(dcc_real));
  if (!img->data) {
    memset(img, 0, sizeof *img);
    return nrrd_fail(&c, "the image is too large to copy (%zu values)", count);
  }
  memcpy(img->data, data, count * sizeof(dcc_real));
  img->dim = dim;
  img->ncomp = ncomp;
  for (int j = 0; j < 3; j++)
    img->size[j] = j < dim ? (int)sizes[j] : 1;
  return 0;
}
