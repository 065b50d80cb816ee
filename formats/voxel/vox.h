/*
** vox.h: the public interface of octrace's voxel scene module (prefix vox_).
**
** This module turns a triangle mesh into the voxel set of an octree scene
** and stores it as an OpenVDB file (formats/voxel/scene_vdb.md); it also
** reads such a file back for tracegen.  The header has six parts:
**
**   1. Status codes.  Every function that can fail returns a vox_status and
**      fills an optional vox_error with a detail phrase; vox_strerror()
**      names a status.  Nothing in the module prints or exits.
**   2. Meshes.  A vox_mesh is a triangle soup in double precision, world
**      units, node transforms already applied.  It is read through assimp
**      (OFF, OBJ, PLY, STL, DAE, glTF, ...), taken from the catalogue of
**      Debian-packaged scenes, or built from arrays.
**   3. The catalogue: short names ("bunny") for meshes that Debian packages
**      install, so a fresh machine can voxelize the thesis's scenes.
**   4. Placement: how the mesh is scaled into the root cube (the margin
**      rule of scene_vdb.md section 3).
**   5. Voxelization: surface voxels (every voxel whose closed box meets a
**      triangle, decided with exact predicates) and, optionally, the solid
**      interior.  The result is a vox_scene.
**   6. Scenes: the voxel set with its metadata, written to and read from
**      .vdb files.  Voxels are named by fmt_morton_encode(x, y, z, depth)
**      codes (formats/fmt.h); the voxel hash is defined in scene_vdb.md
**      section 5 and computed by vox_hash_codes().
**
** Opaque handles come in create/free pairs and every free accepts NULL.
** The voxel set never depends on the number of threads, and neither do the
** bytes of a written file.
*/
#ifndef OCTRACE_VOX_H
#define OCTRACE_VOX_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* ------------------------------------------------------------------------ */
/* 1. Status codes                                                          */
/* ------------------------------------------------------------------------ */

typedef enum vox_status {
  VOX_OK = 0,
  VOX_E_IO,          /* a system call failed; errno is in vox_error */
  VOX_E_NOMEM,       /* out of memory */
  VOX_E_ARG,         /* an invalid argument, e.g. a depth outside 1..21 */
  VOX_E_MESH,        /* the mesh importer could not read the file */
  VOX_E_EMPTY,       /* the mesh holds no triangle */
  VOX_E_DEGENERATE,  /* the mesh has zero extent or non-finite coordinates */
  VOX_E_NAME,        /* neither a catalogue name nor an existing file */
  VOX_E_CATALOG,     /* a catalogue entry could not be resolved */
  VOX_E_VDB,         /* OpenVDB could not read or write the file */
  VOX_E_FORMAT,      /* a scene file breaks formats/voxel/scene_vdb.md */
  VOX_E_HASH,        /* the stored voxel hash does not match the voxels */
  VOX_E_LIMIT,       /* the scene would have more voxels than max_voxels */
  VOX_E_INTERNAL     /* an internal invariant failed (a bug) */
} vox_status;

/* A static English phrase for a status, such as "voxel hash mismatch". */
const char *vox_strerror(vox_status s);

/* Details of a failure.  Functions that take a vox_error fill it when they
** fail (and leave it alone when they succeed). */
typedef struct vox_error {
  vox_status status;   /* same value as returned */
  int sys_errno;       /* errno for VOX_E_IO, else 0 */
  char what[256];      /* which check or object, e.g. "metadata 'depth'" */
} vox_error;

/* Format e as one line: "<vox_strerror>[: <what>]", or for VOX_E_IO
** "[<what>: ]<strerror(errno)>".  Returns buf. */
char *vox_error_format(const vox_error *e, char *buf, size_t n);

/* ------------------------------------------------------------------------ */
/* 2. Meshes                                                                */
/* ------------------------------------------------------------------------ */

typedef struct vox_mesh vox_mesh;

/* Read a mesh file through assimp with aiProcess_Triangulate and
** aiProcess_JoinIdenticalVertices.  Every mesh reachable from the node tree
** is taken with its node's global transform applied in double precision
** (points and lines are ignored).  When node is not NULL, only the subtree
** of the first node of that name (depth first) is taken. */
vox_status vox_mesh_load(const char *path, const char *node, vox_mesh **out,
                         vox_error *err);

/* Resolve a command-line argument: a catalogue name (section 3) is
** resolved and loaded with its node selection and its triangle count
** checked; anything else is a file path.  The mesh remembers arg as its
** source and the file it came from as its source file (scene_vdb.md). */
vox_status vox_mesh_open(const char *arg, vox_mesh **out, vox_error *err);

/* A mesh from arrays: nverts points (x, y, z) and ntris index triples.
** Every index must be < nverts.  The arrays are copied. */
vox_status vox_mesh_from_arrays(const double *xyz, size_t nverts,
                                const uint32_t *tris, size_t ntris,
                                vox_mesh **out, vox_error *err);
void vox_mesh_free(vox_mesh *m);

size_t vox_mesh_vertex_count(const vox_mesh *m);
const double *vox_mesh_vertices(const vox_mesh *m);    /* 3 per vertex */
size_t vox_mesh_triangle_count(const vox_mesh *m);
const uint32_t *vox_mesh_triangles(const vox_mesh *m); /* 3 per triangle */
/* Axis-aligned bounding box of the vertices used by some triangle. */
void vox_mesh_bbox(const vox_mesh *m, double lo[3], double hi[3]);
const char *vox_mesh_source(const vox_mesh *m);        /* "" when unknown */
const char *vox_mesh_source_file(const vox_mesh *m);   /* "" when unknown */

/* ------------------------------------------------------------------------ */
/* 3. The catalogue                                                         */
/* ------------------------------------------------------------------------ */

typedef struct vox_catalog_entry {
  const char *name;      /* short name, e.g. "bunny" */
  const char *what;      /* one-line description */
  const char *package;   /* Debian package that installs file */
  const char *file;      /* absolute path of the mesh or of the archive */
  const char *member;    /* member of the tar.gz archive file, or NULL */
  const char *node;      /* assimp node to select, or NULL for all */
  uint32_t triangles;    /* triangle count the entry must yield */
} vox_catalog_entry;

size_t vox_catalog_count(void);
const vox_catalog_entry *vox_catalog_get(size_t i);     /* NULL if i >= count */
const vox_catalog_entry *vox_catalog_find(const char *name); /* NULL if none */

/* The cache directory: $OCTRACE_CACHE, else $XDG_CACHE_HOME/octrace, else
** $HOME/.cache/octrace.  Not created.  *dir is malloc'd. */
vox_status vox_cache_dir(char **dir, vox_error *err);

/* The local path of an entry's mesh.  For an archive member, the member is
** extracted into the cache directory (created if needed) on first use,
** atomically, and the cached copy is used afterwards.  *path is malloc'd. */
vox_status vox_catalog_resolve(const vox_catalog_entry *e, char **path,
                               vox_error *err);

/* ------------------------------------------------------------------------ */
/* 4. Placement in the root cube                                            */
/* ------------------------------------------------------------------------ */

#define VOX_MAX_DEPTH 21   /* = FMT_MORTON_MAX_DEPTH */

/* The root cube of a scene at depth D holds N = 2^D voxels per axis.  Its
** world placement is its min corner and edge length; a world point p maps
** to index space (voxel (i,j,k) is the box [i,i+1] x [j,j+1] x [k,k+1]) as
**   u = (p - origin) * scale,   scale = N / size.                        */
typedef struct vox_place {
  unsigned depth;        /* D, 1..21 */
  double origin[3];      /* world position of the root cube's min corner */
  double size;           /* world edge length of the root cube */
  double scale;          /* N / size: index units per world unit */
} vox_place;

/* Fit a bounding box into the root cube by the margin rule (scene_vdb.md
** section 3): centred, longest axis spanning N - 3 voxels (1 at depth 1).
** VOX_E_DEGENERATE if the box is empty, flat in every axis, or not finite. */
vox_status vox_place_fit(const double lo[3], const double hi[3], unsigned depth,
                         vox_place *p, vox_error *err);
void vox_place_to_index(const vox_place *p, const double world[3], double u[3]);

/* ------------------------------------------------------------------------ */
/* 5. Voxelization                                                          */
/* ------------------------------------------------------------------------ */

typedef struct vox_scene vox_scene;

/* Voxelizer settings; vox_opts_default() gives the defaults. */
typedef struct vox_opts {
  unsigned depth;        /* octree depth D, 1..21; default 10 */
  int solid;             /* 0 (default): surface voxels only; 1: also the
                            interior (scene_vdb.md section 4.2) */
  unsigned threads;      /* worker threads, 0 (default) = one per online CPU,
                            at most VOX_MAX_THREADS.  Only speed changes */
  uint64_t max_voxels;   /* refuse (VOX_E_LIMIT), before any work, a scene
                            that vox_estimate-style counting puts above this
                            many voxels; 0 = no limit.  Default
                            VOX_DEFAULT_MAX_VOXELS */
} vox_opts;

/* 2^29 voxels.  Building a scene peaks at about 17 bytes per voxel (the
** bunny at depth 12: 960 MB for 57 M voxels), so this stops at about 9 GB
** a job that would otherwise run the machine out of memory (the bunny's
** surface at depth 14 is about 10^9 voxels, a teapot's at depth 21 about
** 10^13), while the catalogue's surfaces up to depth 13 pass.  The estimate
** counts each triangle's area, normal and perimeter; on the catalogue's
** scenes it is 1.1-1.6 times the true count at depth 10 and nearer at
** deeper ones. */
#define VOX_DEFAULT_MAX_VOXELS ((uint64_t)1 << 29)

/* Most worker threads voxelize uses, whatever is asked for (vox_opts.threads
** above this is lowered to it).  Only speed depends on the thread count. */
#define VOX_MAX_THREADS 64

void vox_opts_default(vox_opts *o);

/* Place the mesh by vox_place_fit and voxelize it.  The scene takes the
** mesh's source strings. */
vox_status vox_voxelize(const vox_mesh *m, const vox_opts *o, vox_scene **out,
                        vox_error *err);

/* Voxelize triangles given directly in index space (no scaling; every
** coordinate in [0, 2^D]).  The scene's root cube is origin 0, size 2^D.
** Useful to build exact synthetic scenes. */
vox_status vox_voxelize_index(const double *uvw, size_t nverts,
                              const uint32_t *tris, size_t ntris,
                              const vox_opts *o, vox_scene **out,
                              vox_error *err);

/* Counters of one voxelization (zero for a scene read from a file). */
typedef struct vox_stats {
  uint64_t triangles;      /* triangles voxelized */
  uint64_t degenerate;     /* of which zero-area (segment or point) */
  uint64_t candidates;     /* voxels in the triangles' integer bboxes */
  uint64_t exact_tests;    /* of which decided by an exact predicate */
  uint64_t surface_voxels; /* voxels set by the surface rule */
  uint64_t open_scanlines; /* solid: scanlines whose crossing count is odd
                              (the mesh is not closed there) */
  unsigned threads;        /* worker threads used */
} vox_stats;

/* ------------------------------------------------------------------------ */
/* 6. Scenes                                                                */
/* ------------------------------------------------------------------------ */

void vox_scene_free(vox_scene *s);

/* Write s as an OpenVDB file (scene_vdb.md) through a temporary file that
** is renamed over path only when complete. */
vox_status vox_scene_write(const vox_scene *s, const char *path, vox_error *err);

/* Read and validate a scene file (scene_vdb.md section 8): container not
** truncated, grid "voxels" of type BoolGrid, metadata present with the
** right types, depth in 1..21, every active voxel inside [0, 2^D)^3,
** transform matching the root placement, voxel count and recomputed hash
** equal to the stored ones. */
vox_status vox_scene_open(const char *path, vox_scene **out, vox_error *err);

unsigned vox_scene_depth(const vox_scene *s);
int vox_scene_solid(const vox_scene *s);
uint64_t vox_scene_voxel_count(const vox_scene *s);
uint64_t vox_scene_hash(const vox_scene *s);
void vox_scene_root(const vox_scene *s, double origin[3], double *size);
/* Bounding box of the source mesh, world units (zeros when unknown). */
void vox_scene_mesh_bbox(const vox_scene *s, double lo[3], double hi[3]);
uint64_t vox_scene_triangle_count(const vox_scene *s);
const char *vox_scene_source(const vox_scene *s);      /* "" when unknown */
const char *vox_scene_source_file(const vox_scene *s); /* "" when unknown */
void vox_scene_stats(const vox_scene *s, vox_stats *st);
/* Replace the source strings (NULL means ""). */
vox_status vox_scene_set_source(vox_scene *s, const char *source,
                                const char *source_file);

/* The occupied voxels as ascending Morton codes at depth D.  *codes is
** malloc'd (NULL when *n == 0); the caller frees it. */
vox_status vox_scene_codes(const vox_scene *s, uint64_t **codes, size_t *n);

/* The voxels' parents, the internal nodes of depth D-1, as ascending
** Morton codes with their child masks (bit o set: voxel code << 3 | o is
** occupied), read off the scene's bricks without listing the voxels (a
** quarter of the entries or fewer, and no pass per voxel).  *codes and
** *masks are malloc'd (NULL when *n == 0); the caller frees both. */
vox_status vox_scene_parents(const vox_scene *s, uint64_t **codes, uint8_t **masks, size_t *n);

/* 1 when voxel (x, y, z) is occupied; 0 when not or outside the cube. */
int vox_scene_contains(const vox_scene *s, uint32_t x, uint32_t y, uint32_t z);

/* The voxel hash of scene_vdb.md section 5: XXH64, seed 0, over the codes
** (which must be ascending) serialized as 8-byte little-endian words. */
uint64_t vox_hash_codes(const uint64_t *codes, size_t n);

#ifdef __cplusplus
}
#endif
#endif /* OCTRACE_VOX_H */
