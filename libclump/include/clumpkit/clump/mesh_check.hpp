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
  bool closed = false;  ///< no border edges
  /// No edge shared by more than two faces and no non-manifold vertices (borders are allowed: see closed).
  bool manifold = false;
  /// Closed, consistently oriented, and every component has a positive volume.
  bool outward_oriented = false;
  /// Pairs of faces that intersect other than in a shared edge or vertex, as CGAL's
  /// PMP::self_intersections counts them but without its (f, f) entries for degenerate faces.
  int self_intersecting_pairs = 0;
  int degenerate_faces = 0;  ///< zero-area faces or faces with repeated vertices
  int duplicate_faces = 0;   ///< extra copies of a face (same three vertices, either orientation)
  int components = 0;        ///< connected components (by shared edges)
  int border_edges = 0;
  double volume = 0.0;               ///< signed volume in file units^3
  std::vector<std::string> repairs;  ///< one line per repair made (also reported as warnings)
  // Details behind the flags above.
  int non_manifold_edges = 0;     ///< edges shared by more than two faces
  int non_manifold_vertices = 0;  ///< vertices whose faces form more than one fan
  int inconsistent_edges = 0;     ///< edges whose two faces traverse them in the same direction
  int isolated_vertices = 0;      ///< vertices used by no face
  double area = 0.0;              ///< surface area in file units^2
};

/// Reports the properties of `mesh` without changing it. Throws Error for face indices out of range or
/// non-finite coordinates.
MeshReport checkMesh(const Mesh& mesh);

struct RepairOptions {
  bool wrap = false;                  ///< rebuild a watertight surface with an alpha wrap (for broken scans)
  double wrap_alpha_fraction = 0.02;  ///< alpha as a fraction of the bounding-box diagonal
  double wrap_offset_fraction = 0.002;  ///< offset as a fraction of the bounding-box diagonal
  /// A hole is filled if the patch that closes it has at most this fraction of the surface area; larger
  /// holes are refused (unless wrap).
  double max_hole_fraction = 0.02;
  /// A wrap that slips through holes wider than alpha encloses the open surface from both sides (its area
  /// nears twice the input's); it is redone with alpha doubled, up to this fraction, and then refused.
  double wrap_max_alpha_fraction = 0.2;
  /// Components other than the largest are dropped (one warning each) if their volume (area, if any
  /// component is open) is at most this fraction of the largest one's; bigger ones mean the file holds
  /// several particles, which is refused.
  double max_stray_fraction = 0.1;
  /// With wrap: wrap even a mesh the safe repairs could fix (by default the wrap is the fallback).
  bool wrap_always = false;
};

/// Repairs what is safe (orientation, duplicate and degenerate faces, small holes, stray components,
/// or a full alpha wrap when asked) and refuses the rest by throwing Error naming `source` and the problem.
/// The report afterwards describes the repaired mesh, and `repairs` lists each change made.
/// The result is closed, manifold, outward oriented, free of self-intersections, degenerate and duplicate
/// faces, one component, with positive volume; vertices kept from the input keep their exact coordinates.
/// With `wrap`, a mesh the safe repairs cannot fix is replaced by its alpha wrap (slightly larger: the
/// wrap lies about `wrap_offset_fraction` of the diagonal outside the input surface).
Mesh repairMesh(const Mesh& mesh, const RepairOptions& options, const std::string& source,
                MeshReport* report_after = nullptr);

}  // namespace clumpkit::clump
