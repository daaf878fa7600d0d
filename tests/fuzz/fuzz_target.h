#pragma once
/// \file fuzz_target.h
/// Fuzz targets: one entry point per parser and decoder a user's file reaches (issue 14). Each
/// target is a function of the input bytes that calls the product's own entry point and checks
/// what must hold on any input: a refusal is a non-empty message naming the source, an
/// acceptance is a value that validates. A broken invariant aborts (PLIANT_FUZZ_CHECK), which
/// libFuzzer reports as a crash and the replay (`pliant_fuzz_replay`, run by ctest) as a failure.
///
/// Design note. The same target source builds two ways: with PLIANT_FUZZ=ON (clang, libFuzzer,
/// ASan and UBSan) into one `pliant_fuzz_<name>` binary per target, and always into the one
/// `pliant_fuzz_replay` binary that ctest runs over the seed and regression corpora, so a
/// regression is caught by the normal GCC build without clang. Targets register themselves by
/// name (PLIANT_FUZZ_TARGET) into a table the two mains read.

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

namespace pliant::fuzz {

using TargetFn = int (*)(const std::uint8_t* data, std::size_t size);

/// Adds a target to the table; returns true (for static registration).
bool Register(const char* name, TargetFn fn);
/// The target named `name`, or null.
TargetFn Find(const std::string& name);
/// The names of every registered target, comma-separated.
std::string Names();
/// A target calls this when the product accepted the input (parsed, loaded, decoded), so the
/// replay can tell how many seeds reach past the first refusal.
void NoteAccepted();
/// How many inputs NoteAccepted counted in this process.
long Accepted();

/// Aborts with `what` when `cond` is false: a broken invariant is a finding.
inline void Check(bool cond, const char* what, const std::string& detail) {
  if (cond) return;
  std::fprintf(stderr, "fuzz invariant broken: %s\n  %s\n", what, detail.substr(0, 2000).c_str());
  std::abort();
}

/// A scratch file of this process for targets whose entry point takes a path; `ext` is appended
/// (".pbk", ".db"). The same path for every call of one target in one process.
std::string ScratchPath(const std::string& target, const std::string& ext);
/// Writes `size` bytes to `path` (replacing it); aborts when the file cannot be written.
void WriteScratch(const std::string& path, const std::uint8_t* data, std::size_t size);

}  // namespace pliant::fuzz

#define PLIANT_FUZZ_CHECK(cond, detail) ::pliant::fuzz::Check((cond), #cond, (detail))

#define PLIANT_FUZZ_TARGET(name)                                                       \
  static int PliantFuzzTarget_##name(const std::uint8_t* data, std::size_t size);      \
  [[maybe_unused]] static const bool pliant_fuzz_registered_##name =                   \
      ::pliant::fuzz::Register(#name, &PliantFuzzTarget_##name);                       \
  static int PliantFuzzTarget_##name(const std::uint8_t* data, std::size_t size)
