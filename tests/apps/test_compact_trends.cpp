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
#include <vector>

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

/// Runs a mixture in dir (its outputs in dir/out) and returns summary.json.
json compactIn(const fs::path& dir, const json& mixture) {
  const auto result = runClumpkit("compact " + writeMixture(dir, mixture) + " -o " + (dir / "out").string());
  EXPECT_EQ(result.exit_code, 0) << dir.filename().string() << ": " << result.output;
  std::ifstream in(dir / "out" / "summary.json");
  return json::parse(in);
}

json compact(const std::string& name, const json& mixture) { return compactIn(scratchDir(name), mixture); }

double gmmAtNdes(const json& summary) { return summary["gmm_percent"]["n_des"].get<double>(); }

/// Runs filmMixture() edited two ways ("name_a", "name_b") and returns both summaries.
std::pair<json, json> compactBoth(const std::string& name, const std::function<void(json&)>& edit_a,
                                  const std::function<void(json&)>& edit_b) {
  json a = filmMixture(), b = filmMixture();
  edit_a(a);
  edit_b(b);
  return {compact(name + "_a", a), compact(name + "_b", b)};
}

/// The calibrated control mixture (data/mixtures/tfhrc-control-100mm.json, real stones) for 6 gyrations.
json controlMixture() {
  const fs::path control = clumpkit::test::sourceDir() / "data" / "mixtures" / "tfhrc-control-100mm.json";
  std::ifstream control_file(control);
  json base = json::parse(control_file);
  base["shapes"] = (clumpkit::test::sourceDir() / "data" / "stones").string();
  base["procedure"]["gyrations"] = 6;
  base["procedure"]["n_des"] = 6;
  base["procedure"]["n_max"] = 6;
  base["output"]["vtu"] = false;
  return base;
}

/// Compacts each mixture in root/NAME, the first ("base") converting the shape library and the others
/// taking a copy of its cache (keyed by mesh, fidelity and seed): the same stones in every run.
std::vector<json> compactWithOneLibrary(const std::string& root_name,
                                        const std::vector<std::pair<std::string, json>>& mixtures) {
  const fs::path root = scratchDir(root_name);
  std::vector<json> summaries;
  for (const auto& [name, mixture] : mixtures) {
    const fs::path dir = root / name;
    fs::create_directories(dir / "out");
    if (!summaries.empty())
      fs::copy(root / mixtures.front().first / "out" / "shape_cache", dir / "out" / "shape_cache",
               fs::copy_options::recursive);
    summaries.push_back(compactIn(dir, mixture));
  }
  return summaries;
}

double seated(const json& summary) { return summary["gmm_percent"]["seated"].get<double>(); }

// More binder fills more of the voids, so %Gmm rises at every count; that alone is the mass balance. What
// the film should add: the richer mix densifies more under the gyrations (its %Gmm gains more from N = 0 to
// N_des), and the film that holds the mastic is thicker. On the calibrated control mixture, 5.8 % binder
// against 7.0 %. (On the spheres of filmMixture(), a specimen five spheres high, the gains of 6 gyrations
// are within the noise of a stone rolling over another.)
TEST(CompactTrends, SlowMoreBinderCompactsMoreEasily) {
  json rich = controlMixture();
  rich["volumetrics"]["binder_percent"] = 7.0;
  const std::vector<json> runs =
      compactWithOneLibrary("trend_binder", {{"base", controlMixture()}, {"rich", rich}});
  const json &a = runs[0], &b = runs[1];
  EXPECT_GT(gmmAtNdes(b), gmmAtNdes(a));
  EXPECT_LE(gmmAtNdes(b), 100.0);
  EXPECT_GT(b["mastic"]["film_thickness_mm"].get<double>(), a["mastic"]["film_thickness_mm"].get<double>());
  auto gain = [](const json& summary) { return gmmAtNdes(summary) - seated(summary); };
  EXPECT_GT(gain(b), gain(a)) << "base " << gain(a) << ", rich " << gain(b);
}

// A colder mix: its mastic is stiffer and more viscous, and compacts less. On the calibrated control
// mixture, against its own defaults: a film cushion four times as stiff (E_f 100 MPa) gives less under the
// platen and under the gyrations, so the specimen seats looser and gains less per gyration; a film ten
// times as viscous (1e4 Pa s at the laboratory's rate) resists the squeeze and the sliding, and ends lower
// at N_des. (On the spheres of filmMixture() neither held for the right reason: a specimen a few spheres
// high seats on its films.)
TEST(CompactTrends, SlowStifferOrMoreViscousMasticCompactsLess) {
  const json base = controlMixture();
  json stiff = base, viscous = base;
  stiff["mastic"]["modulus_kpa"] = 4.0 * 25000.0;
  viscous["mastic"]["viscosity_pa_s"] = 10.0 * 1000.0;
  const std::vector<json> runs =
      compactWithOneLibrary("trend_cold", {{"base", base}, {"stiff", stiff}, {"viscous", viscous}});
  const json &a = runs[0], &b = runs[1], &c = runs[2];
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
