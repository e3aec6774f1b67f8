// SPDX-License-Identifier: GPL-3.0-or-later
// Impacts at the edges: a fast impact with the automatic step does not tunnel, the same scene shifted
// 1 km from the origin moves the same, and stiffness at the time-step limit is stable below it only.
#include <gtest/gtest.h>

#include <clumpkit/dem/world.hpp>

#include <cmath>

#include <algorithm>

namespace dem = clumpkit::dem;
using dem::Vec3;

TEST(FastImpact, AutoStepDoesNotTunnel) {
  // Two 1 mm spheres closing at 60 m/s: with the automatic step each step moves them ~0.2 r, far more
  // than the skin; the overlap peaks near 0.4 r (physics, not tunnelling) and they bounce back.
  dem::WorldDef def;
  def.gravity = Vec3::Zero();
  dem::World world(def);
  dem::MaterialDef mat;
  mat.normal_stiffness = 1e5;
  mat.restitution = 0.8;
  mat.friction = 0.0;
  world.addMaterial(mat);
  dem::ClumpShapeDef s;
  s.spheres.push_back({Vec3::Zero(), 1e-3});
  world.addShape(s);
  dem::ClumpDef a;
  a.position = Vec3(-0.01, 0, 0);
  a.velocity = Vec3(30, 0, 0);
  world.addClump(a);
  a.position = Vec3(0.01, 0, 0);
  a.velocity = Vec3(-30, 0, 0);
  world.addClump(a);
  dem::WallDef disk;  // a thin disk the rebounding sphere 1 is thrown at
  disk.type = dem::WallType::Disk;
  disk.point = Vec3(0.02, 0, 0);
  disk.normal = -Vec3::UnitX();
  disk.radius = 0.01;
  world.addWall(disk);
  double worst = 0.0;
  for (int s = 0; s < 4000; ++s) worst = std::max(worst, world.step().max_overlap_ratio);
  EXPECT_LT(world.position(0).x(), -0.01);  // bounced back, did not pass through
  EXPECT_LT(world.position(1).x(), 0.02);   // stopped by the disk too
  EXPECT_LT(world.velocity(1).x(), 0.0);
  EXPECT_GT(worst, 0.1);
  EXPECT_LT(worst, 0.6);
  EXPECT_NEAR(-world.velocity(0).x(), 0.8 * 30, 0.03 * 0.8 * 30);
}

namespace {

/// Two clumps with spin dropped onto a plane with friction; they bounce, slide and hit each other.
dem::World shiftedScene(const Vec3& offset) {
  dem::WorldDef def;
  def.time_step = 1e-5;
  dem::World w(def);
  dem::MaterialDef mat;
  mat.normal_stiffness = 1e5;
  mat.tangential_stiffness = 5e4;
  mat.friction = 0.4;
  mat.restitution = 0.6;
  w.addMaterial(mat);
  dem::ClumpShapeDef shape;
  shape.spheres = {{Vec3(0, 0, 0), 3e-3}, {Vec3(3e-3, 1e-3, 0), 2.5e-3}, {Vec3(-2e-3, 2e-3, 1e-3), 2e-3}};
  w.addShape(shape);
  dem::ClumpDef a;
  a.position = offset + Vec3(0, 0, 0.01);
  a.velocity = Vec3(0.3, 0, -0.5);
  a.angular_velocity = Vec3(10, -30, 5);
  a.orientation = dem::Quat(Eigen::AngleAxisd(0.5, Vec3(1, 2, 3).normalized()));
  w.addClump(a);
  a.position = offset + Vec3(0.02, 0.001, 0.012);
  a.velocity = Vec3(-0.4, 0, -0.2);
  a.angular_velocity = Vec3(-20, 5, 15);
  w.addClump(a);
  dem::WallDef floor;
  floor.point = offset;
  w.addWall(floor);
  return w;
}

}  // namespace

TEST(FarFromOrigin, SceneShiftedOneKilometreMovesTheSame) {
  const Vec3 offset(1000.0, -1000.0, 1000.0);
  auto near = shiftedScene(Vec3::Zero());
  auto far = shiftedScene(offset);
  int contacts = 0, clump_contacts = 0;
  for (int s = 0; s < 6000; ++s) {
    contacts += near.step().contacts;
    far.step();
    for (const auto& c : near.contacts()) clump_contacts += c.b >= 0;
  }
  EXPECT_GT(contacts, 40);  // contact-steps: bounces on the floor
  EXPECT_GT(clump_contacts, 0);
  double dx = 0.0, dv = 0.0, dq = 0.0;
  for (int c = 0; c < near.numClumps(); ++c) {
    dx = std::max(dx, (far.position(c) - offset - near.position(c)).norm());
    dv = std::max(dv, (far.velocity(c) - near.velocity(c)).norm());
    dq = std::max(dq, far.orientation(c).angularDistance(near.orientation(c)));
  }
  // Round-off at 1 km is ~1e-13 m per operation (positions are stored absolutely); contacts amplify it
  // only mildly here.
  EXPECT_LT(dx, 1e-9);
  EXPECT_LT(dv, 1e-6);
  EXPECT_LT(dq, 1e-6);
}

namespace {

/// Largest height reached by a sphere resting on a stiff plane, run at a given fraction of 2 sqrt(m/k).
double restingAmplitude(double fraction) {
  dem::WorldDef def;
  dem::World world(def);
  dem::MaterialDef mat;
  mat.normal_stiffness = 1e6;
  mat.restitution = 1.0;
  mat.friction = 0.0;
  world.addMaterial(mat);
  dem::ClumpShapeDef s;
  s.spheres.push_back({Vec3::Zero(), 0.01});
  world.addShape(s);
  dem::WallDef floor;
  world.addWall(floor);
  const double m = 2650 * 4.0 / 3.0 * 3.14159265358979323846 * 1e-6;
  dem::ClumpDef c;
  c.position = Vec3(0, 0, 0.01 - 1.2 * m * 9.81 / 1e6);  // slightly compressed: it oscillates
  world.addClump(c);
  (void)world.timeStep();
  dem::WorldDef fixed;
  fixed.time_step = fraction * 2.0 * std::sqrt(m / 1e6);
  dem::World w2(fixed);
  w2.addMaterial(mat);
  w2.addShape(s);
  w2.addWall(floor);
  w2.addClump(c);
  EXPECT_LE(w2.stableTimeStep(), 2.0 * std::sqrt(m / 1e6) * (1 + 1e-12));  // the estimate is conservative
  double top = 0.0;
  for (int k = 0; k < 5000; ++k) {
    const auto st = w2.step();
    if (st.non_finite) return 1e300;
    top = std::max(top, w2.position(0).z());
  }
  return top;
}

}  // namespace

TEST(TimeStepLimit, StableJustBelowCriticalUnstableJustAbove) {
  EXPECT_LT(restingAmplitude(0.95), 0.0101);  // bounded oscillation about the rest height
  EXPECT_GT(restingAmplitude(1.05), 0.02);    // energy grows until it bounces off
}
