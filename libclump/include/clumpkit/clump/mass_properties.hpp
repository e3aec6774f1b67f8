// SPDX-License-Identifier: GPL-3.0-or-later
// Exact mass properties of a closed triangle mesh (divergence theorem over the tetrahedra of its faces).
#pragma once

#include "clumpkit/clump/mesh.hpp"

#include <Eigen/Core>

namespace clumpkit::clump {

/// All values per unit density and in the mesh's units: volume L^3, inertia L^5.
struct MassProperties {
  double volume = 0.0;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();             ///< about the centroid, mesh axes
  Eigen::Vector3d principal_moments = Eigen::Vector3d::Zero();   ///< ascending
  Eigen::Matrix3d principal_axes = Eigen::Matrix3d::Identity();  ///< columns, right-handed, match moments
  double d_eq = 0.0;                                             ///< equivalent sphere diameter (6V/pi)^(1/3)
};

/// Exact for the polyhedron. Coordinates are shifted to a vertex-mean origin in double before summing so
/// that meshes far from the origin lose no precision. Throws Error if the volume is not positive.
MassProperties computeMassProperties(const Mesh& mesh);

/// Principal moments and axes of a symmetric inertia tensor (ascending, right-handed columns).
void principalFrame(const Eigen::Matrix3d& inertia, Eigen::Vector3d* moments, Eigen::Matrix3d* axes);

struct ShapeDescriptors {
  double length_L = 0.0, width_I = 0.0, thickness_S = 0.0;  ///< extents along the principal axes
  double elongation = 0.0;                                  ///< I / L (Zingg)
  double flatness = 0.0;                                    ///< S / I (Zingg)
  double sphericity = 0.0;                                  ///< Wadell: pi^(1/3) (6V)^(2/3) / A
  double convexity = 0.0;                                   ///< V / V_hull
  double surface_area = 0.0;
};

ShapeDescriptors computeShapeDescriptors(const Mesh& mesh, const MassProperties& mp);

}  // namespace clumpkit::clump
