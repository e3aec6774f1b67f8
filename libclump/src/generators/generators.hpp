// SPDX-License-Identifier: GPL-3.0-or-later
// Private: the generators behind generate(). Each one is a SphereSource that makes a clump of a requested
// size; generate() searches the size that meets the user's targets.
#pragma once

#include "clumpkit/clump/generate.hpp"

#include "signed_distance.hpp"

#include <algorithm>
#include <memory>
#include <utility>

namespace clumpkit::clump::detail {

struct GeneratorInput {
  const MassProperties& mass;
  const GenerateOptions& options;
  const LocalMesh& local;     ///< the mesh about its vertex mean; every sphere below is in these coordinates
  const SignedDistance& sdf;  ///< exact distance oracle on `local`
  int threads = 1;
};

class SphereSource {
 public:
  virtual ~SphereSource() = default;
  /// The most spheres this source can make (the cap, or fewer when the method runs out).
  virtual int maxCount() = 0;
  /// A clump of n spheres (fewer only if n > maxCount()), in local coordinates. Deterministic.
  virtual Spheres make(int n) = 0;
  /// A cheap internal IoU estimate for make(n) without measure(), or a negative value when there is none.
  virtual double estimateIou(int /*n*/) { return -1.0; }
  /// The smallest n whose cheap pre-optimisation estimate reaches `iou`, or 0 when there is no estimate.
  virtual int firstCountReaching(double /*iou*/) { return 0; }
};

std::unique_ptr<SphereSource> makeCoverSource(const GeneratorInput& input, int cap);
std::unique_ptr<SphereSource> makeEdtSource(const GeneratorInput& input, int cap);
std::unique_ptr<SphereSource> makeFerellecSource(const GeneratorInput& input, int cap);
std::unique_ptr<SphereSource> makeFavierSource(const GeneratorInput& input, int cap);

/// Serves prefixes of one precomputed sequence (EDT, Ferellec: their sphere n never depends on the cap).
class SequenceSource : public SphereSource {
 public:
  explicit SequenceSource(Spheres sequence) : sequence_(std::move(sequence)) {}
  int maxCount() override { return static_cast<int>(sequence_.size()); }
  Spheres make(int n) override {
    n = std::max(0, std::min(n, maxCount()));
    return Spheres(sequence_.begin(), sequence_.begin() + n);
  }

 private:
  Spheres sequence_;
};

}  // namespace clumpkit::clump::detail
