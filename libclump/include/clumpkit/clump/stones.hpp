// SPDX-License-Identifier: GPL-3.0-or-later
// Seeded synthetic stones: closed, manifold, outward-oriented, non-self-intersecting triangle meshes of
// aggregate-like shapes, so users and tests have meshes whose exact volume is known (divergence theorem).
#pragma once

#include "clumpkit/clump/mesh.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <string>

namespace clumpkit::clump {

enum class StoneKind {
  Crushed,    ///< angular: a roughly equant polyhedron of random planar facets
  Elongated,  ///< ellipsoidal 2.5 : 1 : 0.8 with surface roughness
  Flat,       ///< ellipsoidal 1 : 0.8 : 0.3 with surface roughness
  Dented      ///< rounded with a few concave dents (convexity below 1)
};

const char* stoneKindName(StoneKind kind);             ///< "crushed", "elongated", "flat", "dented"
StoneKind stoneKindFromName(const std::string& name);  ///< throws Error for an unknown name

struct StoneOptions {
  StoneKind kind = StoneKind::Crushed;
  double size = 10.0;              ///< longest extent L (along the stone's own long axis), in `units`
  int subdivisions = 4;            ///< icosphere levels: 20 * 4^n faces (3 -> 1280, 4 -> 5120); 1..7
  std::uint64_t seed = 1;          ///< same seed and options give a bit-identical mesh on every platform
  double roughness = -1.0;         ///< RMS relative radial noise; negative = the kind's default
  bool random_orientation = true;  ///< rotate the stone uniformly at random (seeded)
  Eigen::Vector3d center = Eigen::Vector3d::Zero();  ///< where the stone's star centre is placed
  std::string units = "mm";                          ///< recorded in Mesh::units
};

/// Builds a subdivided icosphere deformed by a star-shaped radial function r(u) > 0 (facets, noise, dents
/// by kind), stretched by the kind's aspect ratios. Every face sees `center` on its inner side, so the
/// surface is the boundary of a star-shaped solid: closed, 2-manifold, outward and free of self-intersection
/// (checked; throws Error if a face ever fails, which only a far too coarse subdivision can cause).
/// Throws Error for a non-positive or non-finite size or subdivisions outside 1..7.
Mesh makeStone(const StoneOptions& options);

/// A seed for stone `index` of a library generated from `base_seed` (SplitMix64 mixing).
std::uint64_t stoneSeed(std::uint64_t base_seed, std::uint64_t index);

}  // namespace clumpkit::clump
