// SPDX-License-Identifier: GPL-3.0-or-later
// Broad phase: the Verlet lists find every overlapping pair of member spheres from different clumps (and
// none inside one clump), with a 1:10 size ratio and moving spheres, compared with a brute-force search.
#include <gtest/gtest.h>

#include <clumpkit/dem/world.hpp>

#include <random>
#include <set>
#include <utility>

namespace dem = clumpkit::dem;
using dem::Vec3;

namespace {

std::set<std::pair<int, int>> bruteForce(const dem::World& w) {
  std::set<std::pair<int, int>> out;
  for (int i = 0; i < w.numSpheres(); ++i)
    for (int j = i + 1; j < w.numSpheres(); ++j) {
      if (w.sphereClump(i) == w.sphereClump(j)) continue;
      const double rr = w.sphereRadius(i) + w.sphereRadius(j);
      if ((w.spherePosition(i) - w.spherePosition(j)).squaredNorm() < rr * rr) out.insert({i, j});
    }
  return out;
}

std::set<std::pair<int, int>> reported(const dem::World& w) {
  std::set<std::pair<int, int>> out;
  for (const auto& c : w.contacts())
    if (c.b >= 0) out.insert({std::min(c.sphere_a, c.sphere_b), std::max(c.sphere_a, c.sphere_b)});
  return out;
}

}  // namespace

TEST(BroadPhase, FindsEveryOverlapWithTenToOneSizes) {
  dem::WorldDef def;
  def.gravity = Vec3::Zero();
  def.time_step = 2e-6;
  dem::World world(def);
  dem::MaterialDef mat;
  mat.normal_stiffness = 1e4;  // soft: overlaps stay moderate
  mat.restitution = 0.9;
  world.addMaterial(mat);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  // Single spheres from 0.5 to 5 mm and a few 3-sphere clumps, moving and colliding.
  for (int k = 0; k < 6; ++k) {
    dem::ClumpShapeDef s;
    s.spheres.push_back({Vec3::Zero(), 0.5e-3 * std::pow(10.0, k / 5.0)});
    world.addShape(s);
  }
  dem::ClumpShapeDef tri;
  tri.spheres = {{Vec3(0, 0, 0), 2e-3}, {Vec3(2.5e-3, 0, 0), 1e-3}, {Vec3(0, 2.5e-3, 0), 0.6e-3}};
  world.addShape(tri);
  for (int c = 0; c < 216; ++c) {  // 6 x 6 x 6 lattice, 11 mm apart (largest sphere 5 mm)
    dem::ClumpDef d;
    d.shape = static_cast<int>(rng() % 7);
    d.position = Vec3(c % 6, (c / 6) % 6, c / 36) * 0.011;
    d.velocity = Vec3(uni(rng) - 0.5, uni(rng) - 0.5, uni(rng) - 0.5) * 6.0;
    d.angular_velocity = Vec3(uni(rng) - 0.5, uni(rng) - 0.5, uni(rng) - 0.5) * 200.0;
    world.addClump(d);
  }
  int rebuilds = 0, checked = 0;
  size_t most = 0;
  for (int s = 0; s <= 4000; ++s) {
    if (world.step().rebuilt_neighbours) ++rebuilds;
    if (s % 400 == 0) {
      const auto expected = bruteForce(world);
      EXPECT_EQ(reported(world), expected) << "step " << s;
      most = std::max(most, expected.size());
      ++checked;
    }
  }
  EXPECT_GE(most, 4u);
  EXPECT_GT(rebuilds, 2);
  EXPECT_LT(rebuilds, 2000);  // the skin saves rebuilds (3 m/s, 0.1 mm skin)
  EXPECT_GE(world.numNeighbourPairs(), static_cast<int>(reported(world).size()));
}

TEST(BroadPhase, PairsInsideOneClumpAreNeverContacts) {
  dem::WorldDef def;
  def.gravity = Vec3::Zero();
  def.time_step = 1e-5;
  dem::World world(def);
  world.addMaterial({});
  dem::ClumpShapeDef s;
  for (int k = 0; k < 5; ++k) s.spheres.push_back({Vec3(0.5e-3 * k, 0, 0), 1e-3});
  world.addShape(s);
  dem::ClumpDef c;
  c.angular_velocity = Vec3(3, 1, 2);
  world.addClump(c);
  for (int i = 0; i < 100; ++i) EXPECT_EQ(world.step().contacts, 0);
  EXPECT_EQ(world.numNeighbourPairs(), 0);
  EXPECT_NEAR(world.velocity(0).norm(), 9.81 * 0 + 0.0, 1e-15);
}
