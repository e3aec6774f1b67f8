// SPDX-License-Identifier: GPL-3.0-or-later
// A resting stack of clumps on a plane: once settled it neither creeps nor gains energy.
#include <gtest/gtest.h>

#include <clumpkit/dem/world.hpp>

#include <cmath>

namespace dem = clumpkit::dem;
using dem::Vec3;

TEST(RestingStack, ColumnOfClumpsDoesNotCreepOrGainEnergy) {
  dem::WorldDef def;
  def.time_step = 0.0;  // auto
  dem::World world(def);
  dem::MaterialDef mat;
  mat.normal_stiffness = 1e5;
  mat.tangential_stiffness = 5e4;
  mat.friction = 0.6;
  mat.restitution = 0.3;
  world.addMaterial(mat);
  // A flat 4-sphere clump (a square of spheres) stacked three high, each layer turned by 45 degrees.
  dem::ClumpShapeDef slab;
  for (int k = 0; k < 4; ++k)
    slab.spheres.push_back(
        {Vec3(0.006 * std::cos(k * 1.5707963267948966), 0.006 * std::sin(k * 1.5707963267948966), 0), 0.005});
  world.addShape(slab);
  for (int layer = 0; layer < 3; ++layer) {
    dem::ClumpDef c;
    c.position = Vec3(0, 0, 0.005 + layer * 0.0099);
    c.orientation = dem::Quat(Eigen::AngleAxisd(layer * 0.7853981633974483, Vec3::UnitZ()));
    world.addClump(c);
  }
  dem::WallDef floor;
  world.addWall(floor);
  // Settle.
  const double dt = world.timeStep();
  ASSERT_GT(dt, 0.0);
  const int settle = static_cast<int>(0.3 / dt);
  for (int s = 0; s < settle; ++s) world.step();
  std::vector<Vec3> x0;
  for (int c = 0; c < 3; ++c) x0.push_back(world.position(c));
  const auto e0 = world.energy();
  double worst_ke = 0.0, worst_total = 0.0;
  for (int s = 0; s < 1000000; ++s) {
    world.step();
    if (s % 1000 == 0) {
      const auto e = world.energy();
      worst_ke = std::max(worst_ke, e.kinetic_translational + e.kinetic_rotational);
      worst_total = std::max(worst_total, e.total() - e0.total());
    }
  }
  double creep = 0.0;
  for (int c = 0; c < 3; ++c) creep = std::max(creep, (world.position(c) - x0[c]).norm());
  const double mg = world.mass(0) * 9.81;
  EXPECT_LT(creep, 1e-8);                    // m, over 1e6 steps
  EXPECT_LT(worst_total, 1e-9 * mg * 0.01);  // no energy growth (J)
  EXPECT_LT(worst_ke, 1e-12);
  // Four spheres on the floor; each turned layer rests on two spheres below each of its four spheres.
  EXPECT_EQ(world.step().contacts, 4 + 8 + 8);
}
