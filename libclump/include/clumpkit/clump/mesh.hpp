// SPDX-License-Identifier: GPL-3.0-or-later
// Triangle meshes in double precision, in the units of the file they came from.
#pragma once

#include <Eigen/Core>

#include <stdexcept>
#include <string>
#include <vector>

namespace clumpkit::clump {

/// Thrown for bad input: the message names the file (when there is one) and the problem.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// An indexed triangle mesh. Vertices are kept in double precision from the file on, in the file's own
/// units (recorded in `units`: "m", "mm", or "" when the file does not say and the user did not either).
struct Mesh {
  Eigen::MatrixX3d V;  ///< vertex positions, one row per vertex
  Eigen::MatrixX3i F;  ///< triangles, counter-clockwise seen from outside when outward oriented
  std::string units;   ///< length unit of V
};

struct LoadOptions {
  std::string units;   ///< "mm" or "m" states the file's unit; empty keeps what the file says (if anything)
  double scale = 1.0;  ///< multiplies every coordinate after loading (units then become "" unless given)
};

/// Merges vertices with bit-identical positions (+0 and -0 count as equal) and renumbers the faces; vertex
/// order is that of first appearance. Returns the number of vertices removed. loadMesh already does this.
int weldIdenticalVertices(Mesh& mesh);

/// Loads STL (ASCII/binary), OBJ, PLY (ASCII/binary) or OFF. Polygons are triangulated and vertices with
/// bit-identical positions are welded, so per-face vertex copies become one closed surface.
/// Throws Error naming the file for a missing, empty, truncated or garbage file and for NaN/inf values.
Mesh loadMesh(const std::string& path, const LoadOptions& options = {});

/// Writes by extension: .stl (binary), .obj, .ply (binary little-endian, double coordinates), .off.
/// Written to a temporary name and renamed, so a failure never leaves half a file. Text formats use the
/// shortest decimal form that reads back to the same double, so OBJ/OFF/PLY/ASCII-STL round trips are
/// bit-exact; binary STL stores float32. The unit (if any) is recorded in a comment (binary STL: the
/// header) that loadMesh reads back.
void writeMesh(const Mesh& mesh, const std::string& path);

struct WriteOptions {
  bool ascii = false;  ///< .ply and .stl: write the ASCII variant (OBJ and OFF are always text)
};
void writeMesh(const Mesh& mesh, const std::string& path, const WriteOptions& options);

}  // namespace clumpkit::clump
