// SPDX-License-Identifier: GPL-3.0-or-later
// Sphere-packing generators that turn a closed mesh into a clump, stopping at the user's error targets.
#pragma once

#include "clumpkit/clump/clump.hpp"
#include "clumpkit/clump/mass_properties.hpp"
#include "clumpkit/clump/mesh.hpp"
#include "clumpkit/clump/metrics.hpp"

#include <cstdint>
#include <string>
#include <vector>

namespace clumpkit::clump {

enum class Method {
  Cover,     ///< default: greedy cover on exact signed-distance maximal balls, then protrusion optimisation
  Edt,       ///< CLUMP's voxel Euclidean distance transform greedy
  Ferellec,  ///< Ferellec-McDowell, exact closed-form radius
  Favier     ///< spheres on the long principal axis
};

const char* methodName(Method method);
Method methodFromName(const std::string& name);  ///< throws Error for an unknown name

/// Targets: any that is set (> 0) must be met; the result is the fewest spheres meeting all of them.
struct GenerateOptions {
  Method method = Method::Cover;
  double target_iou = 0.0;        ///< e.g. 0.9; 0 = unset
  double target_hausdorff = 0.0;  ///< fraction of d_eq; 0 = unset
  int max_spheres = 0;            ///< 0 = generator default cap
  double min_radius = 0.0;        ///< absolute in mesh units (apps convert fractions of d_eq)
  std::uint64_t seed = 1;
  // Method-specific knobs (0 = method default).
  int edt_div = 0;             ///< EDT: voxels along the longest side
  double edt_overlap = 0.0;    ///< EDT: overlap in (0,1)
  double ferellec_dmin = 0.0;  ///< Ferellec: minimum distance from sphere to surface points covered
  double ferellec_pmax = 0.0;  ///< Ferellec: fraction of surface vertices to cover
  int threads = 1;
};

struct GenerateResult {
  Spheres spheres;
  Metrics metrics;                   ///< measured with measure(), seconds = generation wall time
  bool reached_max_spheres = false;  ///< the cap was reached before every target was met
  std::vector<std::string> warnings;
};

/// Deterministic for a given options.seed (and independent of options.threads).
GenerateResult generate(const Mesh& mesh, const MassProperties& mesh_mass, const GenerateOptions& options);

}  // namespace clumpkit::clump
