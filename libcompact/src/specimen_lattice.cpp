// SPDX-License-Identifier: GPL-3.0-or-later
#include "clumpkit/compact/specimen_lattice.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace clumpkit::compact {

using dem::Vec3;

double latticeSpacing(const dem::World& world, double region_volume, double max_points) {
  double rmin = std::numeric_limits<double>::infinity();
  for (int s = 0; s < world.numSpheres(); ++s) rmin = std::min(rmin, world.sphereRadius(s));
  if (!std::isfinite(rmin)) rmin = std::cbrt(region_volume);
  // The sampling error of a volume fraction falls as the square of the spacing against the sphere size.
  return std::max(rmin / 8.0, std::cbrt(region_volume / max_points));
}

LatticeSample sampleLattice(const dem::World& world, const SpecimenRegion& region, double spacing, double cap,
                            int slices) {
  LatticeSample out;
  out.spacing = spacing;
  out.cap = cap;
  out.slices = std::clamp(slices, 1, 255);
  out.slice_points.assign(static_cast<size_t>(out.slices), 0);
  out.slice_in_stone.assign(static_cast<size_t>(out.slices), 0);
  if (region.empty() || !(spacing > 0.0)) return out;
  const int ns = world.numSpheres();
  double rmax = 0.0;
  std::vector<Vec3> centre(static_cast<size_t>(ns));
  std::vector<double> radius(static_cast<size_t>(ns));
  for (int s = 0; s < ns; ++s) {
    centre[static_cast<size_t>(s)] = world.spherePosition(s);
    radius[static_cast<size_t>(s)] = world.sphereRadius(s);
    rmax = std::max(rmax, radius[static_cast<size_t>(s)]);
  }
  // The region's horizontal extent: a tilted axis sweeps sideways by tan(tilt) per unit of height.
  const Vec3 axis = region.axis.normalized();
  const double cos_tilt = std::max(1e-6, std::abs(axis.z()));
  const double tan_tilt = std::sqrt(std::max(0.0, 1.0 - cos_tilt * cos_tilt)) / cos_tilt;
  const double reach_z = std::max(std::abs(region.z_low - region.axis_point.z()),
                                  std::abs(region.z_high - region.axis_point.z()));
  const double half = region.radius / cos_tilt + reach_z * tan_tilt;
  const double x0 = region.axis_point.x() - half, y0 = region.axis_point.y() - half, z0 = region.z_low;
  // Cells of m x m x m points, at least rmax + cap wide, so that a point's nearest surface within the cap
  // belongs to a sphere in its own cell or a neighbour.
  const int m = std::max(1, static_cast<int>(std::ceil((rmax + cap) / spacing)));
  const double cell = m * spacing;
  const int nx = std::max(1, static_cast<int>(std::ceil(2.0 * half / cell)));
  const int nz = std::max(1, static_cast<int>(std::ceil((region.z_high - region.z_low) / cell)));
  const int px = nx + 2, pz = nz + 2;
  std::vector<std::vector<int>> bins(static_cast<size_t>(px) * px * pz);
  auto bin = [&](int i, int j, int k) -> std::vector<int>& {
    return bins[(static_cast<size_t>(k + 1) * px + static_cast<size_t>(j + 1)) * px +
                static_cast<size_t>(i + 1)];
  };
  for (int s = 0; s < ns; ++s) {
    const Vec3& p = centre[static_cast<size_t>(s)];
    const int i = static_cast<int>(std::floor((p.x() - x0) / cell));
    const int j = static_cast<int>(std::floor((p.y() - y0) / cell));
    const int k = static_cast<int>(std::floor((p.z() - z0) / cell));
    if (i < -1 || j < -1 || k < -1 || i > nx || j > nx || k > nz) continue;
    bin(i, j, k).push_back(s);
  }
  const double height = region.z_high - region.z_low;
  const double r2 = region.radius * region.radius;
  const bool distances = cap > 0.0;
  // One record per z layer of cells, joined in layer order: the counts are integers and the distances a
  // multiset, so the result does not depend on the threads.
  struct Layer {
    long long points = 0, in_stone = 0;
    std::vector<long long> slice_points, slice_in_stone;
    std::vector<float> gap;
    std::vector<std::uint8_t> gap_slice;
  };
  std::vector<Layer> layers(static_cast<size_t>(nz));
#pragma omp parallel for num_threads(world.threads()) schedule(dynamic)
  for (int k = 0; k < nz; ++k) {
    Layer& L = layers[static_cast<size_t>(k)];
    L.slice_points.assign(static_cast<size_t>(out.slices), 0);
    L.slice_in_stone.assign(static_cast<size_t>(out.slices), 0);
    std::vector<int> near;
    for (int j = 0; j < nx; ++j)
      for (int i = 0; i < nx; ++i) {
        near.clear();
        for (int dk = -1; dk <= 1; ++dk)
          for (int dj = -1; dj <= 1; ++dj)
            for (int di = -1; di <= 1; ++di) {
              const auto& b = bin(i + di, j + dj, k + dk);
              near.insert(near.end(), b.begin(), b.end());
            }
        for (int c = 0; c < m; ++c) {
          const double z = z0 + (k * m + c + 0.5) * spacing;
          if (z >= region.z_high) break;
          const int slice =
              std::min(out.slices - 1, static_cast<int>((z - region.z_low) / height * out.slices));
          for (int b = 0; b < m; ++b) {
            const double y = y0 + (j * m + b + 0.5) * spacing;
            for (int a = 0; a < m; ++a) {
              const double x = x0 + (i * m + a + 0.5) * spacing;
              const Vec3 q(x, y, z);
              const Vec3 rel = q - region.axis_point;
              if ((rel - rel.dot(axis) * axis).squaredNorm() > r2) continue;
              ++L.points;
              ++L.slice_points[static_cast<size_t>(slice)];
              double nearest = cap;
              bool inside = false;
              for (int s : near) {
                const double d2 = (centre[static_cast<size_t>(s)] - q).squaredNorm();
                const double rs = radius[static_cast<size_t>(s)];
                if (d2 <= rs * rs) {
                  inside = true;
                  break;
                }
                if (distances) {
                  const double reach = rs + nearest;
                  if (d2 < reach * reach) nearest = std::sqrt(d2) - rs;
                }
              }
              if (inside) {
                ++L.in_stone;
                ++L.slice_in_stone[static_cast<size_t>(slice)];
              } else if (distances) {
                L.gap.push_back(static_cast<float>(nearest));
                L.gap_slice.push_back(static_cast<std::uint8_t>(slice));
              }
            }
          }
        }
      }
  }
  for (const Layer& L : layers) {
    out.points += L.points;
    out.in_stone += L.in_stone;
    for (int s = 0; s < out.slices; ++s) {
      out.slice_points[static_cast<size_t>(s)] += L.slice_points[static_cast<size_t>(s)];
      out.slice_in_stone[static_cast<size_t>(s)] += L.slice_in_stone[static_cast<size_t>(s)];
    }
    out.gap.insert(out.gap.end(), L.gap.begin(), L.gap.end());
    out.gap_slice.insert(out.gap_slice.end(), L.gap_slice.begin(), L.gap_slice.end());
  }
  return out;
}

MasticFill fillMastic(const LatticeSample& sample, double voidless_fraction) {
  MasticFill fill;
  fill.slice_air.assign(static_cast<size_t>(sample.slices), 0.0);
  if (sample.points == 0) return fill;
  const long long target = std::llround(voidless_fraction * static_cast<double>(sample.points));
  const long long need = target - sample.in_stone;  // lattice points the mastic must take
  long long outside_cap = 0;                        // points the film can reach: nearer than the cap
  for (const float g : sample.gap) outside_cap += g < static_cast<float>(sample.cap);
  float threshold = 0.0f;
  if (need <= 0) {
    threshold = -1.0f;  // the stones alone hold the voidless volume: no room left for a film
  } else if (need > outside_cap) {
    fill.fits = false;
    threshold = static_cast<float>(sample.cap);
  } else {
    std::vector<float> g = sample.gap;
    std::nth_element(g.begin(), g.begin() + (need - 1), g.end());
    threshold = g[static_cast<size_t>(need - 1)];
  }
  fill.thickness = std::max(0.0, static_cast<double>(threshold));
  long long filled = sample.in_stone;
  std::vector<long long> slice_filled = sample.slice_in_stone;
  const auto cap = static_cast<float>(sample.cap);
  // Points nearer than the threshold, then as many of those at it as the target still needs, in lattice
  // order: a symmetric scene has many points at one distance, and taking them all would overfill.
  long long at_threshold = need > 0 ? need : 0;
  for (const float g : sample.gap) at_threshold -= g < threshold && g < cap;
  for (size_t p = 0; p < sample.gap.size(); ++p) {
    const float g = sample.gap[p];
    if (!(g < cap) || g > threshold) continue;
    if (g == threshold) {
      if (at_threshold <= 0) continue;
      --at_threshold;
    }
    ++filled;
    ++slice_filled[sample.gap_slice[p]];
  }
  fill.filled_fraction = static_cast<double>(filled) / static_cast<double>(sample.points);
  for (int s = 0; s < sample.slices; ++s) {
    const long long n = sample.slice_points[static_cast<size_t>(s)];
    fill.slice_air[static_cast<size_t>(s)] =
        n > 0 ? 1.0 - static_cast<double>(slice_filled[static_cast<size_t>(s)]) / static_cast<double>(n)
              : 0.0;
  }
  return fill;
}

}  // namespace clumpkit::compact
