/*
** svo.c: the in-memory sparse voxel octree behind the thesis's model.
**
** The model (tg.h, part 2) names nodes by Morton code and gives each
** internal node a 16-bit descriptor.  What the traversals need from it is,
** for the node they stand on, which children are non-empty and where to
** find them; this layout answers both with two loads:
**
**   level d (0..D-1) is an array of the internal nodes of depth d in
**   ascending Morton order, each with
**     mask[d][i]   bit o set when child o is non-empty (internal at depth
**                  d+1 < D, a voxel when d = D-1), and
**     first[d][i]  (d < D-1) the index in level d+1 of its first non-empty
**                  child; child o sits at first + popcount(mask & (2^o-1)).
**
** Sorted levels make the build a single bottom-up pass over the sorted voxel
** codes (each level is the distinct parents of the one below, in order), and
** make first[] a prefix sum of popcounts.  The pass can also start one
** level up, from the voxels' parents with their masks
** (tg_svo_build_parents): a scene's bricks give those directly, a quarter
** of the entries or fewer, so a build from a scene never lists its voxels.
** Memory is 5 bytes per internal node (4 for the level D-1 nodes' absent
** first[] aside).  The node codes, needed only while building, are freed
** at the end of the build; the model's descriptor of a node is found by
** walking down from the root, one mask test and one rank per level
** (tg_svo_descriptor()).
*/
#include <assert.h>
#include <stdlib.h>
#include <string.h>

#include "tg_internal.h"

/* Set bits of every byte value (tg_rank8). */
#define TG_P2(n) n, n + 1, n + 1, n + 2
#define TG_P4(n) TG_P2(n), TG_P2(n + 1), TG_P2(n + 1), TG_P2(n + 2)
#define TG_P6(n) TG_P4(n), TG_P4(n + 1), TG_P4(n + 1), TG_P4(n + 2)
const uint8_t tg_pop8[256] = {TG_P6(0), TG_P6(1), TG_P6(1), TG_P6(2)};
#undef TG_P2
#undef TG_P4
#undef TG_P6

const char *tg_strerror(tg_status s) {
  switch (s) {
    case TG_OK: return "success";
    case TG_E_NOMEM: return "out of memory";
    case TG_E_ARG: return "invalid argument";
    case TG_E_TRACE: return "trace writer failed";
    case TG_E_LIMIT: return "read buffer too small for the ray";
    case TG_E_THREAD: return "could not start a thread";
  }
  return "unknown error";
}

void tg_svo_free(tg_svo *s) {
  if (!s) return;
  for (unsigned d = 0; d < FMT_MORTON_MAX_DEPTH; d++) {
    free(s->mask[d]);
    free(s->first[d]);
    free(s->code[d]);
  }
  free(s);
}

/* Build levels top..0 of s bottom-up from `below`, the nb ascending codes
** of level top + 1 (the voxels when top = D-1): level d is the distinct
** parents of level d+1 with the masks of their children there, and
** first[d] (d < D-1) the index in level d+1 of each node's first child.
** Each level's codes are kept (code[d]) as the next one's `below`; the
** caller frees them. */
static tg_status build_levels(tg_svo *s, int top, const uint64_t *below, size_t nb) {
  for (int d = top; d >= 0; d--) {
    if (nb > UINT32_MAX) return TG_E_ARG;
    size_t np = 0;
    for (size_t i = 0; i < nb; i++)
      if (i == 0 || (below[i] >> 3) != (below[i - 1] >> 3)) np++;
    s->count[d] = np;
    s->code[d] = fmt_huge_alloc((np ? np : 1) * sizeof *s->code[d]);
    s->mask[d] = fmt_huge_alloc(np ? np : 1);
    if (d < (int)s->depth - 1) s->first[d] = fmt_huge_alloc((np ? np : 1) * sizeof *s->first[d]);
    if (!s->code[d] || !s->mask[d] || (d < (int)s->depth - 1 && !s->first[d])) return TG_E_NOMEM;
    memset(s->mask[d], 0, np ? np : 1);
    size_t j = (size_t)-1;
    for (size_t i = 0; i < nb; i++) {
      uint64_t p = below[i] >> 3;
      if (i == 0 || p != (below[i - 1] >> 3)) {
        j++;
        s->code[d][j] = p;
        if (s->first[d]) s->first[d][j] = (uint32_t)i;
      }
      s->mask[d][j] |= (uint8_t)(1u << (below[i] & 7));
    }
    below = s->code[d];
    nb = np;
  }
  return TG_OK;
}

/* Check the invariants (assert builds), drop the node codes of levels
** 0..owned-1 (those of the levels below were lent by the caller), hand s
** out. */
static tg_status build_done(tg_svo *s, unsigned owned, tg_svo **out) {
  assert(tg_svo_check(s));
  for (unsigned d = 0; d < s->depth; d++) {
    if (d < owned) free(s->code[d]);
    s->code[d] = NULL;
  }
  *out = s;
  return TG_OK;
}

/* From the voxels.
**   1. Check them: valid codes of depth D, strictly ascending.
**   2. Levels D-1..0 (build_levels).
**   3. Check the invariants, drop the codes (build_done). */
tg_status tg_svo_build(const uint64_t *voxels, size_t n, unsigned depth, tg_svo **out) {
  *out = NULL;
  if (depth < 1 || depth > FMT_MORTON_MAX_DEPTH) return TG_E_ARG;
  for (size_t i = 0; i < n; i++)                                      /* 1 */
    if (!fmt_morton_valid(voxels[i]) || fmt_morton_depth(voxels[i]) != depth ||
        (i && voxels[i] <= voxels[i - 1]))
      return TG_E_ARG;
  tg_svo *s = calloc(1, sizeof *s);
  if (!s) return TG_E_NOMEM;
  s->depth = depth;
  s->voxels = n;
  tg_status st = build_levels(s, (int)depth - 1, voxels, n);          /* 2 */
  if (st) {
    tg_svo_free(s);
    return st;
  }
  return build_done(s, depth, out);                                   /* 3 */
}

/* From the voxels' parents.
**   1. Check them: valid codes of depth D-1, strictly ascending, each
**      with a non-zero mask; count the voxels.
**   2. Level D-1 is the parents themselves (their masks copied; their
**      codes are the caller's, lent to the invariant checker).
**   3. Levels D-2..0 (build_levels) from the parents.
**   4. Check the invariants, drop the codes (build_done). */
tg_status tg_svo_build_parents(const uint64_t *parents, const uint8_t *masks, size_t n,
                               unsigned depth, tg_svo **out) {
  *out = NULL;
  if (depth < 1 || depth > FMT_MORTON_MAX_DEPTH || (n && (!parents || !masks))) return TG_E_ARG;
  if (n > UINT32_MAX) return TG_E_ARG;
  uint64_t voxels = 0;
  for (size_t i = 0; i < n; i++) {                                    /* 1 */
    if (!fmt_morton_valid(parents[i]) || fmt_morton_depth(parents[i]) != depth - 1 ||
        (i && parents[i] <= parents[i - 1]) || masks[i] == 0)
      return TG_E_ARG;
    voxels += tg_pop8[masks[i]];
  }
  tg_svo *s = calloc(1, sizeof *s);
  if (!s) return TG_E_NOMEM;
  s->depth = depth;
  s->voxels = voxels;
  const unsigned top = depth - 1;                                     /* 2 */
  s->count[top] = n;
  s->mask[top] = fmt_huge_alloc(n ? n : 1);
  if (!s->mask[top]) {
    tg_svo_free(s);
    return TG_E_NOMEM;
  }
  if (n) memcpy(s->mask[top], masks, n);
  tg_status st = build_levels(s, (int)top - 1, parents, n);           /* 3 */
  if (st) {
    tg_svo_free(s);
    return st;
  }
  s->code[top] = (uint64_t *)(uintptr_t)parents;                      /* 4 */
  return build_done(s, top, out);
}

#ifndef NDEBUG
/* Invariant checker: each level is strictly ascending, every node's
** children (by mask and first) are the nodes of the next level whose
** parent it is, in order, and the root is the only node of level 0 (when
** there is any voxel). */
int tg_svo_check(const tg_svo *s) {
  if (s->voxels == 0) return s->count[0] == 0;
  if (s->count[0] != 1 || s->code[0][0] != 1) return 0;
  for (unsigned d = 0; d + 1 < s->depth; d++) {
    size_t next = 0;
    for (size_t i = 0; i < s->count[d]; i++) {
      if (i && s->code[d][i] <= s->code[d][i - 1]) return 0;
      if (s->first[d][i] != next) return 0;
      for (unsigned o = 0; o < 8; o++) {
        if (!(s->mask[d][i] >> o & 1)) continue;
        if (next >= s->count[d + 1] || s->code[d + 1][next] != (s->code[d][i] << 3 | o)) return 0;
        next++;
      }
    }
    if (next != s->count[d + 1]) return 0;
  }
  uint64_t leaves = 0;
  for (size_t i = 0; i < s->count[s->depth - 1]; i++)
    leaves += (uint64_t)__builtin_popcount(s->mask[s->depth - 1][i]);
  return leaves == s->voxels;
}
#endif

unsigned tg_svo_depth(const tg_svo *s) { return s->depth; }
uint64_t tg_svo_voxels(const tg_svo *s) { return s->voxels; }
uint64_t tg_svo_level_nodes(const tg_svo *s, unsigned d) {
  return d < s->depth ? s->count[d] : 0;
}
uint64_t tg_svo_nodes(const tg_svo *s) {
  uint64_t n = 0;
  for (unsigned d = 0; d < s->depth; d++) n += s->count[d];
  return n;
}
size_t tg_svo_bytes(const tg_svo *s) {
  size_t b = sizeof *s;
  for (unsigned d = 0; d < s->depth; d++)
    b += s->count[d] * (1 + (d + 1 < s->depth ? sizeof(uint32_t) : 0));
  return b;
}

/* Walk from the root to the node: at each level the next octant must be a
** non-empty child, found at first + rank. */
int tg_svo_descriptor(const tg_svo *s, uint64_t code) {
  if (!fmt_morton_valid(code)) return -1;
  unsigned d = fmt_morton_depth(code);
  if (d >= s->depth || s->count[0] == 0) return -1;
  size_t idx = 0;
  for (unsigned k = 1; k <= d; k++) {
    unsigned oct = (unsigned)(code >> (3 * (d - k))) & 7u, m = s->mask[k - 1][idx];
    if (!(m >> oct & 1)) return -1;
    idx = s->first[k - 1][idx] + tg_rank8(m, oct);
  }
  unsigned kind = d + 1 == s->depth ? 2u : 1u, desc = 0;
  for (unsigned o = 0; o < 8; o++)
    if (s->mask[d][idx] >> o & 1) desc |= kind << (2 * o);
  return (int)desc;
}
