// SPDX-License-Identifier: GPL-3.0-or-later
// The whole compaction job of `clumpkit compact`, from a mixture file's config to its output folder. Its
// pieces are libraries of their own: specimen.hpp (preparation), procedures.hpp (settle, seat, static,
// gyratory), measurements.hpp (the rows), mastic_film.hpp.
#pragma once

#include "clumpkit/compact/measurements.hpp"
#include "clumpkit/compact/mixture_config.hpp"
#include "clumpkit/compact/volumetrics.hpp"

#include <string>
#include <vector>

namespace clumpkit::compact {

/// Shear rate of a gyration, 1 / s: the tilted mould shears the specimen by tan(angle), in a direction that
/// turns once per period.
double gyrationShearRate(double angle_deg, double period_s);

/// The inertial number I = rate d / sqrt(p / rho) (GDR MiDi 2004) of grains of size d (m) and density rho
/// (kg / m^3) sheared at `rate` (1 / s) under the pressure p (Pa). Below about 1e-3 a granular material
/// deforms quasi-statically and the rate drops out; above it the grains' inertia shapes the result
/// (docs/formats/mixture.md, "Gyration speed").
double inertialNumber(double rate, double size_m, double pressure_pa, double density);

struct CompactionOptions {
  std::string output_dir = "compaction";
  int threads = 1;
  std::string resume;  ///< checkpoint to continue from (empty: start afresh)
};

/// Runs the whole job (library, stones, placement, settling, compaction, outputs, checkpoints) and returns
/// the rows of compaction.csv.
std::vector<CompactionRow> runCompaction(const MixtureConfig& config, const CompactionOptions& options);

/// The default shape library: share/clumpkit/stones of the install this library belongs to, or data/stones
/// of the source tree it was built from.
std::string defaultShapeLibrary();

}  // namespace clumpkit::compact
