// SPDX-License-Identifier: GPL-3.0-or-later
// Same scene, same result bit for bit: twice on one thread, and on 1 versus 2 threads (fixed-order force
// sums), hashed over every clump's pose, velocities and forces and the energy book-keeping.
#include <gtest/gtest.h>

#include <algorithm>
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
