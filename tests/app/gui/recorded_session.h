#pragma once
// A real recorded session for the replay and video tests: the shipped cavity_exploration scenario
// run with its good script (virtual time) through curriculum::RunSession into a temporary
// database, once per test process; and the process's one GL window.
#include <GLFW/glfw3.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "pliant/curriculum/database.h"
#include "pliant/curriculum/scenario.h"
#include "pliant/curriculum/session_run.h"
#include "pliant/haptics/scene_run.h"
#include "pliant/haptics/stylus_script.h"

namespace pliant::app::gui::testing {

struct RecordedSession {
  std::filesystem::path dir;       ///< the test's temporary folder (removed at exit).
  std::string db_path;
  std::int64_t session_id = 0;
  std::string error;               ///< non-empty: making the session failed.
  ~RecordedSession() {
    std::error_code ec;
    if (!dir.empty()) std::filesystem::remove_all(dir, ec);
  }
};

/// The process's recorded session (made at the first call).
inline const RecordedSession& Recorded() {
  static RecordedSession r = [] {
    RecordedSession out;
    namespace fs = std::filesystem;
    out.dir = fs::temp_directory_path() / ("pliant_replay_test_" + std::to_string(::getpid()));
    std::error_code ec;
    fs::remove_all(out.dir, ec);
    fs::create_directories(out.dir, ec);
    out.db_path = (out.dir / "sessions.db").string();
    const std::string name = "cavity_exploration";
    curriculum::ScenarioSpec spec;
    core::Status s = curriculum::ParseScenarioFile(std::string(PLIANT_ASSET_DIR) + "/scenarios/" + name + ".json", &spec);
    curriculum::LoadedScenario scenario;
    if (s.ok()) s = curriculum::LoadScenario(spec, &scenario);
    haptics::StylusScript script;
    const std::string script_path = std::string(PLIANT_ASSET_DIR) + "/scripts/" + name + "-good.json";
    if (s.ok()) s = haptics::ParseStylusScriptFile(script_path, &script);
    curriculum::SessionRunOptions options;
    options.run = haptics::DefaultRunOptions(scenario.spec.scene);
    options.run.realtime = false;
    options.db_path = out.db_path;
    options.trainee = "Replay Tester";
    options.script_path = script_path;
    options.pliant_version = "test";
    curriculum::SessionRunResult result;
    if (s.ok()) s = curriculum::RunSession(scenario, script, options, &result);
    if (!s.ok()) out.error = s.message();
    out.session_id = result.session_id;
    return out;
  }();
  return r;
}

/// One GLFW window with an OpenGL 3.3 core context for the whole test process, made current
/// (glfwInit once, never terminated: re-initialising GLFW under a loaded Xvfb failed now and then).
/// Null when there is no display.
inline GLFWwindow* SharedGlWindow(int width = 1280, int height = 800) {
  static GLFWwindow* window = [width, height]() -> GLFWwindow* {
    if (!glfwInit()) return nullptr;
    glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
    glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
    glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
    glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
    glfwWindowHint(GLFW_VISIBLE, GLFW_TRUE);
    GLFWwindow* w = glfwCreateWindow(width, height, "pliant_gui_tests", nullptr, nullptr);
    if (w != nullptr) glfwSwapInterval(0);
    return w;
  }();
  if (window != nullptr) glfwMakeContextCurrent(window);
  return window;
}

}  // namespace pliant::app::gui::testing
