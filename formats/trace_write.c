/*
** trace_write.c: the streaming trace writer (trace_container.md, "Writing").
**
** A writer owns one atomic output file (fmt_afile) and one state per
** execution unit.  A unit's state holds the record-layer stream of its open
** chunk, the codes of its previous ray (for prefix mode), its running totals
** and its footprint set.  fmt_tw_ray() touches only the state of its unit,
** so units may be fed from different threads without locks; so does
** fmt_tw_empty(), which appends a run of rays that read nothing as those
** calls would, a chunk's worth at a time.  What units share, a unit
** closing a chunk touches under the writer's mutex: the pool of
** compressors (tw_comp), of which it takes one and gives it back, and the
** spool.
**
** Where finished chunks go:
**   - with one unit, straight to the output file;
**   - with several, to the spool, one anonymous temporary file (tmpfile())
**     for all units, each chunk appended whole under the mutex; at close,
**     fmt_tw_close() copies them into the output unit by unit, each unit's
**     in its order.  One file, not one per unit: a file per unit ran out of
**     descriptors at about 1000 units under the usual limit of 1024 open
**     files, where the header allows 65535.
** Either way the output bytes depend only on the sequence of calls per
** unit, never on thread timing.  Metadata frames go straight to the output
** when they are added.
**
** Memory is bounded by the chunk size (the stream buffer, about 0.5 bytes
** per read of the open chunk on coherent traces, 11 at worst, and 1 or 2
** per empty ray followed by one with reads: a run of empty rays that ends
** the chunk is a count until it closes), the longest ray, and the footprint set (fmt_nodeset: 64
** bytes per block of 64 parents), never by the trace length.  Those are
** per unit; what compresses a closed chunk (tw_comp: a zstd context and
** the frame's buffer) is per chunk being closed at once, from a pool.
*/
#include <assert.h>
#include <errno.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>
#define ZSTD_STATIC_LINKING_ONLY /* ZSTD_createCCtx_advanced, ZSTD_customMem */
#include <zstd.h>

#include "fmt_container.h"
#include "fmt_internal.h"
#include "fmt_le.h"
#include "fmt_records.h"

/* Where one stream of frames goes, and how far it has got. */
typedef struct tw_sink {
  FILE *f;                 /* the output, or the spool */
  uint64_t off;            /* bytes written to f so far */
} tw_sink;

/* One frame of the index as the writer remembers it. */
typedef struct tw_entry {
  uint32_t type;           /* frame type */
  fmt_chunk_info ci;       /* offset relative to the frame's sink until close */
} tw_entry;

typedef struct tw_unit {
  fmt_renc enc;            /* stream of the open chunk */
  uint64_t *last;          /* codes of the previous ray */
  size_t last_len;         /* its length */
  size_t last_cap;         /* allocated codes in last */
  uint64_t chunk_first_ray;/* unit-local index of the open chunk's first ray */
  uint32_t chunk_rays;     /* rays in the open chunk */
  uint32_t chunk_reads;    /* reads in the open chunk */
  uint32_t chunk_hits;     /* hits in the open chunk */
  fmt_unit_stats st;       /* totals so far (footprints filled at close) */
  fmt_nodeset set;         /* distinct nodes read by the unit */
  tw_entry *ent;           /* frames written by this unit */
  size_t nent, cap_ent;
  fmt_status err;          /* first failure of this unit, sticky */
  int err_errno;           /* errno for FMT_E_IO */
} tw_unit;

/* What closing a chunk needs besides the unit's state: a zstd context, a
** buffer to assemble the stream in (prefix mode) and one to assemble the
** frame in.  They are the size of a chunk (the
** context is about 12 MB at the default level 9), and a unit needs them
** only while it closes one, so the writer keeps the idle ones in a pool
** and a closing unit takes one (tw_comp_take) and gives it back: there are
** as many as chunks ever closed at once (one per thread feeding the
** writer), not one per unit.  With the encoder's tail of empty rays
** (records.c), tracegen on armadillo at depth 9, 3200x1800 with 16 units,
** went from 363 to 81 MB (block assignment) and from 638 to 157 MB
** (octant, where every unit's chunk holds every ray); 100 units under
** octant at 1600x900 from 2.6 GB and 5.4 s to 106 MB and 0.7 s
** (results/bench/README.md, eleventh session).  A context gives the same
** bytes whatever it compressed before, so the traces are unchanged. */
typedef struct tw_comp {
  ZSTD_CCtx *cctx;         /* compression context, made on first use */
  uint8_t *frame;          /* frame assembly buffer */
  size_t frame_cap;        /* its bytes */
  uint8_t *stream;         /* prefix mode: the chunk's stream assembled
                              (fmt_renc_stream) */
  size_t stream_cap;       /* its bytes */
} tw_comp;

struct fmt_trace_writer {
  fmt_afile *af;           /* the output file */
  tw_sink out;             /* its stream and offset */
  fmt_trace_header h;      /* as given */
  fmt_write_opts o;        /* as given, checked */
  tw_unit *u;              /* h.units states */
  tw_entry *meta;          /* meta frames, offsets absolute */
  size_t nmeta, cap_meta;
  int closed;              /* fmt_tw_close succeeded */
  int failed;              /* a close failed; nothing more may be written */
  pthread_mutex_t mu;      /* guards pool, npool and spool */
  int mu_ok;               /* mu is initialised */
  tw_comp *pool;           /* [h.units] room; the idle compressors */
  size_t npool;            /* idle compressors in pool */
  tw_sink spool;           /* several units: their finished chunks (f NULL
                              with one unit, whose go to out) */
};

void fmt_write_opts_default(fmt_write_opts *o) {
  o->codec = FMT_CODEC_ZSTD;
  o->zstd_level = 9;
  o->chunk_accesses = FMT_CHUNK_MAX_ACCESSES;
  o->ray_prefix = 1;
}

void fmt_trace_header_init(fmt_trace_header *h) {
  memset(h, 0, sizeof *h);
  h->version = FMT_TRACE_VERSION;
  h->depth = 1;
  h->root_size = 1.0;
  h->width = h->height = 1;
  h->tile = 1;
  h->units = 1;
  h->precision = FMT_PREC_DOUBLE;
  h->eye[2] = -1.0;
  h->up[1] = 1.0;
  h->fov = 45.0;
}

/* ------------------------------------------------------------- helpers */

/* zstd's own memory (the compressor's tables, several MB at level 9) comes
** from tw_zalloc, that is fmt_huge_alloc, so that its large blocks sit in
** whole huge pages: touching those tables the first time, in 4 KB pages,
** was measured at a tenth of a render with -o (each page fault is costly
** in a virtual machine).  Only advice, so the output bytes never depend on
** it. */

static void *tw_zalloc(void *opaque, size_t size) {
  (void)opaque;
  return fmt_huge_alloc(size);
}

static void tw_zfree(void *opaque, void *p) {
  (void)opaque;
  free(p);
}

static fmt_status sink_write(tw_sink *s, const void *buf, size_t n) {
  if (n && fwrite(buf, 1, n, s->f) != n) return FMT_E_IO;
  s->off += n;
  return FMT_OK;
}

/* An idle compressor of the pool, or an empty one (its context and buffer
** made when first used). */
static tw_comp tw_comp_take(fmt_trace_writer *w) {
  tw_comp c = {NULL, NULL, 0, NULL, 0};
  pthread_mutex_lock(&w->mu);
  if (w->npool) c = w->pool[--w->npool];
  pthread_mutex_unlock(&w->mu);
  return c;
}

/* Back to the pool, which has room for one per unit and so never fills:
** at most one compressor is out per unit. */
static void tw_comp_give(fmt_trace_writer *w, tw_comp c) {
  pthread_mutex_lock(&w->mu);
  assert(w->npool < w->h.units);
  w->pool[w->npool++] = c;
  pthread_mutex_unlock(&w->mu);
}

static void tw_comp_free(tw_comp *c) {
  ZSTD_freeCCtx(c->cctx);
  free(c->frame);
  free(c->stream);
}

static fmt_status unit_fail(tw_unit *u, fmt_status st) {
  if (!u->err) {
    u->err = st;
    u->err_errno = st == FMT_E_IO ? errno : 0;
  }
  return st;
}

/* Close the open chunk of u, which has rays, with the compressor c.
**   1. Compress (or copy) the stream behind a 40-byte frame prefix.
**   2. Fill the DATA fields, seal the frame, write it to the output (one
**      unit) or append it to the spool.
**   3. Remember its index entry and reset the chunk. */
static fmt_status unit_flush_with(fmt_trace_writer *w, tw_unit *u, uint32_t unit, tw_comp *c) {
  const size_t hdr = 8 + FMT_DATA_FIXED;
  const uint8_t *stream;
  size_t raw;
  fmt_status st = fmt_renc_stream(&u->enc, &c->stream, &c->stream_cap, &stream, &raw);
  if (st) return unit_fail(u, st);
  size_t bound = w->o.codec == FMT_CODEC_ZSTD ? ZSTD_compressBound(raw) : raw;
  st = fmt_grow((void **)&c->frame, &c->frame_cap, hdr + bound + 8, 1);
  if (st) return unit_fail(u, st);

  /* 1. */
  size_t pay;
  if (w->o.codec == FMT_CODEC_ZSTD) {
    const ZSTD_customMem mem = {tw_zalloc, tw_zfree, NULL};
    if (!c->cctx && !(c->cctx = ZSTD_createCCtx_advanced(mem))) return unit_fail(u, FMT_E_NOMEM);
    pay = ZSTD_compressCCtx(c->cctx, c->frame + hdr, bound, stream, raw, w->o.zstd_level);
    if (ZSTD_isError(pay)) return unit_fail(u, FMT_E_ZSTD);
  } else {
    memcpy(c->frame + hdr, stream, raw);
    pay = raw;
  }
  if (FMT_DATA_FIXED + pay > FMT_FRAME_MAX_BODY) return unit_fail(u, FMT_E_LIMIT);

  /* 2. */
  uint8_t *p = c->frame + 8;
  p = fmt_put_u32(p, unit);
  p = fmt_put_u32(p, u->chunk_rays);
  p = fmt_put_u64(p, u->chunk_first_ray);
  p = fmt_put_u32(p, u->chunk_reads);
  p = fmt_put_u32(p, u->chunk_hits);
  p = fmt_put_u8(p, (uint8_t)w->o.codec);
  p = fmt_put_u8(p, w->o.ray_prefix ? FMT_RF_PREFIX : 0);
  p = fmt_put_u16(p, 0);
  p = fmt_put_u32(p, (uint32_t)raw);
  assert(p == c->frame + hdr);
  uint32_t body = (uint32_t)(FMT_DATA_FIXED + pay);
  size_t total = fmt_frame_seal(c->frame, FMT_T_DATA, body);
  uint64_t off;
  if (w->spool.f) {
    pthread_mutex_lock(&w->mu);
    off = w->spool.off;
    st = sink_write(&w->spool, c->frame, total);
    pthread_mutex_unlock(&w->mu);
  } else {
    off = w->out.off;
    st = sink_write(&w->out, c->frame, total);
  }
  if (st) return unit_fail(u, st);

  /* 3. */
  if ((st = fmt_grow((void **)&u->ent, &u->cap_ent, u->nent + 1, sizeof *u->ent))) return unit_fail(u, st);
  tw_entry *e = &u->ent[u->nent++];
  e->type = FMT_T_DATA;
  e->ci.offset = off;
  e->ci.size = (uint32_t)total;
  e->ci.unit = unit;
  e->ci.first_ray = u->chunk_first_ray;
  e->ci.ray_count = u->chunk_rays;
  e->ci.access_count = u->chunk_reads;
  e->ci.hit_count = u->chunk_hits;
  u->chunk_first_ray += u->chunk_rays;
  u->chunk_rays = u->chunk_reads = u->chunk_hits = 0;
  fmt_renc_reset(&u->enc);
  return FMT_OK;
}

/* Close the open chunk of u, if it has rays, with a compressor of the
** pool. */
static fmt_status unit_flush(fmt_trace_writer *w, tw_unit *u, uint32_t unit) {
  if (u->chunk_rays == 0) return FMT_OK;
  tw_comp c = tw_comp_take(w);
  fmt_status st = unit_flush_with(w, u, unit, &c);
  tw_comp_give(w, c);
  return st;
}

/* Serialize the HEAD frame into buf (room for 16 + 158 + 2*255 bytes). */
static size_t head_frame(const fmt_trace_header *h, uint8_t *buf) {
  size_t sl = strlen(h->scene), cl = strlen(h->creator);
  uint8_t *p = buf + 8;
  p = fmt_put_u16(p, FMT_TRACE_VERSION);
  p = fmt_put_u16(p, 0);
  p = fmt_put_u8(p, (uint8_t)h->depth);
  p = fmt_put_u8(p, h->assign);
  p = fmt_put_u8(p, h->traversal);
  p = fmt_put_u8(p, h->precision);
  p = fmt_put_u8(p, h->projection);
  p = fmt_put_u8(p, 0);
  p = fmt_put_u16(p, h->traversal_param);
  p = fmt_put_u32(p, h->width);
  p = fmt_put_u32(p, h->height);
  p = fmt_put_u32(p, h->tile);
  p = fmt_put_u32(p, h->units);
  p = fmt_put_u64(p, h->voxel_hash);
  p = fmt_put_u64(p, h->voxel_count);
  for (int i = 0; i < 3; i++) p = fmt_put_f64(p, h->root_origin[i]);
  p = fmt_put_f64(p, h->root_size);
  for (int i = 0; i < 3; i++) p = fmt_put_f64(p, h->eye[i]);
  for (int i = 0; i < 3; i++) p = fmt_put_f64(p, h->target[i]);
  for (int i = 0; i < 3; i++) p = fmt_put_f64(p, h->up[i]);
  p = fmt_put_f64(p, h->fov);
  assert(p == buf + 8 + FMT_HEAD_FIXED);
  p = fmt_put_u8(p, (uint8_t)sl);
  p = fmt_put_bytes(p, h->scene, sl);
  p = fmt_put_u8(p, (uint8_t)cl);
  p = fmt_put_bytes(p, h->creator, cl);
  return fmt_frame_seal(buf, FMT_T_HEAD, (uint32_t)(p - buf - 8));
}

/* --------------------------------------------------------------- public */

/* Create a writer.
**   1. Check the options and the header (the reader's own rules).
**   2. Open the atomic output and write the magic and HEAD.
**   3. Make the unit states and, with several units, the spool. */
fmt_status fmt_tw_create(const char *path, const fmt_trace_header *h,
                         const fmt_write_opts *opts, fmt_trace_writer **out,
                         fmt_error *err) {
  *out = NULL;
  fmt_write_opts o;
  if (opts) o = *opts; else fmt_write_opts_default(&o);
  const char *what = NULL;

  /* 1. */
  if (o.codec != FMT_CODEC_RAW && o.codec != FMT_CODEC_ZSTD)
    return fmt_seterr(err, FMT_E_ARG, -1, -1, "unknown codec");
  if (o.codec == FMT_CODEC_ZSTD && (o.zstd_level < 1 || o.zstd_level > ZSTD_maxCLevel()))
    return fmt_seterr(err, FMT_E_ARG, -1, -1, "zstd level not in 1..22");
  if (o.chunk_accesses < 1 || o.chunk_accesses > FMT_CHUNK_MAX_ACCESSES)
    return fmt_seterr(err, FMT_E_ARG, -1, -1, "chunk_accesses not in 1..2^22");
  if (fmt_header_check(h, &what)) return fmt_seterr(err, FMT_E_ARG, -1, -1, what);
  if (!fmt_no_nul(h->scene, strlen(h->scene)) || !fmt_no_nul(h->creator, strlen(h->creator)))
    return fmt_seterr(err, FMT_E_ARG, -1, -1, "name");

  fmt_trace_writer *w = calloc(1, sizeof *w);
  if (!w) return fmt_seterr(err, FMT_E_NOMEM, -1, -1, NULL);
  o.ray_prefix = !!o.ray_prefix;
  w->h = *h;
  w->h.version = FMT_TRACE_VERSION;
  w->o = o;
  if (pthread_mutex_init(&w->mu, NULL)) {
    free(w);
    return fmt_seterr(err, FMT_E_NOMEM, -1, -1, NULL);
  }
  w->mu_ok = 1;

  /* 2. */
  fmt_status st = fmt_afile_open(path, &w->af, err);
  if (st) { fmt_tw_free(w); return st; }
  w->out.f = fmt_afile_stream(w->af);
  uint8_t head[16 + FMT_HEAD_FIXED + 2 + 2 * FMT_NAME_MAX];
  size_t hn = head_frame(&w->h, head);
  if (sink_write(&w->out, FMT_MAGIC, 8) || sink_write(&w->out, head, hn)) {
    fmt_seterr(err, FMT_E_IO, -1, -1, "writing the header");
    fmt_tw_free(w);
    return FMT_E_IO;
  }

  /* 3. */
  w->u = calloc(h->units, sizeof *w->u);
  w->pool = calloc(h->units, sizeof *w->pool);
  if (!w->u || !w->pool) { fmt_tw_free(w); return fmt_seterr(err, FMT_E_NOMEM, -1, -1, NULL); }
  for (uint32_t i = 0; i < h->units; i++) {
    tw_unit *u = &w->u[i];
    u->enc.prefix = w->o.ray_prefix;
    fmt_nodeset_init(&u->set);
  }
  if (h->units > 1 && !(w->spool.f = tmpfile())) {
    fmt_seterr(err, FMT_E_IO, -1, -1, "creating the spool file");
    fmt_tw_free(w);
    return FMT_E_IO;
  }
  *out = w;
  return FMT_OK;
}

/* Append one ray (see fmt.h).
**   0. A ray of no reads and no hit is fmt_tw_empty()'s: one path writes
**      those, however they come.
**   1. Check the codes and count them per depth.
**   2. Close the open chunk first if the ray would overflow its limits.
**   3. Find the common prefix with the unit's previous ray; encode.
**   4. Add the codes past the prefix to the footprint: the prefix codes
**      were read by the previous ray and are in the set already.
**   5. Keep the ray as `last`; close the chunk once it is big enough. */
fmt_status fmt_tw_ray(fmt_trace_writer *w, uint32_t unit, const uint64_t *codes,
                      size_t n, int hit) {
  if (!n && !hit) return fmt_tw_empty(w, unit, 1);                  /* 0 */
  if (!w || w->closed || w->failed) return FMT_E_STATE;
  if (unit >= w->h.units || (n && !codes)) return FMT_E_ARG;
  tw_unit *u = &w->u[unit];
  if (u->err) return u->err;
  if (n > FMT_CHUNK_MAX_ACCESSES) return unit_fail(u, FMT_E_LIMIT);

  /* 1. Counted straight into the unit's totals; a bad code undoes the
  ** counts made so far (zeroing a local histogram per ray cost more than
  ** the whole check on short rays). */
  const unsigned D = w->h.depth;
  uint64_t *lv = u->st.level_accesses;
  for (size_t i = 0; i < n; i++) {
    uint64_t c = codes[i];
    unsigned d = c ? fmt_morton_depth(c) : 0;
    if (!fmt_morton_valid(c) || d >= D) {
      while (i--) lv[fmt_morton_depth(codes[i])]--;
      return FMT_E_ARG;
    }
    lv[d]++;
  }

  /* 2. */
  fmt_status st;
  if (u->chunk_rays >= FMT_CHUNK_MAX_RAYS || u->chunk_reads + n > FMT_CHUNK_MAX_ACCESSES)
    if ((st = unit_flush(w, u, unit))) return st;

  /* 3. */
  size_t lcp = 0, m = n < u->last_len ? n : u->last_len;
  while (lcp < m && codes[lcp] == u->last[lcp]) lcp++;
  size_t copy = (w->o.ray_prefix && u->chunk_rays > 0) ? lcp : 0;
  if ((st = fmt_renc_ray(&u->enc, codes, n, copy))) return unit_fail(u, st);

  /* 4. */
  for (size_t i = lcp; i < n; i++)
    if ((st = fmt_nodeset_add(&u->set, codes[i]))) return unit_fail(u, st);

  /* 5. */
  if ((st = fmt_grow((void **)&u->last, &u->last_cap, n, sizeof *u->last))) return unit_fail(u, st);
  if (n > lcp) memcpy(u->last + lcp, codes + lcp, (n - lcp) * sizeof *codes);
  u->last_len = n;
  u->chunk_rays++;
  u->chunk_reads += (uint32_t)n;
  u->chunk_hits += hit ? 1 : 0;
  u->st.rays++;
  u->st.hits += hit ? 1 : 0;
  u->st.accesses += n;
  if (u->chunk_reads >= w->o.chunk_accesses) return unit_flush(w, u, unit);
  return FMT_OK;
}

/* Append count rays of no reads and no hit (fmt.h), a chunk's worth at a
** time; what fmt_tw_ray does for each, in bulk:
**   1. Close the open chunk once it holds FMT_CHUNK_MAX_RAYS rays (its
**      step 2).  Its other reasons to close a chunk never apply to a ray of
**      no reads: the chunk's reads stay below chunk_accesses, since the ray
**      that reached it closed the chunk (its step 5).
**   2. Encode as many rays as the chunk takes; count them. */
fmt_status fmt_tw_empty(fmt_trace_writer *w, uint32_t unit, uint64_t count) {
  if (!w || w->closed || w->failed) return FMT_E_STATE;
  if (unit >= w->h.units) return FMT_E_ARG;
  tw_unit *u = &w->u[unit];
  if (u->err) return u->err;
  while (count) {
    fmt_status st;
    assert(u->chunk_reads < w->o.chunk_accesses);
    /* 1. */
    if (u->chunk_rays >= FMT_CHUNK_MAX_RAYS && (st = unit_flush(w, u, unit))) return st;
    /* 2. */
    uint64_t k = FMT_CHUNK_MAX_RAYS - u->chunk_rays;
    if (k > count) k = count;
    if ((st = fmt_renc_empty(&u->enc, (size_t)k))) return unit_fail(u, st);
    u->last_len = 0;
    u->chunk_rays += (uint32_t)k;
    u->st.rays += k;
    count -= k;
  }
  return FMT_OK;
}

fmt_status fmt_tw_meta(fmt_trace_writer *w, const char *key, const char *value) {
  if (!w || w->closed || w->failed) return FMT_E_STATE;
  size_t kl = strlen(key), vl = strlen(value);
  if (!fmt_meta_key_ok(key, kl) || vl > FMT_META_MAX_VALUE) return FMT_E_ARG;
  size_t body = 5 + kl + vl;
  uint8_t *buf = malloc(body + FMT_FRAME_OVERHEAD);
  if (!buf) return FMT_E_NOMEM;
  uint8_t *p = buf + 8;
  p = fmt_put_u8(p, (uint8_t)kl);
  p = fmt_put_bytes(p, key, kl);
  p = fmt_put_u32(p, (uint32_t)vl);
  p = fmt_put_bytes(p, value, vl);
  size_t total = fmt_frame_seal(buf, FMT_T_META, (uint32_t)body);
  uint64_t off = w->out.off;
  fmt_status st = sink_write(&w->out, buf, total);
  free(buf);
  if (st) return st;
  if ((st = fmt_grow((void **)&w->meta, &w->cap_meta, w->nmeta + 1, sizeof *w->meta))) return st;
  tw_entry *e = &w->meta[w->nmeta++];
  memset(e, 0, sizeof *e);
  e->type = FMT_T_META;
  e->ci.offset = off;
  e->ci.size = (uint32_t)total;
  return FMT_OK;
}

static int entry_cmp(const void *a, const void *b) {
  const tw_entry *x = a, *y = b;
  return x->ci.offset < y->ci.offset ? -1 : x->ci.offset > y->ci.offset;
}

/* Copy the frame of e from the spool to the end of the output and make
** e's offset its place there.  Consecutive frames of one unit are usually
** consecutive in the spool too (with one thread feeding the writer, a
** unit's chunks close in runs), and are then read on without a seek. */
static fmt_status copy_from_spool(fmt_trace_writer *w, tw_entry *e, uint64_t *at) {
  uint8_t buf[1 << 16];
  if (*at != e->ci.offset && fseeko(w->spool.f, (off_t)e->ci.offset, SEEK_SET)) return FMT_E_IO;
  uint64_t left = e->ci.size;
  *at = e->ci.offset + left;
  e->ci.offset = w->out.off;
  while (left) {
    size_t k = left < sizeof buf ? (size_t)left : sizeof buf;
    if (fread(buf, 1, k, w->spool.f) != k) return FMT_E_IO;
    fmt_status st = sink_write(&w->out, buf, k);
    if (st) return st;
    left -= k;
  }
  return FMT_OK;
}

/* Finish the trace.
**   1. Close every unit's open chunk; stop at the first unit failure.
**   2. Copy the units' chunks from the spool into the output, unit by unit
**      and each unit's in order, setting their index offsets there.
**   3. Footprints: per unit from its set; the union by merging the sets.
**   4. Write FOOT (index in file order, unit stats, union footprints) and
**      the end marker, then commit the atomic file. */
fmt_status fmt_tw_close(fmt_trace_writer *w, fmt_error *err) {
  if (!w || w->closed || w->failed) return fmt_seterr(err, FMT_E_STATE, -1, -1, "writer closed");
  const uint32_t K = w->h.units, D = w->h.depth;
  fmt_status st = FMT_OK;
  tw_entry *all = NULL;
  uint8_t *foot = NULL;
  w->failed = 1; /* until proven otherwise */

  /* 1. */
  for (uint32_t i = 0; i < K; i++) {
    tw_unit *u = &w->u[i];
    if (!u->err) unit_flush(w, u, i);
    if (u->err) {
      errno = u->err_errno;
      char what[64];
      snprintf(what, sizeof what, "writing unit %u", (unsigned)i);
      return fmt_seterr(err, u->err, -1, -1, what);
    }
  }

  /* 2. */
  size_t ne = w->nmeta;
  for (uint32_t i = 0; i < K; i++) ne += w->u[i].nent;
  all = malloc((ne ? ne : 1) * sizeof *all);
  if (!all) return fmt_seterr(err, FMT_E_NOMEM, -1, -1, NULL);
  size_t k = 0;
  for (size_t i = 0; i < w->nmeta; i++) all[k++] = w->meta[i];
  uint64_t at = UINT64_MAX; /* where the spool's stream stands */
  if (w->spool.f && (fflush(w->spool.f) || fseeko(w->spool.f, 0, SEEK_SET))) {
    fmt_seterr(err, FMT_E_IO, -1, -1, "reading the spool");
    goto done;
  }
  for (uint32_t i = 0; i < K; i++) {
    tw_unit *u = &w->u[i];
    for (size_t j = 0; j < u->nent; j++) {
      all[k] = u->ent[j];
      if (w->spool.f && (st = copy_from_spool(w, &all[k], &at))) {
        fmt_seterr(err, st, -1, -1, "copying from the spool");
        goto done;
      }
      k++;
    }
  }
  qsort(all, ne, sizeof *all, entry_cmp);

  /* 3. */
#ifndef NDEBUG
  for (uint32_t i = 0; i < K; i++) { /* invariant: levels sum to the unit */
    uint64_t sum = 0;
    for (uint32_t d = 0; d < D; d++) sum += w->u[i].st.level_accesses[d];
    assert(sum == w->u[i].st.accesses);
  }
#endif
  uint64_t total_fp[FMT_MORTON_MAX_DEPTH] = {0};
  for (uint32_t i = 0; i < K; i++)
    memcpy(w->u[i].st.level_footprint, w->u[i].set.per_depth, sizeof total_fp);
  for (uint32_t i = 1; i < K; i++) {
    if ((st = fmt_nodeset_merge(&w->u[0].set, &w->u[i].set))) { fmt_seterr(err, st, -1, -1, NULL); goto done; }
    fmt_nodeset_free(&w->u[i].set);
  }
  memcpy(total_fp, w->u[0].set.per_depth, sizeof total_fp);

  /* 4. */
  uint64_t body = fmt_foot_body_size(ne, K, D);
  if (body > FMT_FRAME_MAX_BODY) { st = fmt_seterr(err, FMT_E_LIMIT, -1, -1, "footer too large"); goto done; }
  foot = malloc((size_t)body + FMT_FRAME_OVERHEAD + FMT_TRAILER);
  if (!foot) { st = fmt_seterr(err, FMT_E_NOMEM, -1, -1, NULL); goto done; }
  uint8_t *p = foot + 8;
  p = fmt_put_u32(p, (uint32_t)ne);
  p = fmt_put_u32(p, K);
  p = fmt_put_u8(p, (uint8_t)D);
  p = fmt_put_u8(p, 0);
  p = fmt_put_u16(p, 0);
  for (size_t i = 0; i < ne; i++) {
    const fmt_chunk_info *c = &all[i].ci;
    p = fmt_put_u32(p, all[i].type);
    p = fmt_put_u32(p, c->size);
    p = fmt_put_u64(p, c->offset);
    p = fmt_put_u32(p, c->unit);
    p = fmt_put_u32(p, c->ray_count);
    p = fmt_put_u64(p, c->first_ray);
    p = fmt_put_u32(p, c->access_count);
    p = fmt_put_u32(p, c->hit_count);
  }
  for (uint32_t i = 0; i < K; i++) {
    const fmt_unit_stats *s = &w->u[i].st;
    p = fmt_put_u64(p, s->rays);
    p = fmt_put_u64(p, s->hits);
    p = fmt_put_u64(p, s->accesses);
    for (uint32_t d = 0; d < D; d++) {
      p = fmt_put_u64(p, s->level_accesses[d]);
      p = fmt_put_u64(p, s->level_footprint[d]);
    }
  }
  for (uint32_t d = 0; d < D; d++) p = fmt_put_u64(p, total_fp[d]);
  assert((uint64_t)(p - foot - 8) == body);
  uint64_t foot_off = w->out.off;
  size_t total = fmt_frame_seal(foot, FMT_T_FOOT, (uint32_t)body);
  p = fmt_put_u64(foot + total, foot_off);
  fmt_put_bytes(p, FMT_END_MAGIC, 8);
  if ((st = sink_write(&w->out, foot, total + FMT_TRAILER))) {
    fmt_seterr(err, st, -1, -1, "writing the footer");
    goto done;
  }
  if ((st = fmt_afile_commit(w->af, err))) goto done;
  w->closed = 1;
  w->failed = 0;
done:
  free(all);
  free(foot);
  return st;
}

void fmt_tw_free(fmt_trace_writer *w) {
  if (!w) return;
  if (w->u) {
    for (uint32_t i = 0; i < w->h.units; i++) {
      tw_unit *u = &w->u[i];
      fmt_renc_free(&u->enc);
      free(u->last);
      fmt_nodeset_free(&u->set);
      free(u->ent);
    }
    free(w->u);
  }
  for (size_t i = 0; i < w->npool; i++) tw_comp_free(&w->pool[i]);
  free(w->pool);
  if (w->spool.f) fclose(w->spool.f);
  if (w->mu_ok) pthread_mutex_destroy(&w->mu);
  free(w->meta);
  fmt_afile_free(w->af); /* discards the file unless committed */
  free(w);
}
