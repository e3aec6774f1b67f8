// SPDX-License-Identifier: GPL-3.0-or-later
// Method dispatch and the stop-at-error search: the fewest spheres whose measured metrics meet every
// target the user gave. Sphere counts are searched by doubling and bisection; the cover generator's own
// grid estimates screen candidates so that measure() (independent of any generator grid) only confirms.
#include "clumpkit/clump/generate.hpp"

#include "generators/generators.hpp"
#include "metrics_internal.hpp"
#include "signed_distance.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <sstream>

namespace clumpkit::clump {

const char* methodName(Method method) {
  switch (method) {
    case Method::Cover:
      return "default";
    case Method::Edt:
      return "edt";
    case Method::Ferellec:
      return "ferellec";
    case Method::Favier:
      return "favier";
  }
  return "unknown";
}

Method methodFromName(const std::string& name) {
  if (name == "default" || name == "cover") return Method::Cover;
  if (name == "edt") return Method::Edt;
  if (name == "ferellec") return Method::Ferellec;
  if (name == "favier") return Method::Favier;
  throw Error("unknown method '" + name + "' (expected default, edt, ferellec or favier)");
}

namespace {

constexpr double kDefaultTargetIou = 0.9;

int defaultCap(Method method) {
  switch (method) {
    case Method::Cover:
      return 300;
    case Method::Edt:
      return 400;
    case Method::Ferellec:
      return 400;
    case Method::Favier:
      return 60;
  }
  return 300;
}

void validate(const GenerateOptions& o) {
  auto bad = [](const std::string& what) { throw Error("generate options: " + what); };
  if (!(o.target_iou >= 0 && o.target_iou < 1)) bad("target_iou must be in [0, 1)");
  if (!(o.target_hausdorff >= 0) || !std::isfinite(o.target_hausdorff)) bad("target_hausdorff must be >= 0");
  if (o.max_spheres < 0) bad("max_spheres must be >= 0");
  if (!(o.min_radius >= 0) || !std::isfinite(o.min_radius)) bad("min_radius must be >= 0");
  if (o.edt_div < 0 || (o.edt_div > 0 && o.edt_div < 5)) bad("edt_div must be at least 5");
  if (!(o.edt_overlap >= 0 && o.edt_overlap < 1)) bad("edt_overlap must be in [0, 1)");
  if (!(o.ferellec_dmin >= 0)) bad("ferellec_dmin must be >= 0");
  if (!(o.ferellec_pmax >= 0 && o.ferellec_pmax <= 1)) bad("ferellec_pmax must be in [0, 1]");
}

struct Evaluation {
  Spheres spheres;  // mesh frame
  Metrics metrics;  // only iou (and n_spheres) until `full`
  bool full = false;
  bool meets = false;
};

}  // namespace

GenerateResult generate(const Mesh& mesh, const MassProperties& mesh_mass, const GenerateOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  validate(options);
  const detail::LocalMesh local = detail::makeLocalMesh(mesh);
  const detail::SignedDistance sdf(local);
  const int threads = detail::threadCount(options.threads);
  const detail::GeneratorInput input{mesh_mass, options, local, sdf, threads};
  const int cap = options.max_spheres > 0 ? options.max_spheres : defaultCap(options.method);

  std::unique_ptr<detail::SphereSource> source;
  switch (options.method) {
    case Method::Cover:
      source = detail::makeCoverSource(input, cap);
      break;
    case Method::Edt:
      source = detail::makeEdtSource(input, cap);
      break;
    case Method::Ferellec:
      source = detail::makeFerellecSource(input, cap);
      break;
    case Method::Favier:
      source = detail::makeFavierSource(input, cap);
      break;
  }

  double target_iou = options.target_iou;
  const double target_hausdorff = options.target_hausdorff * mesh_mass.d_eq;
  if (target_iou <= 0 && target_hausdorff <= 0) target_iou = kDefaultTargetIou;

  // With an IoU target alone the search needs only the IoU, which iouLocal() gives bit-identical to
  // measure() at a fraction of its cost (no surface distances, no union mass properties); the full
  // measurement is made once, for the clump returned.
  std::map<int, Evaluation> evaluated;
  auto complete = [&](Evaluation& e) {
    if (e.full) return;
    e.metrics = detail::measureLocal(local, sdf, mesh_mass, e.spheres, MeasureOptions{}, threads);
    e.full = true;
  };
  auto evaluate = [&](int n) -> Evaluation& {
    auto it = evaluated.find(n);
    if (it != evaluated.end()) return it->second;
    Evaluation e;
    e.spheres = source->make(n);
    for (Sphere& s : e.spheres) s.center += local.origin;
    if (target_hausdorff > 0) {
      complete(e);
    } else {
      e.metrics.iou = detail::iouLocal(local, e.spheres, MeasureOptions{}, threads);
      e.metrics.n_spheres = static_cast<int>(e.spheres.size());
    }
    e.meets = !e.spheres.empty() && (target_iou <= 0 || e.metrics.iou >= target_iou) &&
              (target_hausdorff <= 0 || e.metrics.hausdorff <= target_hausdorff);
    return evaluated.emplace(n, std::move(e)).first->second;
  };
  // A generator's own grid estimate, corrected by the gap seen at the last measured count, rules a count
  // out without measuring it when it falls clearly short of the IoU target.
  double estimate_bias = 0.0, estimate_margin = 0.01;
  auto passes = [&](int n) {
    const double estimate = target_iou > 0 ? source->estimateIou(n) : -1.0;
    if (estimate >= 0 && estimate - estimate_bias < target_iou - estimate_margin) return false;
    const Evaluation& e = evaluate(n);
    if (estimate >= 0) {
      estimate_bias = estimate - e.metrics.iou;
      estimate_margin = 0.003;
    }
    return e.meets;
  };

  const int available = std::min(cap, source->maxCount());
  int lo = 0, hi = -1;  // lo fails (0 always does); hi meets
  if (available > 0) {
    int n = std::max(1, std::min(available, target_iou > 0 ? source->firstCountReaching(target_iou) / 2 : 1));
    while (true) {
      if (passes(n)) {
        hi = n;
        break;
      }
      lo = n;
      if (n >= available) break;
      n = std::min(available, std::max(n + 1, n * 2));
    }
    // Bisect to the fewest spheres; on large counts stop within 4 % (the metrics are not strictly monotone).
    while (hi > 0 && hi - lo > std::max(1, hi / 25)) {
      const int mid = lo + (hi - lo) / 2;
      if (passes(mid))
        hi = mid;
      else
        lo = mid;
    }
  }

  GenerateResult result;
  Evaluation* chosen = nullptr;
  if (hi > 0) {
    chosen = &evaluate(hi);
    complete(*chosen);
  } else {
    // No count met every target: return the best IoU seen (normally the largest clump) and say so.
    if (available > 0) evaluate(available);
    for (auto& [n, e] : evaluated)
      if (!e.spheres.empty() && (!chosen || e.metrics.iou > chosen->metrics.iou)) chosen = &e;
    if (chosen) complete(*chosen);
    result.reached_max_spheres = available >= cap;
    std::ostringstream w;
    if (chosen) {
      w << (result.reached_max_spheres ? "reached the sphere cap (" + std::to_string(cap) + ")"
                                       : std::string(methodName(options.method)) + " produced only " +
                                             std::to_string(available) + " spheres")
        << " before meeting every target: achieved IoU " << chosen->metrics.iou << ", Hausdorff "
        << chosen->metrics.hausdorff / mesh_mass.d_eq << " d_eq with " << chosen->spheres.size()
        << " spheres";
      if (target_iou > 0) w << " (target IoU " << target_iou << ")";
      if (target_hausdorff > 0) w << " (target Hausdorff " << options.target_hausdorff << " d_eq)";
    } else {
      w << methodName(options.method) << " produced no sphere for this mesh";
    }
    result.warnings.push_back(w.str());
  }
  if (chosen) {
    result.spheres = chosen->spheres;
    result.metrics = chosen->metrics;
  } else {
    result.metrics.d_eq = mesh_mass.d_eq;
  }
  result.metrics.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace clumpkit::clump
