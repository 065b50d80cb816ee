/*
** vox_ref.cpp: the reference voxelizer and point-in-mesh oracle of
** vox_ref.h.  Test code only: clarity over speed.
*/
#include "vox_ref.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <vector>

#include <CGAL/Exact_predicates_exact_constructions_kernel.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Side_of_triangle_mesh.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/intersections.h>

#include "fmt.h"

namespace {
typedef CGAL::Exact_predicates_exact_constructions_kernel EK;

bool hits(const EK::Point_3 &a, const EK::Point_3 &b, const EK::Point_3 &c,
          const EK::Iso_cuboid_3 &box) {
  EK::Triangle_3 t(a, b, c);
  if (!t.is_degenerate()) return CGAL::do_intersect(t, box);
  const EK::Point_3 *p[3] = {&a, &b, &c};
  bool any = false;
  for (int e = 0; e < 3 && !any; e++) {
    const EK::Point_3 &u = *p[e], &v = *p[(e + 1) % 3];
    if (u == v) any = CGAL::do_intersect(u, box);
    else any = CGAL::do_intersect(EK::Segment_3(u, v), box);
  }
  return any;
}
} // namespace

extern "C" int vref_surface(const double *uvw, size_t nverts, const uint32_t *tris,
                            size_t ntris, unsigned depth, uint64_t **codes, size_t *n) {
  (void)nverts;
  const long N = 1L << depth;
  std::vector<uint64_t> out;
  for (size_t t = 0; t < ntris; t++) {
    const double *v[3];
    for (int k = 0; k < 3; k++) v[k] = uvw + 3 * (size_t)tris[3 * t + k];
    long lo[3], hi[3];
    for (int d = 0; d < 3; d++) {
      double mn = std::min({v[0][d], v[1][d], v[2][d]});
      double mx = std::max({v[0][d], v[1][d], v[2][d]});
      lo[d] = std::max(0L, (long)std::floor(mn) - 1);
      hi[d] = std::min(N - 1, (long)std::floor(mx));
    }
    EK::Point_3 a(v[0][0], v[0][1], v[0][2]), b(v[1][0], v[1][1], v[1][2]),
        c(v[2][0], v[2][1], v[2][2]);
    for (long i = lo[0]; i <= hi[0]; i++)
      for (long j = lo[1]; j <= hi[1]; j++)
        for (long k = lo[2]; k <= hi[2]; k++) {
          EK::Iso_cuboid_3 box(EK::Point_3(i, j, k), EK::Point_3(i + 1, j + 1, k + 1));
          if (hits(a, b, c, box))
            out.push_back(fmt_morton_encode((uint32_t)i, (uint32_t)j, (uint32_t)k, depth));
        }
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  *n = out.size();
  *codes = (uint64_t *)std::malloc((out.size() ? out.size() : 1) * sizeof(uint64_t));
  if (!*codes) return -1;
  std::copy(out.begin(), out.end(), *codes);
  return 0;
}

namespace {
typedef CGAL::Exact_predicates_inexact_constructions_kernel IK;
typedef CGAL::Surface_mesh<IK::Point_3> Mesh;
} // namespace

struct vref_inside {
  Mesh mesh;
  CGAL::Side_of_triangle_mesh<Mesh, IK> *side = nullptr;
};

extern "C" vref_inside *vref_inside_create(const double *uvw, size_t nverts,
                                           const uint32_t *tris, size_t ntris) {
  vref_inside *h = new vref_inside;
  std::vector<Mesh::Vertex_index> vi;
  for (size_t i = 0; i < nverts; i++)
    vi.push_back(h->mesh.add_vertex(IK::Point_3(uvw[3 * i], uvw[3 * i + 1], uvw[3 * i + 2])));
  for (size_t t = 0; t < ntris; t++) {
    Mesh::Face_index f = h->mesh.add_face(vi[tris[3 * t]], vi[tris[3 * t + 1]], vi[tris[3 * t + 2]]);
    if (f == Mesh::null_face()) {  /* not a manifold mesh */
      delete h;
      return nullptr;
    }
  }
  h->side = new CGAL::Side_of_triangle_mesh<Mesh, IK>(h->mesh);
  return h;
}

extern "C" int vref_inside_test(vref_inside *h, double x, double y, double z) {
  CGAL::Bounded_side s = (*h->side)(IK::Point_3(x, y, z));
  return s == CGAL::ON_BOUNDED_SIDE ? 1 : s == CGAL::ON_UNBOUNDED_SIDE ? 0 : -1;
}

extern "C" void vref_inside_free(vref_inside *h) {
  if (!h) return;
  delete h->side;
  delete h;
}
