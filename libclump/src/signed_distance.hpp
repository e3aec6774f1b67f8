// SPDX-License-Identifier: GPL-3.0-or-later
// Private: exact distance and inside queries on a closed triangle mesh, and an exact inside fill of a
// regular grid of lines. CGAL stays behind this header (pimpl), so including it costs nothing.
#pragma once

#include "clumpkit/clump/mesh.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <memory>
#include <vector>

namespace clumpkit::clump::detail {

/// The mesh moved to its vertex mean, in double: scans sit far from their origin, and every query below is
/// done in these local coordinates so that a 0.1-unit stone 500 units out keeps its digits.
struct LocalMesh {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();  ///< vertex mean in the mesh frame
  Eigen::MatrixX3d V;                                ///< vertices minus origin
  Eigen::MatrixX3i F;
  Eigen::Vector3d low = Eigen::Vector3d::Zero(), high = Eigen::Vector3d::Zero();  ///< local bounding box
};

LocalMesh makeLocalMesh(const Mesh& mesh);

/// Exact unsigned/signed distance and inside test (CGAL AABB tree over the faces, Side_of_triangle_mesh).
/// All points are in the LocalMesh's coordinates; the LocalMesh must outlive this object. Queries are const
/// and thread safe once constructed.
class SignedDistance {
 public:
  explicit SignedDistance(const LocalMesh& mesh);
  ~SignedDistance();
  SignedDistance(const SignedDistance&) = delete;
  SignedDistance& operator=(const SignedDistance&) = delete;

  /// Distance from p to the surface; the closest surface point is written to `closest` when given.
  double distance(const Eigen::Vector3d& p, Eigen::Vector3d* closest = nullptr) const;
  /// True strictly inside the closed surface (points on the surface count as outside).
  bool inside(const Eigen::Vector3d& p) const;
  /// Positive inside, negative outside: the radius of the largest ball centred at p that the surface
  /// does not cross.
  double signedDistance(const Eigen::Vector3d& p, Eigen::Vector3d* closest = nullptr) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Lines parallel to z at x = x0 + i h, y = y0 + j h (i < nx, j < ny), each with the z intervals where the
/// line is inside the mesh. Exact: every crossing is found with a watertight edge rule (a line through a
/// shared edge or vertex counts once), and the winding number decides inside, so no ray is ever retried.
struct ZLines {
  double x0 = 0, y0 = 0, h = 1;
  int nx = 0, ny = 0;
  std::vector<std::vector<double>> intervals;  ///< per line i + nx j: z0 z1 z0 z1 ... ascending
  const std::vector<double>& at(int i, int j) const { return intervals[static_cast<size_t>(i + nx * j)]; }
};

ZLines rasterizeZ(const LocalMesh& mesh, double x0, double y0, double h, int nx, int ny);

/// Small deterministic random numbers (splitmix64): the same sequence on every platform and library.
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : state_(seed ^ 0x9E3779B97F4A7C15ULL) {}
  std::uint64_t next() {
    std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }
  double uniform() { return static_cast<double>(next() >> 11) * (1.0 / 9007199254740992.0); }  ///< [0,1)
  int below(int n) { return static_cast<int>(uniform() * n); }

 private:
  std::uint64_t state_;
};

/// Number of threads for `requested` (<= 0: OpenMP's default).
int threadCount(int requested);

}  // namespace clumpkit::clump::detail
