/*
** vox_scene.c: placement, the voxelization driver, scene accessors, and
** the C side of writing and reading scene files.
**
** Placement (scene_vdb.md section 3) is defined by the exact sequence of
** double operations in vox_place_fit and vox_place_to_index; tests and
** tracegen can recompute index coordinates bit for bit from root_origin
** and root_size.
**
** Writing (vox_scene_write):
**   1. vox_vdb_encode produces the file's bytes in memory;
**   2. the header's UUID, which OpenVDB fills from a random generator,
**      is replaced by one derived from the bytes themselves (section 7 of
**      scene_vdb.md), so equal scenes give byte-identical files;
**   3. the bytes go through an fmt_afile: nothing appears at the
**      destination unless the whole file was written and synced.
**
** Reading (vox_scene_open) checks that the file can be opened (so that a
** missing file reports its errno) and that its OpenVDB container is not
** truncated (precheck), lets vox_vdb_decode check structure, then
** recomputes the voxel count and hash and compares them with the stored
** ones.
*/
#include <assert.h>
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <xxhash.h>

#include "fmt.h"
#include "vox_int.h"
#include "vox_vdb.h"

/* ------------------------------------------------------------------------ */
/* Placement                                                                */
/* ------------------------------------------------------------------------ */

/*
** The margin rule: with N = 2^D and L the longest extent of the bbox,
**   S    = N - 3 (D >= 2), or 1 (D = 1)   voxels spanned by the longest axis
**   size = (L * N) / S                    world edge of the root cube
**   c    = (lo + hi) * 0.5                bbox centre, per axis
**   origin = c - size * 0.5               per axis
**   scale  = N / size
** so the longest axis maps to [1.5, N - 1.5] (margin 1.5 voxels: geometry
** stays inside voxels 1..N-2 and the outer layer of voxels is empty) and
** the other axes are centred.  At depth 1 it maps to [0.5, 1.5].
*/
vox_status vox_place_fit(const double lo[3], const double hi[3], unsigned depth,
                         vox_place *p, vox_error *err) {
  if (depth < 1 || depth > VOX_MAX_DEPTH)
    return vox_fail(err, VOX_E_ARG, "depth %u outside 1..%d", depth, VOX_MAX_DEPTH);
  double n = ldexp(1.0, (int)depth), S = depth >= 2 ? n - 3 : 1, L = 0;
  for (int d = 0; d < 3; d++) {
    if (!isfinite(lo[d]) || !isfinite(hi[d]) || lo[d] > hi[d])
      return vox_fail(err, VOX_E_DEGENERATE, "empty or non-finite bounding box");
    if (hi[d] - lo[d] > L) L = hi[d] - lo[d];
  }
  if (!(L > 0) || !isfinite(L))
    return vox_fail(err, VOX_E_DEGENERATE, "all vertices coincide (zero extent)");
  p->depth = depth;
  p->size = L * n / S;
  for (int d = 0; d < 3; d++) p->origin[d] = (lo[d] + hi[d]) * 0.5 - p->size * 0.5;
  p->scale = n / p->size;
  if (!isfinite(p->size) || !isfinite(p->scale) || !(p->scale > 0) ||
      !isfinite(p->origin[0]) || !isfinite(p->origin[1]) || !isfinite(p->origin[2]))
    return vox_fail(err, VOX_E_DEGENERATE, "bounding box too large or too small to scale");
  return VOX_OK;
}

void vox_place_to_index(const vox_place *p, const double w[3], double u[3]) {
  for (int d = 0; d < 3; d++) u[d] = (w[d] - p->origin[d]) * p->scale;
}

/* ------------------------------------------------------------------------ */
/* Voxelization                                                             */
/* ------------------------------------------------------------------------ */

void vox_opts_default(vox_opts *o) {
  o->depth = 10;
  o->solid = 0;
  o->threads = 0;
  o->max_voxels = VOX_DEFAULT_MAX_VOXELS;
}

vox_scene *vox_scene_alloc(void) {
  vox_scene *s = calloc(1, sizeof *s);
  if (!s) return NULL;
  s->source = vox_strdup("");
  s->source_file = vox_strdup("");
  if (!s->source || !s->source_file) {
    vox_scene_free(s);
    return NULL;
  }
  return s;
}

/* Refuse a scene whose estimated size passes o->max_voxels, then:
** surface, optional solid, the derived fields. */
static vox_status run(const double *uvw, size_t nverts, const uint32_t *tris,
                      size_t ntris, const vox_opts *o, vox_scene *s, vox_error *err) {
  if (o->max_voxels) {
    const double est = vox_estimate(uvw, tris, ntris, o->solid);
    if (est > (double)o->max_voxels)
      return vox_fail(err, VOX_E_LIMIT, "about %.2g voxels at depth %u, above max_voxels %llu", est,
                      o->depth, (unsigned long long)o->max_voxels);
  }
  vox_status st = vox_surface(uvw, nverts, tris, ntris, o->depth, o->threads, &s->set,
                              &s->stats, err);
  if (!st && o->solid)
    st = vox_solid(uvw, nverts, tris, ntris, o->depth, o->threads, &s->set, &s->stats, err);
  if (st) return st;
  s->depth = o->depth;
  s->solid = o->solid ? 1 : 0;
  s->count = vox_bset_count(&s->set);
  s->hash = vox_bset_hash(&s->set);
  s->triangles = ntris;
  return VOX_OK;
}

/*
** 1. check the options; 2. place the bbox; 3. map every vertex to index
** space once (vox_place_to_index) and check it landed inside the margin;
** 4. voxelize; 5. record placement and sources.
*/
vox_status vox_voxelize(const vox_mesh *m, const vox_opts *o, vox_scene **out,
                        vox_error *err) {
  *out = NULL;
  /* 1. */
  if (o->depth < 1 || o->depth > VOX_MAX_DEPTH)
    return vox_fail(err, VOX_E_ARG, "depth %u outside 1..%d", o->depth, VOX_MAX_DEPTH);
  if (m->ntris == 0) return vox_fail(err, VOX_E_EMPTY, "%s", "");
  /* 2. */
  double lo[3], hi[3];
  vox_place p;
  vox_mesh_bbox(m, lo, hi);
  vox_status st = vox_place_fit(lo, hi, o->depth, &p, err);
  if (st) return st;
  /* 3. */
  double *uvw = malloc((m->nverts ? m->nverts : 1) * 3 * sizeof *uvw);
  if (!uvw) return vox_fail(err, VOX_E_NOMEM, "index-space vertices");
  double n = ldexp(1.0, (int)o->depth), margin = o->depth >= 2 ? 1 : 0.25;
  for (size_t v = 0; v < m->nverts; v++) vox_place_to_index(&p, m->xyz + 3 * v, uvw + 3 * v);
  for (size_t t = 0; t < 3 * m->ntris; t++) {
    const double *u = uvw + 3 * (size_t)m->tris[t];
    for (int d = 0; d < 3; d++)
      if (!(u[d] >= margin && u[d] <= n - margin)) {
        free(uvw);
        return vox_fail(err, VOX_E_INTERNAL, "vertex maps outside the margin");
      }
  }
  /* 4. */
  vox_scene *s = vox_scene_alloc();
  if (!s) {
    free(uvw);
    return vox_fail(err, VOX_E_NOMEM, "scene");
  }
  st = run(uvw, m->nverts, m->tris, m->ntris, o, s, err);
  free(uvw);
  if (st) {
    vox_scene_free(s);
    return st;
  }
  /* 5. */
  for (int d = 0; d < 3; d++) {
    s->origin[d] = p.origin[d];
    s->mesh_lo[d] = lo[d];
    s->mesh_hi[d] = hi[d];
  }
  s->size = p.size;
  if ((st = vox_scene_set_source(s, m->source, m->source_file))) {
    vox_scene_free(s);
    return vox_fail(err, st, "scene source");
  }
  *out = s;
  return VOX_OK;
}

vox_status vox_voxelize_index(const double *uvw, size_t nverts,
                              const uint32_t *tris, size_t ntris,
                              const vox_opts *o, vox_scene **out,
                              vox_error *err) {
  *out = NULL;
  if (o->depth < 1 || o->depth > VOX_MAX_DEPTH)
    return vox_fail(err, VOX_E_ARG, "depth %u outside 1..%d", o->depth, VOX_MAX_DEPTH);
  double n = ldexp(1.0, (int)o->depth);
  for (size_t t = 0; t < 3 * ntris; t++) {
    if (tris[t] >= nverts)
      return vox_fail(err, VOX_E_ARG, "triangle %zu: vertex index %u >= %zu", t / 3,
                      (unsigned)tris[t], nverts);
    const double *u = uvw + 3 * (size_t)tris[t];
    for (int d = 0; d < 3; d++)
      if (!(u[d] >= 0 && u[d] <= n))
        return vox_fail(err, VOX_E_ARG, "triangle %zu: coordinate outside [0, 2^%u]",
                        t / 3, o->depth);
  }
  vox_scene *s = vox_scene_alloc();
  if (!s) return vox_fail(err, VOX_E_NOMEM, "scene");
  vox_status st = run(uvw, nverts, tris, ntris, o, s, err);
  if (st) {
    vox_scene_free(s);
    return st;
  }
  s->size = n;
  for (int d = 0; d < 3; d++) s->mesh_lo[d] = INFINITY, s->mesh_hi[d] = -INFINITY;
  for (size_t t = 0; t < 3 * ntris; t++)
    for (int d = 0; d < 3; d++) {
      double c = uvw[3 * (size_t)tris[t] + (size_t)d];
      if (c < s->mesh_lo[d]) s->mesh_lo[d] = c;
      if (c > s->mesh_hi[d]) s->mesh_hi[d] = c;
    }
  if (ntris == 0)
    for (int d = 0; d < 3; d++) s->mesh_lo[d] = s->mesh_hi[d] = 0;
  *out = s;
  return VOX_OK;
}

/* ------------------------------------------------------------------------ */
/* Accessors                                                                */
/* ------------------------------------------------------------------------ */

void vox_scene_free(vox_scene *s) {
  if (!s) return;
  vox_bset_clear(&s->set);
  free(s->source);
  free(s->source_file);
  free(s);
}

unsigned vox_scene_depth(const vox_scene *s) { return s->depth; }
int vox_scene_solid(const vox_scene *s) { return s->solid; }
uint64_t vox_scene_voxel_count(const vox_scene *s) { return s->count; }
uint64_t vox_scene_hash(const vox_scene *s) { return s->hash; }
uint64_t vox_scene_triangle_count(const vox_scene *s) { return s->triangles; }
const char *vox_scene_source(const vox_scene *s) { return s->source; }
const char *vox_scene_source_file(const vox_scene *s) { return s->source_file; }
void vox_scene_stats(const vox_scene *s, vox_stats *st) { *st = s->stats; }

void vox_scene_root(const vox_scene *s, double origin[3], double *size) {
  for (int d = 0; d < 3; d++) origin[d] = s->origin[d];
  *size = s->size;
}

void vox_scene_mesh_bbox(const vox_scene *s, double lo[3], double hi[3]) {
  for (int d = 0; d < 3; d++) {
    lo[d] = s->mesh_lo[d];
    hi[d] = s->mesh_hi[d];
  }
}

vox_status vox_scene_set_source(vox_scene *s, const char *source,
                                const char *source_file) {
  char *a = vox_strdup(source), *b = vox_strdup(source_file);
  if (!a || !b) {
    free(a);
    free(b);
    return VOX_E_NOMEM;
  }
  free(s->source);
  free(s->source_file);
  s->source = a;
  s->source_file = b;
  return VOX_OK;
}

vox_status vox_scene_codes(const vox_scene *s, uint64_t **codes, size_t *n) {
  *codes = NULL;
  *n = 0;
  if (s->count == 0) return VOX_OK;
  if (s->count > SIZE_MAX / sizeof **codes) return VOX_E_NOMEM;
  uint64_t *c = fmt_huge_alloc((size_t)s->count * sizeof *c);
  if (!c) return VOX_E_NOMEM;
  vox_bset_codes(&s->set, c);
  *codes = c;
  *n = (size_t)s->count;
  return VOX_OK;
}

vox_status vox_scene_parents(const vox_scene *s, uint64_t **codes, uint8_t **masks, size_t *n) {
  *codes = NULL;
  *masks = NULL;
  *n = 0;
  size_t np = vox_bset_parent_count(&s->set);
  if (np == 0) return VOX_OK;
  if (np > SIZE_MAX / sizeof **codes) return VOX_E_NOMEM;
  uint64_t *c = fmt_huge_alloc(np * sizeof *c);
  uint8_t *m = fmt_huge_alloc(np);
  if (!c || !m) {
    free(c);
    free(m);
    return VOX_E_NOMEM;
  }
  vox_bset_parents(&s->set, c, m);
  *codes = c;
  *masks = m;
  *n = np;
  return VOX_OK;
}

int vox_scene_contains(const vox_scene *s, uint32_t x, uint32_t y, uint32_t z) {
  return vox_bset_contains(&s->set, x, y, z);
}

/* ------------------------------------------------------------------------ */
/* Files                                                                    */
/* ------------------------------------------------------------------------ */

/* The oldest OpenVDB file format version a scene may have: 224, as
** libopenvdb 10 writes (scene_vdb.md section 2). */
#define VDB_MIN_FILE_VERSION 224

/* Layout of an OpenVDB header (file format 224): magic (8 bytes), format
** version (4), library major (4), minor (4), has-grid-offsets flag (1),
** then the UUID as 36 ASCII characters. */
#define VDB_UUID_OFFSET 21
#define VDB_UUID_LEN 36

/*
** Step 2 of the write: the UUID becomes the RFC 9562 version-8 UUID whose
** 128 bits are XXH64(bytes, seed 1) and XXH64(bytes, seed 2), taken with
** the UUID field set to 36 '0' characters, big-endian into the 16 octets;
** then the version nibble (octet 6 high) is set to 8 and the variant bits
** (octet 8, top two) to 10.
*/
static vox_status fix_uuid(unsigned char *b, size_t n, vox_error *err) {
  static const unsigned char magic[8] = {0x20, 0x42, 0x44, 0x56, 0, 0, 0, 0};
  if (n < VDB_UUID_OFFSET + VDB_UUID_LEN || memcmp(b, magic, 8) != 0)
    return vox_fail(err, VOX_E_INTERNAL, "unexpected OpenVDB header");
  unsigned char *u = b + VDB_UUID_OFFSET;
  for (int i = 0; i < VDB_UUID_LEN; i++) {
    int dash = i == 8 || i == 13 || i == 18 || i == 23;
    if (dash ? u[i] != '-' : !((u[i] >= '0' && u[i] <= '9') || (u[i] >= 'a' && u[i] <= 'f')))
      return vox_fail(err, VOX_E_INTERNAL, "unexpected OpenVDB header UUID");
  }
  memset(u, '0', VDB_UUID_LEN);
  uint64_t h[2] = {XXH64(b, n, 1), XXH64(b, n, 2)};
  unsigned char o[16];
  for (int i = 0; i < 16; i++) o[i] = (unsigned char)(h[i / 8] >> (56 - 8 * (i % 8)));
  o[6] = (unsigned char)((o[6] & 0x0f) | 0x80);
  o[8] = (unsigned char)((o[8] & 0x3f) | 0x80);
  static const char *hex = "0123456789abcdef";
  int w = 0;
  for (int i = 0; i < 16; i++) {
    if (i == 4 || i == 6 || i == 8 || i == 10) u[w++] = '-';
    u[w++] = (unsigned char)hex[o[i] >> 4];
    u[w++] = (unsigned char)hex[o[i] & 15];
  }
  return VOX_OK;
}

vox_status vox_scene_write(const vox_scene *s, const char *path, vox_error *err) {
  assert(vox_bset_check(&s->set) || s->set.n == 0);
  unsigned char *buf = NULL;
  size_t len = 0;
  /* 1. */
  vox_status st = vox_vdb_encode(s, &buf, &len, err);
  /* 2. */
  if (!st) st = fix_uuid(buf, len, err);
  /* 3. */
  if (!st) {
    fmt_afile *af = NULL;
    fmt_error fe;
    if (fmt_afile_open(path, &af, &fe) != FMT_OK) {
      st = vox_fail_errno(err, fe.sys_errno ? fe.sys_errno : EIO, "creating output");
    } else {
      FILE *f = fmt_afile_stream(af);
      if (fwrite(buf, 1, len, f) != len)
        st = vox_fail_errno(err, errno ? errno : EIO, "writing output");
      else if (fmt_afile_commit(af, &fe) != FMT_OK)
        st = vox_fail_errno(err, fe.sys_errno ? fe.sys_errno : EIO, "committing output");
      fmt_afile_free(af);
    }
  }
  free(buf);
  return st;
}

/*
** Container pre-check of a file about to be read, so that a truncated file
** is reported as such before OpenVDB, which trusts the sizes it reads and
** may try to allocate whatever a cut-off field says, sees it.  It walks the
** OpenVDB header (section 2 layout above; all integers little-endian):
**   1. magic, format version (>= VDB_MIN_FILE_VERSION: older layouts
**      are refused, not left to OpenVDB, which would trust their sizes
**      as well; fuzz_vdb made it ask for 1.7 GB with an 80-byte file of
**      version 0), library version, has-grid-offsets flag, UUID;
**   2. the file metadata: int32 count, then per entry name and type
**      strings (uint32 length + bytes) and a uint32-sized value;
**   3. int32 grid count, then per grid its descriptor: unique name, type
**      and instance-parent strings, then int64 grid, block and end
**      offsets; with grid offsets the next descriptor starts at the end
**      offset.
** Every length and offset is checked against the file size.  Files written
** without grid offsets (io::Stream) are only checked up to step 2 here;
** the adapter refuses them (scene_vdb.md section 8, rule 2).
*/
static vox_status truncated(vox_error *err, const char *what, uint64_t pos,
                            uint64_t size) {
  return vox_fail(err, VOX_E_FORMAT, "truncated OpenVDB file (%s at byte %llu, file has %llu)",
                  what, (unsigned long long)pos, (unsigned long long)size);
}

static vox_status precheck(int fd, vox_error *err) {
  struct stat sb;
  if (fstat(fd, &sb) != 0) return vox_fail_errno(err, errno, "stat");
  uint64_t size = (uint64_t)sb.st_size, pos = 0;
  unsigned char b[64];
  /* Read n (<= sizeof b) bytes at pos, or fail as truncated. */
#define NEED(n, what)                                                          \
  do {                                                                         \
    if ((uint64_t)(n) > size - pos ||                                          \
        pread(fd, b, (size_t)(n), (off_t)pos) != (ssize_t)(n))                 \
      return truncated(err, what, pos, size);                                  \
  } while (0)
  /* Skip a uint32 length-prefixed field. */
#define SKIP_FIELD(what)                                                       \
  do {                                                                         \
    NEED(4, what);                                                             \
    pos += 4;                                                                  \
    if ((uint64_t)U32(b) > size - pos) return truncated(err, what, pos, size); \
    pos += U32(b);                                                             \
  } while (0)
#define U32(p) ((uint32_t)(p)[0] | (uint32_t)(p)[1] << 8 | (uint32_t)(p)[2] << 16 | \
                (uint32_t)(p)[3] << 24)
  static const unsigned char magic[8] = {0x20, 0x42, 0x44, 0x56, 0, 0, 0, 0};
  /* 1. */
  NEED(VDB_UUID_OFFSET + VDB_UUID_LEN, "header");
  if (memcmp(b, magic, 8) != 0)
    return vox_fail(err, VOX_E_VDB, "not an OpenVDB file (bad magic number)");
  uint32_t version = U32(b + 8);
  int offsets = b[20] != 0;
  if (version < VDB_MIN_FILE_VERSION)
    return vox_fail(err, VOX_E_FORMAT,
                    "OpenVDB file format version %u (a scene needs %u or later)",
                    (unsigned)version, (unsigned)VDB_MIN_FILE_VERSION);
  pos = VDB_UUID_OFFSET + VDB_UUID_LEN;
  /* 2. */
  NEED(4, "metadata count");
  uint32_t nmeta = U32(b);
  pos += 4;
  for (uint32_t i = 0; i < nmeta; i++)
    for (int k = 0; k < 3; k++) SKIP_FIELD("file metadata");   /* name, type, value */
  /* 3. */
  NEED(4, "grid count");
  uint32_t ngrids = U32(b);
  pos += 4;
  if (!offsets) return VOX_OK;
  for (uint32_t g = 0; g < ngrids; g++) {
    for (int k = 0; k < 3; k++) SKIP_FIELD("grid descriptor");  /* name, type, parent */
    NEED(24, "grid descriptor");
    uint64_t off[3];
    for (int k = 0; k < 3; k++) {
      off[k] = 0;
      for (int j = 7; j >= 0; j--) off[k] = off[k] << 8 | b[8 * k + j];
    }
    if (off[0] < pos + 24 || off[1] < off[0] || off[2] < off[1])
      return vox_fail(err, VOX_E_FORMAT, "corrupt OpenVDB grid descriptor %u", (unsigned)g);
    if (off[2] > size)
      return vox_fail(err, VOX_E_FORMAT, "truncated OpenVDB file (grid %u ends at byte "
                      "%llu, file has %llu)", (unsigned)g, (unsigned long long)off[2],
                      (unsigned long long)size);
    pos = off[2];
  }
#undef NEED
#undef SKIP_FIELD
#undef U32
  return VOX_OK;
}

vox_status vox_scene_open(const char *path, vox_scene **out, vox_error *err) {
  *out = NULL;
  int fd = open(path, O_RDONLY | O_CLOEXEC);
  if (fd < 0) return vox_fail_errno(err, errno, "open");
  vox_status pst = precheck(fd, err);
  close(fd);
  if (pst) return pst;
  vox_scene *s = vox_scene_alloc();
  if (!s) return vox_fail(err, VOX_E_NOMEM, "scene");
  uint64_t count = 0, hash = 0;
  vox_status st = vox_vdb_decode(path, s, &count, &hash, err);
  if (!st) {
    s->count = vox_bset_count(&s->set);
    s->hash = vox_bset_hash(&s->set);
    if (s->count != count)
      st = vox_fail(err, VOX_E_FORMAT, "voxel_count says %llu, the grid has %llu voxels",
                    (unsigned long long)count, (unsigned long long)s->count);
    else if (s->hash != hash)
      st = vox_fail(err, VOX_E_HASH, "stored %016llx, voxels hash to %016llx",
                    (unsigned long long)hash, (unsigned long long)s->hash);
  }
  if (st) {
    vox_scene_free(s);
    return st;
  }
  *out = s;
  return VOX_OK;
}
