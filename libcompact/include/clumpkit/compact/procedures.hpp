// SPDX-License-Identifier: GPL-3.0-or-later
// The laboratory procedures as objects that drive a compactor's world (compactor.hpp): settling under
// gravity, seating the servo platen on the specimen, static pressing and Superpave gyratory compaction.
// Each has a Settings struct with defaults, a validate() that says what is wrong (the constructor throws
// std::invalid_argument with it) and a run() that steps the world and returns what it measured. Times in
// s of simulated time, forces in N, lengths in m; step counts follow from the world's time step, so a
// procedure takes the same steps on any thread count.
#pragma once

#include "clumpkit/compact/compactor.hpp"
#include "clumpkit/compact/gyratory.hpp"

#include <cstdint>
#include <string>
#include <vector>

namespace clumpkit::compact {

/// What a settling did.
struct SettleResult {
  std::int64_t steps = 0;     ///< steps taken: to the step the stones came to rest at, or the cap
  bool came_to_rest = false;  ///< false: stopped at max_s, still moving
  double top = 0.0;           ///< m: top of the settled stones (topOfParticles)
};

/// Gravity settling of a poured column until the mean kinetic energy per stone falls below a threshold, or
/// a time cap. The platen stays where it is (out of reach). With a film the film follows the falling
/// column; at the end it is measured on the settled specimen and the clumps are sorted in memory again
/// (World::sortClumps), since the column has fallen to a fraction of the height it was sorted at.
class SettleProcedure {
 public:
  struct Settings {
    double kinetic_energy_per_stone = 1e-6;  ///< J: at rest below this mean kinetic energy per stone
    double max_s = 1.0;                      ///< s: the cap; settling stops there at rest or not
    double min_s = 0.05;                     ///< s: not at rest before this (poured stones start at rest)
    double check_every_s = 0.002;            ///< s between checks of the energy (whole steps, at least 1)
    std::string validate() const;
  };

  SettleProcedure();  ///< the default settings
  explicit SettleProcedure(const Settings& settings);
  const Settings& settings() const { return settings_; }
  /// The cap in steps of `time_step` (s).
  std::int64_t stepCap(double time_step) const;
  SettleResult run(Compactor& compactor, ProcedureObserver* observer = nullptr) const;

 private:
  Settings settings_;
};

/// What a seating did.
struct SeatResult {
  std::int64_t ramp_steps = 0, hold_steps = 0;
  bool seated = false;  ///< false: the hold reached max_s first
};

/// The servo platen closing onto the specimen, as the laboratory's ram does before the first gyration: the
/// force ramps up, then holds, the mould upright, until the platen carries it. Without the hold the platen,
/// at its speed cap, would still be catching up with a poured specimen in the first gyrations, and the
/// heights there would depend on the gyration period. The platen must already be a servo wall
/// (Compactor::servoPlaten, restPlatenOnSpecimen).
class SeatProcedure {
 public:
  struct Settings {
    double force = 0.0;             ///< N: the target force (pressure times the mould's section), > 0
    double ramp_s = 0.0025;         ///< s: the target grows linearly from 0 over this
    double max_s = 1.0;             ///< s: longest hold after the ramp
    double seated_fraction = 0.95;  ///< seated once the platen carries this fraction of the force...
    /// ... and, with require_rest, has slowed below this fraction of its speed cap. A mix with a viscous
    /// film never comes to rest under the pressure (the film creeps): the laboratory starts gyrating once
    /// the ram holds its pressure, and so does a film specimen (require_rest false).
    double rest_speed_fraction = 0.1;
    bool require_rest = true;
    std::string validate() const;
  };

  explicit SeatProcedure(const Settings& settings);
  const Settings& settings() const { return settings_; }
  /// Whether the platen is seated by these settings now.
  bool seated(const dem::WallState& platen) const;
  SeatResult run(Compactor& compactor, ProcedureObserver* observer = nullptr) const;

 private:
  Settings settings_;
};

/// Static pressing: the servo platen's force ramps from 0 to `force` over ramp_s, then holds for hold_s;
/// one row every 1/load_steps of the whole, its pressure the mean over its steps. The platen must already
/// be a servo wall resting on the specimen (Compactor::servoPlaten, restPlatenOnSpecimen).
class StaticProcedure {
 public:
  struct Settings {
    double force = 0.0;  ///< N, > 0
    double ramp_s = 0.05, hold_s = 0.05;
    int load_steps = 50;  ///< rows
    std::string validate() const;
  };

  explicit StaticProcedure(const Settings& settings);
  const Settings& settings() const { return settings_; }
  /// Rows 1 to load_steps (more when the steps do not divide evenly).
  std::vector<CompactionRow> run(Compactor& compactor, ProcedureObserver* observer = nullptr) const;

 private:
  Settings settings_;
};

/// Superpave gyrations (AASHTO T 312) under the servo platen, which holds its force: the mould's axis,
/// tilted by the internal angle, precesses about the vertical through the specimen's mid-height
/// (GyratoryMotion, a prescribed wall pose); the platens stay horizontal. One row per gyration, its pressure
/// and shear stress the means over the gyration (shear sampled 8 times a turn). With a film its gap ramps
/// over each gyration to halfway towards the one measured at the gyration's end.
class GyratoryProcedure {
 public:
  struct Settings {
    int gyrations = 100;
    double angle_deg = 1.25;  ///< internal angle, degrees
    double period_s = 0.01;   ///< s per gyration
    /// s: world time of the first gyration's start (the pose is a function of it). run() from the first
    /// gyration refuses a start before the world's time; going on from a checkpoint, the original start.
    double start = 0.0;
    double film_viscosity = -1.0;  ///< Pa s of the film during the gyrations; < 0: as it is
    /// The servo platen's speed cap as a strain: at most this fraction of the height at a gyration's start
    /// in that gyration (the cap follows period_s, so the period does not change it). run() sets the
    /// platen's servo_max_speed to it at each gyration's start and restores the one it found at the end.
    /// <= 0: the cap the Compactor's servoPlaten set, in m/s, throughout.
    double max_strain_per_gyration = 0.0;
    std::string validate() const;
  };

  explicit GyratoryProcedure(const Settings& settings);
  const Settings& settings() const { return settings_; }
  GyratoryMotion motion() const;
  /// Gives the mould its prescribed motion: the pivot at half the platen's height, following the platen at
  /// half its speed. run() does it; a world rebuilt to load a checkpoint taken during the gyrations needs it
  /// before World::loadCheckpoint.
  void prescribeMould(dem::World& world, dem::WallId mould, dem::WallId platen) const;
  /// Gyrations `done` + 1 to `gyrations` (done > 0: going on from a checkpoint); their rows.
  std::vector<CompactionRow> run(Compactor& compactor, int done = 0,
                                 ProcedureObserver* observer = nullptr) const;

 private:
  Settings settings_;
};

}  // namespace clumpkit::compact
