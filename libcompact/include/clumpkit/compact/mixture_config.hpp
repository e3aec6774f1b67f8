// SPDX-License-Identifier: GPL-3.0-or-later
// The mixture JSON of `clumpkit compact`: gradation, shape library, specimen, materials and procedure.
// Every key is documented in docs/formats/mixture.md. Lengths in the file are in mm (keys say so),
// pressures in kPa, times in s; the simulation itself runs in SI units.
#pragma once

#include "clumpkit/compact/mixture.hpp"

#include "clumpkit/dem/world.hpp"

#include <cstdint>
#include <string>
#include <vector>

namespace clumpkit::compact {

/// Settle: the poured specimen only (no platen load), e.g. to measure a loose packing.
enum class ProcedureType { Gyratory, Static, Settle };

/// The "mastic" object. "film": the mastic (fines below the cut-off plus binder) as a viscous film on the
/// stones whose thickness follows from its volume (docs/formats/mixture.md, "Mastic"); "linear" and
/// "burgers": a bond between stones closer than gap_mm, with constants per member-sphere pair (N/m, N s/m).
struct MasticConfig {
  dem::MasticDef def;  ///< SI (def.gap in m); model None = no bond
  double gap_mm = 0.5;
  // film
  double viscosity_pa_s =
      1000.0;                    ///< the mastic's viscosity at the compaction temperature and the lab's rate
  double modulus_kpa = 25000.0;  ///< the film cushion's modulus (its resistance to being squeezed), kPa
  double min_gap_mm = 0.075;     ///< thinnest film: the filler (passing 0.075 mm) keeps the stones apart
  double lab_period_s = 2.0;  ///< the laboratory's gyration (30 per minute), for the viscosity's time scale
  double friction = 0.5;      ///< the fines' internal friction in the film (a sand mortar's, lubricated)
  double remoulding = 10.0;   ///< the compression a film sheared by its thickness lets flow away, per unit
  /// Air voids (fraction) below which they no longer connect: the squeezed film drains in proportion below.
  double interconnected_air_voids = 0.07;
  bool film() const { return def.model == dem::MasticModel::Film; }
};

struct ProcedureConfig {
  ProcedureType type = ProcedureType::Gyratory;
  int gyrations = 100;
  double pressure_kpa = 600.0;
  double angle_deg = 1.25;
  double period_s = 0.01;  ///< one gyration; fast by default (docs/formats/mixture.md, "Gyration speed")
  /// During the gyrations the servo platen moves at most this fraction of the specimen's height per
  /// gyration (docs/formats/mixture.md, "The platen's speed").
  double max_strain_per_gyration = 0.05;
  double ramp_s = 0.05, hold_s = 0.05;  ///< static: ramp to the pressure, then hold
  int load_steps = 50;                  ///< static: rows in compaction.csv
  int n_ini = 8, n_des = 100, n_max = 160;
};

/// s: the gyration period whose time scales the preparation takes (the settling's and the seat's film
/// viscosity, the seat's load ramp) and a static press: the default period_s, so that the specimen seated
/// before the first gyration is the same at any period_s.
inline constexpr double kPreparationPeriod = ProcedureConfig{}.period_s;

/// A laboratory compaction curve to compare with (and to draw over the simulated one): %Gmm against N.
struct LaboratoryCurve {
  std::string source;
  std::vector<double> gyrations, gmm_percent;
  bool empty() const { return gyrations.empty(); }
};

struct VolumetricsConfig {
  double gmm = 0.0;             ///< maximum specific gravity of the mix; 0 = from gsb and binder
  double gsb = 2.65;            ///< bulk specific gravity of the aggregate
  double binder_percent = 5.0;  ///< by total mix mass
  double gb = 1.03;             ///< binder specific gravity
};

struct FidelityConfig {
  double iou_at_top_size = 0.90;  ///< target IoU for the largest stones
  double iou_at_cutoff = 0.80;    ///< target IoU at the cut-off size (linear in size between)
  int max_spheres = 40;
};

struct MixtureConfig {
  std::string file;
  std::string description;  ///< free text: what the mixture is and where its facts come from
  /// Hash of everything that shapes the specimen and its dynamics: the file without the gyration counts
  /// and outputs, which a resumed compaction may change (more gyrations, other frames).
  std::string fingerprint;
  /// The same without the procedure: what a settled specimen depends on (its checkpoint, settled.bin, may
  /// start any procedure).
  std::string specimen_fingerprint;
  Gradation gradation;
  std::string shapes;  ///< folder of meshes / clumpkit-clump files, or "spheres"
  double cutoff_mm = 2.36;
  double mould_diameter_mm = 100.0;
  double specimen_mass_g = 0.0, specimen_height_mm = 0.0;  ///< one of them
  dem::MaterialDef stone;
  MasticConfig mastic;
  ProcedureConfig procedure;
  VolumetricsConfig volumetrics;
  FidelityConfig fidelity;
  LaboratoryCurve laboratory;
  double time_step = 0.0;  ///< s; 0 = auto
  double time_step_safety =
      0.5;  ///< fraction of the critical step that "auto" uses (docs/formats/mixture.md, "Time step")
  /// A member-sphere overlap beyond this fraction of the smaller radius stops the run. A check, not a
  /// part of the dynamics, so it is left out of the fingerprints: a stopped run may resume with another.
  double max_overlap_ratio = 0.5;
  double settle_kinetic_energy = 1e-6;  ///< J per stone: settling stops below this mean kinetic energy
  double settle_max_s = 1.0;
  bool vtu = true;
  std::uint64_t seed = 1;
};

/// Reads and validates a mixture file; relative paths are resolved against the file's folder.
MixtureConfig loadMixture(const std::string& path);
MixtureConfig parseMixture(const std::string& json_text, const std::string& file,
                           const std::string& base_dir);

}  // namespace clumpkit::compact
