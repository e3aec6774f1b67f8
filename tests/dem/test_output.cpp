// SPDX-License-Identifier: GPL-3.0-or-later
// Run outputs: exact CSV columns, numbers that read back bit for bit, well-formed VTU/PVD after every frame,
// and resuming that drops the rows after the checkpoint.
#include "clumpkit/dem/output.hpp"

#include "support.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>

namespace {

using clumpkit::test::readFile;

namespace dem = clumpkit::dem;
using dem::Vec3;

std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) out.push_back(line);
  return out;
}

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::string field;
  std::istringstream in(line);
  while (std::getline(in, field, ',')) out.push_back(field);
  return out;
}

bool sameBits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

/// A minimal XML well-formedness check: declaration, balanced tags, quoted attributes, one root.
::testing::AssertionResult wellFormedXml(const std::string& text) {
  if (text.rfind("<?xml", 0) != 0) return ::testing::AssertionFailure() << "no XML declaration";
  std::vector<std::string> stack;
  int roots = 0;
  std::size_t i = text.find("?>") + 2;
  while ((i = text.find('<', i)) != std::string::npos) {
    const std::size_t end = text.find('>', i);
    if (end == std::string::npos) return ::testing::AssertionFailure() << "unterminated tag at " << i;
    const std::string tag = text.substr(i + 1, end - i - 1);
    if (std::count(tag.begin(), tag.end(), '"') % 2 != 0)
      return ::testing::AssertionFailure() << "unbalanced quotes in <" << tag << ">";
    if (tag[0] == '/') {
      if (stack.empty() || stack.back() != tag.substr(1))
        return ::testing::AssertionFailure() << "mismatched </" << tag.substr(1) << ">";
      stack.pop_back();
    } else {
      const std::string name = tag.substr(0, tag.find_first_of(" />"));
      if (stack.empty()) ++roots;
      if (tag.back() != '/') stack.push_back(name);
    }
    i = end + 1;
  }
  if (!stack.empty()) return ::testing::AssertionFailure() << "unclosed <" << stack.back() << ">";
  if (roots != 1) return ::testing::AssertionFailure() << roots << " root elements";
  return ::testing::AssertionSuccess();
}

int countOf(const std::string& text, const std::string& what) {
  int n = 0;
  for (std::size_t i = text.find(what); i != std::string::npos; i = text.find(what, i + 1)) ++n;
  return n;
}

/// Two clumps falling onto a plane, one spinning, so positions, rotations and contacts all change.
dem::World smallWorld() {
  dem::WorldDef def;
  def.time_step = 2e-5;
  dem::World world(def);
  dem::MaterialDef stone;
  stone.normal_stiffness = 1e5;
  stone.tangential_stiffness = 5e4;
  world.addMaterial(stone);
  dem::ClumpShapeDef dimer;
  dimer.spheres = {{Vec3(-0.003, 0, 0), 0.005}, {Vec3(0.003, 0, 0), 0.005}};
  world.addShape(dimer);
  dem::ClumpDef a;
  a.position = Vec3(0, 0, 0.0052);
  a.angular_velocity = Vec3(0.3, 2.0, -1.0);
  world.addClump(a);
  dem::ClumpDef b;
  b.position = Vec3(0.02, 0.001, 0.007);
  b.velocity = Vec3(-0.05, 0, -0.2);
  world.addClump(b);
  dem::WallDef floor;
  world.addWall(floor);
  return world;
}

TEST(Output, NumbersReadBackBitForBit) {
  std::mt19937_64 random(42);
  std::uniform_real_distribution<double> exponent(-300, 300), mantissa(-1, 1);
  for (int i = 0; i < 20000; ++i) {
    const double x = mantissa(random) * std::pow(10.0, exponent(random));
    const std::string text = dem::formatNumber(x);
    EXPECT_TRUE(sameBits(std::strtod(text.c_str(), nullptr), x)) << text;
  }
  for (double x : {0.0, -0.0, 1.0 / 3.0, 0.1, 2650.0, 1e-310, 1.7976931348623157e308})
    EXPECT_TRUE(sameBits(std::strtod(dem::formatNumber(x).c_str(), nullptr), x)) << dem::formatNumber(x);
  EXPECT_EQ(dem::formatNumber(0.1), "0.10000000000000001");  // 17 significant digits
}

TEST(Output, HeadersAreExactlyTheContract) {
  EXPECT_STREQ(
      dem::kEnergyCsvHeader,
      "step,time,kinetic_translational,kinetic_rotational,potential_gravity,elastic,dissipated_damping,"
      "dissipated_friction,wall_work,momentum_x,momentum_y,momentum_z,angular_momentum_x,"
      "angular_momentum_y,angular_momentum_z");
  EXPECT_STREQ(dem::kTrajectoryCsvHeader, "step,time,id,x,y,z,qw,qx,qy,qz,vx,vy,vz,wx,wy,wz");
  dem::EnergyReport e;
  e.kinetic_translational = 1.0 / 3.0;
  e.wall_work = -2.5e-7;
  e.angular_momentum = Vec3(1e-20, -3, 7.25);
  const auto fields = split(dem::energyCsvRow(12, 0.125, e));
  ASSERT_EQ(fields.size(), 15u);
  EXPECT_EQ(fields[0], "12");
  EXPECT_TRUE(sameBits(std::stod(fields[2]), 1.0 / 3.0));
  EXPECT_TRUE(sameBits(std::stod(fields[8]), -2.5e-7));
  EXPECT_TRUE(sameBits(std::stod(fields[12]), 1e-20));
}

TEST(Output, AtomicWritesReplaceWholeFilesAndLeaveNoTemporaries) {
  const auto dir = clumpkit::test::scratchDir("output_atomic");
  const auto path = dir / "summary.json";
  dem::writeFileAtomically(path.string(), "first");
  dem::writeFileAtomically(path.string(), "second, longer");
  EXPECT_EQ(readFile(path), "second, longer");
  int files = 0;
  for ([[maybe_unused]] const auto& entry : std::filesystem::directory_iterator(dir)) ++files;
  EXPECT_EQ(files, 1);
  EXPECT_THROW(dem::writeFileAtomically((dir / "no/such/folder/x").string(), "x"), dem::Error);
}

TEST(Output, CsvRowsReadBackExactlyAndPvdIsValidAfterEveryFrame) {
  const auto dir = clumpkit::test::scratchDir("output_world");
  dem::World world = smallWorld();
  dem::OutputOptions options;
  options.every = 50;
  options.vtu = true;
  dem::OutputWriter writer(dir.string(), options);
  int frames = 0;
  for (int block = 0; block <= 6; ++block) {
    if (block > 0)
      for (int i = 0; i < 50; ++i) world.step();
    writer.write(world);
    ++frames;
    for (const char* pvd : {"particles.pvd", "contacts.pvd", "walls.pvd"}) {
      const std::string text = readFile(dir / pvd);
      EXPECT_TRUE(wellFormedXml(text)) << pvd << " after frame " << frames;
      EXPECT_EQ(countOf(text, "<DataSet "), frames) << pvd;
    }
  }
  // Every frame the collections name exists and is well-formed, with one point per member sphere.
  const dem::PvdCollection collection = dem::PvdCollection::read((dir / "particles.pvd").string());
  ASSERT_EQ(collection.frames().size(), static_cast<std::size_t>(frames));
  for (const auto& frame : collection.frames()) {
    const std::string vtu = readFile(dir / frame.file);
    EXPECT_TRUE(wellFormedXml(vtu)) << frame.file;
    EXPECT_NE(vtu.find("NumberOfPoints=\"4\""), std::string::npos) << frame.file;
    for (const char* array : {"Name=\"radius\"", "Name=\"clump_id\"", "Name=\"velocity\"", "Name=\"force\""})
      EXPECT_NE(vtu.find(array), std::string::npos) << array;
  }
  EXPECT_TRUE(wellFormedXml(dem::wallsVtu(world)));
  const std::string contacts = dem::contactsVtu(world);
  EXPECT_TRUE(wellFormedXml(contacts));
  EXPECT_NE(contacts.find("Name=\"force_magnitude\""), std::string::npos);
  EXPECT_GT(world.contacts().size(), 0u) << "the scene should be in contact by now";
  EXPECT_NE(contacts.find("NumberOfCells=\"" + std::to_string(world.contacts().size()) + "\""),
            std::string::npos);

  const auto energy = lines(readFile(dir / "energy.csv"));
  ASSERT_EQ(energy.size(), 1u + frames);
  EXPECT_EQ(energy[0], dem::kEnergyCsvHeader);
  const auto last = split(energy.back());
  ASSERT_EQ(last.size(), 15u);
  EXPECT_EQ(std::stoll(last[0]), world.stepCount());
  const dem::EnergyReport e = world.energy();
  EXPECT_TRUE(sameBits(std::stod(last[1]), world.time()));
  EXPECT_TRUE(sameBits(std::stod(last[2]), e.kinetic_translational));
  EXPECT_TRUE(sameBits(std::stod(last[3]), e.kinetic_rotational));
  EXPECT_TRUE(sameBits(std::stod(last[4]), e.potential_gravity));
  EXPECT_TRUE(sameBits(std::stod(last[9]), e.momentum.x()));
  EXPECT_TRUE(sameBits(std::stod(last[14]), e.angular_momentum.z()));

  const auto trajectory = lines(readFile(dir / "trajectory.csv"));
  ASSERT_EQ(trajectory.size(), 1u + 2u * frames);
  EXPECT_EQ(trajectory[0], dem::kTrajectoryCsvHeader);
  for (int id = 0; id < 2; ++id) {
    const auto f = split(trajectory[trajectory.size() - 2 + id]);
    ASSERT_EQ(f.size(), 16u);
    EXPECT_EQ(std::stoll(f[0]), world.stepCount());
    EXPECT_EQ(std::stoi(f[2]), id);
    const Vec3 x = world.position(id), v = world.velocity(id), w = world.angularVelocity(id);
    const dem::Quat q = world.orientation(id);
    const double expected[] = {x.x(), x.y(), x.z(), q.w(), q.x(), q.y(), q.z(),
                               v.x(), v.y(), v.z(), w.x(), w.y(), w.z()};
    for (int c = 0; c < 13; ++c)
      EXPECT_TRUE(sameBits(std::stod(f[3 + c]), expected[c])) << "column " << 3 + c;
  }
}

TEST(Output, ResumingDropsRowsAndFramesAfterTheCheckpointStep) {
  const auto dir = clumpkit::test::scratchDir("output_resume");
  dem::World world = smallWorld();
  dem::OutputOptions options;
  options.every = 10;
  options.vtu = true;
  {
    dem::OutputWriter writer(dir.string(), options);
    for (int block = 0; block <= 5; ++block) {
      if (block > 0)
        for (int i = 0; i < 10; ++i) world.step();
      writer.write(world);
    }
  }
  // A kill in the middle of a row leaves a line without its newline.
  std::ofstream(dir / "energy.csv", std::ios::app) << "60,0.0012,1.5";
  { dem::OutputWriter resumed(dir.string(), options, 20); }
  const auto energy = lines(readFile(dir / "energy.csv"));
  ASSERT_EQ(energy.size(), 4u);  // header + steps 0, 10, 20
  EXPECT_EQ(split(energy.back())[0], "20");
  const auto trajectory = lines(readFile(dir / "trajectory.csv"));
  ASSERT_EQ(trajectory.size(), 1u + 3u * 2u);
  const auto frames = dem::PvdCollection::read((dir / "particles.pvd").string()).frames();
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_EQ(frames.back().step, 20);
  EXPECT_TRUE(wellFormedXml(readFile(dir / "particles.pvd")));
}

}  // namespace
