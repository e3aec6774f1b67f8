// SPDX-License-Identifier: GPL-3.0-or-later
// The gyratory mould's kinematics against their closed form, and a world whose mould follows them as a
// prescribed wall motion.
#include <gtest/gtest.h>

#include <clumpkit/compact/compaction.hpp>
#include <clumpkit/compact/gyratory.hpp>

#include <cmath>

using clumpkit::compact::GyratoryMotion;
namespace dem = clumpkit::dem;
using dem::Vec3;

namespace {

GyratoryMotion superpave() {
  GyratoryMotion g;
  g.angle = 1.16 * M_PI / 180.0;
  g.period = 0.02;
  g.start = 0.3;
  return g;
}

}  // namespace

TEST(GyratoryMotion, TiltEasesInThenPrecessesOnceAPeriod) {
  const GyratoryMotion g = superpave();
  EXPECT_EQ(g.axis(0.1), Vec3(0, 0, 1));  // before the gyrations: upright
  GyratoryMotion sudden = g;
  sudden.ease_periods = 0.0;
  EXPECT_EQ(sudden.axis(0.1), Vec3(0, 0, 1));  // without an ease too
  EXPECT_NEAR(std::acos(sudden.axis(g.start + 1e-9).z()), g.angle, 1e-12);
  // A tenth of a period in: 0.4 of the angle, the axis a tenth of a turn round from +x.
  const Vec3 a = g.axis(g.start + 0.1 * g.period);
  EXPECT_NEAR(std::acos(a.z()), 0.4 * g.angle, 1e-12);
  EXPECT_NEAR(std::atan2(a.y(), a.x()), 0.2 * M_PI, 1e-9);
  for (const double turns : {0.25, 0.6, 3.0, 49.9}) {
    const Vec3 b = g.axis(g.start + turns * g.period);
    EXPECT_NEAR(b.norm(), 1.0, 1e-15);
    EXPECT_NEAR(std::acos(b.z()), g.angle, 1e-9) << turns;
    const double azimuth = std::atan2(b.y(), b.x());
    EXPECT_NEAR(std::remainder(azimuth - 2.0 * M_PI * turns, 2.0 * M_PI), 0.0, 1e-9) << turns;
  }
}

TEST(GyratoryMotion, RatesAreTheDerivativesOfTheAxis) {
  const GyratoryMotion g = superpave();
  // Inside the ease (the tilt still grows) and after it.
  for (const double turns : {0.1, 0.2, 0.7, 12.3}) {
    const double t = g.start + turns * g.period, h = 1e-7 * g.period;
    const Vec3 numeric = (g.axis(t + h) - g.axis(t - h)) / (2.0 * h);
    const Vec3 rate = g.axisRate(t);
    EXPECT_LT((rate - numeric).norm(), 1e-6 * rate.norm()) << turns;
    // The axis turns at 2 pi / period times sin(angle) once eased in.
    if (turns > g.ease_periods) {
      EXPECT_NEAR(rate.norm(), 2.0 * M_PI / g.period * std::sin(g.angle), 1e-12 * rate.norm());
    }
    const Vec3 w = g.angularVelocity(t);
    EXPECT_LT((w.cross(g.axis(t)) - rate).norm(), 1e-12 * rate.norm()) << turns;
    EXPECT_NEAR(w.dot(g.axis(t)), 0.0, 1e-12 * w.norm());
  }
  const dem::WallPose pose = g.mouldPose(g.start + 2.5 * g.period, 0.05);
  EXPECT_EQ(pose.point, Vec3(0, 0, 0.05));
  EXPECT_EQ(pose.normal, g.axis(g.start + 2.5 * g.period));
}

// A frictionless mould that gyrates about a pivot under a lid: the world's mould takes the pose at the end
// of each step (its time), about half the lid's height.
TEST(GyratoryMotion, AWorldsMouldFollowsIt) {
  dem::WorldDef wd;
  wd.gravity = Vec3::Zero();
  wd.time_step = 1e-5;
  dem::World world(wd);
  dem::MaterialDef m;
  m.friction = 0.0;
  const dem::MaterialId mat = world.addMaterial(m);
  dem::ClumpShapeDef shape;
  shape.spheres.push_back({Vec3::Zero(), 0.004});
  const dem::ShapeId ball = world.addShape(shape);
  dem::ClumpDef c;
  c.shape = ball;
  c.material = mat;
  c.position = Vec3(0.0157, 0, 0.004);  // 0.3 mm from the mould, 16 mm below the pivot: the tilt reaches it
  world.addClump(c);
  dem::WallDef lid, mould;
  lid.material = mould.material = mat;
  lid.point = Vec3(0, 0, 0.04);
  lid.normal = -Vec3::UnitZ();
  const dem::WallId lid_id = world.addWall(lid);
  mould.type = dem::WallType::Cylinder;
  mould.radius = 0.02;
  const dem::WallId mould_id = world.addWall(mould);
  GyratoryMotion g = superpave();
  g.start = 0.0;
  g.angle = 2.0 * M_PI / 180.0;
  world.prescribeWallMotion(mould_id, [g, lid_id](double t, const std::vector<dem::WallState>& w) {
    return g.mouldPose(t, 0.5 * w[static_cast<size_t>(lid_id)].point.z());
  });
  double pushed = 0.0;
  for (int i = 0; i < 2000; ++i) {  // a whole gyration
    world.step();
    ASSERT_EQ(world.wall(mould_id).normal, g.axis(world.time()).normalized());
    ASSERT_EQ(world.wall(mould_id).point, Vec3(0, 0, 0.02));
    pushed = std::max(pushed, world.velocity(0).norm());
  }
  EXPECT_GT(pushed, 0.0);  // the tilted wall swept into the ball
}

TEST(GyratoryMotion, InertialNumberOfAGyration) {
  using clumpkit::compact::gyrationShearRate;
  using clumpkit::compact::inertialNumber;
  // tan(1.25 deg) = 0.0218201, turned once per period: 0.137100 / period.
  EXPECT_NEAR(gyrationShearRate(1.25, 0.02), 6.85498, 1e-5);
  EXPECT_NEAR(gyrationShearRate(1.25, 2.0), 0.0685498, 1e-7);  // the laboratory's 30 gyrations a minute
  // 10 mm stones of 2650 kg/m^3 under 600 kPa: sqrt(p / rho) = 15.0471 m/s.
  EXPECT_NEAR(inertialNumber(6.85498, 0.01, 600e3, 2650.0), 4.55568e-3, 1e-8);
  EXPECT_NEAR(inertialNumber(0.0685498, 0.01, 600e3, 2650.0), 4.55568e-5, 1e-10);
}
