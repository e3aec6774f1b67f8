// SPDX-License-Identifier: BSD-3-Clause
// Exact references for the integrator and the scenario runners of the accuracy suite.
#include "clumpkit/dem/accuracy.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

namespace clumpkit::dem::accuracy {

namespace {

constexpr double kPi = 3.14159265358979323846;

// 8-point Gauss-Legendre on [-1, 1].
constexpr double kGaussNodes[4] = {0.1834346424956498, 0.5255324099163290, 0.7966664774136267,
                                   0.9602898564975363};
constexpr double kGaussWeights[4] = {0.3626837833783620, 0.3137066458778873, 0.2223810344533745,
                                     0.1012285362903763};

template <class F>
double gauss8(const F& f, double a, double b) {
  const double mid = 0.5 * (a + b), half = 0.5 * (b - a);
  double sum = 0.0;
  for (int i = 0; i < 4; ++i)
    sum += kGaussWeights[i] * (f(mid - half * kGaussNodes[i]) + f(mid + half * kGaussNodes[i]));
  return sum * half;
}

/// Carlson's symmetric integral R_F(x, y, z) by duplication (x, y, z >= 0, at most one zero).
double carlsonRF(double x, double y, double z) {
  constexpr double kTolerance = 8e-4;  // truncation error ~ tolerance^6
  double mean = (x + y + z) / 3.0;
  for (int iteration = 0; iteration < 200; ++iteration) {
    const double sx = std::sqrt(x), sy = std::sqrt(y), sz = std::sqrt(z);
    const double lambda = sx * (sy + sz) + sy * sz;
    x = 0.25 * (x + lambda);
    y = 0.25 * (y + lambda);
    z = 0.25 * (z + lambda);
    mean = (x + y + z) / 3.0;
    const double dx = (mean - x) / mean, dy = (mean - y) / mean, dz = (mean - z) / mean;
    if (std::max({std::abs(dx), std::abs(dy), std::abs(dz)}) < kTolerance) {
      const double e2 = dx * dy - dz * dz, e3 = dx * dy * dz;
      return (1.0 + (e2 / 24.0 - 0.1 - 3.0 / 44.0 * e3) * e2 + e3 / 14.0) / std::sqrt(mean);
    }
  }
  return 1.0 / std::sqrt(mean);
}

Mat3 rotationZ(double angle) { return Eigen::AngleAxisd(angle, Vec3::UnitZ()).toRotationMatrix(); }
Mat3 rotationX(double angle) { return Eigen::AngleAxisd(angle, Vec3::UnitX()).toRotationMatrix(); }

double rotationAngle(const Quat& a, const Quat& b) {
  const Quat d = a.conjugate() * b;
  return 2.0 * std::atan2(d.vec().norm(), std::abs(d.w()));
}

}  // namespace

double ellipticK(double m) {
  if (!(m >= 0.0 && m < 1.0))
    throw Error("ellipticK: parameter m = " + std::to_string(m) + " outside [0, 1)");
  double a = 1.0, b = std::sqrt(1.0 - m);
  for (int i = 0; i < 60 && std::abs(a - b) > 1e-16 * a; ++i) {
    const double next = 0.5 * (a + b);
    b = std::sqrt(a * b);
    a = next;
  }
  return kPi / (2.0 * a);
}

double ellipticF(double phi, double m) {
  const double j = std::round(phi / kPi);
  const double reduced = phi - j * kPi;  // in [-pi/2, pi/2]
  const double s = std::sin(reduced), c = std::cos(reduced);
  const double f = s * carlsonRF(c * c, 1.0 - m * s * s, 1.0);
  return j == 0.0 ? f : 2.0 * j * ellipticK(m) + f;
}

JacobiElliptic jacobi(double u, double m) {
  JacobiElliptic r;
  if (m >= 1.0) {  // the separatrix limit: no period
    r.sn = std::tanh(u);
    r.cn = r.dn = 1.0 / std::cosh(u);
    return r;
  }
  if (m < 0.0) m = 0.0;
  // Descending Landen sequence (Abramowitz & Stegun 16.4): a_n, c_n by the arithmetic-geometric mean.
  double a[32], c[32];
  a[0] = 1.0;
  double b = std::sqrt(1.0 - m);
  c[0] = std::sqrt(m);
  int n = 0;
  while (n < 30 && std::abs(c[n]) > 1e-17 * a[n]) {
    a[n + 1] = 0.5 * (a[n] + b);
    c[n + 1] = 0.5 * (a[n] - b);
    b = std::sqrt(a[n] * b);
    ++n;
  }
  // Reduce u by the period 4K (K = pi / (2 a_N)) so that 2^N a_N u stays small.
  const double period = 4.0 * (kPi / (2.0 * a[n]));
  u -= period * std::round(u / period);
  double phi = std::ldexp(a[n] * u, n);
  double previous = phi;
  for (int j = n; j >= 1; --j) {
    previous = phi;
    phi = 0.5 * (phi + std::asin(c[j] / a[j] * std::sin(phi)));
  }
  r.sn = std::sin(phi);
  r.cn = std::cos(phi);
  // A&S 16.4.4 loses accuracy where cn and cos(phi_1 - phi_0) both vanish; there the identity
  // dn^2 = k'^2 + m cn^2 is the accurate form.
  const double denominator = std::cos(previous - phi);
  r.dn = n == 0
             ? 1.0
             : (std::abs(denominator) > 0.25 ? r.cn / denominator : std::sqrt((1.0 - m) + m * r.cn * r.cn));
  return r;
}

FreeRigidBody::FreeRigidBody(const Vec3& moments, const Vec3& omega0, const Quat& q0)
    : moments_(moments), omega0_(omega0), q0_(q0.normalized()) {
  if (!(moments.minCoeff() > 0.0)) throw Error("FreeRigidBody: principal moments must be positive");
  const Vec3 l_body = moments.cwiseProduct(omega0);
  const double l2 = l_body.squaredNorm();
  l_ = std::sqrt(l2);
  energy_ = 0.5 * omega0.dot(l_body);
  angular_momentum_ = q0_ * l_body;
  // A rotation about a principal axis (or any axis of a spherical body) is steady.
  if (l_body.cross(omega0).norm() <= 1e-14 * l_ * omega0.norm() || omega0.norm() == 0.0) {
    pure_spin_ = true;
    return;
  }
  std::array<int, 3> order{0, 1, 2};
  std::sort(order.begin(), order.end(), [&](int i, int j) { return moments[i] < moments[j]; });
  const int lo = order[0], mid = order[1], hi = order[2];
  // L circulates about the largest moment when L^2 > 2 E I_mid, else about the smallest.
  const bool about_major = l2 > 2.0 * energy_ * moments[mid];
  axes_ = about_major ? std::array<int, 3>{lo, mid, hi} : std::array<int, 3>{hi, mid, lo};
  const bool even = (axes_[0] == 0 && axes_[1] == 1) || (axes_[0] == 1 && axes_[1] == 2) ||
                    (axes_[0] == 2 && axes_[1] == 0);
  handed_ = even ? 1.0 : -1.0;
  frame_.setZero();
  frame_(0, axes_[0]) = 1.0;
  frame_(1, axes_[1]) = handed_;
  frame_(2, axes_[2]) = 1.0;
  const Vec3 w = frame_ * omega0;
  const double i1 = moments[axes_[0]], i2 = moments[axes_[1]], i3 = moments[axes_[2]];
  const double e2 = 2.0 * energy_;
  const double a2 = (l2 - e2 * i3) / (i1 * (i1 - i3));
  const double b2 = (l2 - e2 * i3) / (i2 * (i2 - i3));
  const double c2 = (l2 - e2 * i1) / (i3 * (i3 - i1));
  const double lambda2 = (i3 - i2) * (l2 - e2 * i1) / (i1 * i2 * i3);
  m_ = (i2 - i1) * (e2 * i3 - l2) / ((i3 - i2) * (l2 - e2 * i1));
  m_ = std::clamp(m_, 0.0, 1.0);
  if (m_ > 1.0 - 1e-14)
    throw Error("FreeRigidBody: the motion is on the separatrix (k = 1); no periodic solution");
  const double s = w[2] >= 0.0 ? 1.0 : -1.0;
  const double sigma = i3 > i2 ? 1.0 : -1.0;
  a_ = std::sqrt(std::max(a2, 0.0));
  b_ = sigma * s * std::sqrt(std::max(b2, 0.0));
  c_ = s * std::sqrt(std::max(c2, 0.0));
  lambda_ = std::sqrt(std::max(lambda2, 0.0));
  u0_ = ellipticF(std::atan2(w[1] / b_, w[0] / a_), m_);
  k_ = ellipticK(m_);

  // Precession rate as a function of the elliptic argument, tabulated over one period 2K.
  const int panels = 1024;
  const double h = 2.0 * k_ / panels;
  cumulative_.assign(panels + 1, 0.0);
  auto rate = [&](double u) {
    const JacobiElliptic j = jacobi(u, m_);
    const double w1 = a_ * j.cn, w2 = b_ * j.sn;
    const double l1 = i1 * w1, l2_ = i2 * w2;
    return l_ * (l1 * w1 + l2_ * w2) / (l1 * l1 + l2_ * l2_);
  };
  for (int p = 0; p < panels; ++p) cumulative_[p + 1] = cumulative_[p] + gauss8(rate, p * h, (p + 1) * h);
  period_integral_ = cumulative_[panels];

  // Fixed rotation from the precession frame (Z along L) to the world, so that orientation(0) = q0.
  const Vec3 l0 = Vec3(i1 * w[0], i2 * w[1], i3 * w[2]);
  const double theta = std::atan2(std::hypot(l0[0], l0[1]), l0[2]);
  const double psi = std::atan2(l0[0], l0[1]);
  const Mat3 r0 = rotationX(theta) * rotationZ(psi);
  align_ = q0_ * Quat(Mat3(frame_.transpose() * r0.transpose()));
  align_.normalize();
}

double FreeRigidBody::rateIntegral(double u) const {
  const double period = 2.0 * k_;
  const double turns = std::floor(u / period);
  const double x = u - turns * period;
  const int panels = static_cast<int>(cumulative_.size()) - 1;
  const double h = period / panels;
  const int p = std::clamp(static_cast<int>(x / h), 0, panels - 1);
  const double i1 = moments_[axes_[0]], i2 = moments_[axes_[1]];
  auto rate = [&](double v) {
    const JacobiElliptic j = jacobi(v, m_);
    const double w1 = a_ * j.cn, w2 = b_ * j.sn;
    const double l1 = i1 * w1, l2 = i2 * w2;
    return l_ * (l1 * w1 + l2 * w2) / (l1 * l1 + l2 * l2);
  };
  return turns * period_integral_ + cumulative_[p] + gauss8(rate, p * h, x);
}

double FreeRigidBody::halfPeriod() const {
  return pure_spin_ ? std::numeric_limits<double>::infinity() : 2.0 * k_ / lambda_;
}

Vec3 FreeRigidBody::omegaBody(double t) const {
  if (pure_spin_) return omega0_;
  const JacobiElliptic j = jacobi(lambda_ * t + u0_, m_);
  return frame_.transpose() * Vec3(a_ * j.cn, b_ * j.sn, c_ * j.dn);
}

Vec3 FreeRigidBody::omegaWorld(double t) const { return orientation(t) * omegaBody(t); }

Quat FreeRigidBody::orientation(double t) const {
  if (pure_spin_) {
    const double rate = omega0_.norm();
    if (rate == 0.0) return q0_;
    return (q0_ * Quat(Eigen::AngleAxisd(rate * t, omega0_ / rate))).normalized();
  }
  const double u = lambda_ * t + u0_;
  const JacobiElliptic j = jacobi(u, m_);
  const Vec3 w(a_ * j.cn, b_ * j.sn, c_ * j.dn);
  const Vec3 l(moments_[axes_[0]] * w[0], moments_[axes_[1]] * w[1], moments_[axes_[2]] * w[2]);
  const double theta = std::atan2(std::hypot(l[0], l[1]), l[2]);
  const double psi = std::atan2(l[0], l[1]);
  const double phi = (rateIntegral(u) - rateIntegral(u0_)) / lambda_;
  const Mat3 r = rotationZ(phi) * rotationX(theta) * rotationZ(psi);
  return (align_ * Quat(Mat3(r * frame_))).normalized();
}

// ---------------------------------------------------------------------------------------------------
// Scenarios

namespace {

struct TopCase {
  Vec3 moments, omega0;
};

bool topCase(const std::string& name, TopCase* out) {
  if (name == "top_intermediate" || name == "top_long") {
    *out = {Vec3(1.0, 2.0, 3.0), Vec3(0.02, 2.0, 0.02)};
  } else if (name == "top_near_major") {
    *out = {Vec3(1.0, 2.0, 3.0), Vec3(0.05, 0.1, 2.0)};
  } else if (name == "top_rod") {
    *out = {Vec3(0.02, 1.0, 1.1), Vec3(2.0, 0.3, 0.2)};
  } else if (name == "top_flat") {
    *out = {Vec3(0.5, 0.55, 1.0), Vec3(0.3, 1.0, 0.5)};
  } else {
    return false;
  }
  return true;
}

struct BallisticCase {
  Vec3 x0, v0;
};

bool ballisticCase(const std::string& name, BallisticCase* out) {
  if (name == "free_fall")
    *out = {Vec3(0.0, 0.0, 10.0), Vec3::Zero()};
  else if (name == "projectile")
    *out = {Vec3::Zero(), Vec3(3.0, 1.0, 4.0)};
  else if (name == "projectile_far")
    *out = {Vec3(1000.0, -1000.0, 1000.0), Vec3(3.0, 1.0, 4.0)};
  else
    return false;
  return true;
}

World singleBodyWorld(double dt, const Vec3& gravity, const ClumpShapeDef& shape, const ClumpDef& clump) {
  WorldDef def;
  def.gravity = gravity;
  def.time_step = dt;
  def.threads = 1;
  World world(def);
  world.addMaterial(MaterialDef{});
  world.addShape(shape);
  world.addClump(clump);
  return world;
}

/// Steps `world` to `steps`, calling `sample` at `samples` evenly spaced step counts; returns step seconds.
template <class Sample>
double stepAndSample(World& world, std::int64_t steps, int samples, const Sample& sample) {
  double seconds = 0.0;
  sample();
  for (int k = 1; k <= samples; ++k) {
    const std::int64_t target = steps * k / samples;
    const auto start = std::chrono::steady_clock::now();
    while (world.stepCount() < target) world.step();
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    sample();
  }
  return seconds;
}

AccuracyRow runTop(const std::string& name, const TopCase& top, double dt, double duration, int samples) {
  ClumpShapeDef shape;
  shape.name = name;
  shape.spheres = {SphereDef{Vec3::Zero(), 0.05}};
  shape.mass = 1.0;
  shape.centroid = Vec3::Zero();
  shape.inertia = top.moments.asDiagonal();
  ClumpDef clump;
  clump.angular_velocity = top.omega0;  // the template frame starts aligned with the world
  World world = singleBodyWorld(dt, Vec3::Zero(), shape, clump);
  const FreeRigidBody exact(top.moments, top.omega0);

  AccuracyRow row;
  row.scenario = name;
  row.dt = dt;
  row.steps = std::llround(duration / dt);
  // Enough samples to see every intermediate-axis flip (a quarter of the flip time apart).
  const double half_period = exact.halfPeriod();
  if (std::isfinite(half_period))
    samples = std::max<int>(samples, static_cast<int>(std::ceil(4.0 * duration / half_period)));
  samples = static_cast<int>(std::min<std::int64_t>(samples, row.steps));
  int mid = 0;
  for (int i = 0; i < 3; ++i)
    if (top.moments[i] != top.moments.minCoeff() && top.moments[i] != top.moments.maxCoeff()) mid = i;
  const double l0 = exact.angularMomentumWorld().norm(), e0 = exact.energy(), w0 = top.omega0.norm();
  double last_sim = 0.0, last_exact = 0.0;
  row.flips = row.flips_exact = 0;
  row.seconds = stepAndSample(world, row.steps, samples, [&] {
    const double t = world.time();
    const Quat q_exact = exact.orientation(t), q = world.orientation(0);
    row.orientation_error = std::max(row.orientation_error, rotationAngle(q_exact, q));
    row.omega_error = std::max(row.omega_error, (world.angularVelocity(0) - exact.omegaWorld(t)).norm() / w0);
    row.energy_error = std::max(row.energy_error, std::abs(world.energy().kinetic_rotational - e0) / e0);
    row.angular_momentum_error = std::max(
        row.angular_momentum_error, (world.angularMomentum(0) - exact.angularMomentumWorld()).norm() / l0);
    const double sim_rate = (q.conjugate() * world.angularVelocity(0))[mid];
    const double exact_rate = exact.omegaBody(t)[mid];
    if (sim_rate * last_sim < 0.0) ++row.flips;
    if (exact_rate * last_exact < 0.0) ++row.flips_exact;
    if (sim_rate != 0.0) last_sim = sim_rate;
    if (exact_rate != 0.0) last_exact = exact_rate;
  });
  return row;
}

AccuracyRow runBallistic(const std::string& name, const BallisticCase& flight, double dt, double duration,
                         int samples) {
  const Vec3 g(0.0, 0.0, -9.81);
  ClumpShapeDef shape;
  shape.name = name;
  shape.spheres = {SphereDef{Vec3::Zero(), 0.05}};
  ClumpDef clump;
  clump.position = flight.x0;
  clump.velocity = flight.v0;
  World world = singleBodyWorld(dt, g, shape, clump);
  AccuracyRow row;
  row.scenario = name;
  row.dt = dt;
  row.steps = std::llround(duration / dt);
  samples = static_cast<int>(std::min<std::int64_t>(samples, row.steps));
  const double mass = world.mass(0);
  const double speed_scale = std::max(flight.v0.norm(), g.norm() * duration);
  const double energy_scale = 0.5 * mass * speed_scale * speed_scale;
  const EnergyReport e0 = world.energy();
  row.seconds = stepAndSample(world, row.steps, samples, [&] {
    const double t = world.time();
    row.position_error = std::max(row.position_error,
                                  (world.position(0) - ballisticPosition(flight.x0, flight.v0, g, t)).norm());
    row.omega_error = std::max(row.omega_error,
                               (world.velocity(0) - ballisticVelocity(flight.v0, g, t)).norm() / speed_scale);
    row.energy_error =
        std::max(row.energy_error, std::abs(world.energy().total() - e0.total()) / energy_scale);
    row.orientation_error =
        std::max(row.orientation_error, rotationAngle(Quat::Identity(), world.orientation(0)));
  });
  return row;
}

/// Constant torque along the major principal axis of an asymmetric body spinning about that axis.
AccuracyRow runSpinUp(const std::string& name, double dt, double duration, int samples) {
  const Vec3 moments(1.0, 2.0, 3.0), omega0(0.0, 0.0, 0.5), torque(0.0, 0.0, 0.3);
  ClumpShapeDef shape;
  shape.name = name;
  shape.spheres = {SphereDef{Vec3::Zero(), 0.05}};
  shape.mass = 1.0;
  shape.centroid = Vec3::Zero();
  shape.inertia = moments.asDiagonal();
  ClumpDef clump;
  clump.angular_velocity = omega0;
  World world = singleBodyWorld(dt, Vec3::Zero(), shape, clump);
  world.setExternalLoad(0, Vec3::Zero(), torque);
  AccuracyRow row;
  row.scenario = name;
  row.dt = dt;
  row.steps = std::llround(duration / dt);
  samples = static_cast<int>(std::min<std::int64_t>(samples, row.steps));
  const double rate_end = spinUpRate(omega0.z(), torque.z(), moments.z(), duration);
  const double energy_scale = 0.5 * moments.z() * rate_end * rate_end;
  row.seconds = stepAndSample(world, row.steps, samples, [&] {
    const double t = world.time();
    const double angle = spinUpAngle(omega0.z(), torque.z(), moments.z(), t);
    const double rate = spinUpRate(omega0.z(), torque.z(), moments.z(), t);
    const Quat exact(Eigen::AngleAxisd(angle, Vec3::UnitZ()));
    row.orientation_error = std::max(row.orientation_error, rotationAngle(exact, world.orientation(0)));
    row.omega_error =
        std::max(row.omega_error, (world.angularVelocity(0) - Vec3(0, 0, rate)).norm() / rate_end);
    row.energy_error = std::max(
        row.energy_error,
        std::abs(world.energy().kinetic_rotational - 0.5 * moments.z() * rate * rate) / energy_scale);
    row.angular_momentum_error = std::max(
        row.angular_momentum_error,
        (world.angularMomentum(0) - Vec3(0, 0, moments.z() * rate)).norm() / (moments.z() * rate_end));
  });
  return row;
}

}  // namespace

std::vector<ScenarioInfo> scenarios() {
  const std::vector<double> top_steps = {0.02, 0.01, 0.005, 0.0025, 0.00125};
  const std::vector<double> flight_steps = {1e-2, 1e-3, 1e-4};
  return {
      {"top_intermediate", "torque-free spin near the intermediate axis, I = (1, 2, 3), w0 = (0.02, 2, 0.02)",
       60.0, top_steps},
      {"top_near_major", "torque-free spin near the major axis, I = (1, 2, 3), w0 = (0.05, 0.1, 2)", 20.0,
       top_steps},
      {"top_rod", "rod-like body, I = (0.02, 1, 1.1), w0 = (2, 0.3, 0.2)", 20.0, top_steps},
      {"top_flat", "flat body, I = (0.5, 0.55, 1), w0 = (0.3, 1, 0.5)", 20.0, top_steps},
      {"top_long", "intermediate-axis spin over 1e6 steps (energy drift, |L|)", 5000.0, {0.005}},
      {"spin_up", "constant torque 0.3 N m along the major axis, I = (1, 2, 3), w0 = (0, 0, 0.5)", 10.0,
       top_steps},
      {"free_fall", "free fall from rest, g = 9.81", 1.0, flight_steps},
      {"projectile", "projectile, v0 = (3, 1, 4)", 0.8, flight_steps},
      {"projectile_far", "projectile 1 km from the origin (round-off)", 0.8, flight_steps},
  };
}

AccuracyRow runScenario(const std::string& name, double dt, double duration, int samples) {
  if (!(dt > 0.0)) throw Error("accuracy: time step must be positive");
  double default_duration = 0.0;
  for (const ScenarioInfo& s : scenarios())
    if (s.name == name) default_duration = s.duration;
  if (default_duration == 0.0) throw Error("accuracy: unknown scenario \"" + name + "\"");
  if (!(duration > 0.0)) duration = default_duration;
  TopCase top;
  if (topCase(name, &top)) return runTop(name, top, dt, duration, samples);
  if (name == "spin_up") return runSpinUp(name, dt, duration, samples);
  BallisticCase flight;
  if (ballisticCase(name, &flight)) return runBallistic(name, flight, dt, duration, samples);
  throw Error("accuracy: unknown scenario \"" + name + "\"");
}

std::vector<AccuracyRow> runSuite(bool quick, const std::function<void(const AccuracyRow&)>& progress) {
  std::vector<AccuracyRow> rows;
  for (const ScenarioInfo& s : scenarios()) {
    if (quick && s.name == "top_long") continue;
    const std::size_t count = quick ? std::min<std::size_t>(3, s.time_steps.size()) : s.time_steps.size();
    for (std::size_t i = 0; i < count; ++i) {
      rows.push_back(runScenario(s.name, s.time_steps[i]));
      if (progress) progress(rows.back());
    }
  }
  return rows;
}

double convergenceOrder(const std::vector<double>& dt, const std::vector<double>& error) {
  const std::size_t n = std::min(dt.size(), error.size());
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  int used = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!(dt[i] > 0.0 && error[i] > 0.0)) continue;
    const double x = std::log(dt[i]), y = std::log(error[i]);
    sx += x, sy += y, sxx += x * x, sxy += x * y;
    ++used;
  }
  if (used < 2) return std::numeric_limits<double>::quiet_NaN();
  return (used * sxy - sx * sy) / (used * sxx - sx * sx);
}

}  // namespace clumpkit::dem::accuracy
