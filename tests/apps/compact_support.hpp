// SPDX-License-Identifier: GPL-3.0-or-later
// Shared pieces of the `clumpkit compact` tests: a small, fast mixture, writing it, reading result CSVs.
#pragma once

#include "support.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace clumpkit::test {

using nlohmann::json;

/// Two classes of 4.75-9.5 mm spheres in a 30 mm mould, 6 fast gyrations: a run of about a second.
inline json smallMixture() {
  return json::parse(R"({
    "gradation": {"sieves_mm": [9.5, 6.3, 4.75], "passing_percent": [100, 50, 0]},
    "shapes": "spheres",
    "cutoff_mm": 4.75,
    "mould": {"diameter_mm": 30},
    "specimen": {"mass_g": 12},
    "stone": {"density": 2650, "normal_stiffness": 2e6, "tangential_stiffness": 1e6, "friction": 0.5,
              "restitution": 0.3, "local_damping": 0.3},
    "procedure": {"type": "gyratory", "gyrations": 6, "pressure_kpa": 600, "period_s": 0.02,
                  "n_ini": 2, "n_des": 6, "n_max": 6},
    "volumetrics": {"gmm": 2.45},
    "settle": {"kinetic_energy_per_stone": 1e-7, "max_s": 0.15},
    "output": {"vtu": false},
    "seed": 3
  })");
}

/// smallMixture() in a 50 mm mould with 60 g of stones: about 170 stones, four or five tall, a run of about
/// two seconds. smallMixture() itself (33 stones, two tall) is so small that one stone rolling over another
/// can lift the platen by a tenth of a millimetre in one gyration, so the height checks use this one.
inline json mediumMixture() {
  json m = smallMixture();
  m["mould"]["diameter_mm"] = 50;
  m["specimen"]["mass_g"] = 60;
  m["settle"]["max_s"] = 0.3;
  return m;
}

/// Checks that a gyratory height record (gyration 0 first) falls as a laboratory curve does, to within the
/// noise of a specimen of a few hundred stones. Under the servo platen such a specimen breathes: a stone
/// rolling over its neighbour lifts the platen for a gyration or two. Over seeds 3-7 of mediumMixture() the
/// largest rise from one gyration to the next was 0.150 mm (seed 6), about 3 % of the smallest stone, and
/// two seeds stood higher after gyration 6 than after gyration 3 (0.04 and 0.10 mm), with the mould's
/// motion of today and with the one it had before it became a prescribed wall pose alike; with the Burger's
/// mastic of test_compact_mastic.cpp, four seeds fell at every gyration. So: no rise above 4 % of the
/// smallest stone (4.75 mm) in one gyration, the later half of the record lower on average than the
/// earlier half, and a fall from gyration 0 to the end of at least 2 % of the height (seeds 3-7 fell by
/// 3.4-7.3 % in six gyrations; a static press does not creep that far).
inline void expectHeightFalls(const std::vector<double>& heights) {
  const double max_rise_mm = 0.04 * 4.75;
  for (size_t i = 1; i < heights.size(); ++i)
    EXPECT_LE(heights[i], heights[i - 1] + max_rise_mm) << "gyration " << i;
  ASSERT_GE(heights.size(), 4u);
  const size_t half = heights.size() / 2;
  double early = 0.0, late = 0.0;
  for (size_t i = 0; i < half; ++i) early += heights[i] / static_cast<double>(half);
  for (size_t i = heights.size() - half; i < heights.size(); ++i)
    late += heights[i] / static_cast<double>(half);
  EXPECT_LT(late, early);
  EXPECT_LT(heights.back(), 0.98 * heights.front());
}

inline std::string writeMixture(const std::filesystem::path& dir, const json& mixture) {
  const auto path = dir / "mixture.json";
  std::ofstream(path) << mixture.dump(2);
  return path.string();
}

inline std::vector<std::vector<double>> readCsv(const std::filesystem::path& path, std::string* header) {
  std::ifstream in(path);
  std::getline(in, *header);
  std::vector<std::vector<double>> rows;
  for (std::string line; std::getline(in, line);) {
    std::vector<double> row;
    std::stringstream cells(line);
    for (std::string cell; std::getline(cells, cell, ',');) row.push_back(std::stod(cell));
    rows.push_back(row);
  }
  return rows;
}

struct BadCase {
  const char* name;
  const char* pointer;  // JSON pointer the message must name
  void (*edit)(json&);
};

/// Runs `compact` on `base` edited by each case: exit 2, the message names the case's JSON pointer, and no
/// summary is written. Each case gets its own scratch folder (holding an empty "empty_library" folder).
template <size_t N>
void expectMixturesRefused(const std::string& name, const json& base, const BadCase (&cases)[N]) {
  for (size_t i = 0; i < N; ++i) {
    const BadCase& c = cases[i];
    const auto dir = scratchDir(name + "_" + std::to_string(i));
    std::filesystem::create_directories(dir / "empty_library");
    json mixture = base;
    c.edit(mixture);
    const auto result =
        runClumpkit("compact " + writeMixture(dir, mixture) + " -o " + (dir / "out").string());
    EXPECT_EQ(result.exit_code, 2) << c.name << ": " << result.output;
    EXPECT_NE(result.output.find(c.pointer), std::string::npos) << c.name << ": " << result.output;
    EXPECT_FALSE(std::filesystem::exists(dir / "out" / "summary.json")) << c.name;
  }
}

}  // namespace clumpkit::test
