// SPDX-License-Identifier: GPL-3.0-or-later
// The mastic film ("film" model) of a specimen kept at the mastic's volume while the specimen moves: measured
// on a lattice of the specimen and thickened or thinned so that it holds the mastic (docs/formats/mixture.md,
// "Mastic"). Lengths in m.
#pragma once

#include "clumpkit/compact/specimen_lattice.hpp"

#include "clumpkit/dem/world.hpp"

#include <cstdint>
#include <string>

namespace clumpkit::compact {

/// The film of one stone material. It changes the material's mastic (World::setMastic) only when a constant
/// changes, since each change forces a neighbour-list rebuild. The gap (both coats together) never jumps to
/// a measurement: it walks to it between measurements (walk) or ramps over a gyration (from, target), since
/// a film thickened at once pushes every bonded pair by the whole change in one step.
class MasticFilm {
 public:
  struct Settings {
    double min_gap = 0.0;  ///< m: the thinnest film (MasticDef::min_gap); the gap is at least twice it
    double cap = 0.0;      ///< m: farthest distance from a stone the lattice measures
    double voidless_volume = 0.0;  ///< m^3: stones and mastic, the mix's volume at 0 % air voids
    /// Air voids (fraction) below which they no longer connect: the squeezed film drains in proportion below.
    double interconnected_air_voids = 0.07;
    /// Empty when the settings can be used, else what is wrong.
    std::string validate() const;
  };

  /// The film of `stone_material` in `world` (a "film" mastic), its gap's target the gap it has now. Throws
  /// std::invalid_argument with Settings::validate's message.
  MasticFilm(const dem::World& world, dem::MaterialId stone_material, const Settings& settings);

  /// Measures the film of the specimen in `mould` (a cylinder wall) from z = 0 up to `top`, sets the film's
  /// drainage from the air voids, and aims the gap at the measured gap (`ramp`: halfway to it, over the next
  /// gyration: a film set at once to what a denser specimen needs pushes it apart at the next step, and the
  /// next measurement then finds it thinner again, a two-gyration limit cycle of the height).
  void measure(dem::World& world, dem::WallId mould, double top, bool ramp = false);
  /// Every 128th step: the gap moves towards its target by at most a tenth of min_gap.
  void walk(dem::World& world, std::int64_t step);
  void setGap(dem::World& world, double gap);
  /// Sets one constant of the film's MasticDef (gap, drainage, viscosity) when it differs.
  void set(dem::World& world, double dem::MasticDef::*constant, double value);
  /// Where the gap was when it was last measured, and where it goes.
  double from() const { return from_; }
  double target() const { return target_; }
  void retarget(double from, double target) {
    from_ = from;
    target_ = target;
  }

  dem::MaterialId material() const { return material_; }
  const Settings& settings() const { return settings_; }
  const MasticFill& lastFill() const { return last_fill_; }
  /// Measurements at which the space within the cap of the stones could not hold the mastic.
  long long shortMeasurements() const { return short_; }

 private:
  dem::MaterialId material_ = 0;
  Settings settings_;
  MasticFill last_fill_;
  long long short_ = 0;
  double from_ = 0.0, target_ = 0.0;
};

}  // namespace clumpkit::compact
