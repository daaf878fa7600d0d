#pragma once
/// \file ui_script.h
/// The UI script that drives the app for `pliant --screenshot DIR [--frames N] [--script FILE]`
/// (tests under Xvfb). A JSON file:
///
///     {"schema": 1, "steps": [
///       {"screen": "trainee"},                                  // switch screens
///       {"action": "select_trainee", "args": {"name": "Ada"}},  // Screen::Act on the active screen
///       {"wait": "idle", "timeout_s": 60},                      // until the screen is not Busy()
///       {"wait": "fact", "key": "force_n", "above": 0.2},       // until a number in the frame's
///                                                               // facts passes a bound
///       {"frames": 3},                                          // draw frames
///       {"language": "de"},                                     // switch the UI language
///       {"capture": "trainee_run"},                             // DIR/NN-trainee_run.png + .json
///       {"capture": "early", "frames": 1}                       // after 1 frame, not --frames
///     ]}
///
/// A fact's key is looked up in the screen's facts (Screen::Annotate) first, then in the app's;
/// a key with '/' is a JSON pointer into the capture JSON ("screen_facts/tip_deflection_m").
/// A boolean counts as 0 / 1. Every step may carry a "comment" string. Wall-time limits
/// (timeout_s, default 60 s) apply to both waits; a timeout is a failed step (exit code 3).
///
/// Without --script the built-in script visits every screen and captures each. Every capture
/// also draws `--frames` frames first (default 3), so ImGui's layout has settled. Errors name the
/// file, the step (index and line) and the rule; a failed step ends the app with exit code 2
/// (bad script) or 3 (the action failed), after writing what it captured so far.
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "pliant/core/status.h"

namespace pliant::app::gui {

struct AppContext;

struct UiStep {
  enum class Kind { kScreen, kAction, kWait, kFrames, kLanguage, kCapture };
  Kind kind = Kind::kFrames;
  std::string name;           ///< screen id, action name, language code or capture name.
  nlohmann::json args;        ///< kAction: its arguments.
  int count = 1;              ///< kFrames: how many; kCapture: frames drawn first (0: --frames).
  double timeout_s = 60.0;    ///< kWait: wall-time limit.
  int line = 0;               ///< line in the script file (errors).
};

struct UiScript {
  std::string source;         ///< file path, or "(built-in)".
  std::vector<UiStep> steps;
};

/// Reads and validates a UI script; unknown keys and kinds are errors naming file:line.
core::Status ParseUiScriptFile(const std::string& path, UiScript* out);
core::Status ParseUiScriptText(const std::string& text, const std::string& source, UiScript* out);
/// The script used without --script: each screen in turn, captured.
UiScript DefaultUiScript();

/// Steps a script, one call per frame (between ImGui::NewFrame and rendering the screen).
class UiScriptRunner {
 public:
  UiScriptRunner(UiScript script, std::string out_dir, int frames_per_capture);
  /// Called at the start of a frame: performs the steps that are due (screen switches, actions,
  /// language changes) through the app's callbacks. Returns false when the script failed
  /// (error() says why) or ended.
  struct Hooks {
    /// Switches the active screen; error for an unknown id.
    std::function<core::Status(const std::string& id)> set_screen;
    /// Runs an action on the active screen.
    std::function<core::Status(const std::string& action, const nlohmann::json& args)> act;
    /// True while the active screen is busy.
    std::function<bool()> busy;
    /// Switches the language (fonts are rebuilt by the app when needed).
    std::function<core::Status(const std::string& code)> set_language;
  };
  bool BeginFrame(AppContext& ctx, const Hooks& hooks);
  /// Called after the frame was rendered to the default framebuffer (before swapping): writes a
  /// capture that is due (PNG of the framebuffer, JSON of the annotations). `annotations` holds
  /// the app's and the screen's facts (capture.h).
  void EndFrame(AppContext& ctx, const nlohmann::json& annotations, int fb_width, int fb_height);
  bool done() const;
  bool failed() const;
  const std::string& error() const;
  int exit_code() const;      ///< 0 done, 2 bad script, 3 action failed.
  const std::vector<std::string>& captures() const;  ///< files written, in order.

 private:
  struct Impl;
  std::shared_ptr<Impl> impl_;
};

}  // namespace pliant::app::gui
