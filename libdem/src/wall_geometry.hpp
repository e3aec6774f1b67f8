// SPDX-License-Identifier: BSD-3-Clause
// Distance from a sphere centre to an analytic wall, and the wall motion bound used by the Verlet test.
#pragma once

#include <cmath>

#include "clumpkit/dem/world.hpp"

namespace clumpkit::dem {

/// gap: distance from the centre x to the wall surface along u (negative once the centre has crossed a
/// one-sided plane); u: unit vector from the centre towards the contact. The overlap is radius - gap.
inline void wallGap(const WallState& w, const Vec3& x, double& gap, Vec3& u) {
  const Vec3 d = x - w.point;
  switch (w.def.type) {
    case WallType::Plane:
      gap = d.dot(w.normal);
      u = -w.normal;
      return;
    case WallType::Cylinder: {
      const Vec3 radial = d - d.dot(w.normal) * w.normal;
      const double rho = radial.norm();
      gap = w.def.radius - rho;
      u = rho > 0.0 ? Vec3(radial / rho) : Vec3(w.normal.unitOrthogonal());
      return;
    }
    case WallType::Disk: {
      const double s = d.dot(w.normal);
      const Vec3 radial = d - s * w.normal;
      const double rho = radial.norm();
      if (rho <= w.def.radius) {
        gap = s;
        u = -w.normal;
        return;
      }
      const Vec3 e = w.point + radial * (w.def.radius / rho) - x;
      gap = e.norm();
      u = gap > 0.0 ? Vec3(e / gap) : Vec3(-w.normal);
      return;
    }
  }
  gap = 1e300;
  u = -w.normal;
}

/// Velocity of the wall surface at point x.
inline Vec3 wallVelocity(const WallState& w, const Vec3& x) {
  Vec3 v = w.velocity + w.angular_velocity.cross(x - w.point);
  if (w.radial_velocity != 0.0) {  // a servo cylinder's surface moves along the radius through x
    const Vec3 d = x - w.point;
    const Vec3 radial = d - d.dot(w.normal) * w.normal;
    const double rho = radial.norm();
    if (rho > 0.0) v += (w.radial_velocity / rho) * radial;
  }
  return v;
}

}  // namespace clumpkit::dem
