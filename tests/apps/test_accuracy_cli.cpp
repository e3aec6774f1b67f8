// SPDX-License-Identifier: GPL-3.0-or-later
// `clumpkit accuracy --quick`: writes accuracy.csv (every scenario of the quick suite at three time steps,
// each error against its exact answer) and the two SVG plots, and prints the observed orders.
#include "support.hpp"

#include <gtest/gtest.h>

#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace {

using clumpkit::test::readFile;
using clumpkit::test::runClumpkit;
using clumpkit::test::scratchDir;

TEST(AccuracyCommand, QuickSuiteWritesTheTableAndPlots) {
  const auto dir = scratchDir("accuracy_quick");
  const auto result = runClumpkit("accuracy --quick -o " + dir.string());
  ASSERT_EQ(result.exit_code, 0) << result.output;
  std::istringstream csv(readFile(dir / "accuracy.csv"));
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line,
            "scenario,dt,steps,seconds,orientation_error,omega_error,energy_error,angular_momentum_error,"
            "position_error,flips,flips_exact");
  std::map<std::string, std::vector<std::vector<std::string>>> by_scenario;
  while (std::getline(csv, line)) {
    std::vector<std::string> fields;
    std::stringstream row(line);
    for (std::string f; std::getline(row, f, ',');) fields.push_back(f);
    ASSERT_EQ(fields.size(), 11u) << line;
    by_scenario[fields[0]].push_back(fields);
  }
  // The quick suite leaves out only the 1e6-step top, and takes three time steps of each other case.
  const std::set<std::string> expected = {"top_intermediate", "top_near_major", "top_rod",
                                          "top_flat",         "spin_up",        "free_fall",
                                          "projectile",       "projectile_far"};
  std::set<std::string> found;
  for (const auto& [name, rows] : by_scenario) {
    found.insert(name);
    EXPECT_EQ(rows.size(), 3u) << name;
  }
  EXPECT_EQ(found, expected);
  // The intermediate-axis top flips as often as the exact solution at its smallest step, and its
  // orientation error falls with the step, about fourfold per halving (second order).
  const auto& top = by_scenario["top_intermediate"];
  ASSERT_EQ(top.size(), 3u);
  EXPECT_EQ(top[2][9], top[2][10]);
  EXPECT_GT(std::stoi(top[2][10]), 0);
  for (size_t i = 1; i < top.size(); ++i) {
    EXPECT_LT(std::stod(top[i][1]), std::stod(top[i - 1][1]));
    EXPECT_LT(std::stod(top[i][4]), 0.4 * std::stod(top[i - 1][4])) << "dt " << top[i][1];
  }
  // A constant force is exact under leapfrog: round-off only.
  for (const char* exact : {"free_fall", "projectile"})
    for (const auto& row : by_scenario[exact])
      EXPECT_LT(std::stod(row[8]), 1e-9) << exact << " dt " << row[1];
  EXPECT_NE(result.output.find("observed order"), std::string::npos) << result.output;
  for (const char* plot : {"accuracy_error_vs_dt.svg", "accuracy_error_vs_cost.svg"}) {
    const std::string svg = readFile(dir / plot);
    EXPECT_NE(svg.find("<svg"), std::string::npos) << plot;
    EXPECT_NE(svg.find("<polyline"), std::string::npos) << plot;
    EXPECT_NE(svg.find("</svg>"), std::string::npos) << plot;
  }
}

}  // namespace
