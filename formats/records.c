/*
** records.c: the trace record layer (trace_records.md) and the node set.
**
** The record layer is the hot core of both trace writing and trace reading,
** so this file is written for speed first and keeps every validity rule of
** the spec in the decoder's inner loop, cheap enough to stay there:
**
**   fmt_renc_ray()    encodes one ray onto a chunk's stream (rays that
**                     read nothing are counted, and written out when a
**                     ray with reads follows or the stream is taken)
**   fmt_rdec_*()      decodes a stream a window of whole rays at a time
**   fmt_rec_decode()  decodes a whole stream into codes and ray offsets
**                     (one window as big as the chunk)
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

#include "fmt_internal.h"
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
  e->len = e->cnt_len = e->tail = 0;
  e->prev = 0;
}

void fmt_renc_free(fmt_renc *e) {
  if (!e) return;
  free(e->buf);
  free(e->cnt);
  e->buf = e->cnt = NULL;
  e->len = e->cap = e->cnt_len = e->cnt_cap = e->tail = 0;
}

/* Plain mode: the symbol section is the stream.  Prefix mode: the stream
** is varint(count section length), the count section, the symbols. */
fmt_status fmt_renc_stream(fmt_renc *e, uint8_t **scratch, size_t *scratch_cap, const uint8_t **s,
                           size_t *len) {
  const size_t t = e->tail;
  if (!e->prefix && !t) {
    *s = e->buf;
    *len = e->len;
    return FMT_OK;
  }
  const size_t cl = e->prefix ? e->cnt_len + t : 0; /* the count section's bytes */
  fmt_status st = fmt_grow((void **)scratch, scratch_cap, 10 + cl + e->len + t, 1);
  if (st) return st;
  uint8_t *out = *scratch, *p = out;
  if (e->prefix) {
    p += fmt_put_varint(p, cl);
    if (e->cnt_len) memcpy(p, e->cnt, e->cnt_len);
    memset(p + e->cnt_len, 0, t);
    p += cl;
  }
  if (e->len) memcpy(p, e->buf, e->len);
  memset(p + e->len, FMT_SYM_RAY, t);
  p += e->len + t;
  *s = out;
  *len = (size_t)(p - out);
  return FMT_OK;
}

/* Write the tail of rays that read nothing into the sections. */
static fmt_status renc_put_tail(fmt_renc *e) {
  const size_t t = e->tail;
  fmt_status st = fmt_grow((void **)&e->buf, &e->cap, e->len + t, 1);
  if (!st && e->prefix) st = fmt_grow((void **)&e->cnt, &e->cnt_cap, e->cnt_len + t, 1);
  if (st) return st;
  memset(e->buf + e->len, FMT_SYM_RAY, t);
  e->len += t;
  if (e->prefix) {
    memset(e->cnt + e->cnt_len, 0, t);
    e->cnt_len += t;
  }
  e->tail = 0;
  return FMT_OK;
}

/* Encode one ray.
**   0. A ray of no reads joins the tail (fmt_renc.tail); any other first
**      writes the tail out.
**   1. Emit RAY, and in prefix mode the copy count; the copied codes are
**      not re-encoded, and prev becomes the last copied code.
**   2. Emit each remaining code as ROOT, STEP k,o when the new code's
**      parent is prev or one of its ancestors, else JUMP. */
fmt_status fmt_renc_ray(fmt_renc *e, const uint64_t *codes, size_t n, size_t copy) {
  assert(copy <= n);
  assert(e->prefix || copy == 0);
  if (!n) {                                                            /* 0 */
    e->tail++;
    return FMT_OK;
  }
  if (e->tail) {
    fmt_status st = renc_put_tail(e);
    if (st) return st;
  }
  fmt_status st = fmt_grow((void **)&e->buf, &e->cap, e->len + 1 + (n - copy) * FMT_REC_MAX_PER_ACCESS, 1);
  if (!st && e->prefix) st = fmt_grow((void **)&e->cnt, &e->cnt_cap, e->cnt_len + 10, 1);
  if (st) return st;
  uint8_t *p = e->buf + e->len;
  uint64_t prev = e->prev;

  /* 1. */
  *p++ = FMT_SYM_RAY;
  if (e->prefix) {
    e->cnt_len += fmt_put_varint(e->cnt + e->cnt_len, copy);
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

/* A ray of no reads is its RAY symbol and, in prefix mode, a copy count of
** 0 (varint 0 is the one byte 0); it leaves prev alone.  Counted in the
** tail, written out later (fmt_renc.tail). */
fmt_status fmt_renc_empty(fmt_renc *e, size_t count) {
  e->tail += count;
  return FMT_OK;
}

/* ---------------------------------------------------------------- decoder */

/* Start decoding a stream (trace_records.md).
**   0. In prefix mode, split off the copy-count section. */
fmt_status fmt_rdec_init(fmt_rdec *s, const uint8_t *stream, size_t len, unsigned D, int P,
                         uint32_t R, uint32_t A, const char **what) {
  assert(D >= 1 && D <= FMT_MORTON_MAX_DEPTH);
  memset(s, 0, sizeof *s);
  s->p = stream;
  s->end = len ? stream + len : stream; /* an empty stream may be NULL */
  s->D = D;
  s->P = P;
  s->R = R;
  s->A = A;
  if (P) {                                                             /* 0 */
    uint64_t nq;
    size_t used = fmt_get_varint(s->p, s->end, &nq);
    if (!used || nq > (uint64_t)(s->end - s->p - used)) { *what = "bad count section length"; return FMT_E_SYMBOL; }
    s->q = s->p + used;
    s->qend = s->q + nq;
    s->p = s->qend;
  }
  return FMT_OK;
}

/* Decode the next window of whole rays into codes[] (cap codes; the
** window's codes follow a copy of the previous window's last ray, the
** source of prefix copies) and ray_start[] (rcap offsets).
**   1. STEP, the common case, is decoded inline: the parent of the new
**      code is t = prev >> 3k, and rules 2 and 3 together say
**      1 <= t < 2^(3(D-1)) (t = 0 when prev is 0 or k > depth(prev); the
**      bound keeps the child's depth below D), one unsigned compare.  Runs
**      of STEPs skip the bounds check on codes, see below.
**   2. ROOT and JUMP check rule 6 (a ray must be open) and rule 3.
**   3. RAY ends the ray before it, so the decoder notes its state there
**      (the window may end at it), records the offset, and in prefix mode
**      copies the first n codes of the previous ray (rule 5); the RAYs
**      that follow it directly and copy nothing take a short loop;
**   4. Out of room for a read: if the buffer had room for every read the
**      chunk still promised, there are too many (rule 7).  Otherwise, and
**      when ray_start is full, the window ends at the last RAY and the
**      next window decodes the ray open there again; with no complete ray
**      the caller must offer a bigger buffer (FMT_E_LIMIT).
**   5. At the end of the stream the counts must match exactly (rule 7).
** The inner loops are the whole-stream decoder's; a window costs a few
** stores per ray more. */
fmt_status fmt_rdec_window(fmt_rdec *s, uint64_t *codes, size_t cap, uint32_t *ray_start,
                           size_t rcap, fmt_view *v, const char **what) {
  const size_t keep = s->last_len;
  if (keep >= cap) return FMT_E_LIMIT;
  if (keep && s->last_off) memmove(codes, codes + s->last_off, keep * sizeof *codes);
  s->last_off = 0;                  /* the kept ray now leads the buffer */
  uint64_t *const base = codes + keep;
  const uint8_t *p = s->p, *const end = s->end, *q = s->q, *const qend = s->qend;
  uint64_t prev = s->prev;
  const uint64_t tlim = (1ull << (3 * (s->D - 1))) - 1;
  const uint64_t promised = s->A - s->done;       /* reads still to come */
  const int all_fit = (uint64_t)(cap - keep) >= promised;
  uint64_t *out = base;
  uint64_t *const oend = all_fit ? base + promised : codes + cap;
  uint32_t rays = s->rays, nr = 0;
  uint64_t *cur = codes;            /* start of the open ray */
  size_t last_len = 0;              /* length of the ray before it */
  const uint64_t *last = codes;
  /* Where this window's last RAY was, in the symbols and the counts: the
  ** window may end there.  (Its ray's index is nr - 1 and its start
  ** ray_start[nr - 1], so nothing else need be kept.) */
  const uint8_t *mp = p, *mq = q;
  uint64_t mprev;
  uint64_t *mout;
  uint32_t mnr;

  while (p < end) {
    /* 1. A run of STEPs.  Each takes one byte and gives one code, so the
    ** next min(end - p, oend - out) bytes cannot overflow codes. */
    size_t room = (size_t)(oend - out), left = (size_t)(end - p);
    const uint8_t *lim = p + (room < left ? room : left);
    while (p < lim) {
      unsigned sym = *p;
      if (UNLIKELY(sym >= FMT_SYM_STEP_END)) break;
      p++;
      uint64_t t = prev >> (3 * (sym >> 3));
      if (UNLIKELY(t - 1 >= tlim)) {
        *what = t == 0 && prev == 0 ? "STEP with no previous node" : "STEP leaves the octree";
        return FMT_E_SYMBOL;
      }
      prev = t << 3 | (sym & 7u);
      *out++ = prev;
    }
    if (p == end) break;
    unsigned sym = *p++;
    if (UNLIKELY(sym < FMT_SYM_STEP_END)) goto no_room; /* the run stopped at oend */
    switch (sym) {
      case FMT_SYM_ROOT: /* 2. */
        if (UNLIKELY(!rays)) goto no_ray;
        if (UNLIKELY(out == oend)) goto no_room;
        prev = 1;
        *out++ = 1;
        break;
      case FMT_SYM_JUMP: {
        uint64_t c;
        size_t used = fmt_get_varint(p, end, &c);
        if (!used) { *what = "bad JUMP varint"; return FMT_E_SYMBOL; }
        p += used;
        if (UNLIKELY(!rays)) goto no_ray;
        if (!fmt_morton_valid(c) || fmt_morton_depth(c) >= s->D) {
          *what = "JUMP to a code outside the octree";
          return FMT_E_SYMBOL;
        }
        if (UNLIKELY(out == oend)) goto no_room;
        prev = c;
        *out++ = c;
        break;
      }
      case FMT_SYM_RAY: /* 3. */
        if (UNLIKELY(rays == s->R)) { *what = "more rays than the chunk holds"; return FMT_E_CORRUPT; }
        if (UNLIKELY(nr + 1 >= rcap)) {   /* end before this RAY */
          mp = p - 1;
          mq = q;
          mnr = nr;
          mout = out;
          goto window_end;
        }
        mp = p - 1;
        mq = q;
        last = cur;
        last_len = rays ? (size_t)(out - cur) : 0;
        cur = out;
        ray_start[nr++] = (uint32_t)(out - base);
        rays++;
        if (s->P) {
          uint64_t n;
          size_t used = fmt_get_varint(q, qend, &n);
          if (!used) { *what = "bad RAY copy count"; return FMT_E_SYMBOL; }
          q += used;
          if (n > last_len) { *what = "RAY copies more than the previous ray"; return FMT_E_SYMBOL; }
          if (n > (uint64_t)(oend - out)) goto no_room;
          if (n) {
            memcpy(out, last, (size_t)n * sizeof *out);
            out += n;
            prev = out[-1];
          }
        }
        /* 3b. The RAYs that follow at once, with a copy count of 0 (a ray
        ** that misses the octree reads nothing: most of a frame's rays),
        ** in a loop of their own; each is a RAY of step 3 that copies
        ** nothing, and anything else goes the long way. */
        while (p < end && *p == FMT_SYM_RAY && (!s->P || (q < qend && *q == 0)) &&
               rays < s->R && nr + 1 < rcap) {
          mp = p++;
          mq = q;
          if (s->P) q++; /* plain mode has no count section: q is NULL */
          last = cur;
          last_len = (size_t)(out - cur);
          cur = out;
          ray_start[nr++] = (uint32_t)(out - base);
          rays++;
        }
        break;
      default:
        *what = "reserved symbol";
        return FMT_E_SYMBOL;
    }
  }
  /* 5. */
  if (q != qend) { *what = "unused copy counts"; return FMT_E_CORRUPT; }
  if (rays != s->R) { *what = "fewer rays than the chunk holds"; return FMT_E_CORRUPT; }
  if ((uint64_t)(out - base) != promised) { *what = "fewer reads than the chunk holds"; return FMT_E_CORRUPT; }
  mp = p;
  mq = q;
  mprev = prev;
  mout = out;
  mnr = nr;
  goto finish;

no_room: /* 4. */
  if (all_fit) { *what = "more reads than the chunk holds"; return FMT_E_CORRUPT; }
  mnr = nr ? nr - 1 : 0;                     /* end before the open ray */
  mout = base + (nr ? ray_start[nr - 1] : 0);
window_end:
  if (mnr == 0) return FMT_E_LIMIT;          /* not one whole ray fits */
  mprev = mout > base ? mout[-1] : s->prev;
finish:
  ray_start[mnr] = (uint32_t)(mout - base);
  v->codes = base;
  v->ray_start = ray_start;
  v->rays = mnr;
  v->reads = (size_t)(mout - base);
  v->first_ray = s->rays;
  /* The window's last ray, for the next window's prefix copies. */
  s->last_off = s->P ? (size_t)keep + ray_start[mnr - (mnr > 0)] : 0;
  s->last_len = s->P && mnr ? (size_t)(mout - base) - ray_start[mnr - 1] : 0;
  s->p = mp;
  s->q = mq;
  s->prev = mprev;
  s->rays += mnr;
  s->done += (uint64_t)(mout - base);
  return FMT_OK;
no_ray:
  *what = "read before the first RAY";
  return FMT_E_SYMBOL;
}

/* The whole stream in one window, into buffers sized for it. */
fmt_status fmt_rec_decode(const uint8_t *s, size_t len, unsigned D, int P,
                          uint32_t R, uint32_t A, uint64_t *codes,
                          uint32_t *ray_start, const char **what) {
  fmt_rdec st;
  fmt_status e = fmt_rdec_init(&st, s, len, D, P, R, A, what);
  if (e) return e;
  fmt_view v;
  /* Room for every read and ray, so the window ends only with the stream
  ** (codes has slack past A; ray_start's R + 1 offsets are R rays and the
  ** end). */
  e = fmt_rdec_window(&st, codes, (size_t)A + 1, ray_start, (size_t)R + 1, &v, what);
  if (e == FMT_E_LIMIT) { *what = "more reads than the chunk holds"; return FMT_E_CORRUPT; }
  return e;
}

/* ---------------------------------------------------------------- node set */

/* Load factor of the block table: it doubles when it would pass half full,
** which keeps linear probes short.  NODESET_MIN_SLOTS slots to start. */
#define NODESET_MIN_SLOTS 256u

static inline size_t nodeset_hash(uint64_t name, size_t mask) {
  uint64_t h = name * 0x9e3779b97f4a7c15ull;
  return (size_t)(h ^ (h >> 29)) & mask;
}

void fmt_nodeset_init(fmt_nodeset *s) { memset(s, 0, sizeof *s); }

void fmt_nodeset_free(fmt_nodeset *s) {
  if (!s) return;
  free(s->bkey);
  free(s->bidx);
  free(s->masks);
  fmt_nodeset_init(s);
}

static fmt_status nodeset_grow_table(fmt_nodeset *s) {
  size_t cap = s->bkey ? (s->tmask + 1) * 2 : NODESET_MIN_SLOTS;
  uint64_t *k = calloc(cap, sizeof *k);
  uint32_t *x = malloc(cap * sizeof *x);
  if (!k || !x) {
    free(k);
    free(x);
    return FMT_E_NOMEM;
  }
  for (size_t i = 0; s->bkey && i <= s->tmask; i++) {
    if (!s->bkey[i]) continue;
    size_t j = nodeset_hash(s->bkey[i], cap - 1);
    while (k[j]) j = (j + 1) & (cap - 1);
    k[j] = s->bkey[i];
    x[j] = s->bidx[i];
  }
  free(s->bkey);
  free(s->bidx);
  s->bkey = k;
  s->bidx = x;
  s->tmask = cap - 1;
  return FMT_OK;
}

/* The block named name1 (block name + 1), created empty when missing. */
static fmt_status nodeset_block(fmt_nodeset *s, uint64_t name1, unsigned depth, size_t *idx) {
  if (LIKELY(name1 == s->last_name[depth])) {
    *idx = s->last_idx[depth];
    return FMT_OK;
  }
  fmt_status st;
  if (UNLIKELY(!s->bkey || (s->nblocks + 1) * 2 > s->tmask + 1))
    if ((st = nodeset_grow_table(s))) return st;
  size_t j = nodeset_hash(name1, s->tmask);
  for (;;) {
    uint64_t k = s->bkey[j];
    if (k == name1) break;
    if (!k) {
      if (s->nblocks == s->cap_blocks) {
        size_t c = s->cap_blocks ? s->cap_blocks * 2 : 64;
        uint8_t *m = realloc(s->masks, c * 64);
        if (!m) return FMT_E_NOMEM;
        s->masks = m;
        s->cap_blocks = c;
      }
      memset(s->masks + s->nblocks * 64, 0, 64);
      s->bkey[j] = name1;
      s->bidx[j] = (uint32_t)s->nblocks++;
      break;
    }
    j = (j + 1) & s->tmask;
  }
  s->last_name[depth] = name1;
  *idx = s->last_idx[depth] = s->bidx[j];
  return FMT_OK;
}

/* Set bits of an 8-bit value, without the libgcc call __builtin_popcount
** becomes when the target lacks POPCNT. */
static inline unsigned popcount8(unsigned x) {
  x = x - ((x >> 1) & 0x55u);
  x = (x & 0x33u) + ((x >> 2) & 0x33u);
  return (x + (x >> 4)) & 0x0Fu;
}

/* Add the octants `bits` under parent p (p != 0); count the new codes. */
static fmt_status nodeset_add_group(fmt_nodeset *s, uint64_t p, unsigned bits) {
  size_t b;
  unsigned pd = fmt_morton_depth(p);
  fmt_status st = nodeset_block(s, (p >> 6) + 1, pd, &b);
  if (UNLIKELY(st)) return st;
  uint8_t *m = &s->masks[b * 64 + (p & 63)];
  unsigned fresh = bits & ~(unsigned)*m;
  if (fresh) {
    *m = (uint8_t)(*m | fresh);
    unsigned n = popcount8(fresh);
    s->count += n;
    s->per_depth[pd + 1] += n;
  }
  return FMT_OK;
}

fmt_status fmt_nodeset_add(fmt_nodeset *s, uint64_t code) {
  assert(fmt_morton_valid(code));
  if (UNLIKELY(code == 1)) {
    if (!s->has_root) {
      s->has_root = 1;
      s->count++;
      s->per_depth[0]++;
    }
    return FMT_OK;
  }
  return nodeset_add_group(s, code >> 3, 1u << (code & 7));
}

#ifndef NDEBUG
/* Invariant checker: the counts agree with the bits (count = the root flag
** plus every mask's popcount = the sum of per_depth), the table maps each
** block once, and the cache points at live blocks. */
static int nodeset_ok(const fmt_nodeset *s) {
  uint64_t bits = (uint64_t)s->has_root, sum = 0, blocks = 0;
  for (size_t i = 0; i < s->nblocks * 64; i++) bits += (uint64_t)__builtin_popcount(s->masks[i]);
  for (unsigned d = 0; d < FMT_MORTON_MAX_DEPTH; d++) sum += s->per_depth[d];
  for (size_t i = 0; s->bkey && i <= s->tmask; i++) {
    if (!s->bkey[i]) continue;
    if (s->bidx[i] >= s->nblocks) return 0;
    blocks++;
  }
  for (unsigned d = 0; d < FMT_MORTON_MAX_DEPTH; d++)
    if (s->last_name[d] && s->last_idx[d] >= s->nblocks) return 0;
  return bits == s->count && sum == s->count && blocks == s->nblocks;
}
#endif

fmt_status fmt_nodeset_merge(fmt_nodeset *dst, const fmt_nodeset *src) {
  assert(nodeset_ok(src));
  if (src->has_root && fmt_nodeset_add(dst, 1)) return FMT_E_NOMEM;
  for (size_t i = 0; src->bkey && i <= src->tmask; i++) {
    if (!src->bkey[i]) continue;
    uint64_t base = (src->bkey[i] - 1) << 6;
    const uint8_t *m = src->masks + (size_t)src->bidx[i] * 64;
    for (unsigned o = 0; o < 64; o++) {
      if (!m[o]) continue;
      fmt_status st = nodeset_add_group(dst, base | o, m[o]);
      if (st) return st;
    }
  }
  assert(nodeset_ok(dst));
  return FMT_OK;
}
