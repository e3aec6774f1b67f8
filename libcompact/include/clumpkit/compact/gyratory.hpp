// SPDX-License-Identifier: GPL-3.0-or-later
// The Superpave gyratory compactor's mould motion (AASHTO T 312) as a prescribed wall pose.
#pragma once

#include <clumpkit/dem/world.hpp>

namespace clumpkit::compact {

/// The mould of a gyratory compactor: its axis, tilted from the vertical by the internal angle, precesses
/// about the vertical once a period while both platens stay horizontal. The tilt grows linearly from 0 over
/// the first `ease_periods` of a period, so the mould does not jerk the seated specimen. Times in s from the
/// simulation's start; angles in radians.
struct GyratoryMotion {
  double angle = 0.0;          ///< internal angle, rad
  double period = 0.01;        ///< s per gyration
  double start = 0.0;          ///< s: the first gyration begins (the axis points at +x then)
  double ease_periods = 0.25;  ///< the tilt reaches `angle` this many periods after `start`

  double tilt(double t) const;         ///< angle of the axis from the vertical at t
  dem::Vec3 axis(double t) const;      ///< unit axis (z up) at t
  dem::Vec3 axisRate(double t) const;  ///< d axis / dt, the easing included
  /// axis x axisRate: the slowest turn that moves the axis as it moves (its spin about itself is free: the
  /// mould is frictionless).
  dem::Vec3 angularVelocity(double t) const;
  /// The mould's pose at t about its pivot on the vertical axis at `pivot_height` (m): the specimen's
  /// mid-height, so the mould turns about the specimen's centre.
  dem::WallPose mouldPose(double t, double pivot_height) const;
};

}  // namespace clumpkit::compact
