// SPDX-License-Identifier: GPL-3.0-or-later
// clumpkit make-stones: a seeded library of synthetic stones of known volume (STL, OBJ, PLY) plus a manifest.
#include "clumpkit/clump/io.hpp"
#include "clumpkit/clump/mass_properties.hpp"
#include "clumpkit/clump/stones.hpp"
#include "commands.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

namespace clumpkit::app {

namespace {

struct MakeStonesArgs {
  std::string out_dir;
  int count = 8;
  std::uint64_t seed = 1;
  std::vector<std::string> kinds = {"crushed", "elongated", "flat", "dented"};
  std::string size = "5:20";
  std::vector<std::string> formats = {"stl", "obj", "ply"};
  bool every_format = false;
  std::string units = "mm";
  int subdivisions = 4;
  double roughness = -1.0;
};

std::string g17(double v) {
  char buffer[40];
  std::snprintf(buffer, sizeof buffer, "%.17g", v);
  return buffer;
}

void parseSizeRange(const std::string& text, double* lo, double* hi) {
  const auto colon = text.find(':');
  try {
    std::size_t used = 0;
    *lo = std::stod(text.substr(0, colon), &used);
    if (used != text.substr(0, colon).size()) throw std::invalid_argument(text);
    *hi = *lo;
    if (colon != std::string::npos) {
      const std::string second = text.substr(colon + 1);
      *hi = std::stod(second, &used);
      if (used != second.size()) throw std::invalid_argument(text);
    }
  } catch (const std::exception&) {
    throw InputError("--size: expected SIZE or MIN:MAX (numbers), got '" + text + "'");
  }
  if (!(*lo > 0) || !(*hi >= *lo) || !std::isfinite(*hi))
    throw InputError("--size: need 0 < MIN <= MAX, got '" + text + "'");
}

void run(const MakeStonesArgs& a) {
  namespace fs = std::filesystem;
  namespace cc = clumpkit::clump;
  if (a.count < 1) throw InputError("--count must be at least 1");
  if (a.kinds.empty()) throw InputError("--kinds is empty");
  if (a.formats.empty()) throw InputError("--formats is empty");
  std::vector<cc::StoneKind> kinds;
  for (const auto& k : a.kinds) kinds.push_back(cc::stoneKindFromName(k));
  for (const auto& f : a.formats)
    if (f != "stl" && f != "obj" && f != "ply" && f != "off")
      throw InputError("--formats: unknown format '" + f + "' (expected stl, obj, ply or off)");
  double size_lo = 0, size_hi = 0;
  parseSizeRange(a.size, &size_lo, &size_hi);

  std::error_code ec;
  fs::create_directories(a.out_dir, ec);
  if (ec || !fs::is_directory(a.out_dir)) throw InputError(a.out_dir + ": cannot create the output folder");

  std::string manifest =
      "file,kind,seed,size,units,vertices,faces,volume,d_eq,elongation,flatness,sphericity,convexity\n";
  std::printf("%-28s %-10s %8s %6s %14s %10s %6s %6s %6s\n", "file", "kind", "size", "faces", "volume",
              "d_eq", "I/L", "S/I", "conv");
  for (int i = 0; i < a.count; ++i) {
    cc::StoneOptions o;
    o.kind = kinds[static_cast<std::size_t>(i) % kinds.size()];
    o.seed = cc::stoneSeed(a.seed, static_cast<std::uint64_t>(i));
    const double u =
        static_cast<double>(cc::stoneSeed(o.seed, 0xA11CEull) >> 11) * (1.0 / 9007199254740992.0);
    o.size = size_lo + (size_hi - size_lo) * u;
    o.subdivisions = a.subdivisions;
    o.roughness = a.roughness;
    o.units = a.units;
    const cc::Mesh exact = cc::makeStone(o);

    std::vector<std::string> exts;
    if (a.every_format)
      exts = a.formats;
    else
      exts.push_back(a.formats[static_cast<std::size_t>(i) % a.formats.size()]);
    char stem[64];
    std::snprintf(stem, sizeof stem, "stone_%02d_%s", i + 1, cc::stoneKindName(o.kind));
    for (const auto& ext : exts) {
      const std::string name = std::string(stem) + "." + ext;
      // Binary STL stores float32: round first, so the reported volume is exactly that of the file.
      cc::Mesh mesh = exact;
      if (ext == "stl") mesh.V = exact.V.cast<float>().cast<double>();
      const cc::MassProperties mp = cc::computeMassProperties(mesh);
      const cc::ShapeDescriptors sd = cc::computeShapeDescriptors(mesh, mp);
      cc::writeMesh(mesh, (fs::path(a.out_dir) / name).string());
      manifest += name + "," + cc::stoneKindName(o.kind) + "," + std::to_string(o.seed) + "," + g17(o.size) +
                  "," + a.units + "," + std::to_string(mesh.V.rows()) + "," + std::to_string(mesh.F.rows()) +
                  "," + g17(mp.volume) + "," + g17(mp.d_eq) + "," + g17(sd.elongation) + "," +
                  g17(sd.flatness) + "," + g17(sd.sphericity) + "," + g17(sd.convexity) + "\n";
      std::printf("%-28s %-10s %8.3f %6lld %14.6g %10.5g %6.3f %6.3f %6.3f\n", name.c_str(),
                  cc::stoneKindName(o.kind), o.size, static_cast<long long>(mesh.F.rows()), mp.volume,
                  mp.d_eq, sd.elongation, sd.flatness, sd.convexity);
    }
  }
  const std::string manifest_path = (fs::path(a.out_dir) / "stones.csv").string();
  cc::writeFileAtomically(manifest_path, manifest);
  std::printf("wrote %d stones and %s (volumes in %s^3, exact for the written meshes)\n", a.count,
              manifest_path.c_str(), a.units.c_str());
}

}  // namespace

void setupMakeStones(CLI::App& sub) {
  auto args = std::make_shared<MakeStonesArgs>();
  sub.description(
      "Generate a seeded library of synthetic stones: closed, manifold, outward-oriented triangle meshes "
      "whose\n"
      "exact volume is reported (divergence theorem). Stone i has kind KINDS[i mod n] and is written as\n"
      "FORMATS[i mod m] (or in every format with --every-format). A manifest stones.csv lists file, kind,\n"
      "seed, size, faces, volume, d_eq and shape descriptors. Same seed and options give identical files.\n"
      "Exit code 0 on success, 2 on bad arguments.");
  sub.add_option("-o,--output", args->out_dir, "Output folder (created if missing)")->required();
  sub.add_option("--count", args->count, "Number of stones")->capture_default_str();
  sub.add_option("--seed", args->seed, "Base seed; each stone gets its own seed from it")
      ->capture_default_str();
  sub.add_option("--kinds", args->kinds, "Comma-separated kinds: crushed, elongated, flat, dented")
      ->delimiter(',')
      ->capture_default_str();
  sub.add_option(
         "--size", args->size,
         "Longest extent L of each stone, in --units: SIZE, or MIN:MAX for sizes drawn uniformly (seeded)")
      ->capture_default_str();
  sub.add_option("--formats", args->formats, "Comma-separated mesh formats: stl (binary), obj, ply, off")
      ->delimiter(',')
      ->capture_default_str();
  sub.add_flag("--every-format", args->every_format, "Write every stone in every listed format");
  sub.add_option("--units", args->units, "Length unit of the coordinates")
      ->check(CLI::IsMember({"mm", "m"}))
      ->capture_default_str();
  sub.add_option("--subdivisions", args->subdivisions, "Icosphere levels: 20*4^n faces (3: 1280, 4: 5120)")
      ->check(CLI::Range(1, 7))
      ->capture_default_str();
  sub.add_option("--roughness", args->roughness,
                 "RMS relative surface roughness (negative: the kind's default)")
      ->capture_default_str();
  sub.callback([args] { run(*args); });
}

}  // namespace clumpkit::app
