#pragma once
/// \file json_print.h
/// Text of the commands' `--json` outputs.

#include <nlohmann/json.hpp>
#include <string>

namespace pliant::app {

/// `j` as JSON text (`indent` as nlohmann's dump). Text that is not UTF-8, such as a trainee's
/// name in a database another tool wrote, prints as U+FFFD instead of failing the whole output
/// with nlohmann's "invalid UTF-8 byte" (issue 14, item 8: `db sessions --json` exited 1).
inline std::string JsonText(const nlohmann::json& j, int indent = -1) {
  return j.dump(indent, ' ', false, nlohmann::json::error_handler_t::replace);
}

}  // namespace pliant::app
