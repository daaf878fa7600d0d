#include "pliant/haptics/json_source_map.h"

#include <vector>

namespace pliant::haptics::internal {
namespace {

// A tolerant JSON scanner: walks the tokens, keeps a stack of containers (object member name or
// array index) and records the line where each value starts. Strings are skipped with their
// escapes; numbers and literals are skipped as runs of non-structural characters.
struct Scanner {
  const std::string& s;
  std::size_t i = 0;
  int line = 1;
  std::unordered_map<std::string, int>* out;

  void SkipSpace() {
    while (i < s.size()) {
      const char c = s[i];
      if (c == '\n') ++line;
      if (c == ' ' || c == '\t' || c == '\r' || c == '\n') { ++i; continue; }
      break;
    }
  }
  // Reads a string starting at s[i] == '"'; returns its raw content (escapes kept except \" and \\).
  std::string ReadString() {
    std::string v;
    ++i;
    while (i < s.size() && s[i] != '"') {
      if (s[i] == '\n') ++line;
      if (s[i] == '\\' && i + 1 < s.size()) {
        const char e = s[i + 1];
        v += (e == '"' || e == '\\' || e == '/') ? e : '\\';
        if (!(e == '"' || e == '\\' || e == '/')) v += e;
        i += 2;
        continue;
      }
      v += s[i++];
    }
    if (i < s.size()) ++i;  // closing quote
    return v;
  }
  // Parses one value at the current position, recording it under `pointer`. Returns false when
  // the text ends or is malformed.
  bool Value(const std::string& pointer, int depth) {
    SkipSpace();
    if (i >= s.size() || depth > 256) return false;
    (*out)[pointer] = line;
    const char c = s[i];
    if (c == '{') {
      ++i;
      SkipSpace();
      if (i < s.size() && s[i] == '}') { ++i; return true; }
      while (i < s.size()) {
        SkipSpace();
        if (i >= s.size() || s[i] != '"') return false;
        const std::string key = ReadString();
        SkipSpace();
        if (i >= s.size() || s[i] != ':') return false;
        ++i;
        if (!Value(pointer + "/" + EscapePointerToken(key), depth + 1)) return false;
        SkipSpace();
        if (i < s.size() && s[i] == ',') { ++i; continue; }
        if (i < s.size() && s[i] == '}') { ++i; return true; }
        return false;
      }
      return false;
    }
    if (c == '[') {
      ++i;
      SkipSpace();
      if (i < s.size() && s[i] == ']') { ++i; return true; }
      for (int index = 0; i < s.size(); ++index) {
        if (!Value(pointer + "/" + std::to_string(index), depth + 1)) return false;
        SkipSpace();
        if (i < s.size() && s[i] == ',') { ++i; continue; }
        if (i < s.size() && s[i] == ']') { ++i; return true; }
        return false;
      }
      return false;
    }
    if (c == '"') {
      ReadString();
      return true;
    }
    // number or literal
    const std::size_t start = i;
    while (i < s.size() && s[i] != ',' && s[i] != '}' && s[i] != ']' && s[i] != ' ' &&
           s[i] != '\n' && s[i] != '\t' && s[i] != '\r')
      ++i;
    return i > start;
  }
};

}  // namespace

JsonSourceMap JsonSourceMap::Build(const std::string& text) {
  JsonSourceMap map;
  Scanner scanner{text, 0, 1, &map.lines_};
  scanner.Value("", 0);
  return map;
}

int JsonSourceMap::Line(const std::string& pointer) const {
  std::string p = pointer;
  while (true) {
    const auto it = lines_.find(p);
    if (it != lines_.end()) return it->second;
    if (p.empty()) return 0;
    const std::size_t slash = p.rfind('/');
    p = slash == std::string::npos ? std::string() : p.substr(0, slash);
  }
}

int LineOfOffset(const std::string& text, std::size_t offset) {
  int line = 1;
  const std::size_t end = offset > 0 ? std::min(offset - 1, text.size()) : 0;
  for (std::size_t k = 0; k < end; ++k)
    if (text[k] == '\n') ++line;
  return line;
}

std::string Where(const std::string& source, const JsonSourceMap& map, const std::string& pointer) {
  const int line = map.Line(pointer);
  return line > 0 ? source + ":" + std::to_string(line) + ": " : source + ": ";
}

std::string EscapePointerToken(const std::string& token) {
  std::string out;
  for (const char c : token) {
    if (c == '~') out += "~0";
    else if (c == '/') out += "~1";
    else out += c;
  }
  return out;
}

}  // namespace pliant::haptics::internal
