// SPDX-License-Identifier: BSD-3-Clause
// Scene JSON reader. Strict on purpose: an unknown key is a typo until proven otherwise, and every message
// names the file and the JSON pointer of the field so the user can go straight to it.
#include "clumpkit/dem/scene_json.hpp"

#include <nlohmann/json.hpp>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <limits>
#include <map>
#include <sstream>

namespace clumpkit::dem {

namespace {

using json = nlohmann::ordered_json;
namespace fs = std::filesystem;
constexpr double kPi = 3.14159265358979323846;

std::string pointerChild(const std::string& parent, const std::string& key) {
  std::string escaped;
  for (char c : key) {
    if (c == '~')
      escaped += "~0";
    else if (c == '/')
      escaped += "~1";
    else
      escaped += c;
  }
  return parent + "/" + escaped;
}

std::string pointerChild(const std::string& parent, std::size_t index) {
  return parent + "/" + std::to_string(index);
}

/// Reads one JSON document, remembering its name for messages.
class Reader {
 public:
  explicit Reader(std::string file) : file_(std::move(file)) {}

  [[noreturn]] void fail(const std::string& pointer, const std::string& message) const {
    throw Error(file_ + ": " + (pointer.empty() ? std::string("/") : pointer) + ": " + message);
  }

  const std::string& file() const { return file_; }

  const json& object(const json& value, const std::string& pointer) const {
    if (!value.is_object()) fail(pointer, "must be an object");
    return value;
  }

  void allowOnly(const json& obj, const std::string& pointer, std::initializer_list<const char*> keys) const {
    for (const auto& item : obj.items()) {
      bool known = false;
      for (const char* key : keys) known = known || item.key() == key;
      if (known) continue;
      std::string list;
      for (const char* key : keys) list += (list.empty() ? "" : ", ") + std::string(key);
      fail(pointerChild(pointer, item.key()), "unknown key (known here: " + list + ")");
    }
  }

  const json* find(const json& obj, const std::string& key) const {
    auto it = obj.find(key);
    return it == obj.end() ? nullptr : &*it;
  }

  const json& require(const json& obj, const std::string& pointer, const std::string& key) const {
    const json* value = find(obj, key);
    if (!value) fail(pointerChild(pointer, key), "missing required key");
    return *value;
  }

  double number(const json& value, const std::string& pointer) const {
    if (!value.is_number()) fail(pointer, "must be a number");
    const double x = value.get<double>();
    if (!std::isfinite(x)) fail(pointer, "must be a finite number");
    return x;
  }

  double positive(const json& value, const std::string& pointer) const {
    if (!value.is_number() || !(value.get<double>() > 0.0) || !std::isfinite(value.get<double>()))
      fail(pointer, "must be a positive number");
    return value.get<double>();
  }

  /// A positive number, or "auto" (returned as 0); `unit` names the number's unit in the message.
  double positiveOrAuto(const json& value, const std::string& pointer, const std::string& unit) const {
    if (value.is_string() && value.get<std::string>() == "auto") return 0.0;
    if (!value.is_number() || !(value.get<double>() > 0.0) || !std::isfinite(value.get<double>()))
      fail(pointer, "must be a positive number (" + unit + ") or \"auto\"");
    return value.get<double>();
  }

  double nonNegative(const json& value, const std::string& pointer) const {
    if (!value.is_number() || !(value.get<double>() >= 0.0) || !std::isfinite(value.get<double>()))
      fail(pointer, "must be a non-negative number");
    return value.get<double>();
  }

  std::int64_t positiveInteger(const json& value, const std::string& pointer, bool allow_zero = false) const {
    const char* what = allow_zero ? "must be a non-negative integer" : "must be a positive integer";
    if (!value.is_number()) fail(pointer, what);
    if (value.is_number_integer()) {
      const auto n = value.get<std::int64_t>();
      if (n < 0 || (n == 0 && !allow_zero)) fail(pointer, what);
      return n;
    }
    const double x = value.get<double>();  // 1e5 written as a float is still a whole number
    if (!(x >= 0.0) || x != std::floor(x) || x > 9e15 || (x == 0.0 && !allow_zero)) fail(pointer, what);
    return static_cast<std::int64_t>(x);
  }

  bool boolean(const json& value, const std::string& pointer) const {
    if (!value.is_boolean()) fail(pointer, "must be true or false");
    return value.get<bool>();
  }

  std::string string(const json& value, const std::string& pointer) const {
    if (!value.is_string()) fail(pointer, "must be a string");
    return value.get<std::string>();
  }

  template <int N>
  Eigen::Matrix<double, N, 1> vector(const json& value, const std::string& pointer) const {
    if (!value.is_array() || value.size() != static_cast<std::size_t>(N))
      fail(pointer, "must be an array of " + std::to_string(N) + " numbers");
    Eigen::Matrix<double, N, 1> v;
    for (int i = 0; i < N; ++i) v[i] = number(value[static_cast<std::size_t>(i)], pointerChild(pointer, i));
    return v;
  }

  Vec3 vec3(const json& value, const std::string& pointer) const { return vector<3>(value, pointer); }

  Vec3 direction(const json& value, const std::string& pointer) const {
    const Vec3 v = vec3(value, pointer);
    if (!(v.norm() > 0.0)) fail(pointer, "must be a non-zero vector");
    return v.normalized();
  }

  Mat3 matrix3(const json& value, const std::string& pointer) const {
    if (!value.is_array() || value.size() != 3) fail(pointer, "must be a 3x3 array of numbers");
    Mat3 m;
    for (std::size_t r = 0; r < 3; ++r) {
      const std::string row_pointer = pointerChild(pointer, r);
      if (!value[r].is_array() || value[r].size() != 3) fail(row_pointer, "must be an array of 3 numbers");
      for (std::size_t c = 0; c < 3; ++c)
        m(static_cast<int>(r), static_cast<int>(c)) = number(value[r][c], pointerChild(row_pointer, c));
    }
    return m;
  }

  /// An inertia tensor about the centroid: symmetric, positive semi-definite, triangle inequality.
  Mat3 inertia(const json& value, const std::string& pointer, bool allow_zero_moment = true) const {
    const Mat3 m = matrix3(value, pointer);
    const double scale = m.cwiseAbs().maxCoeff();
    if (!(scale > 0.0)) fail(pointer, "must not be all zeros");
    if ((m - m.transpose()).cwiseAbs().maxCoeff() > 1e-9 * scale) fail(pointer, "must be symmetric");
    const Vec3 moments = Eigen::SelfAdjointEigenSolver<Mat3>(m, Eigen::EigenvaluesOnly).eigenvalues();
    if (moments[0] < (allow_zero_moment ? -1e-9 * scale : 0.0))
      fail(pointer, "must be positive semi-definite (principal moments " + vecText(moments) + ")");
    if (moments[0] + moments[1] < moments[2] * (1.0 - 1e-6))
      fail(pointer, "principal moments " + vecText(moments) +
                        " break the triangle inequality I1 + I2 >= I3 (no rigid body has them)");
    return m;
  }

  static std::string vecText(const Vec3& v) {
    std::ostringstream out;
    out.precision(6);
    out << "[" << v[0] << ", " << v[1] << ", " << v[2] << "]";
    return out.str();
  }

 private:
  std::string file_;
};

json parseJsonText(const std::string& text, const std::string& file) {
  try {
    return json::parse(text);
  } catch (const json::parse_error& e) {
    std::string what = e.what();
    const auto at = what.find("parse error");
    throw Error(file + ": invalid JSON: " + (at == std::string::npos ? what : what.substr(at)));
  }
}

std::string readTextFile(const std::string& path, const std::string& what) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot open " + what);
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw Error(path + ": cannot read " + what);
  return text.str();
}

double unitScale(const std::string& units) {
  if (units == "m") return 1.0;
  if (units == "cm") return 1e-2;
  if (units == "mm") return 1e-3;
  if (units == "um") return 1e-6;
  return 0.0;
}

std::vector<SphereDef> readSpheres(const Reader& r, const json& value, const std::string& pointer,
                                   double scale) {
  if (!value.is_array() || value.empty()) r.fail(pointer, "must be a non-empty array of spheres");
  std::vector<SphereDef> spheres;
  spheres.reserve(value.size());
  for (std::size_t i = 0; i < value.size(); ++i) {
    const std::string p = pointerChild(pointer, i);
    const json& s = r.object(value[i], p);
    r.allowOnly(s, p, {"center", "radius"});
    SphereDef sphere;
    sphere.center = r.vec3(r.require(s, p, "center"), pointerChild(p, "center")) * scale;
    sphere.radius = r.positive(r.require(s, p, "radius"), pointerChild(p, "radius")) * scale;
    spheres.push_back(sphere);
  }
  return spheres;
}

ClumpShapeDef readClumpTemplateFile(const std::string& path, const std::string& units_override,
                                    const Reader* scene, const std::string& scene_pointer) {
  const json doc = parseJsonText(readTextFile(path, "clump template file"), path);
  Reader r(path);
  r.object(doc, "");
  const json* format = r.find(doc, "format");
  if (!format || !format->is_string() || format->get<std::string>() != "clumpkit-clump")
    r.fail("/format", "must be \"clumpkit-clump\" (not a clump template file)");
  if (const json* version = r.find(doc, "version")) {
    if (!version->is_number_integer() || version->get<int>() != 1)
      r.fail("/version", "must be 1 (this clumpkit reads version 1)");
  }
  std::string units;
  if (const json* source = r.find(doc, "source")) {
    r.object(*source, "/source");
    if (const json* u = r.find(*source, "units")) units = r.string(*u, "/source/units");
  }
  if (!units_override.empty()) {
    if (!units.empty() && units != units_override) {
      const std::string message =
          "\"" + units_override + "\" conflicts with " + path + " /source/units \"" + units + "\"";
      if (scene) scene->fail(pointerChild(scene_pointer, "units"), message);
      r.fail("/source/units", message);
    }
    units = units_override;
  }
  if (units.empty()) {
    if (scene)
      r.fail("/source/units",
             "missing: the template's length units are unknown; add \"units\": \"mm\" (or \"m\", "
             "\"cm\") to the template entry " +
                 scene_pointer + " in " + scene->file());
    r.fail("/source/units", "missing: the template's length units are unknown");
  }
  const double scale = unitScale(units);
  if (scale == 0.0) r.fail("/source/units", "unknown units \"" + units + "\" (known: m, cm, mm, um)");

  ClumpShapeDef shape;
  shape.spheres = readSpheres(r, r.require(doc, "", "spheres"), "/spheres", scale);
  if (const json* mp = r.find(doc, "mass_properties")) {
    r.object(*mp, "/mass_properties");
    shape.volume = r.positive(r.require(*mp, "/mass_properties", "volume"), "/mass_properties/volume") *
                   std::pow(scale, 3);
    shape.centroid =
        r.vec3(r.require(*mp, "/mass_properties", "centroid"), "/mass_properties/centroid") * scale;
    shape.inertia_per_density = r.inertia(r.require(*mp, "/mass_properties", "inertia_per_density"),
                                          "/mass_properties/inertia_per_density") *
                                std::pow(scale, 5);
  }
  return shape;
}

/// "mastic": {"model": "none" | "linear" | "burgers", "gap": m, ...}; shear constants not given are
/// shear_ratio (default 0.5) times the normal ones.
MasticDef readMastic(const Reader& r, const json& value, const std::string& pointer) {
  r.object(value, pointer);
  auto field = [&](const char* key) { return pointerChild(pointer, key); };
  MasticDef x;
  const std::string model = r.string(r.require(value, pointer, "model"), field("model"));
  if (model == "none") {
    r.allowOnly(value, pointer, {"model"});
    return x;
  }
  if (model == "linear") {
    x.model = MasticModel::Linear;
    r.allowOnly(value, pointer,
                {"model", "gap", "normal_stiffness", "shear_stiffness", "normal_damping", "shear_damping",
                 "shear_ratio"});
  } else if (model == "burgers") {
    x.model = MasticModel::Burgers;
    r.allowOnly(value, pointer,
                {"model", "gap", "kn_maxwell", "cn_maxwell", "kn_kelvin", "cn_kelvin", "ks_maxwell",
                 "cs_maxwell", "ks_kelvin", "cs_kelvin", "shear_ratio"});
  } else if (model == "film") {
    x.model = MasticModel::Film;
    r.allowOnly(
        value, pointer,
        {"model", "gap", "film_modulus", "film_viscosity", "min_gap", "film_friction", "film_remoulding"});
  } else {
    r.fail(field("model"), "must be \"none\", \"linear\", \"burgers\" or \"film\"");
  }
  x.gap = r.positive(r.require(value, pointer, "gap"), field("gap"));
  double ratio = 0.5;
  if (const json* v = r.find(value, "shear_ratio")) ratio = r.positive(*v, field("shear_ratio"));
  auto required = [&](const char* key) { return r.positive(r.require(value, pointer, key), field(key)); };
  auto optional = [&](const char* key, double fallback, bool allow_zero) {
    const json* v = r.find(value, key);
    if (!v) return fallback;
    return allow_zero ? r.nonNegative(*v, field(key)) : r.positive(*v, field(key));
  };
  if (x.model == MasticModel::Film) {
    x.film_modulus = required("film_modulus");
    x.film_viscosity = r.nonNegative(r.require(value, pointer, "film_viscosity"), field("film_viscosity"));
    x.min_gap = optional("min_gap", 0.1 * x.gap, false);
    x.film_friction = optional("film_friction", 0.0, true);
    x.film_remoulding = optional("film_remoulding", 0.0, true);
    if (!(x.min_gap < x.gap)) r.fail(field("min_gap"), "must be below gap");
  } else if (x.model == MasticModel::Linear) {
    x.normal_stiffness = required("normal_stiffness");
    x.shear_stiffness = optional("shear_stiffness", ratio * x.normal_stiffness, true);
    x.normal_damping = optional("normal_damping", 0.0, true);
    x.shear_damping = optional("shear_damping", ratio * x.normal_damping, true);
  } else {
    x.kn_maxwell = required("kn_maxwell");
    x.cn_maxwell = required("cn_maxwell");
    x.kn_kelvin = required("kn_kelvin");
    x.cn_kelvin = required("cn_kelvin");
    x.ks_maxwell = optional("ks_maxwell", ratio * x.kn_maxwell, false);
    x.cs_maxwell = optional("cs_maxwell", ratio * x.cn_maxwell, false);
    x.ks_kelvin = optional("ks_kelvin", ratio * x.kn_kelvin, false);
    x.cs_kelvin = optional("cs_kelvin", ratio * x.cn_kelvin, false);
  }
  return x;
}

MaterialDef readMaterial(const Reader& r, const json& value, const std::string& pointer,
                         const std::string& name) {
  r.object(value, pointer);
  MaterialDef m;
  m.name = name;
  std::string contact = "linear";
  if (const json* c = r.find(value, "contact")) {
    contact = r.string(*c, pointerChild(pointer, "contact"));
    if (contact == "linear")
      m.contact = ContactLaw::Linear;
    else if (contact == "hertz")
      m.contact = ContactLaw::Hertz;
    else
      r.fail(pointerChild(pointer, "contact"), "must be \"linear\" or \"hertz\"");
  }
  if (m.contact == ContactLaw::Linear)
    r.allowOnly(value, pointer,
                {"density", "contact", "normal_stiffness", "tangential_stiffness", "friction", "restitution",
                 "rolling_friction", "local_damping", "mastic"});
  else
    r.allowOnly(value, pointer,
                {"density", "contact", "youngs_modulus", "poisson_ratio", "friction", "restitution",
                 "rolling_friction", "local_damping", "mastic"});
  auto field = [&](const char* key) { return pointerChild(pointer, key); };
  m.density = r.positive(r.require(value, pointer, "density"), field("density"));
  if (const json* v = r.find(value, "normal_stiffness"))
    m.normal_stiffness = r.positive(*v, field("normal_stiffness"));
  if (const json* v = r.find(value, "tangential_stiffness"))
    m.tangential_stiffness = r.nonNegative(*v, field("tangential_stiffness"));
  if (const json* v = r.find(value, "youngs_modulus"))
    m.youngs_modulus = r.positive(*v, field("youngs_modulus"));
  if (const json* v = r.find(value, "poisson_ratio")) {
    m.poisson_ratio = r.number(*v, field("poisson_ratio"));
    if (!(m.poisson_ratio > -1.0 && m.poisson_ratio < 0.5))
      r.fail(field("poisson_ratio"), "must be between -1 and 0.5 (exclusive)");
  }
  if (const json* v = r.find(value, "friction")) m.friction = r.nonNegative(*v, field("friction"));
  if (const json* v = r.find(value, "restitution")) {
    m.restitution = r.number(*v, field("restitution"));
    if (!(m.restitution > 0.0 && m.restitution <= 1.0))
      r.fail(field("restitution"), "must be in (0, 1] (1 = elastic)");
  }
  if (const json* v = r.find(value, "rolling_friction"))
    m.rolling_friction = r.nonNegative(*v, field("rolling_friction"));
  if (const json* v = r.find(value, "local_damping")) {
    m.local_damping = r.number(*v, field("local_damping"));
    if (!(m.local_damping >= 0.0 && m.local_damping < 1.0))
      r.fail(field("local_damping"), "must be in [0, 1)");
  }
  if (const json* v = r.find(value, "mastic")) m.mastic = readMastic(r, *v, field("mastic"));
  return m;
}

ClumpShapeDef readTemplate(const Reader& r, const json& value, const std::string& pointer,
                           const std::string& name, const std::string& base_dir) {
  r.object(value, pointer);
  auto field = [&](const char* key) { return pointerChild(pointer, key); };
  const json* file = r.find(value, "file");
  const json* spheres = r.find(value, "spheres");
  ClumpShapeDef shape;
  if (file) {
    r.allowOnly(value, pointer, {"file", "units", "mass", "centroid", "inertia"});
    const std::string relative = r.string(*file, field("file"));
    std::string units;
    if (const json* u = r.find(value, "units")) {
      units = r.string(*u, field("units"));
      if (unitScale(units) == 0.0)
        r.fail(field("units"), "unknown units \"" + units + "\" (known: m, cm, mm, um)");
    }
    fs::path path = fs::path(relative);
    if (path.is_relative()) path = fs::path(base_dir) / path;
    if (!fs::exists(path)) r.fail(field("file"), "template file " + path.string() + " does not exist");
    shape = readClumpTemplateFile(path.string(), units, &r, pointer);
  } else {
    if (!spheres) r.fail(pointer, "needs \"file\" (a clumpkit-clump file) or inline \"spheres\"");
    r.allowOnly(value, pointer, {"spheres", "mass", "centroid", "inertia"});
    shape.spheres = readSpheres(r, *spheres, field("spheres"), 1.0);
  }
  shape.name = name;

  const json* mass = r.find(value, "mass");
  const json* centroid = r.find(value, "centroid");
  const json* inertia = r.find(value, "inertia");
  if (inertia && !mass) r.fail(field("inertia"), "needs \"mass\" too (the inertia is absolute, kg m^2)");
  if (!file && (mass || centroid || inertia) && !(mass && centroid && inertia)) {
    // Without a file the union of the spheres is the only other source, so a partial override is ambiguous.
    const char* missing = !mass ? "mass" : (!centroid ? "centroid" : "inertia");
    r.fail(pointerChild(pointer, missing),
           "missing: inline templates override \"mass\", \"centroid\" and \"inertia\" together (or none of "
           "them)");
  }
  if (centroid) shape.centroid = r.vec3(*centroid, field("centroid"));
  if (mass) {
    shape.mass = r.positive(*mass, field("mass"));
    if (inertia) {
      shape.inertia = r.inertia(*inertia, field("inertia"));
    } else {  // file template: keep the mesh's inertia shape, scaled to the given mass
      shape.inertia = shape.inertia_per_density * (shape.mass / shape.volume);
    }
  } else if (centroid && file && shape.volume <= 0.0) {
    r.fail(field("centroid"), "the template file has no mass_properties; give \"mass\" and \"inertia\" too");
  }
  if (mass && file && !inertia && shape.volume <= 0.0)
    r.fail(field("mass"), "the template file has no mass_properties; give \"inertia\" too");
  return shape;
}

Quat readOrientation(const Reader& r, const json& value, const std::string& pointer) {
  const Eigen::Vector4d q = r.vector<4>(value, pointer);
  const double norm = q.norm();
  if (!(std::abs(norm - 1.0) <= 1e-6))
    r.fail(pointer, "must be a unit quaternion [w, x, y, z] (its norm is " + std::to_string(norm) + ")");
  return Quat(q[0], q[1], q[2], q[3]).normalized();
}

WallDef readWall(const Reader& r, const json& value, const std::string& pointer,
                 const std::map<std::string, MaterialId>& materials) {
  r.object(value, pointer);
  auto field = [&](const char* key) { return pointerChild(pointer, key); };
  const std::string type = r.string(r.require(value, pointer, "type"), field("type"));
  WallDef wall;
  if (type == "plane") {
    wall.type = WallType::Plane;
    r.allowOnly(value, pointer, {"type", "material", "point", "normal", "motion"});
    wall.point = r.vec3(r.require(value, pointer, "point"), field("point"));
    wall.normal = r.direction(r.require(value, pointer, "normal"), field("normal"));
  } else if (type == "disk") {
    wall.type = WallType::Disk;
    r.allowOnly(value, pointer, {"type", "material", "point", "normal", "radius", "motion"});
    wall.point = r.vec3(r.require(value, pointer, "point"), field("point"));
    wall.normal = r.direction(r.require(value, pointer, "normal"), field("normal"));
    wall.radius = r.positive(r.require(value, pointer, "radius"), field("radius"));
  } else if (type == "cylinder") {
    wall.type = WallType::Cylinder;
    r.allowOnly(value, pointer, {"type", "material", "axis_point", "axis", "radius", "motion"});
    wall.point = r.vec3(r.require(value, pointer, "axis_point"), field("axis_point"));
    wall.normal = r.direction(r.require(value, pointer, "axis"), field("axis"));
    wall.radius = r.positive(r.require(value, pointer, "radius"), field("radius"));
  } else {
    r.fail(field("type"), "must be \"plane\", \"disk\" or \"cylinder\"");
  }
  const std::string material = r.string(r.require(value, pointer, "material"), field("material"));
  auto it = materials.find(material);
  if (it == materials.end()) r.fail(field("material"), "unknown material \"" + material + "\"");
  wall.material = it->second;

  if (const json* motion = r.find(value, "motion")) {
    const std::string mp = field("motion");
    r.object(*motion, mp);
    auto mfield = [&](const char* key) { return pointerChild(mp, key); };
    const std::string kind = r.string(r.require(*motion, mp, "type"), mfield("type"));
    if (kind == "fixed") {
      r.allowOnly(*motion, mp, {"type"});
      wall.motion = WallMotion::Fixed;
    } else if (kind == "velocity") {
      r.allowOnly(*motion, mp, {"type", "velocity"});
      wall.motion = WallMotion::Velocity;
      wall.velocity = r.vec3(r.require(*motion, mp, "velocity"), mfield("velocity"));
    } else if (kind == "rotation") {
      r.allowOnly(*motion, mp, {"type", "angular_velocity"});
      wall.motion = WallMotion::Rotation;
      wall.angular_velocity = r.vec3(r.require(*motion, mp, "angular_velocity"), mfield("angular_velocity"));
    } else if (kind == "servo") {
      r.allowOnly(*motion, mp, {"type", "target_force", "target_pressure", "area", "gain", "max_speed"});
      wall.motion = WallMotion::Servo;
      const json* force = r.find(*motion, "target_force");
      const json* pressure = r.find(*motion, "target_pressure");
      if ((force != nullptr) == (pressure != nullptr))
        r.fail(mp, "servo needs exactly one of \"target_force\" (N) and \"target_pressure\" (Pa)");
      if (force) {
        if (r.find(*motion, "area")) r.fail(mfield("area"), "only used with \"target_pressure\"");
        wall.servo_target_force = r.nonNegative(*force, mfield("target_force"));
      } else {
        double area = 0.0;
        if (const json* a = r.find(*motion, "area"))
          area = r.positive(*a, mfield("area"));
        else if (wall.type == WallType::Disk)
          area = kPi * wall.radius * wall.radius;
        else
          r.fail(mfield("area"), std::string("missing: a ") +
                                     (wall.type == WallType::Plane ? "plane" : "cylinder") +
                                     " wall needs the \"area\" (m^2) the pressure acts on");
        wall.servo_target_force = r.nonNegative(*pressure, mfield("target_pressure")) * area;
      }
      if (const json* g = r.find(*motion, "gain")) {
        wall.servo_gain = r.number(*g, mfield("gain"));
        if (!(wall.servo_gain > 0.0 && wall.servo_gain < 1.0)) r.fail(mfield("gain"), "must be in (0, 1)");
      }
      if (const json* s = r.find(*motion, "max_speed"))
        wall.servo_max_speed = r.positive(*s, mfield("max_speed"));
    } else {
      r.fail(mfield("type"), "must be \"fixed\", \"velocity\", \"rotation\" or \"servo\"");
    }
  }
  return wall;
}

OutputOptions readOutput(const Reader& r, const json& value, const std::string& pointer) {
  r.object(value, pointer);
  r.allowOnly(value, pointer, {"every", "energy", "trajectory", "vtu", "checkpoint_every"});
  auto field = [&](const char* key) { return pointerChild(pointer, key); };
  OutputOptions out;
  if (const json* v = r.find(value, "every")) out.every = r.positiveInteger(*v, field("every"));
  if (const json* v = r.find(value, "energy")) out.energy = r.boolean(*v, field("energy"));
  if (const json* v = r.find(value, "trajectory")) out.trajectory = r.boolean(*v, field("trajectory"));
  if (const json* v = r.find(value, "vtu")) out.vtu = r.boolean(*v, field("vtu"));
  if (const json* v = r.find(value, "checkpoint_every"))
    out.checkpoint_every = r.positiveInteger(*v, field("checkpoint_every"), true);
  return out;
}

}  // namespace

std::int64_t Scene::stepsFor(double dt) const {
  if (steps > 0) return steps;
  if (!(dt > 0.0)) return 0;
  // The tolerance keeps duration = n * dt from gaining a step through round-off.
  return static_cast<std::int64_t>(std::ceil(duration / dt * (1.0 - 1e-12)));
}

Scene parseScene(const std::string& json_text, const std::string& file, const std::string& base_dir) {
  const json doc = parseJsonText(json_text, file);
  Reader r(file);
  r.object(doc, "");
  r.allowOnly(doc, "",
              {"description", "gravity", "time_step", "steps", "duration", "materials", "templates", "clumps",
               "walls", "output", "threads", "time_step_safety", "verlet_skin", "max_overlap_ratio",
               "energy_growth_limit"});
  Scene scene;
  scene.file = file;
  if (const json* d = r.find(doc, "description")) r.string(*d, "/description");
  // A scene without "gravity" has none, as in PFC, Yade and LIGGGHTS (WorldDef's own default is Earth's).
  scene.world.gravity = Vec3::Zero();
  if (const json* g = r.find(doc, "gravity")) scene.world.gravity = r.vec3(*g, "/gravity");

  scene.world.time_step = r.positiveOrAuto(r.require(doc, "", "time_step"), "/time_step", "s");
  const json* steps = r.find(doc, "steps");
  const json* duration = r.find(doc, "duration");
  if (steps && duration) r.fail("/duration", "give either \"steps\" or \"duration\", not both");
  if (steps)
    scene.steps = r.positiveInteger(*steps, "/steps");
  else if (duration)
    scene.duration = r.positive(*duration, "/duration");
  else
    r.fail("/steps", "missing required key (or give \"duration\" in seconds)");

  if (const json* v = r.find(doc, "threads"))
    scene.world.threads = static_cast<int>(r.positiveInteger(*v, "/threads"));
  if (const json* v = r.find(doc, "time_step_safety")) {
    scene.world.time_step_safety = r.positive(*v, "/time_step_safety");
    if (scene.world.time_step_safety > 1.0) r.fail("/time_step_safety", "must be in (0, 1]");
  }
  if (const json* v = r.find(doc, "verlet_skin"))
    scene.world.verlet_skin = r.positiveOrAuto(*v, "/verlet_skin", "m");
  if (const json* v = r.find(doc, "max_overlap_ratio")) {
    scene.world.max_overlap_ratio = r.positive(*v, "/max_overlap_ratio");
    if (scene.world.max_overlap_ratio > 1.0) r.fail("/max_overlap_ratio", "must be in (0, 1]");
  }
  if (const json* v = r.find(doc, "energy_growth_limit"))
    scene.failure.energy_growth_limit = r.positive(*v, "/energy_growth_limit");

  std::map<std::string, MaterialId> material_ids;
  const json& materials = r.object(r.require(doc, "", "materials"), "/materials");
  if (materials.empty()) r.fail("/materials", "must define at least one material");
  for (const auto& item : materials.items()) {
    material_ids[item.key()] = static_cast<MaterialId>(scene.materials.size());
    scene.materials.push_back(
        readMaterial(r, item.value(), pointerChild("/materials", item.key()), item.key()));
  }

  std::map<std::string, ShapeId> shape_ids;
  const json& templates = r.object(r.require(doc, "", "templates"), "/templates");
  for (const auto& item : templates.items()) {
    shape_ids[item.key()] = static_cast<ShapeId>(scene.shapes.size());
    scene.shapes.push_back(
        readTemplate(r, item.value(), pointerChild("/templates", item.key()), item.key(), base_dir));
  }

  const json& clumps = r.require(doc, "", "clumps");
  if (!clumps.is_array()) r.fail("/clumps", "must be an array");
  for (std::size_t i = 0; i < clumps.size(); ++i) {
    const std::string p = pointerChild("/clumps", i);
    const json& c = r.object(clumps[i], p);
    r.allowOnly(c, p, {"template", "material", "position", "orientation", "velocity", "angular_velocity"});
    ClumpDef clump;
    const std::string shape = r.string(r.require(c, p, "template"), pointerChild(p, "template"));
    auto s = shape_ids.find(shape);
    if (s == shape_ids.end()) r.fail(pointerChild(p, "template"), "unknown template \"" + shape + "\"");
    clump.shape = s->second;
    const std::string material = r.string(r.require(c, p, "material"), pointerChild(p, "material"));
    auto m = material_ids.find(material);
    if (m == material_ids.end()) r.fail(pointerChild(p, "material"), "unknown material \"" + material + "\"");
    clump.material = m->second;
    clump.position = r.vec3(r.require(c, p, "position"), pointerChild(p, "position"));
    if (const json* v = r.find(c, "orientation"))
      clump.orientation = readOrientation(r, *v, pointerChild(p, "orientation"));
    if (const json* v = r.find(c, "velocity")) clump.velocity = r.vec3(*v, pointerChild(p, "velocity"));
    if (const json* v = r.find(c, "angular_velocity"))
      clump.angular_velocity = r.vec3(*v, pointerChild(p, "angular_velocity"));
    scene.clumps.push_back(clump);
  }

  if (const json* walls = r.find(doc, "walls")) {
    if (!walls->is_array()) r.fail("/walls", "must be an array");
    for (std::size_t i = 0; i < walls->size(); ++i)
      scene.walls.push_back(readWall(r, (*walls)[i], pointerChild("/walls", i), material_ids));
  }
  if (const json* output = r.find(doc, "output")) scene.output = readOutput(r, *output, "/output");
  return scene;
}

Scene loadScene(const std::string& path) {
  const std::string text = readTextFile(path, "scene file");
  const fs::path parent = fs::path(path).parent_path();
  return parseScene(text, path, parent.empty() ? std::string(".") : parent.string());
}

ClumpShapeDef loadClumpTemplate(const std::string& path, const std::string& units) {
  if (!units.empty() && unitScale(units) == 0.0)
    throw Error(path + ": unknown units \"" + units + "\" (known: m, cm, mm, um)");
  ClumpShapeDef shape = readClumpTemplateFile(path, units, nullptr, "");
  shape.name = fs::path(path).stem().string();
  return shape;
}

World buildWorld(const Scene& scene, int threads) {
  WorldDef def = scene.world;
  if (threads > 0) def.threads = threads;
  auto wrap = [&](const std::string& pointer, auto&& add) {
    try {
      add();
    } catch (const Error& e) {
      throw Error(scene.file + ": " + pointer + ": " + e.what());
    }
  };
  World world = [&] {
    try {
      return World(def);
    } catch (const Error& e) {
      throw Error(scene.file + ": " + e.what());
    }
  }();
  for (const MaterialDef& m : scene.materials)
    wrap(pointerChild("/materials", m.name), [&] { world.addMaterial(m); });
  for (const ClumpShapeDef& s : scene.shapes)
    wrap(pointerChild("/templates", s.name), [&] { world.addShape(s); });
  for (std::size_t i = 0; i < scene.clumps.size(); ++i)
    wrap(pointerChild("/clumps", i), [&] { world.addClump(scene.clumps[i]); });
  for (std::size_t i = 0; i < scene.walls.size(); ++i)
    wrap(pointerChild("/walls", i), [&] { world.addWall(scene.walls[i]); });
  return world;
}

}  // namespace clumpkit::dem
