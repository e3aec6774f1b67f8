// SPDX-License-Identifier: GPL-3.0-or-later
// The alpha wrap on its own compile unit: its headers are the slowest CGAL ones to compile.
#include "cgal_mesh.hpp"

#include <CGAL/alpha_wrap_3.h>

#include <array>
#include <vector>

namespace clumpkit::clump::detail {

Mesh alphaWrap(const Mesh& mesh, double alpha, double offset) {
  const Eigen::RowVector3d origin = vertexMean(mesh.V);
  std::vector<Point3> points;
  points.reserve(size_t(mesh.V.rows()));
  for (Eigen::Index v = 0; v < mesh.V.rows(); ++v) points.push_back(shiftedPoint(mesh.V, v, origin));
  std::vector<std::array<std::size_t, 3>> faces;
  faces.reserve(size_t(mesh.F.rows()));
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f)
    faces.push_back({std::size_t(mesh.F(f, 0)), std::size_t(mesh.F(f, 1)), std::size_t(mesh.F(f, 2))});
  SurfaceMesh wrap;
  CGAL::alpha_wrap_3(points, faces, alpha, offset, wrap);
  return fromSurfaceMesh(wrap, origin, nullptr, mesh.units);
}

}  // namespace clumpkit::clump::detail
