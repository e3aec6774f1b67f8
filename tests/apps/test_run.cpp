// SPDX-License-Identifier: GPL-3.0-or-later
// `clumpkit run`: exit codes 0/2/3, checkpoint + resume equals the uninterrupted run byte for byte, and a
// failed or killed run keeps valid outputs.
#include "support.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstdlib>
#include <fstream>
#include <sstream>

namespace {

using clumpkit::test::readFile;

using clumpkit::test::runClumpkit;
using clumpkit::test::scratchDir;
using nlohmann::json;
namespace fs = std::filesystem;

int lineCount(const std::string& text) {
  return static_cast<int>(std::count(text.begin(), text.end(), '\n'));
}

std::string quoted(const fs::path& path) { return "\"" + path.string() + "\""; }

/// The drop example, shortened, with outputs and checkpoints at fixed steps.
json dropScene(std::int64_t steps, std::int64_t every, std::int64_t checkpoint_every) {
  std::ifstream in(clumpkit::test::sourceDir() / "data/scenes/drop.json");
  json scene = json::parse(in);
  scene.erase("duration");
  scene["time_step"] = 2e-5;
  scene["steps"] = steps;
  scene["output"] = {{"every", every},
                     {"energy", true},
                     {"trajectory", true},
                     {"vtu", true},
                     {"checkpoint_every", checkpoint_every}};
  return scene;
}

fs::path writeScene(const fs::path& dir, const json& scene, const std::string& name = "scene.json") {
  const fs::path path = dir / name;
  std::ofstream(path) << scene.dump(2);
  return path;
}

TEST(RunCommand, ExampleSceneRunsAndWritesEveryOutput) {
  const fs::path dir = scratchDir("run_example");
  const auto result = runClumpkit("run " + quoted(clumpkit::test::sourceDir() / "data/scenes/drop.json") +
                                  " -o " + quoted(dir / "out"));
  ASSERT_EQ(result.exit_code, 0) << result.output;
  EXPECT_NE(result.output.find("time step: auto = "), std::string::npos) << result.output;
  const std::string energy = readFile(dir / "out/energy.csv");
  ASSERT_FALSE(energy.empty());
  EXPECT_EQ(
      energy.substr(0, energy.find('\n')),
      "step,time,kinetic_translational,kinetic_rotational,potential_gravity,elastic,dissipated_damping,"
      "dissipated_friction,wall_work,momentum_x,momentum_y,momentum_z,angular_momentum_x,angular_momentum_y,"
      "angular_momentum_z");
  EXPECT_GT(lineCount(energy), 10);
  EXPECT_GT(lineCount(readFile(dir / "out/trajectory.csv")), 4 * 10);
  for (const char* file : {"particles.pvd", "walls.pvd", "contacts.pvd", "checkpoint.bin"})
    EXPECT_TRUE(fs::exists(dir / "out" / file)) << file;
  // The clumps were dropped from rest onto the plane: by the end they have landed (contacts) and
  // most of the potential energy lost went into dissipation, none was created.
  std::istringstream rows(energy);
  std::string line, last;
  while (std::getline(rows, line)) last = line;
  std::vector<double> v;
  std::istringstream fields(last);
  for (std::string f; std::getline(fields, f, ',');) v.push_back(std::stod(f));
  ASSERT_EQ(v.size(), 15u);
  EXPECT_GT(v[6] + v[7], 0.0) << "dissipated energy";
}

TEST(RunCommand, BadSceneExitsTwoAndNamesTheJsonPath) {
  const fs::path dir = scratchDir("run_bad");
  json scene = dropScene(100, 50, 0);
  scene["materials"]["stone"]["frictoin"] = 0.5;
  auto result = runClumpkit("run " + quoted(writeScene(dir, scene)) + " -o " + quoted(dir / "out"));
  EXPECT_EQ(result.exit_code, 2) << result.output;
  EXPECT_NE(result.output.find("scene.json: /materials/stone/frictoin: unknown key"), std::string::npos)
      << result.output;
  EXPECT_FALSE(fs::exists(dir / "out/energy.csv"));

  scene = dropScene(100, 50, 0);
  scene["clumps"][2]["template"] = "trimer";
  result = runClumpkit("run " + quoted(writeScene(dir, scene)) + " -o " + quoted(dir / "out"));
  EXPECT_EQ(result.exit_code, 2) << result.output;
  EXPECT_NE(result.output.find("/clumps/2/template: unknown template \"trimer\""), std::string::npos)
      << result.output;

  result = runClumpkit("run " + quoted(dir / "no_such_scene.json"));
  EXPECT_EQ(result.exit_code, 2) << result.output;

  std::ofstream(dir / "broken.json") << "{\"steps\": 10,";
  result = runClumpkit("run " + quoted(dir / "broken.json") + " -o " + quoted(dir / "out"));
  EXPECT_EQ(result.exit_code, 2) << result.output;
  EXPECT_NE(result.output.find("broken.json: invalid JSON"), std::string::npos) << result.output;
}

TEST(RunCommand, UnstableTimeStepStopsWithExitThreeAndKeepsOutputs) {
  const fs::path dir = scratchDir("run_unstable");
  json scene = dropScene(20000, 10, 0);
  // Stiff contacts, a step far above the stability estimate, and clumps already touching the floor.
  scene["materials"]["stone"]["normal_stiffness"] = 1e8;
  scene["materials"]["stone"]["tangential_stiffness"] = 5e7;
  scene["time_step"] = 2e-4;
  for (auto& clump : scene["clumps"]) clump["position"][2] = 0.0055;
  const auto result = runClumpkit("run " + quoted(writeScene(dir, scene)) + " -o " + quoted(dir / "out"));
  ASSERT_EQ(result.exit_code, 3) << result.output;
  EXPECT_NE(result.output.find("warning: time step"), std::string::npos) << result.output;
  EXPECT_NE(result.output.find("run stopped: step "), std::string::npos) << result.output;
  EXPECT_NE(result.output.find("clump "), std::string::npos) << result.output;
  EXPECT_NE(result.output.find("is above the stability estimate"), std::string::npos) << result.output;
  EXPECT_NE(result.output.find("normal_stiffness 1e+08 N/m"), std::string::npos) << result.output;
  // What was written before the failure is intact: complete rows, a valid collection.
  const std::string energy = readFile(dir / "out/energy.csv");
  EXPECT_GE(lineCount(energy), 2);
  EXPECT_EQ(energy.back(), '\n');
  const std::string pvd = readFile(dir / "out/particles.pvd");
  EXPECT_NE(pvd.find("</VTKFile>"), std::string::npos);
}

TEST(RunCommand, OverlapBeyondTheLimitStopsWithExitThree) {
  const fs::path dir = scratchDir("run_overlap");
  json scene = dropScene(20000, 100, 0);
  // Very soft contacts hit fast: the overlap would reach several radii (speed x sqrt(mass / stiffness)).
  scene["materials"]["stone"]["normal_stiffness"] = 50.0;
  scene["materials"]["stone"]["tangential_stiffness"] = 25.0;
  scene["time_step"] = "auto";
  scene["clumps"] = json::array({scene["clumps"][0]});
  scene["clumps"][0]["position"] = {0, 0, 0.006};
  scene["clumps"][0]["velocity"] = {0, 0, -3};
  const auto result = runClumpkit("run " + quoted(writeScene(dir, scene)) + " -o " + quoted(dir / "out"));
  ASSERT_EQ(result.exit_code, 3) << result.output;
  EXPECT_NE(result.output.find("clump 0 overlaps by"), std::string::npos) << result.output;
  EXPECT_NE(result.output.find("max_overlap_ratio 0.5"), std::string::npos) << result.output;
  EXPECT_NE(result.output.find("contact too soft or impact too fast"), std::string::npos) << result.output;
  // The failing state is written as the last row, for a look at what went wrong.
  const std::string energy = readFile(dir / "out/energy.csv");
  EXPECT_GE(lineCount(energy), 2);
  EXPECT_EQ(energy.back(), '\n');
}

TEST(RunCommand, ResumeFromCheckpointEqualsTheUninterruptedRunByteForByte) {
  const fs::path dir = scratchDir("run_resume");
  const fs::path scene = writeScene(dir, dropScene(3500, 250, 1000));
  auto result = runClumpkit("run " + quoted(scene) + " -o " + quoted(dir / "full"));
  ASSERT_EQ(result.exit_code, 0) << result.output;

  // An interrupted run: the same folder as it was at the checkpoint (step 3000), plus rows written after
  // it and one cut short by the kill.
  fs::create_directories(dir / "cut");
  fs::copy(dir / "full", dir / "cut", fs::copy_options::recursive);
  for (const char* name : {"energy.csv", "trajectory.csv"}) {
    std::string text = readFile(dir / "full" / name);
    text.erase(text.size() - 120);  // the last row(s), part of a line included
    std::ofstream(dir / "cut" / name, std::ios::binary | std::ios::trunc) << text;
  }
  result = runClumpkit("run " + quoted(scene) + " -o " + quoted(dir / "cut") + " --resume " +
                       quoted(dir / "cut/checkpoint.bin"));
  ASSERT_EQ(result.exit_code, 0) << result.output;
  EXPECT_NE(result.output.find("resumed from"), std::string::npos) << result.output;
  for (const char* name : {"energy.csv", "trajectory.csv", "particles.pvd", "contacts.pvd", "walls.pvd",
                           "vtu/particles_0000003500.vtu", "vtu/contacts_0000003250.vtu", "checkpoint.bin"})
    EXPECT_EQ(readFile(dir / "cut" / name), readFile(dir / "full" / name)) << name;

  // A checkpoint of another scene is refused (exit 2).
  json other = dropScene(3500, 250, 1000);
  other["clumps"].erase(0);
  result = runClumpkit("run " + quoted(writeScene(dir, other, "other.json")) + " -o " +
                       quoted(dir / "other") + " --resume " + quoted(dir / "full/checkpoint.bin"));
  EXPECT_EQ(result.exit_code, 2) << result.output;
  EXPECT_NE(result.output.find("checkpoint of a different scene"), std::string::npos) << result.output;
}

TEST(RunCommand, KilledRunStaysViewableAndResumesToTheSameResult) {
  const fs::path dir = scratchDir("run_killed");
  // Long enough that the kill always lands mid-run, even on a fast machine.
  const std::int64_t total = 600000;
  const fs::path scene = writeScene(dir, dropScene(total, 5000, 5000));
  // Kill -9 soon after the first checkpoint appears.
  const fs::path out = dir / "killed";
  const std::string command = "\"" + std::string(CLUMPKIT_EXE) + "\" run " + quoted(scene) + " -o " +
                              quoted(out) + " > /dev/null 2>&1 & pid=$!; for i in $(seq 1 600); do [ -f " +
                              quoted(out / "checkpoint.bin") + " ] && break; sleep 0.02; done; sleep 0.1; " +
                              "kill -9 $pid 2>/dev/null; wait $pid 2>/dev/null; true";
  ASSERT_EQ(std::system(command.c_str()), 0);
  const std::string pvd = readFile(out / "particles.pvd");
  ASSERT_FALSE(pvd.empty());
  EXPECT_NE(pvd.find("</VTKFile>"), std::string::npos) << "the collection is whole after a kill";
  const std::string energy = readFile(out / "energy.csv");
  EXPECT_EQ(energy.rfind("step,time,", 0), 0u);
  const std::size_t last_row = energy.rfind('\n', energy.size() - 2);
  const std::int64_t last_step = std::stoll(energy.substr(last_row + 1));
  EXPECT_LT(last_step, total) << "the run finished before it could be killed";
  ASSERT_TRUE(fs::exists(out / "checkpoint.bin"));

  auto result = runClumpkit("run " + quoted(scene) + " -o " + quoted(out) + " --resume " +
                            quoted(out / "checkpoint.bin"));
  ASSERT_EQ(result.exit_code, 0) << result.output;
  result = runClumpkit("run " + quoted(scene) + " -o " + quoted(dir / "full"));
  ASSERT_EQ(result.exit_code, 0) << result.output;
  for (const char* name : {"energy.csv", "trajectory.csv", "particles.pvd", "contacts.pvd", "checkpoint.bin"})
    EXPECT_EQ(readFile(out / name), readFile(dir / "full" / name)) << name;
}

}  // namespace
