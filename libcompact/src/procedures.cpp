// SPDX-License-Identifier: GPL-3.0-or-later
#include "clumpkit/compact/procedures.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>

namespace clumpkit::compact {

namespace {

constexpr double kMm = 1e-3;  // metres per millimetre

void throwIfInvalid(const std::string& problem) {
  if (!problem.empty()) throw std::invalid_argument(problem);
}

/// "name must be > 0 (got v)" for the first of the checks that fails, prefixed by the procedure's name.
class Problems {
 public:
  explicit Problems(const char* procedure) : procedure_(procedure) {}
  Problems& positive(const char* name, double v, const char* unit) {
    if (text_.empty() && !(v > 0.0 && std::isfinite(v))) describe(name, "> 0", v, unit);
    return *this;
  }
  Problems& nonNegative(const char* name, double v, const char* unit) {
    if (text_.empty() && !(v >= 0.0 && std::isfinite(v))) describe(name, ">= 0", v, unit);
    return *this;
  }
  Problems& fraction(const char* name, double v) {
    if (text_.empty() && !(v > 0.0 && v <= 1.0)) describe(name, "in (0, 1]", v, "");
    return *this;
  }
  std::string str() const { return text_; }

 private:
  void describe(const char* name, const char* range, double v, const char* unit) {
    std::ostringstream out;
    out << procedure_ << ": " << name << " must be " << range << (*unit ? " " : "") << unit << " (got " << v
        << ")";
    text_ = out.str();
  }
  const char* procedure_;
  std::string text_;
};

std::string heightText(const Compactor& c) {  // for the progress lines
  char text[32];
  std::snprintf(text, sizeof text, "height %.2f mm", c.platenHeight() / kMm);
  return text;
}

}  // namespace

// Settling.

std::string SettleProcedure::Settings::validate() const {
  return Problems("SettleProcedure")
      .positive("kinetic_energy_per_stone", kinetic_energy_per_stone, "J")
      .positive("max_s", max_s, "s")
      .nonNegative("min_s", min_s, "s")
      .positive("check_every_s", check_every_s, "s")
      .str();
}

SettleProcedure::SettleProcedure() : SettleProcedure(Settings{}) {}

SettleProcedure::SettleProcedure(const Settings& settings) : settings_(settings) {
  throwIfInvalid(settings.validate());
}

std::int64_t SettleProcedure::stepCap(double time_step) const {
  return static_cast<std::int64_t>(std::ceil(settings_.max_s / time_step));
}

SettleResult SettleProcedure::run(Compactor& c, ProcedureObserver* observer) const {
  dem::World& world = c.world;
  const double dt = world.timeStep();
  const std::int64_t cap = stepCap(dt);
  if (observer) observer->begin("settle", cap, "steps", 0);
  // The checks fall on fixed steps, so the run stays the same on any thread count.
  const std::int64_t check_every =
      std::max<std::int64_t>(1, static_cast<std::int64_t>(settings_.check_every_s / dt));
  const double start = world.time();
  SettleResult result;
  result.steps = cap;
  // The column falls to a fraction of its poured height, and the clumps' order in memory (sorted at the
  // first step) spreads out with it: sort again each time the top has fallen by a third.
  double sorted_top = topOfParticles(world);
  double film_top = sorted_top;
  if (c.film) {
    c.film->measure(world, c.mould, sorted_top);  // the poured stones, each coated with its share
    c.film->setGap(world, c.film->target());      // apart, so no film touches yet: set at once
  }
  for (std::int64_t step = 1; step <= cap; ++step) {
    c.walkFilm(step);
    c.step("settle");
    if (step % check_every != 0) continue;
    const double ke = kineticEnergy(world) / static_cast<double>(world.numClumps());
    const double top = topOfParticles(world);
    if (top < (2.0 / 3.0) * sorted_top) {
      world.sortClumps();
      sorted_top = top;
    }
    // The film follows the falling column: each time its top has dropped by a twentieth.
    if (c.film && top < 0.95 * film_top) {
      c.film->measure(world, c.mould, top);
      film_top = top;
    }
    if (observer) {
      char extra[96];
      std::snprintf(extra, sizeof extra, "KE/stone %.3g J  top %.1f mm", ke, top / kMm);
      observer->update(step, extra);
    }
    if (world.time() - start > settings_.min_s && ke < settings_.kinetic_energy_per_stone) {
      result.steps = step;
      result.came_to_rest = true;
      break;
    }
  }
  if (observer) {
    observer->finish("");
    observer->settled(world);
  }
  result.top = topOfParticles(world);
  if (c.film) c.film->measure(world, c.mould, result.top);
  // The column has fallen to a fraction of its height since the clumps were sorted in memory (at the first
  // step): sort them again for the packed specimen.
  world.sortClumps();
  return result;
}

// Seating.

std::string SeatProcedure::Settings::validate() const {
  return Problems("SeatProcedure")
      .positive("force", force, "N")
      .positive("ramp_s", ramp_s, "s")
      .positive("max_s", max_s, "s")
      .fraction("seated_fraction", seated_fraction)
      .fraction("rest_speed_fraction", rest_speed_fraction)
      .str();
}

SeatProcedure::SeatProcedure(const Settings& settings) : settings_(settings) {
  throwIfInvalid(settings.validate());
}

bool SeatProcedure::seated(const dem::WallState& platen) const {
  const double carried = -platen.force.dot(platen.normal);
  return carried >= settings_.seated_fraction * settings_.force &&
         (!settings_.require_rest ||
          platen.velocity.norm() <= settings_.rest_speed_fraction * platen.def.servo_max_speed);
}

SeatResult SeatProcedure::run(Compactor& c, ProcedureObserver* observer) const {
  dem::World& world = c.world;
  const double dt = world.timeStep();
  SeatResult result;
  result.ramp_steps = static_cast<std::int64_t>(std::ceil(settings_.ramp_s / dt));
  for (std::int64_t step = 1; step <= result.ramp_steps; ++step) {
    world.wall(c.platen).def.servo_target_force =
        settings_.force * static_cast<double>(step) / result.ramp_steps;
    c.walkFilm(step);
    c.step("load");
  }
  const auto limit = static_cast<std::int64_t>(std::ceil(settings_.max_s / dt));
  if (observer) observer->begin("seat", limit, "steps", 0);  // counts against the limit: it ends early
  // The film follows the platen down: measured again each time it has moved by a hundredth.
  double film_height = c.platenHeight();
  while (!seated(world.wall(c.platen)) && result.hold_steps < limit) {
    c.walkFilm(result.hold_steps);
    c.step("load");
    if (++result.hold_steps % 256 == 0) {
      if (observer) observer->update(result.hold_steps, heightText(c));
      const double z = c.platenHeight();
      if (c.film && std::abs(z - film_height) > 0.01 * film_height) {
        c.film->measure(world, c.mould, z);
        film_height = z;
      }
    }
  }
  if (observer) observer->finish(heightText(c));
  result.seated = result.hold_steps < limit;
  return result;
}

// Static pressing.

std::string StaticProcedure::Settings::validate() const {
  std::string problem = Problems("StaticProcedure")
                            .positive("force", force, "N")
                            .positive("ramp_s", ramp_s, "s")
                            .positive("hold_s", hold_s, "s")
                            .str();
  if (problem.empty() && load_steps < 1)
    problem = "StaticProcedure: load_steps must be >= 1 (got " + std::to_string(load_steps) + ")";
  return problem;
}

StaticProcedure::StaticProcedure(const Settings& settings) : settings_(settings) {
  throwIfInvalid(settings.validate());
}

std::vector<CompactionRow> StaticProcedure::run(Compactor& c, ProcedureObserver* observer) const {
  dem::World& world = c.world;
  const double dt = world.timeStep();
  const auto ramp_steps = static_cast<std::int64_t>(std::ceil(settings_.ramp_s / dt));
  const auto total_steps = ramp_steps + static_cast<std::int64_t>(std::ceil(settings_.hold_s / dt));
  const std::int64_t row_every = std::max<std::int64_t>(1, total_steps / settings_.load_steps);
  if (observer) observer->begin("static", total_steps, "steps", 0);
  std::vector<CompactionRow> rows;
  for (std::int64_t step = 1; step <= total_steps; ++step) {
    world.wall(c.platen).def.servo_target_force =
        settings_.force * std::min(1.0, static_cast<double>(step) / static_cast<double>(ramp_steps));
    c.walkFilm(step);
    c.step("static");
    c.meter.samplePressure(world, c.platen);
    if (step % row_every == 0) {
      rows.push_back(c.measure(static_cast<int>(step / row_every)));
      if (observer) {
        observer->measured(rows.back(), world);
        observer->update(step, heightText(c));
      }
    }
  }
  if (observer) observer->finish("");
  return rows;
}

// Gyrations.

std::string GyratoryProcedure::Settings::validate() const {
  std::string problem = Problems("GyratoryProcedure")
                            .positive("angle_deg", angle_deg, "deg")
                            .positive("period_s", period_s, "s")
                            .str();
  if (problem.empty() && gyrations < 0)
    problem = "GyratoryProcedure: gyrations must be >= 0 (got " + std::to_string(gyrations) + ")";
  if (problem.empty() && !std::isfinite(start)) problem = "GyratoryProcedure: start must be a finite time";
  if (problem.empty() && std::isnan(max_strain_per_gyration))
    problem = "GyratoryProcedure: max_strain_per_gyration must be a number (<= 0 keeps the platen's cap)";
  if (problem.empty() && max_strain_per_gyration > 1.0)
    problem = "GyratoryProcedure: max_strain_per_gyration must be at most 1 (got " +
              std::to_string(max_strain_per_gyration) + ")";
  return problem;
}

GyratoryProcedure::GyratoryProcedure(const Settings& settings) : settings_(settings) {
  throwIfInvalid(settings.validate());
}

GyratoryMotion GyratoryProcedure::motion() const {
  GyratoryMotion gyration;
  gyration.angle = settings_.angle_deg * M_PI / 180.0;
  gyration.period = settings_.period_s;
  gyration.start = settings_.start;
  return gyration;
}

void GyratoryProcedure::prescribeMould(dem::World& world, dem::WallId mould, dem::WallId platen) const {
  world.prescribeWallMotion(
      mould, [gyration = motion(), platen](double t, const std::vector<dem::WallState>& w) {
        const dem::WallState& p = w[static_cast<size_t>(platen)];
        dem::WallPose pose = gyration.mouldPose(t, 0.5 * p.point.z());
        pose.velocity = 0.5 * p.velocity;  // the pivot follows the platen at half its speed
        return pose;
      });
}

std::vector<CompactionRow> GyratoryProcedure::run(Compactor& c, int done, ProcedureObserver* observer) const {
  dem::World& world = c.world;
  const double dt = world.timeStep();
  const auto steps_per_gyration = static_cast<std::int64_t>(std::ceil(settings_.period_s / dt));
  const std::int64_t shear_every = std::max<std::int64_t>(1, steps_per_gyration / 8);  // 8 samples a turn
  // A first gyration that starts in the past would begin past its ease-in, the mould jerked to full tilt
  // at some phase of its turn.
  if (done == 0 && settings_.start < world.time() - 0.5 * dt)
    throw std::invalid_argument("GyratoryProcedure: start (" + std::to_string(settings_.start) +
                                " s) is before the world's time (" + std::to_string(world.time()) +
                                " s): set it to world.time() for the first gyration");
  if (observer) observer->begin("gyratory", settings_.gyrations, "gyrations", done);
  prescribeMould(world, c.mould, c.platen);
  if (c.film && settings_.film_viscosity >= 0.0)
    c.film->set(world, &dem::MasticDef::film_viscosity, settings_.film_viscosity);
  std::vector<CompactionRow> rows;
  const double platen_cap = world.wall(c.platen).def.servo_max_speed;
  for (int g = done + 1; g <= settings_.gyrations; ++g) {
    // From the state at the gyration's start, so that a run going on from a checkpoint has the same cap.
    if (settings_.max_strain_per_gyration > 0.0)
      world.wall(c.platen).def.servo_max_speed =
          settings_.max_strain_per_gyration * c.platenHeight() / settings_.period_s;
    for (std::int64_t k = 0; k < steps_per_gyration; ++k) {
      if (c.film && k % 512 == 0)
        c.film->setGap(world, c.film->from() + (c.film->target() - c.film->from()) * static_cast<double>(k) /
                                                   steps_per_gyration);
      c.step("gyratory");
      c.meter.samplePressure(world, c.platen);
      if ((k + 1) % shear_every == 0) c.meter.sampleShear(world, c.mould, c.platen);
    }
    rows.push_back(c.measure(g, true));
    if (observer) {
      observer->measured(rows.back(), world);
      char extra[64];
      std::snprintf(extra, sizeof extra, "height %.2f mm  Gmm %.1f %%", rows.back().height_mm,
                    rows.back().gmm_percent);
      observer->update(g, extra);
    }
  }
  world.wall(c.platen).def.servo_max_speed = platen_cap;
  if (observer) observer->finish("");
  return rows;
}

}  // namespace clumpkit::compact
