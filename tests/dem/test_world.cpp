// SPDX-License-Identifier: GPL-3.0-or-later
// World set-up: validation, mass properties of sphere unions, frames (template vs principal), free
// fall, and failure flags.
#include <gtest/gtest.h>

#include <clumpkit/dem/world.hpp>

#include <chrono>
#include <cmath>
#include <limits>

namespace dem = clumpkit::dem;
using dem::Mat3;
using dem::Quat;
using dem::Vec3;

namespace {

constexpr double kPi = 3.14159265358979323846;

/// Volume and inertia of the union of two equal spheres (centres at x = -d/2, +d/2) by Simpson's rule on
/// the disc slices of radius rho(x) = max of the two: an independent reference.
void lensReference(double r, double d, double* volume, double* axial, double* transverse) {
  const int n = 200000;
  const double a = -d / 2 - r, b = d / 2 + r, h = (b - a) / n;
  double v = 0, ix = 0, iy = 0;
  for (int k = 0; k <= n; ++k) {
    const double x = a + k * h;
    const double w = (k == 0 || k == n) ? 1 : (k % 2 ? 4 : 2);
    const double r1 = r * r - (x + d / 2) * (x + d / 2), r2 = r * r - (x - d / 2) * (x - d / 2);
    const double rho2 = std::max({0.0, r1, r2});
    v += w * kPi * rho2;
    ix += w * kPi * rho2 * rho2 / 2;
    iy += w * (kPi * rho2 * rho2 / 4 + kPi * rho2 * x * x);
  }
  *volume = v * h / 3;
  *axial = ix * h / 3;
  *transverse = iy * h / 3;
}

dem::World simpleWorld(double dt = 1e-4, Vec3 g = Vec3(0, 0, -9.81)) {
  dem::WorldDef def;
  def.time_step = dt;
  def.gravity = g;
  return dem::World(def);
}

}  // namespace

TEST(MassProperties, SingleSphereIsExact) {
  dem::World world = simpleWorld();
  dem::MaterialDef mat;
  mat.density = 2000;
  world.addMaterial(mat);
  dem::ClumpShapeDef shape;
  shape.spheres.push_back({Vec3(0.1, 0.2, 0.3), 0.05});
  world.addShape(shape);
  dem::ClumpDef c;
  world.addClump(c);
  const double m = 2000 * 4.0 / 3.0 * kPi * std::pow(0.05, 3);
  EXPECT_NEAR(world.mass(0), m, 1e-15 * m);
  const Vec3 moments = world.principalMoments(0);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(moments(k), 0.4 * m * 0.05 * 0.05, 1e-15 * m * 0.05 * 0.05);
  // The clump position is the centre of mass: the sphere sits there.
  EXPECT_LT((world.spherePosition(0) - Vec3::Zero()).norm(), 1e-15);
}

TEST(MassProperties, TwoSphereLensMatchesClosedForm) {
  const double r = 1.0, d = 1.2;
  dem::World world = simpleWorld();
  dem::MaterialDef mat;
  mat.density = 1.0;
  world.addMaterial(mat);
  dem::ClumpShapeDef shape;
  shape.spheres.push_back({Vec3(-d / 2, 0, 0), r});
  shape.spheres.push_back({Vec3(d / 2, 0, 0), r});
  const auto t0 = std::chrono::steady_clock::now();
  world.addShape(shape);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  world.addClump({});
  const double v_exact = 2 * 4.0 / 3.0 * kPi - kPi * (4 * r + d) * (2 * r - d) * (2 * r - d) / 12;
  double v_ref, ix, iy;
  lensReference(r, d, &v_ref, &ix, &iy);
  EXPECT_NEAR(v_ref, v_exact, 1e-9 * v_exact);  // the reference agrees with the lens formula
  EXPECT_NEAR(world.mass(0), v_exact, 1e-3 * v_exact);
  const Vec3 moments = world.principalMoments(0);  // ascending: axial first
  EXPECT_NEAR(moments(0), ix, 1e-3 * ix);
  EXPECT_NEAR(moments(1), iy, 1e-3 * iy);
  EXPECT_NEAR(moments(2), iy, 1e-3 * iy);
  EXPECT_LT(seconds, 2.0);
}

TEST(MassProperties, DisjointSpheresAreExactSums) {
  dem::World world = simpleWorld();
  world.addMaterial({});
  dem::ClumpShapeDef shape;
  shape.spheres.push_back({Vec3(0, 0, 0), 0.01});
  shape.spheres.push_back({Vec3(0.05, 0, 0), 0.02});
  world.addShape(shape);
  world.addClump({});
  const double m1 = 2650 * 4.0 / 3.0 * kPi * 1e-6, m2 = 8 * m1;
  EXPECT_NEAR(world.mass(0), m1 + m2, 1e-14);
  const double xc = m2 * 0.05 / (m1 + m2);
  const double transverse = 0.4 * m1 * 1e-4 + 0.4 * m2 * 4e-4 + m1 * xc * xc + m2 * (0.05 - xc) * (0.05 - xc);
  EXPECT_NEAR(world.principalMoments(0)(2), transverse, 1e-12 * transverse);
  EXPECT_NEAR(world.principalMoments(0)(0), 0.4 * m1 * 1e-4 + 0.4 * m2 * 4e-4, 1e-12 * transverse);
}

TEST(Frames, OrientationReportsTemplateToWorld) {
  // Inertia given in a template frame where the principal axes are rotated: the world must still report
  // the user's template orientation, and member spheres sit where the template says.
  const Quat tilt(Eigen::AngleAxisd(0.7, Vec3(1, 1, 0).normalized()));
  const Mat3 principal = Vec3(1e-6, 2e-6, 2.5e-6).asDiagonal();
  dem::World world = simpleWorld(1e-4, Vec3::Zero());
  world.addMaterial({});
  dem::ClumpShapeDef shape;
  shape.spheres = {{Vec3(0.01, 0.0, 0.0), 0.004}, {Vec3(-0.01, 0.002, 0.001), 0.005}};
  shape.mass = 0.01;
  shape.centroid = Vec3(0.001, 0.0005, 0.0);
  shape.inertia = tilt.toRotationMatrix() * principal * tilt.toRotationMatrix().transpose();
  world.addShape(shape);
  dem::ClumpDef c;
  c.position = Vec3(1, 2, 3);
  c.orientation = Quat(Eigen::AngleAxisd(0.4, Vec3::UnitZ()));
  c.angular_velocity = Vec3(0.3, -0.2, 0.1);
  world.addClump(c);
  EXPECT_LT(std::abs(world.orientation(0).angularDistance(c.orientation)), 1e-12);
  for (int s = 0; s < 2; ++s) {
    const Vec3 expected = c.position + c.orientation * (shape.spheres[s].center - shape.centroid);
    EXPECT_LT((world.spherePosition(s) - expected).norm(), 1e-15);
    EXPECT_EQ(world.sphereClump(s), 0);
    EXPECT_EQ(world.sphereRadius(s), shape.spheres[s].radius);
  }
  EXPECT_LT((world.angularVelocity(0) - c.angular_velocity).norm(), 1e-12);
  EXPECT_LT((world.principalMoments(0) - Vec3(1e-6, 2e-6, 2.5e-6)).norm(), 1e-18);
  // L = R I R^T w in the world frame.
  const Mat3 r = c.orientation.toRotationMatrix();
  EXPECT_LT((world.angularMomentum(0) - r * shape.inertia * r.transpose() * c.angular_velocity).norm(),
            1e-18);
}

TEST(Validation, BadDefinitionsSayWhatIsWrong) {
  dem::World world = simpleWorld();
  dem::MaterialDef bad;
  bad.normal_stiffness = -1;
  try {
    world.addMaterial(bad);
    FAIL() << "no error";
  } catch (const dem::Error& e) {
    EXPECT_NE(std::string(e.what()).find("normal_stiffness"), std::string::npos) << e.what();
  }
  bad = {};
  bad.restitution = 0.0;
  EXPECT_THROW(world.addMaterial(bad), dem::Error);
  world.addMaterial({});
  dem::MaterialDef hertz;
  hertz.contact = dem::ContactLaw::Hertz;
  EXPECT_THROW(world.addMaterial(hertz), dem::Error);  // one law per scene

  dem::ClumpShapeDef shape;
  EXPECT_THROW(world.addShape(shape), dem::Error);
  shape.spheres.push_back({Vec3::Zero(), -0.1});
  try {
    world.addShape(shape);
    FAIL() << "no error";
  } catch (const dem::Error& e) {
    EXPECT_NE(std::string(e.what()).find("spheres[0].radius"), std::string::npos) << e.what();
  }
  shape.spheres[0].radius = 0.1;
  shape.mass = 1.0;  // mass without inertia
  EXPECT_THROW(world.addShape(shape), dem::Error);
  shape.mass = 0.0;
  world.addShape(shape);

  dem::ClumpDef c;
  c.shape = 3;
  EXPECT_THROW(world.addClump(c), dem::Error);
  c.shape = 0;
  c.orientation = Quat(0, 0, 0, 0);
  EXPECT_THROW(world.addClump(c), dem::Error);
  dem::WallDef w;
  w.type = dem::WallType::Cylinder;
  EXPECT_THROW(world.addWall(w), dem::Error);  // no radius
  w.normal = Vec3::Zero();
  w.radius = 1;
  EXPECT_THROW(world.addWall(w), dem::Error);
  EXPECT_THROW(world.position(0), dem::Error);
  dem::WorldDef def;
  def.threads = 0;
  EXPECT_THROW(dem::World{def}, dem::Error);
}

TEST(FreeMotion, FreeFallIsExactAndRestingClumpNeverMoves) {
  dem::World world = simpleWorld(1e-3);
  world.addMaterial({});
  dem::ClumpShapeDef shape;
  shape.spheres = {{Vec3(0, 0, 0), 0.01}, {Vec3(0.012, 0, 0), 0.008}, {Vec3(0, 0.01, 0.004), 0.006}};
  world.addShape(shape);
  dem::ClumpDef c;
  c.position = Vec3(0, 0, 1);
  c.orientation = Quat(Eigen::AngleAxisd(1.0, Vec3(0.3, 0.5, 0.8).normalized()));
  world.addClump(c);
  for (int i = 0; i < 300; ++i) world.step();
  const double t = world.time();
  EXPECT_NEAR(world.position(0).z(), 1.0 - 0.5 * 9.81 * t * t, 1e-12);
  EXPECT_LT(world.orientation(0).angularDistance(c.orientation), 1e-14);

  dem::World still = simpleWorld(1e-3, Vec3::Zero());
  still.addMaterial({});
  still.addShape(shape);
  still.addClump(c);
  const Vec3 x0 = still.spherePosition(2);
  for (int i = 0; i < 1000; ++i) still.step();
  EXPECT_EQ(still.position(0), c.position);
  EXPECT_EQ(still.spherePosition(2), x0);
  EXPECT_EQ(still.velocity(0), Vec3::Zero());
}

TEST(Failures, NonFiniteAndExcessiveOverlapAreFlaggedNotThrown) {
  // A sphere squeezed between two stiff planes with a step 300x the stability limit: the oscillation
  // grows without bound. step() flags the overlap and then the non-finite state, and never throws.
  dem::World world = simpleWorld(1e-3, Vec3::Zero());
  dem::MaterialDef mat;
  mat.normal_stiffness = 1e9;
  mat.restitution = 1.0;
  mat.friction = 0.0;
  world.addMaterial(mat);
  dem::ClumpShapeDef shape;
  shape.spheres.push_back({Vec3::Zero(), 0.01});
  world.addShape(shape);
  dem::ClumpDef a;
  a.position = Vec3(0, 0, 0.0098);
  world.addClump(a);
  dem::WallDef floor, lid;
  lid.point = Vec3(0, 0, 0.0195);
  lid.normal = -Vec3::UnitZ();
  world.addWall(floor);
  world.addWall(lid);
  EXPECT_GT(world.timeStep(), 100 * world.stableTimeStep());
  bool overlap = false, nonfinite = false;
  int bad = -1;
  for (int i = 0; i < 400 && !nonfinite; ++i) {
    dem::StepStats st;
    EXPECT_NO_THROW(st = world.step());
    overlap |= st.excessive_overlap;
    if (st.non_finite) {
      nonfinite = true;
      bad = st.bad_clump;
    }
  }
  EXPECT_TRUE(overlap);
  EXPECT_TRUE(nonfinite);
  EXPECT_EQ(bad, 0);
  EXPECT_NO_THROW(world.step());  // still no throw on a broken state
}

TEST(Failures, InitialOverlapBeyondLimitIsReported) {
  dem::World world = simpleWorld(1e-5, Vec3::Zero());
  world.addMaterial({});
  dem::ClumpShapeDef small, big;
  small.spheres.push_back({Vec3::Zero(), 0.01});
  big.spheres.push_back({Vec3::Zero(), 0.02});
  world.addShape(small);
  world.addShape(big);
  dem::ClumpDef a;
  a.shape = 1;
  world.addClump(a);
  a.shape = 0;
  a.position = Vec3(0.024, 0, 0);  // overlap 0.006 = 0.6 x the smaller radius
  world.addClump(a);
  const auto st = world.step();
  EXPECT_TRUE(st.excessive_overlap);
  EXPECT_NEAR(st.max_overlap_ratio, 0.6, 0.01);
  EXPECT_EQ(st.bad_clump, 1);  // the smaller sphere's clump
}

TEST(TimeStep, AutoStepIsSafetyTimesCritical) {
  dem::WorldDef def;
  def.time_step = 0.0;
  def.time_step_safety = 0.2;
  dem::World world(def);
  dem::MaterialDef mat;
  mat.normal_stiffness = 1e6;
  mat.tangential_stiffness = 1e6;
  mat.restitution = 1.0;
  world.addMaterial(mat);
  dem::ClumpShapeDef shape;
  shape.spheres.push_back({Vec3::Zero(), 0.01});
  world.addShape(shape);
  world.addClump({});
  const double m = world.mass(0);
  // One sphere: translational 2 sqrt(m/k), rotational 2 sqrt(0.4 m r^2 / (k r^2)).
  EXPECT_NEAR(world.stableTimeStep(), 2 * std::sqrt(0.4 * m / 1e6), 1e-15);
  EXPECT_NEAR(world.timeStep(), 0.2 * world.stableTimeStep(), 1e-18);
  world.step();
  EXPECT_NEAR(world.timeStep(), 0.2 * world.stableTimeStep(), 1e-18);
}
