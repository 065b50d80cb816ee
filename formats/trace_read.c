/*
** trace_read.c: the validating trace reader (trace_container.md).
**
** fmt_tr_open() reads the small parts of a trace (magic, HEAD, end marker,
** FOOT and the meta frames) and checks every rule of the container spec on
** them, so that an open reader describes a structurally sound file.  Chunk
** payloads are read only when decoded; fmt_tr_decode() checks one chunk
** completely (frame checksum first, then its fields against the index, then
** zstd, then the record layer), with pread() so that any number of threads
** may decode from one reader, each with its own fmt_decoder.
**
** Layout of this file:
**   1. reading helpers
**   2. fmt_tr_open and its parts: head, tail diagnosis, footer, metadata
**   3. accessors
**   4. chunk decoding, the parallel walk, and verification
*/
#include <assert.h>
#include <errno.h>
#include <fcntl.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zstd.h>

#include "fmt_container.h"
#include "fmt_internal.h"
#include "fmt_le.h"
#include "fmt_records.h"

struct fmt_trace_reader {
  int fd;                  /* the file */
  int own_fd;              /* 1 when fmt_tr_open opened fd */
  uint64_t size;           /* file bytes */
  fmt_trace_header h;      /* the parsed HEAD */
  uint64_t head_end;       /* offset of the first frame after HEAD */
  uint64_t foot_off;       /* offset of FOOT */
  fmt_chunk_info *chunk;   /* DATA entries of the index, file order */
  size_t nchunk;
  size_t *unit_first;      /* per unit: index of its first chunk */
  size_t *unit_count;      /* per unit: number of its chunks */
  fmt_unit_stats *us;      /* per unit, from the footer */
  fmt_unit_stats total;    /* sums, and the footer's union footprints */
  fmt_chunk_info *meta_at; /* index entries of the meta frames */
  size_t nmeta_at;
  char **meta_key;         /* meta pairs in file order, nmeta of them */
  char **meta_val;         /* once open_meta has read them */
  size_t nmeta;
};

/* ---------------------------------------------------------- 1. helpers */

/* Read n bytes at off; past the end of the file is FMT_E_TRUNCATED. */
static fmt_status rd(const fmt_trace_reader *r, uint64_t off, void *buf, size_t n,
                     fmt_error *err, int64_t chunk, const char *what) {
  if (off > r->size || n > r->size - off)
    return fmt_seterr(err, FMT_E_TRUNCATED, (int64_t)off, chunk, what);
  size_t got = 0;
  while (got < n) {
    ssize_t k = pread(r->fd, (char *)buf + got, n - got, (off_t)(off + got));
    if (k < 0 && errno == EINTR) continue;
    if (k < 0) return fmt_seterr(err, FMT_E_IO, (int64_t)off, chunk, what);
    if (k == 0) return fmt_seterr(err, FMT_E_TRUNCATED, (int64_t)(off + got), chunk, what);
    got += (size_t)k;
  }
  return FMT_OK;
}

/* Read a whole frame of known total size into a fresh buffer and check
** its type, body size and checksum. */
static fmt_status rd_frame(const fmt_trace_reader *r, uint64_t off, uint32_t size,
                           uint32_t type, uint8_t **out, fmt_error *err,
                           int64_t chunk, const char *what) {
  *out = NULL;
  if (size < FMT_FRAME_OVERHEAD) return fmt_seterr(err, FMT_E_CORRUPT, (int64_t)off, chunk, what);
  uint8_t *b = malloc(size);
  if (!b) return fmt_seterr(err, FMT_E_NOMEM, (int64_t)off, chunk, what);
  fmt_status st = rd(r, off, b, size, err, chunk, what);
  if (st) { free(b); return st; }
  if (fmt_get_u32(b) != type || fmt_get_u32(b + 4) != size - FMT_FRAME_OVERHEAD) {
    free(b);
    return fmt_seterr(err, FMT_E_CORRUPT, (int64_t)off, chunk, what);
  }
  if (fmt_frame_sum(b, size - FMT_FRAME_OVERHEAD) != fmt_get_u64(b + size - 8)) {
    free(b);
    return fmt_seterr(err, FMT_E_CHECKSUM, (int64_t)off, chunk, what);
  }
  *out = b;
  return FMT_OK;
}

/* ---------------------------------------------------------- 2. open */

/* Parse HEAD.
**   1. The magic (truncated when the file is a prefix of it).
**   2. The frame prefix; the version before anything else; the checksum.
**   3. The fields, the reserved ones, and the shared header rules. */
static fmt_status open_head(fmt_trace_reader *r, fmt_error *err) {
  uint8_t m[8];
  fmt_trace_header *h = &r->h;
  /* 1. */
  size_t have = r->size < 8 ? (size_t)r->size : 8;
  fmt_status st = rd(r, 0, m, have, err, -1, "magic");
  if (st) return st;
  if (memcmp(m, FMT_MAGIC, have)) return fmt_seterr(err, FMT_E_MAGIC, 0, -1, NULL);
  if (have < 8) return fmt_seterr(err, FMT_E_TRUNCATED, 0, -1, "magic");

  /* 2. */
  uint8_t b[16 + FMT_HEAD_FIXED + 2 + 2 * FMT_NAME_MAX];
  if ((st = rd(r, 8, b, 8, err, -1, "header"))) return st;
  if (fmt_get_u32(b) != FMT_T_HEAD) return fmt_seterr(err, FMT_E_CORRUPT, 8, -1, "first frame is not HEAD");
  uint32_t body = fmt_get_u32(b + 4);
  if (body >= 2) {
    uint8_t v[2];
    if ((st = rd(r, 16, v, 2, err, -1, "header"))) return st;
    h->version = fmt_get_u16(v);
    if (h->version != FMT_TRACE_VERSION) {
      char what[64];
      snprintf(what, sizeof what, "container version %u (this build reads 1)", (unsigned)h->version);
      return fmt_seterr(err, FMT_E_VERSION, 16, -1, what);
    }
  }
  if (body < FMT_HEAD_FIXED + 2 || body > FMT_HEAD_FIXED + 2 + 2 * FMT_NAME_MAX)
    return fmt_seterr(err, FMT_E_CORRUPT, 8, -1, "header size");
  if ((st = rd(r, 8, b, body + FMT_FRAME_OVERHEAD, err, -1, "header"))) return st;
  if (fmt_frame_sum(b, body) != fmt_get_u64(b + 8 + body))
    return fmt_seterr(err, FMT_E_CHECKSUM, 8, -1, "header");

  /* 3. */
  const uint8_t *p = b + 8;
  if (fmt_get_u16(p + 2)) return fmt_seterr(err, FMT_E_RESERVED, 18, -1, "header flags");
  h->depth = p[4];
  h->assign = p[5];
  h->traversal = p[6];
  h->precision = p[7];
  h->projection = p[8];
  if (p[9]) return fmt_seterr(err, FMT_E_RESERVED, 8 + 8 + 9, -1, "header reserved byte");
  h->traversal_param = fmt_get_u16(p + 10);
  h->width = fmt_get_u32(p + 12);
  h->height = fmt_get_u32(p + 16);
  h->tile = fmt_get_u32(p + 20);
  h->units = fmt_get_u32(p + 24);
  h->voxel_hash = fmt_get_u64(p + 28);
  h->voxel_count = fmt_get_u64(p + 36);
  for (int i = 0; i < 3; i++) h->root_origin[i] = fmt_get_f64(p + 44 + 8 * i);
  h->root_size = fmt_get_f64(p + 68);
  for (int i = 0; i < 3; i++) {
    h->eye[i] = fmt_get_f64(p + 76 + 8 * i);
    h->target[i] = fmt_get_f64(p + 100 + 8 * i);
    h->up[i] = fmt_get_f64(p + 124 + 8 * i);
  }
  h->fov = fmt_get_f64(p + 148);
  unsigned sl = p[FMT_HEAD_FIXED];
  if (FMT_HEAD_FIXED + 1 + sl + 1 > body) return fmt_seterr(err, FMT_E_CORRUPT, 8, -1, "header scene name");
  unsigned cl = p[FMT_HEAD_FIXED + 1 + sl];
  if (FMT_HEAD_FIXED + 2 + sl + cl != body) return fmt_seterr(err, FMT_E_CORRUPT, 8, -1, "header size");
  memcpy(h->scene, p + FMT_HEAD_FIXED + 1, sl);
  h->scene[sl] = 0;
  memcpy(h->creator, p + FMT_HEAD_FIXED + 2 + sl, cl);
  h->creator[cl] = 0;
  if (!fmt_no_nul((const char *)p + FMT_HEAD_FIXED + 1, sl) ||
      !fmt_no_nul((const char *)p + FMT_HEAD_FIXED + 2 + sl, cl))
    return fmt_seterr(err, FMT_E_CORRUPT, 8, -1, "NUL byte in a header name");
  const char *what = NULL;
  if ((st = fmt_header_check(h, &what))) return fmt_seterr(err, st, 8, -1, what);
  r->head_end = 8 + FMT_FRAME_OVERHEAD + body;
  return FMT_OK;
}

/* The end marker is missing or damaged: walk the frames from HEAD to tell
** a cleanly missing footer from a truncated chunk. */
static fmt_status diagnose_tail(fmt_trace_reader *r, fmt_error *err) {
  uint64_t off = r->head_end;
  for (int64_t i = 0;; i++) {
    if (off == r->size) return fmt_seterr(err, FMT_E_NO_FOOTER, (int64_t)off, -1, "no FOOT frame or end marker");
    uint8_t b[8];
    if (r->size - off < 8) return fmt_seterr(err, FMT_E_TRUNCATED, (int64_t)off, -1, "frame header cut short");
    fmt_status st = rd(r, off, b, 8, err, -1, "frame");
    if (st) return st;
    uint32_t type = fmt_get_u32(b);
    if (fmt_type_critical(type) < 0)
      return fmt_seterr(err, FMT_E_CORRUPT, (int64_t)off, -1, "garbage where a frame should start");
    uint64_t end = off + FMT_FRAME_OVERHEAD + fmt_get_u32(b + 4);
    if (end > r->size) return fmt_seterr(err, FMT_E_TRUNCATED, (int64_t)off, -1, "a frame runs past the end of the file");
    if (type == FMT_T_FOOT) return fmt_seterr(err, FMT_E_TRUNCATED, (int64_t)end, -1, "end marker missing after FOOT");
    off = end;
  }
}

/* Parse and check the footer.
**   1. The end marker and the FOOT frame.
**   2. The index: tiling, types, DATA fields and order.
**   3. The unit stats and their rules; the totals. */
static fmt_status open_foot(fmt_trace_reader *r, fmt_error *err) {
  const uint32_t K = r->h.units, D = r->h.depth;
  fmt_status st;
  /* 1. */
  if (r->size < r->head_end + FMT_TRAILER) return diagnose_tail(r, err);
  uint8_t t[FMT_TRAILER];
  if ((st = rd(r, r->size - FMT_TRAILER, t, FMT_TRAILER, err, -1, "end marker"))) return st;
  if (memcmp(t + 8, FMT_END_MAGIC, 8)) return diagnose_tail(r, err);
  r->foot_off = fmt_get_u64(t);
  uint64_t foot_end = r->size - FMT_TRAILER;
  if (r->foot_off < r->head_end || r->foot_off > foot_end ||
      foot_end - r->foot_off < FMT_FRAME_OVERHEAD + FMT_FOOT_FIXED ||
      foot_end - r->foot_off > 0xffffffffu)
    return fmt_seterr(err, FMT_E_CORRUPT, (int64_t)(r->size - FMT_TRAILER), -1, "footer offset");
  uint8_t *b;
  if ((st = rd_frame(r, r->foot_off, (uint32_t)(foot_end - r->foot_off), FMT_T_FOOT, &b, err, -1, "footer")))
    return st;
  const uint8_t *p = b + 8;
  uint32_t ne = fmt_get_u32(p);
  int64_t fo = (int64_t)r->foot_off;
  if (fmt_get_u32(p + 4) != K || p[8] != D) { st = fmt_seterr(err, FMT_E_CORRUPT, fo, -1, "footer disagrees with the header"); goto out; }
  if (p[9] || p[10] || p[11]) { st = fmt_seterr(err, FMT_E_RESERVED, fo, -1, "footer reserved bytes"); goto out; }
  if (fmt_foot_body_size(ne, K, D) != fmt_get_u32(b + 4)) { st = fmt_seterr(err, FMT_E_CORRUPT, fo, -1, "footer size"); goto out; }

  /* 2. */
  r->chunk = malloc((ne ? ne : 1) * sizeof *r->chunk);
  r->unit_first = calloc(K, sizeof *r->unit_first);
  r->unit_count = calloc(K, sizeof *r->unit_count);
  r->us = calloc(K, sizeof *r->us);
  if (!r->chunk || !r->unit_first || !r->unit_count || !r->us) { st = fmt_seterr(err, FMT_E_NOMEM, -1, -1, NULL); goto out; }
  uint64_t expect = r->head_end;
  uint64_t next_ray = 0;
  int64_t last_unit = -1;
  const uint8_t *e = p + FMT_FOOT_FIXED;
  for (uint32_t i = 0; i < ne; i++, e += FMT_INDEX_ENTRY) {
    uint32_t type = fmt_get_u32(e);
    fmt_chunk_info c;
    c.size = fmt_get_u32(e + 4);
    c.offset = fmt_get_u64(e + 8);
    c.unit = fmt_get_u32(e + 16);
    c.ray_count = fmt_get_u32(e + 20);
    c.first_ray = fmt_get_u64(e + 24);
    c.access_count = fmt_get_u32(e + 32);
    c.hit_count = fmt_get_u32(e + 36);
    if (c.offset != expect || c.size < FMT_FRAME_OVERHEAD || c.size > r->foot_off - expect) {
      st = fmt_seterr(err, FMT_E_CORRUPT, fo, i, "index does not tile the file");
      goto out;
    }
    expect += c.size;
    int crit = fmt_type_critical(type);
    if (crit < 0 || type == FMT_T_HEAD || type == FMT_T_FOOT) {
      st = fmt_seterr(err, FMT_E_CORRUPT, (int64_t)c.offset, i, "bad frame type in the index");
      goto out;
    }
    if (type == FMT_T_DATA) {
      if (c.unit >= K || c.ray_count < 1 || c.ray_count > FMT_CHUNK_MAX_RAYS ||
          c.access_count > FMT_CHUNK_MAX_ACCESSES || c.hit_count > c.ray_count) {
        st = fmt_seterr(err, FMT_E_CORRUPT, (int64_t)c.offset, i, "index entry fields");
        goto out;
      }
      if ((int64_t)c.unit < last_unit || ((int64_t)c.unit == last_unit ? c.first_ray != next_ray : c.first_ray != 0)) {
        st = fmt_seterr(err, FMT_E_CORRUPT, (int64_t)c.offset, i, "chunks out of unit and ray order");
        goto out;
      }
      if ((int64_t)c.unit != last_unit) r->unit_first[c.unit] = r->nchunk;
      r->unit_count[c.unit]++;
      last_unit = c.unit;
      next_ray = c.first_ray + c.ray_count;
      fmt_unit_stats *s = &r->us[c.unit];
      s->rays += c.ray_count;
      s->hits += c.hit_count;
      s->accesses += c.access_count;
      r->chunk[r->nchunk++] = c;
    } else if (type == FMT_T_META) {
      if (c.unit || c.ray_count || c.first_ray || c.access_count || c.hit_count) {
        st = fmt_seterr(err, FMT_E_RESERVED, fo, i, "index entry of a meta frame");
        goto out;
      }
      fmt_chunk_info *m = realloc(r->meta_at, (r->nmeta_at + 1) * sizeof *m);
      if (!m) { st = fmt_seterr(err, FMT_E_NOMEM, -1, -1, NULL); goto out; }
      r->meta_at = m;
      r->meta_at[r->nmeta_at++] = c;
    } else if (crit) {
      st = fmt_seterr(err, FMT_E_CHUNK_TYPE, (int64_t)c.offset, i, "unknown critical frame");
      goto out;
    }
  }
  if (expect != r->foot_off) { st = fmt_seterr(err, FMT_E_CORRUPT, fo, -1, "index does not tile the file"); goto out; }

  /* 3. */
  fmt_unit_stats *T = &r->total;
  for (uint32_t u = 0; u < K; u++, e += 24 + 16 * D) {
    fmt_unit_stats *s = &r->us[u];
    if (fmt_get_u64(e) != s->rays || fmt_get_u64(e + 8) != s->hits || fmt_get_u64(e + 16) != s->accesses) {
      st = fmt_seterr(err, FMT_E_CORRUPT, fo, -1, "unit totals disagree with the index");
      goto out;
    }
    uint64_t sum = 0;
    for (uint32_t d = 0; d < D; d++) {
      uint64_t a = fmt_get_u64(e + 24 + 16 * d), f = fmt_get_u64(e + 32 + 16 * d);
      if (f > a || (a && !f) || (d < 21 && f > (1ull << (3 * d))) || sum + a < sum) {
        st = fmt_seterr(err, FMT_E_CORRUPT, fo, -1, "impossible footprint");
        goto out;
      }
      s->level_accesses[d] = a;
      s->level_footprint[d] = f;
      sum += a;
      T->level_accesses[d] += a;
    }
    if (sum != s->accesses) { st = fmt_seterr(err, FMT_E_CORRUPT, fo, -1, "level reads do not sum to the unit's"); goto out; }
    T->rays += s->rays;
    T->hits += s->hits;
    T->accesses += s->accesses;
  }
  for (uint32_t d = 0; d < D; d++, e += 8) {
    uint64_t f = fmt_get_u64(e), mx = 0, sm = 0;
    for (uint32_t u = 0; u < K; u++) {
      uint64_t x = r->us[u].level_footprint[d];
      mx = x > mx ? x : mx;
      sm += x;
    }
    if (f < mx || f > sm) { st = fmt_seterr(err, FMT_E_CORRUPT, fo, -1, "impossible total footprint"); goto out; }
    T->level_footprint[d] = f;
  }
  st = FMT_OK;
out:
  free(b);
  return st;
}

/* Read the meta frames whose places open_foot noted. */
static fmt_status open_meta(fmt_trace_reader *r, fmt_error *err) {
  size_t n = r->nmeta_at;
  if (!n) return FMT_OK;
  r->meta_key = calloc(n, sizeof *r->meta_key);
  r->meta_val = calloc(n, sizeof *r->meta_val);
  if (!r->meta_key || !r->meta_val) return fmt_seterr(err, FMT_E_NOMEM, -1, -1, NULL);
  for (size_t i = 0; i < n; i++) {
    uint64_t off = r->meta_at[i].offset;
    uint32_t size = r->meta_at[i].size;
    uint8_t *b;
    fmt_status st = rd_frame(r, off, size, FMT_T_META, &b, err, -1, "meta frame");
    if (st) return st;
    uint32_t body = size - FMT_FRAME_OVERHEAD;
    const uint8_t *p = b + 8;
    unsigned kl = body >= 1 ? p[0] : 0;
    uint32_t vl = body >= 5 + kl ? fmt_get_u32(p + 1 + kl) : 0;
    if (body < 5 + kl || vl > FMT_META_MAX_VALUE || body != 5 + kl + vl ||
        !fmt_meta_key_ok((const char *)p + 1, kl) || !fmt_no_nul((const char *)p + 5 + kl, vl)) {
      free(b);
      return fmt_seterr(err, FMT_E_CORRUPT, (int64_t)off, -1, "meta frame fields");
    }
    r->meta_key[i] = strndup((const char *)p + 1, kl);
    r->meta_val[i] = strndup((const char *)p + 5 + kl, vl);
    free(b);
    r->nmeta = i + 1;
    if (!r->meta_key[i] || !r->meta_val[i]) return fmt_seterr(err, FMT_E_NOMEM, -1, -1, NULL);
  }
  return FMT_OK;
}

fmt_status fmt_tr_open_fd(int fd, fmt_trace_reader **out, fmt_error *err) {
  *out = NULL;
  struct stat sb;
  if (fstat(fd, &sb)) return fmt_seterr(err, FMT_E_IO, -1, -1, "stat");
  if (!S_ISREG(sb.st_mode)) {
    errno = EINVAL;
    return fmt_seterr(err, FMT_E_IO, -1, -1, "not a regular file");
  }
  fmt_trace_reader *r = calloc(1, sizeof *r);
  if (!r) return fmt_seterr(err, FMT_E_NOMEM, -1, -1, NULL);
  r->fd = fd;
  r->size = (uint64_t)sb.st_size;
  fmt_status st;
  if ((st = open_head(r, err)) || (st = open_foot(r, err)) || (st = open_meta(r, err))) {
    fmt_tr_free(r);
    return st;
  }
  *out = r;
  return FMT_OK;
}

fmt_status fmt_tr_open(const char *path, fmt_trace_reader **out, fmt_error *err) {
  *out = NULL;
  int fd = open(path, O_RDONLY | O_CLOEXEC);
  if (fd < 0) return fmt_seterr(err, FMT_E_IO, -1, -1, "open");
  fmt_status st = fmt_tr_open_fd(fd, out, err);
  if (st) {
    close(fd);
    return st;
  }
  (*out)->own_fd = 1;
  return FMT_OK;
}

void fmt_tr_free(fmt_trace_reader *r) {
  if (!r) return;
  if (r->own_fd) close(r->fd);
  for (size_t i = 0; i < r->nmeta; i++) {
    free(r->meta_key[i]);
    free(r->meta_val[i]);
  }
  free(r->meta_key);
  free(r->meta_val);
  free(r->meta_at);
  free(r->chunk);
  free(r->unit_first);
  free(r->unit_count);
  free(r->us);
  free(r);
}

/* ---------------------------------------------------------- 3. accessors */

const fmt_trace_header *fmt_tr_header(const fmt_trace_reader *r) { return &r->h; }
uint64_t fmt_tr_file_size(const fmt_trace_reader *r) { return r->size; }
size_t fmt_tr_chunk_count(const fmt_trace_reader *r) { return r->nchunk; }
const fmt_chunk_info *fmt_tr_chunk(const fmt_trace_reader *r, size_t i) {
  return i < r->nchunk ? &r->chunk[i] : NULL;
}
void fmt_tr_unit_chunks(const fmt_trace_reader *r, uint32_t unit, size_t *first, size_t *count) {
  *first = unit < r->h.units ? r->unit_first[unit] : 0;
  *count = unit < r->h.units ? r->unit_count[unit] : 0;
}
const fmt_unit_stats *fmt_tr_unit_stats(const fmt_trace_reader *r, uint32_t unit) {
  return unit < r->h.units ? &r->us[unit] : NULL;
}
const fmt_unit_stats *fmt_tr_total_stats(const fmt_trace_reader *r) { return &r->total; }
size_t fmt_tr_meta_count(const fmt_trace_reader *r) { return r->nmeta; }
void fmt_tr_meta(const fmt_trace_reader *r, size_t i, const char **key, const char **value) {
  *key = i < r->nmeta ? r->meta_key[i] : NULL;
  *value = i < r->nmeta ? r->meta_val[i] : NULL;
}

/* ---------------------------------------------------------- 4. decoding */

struct fmt_decoder {
  uint8_t *frame;          /* the chunk's frame as read */
  size_t frame_cap;
  uint8_t *sym;            /* the decompressed record stream */
  size_t sym_cap;
  uint64_t *codes;         /* decoded codes (a whole chunk, or a window) */
  size_t codes_cap;
  uint32_t *ray_start;     /* decoded ray offsets */
  size_t rays_cap;
  ZSTD_DCtx *dctx;
  fmt_rdec win;            /* windows: the stream being decoded */
  int64_t win_chunk;       /* its chunk index, -1 when none */
  size_t win_reads;        /* window size asked for at the last begin */
};

fmt_decoder *fmt_decoder_create(void) {
  fmt_decoder *d = calloc(1, sizeof *d);
  if (d && !(d->dctx = ZSTD_createDCtx())) {
    free(d);
    return NULL;
  }
  if (d) d->win_chunk = -1;
  return d;
}

void fmt_decoder_free(fmt_decoder *d) {
  if (!d) return;
  free(d->frame);
  free(d->sym);
  free(d->codes);
  free(d->ray_start);
  ZSTD_freeDCtx(d->dctx);
  free(d);
}

/* Read and unpack chunk i to its record stream.
**   1. Read the frame; check type, size and checksum before anything else.
**   2. Check its fields against the index entry, and the reserved fields.
**   3. Unpack the payload to the record stream (zstd must give exactly
**      raw_size bytes from exactly one frame). */
static fmt_status load_chunk(fmt_trace_reader *r, size_t i, fmt_decoder *d, const uint8_t **sym,
                             uint32_t *raw_out, int *prefix, fmt_error *err) {
  if (i >= r->nchunk) return fmt_seterr(err, FMT_E_ARG, -1, (int64_t)i, "chunk index");
  const fmt_chunk_info *c = &r->chunk[i];
  const int64_t off = (int64_t)c->offset, ci = (int64_t)i;
  fmt_status st;
  /* 1. */
  if (fmt_grow((void **)&d->frame, &d->frame_cap, c->size, 1)) return fmt_seterr(err, FMT_E_NOMEM, off, ci, NULL);
  if ((st = rd(r, c->offset, d->frame, c->size, err, ci, "chunk"))) return st;
  const uint8_t *f = d->frame;
  uint32_t body = c->size - FMT_FRAME_OVERHEAD;
  if (fmt_get_u32(f) != FMT_T_DATA || fmt_get_u32(f + 4) != body || body < FMT_DATA_FIXED)
    return fmt_seterr(err, FMT_E_CORRUPT, off, ci, "chunk frame disagrees with the index");
  if (fmt_frame_sum(f, body) != fmt_get_u64(f + 8 + body))
    return fmt_seterr(err, FMT_E_CHECKSUM, off, ci, "chunk");

  /* 2. */
  const uint8_t *p = f + 8;
  if (fmt_get_u32(p) != c->unit || fmt_get_u32(p + 4) != c->ray_count ||
      fmt_get_u64(p + 8) != c->first_ray || fmt_get_u32(p + 16) != c->access_count ||
      fmt_get_u32(p + 20) != c->hit_count)
    return fmt_seterr(err, FMT_E_CORRUPT, off, ci, "chunk fields disagree with the index");
  unsigned codec = p[24], flags = p[25];
  if (flags & ~FMT_RF_PREFIX) return fmt_seterr(err, FMT_E_RESERVED, off, ci, "chunk record_flags");
  if (fmt_get_u16(p + 26)) return fmt_seterr(err, FMT_E_RESERVED, off, ci, "chunk reserved field");
  uint32_t raw = fmt_get_u32(p + 28);
  if ((uint64_t)raw > (uint64_t)FMT_REC_MAX_PER_ACCESS * c->access_count +
                          (uint64_t)FMT_REC_MAX_PER_RAY * c->ray_count)
    return fmt_seterr(err, FMT_E_CORRUPT, off, ci, "chunk raw_size");
  const uint8_t *pay = p + FMT_DATA_FIXED;
  size_t pay_len = body - FMT_DATA_FIXED;

  /* 3. */
  if (codec == FMT_CODEC_RAW) {
    if (pay_len != raw) return fmt_seterr(err, FMT_E_CORRUPT, off, ci, "raw payload size");
    *sym = pay;
  } else if (codec == FMT_CODEC_ZSTD) {
    if (ZSTD_getFrameContentSize(pay, pay_len) != raw ||
        ZSTD_findFrameCompressedSize(pay, pay_len) != pay_len)
      return fmt_seterr(err, FMT_E_ZSTD, off, ci, "zstd frame size");
    if (fmt_grow((void **)&d->sym, &d->sym_cap, raw ? raw : 1, 1)) return fmt_seterr(err, FMT_E_NOMEM, off, ci, NULL);
    size_t got = ZSTD_decompressDCtx(d->dctx, d->sym, raw, pay, pay_len);
    if (ZSTD_isError(got) || got != raw) return fmt_seterr(err, FMT_E_ZSTD, off, ci, "zstd payload");
    *sym = d->sym;
  } else {
    return fmt_seterr(err, FMT_E_CODEC, off, ci, "chunk codec");
  }
  *raw_out = raw;
  *prefix = (flags & FMT_RF_PREFIX) != 0;
  return FMT_OK;
}

/* Decode chunk i: load it, then run the record-layer decoder over the
** whole stream. */
fmt_status fmt_tr_decode(fmt_trace_reader *r, size_t i, fmt_decoder *d, fmt_chunk *out,
                         fmt_error *err) {
  const uint8_t *sym;
  uint32_t raw;
  int prefix;
  fmt_status st = load_chunk(r, i, d, &sym, &raw, &prefix, err);
  if (st) return st;
  d->win_chunk = -1;                 /* the buffers are this chunk's now */
  const fmt_chunk_info *c = &r->chunk[i];
  const int64_t off = (int64_t)c->offset, ci = (int64_t)i;
  if (fmt_grow((void **)&d->codes, &d->codes_cap, (size_t)c->access_count + FMT_REC_SLACK, sizeof *d->codes) ||
      fmt_grow((void **)&d->ray_start, &d->rays_cap, (size_t)c->ray_count + 1, sizeof *d->ray_start))
    return fmt_seterr(err, FMT_E_NOMEM, off, ci, NULL);
  const char *what = NULL;
  st = fmt_rec_decode(sym, raw, r->h.depth, prefix, c->ray_count,
                      c->access_count, d->codes, d->ray_start, &what);
  if (st) return fmt_seterr(err, st, off, ci, what);
  out->codes = d->codes;
  out->ray_start = d->ray_start;
  out->unit = c->unit;
  out->first_ray = c->first_ray;
  out->ray_count = c->ray_count;
  out->access_count = c->access_count;
  out->hit_count = c->hit_count;
  return FMT_OK;
}

fmt_status fmt_tr_window_begin(fmt_trace_reader *r, size_t i, fmt_decoder *d, size_t reads,
                               fmt_error *err) {
  const uint8_t *sym;
  uint32_t raw;
  int prefix;
  d->win_chunk = -1;
  fmt_status st = load_chunk(r, i, d, &sym, &raw, &prefix, err);
  if (st) return st;
  const fmt_chunk_info *c = &r->chunk[i];
  const char *what = NULL;
  if ((st = fmt_rdec_init(&d->win, sym, raw, r->h.depth, prefix, c->ray_count, c->access_count, &what)))
    return fmt_seterr(err, st, (int64_t)c->offset, (int64_t)i, what);
  d->win_chunk = (int64_t)i;
  d->win_reads = reads ? reads : FMT_WINDOW_READS;
  return FMT_OK;
}

/* The next window: whole rays into the decoder's window buffers, grown
** (doubling) only when a single ray does not fit. */
fmt_status fmt_tr_window_next(fmt_trace_reader *r, fmt_decoder *d, fmt_chunk *out, fmt_error *err) {
  if (d->win_chunk < 0) return fmt_seterr(err, FMT_E_STATE, -1, -1, "no chunk begun");
  const fmt_chunk_info *c = &r->chunk[d->win_chunk];
  const int64_t off = (int64_t)c->offset, ci = d->win_chunk;
  size_t want = d->win_reads;
  for (;;) {
    if (fmt_grow((void **)&d->codes, &d->codes_cap, want, sizeof *d->codes) ||
        fmt_grow((void **)&d->ray_start, &d->rays_cap, want / 4 + 2, sizeof *d->ray_start))
      return fmt_seterr(err, FMT_E_NOMEM, off, ci, NULL);
    fmt_view v;
    const char *what = NULL;
    fmt_status st = fmt_rdec_window(&d->win, d->codes, d->codes_cap, d->ray_start, d->rays_cap, &v, &what);
    if (st == FMT_E_LIMIT) {        /* one ray longer than the window */
      want = d->codes_cap * 2;
      continue;
    }
    if (st) {
      d->win_chunk = -1;
      return fmt_seterr(err, st, off, ci, what);
    }
    out->codes = v.codes;
    out->ray_start = v.ray_start;
    out->unit = c->unit;
    out->first_ray = c->first_ray + v.first_ray;
    out->ray_count = v.rays;
    out->access_count = (uint32_t)v.reads;
    out->hit_count = 0;
    return FMT_OK;
  }
}

/* Number of threads to use for `want` (0 = one per online core) over n
** independent items. */
static unsigned pick_threads(unsigned want, size_t n) {
  if (want == 0) {
    long c = sysconf(_SC_NPROCESSORS_ONLN);
    want = c > 0 ? (unsigned)c : 1;
  }
  if (want > n) want = n ? (unsigned)n : 1;
  return want;
}

/* A parallel walk: workers claim items from an atomic counter.  The error
** kept is the one of the lowest item, so the report does not depend on
** thread timing. */
typedef struct walk {
  fmt_trace_reader *r;
  size_t n;                /* items */
  atomic_size_t next;      /* next unclaimed item */
  atomic_int stop;         /* set on the first failure */
  pthread_mutex_t mu;      /* guards err and err_item */
  fmt_error err;           /* the kept error */
  size_t err_item;         /* its item, SIZE_MAX when none */
  fmt_status (*item)(struct walk *, size_t, fmt_decoder *, fmt_error *); /* the work */
  fmt_chunk_fn fn;         /* decode_all: the caller's function */
  void *user;
  void *ctx;               /* verify: per-unit results */
} walk;

static void walk_fail(walk *w, size_t i, const fmt_error *e) {
  pthread_mutex_lock(&w->mu);
  if (i < w->err_item) {
    w->err_item = i;
    w->err = *e;
  }
  pthread_mutex_unlock(&w->mu);
  atomic_store(&w->stop, 1);
}

static void *walk_worker(void *arg) {
  walk *w = arg;
  fmt_decoder *d = fmt_decoder_create();
  if (!d) {
    fmt_error e = {FMT_E_NOMEM, -1, -1, 0, ""};
    walk_fail(w, 0, &e);
    return NULL;
  }
  while (!atomic_load(&w->stop)) {
    size_t i = atomic_fetch_add(&w->next, 1);
    if (i >= w->n) break;
    fmt_error e = {FMT_OK, -1, -1, 0, ""};
    if (w->item(w, i, d, &e)) walk_fail(w, i, &e);
  }
  fmt_decoder_free(d);
  return NULL;
}

static fmt_status walk_run(walk *w, unsigned threads, fmt_error *err) {
  atomic_init(&w->next, 0);
  atomic_init(&w->stop, 0);
  pthread_mutex_init(&w->mu, NULL);
  w->err_item = SIZE_MAX;
  unsigned t = pick_threads(threads, w->n);
  pthread_t tid[256];
  if (t > 256) t = 256;
  unsigned started = 0;
  for (unsigned i = 1; i < t; i++, started++)
    if (pthread_create(&tid[started], NULL, walk_worker, w)) break;
  walk_worker(w);
  for (unsigned i = 0; i < started; i++) pthread_join(tid[i], NULL);
  pthread_mutex_destroy(&w->mu);
  if (w->err_item == SIZE_MAX) return FMT_OK;
  if (err) *err = w->err;
  return w->err.status;
}

static fmt_status all_item(walk *w, size_t i, fmt_decoder *d, fmt_error *e) {
  fmt_chunk c;
  fmt_status st = fmt_tr_decode(w->r, i, d, &c, e);
  if (st) return st;
  if (w->fn(w->user, i, &c)) return fmt_seterr(e, FMT_E_STATE, -1, (int64_t)i, "stopped");
  return FMT_OK;
}

fmt_status fmt_tr_decode_all(fmt_trace_reader *r, unsigned threads, fmt_chunk_fn fn,
                             void *user, fmt_error *err) {
  walk w;
  memset(&w, 0, sizeof w);
  w.r = r;
  w.n = r->nchunk;
  w.item = all_item;
  w.fn = fn;
  w.user = user;
  return walk_run(&w, threads, err);
}

/* verify: one item per unit; decode its chunks in order, count reads per
** depth, rebuild its footprint set, and compare with the footer. */
static fmt_status verify_item(walk *w, size_t u, fmt_decoder *d, fmt_error *e) {
  fmt_trace_reader *r = w->r;
  fmt_nodeset *set = &((fmt_nodeset *)w->ctx)[u];
  uint64_t lv[FMT_MORTON_MAX_DEPTH] = {0};
  size_t first = r->unit_first[u], n = r->unit_count[u];
  for (size_t i = first; i < first + n; i++) {
    fmt_chunk c;
    fmt_status st = fmt_tr_decode(r, i, d, &c, e);
    if (st) return st;
    for (uint32_t j = 0; j < c.access_count; j++) {
      lv[fmt_morton_depth(c.codes[j])]++;
      if ((st = fmt_nodeset_add(set, c.codes[j]))) return fmt_seterr(e, st, -1, (int64_t)i, NULL);
    }
  }
  for (uint32_t dd = 0; dd < r->h.depth; dd++) {
    char what[80];
    if (lv[dd] != r->us[u].level_accesses[dd] || set->per_depth[dd] != r->us[u].level_footprint[dd]) {
      snprintf(what, sizeof what, "unit %zu depth %u: reads or footprint disagree with the footer", u, (unsigned)dd);
      return fmt_seterr(e, FMT_E_CORRUPT, (int64_t)r->foot_off, -1, what);
    }
  }
  return FMT_OK;
}

fmt_status fmt_tr_verify(fmt_trace_reader *r, unsigned threads, fmt_error *err) {
  const uint32_t K = r->h.units;
  fmt_nodeset *sets = calloc(K, sizeof *sets);
  if (!sets) return fmt_seterr(err, FMT_E_NOMEM, -1, -1, NULL);
  walk w;
  memset(&w, 0, sizeof w);
  w.r = r;
  w.n = K;
  w.item = verify_item;
  w.ctx = sets;
  fmt_status st = walk_run(&w, threads, err);
  for (uint32_t u = 1; u < K && !st; u++) {
    if ((st = fmt_nodeset_merge(&sets[0], &sets[u]))) fmt_seterr(err, st, -1, -1, NULL);
    fmt_nodeset_free(&sets[u]);
  }
  for (uint32_t d = 0; d < r->h.depth && !st; d++)
    if (sets[0].per_depth[d] != r->total.level_footprint[d])
      st = fmt_seterr(err, FMT_E_CORRUPT, (int64_t)r->foot_off, -1, "total footprint disagrees with the footer");
  for (uint32_t u = 0; u < K; u++) fmt_nodeset_free(&sets[u]);
  free(sets);
  return st;
}
