/*
** container.c: pieces of the trace container layer shared by the writer
** and the reader: frame sealing and checksums, the header rules, and the
** module's growable-array helper.
*/
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <xxhash.h>

#include "fmt_container.h"
#include "fmt_internal.h"
#include "fmt_le.h"

uint64_t fmt_frame_sum(const uint8_t *buf, uint32_t body_size) {
  return XXH64(buf, (size_t)body_size + 8, 0);
}

size_t fmt_frame_seal(uint8_t *buf, uint32_t type, uint32_t body_size) {
  fmt_put_u32(buf, type);
  fmt_put_u32(buf + 4, body_size);
  fmt_put_u64(buf + 8 + body_size, fmt_frame_sum(buf, body_size));
  return (size_t)body_size + FMT_FRAME_OVERHEAD;
}

int fmt_no_nul(const char *s, size_t n) { return memchr(s, 0, n) == NULL; }

int fmt_meta_key_ok(const char *key, size_t len) {
  if (len < 1 || len > 255) return 0;
  for (size_t i = 0; i < len; i++) {
    unsigned char c = (unsigned char)key[i];
    if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
          c == '_' || c == '.' || c == '-'))
      return 0;
  }
  return 1;
}

static int finite3(const double v[3]) {
  return isfinite(v[0]) && isfinite(v[1]) && isfinite(v[2]);
}

/* The HEAD rules of trace_container.md, in table order. */
fmt_status fmt_header_check(const fmt_trace_header *h, const char **what) {
#define BAD(st, msg) do { *what = msg; return st; } while (0)
  if (h->depth < 1 || h->depth > FMT_MORTON_MAX_DEPTH) BAD(FMT_E_CORRUPT, "depth not in 1..21");
  if (h->assign > FMT_ASSIGN_OCTANT) BAD(FMT_E_CORRUPT, "unknown assign");
  if (h->traversal > FMT_TRAV_SHORTSTACK) BAD(FMT_E_CORRUPT, "unknown traversal");
  if (h->precision > FMT_PREC_EXACT) BAD(FMT_E_CORRUPT, "unknown precision");
  if (h->projection > FMT_PROJ_ORTHO) BAD(FMT_E_CORRUPT, "unknown projection");
  if (h->traversal == FMT_TRAV_SHORTSTACK ? h->traversal_param == 0 : h->traversal_param != 0)
    BAD(FMT_E_CORRUPT, "traversal_param does not fit the traversal");
  if (h->width < 1 || h->height < 1) BAD(FMT_E_CORRUPT, "empty image");
  if (h->tile < 1) BAD(FMT_E_CORRUPT, "tile size 0");
  if (h->units < 1 || h->units > FMT_MAX_UNITS) BAD(FMT_E_CORRUPT, "units not in 1..65535");
  if (!finite3(h->root_origin) || !isfinite(h->root_size) || !(h->root_size > 0))
    BAD(FMT_E_CORRUPT, "bad root cube");
  if (!finite3(h->eye) || !finite3(h->target) || !finite3(h->up) || !isfinite(h->fov))
    BAD(FMT_E_CORRUPT, "non-finite camera");
  if (h->projection == FMT_PROJ_PERSPECTIVE ? !(h->fov > 0 && h->fov < 180) : !(h->fov > 0))
    BAD(FMT_E_CORRUPT, "fov out of range");
  size_t sl = strnlen(h->scene, sizeof h->scene), cl = strnlen(h->creator, sizeof h->creator);
  if (sl > FMT_NAME_MAX || cl > FMT_NAME_MAX) BAD(FMT_E_CORRUPT, "name longer than 255 bytes");
  return FMT_OK;
#undef BAD
}

/* Size from which fmt_advise_huge advises huge pages.  Default 1 MB: below
** it the page faults are cheap.  (Measured: first touching a decoder's 32
** MB of codes in 4 KB pages cost about as much as decoding them, and
** zstd's level-9 tables a tenth of a render with -o.) */
#define FMT_HUGE_BYTES (1u << 20)

void fmt_advise_huge(void *p, size_t bytes) {
  if (!p || bytes < FMT_HUGE_BYTES) return;
  uintptr_t a = ((uintptr_t)p + 4095) & ~(uintptr_t)4095;
  uintptr_t e = ((uintptr_t)p + bytes) & ~(uintptr_t)4095;
  if (e > a) (void)madvise((void *)a, e - a, MADV_HUGEPAGE);
}

/* The x86-64 huge page, to which fmt_huge_alloc aligns and rounds.
** Default 2 MB. */
#define FMT_HUGE_ALIGN ((size_t)2 << 20)

void *fmt_huge_alloc(size_t bytes) {
  if (bytes < FMT_HUGE_BYTES) return malloc(bytes ? bytes : 1);
  if (bytes > SIZE_MAX - FMT_HUGE_ALIGN) return NULL;
  size_t r = (bytes + FMT_HUGE_ALIGN - 1) & ~(FMT_HUGE_ALIGN - 1);
  void *p = NULL;
  if (posix_memalign(&p, FMT_HUGE_ALIGN, r)) return NULL;
  fmt_advise_huge(p, r);
  return p;
}

fmt_status fmt_grow_to(void **p, size_t *cap, size_t need, size_t elem) {
  if (*cap >= need) return FMT_OK;
  size_t c = *cap ? *cap : 16;
  while (c < need) c *= 2;
  if (c > SIZE_MAX / elem) return FMT_E_NOMEM;
  void *q;
  if (c * elem >= FMT_HUGE_BYTES) {
    if (!(q = fmt_huge_alloc(c * elem))) return FMT_E_NOMEM;
    if (*p) memcpy(q, *p, *cap * elem);
    free(*p);
  } else if (!(q = realloc(*p, c * elem))) {
    return FMT_E_NOMEM;
  }
  *p = q;
  *cap = c;
  return FMT_OK;
}
