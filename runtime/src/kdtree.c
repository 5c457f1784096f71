/* kdtree.c - the k-d tree and the brute-force search behind sphere(r) (reference-semantics 5.5).
 *
 * Build: the alive points with finite coordinates are copied, with their
 * ids, into one array; a node covers a range of it.  A range of more than
 * LEAF_SIZE points is split at its median along axis depth mod dim, found
 * by quickselect (Hoare partition around a median of three, heapsort when
 * the partitions keep coming out lopsided), so the left child holds points
 * with x[axis] <= split and the right child (from the median on) points
 * with x[axis] >= split.  Nodes are stored in preorder: the left child
 * follows its parent.  Arrays are sized for n and only ever grow.
 *
 * Query: depth-first with an explicit stack, so the tree is only read.  Each
 * stacked cell carries, per axis, the distance off[k] from the centre to the
 * cell (|c[axis] - split| of the last split crossed on that axis, 0 if none),
 * and a far child is skipped when fl(sum off[k]^2), summed in the order of
 * dcc_kd_dist2, is >= r*r.  That is exact in floating point: for a point p in
 * the cell, rounding is monotone, so fl(|p[k]-c[k]|) >= off[k] on every axis,
 * then fl((p-c)^2) >= fl(off^2) term by term, and a rounded sum is monotone
 * in each term; hence dcc_kd_dist2(p, c) >= r*r and p fails the test anyway.
 * Leaves apply exactly dcc_kd_dist2(p, c) < r*r,
 * as the brute-force search does, and the ids found are sorted ascending
 * (insertion sort, or LSD radix sort using the buffer's spare capacity), so
 * both searches return identical sequences.
 */
#include "dcc/runtime.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define LEAF_SIZE 20
#define STACK_DEPTH 64 /* > the depth of any tree over 2^32 points (about 29) */

typedef struct {
  dcc_real x[3];
  uint32_t id;
} kd_point;

typedef struct {
  uint32_t begin, end; /* the node's points [begin, end) */
  uint32_t right;      /* the right child's node index; 0 for a leaf (left child: this + 1) */
  int axis;
  dcc_real split;
} kd_node;

struct dcc_kdtree {
  int dim;
  uint32_t npoints, nnodes;
  uint32_t point_cap, node_cap;
  kd_point *points;
  kd_node *nodes;
  uint64_t nallocs;
};

/* ---- id buffers ---- */

void dcc_idbuf_free(dcc_idbuf *b)
{
  free(b->ids);
  b->ids = NULL;
  b->len = b->cap = 0;
}

/* Makes room for `extra` more ids after len; 0 or -1 (buffer unchanged). */
static int idbuf_reserve(dcc_idbuf *b, uint32_t extra)
{
  uint64_t need = (uint64_t)b->len + extra;
  if (need <= b->cap)
    return 0;
  if (need > UINT32_MAX)
    return -1;
  uint64_t cap = b->cap ? 2 * (uint64_t)b->cap : 64;
  if (cap < need)
    cap = need;
  if (cap > UINT32_MAX)
    cap = UINT32_MAX;
  uint32_t *ids = realloc(b->ids, (size_t)cap * sizeof *ids);
  if (!ids)
    return -1;
  b->ids = ids;
  b->cap = (uint32_t)cap;
  return 0;
}

/* Sorts b->ids[start, len) ascending; -1 when the radix sort's scratch
 * space cannot be had (the ids are then unchanged). */
static int sort_ids(dcc_idbuf *b, uint32_t start)
{
  uint32_t k = b->len - start, *a = b->ids + start;
  if (k <= 32) {
    for (uint32_t i = 1; i < k; i++) {
      uint32_t v = a[i], j = i;
      for (; j > 0 && a[j - 1] > v; j--)
        a[j] = a[j - 1];
      a[j] = v;
    }
    return 0;
  }
  if (idbuf_reserve(b, k) < 0)
    return -1;
  a = b->ids + start;
  uint32_t *src = a, *dst = b->ids + b->len, max = 0;
  for (uint32_t i = 0; i < k; i++)
    max = a[i] > max ? a[i] : max;
  for (int shift = 0; shift < 32 && (max >> shift) != 0; shift += 8) {
    uint32_t count[257] = {0};
    for (uint32_t i = 0; i < k; i++)
      count[((src[i] >> shift) & 255u) + 1]++;
    for (int d = 0; d < 256; d++)
      count[d + 1] += count[d];
    for (uint32_t i = 0; i < k; i++)
      dst[count[(src[i] >> shift) & 255u]++] = src[i];
    uint32_t *t = src;
    src = dst;
    dst = t;
  }
  if (src != a)
    memcpy(a, src, (size_t)k * sizeof *a);
  return 0;
}

/* ---- build ---- */

dcc_kdtree *dcc_kdtree_new(int dim)
{
  if (dim < 1 || dim > 3)
    return NULL;
  dcc_kdtree *t = calloc(1, sizeof *t);
  if (t) {
    t->dim = dim;
    t->nallocs = 1;
  }
  return t;
}

void dcc_kdtree_free(dcc_kdtree *t)
{
  if (!t)
    return;
  free(t->points);
  free(t->nodes);
  free(t);
}

uint32_t dcc_kdtree_size(const dcc_kdtree *t)
{
  return t->npoints;
}

uint64_t dcc_kdtree_num_allocs(const dcc_kdtree *t)
{
  return t->nallocs;
}

/* Nodes of a tree over n points: a split range has >= 2*LEAF_SIZE/2+1
 * points and halves of >= LEAF_SIZE/2, so there are at most n/(LEAF_SIZE/2)
 * leaves and one fewer inner nodes. */
static uint32_t max_nodes(uint32_t n)
{
  return n <= LEAF_SIZE ? 1 : 2 * (n / (LEAF_SIZE / 2));
}

/* Room for n points (and their nodes), growing by at least half so slowly
 * growing strand counts do not reallocate every superstep; 0 when out of memory. */
static int reserve_points(dcc_kdtree *t, uint32_t n)
{
  if (n <= t->point_cap && t->nodes)
    return 1;
  uint64_t cap = (uint64_t)t->point_cap + t->point_cap / 2;
  cap = cap < n ? n : (cap > UINT32_MAX ? UINT32_MAX : cap);
  free(t->points);
  free(t->nodes);
  t->point_cap = t->node_cap = 0;
  t->points = malloc((size_t)(cap ? cap : 1) * sizeof *t->points);
  t->nodes = malloc((size_t)max_nodes((uint32_t)cap) * sizeof *t->nodes);
  t->nallocs += 2;
  if (!t->points || !t->nodes) {
    free(t->points);
    free(t->nodes);
    t->points = NULL;
    t->nodes = NULL;
    return 0;
  }
  t->point_cap = (uint32_t)cap;
  t->node_cap = max_nodes((uint32_t)cap);
  return 1;
}

static void swap_points(kd_point *p, int64_t i, int64_t j)
{
  kd_point t = p[i];
  p[i] = p[j];
  p[j] = t;
}

/* Heapsort of p[lo, hi) by x[axis]: the quickselect's worst-case fallback. */
static void heapsort_axis(kd_point *p, int64_t lo, int64_t hi, int axis)
{
  kd_point *a = p + lo;
  int64_t n = hi - lo;
  for (int64_t end = n, start = n / 2; end > 1;) {
    if (start > 0)
      start--;
    else
      swap_points(a, 0, --end);
    for (int64_t root = start, child; (child = 2 * root + 1) < end; root = child) {
      if (child + 1 < end && a[child + 1].x[axis] > a[child].x[axis])
        child++;
      if (!(a[child].x[axis] > a[root].x[axis]))
        break;
      swap_points(a, root, child);
    }
  }
}

/* Rearranges p[lo, hi) so that p[nth] has x[axis] >= every coordinate
 * before it and <= every one after it.  Coordinates are finite. */
static void select_nth(kd_point *p, int64_t lo, int64_t hi, int64_t nth, int axis)
{
  int budget = 8;
  for (int64_t m = hi - lo; m > 1; m >>= 1)
    budget += 2;
  while (hi - lo > 16) {
    if (budget-- == 0) {
      heapsort_axis(p, lo, hi, axis);
      return;
    }
    /* median of three moved to lo: then the partition leaves both sides nonempty */
    int64_t mid = lo + (hi - lo) / 2;
    if (p[mid].x[axis] < p[lo].x[axis])
      swap_points(p, mid, lo);
    if (p[hi - 1].x[axis] < p[mid].x[axis]) {
      swap_points(p, hi - 1, mid);
      if (p[mid].x[axis] < p[lo].x[axis])
        swap_points(p, mid, lo);
    }
    swap_points(p, lo, mid);
    dcc_real v = p[lo].x[axis];
    int64_t i = lo - 1, j = hi;
    for (;;) {
      do
        i++;
      while (p[i].x[axis] < v);
      do
        j--;
      while (p[j].x[axis] > v);
      if (i >= j)
        break;
      swap_points(p, i, j);
    }
    /* now x[axis] <= v on [lo, j] and >= v on [j+1, hi) */
    if (nth <= j)
      hi = j + 1;
    else
      lo = j + 1;
  }
  for (int64_t i = lo + 1; i < hi; i++) {
    kd_point v = p[i];
    int64_t j = i;
    for (; j > lo && p[j - 1].x[axis] > v.x[axis]; j--)
      p[j] = p[j - 1];
    p[j] = v;
  }
}

/* Builds the subtree over points [begin, end) at `depth`; returns its node index. */
static uint32_t build_node(dcc_kdtree *t, uint32_t begin, uint32_t end, int depth)
{
  uint32_t k = t->nnodes++;
  kd_node *nd = &t->nodes[k];
  nd->begin = begin;
  nd->end = end;
  nd->right = 0;
  nd->axis = 0;
  nd->split = 0;
  if (end - begin <= LEAF_SIZE)
    return k;
  int axis = depth % t->dim;
  uint32_t mid = begin + (end - begin) / 2;
  select_nth(t->points, begin, end, mid, axis);
  nd->axis = axis;
  nd->split = t->points[mid].x[axis];
  build_node(t, begin, mid, depth + 1);
  nd->right = build_node(t, mid, end, depth + 1);
  return k;
}

int dcc_kdtree_build(dcc_kdtree *t, const dcc_real *pos, uint32_t n, const uint8_t *alive)
{
  t->npoints = t->nnodes = 0;
  if (n == 0) /* queries of an empty tree read no nodes */
    return 1;
  if (!reserve_points(t, n))
    return 0;
  int dim = t->dim;
  uint32_t count = 0;
  for (uint32_t i = 0; i < n; i++) {
    if (alive && !alive[i])
      continue;
    const dcc_real *x = pos + (size_t)i * dim;
    kd_point *q = &t->points[count];
    int finite = 1;
    for (int k = 0; k < 3; k++) {
      q->x[k] = k < dim ? x[k] : 0;
      finite &= isfinite(q->x[k]) != 0;
    }
    q->id = i;
    count += (uint32_t)finite;
  }
  t->npoints = count;
  build_node(t, 0, count, 0);
  return 1;
}

/* ---- queries ---- */

/* Appends the ids of p[0, cnt) that pass the test (room already reserved). */
static inline void scan_leaf(const kd_point *p, uint32_t cnt, const dcc_real *c, dcc_real rr,
                             uint32_t self, int dim, dcc_idbuf *out)
{
  uint32_t *dst = out->ids + out->len, found = 0;
  for (uint32_t i = 0; i < cnt; i++) {
    dst[found] = p[i].id;
    found += (dcc_kd_dist2(p[i].x, c, dim) < rr) & (p[i].id != self);
  }
  out->len += found;
}

/* A lower bound on dcc_kd_dist2 from the centre to any point of a cell, from the
 * per-axis distances off[] to the cell (0 where the centre lies within the
 * cell's extent), summed in the same order, so it never exceeds the distance
 * test's value for a point of the cell. */
static inline dcc_real cell_bound(const dcc_real *off, int dim)
{
  dcc_real s = 0;
  for (int k = 0; k < dim; k++) {
    dcc_real t = off[k] * off[k];
    s = s + t;
  }
  return s;
}

typedef struct {
  uint32_t node;
  dcc_real off[3];
} kd_frame;

/* The traversal; called with a constant dim so each gets its own unrolled copy.
 * A far child is skipped when its cell's bound is >= r*r (see the file comment:
 * each per-axis offset is a rounded distance to a split plane, which is <= the
 * rounded distance of any point beyond it, and rounding is monotone). */
static inline int search(const dcc_kdtree *t, const dcc_real *c, dcc_real rr, uint32_t self,
                         int dim, dcc_idbuf *out)
{
  kd_frame stack[STACK_DEPTH];
  int top = 0;
  stack[top++] = (kd_frame){0, {0, 0, 0}};
  while (top > 0) {
    kd_frame f = stack[--top];
    const kd_node *nd = &t->nodes[f.node];
    while (nd->right) {
      dcc_real d = c[nd->axis] - nd->split;
      uint32_t left = (uint32_t)(nd - t->nodes) + 1, right = nd->right;
      kd_frame far = f;
      far.node = d < 0 ? right : left;
      far.off[nd->axis] = d < 0 ? -d : d;
      if (cell_bound(far.off, dim) < rr) /* the far side may hold points */
        stack[top++] = far;
      nd = &t->nodes[d < 0 ? left : right];
    }
    uint32_t cnt = nd->end - nd->begin;
    if (idbuf_reserve(out, cnt) < 0)
      return -1;
    scan_leaf(t->points + nd->begin, cnt, c, rr, self, dim, out);
  }
  return 0;
}

int dcc_kdtree_sphere(const dcc_kdtree *t, const dcc_real *center, dcc_real r, uint32_t self,
                      dcc_idbuf *out)
{
  if (!(r > 0) || t->npoints == 0)
    return 0;
  dcc_real rr = r * r;
  uint32_t start = out->len;
  int rc;
  switch (t->dim) {
  case 1:
    rc = search(t, center, rr, self, 1, out);
    break;
  case 2:
    rc = search(t, center, rr, self, 2, out);
    break;
  default:
    rc = search(t, center, rr, self, 3, out);
    break;
  }
  if (rc == 0)
    rc = sort_ids(out, start);
  if (rc < 0)
    out->len = start;
  return rc;
}

/* The linear scan, with a constant dim (as search). */
static inline int brute(const dcc_real *pos, uint32_t n, const uint8_t *alive, int dim,
                        const dcc_real *c, dcc_real rr, uint32_t self, dcc_idbuf *out)
{
  uint32_t start = out->len;
  for (uint32_t i = 0; i < n; i++) {
    if ((alive && !alive[i]) || i == self ||
        !(dcc_kd_dist2(pos + (size_t)i * dim, c, dim) < rr))
      continue;
    if (out->len == out->cap && idbuf_reserve(out, 1) < 0) {
      out->len = start;
      return -1;
    }
    out->ids[out->len++] = i;
  }
  return 0;
}

int dcc_brute_sphere(const dcc_real *pos, uint32_t n, const uint8_t *alive, int dim,
                     const dcc_real *center, dcc_real r, uint32_t self, dcc_idbuf *out)
{
  if (dim < 1 || dim > 3)
    return -1;
  if (!(r > 0))
    return 0;
  dcc_real rr = r * r;
  switch (dim) {
  case 1:
    return brute(pos, n, alive, 1, center, rr, self, out);
  case 2:
    return brute(pos, n, alive, 2, center, rr, self, out);
  default:
    return brute(pos, n, alive, 3, center, rr, self, out);
  }
}
