// SPDX-License-Identifier: GPL-3.0-or-later
// The procedures on a world of their own, without the command: seven 3 mm spheres, one layer of them apart
// from each other in a frictionless mould. Settling stops once they rest on the floor (their centres one
// radius up, not before the highest has had time to fall); the seated servo platen carries its target force
// and the floor carries that plus the stones' weight; a static press reports the set pressure; gyrations
// give one row a gyration and go on from where an earlier run stopped bit for bit, the platen falling at
// most its capped strain a gyration; the settings say what is wrong with them; a mastic film's gap walks to
// its target in steps of a tenth of its thinnest film.
#include <clumpkit/compact/mastic_film.hpp>
#include <clumpkit/compact/procedures.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

namespace compact = clumpkit::compact;
namespace dem = clumpkit::dem;
using dem::Vec3;

constexpr double kR = 3e-3;         // sphere radius, m
constexpr double kMould = 0.02;     // mould radius, m
constexpr double kStiffness = 1e5;  // N/m, stones and walls alike
constexpr double kDt = 2e-5;        // s
constexpr double kG = 9.81;         // m/s^2
constexpr double kForce = 20.0;     // N on the platen: 15.9 kPa over the mould
constexpr int kStones = 7;

struct Bed {
  dem::World world;
  dem::WallId floor = 0, mould = 0, platen = 0;
};

/// The seven spheres, the middle one dropped from `drop` (centre height, m) and the others from up to 4 mm
/// higher, 10 mm out on a hexagon; the platen 0.2 m up, out of reach.
Bed bed(double drop) {
  dem::WorldDef def;
  def.time_step = kDt;
  Bed b;
  b.world = dem::World(def);
  dem::MaterialDef stone;
  stone.normal_stiffness = kStiffness;
  stone.tangential_stiffness = 0.5 * kStiffness;
  stone.friction = 0.5;
  stone.restitution = 0.3;
  stone.local_damping = 0.3;
  const dem::MaterialId stone_id = b.world.addMaterial(stone);
  dem::MaterialDef steel = stone;
  steel.friction = 0.0;
  const dem::MaterialId steel_id = b.world.addMaterial(steel);
  dem::ClumpShapeDef ball;
  ball.spheres.push_back({Vec3::Zero(), kR});
  dem::ClumpDef clump;
  clump.shape = b.world.addShape(ball);
  clump.material = stone_id;
  for (int k = 0; k < kStones; ++k) {
    const double ring = k == 0 ? 0.0 : 0.01, phi = k * M_PI / 3.0;
    clump.position = Vec3(ring * std::cos(phi), ring * std::sin(phi), drop + 0.6e-3 * k);
    b.world.addClump(clump);
  }
  dem::WallDef floor, mould, platen;
  floor.material = mould.material = platen.material = steel_id;
  b.floor = b.world.addWall(floor);
  mould.type = dem::WallType::Cylinder;
  mould.radius = kMould;
  b.mould = b.world.addWall(mould);
  platen.point = Vec3(0, 0, 0.2);
  platen.normal = -Vec3::UnitZ();
  b.platen = b.world.addWall(platen);
  return b;
}

double weight(const dem::World& world) {
  double w = 0.0;
  for (int id = 0; id < world.numClumps(); ++id) w += world.mass(id) * kG;
  return w;
}

compact::SettleProcedure settleToRest() {
  compact::SettleProcedure::Settings s;
  s.kinetic_energy_per_stone = 1e-9;
  s.max_s = 0.5;
  return compact::SettleProcedure(s);
}

/// Settled, then the servo platen closed onto the spheres until it carries kForce.
compact::SeatResult seat(compact::Compactor& c) {
  EXPECT_TRUE(settleToRest().run(c).came_to_rest);
  c.servoPlaten(0.2);
  c.restPlatenOnSpecimen();
  compact::SeatProcedure::Settings s;
  s.force = kForce;
  return compact::SeatProcedure(s).run(c);
}

/// Counts what a procedure tells its observer.
struct Heard : compact::ProcedureObserver {
  std::vector<std::string> stages;
  int rows = 0, finished = 0, settlings = 0;
  void begin(const std::string& stage, std::int64_t, const std::string&, std::int64_t) override {
    stages.push_back(stage);
  }
  void finish(const std::string&) override { ++finished; }
  void measured(const compact::CompactionRow&, const dem::World&) override { ++rows; }
  void settled(const dem::World&) override { ++settlings; }
};

}  // namespace

TEST(SettleProcedure, StonesComeToRestOnTheFloor) {
  const double drop = 0.03;
  Bed b = bed(drop);
  compact::Compactor c(b.world, b.mould, b.platen);
  Heard heard;
  const compact::SettleProcedure settle = settleToRest();
  const compact::SettleResult result = settle.run(c, &heard);
  EXPECT_TRUE(result.came_to_rest);
  EXPECT_LT(result.steps, settle.stepCap(kDt));
  EXPECT_EQ(b.world.stepCount(), result.steps);
  // Not at rest before the highest sphere has fallen to the floor: t = sqrt(2 h / g).
  const double highest = drop + 0.6e-3 * (kStones - 1) - kR;
  EXPECT_GE(static_cast<double>(result.steps) * kDt, std::sqrt(2.0 * highest / kG));
  double kinetic = 0.0;
  for (int id = 0; id < b.world.numClumps(); ++id) {
    // One radius up: the overlap under its weight (m g / k = 0.03 um) is far below the tolerance.
    EXPECT_NEAR(b.world.position(id).z(), kR, 0.01 * kR) << id;
    kinetic += 0.5 * b.world.mass(id) * b.world.velocity(id).squaredNorm();
  }
  EXPECT_LT(kinetic / kStones, 1e-9);
  EXPECT_NEAR(result.top, 2.0 * kR, 0.01 * kR);
  EXPECT_EQ(heard.stages, std::vector<std::string>{"settle"});
  EXPECT_EQ(heard.finished, 1);
  EXPECT_EQ(heard.settlings, 1);
}

TEST(SettleProcedure, StopsAtTheTimeCapWhileStillMoving) {
  Bed b = bed(0.03);
  compact::Compactor c(b.world, b.mould, b.platen);
  compact::SettleProcedure::Settings s;
  s.kinetic_energy_per_stone = 1e-9;
  s.max_s = 0.01;  // the spheres are still falling
  const compact::SettleProcedure settle(s);
  const compact::SettleResult result = settle.run(c);
  EXPECT_FALSE(result.came_to_rest);
  EXPECT_EQ(result.steps, settle.stepCap(kDt));
  EXPECT_EQ(b.world.stepCount(), result.steps);
  EXPECT_NEAR(static_cast<double>(result.steps) * kDt, 0.01, kDt);
  EXPECT_GT(b.world.position(0).z(), 0.02);  // free fall for 0.01 s: 0.5 mm down
}

// The seated platen carries its target force, and the frictionless mould none of it: the floor carries
// the platen's force plus the spheres' weight; each sphere is squeezed top and bottom by about F / (7 k).
TEST(SeatProcedure, ServoPlatenCarriesTheTargetForce) {
  Bed b = bed(3.5e-3);
  compact::Compactor c(b.world, b.mould, b.platen);
  const compact::SeatResult result = seat(c);
  EXPECT_TRUE(result.seated);
  EXPECT_GT(result.ramp_steps, 0);
  const dem::WallState& platen = b.world.wall(b.platen);
  const double carried = -platen.force.dot(platen.normal);
  EXPECT_GE(carried, 0.95 * kForce);
  EXPECT_LE(carried, 1.05 * kForce);
  EXPECT_LE(platen.velocity.norm(), 0.1 * 0.2);
  const double floor_load = -b.world.wall(b.floor).force.z();
  EXPECT_NEAR(floor_load, carried + weight(b.world), 0.02 * kForce);
  const double squeeze = kForce / (kStones * kStiffness);
  EXPECT_LT(c.platenHeight(), 2.0 * kR - 1.0 * squeeze);
  EXPECT_GT(c.platenHeight(), 2.0 * kR - 4.0 * squeeze);
}

TEST(StaticProcedure, PlatenPressureEqualsTheSetPressure) {
  Bed b = bed(3.5e-3);
  compact::Compactor c(b.world, b.mould, b.platen);
  ASSERT_TRUE(settleToRest().run(c).came_to_rest);
  c.servoPlaten(0.2);
  c.restPlatenOnSpecimen();
  compact::StaticProcedure::Settings s;
  s.force = kForce;
  s.ramp_s = 0.01;
  s.hold_s = 0.02;
  s.load_steps = 10;
  Heard heard;
  const std::vector<compact::CompactionRow> rows = compact::StaticProcedure(s).run(c, &heard);
  ASSERT_EQ(rows.size(), 10u);
  EXPECT_EQ(heard.rows, 10);
  EXPECT_EQ(heard.stages, std::vector<std::string>{"static"});
  for (size_t i = 0; i < rows.size(); ++i) EXPECT_EQ(rows[i].gyration, static_cast<int>(i + 1));
  const double pressure_kpa = kForce / (M_PI * kMould * kMould) * 1e-3;
  EXPECT_NEAR(rows.back().platen_pressure_kpa, pressure_kpa, 0.02 * pressure_kpa);
  EXPECT_LT(rows.front().platen_pressure_kpa, 0.5 * pressure_kpa);  // the first tenth of the ramp
  EXPECT_DOUBLE_EQ(rows.back().height_mm, c.platenHeight() * 1e3);
  EXPECT_EQ(rows.back().time, b.world.time());
  EXPECT_EQ(rows.back().coordination_number, 0.0);  // the spheres stand apart
}

// Three gyrations at once, and two then one more from where they stopped: the same rows bit for bit. One
// row a gyration, a period apart in whole steps, the mould's axis where the motion puts it.
TEST(GyratoryProcedure, OneRowPerGyrationAndGoesOnFromAnEarlierRun) {
  compact::GyratoryProcedure::Settings s;
  s.gyrations = 3;
  s.angle_deg = 1.25;
  s.period_s = 0.004;
  Bed whole = bed(3.5e-3), split = bed(3.5e-3);
  compact::Compactor a(whole.world, whole.mould, whole.platen), b(split.world, split.mould, split.platen);
  ASSERT_TRUE(seat(a).seated);
  ASSERT_TRUE(seat(b).seated);
  ASSERT_EQ(whole.world.time(), split.world.time());
  s.start = whole.world.time();
  const std::vector<compact::CompactionRow> rows = compact::GyratoryProcedure(s).run(a);
  ASSERT_EQ(rows.size(), 3u);
  const double steps_per_gyration = std::ceil(s.period_s / kDt);
  for (int g = 1; g <= 3; ++g) {
    EXPECT_EQ(rows[static_cast<size_t>(g - 1)].gyration, g);
    EXPECT_NEAR(rows[static_cast<size_t>(g - 1)].time, s.start + g * steps_per_gyration * kDt, 1e-12);
  }
  const compact::GyratoryProcedure procedure(s);
  EXPECT_LT((whole.world.wall(whole.mould).normal - procedure.motion().axis(whole.world.time())).norm(),
            1e-12);
  EXPECT_NEAR(std::acos(whole.world.wall(whole.mould).normal.z()), 1.25 * M_PI / 180.0, 1e-12);
  const double pressure_kpa = kForce / (M_PI * kMould * kMould) * 1e-3;
  EXPECT_NEAR(rows.back().platen_pressure_kpa, pressure_kpa, 0.05 * pressure_kpa);

  compact::GyratoryProcedure::Settings first = s;
  first.gyrations = 2;
  EXPECT_EQ(compact::GyratoryProcedure(first).run(b).size(), 2u);
  const std::vector<compact::CompactionRow> last = compact::GyratoryProcedure(s).run(b, 2);
  ASSERT_EQ(last.size(), 1u);
  EXPECT_EQ(last[0].gyration, 3);
  EXPECT_EQ(last[0].time, rows[2].time);
  EXPECT_EQ(last[0].height_mm, rows[2].height_mm);
  EXPECT_EQ(last[0].platen_pressure_kpa, rows[2].platen_pressure_kpa);
  for (int id = 0; id < kStones; ++id) EXPECT_EQ(split.world.position(id), whole.world.position(id)) << id;
}

// Pressed far harder than the spheres can bear in one turn, the platen falls as fast as the cap lets it:
// max_strain_per_gyration of the height at each gyration's start (for ceil(period / dt) steps), whatever
// the period; and a run split after the first gyration goes on with the same cap, bit for bit.
TEST(GyratoryProcedure, PlatenFallsAtMostTheCappedStrainPerGyrationAtAnyPeriod) {
  constexpr double kStrain = 0.05;
  for (const double period : {0.004, 0.008}) {
    Bed whole = bed(3.5e-3), split = bed(3.5e-3);
    compact::Compactor a(whole.world, whole.mould, whole.platen), b(split.world, split.mould, split.platen);
    ASSERT_TRUE(seat(a).seated);
    ASSERT_TRUE(seat(b).seated);
    whole.world.wall(whole.platen).def.servo_target_force = 1e3 * kForce;
    split.world.wall(split.platen).def.servo_target_force = 1e3 * kForce;
    compact::GyratoryProcedure::Settings s;
    s.gyrations = 2;
    s.period_s = period;
    s.start = whole.world.time();
    s.max_strain_per_gyration = kStrain;
    const double fraction_of_period = std::ceil(period / kDt) * kDt / period;
    double height = a.platenHeight();
    const std::vector<compact::CompactionRow> rows = compact::GyratoryProcedure(s).run(a);
    ASSERT_EQ(rows.size(), 2u);
    for (const compact::CompactionRow& row : rows) {
      const double fallen = height - row.height_mm * 1e-3;
      // Within 1 %: the servo takes the new cap a step late (a step is 0.5 % of the shorter gyration).
      EXPECT_NEAR(fallen, kStrain * height * fraction_of_period, 1e-2 * kStrain * height) << period;
      EXPECT_LT(row.platen_pressure_kpa, 0.1 * 1e3 * kForce / (M_PI * kMould * kMould) * 1e-3);
      height = row.height_mm * 1e-3;
    }
    // The procedure hands the platen back with the cap it found.
    EXPECT_EQ(whole.world.wall(whole.platen).def.servo_max_speed, 0.2);
    compact::GyratoryProcedure::Settings first = s;
    first.gyrations = 1;
    compact::GyratoryProcedure(first).run(b);
    const std::vector<compact::CompactionRow> last = compact::GyratoryProcedure(s).run(b, 1);
    ASSERT_EQ(last.size(), 1u);
    EXPECT_EQ(last[0].height_mm, rows[1].height_mm) << period;
  }
}

TEST(ProcedureSettings, ValidateSaysWhatIsWrong) {
  EXPECT_EQ(compact::SettleProcedure::Settings{}.validate(), "");
  EXPECT_EQ(compact::GyratoryProcedure::Settings{}.validate(), "");
  compact::SettleProcedure::Settings settle;
  settle.max_s = -1.0;
  EXPECT_NE(settle.validate().find("max_s"), std::string::npos) << settle.validate();
  EXPECT_THROW(compact::SettleProcedure{settle}, std::invalid_argument);
  // A seat or a press without a force is no procedure.
  EXPECT_NE(compact::SeatProcedure::Settings{}.validate().find("force"), std::string::npos);
  EXPECT_THROW(compact::SeatProcedure{compact::SeatProcedure::Settings{}}, std::invalid_argument);
  compact::StaticProcedure::Settings press;
  press.force = 1.0;
  EXPECT_EQ(press.validate(), "");
  press.load_steps = 0;
  EXPECT_NE(press.validate().find("load_steps"), std::string::npos) << press.validate();
  compact::GyratoryProcedure::Settings gyrate;
  gyrate.period_s = 0.0;
  EXPECT_NE(gyrate.validate().find("period_s"), std::string::npos) << gyrate.validate();
  EXPECT_THROW(compact::GyratoryProcedure{gyrate}, std::invalid_argument);
  gyrate = {};
  for (const double keep : {0.0, -1.0}) {  // the Compactor's cap stays
    gyrate.max_strain_per_gyration = keep;
    EXPECT_EQ(gyrate.validate(), "");
  }
  for (const double bad : {1.5, std::nan("")}) {
    gyrate.max_strain_per_gyration = bad;
    EXPECT_NE(gyrate.validate().find("max_strain_per_gyration"), std::string::npos) << gyrate.validate();
    EXPECT_THROW(compact::GyratoryProcedure{gyrate}, std::invalid_argument);
  }
}

TEST(MasticFilm, GapWalksToItsTargetATenthOfTheThinnestFilmEvery128Steps) {
  dem::World world;
  dem::MaterialDef stone;
  stone.mastic.model = dem::MasticModel::Film;
  stone.mastic.gap = 1e-3;
  stone.mastic.film_modulus = 1e6;
  stone.mastic.film_viscosity = 1.0;
  stone.mastic.min_gap = 1e-4;
  const dem::MaterialId id = world.addMaterial(stone);
  compact::MasticFilm::Settings settings;
  settings.min_gap = 1e-4;
  settings.cap = 1e-3;
  compact::MasticFilm film(world, id, settings);
  EXPECT_EQ(film.from(), 1e-3);
  EXPECT_EQ(film.target(), 1e-3);
  film.retarget(1e-3, 1.25e-3);
  film.walk(world, 100);  // not a 128th step
  EXPECT_EQ(world.material(id).mastic.gap, 1e-3);
  film.walk(world, 128);
  EXPECT_NEAR(world.material(id).mastic.gap, 1.01e-3, 1e-15);
  for (int k = 2; k <= 30; ++k) film.walk(world, 128 * k);
  EXPECT_NEAR(world.material(id).mastic.gap, 1.25e-3, 1e-18);  // 25 steps there, then it stays
  film.setGap(world, 2e-3);
  EXPECT_EQ(world.material(id).mastic.gap, 2e-3);

  dem::World dry;
  const dem::MaterialId none = dry.addMaterial(dem::MaterialDef{});
  EXPECT_THROW(compact::MasticFilm(dry, none, settings), std::invalid_argument);
  settings.min_gap = 0.0;
  EXPECT_NE(settings.validate().find("min_gap"), std::string::npos);
}
