/*
** vox_cgal.h: exact geometric predicates for the voxelizer, a C face on
** CGAL (vox_cgal.cpp).
**
** All inputs are doubles taken exactly as given: CGAL's
** Exact_predicates_inexact_constructions_kernel evaluates each predicate
** with a floating-point filter and falls back to exact arithmetic when the
** filter cannot decide, so every answer is the answer for the real numbers
** the doubles denote.  Boxes are closed voxel boxes [i,i+1] x [j,j+1] x
** [k,k+1].  Signs are -1, 0 or +1.
*/
#ifndef OCTRACE_VOX_CGAL_H
#define OCTRACE_VOX_CGAL_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* 1 when the closed triangle abc meets the closed voxel box (i, j, k).
** The triangle must not be degenerate (see vox_exact_collinear). */
int vox_exact_tri_box(const double a[3], const double b[3], const double c[3],
                      int32_t i, int32_t j, int32_t k);

/* 1 when the closed segment pq (p != q) meets the closed voxel box. */
int vox_exact_seg_box(const double p[3], const double q[3], int32_t i,
                      int32_t j, int32_t k);

/* 1 when a, b, c are collinear (including coincident). */
int vox_exact_collinear(const double a[3], const double b[3], const double c[3]);

/* Sign of det[b-a, c-a, d-a]: CGAL::orientation(a, b, c, d). */
int vox_exact_orient3d(const double a[3], const double b[3], const double c[3],
                       const double d[3]);

/* Sign of (b-a) x (c-a) for 2-D points given as (first, second) pairs:
** CGAL::orientation(a, b, c). */
int vox_exact_orient2d(double ax, double ay, double bx, double by, double cx,
                       double cy);

#ifdef __cplusplus
}
#endif
#endif /* OCTRACE_VOX_CGAL_H */
