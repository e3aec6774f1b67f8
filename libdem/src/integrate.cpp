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
#include <type_traits>

#include "world_impl.hpp"

namespace clumpkit::dem {
namespace {

// cos(x), sin(x) for the half angle x of a sub-rotation. The usual case (|omega| dt < 2e-4): two terms for
// the sine, three for the cosine, first omitted below 1e-18 relative. The shorter chain matters because
// the five rotations of a step depend on one another.
inline void shortSeries(double x, double& c, double& s) {
  const double x2 = x * x;
  s = x + x * x2 * (-1.0 / 6.0);
  c = 1.0 + x2 * (-0.5 + x2 * (1.0 / 24.0));
}
// The same for |x| < 0.03: the first omitted terms are below 2e-18 relative.
inline void longSeries(double x, double& c, double& s) {
  constexpr double s3 = -1.0 / 6.0, s5 = 1.0 / 120.0, s7 = -1.0 / 5040.0;
  constexpr double c2 = -0.5, c4 = 1.0 / 24.0, c6 = -1.0 / 720.0, c8 = 1.0 / 40320.0;
  const double x2 = x * x;
  s = x + x * x2 * (s3 + x2 * (s5 + x2 * s7));
  c = 1.0 + x2 * (c2 + x2 * (c4 + x2 * (c6 + x2 * c8)));
}

/// cos(phi/2), sin(phi/2); series for the small angles of a time step, exact to round-off. Horner form
/// with the coefficients as constants: a chain of divisions here was ~30% of a dense-bed step (5 calls per
/// clump per step).
inline void halfAngle(double phi, double& c, double& s) {
  const double x = 0.5 * phi;
  const double ax = std::abs(x);
  if (ax < 1e-4) {
    shortSeries(x, c, s);
  } else if (ax < 0.03) {
    longSeries(x, c, s);
  } else {
    s = std::sin(x);
    c = std::cos(x);
  }
}

/// halfAngle for N clumps side by side. When every angle is in series range both series are formed and
/// one is picked per lane, with no branch in the lane loop: the bits are those of halfAngle.
template <int N>
inline void halfAngles(const double (&phi)[N], double (&c)[N], double (&s)[N]) {
  bool series = true;
  for (int a = 0; a < N; ++a) series &= std::abs(0.5 * phi[a]) < 0.03;
  if (N == 1 || !series) {
    for (int a = 0; a < N; ++a) halfAngle(phi[a], c[a], s[a]);
    return;
  }
  for (int a = 0; a < N; ++a) {
    const double x = 0.5 * phi[a];
    double cs, ss, cl, sl;
    shortSeries(x, cs, ss);
    longSeries(x, cl, sl);
    const bool small = std::abs(x) < 1e-4;
    c[a] = small ? cs : cl;
    s[a] = small ? ss : sl;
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

/// N clumps' orientations and body-frame angular momenta, lane a of each array being clump a.
template <int N>
struct FreeRotors {
  double q[4][N];  ///< w, x, y, z
  double l[3][N];  ///< body components of the world angular momentum
};

/// Rotates each body by phi about its principal axis k: q <- q (cos phi/2, sin phi/2 e_k), and the body
/// components l of the (fixed) world angular momentum rotate by -phi.
template <int k, int N>
inline void rotateAboutBodyAxis(const double (&phi)[N], FreeRotors<N>& r) {
  double c[N], s[N];
  halfAngles<N>(phi, c, s);
  constexpr int i = (k + 1) % 3, j = (k + 2) % 3;
  for (int a = 0; a < N; ++a) {
    // q * (c, s e_k) written out: the general product's other terms are exact zeros, so this gives the
    // same bits at half the multiplications.
    const double qw = r.q[0][a], vk = r.q[1 + k][a], vi = r.q[1 + i][a], vj = r.q[1 + j][a];
    r.q[0][a] = qw * c[a] - vk * s[a];
    r.q[1 + k][a] = qw * s[a] + vk * c[a];
    r.q[1 + i][a] = vi * c[a] + vj * s[a];
    r.q[1 + j][a] = vj * c[a] - vi * s[a];
    const double cp = c[a] * c[a] - s[a] * s[a], sp = 2.0 * s[a] * c[a];
    const double li = r.l[i][a], lj = r.l[j][a];
    r.l[i][a] = cp * li + sp * lj;
    r.l[j][a] = -sp * li + cp * lj;
  }
}

/// Free rotation over h by the splitting 3-2-1-2-3, for N clumps at once (inv: inverse principal moments
/// per lane); adds the sum of each clump's sub-step angles to angle. The five sub-rotations of one clump
/// form a chain of dependent multiplications; N independent chains side by side keep the core busy
/// while each waits (the drift was latency-bound, ~18 % of a dense-bed step, one clump at a time).
template <int N>
inline void splitFreeRotation(FreeRotors<N>& r, const double (&inv)[3][N], double h, double (&angle)[N]) {
  double p[N];
  auto sub = [&](auto axis, double fraction) {
    constexpr int k = decltype(axis)::value;
    for (int a = 0; a < N; ++a) p[a] = fraction * h * r.l[k][a] * inv[k][a];
    rotateAboutBodyAxis<k, N>(p, r);
    for (int a = 0; a < N; ++a) angle[a] += std::abs(p[a]);
  };
  using X = std::integral_constant<int, 0>;
  using Y = std::integral_constant<int, 1>;
  using Z = std::integral_constant<int, 2>;
  sub(Z{}, 0.5);
  sub(Y{}, 0.5);
  sub(X{}, 1.0);
  sub(Y{}, 0.5);
  sub(Z{}, 0.5);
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

namespace {

/// Normalises q, stores it as clump c's orientation and adds angle to its rotation bound.
inline Rotor storeOrientation(World::Impl& m, int c, Rotor q, double angle) {
  const double k = 1.0 / std::sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
  q = {k * q.w, k * q.x, k * q.y, k * q.z};
  m.orient[static_cast<size_t>(c)] = Quat(q.w, q.x, q.y, q.z);
  m.ref_angle[static_cast<size_t>(c)] += angle;
  return q;
}

/// Drift of clumps idx[0] .. idx[N - 1] by the splitting, side by side; out receives the orientations.
template <int N>
inline void driftSplit(World::Impl& m, const int* idx, Rotor* out) {
  const double h = m.dt;
  FreeRotors<N> r;
  double inv[3][N];
  double angle[N] = {};
  for (int a = 0; a < N; ++a) {
    const auto c = static_cast<size_t>(idx[a]);
    const Rotor q = rotorOf(m.orient[c]);
    r.q[0][a] = q.w;
    r.q[1][a] = q.x;
    r.q[2][a] = q.y;
    r.q[3][a] = q.z;
    double l[3];
    Rotation(q).applyTransposed(m.ang_mom[c].x(), m.ang_mom[c].y(), m.ang_mom[c].z(), l);
    for (int k = 0; k < 3; ++k) {
      r.l[k][a] = l[k];
      inv[k][a] = m.inv_moments[c](k);
    }
  }
  splitFreeRotation<N>(r, inv, h, angle);
  for (int a = 0; a < N; ++a) {
    const int c = idx[a];
    m.pos[static_cast<size_t>(c)] += h * m.vel[static_cast<size_t>(c)];
    out[a] = storeOrientation(m, c, {r.q[0][a], r.q[1][a], r.q[2][a], r.q[3][a]}, angle[a]);
  }
}

}  // namespace

bool World::Impl::splitsFreeRotation(int c) const {
  return rigid_axis[c] < 0 && ang_mom[c].squaredNorm() > 0.0;
}

Rotor World::Impl::driftClump(int c) {
  if (splitsFreeRotation(c)) {
    Rotor q;
    driftSplit<1>(*this, &c, &q);
    return q;
  }
  pos[c] += dt * vel[c];
  Rotor q = rotorOf(orient[c]);
  const int axis = rigid_axis[c];
  double angle = 0.0;
  if (axis >= 0) {
    const double k = inv_moments[c](axis);
    angle = rotateWorld(q, k * ang_mom[c].x(), k * ang_mom[c].y(), k * ang_mom[c].z(), dt);
  }
  return storeOrientation(*this, c, q, angle);
}

void World::Impl::placeMembers(int c) { placeMembers(c, rotorOf(orient[c])); }

void World::Impl::placeMembers(int c, const Rotor& q) {
  const Rotation rot(q);
  double l_body[3], w[3];
  rot.applyTransposed(ang_mom[c].x(), ang_mom[c].y(), ang_mom[c].z(), l_body);
  const Vec3& inv = inv_moments[c];
  rot.apply(inv.x() * l_body[0], inv.y() * l_body[1], inv.z() * l_body[2], w);
  omega[c] = Vec3(w[0], w[1], w[2]);
  const double x = pos[c].x(), y = pos[c].y(), z = pos[c].z();
  const int first = clump_first[c];
  const int count = clumpSphereEnd(c) - first;
  const Vec3* body = shape_body.data() + clump_body[c];
  for (int k = 0; k < count; ++k) {
    double off[3];
    rot.apply(body[k].x(), body[k].y(), body[k].z(), off);
    sph_pos[first + k] = Vec3(x + off[0], y + off[1], z + off[2]);
  }
}

void World::Impl::kickDriftPlace() {
  clumps_past_skin = split.run(numUnits(), threads, [&](UnitSpan units) { return kickDriftUnits(units); });
  moveWalls();
}

// Clumps that need the splitting are gathered into lanes within each unit, not taken four in a row: while a
// scene starts moving, spinning and still clumps mix in every stretch of memory that follows space (the
// storage order), and four-in-a-row lanes then fell back to one clump at a time (measured 5 % of a falling
// step). The clumps of a unit are walked in the span's direction (UnitSpan says why), so which clumps share
// a lane group, and which are left over, depends on the thread that walks the unit; the bits do not: each
// clump's update is its own, and halfAngles and the single-clump path give a clump the same bits (no fused
// multiply-adds: the build sets no -march).
int World::Impl::kickDriftUnits(UnitSpan units) {
  const double half = 0.5 * dt;
  constexpr int N = kDriftLanes;
  int past = 0;
  for (int k = 0; k < units.size(); ++k) {
    const int u = units[k];
    const int c0 = unitFirstClump(u), c1 = unitFirstClump(u + 1);
    Rotor q[kClumpUnit];
    int lane[kClumpUnit];
    int lanes = 0;
    for (int i = 0; i < c1 - c0; ++i) {
      const int c = units.walk(c0, c1, i);
      kickClump(c, half);
      if (splitsFreeRotation(c)) lane[lanes++] = c;
    }
    bool drifted[kClumpUnit] = {};
    Rotor lane_q[N];
    for (int a = 0; a + N <= lanes; a += N) {
      driftSplit<N>(*this, lane + a, lane_q);
      for (int k = 0; k < N; ++k) {
        q[lane[a + k] - c0] = lane_q[k];
        drifted[lane[a + k] - c0] = true;
      }
    }
    for (int i = 0; i < c1 - c0; ++i) {  // the rest, and a lane's leftover clumps
      const int c = units.walk(c0, c1, i);
      if (!drifted[c - c0]) q[c - c0] = driftClump(c);
    }
    for (int i = 0; i < c1 - c0; ++i) {
      const int c = units.walk(c0, c1, i);
      placeMembers(c, q[c - c0]);
      past += movedPastSkin(c) ? 1 : 0;
    }
  }
  return past;
}

void World::Impl::updateSpheres() {
  parallelFor(numClumps(), threads, [&](int c) { placeMembers(c); });
}

World::Impl::RebuildCause World::Impl::rebuildCause(int past_skin) const {
  if (dirty) return RebuildCause::Forced;
  if (past_skin > 0) return RebuildCause::Clumps;
  if (past_skin < 0) {
    const int n = numClumps();
    for (int c = 0; c < n; ++c)
      if (movedPastSkin(c)) return RebuildCause::Clumps;
  }
  if (skinShrinkPays()) return RebuildCause::Skin;
  const double limit = 0.5 * skin;
  const Vec3 margin = Vec3::Constant(max_radius + skin);
  for (int w = 0; w < static_cast<int>(walls.size()); ++w)
    if (!(wallMoveBound(w, box_lo - margin, box_hi + margin) <= limit)) return RebuildCause::Walls;
  return RebuildCause::None;
}

void World::Impl::countRebuild(RebuildCause cause) {
  ++times.rebuilds;
  switch (cause) {
    case RebuildCause::Clumps:
      ++times.rebuilds_for_clumps;
      break;
    case RebuildCause::Walls:
      ++times.rebuilds_for_walls;
      break;
    case RebuildCause::Skin:
      ++times.rebuilds_for_skin;
      break;
    case RebuildCause::Forced:
    case RebuildCause::None:
      ++times.rebuilds_forced;
      break;
  }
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
