// SPDX-License-Identifier: GPL-3.0-or-later
// Same scene, same result bit for bit: twice on one thread, and on 1 versus 2 threads (fixed-order force
// sums), hashed over every clump's pose, velocities and forces and the energy book-keeping.
#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <sstream>

#include <omp.h>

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

/// Continues the checkpointed state by `steps` calls of step(), or by one advance(steps) when `at_once`.
std::uint64_t continueOn(int threads, const std::string& state, bool extras, int steps,
                         bool at_once = false) {
  auto world = makeBoxScene(options(threads, extras));
  std::stringstream in(state);
  world.loadCheckpoint(in);
  if (at_once) {
    world.advance(steps);
  } else {
    for (int s = 0; s < steps; ++s) world.step();
  }
  EXPECT_EQ(world.stepCount(), 650 + steps);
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
  for (const int threads : {2, 3, 4}) {
    EXPECT_EQ(one, continueOn(threads, state, true, 100)) << threads << " threads, step by step";
    EXPECT_EQ(one, continueOn(threads, state, true, 100, true)) << threads << " threads, one advance";
  }
}

// Called from inside a parallel region with nesting off, a 2-thread world gets a team of one: that thread
// runs both ranges and waits at OpenMP's barriers instead of the spinning ones.
TEST(Determinism, ATeamSmallerThanAskedForMatchesOneThread) {
  const std::string state = denseState(false);
  const std::uint64_t one = continueOn(1, state, false, 100);
  const int levels = omp_get_max_active_levels();
  omp_set_max_active_levels(1);
  std::uint64_t nested = 0;
#pragma omp parallel num_threads(2)
  {
#pragma omp single
    nested = continueOn(2, state, false, 100, true);
  }
  omp_set_max_active_levels(levels);
  EXPECT_EQ(nested, one);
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

// World::advance runs the steps up to the next rebuild in one parallel region on threads; chunks of any
// length give the trajectory, the rebuilds and the stats of step-by-step stepping.
TEST(Determinism, AdvanceRunsTheStepsOfStepByStep) {
  for (const int threads : {1, 2}) {
    BoxSceneOptions o = options(threads, true);
    o.max_overlap_ratio = 10.0;  // no step fails, so advance() runs every chunk through
    auto one_by_one = makeBoxScene(o);
    auto chunked = makeBoxScene(o);
    clumpkit::dem::StepStats last, chunk_last;
    for (int s = 0; s < 700; ++s) last = one_by_one.step();
    int done = 0;
    for (int chunk = 1; done < 700; chunk = chunk * 3 + 1) {
      const int n = std::min(chunk, 700 - done);
      chunk_last = chunked.advance(n);
      done += n;
      EXPECT_EQ(chunked.stepCount(), done);
    }
    EXPECT_GT(one_by_one.stageTimes().rebuilds, 2) << "the run must cross rebuilds";
    EXPECT_EQ(chunked.stageTimes().rebuilds, one_by_one.stageTimes().rebuilds);
    EXPECT_EQ(stateHash(chunked), stateHash(one_by_one)) << threads << " thread(s)";
    EXPECT_EQ(chunk_last.step, last.step);
    EXPECT_EQ(chunk_last.contacts, last.contacts);
    EXPECT_EQ(chunk_last.max_overlap_ratio, last.max_overlap_ratio);
    EXPECT_EQ(chunked.advance(0).step, last.step) << "advance(0) runs nothing";
    EXPECT_EQ(chunked.stepCount(), 700);
  }
}

// A failing step ends advance() there, in the steps between rebuilds (one parallel region on threads) and
// at a rebuild alike: the run loop reports it at the step it happened.
TEST(Determinism, AdvanceStopsAfterTheFirstFailingStep) {
  using clumpkit::dem::Vec3;
  // Pairs of spheres that touch (overlap 0.3 r) and close at 60 m/s: the overlap peaks at ~0.54 r, past the
  // 0.5 r limit, a few steps in, while each sphere moves ~0.1 mm, inside its half skin (0.15 mm).
  auto pairs = [](int threads) {
    clumpkit::dem::WorldDef def;
    def.threads = threads;
    def.gravity = Vec3::Zero();
    def.time_step = 5e-7;
    def.verlet_skin = 0.3e-3;
    clumpkit::dem::World w(def);
    clumpkit::dem::MaterialDef mat;
    mat.normal_stiffness = 1e5;
    mat.tangential_stiffness = 5e4;
    mat.restitution = 1.0;
    const auto m = w.addMaterial(mat);
    clumpkit::dem::ClumpShapeDef ball;
    ball.spheres.push_back({Vec3::Zero(), 1e-3});
    const auto shape = w.addShape(ball);
    for (int p = 0; p < 40; ++p)  // 80 clumps: five units, so two threads split them
      for (const double side : {-1.0, 1.0}) {
        clumpkit::dem::ClumpDef c;
        c.shape = shape;
        c.material = m;
        c.position = Vec3(side * 0.5 * 1.7e-3, 5e-3 * p, 0);
        c.velocity = Vec3(-side * 30.0, 0, 0);
        w.addClump(c);
      }
    return w;
  };
  for (const int threads : {1, 2}) {
    auto one_by_one = pairs(threads);
    auto chunked = pairs(threads);
    clumpkit::dem::StepStats failed;
    for (int s = 0; s < 100 && !failed.excessive_overlap; ++s) failed = one_by_one.step();
    ASSERT_TRUE(failed.excessive_overlap) << "the pairs must overlap past the limit";
    ASSERT_GT(failed.step, 2) << "a few steps in";
    ASSERT_FALSE(failed.rebuilt_neighbours) << "between rebuilds";
    const auto stats = chunked.advance(100);
    EXPECT_TRUE(stats.excessive_overlap);
    EXPECT_EQ(stats.step, failed.step) << threads << " thread(s)";
    EXPECT_EQ(chunked.stepCount(), failed.step);
    EXPECT_EQ(chunked.stageTimes().rebuilds, one_by_one.stageTimes().rebuilds);
    EXPECT_EQ(stateHash(chunked), stateHash(one_by_one));
  }
  for (const int threads : {1, 2}) {
    BoxSceneOptions o = options(threads, false);
    o.max_overlap_ratio = 1.5;  // the converging start stays below (1.1 at most)
    auto one_by_one = makeBoxScene(o);
    auto chunked = makeBoxScene(o);
    // A 500 N load (~1e6 times its weight) drives clump 0 into its neighbours: it fails at a rebuild.
    for (auto* w : {&one_by_one, &chunked}) w->setExternalLoad(0, Vec3(0, 0, -500.0), Vec3::Zero());
    clumpkit::dem::StepStats failed;
    for (int s = 0; s < 100 && !failed.excessive_overlap; ++s) failed = one_by_one.step();
    ASSERT_TRUE(failed.excessive_overlap);
    ASSERT_GT(failed.step, 1);
    ASSERT_TRUE(failed.rebuilt_neighbours) << "at a rebuild";
    const auto stats = chunked.advance(100);
    EXPECT_TRUE(stats.excessive_overlap);
    EXPECT_EQ(stats.step, failed.step) << threads << " thread(s)";
    EXPECT_EQ(chunked.stepCount(), failed.step);
    EXPECT_EQ(stateHash(chunked), stateHash(one_by_one));
  }
}
