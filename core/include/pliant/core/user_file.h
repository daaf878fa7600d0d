#pragma once
/// \file user_file.h
/// Reading a file a user names (a rod config, scene, scenario, stylus or UI script, pose trace):
/// only a regular file, of bounded size, with a reason in words when it is not one.
///
/// Design note. `std::ifstream` of a FIFO blocks in open() until a writer appears, and reading
/// `/dev/zero` never ends (issue 14, item 6); a directory opens and then fails with
/// "basic_filebuf::underflow" (item 7). The file is therefore opened with O_NONBLOCK (which makes
/// opening a FIFO return at once and changes nothing for a regular file), checked with fstat on
/// the open descriptor (so a path swapped between a check and the open is still caught), refused
/// unless it is a regular file no larger than the caller's bound, and read to at most that bound
/// (a file still growing cannot make the read endless).

#include <cstddef>
#include <string>

#include "pliant/core/status.h"

namespace pliant::core {

/// Largest JSON file a user may give (configs, scenes, scenarios, scripts): 64 MiB, a thousand
/// times the largest shipped one.
constexpr std::size_t kMaxUserJsonBytes = std::size_t{64} << 20;

/// The whole regular file at `path` into `out`. On failure the message is
/// "PATH: cannot read the WHAT (REASON)", REASON one of: no such file; a directory, a FIFO (named
/// pipe), a device or a socket, "not a file"; larger than N MiB; or the system's error text;
/// `out` is left empty then. `what` names the kind of file for the message ("scene file").
Status ReadUserFile(const std::string& path, const std::string& what, std::size_t max_bytes,
                    std::string* out);

/// Writes `text` to `path` through a temporary file in the same folder ("PATH.tmp-PID") and a
/// rename, so that a reader sees the old file or the whole new one, never a part; on failure the
/// temporary file is removed and the message names PATH and the reason.
Status WriteUserFileAtomic(const std::string& path, const std::string& text);

}  // namespace pliant::core
