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
