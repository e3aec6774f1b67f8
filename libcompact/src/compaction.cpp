// SPDX-License-Identifier: GPL-3.0-or-later
// The compaction job as `clumpkit compact` runs it: the stone list and the poured specimen (specimen.hpp),
// settling, then static pressing or seating and gyrations (procedures.hpp), with the checkpoints that let a
// run go on, and the outputs: compaction.csv, coordination.csv, spheres_final.csv, air_void_profile.csv, the
// plots and summary.json.
#include "clumpkit/compact/compaction.hpp"

#include "clumpkit/compact/compactor.hpp"
#include "clumpkit/compact/error.hpp"
#include "clumpkit/compact/procedures.hpp"
#include "clumpkit/compact/specimen.hpp"
#include "clumpkit/compact/specimen_lattice.hpp"
#include "clumpkit/compact/svg_plot.hpp"

#include "clumpkit/clump/io.hpp"
#include "clumpkit/dem/output.hpp"
#include "clumpkit/dem/world.hpp"

#include <nlohmann/json.hpp>

#include <dlfcn.h>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>

#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <memory>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <utility>

namespace clumpkit::compact {

namespace fs = std::filesystem;
using dem::Vec3;

namespace {

constexpr double kMm = 1e-3;  // metres per millimetre

std::string csvNumber(double v) {
  char buffer[40];
  std::snprintf(buffer, sizeof buffer, "%.17g", v);
  return buffer;
}

}  // namespace

std::string defaultShapeLibrary() {
  // Found from this library's own file (an install keeps it in lib/ beside share/), then from the program's
  // (a build tree's bin/), then in the source tree the build came from.
  std::vector<fs::path> candidates;
  Dl_info info{};
  if (dladdr(reinterpret_cast<void*>(&defaultShapeLibrary), &info) != 0 && info.dli_fname != nullptr)
    candidates.push_back(fs::path(info.dli_fname).parent_path() / "../share/clumpkit/stones");
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  candidates.push_back(exe.parent_path() / "../share/clumpkit/stones");
  candidates.push_back(exe.parent_path() / "../../data/stones");
  for (const fs::path& candidate : candidates)
    if (fs::is_directory(candidate)) return fs::weakly_canonical(candidate).string();
  return (fs::path(CLUMPKIT_DATA_DIR) / "stones").string();
}

double gyrationShearRate(double angle_deg, double period_s) {
  return std::tan(angle_deg * M_PI / 180.0) * 2.0 * M_PI / period_s;
}

double inertialNumber(double rate, double size_m, double pressure_pa, double density) {
  return rate * size_m / std::sqrt(pressure_pa / density);
}

/// A compaction checkpoint: where the run was and what it had measured, then the world's own bit-for-bit
/// checkpoint. A gyratory run writes checkpoint.bin once the platen has seated and after every gyration;
/// every run writes settled.bin once the specimen has settled, which may start any procedure.
struct CompactionCheckpoint {
  bool settled_only = false;  ///< settled.bin: the settled specimen, before any procedure
  std::string fingerprint;    ///< MixtureConfig::fingerprint (settled.bin: specimen_fingerprint)
  int gyrations_done = 0;
  double gyration_start = 0.0;  ///< simulated time at which the gyrations began, s
  std::int64_t settled_at = 0;
  double settled_top = 0.0, settled_core_fraction = 0.0;
  double largest_overlap_ratio = 0.0;  ///< seen so far (StabilityCheck)
  double mastic_gap = 0.0;             ///< m, the film's gap when written ("film" mastic; else 0)
  double mastic_gap_target = 0.0;      ///< m, where the gap goes next (over the next gyration, or walking)
  double mastic_drainage = 1.0;        ///< the film's drainage when written
  std::vector<CompactionRow> rows;
};

// Version 2: clumps numbered bottom to top, a default gyration period of 0.02 s, and libdem's contact and
// drift arithmetic of 2026-12-17; a version-1 checkpoint would not continue bit for bit under any of them.
// Version 3: the settled-specimen checkpoint, the mixed poured column and libdem's pair torques (later on
// 2026-12-17).
// Version 4: libdem stores the clumps in its own order (sorted at the first step and after settling).
// Version 5: the column is poured testing member spheres, not bounding spheres (other stones per clump id).
// Version 6: the gyrations start once the platen has seated (a gyratory checkpoint's history has the hold).
// Version 7: the default gyration period is 0.01 s; the fingerprint hashes the mixture as written, so a
// run that left period_s to the default would otherwise continue at another period. The header keeps the
// largest overlap ratio seen.
// Version 8: rows carry VMA, VFA, the platen's pressure, the shear stress, the film and the fabric; the
// header keeps the mastic film's gap, which changes during the run.
// Version 9: the film is a cushion in parallel with the squeeze flow, with the fines' remoulding, and its
// defaults changed: a specimen settled or compacted with the old film would go on with other physics.
// Version 10: the mould is a prescribed pose, held at the end of each step, with the tilt's growth in its
// angular velocity: a gyratory checkpoint of the old motion would go on with another.
// Version 11: during the gyrations the platen's speed cap is a strain per gyration
// (max_strain_per_gyration), not 0.2 m/s: a checkpoint of the old cap would go on with another.
constexpr const char* kCompactCheckpointMagic = "clumpkit-compact-checkpoint 11";
constexpr const char* kCompactCheckpointFile = "checkpoint.bin";
constexpr const char* kSettledCheckpointFile = "settled.bin";

namespace {

/// A row's measured values in compaction.csv order (after the gyration number).
constexpr double CompactionRow::*kRowValues[] = {&CompactionRow::time,
                                                 &CompactionRow::height_mm,
                                                 &CompactionRow::solid_fraction,
                                                 &CompactionRow::gmm_percent,
                                                 &CompactionRow::air_voids,
                                                 &CompactionRow::coordination_number,
                                                 &CompactionRow::mean_contact_force,
                                                 &CompactionRow::vma,
                                                 &CompactionRow::vfa,
                                                 &CompactionRow::platen_pressure_kpa,
                                                 &CompactionRow::shear_stress_kpa,
                                                 &CompactionRow::film_thickness_mm,
                                                 &CompactionRow::fabric_anisotropy};

// Row values as C99 hex floats: exact, and NaN (a row without contacts) survives, which JSON numbers lack.
std::string exactNumber(double v) {
  char text[48];
  std::snprintf(text, sizeof text, "%a", v);
  return text;
}

double exactNumber(const nlohmann::json& j) {
  const std::string text = j.get<std::string>();
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (end == text.c_str() || *end != '\0') throw std::invalid_argument("bad number '" + text + "'");
  return v;
}

void writeCompactionCheckpoint(const fs::path& path, const CompactionCheckpoint& c, const dem::World& world) {
  nlohmann::json j;
  j["stage"] = c.settled_only ? "settled" : "gyratory";
  j["fingerprint"] = c.fingerprint;
  j["gyrations_done"] = c.gyrations_done;
  j["gyration_start"] = exactNumber(c.gyration_start);
  j["settled_at"] = c.settled_at;
  j["settled_top"] = exactNumber(c.settled_top);
  j["settled_core_fraction"] = exactNumber(c.settled_core_fraction);
  j["largest_overlap_ratio"] = exactNumber(c.largest_overlap_ratio);
  j["mastic_gap"] = exactNumber(c.mastic_gap);
  j["mastic_gap_target"] = exactNumber(c.mastic_gap_target);
  j["mastic_drainage"] = exactNumber(c.mastic_drainage);
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& r : c.rows) {
    nlohmann::json row = nlohmann::json::array({r.gyration});
    for (const auto value : kRowValues) row.push_back(exactNumber(r.*value));
    rows.push_back(row);
  }
  j["rows"] = rows;
  std::ostringstream out;
  out << kCompactCheckpointMagic << '\n' << j.dump() << '\n';
  world.saveCheckpoint(out);
  clump::writeFileAtomically(path.string(), out.str());
}

/// Whether a checkpoint file holds a settled specimen (settled.bin) rather than a gyratory run; a file
/// that cannot be read says no here and gets its error from readCompactionCheckpoint.
bool checkpointIsSettled(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::string magic, header;
  if (!std::getline(in, magic) || magic != kCompactCheckpointMagic || !std::getline(in, header)) return false;
  const nlohmann::json j = nlohmann::json::parse(header, nullptr, false);
  return j.is_object() && j.contains("stage") && j["stage"] == "settled";
}

/// Reads a checkpoint into `c` and `world` (built from the same mixture), calling `before_world` with the
/// header read just before the world's own state; throws InputError naming the file when it is missing,
/// damaged, from another mixture or from another checkpoint format version.
void readCompactionCheckpoint(const std::string& path, const MixtureConfig& config, CompactionCheckpoint* c,
                              dem::World& world, dem::MaterialId film_material,
                              const std::function<void(const CompactionCheckpoint&)>& before_world) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": --resume: cannot open the checkpoint");
  std::string magic, header;
  std::getline(in, magic);
  std::getline(in, header);
  if (magic.rfind("clumpkit-compact-checkpoint ", 0) == 0 && magic != kCompactCheckpointMagic)
    throw InputError(path + ": --resume: checkpoint format '" + magic +
                     "' is from another clumpkit version (" + kCompactCheckpointMagic +
                     " expected); run the compaction again");
  if (magic != kCompactCheckpointMagic) throw InputError(path + ": --resume: not a compaction checkpoint");
  try {
    const nlohmann::json j = nlohmann::json::parse(header);
    const std::string stage = j.at("stage").get<std::string>();
    if (stage != "settled" && stage != "gyratory")
      throw std::invalid_argument("unknown stage '" + stage + "'");
    c->settled_only = stage == "settled";
    c->fingerprint = j.at("fingerprint").get<std::string>();
    c->gyrations_done = j.at("gyrations_done").get<int>();
    c->gyration_start = exactNumber(j.at("gyration_start"));
    c->settled_at = j.at("settled_at").get<std::int64_t>();
    c->settled_top = exactNumber(j.at("settled_top"));
    c->settled_core_fraction = exactNumber(j.at("settled_core_fraction"));
    c->largest_overlap_ratio = exactNumber(j.at("largest_overlap_ratio"));
    c->mastic_gap = exactNumber(j.at("mastic_gap"));
    c->mastic_gap_target = exactNumber(j.at("mastic_gap_target"));
    c->mastic_drainage = exactNumber(j.at("mastic_drainage"));
    for (const auto& r : j.at("rows")) {
      CompactionRow row;
      row.gyration = r.at(0).get<int>();
      for (size_t k = 0; k < std::size(kRowValues); ++k) row.*kRowValues[k] = exactNumber(r.at(k + 1));
      c->rows.push_back(row);
    }
  } catch (const std::exception& e) {  // JSON errors and bad numbers
    throw InputError(path + ": --resume: damaged checkpoint header: " + e.what());
  }
  if (!c->settled_only && config.procedure.type != ProcedureType::Gyratory)
    throw InputError(config.file + ": /procedure/type: " + path +
                     " continues a gyratory compaction; start other procedures from settled.bin");
  if (c->settled_only && c->fingerprint != config.specimen_fingerprint)
    throw InputError(path +
                     ": --resume: the settled specimen was made from another mixture (only the procedure and "
                     "the outputs may change between the runs)");
  if (!c->settled_only && c->fingerprint != config.fingerprint)
    throw InputError(path +
                     ": --resume: the checkpoint was written for another mixture (only the gyration "
                     "counts and the outputs may change between the runs)");
  if (!c->settled_only && c->gyrations_done > config.procedure.gyrations)
    throw InputError(config.file + ": /procedure/gyrations: the checkpoint has already done " +
                     std::to_string(c->gyrations_done) + " gyrations");
  try {
    // The film's gap first: the bonds of the checkpoint reach that far.
    if (film_material >= 0 && c->mastic_gap > 0.0) {
      dem::MasticDef film = world.material(film_material).mastic;
      film.gap = c->mastic_gap;
      film.film_drainage = c->mastic_drainage;
      world.setMastic(film_material, film);
    }
    before_world(*c);  // the walls' motions, which the world's checkpoint checks
    world.loadCheckpoint(in);
  } catch (const dem::Error& e) {
    throw InputError(path + ": --resume: " + e.what());
  }
}

constexpr double kPlatenMaxSpeed = 0.2;  ///< m/s: the servo platen's speed cap
/// The usual upper bound of quasi-static deformation (GDR MiDi 2004).
constexpr double kQuasiStaticInertialNumber = 1e-3;
/// The film's gyration inertial numbers between which the period study puts %Gmm at N_des within 0.5 of
/// the calibrated default's, interpolated linearly in log period between the periods it ran
/// (docs/formats/mixture.md, "Gyration speed"): outside them the curve moves with period_s by more than
/// that, and the run says so.
constexpr double kStudiedInertialNumberLow = 5.9e-3, kStudiedInertialNumberHigh = 1.2e-2;
/// The time step, as a fraction of the stable estimate, of the convergence study: a coarser step was not
/// shown to give the same curve.
constexpr double kStudiedTimeStepSafety = 0.5;
constexpr double kSeatMaxS = 1.0;  ///< s: longest hold for the platen to seat before the gyrations

/// Mean equivalent-sphere diameter of the stones, weighted by mass, m.
double massWeightedStoneSize(const std::vector<Stone>& stones) {
  double volume = 0.0, weighted = 0.0;
  for (const Stone& s : stones) {
    volume += s.volume_m3;
    weighted += s.volume_m3 * std::cbrt(6.0 * s.volume_m3 / M_PI);
  }
  return volume > 0.0 ? weighted / volume : 0.0;
}

/// The gyrations' film viscosity scale: a gyration period_s long instead of the laboratory's lab_period_s
/// keeps the viscous number eta * shear rate / pressure of the laboratory (docs/formats/mixture.md,
/// "Mastic").
double viscosityScale(const MixtureConfig& config) {
  return config.mastic.film() ? config.procedure.period_s / config.mastic.lab_period_s : 1.0;
}

GyratoryProcedure::Settings gyratorySettings(const MixtureConfig& config, double start) {
  GyratoryProcedure::Settings s;
  s.gyrations = config.procedure.gyrations;
  s.angle_deg = config.procedure.angle_deg;
  s.period_s = config.procedure.period_s;
  s.max_strain_per_gyration = config.procedure.max_strain_per_gyration;
  s.start = start;
  if (config.mastic.film()) s.film_viscosity = config.mastic.viscosity_pa_s * viscosityScale(config);
  return s;
}

/// The clocks, the step count and libdem's stage times at a moment of the run: summary.json times each
/// stage apart, so that benchmarks can time the compaction alone.
struct Mark {
  std::chrono::steady_clock::time_point wall = std::chrono::steady_clock::now();
  std::clock_t cpu = std::clock();
  std::int64_t step = 0;
  dem::StageTimes stages;
  static Mark of(const dem::World& world) {
    Mark m;
    m.step = world.stepCount();
    m.stages = world.stageTimes();
    return m;
  }
};

/// What a run carries from stage to stage into summary.json and the checkpoints.
struct Run {
  Run(const MixtureConfig& c, const CompactionOptions& options)
      : config(c), out(options.output_dir), resume_path(options.resume) {}
  const MixtureConfig& config;
  const fs::path out;
  const std::string resume_path;
  CompactionCheckpoint resumed;
  bool resuming = false;      // within a gyratory compaction (checkpoint.bin)
  bool from_settled = false;  // settled.bin: skip the settling, then go on as a fresh run
  double dt = 0.0;            // s, the world's time step
  // The settled specimen.
  std::int64_t settled_at = 0;
  bool came_to_rest = false;
  double settled_top = 0.0, settled_core_fraction = 0.0;
  double core_band = 0.0;  // m: the core stays this far from every boundary
  Core settled_core;
  std::string settle_warning;
  // Gyratory only.
  double gyration_start = 0.0;      // simulated time at which the first gyration began, s
  nlohmann::json inertial_summary;  // the gyration's inertial number and its parts
  nlohmann::json time_scaling;      // the dimensionless groups and the converged range
  std::vector<std::string> scaling_warnings;
  // Where each stage began: the run, the settling, the compaction, the gyrations (after the seating).
  Mark start, settle, compaction, gyrations, end;
};

/// The film's state for a checkpoint ("film" mastic; the defaults otherwise).
void keepFilm(const Compactor& compactor, CompactionCheckpoint* c) {
  const MasticFilm* film = compactor.film ? &*compactor.film : nullptr;
  const dem::MasticDef* def = film ? &compactor.world.material(film->material()).mastic : nullptr;
  c->mastic_gap = film ? def->gap : 0.0;
  c->mastic_gap_target = film ? film->target() : 0.0;
  c->mastic_drainage = film ? def->film_drainage : 1.0;
}

/// The command's observer: progress lines, a VTU frame per row and of the settled specimen, the rows (a
/// resumed run's first), and, once `checkpoint` is set (a gyratory compaction), checkpoint.bin after each.
class RunRecorder final : public ProgressLines {
 public:
  RunRecorder(dem::OutputWriter* writer, const Compactor& compactor, fs::path checkpoint_path)
      : writer_(writer), compactor_(compactor), checkpoint_path_(std::move(checkpoint_path)) {}
  std::vector<CompactionRow> rows;
  std::optional<CompactionCheckpoint> checkpoint;  ///< the header of checkpoint.bin (gyratory only)

  void measured(const CompactionRow& row, const dem::World& world) override {
    rows.push_back(row);
    if (writer_) writer_->write(world);
    if (!checkpoint) return;
    checkpoint->gyrations_done = row.gyration;
    checkpoint->largest_overlap_ratio = compactor_.stability.largest;
    keepFilm(compactor_, &*checkpoint);
    checkpoint->rows = rows;
    writeCompactionCheckpoint(checkpoint_path_, *checkpoint, world);
  }
  void settled(const dem::World& world) override {
    if (writer_) writer_->write(world);
  }

 private:
  dem::OutputWriter* writer_;
  const Compactor& compactor_;
  fs::path checkpoint_path_;
};

/// --resume: the world was rebuilt from the mixture exactly as before (same seed) and takes the
/// checkpoint's state. Wall motion kinds are part of the scene, not of the checkpoint: a gyratory
/// checkpoint needs the servo platen and the mould's motion set first; a settled specimen still has the
/// fixed platen of the settling.
void resumeRun(Run& run, Specimen& specimen, Compactor& compactor) {
  dem::World& world = specimen.world;
  run.from_settled = checkpointIsSettled(run.resume_path);
  if (!run.from_settled) compactor.servoPlaten(kPlatenMaxSpeed);
  readCompactionCheckpoint(run.resume_path, run.config, &run.resumed, world,
                           compactor.film ? specimen.stone_material : -1, [&](const CompactionCheckpoint& c) {
                             if (!c.settled_only && c.gyrations_done > 0)
                               GyratoryProcedure(gyratorySettings(run.config, c.gyration_start))
                                   .prescribeMould(world, specimen.mould, specimen.platen);
                           });
  if (run.from_settled)
    std::fprintf(stderr, "compact: settled specimen from %s\n", run.resume_path.c_str());
  else
    std::fprintf(stderr, "compact: resumed from %s after %d gyrations\n", run.resume_path.c_str(),
                 run.resumed.gyrations_done);
  run.resuming = !run.from_settled;
  compactor.stability.largest = run.resumed.largest_overlap_ratio;
  if (compactor.film) {  // as the checkpoint left the film
    const double gap = world.material(specimen.stone_material).mastic.gap;
    compactor.film->retarget(gap, run.resumed.mastic_gap_target > 0.0 ? run.resumed.mastic_gap_target : gap);
  }
}

/// Settles the poured specimen (or takes the settled one of the checkpoint) and, when it settled here,
/// keeps it in settled.bin.
void settleSpecimen(Run& run, Compactor& compactor, RunRecorder& recorder, const StoneList& stones,
                    double mould_radius) {
  const MixtureConfig& config = run.config;
  dem::World& world = compactor.world;
  run.settle = Mark::of(world);
  run.dt = world.timeStep();
  SettleProcedure::Settings settings;
  settings.kinetic_energy_per_stone = config.settle_kinetic_energy;
  settings.max_s = config.settle_max_s;
  const SettleProcedure procedure(settings);
  const bool settled = run.resuming || run.from_settled;
  SettleResult result;
  if (settled) {
    // A settled specimen records only the step it settled at: one at the cap reached it by time.
    result.steps = run.resumed.settled_at;
    result.came_to_rest = run.resumed.settled_at < procedure.stepCap(run.dt);
    result.top = run.resumed.settled_top;
  } else {
    result = procedure.run(compactor, &recorder);
  }
  run.settled_at = result.steps;
  run.came_to_rest = result.came_to_rest;
  if (!run.came_to_rest) {
    char text[256];
    std::snprintf(
        text, sizeof text,
        "settling stopped at settle.max_s (%.3g s) before the mean kinetic energy per stone fell "
        "below settle.kinetic_energy_per_stone (%.3g J): the specimen was loaded while still moving; "
        "raise settle.max_s",
        config.settle_max_s, config.settle_kinetic_energy);
    run.settle_warning = text;
    if (!settled) std::fprintf(stderr, "compact: warning: %s\n", text);
  }
  // The core excludes two of the largest stone sizes (diameters, for spheres) next to every boundary.
  run.core_band = 2.0 * stones.largest_size;
  run.settled_top = result.top;
  run.settled_core = coreOf(mould_radius, 0.0, run.settled_top, run.core_band);
  run.settled_core_fraction =
      settled ? run.resumed.settled_core_fraction : coreSolidFraction(world, run.settled_core);
  if (settled) return;
  CompactionCheckpoint specimen;
  specimen.settled_only = true;
  specimen.fingerprint = config.specimen_fingerprint;
  specimen.settled_at = run.settled_at;
  specimen.settled_top = run.settled_top;
  specimen.settled_core_fraction = run.settled_core_fraction;
  specimen.largest_overlap_ratio = compactor.stability.largest;
  keepFilm(compactor, &specimen);
  writeCompactionCheckpoint(run.out / kSettledCheckpointFile, specimen, world);
}

/// The gyration's inertial number and the dimensionless groups that set the regime (docs/formats/mixture.md,
/// "Gyration speed"): the inertial number, the stiffness number (contact stiffness against the pressure on
/// a stone) and, with a film, the viscous number; warnings where the studies do not reach.
void describeTimeScaling(Run& run, const dem::World& world, const StoneList& stones, bool film) {
  const MixtureConfig& config = run.config;
  const ProcedureConfig& proc = config.procedure;
  const double stone_size = massWeightedStoneSize(stones.stones);
  const double rate = gyrationShearRate(proc.angle_deg, proc.period_s);
  const double inertial = inertialNumber(rate, stone_size, proc.pressure_kpa * 1e3, config.stone.density);
  run.inertial_summary = {{"value", inertial},
                          {"shear_rate_per_s", rate},
                          {"stone_size_mm", stone_size / kMm},
                          {"quasi_static_below", kQuasiStaticInertialNumber}};
  std::fprintf(stderr,
               "compact: gyration inertial number %.3g (shear rate %.3g /s, stones of %.1f mm), %s the "
               "usual quasi-static bound of 1e-3 (docs/formats/mixture.md, \"Gyration speed\", on how "
               "the period changes "
               "the heights)\n",
               inertial, rate, stone_size / kMm, inertial < kQuasiStaticInertialNumber ? "below" : "above");
  const double pressure = proc.pressure_kpa * 1e3;
  // "auto" took its fraction of the estimate when the world was prepared; the estimate moves with the
  // film's constants since.
  const double step_ratio =
      config.time_step > 0.0 ? world.timeStep() / world.stableTimeStep() : config.time_step_safety;
  const double stiffness = config.stone.contact == dem::ContactLaw::Linear
                               ? config.stone.normal_stiffness / (pressure * stone_size)
                               : std::pow(config.stone.youngs_modulus / pressure, 2.0 / 3.0);
  run.time_scaling = {{"inertial_number", inertial},
                      {"studied_inertial_numbers", {kStudiedInertialNumberLow, kStudiedInertialNumberHigh}},
                      {"stiffness_number", stiffness},
                      {"time_step_over_stable", step_ratio},
                      {"studied_time_step_over_stable_up_to", kStudiedTimeStepSafety},
                      {"platen_max_strain_per_gyration", config.procedure.max_strain_per_gyration}};
  if (film)
    run.time_scaling["viscous_number"] =
        config.mastic.viscosity_pa_s * viscosityScale(config) * rate / pressure;
  auto& warnings = run.scaling_warnings;
  if (!film)
    warnings.push_back(
        "no gyration period was found at which the curve of this mastic model stops moving with period_s "
        "(the period study covers the film; docs/formats/mixture.md, \"Gyration speed\")");
  else if (inertial < kStudiedInertialNumberLow || inertial > kStudiedInertialNumberHigh)
    warnings.push_back("the gyration's inertial number " + csvNumber(inertial) + " is outside " +
                       csvNumber(kStudiedInertialNumberLow) + "-" + csvNumber(kStudiedInertialNumberHigh) +
                       ", where the period study puts %Gmm at N_des within 0.5 of the "
                       "calibrated default: here it moves "
                       "with period_s by more (docs/formats/mixture.md, \"Gyration speed\")");
  if (step_ratio > kStudiedTimeStepSafety * (1.0 + 1e-9))
    warnings.push_back("the time step is " + csvNumber(step_ratio) + " of the stable estimate, above the " +
                       csvNumber(kStudiedTimeStepSafety) +
                       " of the convergence study: the step may shape the result");
  for (const auto& w : warnings) std::fprintf(stderr, "compact: warning: %s\n", w.c_str());
}

/// Gyratory compaction: the pressure applied first (a short ramp), held until the platen seats, then the
/// gyrations; checkpoint.bin once seated and after every gyration. A resumed run goes on from its
/// checkpoint's gyration.
void gyrate(Run& run, Compactor& compactor, RunRecorder& recorder, const StoneList& stones,
            double target_force) {
  dem::World& world = compactor.world;
  CompactionCheckpoint header;
  header.fingerprint = run.config.fingerprint;
  header.settled_at = run.settled_at;
  header.settled_top = run.settled_top;
  header.settled_core_fraction = run.settled_core_fraction;
  if (run.resuming) {
    recorder.rows = run.resumed.rows;
    if (compactor.film) compactor.film->retarget(run.resumed.mastic_gap, run.resumed.mastic_gap_target);
    header.gyration_start = run.resumed.gyration_start;
    recorder.checkpoint = header;
  } else {
    SeatProcedure::Settings seat;
    seat.force = target_force;
    seat.ramp_s = 0.25 * kPreparationPeriod;  // a quarter gyration of the default: any period seats alike
    seat.max_s = kSeatMaxS;
    seat.require_rest = !compactor.film;
    const SeatResult seated = SeatProcedure(seat).run(compactor, &recorder);
    if (!seated.seated)
      std::fprintf(stderr, "compact: warning: the platen did not seat within %.2g s; gyrating anyway\n",
                   kSeatMaxS);
    std::fprintf(stderr, "compact: platen seated after %.3g s at %.2f mm\n",
                 static_cast<double>(seated.ramp_steps + seated.hold_steps) * run.dt,
                 compactor.platenHeight() / kMm);
    header.gyration_start = world.time();
    recorder.checkpoint = header;
    recorder.measured(compactor.measure(0), world);  // the seated specimen, and its checkpoint
  }
  describeTimeScaling(run, world, stones, compactor.film.has_value());
  run.gyration_start = header.gyration_start;
  const GyratoryProcedure gyratory(gyratorySettings(run.config, run.gyration_start));
  run.gyrations = Mark::of(world);
  gyratory.run(compactor, run.resuming ? run.resumed.gyrations_done : 0, &recorder);
}

/// The procedure on the settled specimen: the platen is placed on it and servo-controlled to the target
/// force (settle: it only rests on the highest stone, without load).
void compactSpecimen(Run& run, Compactor& compactor, RunRecorder& recorder, const StoneList& stones,
                     double mould_radius) {
  const ProcedureConfig& proc = run.config.procedure;
  run.compaction = Mark::of(compactor.world);
  const double mould_area = M_PI * mould_radius * mould_radius;
  const double target_force = proc.pressure_kpa * 1e3 * mould_area;
  if (!run.resuming) {
    compactor.servoPlaten(kPlatenMaxSpeed);
    compactor.restPlatenOnSpecimen(1e-4);
  }
  if (proc.type == ProcedureType::Settle) {
    recorder.measured(compactor.measure(0), compactor.world);  // the poured specimen under the resting platen
  } else if (proc.type == ProcedureType::Static) {
    StaticProcedure::Settings press;
    press.force = target_force;
    press.ramp_s = proc.ramp_s;
    press.hold_s = proc.hold_s;
    press.load_steps = proc.load_steps;
    StaticProcedure(press).run(compactor, &recorder);
  } else {
    gyrate(run, compactor, recorder, stones, target_force);
  }
  run.end = Mark();
}

/// compaction.csv (every row) and coordination.csv (the rows this run recorded: after a resumed run's).
void writeRowFiles(const fs::path& out, const std::vector<CompactionRow>& rows, size_t first_recorded,
                   const std::vector<SizeClass>& classes) {
  std::ostringstream csv;
  csv << "gyration,time,height,solid_fraction,gmm_percent,air_voids,coordination_number,mean_contact_force,"
         "vma,vfa,platen_pressure_kpa,shear_stress_kpa,film_thickness_mm,fabric_anisotropy\n";
  for (const auto& r : rows) {
    csv << r.gyration;
    for (const auto value : kRowValues) csv << ',' << csvNumber(r.*value);
    csv << '\n';
  }
  clump::writeFileAtomically((out / "compaction.csv").string(), csv.str());
  std::ostringstream cc;
  cc << "gyration";
  for (const auto& c : classes) cc << ",z_" << csvNumber(c.lower_mm) << '_' << csvNumber(c.upper_mm);
  cc << '\n';
  for (size_t r = first_recorded; r < rows.size(); ++r) {
    cc << rows[r].gyration;
    for (const double z : rows[r].class_coordination) cc << ',' << csvNumber(z);
    cc << '\n';
  }
  clump::writeFileAtomically((out / "coordination.csv").string(), cc.str());
}

void writeSpheres(const fs::path& out, const dem::World& world) {
  std::ostringstream spheres;
  spheres << "clump,x,y,z,r\n";
  for (int s = 0; s < world.numSpheres(); ++s) {
    const Vec3 p = world.spherePosition(s) / kMm;
    spheres << world.sphereClump(s) << ',' << csvNumber(p.x()) << ',' << csvNumber(p.y()) << ','
            << csvNumber(p.z()) << ',' << csvNumber(world.sphereRadius(s) / kMm) << '\n';
  }
  clump::writeFileAtomically((out / "spheres_final.csv").string(), spheres.str());
}

/// The final specimen's vertical air-void profile, on a lattice of 20 slices.
struct Profile {
  static constexpr int kSlices = 20;
  double height = 0.0;  ///< m
  LatticeSample sample;
  MasticFill fill;
  std::vector<double> slice_air;
  /// Air voids of the bottom (0), middle (1) or top (2) third, from the slices.
  double third(int k) const {
    double sum = 0.0;
    long long n = 0;
    for (int sl = 0; sl < kSlices; ++sl)
      if (sl * 3 / kSlices == k) {
        sum += slice_air[static_cast<size_t>(sl)] *
               static_cast<double>(sample.slice_points[static_cast<size_t>(sl)]);
        n += sample.slice_points[static_cast<size_t>(sl)];
      }
    return n > 0 ? sum / static_cast<double>(n) : 0.0;
  }
};

/// Stone volume per slice sampled on a lattice (overlaps count once); the mastic is the film of the
/// measurement ("film"), or else spread in proportion to the stone. Writes air_void_profile.csv.
Profile airVoidProfile(const fs::path& out, const Specimen& specimen, const StoneList& stones) {
  const dem::World& world = specimen.world;
  const double mould_area = M_PI * specimen.mould_radius * specimen.mould_radius;
  const SpecimenVolumes& volumes = stones.volumes;
  const bool film = specimen.film.has_value();
  Profile profile;
  const double h = profile.height = world.wall(specimen.platen).point.z();
  const int slices = Profile::kSlices;
  SpecimenRegion whole;
  whole.axis_point = world.wall(specimen.mould).point;
  whole.axis = world.wall(specimen.mould).normal;
  whole.radius = specimen.mould_radius;
  whole.z_high = h;
  profile.sample = sampleLattice(world, whole, latticeSpacing(world, mould_area * h, 2e6),
                                 film ? specimen.film->cap : 0.0, slices);
  profile.fill = fillMastic(profile.sample, volumes.voidless_volume_mm3 * 1e-9 / (mould_area * h));
  const double mastic_per_stone =
      volumes.stone_volume_mm3 > 0 ? volumes.mastic_volume_mm3 / volumes.stone_volume_mm3 : 0.0;
  profile.slice_air.assign(slices, 0.0);
  std::ostringstream csv;
  csv << "z_bottom_mm,z_top_mm,stone_fraction,air_voids\n";
  for (int k = 0; k < slices; ++k) {
    const long long n = profile.sample.slice_points[static_cast<size_t>(k)];
    const double f =
        n > 0 ? static_cast<double>(profile.sample.slice_in_stone[static_cast<size_t>(k)]) / n : 0.0;
    double& air = profile.slice_air[static_cast<size_t>(k)];
    air = film ? profile.fill.slice_air[static_cast<size_t>(k)] : 1.0 - f * (1.0 + mastic_per_stone);
    csv << csvNumber(k * h / slices / kMm) << ',' << csvNumber((k + 1) * h / slices / kMm) << ','
        << csvNumber(f) << ',' << csvNumber(air) << '\n';
  }
  clump::writeFileAtomically((out / "air_void_profile.csv").string(), csv.str());
  return profile;
}

/// Height and air voids against gyrations on a log axis, as SGC reports show; %Gmm with the laboratory's
/// curve over it when the mixture names one; the gyratory shear stress.
void writePlots(const fs::path& out, const MixtureConfig& config, const std::vector<CompactionRow>& rows) {
  PlotSeries height{"height", {}, {}}, voids{"air voids", {}, {}};
  PlotSeries gmm{"simulated", {}, {}}, lab{"laboratory", {}, {}}, shear{"shear stress", {}, {}};
  for (const auto& r : rows) {
    if (r.gyration < 1) continue;
    height.x.push_back(r.gyration);
    height.y.push_back(r.height_mm);
    voids.x.push_back(r.gyration);
    voids.y.push_back(100.0 * r.air_voids);
    gmm.x.push_back(r.gyration);
    gmm.y.push_back(r.gmm_percent);
    shear.x.push_back(r.gyration);
    shear.y.push_back(r.shear_stress_kpa);
  }
  const bool gyratory = config.procedure.type == ProcedureType::Gyratory;
  const char* x_label = gyratory ? "gyrations" : "load step";
  PlotOptions ho{"Specimen height", x_label, "height (mm)", true, false};
  PlotOptions vo{"Air voids", x_label, "air voids (%)", true, false};
  clump::writeFileAtomically((out / "height.svg").string(), svgLinePlot({height}, ho));
  clump::writeFileAtomically((out / "air_voids.svg").string(), svgLinePlot({voids}, vo));
  std::vector<PlotSeries> series{gmm};
  if (!config.laboratory.empty()) {
    for (size_t i = 0; i < config.laboratory.gyrations.size(); ++i)
      if (config.laboratory.gyrations[i] >= 1) {
        lab.x.push_back(config.laboratory.gyrations[i]);
        lab.y.push_back(config.laboratory.gmm_percent[i]);
      }
    lab.label = "laboratory (" + config.laboratory.source + ")";
    lab.markers = false;
    series.push_back(lab);
  }
  PlotOptions go{"Densification", x_label, "%Gmm", true, false};
  clump::writeFileAtomically((out / "gmm.svg").string(), svgLinePlot(series, go));
  if (gyratory) {
    PlotOptions so{"Gyratory shear stress", "gyrations", "shear stress (kPa)", true, false};
    clump::writeFileAtomically((out / "shear_stress.svg").string(), svgLinePlot({shear}, so));
  }
}

/// %Gmm at gyration n, or null when no row has it.
nlohmann::json gmmAt(const std::vector<CompactionRow>& rows, int n) {
  for (const auto& r : rows)
    if (r.gyration == n) return r.gmm_percent;
  return nullptr;
}

/// Superpave's criteria (AASHTO R 35): at most 89 % at N_ini, 96 % at N_des (the design's 4 % air voids: a
/// target, read as the difference), at most 98 % at N_max; and the volumetrics at N_des.
void summariseGyrations(nlohmann::json& summary, const ProcedureConfig& proc,
                        const std::vector<CompactionRow>& rows) {
  summary["gmm_percent"] = {{"n_ini", gmmAt(rows, proc.n_ini)},
                            {"n_des", gmmAt(rows, proc.n_des)},
                            {"n_max", gmmAt(rows, proc.n_max)},
                            {"seated", gmmAt(rows, 0)}};
  summary["gyrations"] = {{"n_ini", proc.n_ini}, {"n_des", proc.n_des}, {"n_max", proc.n_max}};
  auto atMost = [&](int n, double limit) {
    const nlohmann::json g = gmmAt(rows, n);
    return nlohmann::json{
        {"gyrations", n},
        {"gmm_percent", g},
        {"at_most", limit},
        {"pass", g.is_null() ? nlohmann::json(nullptr) : nlohmann::json(g.get<double>() <= limit)}};
  };
  const nlohmann::json g_des = gmmAt(rows, proc.n_des);
  summary["superpave"] = {{"n_ini", atMost(proc.n_ini, 89.0)},
                          {"n_des",
                           {{"gyrations", proc.n_des},
                            {"gmm_percent", g_des},
                            {"target", 96.0},
                            {"difference", g_des.is_null() ? nlohmann::json(nullptr)
                                                           : nlohmann::json(g_des.get<double>() - 96.0)}}},
                          {"n_max", atMost(proc.n_max, 98.0)}};
  for (const auto& r : rows)
    if (r.gyration == proc.n_des)
      summary["at_n_des"] = {{"gmm_percent", r.gmm_percent},
                             {"air_voids", r.air_voids},
                             {"vma", r.vma},
                             {"vfa", r.vfa},
                             {"height_mm", r.height_mm}};
}

/// A laboratory compactor holds its pressure in every gyration; the servo platen may fall behind, held by
/// its speed cap while the specimen would consolidate faster, and then the curve lags. Names the gyrations
/// (after row 0, the seat) whose mean pressure was below 95 % of the set one while the platen fell at its cap
/// (within 2 %; empty if none): a shortfall with the platen below its cap is the servo's lag, not the cap's.
std::string pressureHeldWarning(const ProcedureConfig& proc, const std::vector<CompactionRow>& rows) {
  constexpr double kHeld = 0.95, kAtCap = 0.98;
  int first = -1, last = -1, count = 0;
  double lowest = proc.pressure_kpa;
  for (size_t k = 1; k < rows.size(); ++k) {
    const CompactionRow& r = rows[k];
    const double cap_mm = proc.max_strain_per_gyration * rows[k - 1].height_mm;
    if (!(r.platen_pressure_kpa < kHeld * proc.pressure_kpa) ||
        !(rows[k - 1].height_mm - r.height_mm >= kAtCap * cap_mm))
      continue;
    if (first < 0) first = r.gyration;
    last = r.gyration;
    ++count;
    lowest = std::min(lowest, r.platen_pressure_kpa);
  }
  if (count == 0) return "";
  char span[96];
  if (count == 1)
    std::snprintf(span, sizeof span, "gyration %d", first);
  else
    std::snprintf(span, sizeof span, "%d gyrations between N = %d and %d", count, first, last);
  char text[640];
  std::snprintf(
      text, sizeof text,
      "the platen held less than %.0f %% of %.0f kPa in %s (lowest %.0f kPa), falling at its speed cap "
      "procedure.max_strain_per_gyration (%.3g of the height a gyration): the specimen would have "
      "consolidated faster, and the curve lags there",
      100.0 * kHeld, proc.pressure_kpa, span, lowest, proc.max_strain_per_gyration);
  return text;
}

/// The simulated curve against the laboratory's at every count both have.
nlohmann::json laboratorySummary(const MixtureConfig& config, const std::vector<CompactionRow>& rows) {
  const bool gyratory = config.procedure.type == ProcedureType::Gyratory;
  const int n_des = config.procedure.n_des;
  nlohmann::json points = nlohmann::json::array();
  double worst = 0.0;
  int worst_n = -1;
  for (size_t i = 0; i < config.laboratory.gyrations.size(); ++i) {
    const int n = static_cast<int>(config.laboratory.gyrations[i]);
    const nlohmann::json g = gmmAt(rows, n);
    if (g.is_null()) continue;
    const double d = g.get<double>() - config.laboratory.gmm_percent[i];
    points.push_back({{"gyrations", n},
                      {"laboratory", config.laboratory.gmm_percent[i]},
                      {"simulated", g},
                      {"difference", d}});
    if (std::abs(d) > std::abs(worst) || worst_n < 0) {
      worst = d;
      worst_n = n;
    }
  }
  nlohmann::json lab = {{"source", config.laboratory.source},
                        {"largest_difference", worst},
                        {"largest_difference_at", worst_n},
                        {"at_n_des", gyratory ? gmmAt(rows, n_des) : nlohmann::json(nullptr)},
                        {"points", points}};
  if (gyratory)
    for (const auto& p : points)
      if (p["gyrations"] == n_des) lab["difference_at_n_des"] = p["difference"];
  return lab;
}

/// The mastic film's constants, scales and last measurements ("film" mastic), with a warning when it could
/// not hold the mastic.
nlohmann::json filmSummary(const MixtureConfig& config, const Specimen& specimen, const Compactor& compactor,
                           const Profile& profile, const CompactionRow& last, nlohmann::json& warnings) {
  const ProcedureConfig& proc = config.procedure;
  const double mould_area = M_PI * specimen.mould_radius * specimen.mould_radius;
  const double voidless_m3 = specimen.film->voidless_volume;
  const double film_cap = specimen.film->cap;
  const long long film_short = compactor.film->shortMeasurements();
  const double rate = gyrationShearRate(proc.angle_deg, proc.period_s);
  const double eta = config.mastic.viscosity_pa_s * viscosityScale(config);
  nlohmann::json mastic = {{"model", "film"},
                           {"viscosity_pa_s", config.mastic.viscosity_pa_s},
                           {"simulated_viscosity_pa_s", eta},
                           {"viscosity_scale", viscosityScale(config)},
                           {"preparation_viscosity_scale", specimen.preparation_viscosity_scale},
                           {"viscous_number", eta * rate / (proc.pressure_kpa * 1e3)},
                           {"modulus_kpa", config.mastic.modulus_kpa},
                           {"friction", config.mastic.friction},
                           {"remoulding", config.mastic.remoulding},
                           {"min_gap_mm", config.mastic.min_gap_mm},
                           {"loose_film_thickness_mm", specimen.loose_film / kMm},
                           {"film_thickness_mm", last.film_thickness_mm},
                           {"film_cap_mm", film_cap / kMm},
                           {"lattice_gmm_percent", 100.0 * profile.fill.filled_fraction},
                           {"mass_balance_gmm_percent", 100.0 * voidless_m3 / (mould_area * profile.height)},
                           {"lattice_points", profile.sample.points},
                           {"lattice_stone_volume_mm3", static_cast<double>(profile.sample.in_stone) *
                                                            std::pow(profile.sample.spacing / kMm, 3)},
                           {"measurements_short_of_mastic", film_short}};
  if (film_short > 0) {
    const std::string warning = "the mastic film could not hold the mixture's mastic at " +
                                std::to_string(film_short) + " measurements (no room within " +
                                csvNumber(film_cap / kMm) +
                                " mm of the stones): %Gmm there counts only the mastic that fits";
    std::fprintf(stderr, "compact: warning: %s\n", warning.c_str());
    warnings.push_back(warning);
  }
  return mastic;
}

nlohmann::json coreJson(const Core& core, double fraction) {
  nlohmann::json j = {{"radius_mm", core.radius / kMm},
                      {"z_low_mm", core.z_low / kMm},
                      {"z_high_mm", core.z_high / kMm},
                      {"solid_fraction", nullptr}};
  if (std::isfinite(fraction)) j["solid_fraction"] = fraction;
  return j;
}

/// The final specimen: volumetrics, its core and the settled one's, the Superpave criteria, the profile's
/// thirds, the stones' orientation and the contacts.
void summariseSpecimen(nlohmann::json& summary, const Run& run, const Specimen& specimen,
                       const std::vector<CompactionRow>& rows, const StoneList& stones,
                       const Profile& profile) {
  const MixtureConfig& config = run.config;
  const dem::World& world = specimen.world;
  const CompactionRow& last = rows.back();
  summary["final_height_mm"] = last.height_mm;
  summary["warnings"] = nlohmann::json::array();
  if (!run.settle_warning.empty()) summary["warnings"].push_back(run.settle_warning);
  for (const auto& w : run.scaling_warnings) summary["warnings"].push_back(w);
  if (last.air_voids < 0.0) {
    // The fines are counted in the volumetrics but take no room in the model, so a coarse skeleton whose
    // voids cannot hold them reports negative air voids: the real specimen would be taller.
    const std::string warning =
        "the mastic (fines below the cut-off and binder) needs more room than the voids of the modelled "
        "stone skeleton, so the air voids come out negative; lower cutoff_mm or model the fines' volume";
    std::fprintf(stderr, "compact: warning: %s\n", warning.c_str());
    summary["warnings"].push_back(warning);
  }
  summary["air_voids"] = last.air_voids;
  summary["solid_fraction"] = last.solid_fraction;
  const Core core = coreOf(specimen.mould_radius, 0.0, world.wall(specimen.platen).point.z(), run.core_band);
  const double fraction = coreSolidFraction(world, core);
  summary["core_solid_fraction"] =
      std::isfinite(fraction) ? nlohmann::json(fraction) : nlohmann::json(nullptr);
  summary["core"] = coreJson(core, fraction);
  summary["core"]["wall_band_mm"] = run.core_band / kMm;
  summary["settled"] = {{"top_mm", run.settled_top / kMm},
                        {"came_to_rest", run.came_to_rest},
                        {"core", coreJson(run.settled_core, run.settled_core_fraction)}};
  const bool gyratory = config.procedure.type == ProcedureType::Gyratory;
  if (gyratory) {
    summariseGyrations(summary, config.procedure, rows);
    const std::string held = pressureHeldWarning(config.procedure, rows);
    if (!held.empty()) {
      std::fprintf(stderr, "compact: warning: %s\n", held.c_str());
      summary["warnings"].push_back(held);
    }
  }
  summary["final_gmm_percent"] = last.gmm_percent;
  summary["final_vma"] = last.vma;
  summary["final_vfa"] = last.vfa;
  if (!config.laboratory.empty()) summary["laboratory"] = laboratorySummary(config, rows);
  // Air voids in the bottom, middle and top thirds of the specimen, from the 20 slices of the profile.
  summary["air_void_profile"] = {
      {"bottom", profile.third(0)}, {"middle", profile.third(1)}, {"top", profile.third(2)}};
  summary["long_axis_angle_deg"] = {{"poured", specimen.poured_angle_deg},
                                    {"final", longAxisAngleDeg(world, specimen.long_axis)}};
  const ContactSummary cs =
      summariseContacts(world, specimen.clump_class, static_cast<int>(stones.classes.size()));
  nlohmann::json zc = nlohmann::json::array();
  for (size_t c = 0; c < stones.classes.size(); ++c)
    zc.push_back({{"lower_mm", stones.classes[c].lower_mm},
                  {"upper_mm", stones.classes[c].upper_mm},
                  {"coordination_number", cs.class_coordination[c]}});
  summary["contacts"] = {{"coordination_number", cs.coordination},
                         {"per_size_class", zc},
                         {"fabric_anisotropy", cs.fabric_anisotropy},
                         {"fabric_zz", cs.fabric_zz}};
}

/// Wall and processor time, libdem's stage times and the steps of each stage of this run, so that
/// benchmarks can time the compaction alone (per gyration).
void summariseTimes(nlohmann::json& summary, const Run& run, const dem::World& world) {
  const bool gyratory = run.config.procedure.type == ProcedureType::Gyratory;
  const auto now = std::chrono::steady_clock::now();
  summary["wall_time_s"] = std::chrono::duration<double>(now - run.start.wall).count();
  auto seconds = [](auto a, auto b) { return std::chrono::duration<double>(b - a).count(); };
  summary["stage_wall_time_s"] = {{"preparation", seconds(run.start.wall, run.settle.wall)},
                                  {"settle", seconds(run.settle.wall, run.compaction.wall)},
                                  {"compaction", seconds(run.compaction.wall, run.end.wall)},
                                  {"outputs", seconds(run.end.wall, std::chrono::steady_clock::now())}};
  // Processor time of all threads: on a loaded machine it measures the work where wall time cannot.
  auto cpu = [](std::clock_t a, std::clock_t b) { return static_cast<double>(b - a) / CLOCKS_PER_SEC; };
  summary["stage_cpu_time_s"] = {{"settle", cpu(run.settle.cpu, run.compaction.cpu)},
                                 {"compaction", cpu(run.compaction.cpu, run.end.cpu)}};
  // Where the simulation's wall time went in settling and in compaction (libdem's step stages).
  const dem::StageTimes& all = world.stageTimes();
  const dem::StageTimes& settled = run.compaction.stages;
  auto stages = [](const dem::StageTimes& a, const dem::StageTimes& b) {
    return nlohmann::json{{"integrate", a.integrate - b.integrate},
                          {"broad_phase", a.broad_phase - b.broad_phase},
                          {"contacts", a.contacts - b.contacts},
                          {"reduce", a.reduce - b.reduce},
                          {"neighbour_rebuilds", a.rebuilds - b.rebuilds},
                          {"rebuilds_for_clumps", a.rebuilds_for_clumps - b.rebuilds_for_clumps},
                          {"rebuilds_for_walls", a.rebuilds_for_walls - b.rebuilds_for_walls},
                          {"rebuilds_for_skin", a.rebuilds_for_skin - b.rebuilds_for_skin},
                          {"rebuilds_forced", a.rebuilds_forced - b.rebuilds_forced}};
  };
  summary["dem_stage_wall_time_s"] = {{"settle", stages(settled, dem::StageTimes{})},
                                      {"compaction", stages(all, settled)}};
  // Steps of this run per stage; a gyratory compaction's parts apart (seat: the load ramp and the hold
  // until the platen carries the load; none when resuming between gyrations).
  const std::int64_t end_step = world.stepCount();
  summary["steps"] = {{"settle", run.compaction.step - run.settle.step},
                      {"compaction", end_step - run.compaction.step}};
  if (gyratory) {
    const Mark& g = run.gyrations;
    summary["steps"]["seat"] = g.step - run.compaction.step;
    summary["steps"]["gyrations"] = end_step - g.step;
    summary["stage_wall_time_s"]["seat"] = seconds(run.compaction.wall, g.wall);
    summary["stage_wall_time_s"]["gyrations"] = seconds(g.wall, run.end.wall);
    summary["stage_cpu_time_s"]["seat"] = cpu(run.compaction.cpu, g.cpu);
    summary["stage_cpu_time_s"]["gyrations"] = cpu(g.cpu, run.end.cpu);
    summary["dem_stage_wall_time_s"]["seat"] = stages(g.stages, settled);
    summary["dem_stage_wall_time_s"]["gyrations"] = stages(all, g.stages);
  }
}

/// summary.json: the specimen, the mastic, the stones, the run's time step and stability, its times.
void writeSummary(const Run& run, const Specimen& specimen, const Compactor& compactor,
                  const std::vector<CompactionRow>& rows, const StoneList& stones, const Profile& profile) {
  const MixtureConfig& config = run.config;
  const dem::World& world = specimen.world;
  nlohmann::json summary;
  summariseSpecimen(summary, run, specimen, rows, stones, profile);
  if (specimen.film)
    summary["mastic"] = filmSummary(config, specimen, compactor, profile, rows.back(), summary["warnings"]);
  const SpecimenVolumes& volumes = stones.volumes;
  summary["stone_mass_g"] = stones.mass_g;
  summary["stone_volume_mm3"] = volumes.stone_volume_mm3;
  summary["mastic_volume_mm3"] = volumes.mastic_volume_mm3;
  summary["mix_mass_g"] = volumes.mix_mass_g;
  summary["mould_diameter_mm"] = config.mould_diameter_mm;
  summary["stones"] = stones.stones.size();
  summary["spheres"] = specimen.spheres;
  nlohmann::json per_class = nlohmann::json::array();
  for (size_t c = 0; c < stones.classes.size(); ++c)
    per_class.push_back({{"lower_mm", stones.classes[c].lower_mm},
                         {"upper_mm", stones.classes[c].upper_mm},
                         {"stones", stones.class_stones[c]},
                         {"spheres", stones.class_spheres[c]},
                         {"mass_g", stones.class_mass_g[c]},
                         {"target_mass_g", stones.classes[c].mass_fraction * stones.target_mass_g},
                         {"target_iou", classTargetIou(config, stones.classes[c].upper_mm)}});
  summary["size_classes"] = per_class;
  summary["time_step_s"] = run.dt;
  summary["stable_time_step_s"] = world.stableTimeStep();  // "auto" uses time_step_safety of it
  summary["time_step_safety"] = config.time_step_safety;
  summary["max_overlap_ratio"] = config.max_overlap_ratio;
  summary["largest_overlap_ratio"] = compactor.stability.largest;
  summary["settled_after_s"] = static_cast<double>(run.settled_at) * run.dt;
  const bool gyratory = config.procedure.type == ProcedureType::Gyratory;
  // The load ramp and the hold until the platen seated.
  if (gyratory) summary["seated_after_s"] = run.gyration_start - static_cast<double>(run.settled_at) * run.dt;
  if (!run.inertial_summary.is_null()) summary["inertial_number"] = run.inertial_summary;
  if (!run.time_scaling.is_null()) summary["time_scaling"] = run.time_scaling;
  summary["simulated_time_s"] = world.time();
  summariseTimes(summary, run, world);
  summary["seed"] = config.seed;
  if (run.resuming)
    summary["resumed"] = {{"checkpoint", run.resume_path}, {"after_gyrations", run.resumed.gyrations_done}};
  if (run.from_settled) summary["resumed"] = {{"checkpoint", run.resume_path}, {"settled_specimen", true}};
  clump::writeFileAtomically((run.out / "summary.json").string(), summary.dump(2) + "\n");
}

}  // namespace

std::vector<CompactionRow> runCompaction(const MixtureConfig& config, const CompactionOptions& options) {
  Run run(config, options);
  fs::create_directories(run.out);
  ProgressLines library;
  const StoneList stones =
      prepareStones(config, (run.out / "shape_cache").string(), options.threads, &library);
  dem::bindThreads(options.threads);
  Specimen specimen = buildSpecimen(config, stones, options.threads);
  std::fprintf(stderr, "compact: %zu stones (%d spheres), %.1f g of stones, time step %.3g s\n",
               stones.stones.size(), specimen.spheres, stones.mass_g, specimen.world.timeStep());
  Compactor compactor = specimen.compactor(stones, config);
  if (!run.resume_path.empty()) resumeRun(run, specimen, compactor);
  std::unique_ptr<dem::OutputWriter> writer;
  if (config.vtu) {
    dem::OutputOptions frames;
    frames.energy = false;
    frames.trajectory = false;
    frames.vtu = true;
    writer = std::make_unique<dem::OutputWriter>((run.out / "frames").string(), frames,
                                                 run.resuming ? specimen.world.stepCount() : -1);
    if (!run.resuming) writer->write(specimen.world);
  }
  RunRecorder recorder(writer.get(), compactor, run.out / kCompactCheckpointFile);
  settleSpecimen(run, compactor, recorder, stones, specimen.mould_radius);
  compactSpecimen(run, compactor, recorder, stones, specimen.mould_radius);

  const std::vector<CompactionRow>& rows = recorder.rows;
  writeRowFiles(run.out, rows, run.resuming ? run.resumed.rows.size() : 0, stones.classes);
  writeSpheres(run.out, specimen.world);
  const Profile profile = airVoidProfile(run.out, specimen, stones);
  writePlots(run.out, config, rows);
  writeSummary(run, specimen, compactor, rows, stones, profile);
  return rows;
}

}  // namespace clumpkit::compact
