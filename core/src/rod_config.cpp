// The rod config parser (rod_config.h): JSON text -> RodProblem.
//
// Design note. nlohmann::json parses the text (locale independent, exact round trip of doubles);
// a parse callback records duplicate keys, which nlohmann would otherwise resolve silently to the
// last one. The tree is then walked by a small checker that stops at the first violation and keeps
// one message of the form `<source>: "<field path>" <rule> (got <value>)`. Exceptions from nlohmann
// are caught here: the core API returns a Status and never throws.
//
// Decisions beyond rod_config.h:
//   - "elements" defaults to 10 (RodDef); "shape", "section" and "material" are required.
//   - "material.preset" stands alone: combining it with "E", "G" or "nu" is an error (an override
//     would be ambiguous about which modulus the other one is derived from). "G" and "nu" together
//     are an error; one of them is required with "E".
//   - Integer-valued keys ("elements", "load_steps", ...) take integer-typed JSON numbers only:
//     10.0 is rejected, because "at" gives the same distinction a meaning (1 = node, 1.0 =
//     fraction).
//   - A load needs "force" or "moment" (or is {"distributed": [...]} alone).
//   - "torsion": false is refused with "model": "corotational" (the co-rotational element always
//     carries torsion; SolveRodProblem refuses it too).
//   - Co-rotational settings (load_steps, tangent_reuse, max_iterations, max_bisections, tolerance)
//     are checked but have no effect with the linear model; "solver" has no effect with the
//     co-rotational model (its tangent is factored with block LU).
//   - "description" (a string) and "units" ("si" | "consistent", how `pliant rod` labels its table)
//     are accepted and do not reach the RodProblem.

#include "pliant/core/rod_config.h"

#include <charconv>
#include <cmath>
#include <cstdint>
#include <initializer_list>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <vector>

#include "pliant/core/json_nesting.h"

namespace pliant::core {
namespace {

using Json = nlohmann::json;

constexpr double kPi = 3.14159265358979323846;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kUnitQuaternionTolerance = 1e-6;
constexpr size_t kMaxShownValueChars = 60;

// Shortest round-trip text of a double, locale independent.
std::string Num(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, res.ptr);
}

// The value as the user wrote it (near enough): JSON text, with non-finite numbers spelled out
// (nlohmann would print them as null) and long values shortened.
std::string Shown(const Json& j) {
  if (j.is_number_float() && !std::isfinite(j.get<double>())) return Num(j.get<double>());
  std::string s;
  if (j.is_structured()) {
    // Arrays and objects may hold non-finite numbers: spell those out too.
    s = j.is_array() ? "[" : "{";
    bool first = true;
    for (auto it = j.begin(); it != j.end(); ++it) {
      if (!first) s += ",";
      first = false;
      if (j.is_object()) s += Json(it.key()).dump() + ":";
      s += Shown(*it);
      if (s.size() > kMaxShownValueChars) break;
    }
    s += j.is_array() ? "]" : "}";
  } else {
    s = j.dump();
  }
  if (s.size() > kMaxShownValueChars) s = s.substr(0, kMaxShownValueChars - 3) + "...";
  return s;
}

std::string Quoted(const std::string& path) { return "\"" + path + "\""; }
std::string Key(const std::string& path, const std::string& key) {
  return path.empty() ? key : path + "." + key;
}
std::string Index(const std::string& path, size_t i) {
  return path + "[" + std::to_string(i) + "]";
}

// A closed, open or half-open interval with the text of its rule.
struct Range {
  double lo = -kInf;
  double hi = kInf;
  bool lo_open = true;
  bool hi_open = true;
  bool Contains(double v) const {
    return (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi);
  }
  std::string Rule() const {
    if (hi == kInf && lo == -kInf) return "";
    if (hi == kInf) return std::string(lo_open ? " > " : " >= ") + Num(lo);
    if (lo == -kInf) return std::string(hi_open ? " < " : " <= ") + Num(hi);
    return std::string(" in ") + (lo_open ? "(" : "[") + Num(lo) + ", " + Num(hi) +
           (hi_open ? ")" : "]");
  }
};
constexpr Range kPositive{0.0, kInf, true, true};
constexpr Range kAnyFinite{-kInf, kInf, true, true};

// Follows the field path during parsing. It records the first duplicate key (nlohmann keeps the
// last of two equal keys without a word; a config that says "E" twice is a mistake worth naming)
// and names the field whose number overflows a double (nlohmann stops with an error without one).
class KeyPathTracker {
 public:
  bool operator()(int /*depth*/, Json::parse_event_t event, const Json& parsed) {
    switch (event) {
      case Json::parse_event_t::object_start:
        frames_.push_back(Frame{false, 0, "", {}});
        break;
      case Json::parse_event_t::array_start:
        frames_.push_back(Frame{true, 0, "", {}});
        break;
      case Json::parse_event_t::key: {
        Frame& top = frames_.back();
        top.key = parsed.get<std::string>();
        if (!top.keys.insert(top.key).second && duplicate_.empty()) duplicate_ = Path();
        break;
      }
      case Json::parse_event_t::value:
        Advance();
        break;
      case Json::parse_event_t::object_end:
      case Json::parse_event_t::array_end:
        if (!frames_.empty()) frames_.pop_back();
        Advance();
        break;
    }
    return true;
  }
  /// Path of the first duplicate key, empty if none.
  const std::string& duplicate() const { return duplicate_; }
  /// Path of the value being parsed (empty at the top level).
  std::string Path() const {
    std::string p;
    for (const Frame& f : frames_) p = f.is_array ? Index(p, f.index) : Key(p, f.key);
    return p;
  }

 private:
  struct Frame {
    bool is_array;
    size_t index;
    std::string key;
    std::set<std::string> keys;
  };
  // A complete element of the enclosing array moves its index on.
  void Advance() {
    if (!frames_.empty() && frames_.back().is_array) ++frames_.back().index;
  }
  std::vector<Frame> frames_;
  std::string duplicate_;
};

// Walks the parsed tree. Each Read/Check returns false after recording the first error.
class Checker {
 public:
  explicit Checker(const std::string& source) : source_(source) {}
  const std::string& error() const { return error_; }

  bool Fail(const std::string& text) {
    if (error_.empty()) error_ = source_ + ": " + text;
    return false;
  }
  bool FailValue(const std::string& path, const std::string& rule, const Json& got) {
    return Fail(Quoted(path) + " " + rule + " (got " + Shown(got) + ")");
  }

  // `j` at `path` must be an object holding only `allowed` keys.
  bool CheckObject(const Json& j, const std::string& path,
                   std::initializer_list<const char*> allowed) {
    if (!j.is_object()) return FailValue(path, "must be an object", j);
    for (auto it = j.begin(); it != j.end(); ++it) {
      bool known = false;
      for (const char* a : allowed) known = known || it.key() == a;
      if (!known) {
        std::string list;
        for (const char* a : allowed) list += std::string(list.empty() ? "" : ", ") + Quoted(a);
        return Fail("unknown key " + Quoted(Key(path, it.key())) + " (expected one of: " + list +
                    ")");
      }
    }
    return true;
  }

  bool Require(const Json& obj, const std::string& path, const char* key,
               const std::string& hint = "") {
    if (obj.contains(key)) return true;
    return Fail(Quoted(Key(path, key)) + " is required" + hint);
  }

  bool ReadNumber(const Json& j, const std::string& path, const Range& range, double* out) {
    const std::string rule = "must be a finite number" + range.Rule();
    if (!j.is_number()) return FailValue(path, rule, j);
    const double v = j.get<double>();
    if (!std::isfinite(v) || !range.Contains(v)) return FailValue(path, rule, j);
    *out = v;
    return true;
  }

  bool ReadInt(const Json& j, const std::string& path, int lo, int hi, int* out) {
    const std::string rule =
        "must be an integer in " + std::to_string(lo) + ".." + std::to_string(hi);
    if (!j.is_number_integer()) return FailValue(path, rule, j);
    // Non-negative integers parse as unsigned (up to 2^64 - 1), negative ones as signed.
    const bool in_range = j.is_number_unsigned()
                              ? j.get<std::uint64_t>() <= static_cast<std::uint64_t>(hi) &&
                                    static_cast<std::int64_t>(j.get<std::uint64_t>()) >= lo
                              : j.get<std::int64_t>() >= lo && j.get<std::int64_t>() <= hi;
    if (!in_range) return FailValue(path, rule, j);
    *out = j.get<int>();
    return true;
  }

  bool ReadVec3(const Json& j, const std::string& path, Eigen::Vector3d* out) {
    if (!j.is_array() || j.size() != 3) return FailValue(path, "must be an array of 3 numbers", j);
    for (size_t i = 0; i < 3; ++i) {
      if (!ReadNumber(j[i], Index(path, i), kAnyFinite, &(*out)[static_cast<Eigen::Index>(i)])) {
        return false;
      }
    }
    return true;
  }

  bool ReadDirection(const Json& j, const std::string& path, Eigen::Vector3d* out) {
    if (!ReadVec3(j, path, out)) return false;
    if (!(out->norm() > 0.0)) return FailValue(path, "must be a non-zero vector", j);
    return true;
  }

  // One of `choices` (strings); `*index` is its position.
  bool ReadChoice(const Json& j, const std::string& path,
                  std::initializer_list<const char*> choices, int* index) {
    std::string list;
    int k = 0;
    for (const char* c : choices) {
      if (j.is_string() && j.get<std::string>() == c) {
        *index = k;
        return true;
      }
      list += std::string(list.empty() ? "" : ", ") + Quoted(c);
      ++k;
    }
    return FailValue(path, "must be one of " + list, j);
  }

  bool ReadShape(const Json& j, const std::string& path, RestShapeDef* s) {
    if (!j.is_object()) return FailValue(path, "must be an object", j);
    if (!Require(j, path, "type", " (one of \"straight\", \"arc\", \"polyline\")")) return false;
    int type = 0;
    if (!ReadChoice(j["type"], Key(path, "type"), {"straight", "arc", "polyline"}, &type)) {
      return false;
    }
    switch (type) {
      case 0:
        s->kind = RestShapeDef::Kind::kStraight;
        if (!CheckObject(j, path, {"type", "length", "direction"})) return false;
        if (!Require(j, path, "length")) return false;
        if (!ReadNumber(j["length"], Key(path, "length"), kPositive, &s->length_m)) return false;
        if (j.contains("direction") &&
            !ReadDirection(j["direction"], Key(path, "direction"), &s->direction)) {
          return false;
        }
        return true;
      case 1: {
        s->kind = RestShapeDef::Kind::kArc;
        if (!CheckObject(j, path, {"type", "radius", "angle_deg", "direction", "toward"})) {
          return false;
        }
        if (!Require(j, path, "radius") || !Require(j, path, "angle_deg")) return false;
        if (!ReadNumber(j["radius"], Key(path, "radius"), kPositive, &s->arc_radius_m)) {
          return false;
        }
        double angle_deg = 0.0;
        if (!ReadNumber(j["angle_deg"], Key(path, "angle_deg"), Range{0.0, 360.0, true, true},
                        &angle_deg)) {
          return false;
        }
        s->arc_angle_rad = angle_deg * kPi / 180.0;
        if (j.contains("direction") &&
            !ReadDirection(j["direction"], Key(path, "direction"), &s->direction)) {
          return false;
        }
        if (j.contains("toward") && !ReadDirection(j["toward"], Key(path, "toward"), &s->toward)) {
          return false;
        }
        const Eigen::Vector3d d = s->direction.normalized();
        const Eigen::Vector3d t = s->toward.normalized();
        if ((t - t.dot(d) * d).norm() < 1e-9) {
          const Json toward = j.contains("toward") ? j["toward"] : Json::array({0, 1, 0});
          return FailValue(Key(path, "toward"),
                           "must not be parallel to " + Quoted(Key(path, "direction")), toward);
        }
        return true;
      }
      default: {
        s->kind = RestShapeDef::Kind::kPolyline;
        if (!CheckObject(j, path, {"type", "points"})) return false;
        if (!Require(j, path, "points")) return false;
        const std::string pp = Key(path, "points");
        const Json& pts = j["points"];
        if (!pts.is_array() || pts.size() < 2) {
          return FailValue(pp, "must be an array of at least 2 points [x, y, z]", pts);
        }
        s->points_m.assign(pts.size(), Eigen::Vector3d::Zero());
        for (size_t k = 0; k < pts.size(); ++k) {
          if (!ReadVec3(pts[k], Index(pp, k), &s->points_m[k])) return false;
          if (k > 0) {
            const Eigen::Vector3d& a = s->points_m[k - 1];
            const Eigen::Vector3d& b = s->points_m[k];
            // Same tolerance as CompileRod: a segment must have a resolvable length.
            if (!((b - a).norm() > 1e-12 * (a.norm() + b.norm() + 1e-300))) {
              return FailValue(Index(pp, k), "must differ from the point before it", pts[k]);
            }
          }
        }
        return true;
      }
    }
  }

  bool ReadSection(const Json& j, const std::string& path, SectionDef* s) {
    if (!CheckObject(j, path, {"radius", "radius_base", "radius_tip", "A", "Iy", "Iz", "J"})) {
      return false;
    }
    const bool circle = j.contains("radius");
    const bool taper = j.contains("radius_base") || j.contains("radius_tip");
    const bool expl = j.contains("A") || j.contains("Iy") || j.contains("Iz") || j.contains("J");
    if (static_cast<int>(circle) + static_cast<int>(taper) + static_cast<int>(expl) != 1) {
      return FailValue(path,
                       "must use exactly one form: {\"radius\"}, {\"radius_base\", "
                       "\"radius_tip\"} or {\"A\", \"Iy\", \"Iz\", \"J\"}",
                       j);
    }
    if (circle) {
      s->kind = SectionDef::Kind::kCircle;
      if (!ReadNumber(j["radius"], Key(path, "radius"), kPositive, &s->radius_base_m)) {
        return false;
      }
      s->radius_tip_m = s->radius_base_m;
      return true;
    }
    if (taper) {
      s->kind = SectionDef::Kind::kCircle;
      const std::string hint = " (a tapered section gives \"radius_base\" and \"radius_tip\")";
      if (!Require(j, path, "radius_base", hint) || !Require(j, path, "radius_tip", hint)) {
        return false;
      }
      return ReadNumber(j["radius_base"], Key(path, "radius_base"), kPositive, &s->radius_base_m) &&
             ReadNumber(j["radius_tip"], Key(path, "radius_tip"), kPositive, &s->radius_tip_m);
    }
    s->kind = SectionDef::Kind::kExplicit;
    const std::string hint = " (an explicit section gives \"A\", \"Iy\", \"Iz\" and \"J\")";
    for (const char* k : {"A", "Iy", "Iz", "J"}) {
      if (!Require(j, path, k, hint)) return false;
    }
    return ReadNumber(j["A"], Key(path, "A"), kPositive, &s->area_m2) &&
           ReadNumber(j["Iy"], Key(path, "Iy"), kPositive, &s->iy_m4) &&
           ReadNumber(j["Iz"], Key(path, "Iz"), kPositive, &s->iz_m4) &&
           ReadNumber(j["J"], Key(path, "J"), kPositive, &s->j_m4);
  }

  bool ReadMaterial(const Json& j, const std::string& path, MaterialDef* m) {
    if (!CheckObject(j, path, {"E", "G", "nu", "preset"})) return false;
    if (j.contains("preset")) {
      if (j.size() != 1) {
        return FailValue(Key(path, "preset"), "cannot be combined with \"E\", \"G\" or \"nu\"", j);
      }
      int preset = 0;
      if (!ReadChoice(j["preset"], Key(path, "preset"), {"stainless", "niti"}, &preset)) {
        return false;
      }
      *m = preset == 0 ? StainlessSteelMaterial() : NiTiMaterial();
      return true;
    }
    if (!Require(j, path, "E", " (or \"preset\")")) return false;
    if (j.contains("G") && j.contains("nu")) {
      return FailValue(path, "must give \"G\" or \"nu\", not both", j);
    }
    if (!j.contains("G") && !j.contains("nu")) {
      return Fail(Quoted(Key(path, "G")) + " or " + Quoted(Key(path, "nu")) + " is required with " +
                  Quoted(Key(path, "E")));
    }
    *m = MaterialDef();
    if (!ReadNumber(j["E"], Key(path, "E"), kPositive, &m->youngs_modulus_pa)) return false;
    if (j.contains("G")) return ReadNumber(j["G"], Key(path, "G"), kPositive, &m->shear_modulus_pa);
    return ReadNumber(j["nu"], Key(path, "nu"), Range{-1.0, 0.5, true, true}, &m->poisson_ratio);
  }

  bool ReadLoad(const Json& j, const std::string& path, int elements, LoadDef* l) {
    if (!CheckObject(j, path, {"at", "force", "moment", "distributed"})) return false;
    if (j.contains("distributed")) {
      if (j.size() != 1) {
        return FailValue(Key(path, "distributed"),
                         "cannot be combined with \"at\", \"force\" or \"moment\"", j);
      }
      l->kind = LoadDef::Kind::kDistributed;
      return ReadVec3(j["distributed"], Key(path, "distributed"), &l->force_per_length);
    }
    if (!Require(j, path, "at", " (\"tip\", a node index or an arc-length fraction)")) {
      return false;
    }
    if (!j.contains("force") && !j.contains("moment")) {
      return FailValue(path, "needs \"force\" or \"moment\"", j);
    }
    const Json& at = j["at"];
    const std::string ap = Key(path, "at");
    if (at.is_string() && at.get<std::string>() == "tip") {
      l->kind = LoadDef::Kind::kNode;
      l->node = elements;
    } else if (at.is_number_integer()) {
      l->kind = LoadDef::Kind::kNode;
      const bool in_range = at.is_number_unsigned()
                                ? at.get<std::uint64_t>() <= static_cast<std::uint64_t>(elements)
                                : at.get<std::int64_t>() >= 1 && at.get<std::int64_t>() <= elements;
      if (!in_range || at.get<std::int64_t>() < 1) {
        return FailValue(ap,
                         "must be a node index in 1.." + std::to_string(elements) +
                             " (an integer; node 0 is the clamp)",
                         at);
      }
      l->node = at.get<int>();
    } else if (at.is_number_float()) {
      l->kind = LoadDef::Kind::kPoint;
      const double f = at.get<double>();
      if (!std::isfinite(f) || f < 0.0 || f > 1.0) {
        return FailValue(
            ap, "must be an arc-length fraction in [0, 1] (a number with a fraction part)", at);
      }
      l->arc_fraction = f;
    } else {
      return FailValue(ap,
                       "must be \"tip\", a node index (integer) or an arc-length fraction in "
                       "[0, 1] (number with a fraction part)",
                       at);
    }
    if (j.contains("force") && !ReadVec3(j["force"], Key(path, "force"), &l->force_n)) {
      return false;
    }
    if (j.contains("moment") && !ReadVec3(j["moment"], Key(path, "moment"), &l->moment_nm)) {
      return false;
    }
    return true;
  }

  bool ReadHandle(const Json& j, const std::string& path, Pose* pose) {
    if (!CheckObject(j, path, {"position", "rotation"})) return false;
    if (j.contains("position") &&
        !ReadVec3(j["position"], Key(path, "position"), &pose->position_m)) {
      return false;
    }
    if (j.contains("rotation")) {
      const std::string rp = Key(path, "rotation");
      const Json& q = j["rotation"];
      const std::string rule = "must be a unit quaternion [w, x, y, z] (norm within 1e-6 of 1)";
      if (!q.is_array() || q.size() != 4) return FailValue(rp, rule, q);
      double c[4];
      for (size_t i = 0; i < 4; ++i) {
        if (!ReadNumber(q[i], Index(rp, i), kAnyFinite, &c[i])) return false;
      }
      Eigen::Quaterniond quat(c[0], c[1], c[2], c[3]);
      if (!(std::abs(quat.norm() - 1.0) <= kUnitQuaternionTolerance)) return FailValue(rp, rule, q);
      pose->rotation = quat.normalized().toRotationMatrix();
    }
    return true;
  }

  bool ReadRoot(const Json& j, RodProblem* p) {
    if (!j.is_object()) {
      return Fail("the config must be a JSON object {...} (got " + Shown(j) + ")");
    }
    if (!CheckObject(j, "",
                     {"description", "units", "shape", "section", "material", "elements", "model",
                      "torsion", "solver", "loads", "load_steps", "tangent_reuse", "max_iterations",
                      "max_bisections", "tolerance", "handle"})) {
      return false;
    }
    for (const char* k : {"shape", "section", "material"}) {
      if (!Require(j, "", k)) return false;
    }
    // Annotations for the reader (they change no number).
    if (j.contains("description")) {
      if (!j["description"].is_string()) {
        return FailValue("description", "must be a string", j["description"]);
      }
      p->description = j["description"].get<std::string>();
    }
    int units = 0;
    if (j.contains("units") && !ReadChoice(j["units"], "units", {"si", "consistent"}, &units)) {
      return false;
    }
    p->si_units = units == 0;
    // The rod.
    if (!ReadShape(j["shape"], "shape", &p->rod.shape)) return false;
    if (!ReadSection(j["section"], "section", &p->rod.section)) return false;
    if (!ReadMaterial(j["material"], "material", &p->rod.material)) return false;
    if (j.contains("elements") &&
        !ReadInt(j["elements"], "elements", 1, kMaxRodElements, &p->rod.elements)) {
      return false;
    }
    // Model and solver choices.
    if (j.contains("model")) {
      int model = 0;
      if (!ReadChoice(j["model"], "model", {"linear", "corotational"}, &model)) return false;
      p->model = model == 0 ? RodModelKind::kLinear : RodModelKind::kCorotational;
    }
    if (j.contains("torsion")) {
      const Json& t = j["torsion"];
      if (t.is_boolean()) {
        p->rod.torsion = t.get<bool>() ? TorsionMode::kOn : TorsionMode::kOff;
      } else if (t.is_string() && t.get<std::string>() == "auto") {
        p->rod.torsion = TorsionMode::kAuto;
      } else {
        return FailValue("torsion", "must be true, false or \"auto\"", t);
      }
      if (p->rod.torsion == TorsionMode::kOff && p->model == RodModelKind::kCorotational) {
        return Fail(
            "\"torsion\" must not be false with \"model\": \"corotational\" (large rotations "
            "couple bending and torsion) (got false)");
      }
    }
    if (j.contains("solver")) {
      int solver = 0;
      if (!ReadChoice(j["solver"], "solver", {"block_cholesky", "band_lu", "dense_lu"}, &solver)) {
        return false;
      }
      p->solver = solver == 0   ? LinearSolverKind::kBlockCholesky
                  : solver == 1 ? LinearSolverKind::kBandLU
                                : LinearSolverKind::kDenseLU;
    }
    CorotationalOptions& co = p->corotational;
    if (j.contains("load_steps") &&
        !ReadInt(j["load_steps"], "load_steps", 1, 100000, &co.load_steps)) {
      return false;
    }
    if (j.contains("tangent_reuse") &&
        !ReadInt(j["tangent_reuse"], "tangent_reuse", 1, 10000, &co.tangent_reuse)) {
      return false;
    }
    if (j.contains("max_iterations") &&
        !ReadInt(j["max_iterations"], "max_iterations", 1, 100000, &co.max_iterations)) {
      return false;
    }
    if (j.contains("max_bisections") &&
        !ReadInt(j["max_bisections"], "max_bisections", 0, 60, &co.max_bisections)) {
      return false;
    }
    if (j.contains("tolerance") &&
        !ReadNumber(j["tolerance"], "tolerance", Range{0.0, 1e-3, true, true}, &co.tolerance)) {
      return false;
    }
    // Pose and loads ("tip" needs the element count).
    if (j.contains("handle") && !ReadHandle(j["handle"], "handle", &p->handle)) return false;
    if (j.contains("loads")) {
      const Json& loads = j["loads"];
      if (!loads.is_array()) return FailValue("loads", "must be an array of loads", loads);
      p->loads.assign(loads.size(), LoadDef());
      for (size_t k = 0; k < loads.size(); ++k) {
        if (!ReadLoad(loads[k], Index("loads", k), p->rod.elements, &p->loads[k])) return false;
      }
    }
    return true;
  }

 private:
  std::string source_;
  std::string error_;
};

// "line L, column C" of the 1-based byte offset nlohmann reports (the last byte it read).
std::string LineColumn(const std::string& text, size_t byte) {
  const size_t end = std::min(byte > 0 ? byte - 1 : 0, text.size());
  size_t line = 1;
  size_t line_start = 0;
  for (size_t i = 0; i < end; ++i) {
    if (text[i] == '\n') {
      ++line;
      line_start = i + 1;
    }
  }
  return "line " + std::to_string(line) + ", column " + std::to_string(end - line_start + 1);
}

// nlohmann's description without its "[json.exception...] parse error at ...: " prefix, on one
// line.
std::string ParseErrorReason(const std::string& what) {
  std::string reason = what;
  const size_t bracket = what.find("] ");
  const size_t colon = what.find(": ", bracket == std::string::npos ? 0 : bracket);
  if (colon != std::string::npos) reason = what.substr(colon + 2);
  for (char& c : reason) {
    if (c == '\n' || c == '\r') c = ' ';
  }
  return reason;
}

}  // namespace

Status ParseRodConfig(const std::string& text, const std::string& source, RodProblem* out) {
  // 1. Syntax, with duplicate keys recorded; first the nesting (json_nesting.h).
  if (const long long at = JsonNestingExceeded(text); at >= 0) {
    return Status::Error(source + ": invalid JSON at " + LineColumn(text, at + 1) +
                         ": the config " + JsonNestingRule());
  }
  KeyPathTracker tracker;
  Json root;
  try {
    root = Json::parse(text, std::ref(tracker), /*allow_exceptions=*/true,
                       /*ignore_comments=*/false);
  } catch (const Json::parse_error& e) {
    return Status::Error(source + ": invalid JSON at " + LineColumn(text, e.byte) + ": " +
                         ParseErrorReason(e.what()));
  } catch (const Json::out_of_range& e) {
    // A number beyond the double range (1e999): nlohmann stops with "number overflow parsing
    // '1e999'"; the tracker knows which field it was.
    const std::string what = e.what();
    const size_t open = what.find('\'');
    const size_t close = what.rfind('\'');
    const std::string token =
        open != std::string::npos && close > open ? what.substr(open + 1, close - open - 1) : "";
    if (e.id == 406 && !token.empty()) {
      const std::string field = tracker.Path().empty() ? "the config" : Quoted(tracker.Path());
      return Status::Error(source + ": " + field + " must be a finite number (got " + token +
                           ", which overflows a double)");
    }
    return Status::Error(source + ": invalid JSON: " + ParseErrorReason(what));
  } catch (const std::exception& e) {
    return Status::Error(source + ": invalid JSON: " + ParseErrorReason(e.what()));
  }
  if (!tracker.duplicate().empty()) {
    return Status::Error(source + ": duplicate key " + Quoted(tracker.duplicate()));
  }
  // 2. Every key and value.
  RodProblem problem;
  Checker checker(source);
  try {
    if (!checker.ReadRoot(root, &problem)) return Status::Error(checker.error());
  } catch (const std::exception& e) {
    return Status::Error(source + ": " + e.what());
  }
  *out = std::move(problem);
  return Status::Ok();
}

}  // namespace pliant::core
