/*
** vox_int.h: internals shared by the files of the voxel module.  Not
** installed and not included by other modules (tests may include it).
**
** The central data structure is the brick set.  A brick is the 8x8x8 block
** of voxels below one node of depth D-3 (or the whole cube when D < 3, the
** brick then having D levels).  Its key is that node's Morton code, and its
** 512-bit mask holds one bit per voxel, indexed by the low 3*L bits of the
** voxel's Morton code (L = levels per brick = min(D, 3)).  So
**
**     code = key << 3L | bit
**
** and walking bricks in ascending key order, and bits in ascending order
** inside each brick, lists the voxels in ascending Morton order: exactly
** the order the voxel hash is defined over.  A brick is also exactly one
** OpenVDB leaf node (8^3, aligned to multiples of 8), which makes writing
** and reading the .vdb cheap.
**
** Brick sets are built in open-addressing hash tables (vox_btab), one per
** worker thread, then flattened, sorted by key and merged with OR into a
** vox_bset.  OR is commutative, so the result never depends on how the work
** was split: this is what makes the output independent of --threads.
*/
#ifndef OCTRACE_VOX_INT_H
#define OCTRACE_VOX_INT_H

#include <stddef.h>
#include <stdint.h>

#include "vox.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ---- error helper ---- */

/* Fill err (if not NULL) with s and a printf-formatted detail; returns s. */
vox_status vox_fail(vox_error *err, vox_status s, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
/* The same for VOX_E_IO, keeping errno e. */
vox_status vox_fail_errno(vox_error *err, int e, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

/* ---- bricks ---- */

typedef struct vox_brick {
  uint64_t key;          /* Morton code of the brick's node (depth D - L) */
  uint64_t m[8];         /* bit b of word b/64: the voxel key << 3L | b */
} vox_brick;

/* Levels per brick at depth d, and the local index of a voxel inside its
** brick: vox_local[(x & 7) | (y & 7) << 3 | (z & 7) << 6] interleaves the
** low three bits of x, y, z as Morton codes do (x lowest). */
static inline unsigned vox_brick_levels(unsigned d) { return d < 3 ? d : 3; }
extern uint16_t vox_local[512];
/* Inverse: the (x | y << 3 | z << 6) position of local index b. */
extern uint16_t vox_unlocal[512];
void vox_tables_init(void);   /* idempotent and thread-safe */
/* OR into a brick's mask m the 8x8x8 block w given in OpenVDB's leaf
** order (bit y << 3 | z of word x is voxel (x, y, z)): the same bits as
** setting each voxel through vox_local, without a pass per voxel. */
void vox_brick_or_xyz(uint64_t m[8], const uint64_t w[8]);

/* A sorted set of bricks with unique keys and nonzero masks. */
typedef struct vox_bset {
  vox_brick *b;          /* n bricks in ascending key order */
  size_t n;              /* bricks in use */
  unsigned depth;        /* D */
} vox_bset;

void vox_bset_clear(vox_bset *s);
uint64_t vox_bset_count(const vox_bset *s);          /* voxels */
uint64_t vox_bset_hash(const vox_bset *s);           /* scene_vdb.md 5 */
int vox_bset_contains(const vox_bset *s, uint32_t x, uint32_t y, uint32_t z);
/* Write the ascending codes into out (vox_bset_count entries). */
void vox_bset_codes(const vox_bset *s, uint64_t *out);
/* The voxels' parents (the internal nodes of depth D-1): how many, and
** their ascending codes with their child masks (bit o: voxel code << 3 | o)
** into codes and masks (vox_bset_parent_count entries each). */
size_t vox_bset_parent_count(const vox_bset *s);
void vox_bset_parents(const vox_bset *s, uint64_t *codes, uint8_t *masks);
/* Invariant checker (run under assert): keys ascending, unique, valid at
** depth D - L, masks nonzero and confined to 8^L bits. */
int vox_bset_check(const vox_bset *s);

/* Hash table of bricks under construction. */
typedef struct vox_btab {
  uint64_t *keys;        /* slot keys; 0 marks an empty slot */
  uint32_t *idx;         /* slot -> index into b */
  size_t mask;           /* slots - 1 (slots is a power of two) */
  vox_brick *b;          /* bricks in insertion order */
  size_t n, cap;         /* bricks used / allocated */
  unsigned depth;        /* D */
  unsigned lb;           /* levels per brick */
  uint64_t last_key;     /* one-entry cache in front of the table */
  vox_brick *last;       /* brick of last_key, or NULL */
} vox_btab;

vox_status vox_btab_init(vox_btab *t, unsigned depth);
void vox_btab_free(vox_btab *t);
/* Set voxel (x, y, z).  VOX_E_NOMEM on failure. */
vox_status vox_btab_set(vox_btab *t, uint32_t x, uint32_t y, uint32_t z);
/* The brick of key, created empty if missing; NULL when out of memory. */
vox_brick *vox_btab_get(vox_btab *t, uint64_t key);

/* Merge the bricks of k tables (OR of equal keys) into a sorted set.
** The tables are left intact.  Result independent of table order. */
vox_status vox_bset_from_tabs(vox_btab *const *tabs, size_t k, unsigned depth,
                              vox_bset *out);

/* LSD radix sort of a[0..n) on the low `bits` bits (higher bits must be
** zero), carrying the optional payload p along.  tmp/ptmp are scratch
** arrays of the same sizes (ptmp only if p). */
void vox_radix_sort(uint64_t *a, uint32_t *p, size_t n, unsigned bits,
                    uint64_t *tmp, uint32_t *ptmp);

/* ---- meshes and scenes ---- */

struct vox_mesh {
  double *xyz;           /* 3 per vertex, world units */
  size_t nverts;
  uint32_t *tris;        /* 3 vertex indices per triangle */
  size_t ntris;
  char *source;          /* as named by the user, or NULL */
  char *source_file;     /* resolved file (scene_vdb.md 6), or NULL */
};

struct vox_scene {
  unsigned depth;        /* D */
  int solid;             /* interior filled */
  vox_bset set;          /* occupied voxels */
  uint64_t count;        /* voxels in set */
  uint64_t hash;         /* vox_bset_hash(&set) */
  double origin[3];      /* root cube min corner, world */
  double size;           /* root cube edge, world */
  double mesh_lo[3];     /* source mesh bbox, world */
  double mesh_hi[3];
  uint64_t triangles;    /* triangles of the source mesh */
  char *source;          /* never NULL after creation */
  char *source_file;     /* never NULL after creation */
  vox_stats stats;       /* counters of the voxelization */
};

vox_scene *vox_scene_alloc(void);   /* zeroed, empty source strings */
char *vox_strdup(const char *s);    /* NULL-safe: NULL -> "" copy */

/* Surface voxels of triangles in index space (scene_vdb.md 4.1). */
vox_status vox_surface(const double *uvw, size_t nverts, const uint32_t *tris,
                       size_t ntris, unsigned depth, unsigned threads,
                       vox_bset *out, vox_stats *st, vox_error *err);

/* About how many voxels the scene of these index-space triangles will
** have, from their areas, normals and perimeters (and with solid, the
** mesh's volume), without voxelizing: vox_surface.c says how it is
** computed and how close it comes.  For refusing a scene too large to
** build before trying to. */
double vox_estimate(const double *uvw, const uint32_t *tris, size_t ntris, int solid);

/* Add the interior to a surface set (scene_vdb.md 4.2).  surf is replaced
** by the solid set. */
vox_status vox_solid(const double *uvw, size_t nverts, const uint32_t *tris,
                     size_t ntris, unsigned depth, unsigned threads,
                     vox_bset *surf, vox_stats *st, vox_error *err);

/* Resolve a thread count: 0 -> online CPUs; clamped to 1..VOX_MAX_THREADS. */
unsigned vox_threads_resolve(unsigned threads);

/* Run fn(arg_i) for i in 0..n-1, arg_i = (char *)args + i * stride, on n
** threads, the caller running arg 0.  Workers take their work from a shared
** counter, so a thread that cannot be started is simply skipped (its arg is
** never passed to fn) and the others do its share. */
void vox_run_threads(unsigned n, void *(*fn)(void *), void *args,
                     size_t stride);

#ifdef __cplusplus
}
#endif
#endif /* OCTRACE_VOX_INT_H */
