// SPDX-License-Identifier: GPL-3.0-or-later
#include "clumpkit/compact/compactor.hpp"

#include "clumpkit/compact/error.hpp"

#include <algorithm>
#include <sstream>

namespace clumpkit::compact {

void StabilityCheck::operator()(const dem::StepStats& stats, const char* stage) {
  largest = std::max(largest, stats.max_overlap_ratio);
  if (!stats.non_finite && !stats.excessive_overlap) return;
  std::ostringstream msg;
  msg << stage << ": the simulation became unstable at step " << stats.step << " (clump " << stats.bad_clump;
  if (stats.non_finite) {
    msg << ", non-finite values): the time step is too large for the stiffness, or the platen pressure too "
           "high for it";
  } else {
    msg << ", a sphere overlap of " << stats.max_overlap_ratio << " of its radius, beyond max_overlap_ratio "
        << limit << "): the contacts are too soft for the pressure (raise stone.normal_stiffness), or the "
        << "time step too large for the stiffness; a run stopped by a slowly growing overlap may go on "
        << "from its checkpoint.bin or settled.bin with a larger max_overlap_ratio (at most 1)";
  }
  // Exit code 3, as `clumpkit run` stops a simulation; settled.bin and checkpoint.bin stay as written.
  throw SimulationStopped("compact stopped: " + msg.str());
}

void ProgressLines::begin(const std::string& stage, std::int64_t total, const std::string& unit,
                          std::int64_t done) {
  progress_.emplace(stage, total, unit);
  if (done > 0) progress_->resumeFrom(done);
}

void ProgressLines::update(std::int64_t done, const std::string& extra) {
  if (progress_) progress_->update(done, extra);
}

void ProgressLines::finish(const std::string& extra) {
  if (!progress_) return;
  progress_->finish(extra);
  progress_.reset();
}

Compactor::Compactor(dem::World& w, dem::WallId mould_wall, dem::WallId platen_wall)
    : world(w),
      mould(mould_wall),
      platen(platen_wall),
      meter(SpecimenVolumes{}, 2.0 * w.wall(mould_wall).def.radius * 1e3, {}, 0) {}

dem::StepStats Compactor::step(const char* stage) {
  const dem::StepStats stats = world.step();
  stability(stats, stage);
  return stats;
}

void Compactor::walkFilm(std::int64_t step) {
  if (film) film->walk(world, step);
}

CompactionRow Compactor::measure(int index, bool ramp_film) {
  return meter.measure(world, mould, platen, film ? &*film : nullptr, index, ramp_film);
}

void Compactor::servoPlaten(double max_speed) {
  dem::WallState& p = world.wall(platen);
  p.def.motion = dem::WallMotion::Servo;
  p.def.servo_max_speed = max_speed;
}

void Compactor::restPlatenOnSpecimen(double clearance) {
  dem::WallState& p = world.wall(platen);
  p.point = dem::Vec3(0, 0, topOfParticles(world) + clearance);
  p.def.servo_target_force = 0.0;
}

}  // namespace clumpkit::compact
