// SPDX-License-Identifier: GPL-3.0-or-later
// What physics says a mixture's compaction should do, each on otherwise equal specimens of the same seed
// (Mechanics of Asphalt, ch. 11; Superpave practice): more binder compacts more easily; a more viscous or a
// stiffer mastic (a colder mix), or stiffer stone contacts, make it harder to compact; cubical stones
// compact more easily than flat and elongated ones. Each compares %Gmm at N_des, measured on the
// simulated geometry with the mastic film taking its room.
#include "compact_support.hpp"
#include "support.hpp"

#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <utility>

namespace {

using clumpkit::test::runClumpkit;
using clumpkit::test::scratchDir;
using clumpkit::test::writeMixture;
using nlohmann::json;
namespace fs = std::filesystem;

/// The medium spheres specimen (about 170 stones in a 50 mm mould) with a mastic film, 6 gyrations.
json filmMixture() {
  json m = clumpkit::test::mediumMixture();
  m["mastic"] = {{"model", "film"}};  // the defaults
  m["volumetrics"] = {{"gsb", 2.65}, {"binder_percent", 6.0}};
  return m;
}

/// Runs a mixture and returns summary.json.
json compact(const std::string& name, const json& mixture) {
  const auto dir = scratchDir(name);
  const auto result = runClumpkit("compact " + writeMixture(dir, mixture) + " -o " + (dir / "out").string());
  EXPECT_EQ(result.exit_code, 0) << name << ": " << result.output;
  std::ifstream in(dir / "out" / "summary.json");
  return json::parse(in);
}

double gmmAtNdes(const json& summary) { return summary["gmm_percent"]["n_des"].get<double>(); }

/// Runs filmMixture() edited two ways ("name_a", "name_b") and returns both summaries.
std::pair<json, json> compactBoth(const std::string& name, const std::function<void(json&)>& edit_a,
                                  const std::function<void(json&)>& edit_b) {
  json a = filmMixture(), b = filmMixture();
  edit_a(a);
  edit_b(b);
  return {compact(name + "_a", a), compact(name + "_b", b)};
}

// More binder fills more of the voids, so %Gmm rises at every count; that alone is the mass balance. What
// the film should add: the richer mix densifies more under the gyrations (its %Gmm gains more from N = 0 to
// N_des), and the film that holds the mastic is thicker.
TEST(CompactTrends, SlowMoreBinderCompactsMoreEasily) {
  const auto [a, b] = compactBoth(
      "trend_binder", [](json& m) { m["volumetrics"]["binder_percent"] = 4.0; },
      [](json& m) { m["volumetrics"]["binder_percent"] = 8.0; });
  EXPECT_GT(gmmAtNdes(b), gmmAtNdes(a));
  EXPECT_LE(gmmAtNdes(b), 100.0);
  EXPECT_GT(b["mastic"]["film_thickness_mm"].get<double>(), a["mastic"]["film_thickness_mm"].get<double>());
  auto gain = [](const json& summary) {
    return summary["gmm_percent"]["n_des"].get<double>() - summary["gmm_percent"]["seated"].get<double>();
  };
  EXPECT_GT(gain(b), gain(a)) << "lean " << gain(a) << ", rich " << gain(b);
}

// A colder mix: its mastic is stiffer and more viscous, and compacts less. On the calibrated control
// mixture (data/mixtures/tfhrc-control-100mm.json, real stones, 6 gyrations), against its own defaults:
// a film cushion four times as stiff (E_f 100 MPa) gives less under the platen and under the gyrations, so
// the specimen seats looser and gains less per gyration; a film ten times as viscous (1e4 Pa s at the
// laboratory's rate) resists the squeeze and the sliding, and ends lower at N_des. (On the spheres of
// filmMixture() neither held for the right reason: a specimen a few spheres high seats on its films.)
TEST(CompactTrends, SlowStifferOrMoreViscousMasticCompactsLess) {
  const fs::path control = clumpkit::test::sourceDir() / "data" / "mixtures" / "tfhrc-control-100mm.json";
  std::ifstream control_file(control);
  json base = json::parse(control_file);
  base["shapes"] = (clumpkit::test::sourceDir() / "data" / "stones").string();
  base["procedure"]["gyrations"] = 6;
  base["procedure"]["n_des"] = 6;
  base["procedure"]["n_max"] = 6;
  base["output"]["vtu"] = false;
  json stiff = base, viscous = base;
  stiff["mastic"]["modulus_kpa"] = 4.0 * 25000.0;
  viscous["mastic"]["viscosity_pa_s"] = 10.0 * 1000.0;
  // The same stones in every run: the shape library is converted once, its cache (keyed by mesh, fidelity
  // and seed) copied to the other runs.
  const fs::path root = scratchDir("trend_cold");
  auto run = [&](const std::string& name, const json& mixture) {
    const fs::path dir = root / name;
    fs::create_directories(dir / "out");
    if (name != "base")
      fs::copy(root / "base" / "out" / "shape_cache", dir / "out" / "shape_cache",
               fs::copy_options::recursive);
    const auto result =
        runClumpkit("compact " + writeMixture(dir, mixture) + " -o " + (dir / "out").string());
    EXPECT_EQ(result.exit_code, 0) << name << ": " << result.output;
    std::ifstream in(dir / "out" / "summary.json");
    return json::parse(in);
  };
  const json a = run("base", base), b = run("stiff", stiff), c = run("viscous", viscous);
  auto seated = [](const json& summary) { return summary["gmm_percent"]["seated"].get<double>(); };
  EXPECT_LT(gmmAtNdes(b), gmmAtNdes(a) - 0.5) << "default " << gmmAtNdes(a) << ", stiff " << gmmAtNdes(b);
  EXPECT_LT(seated(b), seated(a)) << "default " << seated(a) << ", stiff " << seated(b);
  EXPECT_LT(gmmAtNdes(b) - seated(b), gmmAtNdes(a) - seated(a));
  EXPECT_LT(gmmAtNdes(c), gmmAtNdes(a) - 0.5) << "default " << gmmAtNdes(a) << ", viscous " << gmmAtNdes(c);
}

TEST(CompactTrends, SlowStifferStoneContactsCompactLess) {
  auto stone = [](json& m, double k) {
    m["stone"]["normal_stiffness"] = k;
    m["stone"]["tangential_stiffness"] = 0.5 * k;
  };
  const auto [a, b] = compactBoth(
      "trend_stone", [&](json& m) { stone(m, 5e5); }, [&](json& m) { stone(m, 5e6); });
  EXPECT_LT(gmmAtNdes(b), gmmAtNdes(a) - 0.2) << "soft " << gmmAtNdes(a) << ", stiff " << gmmAtNdes(b);
}

// The sample stones of data/stones by kind: the crushed ones (cubical) against the flat and elongated.
TEST(CompactTrends, SlowCubicalStonesCompactMoreEasilyThanFlatAndElongated) {
  const fs::path stones = clumpkit::test::sourceDir() / "data" / "stones";
  auto library = [&](const std::string& name, const std::vector<std::string>& kinds) {
    const fs::path dir = scratchDir(name) / "library";
    fs::create_directories(dir);
    for (const auto& entry : fs::directory_iterator(stones))
      for (const auto& kind : kinds)
        if (entry.path().filename().string().find(kind) != std::string::npos)
          fs::copy_file(entry.path(), dir / entry.path().filename(), fs::copy_options::overwrite_existing);
    return dir.string();
  };
  json cubical = filmMixture(), platy = filmMixture();
  for (json* m : {&cubical, &platy}) {
    (*m)["fidelity"] = {{"iou_at_top_size", 0.8}, {"iou_at_cutoff", 0.75}, {"max_spheres", 12}};
    (*m)["specimen"]["mass_g"] = 60;
  }
  cubical["shapes"] = library("trend_shape_cubical_lib", {"crushed"});
  platy["shapes"] = library("trend_shape_platy_lib", {"flat", "elongated"});
  const json a = compact("trend_shape_cubical", cubical), b = compact("trend_shape_platy", platy);
  EXPECT_GT(gmmAtNdes(a), gmmAtNdes(b) + 0.5);
}

}  // namespace
