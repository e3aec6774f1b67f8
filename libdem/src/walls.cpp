// SPDX-License-Identifier: BSD-3-Clause
// Wall motion: fixed, prescribed velocity, prescribed rotation about the wall point, a pose prescribed as a
// function of time, and PFC-style servo
// control (v = G (F_target - F), G = alpha / (k_n N_c dt), speed capped): a plane or disk moves along its
// normal, a cylinder changes its radius (PFC's radial servo of a triaxial cell).
#include <algorithm>
#include <cmath>

#include "wall_geometry.hpp"
#include "world_impl.hpp"

namespace clumpkit::dem {

// Prescribed walls take their pose at `at` from the states every wall had before, so a pose that follows
// another wall does not depend on the order the walls were added in.
void World::Impl::prescribeWalls(double at) {
  // A prescribed kind set on the state directly, without a pose, keeps the wall where it is.
  auto driven = [](const WallState& w) { return w.def.motion == WallMotion::Prescribed && w.def.pose; };
  if (std::none_of(walls.begin(), walls.end(), driven)) return;
  wall_poses.resize(walls.size());
  for (size_t k = 0; k < walls.size(); ++k)
    if (driven(walls[k])) wall_poses[k] = walls[k].def.pose(at, walls);
  for (size_t k = 0; k < walls.size(); ++k) {
    WallState& w = walls[k];
    if (!driven(w)) continue;
    const WallPose& pose = wall_poses[k];
    w.point = pose.point;
    const double n = pose.normal.norm();
    w.normal = n > 0.0 ? Vec3(pose.normal / n) : w.normal;
    w.velocity = pose.velocity;
    w.angular_velocity = pose.angular_velocity;
  }
}

void World::Impl::moveWalls() {
  // A step's forces act at its end, so that is where a prescribed wall stands during it (at the time the
  // world reports after the step, to the bit); the other kinds move from where the last step left them.
  prescribeWalls(static_cast<double>(step + 1) * dt);
  for (auto& w : walls) {
    switch (w.def.motion) {
      case WallMotion::Fixed:
      case WallMotion::Prescribed:
        break;
      case WallMotion::Velocity:
        w.point += dt * w.velocity;
        break;
      case WallMotion::Servo:
        if (w.def.type == WallType::Cylinder)  // an empty cylinder closes onto its axis, no further
          w.def.radius = std::max(w.def.radius + dt * w.radial_velocity, 0.0);
        else
          w.point += dt * w.velocity;
        break;
      case WallMotion::Rotation: {
        const double rate = w.angular_velocity.norm();
        if (rate > 0.0) {
          const Eigen::AngleAxisd turn(rate * dt, w.angular_velocity / rate);
          w.normal = (turn * w.normal).normalized();
        }
        break;
      }
    }
  }
}

void World::Impl::updateServos() {
  for (size_t k = 0; k < walls.size(); ++k) {
    WallState& w = walls[k];
    if (w.def.motion != WallMotion::Servo) continue;
    // The spring part of the wall contacts: the dashpots respond to the wall's own speed and would make
    // the control loop chatter (G c >> 1); at rest both are the same force.
    const double pushed = wall_spring[k];
    double speed = w.def.servo_max_speed;
    if (wall_contacts[k] > 0 && wall_kn[k] > 0.0) {
      const double gain = w.def.servo_gain / (wall_kn[k] * wall_contacts[k] * dt);
      speed = gain * (w.def.servo_target_force - pushed);
    }
    speed = std::clamp(speed, -w.def.servo_max_speed, w.def.servo_max_speed);
    // A positive speed closes on the particles: along the normal for a plane or disk, inward for a cylinder.
    if (w.def.type == WallType::Cylinder)
      w.radial_velocity = -speed;
    else
      w.velocity = speed * w.normal;
  }
}

// Largest change of the gap function over the box [lo, hi] since the last rebuild, with D the farthest box
// corner from the old wall point. A plane's signed gap (x - p).n changes by at most |dp| + D |dn| under any
// motion of the wall; a disk's rim can swing further, so it keeps the looser |dp| + 2 |dn| (D + R). For a
// cylinder, the foot of x on the old axis, p + z a, moved to p' + z a', lies on the new axis within
// |dp| + |z| |da| of where it was, so the radial distance changes by at most that (and the same from the new
// axis): Z, the largest axial distance |z| of a box corner from either wall point, replaces D. A precessing
// mould turns about its mid-height, so Z is half the specimen's height where D also spans its width: with D
// the gyratory mould rebuilt the lists every 40 steps (15,000 stones).
double World::Impl::wallMoveBound(int k, const Vec3& lo, const Vec3& hi) const {
  const WallState& now = walls[static_cast<size_t>(k)];
  const WallState& then = wall_ref[static_cast<size_t>(k)];
  const double dp = (now.point - then.point).norm();
  const double dn = (now.normal - then.normal).norm();
  const double dr = std::abs(now.def.radius - then.def.radius);
  if (dn == 0.0) return dp + dr;
  double far = 0.0, axial = 0.0;
  for (int corner = 0; corner < 8; ++corner) {
    const Vec3 x((corner & 1) ? hi.x() : lo.x(), (corner & 2) ? hi.y() : lo.y(),
                 (corner & 4) ? hi.z() : lo.z());
    far = std::max(far, (x - then.point).norm());
    axial = std::max(
        {axial, std::abs((x - then.point).dot(then.normal)), std::abs((x - now.point).dot(now.normal))});
  }
  if (now.def.type == WallType::Disk) return dp + 2.0 * dn * (far + now.def.radius) + dr;
  if (now.def.type == WallType::Cylinder) return dp + dn * axial + dr;
  return dp + dn * far + dr;
}

}  // namespace clumpkit::dem
