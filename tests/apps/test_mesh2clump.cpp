// SPDX-License-Identifier: GPL-3.0-or-later
// clumpkit mesh2clump end to end: every bad-input class, a good run against its target, folder mode, sweep.
#include "clumpkit/clump/io.hpp"
#include "clumpkit/clump/mass_properties.hpp"
#include "clumpkit/clump/mesh.hpp"
#include "clumpkit/clump/stones.hpp"
#include "support.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cctype>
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
using clumpkit::test::writeFile;

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

std::string q(const fs::path& p) { return "\"" + p.string() + "\""; }

cc::Mesh smallStone(cc::StoneKind kind, std::uint64_t seed) {
  cc::StoneOptions o;
  o.kind = kind;
  o.seed = seed;
  o.subdivisions = 3;  // 1280 faces: quick to convert
  o.size = 12.0;
  return cc::makeStone(o);
}

std::vector<std::string> csvLines(const fs::path& p) {
  std::vector<std::string> out;
  std::stringstream s(readFile(p));
  for (std::string line; std::getline(s, line);)
    if (!line.empty()) out.push_back(line);
  return out;
}

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::string field;
  bool quoted = false;
  for (char c : line) {
    if (c == '"')
      quoted = !quoted;
    else if (c == ',' && !quoted)
      out.push_back(field), field.clear();
    else
      field += c;
  }
  out.push_back(field);
  return out;
}

// Only the inputs are left in `dir`: the failed run wrote nothing (not even a temporary file).
void expectOnlyInputs(const fs::path& dir, std::size_t inputs) {
  std::size_t n = 0;
  for ([[maybe_unused]] const auto& e : fs::recursive_directory_iterator(dir)) ++n;
  EXPECT_EQ(n, inputs) << "a failed run left files in " << dir;
}

}  // namespace

TEST(Mesh2Clump, EveryBadInputClassExitsWithTwoAndWritesNothing) {
  const fs::path dir = clumpkit::test::scratchDir("m2c_bad");
  const cc::Mesh stone = smallStone(cc::StoneKind::Crushed, 1);
  cc::writeMesh(stone, (dir / "good.stl").string());
  const std::string good_stl = readFile(dir / "good.stl");

  writeFile(dir / "empty.stl", "");
  writeFile(dir / "garbage.ply", "this is not a mesh\n\x01\x02\x03 at all\n");
  writeFile(dir / "truncated.stl", good_stl.substr(0, good_stl.size() / 2));
  writeFile(dir / "nan.obj", "v 0 0 0\nv 1 0 0\nv 0 nan 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n");
  // A closed "tetrahedron" whose four vertices lie in one plane: non-degenerate faces, zero volume.
  writeFile(dir / "flat.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n");
  {
    // Half a stone: a wide opening no hole filling may close.
    cc::Mesh open = stone;
    std::vector<int> keep;
    const double zmid = 0.5 * (stone.V.col(2).maxCoeff() + stone.V.col(2).minCoeff());
    for (Eigen::Index f = 0; f < stone.F.rows(); ++f)
      if (stone.V(stone.F(f, 0), 2) < zmid) keep.push_back(static_cast<int>(f));
    open.F.resize(static_cast<Eigen::Index>(keep.size()), 3);
    for (std::size_t i = 0; i < keep.size(); ++i)
      open.F.row(static_cast<Eigen::Index>(i)) = stone.F.row(keep[i]);
    cc::writeMesh(open, (dir / "open.ply").string());
  }
  const std::size_t inputs = 7;
  expectOnlyInputs(dir, inputs);

  struct Case {
    std::string file, needle;  // needle: a word the message must contain (lower case), besides the file name
  };
  const Case cases[] = {{"missing.stl", "no such file"},
                        {"empty.stl", "empty"},
                        {"garbage.ply", ""},
                        {"truncated.stl", ""},
                        {"nan.obj", "nan"},
                        {"flat.obj", "volume"},
                        {"open.ply", "wrap"}};
  for (const Case& c : cases) {
    SCOPED_TRACE(c.file);
    const fs::path out = dir / (c.file + ".json");
    const auto r = runClumpkit("mesh2clump " + q(dir / c.file) + " -o " + q(out) + " --export csv,vtu");
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_NE(r.output.find(c.file), std::string::npos) << "the message names the file: " << r.output;
    EXPECT_NE(lower(r.output).find("error"), std::string::npos) << r.output;
    if (!c.needle.empty()) {
      EXPECT_NE(lower(r.output).find(c.needle), std::string::npos) << r.output;
    }
    EXPECT_FALSE(fs::exists(out));
  }
  expectOnlyInputs(dir, inputs);

  // Bad arguments are refused before anything is read or written.
  const std::string good = q(dir / "good.stl") + " -o " + q(dir / "good.json");
  for (const std::string& bad :
       {std::string("--target-iou 1.5"), std::string("--min-radius 0.05dq"), std::string("--min-radius -1"),
        std::string("--method magic"), std::string("--export csv,abaqus"), std::string("--max-spheres 0")}) {
    SCOPED_TRACE(bad);
    const auto r = runClumpkit("mesh2clump " + good + " " + bad);
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_FALSE(fs::exists(dir / "good.json"));
  }
  expectOnlyInputs(dir, inputs);
}

TEST(Mesh2Clump, GoodRunMeetsItsTargetAndWritesAValidTemplate) {
  const fs::path dir = clumpkit::test::scratchDir("m2c_good");
  const cc::Mesh stone = smallStone(cc::StoneKind::Elongated, 4);
  cc::writeMesh(stone, (dir / "stone.ply").string());  // PLY keeps doubles: the file is the exact mesh
  const fs::path out = dir / "out" / "stone.json";
  const auto r = runClumpkit("mesh2clump " + q(dir / "stone.ply") + " -o " + q(out) +
                             " --target-iou 0.85 --min-radius 0.02deq --seed 3 --units mm --threads 1"
                             " --export csv,yade,liggghts,pfc,vtu");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("IoU"), std::string::npos) << r.output;

  const cc::ClumpTemplate t = cc::readClumpJson(out.string());
  const cc::MassProperties exact = cc::computeMassProperties(stone);
  EXPECT_EQ(t.units, "mm");
  EXPECT_EQ(t.source_sha256, cc::sha256File((dir / "stone.ply").string()));
  EXPECT_NEAR(t.mass.volume / exact.volume, 1.0, 1e-9);
  EXPECT_LT((t.mass.centroid - exact.centroid).norm(), 1e-9 * exact.d_eq);
  EXPECT_GE(t.metrics.iou, 0.85);
  EXPECT_LE(t.metrics.iou, 1.0);
  EXPECT_EQ(t.metrics.n_spheres, static_cast<int>(t.spheres.size()));
  EXPECT_NEAR(t.metrics.d_eq, exact.d_eq, 1e-9 * exact.d_eq);
  for (const auto& s : t.spheres) EXPECT_GE(s.radius, 0.02 * exact.d_eq * (1 - 1e-9));
  EXPECT_EQ(t.method, "default");
  EXPECT_EQ(t.seed, 3u);
  EXPECT_DOUBLE_EQ(nlohmann::json::parse(t.options_json)["target_iou"].get<double>(), 0.85);
  for (const char* suffix : {".csv", ".yade.txt", ".liggghts.txt", ".p3dat", ".spheres.vtu", ".mesh.vtu"})
    EXPECT_TRUE(fs::exists(dir / "out" / (std::string("stone") + suffix))) << suffix;
  EXPECT_EQ(csvLines(dir / "out" / "stone.csv").size(), t.spheres.size() + 1);

  // Same input and seed give the same clump on 1 or 2 threads.
  const fs::path out2 = dir / "out" / "stone2.json";
  const auto r2 = runClumpkit("mesh2clump " + q(dir / "stone.ply") + " -o " + q(out2) +
                              " --target-iou 0.85 --min-radius 0.02deq --seed 3 --units mm --threads 2");
  ASSERT_EQ(r2.exit_code, 0) << r2.output;
  const auto a = nlohmann::json::parse(readFile(out)), b = nlohmann::json::parse(readFile(out2));
  EXPECT_EQ(a["spheres"], b["spheres"]);
  EXPECT_EQ(a["mass_properties"], b["mass_properties"]);
}

TEST(Mesh2Clump, MaxSpheresStopsShortWithAWarningAndExitZero) {
  const fs::path dir = clumpkit::test::scratchDir("m2c_cap");
  cc::writeMesh(smallStone(cc::StoneKind::Dented, 2), (dir / "stone.obj").string());
  const auto r = runClumpkit("mesh2clump " + q(dir / "stone.obj") + " -o " + q(dir / "c.json") +
                             " --target-iou 0.99 --max-spheres 3 --method edt");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(lower(r.output).find("warning"), std::string::npos) << r.output;
  const cc::ClumpTemplate t = cc::readClumpJson((dir / "c.json").string());
  EXPECT_LE(t.spheres.size(), 3u);
  EXPECT_LT(t.metrics.iou, 0.99);
  EXPECT_EQ(t.method, "edt");
}

TEST(Mesh2Clump, FolderModeConvertsEveryStoneAndReportsFailures) {
  const fs::path dir = clumpkit::test::scratchDir("m2c_folder");
  const fs::path in = dir / "in";
  fs::create_directories(in / "sub");
  cc::writeMesh(smallStone(cc::StoneKind::Crushed, 1), (in / "a.stl").string());
  cc::writeMesh(smallStone(cc::StoneKind::Flat, 2), (in / "sub" / "b.obj").string());
  cc::writeMesh(smallStone(cc::StoneKind::Dented, 3), (in / "sub" / "c.PLY").string());
  writeFile(in / "notes.txt", "not a mesh, ignored");

  auto runFolder = [&](const fs::path& out, int threads) {
    return runClumpkit("mesh2clump " + q(in) + " -o " + q(out) + " --target-iou 0.8 --threads " +
                       std::to_string(threads));
  };
  const auto ok = runFolder(dir / "out1", 1);
  ASSERT_EQ(ok.exit_code, 0) << ok.output;
  const auto rows = csvLines(dir / "out1" / "summary.csv");
  ASSERT_EQ(rows.size(), 4u);
  EXPECT_EQ(rows[0], "file,spheres,iou,hausdorff,seconds,status");
  const char* expected_files[] = {"a.stl", "sub/b.obj", "sub/c.PLY"};  // sorted by path
  for (int i = 0; i < 3; ++i) {
    const auto f = split(rows[static_cast<std::size_t>(i + 1)]);
    ASSERT_EQ(f.size(), 6u) << rows[static_cast<std::size_t>(i + 1)];
    EXPECT_EQ(f[0], expected_files[i]);
    EXPECT_GT(std::stoi(f[1]), 0);
    EXPECT_GE(std::stod(f[2]), 0.8);
    EXPECT_GT(std::stod(f[3]), 0.0);
    EXPECT_EQ(f[5], "ok");
  }
  EXPECT_TRUE(fs::exists(dir / "out1" / "a.json"));
  EXPECT_TRUE(fs::exists(dir / "out1" / "sub" / "b.json"));
  EXPECT_TRUE(fs::exists(dir / "out1" / "sub" / "c.json"));

  // A bad stone is reported in its row and does not stop the others; the exit code is then 2.
  writeFile(in / "sub" / "broken.stl", "solid nothing\nendsolid\n");
  const auto bad = runFolder(dir / "out3", 2);
  EXPECT_EQ(bad.exit_code, 2) << bad.output;
  const auto rows3 = csvLines(dir / "out3" / "summary.csv");
  ASSERT_EQ(rows3.size(), 5u);
  int errors = 0, oks = 0;
  for (std::size_t i = 1; i < rows3.size(); ++i) {
    const auto f = split(rows3[i]);
    if (f[0] == "sub/broken.stl") {
      EXPECT_EQ(f.back().rfind("error: ", 0), 0u) << rows3[i];
      ++errors;
    } else {
      EXPECT_EQ(f.back(), "ok") << rows3[i];
      ++oks;
    }
  }
  EXPECT_EQ(errors, 1);
  EXPECT_EQ(oks, 3);
  EXPECT_FALSE(fs::exists(dir / "out3" / "sub" / "broken.json"));
  // On two threads a.stl and sub/b.obj keep their sorted indices (0, 1; "sub/b.obj" < "sub/broken.stl") and
  // so their seeds: the same clumps as on one thread.
  for (const char* name : {"a.json", "sub/b.json"})
    EXPECT_EQ(nlohmann::json::parse(readFile(dir / "out1" / name))["spheres"],
              nlohmann::json::parse(readFile(dir / "out3" / name))["spheres"])
        << name;
}

TEST(Mesh2Clump, SweepWritesCsvAndSvgForEveryGenerator) {
  const fs::path dir = clumpkit::test::scratchDir("m2c_sweep");
  cc::writeMesh(smallStone(cc::StoneKind::Elongated, 5), (dir / "stone.stl").string());
  const auto r = runClumpkit("mesh2clump " + q(dir / "stone.stl") + " -o " + q(dir / "s.json") +
                             " --sweep --sweep-max 4 --threads 2");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto rows = csvLines(dir / "s.sweep.csv");
  ASSERT_EQ(rows.size(), 1u + 4u * 3u);  // header + 4 generators x caps 1, 2, 4
  EXPECT_EQ(split(rows[0])[0], "method");
  int with_values = 0;
  for (std::size_t i = 1; i < rows.size(); ++i) {
    const auto f = split(rows[i]);
    ASSERT_EQ(f.size(), 12u) << rows[i];
    if (f.back() != "ok") continue;
    ++with_values;
    const int cap = std::stoi(f[1]), n = std::stoi(f[2]);
    EXPECT_LE(n, cap) << rows[i];
    const double iou = std::stod(f[3]);
    EXPECT_GT(iou, 0.0);
    EXPECT_LE(iou, 1.0);
  }
  EXPECT_GE(with_values, 9);
  const std::string svg = readFile(dir / "s.sweep.svg");
  EXPECT_EQ(svg.rfind("<?xml", 0), 0u);
  EXPECT_NE(svg.find("<svg"), std::string::npos);
  EXPECT_NE(svg.find("</svg>"), std::string::npos);
  for (const char* method : {"default", "edt", "ferellec", "favier"})
    EXPECT_NE(svg.find(std::string(">") + method + "<"), std::string::npos) << method;
  std::size_t polylines = 0;
  for (auto at = svg.find("<polyline"); at != std::string::npos; at = svg.find("<polyline", at + 1))
    ++polylines;
  EXPECT_GE(polylines, 9u) << "IoU, Hausdorff and seconds panels, one line per generator";
  EXPECT_TRUE(fs::exists(dir / "s.json"));
}
