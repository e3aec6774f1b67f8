// SPDX-License-Identifier: GPL-3.0-or-later
// A real clump (union of overlapping spheres, inertia computed here) tumbling freely: its body angular
// velocity follows the Jacobi solution for its own principal moments, and |L| and E are conserved.
#include <gtest/gtest.h>

#include <clumpkit/dem/world.hpp>

#include <cmath>

#include "dem/rigid_reference.hpp"

namespace dem = clumpkit::dem;
using dem::Vec3;

TEST(ClumpRotation, UnionClumpTumblesLikeItsInertia) {
  dem::WorldDef def;
  def.gravity = Vec3::Zero();
  def.time_step = 1e-4;
  dem::World world(def);
  world.addMaterial({});
  dem::ClumpShapeDef shape;  // an irregular, asymmetric 5-sphere clump, mm size
  shape.spheres = {{Vec3(0, 0, 0), 2e-3},
                   {Vec3(2.2e-3, 0.3e-3, 0), 1.6e-3},
                   {Vec3(-1.8e-3, 0.9e-3, 0.4e-3), 1.4e-3},
                   {Vec3(0.5e-3, -1.5e-3, 0.8e-3), 1.2e-3},
                   {Vec3(3.6e-3, 0.2e-3, -0.6e-3), 1.0e-3}};
  world.addShape(shape);
  dem::ClumpDef c;
  c.angular_velocity = Vec3(40.0, -25.0, 60.0);
  c.orientation = dem::Quat(Eigen::AngleAxisd(0.4, Vec3(1, -1, 2).normalized()));
  world.addClump(c);
  const Vec3 inertia = world.principalMoments(0);
  ASSERT_LT(inertia(0), inertia(1));
  ASSERT_LT(inertia(1), inertia(2));
  // |w|, |L| and w . L = 2E do not depend on the frame, so the simulated |w(t)| can be compared with the
  // Jacobi solution for these moments, started at a turning point of the intermediate component
  // (w_b = (a, 0, c) with the same energy and |L|).
  const Vec3 l0 = world.angularMomentum(0);
  const double e0 = 0.5 * world.angularVelocity(0).dot(l0);
  const double l2 = l0.squaredNorm(), e2 = 2.0 * e0;
  const double i1 = inertia(0), i3 = inertia(2);
  const double c2 = (l2 - e2 * i1) / (i3 * (i3 - i1));
  const double a2 = (e2 - i3 * c2) / i1;
  ASSERT_GT(a2, 0.0);
  ASSERT_GT(c2, 0.0);
  const clumpkit::test::FreeTop top(inertia, Vec3(std::sqrt(a2), 0.0, std::sqrt(c2)));
  std::vector<double> sim;
  const int n = 20000;
  for (int s = 0; s < n; ++s) {
    world.step();
    sim.push_back(world.angularVelocity(0).norm());
    EXPECT_NEAR(world.angularMomentum(0).norm(), std::sqrt(l2), 1e-12 * std::sqrt(l2));
  }
  const double e_end = 0.5 * world.angularVelocity(0).dot(world.angularMomentum(0));
  EXPECT_NEAR(e_end, e0, 1e-5 * e0);
  // |w| extrema of the simulation equal those of the reference (the polhode's turning points).
  double sim_min = 1e300, sim_max = 0.0, ref_min = 1e300, ref_max = 0.0;
  for (int s = 0; s < n; ++s) {
    sim_min = std::min(sim_min, sim[s]);
    sim_max = std::max(sim_max, sim[s]);
    const double r = top.omega((s + 1) * def.time_step).norm();
    ref_min = std::min(ref_min, r);
    ref_max = std::max(ref_max, r);
  }
  EXPECT_NEAR(sim_max, ref_max, 1e-4 * ref_max);
  EXPECT_NEAR(sim_min, ref_min, 1e-4 * ref_max);
  EXPECT_GT(sim_max - sim_min, 0.02 * sim_max);  // it does tumble
}
