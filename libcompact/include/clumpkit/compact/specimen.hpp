// SPDX-License-Identifier: GPL-3.0-or-later
// Specimen preparation: the shape library at each size class's fidelity, the stone list of a mixture (its
// gradation sampled), the stones poured into a tall column in the mould, and the world built from them
// (mould, platens, stones, mastic). Lengths in m unless a name says mm; masses in g where a name says so.
#pragma once

#include "clumpkit/compact/compactor.hpp"
#include "clumpkit/compact/mastic_film.hpp"
#include "clumpkit/compact/mixture_config.hpp"
#include "clumpkit/compact/volumetrics.hpp"

#include "clumpkit/clump/clump.hpp"
#include "clumpkit/clump/mass_properties.hpp"
#include "clumpkit/dem/world.hpp"

#include <cstdint>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <vector>

namespace clumpkit::compact {

/// A shape of the library: its spheres and mass properties in its own units, plus the intermediate
/// principal extent that maps it onto a sieve size.
struct StoneShape {
  std::string name;
  clump::Spheres spheres;      ///< own units
  clump::MassProperties mass;  ///< per unit density, own units
  double size = 0.0;           ///< intermediate principal extent, own units
  double unit_m = 1e-3;        ///< metres per unit
};

/// Target IoU for a class: linear in size between the cut-off and the top size (fine stones get fewer
/// spheres, since they matter less to the skeleton and cost the same per sphere).
double classTargetIou(const MixtureConfig& config, double class_upper_mm);

/// Every shape of the mixture's library (MixtureConfig::shapes: a folder of meshes and clumpkit-clump
/// files, or "spheres") at one fidelity level, meshes converted to clumps once and cached in `cache_dir` by
/// content and fidelity. Throws InputError for an empty or unreadable library.
std::vector<StoneShape> loadShapeLibrary(const MixtureConfig& config, double target_iou,
                                         const std::string& cache_dir, int threads);

/// A stone of the specimen: a library shape scaled to its sieve size.
struct Stone {
  int size_class = 0;
  int shape = 0;                        ///< index into its class's library
  double scale = 1.0;                   ///< template units to metres
  double bound_m = 0.0;                 ///< bounding radius about the centre of mass
  double volume_m3 = 0.0;               ///< the shape's (mesh) volume, scaled
  std::vector<dem::SphereDef> members;  ///< about the centre of mass, template frame, m
};

/// The stones of a mixture's specimen and what they add up to.
struct StoneList {
  std::vector<SizeClass> classes;                ///< above the cut-off
  std::vector<std::vector<StoneShape>> library;  ///< per class: the shapes at the class's fidelity
  std::vector<StoneSpec> specs;                  ///< as sampled (sampleStones)
  std::vector<Stone> stones;                     ///< one per spec
  double target_mass_g = 0.0;                    ///< of the stones, as the specimen asks
  double mass_g = 0.0, volume_m3 = 0.0;          ///< of the stones as sampled
  double largest_size = 0.0;                     ///< m: the largest stone's sieve size
  std::vector<int> class_stones, class_spheres;  ///< per class
  std::vector<double> class_mass_g;              ///< per class
  SpecimenVolumes volumes;                       ///< the mix's volumes with these stones
  const StoneShape& shapeOf(const Stone& stone) const;
};

/// The stone list of a mixture: its size classes above the cut-off, each class's library at the class's
/// fidelity (`cache_dir`, `threads`: loadShapeLibrary), and the stones of the specimen's mass (a height
/// target: the mass at a typical compacted density) sampled with the mixture's seed. Throws InputError
/// when no stone is coarser than the cut-off or the largest stone does not fit the mould. `observer`
/// hears the library's loading ("library", in classes).
StoneList prepareStones(const MixtureConfig& config, const std::string& cache_dir, int threads,
                        ProcedureObserver* observer = nullptr);

/// The stones poured into a tall column inside the mould.
struct Pour {
  std::vector<dem::Quat> orientations;  ///< per stone: template frame to world, uniformly random
  std::vector<dem::Vec3> positions;     ///< per stone: its centre of mass, m
  double column_top = 0.0;              ///< m: the top of the highest stone's bounding sphere
};

/// Places the stones without overlap of their member spheres (in random orientations) in a tall column
/// inside a mould of `mould_radius` standing on z = 0, in a seeded random order of sizes, at random
/// positions: a mixed column, as a laboratory pours a mixed batch (placing the largest first would build a
/// column graded from coarse at the bottom to fine at the top). Testing the member spheres rather than
/// bounding spheres lets elongated and flat stones nest, so the column comes out denser and shorter. Member
/// radii are grown by 2 %, so no stones touch at t = 0, and by half of `bond_gap` (a mastic's gap, m), so
/// no bonds form in the air; each stone's bounding sphere, grown alike, stays inside the mould and above
/// z = 0. Throws InputError naming `mould_field` when a stone cannot fit.
Pour pourStones(const std::vector<Stone>& stones, double mould_radius, double bond_gap, std::mt19937_64& rng,
                const std::string& mould_field = "/mould/diameter_mm");

/// The stones' material: the mixture's stone with its mastic; a film takes the viscosity at the
/// preparation's time scale (a gyration of the default period) and twice the loose film thickness as its
/// gap.
dem::MaterialDef stoneMaterial(const MixtureConfig& config);

/// A specimen ready to settle: the world with its stones poured in the mould, the walls, and what the
/// measurements need to know of each clump. The world lives on the heap, so a Specimen can move (into a
/// container, out of a function) while a Compactor refers to its world.
struct Specimen {
  explicit Specimen(const dem::WorldDef& def = {});

  std::unique_ptr<dem::World> owned_world;  ///< on the heap, so its address survives a move of the Specimen
  dem::World& world;                        ///< *owned_world
  dem::MaterialId stone_material = 0, steel = 0;
  dem::WallId bottom = 0, mould = 0, platen = 0;  ///< z = 0 plane, cylinder, top plane (fixed until seated)
  double mould_radius = 0.0;                      ///< m
  std::vector<int> clump_class;                   ///< per clump id: its size class
  std::vector<dem::Vec3> long_axis;  ///< per clump id: its longest axis (smallest moment), template frame
  double poured_angle_deg = 0.0;     ///< the stones' long axes above the horizontal as poured
  int spheres = 0;
  double loose_film = 0.0;                   ///< m: the film on free stones ("film" mastic; else 0)
  double preparation_viscosity_scale = 1.0;  ///< the film's viscosity scale in the preparation
  std::optional<MasticFilm::Settings> film;  ///< the "film" mastic's, else none
  /// A compactor of this world: its meter (the stones' volumes, the mould's diameter, the clumps' classes),
  /// its film and a stability check at the mixture's max_overlap_ratio.
  Compactor compactor(const StoneList& stones, const MixtureConfig& config);
};

/// The world of a mixture's specimen (World, materials, the stones poured with the mixture's seed in
/// bottom-to-top clump order, then the bottom platen, the mould and the top platen 10 mm above the column)
/// on `threads` threads (not bound: dem::bindThreads is the caller's choice).
Specimen buildSpecimen(const MixtureConfig& config, const StoneList& stones, int threads);

}  // namespace clumpkit::compact
