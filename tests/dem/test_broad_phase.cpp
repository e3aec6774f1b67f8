// SPDX-License-Identifier: GPL-3.0-or-later
// Broad phase: the Verlet lists find every overlapping pair of member spheres from different clumps (and
// none inside one clump), with a 1:10 size ratio and moving spheres, compared with a brute-force search.
#include <gtest/gtest.h>

#include <clumpkit/dem/world.hpp>

#include <random>
#include <set>
#include <utility>

namespace dem = clumpkit::dem;
using dem::Vec3;

namespace {

std::set<std::pair<int, int>> bruteForce(const dem::World& w) {
  std::set<std::pair<int, int>> out;
  for (int i = 0; i < w.numSpheres(); ++i)
    for (int j = i + 1; j < w.numSpheres(); ++j) {
      if (w.sphereClump(i) == w.sphereClump(j)) continue;
      const double rr = w.sphereRadius(i) + w.sphereRadius(j);
      if ((w.spherePosition(i) - w.spherePosition(j)).squaredNorm() < rr * rr) out.insert({i, j});
    }
  return out;
}

std::set<std::pair<int, int>> reported(const dem::World& w) {
  std::set<std::pair<int, int>> out;
  for (const auto& c : w.contacts())
    if (c.b >= 0) out.insert({std::min(c.sphere_a, c.sphere_b), std::max(c.sphere_a, c.sphere_b)});
  return out;
}

/// A world without gravity, with a fixed time step and skin.
dem::WorldDef gravityFree(double dt, double skin) {
  dem::WorldDef def;
  def.gravity = Vec3::Zero();
  def.time_step = dt;
  def.verlet_skin = skin;
  return def;
}

}  // namespace

TEST(BroadPhase, FindsEveryOverlapWithTenToOneSizes) {
  dem::WorldDef def;
  def.gravity = Vec3::Zero();
  def.time_step = 2e-6;
  dem::World world(def);
  dem::MaterialDef mat;
  mat.normal_stiffness = 1e4;  // soft: overlaps stay moderate
  mat.restitution = 0.9;
  world.addMaterial(mat);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  // Single spheres from 0.5 to 5 mm and a few 3-sphere clumps, moving and colliding.
  for (int k = 0; k < 6; ++k) {
    dem::ClumpShapeDef s;
    s.spheres.push_back({Vec3::Zero(), 0.5e-3 * std::pow(10.0, k / 5.0)});
    world.addShape(s);
  }
  dem::ClumpShapeDef tri;
  tri.spheres = {{Vec3(0, 0, 0), 2e-3}, {Vec3(2.5e-3, 0, 0), 1e-3}, {Vec3(0, 2.5e-3, 0), 0.6e-3}};
  world.addShape(tri);
  for (int c = 0; c < 216; ++c) {  // 6 x 6 x 6 lattice, 11 mm apart (largest sphere 5 mm)
    dem::ClumpDef d;
    d.shape = static_cast<int>(rng() % 7);
    d.position = Vec3(c % 6, (c / 6) % 6, c / 36) * 0.011;
    d.velocity = Vec3(uni(rng) - 0.5, uni(rng) - 0.5, uni(rng) - 0.5) * 6.0;
    d.angular_velocity = Vec3(uni(rng) - 0.5, uni(rng) - 0.5, uni(rng) - 0.5) * 200.0;
    world.addClump(d);
  }
  int rebuilds = 0, checked = 0;
  size_t most = 0;
  for (int s = 0; s <= 4000; ++s) {
    if (world.step().rebuilt_neighbours) ++rebuilds;
    if (s % 400 == 0) {
      const auto expected = bruteForce(world);
      EXPECT_EQ(reported(world), expected) << "step " << s;
      most = std::max(most, expected.size());
      ++checked;
    }
  }
  EXPECT_GE(most, 4u);
  EXPECT_GT(rebuilds, 2);
  EXPECT_LT(rebuilds, 2000);  // the skin saves rebuilds (3 m/s, the automatic skin)
  EXPECT_GE(world.numNeighbourPairs(), static_cast<int>(reported(world).size()));
}

TEST(BroadPhase, PairsInsideOneClumpAreNeverContacts) {
  dem::WorldDef def;
  def.gravity = Vec3::Zero();
  def.time_step = 1e-5;
  dem::World world(def);
  world.addMaterial({});
  dem::ClumpShapeDef s;
  for (int k = 0; k < 5; ++k) s.spheres.push_back({Vec3(0.5e-3 * k, 0, 0), 1e-3});
  world.addShape(s);
  dem::ClumpDef c;
  c.angular_velocity = Vec3(3, 1, 2);
  world.addClump(c);
  for (int i = 0; i < 100; ++i) EXPECT_EQ(world.step().contacts, 0);
  EXPECT_EQ(world.numNeighbourPairs(), 0);
  EXPECT_NEAR(world.velocity(0).norm(), 9.81 * 0 + 0.0, 1e-15);
}

// A precessing mould (the gyratory compactor) and a tilting floor, their poses set by the application
// every step: the tight bound on how far a wall moved (|dp| + D |dn|) must never miss a sphere-wall
// contact, and must rebuild clearly less often than the old, loose bound |dp| + 2 |dn| (D + R) would.
namespace {

void tiltingWalls(int threads, dem::StageTimes* out) {
  constexpr double kRadius = 1e-3, kMould = 0.02, kHeight = 0.04, kSkin = 2e-4, kDt = 1e-5;
  constexpr double kTilt = 0.05, kOmega = 2.0 * M_PI / 0.02;
  constexpr int kSteps = 2000;  // one precession
  dem::World world(gravityFree(kDt, kSkin));
  world.setThreads(threads);
  dem::MaterialDef mat;
  mat.normal_stiffness = 2e3;  // soft, heavily damped: the walls barely push the spheres about
  mat.restitution = 0.1;
  mat.local_damping = 0.7;
  world.addMaterial(mat);
  dem::ClumpShapeDef ball;
  ball.spheres.push_back({Vec3::Zero(), kRadius});
  world.addShape(ball);
  // Spheres in a shell just inside the mould and in a layer just above the floor, clear of both at first,
  // so that the walls sweep into and out of them as they tilt.
  // Lattices 3 mm apart (no two spheres touch), random clearance of 0.05 to 0.55 radii from the wall.
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  auto add = [&](const Vec3& x) {
    dem::ClumpDef c;
    c.position = x;
    world.addClump(c);
  };
  for (int k = 0; k < 40; ++k)
    for (int row = 0; row < 11; ++row) {
      const double phi = 2.0 * M_PI * k / 40.0, rho = kMould - kRadius * (1.05 + 0.5 * uni(rng));
      add(Vec3(rho * std::cos(phi), rho * std::sin(phi), 0.005 + 0.003 * row));
    }
  for (int i = -5; i <= 5; ++i)
    for (int j = -5; j <= 5; ++j)
      if (std::hypot(i, j) * 0.003 < kMould - 3.0 * kRadius)
        add(Vec3(0.003 * i, 0.003 * j, kRadius * (1.05 + 0.5 * uni(rng))));
  dem::WallDef floor;
  floor.type = dem::WallType::Plane;
  const dem::WallId floor_id = world.addWall(floor);
  dem::WallDef mould;
  mould.type = dem::WallType::Cylinder;
  mould.point = Vec3(0, 0, 0.5 * kHeight);
  mould.normal = Vec3(std::sin(kTilt), 0, std::cos(kTilt));  // already tilted: no jerk at the first step
  mould.radius = kMould;
  const dem::WallId mould_id = world.addWall(mould);

  auto wallContacts = [&](int wall) {
    std::set<int> out;
    for (const auto& c : world.contacts())
      if (c.b == -1 - wall) out.insert(c.sphere_a);
    return out;
  };
  int rebuilds = 0, checked = 0;
  size_t most = 0;
  for (int s = 1; s <= kSteps; ++s) {
    const double t = s * kDt;
    dem::WallState& m = world.wall(mould_id);
    m.normal =
        Vec3(std::sin(kTilt) * std::cos(kOmega * t), std::sin(kTilt) * std::sin(kOmega * t), std::cos(kTilt));
    dem::WallState& f = world.wall(floor_id);
    f.normal = Vec3(0, std::sin(kTilt * std::sin(kOmega * t)), std::cos(kTilt * std::sin(kOmega * t)));
    if (world.step().rebuilt_neighbours) ++rebuilds;
    // Brute force: plane gap (x - p).n, cylinder gap R - |(x - p) x a|, contact when below the radius.
    std::set<int> on_floor, on_mould;
    for (int i = 0; i < world.numSpheres(); ++i) {
      const Vec3 x = world.spherePosition(i);
      if ((x - f.point).dot(f.normal) < kRadius) on_floor.insert(i);
      if (kMould - (x - m.point).cross(m.normal).norm() < kRadius) on_mould.insert(i);
    }
    ASSERT_EQ(wallContacts(floor_id), on_floor) << "step " << s;
    ASSERT_EQ(wallContacts(mould_id), on_mould) << "step " << s;
    most = std::max(most, on_mould.size() + on_floor.size());
    ++checked;
  }
  EXPECT_GE(most, 30u);
  // The loose bound grows by 2 (D + R) |dn| per step, dn = tilt * omega * dt, D ~ the farthest corner of
  // the sphere box (margin r + skin) from the mould's point; it would rebuild every limit / growth steps.
  const double far = Vec3(kMould + kSkin, kMould + kSkin, 0.5 * kHeight + kSkin).norm();
  const double loose_every = 0.5 * kSkin / (2.0 * (far + kMould) * kTilt * kOmega * kDt);
  EXPECT_LT(rebuilds, 0.6 * kSteps / loose_every) << rebuilds << " rebuilds";
  EXPECT_GT(rebuilds, 10);
  // Each rebuild is put down to its first cause: here mostly the walls' motion (the spheres they push
  // rebuild some: 30 of 104).
  const dem::StageTimes& t = world.stageTimes();
  EXPECT_EQ(t.rebuilds, rebuilds);
  EXPECT_EQ(t.rebuilds_for_clumps + t.rebuilds_for_walls + t.rebuilds_for_skin + t.rebuilds_forced, rebuilds);
  EXPECT_GT(t.rebuilds_for_walls, 2 * t.rebuilds_for_clumps);
  *out = t;
}

}  // namespace

TEST(BroadPhase, TiltingWallsMissNoContactAndRebuildRarely) {
  dem::StageTimes one, two;
  tiltingWalls(1, &one);
  // Two threads decide each rebuild inside the fused step: the same rebuilds, for the same causes.
  tiltingWalls(2, &two);
  EXPECT_EQ(two.rebuilds, one.rebuilds);
  EXPECT_EQ(two.rebuilds_for_clumps, one.rebuilds_for_clumps);
  EXPECT_EQ(two.rebuilds_for_walls, one.rebuilds_for_walls);
  EXPECT_EQ(two.rebuilds_for_skin, one.rebuilds_for_skin);
  EXPECT_EQ(two.rebuilds_forced, one.rebuilds_forced);
}

namespace {

/// Adds the material and one shape, a single sphere of 1 mm: the worlds of the skin tests below.
void addMaterialAndBall(dem::World& world, const dem::MaterialDef& mat) {
  world.addMaterial(mat);
  dem::ClumpShapeDef ball;
  ball.spheres.push_back({Vec3::Zero(), 1e-3});
  world.addShape(ball);
}

/// A 5 x 5 x 5 lattice of 1 mm spheres `spacing` apart, without gravity, moving at random velocities of
/// up to `speed` on each axis.
dem::World sphereLattice(double spacing, double speed) {
  dem::WorldDef def;  // verlet_skin = 0: automatic
  def.gravity = Vec3::Zero();
  def.time_step = 1e-5;
  dem::World world(def);
  dem::MaterialDef mat;
  mat.normal_stiffness = 1e4;
  mat.restitution = 0.9;
  addMaterialAndBall(world, mat);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  for (int c = 0; c < 125; ++c) {
    dem::ClumpDef d;
    d.position = Vec3(c % 5, (c / 5) % 5, c / 25) * spacing;
    d.velocity = speed * Vec3(uni(rng), uni(rng), uni(rng));
    world.addClump(d);
  }
  return world;
}

}  // namespace

// The automatic skin follows the motion. Spheres at rest 0.08 r apart, listed by the starting skin of
// 0.2 r but never touching, cost work at every step and never trigger a rebuild: the skin thins to its
// floor of 0.05 r and the idle pairs leave the list. Spheres flying about rebuild often with few idle
// pairs: the skin thickens to its ceiling of 1.0 r, and no contact is missed on the way.
TEST(BroadPhase, AutomaticSkinThinsAtRestAndThickensInMotion) {
  constexpr double kRadius = 1e-3;
  dem::World rest = sphereLattice(2.08 * kRadius, 0.0);
  EXPECT_DOUBLE_EQ(rest.verletSkin(), 0.2 * kRadius);
  rest.step();
  EXPECT_EQ(rest.numNeighbourPairs(), 300);  // the lattice's nearest neighbours
  for (int s = 0; s < 1000; ++s) ASSERT_EQ(rest.step().contacts, 0);
  EXPECT_DOUBLE_EQ(rest.verletSkin(), 0.05 * kRadius);
  EXPECT_EQ(rest.numNeighbourPairs(), 0);
  EXPECT_EQ(rest.stageTimes().rebuilds, 2);  // 0.2 r to 0.1 r to 0.05 r, then nothing left to save
  EXPECT_EQ(rest.stageTimes().rebuilds_for_skin, 2);
  rest.setPose(0, rest.position(0), rest.orientation(0));  // set by hand: searched again at the next step
  EXPECT_TRUE(rest.step().rebuilt_neighbours);
  EXPECT_EQ(rest.stageTimes().rebuilds_forced, 1);
  EXPECT_EQ(rest.stageTimes().rebuilds, 3);
  for (int c = 0; c < rest.numClumps(); ++c) ASSERT_EQ(rest.velocity(c), Vec3::Zero());

  dem::World gas = sphereLattice(2.5 * kRadius, 2.0);
  int collisions = 0;
  for (int s = 0; s < 1000; ++s) {
    collisions += gas.step().contacts;
    ASSERT_EQ(reported(gas), bruteForce(gas)) << "step " << s;
  }
  EXPECT_GT(collisions, 50);
  EXPECT_DOUBLE_EQ(gas.verletSkin(), 1.0 * kRadius);
  const dem::StageTimes& t = gas.stageTimes();
  EXPECT_GT(t.rebuilds, 10);
  EXPECT_EQ(t.rebuilds_for_clumps, t.rebuilds);  // no walls, and no skin a rest would thin
}

// Contacts coming and going while the skin thins: the spheres of a lattice fall under gravity into a box
// and settle (heavily damped), and every contact is found as the skin shrinks well below its start.
TEST(BroadPhase, AutomaticSkinMissesNoContactWhileABedSettles) {
  constexpr double kRadius = 1e-3;
  dem::WorldDef def;
  def.time_step = 5e-6;
  dem::World world(def);
  dem::MaterialDef mat;
  mat.normal_stiffness = 1e4;
  mat.tangential_stiffness = 5e3;
  mat.friction = 0.5;
  mat.restitution = 0.2;
  mat.local_damping = 0.5;
  addMaterialAndBall(world, mat);
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  for (int c = 0; c < 125; ++c) {
    dem::ClumpDef d;
    d.position = Vec3(1.0 + c % 5, 1.0 + (c / 5) % 5, 1.0 + c / 25) * 2.4 * kRadius +
                 0.1 * kRadius * Vec3(uni(rng), uni(rng), uni(rng));
    world.addClump(d);
  }
  const double side = 6 * 2.4 * kRadius;
  for (const auto& [p, n] : std::vector<std::pair<Vec3, Vec3>>{{Vec3::Zero(), Vec3::UnitX()},
                                                               {Vec3(side, 0, 0), -Vec3::UnitX()},
                                                               {Vec3::Zero(), Vec3::UnitY()},
                                                               {Vec3(0, side, 0), -Vec3::UnitY()},
                                                               {Vec3::Zero(), Vec3::UnitZ()}}) {
    dem::WallDef wall;
    wall.point = p;
    wall.normal = n;
    world.addWall(wall);
  }
  double thinnest = 1.0;
  size_t most = 0;
  for (int s = 0; s < 24000; ++s) {
    world.step();
    thinnest = std::min(thinnest, world.verletSkin());
    if (s % 4 != 0) continue;  // a contact lasts ~60 steps here
    const auto expected = bruteForce(world);
    ASSERT_EQ(reported(world), expected) << "step " << s;
    most = std::max(most, expected.size());
  }
  EXPECT_GT(most, 100u) << "thinnest skin " << thinnest;
  EXPECT_LT(thinnest, 0.15 * kRadius) << most << " contacts at most";
}

// Two spheres sliding past each other in contact fly apart by more than a thin skin in one step, so the
// rebuild that follows finds them out of reach. The pair must stay listed for that step all the same, so
// that its friction spring is released and counted as with a thick skin, bit for bit.
TEST(BroadPhase, AContactThatJumpsPastTheSkinStillReleasesItsSpring) {
  auto run = [](double skin) {
    dem::WorldDef def;
    def.gravity = Vec3::Zero();
    def.time_step = 1e-6;
    def.verlet_skin = skin;
    dem::World world(def);
    dem::MaterialDef mat;
    mat.normal_stiffness = 1e5;
    mat.tangential_stiffness = 5e4;
    mat.friction = 0.5;
    mat.restitution = 1.0;
    addMaterialAndBall(world, mat);
    dem::ClumpDef a, b;
    a.position = Vec3(-1e-3 + 3e-6, 0, 0);  // 6 um of overlap: 2 um after the first step, apart after two
    a.velocity = Vec3(-2.0, 0.5, 0);        // apart by 4 um per step, sliding at 1 m/s
    b.position = Vec3(1e-3 - 3e-6, 0, 0);
    b.velocity = Vec3(2.0, -0.5, 0);
    world.addClump(a);
    world.addClump(b);
    for (int s = 0; s < 3; ++s) world.step();
    EXPECT_TRUE(world.contacts().empty());
    return world.energy().dissipated_friction;
  };
  const double thick = run(1e-3), thin = run(1e-6);
  EXPECT_GT(thick, 0.0);  // the spring loaded in the first step is released when the spheres part
  EXPECT_EQ(thin, thick);
}

// A rod rocking to and fro turns through many times its net angle. The lists are rebuilt when a sphere may
// have moved by half the skin, from the net turn (the chord of the rotation since the rebuild): summed
// angles would rebuild here once per rocking period. Its tip touches and leaves a ball at every swing,
// and the lists must find each contact.
TEST(BroadPhase, ARockingClumpRebuildsByItsNetTurnAndMissesNoContact) {
  constexpr double kRadius = 1e-3, kArm = 5e-3, kSkin = 0.2e-3, kDt = 1e-5;
  constexpr double kAmplitude = 0.004, kPeriod = 200 * kDt;  // net turn +-0.004 rad: 0.02 mm at the tip
  dem::World world(gravityFree(kDt, kSkin));
  dem::MaterialDef mat;
  mat.normal_stiffness = 1.0;  // soft: the ball hardly moves
  mat.tangential_stiffness = 0.0;
  mat.friction = 0.0;
  addMaterialAndBall(world, mat);
  dem::ClumpShapeDef rod;
  rod.spheres = {{Vec3(-kArm, 0, 0), kRadius}, {Vec3(kArm, 0, 0), kRadius}};
  const dem::ShapeId rod_shape = world.addShape(rod);
  dem::ClumpDef r;
  r.shape = rod_shape;
  const dem::ClumpId rod_id = world.addClump(r);
  dem::ClumpDef ball;  // beside the tip, 0.01 mm clear of it at rest: touched on every swing towards it
  ball.position = Vec3(kArm, 2.0 * kRadius + 0.01e-3, 0);
  const dem::ClumpId ball_id = world.addClump(ball);
  const double w0 = kAmplitude * 2.0 * M_PI / kPeriod;
  int rebuilds = 0, touching = 0;
  const int steps = 20 * static_cast<int>(kPeriod / kDt);
  for (int s = 0; s < steps; ++s) {
    world.setVelocity(rod_id, Vec3::Zero(), Vec3(0, 0, w0 * std::cos(2.0 * M_PI * s * kDt / kPeriod)));
    world.setVelocity(ball_id, Vec3::Zero(), Vec3::Zero());  // held in place
    if (world.step().rebuilt_neighbours) ++rebuilds;
    const auto expected = bruteForce(world);
    ASSERT_EQ(reported(world), expected) << "step " << s;
    touching += expected.empty() ? 0 : 1;
  }
  // Summed angles add 4 amplitudes per period, 0.08 mm at the tip against half the skin (0.1 mm): they
  // would rebuild about 16 times.
  EXPECT_GT(touching, steps / 10);
  EXPECT_LT(touching, steps * 9 / 10);
  EXPECT_LE(rebuilds, 2);
}
