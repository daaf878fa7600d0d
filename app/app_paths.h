#pragma once
/// \file app_paths.h
/// Where the running program and its shipped assets are.

#include <filesystem>
#include <string>

namespace pliant::app {

/// Directory of the running executable (from /proc/self/exe); empty if it cannot be read.
std::filesystem::path ExecutableDir();

/// The assets directory: the source tree's assets/ (PLIANT_SOURCE_ASSET_DIR, set at build time) if
/// it exists, else ../../assets relative to the executable (build/bin -> assets). Empty if neither.
std::filesystem::path AssetDir();

/// A file named the way the command line and the UI scripts name them: "@FOLDER/NAME" (a shipped
/// one in AssetDir()/FOLDER), an existing path as given, or a bare NAME or NAME.json shipped in
/// AssetDir()/FOLDER. Anything else is returned as given, for the parser to name the missing file.
std::string ResolveAsset(const std::string& reference, const char* folder);

/// True when `path` holds a scenario (a JSON object naming a "scene"), not a scene; its scene
/// reference goes to `*scene` (may be null). Read as a user file (core::ReadUserFile: no FIFO,
/// device or directory) and within the nesting limit; anything unreadable is "not a scenario",
/// and the scene parse that follows names why.
bool IsScenarioFile(const std::string& path, std::string* scene = nullptr);

/// AssetDir()/scripts/NAME-good.json: the good script of the scenario NAME (it may not exist).
std::filesystem::path GoodScriptPath(const std::string& scenario_name);

}  // namespace pliant::app
