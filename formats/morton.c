/*
** morton.c: Morton codes, the node addresses of octrace's octrees.
**
** A node at depth d with integer coordinates (x, y, z), each below 2^d, has
** the code
**
**     bit 3d          : 1 (the leading one bit that marks the depth)
**     bit 3i + 0      : bit i of x     (0 <= i < d)
**     bit 3i + 1      : bit i of y
**     bit 3i + 2      : bit i of z
**
** so that the root is 1, the child of p in octant o = x | y<<1 | z<<2 is
** p<<3 | o, and the parent of c is c>>3.  formats/morton.md is the
** specification; the trivial helpers (valid, depth, parent, child, octant)
** are inline in fmt.h and the rest lives here.
**
** Encoding and decoding move the 21 bits of a coordinate to every third bit
** position (spread) and back (gather) with five shift-and-mask rounds each,
** in place of one loop step per bit.  The ancestor functions are shifts;
** the common ancestor finds the highest differing octant with one count of
** leading zeros.  Every function asserts its preconditions.
*/
#include "fmt.h"

#include <assert.h>

/* Bits 0..20 of v moved to bits 0, 3, 6, ..., 60.  Each round halves the
** size of the groups of adjacent bits and opens a gap of twice the group
** size between them:
**
**   round  shift  groups after the round (bit positions of group starts)
**     1     32    16-bit groups at 0, 32 (bits 16..20 go to 32..36)
**     2     16    8-bit groups at 0, 24, 48
**     3      8    4-bit groups every 12 bits
**     4      4    2-bit groups every 6 bits
**     5      2    single bits every 3 bits
*/
static uint64_t spread3(uint64_t v) {
  v &= 0x00000000001fffffull;
  v = (v | v << 32) & 0x001f00000000ffffull;
  v = (v | v << 16) & 0x001f0000ff0000ffull;
  v = (v | v << 8)  & 0x100f00f00f00f00full;
  v = (v | v << 4)  & 0x10c30c30c30c30c3ull;
  v = (v | v << 2)  & 0x1249249249249249ull;
  return v;
}

/* The inverse of spread3: bits 0, 3, ..., 60 of v gathered into bits 0..20.
** The same masks in reverse order; the other bits of v are ignored. */
static uint32_t gather3(uint64_t v) {
  v &= 0x1249249249249249ull;
  v = (v | v >> 2)  & 0x10c30c30c30c30c3ull;
  v = (v | v >> 4)  & 0x100f00f00f00f00full;
  v = (v | v >> 8)  & 0x001f0000ff0000ffull;
  v = (v | v >> 16) & 0x001f00000000ffffull;
  v = (v | v >> 32) & 0x00000000001fffffull;
  return (uint32_t)v;
}

uint64_t fmt_morton_encode(uint32_t x, uint32_t y, uint32_t z, unsigned depth) {
  assert(depth <= FMT_MORTON_MAX_DEPTH);
  assert((x >> depth) == 0 && (y >> depth) == 0 && (z >> depth) == 0);
  return 1ull << (3 * depth) | spread3(x) | spread3(y) << 1 | spread3(z) << 2;
}

/* Any of x, y, z may be NULL when that coordinate is not wanted. */
unsigned fmt_morton_decode(uint64_t code, uint32_t *x, uint32_t *y, uint32_t *z) {
  unsigned d;
  uint64_t body;
  assert(fmt_morton_valid(code));
  d = fmt_morton_depth(code);
  body = code ^ 1ull << (3 * d);         /* drop the leading one bit */
  if (x) *x = gather3(body);
  if (y) *y = gather3(body >> 1);
  if (z) *z = gather3(body >> 2);
  return d;
}

uint64_t fmt_morton_ancestor(uint64_t code, unsigned d) {
  unsigned depth;
  assert(fmt_morton_valid(code));
  depth = fmt_morton_depth(code);
  assert(d <= depth);
  return code >> (3 * (depth - d));      /* at most 63: depth <= 21 */
}

/*
** The deepest common ancestor of a and b (either one itself when it is an
** ancestor of the other).  Steps:
**
**   1. Cut the deeper code to the depth d of the shallower one.  The common
**      ancestor of the originals is that of the cut codes.
**   2. If the cut codes are equal, that code is the answer.
**   3. Otherwise both have their leading one at bit 3d, so a^b is below
**      2^(3d) and its highest set bit h lies in octant group g = h/3 < d
**      (group g holds the octant of depth d-g).  The codes agree on every
**      group above g, so the answer is the code cut just above group g.
*/
uint64_t fmt_morton_common_ancestor(uint64_t a, uint64_t b) {
  unsigned da, db, d, g;
  uint64_t diff;
  assert(fmt_morton_valid(a) && fmt_morton_valid(b));
  da = fmt_morton_depth(a);
  db = fmt_morton_depth(b);
  d = da < db ? da : db;                                  /* 1 */
  a >>= 3 * (da - d);
  b >>= 3 * (db - d);
  diff = a ^ b;
  if (diff == 0) return a;                                /* 2 */
  g = (unsigned)(63 - __builtin_clzll(diff)) / 3;         /* 3 */
  assert(g < d);
  return a >> (3 * (g + 1));
}
