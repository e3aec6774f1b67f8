// SPDX-License-Identifier: GPL-3.0-or-later
// Checkpoints continue bit for bit: 2N steps equal N steps, save, load into a fresh world, N steps.
#include <gtest/gtest.h>

#include <clumpkit/dem/world.hpp>

#include <sstream>

#include "scenarios/box_scene.hpp"

namespace dem = clumpkit::dem;
using clumpkit::test::BoxSceneOptions;
using clumpkit::test::makeBoxScene;
using clumpkit::test::stateHash;

namespace {

void expectIdentical(const dem::World& a, const dem::World& b) {
  ASSERT_EQ(a.numClumps(), b.numClumps());
  EXPECT_EQ(a.stepCount(), b.stepCount());
  EXPECT_EQ(a.time(), b.time());
  for (int c = 0; c < a.numClumps(); ++c) {
    ASSERT_EQ(a.position(c), b.position(c)) << "clump " << c;
    ASSERT_EQ(a.orientation(c).coeffs(), b.orientation(c).coeffs()) << "clump " << c;
    ASSERT_EQ(a.velocity(c), b.velocity(c)) << "clump " << c;
    ASSERT_EQ(a.angularMomentum(c), b.angularMomentum(c)) << "clump " << c;
  }
  const auto ea = a.energy(), eb = b.energy();
  EXPECT_EQ(ea.elastic, eb.elastic);
  EXPECT_EQ(ea.dissipated_damping, eb.dissipated_damping);
  EXPECT_EQ(ea.dissipated_friction, eb.dissipated_friction);
  EXPECT_EQ(ea.wall_work, eb.wall_work);
  EXPECT_EQ(stateHash(a), stateHash(b));
}

void roundTrip(const BoxSceneOptions& options, int n) {
  dem::World straight = makeBoxScene(options);
  for (int s = 0; s < 2 * n; ++s) straight.step();

  dem::World first = makeBoxScene(options);
  for (int s = 0; s < n; ++s) first.step();
  EXPECT_GT(first.contacts().size(), 5u);  // the checkpoint carries contact history
  std::stringstream buffer;
  first.saveCheckpoint(buffer);
  dem::World resumed = makeBoxScene(options);
  resumed.loadCheckpoint(buffer);
  EXPECT_EQ(resumed.stepCount(), n);
  for (int s = 0; s < n; ++s) resumed.step();
  expectIdentical(straight, resumed);
}

}  // namespace

TEST(Checkpoint, ContinuesBitForBitWithFrictionAndWalls) {
  BoxSceneOptions o;
  o.clumps = 100;
  o.time_step = 5e-6;
  roundTrip(o, 500);
}

TEST(Checkpoint, ContinuesBitForBitWithRollingLocalDampingAndServo) {
  BoxSceneOptions o;
  o.clumps = 60;
  o.time_step = 5e-6;
  o.rolling = 0.1;
  o.local_damping = 0.3;
  o.servo_lid = true;
  roundTrip(o, 500);
}

// A restart begins a new rebuild schedule with the automatic skin (it starts again at 0.2 r); that must
// not change a bit either, energies included.
TEST(Checkpoint, ContinuesBitForBitWithTheAutomaticSkin) {
  BoxSceneOptions o;
  o.clumps = 100;
  o.time_step = 5e-6;
  o.rolling = 0.1;
  o.skin = 0.0;
  roundTrip(o, 500);
}

TEST(Checkpoint, RejectsDamagedOrMismatchedFiles) {
  BoxSceneOptions o;
  o.clumps = 20;
  dem::World w = makeBoxScene(o);
  for (int s = 0; s < 50; ++s) w.step();
  std::stringstream buffer;
  w.saveCheckpoint(buffer);
  const std::string bytes = buffer.str();

  std::stringstream truncated(bytes.substr(0, bytes.size() / 2));
  dem::World a = makeBoxScene(o);
  EXPECT_THROW(a.loadCheckpoint(truncated), dem::Error);

  std::stringstream garbage("not a checkpoint at all");
  EXPECT_THROW(a.loadCheckpoint(garbage), dem::Error);

  o.clumps = 21;
  dem::World other = makeBoxScene(o);
  std::stringstream copy(bytes);
  try {
    other.loadCheckpoint(copy);
    FAIL() << "mismatch not detected";
  } catch (const dem::Error& e) {
    EXPECT_NE(std::string(e.what()).find("clump count"), std::string::npos) << e.what();
  }
}
