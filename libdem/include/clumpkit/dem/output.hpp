// SPDX-License-Identifier: BSD-3-Clause
// Run outputs: energy.csv and trajectory.csv (streamed, flushed at every row block), VTU frames of particles,
// walls and contacts with ParaView .pvd collections (rewritten atomically after every frame, so a killed run
// stays viewable). Whole files are written to a temporary name in the same folder and renamed.
#pragma once

#include "clumpkit/dem/scene_json.hpp"
#include "clumpkit/dem/world.hpp"

#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

namespace clumpkit::dem {

/// The exact column lists (docs/formats/scene.md, "Outputs").
extern const char* const kEnergyCsvHeader;
extern const char* const kTrajectoryCsvHeader;

/// 17 significant digits (printf "%.17g"): reads back as the same double.
std::string formatNumber(double value);

/// Writes `content` to a temporary file next to `path`, then renames it over `path`. Throws Error.
void writeFileAtomically(const std::string& path, const std::string& content);

/// One energy.csv row (no newline) and the trajectory.csv rows of every clump at the world's current step.
std::string energyCsvRow(std::int64_t step, double time, const EnergyReport& energy);
std::string trajectoryCsvRows(const World& world);

/// VTU (VTK XML unstructured grid, ASCII) documents of the world's current state.
/// Particles: one vertex per member sphere with point data radius, clump_id, velocity (of the sphere's
/// centre) and force (sum of the contact forces on that sphere).
std::string particlesVtu(const World& world);
/// Walls: plane as a square and disk as a 64-gon, cylinder as 64 quads over the particles' axial extent.
/// Planes and cylinders are infinite, so their drawn size follows the particles' bounding box.
std::string wallsVtu(const World& world);
/// Contacts as lines between sphere centres (sphere to contact point for walls), cell data force (on
/// the first clump), force_magnitude and overlap: the force chains.
std::string contactsVtu(const World& world);

/// A ParaView collection: (time, file) frames, written atomically as a whole each time.
class PvdCollection {
 public:
  struct Frame {
    double time = 0.0;
    std::int64_t step = 0;
    std::string file;  ///< relative to the .pvd's folder
  };
  explicit PvdCollection(std::string path) : path_(std::move(path)) {}
  /// Reads a collection this class wrote; missing file = empty collection.
  static PvdCollection read(const std::string& path);
  void add(const Frame& frame) { frames_.push_back(frame); }
  /// Drops frames after `step` (used when resuming from a checkpoint).
  void truncateAfter(std::int64_t step);
  void write() const;
  std::string xml() const;
  const std::vector<Frame>& frames() const { return frames_; }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  std::vector<Frame> frames_;
};

/// Writes a run's outputs into a folder. With `resume_step` >= 0 the existing outputs are kept up to and
/// including that step and later rows/frames are dropped, so a resumed run's files equal an uninterrupted
/// run's. Throws Error on I/O problems.
class OutputWriter {
 public:
  OutputWriter(const std::string& dir, const OutputOptions& options, std::int64_t resume_step = -1);
  ~OutputWriter();
  OutputWriter(const OutputWriter&) = delete;
  OutputWriter& operator=(const OutputWriter&) = delete;

  /// Writes the world's current state (step = world.stepCount()) to every enabled output.
  void write(const World& world);
  /// Same, using an energy report the caller already has.
  void write(const World& world, const EnergyReport& energy);

  std::string energyPath() const;
  std::string trajectoryPath() const;

 private:
  std::string dir_;
  OutputOptions options_;
  std::FILE* energy_ = nullptr;
  std::FILE* trajectory_ = nullptr;
  PvdCollection particles_pvd_, walls_pvd_, contacts_pvd_;
};

}  // namespace clumpkit::dem
