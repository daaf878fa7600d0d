// The baked mesh file: a save/load round trip is bit-identical (arrays and query results), the
// file layout is the one baked_mesh.h documents, and every damaged file (truncated at every offset,
// bad magic, version, sizes, checksum, random byte flips with the checksum recomputed, huge counts,
// each structural rule) is rejected with an error naming the file and the rule, never a crash.
// Also TriangleBvh::Restore, which the load uses to accept a stored tree.

#include "pliant/core/baked_mesh.h"

#include <gtest/gtest.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "pliant/core/mesh_bake.h"
#include "pliant/core/mesh_import.h"
#include "procedural_meshes.h"

namespace pliant::core {
namespace {

namespace fs = std::filesystem;

// ---- Helpers -------------------------------------------------------------------------------

CollisionBody MakeBody(const TriangleMesh& mesh, bool closed) {
  CollisionBody body;
  body.mesh = mesh;
  body.bvh.Build(body.mesh);
  body.sphere = RitterSphere(body.mesh.vertices_m);
  body.closed = closed;
  return body;
}

// Metadata consistent with the bodies.
BakedMesh MakeBaked(std::vector<CollisionBody> bodies) {
  BakedMesh baked;
  baked.bodies = std::move(bodies);
  BakedMeshInfo& info = baked.info;
  info.source_file = "test.stl";
  info.source_format = "stl-binary";
  info.unit_scale_m = 1e-3;
  info.closed = true;
  for (const CollisionBody& b : baked.bodies) {
    info.triangles += b.mesh.num_triangles();
    info.vertices += b.mesh.num_vertices();
    info.closed = info.closed && b.closed;
  }
  info.input_triangles = info.triangles + 6;
  info.components = static_cast<int>(baked.bodies.size());
  info.boundary_edges = info.closed ? 0 : 40;
  info.holes_found = 2;
  info.holes_filled = 1;
  info.self_intersections = 3;
  info.hausdorff_error_m = 1.25e-5;
  info.repairs = {{"remove_debris", 1, "removed 1 component of 6 triangles"},
                  {"fill_holes", 1, "filled 1 hole of 12 edges"}};
  return baked;
}

// A sphere (closed) and an open grid: two bodies.
BakedMesh TwoBodies() {
  return MakeBaked(
      {MakeBody(test::Icosphere(3, 0.01), true), MakeBody(test::FlatGrid(6, 0.002), false)});
}

// Each test gets its own directory.
class BakedMeshFile : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() / ("pliant_baked_mesh_test_" + std::to_string(getpid())) /
           info->name();
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
    fs::remove(dir_.parent_path(), ec);  // only once empty
  }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }
  fs::path dir_;
};

std::string ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

void WriteBytes(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
}

std::uint32_t GetU32(const std::string& b, size_t at) {
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i)
    v |= static_cast<std::uint32_t>(static_cast<unsigned char>(b[at + i])) << (8 * i);
  return v;
}

void PutU32(std::string* b, size_t at, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) (*b)[at + i] = static_cast<char>((v >> (8 * i)) & 0xffu);
}

void PutF64(std::string* b, size_t at, double v) {
  std::uint64_t bits;
  std::memcpy(&bits, &v, sizeof(bits));
  for (int i = 0; i < 8; ++i) (*b)[at + i] = static_cast<char>((bits >> (8 * i)) & 0xffu);
}

// Recomputes the header's CRC over the payload, so that the structural checks are reached.
void FixChecksum(std::string* b) {
  const auto* p = reinterpret_cast<const Bytef*>(b->data()) + kBakedMeshHeaderBytes;
  const uLong crc =
      crc32(crc32(0L, Z_NULL, 0), p, static_cast<uInt>(b->size() - kBakedMeshHeaderBytes));
  PutU32(b, 32, static_cast<std::uint32_t>(crc));
}

// Offsets of the fields of the first body (the design note's tables).
struct BodyLayout {
  size_t start, vertices, triangles, face_normals, vertex_normals, edge_normals, nodes, order,
      boxes, end;
};

size_t MetadataBytes(const BakedMeshInfo& info) {
  size_t n = 4 + info.source_file.size() + 4 + info.source_format.size() + 8 + 8 * 4 + 4 + 8 + 4;
  for (const BakeRepair& r : info.repairs) n += 4 + r.kind.size() + 4 + 4 + r.detail.size();
  return n;
}

BodyLayout FirstBodyLayout(const BakedMesh& m) {
  const CollisionBody& b = m.bodies[0];
  const size_t nv = b.mesh.vertices_m.size(), nt = b.mesh.triangles.size(),
               nn = b.bvh.nodes().size();
  BodyLayout l;
  l.start = kBakedMeshHeaderBytes + MetadataBytes(m.info);
  l.vertices = l.start + 48;
  l.triangles = l.vertices + 24 * nv;
  l.face_normals = l.triangles + 12 * nt;
  l.vertex_normals = l.face_normals + 24 * nt;
  l.edge_normals = l.vertex_normals + 24 * nv;
  l.nodes = l.edge_normals + 72 * nt;
  l.order = l.nodes + 56 * nn;
  l.boxes = l.order + 4 * nt;
  l.end = l.boxes + 48 * nt;
  return l;
}

template <typename T>
bool SameBytes(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() &&
         (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}

bool SameNodes(const std::vector<TriangleBvhNode>& a, const std::vector<TriangleBvhNode>& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    if (std::memcmp(a[i].lower_m.data(), b[i].lower_m.data(), 24) != 0 ||
        std::memcmp(a[i].upper_m.data(), b[i].upper_m.data(), 24) != 0 ||
        a[i].first != b[i].first || a[i].count != b[i].count) {
      return false;
    }
  }
  return true;
}

bool SameBits(double a, double b) { return std::memcmp(&a, &b, sizeof(a)) == 0; }

void ExpectBodiesBitIdentical(const CollisionBody& a, const CollisionBody& b) {
  EXPECT_TRUE(SameBytes(a.mesh.vertices_m, b.mesh.vertices_m));
  EXPECT_TRUE(SameBytes(a.mesh.triangles, b.mesh.triangles));
  EXPECT_TRUE(SameBytes(a.mesh.face_normals, b.mesh.face_normals));
  EXPECT_TRUE(SameBytes(a.mesh.vertex_normals, b.mesh.vertex_normals));
  EXPECT_TRUE(SameBytes(a.mesh.edge_normals, b.mesh.edge_normals));
  EXPECT_TRUE(SameNodes(a.bvh.nodes(), b.bvh.nodes()));
  EXPECT_TRUE(SameBytes(a.bvh.triangle_order(), b.bvh.triangle_order()));
  EXPECT_TRUE(SameBytes(a.bvh.triangle_lower_m(), b.bvh.triangle_lower_m()));
  EXPECT_TRUE(SameBytes(a.bvh.triangle_upper_m(), b.bvh.triangle_upper_m()));
  EXPECT_EQ(a.bvh.depth(), b.bvh.depth());
  EXPECT_TRUE(
      SameBytes(std::vector<double>(a.sphere.center_m.data(), a.sphere.center_m.data() + 3),
                std::vector<double>(b.sphere.center_m.data(), b.sphere.center_m.data() + 3)));
  EXPECT_TRUE(SameBits(a.sphere.radius_m, b.sphere.radius_m));
  EXPECT_EQ(a.closed, b.closed);
}

// FindClosestTriangle and FindTrianglesNearSegment on `n` random segments around the body give
// bit-identical answers on both bodies; returns how many segments found a triangle.
int ExpectSameQueries(const CollisionBody& a, const CollisionBody& b, int n, unsigned seed) {
  std::mt19937 rng(seed);
  const double r = a.sphere.radius_m;
  std::uniform_real_distribution<double> u(-1.5 * r, 1.5 * r);
  auto point = [&]() -> Eigen::Vector3d {
    const Eigen::Vector3d x(u(rng), u(rng), u(rng));
    return x + a.sphere.center_m;
  };
  int hits = 0;
  std::vector<int> near_a(64), near_b(64);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d p = point();
    const Eigen::Vector3d q = p + 0.2 * (point() - a.sphere.center_m);
    int ta = -1, tb = -1;
    SegmentTriangleClosest ca, cb;
    const bool fa = a.bvh.FindClosestTriangle(a.mesh, p, q, r, &ta, &ca);
    const bool fb = b.bvh.FindClosestTriangle(b.mesh, p, q, r, &tb, &cb);
    EXPECT_EQ(fa, fb);
    EXPECT_EQ(ta, tb);
    EXPECT_TRUE(SameBits(ca.distance_m, cb.distance_m)) << ca.distance_m << " vs " << cb.distance_m;
    EXPECT_TRUE(SameBits(ca.segment_t, cb.segment_t));
    EXPECT_EQ(std::memcmp(ca.point_on_triangle_m.data(), cb.point_on_triangle_m.data(), 24), 0);
    EXPECT_EQ(ca.feature, cb.feature);
    EXPECT_EQ(ca.feature_index, cb.feature_index);
    hits += fa ? 1 : 0;
    const int na = a.bvh.FindTrianglesNearSegment(p, q, 0.05 * r, 64, near_a.data());
    const int nb = b.bvh.FindTrianglesNearSegment(p, q, 0.05 * r, 64, near_b.data());
    EXPECT_EQ(na, nb);
    for (int k = 0; k < std::min(na, 64); ++k) EXPECT_EQ(near_a[k], near_b[k]);
  }
  return hits;
}

// The load fails, the message starts with the path and contains `rule`.
void ExpectRejected(const std::string& path, const std::string& rule) {
  BakedMesh out;
  const Status s = LoadBakedMesh(path, &out);
  ASSERT_FALSE(s.ok()) << "accepted; expected: " << rule;
  EXPECT_EQ(s.message().rfind(path + ": ", 0), 0u) << s.message();
  EXPECT_NE(s.message().find(rule), std::string::npos)
      << "expected \"" << rule << "\" in: " << s.message();
  EXPECT_EQ(s.message().find('\n'), std::string::npos) << s.message();
}

// ---- Round trip ------------------------------------------------------------------------------

TEST_F(BakedMeshFile, RoundTripIsBitIdenticalWithTheDocumentedLayout) {
  const BakedMesh saved = TwoBodies();
  const std::string path = Path("two.pbk");
  BakedFileStats wrote;
  ASSERT_TRUE(SaveBakedMesh(saved, path, &wrote).ok());
  BakedMesh loaded;
  BakedFileStats read;
  const Status s = LoadBakedMesh(path, &loaded, &read);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(loaded.bodies.size(), 2u);
  for (size_t i = 0; i < 2; ++i) ExpectBodiesBitIdentical(saved.bodies[i], loaded.bodies[i]);
  // Metadata.
  const BakedMeshInfo& a = saved.info;
  const BakedMeshInfo& b = loaded.info;
  EXPECT_EQ(a.source_file, b.source_file);
  EXPECT_EQ(a.source_format, b.source_format);
  EXPECT_TRUE(SameBits(a.unit_scale_m, b.unit_scale_m));
  EXPECT_EQ(a.bodies_split, b.bodies_split);
  EXPECT_EQ(a.input_triangles, b.input_triangles);
  EXPECT_EQ(a.triangles, b.triangles);
  EXPECT_EQ(a.vertices, b.vertices);
  EXPECT_EQ(a.components, b.components);
  EXPECT_EQ(a.closed, b.closed);
  EXPECT_EQ(a.boundary_edges, b.boundary_edges);
  EXPECT_EQ(a.holes_found, b.holes_found);
  EXPECT_EQ(a.holes_filled, b.holes_filled);
  EXPECT_EQ(a.self_intersections, b.self_intersections);
  EXPECT_TRUE(SameBits(a.hausdorff_error_m, b.hausdorff_error_m));
  ASSERT_EQ(a.repairs.size(), b.repairs.size());
  for (size_t i = 0; i < a.repairs.size(); ++i) {
    EXPECT_EQ(a.repairs[i].kind, b.repairs[i].kind);
    EXPECT_EQ(a.repairs[i].count, b.repairs[i].count);
    EXPECT_EQ(a.repairs[i].detail, b.repairs[i].detail);
  }
  // Size from the layout tables: header + metadata + 48 + 48 V + 160 T + 56 N per body.
  size_t expected = kBakedMeshHeaderBytes + MetadataBytes(saved.info);
  for (const CollisionBody& body : saved.bodies) {
    expected += 48 + 48 * body.mesh.vertices_m.size() + 160 * body.mesh.triangles.size() +
                56 * body.bvh.nodes().size();
  }
  EXPECT_EQ(fs::file_size(path), expected);
  EXPECT_EQ(wrote.bytes, expected);
  EXPECT_EQ(read.bytes, expected);
  EXPECT_EQ(read.checksum, wrote.checksum);
  EXPECT_EQ(read.format_version, 1u);
  // The header fields at their offsets.
  const std::string bytes = ReadBytes(path);
  EXPECT_EQ(bytes.substr(0, 8), "PLIANTBK");
  EXPECT_EQ(GetU32(bytes, 8), 1u);
  EXPECT_EQ(GetU32(bytes, 12), 40u);
  EXPECT_EQ(GetU32(bytes, 20), 2u);
  EXPECT_EQ(GetU32(bytes, 24), expected - 40);
  EXPECT_EQ(GetU32(bytes, 32), wrote.checksum);
  // Body 0's counts where the table puts them.
  const BodyLayout l = FirstBodyLayout(saved);
  EXPECT_EQ(GetU32(bytes, l.start), 1u);  // closed
  EXPECT_EQ(GetU32(bytes, l.start + 4), saved.bodies[0].mesh.vertices_m.size());
  EXPECT_EQ(GetU32(bytes, l.start + 8), saved.bodies[0].mesh.triangles.size());
  EXPECT_EQ(GetU32(bytes, l.start + 12), saved.bodies[0].bvh.nodes().size());
}

TEST_F(BakedMeshFile, LoadedBodiesAnswerQueriesBitIdentically) {
  const BakedMesh saved = TwoBodies();
  const std::string path = Path("q.pbk");
  ASSERT_TRUE(SaveBakedMesh(saved, path).ok());
  BakedMesh loaded;
  ASSERT_TRUE(LoadBakedMesh(path, &loaded).ok());
  for (size_t i = 0; i < saved.bodies.size(); ++i) {
    // 2000 segments within 1.5 sphere radii: many hit (the query radius is the sphere radius).
    const int hits = ExpectSameQueries(saved.bodies[i], loaded.bodies[i], 2000, 17u + i);
    EXPECT_GT(hits, 200) << "body " << i << ": too few segments reached the mesh to test";
  }
}

TEST_F(BakedMeshFile, RealMeshRoundTripAnswersQueriesBitIdentically) {
  const fs::path mesh_path = fs::path(PLIANT_SHARED_MESH_DIR) / "molar_crown_fdi36.obj";
  if (!fs::exists(mesh_path)) GTEST_SKIP() << mesh_path << " not found";
  std::vector<TriangleMesh> meshes;
  MeshImportOptions options;
  options.unit_scale_m = 1e-3;
  ASSERT_TRUE(ImportMesh(mesh_path.string(), options, &meshes, nullptr).ok());
  ASSERT_EQ(meshes.size(), 1u);
  const BakedMesh saved = MakeBaked({MakeBody(meshes[0], true)});
  const std::string path = Path("molar.pbk");
  ASSERT_TRUE(SaveBakedMesh(saved, path).ok());
  BakedMesh loaded;
  const Status s = LoadBakedMesh(path, &loaded);
  ASSERT_TRUE(s.ok()) << s.message();
  ExpectBodiesBitIdentical(saved.bodies[0], loaded.bodies[0]);
  EXPECT_GT(ExpectSameQueries(saved.bodies[0], loaded.bodies[0], 2000, 5u), 200);
}

TEST_F(BakedMeshFile, SplitFlagAndEmptyStringsRoundTrip) {
  BakedMesh saved = MakeBaked({MakeBody(test::Box({0.01, 0.02, 0.03}), true)});
  saved.info.bodies_split = true;
  saved.info.source_file.clear();
  saved.info.repairs.clear();
  ASSERT_TRUE(SaveBakedMesh(saved, Path("s.pbk")).ok());
  BakedMesh loaded;
  ASSERT_TRUE(LoadBakedMesh(Path("s.pbk"), &loaded).ok());
  EXPECT_TRUE(loaded.info.bodies_split);
  EXPECT_TRUE(loaded.info.source_file.empty());
  EXPECT_TRUE(loaded.info.repairs.empty());
}

// ---- Saving ----------------------------------------------------------------------------------

TEST_F(BakedMeshFile, InvalidMeshIsNotWrittenAndAnExistingFileIsKept) {
  const std::string path = Path("keep.pbk");
  WriteBytes(path, "old contents");
  BakedMesh bad = TwoBodies();
  bad.info.triangles += 1;  // disagrees with the bodies
  const Status s = SaveBakedMesh(bad, path);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("must equal the bodies' totals"), std::string::npos) << s.message();
  EXPECT_EQ(ReadBytes(path), "old contents");
  // Nothing else was left in the directory (no temporary file).
  int files = 0;
  for (const auto& entry : fs::directory_iterator(dir_)) files += entry.is_regular_file() ? 1 : 0;
  EXPECT_EQ(files, 1);
}

TEST_F(BakedMeshFile, SaveReplacesAnExistingFileAndLeavesNoTemporary) {
  const std::string path = Path("replace.pbk");
  WriteBytes(path, "old contents");
  ASSERT_TRUE(SaveBakedMesh(TwoBodies(), path).ok());
  BakedMesh loaded;
  EXPECT_TRUE(LoadBakedMesh(path, &loaded).ok());
  int files = 0;
  for (const auto& entry : fs::directory_iterator(dir_)) files += entry.is_regular_file() ? 1 : 0;
  EXPECT_EQ(files, 1);
}

TEST_F(BakedMeshFile, SaveIntoMissingDirectoryOrOverADirectoryFails) {
  Status s = SaveBakedMesh(TwoBodies(), Path("no/such/dir/x.pbk"));
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("cannot write"), std::string::npos) << s.message();
  fs::create_directories(dir_ / "adir");
  s = SaveBakedMesh(TwoBodies(), Path("adir"));
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("cannot write"), std::string::npos) << s.message();
  EXPECT_TRUE(fs::is_directory(dir_ / "adir"));
  int files = 0;
  for (const auto& entry : fs::directory_iterator(dir_)) files += entry.is_regular_file() ? 1 : 0;
  EXPECT_EQ(files, 0);
}

TEST_F(BakedMeshFile, ValidateRejectsEachBrokenRuleBeforeSaving) {
  struct Case {
    const char* rule;
    void (*breakit)(BakedMesh*);
  };
  const Case cases[] = {
      {"body count 0", [](BakedMesh* m) { m->bodies.clear(); }},
      {"face normal 3 must be a unit vector",
       [](BakedMesh* m) { m->bodies[0].mesh.face_normals[3] *= 2.0; }},
      {"bounding sphere must contain vertex",
       [](BakedMesh* m) { m->bodies[1].sphere.radius_m *= 0.5; }},
      {"triangle bvh", [](BakedMesh* m) { m->bodies[0].bvh = TriangleBvh(); }},
      {"closed must be false", [](BakedMesh* m) { m->info.closed = true; }},
      {"unit_scale_m", [](BakedMesh* m) { m->info.unit_scale_m = 0.0; }},
      {"hausdorff_error_m",
       [](BakedMesh* m) { m->info.hausdorff_error_m = std::numeric_limits<double>::quiet_NaN(); }},
      {"repair 1", [](BakedMesh* m) { m->info.repairs[1].count = -1; }},
      {"components", [](BakedMesh* m) { m->info.components = 1; }},
  };
  for (const Case& c : cases) {
    BakedMesh m = TwoBodies();
    c.breakit(&m);
    const Status s = ValidateBakedMesh(m);
    ASSERT_FALSE(s.ok()) << c.rule;
    EXPECT_NE(s.message().find(c.rule), std::string::npos) << c.rule << " not in: " << s.message();
    EXPECT_FALSE(SaveBakedMesh(m, Path("v.pbk")).ok());
    EXPECT_FALSE(fs::exists(Path("v.pbk"))) << c.rule;
  }
}

// ---- Loading damaged files -------------------------------------------------------------------

TEST_F(BakedMeshFile, MissingEmptyAndDirectoryAreRejected) {
  ExpectRejected(Path("missing.pbk"), "cannot read (No such file or directory)");
  WriteBytes(Path("empty.pbk"), "");
  ExpectRejected(Path("empty.pbk"), "empty file");
  fs::create_directories(dir_ / "d.pbk");
  ExpectRejected(Path("d.pbk"), "cannot read (Is a directory)");
  ExpectRejected("/dev/null", "cannot read (not a regular file)");
  WriteBytes(Path("short.pbk"), "PLIANT");
  ExpectRejected(Path("short.pbk"), "shorter than the 40-byte header");
}

TEST_F(BakedMeshFile, TruncationAtEveryOffsetIsRejectedAndLeavesTheOutputAlone) {
  // A box: 12 triangles, small enough to cut at every byte.
  const BakedMesh saved = MakeBaked({MakeBody(test::Box({0.01, 0.01, 0.01}), true)});
  const std::string good = Path("box.pbk");
  ASSERT_TRUE(SaveBakedMesh(saved, good).ok());
  const std::string bytes = ReadBytes(good);
  const std::string cut = Path("cut.pbk");
  BakedMesh out = TwoBodies();  // must stay as it is
  for (size_t n = 0; n < bytes.size(); ++n) {
    WriteBytes(cut, bytes.substr(0, n));
    const Status s = LoadBakedMesh(cut, &out);
    ASSERT_FALSE(s.ok()) << "accepted at " << n << " of " << bytes.size() << " bytes";
    const std::string& m = s.message();
    const bool named = n == 0 ? m.find("empty file") != std::string::npos
                       : n < 40
                           ? m.find("shorter than the 40-byte header") != std::string::npos
                           : m.find("truncated: header promises " + std::to_string(bytes.size()) +
                                    " bytes, file has " + std::to_string(n)) != std::string::npos;
    EXPECT_TRUE(named) << "at " << n << ": " << m;
  }
  EXPECT_EQ(out.bodies.size(), 2u);
}

TEST_F(BakedMeshFile, HeaderDamageIsNamed) {
  const std::string good = Path("good.pbk");
  ASSERT_TRUE(SaveBakedMesh(TwoBodies(), good).ok());
  const std::string bytes = ReadBytes(good);
  const std::string bad = Path("bad.pbk");
  std::string b = bytes;
  b[0] = 'X';
  WriteBytes(bad, b);
  ExpectRejected(bad, "not a Pliant baked mesh");
  b = bytes;
  PutU32(&b, 8, 7);
  WriteBytes(bad, b);
  ExpectRejected(bad, "format version 7 is not supported (this build reads 1)");
  b = bytes;
  PutU32(&b, 12, 48);
  WriteBytes(bad, b);
  ExpectRejected(bad, "header size 48 must be 40");
  b = bytes;
  PutU32(&b, 16, 6);
  WriteBytes(bad, b);
  ExpectRejected(bad, "header flags 0x00000006");
  b = bytes;
  PutU32(&b, 20, 0);
  WriteBytes(bad, b);
  ExpectRejected(bad, "body count 0 must be in [1, 100000]");
  b = bytes + "extra";
  WriteBytes(bad, b);
  ExpectRejected(bad, "trailing data: header promises " + std::to_string(bytes.size()));
  b = bytes;
  PutU32(&b, 28, 1);  // high word of the payload size: 4 GiB more
  WriteBytes(bad, b);
  ExpectRejected(bad, "exceeds the 4 GiB limit");
  // A payload byte changed without a new checksum.
  b = bytes;
  b[bytes.size() / 2] ^= 0x10;
  WriteBytes(bad, b);
  char expected[64];
  std::snprintf(expected, sizeof(expected), "checksum mismatch: stored 0x%08x, computed 0x",
                GetU32(bytes, 32));
  ExpectRejected(bad, expected);
}

TEST_F(BakedMeshFile, EachStructuralRuleIsNamedWhenTheChecksumIsRecomputed) {
  const BakedMesh saved = TwoBodies();
  const std::string good = Path("good.pbk");
  ASSERT_TRUE(SaveBakedMesh(saved, good).ok());
  const std::string bytes = ReadBytes(good);
  const BodyLayout l = FirstBodyLayout(saved);
  const int nt = saved.bodies[0].mesh.num_triangles();
  const std::string bad = Path("bad.pbk");
  struct Case {
    std::string rule;
    std::string file;
  };
  std::vector<Case> cases;
  auto with = [&](const std::string& rule, auto edit) {
    std::string b = bytes;
    edit(&b);
    FixChecksum(&b);
    cases.push_back({rule, b});
  };
  const size_t meta = kBakedMeshHeaderBytes;
  with("metadata: source_file is longer than 65536 bytes",
       [&](std::string* b) { PutU32(b, meta, 1u << 20); });
  with("metadata: closed must be 0 or 1", [&](std::string* b) {
    PutU32(b, meta + 4 + saved.info.source_file.size() + 4 + saved.info.source_format.size() + 40,
           5);
  });
  with("metadata: repair count 4000000000 needs more bytes", [&](std::string* b) {
    PutU32(b, meta + 4 + saved.info.source_file.size() + 4 + saved.info.source_format.size() + 52,
           4000000000u);
  });
  with("body 0: closed must be 0 or 1", [&](std::string* b) { PutU32(b, l.start, 2); });
  with("body 0: triangle count 2147483647 must be in [1, 16777216]",
       [&](std::string* b) { PutU32(b, l.start + 8, 0x7fffffff); });
  with("body 0: triangle count -5",
       [&](std::string* b) { PutU32(b, l.start + 8, static_cast<std::uint32_t>(-5)); });
  with("body 0: vertex count", [&](std::string* b) { PutU32(b, l.start + 4, 2); });
  with("body 0: BVH node count", [&](std::string* b) { PutU32(b, l.start + 12, 2 * nt); });
  // Counts in range but more than the file holds: rejected before anything is allocated.
  with("more bytes, the payload has", [&](std::string* b) { PutU32(b, l.start + 8, 16000000); });
  with("body 0: triangle mesh: vertex 7 must be finite", [&](std::string* b) {
    PutF64(b, l.vertices + 24 * 7 + 8, std::numeric_limits<double>::quiet_NaN());
  });
  with("body 0: triangle mesh: triangle 4 index 100000",
       [&](std::string* b) { PutU32(b, l.triangles + 12 * 4 + 4, 100000); });
  with("body 0: triangle mesh: triangle 2 is degenerate (repeated vertex index)",
       [&](std::string* b) {
         PutU32(b, l.triangles + 12 * 2 + 4, GetU32(*b, l.triangles + 12 * 2));
       });
  with("body 0: face normal 9 must be a unit vector",
       [&](std::string* b) { PutF64(b, l.face_normals + 24 * 9, 3.0); });
  with("body 0: vertex normal 1 must be a unit vector", [&](std::string* b) {
    PutF64(b, l.vertex_normals + 24 * 1 + 16, std::numeric_limits<double>::infinity());
  });
  with("body 0: edge normal 30 must be a unit vector",
       [&](std::string* b) { PutF64(b, l.edge_normals + 24 * 30, 5.0); });
  with("body 0: triangle bvh: node 0: leaf count 17 must be in [1, 16]",
       [&](std::string* b) { PutU32(b, l.nodes + 52, 17); });
  with("body 0: triangle bvh: node 0: right child 100000 must follow the left subtree",
       [&](std::string* b) { PutU32(b, l.nodes + 48, 100000); });
  with("body 0: triangle bvh: node 0: box must be finite",
       [&](std::string* b) { PutF64(b, l.nodes, std::numeric_limits<double>::quiet_NaN()); });
  with("body 0: triangle bvh: node 0: box must contain the box of child",
       [&](std::string* b) { PutF64(b, l.nodes + 24, 0.0); });
  with("body 0: triangle bvh: triangle order entry 1 (",
       [&](std::string* b) { PutU32(b, l.order + 4, GetU32(*b, l.order)); });
  with("body 0: triangle bvh: box of order entry 0 must contain triangle", [&](std::string* b) {
    PutF64(b, l.boxes, 1.0);
    PutF64(b, l.boxes + 24, 2.0);
  });
  with("body 0: bounding sphere must contain vertex",
       [&](std::string* b) { PutF64(b, l.start + 40, 1e-6); });
  with("body 0: bounding sphere must have a finite centre",
       [&](std::string* b) { PutF64(b, l.start + 16, std::numeric_limits<double>::infinity()); });
  with("metadata: closed must be true",
       [&](std::string* b) { PutU32(b, l.end, 1); });  // body 1 (open) marked closed
  with("bytes after the last body", [&](std::string* b) {
    PutU32(b, 20, 1);  // one body, the second is left over
  });
  for (const Case& c : cases) {
    WriteBytes(bad, c.file);
    SCOPED_TRACE(c.rule);
    ExpectRejected(bad, c.rule);
  }
}

TEST_F(BakedMeshFile, RandomByteFlipsWithRecomputedChecksumNeverCrashAndAcceptOnlyValidMeshes) {
  const BakedMesh saved = MakeBaked(
      {MakeBody(test::Icosphere(1, 0.01), true), MakeBody(test::FlatGrid(2, 0.002), false)});
  const std::string good = Path("good.pbk");
  ASSERT_TRUE(SaveBakedMesh(saved, good).ok());
  const std::string bytes = ReadBytes(good);
  const std::string bad = Path("bad.pbk");
  std::mt19937 rng(12345);
  std::uniform_int_distribution<size_t> at(kBakedMeshHeaderBytes, bytes.size() - 1);
  std::uniform_int_distribution<int> bit(0, 7), flips(1, 4);
  int rejected = 0, accepted = 0;
  constexpr int kTrials = 1500;
  for (int trial = 0; trial < kTrials; ++trial) {
    std::string b = bytes;
    for (int k = flips(rng); k > 0; --k) b[at(rng)] ^= static_cast<char>(1 << bit(rng));
    FixChecksum(&b);
    WriteBytes(bad, b);
    BakedMesh out;
    const Status s = LoadBakedMesh(bad, &out);
    if (s.ok()) {
      // A flip that keeps every rule (e.g. a low mantissa bit of a vertex inside the sphere and its
      // boxes) loads a mesh that passes the same validation a save applies.
      ++accepted;
      EXPECT_TRUE(ValidateBakedMesh(out).ok());
    } else {
      ++rejected;
      EXPECT_EQ(s.message().rfind(bad + ": ", 0), 0u) << s.message();
      EXPECT_EQ(s.message().find("checksum"), std::string::npos) << s.message();
    }
  }
  // Most flips break a rule: exponent and sign bits of normals, counts, indices, tree fields.
  EXPECT_GT(rejected, kTrials / 4) << "accepted " << accepted;
}

// ---- TriangleBvh::Restore --------------------------------------------------------------------

// A left-deep chain over the first `levels` + 1 triangles (each leaf one triangle): depth
// `levels` + 1. Node boxes are the whole mesh's box, so they contain everything below.
void ChainTree(const TriangleMesh& mesh, int levels, std::vector<TriangleBvhNode>* nodes,
               std::vector<int>* order, std::vector<Eigen::Vector3d>* lower,
               std::vector<Eigen::Vector3d>* upper) {
  Eigen::Vector3d lo = mesh.vertices_m[0], hi = mesh.vertices_m[0];
  for (const auto& v : mesh.vertices_m) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  const int nt = levels + 1;
  nodes->clear();
  // Preorder: inner 0..levels-1 (left child next), then leaf 0 (left of the deepest inner node);
  // the right children (leaves 1..levels) follow in the order the walk returns.
  for (int i = 0; i < levels; ++i) nodes->push_back({lo, hi, 0, 0});
  nodes->push_back({lo, hi, 0, 1});  // leaf for triangle order 0
  for (int i = levels - 1; i >= 0; --i) {
    (*nodes)[i].first = static_cast<int>(nodes->size());
    nodes->push_back({lo, hi, static_cast<int>(nodes->size()) - levels, 1});
  }
  order->resize(nt);
  lower->resize(nt);
  upper->resize(nt);
  for (int i = 0; i < nt; ++i) {
    (*order)[i] = i;
    const Eigen::Vector3i& t = mesh.triangles[i];
    (*lower)[i] =
        mesh.vertices_m[t[0]].cwiseMin(mesh.vertices_m[t[1]]).cwiseMin(mesh.vertices_m[t[2]]);
    (*upper)[i] =
        mesh.vertices_m[t[0]].cwiseMax(mesh.vertices_m[t[1]]).cwiseMax(mesh.vertices_m[t[2]]);
  }
}

// The first nt triangles of an icosphere as their own mesh.
TriangleMesh FirstTriangles(int nt) {
  TriangleMesh full = test::Icosphere(3, 1.0);
  full.triangles.resize(nt);
  TriangleMesh mesh;
  EXPECT_TRUE(MakeTriangleMesh(full.vertices_m, full.triangles, &mesh).ok());
  return mesh;
}

// ---- The summary against the bodies (issue 14, item 12) -------------------------------------

// `inputs` baked as `pliant bake` does (BakeMesh per body, the summary summed over bodies, repairs
// in order), ready to save.
BakedMesh BakeLikeTheCommand(const std::vector<TriangleMesh>& inputs, const BakeOptions& options) {
  BakedMesh baked;
  BakedMeshInfo& info = baked.info;
  info.source_file = "input.obj";
  info.source_format = "obj";
  info.unit_scale_m = 1e-3;
  info.bodies_split = inputs.size() > 1;
  info.closed = true;
  for (const TriangleMesh& input : inputs) {
    info.input_triangles += input.num_triangles();
    TriangleMesh mesh;
    BakeReport report;
    const Status s = BakeMesh(input, options, &mesh, &report);
    EXPECT_TRUE(s.ok()) << s.message();
    baked.bodies.push_back(MakeBody(mesh, report.closed));
    AddBodyToSummary(report, "", &info);
  }
  return baked;
}

std::string Fields(const BakedSummaryCheck& c) {
  std::string out;
  for (const BakedSummaryMismatch& m : c.mismatches) {
    out += m.field + " (stored " + m.stored + ", bodies " + m.recomputed + ": " + m.rule + "); ";
  }
  return out;
}

const BakedSummaryMismatch* FindMismatch(const BakedSummaryCheck& c, const std::string& field) {
  for (const BakedSummaryMismatch& m : c.mismatches) {
    if (m.field == field) return &m;
  }
  return nullptr;
}

// An icosphere with a cap of triangles removed (one hole) and a duplicated face (a repair), and
// two spheres far apart as one body (two components).
TriangleMesh HoledSphere() {
  TriangleMesh m = test::Icosphere(2, 0.01);
  std::vector<Eigen::Vector3i> kept;
  for (const Eigen::Vector3i& t : m.triangles) {
    const bool cap = m.vertices_m[t[0]].z() > 0.009 && m.vertices_m[t[1]].z() > 0.009 &&
                     m.vertices_m[t[2]].z() > 0.009;
    if (!cap) kept.push_back(t);
  }
  kept.push_back(kept[3]);
  TriangleMesh out;
  EXPECT_TRUE(MakeTriangleMesh(m.vertices_m, kept, &out).ok());
  return out;
}

TriangleMesh TwoSpheres() {
  const TriangleMesh a = test::Icosphere(1, 0.01);
  std::vector<Eigen::Vector3d> v = a.vertices_m;
  std::vector<Eigen::Vector3i> t = a.triangles;
  const int n = static_cast<int>(v.size());
  for (const Eigen::Vector3d& p : a.vertices_m) v.push_back(p + Eigen::Vector3d(0.05, 0, 0));
  for (const Eigen::Vector3i& tri : a.triangles) t.push_back(tri + Eigen::Vector3i::Constant(n));
  TriangleMesh out;
  EXPECT_TRUE(MakeTriangleMesh(std::move(v), std::move(t), &out).ok());
  return out;
}

TEST_F(BakedMeshFile, EveryGoodBakeAgreesWithItsRecomputedSummary) {
  struct Case {
    std::string name;
    std::vector<TriangleMesh> inputs;
    BakeOptions options;
  };
  std::vector<Case> cases;
  cases.push_back({"sphere", {test::Icosphere(3, 0.01)}, {}});
  cases.push_back({"grid (a sheet: its hole stays open)", {test::FlatGrid(6, 0.002)}, {}});
  cases.push_back({"holed sphere, filled", {HoledSphere()}, {}});
  BakeOptions open;
  open.holes = HoleMode::kMarkOpen;
  cases.push_back({"holed sphere, left open", {HoledSphere()}, open});
  BakeOptions budget;
  budget.max_triangles = 200;
  cases.push_back({"sphere simplified", {test::Icosphere(3, 0.01)}, budget});
  cases.push_back({"two spheres in one body, and a box as a second body",
                   {TwoSpheres(), test::Box({0.01, 0.02, 0.03})},
                   {}});
  const fs::path molar = fs::path(PLIANT_SHARED_MESH_DIR) / "molar_crown_fdi47_with_debris.obj";
  if (fs::exists(molar)) {
    std::vector<TriangleMesh> meshes;
    MeshImportOptions import;
    import.unit_scale_m = 1e-3;
    ASSERT_TRUE(ImportMesh(molar.string(), import, &meshes, nullptr).ok());
    cases.push_back({"molar with debris", meshes, {}});
  }
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    const BakedMesh baked = BakeLikeTheCommand(c.inputs, c.options);
    ASSERT_TRUE(SaveBakedMesh(baked, Path("good.pbk")).ok());
    BakedMesh loaded;
    ASSERT_TRUE(LoadBakedMesh(Path("good.pbk"), &loaded).ok());
    BakedSummaryCheck check;
    CheckBakedMeshSummary(loaded, &check);
    EXPECT_TRUE(check.mismatches.empty()) << Fields(check);
    for (const char* field : {"components", "boundary_edges", "closed",
                              "holes_found - holes_filled", "holes_filled"}) {
      EXPECT_NE(std::find(check.recomputed.begin(), check.recomputed.end(), field),
                check.recomputed.end())
          << field;
    }
  }
}

TEST_F(BakedMeshFile, EditedSummaryWithRecomputedChecksumLoadsButEachFieldIsNamed) {
  // The edit: input_triangles 2, components 5588, self_intersections 2147483647, the CRC
  // recomputed. The load accepts it (the summary is not used by a run); the recount does not.
  const BakedMesh baked = BakeLikeTheCommand({test::Icosphere(3, 0.01)}, {});
  ASSERT_EQ(baked.info.triangles, 1280);
  ASSERT_EQ(baked.info.input_triangles, 1280);
  ASSERT_TRUE(SaveBakedMesh(baked, Path("good.pbk")).ok());
  const std::string bytes = ReadBytes(Path("good.pbk"));
  // The i32 summary fields follow the two strings and unit_scale_m (the design note's metadata).
  const size_t summary = kBakedMeshHeaderBytes + 4 + baked.info.source_file.size() + 4 +
                         baked.info.source_format.size() + 8;
  auto field = [&](int index) { return summary + 4 * static_cast<size_t>(index); };
  std::string b = bytes;
  PutU32(&b, field(0), 2);             // input_triangles
  PutU32(&b, field(3), 5588);          // components
  PutU32(&b, field(7), 0x7fffffffu);   // self_intersections
  FixChecksum(&b);
  WriteBytes(Path("edited.pbk"), b);
  BakedMesh loaded;
  const Status s = LoadBakedMesh(Path("edited.pbk"), &loaded);
  ASSERT_TRUE(s.ok()) << s.message();
  BakedSummaryCheck check;
  CheckBakedMeshSummary(loaded, &check);
  ASSERT_EQ(check.mismatches.size(), 3u) << Fields(check);
  const BakedSummaryMismatch* m = FindMismatch(check, "input_triangles");
  ASSERT_NE(m, nullptr) << Fields(check);
  EXPECT_EQ(m->stored, "2");
  EXPECT_EQ(m->recomputed, "1280");
  m = FindMismatch(check, "components");
  ASSERT_NE(m, nullptr) << Fields(check);
  EXPECT_EQ(m->stored, "5588");
  EXPECT_EQ(m->recomputed, "1");
  m = FindMismatch(check, "self_intersections");
  ASSERT_NE(m, nullptr) << Fields(check);
  EXPECT_EQ(m->stored, "2147483647");
  EXPECT_EQ(m->recomputed, "0");
  // The other fields, one at a time on the open grid (a sheet: 1 hole found, left open).
  const BakedMesh grid = BakeLikeTheCommand({test::FlatGrid(6, 0.002)}, {});
  ASSERT_FALSE(grid.info.closed);
  ASSERT_EQ(grid.info.holes_found, 1);
  ASSERT_TRUE(SaveBakedMesh(grid, Path("grid.pbk")).ok());
  const std::string grid_bytes = ReadBytes(Path("grid.pbk"));
  struct Edit {
    int index;
    std::uint32_t value;
    std::string field;
  };
  const std::vector<Edit> edits = {
      {4, static_cast<std::uint32_t>(grid.info.boundary_edges + 1), "boundary_edges"},
      {5, 3, "holes_found - holes_filled"},
      {6, 1, "holes_filled"},
  };
  for (const Edit& e : edits) {
    SCOPED_TRACE(e.field);
    std::string g = grid_bytes;
    PutU32(&g, field(e.index), e.value);
    FixChecksum(&g);
    WriteBytes(Path("edited.pbk"), g);
    ASSERT_TRUE(LoadBakedMesh(Path("edited.pbk"), &loaded).ok());
    CheckBakedMeshSummary(loaded, &check);
    EXPECT_NE(FindMismatch(check, e.field), nullptr) << Fields(check);
  }
  // A Hausdorff error without a simplification.
  std::string h = grid_bytes;
  PutF64(&h, field(9), 1e-3);  // after the 8 i32 fields and the u32 closed
  FixChecksum(&h);
  WriteBytes(Path("edited.pbk"), h);
  ASSERT_TRUE(LoadBakedMesh(Path("edited.pbk"), &loaded).ok());
  CheckBakedMeshSummary(loaded, &check);
  EXPECT_NE(FindMismatch(check, "hausdorff_error_m"), nullptr) << Fields(check);
}

TEST(TriangleBvhRestore, BuiltTreeRestoresToIdenticalArrays) {
  const TriangleMesh mesh = test::Icosphere(3, 0.01);
  TriangleBvh built;
  built.Build(mesh);
  TriangleBvh restored;
  const Status s =
      TriangleBvh::Restore(mesh, built.nodes(), built.triangle_order(), built.triangle_lower_m(),
                           built.triangle_upper_m(), &restored);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_TRUE(SameNodes(built.nodes(), restored.nodes()));
  EXPECT_TRUE(SameBytes(built.triangle_order(), restored.triangle_order()));
  EXPECT_EQ(built.depth(), restored.depth());
}

TEST(TriangleBvhRestore, DepthUpToKMaxDepthAcceptedAndQueriedBeyondRejected) {
  constexpr int kMax = TriangleBvh::kMaxDepth;
  const TriangleMesh mesh = FirstTriangles(kMax);  // a chain of depth kMax uses kMax triangles
  std::vector<TriangleBvhNode> nodes;
  std::vector<int> order;
  std::vector<Eigen::Vector3d> lower, upper;
  ChainTree(mesh, kMax - 1, &nodes, &order, &lower, &upper);
  TriangleBvh tree;
  Status s = TriangleBvh::Restore(mesh, nodes, order, lower, upper, &tree);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(tree.depth(), kMax);
  // The deepest legal tree answers like brute force: the query stacks are large enough.
  const Eigen::Vector3d a(0.1, 0.2, 2.0), b(0.3, -0.1, 1.5);
  int best = -1;
  double best_d = std::numeric_limits<double>::infinity();
  for (int t = 0; t < mesh.num_triangles(); ++t) {
    const double d = ClosestSegmentMeshTriangle(mesh, t, a, b).distance_m;
    if (d < best_d) best_d = d, best = t;
  }
  int found = -1;
  SegmentTriangleClosest c;
  ASSERT_TRUE(tree.FindClosestTriangle(mesh, a, b, 10.0, &found, &c));
  EXPECT_EQ(found, best);
  std::vector<int> near(kMax);
  EXPECT_EQ(tree.FindTrianglesNearSegment(a, b, 10.0, kMax, near.data()), kMax);
  // One level more is rejected.
  const TriangleMesh mesh2 = FirstTriangles(kMax + 1);
  ChainTree(mesh2, kMax, &nodes, &order, &lower, &upper);
  s = TriangleBvh::Restore(mesh2, nodes, order, lower, upper, &tree);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("deeper than kMaxDepth = 64"), std::string::npos) << s.message();
  EXPECT_EQ(tree.depth(), kMax) << "a failed Restore must leave the tree alone";
}

TEST(TriangleBvhRestore, MalformedArraysAreRejectedWithTheRule) {
  const TriangleMesh mesh = test::Icosphere(2, 0.01);
  TriangleBvh built;
  built.Build(mesh);
  struct Case {
    const char* rule;
    void (*breakit)(std::vector<TriangleBvhNode>*, std::vector<int>*,
                    std::vector<Eigen::Vector3d>*);
  };
  const Case cases[] = {
      {"must hold >= 1 node", [](auto* n, auto*, auto*) { n->clear(); }},
      {"must hold 320 entries", [](auto*, auto* o, auto*) { o->pop_back(); }},
      {"listed once", [](auto*, auto* o, auto*) { (*o)[6] = (*o)[5]; }},
      {"listed once", [](auto*, auto* o, auto*) { (*o)[5] = -1; }},
      {"every node must be reached once", [](auto* n, auto*, auto*) { n->push_back(n->back()); }},
      {"leaf range",
       [](auto* n, auto*, auto*) {
         for (auto& node : *n) {
           if (node.count > 0) {
             node.first += 1;
             break;
           }
         }
       }},
      {"must follow the left subtree", [](auto* n, auto*, auto*) { (*n)[0].first -= 1; }},
      {"leaf count -1", [](auto* n, auto*, auto*) { n->back().count = -1; }},
      {"box of order entry 3 must be finite",
       [](auto*, auto*, auto* lo) { (*lo)[3].x() = std::numeric_limits<double>::infinity(); }},
  };
  for (const Case& c : cases) {
    std::vector<TriangleBvhNode> nodes = built.nodes();
    std::vector<int> order = built.triangle_order();
    std::vector<Eigen::Vector3d> lower = built.triangle_lower_m();
    c.breakit(&nodes, &order, &lower);
    TriangleBvh out;
    const Status s =
        TriangleBvh::Restore(mesh, nodes, order, lower, built.triangle_upper_m(), &out);
    ASSERT_FALSE(s.ok()) << c.rule;
    EXPECT_NE(s.message().find(c.rule), std::string::npos) << c.rule << " not in: " << s.message();
    EXPECT_TRUE(out.nodes().empty());
  }
}

}  // namespace
}  // namespace pliant::core
