// SPDX-License-Identifier: BSD-3-Clause
// Contact laws as small structs; the pair kernels are templated on them so a scene pays only for the
// features it turns on.
#pragma once

#include <algorithm>
#include <cmath>

#include "world_impl.hpp"

namespace clumpkit::dem {

/// Linear spring-dashpot: constant k_n, k_t; c = 2 zeta sqrt(m* k). The constant part 2 zeta sqrt(k) is
/// kept per material pair, so a contact takes one square root (of m*) for both dashpots.
struct LinearLaw {
  static void stiffness(const PairParams& p, double /*reff*/, double /*overlap*/, double& kn, double& kt) {
    kn = p.kn;
    kt = p.kt;
  }
  static void setDampingConstants(PairParams& p) {
    p.damping_n = 2.0 * p.zeta * std::sqrt(p.kn);
    p.damping_t = 2.0 * p.zeta * std::sqrt(std::max(p.kt, 0.0));
  }
  static void damping(const PairParams& p, double /*kn*/, double sqrt_meff, double& cn, double& ct) {
    cn = p.damping_n * sqrt_meff;
    ct = p.damping_t * sqrt_meff;
  }
  /// Elastic energy of the normal spring at this overlap.
  static double normalEnergy(double kn, double overlap) { return 0.5 * kn * overlap * overlap; }
  /// Energy of a tangential spring dropped when the contact opens.
  static double releasedShear(const PairParams& p, const Vec3& shear) {
    return 0.5 * p.kt * shear.squaredNorm();
  }
};

/// Hertz-Mindlin (no-slip Mindlin tangential stiffness), LIGGGHTS form:
/// k_n = 4/3 E* sqrt(R* d), k_t = 8 G* sqrt(R* d), c = 2 sqrt(5/6) zeta sqrt(S m*), S_n = 2 E* sqrt(R* d).
struct HertzLaw {
  static void stiffness(const PairParams& p, double reff, double overlap, double& kn, double& kt) {
    const double a = std::sqrt(reff * overlap);
    kn = 4.0 / 3.0 * p.e_star * a;
    kt = 8.0 * p.g_star * a;
  }
  /// k_t / k_n = 6 G* / E* is fixed per material pair, so one square root of k_n serves both dashpots.
  static void setDampingConstants(PairParams& p) {
    p.damping_n = 2.0 * 0.9128709291752769 * p.zeta * std::sqrt(1.5);
    p.damping_t = 2.0 * 0.9128709291752769 * p.zeta * std::sqrt(6.0 * p.g_star / p.e_star);
  }
  static void damping(const PairParams& p, double kn, double sqrt_meff, double& cn, double& ct) {
    const double base = std::sqrt(kn) * sqrt_meff;
    cn = p.damping_n * base;
    ct = p.damping_t * base;
  }
  static double normalEnergy(double kn, double overlap) { return 0.4 * kn * overlap * overlap; }
  /// k_t vanishes with the overlap, so an opening contact holds no tangential energy.
  static double releasedShear(const PairParams&, const Vec3&) { return 0.0; }
};

}  // namespace clumpkit::dem
