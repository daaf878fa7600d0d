#pragma once
/// \file number_text.h
/// Number text for the command line's reports, independent of the C locale (std::to_chars):
/// the UI may set a German or French locale for its strings, never for numbers.

#include <charconv>
#include <cmath>
#include <string>
#include <system_error>

namespace pliant::app {

/// `digits` significant digits, shortest form ("0.0123", "1.5e-07"); "nan", "inf", "-inf".
inline std::string Significant(double v, int digits) {
  if (!std::isfinite(v)) return std::isnan(v) ? "nan" : (v > 0 ? "inf" : "-inf");
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof(buf), v, std::chars_format::general, digits);
  return std::string(buf, r.ptr);
}

/// Fixed point with `decimals` decimals ("12.30"); "-" when not finite; -0 prints as 0.
inline std::string Fixed(double v, int decimals) {
  if (!std::isfinite(v)) return "-";
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof(buf), v + 0.0, std::chars_format::fixed, decimals);
  return r.ec == std::errc() ? std::string(buf, r.ptr) : std::string("?");
}

}  // namespace pliant::app
