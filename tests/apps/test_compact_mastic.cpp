// SPDX-License-Identifier: GPL-3.0-or-later
// clumpkit compact with a mastic film between the stones: a small gyratory run with the Burger's law
// finishes and compacts; bad mastic keys exit 2 naming the JSON path of the field.
#include "compact_support.hpp"
#include "support.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <sstream>
#include <vector>

namespace {

using clumpkit::test::BadCase;
using clumpkit::test::runClumpkit;
using clumpkit::test::scratchDir;
using clumpkit::test::smallMixture;
using clumpkit::test::writeMixture;
using nlohmann::json;

json masticMixture() {
  json m = smallMixture();
  m["mastic"] = {{"model", "burgers"}, {"gap_mm", 0.3},   {"kn_maxwell", 2e5}, {"cn_maxwell", 400},
                 {"kn_kelvin", 2e5},   {"cn_kelvin", 40}, {"shear_ratio", 0.4}};
  return m;
}

TEST(CompactMastic, BadMasticKeysExitTwoAndNameTheField) {
  const BadCase cases[] = {
      {"unknown model", "/mastic/model", [](json& m) { m["mastic"]["model"] = "maxwell"; }},
      {"negative stiffness", "/mastic/kn_maxwell", [](json& m) { m["mastic"]["kn_maxwell"] = -1.0; }},
      {"zero viscosity", "/mastic/cs_kelvin", [](json& m) { m["mastic"]["cs_kelvin"] = 0; }},
      {"not a number", "/mastic/gap_mm", [](json& m) { m["mastic"]["gap_mm"] = "thin"; }},
      {"unknown key", "/mastic/gap", [](json& m) { m["mastic"]["gap"] = 0.3; }},
      {"key of the other model", "/mastic/normal_stiffness",
       [](json& m) { m["mastic"]["normal_stiffness"] = 1e5; }},
      {"burgers key with linear", "/mastic/kn_maxwell", [](json& m) { m["mastic"]["model"] = "linear"; }},
      {"linear negative damping", "/mastic/normal_damping",
       [](json& m) {
         m["mastic"] = {{"model", "linear"}, {"normal_damping", -2.0}};
       }},
      {"key with model none", "/mastic/gap_mm",
       [](json& m) {
         m["mastic"] = {{"model", "none"}, {"gap_mm", 0.2}};
       }},
      {"not an object", "/mastic", [](json& m) { m["mastic"] = "burgers"; }},
  };
  clumpkit::test::expectMixturesRefused("compact_mastic_bad", masticMixture(), cases);
}

TEST(CompactMastic, SmallBurgersRunFinishesAndCompacts) {
  const auto dir = scratchDir("compact_mastic_small");
  json mixture = masticMixture();
  const json medium = clumpkit::test::mediumMixture();
  for (const char* key : {"mould", "specimen", "settle"}) mixture[key] = medium[key];
  const auto result = runClumpkit("compact " + writeMixture(dir, mixture) + " -o " + (dir / "out").string());
  ASSERT_EQ(result.exit_code, 0) << result.output;
  std::ifstream summary_file(dir / "out" / "summary.json");
  const json summary = json::parse(summary_file);
  std::ifstream csv(dir / "out" / "compaction.csv");
  std::string line;
  std::getline(csv, line);
  std::vector<double> heights;
  while (std::getline(csv, line)) {
    std::stringstream cells(line);
    std::string cell;
    std::getline(cells, cell, ',');
    std::getline(cells, cell, ',');
    std::getline(cells, cell, ',');
    heights.push_back(std::stod(cell));
  }
  ASSERT_EQ(heights.size(), 7u);
  for (size_t i = 0; i < heights.size(); ++i) {
    EXPECT_TRUE(std::isfinite(heights[i]) && heights[i] > 0.0) << "gyration " << i;
  }
  clumpkit::test::expectHeightFalls(heights);
  EXPECT_NEAR(summary["final_height_mm"].get<double>(), heights.back(), 1e-9);
}

}  // namespace

namespace {

json filmMixture() {
  json m = clumpkit::test::mediumMixture();
  m["mastic"] = {{"model", "film"}, {"viscosity_pa_s", 1000}};
  return m;
}

/// A run of `n` gyrations that reports N_ini at 1 and N_des = N_max at n.
void setGyrations(json& m, int n) {
  m["procedure"]["gyrations"] = n;
  m["procedure"]["n_ini"] = 1;
  m["procedure"]["n_des"] = n;
  m["procedure"]["n_max"] = n;
}

}  // namespace

// Mixtures whose volumes cannot exist, and film keys out of place, exit 2 before anything is written and
// name the JSON path.
TEST(CompactFilm, ImpossibleVolumesAndBadFilmKeysExitTwo) {
  const BadCase cases[] = {
      {"stones alone beyond Gmm", "/volumetrics/gmm", [](json& m) { m["volumetrics"]["gmm"] = 3.0; }},
      {"aggregate bulk beyond Gmm (VMA < 0)", "/volumetrics/gsb",
       [](json& m) {
         m["volumetrics"] = {{"gmm", 2.45}, {"gsb", 2.2}};
       }},
      {"voids the binder cannot fill", "/volumetrics/gmm",
       [](json& m) {
         m["volumetrics"] = {{"gmm", 2.2}, {"gsb", 2.65}};
       }},
      {"film thicker than the finest stone", "/cutoff_mm",
       [](json& m) {
         m["volumetrics"] = {{"gmm", 0.6}, {"binder_percent", 40}};
       }},
      {"gap_mm with the film", "/mastic/gap_mm", [](json& m) { m["mastic"]["gap_mm"] = 0.3; }},
      {"negative viscosity", "/mastic/viscosity_pa_s", [](json& m) { m["mastic"]["viscosity_pa_s"] = -1; }},
      {"zero modulus", "/mastic/modulus_kpa", [](json& m) { m["mastic"]["modulus_kpa"] = 0; }},
      {"negative remoulding", "/mastic/remoulding", [](json& m) { m["mastic"]["remoulding"] = -1; }},
      {"remoulding with burgers", "/mastic/remoulding",
       [](json& m) {
         m["mastic"] = {{"model", "burgers"}, {"remoulding", 1}};
       }},
      {"film key with burgers", "/mastic/viscosity_pa_s",
       [](json& m) {
         m["mastic"] = {{"model", "burgers"}, {"viscosity_pa_s", 10}};
       }},
      {"laboratory lengths differ", "/laboratory/gmm_percent",
       [](json& m) {
         m["laboratory"] = {{"source", "x"}, {"gyrations", {0, 1}}, {"gmm_percent", {80}}};
       }},
      {"laboratory above 100", "/laboratory/gmm_percent/1",
       [](json& m) {
         m["laboratory"] = {{"source", "x"}, {"gyrations", {0, 1}}, {"gmm_percent", {80, 101}}};
       }},
  };
  clumpkit::test::expectMixturesRefused("compact_film_bad", filmMixture(), cases);
}

// A film gyration reports the dimensionless groups of its regime (the viscous number from the mastic's
// viscosity scaled to the simulated period, the stiffness number from the stones' contact), and one much
// faster than the period study covers says so on stderr and in summary.json.
TEST(CompactFilm, FastGyrationReportsItsRegimeAndWarns) {
  const auto dir = scratchDir("compact_film_fast");
  json mixture = filmMixture();
  setGyrations(mixture, 1);
  mixture["procedure"]["period_s"] = 0.004;
  const auto result = runClumpkit("compact " + writeMixture(dir, mixture) + " -o " + (dir / "out").string());
  ASSERT_EQ(result.exit_code, 0) << result.output;
  const json summary = json::parse(clumpkit::test::readFile(dir / "out" / "summary.json"));
  const json& scaling = summary["time_scaling"];
  // tan(1.25 deg) 2 pi / 0.004 s = 34.2749 / s; 1000 Pa s at the laboratory's 2 s is 2 Pa s at 0.004 s.
  const double rate = 34.2749, pressure = 600e3;
  EXPECT_NEAR(scaling["viscous_number"].get<double>(), 1000.0 * 0.004 / 2.0 * rate / pressure, 1e-9);
  const double size_m = summary["inertial_number"]["stone_size_mm"].get<double>() * 1e-3;
  EXPECT_NEAR(scaling["stiffness_number"].get<double>(),
              mixture["stone"]["normal_stiffness"].get<double>() / (pressure * size_m), 1e-9);
  EXPECT_NEAR(scaling["inertial_number"].get<double>(), rate * size_m / std::sqrt(pressure / 2650.0), 1e-6);
  EXPECT_GT(scaling["inertial_number"].get<double>(), scaling["studied_inertial_numbers"][1].get<double>());
  bool warned = false;
  for (const auto& w : summary["warnings"])
    warned = warned || w.get<std::string>().find("inertial number") != std::string::npos;
  EXPECT_TRUE(warned) << summary["warnings"].dump();
  EXPECT_NE(result.output.find("warning: the gyration's inertial number"), std::string::npos)
      << result.output;
}

// The settling does not depend on the gyration period, a film's included (its viscosity takes the default
// period's scale until the gyrations): a 0.01 s run from the specimen a 0.02 s run settled gives the same
// compaction.csv, bit for bit, as a 0.01 s run from scratch.
TEST(CompactFilm, SettledSpecimenDoesNotDependOnThePeriod) {
  const auto dir = scratchDir("compact_film_settled");
  json slow = filmMixture();
  setGyrations(slow, 1);
  slow["procedure"]["period_s"] = 0.02;
  json fast = filmMixture();
  setGyrations(fast, 2);
  fast["procedure"]["period_s"] = 0.01;
  for (const char* sub : {"slow", "fresh", "from_slow"}) std::filesystem::create_directories(dir / sub);
  const auto slow_run =
      runClumpkit("compact " + writeMixture(dir / "slow", slow) + " -o " + (dir / "slow" / "out").string());
  ASSERT_EQ(slow_run.exit_code, 0) << slow_run.output;
  const auto fresh =
      runClumpkit("compact " + writeMixture(dir / "fresh", fast) + " -o " + (dir / "fresh" / "out").string());
  ASSERT_EQ(fresh.exit_code, 0) << fresh.output;
  const auto resumed = runClumpkit("compact " + writeMixture(dir / "from_slow", fast) + " -o " +
                                   (dir / "from_slow" / "out").string() + " --resume " +
                                   (dir / "slow" / "out" / "settled.bin").string());
  ASSERT_EQ(resumed.exit_code, 0) << resumed.output;
  EXPECT_EQ(clumpkit::test::readFile(dir / "from_slow" / "out" / "compaction.csv"),
            clumpkit::test::readFile(dir / "fresh" / "out" / "compaction.csv"));
}
