// SPDX-License-Identifier: GPL-3.0-or-later
#include "clumpkit/compact/volumetrics.hpp"

#include "clumpkit/compact/error.hpp"

#include <cmath>
#include <cstdio>
#include <string>

namespace clumpkit::compact {

SpecimenVolumes specimenVolumes(const MixtureConfig& config, double stone_mass_g, double stone_volume_mm3) {
  SpecimenVolumes v;
  v.stone_mass_g = stone_mass_g;
  v.stone_volume_mm3 = stone_volume_mm3;
  const double fines = finesFraction(config.gradation, config.cutoff_mm);
  const double fines_mass = fines < 1.0 ? stone_mass_g * fines / (1.0 - fines) : 0.0;
  const double aggregate_mass = stone_mass_g + fines_mass;
  const double pb = config.volumetrics.binder_percent / 100.0;
  const double binder_mass = aggregate_mass * pb / (1.0 - pb);
  v.mix_mass_g = aggregate_mass + binder_mass;
  v.aggregate_mass_g = aggregate_mass;
  v.aggregate_bulk_volume_mm3 = aggregate_mass / config.volumetrics.gsb * 1000.0;
  if (config.volumetrics.gmm > 0.0) {
    // Gmm fixes the voidless volume of the whole mix; the mastic is what the stones do not fill of it.
    v.voidless_volume_mm3 = v.mix_mass_g / config.volumetrics.gmm * 1000.0;
    v.mastic_volume_mm3 = std::max(0.0, v.voidless_volume_mm3 - stone_volume_mm3);
  } else {
    v.mastic_volume_mm3 =
        fines_mass / config.volumetrics.gsb * 1000.0 + binder_mass / config.volumetrics.gb * 1000.0;
    v.voidless_volume_mm3 = stone_volume_mm3 + v.mastic_volume_mm3;
  }
  return v;
}

void volumetricsAt(const SpecimenVolumes& v, double mould_diameter_mm, double height_mm, double* gmm_percent,
                   double* air_voids) {
  const double bulk = M_PI * 0.25 * mould_diameter_mm * mould_diameter_mm * height_mm;
  const double filled = bulk > 0.0 ? v.voidless_volume_mm3 / bulk : 0.0;
  if (gmm_percent) *gmm_percent = 100.0 * filled;
  if (air_voids) *air_voids = 1.0 - filled;
}

double voidsInMineralAggregate(const SpecimenVolumes& v, double bulk_mm3) {
  return bulk_mm3 > 0.0 ? 1.0 - v.aggregate_bulk_volume_mm3 / bulk_mm3 : 0.0;
}

double voidsFilledWithAsphalt(double vma, double air_voids) {
  return vma > 0.0 ? (vma - air_voids) / vma : 0.0;
}

double looseFilmThicknessMm(const MixtureConfig& config) {
  // Per unit volume of stone (mm^3): the mastic it carries and the area of its spheres.
  const double stone_density_g_mm3 = config.stone.density * 1e-6;
  const SpecimenVolumes v = specimenVolumes(config, stone_density_g_mm3, 1.0);
  double area = 0.0;
  for (const SizeClass& c : sizeClasses(config.gradation, config.cutoff_mm))
    area += c.mass_fraction * 6.0 / std::sqrt(c.lower_mm * c.upper_mm);
  return area > 0.0 ? v.mastic_volume_mm3 / area : 0.0;
}

void validateMixtureVolumes(const MixtureConfig& config, bool gsb_given) {
  const std::string& file = config.file;
  const double stone_density_g_mm3 = config.stone.density * 1e-6;
  const SpecimenVolumes v = specimenVolumes(config, stone_density_g_mm3 * 1000.0, 1000.0);
  char text[512];
  if (config.volumetrics.gmm > 0.0) {
    if (!(v.voidless_volume_mm3 > v.stone_volume_mm3)) {
      std::snprintf(text, sizeof text,
                    ": /volumetrics/gmm: at Gmm %.4g the whole mix would take %.4g mm^3 per 1000 mm^3 of its "
                    "stones (stone.density %.4g kg/m^3): the stones alone need more room than Gmm allows",
                    config.volumetrics.gmm, v.voidless_volume_mm3, config.stone.density);
      throw InputError(file + text);
    }
    if (gsb_given) {
      const double voids = v.voidless_volume_mm3 - v.aggregate_bulk_volume_mm3;  // VMA at 0 % air voids
      const double pb = config.volumetrics.binder_percent / 100.0;
      const double binder = v.aggregate_mass_g * pb / (1.0 - pb) / config.volumetrics.gb * 1000.0;
      if (!(voids > 0.0)) {
        std::snprintf(text, sizeof text,
                      ": /volumetrics/gsb: the aggregate at Gsb %.4g takes more room than Gmm %.4g gives the "
                      "whole mix: the VMA would be %.3g %% at 0 %% air voids; the binder and fines need room",
                      config.volumetrics.gsb, config.volumetrics.gmm, 100.0 * voids / v.voidless_volume_mm3);
        throw InputError(file + text);
      }
      if (voids > binder * (1.0 + 1e-9)) {
        std::snprintf(
            text, sizeof text,
            ": /volumetrics/gmm: at Gmm %.4g, Gsb %.4g and %.4g %% binder the voids in the aggregate "
            "at 0 %% air voids (%.4g %% of the mix) exceed the binder's volume (%.4g %%): Gmm is too "
            "low for them",
            config.volumetrics.gmm, config.volumetrics.gsb, config.volumetrics.binder_percent,
            100.0 * voids / v.voidless_volume_mm3, 100.0 * binder / v.voidless_volume_mm3);
        throw InputError(file + text);
      }
    }
  }
  if (config.mastic.film()) {
    const double film = looseFilmThicknessMm(config);
    if (film > config.cutoff_mm) {
      std::snprintf(
          text, sizeof text,
          ": /cutoff_mm: the mastic (fines below the cut-off and binder) would coat the stones %.3g "
          "mm thick, more than the finest stone (%.4g mm): the stones would float apart; model "
          "finer stones (a lower cutoff_mm) or check binder_percent and gmm",
          film, config.cutoff_mm);
      throw InputError(file + text);
    }
  }
}

}  // namespace clumpkit::compact
