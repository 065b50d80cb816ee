/*
** tg.h: the public interface of octrace's capture side (prefix tg_).
**
** tracegen turns a voxelized scene into node-access traces.  This header has
** four parts:
**
**   1. Status codes.
**   2. The SVO.  The model is the thesis's pointer-free octree: a node is
**      named by its Morton code, an internal node holds a 16-bit
**      descriptor with 2 bits per child (00 empty, 01 internal, 10 leaf
**      voxel), and leaves (the voxels, at depth D) have no node of their
**      own.  The in-memory layout is anything fast (levels of child masks
**      and first-child indices, see svo.c); tg_svo_descriptor() gives the
**      model's descriptor of any node, so tests can check the two agree.
**   3. Rays and traversals.  A ray is given in index space, where the root
**      cube is [0, 2^D]^3 and voxel (x, y, z) is the closed box
**      [x, x+1] x [y, y+1] x [z, z+1].  tg_trace_ray() casts one ray and
**      reports every descriptor read, in order, and the hit (tracegen.md,
**      "Hit definition").
**   4. The camera and the renderer: pixels to rays (tracegen.md, "Camera"),
**      tiles to units (tracegen.md, "Tiles and units"), and the parallel
**      render that feeds the trace writer in a thread-independent order.
**
** Library code returns a tg_status and never prints or exits.
*/
#ifndef OCTRACE_TG_H
#define OCTRACE_TG_H

#include <stddef.h>
#include <stdint.h>

#include "fmt.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ------------------------------------------------------------------------ */
/* 1. Status codes                                                          */
/* ------------------------------------------------------------------------ */

typedef enum tg_status {
  TG_OK = 0,
  TG_E_NOMEM,        /* out of memory */
  TG_E_ARG,          /* an invalid argument or configuration */
  TG_E_TRACE,        /* the trace writer failed (see the fmt status) */
  TG_E_LIMIT,        /* a ray read more nodes than the read buffer holds */
  TG_E_THREAD        /* a thread could not be started */
} tg_status;

const char *tg_strerror(tg_status s);

/* ------------------------------------------------------------------------ */
/* 2. The SVO                                                               */
/* ------------------------------------------------------------------------ */

typedef struct tg_svo tg_svo;

/* Build the octree of depth D (1..21) over n voxels given as strictly
** ascending Morton codes of depth D (vox_scene_codes() gives them). */
tg_status tg_svo_build(const uint64_t *voxels, size_t n, unsigned depth, tg_svo **out);
/* The same octree from the voxels' parents: the n internal nodes of depth
** D-1 as strictly ascending Morton codes, each with its non-zero child
** mask (bit o set: voxel parent << 3 | o); vox_scene_parents() gives them
** without listing the voxels, which is the fast way from a scene. */
tg_status tg_svo_build_parents(const uint64_t *parents, const uint8_t *masks, size_t n,
                               unsigned depth, tg_svo **out);
void tg_svo_free(tg_svo *s);

unsigned tg_svo_depth(const tg_svo *s);
uint64_t tg_svo_voxels(const tg_svo *s);
/* Internal nodes at depth d (0..D-1), and in all. */
uint64_t tg_svo_level_nodes(const tg_svo *s, unsigned d);
uint64_t tg_svo_nodes(const tg_svo *s);
/* Bytes of memory the in-memory layout takes. */
size_t tg_svo_bytes(const tg_svo *s);

/* The model's 16-bit descriptor of internal node `code` (child o in bits
** 2o..2o+1: 0 empty, 1 internal, 2 leaf voxel), or -1 when code is not an
** internal node of the octree. */
int tg_svo_descriptor(const tg_svo *s, uint64_t code);

/* ------------------------------------------------------------------------ */
/* 3. Rays and traversals                                                   */
/* ------------------------------------------------------------------------ */

/* A ray in index space: points o + t d, t >= 0.  d must be finite and
** nonzero; any component may be +0 or -0. */
typedef struct tg_ray {
  double o[3];
  double d[3];
} tg_ray;

typedef struct tg_hit {
  int hit;                /* 1 when the ray entered an occupied voxel */
  double t;               /* entry parameter of that voxel (>= 0); +inf on a miss */
  uint64_t voxel;         /* its Morton code at depth D, 0 on a miss */
  uint32_t x, y, z;       /* its coordinates, 0xFFFFFFFF on a miss */
  uint8_t face;           /* the entered face: 2*axis + (1 if the ray entered
                             through the max side), 0xFF when the ray starts
                             inside the voxel or misses */
  uint32_t steps;         /* loop iterations the traversal took */
} tg_hit;

/* Traversal as in the trace header (fmt_traversal) and precision
** (fmt_precision).  This build implements every traversal (tracegen.md,
** "Traversals and their reads") in every precision; tg_method_supported()
** tells, and an unsupported method returns TG_E_ARG. */
typedef struct tg_method {
  int traversal;          /* fmt_traversal */
  int precision;          /* fmt_precision */
  unsigned stack;         /* entries for FMT_TRAV_SHORTSTACK (0 reads as
                             restart; ignored by the others) */
} tg_method;

int tg_method_supported(const tg_method *m);

/* Longest read list any ray can produce for traversal `m` (NULL:
** ordered) at depth D; a read buffer of this many codes never overflows. */
size_t tg_max_reads(const tg_svo *s, const tg_method *m);

/* Cast one ray.  Stores up to cap read codes in reads (in read order) and
** returns their count in *nreads.  TG_E_LIMIT if cap was too small (the
** buffer then holds the first cap reads). */
tg_status tg_trace_ray(const tg_svo *s, const tg_method *m, const tg_ray *r,
                       uint64_t *reads, size_t cap, size_t *nreads, tg_hit *hit);

/* ------------------------------------------------------------------------ */
/* 4. Camera and renderer                                                   */
/* ------------------------------------------------------------------------ */

typedef struct tg_camera {
  int projection;         /* fmt_projection */
  double eye[3], target[3], up[3]; /* world space */
  double fov;             /* perspective: vertical angle in degrees, (0, 180);
                             ortho: vertical view height, world units, > 0 */
} tg_camera;

/* The default framing (tracegen.md, "Camera"): look at the centre of the
** box [lo, hi] along -z from the +z side, +y up, perspective with a 40
** degree vertical fov, far enough that the box's bounding sphere fits both
** the vertical and the horizontal field of view. */
void tg_camera_default(const double lo[3], const double hi[3], unsigned width,
                       unsigned height, tg_camera *c);

/* Check a camera: finite, eye != target, up not parallel to the view,
** fov in range.  Returns TG_E_ARG with *what naming the problem. */
tg_status tg_camera_check(const tg_camera *c, const char **what);

/* Where the root cube sits in the world: index = (world - origin) * scale,
** scale = 2^D / size. */
typedef struct tg_place {
  double origin[3];
  double size;
} tg_place;

/* The ray of pixel (px, py) (py = 0 is the top row) in index space; the
** direction has world length 1 before scaling, so t is a world distance. */
void tg_camera_ray(const tg_camera *c, const tg_place *p, unsigned depth,
                   unsigned width, unsigned height, unsigned px, unsigned py,
                   tg_ray *r);

/* Per-pixel outputs; any array may be NULL when not wanted.  Indexed
** py * width + px. */
typedef struct tg_frame {
  float *z;               /* hit distance in world units, +inf on a miss */
  uint32_t *hit_x, *hit_y, *hit_z; /* hit voxel, 0xFFFFFFFF on a miss */
  uint32_t *reads;        /* descriptor reads of the pixel's ray */
  uint32_t *unit;         /* unit that traced it; 0xFFFFFFFF with octant
                             assignment, where every unit reads part of
                             every ray */
  uint8_t *face;          /* tg_hit.face on a hit (0xFE when the ray starts
                             inside the voxel), 0xFF on a miss */
} tg_frame;

typedef struct tg_config {
  unsigned width, height; /* pixels, >= 1 */
  unsigned tile;          /* tile edge in pixels, >= 1 */
  unsigned units;         /* execution units K, 1..65535 */
  int assign;             /* fmt_assign */
  tg_method method;
  tg_camera camera;
  tg_place place;
  unsigned threads;       /* worker threads; 0 = one per online core */
  unsigned batch;         /* rays per job; 0 = default 2048.  Smaller jobs
                             balance better, larger ones cost less
                             synchronization */
} tg_config;

/* Totals of one render. */
typedef struct tg_stats {
  uint64_t rays;          /* pixels traced */
  uint64_t hits;          /* rays that hit a voxel */
  uint64_t reads;         /* descriptor reads over all units */
  uint64_t steps;         /* traversal loop iterations */
  double seconds;         /* wall time of the render */
} tg_stats;

/* Progress callback: rays done so far of total.  Called from worker
** threads, at most every few milliseconds; must be thread safe. */
typedef void (*tg_progress_fn)(void *user, uint64_t done, uint64_t total);

/* Render every pixel.  When w is not NULL, each unit's rays are appended
** to it in the unit's ray order (tracegen.md), so the trace bytes do not
** depend on threads.  frame may be NULL. */
tg_status tg_render(const tg_svo *s, const tg_config *cfg, fmt_trace_writer *w,
                    tg_frame *frame, tg_progress_fn progress, void *user,
                    tg_stats *st, fmt_status *wst);

/* The unit-local ray order (tracegen.md, "Tiles and units"): for unit u
** (< K), the number of rays and the pixel of its i-th ray.  With octant
** assignment every unit has every ray, in the shared order. */
uint64_t tg_unit_rays(const tg_config *cfg, unsigned u);
void tg_unit_pixel(const tg_config *cfg, unsigned u, uint64_t i, unsigned *px,
                   unsigned *py);

#ifdef __cplusplus
}
#endif
#endif /* OCTRACE_TG_H */
