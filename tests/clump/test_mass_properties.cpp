// SPDX-License-Identifier: GPL-3.0-or-later
// Mass properties against closed forms: box, tetrahedron, the refined-sphere limit, and a far-off origin.
#include "clumpkit/clump/mass_properties.hpp"

#include "test_shapes.hpp"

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
  return clumpkit::test::boxMesh(a, b, c, offset);
}

// Icosphere of radius r: 20 * 4^level triangles, vertices on the sphere.
Mesh icosphere(int level, double r) { return clumpkit::test::icosphereMesh(level, r); }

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
