// SPDX-License-Identifier: GPL-3.0-or-later
// Gradations and stone sampling: presets, validation messages, and class masses against the gradation.
#include <clumpkit/compact/compaction.hpp>
#include <clumpkit/compact/error.hpp>
#include <clumpkit/compact/mixture.hpp>
#include <clumpkit/compact/mixture_config.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <sstream>
#include <string>
#include <vector>

using namespace clumpkit::compact;

TEST(Gradation, PresetsAreValidAndMonotone) {
  for (const char* name : {"superpave-12.5", "ac-13", "sma-13"}) {
    const Gradation g = gradationPreset(name);
    EXPECT_NO_THROW(validateGradation(g)) << name;
  }
  const Gradation sp = gradationPreset("superpave-12.5");
  // Mid-band of the control points and the 0.45-power line in between.
  EXPECT_DOUBLE_EQ(sp.passing_percent[1], 95.0);
  EXPECT_DOUBLE_EQ(sp.passing_percent[4], 43.0);
  EXPECT_NEAR(sp.passing_percent[2], 100.0 * std::pow(9.5 / 19.0, 0.45), 1e-12);
  EXPECT_LE(sp.passing_percent[2], 90.0);
}

TEST(Gradation, BadInputNamesTheField) {
  try {
    gradationPreset("ac-20");
    FAIL() << "unknown preset accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/gradation/preset"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("ac-20"), std::string::npos);
  }
  Gradation not_monotone{{13.2, 9.5, 4.75}, {100.0, 60.0, 70.0}};
  try {
    validateGradation(not_monotone);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/gradation/passing_percent/2"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("not monotone"), std::string::npos);
  }
  EXPECT_THROW(validateGradation({{13.2, 9.5}, {100.0, 120.0}}), InputError);
  EXPECT_THROW(validateGradation({{13.2, 9.5}, {100.0, -1.0}}), InputError);
  EXPECT_THROW(validateGradation({{9.5, 13.2}, {100.0, 50.0}}), InputError);
  EXPECT_THROW(validateGradation({{13.2, 9.5}, {100.0}}), InputError);
}

TEST(Gradation, ClassesAboveCutoffShareTheCoarseMass) {
  const Gradation g = gradationPreset("ac-13");
  const auto classes = sizeClasses(g, 2.36);
  ASSERT_EQ(classes.size(), 4u);  // 16-13.2, 13.2-9.5, 9.5-4.75, 4.75-2.36
  double sum = 0.0;
  for (const auto& c : classes) sum += c.mass_fraction;
  EXPECT_NEAR(sum, 1.0, 1e-12);
  EXPECT_NEAR(finesFraction(g, 2.36), 0.37, 1e-12);
  // 9.5-4.75 mm holds (76.5 - 53) / (100 - 37) of the stones.
  EXPECT_NEAR(classes[2].mass_fraction, 23.5 / 63.0, 1e-12);
  // A cut-off between sieves interpolates on log size.
  EXPECT_GT(finesFraction(g, 3.0), 0.37);
  EXPECT_LT(finesFraction(g, 3.0), 0.53);
}

TEST(StoneSampling, ClassMassesMatchTheGradationWithinOnePercent) {
  const auto classes = sizeClasses(gradationPreset("ac-13"), 2.36);
  const std::vector<LibraryShape> library = {{"a", 0.45}, {"b", 0.30}, {"c", 0.52}};
  const double total = 1100.0;
  const auto stones = sampleStones(classes, library, total, 2650.0, 7);
  std::vector<double> mass(classes.size(), 0.0);
  for (const auto& s : stones) {
    mass[static_cast<size_t>(s.size_class)] += s.mass_g;
    EXPECT_GE(s.size_mm, classes[static_cast<size_t>(s.size_class)].lower_mm);
    EXPECT_LE(s.size_mm, classes[static_cast<size_t>(s.size_class)].upper_mm);
  }
  for (size_t c = 0; c < classes.size(); ++c)
    EXPECT_NEAR(mass[c] / (classes[c].mass_fraction * total), 1.0, 0.01) << "class " << c;
  // Same seed, same stones.
  const auto again = sampleStones(classes, library, total, 2650.0, 7);
  ASSERT_EQ(again.size(), stones.size());
  for (size_t i = 0; i < stones.size(); ++i) EXPECT_EQ(again[i].size_mm, stones[i].size_mm);
  EXPECT_THROW(sampleStones(classes, {}, total, 2650.0, 7), InputError);
}

// The specimen volumes against a hand calculation: 1,000 g of stones (377,358.5 mm^3 at 2.65 g/cm^3) with
// 30 % of the aggregate passing the 2.36 mm cut-off (428.57 g of fines) and 5 % binder by mix mass
// (75.188 g): 1,503.76 g of mix. With Gmm 2.45 the voidless volume is 1,503.76 / 2.45 cm^3; without it, the
// stones plus the fines over Gsb 2.65 plus the binder over Gb 1.03.
TEST(Volumetrics, MasticAndVoidlessVolumesByHand) {
  MixtureConfig config;
  config.gradation = Gradation{{9.5, 4.75, 2.36, 1.18}, {100.0, 60.0, 30.0, 15.0}};
  config.cutoff_mm = 2.36;
  const double stone_g = 1000.0, stone_mm3 = 1000.0 / 2.65 * 1000.0;
  const double fines_g = 1000.0 * 0.3 / 0.7, binder_g = (stone_g + fines_g) * 0.05 / 0.95;
  const double mix_g = stone_g + fines_g + binder_g;
  EXPECT_NEAR(mix_g, 1503.7594, 1e-4);

  config.volumetrics.gmm = 2.45;
  const SpecimenVolumes with_gmm = specimenVolumes(config, stone_g, stone_mm3);
  EXPECT_NEAR(with_gmm.mix_mass_g, mix_g, 1e-9);
  EXPECT_NEAR(with_gmm.voidless_volume_mm3, 613779.35, 0.01);
  EXPECT_NEAR(with_gmm.mastic_volume_mm3, 613779.35 - 377358.49, 0.01);

  config.volumetrics.gmm = 0.0;
  const SpecimenVolumes from_gravities = specimenVolumes(config, stone_g, stone_mm3);
  EXPECT_NEAR(from_gravities.mastic_volume_mm3, 428.5714 / 2.65 * 1000.0 + 75.18797 / 1.03 * 1000.0, 0.1);
  EXPECT_NEAR(from_gravities.voidless_volume_mm3, 377358.49 + 234723.10, 0.1);

  // In a 100 mm mould 100 mm tall (785,398.2 mm^3): %Gmm = voidless / bulk, air voids the rest.
  double gmm_percent = 0.0, air_voids = 0.0;
  volumetricsAt(with_gmm, 100.0, 100.0, &gmm_percent, &air_voids);
  EXPECT_NEAR(gmm_percent, 100.0 * 613779.35 / 785398.16, 1e-5);
  EXPECT_NEAR(air_voids, 1.0 - 613779.35 / 785398.16, 1e-7);
}

namespace {

std::vector<std::vector<std::string>> csvRows(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::vector<std::vector<std::string>> out;
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> cells;
    std::stringstream s(line);
    for (std::string cell; std::getline(s, cell, ',');) cells.push_back(cell);
    out.push_back(cells);
  }
  return out;
}

std::filesystem::path labData() { return std::filesystem::path(CLUMPKIT_SHARED_DIR) / "data/lab/tfhrc_sgc"; }

/// The gradation (column `grad_column` of gradations.csv), Gmm and binder content (column `jmf_column` of
/// jmf.csv, the as-built one) that a TFHRC mixture file states, and the Gsb it back-calculates from the
/// job mix formula's VMA and air voids (VMA = 1 - Gmb Ps / Gsb, Gmb = Gmm (1 - Va)), or, where that leaves
/// more voids than the binder fills, the largest Gsb that Gmm and the binder allow (Ps / (1 / Gmm - Pb /
/// Gb)).
void expectTheDataOf(const MixtureConfig& m, size_t grad_column, size_t jmf_column) {
  const auto grad = csvRows(labData() / "gradations.csv");
  size_t k = 0;
  for (size_t i = 1; i < grad.size(); ++i) {
    const double sieve = std::stod(grad[i][1]);
    if (sieve > m.gradation.sieves_mm.front()) continue;  // above the first sieve everything passes
    ASSERT_LT(k, m.gradation.sieves_mm.size());
    EXPECT_DOUBLE_EQ(m.gradation.sieves_mm[k], sieve);
    EXPECT_NEAR(m.gradation.passing_percent[k], std::stod(grad[i][grad_column]), 1e-9) << sieve << " mm";
    ++k;
  }
  EXPECT_EQ(k, m.gradation.sieves_mm.size());
  double gmm = 0.0, pb = 0.0, va = 0.0, vma = 0.0;
  for (const auto& r : csvRows(labData() / "jmf.csv")) {
    if (r[0] == "Gmm") gmm = std::stod(r[jmf_column]);
    if (r[0] == "Pb (%)") pb = std::stod(r[jmf_column]);
    if (r[0] == "Va at Ndes (%)") va = std::stod(r[jmf_column]);
    if (r[0] == "VMA (%)") vma = std::stod(r[jmf_column]);
  }
  EXPECT_DOUBLE_EQ(m.volumetrics.gmm, gmm);
  EXPECT_DOUBLE_EQ(m.volumetrics.binder_percent, pb);
  const double ps = 1.0 - pb / 100.0;
  const double gsb = std::min(gmm * (1.0 - va / 100.0) * ps / (1.0 - vma / 100.0),
                              ps / (1.0 / gmm - pb / 100.0 / m.volumetrics.gb));
  EXPECT_NEAR(m.volumetrics.gsb, gsb, 1e-3);
  EXPECT_NEAR(m.stone.density, 1000.0 * m.volumetrics.gsb, 0.5);
  // A 150 mm file's stones are those above its cut-off (a sieve of the gradation) of a 4,750 g specimen.
  if (m.mould_diameter_mm == 150.0) {
    const auto& sieves = m.gradation.sieves_mm;
    const auto at = std::find(sieves.begin(), sieves.end(), m.cutoff_mm);
    ASSERT_NE(at, sieves.end()) << "the cut-off is not a sieve of the gradation";
    const double passing = m.gradation.passing_percent[static_cast<size_t>(at - sieves.begin())];
    EXPECT_NEAR(m.specimen_mass_g, 4750.0 * ps * (1.0 - passing / 100.0), 0.05);
  }
  EXPECT_NEAR(m.procedure.angle_deg, 1.16, 1e-12);
  EXPECT_NEAR(m.procedure.pressure_kpa, 600.0, 1e-12);
}

}  // namespace

// The TFHRC mixture files state facts taken from the laboratory data in ../shared: they must be the data's
// own (the control's replicates' mean %Gmm at every N, the 40RAP mixtures' as-built air voids at N_des, the
// as-built gradations, Gmm and binder contents).
TEST(LaboratoryMixture, TfhrcMixturesStateTheDataTheyCite) {
  if (!std::filesystem::exists(labData() / "compaction_curves_20RAP.csv"))
    GTEST_SKIP() << "the laboratory data (" << labData().string() << ") is not here";
  const auto curve = csvRows(labData() / "compaction_curves_20RAP.csv");
  ASSERT_EQ(curve.size(), 52u);  // header and N = 0..50
  for (const char* name : {"tfhrc-control.json", "tfhrc-control-100mm.json"}) {
    SCOPED_TRACE(name);
    const MixtureConfig m = loadMixture(std::string(CLUMPKIT_SOURCE_DIR "/data/mixtures/") + name);
    ASSERT_EQ(m.laboratory.gyrations.size(), 51u);
    for (size_t n = 0; n <= 50; ++n) {
      const auto& r = curve[n + 1];
      const double mean = (std::stod(r[1]) + std::stod(r[2]) + std::stod(r[3])) / 3.0;
      EXPECT_EQ(m.laboratory.gyrations[n], static_cast<double>(n));
      EXPECT_NEAR(m.laboratory.gmm_percent[n], mean, 0.005 + 1e-9) << "N = " << n;
    }
    expectTheDataOf(m, 4, 6);  // the 20RAP columns
  }
  const MixtureConfig control = loadMixture(CLUMPKIT_SOURCE_DIR "/data/mixtures/tfhrc-control.json");
  EXPECT_EQ(control.mould_diameter_mm, 150.0);
  EXPECT_EQ(control.procedure.n_des, 50);
  const struct {
    const char* file;
    size_t grad_column, jmf_column;
  } rap[] = {{"tfhrc-40rap-b.json", 2, 2}, {"tfhrc-40rap-p.json", 3, 4}};
  for (const auto& r : rap) {
    SCOPED_TRACE(r.file);
    const MixtureConfig m = loadMixture(std::string(CLUMPKIT_SOURCE_DIR "/data/mixtures/") + r.file);
    expectTheDataOf(m, r.grad_column, r.jmf_column);
    double va = 0.0;
    for (const auto& row : csvRows(labData() / "jmf.csv"))
      if (row[0] == "Va at Ndes (%)") va = std::stod(row[r.jmf_column]);
    ASSERT_EQ(m.laboratory.gyrations.size(), 1u);
    EXPECT_EQ(m.laboratory.gyrations[0], 50.0);
    EXPECT_NEAR(m.laboratory.gmm_percent[0], 100.0 - va, 1e-9);
    EXPECT_EQ(m.mould_diameter_mm, 150.0);
    EXPECT_EQ(m.procedure.n_des, 50);
  }
}
