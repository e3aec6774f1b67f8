// SPDX-License-Identifier: GPL-3.0-or-later
// Rotational and translational leapfrog against analytic answers: the torque-free asymmetric top
// (Jacobi elliptic functions), second-order convergence of the orientation, conservation over long runs,
// needle, flat and degenerate bodies, a single sphere, and constant-torque spin-up.
#include <gtest/gtest.h>

#include <clumpkit/dem/world.hpp>

#include <cmath>

#include "dem/rigid_reference.hpp"

namespace dem = clumpkit::dem;
using clumpkit::test::angleBetween;
using clumpkit::test::FreeTop;
using dem::Quat;
using dem::Vec3;

namespace {

/// One body with the given principal moments (template frame = principal frame), no gravity, no contacts.
dem::World freeBody(const Vec3& inertia, const Vec3& w0, double dt, const Quat& q0 = Quat::Identity()) {
  dem::WorldDef def;
  def.gravity = Vec3::Zero();
  def.time_step = dt;
  dem::World world(def);
  const auto mat = world.addMaterial({});
  dem::ClumpShapeDef shape;
  shape.spheres.push_back({Vec3::Zero(), 0.1});
  shape.mass = 1.0;
  shape.inertia = inertia.asDiagonal();
  const auto sid = world.addShape(shape);
  dem::ClumpDef c;
  c.shape = sid;
  c.material = mat;
  c.orientation = q0;
  c.angular_velocity = q0 * w0;
  world.addClump(c);
  return world;
}

Vec3 bodyOmega(const dem::World& w) { return w.orientation(0).conjugate() * w.angularVelocity(0); }

double rotationalEnergy(const dem::World& w, const Vec3& inertia) {
  const Vec3 wb = bodyOmega(w);
  return 0.5 * inertia.dot(wb.cwiseProduct(wb));
}

struct TopRun {
  int flips = 0;
  std::vector<double> flip_times;
  double max_energy_error = 0.0;
  double max_omega_error = 0.0;  ///< relative to |w0|
  double max_l_error = 0.0;
};

TopRun runTop(const Vec3& inertia, const Vec3& w0, double dt, double t_end, int watch_axis) {
  dem::World world = freeBody(inertia, w0, dt);
  const FreeTop top(inertia, w0);
  const double e0 = 0.5 * inertia.dot(w0.cwiseProduct(w0));
  const double l0 = world.angularMomentum(0).norm();
  TopRun run;
  double prev = bodyOmega(world)(watch_axis);
  const long n = std::lround(t_end / dt);
  for (long s = 0; s < n; ++s) {
    world.step();
    const Vec3 wb = bodyOmega(world);
    if ((wb(watch_axis) > 0) != (prev > 0)) {
      ++run.flips;
      const double t1 = world.time();
      run.flip_times.push_back(t1 - dt * wb(watch_axis) / (wb(watch_axis) - prev));
    }
    prev = wb(watch_axis);
    run.max_energy_error =
        std::max(run.max_energy_error, std::abs(rotationalEnergy(world, inertia) - e0) / e0);
    run.max_omega_error = std::max(run.max_omega_error, (wb - top.omega(world.time())).norm() / w0.norm());
    run.max_l_error = std::max(run.max_l_error, std::abs(world.angularMomentum(0).norm() - l0) / l0);
  }
  return run;
}

}  // namespace

TEST(JacobiReference, SatisfiesEulerEquations) {
  // The reference itself: conserved energy and momentum, and w' from finite differences matches Euler.
  const Vec3 inertia(1, 2, 3), w0(0.02, 2, 0.02);
  const FreeTop top(inertia, w0);
  EXPECT_LT((top.omega(0.0) - w0).norm(), 1e-10);
  for (double t : {0.7, 13.1, 41.9}) {
    const Vec3 w = top.omega(t);
    const Vec3 rate = (top.omega(t + 1e-5) - top.omega(t - 1e-5)) / 2e-5;
    EXPECT_LT((rate - top.eulerRate(w)).norm(), 1e-6 * (1.0 + rate.norm()));
    EXPECT_NEAR(inertia.dot(w.cwiseProduct(w)), inertia.dot(w0.cwiseProduct(w0)), 1e-10);
  }
}

TEST(RotationalLeapfrog, IntermediateAxisFlipsMatchJacobiSolution) {
  const Vec3 inertia(1, 2, 3), w0(0.02, 2, 0.02);
  const TopRun run = runTop(inertia, w0, 0.005, 60.0, 1);
  const auto exact = FreeTop(inertia, w0).flipTimes(60.0);
  ASSERT_EQ(exact.size(), 6u);
  ASSERT_EQ(run.flips, 6);
  for (size_t k = 0; k < exact.size(); ++k) EXPECT_NEAR(run.flip_times[k], exact[k], 0.02) << "flip " << k;
  EXPECT_LT(run.max_energy_error, 3e-5);
  EXPECT_LT(run.max_l_error, 1e-12);
  EXPECT_LT(run.max_omega_error, 0.02);
}

TEST(RotationalLeapfrog, RodLikeBodyFollowsJacobiSolution) {
  // I1 / I3 = 0.02: explicit angular-velocity updates are unstable here at this step.
  const Vec3 inertia(0.02, 1.0, 1.1), w0(1.0, 0.6, 0.3);
  const TopRun run = runTop(inertia, w0, 0.005, 60.0, 1);
  EXPECT_LT(run.max_energy_error, 1e-4);
  EXPECT_LT(run.max_l_error, 1e-12);
  EXPECT_LT(run.max_omega_error, 0.02);
}

TEST(RotationalLeapfrog, FlatBodyFollowsJacobiSolution) {
  const Vec3 inertia(1.0, 1.2, 2.15), w0(0.3, 1.5, 0.8);
  const TopRun run = runTop(inertia, w0, 0.005, 60.0, 1);
  EXPECT_LT(run.max_energy_error, 1e-4);
  EXPECT_LT(run.max_l_error, 1e-12);
  EXPECT_LT(run.max_omega_error, 0.01);
}

TEST(RotationalLeapfrog, NearMajorAxisSpinStaysNearAxis) {
  const Vec3 inertia(1, 2, 3), w0(0.01, 0.01, 2.0);
  const TopRun run = runTop(inertia, w0, 0.005, 30.0, 2);
  EXPECT_EQ(run.flips, 0);
  EXPECT_LT(run.max_omega_error, 1e-3);
}

TEST(RotationalLeapfrog, OrientationConvergesAtSecondOrder) {
  const Vec3 inertia(1, 2, 3), w0(0.4, 1.0, 0.6);
  const Quat q0 = Quat(Eigen::AngleAxisd(0.3, Vec3(1, 2, 3).normalized()));
  const double t_end = 5.0;
  const Quat ref = clumpkit::test::rk4Orientation(inertia, q0, w0, t_end, 1e-4);
  std::vector<double> err;
  for (double dt : {0.02, 0.01, 0.005}) {
    dem::World world = freeBody(inertia, w0, dt, q0);
    const long n = std::lround(t_end / dt);
    for (long s = 0; s < n; ++s) world.step();
    err.push_back(angleBetween(world.orientation(0), ref));
  }
  EXPECT_NEAR(err[0] / err[1], 4.0, 0.6);
  EXPECT_NEAR(err[1] / err[2], 4.0, 0.6);
  EXPECT_LT(err[2], 1e-3);
}

TEST(RotationalLeapfrog, EnergyDriftBoundedOverLongRun) {
  // 1e5 steps of a generic tumbling body: the energy error oscillates and does not grow.
  const Vec3 inertia(1, 2, 3), w0(0.5, 1.2, -0.7);
  dem::World world = freeBody(inertia, w0, 0.01);
  const double e0 = rotationalEnergy(world, inertia);
  const double l0 = world.angularMomentum(0).norm();
  double first = 0.0, second = 0.0;
  const int n = 100000;
  for (int s = 0; s < n; ++s) {
    world.step();
    if (s % 10 != 0) continue;
    const double e = std::abs(rotationalEnergy(world, inertia) - e0) / e0;
    (s < n / 2 ? first : second) = std::max(s < n / 2 ? first : second, e);
  }
  EXPECT_LT(first, 1e-3);
  EXPECT_LT(second, 1.5 * first + 1e-12);
  EXPECT_NEAR(world.angularMomentum(0).norm(), l0, 1e-12 * l0);
}

TEST(RotationalLeapfrog, NeedleSpinningFastAboutItsAxisIsStable) {
  // I_min / (|I_j - I_k| |w|) = 1e-4 / 50 = 2e-6, far below dt: explicit updates diverge, exact
  // sub-rotations do not.
  const Vec3 inertia(1e-4, 1.0, 1.0), w0(50.0, 0.7, 0.2);
  dem::World world = freeBody(inertia, w0, 0.01);
  const double e0 = rotationalEnergy(world, inertia);
  const Vec3 l0 = world.angularMomentum(0);
  double first = 0.0, second = 0.0, spin = 0.0;
  for (int s = 0; s < 20000; ++s) {
    world.step();
    const double e = std::abs(rotationalEnergy(world, inertia) - e0) / e0;
    (s < 10000 ? first : second) = std::max(s < 10000 ? first : second, e);
    spin = std::max(spin, std::abs(bodyOmega(world)(0) - 50.0));
  }
  // At 0.5 rad per step about the needle axis the splitting error is visible but bounded, not growing.
  EXPECT_TRUE(std::isfinite(world.orientation(0).norm()));
  EXPECT_LT(first, 2e-5);
  EXPECT_LT(second, 1.5 * first);
  EXPECT_LT((world.angularMomentum(0) - l0).norm(), 1e-12 * l0.norm());
  EXPECT_LT(spin, 50.0 * 2e-5);
}

TEST(RotationalLeapfrog, DegenerateChainDropsAxialSpinAndTumblesExactly) {
  // Moments (0, 1, 1): the axial component has no inertia and is dropped (as LAMMPS does); the tumble
  // about L is an exact rotation at |L| / I.
  const Vec3 inertia(0.0, 1.0, 1.0), w0(3.0, 0.0, 0.8);
  dem::World world = freeBody(inertia, w0, 0.01);
  EXPECT_NEAR(world.angularVelocity(0).x(), 0.0, 1e-15);
  EXPECT_NEAR(world.angularVelocity(0).z(), 0.8, 1e-15);
  for (int s = 0; s < 1000; ++s) world.step();
  const double t = world.time();
  const Quat exact(Eigen::AngleAxisd(0.8 * t, Vec3::UnitZ()));
  const Vec3 axis = world.orientation(0) * Vec3::UnitX();
  EXPECT_LT((axis - exact * Vec3::UnitX()).norm(), 1e-10);
  EXPECT_NEAR(world.angularVelocity(0).norm(), 0.8, 1e-12);
}

TEST(RotationalLeapfrog, SingleSphereRotatesAboutFixedAxis) {
  dem::WorldDef def;
  def.gravity = Vec3::Zero();
  def.time_step = 1e-3;
  dem::World world(def);
  const auto mat = world.addMaterial({});
  dem::ClumpShapeDef shape;
  shape.spheres.push_back({Vec3::Zero(), 0.01});
  const auto sid = world.addShape(shape);
  dem::ClumpDef c;
  c.shape = sid;
  c.material = mat;
  c.angular_velocity = Vec3(1.0, -2.0, 0.5);
  world.addClump(c);
  for (int s = 0; s < 2000; ++s) world.step();
  const Quat exact(
      Eigen::AngleAxisd(c.angular_velocity.norm() * world.time(), c.angular_velocity.normalized()));
  EXPECT_LT(angleBetween(world.orientation(0), exact), 1e-12);
  EXPECT_LT((world.angularVelocity(0) - c.angular_velocity).norm(), 1e-14);
}

TEST(RotationalLeapfrog, ConstantTorqueSpinUpIsExact) {
  // About a principal axis, w = T t / I and the angle T t^2 / (2 I) are reproduced exactly by the
  // kick-drift-kick scheme.
  const Vec3 inertia(0.5, 2.0, 3.0);
  dem::World world = freeBody(inertia, Vec3::Zero(), 1e-3);
  const double torque = 0.7;
  world.setExternalLoad(0, Vec3::Zero(), Vec3(0.0, torque, 0.0));
  for (int s = 0; s < 1500; ++s) world.step();
  const double t = world.time();
  EXPECT_NEAR(world.angularVelocity(0).y(), torque * t / 2.0, 1e-12);
  const Quat exact(Eigen::AngleAxisd(0.5 * torque * t * t / 2.0, Vec3::UnitY()));
  EXPECT_LT(angleBetween(world.orientation(0), exact), 1e-11);
}

TEST(TranslationalLeapfrog, ProjectileIsExact) {
  dem::WorldDef def;
  def.time_step = 1e-3;
  dem::World world(def);
  const auto mat = world.addMaterial({});
  dem::ClumpShapeDef shape;
  shape.spheres.push_back({Vec3::Zero(), 0.01});
  const auto sid = world.addShape(shape);
  dem::ClumpDef c;
  c.shape = sid;
  c.material = mat;
  c.position = Vec3(1.0, -2.0, 3.0);
  c.velocity = Vec3(2.0, 1.0, 5.0);
  world.addClump(c);
  for (int s = 0; s < 700; ++s) world.step();
  const double t = world.time();
  const Vec3 exact = c.position + c.velocity * t + 0.5 * def.gravity * t * t;
  EXPECT_LT((world.position(0) - exact).norm(), 1e-12);
  EXPECT_LT((world.velocity(0) - (c.velocity + def.gravity * t)).norm(), 1e-12);
  EXPECT_NEAR(world.energy().total(),
              0.5 * world.mass(0) * c.velocity.squaredNorm() - world.mass(0) * def.gravity.dot(c.position),
              1e-9 * world.energy().total());
}

// PFC local damping takes alpha |F| from each force and torque component against the velocity, so a clump
// falling under gravity accelerates at (1 - alpha) g and one spun up by a constant torque at
// (1 - alpha) T / I, exactly under leapfrog; the work taken, alpha m g per metre fallen, is
// dissipated_damping.
TEST(LocalDamping, ReducesConstantLoadsByAlphaAndBooksTheLoss) {
  const double alpha = 0.3, dt = 1e-3, g = 9.81, torque = 0.7;
  const Vec3 inertia(0.5, 2.0, 3.0);
  dem::WorldDef def;
  def.gravity = Vec3(0, 0, -g);
  def.time_step = dt;
  dem::World world(def);
  dem::MaterialDef damped;
  damped.local_damping = alpha;
  const auto mat = world.addMaterial(damped);
  dem::ClumpShapeDef shape;
  shape.spheres.push_back({Vec3::Zero(), 0.1});
  shape.mass = 2.0;
  shape.inertia = inertia.asDiagonal();
  dem::ClumpDef c;
  c.shape = world.addShape(shape);
  c.material = mat;
  c.position = Vec3(0, 0, 10);
  c.velocity = Vec3(0.5, 0, -1.0);  // moving down from the start, so the damping's sign is set at t = 0
  c.angular_velocity = Vec3(0, 1.0, 0);
  world.addClump(c);
  world.setExternalLoad(0, Vec3::Zero(), Vec3(0, torque, 0));
  for (int s = 0; s < 800; ++s) world.step();
  const double t = world.time();
  const double a = (1.0 - alpha) * g;
  EXPECT_NEAR(world.velocity(0).z(), -1.0 - a * t, 1e-12);
  EXPECT_NEAR(world.position(0).z(), 10.0 - 1.0 * t - 0.5 * a * t * t, 1e-12);
  EXPECT_NEAR(world.velocity(0).x(), 0.5, 1e-15);  // no force along x, nothing to damp
  EXPECT_NEAR(world.position(0).x(), 0.5 * t, 1e-12);
  EXPECT_NEAR(world.angularVelocity(0).y(), 1.0 + (1.0 - alpha) * torque * t / inertia.y(), 1e-12);
  // Work taken by the translational damping: alpha m g over the height fallen; by the rotational: alpha T
  // over the angle turned (1 t + (1 - alpha) T t^2 / (2 I)).
  const double fallen = 10.0 - world.position(0).z();
  const double turned = 1.0 * t + 0.5 * (1.0 - alpha) * torque * t * t / inertia.y();
  EXPECT_NEAR(world.energy().dissipated_damping, alpha * (2.0 * g * fallen + torque * turned), 1e-10);
}

namespace {

struct FreeBodyDef {
  Vec3 inertia, w0;
};

/// The bodies side by side in one world, 100 m apart (no contacts, no gravity), each of two off-centre
/// spheres and moving, so that the drift's translation and the member placement are compared too. Body k
/// starts as the (first + k)-th of the row.
dem::World freeBodies(const std::vector<FreeBodyDef>& bodies, double dt, int first = 0) {
  dem::WorldDef def;
  def.gravity = Vec3::Zero();
  def.time_step = dt;
  dem::World world(def);
  const auto mat = world.addMaterial({});
  for (size_t b = 0; b < bodies.size(); ++b) {
    dem::ClumpShapeDef shape;
    shape.spheres.push_back({Vec3(0.05, 0.02, -0.01), 0.1});
    shape.spheres.push_back({Vec3(-0.03, 0.04, 0.02), 0.08});
    shape.mass = 1.0;
    shape.centroid = Vec3::Zero();
    shape.inertia = bodies[b].inertia.asDiagonal();
    dem::ClumpDef c;
    c.shape = world.addShape(shape);
    c.material = mat;
    const double slot = static_cast<double>(first) + static_cast<double>(b);
    c.position = Vec3(100.0 * slot, 0.0, 0.0);
    c.velocity = Vec3(0.3, -0.1 * slot, 0.7);
    c.angular_velocity = bodies[b].w0;
    world.addClump(c);
  }
  return world;
}

}  // namespace

TEST(RotationalLeapfrog, ClumpsDriftedSideBySideMatchOneAtATime) {
  // The drift runs four aspherical clumps side by side. Each must get the bits it gets alone: groups with
  // a sphere or a linear rotor (one at a time), slow and fast spins mixed in one group (both half-angle
  // series, picked per clump), an angle beyond the series (sine and cosine), and a last partial group.
  const Vec3 top(1, 2, 3);
  const std::vector<FreeBodyDef> bodies = {
      // Group 0, one at a time: a sphere (1) and a linear rotor (2).
      {top, Vec3(0.5, 1.2, -0.7)},
      {Vec3(1, 1, 1), Vec3(0.3, 0, 1)},
      {Vec3(0, 1, 1), Vec3(3, 0, 0.8)},
      {top, Vec3(-0.2, 0.1, 0.4)},
      // Group 1, side by side: half angles below 1e-4 (4, 6) next to larger ones.
      {top, Vec3(0.01, 0.02, -0.01)},
      {Vec3(0.5, 2, 3), Vec3(1, -2, 0.5)},
      {Vec3(2, 3, 5), Vec3(0.004, 0.0, 0.01)},
      {Vec3(0.1, 1, 1.05), Vec3(0.7, 0.7, 0.1)},
      // Group 2: a needle (8) turning more than 0.06 rad per sub-step about its axis (sine and cosine).
      {Vec3(1e-4, 1, 1), Vec3(50, 0.7, 0.2)},
      {top, Vec3(0.5, 1.2, -0.7)},
      {top, Vec3(0.03, -0.01, 0.02)},
      {Vec3(1, 3, 3.5), Vec3(2, 1, -1)},
      // Group 3: one clump.
      {Vec3(1, 2, 2.5), Vec3(-1, 0.5, 2)}};
  const double dt = 0.01;
  dem::World together = freeBodies(bodies, dt);
  for (int s = 0; s < 500; ++s) together.step();
  for (size_t b = 0; b < bodies.size(); ++b) {
    SCOPED_TRACE("body " + std::to_string(b));
    dem::World alone = freeBodies({bodies[b]}, dt, static_cast<int>(b));
    for (int s = 0; s < 500; ++s) alone.step();
    const auto id = static_cast<dem::ClumpId>(b);
    EXPECT_EQ(together.position(id), alone.position(0));
    for (int k = 0; k < 2; ++k)
      EXPECT_EQ(together.spherePosition(2 * static_cast<int>(b) + k), alone.spherePosition(k));
    EXPECT_EQ(together.velocity(id), alone.velocity(0));
    EXPECT_EQ(together.orientation(id).coeffs(), alone.orientation(0).coeffs());
    EXPECT_EQ(together.angularVelocity(id), alone.angularVelocity(0));
    EXPECT_EQ(together.angularMomentum(id), alone.angularMomentum(0));
  }
}
