#pragma once
/// \file cli_args.h
/// Command-line pieces the subcommands share: `--name VALUE` / `--name=VALUE` options, each given
/// at most once, and numbers read with std::from_chars (locale-independent, the whole string must
/// be the number, a double must be finite).

#include <charconv>
#include <cmath>
#include <algorithm>
#include <initializer_list>
#include <string>
#include <vector>

namespace pliant::app {

/// Reads an integer; false unless all of `s` is one that fits T.
template <typename T>
bool ParseInteger(const std::string& s, T* v) {
  const char* end = s.data() + s.size();
  const auto r = std::from_chars(s.data(), end, *v);
  return r.ec == std::errc() && r.ptr == end;
}

/// Reads a finite double; false unless all of `s` is one.
inline bool ParseFiniteDouble(const std::string& s, double* v) {
  const char* end = s.data() + s.size();
  const auto r = std::from_chars(s.data(), end, *v);
  return r.ec == std::errc() && r.ptr == end && std::isfinite(*v);
}

/// Reads the valued option at args[*i] (`--name VALUE`, advancing *i, or `--name=VALUE`) into
/// `name` and `value`. Returns an empty string, or the one-line error: an unknown option (not in
/// `valued`), a missing value, or an option already in `seen` (to which `name` is then added).
inline std::string TakeValuedOption(const std::vector<std::string>& args, std::size_t* i,
                                    std::initializer_list<const char*> valued,
                                    std::vector<std::string>* seen, std::string* name,
                                    std::string* value) {
  const std::string& arg = args[*i];
  *name = arg;
  value->clear();
  bool has_value = false;
  if (const std::size_t eq = arg.find('='); eq != std::string::npos) {
    *name = arg.substr(0, eq);
    *value = arg.substr(eq + 1);
    has_value = true;
  }
  if (std::find_if(valued.begin(), valued.end(), [&](const char* v) { return *name == v; }) ==
      valued.end()) {
    return "unknown argument \"" + arg + "\"";
  }
  if (!has_value) {
    if (*i + 1 >= args.size()) return *name + " needs a value";
    *value = args[++*i];
  }
  if (std::find(seen->begin(), seen->end(), *name) != seen->end()) return *name + " given twice";
  seen->push_back(*name);
  return "";
}

}  // namespace pliant::app
