// SPDX-License-Identifier: BSD-3-Clause
// The run loop: outputs at fixed step multiples, checkpoints that resume bit for bit, failure diagnosis.
#include "clumpkit/dem/run.hpp"

#include "clumpkit/dem/output.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace clumpkit::dem {

namespace {

namespace fs = std::filesystem;

constexpr const char* kCheckpointMagic = "clumpkit-run-checkpoint 1";

std::string number(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.3g", value);
  return buffer;
}

std::string hexNumber(double value) {
  char buffer[48];
  std::snprintf(buffer, sizeof buffer, "%a", value);
  return buffer;
}

/// Energy balance watch: total energy plus what was dissipated minus the walls' work must stay at its
/// starting value. Growth beyond a fraction of the motion's largest mechanical energy means the
/// integration is creating energy (time step too large, contact too stiff).
struct EnergyMonitor {
  double reference = 0.0;  ///< balance at the start of the run
  double scale = 0.0;      ///< largest mechanical energy of the motion seen so far
  double floor = 0.0;      ///< round-off allowance
  double potential0 = 0.0;

  static double balance(const EnergyReport& e) {
    return e.total() + e.dissipated_damping + e.dissipated_friction - e.wall_work;
  }

  void start(const World& world, const EnergyReport& e) {
    reference = balance(e);
    potential0 = e.potential_gravity;
    double weight_scale = 0.0;
    for (int s = 0; s < world.numSpheres(); ++s) weight_scale = std::max(weight_scale, world.sphereRadius(s));
    double total_mass = 0.0;
    for (ClumpId c = 0; c < world.numClumps(); ++c) total_mass += world.mass(c);
    floor = 1e-9 * std::abs(reference) + 1e-6 * total_mass * 9.81 * weight_scale + 1e-300;
    scale = 0.0;
    observe(e);
  }

  void observe(const EnergyReport& e) {
    const double motion = e.kinetic_translational + e.kinetic_rotational + e.elastic;
    scale = std::max({scale, motion, std::abs(e.potential_gravity - potential0), std::abs(e.wall_work),
                      e.dissipated_damping + e.dissipated_friction});
  }

  /// Growth beyond limit x scale, or 0.
  double growth(const EnergyReport& e, double limit) const {
    const double drift = balance(e) - reference;
    return drift > limit * std::max(scale, floor) && drift > floor ? drift : 0.0;
  }
};

struct CheckpointHeader {
  std::int64_t step = 0;
  int clumps = 0, spheres = 0, walls = 0;
  EnergyMonitor monitor;
};

void saveRunCheckpoint(const World& world, const EnergyMonitor& monitor, const std::string& path) {
  std::ostringstream out(std::ios::binary);
  out << kCheckpointMagic << "\n"
      << "step " << world.stepCount() << "\n"
      << "clumps " << world.numClumps() << " spheres " << world.numSpheres() << " walls " << world.numWalls()
      << "\n"
      << "energy " << hexNumber(monitor.reference) << " " << hexNumber(monitor.scale) << " "
      << hexNumber(monitor.floor) << " " << hexNumber(monitor.potential0) << "\n"
      << "world\n";
  world.saveCheckpoint(out);
  writeFileAtomically(path, out.str());
}

CheckpointHeader loadRunCheckpoint(World& world, const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot open the checkpoint");
  std::string line;
  if (!std::getline(in, line) || line != kCheckpointMagic)
    throw Error(path + ": not a clumpkit run checkpoint (first line is not \"" +
                std::string(kCheckpointMagic) + "\")");
  CheckpointHeader h;
  std::string word, w1, w2, w3, w4;
  std::getline(in, line);
  std::istringstream step_line(line);
  if (!(step_line >> word >> h.step) || word != "step")
    throw Error(path + ": damaged checkpoint header (step)");
  std::getline(in, line);
  std::istringstream counts(line);
  if (!(counts >> word >> h.clumps >> w1 >> h.spheres >> w2 >> h.walls))
    throw Error(path + ": damaged checkpoint header (counts)");
  std::getline(in, line);
  std::istringstream energy(line);
  if (!(energy >> word >> w1 >> w2 >> w3 >> w4) || word != "energy")
    throw Error(path + ": damaged checkpoint header (energy)");
  h.monitor.reference = std::strtod(w1.c_str(), nullptr);
  h.monitor.scale = std::strtod(w2.c_str(), nullptr);
  h.monitor.floor = std::strtod(w3.c_str(), nullptr);
  h.monitor.potential0 = std::strtod(w4.c_str(), nullptr);
  if (!std::getline(in, line) || line != "world") throw Error(path + ": damaged checkpoint header");
  if (h.clumps != world.numClumps() || h.spheres != world.numSpheres() || h.walls != world.numWalls())
    throw Error(path + ": checkpoint of a different scene (" + std::to_string(h.clumps) + " clumps, " +
                std::to_string(h.spheres) + " spheres, " + std::to_string(h.walls) +
                " walls; the scene has " + std::to_string(world.numClumps()) + ", " +
                std::to_string(world.numSpheres()) + ", " + std::to_string(world.numWalls()) + ")");
  try {
    world.loadCheckpoint(in);
  } catch (const Error& e) {
    throw Error(path + ": " + e.what());
  }
  if (world.stepCount() != h.step)
    throw Error(path + ": checkpoint header says step " + std::to_string(h.step) +
                " but the state is at step " + std::to_string(world.stepCount()));
  return h;
}

std::string stiffnessText(const MaterialDef& m) {
  if (m.contact == ContactLaw::Linear) return "normal_stiffness " + number(m.normal_stiffness) + " N/m";
  return "youngs_modulus " + number(m.youngs_modulus) + " Pa (hertz)";
}

ClumpId fastestClump(const World& world) {
  ClumpId best = -1;
  double best_energy = -1.0;
  for (ClumpId c = 0; c < world.numClumps(); ++c) {
    const double e = world.mass(c) * world.velocity(c).squaredNorm();
    if (std::isfinite(e) && e > best_energy) best_energy = e, best = c;
  }
  return best;
}

}  // namespace

std::string likelyCause(const Scene& scene, const World& world, ClumpId clump) {
  const double dt = world.timeStep(), stable = world.stableTimeStep();
  std::string material_text;
  if (clump >= 0 && static_cast<std::size_t>(clump) < scene.clumps.size()) {
    const auto material = static_cast<std::size_t>(scene.clumps[static_cast<std::size_t>(clump)].material);
    if (material < scene.materials.size()) {
      const MaterialDef& m = scene.materials[material];
      material_text = stiffnessText(m) + " of material \"" + m.name + "\"";
    }
  }
  const std::string mass_text =
      clump >= 0 && clump < world.numClumps() ? " and clump mass " + number(world.mass(clump)) + " kg" : "";
  if (dt > stable)
    return "time step " + number(dt) + " s is above the stability estimate " + number(stable) +
           " s for the stiffness" + (material_text.empty() ? "" : " (" + material_text + ")") + mass_text +
           "; use \"time_step\": \"auto\" or a step below " + number(stable) + " s";
  if (clump >= 0 && clump < world.numClumps()) {
    const double speed = world.velocity(clump).norm();
    if (std::isfinite(speed) && material_text.size() > 0)
      return "contact too soft or impact too fast: clump " + std::to_string(clump) + " moves at " +
             number(speed) + " m/s against " + material_text + mass_text +
             " (the overlap grows like speed x sqrt(mass / stiffness)); raise the stiffness or lower the "
             "speed";
  }
  return "time step " + number(dt) + " s against the stability estimate " + number(stable) +
         " s; check the initial state (overlapping clumps, extreme velocities)";
}

RunResult runScene(const Scene& scene, const RunOptions& options) {
  auto log = [&](const std::string& line) {
    if (options.log) options.log(line);
  };
  World world = buildWorld(scene, options.threads);
  RunResult result;
  result.time_step = world.timeStep();
  result.stable_time_step = world.stableTimeStep();
  result.total_steps = scene.stepsFor(result.time_step);
  if (scene.autoTimeStep()) {
    log("time step: auto = " + number(result.time_step) + " s (stability estimate " +
        number(result.stable_time_step) + " s, safety " + number(scene.world.time_step_safety) + ")");
  } else {
    log("time step: " + number(result.time_step) + " s (stability estimate " +
        number(result.stable_time_step) + " s)");
    if (result.time_step > result.stable_time_step)
      log("warning: time step " + number(result.time_step) + " s is above the stability estimate " +
          number(result.stable_time_step) + " s; the run may blow up (try \"time_step\": \"auto\")");
  }

  EnergyMonitor monitor;
  std::int64_t resume_step = -1;
  if (!options.resume_checkpoint.empty()) {
    const CheckpointHeader header = loadRunCheckpoint(world, options.resume_checkpoint);
    monitor = header.monitor;
    resume_step = header.step;
    result.first_step = header.step;
    log("resumed from " + options.resume_checkpoint + " at step " + std::to_string(header.step));
  }

  const OutputOptions& out = scene.output;
  OutputWriter writer(options.output_dir, out, resume_step);
  const bool any_output = out.energy || out.trajectory || out.vtu;
  if (resume_step < 0) {
    const EnergyReport e = world.energy();
    monitor.start(world, e);
    if (any_output) writer.write(world, e);
  }

  const std::int64_t total = result.total_steps;
  const std::int64_t check_every = std::min<std::int64_t>(out.every, 100);
  const double max_overlap = scene.world.max_overlap_ratio;
  const std::string checkpoint_path = (fs::path(options.output_dir) / kCheckpointFile).string();
  const auto start = std::chrono::steady_clock::now();
  auto fail = [&](const std::string& message) {
    result.failed = true;
    result.failure = message;
  };

  if (options.progress) options.progress(world.stepCount(), total);
  // The next step that is checked or written: the steps up to it run in one World::advance (on threads
  // one parallel region between rebuilds), which stops at a failing step itself.
  auto nextEvent = [&](std::int64_t now) {
    auto after = [now](std::int64_t every) { return (now / every + 1) * every; };
    std::int64_t next = std::min(total, after(check_every));
    if (any_output) next = std::min(next, after(out.every));
    if (out.checkpoint_every > 0) next = std::min(next, after(out.checkpoint_every));
    return next;
  };
  while (world.stepCount() < total && !result.failed) {
    const std::int64_t now = world.stepCount();
    const StepStats stats = world.advance(static_cast<int>(nextEvent(now) - now));
    const std::int64_t n = world.stepCount();
    if (stats.non_finite) {
      fail("step " + std::to_string(n) + ": non-finite value (NaN or infinity) in clump " +
           std::to_string(stats.bad_clump) + "; likely cause: " + likelyCause(scene, world, stats.bad_clump));
      break;
    }
    if (stats.max_overlap_ratio > max_overlap) {
      fail("step " + std::to_string(n) + ": clump " + std::to_string(stats.bad_clump) + " overlaps by " +
           number(stats.max_overlap_ratio) + " of a sphere radius (limit max_overlap_ratio " +
           number(max_overlap) + "); likely cause: " + likelyCause(scene, world, stats.bad_clump));
    }
    const bool output_now = any_output && (n % out.every == 0 || n == total || result.failed);
    if (output_now || n % check_every == 0) {
      const EnergyReport e = world.energy();
      if (!result.failed) {
        if (const double growth = monitor.growth(e, scene.failure.energy_growth_limit); growth > 0.0) {
          const ClumpId clump = fastestClump(world);
          fail("step " + std::to_string(n) + ": energy grew by " + number(growth) +
               " J without work input (limit energy_growth_limit " +
               number(scene.failure.energy_growth_limit) + " x largest mechanical energy " +
               number(monitor.scale) + " J); fastest clump " + std::to_string(clump) +
               "; likely cause: " + likelyCause(scene, world, clump));
        }
        monitor.observe(e);
      }
      if (output_now || (result.failed && any_output)) writer.write(world, e);
    }
    if (!result.failed && out.checkpoint_every > 0 && n % out.checkpoint_every == 0) {
      saveRunCheckpoint(world, monitor, checkpoint_path);
      result.checkpoint = checkpoint_path;
    }
    if (options.progress) options.progress(n, total);
  }
  result.steps_done = world.stepCount();
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const double steps = static_cast<double>(result.steps_done - result.first_step);
  if (result.seconds > 0.0 && steps > 0.0)
    log("ran " + std::to_string(result.steps_done - result.first_step) + " steps in " +
        number(result.seconds) + " s: " + number(steps * world.numSpheres() / result.seconds) +
        " sphere-steps/s on " + std::to_string(options.threads > 0 ? options.threads : scene.world.threads) +
        " thread(s)");
  if (steps > 0.0)
    log("neighbour lists: " + std::to_string(world.stageTimes().rebuilds) + " rebuilds (" +
        std::to_string(world.stageTimes().rebuilds_for_clumps) + " for clumps, " +
        std::to_string(world.stageTimes().rebuilds_for_walls) + " for walls, " +
        std::to_string(world.stageTimes().rebuilds_for_skin) + " to thin the skin, " +
        std::to_string(world.stageTimes().rebuilds_forced) + " forced), skin " + number(world.verletSkin()) +
        " m" + (scene.world.verlet_skin > 0.0 ? "" : " (automatic)") +
        (world.stageTimes().sorted_splits > 0
             ? ", threads in slabs after " + std::to_string(world.stageTimes().sorted_splits) + " of them"
             : ""));
  if (steps > 0.0) {
    const StageTimes& t = world.stageTimes();
    log("stages (wall s): integrate " + number(t.integrate) + ", broad phase " + number(t.broad_phase) +
        ", contacts " + number(t.contacts) + ", force sums " + number(t.reduce));
  }
  return result;
}

}  // namespace clumpkit::dem
