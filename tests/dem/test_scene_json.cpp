// SPDX-License-Identifier: GPL-3.0-or-later
// The scene JSON reader: every bad-field class names the file and the JSON pointer; units; overrides.
#include "clumpkit/dem/scene_json.hpp"

#include "support.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <fstream>

namespace {

using clumpkit::dem::Error;
using clumpkit::dem::Scene;
using nlohmann::json;
namespace dem = clumpkit::dem;

json baseScene() {
  return json::parse(R"({
    "gravity": [0, 0, -9.81],
    "time_step": 1e-5,
    "steps": 1000,
    "materials": {"stone": {"density": 2650, "contact": "linear", "normal_stiffness": 1e6,
                            "tangential_stiffness": 5e5, "friction": 0.5, "restitution": 0.5}},
    "templates": {"b": {"spheres": [{"center": [0, 0, 0], "radius": 0.01},
                                    {"center": [0.01, 0, 0], "radius": 0.008}]}},
    "clumps": [{"template": "b", "material": "stone", "position": [0, 0, 0.05]}],
    "walls": [{"type": "plane", "point": [0, 0, 0], "normal": [0, 0, 1], "material": "stone"}],
    "output": {"every": 100, "energy": true, "trajectory": true, "vtu": false, "checkpoint_every": 0}
  })");
}

Scene parse(const json& scene, const std::string& base_dir = ".") {
  return dem::parseScene(scene.dump(), "scene.json", base_dir);
}

/// Parses and returns the error message ("" if it parsed).
std::string errorOf(const json& scene, const std::string& base_dir = ".") {
  try {
    parse(scene, base_dir);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

const dem::ClumpShapeDef& shapeNamed(const Scene& scene, const std::string& name) {
  for (const dem::ClumpShapeDef& shape : scene.shapes)
    if (shape.name == name) return shape;
  throw std::runtime_error("no template " + name);
}

json with(json scene, const std::string& pointer, const json& value) {
  scene[json::json_pointer(pointer)] = value;
  return scene;
}

json without(json scene, const std::string& pointer) {
  const json::json_pointer p(pointer);
  scene[p.parent_pointer()].erase(p.back());
  return scene;
}

TEST(SceneJson, ParsesTheBaseScene) {
  const Scene s = parse(baseScene());
  EXPECT_EQ(s.file, "scene.json");
  EXPECT_DOUBLE_EQ(s.world.time_step, 1e-5);
  EXPECT_EQ(s.steps, 1000);
  EXPECT_EQ(s.world.gravity, dem::Vec3(0, 0, -9.81));
  json weightless = baseScene();
  weightless.erase("gravity");
  EXPECT_EQ(parse(weightless).world.gravity, dem::Vec3::Zero());  // no key, no gravity
  ASSERT_EQ(s.materials.size(), 1u);
  EXPECT_EQ(s.materials[0].name, "stone");
  EXPECT_EQ(s.materials[0].density, 2650.0);
  ASSERT_EQ(s.shapes.size(), 1u);
  ASSERT_EQ(s.shapes[0].spheres.size(), 2u);
  EXPECT_EQ(s.shapes[0].spheres[1].radius, 0.008);
  EXPECT_LE(s.shapes[0].volume, 0.0);  // no overrides: the World computes the union
  EXPECT_EQ(s.shapes[0].mass, 0.0);
  ASSERT_EQ(s.clumps.size(), 1u);
  EXPECT_EQ(s.clumps[0].position, dem::Vec3(0, 0, 0.05));
  EXPECT_EQ(s.clumps[0].orientation.coeffs(), dem::Quat::Identity().coeffs());
  ASSERT_EQ(s.walls.size(), 1u);
  EXPECT_EQ(s.walls[0].type, dem::WallType::Plane);
  EXPECT_EQ(s.output.every, 100);
  EXPECT_TRUE(s.output.trajectory);
  EXPECT_FALSE(s.output.vtu);
  EXPECT_EQ(s.stepsFor(1.0), 1000);
}

TEST(SceneJson, AutoTimeStepAndDuration) {
  json scene = with(without(baseScene(), "/steps"), "/duration", 0.01);
  scene["time_step"] = "auto";
  const Scene s = parse(scene);
  EXPECT_TRUE(s.autoTimeStep());
  EXPECT_EQ(s.stepsFor(1e-5), 1000);  // exact multiple: no extra step from round-off
  EXPECT_EQ(s.stepsFor(3e-5), 334);   // ceil
}

TEST(SceneJson, SkinIsAutomaticUnlessGiven) {
  EXPECT_EQ(parse(baseScene()).world.verlet_skin, 0.0);  // 0: libdem's automatic skin
  EXPECT_EQ(parse(with(baseScene(), "/verlet_skin", "auto")).world.verlet_skin, 0.0);
  EXPECT_EQ(parse(with(baseScene(), "/verlet_skin", 2e-4)).world.verlet_skin, 2e-4);
}

struct BadField {
  const char* name;
  std::string pointer;  ///< where to put `value` ("" = use `scene` as is)
  json value;
  std::string expected;  ///< full "file: pointer: message" prefix
};

TEST(SceneJson, EveryBadFieldClassNamesItsJsonPath) {
  const std::vector<BadField> cases = {
      {"negative", "/materials/stone/density", -1,
       "scene.json: /materials/stone/density: must be a positive number"},
      {"wrong type", "/materials/stone/friction", "high",
       "scene.json: /materials/stone/friction: must be a non-negative"},
      {"vector element type", "/gravity/1", "x", "scene.json: /gravity/1: must be a number"},
      {"vector size", "/clumps/0/position", json::array({1, 2}),
       "scene.json: /clumps/0/position: must be an array of 3 numbers"},
      {"unknown top-level key", "/gravty", json::array({0, 0, -9.81}), "scene.json: /gravty: unknown key"},
      {"unknown material key", "/materials/stone/frition", 0.3,
       "scene.json: /materials/stone/frition: unknown key"},
      {"hertz key on linear", "/materials/stone/youngs_modulus", 1e9,
       "scene.json: /materials/stone/youngs_modulus: unknown key"},
      {"unknown template", "/clumps/0/template", "c",
       "scene.json: /clumps/0/template: unknown template \"c\""},
      {"unknown material", "/clumps/0/material", "glass", "scene.json: /clumps/0/material: unknown material"},
      {"wall material", "/walls/0/material", "glass", "scene.json: /walls/0/material: unknown material"},
      {"time step word", "/time_step", "fast",
       "scene.json: /time_step: must be a positive number (s) or \"auto\""},
      {"time step zero", "/time_step", 0, "scene.json: /time_step: must be a positive number"},
      {"skin word", "/verlet_skin", "thin",
       "scene.json: /verlet_skin: must be a positive number (m) or \"auto\""},
      {"skin zero", "/verlet_skin", 0, "scene.json: /verlet_skin: must be a positive number (m) or \"auto\""},
      {"steps fraction", "/steps", 10.5, "scene.json: /steps: must be a positive integer"},
      {"steps and duration", "/duration", 1.0, "scene.json: /duration: give either"},
      {"output every", "/output/every", 0, "scene.json: /output/every: must be a positive integer"},
      {"output flag", "/output/vtu", "yes", "scene.json: /output/vtu: must be true or false"},
      {"output key", "/output/evry", 10, "scene.json: /output/evry: unknown key"},
      {"wall type", "/walls/0/type", "sphere", "scene.json: /walls/0/type: must be \"plane\", \"disk\" or"},
      {"wall normal", "/walls/0/normal", json::array({0, 0, 0}),
       "scene.json: /walls/0/normal: must be a non-zero"},
      {"restitution", "/materials/stone/restitution", 1.5,
       "scene.json: /materials/stone/restitution: must be in"},
      {"contact law", "/materials/stone/contact", "jkr", "scene.json: /materials/stone/contact: must be"},
      {"orientation", "/clumps/0/orientation", json::array({1, 1, 0, 0}),
       "scene.json: /clumps/0/orientation: must be a unit quaternion"},
      {"sphere radius", "/templates/b/spheres/1/radius", 0,
       "scene.json: /templates/b/spheres/1/radius: must be a positive"},
      {"sphere key", "/templates/b/spheres/0/centre", json::array({0, 0, 0}),
       "scene.json: /templates/b/spheres/0/centre: unknown key"},
      {"clumps type", "/clumps", json::object(), "scene.json: /clumps: must be an array"},
      {"escaped name", "/materials/a~1b", json::object({{"density", -2}}),
       "scene.json: /materials/a~1b/density: must be a positive number"},
      {"motion type", "/walls/0/motion", json::object({{"type", "wobble"}}),
       "scene.json: /walls/0/motion/type: must be"},
      {"motion key", "/walls/0/motion", json::object({{"type", "velocity"}, {"speed", 1}}),
       "scene.json: /walls/0/motion/speed: unknown key"},
      {"servo area", "/walls/0/motion", json::object({{"type", "servo"}, {"target_pressure", 6e5}}),
       "scene.json: /walls/0/motion/area: missing"},
      {"servo target", "/walls/0/motion", json::object({{"type", "servo"}}),
       "scene.json: /walls/0/motion: servo needs"},
      {"inertia not symmetric", "/templates/b",
       json::parse(R"({"spheres": [{"center": [0,0,0], "radius": 0.01}], "mass": 1, "centroid": [0,0,0],
                      "inertia": [[1,0.5,0],[0,1,0],[0,0,1]]})"),
       "scene.json: /templates/b/inertia: must be symmetric"},
      {"inertia impossible", "/templates/b",
       json::parse(R"({"spheres": [{"center": [0,0,0], "radius": 0.01}], "mass": 1, "centroid": [0,0,0],
                      "inertia": [[1,0,0],[0,1,0],[0,0,3]]})"),
       "scene.json: /templates/b/inertia: principal moments"},
      {"partial inline override", "/templates/b",
       json::parse(R"({"spheres": [{"center": [0,0,0], "radius": 0.01}], "mass": 1, "centroid": [0,0,0]})"),
       "scene.json: /templates/b/inertia: missing"},
      {"template without spheres", "/templates/b", json::object(),
       "scene.json: /templates/b: needs \"file\""},
      {"missing template file", "/templates/b", json::object({{"file", "nope.clump.json"}}),
       "scene.json: /templates/b/file: template file"},
  };
  for (const BadField& c : cases) {
    const std::string message = errorOf(with(baseScene(), c.pointer, c.value));
    EXPECT_EQ(message.rfind(c.expected, 0), 0u) << c.name << ": got \"" << message << "\"";
  }
}

TEST(SceneJson, MissingRequiredKeysAreNamed) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"/clumps/0/position", "scene.json: /clumps/0/position: missing required key"},
      {"/clumps/0/template", "scene.json: /clumps/0/template: missing required key"},
      {"/materials/stone/density", "scene.json: /materials/stone/density: missing required key"},
      {"/walls/0/normal", "scene.json: /walls/0/normal: missing required key"},
      {"/time_step", "scene.json: /time_step: missing required key"},
      {"/steps", "scene.json: /steps: missing required key"},
      {"/templates", "scene.json: /templates: missing required key"},
  };
  for (const auto& [pointer, expected] : cases) {
    const std::string message = errorOf(without(baseScene(), pointer));
    EXPECT_EQ(message.rfind(expected, 0), 0u) << pointer << ": got \"" << message << "\"";
  }
}

TEST(SceneJson, InvalidJsonNamesTheFileAndLine) {
  try {
    dem::parseScene("{\n  \"steps\": 10,\n  oops\n}", "scene.json", ".");
    FAIL() << "parsed invalid JSON";
  } catch (const Error& e) {
    const std::string message = e.what();
    EXPECT_EQ(message.rfind("scene.json: invalid JSON", 0), 0u) << message;
    EXPECT_NE(message.find("line 3"), std::string::npos) << message;
  }
}

TEST(SceneJson, InlineOverridesAreTakenAsGiven) {
  json scene = baseScene();
  scene["templates"]["b"]["mass"] = 0.25;
  scene["templates"]["b"]["centroid"] = {0.004, 0.001, -0.002};
  scene["templates"]["b"]["inertia"] = {{2e-5, 1e-6, 0}, {1e-6, 3e-5, -2e-6}, {0, -2e-6, 4e-5}};
  const Scene s = parse(scene);
  const dem::ClumpShapeDef& shape = s.shapes.at(0);
  EXPECT_EQ(shape.mass, 0.25);
  EXPECT_EQ(shape.centroid, dem::Vec3(0.004, 0.001, -0.002));
  dem::Mat3 expected;
  expected << 2e-5, 1e-6, 0, 1e-6, 3e-5, -2e-6, 0, -2e-6, 4e-5;
  EXPECT_EQ(shape.inertia, expected);  // not diagonal: kept as the full tensor
}

TEST(SceneJson, WallsAndMotions) {
  json scene = baseScene();
  scene["walls"] = json::parse(R"([
    {"type": "disk", "point": [0, 0, 0.1], "normal": [0, 0, -2], "radius": 0.075, "material": "stone",
     "motion": {"type": "servo", "target_pressure": 600000, "gain": 0.3, "max_speed": 0.5}},
    {"type": "cylinder", "axis_point": [0, 0, 0], "axis": [0, 0, 1], "radius": 0.075, "material": "stone",
     "motion": {"type": "rotation", "angular_velocity": [0, 0, 3.14]}},
    {"type": "plane", "point": [0, 0, 0], "normal": [0, 0, 1], "material": "stone",
     "motion": {"type": "velocity", "velocity": [0, 0, 0.01]}}])");
  const Scene s = parse(scene);
  ASSERT_EQ(s.walls.size(), 3u);
  EXPECT_EQ(s.walls[0].type, dem::WallType::Disk);
  EXPECT_EQ(s.walls[0].motion, dem::WallMotion::Servo);
  EXPECT_EQ(s.walls[0].normal, dem::Vec3(0, 0, -1));  // normalised
  EXPECT_NEAR(s.walls[0].servo_target_force, 600000 * 3.14159265358979 * 0.075 * 0.075, 1e-6);
  EXPECT_EQ(s.walls[0].servo_gain, 0.3);
  EXPECT_EQ(s.walls[1].type, dem::WallType::Cylinder);
  EXPECT_EQ(s.walls[1].motion, dem::WallMotion::Rotation);
  EXPECT_EQ(s.walls[1].angular_velocity, dem::Vec3(0, 0, 3.14));
  EXPECT_EQ(s.walls[2].motion, dem::WallMotion::Velocity);
  EXPECT_EQ(s.walls[2].velocity, dem::Vec3(0, 0, 0.01));
  // A servo cylinder changes its radius; a pressure needs the area it acts on (the radius alone is not one).
  scene["walls"][1]["motion"] = {{"type", "servo"}, {"target_force", 10}};
  const Scene radial = parse(scene);
  EXPECT_EQ(radial.walls[1].motion, dem::WallMotion::Servo);
  EXPECT_EQ(radial.walls[1].servo_target_force, 10.0);
  scene["walls"][1]["motion"] = {{"type", "servo"}, {"target_pressure", 1e5}};
  EXPECT_EQ(errorOf(scene).rfind("scene.json: /walls/1/motion/area: missing: a cylinder wall", 0), 0u)
      << errorOf(scene);
  scene["walls"][1]["motion"]["area"] = 0.02;
  EXPECT_NEAR(parse(scene).walls[1].servo_target_force, 2000.0, 1e-9);
}

void writeTemplate(const std::filesystem::path& path, const std::string& units) {
  json t = json::parse(R"({
    "format": "clumpkit-clump", "version": 1,
    "source": {"file": "stone.stl", "sha256": "00"},
    "mass_properties": {"volume": 1000, "centroid": [1, 2, 3],
                        "inertia_per_density": [[100000, 0, 0], [0, 200000, 0], [0, 0, 250000]],
                        "principal_moments_per_density": [100000, 200000, 250000],
                        "principal_axes": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]},
    "spheres": [{"center": [1, 2, 3], "radius": 5}, {"center": [4, 2, 3], "radius": 4}],
    "metrics": {"iou": 0.9}, "generator": {"method": "default", "options": {}, "seed": 1}})");
  if (!units.empty()) t["source"]["units"] = units;
  std::ofstream(path) << t.dump(2);
}

TEST(SceneJson, TemplateFileInMillimetresIsConvertedToMetres) {
  const auto dir = clumpkit::test::scratchDir("scene_json_mm");
  writeTemplate(dir / "stone.clump.json", "mm");
  json scene = baseScene();
  scene["templates"]["a"] = {{"file", "stone.clump.json"}};
  const Scene s = parse(scene, dir.string());
  ASSERT_EQ(s.shapes.size(), 2u);
  const dem::ClumpShapeDef& a = shapeNamed(s, "a");
  EXPECT_EQ(a.name, "a");
  ASSERT_EQ(a.spheres.size(), 2u);
  EXPECT_NEAR(a.spheres[0].radius, 5e-3, 1e-18);
  EXPECT_NEAR((a.spheres[1].center - dem::Vec3(4e-3, 2e-3, 3e-3)).norm(), 0.0, 1e-18);
  EXPECT_NEAR(a.volume, 1000e-9, 1e-21);
  EXPECT_NEAR((a.centroid - dem::Vec3(1e-3, 2e-3, 3e-3)).norm(), 0.0, 1e-18);
  EXPECT_NEAR(a.inertia_per_density(2, 2), 250000e-15, 1e-24);
  EXPECT_EQ(a.mass, 0.0);  // density comes from the material

  // A mass override keeps the mesh's inertia shape, scaled to the given mass.
  scene["templates"]["a"]["mass"] = 0.003;
  const Scene m = parse(scene, dir.string());
  EXPECT_NEAR(shapeNamed(m, "a").inertia(1, 1), 200000e-15 * 0.003 / 1000e-9, 1e-18);

  // The loader alone gives the same shape.
  const dem::ClumpShapeDef direct = dem::loadClumpTemplate((dir / "stone.clump.json").string());
  EXPECT_EQ(direct.spheres[0].radius, a.spheres[0].radius);
}

TEST(SceneJson, TemplateFileWithoutUnitsIsAnError) {
  const auto dir = clumpkit::test::scratchDir("scene_json_nounits");
  writeTemplate(dir / "stone.clump.json", "");
  json scene = baseScene();
  scene["templates"]["a"] = {{"file", "stone.clump.json"}};
  const std::string message = errorOf(scene, dir.string());
  EXPECT_NE(message.find("stone.clump.json: /source/units: missing"), std::string::npos) << message;
  EXPECT_NE(message.find("/templates/a"), std::string::npos) << message;
  EXPECT_THROW(dem::loadClumpTemplate((dir / "stone.clump.json").string()), Error);

  // The template entry may give the units.
  scene["templates"]["a"]["units"] = "mm";
  const Scene s = parse(scene, dir.string());
  EXPECT_NEAR(shapeNamed(s, "a").spheres[0].radius, 5e-3, 1e-18);
  scene["templates"]["a"]["units"] = "furlong";
  EXPECT_EQ(errorOf(scene, dir.string()).rfind("scene.json: /templates/a/units: unknown units", 0), 0u);

  // Units that contradict the file's are refused.
  writeTemplate(dir / "stone.clump.json", "m");
  scene["templates"]["a"]["units"] = "mm";
  EXPECT_EQ(errorOf(scene, dir.string()).rfind("scene.json: /templates/a/units: \"mm\" conflicts", 0), 0u)
      << errorOf(scene, dir.string());
}

TEST(SceneJson, BadTemplateFileNamesTheTemplateFile) {
  const auto dir = clumpkit::test::scratchDir("scene_json_badtemplate");
  std::ofstream(dir / "bad.clump.json")
      << R"({"format": "clumpkit-clump", "version": 1, "source": {"units": "mm"},
    "spheres": [{"center": [0, 0], "radius": 1}]})";
  json scene = baseScene();
  scene["templates"]["a"] = {{"file", "bad.clump.json"}};
  const std::string message = errorOf(scene, dir.string());
  EXPECT_NE(message.find("bad.clump.json: /spheres/0/center: must be an array of 3 numbers"),
            std::string::npos)
      << message;
}

TEST(SceneJson, LoadSceneResolvesTemplatesRelativeToTheSceneFile) {
  const auto dir = clumpkit::test::scratchDir("scene_json_relative");
  std::filesystem::create_directories(dir / "clumps");
  writeTemplate(dir / "clumps" / "stone.clump.json", "mm");
  json scene = baseScene();
  scene["templates"]["a"] = {{"file", "clumps/stone.clump.json"}};
  std::ofstream(dir / "scene.json") << scene.dump();
  const Scene s = dem::loadScene((dir / "scene.json").string());
  EXPECT_EQ(s.shapes.size(), 2u);
  EXPECT_THROW(dem::loadScene((dir / "missing.json").string()), Error);
}

TEST(SceneJson, ExampleScenesParse) {
  for (const char* name : {"drop.json", "cylinder_pour.json", "spinning_top.json"}) {
    const auto path = clumpkit::test::sourceDir() / "data/scenes" / name;
    ASSERT_TRUE(std::filesystem::exists(path)) << path;
    EXPECT_NO_THROW(dem::loadScene(path.string())) << name;
  }
}

}  // namespace
