#pragma once
/// \file screen.h
/// A screen of the training app (trainee, instructor, review). The app draws the active screen
/// every frame; the UI script (ui_script.h) drives the same screen through Act() with the actions
/// its buttons use, so a scripted test exercises what a user clicks.
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "pliant/core/status.h"

namespace pliant::app::gui {

struct AppContext;

class Screen {
 public:
  virtual ~Screen() = default;
  /// "trainee", "instructor" or "review" (the UI script's names).
  virtual const char* id() const = 0;
  /// The translated title shown in the app's screen tabs.
  virtual const char* title() const = 0;
  /// Called when the screen becomes the active one (and before its first Draw).
  virtual void Enter(AppContext& /*ctx*/) {}
  /// Draws the screen's ImGui windows (and the 3D view through ctx.view). Every frame while active.
  virtual void Draw(AppContext& ctx) = 0;
  /// One UI-script action on this screen, `action` with its JSON `args` (the screen documents its
  /// actions in its header). Unknown actions and bad arguments are errors naming the action, the
  /// argument and the rule. An action that takes time (a run, a bake) starts here; Busy() tells
  /// the script to wait.
  virtual core::Status Act(AppContext& ctx, const std::string& action, const nlohmann::json& args) = 0;
  /// True while something an action started is still going (the script's "wait" step waits).
  virtual bool Busy(const AppContext& /*ctx*/) const { return false; }
  /// Facts for the screenshot tests, written beside each PNG (screen-pixel rectangles of plots,
  /// projected rod nodes, the live force, ...). Keys are the screen's own; documented in its header.
  virtual void Annotate(const AppContext& /*ctx*/, nlohmann::json* /*out*/) const {}
};

std::unique_ptr<Screen> MakeTraineeScreen();
std::unique_ptr<Screen> MakeInstructorScreen();
std::unique_ptr<Screen> MakeReviewScreen();

}  // namespace pliant::app::gui
