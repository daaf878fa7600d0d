// Scenario files (scenario.h): JSON text -> ScenarioSpec (ParseScenarioText / ParseScenarioFile),
// then the scene's meshes and the anatomy sidecars -> LoadedScenario (LoadScenario).
//
// Design note. The checker follows haptics/src/scene.cpp: nlohmann::json parses the text with a
// parse callback that records the first duplicate key (nlohmann would silently keep the last),
// JsonSourceMap (pliant/haptics/json_source_map.h) gives each value's line, and a small checker
// walks the tree and keeps the first violation as `FILE:LINE: FIELD RULE (got VALUE)` with FIELD
// written `targets[2].radius`. The scene is parsed by haptics::ParseSceneText before the zones so
// every zone, site and path object is checked against the scene's object names at parse time; a
// surface zone's region is checked by LoadScenario, which has the sidecar's labels, and its
// message points back to the zone's line through a source map rebuilt from spec.content.
//
// Labels onto the loaded mesh: the bake (CGAL) may reorder, split or drop triangles, so a
// sidecar's per-STL-triangle label is carried to each loaded triangle through the sidecar
// triangle nearest to the loaded triangle's centroid (TriangleBvh::FindClosestTriangle with a
// zero-length segment: an exact point-triangle distance search, Ericson 2005 5.1.5). A centroid
// farther than 1 % of the mesh's bounding-box diagonal from the sidecar mesh means the sidecar
// describes another mesh (wrong units, a stale file): an error, not a guess. Rejected: matching
// by triangle index (breaks as soon as the bake reorders) and by vertex positions (breaks when a
// bake moves or merges vertices).

#include "pliant/curriculum/scenario.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <initializer_list>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <system_error>

#include "pliant/core/json_nesting.h"
#include "pliant/core/user_file.h"
#include "pliant/core/mesh_import.h"
#include "pliant/core/triangle_bvh.h"
#include "pliant/haptics/json_fields.h"
#include "pliant/haptics/json_source_map.h"
#include "scenario_internal.h"

namespace pliant::curriculum {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;
using core::Status;
using haptics::internal::DuplicateKeyTracker;
using haptics::internal::Field;
using haptics::internal::ChoiceList;
using haptics::internal::JsonChecker;
using haptics::internal::JsonSourceMap;
using haptics::internal::Quoted;
using haptics::internal::kAnyFinite;
using haptics::internal::kInf;
using haptics::internal::kNegative;
using haptics::internal::kNonNegative;
using haptics::internal::kPositive;
using haptics::internal::Num;
using haptics::internal::ParseErrorReason;
using haptics::internal::ReadFile;
using haptics::internal::Range;
using haptics::internal::Shown;

constexpr const char* kScenesPrefix = "@scenes/";
constexpr const char* kScenariosPrefix = "@scenarios/";
/// A loaded triangle's centroid may lie at most this fraction of the mesh's bounding-box diagonal
/// from the sidecar's mesh (see the file comment).
constexpr double kSidecarMatchFraction = 0.01;

// ---- Text of values ----------------------------------------------------------------------------

std::string NameList(const std::vector<std::string>& names) {
  std::string list;
  for (const std::string& n : names) list += (list.empty() ? "" : ", ") + n;
  return list.empty() ? std::string("none") : list;
}

// Number of Unicode code points of UTF-8 text (bytes that are not continuation bytes).
size_t Utf8Length(const std::string& s) {
  size_t n = 0;
  for (unsigned char c : s) n += (c & 0xC0u) != 0x80u ? 1 : 0;
  return n;
}



// FNV-1a 64 (Fowler, Noll, Vo), continued over several byte strings.
std::uint64_t Fnv1a64(const std::string& bytes, std::uint64_t hash) {
  for (unsigned char c : bytes) {
    hash ^= c;
    hash *= 1099511628211ull;
  }
  return hash;
}
constexpr std::uint64_t kFnvOffsetBasis = 14695981039346656037ull;

std::string Hex16(std::uint64_t v) {
  static const char* kDigits = "0123456789abcdef";
  std::string s(16, '0');
  for (int i = 15; i >= 0; --i) {
    s[static_cast<size_t>(i)] = kDigits[v & 0xFu];
    v >>= 4;
  }
  return s;
}

// Length of a polyline (m).
double PolylineLength(const std::vector<Eigen::Vector3d>& points) {
  double length = 0.0;
  for (size_t i = 1; i < points.size(); ++i) length += (points[i] - points[i - 1]).norm();
  return length;
}

// Where the scene comes from: reads it (file mode) or hands back the given text (text mode).
// `ref` is the scenario's "scene" value; on failure returns false and sets `error` (no location).
using SceneFetcher = std::function<bool(const std::string& ref, std::string* path,
                                        std::string* text, std::string* error)>;

// ---- The checker -------------------------------------------------------------------------------

class Checker : public JsonChecker {
 public:
  Checker(const std::string& source, const JsonSourceMap& map) : JsonChecker(source, map) {}





  bool ReadInt(const Json& j, const Field& f, long lo, long hi, int* out) {
    const std::string rule =
        lo == hi ? "must be " + std::to_string(lo)
                 : "must be an integer in " + std::to_string(lo) + ".." + std::to_string(hi);
    if (!j.is_number_integer()) return Fail(f, rule, j);
    const bool in_range = j.is_number_unsigned()
                              ? j.get<std::uint64_t>() <= static_cast<std::uint64_t>(hi) &&
                                    static_cast<long>(j.get<std::uint64_t>()) >= lo
                              : j.get<std::int64_t>() >= lo && j.get<std::int64_t>() <= hi;
    if (!in_range) return Fail(f, rule, j);
    *out = j.get<int>();
    return true;
  }



  // An array of >= 2 points, no two consecutive ones equal.
  bool ReadPolyline(const Json& j, const Field& f, std::vector<Eigen::Vector3d>* out) {
    if (!j.is_array() || j.size() < 2) {
      return Fail(f, "must be an array of >= 2 points [x, y, z]", j);
    }
    out->assign(j.size(), Eigen::Vector3d::Zero());
    for (size_t i = 0; i < j.size(); ++i) {
      if (!ReadVec3(j[i], f.At(i), &(*out)[i])) return false;
      if (i > 0 && (*out)[i] == (*out)[i - 1]) {
        return Fail(f.At(i), "must differ from the point before it", j[i]);
      }
    }
    return true;
  }


  // Optional number member.
  bool Optional(const Json& obj, const Field& f, const char* key, const Range& range,
                double* out) {
    return !obj.contains(key) || ReadNumber(obj[key], f.Key(key), range, out);
  }

  // A scene object name (empty: world frame when `allow_world`).
  bool ReadObjectName(const Json& j, const Field& f, const haptics::SceneSpec& scene,
                      bool allow_world, std::string* out) {
    if (!ReadString(j, f, out)) return false;
    if (out->empty() && allow_world) return true;
    for (const haptics::SceneObjectSpec& o : scene.objects) {
      if (o.name == *out) return true;
    }
    std::vector<std::string> names;
    for (const haptics::SceneObjectSpec& o : scene.objects) names.push_back(o.name);
    return Fail(f, "must name an object of the scene (objects: " + NameList(names) + ")", j);
  }

  bool ReadZone(const Json& j, const Field& f, const haptics::SceneSpec& scene, ZoneSpec* z) {
    if (!CheckObject(j, f,
                     {"name", "shape", "object", "probe", "region", "clip", "center", "radius",
                      "min", "max", "path", "min_force", "dwell"})) {
      return false;
    }
    if (!Require(j, f, "name") || !Require(j, f, "shape")) return false;
    if (!ReadString(j["name"], f.Key("name"), &z->name)) return false;
    if (z->name.empty()) return Fail(f.Key("name"), "must not be empty", j["name"]);
    int shape = 0;
    if (!ReadChoice(j["shape"], f.Key("shape"), {"surface", "sphere", "box", "tube"}, &shape)) {
      return false;
    }
    const ZoneShape shapes[] = {ZoneShape::kSurface, ZoneShape::kSphere, ZoneShape::kBox,
                                ZoneShape::kTube};
    z->shape = shapes[shape];
    // Keys that belong to one shape only.
    struct Owned {
      const char* key;
      ZoneShape a;
      ZoneShape b;
    };
    for (const Owned& o : {Owned{"region", ZoneShape::kSurface, ZoneShape::kSurface},
                           Owned{"clip", ZoneShape::kSurface, ZoneShape::kSurface},
                           Owned{"center", ZoneShape::kSphere, ZoneShape::kSphere},
                           Owned{"radius", ZoneShape::kSphere, ZoneShape::kTube},
                           Owned{"min", ZoneShape::kBox, ZoneShape::kBox},
                           Owned{"max", ZoneShape::kBox, ZoneShape::kBox},
                           Owned{"path", ZoneShape::kTube, ZoneShape::kTube}}) {
      if (j.contains(o.key) && z->shape != o.a && z->shape != o.b) {
        const std::string owner = o.a == o.b ? Quoted(ZoneShapeName(o.a))
                                             : Quoted(ZoneShapeName(o.a)) + " and " +
                                                   Quoted(ZoneShapeName(o.b));
        return FailText(f.Key(o.key), "applies to \"shape\": " + owner + " only (this zone is " +
                                          Quoted(ZoneShapeName(z->shape)) + ")");
      }
    }
    if (z->shape == ZoneShape::kSurface && !Require(j, f, "object")) return false;
    if (j.contains("object") &&
        !ReadObjectName(j["object"], f.Key("object"), scene, z->shape != ZoneShape::kSurface,
                        &z->object)) {
      return false;
    }
    if (j.contains("probe")) {
      int p = 0;
      if (!ReadChoice(j["probe"], f.Key("probe"), {"contact", "tip"}, &p)) return false;
      z->probe = p == 0 ? ZoneProbe::kContact : ZoneProbe::kTip;
      if (z->shape == ZoneShape::kSurface && z->probe == ZoneProbe::kTip) {
        return Fail(f.Key("probe"), "must be \"contact\" for a \"surface\" zone", j["probe"]);
      }
    }
    switch (z->shape) {
      case ZoneShape::kSurface:
        if (j.contains("region")) {
          if (!ReadString(j["region"], f.Key("region"), &z->region)) return false;
          if (z->region.empty()) return Fail(f.Key("region"), "must not be empty", j["region"]);
        }
        if (j.contains("clip")) {
          const Field cf = f.Key("clip");
          const Json& c = j["clip"];
          if (!CheckObject(c, cf, {"min", "max"})) return false;
          if (!Require(c, cf, "min") || !Require(c, cf, "max")) return false;
          if (!ReadVec3(c["min"], cf.Key("min"), &z->clip_min_m) ||
              !ReadVec3(c["max"], cf.Key("max"), &z->clip_max_m)) {
            return false;
          }
          if (!(z->clip_min_m.array() < z->clip_max_m.array()).all()) {
            return Fail(cf.Key("max"), "must be > clip.min in every coordinate", c["max"]);
          }
          z->has_clip = true;
        }
        break;
      case ZoneShape::kSphere:
        if (!Require(j, f, "center") || !Require(j, f, "radius")) return false;
        if (!ReadVec3(j["center"], f.Key("center"), &z->center_m) ||
            !ReadNumber(j["radius"], f.Key("radius"), kPositive, &z->radius_m)) {
          return false;
        }
        break;
      case ZoneShape::kBox:
        if (!Require(j, f, "min") || !Require(j, f, "max")) return false;
        if (!ReadVec3(j["min"], f.Key("min"), &z->min_m) ||
            !ReadVec3(j["max"], f.Key("max"), &z->max_m)) {
          return false;
        }
        if (!(z->min_m.array() < z->max_m.array()).all()) {
          return Fail(f.Key("max"), "must be > min in every coordinate", j["max"]);
        }
        break;
      case ZoneShape::kTube:
        if (!Require(j, f, "path") || !Require(j, f, "radius")) return false;
        if (!ReadPolyline(j["path"], f.Key("path"), &z->path_m) ||
            !ReadNumber(j["radius"], f.Key("radius"), kPositive, &z->radius_m)) {
          return false;
        }
        break;
    }
    return Optional(j, f, "min_force", kNonNegative, &z->min_force_n) &&
           Optional(j, f, "dwell", kNonNegative, &z->dwell_s);
  }

  bool ReadZones(const Json& j, const Field& f, const haptics::SceneSpec& scene,
                 std::set<std::string>* names, std::vector<ZoneSpec>* out) {
    if (!j.is_array()) return Fail(f, "must be an array of zones", j);
    out->assign(j.size(), ZoneSpec());
    for (size_t i = 0; i < j.size(); ++i) {
      if (!ReadZone(j[i], f.At(i), scene, &(*out)[i])) return false;
      if (!names->insert((*out)[i].name).second) {
        return FailText(f.At(i).Key("name"), "must be unique among the scenario's zones (" +
                                                 Quoted((*out)[i].name) + " is used twice)");
      }
    }
    return true;
  }

  bool ReadSite(const Json& j, const Field& f, const haptics::SceneSpec& scene,
                ProbingSiteSpec* s) {
    if (!CheckObject(j, f,
                     {"name", "object", "entry", "direction", "capture_radius",
                      "reference_depth", "min_depth"})) {
      return false;
    }
    for (const char* k : {"name", "entry", "direction", "reference_depth"}) {
      if (!Require(j, f, k)) return false;
    }
    if (!ReadString(j["name"], f.Key("name"), &s->name)) return false;
    if (s->name.empty()) return Fail(f.Key("name"), "must not be empty", j["name"]);
    if (j.contains("object") &&
        !ReadObjectName(j["object"], f.Key("object"), scene, true, &s->object)) {
      return false;
    }
    if (!ReadVec3(j["entry"], f.Key("entry"), &s->entry_m)) return false;
    Eigen::Vector3d d;
    if (!ReadVec3(j["direction"], f.Key("direction"), &d)) return false;
    if (!(d.norm() > 1e-12)) {
      return Fail(f.Key("direction"), "must be a non-zero vector (it is normalised)",
                  j["direction"]);
    }
    s->direction = d.normalized();
    return Optional(j, f, "capture_radius", kPositive, &s->capture_radius_m) &&
           ReadNumber(j["reference_depth"], f.Key("reference_depth"), kPositive,
                      &s->reference_depth_m) &&
           Optional(j, f, "min_depth", kPositive, &s->min_depth_m);
  }

  bool ReadPath(const Json& j, const Field& f, const haptics::SceneSpec& scene, bool canal,
                PathSpec* p) {
    if (!CheckObject(j, f,
                     {"object", "points", "deviation_limit", "working_length",
                      "working_length_tolerance"})) {
      return false;
    }
    if (!Require(j, f, "points")) return false;
    if (canal && !Require(j, f, "working_length")) return false;
    for (const char* k : {"working_length", "working_length_tolerance"}) {
      if (!canal && j.contains(k)) {
        return FailText(f.Key(k), "applies to \"type\": \"canal\" only");
      }
    }
    if (j.contains("object") &&
        !ReadObjectName(j["object"], f.Key("object"), scene, true, &p->object)) {
      return false;
    }
    if (!ReadPolyline(j["points"], f.Key("points"), &p->points_m)) return false;
    if (!Optional(j, f, "deviation_limit", kPositive, &p->deviation_limit_m) ||
        !Optional(j, f, "working_length_tolerance", kNonNegative,
                  &p->working_length_tolerance_m)) {
      return false;
    }
    if (canal) {
      // The path's length plus 1 µm: points written to a file with 7 decimals (0.1 µm) lose up to
      // that much of a 100-point centreline's length, and 1 µm is far below any clinical margin.
      constexpr double kLengthRoundingM = 1e-6;
      const double length = PolylineLength(p->points_m) + kLengthRoundingM;
      if (!ReadNumber(j["working_length"], f.Key("working_length"),
                      Range{0.0, length, true, false}, &p->working_length_m)) {
        return false;
      }
    }
    return true;
  }

  bool ReadForce(const Json& j, const Field& f, bool canal, ForceSpec* force) {
    if (!CheckObject(j, f, {"band", "limit", "apical_limit", "contact_threshold"})) return false;
    if (j.contains("band")) {
      const Field bf = f.Key("band");
      const Json& b = j["band"];
      if (!b.is_array() || b.size() != 2) {
        return Fail(bf, "must be [min, max] (2 numbers, N)", b);
      }
      if (!ReadNumber(b[0], bf.At(0), kNonNegative, &force->band_min_n) ||
          !ReadNumber(b[1], bf.At(1), Range{force->band_min_n, kInf, true, true},
                      &force->band_max_n)) {
        return false;
      }
    }
    if (!Optional(j, f, "limit", Range{force->band_max_n, kInf, false, true}, &force->limit_n)) {
      return false;
    }
    if (force->limit_n < force->band_max_n) {
      return FailText(f, "limit (" + Num(force->limit_n) + " N, the default unless given) must be "
                         ">= the band's max (" + Num(force->band_max_n) + " N)");
    }
    if (j.contains("apical_limit")) {
      if (!canal) return FailText(f.Key("apical_limit"), "applies to \"type\": \"canal\" only");
      if (!ReadNumber(j["apical_limit"], f.Key("apical_limit"), kNonNegative,
                      &force->apical_limit_n)) {
        return false;
      }
    }
    return Optional(j, f, "contact_threshold", kNonNegative, &force->contact_threshold_n);
  }

  bool ReadTime(const Json& j, const Field& f, TimeSpec* t) {
    if (!CheckObject(j, f, {"target", "limit"})) return false;
    if (!Optional(j, f, "target", kPositive, &t->target_s)) return false;
    if (!Optional(j, f, "limit", Range{t->target_s, kInf, true, true}, &t->limit_s)) return false;
    if (!(t->limit_s > t->target_s)) {
      return FailText(f, "limit (" + Num(t->limit_s) + " s, the default unless given) must be > "
                         "target (" + Num(t->target_s) + " s)");
    }
    return true;
  }

  bool ReadWeights(const Json& j, const Field& f, bool has_path, ScoringWeights* w) {
    if (!CheckObject(j, f,
                     {"coverage", "force_band", "overshoot", "forbidden", "time", "path",
                      "smoothness"})) {
      return false;
    }
    struct W {
      const char* key;
      double* v;
    };
    for (const W& k : {W{"coverage", &w->coverage}, W{"force_band", &w->force_band},
                       W{"overshoot", &w->overshoot}, W{"forbidden", &w->forbidden},
                       W{"time", &w->time}, W{"path", &w->path},
                       W{"smoothness", &w->smoothness}}) {
      if (!Optional(j, f, k.key, kNonNegative, k.v)) return false;
    }
    const double used = w->coverage + w->force_band + w->overshoot + w->forbidden + w->time +
                        (has_path ? w->path : 0.0) + w->smoothness;
    if (!(used > 0.0)) {
      return FailText(f, has_path ? "must not all be 0"
                                  : "must not all be 0 (\"path\" counts only with a \"path\")");
    }
    return true;
  }

  bool ReadInstructions(const Json& j, const Field& f, std::map<std::string, std::string>* out,
                        const char* what = "instructions") {
    if (!CheckObject(j, f, {kScenarioLanguages[0], kScenarioLanguages[1], kScenarioLanguages[2],
                            kScenarioLanguages[3], kScenarioLanguages[4]})) {
      return false;
    }
    if (!j.contains("en")) {
      return FailAt(f.pointer, f.Key("en").name + " is required (English " + what + ")");
    }
    for (auto it = j.begin(); it != j.end(); ++it) {
      const Field lf = f.Key(it.key());
      std::string text;
      if (!ReadString(it.value(), lf, &text)) return false;
      if (text.empty()) return Fail(lf, "must not be empty", it.value());
      (*out)[it.key()] = text;
    }
    return true;
  }

  bool ReadRoot(const Json& j, const std::string& default_name, const SceneFetcher& fetch,
                ScenarioSpec* spec) {
    const Field root;
    if (!j.is_object()) {
      return FailAt("", "the scenario must be a JSON object {...} (got " + Shown(j) + ")");
    }
    if (!CheckObject(j, root,
                     {"schema", "name", "title", "description", "difficulty", "type", "scene",
                      "instructions", "force", "time", "weights", "smoothness", "targets",
                      "forbidden", "sites", "path"})) {
      return false;
    }
    if (!Require(j, root, "schema")) return false;
    if (!ReadInt(j["schema"], root.Key("schema"), kScenarioSchemaVersion, kScenarioSchemaVersion,
                 &spec->schema)) {
      return false;
    }
    for (const char* k : {"title", "type", "scene", "instructions"}) {
      if (!Require(j, root, k)) return false;
    }
    spec->name = default_name;
    if (j.contains("name")) {
      const Field nf = root.Key("name");
      if (!ReadString(j["name"], nf, &spec->name)) return false;
      if (!IsScenarioName(spec->name)) return Fail(nf, "must match [a-z0-9_-]{1,64}", j["name"]);
    }
    const Field tf = root.Key("title");
    if (j["title"].is_object()) {
      // Per language, like the instructions; "en" required.
      std::map<std::string, std::string> titles;
      if (!ReadInstructions(j["title"], tf, &titles, "title")) return false;
      for (const auto& [lang, text] : titles) {
        if (Utf8Length(text) > 80) return Fail(tf.Key(lang), "must be 1..80 characters", j["title"][lang]);
      }
      spec->title = titles["en"];
      titles.erase("en");
      spec->titles = std::move(titles);
    } else {
      if (!ReadString(j["title"], tf, &spec->title)) return false;
      if (spec->title.empty() || Utf8Length(spec->title) > 80) {
        return Fail(tf, "must be 1..80 characters", j["title"]);
      }
    }
    if (j.contains("description") &&
        !ReadString(j["description"], root.Key("description"), &spec->description)) {
      return false;
    }
    if (j.contains("difficulty") &&
        !ReadInt(j["difficulty"], root.Key("difficulty"), 1, 5, &spec->difficulty)) {
      return false;
    }
    int type = 0;
    if (!ReadChoice(j["type"], root.Key("type"), {"exploration", "probing", "canal", "navigation"},
                    &type)) {
      return false;
    }
    const ExerciseType types[] = {ExerciseType::kExploration, ExerciseType::kProbing,
                                  ExerciseType::kCanal, ExerciseType::kNavigation};
    spec->type = types[type];
    const bool canal = spec->type == ExerciseType::kCanal;
    // The scene, before anything that names its objects.
    {
      const Field sf = root.Key("scene");
      std::string ref;
      if (!ReadString(j["scene"], sf, &ref)) return false;
      if (ref.empty()) return Fail(sf, "must name a scene file", j["scene"]);
      std::string scene_text, why;
      if (!fetch(ref, &spec->scene_path, &scene_text, &why)) return FailText(sf, why);
      const std::string scene_dir = fs::path(spec->scene_path).parent_path().string();
      if (Status s = haptics::ParseSceneText(scene_text, spec->scene_path,
                                             scene_dir.empty() ? "." : scene_dir, &spec->scene);
          !s.ok()) {
        return FailText(sf, "does not parse: " + s.message());
      }
      spec->scene_content = std::move(scene_text);
    }
    if (!ReadInstructions(j["instructions"], root.Key("instructions"), &spec->instructions)) {
      return false;
    }
    if (j.contains("force") && !ReadForce(j["force"], root.Key("force"), canal, &spec->force)) {
      return false;
    }
    if (j.contains("time") && !ReadTime(j["time"], root.Key("time"), &spec->time)) return false;
    if (j.contains("smoothness")) {
      const Field mf = root.Key("smoothness");
      const Json& m = j["smoothness"];
      if (!CheckObject(m, mf, {"good", "poor"})) return false;
      if (!Optional(m, mf, "good", kNegative, &spec->smoothness_good) ||
          !Optional(m, mf, "poor", kNegative, &spec->smoothness_poor)) {
        return false;
      }
      if (!(spec->smoothness_good > spec->smoothness_poor)) {
        return FailText(mf, "good (" + Num(spec->smoothness_good) + ") must be > poor (" +
                                Num(spec->smoothness_poor) + ")");
      }
    }
    // Zones, sites, path: which the type needs and which it allows.
    std::set<std::string> zone_names;
    if (j.contains("targets") &&
        !ReadZones(j["targets"], root.Key("targets"), spec->scene, &zone_names, &spec->targets)) {
      return false;
    }
    if (j.contains("forbidden") && !ReadZones(j["forbidden"], root.Key("forbidden"), spec->scene,
                                              &zone_names, &spec->forbidden)) {
      return false;
    }
    const bool needs_targets =
        spec->type == ExerciseType::kExploration || spec->type == ExerciseType::kNavigation;
    if (needs_targets && spec->targets.empty()) {
      return FailAt(j.contains("targets") ? "/targets" : "",
                    std::string("targets must hold >= 1 zone for \"type\": ") +
                        Quoted(ExerciseTypeName(spec->type)));
    }
    if (j.contains("sites")) {
      const Field sf = root.Key("sites");
      if (spec->type != ExerciseType::kProbing) {
        return FailText(sf, "applies to \"type\": \"probing\" only");
      }
      const Json& s = j["sites"];
      if (!s.is_array()) return Fail(sf, "must be an array of sites", s);
      spec->sites.assign(s.size(), ProbingSiteSpec());
      std::set<std::string> names;
      for (size_t i = 0; i < s.size(); ++i) {
        if (!ReadSite(s[i], sf.At(i), spec->scene, &spec->sites[i])) return false;
        if (!names.insert(spec->sites[i].name).second) {
          return FailText(sf.At(i).Key("name"), "must be unique among the sites (" +
                                                    Quoted(spec->sites[i].name) + " is used twice)");
        }
      }
    }
    if (spec->type == ExerciseType::kProbing && spec->sites.empty()) {
      return FailAt(j.contains("sites") ? "/sites" : "",
                    "sites must hold >= 1 site for \"type\": \"probing\"");
    }
    if (j.contains("path")) {
      const Field pf = root.Key("path");
      if (!canal && spec->type != ExerciseType::kNavigation) {
        return FailText(pf, "applies to \"type\": \"canal\" and \"navigation\" only");
      }
      if (!ReadPath(j["path"], pf, spec->scene, canal, &spec->path)) return false;
      spec->has_path = true;
    } else if (canal) {
      return FailAt("", "path is required for \"type\": \"canal\"");
    }
    if (j.contains("weights") &&
        !ReadWeights(j["weights"], root.Key("weights"), spec->has_path, &spec->weights)) {
      return false;
    }
    return true;
  }

 private:
};

// The scenario parser shared by the file and text entry points.
Status ParseScenario(const std::string& text, const std::string& source,
                     const SceneFetcher& fetch, ScenarioSpec* out) {
  try {
    // 1. Syntax, with duplicate keys recorded; first the nesting (core/json_nesting.h).
    if (const long long at = core::JsonNestingExceeded(text); at >= 0) {
      return Status::Error(source + ":" +
                           std::to_string(haptics::internal::LineOfOffset(text, at + 1)) +
                           ": invalid JSON: the scenario " + core::JsonNestingRule());
    }
    DuplicateKeyTracker tracker;
    Json root;
    try {
      root = Json::parse(text, std::ref(tracker), /*allow_exceptions=*/true,
                         /*ignore_comments=*/false);
    } catch (const Json::parse_error& e) {
      return Status::Error(source + ":" +
                           std::to_string(haptics::internal::LineOfOffset(text, e.byte)) +
                           ": invalid JSON: " + ParseErrorReason(e.what()));
    } catch (const Json::exception& e) {
      return Status::Error(source + ": invalid JSON: " + ParseErrorReason(e.what()));
    }
    const JsonSourceMap map = JsonSourceMap::Build(text);
    if (tracker.found()) {
      return Status::Error(haptics::internal::Where(source, map, tracker.duplicate().pointer) +
                           "duplicate key " + tracker.duplicate().name);
    }
    // 2. Every key and value (the scene is fetched and parsed on the way).
    ScenarioSpec spec;
    spec.source = source;
    Checker checker(source, map);
    if (!checker.ReadRoot(root, fs::path(source).stem().string(), fetch, &spec)) {
      return Status::Error(checker.error());
    }
    // 3. What the trainee is scored on.
    spec.content = text;
    spec.content_hash = Hex16(Fnv1a64(spec.scene_content, Fnv1a64(text, kFnvOffsetBasis)));
    *out = std::move(spec);
    return Status::Ok();
  } catch (const std::exception& e) {
    return Status::Error(source + ": " + e.what());
  }
}

// ---- Sidecars ----------------------------------------------------------------------------------

// A mesh entry of a sidecar: {"file": NAME, "units": U, ...}, with the labels that go with it.
struct SidecarMatch {
  std::string path;                      // the sidecar's path
  double unit_scale_m = 0.0;             // 0: not given
  const Json* region_names = nullptr;    // null: no labels
  const Json* regions = nullptr;
};

// Metres per unit of a sidecar's "units" string; 0 when unknown.
double UnitScale(const Json& units) {
  if (!units.is_string()) return 0.0;
  const std::string u = units.get<std::string>();
  const char* names[] = {"m", "mm", "cm", "um", "in"};
  const double scales[] = {1.0, 1e-3, 1e-2, 1e-6, 0.0254};
  for (int i = 0; i < 5; ++i) {
    if (u == names[i]) return scales[i];
  }
  return 0.0;
}

// Finds the sidecar of `mesh_file` among the parsed JSON files of its directory (sorted by name).
bool FindSidecar(const std::vector<std::pair<std::string, Json>>& sidecars,
                 const std::string& mesh_file, SidecarMatch* match) {
  for (const auto& [path, j] : sidecars) {
    if (!j.is_object()) continue;
    auto matches = [&](const Json& entry) {
      return entry.is_object() && entry.contains("file") && entry["file"].is_string() &&
             entry["file"].get<std::string>() == mesh_file;
    };
    const Json* entry = nullptr;
    bool single = false;
    if (j.contains("mesh") && matches(j["mesh"])) {
      entry = &j["mesh"];
      single = true;
    } else if (j.contains("meshes") && j["meshes"].is_object()) {
      for (auto it = j["meshes"].begin(); it != j["meshes"].end(); ++it) {
        if (matches(it.value())) {
          entry = &it.value();
          break;
        }
      }
    }
    if (entry == nullptr) continue;
    match->path = path;
    match->unit_scale_m = entry->contains("units") ? UnitScale((*entry)["units"]) : 0.0;
    // Labels: in the mesh entry, or at the top level of a one-mesh sidecar.
    const Json* holder = entry->contains("regions") ? entry : (single ? &j : nullptr);
    if (holder != nullptr && holder->contains("regions")) {
      match->regions = &(*holder)["regions"];
      match->region_names = holder->contains("region_names") ? &(*holder)["region_names"] : nullptr;
    }
    return true;
  }
  return false;
}

// Labels of one object's loaded triangles from its sidecar. `where` prefixes messages.
Status LabelObject(const haptics::SceneObjectSpec& object, const core::TriangleMesh& loaded,
                   const SidecarMatch& match, const std::string& where,
                   std::vector<int>* triangle_region, std::vector<std::string>* region_names) {
  const std::string side = where + "sidecar " + match.path + ": ";
  if (match.region_names == nullptr || !match.region_names->is_array() ||
      match.region_names->empty()) {
    return Status::Error(side + "\"regions\" needs a non-empty \"region_names\" array of strings");
  }
  std::vector<std::string> names;
  for (const Json& n : *match.region_names) {
    if (!n.is_string() || n.get<std::string>().empty()) {
      return Status::Error(side + "\"region_names\" must hold non-empty strings (got " + Shown(n) +
                           ")");
    }
    names.push_back(n.get<std::string>());
  }
  const Json& regions = *match.regions;
  if (!regions.is_array()) return Status::Error(side + "\"regions\" must be an array of labels");
  std::vector<int> labels(regions.size(), -1);
  for (size_t i = 0; i < regions.size(); ++i) {
    const Json& r = regions[i];
    if (!r.is_number_integer() || r.get<std::int64_t>() < 0 ||
        r.get<std::int64_t>() >= static_cast<std::int64_t>(names.size())) {
      return Status::Error(side + "regions[" + std::to_string(i) + "] must be an integer in 0.." +
                           std::to_string(names.size() - 1) + " (got " + Shown(r) + ")");
    }
    labels[i] = r.get<int>();
  }
  // The sidecar's mesh, as written (file order = label order).
  const std::string stl = (fs::path(match.path).parent_path() /
                           fs::path(object.mesh_path).filename()).string();
  core::MeshImportOptions options;
  options.unit_scale_m = match.unit_scale_m > 0.0 ? match.unit_scale_m : object.unit_scale_m;
  std::vector<core::TriangleMesh> imported;
  core::MeshImportReport report;
  if (Status s = core::ImportMesh(stl, options, &imported, &report); !s.ok()) {
    return Status::Error(side + s.message());
  }
  const core::TriangleMesh& raw = imported.front();
  if (report.num_dropped() > 0 || static_cast<size_t>(raw.num_triangles()) != labels.size()) {
    return Status::Error(side + "\"regions\" holds " + std::to_string(labels.size()) +
                         " labels but " + stl + " has " + std::to_string(report.triangles_read) +
                         " triangles (" + std::to_string(report.num_dropped()) +
                         " dropped on import): one label per triangle, in file order");
  }
  // Nearest sidecar triangle to each loaded centroid (same frame: both are the object frame in
  // metres, before the object's pose).
  Eigen::Vector3d lo = raw.vertices_m.front(), hi = lo;
  for (const Eigen::Vector3d& v : raw.vertices_m) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  const double max_distance = kSidecarMatchFraction * (hi - lo).norm();
  const int unmatched =
      internal::CarryTriangleLabels(raw, labels, loaded, max_distance, triangle_region);
  if (unmatched >= 0) {
    return Status::Error(side + "loaded triangle " + std::to_string(unmatched) +
                         " lies farther than " + Num(max_distance) + " m (1 % of the mesh's size) "
                         "from " + stl + ": the sidecar describes another mesh (units or a stale "
                         "file?)");
  }
  *region_names = std::move(names);
  return Status::Ok();
}

}  // namespace

namespace internal {

int CarryTriangleLabels(const core::TriangleMesh& labelled, const std::vector<int>& labels,
                        const core::TriangleMesh& target, double max_distance_m,
                        std::vector<int>* out) {
  core::TriangleBvh bvh;
  bvh.Build(labelled);
  out->assign(static_cast<size_t>(target.num_triangles()), -1);
  for (int t = 0; t < target.num_triangles(); ++t) {
    const Eigen::Vector3i& tri = target.triangles[static_cast<size_t>(t)];
    const Eigen::Vector3d c = (target.vertices_m[static_cast<size_t>(tri[0])] +
                               target.vertices_m[static_cast<size_t>(tri[1])] +
                               target.vertices_m[static_cast<size_t>(tri[2])]) /
                              3.0;
    // A zero-length segment: FindClosestTriangle is then an exact point-triangle search.
    int nearest = -1;
    core::SegmentTriangleClosest closest;
    if (!bvh.FindClosestTriangle(labelled, c, c, max_distance_m, &nearest, &closest)) return t;
    (*out)[static_cast<size_t>(t)] = labels[static_cast<size_t>(nearest)];
  }
  return -1;
}

}  // namespace internal

bool IsScenarioName(const std::string& name) {
  return !name.empty() && name.size() <= 64 && std::all_of(name.begin(), name.end(), [](char c) {
           return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '-';
         });
}

const char* ExerciseTypeName(ExerciseType type) {
  switch (type) {
    case ExerciseType::kExploration:
      return "exploration";
    case ExerciseType::kProbing:
      return "probing";
    case ExerciseType::kCanal:
      return "canal";
    case ExerciseType::kNavigation:
      return "navigation";
  }
  return "unknown";
}

const char* ZoneShapeName(ZoneShape shape) {
  switch (shape) {
    case ZoneShape::kSurface:
      return "surface";
    case ZoneShape::kSphere:
      return "sphere";
    case ZoneShape::kBox:
      return "box";
    case ZoneShape::kTube:
      return "tube";
  }
  return "unknown";
}

std::string ResolveScenarioPath(const std::string& reference) {
  std::string kind, name;
  for (const char* prefix : {kScenesPrefix, kScenariosPrefix}) {
    const std::string p(prefix);
    if (reference.rfind(p, 0) == 0) {
      kind = p.substr(1, p.size() - 2);  // "scenes" or "scenarios"
      name = reference.substr(p.size());
    }
  }
  if (kind.empty()) return reference;
  // $PLIANT_ASSET_DIR, the source tree's assets (compiled in), <exe>/../share/pliant.
  std::vector<fs::path> roots;
  if (const char* env = std::getenv("PLIANT_ASSET_DIR"); env != nullptr && env[0] != '\0') {
    roots.emplace_back(env);
  }
  roots.emplace_back(PLIANT_SOURCE_ASSET_DIR);
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec && !exe.empty()) roots.push_back(exe.parent_path() / ".." / "share" / "pliant");
  for (const fs::path& root : roots) {
    const fs::path candidate = (root / kind / name).lexically_normal();
    if (fs::is_regular_file(candidate, ec)) return candidate.string();
  }
  // Not found: the first candidate, so the reader's message names a real place.
  return (roots.front() / kind / name).lexically_normal().string();
}

Status ParseScenarioFile(const std::string& path, ScenarioSpec* out) {
  std::string text;
  if (Status s = core::ReadUserFile(path, "scenario file", core::kMaxUserJsonBytes, &text);
      !s.ok()) {
    return s;
  }
  const std::string dir = fs::path(path).parent_path().string();
  const std::string base_dir = dir.empty() ? "." : dir;
  const SceneFetcher fetch = [&base_dir](const std::string& ref, std::string* scene_path,
                                         std::string* scene_text, std::string* error) {
    std::string resolved = ResolveScenarioPath(ref);
    if (resolved == ref) {
      const fs::path p(ref);
      resolved = (p.is_absolute() ? p : fs::path(base_dir) / p).lexically_normal().string();
    }
    if (Status s = core::ReadUserFile(resolved, "scene file", core::kMaxUserJsonBytes, scene_text);
        !s.ok()) {
      *error = "names a scene file that cannot be read: " + s.message();
      return false;
    }
    *scene_path = resolved;
    return true;
  };
  return ParseScenario(text, path, fetch, out);
}

Status ParseScenarioText(const std::string& text, const std::string& source,
                         const std::string& scene_text, const std::string& scene_source,
                         const std::string& base_dir, ScenarioSpec* out) {
  // The scene text is given: "scene" is checked as a string, and scene_source (the scene's
  // original path) is its path; its directory resolves the scene's meshes, else base_dir.
  const SceneFetcher fetch = [&](const std::string& /*ref*/, std::string* scene_path,
                                 std::string* text_out, std::string* /*error*/) {
    *scene_path = scene_source;
    if (fs::path(scene_source).parent_path().empty()) {
      *scene_path = (fs::path(base_dir.empty() ? "." : base_dir) / scene_source).string();
    }
    *text_out = scene_text;
    return true;
  };
  return ParseScenario(text, source, fetch, out);
}

Status LoadScenario(const ScenarioSpec& spec, LoadedScenario* out) {
  try {
    LoadedScenario loaded;
    loaded.spec = spec;
    if (Status s = haptics::LoadScene(spec.scene, &loaded.scene); !s.ok()) {
      return Status::Error(spec.source + ": scene: " + s.message());
    }
    const size_t n = spec.scene.objects.size();
    loaded.triangle_region.assign(n, {});
    loaded.region_names.assign(n, {});
    // Sidecars: every .json next to the meshes, read once per directory, sorted by name.
    std::map<std::string, std::vector<std::pair<std::string, Json>>> sidecars;
    for (size_t i = 0; i < n; ++i) {
      const haptics::SceneObjectSpec& o = spec.scene.objects[i];
      const std::string dir = fs::path(o.mesh_path).parent_path().string();
      if (sidecars.find(dir) == sidecars.end()) {
        std::vector<std::string> files;
        std::error_code ec;
        for (fs::directory_iterator it(dir.empty() ? "." : dir, ec), end; !ec && it != end;
             it.increment(ec)) {
          if (it->path().extension() == ".json") files.push_back(it->path().string());
        }
        std::sort(files.begin(), files.end());
        auto& list = sidecars[dir];
        for (const std::string& f : files) {
          std::string text;
          if (!ReadFile(f, &text) || core::JsonNestingExceeded(text) >= 0) continue;
          Json j = Json::parse(text, nullptr, /*allow_exceptions=*/false);
          if (!j.is_discarded()) list.emplace_back(f, std::move(j));
        }
      }
      const std::string where =
          spec.source + ": scene object \"" + o.name + "\" (" + o.mesh_path + "): ";
      SidecarMatch match;
      if (!FindSidecar(sidecars[dir], fs::path(o.mesh_path).filename().string(), &match) ||
          match.regions == nullptr) {
        loaded.triangle_region[i].assign(static_cast<size_t>(loaded.scene.triangles[i]), -1);
        continue;
      }
      if (Status s = LabelObject(o, loaded.scene.bodies[i]->mesh, match, where,
                                 &loaded.triangle_region[i], &loaded.region_names[i]);
          !s.ok()) {
        return s;
      }
    }
    // Surface zones: their region must be one of the object's labels.
    const JsonSourceMap map = JsonSourceMap::Build(spec.content);
    struct List {
      const char* key;
      const std::vector<ZoneSpec>* zones;
    };
    for (const List& list : {List{"targets", &spec.targets}, List{"forbidden", &spec.forbidden}}) {
      for (size_t z = 0; z < list.zones->size(); ++z) {
        const ZoneSpec& zone = (*list.zones)[z];
        if (zone.shape != ZoneShape::kSurface || zone.region.empty()) continue;
        size_t obj = n;
        for (size_t i = 0; i < n; ++i) {
          if (spec.scene.objects[i].name == zone.object) obj = i;
        }
        const std::string field = std::string(list.key) + "[" + std::to_string(z) + "]";
        const std::string pointer = "/" + std::string(list.key) + "/" + std::to_string(z);
        if (obj == n) {
          return Status::Error(haptics::internal::Where(spec.source, map, pointer + "/object") +
                               field + ".object " + Quoted(zone.object) +
                               " is not an object of the scene");
        }
        const std::vector<std::string>& names = loaded.region_names[obj];
        if (std::find(names.begin(), names.end(), zone.region) != names.end()) continue;
        const std::string why =
            names.empty() ? "(it has no region labels: no sidecar with \"regions\" next to " +
                                spec.scene.objects[obj].mesh_path + "; omit \"region\")"
                          : "(regions: " + NameList(names) + ")";
        return Status::Error(haptics::internal::Where(spec.source, map, pointer + "/region") +
                             field + ".region " + Quoted(zone.region) + " of zone " +
                             Quoted(zone.name) + " is not a region of object " +
                             Quoted(zone.object) + " " + why);
      }
    }
    *out = std::move(loaded);
    return Status::Ok();
  } catch (const std::exception& e) {
    return Status::Error(spec.source + ": loading failed: " + e.what());
  }
}

const std::string& ScenarioTitle(const ScenarioSpec& spec, const std::string& language) {
  const auto it = spec.titles.find(language);
  return it != spec.titles.end() && !it->second.empty() ? it->second : spec.title;
}

}  // namespace pliant::curriculum
