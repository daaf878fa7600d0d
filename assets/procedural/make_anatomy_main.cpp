// pliant_make_anatomy: writes the procedural anatomy (assets/procedural) to a directory, one
// binary STL per body in millimetres (through assimp's exporter, format "stlb") and one JSON
// sidecar per anatomy with its geometric data in metres. Run at build time by the
// pliant_anatomy_assets target; exits non-zero with a one-line reason on any failure.
//
// molar_gingiva (a collar around the crown's cervical margin, crown frame) is written after the
// crown; the other outputs do not depend on it.
//
//   pliant_make_anatomy --out DIR [--molar-method boolean|direct]

#include <assimp/Exporter.hpp>
#include <assimp/scene.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "pliant/core/status.h"
#include "pliant/core/triangle_mesh.h"
#include "procedural/canal_tooth.h"
#include "procedural/molar_crown.h"
#include "procedural/molar_gingiva.h"
#include "procedural/ring_mesh.h"
#include "procedural/sulcus_scene.h"
#include "procedural/vessel_scene.h"

namespace {

using pliant::core::Status;
using pliant::core::TriangleMesh;
using nlohmann::json;

// Writes `mesh` (m) as binary STL in millimetres through assimp's exporter.
Status WriteStlMm(const TriangleMesh& mesh, const std::string& path) {
  aiScene scene;  // owns everything below (its destructor frees nodes, meshes and materials).
  scene.mRootNode = new aiNode();
  scene.mMaterials = new aiMaterial*[1];
  scene.mMaterials[0] = new aiMaterial();
  scene.mNumMaterials = 1;
  scene.mMeshes = new aiMesh*[1];
  scene.mMeshes[0] = new aiMesh();
  scene.mNumMeshes = 1;
  scene.mRootNode->mMeshes = new unsigned int[1];
  scene.mRootNode->mMeshes[0] = 0;
  scene.mRootNode->mNumMeshes = 1;
  aiMesh* out = scene.mMeshes[0];
  out->mMaterialIndex = 0;
  out->mPrimitiveTypes = aiPrimitiveType_TRIANGLE;
  out->mNumVertices = static_cast<unsigned int>(mesh.vertices_m.size());
  out->mVertices = new aiVector3D[out->mNumVertices];
  for (unsigned int v = 0; v < out->mNumVertices; ++v) {
    const Eigen::Vector3d p = mesh.vertices_m[v] * 1e3;  // m -> mm, then one rounding to float.
    out->mVertices[v] = aiVector3D(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()));
  }
  out->mNumFaces = static_cast<unsigned int>(mesh.triangles.size());
  out->mFaces = new aiFace[out->mNumFaces];
  for (unsigned int f = 0; f < out->mNumFaces; ++f) {
    out->mFaces[f].mNumIndices = 3;
    out->mFaces[f].mIndices = new unsigned int[3];
    for (int k = 0; k < 3; ++k) out->mFaces[f].mIndices[k] = static_cast<unsigned int>(mesh.triangles[f][k]);
  }
  Assimp::Exporter exporter;
  if (exporter.Export(&scene, "stlb", path) != aiReturn_SUCCESS) {
    return Status::Error(path + ": cannot write binary STL (assimp: " + exporter.GetErrorString() + ")");
  }
  return Status::Ok();
}

// A mesh written only when closed and outward (the generator's own check of every output).
Status WriteChecked(const TriangleMesh& mesh, const std::filesystem::path& path) {
  const pliant::assets::MeshTopology topo = pliant::assets::ComputeMeshTopology(mesh);
  if (!topo.closed_oriented() || !(pliant::assets::SignedVolume(mesh) > 0.0)) {
    return Status::Error(path.string() + ": mesh is not closed and outward (" + std::to_string(topo.boundary_edges) +
                         " boundary, " + std::to_string(topo.misoriented_edges) + " misoriented edges)");
  }
  return WriteStlMm(mesh, path.string());
}

json Vec(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }
json Polyline(const std::vector<Eigen::Vector3d>& points) {
  json a = json::array();
  for (const Eigen::Vector3d& p : points) a.push_back(Vec(p));
  return a;
}
json MeshInfo(const std::string& file, const TriangleMesh& mesh) {
  return json{{"file", file}, {"units", "mm"}, {"triangles", mesh.num_triangles()}, {"vertices", mesh.num_vertices()},
              {"volume_m3", pliant::assets::SignedVolume(mesh)}};
}
json Counts(const std::vector<int>& regions, int num) {
  std::vector<int> c(static_cast<size_t>(num), 0);
  for (int r : regions) ++c[static_cast<size_t>(r)];
  return c;
}

Status WriteJson(const json& j, const std::filesystem::path& path) {
  std::ofstream file(path);
  file << j.dump(2) << "\n";
  if (!file) return Status::Error(path.string() + ": cannot write");
  return Status::Ok();
}

Status Run(const std::filesystem::path& dir, pliant::assets::CavityMethod molar_method) {
  namespace assets = pliant::assets;
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return Status::Error(dir.string() + ": cannot create directory (" + ec.message() + ")");
  Status s;
  // Molar crown with a Class I cavity.
  assets::MolarCrownDef molar_def;
  molar_def.method = molar_method;
  assets::MolarCrown molar;
  if (!(s = assets::MakeMolarCrown(molar_def, &molar)).ok()) return s;
  if (!(s = WriteChecked(molar.mesh, dir / "molar_crown.stl")).ok()) return s;
  const assets::MolarCrownData& md = molar.data;
  json mj{{"anatomy", "molar_crown"}, {"units", "m"},
          {"mesh", MeshInfo("molar_crown.stl", molar.mesh)},
          {"cavity_method", molar_method == assets::CavityMethod::kBoolean ? "boolean" : "direct"},
          {"region_names", {"outer", "wall", "floor"}}, {"region_triangles", Counts(molar.regions, 3)},
          {"regions", molar.regions},
          {"margin_m", Polyline(md.margin_m)}, {"floor_outline_m", Polyline(md.floor_outline_m)},
          {"fossa_z_m", md.fossa_z_m}, {"floor_z_m", md.floor_z_m}, {"floor_depth_m", md.floor_depth_m},
          {"crown_height_m", md.crown_height_m}, {"cusp_tips_m", Polyline(md.cusp_tips_m)},
          {"cusp_names", {"MB", "DB", "DL", "ML"}}, {"cavity_volume_m3", md.cavity_volume_m3}};
  if (!(s = WriteJson(mj, dir / "molar_crown.json")).ok()) return s;

  // Gingival collar around the molar crown's cervical margin (same frame as the crown).
  assets::MolarGingiva gingiva;
  if (!(s = assets::MakeMolarGingiva(assets::MolarGingivaDef(), &gingiva)).ok()) return s;
  if (!(s = WriteChecked(gingiva.mesh, dir / "molar_gingiva.stl")).ok()) return s;
  const assets::MolarGingivaData& gd = gingiva.data;
  json gj{{"anatomy", "molar_gingiva"}, {"units", "m"}, {"mesh", MeshInfo("molar_gingiva.stl", gingiva.mesh)},
          {"region_names", {"sulcular", "oral", "base"}}, {"region_triangles", Counts(gingiva.regions, 3)},
          {"regions", gingiva.regions},
          {"crest_m", Polyline(gd.crest_m)}, {"outer_top_m", Polyline(gd.outer_top_m)}, {"gap_m", gd.gap_m},
          {"crest_z_m", gd.crest_z_m}, {"base_z_m", gd.base_z_m}, {"outer_z_m", gd.outer_z_m}};
  if (!(s = WriteJson(gj, dir / "molar_gingiva.json")).ok()) return s;

  // Tooth with a curved root canal.
  assets::CanalTooth canal;
  if (!(s = assets::MakeCanalTooth(assets::CanalToothDef(), &canal)).ok()) return s;
  if (!(s = WriteChecked(canal.mesh, dir / "canal_tooth.stl")).ok()) return s;
  const assets::CanalToothData& cd = canal.data;
  json cj{{"anatomy", "canal_tooth"}, {"units", "m"}, {"mesh", MeshInfo("canal_tooth.stl", canal.mesh)},
          {"region_names", {"outer", "access", "canal"}}, {"region_triangles", Counts(canal.regions, 3)},
          {"regions", canal.regions},
          {"centreline_m", Polyline(cd.centreline_m)}, {"arc_length_m", cd.arc_length_m}, {"radius_m", cd.radius_m},
          {"working_length_m", cd.working_length_m}, {"occlusal_reference_m", Vec(cd.occlusal_reference_m)},
          {"orifice_m", Vec(cd.orifice_m)}, {"terminus_m", Vec(cd.terminus_m)}, {"apex_m", Vec(cd.apex_m)},
          {"curve_start_m", Vec(cd.curve_start_m)}, {"arc_radius_m", cd.arc_radius_m},
          {"arc_angle_rad", cd.arc_angle_rad}, {"schneider_angle_rad", cd.schneider_angle_rad},
          {"orifice_radius_m", cd.orifice_radius_m}, {"apical_radius_m", cd.apical_radius_m}};
  if (!(s = WriteJson(cj, dir / "canal_tooth.json")).ok()) return s;

  // Tooth in gingiva with a sulcus.
  assets::SulcusScene sulcus;
  if (!(s = assets::MakeSulcusScene(assets::SulcusSceneDef(), &sulcus)).ok()) return s;
  if (!(s = WriteChecked(sulcus.tooth, dir / "sulcus_tooth.stl")).ok()) return s;
  if (!(s = WriteChecked(sulcus.gingiva, dir / "sulcus_gingiva.stl")).ok()) return s;
  json sites = json::array();
  for (int i = 0; i < assets::kProbingSites; ++i) {
    const assets::ProbingSiteData& site = sulcus.data.sites[i];
    sites.push_back({{"name", assets::ProbingSiteName(static_cast<assets::ProbingSite>(i))},
                     {"section_angle_rad", site.section_angle_rad}, {"entry_m", Vec(site.entry_m)},
                     {"bottom_m", Vec(site.bottom_m)}, {"direction", Vec(site.direction)},
                     {"depth_m", site.depth_m}, {"midline_m", Polyline(site.midline_m)}});
  }
  json sj{{"anatomy", "sulcus"}, {"units", "m"},
          {"meshes", {{"tooth", MeshInfo("sulcus_tooth.stl", sulcus.tooth)}, {"gingiva", MeshInfo("sulcus_gingiva.stl", sulcus.gingiva)}}},
          {"sulcus_width_m", sulcus.data.sulcus_width_m}, {"attachment_clearance_m", sulcus.data.attachment_clearance_m},
          {"margin_depth_m", sulcus.data.margin_depth_m}, {"sites", sites}};
  if (!(s = WriteJson(sj, dir / "sulcus.json")).ok()) return s;

  // Curved vessel.
  assets::VesselScene vessel;
  if (!(s = assets::MakeVesselScene(assets::VesselSceneDef(), &vessel)).ok()) return s;
  if (!(s = WriteChecked(vessel.mesh, dir / "vessel.stl")).ok()) return s;
  const assets::VesselSceneData& vd = vessel.data;
  json vj{{"anatomy", "vessel"}, {"units", "m"}, {"mesh", MeshInfo("vessel.stl", vessel.mesh)},
          {"closed", true}, {"region_names", {"outer_wall", "lumen", "end"}},
          {"region_triangles", Counts(vessel.regions, 3)}, {"regions", vessel.regions},
          {"centreline_m", Polyline(vd.centreline_m)}, {"arc_length_m", vd.arc_length_m},
          {"inner_radius_m", vd.inner_radius_m}, {"outer_radius_m", vd.outer_radius_m}, {"length_m", vd.length_m},
          {"entry_m", Vec(vd.entry_m)}, {"entry_direction", Vec(vd.entry_direction)}, {"target_m", Vec(vd.target_m)},
          {"target_arc_length_m", vd.target_arc_length_m}, {"bend_radius_m", vd.bend_radius_m},
          {"bend_angle_rad", vd.bend_angle_rad}};
  return WriteJson(vj, dir / "vessel.json");
}

}  // namespace

int main(int argc, char** argv) {
  std::string out;
  pliant::assets::CavityMethod method = pliant::assets::CavityMethod::kBoolean;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--help" || arg == "-h") {
      std::printf("usage: pliant_make_anatomy --out DIR [--molar-method boolean|direct]\n"
                  "Writes molar_crown + molar_gingiva, canal_tooth, sulcus_tooth + sulcus_gingiva and vessel as binary STL (mm)\n"
                  "with JSON sidecars (m) into DIR.\n");
      return 0;
    } else if (arg == "--out" && i + 1 < argc) {
      out = argv[++i];
    } else if (arg == "--molar-method" && i + 1 < argc) {
      const std::string m = argv[++i];
      if (m == "boolean") {
        method = pliant::assets::CavityMethod::kBoolean;
      } else if (m == "direct") {
        method = pliant::assets::CavityMethod::kDirect;
      } else {
        std::fprintf(stderr, "pliant_make_anatomy: --molar-method must be boolean or direct (got %s)\n", m.c_str());
        return 2;
      }
    } else {
      std::fprintf(stderr, "pliant_make_anatomy: unknown argument %s (see --help)\n", arg.c_str());
      return 2;
    }
  }
  if (out.empty()) {
    std::fprintf(stderr, "pliant_make_anatomy: --out DIR is required (see --help)\n");
    return 2;
  }
  const Status status = Run(out, method);
  if (!status.ok()) {
    std::fprintf(stderr, "pliant_make_anatomy: %s\n", status.message().c_str());
    return 1;
  }
  return 0;
}
