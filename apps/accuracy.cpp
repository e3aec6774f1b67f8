// SPDX-License-Identifier: GPL-3.0-or-later
// clumpkit accuracy [-o DIR] [--quick]: the integrator against exact answers, error against time step and
// cost.
#include "clumpkit/compact/progress.hpp"
#include "clumpkit/compact/svg_plot.hpp"
#include "commands.hpp"

#include "clumpkit/dem/accuracy.hpp"
#include "clumpkit/dem/output.hpp"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace clumpkit::app {

using namespace clumpkit::compact;  // progress lines, plots, the compaction layer

namespace {

namespace acc = dem::accuracy;

struct AccuracyArgs {
  std::string output_dir = "accuracy";
  bool quick = false;
};

std::string csv(const std::vector<acc::AccuracyRow>& rows) {
  std::string out =
      "scenario,dt,steps,seconds,orientation_error,omega_error,energy_error,angular_momentum_error,position_"
      "error,"
      "flips,flips_exact\n";
  for (const acc::AccuracyRow& r : rows) {
    out += r.scenario + "," + dem::formatNumber(r.dt) + "," + std::to_string(r.steps) + "," +
           dem::formatNumber(r.seconds) + "," + dem::formatNumber(r.orientation_error) + "," +
           dem::formatNumber(r.omega_error) + "," + dem::formatNumber(r.energy_error) + "," +
           dem::formatNumber(r.angular_momentum_error) + "," + dem::formatNumber(r.position_error) + "," +
           std::to_string(r.flips) + "," + std::to_string(r.flips_exact) + "\n";
  }
  return out;
}

bool isTop(const std::string& scenario) { return scenario.rfind("top_", 0) == 0; }
/// Rotational scenarios (tops and spin-up): their error is the orientation angle.
bool isRotation(const std::string& scenario) { return isTop(scenario) || scenario == "spin_up"; }

/// One series per scenario of `value` against `x` (only scenarios with more than one time step).
std::vector<PlotSeries> series(const std::vector<acc::AccuracyRow>& rows, bool tops,
                               double (*x)(const acc::AccuracyRow&),
                               double (*value)(const acc::AccuracyRow&)) {
  std::map<std::string, PlotSeries> by_name;
  std::vector<std::string> order;
  for (const acc::AccuracyRow& r : rows) {
    if (isRotation(r.scenario) != tops || r.scenario == "top_long") continue;
    if (!by_name.count(r.scenario)) order.push_back(r.scenario);
    PlotSeries& s = by_name[r.scenario];
    s.label = r.scenario;
    s.x.push_back(x(r));
    s.y.push_back(value(r));
  }
  std::vector<PlotSeries> out;
  for (const std::string& name : order) out.push_back(by_name[name]);
  return out;
}

void accuracyCommand(const AccuracyArgs& args) {
  std::error_code ec;
  std::filesystem::create_directories(args.output_dir, ec);
  if (ec) throw InputError(args.output_dir + ": cannot create the output folder: " + ec.message());

  std::size_t total = 0;
  for (const acc::ScenarioInfo& s : acc::scenarios()) {
    if (args.quick && s.name == "top_long") continue;
    total += args.quick ? std::min<std::size_t>(3, s.time_steps.size()) : s.time_steps.size();
  }
  Progress progress("accuracy", static_cast<std::int64_t>(total), "runs");
  std::int64_t done = 0;
  const std::vector<acc::AccuracyRow> rows = acc::runSuite(args.quick, [&](const acc::AccuracyRow& r) {
    progress.update(++done, r.scenario + " dt " + dem::formatNumber(r.dt));
  });
  progress.finish();

  const std::filesystem::path dir(args.output_dir);
  dem::writeFileAtomically((dir / "accuracy.csv").string(), csv(rows));

  auto dt = [](const acc::AccuracyRow& r) { return r.dt; };
  auto cost = [](const acc::AccuracyRow& r) { return r.seconds; };
  auto orientation = [](const acc::AccuracyRow& r) { return r.orientation_error; };
  auto energy = [](const acc::AccuracyRow& r) { return r.energy_error; };
  auto position = [](const acc::AccuracyRow& r) { return r.position_error; };
  auto plot = [](std::string title, std::string x_label, std::string y_label) {
    PlotOptions o;
    o.title = std::move(title);
    o.x_label = std::move(x_label);
    o.y_label = std::move(y_label);
    o.log_x = o.log_y = true;
    return o;
  };
  dem::writeFileAtomically(
      (dir / "accuracy_error_vs_dt.svg").string(),
      svgStackedPlots({series(rows, true, dt, orientation), series(rows, true, dt, energy),
                       series(rows, false, dt, position)},
                      {plot("Rotation (torque-free tops, spin-up): orientation error", "time step (s)",
                            "max angle error (rad)"),
                       plot("Torque-free tops: energy error", "time step (s)", "max relative energy error"),
                       plot("Ballistic flight: position error", "time step (s)", "max position error (m)")}));
  dem::writeFileAtomically(
      (dir / "accuracy_error_vs_cost.svg").string(),
      svgStackedPlots({series(rows, true, cost, orientation), series(rows, true, cost, energy)},
                      {plot("Torque-free tops: orientation error against cost", "seconds (1 thread)",
                            "max angle error (rad)"),
                       plot("Torque-free tops: energy error against cost", "seconds (1 thread)",
                            "max relative energy error")}));

  // Summary: observed order per scenario (orientation for tops, position for flights) and the flips.
  std::map<std::string, std::pair<std::vector<double>, std::vector<double>>> sweeps;
  for (const acc::AccuracyRow& r : rows) {
    sweeps[r.scenario].first.push_back(r.dt);
    sweeps[r.scenario].second.push_back(isRotation(r.scenario) ? r.orientation_error : r.position_error);
  }
  std::printf("%-18s %10s %12s %12s %12s %12s %8s\n", "scenario", "dt", "orient_err", "energy_err", "L_err",
              "pos_err", "flips");
  for (const acc::AccuracyRow& r : rows) {
    std::printf("%-18s %10.4g %12.3e %12.3e %12.3e %12.3e %4d/%-3d\n", r.scenario.c_str(), r.dt,
                r.orientation_error, r.energy_error, r.angular_momentum_error, r.position_error, r.flips,
                r.flips_exact);
  }
  for (const auto& [name, sweep] : sweeps) {
    if (sweep.first.size() < 2) continue;
    const double worst = *std::max_element(sweep.second.begin(), sweep.second.end());
    if (worst < 1e-9) {  // exact for this case (constant force or torque): what is left is round-off
      std::printf("%-18s exact up to round-off (max error %.2g %s)\n", name.c_str(), worst,
                  isRotation(name) ? "rad" : "m");
      continue;
    }
    std::printf("%-18s observed order %.2f\n", name.c_str(),
                acc::convergenceOrder(sweep.first, sweep.second));
  }
  std::printf("wrote %s/accuracy.csv, accuracy_error_vs_dt.svg, accuracy_error_vs_cost.svg\n",
              args.output_dir.c_str());
}

}  // namespace

void setupAccuracy(CLI::App& sub) {
  auto args = std::make_shared<AccuracyArgs>();
  sub.add_option("-o,--output", args->output_dir, "Output folder (accuracy.csv and SVG plots)")
      ->capture_default_str();
  sub.add_flag("--quick", args->quick, "Three time steps per scenario and no 1e6-step run");
  sub.callback([args] { accuracyCommand(*args); });
}

}  // namespace clumpkit::app
