/*
** test_records.c: the record layer against its spec (trace_records.md).
**
**   1. The spec's worked example encodes to exactly its bytes and decodes
**      back.
**   1b. Rays that read nothing, held back by the encoder, give the
**      spec's bytes at the start, in the middle and at the end of a chunk.
**   2. Every validity rule of the spec rejects a hand-made stream that
**      breaks it, and nothing else does: each bad stream is a one-byte
**      change of a good one.
**   3. Varint edge cases: 10-byte maximum, overlong and overflowing forms.
**   4. Windows (fmt_rdec_window): a stream of rays with prefix copies,
**      empty rays (alone and in runs) and a ray longer than the buffer, decoded a window at a
**      time with every small buffer size, gives the whole decode's rays.
*/
#include <stdlib.h>
#include <string.h>

#include "fmt_le.h"
#include "fmt_records.h"
#include "t.h"

static fmt_status dec(const uint8_t *s, size_t n, unsigned D, int P, uint32_t R, uint32_t A,
                      uint64_t *codes, const char **what) {
  uint32_t rs[64];
  return fmt_rec_decode(s, n, D, P, R, A, codes, rs, what);
}

static void test_example(void) {
  fmt_renc e;
  uint8_t *scratch = NULL;
  size_t scratch_cap = 0;
  memset(&e, 0, sizeof e);
  e.prefix = 1;
  const uint64_t r1[] = {1, 8, 64}, r2[] = {1, 8, 71, 15};
  T_EQ_INT(fmt_renc_ray(&e, r1, 3, 0), FMT_OK);
  T_EQ_INT(fmt_renc_ray(&e, r2, 4, 2), FMT_OK);
  const uint8_t *s;
  size_t n;
  T_EQ_INT(fmt_renc_stream(&e, &scratch, &scratch_cap, &s, &n), FMT_OK);
  const uint8_t want[] = {0x02, 0x00, 0x02, 0xF2, 0xF0, 0x00, 0x00, 0xF2, 0x07, 0x17};
  T_EQ_U64(n, sizeof want);
  T_CHECK(n == sizeof want && !memcmp(s, want, n));
  uint64_t codes[16 + FMT_REC_SLACK];
  uint32_t rs[4];
  const char *what = NULL;
  T_EQ_INT(fmt_rec_decode(want, sizeof want, 3, 1, 2, 7, codes, rs, &what), FMT_OK);
  const uint64_t all[] = {1, 8, 64, 1, 8, 71, 15};
  T_CHECK(!memcmp(codes, all, sizeof all));
  T_EQ_U64(rs[0], 0);
  T_EQ_U64(rs[1], 3);
  T_EQ_U64(rs[2], 7);
  fmt_renc_free(&e);
  fmt_renc_free(NULL);                   /* the frees accept NULL */
  fmt_nodeset_free(NULL);
  free(scratch);
}

/* 1b. Rays that read nothing, which the encoder holds back as a count
** (fmt_renc.tail) and writes out when a ray with reads follows or the
** stream is taken: a chunk that starts, goes on and ends with them, in
** both modes, gives the spec's bytes (each one RAY and, in prefix mode, a
** copy count of 0), whether they come one call each or as one run. */
static void test_empty_rays(void) {
  static const uint8_t want_p[] = {0x05, 0, 0, 0, 0, 0, 0xF2, 0xF2, 0xF0, 0x00, 0xF2, 0xF2, 0xF2};
  static const uint8_t want_plain[] = {0xF2, 0xF2, 0xF0, 0x00, 0xF2, 0xF2, 0xF2};
  static const uint8_t want_none_p[] = {0x03, 0, 0, 0, 0xF2, 0xF2, 0xF2};
  const uint64_t r[] = {1, 8};
  for (int P = 0; P < 2; P++)
    for (int runs = 0; runs < 2; runs++) {
      fmt_renc e;
      memset(&e, 0, sizeof e);
      e.prefix = P;
      uint8_t *scratch = NULL;
      size_t cap = 0, n;
      const uint8_t *s;
      T_EQ_INT(fmt_renc_ray(&e, NULL, 0, 0), FMT_OK);
      T_EQ_INT(fmt_renc_ray(&e, r, 2, 0), FMT_OK);
      if (runs) {
        T_EQ_INT(fmt_renc_empty(&e, 3), FMT_OK);
      } else {
        for (int k = 0; k < 3; k++) T_EQ_INT(fmt_renc_ray(&e, NULL, 0, 0), FMT_OK);
      }
      T_EQ_INT(fmt_renc_stream(&e, &scratch, &cap, &s, &n), FMT_OK);
      const uint8_t *want = P ? want_p : want_plain;
      const size_t wn = P ? sizeof want_p : sizeof want_plain;
      T_CHECK(n == wn && !memcmp(s, want, wn));
      uint64_t codes[2 + FMT_REC_SLACK];
      uint32_t rs[6];
      const char *what = NULL;
      T_EQ_INT(fmt_rec_decode(s, n, 3, P, 5, 2, codes, rs, &what), FMT_OK);
      T_CHECK(codes[0] == 1 && codes[1] == 8);
      T_CHECK(rs[0] == 0 && rs[1] == 0 && rs[2] == 2 && rs[3] == 2 && rs[4] == 2 && rs[5] == 2);
      /* The next chunk: empty rays alone. */
      fmt_renc_reset(&e);
      T_EQ_INT(fmt_renc_empty(&e, 3), FMT_OK);
      T_EQ_INT(fmt_renc_stream(&e, &scratch, &cap, &s, &n), FMT_OK);
      T_CHECK(P ? n == sizeof want_none_p && !memcmp(s, want_none_p, n)
                : n == 3 && !memcmp(s, want_plain + 4, 3));
      T_EQ_INT(fmt_rec_decode(s, n, 3, P, 3, 0, codes, rs, &what), FMT_OK);
      T_CHECK(rs[0] == 0 && rs[1] == 0 && rs[2] == 0 && rs[3] == 0);
      fmt_renc_free(&e);
      free(scratch);
    }
}

static void test_rules(void) {
  uint64_t c[64];
  const char *what;
  /* A good plain stream: D=4, rays [1,8,64] and [1,15]. */
  const uint8_t good[] = {0xF2, 0xF0, 0x00, 0x00, 0xF2, 0xF0, 0x07};
  T_EQ_INT(dec(good, sizeof good, 4, 0, 2, 5, c, &what), FMT_OK);
  uint8_t b[sizeof good];
#define BAD(i, v, D, R, A, st) do { memcpy(b, good, sizeof b); b[i] = (v); \
    T_EQ_INT(dec(b, sizeof b, D, 0, R, A, c, &what), st); } while (0)
  BAD(2, 0xA8, 4, 2, 5, FMT_E_SYMBOL);  /* 1: reserved symbol (first reserved value) */
  BAD(2, 0xEF, 4, 2, 5, FMT_E_SYMBOL);  /* 1: last of the low reserved range */
  BAD(6, 0xF3, 4, 2, 5, FMT_E_SYMBOL);  /* 1: first of the high reserved range */
  BAD(6, 0x08, 4, 2, 5, FMT_E_SYMBOL);  /* 2: STEP 1,0 from the root: k > depth */
  BAD(1, 0x00, 4, 2, 5, FMT_E_SYMBOL);  /* 2: STEP with no prev */
  T_EQ_INT(dec(good, sizeof good, 2, 0, 2, 5, c, &what), FMT_E_SYMBOL); /* 3: 64 has depth 2 = D */
  T_EQ_INT(dec(good, sizeof good, 3, 0, 2, 5, c, &what), FMT_OK);
  BAD(0, 0xF0, 4, 2, 5, FMT_E_SYMBOL);  /* 6: ROOT before RAY */
  T_EQ_INT(dec(good, sizeof good, 4, 0, 3, 5, c, &what), FMT_E_CORRUPT); /* 7: too few rays */
  T_EQ_INT(dec(good, sizeof good, 4, 0, 1, 5, c, &what), FMT_E_CORRUPT); /* 7: too many rays */
  T_EQ_INT(dec(good, sizeof good, 4, 0, 2, 6, c, &what), FMT_E_CORRUPT); /* 7: too few codes */
  T_EQ_INT(dec(good, sizeof good, 4, 0, 2, 4, c, &what), FMT_E_CORRUPT); /* 7: too many codes */
  /* D = 1: only the root exists, and no STEP is ever valid. */
  const uint8_t root_only[] = {0xF2, 0xF0, 0xF2, 0xF0, 0x00};
  T_EQ_INT(dec(root_only, 2, 1, 0, 1, 1, c, &what), FMT_OK);
  T_EQ_INT(dec(root_only, 5, 1, 0, 2, 3, c, &what), FMT_E_SYMBOL);
  /* 3: JUMP to 0, to an invalid code, to depth D. */
  const uint8_t j0[] = {0xF2, 0xF1, 0x00}, j2[] = {0xF2, 0xF1, 0x02}, j64[] = {0xF2, 0xF1, 0x40};
  T_EQ_INT(dec(j0, 3, 4, 0, 1, 1, c, &what), FMT_E_SYMBOL);
  T_EQ_INT(dec(j2, 3, 4, 0, 1, 1, c, &what), FMT_E_SYMBOL);
  T_EQ_INT(dec(j64, 3, 3, 0, 1, 1, c, &what), FMT_OK);
  T_EQ_INT(dec(j64, 3, 2, 0, 1, 1, c, &what), FMT_E_SYMBOL);
  /* 5: copying more than the previous ray holds; P=1 stream:
  ** counts {0, 4} but the first ray has 3 codes. */
  const uint8_t cp[] = {0x02, 0x00, 0x04, 0xF2, 0xF0, 0x00, 0x00, 0xF2};
  T_EQ_INT(dec(cp, sizeof cp, 4, 1, 2, 7, c, &what), FMT_E_SYMBOL);
  const uint8_t cp3[] = {0x02, 0x00, 0x03, 0xF2, 0xF0, 0x00, 0x00, 0xF2};
  T_EQ_INT(dec(cp3, sizeof cp3, 4, 1, 2, 6, c, &what), FMT_OK);
  T_EQ_U64(c[5], 64);
  /* 7: unused counts; 4: count_len past the end. */
  const uint8_t extra[] = {0x02, 0x00, 0x00, 0xF2, 0xF0};
  T_EQ_INT(dec(extra, sizeof extra, 4, 1, 1, 1, c, &what), FMT_E_CORRUPT);
  const uint8_t longlen[] = {0x09, 0x00, 0xF2, 0xF0};
  T_EQ_INT(dec(longlen, sizeof longlen, 4, 1, 1, 1, c, &what), FMT_E_SYMBOL);
  /* Empty rays only. */
  const uint8_t empties[] = {0x03, 0x00, 0x00, 0x00, 0xF2, 0xF2, 0xF2};
  T_EQ_INT(dec(empties, sizeof empties, 9, 1, 3, 0, c, &what), FMT_OK);
}

static void test_varint(void) {
  uint8_t b[16];
  uint64_t v;
  const uint64_t vals[] = {0, 1, 127, 128, 16383, 16384, 1ull << 35, ~0ull >> 1, ~0ull};
  for (size_t i = 0; i < sizeof vals / sizeof *vals; i++) {
    size_t n = fmt_put_varint(b, vals[i]);
    T_EQ_U64(fmt_get_varint(b, b + n, &v), n);
    T_EQ_U64(v, vals[i]);
    T_EQ_U64(fmt_get_varint(b, b + n - 1, &v), 0); /* truncated */
  }
  T_EQ_U64(fmt_put_varint(b, ~0ull), 10);
  const uint8_t over[] = {0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0x02};
  T_EQ_U64(fmt_get_varint(over, over + 10, &v), 0);         /* overflows 64 bits */
  const uint8_t eleven[] = {0x80, 0x80, 0x80, 0x80, 0x80, 0x80, 0x80, 0x80, 0x80, 0x80, 0x01};
  T_EQ_U64(fmt_get_varint(eleven, eleven + 11, &v), 0);    /* 11 bytes */
  const uint8_t overlong[] = {0x81, 0x00};
  T_EQ_U64(fmt_get_varint(overlong, overlong + 2, &v), 0); /* overlong */
}

/* 4. Rays down a depth-6 octree: each shares a random prefix with the one
** before (so prefix mode copies), some are empty, alone and in runs (at
** the start, inside and at the end: the decoder's loop for RAYs that copy
** nothing), one is long. */
static void test_windows(void) {
  enum { NR = 120, D = 6 };
  uint64_t rays[NR][64];
  size_t len[NR] = {0};
  uint64_t A = 0;
  for (int r = 0; r < NR; r++) {
    int empty = r % 17 == 5 || r < 3 || (r >= 30 && r < 38) || r >= NR - 3;
    size_t n = empty ? 0 : r == 60 ? 40 : 1 + t_randn(D);
    uint64_t c = 1;
    for (size_t k = 0; k < n; k++) {
      if (k && r && k < len[r - 1] && t_randn(3)) c = rays[r - 1][k];
      else if (k % D == 0) c = 1;
      else c = c << 3 | t_randn(8);
      rays[r][k] = c;
    }
    len[r] = n;
    A += n;
  }
  for (int P = 0; P < 2; P++) {
    fmt_renc e;
    uint8_t *scratch = NULL;
    size_t scratch_cap = 0;
    memset(&e, 0, sizeof e);
    e.prefix = P;
    for (int r = 0; r < NR; r++) {
      size_t copy = 0;
      while (P && r && copy < len[r] && copy < len[r - 1] && rays[r][copy] == rays[r - 1][copy]) copy++;
      T_EQ_INT(fmt_renc_ray(&e, rays[r], len[r], copy), FMT_OK);
    }
    const uint8_t *s;
    size_t n;
    T_EQ_INT(fmt_renc_stream(&e, &scratch, &scratch_cap, &s, &n), FMT_OK);
    for (size_t cap = 1; cap <= 48; cap++)
      for (size_t rcap = 2; rcap <= 5; rcap++) {
        fmt_rdec st;
        const char *what = NULL;
        T_EQ_INT(fmt_rdec_init(&st, s, n, D, P, NR, (uint32_t)A, &what), FMT_OK);
        size_t c = cap;
        uint64_t *buf = malloc(c * sizeof *buf);
        uint32_t rs[5];
        int r = 0, bad = 0, limits = 0;
        for (;;) {
          fmt_view v;
          fmt_status w = fmt_rdec_window(&st, buf, c, rs, rcap, &v, &what);
          if (w == FMT_E_LIMIT) {
            limits++;
            uint64_t *nb = realloc(buf, (c *= 2) * sizeof *buf);
            if (!T_CHECK(nb != NULL)) { bad = 1; break; }
            buf = nb;
            continue;
          }
          if (w != FMT_OK) { T_EQ_INT(w, FMT_OK); bad = 1; break; }
          if (!v.rays) break;
          bad |= v.first_ray != (uint32_t)r || v.reads != v.ray_start[v.rays];
          for (uint32_t i = 0; i < v.rays; i++, r++) {
            bad |= v.ray_start[i + 1] - v.ray_start[i] != len[r];
            for (size_t k = 0; k < len[r] && !bad; k++) bad |= v.codes[v.ray_start[i] + k] != rays[r][k];
          }
        }
        T_CHECK(!bad && r == NR);
        T_CHECK(cap >= 40 || limits > 0);   /* the 40-read ray needs a bigger buffer */
        free(buf);
      }
    fmt_renc_free(&e);
    free(scratch);
  }
}

int main(void) {
  test_example();
  test_empty_rays();
  test_rules();
  test_varint();
  test_windows();
  return t_done();
}
