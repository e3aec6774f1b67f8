// SPDX-License-Identifier: GPL-3.0-or-later
// Specimen preparation as library calls: the stone list of a gradation against its size classes and the
// specimen's mass (spheres, whose volume is pi d^3 / 6), the poured column against the mould's geometry
// (inside it, above the floor, no two member spheres closer than their grown radii), and the world built
// from them (clumps numbered bottom to top, the walls where the mould puts them).
#include "apps/compact_support.hpp"

#include <clumpkit/compact/error.hpp>
#include <clumpkit/compact/mixture_config.hpp>
#include <clumpkit/compact/procedures.hpp>
#include <clumpkit/compact/specimen.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

namespace {

namespace compact = clumpkit::compact;
namespace dem = clumpkit::dem;
using dem::Vec3;

constexpr double kDensity = 2650.0;  // kg/m^3

/// The compact command tests' small mixture: two classes of 4.75-9.5 mm spheres, 12 g of them in a 30 mm
/// mould (about 30 stones).
compact::MixtureConfig sphereMixture() {
  return compact::parseMixture(clumpkit::test::smallMixture().dump(), "spheres.json", ".");
}

/// An elongated stone: two overlapping spheres of radius r, their centres 2a apart along x.
compact::Stone dumbbell(double a, double r) {
  compact::Stone s;
  s.members = {{Vec3(-a, 0, 0), r}, {Vec3(a, 0, 0), r}};
  s.bound_m = a + r;
  s.volume_m3 = 2.0 * (4.0 / 3.0) * M_PI * r * r * r;  // near enough: placement does not use it
  return s;
}

}  // namespace

TEST(StoneList, MatchesTheGradationAndTheSpecimenMass) {
  const compact::MixtureConfig config = sphereMixture();
  const compact::StoneList list = compact::prepareStones(config, "", 1);
  // 50 % passes 6.3 mm and nothing passes 4.75 mm: half the stone mass in each class.
  ASSERT_EQ(list.classes.size(), 2u);
  double class_mass[2] = {0.0, 0.0};
  ASSERT_EQ(list.specs.size(), list.stones.size());
  ASSERT_GT(list.stones.size(), 20u);
  double largest = 0.0;
  for (size_t i = 0; i < list.stones.size(); ++i) {
    const compact::StoneSpec& spec = list.specs[i];
    const compact::Stone& stone = list.stones[i];
    const compact::SizeClass& c = list.classes[static_cast<size_t>(spec.size_class)];
    EXPECT_GE(spec.size_mm, c.lower_mm - 1e-12);
    EXPECT_LE(spec.size_mm, c.upper_mm + 1e-12);
    // A sphere's sieve size is its diameter.
    const double d = spec.size_mm * 1e-3;
    EXPECT_NEAR(stone.volume_m3, M_PI / 6.0 * d * d * d, 1e-12 * stone.volume_m3);
    ASSERT_EQ(stone.members.size(), 1u);
    EXPECT_NEAR(stone.members[0].radius, 0.5 * d, 1e-15);
    EXPECT_NEAR(stone.members[0].center.norm(), 0.0, 1e-15);
    EXPECT_NEAR(stone.bound_m, 0.5 * d, 1e-15);
    class_mass[spec.size_class] += kDensity * stone.volume_m3 * 1e3;
    largest = std::max(largest, d);
  }
  for (const compact::SizeClass& c : list.classes) {
    EXPECT_NEAR(c.mass_fraction, 0.5, 1e-12);
    EXPECT_TRUE((c.lower_mm == 4.75 && c.upper_mm == 6.3) || (c.lower_mm == 6.3 && c.upper_mm == 9.5));
  }
  EXPECT_NEAR(class_mass[0], 6.0, 1e-9);
  EXPECT_NEAR(class_mass[1], 6.0, 1e-9);
  EXPECT_NEAR(list.mass_g, 12.0, 1e-9);
  EXPECT_NEAR(list.target_mass_g, 12.0, 1e-12);
  EXPECT_EQ(list.largest_size, largest);
  EXPECT_NEAR(list.volumes.stone_volume_mm3, 12.0 / (kDensity * 1e-6), 1e-6);
}

TEST(StoneList, RefusesAMouldTooSmallForTheLargestStone) {
  compact::MixtureConfig config = sphereMixture();
  config.mould_diameter_mm = 9.0;  // the 9.5 mm class's stones need 9.5 / 0.9 mm
  try {
    compact::prepareStones(config, "", 1);
    FAIL() << "no InputError";
  } catch (const compact::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/mould/diameter_mm"), std::string::npos) << e.what();
  }
}

// Elongated stones in a mould little wider than four of them: every bounding sphere (grown by 2 % and half
// the film) inside the mould and above the floor, no two member spheres of different stones closer than
// their grown radii, and the same column for the same seed.
TEST(Pour, KeepsStonesInsideTheMouldAndApart) {
  std::vector<compact::Stone> stones;
  for (int i = 0; i < 40; ++i)
    stones.push_back(dumbbell(1.5e-3 + 0.05e-3 * (i % 7), 1.0e-3 + 0.1e-3 * (i % 5)));
  const double mould_radius = 6e-3, gap = 0.2e-3;
  std::mt19937_64 rng(7);
  const compact::Pour pour = compact::pourStones(stones, mould_radius, gap, rng);
  ASSERT_EQ(pour.positions.size(), stones.size());
  ASSERT_EQ(pour.orientations.size(), stones.size());
  double top = 0.0;
  std::vector<std::vector<std::pair<Vec3, double>>> world(stones.size());
  for (size_t i = 0; i < stones.size(); ++i) {
    const Vec3& p = pour.positions[i];
    const double bound = stones[i].bound_m * 1.02 + 0.5 * gap;
    EXPECT_NEAR(pour.orientations[i].norm(), 1.0, 1e-12);
    EXPECT_LE(std::hypot(p.x(), p.y()) + bound, mould_radius * (1.0 + 1e-12)) << i;
    EXPECT_GE(p.z() - stones[i].bound_m * 1.02, -1e-15) << i;
    top = std::max(top, p.z() + stones[i].bound_m);
    for (const dem::SphereDef& m : stones[i].members)
      world[i].push_back({p + pour.orientations[i] * m.center, m.radius * 1.02 + 0.5 * gap});
  }
  EXPECT_DOUBLE_EQ(pour.column_top, top);
  double closest = INFINITY;  // smallest clearance between grown member spheres of different stones
  for (size_t i = 0; i < stones.size(); ++i)
    for (size_t j = i + 1; j < stones.size(); ++j)
      for (const auto& [a, ra] : world[i])
        for (const auto& [b, rb] : world[j]) closest = std::min(closest, (a - b).norm() - ra - rb);
  EXPECT_GE(closest, 0.0);

  std::mt19937_64 same(7), other(8);
  EXPECT_EQ(compact::pourStones(stones, mould_radius, gap, same).positions, pour.positions);
  EXPECT_NE(compact::pourStones(stones, mould_radius, gap, other).positions, pour.positions);
}

TEST(Pour, RefusesAStoneWiderThanTheMould) {
  std::mt19937_64 rng(1);
  EXPECT_THROW(compact::pourStones({dumbbell(4e-3, 2e-3)}, 5e-3, 0.0, rng, "/mould"), compact::InputError);
}

// The world of a specimen: the clumps numbered bottom to top, each a stone of density x volume, none
// touching another; the floor at z = 0, the mould of the mixture's diameter and the platen 10 mm above
// the column.
TEST(Specimen, WorldHoldsThePouredStonesInTheMould) {
  const compact::MixtureConfig config = sphereMixture();
  const compact::StoneList list = compact::prepareStones(config, "", 1);
  compact::Specimen specimen = compact::buildSpecimen(config, list, 1);
  const dem::World& world = specimen.world;
  ASSERT_EQ(world.numClumps(), static_cast<int>(list.stones.size()));
  ASSERT_EQ(world.numWalls(), 3);
  EXPECT_EQ(specimen.spheres, world.numSpheres());
  EXPECT_DOUBLE_EQ(specimen.mould_radius, 0.015);
  const dem::WallState& floor = world.wall(specimen.bottom);
  const dem::WallState& mould = world.wall(specimen.mould);
  const dem::WallState& platen = world.wall(specimen.platen);
  EXPECT_EQ(floor.def.type, dem::WallType::Plane);
  EXPECT_EQ(floor.point.z(), 0.0);
  EXPECT_EQ(floor.normal, Vec3::UnitZ());
  EXPECT_EQ(mould.def.type, dem::WallType::Cylinder);
  EXPECT_DOUBLE_EQ(mould.def.radius, 0.015);
  EXPECT_EQ(platen.normal, -Vec3::UnitZ());
  double stone_volume = 0.0, top = 0.0;
  for (int id = 0; id < world.numClumps(); ++id) {
    if (id > 0) {
      EXPECT_GE(world.position(id).z(), world.position(id - 1).z());
    }
    const double r = world.sphereRadius(id);  // one sphere per clump: sphere id is clump id's
    EXPECT_NEAR(world.mass(id), kDensity * (4.0 / 3.0) * M_PI * r * r * r, 1e-9 * world.mass(id));
    stone_volume += (4.0 / 3.0) * M_PI * r * r * r;
    top = std::max(top, world.position(id).z() + r);
    EXPECT_GE(specimen.clump_class[static_cast<size_t>(id)], 0);
    const compact::SizeClass& c =
        list.classes[static_cast<size_t>(specimen.clump_class[static_cast<size_t>(id)])];
    EXPECT_GE(2.0 * r, c.lower_mm * 1e-3 - 1e-12);
    EXPECT_LE(2.0 * r, c.upper_mm * 1e-3 + 1e-12);
    for (int other = 0; other < id; ++other)
      EXPECT_GE((world.spherePosition(id) - world.spherePosition(other)).norm(),
                r + world.sphereRadius(other));
  }
  EXPECT_NEAR(stone_volume, list.volume_m3, 1e-12 * stone_volume);
  EXPECT_NEAR(platen.point.z(), top + 0.01, 1e-12);
  EXPECT_FALSE(specimen.film.has_value());  // no mastic in this mixture
}

// The library's pieces end to end on a specimen of about 30 stones: it settles to rest below its poured
// column, into a packing no denser than spheres can pack (0.74 of the cylinder up to its top), every stone
// inside the mould and on or above the floor within a contact's overlap.
TEST(Specimen, SettlesBelowItsPouredColumn) {
  const compact::MixtureConfig config = sphereMixture();
  const compact::StoneList list = compact::prepareStones(config, "", 1);
  compact::Specimen specimen = compact::buildSpecimen(config, list, 1);
  const double poured_top = compact::topOfParticles(specimen.world);
  compact::Compactor compactor = specimen.compactor(list, config);
  compact::SettleProcedure::Settings settings;
  settings.kinetic_energy_per_stone = config.settle_kinetic_energy;
  settings.max_s = config.settle_max_s;
  const compact::SettleResult settled = compact::SettleProcedure(settings).run(compactor);
  EXPECT_TRUE(settled.came_to_rest);
  EXPECT_LT(settled.top, 0.8 * poured_top);
  const double r = specimen.mould_radius;
  EXPECT_GT(settled.top, list.volume_m3 / (0.74 * M_PI * r * r));
  const dem::World& world = specimen.world;
  for (int s = 0; s < world.numSpheres(); ++s) {
    const Vec3 p = world.spherePosition(s);
    const double radius = world.sphereRadius(s);
    EXPECT_LE(std::hypot(p.x(), p.y()) + radius, r + 0.02 * radius) << s;
    EXPECT_GE(p.z() - radius, -0.02 * radius) << s;
  }
}
