// SPDX-License-Identifier: GPL-3.0-or-later
#include "clumpkit/compact/gyratory.hpp"

#include <algorithm>
#include <cmath>

namespace clumpkit::compact {

using dem::Vec3;

namespace {
double rampEnd(const GyratoryMotion& g) { return g.ease_periods * g.period; }
}  // namespace

double GyratoryMotion::tilt(double t) const {
  const double ramp = rampEnd(*this), since = t - start;
  if (since <= 0.0) return 0.0;
  return ramp > 0.0 ? angle * std::min(1.0, since / ramp) : angle;
}

Vec3 GyratoryMotion::axis(double t) const {
  const double a = tilt(t), phase = 2.0 * M_PI * (t - start) / period;
  return Vec3(std::sin(a) * std::cos(phase), std::sin(a) * std::sin(phase), std::cos(a));
}

Vec3 GyratoryMotion::axisRate(double t) const {
  const double a = tilt(t), omega = 2.0 * M_PI / period, phase = omega * (t - start);
  const double ramp = rampEnd(*this), since = t - start;
  const double tilt_rate = ramp > 0.0 && since >= 0.0 && since < ramp ? angle / ramp : 0.0;
  return Vec3(-std::sin(a) * std::sin(phase), std::sin(a) * std::cos(phase), 0.0) * omega +
         Vec3(std::cos(a) * std::cos(phase), std::cos(a) * std::sin(phase), -std::sin(a)) * tilt_rate;
}

Vec3 GyratoryMotion::angularVelocity(double t) const { return axis(t).cross(axisRate(t)); }

dem::WallPose GyratoryMotion::mouldPose(double t, double pivot_height) const {
  dem::WallPose pose;
  pose.point = Vec3(0.0, 0.0, pivot_height);
  pose.normal = axis(t);
  pose.angular_velocity = angularVelocity(t);
  return pose;
}

}  // namespace clumpkit::compact
