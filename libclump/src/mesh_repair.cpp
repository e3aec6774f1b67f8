// SPDX-License-Identifier: GPL-3.0-or-later
// Checking and repairing scanned meshes. The combinatorial checks (edges, fans, components, orientation)
// are done here on the indexed triangles, so they also work on non-manifold soups CGAL's Surface_mesh
// cannot hold; CGAL supplies exact predicates (degeneracy, self-intersection), hole filling and the
// alpha wrap. All geometry runs on coordinates shifted to the vertex mean (see cgal_mesh.hpp).
#include "clumpkit/clump/mesh_check.hpp"

#include "cgal_mesh.hpp"

#include <CGAL/Polygon_mesh_processing/repair_degeneracies.h>
#include <CGAL/Polygon_mesh_processing/triangulate_hole.h>
#include <CGAL/box_intersection_d.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <sstream>
#include <string>
#include <vector>

namespace clumpkit::clump {
namespace {

namespace PMP = CGAL::Polygon_mesh_processing;
using detail::Point3;
using Triangle = std::array<int, 3>;
using Faces = std::vector<Triangle>;

Faces facesOf(const Mesh& mesh) {
  Faces faces(size_t(mesh.F.rows()));
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f)
    faces[size_t(f)] = {mesh.F(f, 0), mesh.F(f, 1), mesh.F(f, 2)};
  return faces;
}

Mesh meshOf(const Eigen::MatrixX3d& V, const Faces& faces, const std::string& units) {
  Mesh mesh;
  mesh.V = V;
  mesh.units = units;
  mesh.F.resize(Eigen::Index(faces.size()), 3);
  for (size_t f = 0; f < faces.size(); ++f)
    for (int k = 0; k < 3; ++k) mesh.F(Eigen::Index(f), k) = faces[f][size_t(k)];
  return mesh;
}

std::string format(double value) {
  std::ostringstream out;
  out.precision(4);
  out << value;
  return out.str();
}

std::string plural(size_t n, const std::string& word, const std::string& words = "") {
  return std::to_string(n) + " " + (n == 1 ? word : words.empty() ? word + "s" : words);
}

bool repeatsVertex(const Triangle& t) { return t[0] == t[1] || t[1] == t[2] || t[0] == t[2]; }

class UnionFind {
 public:
  explicit UnionFind(size_t n) : parent_(n) { std::iota(parent_.begin(), parent_.end(), 0); }
  int find(int i) {
    while (parent_[size_t(i)] != i) {
      parent_[size_t(i)] = parent_[size_t(parent_[size_t(i)])];
      i = parent_[size_t(i)];
    }
    return i;
  }
  void unite(int a, int b) {
    a = find(a);
    b = find(b);
    if (a != b) parent_[size_t(std::max(a, b))] = std::min(a, b);  // smallest index as root: deterministic
  }

 private:
  std::vector<int> parent_;
};

// ---------------------------------------------------------------------------------------------------
// Combinatorics

struct Topology {
  int border_edges = 0, non_manifold_edges = 0, inconsistent_edges = 0, non_manifold_vertices = 0;
  int components = 0, isolated_vertices = 0;
  std::vector<int> component;                 // per face (dense ids in order of first face), -1 if skipped
  std::vector<int> component_border_edges;    // per component
  std::vector<int> corner_fan;                // per corner 3f+k: fan root, -1 if skipped
  std::vector<std::array<int, 3>> neighbour;  // per face and edge k (corner k to k+1): the other face of a
                                              // two-face edge, else -1
  std::vector<std::array<bool, 3>> same_direction;  // ... and whether it runs the edge the same way
};

/// Faces with a repeated vertex are left out (they are degenerate and carry no surface).
Topology analyse(const Faces& faces, int vertex_count) {
  struct Use {
    std::uint64_t key;
    int face, k;
  };
  Topology topo;
  const size_t nf = faces.size();
  std::vector<char> skip(nf, 0);
  std::vector<Use> uses;
  uses.reserve(3 * nf);
  for (size_t f = 0; f < nf; ++f) {
    if (repeatsVertex(faces[f])) {
      skip[f] = 1;
      continue;
    }
    for (int k = 0; k < 3; ++k) {
      const auto a = std::uint64_t(faces[f][size_t(k)]), b = std::uint64_t(faces[f][size_t((k + 1) % 3)]);
      uses.push_back({std::min(a, b) << 32 | std::max(a, b), int(f), k});
    }
  }
  std::sort(uses.begin(), uses.end(), [](const Use& x, const Use& y) {
    return x.key != y.key ? x.key < y.key : (x.face != y.face ? x.face < y.face : x.k < y.k);
  });
  topo.neighbour.assign(nf, {-1, -1, -1});
  topo.same_direction.assign(nf, {false, false, false});
  UnionFind face_sets(nf), corner_sets(3 * nf);
  std::vector<int> group_border(uses.size(), 0);
  for (size_t i = 0; i < uses.size();) {
    size_t j = i;
    while (j < uses.size() && uses[j].key == uses[i].key) ++j;
    const size_t n = j - i;
    const int low = int(uses[i].key >> 32);
    if (n == 1) ++topo.border_edges, group_border[i] = 1;
    if (n > 2) ++topo.non_manifold_edges;
    if (n == 2) {
      const Use &a = uses[i], &b = uses[i + 1];
      const bool same = faces[size_t(a.face)][size_t(a.k)] == faces[size_t(b.face)][size_t(b.k)];
      if (same) ++topo.inconsistent_edges;
      topo.neighbour[size_t(a.face)][size_t(a.k)] = b.face;
      topo.neighbour[size_t(b.face)][size_t(b.k)] = a.face;
      topo.same_direction[size_t(a.face)][size_t(a.k)] = same;
      topo.same_direction[size_t(b.face)][size_t(b.k)] = same;
    }
    // Faces across an edge belong to one component; their corners at each end of it to one fan.
    for (size_t u = i; u < j; ++u) {
      face_sets.unite(uses[i].face, uses[u].face);
      auto cornerOf = [&](const Use& use, int vertex) {
        const int c0 = use.k, c1 = (use.k + 1) % 3;
        return 3 * use.face + (faces[size_t(use.face)][size_t(c0)] == vertex ? c0 : c1);
      };
      const int high = int(uses[i].key & 0xffffffffu);
      corner_sets.unite(cornerOf(uses[i], low), cornerOf(uses[u], low));
      corner_sets.unite(cornerOf(uses[i], high), cornerOf(uses[u], high));
    }
    i = j;
  }
  // Components, numbered in order of their first face.
  topo.component.assign(nf, -1);
  std::vector<int> dense(nf, -1);
  for (size_t f = 0; f < nf; ++f) {
    if (skip[f]) continue;
    const int root = face_sets.find(int(f));
    if (dense[size_t(root)] < 0) dense[size_t(root)] = topo.components++;
    topo.component[f] = dense[size_t(root)];
  }
  topo.component_border_edges.assign(size_t(topo.components), 0);
  for (size_t i = 0; i < uses.size(); ++i)
    if (group_border[i]) ++topo.component_border_edges[size_t(topo.component[size_t(uses[i].face)])];
  // Fans around each vertex: more than one means the surface is pinched there.
  topo.corner_fan.assign(3 * nf, -1);
  std::vector<std::pair<int, int>> vertex_fan;
  vertex_fan.reserve(3 * nf);
  std::vector<char> used(size_t(std::max(vertex_count, 0)), 0);
  for (size_t f = 0; f < nf; ++f) {
    for (int k = 0; k < 3; ++k) {
      const int v = faces[f][size_t(k)];
      if (v >= 0 && v < vertex_count) used[size_t(v)] = 1;
      if (skip[f]) continue;
      const int root = corner_sets.find(int(3 * f) + k);
      topo.corner_fan[3 * f + size_t(k)] = root;
      vertex_fan.emplace_back(v, root);
    }
  }
  std::sort(vertex_fan.begin(), vertex_fan.end());
  vertex_fan.erase(std::unique(vertex_fan.begin(), vertex_fan.end()), vertex_fan.end());
  for (size_t i = 1; i < vertex_fan.size(); ++i)
    if (vertex_fan[i].first == vertex_fan[i - 1].first &&
        (i < 2 || vertex_fan[i - 2].first != vertex_fan[i].first))
      ++topo.non_manifold_vertices;
  topo.isolated_vertices = int(std::count(used.begin(), used.end(), 0));
  return topo;
}

// ---------------------------------------------------------------------------------------------------
// Geometry (shifted frame)

std::vector<Point3> shiftedPoints(const Eigen::MatrixX3d& V, const Eigen::RowVector3d& origin) {
  std::vector<Point3> points;
  points.reserve(size_t(V.rows()));
  for (Eigen::Index v = 0; v < V.rows(); ++v) points.push_back(detail::shiftedPoint(V, v, origin));
  return points;
}

double signedVolumeOf(const std::vector<Point3>& p, const Triangle& t) {
  const Point3 &a = p[size_t(t[0])], &b = p[size_t(t[1])], &c = p[size_t(t[2])];
  return (a.x() * (b.y() * c.z() - b.z() * c.y()) - a.y() * (b.x() * c.z() - b.z() * c.x()) +
          a.z() * (b.x() * c.y() - b.y() * c.x())) /
         6.0;
}

double areaOf(const std::vector<Point3>& p, const Triangle& t) {
  const auto n = CGAL::cross_product(p[size_t(t[1])] - p[size_t(t[0])], p[size_t(t[2])] - p[size_t(t[0])]);
  return 0.5 * std::sqrt(n.squared_length());
}

bool isDegenerate(const std::vector<Point3>& p, const Triangle& t) {
  return repeatsVertex(t) || CGAL::collinear(p[size_t(t[0])], p[size_t(t[1])], p[size_t(t[2])]);
}

/// CGAL's rule (PMP::self_intersections): faces intersect unless they only share a vertex or an edge.
bool facesIntersect(const std::vector<Point3>& p, const Triangle& f, const Triangle& g) {
  int shared = 0, fi = -1, gj = -1;
  int f_shared[3] = {0, 0, 0}, g_shared[3] = {0, 0, 0};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      if (f[size_t(i)] == g[size_t(j)]) ++shared, f_shared[i] = 1, g_shared[j] = 1, fi = i, gj = j;
  const auto P = [&](int v) -> const Point3& { return p[size_t(v)]; };
  if (shared >= 3) return true;  // the same triangle twice
  if (shared == 2) {
    // Across a shared edge they overlap only if coplanar with the third corners on the same side.
    int u = -1, w = -1, pf = -1, qg = -1;
    for (int i = 0; i < 3; ++i) {
      if (!f_shared[i])
        pf = f[size_t(i)];
      else
        (u < 0 ? u : w) = f[size_t(i)];
      if (!g_shared[i]) qg = g[size_t(i)];
    }
    return CGAL::coplanar(P(u), P(w), P(pf), P(qg)) &&
           CGAL::coplanar_orientation(P(u), P(w), P(pf), P(qg)) == CGAL::POSITIVE;
  }
  const detail::Kernel::Triangle_3 tf(P(f[0]), P(f[1]), P(f[2])), tg(P(g[0]), P(g[1]), P(g[2]));
  if (shared == 1) {
    const detail::Kernel::Segment_3 sf(P(f[size_t((fi + 1) % 3)]), P(f[size_t((fi + 2) % 3)]));
    const detail::Kernel::Segment_3 sg(P(g[size_t((gj + 1) % 3)]), P(g[size_t((gj + 2) % 3)]));
    return CGAL::do_intersect(tf, sg) || CGAL::do_intersect(tg, sf);
  }
  return CGAL::do_intersect(tf, tg);
}

int countSelfIntersections(const std::vector<Point3>& p, const Faces& faces,
                           const std::vector<char>& degenerate) {
  using Box = CGAL::Box_intersection_d::Box_with_info_d<double, 3, int>;
  std::vector<Box> boxes;
  boxes.reserve(faces.size());
  for (size_t f = 0; f < faces.size(); ++f)
    if (!degenerate[f])
      boxes.emplace_back(
          p[size_t(faces[f][0])].bbox() + p[size_t(faces[f][1])].bbox() + p[size_t(faces[f][2])].bbox(),
          int(f));
  int count = 0;
  auto callback = [&](const Box& a, const Box& b) {
    if (facesIntersect(p, faces[size_t(a.info())], faces[size_t(b.info())])) ++count;
  };
  CGAL::box_self_intersection_d(boxes.begin(), boxes.end(), callback);
  return count;
}

double boundingDiagonal(const Eigen::MatrixX3d& V) {
  if (V.rows() == 0) return 0.0;
  return (V.colwise().maxCoeff() - V.colwise().minCoeff()).norm();
}

// ---------------------------------------------------------------------------------------------------
// Repair steps

/// A refusal the alpha wrap cannot help with (several particles, no volume): no point in wrapping.
struct NotWrappable : Error {
  using Error::Error;
};

struct Refusal {
  std::string source;
  [[noreturn]] void operator()(const std::string& problem, bool wrap_helps) const {
    const std::string message = source + ": cannot repair: " + problem;
    if (!wrap_helps) throw NotWrappable(message);
    throw Error(message + " (the alpha wrap, --wrap, can rebuild the surface)");
  }
};

void validate(const Mesh& mesh, const std::string& source) {
  if (mesh.F.rows() == 0) throw Error(source + ": mesh has no faces");
  if (!mesh.V.allFinite()) throw Error(source + ": mesh has NaN or infinite coordinates");
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f)
    for (int k = 0; k < 3; ++k)
      if (mesh.F(f, k) < 0 || mesh.F(f, k) >= mesh.V.rows())
        throw Error(source + ": face " + std::to_string(f) + " refers to vertex " +
                    std::to_string(mesh.F(f, k)) + ", out of range");
}

/// Keeps only the referenced vertices, in their original order.
int dropUnreferencedVertices(Eigen::MatrixX3d& V, Faces& faces) {
  std::vector<int> remap(size_t(V.rows()), -1);
  for (const auto& t : faces)
    for (const int v : t) remap[size_t(v)] = 0;
  int kept = 0;
  for (auto& r : remap)
    if (r == 0) r = kept++;
  const int removed = int(V.rows()) - kept;
  if (removed == 0) return 0;
  Eigen::MatrixX3d compact(kept, 3);
  for (Eigen::Index v = 0; v < V.rows(); ++v)
    if (remap[size_t(v)] >= 0) compact.row(remap[size_t(v)]) = V.row(v);
  V = std::move(compact);
  for (auto& t : faces)
    for (int& v : t) v = remap[size_t(v)];
  return removed;
}

/// Makes neighbouring faces agree in orientation, component by component (breadth first from each
/// component's first face). Returns the number of faces flipped, or -1 if a component is non-orientable.
int orientConsistently(Faces& faces, const Topology& topo) {
  const size_t nf = faces.size();
  std::vector<int> state(nf, -1);  // -1 unvisited, 0 keep, 1 flip
  std::vector<size_t> queue;
  int flipped = 0;
  for (size_t seed = 0; seed < nf; ++seed) {
    if (state[seed] >= 0 || topo.component[seed] < 0) continue;
    state[seed] = 0;
    queue.assign(1, seed);
    for (size_t q = 0; q < queue.size(); ++q) {
      const size_t f = queue[q];
      for (int k = 0; k < 3; ++k) {
        const int g = topo.neighbour[f][size_t(k)];
        if (g < 0) continue;
        const int want = state[f] ^ int(topo.same_direction[f][size_t(k)]);
        if (state[size_t(g)] < 0) {
          state[size_t(g)] = want;
          queue.push_back(size_t(g));
        } else if (state[size_t(g)] != want) {
          return -1;
        }
      }
    }
  }
  for (size_t f = 0; f < nf; ++f)
    if (state[f] == 1) std::swap(faces[f][1], faces[f][2]), ++flipped;
  return flipped;
}

/// Gives each extra fan at a pinched vertex its own copy of the vertex. Returns the copies made.
int splitNonManifoldVertices(Eigen::MatrixX3d& V, Faces& faces, const Topology& topo) {
  std::vector<std::vector<std::pair<int, int>>> fans(size_t(V.rows()));  // per vertex: (fan root, index)
  std::vector<Eigen::RowVector3d> copies;
  const int n = int(V.rows());
  for (size_t f = 0; f < faces.size(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int root = topo.corner_fan[3 * f + size_t(k)];
      if (root < 0) continue;
      int& v = faces[f][size_t(k)];
      auto& list = fans[size_t(v)];
      auto it = std::find_if(list.begin(), list.end(), [&](const auto& e) { return e.first == root; });
      if (it == list.end()) {
        const int index = list.empty() ? v : n + int(copies.size());
        if (!list.empty()) copies.push_back(V.row(v));
        list.emplace_back(root, index);
        v = index;
      } else {
        v = it->second;
      }
    }
  }
  if (copies.empty()) return 0;
  V.conservativeResize(n + Eigen::Index(copies.size()), 3);
  for (size_t i = 0; i < copies.size(); ++i) V.row(n + Eigen::Index(i)) = copies[i];
  return int(copies.size());
}

/// The safe repairs. Throws (via refuse) what they cannot fix; the caller verifies the result.
Mesh safeRepair(const Mesh& input, const RepairOptions& options, const Refusal& refuse,
                std::vector<std::string>& repairs) {
  Eigen::MatrixX3d V = input.V;
  Faces faces = facesOf(input);

  // 1. Faces that repeat a vertex (typically slivers whose corners were welded).
  {
    const auto before = faces.size();
    faces.erase(std::remove_if(faces.begin(), faces.end(), repeatsVertex), faces.end());
    if (faces.size() != before)
      repairs.push_back("removed " + plural(before - faces.size(), "degenerate face") +
                        " with a repeated vertex");
  }
  // 2. Duplicates (the same three vertices, in either orientation): the first copy stays.
  {
    std::vector<std::pair<Triangle, size_t>> sorted;
    sorted.reserve(faces.size());
    for (size_t f = 0; f < faces.size(); ++f) {
      Triangle t = faces[f];
      std::sort(t.begin(), t.end());
      sorted.emplace_back(t, f);
    }
    std::sort(sorted.begin(), sorted.end());
    std::vector<char> drop(faces.size(), 0);
    for (size_t i = 1; i < sorted.size(); ++i)
      if (sorted[i].first == sorted[i - 1].first) drop[sorted[i].second] = 1;
    const size_t duplicates = size_t(std::count(drop.begin(), drop.end(), 1));
    if (duplicates) {
      Faces kept;
      for (size_t f = 0; f < faces.size(); ++f)
        if (!drop[f]) kept.push_back(faces[f]);
      faces = std::move(kept);
      repairs.push_back("removed " + plural(duplicates, "duplicate face"));
    }
  }
  if (faces.empty()) refuse("no faces are left after removing degenerate and duplicate faces", false);

  // 3. Stray components: keep the largest by |volume| (by area if any component is open).
  {
    const Topology topo = analyse(faces, int(V.rows()));
    if (topo.components > 1) {
      const auto points = shiftedPoints(V, detail::vertexMean(V));
      std::vector<double> volume(size_t(topo.components), 0.0), area(size_t(topo.components), 0.0);
      std::vector<int> count(size_t(topo.components), 0);
      for (size_t f = 0; f < faces.size(); ++f) {
        const auto c = size_t(topo.component[f]);
        volume[c] += signedVolumeOf(points, faces[f]);
        area[c] += areaOf(points, faces[f]);
        ++count[c];
      }
      const bool all_closed = std::all_of(topo.component_border_edges.begin(),
                                          topo.component_border_edges.end(), [](int b) { return b == 0; });
      std::vector<double> size(size_t(topo.components));
      for (size_t c = 0; c < size.size(); ++c) size[c] = all_closed ? std::abs(volume[c]) : area[c];
      const size_t keep = size_t(std::max_element(size.begin(), size.end()) - size.begin());
      const std::string measure = all_closed ? "volume" : "area";
      for (size_t c = 0; c < size.size(); ++c) {
        if (c == keep) continue;
        const double fraction = size[keep] > 0 ? size[c] / size[keep] : 1.0;
        if (fraction > options.max_stray_fraction)
          refuse("the mesh has " + plural(size_t(topo.components), "separate component") + "; one has " +
                     format(100 * fraction) + "% of the largest one's " + measure + " (limit " +
                     format(100 * options.max_stray_fraction) + "%), so it is more than one particle",
                 false);
      }
      Faces kept;
      for (size_t f = 0; f < faces.size(); ++f)
        if (size_t(topo.component[f]) == keep) kept.push_back(faces[f]);
      for (size_t c = 0; c < size.size(); ++c)
        if (c != keep)
          repairs.push_back("dropped a stray component of " + plural(size_t(count[c]), "face") + " (" +
                            format(100 * (size[keep] > 0 ? size[c] / size[keep] : 0.0)) +
                            "% of the kept one's " + measure + ")");
      faces = std::move(kept);
    }
  }
  // 4. Unreferenced vertices.
  if (const int removed = dropUnreferencedVertices(V, faces))
    repairs.push_back("removed " + plural(size_t(removed), "unreferenced vertex", "unreferenced vertices"));

  // 5. Edges shared by more than two faces cannot be fixed safely.
  Topology topo = analyse(faces, int(V.rows()));
  if (topo.non_manifold_edges > 0)
    refuse(plural(size_t(topo.non_manifold_edges), "non-manifold edge") + " (shared by more than two faces)",
           true);

  // 6. Consistent orientation (reported with step 10, which may reverse everything again).
  int consistency_flips = 0;
  const size_t faces_oriented = faces.size();
  if (topo.inconsistent_edges > 0) {
    consistency_flips = orientConsistently(faces, topo);
    if (consistency_flips < 0) refuse("the surface is not orientable (like a Moebius strip)", true);
    topo = analyse(faces, int(V.rows()));
  }
  // 7. Pinched vertices get one copy per fan.
  if (topo.non_manifold_vertices > 0) {
    const int copies = splitNonManifoldVertices(V, faces, topo);
    repairs.push_back(
        "split " +
        plural(size_t(topo.non_manifold_vertices), "non-manifold vertex", "non-manifold vertices") + " (" +
        plural(size_t(copies), "copy", "copies") + " added)");
    topo = analyse(faces, int(V.rows()));
  }

  // 8./9. Zero-area faces and holes need CGAL's mesh operations.
  const Eigen::RowVector3d origin = detail::vertexMean(V);
  auto points = shiftedPoints(V, origin);
  size_t zero_area = 0;
  for (const auto& t : faces) zero_area += isDegenerate(points, t) ? 1 : 0;
  if (zero_area > 0 || topo.border_edges > 0) {
    const Mesh current = meshOf(V, faces, input.units);
    detail::SurfaceMesh sm;
    if (!detail::toSurfaceMesh(current, origin, sm))
      refuse("CGAL cannot build a surface from the faces (non-manifold configuration)", true);
    if (zero_area > 0) {
      if (!PMP::remove_degenerate_faces(sm))
        refuse(plural(zero_area, "zero-area face") + " cannot be removed", true);
      sm.collect_garbage();
      repairs.push_back("removed " + plural(zero_area, "zero-area face") + " (edge collapses and flips)");
    }
    // Holes: walk each border cycle once and fill it if it is small.
    std::vector<detail::SurfaceMesh::Halfedge_index> cycles;
    {
      std::vector<char> seen(sm.number_of_halfedges() + sm.number_of_removed_halfedges(), 0);
      for (const auto h : sm.halfedges()) {
        if (!sm.is_border(h) || seen[h.idx()]) continue;
        cycles.push_back(h);
        for (const auto g : CGAL::halfedges_around_face(h, sm)) seen[g.idx()] = 1;
      }
    }
    double surface_area = 0.0;
    for (const auto f : sm.faces()) {
      const auto h = sm.halfedge(f);
      surface_area += std::sqrt(CGAL::squared_area(sm.point(sm.source(h)), sm.point(sm.target(h)),
                                                   sm.point(sm.target(sm.next(h)))));
    }
    for (const auto h : cycles) {
      size_t edges = 0;
      for ([[maybe_unused]] const auto g : CGAL::halfedges_around_face(h, sm)) ++edges;
      std::vector<detail::SurfaceMesh::Face_index> patch;
      std::vector<detail::SurfaceMesh::Vertex_index> added;
      PMP::triangulate_and_refine_hole(sm, h, std::back_inserter(patch), std::back_inserter(added));
      if (patch.empty())
        refuse("a hole with " + plural(edges, "border edge") + " could not be triangulated", true);
      std::sort(patch.begin(), patch.end());
      patch.erase(std::unique(patch.begin(), patch.end()), patch.end());
      double patch_area = 0.0;
      for (const auto f : patch) {
        const auto g = sm.halfedge(f);
        patch_area += std::sqrt(CGAL::squared_area(sm.point(sm.source(g)), sm.point(sm.target(g)),
                                                   sm.point(sm.target(sm.next(g)))));
      }
      const double fraction = surface_area > 0 ? patch_area / surface_area : 1.0;
      if (!(fraction <= options.max_hole_fraction))
        refuse("open mesh: a hole with " + plural(edges, "border edge") + " would need a patch of " +
                   format(100 * fraction) + "% of the surface area to close (limit " +
                   format(100 * options.max_hole_fraction) + "%)",
               true);
      repairs.push_back(
          "filled a hole of " + plural(edges, "border edge") + " with " + plural(patch.size(), "face") +
          (added.empty() ? std::string() : " and " + plural(added.size(), "new vertex", "new vertices")) +
          " (" + format(100 * fraction) + "% of the surface area)");
    }
    const Mesh repaired = detail::fromSurfaceMesh(sm, origin, &current, input.units);
    V = repaired.V;
    faces = facesOf(repaired);
    points = shiftedPoints(V, origin);
  }

  // 10. Outward: a closed, consistently oriented surface with negative volume is inside out.
  double volume = 0.0;
  for (const auto& t : faces) volume += signedVolumeOf(points, t);
  if (volume < 0) {
    for (auto& t : faces) std::swap(t[1], t[2]);
    if (consistency_flips == 0)
      repairs.push_back("reversed all " + plural(faces.size(), "face") + ": the surface faced inward");
    else
      repairs.push_back("flipped " + std::to_string(faces_oriented - size_t(consistency_flips)) + " of " +
                        plural(faces_oriented, "face") + " so that all face outward");
  } else if (consistency_flips > 0) {
    repairs.push_back("flipped " + std::to_string(consistency_flips) + " of " +
                      plural(faces_oriented, "face") + " so that all face outward");
  }
  return meshOf(V, faces, input.units);
}

/// Refuses a result that is not a clean closed surface; returns its report.
MeshReport verify(const Mesh& mesh, const Refusal& refuse) {
  MeshReport report = checkMesh(mesh);
  if (report.border_edges > 0)
    refuse("the surface is still open (" + plural(size_t(report.border_edges), "border edge") + ")", true);
  if (!report.manifold) refuse("the surface is not manifold", true);
  const double diagonal = boundingDiagonal(mesh.V);
  if (!(report.volume > 1e-12 * diagonal * diagonal * diagonal))
    refuse("zero volume (" + format(report.volume) + ")", false);
  if (report.self_intersecting_pairs > 0)
    refuse(plural(size_t(report.self_intersecting_pairs), "pair") + " of self-intersecting faces", true);
  if (report.degenerate_faces > 0)
    refuse(plural(size_t(report.degenerate_faces), "degenerate face") + " remain", true);
  if (report.duplicate_faces > 0)
    refuse(plural(size_t(report.duplicate_faces), "duplicate face") + " remain", true);
  if (!report.outward_oriented) refuse("the surface cannot be oriented outward", true);
  if (report.components != 1) refuse(plural(size_t(report.components), "component") + " remain", false);
  return report;
}

Mesh wrapThenRepair(const Mesh& input, const RepairOptions& options, const std::string& source,
                    std::vector<std::string>& repairs, MeshReport& report) {
  // The wrap reads a soup; degenerate triangles carry no surface, so they are left out.
  const Eigen::RowVector3d origin = detail::vertexMean(input.V);
  const auto points = shiftedPoints(input.V, origin);
  Faces faces;
  for (const auto& t : facesOf(input))
    if (!isDegenerate(points, t)) faces.push_back(t);
  if (faces.empty()) throw Error(source + ": cannot repair: every face is degenerate");
  const double diagonal = boundingDiagonal(input.V);
  double input_area = 0.0;
  for (const auto& t : faces) input_area += areaOf(points, t);
  const Refusal refuse{source + " (after the alpha wrap)"};
  const double offset = options.wrap_offset_fraction * diagonal;
  Mesh wrapped;
  for (double fraction = options.wrap_alpha_fraction;; fraction *= 2) {
    const double alpha = fraction * diagonal;
    wrapped = detail::alphaWrap(meshOf(input.V, faces, input.units), alpha, offset);
    if (wrapped.F.rows() == 0) refuse("the alpha wrap produced no surface", false);
    double wrapped_area = 0.0;
    const auto wrapped_points = shiftedPoints(wrapped.V, detail::vertexMean(wrapped.V));
    for (const auto& t : facesOf(wrapped)) wrapped_area += areaOf(wrapped_points, t);
    // A wrap that slips through holes encloses the open shell from both sides: twice its area, and
    // almost no volume. That is not the stone.
    const double ratio = wrapped_area / input_area;
    if (ratio <= 1.5) {
      repairs.push_back("rebuilt the surface with an alpha wrap (alpha " + format(alpha) + " = " +
                        format(100 * fraction) + "% of the bounding-box diagonal, offset " + format(offset) +
                        "): " + plural(faces.size(), "face") + " became " +
                        plural(size_t(wrapped.F.rows()), "face"));
      break;
    }
    if (2 * fraction > options.wrap_max_alpha_fraction * (1 + 1e-9))
      refuse("the alpha wrap (alpha " + format(100 * fraction) +
                 "% of the bounding-box diagonal, the largest allowed) "
                 "still encloses the open surface from both sides (area " +
                 format(ratio) + " times the input's): its holes are too wide to close",
             false);
    repairs.push_back("an alpha wrap with alpha " + format(100 * fraction) +
                      "% of the bounding-box diagonal enclosed the open surface from both sides (area " +
                      format(ratio) + " times the input's); retried with alpha doubled");
  }
  Mesh result = safeRepair(wrapped, options, refuse, repairs);
  report = verify(result, refuse);
  return result;
}

}  // namespace

MeshReport checkMesh(const Mesh& mesh) {
  MeshReport report;
  report.vertices = int(mesh.V.rows());
  report.faces = int(mesh.F.rows());
  if (mesh.F.rows() == 0) return report;
  validate(mesh, "checkMesh");
  const Faces faces = facesOf(mesh);
  const auto points = shiftedPoints(mesh.V, detail::vertexMean(mesh.V));

  std::vector<char> degenerate(faces.size(), 0);
  for (size_t f = 0; f < faces.size(); ++f) degenerate[f] = isDegenerate(points, faces[f]) ? 1 : 0;
  report.degenerate_faces = int(std::count(degenerate.begin(), degenerate.end(), 1));

  std::vector<Triangle> sorted;
  for (const auto& t : faces) {
    if (repeatsVertex(t)) continue;
    Triangle s = t;
    std::sort(s.begin(), s.end());
    sorted.push_back(s);
  }
  std::sort(sorted.begin(), sorted.end());
  for (size_t i = 1; i < sorted.size(); ++i) report.duplicate_faces += sorted[i] == sorted[i - 1] ? 1 : 0;

  const Topology topo = analyse(faces, int(mesh.V.rows()));
  report.border_edges = topo.border_edges;
  report.non_manifold_edges = topo.non_manifold_edges;
  report.non_manifold_vertices = topo.non_manifold_vertices;
  report.inconsistent_edges = topo.inconsistent_edges;
  report.isolated_vertices = topo.isolated_vertices;
  report.components = topo.components;
  report.closed = topo.border_edges == 0 && topo.components > 0;
  report.manifold = topo.non_manifold_edges == 0 && topo.non_manifold_vertices == 0;

  std::vector<double> component_volume(size_t(topo.components), 0.0);
  for (size_t f = 0; f < faces.size(); ++f) {
    const double v = signedVolumeOf(points, faces[f]);
    report.volume += v;
    report.area += areaOf(points, faces[f]);
    if (topo.component[f] >= 0) component_volume[size_t(topo.component[f])] += v;
  }
  report.outward_oriented =
      report.closed && report.manifold && topo.inconsistent_edges == 0 &&
      std::all_of(component_volume.begin(), component_volume.end(), [](double v) { return v > 0; });
  report.self_intersecting_pairs = countSelfIntersections(points, faces, degenerate);
  return report;
}

Mesh repairMesh(const Mesh& mesh, const RepairOptions& options, const std::string& source,
                MeshReport* report_after) {
  validate(mesh, source);
  auto positive = [](double x) { return std::isfinite(x) && x > 0; };
  if (!positive(options.wrap_alpha_fraction) || !positive(options.wrap_offset_fraction) ||
      !positive(options.wrap_max_alpha_fraction))
    throw Error(source + ": the wrap's alpha and offset fractions must be positive");
  if (!(options.max_hole_fraction >= 0) || !(options.max_stray_fraction >= 0))
    throw Error(source + ": the hole and stray fractions must not be negative");

  // A closed surface that encloses nothing (a flat or two-sided sheet) is not a solid, and no repair or
  // wrap can make it one (a wrap would give a slab as thick as twice its offset).
  {
    const Faces faces = facesOf(mesh);
    const auto points = shiftedPoints(mesh.V, detail::vertexMean(mesh.V));
    double volume = 0.0;
    for (const auto& t : faces) volume += signedVolumeOf(points, t);
    const double diagonal = boundingDiagonal(mesh.V);
    if (analyse(faces, int(mesh.V.rows())).border_edges == 0 &&
        !(std::abs(volume) > 1e-12 * diagonal * diagonal * diagonal))
      throw Error(source + ": cannot repair: zero volume (" + format(volume) +
                  "): the closed surface encloses nothing (a flat or two-sided sheet)");
  }
  std::vector<std::string> repairs;
  MeshReport report;
  Mesh result;
  if (options.wrap && options.wrap_always) {
    result = wrapThenRepair(mesh, options, source, repairs, report);
  } else {
    try {
      const Refusal refuse{source};
      result = safeRepair(mesh, options, refuse, repairs);
      report = verify(result, refuse);
    } catch (const NotWrappable&) {
      throw;
    } catch (const Error& error) {
      if (!options.wrap) throw;
      repairs.clear();  // the wrap starts again from the input
      repairs.push_back(std::string("safe repairs were not enough: ") + error.what());
      result = wrapThenRepair(mesh, options, source, repairs, report);
    }
  }
  report.repairs = std::move(repairs);
  if (report_after) *report_after = report;
  return result;
}

}  // namespace clumpkit::clump
