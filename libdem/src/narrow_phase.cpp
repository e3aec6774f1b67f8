// SPDX-License-Identifier: BSD-3-Clause
// Narrow phase and contact forces over the Verlet lists, then the per-clump force sums.
//
// The pair loop runs clump by clump over the pairs each clump's spheres own and its wall pairs, and sums
// their forces on that clump as it goes (into force[] and torque[]); each pair also writes a record of what
// it puts on its partner clump, which the force sums (reduceClump) add in pair order after a barrier. So a
// clump's own pairs are read once per step, not written and read back, and no atomics are needed. Work is
// split in units of kClumpUnit clumps, and the unit totals (energy dissipated, contact count, overlap) are
// combined in unit order: every sum is formed in the same order for any thread count, and the trajectory
// is bit-identical on 1 and 2 threads.
#include <algorithm>
#include <cmath>

#include "contact_models.hpp"
#include "wall_geometry.hpp"
#include "world_impl.hpp"

namespace clumpkit::dem {
namespace {

// GCC kept resolve() and carryShear() out of line in the damped kernel (perf). Inlined by force, their
// operations that do not wait on the contact normal (1 / |shear|^2 in restoreLength) can start early.
#if defined(__GNUC__)
#define CLUMPKIT_PAIR_INLINE inline __attribute__((always_inline))
#else
#define CLUMPKIT_PAIR_INLINE inline
#endif

struct Contact {
  Vec3 f;        ///< force on the first body
  Vec3 rolling;  ///< rolling torque on the first body
};

/// Scales v, whose squared length was len2 and is now new2, back to its old length. Within a step the
/// length changes by a few parts in 1e8, so the inverse square root is a short series in the relative
/// change e = new2 / len2 - 1 (first omitted term 35/128 e^4, below 3e-17 for |e| < 1e-4). 1 / len2 is known
/// before the projection that gives new2, so the contact's chain of dependent operations holds no division
/// here; a larger change (a turn of more than about 1e-2 rad in one step) takes the exact, dividing path.
CLUMPKIT_PAIR_INLINE void restoreLength(Vec3& v, double len2, double new2) {
  if (!(new2 > 0.0)) return;
  const double e = (new2 - len2) * (1.0 / len2);
  v *= std::abs(e) < 1e-4 ? 1.0 + e * (-0.5 + e * (0.375 + e * -0.3125)) : std::sqrt(len2 / new2);
}

/// Projects v onto the plane normal to n, keeping its length.
CLUMPKIT_PAIR_INLINE void projectKeepingLength(Vec3& v, const Vec3& n) {
  const double len2 = v.squaredNorm();
  if (!(len2 > 0.0)) return;
  v -= v.dot(n) * n;
  restoreLength(v, len2, v.squaredNorm());
}

/// Carries a shear vector (friction spring, or a lasting bond) into the new tangent plane, keeping its
/// length (Luding 2008), and turns it with the pair's mean spin about the normal.
CLUMPKIT_PAIR_INLINE void carryShear(Vec3& v, const Vec3& n, const Vec3& wsum, double dt) {
  const double len2 = v.squaredNorm();
  if (!(len2 > 0.0)) return;
  v -= v.dot(n) * n;
  v -= (0.5 * dt * wsum.dot(n)) * n.cross(v);
  restoreLength(v, len2, v.squaredNorm());
}

/// Normal, tangential and rolling law for one contact. n points from body 1 to body 2; vrel is the
/// velocity of body 1 relative to body 2 at the contact point; wrel = w1 - w2, wsum = w1 + w2.
template <class Law, bool kFriction, bool kRolling, bool kDamping>
CLUMPKIT_PAIR_INLINE Contact resolve(const PairParams& pp, double overlap, const Vec3& n, const Vec3& vrel,
                                     const Vec3& wrel, const Vec3& wsum, double reff, double sqrt_meff,
                                     double dt, bool was_active, Vec3* shear, Vec3* roll, BlockTotals& tot) {
  double kn, kt;
  Law::stiffness(pp, reff, overlap, kn, kt);
  const double vn = vrel.dot(n);
  double fn = kn * overlap;
  double cn = 0.0, ct = 0.0;
  if constexpr (kDamping) {
    Law::damping(pp, kn, sqrt_meff, cn, ct);
    fn += cn * vn;
    tot.dissipated_damping += cn * vn * vn * dt;
  }
  Contact out;
  out.f = -fn * n;
  const double fn_pos = std::max(fn, 0.0);
  if constexpr (kFriction) {
    const Vec3 vt = vrel - vn * n;
    Vec3 xi = *shear;
    if (was_active)
      carryShear(xi, n, wsum, dt);
    else
      xi.setZero();
    xi += dt * vt;
    Vec3 ft = -kt * xi;
    if constexpr (kDamping) ft -= ct * vt;
    const double fmax = pp.friction * fn_pos;
    const double ft2 = ft.squaredNorm();
    if (ft2 > fmax * fmax) {
      // Slip: the spring is cut back to carry mu F_n. Friction dissipates the capped force's work over the
      // slip, the part of the trial displacement the spring gives up. (The spring energy it gives up is
      // larger by 0.5 kt |slip|^2: counted as dissipated, that surplus made energy seem to grow in every
      // sliding contact, and stopped undamped beds with the energy-growth check.)
      ft *= fmax / std::sqrt(ft2);
      const Vec3 xi_slip = kt > 0.0 ? Vec3((-1.0 / kt) * ft) : Vec3::Zero();
      tot.dissipated_friction += kt * xi_slip.dot(xi - xi_slip);
      xi = xi_slip;
    } else if constexpr (kDamping) {
      tot.dissipated_damping += ct * vt.squaredNorm() * dt;
    }
    *shear = xi;
    out.f += ft;
  }
  if constexpr (kRolling) {
    // EPSD rolling spring: k_r = 2.25 k_n mu_r^2 R*^2, torque capped at mu_r R* F_n.
    const double kr = 2.25 * kn * pp.rolling * pp.rolling * reff * reff;
    Vec3 m = was_active ? *roll : Vec3::Zero();
    projectKeepingLength(m, n);
    const Vec3 wr = wrel - wrel.dot(n) * n;
    m -= (kr * dt) * wr;
    const double mmax = pp.rolling * reff * fn_pos;
    const double m2 = m.squaredNorm();
    if (m2 > mmax * mmax) {
      const Vec3 capped = m * (mmax / std::sqrt(m2));
      if (kr > 0.0) tot.dissipated_friction += capped.dot(m - capped) / kr;  // as for the slip above
      m = capped;
    }
    *roll = m;
    out.rolling = m;
  } else {
    (void)roll;
    (void)wrel;
  }
  (void)wsum;
  return out;
}

}  // namespace

/// Energy held by the springs of a mastic bond at film compression un, J.
double masticEnergy(const PairParams& pp, const MasticState& st, double un) {
  if (pp.mastic == MasticModel::Linear) {
    double e = 0.5 * pp.mkn * un * un;
    if (pp.mks > 0.0) e += 0.5 * st.fs.squaredNorm() / pp.mks;
    return e;
  }
  if (pp.mastic == MasticModel::Film) return st.un_dashpot;  // the springs' energy, kept by the force
  if (pp.mastic == MasticModel::Burgers) {
    const BurgersCoef &bn = pp.burgers_n, &bs = pp.burgers_s;
    return 0.5 * st.fn * st.fn / bn.km + 0.5 * bn.kk * st.un_kelvin * st.un_kelvin +
           0.5 * st.fs.squaredNorm() / bs.km + 0.5 * bs.kk * st.us_kelvin.squaredNorm();
  }
  return 0.0;
}

namespace {

/// Mastic bond force on the first body for a surface gap `gap` (< pp.mastic_gap; negative when the
/// spheres overlap), advancing the bond state by one step. n, vrel, wsum as in resolve(); reff the pair's
/// effective radius r_i r_j / (r_i + r_j); mshare the smaller of the two clumps' masses divided by the
/// number of its sphere pairs within a film's reach (the film's stability bounds).
CLUMPKIT_PAIR_INLINE Vec3 masticForce(const PairParams& pp, double gap, const Vec3& n, const Vec3& vrel,
                                      const Vec3& wsum, double reff, double mshare, double dt,
                                      MasticState& st, BlockTotals& tot) {
  const double vn = vrel.dot(n);
  const Vec3 vt = vrel - vn * n;
  const double un = pp.mastic_gap - gap;  // film compression
  if (pp.mastic == MasticModel::Film) {
    // The film's normal resistance is a Kelvin-Voigt element: the fines-and-binder matrix as an elastic
    // cushion, k = E_f R*, in parallel with Reynolds squeeze flow between two spheres,
    // c = 6 pi eta R*^2 / (h drainage) (h << R*). A film under a steady load F gives way at the rate the
    // squeeze flow allows and holds at F / k: the matrix keeps its room, which a film that drained without
    // end (a Maxwell element) would not. Below min_gap the film is taken as min_gap thick (the filler keeps
    // the stones from closing it). The film pushes but does not pull: the total normal force is >= 0.
    const double h = std::max(gap, pp.film_min_gap);
    const double eta = pp.film_viscosity;
    // A film as thick as a small stone joins a clump to tens of sphere pairs of tens of neighbours, whose
    // springs and dashpots add up past what the step (chosen for the stone contacts) holds: each pair's
    // are capped at a tenth of the clump's mass share (mshare) per step squared and per step, so that all
    // the films on a clump stay below m / (10 dt^2) and m / (10 dt), with room for the lever of a member
    // sphere away from the centre.
    const double k = std::min(pp.film_modulus * reff, 0.1 * mshare / (dt * dt));
    const double c = std::min(0.1 * mshare / dt, 6.0 * kPi * eta * reff * reff / (h * pp.film_drainage));
    // The fines' remoulding: sheared, the mastic flows out of the compressed film, lambda times the
    // cushion's compression per film thickness of sliding (and in proportion to the drainage), which
    // shortens the cushion's rest length (un_kelvin, the compression flowed away; never more than the
    // compression). A steady load alone does not densify it.
    double flowed = std::min(st.un_kelvin, std::max(0.0, un));
    const double elastic = std::max(0.0, un - flowed);
    const double spring = k * elastic;
    if (pp.film_remoulding > 0.0 && elastic > 0.0) {
      const double before = flowed;
      flowed = std::min(std::max(0.0, un),
                        flowed + pp.film_remoulding * pp.film_drainage * elastic * vt.norm() * dt / h);
      tot.dissipated_mastic += spring * (flowed - before);  // the cushion's force over the flow: plastic work
    }
    st.un_kelvin = flowed;
    const double fn = std::max(0.0, spring + c * vn);  // vn > 0 while the film is squeezed
    tot.dissipated_mastic += (fn - spring) * vn * dt;  // the dashpot's share of the work
    st.fn = fn;
    // Sliding drag (Goldman, Cox and Brenner), capped at a tenth of the clumps' mass share per step:
    // an explicit dashpot overshoots once c dt, summed over every film on a clump, exceeds the mass it
    // moves (for sliding, the clump's mass and turning together: a sphere's is 2/7 of its mass). Where the
    // cap acts the film stops the sliding within some steps, as the overdamped film would.
    const double cs =
        std::min(0.1 * mshare / dt,
                 6.0 * kPi * eta * reff * ((8.0 / 15.0) * std::max(0.0, std::log(reff / h)) + 0.9588));
    tot.dissipated_mastic += cs * vt.squaredNorm() * dt;
    // The fines' internal friction: an incremental shear spring, with history like the stones' friction
    // spring, that slips at film_friction times the film's normal force. It mobilises that force within
    // min_gap of shear (the filler's size), or at half the cushion's stiffness where that is stiffer: a
    // spring as soft as the cushion would hold the whole shear of a gyration elastically, since the
    // cushion's compression is a good part of a thick film.
    const double ks = pp.film_friction > 0.0
                          ? std::min(std::max(0.5 * k, pp.film_friction * st.fn / pp.film_min_gap),
                                     0.1 * mshare / (dt * dt))
                          : 0.0;
    if (pp.film_friction > 0.0) {
      carryShear(st.fs, n, wsum, dt);
      st.fs += (ks * dt) * vt;
      const double limit = pp.film_friction * std::max(0.0, st.fn);
      const double f2 = st.fs.squaredNorm();
      if (f2 > limit * limit) {
        const double f = std::sqrt(f2);
        tot.dissipated_mastic += 0.5 * (f2 - limit * limit) / ks;  // what the spring lets go as it slips
        st.fs *= limit / f;
      }
    }
    st.un_dashpot = 0.5 * spring * elastic + (ks > 0.0 ? 0.5 * st.fs.squaredNorm() / ks : 0.0);
    return -st.fn * n - st.fs - cs * vt;
  }
  carryShear(st.fs, n, wsum, dt);
  if (pp.mastic == MasticModel::Linear) {
    st.fn = pp.mkn * un;
    st.fs += (pp.mks * dt) * vt;
    tot.dissipated_mastic += (pp.mcn * vn * vn + pp.mcs * vt.squaredNorm()) * dt;
    return -(st.fn + pp.mcn * vn) * n - st.fs - pp.mcs * vt;
  }
  // Burger's, normal: the total displacement is known (un), so the element is solved in closed form.
  const BurgersCoef& bn = pp.burgers_n;
  const double f0 = st.fn, uk0 = st.un_kelvin;
  const double f1 = (un - bn.e * uk0 - st.un_dashpot - bn.d * f0) * bn.inv_c;
  const double uk1 = bn.e * uk0 + bn.b0 * f0 + bn.b1 * f1;
  const double dd = bn.h * (f0 + f1);
  double lost = 0.5 * (f0 + f1) * (uk1 - uk0 + dd) - 0.5 * bn.kk * (uk1 * uk1 - uk0 * uk0);
  st.fn = f1;
  st.un_kelvin = uk1;
  st.un_dashpot += dd;
  // Shear: incremental, u' = u + vt dt; the dashpot displacement drops out of F'.
  const BurgersCoef& bs = pp.burgers_s;
  carryShear(st.us_kelvin, n, wsum, dt);
  const Vec3 fs0 = st.fs, usk0 = st.us_kelvin;
  const Vec3 fs1 = ((1.0 / bs.km - bs.d) * fs0 + (1.0 - bs.e) * usk0 + dt * vt) * bs.inv_c;
  const Vec3 usk1 = bs.e * usk0 + bs.b0 * fs0 + bs.b1 * fs1;
  lost += 0.5 * (fs0 + fs1).dot(usk1 - usk0 + bs.h * (fs0 + fs1)) -
          0.5 * bs.kk * (usk1.squaredNorm() - usk0.squaredNorm());
  st.fs = fs1;
  st.us_kelvin = usk1;
  tot.dissipated_mastic += lost;
  return -f1 * n - fs1;
}

/// Clump c's mass over its sphere pairs within a film's reach (at least 1): the film's share of its mass.
inline double filmShare(const World::Impl& m, int c) {
  return m.mass[c] / static_cast<double>(std::max(1, m.film_pairs[c]));
}

template <class Law, bool kFriction, bool kRolling, bool kDamping, bool kMastic>
void contactBlock(World::Impl& m, int c0, int c1, BlockTotals& tot) {
  const double dt = m.dt;
  const Vec3* __restrict pos = m.sph_pos.data();
  const double* __restrict rad = m.sph_rad.data();
  const int* __restrict owner = m.sph_clump.data();
  const int* __restrict pj = m.pair_j.data();
  const int* __restrict pi = m.pair_i.data();
  std::uint8_t* __restrict active = m.pair_active.data();
  PairForce* __restrict rec = m.pair_force.data();
  const int nmat = static_cast<int>(m.materials.size());

  // Ends the stone contact of pair p if it was active. A pair out of force holds a zero record, so the
  // force sums add every pair without a branch.
  auto release = [&](int p, int i, int j) {
    if (!active[p]) return;
    active[p] = 0;
    rec[p] = PairForce{Vec3::Zero(), Vec3::Zero()};
    if constexpr (kFriction) {
      // A spring left at separation (linear law) releases its energy: count it as friction loss.
      const PairParams& pp = m.pair_params[m.clump_material[owner[i]] * nmat + m.clump_material[owner[j]]];
      tot.dissipated_friction += Law::releasedShear(pp, m.pair_shear[p]);
      m.pair_shear[p].setZero();
    }
    if constexpr (kRolling) m.pair_roll[p].setZero();
  };

  for (int ci = c0; ci < c1; ++ci) {
    const int s0 = m.clump_first[ci], s1 = m.clumpSphereEnd(ci);
    // Forces and torques (about ci's centre) of the pairs ci's spheres own and of its wall pairs.
    Vec3 f_own = Vec3::Zero(), t_own = Vec3::Zero();
    for (int p = m.owner_start[s0]; p < m.owner_start[s1]; ++p) {
      const int i = pi[p], j = pj[p];
      const Vec3 d = pos[j] - pos[i];
      const double rsum = rad[i] + rad[j];
      const double dist2 = d.squaredNorm();
      const bool touching = dist2 < rsum * rsum;
      if constexpr (kMastic) {
        const PairParams& pp = m.pair_params[m.clump_material[owner[i]] * nmat + m.clump_material[owner[j]]];
        const double reach = rsum + pp.mastic_gap;
        if (!(dist2 < reach * reach)) {
          release(p, i, j);
          if (m.pair_live[p]) {
            // A breaking bond loses what its springs still held.
            tot.dissipated_mastic +=
                masticEnergy(pp, m.pair_mastic[p], pp.mastic_gap + rsum - std::sqrt(dist2));
            m.pair_mastic[p] = MasticState{};
            m.pair_live[p] = 0;
            rec[p] = PairForce{Vec3::Zero(), Vec3::Zero()};
          }
          continue;
        }
      } else if (!touching) {
        release(p, i, j);
        continue;
      }
      const double dist = std::sqrt(dist2);
      const Vec3 n = dist > 0.0 ? Vec3((1.0 / dist) * d) : Vec3::UnitZ();
      const double overlap = rsum - dist;
      const int cj = owner[j];
      const double li = rad[i] - 0.5 * overlap, lj = rad[j] - 0.5 * overlap;
      // Arms from the clump centres; x_sphere - x_centre recovers the member offset to within round-off.
      const Vec3 ai = (pos[i] - m.pos[ci]) + li * n, aj = (pos[j] - m.pos[cj]) - lj * n;
      const Vec3& wi = m.omega[ci];
      const Vec3& wj = m.omega[cj];
      const Vec3 vrel = m.vel[ci] + wi.cross(ai) - m.vel[cj] - wj.cross(aj);
      const PairParams& pp = m.pair_params[m.clump_material[ci] * nmat + m.clump_material[cj]];
      Contact c;
      if (!kMastic || touching) {
        const double reff = rad[i] * rad[j] / rsum;
        double sqrt_meff = 0.0;
        if constexpr (kDamping) sqrt_meff = std::sqrt(m.mass[ci] * m.mass[cj] / (m.mass[ci] + m.mass[cj]));
        Vec3* shear = nullptr;
        Vec3* roll = nullptr;
        if constexpr (kFriction) shear = &m.pair_shear[p];
        if constexpr (kRolling) roll = &m.pair_roll[p];
        c = resolve<Law, kFriction, kRolling, kDamping>(pp, overlap, n, vrel, wi - wj, wi + wj, reff,
                                                        sqrt_meff, dt, active[p] != 0, shear, roll, tot);
        active[p] = 1;
        ++tot.contacts;
        // Compared by a product: the division is paid only when the largest overlap grows.
        const double rmin = std::min(rad[i], rad[j]);
        if (overlap > tot.max_overlap_ratio * rmin) {
          tot.max_overlap_ratio = overlap / rmin;
          tot.worst_clump = rad[i] <= rad[j] ? ci : cj;
        }
      } else {
        release(p, i, j);
        c.f.setZero();
        c.rolling.setZero();
      }
      if constexpr (kMastic) {
        if (pp.mastic != MasticModel::None) {
          c.f +=
              masticForce(pp, -overlap, n, vrel, wi + wj, rad[i] * rad[j] / rsum,
                          pp.mastic == MasticModel::Film ? std::min(filmShare(m, ci), filmShare(m, cj)) : 0.0,
                          dt, m.pair_mastic[p], tot);
          ++tot.bonds;
        }
        m.pair_live[p] = 1;
      }
      // The partner takes -f at the same contact point, and the opposite rolling torque.
      f_own += c.f;
      t_own += ai.cross(c.f);
      rec[p].force = c.f;
      rec[p].torque = c.f.cross(aj);
      if constexpr (kRolling) {
        t_own += c.rolling;
        rec[p].torque -= c.rolling;
      }
    }

    for (int p = m.wall_start[s0]; p < m.wall_start[s1]; ++p) {
      const int s = m.wpair_s[p];
      const WallState& wall = m.walls[static_cast<size_t>(m.wpair_w[p])];
      double gap;
      Vec3 n;
      wallGap(wall, pos[s], gap, n);
      const double overlap = rad[s] - gap;
      if (!(overlap > 0.0)) {
        if (m.wpair_active[p]) {
          m.wpair_active[p] = 0;
          m.wpair_force[p] = WallForce{Vec3::Zero(), 0.0};
          if constexpr (kFriction) {
            const PairParams& pp = m.pair_params[m.clump_material[owner[s]] * nmat + wall.def.material];
            tot.dissipated_friction += Law::releasedShear(pp, m.wpair_shear[p]);
            m.wpair_shear[p].setZero();
          }
          if constexpr (kRolling) m.wpair_roll[p].setZero();
        }
        continue;
      }
      const int c = ci;
      const double lever = rad[s] - 0.5 * overlap;
      const Vec3 a = (pos[s] - m.pos[c]) + lever * n;
      const Vec3 cp = pos[s] + lever * n;
      const Vec3 vw = wallVelocity(wall, cp);
      const Vec3& w = m.omega[c];
      const Vec3 vrel = m.vel[c] + w.cross(a) - vw;
      const PairParams& pp = m.pair_params[m.clump_material[c] * nmat + wall.def.material];
      double sqrt_meff = 0.0;
      if constexpr (kDamping) sqrt_meff = std::sqrt(m.mass[c]);
      Vec3* shear = nullptr;
      Vec3* roll = nullptr;
      if constexpr (kFriction) shear = &m.wpair_shear[p];
      if constexpr (kRolling) roll = &m.wpair_roll[p];
      const Contact ct = resolve<Law, kFriction, kRolling, kDamping>(
          pp, overlap, n, vrel, w - wall.angular_velocity, w + wall.angular_velocity, rad[s], sqrt_meff, dt,
          m.wpair_active[p] != 0, shear, roll, tot);
      m.wpair_active[p] = 1;
      m.wpair_force[p].force = ct.f;
      m.wpair_force[p].half_overlap = 0.5 * overlap;
      m.wpair_wall_vel[p] = vw;
      f_own += ct.f;
      t_own += a.cross(ct.f);
      if constexpr (kRolling) t_own += ct.rolling;
      ++tot.contacts;
      if (overlap > tot.max_overlap_ratio * rad[s]) {
        tot.max_overlap_ratio = overlap / rad[s];
        tot.worst_clump = c;
      }
    }
    m.force[ci] = f_own;
    m.torque[ci] = t_own;
  }
}

using BlockFn = void (*)(World::Impl&, int, int, BlockTotals&);

template <class Law, bool F, bool R, bool D>
BlockFn pickMastic(bool mastic) {
  return mastic ? &contactBlock<Law, F, R, D, true> : &contactBlock<Law, F, R, D, false>;
}
template <class Law, bool F, bool R>
BlockFn pickDamping(bool damping, bool mastic) {
  return damping ? pickMastic<Law, F, R, true>(mastic) : pickMastic<Law, F, R, false>(mastic);
}
template <class Law, bool F>
BlockFn pickRolling(bool rolling, bool damping, bool mastic) {
  return rolling ? pickDamping<Law, F, true>(damping, mastic) : pickDamping<Law, F, false>(damping, mastic);
}
template <class Law>
BlockFn pickFriction(bool friction, bool rolling, bool damping, bool mastic) {
  return friction ? pickRolling<Law, true>(rolling, damping, mastic)
                  : pickRolling<Law, false>(rolling, damping, mastic);
}

}  // namespace

void World::Impl::startContacts() {
  // The kernel is chosen once per step from what the scene turns on.
  contact_kernel = any_hertz ? pickFriction<HertzLaw>(any_friction, any_rolling, any_damping, any_mastic)
                             : pickFriction<LinearLaw>(any_friction, any_rolling, any_damping, any_mastic);
  // One block of totals per clump unit, combined in block order: the same bits for any split.
  block_totals.assign(static_cast<size_t>(numUnits()), BlockTotals{});
}

// Blocks in the span's direction, the clumps of a block always up: a block's totals are summed in clump
// order, the same bits on any split.
void World::Impl::contactUnits(UnitSpan units) {
  for (int k = 0; k < units.size(); ++k) {
    const int b = units[k];
    BlockTotals local;
    contact_kernel(*this, unitFirstClump(b), unitFirstClump(b + 1), local);
    block_totals[static_cast<size_t>(b)] = local;
  }
}

void World::Impl::countFilmUnits(UnitSpan units) {
  const Vec3* __restrict pos = sph_pos.data();
  const double* __restrict rad = sph_rad.data();
  const int nmat = static_cast<int>(materials.size());
  auto inReach = [&](int i, int j) {
    const PairParams& pp = pair_params[clump_material[sph_clump[i]] * nmat + clump_material[sph_clump[j]]];
    if (pp.mastic != MasticModel::Film) return 0;
    const double reach = rad[i] + rad[j] + pp.mastic_gap;
    return (pos[j] - pos[i]).squaredNorm() < reach * reach ? 1 : 0;
  };
  for (int k = 0; k < units.size(); ++k) {
    const int b = units[k];
    for (int c = unitFirstClump(b); c < unitFirstClump(b + 1); ++c) {
      int n = 0;
      for (int p = owner_start[clump_first[c]]; p < owner_start[clumpSphereEnd(c)]; ++p)
        n += inReach(pair_i[p], pair_j[p]);
      for (int q = adj_start[c]; q < adj_start[c + 1]; ++q) n += inReach(pair_i[adj[q]], pair_j[adj[q]]);
      film_pairs[c] = n;
    }
  }
}

void World::Impl::computeContactForces(StepStats& stats) {
  startContacts();
  if (any_film) {
    split.run(numUnits(), threads, [&](UnitSpan units) {
      countFilmUnits(units);
      return 0;
    });
  }
  split.run(numUnits(), threads, [&](UnitSpan units) {
    contactUnits(units);
    return 0;
  });
  finishContacts(stats);
}

void World::Impl::finishContacts(StepStats& stats) {
  BlockTotals total;
  for (const auto& t : block_totals) {
    total.dissipated_damping += t.dissipated_damping;
    total.dissipated_friction += t.dissipated_friction;
    total.dissipated_mastic += t.dissipated_mastic;
    total.contacts += t.contacts;
    total.bonds += t.bonds;
    if (t.max_overlap_ratio > total.max_overlap_ratio) {
      total.max_overlap_ratio = t.max_overlap_ratio;
      total.worst_clump = t.worst_clump;
    }
  }
  dissipated_damping += total.dissipated_damping;
  dissipated_friction += total.dissipated_friction;
  if (any_mastic) {
    dissipated_damping += total.dissipated_mastic;
    dissipated_mastic += total.dissipated_mastic;
  }
  stats.contacts = total.contacts;
  stats.mastic_bonds = total.bonds;
  stats.max_overlap_ratio = total.max_overlap_ratio;
  stats.bad_clump = total.worst_clump;
}

void World::Impl::reduceClump(int c) {
  // force[c] and torque[c] hold what the contact loop summed for the pairs c's spheres own and its walls,
  // from +0: a -0 component of gravity does not survive the sum, contacts or not.
  Vec3 f = mass[c] * def.gravity + force[c];
  Vec3 t = torque[c];
  if (!ext_force.empty()) {
    f += ext_force[c];
    t += ext_torque[c];
  }
  // Then the pairs where c is the partner, in pair order. Pairs out of force hold zero records
  // (contactBlock): summing them all avoids a mispredicted branch per pair, three of four pairs in a dense
  // bed being out of contact.
  for (int e = adj_start[c]; e < adj_start[c + 1]; ++e) {
    const PairForce& rec = pair_force[adj[e]];
    f -= rec.force;
    t += rec.torque;
  }
  if (any_local_damping) {
    // PFC local damping: each component reduced by alpha |F| against the (half-step) velocity.
    const double alpha = materials[static_cast<size_t>(clump_material[c])].local_damping;
    if (alpha > 0.0) {
      double loss = 0.0;
      for (int k = 0; k < 3; ++k) {
        const double v = vel[c](k), w = omega[c](k);
        const double df = alpha * std::abs(f(k)) * ((v > 0.0) - (v < 0.0));
        const double dm = alpha * std::abs(t(k)) * ((w > 0.0) - (w < 0.0));
        f(k) -= df;
        t(k) -= dm;
        loss += (df * v + dm * w) * dt;
      }
      clump_loss[c] = loss;
    }
  }
  force[c] = f;
  torque[c] = t;
}

void World::Impl::startReduce() {
  if (any_local_damping) clump_loss.assign(static_cast<size_t>(numClumps()), 0.0);
}

int World::Impl::reduceKickUnits(UnitSpan units, double kick_dt) {
  int bad = 0;
  const int c0 = unitFirstClump(units.begin), c1 = unitFirstClump(units.end);
  for (int i = 0; i < c1 - c0; ++i) {
    const int c = units.walk(c0, c1, i);
    reduceClump(c);
    kickClump(c, kick_dt);
    bad += finiteState(c) ? 0 : 1;
  }
  return bad;
}

void World::Impl::reduceForces(double kick_dt) {
  const int nc = numClumps();
  startReduce();
  if (kick_dt > 0.0) {
    nonfinite_clumps =
        split.run(numUnits(), threads, [&](UnitSpan units) { return reduceKickUnits(units, kick_dt); });
  } else {
    parallelFor(nc, threads, [&](int c) { reduceClump(c); });
    nonfinite_clumps = -1;
  }
  finishReduce();
}

void World::Impl::finishReduce() {
  const int nc = numClumps();
  if (any_local_damping)
    for (int c = 0; c < nc; ++c) dissipated_damping += clump_loss[c];

  // Wall totals in wall-pair order.
  for (auto& w : walls) w.force.setZero();
  std::fill(wall_contacts.begin(), wall_contacts.end(), 0);
  std::fill(wall_kn.begin(), wall_kn.end(), 0.0);
  std::fill(wall_spring.begin(), wall_spring.end(), 0.0);
  const int nmat = static_cast<int>(materials.size());
  for (size_t p = 0; p < wpair_s.size(); ++p) {
    if (!wpair_active[p]) continue;
    const int w = wpair_w[p];
    WallState& wall = walls[static_cast<size_t>(w)];
    const Vec3& f = wpair_force[p].force;
    wall.force -= f;
    wall.work += dt * f.dot(wpair_wall_vel[p]);
    ++wall_contacts[static_cast<size_t>(w)];
    const int s = wpair_s[p];
    const PairParams& pp = pair_params[clump_material[sph_clump[s]] * nmat + wall.def.material];
    double kn, kt;
    if (any_hertz)
      HertzLaw::stiffness(pp, sph_rad[s], 2.0 * wpair_force[p].half_overlap, kn, kt);
    else
      LinearLaw::stiffness(pp, sph_rad[s], 0.0, kn, kt);
    wall_kn[static_cast<size_t>(w)] += kn;
    wall_spring[static_cast<size_t>(w)] += kn * 2.0 * wpair_force[p].half_overlap;
  }
  for (size_t w = 0; w < walls.size(); ++w)
    if (wall_contacts[w] > 0) wall_kn[w] /= wall_contacts[w];
}

}  // namespace clumpkit::dem
