// SPDX-License-Identifier: GPL-3.0-or-later
// libclump generators: speed against error. For every mesh (the shared real stones when present, the sample
// stones in data/stones, plus seeded 20k-face synthetic stones) and every generator, a clump of N = 10, 20,
// 40, 80, 150 spheres, measured by the independent yardstick (measure()). One core unless BENCH_THREADS says
// otherwise.
//
//   build-*/bin/bench_clump --benchmark_counters_tabular=true     Google Benchmark runs with counters
//   build-*/bin/bench_clump --benchmark_filter='Target/.*E22' --benchmark_min_time=0.01
//                                                                 the 12k-face timing case
//                                                                 (stone_E22, 12530 faces): IoU 0.90 / <= 40
//                                                                 spheres and IoU 0.95 / <= 150, process CPU
//                                                                 time
//   build-*/bin/bench_clump --table                               the closing-note tables: targets
//                                                                 (IoU 0.90 / <= 40, IoU 0.95 / <= 150)
//                                                                 and cover against edt at equal N
//
// Counters: iou, hausdorff_deq (two-sided Hausdorff / d_eq), symdiff (|mesh xor union| / |mesh|), spheres,
// gen_seconds (generation wall time, the search included), faces. The Target/ runs report process CPU time
// (the "under 2 s on one core" target is about CPU, and the machine is often shared) and are not pinned to
// one iteration, so --benchmark_min_time decides how often they repeat; the Generate/ runs do one iteration.
#include <benchmark/benchmark.h>

#include <clumpkit/clump/generate.hpp>
#include <clumpkit/clump/stones.hpp>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace cc = clumpkit::clump;

namespace {

struct BenchMesh {
  std::string name;
  cc::Mesh mesh;
  cc::MassProperties mass;
};

std::filesystem::path sharedMeshes() {
  if (const char* dir = std::getenv("CLUMPKIT_SHARED_MESHES")) return dir;
  return std::filesystem::path(CLUMPKIT_SHARED_DIR) / "data/meshes";
}

// The repository's sample stones (data/stones), found from this source file unless CLUMPKIT_STONES is set.
std::filesystem::path sampleStones() {
  if (const char* dir = std::getenv("CLUMPKIT_STONES")) return dir;
  return std::filesystem::path(__FILE__).parent_path().parent_path().parent_path() / "data/stones";
}

const std::vector<BenchMesh>& meshes() {
  static const std::vector<BenchMesh> list = [] {
    std::vector<BenchMesh> out;
    for (const char* file :
         {"stone_AAA.ply", "stone_E22.ply", "stone_E34.ply", "stone_073ac15d.ply", "regolith_particle_1.obj",
          "regolith_particle_2.obj", "regolith_particle_3.obj"}) {
      const auto path = sharedMeshes() / file;
      if (!std::filesystem::exists(path)) continue;
      try {
        cc::Mesh m = cc::loadMesh(path.string());
        cc::MassProperties mp = cc::computeMassProperties(m);
        out.push_back({file, std::move(m), mp});
      } catch (const std::exception& e) {
        std::fprintf(stderr, "bench_clump: skipping %s: %s\n", file, e.what());
      }
    }
    std::vector<std::filesystem::path> stones;
    std::error_code ec;
    for (const auto& entry : std::filesystem::directory_iterator(sampleStones(), ec)) {
      const std::string ext = entry.path().extension().string();
      if (ext == ".stl" || ext == ".obj" || ext == ".ply") stones.push_back(entry.path());
    }
    std::sort(stones.begin(), stones.end());
    for (const auto& path : stones) {
      try {
        cc::Mesh m = cc::loadMesh(path.string());
        cc::MassProperties mp = cc::computeMassProperties(m);
        out.push_back({path.filename().string(), std::move(m), mp});
      } catch (const std::exception& e) {
        std::fprintf(stderr, "bench_clump: skipping %s: %s\n", path.string().c_str(), e.what());
      }
    }
    for (cc::StoneKind kind :
         {cc::StoneKind::Crushed, cc::StoneKind::Elongated, cc::StoneKind::Flat, cc::StoneKind::Dented}) {
      cc::StoneOptions o;
      o.kind = kind;
      o.seed = 11;
      o.subdivisions = 5;  // 20480 faces
      cc::Mesh m = cc::makeStone(o);
      cc::MassProperties mp = cc::computeMassProperties(m);
      out.push_back({std::string("synthetic_") + cc::stoneKindName(kind), std::move(m), mp});
    }
    return out;
  }();
  return list;
}

int benchThreads() {
  const char* t = std::getenv("BENCH_THREADS");
  return t ? std::max(1, std::atoi(t)) : 1;
}

double symmetricDifference(const cc::Metrics& m) { return (1 + m.volume_ratio) * (1 - m.iou) / (1 + m.iou); }

// A clump of exactly n spheres (the IoU target is out of reach, so the search ends at the cap).
cc::GenerateResult exactlyN(const BenchMesh& mesh, cc::Method method, int n) {
  cc::GenerateOptions o;
  o.method = method;
  o.max_spheres = n;
  o.target_iou = 0.999;
  o.threads = benchThreads();
  return cc::generate(mesh.mesh, mesh.mass, o);
}

// Process CPU seconds: on a loaded machine wall time overstates the cost, and with one thread CPU time is
// what the "under 2 s on one core" target means.
double cpuSeconds() { return static_cast<double>(std::clock()) / CLOCKS_PER_SEC; }

cc::GenerateResult toTarget(const BenchMesh& mesh, cc::Method method, double iou, int cap) {
  cc::GenerateOptions o;
  o.method = method;
  o.max_spheres = cap;
  o.target_iou = iou;
  o.threads = benchThreads();
  return cc::generate(mesh.mesh, mesh.mass, o);
}

void setCounters(benchmark::State& state, const cc::GenerateResult& r) {
  state.counters["iou"] = r.metrics.iou;
  state.counters["hausdorff_deq"] = r.metrics.hausdorff / r.metrics.d_eq;
  state.counters["symdiff"] = symmetricDifference(r.metrics);
  state.counters["spheres"] = static_cast<double>(r.spheres.size());
  state.counters["gen_seconds"] = r.metrics.seconds;
}

void setFaces(benchmark::State& state, const BenchMesh& mesh) {
  state.counters["faces"] = static_cast<double>(mesh.mesh.F.rows());
}

void registerBenchmarks() {
  for (size_t m = 0; m < meshes().size(); ++m)
    for (cc::Method method : {cc::Method::Cover, cc::Method::Edt, cc::Method::Ferellec, cc::Method::Favier})
      for (int n : {10, 20, 40, 80, 150}) {
        const std::string name = std::string("Generate/") + cc::methodName(method) + "/" + meshes()[m].name +
                                 "/N=" + std::to_string(n);
        benchmark::RegisterBenchmark(name.c_str(),
                                     [m, method, n](benchmark::State& state) {
                                       cc::GenerateResult r;
                                       for (auto _ : state) r = exactlyN(meshes()[m], method, n);
                                       setCounters(state, r);
                                       setFaces(state, meshes()[m]);
                                     })
            ->Iterations(1)
            ->Unit(benchmark::kMillisecond);
      }
  for (size_t m = 0; m < meshes().size(); ++m)
    for (const auto& [iou, cap] : std::vector<std::pair<double, int>>{{0.90, 40}, {0.95, 150}}) {
      const std::string name =
          "Target/default/" + meshes()[m].name + "/IoU=" + std::to_string(iou).substr(0, 4);
      benchmark::RegisterBenchmark(name.c_str(),
                                   [m, iou = iou, cap = cap](benchmark::State& state) {
                                     cc::GenerateResult r;
                                     for (auto _ : state)
                                       r = toTarget(meshes()[m], cc::Method::Cover, iou, cap);
                                     setCounters(state, r);
                                     setFaces(state, meshes()[m]);
                                     state.counters["met"] =
                                         !r.reached_max_spheres && r.metrics.iou >= iou ? 1 : 0;
                                   })
          ->MeasureProcessCPUTime()
          ->Unit(benchmark::kMillisecond);
    }
}

// The closing-note tables, printed as Markdown.
int printTables() {
  std::printf("## Targets, default generator, %d thread(s)\n\n", benchThreads());
  std::printf(
      "| mesh | faces | IoU 0.90: N | IoU | H/d_eq | wall s | cpu s | IoU 0.95: N | IoU | H/d_eq | wall s | "
      "cpu s |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const BenchMesh& m : meshes()) {
    const double c0 = cpuSeconds();
    const cc::GenerateResult a = toTarget(m, cc::Method::Cover, 0.90, 40);
    const double c1 = cpuSeconds();
    const cc::GenerateResult b = toTarget(m, cc::Method::Cover, 0.95, 150);
    const double c2 = cpuSeconds();
    std::printf("| %s | %d | %zu%s | %.4f | %.3f | %.2f | %.2f | %zu%s | %.4f | %.3f | %.2f | %.2f |\n",
                m.name.c_str(), static_cast<int>(m.mesh.F.rows()), a.spheres.size(),
                a.reached_max_spheres ? " (cap)" : "", a.metrics.iou, a.metrics.hausdorff / a.metrics.d_eq,
                a.metrics.seconds, c1 - c0, b.spheres.size(), b.reached_max_spheres ? " (cap)" : "",
                b.metrics.iou, b.metrics.hausdorff / b.metrics.d_eq, b.metrics.seconds, c2 - c1);
    std::fflush(stdout);
  }
  std::printf("\n## Equal sphere count: every generator (symdiff = |mesh xor union| / |mesh|)\n\n");
  std::printf(
      "| mesh | N | method | IoU | symdiff | V_c/V | H/d_eq | mean/d_eq | inertia err | axis deg | wall s | "
      "cpu s |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  int cover_wins = 0, comparisons = 0;
  for (const BenchMesh& m : meshes()) {
    for (int n : {10, 20, 40, 80, 150}) {
      std::map<cc::Method, double> sd;
      for (cc::Method method :
           {cc::Method::Cover, cc::Method::Edt, cc::Method::Ferellec, cc::Method::Favier}) {
        const double c0 = cpuSeconds();
        const cc::GenerateResult r = exactlyN(m, method, n);
        const double cpu = cpuSeconds() - c0;
        const cc::Metrics& x = r.metrics;
        sd[method] = symmetricDifference(x);
        std::printf("| %s | %zu | %s | %.4f | %.4f | %.3f | %.3f | %.4f | %.3f | %.1f | %.2f | %.2f |\n",
                    m.name.c_str(), r.spheres.size(), cc::methodName(method), x.iou, sd[method],
                    x.volume_ratio, x.hausdorff / x.d_eq, x.mean_distance / x.d_eq, x.inertia_error,
                    x.axis_angle_deg, x.seconds, cpu);
        std::fflush(stdout);
      }
      ++comparisons;
      cover_wins += sd[cc::Method::Cover] < sd[cc::Method::Edt];
    }
  }
  std::printf("\ndefault beats edt in symmetric difference in %d of %d (mesh, N) pairs\n", cover_wins,
              comparisons);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  for (int i = 1; i < argc; ++i)
    if (std::strcmp(argv[i], "--table") == 0) return printTables();
  registerBenchmarks();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
