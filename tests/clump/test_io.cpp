// SPDX-License-Identifier: GPL-3.0-or-later
// Clump template JSON, SHA-256, atomic writes and every export, each read back and compared.
#include "clumpkit/clump/io.hpp"
#include "support.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

namespace cc = clumpkit::clump;
namespace fs = std::filesystem;

namespace {

using clumpkit::test::readFile;
using clumpkit::test::writeFile;

std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream s(text);
  for (std::string line; std::getline(s, line);) out.push_back(line);
  return out;
}

std::vector<double> numbers(const std::string& text) {
  std::vector<double> out;
  std::stringstream s(text);
  for (double v; s >> v;) out.push_back(v);
  return out;
}

// A tetrahedron (outward) and a clump with awkward numbers that only survive a 17-digit round trip.
cc::Mesh tetrahedron() {
  cc::Mesh m;
  m.V.resize(4, 3);
  m.V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1;
  m.F.resize(4, 3);
  m.F << 0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3;
  m.units = "mm";
  return m;
}

cc::MassProperties awkwardMass(double scale) {
  cc::MassProperties mp;
  mp.volume = scale / 3.0;
  mp.centroid = Eigen::Vector3d(1.0 / 7.0, -2.0 / 3.0, 512.000000000001) * scale;
  mp.inertia << 0.1, 1e-17, -0.3, 1e-17, 0.2, 0.05, -0.3, 0.05, 0.3;
  mp.inertia *= scale;
  mp.principal_moments = Eigen::Vector3d(0.01, 0.2, 0.3 + 1e-15) * scale;
  mp.principal_axes << 0, 0, 1, 0, 1, 0, -1, 0, 0;  // columns are the axes; right-handed
  mp.d_eq = std::cbrt(6.0 * mp.volume / 3.14159265358979323846);
  return mp;
}

cc::ClumpTemplate awkwardClump() {
  cc::ClumpTemplate c;
  c.source_file = "stones/with \"quotes\" and \\ back.stl";
  c.source_sha256 = cc::sha256Hex("mesh bytes");
  c.units = "mm";
  c.mass = awkwardMass(1.0);
  c.spheres = {{Eigen::Vector3d(0.1, 0.2, 0.30000000000000004), 0.1 + 0.2},
               {Eigen::Vector3d(-1e-300, 6.02214076e23, -0.0), 1.0 / 3.0},
               {Eigen::Vector3d(512.25, -380.125, 271.0), 2.5e-7}};
  c.metrics.iou = 0.91234567890123456;
  c.metrics.volume_ratio = 0.987654321;
  c.metrics.hausdorff = 0.0123;
  c.metrics.mean_distance = 0.00456;
  c.metrics.d_eq = c.mass.d_eq;
  c.metrics.inertia_error = 0.031;
  c.metrics.axis_angle_deg = 1.25;
  c.metrics.min_radius = 2.5e-7;
  c.metrics.n_spheres = 3;
  c.metrics.seconds = 0.125;
  c.metrics.union_mass = awkwardMass(0.97);
  c.method = "default";
  c.options_json = R"({"target_iou":0.9,"max_spheres":40,"min_radius_arg":"0.05deq"})";
  c.seed = 9223372036854775813ull;  // above 2^63: must stay an exact unsigned integer
  return c;
}

void expectSameMass(const cc::MassProperties& a, const cc::MassProperties& b) {
  EXPECT_EQ(a.volume, b.volume);
  EXPECT_TRUE(a.centroid == b.centroid);
  EXPECT_TRUE(a.inertia == b.inertia);
  EXPECT_TRUE(a.principal_moments == b.principal_moments);
  EXPECT_TRUE(a.principal_axes == b.principal_axes);
}

}  // namespace

TEST(Sha256, KnownVectors) {
  EXPECT_EQ(cc::sha256Hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(cc::sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(cc::sha256Hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  // 55 and 56 bytes straddle the one-block / two-block padding boundary.
  EXPECT_EQ(cc::sha256Hex(std::string(55, 'a')),
            "9f4390f8d30c2dd92ec9f095b65e2b9ae9b0a925a5258e241c9f1e910f734318");
  EXPECT_EQ(cc::sha256Hex(std::string(56, 'a')),
            "b35439a4ac6f0948b6d6f9e3c6af0f5f590ce20f1bde7090ef7970686ec6738a");
}

TEST(Sha256, FileMatchesTheStandardMillionA) {
  const fs::path dir = clumpkit::test::scratchDir("io_sha");
  writeFile(dir / "a.txt", std::string(1000000, 'a'));  // spans many read buffers and blocks
  EXPECT_EQ(cc::sha256File((dir / "a.txt").string()),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
  EXPECT_THROW(cc::sha256File((dir / "missing.txt").string()), cc::Error);
}

TEST(ClumpJson, RoundTripIsExact) {
  const fs::path dir = clumpkit::test::scratchDir("io_json");
  const cc::ClumpTemplate c = awkwardClump();
  const std::string path = (dir / "clump.json").string();
  cc::writeClumpJson(c, path);
  const cc::ClumpTemplate r = cc::readClumpJson(path);
  EXPECT_EQ(r.source_file, c.source_file);
  EXPECT_EQ(r.source_sha256, c.source_sha256);
  EXPECT_EQ(r.units, "mm");
  expectSameMass(r.mass, c.mass);
  EXPECT_NEAR(r.mass.d_eq, c.mass.d_eq, 1e-15);
  ASSERT_EQ(r.spheres.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_TRUE(r.spheres[i].center == c.spheres[i].center) << i;
    EXPECT_EQ(r.spheres[i].radius, c.spheres[i].radius) << i;
  }
  EXPECT_EQ(r.metrics.iou, c.metrics.iou);
  EXPECT_EQ(r.metrics.volume_ratio, c.metrics.volume_ratio);
  EXPECT_EQ(r.metrics.hausdorff, c.metrics.hausdorff);
  EXPECT_EQ(r.metrics.mean_distance, c.metrics.mean_distance);
  EXPECT_EQ(r.metrics.d_eq, c.metrics.d_eq);
  EXPECT_EQ(r.metrics.inertia_error, c.metrics.inertia_error);
  EXPECT_EQ(r.metrics.axis_angle_deg, c.metrics.axis_angle_deg);
  EXPECT_EQ(r.metrics.min_radius, c.metrics.min_radius);
  EXPECT_EQ(r.metrics.n_spheres, 3);
  EXPECT_EQ(r.metrics.seconds, c.metrics.seconds);
  expectSameMass(r.metrics.union_mass, c.metrics.union_mass);
  EXPECT_EQ(r.method, "default");
  EXPECT_EQ(nlohmann::json::parse(r.options_json), nlohmann::json::parse(c.options_json));
  EXPECT_EQ(r.seed, c.seed);

  // The document has exactly the contract's fields, with the principal axes one per row.
  const nlohmann::json doc = nlohmann::json::parse(readFile(path));
  EXPECT_EQ(doc["format"], "clumpkit-clump");
  EXPECT_EQ(doc["version"], 1);
  for (const char* key : {"source", "mass_properties", "spheres", "metrics", "generator"})
    EXPECT_TRUE(doc.contains(key)) << key;
  EXPECT_EQ(doc["mass_properties"]["principal_axes"][0], nlohmann::json::parse("[0, 0, -1]"));
  EXPECT_EQ(doc["spheres"][0]["radius"].get<double>(), 0.1 + 0.2);
  EXPECT_NE(readFile(path).find("0.30000000000000004"), std::string::npos) << "17 significant digits";
  // No temporary file is left next to it.
  int files = 0;
  for (const auto& e : fs::directory_iterator(dir)) files += e.is_regular_file();
  EXPECT_EQ(files, 1);
}

TEST(ClumpJson, NonFiniteMetricsAreWrittenAsNull) {
  const fs::path dir = clumpkit::test::scratchDir("io_json_null");
  cc::ClumpTemplate c = awkwardClump();
  c.metrics.axis_angle_deg = std::numeric_limits<double>::quiet_NaN();
  const std::string path = (dir / "c.json").string();
  cc::writeClumpJson(c, path);
  EXPECT_TRUE(nlohmann::json::parse(readFile(path))["metrics"]["axis_angle_deg"].is_null());
  EXPECT_TRUE(std::isnan(cc::readClumpJson(path).metrics.axis_angle_deg));
}

TEST(ClumpJson, ValidationNamesTheFileAndTheField) {
  const fs::path dir = clumpkit::test::scratchDir("io_json_bad");
  const std::string good = cc::clumpJsonText(awkwardClump());
  auto expectError = [&](const std::string& name, const std::string& text, const std::string& needle) {
    const fs::path p = dir / name;
    writeFile(p, text);
    try {
      cc::readClumpJson(p.string());
      ADD_FAILURE() << name << ": no error";
    } catch (const cc::Error& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(p.string()), std::string::npos) << what;
      EXPECT_NE(what.find(needle), std::string::npos) << what;
    }
  };
  auto edit = [&](auto change) {
    nlohmann::json j = nlohmann::json::parse(good);
    change(j);
    return j.dump();
  };
  expectError("garbage.json", "not json {", "not valid JSON");
  expectError("truncated.json", good.substr(0, good.size() / 2), "not valid JSON");
  expectError("array.json", "[1, 2]", "not a clumpkit-clump file");
  expectError("format.json", edit([](auto& j) { j["format"] = "other"; }), "'format'");
  expectError("version.json", edit([](auto& j) { j["version"] = 2; }), "'version'");
  expectError("centroid.json", edit([](auto& j) { j["mass_properties"].erase("centroid"); }),
              "'mass_properties.centroid' is missing");
  expectError("inertia.json", edit([](auto& j) {
                j["mass_properties"]["inertia_per_density"][1] = {1, 2};
              }),
              "'mass_properties.inertia_per_density[1]'");
  expectError("volume.json", edit([](auto& j) { j["mass_properties"]["volume"] = -1.0; }),
              "'mass_properties.volume' must be positive");
  expectError("radius.json", edit([](auto& j) { j["spheres"][2]["radius"] = 0.0; }), "'spheres[2].radius'");
  expectError("center.json", edit([](auto& j) { j["spheres"][1]["center"] = "here"; }),
              "'spheres[1].center'");
  expectError("empty.json", edit([](auto& j) { j["spheres"] = nlohmann::json::array(); }),
              "'spheres' is empty");
  expectError("count.json", edit([](auto& j) { j["metrics"]["n_spheres"] = 4; }), "'metrics.n_spheres'");
  expectError("seed.json", edit([](auto& j) { j["generator"]["seed"] = -3; }), "'generator.seed'");
  expectError("options.json", edit([](auto& j) { j["generator"]["options"] = 5; }), "'generator.options'");
  expectError("units.json", edit([](auto& j) { j["source"]["units"] = 1; }), "'source.units'");
  EXPECT_THROW(cc::readClumpJson((dir / "missing.json").string()), cc::Error);
}

TEST(AtomicWrite, ReplacesWholeFilesAndLeavesNothingOnFailure) {
  const fs::path dir = clumpkit::test::scratchDir("io_atomic");
  const std::string path = (dir / "out.txt").string();
  cc::writeFileAtomically(path, "first");
  cc::writeFileAtomically(path, "second, longer");
  EXPECT_EQ(readFile(path), "second, longer");
  EXPECT_THROW(cc::writeFileAtomically((dir / "no" / "such" / "dir.txt").string(), "x"), cc::Error);
  // The target is a non-empty folder: the rename fails; the folder and its content stay, no temp file stays.
  fs::create_directories(dir / "busy");
  writeFile(dir / "busy" / "keep.txt", "keep");
  EXPECT_THROW(cc::writeFileAtomically((dir / "busy").string(), "x"), cc::Error);
  EXPECT_EQ(readFile(dir / "busy" / "keep.txt"), "keep");
  int entries = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir)) ++entries;
  EXPECT_EQ(entries, 2);  // out.txt and busy/
}

TEST(Exports, EveryFormatReadsBackToTheSameSpheres) {
  const fs::path dir = clumpkit::test::scratchDir("io_exports");
  const cc::ClumpTemplate c = awkwardClump();
  const cc::Mesh mesh = tetrahedron();
  const std::string base = (dir / "stone-1").string();
  const auto& spheres = c.spheres;

  // CSV: header, then x,y,z,r exactly.
  auto written = cc::exportClump(c, mesh, cc::ExportFormat::Csv, base);
  ASSERT_EQ(written, std::vector<std::string>{base + ".csv"});
  {
    const auto ls = lines(readFile(written[0]));
    ASSERT_EQ(ls.size(), 4u);
    EXPECT_EQ(ls[0], "x,y,z,r");
    for (std::size_t i = 0; i < 3; ++i) {
      std::string row = ls[i + 1];
      for (char& ch : row) ch = ch == ',' ? ' ' : ch;
      const auto v = numbers(row);
      ASSERT_EQ(v.size(), 4u);
      EXPECT_EQ(v[0], spheres[i].center.x());
      EXPECT_EQ(v[1], spheres[i].center.y());
      EXPECT_EQ(v[2], spheres[i].center.z());
      EXPECT_EQ(v[3], spheres[i].radius);
    }
  }

  // Yade textClumps: "#format x_y_z_r_clumpId" first, '#' comments, then x y z r clumpId, no blank lines.
  written = cc::exportClump(c, mesh, cc::ExportFormat::Yade, base);
  ASSERT_EQ(written, std::vector<std::string>{base + ".yade.txt"});
  {
    const auto ls = lines(readFile(written[0]));
    ASSERT_FALSE(ls.empty());
    EXPECT_EQ(ls[0], "#format x_y_z_r_clumpId");
    std::size_t k = 0;
    for (const auto& l : ls) {
      ASSERT_FALSE(l.empty()) << "textClumps reads data[0][0] and fails on blank lines";
      if (l[0] == '#') continue;
      const auto v = numbers(l);
      ASSERT_EQ(v.size(), 5u) << l;
      ASSERT_LT(k, 3u);
      EXPECT_EQ(v[0], spheres[k].center.x());
      EXPECT_EQ(v[3], spheres[k].radius);
      EXPECT_EQ(v[4], 0.0);
      ++k;
    }
    EXPECT_EQ(k, 3u);
  }

  // LIGGGHTS multisphere file: '#' comments (skipped by the reader) and "x y z r"; the usage line states
  // nspheres, the volume and the six inertia components.
  written = cc::exportClump(c, mesh, cc::ExportFormat::Liggghts, base);
  ASSERT_EQ(written, std::vector<std::string>{base + ".liggghts.txt"});
  {
    const std::string text = readFile(written[0]);
    EXPECT_NE(text.find("nspheres 3 "), std::string::npos);
    EXPECT_NE(text.find("spheres file stone-1.liggghts.txt scale 1.0"), std::string::npos);
    std::size_t k = 0;
    for (const auto& l : lines(text)) {
      if (l.empty() || l[0] == '#') continue;
      const auto v = numbers(l);
      ASSERT_EQ(v.size(), 4u) << l;
      ASSERT_LT(k, 3u);
      EXPECT_EQ(v[1], spheres[k].center.y());
      EXPECT_EQ(v[2], spheres[k].center.z());
      EXPECT_EQ(v[3], spheres[k].radius);
      ++k;
    }
    EXPECT_EQ(k, 3u);
  }

  // PFC3D: clump template create ... pebbles N  r (x,y,z) ... volume V inertia I11 I22 I33 I12 I13 I23
  // position-centroid (x,y,z); ';' comments, '...' continuations.
  written = cc::exportClump(c, mesh, cc::ExportFormat::Pfc, base);
  ASSERT_EQ(written, std::vector<std::string>{base + ".p3dat"});
  {
    std::string command;
    for (const auto& l : lines(readFile(written[0]))) {
      if (l.empty() || l[0] == ';') continue;
      std::string part = l;
      const auto dots = part.rfind("...");
      if (dots != std::string::npos) part.erase(dots);
      command += part + " ";
    }
    EXPECT_EQ(command.rfind("clump template create name 'stone_1'", 0), 0u) << command;
    std::string flat = command;
    for (char& ch : flat)
      if (ch == '(' || ch == ')' || ch == ',') ch = ' ';
    std::stringstream s(flat);
    std::string word;
    std::vector<double> pebbles, volume, inertia, centroid;
    while (s >> word) {
      auto take = [&](std::vector<double>& out, int n) {
        for (int i = 0; i < n; ++i) {
          double v = 0;
          s >> v;
          out.push_back(v);
        }
      };
      if (word == "pebbles") {
        int n = 0;
        s >> n;
        ASSERT_EQ(n, 3);
        take(pebbles, 4 * n);
      } else if (word == "volume") {
        take(volume, 1);
      } else if (word == "inertia") {
        take(inertia, 6);
      } else if (word == "position-centroid") {
        take(centroid, 3);
      }
    }
    ASSERT_EQ(pebbles.size(), 12u);
    for (std::size_t i = 0; i < 3; ++i) {
      EXPECT_EQ(pebbles[4 * i], spheres[i].radius);  // radius first, then the position vector
      EXPECT_EQ(pebbles[4 * i + 1], spheres[i].center.x());
      EXPECT_EQ(pebbles[4 * i + 3], spheres[i].center.z());
    }
    ASSERT_EQ(volume.size(), 1u);
    EXPECT_EQ(volume[0], c.mass.volume);
    const Eigen::Matrix3d& I = c.mass.inertia;
    EXPECT_EQ(inertia, (std::vector<double>{I(0, 0), I(1, 1), I(2, 2), I(0, 1), I(0, 2), I(1, 2)}));
    EXPECT_EQ(centroid, (std::vector<double>{c.mass.centroid.x(), c.mass.centroid.y(), c.mass.centroid.z()}));
  }

  // VTU: spheres as points with radius point data; the mesh as triangles.
  written = cc::exportClump(c, mesh, cc::ExportFormat::Vtu, base);
  ASSERT_EQ(written, (std::vector<std::string>{base + ".spheres.vtu", base + ".mesh.vtu"}));
  auto dataArray = [](const std::string& xml, const std::string& name_attr) {
    const std::regex re("<DataArray[^>]*" + name_attr + "[^>]*>([^<]*)</DataArray>");
    std::smatch m;
    EXPECT_TRUE(std::regex_search(xml, m, re)) << name_attr;
    return numbers(m.size() > 1 ? m[1].str() : "");
  };
  {
    const std::string xml = readFile(written[0]);
    EXPECT_NE(xml.find("NumberOfPoints=\"3\" NumberOfCells=\"3\""), std::string::npos);
    const auto radius = dataArray(xml, "Name=\"radius\"");
    const auto points = dataArray(xml, "NumberOfComponents=\"3\"");
    const auto types = dataArray(xml, "Name=\"types\"");
    ASSERT_EQ(radius.size(), 3u);
    ASSERT_EQ(points.size(), 9u);
    for (std::size_t i = 0; i < 3; ++i) {
      EXPECT_EQ(radius[i], spheres[i].radius);
      for (int k = 0; k < 3; ++k) EXPECT_EQ(points[3 * i + k], spheres[i].center[k]);
    }
    EXPECT_EQ(types, std::vector<double>(3, 1.0));  // VTK_VERTEX
  }
  {
    const std::string xml = readFile(written[1]);
    EXPECT_NE(xml.find("NumberOfPoints=\"4\" NumberOfCells=\"4\""), std::string::npos);
    const auto points = dataArray(xml, "NumberOfComponents=\"3\"");
    const auto connectivity = dataArray(xml, "Name=\"connectivity\"");
    const auto offsets = dataArray(xml, "Name=\"offsets\"");
    const auto types = dataArray(xml, "Name=\"types\"");
    ASSERT_EQ(points.size(), 12u);
    ASSERT_EQ(connectivity.size(), 12u);
    for (int f = 0; f < 4; ++f)
      for (int k = 0; k < 3; ++k) EXPECT_EQ(connectivity[3 * f + k], mesh.F(f, k));
    for (int v = 0; v < 4; ++v)
      for (int k = 0; k < 3; ++k) EXPECT_EQ(points[3 * v + k], mesh.V(v, k));
    EXPECT_EQ(offsets, (std::vector<double>{3, 6, 9, 12}));
    EXPECT_EQ(types, std::vector<double>(4, 5.0));  // VTK_TRIANGLE
  }
  EXPECT_EQ(cc::exportFormatFromName("pfc"), cc::ExportFormat::Pfc);
  EXPECT_THROW(cc::exportFormatFromName("abaqus"), cc::Error);
  cc::ClumpTemplate empty = c;
  empty.spheres.clear();
  EXPECT_THROW(cc::exportClump(empty, mesh, cc::ExportFormat::Csv, base + "-empty"), cc::Error);
  EXPECT_FALSE(fs::exists(base + "-empty.csv"));
}

// The real readers, when installed (they are not Debian 12 build dependencies, so the tests skip otherwise).
namespace {

bool haveProgram(const std::string& name) {
  return std::system(("command -v " + name + " >/dev/null 2>&1").c_str()) == 0;
}

std::string runShell(const std::string& command) {
  std::string out;
  FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  if (!pipe) return out;
  char buffer[4096];
  for (std::size_t n; (n = fread(buffer, 1, sizeof buffer, pipe)) > 0;) out.append(buffer, n);
  pclose(pipe);
  return out;
}

cc::ClumpTemplate smallClump() {
  cc::ClumpTemplate c;
  c.source_file = "demo.stl";
  c.units = "m";
  c.method = "default";
  c.spheres = {{Eigen::Vector3d(0, 0, 0.01), 0.005},
               {Eigen::Vector3d(0.004, 0, 0.01), 0.004},
               {Eigen::Vector3d(-0.003, 0.002, 0.01), 0.0035}};
  c.mass.volume = 7e-7;
  c.mass.centroid = Eigen::Vector3d(0.0003, 0.0002, 0.01);
  c.mass.inertia << 1e-12, 1e-14, 0, 1e-14, 1.2e-12, 0, 0, 0, 1.3e-12;
  c.metrics.n_spheres = 3;
  return c;
}

}  // namespace

TEST(ExternalReaders, YadeTextClumpsBuildsOneClumpOfOurSpheres) {
  if (!haveProgram("yade")) GTEST_SKIP() << "yade is not installed";
  const fs::path dir = clumpkit::test::scratchDir("io_yade");
  const cc::ClumpTemplate c = smallClump();
  const auto files = cc::exportClump(c, tetrahedron(), cc::ExportFormat::Yade, (dir / "demo").string());
  writeFile(dir / "read.py",
            "from yade import ymport\n"
            "ymport.textClumps('" +
                files[0] +
                "')\n"
                "for b in O.bodies:\n"
                "    if b.isClump: print('CLUMP', len(b.shape.members))\n"
                "    else: print('SPHERE %.17g %.17g %.17g %.17g' % (b.shape.radius, b.state.pos[0], "
                "b.state.pos[1],"
                " b.state.pos[2]))\n");
  const std::string out = runShell("cd \"" + dir.string() + "\" && timeout 300 yade -n -x read.py");
  EXPECT_NE(out.find("CLUMP 3"), std::string::npos) << out;
  std::size_t found = 0;
  for (const auto& l : lines(out)) {
    if (l.rfind("SPHERE ", 0) != 0) continue;
    const auto v = numbers(l.substr(7));
    ASSERT_EQ(v.size(), 4u);
    ASSERT_LT(found, 3u);
    EXPECT_DOUBLE_EQ(v[0], c.spheres[found].radius);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(v[1 + k], c.spheres[found].center[k], 1e-15);
    ++found;
  }
  EXPECT_EQ(found, 3u) << out;
}

TEST(ExternalReaders, LiggghtsAcceptsTheMultisphereFileAndOurUsageLine) {
  if (!haveProgram("liggghts")) GTEST_SKIP() << "liggghts is not installed";
  const fs::path dir = clumpkit::test::scratchDir("io_liggghts");
  const cc::ClumpTemplate c = smallClump();
  const auto files = cc::exportClump(c, tetrahedron(), cc::ExportFormat::Liggghts, (dir / "demo").string());
  // Take the fix command from the file's own usage comment, with RHO = 2500 and its M and inertia filled in.
  std::string usage, values;
  for (const auto& l : lines(readFile(files[0]))) {
    if (l.rfind("# usage: ", 0) == 0) usage = l.substr(9);
    if (l.rfind("# with M = RHO * ", 0) == 0) values = l;
  }
  ASSERT_FALSE(usage.empty());
  ASSERT_FALSE(values.empty());
  const double rho = 2500;
  std::string tensor;
  {
    const auto open = values.find('('), close = values.find(')');
    ASSERT_NE(open, std::string::npos);
    for (double v : numbers(values.substr(open + 1, close - open - 1)))
      tensor += " " + std::to_string(rho * v);
  }
  auto replace = [](std::string& s, const std::string& from, const std::string& to) {
    const auto at = s.find(from);
    ASSERT_NE(at, std::string::npos) << from;
    s.replace(at, from.size(), to);
  };
  replace(usage, "RHO", std::to_string(rho));
  replace(usage, "mass M", "mass " + std::to_string(rho * c.mass.volume));
  replace(usage, " Ixx Ixy Ixz Iyy Iyz Izz", tensor);
  writeFile(
      dir / "in.test",
      "atom_style sphere\natom_modify map array\nboundary f f f\nnewton off\ncommunicate single vel yes\n"
      "units si\nregion domain block -0.05 0.05 -0.05 0.05 -0.05 0.05 units box\ncreate_box 1 domain\n"
      "neighbor 0.002 bin\nneigh_modify delay 0\n"
      "fix m1 all property/global youngsModulus peratomtype 5.e6\n"
      "fix m2 all property/global poissonsRatio peratomtype 0.45\n"
      "fix m3 all property/global coefficientRestitution peratomtypepair 1 0.3\n"
      "fix m4 all property/global coefficientFriction peratomtypepair 1 0.5\n"
      "pair_style gran model hertz tangential history\npair_coeff * *\ntimestep 0.00001\n" +
          usage + "\nfix pdd1 all particledistribution/discrete 32452843 1 pts1 1.0\nrun 1\n");
  const std::string out =
      runShell("cd \"" + dir.string() + "\" && timeout 300 liggghts -in in.test -log none");
  EXPECT_EQ(out.find("ERROR"), std::string::npos) << usage << "\n" << out;
  EXPECT_NE(out.find("Calculating the properties of the given template"), std::string::npos) << out;
  EXPECT_NE(out.find("pts1: d="), std::string::npos) << out;
}
