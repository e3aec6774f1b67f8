// SPDX-License-Identifier: GPL-3.0-or-later
#include "clumpkit/compact/mastic_film.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace clumpkit::compact {

std::string MasticFilm::Settings::validate() const {
  std::ostringstream what;
  if (!(min_gap > 0.0))
    what << "min_gap must be > 0 m (got " << min_gap << ")";
  else if (!(cap >= 0.0))
    what << "cap must be >= 0 m (got " << cap << ")";
  else if (!(voidless_volume >= 0.0))
    what << "voidless_volume must be >= 0 m^3 (got " << voidless_volume << ")";
  else if (!(interconnected_air_voids > 0.0 && interconnected_air_voids <= 1.0))
    what << "interconnected_air_voids must be in (0, 1] (got " << interconnected_air_voids << ")";
  return what.str().empty() ? "" : "MasticFilm: " + what.str();
}

MasticFilm::MasticFilm(const dem::World& world, dem::MaterialId stone_material, const Settings& settings)
    : material_(stone_material), settings_(settings) {
  const std::string problem = settings.validate();
  if (!problem.empty()) throw std::invalid_argument(problem);
  if (world.material(stone_material).mastic.model != dem::MasticModel::Film)
    throw std::invalid_argument("MasticFilm: material " + std::to_string(stone_material) +
                                " has no \"film\" mastic");
  from_ = target_ = world.material(stone_material).mastic.gap;
}

void MasticFilm::set(dem::World& world, double dem::MasticDef::*constant, double value) {
  dem::MasticDef def = world.material(material_).mastic;
  if (def.*constant == value) return;
  def.*constant = value;
  world.setMastic(material_, def);
}

void MasticFilm::setGap(dem::World& world, double gap) { set(world, &dem::MasticDef::gap, gap); }

void MasticFilm::measure(dem::World& world, dem::WallId mould, double top, bool ramp) {
  SpecimenRegion region;
  const dem::WallState& m = world.wall(mould);
  region.axis_point = m.point;
  region.axis = m.normal;
  region.radius = m.def.radius;
  region.z_high = top;
  const double volume = M_PI * region.radius * region.radius * top;
  // A quarter of a million points: the film's thickness is a quantile of their distances, which needs
  // far fewer points than the profile's slices do.
  const LatticeSample sample =
      sampleLattice(world, region, latticeSpacing(world, volume, 2.5e5), settings_.cap, 20);
  // The region's volume as the laboratory takes it, the mould's section times the height.
  last_fill_ = fillMastic(sample, settings_.voidless_volume / volume);
  if (!last_fill_.fits) ++short_;
  const double measured = std::max(2.0 * last_fill_.thickness, 2.0 * settings_.min_gap);
  // Squeezed mastic drains into the air voids while they are interconnected; below that the films hold.
  const double air = 1.0 - last_fill_.filled_fraction;
  set(world, &dem::MasticDef::film_drainage, std::clamp(air / settings_.interconnected_air_voids, 1e-3, 1.0));
  from_ = world.material(material_).mastic.gap;
  target_ = ramp ? from_ + 0.5 * (measured - from_) : measured;
}

void MasticFilm::walk(dem::World& world, std::int64_t step) {
  if (step % 128 != 0) return;
  const double gap = world.material(material_).mastic.gap, most = 0.1 * settings_.min_gap;
  if (gap != target_) setGap(world, gap + std::clamp(target_ - gap, -most, most));
}

}  // namespace clumpkit::compact
