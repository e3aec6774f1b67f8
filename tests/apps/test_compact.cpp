// SPDX-License-Identifier: GPL-3.0-or-later
// clumpkit compact: bad mixtures exit 2 naming the field; a small gyratory run keeps the gradation's class
// masses, compacts monotonically and reports air voids consistent with its height and volumes.
#include "compact_support.hpp"
#include "support.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <regex>
#include <sstream>
#include <vector>

namespace {

using clumpkit::test::BadCase;
using clumpkit::test::readCsv;
using clumpkit::test::runClumpkit;
using clumpkit::test::scratchDir;
using clumpkit::test::smallMixture;
using clumpkit::test::writeMixture;
using nlohmann::json;

TEST(Compact, BadMixturesExitTwoAndNameTheField) {
  const BadCase cases[] = {
      {"unknown preset", "/gradation/preset",
       [](json& m) {
         m["gradation"] = {{"preset", "ac-99"}};
       }},
      {"not monotone", "/gradation/passing_percent/2",
       [](json& m) {
         m["gradation"]["passing_percent"] = {100, 40, 60};
       }},
      {"percent above 100", "/gradation/passing_percent/1",
       [](json& m) {
         m["gradation"]["passing_percent"] = {100, 140, 0};
       }},
      {"mould too small", "/mould/diameter_mm", [](json& m) { m["mould"]["diameter_mm"] = 12; }},
      {"unknown key", "/stone/densty", [](json& m) { m["stone"]["densty"] = 2650; }},
      {"empty library", "/shapes", [](json& m) { m["shapes"] = "empty_library"; }},
  };
  clumpkit::test::expectMixturesRefused("compact_bad", smallMixture(), cases);
}

TEST(Compact, SmallGyratoryRunIsConsistent) {
  const auto dir = scratchDir("compact_small");
  const json mixture = smallMixture();
  const auto result = runClumpkit("compact " + writeMixture(dir, mixture) + " -o " + (dir / "out").string());
  ASSERT_EQ(result.exit_code, 0) << result.output;
  // The progress line names the stage and gives gyration, rate, time left and height.
  const std::regex progress(R"(\[gyratory\] 6/6 gyrations  [^ ]+ (gyrations/s|per ))"
                            R"(.*left [^ ]+  height [0-9.]+ mm)");
  EXPECT_TRUE(std::regex_search(result.output, progress)) << result.output;

  std::ifstream summary_file(dir / "out" / "summary.json");
  const json summary = json::parse(summary_file);
  // Class masses match the gradation (50 % of the stone mass in each of the two classes) within 1 %.
  ASSERT_EQ(summary["size_classes"].size(), 2u);
  for (const auto& c : summary["size_classes"])
    EXPECT_NEAR(c["mass_g"].get<double>() / (0.5 * 12.0), 1.0, 0.01) << c.dump();

  std::string header;
  const auto rows = readCsv(dir / "out" / "compaction.csv", &header);
  EXPECT_EQ(
      header,
      "gyration,time,height,solid_fraction,gmm_percent,air_voids,coordination_number,mean_contact_force");
  ASSERT_EQ(rows.size(), 7u);  // gyration 0 (pressure applied) and 6 gyrations
  const double stone = summary["stone_volume_mm3"].get<double>();
  const double mastic = summary["mastic_volume_mm3"].get<double>();
  const double area = M_PI * 15.0 * 15.0;
  for (size_t i = 0; i < rows.size(); ++i) {
    const double height = rows[i][2];
    // Height never grows once the pressure is on.
    if (i > 0) {
      EXPECT_LE(height, rows[i - 1][2] * (1.0 + 1e-4)) << "gyration " << i;
    }
    // Air voids, solid fraction and %Gmm follow from the height and the volumes.
    EXPECT_NEAR(rows[i][5], 1.0 - (stone + mastic) / (area * height), 1e-6);
    EXPECT_NEAR(rows[i][3], stone / (area * height), 1e-6);
    EXPECT_NEAR(rows[i][4], 100.0 * (1.0 - rows[i][5]), 1e-6);
    EXPECT_GT(rows[i][6], 0.0);  // stones touch
  }
  EXPECT_LT(rows.back()[2], rows.front()[2]);
  EXPECT_NEAR(summary["final_height_mm"].get<double>(), rows.back()[2], 1e-9);
  // The final spheres lie inside the mould, above the bottom platen and below the top one.
  std::string sphere_header;
  const auto spheres = readCsv(dir / "out" / "spheres_final.csv", &sphere_header);
  EXPECT_EQ(sphere_header, "clump,x,y,z,r");
  EXPECT_EQ(static_cast<int>(spheres.size()), summary["spheres"].get<int>());
  for (const auto& s : spheres) {
    EXPECT_LT(std::hypot(s[1], s[2]) + s[4], 15.0 * 1.02);
    EXPECT_GT(s[3] + 0.1 * s[4], s[4]);
    EXPECT_LT(s[3] + s[4], rows.back()[2] * 1.02);
  }
}

}  // namespace
