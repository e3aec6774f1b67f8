// SPDX-License-Identifier: GPL-3.0-or-later
// The subcommand table: each subcommand lives in its own file and registers its options and action.
#pragma once

#include "clumpkit/compact/error.hpp"

#include <CLI/CLI.hpp>

#include <string>

namespace clumpkit::app {

/// Bad input from the user (arguments, files): reported with exit code 2.
using compact::InputError;

/// Each sets up `sub` (options, description) and its callback. The callback may throw; main() maps
/// input errors (compact::InputError, clump::Error, dem::Error) to exit code 2 and a stopped simulation
/// (compact::SimulationStopped) to 3.
void setupMakeStones(CLI::App& sub);
void setupMesh2Clump(CLI::App& sub);
void setupRun(CLI::App& sub);
void setupAccuracy(CLI::App& sub);
void setupCompact(CLI::App& sub);

struct Command {
  const char* name;
  const char* summary;
  void (*setup)(CLI::App&);
};

inline const Command kCommands[] = {
    {"make-stones", "Generate seeded synthetic stone meshes (STL, OBJ, PLY) of known volume",
     setupMakeStones},
    {"mesh2clump", "Convert a mesh (or a folder of meshes) into a clump template, with measured fidelity",
     setupMesh2Clump},
    {"run", "Run a DEM scene (JSON) and write energy, trajectories and VTU frames", setupRun},
    {"accuracy", "Run the integrator accuracy suite and write CSV and SVG of error against cost",
     setupAccuracy},
    {"compact", "Build a specimen from a gradation and compact it (Superpave gyratory or static)",
     setupCompact},
};

/// A command that finished with a specific exit code and message (for example 3: a run stopped by a
/// numerical failure). main() prints the message and returns the code.
struct ExitCode {
  int code = 1;
  std::string message;
};

}  // namespace clumpkit::app
