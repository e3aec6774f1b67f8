// SPDX-License-Identifier: GPL-3.0-or-later
// libdem throughput: clumps of 4-8 overlapping spheres falling into a box of plane walls, and the same
// clumps as a settled dense bed (every sphere in contact). Linear contact, k_n = 1e5 N/m, k_t = 5e4 N/m,
// friction 0.5, no viscous damping, dt = 2e-6 s, skin 0.5 mm: the parameters of tests/bench/peers.
//
//   build-*/bin/bench_dem --benchmark_counters_tabular=true
//   BENCH_STEPS=20000 (default 5000) sets the timed steps per run.
//
// Counters: sphere_steps/s (member spheres x steps per second), contacts at the end, bytes per sphere and
// per clump, memory against the 300 B/sphere + 200 B/clump budget, Verlet pairs per sphere.
//   --benchmark_filter=BM_FallingScaling: N = 1,000, 4,000 and 16,000 on one thread (linear scaling).
#include <benchmark/benchmark.h>

#include <clumpkit/dem/world.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <map>
#include <memory>
#include <random>
#include <sstream>
#include <vector>

namespace dem = clumpkit::dem;
using dem::Quat;
using dem::Vec3;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kCell = 8.73e-3;     // lattice spacing: bounding diameter + 0.5 mm
constexpr double kPeerSkin = 0.5e-3;  // m, the Verlet skin of the peer scenes (tests/bench/peers)

int benchSteps() {
  const char* s = std::getenv("BENCH_STEPS");
  return s ? std::max(1, std::atoi(s)) : 5000;
}

/// Seeded templates: 4-8 spheres, radii 1-2 mm, each new sphere 0.3-0.6 (r_i + r_j) from a random earlier
/// one and at least 0.3 (r_i + r_k) from every other, bounding radius <= 4.5 mm.
std::vector<dem::ClumpShapeDef> makeTemplates(int count, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  std::vector<dem::ClumpShapeDef> out;
  while (static_cast<int>(out.size()) < count) {
    const int n = 4 + static_cast<int>(uni(rng) * 5) % 5;
    std::vector<dem::SphereDef> spheres;
    spheres.push_back({Vec3::Zero(), 1e-3 + 1e-3 * uni(rng)});
    int guard = 0;
    while (static_cast<int>(spheres.size()) < n && guard++ < 10000) {
      const double r = 1e-3 + 1e-3 * uni(rng);
      const auto& base = spheres[static_cast<size_t>(uni(rng) * spheres.size()) % spheres.size()];
      Vec3 dir;
      do dir = Vec3(2 * uni(rng) - 1, 2 * uni(rng) - 1, 2 * uni(rng) - 1);
      while (dir.norm() < 1e-3 || dir.norm() > 1.0);
      const Vec3 c = base.center + dir.normalized() * ((0.3 + 0.3 * uni(rng)) * (base.radius + r));
      bool ok = true;
      for (const auto& s : spheres)
        if (&s != &base && (s.center - c).norm() < 0.3 * (s.radius + r)) ok = false;
      if (ok) spheres.push_back({c, r});
    }
    // Centre on the mean and reject oversized templates.
    Vec3 mean = Vec3::Zero();
    for (const auto& s : spheres) mean += s.center;
    mean /= static_cast<double>(spheres.size());
    double bound = 0.0;
    for (auto& s : spheres) {
      s.center -= mean;
      bound = std::max(bound, s.center.norm() + s.radius);
    }
    if (bound > 4.5e-3 || static_cast<int>(spheres.size()) < n) continue;
    dem::ClumpShapeDef shape;
    shape.spheres = spheres;
    out.push_back(shape);
  }
  return out;
}

struct Scene {
  std::unique_ptr<dem::World> world;
  int spheres = 0;
};

Quat randomRotation(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  const double u1 = uni(rng), u2 = uni(rng), u3 = uni(rng);
  const double a = std::sqrt(1 - u1), b = std::sqrt(u1);
  return Quat(b * std::cos(2 * kPi * u3), a * std::sin(2 * kPi * u2), a * std::cos(2 * kPi * u2),
              b * std::sin(2 * kPi * u3));
}

/// N = 1000: 10 x 10 x 10 lattice; N = 4000: 20 x 20 x 10. Open box of five planes. The clumps are numbered
/// layer by layer (x fastest), and libdem stores them in its own space-filling order unless `sort_clumps`
/// is false. `skin` is the Verlet skin (m): the peers' 0.5 mm by default, 0 for libdem's automatic one.
/// `shape_per_clump` gives every clump its own copy of its template, as `clumpkit compact` gives every
/// stone a shape of its own: the same motion, with shapes that are no longer shared in the cache.
Scene fallingScene(int n, int threads, double restitution = 1.0, double local_damping = 0.0, double dt = 2e-6,
                   double skin = kPeerSkin, bool sort_clumps = true, bool shape_per_clump = false) {
  const int layers = 10;
  const int side = static_cast<int>(std::lround(std::sqrt(n / layers)));
  const double box = side * kCell;
  dem::WorldDef def;
  def.time_step = dt;
  def.verlet_skin = skin;
  def.threads = threads;
  def.sort_clumps = sort_clumps;
  dem::bindThreads(threads);  // as the clumpkit commands do
  Scene scene;
  scene.world = std::make_unique<dem::World>(def);
  dem::World& w = *scene.world;
  dem::MaterialDef mat;
  mat.density = 2650;
  mat.normal_stiffness = 1e5;
  mat.tangential_stiffness = 5e4;
  mat.friction = 0.5;
  mat.restitution = restitution;
  mat.local_damping = local_damping;
  const auto m = w.addMaterial(mat);
  std::vector<int> sizes;
  const std::vector<dem::ClumpShapeDef> templates = makeTemplates(10, 20261213);
  for (const auto& t : templates) {
    if (!shape_per_clump) w.addShape(t);
    sizes.push_back(static_cast<int>(t.spheres.size()));
  }
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> jitter(-0.2, 0.2);
  std::vector<dem::ClumpDef> lattice;
  for (int k = 0; k < layers; ++k)
    for (int j = 0; j < side; ++j)
      for (int i = 0; i < side; ++i) {
        dem::ClumpDef c;
        c.shape = static_cast<int>(rng() % 10);
        c.material = m;
        c.position = Vec3((i + 0.5) * kCell, (j + 0.5) * kCell, 4.6e-3 + k * kCell);
        c.orientation = randomRotation(rng);
        c.velocity = Vec3(jitter(rng), jitter(rng), -1.0 + jitter(rng));
        lattice.push_back(c);
      }
  for (dem::ClumpDef c : lattice) {
    scene.spheres += sizes[static_cast<size_t>(c.shape)];
    if (shape_per_clump) c.shape = w.addShape(templates[static_cast<size_t>(c.shape)]);
    w.addClump(c);
  }
  const std::vector<std::pair<Vec3, Vec3>> planes = {{Vec3::Zero(), Vec3::UnitX()},
                                                     {Vec3(box, 0, 0), -Vec3::UnitX()},
                                                     {Vec3::Zero(), Vec3::UnitY()},
                                                     {Vec3(0, box, 0), -Vec3::UnitY()},
                                                     {Vec3::Zero(), Vec3::UnitZ()}};
  for (const auto& [p, nrm] : planes) {
    dem::WallDef wall;
    wall.material = m;
    wall.point = p;
    wall.normal = nrm;
    w.addWall(wall);
  }
  return scene;
}

void report(benchmark::State& state, const Scene& scene, int contacts) {
  state.counters["sphere_steps/s"] = benchmark::Counter(
      static_cast<double>(scene.spheres) * state.iterations(), benchmark::Counter::kIsRate);
  state.counters["spheres"] = scene.spheres;
  state.counters["contacts"] = contacts;
  // Memory target (issue 4): at most 300 B per member sphere plus 200 B per clump; mem/budget <= 1 meets it.
  const double bytes = static_cast<double>(scene.world->memoryBytes());
  const int clumps = scene.world->numClumps();
  state.counters["B/sphere"] = bytes / scene.spheres;
  state.counters["B/clump"] = bytes / clumps;
  state.counters["mem/budget"] = bytes / (300.0 * scene.spheres + 200.0 * clumps);
  state.counters["pairs/sphere"] = static_cast<double>(scene.world->numNeighbourPairs()) / scene.spheres;
  const auto& t = scene.world->stageTimes();
  const double total = t.integrate + t.broad_phase + t.contacts + t.reduce;
  if (total > 0) {
    state.counters["%integrate"] = 100 * t.integrate / total;
    state.counters["%broad"] = 100 * t.broad_phase / total;
    state.counters["%contacts"] = 100 * t.contacts / total;
    state.counters["%reduce"] = 100 * t.reduce / total;
  }
  state.counters["rebuilds"] = static_cast<double>(t.rebuilds);
  state.counters["skin_mm"] = 1e3 * scene.world->verletSkin();
  if (t.rebuilds > 0) state.counters["ns/rebuild/sphere"] = 1e9 * t.broad_phase / t.rebuilds / scene.spheres;
}

/// Falling clumps: N, threads, skin (0 the peers' 0.5 mm, 1 automatic).
void BM_FallingClumps(benchmark::State& state) {
  Scene scene = fallingScene(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)), 1.0, 0.0,
                             2e-6, state.range(2) == 1 ? 0.0 : kPeerSkin);
  int contacts = 0;
  for (auto _ : state) contacts = scene.world->step().contacts;
  report(state, scene, contacts);
}

/// The falling scene settled with viscous damping (restitution 0.2, 8e-6 s steps), then rebuilt at rest with
/// the benchmark contact law: the compaction regime, where nearly every sphere carries contacts.
void BM_DenseBed(benchmark::State& state) {
  struct Pose {
    Vec3 x;
    Quat q;
  };
  static std::map<int, std::vector<Pose>> cache;  // settled poses per N, made once per process
  const int n = static_cast<int>(state.range(0));
  if (!cache.count(n)) {
    Scene settle = fallingScene(n, 2, 0.2, 0.0, 8e-6);
    for (int s = 0; s < 15000; ++s) settle.world->step();
    std::vector<Pose> poses;
    for (int c = 0; c < settle.world->numClumps(); ++c)
      poses.push_back({settle.world->position(c), settle.world->orientation(c)});
    cache[n] = poses;
  }
  // Storage 0: libdem's space-filling order (sorted at the first step, from the settled poses). 1: as
  // numbered, layer by layer: each thread's run of consecutive clumps is then a thin horizontal sheet of
  // the bed, 10 cells wide and ~4 clumps thin, unless the threads take slabs (docs/commands/run.md,
  // "Threads"). 2: as 0, with a shape per clump (a compacted mixture's stones): the same bits as 0. Law 1
  // (fifth argument): the contact law of tests/bench/gyratory_100mm.json's stones, restitution 0.3 and local
  // damping 0.3, whose viscous dashpots take the compaction's own branch of the contact kernel.
  const auto storage = state.range(2);
  const bool compaction_law = state.range(4) == 1;
  Scene scene = fallingScene(n, static_cast<int>(state.range(1)), compaction_law ? 0.3 : 1.0,
                             compaction_law ? 0.3 : 0.0, 2e-6, state.range(3) == 1 ? 0.0 : kPeerSkin,
                             storage != 1, storage == 2);
  for (int c = 0; c < scene.world->numClumps(); ++c) {
    const Pose& pose = cache[n][static_cast<size_t>(c)];
    scene.world->setPose(c, pose.x, pose.q);
    scene.world->setVelocity(c, Vec3::Zero(), Vec3::Zero());
  }
  int contacts = 0;
  for (auto _ : state) contacts = scene.world->step().contacts;
  report(state, scene, contacts);
}

/// Linear scaling: the falling scene of 1,000, 4,000 and 16,000 clumps (10 layers each, so the collision
/// rate per clump is the same) on one thread; sphere_steps/s must stay flat and mem/budget below 1.
void BM_FallingScaling(benchmark::State& state) {
  Scene scene = fallingScene(static_cast<int>(state.range(0)), 1);
  int contacts = 0;
  for (auto _ : state) contacts = scene.world->step().contacts;
  report(state, scene, contacts);
}

void args(benchmark::internal::Benchmark* b) {
  for (int n : {1000, 4000})
    for (int t : {1, 2})
      for (int skin : {0, 1}) b->Args({n, t, skin});
  b->Iterations(benchSteps())->Unit(benchmark::kMillisecond)->UseRealTime();
}

/// Dense bed: N, threads, storage (0 libdem's sort, 1 as numbered, 2 sorted with a shape per clump), skin
/// (0 the peers' 0.5 mm, 1 automatic), law (0 the peers', 1 the compaction's damped one).
void bedArgs(benchmark::internal::Benchmark* b) {
  for (int n : {1000, 4000})
    for (int t : {1, 2}) {
      for (int storage : {0, 1, 2}) b->Args({n, t, storage, 0, 0});
      b->Args({n, t, 0, 1, 0});
      b->Args({n, t, 2, 0, 1});
    }
  b->Iterations(benchSteps())->Unit(benchmark::kMillisecond)->UseRealTime();
}

}  // namespace

BENCHMARK(BM_FallingClumps)->Apply(args);
BENCHMARK(BM_DenseBed)->Apply(bedArgs);
BENCHMARK(BM_FallingScaling)
    ->Arg(1000)
    ->Arg(4000)
    ->Arg(16000)
    ->Iterations(benchSteps())
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

BENCHMARK_MAIN();
