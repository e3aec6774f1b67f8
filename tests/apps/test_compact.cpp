// SPDX-License-Identifier: GPL-3.0-or-later
// clumpkit compact: bad mixtures exit 2 naming the field; a small gyratory run keeps the gradation's class
// masses, compacts monotonically and reports air voids consistent with its height and volumes.
#include <clumpkit/compact/compaction.hpp>
#include "compact_support.hpp"
#include "support.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <vector>

namespace {

using clumpkit::test::BadCase;
using clumpkit::test::mediumMixture;
using clumpkit::test::readCsv;
using clumpkit::test::runClumpkit;
using clumpkit::test::scratchDir;
using clumpkit::test::smallMixture;
using clumpkit::test::writeMixture;
using nlohmann::json;

TEST(Compact, BadMixturesExitTwoAndNameTheField) {
  const BadCase cases[] = {
      {"unknown preset", "/gradation/preset",
       [](json& m) {
         m["gradation"] = {{"preset", "ac-99"}};
       }},
      {"not monotone", "/gradation/passing_percent/2",
       [](json& m) {
         m["gradation"]["passing_percent"] = {100, 40, 60};
       }},
      {"percent above 100", "/gradation/passing_percent/1",
       [](json& m) {
         m["gradation"]["passing_percent"] = {100, 140, 0};
       }},
      {"percent below 0", "/gradation/passing_percent/2",
       [](json& m) {
         m["gradation"]["passing_percent"] = {100, 50, -5};
       }},
      {"mould too small", "/mould/diameter_mm", [](json& m) { m["mould"]["diameter_mm"] = 12; }},
      {"fractional count", "/procedure/n_ini", [](json& m) { m["procedure"]["n_ini"] = 2.5; }},
      {"n_des below n_ini", "/procedure/n_des", [](json& m) { m["procedure"]["n_des"] = 1; }},
      {"n_max below n_des", "/procedure/n_max", [](json& m) { m["procedure"]["n_max"] = 5; }},
      {"platen cap above the height", "/procedure/max_strain_per_gyration",
       [](json& m) { m["procedure"]["max_strain_per_gyration"] = 1.5; }},
      {"no platen cap", "/procedure/max_strain_per_gyration",
       [](json& m) { m["procedure"]["max_strain_per_gyration"] = 0; }},
      {"fractional load steps", "/procedure/load_steps",
       [](json& m) {
         m["procedure"] = {{"type", "static"}, {"load_steps", 0.5}};
       }},
      {"fractional sphere cap", "/fidelity/max_spheres",
       [](json& m) {
         m["fidelity"] = {{"max_spheres", 7.5}};
       }},
      {"unknown key", "/stone/densty", [](json& m) { m["stone"]["densty"] = 2650; }},
      {"empty library", "/shapes", [](json& m) { m["shapes"] = "empty_library"; }},
      {"safety above one", "/time_step_safety", [](json& m) { m["time_step_safety"] = 1.5; }},
      {"overlap limit above one", "/max_overlap_ratio", [](json& m) { m["max_overlap_ratio"] = 1.5; }},
  };
  clumpkit::test::expectMixturesRefused("compact_bad", smallMixture(), cases);
}

TEST(Compact, GyratoryRunIsConsistent) {
  const auto dir = scratchDir("compact_small");
  const json mixture = mediumMixture();
  const double diameter_mm = mixture["mould"]["diameter_mm"].get<double>();
  const double mass_g = mixture["specimen"]["mass_g"].get<double>();
  const auto result = runClumpkit("compact " + writeMixture(dir, mixture) + " -o " + (dir / "out").string());
  ASSERT_EQ(result.exit_code, 0) << result.output;
  // The progress line names the stage and gives gyration, rate, time left and height.
  const std::regex progress(R"(\[gyratory\] 6/6 gyrations  [^ ]+ (gyrations/s|per ))"
                            R"(.*left [^ ]+  height [0-9.]+ mm)");
  EXPECT_TRUE(std::regex_search(result.output, progress)) << result.output;

  std::ifstream summary_file(dir / "out" / "summary.json");
  const json summary = json::parse(summary_file);
  // Class masses match the gradation (50 % of the stone mass in each of the two classes) within 1 %.
  ASSERT_EQ(summary["size_classes"].size(), 2u);
  for (const auto& c : summary["size_classes"])
    EXPECT_NEAR(c["mass_g"].get<double>() / (0.5 * mass_g), 1.0, 0.01) << c.dump();

  // The gyration's inertial number: the mould's shear rate at 1.25 deg and 0.02 s (tan(1.25 deg) 2 pi / 0.02
  // = 6.85498 / s), the stones' mass-weighted size inside the class bounds, I = rate d / sqrt(p / rho).
  ASSERT_TRUE(summary.contains("inertial_number")) << summary.dump();
  const json& inertial = summary["inertial_number"];
  EXPECT_NEAR(inertial["shear_rate_per_s"].get<double>(), 6.85498, 1e-5);
  const double size_mm = inertial["stone_size_mm"].get<double>();
  EXPECT_GT(size_mm, 4.75);
  EXPECT_LT(size_mm, 9.5);
  EXPECT_NEAR(inertial["value"].get<double>(), 6.85498 * size_mm * 1e-3 / std::sqrt(600e3 / 2650.0), 1e-8);
  EXPECT_NE(result.output.find("compact: gyration inertial number"), std::string::npos) << result.output;

  std::string header;
  const auto rows = readCsv(dir / "out" / "compaction.csv", &header);
  // The first eight columns as they always were, then the added ones.
  EXPECT_EQ(
      header,
      "gyration,time,height,solid_fraction,gmm_percent,air_voids,coordination_number,mean_contact_force,"
      "vma,vfa,platen_pressure_kpa,shear_stress_kpa,film_thickness_mm,fabric_anisotropy");
  ASSERT_EQ(rows.size(), 7u);  // gyration 0 (pressure applied) and 6 gyrations
  const double stone = summary["stone_volume_mm3"].get<double>();
  const double mastic = summary["mastic_volume_mm3"].get<double>();
  const double area = M_PI * 0.25 * diameter_mm * diameter_mm;
  std::vector<double> heights;
  for (size_t i = 0; i < rows.size(); ++i) {
    const double height = rows[i][2];
    heights.push_back(height);
    // Air voids, solid fraction and %Gmm follow from the height and the volumes.
    EXPECT_NEAR(rows[i][5], 1.0 - (stone + mastic) / (area * height), 1e-6);
    EXPECT_NEAR(rows[i][3], stone / (area * height), 1e-6);
    EXPECT_NEAR(rows[i][4], 100.0 * (1.0 - rows[i][5]), 1e-6);
    // No fines and stones of Gsb's density (2.65): the aggregate is the stones, so VMA = 1 - solid
    // fraction, and VFA = (VMA - Va) / VMA.
    EXPECT_NEAR(rows[i][8], 1.0 - rows[i][3], 1e-6);
    EXPECT_NEAR(rows[i][9], (rows[i][8] - rows[i][5]) / rows[i][8], 1e-6);
    // The servo platen holds the 600 kPa over each gyration (row 0: as seated, at 95 % or more).
    EXPECT_NEAR(rows[i][10], 600.0, i == 0 ? 30.0 : 12.0) << "gyration " << i;
    if (i > 0) {
      EXPECT_GT(rows[i][11], 0.0) << "the tilted mould holds a moment";
    }
    EXPECT_EQ(rows[i][12], 0.0);  // no film
    EXPECT_GT(rows[i][6], 0.0);   // stones touch
  }
  clumpkit::test::expectHeightFalls(heights);
  EXPECT_NEAR(summary["final_height_mm"].get<double>(), rows.back()[2], 1e-9);
  // The final spheres lie inside the mould, above the bottom platen and below the top one.
  std::string sphere_header;
  const auto spheres = readCsv(dir / "out" / "spheres_final.csv", &sphere_header);
  EXPECT_EQ(sphere_header, "clump,x,y,z,r");
  EXPECT_EQ(static_cast<int>(spheres.size()), summary["spheres"].get<int>());
  for (const auto& s : spheres) {
    EXPECT_LT(std::hypot(s[1], s[2]) + s[4], 0.5 * diameter_mm * 1.02);
    EXPECT_GT(s[3] + 0.1 * s[4], s[4]);
    EXPECT_LT(s[3] + s[4], rows.back()[2] * 1.02);
  }
  // The largest overlap seen over the run is at least the largest between stones in the final state
  // (overlap over the smaller radius, from spheres_final.csv), and within the stop limit.
  double final_ratio = 0.0;
  for (size_t a = 0; a < spheres.size(); ++a)
    for (size_t b = a + 1; b < spheres.size(); ++b) {
      if (spheres[a][0] == spheres[b][0]) continue;  // one stone
      const double gap = std::hypot(spheres[a][1] - spheres[b][1], spheres[a][2] - spheres[b][2],
                                    spheres[a][3] - spheres[b][3]) -
                         spheres[a][4] - spheres[b][4];
      final_ratio = std::max(final_ratio, -gap / std::min(spheres[a][4], spheres[b][4]));
    }
  EXPECT_GT(final_ratio, 0.0);  // stones touch
  EXPECT_EQ(summary["max_overlap_ratio"].get<double>(), 0.5);
  const double largest = summary["largest_overlap_ratio"].get<double>();
  EXPECT_GE(largest, final_ratio * (1.0 - 1e-9));
  EXPECT_LT(largest, 0.5);

  // The summary's %Gmm at N_ini / N_des / N_max (2, 6, 6 here) are those rows of compaction.csv, and its
  // totals agree with the input and with the per-class figures.
  EXPECT_EQ(summary["gmm_percent"]["n_ini"].get<double>(), rows[2][4]);
  EXPECT_EQ(summary["gmm_percent"]["n_des"].get<double>(), rows[6][4]);
  EXPECT_EQ(summary["gmm_percent"]["n_max"].get<double>(), rows[6][4]);
  EXPECT_NEAR(summary["stone_mass_g"].get<double>() / mass_g, 1.0, 0.01);
  EXPECT_NEAR(summary["stone_volume_mm3"].get<double>(), summary["stone_mass_g"].get<double>() / 2.65e-3,
              1e-6);
  EXPECT_EQ(summary["mould_diameter_mm"].get<double>(), diameter_mm);
  int class_stones = 0, class_spheres = 0;
  for (const auto& c : summary["size_classes"]) {
    class_stones += c["stones"].get<int>();
    class_spheres += c["spheres"].get<int>();
  }
  EXPECT_EQ(class_stones, summary["stones"].get<int>());
  EXPECT_EQ(class_spheres, summary["spheres"].get<int>());
  EXPECT_GT(summary["wall_time_s"].get<double>(), 0.0);
  EXPECT_TRUE(summary["settled"]["came_to_rest"].get<bool>()) << summary["settled"].dump();
  // The period study covers the film: without it the run says no period was found to converge.
  ASSERT_EQ(summary["warnings"].size(), 1u) << summary["warnings"].dump();
  EXPECT_NE(summary["warnings"][0].get<std::string>().find("no gyration period was found"),
            std::string::npos);
  EXPECT_NE(result.output.find("warning: no gyration period was found"), std::string::npos);

  // The air-void profile: 20 slices from the bottom platen to the top one, whose stone fractions average
  // to the specimen's solid fraction (a sampled estimate of the same volume), with the same air voids rule.
  std::string profile_header;
  const auto profile = readCsv(dir / "out" / "air_void_profile.csv", &profile_header);
  EXPECT_EQ(profile_header, "z_bottom_mm,z_top_mm,stone_fraction,air_voids");
  ASSERT_EQ(profile.size(), 20u);
  EXPECT_EQ(profile.front()[0], 0.0);
  EXPECT_NEAR(profile.back()[1], rows.back()[2], 1e-9);
  double mean_fraction = 0.0;
  for (size_t k = 0; k < profile.size(); ++k) {
    if (k > 0) {
      EXPECT_NEAR(profile[k][0], profile[k - 1][1], 1e-9);
    }
    EXPECT_GE(profile[k][2], 0.0);
    EXPECT_LE(profile[k][2], 1.0);
    EXPECT_NEAR(profile[k][3], 1.0 - profile[k][2] * (stone + mastic) / stone, 1e-9);
    mean_fraction += profile[k][2] / 20.0;
  }
  EXPECT_NEAR(mean_fraction / rows.back()[3], 1.0, 0.03);

  // The plots put the gyrations on a log axis: tick 2 sits log10(2) of the way from tick 1 to tick 10.
  for (const char* plot : {"height.svg", "air_voids.svg"}) {
    const std::string svg = clumpkit::test::readFile(dir / "out" / plot);
    std::map<std::string, double> tick_x;
    const std::regex tick(
        R"re(<text x="([0-9.]+)" y="[0-9.]+" text-anchor="middle" font-size="12">(\d+)</text>)re");
    for (auto it = std::sregex_iterator(svg.begin(), svg.end(), tick); it != std::sregex_iterator(); ++it)
      tick_x[(*it)[2].str()] = std::stod((*it)[1].str());
    ASSERT_TRUE(tick_x.count("1") && tick_x.count("2") && tick_x.count("10")) << plot;
    EXPECT_NEAR((tick_x["2"] - tick_x["1"]) / (tick_x["10"] - tick_x["1"]), std::log10(2.0), 0.01) << plot;
  }
}

// A platen capped at a thousandth of the height a gyration cannot follow a loose specimen under 600 kPa:
// the run says in which gyrations the pressure fell short, on stderr and in summary.json.
TEST(Compact, PlatenHeldBackByItsSpeedCapWarns) {
  const auto dir = scratchDir("compact_platen_cap");
  json mixture = smallMixture();
  mixture["procedure"]["gyrations"] = 2;
  mixture["procedure"]["n_ini"] = 1;
  mixture["procedure"]["n_des"] = 2;
  mixture["procedure"]["n_max"] = 2;
  mixture["procedure"]["max_strain_per_gyration"] = 1e-3;
  const auto result = runClumpkit("compact " + writeMixture(dir, mixture) + " -o " + (dir / "out").string());
  ASSERT_EQ(result.exit_code, 0) << result.output;
  EXPECT_NE(result.output.find("warning: the platen held less than 95 % of 600 kPa in"), std::string::npos)
      << result.output;
  const json summary = json::parse(clumpkit::test::readFile(dir / "out" / "summary.json"));
  EXPECT_EQ(summary["time_scaling"]["platen_max_strain_per_gyration"].get<double>(), 1e-3);
  bool warned = false;
  for (const auto& w : summary["warnings"])
    warned = warned || w.get<std::string>().find("max_strain_per_gyration") != std::string::npos;
  EXPECT_TRUE(warned) << summary["warnings"].dump();
}

// Settling that reaches settle.max_s before the stones come to rest goes on to the load, as asked, but
// says so on stderr and in summary.json.
TEST(Compact, SettlingCutShortBySettleMaxSWarns) {
  const auto dir = scratchDir("compact_settle_cap");
  json mixture = smallMixture();
  mixture["procedure"] = {{"type", "settle"}};
  mixture["settle"]["max_s"] = 0.02;  // the stones are still falling
  const auto result = runClumpkit("compact " + writeMixture(dir, mixture) + " -o " + (dir / "out").string());
  ASSERT_EQ(result.exit_code, 0) << result.output;
  EXPECT_NE(result.output.find("warning: settling stopped at settle.max_s (0.02 s)"), std::string::npos)
      << result.output;
  const json summary = json::parse(clumpkit::test::readFile(dir / "out" / "summary.json"));
  EXPECT_FALSE(summary["settled"]["came_to_rest"].get<bool>());
  ASSERT_EQ(summary["warnings"].size(), 1u) << summary.dump();
  EXPECT_NE(summary["warnings"][0].get<std::string>().find("raise settle.max_s"), std::string::npos);
  EXPECT_NEAR(summary["settled_after_s"].get<double>(), 0.02, summary["time_step_s"].get<double>());
}

// A height target sets the stone mass that fills that height of the mould at a stone solid fraction of
// 0.60 (a compacted coarse skeleton): pi / 4 30^2 mm^2 x 20 mm x 0.60 x 2.65 g/cm^3 = 22.48 g.
TEST(Compact, HeightTargetSetsTheStoneMass) {
  const auto dir = scratchDir("compact_height");
  json mixture = smallMixture();
  mixture["procedure"] = {{"type", "settle"}};
  mixture["specimen"] = {{"height_mm", 20}};
  mixture["output"]["vtu"] = true;
  const auto result = runClumpkit("compact " + writeMixture(dir, mixture) + " -o " + (dir / "out").string());
  ASSERT_EQ(result.exit_code, 0) << result.output;
  // The frames: a ParaView collection per kind, each listing the poured and the settled specimen.
  for (const char* pvd : {"particles.pvd", "walls.pvd", "contacts.pvd"}) {
    const std::string text = clumpkit::test::readFile(dir / "out" / "frames" / pvd);
    EXPECT_NE(text.find("<VTKFile type=\"Collection\""), std::string::npos) << pvd;
    size_t frames = 0;
    for (size_t at = text.find("<DataSet"); at != std::string::npos; at = text.find("<DataSet", at + 1))
      ++frames;
    EXPECT_GE(frames, 2u) << pvd;
  }
  const json summary = json::parse(clumpkit::test::readFile(dir / "out" / "summary.json"));
  const double expected_g = M_PI / 4.0 * 30.0 * 30.0 * 20.0 * 0.60 * 2.65e-3;
  EXPECT_NEAR(expected_g, 22.48, 0.01);
  EXPECT_NEAR(summary["stone_mass_g"].get<double>() / expected_g, 1.0, 0.01);
}

// --resume continues a gyratory compaction from the checkpoint written after every gyration: 3 gyrations,
// then a resumed run to 6, give the same compaction.csv, bit for bit, as 6 gyrations at once (and a
// different thread count does not matter). A checkpoint of another mixture, or a missing one, is refused.
TEST(Compact, ResumedGyrationsContinueBitForBit) {
  const auto dir = scratchDir("compact_resume");
  const json six = smallMixture();
  std::filesystem::create_directories(dir / "whole");
  std::filesystem::create_directories(dir / "split");
  const auto whole =
      runClumpkit("compact " + writeMixture(dir / "whole", six) + " -o " + (dir / "whole" / "out").string());
  ASSERT_EQ(whole.exit_code, 0) << whole.output;

  json three = six;
  three["procedure"]["gyrations"] = 3;
  three["procedure"]["n_des"] = 3;
  three["procedure"]["n_max"] = 3;
  const auto out = (dir / "split" / "out").string();
  const auto first = runClumpkit("compact " + writeMixture(dir / "split", three) + " -o " + out);
  ASSERT_EQ(first.exit_code, 0) << first.output;
  std::string header;
  ASSERT_EQ(readCsv(dir / "split" / "out" / "compaction.csv", &header).size(), 4u);
  const std::string checkpoint = out + "/checkpoint.bin";
  ASSERT_TRUE(std::filesystem::exists(checkpoint));
  // An overlap limit the gyrations exceed stops the run at its first step with exit code 3, leaving the
  // checkpoint and the results of the first run as they were.
  json strict = six;
  strict["max_overlap_ratio"] = 1e-6;
  const std::string csv_before = clumpkit::test::readFile(dir / "split" / "out" / "compaction.csv");
  const std::string checkpoint_before = clumpkit::test::readFile(checkpoint);
  const auto stopped = runClumpkit("compact " + writeMixture(dir / "split", strict) + " -o " + out +
                                   " --resume " + checkpoint);
  EXPECT_EQ(stopped.exit_code, 3) << stopped.output;  // as `clumpkit run` stops a simulation
  EXPECT_NE(stopped.output.find("compact stopped: gyratory: the simulation became unstable at step"),
            std::string::npos)
      << stopped.output;
  EXPECT_NE(stopped.output.find("beyond max_overlap_ratio 1e-06"), std::string::npos) << stopped.output;
  EXPECT_EQ(clumpkit::test::readFile(dir / "split" / "out" / "compaction.csv"), csv_before);
  EXPECT_EQ(clumpkit::test::readFile(checkpoint), checkpoint_before);
  // The same mixture with a number written as an integer (smallMixture() has 2e6), and a larger overlap
  // limit (a check, not part of the dynamics): still the same mixture, and the same run.
  json six_again = six;
  six_again["stone"]["normal_stiffness"] = 2000000;
  six_again["max_overlap_ratio"] = 1.0;
  const auto resumed = runClumpkit("compact " + writeMixture(dir / "split", six_again) + " -o " + out +
                                   " --threads 2 --resume " + checkpoint);
  ASSERT_EQ(resumed.exit_code, 0) << resumed.output;
  EXPECT_NE(resumed.output.find("resumed from"), std::string::npos) << resumed.output;
  EXPECT_EQ(clumpkit::test::readFile(dir / "split" / "out" / "compaction.csv"),
            clumpkit::test::readFile(dir / "whole" / "out" / "compaction.csv"));
  const json summary = json::parse(clumpkit::test::readFile(dir / "split" / "out" / "summary.json"));
  EXPECT_EQ(summary["resumed"]["after_gyrations"].get<int>(), 3);
  // The resumed run reports the gyration's inertial number as the whole run does.
  const json whole_summary = json::parse(clumpkit::test::readFile(dir / "whole" / "out" / "summary.json"));
  ASSERT_TRUE(summary.contains("inertial_number") && whole_summary.contains("inertial_number"));
  EXPECT_EQ(summary["inertial_number"], whole_summary["inertial_number"]);
  // The checkpoint carries the largest overlap seen before it.
  EXPECT_EQ(summary["largest_overlap_ratio"], whole_summary["largest_overlap_ratio"]);
  EXPECT_EQ(summary["max_overlap_ratio"].get<double>(), 1.0);
  // The resumed run's steps are its own: no settling, no seat, the gyrations after the checkpoint.
  const int gyrations = six["procedure"]["gyrations"].get<int>();
  const long long per_gyration = whole_summary["steps"]["gyrations"].get<long long>() / gyrations;
  EXPECT_EQ(whole_summary["steps"]["gyrations"].get<long long>(), per_gyration * gyrations);
  EXPECT_EQ(summary["steps"]["settle"].get<long long>(), 0);
  EXPECT_EQ(summary["steps"]["seat"].get<long long>(), 0);
  EXPECT_EQ(summary["steps"]["gyrations"].get<long long>(), per_gyration * (gyrations - 3));
  EXPECT_EQ(summary["steps"]["compaction"].get<long long>(), per_gyration * (gyrations - 3));
  EXPECT_GT(whole_summary["steps"]["seat"].get<long long>(), 0);

  // Another stiffness: the checkpoint belongs to another mixture.
  json stiffer = six;
  stiffer["stone"]["normal_stiffness"] = 3e6;
  std::filesystem::create_directories(dir / "other");
  const auto other = runClumpkit("compact " + writeMixture(dir / "other", stiffer) + " -o " +
                                 (dir / "other" / "out").string() + " --resume " + checkpoint);
  EXPECT_EQ(other.exit_code, 2) << other.output;
  EXPECT_NE(other.output.find("another mixture"), std::string::npos) << other.output;
  EXPECT_FALSE(std::filesystem::exists(dir / "other" / "out" / "summary.json"));
  // A checkpoint of the older format (clumps numbered otherwise) is refused with the reason.
  std::ofstream(dir / "other" / "old.bin") << "clumpkit-compact-checkpoint 1\n{}\n";
  const auto old_format =
      runClumpkit("compact " + writeMixture(dir / "other", six) + " -o " + (dir / "other" / "out").string() +
                  " --resume " + (dir / "other" / "old.bin").string());
  EXPECT_EQ(old_format.exit_code, 2) << old_format.output;
  EXPECT_NE(old_format.output.find("another clumpkit version"), std::string::npos) << old_format.output;
  const auto missing = runClumpkit("compact " + writeMixture(dir / "other", six) + " -o " +
                                   (dir / "other" / "out").string() + " --resume " + out + "/nothing.bin");
  EXPECT_EQ(missing.exit_code, 2) << missing.output;
  EXPECT_NE(missing.output.find("nothing.bin"), std::string::npos) << missing.output;
}

// Every run keeps its settled specimen (settled.bin), and --resume settled.bin starts any procedure from
// it: a gyratory run from the specimen a static run settled gives the same compaction.csv, bit for bit,
// as a gyratory run from scratch (on another thread count). Another stone, or a gyratory checkpoint for
// a static run, is refused.
TEST(Compact, SettledSpecimenStartsAnyProcedure) {
  const auto dir = scratchDir("compact_settled");
  const json gyratory = smallMixture();
  json pressed = gyratory;
  pressed["procedure"] = {{"type", "static"}, {"pressure_kpa", 600}, {"ramp_s", 0.01}, {"hold_s", 0.01}};
  for (const char* sub : {"static", "fresh", "from_settled", "refused"})
    std::filesystem::create_directories(dir / sub);
  const auto pressed_run = runClumpkit("compact " + writeMixture(dir / "static", pressed) + " -o " +
                                       (dir / "static" / "out").string());
  ASSERT_EQ(pressed_run.exit_code, 0) << pressed_run.output;
  const std::string settled = (dir / "static" / "out" / "settled.bin").string();
  ASSERT_TRUE(std::filesystem::exists(settled));
  const auto fresh = runClumpkit("compact " + writeMixture(dir / "fresh", gyratory) + " -o " +
                                 (dir / "fresh" / "out").string() + " --threads 1");
  ASSERT_EQ(fresh.exit_code, 0) << fresh.output;
  const auto from_settled =
      runClumpkit("compact " + writeMixture(dir / "from_settled", gyratory) + " -o " +
                  (dir / "from_settled" / "out").string() + " --threads 2 --resume " + settled);
  ASSERT_EQ(from_settled.exit_code, 0) << from_settled.output;
  EXPECT_NE(from_settled.output.find("settled specimen from"), std::string::npos) << from_settled.output;
  EXPECT_EQ(clumpkit::test::readFile(dir / "from_settled" / "out" / "compaction.csv"),
            clumpkit::test::readFile(dir / "fresh" / "out" / "compaction.csv"));
  const json summary = json::parse(clumpkit::test::readFile(dir / "from_settled" / "out" / "summary.json"));
  EXPECT_TRUE(summary["resumed"]["settled_specimen"].get<bool>());
  EXPECT_TRUE(summary.contains("inertial_number"));
  // A static press shears nothing: no inertial number of a gyration.
  const json pressed_summary = json::parse(clumpkit::test::readFile(dir / "static" / "out" / "summary.json"));
  EXPECT_FALSE(pressed_summary.contains("inertial_number")) << pressed_summary.dump();

  json slippery = gyratory;
  slippery["stone"]["friction"] = 0.4;
  const auto other_stone = runClumpkit("compact " + writeMixture(dir / "refused", slippery) + " -o " +
                                       (dir / "refused" / "out").string() + " --resume " + settled);
  EXPECT_EQ(other_stone.exit_code, 2) << other_stone.output;
  EXPECT_NE(other_stone.output.find("another mixture"), std::string::npos) << other_stone.output;
  const auto wrong_stage = runClumpkit("compact " + writeMixture(dir / "refused", pressed) + " -o " +
                                       (dir / "refused" / "out").string() + " --resume " +
                                       (dir / "fresh" / "out" / "checkpoint.bin").string());
  EXPECT_EQ(wrong_stage.exit_code, 2) << wrong_stage.output;
  EXPECT_NE(wrong_stage.output.find("/procedure/type"), std::string::npos) << wrong_stage.output;
  EXPECT_FALSE(std::filesystem::exists(dir / "refused" / "out" / "summary.json"));
}

// The gyrations start once the platen carries the pressure, as in the laboratory. Poured, this specimen
// stands 5 mm above its pressed height (21.2 mm after 0.06 s of a static press), and the platen moves at
// most 0.2 m/s: without the hold the gyrations began with the platen at 26.5 mm (period 0.02 s) or 27.0 mm
// (0.01 s), still closing on the stones at 2 mm per gyration of 0.01 s. Seated, gyration 0 is the pressed
// specimen whatever the period, the same bits (21.8 mm: the static press consolidates it 3 % further).
TEST(Compact, GyrationsStartFromASeatedSpecimen) {
  const auto dir = scratchDir("compact_seated");
  json pressed = mediumMixture();
  pressed["procedure"] = {{"type", "static"}, {"pressure_kpa", 600}, {"ramp_s", 0.01}, {"hold_s", 0.05}};
  std::filesystem::create_directories(dir / "static");
  const auto pressed_run = runClumpkit("compact " + writeMixture(dir / "static", pressed) + " -o " +
                                       (dir / "static" / "out").string());
  ASSERT_EQ(pressed_run.exit_code, 0) << pressed_run.output;
  std::string header;
  const double pressed_mm = readCsv(dir / "static" / "out" / "compaction.csv", &header).back()[2];
  const std::string settled = (dir / "static" / "out" / "settled.bin").string();
  std::vector<std::vector<double>> heights;  // per period, gyrations 0 to 6
  for (const double period : {0.01, 0.02}) {
    json gyratory = mediumMixture();
    gyratory["procedure"]["period_s"] = period;
    const auto sub = dir / ("period_" + std::to_string(period));
    std::filesystem::create_directories(sub);
    const auto run = runClumpkit("compact " + writeMixture(sub, gyratory) + " -o " + (sub / "out").string() +
                                 " --resume " + settled);
    ASSERT_EQ(run.exit_code, 0) << run.output;
    EXPECT_NE(run.output.find("platen seated after"), std::string::npos) << run.output;
    const json summary = json::parse(clumpkit::test::readFile(sub / "out" / "summary.json"));
    EXPECT_GT(summary["seated_after_s"].get<double>(), 0.25 * clumpkit::compact::kPreparationPeriod);
    // The seat and the gyrations are counted and timed apart (benchmarks judge the cost per step on the
    // gyrations, whose steps do not depend on the specimen's height).
    const json& steps = summary["steps"];
    const double dt = summary["time_step_s"].get<double>();
    EXPECT_EQ(steps["settle"].get<long long>(), 0);  // resumed from the settled specimen
    EXPECT_EQ(steps["gyrations"].get<long long>(), 6 * static_cast<long long>(std::ceil(period / dt)));
    EXPECT_EQ(steps["seat"].get<long long>() + steps["gyrations"].get<long long>(),
              steps["compaction"].get<long long>());
    EXPECT_NEAR(steps["seat"].get<double>() * dt, summary["seated_after_s"].get<double>(), 1e-9);
    const json& dem_stages = summary["dem_stage_wall_time_s"];
    const json& seat_stages = dem_stages["seat"];
    EXPECT_EQ(seat_stages["neighbour_rebuilds"].get<long long>() +
                  dem_stages["gyrations"]["neighbour_rebuilds"].get<long long>(),
              dem_stages["compaction"]["neighbour_rebuilds"].get<long long>());
    EXPECT_EQ(seat_stages["rebuilds_for_clumps"].get<long long>() +
                  seat_stages["rebuilds_for_walls"].get<long long>() +
                  seat_stages["rebuilds_for_skin"].get<long long>() +
                  seat_stages["rebuilds_forced"].get<long long>(),
              seat_stages["neighbour_rebuilds"].get<long long>());
    std::vector<double> h;
    for (const auto& row : readCsv(sub / "out" / "compaction.csv", &header)) h.push_back(row[2]);
    ASSERT_EQ(h.size(), 7u);
    EXPECT_NEAR(h[0], pressed_mm, 0.05 * pressed_mm) << "period " << period;
    heights.push_back(h);
  }
  // The seat's ramp and hold do not depend on the period: both gyrate the same seated specimen.
  EXPECT_EQ(heights[0][0], heights[1][0]);
}

}  // namespace

namespace {

std::vector<std::pair<std::string, std::filesystem::file_time_type>> cacheFiles(
    const std::filesystem::path& dir) {
  std::vector<std::pair<std::string, std::filesystem::file_time_type>> files;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    files.emplace_back(e.path().filename().string(), e.last_write_time());
  std::sort(files.begin(), files.end());
  return files;
}

}  // namespace

// A shape library is searched recursively for meshes and clumpkit-clump files (other files ignored). Each
// mesh is converted once per fidelity level (the two classes here have two targets) into
// OUTDIR/shape_cache, and a second run reuses the cache, unchanged, to the same specimen.
TEST(Compact, ShapeLibraryOfMeshesAndTemplatesIsConvertedOnceAndCached) {
  const auto dir = scratchDir("compact_library");
  const auto lib = dir / "library";
  std::filesystem::create_directories(lib / "scanned");
  std::filesystem::copy_file(clumpkit::test::sourceDir() / "data/stones/stone_07_flat.stl",
                             lib / "scanned" / "stone_07_flat.stl",
                             std::filesystem::copy_options::overwrite_existing);
  std::ofstream(lib / "notes.txt") << "not a shape\n";
  std::ofstream(lib / "pair.clump.json") << R"({
    "format": "clumpkit-clump", "version": 1,
    "source": {"file": "pair.stl", "sha256": "00", "units": "mm"},
    "mass_properties": {"volume": 700, "centroid": [1.5, 0, 0],
                        "inertia_per_density": [[10000, 0, 0], [0, 30000, 0], [0, 0, 30000]],
                        "principal_moments_per_density": [10000, 30000, 30000],
                        "principal_axes": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]},
    "spheres": [{"center": [0, 0, 0], "radius": 5}, {"center": [3, 0, 0], "radius": 5}],
    "metrics": {"iou": 0.9, "volume_ratio": 1.0, "hausdorff": 0.5, "mean_distance": 0.1, "d_eq": 11.0,
                "inertia_error": 0.01, "axis_angle_deg": 1.0, "min_radius": 5, "n_spheres": 2, "seconds": 0},
    "generator": {"method": "default", "options": {}, "seed": 1}})";
  json mixture = smallMixture();
  mixture["shapes"] = "library";
  mixture["procedure"] = {{"type", "settle"}};
  const std::string file = writeMixture(dir, mixture);
  const auto first = runClumpkit("compact " + file + " -o " + (dir / "out").string());
  ASSERT_EQ(first.exit_code, 0) << first.output;
  const auto cache = cacheFiles(dir / "out" / "shape_cache");
  ASSERT_EQ(cache.size(), 2u);  // the mesh at each of the two classes' targets; the template is not converted
  for (const auto& [name, time] : cache) EXPECT_NE(name.find(".clump.json"), std::string::npos) << name;
  const std::string rows = clumpkit::test::readFile(dir / "out" / "compaction.csv");
  const json summary = json::parse(clumpkit::test::readFile(dir / "out" / "summary.json"));
  EXPECT_GT(summary["spheres"].get<int>(), summary["stones"].get<int>());  // clumps, not single spheres

  const auto second = runClumpkit("compact " + file + " -o " + (dir / "out").string());
  ASSERT_EQ(second.exit_code, 0) << second.output;
  EXPECT_EQ(cacheFiles(dir / "out" / "shape_cache"), cache);
  EXPECT_EQ(clumpkit::test::readFile(dir / "out" / "compaction.csv"), rows);
}
