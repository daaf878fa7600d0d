#include "pliant/haptics/stylus_script.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "pliant/core/json_nesting.h"
#include "pliant/core/user_file.h"
#include "pliant/haptics/json_source_map.h"

namespace pliant::haptics {

const char* ScriptFaultName(ScriptFault fault) {
  switch (fault) {
    case ScriptFault::kNone: return "none";
    case ScriptFault::kDeviceError: return "device_error";
    case ScriptFault::kNanPose: return "nan_pose";
    case ScriptFault::kDeadlineMiss: return "deadline_miss";
  }
  return "unknown";
}

// ---- parsing ---------------------------------------------------------------------------------------
namespace {

using nlohmann::json;

// A location in the document: the JSON pointer (for the line) and the field as the user reads it
// ("segments[2].force").
struct Field {
  std::string pointer;
  std::string name;
  Field Key(const std::string& key) const {
    return {pointer + "/" + internal::EscapePointerToken(key), name.empty() ? key : name + "." + key};
  }
  Field Index(std::size_t i) const {
    return {pointer + "/" + std::to_string(i), name + "[" + std::to_string(i) + "]"};
  }
};

std::string Got(const json& j) {
  if (j.is_number()) {
    std::ostringstream os;
    os << j.get<double>();
    return os.str();
  }
  std::string s = j.dump();
  if (s.size() > 40) s = s.substr(0, 37) + "...";
  return s;
}

std::string NumberText(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

class Parser {
 public:
  Parser(const std::string& text, const std::string& source)
      : source_(source), map_(internal::JsonSourceMap::Build(text)) {}

  core::Status Error(const Field& f, const std::string& rule, const std::string& got) const {
    std::string msg = internal::Where(source_, map_, f.pointer) + f.name + " " + rule;
    if (!got.empty()) msg += " (got " + got + ")";
    return core::Status::Error(msg);
  }
  int Line(const Field& f) const { return map_.Line(f.pointer); }

  // Every key of object `j` (at `f`) must be in `allowed`.
  core::Status Keys(const json& j, const Field& f, std::initializer_list<const char*> allowed) const {
    for (auto it = j.begin(); it != j.end(); ++it) {
      bool ok = false;
      for (const char* a : allowed) ok = ok || it.key() == a;
      if (!ok) {
        std::string list;
        for (const char* a : allowed) list += std::string(list.empty() ? "" : ", ") + a;
        return Error(f.Key(it.key()), "is not a known key (expected one of: " + list + ")", "");
      }
    }
    return core::Status::Ok();
  }

  core::Status Object(const json& j, const Field& f) const {
    if (!j.is_object()) return Error(f, "must be an object", Got(j));
    return core::Status::Ok();
  }

  // A finite number; `scale` converts file units to SI, the scaled value must be finite too.
  core::Status Number(const json& j, const Field& f, double scale, double* out) const {
    if (!j.is_number()) return Error(f, "must be a number", Got(j));
    const double raw = j.get<double>();
    if (!std::isfinite(raw)) return Error(f, "must be finite", Got(j));
    const double v = raw * scale;
    if (!std::isfinite(v)) return Error(f, "must be finite after unit scaling", Got(j));
    *out = v;
    return core::Status::Ok();
  }
  core::Status Positive(const json& j, const Field& f, double scale, double* out) const {
    if (auto s = Number(j, f, scale, out); !s.ok()) return s;
    if (!(*out > 0)) return Error(f, "must be > 0", Got(j));
    return core::Status::Ok();
  }
  core::Status NonNegative(const json& j, const Field& f, double* out) const {
    if (auto s = Number(j, f, 1.0, out); !s.ok()) return s;
    if (!(*out >= 0)) return Error(f, "must be >= 0", Got(j));
    return core::Status::Ok();
  }
  core::Status Speed(const json& j, const Field& f, double scale, double* out) const {
    if (auto s = Positive(j, f, scale, out); !s.ok()) return s;
    if (*out > kMaxScriptSpeed_m_per_s)
      return Error(f, "must be <= " + NumberText(kMaxScriptSpeed_m_per_s) + " m/s", Got(j));
    return core::Status::Ok();
  }

  // [x, y, z] in file units, scaled to metres, each coordinate within kMaxScriptLength_m.
  core::Status Position(const json& j, const Field& f, double scale, Eigen::Vector3d* out) const {
    if (!j.is_array() || j.size() != 3) return Error(f, "must be an array of 3 numbers [x, y, z]", Got(j));
    for (std::size_t i = 0; i < 3; ++i) {
      const Field fi = f.Index(i);
      if (auto s = Number(j[i], fi, scale, &(*out)[static_cast<int>(i)]); !s.ok()) return s;
      if (std::abs((*out)[static_cast<int>(i)]) > kMaxScriptLength_m)
        return Error(fi, "must be within +-" + NumberText(kMaxScriptLength_m) + " m", Got(j[i]));
    }
    return core::Status::Ok();
  }

  // A non-zero finite vector of 3 (direction) or 4 (quaternion w, x, y, z) numbers, normalised.
  core::Status UnitVector(const json& j, const Field& f, int n, double* out) const {
    const char* what = n == 3 ? "must be an array of 3 numbers [x, y, z]"
                              : "must be an array of 4 numbers [w, x, y, z]";
    if (!j.is_array() || j.size() != static_cast<std::size_t>(n)) return Error(f, what, Got(j));
    double max_abs = 0.0;
    for (int i = 0; i < n; ++i) {
      if (auto s = Number(j[static_cast<std::size_t>(i)], f.Index(static_cast<std::size_t>(i)), 1.0, &out[i]);
          !s.ok())
        return s;
      max_abs = std::max(max_abs, std::abs(out[i]));
    }
    if (!(max_abs > 0)) return Error(f, "must be non-zero", Got(j));
    // Scale by the largest component first so that 1e308 entries do not overflow the norm.
    double norm2 = 0.0;
    for (int i = 0; i < n; ++i) {
      out[i] /= max_abs;
      norm2 += out[i] * out[i];
    }
    const double norm = std::sqrt(norm2);
    for (int i = 0; i < n; ++i) out[i] /= norm;
    return core::Status::Ok();
  }
  core::Status Direction(const json& j, const Field& f, Eigen::Vector3d* out) const {
    double v[3];
    if (auto s = UnitVector(j, f, 3, v); !s.ok()) return s;
    *out = Eigen::Vector3d(v[0], v[1], v[2]);
    return core::Status::Ok();
  }
  core::Status Rotation(const json& j, const Field& f, Eigen::Quaterniond* out) const {
    double v[4];
    if (auto s = UnitVector(j, f, 4, v); !s.ok()) return s;
    *out = Eigen::Quaterniond(v[0], v[1], v[2], v[3]);
    return core::Status::Ok();
  }

  core::Status String(const json& j, const Field& f, std::string* out) const {
    if (!j.is_string()) return Error(f, "must be a string", Got(j));
    *out = j.get<std::string>();
    return core::Status::Ok();
  }

 private:
  const std::string& source_;
  internal::JsonSourceMap map_;
};

#define PLIANT_TRY(expr)              \
  do {                                \
    core::Status s_ = (expr);         \
    if (!s_.ok()) return s_;          \
  } while (false)

core::Status ParseSegment(const Parser& p, const json& j, const Field& f, double unit,
                          ScriptSegment* seg) {
  PLIANT_TRY(p.Object(j, f));
  seg->line = p.Line(f);
  if (!j.contains("type")) return p.Error(f.Key("type"), "is required (move, hold, press, slide, fault)", "");
  std::string type;
  PLIANT_TRY(p.String(j["type"], f.Key("type"), &type));
  auto require = [&](const char* key) -> core::Status {
    if (!j.contains(key)) return p.Error(f.Key(key), std::string("is required for a ") + type + " segment", "");
    return core::Status::Ok();
  };
  if (type == "move") {
    seg->type = ScriptSegmentType::kMove;
    PLIANT_TRY(p.Keys(j, f, {"type", "to", "rotation", "duration", "interpolation"}));
    PLIANT_TRY(require("to"));
    PLIANT_TRY(require("duration"));
    PLIANT_TRY(p.Position(j["to"], f.Key("to"), unit, &seg->to_m));
    if (j.contains("rotation")) {
      seg->has_rotation = true;
      PLIANT_TRY(p.Rotation(j["rotation"], f.Key("rotation"), &seg->rotation));
    }
    PLIANT_TRY(p.Positive(j["duration"], f.Key("duration"), 1.0, &seg->duration_s));
    if (j.contains("interpolation")) {
      std::string interp;
      PLIANT_TRY(p.String(j["interpolation"], f.Key("interpolation"), &interp));
      if (interp == "linear") seg->interpolation = ScriptInterpolation::kLinear;
      else if (interp == "smooth") seg->interpolation = ScriptInterpolation::kSmooth;
      else return p.Error(f.Key("interpolation"), "must be \"linear\" or \"smooth\"", Got(j["interpolation"]));
    }
  } else if (type == "hold") {
    seg->type = ScriptSegmentType::kHold;
    PLIANT_TRY(p.Keys(j, f, {"type", "duration"}));
    PLIANT_TRY(require("duration"));
    PLIANT_TRY(p.Positive(j["duration"], f.Key("duration"), 1.0, &seg->duration_s));
  } else if (type == "press") {
    seg->type = ScriptSegmentType::kPress;
    PLIANT_TRY(p.Keys(j, f, {"type", "direction", "force", "speed", "hold", "timeout"}));
    for (const char* k : {"direction", "force", "speed", "hold"}) PLIANT_TRY(require(k));
    PLIANT_TRY(p.Direction(j["direction"], f.Key("direction"), &seg->direction));
    PLIANT_TRY(p.Positive(j["force"], f.Key("force"), 1.0, &seg->force_n));
    PLIANT_TRY(p.Speed(j["speed"], f.Key("speed"), unit, &seg->speed_m_per_s));
    PLIANT_TRY(p.NonNegative(j["hold"], f.Key("hold"), &seg->hold_s));
    seg->timeout_s = 5.0;
    if (j.contains("timeout")) PLIANT_TRY(p.Positive(j["timeout"], f.Key("timeout"), 1.0, &seg->timeout_s));
  } else if (type == "slide") {
    seg->type = ScriptSegmentType::kSlide;
    PLIANT_TRY(p.Keys(j, f, {"type", "path", "speed", "force", "direction"}));
    for (const char* k : {"path", "speed", "force", "direction"}) PLIANT_TRY(require(k));
    const Field fp = f.Key("path");
    const json& path = j["path"];
    if (!path.is_array() || path.size() < 2)
      return p.Error(fp, "must be an array of >= 2 points [[x, y, z], ...]", Got(path));
    seg->path_m.resize(path.size());
    double length = 0.0;
    for (std::size_t i = 0; i < path.size(); ++i) {
      PLIANT_TRY(p.Position(path[i], fp.Index(i), unit, &seg->path_m[i]));
      if (i > 0) length += (seg->path_m[i] - seg->path_m[i - 1]).norm();
    }
    if (!(length > 0)) return p.Error(fp, "must have a non-zero length (all points coincide)", "");
    PLIANT_TRY(p.Speed(j["speed"], f.Key("speed"), unit, &seg->speed_m_per_s));
    PLIANT_TRY(p.Positive(j["force"], f.Key("force"), 1.0, &seg->force_n));
    PLIANT_TRY(p.Direction(j["direction"], f.Key("direction"), &seg->direction));
  } else if (type == "fault") {
    seg->type = ScriptSegmentType::kFault;
    PLIANT_TRY(p.Keys(j, f, {"type", "kind", "duration"}));
    PLIANT_TRY(require("kind"));
    PLIANT_TRY(require("duration"));
    std::string kind;
    PLIANT_TRY(p.String(j["kind"], f.Key("kind"), &kind));
    if (kind == "device_error") seg->fault = ScriptFault::kDeviceError;
    else if (kind == "nan_pose") seg->fault = ScriptFault::kNanPose;
    else if (kind == "deadline_miss") seg->fault = ScriptFault::kDeadlineMiss;
    else return p.Error(f.Key("kind"), "must be \"device_error\", \"nan_pose\" or \"deadline_miss\"", Got(j["kind"]));
    PLIANT_TRY(p.Positive(j["duration"], f.Key("duration"), 1.0, &seg->duration_s));
  } else {
    return p.Error(f.Key("type"), "must be one of move, hold, press, slide, fault", Got(j["type"]));
  }
  return core::Status::Ok();
}

// Upper bound of the script's duration. The actual position where a press or slide ends is not
// known before the run; `radius` bounds its distance from the nominal position (the regulator
// moves at most `speed` per second), which bounds the length of a slide's first leg.
double MaxDuration(const StylusScript& s) {
  double total = 0.0;
  Eigen::Vector3d nominal = s.start_position_m;
  double radius = 0.0;
  for (const ScriptSegment& seg : s.segments) {
    switch (seg.type) {
      case ScriptSegmentType::kMove:
        total += seg.duration_s;
        nominal = seg.to_m;
        radius = 0.0;
        break;
      case ScriptSegmentType::kHold:
      case ScriptSegmentType::kFault:
        total += seg.duration_s;
        break;
      case ScriptSegmentType::kPress:
        total += seg.timeout_s + seg.hold_s;
        radius += seg.speed_m_per_s * (seg.timeout_s + seg.hold_s);
        break;
      case ScriptSegmentType::kSlide: {
        double length = (seg.path_m.front() - nominal).norm() + radius;
        for (std::size_t i = 1; i < seg.path_m.size(); ++i) length += (seg.path_m[i] - seg.path_m[i - 1]).norm();
        const double t = length / seg.speed_m_per_s;
        total += t;
        nominal = seg.path_m.back();
        radius = seg.speed_m_per_s * t;  // the force regulator's offset
        break;
      }
    }
  }
  return total;
}

}  // namespace

core::Status ParseStylusScriptText(const std::string& text, const std::string& source, StylusScript* out) {
  json doc;
  if (const long long at = core::JsonNestingExceeded(text); at >= 0) {
    return core::Status::Error(source + ":" + std::to_string(internal::LineOfOffset(text, at + 1)) +
                               ": invalid JSON: the script " + core::JsonNestingRule());
  }
  try {
    doc = json::parse(text);
  } catch (const json::parse_error& e) {
    std::string what = e.what();
    const std::size_t colon = what.find("parse error");
    if (colon != std::string::npos) what = what.substr(colon);
    return core::Status::Error(source + ":" + std::to_string(internal::LineOfOffset(text, e.byte)) +
                               ": invalid JSON: " + what);
  } catch (const json::out_of_range& e) {
    // A number too large for a double (1e400): nlohmann names the token but not its place; find
    // the token in the text for the line.
    std::string what = e.what();
    const std::size_t q0 = what.find('\'');
    const std::size_t q1 = q0 == std::string::npos ? q0 : what.find('\'', q0 + 1);
    std::string where = source + ": ";
    if (q1 != std::string::npos) {
      const std::size_t at = text.find(what.substr(q0 + 1, q1 - q0 - 1));
      if (at != std::string::npos) where = source + ":" + std::to_string(internal::LineOfOffset(text, at + 1)) + ": ";
    }
    const std::size_t tail = what.find("] ");
    return core::Status::Error(where + "invalid JSON: " + (tail == std::string::npos ? what : what.substr(tail + 2)) +
                               " (numbers must be finite)");
  } catch (const json::exception& e) {
    return core::Status::Error(source + ": invalid JSON: " + e.what());
  }
  const Parser p(text, source);
  const Field root{"", ""};
  StylusScript s;
  s.source = source;
  if (!doc.is_object()) return p.Error({"", "script"}, "must be a JSON object", Got(doc));
  PLIANT_TRY(p.Keys(doc, root, {"schema", "description", "units", "start", "segments"}));

  // schema
  if (!doc.contains("schema")) return p.Error(root.Key("schema"), "is required (1)", "");
  const json& schema = doc["schema"];
  if (!schema.is_number_integer() || schema.get<long long>() != 1)
    return p.Error(root.Key("schema"), "must be the integer 1", Got(schema));
  if (doc.contains("description")) PLIANT_TRY(p.String(doc["description"], root.Key("description"), &s.description));

  // units
  double unit = 1.0;
  if (doc.contains("units")) {
    std::string units;
    PLIANT_TRY(p.String(doc["units"], root.Key("units"), &units));
    if (units == "mm") unit = 1e-3;
    else if (units != "m") return p.Error(root.Key("units"), "must be \"m\" or \"mm\"", Got(doc["units"]));
  }

  // start
  if (!doc.contains("start")) return p.Error(root.Key("start"), "is required ({\"position\": [x, y, z]})", "");
  const Field fs = root.Key("start");
  const json& start = doc["start"];
  PLIANT_TRY(p.Object(start, fs));
  PLIANT_TRY(p.Keys(start, fs, {"position", "rotation"}));
  if (!start.contains("position")) return p.Error(fs.Key("position"), "is required", "");
  PLIANT_TRY(p.Position(start["position"], fs.Key("position"), unit, &s.start_position_m));
  if (start.contains("rotation")) PLIANT_TRY(p.Rotation(start["rotation"], fs.Key("rotation"), &s.start_rotation));

  // segments
  if (!doc.contains("segments")) return p.Error(root.Key("segments"), "is required (a non-empty array)", "");
  const Field fseg = root.Key("segments");
  const json& segs = doc["segments"];
  if (!segs.is_array()) return p.Error(fseg, "must be an array", Got(segs));
  if (segs.empty()) return p.Error(fseg, "must not be empty", "");
  s.segments.resize(segs.size());
  for (std::size_t i = 0; i < segs.size(); ++i)
    PLIANT_TRY(ParseSegment(p, segs[i], fseg.Index(i), unit, &s.segments[i]));

  // total time
  s.max_duration_s = MaxDuration(s);
  if (!(s.max_duration_s <= kMaxScriptDuration_s))
    return p.Error(fseg, "total scripted time must be <= " + NumberText(kMaxScriptDuration_s) + " s",
                   NumberText(s.max_duration_s) + " s");
  *out = std::move(s);
  return core::Status::Ok();
}

core::Status ParseStylusScriptFile(const std::string& path, StylusScript* out) {
  std::string text;
  if (core::Status s = core::ReadUserFile(path, "script file", core::kMaxUserJsonBytes, &text);
      !s.ok()) {
    return s;
  }
  return ParseStylusScriptText(text, path, out);
}

#undef PLIANT_TRY

// ---- player ----------------------------------------------------------------------------------------
namespace {
bool Playable(const ScriptSegment& seg) {
  auto pos = [](double v) { return std::isfinite(v) && v > 0; };
  switch (seg.type) {
    case ScriptSegmentType::kMove:
      return pos(seg.duration_s) && seg.to_m.allFinite();
    case ScriptSegmentType::kHold:
    case ScriptSegmentType::kFault:
      return pos(seg.duration_s);
    case ScriptSegmentType::kPress:
      return pos(seg.force_n) && pos(seg.speed_m_per_s) && pos(seg.timeout_s) && std::isfinite(seg.hold_s) &&
             seg.hold_s >= 0 && seg.direction.allFinite();
    case ScriptSegmentType::kSlide:
      return pos(seg.force_n) && pos(seg.speed_m_per_s) && !seg.path_m.empty() && seg.direction.allFinite();
  }
  return false;
}
}  // namespace


void StylusScriptPlayer::Reset(const StylusScript& script) {
  script_ = script;
  warnings_ = ScriptWarnings();
  index_ = 0;
  now_s_ = 0.0;
  end_time_s_ = 0.0;
  pos_m_ = script_.start_position_m;
  rot_ = script_.start_rotation.normalized();
  if (!finished()) BeginSegment(0.0);
}

void StylusScriptPlayer::BeginSegment(double start_s) noexcept {
  seg_start_s_ = start_s;
  seg_from_m_ = pos_m_;
  seg_from_rot_ = rot_;
  holding_ = false;
  offset_m_ = 0.0;
  const ScriptSegment& seg = script_.segments[static_cast<std::size_t>(index_)];
  if (seg.type == ScriptSegmentType::kSlide && !seg.path_m.empty()) {
    // The base path: from the current target to path[0], then along the polyline.
    slide_first_leg_m_ = (seg.path_m.front() - pos_m_).norm();
    slide_length_m_ = slide_first_leg_m_;
    for (std::size_t i = 1; i < seg.path_m.size(); ++i) slide_length_m_ += (seg.path_m[i] - seg.path_m[i - 1]).norm();
    slide_leg_ = 0;
    slide_leg_start_m_ = 0.0;
  }
}

void StylusScriptPlayer::EndSegment(double end_s) noexcept {
  ++index_;
  end_time_s_ = end_s;
  if (!finished()) BeginSegment(end_s);
}

// Base point of a slide at arc length sigma (leg 0: start target -> path[0]; leg k: path[k-1] ->
// path[k]). The leg index only moves forward, so the lookup is O(1) amortised.
void StylusScriptPlayer::SlideBase(const ScriptSegment& seg, double sigma_m, Eigen::Vector3d* base) noexcept {
  const int legs = static_cast<int>(seg.path_m.size());  // leg 0 .. legs-1
  while (slide_leg_ < legs - 1) {
    const Eigen::Vector3d& a = slide_leg_ == 0 ? seg_from_m_ : seg.path_m[static_cast<std::size_t>(slide_leg_ - 1)];
    const double len = slide_leg_ == 0 ? slide_first_leg_m_ : (seg.path_m[static_cast<std::size_t>(slide_leg_)] - a).norm();
    if (sigma_m < slide_leg_start_m_ + len) break;
    slide_leg_start_m_ += len;
    ++slide_leg_;
  }
  const Eigen::Vector3d& a = slide_leg_ == 0 ? seg_from_m_ : seg.path_m[static_cast<std::size_t>(slide_leg_ - 1)];
  const Eigen::Vector3d& b = seg.path_m[static_cast<std::size_t>(slide_leg_)];
  const double len = (b - a).norm();
  const double u = len > 0 ? std::clamp((sigma_m - slide_leg_start_m_) / len, 0.0, 1.0) : 1.0;
  *base = a + (b - a) * u;
}

void StylusScriptPlayer::Update(double t_s, const Eigen::Vector3d& handle_force_n, core::Pose* target,
                                ScriptFault* fault_active) noexcept {
  ScriptFault fault = ScriptFault::kNone;
  const double t = std::isnan(t_s) ? now_s_ : std::max(t_s, now_s_);
  while (!finished()) {
    const ScriptSegment& seg = script_.segments[static_cast<std::size_t>(index_)];
    // A segment built in code outside the parser's rules ends at once instead of producing NaN.
    if (!Playable(seg)) {
      EndSegment(now_s_);
      continue;
    }
    // Pressing force along the segment's direction (the rod pushes the hand back); a non-finite
    // measurement counts as no force, so the regulator cannot be driven to NaN.
    double f = -handle_force_n.dot(seg.direction);
    if (!std::isfinite(f)) f = 0.0;
    if (seg.type == ScriptSegmentType::kMove || seg.type == ScriptSegmentType::kHold ||
        seg.type == ScriptSegmentType::kFault) {
      // Time-based segments: a pure function of the time since the segment started.
      const double end = seg_start_s_ + seg.duration_s;
      const bool done = !(t < end);
      if (seg.type == ScriptSegmentType::kMove) {
        double u = done ? 1.0 : std::clamp((t - seg_start_s_) / seg.duration_s, 0.0, 1.0);
        if (seg.interpolation == ScriptInterpolation::kSmooth) u = u * u * u * (10.0 + u * (-15.0 + 6.0 * u));
        pos_m_ = done ? seg.to_m : Eigen::Vector3d(seg_from_m_ + (seg.to_m - seg_from_m_) * u);
        if (seg.has_rotation) rot_ = done ? seg.rotation : seg_from_rot_.slerp(u, seg.rotation);
      }
      if (!done) {
        if (seg.type == ScriptSegmentType::kFault) fault = seg.fault;
        now_s_ = t;
        break;
      }
      now_s_ = end;
      EndSegment(end);
      continue;
    }
    const double gain = seg.speed_m_per_s / seg.force_n;
    if (seg.type == ScriptSegmentType::kPress) {
      if (!holding_) {
        // Approach at full speed until the pressing force is reached or the timeout expires.
        if (f >= seg.force_n) {
          holding_ = true;
          hold_start_s_ = now_s_;
          continue;
        }
        const double timeout_at = seg_start_s_ + seg.timeout_s;
        const double step_end = std::min(t, timeout_at);
        offset_m_ += seg.speed_m_per_s * std::max(0.0, step_end - now_s_);
        pos_m_ = seg_from_m_ + seg.direction * offset_m_;
        now_s_ = step_end;
        if (t >= timeout_at) {
          ++warnings_.press_timeouts;
          EndSegment(timeout_at);  // the hold is skipped: the force was never reached
          continue;
        }
        break;
      }
      // Hold: regulate the force (admittance law, explicit Euler over the step).
      const double end = hold_start_s_ + seg.hold_s;
      const double step_end = std::min(t, end);
      const double rate = std::clamp(gain * (seg.force_n - f), -seg.speed_m_per_s, seg.speed_m_per_s);
      offset_m_ += rate * std::max(0.0, step_end - now_s_);
      pos_m_ = seg_from_m_ + seg.direction * offset_m_;
      now_s_ = step_end;
      if (t >= end) {
        EndSegment(end);
        continue;
      }
      break;
    }
    // Slide: the base point moves along the path at `speed`, the offset regulates the force.
    const double end = seg_start_s_ + slide_length_m_ / seg.speed_m_per_s;
    const double step_end = std::min(t, end);
    const double rate = std::clamp(gain * (seg.force_n - f), -seg.speed_m_per_s, seg.speed_m_per_s);
    offset_m_ += rate * std::max(0.0, step_end - now_s_);
    Eigen::Vector3d base;
    SlideBase(seg, std::min(slide_length_m_, seg.speed_m_per_s * (step_end - seg_start_s_)), &base);
    if (!(t < end)) base = seg.path_m.back();
    pos_m_ = base + seg.direction * offset_m_;
    now_s_ = step_end;
    if (!(t < end)) {
      EndSegment(end);
      continue;
    }
    break;
  }
  if (finished()) now_s_ = t;
  if (target != nullptr) {
    target->position_m = pos_m_;
    target->rotation = rot_.toRotationMatrix();
  }
  if (fault_active != nullptr) *fault_active = fault;
}

}  // namespace pliant::haptics
