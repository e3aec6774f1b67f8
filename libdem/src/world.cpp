// SPDX-License-Identifier: BSD-3-Clause
// dem::World: scene set-up, validation and the step pipeline.
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <sstream>

#ifdef __linux__
#include <sched.h>
#include <unistd.h>
#endif

#include "contact_models.hpp"
#include "world_impl.hpp"

namespace clumpkit::dem {
namespace {

bool finite(const Vec3& v) { return std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z()); }
bool finite(const Mat3& m) { return m.allFinite(); }

std::string label(const std::string& kind, int index, const std::string& name) {
  std::ostringstream os;
  os << kind << " " << index;
  if (!name.empty()) os << " '" << name << "'";
  return os.str();
}

/// Moments below this fraction of the largest are treated as zero (LAMMPS does the same).
constexpr double kDegenerateMoment = 1e-7;

using Clock = std::chrono::steady_clock;
double seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

}  // namespace

World::World(const WorldDef& def) : impl_(std::make_unique<Impl>()) {
  if (!finite(def.gravity)) throw Error("world: gravity must be finite");
  if (!std::isfinite(def.time_step)) throw Error("world: time_step must be finite");
  if (!(def.time_step_safety > 0.0 && def.time_step_safety <= 1.0))
    throw Error("world: time_step_safety must be in (0, 1]");
  if (!std::isfinite(def.verlet_skin)) throw Error("world: verlet_skin must be finite");
  if (!(def.max_overlap_ratio > 0.0)) throw Error("world: max_overlap_ratio must be > 0");
  if (def.threads < 1) throw Error("world: threads must be >= 1");
  impl_->def = def;
  impl_->threads = def.threads;
}
World::~World() = default;
World::World(World&&) noexcept = default;
World& World::operator=(World&&) noexcept = default;

namespace {

/// Throws Error naming `what` when a mastic's constants are out of range, or when its model is not the one
/// every other material (but `self`) uses.
void validateMastic(const World::Impl& m, const MasticDef& x, const std::string& what, int self) {
  if (x.model == MasticModel::None) return;
  auto mastic = [&](double v, const char* key, bool allow_zero) {
    if (!std::isfinite(v) || !(allow_zero ? v >= 0.0 : v > 0.0))
      throw Error(what + ": mastic." + key + (allow_zero ? " must be >= 0" : " must be > 0"));
  };
  mastic(x.gap, "gap", false);
  if (x.model == MasticModel::Linear) {
    mastic(x.normal_stiffness, "normal_stiffness", false);
    mastic(x.shear_stiffness, "shear_stiffness", true);
    mastic(x.normal_damping, "normal_damping", true);
    mastic(x.shear_damping, "shear_damping", true);
  } else if (x.model == MasticModel::Burgers) {
    mastic(x.kn_maxwell, "kn_maxwell", false);
    mastic(x.cn_maxwell, "cn_maxwell", false);
    mastic(x.kn_kelvin, "kn_kelvin", false);
    mastic(x.cn_kelvin, "cn_kelvin", false);
    mastic(x.ks_maxwell, "ks_maxwell", false);
    mastic(x.cs_maxwell, "cs_maxwell", false);
    mastic(x.ks_kelvin, "ks_kelvin", false);
    mastic(x.cs_kelvin, "cs_kelvin", false);
  } else {
    mastic(x.film_modulus, "film_modulus", false);
    mastic(x.film_viscosity, "film_viscosity", true);
    mastic(x.min_gap, "min_gap", false);
    mastic(x.film_friction, "film_friction", true);
    mastic(x.film_remoulding, "film_remoulding", true);
    if (!(x.film_drainage > 0.0 && x.film_drainage <= 1.0))
      throw Error(what + ": mastic.film_drainage must be in (0, 1]");
    if (!(x.min_gap < x.gap)) throw Error(what + ": mastic.min_gap must be below mastic.gap");
  }
  for (size_t k = 0; k < m.materials.size(); ++k) {
    if (static_cast<int>(k) == self) continue;
    const MasticModel other = m.materials[k].mastic.model;
    if (other != MasticModel::None && other != x.model)
      throw Error(what + ": mastic model differs from material " + std::to_string(k) +
                  "'s; one scene uses one mastic model");
  }
}

}  // namespace

MaterialId World::addMaterial(const MaterialDef& def) {
  auto& m = *impl_;
  const std::string what = label("material", static_cast<int>(m.materials.size()), def.name);
  auto positive = [&](double v, const char* key) {
    if (!(v > 0.0) || !std::isfinite(v)) throw Error(what + ": " + key + " must be > 0");
  };
  auto nonNegative = [&](double v, const char* key) {
    if (!(v >= 0.0) || !std::isfinite(v)) throw Error(what + ": " + key + " must be >= 0");
  };
  positive(def.density, "density");
  if (def.contact == ContactLaw::Linear) {
    positive(def.normal_stiffness, "normal_stiffness");
    nonNegative(def.tangential_stiffness, "tangential_stiffness");
  } else {
    positive(def.youngs_modulus, "youngs_modulus");
    if (!(def.poisson_ratio > -1.0 && def.poisson_ratio < 0.5))
      throw Error(what + ": poisson_ratio must be in (-1, 0.5)");
  }
  nonNegative(def.friction, "friction");
  if (!(def.restitution > 0.0 && def.restitution <= 1.0))
    throw Error(what + ": restitution must be in (0, 1]");
  nonNegative(def.rolling_friction, "rolling_friction");
  if (!(def.local_damping >= 0.0 && def.local_damping < 1.0))
    throw Error(what + ": local_damping must be in [0, 1)");
  if (!m.materials.empty() && m.materials.front().contact != def.contact)
    throw Error(what + ": contact law differs from material 0; one scene uses one contact law");
  validateMastic(m, def.mastic, what, -1);
  m.materials.push_back(def);
  m.prepared = false;
  return static_cast<MaterialId>(m.materials.size() - 1);
}

ShapeId World::addShape(const ClumpShapeDef& def) {
  auto& m = *impl_;
  const std::string what = label("shape", static_cast<int>(m.shapes.size()), def.name);
  if (def.spheres.empty()) throw Error(what + ": spheres is empty");
  for (size_t i = 0; i < def.spheres.size(); ++i) {
    const auto& s = def.spheres[i];
    if (!finite(s.center)) throw Error(what + ": spheres[" + std::to_string(i) + "].center is not finite");
    if (!(s.radius > 0.0) || !std::isfinite(s.radius))
      throw Error(what + ": spheres[" + std::to_string(i) + "].radius must be > 0");
  }
  ShapeData shape;
  shape.name = def.name;
  Mat3 inertia;  // template frame, about the centroid (per density unless absolute)
  if (def.mass > 0.0) {
    if (!std::isfinite(def.mass)) throw Error(what + ": mass must be finite");
    if (!finite(def.inertia) || !finite(def.centroid))
      throw Error(what + ": inertia/centroid must be finite");
    if (def.inertia.isZero(0.0)) throw Error(what + ": mass is given, so inertia must be given too");
    shape.absolute = true;
    shape.mass = def.mass;
    shape.centroid_template = def.centroid;
    inertia = def.inertia;
    shape.volume = def.volume > 0.0 ? def.volume : unionMassProperties(def.spheres).volume;
  } else if (def.volume > 0.0) {
    if (!finite(def.inertia_per_density) || !finite(def.centroid))
      throw Error(what + ": inertia_per_density/centroid must be finite");
    if (def.inertia_per_density.isZero(0.0))
      throw Error(what + ": volume is given, so inertia_per_density must be given too");
    shape.volume = def.volume;
    shape.centroid_template = def.centroid;
    inertia = def.inertia_per_density;
  } else {
    const UnionMass u = unionMassProperties(def.spheres);
    shape.volume = u.volume;
    shape.centroid_template = u.centroid;
    inertia = u.inertia;
  }
  if ((inertia - inertia.transpose()).norm() > 1e-9 * inertia.norm())
    throw Error(what + ": inertia is not symmetric");
  inertia = 0.5 * (inertia + inertia.transpose());
  Eigen::SelfAdjointEigenSolver<Mat3> eig(inertia);
  Vec3 moments = eig.eigenvalues();  // ascending
  Mat3 axes = eig.eigenvectors();
  const double imax = moments.maxCoeff();
  if (!(imax > 0.0)) throw Error(what + ": inertia has no positive principal moment");
  if (moments.minCoeff() < -1e-9 * imax) throw Error(what + ": inertia is not positive semi-definite");
  moments = moments.cwiseMax(0.0);
  if (moments(2) - moments(0) <= 1e-12 * imax) {
    axes.setIdentity();  // spherical inertia: any frame is principal, keep the template's
    moments.setConstant(moments.mean());
  }
  if (axes.determinant() < 0.0) axes.col(2) = -axes.col(2);
  shape.principal_to_template = Quat(axes).normalized();
  if (shape.absolute)
    shape.moments = moments;
  else
    shape.moments_per_density = moments;
  shape.first = static_cast<int>(m.shape_body.size());
  shape.count = static_cast<int>(def.spheres.size());
  const Mat3 to_body = axes.transpose();
  for (const auto& s : def.spheres) {
    const Vec3 b = to_body * (s.center - shape.centroid_template);
    m.shape_body.push_back(b);
    m.shape_radius.push_back(s.radius);
    shape.max_offset = std::max(shape.max_offset, b.norm());
  }
  m.shapes.push_back(shape);
  return static_cast<ShapeId>(m.shapes.size() - 1);
}

double World::Impl::clumpMassOf(int shape_id, int material_id, Vec3* principal) const {
  const ShapeData& s = shapes[static_cast<size_t>(shape_id)];
  if (s.absolute) {
    *principal = s.moments;
    return s.mass;
  }
  const double rho = materials[static_cast<size_t>(material_id)].density;
  *principal = rho * s.moments_per_density;
  return rho * s.volume;
}

ClumpId World::addClump(const ClumpDef& def) {
  auto& m = *impl_;
  const std::string what = "clump " + std::to_string(m.pos.size());
  if (def.shape < 0 || def.shape >= static_cast<int>(m.shapes.size()))
    throw Error(what + ": shape " + std::to_string(def.shape) + " does not exist");
  if (def.material < 0 || def.material >= static_cast<int>(m.materials.size()))
    throw Error(what + ": material " + std::to_string(def.material) + " does not exist");
  if (!finite(def.position)) throw Error(what + ": position is not finite");
  if (!finite(def.velocity)) throw Error(what + ": velocity is not finite");
  if (!finite(def.angular_velocity)) throw Error(what + ": angular_velocity is not finite");
  const double qn = def.orientation.norm();
  if (!(qn > 1e-12) || !std::isfinite(qn)) throw Error(what + ": orientation must be a non-zero quaternion");

  const ShapeData& shape = m.shapes[static_cast<size_t>(def.shape)];
  Vec3 principal;
  const double mass = m.clumpMassOf(def.shape, def.material, &principal);
  const double imax = principal.maxCoeff();
  Vec3 inv;
  for (int k = 0; k < 3; ++k) inv(k) = principal(k) > kDegenerateMoment * imax ? 1.0 / principal(k) : 0.0;
  const Quat q = (def.orientation.normalized() * shape.principal_to_template).normalized();
  const Mat3 rot = q.toRotationMatrix();
  Vec3 body_l = principal.cwiseProduct(rot.transpose() * def.angular_velocity);
  for (int k = 0; k < 3; ++k)
    if (inv(k) == 0.0) body_l(k) = 0.0;

  m.pos.push_back(def.position);
  m.vel.push_back(def.velocity);
  m.ang_mom.push_back(rot * body_l);
  m.omega.push_back(rot * inv.cwiseProduct(body_l));
  m.force.push_back(Vec3::Zero());
  m.torque.push_back(Vec3::Zero());
  m.orient.push_back(q);
  m.mass.push_back(mass);
  m.inv_mass.push_back(1.0 / mass);
  m.moments.push_back(principal);
  m.inv_moments.push_back(inv);
  // An isotropic body (axis 0) or a linear rotor (one dropped moment, the other two equal; the axis of
  // either equal moment) turns rigidly about L, which for the rotor is normal to its axis: an exact drift.
  // Any other clump takes the NO_SQUISH splitting (-1).
  int axis = principal(2) - principal(0) <= 1e-12 * imax ? 0 : -1;
  if (axis < 0 && (inv(0) == 0.0) + (inv(1) == 0.0) + (inv(2) == 0.0) == 1) {
    int b = -1;
    for (int k = 0; k < 3; ++k)
      if (inv(k) != 0.0) (axis < 0 ? axis : b) = k;
    if (!(std::abs(principal(axis) - principal(b)) <= 1e-12 * imax)) axis = -1;
  }
  m.rigid_axis.push_back(static_cast<std::int8_t>(axis));
  m.clump_shape.push_back(def.shape);
  m.clump_material.push_back(def.material);
  m.clump_first.push_back(static_cast<int>(m.sph_rad.size()));
  m.ref_pos.push_back(def.position);
  m.ref_angle.push_back(0.0);
  const ClumpId id = static_cast<ClumpId>(m.pos.size() - 1);
  for (int k = 0; k < shape.count; ++k) {
    const Vec3 off = rot * m.shape_body[static_cast<size_t>(shape.first + k)];
    m.sph_pos.push_back(def.position + off);
    m.sph_rad.push_back(m.shape_radius[static_cast<size_t>(shape.first + k)]);
    m.sph_clump.push_back(id);
  }
  if (!m.clump_id.empty()) {  // sorted before: the new clump takes the next slot, as its id
    m.clump_id.push_back(id);
    m.clump_slot.push_back(id);
    for (int k = 0; k < shape.count; ++k) {
      const int s = m.numSpheres() - shape.count + k;
      m.sphere_id.push_back(s);
      m.sphere_slot.push_back(s);
    }
  }
  m.prepared = false;
  return id;
}

WallId World::addWall(const WallDef& def) {
  auto& m = *impl_;
  const std::string what = "wall " + std::to_string(m.walls.size());
  if (def.material < 0 || def.material >= static_cast<int>(m.materials.size()))
    throw Error(what + ": material " + std::to_string(def.material) + " does not exist");
  if (!finite(def.point) || !finite(def.normal) || !finite(def.velocity) || !finite(def.angular_velocity))
    throw Error(what + ": point, normal, velocity and angular_velocity must be finite");
  if (!(def.normal.norm() > 1e-12)) throw Error(what + ": normal (or axis) must be non-zero");
  if (def.type != WallType::Plane && !(def.radius > 0.0 && std::isfinite(def.radius)))
    throw Error(what + ": radius must be > 0 for a disk or cylinder");
  if (def.motion == WallMotion::Prescribed && !def.pose)
    throw Error(what + ": a prescribed motion needs a pose");
  if (def.motion == WallMotion::Servo) {
    if (!(def.servo_gain > 0.0 && def.servo_gain < 1.0)) throw Error(what + ": servo_gain must be in (0, 1)");
    if (!(def.servo_max_speed > 0.0)) throw Error(what + ": servo_max_speed must be > 0");
    if (!std::isfinite(def.servo_target_force)) throw Error(what + ": servo_target_force must be finite");
  }
  WallState w;
  w.def = def;
  w.def.normal = def.normal.normalized();
  w.point = def.point;
  w.normal = w.def.normal;
  w.velocity = def.motion == WallMotion::Velocity ? def.velocity : Vec3::Zero();
  w.angular_velocity = def.motion == WallMotion::Rotation ? def.angular_velocity : Vec3::Zero();
  m.walls.push_back(w);
  m.wall_contacts.push_back(0);
  m.wall_kn.push_back(0.0);
  m.wall_spring.push_back(0.0);
  m.prepared = false;
  return static_cast<WallId>(m.walls.size() - 1);
}

bool bindThreads(int threads) {
#ifdef __linux__
  // Any OpenMP or runtime affinity setting, OMP_PROC_BIND=false included, is the user's choice.
  for (const char* name : {"OMP_PROC_BIND", "OMP_PLACES", "GOMP_CPU_AFFINITY", "KMP_AFFINITY"})
    if (std::getenv(name)) return false;
  // The CPUs the process could use before the first binding (the main thread's mask, whichever thread
  // calls first).
  static const cpu_set_t allowed = [] {
    cpu_set_t set;
    CPU_ZERO(&set);
    if (sched_getaffinity(getpid(), sizeof set, &set) != 0) CPU_ZERO(&set);
    return set;
  }();
  if (CPU_COUNT(&allowed) == 0) return false;
  // The calling thread gets every CPU back first, so a declined call leaves no earlier binding behind
  // and new OpenMP workers do not inherit a one-CPU mask.
  sched_setaffinity(0, sizeof allowed, &allowed);
  if (threads <= 1 || CPU_COUNT(&allowed) < threads) return false;
  std::vector<int> cpus;
  for (int c = 0; c < CPU_SETSIZE; ++c)
    if (CPU_ISSET(c, &allowed)) cpus.push_back(c);
  int bound = 0;
#pragma omp parallel num_threads(threads) reduction(+ : bound)
  {
    if (omp_get_num_threads() == threads) {
      cpu_set_t one;
      CPU_ZERO(&one);
      CPU_SET(cpus[static_cast<size_t>(omp_get_thread_num())], &one);
      bound += sched_setaffinity(0, sizeof one, &one) == 0 ? 1 : 0;
    }
  }
  if (bound != threads) {
#pragma omp parallel num_threads(threads)
    sched_setaffinity(0, sizeof allowed, &allowed);
  }
  return bound == threads;
#else
  (void)threads;
  return false;
#endif
}

void ThreadSplit::plan(int units, int threads) {
  const auto nt = static_cast<size_t>(threads);
  if (share_.size() != nt) share_.assign(nt, 1.0 / threads);
  units_ = units;
  bounds_.assign(nt + 1, 0);
  busy_.assign(nt, Busy{});
  double acc = 0.0;
  for (size_t t = 0; t + 1 < nt; ++t) {
    acc += share_[t];
    bounds_[t + 1] = std::clamp(static_cast<int>(std::lround(acc * units)), bounds_[t], units);
  }
  bounds_[nt] = units;
}

void ThreadSplit::learn() {
  // The new shares follow each thread's rate (units per second) since the last call, smoothed over about
  // five steps so that one preempted range does not swing the split. A floor keeps every thread in work,
  // so its rate stays measured.
  const size_t nt = share_.size();
  if (nt < 2 || units_ < 0) return;
  double total_rate = 0.0;
  bool measured = true;
  for (size_t t = 0; t < nt; ++t) {
    const int items = bounds_[t + 1] - bounds_[t];
    measured = measured && items > 0 && busy_[t].seconds > 0.0;
    if (measured) total_rate += items / busy_[t].seconds;
  }
  if (measured) {
    const double floor = 0.05 / static_cast<double>(nt);
    double sum = 0.0;
    for (size_t t = 0; t < nt; ++t) {
      const double target = (bounds_[t + 1] - bounds_[t]) / busy_[t].seconds / total_rate;
      share_[t] = std::max(floor, 0.8 * share_[t] + 0.2 * target);
      sum += share_[t];
    }
    for (double& x : share_) x /= sum;
  }
  plan(units_, static_cast<int>(nt));
}

// Mixes material pairs, picks the skin and the time step, and evaluates the forces at t = 0 so that the
// first half kick uses them (velocity-Verlet form of the leapfrog).
void World::Impl::mixMaterials() {
  const size_t nm = materials.size();
  pair_params.assign(nm * nm, PairParams{});
  any_friction = any_rolling = any_damping = any_local_damping = any_mastic = any_film = false;
  mastic_range = 0.0;
  any_hertz = !materials.empty() && materials.front().contact == ContactLaw::Hertz;
  for (size_t a = 0; a < nm; ++a) {
    const auto& ma = materials[a];
    any_local_damping |= ma.local_damping > 0.0;
    for (size_t b = 0; b < nm; ++b) {
      const auto& mb = materials[b];
      PairParams p;
      p.kn = harmonicMean(ma.normal_stiffness, mb.normal_stiffness);
      p.kt = harmonicMean(ma.tangential_stiffness, mb.tangential_stiffness);
      const double ga = ma.youngs_modulus / (2.0 * (1.0 + ma.poisson_ratio));
      const double gb = mb.youngs_modulus / (2.0 * (1.0 + mb.poisson_ratio));
      p.e_star = 1.0 / ((1.0 - ma.poisson_ratio * ma.poisson_ratio) / ma.youngs_modulus +
                        (1.0 - mb.poisson_ratio * mb.poisson_ratio) / mb.youngs_modulus);
      p.g_star = 1.0 / ((2.0 - ma.poisson_ratio) / ga + (2.0 - mb.poisson_ratio) / gb);
      p.friction = std::min(ma.friction, mb.friction);
      p.zeta = dampingRatio(std::min(ma.restitution, mb.restitution));
      if (any_hertz)
        HertzLaw::setDampingConstants(p);
      else
        LinearLaw::setDampingConstants(p);
      p.rolling = std::min(ma.rolling_friction, mb.rolling_friction);
      if (!any_hertz && p.kt <= 0.0) p.friction = 0.0;
      any_friction |= p.friction > 0.0;
      any_rolling |= p.rolling > 0.0;
      any_damping |= p.zeta > 0.0;
      if (masticBonds(ma, mb)) {
        const MasticDef &x = ma.mastic, &y = mb.mastic;
        p.mastic = x.model;
        p.mastic_gap = 0.5 * (x.gap + y.gap);
        p.mkn = harmonicMean(x.normal_stiffness, y.normal_stiffness);
        p.mks = harmonicMean(x.shear_stiffness, y.shear_stiffness);
        p.mcn = harmonicMean(x.normal_damping, y.normal_damping);
        p.mcs = harmonicMean(x.shear_damping, y.shear_damping);
        p.burgers_n.km = harmonicMean(x.kn_maxwell, y.kn_maxwell);
        p.burgers_n.cm = harmonicMean(x.cn_maxwell, y.cn_maxwell);
        p.burgers_n.kk = harmonicMean(x.kn_kelvin, y.kn_kelvin);
        p.burgers_n.ck = harmonicMean(x.cn_kelvin, y.cn_kelvin);
        p.burgers_s.km = harmonicMean(x.ks_maxwell, y.ks_maxwell);
        p.burgers_s.cm = harmonicMean(x.cs_maxwell, y.cs_maxwell);
        p.burgers_s.kk = harmonicMean(x.ks_kelvin, y.ks_kelvin);
        p.burgers_s.ck = harmonicMean(x.cs_kelvin, y.cs_kelvin);
        p.film_modulus = harmonicMean(x.film_modulus, y.film_modulus);
        p.film_viscosity = harmonicMean(x.film_viscosity, y.film_viscosity);
        p.film_min_gap = 0.5 * (x.min_gap + y.min_gap);
        p.film_friction = std::min(x.film_friction, y.film_friction);
        p.film_drainage = std::min(x.film_drainage, y.film_drainage);
        p.film_remoulding = std::min(x.film_remoulding, y.film_remoulding);
        any_mastic = true;
        any_film = any_film || p.mastic == MasticModel::Film;
        mastic_range = std::max(mastic_range, p.mastic_gap);
      }
      pair_params[a * nm + b] = p;
    }
  }
}

void World::Impl::prepare() {
  mixMaterials();
  min_radius = sph_rad.empty() ? 0.0 : *std::min_element(sph_rad.begin(), sph_rad.end());
  max_radius = sph_rad.empty() ? 0.0 : *std::max_element(sph_rad.begin(), sph_rad.end());
  auto_skin = !(def.verlet_skin > 0.0);
  skin = auto_skin ? kAutoSkinStart * min_radius : def.verlet_skin;
  resolveTimeStep();
  updateMasticCoefficients();
  time = static_cast<double>(step) * dt;
  // A fresh start's lists and first half kick take the walls' prescribed poses at t = 0; a checkpoint holds
  // the poses it was saved with.
  if (step == 0) prescribeWalls(time);
  const size_t np = pair_i.size(), nw = wpair_s.size();
  if (any_friction) {
    pair_shear.resize(np, Vec3::Zero());
    wpair_shear.resize(nw, Vec3::Zero());
  }
  if (any_rolling) {
    pair_roll.resize(np, Vec3::Zero());
    wpair_roll.resize(nw, Vec3::Zero());
  }
  if (any_mastic) {
    pair_mastic.resize(np);
    pair_live.resize(np, 0);
  }
  if (!ext_force.empty()) {
    ext_force.resize(pos.size(), Vec3::Zero());
    ext_torque.resize(pos.size(), Vec3::Zero());
  }
  // Clumps are added one by one, so these arrays grew by doubling: give back the spare capacity.
  auto shrink = [](auto&... v) { (v.shrink_to_fit(), ...); };
  shrink(pos, vel, ang_mom, omega, force, torque, orient, mass, inv_mass, moments, inv_moments, rigid_axis,
         clump_shape, clump_material, clump_first, ref_pos, ref_angle, sph_pos, sph_rad, sph_clump,
         shape_body, shape_radius);
  // Before the first step the order is free (no history depends on it): sort now, from where the clumps
  // start. A checkpoint's order stands.
  if (def.sort_clumps && step == 0 && !order_loaded) {
    reorderClumps(spaceFillingOrder());  // lays the shapes out in the new order too
    sort_pending = false;
  } else {
    layoutShapes();
  }
  prepared = true;
  updateSpheres();
  last_rebuild_step = step;  // a fresh start: the old lists say nothing about the new skin
  rebuildNeighbours();
  // The initial evaluation only provides the forces for the first half kick: it dissipates nothing.
  const double keep_damping = dissipated_damping, keep_friction = dissipated_friction;
  const double keep_mastic = dissipated_mastic;
  // Nor does it age the contact springs or the mastic bonds: their state at t = 0 stays as given, so the
  // first step carries them over one step, not two, and preparing twice at t = 0 is harmless.
  // (Each history is empty when its feature is off, so keeping it costs nothing then.)
  auto keep_bonds = pair_mastic;
  auto keep_shear = pair_shear, keep_wshear = wpair_shear;
  auto keep_roll = pair_roll, keep_wroll = wpair_roll;
  std::vector<double> keep_work;
  for (const auto& w : walls) keep_work.push_back(w.work);
  StepStats unused;
  computeContactForces(unused);
  reduceForces(0.0);
  dissipated_damping = keep_damping;
  dissipated_friction = keep_friction;
  dissipated_mastic = keep_mastic;
  pair_mastic = std::move(keep_bonds);
  pair_shear = std::move(keep_shear);
  wpair_shear = std::move(keep_wshear);
  pair_roll = std::move(keep_roll);
  wpair_roll = std::move(keep_wroll);
  for (size_t w = 0; w < walls.size(); ++w) walls[w].work = keep_work[w];
}

void World::Impl::resolveTimeStep() {
  if (def.time_step > 0.0) {
    dt = def.time_step;
    return;
  }
  const double critical = criticalTimeStep();
  dt = std::isfinite(critical) ? def.time_step_safety * critical : 1e-4;
}

void World::Impl::updateMasticCoefficients() {
  for (auto& p : pair_params)
    if (p.mastic == MasticModel::Burgers) {
      p.burgers_n.update(dt);
      p.burgers_s.update(dt);
    }
}

// The step pipeline. Forces at the start of the step are those of the end of the previous one.
StepStats World::step() { return advance(1); }

StepStats World::advance(int steps) {
  auto& m = *impl_;
  StepStats stats = m.last_stats;
  for (int done = 0; done < steps;) {
    if (!m.prepared) m.prepare();
    if (m.sort_pending) m.runPendingSort();
    // Threads: the steps up to the next rebuild in one parallel region; the step that finds a rebuild due
    // has had its kick and drift there, and goes on below.
    World::Impl::FusedRun fused;
    if (m.threads > 1) {
      fused = m.fusedSteps(steps - done, stats);
      done += fused.ran;
      if (fused.outcome == FusedStep::Done || (fused.ran > 0 && endsAdvance(stats))) break;
    }
    const auto t0 = Clock::now();
    stats = StepStats{};
    // kick (dt/2), drift, member spheres; walls move
    if (fused.outcome == FusedStep::NotRun) m.kickDriftPlace();
    const auto t1 = Clock::now();
    const auto cause =
        fused.outcome == FusedStep::RebuildDue ? fused.cause : m.rebuildCause(m.clumps_past_skin);
    if (cause != World::Impl::RebuildCause::None) {  // broad phase
      m.countRebuild(cause);
      m.rebuildNeighbours();
      stats.rebuilt_neighbours = true;
    }
    const auto t2 = Clock::now();
    m.computeContactForces(stats);  // narrow phase and contact laws
    const auto t3 = Clock::now();
    m.reduceForces(0.5 * m.dt);  // forces per clump, then the second kick (dt/2) in the same pass
    m.finishStep(stats);
    m.times.integrate += fused.drift_seconds + seconds(t0, t1);
    m.times.broad_phase += seconds(t1, t2);
    m.times.contacts += seconds(t2, t3);
    m.times.reduce += seconds(t3, Clock::now());
    ++done;
    if (endsAdvance(stats)) break;
  }
  return stats;
}

void World::Impl::finishStep(StepStats& stats) {
  updateServos();
  split.learn();
  ++step;
  time = static_cast<double>(step) * dt;
  checkFinite(stats);
  stats.step = step;
  if (stats.bad_clump >= 0) stats.bad_clump = idOf(stats.bad_clump);
  stats.excessive_overlap = stats.max_overlap_ratio > def.max_overlap_ratio;
  last_stats = stats;
}

bool SpinBarrier::passive() {
  static const bool is_passive = [] {
    const char* policy = std::getenv("OMP_WAIT_POLICY");
    return policy != nullptr && (std::string(policy) == "passive" || std::string(policy) == "PASSIVE");
  }();
  return is_passive;
}

// With threads, the steps that rebuild no lists run in one parallel region: per step, the kick-drift, the
// contacts and the force sums with the second kick, split among the threads with spinning barriers between
// them (SpinBarrier), and one thread's serial tail (totals, walls, servos, the split's learning). A fork
// and join per step cost 2.3-4.5 us on the 2-core VM, a barrier 0.1-0.4 us (tests/bench/RESULTS.md,
// "2026-12-24"). Each thread takes the same ranges in every stage (ThreadSplit), so the work and its bits
// are those of the stages run one by one.
World::Impl::FusedRun World::Impl::fusedSteps(int max_steps, StepStats& last) {
  FusedRun run;
  if (max_steps <= 0 || !split.begin(numUnits(), threads)) return run;
  const double half = 0.5 * dt;
  int past = 0, bad = 0;
  RebuildCause cause = RebuildCause::None;
  bool go_on = true;
  double t0 = 0.0, t1 = 0.0, t2 = 0.0;
  auto beginStep = [&] {
    t0 = omp_get_wtime();
    startContacts();
    startReduce();
    past = bad = 0;
    // The walls move as in kickDriftPlace, but first: their motion does not depend on the clumps', and so
    // the threads need not wait on one of them to move the walls after the drift.
    moveWalls();
  };
  beginStep();
  SpinBarrier barrier(threads);
#pragma omp parallel num_threads(threads)
  {
    // A smaller team than asked for (runShare then deals the ranges round-robin) waits at OpenMP's barrier.
    const bool full_team = omp_get_num_threads() == threads;
    auto sync = [&] {
      if (full_team) {
        barrier.wait();
      } else {
#pragma omp barrier
      }
    };
    int steps_here = 0;
    for (;;) {
      const int moved = split.runShare([&](UnitSpan units) { return kickDriftUnits(units); });
#pragma omp atomic
      past += moved;
      sync();
      // Every thread reaches the same answer from the same shared state.
      const RebuildCause cause_here = rebuildCause(past);
#pragma omp master
      {
        cause = cause_here;
        t1 = omp_get_wtime();
      }
      if (cause_here != RebuildCause::None) break;
      if (any_film) {
        split.runShare([&](UnitSpan units) {
          countFilmUnits(units);
          return 0;
        });
        sync();
      }
      split.runShare([&](UnitSpan units) {
        contactUnits(units);
        return 0;
      });
      sync();
#pragma omp master
      t2 = omp_get_wtime();
      const int left_bad = split.runShare([&](UnitSpan units) { return reduceKickUnits(units, half); });
#pragma omp atomic
      bad += left_bad;
      sync();
      // After the last step asked for, the others need not wait for the tail: the region's end does.
      const bool last_asked = ++steps_here == max_steps;
#pragma omp master
      {
        StepStats stats;
        finishContacts(stats);
        finishReduce();
        nonfinite_clumps = bad;
        finishStep(stats);
        times.integrate += t1 - t0;
        times.contacts += t2 - t1;
        times.reduce += omp_get_wtime() - t2;
        last = stats;
        ++run.ran;
        go_on = run.ran < max_steps && !endsAdvance(stats);
        if (go_on) beginStep();
      }
      if (last_asked) break;
      sync();
      if (!go_on) break;
    }
  }
  if (cause != RebuildCause::None) {
    run.outcome = FusedStep::RebuildDue;
    run.cause = cause;
    run.drift_seconds = t1 - t0;
  } else {
    run.outcome = FusedStep::Done;
  }
  return run;
}

double World::timeStep() const {
  if (!impl_->prepared) {
    if (impl_->def.time_step > 0.0) return impl_->def.time_step;
    const double critical = stableTimeStep();
    return std::isfinite(critical) ? impl_->def.time_step_safety * critical : 1e-4;
  }
  return impl_->dt;
}

double World::stableTimeStep() const { return impl_->criticalTimeStep(); }
double World::time() const { return impl_->time; }
std::int64_t World::stepCount() const { return impl_->step; }
int World::numClumps() const { return impl_->numClumps(); }
int World::numSpheres() const { return impl_->numSpheres(); }
int World::numWalls() const { return static_cast<int>(impl_->walls.size()); }

namespace {
void checkClump(const World::Impl& m, ClumpId id) {
  if (id < 0 || id >= m.numClumps()) throw Error("clump " + std::to_string(id) + " does not exist");
}
void checkSphere(const World::Impl& m, int s) {
  if (s < 0 || s >= m.numSpheres()) throw Error("sphere " + std::to_string(s) + " does not exist");
}
}  // namespace

Vec3 World::position(ClumpId id) const {
  checkClump(*impl_, id);
  return impl_->pos[static_cast<size_t>(impl_->slotOf(id))];
}
Quat World::orientation(ClumpId id) const {
  checkClump(*impl_, id);
  const auto& m = *impl_;
  const size_t c = static_cast<size_t>(m.slotOf(id));
  const auto& shape = m.shapes[static_cast<size_t>(m.clump_shape[c])];
  return (m.orient[c] * shape.principal_to_template.conjugate()).normalized();
}
Vec3 World::velocity(ClumpId id) const {
  checkClump(*impl_, id);
  return impl_->vel[static_cast<size_t>(impl_->slotOf(id))];
}
Vec3 World::angularVelocity(ClumpId id) const {
  checkClump(*impl_, id);
  const auto& m = *impl_;
  const size_t c = static_cast<size_t>(m.slotOf(id));
  const Mat3 rot = m.orient[c].toRotationMatrix();
  return rot * m.inv_moments[c].cwiseProduct(rot.transpose() * m.ang_mom[c]);
}
Vec3 World::angularMomentum(ClumpId id) const {
  checkClump(*impl_, id);
  return impl_->ang_mom[static_cast<size_t>(impl_->slotOf(id))];
}
double World::mass(ClumpId id) const {
  checkClump(*impl_, id);
  return impl_->mass[static_cast<size_t>(impl_->slotOf(id))];
}
Vec3 World::principalMoments(ClumpId id) const {
  checkClump(*impl_, id);
  return impl_->moments[static_cast<size_t>(impl_->slotOf(id))];
}
Vec3 World::force(ClumpId id) const {
  checkClump(*impl_, id);
  if (!impl_->prepared) const_cast<Impl&>(*impl_).prepare();  // forces at t = 0
  return impl_->force[static_cast<size_t>(impl_->slotOf(id))];
}
Vec3 World::spherePosition(int s) const {
  checkSphere(*impl_, s);
  return impl_->sph_pos[static_cast<size_t>(impl_->sphereSlotOf(s))];
}
double World::sphereRadius(int s) const {
  checkSphere(*impl_, s);
  return impl_->sph_rad[static_cast<size_t>(impl_->sphereSlotOf(s))];
}
ClumpId World::sphereClump(int s) const {
  checkSphere(*impl_, s);
  const auto& m = *impl_;
  return m.idOf(m.sph_clump[static_cast<size_t>(m.sphereSlotOf(s))]);
}

const WallState& World::wall(WallId id) const {
  if (id < 0 || id >= numWalls()) throw Error("wall " + std::to_string(id) + " does not exist");
  return impl_->walls[static_cast<size_t>(id)];
}
WallState& World::wall(WallId id) {
  if (id < 0 || id >= numWalls()) throw Error("wall " + std::to_string(id) + " does not exist");
  return impl_->walls[static_cast<size_t>(id)];
}

void World::prescribeWallMotion(WallId id, WallPoseFunction pose) {
  WallState& w = wall(id);
  if (!pose) throw Error("wall " + std::to_string(id) + ": a prescribed motion needs a pose");
  w.def.motion = WallMotion::Prescribed;
  w.def.pose = std::move(pose);
  if (impl_->prepared && impl_->step == 0) impl_->prepared = false;  // the t = 0 forces take the pose
}

void World::setMastic(MaterialId id, const MasticDef& mastic) {
  auto& m = *impl_;
  if (id < 0 || id >= static_cast<MaterialId>(m.materials.size()))
    throw Error("material " + std::to_string(id) + " does not exist");
  const std::string what = label("material", id, m.materials[static_cast<size_t>(id)].name);
  if (mastic.model != m.materials[static_cast<size_t>(id)].mastic.model)
    throw Error(what + ": setMastic keeps the mastic model; build the world with the other model instead");
  validateMastic(m, mastic, what, id);
  m.materials[static_cast<size_t>(id)].mastic = mastic;
  if (!m.prepared) return;
  // The pair constants and the broad phase's reach change; the bonds' state and the step stay.
  m.mixMaterials();
  m.updateMasticCoefficients();
  m.dirty = true;
}

const MaterialDef& World::material(MaterialId id) const {
  const auto& m = *impl_;
  if (id < 0 || id >= static_cast<MaterialId>(m.materials.size()))
    throw Error("material " + std::to_string(id) + " does not exist");
  return m.materials[static_cast<size_t>(id)];
}

void World::setPose(ClumpId id, const Vec3& position, const Quat& orientation) {
  checkClump(*impl_, id);
  const double qn = orientation.norm();
  if (!finite(position) || !(qn > 1e-12) || !std::isfinite(qn))
    throw Error("clump " + std::to_string(id) + ": pose must be finite with a non-zero quaternion");
  auto& m = *impl_;
  const size_t c = static_cast<size_t>(m.slotOf(id));
  const ShapeData& shape = m.shapes[static_cast<size_t>(m.clump_shape[c])];
  // Keep the body-frame angular momentum: the clump turns with its spin.
  const Mat3 old_rot = m.orient[c].toRotationMatrix();
  const Vec3 body_l = old_rot.transpose() * m.ang_mom[c];
  m.pos[c] = position;
  m.orient[c] = (orientation.normalized() * shape.principal_to_template).normalized();
  const Mat3 rot = m.orient[c].toRotationMatrix();
  m.ang_mom[c] = rot * body_l;
  for (int k = 0; k < shape.count; ++k) {
    const Vec3 off = rot * m.shape_body[static_cast<size_t>(shape.first + k)];
    m.sph_pos[static_cast<size_t>(m.clump_first[c] + k)] = position + off;
  }
  m.dirty = true;  // contacts are searched again before the next force evaluation
  if (m.prepared && m.step == 0) m.prepared = false;
}

void World::setVelocity(ClumpId id, const Vec3& velocity, const Vec3& angular_velocity) {
  checkClump(*impl_, id);
  if (!finite(velocity) || !finite(angular_velocity))
    throw Error("clump " + std::to_string(id) + ": velocities must be finite");
  auto& m = *impl_;
  const size_t c = static_cast<size_t>(m.slotOf(id));
  const Mat3 rot = m.orient[c].toRotationMatrix();
  Vec3 body_l = m.moments[c].cwiseProduct(rot.transpose() * angular_velocity);
  for (int k = 0; k < 3; ++k)
    if (m.inv_moments[c](k) == 0.0) body_l(k) = 0.0;
  m.vel[c] = velocity;
  m.ang_mom[c] = rot * body_l;
  m.omega[c] = rot * m.inv_moments[c].cwiseProduct(body_l);
  if (m.prepared && m.step == 0) m.prepared = false;
}

void World::setExternalLoad(ClumpId id, const Vec3& force, const Vec3& torque) {
  checkClump(*impl_, id);
  if (!finite(force) || !finite(torque))
    throw Error("clump " + std::to_string(id) + ": external load must be finite");
  auto& m = *impl_;
  if (m.ext_force.size() != m.pos.size()) {
    m.ext_force.resize(m.pos.size(), Vec3::Zero());
    m.ext_torque.resize(m.pos.size(), Vec3::Zero());
  }
  m.ext_force[static_cast<size_t>(m.slotOf(id))] = force;
  m.ext_torque[static_cast<size_t>(m.slotOf(id))] = torque;
  // At t = 0 the first half kick must see the load too: evaluate the initial forces again.
  if (m.prepared && m.step == 0) m.prepared = false;
}

void World::setThreads(int threads) {
  if (threads < 1) throw Error("world: threads must be >= 1");
  impl_->threads = threads;
}
int World::threads() const { return impl_->threads; }
const StageTimes& World::stageTimes() const { return impl_->times; }
int World::numNeighbourPairs() const { return static_cast<int>(impl_->pair_i.size()); }
double World::verletSkin() const {
  const auto& m = *impl_;
  if (m.prepared) return m.skin;
  if (m.def.verlet_skin > 0.0) return m.def.verlet_skin;
  return m.sph_rad.empty() ? 0.0 : kAutoSkinStart * *std::min_element(m.sph_rad.begin(), m.sph_rad.end());
}

std::size_t World::memoryBytes() const {
  const auto& m = *impl_;
  auto bytes = [](const auto& v) {
    return v.capacity() * sizeof(typename std::decay_t<decltype(v)>::value_type);
  };
  std::size_t total = sizeof(Impl);
  total += bytes(m.materials) + bytes(m.shapes) + bytes(m.shape_body) + bytes(m.shape_radius);
  total += bytes(m.pos) + bytes(m.vel) + bytes(m.ang_mom) + bytes(m.omega) + bytes(m.force) + bytes(m.torque);
  total += bytes(m.orient) + bytes(m.mass) + bytes(m.inv_mass) + bytes(m.moments) + bytes(m.inv_moments);
  total += bytes(m.rigid_axis) + bytes(m.clump_shape) + bytes(m.clump_material) + bytes(m.clump_first);
  total += bytes(m.clump_body) + bytes(m.clump_reach);
  total +=
      bytes(m.ref_pos) + bytes(m.ref_angle) + bytes(m.ref_orient) + bytes(m.ext_force) + bytes(m.ext_torque);
  total += bytes(m.sph_pos) + bytes(m.sph_rad) + bytes(m.sph_clump);
  total += bytes(m.clump_id) + bytes(m.clump_slot) + bytes(m.sphere_id) + bytes(m.sphere_slot);
  total += bytes(m.walls) + bytes(m.wall_ref) + bytes(m.wall_contacts) + bytes(m.wall_kn) +
           bytes(m.wall_spring) + bytes(m.pair_params);
  total +=
      bytes(m.pair_i) + bytes(m.pair_j) + bytes(m.owner_start) + bytes(m.pair_shear) + bytes(m.pair_roll);
  total += bytes(m.pair_active) + bytes(m.pair_force) + bytes(m.adj_start) + bytes(m.adj);
  total += bytes(m.wpair_s) + bytes(m.wpair_w) + bytes(m.wall_start) + bytes(m.wpair_shear) +
           bytes(m.wpair_roll) + bytes(m.wpair_active) + bytes(m.wpair_force) + bytes(m.wpair_wall_vel);
  total += bytes(m.pair_mastic) + bytes(m.pair_live) + bytes(m.film_pairs) + bytes(m.old_bi) +
           bytes(m.old_bj) + bytes(m.old_bstate);
  total += bytes(m.cell_start) + bytes(m.cell_items) + bytes(m.sphere_cell) + bytes(m.block_totals);
  for (const auto& v : m.chunk_pairs) total += bytes(v);
  for (const auto& v : m.chunk_wpairs) total += bytes(v);
  total += bytes(m.chunk_pairs) + bytes(m.chunk_wpairs) + bytes(m.adj_cursor) + bytes(m.clump_loss);
  // Carried contacts: scratch of a rebuild, freed at its end (counted in case that ever changes).
  total += bytes(m.old_i) + bytes(m.old_j) + bytes(m.old_shear) + bytes(m.old_roll) + bytes(m.old_ws) +
           bytes(m.old_ww) + bytes(m.old_wshear) + bytes(m.old_wroll);
  return total;
}

}  // namespace clumpkit::dem
