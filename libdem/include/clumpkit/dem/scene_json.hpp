// SPDX-License-Identifier: BSD-3-Clause
// The scene JSON (`clumpkit run SCENE.json`): materials, clump templates, clumps, walls, time step and
// output. Every key is documented in docs/formats/scene.md. Units: SI. Paths inside a scene are relative
// to the scene file. Every error throws dem::Error whose message starts with the file and the JSON pointer of
// the offending field, for example `scene.json: /materials/stone/density: must be a positive number`.
#pragma once

#include "clumpkit/dem/world.hpp"

#include <cstdint>
#include <string>
#include <vector>

namespace clumpkit::dem {

/// The scene's "output" block. Steps are counted from the start of the run (step 0 is the initial state).
struct OutputOptions {
  std::int64_t every = 100;           ///< write energy/trajectory/VTU rows every this many steps
  bool energy = true;                 ///< energy.csv
  bool trajectory = true;             ///< trajectory.csv
  bool vtu = false;                   ///< particles/walls/contacts VTU frames plus .pvd collections
  std::int64_t checkpoint_every = 0;  ///< 0 = no checkpoints
};

/// Failure thresholds the run loop checks (beyond WorldDef::max_overlap_ratio, checked every step).
struct FailureOptions {
  /// The run stops when total energy + dissipated - wall work has grown by more than this fraction of the
  /// largest mechanical energy of the motion seen so far (energy created from nothing: an unstable step).
  double energy_growth_limit = 0.25;
};

/// A parsed scene. Materials, shapes and walls are stored in the order the World receives them, so ids
/// are indices; `clumps[i]` becomes clump id i (the id in trajectory.csv).
struct Scene {
  std::string file;  ///< the scene file as given (used in messages)
  WorldDef world;    ///< time_step <= 0 means "auto"
  std::vector<MaterialDef> materials;
  std::vector<ClumpShapeDef> shapes;  ///< one per template, in the order of the "templates" object
  std::vector<ClumpDef> clumps;
  std::vector<WallDef> walls;
  std::int64_t steps = 0;  ///< > 0 when "steps" was given
  double duration = 0.0;   ///< > 0 when "duration" was given (seconds)
  OutputOptions output;
  FailureOptions failure;

  bool autoTimeStep() const { return world.time_step <= 0.0; }
  /// Steps to run with time step `dt` ("steps", or ceil(duration / dt)).
  std::int64_t stepsFor(double dt) const;
};

/// Reads and validates a scene file; template files are read relative to its folder.
Scene loadScene(const std::string& path);
/// Same, from JSON text. `file` names the source in messages; `base_dir` resolves template paths.
Scene parseScene(const std::string& json_text, const std::string& file, const std::string& base_dir);

/// Reads a "clumpkit-clump" template file into a shape (SI units: `units` overrides a missing
/// source.units; "mm", "cm" and "m" are known). Mass properties stay per unit density.
ClumpShapeDef loadClumpTemplate(const std::string& path, const std::string& units = "");

/// Builds the World (materials, shapes, clumps, walls in scene order). `threads` > 0 overrides the
/// scene's thread count. Throws Error (naming the scene and the item) when the World rejects a definition.
World buildWorld(const Scene& scene, int threads = 0);

}  // namespace clumpkit::dem
