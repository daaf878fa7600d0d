#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <map>

#include "fuzz_target.h"

namespace pliant::fuzz {
namespace {

std::map<std::string, TargetFn>& Table() {
  static std::map<std::string, TargetFn> table;
  return table;
}

}  // namespace

bool Register(const char* name, TargetFn fn) {
  Table()[name] = fn;
  return true;
}

TargetFn Find(const std::string& name) {
  const auto it = Table().find(name);
  return it == Table().end() ? nullptr : it->second;
}

std::string Names() {
  std::string names;
  for (const auto& [name, fn] : Table()) names += (names.empty() ? "" : ", ") + name;
  return names;
}

namespace {
long accepted = 0;
}  // namespace

void NoteAccepted() { ++accepted; }
long Accepted() { return accepted; }

std::string ScratchPath(const std::string& target, const std::string& ext) {
  return (std::filesystem::temp_directory_path() /
          ("pliant-fuzz-" + target + "-" + std::to_string(::getpid()) + ext))
      .string();
}

void WriteScratch(const std::string& path, const std::uint8_t* data, std::size_t size) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  f.close();
  Check(static_cast<bool>(f), "the scratch file can be written", path);
}

}  // namespace pliant::fuzz
