/*
** fuzz_trace.c: libFuzzer targets for the trace decoders.
**
** Two entry points share this file, chosen at compile time:
**   FUZZ_TRACE    (default) the whole reader: the input is a trace file;
**                 it is opened from a memfd, verified, and every chunk is
**                 decoded whole and a window at a time, which must agree.  Checksums make deep mutations rare, so the
**                 corpus starts from the golden files.
**   FUZZ_RECORDS  the record layer alone, past the checksums: the input is
**                 D (1 byte), P (1 byte), R and A (2 bytes each, little
**                 endian), then the stream; decoded whole and in small
**                 windows, which must agree to the broken rule; a stream
**                 that decodes is encoded again (reencode()) and must
**                 decode to the same rays.
** Either must never crash, leak, hang or trip a sanitizer; rejecting the
** input is the normal outcome.  replay.c runs the same function over the
** committed corpus under plain ctest.
*/
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <unistd.h>

#include "fmt.h"
#include "fmt_records.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

#ifdef FUZZ_RECORDS
/* The rays a stream decoded to, encoded again as the writer would (copy
** counts from the longest common prefix with the previous ray, runs of
** rays that read nothing through fmt_renc_empty, every other one alone),
** must decode to themselves. */
static void reencode(const uint64_t *codes, const uint32_t *rs, uint32_t R, uint32_t A, unsigned D,
                     int P) {
  fmt_renc e;
  memset(&e, 0, sizeof e);
  e.prefix = P;
  uint8_t *scratch = NULL;
  size_t scap = 0;
  for (uint32_t r = 0; r < R; r++) {
    const uint64_t *c = codes + rs[r];
    size_t n = rs[r + 1] - rs[r], copy = 0;
    if (!n && r % 2) { /* half the empty rays as a run of one */
      if (fmt_renc_empty(&e, 1)) abort();
      continue;
    }
    if (P && r) {
      const uint64_t *q = codes + rs[r - 1];
      size_t m = rs[r] - rs[r - 1];
      while (copy < n && copy < m && c[copy] == q[copy]) copy++;
    }
    if (fmt_renc_ray(&e, c, n, copy)) abort();
  }
  const uint8_t *s2;
  size_t n2;
  if (fmt_renc_stream(&e, &scratch, &scap, &s2, &n2)) abort();
  uint64_t *c2 = malloc(((size_t)A + FMT_REC_SLACK) * sizeof *c2);
  uint32_t *r2 = malloc(((size_t)R + 1) * sizeof *r2);
  if (!c2 || !r2) abort();
  const char *what = NULL;
  if (fmt_rec_decode(s2, n2, D, P, R, A, c2, r2, &what) != FMT_OK) abort();
  if (A && memcmp(c2, codes, A * sizeof *c2)) abort();
  if (memcmp(r2, rs, ((size_t)R + 1) * sizeof *r2)) abort();
  free(c2);
  free(r2);
  free(scratch);
  fmt_renc_free(&e);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  if (size < 6) return 0;
  unsigned D = 1 + data[0] % FMT_MORTON_MAX_DEPTH;
  int P = data[1] & 1;
  uint32_t R = (uint32_t)data[2] | (uint32_t)data[3] << 8;
  uint32_t A = (uint32_t)data[4] | (uint32_t)data[5] << 8;
  uint64_t *codes = malloc(((size_t)A + FMT_REC_SLACK) * sizeof *codes);
  uint32_t *rs = malloc(((size_t)R + 1) * sizeof *rs);
  if (!codes || !rs) abort();
  const char *what = NULL;
  fmt_status whole = fmt_rec_decode(data + 6, size - 6, D, P, R, A, codes, rs, &what);
  if (whole == FMT_OK) {
    /* A stream that decodes must hold only codes the scene can have, and
    ** ray offsets that are ordered. */
    for (uint32_t i = 0; i < A; i++)
      if (!fmt_morton_valid(codes[i]) || fmt_morton_depth(codes[i]) >= D) abort();
    for (uint32_t i = 0; i < R; i++)
      if (rs[i] > rs[i + 1]) abort();
  }
  /* Windows (tiny, grown only when a ray does not fit, as the reader does)
  ** must give the same verdict, the same broken rule and the same rays. */
  size_t cap = 1 + data[0] % 7, rcap = 2 + data[1] % 3;
  uint64_t *wc = malloc(cap * sizeof *wc);
  uint32_t *wr = malloc(rcap * sizeof *wr);
  fmt_rdec st;
  const char *wwhat = NULL;
  fmt_status w = fmt_rdec_init(&st, data + 6, size - 6, D, P, R, A, &wwhat);
  uint64_t got = 0, rays = 0;
  while (w == FMT_OK && wc && wr) {
    fmt_view v;
    w = fmt_rdec_window(&st, wc, cap, wr, rcap, &v, &wwhat);
    if (w == FMT_E_LIMIT) {
      cap *= 2;
      uint64_t *g = realloc(wc, cap * sizeof *wc);
      if (!g) abort();
      wc = g;
      w = FMT_OK;
      continue;
    }
    if (w || !v.rays) break;
    if (v.first_ray != rays) abort();
    for (uint32_t i = 0; i < v.rays; i++) {
      uint32_t a = v.ray_start[i], b = v.ray_start[i + 1];
      if (a > b) abort();
      if (whole == FMT_OK && (rs[rays + i] != got + a || rs[rays + i + 1] != got + b)) abort();
    }
    for (size_t i = 0; i < v.reads; i++)
      if (whole == FMT_OK && codes[got + i] != v.codes[i]) abort();
    got += v.reads;
    rays += v.rays;
  }
  if (!wc || !wr) abort();
  if (w != whole || (w != FMT_OK && strcmp(what, wwhat))) abort();
  if (whole == FMT_OK && (got != A || rays != R)) abort();
  if (whole == FMT_OK) reencode(codes, rs, R, A, D, P);
  free(wc);
  free(wr);
  free(codes);
  free(rs);
  return 0;
}
#else
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  int fd = memfd_create("fuzz_trace", MFD_CLOEXEC);
  if (fd < 0) abort();
  if (size && write(fd, data, size) != (ssize_t)size) abort();
  fmt_trace_reader *r;
  fmt_error e;
  if (fmt_tr_open_fd(fd, &r, &e) == FMT_OK) {
    fmt_tr_verify(r, 1, &e);
    fmt_decoder *d = fmt_decoder_create();
    fmt_decoder *wd = fmt_decoder_create();
    for (size_t i = 0; d && wd && i < fmt_tr_chunk_count(r); i++) {
      fmt_chunk c, w;
      fmt_status whole = fmt_tr_decode(r, i, d, &c, &e);
      /* The same chunk a window at a time: the same verdict and reads. */
      fmt_status ws = fmt_tr_window_begin(r, i, wd, 1 + size % 5, &e);
      uint64_t got = 0;
      while (ws == FMT_OK && (ws = fmt_tr_window_next(r, wd, &w, &e)) == FMT_OK && w.ray_count) {
        for (uint32_t k = 0; k < w.access_count; k++)
          if (whole == FMT_OK && c.codes[got + k] != w.codes[k]) abort();
        got += w.access_count;
      }
      if ((ws == FMT_OK) != (whole == FMT_OK)) abort();
      if (whole == FMT_OK && got != c.access_count) abort();
    }
    fmt_decoder_free(wd);
    fmt_decoder_free(d);
    fmt_tr_free(r);
  }
  close(fd);
  return 0;
}
#endif
