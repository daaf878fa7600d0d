// `pliant bake` on the mutated real meshes of issue 14, item 9 (all coordinates zero, an OBJ with
// one vertex line duplicated, a PLY of integer coordinates) and on the importer's reproducers
// (items 2-5), as a real process: each is the user's input (exit 2, one line naming the file) or
// bakes into a file that `bake --verify` accepts; never exit 3 with an internal validator message,
// never a signal.

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "cli_test.h"

namespace pliant::test {
namespace {

class BakeHostileTest : public CliTest {
 protected:
  RunResult Bake(const std::vector<std::string>& args) {
    std::vector<std::string> full = {"bake"};
    full.insert(full.end(), args.begin(), args.end());
    return RunExe(PLIANT_EXE, full);
  }

  // Bakes `name` (in the test directory): exit 2 with one line naming it, or exit 0 with a file
  // that verifies. Returns the exit code.
  int ExpectRefusedOrBaked(const std::string& name) {
    const RunResult r = Bake({name, "--out", name + ".pbk"});
    EXPECT_TRUE(r.exit_code == 0 || r.exit_code == 2) << name << ": exit " << r.exit_code << ": " << r.err;
    if (r.exit_code == 2) {
      EXPECT_EQ(r.err.rfind(name + ": ", 0), 0u) << r.err;
      EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << "not one line: " << r.err;
      EXPECT_FALSE(fs::exists(dir_ / (name + ".pbk"))) << "a refused bake wrote " << name << ".pbk";
    } else if (r.exit_code == 0) {
      const RunResult v = Bake({"--verify", name + ".pbk"});
      EXPECT_EQ(v.exit_code, 0) << v.err;
    }
    return r.exit_code;
  }

  // The OBJ lines of the shipped molar crown (MIT, tests/data/meshes/README.md).
  std::vector<std::string> MolarLines() {
    std::ifstream in(fs::path(PLIANT_SHARED_MESH_DIR) / "molar_crown_fdi36.obj");
    std::vector<std::string> lines;
    for (std::string line; std::getline(in, line);) lines.push_back(line);
    return lines;
  }
};

std::string Join(const std::vector<std::string>& lines) {
  std::string s;
  for (const std::string& l : lines) s += l + "\n";
  return s;
}

TEST_F(BakeHostileTest, MutatedRealMeshesAreRefusedInWordsOrBaked) {
  const std::vector<std::string> molar = MolarLines();
  if (molar.empty()) GTEST_SKIP() << "needs " << PLIANT_SHARED_MESH_DIR << "/molar_crown_fdi36.obj";
  // All coordinates zero: every triangle has zero area.
  std::vector<std::string> zero = molar;
  for (std::string& l : zero) {
    if (l.rfind("v ", 0) == 0) l = "v 0 0 0";
  }
  Write("zero.obj", Join(zero));
  EXPECT_EQ(ExpectRefusedOrBaked("zero.obj"), 2);
  // One vertex line duplicated (every later index then names its predecessor), early and late.
  for (const int which : {100, 2000}) {
    std::vector<std::string> dup;
    int v = 0;
    for (const std::string& l : molar) {
      dup.push_back(l);
      if (l.rfind("v ", 0) == 0 && ++v == which) dup.push_back(l);
    }
    const std::string name = "dup" + std::to_string(which) + ".obj";
    Write(name, Join(dup));
    ExpectRefusedOrBaked(name);
  }
  // A PLY of integer coordinates (the crown rounded to whole millimetres: most triangles collapse).
  std::vector<std::string> vertices;
  std::vector<std::string> faces;
  for (const std::string& l : molar) {
    std::istringstream in(l);
    std::string tag;
    in >> tag;
    if (tag == "v") {
      double x = 0, y = 0, z = 0;
      in >> x >> y >> z;
      vertices.push_back(std::to_string(static_cast<long>(std::lround(x))) + " " +
                         std::to_string(static_cast<long>(std::lround(y))) + " " +
                         std::to_string(static_cast<long>(std::lround(z))));
    } else if (tag == "f") {
      std::string f = "3";
      for (int k = 0; k < 3; ++k) {
        std::string corner;
        in >> corner;
        f += " " + std::to_string(std::stol(corner.substr(0, corner.find('/'))) - 1);
      }
      faces.push_back(f);
    }
  }
  std::string ply = "ply\nformat ascii 1.0\nelement vertex " + std::to_string(vertices.size()) +
                    "\nproperty int x\nproperty int y\nproperty int z\nelement face " +
                    std::to_string(faces.size()) + "\nproperty list uchar int vertex_indices\nend_header\n";
  ply += Join(vertices) + Join(faces);
  Write("int.ply", ply);
  ExpectRefusedOrBaked("int.ply");
}

// The importer's reproducers through the whole command (the sandbox's unit tests are in
// tests/core/mesh_import_test.cpp): exit 2 naming the file, within the test's time.
TEST_F(BakeHostileTest, ImporterCrashesAndHangsAreExitTwoNamingTheFile) {
  const fs::path regressions = fs::path(PLIANT_SOURCE_DIR) / "tests/fuzz/regressions/mesh_import";
  int ran = 0;
  for (const char* name : {"item2_face_count_minus_inf.ply", "item3_binary_no_end_header_300.ply",
                           "item3_binary_no_end_header_20k.ply", "item4_ascii_21_bytes.ply",
                           "item5_vertex_1000000000.ply", "zero_index_binary_face.ply"}) {
    fs::copy_file(regressions / name, dir_ / name, fs::copy_options::overwrite_existing);
    EXPECT_EQ(ExpectRefusedOrBaked(name), 2) << name;
    ++ran;
  }
  EXPECT_EQ(ran, 6);
}

}  // namespace
}  // namespace pliant::test
