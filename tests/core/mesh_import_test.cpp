// Mesh import through assimp: the six shared real meshes (counts, bodies and bounding boxes from
// ../shared/meshes/README.md), small files written here (ASCII and binary STL, PLY, OBJ), and
// malformed files that must give an error naming the file, never a crash.

#include "pliant/core/mesh_import.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "pliant/core/triangle_mesh.h"

namespace pliant::core {
namespace {

namespace fs = std::filesystem;

using Bodies = MeshImportOptions::Bodies;

constexpr double kMm = 1e-3;

// The shared mesh directory, or skip the test when it is missing.
#define PLIANT_REQUIRE_SHARED_MESHES()                                                    \
  do {                                                                                    \
    if (!fs::is_directory(PLIANT_SHARED_MESH_DIR)) {                                      \
      GTEST_SKIP() << "shared mesh directory " << PLIANT_SHARED_MESH_DIR << " not found"; \
    }                                                                                     \
  } while (0)

std::string SharedMesh(const std::string& name) {
  return (fs::path(PLIANT_SHARED_MESH_DIR) / name).string();
}

// Expects the report's bounding box extent to be `extent` (same unit as `unit_m`, m per unit)
// within `tolerance` (same unit).
void ExpectExtent(const MeshImportReport& report, const Eigen::Vector3d& extent, double unit_m,
                  double tolerance) {
  const Eigen::Vector3d measured = (report.bbox_max_m - report.bbox_min_m) / unit_m;
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(measured[k], extent[k], tolerance) << "axis " << k;
  }
}

void ExpectAllValid(const std::vector<TriangleMesh>& meshes) {
  for (std::size_t i = 0; i < meshes.size(); ++i) {
    const Status s = ValidateTriangleMesh(meshes[i]);
    EXPECT_TRUE(s.ok()) << "body " << i << ": " << s.message();
    EXPECT_EQ(meshes[i].face_normals.size(), meshes[i].triangles.size());
  }
}

int TotalTriangles(const std::vector<TriangleMesh>& meshes) {
  int n = 0;
  for (const auto& m : meshes) n += m.num_triangles();
  return n;
}

MeshImportOptions Millimetres(Bodies bodies = Bodies::kMerge) {
  MeshImportOptions o;
  o.unit_scale_m = kMm;
  o.bodies = bodies;
  return o;
}

// A fresh directory under the system temp dir, removed at the end of the test.
class MeshImportFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    const fs::path base = fs::temp_directory_path();
    for (int i = 0;; ++i) {
      dir_ = base / ("pliant_mesh_import_" + std::to_string(i));
      std::error_code ec;
      if (fs::create_directory(dir_, ec)) break;
      ASSERT_LT(i, 10000) << "cannot create a temp dir under " << base;
    }
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  std::string Write(const std::string& name, const std::string& bytes) {
    const fs::path p = dir_ / name;
    std::ofstream f(p, std::ios::binary);
    f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    return p.string();
  }
  fs::path dir_;
};

// Unit tetrahedron, outward counter-clockwise faces.
const double kTetraVertices[4][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
const int kTetraFaces[4][3] = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};

std::string AsciiFacet(const std::string& a, const std::string& b, const std::string& c) {
  return " facet normal 0 0 0\n  outer loop\n   vertex " + a + "\n   vertex " + b + "\n   vertex " +
         c + "\n  endloop\n endfacet\n";
}

std::string TetraVertex(int v) {
  return std::to_string(kTetraVertices[v][0]) + " " + std::to_string(kTetraVertices[v][1]) + " " +
         std::to_string(kTetraVertices[v][2]);
}

std::string AsciiTetraFacets() {
  std::string s;
  for (const auto& f : kTetraFaces)
    s += AsciiFacet(TetraVertex(f[0]), TetraVertex(f[1]), TetraVertex(f[2]));
  return s;
}

std::string BinaryStl(const std::vector<std::array<float, 9>>& facets, std::uint32_t count) {
  std::string s(80, '\0');
  for (int k = 0; k < 4; ++k) s.push_back(static_cast<char>((count >> (8 * k)) & 0xff));
  for (const auto& f : facets) {
    float rec[12] = {0, 0, 0};
    std::memcpy(rec + 3, f.data(), sizeof(float) * 9);
    s.append(reinterpret_cast<const char*>(rec), sizeof(rec));
    s.append(2, '\0');
  }
  return s;
}

std::vector<std::array<float, 9>> TetraFacets() {
  std::vector<std::array<float, 9>> out;
  for (const auto& f : kTetraFaces) {
    std::array<float, 9> r{};
    for (int c = 0; c < 3; ++c) {
      for (int k = 0; k < 3; ++k) r[3 * c + k] = static_cast<float>(kTetraVertices[f[c]][k]);
    }
    out.push_back(r);
  }
  return out;
}

// Signed volume (m^3) of a closed mesh: positive when its faces are counter-clockwise from outside.
double SignedVolume(const TriangleMesh& m) {
  double v = 0.0;
  for (const auto& t : m.triangles) {
    v += m.vertices_m[t[0]].dot(m.vertices_m[t[1]].cross(m.vertices_m[t[2]])) / 6.0;
  }
  return v;
}

// ---- Shared real meshes
// ---------------------------------------------------------------------------

TEST(MeshImportShared, MolarCrownFdi36MatchesReadme) {
  PLIANT_REQUIRE_SHARED_MESHES();
  std::vector<TriangleMesh> meshes;
  MeshImportReport report;
  const Status s = ImportMesh(SharedMesh("molar_crown_fdi36.obj"), Millimetres(), &meshes, &report);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(meshes.size(), 1u);
  EXPECT_EQ(meshes[0].num_triangles(), 5588);
  EXPECT_EQ(report.triangles, 5588);
  EXPECT_EQ(report.num_dropped(), 0);
  EXPECT_EQ(report.source_format, "obj");
  ExpectExtent(report, {11.8, 6.9, 12.1}, kMm, 0.1);
  ExpectAllValid(meshes);
}

TEST(MeshImportShared, CrownWithDebrisSplitsIntoCrownAndSixTriangleShell) {
  PLIANT_REQUIRE_SHARED_MESHES();
  const std::string path = SharedMesh("molar_crown_fdi47_with_debris.obj");
  std::vector<TriangleMesh> merged;
  MeshImportReport merged_report;
  ASSERT_TRUE(ImportMesh(path, Millimetres(), &merged, &merged_report).ok());
  ASSERT_EQ(merged.size(), 1u);
  EXPECT_EQ(merged[0].num_triangles(), 5604);
  ExpectExtent(merged_report, {11.4, 6.1, 10.8}, kMm, 0.1);

  std::vector<TriangleMesh> split;
  MeshImportReport report;
  const Status s = ImportMesh(path, Millimetres(Bodies::kSplitConnected), &split, &report);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(split.size(), 2u);
  EXPECT_EQ(report.bodies, 2);
  EXPECT_EQ(split[0].num_triangles(), 5598);
  EXPECT_EQ(split[1].num_triangles(), 6);
  EXPECT_EQ(TotalTriangles(split), 5604);
  ExpectAllValid(split);
}

TEST(MeshImportShared, LowerArchSplitsIntoFourteenCrowns) {
  PLIANT_REQUIRE_SHARED_MESHES();
  std::vector<TriangleMesh> split;
  MeshImportReport report;
  const Status s = ImportMesh(SharedMesh("lower_arch_14_crowns.obj"),
                              Millimetres(Bodies::kSplitConnected), &split, &report);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(split.size(), 14u);
  EXPECT_EQ(TotalTriangles(split), 83262);
  EXPECT_EQ(report.triangles, 83262);
  for (std::size_t i = 1; i < split.size(); ++i) {
    EXPECT_GE(split[i - 1].num_triangles(), split[i].num_triangles()) << "body " << i;
  }
  ExpectExtent(report, {62.1, 11.7, 44.8}, kMm, 0.1);
  ExpectAllValid(split);
}

TEST(MeshImportShared, OpenAortaBinaryStlMatchesReadme) {
  PLIANT_REQUIRE_SHARED_MESHES();
  std::vector<TriangleMesh> meshes;
  MeshImportReport report;
  const Status s =
      ImportMesh(SharedMesh("descending_aorta_open_mm.stl"), Millimetres(), &meshes, &report);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(meshes.size(), 1u);
  EXPECT_EQ(meshes[0].num_triangles(), 7930);
  EXPECT_EQ(report.source_format, "stl-binary");
  // The README gives whole millimetres here.
  ExpectExtent(report, {47, 199, 73}, kMm, 0.5);
  ExpectAllValid(meshes);
}

TEST(MeshImportShared, VasculatureGlbInMetresMatchesReadme) {
  PLIANT_REQUIRE_SHARED_MESHES();
  std::vector<TriangleMesh> meshes;
  MeshImportReport report;
  const Status s =
      ImportMesh(SharedMesh("vasculature_female.glb"), MeshImportOptions{}, &meshes, &report);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(meshes.size(), 1u);
  EXPECT_EQ(meshes[0].num_triangles(), 218216);
  EXPECT_EQ(report.meshes_in_file, 78);
  EXPECT_EQ(report.source_format, "glb");
  // The README rounds to centimetres here (0.20 x 0.58 x 0.17 m; measured 0.19498 m in x).
  ExpectExtent(report, {0.20, 0.58, 0.17}, 1.0, 0.0051);
  ExpectAllValid(meshes);
}

TEST(MeshImportShared, FemurBinaryStlMatchesReadme) {
  PLIANT_REQUIRE_SHARED_MESHES();
  std::vector<TriangleMesh> meshes;
  MeshImportReport report;
  const Status s = ImportMesh(SharedMesh("femur.stl"), Millimetres(), &meshes, &report);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(meshes.size(), 1u);
  EXPECT_EQ(meshes[0].num_triangles(), 20308);
  EXPECT_EQ(report.num_dropped(), 0);
  ExpectExtent(report, {109, 72, 414}, kMm, 0.5);
  ExpectAllValid(meshes);
}

// ---- Small files written here
// ----------------------------------------------------------------------

TEST_F(MeshImportFiles, AsciiStlTetrahedronImportsWithWeldedVertices) {
  const std::string path =
      Write("tetra.stl", "solid tetra\n" + AsciiTetraFacets() + "endsolid tetra\n");
  std::vector<TriangleMesh> meshes;
  MeshImportReport report;
  const Status s = ImportMesh(path, MeshImportOptions{}, &meshes, &report);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(meshes.size(), 1u);
  EXPECT_EQ(meshes[0].num_triangles(), 4);
  EXPECT_EQ(meshes[0].num_vertices(), 4);
  EXPECT_EQ(report.source_format, "stl-ascii");
  EXPECT_EQ(report.vertices_read, 12);
  ExpectAllValid(meshes);
  // Outward orientation survives: positive volume, and the normal of face (0,2,1) is -z.
  EXPECT_NEAR(SignedVolume(meshes[0]), 1.0 / 6.0, 1e-12);
  EXPECT_LT(meshes[0].face_normals[0].z(), -0.99);
}

TEST_F(MeshImportFiles, BinaryStlTetrahedronScalesToMetres) {
  const std::string path = Write("tetra_bin.stl", BinaryStl(TetraFacets(), 4));
  std::vector<TriangleMesh> meshes;
  MeshImportReport report;
  const Status s = ImportMesh(path, Millimetres(), &meshes, &report);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(meshes.size(), 1u);
  EXPECT_EQ(meshes[0].num_triangles(), 4);
  EXPECT_EQ(meshes[0].num_vertices(), 4);
  EXPECT_EQ(report.source_format, "stl-binary");
  ExpectExtent(report, {1, 1, 1}, kMm, 1e-9);
}

TEST_F(MeshImportFiles, PlyTetrahedronImports) {
  std::string ply =
      "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
      "property float z\nelement face 4\nproperty list uchar int vertex_indices\nend_header\n";
  for (int v = 0; v < 4; ++v) ply += TetraVertex(v) + "\n";
  for (const auto& f : kTetraFaces) {
    ply += "3 " + std::to_string(f[0]) + " " + std::to_string(f[1]) + " " + std::to_string(f[2]) +
           "\n";
  }
  const std::string path = Write("tetra.ply", ply);
  std::vector<TriangleMesh> meshes;
  MeshImportReport report;
  const Status s = ImportMesh(path, MeshImportOptions{}, &meshes, &report);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(meshes.size(), 1u);
  EXPECT_EQ(meshes[0].num_triangles(), 4);
  EXPECT_EQ(meshes[0].num_vertices(), 4);
  EXPECT_EQ(report.source_format, "ply");
  ExpectAllValid(meshes);
}

TEST_F(MeshImportFiles, PlyFaceIndexOutOfRangeIsDroppedAndCounted) {
  const std::string ply =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n"
      "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n3 0 1 9\n";
  std::vector<TriangleMesh> meshes;
  MeshImportReport report;
  const Status s = ImportMesh(Write("bad_index.ply", ply), MeshImportOptions{}, &meshes, &report);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(meshes.size(), 1u);
  EXPECT_EQ(meshes[0].num_triangles(), 1);
  EXPECT_EQ(report.dropped_index_out_of_range, 1);
  ASSERT_EQ(report.dropped.size(), 1u);
  EXPECT_EQ(report.dropped[0].face, 1);
  EXPECT_EQ(report.dropped[0].reason, DroppedTriangleReason::kIndexOutOfRange);
}

TEST_F(MeshImportFiles, GltfNodeTransformsAreAppliedAndMirrorsKeepOrientation) {
  // One tetrahedron mesh placed twice: under a translated parent with a scaled child, and mirrored.
  std::string bin;
  for (const auto& v : kTetraVertices) {
    for (double c : v) {
      const float f = static_cast<float>(c);
      bin.append(reinterpret_cast<const char*>(&f), sizeof(f));
    }
  }
  for (const auto& f : kTetraFaces) {
    for (int c : f) {
      const std::uint16_t i = static_cast<std::uint16_t>(c);
      bin.append(reinterpret_cast<const char*>(&i), sizeof(i));
    }
  }
  Write("tetra.bin", bin);
  const std::string gltf = R"({"asset": {"version": "2.0"}, "scene": 0,
    "scenes": [{"nodes": [0, 1]}],
    "nodes": [{"translation": [10, 0, 0], "children": [2]}, {"mesh": 0, "scale": [-1, 1, 1]},
              {"mesh": 0, "scale": [2, 2, 2]}],
    "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
    "buffers": [{"uri": "tetra.bin", "byteLength": 72}],
    "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 48},
                    {"buffer": 0, "byteOffset": 48, "byteLength": 24}],
    "accessors": [{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
                   "min": [0, 0, 0], "max": [1, 1, 1]},
                  {"bufferView": 1, "componentType": 5123, "count": 12, "type": "SCALAR"}]})";
  const std::string path = Write("scene.gltf", gltf);
  std::vector<TriangleMesh> meshes;
  MeshImportReport report;
  MeshImportOptions options;
  options.bodies = Bodies::kSplitConnected;
  const Status s = ImportMesh(path, options, &meshes, &report);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(report.source_format, "gltf");
  EXPECT_EQ(report.meshes_in_file, 1);
  EXPECT_EQ(report.mesh_instances, 2);
  ASSERT_EQ(meshes.size(), 2u);
  EXPECT_EQ(report.bbox_min_m, Eigen::Vector3d(-1, 0, 0));
  EXPECT_EQ(report.bbox_max_m, Eigen::Vector3d(12, 2, 2));
  double volumes[2] = {SignedVolume(meshes[0]), SignedVolume(meshes[1])};
  if (volumes[0] > volumes[1]) std::swap(volumes[0], volumes[1]);
  EXPECT_NEAR(volumes[0], 1.0 / 6.0, 1e-12);
  EXPECT_NEAR(volumes[1], 8.0 / 6.0, 1e-12);
}

TEST_F(MeshImportFiles, ObjQuadIsTriangulated) {
  const std::string path = Write("quad.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n");
  std::vector<TriangleMesh> meshes;
  MeshImportReport report;
  const Status s = ImportMesh(path, MeshImportOptions{}, &meshes, &report);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(report.faces_read, 1);
  EXPECT_EQ(report.triangles_read, 2);
  ASSERT_EQ(meshes.size(), 1u);
  EXPECT_EQ(meshes[0].num_triangles(), 2);
}

TEST_F(MeshImportFiles, NanAndDegenerateFacetsAreDroppedAndCounted) {
  const std::string path = Write(
      "scan.stl", "solid scan\n" + AsciiTetraFacets() + AsciiFacet("0 0 0", "nan 0 0", "0 0 2") +
                      AsciiFacet("0 0 0", "1 0 0", "2 0 0") + "endsolid scan\n");
  std::vector<TriangleMesh> meshes;
  MeshImportReport report;
  const Status s = ImportMesh(path, MeshImportOptions{}, &meshes, &report);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(meshes.size(), 1u);
  EXPECT_EQ(meshes[0].num_triangles(), 4);
  EXPECT_EQ(report.dropped_non_finite, 1);
  EXPECT_EQ(report.dropped_zero_area, 1);
  ASSERT_EQ(report.dropped.size(), 2u);
  ExpectAllValid(meshes);
}

TEST_F(MeshImportFiles, SplitSeparatesTwoDisjointTetrahedra) {
  std::string facets = AsciiTetraFacets();
  for (const auto& f : kTetraFaces) {
    std::string v[3];
    for (int c = 0; c < 3; ++c) {
      v[c] = std::to_string(kTetraVertices[f[c]][0] + 5) + " " +
             std::to_string(kTetraVertices[f[c]][1]) + " " +
             std::to_string(kTetraVertices[f[c]][2]);
    }
    facets += AsciiFacet(v[0], v[1], v[2]);
  }
  const std::string path = Write("two.stl", "solid two\n" + facets + "endsolid two\n");
  std::vector<TriangleMesh> meshes;
  MeshImportReport report;
  ASSERT_TRUE(ImportMesh(path, Millimetres(Bodies::kSplitConnected), &meshes, &report).ok());
  ASSERT_EQ(meshes.size(), 2u);
  EXPECT_EQ(meshes[0].num_triangles(), 4);
  EXPECT_EQ(meshes[1].num_triangles(), 4);
  EXPECT_EQ(meshes[0].num_vertices(), 4);
}

// ---- Malformed input: an error naming the file and the rule, never a crash
// -------------------------

// Imports `path`, expects failure whose message contains the file name and `rule`.
void ExpectImportError(const std::string& path, const std::string& rule) {
  std::vector<TriangleMesh> meshes;
  MeshImportReport report;
  const Status s = ImportMesh(path, Millimetres(), &meshes, &report);
  ASSERT_FALSE(s.ok()) << path;
  EXPECT_NE(s.message().find(fs::path(path).filename().string()), std::string::npos) << s.message();
  EXPECT_NE(s.message().find(rule), std::string::npos) << s.message();
  EXPECT_TRUE(meshes.empty());
}

TEST_F(MeshImportFiles, EmptyFileRejected) {
  ExpectImportError(Write("empty.stl", ""), "cannot read (empty file)");
}

TEST_F(MeshImportFiles, TruncatedBinaryStlRejected) {
  std::string bytes = BinaryStl(TetraFacets(), 12);
  ExpectImportError(Write("truncated.stl", bytes), "cannot read (assimp: ");
  bytes.resize(60);
  ExpectImportError(Write("header_only.stl", bytes), "cannot read (assimp: ");
}

TEST_F(MeshImportFiles, GarbageTextWithStlExtensionRejected) {
  ExpectImportError(Write("garbage.stl", "this is not a mesh, just some text\nsecond line\n"),
                    "cannot read (assimp: ");
}

TEST_F(MeshImportFiles, ObjFaceIndexOutOfRangeRejected) {
  ExpectImportError(Write("bad_index.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n"),
                    "cannot read (assimp: OBJ: vertex index out of range)");
}

TEST_F(MeshImportFiles, ObjWithoutFacesRejected) {
  ExpectImportError(Write("points.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n"), "no triangles");
}

TEST_F(MeshImportFiles, AllNanStlRejectedNamingTheDrops) {
  ExpectImportError(
      Write("nan.stl", "solid n\n" + AsciiFacet("0 0 0", "nan 0 0", "0 1 0") + "endsolid n\n"),
      "no usable triangles (1 dropped: 1 non-finite vertex)");
}

TEST_F(MeshImportFiles, DirectoryMissingFileAndUnknownFormatRejected) {
  ExpectImportError(dir_.string(), "cannot read (a directory, not a file)");
  ExpectImportError((dir_ / "missing.stl").string(), "cannot read (no such file)");
  ExpectImportError(Write("mesh.xyz", "1 2 3\n"), "cannot read (assimp: ");
}

// ---- The sandbox: hostile files for the third-party parser (issue 14, items 2-5) ----------------

// The PLY header of a triangle (three float vertices, one face) in `format`, without end_header.
std::string PlyTriangleHeader(const std::string& format, const std::string& vertices = "3") {
  return "ply\nformat " + format + " 1.0\nelement vertex " + vertices +
         "\nproperty float x\nproperty float y\nproperty float z\nelement face 1\n"
         "property list uchar int vertex_indices\n";
}

MeshImportOptions Unscreened(double wall_s = 120.0, std::int64_t memory_bytes = 0) {
  MeshImportOptions o = Millimetres();
  o.sandbox.screen_headers = false;
  o.sandbox.wall_limit_s = wall_s;
  o.sandbox.cpu_limit_s = wall_s;
  o.sandbox.memory_limit_bytes = memory_bytes;
  return o;
}

void ExpectImportErrorWith(const std::string& path, const MeshImportOptions& options,
                           const std::vector<std::string>& any_of) {
  std::vector<TriangleMesh> meshes;
  const Status s = ImportMesh(path, options, &meshes, nullptr);
  ASSERT_FALSE(s.ok()) << path;
  EXPECT_EQ(s.message().rfind(path + ": ", 0), 0u) << s.message();
  bool found = false;
  for (const std::string& a : any_of) found = found || s.message().find(a) != std::string::npos;
  EXPECT_TRUE(found) << s.message();
  EXPECT_TRUE(meshes.empty());
}

// Item 2: assimp 5.2's ai_assert aborts the process on a face whose count is -inf; the abort
// now happens in the child and comes back as an error.
TEST_F(MeshImportFiles, PlyFaceCountThatIsNotAnIntegerIsAnErrorNotAnAbort) {
  const std::string path = Write("minus_inf.ply", PlyTriangleHeader("ascii") +
                                                      "end_header\n0 0 0\n1 0 0\n0 1 0\n"
                                                      "-inf 0 1 2\n");
  // Debian 12's assimp aborts (SIGABRT); a fixed assimp would refuse the file itself.
  ExpectImportErrorWith(path, Millimetres(),
                        {"the mesh importer crashed (Aborted, signal 6)", "cannot read (assimp: "});
  // Found while writing the screen's tests: a binary face of zero indices (a list count of 0,
  // which the header cannot rule out) aborts assimp 5.2 the same way.
  const std::string zero = Write("zero_face.ply", PlyTriangleHeader("binary_little_endian") +
                                                      "end_header\n" + std::string(40, '\0'));
  ExpectImportErrorWith(zero, Millimetres(),
                        {"the mesh importer crashed (Aborted, signal 6)", "cannot read (assimp: ",
                         "no usable triangles", "no triangles"});
}

// Item 3: a binary header without end_header, a few hundred bytes (assimp crashes) or 20 KB
// (assimp hangs) after it.
TEST_F(MeshImportFiles, BinaryPlyHeaderWithoutEndHeaderIsRefusedByTheScreen) {
  std::string body(300, '\0');
  for (std::size_t i = 0; i < body.size(); ++i) body[i] = static_cast<char>((i * 37 + 11) & 0xff);
  const std::string short_path =
      Write("no_end_short.ply", PlyTriangleHeader("binary_little_endian") + body);
  ExpectImportError(short_path, "not a valid PLY file (");
  const std::string long_path = Write("no_end_long.ply", PlyTriangleHeader("binary_little_endian") +
                                                             std::string(20000, '\0'));
  ExpectImportError(long_path, "not a valid PLY file (its header has no end_header line)");
  // Behind the screen, the child process is the net: a crash or the deadline, never this process.
  ExpectImportErrorWith(short_path, Unscreened(2.0),
                        {"the mesh importer crashed", "the mesh importer did not finish within",
                         "the mesh importer used more than", "cannot read (assimp: "});
  ExpectImportErrorWith(long_path, Unscreened(2.0),
                        {"the mesh importer crashed", "the mesh importer did not finish within 2 s",
                         "the mesh importer used more than", "cannot read (assimp: "});
}

// Item 4: an ASCII header without end_header (the 21 bytes "ply\nformat ascii 1.0\n", or a header
// cut at 100 bytes) made assimp loop forever.
TEST_F(MeshImportFiles, AsciiPlyHeaderWithoutEndHeaderIsRefusedNotLoopedOn) {
  const std::string tiny = Write("tiny.ply", "ply\nformat ascii 1.0\n");
  ExpectImportError(tiny, "not a valid PLY file (its header has no end_header line)");
  const std::string cut =
      Write("cut.ply", (PlyTriangleHeader("ascii") + "end_header\n").substr(0, 100));
  ExpectImportError(cut, "not a valid PLY file (its header has no end_header line)");
  ExpectImportErrorWith(tiny, Unscreened(1.0),
                        {"the mesh importer did not finish within 1 s",
                         "the mesh importer used more than 1 s of CPU time"});
}

// Item 5: an element count the file cannot hold made assimp allocate without bound.
TEST_F(MeshImportFiles, PlyElementCountLargerThanTheFileIsRefused) {
  const std::string triangle = "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  const std::string billion = Write("billion.ply", PlyTriangleHeader("ascii", "1000000000") + triangle);
  ExpectImportError(billion,
                    "not a valid PLY file (element vertex declares 1000000000 entries, which need "
                    "at least 6000000000 bytes, but the file has 26 bytes after its header)");
  ExpectImportError(Write("huge.ply", PlyTriangleHeader("ascii", "99999999999") + triangle),
                    "not a valid PLY file (header line 3: the count of element vertex must be an "
                    "integer from 0 to 2147483647 (got 99999999999))");
  // Behind the screen the memory limit holds: 256 MiB for the parser, refused, not grown.
  ExpectImportErrorWith(billion, Unscreened(60.0, std::int64_t{256} << 20),
                        {"the mesh importer needed more than 256 MiB of memory",
                         "the mesh importer crashed", "cannot read (assimp: "});
}

TEST_F(MeshImportFiles, PlyHeaderScreenNamesEachRule) {
  const std::string triangle = "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  ExpectImportError(Write("magic.ply", "plx\nformat ascii 1.0\n" + triangle),
                    "not a valid PLY file (it does not start with the line \"ply\")");
  ExpectImportError(Write("format.ply", "ply\nformat text 1.0\n" + triangle),
                    "header line 2: the format must be ascii, binary_little_endian or "
                    "binary_big_endian");
  std::string h = PlyTriangleHeader("ascii");
  ExpectImportError(Write("type.ply", h.replace(h.find("float y"), 5, "real") + triangle),
                    "header line 5: a property is \"property TYPE NAME\" with a PLY type");
  h = PlyTriangleHeader("ascii");
  ExpectImportError(Write("list.ply", h.replace(h.find("uchar int"), 5, "float") + triangle),
                    "header line 8: the count type of list vertex_indices must be an integer type "
                    "(got float)");
  h = PlyTriangleHeader("ascii", "-3");
  ExpectImportError(Write("negative.ply", h + triangle),
                    "the count of element vertex must be an integer from 0 to 2147483647 (got -3)");
  ExpectImportError(Write("keyword.ply", PlyTriangleHeader("ascii") + "elephant 3\n" + triangle),
                    "header line 9: unknown keyword \"elephant\"");
  ExpectImportError(Write("long.ply", "ply\nformat ascii 1.0\n" +
                                          std::string(70000, 'c').insert(0, "comment ") + "\n" +
                                          triangle),
                    "no end_header line within its first 64 KiB");
  // A binary body shorter than its fixed sizes: 3 x 12 vertex bytes before the faces.
  ExpectImportError(Write("short.ply", PlyTriangleHeader("binary_little_endian") + "end_header\n" +
                                           std::string(30, '\0')),
                    "element vertex declares 3 entries, which need at least 36 bytes, but the "
                    "file has 30 bytes after its header");
  // Comments, obj_info, CRLF line ends and a second format version are all PLY and pass.
  std::string ok = "ply\r\nformat ascii 1.0\r\ncomment scanner X\r\nobj_info v2\r\n";
  ok += "element vertex 3\r\nproperty float x\r\nproperty float y\r\nproperty float z\r\n";
  ok += "element face 1\r\nproperty list uchar int vertex_indices\r\n" + triangle;
  std::vector<TriangleMesh> meshes;
  const Status s = ImportMesh(Write("ok.ply", ok), MeshImportOptions{}, &meshes, nullptr);
  EXPECT_TRUE(s.ok()) << s.message();
}

// The isolated import hands back exactly what the in-process one computes: every vertex, index
// and normal bit for bit, and the whole report, for the shipped real meshes.
TEST(MeshImportSandbox, IsolatedImportIsBitIdenticalToInProcess) {
  PLIANT_REQUIRE_SHARED_MESHES();
  int compared = 0;
  for (const char* name : {"molar_crown_fdi36.obj", "molar_crown_fdi47_with_debris.obj",
                           "lower_arch_14_crowns.obj", "descending_aorta_open_mm.stl",
                           "femur.stl", "vasculature_female.glb"}) {
    const std::string path = SharedMesh(name);
    ASSERT_TRUE(fs::exists(path)) << path;
    MeshImportOptions o = Millimetres(Bodies::kSplitConnected);
    std::vector<TriangleMesh> isolated;
    std::vector<TriangleMesh> direct;
    MeshImportReport ri;
    MeshImportReport rd;
    ASSERT_TRUE(ImportMesh(path, o, &isolated, &ri).ok()) << path;
    o.sandbox.isolate = false;
    ASSERT_TRUE(ImportMesh(path, o, &direct, &rd).ok()) << path;
    ASSERT_EQ(isolated.size(), direct.size()) << path;
    for (std::size_t b = 0; b < direct.size(); ++b) {
      const TriangleMesh& a = isolated[b];
      const TriangleMesh& d = direct[b];
      ASSERT_EQ(a.triangles, d.triangles) << path;
      ASSERT_EQ(a.vertices_m.size(), d.vertices_m.size()) << path;
      EXPECT_EQ(0, std::memcmp(a.vertices_m.data(), d.vertices_m.data(),
                               a.vertices_m.size() * sizeof(Eigen::Vector3d)));
      EXPECT_EQ(0, std::memcmp(a.vertex_normals.data(), d.vertex_normals.data(),
                               a.vertex_normals.size() * sizeof(Eigen::Vector3d)));
      EXPECT_EQ(0, std::memcmp(a.face_normals.data(), d.face_normals.data(),
                               a.face_normals.size() * sizeof(Eigen::Vector3d)));
      EXPECT_EQ(0, std::memcmp(a.edge_normals.data(), d.edge_normals.data(),
                               a.edge_normals.size() * sizeof(Eigen::Vector3d)));
    }
    EXPECT_EQ(ri.source_format, rd.source_format);
    EXPECT_EQ(ri.importer, rd.importer);
    EXPECT_EQ(ri.meshes_in_file, rd.meshes_in_file);
    EXPECT_EQ(ri.mesh_instances, rd.mesh_instances);
    EXPECT_EQ(ri.faces_read, rd.faces_read);
    EXPECT_EQ(ri.vertices_read, rd.vertices_read);
    EXPECT_EQ(ri.triangles_read, rd.triangles_read);
    EXPECT_EQ(ri.vertices_after_join, rd.vertices_after_join);
    EXPECT_EQ(ri.triangles, rd.triangles);
    EXPECT_EQ(ri.vertices, rd.vertices);
    EXPECT_EQ(ri.bodies, rd.bodies);
    EXPECT_EQ(ri.body_triangles, rd.body_triangles);
    EXPECT_EQ(ri.bbox_min_m, rd.bbox_min_m);
    EXPECT_EQ(ri.bbox_max_m, rd.bbox_max_m);
    EXPECT_EQ(ri.num_dropped(), rd.num_dropped());
    ASSERT_EQ(ri.dropped.size(), rd.dropped.size());
    for (std::size_t k = 0; k < rd.dropped.size(); ++k) {
      EXPECT_EQ(ri.dropped[k].mesh, rd.dropped[k].mesh);
      EXPECT_EQ(ri.dropped[k].face, rd.dropped[k].face);
      EXPECT_EQ(ri.dropped[k].reason, rd.dropped[k].reason);
    }
    ++compared;
  }
  EXPECT_EQ(compared, 6);
}

// A limit too small for a real mesh is an error naming the limit, not a crash of this process.
TEST(MeshImportSandbox, AMemoryLimitBelowWhatTheMeshNeedsIsAnError) {
  PLIANT_REQUIRE_SHARED_MESHES();
  const std::string path = SharedMesh("femur.stl");
  MeshImportOptions o = Millimetres();
  o.sandbox.memory_limit_bytes = std::int64_t{1} << 20;
  std::vector<TriangleMesh> meshes;
  const Status s = ImportMesh(path, o, &meshes, nullptr);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("the mesh importer needed more than 1 MiB of memory"),
            std::string::npos)
      << s.message();
  o.sandbox.wall_limit_s = 0.0;
  EXPECT_NE(ImportMesh(path, o, &meshes, nullptr).message().find("wall_limit_s"),
            std::string::npos);
}

TEST(MeshImportOptions, NonPositiveOrNonFiniteScaleRejected) {
  std::vector<TriangleMesh> meshes;
  MeshImportOptions o;
  o.unit_scale_m = -1.0;
  Status s = ImportMesh("x.stl", o, &meshes, nullptr);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("unit_scale_m must be a finite number > 0 (got -1)"),
            std::string::npos)
      << s.message();
  o.unit_scale_m = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(ImportMesh("x.stl", o, &meshes, nullptr).ok());
  o.unit_scale_m = 0.0;
  EXPECT_FALSE(ImportMesh("x.stl", o, &meshes, nullptr).ok());
}

}  // namespace
}  // namespace pliant::core
