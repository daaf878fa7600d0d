#pragma once
/// \file json_source_map.h
/// Line numbers for messages about JSON input files (scene files, stylus scripts, scenarios). nlohmann::json
/// parses the document but keeps no positions, so a second, tolerant pass over the text records the
/// line of every value by its JSON pointer ("/objects/0/contact/stiffness"); a validation error can
/// then say `scene.json:12: objects[0].contact.stiffness must be > 0 (got -5)`.

#include <cstddef>
#include <string>
#include <unordered_map>

namespace pliant::haptics::internal {

/// Line of each value of a JSON text, by JSON pointer (RFC 6901: "/a/0/b", "~0" for '~', "~1" for '/').
class JsonSourceMap {
 public:
  /// Scans `text`. Malformed text gives a partial map (the parser reports the syntax error itself).
  static JsonSourceMap Build(const std::string& text);
  /// 1-based line of the value at `pointer`; for a missing member, the line of its nearest existing
  /// ancestor; 0 when nothing is known (empty map).
  int Line(const std::string& pointer) const;

 private:
  std::unordered_map<std::string, int> lines_;
};

/// 1-based line holding byte `offset` of `text` (for nlohmann::json::parse_error::byte, which is
/// one past the offending character).
int LineOfOffset(const std::string& text, std::size_t offset);

/// "SOURCE:LINE: " when the line is known, else "SOURCE: ".
std::string Where(const std::string& source, const JsonSourceMap& map, const std::string& pointer);

/// JSON pointer escaping of one reference token ('~' -> "~0", '/' -> "~1").
std::string EscapePointerToken(const std::string& token);

}  // namespace pliant::haptics::internal
