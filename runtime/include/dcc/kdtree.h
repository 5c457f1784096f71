/* dcc/kdtree.h - spatial queries: the k-d tree behind sphere(r) (reference-semantics 5.5).
 *
 * The tree is rebuilt every superstep over the alive strands' positions
 * (the "in" copy): median split by quickselect, split axis cycling 0, 1, 2,
 * ... with the depth, leaves of at most 20 points.  A query returns every
 * point other than the caller with squared distance strictly less than r*r.
 * Unlike the original (traversal order), dcc returns the ids in ascending
 * index order, so results do not depend on the tree's shape or on the
 * search method: the k-d tree and the brute-force search (the
 * --no-space-partition path) give identical sequences, because both apply
 * the same distance test, dcc_kd_dist2(...) < r*r, in dcc_real.
 *
 * Included at the end of dcc/runtime.h (which defines dcc_real).
 */
#ifndef DCC_KDTREE_H
#define DCC_KDTREE_H

#include "dcc/runtime.h" /* dcc_real; a no-op when included from there */
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* A growable buffer of strand ids owned by the caller; start from {0} (ids
 * NULL, len 0, cap 0).  Queries append to it and never shrink it. */
typedef struct {
  uint32_t *ids;
  uint32_t len, cap;
} dcc_idbuf;
void dcc_idbuf_free(dcc_idbuf *b); /* frees ids and resets to {0} */

/* The squared distance of the query test, one rounded operation at a time
 * in the order ((d0*d0 + d1*d1) + d2*d2), separate statements so that no
 * compiler contracts it into fused multiply-adds.  Shared by the tree and
 * the brute-force search, which therefore agree exactly at the boundary. */
static inline dcc_real dcc_kd_dist2(const dcc_real *p, const dcc_real *c, int dim)
{
  dcc_real s = 0;
  for (int k = 0; k < dim; k++) {
    dcc_real d = p[k] - c[k];
    dcc_real t = d * d;
    s = s + t;
  }
  return s;
}

typedef struct dcc_kdtree dcc_kdtree;

/* An empty tree for points of dimension dim (1..3); NULL for another dim or
 * when out of memory. */
dcc_kdtree *dcc_kdtree_new(int dim);

/* (Re)builds t over the n points pos[i*dim .. i*dim+dim-1] with alive[i] != 0
 * (alive NULL: all n).  Points with a non-finite coordinate are left out:
 * their squared distance is never below r*r, so no query could return them.
 * The storage is kept across builds and grows only with n, so rebuilding
 * with n no larger than before allocates nothing.  pos may be NULL when n
 * is 0.  Returns 1 on success, 0 (false) when out of memory, in which case
 * the tree is empty but still valid. */
int dcc_kdtree_build(dcc_kdtree *t, const dcc_real *pos, uint32_t n, const uint8_t *alive);

/* Appends to *out, in ascending index order, every point j of the last
 * build with j != self and dcc_kd_dist2(pos_j, center, dim) < r*r.  r <= 0
 * (or NaN) gives none; self = UINT32_MAX excludes nothing.  Only reads t,
 * so any number of threads may query one built tree at once (each with its
 * own out).  Returns 0, or -1 when out of memory (out then holds its
 * previous contents). */
int dcc_kdtree_sphere(const dcc_kdtree *t, const dcc_real *center, dcc_real r, uint32_t self,
                      dcc_idbuf *out);

/* The same query by scanning all n points in index order (alive may be NULL):
 * the --no-space-partition search, and the tests' oracle.  Also -1 for a
 * dim outside 1..3. */
int dcc_brute_sphere(const dcc_real *pos, uint32_t n, const uint8_t *alive, int dim,
                     const dcc_real *center, dcc_real r, uint32_t self, dcc_idbuf *out);

/* Points in t after the last build, and the number of heap allocations t
 * has made since dcc_kdtree_new (for tests and diagnostics). */
uint32_t dcc_kdtree_size(const dcc_kdtree *t);
uint64_t dcc_kdtree_num_allocs(const dcc_kdtree *t);

void dcc_kdtree_free(dcc_kdtree *t);

#ifdef __cplusplus
}
#endif

#endif /* DCC_KDTREE_H */
