/*
** fmt_records.h: the trace record layer and the node set (internal).
**
** The record layer (trace_records.md) turns the reads of one chunk into a
** byte stream and back.  It knows nothing of files: the container code in
** trace_write.c and trace_read.c hands it buffers.  The node set is the
** exact distinct-node counter behind the footer's footprints; the writer
** fills one per unit and the verifier rebuilds them.
*/
#ifndef OCTRACE_FMT_RECORDS_H
#define OCTRACE_FMT_RECORDS_H
#include "fmt.h"

/* Record-layer symbols (trace_records.md, "Symbols"). */
#define FMT_SYM_STEP_END 0xA8u  /* STEP k,o is k*8+o, below this value */
#define FMT_SYM_ROOT 0xF0u
#define FMT_SYM_JUMP 0xF1u
#define FMT_SYM_RAY 0xF2u
/* Worst-case stream bytes: one code is at most a JUMP with a 10-byte
** varint, one ray header at most RAY plus a 5-byte varint (n < 2^22). */
#define FMT_REC_MAX_PER_ACCESS 11u
#define FMT_REC_MAX_PER_RAY 6u

/* Encoder of one chunk's stream. */
typedef struct fmt_renc {
  uint8_t *buf;          /* the symbol section so far */
  size_t len;            /* bytes used */
  size_t cap;            /* bytes allocated */
  uint8_t *cnt;          /* prefix mode: the copy-count section so far */
  size_t cnt_len, cnt_cap;
  size_t tail;           /* rays that read nothing, appended after what
                            buf and cnt hold and not written there yet:
                            each is a RAY in the symbol section and (prefix
                            mode) a copy count of 0, written when a ray
                            with reads follows, or straight into the
                            assembled stream (fmt_renc_stream).  A unit
                            that gets no reads, as units 8 and up under
                            octant assignment, then holds no bytes */
  uint64_t prev;         /* last code produced in this chunk, 0 = none */
  int prefix;            /* record-layer P */
} fmt_renc;

/* Start a new chunk (keeps the buffers). */
void fmt_renc_reset(fmt_renc *e);
/* The chunk's whole stream so far, valid until the next call on e or on
** *scratch.  In prefix mode it is assembled in the caller's buffer
** *scratch of *scratch_cap bytes, grown as needed (the caller frees it):
** the encoder keeps no copy of its stream, which is one chunk's worth of
** memory less per unit of a writer that shares its scratch among units.
** In plain mode it is e's own symbol section, and *scratch is untouched,
** unless rays that read nothing end the chunk (e->tail). */
fmt_status fmt_renc_stream(fmt_renc *e, uint8_t **scratch, size_t *scratch_cap, const uint8_t **s,
                           size_t *len);
/* Release e's buffers and leave it empty, as a zeroed encoder; e may be
** NULL. */
void fmt_renc_free(fmt_renc *e);
/* Append one ray whose first `copy` codes equal the first `copy` codes of
** the chunk's previous ray (copy must be 0 when prefix mode is off or this
** is the chunk's first ray).  Codes must be valid. */
fmt_status fmt_renc_ray(fmt_renc *e, const uint64_t *codes, size_t n, size_t copy);
/* Append `count` rays that read nothing: the bytes of `count` calls of
** fmt_renc_ray(e, NULL, 0, 0). */
fmt_status fmt_renc_empty(fmt_renc *e, size_t count);

/* Codes past A that fmt_rec_decode may scribble on: the codes buffer must
** have room for A + FMT_REC_SLACK. */
#define FMT_REC_SLACK 4u

/* Decode a whole stream.  codes has room for A + FMT_REC_SLACK codes,
** ray_start for R + 1 offsets.  On error returns FMT_E_SYMBOL or FMT_E_CORRUPT and points
** *what at a static phrase naming the broken rule. */
fmt_status fmt_rec_decode(const uint8_t *s, size_t len, unsigned D, int P,
                          uint32_t R, uint32_t A, uint64_t *codes,
                          uint32_t *ray_start, const char **what);

/* Resumable decoder of one stream, a window of whole rays at a time. */
typedef struct fmt_rdec {
  const uint8_t *p, *end;        /* symbols not yet decoded */
  const uint8_t *q, *qend;       /* prefix mode: copy counts not yet read */
  unsigned D;                    /* the trace's depth */
  int P;                         /* prefix mode */
  uint32_t R, rays;              /* rays of the chunk; begun so far */
  uint64_t A, done;              /* reads of the chunk; in past windows */
  uint64_t prev;                 /* last code, 0 when none */
  size_t last_off, last_len;     /* prefix mode: where the last window's
                                    last ray sits in the buffer, and its
                                    length (the source of the next copy) */
} fmt_rdec;

/* A window: rays [first_ray, first_ray + rays) of the chunk, ray i at
** codes[ray_start[i] .. ray_start[i + 1]), reads codes in all. */
typedef struct fmt_view {
  const uint64_t *codes;
  const uint32_t *ray_start;
  uint32_t rays;
  size_t reads;
  uint32_t first_ray;
} fmt_view;

/* Start decoding stream s of len bytes: trace depth D, prefix mode P, R
** rays and A reads promised by the chunk.  Errors as fmt_rec_decode. */
fmt_status fmt_rdec_init(fmt_rdec *s, const uint8_t *stream, size_t len, unsigned D, int P,
                         uint32_t R, uint32_t A, const char **what);
/* Decode the next window into codes (cap entries) and ray_start (rcap
** entries), passing the same buffers (or grown copies of them, contents
** kept) every time.  A window holds as many whole rays as fit, and at the
** end of the stream the rest, checked against the chunk's counts; after
** it, windows are empty (v->rays = v->reads = 0).  FMT_E_LIMIT: not one
** ray fits, nothing was consumed; call again with bigger buffers.  Other
** errors as fmt_rec_decode. */
fmt_status fmt_rdec_window(fmt_rdec *s, uint64_t *codes, size_t cap, uint32_t *ray_start,
                           size_t rcap, fmt_view *v, const char **what);

/* Exact set of node codes, with a count per depth.  A code c != 1 is kept
** as one bit, octant(c), of the 8-bit mask of its parent p = c >> 3, and
** masks are stored in blocks of 64 consecutive parents (p >> 6 names the
** block, p & 63 the mask in it: one 64-byte cache line).  Morton order
** keeps spatial neighbours in one block, so the reads of a coherent
** traversal mostly land in the block used last at the same depth, which a
** per-depth cache finds without hashing.  A hash table maps block names to blocks.
** The root, which has no parent, is a flag. */
typedef struct fmt_nodeset {
  uint64_t *bkey;        /* block name + 1 per table slot, 0 = empty */
  uint32_t *bidx;        /* the slot's block index in masks */
  size_t tmask;          /* table capacity - 1 (a power of 2) */
  uint8_t *masks;        /* nblocks blocks of 64 masks */
  size_t nblocks;        /* blocks in use */
  size_t cap_blocks;     /* blocks allocated */
  uint64_t last_name[FMT_MORTON_MAX_DEPTH]; /* per parent depth: block
                            name + 1 of the last block used, 0 none */
  size_t last_idx[FMT_MORTON_MAX_DEPTH];     /* its index */
  size_t count;          /* codes in the set */
  int has_root;          /* the root is in the set */
  uint64_t per_depth[FMT_MORTON_MAX_DEPTH]; /* codes in the set per depth */
} fmt_nodeset;

void fmt_nodeset_init(fmt_nodeset *s);
/* Release s's memory and leave it as fmt_nodeset_init does; s may be NULL. */
void fmt_nodeset_free(fmt_nodeset *s);
/* Insert; returns FMT_E_NOMEM when it cannot grow. */
fmt_status fmt_nodeset_add(fmt_nodeset *s, uint64_t code);
/* Insert every code of another set. */
fmt_status fmt_nodeset_merge(fmt_nodeset *dst, const fmt_nodeset *src);
#endif
