/*
** vox_cgal.cpp: the CGAL adapter behind vox_cgal.h.
**
** Thin by design: each function builds kernel objects from the doubles and
** asks one CGAL predicate.  No state, no allocation, safe to call from any
** number of threads.  The kernel is Epick (exact predicates, inexact
** constructions); none of the functions constructs anything that is then
** compared, so every answer is exact.  This file must be compiled with
** -frounding-math (the CGAL::CGAL target adds it) and never -ffast-math.
*/
#include "vox_cgal.h"

#include <CGAL/Bbox_3.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/intersections.h>

namespace {
typedef CGAL::Exact_predicates_inexact_constructions_kernel K;
typedef K::Point_3 P3;
typedef K::Point_2 P2;

inline P3 pt(const double p[3]) { return P3(p[0], p[1], p[2]); }
inline CGAL::Bbox_3 box(int32_t i, int32_t j, int32_t k) {
  return CGAL::Bbox_3(i, j, k, i + 1.0, j + 1.0, k + 1.0);
}
inline int sgn(CGAL::Sign s) { return s == CGAL::POSITIVE ? 1 : s == CGAL::NEGATIVE ? -1 : 0; }
} // namespace

extern "C" int vox_exact_tri_box(const double a[3], const double b[3],
                                 const double c[3], int32_t i, int32_t j,
                                 int32_t k) {
  return CGAL::do_intersect(K::Triangle_3(pt(a), pt(b), pt(c)), box(i, j, k)) ? 1 : 0;
}

extern "C" int vox_exact_seg_box(const double p[3], const double q[3], int32_t i,
                                 int32_t j, int32_t k) {
  return CGAL::do_intersect(K::Segment_3(pt(p), pt(q)), box(i, j, k)) ? 1 : 0;
}

extern "C" int vox_exact_collinear(const double a[3], const double b[3],
                                   const double c[3]) {
  return CGAL::collinear(pt(a), pt(b), pt(c)) ? 1 : 0;
}

extern "C" int vox_exact_orient3d(const double a[3], const double b[3],
                                  const double c[3], const double d[3]) {
  return sgn(CGAL::orientation(pt(a), pt(b), pt(c), pt(d)));
}

extern "C" int vox_exact_orient2d(double ax, double ay, double bx, double by,
                                  double cx, double cy) {
  return sgn(CGAL::orientation(P2(ax, ay), P2(bx, by), P2(cx, cy)));
}
