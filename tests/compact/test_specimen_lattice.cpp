// SPDX-License-Identifier: GPL-3.0-or-later
// The specimen lattice against closed forms: a sphere's and a lens-shaped union's volume fraction of a
// cylinder, the thickness of a film that holds a given volume around a sphere ((4/3) pi ((r + t)^3 - r^3)),
// a tilted region, a film that cannot fit, and the same result on one and two threads.
#include <clumpkit/compact/specimen_lattice.hpp>

#include <gtest/gtest.h>

#include <cmath>

namespace {

using clumpkit::compact::fillMastic;
using clumpkit::compact::LatticeSample;
using clumpkit::compact::latticeSpacing;
using clumpkit::compact::sampleLattice;
using clumpkit::compact::SpecimenRegion;
namespace dem = clumpkit::dem;
using dem::Vec3;

constexpr double kR = 5e-3;  // sphere radius, m

/// One single-sphere clump at each centre (m), at rest, in a world of `threads` threads.
dem::World spheres(const std::vector<Vec3>& centres, int threads = 1) {
  dem::WorldDef def;
  def.gravity = Vec3::Zero();
  def.time_step = 1e-6;
  def.threads = threads;
  dem::World world(def);
  world.addMaterial(dem::MaterialDef{});
  dem::ClumpShapeDef shape;
  shape.spheres.push_back({Vec3::Zero(), kR});
  dem::ClumpDef clump;
  clump.shape = world.addShape(shape);
  for (const Vec3& c : centres) {
    clump.position = c;
    world.addClump(clump);
  }
  return world;
}

SpecimenRegion cylinder() {
  SpecimenRegion r;
  r.axis_point = Vec3(0, 0, 0.02);
  r.radius = 0.02;
  r.z_low = 0.0;
  r.z_high = 0.04;
  return r;
}

double cylinderVolume(const SpecimenRegion& r) { return M_PI * r.radius * r.radius * (r.z_high - r.z_low); }

TEST(SpecimenLattice, SphereFractionOfACylinder) {
  const dem::World world = spheres({Vec3(0, 0, 0.02)});
  const SpecimenRegion region = cylinder();
  const double v = cylinderVolume(region);
  const LatticeSample sample = sampleLattice(world, region, kR / 20.0, 0.0);
  EXPECT_NEAR(sample.volume(), v, 0.002 * v);
  const double expected = (4.0 / 3.0) * M_PI * kR * kR * kR / v;
  EXPECT_NEAR(sample.stoneFraction(), expected, 0.01 * expected);
  EXPECT_TRUE(sample.gap.empty());  // no cap: no distances kept
}

// Two spheres 6 mm apart overlap in a lens of pi (4r + d)(2r - d)^2 / 12; the union counts it once.
TEST(SpecimenLattice, OverlapsCountOnce) {
  const double d = 6e-3;
  const dem::World world = spheres({Vec3(-0.5 * d, 0, 0.02), Vec3(0.5 * d, 0, 0.02)});
  const SpecimenRegion region = cylinder();
  const double v = cylinderVolume(region);
  const LatticeSample sample = sampleLattice(world, region, latticeSpacing(world, v, 4e6), 0.0);
  const double lens = M_PI * (4.0 * kR + d) * std::pow(2.0 * kR - d, 2) / 12.0;
  const double expected = (2.0 * (4.0 / 3.0) * M_PI * std::pow(kR, 3) - lens) / v;
  EXPECT_NEAR(sample.stoneFraction(), expected, 0.01 * expected);
}

// A film of thickness t around the sphere holds (4/3) pi ((r + t)^3 - r^3): asked for the volume of a 2 mm
// film, the fill finds t = 2 mm to within a fraction of the lattice spacing.
TEST(SpecimenLattice, FilmThicknessHoldsTheVolume) {
  const dem::World world = spheres({Vec3(0, 0, 0.02)});
  const SpecimenRegion region = cylinder();
  const double v = cylinderVolume(region), t = 2e-3;
  const double spacing = latticeSpacing(world, v, 4e6);
  const LatticeSample sample = sampleLattice(world, region, spacing, 4e-3, 4);
  const double fraction = (4.0 / 3.0) * M_PI * std::pow(kR + t, 3) / v;
  const auto fill = fillMastic(sample, fraction);
  EXPECT_TRUE(fill.fits);
  EXPECT_NEAR(fill.thickness, t, 0.05 * t);
  EXPECT_NEAR(fill.filled_fraction, fraction, 1.0 / static_cast<double>(sample.points));
  // The sphere and its film sit in the two middle slices of four; the outer ones are all air.
  ASSERT_EQ(fill.slice_air.size(), 4u);
  EXPECT_DOUBLE_EQ(fill.slice_air[0], 1.0);
  EXPECT_DOUBLE_EQ(fill.slice_air[3], 1.0);
  EXPECT_LT(fill.slice_air[1], 1.0);
  EXPECT_NEAR(fill.slice_air[1], fill.slice_air[2], 0.01);
}

// More mastic than the space within the cap can hold: the film stops at the cap and says it does not fit.
TEST(SpecimenLattice, FilmThatCannotFitStopsAtTheCap) {
  const dem::World world = spheres({Vec3(0, 0, 0.02)});
  const SpecimenRegion region = cylinder();
  const double v = cylinderVolume(region), cap = 1e-3;
  const LatticeSample sample = sampleLattice(world, region, latticeSpacing(world, v, 1e6), cap);
  const auto fill = fillMastic(sample, 0.5);
  EXPECT_FALSE(fill.fits);
  EXPECT_NEAR(fill.thickness, cap, 1e-9);  // stored as a float
  const double held = (4.0 / 3.0) * M_PI * std::pow(kR + cap, 3) / v;
  EXPECT_NEAR(fill.filled_fraction, held, 0.03 * held);
}

// A region tilted by 5 degrees about a pivot at mid-height holds a sphere on its axis as the upright one
// does.
TEST(SpecimenLattice, TiltedRegionHoldsItsAxis) {
  const double tilt = 5.0 * M_PI / 180.0;
  SpecimenRegion region = cylinder();
  region.axis = Vec3(std::sin(tilt), 0, std::cos(tilt));
  const Vec3 on_axis = region.axis_point + 0.01 * region.axis;
  const dem::World world = spheres({on_axis});
  const double v = cylinderVolume(region) / std::cos(tilt);  // horizontal sections are ellipses
  const LatticeSample sample = sampleLattice(world, region, latticeSpacing(world, v, 4e6), 0.0);
  EXPECT_NEAR(sample.volume(), v, 0.01 * v);
  const double expected = (4.0 / 3.0) * M_PI * std::pow(kR, 3) / v;
  EXPECT_NEAR(sample.stoneFraction(), expected, 0.01 * expected);
}

TEST(SpecimenLattice, SameOnOneAndTwoThreads) {
  const std::vector<Vec3> centres = {Vec3(0.003, 0.001, 0.012), Vec3(-0.006, 0.002, 0.02),
                                     Vec3(0, -0.008, 0.03)};
  const SpecimenRegion region = cylinder();
  const dem::World one = spheres(centres, 1), two = spheres(centres, 2);
  const double spacing = 4e-4;
  const LatticeSample a = sampleLattice(one, region, spacing, 3e-3, 5);
  const LatticeSample b = sampleLattice(two, region, spacing, 3e-3, 5);
  EXPECT_EQ(a.points, b.points);
  EXPECT_EQ(a.in_stone, b.in_stone);
  EXPECT_EQ(a.slice_in_stone, b.slice_in_stone);
  EXPECT_EQ(a.gap, b.gap);  // the distances, in the same lattice order
  EXPECT_EQ(a.gap_slice, b.gap_slice);
  const auto fa = fillMastic(a, 0.2), fb = fillMastic(b, 0.2);
  EXPECT_EQ(fa.thickness, fb.thickness);
  EXPECT_EQ(fa.slice_air, fb.slice_air);
}

}  // namespace
