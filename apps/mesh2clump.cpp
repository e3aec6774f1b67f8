// SPDX-License-Identifier: GPL-3.0-or-later
// clumpkit mesh2clump: mesh (or a folder of meshes) -> clump template JSON + exports, with measured fidelity.
#include "clumpkit/clump/generate.hpp"
#include "clumpkit/clump/io.hpp"
#include "clumpkit/clump/mass_properties.hpp"
#include "clumpkit/clump/mesh.hpp"
#include "clumpkit/clump/mesh_check.hpp"
#include "clumpkit/compact/progress.hpp"
#include "clumpkit/compact/svg_plot.hpp"
#include "commands.hpp"

#include <omp.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

namespace clumpkit::app {

using namespace clumpkit::compact;  // progress lines, plots, the compaction layer

namespace {

namespace fs = std::filesystem;
namespace cc = clumpkit::clump;

struct Mesh2ClumpArgs {
  std::string input, output;
  std::string method = "default";
  double target_iou = 0.0;
  double target_hausdorff = 0.0;
  int max_spheres = 0;
  std::string min_radius;  // "R" (mesh units) or "Fdeq" (fraction of d_eq)
  std::uint64_t seed = 1;
  std::vector<std::string> exports;
  bool sweep = false;
  int sweep_max = 64;
  bool wrap = false;
  std::string units;
  double scale = 1.0;
  int threads = 0;
  bool quiet = false;
};

struct MinRadius {
  double value = 0.0;
  bool of_deq = false;
  double absolute(double d_eq) const { return of_deq ? value * d_eq : value; }
};

MinRadius parseMinRadius(const std::string& text) {
  MinRadius r;
  if (text.empty()) return r;
  std::string number = text;
  if (number.size() > 3 && number.compare(number.size() - 3, 3, "deq") == 0) {
    r.of_deq = true;
    number.resize(number.size() - 3);
  }
  try {
    std::size_t used = 0;
    r.value = std::stod(number, &used);
    if (used != number.size()) throw std::invalid_argument(text);
  } catch (const std::exception&) {
    throw InputError(
        "--min-radius: expected a length (e.g. 0.2) or a fraction of d_eq (e.g. 0.05deq), got '" + text +
        "'");
  }
  if (!(r.value >= 0) || !std::isfinite(r.value))
    throw InputError("--min-radius must be >= 0, got '" + text + "'");
  if (r.of_deq && r.value >= 0.5) throw InputError("--min-radius: a fraction of d_eq must be below 0.5");
  return r;
}

cc::Method parseMethod(const std::string& name) {
  try {
    return cc::methodFromName(name);
  } catch (const cc::Error& e) {
    throw InputError(std::string("--method: ") + e.what());
  }
}

std::vector<cc::ExportFormat> parseExports(const std::vector<std::string>& names) {
  std::vector<cc::ExportFormat> out;
  for (const auto& n : names) {
    try {
      out.push_back(cc::exportFormatFromName(n));
    } catch (const cc::Error& e) {
      throw InputError(std::string("--export: ") + e.what());
    }
  }
  return out;
}

bool isMeshFile(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext == ".stl" || ext == ".obj" || ext == ".ply" || ext == ".off";
}

std::string baseOf(const std::string& json_path) {
  fs::path p(json_path);
  if (p.extension() == ".json") p.replace_extension();
  return p.string();
}

std::string csvField(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c == '\n' ? ' ' : c);
  return out + "\"";
}

std::string g(double v, int digits = 17) {
  if (!std::isfinite(v)) return "nan";
  char buffer[40];
  std::snprintf(buffer, sizeof buffer, "%.*g", digits, v);
  return buffer;
}

// Everything needed for one conversion, validated before any file is touched.
struct Settings {
  cc::LoadOptions load;
  cc::RepairOptions repair;
  cc::GenerateOptions generate;
  MinRadius min_radius;
  std::string min_radius_text;
  std::vector<cc::ExportFormat> exports;
};

Settings makeSettings(const Mesh2ClumpArgs& a) {
  Settings s;
  s.load.units = a.units;
  s.load.scale = a.scale;
  s.repair.wrap = a.wrap;
  s.generate.method = parseMethod(a.method);
  s.generate.target_iou = a.target_iou;
  s.generate.target_hausdorff = a.target_hausdorff;
  s.generate.max_spheres = a.max_spheres;
  s.generate.seed = a.seed;
  s.generate.threads = a.threads > 0 ? a.threads : omp_get_max_threads();
  s.min_radius = parseMinRadius(a.min_radius);
  s.min_radius_text = a.min_radius;
  s.exports = parseExports(a.exports);
  return s;
}

struct Prepared {
  cc::Mesh mesh;
  cc::MeshReport before, after;
  cc::MassProperties mass;
  std::vector<std::string> warnings;
};

// Load, check, repair (or refuse), and the exact mass properties. Throws clump::Error naming the file.
Prepared prepare(const std::string& path, const Settings& s) {
  Prepared p;
  if (!fs::exists(path)) throw cc::Error(path + ": no such file");
  if (fs::is_directory(path)) throw cc::Error(path + ": is a folder, not a mesh file");
  const cc::Mesh loaded = cc::loadMesh(path, s.load);
  if (loaded.F.rows() == 0) throw cc::Error(path + ": the mesh has no faces");
  if (!loaded.V.allFinite()) throw cc::Error(path + ": NaN or infinite vertex coordinates");
  p.before = cc::checkMesh(loaded);
  p.mesh = cc::repairMesh(loaded, s.repair, path, &p.after);
  for (const auto& r : p.after.repairs) p.warnings.push_back(path + ": repaired: " + r);
  if (!p.after.closed || p.after.border_edges > 0)
    throw cc::Error(path + ": the mesh is open (" + std::to_string(p.after.border_edges) +
                    " border edges after repair); use --wrap to rebuild a closed surface");
  if (!(p.after.volume > 0)) throw cc::Error(path + ": zero or negative volume; not a solid");
  p.mass = cc::computeMassProperties(p.mesh);
  if (!(p.mass.volume > 0) || !std::isfinite(p.mass.volume))
    throw cc::Error(path + ": zero volume; not a solid");
  return p;
}

std::string optionsJson(const cc::GenerateOptions& o, const Settings& s, const Mesh2ClumpArgs& a) {
  nlohmann::json j;
  j["target_iou"] = o.target_iou;
  j["target_hausdorff"] = o.target_hausdorff;
  j["max_spheres"] = o.max_spheres;
  j["min_radius"] = o.min_radius;
  if (!s.min_radius_text.empty()) j["min_radius_arg"] = s.min_radius_text;
  j["wrap"] = a.wrap;
  if (!a.units.empty()) j["units_arg"] = a.units;
  if (a.scale != 1.0) j["scale"] = a.scale;
  return j.dump();
}

struct Converted {
  cc::GenerateResult result;
  std::vector<std::string> written;
  cc::ShapeDescriptors shape;
};

// One mesh to OUT.json (+ exports). Nothing is written unless every step before the writing succeeded.
Converted convertOne(const std::string& input, const std::string& out_json, const Settings& s,
                     const Mesh2ClumpArgs& a, Prepared* prepared_out, std::uint64_t seed, int threads) {
  Prepared p = prepare(input, s);
  cc::GenerateOptions go = s.generate;
  go.seed = seed;
  go.threads = threads;
  go.min_radius = s.min_radius.absolute(p.mass.d_eq);
  Converted c;
  c.shape = cc::computeShapeDescriptors(p.mesh, p.mass);
  try {
    c.result = cc::generate(p.mesh, p.mass, go);
  } catch (const cc::Error& e) {
    const std::string what = e.what();
    if (what.find(input) != std::string::npos) throw;
    throw cc::Error(input + ": " + what);  // every message names the file
  }
  if (c.result.spheres.empty()) throw cc::Error(input + ": the generator produced no sphere");

  cc::ClumpTemplate t;
  t.source_file = input;
  t.source_sha256 = cc::sha256File(input);
  t.units = p.mesh.units;
  t.mass = p.mass;
  t.spheres = c.result.spheres;
  t.metrics = c.result.metrics;
  t.method = cc::methodName(go.method);
  t.options_json = optionsJson(go, s, a);
  t.seed = seed;
  const std::string text = cc::clumpJsonText(t);  // validates before anything is written

  const fs::path parent = fs::path(out_json).parent_path();
  if (!parent.empty()) {
    std::error_code ec;
    fs::create_directories(parent, ec);
    if (!fs::is_directory(parent))
      throw cc::Error(out_json + ": cannot create the folder " + parent.string());
  }
  const std::string base = baseOf(out_json);
  for (cc::ExportFormat f : s.exports)
    for (const auto& w : cc::exportClump(t, p.mesh, f, base)) c.written.push_back(w);
  cc::writeFileAtomically(out_json, text);
  c.written.insert(c.written.begin(), out_json);
  if (prepared_out) *prepared_out = std::move(p);
  return c;
}

void printReport(const std::string& input, const Prepared& p, const Converted& c, bool has_targets) {
  const cc::Metrics& m = c.result.metrics;
  const double d = p.mass.d_eq;
  std::printf("mesh2clump: %s\n", input.c_str());
  std::printf("  mesh     %d vertices, %d faces, units %s; %s, %s, %s, %d component(s)\n", p.after.vertices,
              p.after.faces, p.mesh.units.empty() ? "(as in the file)" : p.mesh.units.c_str(),
              p.after.closed ? "closed" : "open", p.after.manifold ? "manifold" : "non-manifold",
              p.after.outward_oriented ? "outward" : "not outward", p.after.components);
  std::printf("  mass     volume %.10g  d_eq %.6g  centroid (%.6g, %.6g, %.6g)\n", p.mass.volume, d,
              p.mass.centroid.x(), p.mass.centroid.y(), p.mass.centroid.z());
  std::printf("           principal moments per density %.6g %.6g %.6g\n", p.mass.principal_moments.x(),
              p.mass.principal_moments.y(), p.mass.principal_moments.z());
  std::printf("  shape    elongation I/L %.3f  flatness S/I %.3f  sphericity %.3f  convexity %.3f\n",
              c.shape.elongation, c.shape.flatness, c.shape.sphericity, c.shape.convexity);
  std::printf(
      "  clump    %d spheres  IoU %.4f  volume ratio %.4f  Hausdorff %.4g (%.4f d_eq)  mean distance "
      "%.4g (%.4f d_eq)\n",
      m.n_spheres, m.iou, m.volume_ratio, m.hausdorff, m.hausdorff / d, m.mean_distance, m.mean_distance / d);
  std::printf("           inertia error %.4f  axis angle %.3f deg  min radius %.4g (%.4f d_eq)  %.3f s\n",
              m.inertia_error, m.axis_angle_deg, m.min_radius, m.min_radius / d, m.seconds);
  if (m.union_mass.volume > 0)
    std::printf("  union    volume %.6g  principal moments per density %.6g %.6g %.6g\n", m.union_mass.volume,
                m.union_mass.principal_moments.x(), m.union_mass.principal_moments.y(),
                m.union_mass.principal_moments.z());
  if (c.result.reached_max_spheres && has_targets)
    std::printf(
        "  note     the sphere cap was reached before every target was met (values above are achieved)\n");
  for (const auto& w : c.written) std::printf("  wrote    %s\n", w.c_str());
}

// --sweep: every generator, sphere caps 1, 2, 4, ... up to --sweep-max.
void runSweep(const Mesh2ClumpArgs& a, const Settings& s, const Prepared& p) {
  std::vector<int> caps;
  for (int n = 1; n < a.sweep_max; n *= 2) caps.push_back(n);
  caps.push_back(a.sweep_max);
  const cc::Method methods[] = {cc::Method::Cover, cc::Method::Edt, cc::Method::Ferellec, cc::Method::Favier};
  const double d = p.mass.d_eq;
  std::string csv =
      "method,max_spheres,n_spheres,iou,volume_ratio,hausdorff,hausdorff_over_deq,mean_distance,inertia_"
      "error,"
      "axis_angle_deg,seconds,status\n";
  std::vector<PlotSeries> iou, hausdorff, seconds;
  Progress progress("sweep", static_cast<std::int64_t>(caps.size() * 4), "runs");
  std::int64_t done = 0;
  for (cc::Method method : methods) {
    PlotSeries si{cc::methodName(method), {}, {}}, sh = si, ss = si;
    for (int cap : caps) {
      cc::GenerateOptions go = s.generate;
      go.method = method;
      go.max_spheres = cap;
      go.target_iou = 0.999;  // unreachable on purpose: each run uses up to `cap` spheres
      go.target_hausdorff = 0.0;
      go.min_radius = s.min_radius.absolute(d);
      std::string row = std::string(cc::methodName(method)) + "," + std::to_string(cap) + ",";
      try {
        const cc::GenerateResult r = cc::generate(p.mesh, p.mass, go);
        const cc::Metrics& m = r.metrics;
        row += std::to_string(m.n_spheres) + "," + g(m.iou) + "," + g(m.volume_ratio) + "," + g(m.hausdorff) +
               "," + g(m.hausdorff / d) + "," + g(m.mean_distance) + "," + g(m.inertia_error) + "," +
               g(m.axis_angle_deg) + "," + g(m.seconds) + ",ok\n";
        if (m.n_spheres > 0) {
          si.x.push_back(m.n_spheres), si.y.push_back(m.iou);
          sh.x.push_back(m.n_spheres), sh.y.push_back(m.hausdorff / d);
          ss.x.push_back(m.n_spheres), ss.y.push_back(m.seconds);
        }
      } catch (const std::exception& e) {
        row += ",,,,,,,,," + csvField(std::string("error: ") + e.what()) + "\n";
      }
      csv += row;
      progress.update(++done, cc::methodName(method));
    }
    iou.push_back(si), hausdorff.push_back(sh), seconds.push_back(ss);
  }
  progress.finish();
  const std::string base = baseOf(a.output);
  PlotOptions o1{"IoU against sphere count: " + fs::path(a.input).filename().string(), "spheres", "IoU", true,
                 false};
  PlotOptions o2{"Hausdorff distance / d_eq", "spheres", "Hausdorff / d_eq", true, true};
  PlotOptions o3{"Generation time", "spheres", "seconds", true, true};
  cc::writeFileAtomically(base + ".sweep.csv", csv);
  cc::writeFileAtomically(base + ".sweep.svg", svgStackedPlots({iou, hausdorff, seconds}, {o1, o2, o3}));
  std::printf("  wrote    %s.sweep.csv\n  wrote    %s.sweep.svg\n", base.c_str(), base.c_str());
}

// Returns the number of stones that failed.
int runFolder(const Mesh2ClumpArgs& a, const Settings& s) {
  std::vector<fs::path> files;
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(a.input, ec);
       !ec && it != fs::recursive_directory_iterator(); it.increment(ec))
    if (it->is_regular_file() && isMeshFile(it->path())) files.push_back(fs::relative(it->path(), a.input));
  if (ec) throw InputError(a.input + ": cannot list the folder: " + ec.message());
  if (files.empty()) throw InputError(a.input + ": no .stl, .obj, .ply or .off files in this folder");
  std::sort(files.begin(), files.end(),
            [](const fs::path& x, const fs::path& y) { return x.generic_string() < y.generic_string(); });
  std::map<std::string, int> stems;
  for (const auto& f : files) ++stems[fs::path(f).replace_extension().generic_string()];

  fs::create_directories(a.output, ec);
  if (!fs::is_directory(a.output)) throw InputError(a.output + ": cannot create the output folder");

  const int n = static_cast<int>(files.size());
  std::vector<std::string> rows(files.size());
  std::atomic<int> failed{0};
  std::int64_t done = 0;
  Progress progress("mesh2clump", n, "stones");
  const int threads = a.threads > 0 ? a.threads : omp_get_max_threads();
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads)
  for (int i = 0; i < n; ++i) {
    const fs::path& rel = files[static_cast<std::size_t>(i)];
    const std::string stem = fs::path(rel).replace_extension().generic_string();
    const std::string out_json =
        (fs::path(a.output) / (stems.at(stem) > 1 ? rel.generic_string() + ".json" : stem + ".json"))
            .string();
    std::string row = csvField(rel.generic_string()) + ",";
    try {
      // Stone i (in sorted order) uses seed S + i, whatever the thread count: rerun it alone with that seed.
      const Converted c = convertOne((fs::path(a.input) / rel).string(), out_json, s, a, nullptr,
                                     a.seed + static_cast<std::uint64_t>(i), 1);
      const cc::Metrics& m = c.result.metrics;
      row += std::to_string(m.n_spheres) + "," + g(m.iou) + "," + g(m.hausdorff) + "," + g(m.seconds) + "," +
             (c.result.reached_max_spheres ? "warning: sphere cap reached before the targets" : "ok");
    } catch (const std::exception& e) {
      row += ",,,," + csvField(std::string("error: ") + e.what());
      ++failed;
    }
    rows[static_cast<std::size_t>(i)] = row;
#pragma omp critical(mesh2clump_progress)
    progress.update(++done, rel.filename().string());
  }
  progress.finish(std::to_string(n - failed.load()) + " ok, " + std::to_string(failed.load()) + " failed");
  std::string csv = "file,spheres,iou,hausdorff,seconds,status\n";
  for (const auto& r : rows) csv += r + "\n";
  const std::string summary = (fs::path(a.output) / "summary.csv").string();
  cc::writeFileAtomically(summary, csv);
  std::printf("mesh2clump: %d stones, %d ok, %d failed; summary %s\n", n, n - failed.load(), failed.load(),
              summary.c_str());
  return failed.load();
}

void run(const Mesh2ClumpArgs& a) {
  const Settings s = makeSettings(a);  // bad arguments are reported before any file is read
  if (fs::is_directory(a.input)) {
    if (a.sweep) throw InputError("--sweep takes one mesh file, not a folder");
    const int failed = runFolder(a, s);
    if (failed > 0)
      throw InputError(std::to_string(failed) + " stone(s) failed; see " +
                       (fs::path(a.output) / "summary.csv").string());
    return;
  }
  Prepared p;
  const Converted c = convertOne(a.input, a.output, s, a, &p, a.seed, s.generate.threads);
  for (const auto& w : p.warnings) std::fprintf(stderr, "clumpkit: warning: %s\n", w.c_str());
  for (const auto& w : c.result.warnings)
    std::fprintf(stderr, "clumpkit: warning: %s: %s\n", a.input.c_str(), w.c_str());
  const bool has_targets = a.target_iou > 0 || a.target_hausdorff > 0;
  printReport(a.input, p, c, has_targets);
  if (a.sweep) runSweep(a, s, p);
}

}  // namespace

void setupMesh2Clump(CLI::App& sub) {
  auto args = std::make_shared<Mesh2ClumpArgs>();
  sub.description(
      "Convert a closed triangle mesh (STL, OBJ, PLY, OFF) into a clump template: the fewest spheres that "
      "meet\n"
      "every target given, the mesh's exact mass properties and measured fidelity (IoU, Hausdorff, ...).\n"
      "Without targets the generator aims at IoU 0.9.\n"
      "\n"
      "INPUT may be a folder: every .stl/.obj/.ply/.off below it is converted on all cores (--threads) into\n"
      "-o DIR (mirroring sub-folders), with a progress line and DIR/summary.csv "
      "(file,spheres,iou,hausdorff,\n"
      "seconds,status; hausdorff in mesh units). Files are sorted by path and file i uses seed S+i, so "
      "results\n"
      "do not depend on the thread count. A failing stone gets status \"error: ...\" and the rest go on.\n"
      "\n"
      "Outputs: OUT.json (format clumpkit-clump v1) and, with --export, OUT.csv, OUT.yade.txt,\n"
      "OUT.liggghts.txt, OUT.p3dat, OUT.spheres.vtu + OUT.mesh.vtu. --sweep also writes OUT.sweep.csv and\n"
      "OUT.sweep.svg (every generator, sphere caps 1, 2, 4, ... --sweep-max). Files are written atomically.\n"
      "\n"
      "Exit codes: 0 success (also when --max-spheres stopped short of a target: a warning gives the "
      "achieved\n"
      "values); 2 bad arguments or bad input (missing, empty, truncated or garbage file, NaN coordinates, "
      "zero\n"
      "volume, open mesh without --wrap), and nothing is written; in folder mode 2 when any stone failed.");
  sub.add_option("input", args->input, "Mesh file, or a folder of meshes")->required();
  sub.add_option("-o,--output", args->output, "Output JSON file (or output folder when INPUT is a folder)")
      ->required();
  sub.add_option("--method", args->method, "Generator: default, edt, ferellec, favier")
      ->capture_default_str();
  sub.add_option("--target-iou", args->target_iou, "Stop at this IoU against the mesh, in (0, 1)")
      ->check(CLI::Range(0.0, 0.9999));
  sub.add_option("--target-hausdorff", args->target_hausdorff,
                 "Stop at this two-sided Hausdorff distance, as a fraction of d_eq (e.g. 0.05)")
      ->check(CLI::PositiveNumber);
  sub.add_option("--max-spheres", args->max_spheres, "Never use more spheres than this")
      ->check(CLI::Range(1, 100000));
  sub.add_option("--min-radius", args->min_radius,
                 "Smallest sphere radius: a length in mesh units (0.2) or a fraction of d_eq with the suffix "
                 "'deq' (0.05deq)");
  sub.add_option("--seed", args->seed, "Random seed (same input and seed give the same clump)")
      ->capture_default_str();
  sub.add_option("--export", args->exports, "Comma-separated extra formats: csv, yade, liggghts, pfc, vtu")
      ->delimiter(',');
  sub.add_flag("--sweep", args->sweep, "Also run every generator over a range of sphere counts (CSV + SVG)");
  sub.add_option("--sweep-max", args->sweep_max, "Largest sphere cap of the sweep")
      ->check(CLI::Range(1, 2000))
      ->capture_default_str();
  sub.add_flag("--wrap", args->wrap,
               "Rebuild a watertight surface (CGAL alpha wrap) for broken or open scans");
  sub.add_option("--units", args->units, "The file's length unit (recorded in the output)")
      ->check(CLI::IsMember({"mm", "m"}));
  sub.add_option("--scale", args->scale, "Multiply every coordinate by F after loading")
      ->check(CLI::PositiveNumber);
  sub.add_option("--threads", args->threads, "Threads (0 = all cores)")->check(CLI::Range(0, 1024));
  sub.callback([args] { run(*args); });
}

}  // namespace clumpkit::app
