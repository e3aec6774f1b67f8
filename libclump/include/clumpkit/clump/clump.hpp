// SPDX-License-Identifier: GPL-3.0-or-later
// A clump: overlapping spheres in the mesh's frame and units.
#pragma once

#include <Eigen/Core>

#include <vector>

namespace clumpkit::clump {

struct Sphere {
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  double radius = 0.0;
};

using Spheres = std::vector<Sphere>;

}  // namespace clumpkit::clump
