// SPDX-License-Identifier: GPL-3.0-or-later
// Meshes with known geometry for the metrics and generator tests: a box and a stretched icosphere.
#pragma once

#include "clumpkit/clump/mesh.hpp"

#include <Eigen/Core>

#include <array>
#include <cmath>
#include <map>
#include <utility>
#include <vector>

namespace clumpkit::test {

/// Axis-aligned box [0,a] x [0,b] x [0,c] + offset, outward oriented.
inline clump::Mesh boxMesh(double a, double b, double c,
                           const Eigen::Vector3d& offset = Eigen::Vector3d::Zero()) {
  clump::Mesh m;
  m.V.resize(8, 3);
  for (int i = 0; i < 8; ++i)
    m.V.row(i) = Eigen::RowVector3d((i & 1) * a, ((i >> 1) & 1) * b, ((i >> 2) & 1) * c) + offset.transpose();
  m.F.resize(12, 3);
  m.F << 0, 2, 1, 1, 2, 3, 4, 5, 6, 5, 7, 6, 0, 1, 4, 1, 5, 4, 2, 6, 3, 3, 6, 7, 0, 4, 2, 2, 4, 6, 1, 3, 5, 3,
      7, 5;
  return m;
}

/// Icosphere (20 * 4^level faces) with radii (ax, ay, az) about `centre`: an ellipsoid, outward oriented.
inline clump::Mesh ellipsoidMesh(int level, const Eigen::Vector3d& radii,
                                 const Eigen::Vector3d& centre = Eigen::Vector3d::Zero()) {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Eigen::Vector3d> v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0},
                                    {0, -1, t}, {0, 1, t}, {0, -1, -t}, {0, 1, -t},
                                    {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  for (auto& p : v) p.normalize();
  std::vector<std::array<int, 3>> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                       {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                       {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                       {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (int l = 0; l < level; ++l) {
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      v.push_back((v[static_cast<size_t>(a)] + v[static_cast<size_t>(b)]).normalized());
      const int id = static_cast<int>(v.size()) - 1;
      mid.emplace(key, id);
      return id;
    };
    std::vector<std::array<int, 3>> next;
    for (const auto& tri : f) {
      const int a = midpoint(tri[0], tri[1]), b = midpoint(tri[1], tri[2]), c = midpoint(tri[2], tri[0]);
      next.push_back({tri[0], a, c});
      next.push_back({tri[1], b, a});
      next.push_back({tri[2], c, b});
      next.push_back({a, b, c});
    }
    f = std::move(next);
  }
  clump::Mesh m;
  m.V.resize(static_cast<Eigen::Index>(v.size()), 3);
  for (size_t i = 0; i < v.size(); ++i)
    m.V.row(static_cast<Eigen::Index>(i)) = (v[i].cwiseProduct(radii) + centre).transpose();
  m.F.resize(static_cast<Eigen::Index>(f.size()), 3);
  for (size_t i = 0; i < f.size(); ++i) m.F.row(static_cast<Eigen::Index>(i)) << f[i][0], f[i][1], f[i][2];
  return m;
}

/// Icosphere of radius r about `centre` (20 * 4^level outward triangles, vertices on the sphere).
inline clump::Mesh icosphereMesh(int level, double r,
                                 const Eigen::Vector3d& centre = Eigen::Vector3d::Zero()) {
  return ellipsoidMesh(level, Eigen::Vector3d::Constant(r), centre);
}

}  // namespace clumpkit::test
