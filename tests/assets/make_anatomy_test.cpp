// The generator executable: it writes every anatomy as binary STL in millimetres with a JSON
// sidecar, and core's ImportMesh (unit_scale_m = 1e-3) reads each back with the same triangles
// and the vertex positions within float32 rounding.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "pliant/core/mesh_import.h"
#include "procedural/canal_tooth.h"
#include "procedural/molar_crown.h"
#include "procedural/sulcus_scene.h"
#include "procedural/vessel_scene.h"

namespace pliant::assets {
namespace {

namespace fs = std::filesystem;

// Writes the anatomy into a fresh directory (one per test: ctest may run them in parallel) with the
// built generator.
fs::path Generate(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("pliant_make_anatomy_" + name);
  fs::remove_all(dir);
  const std::string command = std::string("\"") + PLIANT_MAKE_ANATOMY + "\" --out \"" + dir.string() + "\"";
  EXPECT_EQ(std::system(command.c_str()), 0) << command;
  return dir;
}

// Float32 rounding bound (m) for millimetre coordinates up to |x|max mm: half an ulp,
// 2^(floor(log2 |x|max) - 24) mm, plus the 1e-3 scale's own double rounding.
double FloatBoundM(const core::TriangleMesh& mesh) {
  double max_mm = 0.0;
  for (const Eigen::Vector3d& v : mesh.vertices_m) max_mm = std::max(max_mm, v.cwiseAbs().maxCoeff() * 1e3);
  return std::ldexp(1.0, static_cast<int>(std::floor(std::log2(max_mm))) - 24) * 1e-3 * (1 + 1e-9);
}

void ExpectRoundTrip(const fs::path& file, const core::TriangleMesh& mesh) {
  std::vector<core::TriangleMesh> read;
  core::MeshImportOptions options;
  options.unit_scale_m = 1e-3;
  core::MeshImportReport report;
  const core::Status status = core::ImportMesh(file.string(), options, &read, &report);
  ASSERT_TRUE(status.ok()) << status.message();
  ASSERT_EQ(read.size(), 1u);
  EXPECT_EQ(report.source_format, "stl-binary");
  EXPECT_EQ(report.num_dropped(), 0);
  ASSERT_EQ(read[0].num_triangles(), mesh.num_triangles()) << file;
  EXPECT_EQ(read[0].num_vertices(), mesh.num_vertices()) << file;  // no two vertices merged.
  // Corner by corner, triangle order kept (assimp's STL reader and join keep face order).
  const double bound = FloatBoundM(mesh);
  double worst = 0.0;
  for (int t = 0; t < mesh.num_triangles(); ++t) {
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d d = read[0].vertices_m[read[0].triangles[t][k]] - mesh.vertices_m[mesh.triangles[t][k]];
      worst = std::max(worst, d.cwiseAbs().maxCoeff());
    }
  }
  EXPECT_LE(worst, bound) << file;
  std::printf("%s: %d triangles, worst coordinate error %.3g m (bound %.3g m)\n", file.filename().c_str(), mesh.num_triangles(), worst, bound);
}

nlohmann::json ReadJson(const fs::path& file) {
  std::ifstream in(file);
  EXPECT_TRUE(in.good()) << file;
  return nlohmann::json::parse(in, nullptr, false);
}

TEST(MakeAnatomy, WritesStlThatImportReadsBackWithinFloatRounding) {
  const fs::path dir = Generate("round_trip");
  MolarCrown molar;
  ASSERT_TRUE(MakeMolarCrown(MolarCrownDef(), &molar).ok());
  ExpectRoundTrip(dir / "molar_crown.stl", molar.mesh);
  CanalTooth canal;
  ASSERT_TRUE(MakeCanalTooth(CanalToothDef(), &canal).ok());
  ExpectRoundTrip(dir / "canal_tooth.stl", canal.mesh);
  SulcusScene sulcus;
  ASSERT_TRUE(MakeSulcusScene(SulcusSceneDef(), &sulcus).ok());
  ExpectRoundTrip(dir / "sulcus_tooth.stl", sulcus.tooth);
  ExpectRoundTrip(dir / "sulcus_gingiva.stl", sulcus.gingiva);
  VesselScene vessel;
  ASSERT_TRUE(MakeVesselScene(VesselSceneDef(), &vessel).ok());
  ExpectRoundTrip(dir / "vessel.stl", vessel.mesh);
}

TEST(MakeAnatomy, SidecarsHoldTheGeometricData) {
  const fs::path dir = Generate("sidecars");
  CanalTooth canal;
  ASSERT_TRUE(MakeCanalTooth(CanalToothDef(), &canal).ok());
  const nlohmann::json c = ReadJson(dir / "canal_tooth.json");
  ASSERT_FALSE(c.is_discarded());
  EXPECT_EQ(c["working_length_m"].get<double>(), canal.data.working_length_m);  // %.17g round trip.
  EXPECT_EQ(c["centreline_m"].size(), canal.data.centreline_m.size());
  EXPECT_EQ(c["regions"].size(), static_cast<size_t>(canal.mesh.num_triangles()));
  const nlohmann::json s = ReadJson(dir / "sulcus.json");
  ASSERT_EQ(s["sites"].size(), 6u);
  EXPECT_EQ(s["sites"][2]["name"], "DB");
  EXPECT_EQ(s["sites"][2]["depth_m"].get<double>(), SulcusSceneDef().sulcus_depth_m[2]);
  const nlohmann::json m = ReadJson(dir / "molar_crown.json");
  EXPECT_EQ(m["floor_depth_m"].get<double>(), MolarCrownDef().cavity_depth_m);
  EXPECT_EQ(m["cavity_method"], "boolean");
  const nlohmann::json v = ReadJson(dir / "vessel.json");
  EXPECT_EQ(v["target_m"].size(), 3u);
  EXPECT_EQ(v["inner_radius_m"].get<double>(), VesselSceneDef().inner_radius_m);
}

TEST(MakeAnatomy, MissingOutputDirectoryArgumentFails) {
  const std::string command = std::string("\"") + PLIANT_MAKE_ANATOMY + "\" 2>/dev/null";
  EXPECT_NE(std::system(command.c_str()), 0);
}

}  // namespace
}  // namespace pliant::assets
