// SPDX-License-Identifier: GPL-3.0-or-later
// Contact laws against analytic answers: static spring forces, restitution sweeps (sphere-sphere and
// sphere-wall, linear and Hertz), energy book-keeping through an impact, oblique impacts with spin
// (Chung & Ooi 2011 style), rolling on an incline, sliding, and EPSD rolling resistance.
#include <gtest/gtest.h>

#include <clumpkit/dem/world.hpp>

#include <cmath>

namespace dem = clumpkit::dem;
using dem::Vec3;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kR = 0.01;  // sphere radius, m
const double kMass = 2650.0 * 4.0 / 3.0 * kPi * kR * kR * kR;

dem::MaterialDef material(double restitution, double friction = 0.0,
                          dem::ContactLaw law = dem::ContactLaw::Linear) {
  dem::MaterialDef m;
  m.contact = law;
  m.normal_stiffness = 1e5;
  m.tangential_stiffness = 1e5 * 2.0 / 7.0;
  m.youngs_modulus = 1e8;
  m.poisson_ratio = 0.3;
  m.restitution = restitution;
  m.friction = friction;
  return m;
}

struct Rig {
  dem::World world;
  dem::ShapeId ball = 0;
  dem::MaterialId mat = 0;
  explicit Rig(const dem::MaterialDef& m, Vec3 gravity = Vec3::Zero(), double dt = 0.0)
      : world([&] {
          dem::WorldDef def;
          def.gravity = gravity;
          def.time_step = dt;
          def.time_step_safety = 0.1;
          return def;
        }()) {
    mat = world.addMaterial(m);
    dem::ClumpShapeDef shape;
    shape.spheres.push_back({Vec3::Zero(), kR});
    ball = world.addShape(shape);
  }
  dem::ClumpId add(const Vec3& x, const Vec3& v = Vec3::Zero(), const Vec3& w = Vec3::Zero()) {
    dem::ClumpDef c;
    c.shape = ball;
    c.material = mat;
    c.position = x;
    c.velocity = v;
    c.angular_velocity = w;
    return world.addClump(c);
  }
  void floor(const Vec3& normal = Vec3::UnitZ()) {
    dem::WallDef w;
    w.material = mat;
    w.normal = normal;
    world.addWall(w);
  }
  /// Steps until no contact is left after one was made (or the step limit).
  void runImpact(int max_steps = 200000) {
    bool touched = false;
    for (int s = 0; s < max_steps; ++s) {
      const auto st = world.step();
      if (st.contacts > 0) touched = true;
      if (touched && st.contacts == 0) return;
    }
  }
};

/// The tangential part of the force of the world's one contact (zero, with a failure, if there is not
/// exactly one).
Vec3 soleTangentialForce(const dem::World& world) {
  const auto contacts = world.contacts();
  EXPECT_EQ(contacts.size(), 1u);
  if (contacts.empty()) return Vec3::Zero();
  const auto& c = contacts[0];
  const Vec3 n = (world.spherePosition(c.sphere_b) - world.spherePosition(c.sphere_a)).normalized();
  return c.force - c.force.dot(n) * n;
}

}  // namespace

TEST(LinearContact, StaticForcesAreSpringTimesOverlap) {
  Rig rig(material(0.5, 0.5));
  const double overlap = 1e-4;
  rig.add(Vec3::Zero());
  rig.add(Vec3(2 * kR - overlap, 0, 0));
  EXPECT_NEAR(rig.world.force(0).x(), -1e5 * overlap, 1e-9);
  EXPECT_NEAR(rig.world.force(1).x(), 1e5 * overlap, 1e-9);
  EXPECT_NEAR(rig.world.energy().elastic, 0.5 * 1e5 * overlap * overlap, 1e-15);
  const auto contacts = rig.world.contacts();
  ASSERT_EQ(contacts.size(), 1u);
  EXPECT_NEAR(contacts[0].overlap, overlap, 1e-15);
  EXPECT_NEAR(contacts[0].point.x(), kR - overlap / 2, 1e-15);
}

// The force evaluation at t = 0 only gives the first half kick its forces: it must not stretch the
// tangential spring, or a contact that exists at the start carries two steps of slip after its first step.
// Preparing twice at t = 0 (a query, then a change of velocity) must not either.
TEST(Friction, FirstStepStretchesTheSpringByOneStep) {
  const double dt = 1e-6, overlap = 1e-4, slide = 1e-3;  // s, m, m/s
  const double kt = material(1.0).tangential_stiffness;
  auto tangential = [&](bool query_first) {
    Rig rig(material(1.0, 0.5), Vec3::Zero(), dt);
    rig.add(Vec3::Zero());
    const dem::ClumpId moving = rig.add(Vec3(2 * kR - overlap, 0, 0));
    if (query_first) {
      EXPECT_NEAR(rig.world.force(0).x(), -1e5 * overlap, 1e-9);       // prepared once
      rig.world.setVelocity(moving, Vec3(0, slide, 0), Vec3::Zero());  // and again at the first step
    } else {
      rig.world.setVelocity(moving, Vec3(0, slide, 0), Vec3::Zero());
    }
    rig.world.step();
    return soleTangentialForce(rig.world).norm();
  };
  const double once = tangential(false);
  // One step of sliding at ~1e-3 m/s: the half kicks change the sliding speed by ~1e-6 of itself.
  EXPECT_NEAR(once, kt * dt * slide, 1e-4 * kt * dt * slide);
  EXPECT_EQ(tangential(true), once);
}

// A tangential spring is carried into the new tangent plane with its length kept. Within a step the normal
// turns little and the length is restored by a short series; a turn beyond about 1e-2 rad takes the exact
// path. Here the pair is turned rigidly by 0.5 rad between two steps (its relative velocity stays ~0), so
// the spring must come out of the carry with its old length, turned by 0.5 rad with the pair. The series
// alone would be wrong by ~8e-4 of the length at this turn.
TEST(Friction, TheSpringKeepsItsLengthThroughALargeTurnOfTheNormal) {
  // The first half kick of the second step still acts: the spring's own force and torque make the balls
  // slide back by ~(dt^2 k_t / m) of the spring's length, and the normal force, along the old normal, has
  // a tangential part after the turn. A short step and a light normal force keep both below 1e-7.
  const double dt = 1e-7, overlap = 1e-7, slide = 1.0, turn = 0.5;  // s, m, m/s, rad
  Rig rig(material(1.0, 10.0), Vec3::Zero(), dt);
  const dem::ClumpId a = rig.add(Vec3::Zero());
  const dem::ClumpId b = rig.add(Vec3(2 * kR - overlap, 0, 0));
  rig.world.setVelocity(b, Vec3(0, slide, 0), Vec3::Zero());
  rig.world.step();
  const Vec3 before = soleTangentialForce(rig.world);
  ASSERT_GT(before.norm(), 0.0);

  // Turn the pair about z through its contact point, and stop it.
  const Vec3 mid = 0.5 * (rig.world.position(a) + rig.world.position(b));
  const Eigen::AngleAxisd rot(turn, Vec3::UnitZ());
  for (const dem::ClumpId id : {a, b}) {
    rig.world.setPose(id, mid + rot * (rig.world.position(id) - mid), dem::Quat(rot));
    rig.world.setVelocity(id, Vec3::Zero(), Vec3::Zero());
  }
  rig.world.step();
  const Vec3 after = soleTangentialForce(rig.world);
  EXPECT_NEAR(after.norm(), before.norm(), 1e-6 * before.norm());
  EXPECT_NEAR((after.normalized() - rot * before.normalized()).norm(), 0.0, 1e-6);
}

TEST(HertzContact, StaticForceFollowsHertz) {
  Rig rig(material(0.5, 0.0, dem::ContactLaw::Hertz));
  const double overlap = 2e-5;
  rig.add(Vec3::Zero());
  rig.add(Vec3(0, 2 * kR - overlap, 0));
  const double e_star = 1e8 / (2 * (1 - 0.09));
  const double expected = 4.0 / 3.0 * e_star * std::sqrt(kR / 2) * std::pow(overlap, 1.5);
  EXPECT_NEAR(rig.world.force(1).y(), expected, 1e-9 * expected);
  EXPECT_NEAR(rig.world.energy().elastic, 0.4 * expected * overlap, 1e-6 * expected * overlap);
}

class RestitutionSweep : public ::testing::TestWithParam<double> {};

// About 200 steps per sphere-sphere contact (pi sqrt(m* / k) ~ 7.4e-4 s): the onset of a contact falls
// between steps, which costs the linear dashpot O(zeta w dt) of its impulse.
constexpr double kImpactDt = 4e-6;

TEST_P(RestitutionSweep, LinearSphereSphere) {
  const double e = GetParam();
  Rig rig(material(e), Vec3::Zero(), kImpactDt);
  rig.add(Vec3::Zero(), Vec3(0.5, 0, 0));
  rig.add(Vec3(2 * kR + 1e-4, 0, 0), Vec3(-0.5, 0, 0));
  rig.runImpact();
  const double measured = (rig.world.velocity(1).x() - rig.world.velocity(0).x()) / 1.0;
  EXPECT_NEAR(measured, e, 0.03 * e + 1e-3);
  // Momentum is exact; the kinetic energy lost is what the dashpot dissipated.
  EXPECT_NEAR(rig.world.velocity(0).x() + rig.world.velocity(1).x(), 0.0, 1e-14);
  const auto en = rig.world.energy();
  const double m = rig.world.mass(0);
  const double lost = 0.25 * m - en.kinetic_translational;
  EXPECT_NEAR(en.dissipated_damping, lost, 0.03 * lost + 0.005 * 0.25 * m);
}

TEST_P(RestitutionSweep, LinearSphereWall) {
  const double e = GetParam();
  Rig rig(material(e), Vec3::Zero(), kImpactDt);
  rig.floor();
  rig.add(Vec3(0, 0, kR + 1e-4), Vec3(0, 0, -1.0));
  rig.runImpact();
  EXPECT_NEAR(rig.world.velocity(0).z(), e, 0.03 * e + 1e-3);
  EXPECT_NEAR(rig.world.velocity(0).x(), 0.0, 1e-15);
}

TEST_P(RestitutionSweep, HertzSphereWall) {
  const double e = GetParam();
  Rig rig(material(e, 0.0, dem::ContactLaw::Hertz), Vec3::Zero(), 2e-6);
  rig.floor();
  rig.add(Vec3(0, 0, kR + 1e-4), Vec3(0, 0, -1.0));
  rig.runImpact();
  // The LIGGGHTS damping calibration is approximate for Hertz; it is within a few percent.
  EXPECT_NEAR(rig.world.velocity(0).z(), e, 0.05 * e + 2e-3);
}

TEST_P(RestitutionSweep, HertzSphereSphere) {
  const double e = GetParam();
  Rig rig(material(e, 0.0, dem::ContactLaw::Hertz), Vec3::Zero(), 2e-6);
  rig.add(Vec3::Zero(), Vec3(0.5, 0, 0));
  rig.add(Vec3(2 * kR + 1e-4, 0, 0), Vec3(-0.5, 0, 0));
  rig.runImpact();
  EXPECT_NEAR(rig.world.velocity(1).x() - rig.world.velocity(0).x(), e, 0.05 * e + 2e-3);
  EXPECT_NEAR(rig.world.velocity(0).x() + rig.world.velocity(1).x(), 0.0, 1e-14);
  const auto en = rig.world.energy();
  const double lost = 0.25 * rig.world.mass(0) - en.kinetic_translational;
  EXPECT_NEAR(en.dissipated_damping, lost, 0.03 * lost + 0.005 * 0.25 * rig.world.mass(0));
}

INSTANTIATE_TEST_SUITE_P(Restitution, RestitutionSweep, ::testing::Values(0.1, 0.3, 0.5, 0.7, 0.9, 1.0));

TEST(LinearContact, ElasticImpactConservesEnergyThroughContact) {
  Rig rig(material(1.0));
  rig.add(Vec3::Zero(), Vec3(1.0, 0, 0));
  rig.add(Vec3(2 * kR + 1e-4, 0, 0));
  const double e0 = rig.world.energy().total();
  double worst = 0.0;
  for (int s = 0; s < 400; ++s) {
    rig.world.step();
    worst = std::max(worst, std::abs(rig.world.energy().total() - e0) / e0);
  }
  EXPECT_LT(worst, 0.02);  // leapfrog energy error inside a contact, O(dt^2)
  EXPECT_NEAR(rig.world.velocity(1).x(), 1.0, 5e-3);
  EXPECT_NEAR(rig.world.velocity(0).x(), 0.0, 5e-3);
}

// Oblique impact in gross sliding (Chung & Ooi test 3-4 regime): the friction impulse is mu times the
// normal impulse, so with e = 1: dv_t = -2 mu v_n and dw = 5 mu v_n / r.
TEST(ObliqueImpact, GrossSlidingMatchesImpulseTheory) {
  const double mu = 0.3, vn = 1.0, vt = 5.0;
  Rig rig(material(1.0, mu));
  rig.floor();
  rig.add(Vec3(0, 0, kR + 1e-5), Vec3(vt, 0, -vn));
  rig.runImpact();
  EXPECT_NEAR(rig.world.velocity(0).z(), vn, 3e-3);
  EXPECT_NEAR(rig.world.velocity(0).x(), vt - 2 * mu * vn, 0.02 * 2 * mu * vn);
  // Friction acts backwards at the bottom and spins the ball up in the rolling sense (+y). The lever is
  // r - overlap / 2, so the spin is short by about the mean overlap ratio (~1.5 % here).
  EXPECT_NEAR(rig.world.angularVelocity(0).y(), 5 * mu * vn / kR, 0.025 * 5 * mu * vn / kR);
  EXPECT_GT(rig.world.energy().dissipated_friction, 0.0);
}

// Chung & Ooi (2011) test 3: a sphere hits a wall at 3.9 m/s from 5 to 85 degrees off the normal (mu 0.092,
// elastic in the normal direction). At every angle the tangential impulse stays within Coulomb's mu x the
// normal impulse, and the kinetic energy lost is what friction booked as dissipated (the spring's work
// over the slip, with nothing left in the released spring). Beyond tan(angle) = 7 mu (33 degrees) the
// sphere slides throughout, and impulse theory gives the rebound: v_t - 2 mu v_n and w = 5 mu v_n / r.
TEST(ObliqueImpact, IncidenceSweepKeepsCoulombAndTheEnergyBalance) {
  const double mu = 0.092, speed = 3.9;
  for (int degrees = 5; degrees <= 85; degrees += 10) {
    const double angle = degrees * kPi / 180.0;
    const double vn = speed * std::cos(angle), vt = speed * std::sin(angle);
    Rig rig(material(1.0, mu));
    rig.floor();
    rig.add(Vec3(0, 0, kR + 1e-5), Vec3(vt, 0, -vn));
    const auto before = rig.world.energy();
    rig.runImpact();
    const auto after = rig.world.energy();
    const Vec3 v = rig.world.velocity(0), w = rig.world.angularVelocity(0);
    EXPECT_NEAR(v.z(), vn, 2e-3 * vn) << degrees << " deg";
    const double tangential_impulse = vt - v.x(), normal_impulse = vn + v.z();  // per unit mass
    EXPECT_GE(tangential_impulse, 0.0) << degrees << " deg";
    EXPECT_LE(tangential_impulse, mu * normal_impulse * (1.0 + 1e-9)) << degrees << " deg";
    const double ke_before = before.kinetic_translational + before.kinetic_rotational;
    const double ke_lost = ke_before - (after.kinetic_translational + after.kinetic_rotational);
    EXPECT_EQ(after.dissipated_damping, 0.0);
    EXPECT_NEAR(ke_lost, after.dissipated_friction, 2e-3 * ke_before) << degrees << " deg";
    if (std::tan(angle) > 7.0 * mu * 1.05) {
      EXPECT_NEAR(v.x(), vt - 2.0 * mu * vn, 0.02 * 2.0 * mu * vn) << degrees << " deg";
      // The friction impulse spins the ball through the lever r - overlap / 2: (2/5) m r^2 w = m dv_t x
      // lever, the lever between r and r less half the largest overlap, vn sqrt(m / k_n).
      const double lever = w.y() * 0.4 * kR * kR / tangential_impulse;
      EXPECT_LE(lever, kR * (1.0 + 1e-9)) << degrees << " deg";
      EXPECT_GE(lever, kR - 0.5 * vn * std::sqrt(kMass / 1e5)) << degrees << " deg";
    }
  }
}

TEST(ObliqueImpact, BackspinReversesUnderSliding) {
  // Normal impact of a spinning ball (surface speed w r = 4 m/s): friction slows the spin and throws the
  // ball sideways by 2 mu v_n.
  const double mu = 0.2, vn = 1.0, w0 = -4.0 / kR;
  Rig rig(material(1.0, mu));
  rig.floor();
  rig.add(Vec3(0, 0, kR + 1e-5), Vec3(0, 0, -vn), Vec3(0, w0, 0));
  rig.runImpact();
  // Contact-point velocity v_x + w_y r... with w_y < 0 the bottom moves +x, friction pushes -x.
  EXPECT_NEAR(rig.world.velocity(0).x(), -2 * mu * vn, 2e-3);
  EXPECT_NEAR(rig.world.angularVelocity(0).y(), w0 + 5 * mu * vn / kR, 0.01 * std::abs(w0));
}

TEST(ObliqueImpact, AngularMomentumAboutContactIsConserved) {
  // Any regime (sticking here): the wall force acts at the contact, so I w_y + m r v_x is unchanged
  // up to the lever change of the overlap.
  const double mu = 0.8, vn = 1.0, vt = 0.3;
  Rig rig(material(0.8, mu));
  rig.floor();
  rig.add(Vec3(0, 0, kR + 1e-5), Vec3(vt, 0, -vn));
  const double m = rig.world.mass(0), inertia = 0.4 * m * kR * kR;
  const double before = inertia * rig.world.angularVelocity(0).y() + m * kR * rig.world.velocity(0).x();
  rig.runImpact();
  const double after = inertia * rig.world.angularVelocity(0).y() + m * kR * rig.world.velocity(0).x();
  EXPECT_NEAR(after, before, 0.02 * std::abs(before));
  EXPECT_LT(rig.world.velocity(0).x(), vt);  // friction acted
}

TEST(Friction, SphereRollsDownInclineWithoutSlipping) {
  // tan(theta) < 3.5 mu: rolling, a = 5/7 g sin(theta).
  const double theta = 0.3, g = 9.81;
  const Vec3 down(std::sin(theta), 0, -std::cos(theta));  // gravity direction in incline axes
  Rig rig(material(0.5, 0.5), g * down, 2e-5);
  rig.floor();
  const double settle = kMass * g * std::cos(theta) / 1e5;
  rig.add(Vec3(0, 0, kR - settle));
  for (int s = 0; s < 10000; ++s) rig.world.step();
  const double t = rig.world.time();
  const double expected = 0.5 * 5.0 / 7.0 * g * std::sin(theta) * t * t;
  EXPECT_NEAR(rig.world.position(0).x(), expected, 0.01 * expected);
  EXPECT_NEAR(rig.world.angularVelocity(0).y() * kR, rig.world.velocity(0).x(),
              0.01 * rig.world.velocity(0).x());
}

TEST(Friction, SphereSlidesOnSteepIncline) {
  // tan(theta) > 3.5 mu: sliding, a = g (sin - mu cos), spin-up mu g cos * 5 / (2 r).
  const double theta = 0.6, g = 9.81, mu = 0.1;
  const Vec3 down(std::sin(theta), 0, -std::cos(theta));
  Rig rig(material(0.5, mu), g * down, 2e-5);
  rig.floor();
  const double settle = kMass * g * std::cos(theta) / 1e5;
  rig.add(Vec3(0, 0, kR - settle));
  for (int s = 0; s < 10000; ++s) rig.world.step();
  const double t = rig.world.time();
  const double a = g * (std::sin(theta) - mu * std::cos(theta));
  EXPECT_NEAR(rig.world.velocity(0).x(), a * t, 0.01 * a * t);
  const double alpha = 5.0 * mu * g * std::cos(theta) / (2.0 * kR);
  EXPECT_NEAR(rig.world.angularVelocity(0).y(), alpha * t, 0.01 * alpha * t);
  EXPECT_GT(rig.world.energy().dissipated_friction, 0.0);
}

TEST(RollingResistance, RollingBallStopsAtEpsdDistance) {
  // EPSD torque mu_r R F_n at full mobilisation: a = -5/7 mu_r g, stop distance v0^2 / (2 |a|).
  const double g = 9.81, mu_r = 0.05, v0 = 0.2;
  auto mat = material(0.5, 0.8);
  mat.rolling_friction = mu_r;
  Rig rig(mat, Vec3(0, 0, -g), 2e-5);
  rig.floor();
  const double settle = kMass * g / 1e5;
  rig.add(Vec3(0, 0, kR - settle), Vec3(v0, 0, 0), Vec3(0, v0 / kR, 0));
  double x_stop = 0.0;
  for (int s = 0; s < 200000; ++s) {
    rig.world.step();
    if (rig.world.velocity(0).x() <= 0.0) {
      x_stop = rig.world.position(0).x();
      break;
    }
  }
  const double expected = v0 * v0 / (2.0 * 5.0 / 7.0 * mu_r * g);
  EXPECT_NEAR(x_stop, expected, 0.05 * expected);
}

TEST(ClumpContact, ForcesBetweenClumpsConserveMomentum) {
  // Two 3-sphere clumps meet at several member pairs at once; total momentum and angular momentum are
  // conserved to round-off.
  dem::WorldDef def;
  def.gravity = Vec3::Zero();
  def.time_step = 5e-6;  // the energy balance closes at first order in dt (onset of contacts)
  dem::World world(def);
  const auto mat = world.addMaterial(material(0.6, 0.5));
  dem::ClumpShapeDef shape;
  for (int k = 0; k < 3; ++k) shape.spheres.push_back({Vec3(0, (k - 1) * 1.2 * kR, 0), kR});
  const auto sid = world.addShape(shape);
  dem::ClumpDef a;
  a.shape = sid;
  a.material = mat;
  a.velocity = Vec3(0.4, 0.05, 0);
  a.angular_velocity = Vec3(0, 0, 3);
  dem::ClumpDef b = a;
  b.position = Vec3(2 * kR + 2e-4, 0.003, 0.001);
  b.velocity = Vec3(-0.4, 0, 0.02);
  b.angular_velocity = Vec3(1, 0, -2);
  world.addClump(a);
  world.addClump(b);
  const auto e0 = world.energy();
  int most = 0;
  for (int s = 0; s < 20000; ++s) most = std::max(most, world.step().contacts);
  const auto e1 = world.energy();
  EXPECT_GE(most, 2);
  EXPECT_LT((e1.momentum - e0.momentum).norm(), 1e-15);
  EXPECT_LT((e1.angular_momentum - e0.angular_momentum).norm(), 1e-15);
  EXPECT_LT(e1.kinetic_translational + e1.kinetic_rotational,
            e0.kinetic_translational + e0.kinetic_rotational);
  const double balance = e1.total() + e1.dissipated_damping + e1.dissipated_friction - e0.total();
  EXPECT_LT(std::abs(balance), 0.015 * (e0.total() - e1.total()));
}

namespace {

struct CloudResult {
  dem::EnergyReport start, end;
  double momentum_scale = 0.0, angular_momentum_scale = 0.0;
  int most_contacts = 0;
};

constexpr int kCloudSide = 6;
constexpr int kCloudClumps = kCloudSide * kCloudSide * kCloudSide;

// 216 dumbbells on a jittered lattice, thrown at the cloud's centre with spins, on two threads: enough
// clumps for many 16-clump units, so that many pairs join clumps that different threads sum.
CloudResult collideCloud(double rolling_friction) {
  dem::WorldDef def;
  def.gravity = Vec3::Zero();
  def.time_step = 5e-6;
  def.threads = 2;
  dem::World world(def);
  auto m = material(0.5, 0.5);
  m.rolling_friction = rolling_friction;
  const auto mat = world.addMaterial(m);
  dem::ClumpShapeDef shape;
  shape.spheres.push_back({Vec3(-0.6 * kR, 0, 0), kR});
  shape.spheres.push_back({Vec3(0.6 * kR, 0, 0), kR});
  const auto sid = world.addShape(shape);
  // A fixed hash instead of <random>: the scene must not depend on the standard library's distributions.
  auto jitter = [](int i, int k) { return std::sin(12.9898 * i + 78.233 * k) * 0.5; };
  const double spacing = 4.0 * kR;
  CloudResult r;
  const double mid = 0.5 * (kCloudSide - 1);
  for (int i = 0; i < kCloudClumps; ++i) {
    const Vec3 cell(i % kCloudSide - mid, (i / kCloudSide) % kCloudSide - mid,
                    i / (kCloudSide * kCloudSide) - mid);
    dem::ClumpDef c;
    c.shape = sid;
    c.material = mat;
    c.position = spacing * cell + 0.3 * kR * Vec3(jitter(i, 0), jitter(i, 1), jitter(i, 2));
    const Vec3 axis = Vec3(jitter(i, 3), jitter(i, 4), 0.6).normalized();
    c.orientation = dem::Quat(Eigen::AngleAxisd(2.0 * jitter(i, 5), axis));
    c.velocity = -20.0 * c.position + Vec3(0.05, -0.02, 0.01);
    c.angular_velocity = 40.0 * Vec3(jitter(i, 6), jitter(i, 7), jitter(i, 8));
    world.addClump(c);
  }
  for (dem::ClumpId c = 0; c < kCloudClumps; ++c) {
    const Vec3 p = world.mass(c) * world.velocity(c);
    r.momentum_scale += p.norm();
    r.angular_momentum_scale += world.position(c).norm() * p.norm();
  }
  r.start = world.energy();
  for (int s = 0; s < 6000; ++s) r.most_contacts = std::max(r.most_contacts, world.step().contacts);
  r.end = world.energy();
  return r;
}

}  // namespace

TEST(ClumpContact, ACollidingCloudOnTwoThreadsConservesMomentumWithRollingResistance) {
  // The pair loop sums each clump's own pairs and hands the partner its share (force, and the torque
  // about its centre with the rolling couple reversed); a share lost, counted twice or with the wrong
  // sign breaks these balances.
  const auto rolling = collideCloud(0.2);
  const auto free_rolling = collideCloud(0.0);
  ASSERT_GT(rolling.most_contacts, 150);
  EXPECT_LT((rolling.end.momentum - rolling.start.momentum).norm(), 1e-13 * rolling.momentum_scale);
  EXPECT_LT((rolling.end.angular_momentum - rolling.start.angular_momentum).norm(),
            1e-13 * rolling.angular_momentum_scale);
  // The rolling resistance did act: it takes out more energy than friction and damping alone.
  const auto lost = [](const CloudResult& r) {
    return r.start.kinetic_translational + r.start.kinetic_rotational - r.end.kinetic_translational -
           r.end.kinetic_rotational;
  };
  EXPECT_GT(lost(rolling), 1.01 * lost(free_rolling));  // measured: 1.026
}
