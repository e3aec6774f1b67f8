// SPDX-License-Identifier: GPL-3.0-or-later
// Mass properties against closed forms: box, tetrahedron, the refined-sphere limit, and a far-off origin.
#include "clumpkit/clump/mass_properties.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cmath>
#include <map>
#include <utility>

using clumpkit::clump::computeMassProperties;
using clumpkit::clump::computeShapeDescriptors;
using clumpkit::clump::Mesh;

namespace {

Mesh box(double a, double b, double c, const Eigen::Vector3d& offset = Eigen::Vector3d::Zero()) {
  Mesh m;
  m.V.resize(8, 3);
  for (int i = 0; i < 8; ++i)
    m.V.row(i) = Eigen::RowVector3d((i & 1) * a, ((i >> 1) & 1) * b, ((i >> 2) & 1) * c) + offset.transpose();
  m.F.resize(12, 3);
  m.F << 0, 2, 1, 1, 2, 3, 4, 5, 6, 5, 7, 6, 0, 1, 4, 1, 5, 4, 2, 6, 3, 3, 6, 7, 0, 4, 2, 2, 4, 6, 1, 3, 5, 3, 7,
      5;
  return m;
}

// Icosphere of radius r: 20 * 4^level triangles, vertices on the sphere.
Mesh icosphere(int level, double r) {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Eigen::Vector3d> v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
                                    {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  for (auto& p : v) p.normalize();
  std::vector<Eigen::Vector3i> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                    {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                    {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                    {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (int l = 0; l < level; ++l) {
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int a, int b) {
      auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      v.push_back((v[a] + v[b]).normalized());
      return mid[key] = static_cast<int>(v.size()) - 1;
    };
    std::vector<Eigen::Vector3i> next;
    for (const auto& tri : f) {
      const int a = midpoint(tri[0], tri[1]), b = midpoint(tri[1], tri[2]), c = midpoint(tri[2], tri[0]);
      next.insert(next.end(), {{tri[0], a, c}, {tri[1], b, a}, {tri[2], c, b}, {a, b, c}});
    }
    f = std::move(next);
  }
  Mesh m;
  m.V.resize(static_cast<Eigen::Index>(v.size()), 3);
  for (size_t i = 0; i < v.size(); ++i) m.V.row(static_cast<Eigen::Index>(i)) = r * v[i].transpose();
  m.F.resize(static_cast<Eigen::Index>(f.size()), 3);
  for (size_t i = 0; i < f.size(); ++i) m.F.row(static_cast<Eigen::Index>(i)) = f[i].transpose();
  return m;
}

}  // namespace

TEST(MassProperties, BoxMatchesClosedForm) {
  const double a = 2.0, b = 3.0, c = 5.0;
  const auto mp = computeMassProperties(box(a, b, c));
  const double V = a * b * c;
  EXPECT_NEAR(mp.volume / V - 1.0, 0.0, 1e-12);
  EXPECT_NEAR((mp.centroid - Eigen::Vector3d(a / 2, b / 2, c / 2)).norm(), 0.0, 1e-12);
  EXPECT_NEAR(mp.inertia(0, 0) / (V * (b * b + c * c) / 12.0) - 1.0, 0.0, 1e-12);
  EXPECT_NEAR(mp.inertia(1, 1) / (V * (a * a + c * c) / 12.0) - 1.0, 0.0, 1e-12);
  EXPECT_NEAR(mp.inertia(2, 2) / (V * (a * a + b * b) / 12.0) - 1.0, 0.0, 1e-12);
  EXPECT_NEAR(mp.inertia(0, 1), 0.0, 1e-12 * V);
  // Ascending principal moments; the smallest belongs to the long (z) axis.
  EXPECT_LT(mp.principal_moments[0], mp.principal_moments[1]);
  EXPECT_NEAR(std::abs(mp.principal_axes.col(0).z()), 1.0, 1e-12);
  EXPECT_GT(mp.principal_axes.determinant(), 0.0);
  EXPECT_NEAR(mp.d_eq, std::cbrt(6.0 * V / M_PI), 1e-12);
}

TEST(MassProperties, FarFromOriginKeepsPrecision) {
  // A 0.2 m box 500 m away (as the real scans are): the same values to 1e-9 relative.
  const auto near = computeMassProperties(box(0.2, 0.1, 0.13));
  const Eigen::Vector3d offset(326.3, -136.9, 380.7);
  const auto far = computeMassProperties(box(0.2, 0.1, 0.13, offset));
  EXPECT_NEAR(far.volume / near.volume - 1.0, 0.0, 1e-9);
  EXPECT_NEAR((far.centroid - offset - near.centroid).norm(), 0.0, 1e-9);
  EXPECT_NEAR((far.inertia - near.inertia).norm() / near.inertia.norm(), 0.0, 1e-9);
}

TEST(MassProperties, TetrahedronMatchesClosedForm) {
  // Unit right tetrahedron: V = 1/6, centroid 1/4, integral of x^2 = 1/60 and of x y = 1/120.
  Mesh m;
  m.V.resize(4, 3);
  m.V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1;
  m.F.resize(4, 3);
  m.F << 0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3;
  const auto mp = computeMassProperties(m);
  EXPECT_NEAR(mp.volume * 6.0 - 1.0, 0.0, 1e-12);
  EXPECT_NEAR((mp.centroid - Eigen::Vector3d::Constant(0.25)).norm(), 0.0, 1e-12);
  const double V = 1.0 / 6.0, xx = 1.0 / 60.0 - V / 16.0, xy = 1.0 / 120.0 - V / 16.0;
  EXPECT_NEAR(mp.inertia(0, 0) / (2 * xx) - 1.0, 0.0, 1e-12);
  EXPECT_NEAR(mp.inertia(0, 1) / (-xy) - 1.0, 0.0, 1e-12);
}

TEST(MassProperties, RefinedSphereConvergesToBall) {
  // Inscribed polyhedra converge to the ball at second order in the edge length: the error drops ~4x per
  // refinement level.
  const double r = 1.5;
  const double V = 4.0 / 3.0 * M_PI * r * r * r, I = 0.4 * V * r * r;
  double previous = 1.0;
  for (int level = 2; level <= 5; ++level) {
    const auto mp = computeMassProperties(icosphere(level, r));
    const double error = std::abs(mp.volume / V - 1.0);
    EXPECT_NEAR(mp.inertia(0, 0) / I, 1.0, 3.0 * error);
    if (level > 2) {
      EXPECT_NEAR(previous / error, 4.0, 0.3);
    }
    previous = error;
  }
  EXPECT_LT(previous, 2e-3);
}

TEST(MassProperties, RejectsInvertedMesh) {
  Mesh m = box(1, 1, 1);
  m.F.col(1).swap(m.F.col(2));
  EXPECT_THROW(computeMassProperties(m), clumpkit::clump::Error);
}

TEST(ShapeDescriptors, BoxValues) {
  const Mesh m = box(4.0, 2.0, 1.0);
  const auto shape = computeShapeDescriptors(m, computeMassProperties(m));
  EXPECT_NEAR(shape.length_L, 4.0, 1e-12);
  EXPECT_NEAR(shape.elongation, 0.5, 1e-12);
  EXPECT_NEAR(shape.flatness, 0.5, 1e-12);
  EXPECT_NEAR(shape.convexity, 1.0, 1e-12);
  EXPECT_NEAR(shape.surface_area, 28.0, 1e-12);
  EXPECT_NEAR(shape.sphericity, std::cbrt(M_PI) * std::pow(48.0, 2.0 / 3.0) / 28.0, 1e-12);
}
