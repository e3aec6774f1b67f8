// SPDX-License-Identifier: GPL-3.0-or-later
// Synthetic stones: topology, orientation and volume checked independently of the library's own checkers.
#include "clumpkit/clump/mass_properties.hpp"
#include "clumpkit/clump/stones.hpp"

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <tuple>
#include <utility>
#include <vector>

namespace cc = clumpkit::clump;

namespace {

constexpr double kPi = 3.14159265358979323846;
const cc::StoneKind kKinds[] = {cc::StoneKind::Crushed, cc::StoneKind::Elongated, cc::StoneKind::Flat,
                                cc::StoneKind::Dented};

Eigen::Vector3d vertex(const cc::Mesh& m, int i) { return m.V.row(i).transpose(); }

// Signed volume by the divergence theorem about `origin` (independent of computeMassProperties).
double signedVolume(const cc::Mesh& m, const Eigen::Vector3d& origin) {
  double six_v = 0.0;
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
    const Eigen::Vector3d a = vertex(m, m.F(f, 0)) - origin, b = vertex(m, m.F(f, 1)) - origin,
                          c = vertex(m, m.F(f, 2)) - origin;
    six_v += a.dot(b.cross(c));
  }
  return six_v / 6.0;
}

// Closed and 2-manifold with consistent orientation: every directed edge occurs exactly once and its
// reverse occurs too; every vertex is used; Euler characteristic 2 (a sphere).
void expectClosedOrientedSphere(const cc::Mesh& m) {
  std::map<std::pair<int, int>, int> directed;
  std::set<int> used;
  for (Eigen::Index f = 0; f < m.F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int a = m.F(f, k), b = m.F(f, (k + 1) % 3);
      ASSERT_NE(a, b) << "degenerate face " << f;
      ++directed[{a, b}];
      used.insert(a);
    }
  for (const auto& [edge, count] : directed) {
    ASSERT_EQ(count, 1) << "directed edge " << edge.first << "->" << edge.second << " used " << count
                        << " times";
    ASSERT_EQ(directed.count({edge.second, edge.first}), 1u)
        << "border edge " << edge.first << "-" << edge.second;
  }
  EXPECT_EQ(static_cast<Eigen::Index>(used.size()), m.V.rows()) << "unreferenced vertices";
  const long long edges = static_cast<long long>(directed.size()) / 2;
  EXPECT_EQ(m.V.rows() - edges + m.F.rows(), 2) << "Euler characteristic of a sphere";
}

// Extents along the principal axes of the exact mass properties: L >= I >= S.
Eigen::Vector3d principalExtents(const cc::Mesh& m, const cc::MassProperties& mp) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  for (Eigen::Index i = 0; i < m.V.rows(); ++i) {
    const Eigen::Vector3d p = mp.principal_axes.transpose() * (vertex(m, static_cast<int>(i)) - mp.centroid);
    lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  }
  Eigen::Vector3d e = hi - lo;
  std::sort(e.data(), e.data() + 3, [](double a, double b) { return a > b; });
  return e;
}

}  // namespace

TEST(Stones, EveryKindIsClosedManifoldOutwardAndStarShaped) {
  for (cc::StoneKind kind : kKinds)
    for (std::uint64_t seed : {1u, 7u, 12345u}) {
      SCOPED_TRACE(std::string(cc::stoneKindName(kind)) + " seed " + std::to_string(seed));
      cc::StoneOptions o;
      o.kind = kind;
      o.seed = seed;
      o.subdivisions = 3;
      o.center = Eigen::Vector3d(1.5, -2.0, 0.25);
      const cc::Mesh m = cc::makeStone(o);
      EXPECT_EQ(m.F.rows(), 20 * 64);
      EXPECT_EQ(m.V.rows(), 10 * 64 + 2);
      EXPECT_EQ(m.units, "mm");
      ASSERT_TRUE(m.V.allFinite());
      expectClosedOrientedSphere(m);
      // Each face sees the star centre strictly on its inner side: the cones over the faces tile space, so
      // the surface cannot intersect itself, and the orientation is outward.
      int inward = 0;
      for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
        const Eigen::Vector3d a = vertex(m, m.F(f, 0)) - o.center, b = vertex(m, m.F(f, 1)) - o.center,
                              c = vertex(m, m.F(f, 2)) - o.center;
        if (!(a.dot(b.cross(c)) > 0)) ++inward;
      }
      EXPECT_EQ(inward, 0);
      EXPECT_GT(signedVolume(m, o.center), 0.0);
    }
}

TEST(Stones, VolumeMatchesTheDivergenceTheoremAndIsTranslationInvariant) {
  cc::StoneOptions o;
  o.kind = cc::StoneKind::Dented;
  o.seed = 99;
  const cc::Mesh here = cc::makeStone(o);
  o.center = Eigen::Vector3d(512.25, -380.5, 271.0);  // far from the origin, like real scans
  const cc::Mesh far = cc::makeStone(o);
  const double v_here = signedVolume(here, Eigen::Vector3d::Zero());
  const double v_far = signedVolume(far, o.center);
  EXPECT_NEAR(v_far / v_here, 1.0, 1e-12);
  const cc::MassProperties mp = cc::computeMassProperties(far);
  EXPECT_NEAR(mp.volume / v_here, 1.0, 1e-9);
  EXPECT_NEAR(mp.d_eq, std::cbrt(6.0 * v_here / kPi), 1e-9 * mp.d_eq);
}

TEST(Stones, SmoothEllipsoidLimitMatchesTheAnalyticVolume) {
  // With no roughness an elongated stone is a polyhedron inscribed in an ellipsoid. The subdivided icosphere
  // has vertices on the +-x, +-y and +-z directions, so the vertex extents are exactly the ellipsoid's axes;
  // the volume must approach 4/3 pi abc from below with an error ~ edge^2, i.e. 4x smaller per level.
  cc::StoneOptions o;
  o.kind = cc::StoneKind::Elongated;
  o.roughness = 0.0;
  o.random_orientation = false;
  o.size = 25.0;
  std::vector<double> errors;
  for (int level : {3, 4, 5}) {
    o.subdivisions = level;
    const cc::Mesh m = cc::makeStone(o);
    const Eigen::Vector3d extent = m.V.colwise().maxCoeff() - m.V.colwise().minCoeff();
    EXPECT_NEAR(extent.x(), o.size, 1e-9 * o.size);  // size is the long-axis extent
    const double ellipsoid = 4.0 / 3.0 * kPi * (extent.x() / 2) * (extent.y() / 2) * (extent.z() / 2);
    errors.push_back(1.0 - signedVolume(m, Eigen::Vector3d::Zero()) / ellipsoid);
    EXPECT_GT(errors.back(), 0.0) << "an inscribed polyhedron is smaller, level " << level;
  }
  EXPECT_LT(errors[0], 0.01);
  EXPECT_LT(errors[2], 6e-4);
  for (int i = 0; i < 2; ++i) {
    EXPECT_GT(errors[i] / errors[i + 1], 3.6);
    EXPECT_LT(errors[i] / errors[i + 1], 4.4);
  }
}

TEST(Stones, SameSeedSameMeshDifferentSeedDifferentMesh) {
  for (cc::StoneKind kind : kKinds) {
    cc::StoneOptions o;
    o.kind = kind;
    o.seed = 42;
    const cc::Mesh a = cc::makeStone(o), b = cc::makeStone(o);
    EXPECT_TRUE(a.V == b.V) << cc::stoneKindName(kind);
    EXPECT_TRUE(a.F == b.F);
    o.seed = 43;
    const cc::Mesh c = cc::makeStone(o);
    EXPECT_GT((a.V - c.V).cwiseAbs().maxCoeff(), 1e-3 * o.size);
  }
  EXPECT_NE(cc::stoneSeed(1, 0), cc::stoneSeed(1, 1));
  EXPECT_NE(cc::stoneSeed(1, 0), cc::stoneSeed(2, 0));
  EXPECT_EQ(cc::stoneSeed(5, 3), cc::stoneSeed(5, 3));
}

TEST(Stones, ShapeOrderingPerKind) {
  for (std::uint64_t seed = 1; seed <= 4; ++seed) {
    auto descriptors = [&](cc::StoneKind kind, Eigen::Vector3d* extents) {
      cc::StoneOptions o;
      o.kind = kind;
      o.seed = seed;
      const cc::Mesh m = cc::makeStone(o);
      const cc::MassProperties mp = cc::computeMassProperties(m);
      *extents = principalExtents(m, mp);
      return cc::computeShapeDescriptors(m, mp);
    };
    SCOPED_TRACE("seed " + std::to_string(seed));
    Eigen::Vector3d crushed, elongated, flat, dented;
    const auto sc = descriptors(cc::StoneKind::Crushed, &crushed);
    const auto se = descriptors(cc::StoneKind::Elongated, &elongated);
    const auto sf = descriptors(cc::StoneKind::Flat, &flat);
    const auto sd = descriptors(cc::StoneKind::Dented, &dented);
    // Elongated: I/L near 1/2.5; flat: S/I near 0.3/0.8; crushed and dented roughly equant.
    EXPECT_LT(elongated[1] / elongated[0], 0.5);
    EXPECT_GT(elongated[2] / elongated[1], 0.6);
    EXPECT_LT(flat[2] / flat[1], 0.5);
    EXPECT_GT(flat[1] / flat[0], 0.65);
    for (const Eigen::Vector3d& e : {crushed, dented}) {
      EXPECT_GT(e[1] / e[0], 0.6);
      EXPECT_GT(e[2] / e[1], 0.6);
    }
    EXPECT_LT(se.elongation, sc.elongation);
    EXPECT_LT(se.elongation, sd.elongation);
    EXPECT_LT(sf.flatness, sc.flatness);
    EXPECT_LT(sf.flatness, se.flatness);
    // Dents are concave: clearly below the hull, unlike the other kinds.
    EXPECT_LT(sd.convexity, 0.975);
    EXPECT_GT(sc.convexity, 0.98);
    EXPECT_LT(sd.convexity, sc.convexity);
  }
}

TEST(Stones, CrushedStonesHaveFlatFacets) {
  // Many faces share one of a few planes: count faces whose normal is within 1 degree of another face's
  // normal at the same plane offset. A smooth stone has almost none; a crushed stone has large facets.
  auto facetFraction = [](cc::StoneKind kind) {
    cc::StoneOptions o;
    o.kind = kind;
    o.roughness = 0.0;
    o.random_orientation = false;
    o.seed = 3;
    const cc::Mesh m = cc::makeStone(o);
    std::map<std::tuple<long, long, long, long>, int> planes;
    for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
      const Eigen::Vector3d a = vertex(m, m.F(f, 0)), b = vertex(m, m.F(f, 1)), c = vertex(m, m.F(f, 2));
      const Eigen::Vector3d n = (b - a).cross(c - a).normalized();
      const double d = n.dot(a) / o.size;
      ++planes[{std::lround(n.x() * 50), std::lround(n.y() * 50), std::lround(n.z() * 50),
                std::lround(d * 100)}];
    }
    int in_facets = 0;
    for (const auto& [key, count] : planes)
      if (count >= 20) in_facets += count;
    return static_cast<double>(in_facets) / static_cast<double>(m.F.rows());
  };
  EXPECT_GT(facetFraction(cc::StoneKind::Crushed), 0.3);
  EXPECT_LT(facetFraction(cc::StoneKind::Dented), 0.05);
}

TEST(Stones, BadOptionsAreRefused) {
  cc::StoneOptions o;
  o.size = 0.0;
  EXPECT_THROW(cc::makeStone(o), cc::Error);
  o.size = std::nan("");
  EXPECT_THROW(cc::makeStone(o), cc::Error);
  o.size = 10.0;
  o.subdivisions = 0;
  EXPECT_THROW(cc::makeStone(o), cc::Error);
  o.subdivisions = 8;
  EXPECT_THROW(cc::makeStone(o), cc::Error);
  EXPECT_THROW(cc::stoneKindFromName("round"), cc::Error);
  EXPECT_EQ(cc::stoneKindFromName("flat"), cc::StoneKind::Flat);
}
