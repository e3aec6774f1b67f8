// SPDX-License-Identifier: GPL-3.0-or-later
// libdem stores the clumps in a space-filling order of its own (WorldDef::sort_clumps, World::sortClumps)
// and keeps the caller's ids. Sorted and unsorted worlds must move alike (only the order of the sums
// differs), every accessor must answer by id, a sort in mid-run must carry each contact's springs (turned
// round when a pair changes owner), and checkpoints must keep the order.
#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <set>
#include <sstream>
#include <tuple>

#include "scenarios/box_scene.hpp"

namespace dem = clumpkit::dem;
using clumpkit::test::BoxSceneOptions;
using clumpkit::test::makeBoxScene;
using clumpkit::test::stateHash;
using dem::Vec3;

namespace {

BoxSceneOptions scene(bool sorted, bool mastic) {
  BoxSceneOptions o;
  o.clumps = 403;
  o.time_step = 5e-6;
  o.rolling = 0.05;
  o.local_damping = 0.2;
  o.servo_lid = true;
  o.sort_clumps = sorted;
  if (mastic) {
    auto& x = o.mastic;
    x.model = dem::MasticModel::Burgers;
    x.gap = 2e-4;
    x.kn_maxwell = 2e4;
    x.cn_maxwell = 1e2;
    x.kn_kelvin = 1e4;
    x.cn_kelvin = 10.0;
    x.ks_maxwell = 1e4;
    x.cs_maxwell = 50.0;
    x.ks_kelvin = 5e3;
    x.cs_kelvin = 5.0;
  }
  return o;
}

/// Largest distance between the same clump (by id) in two worlds, m.
double largestGap(const dem::World& a, const dem::World& b) {
  double gap = 0.0;
  for (int c = 0; c < a.numClumps(); ++c) gap = std::max(gap, (a.position(c) - b.position(c)).norm());
  return gap;
}

/// Steps an unsorted and a sorted world alike: the order of their sums differs, so their last bits do,
/// and every clump stays where the other world has it to round-off.
void stepAlike(dem::World& plain, dem::World& sorted, int steps) {
  ASSERT_EQ(plain.numSpheres(), sorted.numSpheres());
  for (int s = 0; s < steps; ++s) {
    plain.step();
    sorted.step();
  }
  EXPECT_NE(stateHash(plain), stateHash(sorted)) << "the sums did not change order: nothing was sorted";
  EXPECT_LT(largestGap(plain, sorted), 1e-12);
}

/// Contacts as unordered pairs of sphere ids (walls as -1 - wall) with their clump ids and force size.
std::map<std::pair<int, int>, std::tuple<int, int, double>> contactsById(const dem::World& w) {
  std::map<std::pair<int, int>, std::tuple<int, int, double>> out;
  for (const auto& c : w.contacts()) {
    const int other = c.b < 0 ? c.b : c.sphere_b;
    const auto key = c.b < 0 || c.sphere_a < c.sphere_b ? std::make_pair(c.sphere_a, other)
                                                        : std::make_pair(c.sphere_b, c.sphere_a);
    out[key] = {std::min(c.a, c.b < 0 ? c.a : c.b), std::max(c.a, c.b), c.force.norm()};
  }
  return out;
}

}  // namespace

// The box scene is numbered layer by layer, x fastest; sorted, its storage follows space. Both worlds see
// the same contacts, named by the same ids, and move the same to round-off.
TEST(ClumpOrder, SortedWorldAnswersByIdAndMovesLikeTheUnsortedOne) {
  auto plain = makeBoxScene(scene(false, false));
  auto sorted = makeBoxScene(scene(true, false));
  stepAlike(plain, sorted, 650);
  for (int c = 0; c < plain.numClumps(); ++c) {
    ASSERT_EQ(plain.mass(c), sorted.mass(c)) << c;
    ASSERT_LT((plain.velocity(c) - sorted.velocity(c)).norm(), 1e-9) << c;
  }
  for (int s = 0; s < plain.numSpheres(); ++s) {
    ASSERT_EQ(plain.sphereClump(s), sorted.sphereClump(s)) << s;
    ASSERT_EQ(plain.sphereRadius(s), sorted.sphereRadius(s)) << s;
    ASSERT_LT((plain.spherePosition(s) - sorted.spherePosition(s)).norm(), 1e-12) << s;
  }
  const auto a = contactsById(plain), b = contactsById(sorted);
  ASSERT_GT(a.size(), 200u);
  ASSERT_EQ(a.size(), b.size());
  for (const auto& [key, value] : a) {
    const auto it = b.find(key);
    ASSERT_NE(it, b.end()) << "spheres " << key.first << ", " << key.second;
    EXPECT_EQ(std::get<0>(value), std::get<0>(it->second));
    EXPECT_EQ(std::get<1>(value), std::get<1>(it->second));
    EXPECT_NEAR(std::get<2>(value), std::get<2>(it->second), 1e-9 * (1.0 + std::get<2>(value)));
  }
  // Moving and loading a clump by id reaches the same clump in both.
  for (auto* w : {&plain, &sorted}) {
    w->setPose(7, w->position(7) + Vec3(0, 0, 2e-3), w->orientation(7));
    w->setExternalLoad(11, Vec3(0, 0, 5e-3), Vec3::Zero());
    for (int s = 0; s < 50; ++s) w->step();
  }
  EXPECT_LT(largestGap(plain, sorted), 1e-11);
}

// With a shape per clump (a compacted mixture scales every stone on its own) libdem also stores the shapes
// in the order its slots use them; each clump must still find its own spheres.
TEST(ClumpOrder, OneShapePerClumpSortedMovesLikeTheUnsortedOne) {
  auto options = scene(false, false);
  options.shape_per_clump = true;
  auto plain = makeBoxScene(options);
  options.sort_clumps = true;
  auto sorted = makeBoxScene(options);
  stepAlike(plain, sorted, 400);
  for (int s = 0; s < plain.numSpheres(); ++s) {
    ASSERT_EQ(plain.sphereRadius(s), sorted.sphereRadius(s)) << s;
    ASSERT_LT((plain.spherePosition(s) - sorted.spherePosition(s)).norm(), 1e-12) << s;
  }
  sorted.sortClumps();  // again in mid-run, with the lists and shapes laid out once already
  for (int s = 0; s < 100; ++s) {
    plain.step();
    sorted.step();
  }
  EXPECT_LT(largestGap(plain, sorted), 1e-11);
  for (int s = 0; s < plain.numSpheres(); ++s)
    ASSERT_LT((plain.spherePosition(s) - sorted.spherePosition(s)).norm(), 1e-11) << s;
}

// A sort in the middle of the dense phase moves every contact's history to new slots. The springs are
// stretched there (friction, rolling, Burger's bonds), so carrying one the wrong way round, or losing it,
// changes the forces at once: the step after the sort must give the energies of the unsorted run.
TEST(ClumpOrder, SortingInMidRunCarriesEveryHistory) {
  for (const bool mastic : {false, true}) {
    // Equal spheres: a pair's owner is then its lower slot, and many pairs change owner in the sort.
    BoxSceneOptions o = scene(false, mastic);
    o.radius = 1.4e-3;
    auto a = makeBoxScene(o);
    auto b = makeBoxScene(o);
    for (int s = 0; s < 600; ++s) {
      a.step();
      b.step();
    }
    // Scramble the ids' slots first (through the public sort, from the stored layer order), then run on.
    b.sortClumps();
    a.step();
    b.step();
    // Forces at the end of that step, by id: a spring carried the wrong way round turns its force round.
    double largest = 0.0, worst = 0.0;
    for (int c = 0; c < a.numClumps(); ++c) {
      largest = std::max(largest, a.force(c).norm());
      worst = std::max(worst, (a.force(c) - b.force(c)).norm());
    }
    EXPECT_LT(worst, 1e-9 * largest) << "mastic " << mastic;
    const auto ea = a.energy(), eb = b.energy();
    ASSERT_GT(ea.elastic, 0.0);
    EXPECT_NEAR(ea.elastic, eb.elastic, 1e-12 * ea.elastic) << "mastic " << mastic;
    EXPECT_NEAR(ea.dissipated_friction, eb.dissipated_friction, 1e-12 * ea.dissipated_friction);
    EXPECT_NEAR(ea.dissipated_damping, eb.dissipated_damping, 1e-12 * ea.dissipated_damping);
    if (mastic) {
      EXPECT_GT(ea.mastic_elastic, 0.0);
      EXPECT_NEAR(ea.mastic_elastic, eb.mastic_elastic, 1e-12 * ea.mastic_elastic);
    }
    for (int s = 0; s < 200; ++s) {
      a.step();
      b.step();
    }
    EXPECT_LT(largestGap(a, b), 1e-10) << "mastic " << mastic;
    EXPECT_NEAR(a.energy().total(), b.energy().total(), 1e-9 * std::abs(a.energy().total()));
  }
}

// The order is part of the state: a checkpoint written after a sort restarts in that order, bit for bit,
// and one written after a sort was asked for makes that sort at its next step, as the run it came from.
TEST(ClumpOrder, CheckpointsKeepTheOrder) {
  auto a = makeBoxScene(scene(true, true));
  for (int s = 0; s < 500; ++s) a.step();
  auto forceSum = [](const dem::World& w) {
    double sum = 0.0;
    for (const auto& c : w.contacts()) sum += c.force.norm();
    return sum;
  };
  const double before = forceSum(a);
  ASSERT_GT(before, 0.0);
  a.sortClumps();
  std::stringstream file;
  a.saveCheckpoint(file);
  EXPECT_EQ(forceSum(a), before) << "the request or the checkpoint changed the contacts a query sees";
  auto b = makeBoxScene(scene(true, true));
  b.loadCheckpoint(file);
  EXPECT_EQ(stateHash(a), stateHash(b));
  for (int s = 0; s < 200; ++s) {
    a.step();
    b.step();
  }
  EXPECT_EQ(stateHash(a), stateHash(b));
  // A world loaded from it must not sort again on its first step, even at another thread count.
  auto c = makeBoxScene(scene(true, true));
  std::stringstream again;
  b.saveCheckpoint(again);
  c.setThreads(2);
  c.loadCheckpoint(again);
  auto d = makeBoxScene(scene(false, true));
  std::stringstream again2(again.str());
  d.loadCheckpoint(again2);  // an unsorted world takes the file's order too
  for (int s = 0; s < 100; ++s) {
    b.step();
    c.step();
    d.step();
  }
  EXPECT_EQ(stateHash(b), stateHash(c));
  EXPECT_EQ(stateHash(b), stateHash(d));
}

// Sorting depends on the positions alone: the same run on one and two threads, with a sort in mid-run,
// stays bit for bit the same.
TEST(ClumpOrder, SortedRunsAreTheSameOnOneAndTwoThreads) {
  BoxSceneOptions o1 = scene(true, false), o2 = o1;
  o2.threads = 2;
  auto one = makeBoxScene(o1);
  auto two = makeBoxScene(o2);
  for (int s = 0; s < 700; ++s) {
    if (s == 400) {
      one.sortClumps();
      two.sortClumps();
    }
    one.step();
    two.step();
  }
  EXPECT_EQ(stateHash(one), stateHash(two));
}

// A clump added after the sort takes the next id, and everything about it answers to that id.
TEST(ClumpOrder, ClumpAddedAfterTheSortKeepsItsId) {
  BoxSceneOptions o = scene(true, false);
  o.servo_lid = false;
  auto w = makeBoxScene(o);
  for (int s = 0; s < 10; ++s) w.step();
  const int spheres = w.numSpheres();
  dem::ClumpDef d;
  d.shape = 2;
  d.material = 0;
  d.position = Vec3(0.05, 0.05, 0.2);
  const dem::ClumpId id = w.addClump(d);
  EXPECT_EQ(id, 403);
  EXPECT_EQ(w.position(id), d.position);
  for (int s = spheres; s < w.numSpheres(); ++s) {
    EXPECT_EQ(w.sphereClump(s), id);
    EXPECT_LT((w.spherePosition(s) - d.position).norm(), 5e-3);
  }
  EXPECT_EQ(w.sphereClump(spheres - 1), 402);
  w.step();
  EXPECT_LT(w.velocity(id).z(), 0.0);  // falls under gravity
  EXPECT_GT(w.position(id).z(), 0.19);
}
