// SPDX-License-Identifier: GPL-3.0-or-later
// What a compaction measures on a specimen in its mould: the rows of compaction.csv (height, volumetrics,
// contacts, the platen's pressure, the mould's shear stress), the contacts and their fabric, the top of the
// stones, their kinetic energy and orientation, and the solid fraction of the specimen's core. SI units
// unless a name says mm or kPa.
#pragma once

#include "clumpkit/compact/volumetrics.hpp"

#include "clumpkit/dem/world.hpp"

#include <vector>

namespace clumpkit::compact {

class MasticFilm;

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
  /// Mean contacts of a stone per size class (coordination.csv). Not in compaction.csv nor in a
  /// checkpoint: empty for the rows a resumed run read back.
  std::vector<double> class_coordination;
};

struct ContactSummary {
  double coordination = 0.0, mean_force = 0.0;  ///< contacts per stone; N per touching stone pair
  std::vector<double> class_coordination;       ///< mean contacts of a stone, per size class
  /// Contact-normal fabric: F = <n n> over the touching member-sphere pairs between stones, and its
  /// anisotropy sqrt(3/2 a:a) with a = 15/2 dev(F) (0 isotropic; Ouadfel and Rothenburg 2001).
  double fabric_anisotropy = 0.0, fabric_zz = 0.0;
};

/// Clump pairs in contact (several sphere contacts make one), their forces, and the fabric of the sphere
/// contacts. `clump_class[id]` is the size class of clump id (clumps beyond it count in no class).
ContactSummary summariseContacts(const dem::World& world, const std::vector<int>& clump_class, int classes);

/// Highest point of any member sphere, m.
double topOfParticles(const dem::World& world);

/// Translational plus rotational kinetic energy of all clumps, J.
double kineticEnergy(const dem::World& world);

/// Angle of a direction above the horizontal plane, degrees.
double angleAboveHorizontalDeg(const dem::Vec3& a);

/// Mean angle of the stones' long axes above the horizontal plane, degrees (33 for random orientations;
/// 0 for stones lying flat). `long_axis[id]` is clump id's longest axis in its template frame.
double longAxisAngleDeg(const dem::World& world, const std::vector<dem::Vec3>& long_axis);

/// The core of a specimen: a cylinder on the mould axis, clear of the mould wall and of the platens (or the
/// free surface) by a band of a few stone sizes, where the walls no longer order the packing. m.
struct Core {
  double radius = 0.0, z_low = 0.0, z_high = 0.0;
  bool empty() const { return !(radius > 0.0 && z_high > z_low); }
};

/// The core of a specimen between `bottom` and `top` in a mould of `mould_radius`, `band` clear of each.
Core coreOf(double mould_radius, double bottom, double top, double band);

/// Stone fraction of the core, sampled on a regular lattice of points (a point held by several member
/// spheres counts once, so overlaps inside a clump or between stones do not count twice). NaN for an
/// empty core.
double coreSolidFraction(const dem::World& world, const Core& core);

/// Measures the rows of compaction.csv. It holds what the world does not know (the mix's volumes, the
/// mould's diameter as the mixture gives it, each clump's size class) and the platen's pressure and the
/// mould's shear stress sampled over the steps since the last row, which a row reports as their means.
class CompactionMeter {
 public:
  /// `clump_class` per clump id (may be empty: no per-class coordination), `classes` the number of classes.
  CompactionMeter(const SpecimenVolumes& volumes, double mould_diameter_mm, std::vector<int> clump_class,
                  int classes);

  /// Adds the platen's pressure now (its normal force over the mould's section) to the next row's mean.
  void samplePressure(const dem::World& world, dem::WallId platen);
  /// Adds the gyratory shear stress now, 2 M / (A h) with M the moment the specimen puts on the mould about
  /// the horizontal axis normal to its plane of tilt (Guler et al. 2000, as SGC shear sensors report it);
  /// nothing while the mould stands upright.
  void sampleShear(const dem::World& world, dem::WallId mould, dem::WallId platen);

  /// The row now: the height is the platen's. With a `film` (not owned) %Gmm and the air voids are measured
  /// on the lattice of the specimen and the film retargeted (MasticFilm::measure, `ramp_film`); without,
  /// they come from the mass balance at the height. Resets the pressure and shear means; the pressure is
  /// sampled now when no step was.
  CompactionRow measure(dem::World& world, dem::WallId mould, dem::WallId platen, MasticFilm* film, int index,
                        bool ramp_film = false);

  const SpecimenVolumes& volumes() const { return volumes_; }
  const std::vector<int>& clumpClass() const { return clump_class_; }
  int classes() const { return classes_; }

 private:
  SpecimenVolumes volumes_;
  double mould_diameter_mm_ = 0.0, mould_area_ = 0.0;  ///< mm; m^2
  std::vector<int> clump_class_;
  int classes_ = 0;
  double pressure_sum_ = 0.0, shear_sum_ = 0.0;
  long long pressure_samples_ = 0, shear_samples_ = 0;
};

}  // namespace clumpkit::compact
