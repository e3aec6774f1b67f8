// SPDX-License-Identifier: GPL-3.0-or-later
// The compactor the procedures (procedures.hpp) drive: a world's mould and top platen with what every step
// and every row also needs, and the observer that hears a procedure as it goes. SI units.
#pragma once

#include "clumpkit/compact/mastic_film.hpp"
#include "clumpkit/compact/measurements.hpp"
#include "clumpkit/compact/progress.hpp"

#include "clumpkit/dem/world.hpp"

#include <cstdint>
#include <optional>
#include <string>

namespace clumpkit::compact {

/// Stops the run on a non-finite state or on a member-sphere overlap beyond WorldDef::max_overlap_ratio
/// (throws SimulationStopped with the diagnosis), and keeps the largest overlap ratio seen: how soft the
/// contacts are for the pressure.
struct StabilityCheck {
  double limit = 0.5;    ///< the world's max_overlap_ratio, for the message
  double largest = 0.0;  ///< largest overlap ratio seen so far
  void operator()(const dem::StepStats& stats, const char* stage);
};

/// Hears a procedure as it goes. Every call has a default that does nothing; the command line prints
/// progress lines (ProgressLines) and keeps frames and checkpoints.
class ProcedureObserver {
 public:
  virtual ~ProcedureObserver() = default;
  /// A stage of `total` units ("steps", "gyrations") begins, `done` of them done before (a resumed run).
  virtual void begin(const std::string& /*stage*/, std::int64_t /*total*/, const std::string& /*unit*/,
                     std::int64_t /*done*/) {}
  virtual void update(std::int64_t /*done*/, const std::string& /*extra*/) {}
  /// The stage ends (it may end early, as settling does once the stones are at rest).
  virtual void finish(const std::string& /*extra*/) {}
  /// A row was measured; the world is as it was measured.
  virtual void measured(const CompactionRow& /*row*/, const dem::World& /*world*/) {}
  /// Settling stopped; the world is the settled specimen, before its film and clump order are updated.
  virtual void settled(const dem::World& /*world*/) {}
};

/// Prints each stage as progress lines on stderr (Progress), as `clumpkit compact` does.
class ProgressLines : public ProcedureObserver {
 public:
  void begin(const std::string& stage, std::int64_t total, const std::string& unit,
             std::int64_t done) override;
  void update(std::int64_t done, const std::string& extra) override;
  void finish(const std::string& extra) override;

 private:
  std::optional<Progress> progress_;
};

/// A world's mould (a cylinder wall about the vertical) and top platen (a plane facing down), with the
/// meter that measures the rows, the specimen's mastic film (the "film" model only) and the stability
/// check. It refers to the world, which the caller owns and keeps alive while the compactor is used.
struct Compactor {
  /// A compactor with a meter of zero volumes (heights, pressures and contacts are still right) and no film.
  Compactor(dem::World& world, dem::WallId mould, dem::WallId platen);
  // A copy would share the world but not the meter's sums or the film's state.
  Compactor(const Compactor&) = delete;
  Compactor& operator=(const Compactor&) = delete;
  Compactor(Compactor&&) = default;

  dem::World& world;
  dem::WallId mould = 0, platen = 0;
  CompactionMeter meter;
  std::optional<MasticFilm> film;
  StabilityCheck stability;

  /// One world step; the stability check names `stage` when it stops the run.
  dem::StepStats step(const char* stage);
  /// MasticFilm::walk, when there is a film.
  void walkFilm(std::int64_t step);
  /// The row now (CompactionMeter::measure with the film).
  CompactionRow measure(int index, bool ramp_film = false);
  /// The platen's height above the bottom platen (z = 0), m.
  double platenHeight() const { return world.wall(platen).point.z(); }
  /// Makes the platen a servo wall (its target force set by the procedures), at most `max_speed` m/s.
  void servoPlaten(double max_speed);
  /// Puts the servo platen `clearance` (m) above the highest stone, without load: where seating starts.
  void restPlatenOnSpecimen(double clearance = 1e-4);
};

}  // namespace clumpkit::compact
