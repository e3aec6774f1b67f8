// SPDX-License-Identifier: GPL-3.0-or-later
// The compaction job: shape library -> stone list -> placement in a tall mould -> settling under gravity ->
// static pressing or gyratory compaction -> the curves and volumetrics a pavement lab reports.
#include "compaction.hpp"

#include "commands.hpp"
#include "progress.hpp"
#include "svg_plot.hpp"

#include "clumpkit/clump/generate.hpp"
#include "clumpkit/clump/io.hpp"
#include "clumpkit/clump/mass_properties.hpp"
#include "clumpkit/clump/mesh.hpp"
#include "clumpkit/clump/mesh_check.hpp"
#include "clumpkit/dem/output.hpp"
#include "clumpkit/dem/world.hpp"

#include <nlohmann/json.hpp>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <map>
#include <random>
#include <sstream>
#include <stdexcept>
#include <unordered_map>

namespace clumpkit::app {

namespace fs = std::filesystem;
using dem::Vec3;

namespace {

constexpr double kMm = 1e-3;  // metres per millimetre

/// A shape of the library in SI-independent form: spheres and mass properties in its own units, plus the
/// intermediate principal extent that maps it onto a sieve size.
struct TemplateShape {
  std::string name;
  clump::Spheres spheres;      ///< in `unit_m` metres per unit
  clump::MassProperties mass;  ///< per unit density, own units
  double size = 0.0;           ///< intermediate principal extent, own units
  double unit_m = 1e-3;        ///< metres per unit
};

double lengthUnitInMetres(const std::string& units, const std::string& where) {
  if (units == "mm") return 1e-3;
  if (units == "cm") return 1e-2;
  if (units == "m") return 1.0;
  throw InputError(where + ": unknown or missing length unit '" + units + "' (mm, cm or m)");
}

/// Extent along the intermediate principal axis of the given points (mesh vertices or sphere extremes).
double intermediateExtent(const std::vector<Eigen::Vector3d>& points, const clump::MassProperties& mp) {
  Eigen::Vector3d low = Eigen::Vector3d::Constant(INFINITY), high = -low;
  for (const auto& p : points) {
    const Eigen::Vector3d q = mp.principal_axes.transpose() * (p - mp.centroid);
    low = low.cwiseMin(q);
    high = high.cwiseMax(q);
  }
  Eigen::Vector3d extent = high - low;
  std::sort(extent.data(), extent.data() + 3);
  return extent[1];
}

bool isMeshFile(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext == ".stl" || ext == ".obj" || ext == ".ply" || ext == ".off";
}

bool isClumpFile(const fs::path& p) {
  if (p.extension() != ".json") return false;
  std::ifstream in(p);
  std::string head(256, '\0');
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  return head.find("clumpkit-clump") != std::string::npos;
}

/// Target IoU for a class: linear in size between the cut-off and the top size (fine stones get fewer
/// spheres, since they matter less to the skeleton and cost the same per sphere).
double classTargetIou(const MixtureConfig& c, double class_upper_mm) {
  const double top = c.gradation.sieves_mm.front();
  const double t = std::clamp((class_upper_mm - c.cutoff_mm) / std::max(top - c.cutoff_mm, 1e-9), 0.0, 1.0);
  return c.fidelity.iou_at_cutoff + t * (c.fidelity.iou_at_top_size - c.fidelity.iou_at_cutoff);
}

/// Loads (or converts and caches) every shape of the library at one fidelity level.
std::vector<TemplateShape> loadLibrary(const MixtureConfig& config, double target_iou,
                                       const fs::path& cache_dir, int threads) {
  std::vector<TemplateShape> shapes;
  if (config.shapes == "spheres") {
    TemplateShape s;
    s.name = "sphere";
    s.spheres.push_back({Eigen::Vector3d::Zero(), 0.5});
    s.mass.volume = M_PI / 6.0;
    s.mass.inertia = Eigen::Matrix3d::Identity() * (0.4 * s.mass.volume * 0.25);
    s.mass.principal_moments = Eigen::Vector3d::Constant(s.mass.inertia(0, 0));
    s.mass.d_eq = 1.0;
    s.size = 1.0;
    s.unit_m = 1e-3;
    shapes.push_back(s);
    return shapes;
  }
  const fs::path dir = config.shapes.empty() ? fs::path(defaultShapeLibrary()) : fs::path(config.shapes);
  std::vector<fs::path> files;
  if (fs::is_directory(dir))
    for (const auto& entry : fs::recursive_directory_iterator(dir))
      if (entry.is_regular_file() && (isMeshFile(entry.path()) || isClumpFile(entry.path())))
        files.push_back(entry.path());
  std::sort(files.begin(), files.end());
  if (files.empty())
    throw InputError(config.file + ": /shapes: the shape library " + dir.string() +
                     " holds no mesh (.stl .obj .ply .off) and no clumpkit-clump file");
  fs::create_directories(cache_dir);
  for (const auto& file : files) {
    TemplateShape s;
    s.name = file.filename().string();
    clump::ClumpTemplate tpl;
    double mesh_size = 0.0;  // the mesh's own extent, so every fidelity level maps to the same sieve size
    if (isClumpFile(file)) {
      tpl = clump::readClumpJson(file.string());
    } else {
      const clump::Mesh source = clump::loadMesh(file.string());
      {
        const clump::MassProperties mp = clump::computeMassProperties(source);
        std::vector<Eigen::Vector3d> vertices;
        for (Eigen::Index i = 0; i < source.V.rows(); ++i) vertices.push_back(source.V.row(i).transpose());
        mesh_size = intermediateExtent(vertices, mp);
      }
      // Cached by content and fidelity so a re-run (or another mixture) does not convert again.
      const std::string sha = clump::sha256File(file.string());
      char key[64];
      std::snprintf(key, sizeof key, "-iou%.3f-n%d-s%llu.clump.json", target_iou, config.fidelity.max_spheres,
                    static_cast<unsigned long long>(config.seed));
      const fs::path cached = cache_dir / (sha.substr(0, 16) + key);
      if (fs::exists(cached)) {
        tpl = clump::readClumpJson(cached.string());
      } else {
        const clump::Mesh mesh = clump::repairMesh(source, {}, file.string());
        const clump::MassProperties mp = clump::computeMassProperties(mesh);
        clump::GenerateOptions go;
        go.target_iou = target_iou;
        go.max_spheres = config.fidelity.max_spheres;
        go.seed = config.seed;
        go.threads = threads;
        const clump::GenerateResult result = clump::generate(mesh, mp, go);
        tpl.source_file = file.string();
        tpl.source_sha256 = sha;
        tpl.units = mesh.units.empty() ? "mm" : mesh.units;
        tpl.mass = mp;
        tpl.spheres = result.spheres;
        tpl.metrics = result.metrics;
        tpl.method = clump::methodName(go.method);
        tpl.seed = go.seed;
        clump::writeClumpJson(tpl, cached.string());
      }
    }
    s.spheres = tpl.spheres;
    s.mass = tpl.mass;
    s.unit_m = lengthUnitInMetres(tpl.units.empty() ? "mm" : tpl.units, file.string() + ": source.units");
    std::vector<Eigen::Vector3d> extremes;
    for (const auto& sp : s.spheres)
      for (int axis = 0; axis < 3; ++axis)
        for (double sign : {-1.0, 1.0})
          extremes.push_back(sp.center + sign * sp.radius * s.mass.principal_axes.col(axis));
    s.size = mesh_size > 0.0 ? mesh_size : intermediateExtent(extremes, s.mass);
    if (!(s.size > 0.0) || s.spheres.empty())
      throw InputError(file.string() + ": the clump has no spheres or no extent");
    shapes.push_back(std::move(s));
  }
  return shapes;
}

Eigen::Quaterniond randomOrientation(std::mt19937_64& rng) {
  // Shoemake's uniform random rotation.
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double u1 = u(rng), u2 = u(rng), u3 = u(rng);
  const double a = std::sqrt(1.0 - u1), b = std::sqrt(u1);
  return Eigen::Quaterniond(a * std::sin(2 * M_PI * u2), a * std::cos(2 * M_PI * u2),
                            b * std::sin(2 * M_PI * u3), b * std::cos(2 * M_PI * u3))
      .normalized();
}

struct Stone {
  int size_class = 0;
  int shape = 0;
  double scale = 1.0;    ///< template units to metres
  double bound_m = 0.0;  ///< bounding radius about the centre of mass
  double volume_m3 = 0.0;
};

/// Mean equivalent-sphere diameter of the stones, weighted by mass, m.
double massWeightedStoneSize(const std::vector<Stone>& stones) {
  double volume = 0.0, weighted = 0.0;
  for (const Stone& s : stones) {
    volume += s.volume_m3;
    weighted += s.volume_m3 * std::cbrt(6.0 * s.volume_m3 / M_PI);
  }
  return volume > 0.0 ? weighted / volume : 0.0;
}

/// Bins placed bounding spheres on a coarse grid so placement tests only neighbours.
class PlacementGrid {
 public:
  explicit PlacementGrid(double cell) : cell_(cell) {}
  bool fits(const Vec3& p, double r) const {
    const int reach = static_cast<int>(std::ceil((r + max_radius_) / cell_));
    const Eigen::Vector3i c = key(p);
    for (int i = -reach; i <= reach; ++i)
      for (int j = -reach; j <= reach; ++j)
        for (int k = -reach; k <= reach; ++k) {
          auto it = cells_.find(hash(c + Eigen::Vector3i(i, j, k)));
          if (it == cells_.end()) continue;
          for (int idx : it->second)
            if ((centers_[static_cast<size_t>(idx)] - p).norm() < r + radii_[static_cast<size_t>(idx)])
              return false;
        }
    return true;
  }
  void add(const Vec3& p, double r) {
    cells_[hash(key(p))].push_back(static_cast<int>(centers_.size()));
    centers_.push_back(p);
    radii_.push_back(r);
    max_radius_ = std::max(max_radius_, r);
  }

 private:
  Eigen::Vector3i key(const Vec3& p) const {
    return Eigen::Vector3i(static_cast<int>(std::floor(p.x() / cell_)),
                           static_cast<int>(std::floor(p.y() / cell_)),
                           static_cast<int>(std::floor(p.z() / cell_)));
  }
  static long long hash(const Eigen::Vector3i& c) {
    return (static_cast<long long>(c.x()) * 73856093LL) ^ (static_cast<long long>(c.y()) * 19349663LL) ^
           (static_cast<long long>(c.z()) * 83492791LL);
  }
  double cell_;
  double max_radius_ = 0.0;
  std::unordered_map<long long, std::vector<int>> cells_;
  std::vector<Vec3> centers_;
  std::vector<double> radii_;
};

/// Places the stones without overlap of their member spheres (in their given orientations) in a tall
/// column inside the mould, in a seeded random order of sizes, at random positions. Returns the centre
/// positions. The random order makes a mixed column, as a laboratory pours a mixed batch; placing the
/// largest first would build a column graded from coarse at the bottom to fine at the top. Testing the
/// member spheres rather than bounding spheres lets elongated and flat stones nest: the column comes out
/// denser and shorter, and the settling, most of which is the fall, shorter with it.
std::vector<Vec3> placeStones(const std::vector<Stone>& stones,
                              const std::vector<std::vector<dem::SphereDef>>& members,
                              const std::vector<Eigen::Quaterniond>& orientations, double mould_radius,
                              double bond_gap, const std::string& mould_field, std::mt19937_64& rng,
                              double* column_top) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<size_t> order(stones.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  // Fisher-Yates with our own index draw: std::shuffle's sequence differs between standard libraries.
  for (size_t i = order.size(); i > 1; --i) {
    const size_t k = std::min(i - 1, static_cast<size_t>(u(rng) * static_cast<double>(i)));
    std::swap(order[i - 1], order[k]);
  }
  double max_bound = 0.0, max_member = 0.0;
  for (const auto& s : stones) max_bound = std::max(max_bound, s.bound_m);
  for (const auto& m : members)
    for (const auto& sp : m) max_member = std::max(max_member, sp.radius);
  // Member radii are grown by 2 % for the test, so no stones touch at t = 0, and by half the mastic film,
  // so no bonds form in the air (bond_gap = 0 without mastic).
  constexpr double kClearance = 1.02;
  const double film = 0.5 * bond_gap;
  auto grown = [&](double r) { return r * kClearance + film; };
  PlacementGrid grid(2.0 * grown(max_member));
  std::vector<Vec3> positions(stones.size(), Vec3::Zero());
  std::vector<Vec3> world_members;
  double top = 0.0;
  double floor_z = 0.0;  // rises as layers fill so that tries concentrate near the current top
  for (size_t n = 0; n < order.size(); ++n) {
    const size_t id = order[n];
    const Stone& s = stones[id];
    const auto& body = members[id];
    const Eigen::Matrix3d rot = orientations[id].toRotationMatrix();
    // The bounding sphere keeps the stone inside the mould and above the bottom platen.
    const double reach = mould_radius - s.bound_m * kClearance - film;
    if (reach <= 0.0)
      throw InputError(mould_field +
                       ": mould too small for a stone with its mastic film (its bounding sphere, grown by "
                       "half of mastic.gap_mm, does not fit)");
    bool placed = false;
    for (int attempt = 0; !placed; ++attempt) {
      const double layer = 4.0 * max_bound;
      const double rr = reach * std::sqrt(u(rng)), phi = 2.0 * M_PI * u(rng);
      const Vec3 p(rr * std::cos(phi), rr * std::sin(phi), floor_z + s.bound_m * kClearance + layer * u(rng));
      world_members.clear();
      bool fits = true;
      for (const auto& sp : body) {
        world_members.push_back(p + rot * sp.center);
        if (!grid.fits(world_members.back(), grown(sp.radius))) {
          fits = false;
          break;
        }
      }
      if (fits) {
        for (size_t k = 0; k < body.size(); ++k) grid.add(world_members[k], grown(body[k].radius));
        positions[id] = p;
        top = std::max(top, p.z() + s.bound_m);
        placed = true;
      } else if (attempt % 200 == 199) {
        floor_z += 0.5 * max_bound;  // this layer is full enough: move up
      }
    }
  }
  *column_top = top;
  return positions;
}

struct ContactSummary {
  double coordination = 0.0, mean_force = 0.0;
};

ContactSummary summariseContacts(const dem::World& world) {
  const auto contacts = world.contacts();
  std::map<std::pair<int, int>, Vec3> pair_force;  // clump pairs: several sphere contacts make one contact
  for (const auto& c : contacts) {
    if (c.b < 0) continue;
    const auto key = std::minmax(c.a, c.b);
    auto it = pair_force.find(key);
    if (it == pair_force.end())
      pair_force.emplace(key, c.a < c.b ? c.force : Vec3(-c.force));
    else
      it->second += c.a < c.b ? c.force : Vec3(-c.force);
  }
  ContactSummary s;
  const int n = world.numClumps();
  if (n > 0) s.coordination = 2.0 * static_cast<double>(pair_force.size()) / n;
  double sum = 0.0;
  for (const auto& [key, f] : pair_force) sum += f.norm();
  if (!pair_force.empty()) s.mean_force = sum / static_cast<double>(pair_force.size());
  return s;
}

double kineticEnergy(const dem::World& world) {
  const auto e = world.energy();
  return e.kinetic_translational + e.kinetic_rotational;
}

double topOfParticles(const dem::World& world) {
  double top = -INFINITY;
  for (int s = 0; s < world.numSpheres(); ++s)
    top = std::max(top, world.spherePosition(s).z() + world.sphereRadius(s));
  return top;
}

/// The core of a specimen: a cylinder on the mould axis, clear of the mould wall and of the platens (or the
/// free surface) by a band of a few stone sizes, where the walls no longer order the packing.
struct Core {
  double radius = 0.0, z_low = 0.0, z_high = 0.0;  ///< m
  bool empty() const { return !(radius > 0.0 && z_high > z_low); }
};

Core coreOf(double mould_radius, double bottom, double top, double band) {
  Core core;
  core.radius = mould_radius - band;
  core.z_low = bottom + band;
  core.z_high = top - band;
  return core;
}

/// Stone fraction of the core, sampled on a regular lattice of points (a point held by several member
/// spheres counts once, so overlaps inside a clump or between stones do not count twice). NaN for an
/// empty core. The lattice is walked cell by cell so that each point tests only nearby spheres.
double coreSolidFraction(const dem::World& world, const Core& core) {
  if (core.empty() || world.numSpheres() == 0) return std::nan("");
  double rmax = 0.0, rmin = INFINITY;
  std::vector<Vec3> centre(static_cast<size_t>(world.numSpheres()));
  std::vector<double> r2(centre.size());
  for (int s = 0; s < world.numSpheres(); ++s) {
    rmax = std::max(rmax, world.sphereRadius(s));
    rmin = std::min(rmin, world.sphereRadius(s));
    centre[static_cast<size_t>(s)] = world.spherePosition(s);
    r2[static_cast<size_t>(s)] = world.sphereRadius(s) * world.sphereRadius(s);
  }
  const double volume = M_PI * core.radius * core.radius * (core.z_high - core.z_low);
  // Spacing: fine against the smallest sphere (the sampling error falls as its square), at most ~4e6 points.
  const double h = std::max(rmin / 8.0, std::cbrt(volume / 4e6));
  const int m = std::max(1, static_cast<int>(std::ceil(2.0 * rmax / h)));  // lattice points per cell edge
  const double cell = m * h;
  const double x0 = -core.radius, z0 = core.z_low;
  const int nxy = static_cast<int>(std::ceil(2.0 * core.radius / cell));
  const int nz = static_cast<int>(std::ceil((core.z_high - core.z_low) / cell));
  // Bins with one cell of padding, since a sphere holding a point has its centre within 2 rmax of it.
  const int px = nxy + 2, pz = nz + 2;
  std::vector<std::vector<int>> bins(static_cast<size_t>(px) * px * pz);
  auto bin = [&](int i, int j, int k) -> std::vector<int>& {
    return bins[(static_cast<size_t>(k + 1) * px + static_cast<size_t>(j + 1)) * px +
                static_cast<size_t>(i + 1)];
  };
  for (int s = 0; s < world.numSpheres(); ++s) {
    const Vec3& p = centre[static_cast<size_t>(s)];
    const int i = static_cast<int>(std::floor((p.x() - x0) / cell));
    const int j = static_cast<int>(std::floor((p.y() - x0) / cell));
    const int k = static_cast<int>(std::floor((p.z() - z0) / cell));
    if (i < -1 || j < -1 || k < -1 || i > nxy || j > nxy || k > nz) continue;
    bin(i, j, k).push_back(s);
  }
  long long inside = 0, total = 0;  // integer counts: the same sums on any number of threads
#pragma omp parallel for num_threads(world.threads()) schedule(dynamic) reduction(+ : inside, total)
  for (int k = 0; k < nz; ++k) {
    std::vector<int> near;
    for (int j = 0; j < nxy; ++j)
      for (int i = 0; i < nxy; ++i) {
        near.clear();
        for (int dk = -1; dk <= 1; ++dk)
          for (int dj = -1; dj <= 1; ++dj)
            for (int di = -1; di <= 1; ++di) {
              const auto& b = bin(i + di, j + dj, k + dk);
              near.insert(near.end(), b.begin(), b.end());
            }
        for (int c = 0; c < m; ++c) {
          const double z = z0 + (k * m + c + 0.5) * h;
          if (z > core.z_high) break;
          for (int b = 0; b < m; ++b) {
            const double y = x0 + (j * m + b + 0.5) * h;
            for (int a = 0; a < m; ++a) {
              const double x = x0 + (i * m + a + 0.5) * h;
              if (x * x + y * y > core.radius * core.radius) continue;
              ++total;
              const Vec3 q(x, y, z);
              for (int s : near)
                if ((centre[static_cast<size_t>(s)] - q).squaredNorm() <= r2[static_cast<size_t>(s)]) {
                  ++inside;
                  break;
                }
            }
          }
        }
      }
  }
  return total > 0 ? static_cast<double>(inside) / static_cast<double>(total) : std::nan("");
}

nlohmann::json coreJson(const Core& core, double fraction) {
  nlohmann::json j = {{"radius_mm", core.radius / kMm},
                      {"z_low_mm", core.z_low / kMm},
                      {"z_high_mm", core.z_high / kMm},
                      {"solid_fraction", nullptr}};
  if (std::isfinite(fraction)) j["solid_fraction"] = fraction;
  return j;
}

/// Stops the run on a non-finite state or on a member-sphere overlap beyond the mixture's max_overlap_ratio
/// of the smaller radius, and keeps the largest overlap ratio seen: how soft the contacts are for the
/// pressure (summary.json, and the checkpoints, so that a resumed run reports what a whole one does).
struct StabilityCheck {
  double limit = 0.5;  ///< WorldDef::max_overlap_ratio, for the message
  double largest = 0.0;
  void operator()(const dem::StepStats& stats, const char* stage) {
    largest = std::max(largest, stats.max_overlap_ratio);
    if (!stats.non_finite && !stats.excessive_overlap) return;
    std::ostringstream msg;
    msg << stage << ": the simulation became unstable at step " << stats.step << " (clump "
        << stats.bad_clump;
    if (stats.non_finite) {
      msg << ", non-finite values): the time step is too large for the stiffness, or the platen pressure too "
             "high for it";
    } else {
      msg << ", a sphere overlap of " << stats.max_overlap_ratio
          << " of its radius, beyond max_overlap_ratio " << limit
          << "): the contacts are too soft for the pressure (raise stone.normal_stiffness), or the "
          << "time step too large for the stiffness; a run stopped by a slowly growing overlap may go on "
          << "from its checkpoint.bin or settled.bin with a larger max_overlap_ratio (at most 1)";
    }
    // Exit code 3, as `clumpkit run` stops a simulation; settled.bin and checkpoint.bin stay as written.
    throw ExitCode{3, "compact stopped: " + msg.str()};
  }
};

std::string csvNumber(double v) {
  char buffer[40];
  std::snprintf(buffer, sizeof buffer, "%.17g", v);
  return buffer;
}

}  // namespace

std::string defaultShapeLibrary() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  for (const fs::path& candidate :
       {exe.parent_path() / "../share/clumpkit/stones", exe.parent_path() / "../../data/stones",
        fs::path(CLUMPKIT_DATA_DIR) / "stones"}) {
    if (fs::is_directory(candidate)) return fs::weakly_canonical(candidate).string();
  }
  return (fs::path(CLUMPKIT_DATA_DIR) / "stones").string();
}

double gyrationShearRate(double angle_deg, double period_s) {
  return std::tan(angle_deg * M_PI / 180.0) * 2.0 * M_PI / period_s;
}

double inertialNumber(double rate, double size_m, double pressure_pa, double density) {
  return rate * size_m / std::sqrt(pressure_pa / density);
}

SpecimenVolumes specimenVolumes(const MixtureConfig& config, double stone_mass_g, double stone_volume_mm3) {
  SpecimenVolumes v;
  v.stone_mass_g = stone_mass_g;
  v.stone_volume_mm3 = stone_volume_mm3;
  const double fines = finesFraction(config.gradation, config.cutoff_mm);
  const double fines_mass = fines < 1.0 ? stone_mass_g * fines / (1.0 - fines) : 0.0;
  const double aggregate_mass = stone_mass_g + fines_mass;
  const double pb = config.volumetrics.binder_percent / 100.0;
  const double binder_mass = aggregate_mass * pb / (1.0 - pb);
  v.mix_mass_g = aggregate_mass + binder_mass;
  if (config.volumetrics.gmm > 0.0) {
    // Gmm fixes the voidless volume of the whole mix; the mastic is what the stones do not fill of it.
    v.voidless_volume_mm3 = v.mix_mass_g / config.volumetrics.gmm * 1000.0;
    v.mastic_volume_mm3 = std::max(0.0, v.voidless_volume_mm3 - stone_volume_mm3);
  } else {
    v.mastic_volume_mm3 =
        fines_mass / config.volumetrics.gsb * 1000.0 + binder_mass / config.volumetrics.gb * 1000.0;
    v.voidless_volume_mm3 = stone_volume_mm3 + v.mastic_volume_mm3;
  }
  return v;
}

void volumetricsAt(const SpecimenVolumes& v, double mould_diameter_mm, double height_mm, double* gmm_percent,
                   double* air_voids) {
  const double bulk = M_PI * 0.25 * mould_diameter_mm * mould_diameter_mm * height_mm;
  const double filled = bulk > 0.0 ? v.voidless_volume_mm3 / bulk : 0.0;
  if (gmm_percent) *gmm_percent = 100.0 * filled;
  if (air_voids) *air_voids = 1.0 - filled;
}

/// A compaction checkpoint: where the run was and what it had measured, then the world's own bit-for-bit
/// checkpoint. A gyratory run writes checkpoint.bin once the platen has seated and after every gyration;
/// every run writes settled.bin once the specimen has settled, which may start any procedure.
struct CompactionCheckpoint {
  bool settled_only = false;  ///< settled.bin: the settled specimen, before any procedure
  std::string fingerprint;    ///< MixtureConfig::fingerprint (settled.bin: specimen_fingerprint)
  int gyrations_done = 0;
  double gyration_start = 0.0;  ///< simulated time at which the gyrations began, s
  std::int64_t settled_at = 0;
  double settled_top = 0.0, settled_core_fraction = 0.0;
  double largest_overlap_ratio = 0.0;  ///< seen so far (StabilityCheck)
  std::vector<CompactionRow> rows;
};

// Version 2: clumps numbered bottom to top, a default gyration period of 0.02 s, and libdem's contact and
// drift arithmetic of 2026-12-17; a version-1 checkpoint would not continue bit for bit under any of them.
// Version 3: the settled-specimen checkpoint, the mixed poured column and libdem's pair torques of the same
// day's second session.
// Version 4: libdem stores the clumps in its own order (sorted at the first step and after settling).
// Version 5: the column is poured testing member spheres, not bounding spheres (other stones per clump id).
// Version 6: the gyrations start once the platen has seated (a gyratory checkpoint's history has the hold).
// Version 7: the default gyration period is 0.01 s; the fingerprint hashes the mixture as written, so a
// run that left period_s to the default would otherwise continue at another period. The header keeps the
// largest overlap ratio seen.
constexpr const char* kCompactCheckpointMagic = "clumpkit-compact-checkpoint 7";
constexpr const char* kCompactCheckpointFile = "checkpoint.bin";
constexpr const char* kSettledCheckpointFile = "settled.bin";
constexpr double kPlatenMaxSpeed = 0.2;  ///< m/s: the servo platen's speed cap
/// The usual upper bound of quasi-static deformation (GDR MiDi 2004).
constexpr double kQuasiStaticInertialNumber = 1e-3;
constexpr double kSeatMaxS = 1.0;  ///< s: longest hold for the platen to seat before the gyrations

/// The servo platen carries its target force (95 %) and has slowed below a tenth of its speed cap: the
/// specimen holds the pressure, and gyrating may begin.
bool platenSeated(const dem::WallState& platen, double target_force) {
  const double carried = -platen.force.dot(platen.normal);
  return carried >= 0.95 * target_force && platen.velocity.norm() <= 0.1 * platen.def.servo_max_speed;
}

/// A row's measured values in compaction.csv order (after the gyration number).
constexpr double CompactionRow::*kRowValues[] = {&CompactionRow::time,
                                                 &CompactionRow::height_mm,
                                                 &CompactionRow::solid_fraction,
                                                 &CompactionRow::gmm_percent,
                                                 &CompactionRow::air_voids,
                                                 &CompactionRow::coordination_number,
                                                 &CompactionRow::mean_contact_force};

// Row values as C99 hex floats: exact, and NaN (a row without contacts) survives, which JSON numbers lack.
std::string exactNumber(double v) {
  char text[48];
  std::snprintf(text, sizeof text, "%a", v);
  return text;
}

double exactNumber(const nlohmann::json& j) {
  const std::string text = j.get<std::string>();
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (end == text.c_str() || *end != '\0') throw std::invalid_argument("bad number '" + text + "'");
  return v;
}

void writeCompactionCheckpoint(const fs::path& path, const CompactionCheckpoint& c, const dem::World& world) {
  nlohmann::json j;
  j["stage"] = c.settled_only ? "settled" : "gyratory";
  j["fingerprint"] = c.fingerprint;
  j["gyrations_done"] = c.gyrations_done;
  j["gyration_start"] = exactNumber(c.gyration_start);
  j["settled_at"] = c.settled_at;
  j["settled_top"] = exactNumber(c.settled_top);
  j["settled_core_fraction"] = exactNumber(c.settled_core_fraction);
  j["largest_overlap_ratio"] = exactNumber(c.largest_overlap_ratio);
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& r : c.rows) {
    nlohmann::json row = nlohmann::json::array({r.gyration});
    for (const auto value : kRowValues) row.push_back(exactNumber(r.*value));
    rows.push_back(row);
  }
  j["rows"] = rows;
  std::ostringstream out;
  out << kCompactCheckpointMagic << '\n' << j.dump() << '\n';
  world.saveCheckpoint(out);
  clump::writeFileAtomically(path.string(), out.str());
}

/// Whether a checkpoint file holds a settled specimen (settled.bin) rather than a gyratory run; a file
/// that cannot be read says no here and gets its error from readCompactionCheckpoint.
bool checkpointIsSettled(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::string magic, header;
  if (!std::getline(in, magic) || magic != kCompactCheckpointMagic || !std::getline(in, header)) return false;
  const nlohmann::json j = nlohmann::json::parse(header, nullptr, false);
  return j.is_object() && j.contains("stage") && j["stage"] == "settled";
}

/// Reads a checkpoint into `c` and `world` (built from the same mixture); throws InputError naming the
/// file when it is missing, damaged, from another mixture or from another checkpoint format version.
void readCompactionCheckpoint(const std::string& path, const MixtureConfig& config, CompactionCheckpoint* c,
                              dem::World& world) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": --resume: cannot open the checkpoint");
  std::string magic, header;
  std::getline(in, magic);
  std::getline(in, header);
  if (magic.rfind("clumpkit-compact-checkpoint ", 0) == 0 && magic != kCompactCheckpointMagic)
    throw InputError(path + ": --resume: checkpoint format '" + magic +
                     "' is from another clumpkit version (" + kCompactCheckpointMagic +
                     " expected); run the compaction again");
  if (magic != kCompactCheckpointMagic) throw InputError(path + ": --resume: not a compaction checkpoint");
  try {
    const nlohmann::json j = nlohmann::json::parse(header);
    const std::string stage = j.at("stage").get<std::string>();
    if (stage != "settled" && stage != "gyratory")
      throw std::invalid_argument("unknown stage '" + stage + "'");
    c->settled_only = stage == "settled";
    c->fingerprint = j.at("fingerprint").get<std::string>();
    c->gyrations_done = j.at("gyrations_done").get<int>();
    c->gyration_start = exactNumber(j.at("gyration_start"));
    c->settled_at = j.at("settled_at").get<std::int64_t>();
    c->settled_top = exactNumber(j.at("settled_top"));
    c->settled_core_fraction = exactNumber(j.at("settled_core_fraction"));
    c->largest_overlap_ratio = exactNumber(j.at("largest_overlap_ratio"));
    for (const auto& r : j.at("rows")) {
      CompactionRow row;
      row.gyration = r.at(0).get<int>();
      for (size_t k = 0; k < std::size(kRowValues); ++k) row.*kRowValues[k] = exactNumber(r.at(k + 1));
      c->rows.push_back(row);
    }
  } catch (const std::exception& e) {  // JSON errors and bad numbers
    throw InputError(path + ": --resume: damaged checkpoint header: " + e.what());
  }
  if (!c->settled_only && config.procedure.type != ProcedureType::Gyratory)
    throw InputError(config.file + ": /procedure/type: " + path +
                     " continues a gyratory compaction; start other procedures from settled.bin");
  if (c->settled_only && c->fingerprint != config.specimen_fingerprint)
    throw InputError(path +
                     ": --resume: the settled specimen was made from another mixture (only the procedure and "
                     "the outputs may change between the runs)");
  if (!c->settled_only && c->fingerprint != config.fingerprint)
    throw InputError(path +
                     ": --resume: the checkpoint was written for another mixture (only the gyration "
                     "counts and the outputs may change between the runs)");
  if (!c->settled_only && c->gyrations_done > config.procedure.gyrations)
    throw InputError(config.file + ": /procedure/gyrations: the checkpoint has already done " +
                     std::to_string(c->gyrations_done) + " gyrations");
  try {
    world.loadCheckpoint(in);
  } catch (const dem::Error& e) {
    throw InputError(path + ": --resume: " + e.what());
  }
}

std::vector<CompactionRow> runCompaction(const MixtureConfig& config, const CompactionOptions& options) {
  const auto wall_start = std::chrono::steady_clock::now();
  const fs::path out(options.output_dir);
  fs::create_directories(out);
  std::mt19937_64 rng(config.seed);
  const double mould_radius = 0.5 * config.mould_diameter_mm * kMm;
  const double mould_area = M_PI * mould_radius * mould_radius;
  const double density = config.stone.density;

  // 1. Size classes and the library at each class's fidelity.
  const auto classes = sizeClasses(config.gradation, config.cutoff_mm);
  if (classes.empty()) throw InputError(config.file + ": /cutoff_mm: no stone is coarser than the cut-off");
  std::vector<std::vector<TemplateShape>> library(classes.size());
  std::map<int, std::vector<TemplateShape>> by_level;  // classes with the same target share one conversion
  Progress library_progress("library", static_cast<std::int64_t>(classes.size()), "classes");
  for (size_t c = 0; c < classes.size(); ++c) {
    const double iou = classTargetIou(config, classes[c].upper_mm);
    const int level = static_cast<int>(std::lround(iou * 1000.0));
    if (!by_level.count(level))
      by_level[level] = loadLibrary(config, iou, out / "shape_cache", options.threads);
    library[c] = by_level[level];
    library_progress.update(static_cast<std::int64_t>(c + 1));
  }
  library_progress.finish();
  std::vector<LibraryShape> volumes;
  for (const auto& s : library[0]) volumes.push_back({s.name, s.mass.volume / std::pow(s.size, 3)});

  // 2. The stone list. A height target is met by estimating the mass at a typical compacted density.
  double stone_mass_g = config.specimen_mass_g;
  if (stone_mass_g <= 0.0) {
    const double coarse_fraction_of_volume = 0.60;  // a compacted skeleton fills ~60 % of the mould
    stone_mass_g = coarse_fraction_of_volume * M_PI * std::pow(0.5 * config.mould_diameter_mm, 2) *
                   config.specimen_height_mm * density * 1e-6;
  }
  const auto specs = sampleStones(classes, volumes, stone_mass_g, density, config.seed);
  std::vector<Stone> stones;
  double stone_volume_m3 = 0.0, actual_mass_g = 0.0;
  double smallest_radius = std::numeric_limits<double>::infinity();  // of all member spheres, m
  std::vector<int> class_count(classes.size(), 0), class_spheres(classes.size(), 0);
  std::vector<double> class_mass(classes.size(), 0.0);
  for (const auto& spec : specs) {
    const TemplateShape& t = library[static_cast<size_t>(spec.size_class)][static_cast<size_t>(spec.shape)];
    Stone s;
    s.size_class = spec.size_class;
    s.shape = spec.shape;
    s.scale = spec.size_mm * kMm / t.size;
    for (const auto& sp : t.spheres) {
      s.bound_m = std::max(s.bound_m, ((sp.center - t.mass.centroid).norm() + sp.radius) * s.scale);
      smallest_radius = std::min(smallest_radius, sp.radius * s.scale);
    }
    s.volume_m3 = t.mass.volume * std::pow(s.scale, 3);
    stone_volume_m3 += s.volume_m3;
    actual_mass_g += s.volume_m3 * density * 1e3;
    class_count[static_cast<size_t>(s.size_class)]++;
    class_spheres[static_cast<size_t>(s.size_class)] += static_cast<int>(t.spheres.size());
    class_mass[static_cast<size_t>(s.size_class)] += s.volume_m3 * density * 1e3;
    stones.push_back(s);
  }
  for (const auto& s : stones)
    if (2.0 * s.bound_m > 0.9 * 2.0 * mould_radius)
      throw InputError(config.file + ": /mould/diameter_mm: mould too small for the largest stone");
  const SpecimenVolumes volumes_mix = specimenVolumes(config, actual_mass_g, stone_volume_m3 * 1e9);

  // 3. The world: mould (cylinder), bottom platen, top platen (servo later), stones.
  dem::WorldDef wd;
  wd.gravity = Vec3(0, 0, -9.81);
  wd.time_step = config.time_step;
  wd.time_step_safety = config.time_step_safety;
  wd.max_overlap_ratio = config.max_overlap_ratio;  // libdem flags a step beyond it (excessive_overlap)
  // The skin is libdem's automatic one: a poured column falls fast and a precessing mould sweeps the whole
  // specimen, so it settles near its ceiling, the smallest member radius (the skin changes the work, never
  // the trajectory).
  wd.threads = options.threads;
  dem::bindThreads(options.threads);
  dem::World world(wd);
  dem::MaterialDef stone_def = config.stone;
  stone_def.mastic = config.mastic.def;  // the fines and binder bond the stones (none by default)
  const dem::MaterialId stone_material = world.addMaterial(stone_def);
  dem::MaterialDef wall_material = config.stone;
  wall_material.name = "steel";
  wall_material.friction = 0.0;  // mould walls are lubricated/smooth in the lab
  const dem::MaterialId steel = world.addMaterial(wall_material);
  double column_top = 0.0;
  std::vector<Eigen::Quaterniond> orientations;
  for (size_t i = 0; i < stones.size(); ++i) orientations.push_back(randomOrientation(rng));
  // Member spheres of each stone about its centre of mass, in metres (template frame, like its shape).
  std::vector<std::vector<dem::SphereDef>> members(stones.size());
  for (size_t i = 0; i < stones.size(); ++i) {
    const Stone& s = stones[i];
    const TemplateShape& t = library[static_cast<size_t>(s.size_class)][static_cast<size_t>(s.shape)];
    for (const auto& sp : t.spheres)
      members[i].push_back({(sp.center - t.mass.centroid) * s.scale, sp.radius * s.scale});
  }
  const std::vector<Vec3> positions =
      placeStones(stones, members, orientations, mould_radius,
                  config.mastic.def.model == dem::MasticModel::None ? 0.0 : config.mastic.def.gap,
                  config.file + ": /mould/diameter_mm", rng, &column_top);
  // Clumps (and so their member spheres) are numbered bottom to top, the order of spheres_final.csv.
  // In memory libdem keeps them along a space-filling curve of its own (World::sortClumps).
  std::vector<size_t> bottom_up(stones.size());
  for (size_t i = 0; i < bottom_up.size(); ++i) bottom_up[i] = i;
  std::stable_sort(bottom_up.begin(), bottom_up.end(),
                   [&](size_t a, size_t b) { return positions[a].z() < positions[b].z(); });
  int sphere_count = 0;
  for (const size_t i : bottom_up) {
    const Stone& s = stones[i];
    const TemplateShape& t = library[static_cast<size_t>(s.size_class)][static_cast<size_t>(s.shape)];
    dem::ClumpShapeDef shape;
    shape.name = t.name;
    shape.spheres = members[i];
    shape.volume = s.volume_m3;
    shape.centroid = Vec3::Zero();
    shape.inertia_per_density = t.mass.inertia * std::pow(s.scale, 5);
    sphere_count += static_cast<int>(shape.spheres.size());
    dem::ClumpDef cd;
    cd.shape = world.addShape(shape);
    cd.material = stone_material;
    cd.position = positions[i];
    cd.orientation = orientations[i];
    world.addClump(cd);
  }
  dem::WallDef bottom;
  bottom.type = dem::WallType::Plane;
  bottom.material = steel;
  bottom.point = Vec3::Zero();
  bottom.normal = Vec3::UnitZ();
  world.addWall(bottom);
  dem::WallDef mould;
  mould.type = dem::WallType::Cylinder;
  mould.material = steel;
  mould.point = Vec3::Zero();
  mould.normal = Vec3::UnitZ();
  mould.radius = mould_radius;
  const dem::WallId mould_id = world.addWall(mould);
  dem::WallDef platen;
  platen.type = dem::WallType::Plane;
  platen.material = steel;
  platen.point = Vec3(0, 0, column_top + 0.01);
  platen.normal = -Vec3::UnitZ();
  const dem::WallId platen_id = world.addWall(platen);
  std::fprintf(stderr, "compact: %zu stones (%d spheres), %.1f g of stones, time step %.3g s\n",
               stones.size(), sphere_count, actual_mass_g, world.timeStep());

  dem::OutputOptions frames;
  frames.energy = false;
  frames.trajectory = false;
  frames.vtu = config.vtu;
  // --resume: the world is rebuilt from the mixture exactly as before (same seed), then takes the
  // checkpoint's state. Wall motion kinds are part of the scene, not of the checkpoint: a gyratory
  // checkpoint needs the servo set first; a settled specimen still has the fixed platen of the settling.
  auto servoPlaten = [&] {
    dem::WallState& p = world.wall(platen_id);
    p.def.motion = dem::WallMotion::Servo;
    p.def.servo_max_speed = kPlatenMaxSpeed;
  };
  CompactionCheckpoint resumed;
  bool from_settled = false;  // settled.bin: skip the settling, then go on as a fresh run
  if (!options.resume.empty()) {
    from_settled = checkpointIsSettled(options.resume);
    if (!from_settled) servoPlaten();
    readCompactionCheckpoint(options.resume, config, &resumed, world);
    if (from_settled)
      std::fprintf(stderr, "compact: settled specimen from %s\n", options.resume.c_str());
    else
      std::fprintf(stderr, "compact: resumed from %s after %d gyrations\n", options.resume.c_str(),
                   resumed.gyrations_done);
  }
  const bool resuming = !options.resume.empty() && !from_settled;  // within a gyratory compaction
  std::unique_ptr<dem::OutputWriter> writer;
  if (config.vtu) {
    writer = std::make_unique<dem::OutputWriter>((out / "frames").string(), frames,
                                                 resuming ? world.stepCount() : -1);
    if (!resuming) writer->write(world);
  }

  // 4. Settle under gravity until the mean kinetic energy per stone falls below the threshold.
  const auto settle_start = std::chrono::steady_clock::now();
  const std::clock_t settle_cpu = std::clock();
  const std::int64_t settle_first_step = world.stepCount();
  const double dt = world.timeStep();
  const auto settle_steps = static_cast<std::int64_t>(std::ceil(config.settle_max_s / dt));
  Progress settle("settle", settle_steps, "steps");
  const std::int64_t check_every = std::max<std::int64_t>(1, static_cast<std::int64_t>(0.002 / dt));
  const bool settled = resuming || from_settled;
  StabilityCheck check;
  check.limit = config.max_overlap_ratio;
  if (settled) check.largest = resumed.largest_overlap_ratio;
  std::int64_t settled_at = settled ? resumed.settled_at : settle_steps;
  // A settled specimen records only the step it settled at: one at the cap reached it by time.
  bool came_to_rest = settled && resumed.settled_at < settle_steps;
  // The column falls to a fraction of its poured height, and the clumps' order in memory (sorted at the
  // first step) spreads out with it: sort again each time the top has fallen by a third. The checks fall
  // on fixed steps, so the run stays the same on any thread count.
  double sorted_top = topOfParticles(world);
  for (std::int64_t step = 1; !settled && step <= settle_steps; ++step) {
    check(world.step(), "settle");
    if (step % check_every == 0) {
      const double ke = kineticEnergy(world) / static_cast<double>(stones.size());
      const double top = topOfParticles(world);
      if (top < (2.0 / 3.0) * sorted_top) {
        world.sortClumps();
        sorted_top = top;
      }
      char extra[96];
      std::snprintf(extra, sizeof extra, "KE/stone %.3g J  top %.1f mm", ke, top / kMm);
      settle.update(step, extra);
      if (world.time() > 0.05 && ke < config.settle_kinetic_energy) {
        settled_at = step;
        came_to_rest = true;
        break;
      }
    }
  }
  if (!settled) settle.finish();
  std::string settle_warning;
  if (!came_to_rest) {
    char text[256];
    std::snprintf(
        text, sizeof text,
        "settling stopped at settle.max_s (%.3g s) before the mean kinetic energy per stone fell "
        "below settle.kinetic_energy_per_stone (%.3g J): the specimen was loaded while still moving; "
        "raise settle.max_s",
        config.settle_max_s, config.settle_kinetic_energy);
    settle_warning = text;
    if (!settled) std::fprintf(stderr, "compact: warning: %s\n", text);
  }
  if (writer && !settled) writer->write(world);
  // The core excludes two of the largest stone sizes (diameters, for spheres) next to every boundary.
  double largest_size_m = 0.0;
  for (const auto& spec : specs) largest_size_m = std::max(largest_size_m, spec.size_mm * kMm);
  const double core_band = 2.0 * largest_size_m;
  const double settled_top = settled ? resumed.settled_top : topOfParticles(world);
  const Core settled_core = coreOf(mould_radius, 0.0, settled_top, core_band);
  const double settled_core_fraction =
      settled ? resumed.settled_core_fraction : coreSolidFraction(world, settled_core);
  if (!settled) {
    // The column has fallen to a fraction of its height since the clumps were sorted in memory (at the
    // first step): sort them again for the packed specimen, before the checkpoint that keeps the order.
    world.sortClumps();
    CompactionCheckpoint specimen;
    specimen.settled_only = true;
    specimen.fingerprint = config.specimen_fingerprint;
    specimen.settled_at = settled_at;
    specimen.settled_top = settled_top;
    specimen.settled_core_fraction = settled_core_fraction;
    specimen.largest_overlap_ratio = check.largest;
    writeCompactionCheckpoint(out / kSettledCheckpointFile, specimen, world);
  }
  const auto compaction_start = std::chrono::steady_clock::now();
  const std::clock_t compaction_cpu = std::clock();
  const dem::StageTimes settle_stages = world.stageTimes();
  const std::int64_t compaction_first_step = world.stepCount();
  // Where the gyrations begin, so that their cost is reported apart from the seating: the platen's travel
  // onto the specimen grows with its height, the gyrations' steps do not (benchmarks time both).
  struct Mark {
    std::chrono::steady_clock::time_point wall;
    std::clock_t cpu = 0;
    std::int64_t step = 0;
    dem::StageTimes stages;
  };
  auto markNow = [&] {
    return Mark{std::chrono::steady_clock::now(), std::clock(), world.stepCount(), world.stageTimes()};
  };
  Mark gyrations_mark;  // taken where the gyrations begin (gyratory only)

  // 5. Compaction: the platen is placed on the specimen and servo-controlled to the target force.
  std::vector<CompactionRow> rows;
  const double target_force = config.procedure.pressure_kpa * 1e3 * mould_area;
  if (!resuming) {
    servoPlaten();
    dem::WallState& p = world.wall(platen_id);
    p.point = Vec3(0, 0, topOfParticles(world) + 1e-4);
    p.def.servo_target_force = 0.0;
  }
  auto height_mm = [&] { return world.wall(platen_id).point.z() / kMm; };
  auto height_text = [&] {  // for the progress lines
    char text[32];
    std::snprintf(text, sizeof text, "height %.2f mm", height_mm());
    return std::string(text);
  };
  auto record = [&](int index) {
    CompactionRow row;
    row.gyration = index;
    row.time = world.time();
    row.height_mm = height_mm();
    const double bulk_mm3 = M_PI * std::pow(0.5 * config.mould_diameter_mm, 2) * row.height_mm;
    row.solid_fraction = volumes_mix.stone_volume_mm3 / bulk_mm3;
    volumetricsAt(volumes_mix, config.mould_diameter_mm, row.height_mm, &row.gmm_percent, &row.air_voids);
    const ContactSummary cs = summariseContacts(world);
    row.coordination_number = cs.coordination;
    row.mean_contact_force = cs.mean_force;
    rows.push_back(row);
    if (writer) writer->write(world);
  };

  const ProcedureConfig& proc = config.procedure;
  double gyration_start = 0.0;      // gyratory: simulated time at which the first gyration began, s
  nlohmann::json inertial_summary;  // gyratory: the gyration's inertial number and its parts
  if (proc.type == ProcedureType::Settle) {
    record(0);  // the poured specimen, the platen resting on its highest stone without load
  } else if (proc.type == ProcedureType::Static) {
    const auto ramp_steps = static_cast<std::int64_t>(std::ceil(proc.ramp_s / dt));
    const auto total_steps = ramp_steps + static_cast<std::int64_t>(std::ceil(proc.hold_s / dt));
    const std::int64_t row_every = std::max<std::int64_t>(1, total_steps / proc.load_steps);
    Progress press("static", total_steps, "steps");
    for (std::int64_t step = 1; step <= total_steps; ++step) {
      world.wall(platen_id).def.servo_target_force =
          target_force * std::min(1.0, static_cast<double>(step) / static_cast<double>(ramp_steps));
      check(world.step(), "static");
      if (step % row_every == 0) {
        record(static_cast<int>(step / row_every));
        press.update(step, height_text());
      }
    }
    press.finish();
  } else {
    // Apply the pressure first (a short ramp), then gyrate: the mould axis, tilted by the gyration angle,
    // precesses about the vertical through the specimen's mid-height; both platens stay horizontal.
    CompactionCheckpoint checkpoint;
    checkpoint.fingerprint = config.fingerprint;
    checkpoint.settled_at = settled_at;
    checkpoint.settled_top = settled_top;
    checkpoint.settled_core_fraction = settled_core_fraction;
    auto saveCheckpoint = [&](int gyrations_done) {
      checkpoint.gyrations_done = gyrations_done;
      checkpoint.largest_overlap_ratio = check.largest;
      checkpoint.rows = rows;
      writeCompactionCheckpoint(out / kCompactCheckpointFile, checkpoint, world);
    };
    if (resuming) {
      rows = resumed.rows;
      checkpoint.gyration_start = resumed.gyration_start;
    } else {
      const auto ramp_steps = static_cast<std::int64_t>(std::ceil(0.25 * proc.period_s / dt));
      for (std::int64_t step = 1; step <= ramp_steps; ++step) {
        world.wall(platen_id).def.servo_target_force = target_force * static_cast<double>(step) / ramp_steps;
        check(world.step(), "load");
      }
      // Then hold it, untilted, until the platen carries it, as the laboratory's ram closes on the loose mix
      // before the first gyration. Without this the platen, at its speed cap, was still catching up with
      // the poured specimen in the first gyrations (20-40 mm at 0.2 m/s is 5-10 gyrations of 0.02 s, 10-20
      // of 0.01 s), so the heights there, N_ini's among them, depended on the period.
      const auto seat_limit = static_cast<std::int64_t>(std::ceil(kSeatMaxS / dt));
      std::int64_t seat_steps = 0;
      Progress seat("seat", seat_limit, "steps");  // counts against the limit: it ends early
      while (!platenSeated(world.wall(platen_id), target_force) && seat_steps < seat_limit) {
        check(world.step(), "load");
        if (++seat_steps % 256 == 0) seat.update(seat_steps, height_text());
      }
      seat.finish(height_text());
      if (seat_steps == seat_limit)
        std::fprintf(stderr, "compact: warning: the platen did not seat within %.2g s; gyrating anyway\n",
                     kSeatMaxS);
      std::fprintf(stderr, "compact: platen seated after %.3g s at %.2f mm\n",
                   static_cast<double>(ramp_steps + seat_steps) * dt, height_mm());
      record(0);
      checkpoint.gyration_start = world.time();
      saveCheckpoint(0);
    }
    {
      const double stone_size = massWeightedStoneSize(stones);
      const double rate = gyrationShearRate(proc.angle_deg, proc.period_s);
      const double inertial = inertialNumber(rate, stone_size, proc.pressure_kpa * 1e3, config.stone.density);
      inertial_summary = {{"value", inertial},
                          {"shear_rate_per_s", rate},
                          {"stone_size_mm", stone_size / kMm},
                          {"quasi_static_below", kQuasiStaticInertialNumber}};
      std::fprintf(stderr,
                   "compact: gyration inertial number %.3g (shear rate %.3g /s, stones of %.1f mm), %s the "
                   "usual quasi-static bound of 1e-3 (README, \"Gyration speed\", on how the period changes "
                   "the heights)\n",
                   inertial, rate, stone_size / kMm,
                   inertial < kQuasiStaticInertialNumber ? "below" : "above");
    }
    const auto steps_per_gyration = static_cast<std::int64_t>(std::ceil(proc.period_s / dt));
    const double theta = proc.angle_deg * M_PI / 180.0, omega = 2.0 * M_PI / proc.period_s;
    Progress gyrate("gyratory", proc.gyrations, "gyrations");
    if (resuming) gyrate.resumeFrom(resumed.gyrations_done);
    // The tilt is eased in over the first quarter gyration so the mould does not jerk the specimen.
    const double t0 = checkpoint.gyration_start;
    gyration_start = t0;
    gyrations_mark = markNow();
    for (int g = resuming ? resumed.gyrations_done + 1 : 1; g <= proc.gyrations; ++g) {
      for (std::int64_t k = 0; k < steps_per_gyration; ++k) {
        const double t = world.time() - t0;
        const double ease = std::min(1.0, t / (0.25 * proc.period_s));
        const double tilt = theta * ease;
        const Vec3 axis(std::sin(tilt) * std::cos(omega * t), std::sin(tilt) * std::sin(omega * t),
                        std::cos(tilt));
        const Vec3 axis_rate =
            Vec3(-std::sin(tilt) * std::sin(omega * t), std::sin(tilt) * std::cos(omega * t), 0.0) * omega;
        dem::WallState& m = world.wall(mould_id);
        m.point = Vec3(0, 0, 0.5 * world.wall(platen_id).point.z());
        m.normal = axis.normalized();
        m.angular_velocity = axis.cross(axis_rate);
        check(world.step(), "gyratory");
      }
      record(g);
      saveCheckpoint(g);
      char extra[64];
      std::snprintf(extra, sizeof extra, "height %.2f mm  Gmm %.1f %%", rows.back().height_mm,
                    rows.back().gmm_percent);
      gyrate.update(g, extra);
    }
    gyrate.finish();
  }

  const auto compaction_end = std::chrono::steady_clock::now();
  const std::clock_t compaction_end_cpu = std::clock();

  // 6. Outputs.
  std::ostringstream csv;
  csv << "gyration,time,height,solid_fraction,gmm_percent,air_voids,coordination_number,mean_contact_force\n";
  for (const auto& r : rows)
    csv << r.gyration << ',' << csvNumber(r.time) << ',' << csvNumber(r.height_mm) << ','
        << csvNumber(r.solid_fraction) << ',' << csvNumber(r.gmm_percent) << ',' << csvNumber(r.air_voids)
        << ',' << csvNumber(r.coordination_number) << ',' << csvNumber(r.mean_contact_force) << '\n';
  clump::writeFileAtomically((out / "compaction.csv").string(), csv.str());

  std::ostringstream spheres;
  spheres << "clump,x,y,z,r\n";
  for (int s = 0; s < world.numSpheres(); ++s) {
    const Vec3 p = world.spherePosition(s) / kMm;
    spheres << world.sphereClump(s) << ',' << csvNumber(p.x()) << ',' << csvNumber(p.y()) << ','
            << csvNumber(p.z()) << ',' << csvNumber(world.sphereRadius(s) / kMm) << '\n';
  }
  clump::writeFileAtomically((out / "spheres_final.csv").string(), spheres.str());

  // Vertical air-void profile: stone volume per slice from member spheres sampled on a fine grid (so
  // overlaps inside a clump count once), with the mastic spread in proportion to the stone.
  const double h = world.wall(platen_id).point.z();
  const int slices = 20;
  std::vector<long long> inside(slices, 0), total(slices, 0);
  const int grid_n = 60;
  const double cell = 2.0 * mould_radius / grid_n;
  std::vector<std::vector<int>> near(static_cast<size_t>(grid_n * grid_n));
  for (int s = 0; s < world.numSpheres(); ++s) {
    const Vec3 p = world.spherePosition(s);
    const double r = world.sphereRadius(s);
    const int i0 = std::max(0, static_cast<int>((p.x() - r + mould_radius) / cell));
    const int i1 = std::min(grid_n - 1, static_cast<int>((p.x() + r + mould_radius) / cell));
    const int j0 = std::max(0, static_cast<int>((p.y() - r + mould_radius) / cell));
    const int j1 = std::min(grid_n - 1, static_cast<int>((p.y() + r + mould_radius) / cell));
    for (int i = i0; i <= i1; ++i)
      for (int j = j0; j <= j1; ++j) near[static_cast<size_t>(i * grid_n + j)].push_back(s);
  }
  const int zn = slices * 8;
  for (int i = 0; i < grid_n; ++i)
    for (int j = 0; j < grid_n; ++j) {
      const double x = -mould_radius + (i + 0.5) * cell, y = -mould_radius + (j + 0.5) * cell;
      if (x * x + y * y > mould_radius * mould_radius) continue;
      const auto& cand = near[static_cast<size_t>(i * grid_n + j)];
      for (int k = 0; k < zn; ++k) {
        const double z = (k + 0.5) * h / zn;
        const int slice = k * slices / zn;
        total[static_cast<size_t>(slice)]++;
        for (int s : cand)
          if ((world.spherePosition(s) - Vec3(x, y, z)).squaredNorm() <= std::pow(world.sphereRadius(s), 2)) {
            inside[static_cast<size_t>(slice)]++;
            break;
          }
      }
    }
  const double mastic_per_stone =
      volumes_mix.stone_volume_mm3 > 0 ? volumes_mix.mastic_volume_mm3 / volumes_mix.stone_volume_mm3 : 0.0;
  std::ostringstream profile;
  profile << "z_bottom_mm,z_top_mm,stone_fraction,air_voids\n";
  for (int k = 0; k < slices; ++k) {
    const double f = total[static_cast<size_t>(k)]
                         ? static_cast<double>(inside[static_cast<size_t>(k)]) / total[static_cast<size_t>(k)]
                         : 0.0;
    profile << csvNumber(k * h / slices / kMm) << ',' << csvNumber((k + 1) * h / slices / kMm) << ','
            << csvNumber(f) << ',' << csvNumber(1.0 - f * (1.0 + mastic_per_stone)) << '\n';
  }
  clump::writeFileAtomically((out / "air_void_profile.csv").string(), profile.str());

  // Plots: height and air voids against gyrations on a log axis, as SGC reports show.
  PlotSeries height{"height", {}, {}}, voids{"air voids", {}, {}};
  for (const auto& r : rows) {
    if (r.gyration < 1) continue;
    height.x.push_back(r.gyration);
    height.y.push_back(r.height_mm);
    voids.x.push_back(r.gyration);
    voids.y.push_back(100.0 * r.air_voids);
  }
  const bool gyratory = proc.type == ProcedureType::Gyratory;
  PlotOptions ho{"Specimen height", gyratory ? "gyrations" : "load step", "height (mm)", true, false};
  PlotOptions vo{"Air voids", gyratory ? "gyrations" : "load step", "air voids (%)", true, false};
  clump::writeFileAtomically((out / "height.svg").string(), svgLinePlot({height}, ho));
  clump::writeFileAtomically((out / "air_voids.svg").string(), svgLinePlot({voids}, vo));

  nlohmann::json summary;
  const CompactionRow& last = rows.back();
  summary["final_height_mm"] = last.height_mm;
  summary["warnings"] = nlohmann::json::array();
  if (!settle_warning.empty()) summary["warnings"].push_back(settle_warning);
  if (last.air_voids < 0.0) {
    // The fines are counted in the volumetrics but take no room in the model, so a coarse skeleton whose
    // voids cannot hold them reports negative air voids: the real specimen would be taller.
    const std::string warning =
        "the mastic (fines below the cut-off and binder) needs more room than the voids of the modelled "
        "stone skeleton, so the air voids come out negative; lower cutoff_mm or model the fines' volume";
    std::fprintf(stderr, "compact: warning: %s\n", warning.c_str());
    summary["warnings"].push_back(warning);
  }
  summary["air_voids"] = last.air_voids;
  summary["solid_fraction"] = last.solid_fraction;
  {
    const Core core = coreOf(mould_radius, 0.0, world.wall(platen_id).point.z(), core_band);
    const double fraction = coreSolidFraction(world, core);
    summary["core_solid_fraction"] =
        std::isfinite(fraction) ? nlohmann::json(fraction) : nlohmann::json(nullptr);
    summary["core"] = coreJson(core, fraction);
    summary["core"]["wall_band_mm"] = core_band / kMm;
    summary["settled"] = {{"top_mm", settled_top / kMm},
                          {"came_to_rest", came_to_rest},
                          {"core", coreJson(settled_core, settled_core_fraction)}};
  }
  auto gmm_at = [&](int n) -> nlohmann::json {
    for (const auto& r : rows)
      if (r.gyration == n) return r.gmm_percent;
    return nullptr;
  };
  if (gyratory) {
    summary["gmm_percent"] = {
        {"n_ini", gmm_at(proc.n_ini)}, {"n_des", gmm_at(proc.n_des)}, {"n_max", gmm_at(proc.n_max)}};
    summary["gyrations"] = {{"n_ini", proc.n_ini}, {"n_des", proc.n_des}, {"n_max", proc.n_max}};
  }
  summary["final_gmm_percent"] = last.gmm_percent;
  summary["stone_mass_g"] = actual_mass_g;
  summary["stone_volume_mm3"] = volumes_mix.stone_volume_mm3;
  summary["mastic_volume_mm3"] = volumes_mix.mastic_volume_mm3;
  summary["mix_mass_g"] = volumes_mix.mix_mass_g;
  summary["mould_diameter_mm"] = config.mould_diameter_mm;
  summary["stones"] = stones.size();
  summary["spheres"] = sphere_count;
  nlohmann::json per_class = nlohmann::json::array();
  for (size_t c = 0; c < classes.size(); ++c)
    per_class.push_back({{"lower_mm", classes[c].lower_mm},
                         {"upper_mm", classes[c].upper_mm},
                         {"stones", class_count[c]},
                         {"spheres", class_spheres[c]},
                         {"mass_g", class_mass[c]},
                         {"target_mass_g", classes[c].mass_fraction * stone_mass_g},
                         {"target_iou", classTargetIou(config, classes[c].upper_mm)}});
  summary["size_classes"] = per_class;
  summary["time_step_s"] = dt;
  summary["stable_time_step_s"] = world.stableTimeStep();  // "auto" uses time_step_safety of it
  summary["time_step_safety"] = config.time_step_safety;
  summary["max_overlap_ratio"] = config.max_overlap_ratio;
  summary["largest_overlap_ratio"] = check.largest;
  summary["settled_after_s"] = static_cast<double>(settled_at) * dt;
  // The load ramp and the hold until the platen seated.
  if (gyratory) summary["seated_after_s"] = gyration_start - static_cast<double>(settled_at) * dt;
  if (!inertial_summary.is_null()) summary["inertial_number"] = inertial_summary;
  summary["simulated_time_s"] = world.time();
  summary["wall_time_s"] =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  {
    // Per stage, so that benchmarks can time the compaction alone (per gyration).
    auto seconds = [](auto a, auto b) { return std::chrono::duration<double>(b - a).count(); };
    summary["stage_wall_time_s"] = {{"preparation", seconds(wall_start, settle_start)},
                                    {"settle", seconds(settle_start, compaction_start)},
                                    {"compaction", seconds(compaction_start, compaction_end)},
                                    {"outputs", seconds(compaction_end, std::chrono::steady_clock::now())}};
    // Processor time of all threads: on a loaded machine it measures the work where wall time cannot.
    auto cpu = [](std::clock_t a, std::clock_t b) { return static_cast<double>(b - a) / CLOCKS_PER_SEC; };
    summary["stage_cpu_time_s"] = {{"settle", cpu(settle_cpu, compaction_cpu)},
                                   {"compaction", cpu(compaction_cpu, compaction_end_cpu)}};
    // Where the simulation's wall time went in settling and in compaction (libdem's step stages).
    const dem::StageTimes& all = world.stageTimes();
    auto stages = [](const dem::StageTimes& a, const dem::StageTimes& b) {
      return nlohmann::json{{"integrate", a.integrate - b.integrate},
                            {"broad_phase", a.broad_phase - b.broad_phase},
                            {"contacts", a.contacts - b.contacts},
                            {"reduce", a.reduce - b.reduce},
                            {"neighbour_rebuilds", a.rebuilds - b.rebuilds},
                            {"rebuilds_for_clumps", a.rebuilds_for_clumps - b.rebuilds_for_clumps},
                            {"rebuilds_for_walls", a.rebuilds_for_walls - b.rebuilds_for_walls},
                            {"rebuilds_for_skin", a.rebuilds_for_skin - b.rebuilds_for_skin},
                            {"rebuilds_forced", a.rebuilds_forced - b.rebuilds_forced}};
    };
    summary["dem_stage_wall_time_s"] = {{"settle", stages(settle_stages, dem::StageTimes{})},
                                        {"compaction", stages(all, settle_stages)}};
    // Steps of this run per stage; a gyratory compaction's parts apart (seat: the load ramp and the hold
    // until the platen carries the load; none when resuming between gyrations).
    const std::int64_t end_step = world.stepCount();
    summary["steps"] = {{"settle", compaction_first_step - settle_first_step},
                        {"compaction", end_step - compaction_first_step}};
    if (gyratory) {
      const Mark& g = gyrations_mark;
      summary["steps"]["seat"] = g.step - compaction_first_step;
      summary["steps"]["gyrations"] = end_step - g.step;
      summary["stage_wall_time_s"]["seat"] = seconds(compaction_start, g.wall);
      summary["stage_wall_time_s"]["gyrations"] = seconds(g.wall, compaction_end);
      summary["stage_cpu_time_s"]["seat"] = cpu(compaction_cpu, g.cpu);
      summary["stage_cpu_time_s"]["gyrations"] = cpu(g.cpu, compaction_end_cpu);
      summary["dem_stage_wall_time_s"]["seat"] = stages(g.stages, settle_stages);
      summary["dem_stage_wall_time_s"]["gyrations"] = stages(all, g.stages);
    }
  }
  summary["seed"] = config.seed;
  if (resuming)
    summary["resumed"] = {{"checkpoint", options.resume}, {"after_gyrations", resumed.gyrations_done}};
  if (from_settled) summary["resumed"] = {{"checkpoint", options.resume}, {"settled_specimen", true}};
  clump::writeFileAtomically((out / "summary.json").string(), summary.dump(2) + "\n");
  return rows;
}

}  // namespace clumpkit::app
