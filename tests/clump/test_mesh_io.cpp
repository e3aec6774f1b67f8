// SPDX-License-Identifier: GPL-3.0-or-later
// Mesh loading and writing: the real scans against their README table, bit-exact round trips of every
// format we write, the reader variants (PLY line endings, endianness and types; OBJ index forms; OFF;
// STL binary vs ASCII) and every class of bad input.
#include "clumpkit/clump/mesh.hpp"

#include "support.hpp"
#include "test_shapes.hpp"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <initializer_list>
#include <limits>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

using clumpkit::clump::Error;
using clumpkit::clump::loadMesh;
using clumpkit::clump::LoadOptions;
using clumpkit::clump::Mesh;
using clumpkit::clump::writeMesh;
using clumpkit::clump::WriteOptions;
namespace fs = std::filesystem;

namespace {

// Signed volume by the divergence theorem, summed in long double about the vertex mean: an independent
// yardstick for the loaders (the library's own checks use their own code).
double divergenceVolume(const Mesh& m) {
  const Eigen::RowVector3d c = m.V.colwise().mean();
  long double sum = 0;
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
    const Eigen::Vector3d a = m.V.row(m.F(f, 0)) - c, b = m.V.row(m.F(f, 1)) - c, d = m.V.row(m.F(f, 2)) - c;
    sum += static_cast<long double>(a.dot(b.cross(d)));
  }
  return static_cast<double>(sum / 6.0L);
}

/// Icosphere around `center`: 20 * 4^level outward triangles.
Mesh icosphere(int level, double r, const Eigen::RowVector3d& center) {
  return clumpkit::test::icosphereMesh(level, r, center.transpose());
}

void writeBytes(const fs::path& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  out << bytes;
}

std::string readBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

template <typename T>
void put(std::string& out, T value, bool big_endian = false) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));
  if (big_endian) std::reverse(bytes, bytes + sizeof(T));
  out.append(bytes, sizeof(T));
}

/// Expects loadMesh(path) to throw Error whose message contains the file name and every fragment.
void expectLoadError(const fs::path& path, std::initializer_list<std::string> fragments,
                     const LoadOptions& options = {}) {
  try {
    loadMesh(path.string(), options);
    ADD_FAILURE() << "loading " << path << " did not throw";
  } catch (const Error& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find(path.filename().string()), std::string::npos) << message;
    for (const auto& fragment : fragments) EXPECT_NE(message.find(fragment), std::string::npos) << message;
  }
}

bool bitEqual(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

void expectSameVerticesBitForBit(const Mesh& a, const Mesh& b) {
  ASSERT_EQ(a.V.rows(), b.V.rows());
  ASSERT_EQ(a.F.rows(), b.F.rows());
  int differing = 0;
  for (Eigen::Index v = 0; v < a.V.rows(); ++v)
    for (int k = 0; k < 3; ++k) differing += bitEqual(a.V(v, k), b.V(v, k)) ? 0 : 1;
  EXPECT_EQ(differing, 0);
  EXPECT_TRUE(a.F == b.F);
}

struct SharedMesh {
  const char* file;
  int vertices, faces;
  double volume;
  Eigen::Vector3d extents;
};

// From ../shared/data/meshes/README.md (CGAL's double-precision reader; assimp for 073ac15d).
const SharedMesh kSharedMeshes[] = {
    {"stone_AAA.ply", 1872, 3740, 1.11597108e-3, {0.199760, 0.106774, 0.130799}},
    {"stone_E22.ply", 6267, 12530, 1.09931093e-3, {0.204647, 0.109489, 0.134229}},
    {"stone_E34.ply", 5961, 11918, 3648618.98, {301.557, 193.535, 154.098}},
    {"stone_073ac15d.ply", 13491, 26978, 4.20434466e-4, {0.104828, 0.075634, 0.105899}},
    {"regolith_particle_1.obj", 242, 480, 8.32244271e-8, {0.005729, 0.006138, 0.006091}},
    {"regolith_particle_2.obj", 242, 480, 2.63164819e-8, {0.003835, 0.003413, 0.004572}},
    {"regolith_particle_3.obj", 242, 480, 7.91976931e-8, {0.008219, 0.005956, 0.005382}},
};

}  // namespace

// ---------------------------------------------------------------------------------------------------
// Real scans

TEST(MeshIo, SharedMeshesMatchTheReadmeTable) {
  for (const auto& expected : kSharedMeshes) {
    SCOPED_TRACE(expected.file);
    CLUMPKIT_REQUIRE_SHARED_MESH(expected.file);
    const Mesh m = loadMesh((clumpkit::test::sharedMeshes() / expected.file).string());
    EXPECT_EQ(m.V.rows(), expected.vertices);
    EXPECT_EQ(m.F.rows(), expected.faces);
    EXPECT_NEAR(divergenceVolume(m), expected.volume, 2e-8 * expected.volume);
    const Eigen::RowVector3d extents = m.V.colwise().maxCoeff() - m.V.colwise().minCoeff();
    // The README rounds extents to 6 significant digits but at most 6 decimals.
    for (int k = 0; k < 3; ++k) {
      const double last_digit =
          std::max(1e-6, std::pow(10.0, std::floor(std::log10(expected.extents[k])) - 5));
      EXPECT_NEAR(extents[k], expected.extents[k], 0.5 * last_digit * (1 + 1e-9));
    }
    EXPECT_EQ(m.units, "");  // no file states a unit
  }
}

TEST(MeshIo, E22KeepsItsDoublesFarFromTheOrigin) {
  CLUMPKIT_REQUIRE_SHARED_MESH("stone_E22.ply");
  const Mesh m = loadMesh((clumpkit::test::sharedMeshes() / "stone_E22.ply").string());
  const Eigen::RowVector3d mean = m.V.colwise().mean();
  EXPECT_NEAR(mean[0], 326.30, 0.1);
  EXPECT_NEAR(mean[1], -136.94, 0.1);
  EXPECT_NEAR(mean[2], 380.67, 0.1);
  // Read as float32 the coordinates collapse; here many vertices carry bits a float cannot hold.
  int beyond_float = 0;
  for (Eigen::Index v = 0; v < m.V.rows(); ++v)
    for (int k = 0; k < 3; ++k) beyond_float += double(float(m.V(v, k))) != m.V(v, k) ? 1 : 0;
  EXPECT_GT(beyond_float, int(m.V.rows()));
  // The shortest edge (4.9e-7 in the README) survives in double.
  double shortest = std::numeric_limits<double>::infinity();
  for (Eigen::Index f = 0; f < m.F.rows(); ++f)
    for (int k = 0; k < 3; ++k)
      shortest = std::min(shortest, (m.V.row(m.F(f, k)) - m.V.row(m.F(f, (k + 1) % 3))).norm());
  EXPECT_GT(shortest, 4e-7);
  EXPECT_LT(shortest, 6e-7);
}

TEST(MeshIo, BareCarriageReturnHeaderOf073ac15d) {
  CLUMPKIT_REQUIRE_SHARED_MESH("stone_073ac15d.ply");
  const auto path = clumpkit::test::sharedMeshes() / "stone_073ac15d.ply";
  const std::string bytes = readBytes(path);
  ASSERT_EQ(bytes.compare(0, 4, "ply\r"), 0);
  ASSERT_NE(bytes[4], '\n');  // bare CR, not CRLF
  const Mesh m = loadMesh(path.string());
  EXPECT_EQ(m.V.rows(), 13491);
  EXPECT_EQ(m.F.rows(), 26978);
  // Float coordinates are stored exactly.
  for (Eigen::Index v = 0; v < m.V.rows(); ++v)
    for (int k = 0; k < 3; ++k) ASSERT_EQ(double(float(m.V(v, k))), m.V(v, k));
}

TEST(MeshIo, ChronoObjQuadsWeldIntoOneSurface) {
  CLUMPKIT_REQUIRE_SHARED_MESH("regolith_particle_1.obj");
  const Mesh m = loadMesh((clumpkit::test::sharedMeshes() / "regolith_particle_1.obj").string());
  EXPECT_EQ(m.V.rows(), 242);
  EXPECT_EQ(m.F.rows(), 480);
  // Every undirected edge is shared by exactly two triangles: one closed surface, not 240 loose quads.
  std::map<std::pair<int, int>, int> edges;
  for (Eigen::Index f = 0; f < m.F.rows(); ++f)
    for (int k = 0; k < 3; ++k) ++edges[std::minmax(m.F(f, k), m.F(f, (k + 1) % 3))];
  EXPECT_EQ(edges.size(), size_t(720));
  for (const auto& [edge, count] : edges) ASSERT_EQ(count, 2);
}

TEST(MeshIo, UnitsAndScale) {
  CLUMPKIT_REQUIRE_SHARED_MESH("stone_E34.ply");
  const auto path = (clumpkit::test::sharedMeshes() / "stone_E34.ply").string();
  const Mesh plain = loadMesh(path);
  LoadOptions mm;
  mm.units = "mm";
  const Mesh in_mm = loadMesh(path, mm);
  EXPECT_EQ(in_mm.units, "mm");
  EXPECT_TRUE(in_mm.V == plain.V);
  LoadOptions scaled;
  scaled.scale = 1e-3;
  scaled.units = "m";
  const Mesh in_m = loadMesh(path, scaled);
  EXPECT_EQ(in_m.units, "m");
  EXPECT_TRUE(in_m.V == plain.V * 1e-3);
  EXPECT_NEAR(divergenceVolume(in_m), 3648618.98e-9, 1e-8 * 3648618.98e-9);
  LoadOptions scale_only;
  scale_only.scale = 2.0;
  EXPECT_EQ(loadMesh(path, scale_only).units, "");
  LoadOptions bad_unit;
  bad_unit.units = "cm";
  expectLoadError(path, {"unknown unit 'cm'"}, bad_unit);
  LoadOptions bad_scale;
  bad_scale.scale = -1;
  expectLoadError(path, {"scale"}, bad_scale);
}

// ---------------------------------------------------------------------------------------------------
// Round trips

TEST(MeshIo, RoundTripsAreBitExactInEveryTextAndDoubleFormat) {
  const auto dir = clumpkit::test::scratchDir("mesh_io_round_trip");
  // Far from the origin with coordinates no short decimal holds: what scans look like.
  Mesh m = icosphere(2, 0.0537, Eigen::RowVector3d(326.3017, -136.9413, 380.6712));
  m.V(0, 0) = std::nextafter(m.V(0, 0), 1e9);
  m.V(1, 1) = 5e-324;  // a subnormal survives too (the sphere is still a valid surface for IO)
  m.units = "mm";
  struct Case {
    const char* name;
    bool ascii;
  };
  for (const Case c :
       {Case{"m.ply", false}, Case{"m_ascii.ply", true}, Case{"m.obj", false}, Case{"m.off", false}}) {
    SCOPED_TRACE(c.name);
    WriteOptions options;
    options.ascii = c.ascii;
    writeMesh(m, (dir / c.name).string(), options);
    const Mesh back = loadMesh((dir / c.name).string());
    expectSameVerticesBitForBit(m, back);
    EXPECT_EQ(back.units, "mm");
  }
  // The binary PLY is little-endian doubles with an int index list, as documented.
  const std::string ply = readBytes(dir / "m.ply");
  EXPECT_NE(ply.find("format binary_little_endian 1.0\n"), std::string::npos);
  EXPECT_NE(ply.find("property double x\n"), std::string::npos);
  EXPECT_NE(ply.find("property list uchar int vertex_indices\n"), std::string::npos);
  // Nothing but the outputs is left in the folder (no temporary files).
  int files = 0;
  for (const auto& entry : fs::directory_iterator(dir)) {
    ++files;
    EXPECT_EQ(entry.path().string().find(".tmp-"), std::string::npos) << entry.path();
  }
  EXPECT_EQ(files, 4);
}

TEST(MeshIo, StlRoundTrips) {
  const auto dir = clumpkit::test::scratchDir("mesh_io_stl");
  Mesh m = icosphere(2, 0.0537, Eigen::RowVector3d(1.3017, -0.9413, 0.6712));
  m.units = "m";
  // Binary STL stores float32: every corner comes back as the float nearest to it.
  const auto binary = (dir / "b.stl").string();
  writeMesh(m, binary);
  EXPECT_EQ(fs::file_size(binary), 84u + 50u * std::uintmax_t(m.F.rows()));
  const Mesh back = loadMesh(binary);
  EXPECT_EQ(back.V.rows(), m.V.rows());  // STL repeats each corner per face; welding shares them again
  ASSERT_EQ(back.F.rows(), m.F.rows());
  for (Eigen::Index f = 0; f < m.F.rows(); ++f)
    for (int c = 0; c < 3; ++c)
      for (int k = 0; k < 3; ++k) ASSERT_EQ(back.V(back.F(f, c), k), double(float(m.V(m.F(f, c), k))));
  EXPECT_NEAR(divergenceVolume(back), divergenceVolume(m), 1e-6 * divergenceVolume(m));
  EXPECT_EQ(back.units, "m");  // recorded in the 80-byte header
  // ASCII STL is text: ours carries the shortest exact decimals, so it round-trips bit for bit.
  WriteOptions ascii;
  ascii.ascii = true;
  const auto text = (dir / "a.stl").string();
  writeMesh(m, text, ascii);
  EXPECT_EQ(readBytes(text).compare(0, 6, "solid "), 0);
  const Mesh back_text = loadMesh(text);
  EXPECT_EQ(back_text.V.rows(), m.V.rows());
  ASSERT_EQ(back_text.F.rows(), m.F.rows());
  for (Eigen::Index f = 0; f < m.F.rows(); ++f)
    for (int c = 0; c < 3; ++c)
      for (int k = 0; k < 3; ++k) ASSERT_TRUE(bitEqual(back_text.V(back_text.F(f, c), k), m.V(m.F(f, c), k)));
}

TEST(MeshIo, WritesAreAtomicAndRefuseBadTargets) {
  const auto dir = clumpkit::test::scratchDir("mesh_io_atomic");
  const Mesh m = icosphere(1, 1.0, Eigen::RowVector3d::Zero());
  const auto target = dir / "keep.obj";
  writeMesh(m, target.string());
  const std::string before = readBytes(target);
  // A mesh that cannot be written leaves the old file untouched.
  Mesh broken = m;
  broken.F(0, 0) = 1000;
  EXPECT_THROW(writeMesh(broken, target.string()), Error);
  EXPECT_EQ(readBytes(target), before);
  // Unknown format and missing folder: Error names the path, nothing is created.
  try {
    writeMesh(m, (dir / "m.xyz").string());
    ADD_FAILURE() << "no error for .xyz";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("m.xyz"), std::string::npos);
  }
  try {
    writeMesh(m, (dir / "no_such_folder" / "m.ply").string());
    ADD_FAILURE() << "no error for a missing folder";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no_such_folder"), std::string::npos);
  }
  int files = 0;
  for ([[maybe_unused]] const auto& entry : fs::directory_iterator(dir)) ++files;
  EXPECT_EQ(files, 1);
  // Overwriting replaces the content completely.
  const Mesh smaller = icosphere(0, 1.0, Eigen::RowVector3d::Zero());
  writeMesh(smaller, target.string());
  EXPECT_EQ(loadMesh(target.string()).F.rows(), 20);
}

// ---------------------------------------------------------------------------------------------------
// Reader variants

namespace {
// A unit tetrahedron (volume 1/6) in several spellings.
const double kTetraPoints[4][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
const int kTetraFaces[4][3] = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
}  // namespace

TEST(MeshIo, PlyAsciiWithCrlfExtraPropertiesAndQuads) {
  const auto dir = clumpkit::test::scratchDir("mesh_io_ply_ascii");
  // A unit cube as 6 quads, with normals, colours and a material element, CRLF line endings.
  const std::string text =
      "ply\r\nformat ascii 1.0\r\ncomment made by hand\r\nelement vertex 8\r\nproperty float x\r\n"
      "property float y\r\nproperty float z\r\nproperty float nx\r\nproperty uchar red\r\n"
      "element face 6\r\nproperty list uchar int vertex_index\r\nproperty uchar flags\r\n"
      "element material 1\r\nproperty uchar ambient_red\r\nproperty list uchar float weights\r\n"
      "end_header\r\n"
      "0 0 0 1 255\r\n1 0 0 1 255\r\n1 1 0 1 255\r\n0 1 0 1 255\r\n"
      "0 0 1 1 255\r\n1 0 1 1 255\r\n1 1 1 1 255\r\n0 1 1 1 255\r\n"
      "4 0 3 2 1 7\r\n4 4 5 6 7 7\r\n4 0 1 5 4 7\r\n4 1 2 6 5 7\r\n4 2 3 7 6 7\r\n4 3 0 4 7 7\r\n"
      "9 2 0.5 0.25\r\n";
  writeBytes(dir / "cube.ply", text);
  const Mesh m = loadMesh((dir / "cube.ply").string());
  EXPECT_EQ(m.V.rows(), 8);
  EXPECT_EQ(m.F.rows(), 12);
  EXPECT_DOUBLE_EQ(divergenceVolume(m), 1.0);
}

TEST(MeshIo, PlyBinaryBigEndianBareCrAndMixedTypes) {
  const auto dir = clumpkit::test::scratchDir("mesh_io_ply_binary");
  for (const bool big : {true, false}) {
    SCOPED_TRACE(big ? "big endian" : "little endian");
    // Bare-CR header; float x, double y, short z; an int8 property between; ushort count, uint indices.
    std::string bytes = std::string("ply\rformat ") + (big ? "binary_big_endian" : "binary_little_endian") +
                        " 1.0\relement vertex 4\rproperty float x\rproperty char tag\rproperty double y\r"
                        "property short z\relement face 4\rproperty list ushort uint vertex_indices\r"
                        "element material 1\rproperty list uchar uchar bytes\rend_header\r";
    for (const auto& p : kTetraPoints) {
      put(bytes, float(p[0]), big);
      put(bytes, std::int8_t(-3), big);
      put(bytes, double(p[1]), big);
      put(bytes, std::int16_t(p[2]), big);
    }
    for (const auto& f : kTetraFaces) {
      put(bytes, std::uint16_t(3), big);
      for (const int i : f) put(bytes, std::uint32_t(i), big);
    }
    bytes += char(2);
    bytes += '\n';  // a data byte equal to LF right where a CRLF reader would look
    bytes += '\r';
    const auto path = dir / (big ? "big.ply" : "little.ply");
    writeBytes(path, bytes);
    const Mesh m = loadMesh(path.string());
    ASSERT_EQ(m.V.rows(), 4);
    ASSERT_EQ(m.F.rows(), 4);
    for (int v = 0; v < 4; ++v)
      for (int k = 0; k < 3; ++k) EXPECT_EQ(m.V(v, k), kTetraPoints[v][k]);
    EXPECT_DOUBLE_EQ(divergenceVolume(m), 1.0 / 6.0);
  }
  // The first data byte is 0x0A after a bare-CR end_header: it must not be taken for a line ending.
  std::string bytes =
      "ply\rformat binary_little_endian 1.0\relement vertex 4\rproperty uchar x\r"
      "property uchar y\rproperty uchar z\relement face 4\r"
      "property list uchar uchar vertex_indices\rend_header\r";
  const unsigned char points[4][3] = {{10, 0, 0}, {11, 0, 0}, {10, 1, 0}, {10, 0, 1}};
  for (const auto& p : points)
    for (const auto c : p) bytes += char(c);
  for (const auto& f : kTetraFaces) {
    bytes += char(3);
    for (const int i : f) bytes += char(i);
  }
  writeBytes(dir / "lf_first.ply", bytes);
  const Mesh m = loadMesh((dir / "lf_first.ply").string());
  EXPECT_EQ(m.V(0, 0), 10.0);
  EXPECT_DOUBLE_EQ(divergenceVolume(m), 1.0 / 6.0);
}

TEST(MeshIo, ObjIndexFormsNegativeIndicesAndWelding) {
  const auto dir = clumpkit::test::scratchDir("mesh_io_obj");
  // A unit cube where every face has its own four vertices (24 positions, as exporters with per-face
  // normals write them), in all four reference forms and with negative (relative) indices.
  std::ostringstream obj;
  obj << "# cube\nmtllib cube.mtl\no cube\nvn 0 0 1\nvt 0 0\n";
  const int quads[6][4] = {{0, 3, 2, 1}, {4, 5, 6, 7}, {0, 1, 5, 4},
                           {1, 2, 6, 5}, {2, 3, 7, 6}, {3, 0, 4, 7}};
  const double corner[8][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0},
                               {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
  const char* forms[4] = {"%d", "%d/1", "%d/1/1", "%d//1"};
  for (int q = 0; q < 6; ++q) {
    for (int k = 0; k < 4; ++k) {
      const auto& p = corner[quads[q][k]];
      obj << "v " << p[0] << ' ' << p[1] << ' ' << p[2] << "\n";
    }
    obj << "usemtl stone\nf";
    for (int k = 0; k < 4; ++k) {
      char buffer[32];
      const int index = q % 2 == 0 ? 4 * q + k + 1 : k - 4;  // absolute, or relative to the end
      std::snprintf(buffer, sizeof buffer, forms[(q + k) % 4], index);
      obj << ' ' << buffer;
    }
    obj << "\n";
  }
  writeBytes(dir / "cube.obj", obj.str());
  const Mesh m = loadMesh((dir / "cube.obj").string());
  EXPECT_EQ(m.V.rows(), 8);   // 24 positions welded
  EXPECT_EQ(m.F.rows(), 12);  // quads fan-triangulated
  EXPECT_DOUBLE_EQ(divergenceVolume(m), 1.0);
}

TEST(MeshIo, OffWithCommentsAndCountsOnTheMagicLine) {
  const auto dir = clumpkit::test::scratchDir("mesh_io_off");
  writeBytes(dir / "t.off",
             "OFF 4 4 6 # counts on the first line\n# a comment\n0 0 0\n1 0 0 0.5 0.5 0.5 1\n0 1 0\n0 0 1\n"
             "3 0 2 1\n3 0 1 3 255 0 0\n3 0 3 2\n3 1 2 3\n");
  const Mesh m = loadMesh((dir / "t.off").string());
  EXPECT_EQ(m.V.rows(), 4);
  EXPECT_EQ(m.F.rows(), 4);
  EXPECT_DOUBLE_EQ(divergenceVolume(m), 1.0 / 6.0);
}

TEST(MeshIo, BinaryStlStartingWithSolidIsReadAsBinary) {
  const auto dir = clumpkit::test::scratchDir("mesh_io_stl_solid");
  std::string bytes = "solid this header lies";
  bytes.resize(80, ' ');
  put(bytes, std::uint32_t(4));
  for (const auto& f : kTetraFaces) {
    for (int k = 0; k < 3; ++k) put(bytes, 0.0f);
    for (const int i : f)
      for (int k = 0; k < 3; ++k) put(bytes, float(kTetraPoints[i][k]));
    put(bytes, std::uint16_t(0));
  }
  writeBytes(dir / "t.stl", bytes);
  const Mesh m = loadMesh((dir / "t.stl").string());
  EXPECT_EQ(m.V.rows(), 4);
  EXPECT_EQ(m.F.rows(), 4);
  EXPECT_DOUBLE_EQ(divergenceVolume(m), 1.0 / 6.0);
}

TEST(MeshIo, OtherFormatsGoThroughAssimp) {
  const auto dir = clumpkit::test::scratchDir("mesh_io_assimp");
  // DirectX .x text: a format only assimp reads here.
  writeBytes(dir / "t.x",
             "xof 0303txt 0032\nMesh tetra {\n 4;\n 0.0;0.0;0.0;,\n 1.0;0.0;0.0;,\n 0.0;1.0;0.0;,\n"
             " 0.0;0.0;1.0;;\n 4;\n 3;0,2,1;,\n 3;0,1,3;,\n 3;0,3,2;,\n 3;1,2,3;;\n}\n");
  const Mesh m = loadMesh((dir / "t.x").string());
  EXPECT_EQ(m.F.rows(), 4);
  EXPECT_EQ(m.V.rows(), 4);
  EXPECT_NEAR(std::abs(divergenceVolume(m)), 1.0 / 6.0, 1e-7);
}

// ---------------------------------------------------------------------------------------------------
// Bad input: every class gives an Error naming the file and the problem.

TEST(MeshIoErrors, MissingEmptyAndDirectory) {
  const auto dir = clumpkit::test::scratchDir("mesh_io_errors_basic");
  expectLoadError(dir / "absent.ply", {"not found"});
  expectLoadError(dir / "absent.x", {"not found"});
  writeBytes(dir / "empty.stl", "");
  expectLoadError(dir / "empty.stl", {"empty"});
  writeBytes(dir / "empty.obj", "");
  expectLoadError(dir / "empty.obj", {"empty"});
  fs::create_directories(dir / "folder.ply");
  expectLoadError(dir / "folder.ply", {"directory"});
}

TEST(MeshIoErrors, TruncatedBinaryFiles) {
  const auto dir = clumpkit::test::scratchDir("mesh_io_errors_truncated");
  const Mesh m = icosphere(2, 1.0, Eigen::RowVector3d(3, 2, 1));
  writeMesh(m, (dir / "whole.ply").string());
  writeMesh(m, (dir / "whole.stl").string());
  const std::string ply = readBytes(dir / "whole.ply"), stl = readBytes(dir / "whole.stl");
  // Cut inside the vertices, inside the faces, and just one byte short.
  writeBytes(dir / "cut_vertices.ply", ply.substr(0, ply.find("end_header") + 11 + 100));
  expectLoadError(dir / "cut_vertices.ply", {"truncated", "vertex"});
  writeBytes(dir / "cut_faces.ply", ply.substr(0, ply.size() - 7));
  expectLoadError(dir / "cut_faces.ply", {"truncated", "face"});
  writeBytes(dir / "cut_header.ply", ply.substr(0, 40));
  expectLoadError(dir / "cut_header.ply", {"end_header"});
  writeBytes(dir / "cut.stl", stl.substr(0, stl.size() - 1));
  expectLoadError(dir / "cut.stl", {"truncated", std::to_string(m.F.rows()) + " triangles"});
  writeBytes(dir / "header_only.stl", stl.substr(0, 60));
  expectLoadError(dir / "header_only.stl", {"84"});
  // ASCII files cut short.
  WriteOptions ascii;
  ascii.ascii = true;
  writeMesh(m, (dir / "a.ply").string(), ascii);
  const std::string text = readBytes(dir / "a.ply");
  writeBytes(dir / "cut_ascii.ply", text.substr(0, text.size() - 20));
  expectLoadError(dir / "cut_ascii.ply", {"truncated"});
  writeMesh(m, (dir / "a.off").string());
  const std::string off = readBytes(dir / "a.off");
  writeBytes(dir / "cut.off", off.substr(0, off.size() / 2));
  expectLoadError(dir / "cut.off", {"truncated"});
}

TEST(MeshIoErrors, GarbageBytes) {
  const auto dir = clumpkit::test::scratchDir("mesh_io_errors_garbage");
  std::mt19937 random(7);
  std::string garbage(3000, '\0');
  for (auto& c : garbage) c = char(random() & 0xff);
  for (const char* name : {"g.ply", "g.stl", "g.obj", "g.off"}) writeBytes(dir / name, garbage);
  expectLoadError(dir / "g.ply", {"not a PLY"});
  expectLoadError(dir / "g.stl", {"binary STL"});
  expectLoadError(dir / "g.obj", {"not a text OBJ"});
  expectLoadError(dir / "g.off", {"not a text OFF"});
  // Text that is not a mesh.
  writeBytes(dir / "html.ply", "<!DOCTYPE html>\n<html><body>not a mesh</body></html>\n");
  expectLoadError(dir / "html.ply", {"not a PLY"});
  writeBytes(dir / "prose.stl", "solid but then just words\nhello there\n");
  expectLoadError(dir / "prose.stl", {"line 2", "hello"});
  writeBytes(dir / "prose.obj", "this is a letter, not a mesh\n");
  expectLoadError(dir / "prose.obj", {"no vertices and no faces"});
  writeBytes(dir / "g.x", garbage);
  expectLoadError(dir / "g.x", {"cannot read"});
}

TEST(MeshIoErrors, NonFiniteCoordinates) {
  const auto dir = clumpkit::test::scratchDir("mesh_io_errors_nan");
  writeBytes(dir / "nan.obj", "v 0 0 0\nv 1 0 0\nv 0 nan 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n");
  expectLoadError(dir / "nan.obj", {"vertex 2", "NaN"});
  writeBytes(dir / "inf.off",
             "OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 inf\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n");
  expectLoadError(dir / "inf.off", {"vertex 3", "infinite"});
  std::string bytes =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty double x\n"
      "property double y\nproperty double z\nelement face 1\n"
      "property list uchar int vertex_indices\nend_header\n";
  for (int v = 0; v < 3; ++v)
    for (int k = 0; k < 3; ++k)
      put(bytes, v == 1 && k == 2 ? std::numeric_limits<double>::quiet_NaN() : double(v == k));
  bytes += char(3);
  for (int i = 0; i < 3; ++i) put(bytes, std::int32_t(i));
  writeBytes(dir / "nan.ply", bytes);
  expectLoadError(dir / "nan.ply", {"vertex 1", "NaN"});
  writeBytes(dir / "word.obj", "v 0 0 zero\n");
  expectLoadError(dir / "word.obj", {"line 1", "zero"});
}

TEST(MeshIoErrors, IndicesOutOfRangeAndNoFaces) {
  const auto dir = clumpkit::test::scratchDir("mesh_io_errors_index");
  writeBytes(dir / "far.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99\n");
  expectLoadError(dir / "far.obj", {"face 0", "vertex 98", "out of range"});
  writeBytes(dir / "before.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -4\n");
  expectLoadError(dir / "before.obj", {"line 4", "before the first vertex"});
  writeBytes(dir / "zero.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n");
  expectLoadError(dir / "zero.obj", {"line 4"});
  writeBytes(
      dir / "far.ply",
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 -5\n");
  expectLoadError(dir / "far.ply", {"face 0", "out of range"});
  writeBytes(dir / "points.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n");
  expectLoadError(dir / "points.obj", {"no faces"});
  writeBytes(dir / "points.ply",
             "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\n"
             "end_header\n0 0 0\n");
  expectLoadError(dir / "points.ply", {"no faces"});
  writeBytes(dir / "line.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n2 0 1\n");
  expectLoadError(dir / "line.off", {"line 6", "at least 3"});
}
