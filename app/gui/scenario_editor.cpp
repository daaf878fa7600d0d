// The scenario editor's model (scenario_editor.h).
//
// [SECTION] Import and bake
// [SECTION] Files (temporary file + rename)
// [SECTION] Create and open
// [SECTION] Fields
// [SECTION] Zones
// [SECTION] Validate and save

#include "scenario_editor.h"

#include "pliant/core/user_file.h"

#include <unistd.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <system_error>

#include "i18n.h"  // N_
#include "pliant/core/bounding_sphere.h"
#include "pliant/core/instrument_preset.h"
#include "pliant/core/mesh_bake.h"
#include "pliant/core/mesh_import.h"
#include "pliant/core/capsule_mesh_query.h"
#include "pliant/curriculum/scenario_writer.h"
#include "pliant/haptics/scene_client.h"
#include "pliant/haptics/scene_run.h"

namespace pliant::app::gui {
namespace {

namespace fs = std::filesystem;
using core::Status;
using Json = nlohmann::ordered_json;

constexpr const char* kScenesFolder = "scenes";
constexpr const char* kMeshExtension = ".pbk";

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// A fresh private folder under the system's temporary directory.
std::string MakeStagingDir() {
  static std::atomic<int> counter{0};
  std::error_code ec;
  const fs::path base = fs::temp_directory_path(ec);
  for (int attempt = 0; attempt < 100; ++attempt) {
    const fs::path dir = (ec ? fs::path("/tmp") : base) /
                         ("pliant-editor-" + std::to_string(::getpid()) + "-" +
                          std::to_string(counter.fetch_add(1)));
    std::error_code e2;
    if (fs::create_directory(dir, e2)) {
      fs::create_directories(dir / kScenesFolder, e2);
      return dir.string();
    }
  }
  return "";
}

// The mount of a scene document's instrument (kept when the preset changes).
Json MountOf(const Json& instrument) {
  if (instrument.is_object() && instrument.contains("mount")) return instrument["mount"];
  return Json();
}

}  // namespace

// ---- [SECTION] Import and bake ------------------------------------------------------------------

double MeshUnitScale(const std::string& units) {
  if (units == "m") return 1.0;
  if (units == "mm") return 1e-3;
  if (units == "cm") return 1e-2;
  if (units == "um") return 1e-6;
  if (units == "in") return 0.0254;
  return 0.0;
}

Eigen::Matrix3d OrientationRotation(const core::TriangleMesh& mesh, const MeshOrientation& orientation) {
  Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
  if (orientation.occlusal_up && mesh.vertices_m.size() >= 4) {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero(), lo = mesh.vertices_m[0], hi = lo;
    for (const Eigen::Vector3d& v : mesh.vertices_m) {
      mean += v;
      lo = lo.cwiseMin(v);
      hi = hi.cwiseMax(v);
    }
    mean /= static_cast<double>(mesh.vertices_m.size());
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (const Eigen::Vector3d& v : mesh.vertices_m) cov += (v - mean) * (v - mean).transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);  // ascending eigenvalues
    Eigen::Vector3d up = eig.eigenvectors().col(0);
    Eigen::Vector3d major = eig.eigenvectors().col(2);
    if (up.dot(mean - 0.5 * (lo + hi)) < 0.0) up = -up;  // the centroid's side is up
    const Eigen::Vector3d second = up.cross(major).normalized();
    Eigen::Matrix3d frame;  // rows: the new x (major), y, z (up) in the old frame
    frame.row(0) = second.cross(up).normalized().transpose();
    frame.row(1) = second.transpose();
    frame.row(2) = up.transpose();
    r = frame;
  }
  const double k = 3.14159265358979323846 / 180.0;
  const Eigen::Matrix3d turn = (Eigen::AngleAxisd(orientation.rotate_deg.z() * k, Eigen::Vector3d::UnitZ()) *
                                Eigen::AngleAxisd(orientation.rotate_deg.y() * k, Eigen::Vector3d::UnitY()) *
                                Eigen::AngleAxisd(orientation.rotate_deg.x() * k, Eigen::Vector3d::UnitX()))
                                   .toRotationMatrix();
  return turn * r;
}

namespace {

// Turns `mesh` by `r` about its bounding-box centre (normals are recomputed by the bake).
void RotateAboutBoxCentre(const Eigen::Matrix3d& r, core::TriangleMesh* mesh) {
  if (mesh->vertices_m.empty() || r.isIdentity(0.0)) return;
  Eigen::Vector3d lo = mesh->vertices_m[0], hi = lo;
  for (const Eigen::Vector3d& v : mesh->vertices_m) lo = lo.cwiseMin(v), hi = hi.cwiseMax(v);
  const Eigen::Vector3d c = 0.5 * (lo + hi);
  for (Eigen::Vector3d& v : mesh->vertices_m) v = r * (v - c) + c;
  for (Eigen::Vector3d& n : mesh->vertex_normals) n = r * n;
  for (Eigen::Vector3d& n : mesh->face_normals) n = r * n;
  for (Eigen::Vector3d& n : mesh->edge_normals) n = r * n;
}

// The import step of ImportAndBakeMesh and InspectMesh: one merged body in metres.
Status ImportOneBody(const std::string& path, const std::string& units, core::TriangleMesh* out,
                     core::MeshImportReport* report, double* scale_out) {
  const std::string ext = Lower(fs::path(path).extension().string());
  if (ext != ".stl" && ext != ".obj" && ext != ".ply" && ext != ".gltf" && ext != ".glb") {
    return Status::Error(path + ": unknown mesh format \"" + ext +
                         "\" (the mesh must be .stl, .obj, .ply, .gltf or .glb)");
  }
  const std::string used = units.empty() ? (ext == ".gltf" || ext == ".glb" ? "m" : "mm") : units;
  const double scale = MeshUnitScale(used);
  if (scale <= 0.0) return Status::Error(path + ": units must be one of m, mm, cm, um, in (got \"" + used + "\")");
  core::MeshImportOptions import_options;
  import_options.unit_scale_m = scale;
  import_options.bodies = core::MeshImportOptions::Bodies::kMerge;
  std::vector<core::TriangleMesh> imported;
  if (Status s = core::ImportMesh(path, import_options, &imported, report); !s.ok()) return s;
  if (imported.size() != 1) return Status::Error(path + ": import gave no single body");
  *out = std::move(imported[0]);
  *scale_out = scale;
  return Status::Ok();
}

}  // namespace

Status InspectMesh(const std::string& path, const std::string& units, const MeshOrientation& orientation,
                   MeshInspection* out) {
  try {
    core::TriangleMesh mesh;
    core::MeshImportReport report;
    double scale = 1.0;
    if (Status s = ImportOneBody(path, units, &mesh, &report, &scale); !s.ok()) return s;
    MeshInspection m;
    m.rotation = OrientationRotation(mesh, orientation);
    RotateAboutBoxCentre(m.rotation, &mesh);
    Eigen::Vector3d lo = mesh.vertices_m[0], hi = lo;
    for (const Eigen::Vector3d& v : mesh.vertices_m) lo = lo.cwiseMin(v), hi = hi.cwiseMax(v);
    m.extent_m = hi - lo;
    m.triangles = mesh.num_triangles();
    const double largest = m.extent_m.maxCoeff();
    if (!(largest >= 1e-3 && largest <= 0.3)) {
      char t[160];
      std::snprintf(t, sizeof t, "the mesh is %.3g mm across in these units: check the units (anatomy is 1-300 mm)",
                    largest * 1e3);
      m.units_warning = t;
    }
    *out = m;
    return Status::Ok();
  } catch (const std::exception& e) {
    return Status::Error(path + ": import failed: " + e.what());
  }
}

Status ImportAndBakeMesh(const std::string& path, const std::string& units,
                         const std::function<void(double, const char*)>& progress,
                         core::BakedMesh* out, const MeshOrientation& orientation) {
  try {
    // 1. Import (one merged body), 5 % of the bar; turned as asked.
    if (progress) progress(0.0, "import");
    std::vector<core::TriangleMesh> imported(1);
    core::MeshImportReport report;
    double scale = 1.0;
    if (Status s = ImportOneBody(path, units, &imported[0], &report, &scale); !s.ok()) return s;
    RotateAboutBoxCentre(OrientationRotation(imported[0], orientation), &imported[0]);
    // 2. Bake (holes filled, debris removed), the rest of the bar.
    core::BakeOptions options;
    options.progress = [&](double f, const char* stage) {
      if (progress) progress(0.05 + 0.95 * std::clamp(f, 0.0, 1.0), stage);
    };
    core::TriangleMesh mesh;
    core::BakeReport bake;
    if (Status s = core::BakeMesh(imported[0], options, &mesh, &bake); !s.ok()) {
      return Status::Error(path + ": bake failed: " + s.message());
    }
    // 3. The collision body and the summary, as `pliant bake` writes them.
    core::BakedMesh baked;
    core::BakedMeshInfo& info = baked.info;
    info.source_file = fs::path(path).filename().string();
    info.source_format = report.source_format;
    info.unit_scale_m = scale;
    info.input_triangles = report.triangles;
    info.triangles = bake.triangles;
    info.vertices = bake.vertices;
    info.components = bake.components;
    info.closed = bake.closed;
    info.boundary_edges = bake.boundary_edges;
    info.holes_found = bake.holes_found;
    info.holes_filled = bake.holes_filled;
    info.self_intersections = bake.self_intersections;
    info.hausdorff_error_m = bake.hausdorff_error_m;
    info.repairs = bake.repairs;
    if (Status s = core::CheckMeshThickness(mesh); !s.ok()) {
      return Status::Error(path + ": " + s.message());
    }
    core::CollisionBody body;
    if (Status s = core::MakeCollisionBody(std::move(mesh), bake.closed, &body); !s.ok()) {
      return Status::Error(path + ": bake failed: " + s.message());
    }
    baked.bodies.push_back(std::move(body));
    if (Status s = core::ValidateBakedMesh(baked); !s.ok()) {
      return Status::Error(path + ": bake failed: the result is not a valid collision model: " +
                           s.message());
    }
    if (progress) progress(1.0, "done");
    *out = std::move(baked);
    return Status::Ok();
  } catch (const std::exception& e) {
    return Status::Error(path + ": import failed: " + e.what());
  }
}

// ---- [SECTION] Files (temporary file + rename) --------------------------------------------------

namespace {

// Copies `from` to `to` through a temporary file and a rename.
Status CopyFileAtomic(const std::string& from, const std::string& to) {
  const std::string tmp = to + ".tmp-" + std::to_string(::getpid());
  std::error_code ec;
  fs::copy_file(from, tmp, fs::copy_options::overwrite_existing, ec);
  if (!ec) fs::rename(tmp, to, ec);
  if (ec) {
    std::error_code e2;
    fs::remove(tmp, e2);
    return Status::Error(to + ": cannot write (" + ec.message() + ")");
  }
  return Status::Ok();
}

}  // namespace

// ---- [SECTION] Create and open ------------------------------------------------------------------

ScenarioEditor::ScenarioEditor() = default;

ScenarioEditor::~ScenarioEditor() {
  if (!staging_dir_.empty()) {
    std::error_code ec;
    fs::remove_all(staging_dir_, ec);
  }
}

Status ScenarioEditor::CreateNew(const std::string& name, const core::BakedMesh& mesh,
                                 const std::string& instrument, curriculum::ExerciseType type) {
  if (!curriculum::IsScenarioName(name)) {
    return Status::Error("new scenario: name must match [a-z0-9_-]{1,64} (got \"" + name + "\")");
  }
  if (mesh.bodies.empty()) return Status::Error("new scenario: mesh has no body");
  const std::string preset = instrument.empty() ? "dental_explorer" : instrument;
  core::InstrumentPreset found;
  if (Status s = core::FindInstrumentPreset(preset, &found); !s.ok()) {
    return Status::Error("new scenario: instrument: " + s.message());
  }
  if (staging_dir_.empty()) staging_dir_ = MakeStagingDir();
  if (staging_dir_.empty()) return Status::Error("new scenario: cannot create a staging folder");
  // 1. The baked mesh, staged.
  const std::string mesh_file = name + kMeshExtension;
  const std::string mesh_path = (fs::path(staging_dir_) / kScenesFolder / mesh_file).string();
  if (Status s = core::SaveBakedMesh(mesh, mesh_path); !s.ok()) return s;
  // 2. Placement: the box's top centre 5 mm under the device origin (inside the workspace).
  Eigen::Vector3d lo = mesh.bodies[0].mesh.vertices_m[0], hi = lo;
  for (const core::CollisionBody& b : mesh.bodies) {
    for (const Eigen::Vector3d& v : b.mesh.vertices_m) {
      lo = lo.cwiseMin(v);
      hi = hi.cwiseMax(v);
    }
  }
  const Eigen::Vector3d at(-(lo.x() + hi.x()) / 2, -(lo.y() + hi.y()) / 2, -5e-3 - hi.z());
  // 3. The scene document.
  Json scene;
  scene["schema"] = 1;
  scene["name"] = name;
  scene["description"] = "Made with the scenario editor from " + mesh.info.source_file + ".";
  scene["instrument"] = {{"preset", preset}};
  Json object;
  object["name"] = "anatomy";
  object["mesh"] = mesh_file;
  object["pose"] = {{"position", {at.x(), at.y(), at.z()}}, {"rotation", {1, 0, 0, 0}}};
  object["contact"] = {{"stiffness", 1400}, {"damping", 0.02}, {"mu_static", 0.2},
                       {"mu_dynamic", 0.15}};
  scene["objects"] = Json::array({object});
  scene["device"] = {{"type", "simulated"}};
  scene["servo"] = {{"rate_hz", 1000}};
  scene["simulation"] = {{"model", "linear"}};
  // 4. The scenario: defaults, a title, English instructions; zones come from the instructor.
  curriculum::ScenarioSpec spec;
  spec.name = name;
  spec.title = name;
  spec.type = type;
  spec.instructions["en"] =
      "Touch the target zones lightly and keep off the forbidden zones.";
  // The instrument's working band, not the parser's 0-1 N default (issue 15, item 10).
  TypicalForceBand(preset, &spec.force.band_min_n, &spec.force.band_max_n, &spec.force.limit_n);
  spec_ = std::move(spec);
  scene_doc_ = std::move(scene);
  scene_changed_ = true;
  original_scene_ref_.clear();
  original_dir_.clear();
  new_meshes_ = {mesh_file};
  read_only_ = false;
  has_scenario_ = true;
  validated_ = false;
  validation_ = Status::Ok();
  loaded_.reset();
  pending_.reset();
  return Status::Ok();
}

Status ScenarioEditor::Open(const std::string& path, bool read_only) {
  curriculum::ScenarioSpec spec;
  if (Status s = curriculum::ParseScenarioFile(path, &spec); !s.ok()) return s;
  spec_ = std::move(spec);
  scene_doc_ = Json::parse(spec_.scene_content, nullptr, /*allow_exceptions=*/false);
  scene_changed_ = false;
  original_scene_ref_ = curriculum::ScenarioSceneReference(spec_);
  original_dir_ = fs::path(path).parent_path().string();
  new_meshes_.clear();
  read_only_ = read_only;
  has_scenario_ = true;
  validated_ = false;
  validation_ = Status::Ok();
  loaded_.reset();
  pending_.reset();
  return Status::Ok();
}

void ScenarioEditor::MarkSceneChanged() {
  if (scene_changed_) return;
  // The scene will be written elsewhere: its mesh paths become absolute (anatomy references stay).
  scene_changed_ = true;
  Json& objects = scene_doc_["objects"];
  for (size_t i = 0; objects.is_array() && i < objects.size() && i < spec_.scene.objects.size(); ++i) {
    Json& mesh = objects[i]["mesh"];
    if (mesh.is_string() && mesh.get<std::string>().rfind("@", 0) != 0) {
      mesh = spec_.scene.objects[i].mesh_path;
    }
  }
}

// ---- [SECTION] Fields ---------------------------------------------------------------------------

Status ScenarioEditor::Set(const std::string& field, const nlohmann::json& value) {
  if (!has_scenario_) return Status::Error("set: no scenario is open (new_scenario or open_scenario first)");
  const auto number = [&](double* out) -> Status {
    if (!value.is_number()) {
      return Status::Error("set: value of \"" + field + "\" must be a number (got " + value.dump() + ")");
    }
    *out = value.get<double>();
    return Status::Ok();
  };
  const auto integer = [&](int* out) -> Status {
    if (!value.is_number_integer()) {
      return Status::Error("set: value of \"" + field + "\" must be an integer (got " + value.dump() + ")");
    }
    *out = value.get<int>();
    return Status::Ok();
  };
  const auto text = [&](std::string* out) -> Status {
    if (!value.is_string()) {
      return Status::Error("set: value of \"" + field + "\" must be a string (got " + value.dump() + ")");
    }
    *out = value.get<std::string>();
    return Status::Ok();
  };
  validated_ = false;
  if (field == "force.band_n") {
    if (!value.is_array() || value.size() != 2 || !value[0].is_number() || !value[1].is_number()) {
      return Status::Error("set: value of \"force.band_n\" must be [lo, hi] (2 numbers, N; got " +
                           value.dump() + ")");
    }
    spec_.force.band_min_n = value[0].get<double>();
    spec_.force.band_max_n = value[1].get<double>();
    return Status::Ok();
  }
  if (field == "force.limit_n") return number(&spec_.force.limit_n);
  if (field == "force.contact_threshold_n") return number(&spec_.force.contact_threshold_n);
  if (field == "time.target_s") return number(&spec_.time.target_s);
  if (field == "time.limit_s") return number(&spec_.time.limit_s);
  if (field.rfind("weights.", 0) == 0) {
    const std::string key = field.substr(8);
    curriculum::ScoringWeights& w = spec_.weights;
    double* slot = key == "coverage"     ? &w.coverage
                   : key == "force_band" ? &w.force_band
                   : key == "overshoot"  ? &w.overshoot
                   : key == "forbidden"  ? &w.forbidden
                   : key == "time"       ? &w.time
                   : key == "path"       ? &w.path
                   : key == "smoothness" ? &w.smoothness
                                         : nullptr;
    if (slot == nullptr) {
      return Status::Error("set: \"" + field + "\" is not a weight (weights: coverage, force_band, "
                           "overshoot, forbidden, time, path, smoothness)");
    }
    return number(slot);
  }
  if (field == "title") return text(&spec_.title);
  if (field.rfind("title.", 0) == 0) {
    const std::string lang = field.substr(6);
    std::string t;
    if (Status st = text(&t); !st.ok()) return st;
    if (lang == "en") {
      spec_.title = t;
    } else if (t.empty()) {
      spec_.titles.erase(lang);
    } else {
      spec_.titles[lang] = t;
    }
    return Status::Ok();
  }
  if (field == "description") return text(&spec_.description);
  if (field == "difficulty") return integer(&spec_.difficulty);
  if (field.rfind("instructions.", 0) == 0) {
    const std::string lang = field.substr(13);
    std::string t;
    if (Status s = text(&t); !s.ok()) return s;
    if (t.empty()) {
      spec_.instructions.erase(lang);
    } else {
      spec_.instructions[lang] = t;
    }
    return Status::Ok();
  }
  if (field == "instrument") {
    std::string preset;
    if (Status s = text(&preset); !s.ok()) return s;
    MarkSceneChanged();
    const Json mount = MountOf(scene_doc_["instrument"]);
    Json ins = {{"preset", preset}};
    if (!mount.is_null()) ins["mount"] = mount;
    scene_doc_["instrument"] = ins;
    return Status::Ok();
  }
  if (field == "model.elements" || field == "model.refactor_every") {
    int k = 0;
    if (Status s = integer(&k); !s.ok()) return s;
    MarkSceneChanged();
    scene_doc_["simulation"][field == "model.elements" ? "elements" : "refactor_every"] = k;
    return Status::Ok();
  }
  if (field == "model.corotational") {
    if (!value.is_boolean()) {
      return Status::Error("set: value of \"model.corotational\" must be true or false (got " +
                           value.dump() + ")");
    }
    MarkSceneChanged();
    scene_doc_["simulation"]["model"] = value.get<bool>() ? "corotational" : "linear";
    return Status::Ok();
  }
  return Status::Error("set: unknown field \"" + field + "\" (fields: force.band_n, force.limit_n, "
                       "force.contact_threshold_n, time.target_s, time.limit_s, weights.NAME, "
                       "title, title.LANG, description, difficulty, instructions.LANG, instrument, "
                       "model.elements, model.corotational, model.refactor_every)");
}

void ScenarioEditor::ApplyModelOption(const ModelOption& option) {
  MarkSceneChanged();
  validated_ = false;
  Json& sim = scene_doc_["simulation"];
  const bool corot = option.model == core::ToolModelKind::kCorotational;
  sim["model"] = corot ? "corotational" : "linear";
  sim["elements"] = option.elements;
  if (corot) {
    sim["refactor_every"] = option.refactor_every;
  } else if (sim.contains("refactor_every")) {
    sim.erase("refactor_every");
  }
}

ModelOption ScenarioEditor::CurrentModelOption() const {
  ModelOption o;
  const core::ToolStepDef& def = spec_.scene.simulation;
  o.model = def.model;
  o.elements = def.elements > 0 ? def.elements : spec_.scene.instrument.rod.elements;
  o.refactor_every = def.refactor_every;
  if (scene_changed_ && scene_doc_.contains("simulation")) {
    const Json& sim = scene_doc_["simulation"];
    if (sim.contains("model") && sim["model"].is_string()) {
      o.model = sim["model"] == "corotational" ? core::ToolModelKind::kCorotational
                                               : core::ToolModelKind::kLinear;
    }
    if (sim.contains("elements") && sim["elements"].is_number_integer()) o.elements = sim["elements"];
    if (sim.contains("refactor_every") && sim["refactor_every"].is_number_integer()) {
      o.refactor_every = sim["refactor_every"];
    }
  }
  if (o.model == core::ToolModelKind::kLinear) o.refactor_every = 1;
  return o;
}

// ---- [SECTION] Zones ----------------------------------------------------------------------------

bool ScenarioEditor::NearestSurface(const Eigen::Vector3d& world_m, ZonePlacement* out) const {
  if (!loaded_) return false;
  double best = -1.0;
  const auto& objects = loaded_->scene.objects;
  for (size_t i = 0; i < objects.size(); ++i) {
    if (objects[i].body == nullptr) continue;
    const core::TriangleMesh& m = objects[i].body->mesh;
    for (int t = 0; t < m.num_triangles(); ++t) {
      const Eigen::Vector3i& tri = m.triangles[static_cast<size_t>(t)];
      const Eigen::Vector3d c = (m.vertices_m[tri[0]] + m.vertices_m[tri[1]] + m.vertices_m[tri[2]]) / 3.0;
      const Eigen::Vector3d w = objects[i].pose.rotation * c + objects[i].pose.position_m;
      const double d = (w - world_m).squaredNorm();
      if (best < 0.0 || d < best) {
        best = d;
        out->object = static_cast<int>(i);
        out->triangle = t;
        out->point_m = w;
      }
    }
  }
  return best >= 0.0;
}

Status ScenarioEditor::AddZone(bool target, curriculum::ZoneShape shape, const ZonePlacement& at,
                               double radius_m) {
  if (!loaded_) return Status::Error("add_zone: the scene is not loaded yet (validate first)");
  const auto& objects = loaded_->scene.spec.objects;
  if (at.object < 0 || at.object >= static_cast<int>(objects.size())) {
    return Status::Error("add_zone: no surface there (object " + std::to_string(at.object) + ")");
  }
  const size_t obj = static_cast<size_t>(at.object);
  curriculum::ZoneSpec z;
  z.shape = shape;
  z.object = objects[obj].name;
  // A name unique among the zones: "target 1", "forbidden 2", ...
  for (int n = 1;; ++n) {
    const std::string candidate = std::string(target ? "target " : "forbidden ") + std::to_string(n);
    bool used = false;
    for (const auto* list : {&spec_.targets, &spec_.forbidden}) {
      for (const curriculum::ZoneSpec& other : *list) used = used || other.name == candidate;
    }
    if (!used) {
      z.name = candidate;
      break;
    }
  }
  if (shape == curriculum::ZoneShape::kSphere) {
    // The centre in the object's frame (the zone moves with the object's pose).
    const core::Pose& pose = loaded_->scene.objects[obj].pose;
    z.center_m = pose.rotation.transpose() * (at.point_m - pose.position_m);
    z.radius_m = radius_m;
  } else if (shape == curriculum::ZoneShape::kSurface) {
    // The picked triangle's region; the whole object when it has no labels.
    const auto& labels = loaded_->triangle_region[obj];
    const auto& names = loaded_->region_names[obj];
    if (at.triangle >= 0 && static_cast<size_t>(at.triangle) < labels.size()) {
      const int label = labels[static_cast<size_t>(at.triangle)];
      if (label >= 0 && static_cast<size_t>(label) < names.size()) {
        z.region = names[static_cast<size_t>(label)];
      }
    }
  } else {
    return Status::Error("add_zone: shape must be \"sphere\" or \"surface\"");
  }
  (target ? spec_.targets : spec_.forbidden).push_back(z);
  validated_ = false;
  return Status::Ok();
}

Status ScenarioEditor::RemoveZone(int index) {
  const int nt = static_cast<int>(spec_.targets.size());
  if (index < 0 || index >= zone_count()) {
    return Status::Error("remove_zone: index must be in 0.." + std::to_string(zone_count() - 1) +
                         " (got " + std::to_string(index) + ")");
  }
  if (index < nt) {
    spec_.targets.erase(spec_.targets.begin() + index);
  } else {
    spec_.forbidden.erase(spec_.forbidden.begin() + (index - nt));
  }
  validated_ = false;
  return Status::Ok();
}

void ScenarioEditor::ZoneTriangles(int index, int* object, std::vector<int>* triangles) const {
  *object = -1;
  triangles->clear();
  if (!loaded_ || index < 0 || index >= zone_count()) return;
  const int nt = static_cast<int>(spec_.targets.size());
  const curriculum::ZoneSpec& z =
      index < nt ? spec_.targets[static_cast<size_t>(index)] : spec_.forbidden[static_cast<size_t>(index - nt)];
  const auto& objects = loaded_->scene.spec.objects;
  for (size_t i = 0; i < objects.size(); ++i) {
    if (objects[i].name != z.object) continue;
    const core::TriangleMesh& m = loaded_->scene.bodies[i]->mesh;
    const auto& labels = loaded_->triangle_region[i];
    const auto& names = loaded_->region_names[i];
    int label = -2;  // -2: every triangle
    if (z.shape == curriculum::ZoneShape::kSurface && !z.region.empty()) {
      label = -1;
      for (size_t k = 0; k < names.size(); ++k) {
        if (names[k] == z.region) label = static_cast<int>(k);
      }
    }
    for (int t = 0; t < m.num_triangles(); ++t) {
      bool in = false;
      if (z.shape == curriculum::ZoneShape::kSurface) {
        in = label == -2 || (static_cast<size_t>(t) < labels.size() && labels[static_cast<size_t>(t)] == label);
      } else if (z.shape == curriculum::ZoneShape::kSphere) {
        // Every triangle the ball touches (a centroid test missed them all when the triangles
        // are larger than the ball: a coarse scan and a 0.5 mm zone).
        const Eigen::Vector3i& tri = m.triangles[static_cast<size_t>(t)];
        in = core::ClosestSegmentTriangle(z.center_m, z.center_m, m.vertices_m[tri[0]], m.vertices_m[tri[1]],
                                          m.vertices_m[tri[2]]).distance_m <= z.radius_m;
      }
      if (in) triangles->push_back(t);
    }
    *object = static_cast<int>(i);
    return;
  }
}

// ---- [SECTION] Validate and save ----------------------------------------------------------------

std::string ScenarioEditor::SceneFileRef() const {
  if (scene_changed_) return std::string(kScenesFolder) + "/" + spec_.name + ".json";
  if (original_scene_ref_.rfind("@", 0) == 0) return original_scene_ref_;
  return spec_.scene_path;  // absolute (resolved at open)
}

std::string ScenarioEditor::SceneStagingPath() const {
  if (!scene_changed_) return spec_.scene_path;
  return (fs::path(staging_dir_) / kScenesFolder / (spec_.name + ".json")).string();
}

std::string ScenarioEditor::ScenarioText() const {
  return curriculum::WriteScenarioText(spec_, SceneFileRef());
}

std::string ScenarioEditor::SceneText() const {
  return scene_changed_ ? scene_doc_.dump(2, ' ', false, Json::error_handler_t::replace) + "\n"
                        : spec_.scene_content;
}

void ScenarioEditor::TypicalForceBand(const std::string& preset, double* band_min_n, double* band_max_n,
                                      double* limit_n) {
  // From the shipped scenarios that use each instrument (their descriptions give the sources):
  // explorer cavity_exploration, probe periodontal_probing, file canal_negotiation, guidewire
  // vessel_navigation.
  struct Band { const char* preset; double lo, hi, limit; };
  static const Band kBands[] = {{"dental_explorer", 0.1, 0.6, 1.0},
                                {"periodontal_probe", 0.2, 0.25, 0.35},
                                {"niti_file_25_02", 0.02, 1.0, 2.0},
                                {"surgical_probe", 0.02, 0.3, 0.5}};
  *band_min_n = 0.1, *band_max_n = 0.6, *limit_n = 1.0;
  for (const Band& b : kBands) {
    if (preset == b.preset) *band_min_n = b.lo, *band_max_n = b.hi, *limit_n = b.limit;
  }
}

std::vector<ScenarioEditor::FormProblem> ScenarioEditor::CheckForm() const {
  std::vector<FormProblem> out;
  if (!has_scenario_) return out;
  auto num = [](double v) {
    char t[32];
    std::snprintf(t, sizeof t, "%g", v);
    return std::string(t);
  };
  const curriculum::ForceSpec& f = spec_.force;
  const std::string band = num(f.band_min_n) + " - " + num(f.band_max_n) + " N";
  if (!(f.band_min_n >= 0.0)) out.push_back({"force.band_n", N_("The band's lower edge must be 0 N or more."), band});
  if (!(f.band_max_n > f.band_min_n))
    out.push_back({"force.band_n", N_("The band's upper edge must be above its lower edge."), band});
  if (!(f.limit_n >= f.band_max_n))
    out.push_back({"force.limit_n", N_("The limit must be at or above the band's upper edge."), num(f.limit_n) + " N"});
  const curriculum::TimeSpec& t = spec_.time;
  if (!(t.target_s > 0.0)) out.push_back({"time.target_s", N_("The time target must be more than 0 s."), num(t.target_s) + " s"});
  if (!(t.limit_s >= t.target_s))
    out.push_back({"time.limit_s", N_("The time limit must be at or above the time target."), num(t.limit_s) + " s"});
  const curriculum::ScoringWeights& w = spec_.weights;
  const double weights[] = {w.coverage, w.force_band, w.overshoot, w.forbidden, w.time, w.path, w.smoothness};
  bool negative = false, any = false;
  for (double v : weights) negative = negative || !(v >= 0.0), any = any || v > 0.0;
  if (negative) out.push_back({"weights", N_("A weight must be 0 or more."), ""});
  if (!any) out.push_back({"weights", N_("At least one weight must be above 0."), ""});
  if (spec_.type == curriculum::ExerciseType::kExploration && spec_.targets.empty())
    out.push_back({"zones", N_("Place at least one target zone (click on the surface in the view)."), ""});
  if (spec_.title.empty()) out.push_back({"title", N_("The title must not be empty."), ""});
  const auto en = spec_.instructions.find("en");
  if (en == spec_.instructions.end() || en->second.empty())
    out.push_back({"instructions.en", N_("The English instructions must not be empty."), ""});
  return out;
}

Status ScenarioEditor::Validate() {
  if (!has_scenario_) return Status::Error("validate: no scenario is open");
  try {
    if (scene_changed_ && staging_dir_.empty()) staging_dir_ = MakeStagingDir();
    const std::string text = ScenarioText();
    const std::string scene_text = SceneText();
    const std::string scene_source = SceneStagingPath();
    const std::string source = spec_.name + ".json";
    const std::string base_dir = fs::path(scene_source).parent_path().string();
    // 1. The real parser, then the real loader (meshes, sidecars, surface regions).
    curriculum::ScenarioSpec parsed;
    Status st = curriculum::ParseScenarioText(text, source, scene_text, scene_source, base_dir, &parsed);
    if (st.ok()) {
      auto loaded = std::make_shared<curriculum::LoadedScenario>();
      st = curriculum::LoadScenario(parsed, loaded.get());
      // The tool is compiled as a run compiles it (SceneClient::Create: the rod with the scene's
      // element count, the model, the contact step): the scene parser cannot see, for example,
      // that a bent rod needs an element per polyline segment.
      if (st.ok()) {
        haptics::SceneRunOptions run = haptics::DefaultRunOptions(loaded->scene.spec);
        run.client.rate_hz = run.rate_hz;
        std::unique_ptr<haptics::SceneClient> client;
        if (Status c = haptics::SceneClient::Create(loaded->scene, run.client, &client); !c.ok()) {
          st = Status::Error(c.message() + " (\"simulation\" of " + scene_source + ")");
        }
      }
      if (st.ok()) {
        spec_ = std::move(parsed);
        pending_ = std::move(loaded);
        validation_ = st;
        validated_ = true;
        return st;
      }
    }
    validation_ = st;
    validated_ = false;
    // 2. Not valid: still load the scene alone (zones cleared) so zones can be placed on it,
    // unless the one shown is that scene already.
    const bool same_scene = loaded_ && loaded_->spec.scene_content == scene_text &&
                            loaded_->spec.scene_path == scene_source;
    curriculum::ScenarioSpec stub = spec_;
    stub.targets.clear();
    stub.forbidden.clear();
    stub.source = source;
    if (!same_scene &&
        haptics::ParseSceneText(scene_text, scene_source, base_dir.empty() ? "." : base_dir,
                                &stub.scene).ok()) {
      stub.scene_path = scene_source;
      stub.scene_content = scene_text;
      auto loaded = std::make_shared<curriculum::LoadedScenario>();
      if (curriculum::LoadScenario(stub, loaded.get()).ok()) {
        spec_.scene = stub.scene;
        pending_ = std::move(loaded);
      }
    }
    return st;
  } catch (const std::exception& e) {
    validation_ = Status::Error(std::string("validate: ") + e.what());
    validated_ = false;
    return validation_;
  }
}

std::shared_ptr<const curriculum::LoadedScenario> ScenarioEditor::TakeLoaded() {
  if (!pending_) return nullptr;
  loaded_ = std::move(pending_);
  pending_.reset();
  return loaded_;
}

Status ScenarioEditor::Save(const std::string& dir, const std::string& name, std::string* saved_path) {
  if (!has_scenario_) return Status::Error("save: no scenario is open");
  const std::string target = name.empty() ? spec_.name : name;
  if (!curriculum::IsScenarioName(target)) {
    return Status::Error("save: name must match [a-z0-9_-]{1,64} (got \"" + target + "\")");
  }
  if (read_only_ && target == spec_.name) {
    return Status::Error("save: \"" + target + "\" is a shipped scenario (read-only): save_as a new name");
  }
  // 1. The name goes into the texts before they are validated.
  const std::string old_name = spec_.name;
  spec_.name = target;
  if (Status st = Validate(); !st.ok()) {
    spec_.name = old_name;
    return st;
  }
  TakeLoaded();
  std::error_code ec;
  const fs::path root(dir);
  fs::create_directories(root / kScenesFolder, ec);
  if (!fs::is_directory(root / kScenesFolder, ec)) {
    return Status::Error("save: cannot create the folder " + (root / kScenesFolder).string());
  }
  // 2. Meshes, then the scene, then the scenario: each complete or absent.
  for (const std::string& m : new_meshes_) {
    if (Status s = CopyFileAtomic((fs::path(staging_dir_) / kScenesFolder / m).string(),
                                  (root / kScenesFolder / m).string());
        !s.ok()) {
      return s;
    }
  }
  if (scene_changed_) {
    // Meshes already in the destination's scenes folder are named relative to it.
    Json doc = scene_doc_;
    Json& objects = doc["objects"];
    for (size_t i = 0; objects.is_array() && i < objects.size(); ++i) {
      Json& mesh = objects[i]["mesh"];
      if (!mesh.is_string()) continue;
      const fs::path p(mesh.get<std::string>());
      if (p.is_absolute() && fs::equivalent(p.parent_path(), root / kScenesFolder, ec)) {
        mesh = p.filename().string();
      }
    }
    if (Status s = core::WriteUserFileAtomic((root / kScenesFolder / (target + ".json")).string(),
                                   doc.dump(2, ' ', false, Json::error_handler_t::replace) + "\n");
        !s.ok()) {
      return s;
    }
  }
  std::string ref = SceneFileRef();
  if (!scene_changed_ && fs::path(ref).is_absolute() &&
      fs::equivalent(fs::path(ref).parent_path(), root / kScenesFolder, ec)) {
    ref = std::string(kScenesFolder) + "/" + fs::path(ref).filename().string();
  }
  const std::string path = (root / (target + ".json")).string();
  if (Status s = core::WriteUserFileAtomic(path, curriculum::WriteScenarioText(spec_, ref)); !s.ok()) return s;
  // 3. What was saved must read back (the file the app lists).
  curriculum::ScenarioSpec check;
  if (Status s = curriculum::ParseScenarioFile(path, &check); !s.ok()) {
    return Status::Error("save: the saved file does not read back: " + s.message());
  }
  read_only_ = false;
  original_dir_ = dir;
  if (saved_path != nullptr) *saved_path = path;
  return Status::Ok();
}

}  // namespace pliant::app::gui
