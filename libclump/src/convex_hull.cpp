// SPDX-License-Identifier: GPL-3.0-or-later
#include "convex_hull.hpp"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/measure.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/convex_hull_3.h>

#include <vector>

namespace clumpkit::clump::detail {

double convexHullVolume(const Eigen::MatrixX3d& points) {
  using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
  using Point = Kernel::Point_3;
  if (points.rows() < 4) return 0.0;
  const Eigen::RowVector3d mean = points.colwise().mean();
  std::vector<Point> shifted;
  shifted.reserve(static_cast<size_t>(points.rows()));
  for (Eigen::Index i = 0; i < points.rows(); ++i) {
    const Eigen::RowVector3d p = points.row(i) - mean;
    shifted.emplace_back(p.x(), p.y(), p.z());
  }
  CGAL::Surface_mesh<Point> hull;
  CGAL::convex_hull_3(shifted.begin(), shifted.end(), hull);
  if (hull.number_of_faces() == 0) return 0.0;
  return CGAL::Polygon_mesh_processing::volume(hull);
}

}  // namespace clumpkit::clump::detail
