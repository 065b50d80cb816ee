/*
** vox_ref.h: naive reference implementations for the voxelizer tests
** (vox_ref.cpp).  Deliberately simple and slow, and built on different
** CGAL code paths than the fast path: the lazy exact kernel (Epeck) with
** Iso_cuboid_3 instead of Epick's statically filtered Bbox_3 predicate, and
** CGAL::Side_of_triangle_mesh (AABB tree, random rays) instead of scanline
** parity.
*/
#ifndef OCTRACE_VOX_REF_H
#define OCTRACE_VOX_REF_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Surface voxels of index-space triangles at depth D: every voxel of each
** triangle's widened integer bbox [floor(min) - 1, floor(max)] (clamped) is
** tested with an exact do_intersect of the closed triangle (or, if
** degenerate, of its three closed edges, or of its point) with the closed
** voxel cuboid.  Single thread, no pruning.  Returns sorted unique Morton
** codes in a malloc'd array (*codes), or -1 on allocation failure. */
int vref_surface(const double *uvw, size_t nverts, const uint32_t *tris,
                 size_t ntris, unsigned depth, uint64_t **codes, size_t *n);

/* Point-in-mesh oracle for a closed triangle mesh. */
typedef struct vref_inside vref_inside;
vref_inside *vref_inside_create(const double *uvw, size_t nverts,
                                const uint32_t *tris, size_t ntris);
/* 1 inside, 0 outside, -1 on the boundary. */
int vref_inside_test(vref_inside *h, double x, double y, double z);
void vref_inside_free(vref_inside *h);

#ifdef __cplusplus
}
#endif
#endif
