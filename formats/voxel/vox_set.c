/*
** vox_set.c: brick tables, sorted brick sets, radix sort and the voxel hash.
**
** See vox_int.h for what a brick is.  This file has four parts:
**
**   1. The local-index tables (Morton interleave of 3-bit coordinates).
**   2. vox_btab: an open-addressing hash table keyed by brick key, with a
**      one-entry cache in front because consecutive voxels of a triangle
**      nearly always fall in the same brick.
**   3. vox_radix_sort and vox_bset_from_tabs: flatten the tables, sort by
**      key, OR together bricks with equal keys.
**   4. vox_bset queries: count, codes, hash, membership, invariant check.
*/
#include <assert.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

#define XXH_STATIC_LINKING_ONLY
#include <xxhash.h>

#include "fmt.h"
#include "vox_int.h"

/* ------------------------------------------------------------------------ */
/* 1. Local index tables                                                    */
/* ------------------------------------------------------------------------ */

uint16_t vox_local[512];
uint16_t vox_unlocal[512];

static pthread_once_t tables_once = PTHREAD_ONCE_INIT;

static void tables_build(void) {
  for (unsigned p = 0; p < 512; p++) {
    unsigned x = p & 7, y = (p >> 3) & 7, z = p >> 6, b = 0;
    for (unsigned l = 0; l < 3; l++)
      b |= ((x >> l & 1u) | (y >> l & 1u) << 1 | (z >> l & 1u) << 2) << 3 * l;
    vox_local[p] = (uint16_t)b;
    vox_unlocal[b] = (uint16_t)p;
  }
}

void vox_tables_init(void) { pthread_once(&tables_once, tables_build); }

/* A block in OpenVDB's leaf order into a brick, a byte at a time.  Byte y
** of word x holds the voxels (x, y, 0..7); in the brick, voxel (x, y, z)
** is local bit x0 | y0<<1 | z0<<2 | x1<<3 | y1<<4 | z1<<5 | x2<<6 | y2<<7 |
** z2<<8 (bit k of c is c_k), i.e. bit (x0 | y0<<1 | x1<<3 | y1<<4) + z0*4 +
** z1*32 of word x2 | y2<<1 | z2<<2.  So the byte's low nibble (z2 = 0)
** and high nibble (z2 = 1) each land in one word, spread to the offsets
** 0, 4, 32 and 36 and shifted by the (x, y) part (at most 27, so the
** spread stays inside the word). */
static uint64_t nibble_spread(unsigned n) {
  return (uint64_t)(n & 1) | (uint64_t)(n >> 1 & 1) << 4 | (uint64_t)(n >> 2 & 1) << 32 |
         (uint64_t)(n >> 3 & 1) << 36;
}

void vox_brick_or_xyz(uint64_t m[8], const uint64_t w[8]) {
  for (unsigned x = 0; x < 8; x++) {
    const uint64_t wx = w[x];
    if (!wx) continue;
    for (unsigned y = 0; y < 8; y++) {
      const unsigned v = (unsigned)(wx >> 8 * y) & 0xFF;
      if (!v) continue;
      const unsigned sh = (x & 1) | (y & 1) << 1 | (x >> 1 & 1) << 3 | (y >> 1 & 1) << 4;
      const unsigned wi = (x >> 2) | (y >> 2) << 1;
      m[wi] |= nibble_spread(v & 15) << sh;
      m[wi | 4] |= nibble_spread(v >> 4) << sh;
    }
  }
}

/* ------------------------------------------------------------------------ */
/* 2. Brick hash tables                                                     */
/* ------------------------------------------------------------------------ */

/* Initial slot count of a table (power of two).  Default 4096; tables
** double when half full, so this only saves the first few rehashes. */
#define BTAB_INITIAL_SLOTS 4096u

static inline size_t slot_of(uint64_t key, size_t mask) {
  return (size_t)((key * 0x9e3779b97f4a7c15ull) >> 20) & mask;
}

vox_status vox_btab_init(vox_btab *t, unsigned depth) {
  memset(t, 0, sizeof *t);
  vox_tables_init();
  t->depth = depth;
  t->lb = vox_brick_levels(depth);
  t->keys = calloc(BTAB_INITIAL_SLOTS, sizeof *t->keys);
  t->idx = malloc(BTAB_INITIAL_SLOTS * sizeof *t->idx);
  if (!t->keys || !t->idx) {
    vox_btab_free(t);
    return VOX_E_NOMEM;
  }
  t->mask = BTAB_INITIAL_SLOTS - 1;
  return VOX_OK;
}

void vox_btab_free(vox_btab *t) {
  if (!t) return;
  free(t->keys);
  free(t->idx);
  free(t->b);
  memset(t, 0, sizeof *t);
}

/* Double the slot array and reinsert every brick. */
static int btab_grow(vox_btab *t) {
  size_t slots = (t->mask + 1) * 2;
  uint64_t *keys = fmt_huge_alloc(slots * sizeof *keys);
  uint32_t *idx = fmt_huge_alloc(slots * sizeof *idx);
  if (!keys || !idx) {
    free(keys);
    free(idx);
    return 0;
  }
  memset(keys, 0, slots * sizeof *keys);
  for (size_t i = 0; i < t->n; i++) {
    size_t s = slot_of(t->b[i].key, slots - 1);
    while (keys[s]) s = (s + 1) & (slots - 1);
    keys[s] = t->b[i].key;
    idx[s] = (uint32_t)i;
  }
  free(t->keys);
  free(t->idx);
  t->keys = keys;
  t->idx = idx;
  t->mask = slots - 1;
  return 1;
}

vox_brick *vox_btab_get(vox_btab *t, uint64_t key) {
  assert(key != 0);
  if (t->last && t->last_key == key) return t->last;
  size_t s = slot_of(key, t->mask);
  while (t->keys[s]) {
    if (t->keys[s] == key) {
      t->last_key = key;
      return t->last = &t->b[t->idx[s]];
    }
    s = (s + 1) & t->mask;
  }
  /* Not found: append a brick, then insert (growing first if half full). */
  if (t->n == UINT32_MAX || fmt_grow((void **)&t->b, &t->cap, t->n + 1, sizeof *t->b))
    return NULL;
  if ((t->n + 1) * 2 > t->mask + 1) {
    if (!btab_grow(t)) return NULL;
    s = slot_of(key, t->mask);
    while (t->keys[s]) s = (s + 1) & t->mask;
  }
  vox_brick *b = &t->b[t->n];
  memset(b, 0, sizeof *b);
  b->key = key;
  t->keys[s] = key;
  t->idx[s] = (uint32_t)t->n++;
  t->last_key = key;
  return t->last = b;
}

vox_status vox_btab_set(vox_btab *t, uint32_t x, uint32_t y, uint32_t z) {
  unsigned lb = t->lb;
  uint64_t key = fmt_morton_encode(x >> lb, y >> lb, z >> lb, t->depth - lb);
  vox_brick *b = vox_btab_get(t, key);
  if (!b) return VOX_E_NOMEM;
  unsigned bit = vox_local[(x & 7) | (y & 7) << 3 | (z & 7) << 6];
  b->m[bit >> 6] |= 1ull << (bit & 63);
  return VOX_OK;
}

/* ------------------------------------------------------------------------ */
/* 3. Sorting and merging                                                   */
/* ------------------------------------------------------------------------ */

/* Radix digit width in bits.  Default 11 (2048 counters, 16 KiB, fits L1);
** wider digits mean fewer passes over the data but cache-missing counters. */
#define RADIX_BITS 11u

void vox_radix_sort(uint64_t *a, uint32_t *p, size_t n, unsigned bits,
                    uint64_t *tmp, uint32_t *ptmp) {
  static const size_t R = (size_t)1 << RADIX_BITS;
  uint64_t *src = a, *dst = tmp;
  uint32_t *psrc = p, *pdst = ptmp;
  size_t cnt[(size_t)1 << RADIX_BITS];
  unsigned passes = 0;
  for (unsigned shift = 0; shift < bits; shift += RADIX_BITS, passes++) {
    memset(cnt, 0, sizeof cnt);
    for (size_t i = 0; i < n; i++) cnt[(src[i] >> shift) & (R - 1)]++;
    size_t sum = 0;
    for (size_t d = 0; d < R; d++) {
      size_t c = cnt[d];
      cnt[d] = sum;
      sum += c;
    }
    for (size_t i = 0; i < n; i++) {
      size_t o = cnt[(src[i] >> shift) & (R - 1)]++;
      dst[o] = src[i];
      if (p) pdst[o] = psrc[i];
    }
    uint64_t *t = src; src = dst; dst = t;
    uint32_t *u = psrc; psrc = pdst; pdst = u;
  }
  if (passes & 1) {
    memcpy(a, src, n * sizeof *a);
    if (p) memcpy(p, psrc, n * sizeof *p);
  }
}

/*
** Merge tables into a sorted set:
**   1. count the bricks and gather (key, global index) pairs;
**   2. radix sort the pairs by key (keys have 3(D-L)+1 bits);
**   3. walk the sorted pairs, OR-ing the masks of equal keys into one
**      output brick.
*/
vox_status vox_bset_from_tabs(vox_btab *const *tabs, size_t k, unsigned depth,
                              vox_bset *out) {
  memset(out, 0, sizeof *out);
  out->depth = depth;
  size_t total = 0;
  for (size_t i = 0; i < k; i++) total += tabs[i]->n;
  if (total == 0) return VOX_OK;
  if (total > UINT32_MAX) return VOX_E_NOMEM;

  /* 1. */
  uint64_t *keys = fmt_huge_alloc(total * sizeof *keys);
  uint64_t *ktmp = fmt_huge_alloc(total * sizeof *ktmp);
  uint32_t *ix = fmt_huge_alloc(total * sizeof *ix);
  uint32_t *itmp = fmt_huge_alloc(total * sizeof *itmp);
  const vox_brick **src = fmt_huge_alloc(total * sizeof *src);
  vox_brick *b = fmt_huge_alloc(total * sizeof *b);
  if (!keys || !ktmp || !ix || !itmp || !src || !b) {
    free(keys); free(ktmp); free(ix); free(itmp); free(src); free(b);
    return VOX_E_NOMEM;
  }
  size_t n = 0;
  for (size_t i = 0; i < k; i++)
    for (size_t j = 0; j < tabs[i]->n; j++) {
      src[n] = &tabs[i]->b[j];
      keys[n] = tabs[i]->b[j].key;
      ix[n] = (uint32_t)n;
      n++;
    }

  /* 2. */
  unsigned lb = vox_brick_levels(depth);
  vox_radix_sort(keys, ix, n, 3 * (depth - lb) + 1, ktmp, itmp);

  /* 3. */
  size_t m = 0;
  for (size_t i = 0; i < n; i++) {
    const vox_brick *s = src[ix[i]];
    if (m && b[m - 1].key == keys[i]) {
      for (int w = 0; w < 8; w++) b[m - 1].m[w] |= s->m[w];
    } else {
      b[m++] = *s;
    }
  }
  /* Tables never hold empty bricks, but a caller may have created one with
  ** vox_btab_get and set nothing; drop those. */
  size_t w = 0;
  for (size_t i = 0; i < m; i++) {
    uint64_t any = 0;
    for (int q = 0; q < 8; q++) any |= b[i].m[q];
    if (any) b[w++] = b[i];
  }
  free(keys); free(ktmp); free(ix); free(itmp); free(src);
  out->b = b;
  out->n = w;
  assert(vox_bset_check(out));
  return VOX_OK;
}

/* ------------------------------------------------------------------------ */
/* 4. Queries                                                               */
/* ------------------------------------------------------------------------ */

void vox_bset_clear(vox_bset *s) {
  free(s->b);
  s->b = NULL;
  s->n = 0;
}

uint64_t vox_bset_count(const vox_bset *s) {
  uint64_t c = 0;
  for (size_t i = 0; i < s->n; i++)
    for (int w = 0; w < 8; w++) c += (uint64_t)__builtin_popcountll(s->b[i].m[w]);
  return c;
}

void vox_bset_codes(const vox_bset *s, uint64_t *out) {
  unsigned sh = 3 * vox_brick_levels(s->depth);
  size_t o = 0;
  for (size_t i = 0; i < s->n; i++) {
    uint64_t base = s->b[i].key << sh;
    for (unsigned w = 0; w < 8; w++)
      for (uint64_t m = s->b[i].m[w]; m; m &= m - 1)
        out[o++] = base | (w << 6 | (unsigned)__builtin_ctzll(m));
  }
}

/* The voxels' parents from the bricks.  A brick of L levels holds the
** 8^(L-1) parents key << 3(L-1) | q, q ascending, and parent q's child
** mask is byte q of the brick's mask (bits 8q..8q+7: local index
** q << 3 | octant), so the parents come in ascending order, each once,
** without listing a voxel. */
static inline unsigned byte_nonzero_count(uint64_t w) {
  const uint64_t lo7 = 0x7F7F7F7F7F7F7F7Full;
  return (unsigned)__builtin_popcountll((((w & lo7) + lo7) | w) & ~lo7);
}

size_t vox_bset_parent_count(const vox_bset *s) {
  size_t c = 0;
  for (size_t i = 0; i < s->n; i++)
    for (unsigned w = 0; w < 8; w++) c += byte_nonzero_count(s->b[i].m[w]);
  return c;
}

void vox_bset_parents(const vox_bset *s, uint64_t *codes, uint8_t *masks) {
  unsigned sh = 3 * (vox_brick_levels(s->depth) - 1);
  size_t o = 0;
  for (size_t i = 0; i < s->n; i++) {
    uint64_t base = s->b[i].key << sh;
    for (unsigned w = 0; w < 8; w++)
      for (uint64_t m = s->b[i].m[w]; m;) {
        unsigned k = (unsigned)__builtin_ctzll(m) >> 3;     /* byte of m */
        codes[o] = base | (w << 3 | k);
        masks[o++] = (uint8_t)(m >> 8 * k);
        m &= ~(0xFFull << 8 * k);
      }
  }
}

/* Codes per XXH64_update call when hashing.  Default 512 (4 KiB of bytes);
** only the call overhead depends on it. */
#define HASH_BATCH 512

uint64_t vox_hash_codes(const uint64_t *codes, size_t n) {
  XXH64_state_t st;
  unsigned char buf[8 * HASH_BATCH];
  XXH64_reset(&st, 0);
  size_t f = 0;
  for (size_t i = 0; i < n; i++) {
    uint64_t c = codes[i];
    for (int k = 0; k < 8; k++) buf[f++] = (unsigned char)(c >> 8 * k);
    if (f == sizeof buf) {
      XXH64_update(&st, buf, f);
      f = 0;
    }
  }
  XXH64_update(&st, buf, f);
  return XXH64_digest(&st);
}

uint64_t vox_bset_hash(const vox_bset *s) {
  XXH64_state_t st;
  unsigned char buf[8 * HASH_BATCH];
  unsigned sh = 3 * vox_brick_levels(s->depth);
  XXH64_reset(&st, 0);
  size_t f = 0;
  for (size_t i = 0; i < s->n; i++) {
    uint64_t base = s->b[i].key << sh;
    for (unsigned w = 0; w < 8; w++)
      for (uint64_t m = s->b[i].m[w]; m; m &= m - 1) {
        uint64_t c = base | (w << 6 | (unsigned)__builtin_ctzll(m));
        for (int k = 0; k < 8; k++) buf[f++] = (unsigned char)(c >> 8 * k);
        if (f == sizeof buf) {
          XXH64_update(&st, buf, f);
          f = 0;
        }
      }
  }
  XXH64_update(&st, buf, f);
  return XXH64_digest(&st);
}

int vox_bset_contains(const vox_bset *s, uint32_t x, uint32_t y, uint32_t z) {
  unsigned d = s->depth, lb = vox_brick_levels(d);
  if (d == 0 || x >> d || y >> d || z >> d) return 0;
  uint64_t key = fmt_morton_encode(x >> lb, y >> lb, z >> lb, d - lb);
  size_t lo = 0, hi = s->n;
  while (lo < hi) {
    size_t mid = lo + (hi - lo) / 2;
    if (s->b[mid].key < key) lo = mid + 1;
    else hi = mid;
  }
  if (lo == s->n || s->b[lo].key != key) return 0;
  vox_tables_init();
  unsigned bit = vox_local[(x & 7) | (y & 7) << 3 | (z & 7) << 6];
  return (int)(s->b[lo].m[bit >> 6] >> (bit & 63) & 1u);
}

int vox_bset_check(const vox_bset *s) {
  unsigned d = s->depth, lb = vox_brick_levels(d);
  if (d < 1 || d > VOX_MAX_DEPTH) return 0;
  unsigned localbits = 3 * lb;  /* 3, 6 or 9 */
  for (size_t i = 0; i < s->n; i++) {
    uint64_t k = s->b[i].key;
    if (!fmt_morton_valid(k) || fmt_morton_depth(k) != d - lb) return 0;
    if (i && s->b[i - 1].key >= k) return 0;
    uint64_t any = 0;
    for (unsigned w = 0; w < 8; w++) {
      uint64_t m = s->b[i].m[w];
      any |= m;
      if (localbits < 9) {
        uint64_t allowed = w ? 0 : (localbits == 6 ? ~0ull : 0xffull);
        if (m & ~allowed) return 0;
      }
    }
    if (!any) return 0;
  }
  return 1;
}
