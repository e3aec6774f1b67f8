// SPDX-License-Identifier: GPL-3.0-or-later
#include "clumpkit/compact/mixture_config.hpp"

#include "clumpkit/compact/volumetrics.hpp"
#include "json_reader.hpp"

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>

namespace clumpkit::compact {

namespace {

dem::MaterialDef parseStone(const JsonReader& r) {
  dem::MaterialDef m;
  m.name = "stone";
  m.density = r.positive("density", m.density);
  const std::string law = r.string("contact", "linear");
  if (law == "linear")
    m.contact = dem::ContactLaw::Linear;
  else if (law == "hertz")
    m.contact = dem::ContactLaw::Hertz;
  else
    r.fail("contact", "must be \"linear\" or \"hertz\"");
  m.normal_stiffness = r.positive("normal_stiffness", m.normal_stiffness);
  m.tangential_stiffness = r.positive("tangential_stiffness", m.tangential_stiffness);
  m.youngs_modulus = r.positive("youngs_modulus", m.youngs_modulus);
  m.poisson_ratio = r.number("poisson_ratio", m.poisson_ratio);
  if (!(m.poisson_ratio > -1.0 && m.poisson_ratio < 0.5)) r.fail("poisson_ratio", "must be in (-1, 0.5)");
  m.friction = r.number("friction", m.friction);
  if (!(m.friction >= 0.0)) r.fail("friction", "must be >= 0");
  m.restitution = r.number("restitution", m.restitution);
  if (!(m.restitution > 0.0 && m.restitution <= 1.0)) r.fail("restitution", "must be in (0, 1]");
  m.rolling_friction = r.number("rolling_friction", m.rolling_friction);
  if (!(m.rolling_friction >= 0.0)) r.fail("rolling_friction", "must be >= 0");
  m.local_damping = r.number("local_damping", m.local_damping);
  if (!(m.local_damping >= 0.0 && m.local_damping < 1.0)) r.fail("local_damping", "must be in [0, 1)");
  r.rejectUnknownKeys();
  return m;
}

/// Keys of each mastic model; a key of the other model is an error that says which model it belongs to.
const std::vector<std::string> kLinearMasticKeys = {"normal_stiffness", "shear_stiffness", "normal_damping",
                                                    "shear_damping"};
const std::vector<std::string> kBurgersMasticKeys = {"kn_maxwell", "cn_maxwell", "kn_kelvin", "cn_kelvin",
                                                     "ks_maxwell", "cs_maxwell", "ks_kelvin", "cs_kelvin"};
const std::vector<std::string> kFilmMasticKeys = {"viscosity_pa_s", "modulus_kpa",
                                                  "min_gap_mm",     "lab_period_s",
                                                  "friction",       "interconnected_air_voids_percent",
                                                  "remoulding"};

MasticConfig parseMastic(const JsonReader& r) {
  MasticConfig c;
  dem::MasticDef& x = c.def;
  const std::string model = r.string("model", "none");
  if (model == "none")
    x.model = dem::MasticModel::None;
  else if (model == "linear")
    x.model = dem::MasticModel::Linear;
  else if (model == "burgers")
    x.model = dem::MasticModel::Burgers;
  else if (model == "film")
    x.model = dem::MasticModel::Film;
  else
    r.fail("model", "must be \"none\", \"film\", \"linear\" or \"burgers\"");
  auto belongs = [&](const std::vector<std::string>& keys, const char* owner) {
    for (const auto& key : keys)
      if (r.value().contains(key))
        r.fail(key, std::string("is a key of the \"") + owner + "\" mastic model, but the model is \"" +
                        model + "\"");
  };
  if (x.model != dem::MasticModel::Linear) belongs(kLinearMasticKeys, "linear");
  if (x.model != dem::MasticModel::Burgers) belongs(kBurgersMasticKeys, "burgers");
  if (x.model != dem::MasticModel::Film) belongs(kFilmMasticKeys, "film");
  if (x.model == dem::MasticModel::Film) {
    if (r.has("gap_mm"))
      r.fail("gap_mm", "is not used by the \"film\" model: its thickness follows from the mastic's volume");
    if (r.has("shear_ratio")) r.fail("shear_ratio", "is not used by the \"film\" model");
    c.viscosity_pa_s = r.number("viscosity_pa_s", c.viscosity_pa_s);
    if (!(c.viscosity_pa_s >= 0.0) || !std::isfinite(c.viscosity_pa_s))
      r.fail("viscosity_pa_s", "must be a finite number >= 0");
    c.modulus_kpa = r.positive("modulus_kpa", c.modulus_kpa);
    c.min_gap_mm = r.positive("min_gap_mm", c.min_gap_mm);
    c.lab_period_s = r.positive("lab_period_s", c.lab_period_s);
    c.friction = r.number("friction", c.friction);
    if (!(c.friction >= 0.0) || !std::isfinite(c.friction))
      r.fail("friction", "must be a finite number >= 0");
    x.film_friction = c.friction;
    c.remoulding = r.number("remoulding", c.remoulding);
    if (!(c.remoulding >= 0.0) || !std::isfinite(c.remoulding))
      r.fail("remoulding", "must be a finite number >= 0");
    x.film_remoulding = c.remoulding;
    const double connected = r.number("interconnected_air_voids_percent", 100.0 * c.interconnected_air_voids);
    if (!(connected > 0.0 && connected <= 100.0))
      r.fail("interconnected_air_voids_percent", "must be in (0, 100]");
    c.interconnected_air_voids = connected / 100.0;
    for (const char* key : {"modulus_kpa", "min_gap_mm", "lab_period_s"})
      if (r.has(key) && !std::isfinite(r.number(key))) r.fail(key, "must be a finite number");
    x.film_modulus = c.modulus_kpa * 1e3;
    x.min_gap = c.min_gap_mm * 1e-3;
    // The film's thickness and the viscosity at the simulation's rate are set by the compaction
    // (compaction.cpp); these stand until then.
    x.gap = 2.0 * x.min_gap;
    x.film_viscosity = c.viscosity_pa_s;
    r.rejectUnknownKeys();
    return c;
  }
  if (x.model == dem::MasticModel::None) {
    if (r.has("gap_mm")) r.fail("gap_mm", "is not used when the model is \"none\"");
    if (r.has("shear_ratio")) r.fail("shear_ratio", "is not used when the model is \"none\"");
    r.rejectUnknownKeys();
    return c;
  }
  auto positive = [&](const char* key, double fallback) {
    const double v = r.positive(key, fallback);
    if (!std::isfinite(v)) r.fail(key, "must be a finite number");
    return v;
  };
  auto nonNegative = [&](const char* key, double fallback) {
    const double v = r.number(key, fallback);
    if (!(v >= 0.0) || !std::isfinite(v)) r.fail(key, "must be a finite number >= 0");
    return v;
  };
  c.gap_mm = positive("gap_mm", c.gap_mm);
  x.gap = c.gap_mm * 1e-3;
  const double ratio = positive("shear_ratio", 0.5);
  if (x.model == dem::MasticModel::Linear) {
    x.normal_stiffness = positive("normal_stiffness", 2e4);
    x.shear_stiffness = nonNegative("shear_stiffness", ratio * x.normal_stiffness);
    x.normal_damping = nonNegative("normal_damping", 0.0);
    x.shear_damping = nonNegative("shear_damping", ratio * x.normal_damping);
  } else {
    x.kn_maxwell = positive("kn_maxwell", 2e4);
    x.cn_maxwell = positive("cn_maxwell", 50.0);
    x.kn_kelvin = positive("kn_kelvin", 2e4);
    x.cn_kelvin = positive("cn_kelvin", 5.0);
    x.ks_maxwell = positive("ks_maxwell", ratio * x.kn_maxwell);
    x.cs_maxwell = positive("cs_maxwell", ratio * x.cn_maxwell);
    x.ks_kelvin = positive("ks_kelvin", ratio * x.kn_kelvin);
    x.cs_kelvin = positive("cs_kelvin", ratio * x.cn_kelvin);
  }
  r.rejectUnknownKeys();
  return c;
}

ProcedureConfig parseProcedure(const JsonReader& r) {
  ProcedureConfig p;
  const std::string type = r.string("type", "gyratory");
  if (type == "gyratory")
    p.type = ProcedureType::Gyratory;
  else if (type == "static")
    p.type = ProcedureType::Static;
  else if (type == "settle")
    p.type = ProcedureType::Settle;
  else
    r.fail("type", "must be \"gyratory\", \"static\" or \"settle\"");
  if (p.type == ProcedureType::Settle) {
    r.rejectUnknownKeys();  // nothing to set: the poured specimen is the result
    return p;
  }
  p.pressure_kpa = r.positive("pressure_kpa", p.pressure_kpa);
  if (p.type == ProcedureType::Gyratory) {
    p.gyrations = r.wholeNumber("gyrations", p.gyrations);
    p.angle_deg = r.positive("angle_deg", p.angle_deg);
    if (p.angle_deg > 10.0) r.fail("angle_deg", "must be at most 10 degrees");
    p.period_s = r.positive("period_s", p.period_s);
    p.max_strain_per_gyration = r.positive("max_strain_per_gyration", p.max_strain_per_gyration);
    if (p.max_strain_per_gyration > 1.0)
      r.fail("max_strain_per_gyration", "must be at most 1 (the whole height)");
    p.n_ini = r.wholeNumber("n_ini", p.n_ini);
    p.n_des = r.wholeNumber("n_des", p.n_des);
    p.n_max = r.wholeNumber("n_max", p.n_max);
    // The Superpave order; a count beyond `gyrations` is allowed and reported as null in summary.json.
    if (p.n_des < p.n_ini) r.fail("n_des", "must be at least n_ini (" + std::to_string(p.n_ini) + ")");
    if (p.n_max < p.n_des) r.fail("n_max", "must be at least n_des (" + std::to_string(p.n_des) + ")");
  } else {
    p.ramp_s = r.positive("ramp_s", p.ramp_s);
    p.hold_s = r.positive("hold_s", p.hold_s);
    p.load_steps = r.wholeNumber("load_steps", p.load_steps);
  }
  r.rejectUnknownKeys();
  return p;
}

}  // namespace

MixtureConfig parseMixture(const std::string& json_text, const std::string& file,
                           const std::string& base_dir) {
  nlohmann::json root;
  try {
    root = nlohmann::json::parse(json_text);
  } catch (const nlohmann::json::parse_error& e) {
    throw InputError(file + ": not valid JSON: " + e.what());
  }
  if (!root.is_object()) throw InputError(file + ": the mixture must be a JSON object");
  const JsonReader r(root, file);
  MixtureConfig c;
  c.file = file;
  {
    // Numbers count by value: 2e5 and 200000 are the same stiffness (JSON keeps them apart as float and
    // integer), so every number is hashed as a double.
    nlohmann::json kept = root;
    const std::function<void(nlohmann::json&)> asDoubles = [&](nlohmann::json& v) {
      if (v.is_number()) {
        v = v.get<double>();
      } else if (v.is_structured()) {
        for (auto& item : v) asDoubles(item);
      }
    };
    asDoubles(kept);
    kept.erase("output");
    kept.erase("max_overlap_ratio");
    kept.erase("description");  // words and the laboratory's curve shape nothing that is simulated
    kept.erase("laboratory");
    auto hash = [](const nlohmann::json& j) {
      std::uint64_t h = 1469598103934665603ull;  // FNV-1a over the canonical dump (keys sorted)
      for (const unsigned char ch : j.dump()) h = (h ^ ch) * 1099511628211ull;
      char hex[17];
      std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(h));
      return std::string(hex);
    };
    nlohmann::json specimen = kept;
    specimen.erase("procedure");  // the settling does not depend on it (a film's included)
    c.specimen_fingerprint = hash(specimen);
    if (kept.contains("procedure") && kept["procedure"].is_object())
      for (const char* key : {"gyrations", "n_ini", "n_des", "n_max"}) kept["procedure"].erase(key);
    c.fingerprint = hash(kept);
  }

  c.description = r.string("description", "");
  const JsonReader g = r.object("gradation");
  if (g.has("preset")) {
    c.gradation = gradationPreset(g.string("preset"), file + ": /gradation/preset");
  } else {
    c.gradation.sieves_mm = g.numbers("sieves_mm");
    c.gradation.passing_percent = g.numbers("passing_percent");
  }
  g.rejectUnknownKeys();
  validateGradation(c.gradation, file + ": /gradation");

  c.shapes = r.string("shapes", "");
  if (!c.shapes.empty() && c.shapes != "spheres") {
    std::filesystem::path p(c.shapes);
    if (p.is_relative()) p = std::filesystem::path(base_dir) / p;
    c.shapes = p.lexically_normal().string();
    if (!std::filesystem::is_directory(c.shapes)) r.fail("shapes", "no such folder: " + c.shapes);
  }
  c.cutoff_mm = r.positive("cutoff_mm", c.cutoff_mm);
  if (c.cutoff_mm >= c.gradation.sieves_mm.front())
    r.fail("cutoff_mm", "is not below the largest sieve, so no stone would be modelled");

  const JsonReader mould = r.object("mould");
  c.mould_diameter_mm = mould.positive("diameter_mm", c.mould_diameter_mm);
  mould.rejectUnknownKeys();
  // A stone must fit the mould with room to move: its largest size below half the diameter.
  if (c.gradation.sieves_mm.front() > 0.5 * c.mould_diameter_mm)
    mould.fail("diameter_mm", "mould too small for the largest stone (" +
                                  std::to_string(c.gradation.sieves_mm.front()) +
                                  " mm needs a mould of at least twice that)");

  const JsonReader specimen = r.object("specimen");
  if (specimen.has("mass_g")) c.specimen_mass_g = specimen.positive("mass_g", 0.0);
  if (specimen.has("height_mm")) c.specimen_height_mm = specimen.positive("height_mm", 0.0);
  if ((c.specimen_mass_g > 0.0) == (c.specimen_height_mm > 0.0))
    specimen.fail("", "give exactly one of mass_g and height_mm");
  specimen.rejectUnknownKeys();

  if (r.has("stone")) c.stone = parseStone(r.object("stone"));
  if (r.has("mastic")) c.mastic = parseMastic(r.object("mastic"));
  if (r.has("procedure")) c.procedure = parseProcedure(r.object("procedure"));
  if (r.has("volumetrics")) {
    const JsonReader v = r.object("volumetrics");
    c.volumetrics.gmm = v.number("gmm", 0.0);
    if (v.has("gmm") && !(c.volumetrics.gmm > 0.0)) v.fail("gmm", "must be a positive number");
    c.volumetrics.gsb = v.positive("gsb", c.volumetrics.gsb);
    c.volumetrics.binder_percent = v.number("binder_percent", c.volumetrics.binder_percent);
    if (!(c.volumetrics.binder_percent >= 0.0 && c.volumetrics.binder_percent < 100.0))
      v.fail("binder_percent", "must be within 0-100");
    c.volumetrics.gb = v.positive("gb", c.volumetrics.gb);
    v.rejectUnknownKeys();
  }
  if (r.has("laboratory")) {
    const JsonReader l = r.object("laboratory");
    c.laboratory.source = l.string("source");
    c.laboratory.gyrations = l.numbers("gyrations");
    c.laboratory.gmm_percent = l.numbers("gmm_percent");
    l.rejectUnknownKeys();
    if (c.laboratory.gyrations.empty()) l.fail("gyrations", "must not be empty");
    if (c.laboratory.gyrations.size() != c.laboratory.gmm_percent.size())
      l.fail("gmm_percent", "must have one value per entry of gyrations");
    for (size_t i = 0; i < c.laboratory.gyrations.size(); ++i) {
      const double n = c.laboratory.gyrations[i];
      if (!(n >= 0.0 && n == std::floor(n)) || (i > 0 && !(n > c.laboratory.gyrations[i - 1])))
        l.fail("gyrations/" + std::to_string(i), "must be whole numbers >= 0, increasing");
      const double g = c.laboratory.gmm_percent[i];
      if (!(g > 0.0 && g <= 100.0)) l.fail("gmm_percent/" + std::to_string(i), "must be in (0, 100]");
    }
  }
  if (r.has("fidelity")) {
    const JsonReader f = r.object("fidelity");
    c.fidelity.iou_at_top_size = f.positive("iou_at_top_size", c.fidelity.iou_at_top_size);
    c.fidelity.iou_at_cutoff = f.positive("iou_at_cutoff", c.fidelity.iou_at_cutoff);
    if (c.fidelity.iou_at_top_size >= 1.0) f.fail("iou_at_top_size", "must be below 1");
    if (c.fidelity.iou_at_cutoff >= 1.0) f.fail("iou_at_cutoff", "must be below 1");
    c.fidelity.max_spheres = f.wholeNumber("max_spheres", c.fidelity.max_spheres);
    f.rejectUnknownKeys();
  }
  if (r.has("time_step")) {
    const JsonReader t = r.child("time_step");
    if (t.value().is_string() && t.value().get<std::string>() == "auto")
      c.time_step = 0.0;
    else if (t.value().is_number() && t.value().get<double>() > 0.0)
      c.time_step = t.value().get<double>();
    else
      t.fail("", "must be a positive number or \"auto\"");
  }
  if (r.has("time_step_safety")) {
    c.time_step_safety = r.positive("time_step_safety", c.time_step_safety);
    if (c.time_step_safety > 1.0) r.fail("time_step_safety", "must be in (0, 1]");
  }
  if (r.has("max_overlap_ratio")) {
    c.max_overlap_ratio = r.positive("max_overlap_ratio", c.max_overlap_ratio);
    if (c.max_overlap_ratio > 1.0) r.fail("max_overlap_ratio", "must be in (0, 1]");
  }
  if (r.has("settle")) {
    const JsonReader s = r.object("settle");
    c.settle_kinetic_energy = s.positive("kinetic_energy_per_stone", c.settle_kinetic_energy);
    c.settle_max_s = s.positive("max_s", c.settle_max_s);
    s.rejectUnknownKeys();
  }
  if (r.has("output")) {
    const JsonReader o = r.object("output");
    c.vtu = o.boolean("vtu", c.vtu);
    o.rejectUnknownKeys();
  }
  if (r.has("seed")) {
    const double s = r.number("seed");
    if (!(s >= 0.0 && s == static_cast<double>(static_cast<std::uint64_t>(s))))
      r.fail("seed", "must be a whole number >= 0");
    c.seed = static_cast<std::uint64_t>(s);
  }
  r.rejectUnknownKeys();
  const bool gsb_given = r.has("volumetrics") && r.value()["volumetrics"].contains("gsb");
  validateMixtureVolumes(c, gsb_given);
  return c;
}

MixtureConfig loadMixture(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open the mixture file");
  std::ostringstream text;
  text << in.rdbuf();
  return parseMixture(text.str(), path, std::filesystem::path(path).parent_path().string());
}

}  // namespace clumpkit::compact
