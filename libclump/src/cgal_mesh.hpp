// SPDX-License-Identifier: GPL-3.0-or-later
// Private: conversions between clump::Mesh and CGAL::Surface_mesh. CGAL works on coordinates shifted to
// the vertex mean, so scans far from the origin keep their precision in CGAL's constructions (for a scan
// within a factor 2 of its mean, p - mean is even exact, by Sterbenz's lemma). Including this header
// pulls in CGAL: keep it to a few .cpp files, they compile slowly.
#pragma once

#include "clumpkit/clump/mesh.hpp"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Surface_mesh.h>

#include <Eigen/Core>

#include <array>
#include <string>
#include <vector>

namespace clumpkit::clump::detail {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point3 = Kernel::Point_3;
using SurfaceMesh = CGAL::Surface_mesh<Point3>;

/// The mean of the vertices, computed in double: the frame origin for CGAL.
inline Eigen::RowVector3d vertexMean(const Eigen::MatrixX3d& V) {
  if (V.rows() == 0) return Eigen::RowVector3d::Zero();
  return V.colwise().sum() / double(V.rows());
}

inline Point3 shiftedPoint(const Eigen::MatrixX3d& V, Eigen::Index v, const Eigen::RowVector3d& origin) {
  return Point3(V(v, 0) - origin[0], V(v, 1) - origin[1], V(v, 2) - origin[2]);
}

/// Builds a Surface_mesh in the frame shifted by `origin`. Each CGAL vertex remembers its row in V
/// (property "v:source"), so fromSurfaceMesh can restore the original doubles exactly. Returns false
/// when a face cannot be added (non-manifold or inconsistently oriented input).
inline bool toSurfaceMesh(const Mesh& mesh, const Eigen::RowVector3d& origin, SurfaceMesh& out) {
  out.clear();
  auto source = out.add_property_map<SurfaceMesh::Vertex_index, int>("v:source", -1).first;
  std::vector<SurfaceMesh::Vertex_index> handles(size_t(mesh.V.rows()));
  for (Eigen::Index v = 0; v < mesh.V.rows(); ++v) {
    handles[size_t(v)] = out.add_vertex(shiftedPoint(mesh.V, v, origin));
    source[handles[size_t(v)]] = int(v);
  }
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    const auto face = out.add_face(handles[size_t(mesh.F(f, 0))], handles[size_t(mesh.F(f, 1))],
                                   handles[size_t(mesh.F(f, 2))]);
    if (face == SurfaceMesh::null_face()) return false;
  }
  return true;
}

/// Converts back: vertices that came from `original` get its exact doubles, new ones are shifted back.
/// Unreferenced vertices are dropped; vertex order follows the Surface_mesh's.
inline Mesh fromSurfaceMesh(const SurfaceMesh& sm, const Eigen::RowVector3d& origin, const Mesh* original,
                            const std::string& units) {
  const auto source = sm.property_map<SurfaceMesh::Vertex_index, int>("v:source");
  std::vector<int> index(sm.number_of_vertices() + sm.number_of_removed_vertices() + 1, -1);
  std::vector<Eigen::RowVector3d> points;
  std::vector<std::array<int, 3>> faces;
  for (const auto f : sm.faces()) {
    std::array<int, 3> tri{};
    int k = 0;
    for (const auto v : CGAL::vertices_around_face(sm.halfedge(f), sm)) {
      if (k >= 3) break;
      int& slot = index[size_t(v.idx())];
      if (slot < 0) {
        slot = int(points.size());
        const int from = source.second ? source.first[v] : -1;
        if (original && from >= 0 && from < original->V.rows()) {
          points.push_back(original->V.row(from));
        } else {
          const Point3& p = sm.point(v);
          points.push_back(Eigen::RowVector3d(p.x() + origin[0], p.y() + origin[1], p.z() + origin[2]));
        }
      }
      tri[size_t(k++)] = slot;
    }
    if (k == 3) faces.push_back(tri);
  }
  Mesh mesh;
  mesh.units = units;
  mesh.V.resize(Eigen::Index(points.size()), 3);
  for (size_t i = 0; i < points.size(); ++i) mesh.V.row(Eigen::Index(i)) = points[i];
  mesh.F.resize(Eigen::Index(faces.size()), 3);
  for (size_t i = 0; i < faces.size(); ++i)
    for (int k = 0; k < 3; ++k) mesh.F(Eigen::Index(i), k) = faces[i][size_t(k)];
  return mesh;
}

/// CGAL::alpha_wrap_3 of the triangle soup of `mesh` (in mesh_wrap.cpp, its own compile unit).
/// alpha and offset are absolute lengths in the mesh's units.
Mesh alphaWrap(const Mesh& mesh, double alpha, double offset);

}  // namespace clumpkit::clump::detail
