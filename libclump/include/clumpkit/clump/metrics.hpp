// SPDX-License-Identifier: GPL-3.0-or-later
// Fidelity of a clump against its mesh, measured independently of any generator's own grid.
#pragma once

#include "clumpkit/clump/clump.hpp"
#include "clumpkit/clump/mass_properties.hpp"
#include "clumpkit/clump/mesh.hpp"

#include <cstdint>

namespace clumpkit::clump {

/// Lengths are absolute (mesh units); divide by d_eq for fractions.
struct Metrics {
  double iou = 0.0;            ///< |mesh and union| / |mesh or union|
  double volume_ratio = 0.0;   ///< union volume (overlaps counted once) / mesh volume
  double hausdorff = 0.0;      ///< two-sided Hausdorff distance between the surfaces
  double mean_distance = 0.0;  ///< mean two-sided surface distance
  double d_eq = 0.0;
  double inertia_error = 0.0;   ///< max relative principal-moment error of the union against the mesh
  double axis_angle_deg = 0.0;  ///< largest angle between matching principal axes
  double min_radius = 0.0;
  int n_spheres = 0;
  double seconds = 0.0;       ///< generation time (filled by the generator)
  MassProperties union_mass;  ///< the union's own mass properties (per unit density)
};

struct MeasureOptions {
  int grid = 96;                ///< cells along the longest side for the volume integrals
  int surface_samples = 20000;  ///< points per surface for the distances
  std::uint64_t seed = 12345;
};

/// Mass properties of a union of spheres, overlaps counted once (grid integration over `grid` cells along
/// the longest side, with exact per-cell sphere coverage near boundaries).
MassProperties unionMassProperties(const Spheres& spheres, int grid = 128);

Metrics measure(const Mesh& mesh, const MassProperties& mesh_mass, const Spheres& spheres,
                const MeasureOptions& options = {});

}  // namespace clumpkit::clump
