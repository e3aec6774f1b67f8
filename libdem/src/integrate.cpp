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
  const double ax = std::abs(x);
  if (ax < 1e-4) {
    // The usual case (|omega| dt < 2e-4): two terms for the sine, three for the cosine, first omitted below
    // 1e-18 relative. The shorter chain matters because the five rotations of a step depend on one another.
    const double x2 = x * x;
    s = x + x * x2 * (-1.0 / 6.0);
    c = 1.0 + x2 * (-0.5 + x2 * (1.0 / 24.0));
  } else if (ax < 0.03) {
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

/// Rotor (world_impl.hpp) holds a quaternion as plain scalars. The drift and the placement of member spheres
/// form one dependent chain per clump; Eigen's mix of scalar and packed stores of small vectors on the stack
/// made that chain wait on failed store-to-load forwarding (perf put a third of the drift's samples on one
/// such load), so this path stays in scalars from the loads of a clump's state to the stores of its new
/// state.
inline Rotor rotorOf(const Quat& q) { return {q.w(), q.x(), q.y(), q.z()}; }

/// The rotation matrix of a unit quaternion, rows m[i].
struct Rotation {
  double m[3][3];
  explicit Rotation(const Rotor& q) {
    const double w = q.w, x = q.x, y = q.y, z = q.z;
    m[0][0] = 1.0 - 2.0 * (y * y + z * z);
    m[0][1] = 2.0 * (x * y - w * z);
    m[0][2] = 2.0 * (x * z + w * y);
    m[1][0] = 2.0 * (x * y + w * z);
    m[1][1] = 1.0 - 2.0 * (x * x + z * z);
    m[1][2] = 2.0 * (y * z - w * x);
    m[2][0] = 2.0 * (x * z - w * y);
    m[2][1] = 2.0 * (y * z + w * x);
    m[2][2] = 1.0 - 2.0 * (x * x + y * y);
  }
  /// R v (body to world).
  void apply(double a, double b, double c, double out[3]) const {
    for (int i = 0; i < 3; ++i) out[i] = m[i][0] * a + m[i][1] * b + m[i][2] * c;
  }
  /// R^T v (world to body).
  void applyTransposed(double a, double b, double c, double out[3]) const {
    for (int i = 0; i < 3; ++i) out[i] = m[0][i] * a + m[1][i] * b + m[2][i] * c;
  }
};

/// Rotates the body by phi about its principal axis k: q <- q (cos phi/2, sin phi/2 e_k), and the body
/// components l of the (fixed) world angular momentum rotate by -phi.
template <int k>
inline void rotateAboutBodyAxis(double phi, double q[4], double l[3]) {
  double c, s;
  halfAngle(phi, c, s);
  constexpr int i = (k + 1) % 3, j = (k + 2) % 3;
  // q * (c, s e_k) written out: the general product's other terms are exact zeros, so this gives the same
  // bits at half the multiplications.
  const double qw = q[0], vk = q[1 + k], vi = q[1 + i], vj = q[1 + j];
  q[0] = qw * c - vk * s;
  q[1 + k] = qw * s + vk * c;
  q[1 + i] = vi * c + vj * s;
  q[1 + j] = vj * c - vi * s;
  const double cp = c * c - s * s, sp = 2.0 * s * c;
  const double li = l[i], lj = l[j];
  l[i] = cp * li + sp * lj;
  l[j] = -sp * li + cp * lj;
}

/// Free rotation over h by the splitting 3-2-1-2-3 for world angular momentum (lx, ly, lz) and inverse
/// principal moments inv; returns the sum of the sub-step angles.
inline double splitFreeRotation(Rotor& rotor, double lx, double ly, double lz, const Vec3& inv, double h) {
  double q[4] = {rotor.w, rotor.x, rotor.y, rotor.z};
  double l[3];  // body frame
  Rotation(rotor).applyTransposed(lx, ly, lz, l);
  const double i0 = inv.x(), i1 = inv.y(), i2 = inv.z();
  const double p3 = 0.5 * h * l[2] * i2;
  rotateAboutBodyAxis<2>(p3, q, l);
  const double p2 = 0.5 * h * l[1] * i1;
  rotateAboutBodyAxis<1>(p2, q, l);
  const double p1 = h * l[0] * i0;
  rotateAboutBodyAxis<0>(p1, q, l);
  const double p2b = 0.5 * h * l[1] * i1;
  rotateAboutBodyAxis<1>(p2b, q, l);
  const double p3b = 0.5 * h * l[2] * i2;
  rotateAboutBodyAxis<2>(p3b, q, l);
  rotor = {q[0], q[1], q[2], q[3]};
  return std::abs(p3) + std::abs(p2) + std::abs(p1) + std::abs(p2b) + std::abs(p3b);
}

/// Rotation of the rotor by the world angular velocity (wx, wy, wz) over dt (left multiplication); returns
/// the angle.
inline double rotateWorld(Rotor& q, double wx, double wy, double wz, double dt) {
  const double w = std::sqrt(wx * wx + wy * wy + wz * wz);
  const double phi = w * dt;
  if (!(phi > 0.0)) return 0.0;
  double cw, sw;
  halfAngle(phi, cw, sw);
  const double k = sw / w;
  const double px = k * wx, py = k * wy, pz = k * wz;  // (cw, p) * q
  q = {cw * q.w - px * q.x - py * q.y - pz * q.z, cw * q.x + px * q.w + py * q.z - pz * q.y,
       cw * q.y - px * q.z + py * q.w + pz * q.x, cw * q.z + px * q.y - py * q.x + pz * q.w};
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

Rotor World::Impl::driftClump(int c) {
  const double h = dt;
  pos[c] += h * vel[c];
  Rotor q = rotorOf(orient[c]);
  const Vec3& inv = inv_moments[c];
  const double lx = ang_mom[c].x(), ly = ang_mom[c].y(), lz = ang_mom[c].z();
  double angle = 0.0;
  if (isotropic[c]) {
    angle = rotateWorld(q, inv(0) * lx, inv(0) * ly, inv(0) * lz, h);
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
      angle = rotateWorld(q, inv(a) * lx, inv(a) * ly, inv(a) * lz, h);
    } else if (lx * lx + ly * ly + lz * lz > 0.0) {
      angle = splitFreeRotation(q, lx, ly, lz, inv, h);
    }
  }
  const double k = 1.0 / std::sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
  q = {k * q.w, k * q.x, k * q.y, k * q.z};
  orient[c] = Quat(q.w, q.x, q.y, q.z);
  ref_angle[c] += angle;
  return q;
}

void World::Impl::placeMembers(int c) { placeMembers(c, rotorOf(orient[c])); }

void World::Impl::placeMembers(int c, const Rotor& q) {
  const Rotation rot(q);
  double l_body[3], w[3];
  rot.applyTransposed(ang_mom[c].x(), ang_mom[c].y(), ang_mom[c].z(), l_body);
  const Vec3& inv = inv_moments[c];
  rot.apply(inv.x() * l_body[0], inv.y() * l_body[1], inv.z() * l_body[2], w);
  omega[c] = Vec3(w[0], w[1], w[2]);
  const ShapeData& shape = shapes[static_cast<size_t>(clump_shape[c])];
  const double x = pos[c].x(), y = pos[c].y(), z = pos[c].z();
  const int first = clump_first[c];
  const Vec3* body = shape_body.data() + shape.first;
  for (int k = 0; k < shape.count; ++k) {
    double off[3];
    rot.apply(body[k].x(), body[k].y(), body[k].z(), off);
    sph_pos[first + k] = Vec3(x + off[0], y + off[1], z + off[2]);
  }
}

void World::Impl::kickDriftPlace() {
  const double half = 0.5 * dt;
  clumps_past_skin = parallelCount(numClumps(), threads, [&](int c) {
    kickClump(c, half);
    placeMembers(c, driftClump(c));
    return movedPastSkin(c);
  });
  moveWalls();
}

void World::Impl::updateSpheres() {
  parallelFor(numClumps(), threads, [&](int c) { placeMembers(c); });
}

bool World::Impl::movedPastSkin(int c) const {
  const double bound =
      (pos[c] - ref_pos[c]).norm() + ref_angle[c] * shapes[static_cast<size_t>(clump_shape[c])].max_offset;
  return !(bound <= 0.5 * skin);  // also catches NaN
}

bool World::Impl::needsRebuild() const {
  if (dirty) return true;
  if (clumps_past_skin > 0) return true;
  if (clumps_past_skin < 0) {
    const int n = numClumps();
    for (int c = 0; c < n; ++c)
      if (movedPastSkin(c)) return true;
  }
  const double limit = 0.5 * skin;
  const Vec3 margin = Vec3::Constant(max_radius + skin);
  for (int w = 0; w < static_cast<int>(walls.size()); ++w)
    if (!(wallMoveBound(w, box_lo - margin, box_hi + margin) <= limit)) return true;
  return false;
}

bool World::Impl::finiteState(int c) const {
  return std::isfinite(pos[c].sum() + vel[c].sum() + ang_mom[c].sum() + orient[c].coeffs().sum());
}

void World::Impl::checkFinite(StepStats& stats) const {
  const int n = numClumps();
  if (nonfinite_clumps == 0) return;
  int bad = n;
  for (int c = 0; c < n; ++c)
    if (!finiteState(c)) {
      bad = c;
      break;
    }
  if (bad < n) {
    stats.non_finite = true;
    stats.bad_clump = bad;
  }
}

}  // namespace clumpkit::dem
