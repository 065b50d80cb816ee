/*
** records.c: the trace record layer (trace_records.md) and the node set.
**
** The record layer is the hot core of both trace writing and trace reading,
** so this file is written for speed first and keeps every validity rule of
** the spec in the decoder's inner loop, cheap enough to stay there:
**
**   fmt_renc_ray()    encodes one ray onto a chunk's stream
**   fmt_rec_decode()  decodes a whole stream into codes and ray offsets
**   fmt_nodeset_*     an exact hash set of codes, counting per depth
**
** The decoder never trusts the stream: every symbol is checked against the
** seven rules of the spec, and every write is bounds-checked against the
** counts the container promised, so a hostile stream cannot write past the
** buffers or produce a code the scene cannot have.
*/
#include "fmt_records.h"

#include <assert.h>
#include <stdlib.h>
#include <string.h>

#include "fmt_le.h"

#if defined(__GNUC__)
#define LIKELY(x) __builtin_expect(!!(x), 1)
#define UNLIKELY(x) __builtin_expect(!!(x), 0)
#else
#define LIKELY(x) (x)
#define UNLIKELY(x) (x)
#endif

/* ---------------------------------------------------------------- encoder */

void fmt_renc_reset(fmt_renc *e) {
  e->len = 0;
  e->prev = 0;
}

void fmt_renc_free(fmt_renc *e) {
  free(e->buf);
  e->buf = NULL;
  e->len = e->cap = 0;
}

static fmt_status renc_reserve(fmt_renc *e, size_t need) {
  if (e->cap - e->len >= need) return FMT_OK;
  size_t cap = e->cap ? e->cap : 65536;
  while (cap - e->len < need) cap *= 2;
  uint8_t *b = realloc(e->buf, cap);
  if (!b) return FMT_E_NOMEM;
  e->buf = b;
  e->cap = cap;
  return FMT_OK;
}

/* Encode one ray.
**   1. Emit RAY, and in prefix mode the copy count; the copied codes are
**      not re-encoded, and prev becomes the last copied code.
**   2. Emit each remaining code as ROOT, STEP k,o when the new code's
**      parent is prev or one of its ancestors, else JUMP. */
fmt_status fmt_renc_ray(fmt_renc *e, const uint64_t *codes, size_t n, size_t copy) {
  assert(copy <= n);
  assert(e->prefix || copy == 0);
  fmt_status st = renc_reserve(e, FMT_REC_MAX_PER_RAY + (n - copy) * FMT_REC_MAX_PER_ACCESS);
  if (st) return st;
  uint8_t *p = e->buf + e->len;
  uint64_t prev = e->prev;

  /* 1. */
  *p++ = FMT_SYM_RAY;
  if (e->prefix) {
    p += fmt_put_varint(p, copy);
    if (copy) prev = codes[copy - 1];
  }

  /* 2. */
  int pd = prev ? (int)fmt_morton_depth(prev) : 0;
  for (size_t i = copy; i < n; i++) {
    uint64_t c = codes[i];
    assert(fmt_morton_valid(c));
    int cd = (int)fmt_morton_depth(c);
    int k = pd - cd + 1;
    if (c == 1) {
      *p++ = FMT_SYM_ROOT;
    } else if (prev && k >= 0 && (prev >> (3 * k)) == (c >> 3)) {
      assert(k <= 20);
      *p++ = (uint8_t)(k << 3 | (int)(c & 7));
    } else {
      *p++ = FMT_SYM_JUMP;
      p += fmt_put_varint(p, c);
    }
    prev = c;
    pd = cd;
  }
  e->prev = prev;
  e->len = (size_t)(p - e->buf);
  return FMT_OK;
}

/* ---------------------------------------------------------------- decoder */

/* Decode a stream (trace_records.md).
**   1. STEP, the common case, is decoded inline: with q = depth(prev) - k,
**      the new code has depth q + 1, and rules 2 and 3 together say
**      0 <= q < D - 1, one unsigned compare.  depth(prev) is kept as -1
**      while there is no prev, which makes q negative, so rule 2's
**      "prev = 0" case fails the same compare.
**   2. ROOT and JUMP check rule 6 (a ray must be open) and rule 3.
**   3. RAY records the offset, and in prefix mode copies the first n codes
**      of the previous ray (rule 5).
**   4. At the end the counts must match exactly (rule 7). */
fmt_status fmt_rec_decode(const uint8_t *s, size_t len, unsigned D, int P,
                          uint32_t R, uint32_t A, uint64_t *codes,
                          uint32_t *ray_start, const char **what) {
  const uint8_t *p = s, *end = s + len;
  uint64_t *out = codes, *const oend = codes + A;
  uint64_t prev = 0;
  int d = -1;                       /* depth of prev, -1 when none */
  const unsigned dm1 = D - 1;       /* q must be below this */
  uint32_t rays = 0;
  uint64_t *cur = codes;            /* start of the open ray */
  size_t last_len = 0;              /* length of the ray before it */
  const uint64_t *last = codes;

  assert(D >= 1 && D <= FMT_MORTON_MAX_DEPTH);
  while (p < end) {
    unsigned sym = *p++;
    /* 1. */
    if (LIKELY(sym < FMT_SYM_STEP_END)) {
      unsigned k = sym >> 3;
      unsigned q = (unsigned)(d - (int)k);
      if (UNLIKELY(q >= dm1)) {
        *what = d < 0 ? "STEP with no previous node" : "STEP leaves the octree";
        return FMT_E_SYMBOL;
      }
      if (UNLIKELY(out == oend)) goto too_many;
      prev = ((prev >> (3 * k)) << 3) | (sym & 7u);
      d = (int)q + 1;
      *out++ = prev;
      continue;
    }
    switch (sym) {
      case FMT_SYM_ROOT: /* 2. */
        if (UNLIKELY(!rays)) goto no_ray;
        if (UNLIKELY(out == oend)) goto too_many;
        prev = 1;
        d = 0;
        *out++ = 1;
        break;
      case FMT_SYM_JUMP: {
        uint64_t c;
        size_t used = fmt_get_varint(p, end, &c);
        if (!used) { *what = "bad JUMP varint"; return FMT_E_SYMBOL; }
        p += used;
        if (UNLIKELY(!rays)) goto no_ray;
        if (!fmt_morton_valid(c) || fmt_morton_depth(c) >= D) {
          *what = "JUMP to a code outside the octree";
          return FMT_E_SYMBOL;
        }
        if (UNLIKELY(out == oend)) goto too_many;
        prev = c;
        d = (int)fmt_morton_depth(c);
        *out++ = c;
        break;
      }
      case FMT_SYM_RAY: /* 3. */
        if (UNLIKELY(rays == R)) { *what = "more rays than the chunk holds"; return FMT_E_CORRUPT; }
        last = cur;
        last_len = rays ? (size_t)(out - cur) : 0;
        cur = out;
        ray_start[rays++] = (uint32_t)(out - codes);
        if (P) {
          uint64_t n;
          size_t used = fmt_get_varint(p, end, &n);
          if (!used) { *what = "bad RAY copy count"; return FMT_E_SYMBOL; }
          p += used;
          if (n > last_len) { *what = "RAY copies more than the previous ray"; return FMT_E_SYMBOL; }
          if (n > (uint64_t)(oend - out)) goto too_many;
          if (n) {
            memcpy(out, last, (size_t)n * sizeof *out);
            out += n;
            prev = out[-1];
            d = (int)fmt_morton_depth(prev);
          }
        }
        break;
      default:
        *what = "reserved symbol";
        return FMT_E_SYMBOL;
    }
  }
  /* 4. */
  if (rays != R) { *what = "fewer rays than the chunk holds"; return FMT_E_CORRUPT; }
  if (out != oend) { *what = "fewer reads than the chunk holds"; return FMT_E_CORRUPT; }
  ray_start[R] = A;
  return FMT_OK;
too_many:
  *what = "more reads than the chunk holds";
  return FMT_E_CORRUPT;
no_ray:
  *what = "read before the first RAY";
  return FMT_E_SYMBOL;
}

/* ---------------------------------------------------------------- node set */

/* Load factor: the table doubles when it would pass half full.  Half keeps
** linear probes short (about 1.5 slots on a hit); a fuller table saves
** memory at the cost of longer probes. */
#define NODESET_MIN_CAP 1024u

static inline size_t nodeset_hash(uint64_t code, size_t mask) {
  uint64_t h = code * 0x9e3779b97f4a7c15ull;
  return (size_t)(h ^ (h >> 29)) & mask;
}

void fmt_nodeset_init(fmt_nodeset *s) { memset(s, 0, sizeof *s); }

void fmt_nodeset_free(fmt_nodeset *s) {
  free(s->slot);
  fmt_nodeset_init(s);
}

static fmt_status nodeset_grow(fmt_nodeset *s) {
  size_t cap = s->slot ? (s->mask + 1) * 2 : NODESET_MIN_CAP;
  uint64_t *t = calloc(cap, sizeof *t);
  if (!t) return FMT_E_NOMEM;
  if (s->slot) {
    for (size_t i = 0; i <= s->mask; i++) {
      uint64_t c = s->slot[i];
      if (!c) continue;
      size_t j = nodeset_hash(c, cap - 1);
      while (t[j]) j = (j + 1) & (cap - 1);
      t[j] = c;
    }
    free(s->slot);
  }
  s->slot = t;
  s->mask = cap - 1;
  return FMT_OK;
}

fmt_status fmt_nodeset_add(fmt_nodeset *s, uint64_t code) {
  assert(code != 0);
  if (UNLIKELY(!s->slot || (s->count + 1) * 2 > s->mask + 1)) {
    fmt_status st = nodeset_grow(s);
    if (st) return st;
  }
  size_t j = nodeset_hash(code, s->mask);
  for (;;) {
    uint64_t c = s->slot[j];
    if (c == code) return FMT_OK;
    if (!c) break;
    j = (j + 1) & s->mask;
  }
  s->slot[j] = code;
  s->count++;
  s->per_depth[fmt_morton_depth(code)]++;
  return FMT_OK;
}

fmt_status fmt_nodeset_merge(fmt_nodeset *dst, const fmt_nodeset *src) {
  if (!src->slot) return FMT_OK;
  for (size_t i = 0; i <= src->mask; i++) {
    if (src->slot[i]) {
      fmt_status st = fmt_nodeset_add(dst, src->slot[i]);
      if (st) return st;
    }
  }
  return FMT_OK;
}
