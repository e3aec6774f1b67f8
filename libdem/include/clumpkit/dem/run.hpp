// SPDX-License-Identifier: BSD-3-Clause
// The run loop behind `clumpkit run`: build the World from a Scene, step it, write outputs and checkpoints,
// resume from a checkpoint, and stop with a diagnosis when the run fails.
#pragma once

#include "clumpkit/dem/scene_json.hpp"
#include "clumpkit/dem/world.hpp"

#include <cstdint>
#include <functional>
#include <string>

namespace clumpkit::dem {

struct RunOptions {
  std::string output_dir = "out";
  int threads = 0;                ///< > 0 overrides the scene's "threads"
  std::string resume_checkpoint;  ///< a checkpoint written by an earlier run of the same scene; empty = start
  /// Human-readable notes (chosen time step, warnings, summary), one line each, no newline.
  std::function<void(const std::string&)> log;
  /// Called once with the starting step, then every few steps with the step count and the total.
  std::function<void(std::int64_t step, std::int64_t total)> progress;
};

struct RunResult {
  bool failed = false;
  std::string failure;          ///< names the step, the clump and the likely cause
  std::int64_t first_step = 0;  ///< 0, or the checkpoint's step when resuming
  std::int64_t steps_done = 0;  ///< world.stepCount() at the end
  std::int64_t total_steps = 0;
  double time_step = 0.0;         ///< the step in use
  double stable_time_step = 0.0;  ///< World::stableTimeStep()
  double seconds = 0.0;           ///< wall time of the stepping loop
  std::string checkpoint;         ///< path of the last checkpoint written, if any
};

/// File name of the checkpoint inside the output folder (overwritten atomically at every checkpoint).
inline constexpr const char* kCheckpointFile = "checkpoint.bin";

/// Runs the scene. Throws Error for a bad scene or checkpoint and for I/O failures; a run that fails
/// numerically returns with `failed` set, having kept (and flushed) every output written so far.
RunResult runScene(const Scene& scene, const RunOptions& options);

/// Why a step can fail, in words a user can act on: compares the time step with the stability estimate and
/// names the clump's material stiffness and mass (used in RunResult::failure).
std::string likelyCause(const Scene& scene, const World& world, ClumpId clump);

}  // namespace clumpkit::dem
