// SPDX-License-Identifier: GPL-3.0-or-later
// Aggregate gradations and the stone list of a specimen: which stones, of which size class, with what mass.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace clumpkit::compact {

/// Percent passing by sieve size, sieves in mm sorted from the largest down.
struct Gradation {
  std::vector<double> sieves_mm;
  std::vector<double> passing_percent;
};

/// Presets: "superpave-12.5" (mid-band of the control points, the 0.45-power line elsewhere), "ac-13" and
/// "sma-13" (mid-band of JTG F40). Throws InputError naming the field for an unknown name.
Gradation gradationPreset(const std::string& name, const std::string& field = "/gradation/preset");

/// Checks sizes (positive, strictly decreasing), percentages (0-100, non-increasing with size, 100 at the
/// top sieve) and lengths; throws InputError naming `field` and the bad entry.
void validateGradation(const Gradation& gradation, const std::string& field = "/gradation");

/// A band of stone sizes between two sieves, with its share of the modelled stone mass.
struct SizeClass {
  double lower_mm = 0.0, upper_mm = 0.0;  ///< retained on lower, passing upper
  double mass_fraction = 0.0;             ///< of the modelled stones (classes above the cut-off sum to 1)
};

/// The classes above `cutoff_mm` (material finer than the cut-off is mastic, not particles).
std::vector<SizeClass> sizeClasses(const Gradation& gradation, double cutoff_mm);

/// Mass fraction of the whole aggregate that is finer than `cutoff_mm` (linear in log size between sieves).
double finesFraction(const Gradation& gradation, double cutoff_mm);

/// A shape in the library: its volume at unit size (size = intermediate principal extent, the dimension
/// that decides which square sieve a stone passes).
struct LibraryShape {
  std::string name;
  double volume_per_size3 = 0.0;  ///< V / size^3
};

struct StoneSpec {
  int size_class = 0;
  int shape = 0;         ///< index into the library
  double size_mm = 0.0;  ///< intermediate extent after scaling
  double mass_g = 0.0;
};

/// Samples stones per class (random shape, size uniform in the class) until each class's mass matches
/// its share of `total_mass_g`, then rescales the class's sizes (staying inside the class) so the class
/// mass is exact to round-off. Deterministic for a seed.
std::vector<StoneSpec> sampleStones(const std::vector<SizeClass>& classes,
                                    const std::vector<LibraryShape>& library, double total_mass_g,
                                    double density_kg_m3, std::uint64_t seed);

}  // namespace clumpkit::compact
