// SPDX-License-Identifier: BSD-3-Clause
// The integrator accuracy suite: exact references (torque-free asymmetric top through Jacobi elliptic
// functions, free fall, projectile, constant-torque spin-up) and scenario runners that report the error of
// the World's integrator against the time step and its cost (`clumpkit accuracy`). Units: SI.
#pragma once

#include "clumpkit/dem/world.hpp"

#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace clumpkit::dem::accuracy {

struct JacobiElliptic {
  double sn = 0.0, cn = 1.0, dn = 1.0;
};

/// sn, cn, dn of argument u and parameter m = k^2 (0 <= m <= 1) by the descending Landen (AGM) method.
JacobiElliptic jacobi(double u, double m);
/// Complete elliptic integral of the first kind K(m), m = k^2 in [0, 1), by the arithmetic-geometric mean.
double ellipticK(double m);
/// Incomplete elliptic integral of the first kind F(phi | m), any real phi (Carlson's R_F).
double ellipticF(double phi, double m);

/// The exact motion of a torque-free rigid body. `moments` are the principal moments along the template
/// axes (any order, all > 0); `omega0` is the initial angular velocity in the template (body) frame and
/// `q0` the initial orientation (template to world). Body rates come from Jacobi's functions; the rotation
/// about the fixed angular momentum is the integral of a periodic rate, done once per period by 8-point
/// Gauss-Legendre on 1024 panels (accurate to round-off).
class FreeRigidBody {
 public:
  FreeRigidBody(const Vec3& moments, const Vec3& omega0, const Quat& q0 = Quat::Identity());
  Vec3 omegaBody(double t) const;
  Vec3 omegaWorld(double t) const;
  Quat orientation(double t) const;
  Vec3 angularMomentumWorld() const { return angular_momentum_; }  ///< constant
  double energy() const { return energy_; }                        ///< constant, J
  double parameter() const { return m_; }                          ///< k^2 of the solution
  /// Time between successive sign changes of the two non-circulating body rates (2K / lambda); the
  /// intermediate-axis flip time. Infinite for a pure spin.
  double halfPeriod() const;
  /// Body axis (0, 1, 2) the angular momentum circulates about (the largest or smallest moment).
  int circulationAxis() const { return axes_[2]; }

 private:
  double rateIntegral(
      double u) const;  ///< integral of the precession rate over [0, u] of the elliptic argument
  Vec3 moments_, omega0_;
  Quat q0_;
  std::array<int, 3> axes_{0, 1, 2};  ///< template axes playing (cn, sn, dn)
  double handed_ = 1.0;               ///< sign applied to the sn axis to keep the primed frame right-handed
  double energy_ = 0.0, l_ = 0.0;
  Vec3 angular_momentum_ = Vec3::Zero();
  double a_ = 0.0, b_ = 0.0, c_ = 0.0, lambda_ = 0.0, m_ = 0.0, u0_ = 0.0, k_ = 0.0;
  bool pure_spin_ = false;
  Mat3 frame_ = Mat3::Identity();   ///< primed frame from template coordinates (rows)
  Quat align_ = Quat::Identity();   ///< fixed rotation from the precession frame to the world
  std::vector<double> cumulative_;  ///< rate integral at panel ends over one period [0, 2K]
  double period_integral_ = 0.0;
};

/// Constant torque `torque` about a principal axis (moment `moment`) with the spin along that axis:
/// rotation angle and rate at time t.
inline double spinUpAngle(double omega0, double torque, double moment, double t) {
  return omega0 * t + 0.5 * torque / moment * t * t;
}
inline double spinUpRate(double omega0, double torque, double moment, double t) {
  return omega0 + torque / moment * t;
}

/// Ballistic flight under constant gravity.
inline Vec3 ballisticPosition(const Vec3& x0, const Vec3& v0, const Vec3& g, double t) {
  return x0 + v0 * t + 0.5 * g * t * t;
}
inline Vec3 ballisticVelocity(const Vec3& v0, const Vec3& g, double t) { return v0 + g * t; }

/// One run of one scenario at one time step.
struct AccuracyRow {
  std::string scenario;
  double dt = 0.0;
  std::int64_t steps = 0;
  double seconds = 0.0;            ///< wall time of the World's steps (the cost)
  double orientation_error = 0.0;  ///< max angle between simulated and exact orientation, rad
  double omega_error = 0.0;   ///< max |w - w_exact| / |w0| (tops), |v - v_exact| / speed scale (ballistic)
  double energy_error = 0.0;  ///< max |E - E0| / E0 (kinetic, or total for ballistic cases)
  double angular_momentum_error = 0.0;  ///< max |L - L0| / |L0|
  double position_error = 0.0;          ///< max |x - x_exact|, m
  int flips = -1, flips_exact = -1;     ///< sign changes of the intermediate-axis rate (tops), sampled
};

struct ScenarioInfo {
  std::string name, description;
  double duration = 0.0;           ///< simulated seconds
  std::vector<double> time_steps;  ///< the sweep (quick mode uses the first three)
};

/// The scenarios: top_intermediate, top_near_major, top_rod, top_flat, top_long (1e6 steps),
/// spin_up (constant torque), free_fall, projectile, projectile_far (1 km from the origin).
std::vector<ScenarioInfo> scenarios();

/// Runs one scenario at time step `dt` (duration from scenarios() unless `duration` > 0), comparing with
/// the exact answer at `samples` evenly spaced times. Throws Error for an unknown name.
AccuracyRow runScenario(const std::string& name, double dt, double duration = 0.0, int samples = 200);

/// The whole suite; quick mode: three time steps per scenario and no long run. `progress` gets each row.
std::vector<AccuracyRow> runSuite(bool quick, const std::function<void(const AccuracyRow&)>& progress = {});

/// Least-squares slope of log(error) against log(dt): the observed convergence order.
double convergenceOrder(const std::vector<double>& dt, const std::vector<double>& error);

}  // namespace clumpkit::dem::accuracy
