// SPDX-License-Identifier: BSD-3-Clause
// Private state of dem::World. Structure of arrays: per clump, per member sphere, per neighbour pair.
#pragma once

#include "clumpkit/dem/world.hpp"

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <new>
#include <thread>
#include <vector>

#include <omp.h>

namespace clumpkit::dem {

inline constexpr double kPi = 3.14159265358979323846;

/// A shape stored once, in its principal frame (origin at the centre of mass, axes along the principal
/// axes). Body coordinates of its member spheres live in World::Impl::shape_body / shape_radius.
struct ShapeData {
  std::string name;
  int first = 0, count = 0;                 ///< range in shape_body / shape_radius
  double volume = 0.0;                      ///< m^3 (union of spheres or given)
  Vec3 moments_per_density = Vec3::Zero();  ///< principal moments per unit density, m^5
  bool absolute = false;                    ///< mass and moments given, density unused
  double mass = 0.0;                        ///< kg when absolute
  Vec3 moments = Vec3::Zero();              ///< kg m^2 when absolute
  Quat principal_to_template = Quat::Identity();
  Vec3 centroid_template = Vec3::Zero();
  double max_offset = 0.0;  ///< largest |body centre| of a member sphere
};

/// One Burger's element (Maxwell K_m, C_m in series with Kelvin K_k || C_k) and its update over a step of
/// dt, exact when the force varies linearly over the step: the Maxwell dashpot by the trapezoidal rule, the
/// Kelvin element by its exponential solution. With a = K_k / C_k, e = exp(-a dt), phi = (1 - e) / (a dt):
///   u_k' = e u_k + b0 F + b1 F',  b0 = (phi - e) / K_k,  b1 = (1 - phi) / K_k
///   u_d' = u_d + h (F + F'),      h = dt / (2 C_m)
/// and F' = K_m (u' - u_k' - u_d') solved for F'. Unconditionally stable in the internal state.
struct BurgersCoef {
  double km = 0.0, cm = 0.0, kk = 0.0, ck = 0.0;
  double e = 0.0, b0 = 0.0, b1 = 0.0, h = 0.0;
  double inv_c = 0.0;  ///< 1 / (1/K_m + b1 + h): the step's stiffness, N/m
  double d = 0.0;      ///< b0 + h
  void update(double dt) {
    const double x = kk * dt / ck;
    e = std::exp(-x);
    const double phi = x > 1e-12 ? -std::expm1(-x) / x : 1.0 - 0.5 * x;
    b0 = (phi - e) / kk;
    b1 = (1.0 - phi) / kk;
    h = 0.5 * dt / cm;
    d = b0 + h;
    inv_c = 1.0 / (1.0 / km + b1 + h);
  }
};

/// Pair parameters for one material combination, mixed once when the scene is set up.
struct PairParams {
  double kn = 0.0, kt = 0.0;          ///< linear stiffness, N/m
  double e_star = 0.0, g_star = 0.0;  ///< Hertz effective moduli, Pa
  double friction = 0.0;
  double zeta = 0.0;  ///< damping ratio from the restitution coefficient
  /// Dashpot constants without the mass: c = damping * sqrt(m*) (linear) or damping * sqrt(k_n m*) (Hertz).
  double damping_n = 0.0, damping_t = 0.0;
  double rolling = 0.0;  ///< EPSD rolling coefficient
  // Mastic bond (MasticDef); mastic_gap = 0 when the pair does not bond.
  MasticModel mastic = MasticModel::None;
  double mastic_gap = 0.0;           ///< m
  double mkn = 0.0, mks = 0.0;       ///< linear springs, N/m
  double mcn = 0.0, mcs = 0.0;       ///< linear dashpots, N s/m
  BurgersCoef burgers_n, burgers_s;  ///< Burger's normal and shear elements
  double film_modulus = 0.0, film_viscosity = 0.0, film_min_gap = 0.0;  ///< Film: Pa, Pa s, m
  double film_friction = 0.0;                                           ///< Film: the fines' friction
  double film_drainage = 1.0;                                           ///< Film: share of squeeze flow
  double film_remoulding = 0.0;                                         ///< Film: flow per sheared h
};

/// State of one mastic bond; all zero when the pair is not bonded.
struct MasticState {
  double fn = 0.0;          ///< Burger's Maxwell spring force (linear: k_n u_n; film: the normal force), N
  double un_kelvin = 0.0;   ///< Burger's normal Kelvin displacement (film: compression flowed away), m
  double un_dashpot = 0.0;  ///< Burger's normal Maxwell dashpot displacement, m (film: springs' energy, J)
  Vec3 fs = Vec3::Zero();   ///< shear spring force (Maxwell spring; linear: k_s u_s), N, world frame
  Vec3 us_kelvin = Vec3::Zero();  ///< Burger's shear Kelvin displacement, m, world frame
};

/// Per-pair record of what a pair puts on its partner (second sphere's) clump, written by the pair kernel
/// and summed per clump in a fixed order; the first clump's share is summed in the pair kernel itself.
struct PairForce {
  Vec3 force;   ///< on the first sphere's clump (the partner takes -force), N
  Vec3 torque;  ///< on the partner clump, about its centre of mass (rolling torque included), N m
};

/// Sphere-wall force record; the overlap feeds the wall servo every step.
struct WallForce {
  Vec3 force;  ///< on the sphere's clump, N
  double half_overlap;
};

/// Storage for the arrays a step splits among the threads: it starts on a page and fills whole pages.
/// Hardware prefetchers stop at page boundaries, so a thread streaming to the end of one array does not
/// fetch the head of the next one in the heap (another thread's first clumps) for ownership; and a unit of
/// 16 records of 8, 24 or 32 bytes then ends on a cache line, so no two threads write one line. When the
/// two vCPUs sit on different dies (ping-pong round trip 280-440 ns, against 90-170 ns on one die), each
/// stolen line costs ~200 ns when its owner next reads it; tests/bench/RESULTS.md, "2026-12-24".
constexpr std::size_t kStepArrayAlignment = 4096;
template <class T>
struct PageAllocator {
  using value_type = T;
  PageAllocator() = default;
  template <class U>
  PageAllocator(const PageAllocator<U>&) noexcept {}
  static std::size_t bytes(std::size_t n) {
    return (n * sizeof(T) + kStepArrayAlignment - 1) / kStepArrayAlignment * kStepArrayAlignment;
  }
  T* allocate(std::size_t n) {
    return static_cast<T*>(::operator new(bytes(n), std::align_val_t(kStepArrayAlignment)));
  }
  void deallocate(T* p, std::size_t) noexcept { ::operator delete(p, std::align_val_t(kStepArrayAlignment)); }
  template <class U>
  bool operator==(const PageAllocator<U>&) const noexcept {
    return true;
  }
  template <class U>
  bool operator!=(const PageAllocator<U>&) const noexcept {
    return false;
  }
};
/// A per-clump, per-sphere or per-pair array of the step (PageAllocator says why).
template <class T>
using StepVector = std::vector<T, PageAllocator<T>>;

/// Resizes v to n with little spare capacity: per-pair arrays follow the neighbour count up and down at
/// every rebuild, and std::vector's doubling would let them hold up to twice the memory they use.
template <class V>
bool capacityFits(const V& v, std::size_t n) {
  return n <= v.capacity() && v.capacity() <= n + n / 4 + 64;
}
template <class V>
void resizeTight(V& v, std::size_t n) {
  if (!capacityFits(v, n)) {
    V fresh;
    fresh.reserve(n + n / 16 + 16);
    fresh.assign(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(std::min(n, v.size())));
    v.swap(fresh);
  }
  v.resize(n);
}
template <class V>
void assignTight(V& v, std::size_t n, const typename V::value_type& value) {
  if (!capacityFits(v, n)) {
    V fresh;
    fresh.reserve(n + n / 16 + 16);
    v.swap(fresh);
  }
  v.assign(n, value);
}
/// Frees a scratch vector's memory.
template <class V>
void freeMemory(V& v) {
  V().swap(v);
}

/// Sum of per-block partial results, combined in block order so totals do not depend on threads.
struct BlockTotals {
  double dissipated_damping = 0.0, dissipated_friction = 0.0, dissipated_mastic = 0.0;
  int contacts = 0, bonds = 0;
  double max_overlap_ratio = 0.0;
  int worst_clump = -1;
};

/// A unit quaternion (w, x, y, z) as plain scalars, passed from the drift to the placement of a clump's
/// member spheres (integrate.cpp says why not as an Eigen quaternion).
struct Rotor {
  double w, x, y, z;
};

/// Units [begin, end) of the thread split, walked up from begin or down from end - 1. The threads walk
/// away from the boundaries between their ranges (ThreadSplit::runShare): a prefetcher running ahead of a
/// thread's stream would otherwise fetch the first lines of the next thread's range, for ownership when the
/// stream writes, and that thread would find them gone from its cache at every stage.
struct UnitSpan {
  int begin = 0, end = 0;
  bool downward = false;
  int size() const { return end - begin; }
  /// The k-th of the items [first, last) walked in this span's direction (the clumps of a unit, say).
  int walk(int first, int last, int k) const { return downward ? last - 1 - k : first + k; }
  int operator[](int k) const { return walk(begin, end, k); }  ///< k-th unit walked
};

/// Splits a step's per-clump loops among the threads: thread t takes one contiguous range of clump units
/// (kClumpUnit clumps each), or of the units in the order set by setOrder (slabs across the scene,
/// chooseUnitOrder), in the drift, the contact loop (by the clump that owns a pair's first sphere) and the
/// force sums alike, so a clump's data stays in one core's cache through the step and only clumps that touch
/// across the boundary cross between cores. The ranges are sized from how fast each thread got through its
/// range in the earlier steps. The two cores of the CI machine's VM run at speeds that differ by up to a
/// third and swap from minute to minute, and an equal split waits for the slower core at every stage. Each
/// index writes only its own outputs, so the results do not depend on the split.
class ThreadSplit {
 public:
  /// Runs f(UnitSpan) over each thread's share of the units [0, units), as runs of consecutive units, and
  /// returns the sum of the results; adds each thread's time to what learn() uses. Serial for one thread or
  /// fewer than four units.
  template <class F>
  int run(int units, int threads, F&& f);
  /// For stages fused in one parallel region of `threads`: begin() plans the split (false when the stage
  /// would run serially); then each thread of the region calls runShare for its ranges, as run does.
  bool begin(int units, int threads);
  template <class F>
  int runShare(F&& f);
  /// Moves the split towards equal times for the time measured since the last call.
  void learn();
  /// The order in which the threads take the units (a permutation of [0, units)): thread 0 the first
  /// share, and so on. Without one, or when the count no longer matches, in index order.
  void setOrder(std::vector<int> order) {
    // Each thread's rate was learnt on other memory: start again from an even split.
    if (order.empty() != order_.empty()) share_.clear();
    order_ = std::move(order);
  }
  bool ordered() const { return !order_.empty(); }

 private:
  void plan(int units, int threads);
  /// Seconds a thread spent in its ranges since the last learn(), one cache line each: both threads add
  /// to theirs at every stage.
  struct alignas(64) Busy {
    double seconds = 0.0;
  };
  std::vector<int> order_;
  int units_ = -1;
  std::vector<double> share_;  ///< fraction of the units per thread; sums to 1
  std::vector<int> bounds_;    ///< thread t runs [bounds_[t], bounds_[t + 1])
  std::vector<Busy> busy_;     ///< per thread
};

inline bool ThreadSplit::begin(int units, int threads) {
  if (threads <= 1 || units < 4) return false;
  if (units != units_ || static_cast<int>(share_.size()) != threads) plan(units, threads);
  return true;
}

template <class F>
int ThreadSplit::runShare(F&& f) {
  // A team smaller than asked for runs the ranges round-robin.
  const int team = omp_get_num_threads();
  const int threads = static_cast<int>(share_.size());
  const bool ordered = static_cast<int>(order_.size()) == units_;
  int total = 0;
  for (int r = omp_get_thread_num(); r < threads; r += team) {
    const double t0 = omp_get_wtime();
    const int p0 = bounds_[static_cast<size_t>(r)], p1 = bounds_[static_cast<size_t>(r) + 1];
    if (!ordered) {
      // The first half of the threads walk down, the others up: both ends of the arrays and the middle
      // boundary are walked away from (all boundaries, on two threads).
      total += static_cast<int>(f(UnitSpan{p0, p1, 2 * r < threads - 1}));
    } else {
      for (int p = p0; p < p1;) {
        int q = p + 1;
        while (q < p1 && order_[static_cast<size_t>(q)] == order_[static_cast<size_t>(q) - 1] + 1) ++q;
        total += static_cast<int>(
            f(UnitSpan{order_[static_cast<size_t>(p)], order_[static_cast<size_t>(q) - 1] + 1}));
        p = q;
      }
    }
    busy_[static_cast<size_t>(r)].seconds += omp_get_wtime() - t0;
  }
  return total;
}

template <class F>
int ThreadSplit::run(int units, int threads, F&& f) {
  if (!begin(units, threads)) return static_cast<int>(f(UnitSpan{0, units}));
  int total = 0;
#pragma omp parallel num_threads(threads) reduction(+ : total)
  total += runShare(f);
  return total;
}

/// A barrier for the threads of one parallel region that spins (then yields) instead of OpenMP's, whose
/// last thread to arrive makes a futex system call even when nobody sleeps: two OpenMP barriers cost
/// 1.7-1.9 us a step on the CI machine's VM, two of these next to nothing (tests/bench/RESULTS.md,
/// "2026-12-24"). The waits last microseconds (a stage's imbalance, one thread's serial tail), so a waiting
/// thread spins through 4,096 pauses, then yields; with OMP_WAIT_POLICY=passive it yields at once.
class SpinBarrier {
 public:
  explicit SpinBarrier(int threads) : threads_(threads) {}
  void wait() {
    const unsigned generation = generation_.load(std::memory_order_relaxed);
    if (arrived_.fetch_add(1, std::memory_order_acq_rel) == threads_ - 1) {
      arrived_.store(0, std::memory_order_relaxed);
      generation_.store(generation + 1u, std::memory_order_release);
      return;
    }
    // More threads than free CPUs would spin against the thread they wait for: yield after a while.
    int spins = passive() ? kSpins : 0;
    while (generation_.load(std::memory_order_acquire) == generation) {
      if (spins < kSpins) {
        ++spins;
        pause();
      } else {
        std::this_thread::yield();
      }
    }
  }

 private:
  static constexpr int kSpins = 4096;
  static bool passive();  ///< OMP_WAIT_POLICY=passive (world.cpp)
  static void pause() {
#if defined(__x86_64__) || defined(__i386__)
    __builtin_ia32_pause();
#endif
  }
  const int threads_;
  alignas(64) std::atomic<int> arrived_{0};
  alignas(64) std::atomic<unsigned> generation_{0};
};

/// World::advance stops after a step with a non-finite value or an excessive overlap.
inline bool endsAdvance(const StepStats& s) { return s.non_finite || s.excessive_overlap; }

/// What World::Impl::fusedSteps did: nothing (serial split); whole steps and then the kick-drift of one
/// that needs a rebuild before its contacts; or all the steps asked for, or those up to a failing one.
enum class FusedStep { NotRun, RebuildDue, Done };

/// The automatic Verlet skin (WorldDef::verlet_skin <= 0), in units of the smallest sphere radius: where it
/// starts, and the range it moves in (broad_phase.cpp, adaptSkin). The ceiling was 0.5 until the gyrating
/// 15,000-stone specimen, pinned there, showed the rebuilds saved by 1.0 outweigh its idle pairs (82 s
/// against 86 s for two gyrations; falling clumps 7 % faster).
constexpr double kAutoSkinStart = 0.2, kAutoSkinMin = 0.05, kAutoSkinMax = 1.0;

/// Clumps per unit of the thread split (and per block of the contact loop's totals).
constexpr int kClumpUnit = 16;
constexpr int kDriftLanes = 4;  ///< clumps drifted side by side (integrate.cpp)
// A group of lanes must not straddle two threads' ranges of units.
static_assert(kClumpUnit % kDriftLanes == 0, "kDriftLanes must divide kClumpUnit");

struct World::Impl {
  WorldDef def;
  double dt = 0.0;
  std::vector<WallPose> wall_poses;  ///< scratch of prescribeWalls
  double time = 0.0;
  std::int64_t step = 0;
  int threads = 1;

  std::vector<MaterialDef> materials;
  std::vector<ShapeData> shapes;
  std::vector<Vec3> shape_body;  ///< member sphere centres, principal frame
  std::vector<double> shape_radius;

  // ---- per clump (SoA)
  StepVector<Vec3> pos, vel, ang_mom, omega, force, torque;
  StepVector<Quat> orient;  ///< principal frame into world
  StepVector<double> mass, inv_mass;
  StepVector<Vec3> moments, inv_moments;  ///< principal; inv = 0 for a dropped (degenerate) axis
  StepVector<std::int8_t> rigid_axis;     ///< drift turns rigidly about L at inv_moments(axis); -1: splitting
  StepVector<ShapeId> clump_shape;
  StepVector<MaterialId> clump_material;
  StepVector<int> clump_first;  ///< first member sphere
  // Copies of the clump's ShapeData::first and max_offset (layoutShapes). A compacted mixture scales every
  // stone on its own, so each clump has a shape of its own, and once the clumps are sorted in space the
  // steps would read shapes[] in random order.
  StepVector<int> clump_body;              ///< first member in shape_body
  StepVector<double> clump_reach;          ///< largest distance of a member centre from the centre of mass
  StepVector<Vec3> ref_pos;                ///< centre at the last neighbour rebuild
  StepVector<double> ref_angle;            ///< bound on the rotation angle since the last rebuild
  StepVector<Quat> ref_orient;             ///< orientation at the last neighbour rebuild
  StepVector<Vec3> ext_force, ext_torque;  ///< empty unless setExternalLoad was used

  // ---- storage order (sortClumps): clumps live in slots, spheres in slots of their clump's range. Ids are
  // the public numbers (addClump order; a sphere's id counts the spheres of the clumps before it in id
  // order). All four maps are empty while slots and ids are the same.
  std::vector<ClumpId> clump_id;  ///< per slot
  std::vector<int> clump_slot;    ///< per id
  std::vector<int> sphere_id;     ///< per sphere slot
  std::vector<int> sphere_slot;   ///< per sphere id
  bool order_loaded = false;      ///< slots set by a checkpoint: prepare() keeps them
  bool sort_pending = false;      ///< sortClumps() was called: sort at the start of the next step
  int slotOf(ClumpId id) const { return clump_slot.empty() ? id : clump_slot[static_cast<size_t>(id)]; }
  ClumpId idOf(int slot) const { return clump_id.empty() ? slot : clump_id[static_cast<size_t>(slot)]; }
  int sphereSlotOf(int id) const { return sphere_slot.empty() ? id : sphere_slot[static_cast<size_t>(id)]; }
  int sphereIdOf(int slot) const { return sphere_id.empty() ? slot : sphere_id[static_cast<size_t>(slot)]; }
  /// Slots in Morton order of the clump centres (ties in slot order).
  std::vector<int> spaceFillingOrder() const;
  /// Moves the clump in slot order[k] to slot k, with its spheres, and carries the contact histories over.
  void reorderClumps(const std::vector<int>& order);
  /// The sort sortClumps() asked for (start of a step).
  void runPendingSort();
  /// Stores shape_body and shape_radius in the order the slots first use the shapes (one sweep per step
  /// where every clump has a shape of its own), and fills clump_body and clump_reach. No effect on results.
  void layoutShapes();
  /// One past the last member sphere of clump c.
  int clumpSphereEnd(int c) const {
    return c + 1 < numClumps() ? clump_first[static_cast<size_t>(c) + 1] : numSpheres();
  }
  /// Puts the clumps in the slots that `ids_by_slot` (a permutation of the ids) gives (checkpoints).
  void placeIdsInSlots(const std::vector<ClumpId>& ids_by_slot);

  // ---- per member sphere (SoA)
  StepVector<Vec3> sph_pos;  ///< world position, refreshed after the drift
  StepVector<double> sph_rad;
  StepVector<ClumpId> sph_clump;
  double min_radius = 0.0, max_radius = 0.0;

  // ---- walls
  std::vector<WallState> walls;
  std::vector<WallState> wall_ref;  ///< pose at the last neighbour rebuild
  std::vector<int> wall_contacts;   ///< contacts on each wall at the last step
  std::vector<double> wall_kn;      ///< mean normal stiffness of the wall contacts (servo gain)
  std::vector<double> wall_spring;  ///< normal spring force of the wall contacts, N (servo input)

  // ---- contact model
  std::vector<PairParams> pair_params;  ///< nmat x nmat
  bool any_friction = false, any_rolling = false, any_damping = false, any_hertz = false;
  bool any_local_damping = false;
  bool any_mastic = false;    ///< some material pair bonds through mastic
  bool any_film = false;      ///< some material pair bonds through a mastic film (MasticModel::Film)
  double mastic_range = 0.0;  ///< largest mastic gap, m: the broad phase searches this much further
  double skin = 0.0;          ///< of the current neighbour lists, m
  bool auto_skin = false;     ///< skin chosen at each rebuild (WorldDef::verlet_skin <= 0)
  std::int64_t last_rebuild_step = 0;
  bool dirty = true;  ///< neighbour lists must be rebuilt before the next force evaluation

  // ---- sphere-sphere neighbour pairs, canonical order: by owner sphere, then by partner index
  StepVector<int> pair_i, pair_j;
  StepVector<int> owner_start;  ///< per sphere, start of its owned pairs (size nspheres + 1)
  StepVector<Vec3> pair_shear;  ///< tangential spring (friction on)
  StepVector<Vec3> pair_roll;   ///< rolling spring (rolling on)
  StepVector<std::uint8_t> pair_active;
  StepVector<PairForce> pair_force;
  /// Per clump, the pairs where its sphere is the partner (pair_j), in pair order.
  StepVector<int> adj_start;
  StepVector<int> adj;
  // mastic only (any_mastic): bond state, and pairs in force (touching or bonded) for the force sums
  StepVector<MasticState> pair_mastic;
  StepVector<std::uint8_t> pair_live;
  /// film only (any_film): per clump, its sphere pairs within a film's reach at this step's positions
  /// (countFilmPairs), whose share of its mass bounds each film's constants
  StepVector<int> film_pairs;

  // ---- sphere-wall pairs, ordered by sphere then wall
  StepVector<int> wpair_s, wpair_w;
  StepVector<int> wall_start;  ///< per sphere (size nspheres + 1)
  StepVector<Vec3> wpair_shear, wpair_roll;
  StepVector<std::uint8_t> wpair_active;
  StepVector<WallForce> wpair_force;
  StepVector<Vec3> wpair_wall_vel;  ///< wall surface velocity at the contact (wall work)

  // ---- cell list scratch
  double cell_radius = 0.0;  ///< radius the cell size is made for (larger spheres search wider)
  std::vector<int> cell_start, cell_items;
  std::vector<int> sphere_cell;
  std::vector<std::vector<int>> chunk_pairs, chunk_wpairs;  ///< the neighbour scan's buffers, per chunk
  std::vector<int> adj_cursor;
  StepVector<double> clump_loss;

  // ---- contacts carried over a rebuild (and restored from a checkpoint): active pairs only, canonical
  std::vector<int> old_i, old_j;
  std::vector<Vec3> old_shear, old_roll;
  std::vector<int> old_ws, old_ww;
  std::vector<Vec3> old_wshear, old_wroll;
  std::vector<int> old_bi, old_bj;  ///< mastic: pairs in force with their bond state
  std::vector<MasticState> old_bstate;
  void saveActiveContacts();

  // ---- book-keeping
  double dissipated_damping = 0.0, dissipated_friction = 0.0;
  double dissipated_mastic = 0.0;  ///< part of dissipated_damping lost in mastic bonds
  StepVector<BlockTotals> block_totals;
  StepStats last_stats;
  StageTimes times;
  Vec3 box_lo = Vec3::Zero(), box_hi = Vec3::Zero();  ///< sphere bounds at the last rebuild
  bool prepared = false;

  // setup (world.cpp)
  void prepare();
  void mixMaterials();  ///< pair constants of every material pair, and which physics the scene turns on
  void resolveTimeStep();
  void updateMasticCoefficients();  ///< Burger's step coefficients for the current dt
  double clumpMassOf(int shape, int material, Vec3* moments) const;

  // stages (integrate.cpp). Per-clump stages are fused into one pass over the clumps where they follow
  // each other: kick + drift + member refresh, and force sum + kick.
  void kickClump(int c, double half_dt);
  Rotor driftClump(int c);  ///< returns the new orientation, also stored in orient[c]
  /// Clump c's drift is the NO_SQUISH splitting (rigid_axis < 0, L != 0), which kickDriftPlace runs for
  /// kDriftLanes clumps side by side.
  bool splitsFreeRotation(int c) const;
  void placeMembers(int c);
  void placeMembers(int c, const Rotor& orientation);
  void kickDriftPlace();               ///< first half kick, drift, member-sphere refresh; then the walls move
  int kickDriftUnits(UnitSpan units);  ///< kickDriftPlace's work on a span of units; returns clumps past skin
  void updateSpheres();
  /// Clump c may have moved a sphere by half the skin since the rebuild (also true for NaN). A member
  /// sphere at b from the centre has moved by at most |dx| + 2 sin(theta / 2) |b| for a net turn theta;
  /// the summed angles of the drift bound theta too, and cost nothing, so the chord is formed only when
  /// they fail. A stone rocking to and fro in a compacting specimen adds angle at every step while its
  /// net turn stays small: one such stone held the 15,000-stone gyrations at a rebuild every 40 steps.
  bool movedPastSkin(int c) const {
    const double move = (pos[c] - ref_pos[c]).norm();
    if (move + ref_angle[c] * clump_reach[c] <= 0.5 * skin) return false;
    const double cos_half = std::abs(orient[c].dot(ref_orient[c]));
    // 1e-15 covers the rounding of cos_half near 1 (the chord then errs by up to ~3e-8).
    const double chord = 2.0 * std::sqrt(std::max(0.0, 1.0 - cos_half * cos_half) + 1e-15);
    return !(move + chord * clump_reach[c] <= 0.5 * skin);
  }
  /// Why the lists must be rebuilt before this step's contacts (the first cause that applies), or None;
  /// past_skin counts the clumps movedPastSkin (-1: not counted, so they are checked here).
  enum class RebuildCause { None, Forced, Clumps, Skin, Walls };
  RebuildCause rebuildCause(int past_skin) const;
  void countRebuild(RebuildCause cause);  ///< in StageTimes' rebuild counts
  bool finiteState(int c) const {
    return std::isfinite(pos[c].sum() + vel[c].sum() + ang_mom[c].sum() + orient[c].coeffs().sum());
  }
  void checkFinite(StepStats& stats) const;
  ThreadSplit split;  ///< of the per-step loops among the threads (not state: no effect on results)
  int numUnits() const { return (numClumps() + kClumpUnit - 1) / kClumpUnit; }
  /// First clump of unit u (numClumps() for u = numUnits()).
  int unitFirstClump(int u) const { return std::min(numClumps(), u * kClumpUnit); }
  /// The units sorted by their mean clump position along the axis where those means spread most: the
  /// order in which the threads take them (ThreadSplit::setOrder), so that each thread works on one slab
  /// of the scene whatever the clump numbering, and few contacts cross between threads.
  std::vector<int> unitsAlongWidestAxis() const;
  void chooseUnitOrder();  ///< index order or unitsAlongWidestAxis, whichever keeps threads apart (rebuild)
  // Counts made inside the parallel per-clump passes, so the serial checks of a step need no loop of their
  // own (a serial loop over the clumps caps what a second thread gains).
  int clumps_past_skin = -1;  ///< by the last kickDriftPlace; -1 = not counted
  int nonfinite_clumps = -1;  ///< by the last reduceForces with a kick; -1 = not counted

  // broad phase (broad_phase.cpp)
  void rebuildNeighbours();
  /// Cost of a rebuild, in units of one listed pair's work in one step (the skin's model below).
  double rebuildCost() const;
  /// Listed pairs (sphere and wall) not in force at the last evaluation: the work a skin costs each step.
  double idlePairs() const;
  void adaptSkin();             ///< auto skin: picks the skin of the lists about to be built
  bool skinShrinkPays() const;  ///< auto skin: rebuilding now with a thinner skin saves more than it costs

  // narrow phase and contact forces (narrow_phase.cpp)
  /// startContacts, contactUnits on all units, finishContacts. Leaves in force[c] and torque[c] the share of
  /// the pairs clump c's spheres own and of its wall pairs, which reduceForces completes.
  void computeContactForces(StepStats& stats);
  void startContacts();
  void contactUnits(UnitSpan units);
  /// Film scenes: film_pairs of the units' clumps, from the placed spheres; before contactUnits, after a
  /// barrier, since a pair's film reads both clumps' counts.
  void countFilmUnits(UnitSpan units);
  void finishContacts(StepStats& stats);  ///< totals of the blocks, in block order
  using ContactKernel = void (*)(Impl&, int, int, BlockTotals&);
  ContactKernel contact_kernel = nullptr;  ///< chosen by startContacts from what the scene turns on
  void reduceClump(int c);
  void reduceForces(double kick_dt);  ///< per-clump sums (then a kick of kick_dt if > 0), wall totals
  void startReduce();
  int reduceKickUnits(UnitSpan units, double kick_dt);  ///< returns the clumps left non-finite
  void finishReduce();                                  ///< local damping losses, wall totals
  /// What fusedSteps did: its outcome and the steps it ran whole; after RebuildDue the next step has had
  /// its kick-drift (drift_seconds) and needs a rebuild for `cause`.
  struct FusedRun {
    FusedStep outcome = FusedStep::NotRun;
    int ran = 0;
    RebuildCause cause = RebuildCause::None;
    double drift_seconds = 0.0;
  };
  /// Up to max_steps whole steps in one parallel region (world.cpp), while the split runs in parallel and
  /// no rebuild falls due; last gets the last one's stats.
  FusedRun fusedSteps(int max_steps, StepStats& last);
  /// The end of every step: servos, the split's learning, the step count, the non-finite check, stats.
  void finishStep(StepStats& stats);

  // walls (walls.cpp)
  void moveWalls();
  void prescribeWalls(double at);
  void updateServos();
  double wallMoveBound(int w, const Vec3& lo, const Vec3& hi) const;

  // stability estimate (energy.cpp)
  double criticalTimeStep() const;

  int numSpheres() const { return static_cast<int>(sph_rad.size()); }
  int numClumps() const { return static_cast<int>(pos.size()); }
  const PairParams& params(int ma, int mb) const {
    return pair_params[static_cast<size_t>(ma) * materials.size() + static_cast<size_t>(mb)];
  }
};

/// The sphere that owns a neighbour pair: the larger one, ties the lower slot (broad_phase.cpp).
inline bool ownsPair(double ri, double rj, int i, int j) { return (ri > rj) | ((ri == rj) & (i < j)); }
template <class Radii>
bool ownsPair(int i, int j, const Radii& r) {
  return ownsPair(r[i], r[j], i, j);
}

inline double harmonicMean(double a, double b) { return (a > 0.0 && b > 0.0) ? 2.0 * a * b / (a + b) : 0.0; }

/// Energy held by the springs of a mastic bond at film compression un (m), J (narrow_phase.cpp).
double masticEnergy(const PairParams& pp, const MasticState& st, double un);

/// True when materials a and b bond through mastic (both have the same model).
inline bool masticBonds(const MaterialDef& a, const MaterialDef& b) {
  return a.mastic.model != MasticModel::None && a.mastic.model == b.mastic.model;
}

/// Largest instantaneous stiffness of the mastic bond between materials a and b (0 if none), N/m; a
/// film's grows with the pair's R*, at most half the largest sphere radius `max_radius`.
inline double masticStiffness(const MaterialDef& a, const MaterialDef& b, double max_radius) {
  if (!masticBonds(a, b)) return 0.0;
  const MasticDef &x = a.mastic, &y = b.mastic;
  if (x.model == MasticModel::Film) return harmonicMean(x.film_modulus, y.film_modulus) * 0.5 * max_radius;
  if (x.model == MasticModel::Linear)
    return std::max(harmonicMean(x.normal_stiffness, y.normal_stiffness),
                    harmonicMean(x.shear_stiffness, y.shear_stiffness));
  return std::max(harmonicMean(x.kn_maxwell, y.kn_maxwell), harmonicMean(x.ks_maxwell, y.ks_maxwell));
}

/// zeta = -ln e / sqrt(pi^2 + ln^2 e): the damping ratio of a linear oscillator with restitution e.
inline double dampingRatio(double restitution) {
  if (restitution >= 1.0) return 0.0;
  const double l = std::log(std::max(restitution, 1e-12));
  return -l / std::sqrt(3.14159265358979323846 * 3.14159265358979323846 + l * l);
}

/// Runs f(i) for i in [0, n): serially on one thread or for short loops (no OpenMP overhead), else as a
/// static OpenMP loop. Each f(i) must touch only its own outputs, so results do not depend on threads.
template <class F>
inline void parallelFor(int n, int threads, F&& f) {
  if (threads <= 1 || n < 64) {
    for (int i = 0; i < n; ++i) f(i);
    return;
  }
#pragma omp parallel for num_threads(threads) schedule(static)
  for (int i = 0; i < n; ++i) f(i);
}

/// Volume, centroid and inertia (per unit density, about the centroid) of a union of spheres, overlaps
/// counted once. Exact for one sphere or disjoint spheres; otherwise integrated on lines with exact
/// chord unions (relative error ~1e-4).
struct UnionMass {
  double volume = 0.0;
  Vec3 centroid = Vec3::Zero();
  Mat3 inertia = Mat3::Zero();
};
UnionMass unionMassProperties(const std::vector<SphereDef>& spheres);

}  // namespace clumpkit::dem
