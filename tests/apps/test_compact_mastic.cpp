// SPDX-License-Identifier: GPL-3.0-or-later
// clumpkit compact with a mastic film between the stones: a small gyratory run with the Burger's law
// finishes and compacts; bad mastic keys exit 2 naming the JSON path of the field.
#include "support.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <sstream>
#include <vector>

namespace {

using clumpkit::test::runClumpkit;
using clumpkit::test::scratchDir;
using nlohmann::json;

json masticMixture() {
  return json::parse(R"({
    "gradation": {"sieves_mm": [9.5, 6.3, 4.75], "passing_percent": [100, 50, 0]},
    "shapes": "spheres",
    "cutoff_mm": 4.75,
    "mould": {"diameter_mm": 30},
    "specimen": {"mass_g": 12},
    "stone": {"density": 2650, "normal_stiffness": 2e6, "tangential_stiffness": 1e6, "friction": 0.5,
              "restitution": 0.3, "local_damping": 0.3},
    "mastic": {"model": "burgers", "gap_mm": 0.3, "kn_maxwell": 2e5, "cn_maxwell": 400, "kn_kelvin": 2e5,
               "cn_kelvin": 40, "shear_ratio": 0.4},
    "procedure": {"type": "gyratory", "gyrations": 6, "pressure_kpa": 600, "period_s": 0.02,
                  "n_ini": 2, "n_des": 6, "n_max": 6},
    "volumetrics": {"gmm": 2.45},
    "settle": {"kinetic_energy_per_stone": 1e-7, "max_s": 0.15},
    "output": {"vtu": false},
    "seed": 3
  })");
}

std::string writeMixture(const std::filesystem::path& dir, const json& mixture) {
  const auto path = dir / "mixture.json";
  std::ofstream(path) << mixture.dump(2);
  return path.string();
}

struct BadCase {
  const char* name;
  const char* pointer;  // JSON pointer the message must name
  void (*edit)(json&);
};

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
  for (const auto& c : cases) {
    const auto dir = scratchDir(std::string("compact_mastic_bad_") + std::to_string(&c - cases));
    json mixture = masticMixture();
    c.edit(mixture);
    const auto result =
        runClumpkit("compact " + writeMixture(dir, mixture) + " -o " + (dir / "out").string());
    EXPECT_EQ(result.exit_code, 2) << c.name << ": " << result.output;
    EXPECT_NE(result.output.find(c.pointer), std::string::npos) << c.name << ": " << result.output;
    EXPECT_FALSE(std::filesystem::exists(dir / "out" / "summary.json")) << c.name;
  }
}

TEST(CompactMastic, SmallBurgersRunFinishesAndCompacts) {
  const auto dir = scratchDir("compact_mastic_small");
  const auto result =
      runClumpkit("compact " + writeMixture(dir, masticMixture()) + " -o " + (dir / "out").string());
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
    if (i > 0) {
      EXPECT_LE(heights[i], heights[i - 1] * (1.0 + 1e-4)) << "gyration " << i;
    }
  }
  EXPECT_LT(heights.back(), heights.front());
  EXPECT_NEAR(summary["final_height_mm"].get<double>(), heights.back(), 1e-9);
}

}  // namespace
