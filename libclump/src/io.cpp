// SPDX-License-Identifier: GPL-3.0-or-later
// The clumpkit-clump JSON (written by hand for full 17-digit control, read and validated with nlohmann-json),
// SHA-256 of source files, and exports for other DEM codes. Every file goes through writeFileAtomically.
#include "clumpkit/clump/io.hpp"

#include "atomic_file.hpp"

#include <nlohmann/json.hpp>

#include <array>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

namespace clumpkit::clump {

namespace fs = std::filesystem;

// ---------------------------------------------------------------------------------------------- SHA-256
namespace {

class Sha256 {
 public:
  void update(const unsigned char* data, std::size_t n) {
    for (std::size_t i = 0; i < n; ++i) {
      block_[used_++] = data[i];
      if (used_ == 64) {
        compress();
        used_ = 0;
      }
    }
    bytes_ += n;
  }

  std::string hexDigest() {
    const std::uint64_t bits = bytes_ * 8;
    const unsigned char pad = 0x80, zero = 0;
    update(&pad, 1);
    while (used_ != 56) update(&zero, 1);
    unsigned char length[8];
    for (int i = 0; i < 8; ++i) length[i] = static_cast<unsigned char>(bits >> (56 - 8 * i));
    update(length, 8);
    std::string out;
    char hex[9];
    for (std::uint32_t word : h_) {
      std::snprintf(hex, sizeof hex, "%08x", word);
      out += hex;
    }
    return out;
  }

 private:
  static std::uint32_t rotr(std::uint32_t x, int n) { return (x >> n) | (x << (32 - n)); }

  void compress() {
    static constexpr std::uint32_t k[64] = {
        0x428a2f98, 0x71374491, 0xb5c0fbcf, 0xe9b5dba5, 0x3956c25b, 0x59f111f1, 0x923f82a4, 0xab1c5ed5,
        0xd807aa98, 0x12835b01, 0x243185be, 0x550c7dc3, 0x72be5d74, 0x80deb1fe, 0x9bdc06a7, 0xc19bf174,
        0xe49b69c1, 0xefbe4786, 0x0fc19dc6, 0x240ca1cc, 0x2de92c6f, 0x4a7484aa, 0x5cb0a9dc, 0x76f988da,
        0x983e5152, 0xa831c66d, 0xb00327c8, 0xbf597fc7, 0xc6e00bf3, 0xd5a79147, 0x06ca6351, 0x14292967,
        0x27b70a85, 0x2e1b2138, 0x4d2c6dfc, 0x53380d13, 0x650a7354, 0x766a0abb, 0x81c2c92e, 0x92722c85,
        0xa2bfe8a1, 0xa81a664b, 0xc24b8b70, 0xc76c51a3, 0xd192e819, 0xd6990624, 0xf40e3585, 0x106aa070,
        0x19a4c116, 0x1e376c08, 0x2748774c, 0x34b0bcb5, 0x391c0cb3, 0x4ed8aa4a, 0x5b9cca4f, 0x682e6ff3,
        0x748f82ee, 0x78a5636f, 0x84c87814, 0x8cc70208, 0x90befffa, 0xa4506ceb, 0xbef9a3f7, 0xc67178f2};
    std::uint32_t w[64];
    for (int i = 0; i < 16; ++i)
      w[i] = (std::uint32_t(block_[4 * i]) << 24) | (std::uint32_t(block_[4 * i + 1]) << 16) |
             (std::uint32_t(block_[4 * i + 2]) << 8) | std::uint32_t(block_[4 * i + 3]);
    for (int i = 16; i < 64; ++i) {
      const std::uint32_t s0 = rotr(w[i - 15], 7) ^ rotr(w[i - 15], 18) ^ (w[i - 15] >> 3);
      const std::uint32_t s1 = rotr(w[i - 2], 17) ^ rotr(w[i - 2], 19) ^ (w[i - 2] >> 10);
      w[i] = w[i - 16] + s0 + w[i - 7] + s1;
    }
    std::uint32_t a = h_[0], b = h_[1], c = h_[2], d = h_[3], e = h_[4], f = h_[5], g = h_[6], h = h_[7];
    for (int i = 0; i < 64; ++i) {
      const std::uint32_t s1 = rotr(e, 6) ^ rotr(e, 11) ^ rotr(e, 25);
      const std::uint32_t ch = (e & f) ^ (~e & g);
      const std::uint32_t t1 = h + s1 + ch + k[i] + w[i];
      const std::uint32_t s0 = rotr(a, 2) ^ rotr(a, 13) ^ rotr(a, 22);
      const std::uint32_t maj = (a & b) ^ (a & c) ^ (b & c);
      const std::uint32_t t2 = s0 + maj;
      h = g, g = f, f = e, e = d + t1, d = c, c = b, b = a, a = t1 + t2;
    }
    h_[0] += a, h_[1] += b, h_[2] += c, h_[3] += d, h_[4] += e, h_[5] += f, h_[6] += g, h_[7] += h;
  }

  std::array<std::uint32_t, 8> h_ = {0x6a09e667, 0xbb67ae85, 0x3c6ef372, 0xa54ff53a,
                                     0x510e527f, 0x9b05688c, 0x1f83d9ab, 0x5be0cd19};
  std::array<unsigned char, 64> block_{};
  std::size_t used_ = 0;
  std::uint64_t bytes_ = 0;
};

}  // namespace

std::string sha256File(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot open for reading");
  Sha256 sha;
  std::vector<char> buffer(1 << 16);
  while (in) {
    in.read(buffer.data(), static_cast<std::streamsize>(buffer.size()));
    const std::streamsize got = in.gcount();
    if (got > 0)
      sha.update(reinterpret_cast<const unsigned char*>(buffer.data()), static_cast<std::size_t>(got));
  }
  if (in.bad()) throw Error(path + ": read error");
  return sha.hexDigest();
}

std::string sha256Hex(const std::string& data) {
  Sha256 sha;
  sha.update(reinterpret_cast<const unsigned char*>(data.data()), data.size());
  return sha.hexDigest();
}

// ------------------------------------------------------------------------------------- atomic writing
// mkstemp next to the target, fsync, rename: readers see the old file or the whole new one.
void writeFileAtomically(const std::string& path, const std::string& content) {
  detail::writeFileAtomically(path, content);
}

// ------------------------------------------------------------------------------------ JSON writing
namespace {

std::string num(double v) {
  if (!std::isfinite(v)) return "null";
  char buffer[40];
  std::snprintf(buffer, sizeof buffer, "%.17g", v);
  return buffer;
}

std::string quoted(const std::string& s) { return nlohmann::json(s).dump(); }

std::string vec3(const Eigen::Vector3d& v) {
  return "[" + num(v.x()) + ", " + num(v.y()) + ", " + num(v.z()) + "]";
}

std::string rows3(const Eigen::Matrix3d& m, const std::string& indent) {
  std::string out = "[";
  for (int i = 0; i < 3; ++i) {
    out += (i ? ",\n" + indent + " " : "") + vec3(m.row(i).transpose());
  }
  return out + "]";
}

std::string massJson(const MassProperties& mp, const std::string& indent) {
  const std::string in2 = indent + "  ";
  std::string out = "{\n";
  out += in2 + "\"volume\": " + num(mp.volume) + ",\n";
  out += in2 + "\"centroid\": " + vec3(mp.centroid) + ",\n";
  out += in2 + "\"inertia_per_density\": " + rows3(mp.inertia, in2 + std::string(23, ' ')) + ",\n";
  out += in2 + "\"principal_moments_per_density\": " + vec3(mp.principal_moments) + ",\n";
  // One axis per row, in the order of the moments (the transpose of the column matrix in memory).
  out +=
      in2 + "\"principal_axes\": " + rows3(mp.principal_axes.transpose(), in2 + std::string(18, ' ')) + "\n";
  return out + indent + "}";
}

}  // namespace

std::string clumpJsonText(const ClumpTemplate& clump) {
  nlohmann::json options;
  try {
    options = nlohmann::json::parse(clump.options_json.empty() ? std::string("{}") : clump.options_json);
  } catch (const nlohmann::json::exception& e) {
    throw Error(std::string("generator options are not valid JSON: ") + e.what());
  }
  if (!options.is_object()) throw Error("generator options must be a JSON object");

  const Metrics& m = clump.metrics;
  std::string out = "{\n";
  out += "  \"format\": \"clumpkit-clump\",\n  \"version\": 1,\n";
  out += "  \"source\": {\"file\": " + quoted(clump.source_file) +
         ", \"sha256\": " + quoted(clump.source_sha256) + ", \"units\": " + quoted(clump.units) + "},\n";
  out += "  \"mass_properties\": " + massJson(clump.mass, "  ") + ",\n";
  out += "  \"spheres\": [";
  for (std::size_t i = 0; i < clump.spheres.size(); ++i) {
    const Sphere& s = clump.spheres[i];
    out += std::string(i ? "," : "") + "\n    {\"center\": " + vec3(s.center) +
           ", \"radius\": " + num(s.radius) + "}";
  }
  out += clump.spheres.empty() ? "],\n" : "\n  ],\n";
  out += "  \"metrics\": {\"iou\": " + num(m.iou) + ", \"volume_ratio\": " + num(m.volume_ratio) +
         ", \"hausdorff\": " + num(m.hausdorff) + ", \"mean_distance\": " + num(m.mean_distance) +
         ",\n              \"d_eq\": " + num(m.d_eq) + ", \"inertia_error\": " + num(m.inertia_error) +
         ", \"axis_angle_deg\": " + num(m.axis_angle_deg) + ", \"min_radius\": " + num(m.min_radius) +
         ",\n              \"n_spheres\": " + std::to_string(m.n_spheres) +
         ", \"seconds\": " + num(m.seconds) + "},\n";
  if (m.union_mass.volume > 0.0)
    out += "  \"union_mass_properties\": " + massJson(m.union_mass, "  ") + ",\n";
  out += "  \"generator\": {\"method\": " + quoted(clump.method) + ", \"options\": " + options.dump() +
         ", \"seed\": " + std::to_string(clump.seed) + "}\n}\n";
  return out;
}

void writeClumpJson(const ClumpTemplate& clump, const std::string& path) {
  writeFileAtomically(path, clumpJsonText(clump));
}

// ------------------------------------------------------------------------------------ JSON reading
namespace {

using nlohmann::json;

class Reader {
 public:
  explicit Reader(std::string file) : file_(std::move(file)) {}

  [[noreturn]] void fail(const std::string& field, const std::string& problem) const {
    throw Error(file_ + ": field '" + field + "' " + problem);
  }

  const json& member(const json& object, const std::string& parent, const char* key) const {
    const std::string field = parent.empty() ? key : parent + "." + key;
    if (!object.is_object()) fail(parent, "must be an object");
    auto it = object.find(key);
    if (it == object.end()) fail(field, "is missing");
    return *it;
  }

  std::string string(const json& object, const std::string& parent, const char* key) const {
    const json& v = member(object, parent, key);
    if (!v.is_string()) fail(join(parent, key), "must be a string");
    return v.get<std::string>();
  }

  // Numbers; `null` (written for a value that was not finite) reads back as NaN when allowed.
  double number(const json& v, const std::string& field, bool allow_null = false) const {
    if (allow_null && v.is_null()) return std::numeric_limits<double>::quiet_NaN();
    if (!v.is_number()) fail(field, "must be a number");
    const double d = v.get<double>();
    if (!std::isfinite(d)) fail(field, "must be finite");
    return d;
  }
  double number(const json& object, const std::string& parent, const char* key,
                bool allow_null = false) const {
    return number(member(object, parent, key), join(parent, key), allow_null);
  }

  Eigen::Vector3d vector3(const json& v, const std::string& field) const {
    if (!v.is_array() || v.size() != 3) fail(field, "must be an array of 3 numbers");
    Eigen::Vector3d out;
    for (int i = 0; i < 3; ++i) out[i] = number(v[i], field + "[" + std::to_string(i) + "]");
    return out;
  }

  Eigen::Matrix3d matrix3(const json& v, const std::string& field) const {
    if (!v.is_array() || v.size() != 3) fail(field, "must be an array of 3 rows of 3 numbers");
    Eigen::Matrix3d out;
    for (int i = 0; i < 3; ++i) out.row(i) = vector3(v[i], field + "[" + std::to_string(i) + "]").transpose();
    return out;
  }

  MassProperties mass(const json& object, const std::string& field) const {
    MassProperties mp;
    mp.volume = number(object, field, "volume");
    if (!(mp.volume > 0)) fail(field + ".volume", "must be positive");
    mp.centroid = vector3(member(object, field, "centroid"), field + ".centroid");
    mp.inertia = matrix3(member(object, field, "inertia_per_density"), field + ".inertia_per_density");
    mp.principal_moments = vector3(member(object, field, "principal_moments_per_density"),
                                   field + ".principal_moments_per_density");
    mp.principal_axes =
        matrix3(member(object, field, "principal_axes"), field + ".principal_axes").transpose();
    mp.d_eq = std::cbrt(6.0 * mp.volume / 3.14159265358979323846);
    return mp;
  }

  static std::string join(const std::string& parent, const char* key) {
    return parent.empty() ? std::string(key) : parent + "." + key;
  }

 private:
  std::string file_;
};

}  // namespace

ClumpTemplate readClumpJson(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot open for reading");
  std::stringstream buffer;
  buffer << in.rdbuf();
  json doc;
  try {
    doc = json::parse(buffer.str());
  } catch (const json::exception& e) {
    throw Error(path + ": not valid JSON: " + e.what());
  }
  const Reader r(path);
  if (!doc.is_object())
    throw Error(path + ": not a clumpkit-clump file (the top level is not a JSON object)");
  if (r.string(doc, "", "format") != "clumpkit-clump")
    r.fail("format", "must be \"clumpkit-clump\" (this is not a clumpkit clump template)");
  const json& version = r.member(doc, "", "version");
  if (!version.is_number_integer()) r.fail("version", "must be an integer");
  if (version.get<long long>() != 1)
    r.fail("version", "is " + version.dump() + "; this clumpkit reads version 1 only");

  ClumpTemplate clump;
  const json& source = r.member(doc, "", "source");
  clump.source_file = r.string(source, "source", "file");
  clump.source_sha256 = r.string(source, "source", "sha256");
  clump.units = r.string(source, "source", "units");

  clump.mass = r.mass(r.member(doc, "", "mass_properties"), "mass_properties");

  const json& spheres = r.member(doc, "", "spheres");
  if (!spheres.is_array()) r.fail("spheres", "must be an array");
  if (spheres.empty()) r.fail("spheres", "is empty; a clump needs at least one sphere");
  for (std::size_t i = 0; i < spheres.size(); ++i) {
    const std::string field = "spheres[" + std::to_string(i) + "]";
    Sphere s;
    s.center = r.vector3(r.member(spheres[i], field, "center"), field + ".center");
    s.radius = r.number(spheres[i], field, "radius");
    if (!(s.radius > 0)) r.fail(field + ".radius", "must be positive");
    clump.spheres.push_back(s);
  }

  const json& metrics = r.member(doc, "", "metrics");
  Metrics& m = clump.metrics;
  m.iou = r.number(metrics, "metrics", "iou", true);
  m.volume_ratio = r.number(metrics, "metrics", "volume_ratio", true);
  m.hausdorff = r.number(metrics, "metrics", "hausdorff", true);
  m.mean_distance = r.number(metrics, "metrics", "mean_distance", true);
  m.d_eq = r.number(metrics, "metrics", "d_eq", true);
  m.inertia_error = r.number(metrics, "metrics", "inertia_error", true);
  m.axis_angle_deg = r.number(metrics, "metrics", "axis_angle_deg", true);
  m.min_radius = r.number(metrics, "metrics", "min_radius", true);
  const json& n = r.member(metrics, "metrics", "n_spheres");
  if (!n.is_number_integer()) r.fail("metrics.n_spheres", "must be an integer");
  m.n_spheres = n.get<int>();
  if (m.n_spheres != static_cast<int>(clump.spheres.size()))
    r.fail("metrics.n_spheres", "is " + std::to_string(m.n_spheres) + " but the file lists " +
                                    std::to_string(clump.spheres.size()) + " spheres");
  m.seconds = r.number(metrics, "metrics", "seconds", true);
  if (doc.contains("union_mass_properties"))
    m.union_mass = r.mass(doc["union_mass_properties"], "union_mass_properties");

  const json& generator = r.member(doc, "", "generator");
  clump.method = r.string(generator, "generator", "method");
  const json& options = r.member(generator, "generator", "options");
  if (!options.is_object()) r.fail("generator.options", "must be an object");
  clump.options_json = options.dump();
  const json& seed = r.member(generator, "generator", "seed");
  if (!seed.is_number_unsigned() && !(seed.is_number_integer() && seed.get<long long>() >= 0))
    r.fail("generator.seed", "must be a non-negative integer");
  clump.seed = seed.get<std::uint64_t>();
  return clump;
}

// ---------------------------------------------------------------------------------------------- exports
namespace {

std::string spaced(const Sphere& s) {
  return num(s.center.x()) + " " + num(s.center.y()) + " " + num(s.center.z()) + " " + num(s.radius);
}

std::string commentBlock(const ClumpTemplate& clump, const std::string& prefix) {
  const MassProperties& mp = clump.mass;
  const Eigen::Matrix3d& I = mp.inertia;
  std::string source = clump.source_file;
  for (char& c : source)
    if (c == '\n' || c == '\r') c = ' ';  // a comment must stay on one line
  std::string out;
  out += prefix + "clumpkit clump template from " + source +
         " (units: " + (clump.units.empty() ? "as in the file" : clump.units) + ", method " + clump.method +
         ")\n";
  out += prefix + "spheres: " + std::to_string(clump.spheres.size()) + "; coordinates in the mesh frame\n";
  out += prefix + "mesh volume: " + num(mp.volume) + "\n";
  out += prefix + "mesh centroid: " + num(mp.centroid.x()) + " " + num(mp.centroid.y()) + " " +
         num(mp.centroid.z()) + "\n";
  out += prefix + "inertia per unit density about the centroid (Ixx Ixy Ixz Iyy Iyz Izz): " + num(I(0, 0)) +
         " " + num(I(0, 1)) + " " + num(I(0, 2)) + " " + num(I(1, 1)) + " " + num(I(1, 2)) + " " +
         num(I(2, 2)) + "\n";
  out += prefix + "principal moments per unit density: " + num(mp.principal_moments.x()) + " " +
         num(mp.principal_moments.y()) + " " + num(mp.principal_moments.z()) + "\n";
  out += prefix + "(mass = density * volume; inertia = density * the values above)\n";
  return out;
}

std::string pfcName(const std::string& base) {
  std::string name = fs::path(base).filename().string();
  for (char& c : name)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_') c = '_';
  return name.empty() ? std::string("clump") : name;
}

std::string vtuSpheres(const Spheres& spheres) {
  std::string out;
  const std::size_t n = spheres.size();
  out +=
      "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" "
      "byte_order=\"LittleEndian\">\n";
  out += "  <UnstructuredGrid>\n    <Piece NumberOfPoints=\"" + std::to_string(n) + "\" NumberOfCells=\"" +
         std::to_string(n) + "\">\n";
  out +=
      "      <PointData Scalars=\"radius\">\n        <DataArray type=\"Float64\" Name=\"radius\" "
      "format=\"ascii\">\n";
  for (const auto& s : spheres) out += "          " + num(s.radius) + "\n";
  out += "        </DataArray>\n        <DataArray type=\"Float64\" Name=\"diameter\" format=\"ascii\">\n";
  for (const auto& s : spheres) out += "          " + num(2.0 * s.radius) + "\n";
  out += "        </DataArray>\n      </PointData>\n";
  out += "      <Points>\n        <DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">\n";
  for (const auto& s : spheres)
    out += "          " + num(s.center.x()) + " " + num(s.center.y()) + " " + num(s.center.z()) + "\n";
  out += "        </DataArray>\n      </Points>\n      <Cells>\n";
  out += "        <DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n";
  for (std::size_t i = 0; i < n; ++i) out += "          " + std::to_string(i) + "\n";
  out += "        </DataArray>\n        <DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n";
  for (std::size_t i = 0; i < n; ++i) out += "          " + std::to_string(i + 1) + "\n";
  out += "        </DataArray>\n        <DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">\n";
  for (std::size_t i = 0; i < n; ++i) out += "          1\n";  // VTK_VERTEX
  out += "        </DataArray>\n      </Cells>\n    </Piece>\n  </UnstructuredGrid>\n</VTKFile>\n";
  return out;
}

std::string vtuMesh(const Mesh& mesh) {
  std::string out;
  const auto nv = mesh.V.rows(), nf = mesh.F.rows();
  out +=
      "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" "
      "byte_order=\"LittleEndian\">\n";
  out += "  <UnstructuredGrid>\n    <Piece NumberOfPoints=\"" + std::to_string(nv) + "\" NumberOfCells=\"" +
         std::to_string(nf) + "\">\n";
  out += "      <Points>\n        <DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">\n";
  for (Eigen::Index i = 0; i < nv; ++i)
    out += "          " + num(mesh.V(i, 0)) + " " + num(mesh.V(i, 1)) + " " + num(mesh.V(i, 2)) + "\n";
  out += "        </DataArray>\n      </Points>\n      <Cells>\n";
  out += "        <DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n";
  for (Eigen::Index i = 0; i < nf; ++i)
    out += "          " + std::to_string(mesh.F(i, 0)) + " " + std::to_string(mesh.F(i, 1)) + " " +
           std::to_string(mesh.F(i, 2)) + "\n";
  out += "        </DataArray>\n        <DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n";
  for (Eigen::Index i = 0; i < nf; ++i) out += "          " + std::to_string(3 * (i + 1)) + "\n";
  out += "        </DataArray>\n        <DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">\n";
  for (Eigen::Index i = 0; i < nf; ++i) out += "          5\n";  // VTK_TRIANGLE
  out += "        </DataArray>\n      </Cells>\n    </Piece>\n  </UnstructuredGrid>\n</VTKFile>\n";
  return out;
}

}  // namespace

const char* exportFormatName(ExportFormat format) {
  switch (format) {
    case ExportFormat::Csv:
      return "csv";
    case ExportFormat::Yade:
      return "yade";
    case ExportFormat::Liggghts:
      return "liggghts";
    case ExportFormat::Pfc:
      return "pfc";
    case ExportFormat::Vtu:
      return "vtu";
  }
  return "?";
}

ExportFormat exportFormatFromName(const std::string& name) {
  for (ExportFormat f :
       {ExportFormat::Csv, ExportFormat::Yade, ExportFormat::Liggghts, ExportFormat::Pfc, ExportFormat::Vtu})
    if (name == exportFormatName(f)) return f;
  throw Error("unknown export format '" + name + "' (expected csv, yade, liggghts, pfc or vtu)");
}

std::vector<std::string> exportClump(const ClumpTemplate& clump, const Mesh& mesh, ExportFormat format,
                                     const std::string& base) {
  if (clump.spheres.empty()) throw Error(base + ": cannot export a clump without spheres");
  std::vector<std::string> written;
  switch (format) {
    case ExportFormat::Csv: {
      std::string out = "x,y,z,r\n";
      for (const auto& s : clump.spheres)
        out += num(s.center.x()) + "," + num(s.center.y()) + "," + num(s.center.z()) + "," + num(s.radius) +
               "\n";
      written.push_back(base + ".csv");
      writeFileAtomically(written.back(), out);
      break;
    }
    case ExportFormat::Yade: {
      // yade.ymport.textClumps: '#' lines are skipped, then "x y z r clumpId" per sphere (no blank lines).
      std::string out = "#format x_y_z_r_clumpId\n" + commentBlock(clump, "# ");
      out +=
          "# load with: yade.ymport.textClumps('" + fs::path(base + ".yade.txt").filename().string() + "')\n";
      for (const auto& s : clump.spheres) out += spaced(s) + " 0\n";
      written.push_back(base + ".yade.txt");
      writeFileAtomically(written.back(), out);
      break;
    }
    case ExportFormat::Liggghts: {
      // fix particletemplate/multisphere ... spheres file NAME scale 1.0: one "x y z r" per line, '#'
      // comments.
      const std::string file = fs::path(base + ".liggghts.txt").filename().string();
      const Eigen::Matrix3d& I = clump.mass.inertia;
      std::string out = commentBlock(clump, "# ");
      out +=
          "# usage: fix pts1 all particletemplate/multisphere 15485863 atom_type 1 density constant RHO "
          "nspheres " +
          std::to_string(clump.spheres.size()) + " ntry 1000000 spheres file " + file +
          " scale 1.0 type 1 mass M inertia_tensor Ixx Ixy Ixz Iyy Iyz Izz use_density\n";
      out += "# with M = RHO * " + num(clump.mass.volume) + " and Ixx Ixy Ixz Iyy Iyz Izz = RHO * (" +
             num(I(0, 0)) + " " + num(I(0, 1)) + " " + num(I(0, 2)) + " " + num(I(1, 1)) + " " +
             num(I(1, 2)) + " " + num(I(2, 2)) + ")\n";
      for (const auto& s : clump.spheres) out += spaced(s) + "\n";
      written.push_back(base + ".liggghts.txt");
      writeFileAtomically(written.back(), out);
      break;
    }
    case ExportFormat::Pfc: {
      // PFC3D 6/7: clump template create name 'N' pebbles n r1 (x,y,z) ... volume V inertia I11 I22 I33 I12
      // I13 I23 position-centroid (x,y,z). Templates have unit density, as our per-density inertia. Lines are
      // continued with "...", comments start with ';'.
      const MassProperties& mp = clump.mass;
      const Eigen::Matrix3d& I = mp.inertia;
      std::string out = commentBlock(clump, "; ");
      out += "clump template create name '" + pfcName(base) + "' ...\n";
      out += "    pebbles " + std::to_string(clump.spheres.size()) + " ...\n";
      for (const auto& s : clump.spheres)
        out += "        " + num(s.radius) + " (" + num(s.center.x()) + "," + num(s.center.y()) + "," +
               num(s.center.z()) + ") ...\n";
      out += "    volume " + num(mp.volume) + " ...\n";
      out += "    inertia " + num(I(0, 0)) + " " + num(I(1, 1)) + " " + num(I(2, 2)) + " " + num(I(0, 1)) +
             " " + num(I(0, 2)) + " " + num(I(1, 2)) + " ...\n";
      out += "    position-centroid (" + num(mp.centroid.x()) + "," + num(mp.centroid.y()) + "," +
             num(mp.centroid.z()) + ")\n";
      written.push_back(base + ".p3dat");
      writeFileAtomically(written.back(), out);
      break;
    }
    case ExportFormat::Vtu: {
      if (mesh.V.rows() == 0 || mesh.F.rows() == 0) throw Error(base + ": the VTU export needs the mesh");
      written.push_back(base + ".spheres.vtu");
      writeFileAtomically(written.back(), vtuSpheres(clump.spheres));
      written.push_back(base + ".mesh.vtu");
      writeFileAtomically(written.back(), vtuMesh(mesh));
      break;
    }
  }
  return written;
}

}  // namespace clumpkit::clump
