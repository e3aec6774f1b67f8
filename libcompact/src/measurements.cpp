// SPDX-License-Identifier: GPL-3.0-or-later
#include "clumpkit/compact/measurements.hpp"

#include "clumpkit/compact/mastic_film.hpp"
#include "clumpkit/compact/specimen_lattice.hpp"

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <map>
#include <utility>

namespace clumpkit::compact {

using dem::Vec3;

namespace {

constexpr double kMm = 1e-3;  // metres per millimetre

/// Moment the specimen's contacts put on the mould about `pivot`, N m, world frame.
Vec3 mouldMoment(const dem::World& world, dem::WallId mould, const Vec3& pivot) {
  Vec3 moment = Vec3::Zero();
  for (const auto& c : world.contacts())
    if (c.b == -1 - mould) moment += (c.point - pivot).cross(-c.force);
  return moment;
}

}  // namespace

ContactSummary summariseContacts(const dem::World& world, const std::vector<int>& clump_class, int classes) {
  const auto contacts = world.contacts();
  std::map<std::pair<int, int>, Vec3> pair_force;  // clump pairs: several sphere contacts make one contact
  Eigen::Matrix3d fabric = Eigen::Matrix3d::Zero();
  int normals = 0;
  for (const auto& c : contacts) {
    if (c.b < 0) continue;
    const auto key = std::minmax(c.a, c.b);
    auto it = pair_force.find(key);
    if (it == pair_force.end())
      pair_force.emplace(key, c.a < c.b ? c.force : Vec3(-c.force));
    else
      it->second += c.a < c.b ? c.force : Vec3(-c.force);
    const Vec3 d = world.spherePosition(c.sphere_b) - world.spherePosition(c.sphere_a);
    if (d.norm() > 0.0) {
      const Vec3 n = d.normalized();
      fabric += n * n.transpose();
      ++normals;
    }
  }
  ContactSummary s;
  const int n = world.numClumps();
  if (n > 0) s.coordination = 2.0 * static_cast<double>(pair_force.size()) / n;
  double sum = 0.0;
  std::vector<double> per_class(static_cast<size_t>(classes), 0.0), stones(static_cast<size_t>(classes), 0.0);
  for (int id = 0; id < n && id < static_cast<int>(clump_class.size()); ++id)
    stones[static_cast<size_t>(clump_class[static_cast<size_t>(id)])] += 1.0;
  for (const auto& [key, f] : pair_force) {
    sum += f.norm();
    for (const int id : {key.first, key.second})
      if (id < static_cast<int>(clump_class.size()))
        per_class[static_cast<size_t>(clump_class[static_cast<size_t>(id)])] += 1.0;
  }
  if (!pair_force.empty()) s.mean_force = sum / static_cast<double>(pair_force.size());
  s.class_coordination.resize(static_cast<size_t>(classes), 0.0);
  for (size_t c = 0; c < per_class.size(); ++c)
    s.class_coordination[c] = stones[c] > 0.0 ? per_class[c] / stones[c] : 0.0;
  if (normals > 0) {
    fabric /= normals;
    const Eigen::Matrix3d a = 7.5 * (fabric - Eigen::Matrix3d::Identity() / 3.0);
    s.fabric_anisotropy = std::sqrt(1.5 * (a.array() * a.array()).sum());
    s.fabric_zz = fabric(2, 2);
  }
  return s;
}

double topOfParticles(const dem::World& world) {
  double top = -INFINITY;
  for (int s = 0; s < world.numSpheres(); ++s)
    top = std::max(top, world.spherePosition(s).z() + world.sphereRadius(s));
  return top;
}

double kineticEnergy(const dem::World& world) {
  const auto e = world.energy();
  return e.kinetic_translational + e.kinetic_rotational;
}

double angleAboveHorizontalDeg(const Vec3& a) {
  return std::asin(std::min(1.0, std::abs(a.normalized().z()))) * 180.0 / M_PI;
}

double longAxisAngleDeg(const dem::World& world, const std::vector<Vec3>& long_axis) {
  double sum = 0.0;
  for (int id = 0; id < world.numClumps(); ++id)
    sum += angleAboveHorizontalDeg(world.orientation(id) * long_axis[static_cast<size_t>(id)]);
  return world.numClumps() > 0 ? sum / world.numClumps() : 0.0;
}

Core coreOf(double mould_radius, double bottom, double top, double band) {
  Core core;
  core.radius = mould_radius - band;
  core.z_low = bottom + band;
  core.z_high = top - band;
  return core;
}

double coreSolidFraction(const dem::World& world, const Core& core) {
  if (core.empty() || world.numSpheres() == 0) return std::nan("");
  SpecimenRegion region;
  region.radius = core.radius;
  region.z_low = core.z_low;
  region.z_high = core.z_high;
  const double volume = M_PI * core.radius * core.radius * (core.z_high - core.z_low);
  const LatticeSample sample = sampleLattice(world, region, latticeSpacing(world, volume, 4e6), 0.0);
  return sample.points > 0 ? sample.stoneFraction() : std::nan("");
}

CompactionMeter::CompactionMeter(const SpecimenVolumes& volumes, double mould_diameter_mm,
                                 std::vector<int> clump_class, int classes)
    : volumes_(volumes),
      mould_diameter_mm_(mould_diameter_mm),
      clump_class_(std::move(clump_class)),
      classes_(classes) {
  const double radius = 0.5 * mould_diameter_mm * kMm;
  mould_area_ = M_PI * radius * radius;
}

void CompactionMeter::samplePressure(const dem::World& world, dem::WallId platen) {
  const dem::WallState& p = world.wall(platen);
  pressure_sum_ += -p.force.dot(p.normal) / mould_area_;
  ++pressure_samples_;
}

void CompactionMeter::sampleShear(const dem::World& world, dem::WallId mould, dem::WallId platen) {
  const dem::WallState& m = world.wall(mould);
  const Vec3 e = Vec3::UnitZ().cross(m.normal);
  if (e.norm() < 1e-12) return;
  const double moment = std::abs(mouldMoment(world, mould, m.point).dot(e.normalized()));
  shear_sum_ += 2.0 * moment / (mould_area_ * world.wall(platen).point.z());
  ++shear_samples_;
}

CompactionRow CompactionMeter::measure(dem::World& world, dem::WallId mould, dem::WallId platen,
                                       MasticFilm* film, int index, bool ramp_film) {
  CompactionRow row;
  row.gyration = index;
  row.time = world.time();
  row.height_mm = world.wall(platen).point.z() / kMm;
  // The mould's section times the height, as the laboratory takes it and as the film's lattice does.
  const double bulk_mm3 = M_PI * std::pow(0.5 * mould_diameter_mm_, 2) * row.height_mm;
  row.solid_fraction = volumes_.stone_volume_mm3 / bulk_mm3;
  if (film) {
    // Measured on the specimen's geometry: stones and mastic film, each lattice point counted once.
    film->measure(world, mould, world.wall(platen).point.z(), ramp_film);
    row.gmm_percent = 100.0 * film->lastFill().filled_fraction;
    row.air_voids = 1.0 - film->lastFill().filled_fraction;
    row.film_thickness_mm = film->lastFill().thickness / kMm;
  } else {
    volumetricsAt(volumes_, mould_diameter_mm_, row.height_mm, &row.gmm_percent, &row.air_voids);
  }
  row.vma = voidsInMineralAggregate(volumes_, bulk_mm3);
  row.vfa = voidsFilledWithAsphalt(row.vma, row.air_voids);
  if (pressure_samples_ == 0) samplePressure(world, platen);
  row.platen_pressure_kpa = pressure_sum_ / static_cast<double>(pressure_samples_) * 1e-3;
  row.shear_stress_kpa = shear_samples_ > 0 ? shear_sum_ / static_cast<double>(shear_samples_) * 1e-3 : 0.0;
  pressure_sum_ = shear_sum_ = 0.0;
  pressure_samples_ = shear_samples_ = 0;
  const ContactSummary cs = summariseContacts(world, clump_class_, classes_);
  row.coordination_number = cs.coordination;
  row.mean_contact_force = cs.mean_force;
  row.fabric_anisotropy = cs.fabric_anisotropy;
  row.class_coordination = cs.class_coordination;
  return row;
}

}  // namespace clumpkit::compact
