// SPDX-License-Identifier: GPL-3.0-or-later
// Ferellec & McDowell (2010): a sphere tangent at a surface vertex A, centred on the inward normal n, with
// the exact largest radius that keeps every vertex out: r = min over vertices B with AB.n > 0 of
// |AB|^2 / (2 AB.n). Vertices within dmin of a placed sphere count as covered; vertices are visited in a
// seeded random order until a fraction pmax is covered.
#include "generators.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <numeric>

namespace clumpkit::clump::detail {

std::unique_ptr<SphereSource> makeFerellecSource(const GeneratorInput& input, int cap) {
  const LocalMesh& m = input.local;
  const GenerateOptions& o = input.options;
  const double size = (m.high - m.low).maxCoeff();
  const double dmin = o.ferellec_dmin > 0 ? o.ferellec_dmin : 0.01 * input.mass.d_eq;
  const double pmax = o.ferellec_pmax > 0 ? std::min(1.0, o.ferellec_pmax) : 1.0;
  const int nv = static_cast<int>(m.V.rows());
  // Area-weighted vertex normals (the unnormalised face normal is twice the area times the unit normal).
  Eigen::MatrixX3d normal = Eigen::MatrixX3d::Zero(nv, 3);
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
    const Eigen::Vector3d a = m.V.row(m.F(f, 0)), b = m.V.row(m.F(f, 1)), c = m.V.row(m.F(f, 2));
    const Eigen::RowVector3d fn = (b - a).cross(c - a).transpose();
    for (int k = 0; k < 3; ++k) normal.row(m.F(f, k)) += fn;
  }
  std::vector<int> order(static_cast<size_t>(nv));
  std::iota(order.begin(), order.end(), 0);
  Rng rng(o.seed);
  for (int i = nv - 1; i > 0; --i)
    std::swap(order[static_cast<size_t>(i)], order[static_cast<size_t>(rng.below(i + 1))]);
  std::vector<uint8_t> covered(static_cast<size_t>(nv), 0);
  int n_covered = 0;
  Spheres sequence;
  for (int a : order) {
    if (static_cast<int>(sequence.size()) >= cap || n_covered >= pmax * nv) break;
    if (covered[static_cast<size_t>(a)]) continue;
    const double len = normal.row(a).norm();
    if (!(len > 0)) continue;
    const Eigen::Vector3d n = -normal.row(a).transpose() / len;  // inward
    const Eigen::Vector3d pa = m.V.row(a).transpose();
    double r = size;
    for (int b = 0; b < nv; ++b) {
      const Eigen::Vector3d ab = m.V.row(b).transpose() - pa;
      const double along = ab.dot(n);
      if (along > 0) r = std::min(r, ab.squaredNorm() / (2.0 * along));
    }
    if (!(r > 0) || r < o.min_radius) {
      covered[static_cast<size_t>(a)] = 1;  // no admissible sphere here: do not revisit
      ++n_covered;
      continue;
    }
    const Eigen::Vector3d c = pa + r * n;
    sequence.push_back({c, r});
    for (int b = 0; b < nv; ++b) {
      if (covered[static_cast<size_t>(b)]) continue;
      if ((m.V.row(b).transpose() - c).norm() < r + dmin) {
        covered[static_cast<size_t>(b)] = 1;
        ++n_covered;
      }
    }
    if (!covered[static_cast<size_t>(a)]) {
      covered[static_cast<size_t>(a)] = 1;
      ++n_covered;
    }
  }
  return std::make_unique<SequenceSource>(std::move(sequence));
}

}  // namespace clumpkit::clump::detail
