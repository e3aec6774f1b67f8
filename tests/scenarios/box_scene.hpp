// SPDX-License-Identifier: GPL-3.0-or-later
// A small seeded scene for scenario and determinism tests: clumps of 3-6 overlapping spheres dropped into
// a box of plane walls (optionally with a servo lid), linear contact with friction and damping.
#pragma once

#include <clumpkit/dem/world.hpp>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <random>
#include <vector>

namespace clumpkit::test {

struct BoxSceneOptions {
  int clumps = 200;
  int threads = 1;
  double time_step = 2e-6;
  dem::Vec3 offset = dem::Vec3::Zero();  ///< shifts the whole scene (walls included)
  double rolling = 0.0;
  double local_damping = 0.0;
  bool servo_lid = false;
  dem::MasticDef mastic;  ///< none by default
  double skin = 0.3e-3;   ///< Verlet skin, m; 0 = libdem's automatic one
  unsigned seed = 42;
  bool sort_clumps = true;         ///< WorldDef::sort_clumps
  double radius = 0.0;             ///< > 0: every member sphere has this radius (ties in the pair owners)
  bool shape_per_clump = false;    ///< each clump gets a scaled copy of its shape, as compacted stones do
  double max_overlap_ratio = 0.5;  ///< WorldDef::max_overlap_ratio (the converging start exceeds 0.5)
};

inline dem::World makeBoxScene(const BoxSceneOptions& o) {
  using dem::Vec3;
  dem::WorldDef def;
  def.time_step = o.time_step;
  def.threads = o.threads;
  def.verlet_skin = o.skin;
  def.sort_clumps = o.sort_clumps;
  def.max_overlap_ratio = o.max_overlap_ratio;
  dem::World w(def);
  dem::MaterialDef mat;
  mat.normal_stiffness = 1e5;
  mat.tangential_stiffness = 5e4;
  mat.friction = 0.5;
  mat.restitution = 0.5;
  mat.rolling_friction = o.rolling;
  mat.local_damping = o.local_damping;
  mat.mastic = o.mastic;
  const auto m = w.addMaterial(mat);
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  std::vector<dem::ClumpShapeDef> shapes;
  for (int t = 0; t < 6; ++t) {
    dem::ClumpShapeDef shape;
    const int n = 3 + t % 4;
    for (int k = 0; k < n; ++k)
      shape.spheres.push_back(
          {Vec3(1.2e-3 * k, 0.8e-3 * std::sin(1.7 * k + t), 0.6e-3 * std::cos(2.3 * k * t)),
           o.radius > 0.0 ? o.radius + 0.0 * uni(rng) : 1e-3 + 0.8e-3 * uni(rng)});
    if (!o.shape_per_clump) w.addShape(shape);
    shapes.push_back(shape);
  }
  const int side = static_cast<int>(std::ceil(std::sqrt(o.clumps / 4.0)));
  const double cell = 9e-3, box = side * cell;
  for (int c = 0; c < o.clumps; ++c) {
    const int i = c % side, j = (c / side) % side, k = c / (side * side);
    dem::ClumpDef d;
    d.shape = static_cast<int>(rng() % 6);
    if (o.shape_per_clump) {
      dem::ClumpShapeDef scaled = shapes[static_cast<size_t>(d.shape)];
      const double f = 0.85 + 0.02 * (c % 8);
      for (auto& sphere : scaled.spheres) {
        sphere.center *= f;
        sphere.radius *= f;
      }
      d.shape = w.addShape(scaled);
    }
    d.material = m;
    d.position = o.offset + Vec3((i + 0.5) * cell, (j + 0.5) * cell, 3e-3 + k * cell);
    d.orientation = dem::Quat(uni(rng) - 0.5, uni(rng) - 0.5, uni(rng) - 0.5, uni(rng) - 0.5).normalized();
    // Converging on the box axis so that clumps collide early and keep touching.
    const Vec3 inward = Vec3(0.5 * box, 0.5 * box, 0) - (d.position - o.offset);
    d.velocity = Vec3(200.0 * inward.x() + 0.6 * (uni(rng) - 0.5),
                      200.0 * inward.y() + 0.6 * (uni(rng) - 0.5), -1.0 + (uni(rng) - 0.5));
    d.angular_velocity = Vec3(20 * (uni(rng) - 0.5), 20 * (uni(rng) - 0.5), 20 * (uni(rng) - 0.5));
    w.addClump(d);
  }
  const std::vector<std::pair<Vec3, Vec3>> planes = {{Vec3::Zero(), Vec3::UnitX()},
                                                     {Vec3(box, 0, 0), -Vec3::UnitX()},
                                                     {Vec3::Zero(), Vec3::UnitY()},
                                                     {Vec3(0, box, 0), -Vec3::UnitY()},
                                                     {Vec3::Zero(), Vec3::UnitZ()}};
  for (const auto& [p, n] : planes) {
    dem::WallDef wall;
    wall.material = m;
    wall.point = o.offset + p;
    wall.normal = n;
    w.addWall(wall);
  }
  if (o.servo_lid) {
    dem::WallDef lid;
    lid.material = m;
    lid.point = o.offset + Vec3(0, 0, 3e-3 + (o.clumps / (side * side) + 1) * cell);
    lid.normal = -Vec3::UnitZ();
    lid.motion = dem::WallMotion::Servo;
    lid.servo_target_force = 2.0;
    lid.servo_max_speed = 0.2;
    w.addWall(lid);
  }
  return w;
}

/// FNV-1a over the bits of every clump's pose and velocities and the energy report.
inline std::uint64_t stateHash(const dem::World& w) {
  std::uint64_t h = 1469598103934665603ull;
  auto mix = [&](double v) {
    std::uint64_t bits;
    std::memcpy(&bits, &v, sizeof bits);
    for (int b = 0; b < 8; ++b) {
      h ^= (bits >> (8 * b)) & 0xff;
      h *= 1099511628211ull;
    }
  };
  auto mixv = [&](const dem::Vec3& v) {
    mix(v.x());
    mix(v.y());
    mix(v.z());
  };
  for (int c = 0; c < w.numClumps(); ++c) {
    mixv(w.position(c));
    const auto q = w.orientation(c);
    mix(q.w());
    mix(q.x());
    mix(q.y());
    mix(q.z());
    mixv(w.velocity(c));
    mixv(w.angularMomentum(c));
    mixv(w.force(c));
  }
  const auto e = w.energy();
  mix(e.elastic);
  mix(e.dissipated_damping);
  mix(e.dissipated_friction);
  mix(e.wall_work);
  for (int k = 0; k < w.numWalls(); ++k) {
    mixv(w.wall(k).point);
    mixv(w.wall(k).force);
  }
  return h;
}

}  // namespace clumpkit::test
