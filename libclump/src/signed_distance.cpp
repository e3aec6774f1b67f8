// SPDX-License-Identifier: GPL-3.0-or-later
// Exact distance and inside queries (CGAL AABB tree on the triangle soup) and the watertight z-line fill.
#include "signed_distance.hpp"

#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>

#include <omp.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <utility>

namespace clumpkit::clump::detail {

namespace {
using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_3;
using Triangle = Kernel::Triangle_3;
using Triangles = std::vector<Triangle>;
using Primitive = CGAL::AABB_triangle_primitive<Kernel, Triangles::const_iterator>;
using Tree = CGAL::AABB_tree<CGAL::AABB_traits<Kernel, Primitive>>;

Point toPoint(const Eigen::Vector3d& p) { return Point(p.x(), p.y(), p.z()); }
}  // namespace

int threadCount(int requested) { return requested > 0 ? requested : omp_get_max_threads(); }

LocalMesh makeLocalMesh(const Mesh& mesh) {
  LocalMesh local;
  if (mesh.V.rows() == 0 || mesh.F.rows() == 0) throw Error("mesh has no vertices or faces");
  for (Eigen::Index i = 0; i < mesh.V.rows(); ++i) local.origin += mesh.V.row(i).transpose();
  local.origin /= static_cast<double>(mesh.V.rows());
  local.V = mesh.V.rowwise() - local.origin.transpose();
  local.F = mesh.F;
  local.low = local.V.colwise().minCoeff().transpose();
  local.high = local.V.colwise().maxCoeff().transpose();
  return local;
}

bool lineCrossing(const LocalMesh& mesh, Eigen::Index f, double px, double py, double* z, int* entering);

struct SignedDistance::Impl {
  const LocalMesh* mesh = nullptr;
  Triangles triangles;
  std::vector<Eigen::Index> face;  // mesh face of each triangle
  Tree tree;
};

SignedDistance::SignedDistance(const LocalMesh& mesh) : impl_(std::make_unique<Impl>()) {
  impl_->mesh = &mesh;
  impl_->triangles.reserve(static_cast<size_t>(mesh.F.rows()));
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    const Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0)).transpose();
    const Eigen::Vector3d b = mesh.V.row(mesh.F(f, 1)).transpose();
    const Eigen::Vector3d c = mesh.V.row(mesh.F(f, 2)).transpose();
    if ((b - a).cross(c - a).squaredNorm() == 0.0) continue;  // zero area: no distance, no crossing
    impl_->triangles.emplace_back(toPoint(a), toPoint(b), toPoint(c));
    impl_->face.push_back(f);
  }
  if (impl_->triangles.empty()) throw Error("mesh has no faces with positive area");
  impl_->tree.insert(impl_->triangles.begin(), impl_->triangles.end());
  impl_->tree.build();
  impl_->tree.accelerate_distance_queries();
}

SignedDistance::~SignedDistance() = default;

double SignedDistance::distance(const Eigen::Vector3d& p, Eigen::Vector3d* closest) const {
  const Point q = impl_->tree.closest_point(toPoint(p));
  const Eigen::Vector3d c(q.x(), q.y(), q.z());
  if (closest) *closest = c;
  return (c - p).norm();
}

// The winding number of the vertical line through p above p, with the same watertight crossing rule as
// rasterizeZ: no ray is retried and any closed surface works, manifold or not.
bool SignedDistance::inside(const Eigen::Vector3d& p) const {
  if ((p.array() < impl_->mesh->low.array()).any() || (p.array() > impl_->mesh->high.array()).any())
    return false;
  std::vector<Tree::Primitive_id> hits;
  const Kernel::Line_3 line(toPoint(p), Kernel::Vector_3(0, 0, 1));
  impl_->tree.all_intersected_primitives(line, std::back_inserter(hits));
  int winding = 0;
  for (const auto& id : hits) {
    double z = 0;
    int entering = 0;
    const Eigen::Index f = impl_->face[static_cast<size_t>(id - impl_->triangles.begin())];
    if (lineCrossing(*impl_->mesh, f, p.x(), p.y(), &z, &entering) && z > p.z()) winding -= entering;
  }
  return winding > 0;
}

double SignedDistance::signedDistance(const Eigen::Vector3d& p, Eigen::Vector3d* closest) const {
  const double d = distance(p, closest);
  return inside(p) ? d : -d;
}

namespace {

// Edge function of the projected edge (u -> v) at p, computed always from the lower to the higher vertex
// index and negated when needed, so the two triangles sharing an edge see bit-exact opposite values.
struct EdgeValue {
  double value;
  bool tie_inside;  // how an exact zero is decided, opposite for the two triangles sharing the edge
};

EdgeValue edgeValue(int iu, int iv, const Eigen::Vector2d& u, const Eigen::Vector2d& v, double px,
                    double py) {
  const bool forward = iu < iv;
  const Eigen::Vector2d& a = forward ? u : v;
  const Eigen::Vector2d& b = forward ? v : u;
  const double dx = b.x() - a.x(), dy = b.y() - a.y();
  const double e = dx * (py - a.y()) - dy * (px - a.x());
  const bool canonical_tie = dy > 0 || (dy == 0 && dx < 0);
  return {forward ? e : -e, forward ? canonical_tie : !canonical_tie};
}

}  // namespace

// Where the vertical line at (px, py) crosses face f, if it does under the watertight rule; `entering` is
// +1 where an upward walk enters the solid (an outward face seen from below), -1 where it leaves.
bool lineCrossing(const LocalMesh& mesh, Eigen::Index f, double px, double py, double* z_out, int* entering) {
  const int idx[3] = {mesh.F(f, 0), mesh.F(f, 1), mesh.F(f, 2)};
  Eigen::Vector2d q[3];
  for (int k = 0; k < 3; ++k) q[k] = Eigen::Vector2d(mesh.V(idx[k], 0), mesh.V(idx[k], 1));
  const double area = (q[1] - q[0]).x() * (q[2] - q[0]).y() - (q[1] - q[0]).y() * (q[2] - q[0]).x();
  if (area == 0.0) return false;  // seen edge-on from above: its neighbours decide
  const double sigma = area > 0 ? 1.0 : -1.0;
  double w[3];
  for (int k = 0; k < 3; ++k) {
    const int a = (k + 1) % 3, b = (k + 2) % 3;  // edge opposite vertex k
    const EdgeValue ev = edgeValue(idx[a], idx[b], q[a], q[b], px, py);
    const double e = sigma * ev.value;
    w[k] = e;
    if (e < 0 || (e == 0 && !(sigma > 0 ? ev.tie_inside : !ev.tie_inside))) return false;
  }
  const double sum = w[0] + w[1] + w[2];
  *z_out = sum > 0 ? (w[0] * mesh.V(idx[0], 2) + w[1] * mesh.V(idx[1], 2) + w[2] * mesh.V(idx[2], 2)) / sum
                   : mesh.V(idx[0], 2);
  *entering = sigma < 0 ? 1 : -1;
  return true;
}

ZLines rasterizeZ(const LocalMesh& mesh, double x0, double y0, double h, int nx, int ny) {
  ZLines lines;
  lines.x0 = x0;
  lines.y0 = y0;
  lines.h = h;
  lines.nx = nx;
  lines.ny = ny;
  // Crossings per line: (z, +1 entering / -1 leaving) when walking up.
  std::vector<std::vector<std::pair<double, int>>> crossings(static_cast<size_t>(nx) * ny);
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    double xmin = INFINITY, xmax = -INFINITY, ymin = INFINITY, ymax = -INFINITY;
    for (int k = 0; k < 3; ++k) {
      xmin = std::min(xmin, mesh.V(mesh.F(f, k), 0));
      xmax = std::max(xmax, mesh.V(mesh.F(f, k), 0));
      ymin = std::min(ymin, mesh.V(mesh.F(f, k), 1));
      ymax = std::max(ymax, mesh.V(mesh.F(f, k), 1));
    }
    const int i0 = std::max(0, static_cast<int>(std::ceil((xmin - x0) / h)) - 1);
    const int i1 = std::min(nx - 1, static_cast<int>(std::floor((xmax - x0) / h)) + 1);
    const int j0 = std::max(0, static_cast<int>(std::ceil((ymin - y0) / h)) - 1);
    const int j1 = std::min(ny - 1, static_cast<int>(std::floor((ymax - y0) / h)) + 1);
    for (int j = j0; j <= j1; ++j) {
      const double py = y0 + j * h;
      if (py < ymin || py > ymax) continue;
      for (int i = i0; i <= i1; ++i) {
        const double px = x0 + i * h;
        if (px < xmin || px > xmax) continue;
        double zc = 0;
        int entering = 0;
        if (lineCrossing(mesh, f, px, py, &zc, &entering))
          crossings[static_cast<size_t>(i + nx * j)].emplace_back(zc, entering);
      }
    }
  }
  lines.intervals.resize(crossings.size());
  for (size_t c = 0; c < crossings.size(); ++c) {
    auto& list = crossings[c];
    if (list.empty()) continue;
    std::sort(list.begin(), list.end());
    int winding = 0;
    double start = 0;
    auto& out = lines.intervals[c];
    for (const auto& [zc, s] : list) {
      const int before = winding;
      winding += s;
      if (before <= 0 && winding > 0) start = zc;
      if (before > 0 && winding <= 0 && zc > start) {
        out.push_back(start);
        out.push_back(zc);
      }
    }
  }
  return lines;
}

}  // namespace clumpkit::clump::detail
