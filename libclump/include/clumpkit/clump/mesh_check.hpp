// SPDX-License-Identifier: GPL-3.0-or-later
// Checking and repairing scanned meshes before their mass properties and clumps are computed.
#pragma once

#include "clumpkit/clump/mesh.hpp"

#include <string>
#include <vector>

namespace clumpkit::clump {

struct MeshReport {
  int vertices = 0;
  int faces = 0;
  bool closed = false;            ///< no border edges
  bool manifold = false;          ///< every edge has exactly two faces, no non-manifold vertices
  bool outward_oriented = false;  ///< consistently oriented with positive signed volume
  int self_intersecting_pairs = 0;
  int degenerate_faces = 0;       ///< zero-area faces or faces with repeated vertices
  int duplicate_faces = 0;
  int components = 0;             ///< connected components (by shared edges)
  int border_edges = 0;
  double volume = 0.0;            ///< signed volume in file units^3
  std::vector<std::string> repairs;  ///< one line per repair made (also reported as warnings)
};

/// Reports the properties of `mesh` without changing it.
MeshReport checkMesh(const Mesh& mesh);

struct RepairOptions {
  bool wrap = false;                  ///< rebuild a watertight surface with an alpha wrap (for broken scans)
  double wrap_alpha_fraction = 0.02;  ///< alpha as a fraction of the bounding-box diagonal
  double wrap_offset_fraction = 0.002;///< offset as a fraction of the bounding-box diagonal
  double max_hole_fraction = 0.05;    ///< holes with a perimeter below this fraction of the total edge
                                      ///< length are filled; larger holes are refused (unless wrap)
};

/// Repairs what is safe (orientation, duplicate and degenerate faces, small holes, stray components,
/// or a full alpha wrap when asked) and refuses the rest by throwing Error naming `source` and the problem.
/// The report afterwards describes the repaired mesh, and `repairs` lists each change made.
Mesh repairMesh(const Mesh& mesh, const RepairOptions& options, const std::string& source,
                MeshReport* report_after = nullptr);

}  // namespace clumpkit::clump
