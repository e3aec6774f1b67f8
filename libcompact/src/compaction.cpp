// SPDX-License-Identifier: GPL-3.0-or-later
// The compaction job: shape library -> stone list -> placement in a tall mould -> settling under gravity ->
// static pressing or gyratory compaction -> the curves and volumetrics a pavement lab reports.
#include "clumpkit/compact/compaction.hpp"

#include "clumpkit/compact/error.hpp"
#include "clumpkit/compact/gyratory.hpp"
#include "clumpkit/compact/progress.hpp"
#include "clumpkit/compact/specimen_lattice.hpp"
#include "clumpkit/compact/svg_plot.hpp"

#include "clumpkit/clump/generate.hpp"
#include "clumpkit/clump/io.hpp"
#include "clumpkit/clump/mass_properties.hpp"
#include "clumpkit/clump/mesh.hpp"
#include "clumpkit/clump/mesh_check.hpp"
#include "clumpkit/dem/output.hpp"
#include "clumpkit/dem/world.hpp"

#include <nlohmann/json.hpp>

#include <Eigen/Eigenvalues>

#include <dlfcn.h>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>

#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <limits>
#include <map>
#include <random>
#include <sstream>
#include <stdexcept>
#include <unordered_map>

namespace clumpkit::compact {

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
  std::vector<double> class_coordination;  ///< mean contacts of a stone, per size class
  /// Contact-normal fabric: F = <n n> over the touching member-sphere pairs between stones, and its
  /// anisotropy sqrt(3/2 a:a) with a = 15/2 dev(F) (0 isotropic; Ouadfel and Rothenburg 2001).
  double fabric_anisotropy = 0.0, fabric_zz = 0.0;
};

/// Clump pairs in contact (several sphere contacts make one), their forces, and the fabric of the sphere
/// contacts. `clump_class[id]` is the size class of clump id.
ContactSummary summariseContacts(const dem::World& world, const std::vector<int>& clump_class, int classes) {
  const auto contacts = world.contacts();
  std::map<std::pair<int, int>, Vec3> pair_force;  // clump pairs: several sphere contacts make one contact
  Eigen::Matrix3d fabric = Eigen::Matrix3d::Zero();
  int normals = 0;
  for (const auto& c : contacts) {
    if (c.b < 0) continue;
    const auto key = std::minmax(c.a, c.b);
    auto it = pair_force.find(key);
    if (it == pair_force.end())
      pair_force.emplace(key, c.a < c.b ? c.force : Vec3(-c.force));
    else
      it->second += c.a < c.b ? c.force : Vec3(-c.force);
    const Vec3 d = world.spherePosition(c.sphere_b) - world.spherePosition(c.sphere_a);
    if (d.norm() > 0.0) {
      const Vec3 n = d.normalized();
      fabric += n * n.transpose();
      ++normals;
    }
  }
  ContactSummary s;
  const int n = world.numClumps();
  if (n > 0) s.coordination = 2.0 * static_cast<double>(pair_force.size()) / n;
  double sum = 0.0;
  std::vector<double> per_class(static_cast<size_t>(classes), 0.0), stones(static_cast<size_t>(classes), 0.0);
  for (int id = 0; id < n && id < static_cast<int>(clump_class.size()); ++id)
    stones[static_cast<size_t>(clump_class[static_cast<size_t>(id)])] += 1.0;
  for (const auto& [key, f] : pair_force) {
    sum += f.norm();
    for (const int id : {key.first, key.second})
      if (id < static_cast<int>(clump_class.size()))
        per_class[static_cast<size_t>(clump_class[static_cast<size_t>(id)])] += 1.0;
  }
  if (!pair_force.empty()) s.mean_force = sum / static_cast<double>(pair_force.size());
  s.class_coordination.resize(static_cast<size_t>(classes), 0.0);
  for (size_t c = 0; c < per_class.size(); ++c)
    s.class_coordination[c] = stones[c] > 0.0 ? per_class[c] / stones[c] : 0.0;
  if (normals > 0) {
    fabric /= normals;
    const Eigen::Matrix3d a = 7.5 * (fabric - Eigen::Matrix3d::Identity() / 3.0);
    s.fabric_anisotropy = std::sqrt(1.5 * (a.array() * a.array()).sum());
    s.fabric_zz = fabric(2, 2);
  }
  return s;
}

/// Moment the specimen's contacts put on the mould about `pivot`, N m, world frame.
Vec3 mouldMoment(const dem::World& world, dem::WallId mould, const Vec3& pivot) {
  Vec3 moment = Vec3::Zero();
  for (const auto& c : world.contacts())
    if (c.b == -1 - mould) moment += (c.point - pivot).cross(-c.force);
  return moment;
}

/// Angle of a direction above the horizontal plane, degrees.
double angleAboveHorizontalDeg(const Vec3& a) {
  return std::asin(std::min(1.0, std::abs(a.normalized().z()))) * 180.0 / M_PI;
}

/// Mean angle of the stones' long axes above the horizontal plane, degrees (33 for random orientations;
/// 0 for stones lying flat). `long_axis[id]` is clump id's longest axis in its template frame.
double longAxisAngleDeg(const dem::World& world, const std::vector<Vec3>& long_axis) {
  double sum = 0.0;
  for (int id = 0; id < world.numClumps(); ++id)
    sum += angleAboveHorizontalDeg(world.orientation(id) * long_axis[static_cast<size_t>(id)]);
  return world.numClumps() > 0 ? sum / world.numClumps() : 0.0;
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
/// empty core.
double coreSolidFraction(const dem::World& world, const Core& core) {
  if (core.empty() || world.numSpheres() == 0) return std::nan("");
  SpecimenRegion region;
  region.radius = core.radius;
  region.z_low = core.z_low;
  region.z_high = core.z_high;
  const double volume = M_PI * core.radius * core.radius * (core.z_high - core.z_low);
  const LatticeSample sample = sampleLattice(world, region, latticeSpacing(world, volume, 4e6), 0.0);
  return sample.points > 0 ? sample.stoneFraction() : std::nan("");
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
    throw SimulationStopped("compact stopped: " + msg.str());
  }
};

std::string csvNumber(double v) {
  char buffer[40];
  std::snprintf(buffer, sizeof buffer, "%.17g", v);
  return buffer;
}

}  // namespace

std::string defaultShapeLibrary() {
  // Found from this library's own file (an install keeps it in lib/ beside share/), then from the program's
  // (a build tree's bin/), then in the source tree the build came from.
  std::vector<fs::path> candidates;
  Dl_info info{};
  if (dladdr(reinterpret_cast<void*>(&defaultShapeLibrary), &info) != 0 && info.dli_fname != nullptr)
    candidates.push_back(fs::path(info.dli_fname).parent_path() / "../share/clumpkit/stones");
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  candidates.push_back(exe.parent_path() / "../share/clumpkit/stones");
  candidates.push_back(exe.parent_path() / "../../data/stones");
  for (const fs::path& candidate : candidates)
    if (fs::is_directory(candidate)) return fs::weakly_canonical(candidate).string();
  return (fs::path(CLUMPKIT_DATA_DIR) / "stones").string();
}

double gyrationShearRate(double angle_deg, double period_s) {
  return std::tan(angle_deg * M_PI / 180.0) * 2.0 * M_PI / period_s;
}

double inertialNumber(double rate, double size_m, double pressure_pa, double density) {
  return rate * size_m / std::sqrt(pressure_pa / density);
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
  double mastic_gap = 0.0;             ///< m, the film's gap when written ("film" mastic; else 0)
  double mastic_gap_target = 0.0;      ///< m, where the gap goes next (over the next gyration, or walking)
  double mastic_drainage = 1.0;        ///< the film's drainage when written
  std::vector<CompactionRow> rows;
};

// Version 2: clumps numbered bottom to top, a default gyration period of 0.02 s, and libdem's contact and
// drift arithmetic of 2026-12-17; a version-1 checkpoint would not continue bit for bit under any of them.
// Version 3: the settled-specimen checkpoint, the mixed poured column and libdem's pair torques (later on
// 2026-12-17).
// Version 4: libdem stores the clumps in its own order (sorted at the first step and after settling).
// Version 5: the column is poured testing member spheres, not bounding spheres (other stones per clump id).
// Version 6: the gyrations start once the platen has seated (a gyratory checkpoint's history has the hold).
// Version 7: the default gyration period is 0.01 s; the fingerprint hashes the mixture as written, so a
// run that left period_s to the default would otherwise continue at another period. The header keeps the
// largest overlap ratio seen.
// Version 8: rows carry VMA, VFA, the platen's pressure, the shear stress, the film and the fabric; the
// header keeps the mastic film's gap, which changes during the run.
// Version 9: the film is a cushion in parallel with the squeeze flow, with the fines' remoulding, and its
// defaults changed: a specimen settled or compacted with the old film would go on with other physics.
// Version 10: the mould is a prescribed pose, held at the end of each step, with the tilt's growth in its
// angular velocity: a gyratory checkpoint of the old motion would go on with another.
constexpr const char* kCompactCheckpointMagic = "clumpkit-compact-checkpoint 10";
constexpr const char* kCompactCheckpointFile = "checkpoint.bin";
constexpr const char* kSettledCheckpointFile = "settled.bin";
constexpr double kPlatenMaxSpeed = 0.2;  ///< m/s: the servo platen's speed cap
/// The usual upper bound of quasi-static deformation (GDR MiDi 2004).
constexpr double kQuasiStaticInertialNumber = 1e-3;
/// The film's gyration inertial numbers between which the period study found %Gmm at N_des within 0.5 of
/// the calibrated default's (docs/formats/mixture.md, "Gyration speed"): outside them the curve moves with
/// period_s by more than that, and the run says so.
constexpr double kStudiedInertialNumberLow = 4.5e-3, kStudiedInertialNumberHigh = 9.1e-3;
/// The time step, as a fraction of the stable estimate, of the convergence study: a coarser step was not
/// shown to give the same curve.
constexpr double kStudiedTimeStepSafety = 0.5;
constexpr double kSeatMaxS = 1.0;  ///< s: longest hold for the platen to seat before the gyrations
/// s: the gyration period whose film viscosity the settling, the seating and a static press use (the
/// default period_s).
const double kPreparationPeriod = ProcedureConfig{}.period_s;

/// The servo platen carries its target force (95 %) and, for a dry skeleton (`at_rest`), has slowed below a
/// tenth of its speed cap: the specimen holds the pressure, and gyrating may begin. A mix with a viscous
/// mastic film never comes to rest under the pressure (the film creeps); the laboratory starts gyrating
/// once the ram holds its pressure, and so does the simulation.
bool platenSeated(const dem::WallState& platen, double target_force, bool at_rest) {
  const double carried = -platen.force.dot(platen.normal);
  return carried >= 0.95 * target_force &&
         (!at_rest || platen.velocity.norm() <= 0.1 * platen.def.servo_max_speed);
}

/// A row's measured values in compaction.csv order (after the gyration number).
constexpr double CompactionRow::*kRowValues[] = {&CompactionRow::time,
                                                 &CompactionRow::height_mm,
                                                 &CompactionRow::solid_fraction,
                                                 &CompactionRow::gmm_percent,
                                                 &CompactionRow::air_voids,
                                                 &CompactionRow::coordination_number,
                                                 &CompactionRow::mean_contact_force,
                                                 &CompactionRow::vma,
                                                 &CompactionRow::vfa,
                                                 &CompactionRow::platen_pressure_kpa,
                                                 &CompactionRow::shear_stress_kpa,
                                                 &CompactionRow::film_thickness_mm,
                                                 &CompactionRow::fabric_anisotropy};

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
  j["mastic_gap"] = exactNumber(c.mastic_gap);
  j["mastic_gap_target"] = exactNumber(c.mastic_gap_target);
  j["mastic_drainage"] = exactNumber(c.mastic_drainage);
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

/// Reads a checkpoint into `c` and `world` (built from the same mixture), calling `before_world` with the
/// header read just before the world's own state; throws InputError naming the file when it is missing,
/// damaged, from another mixture or from another checkpoint format version.
void readCompactionCheckpoint(const std::string& path, const MixtureConfig& config, CompactionCheckpoint* c,
                              dem::World& world, dem::MaterialId film_material,
                              const std::function<void(const CompactionCheckpoint&)>& before_world) {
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
    c->mastic_gap = exactNumber(j.at("mastic_gap"));
    c->mastic_gap_target = exactNumber(j.at("mastic_gap_target"));
    c->mastic_drainage = exactNumber(j.at("mastic_drainage"));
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
    // The film's gap first: the bonds of the checkpoint reach that far.
    if (film_material >= 0 && c->mastic_gap > 0.0) {
      dem::MasticDef film = world.material(film_material).mastic;
      film.gap = c->mastic_gap;
      film.film_drainage = c->mastic_drainage;
      world.setMastic(film_material, film);
    }
    before_world(*c);  // the walls' motions, which the world's checkpoint checks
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
  const bool film = config.mastic.film();
  // The film's viscosity at the simulation's rate: a gyration period_s long instead of the laboratory's
  // lab_period_s keeps the viscous number eta * shear rate / pressure of the laboratory
  // (docs/formats/mixture.md, "Mastic"). Settling and seating have speeds of their own (the fall, the
  // platen's speed cap) that do not follow period_s: they take the scale of a kPreparationPeriod gyration,
  // so every period gyrates the same seated specimen.
  const double viscosity_scale = film ? config.procedure.period_s / config.mastic.lab_period_s : 1.0;
  const double preparation_viscosity_scale = film ? kPreparationPeriod / config.mastic.lab_period_s : 1.0;
  const double loose_film_m = film ? looseFilmThicknessMm(config) * kMm : 0.0;
  if (film) {
    stone_def.mastic.film_viscosity = config.mastic.viscosity_pa_s * preparation_viscosity_scale;
    stone_def.mastic.gap = std::max(2.0 * loose_film_m, 2.0 * stone_def.mastic.min_gap);
  }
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
                  config.mastic.def.model == dem::MasticModel::None ? 0.0 : stone_def.mastic.gap,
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
  // Per clump id: its size class, and its longest axis (the axis of its smallest principal moment) in its
  // template frame; the poured orientations give the stones' angles before any settling.
  std::vector<int> clump_class;
  std::vector<Vec3> long_axis;
  double poured_angle_deg = 0.0;
  for (const size_t i : bottom_up) {
    const Stone& st = stones[i];
    const TemplateShape& t = library[static_cast<size_t>(st.size_class)][static_cast<size_t>(st.shape)];
    clump_class.push_back(st.size_class);
    long_axis.push_back(t.mass.principal_axes.col(0));
    poured_angle_deg += angleAboveHorizontalDeg(orientations[i] * long_axis.back());
  }
  poured_angle_deg /= std::max<size_t>(1, stones.size());

  // The mastic film ("film" model): measured on a lattice of the specimen and thickened or thinned so that
  // it holds the mastic's volume (docs/formats/mixture.md, "Mastic").
  double max_member_radius = 0.0;
  for (const auto& m : members)
    for (const auto& sp : m) max_member_radius = std::max(max_member_radius, sp.radius);
  const double film_cap =
      std::min(max_member_radius, std::max(4.0 * loose_film_m, 4.0 * stone_def.mastic.min_gap));
  const double voidless_m3 = volumes_mix.voidless_volume_mm3 * 1e-9;
  MasticFill last_fill;
  long long film_short = 0;               // measurements at which the film could not hold the mastic
  double film_from = 0.0, film_to = 0.0;  // m: the gap's ramp over the gyration under way
  // One constant of the film changed between steps (a setMastic only when it changes: each forces a
  // neighbour-list rebuild).
  auto setFilm = [&](double dem::MasticDef::*constant, double value) {
    dem::MasticDef def = world.material(stone_material).mastic;
    if (def.*constant == value) return;
    def.*constant = value;
    world.setMastic(stone_material, def);
  };
  auto setFilmGap = [&](double gap) { setFilm(&dem::MasticDef::gap, gap); };
  auto updateFilm = [&](double top, bool ramp = false) {
    if (!film) return;
    SpecimenRegion region;
    const dem::WallState& m = world.wall(mould_id);
    region.axis_point = m.point;
    region.axis = m.normal;
    region.radius = m.def.radius;
    region.z_high = top;
    const double volume = M_PI * region.radius * region.radius * top;
    // A quarter of a million points: the film's thickness is a quantile of their distances, which needs
    // far fewer points than the profile's slices do.
    const LatticeSample sample =
        sampleLattice(world, region, latticeSpacing(world, volume, 2.5e5), film_cap, 20);
    // The region's volume as the laboratory takes it, the mould's section times the height.
    last_fill = fillMastic(sample, voidless_m3 / volume);
    if (!last_fill.fits) ++film_short;
    const double measured = std::max(2.0 * last_fill.thickness, 2.0 * stone_def.mastic.min_gap);
    // Squeezed mastic drains into the air voids while they are interconnected; below that the films hold.
    const double air = 1.0 - last_fill.filled_fraction;
    setFilm(&dem::MasticDef::film_drainage,
            std::clamp(air / config.mastic.interconnected_air_voids, 1e-3, 1.0));
    if (ramp) {
      // Between gyrations the gap moves halfway to the measured one, and over the next gyration: a film set
      // at once to what a denser specimen needs pushes it apart at the next step, and the next measurement
      // then finds it thinner again (a two-gyration limit cycle of the height).
      film_from = world.material(stone_material).mastic.gap;
      film_to = film_from + 0.5 * (measured - film_from);
    } else {
      film_from = world.material(stone_material).mastic.gap;
      film_to = measured;
    }
  };
  // Outside the gyrations the gap walks to its target by at most a tenth of min_gap every 128 steps: a film
  // thickened at once pushes every bonded pair by the whole change in one step.
  auto walkFilm = [&](std::int64_t step) {
    if (!film || step % 128 != 0) return;
    const double gap = world.material(stone_material).mastic.gap, most = 0.1 * stone_def.mastic.min_gap;
    if (gap != film_to) setFilmGap(gap + std::clamp(film_to - gap, -most, most));
  };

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
  // The gyrations drive the mould as a prescribed pose: its axis tilted by the internal angle precesses
  // about the vertical through the specimen's mid-height under the servo platen.
  auto gyrateMould = [&](double start) {
    GyratoryMotion gyration;
    gyration.angle = config.procedure.angle_deg * M_PI / 180.0;
    gyration.period = config.procedure.period_s;
    gyration.start = start;
    world.prescribeWallMotion(
        mould_id, [gyration, platen_id](double t, const std::vector<dem::WallState>& w) {
          const dem::WallState& platen = w[static_cast<size_t>(platen_id)];
          dem::WallPose pose = gyration.mouldPose(t, 0.5 * platen.point.z());
          pose.velocity = 0.5 * platen.velocity;  // the pivot follows the platen at half its speed
          return pose;
        });
  };
  CompactionCheckpoint resumed;
  bool from_settled = false;  // settled.bin: skip the settling, then go on as a fresh run
  if (!options.resume.empty()) {
    from_settled = checkpointIsSettled(options.resume);
    if (!from_settled) servoPlaten();
    readCompactionCheckpoint(options.resume, config, &resumed, world, film ? stone_material : -1,
                             [&](const CompactionCheckpoint& c) {
                               if (!c.settled_only && c.gyrations_done > 0) gyrateMould(c.gyration_start);
                             });
    if (from_settled)
      std::fprintf(stderr, "compact: settled specimen from %s\n", options.resume.c_str());
    else
      std::fprintf(stderr, "compact: resumed from %s after %d gyrations\n", options.resume.c_str(),
                   resumed.gyrations_done);
  }
  const bool resuming = !options.resume.empty() && !from_settled;  // within a gyratory compaction
  if (film) {  // as made, or as the checkpoint left the film
    film_from = film_to = world.material(stone_material).mastic.gap;
    if (!options.resume.empty() && resumed.mastic_gap_target > 0.0) film_to = resumed.mastic_gap_target;
  }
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
  double film_top = sorted_top;
  if (!settled) {
    updateFilm(sorted_top);         // the poured stones, each coated with its share of the mastic
    if (film) setFilmGap(film_to);  // apart, so no film touches yet: set at once
  }
  for (std::int64_t step = 1; !settled && step <= settle_steps; ++step) {
    walkFilm(step);
    check(world.step(), "settle");
    if (step % check_every == 0) {
      const double ke = kineticEnergy(world) / static_cast<double>(stones.size());
      const double top = topOfParticles(world);
      if (top < (2.0 / 3.0) * sorted_top) {
        world.sortClumps();
        sorted_top = top;
      }
      // The film follows the falling column: each time its top has dropped by a twentieth.
      if (film && top < 0.95 * film_top) {
        updateFilm(top);
        film_top = top;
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
    updateFilm(settled_top);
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
    specimen.mastic_gap = film ? world.material(stone_material).mastic.gap : 0.0;
    specimen.mastic_gap_target = film_to;
    specimen.mastic_drainage = film ? world.material(stone_material).mastic.film_drainage : 1.0;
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
  std::vector<std::vector<double>> class_coordination;  // per row recorded by this run, per size class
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
  // The platen's pressure and the mould's moment over the steps since the last row.
  double pressure_sum = 0.0, shear_sum = 0.0;
  long long pressure_samples = 0, shear_samples = 0;
  auto samplePressure = [&] {
    const dem::WallState& p = world.wall(platen_id);
    pressure_sum += -p.force.dot(p.normal) / mould_area;
    ++pressure_samples;
  };
  auto sampleShear = [&] {
    // Gyratory shear stress 2 M / (A h) (Guler et al. 2000, as SGC shear sensors report it), M the moment
    // the mould holds about the horizontal axis normal to its plane of tilt.
    const dem::WallState& m = world.wall(mould_id);
    const Vec3 e = Vec3::UnitZ().cross(m.normal);
    if (e.norm() < 1e-12) return;
    const double moment = std::abs(mouldMoment(world, mould_id, m.point).dot(e.normalized()));
    shear_sum += 2.0 * moment / (mould_area * world.wall(platen_id).point.z());
    ++shear_samples;
  };
  auto record = [&](int index, bool ramp_film = false) {
    CompactionRow row;
    row.gyration = index;
    row.time = world.time();
    row.height_mm = height_mm();
    // The mould's section times the height, as the laboratory takes it and as the film's lattice does.
    const double bulk_mm3 = M_PI * std::pow(0.5 * config.mould_diameter_mm, 2) * row.height_mm;
    row.solid_fraction = volumes_mix.stone_volume_mm3 / bulk_mm3;
    if (film) {
      // Measured on the specimen's geometry: stones and mastic film, each lattice point counted once.
      updateFilm(world.wall(platen_id).point.z(), ramp_film);
      row.gmm_percent = 100.0 * last_fill.filled_fraction;
      row.air_voids = 1.0 - last_fill.filled_fraction;
      row.film_thickness_mm = last_fill.thickness / kMm;
    } else {
      volumetricsAt(volumes_mix, config.mould_diameter_mm, row.height_mm, &row.gmm_percent, &row.air_voids);
    }
    row.vma = voidsInMineralAggregate(volumes_mix, bulk_mm3);
    row.vfa = voidsFilledWithAsphalt(row.vma, row.air_voids);
    if (pressure_samples == 0) samplePressure();
    row.platen_pressure_kpa = pressure_sum / static_cast<double>(pressure_samples) * 1e-3;
    row.shear_stress_kpa = shear_samples > 0 ? shear_sum / static_cast<double>(shear_samples) * 1e-3 : 0.0;
    pressure_sum = shear_sum = 0.0;
    pressure_samples = shear_samples = 0;
    const ContactSummary cs = summariseContacts(world, clump_class, static_cast<int>(classes.size()));
    row.coordination_number = cs.coordination;
    row.mean_contact_force = cs.mean_force;
    row.fabric_anisotropy = cs.fabric_anisotropy;
    rows.push_back(row);
    class_coordination.push_back(cs.class_coordination);
    if (writer) writer->write(world);
  };

  const ProcedureConfig& proc = config.procedure;
  double gyration_start = 0.0;      // gyratory: simulated time at which the first gyration began, s
  nlohmann::json inertial_summary;  // gyratory: the gyration's inertial number and its parts
  nlohmann::json time_scaling;      // gyratory: the dimensionless groups and the converged range
  std::vector<std::string> scaling_warnings;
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
      walkFilm(step);
      check(world.step(), "static");
      samplePressure();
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
      checkpoint.mastic_gap = film ? world.material(stone_material).mastic.gap : 0.0;
      checkpoint.mastic_gap_target = film_to;
      checkpoint.mastic_drainage = film ? world.material(stone_material).mastic.film_drainage : 1.0;
      checkpoint.rows = rows;
      writeCompactionCheckpoint(out / kCompactCheckpointFile, checkpoint, world);
    };
    if (resuming) {
      rows = resumed.rows;
      film_from = resumed.mastic_gap;
      film_to = resumed.mastic_gap_target;
      checkpoint.gyration_start = resumed.gyration_start;
    } else {
      const auto ramp_steps = static_cast<std::int64_t>(std::ceil(0.25 * proc.period_s / dt));
      for (std::int64_t step = 1; step <= ramp_steps; ++step) {
        world.wall(platen_id).def.servo_target_force = target_force * static_cast<double>(step) / ramp_steps;
        walkFilm(step);
        check(world.step(), "load");
      }
      // Then hold it, untilted, until the platen carries it, as the laboratory's ram closes on the loose mix
      // before the first gyration. Without this the platen, at its speed cap, was still catching up with
      // the poured specimen in the first gyrations (20-40 mm at 0.2 m/s is 5-10 gyrations of 0.02 s, 10-20
      // of 0.01 s), so the heights there, N_ini's among them, depended on the period.
      const auto seat_limit = static_cast<std::int64_t>(std::ceil(kSeatMaxS / dt));
      std::int64_t seat_steps = 0;
      Progress seat("seat", seat_limit, "steps");  // counts against the limit: it ends early
      // The film follows the platen down: measured again each time it has moved by a hundredth.
      double film_height = world.wall(platen_id).point.z();
      while (!platenSeated(world.wall(platen_id), target_force, !film) && seat_steps < seat_limit) {
        walkFilm(seat_steps);
        check(world.step(), "load");
        if (++seat_steps % 256 == 0) {
          seat.update(seat_steps, height_text());
          const double z = world.wall(platen_id).point.z();
          if (film && std::abs(z - film_height) > 0.01 * film_height) {
            updateFilm(z);
            film_height = z;
          }
        }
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
                   "usual quasi-static bound of 1e-3 (docs/formats/mixture.md, \"Gyration speed\", on how "
                   "the period changes "
                   "the heights)\n",
                   inertial, rate, stone_size / kMm,
                   inertial < kQuasiStaticInertialNumber ? "below" : "above");
      // The dimensionless groups that set the regime (docs/formats/mixture.md, "Gyration speed"): the
      // inertial number, the stiffness number (contact stiffness against the pressure on a stone) and, with a
      // film, the viscous number.
      const double pressure = proc.pressure_kpa * 1e3;
      // "auto" took its fraction of the estimate when the world was prepared; the estimate moves with the
      // film's constants since.
      const double step_ratio =
          config.time_step > 0.0 ? world.timeStep() / world.stableTimeStep() : config.time_step_safety;
      const double stiffness = config.stone.contact == dem::ContactLaw::Linear
                                   ? config.stone.normal_stiffness / (pressure * stone_size)
                                   : std::pow(config.stone.youngs_modulus / pressure, 2.0 / 3.0);
      time_scaling = {{"inertial_number", inertial},
                      {"studied_inertial_numbers", {kStudiedInertialNumberLow, kStudiedInertialNumberHigh}},
                      {"stiffness_number", stiffness},
                      {"time_step_over_stable", step_ratio},
                      {"studied_time_step_over_stable_up_to", kStudiedTimeStepSafety}};
      if (film)
        time_scaling["viscous_number"] = config.mastic.viscosity_pa_s * viscosity_scale * rate / pressure;
      if (!film)
        scaling_warnings.push_back(
            "no gyration period was found at which the curve of this mastic model stops moving with period_s "
            "(the period study covers the film; docs/formats/mixture.md, \"Gyration speed\")");
      else if (inertial < kStudiedInertialNumberLow || inertial > kStudiedInertialNumberHigh)
        scaling_warnings.push_back("the gyration's inertial number " + csvNumber(inertial) + " is outside " +
                                   csvNumber(kStudiedInertialNumberLow) + "-" +
                                   csvNumber(kStudiedInertialNumberHigh) +
                                   ", where the period study found %Gmm at N_des within 0.5 of the "
                                   "calibrated default: here it moves "
                                   "with period_s by more (docs/formats/mixture.md, \"Gyration speed\")");
      if (step_ratio > kStudiedTimeStepSafety * (1.0 + 1e-9))
        scaling_warnings.push_back("the time step is " + csvNumber(step_ratio) +
                                   " of the stable estimate, above the " + csvNumber(kStudiedTimeStepSafety) +
                                   " of the convergence study: the step may shape the result");
      for (const auto& w : scaling_warnings) std::fprintf(stderr, "compact: warning: %s\n", w.c_str());
    }
    const auto steps_per_gyration = static_cast<std::int64_t>(std::ceil(proc.period_s / dt));
    const std::int64_t shear_every = std::max<std::int64_t>(1, steps_per_gyration / 8);  // 8 samples a turn
    Progress gyrate("gyratory", proc.gyrations, "gyrations");
    if (resuming) gyrate.resumeFrom(resumed.gyrations_done);
    gyration_start = checkpoint.gyration_start;
    gyrateMould(gyration_start);
    if (film) setFilm(&dem::MasticDef::film_viscosity, config.mastic.viscosity_pa_s * viscosity_scale);
    gyrations_mark = markNow();
    for (int g = resuming ? resumed.gyrations_done + 1 : 1; g <= proc.gyrations; ++g) {
      for (std::int64_t k = 0; k < steps_per_gyration; ++k) {
        if (film && k % 512 == 0)
          setFilmGap(film_from + (film_to - film_from) * static_cast<double>(k) / steps_per_gyration);
        check(world.step(), "gyratory");
        samplePressure();
        if ((k + 1) % shear_every == 0) sampleShear();
      }
      record(g, true);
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
  csv << "gyration,time,height,solid_fraction,gmm_percent,air_voids,coordination_number,mean_contact_force,"
         "vma,vfa,platen_pressure_kpa,shear_stress_kpa,film_thickness_mm,fabric_anisotropy\n";
  for (const auto& r : rows) {
    csv << r.gyration;
    for (const auto value : kRowValues) csv << ',' << csvNumber(r.*value);
    csv << '\n';
  }
  clump::writeFileAtomically((out / "compaction.csv").string(), csv.str());
  {
    // Coordination per size class, for the rows this run recorded (a resumed run: from where it resumed).
    std::ostringstream cc;
    cc << "gyration";
    for (const auto& c : classes) cc << ",z_" << csvNumber(c.lower_mm) << '_' << csvNumber(c.upper_mm);
    cc << '\n';
    const size_t first = rows.size() - class_coordination.size();
    for (size_t r = 0; r < class_coordination.size(); ++r) {
      cc << rows[first + r].gyration;
      for (const double z : class_coordination[r]) cc << ',' << csvNumber(z);
      cc << '\n';
    }
    clump::writeFileAtomically((out / "coordination.csv").string(), cc.str());
  }

  std::ostringstream spheres;
  spheres << "clump,x,y,z,r\n";
  for (int s = 0; s < world.numSpheres(); ++s) {
    const Vec3 p = world.spherePosition(s) / kMm;
    spheres << world.sphereClump(s) << ',' << csvNumber(p.x()) << ',' << csvNumber(p.y()) << ','
            << csvNumber(p.z()) << ',' << csvNumber(world.sphereRadius(s) / kMm) << '\n';
  }
  clump::writeFileAtomically((out / "spheres_final.csv").string(), spheres.str());

  // Vertical air-void profile: stone volume per slice sampled on a lattice (overlaps count once); the
  // mastic is the film of the measurement ("film"), or else spread in proportion to the stone.
  const double h = world.wall(platen_id).point.z();
  const int slices = 20;
  SpecimenRegion whole;
  whole.axis_point = world.wall(mould_id).point;
  whole.axis = world.wall(mould_id).normal;
  whole.radius = mould_radius;
  whole.z_high = h;
  const LatticeSample profile_sample =
      sampleLattice(world, whole, latticeSpacing(world, mould_area * h, 2e6), film ? film_cap : 0.0, slices);
  const MasticFill profile_fill = fillMastic(profile_sample, voidless_m3 / (mould_area * h));
  const double mastic_per_stone =
      volumes_mix.stone_volume_mm3 > 0 ? volumes_mix.mastic_volume_mm3 / volumes_mix.stone_volume_mm3 : 0.0;
  std::vector<double> slice_air(slices, 0.0);
  std::ostringstream profile;
  profile << "z_bottom_mm,z_top_mm,stone_fraction,air_voids\n";
  for (int k = 0; k < slices; ++k) {
    const long long n = profile_sample.slice_points[static_cast<size_t>(k)];
    const double f =
        n > 0 ? static_cast<double>(profile_sample.slice_in_stone[static_cast<size_t>(k)]) / n : 0.0;
    slice_air[static_cast<size_t>(k)] =
        film ? profile_fill.slice_air[static_cast<size_t>(k)] : 1.0 - f * (1.0 + mastic_per_stone);
    profile << csvNumber(k * h / slices / kMm) << ',' << csvNumber((k + 1) * h / slices / kMm) << ','
            << csvNumber(f) << ',' << csvNumber(slice_air[static_cast<size_t>(k)]) << '\n';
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
  {
    // %Gmm against log N with the laboratory's curve over it when the mixture names one, and the gyratory
    // shear stress.
    PlotSeries gmm{"simulated", {}, {}}, lab{"laboratory", {}, {}}, shear{"shear stress", {}, {}};
    for (const auto& r : rows) {
      if (r.gyration < 1) continue;
      gmm.x.push_back(r.gyration);
      gmm.y.push_back(r.gmm_percent);
      shear.x.push_back(r.gyration);
      shear.y.push_back(r.shear_stress_kpa);
    }
    std::vector<PlotSeries> series{gmm};
    if (!config.laboratory.empty()) {
      for (size_t i = 0; i < config.laboratory.gyrations.size(); ++i)
        if (config.laboratory.gyrations[i] >= 1) {
          lab.x.push_back(config.laboratory.gyrations[i]);
          lab.y.push_back(config.laboratory.gmm_percent[i]);
        }
      lab.label = "laboratory (" + config.laboratory.source + ")";
      lab.markers = false;
      series.push_back(lab);
    }
    PlotOptions go{"Densification", gyratory ? "gyrations" : "load step", "%Gmm", true, false};
    clump::writeFileAtomically((out / "gmm.svg").string(), svgLinePlot(series, go));
    if (gyratory) {
      PlotOptions so{"Gyratory shear stress", "gyrations", "shear stress (kPa)", true, false};
      clump::writeFileAtomically((out / "shear_stress.svg").string(), svgLinePlot({shear}, so));
    }
  }

  nlohmann::json summary;
  const CompactionRow& last = rows.back();
  summary["final_height_mm"] = last.height_mm;
  summary["warnings"] = nlohmann::json::array();
  if (!settle_warning.empty()) summary["warnings"].push_back(settle_warning);
  for (const auto& w : scaling_warnings) summary["warnings"].push_back(w);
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
    summary["gmm_percent"] = {{"n_ini", gmm_at(proc.n_ini)},
                              {"n_des", gmm_at(proc.n_des)},
                              {"n_max", gmm_at(proc.n_max)},
                              {"seated", gmm_at(0)}};
    summary["gyrations"] = {{"n_ini", proc.n_ini}, {"n_des", proc.n_des}, {"n_max", proc.n_max}};
  }
  summary["final_gmm_percent"] = last.gmm_percent;
  summary["final_vma"] = last.vma;
  summary["final_vfa"] = last.vfa;
  if (gyratory) {
    // Superpave's criteria (AASHTO R 35): at most 89 % at N_ini, 96 % at N_des (the design's 4 % air
    // voids: a target, read as the difference), at most 98 % at N_max.
    auto atMost = [&](int n, double limit) {
      const nlohmann::json g = gmm_at(n);
      return nlohmann::json{
          {"gyrations", n},
          {"gmm_percent", g},
          {"at_most", limit},
          {"pass", g.is_null() ? nlohmann::json(nullptr) : nlohmann::json(g.get<double>() <= limit)}};
    };
    const nlohmann::json g_des = gmm_at(proc.n_des);
    nlohmann::json sp = {{"n_ini", atMost(proc.n_ini, 89.0)},
                         {"n_des",
                          {{"gyrations", proc.n_des},
                           {"gmm_percent", g_des},
                           {"target", 96.0},
                           {"difference", g_des.is_null() ? nlohmann::json(nullptr)
                                                          : nlohmann::json(g_des.get<double>() - 96.0)}}},
                         {"n_max", atMost(proc.n_max, 98.0)}};
    summary["superpave"] = sp;
    for (const auto& r : rows)
      if (r.gyration == proc.n_des)
        summary["at_n_des"] = {{"gmm_percent", r.gmm_percent},
                               {"air_voids", r.air_voids},
                               {"vma", r.vma},
                               {"vfa", r.vfa},
                               {"height_mm", r.height_mm}};
  }
  if (!config.laboratory.empty()) {
    // The simulated curve against the laboratory's at every count both have.
    nlohmann::json points = nlohmann::json::array();
    double worst = 0.0;
    int worst_n = -1;
    for (size_t i = 0; i < config.laboratory.gyrations.size(); ++i) {
      const int n = static_cast<int>(config.laboratory.gyrations[i]);
      const nlohmann::json g = gmm_at(n);
      if (g.is_null()) continue;
      const double d = g.get<double>() - config.laboratory.gmm_percent[i];
      points.push_back({{"gyrations", n},
                        {"laboratory", config.laboratory.gmm_percent[i]},
                        {"simulated", g},
                        {"difference", d}});
      if (std::abs(d) > std::abs(worst) || worst_n < 0) {
        worst = d;
        worst_n = n;
      }
    }
    summary["laboratory"] = {{"source", config.laboratory.source},
                             {"largest_difference", worst},
                             {"largest_difference_at", worst_n},
                             {"at_n_des", gyratory ? gmm_at(proc.n_des) : nlohmann::json(nullptr)},
                             {"points", points}};
    if (gyratory)
      for (const auto& p : points)
        if (p["gyrations"] == proc.n_des) summary["laboratory"]["difference_at_n_des"] = p["difference"];
  }
  {
    // Air voids in the bottom, middle and top thirds of the specimen, from the 20 slices of the profile.
    auto third = [&](int k) {
      double sum = 0.0;
      long long n = 0;
      for (int sl = 0; sl < slices; ++sl)
        if (sl * 3 / slices == k) {
          sum += slice_air[static_cast<size_t>(sl)] *
                 static_cast<double>(profile_sample.slice_points[static_cast<size_t>(sl)]);
          n += profile_sample.slice_points[static_cast<size_t>(sl)];
        }
      return n > 0 ? sum / static_cast<double>(n) : 0.0;
    };
    summary["air_void_profile"] = {{"bottom", third(0)}, {"middle", third(1)}, {"top", third(2)}};
    summary["long_axis_angle_deg"] = {{"poured", poured_angle_deg},
                                      {"final", longAxisAngleDeg(world, long_axis)}};
    const ContactSummary cs = summariseContacts(world, clump_class, static_cast<int>(classes.size()));
    nlohmann::json zc = nlohmann::json::array();
    for (size_t c = 0; c < classes.size(); ++c)
      zc.push_back({{"lower_mm", classes[c].lower_mm},
                    {"upper_mm", classes[c].upper_mm},
                    {"coordination_number", cs.class_coordination[c]}});
    summary["contacts"] = {{"coordination_number", cs.coordination},
                           {"per_size_class", zc},
                           {"fabric_anisotropy", cs.fabric_anisotropy},
                           {"fabric_zz", cs.fabric_zz}};
  }
  if (film) {
    const double rate = gyrationShearRate(proc.angle_deg, proc.period_s);
    const double eta = config.mastic.viscosity_pa_s * viscosity_scale;
    summary["mastic"] = {{"model", "film"},
                         {"viscosity_pa_s", config.mastic.viscosity_pa_s},
                         {"simulated_viscosity_pa_s", eta},
                         {"viscosity_scale", viscosity_scale},
                         {"preparation_viscosity_scale", preparation_viscosity_scale},
                         {"viscous_number", eta * rate / (proc.pressure_kpa * 1e3)},
                         {"modulus_kpa", config.mastic.modulus_kpa},
                         {"friction", config.mastic.friction},
                         {"remoulding", config.mastic.remoulding},
                         {"min_gap_mm", config.mastic.min_gap_mm},
                         {"loose_film_thickness_mm", loose_film_m / kMm},
                         {"film_thickness_mm", last.film_thickness_mm},
                         {"film_cap_mm", film_cap / kMm},
                         {"lattice_gmm_percent", 100.0 * profile_fill.filled_fraction},
                         {"mass_balance_gmm_percent", 100.0 * voidless_m3 / (mould_area * h)},
                         {"lattice_points", profile_sample.points},
                         {"lattice_stone_volume_mm3", static_cast<double>(profile_sample.in_stone) *
                                                          std::pow(profile_sample.spacing / kMm, 3)},
                         {"measurements_short_of_mastic", film_short}};
    if (film_short > 0) {
      const std::string warning = "the mastic film could not hold the mixture's mastic at " +
                                  std::to_string(film_short) + " measurements (no room within " +
                                  csvNumber(film_cap / kMm) +
                                  " mm of the stones): %Gmm there counts only the mastic that fits";
      std::fprintf(stderr, "compact: warning: %s\n", warning.c_str());
      summary["warnings"].push_back(warning);
    }
  }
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
  if (!time_scaling.is_null()) summary["time_scaling"] = time_scaling;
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

}  // namespace clumpkit::compact
