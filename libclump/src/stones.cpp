// SPDX-License-Identifier: GPL-3.0-or-later
// Synthetic stones: an icosphere whose vertices are moved along their own direction by a star-shaped radial
// function, then stretched linearly. Both maps keep the star centre on the inner side of every face, which
// is what makes the result closed, manifold, outward and free of self-intersections.
#include "clumpkit/clump/stones.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <unordered_map>
#include <vector>

namespace clumpkit::clump {

namespace {

constexpr double kPi = 3.14159265358979323846;

// SplitMix64: tiny, fast and identical on every platform (std:: distributions are not).
class Random {
 public:
  explicit Random(std::uint64_t seed) : state_(seed) {}
  std::uint64_t next() {
    std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double uniform() { return static_cast<double>(next() >> 11) * (1.0 / 9007199254740992.0); }
  double range(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  Eigen::Vector3d direction() {
    const double z = 2.0 * uniform() - 1.0;
    const double phi = 2.0 * kPi * uniform();
    const double s = std::sqrt(std::max(0.0, 1.0 - z * z));
    return {s * std::cos(phi), s * std::sin(phi), z};
  }

 private:
  std::uint64_t state_;
};

struct Sphere {
  std::vector<Eigen::Vector3d> vertices;  // unit vectors
  std::vector<std::array<int, 3>> faces;  // counter-clockwise seen from outside
};

Sphere icosphere(int subdivisions) {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  Sphere s;
  const double raw[12][3] = {{-1, t, 0},  {1, t, 0},  {-1, -t, 0}, {1, -t, 0}, {0, -1, t},  {0, 1, t},
                             {0, -1, -t}, {0, 1, -t}, {t, 0, -1},  {t, 0, 1},  {-t, 0, -1}, {-t, 0, 1}};
  for (const auto& v : raw) s.vertices.push_back(Eigen::Vector3d(v[0], v[1], v[2]).normalized());
  s.faces = {{0, 11, 5},  {0, 5, 1},  {0, 1, 7},  {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
             {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
             {3, 8, 9},   {4, 9, 5},  {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
  for (auto& f : s.faces) {
    const double det = s.vertices[f[0]].dot(s.vertices[f[1]].cross(s.vertices[f[2]]));
    if (det < 0) std::swap(f[1], f[2]);
  }
  for (int level = 0; level < subdivisions; ++level) {
    std::unordered_map<std::uint64_t, int> midpoints;
    auto midpoint = [&](int a, int b) {
      const std::uint64_t key =
          (static_cast<std::uint64_t>(std::min(a, b)) << 32) | static_cast<std::uint64_t>(std::max(a, b));
      auto it = midpoints.find(key);
      if (it != midpoints.end()) return it->second;
      s.vertices.push_back((s.vertices[a] + s.vertices[b]).normalized());
      const int index = static_cast<int>(s.vertices.size()) - 1;
      midpoints.emplace(key, index);
      return index;
    };
    std::vector<std::array<int, 3>> finer;
    finer.reserve(s.faces.size() * 4);
    for (const auto& f : s.faces) {
      const int ab = midpoint(f[0], f[1]), bc = midpoint(f[1], f[2]), ca = midpoint(f[2], f[0]);
      finer.push_back({f[0], ab, ca});
      finer.push_back({f[1], bc, ab});
      finer.push_back({f[2], ca, bc});
      finer.push_back({ab, bc, ca});
    }
    s.faces = std::move(finer);
  }
  return s;
}

// Smooth random relief: a sum of plane waves restricted to the unit sphere, scaled to the requested RMS.
class Relief {
 public:
  Relief(Random& rng, double rms, int waves = 24) {
    double power = 0.0;
    for (int i = 0; i < waves; ++i) {
      const double frequency = rng.range(1.5, 6.0);
      Wave w{frequency * rng.direction(), std::pow(frequency, -1.5), rng.range(0.0, 2.0 * kPi)};
      power += 0.5 * w.amplitude * w.amplitude;
      waves_.push_back(w);
    }
    const double scale = power > 0 ? rms / std::sqrt(power) : 0.0;
    for (auto& w : waves_) w.amplitude *= scale;
  }
  double operator()(const Eigen::Vector3d& u) const {
    double sum = 0.0;
    for (const auto& w : waves_) sum += w.amplitude * std::cos(w.k.dot(u) + w.phase);
    return sum;
  }

 private:
  struct Wave {
    Eigen::Vector3d k;
    double amplitude, phase;
  };
  std::vector<Wave> waves_;
};

// Well-spread random directions (best of several candidates, Mitchell's algorithm).
std::vector<Eigen::Vector3d> spreadDirections(Random& rng, int count) {
  std::vector<Eigen::Vector3d> out;
  for (int i = 0; i < count; ++i) {
    Eigen::Vector3d best = rng.direction();
    double best_gap = -2.0;
    for (int c = 0; c < 10; ++c) {
      const Eigen::Vector3d candidate = c == 0 ? best : rng.direction();
      double gap = 2.0;
      for (const auto& d : out) gap = std::min(gap, 1.0 - candidate.dot(d));
      if (gap > best_gap) best_gap = gap, best = candidate;
    }
    out.push_back(best);
  }
  return out;
}

struct Plane {
  Eigen::Vector3d normal;
  double offset;
};

struct Dent {
  Eigen::Vector3d center;
  double angular_radius, depth;
};

struct KindDefaults {
  Eigen::Vector3d aspect;
  double roughness;
  int facets;
  int dents;
};

KindDefaults defaultsFor(StoneKind kind) {
  switch (kind) {
    case StoneKind::Crushed:
      return {{1.0, 0.85, 0.7}, 0.008, 16, 0};
    case StoneKind::Elongated:
      return {{2.5, 1.0, 0.8}, 0.035, 0, 0};
    case StoneKind::Flat:
      return {{1.0, 0.8, 0.3}, 0.03, 0, 0};
    case StoneKind::Dented:
      return {{1.0, 0.85, 0.75}, 0.015, 0, 4};
  }
  return {{1, 1, 1}, 0.0, 0, 0};
}

Eigen::Matrix3d randomRotation(Random& rng) {
  // Shoemake's uniform random unit quaternion.
  const double u1 = rng.uniform(), u2 = rng.uniform(), u3 = rng.uniform();
  const double a = std::sqrt(1.0 - u1), b = std::sqrt(u1);
  const Eigen::Quaterniond q(b * std::cos(2 * kPi * u3), a * std::sin(2 * kPi * u2),
                             a * std::cos(2 * kPi * u2), b * std::sin(2 * kPi * u3));
  return q.normalized().toRotationMatrix();
}

}  // namespace

const char* stoneKindName(StoneKind kind) {
  switch (kind) {
    case StoneKind::Crushed:
      return "crushed";
    case StoneKind::Elongated:
      return "elongated";
    case StoneKind::Flat:
      return "flat";
    case StoneKind::Dented:
      return "dented";
  }
  return "?";
}

StoneKind stoneKindFromName(const std::string& name) {
  for (StoneKind kind : {StoneKind::Crushed, StoneKind::Elongated, StoneKind::Flat, StoneKind::Dented})
    if (name == stoneKindName(kind)) return kind;
  throw Error("unknown stone kind '" + name + "' (expected crushed, elongated, flat or dented)");
}

std::uint64_t stoneSeed(std::uint64_t base_seed, std::uint64_t index) {
  Random rng(base_seed ^ (0xD1B54A32D192ED03ull * (index + 1)));
  return rng.next();
}

Mesh makeStone(const StoneOptions& options) {
  if (!(options.size > 0.0) || !std::isfinite(options.size))
    throw Error("stone size must be positive and finite, got " + std::to_string(options.size));
  if (options.subdivisions < 1 || options.subdivisions > 7)
    throw Error("stone subdivisions must be in 1..7, got " + std::to_string(options.subdivisions));
  if (!options.center.allFinite()) throw Error("stone center must be finite");

  Random rng(options.seed);
  const KindDefaults defaults = defaultsFor(options.kind);
  const double roughness = options.roughness >= 0.0 ? options.roughness : defaults.roughness;

  // Aspect ratios jitter a little per stone so a library of one kind is not one shape.
  Eigen::Vector3d aspect = defaults.aspect;
  for (int i = 1; i < 3; ++i) aspect[i] *= rng.range(0.93, 1.07);

  const Relief relief(rng, roughness);

  std::vector<Plane> planes;
  for (const auto& n : spreadDirections(rng, defaults.facets)) planes.push_back({n, rng.range(0.70, 0.90)});

  std::vector<Dent> dents;
  for (const auto& c : spreadDirections(rng, defaults.dents))
    dents.push_back({c, rng.range(0.5, 0.75), rng.range(0.30, 0.45)});

  const Eigen::Matrix3d rotation =
      options.random_orientation ? randomRotation(rng) : Eigen::Matrix3d::Identity();

  // Radial function of the unit direction u: star-shaped by construction (one positive radius per u).
  auto radius = [&](const Eigen::Vector3d& u) {
    double r = 1.0;
    if (!planes.empty()) {
      r = 1.2;  // corners beyond this radius are rounded off, as on real crushed stone
      for (const auto& p : planes) {
        const double c = u.dot(p.normal);
        if (c > 1e-12) r = std::min(r, p.offset / c);
      }
    }
    double dent = 0.0;
    for (const auto& d : dents) {
      const double angle = std::acos(std::clamp(u.dot(d.center), -1.0, 1.0));
      if (angle < d.angular_radius) dent += d.depth * 0.5 * (1.0 + std::cos(kPi * angle / d.angular_radius));
    }
    r *= 1.0 - std::min(dent, 0.6);
    r *= 1.0 + relief(u);
    return std::max(r, 0.05);
  };

  const Sphere sphere = icosphere(options.subdivisions);
  const int nv = static_cast<int>(sphere.vertices.size());
  std::vector<Eigen::Vector3d> local(nv);
  double xmin = 1e300, xmax = -1e300;
  for (int i = 0; i < nv; ++i) {
    const Eigen::Vector3d& u = sphere.vertices[i];
    local[i] = aspect.cwiseProduct(radius(u) * u);
    xmin = std::min(xmin, local[i].x());
    xmax = std::max(xmax, local[i].x());
  }
  const double scale = options.size / (xmax - xmin);

  // Every face must see the star centre (the origin of `local`) on its inner side; then the radial cones
  // over the faces tile space without overlap and the surface cannot intersect itself.
  for (const auto& f : sphere.faces) {
    const double det = local[f[0]].dot(local[f[1]].cross(local[f[2]]));
    if (!(det > 0.0))
      throw Error("stone generator: a face turned inside out; use more subdivisions (got " +
                  std::to_string(options.subdivisions) + ")");
  }

  Mesh mesh;
  mesh.units = options.units;
  mesh.V.resize(nv, 3);
  for (int i = 0; i < nv; ++i) mesh.V.row(i) = (options.center + rotation * (scale * local[i])).transpose();
  mesh.F.resize(static_cast<Eigen::Index>(sphere.faces.size()), 3);
  for (std::size_t i = 0; i < sphere.faces.size(); ++i)
    mesh.F.row(static_cast<Eigen::Index>(i)) << sphere.faces[i][0], sphere.faces[i][1], sphere.faces[i][2];
  return mesh;
}

}  // namespace clumpkit::clump
