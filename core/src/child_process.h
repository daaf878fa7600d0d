#pragma once
/// \file child_process.h
/// Running untrusted work (a third-party parser on a user's file) in a child process under limits,
/// so that its crash, endless loop or unbounded allocation becomes an error of the caller's.
///
/// Design note. The child is made with fork() and runs `work` in the same binary, so any program
/// that links core (the app, the tests, the fuzz targets) has the isolation without a helper
/// executable to find and install; the rejected alternative, posix_spawn of a helper, needs that
/// path in every test and fuzz binary. In the child: core dumps off, RLIMIT_CPU, and RLIMIT_AS at
/// the child's address space at the fork plus a budget (the child inherits the parent's mappings,
/// a GUI's GL driver among them, so an absolute limit would refuse every allocation). The parent
/// reads the child's answer through a pipe with a wall-clock deadline (poll), kills the child
/// (SIGKILL) when it passes, and always reaps it. Every 50 ms it also reads the child's resident
/// set (/proc/PID/statm) and kills it past what it inherited plus the budget. Under
/// AddressSanitizer the address-space limit is not set (ASan reserves terabytes of shadow); the
/// resident-set watch, the CPU limit and the deadline still hold. The parent's handlers of fatal
/// signals are reset in the child, so a crash there is reported by its wait status only.
///
/// fork() in a process with other threads copies only the calling thread. The child therefore
/// runs only `work` and leaves with _exit (no atexit handlers, no stdio flush of the parent's
/// buffers). `work` must not use a lock another thread of the parent may hold; glibc's malloc and
/// stdio are safe across fork, and the mesh importer uses neither threads nor global locks.

#include <cstdint>
#include <functional>
#include <string>

#include "pliant/core/status.h"

namespace pliant::core::internal {

/// Limits for one child.
struct ChildLimits {
  /// Wall-clock time the parent waits for the answer (s), > 0.
  double wall_s = 120.0;
  /// CPU time the child may use (s, rounded up to whole seconds), > 0.
  double cpu_s = 120.0;
  /// Address space the child may add to what it inherits (bytes), > 0.
  std::int64_t memory_bytes = std::int64_t{1} << 30;
  /// Largest answer the parent accepts (bytes).
  std::int64_t max_answer_bytes = std::int64_t{1} << 30;
};

/// What `work` hands back: true with `answer` filled, or false when it hit an allocation failure.
using ChildWork = std::function<bool(std::string* answer)>;

/// Runs `work` in a child process under `limits` and stores its answer in `answer`. Fails with a
/// reason in words that reads after the name of what ran ("the mesh importer ..."), without a
/// path (the caller names the file): "crashed (Segmentation fault, signal 11)", "did not finish
/// within 120 s", "used more than 120 s of CPU time", "needed more than 1.0 GiB of memory",
/// "failed without an answer (exit status 1)", or why the child could not be started. The
/// child's stdout and stderr go to /dev/null unless PLIANT_CHILD_STDERR=1 is set (for debugging
/// the importer, or reading a sanitizer's report from the child).
/// Never throws; always reaps the child.
Status RunInChildProcess(const ChildLimits& limits, const ChildWork& work, std::string* answer);

}  // namespace pliant::core::internal
