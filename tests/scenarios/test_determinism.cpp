// SPDX-License-Identifier: GPL-3.0-or-later
// Same scene, same result bit for bit: twice on one thread, and on 1 versus 2 threads (fixed-order force
// sums), hashed over every clump's pose, velocities and forces and the energy book-keeping.
#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <sstream>

#include "scenarios/box_scene.hpp"

using clumpkit::test::BoxSceneOptions;
using clumpkit::test::makeBoxScene;
using clumpkit::test::stateHash;

namespace {

BoxSceneOptions options(int threads, bool extras) {
  BoxSceneOptions o;
  o.clumps = 403;  // ~1,800 spheres: the loops go parallel, with a partial unit and a partial lane group
  o.threads = threads;
  o.time_step = 5e-6;
  if (extras) {
    o.rolling = 0.05;
    o.local_damping = 0.2;
    o.servo_lid = true;
  }
  return o;
}

/// Runs the converging scene on one thread into its dense-contact phase and checkpoints it there.
std::string denseState(bool extras) {
  auto world = makeBoxScene(options(1, extras));
  for (int s = 0; s < 650; ++s) world.step();
  EXPECT_GT(world.contacts().size(), 200u);
  std::stringstream out;
  world.saveCheckpoint(out);
  return out.str();
}

std::uint64_t continueOn(int threads, const std::string& state, bool extras, int steps) {
  auto world = makeBoxScene(options(threads, extras));
  std::stringstream in(state);
  world.loadCheckpoint(in);
  for (int s = 0; s < steps; ++s) world.step();
  return stateHash(world);
}

}  // namespace

TEST(Determinism, SameSceneTwiceIsBitIdentical) {
  auto a = makeBoxScene(options(1, false));
  auto b = makeBoxScene(options(1, false));
  for (int s = 0; s < 700; ++s) {
    a.step();
    b.step();
  }
  EXPECT_EQ(stateHash(a), stateHash(b));
}

TEST(Determinism, OneAndTwoThreadsAreBitIdentical) {
  const std::string state = denseState(false);
  EXPECT_EQ(continueOn(1, state, false, 150), continueOn(2, state, false, 150));
}

TEST(Determinism, OneAndTwoThreadsAreBitIdenticalWithAllFeatures) {
  const std::string state = denseState(true);
  EXPECT_EQ(continueOn(1, state, true, 150), continueOn(2, state, true, 150));
}

// Threads walk their ranges in opposite directions (the first half down) and wait at spinning barriers;
// with more threads than this machine's CPUs they yield while they wait.
TEST(Determinism, ThreeAndFourThreadsMatchOneThread) {
  const std::string state = denseState(true);
  const std::uint64_t one = continueOn(1, state, true, 100);
  EXPECT_EQ(one, continueOn(3, state, true, 100));
  EXPECT_EQ(one, continueOn(4, state, true, 100));
}

TEST(Determinism, TwoThreadsFromTheStartMatchOneThread) {
  // Includes neighbour-list building and the first contacts on two threads.
  auto a = makeBoxScene(options(1, false));
  auto b = makeBoxScene(options(2, false));
  for (int s = 0; s < 150; ++s) {
    a.step();
    b.step();
  }
  EXPECT_EQ(stateHash(a), stateHash(b));
}

// The automatic skin changes when the lists are rebuilt and how long they are, and nothing else: the
// trajectory, energies and wall forces equal those at a fixed skin bit for bit, with every history on
// (friction and rolling springs, local damping, a servo lid), and again with mastic bonds.
TEST(Determinism, AutomaticSkinChangesNoBitOfTheTrajectory) {
  for (const bool mastic : {false, true}) {
    BoxSceneOptions fixed = options(1, true);
    if (mastic) {
      fixed.mastic.model = clumpkit::dem::MasticModel::Linear;
      fixed.mastic.gap = 2e-4;
      fixed.mastic.normal_stiffness = 2e4;
      fixed.mastic.shear_stiffness = 1e4;
    }
    BoxSceneOptions automatic = fixed;
    automatic.skin = 0.0;
    automatic.threads = mastic ? 1 : 2;  // and on two threads
    auto a = makeBoxScene(fixed);
    auto b = makeBoxScene(automatic);
    double thinnest = std::numeric_limits<double>::infinity(), thickest = 0.0;
    int bonds = 0;
    for (int s = 0; s < 900; ++s) {
      a.step();
      bonds = std::max(bonds, b.step().mastic_bonds);
      thinnest = std::min(thinnest, b.verletSkin());
      thickest = std::max(thickest, b.verletSkin());
      if (s % 150 == 149) {
        ASSERT_EQ(stateHash(a), stateHash(b)) << "step " << s << ", mastic " << mastic;
      }
    }
    EXPECT_EQ(a.energy().mastic_elastic, b.energy().mastic_elastic);
    if (mastic) {
      EXPECT_GT(bonds, 20);
    }
    // The skin did move, to either side of the fixed one, and with it the rebuilds.
    EXPECT_LT(thinnest, 0.3e-3);
    EXPECT_GT(thickest, 0.3e-3);
    EXPECT_GT(thickest / thinnest, 2.0) << thinnest << " to " << thickest << " m";
    EXPECT_NE(a.stageTimes().rebuilds, b.stageTimes().rebuilds);
  }
}

// The box is 11 clumps wide and 3 to 4 layers thin, numbered layer by layer. Stored in that order (the
// clumps left unsorted), the two threads would split it into a lower and an upper sheet that touch
// everywhere, so they take the units in slabs across the box instead (StageTimes::sorted_splits). Who
// works where must not change a bit.
TEST(Determinism, SlabsAcrossTheSceneOnTwoThreadsMatchOneThread) {
  BoxSceneOptions o1 = options(1, true), o2 = options(2, true);
  o1.sort_clumps = o2.sort_clumps = false;
  auto one = makeBoxScene(o1);
  auto two = makeBoxScene(o2);
  for (int s = 0; s < 800; ++s) {
    one.step();
    two.step();
    if (s % 200 == 199) {
      ASSERT_EQ(stateHash(one), stateHash(two)) << "step " << s;
    }
  }
  EXPECT_GT(two.stageTimes().sorted_splits, 0);
  EXPECT_LT(two.stageTimes().sorted_splits, two.stageTimes().rebuilds + 2);
  EXPECT_EQ(one.stageTimes().sorted_splits, 0);  // one thread: nothing to split
}
