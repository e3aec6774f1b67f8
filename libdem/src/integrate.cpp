// SPDX-License-Identifier: BSD-3-Clause
// Leapfrog (kick-drift-kick) for rigid clumps.
//
// Translation: v += F/m dt/2, x += v dt, v += F/m dt/2; exact for a constant force.
// Rotation: the world angular momentum L is kicked by the torque; the free rotation over dt is split into
// exact rotations about the principal axes in the order 3-2-1-2-3 (half, half, full, half, half), the
// NO_SQUISH / Dullweber-Leimkuhler-McLachlan splitting. Each sub-step is the exact flow of
// L_k^2 / (2 I_k), so the map is symplectic, time reversible and second order, and leaves L unchanged.
// Principal moments below 1e-7 I_max carry no angular momentum (their component is dropped at each kick).
#include <algorithm>
#include <cmath>

#include "world_impl.hpp"

namespace clumpkit::dem {
namespace {

/// cos(phi/2), sin(phi/2); a short series for the small angles of a time step, exact to round-off (the
/// first omitted terms are below 2e-18 relative for |phi/2| < 0.03). Horner form with the coefficients
/// as constants: a chain of divisions here was ~30% of a dense-bed step (5 calls per clump per step).
inline void halfAngle(double phi, double& c, double& s) {
  const double x = 0.5 * phi;
  if (std::abs(x) < 0.03) {
    constexpr double s3 = -1.0 / 6.0, s5 = 1.0 / 120.0, s7 = -1.0 / 5040.0;
    constexpr double c2 = -0.5, c4 = 1.0 / 24.0, c6 = -1.0 / 720.0, c8 = 1.0 / 40320.0;
    const double x2 = x * x;
    s = x + x * x2 * (s3 + x2 * (s5 + x2 * s7));
    c = 1.0 + x2 * (c2 + x2 * (c4 + x2 * (c6 + x2 * c8)));
  } else {
    s = std::sin(x);
    c = std::cos(x);
  }
}

/// Rotates the body by phi about its principal axis k: q <- q (cos phi/2, sin phi/2 e_k), and the body
/// components of the (fixed) world angular momentum rotate by -phi.
inline void rotateAboutBodyAxis(int k, double phi, Quat& q, Vec3& lb) {
  double c, s;
  halfAngle(phi, c, s);
  const int i = (k + 1) % 3, j = (k + 2) % 3;
  // q * (c, s e_k) written out: the general product's other terms are exact zeros, so this gives the same
  // bits at half the multiplications (the splitting does five of these per clump and step).
  const double qw = q.w();
  const Vec3 v = q.vec();
  q.w() = qw * c - v(k) * s;
  q.vec()(k) = qw * s + v(k) * c;
  q.vec()(i) = v(i) * c + v(j) * s;
  q.vec()(j) = v(j) * c - v(i) * s;
  const double cp = c * c - s * s, sp = 2.0 * s * c;
  const double li = lb(i), lj = lb(j);
  lb(i) = cp * li + sp * lj;
  lb(j) = -sp * li + cp * lj;
}

/// Rotation of q by the world vector omega * dt (left multiplication); returns the angle.
inline double rotateWorld(Quat& q, const Vec3& omega, double dt) {
  const double w = omega.norm();
  const double phi = w * dt;
  if (!(phi > 0.0)) return 0.0;
  double c, s;
  halfAngle(phi, c, s);
  const Vec3 axis = omega / w;
  q = Quat(c, s * axis.x(), s * axis.y(), s * axis.z()) * q;
  return phi;
}

}  // namespace

void World::Impl::kickClump(int c, double h) {
  vel[c] += (h * inv_mass[c]) * force[c];
  Vec3 l = ang_mom[c] + h * torque[c];
  const Vec3& inv = inv_moments[c];
  if (inv.minCoeff() == 0.0) {
    const Mat3 rot = orient[c].toRotationMatrix();
    Vec3 lb = rot.transpose() * l;
    for (int k = 0; k < 3; ++k)
      if (inv(k) == 0.0) lb(k) = 0.0;
    l = rot * lb;
  }
  ang_mom[c] = l;
}

void World::Impl::driftClump(int c) {
  const double h = dt;
  pos[c] += h * vel[c];
  Quat q = orient[c];
  const Vec3& inv = inv_moments[c];
  const Vec3& l = ang_mom[c];
  double angle = 0.0;
  if (isotropic[c]) {
    angle = rotateWorld(q, inv(0) * l, h);
  } else {
    // A linear rotor (one zero moment, the other two equal) turns rigidly about L, which is normal to its
    // axis: exact.
    const int zeros = (inv(0) == 0.0) + (inv(1) == 0.0) + (inv(2) == 0.0);
    const Vec3& mom = moments[c];
    int a = -1, b = -1;
    if (zeros == 1) {
      for (int k = 0; k < 3; ++k)
        if (inv(k) != 0.0) (a < 0 ? a : b) = k;
    }
    if (zeros == 1 && std::abs(mom(a) - mom(b)) <= 1e-12 * mom.maxCoeff()) {
      angle = rotateWorld(q, inv(a) * l, h);
    } else if (l.squaredNorm() > 0.0) {
      const Mat3 rot = q.toRotationMatrix();
      Vec3 lb = rot.transpose() * l;
      const double p3 = 0.5 * h * lb(2) * inv(2);
      rotateAboutBodyAxis(2, p3, q, lb);
      const double p2 = 0.5 * h * lb(1) * inv(1);
      rotateAboutBodyAxis(1, p2, q, lb);
      const double p1 = h * lb(0) * inv(0);
      rotateAboutBodyAxis(0, p1, q, lb);
      const double p2b = 0.5 * h * lb(1) * inv(1);
      rotateAboutBodyAxis(1, p2b, q, lb);
      const double p3b = 0.5 * h * lb(2) * inv(2);
      rotateAboutBodyAxis(2, p3b, q, lb);
      angle = std::abs(p3) + std::abs(p2) + std::abs(p1) + std::abs(p2b) + std::abs(p3b);
    }
  }
  orient[c] = q.normalized();
  ref_angle[c] += angle;
}

void World::Impl::placeMembers(int c) {
  const Mat3 rot = orient[c].toRotationMatrix();
  omega[c] = rot * inv_moments[c].cwiseProduct(rot.transpose() * ang_mom[c]);
  const ShapeData& shape = shapes[static_cast<size_t>(clump_shape[c])];
  const Vec3 x = pos[c];
  const int first = clump_first[c];
  for (int k = 0; k < shape.count; ++k) {
    const Vec3 off = rot * shape_body[static_cast<size_t>(shape.first + k)];
    sph_off[first + k] = off;
    sph_pos[first + k] = x + off;
  }
}

void World::Impl::kickDriftPlace() {
  const double half = 0.5 * dt;
  parallelFor(numClumps(), threads, [&](int c) {
    kickClump(c, half);
    driftClump(c);
    placeMembers(c);
  });
  moveWalls();
}

void World::Impl::updateSpheres() {
  parallelFor(numClumps(), threads, [&](int c) { placeMembers(c); });
}

bool World::Impl::needsRebuild() const {
  if (dirty) return true;
  const double limit = 0.5 * skin;
  const int n = numClumps();
  for (int c = 0; c < n; ++c) {
    const double bound =
        (pos[c] - ref_pos[c]).norm() + ref_angle[c] * shapes[static_cast<size_t>(clump_shape[c])].max_offset;
    if (!(bound <= limit)) return true;  // also catches NaN
  }
  const Vec3 margin = Vec3::Constant(max_radius + skin);
  for (int w = 0; w < static_cast<int>(walls.size()); ++w)
    if (!(wallMoveBound(w, box_lo - margin, box_hi + margin) <= limit)) return true;
  return false;
}

void World::Impl::checkFinite(StepStats& stats) const {
  const int n = numClumps();
  int bad = n;
  for (int c = 0; c < n; ++c) {
    const double sum = pos[c].sum() + vel[c].sum() + ang_mom[c].sum() + orient[c].coeffs().sum();
    if (!std::isfinite(sum)) {
      bad = c;
      break;
    }
  }
  if (bad < n) {
    stats.non_finite = true;
    stats.bad_clump = bad;
  }
}

}  // namespace clumpkit::dem
