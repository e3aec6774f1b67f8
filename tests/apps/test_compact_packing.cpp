// SPDX-License-Identifier: GPL-3.0-or-later
// Known answers for `clumpkit compact` with equal spheres: frictionless spheres pressed statically reach
// random close packing (solid fraction 0.63-0.65, Scott & Kilgour 1969, Berryman 1983), spheres with
// friction 0.5 poured under gravity settle looser (0.55-0.61: between random loose packing, 0.555 in
// Onoda & Liniger 1990, and poured frictional beds, about 0.6 at mu = 0.5 in Silbert et al. 2002). Both are
// measured in the core, two diameters clear of the mould wall and the platens (or the free surface), where
// walls no longer layer the spheres.
//
// What sets the overlaps is the stiffness against pressure times diameter, k / (p d): 2e5 N/m / (20 kPa x
// 5 mm) = 2000 keeps the mean overlap near 0.05 % of a diameter (checked below), so the answers are those
// of rigid spheres, not of soft ones squeezed together (at 60 kPa a mean overlap of 0.12 % adds some 0.0025
// to the solid fraction); 600 kPa would need k = 6e6 N/m and a time step 5.5 times shorter.
//
// No local (Cundall) damping: it brakes the free fall too (by 30 % of gravity at 0.3) and lays the spheres
// down gently, which gives a looser bed than a real pour (0.564 measured at 0.3, 0.587 without); the
// collisions dissipate through the restitution of 0.5.
//
// These runs take minutes under a sanitizer: the tests are named Slow* and carry the ctest label "slow".
#include "support.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <tuple>
#include <vector>

namespace {

using clumpkit::test::runClumpkit;
using clumpkit::test::scratchDir;
using nlohmann::json;

constexpr double kMouldDiameterMm = 60.0;
constexpr double kDiameterMm = 5.0;  // the class 4.85-5.0 mm: 3 % spread, practically monodisperse

/// Spheres of one narrow size class in a 60 mm mould (12 diameters): some 1,500 spheres, ~13 layers.
json equalSpheres(double friction, const json& procedure) {
  json m = json::parse(R"({
    "gradation": {"sieves_mm": [5.0, 4.85], "passing_percent": [100, 0]},
    "shapes": "spheres",
    "cutoff_mm": 4.85,
    "specimen": {"mass_g": 260},
    "stone": {"density": 2650, "contact": "linear", "normal_stiffness": 2e5, "tangential_stiffness": 1e5,
              "restitution": 0.5, "local_damping": 0.0},
    "volumetrics": {"gmm": 2.45},
    "settle": {"kinetic_energy_per_stone": 2e-9, "max_s": 0.45},
    "output": {"vtu": false},
    "seed": 7
  })");
  m["mould"]["diameter_mm"] = kMouldDiameterMm;
  m["stone"]["friction"] = friction;
  m["procedure"] = procedure;
  return m;
}

struct Sphere {
  double x, y, z, r;
};

std::vector<Sphere> readSpheres(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);  // header
  std::vector<Sphere> spheres;
  while (std::getline(in, line)) {
    std::stringstream cells(line);
    std::string cell;
    std::vector<double> v;
    while (std::getline(cells, cell, ',')) v.push_back(std::stod(cell));
    if (v.size() == 5) spheres.push_back({v[1], v[2], v[3], v[4]});
  }
  return spheres;
}

/// An independent estimate of the core solid fraction: uniform random points in the core cylinder, each
/// tested against every sphere near it (binned on a grid of one diameter).
double monteCarloFraction(const std::vector<Sphere>& spheres, double radius, double z_low, double z_high,
                          int points) {
  const double cell = 2.0 * kDiameterMm;
  std::map<std::tuple<int, int, int>, std::vector<int>> bins;
  auto key = [&](double x, double y, double z) {
    return std::make_tuple(static_cast<int>(std::floor(x / cell)), static_cast<int>(std::floor(y / cell)),
                           static_cast<int>(std::floor(z / cell)));
  };
  for (size_t i = 0; i < spheres.size(); ++i)
    bins[key(spheres[i].x, spheres[i].y, spheres[i].z)].push_back(static_cast<int>(i));
  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> u(-1.0, 1.0), uz(z_low, z_high);
  int inside = 0;
  for (int n = 0; n < points;) {
    const double x = radius * u(rng), y = radius * u(rng), z = uz(rng);
    if (x * x + y * y > radius * radius) continue;
    ++n;
    const auto [i, j, k] = key(x, y, z);
    bool hit = false;
    for (int di = -1; di <= 1 && !hit; ++di)
      for (int dj = -1; dj <= 1 && !hit; ++dj)
        for (int dk = -1; dk <= 1 && !hit; ++dk) {
          auto it = bins.find(std::make_tuple(i + di, j + dj, k + dk));
          if (it == bins.end()) continue;
          for (int s : it->second) {
            const Sphere& p = spheres[static_cast<size_t>(s)];
            if ((p.x - x) * (p.x - x) + (p.y - y) * (p.y - y) + (p.z - z) * (p.z - z) <= p.r * p.r) {
              hit = true;
              break;
            }
          }
        }
    inside += hit ? 1 : 0;
  }
  return static_cast<double>(inside) / points;
}

/// Overlaps between spheres relative to their mean diameter: the mean over touching pairs and the largest.
void overlapRatios(const std::vector<Sphere>& spheres, double* mean, double* largest) {
  double sum = 0.0;
  int count = 0;
  *largest = 0.0;
  for (size_t a = 0; a < spheres.size(); ++a)
    for (size_t b = a + 1; b < spheres.size(); ++b) {
      const Sphere &p = spheres[a], &q = spheres[b];
      const double d =
          std::sqrt((p.x - q.x) * (p.x - q.x) + (p.y - q.y) * (p.y - q.y) + (p.z - q.z) * (p.z - q.z));
      const double ratio = (p.r + q.r - d) / (p.r + q.r);
      if (ratio <= 0.0) continue;
      sum += ratio;
      ++count;
      *largest = std::max(*largest, ratio);
    }
  *mean = count > 0 ? sum / count : 0.0;
}

struct Packing {
  double core_fraction = 0.0, independent_fraction = 0.0, mean_overlap = 0.0, max_overlap = 0.0;
  int stones = 0;
};

Packing runPacking(const std::string& name, const json& mixture) {
  const auto dir = scratchDir(name);
  const auto path = dir / "mixture.json";
  std::ofstream(path) << mixture.dump(2);
  const auto result = runClumpkit("compact " + path.string() + " -o " + (dir / "out").string());
  EXPECT_EQ(result.exit_code, 0) << result.output;
  Packing p;
  std::ifstream summary_file(dir / "out" / "summary.json");
  if (!summary_file) {
    ADD_FAILURE() << "no summary.json: " << result.output;
    return p;
  }
  const json summary = json::parse(summary_file);
  const json& core = summary["core"];
  EXPECT_NEAR(core["wall_band_mm"].get<double>(), 2.0 * kDiameterMm, 0.2);
  EXPECT_NEAR(core["radius_mm"].get<double>(), 0.5 * kMouldDiameterMm - core["wall_band_mm"].get<double>(),
              1e-9);
  EXPECT_GT(core["z_high_mm"].get<double>() - core["z_low_mm"].get<double>(), 4.0 * kDiameterMm)
      << core.dump();
  p.core_fraction = summary["core_solid_fraction"].get<double>();
  p.stones = summary["stones"].get<int>();
  const auto spheres = readSpheres(dir / "out" / "spheres_final.csv");
  EXPECT_EQ(static_cast<int>(spheres.size()), p.stones);
  p.independent_fraction =
      monteCarloFraction(spheres, core["radius_mm"].get<double>(), core["z_low_mm"].get<double>(),
                         core["z_high_mm"].get<double>(), 200000);
  overlapRatios(spheres, &p.mean_overlap, &p.max_overlap);
  return p;
}

TEST(CompactPacking, SlowFrictionlessSpheresPressedStaticallyReachRandomClosePacking) {
  const json procedure = {{"type", "static"}, {"pressure_kpa", 20}, {"ramp_s", 0.05}, {"hold_s", 0.05}};
  const Packing p = runPacking("packing_frictionless_static", equalSpheres(0.0, procedure));
  EXPECT_GT(p.stones, 1000);
  // The app's lattice sampling agrees with an independent Monte Carlo estimate (200,000 points: +-0.001).
  EXPECT_NEAR(p.core_fraction, p.independent_fraction, 0.005);
  EXPECT_LT(p.mean_overlap, 0.0025);  // rigid-sphere regime
  EXPECT_LT(p.max_overlap, 0.01);
  EXPECT_GE(p.core_fraction, 0.63);
  EXPECT_LE(p.core_fraction, 0.65);
}

TEST(CompactPacking, SlowFrictionalSpheresPouredSettleLooserThanRandomClosePacking) {
  const Packing p = runPacking("packing_poured_friction", equalSpheres(0.5, {{"type", "settle"}}));
  EXPECT_GT(p.stones, 1000);
  EXPECT_NEAR(p.core_fraction, p.independent_fraction, 0.005);
  EXPECT_LT(p.mean_overlap, 0.0025);
  EXPECT_LT(p.max_overlap, 0.01);
  EXPECT_GE(p.core_fraction, 0.55);
  EXPECT_LE(p.core_fraction, 0.61);
}

}  // namespace
