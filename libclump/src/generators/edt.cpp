// SPDX-License-Identifier: GPL-3.0-or-later
// CLUMP's voxel Euclidean-distance-transform greedy (Angelidakis et al. 2021), for comparison and parity:
// voxelise (div voxels along the longest side), take the largest inscribed ball from the EDT, turn the
// voxels within (1 - overlap) r of its centre into background, recompute the EDT, repeat.
#include "generators.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace clumpkit::clump::detail {

namespace {

// Squared distance transform along one line (Felzenszwalb & Huttenlocher): f holds 0 at background and
// +inf at foreground on input, the squared distance to the nearest background sample on output.
void distanceTransform1d(std::vector<double>& f, std::vector<double>& d, std::vector<int>& v,
                         std::vector<double>& z) {
  const int n = static_cast<int>(f.size());
  int k = 0;
  int first = -1;
  for (int q = 0; q < n; ++q)
    if (std::isfinite(f[static_cast<size_t>(q)])) {
      first = q;
      break;
    }
  if (first < 0) return;  // no background on this line: stays +inf
  v[0] = first;
  z[0] = -std::numeric_limits<double>::infinity();
  z[1] = std::numeric_limits<double>::infinity();
  for (int q = first + 1; q < n; ++q) {
    if (!std::isfinite(f[static_cast<size_t>(q)])) continue;
    double s = 0;
    while (true) {
      const int p = v[static_cast<size_t>(k)];
      s = ((f[static_cast<size_t>(q)] + q * q) - (f[static_cast<size_t>(p)] + p * p)) / (2.0 * (q - p));
      if (s <= z[static_cast<size_t>(k)] && k > 0) {
        --k;
        continue;
      }
      break;
    }
    ++k;
    v[static_cast<size_t>(k)] = q;
    z[static_cast<size_t>(k)] = s;
    z[static_cast<size_t>(k) + 1] = std::numeric_limits<double>::infinity();
  }
  k = 0;
  for (int q = 0; q < n; ++q) {
    while (z[static_cast<size_t>(k) + 1] < q) ++k;
    const int p = v[static_cast<size_t>(k)];
    d[static_cast<size_t>(q)] = (q - p) * (q - p) + f[static_cast<size_t>(p)];
  }
  for (int q = 0; q < n; ++q) f[static_cast<size_t>(q)] = d[static_cast<size_t>(q)];
}

struct Voxels {
  int n[3];
  Eigen::Vector3d corner;  // centre of voxel (0,0,0)
  double h;
  std::vector<uint8_t> solid;
  size_t index(int i, int j, int k) const { return static_cast<size_t>((k * n[1] + j) * n[0] + i); }
};

std::vector<double> squaredEdt(const Voxels& vox) {
  std::vector<double> g(vox.solid.size());
  for (size_t c = 0; c < g.size(); ++c) g[c] = vox.solid[c] ? std::numeric_limits<double>::infinity() : 0.0;
  const int longest = std::max({vox.n[0], vox.n[1], vox.n[2]});
  std::vector<double> f(static_cast<size_t>(longest)), d(static_cast<size_t>(longest)),
      z(static_cast<size_t>(longest) + 1);
  std::vector<int> v(static_cast<size_t>(longest));
  for (int axis = 0; axis < 3; ++axis) {
    const int a1 = (axis + 1) % 3, a2 = (axis + 2) % 3;
    const int len = vox.n[axis];
    f.resize(static_cast<size_t>(len));
    d.resize(static_cast<size_t>(len));
    for (int u = 0; u < vox.n[a1]; ++u)
      for (int w = 0; w < vox.n[a2]; ++w) {
        int ijk[3];
        ijk[a1] = u;
        ijk[a2] = w;
        for (int q = 0; q < len; ++q) {
          ijk[axis] = q;
          f[static_cast<size_t>(q)] = g[vox.index(ijk[0], ijk[1], ijk[2])];
        }
        distanceTransform1d(f, d, v, z);
        for (int q = 0; q < len; ++q) {
          ijk[axis] = q;
          g[vox.index(ijk[0], ijk[1], ijk[2])] = f[static_cast<size_t>(q)];
        }
      }
  }
  return g;
}

}  // namespace

std::unique_ptr<SphereSource> makeEdtSource(const GeneratorInput& input, int cap) {
  const GenerateOptions& o = input.options;
  const int div = o.edt_div > 0 ? o.edt_div : 50;
  const double overlap = o.edt_overlap > 0 ? o.edt_overlap : 0.6;
  if (!(overlap < 1.0)) throw Error("edt overlap must be in (0, 1)");
  const LocalMesh& m = input.local;
  const Eigen::Vector3d extent = m.high - m.low;
  Voxels vox;
  vox.h = extent.maxCoeff() / div;
  for (int a = 0; a < 3; ++a)
    vox.n[a] = static_cast<int>(std::ceil(extent[a] / vox.h)) + 2;  // one empty layer
  // Voxel centres are laid out symmetrically about the bounding box.
  for (int a = 0; a < 3; ++a) vox.corner[a] = m.low[a] + 0.5 * extent[a] - 0.5 * (vox.n[a] - 1) * vox.h;
  const ZLines lines = rasterizeZ(m, vox.corner.x(), vox.corner.y(), vox.h, vox.n[0], vox.n[1]);
  vox.solid.assign(static_cast<size_t>(vox.n[0]) * vox.n[1] * vox.n[2], 0);
  for (int j = 0; j < vox.n[1]; ++j)
    for (int i = 0; i < vox.n[0]; ++i) {
      const auto& in = lines.at(i, j);
      for (size_t s = 0; s + 1 < in.size(); s += 2) {
        const int k0 = std::max(0, static_cast<int>(std::ceil((in[s] - vox.corner.z()) / vox.h)));
        const int k1 =
            std::min(vox.n[2] - 1, static_cast<int>(std::floor((in[s + 1] - vox.corner.z()) / vox.h)));
        for (int k = k0; k <= k1; ++k) vox.solid[vox.index(i, j, k)] = 1;
      }
    }
  Spheres sequence;
  while (static_cast<int>(sequence.size()) < cap) {
    const std::vector<double> dt = squaredEdt(vox);
    size_t best = 0;
    for (size_t c = 1; c < dt.size(); ++c)
      if (dt[c] > dt[best]) best = c;
    if (!(dt[best] > 0)) break;
    const double r = std::sqrt(dt[best]) * vox.h;
    if (r < o.min_radius) break;
    const int i = static_cast<int>(best % vox.n[0]);
    const int j = static_cast<int>((best / vox.n[0]) % vox.n[1]);
    const int k = static_cast<int>(best / (static_cast<size_t>(vox.n[0]) * vox.n[1]));
    const Eigen::Vector3d c = vox.corner + vox.h * Eigen::Vector3d(i, j, k);
    sequence.push_back({c, r});
    // CLUMP clears only the voxels within (1 - overlap) r, which lets the next spheres overlap this one.
    const double clear = (1.0 - overlap) * r / vox.h;
    const int reach = static_cast<int>(std::ceil(clear));
    bool cleared_any = false;
    for (int dk = -reach; dk <= reach; ++dk)
      for (int dj = -reach; dj <= reach; ++dj)
        for (int di = -reach; di <= reach; ++di) {
          if (di * di + dj * dj + dk * dk > clear * clear) continue;
          const int a = i + di, b = j + dj, e = k + dk;
          if (a < 0 || b < 0 || e < 0 || a >= vox.n[0] || b >= vox.n[1] || e >= vox.n[2]) continue;
          if (vox.solid[vox.index(a, b, e)]) cleared_any = true;
          vox.solid[vox.index(a, b, e)] = 0;
        }
    if (!cleared_any) vox.solid[best] = 0;  // always make progress
  }
  return std::make_unique<SequenceSource>(std::move(sequence));
}

}  // namespace clumpkit::clump::detail
