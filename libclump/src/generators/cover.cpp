// SPDX-License-Identifier: GPL-3.0-or-later
// The default generator. Three steps, all scored on one fixed evaluation set (the centres of a seeded,
// offset grid over the mesh's bounding box plus a shell outside it, each labelled inside or outside by the
// exact line fill):
//  1. candidates: maximal inscribed balls from the exact distance field (a seeded sample of interior points,
//     each pushed along its closest-point direction until the ball touches the surface a second time, so
//     the centre lands on the medial axis; no voxel bias in the radius);
//  2. greedy cover: repeatedly take the candidate (inscribed, or 10 % larger) that lowers the symmetric
//     difference |mesh xor union| the most;
//  3. for a clump of n spheres: the first n greedy balls, one common radius scale, then coordinate descent on
//     every centre and radius, accepting moves that lower the symmetric difference. Spheres may protrude
//     wherever that fits the solid better, which is what lifts IoU past the inscribed-ball limit.
#include "generators.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <numeric>
#include <queue>

namespace clumpkit::clump::detail {

namespace {

constexpr int kGridCells = 64;     // evaluation cells along the mesh's longest side
constexpr int kSeedPoints = 2500;  // interior points pushed to the medial axis
constexpr double kMarginFraction = 0.12;

class CoverSource : public SphereSource {
 public:
  CoverSource(const GeneratorInput& input, int cap) : in_(input), cap_(cap) {
    buildGrid();
    buildCandidates();
    greedy_count_.assign(inside_.size(), 0);
    open_prefix_ = row_prefix_;
    uncovered_inside_ = interior_;
    covered_outside_ = 0;
    initGreedy();
  }

  int maxCount() override {
    extendGreedy(cap_);
    return static_cast<int>(greedy_.size());
  }

  int firstCountReaching(double iou) override {
    for (int n = 1; n <= cap_; ++n) {
      extendGreedy(n);
      if (static_cast<int>(greedy_.size()) < n) return static_cast<int>(greedy_.size());
      if (greedy_iou_[static_cast<size_t>(n - 1)] >= iou) return n;
    }
    return cap_;
  }

  double estimateIou(int n) override {
    make(n);
    return estimate_[clampCount(n)];
  }

  Spheres make(int n) override {
    n = clampCount(n);
    auto it = made_.find(n);
    if (it != made_.end()) return it->second;
    Spheres spheres(greedy_.begin(), greedy_.begin() + n);
    optimise(&spheres);
    estimate_[n] = currentIou();
    made_[n] = spheres;
    return spheres;
  }

 private:
  // ---- evaluation grid -------------------------------------------------------------------------------
  void buildGrid() {
    const LocalMesh& m = in_.local;
    const Eigen::Vector3d extent = m.high - m.low;
    h_ = extent.maxCoeff() / kGridCells;
    const double margin = kMarginFraction * extent.maxCoeff() + 2 * h_;
    Rng rng(in_.options.seed ^ 0xC0FFEEULL);
    const Eigen::Vector3d jitter(rng.uniform(), rng.uniform(), rng.uniform());
    corner_ = m.low - Eigen::Vector3d::Constant(margin) + h_ * jitter;  // centre of cell (0,0,0)
    for (int a = 0; a < 3; ++a) n_[a] = static_cast<int>(std::ceil((extent[a] + 2 * margin) / h_)) + 1;
    const ZLines lines = rasterizeZ(m, corner_.x(), corner_.y(), h_, n_[0], n_[1]);
    inside_.assign(static_cast<size_t>(n_[0]) * n_[1] * n_[2], 0);
    interior_ = 0;
    for (int j = 0; j < n_[1]; ++j)
      for (int i = 0; i < n_[0]; ++i) {
        const auto& zs = lines.at(i, j);
        for (size_t s = 0; s + 1 < zs.size(); s += 2) {
          const int k0 = std::max(0, static_cast<int>(std::ceil((zs[s] - corner_.z()) / h_)));
          const int k1 = std::min(n_[2] - 1, static_cast<int>(std::floor((zs[s + 1] - corner_.z()) / h_)));
          for (int k = k0; k <= k1; ++k) {
            inside_[index(i, j, k)] = 1;
            ++interior_;
          }
        }
      }
    if (interior_ == 0) throw Error("mesh is too thin for the cover generator's grid (no interior cell)");
    row_prefix_.assign(static_cast<size_t>(n_[0] + 1) * n_[1] * n_[2], 0);
    for (int k = 0; k < n_[2]; ++k)
      for (int j = 0; j < n_[1]; ++j) {
        const size_t row = static_cast<size_t>(k * n_[1] + j) * static_cast<size_t>(n_[0] + 1);
        for (int i = 0; i < n_[0]; ++i)
          row_prefix_[row + static_cast<size_t>(i) + 1] =
              row_prefix_[row + static_cast<size_t>(i)] + (inside_[index(i, j, k)] ? 1 : -1);
      }
    lo_ = corner_ - Eigen::Vector3d::Constant(0.5 * h_);
    hi_ = lo_ + h_ * Eigen::Vector3d(n_[0], n_[1], n_[2]);
  }

  size_t index(int i, int j, int k) const { return static_cast<size_t>((k * n_[1] + j) * n_[0] + i); }
  Eigen::Vector3d cellCentre(int i, int j, int k) const { return corner_ + h_ * Eigen::Vector3d(i, j, k); }

  bool fitsGrid(const Sphere& s) const {
    return (s.center.array() - s.radius > lo_.array()).all() &&
           (s.center.array() + s.radius < hi_.array()).all();
  }

  // Calls f(first cell index, i0, i1) for every x-row span of cells whose centres are strictly inside the
  // ball.
  template <class F>
  void forEachSpan(const Sphere& s, F&& f) const {
    const double r2 = s.radius * s.radius;
    const Eigen::Vector3d g = (s.center - corner_) / h_;
    const double rr = s.radius / h_;
    const int k0 = std::max(0, static_cast<int>(std::ceil(g.z() - rr)));
    const int k1 = std::min(n_[2] - 1, static_cast<int>(std::floor(g.z() + rr)));
    for (int k = k0; k <= k1; ++k) {
      const double dz = corner_.z() + k * h_ - s.center.z();
      const double rem = r2 - dz * dz;
      if (rem <= 0) continue;
      const double ry = std::sqrt(rem) / h_;
      const int j0 = std::max(0, static_cast<int>(std::ceil(g.y() - ry)));
      const int j1 = std::min(n_[1] - 1, static_cast<int>(std::floor(g.y() + ry)));
      for (int j = j0; j <= j1; ++j) {
        const double dy = corner_.y() + j * h_ - s.center.y();
        const double rem2 = rem - dy * dy;
        if (rem2 <= 0) continue;
        const double rx = std::sqrt(rem2) / h_;
        int i0 = std::max(0, static_cast<int>(std::ceil(g.x() - rx)));
        int i1 = std::min(n_[0] - 1, static_cast<int>(std::floor(g.x() + rx)));
        // Guard the rounding at both ends with the exact test.
        while (i0 <= i1 && (cellCentre(i0, j, k) - s.center).squaredNorm() >= r2) ++i0;
        while (i1 >= i0 && (cellCentre(i1, j, k) - s.center).squaredNorm() >= r2) --i1;
        if (i0 <= i1) f(index(0, j, k), i0, i1);
      }
    }
  }

  // Calls f(cell index) for every cell whose centre is strictly inside the ball.
  template <class F>
  void forEachCell(const Sphere& s, F&& f) const {
    forEachSpan(s, [&](size_t base, int i0, int i1) {
      for (int i = i0; i <= i1; ++i) f(base + static_cast<size_t>(i));
    });
  }

  // Sum over the ball's cells of a per-row prefix-summed cell value, in O(r^2) instead of O(r^3).
  long spanSum(const Sphere& s, const std::vector<int>& prefix) const {
    long g = 0;
    forEachSpan(s, [&](size_t base, int i0, int i1) {
      const size_t row = base / static_cast<size_t>(n_[0]) * static_cast<size_t>(n_[0] + 1);
      g += prefix[row + static_cast<size_t>(i1) + 1] - prefix[row + static_cast<size_t>(i0)];
    });
    return g;
  }
  // Gain of a ball on the empty coverage (inside cells minus outside cells).
  long emptyGain(const Sphere& s) const { return spanSum(s, row_prefix_); }

  // ---- candidates ------------------------------------------------------------------------------------
  void buildCandidates() {
    std::vector<size_t> interior_cells;
    interior_cells.reserve(static_cast<size_t>(interior_));
    for (size_t c = 0; c < inside_.size(); ++c)
      if (inside_[c]) interior_cells.push_back(c);
    Rng rng(in_.options.seed);
    const int n_seeds = static_cast<int>(std::min<size_t>(kSeedPoints, interior_cells.size()));
    std::vector<Eigen::Vector3d> seeds(static_cast<size_t>(n_seeds));
    for (int s = 0; s < n_seeds; ++s) {  // partial Fisher-Yates: distinct cells, seeded
      const size_t pick =
          static_cast<size_t>(s) + static_cast<size_t>(rng.uniform() * (interior_cells.size() - s));
      std::swap(interior_cells[static_cast<size_t>(s)], interior_cells[pick]);
      const size_t c = interior_cells[static_cast<size_t>(s)];
      const int i = static_cast<int>(c % n_[0]), j = static_cast<int>((c / n_[0]) % n_[1]),
                k = static_cast<int>(c / (static_cast<size_t>(n_[0]) * n_[1]));
      seeds[static_cast<size_t>(s)] =
          cellCentre(i, j, k) +
          0.4 * h_ * Eigen::Vector3d(rng.uniform() - 0.5, rng.uniform() - 0.5, rng.uniform() - 0.5);
    }
    std::vector<Sphere> medial(seeds.size());
    const double size = (in_.local.high - in_.local.low).maxCoeff();
#pragma omp parallel for schedule(dynamic, 16) num_threads(in_.threads)
    for (int s = 0; s < n_seeds; ++s)
      medial[static_cast<size_t>(s)] = medialBall(seeds[static_cast<size_t>(s)], size);
    const double r_min = std::max(0.75 * h_, in_.options.min_radius);
    // Many seeds reach the same medial ball; keep one per (quarter-cell) centre and radius.
    std::vector<std::array<long, 4>> keys;
    std::vector<size_t> keep;
    for (size_t b = 0; b < medial.size(); ++b) {
      if (!(medial[b].radius >= r_min)) continue;
      const double q = 4.0 / h_;
      keys.push_back({std::lround(medial[b].center.x() * q), std::lround(medial[b].center.y() * q),
                      std::lround(medial[b].center.z() * q), std::lround(medial[b].radius * q)});
      keep.push_back(b);
    }
    std::vector<size_t> by_key(keys.size());
    std::iota(by_key.begin(), by_key.end(), 0);
    std::sort(by_key.begin(), by_key.end(),
              [&](size_t a, size_t b) { return keys[a] < keys[b] || (keys[a] == keys[b] && a < b); });
    std::vector<uint8_t> duplicate(keys.size(), 0);
    for (size_t t = 1; t < by_key.size(); ++t)
      if (keys[by_key[t]] == keys[by_key[t - 1]]) duplicate[by_key[t]] = 1;
    for (size_t t = 0; t < keep.size(); ++t) {
      if (duplicate[t]) continue;
      const Sphere& b = medial[keep[t]];
      candidates_.push_back(b);
      Sphere grown{b.center, 1.1 * b.radius};
      if (fitsGrid(grown)) candidates_.push_back(grown);
    }
    if (candidates_.empty()) throw Error("cover generator found no interior ball larger than its grid cell");
  }

  // Grows the ball tangent at p's closest surface point along the closest-point direction while it stays
  // free of the surface: the balls are nested, so the admissible growth is an interval found by bisection.
  Sphere medialBall(const Eigen::Vector3d& p, double size) const {
    Eigen::Vector3d cp;
    const double d = in_.sdf.distance(p, &cp);
    if (!(d > 0) || !in_.sdf.inside(p)) return {p, 0.0};
    const Eigen::Vector3d u = (p - cp) / d;
    auto admissible = [&](double rho) { return in_.sdf.distance(cp + rho * u) >= rho * (1.0 - 1e-9); };
    double lo = d, hi = 2 * d;
    while (hi < size && admissible(hi)) {
      lo = hi;
      hi *= 2;
    }
    const double tol = 0.15 * h_;
    while (hi - lo > tol) {
      const double mid = 0.5 * (lo + hi);
      (admissible(mid) ? lo : hi) = mid;
    }
    return {cp + lo * u, lo};
  }

  // ---- greedy cover ----------------------------------------------------------------------------------
  // Symmetric-difference gain of adding ball s to the greedy coverage: the greedy re-evaluates stale gains
  // many times per step, so it reads row prefix sums of the still-uncovered cells (open_prefix_), which
  // give the same integer as visiting every cell.
  long gain(const Sphere& s) const { return spanSum(s, open_prefix_); }

  void initGreedy() {
    std::vector<long> g(candidates_.size());
#pragma omp parallel for schedule(dynamic, 16) num_threads(in_.threads)
    for (int c = 0; c < static_cast<int>(candidates_.size()); ++c)
      g[static_cast<size_t>(c)] = emptyGain(candidates_[static_cast<size_t>(c)]);
    for (size_t c = 0; c < candidates_.size(); ++c) heap_.push({g[c], -static_cast<long>(c)});
  }

  void extendGreedy(int n) {
    while (static_cast<int>(greedy_.size()) < n && !greedy_done_) {
      if (heap_.empty()) {
        greedy_done_ = true;
        break;
      }
      auto top = heap_.top();
      heap_.pop();
      const size_t c = static_cast<size_t>(-top.second);
      const long fresh = gain(candidates_[c]);
      if (!heap_.empty() && fresh < heap_.top().first) {  // stale: re-queue with its current gain
        heap_.push({fresh, top.second});
        continue;
      }
      if (fresh <= 0) {
        greedy_done_ = true;
        break;
      }
      // A ball meets each x-row in one span: count it, then refresh that row's prefix from the span on.
      forEachSpan(candidates_[c], [&](size_t base, int i0, int i1) {
        for (int i = i0; i <= i1; ++i) {
          const size_t cell = base + static_cast<size_t>(i);
          if (greedy_count_[cell]++ == 0) {
            if (inside_[cell])
              --uncovered_inside_;
            else
              ++covered_outside_;
          }
        }
        const size_t row = base / static_cast<size_t>(n_[0]) * static_cast<size_t>(n_[0] + 1);
        for (int i = i0; i < n_[0]; ++i) {
          const size_t cell = base + static_cast<size_t>(i);
          const int value = greedy_count_[cell] != 0 ? 0 : (inside_[cell] ? 1 : -1);
          open_prefix_[row + static_cast<size_t>(i) + 1] = open_prefix_[row + static_cast<size_t>(i)] + value;
        }
      });
      greedy_.push_back(candidates_[c]);
      const double inter = static_cast<double>(interior_ - uncovered_inside_);
      greedy_iou_.push_back(inter / static_cast<double>(interior_ + covered_outside_));
    }
  }

  int clampCount(int n) {
    extendGreedy(n);
    return std::max(1, std::min(n, static_cast<int>(greedy_.size())));
  }

  // ---- optimisation ----------------------------------------------------------------------------------
  void resetCoverage(const Spheres& spheres) {
    count_.assign(inside_.size(), 0);
    missed_ = interior_;
    extra_ = 0;
    for (const Sphere& s : spheres) add(s);
  }
  void add(const Sphere& s) {
    forEachCell(s, [&](size_t c) {
      if (count_[c]++ == 0) (inside_[c] ? missed_ : extra_) += inside_[c] ? -1 : 1;
    });
  }
  void remove(const Sphere& s) {
    forEachCell(s, [&](size_t c) {
      if (--count_[c] == 0) (inside_[c] ? missed_ : extra_) += inside_[c] ? 1 : -1;
    });
  }
  long symmetricDifference() const { return missed_ + extra_; }
  double currentIou() const {
    const double inter = static_cast<double>(interior_ - missed_);
    return inter / static_cast<double>(interior_ + extra_);
  }

  // The span [i0, i1] of row (j, k) inside ball s (empty: i0 > i1).
  void rowSpan(const Sphere& s, int j, int k, int* i0, int* i1) const {
    const double dz = corner_.z() + k * h_ - s.center.z(), dy = corner_.y() + j * h_ - s.center.y();
    const double rem = s.radius * s.radius - dz * dz - dy * dy;
    *i0 = 1;
    *i1 = 0;
    if (rem <= 0) return;
    const double gx = (s.center.x() - corner_.x()) / h_, rx = std::sqrt(rem) / h_;
    int a = std::max(0, static_cast<int>(std::ceil(gx - rx)));
    int b = std::min(n_[0] - 1, static_cast<int>(std::floor(gx + rx)));
    const double r2 = s.radius * s.radius;
    while (a <= b && (cellCentre(a, j, k) - s.center).squaredNorm() >= r2) ++a;
    while (b >= a && (cellCentre(b, j, k) - s.center).squaredNorm() >= r2) --b;
    *i0 = a;
    *i1 = b;
  }

  // Change in symmetric difference if ball `from` were replaced by `to`. Row by row only the cells in one
  // ball and not the other are visited, so a small move costs O(r^2), not O(r^3).
  long moveDelta(const Sphere& from, const Sphere& to) const {
    long delta = 0;
    const double zlo = std::min(from.center.z() - from.radius, to.center.z() - to.radius);
    const double zhi = std::max(from.center.z() + from.radius, to.center.z() + to.radius);
    const double ylo = std::min(from.center.y() - from.radius, to.center.y() - to.radius);
    const double yhi = std::max(from.center.y() + from.radius, to.center.y() + to.radius);
    const int k0 = std::max(0, static_cast<int>(std::ceil((zlo - corner_.z()) / h_)));
    const int k1 = std::min(n_[2] - 1, static_cast<int>(std::floor((zhi - corner_.z()) / h_)));
    const int j0 = std::max(0, static_cast<int>(std::ceil((ylo - corner_.y()) / h_)));
    const int j1 = std::min(n_[1] - 1, static_cast<int>(std::floor((yhi - corner_.y()) / h_)));
    for (int k = k0; k <= k1; ++k)
      for (int j = j0; j <= j1; ++j) {
        int a0, a1, b0, b1;
        rowSpan(from, j, k, &a0, &a1);
        rowSpan(to, j, k, &b0, &b1);
        if (a0 > a1 && b0 > b1) continue;
        const size_t base = index(0, j, k);
        // Cells leaving: in `from`'s span but not in `to`'s.
        auto leave = [&](int lo, int hi) {
          for (int i = lo; i <= hi; ++i) {
            const size_t c = base + static_cast<size_t>(i);
            if (count_[c] == 1) delta += inside_[c] ? 1 : -1;
          }
        };
        auto enter = [&](int lo, int hi) {
          for (int i = lo; i <= hi; ++i) {
            const size_t c = base + static_cast<size_t>(i);
            if (count_[c] == 0) delta += inside_[c] ? -1 : 1;
          }
        };
        if (b0 > b1) {
          leave(a0, a1);
        } else if (a0 > a1) {
          enter(b0, b1);
        } else {
          leave(a0, std::min(a1, b0 - 1));
          leave(std::max(a0, b1 + 1), a1);
          enter(b0, std::min(b1, a0 - 1));
          enter(std::max(b0, a1 + 1), b1);
        }
      }
    return delta;
  }
  Eigen::Vector3d centreOf(size_t c) const {
    const int i = static_cast<int>(c % n_[0]), j = static_cast<int>((c / n_[0]) % n_[1]),
              k = static_cast<int>(c / (static_cast<size_t>(n_[0]) * n_[1]));
    return cellCentre(i, j, k);
  }

  void optimise(Spheres* spheres) {
    const double r_floor = std::max(in_.options.min_radius, 0.5 * h_);
    // One common radius scale first: inscribed balls leave a seam of valleys along the whole surface.
    double best_scale = 1.0;
    long best = -1;
    for (double scale : {0.97, 1.0, 1.03, 1.06, 1.09, 1.12, 1.15, 1.2}) {
      Spheres trial = *spheres;
      for (Sphere& s : trial) s.radius *= scale;
      resetCoverage(trial);
      const long sd = symmetricDifference();
      if (best < 0 || sd < best) {
        best = sd;
        best_scale = scale;
      }
    }
    for (Sphere& s : *spheres) s.radius = std::max(r_floor, s.radius * best_scale);
    resetCoverage(*spheres);
    // Coordinate descent on (x, y, z, r) with shrinking steps; a move is kept only if it lowers the
    // symmetric difference, so the objective never rises.
    const Eigen::Vector3d axes[3] = {Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(),
                                     Eigen::Vector3d::UnitZ()};
    for (double step_cells : {1.5, 1.0, 0.6, 0.35}) {
      const double step = step_cells * h_;
      for (int pass = 0; pass < 2; ++pass) {
        long improved = 0;
        for (Sphere& s : *spheres) {
          for (int move = 0; move < 8; ++move) {
            Sphere trial = s;
            const double sign = (move % 2 == 0) ? 1.0 : -1.0;
            if (move < 6)
              trial.center += sign * step * axes[move / 2];
            else
              trial.radius = s.radius + sign * step;
            if (trial.radius < r_floor || !fitsGrid(trial)) continue;
            const long delta = moveDelta(s, trial);
            if (delta < 0) {
              remove(s);
              s = trial;
              add(s);
              improved -= delta;
              if (move % 2 == 0) ++move;  // the opposite move cannot help right after this one
            }
          }
        }
        if (improved == 0) break;
      }
    }
  }

  const GeneratorInput& in_;
  int cap_;
  double h_ = 1;
  int n_[3] = {0, 0, 0};
  Eigen::Vector3d corner_, lo_, hi_;
  std::vector<uint8_t> inside_;
  std::vector<int> row_prefix_;  // per x-row: running sum of +1 inside / -1 outside
  long interior_ = 0;
  Spheres candidates_;
  // Greedy state (kept across calls, so the sequence grows only as far as the search needs).
  std::vector<uint16_t> greedy_count_;
  std::vector<int> open_prefix_;  // per x-row: running sum over cells the greedy has not covered yet
  long uncovered_inside_ = 0, covered_outside_ = 0;
  std::priority_queue<std::pair<long, long>> heap_;
  bool greedy_done_ = false;
  Spheres greedy_;
  std::vector<double> greedy_iou_;
  // Optimisation state.
  std::vector<uint16_t> count_;
  long missed_ = 0, extra_ = 0;
  std::map<int, Spheres> made_;
  std::map<int, double> estimate_;
};

}  // namespace

std::unique_ptr<SphereSource> makeCoverSource(const GeneratorInput& input, int cap) {
  return std::make_unique<CoverSource>(input, cap);
}

}  // namespace clumpkit::clump::detail
