// SPDX-License-Identifier: GPL-3.0-or-later
// Private: the measurement with an explicit thread count, and union-of-spheres geometry shared by the
// metrics and the generators.
#pragma once

#include "clumpkit/clump/metrics.hpp"

#include <Eigen/Core>

#include <vector>

namespace clumpkit::clump::detail {

class SignedDistance;
struct LocalMesh;

/// measure() on `threads` threads (<= 0: OpenMP default). Results do not depend on the thread count.
Metrics measureWithThreads(const Mesh& mesh, const MassProperties& mesh_mass, const Spheres& spheres,
                           const MeasureOptions& options, int threads);

/// The same with the mesh already moved to local coordinates and its distance oracle built (the
/// generators measure many candidate clumps of one mesh).
Metrics measureLocal(const LocalMesh& local, const SignedDistance& sdf, const MassProperties& mesh_mass,
                     const Spheres& spheres, const MeasureOptions& options, int threads);

/// measureLocal()'s IoU alone (bit-identical to it, same options), without the surface distances and the
/// union's mass properties: the generators' search screens many candidate clumps with it.
double iouLocal(const LocalMesh& local, const Spheres& spheres, const MeasureOptions& options, int threads);

/// Distance from p to the boundary of the union of the spheres (centres in the same frame as p).
double distanceToUnionSurface(const Eigen::Vector3d& p, const Spheres& spheres);

}  // namespace clumpkit::clump::detail
