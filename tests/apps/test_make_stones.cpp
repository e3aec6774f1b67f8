// SPDX-License-Identifier: GPL-3.0-or-later
// clumpkit make-stones: files, manifest and volumes that match the files actually written.
#include "clumpkit/clump/mass_properties.hpp"
#include "clumpkit/clump/mesh.hpp"
#include "support.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace cc = clumpkit::clump;
namespace fs = std::filesystem;
using clumpkit::test::runClumpkit;

namespace {

using clumpkit::test::readFile;

std::vector<std::vector<std::string>> readCsv(const fs::path& p) {
  std::ifstream in(p);
  std::vector<std::vector<std::string>> rows;
  for (std::string line; std::getline(in, line);) {
    if (line.empty()) continue;
    std::vector<std::string> fields;
    std::stringstream s(line);
    for (std::string f; std::getline(s, f, ',');) fields.push_back(f);
    rows.push_back(fields);
  }
  return rows;
}

}  // namespace

TEST(MakeStones, WritesEveryKindAndFormatWithExactVolumes) {
  const fs::path dir = clumpkit::test::scratchDir("make_stones");
  const std::string args = " --count 5 --seed 11 --size 5:20 --subdivisions 3 --formats stl,obj,ply";
  const auto r = runClumpkit("make-stones -o \"" + (dir / "a").string() + "\"" + args);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto rows = readCsv(dir / "a" / "stones.csv");
  ASSERT_EQ(rows.size(), 6u);
  EXPECT_EQ(rows[0][0], "file");
  const char* names[] = {"stone_01_crushed.stl", "stone_02_elongated.obj", "stone_03_flat.ply",
                         "stone_04_dented.stl", "stone_05_crushed.obj"};
  for (int i = 0; i < 5; ++i) {
    const auto& row = rows[static_cast<std::size_t>(i + 1)];
    ASSERT_EQ(row.size(), 13u);
    EXPECT_EQ(row[0], names[i]);
    const double size = std::stod(row[3]);
    EXPECT_GE(size, 5.0);
    EXPECT_LE(size, 20.0);
    EXPECT_EQ(row[4], "mm");
    EXPECT_EQ(row[6], "1280");
    // The manifest volume is the volume of the file as written (STL float32 included), to round-off.
    const cc::Mesh m = cc::loadMesh((dir / "a" / row[0]).string());
    EXPECT_EQ(m.F.rows(), 1280);
    const cc::MassProperties mp = cc::computeMassProperties(m);
    EXPECT_NEAR(mp.volume / std::stod(row[7]), 1.0, 1e-12) << row[0];
    EXPECT_NEAR(mp.d_eq / std::stod(row[8]), 1.0, 1e-12) << row[0];
  }
  // Seeded: a second run gives byte-identical files.
  ASSERT_EQ(runClumpkit("make-stones -o \"" + (dir / "b").string() + "\"" + args).exit_code, 0);
  for (const char* name : names) EXPECT_EQ(readFile(dir / "a" / name), readFile(dir / "b" / name)) << name;
  EXPECT_EQ(readFile(dir / "a" / "stones.csv"), readFile(dir / "b" / "stones.csv"));
}

TEST(MakeStones, BadArgumentsExitWithTwo) {
  const fs::path dir = clumpkit::test::scratchDir("make_stones_bad");
  for (const std::string& bad :
       {std::string("--kinds round"), std::string("--size 0"), std::string("--size 9:3"),
        std::string("--formats stl,dwg"), std::string("--count 0"), std::string("--size abc")}) {
    SCOPED_TRACE(bad);
    const auto r = runClumpkit("make-stones -o \"" + (dir / "x").string() + "\" " + bad);
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_FALSE(fs::exists(dir / "x" / "stones.csv"));
  }
}
