// SPDX-License-Identifier: GPL-3.0-or-later
// Walls: plane, disk and cylinder geometry, prescribed velocity and rotation, servo control to a target
// force, wall force and work book-keeping, poses prescribed as functions of time, and poses driven by the
// application between steps.
#include <gtest/gtest.h>

#include <clumpkit/dem/world.hpp>

#include <cmath>
#include <sstream>

namespace dem = clumpkit::dem;
using dem::Vec3;

namespace {

constexpr double kR = 0.01;

struct Rig {
  dem::World world;
  dem::MaterialId mat;
  dem::ShapeId ball;
  Rig(Vec3 g, double dt, double restitution = 1.0, double friction = 0.0, int threads = 1)
      : world([&] {
          dem::WorldDef d;
          d.gravity = g;
          d.time_step = dt;
          d.threads = threads;
          return d;
        }()) {
    dem::MaterialDef m;
    m.normal_stiffness = 1e5;
    m.tangential_stiffness = 4e4;
    m.restitution = restitution;
    m.friction = friction;
    mat = world.addMaterial(m);
    dem::ClumpShapeDef s;
    s.spheres.push_back({Vec3::Zero(), kR});
    ball = world.addShape(s);
  }
  dem::ClumpId add(Vec3 x, Vec3 v = Vec3::Zero()) {
    dem::ClumpDef c;
    c.shape = ball;
    c.material = mat;
    c.position = x;
    c.velocity = v;
    return world.addClump(c);
  }
  dem::WallId wall(dem::WallDef w) {
    w.material = mat;
    return world.addWall(w);
  }
  void run(int n) {
    for (int i = 0; i < n; ++i) world.step();
  }
};

}  // namespace

TEST(Walls, RestingSphereLoadsThePlaneWithItsWeight) {
  Rig rig(Vec3(0, 0, -9.81), 1e-5, 0.3);
  dem::WallDef floor;
  rig.wall(floor);
  const double m = 2650 * 4.0 / 3.0 * 3.14159265358979323846 * kR * kR * kR;
  rig.add(Vec3(0, 0, kR - m * 9.81 / 1e5));
  rig.run(20000);
  EXPECT_NEAR(rig.world.wall(0).force.z(), -m * 9.81, 1e-6 * m * 9.81);
  EXPECT_NEAR(rig.world.position(0).z(), kR - m * 9.81 / 1e5, 1e-9);
}

TEST(Walls, DiskFaceRimAndMiss) {
  Rig rig(Vec3::Zero(), 2e-6);
  dem::WallDef disk;
  disk.type = dem::WallType::Disk;
  disk.point = Vec3(0, 0, 0);
  disk.normal = Vec3::UnitZ();
  disk.radius = 0.05;
  rig.wall(disk);
  rig.add(Vec3(0.0, 0, 0.011), Vec3(0, 0, -1));  // face: bounces straight up
  rig.add(Vec3(0.2, 0, 0.011), Vec3(0, 0, -1));  // outside the rim: passes
  rig.add(Vec3(0.05 + 0.011 / std::sqrt(2.0), 0, 0.011 / std::sqrt(2.0)),
          Vec3(-1, 0, -1) / std::sqrt(2.0));  // rim
  rig.run(3000);
  EXPECT_NEAR(rig.world.velocity(0).z(), 1.0, 5e-3);
  EXPECT_NEAR(rig.world.velocity(1).z(), -1.0, 1e-12);
  const Vec3 v2 = rig.world.velocity(2);
  EXPECT_NEAR(v2.x(), 1 / std::sqrt(2.0), 5e-3);  // reflected along the rim normal
  EXPECT_NEAR(v2.z(), 1 / std::sqrt(2.0), 5e-3);
}

TEST(Walls, CylinderHoldsParticlesInside) {
  Rig rig(Vec3::Zero(), 2e-6);
  dem::WallDef cyl;
  cyl.type = dem::WallType::Cylinder;
  cyl.point = Vec3(0, 0, 0);
  cyl.normal = Vec3(0, 0, 1);
  cyl.radius = 0.05;
  rig.wall(cyl);
  rig.add(Vec3(0.03, 0, 0), Vec3(1, 0, 0.3));
  rig.add(Vec3(0, 0, 0.5), Vec3(0, 0, 1));  // along the axis: never touches
  double worst = 0.0;
  for (int i = 0; i < 40000; ++i) {
    rig.world.step();
    const Vec3 x = rig.world.position(0);
    worst = std::max(worst, std::hypot(x.x(), x.y()));
  }
  EXPECT_LT(worst, 0.05);
  EXPECT_GT(worst, 0.05 - kR - 1e-3);                                // it did reach the wall
  EXPECT_NEAR(rig.world.velocity(0).norm(), std::sqrt(1.09), 5e-3);  // elastic
  EXPECT_NEAR(rig.world.velocity(0).z(), 0.3, 1e-12);                // frictionless: axial motion untouched
  EXPECT_EQ(rig.world.velocity(1), Vec3(0, 0, 1));
}

TEST(Walls, MovingPlaneThrowsSphereAtTwiceItsSpeedAndDoesTheWork) {
  Rig rig(Vec3::Zero(), 2e-6);
  dem::WallDef piston;
  piston.point = Vec3(0, 0, -0.001);
  piston.motion = dem::WallMotion::Velocity;
  piston.velocity = Vec3(0, 0, 0.5);
  rig.wall(piston);
  rig.add(Vec3(0, 0, kR + 1e-4));
  rig.run(4000);
  EXPECT_NEAR(rig.world.velocity(0).z(), 1.0, 5e-3);
  const double m = rig.world.mass(0);
  EXPECT_NEAR(rig.world.energy().wall_work, 0.5 * m * rig.world.velocity(0).squaredNorm(), 1e-2 * 0.5 * m);
  EXPECT_NEAR(rig.world.wall(0).point.z(), -0.001 + 0.5 * rig.world.time(), 1e-12);
}

TEST(Walls, RotatingWallTurnsItsNormalAndDragsBySurfaceVelocity) {
  Rig rig(Vec3(0, 0, -9.81), 5e-6, 0.5, 0.5);
  dem::WallDef table;  // spins about its own normal through the origin
  table.motion = dem::WallMotion::Rotation;
  table.angular_velocity = Vec3(0, 0, 2.0);
  rig.wall(table);
  rig.add(Vec3(0.1, 0, kR - 1e-6));
  rig.run(20000);
  EXPECT_GT(rig.world.velocity(0).y(), 0.0);  // dragged along omega x r
  EXPECT_GT(rig.world.energy().wall_work, 0.0);
  EXPECT_LT((rig.world.wall(0).normal - Vec3::UnitZ()).norm(), 1e-12);  // spin about the normal

  Rig tilt(Vec3::Zero(), 1e-3);
  dem::WallDef plane;
  plane.motion = dem::WallMotion::Rotation;
  plane.angular_velocity = Vec3(0.5, 0, 0);
  tilt.wall(plane);
  tilt.add(Vec3(0, 0, 1));
  tilt.run(1000);
  const double angle = 0.5 * tilt.world.time();
  EXPECT_LT((tilt.world.wall(0).normal - Vec3(0, -std::sin(angle), std::cos(angle))).norm(), 1e-12);
}

TEST(Walls, ServoLidHoldsTargetForce) {
  // A sphere between a fixed floor and a servo lid: the lid comes down and settles where the contact
  // force is the target.
  Rig rig(Vec3::Zero(), 5e-6, 0.3);
  dem::WallDef floor, lid;
  rig.wall(floor);
  lid.point = Vec3(0, 0, 2 * kR + 2e-3);
  lid.normal = -Vec3::UnitZ();
  lid.motion = dem::WallMotion::Servo;
  lid.servo_target_force = 5.0;
  lid.servo_gain = 0.3;
  lid.servo_max_speed = 0.05;
  rig.wall(lid);
  rig.add(Vec3(0, 0, kR));
  rig.run(40000);
  EXPECT_NEAR(rig.world.wall(1).force.z(), 5.0, 0.05);
  EXPECT_NEAR(-rig.world.wall(0).force.z(), 5.0, 0.05);
  // Overlaps: 5 N / 1e5 N/m at each wall.
  EXPECT_NEAR(rig.world.wall(1).point.z(), 2 * kR - 2 * 5e-5, 2e-6);
}

// Two spheres touching on the axis of a servo cylinder (PFC's radial servo): the cylinder closes in and
// holds a total normal force F on them. With one stiffness k for the wall and the spheres, each sphere at
// x = +-a has wall overlap d = F / (2 k) and sphere overlap 2 r - 2 a = d, so a = r - d / 2 and the radius
// settles at R = r + a - d = 2 r - 1.5 d. The cylinder's work is the energy it put in, and a checkpoint
// taken while it moves resumes bit for bit.
TEST(Walls, ServoCylinderHoldsTargetForceOnItsRadius) {
  const double force = 5.0, k = 1e5, d = force / (2.0 * k);
  auto build = [&](Rig& rig) {
    dem::WallDef cyl;
    cyl.type = dem::WallType::Cylinder;
    cyl.normal = Vec3::UnitZ();
    cyl.radius = 2 * kR + 2e-3;
    cyl.motion = dem::WallMotion::Servo;
    cyl.servo_target_force = force;
    cyl.servo_gain = 0.3;
    cyl.servo_max_speed = 0.05;
    rig.wall(cyl);
    rig.add(Vec3(kR, 0, 0));
    rig.add(Vec3(-kR, 0, 0));
  };
  Rig rig(Vec3::Zero(), 5e-6, 0.3);
  build(rig);
  rig.run(2000);  // still closing in at its speed cap
  EXPECT_NEAR(rig.world.wall(0).radial_velocity, -0.05, 1e-12);
  // The servo sets its speed at the end of a step, so the cylinder moves from the second step on.
  EXPECT_NEAR(rig.world.wall(0).def.radius, 2 * kR + 2e-3 - 0.05 * (rig.world.time() - 5e-6), 1e-12);
  std::stringstream checkpoint;
  rig.world.saveCheckpoint(checkpoint);
  rig.run(38000);
  const double radius = rig.world.wall(0).def.radius;
  EXPECT_NEAR(radius, 2 * kR - 1.5 * d, 2e-7);
  EXPECT_NEAR(rig.world.position(0).x(), kR - 0.5 * d, 2e-7);
  EXPECT_NEAR(rig.world.position(1).x(), -(kR - 0.5 * d), 2e-7);
  EXPECT_LT(std::abs(rig.world.wall(0).radial_velocity), 1e-6);
  double on_wall = 0.0;
  for (const auto& c : rig.world.contacts())
    if (c.b == -1) on_wall += c.force.norm();
  EXPECT_NEAR(on_wall, force, 0.01 * force);
  // What the cylinder did is what the spheres hold (springs) plus what the dashpots took.
  const auto e = rig.world.energy();
  const double held = e.elastic + e.kinetic_translational + e.kinetic_rotational + e.dissipated_damping;
  EXPECT_GT(e.wall_work, 0.0);
  EXPECT_NEAR(e.wall_work, held, 0.02 * held);

  Rig resumed(Vec3::Zero(), 5e-6, 0.3);
  build(resumed);
  resumed.world.loadCheckpoint(checkpoint);
  EXPECT_EQ(resumed.world.wall(0).radial_velocity, -0.05);
  resumed.run(38000);
  EXPECT_EQ(resumed.world.wall(0).def.radius, radius);
  EXPECT_EQ(resumed.world.position(0), rig.world.position(0));
  EXPECT_EQ(resumed.world.energy().wall_work, e.wall_work);
}

TEST(Walls, ApplicationDrivenPoseIsFollowed) {
  // The application lowers a fixed lid by hand between steps (as the gyratory mould will): contacts are
  // found although the wall itself has no motion type.
  Rig rig(Vec3::Zero(), 5e-6, 0.3);
  dem::WallDef floor, lid;
  rig.wall(floor);
  lid.point = Vec3(0, 0, 2 * kR + 1e-3);
  lid.normal = -Vec3::UnitZ();
  rig.wall(lid);
  rig.add(Vec3(0, 0, kR));
  for (int i = 0; i < 2000; ++i) {
    dem::WallState& w = rig.world.wall(1);
    w.point.z() -= 1.05e-3 / 2000;  // ends 5e-5 below touching
    w.velocity = Vec3(0, 0, -1.05e-3 / 2000 / 5e-6);
    rig.world.step();
  }
  for (int i = 0; i < 20000; ++i) {
    rig.world.wall(1).velocity.setZero();
    rig.world.step();
  }
  // Sphere squeezed: 5e-5 total overlap shared by the two walls.
  EXPECT_NEAR(rig.world.wall(1).force.z(), 1e5 * 2.5e-5, 0.05);
}

// A pose prescribed as a function of time moves the wall as the motion kinds with the same closed form do:
// a piston at constant speed and a turntable, against WallMotion::Velocity and WallMotion::Rotation. The
// two differ only in round-off (the kinds add dt a step, the pose takes the time itself).
TEST(Walls, PrescribedPoseMovesAsTheMotionKindsDo) {
  auto piston = [](bool prescribed) {
    Rig rig(Vec3::Zero(), 2e-6);
    dem::WallDef w;
    w.point = Vec3(0, 0, -0.001);
    if (prescribed) {
      w.motion = dem::WallMotion::Prescribed;
      w.pose = [](double t, const std::vector<dem::WallState>&) {
        dem::WallPose p;
        p.point = Vec3(0, 0, -0.001 + 0.5 * t);
        p.velocity = Vec3(0, 0, 0.5);
        return p;
      };
    } else {
      w.motion = dem::WallMotion::Velocity;
      w.velocity = Vec3(0, 0, 0.5);
    }
    rig.wall(w);
    rig.add(Vec3(0, 0, kR + 1e-4));
    rig.run(4000);
    return std::make_pair(rig.world.velocity(0), rig.world.energy().wall_work);
  };
  const auto [v_kind, work_kind] = piston(false);
  const auto [v_pose, work_pose] = piston(true);
  EXPECT_NEAR(v_pose.z(), 1.0, 5e-3);
  EXPECT_LT((v_pose - v_kind).norm(), 1e-9);
  EXPECT_NEAR(work_pose, work_kind, 1e-9 * work_kind);

  auto table = [](bool prescribed) {
    Rig rig(Vec3(0, 0, -9.81), 5e-6, 0.5, 0.5);
    dem::WallDef w;
    if (prescribed) {
      w.motion = dem::WallMotion::Prescribed;
      w.pose = [](double, const std::vector<dem::WallState>&) {
        dem::WallPose p;
        p.angular_velocity = Vec3(0, 0, 2.0);
        return p;
      };
    } else {
      w.motion = dem::WallMotion::Rotation;
      w.angular_velocity = Vec3(0, 0, 2.0);
    }
    rig.wall(w);
    rig.add(Vec3(0.1, 0, kR - 1e-6));
    rig.run(20000);
    return rig.world.position(0);
  };
  const Vec3 x_kind = table(false), x_pose = table(true);
  EXPECT_GT(x_pose.y(), 1e-4);                 // dragged along omega x r
  EXPECT_LT((x_pose - x_kind).norm(), 1e-12);  // the first half kick too feels the turning table

  // The pose holds at the end of each step, when the forces act, and the normal comes out normalised.
  Rig tilt(Vec3::Zero(), 1e-3);
  dem::WallDef plane;
  plane.motion = dem::WallMotion::Prescribed;
  plane.pose = [](double t, const std::vector<dem::WallState>&) {
    dem::WallPose p;
    p.normal = 3.0 * Vec3(0, -std::sin(0.5 * t), std::cos(0.5 * t));
    p.angular_velocity = Vec3(0.5, 0, 0);
    return p;
  };
  tilt.wall(plane);
  tilt.add(Vec3(0, 0, 1));
  tilt.run(1000);
  const double angle = 0.5 * tilt.world.time();
  EXPECT_LT((tilt.world.wall(0).normal - Vec3(0, -std::sin(angle), std::cos(angle))).norm(), 1e-15);
}

// A pose may follow another wall (a gyratory mould tilts about the mid-height under its servo platen): it is
// given every wall as the step found them, so the walls' order and the thread count change nothing, and a
// checkpoint resumes bit for bit once the pose is set again (and refuses a world that forgot it).
TEST(Walls, PrescribedPoseFollowsAnotherWallInAnyOrderAndResumes) {
  auto build = [](Rig& rig, bool follower_first) {
    dem::WallDef floor, lid, follower;
    rig.wall(floor);
    lid.point = Vec3(0, 0, 2 * kR + 2e-3);
    lid.normal = -Vec3::UnitZ();
    lid.motion = dem::WallMotion::Servo;
    lid.servo_target_force = 5.0;
    lid.servo_gain = 0.3;
    lid.servo_max_speed = 0.05;
    const int lid_index = follower_first ? 2 : 1;
    // A side wall that rocks about a point at half the lid's height.
    follower.motion = dem::WallMotion::Prescribed;
    follower.pose = [lid_index](double t, const std::vector<dem::WallState>& walls) {
      dem::WallPose p;
      p.point = Vec3(0.1, 0, 0.5 * walls[static_cast<size_t>(lid_index)].point.z());
      p.normal = Vec3(-1, 0, std::sin(0.05 * std::sin(400.0 * t)));
      return p;
    };
    if (follower_first) {
      rig.wall(follower);
      rig.wall(lid);
    } else {
      rig.wall(lid);
      rig.wall(follower);
    }
    rig.add(Vec3(0, 0, kR));
    rig.add(Vec3(0.1 - kR + 1e-5, 0, kR));  // touches the side wall
  };
  Rig a(Vec3::Zero(), 5e-6, 0.3), b(Vec3::Zero(), 5e-6, 0.3), threaded(Vec3::Zero(), 5e-6, 0.3, 0.0, 2);
  build(a, false);
  build(b, true);
  build(threaded, false);
  threaded.world.advance(20000);  // the fused runner: the walls move in its serial tail
  std::stringstream checkpoint;
  for (int i = 0; i < 20000; ++i) {
    const double lid_before = a.world.wall(1).point.z();
    a.world.step();
    b.world.step();
    if (i == 9999) a.world.saveCheckpoint(checkpoint);
    // The follower sits at half the height the lid had when the step began.
    ASSERT_EQ(a.world.wall(2).point.z(), 0.5 * lid_before);
    ASSERT_EQ(a.world.wall(2).point, b.world.wall(1).point);
    ASSERT_EQ(a.world.wall(2).normal, b.world.wall(1).normal);
  }
  EXPECT_EQ(a.world.position(1), b.world.position(1));
  EXPECT_EQ(a.world.position(1), threaded.world.position(1));
  EXPECT_EQ(a.world.wall(2).normal, threaded.world.wall(2).normal);
  EXPECT_GT(a.world.velocity(1).norm(), 1e-3);  // the side wall pushed it
  EXPECT_NEAR(a.world.wall(1).force.z(), 5.0, 0.05);

  Rig resumed(Vec3::Zero(), 5e-6, 0.3);
  build(resumed, false);
  resumed.world.loadCheckpoint(checkpoint);
  resumed.run(10000);
  EXPECT_EQ(resumed.world.wall(2).point, a.world.wall(2).point);
  EXPECT_EQ(resumed.world.position(0), a.world.position(0));
  EXPECT_EQ(resumed.world.position(1), a.world.position(1));

  Rig forgot(Vec3::Zero(), 5e-6, 0.3);
  build(forgot, false);
  forgot.world.wall(2).def.motion = dem::WallMotion::Fixed;
  checkpoint.seekg(0);
  EXPECT_THROW(forgot.world.loadCheckpoint(checkpoint), dem::Error);

  Rig bad(Vec3::Zero(), 5e-6);
  dem::WallDef empty;
  empty.motion = dem::WallMotion::Prescribed;
  EXPECT_THROW(bad.wall(empty), dem::Error);
  const dem::WallId floor = bad.wall(dem::WallDef{});
  EXPECT_THROW(bad.world.prescribeWallMotion(floor, nullptr), dem::Error);
}
