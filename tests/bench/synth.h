/*
** synth.h: a synthetic sparse-voxel-octree traversal (prefix syn_).
**
** The trace benchmark and the round-trip tests need a node-access trace
** that looks like the real thing (deep, spatially coherent rays sharing
** long prefixes with their neighbours) but costs no scene files and no
** voxelizer.  This module produces one from a scene defined by a formula.
**
** The scene.  The root cube is [0,1]^3 and the octree has depth D: the
** voxels are the 2^D x 2^D x 2^D cells at depth D, and internal nodes sit
** at depths 0..D-1.  A box (voxel or internal node) is occupied when it
** meets the surface of a sphere of centre SYN_CENTRE and radius SYN_RADIUS:
**
**     min |p - c|^2 over the box  <=  r*r  <=  max |p - c|^2 over the box
**
** evaluated in double precision, where it is exact for D <= 25 (the box
** corners are dyadic, so every square and sum is representable).  Nothing
** is stored: occupancy is evaluated when needed, so any depth up to 21
** works.  Because a parent box contains its children's boxes, a non-empty
** node always has a non-empty child and an empty node only empty ones.
**
** The camera.  A pinhole at SYN_EYE looking at the centre with +y up and a
** vertical field of view of SYN_FOV_DEG degrees.  The image is width x
** height pixels with pixel (0,0) at the top left; +x in the image runs
** along cross(forward, up), which is world -x for this pose.  There is one
** ray per pixel, through the pixel centre.  With the defaults the sphere
** fills about three quarters of the image height, the corners and the
** left and right edges miss the root cube, and a ring of rays enters the
** cube but passes beside the sphere.
**
** The traversal is octrace's "ordered" traversal (FMT_TRAV_ORDERED):
**
**   1. A ray that misses the root cube reads nothing.
**   2. Otherwise it reads the root.  At the current node it takes the
**      children that the ray (t >= 0) meets and that are non-empty, in
**      increasing entry t (ties by lower octant).
**   3. A child at depth D is a voxel: the ray hits it and stops; voxels
**      have no node of their own and are never read.
**   4. Any other child is visited (which reads it, once: the stack keeps
**      its descriptor, so coming back to a parent reads nothing).
**
** Reads are reported as Morton codes (root 1, child = parent << 3 | octant,
** octant = x | y << 1 | z << 2), so every code has depth 0..D-1 and every
** code's parent was read earlier in the same ray.
**
** Everything here is deterministic: the same arguments give the same codes
** on every run.
*/
#ifndef OCTRACE_SYNTH_H
#define OCTRACE_SYNTH_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Scene and camera constants.  They are fixed so that every user of the
** generator sees the same trace for the same (depth, width, height). */
#define SYN_CENTRE 0.5            /* sphere centre, on every axis */
#define SYN_RADIUS 0.4            /* sphere radius, world units */
#define SYN_EYE_Z (-1.2)          /* eye at (0.5, 0.5, SYN_EYE_Z) */
#define SYN_FOV_DEG 36.0          /* vertical field of view, degrees.  36
                                     puts the sphere's silhouette (13.6
                                     degrees half angle) well inside the
                                     image and the root cube's front face
                                     (22.6) beyond its left and right
                                     edges at 4:3 */
#define SYN_DEFAULT_WIDTH 640
#define SYN_DEFAULT_HEIGHT 480
#define SYN_DEFAULT_TILE 2        /* tile edge in pixels */

typedef struct syn_scene syn_scene;

/* Camera and scene description, for filling a trace header. */
typedef struct syn_info {
  unsigned depth;                /* octree depth D */
  unsigned width, height;        /* image size in pixels */
  double root_origin[3];         /* min corner of the root cube: (0,0,0) */
  double root_size;              /* edge of the root cube: 1 */
  double centre[3];              /* sphere centre */
  double radius;                 /* sphere radius */
  double eye[3], target[3], up[3]; /* camera pose */
  double fov;                    /* vertical field of view, degrees */
} syn_info;

/* Create a scene of depth 1..21 seen at width x height (both >= 1).
** Returns NULL on a bad argument or out of memory. */
syn_scene *syn_create(unsigned depth, unsigned width, unsigned height);
void syn_free(syn_scene *s);       /* accepts NULL */

const syn_info *syn_get_info(const syn_scene *s);

/* Trace the ray of pixel (px, py), px < width, py < height.  Returns the
** number n of nodes the ray reads and stores the first min(n, cap) codes
** in codes[] (codes may be NULL when cap is 0), like snprintf: when the
** result exceeds cap, grow the buffer and call again, the result will be
** the same.  *hit (if not NULL) is set to 1 when the ray stopped on a
** voxel, else 0.
**
** Bound: a ray reads at most one node per cell it crosses per level, and a
** line crosses at most 3 * 2^d - 2 cells of a 2^d grid, so n < 3 * 2^D.
** In practice rays read between D and about 4D nodes; 1024 + 64*D entries
** cover every ray of the default camera by a wide margin. */
size_t syn_ray(const syn_scene *s, unsigned px, unsigned py, uint64_t *codes,
               size_t cap, int *hit);

/* True (1) when the box of the node at depth d <= D with integer
** coordinates (x, y, z) is occupied (meets the sphere surface). */
int syn_occupied(const syn_scene *s, unsigned d, uint32_t x, uint32_t y,
                 uint32_t z);

/* Number of occupied voxels at depth D.  Computed column by column in
** O(4^D / 8) time: about a second at depth 14, so keep it for D <= 15. */
uint64_t syn_voxel_count(const syn_scene *s);

/* Tiled ray order: the image is cut into tile x tile squares (clipped at
** the right and bottom edges), tiles are taken in row-major order and the
** pixels of a tile in raster order.  Usage:
**
**     syn_tiles it;
**     unsigned px, py;
**     syn_tiles_init(&it, width, height, tile);
**     while (syn_tiles_next(&it, &px, &py)) ...
*/
typedef struct syn_tiles {
  unsigned width, height, tile;  /* image and tile size */
  unsigned x0, y0;               /* top-left pixel of the current tile */
  unsigned dx, dy;               /* next pixel, relative to (x0, y0) */
  int done;                      /* 1 once every pixel was returned */
} syn_tiles;

/* Returns 0, or -1 (and an exhausted iterator) if tile is 0. */
int syn_tiles_init(syn_tiles *it, unsigned width, unsigned height,
                   unsigned tile);
/* Store the next pixel and return 1, or return 0 at the end. */
int syn_tiles_next(syn_tiles *it, unsigned *px, unsigned *py);

#ifdef __cplusplus
}
#endif
#endif /* OCTRACE_SYNTH_H */
