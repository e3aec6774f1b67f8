// SPDX-License-Identifier: GPL-3.0-or-later
// The mass balance of a mixture (stones, fines below the cut-off, binder) and the volumetrics a Superpave
// laboratory reports from it: %Gmm, air voids, VMA and VFA (AASHTO R 35 terms).
#pragma once

#include "clumpkit/compact/mixture_config.hpp"

namespace clumpkit::compact {

/// Volumes of a specimen that do not change during compaction, mm^3 and g.
struct SpecimenVolumes {
  double stone_mass_g = 0.0, stone_volume_mm3 = 0.0;
  double mastic_volume_mm3 = 0.0;    ///< fines below the cut-off plus binder (or from Gmm)
  double voidless_volume_mm3 = 0.0;  ///< stone + mastic: the volume at 100 % Gmm
  double mix_mass_g = 0.0;
  double aggregate_mass_g = 0.0;           ///< stones and fines
  double aggregate_bulk_volume_mm3 = 0.0;  ///< the aggregate's mass over its bulk specific gravity Gsb
};

/// Stone, fines and binder volumes from the gradation, the stone mass and the volumetrics block.
SpecimenVolumes specimenVolumes(const MixtureConfig& config, double stone_mass_g, double stone_volume_mm3);

/// Air voids (fraction) and %Gmm for a specimen of height `height_mm` in the mould.
void volumetricsAt(const SpecimenVolumes& volumes, double mould_diameter_mm, double height_mm,
                   double* gmm_percent, double* air_voids);

/// Voids in the mineral aggregate, VMA = 1 - Gmb Ps / Gsb, and voids filled with asphalt, VFA = (VMA -
/// Va) / VMA, for a specimen of bulk volume `bulk_mm3` with air voids `air_voids` (fractions).
double voidsInMineralAggregate(const SpecimenVolumes& volumes, double bulk_mm3);
double voidsFilledWithAsphalt(double vma, double air_voids);

/// The mastic's film thickness on free stones, mm, from the gradation alone: the mastic volume per unit
/// stone volume over the stones' surface per unit volume, the stones taken as spheres of each size class's
/// geometric-mean size (real stones have more surface, so the film is thinner than this).
double looseFilmThicknessMm(const MixtureConfig& config);

/// Throws InputError naming the JSON path when the mixture's volumes cannot exist: stones that alone need
/// more room than Gmm gives the whole mix, an aggregate whose bulk volume leaves no voids (VMA <= 0) or
/// voids that the binder cannot fill at 0 % air voids (both when gmm and gsb are given), or a mastic film
/// thicker than the finest stone.
void validateMixtureVolumes(const MixtureConfig& config, bool gsb_given);

}  // namespace clumpkit::compact
