// SPDX-License-Identifier: GPL-3.0-or-later
// Generators: determinism for a seed and across thread counts, targets met (and measured independently),
// the cap reported, each method's own analytic behaviour, and the default cover beating EDT at equal N.
#include "clumpkit/clump/generate.hpp"
#include "clumpkit/clump/stones.hpp"

#include "clump/test_shapes.hpp"
#include "support.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>

namespace cc = clumpkit::clump;
using cc::GenerateOptions;
using cc::GenerateResult;
using cc::Method;

namespace {

struct Shape {
  const char* name;
  cc::Mesh mesh;
  cc::MassProperties mass;
};

Shape makeShape(const char* name, cc::Mesh mesh) {
  cc::MassProperties mass = cc::computeMassProperties(mesh);
  return {name, std::move(mesh), mass};
}

cc::Mesh stone(cc::StoneKind kind, std::uint64_t seed) {
  cc::StoneOptions o;
  o.kind = kind;
  o.seed = seed;
  o.subdivisions = 4;
  return cc::makeStone(o);
}

const std::vector<Shape>& testShapes() {
  static const std::vector<Shape> shapes = [] {
    std::vector<Shape> s;
    s.push_back(makeShape("cube", clumpkit::test::boxMesh(2, 2, 2, Eigen::Vector3d(100, 200, -50))));
    s.push_back(makeShape("ellipsoid", clumpkit::test::ellipsoidMesh(4, Eigen::Vector3d(2, 1, 0.7))));
    s.push_back(makeShape("crushed", stone(cc::StoneKind::Crushed, 3)));
    s.push_back(makeShape("flat", stone(cc::StoneKind::Flat, 4)));
    return s;
  }();
  return shapes;
}

// |mesh xor union| / |mesh| from IoU and the volume ratio: I = IoU (V_m + V_u) / (1 + IoU).
double symmetricDifference(const cc::Metrics& m) { return (1 + m.volume_ratio) * (1 - m.iou) / (1 + m.iou); }

GenerateResult exactlyN(const Shape& shape, Method method, int n, std::uint64_t seed = 1) {
  GenerateOptions o;
  o.method = method;
  o.max_spheres = n;
  o.target_iou = 0.999;  // out of reach: the search ends at the cap
  o.seed = seed;
  return cc::generate(shape.mesh, shape.mass, o);
}

void expectSameSpheres(const cc::Spheres& a, const cc::Spheres& b) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].center, b[i].center) << "sphere " << i;
    EXPECT_EQ(a[i].radius, b[i].radius) << "sphere " << i;
  }
}

}  // namespace

TEST(GenerateNames, RoundTripAndUnknown) {
  for (Method m : {Method::Cover, Method::Edt, Method::Ferellec, Method::Favier})
    EXPECT_EQ(cc::methodFromName(cc::methodName(m)), m);
  EXPECT_EQ(std::string(cc::methodName(Method::Cover)), "default");
  EXPECT_THROW(cc::methodFromName("bubble"), cc::Error);
}

TEST(GenerateOptionsCheck, BadValuesAreRefused) {
  const Shape& s = testShapes()[1];
  auto attempt = [&](auto change) {
    GenerateOptions o;
    change(o);
    return [=] { cc::generate(s.mesh, s.mass, o); };
  };
  EXPECT_THROW(attempt([](GenerateOptions& o) { o.target_iou = 1.5; })(), cc::Error);
  EXPECT_THROW(attempt([](GenerateOptions& o) { o.target_hausdorff = -0.1; })(), cc::Error);
  EXPECT_THROW(attempt([](GenerateOptions& o) { o.max_spheres = -3; })(), cc::Error);
  EXPECT_THROW(attempt([](GenerateOptions& o) { o.edt_overlap = 1.0; })(), cc::Error);
}

TEST(Generate, EveryMethodIsDeterministicForASeedAndAcrossThreads) {
  const Shape& s = testShapes()[2];
  for (Method m : {Method::Cover, Method::Edt, Method::Ferellec, Method::Favier}) {
    GenerateOptions o;
    o.method = m;
    o.max_spheres = 16;
    o.target_iou = 0.93;
    o.seed = 7;
    o.threads = 1;
    const GenerateResult a = cc::generate(s.mesh, s.mass, o);
    o.threads = 2;
    const GenerateResult b = cc::generate(s.mesh, s.mass, o);
    SCOPED_TRACE(cc::methodName(m));
    ASSERT_FALSE(a.spheres.empty());
    expectSameSpheres(a.spheres, b.spheres);
    EXPECT_EQ(a.metrics.iou, b.metrics.iou);
    EXPECT_EQ(a.metrics.hausdorff, b.metrics.hausdorff);
  }
}

TEST(Generate, CoverMeetsIouTargetWithFewSpheresAndMeasureAgrees) {
  for (const Shape& s : testShapes()) {
    SCOPED_TRACE(s.name);
    GenerateOptions o;
    o.target_iou = 0.9;
    o.max_spheres = 40;
    const GenerateResult r = cc::generate(s.mesh, s.mass, o);
    EXPECT_FALSE(r.reached_max_spheres);
    EXPECT_TRUE(r.warnings.empty());
    EXPECT_GE(r.metrics.iou, 0.9);
    EXPECT_LE(r.spheres.size(), 40u);
    EXPECT_EQ(r.metrics.n_spheres, static_cast<int>(r.spheres.size()));
    EXPECT_GT(r.metrics.seconds, 0.0);
    // The reported metrics are the independent yardstick's: re-measuring gives the same numbers.
    const cc::Metrics again = cc::measure(s.mesh, s.mass, r.spheres);
    EXPECT_DOUBLE_EQ(again.iou, r.metrics.iou);
    // The search screens counts on IoU alone; the clump returned must carry the full measurement.
    EXPECT_DOUBLE_EQ(again.volume_ratio, r.metrics.volume_ratio);
    EXPECT_DOUBLE_EQ(again.hausdorff, r.metrics.hausdorff);
    EXPECT_DOUBLE_EQ(again.mean_distance, r.metrics.mean_distance);
    EXPECT_DOUBLE_EQ(again.inertia_error, r.metrics.inertia_error);
    // Fewest spheres: a clearly smaller clump (10 % fewer) from the same generator misses the target.
    if (r.spheres.size() >= 10) {
      const int fewer = static_cast<int>(r.spheres.size() * 9 / 10);
      const GenerateResult smaller = exactlyN(s, Method::Cover, fewer);
      EXPECT_LT(smaller.metrics.iou, 0.9 + 0.01) << fewer << " spheres";
    }
  }
}

TEST(Generate, HausdorffTargetIsMet) {
  const Shape& s = testShapes()[1];
  GenerateOptions o;
  o.target_hausdorff = 0.05;
  o.max_spheres = 150;
  const GenerateResult r = cc::generate(s.mesh, s.mass, o);
  EXPECT_FALSE(r.reached_max_spheres);
  EXPECT_LE(r.metrics.hausdorff / r.metrics.d_eq, 0.05);
}

TEST(Generate, MinRadiusIsRespected) {
  const Shape& s = testShapes()[2];
  for (Method m : {Method::Cover, Method::Edt, Method::Ferellec, Method::Favier}) {
    GenerateOptions o;
    o.method = m;
    o.max_spheres = 20;
    o.min_radius = 0.08 * s.mass.d_eq;
    const GenerateResult r = cc::generate(s.mesh, s.mass, o);
    for (const cc::Sphere& sp : r.spheres) EXPECT_GE(sp.radius, o.min_radius) << cc::methodName(m);
  }
}

TEST(Generate, CapReachedIsReportedWithTheAchievedValues) {
  const Shape& s = testShapes()[0];
  GenerateOptions o;
  o.method = Method::Favier;
  o.target_iou = 0.95;  // spheres on one axis cannot fill a cube
  o.max_spheres = 5;
  const GenerateResult r = cc::generate(s.mesh, s.mass, o);
  EXPECT_TRUE(r.reached_max_spheres);
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_NE(r.warnings[0].find("IoU"), std::string::npos);
  EXPECT_LE(r.spheres.size(), 5u);
  EXPECT_LT(r.metrics.iou, 0.95);
}

TEST(Generate, EdtFirstSphereIsTheCubesInscribedBall) {
  const Shape& s = testShapes()[0];
  const GenerateResult r = exactlyN(s, Method::Edt, 1);
  ASSERT_EQ(r.spheres.size(), 1u);
  const double voxel = 2.0 / 50;
  EXPECT_NEAR(r.spheres[0].radius, 1.0, voxel);
  EXPECT_LT((r.spheres[0].center - Eigen::Vector3d(101, 201, -49)).norm(), voxel);
  EXPECT_NEAR(r.metrics.volume_ratio, M_PI / 6, 0.05);
}

TEST(Generate, FerellecRadiusIsExactOnAnIcosahedron) {
  // Every vertex of an icosahedron lies on its circumsphere and, by symmetry, its normal is radial, so the
  // closed-form radius |AB|^2 / (2 AB.n) is the circumradius for every B: the first sphere is that sphere.
  const double r = 1.5;
  const Shape s = makeShape("icosahedron", clumpkit::test::ellipsoidMesh(0, Eigen::Vector3d::Constant(r),
                                                                         Eigen::Vector3d(40, -7, 3)));
  const GenerateResult one = exactlyN(s, Method::Ferellec, 1);
  ASSERT_EQ(one.spheres.size(), 1u);
  EXPECT_NEAR(one.spheres[0].radius, r, 1e-9);
  EXPECT_NEAR((one.spheres[0].center - Eigen::Vector3d(40, -7, 3)).norm(), 0.0, 1e-9);
  // The circumsphere contains the icosahedron: IoU is the volume ratio V_ico / V_sphere.
  const double edge = r / std::sin(2 * M_PI / 5);
  const double v_ico = 5.0 * (3 + std::sqrt(5.0)) / 12 * edge * edge * edge;
  EXPECT_NEAR(one.metrics.iou, v_ico / (4.0 / 3.0 * M_PI * r * r * r), 3e-3);
}

TEST(Generate, FavierPutsCentresOnTheLongAxisOfAnElongatedGrain) {
  const Shape s = makeShape(
      "cigar", clumpkit::test::ellipsoidMesh(4, Eigen::Vector3d(3, 1, 0.9), Eigen::Vector3d(5, 5, 5)));
  GenerateOptions o;
  o.method = Method::Favier;
  o.target_iou = 0.85;
  o.max_spheres = 30;
  const GenerateResult r = cc::generate(s.mesh, s.mass, o);
  EXPECT_FALSE(r.reached_max_spheres);
  EXPECT_GE(r.metrics.iou, 0.85);
  for (const cc::Sphere& sp : r.spheres) {
    EXPECT_NEAR(sp.center.y(), 5.0, 1e-6);
    EXPECT_NEAR(sp.center.z(), 5.0, 1e-6);
  }
}

TEST(Generate, CoverBeatsEdtInSymmetricDifferenceAtEqualSphereCount) {
  for (const Shape& s : testShapes()) {
    for (int n : {10, 25}) {
      const GenerateResult cover = exactlyN(s, Method::Cover, n);
      const GenerateResult edt = exactlyN(s, Method::Edt, n);
      SCOPED_TRACE(std::string(s.name) + " N=" + std::to_string(n));
      EXPECT_EQ(cover.spheres.size(), edt.spheres.size());
      EXPECT_LT(symmetricDifference(cover.metrics), symmetricDifference(edt.metrics));
      EXPECT_GT(cover.metrics.iou, edt.metrics.iou);
    }
  }
}

TEST(Generate, RealStoneMeetsTheIssueTargets) {
  CLUMPKIT_REQUIRE_SHARED_MESH("stone_AAA.ply");
  const cc::Mesh mesh = cc::loadMesh((clumpkit::test::sharedMeshes() / "stone_AAA.ply").string());
  const Shape s = makeShape("stone_AAA", mesh);
  GenerateOptions o;
  o.target_iou = 0.9;
  o.max_spheres = 40;
  const GenerateResult r = cc::generate(s.mesh, s.mass, o);
  EXPECT_FALSE(r.reached_max_spheres);
  EXPECT_GE(r.metrics.iou, 0.9);
  const GenerateResult edt = exactlyN(s, Method::Edt, static_cast<int>(r.spheres.size()));
  EXPECT_LT(symmetricDifference(r.metrics), symmetricDifference(edt.metrics));
}
