// SPDX-License-Identifier: GPL-3.0-or-later
// Specimen preparation and laboratory compaction (static pressing, Superpave gyratory) of clump mixtures.
#pragma once

#include "clumpkit/compact/mixture_config.hpp"
#include "clumpkit/compact/volumetrics.hpp"

#include <string>
#include <vector>

namespace clumpkit::compact {

/// One row of compaction.csv (per gyration, or per load step for static pressing).
struct CompactionRow {
  int gyration = 0;  ///< gyration number (static: load step)
  double time = 0.0, height_mm = 0.0, solid_fraction = 0.0, gmm_percent = 0.0, air_voids = 0.0;
  double coordination_number = 0.0, mean_contact_force = 0.0;
  double vma = 0.0, vfa = 0.0;       ///< voids in the mineral aggregate, voids filled with asphalt (0-1)
  double platen_pressure_kpa = 0.0;  ///< the platen's mean pressure over the gyration (static: the step)
  double shear_stress_kpa = 0.0;     ///< gyratory shear stress 2 M / (A h) from the mould's moment M
  double film_thickness_mm = 0.0;    ///< mastic film ("film" model; 0 otherwise)
  double fabric_anisotropy = 0.0;    ///< contact-normal fabric, sqrt(3/2 a:a) with a = 15/2 dev <n n>
};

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

/// Runs the whole job (library, stones, placement, settling, compaction, outputs) and returns the rows.
std::vector<CompactionRow> runCompaction(const MixtureConfig& config, const CompactionOptions& options);

/// The default shape library: share/clumpkit/stones of the install this library belongs to, or data/stones
/// of the source tree it was built from.
std::string defaultShapeLibrary();

}  // namespace clumpkit::compact
