// SPDX-License-Identifier: GPL-3.0-or-later
// Mastic bonds against closed forms: Burger's creep under a constant normal and shear force
// (u = F [1/K_m + t/C_m + (1 - exp(-K_k t/C_k))/K_k]), Burger's stress relaxation under a held
// compression (two exponentials of the Burger's ODE), linear static forces k * displacement, energy
// dissipated with the right sign and balanced, bit-for-bit checkpoints and thread independence.
#include <gtest/gtest.h>

#include <clumpkit/dem/scene_json.hpp>
#include <clumpkit/dem/world.hpp>

#include <cmath>
#include <memory>
#include <sstream>

#include "scenarios/box_scene.hpp"

namespace dem = clumpkit::dem;
using dem::Vec3;

namespace {

constexpr double kR = 1e-3;    // sphere radius, m
constexpr double kGap = 5e-4;  // mastic film, m

dem::MasticDef burgers() {
  dem::MasticDef x;
  x.model = dem::MasticModel::Burgers;
  x.gap = kGap;
  x.kn_maxwell = 1e4;  // tau_m = C_m / K_m = 0.1 s
  x.cn_maxwell = 1e3;
  x.kn_kelvin = 1e4;  // tau_k = 10 ms
  x.cn_kelvin = 1e2;
  x.ks_maxwell = 2e5;  // tau_m = 20 ms
  x.cs_maxwell = 4e3;
  x.ks_kelvin = 1e5;  // tau_k = 10 ms
  x.cs_kelvin = 1e3;
  return x;
}

dem::MasticDef linear() {
  dem::MasticDef x;
  x.model = dem::MasticModel::Linear;
  x.gap = kGap;
  x.normal_stiffness = 2e4;
  x.shear_stiffness = 1e4;
  return x;
}

double creep(double force, double km, double cm, double kk, double ck, double t) {
  return force * (1.0 / km + t / cm + (1.0 - std::exp(-kk * t / ck)) / kk);
}

/// Two single-sphere clumps on the x axis with a surface gap `gap0`. `mass` > 0 gives both that mass and
/// a huge moment of inertia (no spin); otherwise rock density.
struct Pair {
  dem::World world;
  Pair(const dem::MasticDef& mastic, double gap0, double dt, double mass, double local_damping = 0.0,
       Vec3 v0 = Vec3::Zero(), double restitution = 1.0)
      : world([&] {
          dem::WorldDef def;
          def.gravity = Vec3::Zero();
          def.time_step = dt;
          return def;
        }()) {
    dem::MaterialDef m;
    m.normal_stiffness = 1e5;
    m.tangential_stiffness = 0.0;
    m.friction = 0.0;
    m.restitution = restitution;
    m.local_damping = local_damping;
    m.mastic = mastic;
    world.addMaterial(m);
    dem::ClumpShapeDef shape;
    shape.spheres.push_back({Vec3::Zero(), kR});
    if (mass > 0.0) {
      shape.mass = mass;
      shape.inertia = dem::Mat3::Identity() * 1e3;
    }
    world.addShape(shape);
    dem::ClumpDef c;
    c.velocity = v0;
    world.addClump(c);
    c.position = Vec3(2.0 * kR + gap0, 0.0, 0.0);
    c.velocity = -v0;
    world.addClump(c);
  }
  double gap() const { return (world.position(1) - world.position(0)).norm() - 2.0 * kR; }
  double compression() const { return kGap - gap(); }
};

}  // namespace

// A step load F pushes the spheres into the film; light spheres with local damping follow the bond
// quasi-statically, so the film compression is the Burger's creep curve.
TEST(BurgersMastic, NormalCreepMatchesClosedForm) {
  const dem::MasticDef x = burgers();
  const double dt = 2e-7, force = 1.0;
  Pair rig(x, kGap, dt, 1e-7, 0.7);
  rig.world.setExternalLoad(0, Vec3(force, 0, 0), Vec3::Zero());
  rig.world.setExternalLoad(1, Vec3(-force, 0, 0), Vec3::Zero());
  int checked = 0;
  for (const double t : {0.005, 0.01, 0.02, 0.04}) {
    while (rig.world.time() < t - 0.5 * dt) rig.world.step();
    const double expected = creep(force, x.kn_maxwell, x.cn_maxwell, x.kn_kelvin, x.cn_kelvin, t);
    EXPECT_NEAR(rig.compression(), expected, 2e-3 * expected) << "t = " << t;
    ++checked;
  }
  EXPECT_EQ(checked, 4);
  // The film is squeezed but the stones have not touched: the mastic alone carries the load.
  EXPECT_GT(rig.gap(), 0.0);
  EXPECT_EQ(rig.world.step().contacts, 0);
  EXPECT_EQ(rig.world.step().mastic_bonds, 1);
}

// Shear creep: a small normal load keeps the bond, a 10x larger shear load creeps with the shear constants.
// The line of centres turns by u_s / d ~ 1e-2, so the normal load leaks ~1e-3 of the shear load.
TEST(BurgersMastic, ShearCreepMatchesClosedForm) {
  const dem::MasticDef x = burgers();
  const double dt = 2e-7, fn = 0.1, fs = 1.0;
  Pair rig(x, kGap, dt, 1e-7, 0.7);
  rig.world.setExternalLoad(0, Vec3(fn, -fs, 0), Vec3::Zero());
  rig.world.setExternalLoad(1, Vec3(-fn, fs, 0), Vec3::Zero());
  for (const double t : {0.005, 0.01, 0.02, 0.04}) {
    while (rig.world.time() < t - 0.5 * dt) rig.world.step();
    const double shear = rig.world.position(1).y() - rig.world.position(0).y();
    const double expected = creep(fs, x.ks_maxwell, x.cs_maxwell, x.ks_kelvin, x.cs_kelvin, t);
    EXPECT_NEAR(shear, expected, 4e-3 * expected) << "t = " << t;
  }
  EXPECT_GT(rig.compression(), 0.0);
}

// Held compression u0 (spheres too heavy to move): F(t) = u0 / A [(q1 - q2 r1) e^{-r1 t} -
// (q1 - q2 r2) e^{-r2 t}] from the Burger's ODE F + p1 F' + p2 F'' = q1 u' + q2 u''.
TEST(BurgersMastic, StressRelaxationMatchesClosedForm) {
  const dem::MasticDef x = burgers();
  const double km = x.kn_maxwell, cm = x.cn_maxwell, kk = x.kn_kelvin, ck = x.cn_kelvin;
  const double p1 = cm / km + cm / kk + ck / kk, p2 = cm * ck / (km * kk), q1 = cm, q2 = cm * ck / kk;
  const double a = std::sqrt(p1 * p1 - 4.0 * p2);
  const double r1 = (p1 - a) / (2.0 * p2), r2 = (p1 + a) / (2.0 * p2);
  const double u0 = 1e-4, dt = 1e-5;
  Pair rig(x, kGap - u0, dt, 1e9);
  auto expected = [&](double t) {
    return u0 / a * ((q1 - q2 * r1) * std::exp(-r1 * t) - (q1 - q2 * r2) * std::exp(-r2 * t));
  };
  EXPECT_NEAR(rig.world.force(1).x(), km * u0, 1e-3 * km * u0);  // instantaneous: the Maxwell spring
  double last = rig.world.force(1).x();
  for (const double t : {0.002, 0.01, 0.05, 0.2, 0.5}) {
    while (rig.world.time() < t - 0.5 * dt) rig.world.step();
    const double f = rig.world.force(1).x();
    EXPECT_NEAR(f, expected(t), 2e-3 * km * u0) << "t = " << t;
    EXPECT_LT(f, last);  // relaxes monotonically
    last = f;
  }
  EXPECT_LT(last, 0.05 * km * u0);
  EXPECT_NEAR(rig.compression(), u0, 1e-9);
}

TEST(LinearMastic, StaticForcesAreStiffnessTimesDisplacement) {
  const dem::MasticDef x = linear();
  const double u = 2e-4;
  {
    Pair rig(x, kGap - u, 1e-5, 1e9);
    EXPECT_NEAR(rig.world.force(0).x(), -x.normal_stiffness * u, 1e-9);
    EXPECT_NEAR(rig.world.force(1).x(), x.normal_stiffness * u, 1e-9);
    const auto e = rig.world.energy();
    EXPECT_NEAR(e.mastic_elastic, 0.5 * x.normal_stiffness * u * u, 1e-15);
    EXPECT_DOUBLE_EQ(e.elastic, e.mastic_elastic);  // stones do not touch
    EXPECT_TRUE(rig.world.contacts().empty());
  }
  {
    // Slide sphere 1 along y at constant speed (it is too heavy to be slowed): F_s = k_s * slip.
    Pair rig(x, kGap - u, 1e-5, 1e9);
    rig.world.setVelocity(1, Vec3(0, 1e-3, 0), Vec3::Zero());
    for (int s = 0; s < 100; ++s) rig.world.step();
    const double slip = rig.world.position(1).y() - rig.world.position(0).y();
    EXPECT_NEAR(slip, 1e-6, 1e-12);
    // The line of centres has turned by slip / d: split the force along it and across it.
    const Vec3 n = (rig.world.position(1) - rig.world.position(0)).normalized();
    const Vec3 f = rig.world.force(1);
    const Vec3 shear = f - f.dot(n) * n;
    EXPECT_NEAR(f.dot(n), x.normal_stiffness * rig.compression(), 1e-9 * x.normal_stiffness * u);
    EXPECT_NEAR(shear.norm(), x.shear_stiffness * slip, 1e-6 * x.shear_stiffness * slip);
    EXPECT_LT(shear.y(), 0.0);  // against the slip
    EXPECT_EQ(rig.world.force(0), Vec3(-f));
  }
  {
    // Beyond the film there is no bond.
    Pair rig(x, kGap * 1.01, 1e-5, 1e9);
    EXPECT_EQ(rig.world.force(0).x(), 0.0);
    EXPECT_EQ(rig.world.energy().mastic_elastic, 0.0);
  }
}

// Spheres fly into the film: the dashpots take energy (never give it back) and the books balance. A
// linear dashpot switches on and off with a jump in force, which costs O(c v^2 dt) of balance each time.
void expectDissipatesAndBalances(const dem::MasticDef& x, double tolerance) {
  const double dt = 2e-7;
  Pair rig(x, 2.0 * kGap, dt, 0.0, 0.0, Vec3(0.05, 0, 0));
  const double e0 = rig.world.energy().total();
  double last = 0.0, worst = 0.0;
  bool bonded = false;
  for (int s = 0; s < 100000; ++s) {
    bonded |= rig.world.step().mastic_bonds > 0;
    const auto e = rig.world.energy();
    EXPECT_GE(e.mastic_dissipated, last - 1e-12 * e0) << "step " << s;
    last = e.mastic_dissipated;
    worst = std::max(worst, std::abs(e.total() + e.dissipated_damping + e.dissipated_friction - e0));
  }
  EXPECT_TRUE(bonded);
  EXPECT_GT(last, 0.05 * e0);
  EXPECT_DOUBLE_EQ(rig.world.energy().dissipated_damping, last);  // stones are elastic here
  EXPECT_LT(worst, tolerance * e0);
}

TEST(BurgersMastic, DissipatesEnergyAndBalancesTheBooks) {
  dem::MasticDef x = burgers();
  x.cn_maxwell = 2.0;
  x.cn_kelvin = 0.5;
  expectDissipatesAndBalances(x, 2e-3);
}

TEST(LinearMastic, DashpotDissipatesEnergyAndBalancesTheBooks) {
  dem::MasticDef x = linear();
  x.normal_damping = 0.2;
  x.shear_damping = 0.1;
  expectDissipatesAndBalances(x, 2e-2);
}

TEST(Mastic, RejectsBadDefinitions) {
  dem::World w;
  dem::MaterialDef m;
  m.mastic = burgers();
  m.mastic.cn_kelvin = 0.0;
  EXPECT_THROW(w.addMaterial(m), dem::Error);
  m.mastic = burgers();
  m.mastic.gap = -1.0;
  EXPECT_THROW(w.addMaterial(m), dem::Error);
  m.mastic = burgers();
  w.addMaterial(m);
  m.mastic = linear();
  try {
    w.addMaterial(m);
    ADD_FAILURE() << "two mastic models in one scene were accepted";
  } catch (const dem::Error& e) {
    EXPECT_NE(std::string(e.what()).find("mastic model"), std::string::npos) << e.what();
  }
}

namespace {

clumpkit::test::BoxSceneOptions masticBox(int threads) {
  clumpkit::test::BoxSceneOptions o;
  o.clumps = 80;
  o.time_step = 5e-6;
  o.threads = threads;
  o.mastic = burgers();
  o.mastic.gap = 2e-4;
  o.mastic.cn_maxwell = 5.0;
  o.mastic.cn_kelvin = 1.0;
  return o;
}

}  // namespace

TEST(Mastic, CheckpointContinuesBitForBit) {
  auto o = masticBox(1);
  o.skin = 0.0;  // automatic: the restart's new rebuild schedule must not change the bond energies
  const int n = 400;
  dem::World straight = clumpkit::test::makeBoxScene(o);
  for (int s = 0; s < 2 * n; ++s) straight.step();

  dem::World first = clumpkit::test::makeBoxScene(o);
  int bonds = 0;
  for (int s = 0; s < n; ++s) bonds = first.step().mastic_bonds;
  EXPECT_GT(bonds, 5);  // the checkpoint carries bond state
  std::stringstream buffer;
  first.saveCheckpoint(buffer);
  dem::World resumed = clumpkit::test::makeBoxScene(o);
  resumed.loadCheckpoint(buffer);
  EXPECT_EQ(resumed.energy().mastic_elastic, first.energy().mastic_elastic);
  for (int s = 0; s < n; ++s) resumed.step();
  EXPECT_EQ(clumpkit::test::stateHash(straight), clumpkit::test::stateHash(resumed));
  const auto ea = straight.energy(), eb = resumed.energy();
  EXPECT_EQ(ea.mastic_elastic, eb.mastic_elastic);
  EXPECT_EQ(ea.mastic_dissipated, eb.mastic_dissipated);
  EXPECT_GT(ea.mastic_dissipated, 0.0);
  for (int c = 0; c < straight.numClumps(); ++c) ASSERT_EQ(straight.position(c), resumed.position(c));

  // A checkpoint of a mastic scene does not load into the same scene without mastic.
  clumpkit::test::BoxSceneOptions plain = o;
  plain.mastic = dem::MasticDef{};
  dem::World other = clumpkit::test::makeBoxScene(plain);
  std::stringstream again;
  first.saveCheckpoint(again);
  EXPECT_THROW(other.loadCheckpoint(again), dem::Error);
}

TEST(Mastic, SameTrajectoryOnOneAndTwoThreads) {
  dem::World one = clumpkit::test::makeBoxScene(masticBox(1));
  dem::World two = clumpkit::test::makeBoxScene(masticBox(2));
  for (int s = 0; s < 200; ++s) {
    one.step();
    two.step();
  }
  EXPECT_EQ(clumpkit::test::stateHash(one), clumpkit::test::stateHash(two));
}

namespace {

std::string sceneWithMastic(const std::string& mastic) {
  return R"({"time_step": 1e-5, "steps": 10,
    "materials": {"stone": {"density": 2650, "normal_stiffness": 1e6, "mastic": )" +
         mastic + R"(}},
    "templates": {"b": {"spheres": [{"center": [0, 0, 0], "radius": 0.01}]}},
    "clumps": [{"template": "b", "material": "stone", "position": [0, 0, 0.05]}]})";
}

std::string sceneError(const std::string& mastic) {
  try {
    dem::parseScene(sceneWithMastic(mastic), "scene.json", ".");
  } catch (const dem::Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(Mastic, SceneJsonReadsTheKeysAndNamesBadFields) {
  const dem::Scene scene = dem::parseScene(
      sceneWithMastic(R"({"model": "burgers", "gap": 2e-4, "kn_maxwell": 3e4, "cn_maxwell": 60,
                          "kn_kelvin": 1e4, "cn_kelvin": 7, "cs_kelvin": 2, "shear_ratio": 0.25})"),
      "scene.json", ".");
  ASSERT_EQ(scene.materials.size(), 1u);
  const dem::MasticDef& x = scene.materials[0].mastic;
  EXPECT_EQ(x.model, dem::MasticModel::Burgers);
  EXPECT_EQ(x.gap, 2e-4);
  EXPECT_EQ(x.kn_maxwell, 3e4);
  EXPECT_EQ(x.cn_maxwell, 60.0);
  EXPECT_EQ(x.kn_kelvin, 1e4);
  EXPECT_EQ(x.cn_kelvin, 7.0);
  EXPECT_EQ(x.ks_maxwell, 0.25 * 3e4);  // shear_ratio x normal when not given
  EXPECT_EQ(x.cs_maxwell, 0.25 * 60.0);
  EXPECT_EQ(x.ks_kelvin, 0.25 * 1e4);
  EXPECT_EQ(x.cs_kelvin, 2.0);  // given
  dem::World world = dem::buildWorld(scene);
  EXPECT_EQ(world.numClumps(), 1);

  const dem::Scene lin = dem::parseScene(
      sceneWithMastic(R"({"model": "linear", "gap": 1e-4, "normal_stiffness": 5e4, "normal_damping": 2})"),
      "scene.json", ".");
  EXPECT_EQ(lin.materials[0].mastic.model, dem::MasticModel::Linear);
  EXPECT_EQ(lin.materials[0].mastic.shear_stiffness, 0.5 * 5e4);
  EXPECT_EQ(lin.materials[0].mastic.shear_damping, 0.5 * 2.0);

  const dem::Scene fil = dem::parseScene(
      sceneWithMastic(R"({"model": "film", "gap": 1e-3, "film_modulus": 2.5e7, "film_viscosity": 5,
                          "film_friction": 0.5, "film_remoulding": 10})"),
      "scene.json", ".");
  EXPECT_EQ(fil.materials[0].mastic.model, dem::MasticModel::Film);
  EXPECT_EQ(fil.materials[0].mastic.film_remoulding, 10.0);
  EXPECT_EQ(fil.materials[0].mastic.film_friction, 0.5);
  EXPECT_EQ(fil.materials[0].mastic.min_gap, 1e-4);  // a tenth of the gap when not given

  const struct {
    const char* mastic;
    const char* pointer;
  } bad[] = {
      {R"({"model": "film", "gap": 1e-3, "film_modulus": 1e7, "film_viscosity": 5, "film_remoulding": -1})",
       "/materials/stone/mastic/film_remoulding"},
      {R"({"model": "kelvin", "gap": 1e-4})", "/materials/stone/mastic/model"},
      {R"({"gap": 1e-4})", "/materials/stone/mastic/model"},
      {R"({"model": "linear", "normal_stiffness": 5e4})", "/materials/stone/mastic/gap"},
      {R"({"model": "linear", "gap": 1e-4, "normal_stiffness": 5e4, "kn_maxwell": 1})",
       "/materials/stone/mastic/kn_maxwell"},
      {R"({"model": "burgers", "gap": 1e-4, "kn_maxwell": 1, "cn_maxwell": -1, "kn_kelvin": 1,
          "cn_kelvin": 1})",
       "/materials/stone/mastic/cn_maxwell"},
      {R"({"model": "burgers", "gap": 1e-4, "kn_maxwell": 1, "cn_maxwell": 1, "kn_kelvin": 1})",
       "/materials/stone/mastic/cn_kelvin"},
      {R"({"model": "none", "gap": 1e-4})", "/materials/stone/mastic/gap"},
      {R"("burgers")", "/materials/stone/mastic"},
  };
  for (const auto& b : bad) {
    const std::string message = sceneError(b.mastic);
    EXPECT_NE(message.find(std::string("scene.json: ") + b.pointer), std::string::npos)
        << b.mastic << " -> " << message;
  }
}

namespace {

dem::MasticDef film(double modulus, double viscosity, double gap = kGap) {
  dem::MasticDef x;
  x.model = dem::MasticModel::Film;
  x.gap = gap;
  x.film_modulus = modulus;
  x.film_viscosity = viscosity;
  x.min_gap = 1e-6;
  return x;
}

}  // namespace

// Two spheres pressed together by F through a viscous film over a cushion too soft to matter drain it as
// Reynolds' squeeze flow says: F = 6 pi eta R*^2 (-dh/dt) / h, so h(t) = h0 exp(-F t / (6 pi eta R*^2)).
// The spheres are light enough to follow the film quasi-statically and heavy enough that the dashpot's cap
// stays off. With drainage d the film drains d times as fast.
TEST(FilmMastic, SqueezeFlowDrainsTheFilmExponentially) {
  const double eta = 10.0, force = 1e-3, dt = 5e-8, reff = 0.5 * kR, modulus = 1.0;
  for (const double drainage : {1.0, 0.5}) {
    dem::MasticDef x = film(modulus, eta);
    x.film_drainage = drainage;
    Pair rig(x, kGap, dt, 1e-5);
    rig.world.setExternalLoad(0, Vec3(force, 0, 0), Vec3::Zero());
    rig.world.setExternalLoad(1, Vec3(-force, 0, 0), Vec3::Zero());
    const double rate = drainage * force / (6.0 * M_PI * eta * reff * reff);
    for (const double t : {0.01, 0.025, 0.05}) {
      while (rig.world.time() < t - 0.5 * dt) rig.world.step();
      const double expected = kGap * std::exp(-rate * t);
      EXPECT_NEAR(rig.gap(), expected, 5e-3 * expected) << "t = " << t << ", drainage " << drainage;
    }
    EXPECT_EQ(rig.world.step().contacts, 0);
    EXPECT_GT(rig.world.energy().mastic_dissipated, 0.0);
  }
}

// The cushion holds a steady load: the film gives way while the squeeze flow lets it and stops at
// F / (E_f R*), where a film that drained without end (a Maxwell element) would close to min_gap. After
// 25 and 50 relaxation times c / k the compression is F / k within 0.1 %, and it does not creep on.
TEST(FilmMastic, CushionHoldsASteadyLoad) {
  const double eta = 10.0, force = 1e-3, dt = 5e-8, reff = 0.5 * kR, modulus = 1e6;
  Pair rig(film(modulus, eta), kGap, dt, 1e-5);
  rig.world.setExternalLoad(0, Vec3(force, 0, 0), Vec3::Zero());
  rig.world.setExternalLoad(1, Vec3(-force, 0, 0), Vec3::Zero());
  const double give = force / (modulus * reff);
  const double tau = 6.0 * M_PI * eta * reff * reff / ((kGap - give) * modulus * reff);
  for (const double t : {25.0 * tau, 50.0 * tau}) {
    while (rig.world.time() < t) rig.world.step();
    EXPECT_NEAR(kGap - rig.gap(), give, 1e-3 * give) << "t = " << t;
  }
  EXPECT_EQ(rig.world.step().contacts, 0);
}

// A film held at a fixed thickness h by its cushion (normal load / (E_f R*)) slides under a tangential load
// at the Goldman-Cox-Brenner speed F_s / (6 pi eta R* (8/15 ln(R*/h) + 0.9588)). Heavy moments keep the
// spheres from rolling; the spheres start at that thickness, and the speed is read before the line of
// centres has turned by 0.5 % (the normal load's share across it stays below 0.5 % of the shear load).
TEST(FilmMastic, SlidingDragMatchesGoldmanCoxBrenner) {
  const double eta = 10.0, modulus = 1e4, reff = 0.5 * kR, dt = 1e-7;
  const double fn = 1e-3, fs = 1e-3;
  const double h = kGap - fn / (modulus * reff);
  Pair rig(film(modulus, eta), h, dt, 1e-5);  // heavy enough that the drag's cap (m_s / (10 dt)) stays off
  rig.world.setExternalLoad(0, Vec3(fn, -fs, 0), Vec3::Zero());
  rig.world.setExternalLoad(1, Vec3(-fn, fs, 0), Vec3::Zero());
  while (rig.world.time() < 1e-3) rig.world.step();
  // The cushion holds the normal load at h; the speed is read at the film's thickness as it is.
  const double now = rig.gap();
  EXPECT_NEAR(now, h, 0.05 * h);
  const double cs = 6.0 * M_PI * eta * reff * ((8.0 / 15.0) * std::log(reff / now) + 0.9588);
  const Vec3 d = (rig.world.position(1) - rig.world.position(0)).normalized();
  const Vec3 v = rig.world.velocity(1) - rig.world.velocity(0);
  const double sliding = (v - v.dot(d) * d).norm();
  EXPECT_NEAR(sliding, fs / cs, 1e-2 * fs / cs);
  EXPECT_LT(std::abs(d.y()), 5e-3);
}

// The fines' remoulding: a film pressed by F_n and sliding lets lambda times its cushion's compression u flow
// away per film thickness slid, so its thickness h closes by lambda u ds / h over a slide ds: h^2 = h0^2 -
// 2 lambda u s after a slide s, with the cushion holding u = F_n / (k + c lambda v_s / h) (c the squeeze
// flow's dashpot, v_s the sliding speed) nearly constant while h changes by some percent. Without
// remoulding the cushion holds h. The cushion relaxes in c / k, a fortieth of the time measured.
TEST(FilmMastic, RemouldingLetsAShearedFilmCloseAsItSlides) {
  const double eta = 10.0, modulus = 1e5, reff = 0.5 * kR, dt = 1e-7, fn = 1e-3, fs = 1e-4, t = 0.08;
  const double k = modulus * reff, h0 = kGap - fn / k;
  for (const double lambda : {0.0, 10.0}) {
    dem::MasticDef x = film(modulus, eta);
    x.film_remoulding = lambda;
    Pair rig(x, h0, dt, 1e-5);
    rig.world.setExternalLoad(0, Vec3(fn, -fs, 0), Vec3::Zero());
    rig.world.setExternalLoad(1, Vec3(-fn, fs, 0), Vec3::Zero());
    while (rig.world.time() < t) rig.world.step();
    const double slide = rig.world.position(1).y() - rig.world.position(0).y();
    const double h = 0.5 * (h0 + rig.gap());  // the sliding speed and c at the mean thickness
    const double c = 6.0 * M_PI * eta * reff * reff / h;
    const double u = fn / (k + c * lambda * (slide / t) / h);
    const double expected = std::sqrt(h0 * h0 - 2.0 * lambda * u * slide);
    EXPECT_GT(slide, 0.1 * h0);
    EXPECT_NEAR(rig.gap(), expected, 0.03 * (h0 - expected) + 5e-4 * h0) << "lambda " << lambda;
    if (lambda > 0.0) {
      EXPECT_LT(rig.gap(), 0.95 * h0);
    }
  }
}

// The energy books of a remoulding film: two spheres in a compressed film, sliding past each other with
// nothing else on them, turn the cushion's energy and their motion into the dashpots', the drag's and the
// flow's losses; kinetic + stored + dissipated stays what it was, and the flow is counted (without the
// flow's work the books would miss what the cushion lets go).
TEST(FilmMastic, RemouldingKeepsTheEnergyBooks) {
  dem::MasticDef x = film(1e5, 10.0);
  x.film_remoulding = 10.0;
  Pair rig(x, 0.6 * kGap, 1e-7, 1e-5, 0.0, Vec3(0.0, 0.02, 0.0));
  const auto books = [&] {
    const dem::EnergyReport e = rig.world.energy();
    return e.total() + e.dissipated_damping + e.dissipated_friction;
  };
  rig.world.step();
  const double start = books();
  const double stored = rig.world.energy().mastic_elastic;
  while (rig.world.time() < 0.02) rig.world.step();
  EXPECT_LT(rig.world.energy().mastic_elastic, 0.5 * stored);  // the film flowed
  EXPECT_NEAR(books(), start, 1e-3 * start);
}

// setMastic between steps: a film thickened past the spheres' gap bonds them at the next step, with the
// cushion's force E_f R* (gap - g); the bond forms although the pair was outside the old search reach.
TEST(FilmMastic, SetMasticThickensTheFilmBetweenSteps) {
  const double modulus = 1e6, reff = 0.5 * kR, g = 3e-4;
  Pair rig(film(modulus, 1e6, 2e-4), g, 1e-6, 1e9);  // viscous: the cushion holds over a step
  EXPECT_EQ(rig.world.step().mastic_bonds, 0);
  EXPECT_EQ(rig.world.force(0).norm(), 0.0);
  rig.world.setMastic(0, film(modulus, 1e6, 5e-4));
  EXPECT_EQ(rig.world.material(0).mastic.gap, 5e-4);
  EXPECT_EQ(rig.world.step().mastic_bonds, 1);
  EXPECT_NEAR(rig.world.force(0).x(), -modulus * reff * (5e-4 - g), 1e-6 * modulus * reff * 2e-4);
  // Another model, or a min_gap not below the gap, is refused with the material named.
  dem::MasticDef other = linear();
  EXPECT_THROW(rig.world.setMastic(0, other), dem::Error);
  dem::MasticDef thin = film(modulus, 1e6, 5e-4);
  thin.min_gap = 6e-4;
  try {
    rig.world.setMastic(0, thin);
    ADD_FAILURE() << "min_gap above the gap accepted";
  } catch (const dem::Error& e) {
    EXPECT_NE(std::string(e.what()).find("min_gap"), std::string::npos) << e.what();
  }
}

// The fines' friction in a film squeezed by F_n: a shear load below mu_f F_n is held by the shear spring
// (k_s = E_f R* / 2 where that exceeds mu_f F_n / min_gap); above it the film slips and slides at the viscous
// drag's speed under what the friction leaves, (F_s - mu_f F_n) / c_s. The loads stay along x and y while the
// line of centres tilts by the shift over the centre distance d, so the normal load adds F_n shift / d to the
// shear: shift = F_s / (k_s - F_n / d).
TEST(FilmMastic, FrictionHoldsBelowTheLimitAndSlidesAbove) {
  const double reff = 0.5 * kR, dt = 1e-7, mu = 0.5, fn = 1e-3;
  auto rig_for = [&](double modulus, double eta, double fs, double* h) {
    dem::MasticDef x = film(modulus, eta);
    x.film_friction = mu;
    *h = kGap - fn / (modulus * reff);
    auto rig = std::make_unique<Pair>(x, *h, dt, 1e-6);  // the drag's cap (m_s / (10 dt)) stays off
    rig->world.setExternalLoad(0, Vec3(fn, -fs, 0), Vec3::Zero());
    rig->world.setExternalLoad(1, Vec3(-fn, fs, 0), Vec3::Zero());
    return rig;
  };
  {
    // Stiff and viscous: c_s / k_s = 0.08 ms, well inside the 1 ms.
    const double modulus = 1e7, fs = 0.4 * mu * fn;
    double h = 0.0;
    auto rig = rig_for(modulus, 20.0, fs, &h);
    while (rig->world.time() < 1e-3) rig->world.step();
    const double shift = rig->world.position(1).y() - rig->world.position(0).y();
    const double expected = fs / (0.5 * modulus * reff - fn / (2.0 * kR + rig->gap()));
    EXPECT_NEAR(shift, expected, 0.01 * expected);
    EXPECT_LT(std::abs(rig->world.velocity(1).y() - rig->world.velocity(0).y()), 1e-2 * expected / 1e-3);
  }
  {
    const double modulus = 1e6, eta = 2.0, fs = 2.0 * mu * fn;
    double h = 0.0;
    auto rig = rig_for(modulus, eta, fs, &h);
    EXPECT_GT(h, 0.0);
    while (rig->world.time() < 5e-4) rig->world.step();
    const double now = rig->gap();
    const double cs = 6.0 * M_PI * eta * reff * ((8.0 / 15.0) * std::log(reff / now) + 0.9588);
    const Vec3 d = (rig->world.position(1) - rig->world.position(0)).normalized();
    const Vec3 v = rig->world.velocity(1) - rig->world.velocity(0);
    EXPECT_NEAR((v - v.dot(d) * d).norm(), (fs - mu * fn) / cs, 0.03 * (fs - mu * fn) / cs);
  }
  {
    // A soft cushion (k = 50 N/m): the friction still mobilises within min_gap, k_s = mu_f F_n / min_gap
    // (twice half the cushion's stiffness here), not over the cushion's compression.
    const double modulus = 1e5, min_gap = 1e-5, fs = 0.4 * mu * fn, ks = mu * fn / min_gap;
    dem::MasticDef x = film(modulus, 20.0);
    x.film_friction = mu;
    x.min_gap = min_gap;
    const double h = kGap - fn / (modulus * reff);
    Pair rig(x, h, 1e-6, 1e-4);
    rig.world.setExternalLoad(0, Vec3(fn, -fs, 0), Vec3::Zero());
    rig.world.setExternalLoad(1, Vec3(-fn, fs, 0), Vec3::Zero());
    while (rig.world.time() < 0.25) rig.world.step();
    const double shift = rig.world.position(1).y() - rig.world.position(0).y();
    const double expected = fs / (ks - fn / (2.0 * kR + rig.gap()));
    EXPECT_NEAR(shift, expected, 0.01 * expected);
  }
}

namespace {

/// A small spinning stone (one sphere of 1.5 mm) caged by six copies of `cage` (mass 1e3 kg: they stay put)
/// at `distance` from it along the axes, all of one material with the given film.
dem::World cagedStone(const dem::MasticDef& mastic, dem::ClumpShapeDef cage, double distance) {
  dem::WorldDef def;
  def.gravity = Vec3::Zero();
  def.time_step = 1e-6;
  dem::World world(def);
  dem::MaterialDef m;
  m.normal_stiffness = 1e5;
  m.tangential_stiffness = 5e4;
  m.mastic = mastic;
  world.addMaterial(m);
  dem::ClumpShapeDef small;
  small.spheres.push_back({Vec3::Zero(), 1.5e-3});
  cage.mass = 1e3;
  cage.inertia = dem::Mat3::Identity() * 1e3;
  const dem::ShapeId s = world.addShape(small), l = world.addShape(cage);
  dem::ClumpDef c;
  c.shape = s;
  c.velocity = Vec3(0.05, -0.03, 0.02);
  c.angular_velocity = Vec3(40.0, 10.0, -25.0);
  world.addClump(c);
  c.shape = l;
  c.velocity = Vec3::Zero();
  c.angular_velocity = Vec3::Zero();
  for (int axis = 0; axis < 3; ++axis)
    for (const double sign : {-1.0, 1.0}) {
      c.position = Vec3::Zero();
      c.position[axis] = sign * distance;
      world.addClump(c);
    }
  return world;
}

}  // namespace

// The hard case for an explicit dashpot: a small stone held in films on all six sides by large ones, with a
// viscosity whose drag would be some 10^3 times the small stone's mass per step. Capped, the drag damps the
// stone's spin and rattle instead of overshooting: the mechanical energy only falls, and the motion dies.
TEST(FilmMastic, StiffDragOnEverySideStaysStable) {
  dem::ClumpShapeDef large;
  large.spheres.push_back({Vec3::Zero(), 3e-3});
  // The films just touch (next to nothing stored at the start): surface gap 0.2 mm; the large stones stand
  // 0.65 mm apart, beyond each other's film.
  dem::World world = cagedStone(film(1e6, 1e5, 2.1e-4), large, 1.5e-3 + 3e-3 + 2e-4);
  double last = INFINITY;
  for (int k = 0; k < 20; ++k) {
    world.advance(500);
    const dem::EnergyReport e = world.energy();
    const double mechanical = e.total();  // kinetic and the films' springs
    ASSERT_TRUE(std::isfinite(mechanical));
    EXPECT_LE(mechanical, last * (1.0 + 1e-9) + 1e-18) << "after " << (k + 1) * 500 << " steps";
    last = mechanical;
  }
  EXPECT_EQ(world.step().mastic_bonds, 6);
  const dem::EnergyReport e = world.energy();
  EXPECT_LT(e.kinetic_translational + e.kinetic_rotational, 1e-3 * 0.5 * world.mass(0) * 0.05 * 0.05);
}

// The harder case: a film as thick as the stones joins a small stone to the near member spheres of six
// eight-sphere clumps around it (24 sphere pairs in reach, more listed), with a cushion and a viscosity far
// stiffer than one step holds. Each pair's constants are capped by the small stone's share of its mass (its
// mass over the pairs it is listed in), so the films together stay stable and the overdamped stone comes to
// rest; capped by its whole mass instead, the pairs add up past the step and its energy grows without bound.
TEST(FilmMastic, ThickFilmsOnManySpheresStayStable) {
  dem::ClumpShapeDef block;
  for (const double x : {-7.5e-4, 7.5e-4})
    for (const double y : {-7.5e-4, 7.5e-4})
      for (const double z : {-7.5e-4, 7.5e-4}) block.spheres.push_back({Vec3(x, y, z), 1.5e-3});
  // The near spheres' surfaces 1.75 mm from the small stone's, inside the 3 mm film.
  dem::World world = cagedStone(film(1e9, 1e5, 3e-3), block, 5.5e-3);
  auto kinetic = [&] {
    const double m = world.mass(0), r = 1.5e-3;  // a solid sphere: I = 2/5 m r^2
    return 0.5 * m * world.velocity(0).squaredNorm() +
           0.2 * m * r * r * world.angularVelocity(0).squaredNorm();
  };
  const double first = kinetic();
  for (int k = 0; k < 20; ++k) {
    world.advance(500);
    ASSERT_TRUE(std::isfinite(kinetic()));
    ASSERT_LE(kinetic(), first) << "after " << (k + 1) * 500 << " steps";
  }
  EXPECT_LT(kinetic(), 1e-3 * first);
  EXPECT_LT(world.position(0).norm(), 1e-3);  // still in its cage
}

// A film as thick as the stones (1.5 mm on spheres of 1-1.8 mm) bounds its constants by the sphere pairs
// within its reach at each step, not by the neighbour lists: the trajectory is the same bits with another
// skin, on two threads, and across a checkpoint.
TEST(FilmMastic, ThickFilmsGiveTheSameBitsWithAnySkinThreadsAndRestart) {
  auto box = [](int threads, double skin) {
    clumpkit::test::BoxSceneOptions o;
    o.clumps = 80;
    o.time_step = 5e-6;
    o.threads = threads;
    o.skin = skin;
    o.mastic = film(5e6, 1e3, 1.5e-3);
    o.mastic.film_friction = 0.5;
    o.mastic.min_gap = 7.5e-5;
    return clumpkit::test::makeBoxScene(o);
  };
  const int n = 300;
  dem::World straight = box(1, 0.3e-3);
  int bonds = 0;
  for (int s = 0; s < 2 * n; ++s) bonds = straight.step().mastic_bonds;
  EXPECT_GT(bonds, 40);
  dem::World other = box(2, 0.0);  // the automatic skin, rebuilt on another schedule
  for (int s = 0; s < 2 * n; ++s) other.step();
  EXPECT_EQ(clumpkit::test::stateHash(straight), clumpkit::test::stateHash(other));
  dem::World first = box(1, 0.3e-3);
  for (int s = 0; s < n; ++s) first.step();
  std::stringstream buffer;
  first.saveCheckpoint(buffer);
  dem::World resumed = box(1, 0.3e-3);
  resumed.loadCheckpoint(buffer);
  for (int s = 0; s < n; ++s) resumed.step();
  EXPECT_EQ(clumpkit::test::stateHash(straight), clumpkit::test::stateHash(resumed));
  EXPECT_EQ(straight.energy().mastic_dissipated, resumed.energy().mastic_dissipated);
}
