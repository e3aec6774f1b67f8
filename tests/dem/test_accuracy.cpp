// SPDX-License-Identifier: GPL-3.0-or-later
// The accuracy module: the Jacobi-elliptic reference solves Euler's equations and conserves what it must;
// the World's integrator converges to it at second order.
#include "clumpkit/dem/accuracy.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace {

namespace acc = clumpkit::dem::accuracy;
using clumpkit::dem::Quat;
using clumpkit::dem::Vec3;

constexpr double kPi = 3.14159265358979323846;

double angleBetween(const Quat& a, const Quat& b) {
  const Quat d = a.conjugate() * b;
  return 2.0 * std::atan2(d.vec().norm(), std::abs(d.w()));
}

TEST(Jacobi, CompleteIntegralMatchesKnownValues) {
  EXPECT_NEAR(acc::ellipticK(0.0), kPi / 2, 1e-15);
  EXPECT_NEAR(acc::ellipticK(0.5), 1.8540746773013719, 1e-15);
  EXPECT_NEAR(acc::ellipticK(0.9), 2.5780921133481733, 1e-14);
  EXPECT_NEAR(acc::ellipticK(0.99), 3.6956373629898747, 1e-14);
  EXPECT_THROW(acc::ellipticK(1.0), clumpkit::dem::Error);
}

TEST(Jacobi, IdentitiesInverseAndDerivatives) {
  for (double m : {0.0, 1e-6, 0.3, 0.8, 0.999, 0.999999}) {
    const double K = acc::ellipticK(m);
    for (double u = -7.3; u < 7.3; u += 0.37) {
      const acc::JacobiElliptic j = acc::jacobi(u, m);
      EXPECT_NEAR(j.sn * j.sn + j.cn * j.cn, 1.0, 4e-15) << "m=" << m << " u=" << u;
      EXPECT_NEAR(j.dn * j.dn + m * j.sn * j.sn, 1.0, 1e-14) << "m=" << m << " u=" << u;
      // Periods: sn and cn 4K, dn 2K; sn(u + 2K) = -sn(u).
      EXPECT_NEAR(acc::jacobi(u + 4 * K, m).sn, j.sn, 1e-13);
      EXPECT_NEAR(acc::jacobi(u + 2 * K, m).sn, -j.sn, 1e-13);
      EXPECT_NEAR(acc::jacobi(u + 2 * K, m).dn, j.dn, 1e-13);
      // d sn/du = cn dn, d cn/du = -sn dn, d dn/du = -m sn cn (central differences, h^2 ~ 1e-10).
      const double h = 1e-5;
      const acc::JacobiElliptic p = acc::jacobi(u + h, m), q = acc::jacobi(u - h, m);
      EXPECT_NEAR((p.sn - q.sn) / (2 * h), j.cn * j.dn, 1e-8);
      EXPECT_NEAR((p.cn - q.cn) / (2 * h), -j.sn * j.dn, 1e-8);
      EXPECT_NEAR((p.dn - q.dn) / (2 * h), -m * j.sn * j.cn, 1e-8);
    }
    for (double phi : {0.1, 1.0, 1.5, 2.9, -4.2, 10.0}) {
      const acc::JacobiElliptic j = acc::jacobi(acc::ellipticF(phi, m), m);
      EXPECT_NEAR(j.sn, std::sin(phi), 4e-15) << "m=" << m << " phi=" << phi;
      EXPECT_NEAR(j.cn, std::cos(phi), 4e-15) << "m=" << m << " phi=" << phi;
    }
  }
  // m = 0: the circular functions.
  EXPECT_NEAR(acc::jacobi(1.234, 0.0).sn, std::sin(1.234), 1e-16);
}

struct Body {
  const char* name;
  Vec3 moments, omega0;
};

const Body kBodies[] = {
    {"intermediate axis", Vec3(1, 2, 3), Vec3(0.02, 2, 0.02)},
    {"near major axis", Vec3(1, 2, 3), Vec3(0.05, 0.1, 2)},
    {"near minor axis", Vec3(1, 2, 3), Vec3(2, 0.1, -0.05)},
    {"rod", Vec3(0.02, 1, 1.1), Vec3(2, 0.3, 0.2)},
    {"flat", Vec3(0.5, 0.55, 1), Vec3(0.3, 1, 0.5)},
    {"unsorted moments", Vec3(3, 1, 2), Vec3(0.3, -1, 0.5)},
    {"symmetric", Vec3(2, 2, 1), Vec3(0.3, -1, 0.5)},
};

TEST(FreeRigidBody, SatisfiesEulersEquationsAndConservesEnergyAndL) {
  const Quat q0 = Quat(Eigen::AngleAxisd(0.7, Vec3(1, -2, 0.5).normalized())).normalized();
  for (const Body& body : kBodies) {
    const acc::FreeRigidBody exact(body.moments, body.omega0, q0);
    const Vec3& I = body.moments;
    const double e0 = exact.energy(), l0 = exact.angularMomentumWorld().norm();
    const double scale = I.maxCoeff() * body.omega0.squaredNorm();
    EXPECT_LT(angleBetween(exact.orientation(0.0), q0), 1e-13) << body.name;
    EXPECT_LT((exact.omegaBody(0.0) - body.omega0).norm(), 1e-13 * body.omega0.norm()) << body.name;
    for (double t = 0.0; t < 80.0; t += 0.61) {
      const Vec3 w = exact.omegaBody(t);
      const Vec3 Iw = I.cwiseProduct(w);
      // Euler's equations I w' + w x I w = 0, with a fourth-order central difference for w'.
      const double h = 1e-3;
      const Vec3 dw = (8 * (exact.omegaBody(t + h) - exact.omegaBody(t - h)) -
                       (exact.omegaBody(t + 2 * h) - exact.omegaBody(t - 2 * h))) /
                      (12 * h);
      EXPECT_LT((I.cwiseProduct(dw) + w.cross(Iw)).norm(), 1e-9 * scale) << body.name << " t=" << t;
      EXPECT_NEAR(0.5 * w.dot(Iw), e0, 1e-12 * e0) << body.name << " t=" << t;
      EXPECT_NEAR(Iw.norm(), l0, 1e-12 * l0) << body.name << " t=" << t;
      // The orientation carries the body's angular momentum onto the fixed world vector...
      const Quat q = exact.orientation(t);
      EXPECT_LT((q * Iw - exact.angularMomentumWorld()).norm(), 1e-12 * l0) << body.name << " t=" << t;
      // ... and moves with the body rate: dq/dt = 1/2 (0, w_world) q.
      const Quat qp = exact.orientation(t + h), qm = exact.orientation(t - h);
      const double sign = qp.coeffs().dot(qm.coeffs()) < 0 ? -1.0 : 1.0;
      const Eigen::Vector4d dq = (qp.coeffs() - sign * qm.coeffs()) / (2 * h);
      Quat w_world(0, 0, 0, 0);
      w_world.vec() = q * w;
      Eigen::Vector4d expected = 0.5 * (w_world * q).coeffs();
      if (dq.dot(expected) < 0 && expected.norm() > 1e-6) expected = -expected;  // q and -q are one rotation
      EXPECT_LT((dq - expected).norm(), 1e-6 * body.omega0.norm()) << body.name << " t=" << t;
    }
  }
}

TEST(FreeRigidBody, IntermediateAxisFlipsSixTimesInSixtySeconds) {
  const acc::FreeRigidBody exact(Vec3(1, 2, 3), Vec3(0.02, 2, 0.02));
  EXPECT_GT(exact.parameter(), 0.99);  // close to the separatrix
  int flips = 0;
  double last = exact.omegaBody(0)[1];
  for (double t = 0.01; t <= 60.0; t += 0.01) {
    const double w = exact.omegaBody(t)[1];
    if (w * last < 0) ++flips;
    last = w;
  }
  EXPECT_EQ(flips, 6);  // ../shared/REFERENCE.md section 1
  EXPECT_NEAR(60.0 / exact.halfPeriod(), 6.14, 0.05);
}

TEST(AccuracySuite, ConvergenceOrderOfASyntheticSweep) {
  EXPECT_NEAR(acc::convergenceOrder({0.1, 0.05, 0.025}, {3e-2, 7.5e-3, 1.875e-3}), 2.0, 1e-12);
}

// The integrator against the exact top: second order in the orientation, |L| kept, energy bounded.
TEST(AccuracySuite, TopsConvergeAtSecondOrder) {
  for (const char* name : {"top_intermediate", "top_rod", "top_flat", "top_near_major"}) {
    std::vector<double> dts = {0.01, 0.005, 0.0025}, errors, energy;
    for (double dt : dts) {
      const acc::AccuracyRow row = acc::runScenario(name, dt, 20.0);
      EXPECT_EQ(row.steps, std::llround(20.0 / dt));
      EXPECT_LT(row.angular_momentum_error, 1e-10) << name << " dt=" << dt;
      errors.push_back(row.orientation_error);
      energy.push_back(row.energy_error);
    }
    const double order = acc::convergenceOrder(dts, errors);
    EXPECT_GT(order, 1.8) << name;
    EXPECT_LT(order, 2.3) << name;
    EXPECT_LT(errors.back(), 1e-2) << name;
    EXPECT_LT(energy.back(), 1e-4) << name;
    EXPECT_LT(energy.back(), energy.front()) << name;
  }
}

TEST(AccuracySuite, IntermediateAxisFlipsMatchTheExactCount) {
  const acc::AccuracyRow row = acc::runScenario("top_intermediate", 0.005);
  EXPECT_EQ(row.flips_exact, 6);
  EXPECT_EQ(row.flips, row.flips_exact);
  EXPECT_LT(row.orientation_error, 0.05);
}

TEST(AccuracySuite, BallisticFlightIsExactToRoundOff) {
  for (const char* name : {"free_fall", "projectile", "projectile_far"}) {
    const acc::AccuracyRow row = acc::runScenario(name, 1e-3);
    // Leapfrog is exact for a constant force; what is left is round-off (larger 1 km from the origin).
    EXPECT_LT(row.position_error, std::string(name) == "projectile_far" ? 1e-9 : 1e-12) << name;
    EXPECT_LT(row.omega_error, 1e-12) << name;
    EXPECT_LT(row.orientation_error, 1e-12) << name;
  }
}

TEST(AccuracySuite, ConstantTorqueSpinUpFollowsTheExactRate) {
  double previous = 0.0;
  for (double dt : {0.02, 0.01}) {
    const acc::AccuracyRow row = acc::runScenario("spin_up", dt);
    // Angular momentum grows by exactly torque x dt per kick; the angle is second order at worst.
    EXPECT_LT(row.angular_momentum_error, 1e-12) << dt;
    EXPECT_LT(row.omega_error, 1e-12) << dt;
    EXPECT_LT(row.orientation_error, 10.0 * dt * dt) << dt;
    if (previous > 1e-12) {
      EXPECT_LT(row.orientation_error, 0.3 * previous) << dt;
    }
    previous = row.orientation_error;
  }
  EXPECT_NEAR(acc::spinUpAngle(0.5, 0.3, 3.0, 2.0), 1.2, 1e-15);
  EXPECT_NEAR(acc::spinUpRate(0.5, 0.3, 3.0, 2.0), 0.7, 1e-15);
}

// The 1e6-step intermediate-axis top (5,000 s at 0.005 s): |L| is kept to round-off, and the energy error
// stays bounded, no larger over the whole run than over its first tenth (a drift would grow tenfold).
TEST(AccuracySuite, MillionStepTopKeepsEnergyAndAngularMomentum) {
  const acc::AccuracyRow whole = acc::runScenario("top_long", 0.005);
  EXPECT_EQ(whole.steps, 1000000);
  const acc::AccuracyRow tenth = acc::runScenario("top_long", 0.005, 500.0);
  EXPECT_LT(whole.angular_momentum_error, 1e-9);
  EXPECT_LT(whole.energy_error, 1e-4);
  EXPECT_LT(whole.energy_error, 1.5 * tenth.energy_error);
}

TEST(AccuracySuite, UnknownScenarioIsAnError) {
  EXPECT_THROW(acc::runScenario("top_banana", 0.01), clumpkit::dem::Error);
}

}  // namespace
