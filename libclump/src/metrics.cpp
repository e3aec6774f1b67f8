// SPDX-License-Identifier: GPL-3.0-or-later
// Fidelity of a clump against its mesh. Volumes are integrated on z-lines where both the mesh (exact
// crossings) and the union (exact chord intervals) are exact along the line, so the only quadrature is the
// midpoint rule across the lines, on a grid with its own seeded offset (never a generator's grid).
// Surface distances use area-uniform samples on both surfaces and exact point-to-surface distances.
#include "clumpkit/clump/metrics.hpp"

#include "metrics_internal.hpp"
#include "signed_distance.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>

namespace clumpkit::clump {

namespace {

using detail::LocalMesh;
using detail::Rng;

struct Interval {
  double a, b;
};

// Chords of the spheres on the z-line at (x, y), merged into disjoint ascending intervals.
void unionChords(const Spheres& spheres, const std::vector<int>& candidates, double x, double y,
                 std::vector<Interval>* out) {
  out->clear();
  for (int s : candidates) {
    const Sphere& sp = spheres[static_cast<size_t>(s)];
    const double dx = x - sp.center.x(), dy = y - sp.center.y();
    const double q = sp.radius * sp.radius - dx * dx - dy * dy;
    if (q <= 0) continue;
    const double w = std::sqrt(q);
    out->push_back({sp.center.z() - w, sp.center.z() + w});
  }
  if (out->size() < 2) return;
  std::sort(out->begin(), out->end(), [](const Interval& l, const Interval& r) { return l.a < r.a; });
  size_t k = 0;
  for (size_t i = 1; i < out->size(); ++i) {
    if ((*out)[i].a <= (*out)[k].b) {
      (*out)[k].b = std::max((*out)[k].b, (*out)[i].b);
    } else {
      (*out)[++k] = (*out)[i];
    }
  }
  out->resize(k + 1);
}

// Spheres whose x-range contains each line x = x0 + i h (so a line's inner loop only sees its neighbours).
std::vector<std::vector<int>> spheresPerRow(const Spheres& spheres, double x0, double h, int nx) {
  std::vector<std::vector<int>> rows(static_cast<size_t>(nx));
  for (size_t s = 0; s < spheres.size(); ++s) {
    const double lo = spheres[s].center.x() - spheres[s].radius,
                 hi = spheres[s].center.x() + spheres[s].radius;
    const int i0 = std::max(0, static_cast<int>(std::floor((lo - x0) / h)));
    const int i1 = std::min(nx - 1, static_cast<int>(std::ceil((hi - x0) / h)));
    for (int i = i0; i <= i1; ++i) rows[static_cast<size_t>(i)].push_back(static_cast<int>(s));
  }
  return rows;
}

// A uniformly random rotation from three uniforms (Shoemake's unit quaternion).
Eigen::Matrix3d randomRotation(Rng& rng) {
  const double u1 = rng.uniform(), u2 = 2 * M_PI * rng.uniform(), u3 = 2 * M_PI * rng.uniform();
  const double a = std::sqrt(1 - u1), b = std::sqrt(u1);
  const Eigen::Quaterniond q(a * std::sin(u2), a * std::cos(u2), b * std::sin(u3), b * std::cos(u3));
  return q.normalized().toRotationMatrix();
}

bool exposed(const Eigen::Vector3d& q, const Spheres& spheres, int skip_a, int skip_b) {
  for (size_t k = 0; k < spheres.size(); ++k) {
    if (static_cast<int>(k) == skip_a || static_cast<int>(k) == skip_b) continue;
    const double r = spheres[k].radius;
    if ((q - spheres[k].center).squaredNorm() < r * r * (1.0 - 1e-10)) return false;
  }
  return true;
}

// Distance from p to the nearest point of the crease circle (centre mid, unit normal nrm, radius rho) of
// spheres a and b that no other sphere buries; +inf when all of it is buried. Along the circle the distance
// to p grows with the angle from p's own direction, so the nearest exposed point is at that direction or at
// an end of a buried arc (a triple junction); testing only p's own direction overstates the distance
// whenever a third sphere buries it.
double nearestExposedOnCircle(const Eigen::Vector3d& p, const Eigen::Vector3d& mid,
                              const Eigen::Vector3d& nrm, double rho, const Spheres& spheres, size_t a,
                              size_t b) {
  const Eigen::Vector3d w = (p - mid) - (p - mid).dot(nrm) * nrm;
  const Eigen::Vector3d e1 = w.norm() > 1e-300 ? Eigen::Vector3d(w.normalized()) : nrm.unitOrthogonal();
  const Eigen::Vector3d e2 = nrm.cross(e1);
  // Buried arcs as (centre angle, half width), angles from e1 (p's direction).
  std::vector<std::pair<double, double>> arcs;
  for (size_t k = 0; k < spheres.size(); ++k) {
    if (k == a || k == b) continue;
    const Eigen::Vector3d m = mid - spheres[k].center;
    const double ca = m.dot(e1), cb = m.dot(e2);
    // |m + rho u(theta)|^2 < r^2  <=>  A cos(theta - phi) < C
    const double A = 2 * rho * std::hypot(ca, cb);
    const double C = spheres[k].radius * spheres[k].radius * (1.0 - 1e-10) - m.squaredNorm() - rho * rho;
    if (C <= -A) continue;
    if (C >= A) return std::numeric_limits<double>::infinity();
    arcs.emplace_back(std::atan2(cb, ca) + M_PI, M_PI - std::acos(C / A));
  }
  auto wrapped = [](double x) { return std::abs(std::remainder(x, 2 * M_PI)); };
  auto isExposed = [&](double theta) {
    for (const auto& [centre, half] : arcs)
      if (wrapped(theta - centre) < half - 1e-12) return false;
    return true;
  };
  auto distanceAt = [&](double theta) {
    return (p - (mid + rho * (std::cos(theta) * e1 + std::sin(theta) * e2))).norm();
  };
  if (isExposed(0.0)) return distanceAt(0.0);
  double best = std::numeric_limits<double>::infinity();
  for (const auto& [centre, half] : arcs)
    for (double theta : {centre - half, centre + half})
      if (isExposed(theta)) best = std::min(best, distanceAt(theta));
  return best;
}

}  // namespace

MassProperties unionMassProperties(const Spheres& spheres, int grid) {
  MassProperties mp;
  if (spheres.empty()) return mp;
  grid = std::max(grid, 8);
  // Sum about the centres' mean: clumps of scans sit far from the origin.
  Eigen::Vector3d ref = Eigen::Vector3d::Zero();
  for (const Sphere& s : spheres) ref += s.center;
  ref /= static_cast<double>(spheres.size());
  Spheres local = spheres;
  Eigen::Vector3d low = Eigen::Vector3d::Constant(INFINITY), high = -low;
  for (Sphere& s : local) {
    s.center -= ref;
    low = low.cwiseMin(s.center - Eigen::Vector3d::Constant(s.radius));
    high = high.cwiseMax(s.center + Eigen::Vector3d::Constant(s.radius));
  }
  const Eigen::Vector3d extent = high - low;
  const double h = extent.maxCoeff() / grid;
  if (!(h > 0)) return mp;
  const int nx = std::max(1, static_cast<int>(std::ceil(extent.x() / h)));
  const int ny = std::max(1, static_cast<int>(std::ceil(extent.y() / h)));
  const double hx = extent.x() / nx, hy = extent.y() / ny;
  const double x0 = low.x() + 0.5 * hx, y0 = low.y() + 0.5 * hy;
  const auto rows = spheresPerRow(local, x0, hx, nx);
  // Per line x: integrals of 1, x, y, z, xx, yy, zz, xy, xz, yz (times the cell area), summed in order.
  std::vector<std::array<double, 10>> per_row(static_cast<size_t>(nx));
#pragma omp parallel for schedule(dynamic, 4)
  for (int i = 0; i < nx; ++i) {
    std::array<double, 10> acc{};
    std::vector<Interval> chords;
    const double x = x0 + i * hx;
    for (int j = 0; j < ny; ++j) {
      const double y = y0 + j * hy;
      unionChords(local, rows[static_cast<size_t>(i)], x, y, &chords);
      double l0 = 0, l1 = 0, l2 = 0;  // integrals of 1, z, z^2 along the line
      for (const Interval& c : chords) {
        l0 += c.b - c.a;
        l1 += 0.5 * (c.b * c.b - c.a * c.a);
        l2 += (c.b * c.b * c.b - c.a * c.a * c.a) / 3.0;
      }
      acc[0] += l0;
      acc[1] += x * l0;
      acc[2] += y * l0;
      acc[3] += l1;
      acc[4] += x * x * l0;
      acc[5] += y * y * l0;
      acc[6] += l2;
      acc[7] += x * y * l0;
      acc[8] += x * l1;
      acc[9] += y * l1;
    }
    per_row[static_cast<size_t>(i)] = acc;
  }
  std::array<double, 10> m{};
  for (const auto& row : per_row)
    for (int k = 0; k < 10; ++k) m[k] += row[k];
  const double cell = hx * hy;
  for (double& v : m) v *= cell;
  mp.volume = m[0];
  if (!(mp.volume > 0)) return mp;
  const Eigen::Vector3d c(m[1] / m[0], m[2] / m[0], m[3] / m[0]);
  Eigen::Matrix3d second;
  second << m[4], m[7], m[8], m[7], m[5], m[9], m[8], m[9], m[6];
  const Eigen::Matrix3d central = second - mp.volume * c * c.transpose();
  mp.centroid = ref + c;
  mp.inertia = central.trace() * Eigen::Matrix3d::Identity() - central;
  principalFrame(mp.inertia, &mp.principal_moments, &mp.principal_axes);
  mp.d_eq = std::cbrt(6.0 * mp.volume / M_PI);
  return mp;
}

namespace detail {

double distanceToUnionSurface(const Eigen::Vector3d& p, const Spheres& spheres) {
  const size_t n = spheres.size();
  if (n == 0) return std::numeric_limits<double>::infinity();
  std::vector<double> gap(n);
  bool inside = false;
  double outside_min = std::numeric_limits<double>::infinity();
  for (size_t j = 0; j < n; ++j) {
    gap[j] = (p - spheres[j].center).norm() - spheres[j].radius;
    if (gap[j] < 0) inside = true;
    outside_min = std::min(outside_min, gap[j]);
  }
  // Outside every ball the nearest union point is the nearest point of the nearest ball.
  if (!inside) return outside_min;
  // Inside: the nearest boundary point is either the projection onto one sphere (if no other ball buries
  // it) or on a crease circle where two spheres meet.
  // Visit spheres by increasing |gap| (selection, not a full sort: the first one or two usually win).
  double best = std::numeric_limits<double>::infinity();
  std::vector<uint8_t> tried(n, 0);
  int nearest = -1;
  for (size_t round = 0; round < n; ++round) {
    int j = -1;
    for (size_t k = 0; k < n; ++k)
      if (!tried[k] && (j < 0 || std::abs(gap[k]) < std::abs(gap[static_cast<size_t>(j)])))
        j = static_cast<int>(k);
    if (j < 0 || std::abs(gap[static_cast<size_t>(j)]) >= best) break;
    if (nearest < 0) nearest = j;
    tried[static_cast<size_t>(j)] = 1;
    const Sphere& s = spheres[static_cast<size_t>(j)];
    Eigen::Vector3d dir = p - s.center;
    const double len = dir.norm();
    dir = len > 0 ? Eigen::Vector3d(dir / len) : Eigen::Vector3d::UnitZ();
    if (exposed(s.center + s.radius * dir, spheres, j, -1)) {
      best = std::abs(gap[static_cast<size_t>(j)]);
      break;
    }
  }
  for (size_t a = 0; a < n; ++a) {
    if (std::abs(gap[a]) >= best) continue;
    for (size_t b = a + 1; b < n; ++b) {
      if (std::abs(gap[b]) >= best) continue;
      const Sphere& sa = spheres[a];
      const Sphere& sb = spheres[b];
      const Eigen::Vector3d axis = sb.center - sa.center;
      const double d = axis.norm();
      if (d <= std::abs(sa.radius - sb.radius) || d >= sa.radius + sb.radius || d == 0) continue;
      const Eigen::Vector3d nrm = axis / d;
      const double t = (d * d + sa.radius * sa.radius - sb.radius * sb.radius) / (2 * d);
      const double rho = std::sqrt(std::max(0.0, sa.radius * sa.radius - t * t));
      const Eigen::Vector3d mid = sa.center + t * nrm;
      best = std::min(best, nearestExposedOnCircle(p, mid, nrm, rho, spheres, a, b));
    }
  }
  if (!std::isfinite(best)) {  // nearest point at a triple junction: fall back to the sphere bound
    best = std::abs(gap[static_cast<size_t>(nearest)]);
  }
  return best;
}

namespace {

// IoU on z-lines over the bounding box of mesh and spheres (local coordinates), in a seeded random rotation
// of the frame with a seeded offset, so that no face or grid of the input lines up with the lines (an aligned
// box would otherwise bias the footprint by up to half a line spacing per side). Draws from `rng` in a fixed
// order, so measureLocal() and iouLocal() give bit-identical IoU.
double overlapIou(const LocalMesh& local, const Spheres& spheres, const MeasureOptions& options, int threads,
                  Rng& rng) {
  const Eigen::Matrix3d rotation = randomRotation(rng);
  LocalMesh turned;
  turned.V = local.V * rotation.transpose();
  turned.F = local.F;
  turned.low = turned.V.colwise().minCoeff().transpose();
  turned.high = turned.V.colwise().maxCoeff().transpose();
  Spheres turned_spheres = spheres;
  for (Sphere& s : turned_spheres) s.center = rotation * s.center;
  Eigen::Vector3d low = turned.low, high = turned.high;
  for (const Sphere& s : turned_spheres) {
    low = low.cwiseMin(s.center - Eigen::Vector3d::Constant(s.radius));
    high = high.cwiseMax(s.center + Eigen::Vector3d::Constant(s.radius));
  }
  const double h = (high - low).maxCoeff() / std::max(options.grid, 4);
  const double x0 = low.x() + rng.uniform() * h, y0 = low.y() + rng.uniform() * h;
  const int nx = static_cast<int>(std::floor((high.x() - x0) / h)) + 1;
  const int ny = static_cast<int>(std::floor((high.y() - y0) / h)) + 1;
  const detail::ZLines lines = detail::rasterizeZ(turned, x0, y0, h, nx, ny);
  const auto rows = spheresPerRow(turned_spheres, x0, h, nx);
  std::vector<std::array<double, 3>> per_row(static_cast<size_t>(nx));  // mesh, union, intersection
#pragma omp parallel for schedule(dynamic, 4) num_threads(threads)
  for (int i = 0; i < nx; ++i) {
    std::array<double, 3> acc{};
    std::vector<Interval> chords;
    for (int j = 0; j < ny; ++j) {
      unionChords(turned_spheres, rows[static_cast<size_t>(i)], x0 + i * h, y0 + j * h, &chords);
      const std::vector<double>& in = lines.at(i, j);
      for (size_t k = 0; k + 1 < in.size(); k += 2) acc[0] += in[k + 1] - in[k];
      for (const Interval& c : chords) {
        acc[1] += c.b - c.a;
        for (size_t k = 0; k + 1 < in.size(); k += 2) {
          const double lo = std::max(c.a, in[k]), hi = std::min(c.b, in[k + 1]);
          if (hi > lo) acc[2] += hi - lo;
        }
      }
    }
    per_row[static_cast<size_t>(i)] = acc;
  }
  std::array<double, 3> vol{};
  for (const auto& row : per_row)
    for (int k = 0; k < 3; ++k) vol[k] += row[k];
  const double union_or = vol[0] + vol[1] - vol[2];
  return union_or > 0 ? vol[2] / union_or : 0.0;
}

Spheres toLocal(const LocalMesh& local, const Spheres& spheres_in, double* min_radius) {
  Spheres spheres = spheres_in;
  *min_radius = std::numeric_limits<double>::infinity();
  for (Sphere& s : spheres) {
    s.center -= local.origin;
    *min_radius = std::min(*min_radius, s.radius);
  }
  return spheres;
}

}  // namespace

double iouLocal(const LocalMesh& local, const Spheres& spheres_in, const MeasureOptions& options,
                int threads) {
  if (spheres_in.empty()) return 0.0;
  double min_radius = 0;
  const Spheres spheres = toLocal(local, spheres_in, &min_radius);
  Rng rng(options.seed);
  return overlapIou(local, spheres, options, threadCount(threads), rng);
}

Metrics measureLocal(const LocalMesh& local, const SignedDistance& sdf, const MassProperties& mesh_mass,
                     const Spheres& spheres_in, const MeasureOptions& options, int threads) {
  threads = threadCount(threads);
  Metrics m;
  m.d_eq = mesh_mass.d_eq;
  m.n_spheres = static_cast<int>(spheres_in.size());
  if (spheres_in.empty()) {
    m.hausdorff = m.mean_distance = std::numeric_limits<double>::infinity();
    m.inertia_error = 1.0;
    return m;
  }
  const Spheres spheres = toLocal(local, spheres_in, &m.min_radius);
  Rng rng(options.seed);
  m.iou = overlapIou(local, spheres, options, threads, rng);

  // The union's own mass properties against the mesh's exact ones.
  m.union_mass = unionMassProperties(spheres_in, 128);
  m.volume_ratio = mesh_mass.volume > 0 ? m.union_mass.volume / mesh_mass.volume : 0.0;
  m.inertia_error = 0;
  m.axis_angle_deg = 0;
  for (int k = 0; k < 3; ++k) {
    const double ref = mesh_mass.principal_moments[k];
    if (ref > 0)
      m.inertia_error = std::max(m.inertia_error, std::abs(m.union_mass.principal_moments[k] - ref) / ref);
    const double c =
        std::min(1.0, std::abs(m.union_mass.principal_axes.col(k).dot(mesh_mass.principal_axes.col(k))));
    m.axis_angle_deg = std::max(m.axis_angle_deg, std::acos(c) * 180.0 / M_PI);
  }

  // Surface distances. Samples are drawn in one sequence (deterministic), evaluated in parallel.
  const int n_samples = std::max(options.surface_samples, 100);
  std::vector<double> face_area(static_cast<size_t>(local.F.rows()));
  for (Eigen::Index f = 0; f < local.F.rows(); ++f) {
    const Eigen::Vector3d a = local.V.row(local.F(f, 0)), b = local.V.row(local.F(f, 1)),
                          c = local.V.row(local.F(f, 2));
    face_area[static_cast<size_t>(f)] = 0.5 * (b - a).cross(c - a).norm();
  }
  std::partial_sum(face_area.begin(), face_area.end(), face_area.begin());
  std::vector<Eigen::Vector3d> mesh_points(static_cast<size_t>(n_samples));
  for (auto& p : mesh_points) {
    const double target = rng.uniform() * face_area.back();
    const auto f = static_cast<Eigen::Index>(
        std::min<size_t>(std::upper_bound(face_area.begin(), face_area.end(), target) - face_area.begin(),
                         face_area.size() - 1));
    double u = rng.uniform(), v = rng.uniform();
    if (u + v > 1) {
      u = 1 - u;
      v = 1 - v;
    }
    const Eigen::Vector3d a = local.V.row(local.F(f, 0)), b = local.V.row(local.F(f, 1)),
                          c = local.V.row(local.F(f, 2));
    p = a + u * (b - a) + v * (c - a);
  }
  std::vector<double> sphere_area(spheres.size());
  for (size_t s = 0; s < spheres.size(); ++s) sphere_area[s] = spheres[s].radius * spheres[s].radius;
  std::partial_sum(sphere_area.begin(), sphere_area.end(), sphere_area.begin());
  std::vector<Eigen::Vector3d> union_points;
  union_points.reserve(static_cast<size_t>(n_samples));
  for (int k = 0; k < n_samples; ++k) {
    const double target = rng.uniform() * sphere_area.back();
    const size_t s = std::min<size_t>(
        std::upper_bound(sphere_area.begin(), sphere_area.end(), target) - sphere_area.begin(),
        spheres.size() - 1);
    const double z = 2 * rng.uniform() - 1, phi = 2 * M_PI * rng.uniform();
    const double rxy = std::sqrt(std::max(0.0, 1 - z * z));
    const Eigen::Vector3d q =
        spheres[s].center + spheres[s].radius * Eigen::Vector3d(rxy * std::cos(phi), rxy * std::sin(phi), z);
    if (exposed(q, spheres, static_cast<int>(s), -1)) union_points.push_back(q);
  }
  std::vector<double> d_mesh(mesh_points.size()), d_union(union_points.size());
#pragma omp parallel for schedule(dynamic, 64) num_threads(threads)
  for (int k = 0; k < static_cast<int>(mesh_points.size()); ++k)
    d_mesh[static_cast<size_t>(k)] = distanceToUnionSurface(mesh_points[static_cast<size_t>(k)], spheres);
#pragma omp parallel for schedule(dynamic, 64) num_threads(threads)
  for (int k = 0; k < static_cast<int>(union_points.size()); ++k)
    d_union[static_cast<size_t>(k)] = sdf.distance(union_points[static_cast<size_t>(k)]);
  double max_a = 0, sum_a = 0, max_b = 0, sum_b = 0;
  for (double d : d_mesh) {
    max_a = std::max(max_a, d);
    sum_a += d;
  }
  for (double d : d_union) {
    max_b = std::max(max_b, d);
    sum_b += d;
  }
  m.hausdorff = std::max(max_a, max_b);
  const double mean_a = d_mesh.empty() ? 0 : sum_a / static_cast<double>(d_mesh.size());
  const double mean_b = d_union.empty() ? mean_a : sum_b / static_cast<double>(d_union.size());
  m.mean_distance = 0.5 * (mean_a + mean_b);
  return m;
}

Metrics measureWithThreads(const Mesh& mesh, const MassProperties& mesh_mass, const Spheres& spheres,
                           const MeasureOptions& options, int threads) {
  const LocalMesh local = makeLocalMesh(mesh);
  const SignedDistance sdf(local);
  return measureLocal(local, sdf, mesh_mass, spheres, options, threads);
}

}  // namespace detail

Metrics measure(const Mesh& mesh, const MassProperties& mesh_mass, const Spheres& spheres,
                const MeasureOptions& options) {
  return detail::measureWithThreads(mesh, mesh_mass, spheres, options, 0);
}

}  // namespace clumpkit::clump
