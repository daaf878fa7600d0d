// `pliant bake` and `pliant bake --verify`, run as a real process: every shared real mesh bakes
// with the facts of ../shared/meshes/README.md (bodies, closedness, holes, debris), the JSON report
// agrees with a LoadBakedMesh of the file written, malformed inputs and bad flags exit 2 with one
// line naming the file or flag and the rule, damaged baked files fail --verify with the rule, and
// the output file is never written on failure.

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "cli_test.h"
#include "pliant/core/baked_mesh.h"

namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;
using pliant::core::BakedMesh;
using pliant::core::LoadBakedMesh;

using pliant::test::ReadAll;
using pliant::test::RunResult;

// The shared mesh directory: PLIANT_SHARED_MESH_DIR when the build defines it for this target,
// else the same defaults tests/core/CMakeLists.txt tries (../shared/meshes beside the checkout,
// then ../../shared/meshes), found from the asset directory (<checkout>/assets).
fs::path SharedMeshDir() {
#ifdef PLIANT_SHARED_MESH_DIR
  return fs::path(PLIANT_SHARED_MESH_DIR);
#else
  const fs::path checkout = fs::path(PLIANT_ASSET_DIR).parent_path();
  for (const fs::path& candidate : {checkout.parent_path() / "shared" / "meshes",
                                    checkout.parent_path().parent_path() / "shared" / "meshes"}) {
    if (fs::exists(candidate / "README.md")) return candidate;
  }
  return checkout.parent_path() / "shared" / "meshes";
#endif
}

std::string SharedMesh(const std::string& name) { return (SharedMeshDir() / name).string(); }

#define PLIANT_REQUIRE_MESH(name)                                                        \
  do {                                                                                   \
    if (!fs::exists(SharedMesh(name))) GTEST_SKIP() << SharedMesh(name) << " not found"; \
  } while (0)

// A closed, outward tetrahedron with 10 mm legs (OBJ, 1-based indices).
constexpr const char* kTetraObj =
    "v 0 0 0\nv 10 0 0\nv 0 10 0\nv 0 0 10\n"
    "f 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";

// `pliant bake ARGS...` in a fresh directory per test.
class BakeCliTest : public pliant::test::CliTest {
 protected:
  RunResult Run(const std::vector<std::string>& args) {
    std::vector<std::string> full = {"bake"};
    full.insert(full.end(), args.begin(), args.end());
    return RunExe(PLIANT_EXE, full);
  }
};

// Exit `code`, exactly one stderr line starting with `prefix` and containing `rule`, no stdout.
void ExpectOneLineError(const RunResult& r, int code, const std::string& prefix,
                        const std::string& rule) {
  EXPECT_EQ(r.exit_code, code) << r.err;
  ASSERT_FALSE(r.err.empty());
  EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << "not one line: " << r.err;
  EXPECT_EQ(r.err.rfind(prefix, 0), 0u) << "expected to start with \"" << prefix << "\": " << r.err;
  EXPECT_NE(r.err.find(rule), std::string::npos) << "expected \"" << rule << "\" in: " << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;
}

// Parses the single JSON line of a --json run.
Json ParseJson(const RunResult& r) {
  EXPECT_EQ(r.out.find('\n'), r.out.size() - 1) << "not one line: " << r.out;
  return Json::parse(r.out);
}

// The JSON report agrees with the file: LoadBakedMesh of `path` and its size.
BakedMesh ExpectJsonMatchesFile(const Json& j, const fs::path& path) {
  BakedMesh mesh;
  pliant::core::BakedFileStats stats;
  const pliant::core::Status s = LoadBakedMesh(path.string(), &mesh, &stats);
  EXPECT_TRUE(s.ok()) << s.message();
  if (!s.ok()) return mesh;
  EXPECT_EQ(j.at("bodies").get<size_t>(), mesh.bodies.size());
  EXPECT_EQ(j.at("triangles").get<int>(), mesh.info.triangles);
  EXPECT_EQ(j.at("vertices").get<int>(), mesh.info.vertices);
  EXPECT_EQ(j.at("components").get<int>(), mesh.info.components);
  EXPECT_EQ(j.at("closed").get<bool>(), mesh.info.closed);
  EXPECT_EQ(j.at("hausdorff_error").get<double>(), mesh.info.hausdorff_error_m);
  EXPECT_EQ(j.at("units_scale_m").get<double>(), mesh.info.unit_scale_m);
  EXPECT_EQ(j.at("bytes").get<std::uint64_t>(), fs::file_size(path));
  char crc[16];
  std::snprintf(crc, sizeof(crc), "0x%08x", static_cast<unsigned>(stats.checksum));
  EXPECT_EQ(j.at("checksum").get<std::string>(), crc);
  const Json& repairs = j.at("repairs");
  EXPECT_EQ(repairs.size(), mesh.info.repairs.size());
  for (size_t i = 0; i < std::min(repairs.size(), mesh.info.repairs.size()); ++i) {
    EXPECT_EQ(repairs[i].at("kind").get<std::string>(), mesh.info.repairs[i].kind);
    EXPECT_EQ(repairs[i].at("count").get<int>(), mesh.info.repairs[i].count);
    EXPECT_EQ(repairs[i].at("detail").get<std::string>(), mesh.info.repairs[i].detail);
  }
  // Totals are the bodies' sums.
  int triangles = 0;
  for (const auto& b : mesh.bodies) triangles += b.mesh.num_triangles();
  EXPECT_EQ(triangles, j.at("triangles").get<int>());
  EXPECT_GE(j.at("seconds").get<double>(), 0.0);
  // Every good bake agrees with the summary recomputed from its bodies (what --verify checks).
  pliant::core::BakedSummaryCheck check;
  pliant::core::CheckBakedMeshSummary(mesh, &check);
  for (const pliant::core::BakedSummaryMismatch& m : check.mismatches) {
    ADD_FAILURE() << path << ": " << m.field << ": stored " << m.stored << ", bodies give "
                  << m.recomputed << " (" << m.rule << ")";
  }
  return mesh;
}

bool HasRepair(const Json& j, const std::string& kind) {
  for (const Json& r : j.at("repairs")) {
    if (r.at("kind") == kind) return true;
  }
  return false;
}

// ---- Help and flags ----------------------------------------------------------------------------

TEST_F(BakeCliTest, HelpDescribesEveryOptionAndTheUnitDefault) {
  for (const char* flag : {"--help", "-h"}) {
    const RunResult r = Run({flag});
    EXPECT_EQ(r.exit_code, 0);
    for (const char* word :
         {"--out", "--units", "--bodies", "--holes", "--max-triangles", "--debris-fraction",
          "--verify", "--json", "mm for STL, OBJ and PLY", "m for glTF"}) {
      EXPECT_NE(r.out.find(word), std::string::npos) << word;
    }
  }
}

TEST_F(BakeCliTest, BadFlagsExitTwoWithOneLineNamingTheFlag) {
  const std::string tetra = Write("tetra.obj", kTetraObj);
  struct Case {
    std::vector<std::string> args;
    std::string rule;
  };
  const std::vector<Case> cases = {
      {{tetra, "--out", "o.pbk", "--fast"}, "unknown argument \"--fast\""},
      {{tetra, "--out", "o.pbk", "--units", "ft"},
       "--units must be one of mm, cm, m, in, um (got \"ft\")"},
      {{tetra, "--out", "o.pbk", "--bodies", "all"}, "--bodies must be merge or split"},
      {{tetra, "--out", "o.pbk", "--holes", "close"}, "--holes must be fill or open"},
      {{tetra, "--out", "o.pbk", "--max-triangles", "-1"}, "--max-triangles must be 0"},
      {{tetra, "--out", "o.pbk", "--max-triangles", "3"}, "--max-triangles must be 0"},
      {{tetra, "--out", "o.pbk", "--max-triangles=12x"}, "--max-triangles must be 0"},
      {{tetra, "--out", "o.pbk", "--debris-fraction", "1"},
       "--debris-fraction must be a number in [0, 1)"},
      {{tetra, "--out", "o.pbk", "--debris-fraction", "nan"}, "--debris-fraction must be a number"},
      {{tetra, "--out", "o.pbk", "--units"}, "--units needs a value"},
      {{tetra, "--out", "o.pbk", "--out", "p.pbk"}, "--out given twice"},
      {{tetra}, "missing --out FILE"},
      {{"--out", "o.pbk"}, "missing INPUT"},
      {{tetra, "other.obj", "--out", "o.pbk"}, "more than one INPUT"},
      {{"--verify", "o.pbk", tetra}, "--verify FILE takes no INPUT"},
      {{"--verify", "o.pbk", "--units", "mm"}, "--verify FILE takes no INPUT and no other option"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.rule);
    const RunResult r = Run(c.args);
    ExpectOneLineError(r, 2, "pliant bake: ", c.rule);
    EXPECT_NE(r.err.find("(see pliant bake --help)"), std::string::npos) << r.err;
  }
  EXPECT_EQ(Files(), std::vector<std::string>{"tetra.obj"});
}

TEST_F(BakeCliTest, OutputIntoMissingDirectoryOrOntoADirectoryExitsTwo) {
  const std::string tetra = Write("tetra.obj", kTetraObj);
  ExpectOneLineError(Run({tetra, "--out", "no/such/o.pbk"}), 2,
                     "no/such/o.pbk: ", "--out directory \"no/such\" does not exist");
  fs::create_directories(dir_ / "adir");
  ExpectOneLineError(Run({tetra, "--out", "adir"}), 2, "adir: ", "--out is a directory");
  ExpectOneLineError(Run({tetra, "--out", tetra}), 2, "tetra.obj: ", "--out must not be the INPUT");
  EXPECT_EQ(ReadAll(dir_ / tetra), kTetraObj);
}

// ---- Small meshes ------------------------------------------------------------------------------

TEST_F(BakeCliTest, TetrahedronBakesAndReportMatchesTheFile) {
  const std::string tetra = Write("tetra.obj", kTetraObj);
  const RunResult r = Run({tetra, "--out", "tetra.pbk", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // stderr is not a terminal here: no progress bar, nothing else either.
  EXPECT_TRUE(r.err.empty()) << r.err;
  const Json j = ParseJson(r);
  const BakedMesh mesh = ExpectJsonMatchesFile(j, dir_ / "tetra.pbk");
  // A clean closed tetrahedron needs no repair and keeps its 4 faces and 4 vertices.
  EXPECT_EQ(j.at("triangles"), 4);
  EXPECT_EQ(j.at("vertices"), 4);
  EXPECT_EQ(j.at("components"), 1);
  EXPECT_EQ(j.at("closed"), true);
  EXPECT_EQ(j.at("hausdorff_error"), 0.0);
  EXPECT_EQ(j.at("units"), "mm");
  EXPECT_EQ(j.at("units_defaulted"), true);
  EXPECT_EQ(j.at("units_scale_m"), 1e-3);
  EXPECT_EQ(j.at("input"), tetra);
  EXPECT_EQ(j.at("output"), "tetra.pbk");
  EXPECT_EQ(mesh.info.source_file, tetra);
  // 10 mm legs read as mm: any enclosing sphere is at least the minimal one, the circumcircle of
  // the slanted face (radius 10 sqrt(2) / sqrt(3) = 8.165 mm), and Ritter's is at most the point
  // set's diameter (10 sqrt(2) = 14.14 mm; its centre stays in the hull). 1e-12 m: round-off.
  ASSERT_EQ(mesh.bodies.size(), 1u);
  EXPECT_GE(mesh.bodies[0].sphere.radius_m, 0.01 * std::sqrt(2.0) / std::sqrt(3.0) - 1e-12);
  EXPECT_LE(mesh.bodies[0].sphere.radius_m, 0.01 * std::sqrt(2.0) + 1e-12);
  EXPECT_TRUE(j.at("warnings").empty()) << j.at("warnings").dump();
  // The human report names the result.
  const RunResult h = Run({tetra, "--out", "tetra2.pbk", "--units", "cm"});
  ASSERT_EQ(h.exit_code, 0) << h.err;
  for (const char* word :
       {"4 triangles", "closed", "checksum 0x", "units cm", "repairs      none"}) {
    EXPECT_NE(h.out.find(word), std::string::npos) << word << " in:\n" << h.out;
  }
  // Read as metres the tetrahedron is 10 m across, beyond any anatomy: a warning, not an error.
  const RunResult m = Run({tetra, "--out", "tetra3.pbk", "--units", "m", "--json"});
  ASSERT_EQ(m.exit_code, 0) << m.err;
  const Json jm = ParseJson(m);
  ASSERT_EQ(jm.at("warnings").size(), 1u);
  EXPECT_NE(jm.at("warnings")[0].get<std::string>().find("check --units"), std::string::npos);
}

TEST_F(BakeCliTest, MalformedInputsExitTwoNamingTheFileAndWriteNothing) {
  Write("keep.pbk", "old contents");
  struct Case {
    std::string name;
    std::string bytes;
    std::string rule;
  };
  // Binary STL promising 100 triangles and holding 1.
  std::string truncated(80, '\0');
  const std::uint32_t count = 100;
  truncated.append(reinterpret_cast<const char*>(&count), 4);
  truncated.append(50, '\x01');
  const std::vector<Case> cases = {
      {"empty.stl", "", "cannot read"},
      {"truncated.stl", truncated, "cannot read"},
      {"points.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n", "no triangles"},
      // A valid OBJ under an unknown name: assimp would read it by content, bake refuses it.
      {"mesh.xyz", kTetraObj, "unknown mesh format \".xyz\" (INPUT must be .stl, .obj, .ply"},
      {"mesh", kTetraObj, "unknown mesh format (no extension)"},
      {"garbage.glb", std::string(200, 'z'), "cannot read"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    Write(c.name, c.bytes);
    ExpectOneLineError(Run({c.name, "--out", "keep.pbk"}), 2, c.name + ": ", c.rule);
    ExpectOneLineError(Run({c.name, "--out", "new.pbk", "--json"}), 2, c.name + ": ", c.rule);
  }
  ExpectOneLineError(Run({"missing.stl", "--out", "keep.pbk"}), 2, "missing.stl: ", "cannot read");
  fs::create_directories(dir_ / "dir.stl");
  ExpectOneLineError(Run({"dir.stl", "--out", "keep.pbk"}), 2, "dir.stl: ", "cannot read");
  // The existing output is untouched; no new output, no temporary file.
  EXPECT_EQ(ReadAll(dir_ / "keep.pbk"), "old contents");
  EXPECT_FALSE(fs::exists(dir_ / "new.pbk"));
  for (const std::string& f : Files()) EXPECT_EQ(f.find(".tmp"), std::string::npos) << f;
}

TEST_F(BakeCliTest, AFlattenedMeshIsTheUsersExitTwoInWordsAboutTheMesh) {
  // Issue 14, item 9: a UV sphere with every z set to 0 made `bake` fail its own model check
  // (exit 3, "vertex normal N must be a unit vector"). It is the input's problem: exit 2.
  std::string obj;
  const int rings = 12, segments = 24;
  obj += "v 0 0 0\n";  // the pole, flattened
  for (int i = 1; i < rings; ++i) {
    for (int j = 0; j < segments; ++j) {
      const double th = 3.14159265358979 * i / rings, ph = 2 * 3.14159265358979 * j / segments;
      obj += "v " + std::to_string(10 * std::sin(th) * std::cos(ph)) + " " +
             std::to_string(10 * std::sin(th) * std::sin(ph)) + " 0\n";
    }
  }
  obj += "v 0 0 0\n";
  auto id = [&](int i, int j) { return 2 + (i - 1) * segments + (j % segments); };
  const int last = 2 + (rings - 1) * segments;
  for (int j = 0; j < segments; ++j) {
    obj += "f 1 " + std::to_string(id(1, j)) + " " + std::to_string(id(1, j + 1)) + "\n";
    obj += "f " + std::to_string(last) + " " + std::to_string(id(rings - 1, j + 1)) + " " +
           std::to_string(id(rings - 1, j)) + "\n";
  }
  for (int i = 1; i < rings - 1; ++i) {
    for (int j = 0; j < segments; ++j) {
      obj += "f " + std::to_string(id(i, j)) + " " + std::to_string(id(i + 1, j)) + " " +
             std::to_string(id(i + 1, j + 1)) + "\n";
      obj += "f " + std::to_string(id(i, j)) + " " + std::to_string(id(i + 1, j + 1)) + " " +
             std::to_string(id(i, j + 1)) + "\n";
    }
  }
  Write("flat.obj", obj);
  ExpectOneLineError(Run({"flat.obj", "--out", "flat.pbk"}), 2, "flat.obj: ",
                     "the mesh has no thickness at ");
  EXPECT_FALSE(fs::exists(dir_ / "flat.pbk"));
}

TEST_F(BakeCliTest, NanVertexIsDroppedAtImportAndReportedAsARepair) {
  // The tetrahedron plus one facet with a NaN vertex (ASCII STL).
  std::string stl = "solid t\n";
  auto facet = [&](const char* a, const char* b, const char* c) {
    stl += std::string("facet normal 0 0 0\nouter loop\nvertex ") + a + "\nvertex " + b +
           "\nvertex " + c + "\nendloop\nendfacet\n";
  };
  facet("0 0 0", "0 10 0", "10 0 0");
  facet("0 0 0", "10 0 0", "0 0 10");
  facet("0 0 0", "0 0 10", "0 10 0");
  facet("10 0 0", "0 10 0", "0 0 10");
  facet("20 0 0", "nan 1 0", "20 1 1");
  stl += "endsolid t\n";
  Write("nan.stl", stl);
  const RunResult r = Run({"nan.stl", "--out", "nan.pbk", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Json j = ParseJson(r);
  ExpectJsonMatchesFile(j, dir_ / "nan.pbk");
  ASSERT_TRUE(HasRepair(j, "import_drop_non_finite")) << j.dump(2);
  for (const Json& rep : j.at("repairs")) {
    if (rep.at("kind") == "import_drop_non_finite") {
      EXPECT_EQ(rep.at("count"), 1);
    }
  }
  EXPECT_EQ(j.at("triangles"), 4);
  EXPECT_EQ(j.at("closed"), true);
  // The human report lists the drop too.
  const RunResult h = Run({"nan.stl", "--out", "nan2.pbk"});
  EXPECT_NE(h.out.find("import_drop_non_finite x1"), std::string::npos) << h.out;
}

TEST_F(BakeCliTest, NonManifoldEdgeIsCutIntoTwoClosedTetrahedra) {
  // Two outward tetrahedra (the second is the first turned 180 degrees about x) sharing the edge
  // from (0,0,0) to (10,0,0): four faces on one edge, a non-manifold edge. Cutting it apart gives
  // two closed components with 4 faces each and the two shared vertices doubled (6 -> 8).
  const std::string obj =
      "v 0 0 0\nv 10 0 0\nv 0 10 0\nv 0 0 10\nv 0 -10 0\nv 0 0 -10\n"
      "f 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n"
      "f 1 5 2\nf 1 2 6\nf 1 6 5\nf 2 5 6\n";
  Write("book.obj", obj);
  const RunResult r = Run({"book.obj", "--out", "book.pbk", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Json j = ParseJson(r);
  ExpectJsonMatchesFile(j, dir_ / "book.pbk");
  EXPECT_TRUE(HasRepair(j, "split_non_manifold_edges")) << j.at("repairs").dump(2);
  EXPECT_EQ(j.at("triangles"), 8);
  EXPECT_EQ(j.at("vertices"), 8);
  EXPECT_EQ(j.at("components"), 2);
  EXPECT_EQ(j.at("closed"), true);
}

// ---- --verify ----------------------------------------------------------------------------------

TEST_F(BakeCliTest, VerifyAcceptsABakedFileAndNamesTheRuleOfEachDamagedOne) {
  const std::string tetra = Write("tetra.obj", kTetraObj);
  const RunResult bake = Run({tetra, "--out", "good.pbk", "--json"});
  ASSERT_EQ(bake.exit_code, 0) << bake.err;
  const Json baked = ParseJson(bake);
  // Good: the same summary as the bake printed.
  const RunResult v = Run({"--verify", "good.pbk", "--json"});
  ASSERT_EQ(v.exit_code, 0) << v.err;
  const Json j = ParseJson(v);
  EXPECT_EQ(j.at("valid"), true);
  for (const char* key : {"checksum", "bytes", "triangles", "vertices", "components", "closed",
                          "hausdorff_error", "repairs", "units_scale_m", "bodies"}) {
    EXPECT_EQ(j.at(key), baked.at(key)) << key;
  }
  ExpectJsonMatchesFile(j, dir_ / "good.pbk");
  const RunResult human = Run({"--verify", "good.pbk"});
  EXPECT_EQ(human.exit_code, 0);
  EXPECT_NE(human.out.find("valid"), std::string::npos) << human.out;
  // Damaged copies.
  const std::string bytes = ReadAll(dir_ / "good.pbk");
  std::string flipped = bytes;
  flipped[bytes.size() - 3] ^= 0x40;
  Write("flipped.pbk", flipped);
  ExpectOneLineError(Run({"--verify", "flipped.pbk"}), 2,
                     "flipped.pbk: ", "checksum mismatch: stored 0x");
  Write("cut.pbk", bytes.substr(0, bytes.size() - 100));
  ExpectOneLineError(Run({"--verify", "cut.pbk", "--json"}), 2, "cut.pbk: ",
                     "truncated: header promises " + std::to_string(bytes.size()) +
                         " bytes, file has " + std::to_string(bytes.size() - 100));
  std::string v7 = bytes;
  v7[8] = 7;
  Write("v7.pbk", v7);
  ExpectOneLineError(Run({"--verify", "v7.pbk"}), 2,
                     "v7.pbk: ", "format version 7 is not supported (this build reads 1)");
  ExpectOneLineError(Run({"--verify", tetra}), 2, tetra + ": ", "not a Pliant baked mesh");
  Write("empty.pbk", "");
  ExpectOneLineError(Run({"--verify", "empty.pbk"}), 2, "empty.pbk: ", "empty file");
  ExpectOneLineError(Run({"--verify", "missing.pbk"}), 2, "missing.pbk: ", "cannot read");
}

TEST_F(BakeCliTest, VerifyRefusesAnEditedSummaryNamingEachFieldStoredAndRecomputed) {
  // Issue 14, item 12: the molar crown's summary edited (input_triangles 2 for 5,588 triangles,
  // components 5,588 for one body, self_intersections 2147483647) and its CRC recomputed.
  PLIANT_REQUIRE_MESH("molar_crown_fdi36.obj");
  const RunResult bake = Run({SharedMesh("molar_crown_fdi36.obj"), "--out", "good.pbk"});
  ASSERT_EQ(bake.exit_code, 0) << bake.err;
  const RunResult good = Run({"--verify", "good.pbk", "--json"});
  ASSERT_EQ(good.exit_code, 0) << good.err;
  const Json j = ParseJson(good);
  for (const char* field : {"components", "boundary_edges", "self_intersections"}) {
    EXPECT_NE(std::find(j.at("summary_recomputed").begin(), j.at("summary_recomputed").end(),
                        field),
              j.at("summary_recomputed").end())
        << field << " in " << j.dump();
  }
  std::string bytes = ReadAll(dir_ / "good.pbk");
  // The i32 summary after the two strings and unit_scale_m (baked_mesh.h's metadata).
  auto u32 = [&](size_t at) {
    std::uint32_t v = 0;
    for (int i = 0; i < 4; ++i) {
      v |= static_cast<std::uint32_t>(static_cast<unsigned char>(bytes[at + i])) << (8 * i);
    }
    return v;
  };
  auto put = [&](size_t at, std::uint32_t v) {
    for (int i = 0; i < 4; ++i) bytes[at + i] = static_cast<char>((v >> (8 * i)) & 0xffu);
  };
  const size_t source = 40;
  const size_t format = source + 4 + u32(source);
  const size_t summary = format + 4 + u32(format) + 8;
  ASSERT_EQ(u32(summary), 5588u);      // input_triangles
  ASSERT_EQ(u32(summary + 12), 1u);    // components
  ASSERT_EQ(u32(summary + 28), 0u);    // self_intersections
  put(summary, 2);
  put(summary + 12, 5588);
  put(summary + 28, 2147483647u);
  const uLong crc = crc32(crc32(0L, Z_NULL, 0),
                          reinterpret_cast<const Bytef*>(bytes.data()) + 40,
                          static_cast<uInt>(bytes.size() - 40));
  put(32, static_cast<std::uint32_t>(crc));
  Write("edited.pbk", bytes);
  for (const bool json : {false, true}) {
    const RunResult r = json ? Run({"--verify", "edited.pbk", "--json"})
                             : Run({"--verify", "edited.pbk"});
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_TRUE(r.out.empty()) << r.out;
    for (const char* line :
         {"edited.pbk: summary field \"input_triangles\" is 2, the bodies give 5588 (",
          "edited.pbk: summary field \"components\" is 5588, the bodies give 1 (",
          "edited.pbk: summary field \"self_intersections\" is 2147483647, the bodies give 0 (",
          "edited.pbk: the summary disagrees with the stored bodies in 3 fields"}) {
      EXPECT_NE(r.err.find(line), std::string::npos) << line << " in:\n" << r.err;
    }
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 4) << r.err;
  }
}

// ---- Shared real meshes (../shared/meshes/README.md) -------------------------------------------

TEST_F(BakeCliTest, CleanMolarCrownStaysOneClosedComponent) {
  PLIANT_REQUIRE_MESH("molar_crown_fdi36.obj");
  const RunResult r = Run({SharedMesh("molar_crown_fdi36.obj"), "--out", "m.pbk", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Json j = ParseJson(r);
  ExpectJsonMatchesFile(j, dir_ / "m.pbk");
  // README: closed, manifold, genus 0, 5,588 triangles, no defects.
  EXPECT_EQ(j.at("closed"), true);
  EXPECT_EQ(j.at("components"), 1);
  EXPECT_EQ(j.at("input_triangles"), 5588);
  EXPECT_EQ(j.at("hausdorff_error"), 0.0);
}

TEST_F(BakeCliTest, DebrisShellOfTheSecondMolarIsRemovedAndReported) {
  PLIANT_REQUIRE_MESH("molar_crown_fdi47_with_debris.obj");
  const RunResult r =
      Run({SharedMesh("molar_crown_fdi47_with_debris.obj"), "--out", "m.pbk", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Json j = ParseJson(r);
  ExpectJsonMatchesFile(j, dir_ / "m.pbk");
  // README: a floating debris shell of 6 triangles outside the closed crown.
  EXPECT_TRUE(HasRepair(j, "remove_debris")) << j.at("repairs").dump(2);
  EXPECT_EQ(j.at("components"), 1);
  EXPECT_EQ(j.at("closed"), true);
  EXPECT_EQ(j.at("input_triangles"), 5604);
  EXPECT_LE(j.at("triangles").get<int>(), 5604 - 6);
}

TEST_F(BakeCliTest, ArchSplitsIntoFourteenClosedCrowns) {
  PLIANT_REQUIRE_MESH("lower_arch_14_crowns.obj");
  const RunResult r = Run(
      {SharedMesh("lower_arch_14_crowns.obj"), "--out", "arch.pbk", "--bodies", "split", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Json j = ParseJson(r);
  const BakedMesh mesh = ExpectJsonMatchesFile(j, dir_ / "arch.pbk");
  // README: 14 closed bodies sharing no vertices, 83,262 triangles.
  EXPECT_EQ(j.at("bodies"), 14);
  EXPECT_EQ(j.at("components"), 14);
  EXPECT_EQ(j.at("closed"), true);
  EXPECT_EQ(j.at("bodies_split"), true);
  EXPECT_EQ(j.at("input_triangles"), 83262);
  EXPECT_TRUE(mesh.info.bodies_split);
}

TEST_F(BakeCliTest, OpenAortaKeepsItsEightHolesWhenAskedAndFillsThemOtherwise) {
  PLIANT_REQUIRE_MESH("descending_aorta_open_mm.stl");
  const std::string aorta = SharedMesh("descending_aorta_open_mm.stl");
  const RunResult open = Run({aorta, "--out", "open.pbk", "--holes", "open", "--json"});
  ASSERT_EQ(open.exit_code, 0) << open.err;
  const Json jo = ParseJson(open);
  ExpectJsonMatchesFile(jo, dir_ / "open.pbk");
  // README: open, 8 holes (vessel ends), 184 boundary edges.
  EXPECT_EQ(jo.at("closed"), false);
  EXPECT_EQ(jo.at("holes_found"), 8);
  EXPECT_EQ(jo.at("holes_filled"), 0);
  EXPECT_EQ(jo.at("boundary_edges"), 184);
  const RunResult fill = Run({aorta, "--out", "fill.pbk", "--json"});
  ASSERT_EQ(fill.exit_code, 0) << fill.err;
  const Json jf = ParseJson(fill);
  ExpectJsonMatchesFile(jf, dir_ / "fill.pbk");
  EXPECT_EQ(jf.at("holes_found"), 8);
  EXPECT_EQ(jf.at("holes_filled"), 8);
  EXPECT_EQ(jf.at("closed"), true);
  EXPECT_TRUE(HasRepair(jf, "fill_holes")) << jf.at("repairs").dump(2);
}

TEST_F(BakeCliTest, FemurSimplifiedToABudgetReportsItsHausdorffError) {
  PLIANT_REQUIRE_MESH("femur.stl");
  const RunResult r =
      Run({SharedMesh("femur.stl"), "--out", "f.pbk", "--max-triangles", "5000", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Json j = ParseJson(r);
  ExpectJsonMatchesFile(j, dir_ / "f.pbk");
  // README: closed, 20,308 triangles, 109 x 72 x 414 mm.
  EXPECT_EQ(j.at("input_triangles"), 20308);
  EXPECT_LE(j.at("triangles").get<int>(), 5000);
  EXPECT_EQ(j.at("closed"), true);
  // Simplification moves the surface: a positive error, and below 1 % of the 0.434 m diagonal
  // (edge collapse to a quarter of the faces of a smooth bone keeps a sub-millimetre surface).
  const double h = j.at("hausdorff_error").get<double>();
  EXPECT_GT(h, 0.0);
  EXPECT_LT(h, 0.01 * 0.434);
}

TEST_F(BakeCliTest, VasculatureGlbIsReadInMetresByDefault) {
  PLIANT_REQUIRE_MESH("vasculature_female.glb");
  // The largest shared mesh (218k triangles), baked once here (about 6 s) with its holes left open
  // (the vessel ends are 73 boundary loops; filling them is the aorta test's job).
  const RunResult r =
      Run({SharedMesh("vasculature_female.glb"), "--out", "v.pbk", "--holes", "open", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Json j = ParseJson(r);
  const BakedMesh mesh = ExpectJsonMatchesFile(j, dir_ / "v.pbk");
  EXPECT_EQ(j.at("units"), "m");
  EXPECT_EQ(j.at("units_defaulted"), true);
  EXPECT_EQ(j.at("units_scale_m"), 1.0);
  EXPECT_EQ(j.at("closed"), false);
  EXPECT_TRUE(j.at("warnings").empty()) << j.at("warnings").dump();
  // README: 0.20 x 0.58 x 0.17 m; the sphere must reach half the longest side.
  ASSERT_EQ(mesh.bodies.size(), 1u);
  EXPECT_GT(mesh.bodies[0].sphere.radius_m, 0.29);
}

}  // namespace
