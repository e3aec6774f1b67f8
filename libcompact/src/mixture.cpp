// SPDX-License-Identifier: GPL-3.0-or-later
#include "clumpkit/compact/mixture.hpp"

#include "clumpkit/compact/error.hpp"

#include <algorithm>
#include <cmath>
#include <random>
#include <sstream>

namespace clumpkit::compact {

namespace {

std::string describe(const std::string& field, size_t index) {
  std::ostringstream out;
  out << field << "/" << index;
  return out.str();
}

}  // namespace

Gradation gradationPreset(const std::string& name, const std::string& field) {
  if (name == "superpave-12.5") {
    // Control points (AASHTO M 323, 12.5 mm nominal): 19.0 -> 100, 12.5 -> 90-100, 2.36 -> 28-58,
    // 0.075 -> 2-10; the other sieves follow the maximum-density line P = 100 (d / 19)^0.45.
    Gradation g{{19.0, 12.5, 9.5, 4.75, 2.36, 1.18, 0.6, 0.3, 0.15, 0.075}, {}};
    for (double d : g.sieves_mm) g.passing_percent.push_back(100.0 * std::pow(d / 19.0, 0.45));
    g.passing_percent[0] = 100.0;
    g.passing_percent[1] = 95.0;
    g.passing_percent[4] = 43.0;
    g.passing_percent[9] = 6.0;
    return g;
  }
  if (name == "ac-13") {  // JTG F40 AC-13 mid-band
    return {{16.0, 13.2, 9.5, 4.75, 2.36, 1.18, 0.6, 0.3, 0.15, 0.075},
            {100.0, 95.0, 76.5, 53.0, 37.0, 26.5, 19.0, 13.5, 10.0, 6.0}};
  }
  if (name == "sma-13") {  // JTG F40 SMA-13 mid-band
    return {{16.0, 13.2, 9.5, 4.75, 2.36, 1.18, 0.6, 0.3, 0.15, 0.075},
            {100.0, 95.0, 62.5, 27.0, 20.5, 19.0, 16.0, 13.0, 12.0, 10.0}};
  }
  throw InputError(field + ": unknown gradation preset '" + name +
                   "' (known: superpave-12.5, ac-13, sma-13)");
}

void validateGradation(const Gradation& g, const std::string& field) {
  if (g.sieves_mm.empty()) throw InputError(field + "/sieves_mm: must list at least one sieve");
  if (g.sieves_mm.size() != g.passing_percent.size())
    throw InputError(field + ": sieves_mm and passing_percent must have the same length");
  for (size_t i = 0; i < g.sieves_mm.size(); ++i) {
    const double d = g.sieves_mm[i], p = g.passing_percent[i];
    if (!(d > 0.0) || !std::isfinite(d))
      throw InputError(describe(field + "/sieves_mm", i) + ": must be a positive size in mm");
    if (i > 0 && !(d < g.sieves_mm[i - 1]))
      throw InputError(describe(field + "/sieves_mm", i) + ": sieve sizes must decrease strictly");
    if (!(p >= 0.0 && p <= 100.0))
      throw InputError(describe(field + "/passing_percent", i) + ": must be within 0-100");
    if (i > 0 && p > g.passing_percent[i - 1])
      throw InputError(
          describe(field + "/passing_percent", i) +
          ": gradation is not monotone (percent passing must not grow as the sieve gets smaller)");
  }
  if (g.passing_percent.front() != 100.0)
    throw InputError(field + "/passing_percent/0: the largest sieve must pass 100 %");
}

double finesFraction(const Gradation& g, double cutoff_mm) {
  const auto& d = g.sieves_mm;
  const auto& p = g.passing_percent;
  if (cutoff_mm >= d.front()) return 1.0;
  if (cutoff_mm <= d.back()) return p.back() / 100.0 * cutoff_mm / d.back();
  for (size_t i = 1; i < d.size(); ++i) {
    if (cutoff_mm >= d[i]) {
      const double t = std::log(cutoff_mm / d[i]) / std::log(d[i - 1] / d[i]);
      return (p[i] + t * (p[i - 1] - p[i])) / 100.0;
    }
  }
  return p.back() / 100.0;
}

std::vector<SizeClass> sizeClasses(const Gradation& g, double cutoff_mm) {
  std::vector<SizeClass> classes;
  const double fines = finesFraction(g, cutoff_mm);
  const double coarse = 1.0 - fines;
  if (!(coarse > 0.0)) return classes;
  for (size_t i = 1; i < g.sieves_mm.size(); ++i) {
    const double upper = g.sieves_mm[i - 1];
    const double lower = std::max(g.sieves_mm[i], cutoff_mm);
    if (upper <= cutoff_mm) break;
    const double passing_upper = g.passing_percent[i - 1] / 100.0;
    const double passing_lower = g.sieves_mm[i] >= cutoff_mm ? g.passing_percent[i] / 100.0 : fines;
    const double share = passing_upper - passing_lower;
    if (share > 0.0) classes.push_back({lower, upper, share / coarse});
  }
  return classes;
}

std::vector<StoneSpec> sampleStones(const std::vector<SizeClass>& classes,
                                    const std::vector<LibraryShape>& library, double total_mass_g,
                                    double density_kg_m3, std::uint64_t seed) {
  if (library.empty()) throw InputError("/shapes: the shape library is empty");
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int> pick_shape(0, static_cast<int>(library.size()) - 1);
  std::vector<StoneSpec> stones;
  const double grams_per_mm3 = density_kg_m3 * 1e-6;
  for (size_t c = 0; c < classes.size(); ++c) {
    const SizeClass& sc = classes[c];
    const double target = sc.mass_fraction * total_mass_g;
    std::uniform_real_distribution<double> pick_size(sc.lower_mm, sc.upper_mm);
    const size_t first = stones.size();
    double mass = 0.0;
    // Sample until the class is at least full; the last stone is kept only if it brings the class closer.
    while (mass < target) {
      StoneSpec s;
      s.size_class = static_cast<int>(c);
      s.shape = pick_shape(rng);
      s.size_mm = pick_size(rng);
      s.mass_g =
          library[static_cast<size_t>(s.shape)].volume_per_size3 * std::pow(s.size_mm, 3) * grams_per_mm3;
      if (mass + s.mass_g > target && (mass + s.mass_g - target) > (target - mass) && stones.size() > first)
        break;
      mass += s.mass_g;
      stones.push_back(s);
    }
    if (stones.size() == first || mass <= 0.0) continue;
    // Scale sizes by a common factor to hit the class mass, clamped so that every stone stays in its class;
    // repeat, since clamping moves mass to the others.
    for (int pass = 0; pass < 20; ++pass) {
      double current = 0.0;
      for (size_t i = first; i < stones.size(); ++i) current += stones[i].mass_g;
      if (std::abs(current - target) <= 1e-12 * target) break;
      const double factor = std::cbrt(target / current);
      for (size_t i = first; i < stones.size(); ++i) {
        StoneSpec& s = stones[i];
        s.size_mm = std::clamp(s.size_mm * factor, sc.lower_mm, sc.upper_mm);
        s.mass_g =
            library[static_cast<size_t>(s.shape)].volume_per_size3 * std::pow(s.size_mm, 3) * grams_per_mm3;
      }
    }
  }
  return stones;
}

}  // namespace clumpkit::compact
