/*
** fmt.h: the public interface of octrace's formats module (prefix fmt_).
**
** The formats module owns every byte that octrace puts on disk.  This header
** is its only public face; it has four parts, in this order:
**
**   1. Status codes and error locations.  Every function that can fail
**      returns an fmt_status; fmt_strerror() names it.  Functions that read
**      files also fill an optional fmt_error with the byte offset and chunk
**      where the problem was found, so that main() can print one line that
**      names the file, the problem and the place.  fmt_vline() formats a
**      message as one line whatever text it quotes; every module's diag
**      writer goes through it, and main()'s error lines through
**      fmt_cli_fail().
**   2. Morton codes.  A node of the octree is addressed by its Morton code:
**      the root is 1 and the child of p in octant o is (p << 3) | o, with
**      o = x | y << 1 | z << 2.  The depth of a code is given by its leading
**      one bit.  See formats/morton.md.
**   3. Files.  Atomic output: output is written to a temporary file in the
**      destination directory and renamed over the destination on commit, so
**      a crash (even kill -9) leaves either the old file or the whole new
**      one, never a partial one.  And the one whole-file reader that the
**      text formats (configs, sweep files, results) share.
**   4. The node-access trace (formats/trace_container.md for the container
**      layer, formats/trace_records.md for the record layer): the header
**      struct, the streaming writer and the validating reader.
**   5. Big arrays: fmt_huge_alloc() and the growable-array helper
**      fmt_grow(), which every module's large buffers come from (in a VM
**      a 4 KB page fault costs several microseconds, so first touches of
**      tens of megabytes in small pages are dear).
**
** Nothing in this module prints or exits, but fmt_cli_fail(): it is
** main()'s own error line, and only main() calls it.  Opaque handles come
** in create/free pairs and every free accepts NULL.
*/
#ifndef OCTRACE_FMT_H
#define OCTRACE_FMT_H

#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#ifdef __cplusplus
extern "C" {
#endif

/* ------------------------------------------------------------------------ */
/* 1. Status codes                                                          */
/* ------------------------------------------------------------------------ */

typedef enum fmt_status {
  FMT_OK = 0,
  FMT_E_IO,          /* a system call failed; errno was kept in fmt_error */
  FMT_E_NOMEM,       /* out of memory */
  FMT_E_ARG,         /* the caller passed an invalid argument */
  FMT_E_MAGIC,       /* wrong magic number: not an octrace trace */
  FMT_E_VERSION,     /* a format version this build does not know */
  FMT_E_TRUNCATED,   /* the file ends inside a structure */
  FMT_E_NO_FOOTER,   /* the chunks end cleanly but the footer is missing */
  FMT_E_CHECKSUM,    /* a stored checksum does not match the bytes */
  FMT_E_RESERVED,    /* a reserved bit or field is not zero */
  FMT_E_CORRUPT,     /* fields that contradict each other */
  FMT_E_CHUNK_TYPE,  /* an unknown chunk type that may not be skipped */
  FMT_E_CODEC,       /* an unknown payload codec id */
  FMT_E_ZSTD,        /* zstd could not compress or decompress */
  FMT_E_SYMBOL,      /* record layer: a reserved or impossible symbol */
  FMT_E_LIMIT,       /* a value beyond a limit of the format */
  FMT_E_STATE        /* a call out of order (for example after close) */
} fmt_status;

/* A static English phrase for a status, such as "checksum mismatch". */
const char *fmt_strerror(fmt_status s);

/* Where a problem was found.  Filled by the functions that take one; any
** field that does not apply is left at its "unknown" value. */
typedef struct fmt_error {
  fmt_status status;   /* same value as returned */
  int64_t offset;      /* byte offset in the file, or -1 */
  int64_t chunk;       /* chunk index (file order), or -1 */
  int sys_errno;       /* errno for FMT_E_IO, else 0 */
  char what[96];       /* which structure or check, e.g. "header checksum" */
} fmt_error;

/* Format err as one line: "<strerror>[: <what>][ (chunk C, offset O)]".
** Returns buf. */
char *fmt_error_format(const fmt_error *err, char *buf, size_t n);

/* vsnprintf(dst, cap, fmt, ap), then every control byte of the result
** (below 0x20, and 0x7f) replaced by '?': a message that quotes user text
** (a file name, an argument, a YAML key with an escaped newline) stays one
** line.  Every diag writer of the project formats through it (cs_fail,
** sw_fail, txt's), and so does fmt_cli_fail.  Returns dst. */
char *fmt_vline(char *dst, size_t cap, const char *fmt, va_list ap)
    __attribute__((format(printf, 3, 0)));

/* For main() only (the libraries never print): write "prog: <message>"
** and a newline to stderr as one line (fmt_vline, cut at 4 KiB) and
** return code, so that a tool can `return fmt_cli_fail(2, argv0, ...)`. */
int fmt_cli_fail(int code, const char *prog, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

/* ------------------------------------------------------------------------ */
/* 2. Morton codes                                                          */
/* ------------------------------------------------------------------------ */

/* Depth 21 is the deepest level whose codes fit in 64 bits (1 + 3*21 = 64). */
#define FMT_MORTON_MAX_DEPTH 21

/* Code of the node at integer coordinates (x, y, z) at the given depth.
** Requires depth <= 21 and x, y, z < 2^depth. */
uint64_t fmt_morton_encode(uint32_t x, uint32_t y, uint32_t z, unsigned depth);

/* Inverse of fmt_morton_encode.  Returns the depth; code must be valid. */
unsigned fmt_morton_decode(uint64_t code, uint32_t *x, uint32_t *y, uint32_t *z);

/* True when code is a Morton code of some depth 0..21 (nonzero, and its
** leading one bit sits at a multiple of 3). */
static inline int fmt_morton_valid(uint64_t code) {
  return code != 0 && (63 - __builtin_clzll(code)) % 3 == 0;
}

/* Depth of a valid code: 0 for the root. */
static inline unsigned fmt_morton_depth(uint64_t code) {
  return (unsigned)(63 - __builtin_clzll(code)) / 3;
}

static inline uint64_t fmt_morton_parent(uint64_t code) { return code >> 3; }
static inline uint64_t fmt_morton_child(uint64_t code, unsigned octant) {
  return code << 3 | (octant & 7u);
}
static inline unsigned fmt_morton_octant(uint64_t code) { return (unsigned)(code & 7u); }

/* The ancestor of code at depth d (d <= depth of code). */
uint64_t fmt_morton_ancestor(uint64_t code, unsigned d);

/* The deepest node that is an ancestor of (or equal to) both a and b. */
uint64_t fmt_morton_common_ancestor(uint64_t a, uint64_t b);

/* ------------------------------------------------------------------------ */
/* 3. Atomic output files                                                   */
/* ------------------------------------------------------------------------ */

typedef struct fmt_afile fmt_afile;

/* Open a temporary file in the directory of path.  Nothing appears at
** path until fmt_afile_commit() succeeds. */
fmt_status fmt_afile_open(const char *path, fmt_afile **out, fmt_error *err);
/* A stdio stream on the temporary file (owned by f). */
FILE *fmt_afile_stream(fmt_afile *f);
/* Flush, fsync, rename over path, fsync the directory. */
fmt_status fmt_afile_commit(fmt_afile *f, fmt_error *err);
/* Close; if not committed, the temporary file is removed. */
void fmt_afile_free(fmt_afile *f);

/* Read a whole file into a malloc'd buffer with a NUL after its *len
** bytes (for text readers: configs, sweep files, results).  Fails with
** FMT_E_IO (errno kept in err), FMT_E_NOMEM, or FMT_E_LIMIT when the file
** holds more than max_bytes. */
fmt_status fmt_read_file(const char *path, size_t max_bytes, char **buf, size_t *len,
                         fmt_error *err);

/* ------------------------------------------------------------------------ */
/* 4. Node-access traces                                                    */
/* ------------------------------------------------------------------------ */

#define FMT_TRACE_VERSION 1      /* container version written by this build */
#define FMT_NAME_MAX 255         /* longest scene name or creator string */
#define FMT_CHUNK_MAX_ACCESSES (1u << 22) /* hard limit per chunk */
#define FMT_CHUNK_MAX_RAYS (1u << 22)     /* hard limit per chunk */
#define FMT_MAX_UNITS 65535u             /* most units a trace may have (the header allows 1..65535) */

typedef enum fmt_assign {        /* how tiles (or reads) go to units */
  FMT_ASSIGN_BLOCK = 0,          /* one contiguous rectangle of tiles each */
  FMT_ASSIGN_INTERLEAVE = 1,     /* tile t to unit t mod K */
  FMT_ASSIGN_OCTANT = 2          /* read of node m to unit (m & 7) mod K */
} fmt_assign;

typedef enum fmt_traversal {
  FMT_TRAV_ORDERED = 0,          /* depth first, front to back, nearest leaf */
  FMT_TRAV_THESIS = 1,           /* the thesis's Algorithm 2 */
  FMT_TRAV_RESTART = 2,          /* stackless, restart from the root */
  FMT_TRAV_SHORTSTACK = 3        /* short stack of traversal_param entries */
} fmt_traversal;

typedef enum fmt_precision {
  FMT_PREC_FLOAT = 0, FMT_PREC_DOUBLE = 1, FMT_PREC_FIXED = 2, FMT_PREC_EXACT = 3
} fmt_precision;

typedef enum fmt_projection {
  FMT_PROJ_PERSPECTIVE = 0,      /* pinhole; fov is the vertical angle, degrees */
  FMT_PROJ_ORTHO = 1             /* fov is the vertical view height, world units */
} fmt_projection;

typedef enum fmt_codec {
  FMT_CODEC_RAW = 0,             /* the record-layer symbols, uncompressed */
  FMT_CODEC_ZSTD = 1             /* the symbols compressed as one zstd frame */
} fmt_codec;

/* Everything the container header says.  A plain struct: the caller fills
** it for the writer, and the reader hands back a filled one. */
typedef struct fmt_trace_header {
  uint16_t version;              /* container version (reader: as found) */
  char scene[FMT_NAME_MAX + 1];  /* scene name, NUL terminated */
  uint32_t depth;                /* octree depth D, 1..21: voxels sit at depth D,
                                    internal nodes (the only ones read) at 0..D-1 */
  uint64_t voxel_hash;           /* 64-bit hash of the voxel set (see voxelize) */
  uint64_t voxel_count;          /* number of occupied voxels at depth D */
  double root_origin[3];         /* world position of the root cube's min corner */
  double root_size;              /* world edge length of the root cube, > 0 */
  uint32_t width, height;        /* image resolution in pixels, >= 1 */
  uint32_t tile;                 /* tile edge in pixels, >= 1 */
  uint32_t units;                /* execution units K, 1..65535 */
  uint8_t assign;                /* fmt_assign */
  uint8_t traversal;             /* fmt_traversal */
  uint8_t precision;             /* fmt_precision */
  uint8_t projection;            /* fmt_projection */
  uint16_t traversal_param;      /* short-stack entries; 0 for other traversals */
  double eye[3], target[3], up[3]; /* camera pose, world space */
  double fov;                    /* see fmt_projection */
  char creator[FMT_NAME_MAX + 1]; /* creating tool and version, NUL terminated */
} fmt_trace_header;

/* Fill h with neutral defaults: depth 1, one unit, 1x1 image, and so on. */
void fmt_trace_header_init(fmt_trace_header *h);

/* One entry of the footer's chunk index. */
typedef struct fmt_chunk_info {
  uint64_t offset;               /* file offset of the chunk's frame */
  uint32_t size;                 /* frame bytes, type to checksum inclusive */
  uint32_t unit;                 /* execution unit */
  uint64_t first_ray;            /* unit-local index of the chunk's first ray */
  uint32_t ray_count;            /* rays in the chunk (empty rays count) */
  uint32_t access_count;         /* node reads in the chunk */
  uint32_t hit_count;            /* rays of the chunk that hit a voxel */
} fmt_chunk_info;

/* Per-unit totals from the footer.  level_* arrays have header.depth valid
** entries, one per depth 0..D-1. */
typedef struct fmt_unit_stats {
  uint64_t rays;                 /* rays traced by the unit */
  uint64_t hits;                 /* of which hit a voxel */
  uint64_t accesses;             /* node reads */
  uint64_t level_accesses[FMT_MORTON_MAX_DEPTH];  /* reads per depth */
  uint64_t level_footprint[FMT_MORTON_MAX_DEPTH]; /* distinct nodes per depth */
} fmt_unit_stats;

/* Writer tuning knobs; fmt_write_opts_default() gives the defaults. */
typedef struct fmt_write_opts {
  int codec;                     /* fmt_codec; default FMT_CODEC_ZSTD */
  int zstd_level;                /* zstd level 1..22; default 9.  Higher is
                                    smaller and slower to write; decode speed
                                    barely changes */
  uint32_t chunk_accesses;       /* a chunk is closed at the first ray boundary
                                    past this many reads, 1..2^22; default
                                    2^22.  Larger chunks compress better (the
                                    benchmark trace: 0.152 B/access at 2^20,
                                    0.148 at 2^22) and cost more memory: the
                                    writer buffers about 0.5 bytes per read of
                                    an open chunk, a decoder 8 bytes per read */
  int ray_prefix;                /* 1 (default): encode each ray as the prefix
                                    it shares with the unit's previous ray plus
                                    the rest; 0: plain walk */
} fmt_write_opts;

void fmt_write_opts_default(fmt_write_opts *o);

/* ---- writer ---- */

typedef struct fmt_trace_writer fmt_trace_writer;

/* Start a trace at path (written to a temporary file until close). */
fmt_status fmt_tw_create(const char *path, const fmt_trace_header *h,
                         const fmt_write_opts *opts, fmt_trace_writer **out,
                         fmt_error *err);

/* Append one ray of unit `unit`: the n node codes it read, in order, and
** whether it hit a voxel.  Rays of one unit are numbered in call order.
** Every code must be a valid Morton code of depth < header.depth.  Calls for
** different units may run concurrently on different threads; calls for one
** unit must not.  The file does not depend on the interleaving. */
fmt_status fmt_tw_ray(fmt_trace_writer *w, uint32_t unit, const uint64_t *codes,
                      size_t n, int hit);

/* Append `count` rays of unit `unit` that read no node and hit nothing:
** the same file as `count` calls of fmt_tw_ray(w, unit, NULL, 0, 0), at a
** fraction of their cost (a ray caster's image is mostly such rays where
** it does not see the scene).  Concurrency as for fmt_tw_ray. */
fmt_status fmt_tw_empty(fmt_trace_writer *w, uint32_t unit, uint64_t count);

/* Add a metadata key/value pair (a skippable chunk).  Not concurrent with
** any other writer call.  Keys are 1..255 bytes, values up to 64 KiB. */
fmt_status fmt_tw_meta(fmt_trace_writer *w, const char *key, const char *value);

/* Flush every unit, write the footer and end marker, and rename the file
** into place.  The writer must still be freed. */
fmt_status fmt_tw_close(fmt_trace_writer *w, fmt_error *err);

/* Free; if close did not succeed, the temporary file is discarded. */
void fmt_tw_free(fmt_trace_writer *w);

/* ---- reader ---- */

typedef struct fmt_trace_reader fmt_trace_reader;

/* Open and validate a trace: magic, version, header, footer, end marker,
** their checksums and the chunk index.  Chunk payloads are checked when
** they are decoded (see fmt_tr_verify). */
fmt_status fmt_tr_open(const char *path, fmt_trace_reader **out, fmt_error *err);
/* The same on an open descriptor (not closed by the reader). */
fmt_status fmt_tr_open_fd(int fd, fmt_trace_reader **out, fmt_error *err);
void fmt_tr_free(fmt_trace_reader *r);

const fmt_trace_header *fmt_tr_header(const fmt_trace_reader *r);
uint64_t fmt_tr_file_size(const fmt_trace_reader *r);
size_t fmt_tr_chunk_count(const fmt_trace_reader *r);
const fmt_chunk_info *fmt_tr_chunk(const fmt_trace_reader *r, size_t i);
/* Chunks of one unit are consecutive in file order: [*first, *first+*count). */
void fmt_tr_unit_chunks(const fmt_trace_reader *r, uint32_t unit, size_t *first,
                        size_t *count);
const fmt_unit_stats *fmt_tr_unit_stats(const fmt_trace_reader *r, uint32_t unit);
/* Totals over all units; level_footprint is the union over units. */
const fmt_unit_stats *fmt_tr_total_stats(const fmt_trace_reader *r);
size_t fmt_tr_meta_count(const fmt_trace_reader *r);
void fmt_tr_meta(const fmt_trace_reader *r, size_t i, const char **key,
                 const char **value);

/* A decoded chunk.  Arrays belong to the decoder that filled the view and
** stay valid until its next decode or its free. */
typedef struct fmt_chunk {
  const uint64_t *codes;         /* access_count node codes, in read order */
  const uint32_t *ray_start;     /* ray_count + 1 offsets into codes; ray i
                                    is codes[ray_start[i] .. ray_start[i+1]) */
  uint32_t unit;
  uint64_t first_ray;            /* unit-local index of ray 0 of the view */
  uint32_t ray_count;
  uint32_t access_count;
  uint32_t hit_count;
} fmt_chunk;

/* Per-thread decode state: scratch buffers and a zstd context. */
typedef struct fmt_decoder fmt_decoder;
fmt_decoder *fmt_decoder_create(void);
void fmt_decoder_free(fmt_decoder *d);

/* Read, check and decode chunk i.  Safe to call from several threads at
** once on one reader, each with its own decoder. */
fmt_status fmt_tr_decode(fmt_trace_reader *r, size_t i, fmt_decoder *d,
                         fmt_chunk *out, fmt_error *err);

/* Decode chunk i a window of whole rays at a time, so that memory stays at
** a window whatever the chunk's size: fmt_tr_window_begin reads, checks
** and unpacks the chunk (as fmt_tr_decode does), then each
** fmt_tr_window_next fills *out with the next rays, about `reads` reads of
** them (0: FMT_WINDOW_READS; a longer ray comes whole), until a window
** with ray_count 0 says the chunk is done.  Every check of fmt_tr_decode
** is made, the count checks at the chunk's end.  A window's hit_count is
** 0 (hits are counted per chunk); its first_ray is its first ray's.
** The window stays valid until the decoder's next call.
** FMT_WINDOW_READS, the default window, is 65536 reads (512 KB of codes:
** it stays in a core's L2 cache while its consumer reads it; smaller
** windows cost more calls, larger ones more cache misses). */
#define FMT_WINDOW_READS 65536u
fmt_status fmt_tr_window_begin(fmt_trace_reader *r, size_t i, fmt_decoder *d, size_t reads,
                               fmt_error *err);
fmt_status fmt_tr_window_next(fmt_trace_reader *r, fmt_decoder *d, fmt_chunk *out, fmt_error *err);

/* Called once per chunk by fmt_tr_decode_all, from worker threads, in no
** fixed order (file order when threads == 1).  A nonzero return stops the
** walk, and fmt_tr_decode_all returns FMT_E_STATE with what = "stopped". */
typedef int (*fmt_chunk_fn)(void *user, size_t chunk_index, const fmt_chunk *c);

/* Decode every chunk on `threads` threads (0 means one per core). */
fmt_status fmt_tr_decode_all(fmt_trace_reader *r, unsigned threads,
                             fmt_chunk_fn fn, void *user, fmt_error *err);

/* Decode every chunk and check it against the index and the footer totals
** (per-unit rays, hits and per-depth accesses). */
fmt_status fmt_tr_verify(fmt_trace_reader *r, unsigned threads, fmt_error *err);

/* ------------------------------------------------------------------------ */
/* 5. Big arrays                                                            */
/* ------------------------------------------------------------------------ */

/* malloc(bytes), but a block of 1 MB (FMT_HUGE_BYTES) or more starts on a
** huge page boundary, is rounded up to whole 2 MB huge pages and is
** advised for transparent huge pages: madvise can only give huge pages to
** the whole aligned 2 MB ranges of a block, and malloc's large blocks
** start just past one.  Not zeroed.  Free it with free().  NULL when out
** of memory. */
void *fmt_huge_alloc(size_t bytes);

/* Grow *p (an array of elem-byte items with *cap allocated) to hold at
** least need items: doubling, so appends are amortized O(1); a block of
** FMT_HUGE_BYTES or more comes from fmt_huge_alloc (the old items copied).
** Returns FMT_E_NOMEM, leaving *p as it was, when allocation fails. */
fmt_status fmt_grow_to(void **p, size_t *cap, size_t need, size_t elem);
/* The test is inline: the record encoder and the trace writer ask once or
** twice per ray, and the call alone took 2% of the samples of a traced
** tracegen run (perf, bunny depth 10 at 1920x1080). */
static inline fmt_status fmt_grow(void **p, size_t *cap, size_t need, size_t elem) {
  return *cap >= need ? FMT_OK : fmt_grow_to(p, cap, need, elem);
}

#ifdef __cplusplus
}
#endif
#endif /* OCTRACE_FMT_H */
