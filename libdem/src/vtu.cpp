// SPDX-License-Identifier: BSD-3-Clause
// VTU (VTK XML unstructured grid, ASCII) frames of particles, walls and contacts for ParaView.
#include "clumpkit/dem/output.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

namespace clumpkit::dem {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kVtkVertex = 1, kVtkLine = 3, kVtkPolygon = 7, kVtkQuad = 9;
constexpr int kRoundSegments = 64;

void appendValue(std::string& out, double value) {
  char buffer[32];
  // Pictures need no more than single precision; the CSVs carry the exact values.
  const int n = std::snprintf(buffer, sizeof buffer, "%.9g ", value);
  out.append(buffer, static_cast<std::size_t>(n));
}

void appendVec(std::string& out, const Vec3& v) {
  for (int i = 0; i < 3; ++i) appendValue(out, v[i]);
  out += '\n';
}

/// Points, cells (connectivity as lists of point indices) and named data arrays.
struct Grid {
  std::vector<Vec3> points;
  std::vector<std::vector<int>> cells;
  std::vector<int> cell_types;
  struct Array {
    std::string name;
    int components = 1;
    bool integer = false;
    std::vector<double> values;
  };
  std::vector<Array> point_data, cell_data;

  std::string xml() const {
    std::string out;
    out.reserve(128 + points.size() * 120);
    out +=
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"0.1\" "
        "byte_order=\"LittleEndian\">\n";
    out += "  <UnstructuredGrid>\n    <Piece NumberOfPoints=\"" + std::to_string(points.size()) +
           "\" NumberOfCells=\"" + std::to_string(cells.size()) + "\">\n";
    out += "      <Points>\n        <DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">\n";
    for (const Vec3& p : points) appendVec(out, p);
    out += "        </DataArray>\n      </Points>\n      <Cells>\n";
    out += "        <DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n";
    std::size_t offset = 0;
    std::string offsets, types;
    for (std::size_t c = 0; c < cells.size(); ++c) {
      for (int index : cells[c]) out += std::to_string(index) + ' ';
      out += '\n';
      offset += cells[c].size();
      offsets += std::to_string(offset) + '\n';
      types += std::to_string(cell_types[c]) + '\n';
    }
    out += "        </DataArray>\n        <DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n" +
           offsets;
    out +=
        "        </DataArray>\n        <DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">\n" + types;
    out += "        </DataArray>\n      </Cells>\n";
    appendData(out, "PointData", point_data);
    appendData(out, "CellData", cell_data);
    out += "    </Piece>\n  </UnstructuredGrid>\n</VTKFile>\n";
    return out;
  }

  static void appendData(std::string& out, const char* tag, const std::vector<Array>& arrays) {
    out += std::string("      <") + tag + ">\n";
    for (const Array& a : arrays) {
      out += "        <DataArray type=\"" + std::string(a.integer ? "Int32" : "Float64") + "\" Name=\"" +
             a.name + "\" NumberOfComponents=\"" + std::to_string(a.components) + "\" format=\"ascii\">\n";
      for (std::size_t i = 0; i < a.values.size(); ++i) {
        if (a.integer)
          out += std::to_string(static_cast<long long>(a.values[i])) + ' ';
        else
          appendValue(out, a.values[i]);
        if ((i + 1) % static_cast<std::size_t>(a.components) == 0) out += '\n';
      }
      out += "        </DataArray>\n";
    }
    out += std::string("      </") + tag + ">\n";
  }
};

void pushVec(std::vector<double>& values, const Vec3& v) {
  values.insert(values.end(), {v.x(), v.y(), v.z()});
}

/// Two unit vectors completing `n` to an orthonormal basis.
void tangentBasis(const Vec3& n, Vec3* u, Vec3* v) {
  const Vec3 helper = std::abs(n.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY();
  *u = n.cross(helper).normalized();
  *v = n.cross(*u);
}

}  // namespace

std::string particlesVtu(const World& world) {
  Grid grid;
  const int n = world.numSpheres();
  Grid::Array radius{"radius", 1, false, {}}, clump{"clump_id", 1, true, {}},
      velocity{"velocity", 3, false, {}}, force{"force", 3, false, {}};
  std::vector<Vec3> sphere_force(static_cast<std::size_t>(n), Vec3::Zero());
  for (const ContactInfo& c : world.contacts()) {
    if (c.sphere_a >= 0 && c.sphere_a < n) sphere_force[static_cast<std::size_t>(c.sphere_a)] += c.force;
    if (c.sphere_b >= 0 && c.sphere_b < n) sphere_force[static_cast<std::size_t>(c.sphere_b)] -= c.force;
  }
  for (int s = 0; s < n; ++s) {
    const Vec3 x = world.spherePosition(s);
    const ClumpId id = world.sphereClump(s);
    grid.points.push_back(x);
    grid.cells.push_back({s});
    grid.cell_types.push_back(kVtkVertex);
    radius.values.push_back(world.sphereRadius(s));
    clump.values.push_back(id);
    pushVec(velocity.values, world.velocity(id) + world.angularVelocity(id).cross(x - world.position(id)));
    pushVec(force.values, sphere_force[static_cast<std::size_t>(s)]);
  }
  grid.point_data = {radius, clump, velocity, force};
  return grid.xml();
}

std::string wallsVtu(const World& world) {
  // Infinite walls are drawn as large as the particles' bounding box (with a margin).
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::max()), hi = -lo;
  for (int s = 0; s < world.numSpheres(); ++s) {
    const Vec3 x = world.spherePosition(s);
    const double r = world.sphereRadius(s);
    lo = lo.cwiseMin(x - Vec3::Constant(r));
    hi = hi.cwiseMax(x + Vec3::Constant(r));
  }
  if (world.numSpheres() == 0) lo = hi = Vec3::Zero();
  const Vec3 centre = 0.5 * (lo + hi);
  const double size = std::max((hi - lo).norm(), 1e-3);

  Grid grid;
  Grid::Array wall_id{"wall_id", 1, true, {}}, force{"force", 3, false, {}};
  for (WallId w = 0; w < world.numWalls(); ++w) {
    const WallState& wall = world.wall(w);
    const Vec3 n = wall.normal.normalized();
    Vec3 u, v;
    tangentBasis(n, &u, &v);
    const int first = static_cast<int>(grid.points.size());
    auto addCell = [&](std::vector<int> cell, int type) {
      grid.cells.push_back(std::move(cell));
      grid.cell_types.push_back(type);
      wall_id.values.push_back(w);
      pushVec(force.values, wall.force);
    };
    if (wall.def.type == WallType::Plane) {
      const Vec3 foot = centre - n * n.dot(centre - wall.point);
      const double h = 0.75 * size;
      const double corners[4][2] = {{-1, -1}, {1, -1}, {1, 1}, {-1, 1}};
      for (const auto& corner : corners) grid.points.push_back(foot + h * (corner[0] * u + corner[1] * v));
      addCell({first, first + 1, first + 2, first + 3}, kVtkQuad);
    } else if (wall.def.type == WallType::Disk) {
      std::vector<int> cell;
      for (int k = 0; k < kRoundSegments; ++k) {
        const double angle = 2.0 * kPi * k / kRoundSegments;
        grid.points.push_back(wall.point + wall.def.radius * (std::cos(angle) * u + std::sin(angle) * v));
        cell.push_back(first + k);
      }
      addCell(cell, kVtkPolygon);
    } else {
      // Axial extent of the particles (plus a margin), so the mould is drawn where they are.
      double t_lo = 0.0, t_hi = 0.0;
      if (world.numSpheres() > 0) {
        t_lo = std::numeric_limits<double>::max();
        t_hi = -t_lo;
        for (int s = 0; s < world.numSpheres(); ++s) {
          const double t = n.dot(world.spherePosition(s) - wall.point);
          t_lo = std::min(t_lo, t - world.sphereRadius(s));
          t_hi = std::max(t_hi, t + world.sphereRadius(s));
        }
      }
      const double margin = 0.1 * std::max(t_hi - t_lo, wall.def.radius);
      t_lo -= margin;
      t_hi += margin;
      for (int k = 0; k < kRoundSegments; ++k) {
        const double angle = 2.0 * kPi * k / kRoundSegments;
        const Vec3 rim = wall.point + wall.def.radius * (std::cos(angle) * u + std::sin(angle) * v);
        grid.points.push_back(rim + t_lo * n);
        grid.points.push_back(rim + t_hi * n);
      }
      for (int k = 0; k < kRoundSegments; ++k) {
        const int a = first + 2 * k, b = first + 2 * ((k + 1) % kRoundSegments);
        addCell({a, b, b + 1, a + 1}, kVtkQuad);
      }
    }
  }
  grid.cell_data = {wall_id, force};
  return grid.xml();
}

std::string contactsVtu(const World& world) {
  Grid grid;
  Grid::Array force{"force", 3, false, {}}, magnitude{"force_magnitude", 1, false, {}},
      overlap{"overlap", 1, false, {}}, is_wall{"wall_contact", 1, true, {}};
  const int n = world.numSpheres();
  for (const ContactInfo& c : world.contacts()) {
    if (c.sphere_a < 0 || c.sphere_a >= n) continue;
    const int first = static_cast<int>(grid.points.size());
    grid.points.push_back(world.spherePosition(c.sphere_a));
    const bool wall = c.sphere_b < 0 || c.sphere_b >= n;
    grid.points.push_back(wall ? c.point : world.spherePosition(c.sphere_b));
    grid.cells.push_back({first, first + 1});
    grid.cell_types.push_back(kVtkLine);
    pushVec(force.values, c.force);
    magnitude.values.push_back(c.force.norm());
    overlap.values.push_back(c.overlap);
    is_wall.values.push_back(wall ? 1 : 0);
  }
  grid.cell_data = {force, magnitude, overlap, is_wall};
  return grid.xml();
}

}  // namespace clumpkit::dem
