/*
** test_morton.c: unit tests of the Morton code functions (fmt.h part 2).
**
** The fast functions (mask-based spreading, clz-based common ancestor) are
** checked against naive reference versions written here with one loop step
** per bit or per level, which are slow but obviously follow formats/morton.md:
**
**   1. The specification's examples, derived by hand in morton.md.
**   2. Exhaustive at depths 0..5: every (x, y, z) round-trips, encode is a
**      bijection onto the valid codes of its depth, and parent, child,
**      octant, depth and ancestor agree with the references.
**   3. Exhaustive fmt_morton_valid() on small values, and on every leading
**      bit position with random low bits.
**   4. Exhaustive common ancestor over all pairs of codes of depth <= 3.
**   5. Random: 200k points at depth 21, and 5000 at every depth 0..21.
**   6. Random pairs built around a chosen common ancestor.
*/
#include "fmt.h"
#include "t.h"

#include <string.h>

/* Stop a section after this many failures so that a broken build does not
** print millions of lines. */
#define MAX_FAILS 50
static int too_many(void) { return t_fail_ > MAX_FAILS; }

/* ---- naive references ---------------------------------------------- */

static uint64_t ref_encode(uint32_t x, uint32_t y, uint32_t z, unsigned d) {
  uint64_t c = 0;
  unsigned i;
  for (i = 0; i < d; i++) {
    c |= (uint64_t)(x >> i & 1) << (3 * i);
    c |= (uint64_t)(y >> i & 1) << (3 * i + 1);
    c |= (uint64_t)(z >> i & 1) << (3 * i + 2);
  }
  return c | (uint64_t)1 << (3 * d);
}

/* Position of the highest set bit, -1 for 0. */
static int ref_top(uint64_t c) {
  int k;
  for (k = 63; k >= 0; k--)
    if (c >> k & 1) return k;
  return -1;
}

static int ref_valid(uint64_t c) { return c != 0 && ref_top(c) % 3 == 0; }
static unsigned ref_depth(uint64_t c) { return (unsigned)ref_top(c) / 3; }

static unsigned ref_decode(uint64_t c, uint32_t *x, uint32_t *y, uint32_t *z) {
  unsigned d = ref_depth(c), i;
  *x = *y = *z = 0;
  for (i = 0; i < d; i++) {
    *x |= (uint32_t)(c >> (3 * i) & 1) << i;
    *y |= (uint32_t)(c >> (3 * i + 1) & 1) << i;
    *z |= (uint32_t)(c >> (3 * i + 2) & 1) << i;
  }
  return d;
}

/* Climb one level at a time. */
static uint64_t ref_ancestor(uint64_t c, unsigned d) {
  while (ref_depth(c) > d) c /= 8;
  return c;
}

/* Climb the deeper one (or both) until they meet. */
static uint64_t ref_common(uint64_t a, uint64_t b) {
  while (a != b) {
    unsigned da = ref_depth(a), db = ref_depth(b);
    if (da >= db) a /= 8;
    if (db >= da) b /= 8;
  }
  return a;
}

static uint32_t rand_coord(unsigned d) {
  return (uint32_t)(t_rand64() & (((uint64_t)1 << d) - 1));
}

/* A random valid code of depth d. */
static uint64_t rand_code(unsigned d) {
  return fmt_morton_encode(rand_coord(d), rand_coord(d), rand_coord(d), d);
}

/* ---- 1. examples from morton.md ------------------------------------- */

static void test_examples(void) {
  uint32_t x, y, z;
  T_EQ_U64(fmt_morton_encode(0, 0, 0, 0), 0x1);
  T_EQ_U64(fmt_morton_encode(1, 0, 0, 1), 0x9);
  T_EQ_U64(fmt_morton_encode(0, 1, 0, 1), 0xa);
  T_EQ_U64(fmt_morton_encode(0, 0, 1, 1), 0xc);
  T_EQ_U64(fmt_morton_encode(1, 1, 1, 1), 0xf);
  T_EQ_U64(fmt_morton_encode(5, 3, 6, 3), 0x373);
  T_EQ_U64(fmt_morton_encode(0, 0, 0, 21), 0x8000000000000000ull);
  T_EQ_U64(fmt_morton_encode(0x1fffff, 0, 0, 21), 0x9249249249249249ull);
  T_EQ_U64(fmt_morton_encode(0x1fffff, 0x1fffff, 0x1fffff, 21),
           0xffffffffffffffffull);
  T_EQ_INT(fmt_morton_decode(0x373, &x, &y, &z), 3);
  T_EQ_INT(x, 5);
  T_EQ_INT(y, 3);
  T_EQ_INT(z, 6);
  T_EQ_U64(fmt_morton_parent(0x373), 0x6e);
  T_EQ_INT(fmt_morton_octant(0x373), 3);
  T_EQ_U64(fmt_morton_child(0x6e, 3), 0x373);
  T_EQ_U64(fmt_morton_ancestor(0x373, 1), 0xd);
  T_EQ_U64(fmt_morton_common_ancestor(0x373, 0x6f), 0xd);
  T_EQ_U64(fmt_morton_common_ancestor(0x373, 0xd), 0xd);
  T_EQ_U64(fmt_morton_common_ancestor(0x373, 0x9), 0x1);
  T_EQ_U64(fmt_morton_common_ancestor(0x373, 0x372), 0x6e);
  T_EQ_U64(fmt_morton_common_ancestor(0x373, 0x75), 0x1);
  T_EQ_U64(fmt_morton_child(0x373, 7), 0x1b9f);
  T_EQ_U64(fmt_morton_encode(1, 2, 3, 2), 0x75);
  T_EQ_INT(fmt_morton_decode(0x75, &x, &y, &z), 2);
  T_CHECK(x == 1 && y == 2 && z == 3);
  T_EQ_U64(fmt_morton_encode(0, 0x1fffff, 0, 21), 0xa492492492492492ull);
  T_EQ_U64(fmt_morton_encode(0, 0, 0x1fffff, 21), 0xc924924924924924ull);
  T_EQ_U64(fmt_morton_encode(1000000, 2000000, 3, 21), 0xa6d9440088440024ull);
  T_EQ_INT(fmt_morton_depth(0x373), 3);
  T_CHECK(!fmt_morton_valid(0x4) && !fmt_morton_valid(0x10));
  T_CHECK(fmt_morton_valid(0x8) && fmt_morton_valid(0x40));
  /* each of the eight children of the root, octant o = x | y<<1 | z<<2 */
  for (x = 0; x < 8; x++)
    T_EQ_U64(fmt_morton_encode(x & 1, x >> 1 & 1, x >> 2, 1), 0x8 + x);
  /* decode accepts NULL for unwanted coordinates */
  x = 0;
  T_EQ_INT(fmt_morton_decode(0x373, &x, NULL, NULL), 3);
  T_EQ_INT(x, 5);
}

/* ---- 2. exhaustive at depths 0..5 ------------------------------------ */

static void test_exhaustive(void) {
  static unsigned char seen[1u << 15];    /* 8^5 codes of depth 5 */
  unsigned d;
  for (d = 0; d <= 5 && !too_many(); d++) {
    uint32_t n = 1u << d, x, y, z;
    uint64_t lo = (uint64_t)1 << (3 * d), count = 0, c;
    memset(seen, 0, sizeof seen);
    for (x = 0; x < n; x++)
      for (y = 0; y < n; y++)
        for (z = 0; z < n && !too_many(); z++) {
          uint32_t dx, dy, dz;
          unsigned d2;
          c = fmt_morton_encode(x, y, z, d);
          T_EQ_U64(c, ref_encode(x, y, z, d));
          /* encode lands in the valid codes of depth d, each once */
          if (T_CHECK(c >= lo && c < 2 * lo)) {
            T_CHECK(!seen[c - lo]);
            seen[c - lo] = 1;
            count++;
          }
          T_CHECK(fmt_morton_valid(c));
          T_EQ_INT(fmt_morton_depth(c), d);
          dx = dy = dz = 0xdeadbeef;
          T_EQ_INT(fmt_morton_decode(c, &dx, &dy, &dz), d);
          T_EQ_INT(dx, x);
          T_EQ_INT(dy, y);
          T_EQ_INT(dz, z);
          T_EQ_INT(fmt_morton_octant(c), c % 8);
          T_EQ_U64(fmt_morton_parent(c), c / 8);
          T_EQ_U64(fmt_morton_child(c, 5), c * 8 + 5);
          if (d > 0) {
            unsigned oct = (x & 1) | (y & 1) << 1 | (z & 1) << 2;
            T_EQ_INT(fmt_morton_octant(c), oct);
            T_EQ_U64(fmt_morton_parent(c),
                     fmt_morton_encode(x >> 1, y >> 1, z >> 1, d - 1));
            T_EQ_U64(fmt_morton_child(fmt_morton_parent(c), oct), c);
          }
          for (d2 = 0; d2 <= d; d2++) {
            uint64_t a = fmt_morton_ancestor(c, d2);
            T_EQ_U64(a, ref_ancestor(c, d2));
            T_EQ_U64(a, fmt_morton_encode(x >> (d - d2), y >> (d - d2),
                                          z >> (d - d2), d2));
          }
        }
    T_EQ_U64(count, lo);                 /* onto: all 8^d codes were hit */
    /* and from the other side: every valid code of depth d decodes and
    ** re-encodes to itself, agreeing with the reference decoder */
    for (c = lo; c < 2 * lo && !too_many(); c++) {
      uint32_t rx, ry, rz;
      T_EQ_INT(fmt_morton_decode(c, &x, &y, &z), d);
      ref_decode(c, &rx, &ry, &rz);
      T_EQ_INT(x, rx);
      T_EQ_INT(y, ry);
      T_EQ_INT(z, rz);
      T_EQ_U64(fmt_morton_encode(x, y, z, d), c);
    }
  }
}

/* ---- 3. validity ----------------------------------------------------- */

static void test_valid(void) {
  uint64_t c;
  int k, i;
  T_CHECK(!fmt_morton_valid(0));
  for (c = 0; c < (1u << 18) && !too_many(); c++) {
    T_EQ_INT(fmt_morton_valid(c), ref_valid(c));
    if (ref_valid(c)) T_EQ_INT(fmt_morton_depth(c), ref_depth(c));
  }
  for (k = 0; k < 64; k++) {
    uint64_t top = (uint64_t)1 << k;
    T_EQ_INT(fmt_morton_valid(top), k % 3 == 0);
    for (i = 0; i < 100; i++) {
      uint64_t v = top | (t_rand64() & (top - 1));
      T_EQ_INT(fmt_morton_valid(v), k % 3 == 0);
      T_EQ_INT(fmt_morton_valid(v), ref_valid(v));
      if (k % 3 == 0) T_EQ_INT(fmt_morton_depth(v), k / 3);
    }
  }
  T_CHECK(fmt_morton_valid(~(uint64_t)0));       /* leading bit 63 */
  T_CHECK(!fmt_morton_valid((uint64_t)1 << 62));
  T_CHECK(!fmt_morton_valid((uint64_t)1 << 61));
  T_CHECK(!fmt_morton_valid(2));
  T_CHECK(!fmt_morton_valid(7));
}

/* ---- 4. exhaustive common ancestor for depth <= 3 -------------------- */

static void test_common_small(void) {
  static uint64_t codes[1 + 8 + 64 + 512];
  size_t n = 0, i, j;
  uint64_t c;
  for (c = 1; c < 1u << 12; c++)
    if (ref_valid(c)) codes[n++] = c;
  T_EQ_INT(n, sizeof codes / sizeof codes[0]);
  for (i = 0; i < n && !too_many(); i++)
    for (j = 0; j < n; j++) {
      uint64_t a = codes[i], b = codes[j];
      uint64_t r = fmt_morton_common_ancestor(a, b);
      T_EQ_U64(r, ref_common(a, b));
      T_EQ_U64(r, fmt_morton_common_ancestor(b, a));
    }
}

/* ---- 5. random points at every depth --------------------------------- */

static void check_random(unsigned d, long count) {
  long i;
  for (i = 0; i < count && !too_many(); i++) {
    uint32_t x = rand_coord(d), y = rand_coord(d), z = rand_coord(d);
    uint32_t dx, dy, dz;
    unsigned d2 = (unsigned)t_randn(d + 1), db = (unsigned)t_randn(22);
    uint64_t c = fmt_morton_encode(x, y, z, d), other = rand_code(db);
    T_EQ_U64(c, ref_encode(x, y, z, d));
    T_CHECK(fmt_morton_valid(c));
    T_EQ_INT(fmt_morton_depth(c), d);
    T_EQ_INT(fmt_morton_decode(c, &dx, &dy, &dz), d);
    T_EQ_INT(dx, x);
    T_EQ_INT(dy, y);
    T_EQ_INT(dz, z);
    T_EQ_U64(fmt_morton_ancestor(c, d2), ref_ancestor(c, d2));
    T_EQ_U64(fmt_morton_common_ancestor(c, other), ref_common(c, other));
  }
}

static void test_random(void) {
  unsigned d;
  check_random(21, 200000);
  for (d = 0; d <= 21; d++) check_random(d, 5000);
}

/* ---- 6. pairs built around a known common ancestor ------------------- */

/* A random descendant of c that is `extra` levels deeper. */
static uint64_t extend(uint64_t c, unsigned extra) {
  while (extra--) c = fmt_morton_child(c, (unsigned)t_randn(8));
  return c;
}

static void test_common_built(void) {
  int i;
  for (i = 0; i < 50000 && !too_many(); i++) {
    unsigned k = (unsigned)t_randn(21);          /* ancestor depth 0..20 */
    uint64_t anc = rand_code(k), a, b;
    unsigned oa = (unsigned)t_randn(8), ob = (oa + 1 + (unsigned)t_randn(7)) % 8;
    a = extend(fmt_morton_child(anc, oa), (unsigned)t_randn(21 - k));
    b = extend(fmt_morton_child(anc, ob), (unsigned)t_randn(21 - k));
    T_EQ_U64(fmt_morton_common_ancestor(a, b), anc);
    T_EQ_U64(fmt_morton_common_ancestor(b, a), anc);
    /* an ancestor, or the node itself, is its own common ancestor */
    T_EQ_U64(fmt_morton_common_ancestor(anc, a), anc);
    T_EQ_U64(fmt_morton_common_ancestor(a, anc), anc);
    T_EQ_U64(fmt_morton_common_ancestor(a, a), a);
    T_EQ_U64(fmt_morton_ancestor(a, k), anc);
    T_EQ_U64(fmt_morton_ancestor(a, fmt_morton_depth(a)), a);
    T_EQ_U64(fmt_morton_ancestor(a, 0), 1);
  }
}

int main(void) {
  test_examples();
  test_exhaustive();
  test_valid();
  test_common_small();
  test_random();
  test_common_built();
  return t_done();
}
