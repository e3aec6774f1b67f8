// SPDX-License-Identifier: GPL-3.0-or-later
// Independent references for rigid-body rotation tests: the torque-free asymmetric top in Jacobi
// elliptic functions (body angular velocity, flip times) and an RK4 integrator of Euler's equations with
// the quaternion, for orientation errors.
#pragma once

#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <vector>

namespace clumpkit::test {

/// Jacobi amplitude am(u | m), m = k^2 < 1, by the arithmetic-geometric mean (Abramowitz & Stegun 16.4).
inline double jacobiAmplitude(double u, double m) {
  std::array<double, 40> a{}, c{};
  a[0] = 1.0;
  double b = std::sqrt(1.0 - m);
  c[0] = std::sqrt(m);
  int n = 0;
  while (std::abs(c[n]) > 1e-16 && n < 38) {
    a[n + 1] = 0.5 * (a[n] + b);
    c[n + 1] = 0.5 * (a[n] - b);
    b = std::sqrt(a[n] * b);
    ++n;
  }
  double phi = std::ldexp(a[n] * u, n);
  for (int j = n; j >= 1; --j) phi = 0.5 * (phi + std::asin(c[j] / a[j] * std::sin(phi)));
  return phi;
}

/// Complete elliptic integral of the first kind K(m) = pi / (2 AGM(1, sqrt(1 - m))).
inline double ellipticK(double m) {
  double a = 1.0, b = std::sqrt(1.0 - m);
  for (int i = 0; i < 60 && std::abs(a - b) > 1e-16 * a; ++i) {
    const double an = 0.5 * (a + b);
    b = std::sqrt(a * b);
    a = an;
  }
  return 3.14159265358979323846 / (2.0 * a);
}

/// Torque-free rigid body with principal moments I (any order) and body angular velocity w0 at t = 0:
/// w_A = a cn(u), w_B = b sn(u), w_C = c dn(u), u = lambda t + u0, with (A, B, C) = (min, mid, max) axes
/// when L^2 > 2 E I_mid (rotation about the major axis) and (max, mid, min) otherwise (Landau & Lifshitz 37).
class FreeTop {
 public:
  FreeTop(const Eigen::Vector3d& inertia, const Eigen::Vector3d& w0) : inertia_(inertia) {
    std::array<int, 3> order = {0, 1, 2};
    std::sort(order.begin(), order.end(), [&](int x, int y) { return inertia(x) < inertia(y); });
    const double e2 = inertia.dot(w0.cwiseProduct(w0));  // 2E
    const double l2 = inertia.cwiseProduct(w0).squaredNorm();
    const int mid = order[1];
    if (l2 > e2 * inertia(mid)) {
      axis_ = {order[0], order[1], order[2]};
    } else {
      axis_ = {order[2], order[1], order[0]};
    }
    const double ia = inertia(axis_[0]), ib = inertia(axis_[1]), ic = inertia(axis_[2]);
    amp_a_ = std::sqrt((l2 - e2 * ic) / (ia * (ia - ic)));
    amp_b_ = std::sqrt((l2 - e2 * ic) / (ib * (ib - ic)));
    amp_c_ = std::sqrt((l2 - e2 * ia) / (ic * (ic - ia)));
    lambda_ = std::sqrt((ic - ib) * (l2 - e2 * ia) / (ia * ib * ic));
    m_ = (ib - ia) * (e2 * ic - l2) / ((ic - ib) * (l2 - e2 * ia));
    quarter_ = ellipticK(m_);
    // Signs: c follows w_C(0) (dn > 0); b > 0; the signs of a and lambda are fixed by Euler's equations.
    amp_c_ = std::copysign(amp_c_, w0(axis_[2]));
    double best = std::numeric_limits<double>::infinity();
    const double sa0 = amp_a_, lam0 = lambda_;
    for (int sa = -1; sa <= 1; sa += 2)
      for (int sl = -1; sl <= 1; sl += 2) {
        amp_a_ = sa * sa0;
        lambda_ = sl * lam0;
        const double u0 = findPhase(w0);
        u0_ = u0;
        const Eigen::Vector3d w = omega(0.0);
        const Eigen::Vector3d rate = eulerRate(w);
        const Eigen::Vector3d h = omega(1e-6) - omega(-1e-6);
        const double err = (w - w0).norm() + (h / 2e-6 - rate).norm();
        if (err < best) {
          best = err;
          best_sa_ = sa;
          best_sl_ = sl;
          best_u0_ = u0;
        }
      }
    amp_a_ = best_sa_ * sa0;
    lambda_ = best_sl_ * lam0;
    u0_ = best_u0_;
  }

  Eigen::Vector3d omega(double t) const {
    const double phi = jacobiAmplitude(lambda_ * t + u0_, m_);
    const double sn = std::sin(phi), cn = std::cos(phi), dn = std::sqrt(1.0 - m_ * sn * sn);
    Eigen::Vector3d w;
    w(axis_[0]) = amp_a_ * cn;
    w(axis_[1]) = amp_b_ * sn;
    w(axis_[2]) = amp_c_ * dn;
    return w;
  }

  /// Times in [0, t_end] at which the intermediate-axis component w_B changes sign (sn(u) = 0).
  std::vector<double> flipTimes(double t_end) const {
    std::vector<double> out;
    const double period = 2.0 * quarter_;  // zeros of sn at u = 2 K j
    const double u_end = lambda_ * t_end + u0_;
    const double lo = std::min(u0_, u_end), hi = std::max(u0_, u_end);
    for (long j = static_cast<long>(std::ceil(lo / period)); j * period <= hi; ++j)
      out.push_back((j * period - u0_) / lambda_);
    std::sort(out.begin(), out.end());
    return out;
  }
  double modulus() const { return m_; }
  int intermediateAxis() const { return axis_[1]; }

  Eigen::Vector3d eulerRate(const Eigen::Vector3d& w) const {
    const Eigen::Vector3d& i = inertia_;
    return {(i(1) - i(2)) * w(1) * w(2) / i(0), (i(2) - i(0)) * w(2) * w(0) / i(1),
            (i(0) - i(1)) * w(0) * w(1) / i(2)};
  }

 private:
  double findPhase(const Eigen::Vector3d& w0) const {
    const double target = std::atan2(w0(axis_[1]) / amp_b_, w0(axis_[0]) / amp_a_);
    double lo = -2.0 * quarter_, hi = 2.0 * quarter_;  // am runs over [-pi, pi] here
    for (int it = 0; it < 200; ++it) {
      const double mid = 0.5 * (lo + hi);
      if (jacobiAmplitude(mid, m_) < target)
        lo = mid;
      else
        hi = mid;
    }
    return 0.5 * (lo + hi);
  }

  Eigen::Vector3d inertia_;
  std::array<int, 3> axis_{};
  double amp_a_ = 0, amp_b_ = 0, amp_c_ = 0, lambda_ = 0, m_ = 0, quarter_ = 0, u0_ = 0;
  int best_sa_ = 1, best_sl_ = 1;
  double best_u0_ = 0.0;
};

/// RK4 on (q, w_body) for a torque-free body; q rotates body into world. Used as a fine reference.
inline Eigen::Quaterniond rk4Orientation(const Eigen::Vector3d& inertia, const Eigen::Quaterniond& q0,
                                         const Eigen::Vector3d& w0, double t_end, double h) {
  using V = Eigen::Vector3d;
  using Q = Eigen::Vector4d;  // (w, x, y, z)
  auto qdot = [](const Q& q, const V& w) {
    // q' = 1/2 q (0, w)
    return Q(0.5 * (-q(1) * w(0) - q(2) * w(1) - q(3) * w(2)),
             0.5 * (q(0) * w(0) + q(2) * w(2) - q(3) * w(1)), 0.5 * (q(0) * w(1) + q(3) * w(0) - q(1) * w(2)),
             0.5 * (q(0) * w(2) + q(1) * w(1) - q(2) * w(0)));
  };
  auto wdot = [&](const V& w) {
    return V((inertia(1) - inertia(2)) * w(1) * w(2) / inertia(0),
             (inertia(2) - inertia(0)) * w(2) * w(0) / inertia(1),
             (inertia(0) - inertia(1)) * w(0) * w(1) / inertia(2));
  };
  Q q(q0.w(), q0.x(), q0.y(), q0.z());
  V w = w0;
  const long n = std::lround(t_end / h);
  for (long s = 0; s < n; ++s) {
    const Q k1q = qdot(q, w);
    const V k1w = wdot(w);
    const Q k2q = qdot(q + 0.5 * h * k1q, w + 0.5 * h * k1w);
    const V k2w = wdot(w + 0.5 * h * k1w);
    const Q k3q = qdot(q + 0.5 * h * k2q, w + 0.5 * h * k2w);
    const V k3w = wdot(w + 0.5 * h * k2w);
    const Q k4q = qdot(q + h * k3q, w + h * k3w);
    const V k4w = wdot(w + h * k3w);
    q += h / 6.0 * (k1q + 2.0 * k2q + 2.0 * k3q + k4q);
    w += h / 6.0 * (k1w + 2.0 * k2w + 2.0 * k3w + k4w);
    q.normalize();
  }
  return Eigen::Quaterniond(q(0), q(1), q(2), q(3));
}

/// Rotation angle between two orientations, robust for small angles.
inline double angleBetween(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  const Eigen::Quaterniond d = a.conjugate() * b;
  return 2.0 * std::atan2(d.vec().norm(), std::abs(d.w()));
}

}  // namespace clumpkit::test
