/*
** make_golden.c: writes the golden trace files under tests/golden/trace/.
**
**   make_golden DIR
**
** The files are committed; this program documents how each was made and
** remakes them when the format changes on purpose (then review the diff of
** the .dump files by hand).  It is not run by the tests.
**
** good/ holds traces that must decode.  For each NAME.trace there is a
** NAME.dump, the expected `traceinfo --dump` output, written here from the
** rays this program fed the writer (not from the reader), so the golden
** test compares the reader against the intended content.
**
** bad/ holds files that must be rejected.  Each is a good trace with one
** defect, made at the byte level; NAME.err holds the phrase the rejection
** must contain, written by hand below (not captured from traceinfo).  A
** defect that is not a checksum failure is made with the checksum of the
** damaged frame recomputed, so that the check under test is the one that
** fires.
*/
#include <errno.h>
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "fmt.h"
#include "fmt_container.h"
#include "fmt_le.h"

static const char *dir;

static void die(const char *what) {
  fprintf(stderr, "make_golden: %s: %s\n", what, strerror(errno));
  exit(1);
}

static void put_file(const char *sub, const char *name, const void *p, size_t n) {
  char path[1024];
  snprintf(path, sizeof path, "%s/%s/%s", dir, sub, name);
  FILE *f = fopen(path, "wb");
  if (!f || fwrite(p, 1, n, f) != n || fclose(f)) die(path);
}

static uint8_t *get_file(const char *path, size_t *n) {
  FILE *f = fopen(path, "rb");
  if (!f) die(path);
  fseek(f, 0, SEEK_END);
  *n = (size_t)ftell(f);
  fseek(f, 0, SEEK_SET);
  uint8_t *b = malloc(*n + 64);
  if (fread(b, 1, *n, f) != *n) die(path);
  fclose(f);
  return b;
}

/* A trace to write: rays per unit, as flat lists. */
typedef struct spec {
  const char *name;
  unsigned depth, units;
  fmt_write_opts o;
  size_t nrays;                 /* rays in total, dealt to units by `unit` */
  uint32_t unit[64];
  size_t len[64];
  uint64_t codes[64][48];
  int hit[64];
} spec;

static void add_ray(spec *s, uint32_t unit, int hit, const uint64_t *c, size_t n) {
  size_t i = s->nrays++;
  s->unit[i] = unit;
  s->hit[i] = hit;
  s->len[i] = n;
  if (n) memcpy(s->codes[i], c, n * sizeof *c); /* c may be NULL for an empty ray */
}

/* Write s as good/NAME.trace and its expected dump as good/NAME.dump. */
static void write_good(const spec *s) {
  fmt_trace_header h;
  fmt_trace_header_init(&h);
  h.depth = s->depth;
  h.units = s->units;
  h.width = 4;
  h.height = 2;
  h.tile = 2;
  h.voxel_hash = 0xfeedface12345678ull;
  h.voxel_count = 42;
  h.eye[0] = 0.5; h.eye[1] = 0.5; h.eye[2] = -2.0;
  h.target[0] = h.target[1] = h.target[2] = 0.5;
  snprintf(h.scene, sizeof h.scene, "golden-%s", s->name);
  snprintf(h.creator, sizeof h.creator, "make_golden");
  char path[1024];
  snprintf(path, sizeof path, "%s/good/%s.trace", dir, s->name);
  fmt_trace_writer *w;
  fmt_error e;
  if (fmt_tw_create(path, &h, &s->o, &w, &e)) die("create");
  if (fmt_tw_meta(w, "note", "golden file")) die("meta");
  for (size_t i = 0; i < s->nrays; i++)
    if (fmt_tw_ray(w, s->unit[i], s->codes[i], s->len[i], s->hit[i])) die("ray");
  if (fmt_tw_close(w, &e)) die("close");
  fmt_tw_free(w);
  /* The dump lists units in order, each unit's rays in order. */
  char *out = NULL;
  size_t outn = 0;
  FILE *m = open_memstream(&out, &outn);
  for (uint32_t u = 0; u < s->units; u++) {
    uint64_t ray = 0;
    for (size_t i = 0; i < s->nrays; i++) {
      if (s->unit[i] != u) continue;
      for (size_t j = 0; j < s->len[i]; j++)
        fprintf(m, "%u %" PRIu64 " %u %" PRIx64 "\n", (unsigned)u, ray,
                fmt_morton_depth(s->codes[i][j]), s->codes[i][j]);
      ray++;
    }
  }
  fclose(m);
  snprintf(path, sizeof path, "%s.dump", s->name);
  put_file("good", path, out, outn);
  free(out);
}

/* ---- byte-level surgery for bad/ ---- */

static uint8_t *base;           /* the good file being damaged */
static size_t base_n;

/* Frame at off: reseal its checksum after an edit. */
static void reseal(uint8_t *b, size_t off) {
  uint32_t body = fmt_get_u32(b + off + 4);
  fmt_put_u64(b + off + 8 + body, fmt_frame_sum(b + off, body));
}

static void write_bad(const char *name, const uint8_t *b, size_t n, const char *expect) {
  char f[256];
  snprintf(f, sizeof f, "%s.trace", name);
  put_file("bad", f, b, n);
  snprintf(f, sizeof f, "%s.err", name);
  char line[512];
  snprintf(line, sizeof line, "%s\n", expect);
  put_file("bad", f, line, strlen(line));
}

static uint8_t *copy(void) {
  uint8_t *b = malloc(base_n + 64);
  memcpy(b, base, base_n);
  return b;
}

int main(int argc, char **argv) {
  if (argc != 2) { fprintf(stderr, "usage: make_golden DIR\n"); return 2; }
  dir = argv[1];
  char p[1024];
  snprintf(p, sizeof p, "%s/good", dir); mkdir(p, 0777);
  snprintf(p, sizeof p, "%s/bad", dir); mkdir(p, 0777);

  /* good/walk: depth 4, one unit, prefix + zstd; descents, sibling moves,
  ** a return two levels up, a re-read, an empty ray, a jump, a root re-read. */
  static spec s;
  memset(&s, 0, sizeof s);
  s.name = "walk"; s.depth = 4; s.units = 1;
  fmt_write_opts_default(&s.o);
  add_ray(&s, 0, 1, (uint64_t[]){1, 8, 64, 513}, 4);
  add_ray(&s, 0, 1, (uint64_t[]){1, 8, 64, 514, 71, 575}, 6);
  add_ray(&s, 0, 0, NULL, 0);
  add_ray(&s, 0, 0, (uint64_t[]){1, 15, 127, 127, 1, 9}, 6);
  add_ray(&s, 0, 1, (uint64_t[]){1, 8, 71, 575, 0x200 | 0x1ff}, 5); /* jump: 0x3ff is not under 575 */
  write_good(&s);

  /* good/units_raw: depth 6, three units, raw codec, plain walk, chunks
  ** of at most 5 reads so that each unit has several chunks. */
  memset(&s, 0, sizeof s);
  s.name = "units_raw"; s.depth = 6; s.units = 3;
  fmt_write_opts_default(&s.o);
  s.o.codec = FMT_CODEC_RAW; s.o.ray_prefix = 0; s.o.chunk_accesses = 5;
  for (uint32_t u = 0; u < 3; u++)
    for (unsigned k = 0; k < 4; k++) {
      uint64_t c[6] = {1};
      for (int d = 1; d < 6; d++) c[d] = c[d - 1] << 3 | ((u + k + (unsigned)d) & 7);
      add_ray(&s, (u + k) % 3, (int)(k & 1), c, 2 + (k + u) % 5);
    }
  write_good(&s);

  /* good/deep: depth 21, codes down to depth 20 with 63-bit values. */
  memset(&s, 0, sizeof s);
  s.name = "deep"; s.depth = 21; s.units = 2;
  fmt_write_opts_default(&s.o);
  {
    uint64_t c[21] = {1};
    for (int d = 1; d < 21; d++) c[d] = c[d - 1] << 3 | (uint64_t)(7 - d % 8);
    add_ray(&s, 0, 1, c, 21);
    c[20] ^= 1; add_ray(&s, 0, 1, c, 21);
    add_ray(&s, 1, 0, (uint64_t[]){0x7fffffffffffffffull >> 3 | 1ull << 60, 1}, 2);
  }
  write_good(&s);

  /* good/empty: no rays at all. */
  memset(&s, 0, sizeof s);
  s.name = "empty"; s.depth = 8; s.units = 1;
  fmt_write_opts_default(&s.o);
  write_good(&s);

  /* bad/ from good/walk (zstd, prefix) and good/units_raw (raw). */
  snprintf(p, sizeof p, "%s/good/walk.trace", dir);
  base = get_file(p, &base_n);
  fmt_trace_reader *r;
  fmt_error e;
  if (fmt_tr_open(p, &r, &e)) die("reopen");
  const size_t data0 = fmt_tr_chunk(r, 0)->offset;
  const size_t head = 8, foot = base_n - FMT_TRAILER - (FMT_FRAME_OVERHEAD + (size_t)fmt_foot_body_size(2, 1, 4));
  fmt_tr_free(r);
  uint8_t *b;

  b = copy(); b[0] = 'X';
  write_bad("wrong_magic", b, base_n, "wrong magic number");
  write_bad("empty_file", base, 0, "file truncated: magic");
  write_bad("short_magic", base, 5, "file truncated: magic");
  b = copy(); fmt_put_u16(b + head + 8, 2);
  write_bad("version2", b, base_n, "unsupported format version: container version 2");
  b = copy(); b[head + 8 + FMT_HEAD_FIXED + 2] ^= 0x01; /* a scene-name bit */
  write_bad("header_bitflip", b, base_n, "checksum mismatch: header");
  b = copy(); fmt_put_u16(b + head + 10, 0x8000); reseal(b, head);
  write_bad("header_flags", b, base_n, "reserved field not zero: header flags");
  b = copy(); b[head + 8 + 4] = 30; reseal(b, head);
  write_bad("header_depth", b, base_n, "depth not in 1..21");
  b = copy(); b[data0 + 8 + FMT_DATA_FIXED + 3] ^= 0x10; /* inside the zstd payload */
  write_bad("payload_bitflip", b, base_n, "checksum mismatch: chunk (chunk 0");
  b = copy(); b[data0 + 8 + 25] |= 0x02; reseal(b, data0);
  write_bad("record_flags", b, base_n, "reserved field not zero: chunk record_flags");
  b = copy(); b[data0 + 8 + 24] = 7; reseal(b, data0);
  write_bad("codec7", b, base_n, "unknown payload codec: chunk codec");
  write_bad("truncated_chunk", base, data0 + 20, "file truncated: a frame runs past the end of the file");
  write_bad("missing_footer", base, foot, "missing footer");
  write_bad("truncated_end", base, base_n - 3, "file truncated: end marker missing after FOOT");
  b = copy(); b[foot + 8 + 12 + 33] ^= 0x01; /* access_count of the first entry */
  write_bad("footer_bitflip", b, base_n, "checksum mismatch: footer");
  b = copy(); b[base_n - 16] ^= 0x04; /* footer offset */
  write_bad("footer_offset", b, base_n, "inconsistent fields (corrupt file): footer");
  b = copy(); b[foot + 8 + 9] = 1; reseal(b, foot);
  write_bad("footer_reserved", b, base_n, "reserved field not zero: footer reserved bytes");
  {
    /* The last level's footprint, unit and total, lowered by one (still
    ** plausible): only a full verification can tell. */
    size_t fp = foot + 8 + 12 + 2 * FMT_INDEX_ENTRY + 24 + 16 * 3 + 8;
    size_t tot = foot + 8 + 12 + 2 * FMT_INDEX_ENTRY + 24 + 16 * 4 + 8 * 3;
    b = copy();
    fmt_put_u64(b + fp, fmt_get_u64(b + fp) - 1);
    fmt_put_u64(b + tot, fmt_get_u64(b + tot) - 1);
    reseal(b, foot);
    write_bad("footprint_lie", b, base_n, "reads or footprint disagree with the footer");
  }
  {
    /* Entry 1 (the DATA chunk) claims one more read; the unit totals then
    ** disagree with the index. */
    b = copy(); size_t ent = foot + 8 + 12 + FMT_INDEX_ENTRY;
    fmt_put_u32(b + ent + 32, fmt_get_u32(b + ent + 32) + 1); reseal(b, foot);
    write_bad("index_count", b, base_n, "unit totals disagree with the index");
  }
  {
    /* The meta frame's type made critical and unknown ("Meta"). */
    b = copy(); size_t meta = head + FMT_FRAME_OVERHEAD + fmt_get_u32(base + head + 4);
    b[meta] = 'M'; reseal(b, meta);
    size_t ent = foot + 8 + 12;
    b[ent] = 'M'; reseal(b, foot);
    write_bad("unknown_critical", b, base_n, "unknown chunk type: unknown critical frame");
  }
  free(base);

  snprintf(p, sizeof p, "%s/good/units_raw.trace", dir);
  base = get_file(p, &base_n);
  if (fmt_tr_open(p, &r, &e)) die("reopen");
  size_t raw0 = fmt_tr_chunk(r, 0)->offset;
  fmt_tr_free(r);
  /* In a raw chunk the stream is visible: F2 F0 00 ... (RAY ROOT STEP). */
  b = copy(); b[raw0 + 8 + FMT_DATA_FIXED + 2] = 0xB0; reseal(b, raw0);
  write_bad("reserved_symbol", b, base_n, "invalid record symbol: reserved symbol");
  b = copy(); b[raw0 + 8 + FMT_DATA_FIXED + 2] = 0x08; reseal(b, raw0); /* STEP 1,0 from the root */
  write_bad("step_up_from_root", b, base_n, "invalid record symbol: STEP leaves the octree");
  b = copy(); b[raw0 + 8 + FMT_DATA_FIXED + 1] = 0x00; reseal(b, raw0); /* STEP with no previous node */
  write_bad("step_first", b, base_n, "invalid record symbol: STEP with no previous node");
  b = copy(); b[raw0 + 8 + FMT_DATA_FIXED] = 0xF0; reseal(b, raw0); /* ROOT before RAY */
  write_bad("read_before_ray", b, base_n, "invalid record symbol: read before the first RAY");
  free(base);

  put_file("bad", "text.trace", "this is not a trace\n", 20);
  put_file("bad", "text.err", "wrong magic number\n", 19);
  return 0;
}
