// SPDX-License-Identifier: GPL-3.0-or-later
// The specimen measured on a lattice of points: which points lie in a stone, and how far every other one
// lies from the nearest stone surface. From that follow the volumetrics a laboratory reports, measured on
// the simulated geometry with overlaps counted once, and the thickness of a mastic film that holds the
// mixture's mastic volume.
#pragma once

#include "clumpkit/dem/world.hpp"

#include <cstdint>
#include <vector>

namespace clumpkit::compact {

/// A cylinder about an axis (the mould's, tilted or not), cut by two horizontal planes. SI units.
struct SpecimenRegion {
  dem::Vec3 axis_point = dem::Vec3::Zero();
  dem::Vec3 axis = dem::Vec3::UnitZ();  ///< unit, upwards
  double radius = 0.0;
  double z_low = 0.0, z_high = 0.0;
  bool empty() const { return !(radius > 0.0 && z_high > z_low); }
};

/// Lattice points of a region: the count in stones, and for each point outside every stone its distance
/// to the nearest member-sphere surface (capped at `cap`) and the horizontal slice it falls in.
struct LatticeSample {
  double spacing = 0.0;  ///< m
  double cap = 0.0;      ///< m: distances beyond it are stored as it
  int slices = 1;
  long long points = 0;                   ///< lattice points in the region
  long long in_stone = 0;                 ///< of them inside a member sphere
  std::vector<long long> slice_points;    ///< per slice, bottom first
  std::vector<long long> slice_in_stone;  ///< per slice
  std::vector<float> gap;                 ///< per point outside the stones: distance to a stone, m
  std::vector<std::uint8_t> gap_slice;    ///< per point outside the stones: its slice
  double volume() const { return static_cast<double>(points) * spacing * spacing * spacing; }
  double stoneFraction() const { return points > 0 ? static_cast<double>(in_stone) / points : 0.0; }
};

/// Samples the world's member spheres in `region` on a cubic lattice of spacing `spacing`, keeping the
/// distances of the points outside the stones up to `cap` (0: only inside or outside), split into
/// `slices` equal horizontal slices (at most 255). Integer counts and a set of distances: the same result
/// on any number of threads.
LatticeSample sampleLattice(const dem::World& world, const SpecimenRegion& region, double spacing, double cap,
                            int slices = 1);

/// A lattice spacing for a region: fine against the smallest member sphere, at most about `max_points`.
double latticeSpacing(const dem::World& world, double region_volume, double max_points);

/// The mastic as a film on the stones that fills the space nearest to them first: its thickness t is the
/// one at which the points within t of a stone, with those inside the stones, make up `voidless_fraction`
/// of the region's points (the mix's volume at 0 % air voids over the region's volume). A fraction of the
/// lattice's points rather than a volume, so that the lattice's count of the region (off by up to half a
/// layer at each face) does not enter %Gmm. When the space within the cap of the stones cannot hold that
/// fraction, t is the cap, the film holds less than the mastic and `fits` is false.
struct MasticFill {
  double thickness = 0.0;        ///< m
  double filled_fraction = 0.0;  ///< stones and mastic, of the region: %Gmm / 100
  bool fits = true;
  /// Per slice: air (neither stone nor mastic), of the slice's points.
  std::vector<double> slice_air;
};
MasticFill fillMastic(const LatticeSample& sample, double voidless_fraction);

}  // namespace clumpkit::compact
