// SPDX-License-Identifier: GPL-3.0-or-later
// The yardstick against closed forms: union mass properties of one, two overlapping and two disjoint
// spheres; a cube's inscribed sphere (volume ratio and IoU pi/6, Hausdorff at the corners); far origins.
#include "clumpkit/clump/metrics.hpp"

#include "clump/test_shapes.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>

using clumpkit::clump::computeMassProperties;
using clumpkit::clump::MassProperties;
using clumpkit::clump::measure;
using clumpkit::clump::Metrics;
using clumpkit::clump::Sphere;
using clumpkit::clump::Spheres;
using clumpkit::clump::unionMassProperties;

namespace {

// Integral over u in [a, b] of a polynomial given by ascending coefficients.
double integratePolynomial(const std::vector<double>& c, double a, double b) {
  double sum = 0;
  for (size_t k = 0; k < c.size(); ++k) sum += c[k] * (std::pow(b, k + 1) - std::pow(a, k + 1)) / (k + 1);
  return sum;
}

// Two equal spheres of radius r with centres d apart on the x axis, about their midpoint: closed form
// volume, axial moment and transverse moment (per unit density) of the union, a solid of revolution whose
// profile on x < 0 is the left sphere's: rho^2 = r^2 - u^2 with u = x + d/2, u in [-r, d/2].
struct LensUnion {
  double volume, axial, transverse;
};
LensUnion twoSphereUnion(double r, double d) {
  const double a = -r, b = d / 2, s = d / 2;                              // x = u - s
  const std::vector<double> rho2 = {r * r, 0, -1};                        // r^2 - u^2
  const std::vector<double> rho4 = {r * r * r * r, 0, -2 * r * r, 0, 1};  // (r^2 - u^2)^2
  // (u - s)^2 (r^2 - u^2) = (u^2 - 2su + s^2)(r^2 - u^2)
  const std::vector<double> x2rho2 = {s * s * r * r, -2 * s * r * r, r * r - s * s, 2 * s, -1};
  const double half_volume = M_PI * integratePolynomial(rho2, a, b);
  const double half_axial = 0.5 * M_PI * integratePolynomial(rho4, a, b);
  const double half_x2 = M_PI * integratePolynomial(x2rho2, a, b);
  return {2 * half_volume, 2 * half_axial, 2 * (0.5 * half_axial + half_x2)};
}

double sphereVolume(double r) { return 4.0 / 3.0 * M_PI * r * r * r; }

}  // namespace

TEST(UnionMassProperties, SingleSphereMatchesClosedForm) {
  const double r = 1.7;
  const MassProperties mp = unionMassProperties({Sphere{Eigen::Vector3d(3, -2, 5), r}});
  const double v = sphereVolume(r);
  EXPECT_NEAR(mp.volume / v, 1.0, 3e-4);
  EXPECT_NEAR((mp.centroid - Eigen::Vector3d(3, -2, 5)).norm(), 0.0, 1e-6);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(mp.principal_moments[k] / (0.4 * v * r * r), 1.0, 1e-3);
  // The midpoint rule across the lines converges: a finer grid is closer.
  const MassProperties fine = unionMassProperties({Sphere{Eigen::Vector3d(3, -2, 5), r}}, 512);
  EXPECT_LT(std::abs(fine.volume / v - 1.0), std::abs(mp.volume / v - 1.0));
  EXPECT_NEAR(fine.volume / v, 1.0, 3e-5);
}

TEST(UnionMassProperties, TwoOverlappingEqualSpheresMatchTheLensClosedForm) {
  const double r = 1.0;
  for (double d : {0.3, 1.0, 1.6}) {
    const LensUnion exact = twoSphereUnion(r, d);
    // Sanity of the closed form itself: volume = 2 spheres - lens, lens = pi (4r + d)(2r - d)^2 / 12.
    ASSERT_NEAR(exact.volume, 2 * sphereVolume(r) - M_PI * (4 * r + d) * (2 * r - d) * (2 * r - d) / 12,
                1e-12);
    // Placed far from the origin along a skew axis, so frame and precision are exercised too.
    const Eigen::Vector3d axis = Eigen::Vector3d(1, 2, -0.5).normalized();
    const Eigen::Vector3d mid(412.5, -307.25, 150.0);
    const Spheres spheres = {{mid - 0.5 * d * axis, r}, {mid + 0.5 * d * axis, r}};
    const MassProperties mp = unionMassProperties(spheres);
    EXPECT_NEAR(mp.volume / exact.volume, 1.0, 1e-3) << "d = " << d;
    EXPECT_NEAR((mp.centroid - mid).norm(), 0.0, 1e-3 * r);
    // Smallest principal moment is the axial one, about the line of centres.
    EXPECT_NEAR(mp.principal_moments[0] / exact.axial, 1.0, 1e-3) << "d = " << d;
    EXPECT_NEAR(mp.principal_moments[1] / exact.transverse, 1.0, 1e-3) << "d = " << d;
    EXPECT_NEAR(mp.principal_moments[2] / exact.transverse, 1.0, 1e-3) << "d = " << d;
    EXPECT_GT(std::abs(mp.principal_axes.col(0).dot(axis)), std::cos(0.5 * M_PI / 180));
  }
}

TEST(UnionMassProperties, DisjointSpheresAddUp) {
  const Spheres spheres = {{Eigen::Vector3d(0, 0, 0), 1.0}, {Eigen::Vector3d(4, 1, 0), 0.5}};
  const MassProperties mp = unionMassProperties(spheres);
  const double v1 = sphereVolume(1.0), v2 = sphereVolume(0.5);
  EXPECT_NEAR(mp.volume / (v1 + v2), 1.0, 1e-3);
  const Eigen::Vector3d c = (v1 * spheres[0].center + v2 * spheres[1].center) / (v1 + v2);
  EXPECT_NEAR((mp.centroid - c).norm(), 0.0, 1e-3);
  // Parallel axis theorem: each sphere's own 2/5 m r^2 plus m (|d|^2 I - d d^T).
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();
  for (int s = 0; s < 2; ++s) {
    const double v = s == 0 ? v1 : v2, r = spheres[static_cast<size_t>(s)].radius;
    const Eigen::Vector3d d = spheres[static_cast<size_t>(s)].center - c;
    inertia += 0.4 * v * r * r * Eigen::Matrix3d::Identity() +
               v * (d.squaredNorm() * Eigen::Matrix3d::Identity() - d * d.transpose());
  }
  EXPECT_LT((mp.inertia - inertia).norm() / inertia.norm(), 1e-3);
}

TEST(UnionMassProperties, EmptyClumpHasNoVolume) { EXPECT_EQ(unionMassProperties({}).volume, 0.0); }

TEST(Measure, CubeWithItsInscribedSphere) {
  const double a = 2.0;
  for (const Eigen::Vector3d& offset : {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(500.0, -320.0, 811.0)}) {
    const auto cube = clumpkit::test::boxMesh(a, a, a, offset);
    const MassProperties mp = computeMassProperties(cube);
    const Spheres one = {{offset + Eigen::Vector3d::Constant(a / 2), a / 2}};
    const Metrics m = measure(cube, mp, one);
    EXPECT_NEAR(m.volume_ratio, M_PI / 6, 1e-3);
    EXPECT_NEAR(m.iou, M_PI / 6, 2e-3);  // the sphere lies inside: IoU = V_sphere / V_cube
    // The farthest mesh points are the corners, (sqrt 3 - 1) a / 2 from the sphere.
    EXPECT_NEAR(m.hausdorff / ((std::sqrt(3.0) - 1) * a / 2), 1.0, 0.03);
    EXPECT_GT(m.mean_distance, 0.0);
    EXPECT_LT(m.mean_distance, m.hausdorff);
    // Sphere a^5 pi / 60 against cube a^5 / 6.
    EXPECT_NEAR(m.inertia_error, 1 - M_PI / 10, 2e-3);
    EXPECT_DOUBLE_EQ(m.min_radius, a / 2);
    EXPECT_EQ(m.n_spheres, 1);
    EXPECT_DOUBLE_EQ(m.d_eq, mp.d_eq);
  }
}

TEST(Measure, SphereMeshAgainstItsOwnSphere) {
  // A fine icosphere against the exact sphere: IoU ~1, distances at the level of the facets.
  const double r = 3.0;
  const auto mesh =
      clumpkit::test::ellipsoidMesh(5, Eigen::Vector3d::Constant(r), Eigen::Vector3d(10, 20, 30));
  const MassProperties mp = computeMassProperties(mesh);
  const Metrics m = measure(mesh, mp, {{Eigen::Vector3d(10, 20, 30), r}});
  EXPECT_GT(m.iou, 0.995);
  EXPECT_LT(m.hausdorff, 2e-3 * r);  // chord sagitta of a level-5 icosphere is ~1.2e-3 r
  EXPECT_LT(m.inertia_error, 5e-3);
  EXPECT_NEAR(m.volume_ratio, 1.0, 3e-3);
}

TEST(Measure, ProtrudingAndOverlappingSpheres) {
  // Box 2 x 1 x 1 with two spheres of radius 0.6 at the centres of its two unit cubes: they protrude
  // through the long faces and overlap across the middle, so both the outside part and the overlap count.
  const auto box = clumpkit::test::boxMesh(2, 1, 1);
  const MassProperties mp = computeMassProperties(box);
  const Spheres spheres = {{Eigen::Vector3d(0.5, 0.5, 0.5), 0.6}, {Eigen::Vector3d(1.5, 0.5, 0.5), 0.6}};
  const Metrics m = measure(box, mp, spheres);
  // Independent reference: a brute-force midpoint count on a fine grid aligned with the box faces.
  const int n = 120;
  const double h = 1.0 / n;
  long inter = 0, uni = 0;
  const int pad = 2 * n / 5;  // 0.2 on each side
  for (int i = 0; i < 2 * n + pad; ++i)
    for (int j = 0; j < n + pad; ++j)
      for (int k = 0; k < n + pad; ++k) {
        const Eigen::Vector3d p =
            Eigen::Vector3d(i + 0.5, j + 0.5, k + 0.5) * h - Eigen::Vector3d::Constant(0.2);
        const bool in_box = p.x() > 0 && p.x() < 2 && p.y() > 0 && p.y() < 1 && p.z() > 0 && p.z() < 1;
        const bool in_union = (p - spheres[0].center).norm() < 0.6 || (p - spheres[1].center).norm() < 0.6;
        inter += in_box && in_union;
        uni += in_box || in_union;
      }
  EXPECT_NEAR(m.iou, static_cast<double>(inter) / static_cast<double>(uni), 2e-3);
}

TEST(Measure, IsDeterministic) {
  const auto mesh = clumpkit::test::ellipsoidMesh(3, Eigen::Vector3d(2, 1, 0.7));
  const MassProperties mp = computeMassProperties(mesh);
  const Spheres spheres = {{Eigen::Vector3d(-1, 0, 0), 0.7}, {Eigen::Vector3d(0.8, 0.1, 0), 0.8}};
  const Metrics a = measure(mesh, mp, spheres), b = measure(mesh, mp, spheres);
  EXPECT_EQ(a.iou, b.iou);
  EXPECT_EQ(a.hausdorff, b.hausdorff);
  EXPECT_EQ(a.mean_distance, b.mean_distance);
  // A different yardstick grid gives nearly the same answer (no grid bias at this resolution).
  clumpkit::clump::MeasureOptions other;
  other.seed = 99;
  other.grid = 128;
  const Metrics c = measure(mesh, mp, spheres, other);
  EXPECT_NEAR(a.iou, c.iou, 3e-3);
  EXPECT_NEAR(a.hausdorff, c.hausdorff, 0.02 * a.hausdorff);
}
