#include "app_paths.h"

#include <nlohmann/json.hpp>
#include <system_error>

#include "pliant/core/json_nesting.h"
#include "pliant/core/user_file.h"

namespace pliant::app {

std::filesystem::path ExecutableDir() {
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) return {};
  return exe.parent_path();
}

std::filesystem::path AssetDir() {
  std::error_code ec;
  // 1. The source tree the program was built from.
  const std::filesystem::path source(PLIANT_SOURCE_ASSET_DIR);
  if (std::filesystem::is_directory(source, ec)) return source;
  // 2. Next to the build tree: build/bin/../../assets.
  const std::filesystem::path exe_dir = ExecutableDir();
  if (!exe_dir.empty()) {
    const std::filesystem::path relative = (exe_dir / ".." / ".." / "assets").lexically_normal();
    if (std::filesystem::is_directory(relative, ec)) return relative;
  }
  return {};
}

std::string ResolveAsset(const std::string& reference, const char* folder) {
  namespace fs = std::filesystem;
  const std::string prefix = std::string("@") + folder + "/";
  if (reference.rfind(prefix, 0) == 0) return (AssetDir() / folder / reference.substr(prefix.size())).string();
  std::error_code ec;
  if (fs::exists(reference, ec)) return reference;
  if (reference.find('/') == std::string::npos) {
    const std::string file = fs::path(reference).extension() == ".json" ? reference : reference + ".json";
    const fs::path shipped = AssetDir() / folder / file;
    if (fs::exists(shipped, ec)) return shipped.string();
  }
  return reference;
}

std::filesystem::path GoodScriptPath(const std::string& scenario_name) {
  return AssetDir() / "scripts" / (scenario_name + "-good.json");
}

bool IsScenarioFile(const std::string& path, std::string* scene) {
  std::string text;
  if (!core::ReadUserFile(path, "file", core::kMaxUserJsonBytes, &text).ok() ||
      core::JsonNestingExceeded(text) >= 0) {
    return false;
  }
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (!(j.is_object() && j.contains("scene") && j["scene"].is_string())) return false;
  if (scene != nullptr) *scene = j["scene"].get<std::string>();
  return true;
}

}  // namespace pliant::app
