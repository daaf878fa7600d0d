// Scene files (scene.h): JSON text -> SceneSpec (ParseSceneText), then meshes -> LoadedScene
// (LoadScene).
//
// Design note. nlohmann::json parses the text (locale independent, exact doubles); a parse
// callback records the first duplicate key, which nlohmann would otherwise resolve silently to the
// last one. JsonSourceMap gives the line of every value by JSON pointer. A small checker walks the
// tree, stops at the first violation and keeps one message `FILE:LINE: FIELD RULE (got VALUE)`,
// where FIELD is written `objects[0].contact.stiffness`. The rod of {"rod": {...}} and
// {"config": FILE} goes through ParseRodConfig (the `pliant rod` format, one parser for both);
// its message's field is mapped back to the scene's line. Mesh files are resolved and opened at
// parse time (a missing mesh is a parse error naming the object and the path; the first 8 bytes
// tell a baked file by its magic, whatever its name), and read, baked and built by LoadScene only.
// Exceptions from nlohmann and the standard library are caught: every entry point returns a
// Status. The rejected alternative, TOML, has no Debian-packaged C++ parser that keeps positions
// either, and JSON is what the rod configs and stylus scripts already use.

#include "pliant/haptics/scene.h"

#include "pliant/haptics/parallel_for.h"

#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <limits>
#include <mutex>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "pliant/core/json_nesting.h"
#include "pliant/core/user_file.h"
#include "pliant/haptics/json_fields.h"
#include "pliant/haptics/json_source_map.h"
#include "pliant/core/baked_mesh.h"
#include "pliant/core/instrument_preset.h"
#include "pliant/core/mesh_bake.h"
#include "pliant/core/mesh_import.h"
#include "pliant/core/rod_config.h"

namespace pliant::haptics {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;
using core::Status;
using internal::DuplicateKeyTracker;
using internal::Field;
using internal::ChoiceList;
using internal::JsonChecker;
using internal::JsonSourceMap;
using internal::Quoted;
using internal::kAnyFinite;
using internal::kInf;
using internal::kNonNegative;
using internal::kPositive;
using internal::Num;
using internal::ParseErrorReason;
using internal::Range;
using internal::Shown;

constexpr double kPi = 3.14159265358979323846;
constexpr const char* kAnatomyPrefix = "@anatomy/";

// ---- Search paths ------------------------------------------------------------------------------

std::mutex& SearchPathMutex() {
  static std::mutex m;
  return m;
}
std::vector<std::string>& AddedSearchPaths() {
  static std::vector<std::string> paths;
  return paths;
}

// ---- Text of values ----------------------------------------------------------------------------


// True when the file starts with the baked mesh magic.
bool HasBakedMagic(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  char magic[sizeof(core::kBakedMeshMagic)] = {};
  if (!in.read(magic, sizeof(magic))) return false;
  return std::equal(magic, magic + sizeof(magic), core::kBakedMeshMagic);
}

std::string LowerExtension(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

// "a.b[2].c" (a rod config field) -> "/a/b/2/c".
std::string DottedToPointer(const std::string& dotted) {
  std::string out = "/";
  for (char c : dotted) {
    if (c == '.' || c == '[') {
      out += '/';
    } else if (c != ']') {
      out += c;
    }
  }
  return out;
}

// ---- The checker -------------------------------------------------------------------------------

class Checker : public JsonChecker {
 public:
  Checker(const std::string& source, const std::string& base_dir, const JsonSourceMap& map)
      : JsonChecker(source, map), base_dir_(base_dir) {}





  bool ReadInt(const Json& j, const Field& f, long lo, long hi, int* out) {
    const std::string rule = "must be an integer in " + std::to_string(lo) + ".." + std::to_string(hi);
    if (!j.is_number_integer()) return Fail(f, rule, j);
    const bool in_range = j.is_number_unsigned()
                              ? j.get<std::uint64_t>() <= static_cast<std::uint64_t>(hi) &&
                                    static_cast<long>(j.get<std::uint64_t>()) >= lo
                              : j.get<std::int64_t>() >= lo && j.get<std::int64_t>() <= hi;
    if (!in_range) return Fail(f, rule, j);
    *out = j.get<int>();
    return true;
  }

  bool ReadBool(const Json& j, const Field& f, bool* out) {
    if (!j.is_boolean()) return Fail(f, "must be true or false", j);
    *out = j.get<bool>();
    return true;
  }




  // {"position": [x, y, z] (m), "rotation": [w, x, y, z]} (normalised; zero is an error).
  bool ReadPose(const Json& j, const Field& f, core::Pose* pose) {
    if (!CheckObject(j, f, {"position", "rotation"})) return false;
    *pose = core::Pose();
    if (j.contains("position") && !ReadVec3(j["position"], f.Key("position"), &pose->position_m)) {
      return false;
    }
    if (j.contains("rotation")) {
      const Field rf = f.Key("rotation");
      const Json& q = j["rotation"];
      if (!q.is_array() || q.size() != 4) {
        return Fail(rf, "must be a quaternion [w, x, y, z] (4 numbers)", q);
      }
      double c[4];
      for (size_t i = 0; i < 4; ++i) {
        if (!ReadNumber(q[i], rf.At(i), kAnyFinite, &c[i])) return false;
      }
      const Eigen::Quaterniond quat(c[0], c[1], c[2], c[3]);
      if (!(quat.norm() > 1e-12)) {
        return Fail(rf, "must be a non-zero quaternion [w, x, y, z] (it is normalised)", q);
      }
      pose->rotation = quat.normalized().toRotationMatrix();
    }
    return true;
  }

  bool ReadInstrument(const Json& j, const Field& f, InstrumentSpec* ins) {
    if (!CheckObject(j, f, {"preset", "rod", "config", "description", "elements", "mount"})) {
      return false;
    }
    const int forms = static_cast<int>(j.contains("preset")) + static_cast<int>(j.contains("rod")) +
                      static_cast<int>(j.contains("config"));
    if (forms != 1) {
      return FailText(f, "must give exactly one of \"preset\", \"rod\" or \"config\" (got " +
                             std::to_string(forms) + ")");
    }
    if (j.contains("preset")) {
      const Field pf = f.Key("preset");
      if (!ReadString(j["preset"], pf, &ins->preset)) return false;
      core::InstrumentPreset preset;
      if (Status s = core::FindInstrumentPreset(ins->preset, &preset); !s.ok()) {
        std::string list;
        for (const std::string& n : core::InstrumentPresetNames()) {
          list += (list.empty() ? "" : ", ") + Quoted(n);
        }
        return Fail(pf, "must be a known preset: one of " + list, j["preset"]);
      }
      ins->rod = preset.rod;
      ins->description = preset.description;
    } else if (j.contains("rod")) {
      const Field rf = f.Key("rod");
      const Json& rod = j["rod"];
      if (!CheckObject(rod, rf,
                       {"description", "units", "shape", "section", "material", "elements",
                        "torsion"})) {
        return false;
      }
      core::RodProblem problem;
      const std::string rod_source = "@rod";
      if (Status s = core::ParseRodConfig(rod.dump(), rod_source, &problem); !s.ok()) {
        // "@rod: "shape.length" must be ..." -> the scene's line of that field.
        std::string msg = s.message().substr(rod_source.size() + 2);
        std::string pointer = rf.pointer;
        const size_t open = msg.find('"');
        const size_t close = open == std::string::npos ? open : msg.find('"', open + 1);
        if (close != std::string::npos) {
          pointer += DottedToPointer(msg.substr(open + 1, close - open - 1));
        }
        return FailAt(pointer, rf.name + ": " + msg);
      }
      ins->rod = problem.rod;
      ins->description = problem.description;
    } else {
      const Field cf = f.Key("config");
      std::string rel;
      if (!ReadString(j["config"], cf, &rel)) return false;
      const std::string path = Resolve(rel);
      std::string text;
      if (Status s = core::ReadUserFile(path, "rod config", core::kMaxUserJsonBytes, &text);
          !s.ok()) {
        return FailText(cf, "names a rod config that cannot be read: " + s.message());
      }
      core::RodProblem problem;
      if (Status s = core::ParseRodConfig(text, path, &problem); !s.ok()) {
        return FailAt(cf.pointer, cf.name + ": " + s.message());
      }
      ins->rod = problem.rod;
      ins->description = problem.description;
    }
    if (j.contains("description") &&
        !ReadString(j["description"], f.Key("description"), &ins->description)) {
      return false;
    }
    if (j.contains("elements") &&
        !ReadInt(j["elements"], f.Key("elements"), 1, core::kMaxRodElements, &ins->rod.elements)) {
      return false;
    }
    if (j.contains("mount") && !ReadPose(j["mount"], f.Key("mount"), &ins->mount)) return false;
    // The rod must compile (a polyline needs as many elements as segments, ...).
    core::RodModel model;
    if (Status s = core::CompileRod(ins->rod, &model); !s.ok()) {
      return FailText(f, "does not compile: " + s.message());
    }
    return true;
  }

  std::string Resolve(const std::string& rel) const {
    const fs::path p(rel);
    if (p.is_absolute() || base_dir_.empty()) return p.lexically_normal().string();
    return (fs::path(base_dir_) / p).lexically_normal().string();
  }

  // Resolves the mesh reference of an object and checks the file is there.
  bool ResolveMesh(const std::string& ref, const Field& f, const std::string& object_name,
                   std::string* out) {
    std::error_code ec;
    if (ref.rfind(kAnatomyPrefix, 0) == 0) {
      const std::string name = ref.substr(std::string(kAnatomyPrefix).size());
      std::string searched;
      for (const std::string& dir : SceneSearchPaths()) {
        const fs::path candidate = fs::path(dir) / name;
        if (fs::is_regular_file(candidate, ec)) {
          *out = candidate.lexically_normal().string();
          return true;
        }
        searched += (searched.empty() ? "" : ", ") + dir;
      }
      return FailText(f, "of object \"" + object_name + "\": " + Quoted(ref) +
                             " not found in the anatomy search path (" +
                             (searched.empty() ? std::string("no directories") : searched) +
                             "; build pliant_anatomy_assets or set PLIANT_ANATOMY_DIR)");
    }
    const std::string path = Resolve(ref);
    if (!fs::exists(path, ec)) {
      return FailText(f, "of object \"" + object_name + "\": mesh file not found: " + path);
    }
    if (!fs::is_regular_file(path, ec)) {
      return FailText(f, "of object \"" + object_name + "\": not a regular file: " + path);
    }
    *out = path;
    return true;
  }

  bool ReadObject(const Json& j, const Field& f, size_t index, SceneObjectSpec* o) {
    if (!CheckObject(j, f, {"name", "mesh", "units", "pose", "contact", "holes", "max_triangles"})) {
      return false;
    }
    if (!Require(j, f, "mesh") || !Require(j, f, "contact")) return false;
    o->name = "object" + std::to_string(index);
    if (j.contains("name")) {
      if (!ReadString(j["name"], f.Key("name"), &o->name)) return false;
      if (o->name.empty()) return Fail(f.Key("name"), "must not be empty", j["name"]);
    }
    std::string ref;
    if (!ReadString(j["mesh"], f.Key("mesh"), &ref)) return false;
    if (!ResolveMesh(ref, f.Key("mesh"), o->name, &o->mesh_path)) return false;
    o->baked = HasBakedMagic(o->mesh_path);
    const std::string ext = LowerExtension(o->mesh_path);
    if (!o->baked && ext != ".stl" && ext != ".obj" && ext != ".ply" && ext != ".gltf" &&
        ext != ".glb") {
      return FailText(f.Key("mesh"), "of object \"" + o->name + "\": " + o->mesh_path +
                                         " is neither a baked mesh (pliant bake) nor .stl, .obj, "
                                         ".ply, .gltf or .glb");
    }
    // Raw-mesh options; a baked file carries its units and bake settings.
    for (const char* key : {"units", "holes", "max_triangles"}) {
      if (o->baked && j.contains(key)) {
        return FailText(f.Key(key), "applies to raw meshes only (" + o->mesh_path +
                                        " is baked: its units and bake settings are fixed)");
      }
    }
    const bool gltf = ext == ".gltf" || ext == ".glb";
    o->unit_scale_m = gltf ? 1.0 : 1e-3;  // the defaults of `pliant bake`
    if (j.contains("units")) {
      int u = 0;
      if (!ReadChoice(j["units"], f.Key("units"), {"m", "mm", "cm", "um", "in"}, &u)) return false;
      const double scales[] = {1.0, 1e-3, 1e-2, 1e-6, 0.0254};
      o->unit_scale_m = scales[u];
    }
    if (j.contains("holes")) {
      int h = 0;
      if (!ReadChoice(j["holes"], f.Key("holes"), {"fill", "open"}, &h)) return false;
      o->fill_holes = h == 0;
    }
    if (j.contains("max_triangles")) {
      if (!ReadInt(j["max_triangles"], f.Key("max_triangles"), 0, core::kMaxBakedTriangles,
                   &o->max_triangles)) {
        return false;
      }
      if (o->max_triangles > 0 && o->max_triangles < 4) {
        return Fail(f.Key("max_triangles"), "must be 0 (no limit) or >= 4", j["max_triangles"]);
      }
    }
    if (j.contains("pose") && !ReadPose(j["pose"], f.Key("pose"), &o->pose)) return false;
    // Contact material.
    const Field cf = f.Key("contact");
    const Json& c = j["contact"];
    if (!CheckObject(c, cf, {"stiffness", "damping", "mu_static", "mu_dynamic"})) return false;
    if (!Require(c, cf, "stiffness")) return false;
    core::ContactMaterial& m = o->material;
    m = core::ContactMaterial();
    if (!ReadNumber(c["stiffness"], cf.Key("stiffness"), kPositive, &m.stiffness_n_per_m)) {
      return false;
    }
    if (c.contains("damping") &&
        !ReadNumber(c["damping"], cf.Key("damping"), kNonNegative, &m.damping_n_s_per_m)) {
      return false;
    }
    if (c.contains("mu_static") &&
        !ReadNumber(c["mu_static"], cf.Key("mu_static"), kNonNegative, &m.mu_static)) {
      return false;
    }
    m.mu_dynamic = m.mu_static;
    if (c.contains("mu_dynamic")) {
      if (!ReadNumber(c["mu_dynamic"], cf.Key("mu_dynamic"), kNonNegative, &m.mu_dynamic)) {
        return false;
      }
      if (m.mu_dynamic > m.mu_static) {
        return Fail(cf.Key("mu_dynamic"), "must be <= mu_static (" + Num(m.mu_static) + ")",
                    c["mu_dynamic"]);
      }
    }
    if (Status s = core::ValidateContactMaterial(m); !s.ok()) return FailText(cf, s.message());
    return true;
  }

  bool ReadDevice(const Json& j, const Field& f, DeviceSpec* d) {
    if (!CheckObject(j, f, {"type", "limits", "hand", "tip_mass", "backdrive_friction"})) {
      return false;
    }
    if (j.contains("type")) {
      int t = 0;
      if (!ReadChoice(j["type"], f.Key("type"), {"simulated", "scripted", "phantom"}, &t)) {
        return false;
      }
      const DeviceKind kinds[] = {DeviceKind::kSimulated, DeviceKind::kScripted,
                                  DeviceKind::kPhantom};
      d->kind = kinds[t];
    }
    if (j.contains("limits")) {
      const Field lf = f.Key("limits");
      const Json& l = j["limits"];
      if (!CheckObject(l, lf,
                       {"workspace_min", "workspace_max", "peak_force", "continuous_force",
                        "max_stiffness", "max_damping", "nominal_rate_hz", "position_resolution",
                        "torque_output", "peak_torque"})) {
        return false;
      }
      DeviceLimits& dl = d->limits;
      struct Num3 {
        const char* key;
        Eigen::Vector3d* v;
      };
      for (const Num3& k : {Num3{"workspace_min", &dl.workspace_min_m},
                            Num3{"workspace_max", &dl.workspace_max_m}}) {
        if (l.contains(k.key) && !ReadVec3(l[k.key], lf.Key(k.key), k.v)) return false;
      }
      struct Num1 {
        const char* key;
        Range range;
        double* v;
      };
      for (const Num1& k : {Num1{"peak_force", kPositive, &dl.peak_force_n},
                            Num1{"continuous_force", kPositive, &dl.continuous_force_n},
                            Num1{"max_stiffness", kPositive, &dl.max_stiffness_n_per_m},
                            Num1{"max_damping", kNonNegative, &dl.max_damping_n_s_per_m},
                            Num1{"nominal_rate_hz", kPositive, &dl.nominal_rate_hz},
                            Num1{"position_resolution", kNonNegative, &dl.position_resolution_m},
                            Num1{"peak_torque", kNonNegative, &dl.peak_torque_n_m}}) {
        if (l.contains(k.key) && !ReadNumber(l[k.key], lf.Key(k.key), k.range, k.v)) return false;
      }
      if (l.contains("torque_output") &&
          !ReadBool(l["torque_output"], lf.Key("torque_output"), &dl.torque_output)) {
        return false;
      }
      if (Status s = ValidateDeviceLimits(dl); !s.ok()) return FailText(lf, s.message());
    }
    if (j.contains("hand")) {
      const Field hf = f.Key("hand");
      const Json& h = j["hand"];
      if (!CheckObject(h, hf, {"stiffness", "damping"})) return false;
      if (h.contains("stiffness") && !ReadNumber(h["stiffness"], hf.Key("stiffness"), kPositive,
                                                 &d->hand_stiffness_n_per_m)) {
        return false;
      }
      if (h.contains("damping") && !ReadNumber(h["damping"], hf.Key("damping"), kNonNegative,
                                               &d->hand_damping_n_s_per_m)) {
        return false;
      }
    }
    if (j.contains("tip_mass") &&
        !ReadNumber(j["tip_mass"], f.Key("tip_mass"), kPositive, &d->tip_mass_kg)) {
      return false;
    }
    if (j.contains("backdrive_friction") &&
        !ReadNumber(j["backdrive_friction"], f.Key("backdrive_friction"), kNonNegative,
                    &d->backdrive_friction_n)) {
      return false;
    }
    return true;
  }

  // simulation.accuracy: the target (0, 1] and the optional measurement of `pliant tune`.
  bool ReadAccuracy(const Json& j, const Field& f, SceneAccuracySpec* a) {
    if (!CheckObject(j, f,
                     {"rms_force_error", "measured_rms_force_error", "measured_tick_p50_us",
                      "measured_tick_p99_us", "reference_elements", "tuned"})) {
      return false;
    }
    if (j.contains("rms_force_error") &&
        !ReadNumber(j["rms_force_error"], f.Key("rms_force_error"), Range{0.0, 1.0, true, false},
                    &a->rms_force_error)) {
      return false;
    }
    if (j.contains("measured_rms_force_error") &&
        !ReadNumber(j["measured_rms_force_error"], f.Key("measured_rms_force_error"), kNonNegative,
                    &a->measured_rms_force_error)) {
      return false;
    }
    if (j.contains("measured_tick_p50_us") &&
        !ReadNumber(j["measured_tick_p50_us"], f.Key("measured_tick_p50_us"), kNonNegative,
                    &a->measured_tick_p50_us)) {
      return false;
    }
    if (j.contains("measured_tick_p99_us") &&
        !ReadNumber(j["measured_tick_p99_us"], f.Key("measured_tick_p99_us"), kNonNegative,
                    &a->measured_tick_p99_us)) {
      return false;
    }
    if (j.contains("reference_elements") &&
        !ReadInt(j["reference_elements"], f.Key("reference_elements"), 1, core::kMaxRodElements,
                 &a->reference_elements)) {
      return false;
    }
    if (j.contains("tuned") && !ReadString(j["tuned"], f.Key("tuned"), &a->tuned)) return false;
    return true;
  }

  bool ReadSimulation(const Json& j, const Field& f, double rate_hz, core::ToolStepDef* s,
                      SceneAccuracySpec* accuracy) {
    if (!CheckObject(j, f,
                     {"model", "solver", "elements", "collide_every", "refactor_every",
                      "newton_iterations", "margin", "max_contacts", "scheme",
                      "tangential_stiffness_ratio", "filter", "accuracy", "collision",
                      "field_voxel", "force_shading"})) {
      return false;
    }
    if (j.contains("accuracy") && !ReadAccuracy(j["accuracy"], f.Key("accuracy"), accuracy)) {
      return false;
    }
    if (j.contains("model")) {
      int m = 0;
      if (!ReadChoice(j["model"], f.Key("model"), {"linear", "corotational"}, &m)) return false;
      s->model = m == 0 ? core::ToolModelKind::kLinear : core::ToolModelKind::kCorotational;
    }
    if (j.contains("solver")) {
      int k = 0;
      if (!ReadChoice(j["solver"], f.Key("solver"), {"block_cholesky", "band_lu", "dense_lu"}, &k)) {
        return false;
      }
      const core::LinearSolverKind kinds[] = {core::LinearSolverKind::kBlockCholesky,
                                              core::LinearSolverKind::kBandLU,
                                              core::LinearSolverKind::kDenseLU};
      s->solver = kinds[k];
    }
    struct Int1 {
      const char* key;
      long lo, hi;
      int* v;
    };
    for (const Int1& k : {Int1{"elements", 0, core::kMaxRodElements, &s->elements},
                          Int1{"collide_every", 1, 1000, &s->collide_every},
                          Int1{"refactor_every", 1, 1000, &s->refactor_every},
                          Int1{"newton_iterations", 1, 100, &s->newton_iterations},
                          Int1{"max_contacts", 1, 100000, &s->max_contacts}}) {
      if (j.contains(k.key) && !ReadInt(j[k.key], f.Key(k.key), k.lo, k.hi, k.v)) return false;
    }
    if (j.contains("margin") &&
        !ReadNumber(j["margin"], f.Key("margin"), Range{0.0, 0.01, false, false}, &s->margin_m)) {
      return false;
    }
    if (j.contains("collision")) {
      int k = 0;
      if (!ReadChoice(j["collision"], f.Key("collision"), {"exact", "distance_field"}, &k)) {
        return false;
      }
      s->collision = k == 0 ? core::CollisionMethod::kExact : core::CollisionMethod::kDistanceField;
    }
    if (j.contains("field_voxel")) {
      if (s->collision != core::CollisionMethod::kDistanceField) {
        return FailText(f.Key("field_voxel"), "is a parameter of \"collision\": \"distance_field\" only");
      }
      double voxel = 0.0;
      if (!ReadNumber(j["field_voxel"], f.Key("field_voxel"), Range{1e-6, 1e-3, false, false}, &voxel)) {
        return false;
      }
      s->field = core::FieldOptionsForVoxel(voxel);
    }
    if (j.contains("force_shading") &&
        !ReadBool(j["force_shading"], f.Key("force_shading"), &s->force_shading)) {
      return false;
    }
    if (j.contains("scheme")) {
      int k = 0;
      if (!ReadChoice(j["scheme"], f.Key("scheme"), {"implicit", "staggered"}, &k)) return false;
      s->scheme = k == 0 ? core::ContactScheme::kImplicit : core::ContactScheme::kStaggered;
    }
    if (j.contains("tangential_stiffness_ratio") &&
        !ReadNumber(j["tangential_stiffness_ratio"], f.Key("tangential_stiffness_ratio"),
                    Range{0.0, 100.0, true, false}, &s->tangential_stiffness_ratio)) {
      return false;
    }
    s->filter.dt_s = 1.0 / rate_hz;
    if (j.contains("filter")) {
      const Field ff = f.Key("filter");
      const Json& fl = j["filter"];
      if (!CheckObject(fl, ff,
                       {"type", "interpolation_ticks", "max_change_per_tick",
                        "natural_frequency_hz"})) {
        return false;
      }
      if (!Require(fl, ff, "type")) return false;
      int t = 0;
      if (!ReadChoice(fl["type"], ff.Key("type"), {"none", "linear", "slew", "critically_damped"},
                      &t)) {
        return false;
      }
      const core::ForceFilterKind kinds[] = {
          core::ForceFilterKind::kNone, core::ForceFilterKind::kLinearInterpolation,
          core::ForceFilterKind::kSlewRate, core::ForceFilterKind::kCriticallyDamped};
      s->filter.kind = kinds[t];
      // Each parameter belongs to one filter type.
      const char* owner[] = {"interpolation_ticks", "max_change_per_tick", "natural_frequency_hz"};
      for (int k = 0; k < 3; ++k) {
        if (fl.contains(owner[k]) && t != k + 1) {
          return FailText(ff.Key(owner[k]), "is a parameter of \"type\": " +
                                                Quoted(k == 0   ? "linear"
                                                       : k == 1 ? "slew"
                                                                : "critically_damped") +
                                                " only");
        }
      }
      if (fl.contains("interpolation_ticks") &&
          !ReadInt(fl["interpolation_ticks"], ff.Key("interpolation_ticks"), 1, 10000,
                   &s->filter.interpolation_ticks)) {
        return false;
      }
      if (fl.contains("max_change_per_tick") &&
          !ReadNumber(fl["max_change_per_tick"], ff.Key("max_change_per_tick"), kPositive,
                      &s->filter.max_change_per_tick)) {
        return false;
      }
      if (fl.contains("natural_frequency_hz")) {
        double hz = 0.0;
        // w dt <= 2 pi (force_filter.h): the frequency may not exceed the servo rate.
        if (!ReadNumber(fl["natural_frequency_hz"], ff.Key("natural_frequency_hz"),
                        Range{0.0, rate_hz, true, false}, &hz)) {
          return false;
        }
        s->filter.natural_frequency_rad_per_s = 2.0 * kPi * hz;
      }
      if (Status st = core::ValidateForceFilterDef(s->filter); !st.ok()) {
        return FailText(ff, st.message());
      }
    }
    return true;
  }

  bool ReadRoot(const Json& j, const std::string& default_name, SceneSpec* spec) {
    const Field root;
    if (!j.is_object()) {
      return FailAt("", "the scene must be a JSON object {...} (got " + Shown(j) + ")");
    }
    if (!CheckObject(j, root,
                     {"schema", "name", "description", "default", "instrument", "objects", "device",
                      "servo", "simulation"})) {
      return false;
    }
    for (const char* k : {"schema", "instrument", "objects"}) {
      if (!Require(j, root, k)) return false;
    }
    int schema = 0;
    if (!ReadInt(j["schema"], root.Key("schema"), 1, 1, &schema)) return false;
    spec->name = default_name;
    if (j.contains("name") && !ReadString(j["name"], root.Key("name"), &spec->name)) return false;
    if (j.contains("description") &&
        !ReadString(j["description"], root.Key("description"), &spec->description)) {
      return false;
    }
    if (j.contains("default") && !ReadBool(j["default"], root.Key("default"), &spec->is_default)) {
      return false;
    }
    // Servo rate first: the filter's period depends on it.
    if (j.contains("servo")) {
      const Field sf = root.Key("servo");
      if (!CheckObject(j["servo"], sf, {"rate_hz"})) return false;
      if (j["servo"].contains("rate_hz") &&
          !ReadNumber(j["servo"]["rate_hz"], sf.Key("rate_hz"), Range{500.0, 10000.0, false, false},
                      &spec->servo_rate_hz)) {
        return false;
      }
    }
    if (!ReadInstrument(j["instrument"], root.Key("instrument"), &spec->instrument)) return false;
    const Field of = root.Key("objects");
    const Json& objects = j["objects"];
    if (!objects.is_array() || objects.empty()) {
      return Fail(of, "must be a non-empty array of objects", objects);
    }
    spec->objects.assign(objects.size(), SceneObjectSpec());
    std::set<std::string> names;
    for (size_t i = 0; i < objects.size(); ++i) {
      if (!ReadObject(objects[i], of.At(i), i, &spec->objects[i])) return false;
      if (!names.insert(spec->objects[i].name).second) {
        return FailText(of.At(i).Key("name"),
                        "must be unique in the scene (" + Quoted(spec->objects[i].name) +
                            " is used twice)");
      }
    }
    spec->device.limits = PhantomDesktopLimits();
    if (j.contains("device") && !ReadDevice(j["device"], root.Key("device"), &spec->device)) {
      return false;
    }
    spec->simulation.filter.dt_s = 1.0 / spec->servo_rate_hz;
    if (j.contains("simulation") &&
        !ReadSimulation(j["simulation"], root.Key("simulation"), spec->servo_rate_hz,
                        &spec->simulation, &spec->accuracy)) {
      return false;
    }
    if (spec->simulation.model == core::ToolModelKind::kCorotational &&
        spec->instrument.rod.torsion == core::TorsionMode::kOff) {
      return FailText(root.Key("simulation").Key("model"),
                      "\"corotational\" needs torsion: the instrument's rod has \"torsion\": false");
    }
    return true;
  }

 private:
  std::string base_dir_;
};


}  // namespace

std::vector<std::string> SceneSearchPaths() {
  std::vector<std::string> paths;
  {
    std::lock_guard<std::mutex> lock(SearchPathMutex());
    paths = AddedSearchPaths();
  }
  if (const char* env = std::getenv("PLIANT_ANATOMY_DIR"); env != nullptr && env[0] != '\0') {
    paths.emplace_back(env);
  }
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec && !exe.empty()) {
    paths.push_back((exe.parent_path() / ".." / "assets" / "anatomy").lexically_normal().string());
  }
  return paths;
}

void AddSceneSearchPath(const std::string& dir) {
  std::lock_guard<std::mutex> lock(SearchPathMutex());
  std::vector<std::string>& paths = AddedSearchPaths();
  if (std::find(paths.begin(), paths.end(), dir) == paths.end()) paths.insert(paths.begin(), dir);
}

Status ParseSceneFile(const std::string& path, SceneSpec* out) {
  std::string text;
  if (Status s = core::ReadUserFile(path, "scene file", core::kMaxUserJsonBytes, &text); !s.ok()) {
    return s;
  }
  const std::string dir = fs::path(path).parent_path().string();
  return ParseSceneText(text, path, dir.empty() ? "." : dir, out);
}

Status ParseSceneText(const std::string& text, const std::string& source,
                      const std::string& base_dir, SceneSpec* out) {
  try {
    // 1. Syntax, with duplicate keys recorded; first the nesting (core/json_nesting.h).
    if (const long long at = core::JsonNestingExceeded(text); at >= 0) {
      return Status::Error(source + ":" + std::to_string(internal::LineOfOffset(text, at + 1)) +
                           ": invalid JSON: the scene " + core::JsonNestingRule());
    }
    DuplicateKeyTracker tracker;
    Json root;
    try {
      root = Json::parse(text, std::ref(tracker), /*allow_exceptions=*/true,
                         /*ignore_comments=*/false);
    } catch (const Json::parse_error& e) {
      return Status::Error(source + ":" + std::to_string(internal::LineOfOffset(text, e.byte)) +
                           ": invalid JSON: " + ParseErrorReason(e.what()));
    } catch (const Json::exception& e) {
      return Status::Error(source + ": invalid JSON: " + ParseErrorReason(e.what()));
    }
    const JsonSourceMap map = JsonSourceMap::Build(text);
    if (tracker.found()) {
      return Status::Error(internal::Where(source, map, tracker.duplicate().pointer) +
                           "duplicate key " + tracker.duplicate().name);
    }
    // 2. Every key and value.
    SceneSpec spec;
    spec.source = source;
    Checker checker(source, base_dir, map);
    if (!checker.ReadRoot(root, fs::path(source).stem().string(), &spec)) {
      return Status::Error(checker.error());
    }
    *out = std::move(spec);
    return Status::Ok();
  } catch (const std::exception& e) {
    return Status::Error(source + ": " + e.what());
  }
}

Status LoadScene(const SceneSpec& spec, LoadedScene* out) {
  try {
    LoadedScene loaded;
    loaded.spec = spec;
    for (size_t i = 0; i < spec.objects.size(); ++i) {
      const SceneObjectSpec& o = spec.objects[i];
      const std::string where = spec.source + ": objects[" + std::to_string(i) + "] (\"" + o.name +
                                "\"): mesh " + o.mesh_path + ": ";
      auto body = std::make_unique<core::CollisionBody>();
      if (o.baked) {
        core::BakedMesh baked;
        if (Status s = core::LoadBakedMesh(o.mesh_path, &baked); !s.ok()) {
          return Status::Error(where + s.message());
        }
        if (baked.bodies.size() != 1) {
          return Status::Error(where + "holds " + std::to_string(baked.bodies.size()) +
                               " bodies; a scene object takes one (bake with --bodies merge, or "
                               "one object per body)");
        }
        *body = std::move(baked.bodies.front());
      } else {
        core::MeshImportOptions import_options;
        import_options.unit_scale_m = o.unit_scale_m;
        std::vector<core::TriangleMesh> imported;
        if (Status s = core::ImportMesh(o.mesh_path, import_options, &imported, nullptr); !s.ok()) {
          return Status::Error(where + s.message());
        }
        core::BakeOptions bake;
        bake.holes = o.fill_holes ? core::HoleMode::kFill : core::HoleMode::kMarkOpen;
        bake.max_triangles = o.max_triangles;
        core::TriangleMesh mesh;
        core::BakeReport report;
        if (Status s = core::BakeMesh(imported.front(), bake, &mesh, &report); !s.ok()) {
          return Status::Error(where + "bake failed: " + s.message());
        }
        if (Status s = core::MakeCollisionBody(std::move(mesh), report.closed, body.get());
            !s.ok()) {
          return Status::Error(where + s.message());
        }
        if (Status s = core::CheckMeshThickness(body->mesh); !s.ok()) {
          return Status::Error(where + s.message());
        }
      }
      core::CollisionObject object;
      object.body = body.get();
      object.pose = o.pose;
      object.material = o.material;
      loaded.triangles.push_back(body->mesh.num_triangles());
      loaded.objects.push_back(object);
      loaded.bodies.push_back(std::move(body));
    }
    if (spec.simulation.collision == core::CollisionMethod::kDistanceField) {
      if (Status s = PrepareDistanceFields(spec.simulation.field, &loaded); !s.ok()) return s;
    }
    *out = std::move(loaded);
    return Status::Ok();
  } catch (const std::exception& e) {
    return Status::Error(spec.source + ": loading failed: " + e.what());
  }
}

Status PrepareDistanceFields(const core::DistanceFieldOptions& requested, LoadedScene* scene) {
  // The band the scene's instrument needs (core::FieldOptionsForRod), as the tool step checks it.
  const core::DistanceFieldOptions options =
      core::FieldOptionsForRod(requested, scene->spec.instrument.rod, scene->spec.simulation.margin_m);
  if (!scene->fields.empty() && core::SameFieldResolution(scene->field_options, options)) {
    return Status::Ok();
  }
  std::vector<std::unique_ptr<core::DistanceField>> fields(scene->bodies.size());
  for (std::size_t i = 0; i < scene->bodies.size(); ++i) {
    const core::CollisionBody& body = *scene->bodies[i];
    if (!body.closed) continue;
    fields[i] = std::make_unique<core::DistanceField>();
    // On the machine's cores (the same field to the bit as on one): every load waits for it
    // (the default scene: 0.65 s of its 1.00 s load on 2 cores, README).
    Status s;
    try {
      s = core::DistanceField::Bake(body.mesh, body.bvh, options, fields[i].get(), MachineThreads());
    } catch (const std::exception& e) {
      s = Status::Error(std::string("distance field: the bake failed: ") + e.what());
    }
    if (!s.ok()) {
      const std::string name = i < scene->spec.objects.size() ? scene->spec.objects[i].name : "";
      return Status::Error(scene->spec.source + ": objects[" + std::to_string(i) + "] (\"" + name +
                           "\"): simulation: " + s.message());
    }
  }
  for (std::size_t i = 0; i < scene->objects.size() && i < fields.size(); ++i) {
    scene->objects[i].field = fields[i].get();
  }
  scene->fields = std::move(fields);
  scene->field_options = options;
  return Status::Ok();
}

}  // namespace pliant::haptics
