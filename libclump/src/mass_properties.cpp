// SPDX-License-Identifier: GPL-3.0-or-later
// Exact polyhedral mass properties: each triangle with the reference point spans a signed tetrahedron, and
// the volume and second moments of all tetrahedra sum to those of the solid (divergence theorem).
#include "clumpkit/clump/mass_properties.hpp"

#include "convex_hull.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>

#include <cmath>
#include <sstream>

namespace clumpkit::clump {

namespace {

// Second moments are summed about the vertex mean rather than the file origin: scans sit hundreds of units
// away from their origin, and summing |x|^2 ~ 1e5 terms for a body 0.1 units wide would lose ~12 digits.
Eigen::Vector3d vertexMean(const Mesh& mesh) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (Eigen::Index i = 0; i < mesh.V.rows(); ++i) mean += mesh.V.row(i).transpose();
  return mesh.V.rows() > 0 ? Eigen::Vector3d(mean / static_cast<double>(mesh.V.rows())) : mean;
}

}  // namespace

void principalFrame(const Eigen::Matrix3d& inertia, Eigen::Vector3d* moments, Eigen::Matrix3d* axes) {
  const Eigen::Matrix3d symmetric = 0.5 * (inertia + inertia.transpose());
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(symmetric);
  Eigen::Matrix3d vectors = solver.eigenvectors();
  if (vectors.determinant() < 0) vectors.col(2) = -vectors.col(2);
  if (moments) *moments = solver.eigenvalues();
  if (axes) *axes = vectors;
}

MassProperties computeMassProperties(const Mesh& mesh) {
  if (mesh.F.rows() == 0) throw Error("mesh has no faces");
  const Eigen::Vector3d origin = vertexMean(mesh);
  double volume = 0.0;
  Eigen::Vector3d first = Eigen::Vector3d::Zero();
  Eigen::Matrix3d second = Eigen::Matrix3d::Zero();  // integral of x x^T over the solid, about `origin`
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    const Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0)).transpose() - origin;
    const Eigen::Vector3d b = mesh.V.row(mesh.F(f, 1)).transpose() - origin;
    const Eigen::Vector3d c = mesh.V.row(mesh.F(f, 2)).transpose() - origin;
    const double det = a.dot(b.cross(c));  // six times the signed tetrahedron volume
    const Eigen::Vector3d sum = a + b + c;
    volume += det / 6.0;
    first += det / 24.0 * sum;
    // Canonical tetrahedron (0, a, b, c): integral of x x^T = det/120 (a a^T + b b^T + c c^T + s s^T).
    second +=
        det / 120.0 * (a * a.transpose() + b * b.transpose() + c * c.transpose() + sum * sum.transpose());
  }
  if (!(volume > 0.0) || !std::isfinite(volume)) {
    std::ostringstream message;
    message << "mesh volume is " << volume << " (must be positive: closed and outward oriented)";
    throw Error(message.str());
  }
  MassProperties mp;
  mp.volume = volume;
  const Eigen::Vector3d local_centroid = first / volume;
  mp.centroid = origin + local_centroid;
  const Eigen::Matrix3d central = second - volume * local_centroid * local_centroid.transpose();
  mp.inertia = central.trace() * Eigen::Matrix3d::Identity() - central;
  principalFrame(mp.inertia, &mp.principal_moments, &mp.principal_axes);
  mp.d_eq = std::cbrt(6.0 * volume / M_PI);
  return mp;
}

ShapeDescriptors computeShapeDescriptors(const Mesh& mesh, const MassProperties& mp) {
  ShapeDescriptors shape;
  Eigen::Vector3d low = Eigen::Vector3d::Constant(INFINITY), high = -low;
  for (Eigen::Index i = 0; i < mesh.V.rows(); ++i) {
    const Eigen::Vector3d p = mp.principal_axes.transpose() * (mesh.V.row(i).transpose() - mp.centroid);
    low = low.cwiseMin(p);
    high = high.cwiseMax(p);
  }
  // The smallest principal moment belongs to the longest axis.
  Eigen::Vector3d extent = high - low;
  std::sort(extent.data(), extent.data() + 3);
  shape.length_L = extent[2];
  shape.width_I = extent[1];
  shape.thickness_S = extent[0];
  shape.elongation = shape.length_L > 0 ? shape.width_I / shape.length_L : 0.0;
  shape.flatness = shape.width_I > 0 ? shape.thickness_S / shape.width_I : 0.0;
  double area = 0.0;
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    const Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0)).transpose();
    const Eigen::Vector3d b = mesh.V.row(mesh.F(f, 1)).transpose();
    const Eigen::Vector3d c = mesh.V.row(mesh.F(f, 2)).transpose();
    area += 0.5 * (b - a).cross(c - a).norm();
  }
  shape.surface_area = area;
  shape.sphericity = area > 0 ? std::cbrt(M_PI) * std::pow(6.0 * mp.volume, 2.0 / 3.0) / area : 0.0;
  const double hull = detail::convexHullVolume(mesh.V);
  shape.convexity = hull > 0 ? mp.volume / hull : 0.0;
  return shape;
}

}  // namespace clumpkit::clump
