// SPDX-License-Identifier: GPL-3.0-or-later
// Mesh checks and repairs: the real scans are clean (and the float32 trap is reproduced), small exact
// self-intersection cases follow CGAL's rule, every repair class is exercised on generated solids, and
// what cannot be repaired is refused with the source named.
#include "clumpkit/clump/mesh.hpp"
#include "clumpkit/clump/mesh_check.hpp"

#include "support.hpp"
#include "test_shapes.hpp"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <map>
#include <string>
#include <utility>
#include <vector>

using clumpkit::clump::checkMesh;
using clumpkit::clump::Error;
using clumpkit::clump::loadMesh;
using clumpkit::clump::Mesh;
using clumpkit::clump::MeshReport;
using clumpkit::clump::repairMesh;
using clumpkit::clump::RepairOptions;

namespace {

constexpr double kPi = 3.14159265358979323846;

Mesh makeMesh(const std::vector<Eigen::RowVector3d>& points, const std::vector<Eigen::RowVector3i>& faces) {
  Mesh m;
  m.V.resize(Eigen::Index(points.size()), 3);
  for (size_t i = 0; i < points.size(); ++i) m.V.row(Eigen::Index(i)) = points[i];
  m.F.resize(Eigen::Index(faces.size()), 3);
  for (size_t i = 0; i < faces.size(); ++i) m.F.row(Eigen::Index(i)) = faces[i];
  return m;
}

/// Axis-aligned box [lo, hi], 12 outward triangles.
Mesh box(const Eigen::RowVector3d& lo, const Eigen::RowVector3d& hi) {
  std::vector<Eigen::RowVector3d> v;
  for (int i = 0; i < 8; ++i)
    v.emplace_back(i & 1 ? hi[0] : lo[0], i & 2 ? hi[1] : lo[1], i & 4 ? hi[2] : lo[2]);
  return makeMesh(v, {{0, 2, 1},
                      {1, 2, 3},
                      {4, 5, 6},
                      {5, 7, 6},
                      {0, 1, 4},
                      {1, 5, 4},
                      {2, 6, 3},
                      {3, 6, 7},
                      {0, 4, 2},
                      {2, 4, 6},
                      {1, 3, 5},
                      {3, 7, 5}});
}

Mesh octahedron(double r) {
  return makeMesh({{r, 0, 0}, {-r, 0, 0}, {0, r, 0}, {0, -r, 0}, {0, 0, r}, {0, 0, -r}},
                  {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4}, {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}});
}

Mesh icosphere(int level, double r, const Eigen::RowVector3d& center = Eigen::RowVector3d::Zero()) {
  return clumpkit::test::icosphereMesh(level, r, center.transpose());
}

/// Both meshes' vertices, the second's faces renumbered after the first's.
Mesh combine(const Mesh& a, const Mesh& b) {
  Mesh m;
  m.V.resize(a.V.rows() + b.V.rows(), 3);
  m.V << a.V, b.V;
  m.F.resize(a.F.rows() + b.F.rows(), 3);
  m.F << a.F, (b.F.array() + int(a.V.rows())).matrix();
  return m;
}

Mesh withoutFaces(const Mesh& m, const std::vector<int>& drop) {
  Mesh out = m;
  out.F.resize(m.F.rows() - Eigen::Index(drop.size()), 3);
  Eigen::Index row = 0;
  for (Eigen::Index f = 0; f < m.F.rows(); ++f)
    if (std::find(drop.begin(), drop.end(), int(f)) == drop.end()) out.F.row(row++) = m.F.row(f);
  return out;
}

Mesh withExtraFaces(const Mesh& m, const std::vector<Eigen::RowVector3i>& extra) {
  Mesh out = m;
  out.F.conservativeResize(m.F.rows() + Eigen::Index(extra.size()), 3);
  for (size_t i = 0; i < extra.size(); ++i) out.F.row(m.F.rows() + Eigen::Index(i)) = extra[i];
  return out;
}

/// Expects repairMesh to refuse with a message naming the source and containing each fragment.
void expectRefused(const Mesh& m, const RepairOptions& options,
                   std::initializer_list<std::string> fragments) {
  try {
    repairMesh(m, options, "scan_42.stl");
    ADD_FAILURE() << "repairMesh accepted the mesh";
  } catch (const Error& e) {
    const std::string message = e.what();
    EXPECT_EQ(message.rfind("scan_42.stl", 0), 0u) << message;
    for (const auto& fragment : fragments) EXPECT_NE(message.find(fragment), std::string::npos) << message;
  }
}

bool mentions(const MeshReport& report, const std::string& fragment) {
  return std::any_of(report.repairs.begin(), report.repairs.end(),
                     [&](const std::string& line) { return line.find(fragment) != std::string::npos; });
}

std::string joined(const MeshReport& report) {
  std::string all;
  for (const auto& line : report.repairs) all += line + "\n";
  return all;
}

void expectClean(const MeshReport& r) {
  EXPECT_TRUE(r.closed);
  EXPECT_TRUE(r.manifold);
  EXPECT_TRUE(r.outward_oriented);
  EXPECT_EQ(r.self_intersecting_pairs, 0);
  EXPECT_EQ(r.degenerate_faces, 0);
  EXPECT_EQ(r.duplicate_faces, 0);
  EXPECT_EQ(r.components, 1);
  EXPECT_EQ(r.border_edges, 0);
  EXPECT_EQ(r.non_manifold_edges, 0);
  EXPECT_EQ(r.non_manifold_vertices, 0);
  EXPECT_EQ(r.inconsistent_edges, 0);
  EXPECT_GT(r.volume, 0.0);
}

// Volume of an icosphere: sum of its tetrahedra from the centre (independent of the library).
double polyhedronVolume(const Mesh& m) {
  double sum = 0;
  for (Eigen::Index f = 0; f < m.F.rows(); ++f)
    sum += m.V.row(m.F(f, 0)).dot(m.V.row(m.F(f, 1)).cross(m.V.row(m.F(f, 2))));
  return sum / 6.0;
}

}  // namespace

// ---------------------------------------------------------------------------------------------------
// Checks

TEST(MeshCheck, CleanSolidsReportExactValues) {
  const MeshReport cube = checkMesh(box({-1, -1, -1}, {1, 1, 1}));
  expectClean(cube);
  EXPECT_EQ(cube.vertices, 8);
  EXPECT_EQ(cube.faces, 12);
  EXPECT_DOUBLE_EQ(cube.volume, 8.0);
  EXPECT_DOUBLE_EQ(cube.area, 24.0);
  const MeshReport octa = checkMesh(octahedron(1.0));
  expectClean(octa);
  EXPECT_DOUBLE_EQ(octa.volume, 4.0 / 3.0);
  EXPECT_DOUBLE_EQ(octa.area, 8 * std::sqrt(3.0) / 2.0);
  const Mesh sphere = icosphere(3, 1.0);
  const MeshReport s = checkMesh(sphere);
  expectClean(s);
  EXPECT_NEAR(s.volume, polyhedronVolume(sphere), 1e-13);
  EXPECT_NEAR(s.volume, 4.0 / 3.0 * kPi, 0.01 * 4.0 / 3.0 * kPi);  // inscribed polyhedron, slightly smaller
  EXPECT_LT(s.volume, 4.0 / 3.0 * kPi);
}

TEST(MeshCheck, SelfIntersectionsFollowCgalsRule) {
  // Two separate triangles crossing each other: one pair.
  const Mesh crossing = makeMesh({{0, 0, 0}, {2, 0, 0}, {0, 2, 0}, {0.5, 0.5, -1}, {0.5, 0.5, 1}, {3, 3, 0}},
                                 {{0, 1, 2}, {3, 4, 5}});
  EXPECT_EQ(checkMesh(crossing).self_intersecting_pairs, 1);
  // Sharing an edge, folded flat onto each other (coplanar, same side): one pair.
  const Mesh folded = makeMesh({{0, 0, 0}, {1, 0, 0}, {0.2, 1, 0}, {0.6, 0.5, 0}}, {{0, 1, 2}, {1, 0, 3}});
  EXPECT_EQ(checkMesh(folded).self_intersecting_pairs, 1);
  // Sharing an edge, coplanar but on opposite sides (a flat quad): none.
  const Mesh flat = makeMesh({{0, 0, 0}, {1, 0, 0}, {0.2, 1, 0}, {0.6, -0.5, 0}}, {{0, 1, 2}, {1, 0, 3}});
  EXPECT_EQ(checkMesh(flat).self_intersecting_pairs, 0);
  // Sharing an edge at an angle: none.
  const Mesh hinge = makeMesh({{0, 0, 0}, {1, 0, 0}, {0.2, 1, 0}, {0.6, 0.5, 0.3}}, {{0, 1, 2}, {1, 0, 3}});
  EXPECT_EQ(checkMesh(hinge).self_intersecting_pairs, 0);
  // Sharing one vertex, the other's far edge pierces the first: one pair.
  const Mesh pierced =
      makeMesh({{0, 0, 0}, {2, 0, 0}, {0, 2, 0}, {0.5, 0.5, -1}, {0.5, 0.5, 1}}, {{0, 1, 2}, {0, 3, 4}});
  EXPECT_EQ(checkMesh(pierced).self_intersecting_pairs, 1);
  // Sharing one vertex, apart otherwise: none.
  const Mesh fan =
      makeMesh({{0, 0, 0}, {2, 0, 0}, {0, 2, 0}, {-1, 0, 1}, {0, -1, 1}}, {{0, 1, 2}, {0, 3, 4}});
  EXPECT_EQ(checkMesh(fan).self_intersecting_pairs, 0);
}

TEST(MeshCheck, OpenFlippedDuplicateAndDegenerateAreReported) {
  const Mesh sphere = icosphere(2, 1.0);
  const MeshReport open = checkMesh(withoutFaces(sphere, {0, 3}));
  EXPECT_FALSE(open.closed);
  EXPECT_FALSE(open.outward_oriented);
  EXPECT_EQ(open.border_edges, 4);  // two adjacent triangles removed leave a 4-edge hole
  Mesh flipped = sphere;
  for (Eigen::Index f = 0; f < 5; ++f) std::swap(flipped.F(f, 1), flipped.F(f, 2));
  const MeshReport r = checkMesh(flipped);
  EXPECT_TRUE(r.closed);
  EXPECT_GT(r.inconsistent_edges, 0);
  EXPECT_FALSE(r.outward_oriented);
  Mesh inside_out = sphere;
  inside_out.F.col(1).swap(inside_out.F.col(2));
  const MeshReport inv = checkMesh(inside_out);
  EXPECT_EQ(inv.inconsistent_edges, 0);
  EXPECT_FALSE(inv.outward_oriented);
  EXPECT_NEAR(inv.volume, -polyhedronVolume(sphere), 1e-13);
  const MeshReport dup =
      checkMesh(withExtraFaces(sphere, {sphere.F.row(3), {sphere.F(7, 0), sphere.F(7, 2), sphere.F(7, 1)}}));
  EXPECT_EQ(dup.duplicate_faces, 2);
  EXPECT_EQ(dup.non_manifold_edges, 6);
  EXPECT_FALSE(dup.manifold);
  const MeshReport degenerate = checkMesh(withExtraFaces(sphere, {{4, 4, 9}}));
  EXPECT_EQ(degenerate.degenerate_faces, 1);
  // Two boxes touching at one corner: two components and a pinched (non-manifold) vertex.
  Mesh bowtie = combine(box({0, 0, 0}, {1, 1, 1}), box({1, 1, 1}, {2, 2, 2}));
  EXPECT_EQ(clumpkit::clump::weldIdenticalVertices(bowtie), 1);
  const MeshReport pinched = checkMesh(bowtie);
  EXPECT_EQ(pinched.non_manifold_vertices, 1);
  EXPECT_EQ(pinched.non_manifold_edges, 0);
  EXPECT_EQ(pinched.components, 2);
  EXPECT_FALSE(pinched.manifold);
  EXPECT_TRUE(pinched.closed);
  const MeshReport two = checkMesh(combine(sphere, box({5, 5, 5}, {6, 6, 6})));
  EXPECT_EQ(two.components, 2);
  EXPECT_TRUE(two.outward_oriented);
}

// ---------------------------------------------------------------------------------------------------
// The real scans

TEST(MeshCheck, SharedMeshesAreCleanAndPassRepairUntouched) {
  for (const char* file : {"stone_AAA.ply", "stone_E22.ply", "stone_E34.ply", "stone_073ac15d.ply",
                           "regolith_particle_1.obj", "regolith_particle_2.obj", "regolith_particle_3.obj"}) {
    SCOPED_TRACE(file);
    CLUMPKIT_REQUIRE_SHARED_MESH(file);
    const Mesh m = loadMesh((clumpkit::test::sharedMeshes() / file).string());
    const MeshReport r = checkMesh(m);
    expectClean(r);
    EXPECT_EQ(r.isolated_vertices, 0);
    // Genus 0: V - E + F = 2 with E = 3F/2.
    EXPECT_EQ(r.vertices - 3 * r.faces / 2 + r.faces, 2);
    MeshReport after;
    const Mesh repaired = repairMesh(m, RepairOptions{}, file, &after);
    EXPECT_TRUE(after.repairs.empty()) << joined(after);
    EXPECT_TRUE(repaired.V == m.V);
    EXPECT_TRUE(repaired.F == m.F);
    EXPECT_EQ(after.volume, r.volume);
  }
}

TEST(MeshCheck, E22ReadAsFloat32ReproducesTheReadmeTrap) {
  CLUMPKIT_REQUIRE_SHARED_MESH("stone_E22.ply");
  const Mesh m = loadMesh((clumpkit::test::sharedMeshes() / "stone_E22.ply").string());
  const MeshReport exact = checkMesh(m);
  EXPECT_EQ(exact.degenerate_faces, 0);
  EXPECT_EQ(exact.self_intersecting_pairs, 0);
  EXPECT_NEAR(exact.volume, 1.09931093e-3, 2e-8 * 1.09931093e-3);
  EXPECT_NEAR(exact.area, 6.49308e-2, 1e-6);
  // What a float build of assimp sees: 19 vertex pairs collapse, 38 faces degenerate, 213 pairs of faces
  // self-intersect; after welding 4 pairs remain (README, "stone_E22.ply"). CGAL's 213 lists each
  // degenerate face once as a pair (f, f) before the real pairs: 213 = 38 + 175.
  Mesh as_float = m;
  as_float.V = m.V.cast<float>().cast<double>();
  const MeshReport unwelded = checkMesh(as_float);
  EXPECT_EQ(unwelded.degenerate_faces, 38);
  EXPECT_EQ(unwelded.self_intersecting_pairs + unwelded.degenerate_faces, 213);
  const int merged = clumpkit::clump::weldIdenticalVertices(as_float);
  EXPECT_EQ(merged, 19);
  const MeshReport welded = checkMesh(as_float);
  EXPECT_EQ(welded.vertices, 6267 - 19);
  EXPECT_EQ(welded.self_intersecting_pairs, 4);
}

// ---------------------------------------------------------------------------------------------------
// Repairs

TEST(MeshRepair, FlippedFacesAndInsideOutMeshesAreReoriented) {
  const Mesh sphere = icosphere(2, 1.0, {3, -2, 7});
  Mesh flipped = sphere;
  for (Eigen::Index f = 0; f < flipped.F.rows(); f += 3) std::swap(flipped.F(f, 1), flipped.F(f, 2));
  MeshReport report;
  const Mesh fixed = repairMesh(flipped, RepairOptions{}, "flipped.obj", &report);
  EXPECT_TRUE(fixed.F == sphere.F);
  EXPECT_TRUE(fixed.V == sphere.V);
  expectClean(report);
  ASSERT_EQ(report.repairs.size(), 1u) << joined(report);
  EXPECT_TRUE(mentions(report, "flipped 107 of 320 faces so that all face outward")) << joined(report);
  // The same with face 0 left alone (the consistent pass keeps face 0, so no final reversal is needed).
  Mesh flipped_later = sphere;
  for (Eigen::Index f = 1; f < flipped_later.F.rows(); f += 3)
    std::swap(flipped_later.F(f, 1), flipped_later.F(f, 2));
  EXPECT_TRUE(repairMesh(flipped_later, RepairOptions{}, "flipped.obj", &report).F == sphere.F);
  EXPECT_TRUE(mentions(report, "flipped 107 of 320 faces so that all face outward")) << joined(report);

  Mesh inside_out = sphere;
  inside_out.F.col(1).swap(inside_out.F.col(2));
  const Mesh outward = repairMesh(inside_out, RepairOptions{}, "inside_out.obj", &report);
  EXPECT_TRUE(outward.F == sphere.F);
  ASSERT_EQ(report.repairs.size(), 1u);
  EXPECT_TRUE(mentions(report, "reversed all 320 faces: the surface faced inward")) << joined(report);
}

TEST(MeshRepair, DuplicateAndDegenerateFacesAreRemoved) {
  const Mesh sphere = icosphere(2, 1.0);
  const Mesh dirty = withExtraFaces(
      sphere, {sphere.F.row(3), {sphere.F(7, 0), sphere.F(7, 2), sphere.F(7, 1)}, {4, 4, 9}, {9, 2, 2}});
  MeshReport report;
  const Mesh fixed = repairMesh(dirty, RepairOptions{}, "dirty.ply", &report);
  EXPECT_TRUE(fixed.F == sphere.F);
  expectClean(report);
  EXPECT_TRUE(mentions(report, "removed 2 duplicate faces"));
  EXPECT_TRUE(mentions(report, "removed 2 degenerate faces with a repeated vertex"));
}

TEST(MeshRepair, ZeroAreaFaceWithDistinctVerticesIsRemoved) {
  // A box whose edge (0,1) is split by its midpoint on one side only; the zero-area triangle (1, 0, m)
  // closes the slit, so the mesh is closed and manifold but has a degenerate face.
  Mesh m = box({0, 0, 0}, {2, 2, 2});
  m.V.conservativeResize(9, 3);
  m.V.row(8) = Eigen::RowVector3d(1, 0, 0);  // midpoint of vertices 0 and 1
  // Face {0, 1, 4} uses the edge 0 -> 1; face {0, 2, 1} runs it 1 -> 0. Split the latter.
  for (Eigen::Index f = 0; f < m.F.rows(); ++f)
    if (m.F.row(f) == Eigen::RowVector3i(0, 2, 1)) m.F.row(f) = Eigen::RowVector3i(0, 2, 8);
  m = withExtraFaces(m, {{8, 2, 1}, {1, 0, 8}});
  const MeshReport before = checkMesh(m);
  EXPECT_TRUE(before.closed);
  EXPECT_TRUE(before.manifold);
  EXPECT_EQ(before.degenerate_faces, 1);
  MeshReport report;
  const Mesh fixed = repairMesh(m, RepairOptions{}, "sliver.stl", &report);
  expectClean(report);
  EXPECT_DOUBLE_EQ(report.volume, 8.0);
  EXPECT_TRUE(mentions(report, "zero-area face"));
  // Kept vertices keep their exact coordinates.
  for (Eigen::Index v = 0; v < fixed.V.rows(); ++v) {
    bool found = false;
    for (Eigen::Index w = 0; w < m.V.rows(); ++w) found = found || fixed.V.row(v) == m.V.row(w);
    EXPECT_TRUE(found) << "vertex " << v;
  }
}

TEST(MeshRepair, SmallHolesAreFilledLargeOnesRefused) {
  const Mesh sphere = icosphere(3, 1.0, {10, 20, 30});
  // One triangle missing: filled with that very triangle, so the volume is the original's.
  MeshReport report;
  const Mesh filled = repairMesh(withoutFaces(sphere, {17}), RepairOptions{}, "holey.ply", &report);
  expectClean(report);
  EXPECT_EQ(filled.F.rows(), sphere.F.rows());
  EXPECT_NEAR(report.volume, checkMesh(sphere).volume, 1e-12);
  EXPECT_TRUE(mentions(report, "filled a hole of 3 border edges with 1 face")) << joined(report);

  // The upper cap gone (a tenth of the surface): refused without the wrap, naming the source and the problem.
  auto without_cap = [&](double z_cut) {
    std::vector<int> cap;
    for (Eigen::Index f = 0; f < sphere.F.rows(); ++f) {
      const double z =
          (sphere.V(sphere.F(f, 0), 2) + sphere.V(sphere.F(f, 1), 2) + sphere.V(sphere.F(f, 2), 2)) / 3;
      if (z > 30 + z_cut) cap.push_back(int(f));
    }
    return withoutFaces(sphere, cap);
  };
  const Mesh open = without_cap(0.8);
  expectRefused(open, RepairOptions{}, {"cannot repair", "open mesh", "hole", "surface area", "--wrap"});

  // With the wrap: the first alpha slips through the hole and wraps the bowl from both sides; the
  // retries double alpha until the wrap spans the hole and encloses the ball.
  RepairOptions wrap;
  wrap.wrap = true;
  wrap.wrap_alpha_fraction = 0.05;
  wrap.wrap_offset_fraction = 0.005;
  const Mesh wrapped = repairMesh(open, wrap, "scan_42.stl", &report);
  expectClean(report);
  EXPECT_TRUE(mentions(report, "safe repairs were not enough")) << joined(report);
  EXPECT_TRUE(mentions(report, "from both sides")) << joined(report);
  EXPECT_TRUE(mentions(report, "rebuilt the surface with an alpha wrap")) << joined(report);
  const double full = checkMesh(sphere).volume;
  EXPECT_GT(report.volume, 0.9 * full);
  EXPECT_LT(report.volume, 1.1 * full);
  EXPECT_EQ(checkMesh(wrapped).volume, report.volume);

  // A hole wider than the largest alpha allowed is refused even with the wrap.
  wrap.wrap_max_alpha_fraction = 0.1;
  expectRefused(without_cap(0.0), wrap, {"after the alpha wrap", "both sides", "too wide"});
}

TEST(MeshRepair, StrayComponentsAreDroppedBigOnesRefused) {
  const Mesh sphere = icosphere(2, 1.0);
  const Mesh chip = box({3, 3, 3}, {3.1, 3.2, 3.1});
  MeshReport report;
  const Mesh kept = repairMesh(combine(sphere, chip), RepairOptions{}, "two.ply", &report);
  EXPECT_TRUE(kept.V == sphere.V);
  EXPECT_TRUE(kept.F == sphere.F);
  expectClean(report);
  EXPECT_TRUE(mentions(report, "dropped a stray component of 12 faces"));
  EXPECT_TRUE(mentions(report, "removed 8 unreferenced vertices"));
  // The chip first: the sphere is still the one kept.
  const Mesh kept2 = repairMesh(combine(chip, sphere), RepairOptions{}, "two.ply", &report);
  EXPECT_NEAR(checkMesh(kept2).volume, checkMesh(sphere).volume, 1e-14);
  // Two comparable stones are two particles, not a stone and a stray.
  const Mesh pair = combine(sphere, icosphere(2, 0.9, {5, 0, 0}));
  expectRefused(pair, RepairOptions{}, {"2 separate components", "more than one particle"});
  RepairOptions wrap;  // a wrap cannot make two particles one: refused the same way, not wrapped
  wrap.wrap = true;
  expectRefused(pair, wrap, {"2 separate components", "more than one particle"});
}

TEST(MeshRepair, NonManifoldEdgeRefusedWithoutWrapAndWrappedWithIt) {
  // Two unit boxes sharing one edge (the vertices (1,1,0) and (1,1,1)).
  const Mesh a = box({0, 0, 0}, {1, 1, 1});
  Mesh both = combine(a, box({1, 1, 0}, {2, 2, 1}));
  clumpkit::clump::weldIdenticalVertices(both);
  const MeshReport r = checkMesh(both);
  EXPECT_EQ(r.non_manifold_edges, 1);
  EXPECT_FALSE(r.manifold);
  EXPECT_EQ(r.components, 1);
  expectRefused(both, RepairOptions{}, {"non-manifold edge", "--wrap"});
  RepairOptions wrap;
  wrap.wrap = true;
  MeshReport report;
  repairMesh(both, wrap, "scan_42.stl", &report);
  expectClean(report);
  EXPECT_GT(report.volume, 2.0);  // the wrap lies outside the input
  EXPECT_LT(report.volume, 2.3);
}

TEST(MeshRepair, SelfIntersectionRefusedWithoutWrap) {
  // An octahedron whose top apex is pushed down and sideways, so the top faces cut through the bottom ones.
  Mesh m = octahedron(1.0);
  m.V.row(4) = Eigen::RowVector3d(0.9, 0.9, -1.5);
  const MeshReport r = checkMesh(m);
  EXPECT_TRUE(r.closed);
  EXPECT_GT(r.self_intersecting_pairs, 0);
  expectRefused(m, RepairOptions{}, {"self-intersecting", "--wrap"});
  RepairOptions wrap;
  wrap.wrap = true;
  MeshReport report;
  repairMesh(m, wrap, "scan_42.stl", &report);
  expectClean(report);
}

TEST(MeshRepair, ZeroVolumeAndEmptyInputAreRefused) {
  // A flat square as a closed two-sided sheet (the two sides triangulated differently).
  const Mesh sheet =
      makeMesh({{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}}, {{0, 1, 2}, {0, 2, 3}, {1, 0, 3}, {1, 3, 2}});
  const MeshReport r = checkMesh(sheet);
  EXPECT_TRUE(r.closed);
  EXPECT_EQ(r.volume, 0.0);
  expectRefused(sheet, RepairOptions{}, {"zero volume", "encloses nothing"});
  RepairOptions wrap;
  wrap.wrap = true;
  expectRefused(sheet, wrap, {"zero volume"});  // a wrap would only make a slab of the offset's thickness
  // A square and its reverse: closed, but duplicate faces and no volume.
  const Mesh square_twice =
      makeMesh({{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}}, {{0, 1, 2}, {0, 2, 3}, {0, 2, 1}, {0, 3, 2}});
  expectRefused(square_twice, RepairOptions{}, {"zero volume"});
  expectRefused(makeMesh({{0, 0, 0}}, {}), RepairOptions{}, {"no faces"});
  Mesh nan = octahedron(1.0);
  nan.V(2, 1) = std::nan("");
  expectRefused(nan, RepairOptions{}, {"NaN"});
}

TEST(MeshRepair, RepairIsDeterministic) {
  Mesh m = combine(icosphere(2, 1.0), box({3, 3, 3}, {3.1, 3.1, 3.1}));
  for (Eigen::Index f = 0; f < m.F.rows(); f += 4) std::swap(m.F(f, 1), m.F(f, 2));
  m = withoutFaces(m, {11});
  MeshReport first, second;
  const Mesh a = repairMesh(m, RepairOptions{}, "d.ply", &first);
  const Mesh b = repairMesh(m, RepairOptions{}, "d.ply", &second);
  EXPECT_TRUE(a.V == b.V);
  EXPECT_TRUE(a.F == b.F);
  EXPECT_EQ(first.repairs, second.repairs);
  expectClean(first);
}
