// SPDX-License-Identifier: GPL-3.0-or-later
// Favier et al. (1999): spheres centred on the long principal axis, each as large as the exact distance to
// the surface allows. Meant for elongated grains; on compact ones it stops at a poor fit and says so.
#include "generators.hpp"

#include <algorithm>

namespace clumpkit::clump::detail {

namespace {

class FavierSource : public SphereSource {
 public:
  FavierSource(const GeneratorInput& input, int cap) : input_(input), cap_(cap) {
    axis_ = input.mass.principal_axes.col(0);  // smallest moment: the long axis
    centroid_ = input.mass.centroid - input.local.origin;
    t_min_ = INFINITY;
    t_max_ = -INFINITY;
    for (Eigen::Index i = 0; i < input.local.V.rows(); ++i) {
      const double t = (input.local.V.row(i).transpose() - centroid_).dot(axis_);
      t_min_ = std::min(t_min_, t);
      t_max_ = std::max(t_max_, t);
    }
  }
  int maxCount() override { return cap_; }
  Spheres make(int n) override {
    Spheres out;
    n = std::max(1, std::min(n, cap_));
    for (int k = 0; k < n; ++k) {
      const double t = t_min_ + (k + 0.5) * (t_max_ - t_min_) / n;
      const Eigen::Vector3d c = centroid_ + t * axis_;
      const double r = input_.sdf.signedDistance(c);
      if (r > 0 && r >= input_.options.min_radius) out.push_back({c, r});
    }
    return out;
  }

 private:
  const GeneratorInput& input_;
  int cap_;
  Eigen::Vector3d axis_, centroid_;
  double t_min_, t_max_;
};

}  // namespace

std::unique_ptr<SphereSource> makeFavierSource(const GeneratorInput& input, int cap) {
  return std::make_unique<FavierSource>(input, cap);
}

}  // namespace clumpkit::clump::detail
