// SPDX-License-Identifier: GPL-3.0-or-later
// Specimen preparation: shape library -> stone list -> a poured column in the tall mould -> the world.
#include "clumpkit/compact/specimen.hpp"

#include "clumpkit/compact/compaction.hpp"
#include "clumpkit/compact/error.hpp"

#include "clumpkit/clump/generate.hpp"
#include "clumpkit/clump/io.hpp"
#include "clumpkit/clump/mesh.hpp"
#include "clumpkit/clump/mesh_check.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <unordered_map>

namespace clumpkit::compact {

namespace fs = std::filesystem;
using dem::Vec3;

namespace {

constexpr double kMm = 1e-3;  // metres per millimetre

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

StoneShape unitSphere() {
  StoneShape s;
  s.name = "sphere";
  s.spheres.push_back({Eigen::Vector3d::Zero(), 0.5});
  s.mass.volume = M_PI / 6.0;
  s.mass.inertia = Eigen::Matrix3d::Identity() * (0.4 * s.mass.volume * 0.25);
  s.mass.principal_moments = Eigen::Vector3d::Constant(s.mass.inertia(0, 0));
  s.mass.d_eq = 1.0;
  s.size = 1.0;
  s.unit_m = 1e-3;
  return s;
}

/// The clump of a mesh at a fidelity, from the cache when it was converted before; `mesh_size` gets the
/// mesh's own extent, so every fidelity level maps to the same sieve size.
clump::ClumpTemplate meshClump(const fs::path& file, const MixtureConfig& config, double target_iou,
                               const fs::path& cache_dir, int threads, double* mesh_size) {
  const clump::Mesh source = clump::loadMesh(file.string());
  {
    const clump::MassProperties mp = clump::computeMassProperties(source);
    std::vector<Eigen::Vector3d> vertices;
    for (Eigen::Index i = 0; i < source.V.rows(); ++i) vertices.push_back(source.V.row(i).transpose());
    *mesh_size = intermediateExtent(vertices, mp);
  }
  // Cached by content and fidelity so a re-run (or another mixture) does not convert again.
  const std::string sha = clump::sha256File(file.string());
  char key[64];
  std::snprintf(key, sizeof key, "-iou%.3f-n%d-s%llu.clump.json", target_iou, config.fidelity.max_spheres,
                static_cast<unsigned long long>(config.seed));
  const fs::path cached = cache_dir / (sha.substr(0, 16) + key);
  if (fs::exists(cached)) return clump::readClumpJson(cached.string());
  const clump::Mesh mesh = clump::repairMesh(source, {}, file.string());
  const clump::MassProperties mp = clump::computeMassProperties(mesh);
  clump::GenerateOptions go;
  go.target_iou = target_iou;
  go.max_spheres = config.fidelity.max_spheres;
  go.seed = config.seed;
  go.threads = threads;
  const clump::GenerateResult result = clump::generate(mesh, mp, go);
  clump::ClumpTemplate tpl;
  tpl.source_file = file.string();
  tpl.source_sha256 = sha;
  tpl.units = mesh.units.empty() ? "mm" : mesh.units;
  tpl.mass = mp;
  tpl.spheres = result.spheres;
  tpl.metrics = result.metrics;
  tpl.method = clump::methodName(go.method);
  tpl.seed = go.seed;
  clump::writeClumpJson(tpl, cached.string());
  return tpl;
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

/// Bins placed spheres on a coarse grid so placement tests only neighbours.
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

/// Places the stones in their orientations (see pourStones); returns the centre positions.
std::vector<Vec3> placeStones(const std::vector<Stone>& stones,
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
  for (const auto& s : stones)
    for (const auto& sp : s.members) max_member = std::max(max_member, sp.radius);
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
    const auto& body = s.members;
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

/// The bottom platen (z = 0), the mould about the vertical axis and the top platen 10 mm above the column,
/// in this order (a checkpoint's walls).
void addMouldWalls(Specimen& specimen, double column_top) {
  dem::World& world = specimen.world;
  dem::WallDef bottom;
  bottom.type = dem::WallType::Plane;
  bottom.material = specimen.steel;
  bottom.point = Vec3::Zero();
  bottom.normal = Vec3::UnitZ();
  specimen.bottom = world.addWall(bottom);
  dem::WallDef mould;
  mould.type = dem::WallType::Cylinder;
  mould.material = specimen.steel;
  mould.point = Vec3::Zero();
  mould.normal = Vec3::UnitZ();
  mould.radius = specimen.mould_radius;
  specimen.mould = world.addWall(mould);
  dem::WallDef platen;
  platen.type = dem::WallType::Plane;
  platen.material = specimen.steel;
  platen.point = Vec3(0, 0, column_top + 0.01);
  platen.normal = -Vec3::UnitZ();
  specimen.platen = world.addWall(platen);
}

}  // namespace

double classTargetIou(const MixtureConfig& c, double class_upper_mm) {
  const double top = c.gradation.sieves_mm.front();
  const double t = std::clamp((class_upper_mm - c.cutoff_mm) / std::max(top - c.cutoff_mm, 1e-9), 0.0, 1.0);
  return c.fidelity.iou_at_cutoff + t * (c.fidelity.iou_at_top_size - c.fidelity.iou_at_cutoff);
}

std::vector<StoneShape> loadShapeLibrary(const MixtureConfig& config, double target_iou,
                                         const std::string& cache_dir, int threads) {
  if (config.shapes == "spheres") return {unitSphere()};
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
  std::vector<StoneShape> shapes;
  for (const auto& file : files) {
    StoneShape s;
    s.name = file.filename().string();
    double mesh_size = 0.0;
    const clump::ClumpTemplate tpl =
        isClumpFile(file) ? clump::readClumpJson(file.string())
                          : meshClump(file, config, target_iou, cache_dir, threads, &mesh_size);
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

const StoneShape& StoneList::shapeOf(const Stone& stone) const {
  return library[static_cast<size_t>(stone.size_class)][static_cast<size_t>(stone.shape)];
}

StoneList prepareStones(const MixtureConfig& config, const std::string& cache_dir, int threads,
                        ProcedureObserver* observer) {
  StoneList list;
  list.classes = sizeClasses(config.gradation, config.cutoff_mm);
  const auto& classes = list.classes;
  if (classes.empty()) throw InputError(config.file + ": /cutoff_mm: no stone is coarser than the cut-off");
  list.library.resize(classes.size());
  std::map<int, std::vector<StoneShape>> by_level;  // classes with the same target share one conversion
  if (observer) observer->begin("library", static_cast<std::int64_t>(classes.size()), "classes", 0);
  for (size_t c = 0; c < classes.size(); ++c) {
    const double iou = classTargetIou(config, classes[c].upper_mm);
    const int level = static_cast<int>(std::lround(iou * 1000.0));
    if (!by_level.count(level)) by_level[level] = loadShapeLibrary(config, iou, cache_dir, threads);
    list.library[c] = by_level[level];
    if (observer) observer->update(static_cast<std::int64_t>(c + 1), "");
  }
  if (observer) observer->finish("");
  std::vector<LibraryShape> volumes;
  for (const auto& s : list.library[0]) volumes.push_back({s.name, s.mass.volume / std::pow(s.size, 3)});

  // A height target is met by estimating the mass at a typical compacted density.
  const double density = config.stone.density;
  list.target_mass_g = config.specimen_mass_g;
  if (list.target_mass_g <= 0.0) {
    const double coarse_fraction_of_volume = 0.60;  // a compacted skeleton fills ~60 % of the mould
    list.target_mass_g = coarse_fraction_of_volume * M_PI * std::pow(0.5 * config.mould_diameter_mm, 2) *
                         config.specimen_height_mm * density * 1e-6;
  }
  list.specs = sampleStones(classes, volumes, list.target_mass_g, density, config.seed);
  list.class_stones.assign(classes.size(), 0);
  list.class_spheres.assign(classes.size(), 0);
  list.class_mass_g.assign(classes.size(), 0.0);
  for (const auto& spec : list.specs) {
    const StoneShape& t = list.library[static_cast<size_t>(spec.size_class)][static_cast<size_t>(spec.shape)];
    Stone s;
    s.size_class = spec.size_class;
    s.shape = spec.shape;
    s.scale = spec.size_mm * kMm / t.size;
    for (const auto& sp : t.spheres) {
      s.bound_m = std::max(s.bound_m, ((sp.center - t.mass.centroid).norm() + sp.radius) * s.scale);
      s.members.push_back({(sp.center - t.mass.centroid) * s.scale, sp.radius * s.scale});
    }
    s.volume_m3 = t.mass.volume * std::pow(s.scale, 3);
    list.volume_m3 += s.volume_m3;
    list.mass_g += s.volume_m3 * density * 1e3;
    list.class_stones[static_cast<size_t>(s.size_class)]++;
    list.class_spheres[static_cast<size_t>(s.size_class)] += static_cast<int>(t.spheres.size());
    list.class_mass_g[static_cast<size_t>(s.size_class)] += s.volume_m3 * density * 1e3;
    list.largest_size = std::max(list.largest_size, spec.size_mm * kMm);
    list.stones.push_back(std::move(s));
  }
  const double mould_radius = 0.5 * config.mould_diameter_mm * kMm;
  for (const auto& s : list.stones)
    if (2.0 * s.bound_m > 0.9 * 2.0 * mould_radius)
      throw InputError(config.file + ": /mould/diameter_mm: mould too small for the largest stone");
  list.volumes = specimenVolumes(config, list.mass_g, list.volume_m3 * 1e9);
  return list;
}

Pour pourStones(const std::vector<Stone>& stones, double mould_radius, double bond_gap, std::mt19937_64& rng,
                const std::string& mould_field) {
  Pour pour;
  for (size_t i = 0; i < stones.size(); ++i) pour.orientations.push_back(randomOrientation(rng));
  pour.positions =
      placeStones(stones, pour.orientations, mould_radius, bond_gap, mould_field, rng, &pour.column_top);
  return pour;
}

namespace {

// The film's viscosity at the simulation's rate: a gyration period_s long instead of the laboratory's
// lab_period_s keeps the viscous number eta * shear rate / pressure of the laboratory
// (docs/formats/mixture.md, "Mastic"). Settling and seating have speeds of their own (the fall, the
// platen's speed cap) that do not follow period_s: they take the scale of a kPreparationPeriod gyration, so
// every period gyrates the same seated specimen.
double preparationViscosityScale(const MixtureConfig& config) {
  return config.mastic.film() ? kPreparationPeriod / config.mastic.lab_period_s : 1.0;
}

/// The film on free stones, m ("film" mastic; else 0).
double looseFilm(const MixtureConfig& config) {
  return config.mastic.film() ? looseFilmThicknessMm(config) * kMm : 0.0;
}

}  // namespace

dem::MaterialDef stoneMaterial(const MixtureConfig& config) {
  dem::MaterialDef stone = config.stone;
  stone.mastic = config.mastic.def;  // the fines and binder bond the stones (none by default)
  if (config.mastic.film()) {
    stone.mastic.film_viscosity = config.mastic.viscosity_pa_s * preparationViscosityScale(config);
    stone.mastic.gap = std::max(2.0 * looseFilm(config), 2.0 * stone.mastic.min_gap);
  }
  return stone;
}

Specimen::Specimen(const dem::WorldDef& def)
    : owned_world(std::make_unique<dem::World>(def)), world(*owned_world) {}

Compactor Specimen::compactor(const StoneList& stones, const MixtureConfig& config) {
  Compactor c(world, mould, platen);
  c.meter = CompactionMeter(stones.volumes, config.mould_diameter_mm, clump_class,
                            static_cast<int>(stones.classes.size()));
  if (film) c.film.emplace(world, stone_material, *film);
  c.stability.limit = config.max_overlap_ratio;
  return c;
}

Specimen buildSpecimen(const MixtureConfig& config, const StoneList& list, int threads) {
  const auto& stones = list.stones;
  dem::WorldDef wd;
  wd.gravity = Vec3(0, 0, -9.81);
  wd.time_step = config.time_step;
  wd.time_step_safety = config.time_step_safety;
  wd.max_overlap_ratio = config.max_overlap_ratio;  // libdem flags a step beyond it (excessive_overlap)
  // The skin is libdem's automatic one: a poured column falls fast and a precessing mould sweeps the whole
  // specimen, so it settles near its ceiling, the smallest member radius (the skin changes the work, never
  // the trajectory).
  wd.threads = threads;
  Specimen specimen(wd);
  dem::World& world = specimen.world;
  specimen.mould_radius = 0.5 * config.mould_diameter_mm * kMm;
  const bool film = config.mastic.film();
  specimen.preparation_viscosity_scale = preparationViscosityScale(config);
  specimen.loose_film = looseFilm(config);
  const dem::MaterialDef stone_def = stoneMaterial(config);
  specimen.stone_material = world.addMaterial(stone_def);
  dem::MaterialDef wall_material = config.stone;
  wall_material.name = "steel";
  wall_material.friction = 0.0;  // mould walls are lubricated/smooth in the lab
  specimen.steel = world.addMaterial(wall_material);

  std::mt19937_64 rng(config.seed);
  const Pour pour = pourStones(stones, specimen.mould_radius,
                               config.mastic.def.model == dem::MasticModel::None ? 0.0 : stone_def.mastic.gap,
                               rng, config.file + ": /mould/diameter_mm");
  // Clumps (and so their member spheres) are numbered bottom to top, the order of spheres_final.csv.
  // In memory libdem keeps them along a space-filling curve of its own (World::sortClumps).
  std::vector<size_t> bottom_up(stones.size());
  for (size_t i = 0; i < bottom_up.size(); ++i) bottom_up[i] = i;
  std::stable_sort(bottom_up.begin(), bottom_up.end(),
                   [&](size_t a, size_t b) { return pour.positions[a].z() < pour.positions[b].z(); });
  for (const size_t i : bottom_up) {
    const Stone& s = stones[i];
    const StoneShape& t = list.shapeOf(s);
    dem::ClumpShapeDef shape;
    shape.name = t.name;
    shape.spheres = s.members;
    shape.volume = s.volume_m3;
    shape.centroid = Vec3::Zero();
    shape.inertia_per_density = t.mass.inertia * std::pow(s.scale, 5);
    specimen.spheres += static_cast<int>(shape.spheres.size());
    dem::ClumpDef cd;
    cd.shape = world.addShape(shape);
    cd.material = specimen.stone_material;
    cd.position = pour.positions[i];
    cd.orientation = pour.orientations[i];
    world.addClump(cd);
  }
  addMouldWalls(specimen, pour.column_top);

  // Per clump id: its size class, and its longest axis (the axis of its smallest principal moment) in its
  // template frame; the poured orientations give the stones' angles before any settling.
  for (const size_t i : bottom_up) {
    const Stone& st = stones[i];
    specimen.clump_class.push_back(st.size_class);
    specimen.long_axis.push_back(list.shapeOf(st).mass.principal_axes.col(0));
    specimen.poured_angle_deg += angleAboveHorizontalDeg(pour.orientations[i] * specimen.long_axis.back());
  }
  specimen.poured_angle_deg /= std::max<size_t>(1, stones.size());

  if (film) {
    // The lattice measures the film out to four loose films (or four thinnest ones), at most the largest
    // member sphere's radius.
    double max_member_radius = 0.0;
    for (const auto& s : stones)
      for (const auto& sp : s.members) max_member_radius = std::max(max_member_radius, sp.radius);
    MasticFilm::Settings f;
    f.min_gap = stone_def.mastic.min_gap;
    f.cap = std::min(max_member_radius, std::max(4.0 * specimen.loose_film, 4.0 * stone_def.mastic.min_gap));
    f.voidless_volume = list.volumes.voidless_volume_mm3 * 1e-9;
    f.interconnected_air_voids = config.mastic.interconnected_air_voids;
    specimen.film = f;
  }
  return specimen;
}

}  // namespace clumpkit::compact
