#pragma once
/// \file cli_numbers.h
/// Numbers on the command line, read with std::from_chars: locale-independent, the whole string
/// must be the number, and a double must be finite.

#include <charconv>
#include <cmath>
#include <string>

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

}  // namespace pliant::app
