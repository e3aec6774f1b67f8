// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once

#include <Eigen/Core>

namespace clumpkit::clump::detail {

/// Volume of the convex hull of the points (rows of `points`), exact predicates, computed about the
/// point mean so that far-from-origin scans keep their precision.
double convexHullVolume(const Eigen::MatrixX3d& points);

}  // namespace clumpkit::clump::detail
