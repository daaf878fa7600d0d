#pragma once
/// \file json_fields.h
/// The small pieces every JSON input parser of Pliant uses to name what is wrong (scene files in
/// haptics/src/scene.cpp, scenario files in curriculum/src/scenario.cpp): a field's JSON pointer
/// and its name in messages, numeric ranges with the text of their rule, locale-independent
/// number text, the duplicate-key check nlohmann::json does not make, and the checks every
/// parser makes (JsonChecker). Header-only and
/// internal: it needs nlohmann::json, which the including target links (haptics and curriculum
/// do, privately). The rod config parser in core keeps its own (core cannot include haptics).

#include <charconv>
#include <cmath>
#include <Eigen/Core>
#include <cstddef>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <initializer_list>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <vector>

#include "pliant/core/user_file.h"
#include "pliant/haptics/json_source_map.h"

namespace pliant::haptics::internal {

inline constexpr double kInf = std::numeric_limits<double>::infinity();
/// Longest value text quoted in a message; longer values end in "...".
inline constexpr std::size_t kMaxShownValueChars = 60;

/// The whole regular file at `path` into `out` (core::ReadUserFile: no FIFO, device or directory,
/// at most kMaxUserJsonBytes); false when it cannot be read. Where the reason matters, call
/// core::ReadUserFile for its message.
inline bool ReadFile(const std::string& path, std::string* out) {
  return core::ReadUserFile(path, "file", core::kMaxUserJsonBytes, out).ok();
}

/// The reason of an nlohmann::json parse error without its "[json.exception...] " prefix and
/// position (the caller names the line), on one line.
inline std::string ParseErrorReason(const std::string& what) {
  std::string reason = what;
  const size_t bracket = what.find("] ");
  const size_t colon = what.find(": ", bracket == std::string::npos ? 0 : bracket);
  if (colon != std::string::npos) reason = what.substr(colon + 2);
  for (char& c : reason) {
    if (c == '\n' || c == '\r') c = ' ';
  }
  return reason;
}

/// Shortest round-trip text of `v` (std::to_chars: locale-independent); "nan", "inf", "-inf".
inline std::string Num(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, res.ptr);
}

/// A value as the file wrote it, shortened to kMaxShownValueChars.
inline std::string Shown(const nlohmann::json& j) {
  std::string s = j.dump();
  if (s.size() > kMaxShownValueChars) s = s.substr(0, kMaxShownValueChars - 3) + "...";
  return s;
}

/// A field: its JSON pointer (for the line) and its name in messages (`objects[0].contact`).
struct Field {
  std::string pointer;
  std::string name;
  Field Key(const std::string& key) const {
    return {pointer + "/" + EscapePointerToken(key), name.empty() ? key : name + "." + key};
  }
  Field At(std::size_t i) const {
    return {pointer + "/" + std::to_string(i), name + "[" + std::to_string(i) + "]"};
  }
};

/// A closed, open or half-open interval with the text of its rule (" > 0", " in [1, 5]").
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
inline constexpr Range kPositive{0.0, kInf, true, true};
inline constexpr Range kNonNegative{0.0, kInf, false, true};
inline constexpr Range kNegative{-kInf, 0.0, true, true};
inline constexpr Range kAnyFinite{-kInf, kInf, true, true};

/// Parser callback of nlohmann::json::parse that records the first duplicate key of any object
/// (nlohmann keeps the last one silently).
class DuplicateKeyTracker {
 public:
  bool operator()(int /*depth*/, nlohmann::json::parse_event_t event, const nlohmann::json& parsed) {
    using Event = nlohmann::json::parse_event_t;
    switch (event) {
      case Event::object_start:
        frames_.push_back(Frame{false, 0, "", {}});
        break;
      case Event::array_start:
        frames_.push_back(Frame{true, 0, "", {}});
        break;
      case Event::key: {
        Frame& top = frames_.back();
        top.key = parsed.get<std::string>();
        if (!top.keys.insert(top.key).second && !found_) {
          found_ = true;
          duplicate_ = Path();
        }
        break;
      }
      case Event::value:
        Advance();
        break;
      case Event::object_end:
      case Event::array_end:
        if (!frames_.empty()) frames_.pop_back();
        Advance();
        break;
    }
    return true;
  }
  bool found() const { return found_; }
  /// The first duplicated key's field.
  const Field& duplicate() const { return duplicate_; }

 private:
  struct Frame {
    bool is_array;
    std::size_t index;
    std::string key;
    std::set<std::string> keys;
  };
  void Advance() {
    if (!frames_.empty() && frames_.back().is_array) ++frames_.back().index;
  }
  Field Path() const {
    Field f;
    for (const Frame& fr : frames_) f = fr.is_array ? f.At(fr.index) : f.Key(fr.key);
    return f;
  }
  std::vector<Frame> frames_;
  bool found_ = false;
  Field duplicate_;
};

inline std::string Quoted(const std::string& s) { return "\"" + s + "\""; }

/// "\"a\", \"b\", \"c\"".
inline std::string ChoiceList(std::initializer_list<const char*> choices) {
  std::string list;
  for (const char* c : choices) list += std::string(list.empty() ? "" : ", ") + Quoted(c);
  return list;
}

/// The checks every parser makes, each failing with the first error kept as
/// `SOURCE:LINE: field rule (got value)`; a parser's own checker derives from it.
class JsonChecker {
 public:
  JsonChecker(const std::string& source, const JsonSourceMap& map) : source_(source), map_(map) {}
  /// The first error ("" while none).
  const std::string& error() const { return error_; }

  bool FailAt(const std::string& pointer, const std::string& text) {
    if (error_.empty()) error_ = Where(source_, map_, pointer) + text;
    return false;
  }

  bool Fail(const Field& f, const std::string& rule, const nlohmann::json& got) {
    return FailAt(f.pointer, f.name + " " + rule + " (got " + Shown(got) + ")");
  }

  bool FailText(const Field& f, const std::string& text) {
    return FailAt(f.pointer, f.name + " " + text);
  }

  // `j` must be an object holding only `allowed` keys.
  bool CheckObject(const nlohmann::json& j, const Field& f, std::initializer_list<const char*> allowed) {
    if (!j.is_object()) return Fail(f, "must be an object", j);
    for (auto it = j.begin(); it != j.end(); ++it) {
      bool known = false;
      for (const char* a : allowed) known = known || it.key() == a;
      if (!known) {
        const Field k = f.Key(it.key());
        return FailAt(k.pointer, "unknown key " + k.name + " (expected one of: " +
                                     ChoiceList(allowed) + ")");
      }
    }
    return true;
  }

  bool Require(const nlohmann::json& obj, const Field& f, const char* key) {
    if (obj.contains(key)) return true;
    return FailAt(f.pointer, f.Key(key).name + " is required");
  }

  bool ReadNumber(const nlohmann::json& j, const Field& f, const Range& range, double* out) {
    const std::string rule = "must be a finite number" + range.Rule();
    if (!j.is_number()) return Fail(f, rule, j);
    const double v = j.get<double>();
    if (!std::isfinite(v) || !range.Contains(v)) return Fail(f, rule, j);
    *out = v;
    return true;
  }

  bool ReadString(const nlohmann::json& j, const Field& f, std::string* out) {
    if (!j.is_string()) return Fail(f, "must be a string", j);
    *out = j.get<std::string>();
    return true;
  }

  bool ReadVec3(const nlohmann::json& j, const Field& f, Eigen::Vector3d* out) {
    if (!j.is_array() || j.size() != 3) return Fail(f, "must be an array of 3 numbers", j);
    for (size_t i = 0; i < 3; ++i) {
      if (!ReadNumber(j[i], f.At(i), kAnyFinite, &(*out)[static_cast<Eigen::Index>(i)])) {
        return false;
      }
    }
    return true;
  }

  bool ReadChoice(const nlohmann::json& j, const Field& f, std::initializer_list<const char*> choices,
                  int* index) {
    int k = 0;
    for (const char* c : choices) {
      if (j.is_string() && j.get<std::string>() == c) {
        *index = k;
        return true;
      }
      ++k;
    }
    return Fail(f, "must be one of " + ChoiceList(choices), j);
  }

 protected:
  std::string source_;
  const JsonSourceMap& map_;
  std::string error_;
};

}  // namespace pliant::haptics::internal
