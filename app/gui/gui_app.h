#pragma once
/// \file gui_app.h
/// The training app: a GLFW window with an OpenGL 3.3 core context and Dear ImGui, the three
/// screens (trainee, instructor, review) as tabs, a status bar with the servo's rate, jitter and
/// safety state, and the language menu. `pliant` with no arguments opens it on the default trainee
/// database with the shipped scenarios; `pliant --screenshot DIR` runs it under a UI script.
#include <string>
#include <vector>

namespace pliant::app::gui {

struct GuiOptions {
  std::string db_path;          ///< empty: curriculum::Database::DefaultPath().
  std::string screenshot_dir;   ///< non-empty: run the UI script, capture into this folder, exit.
  std::string script_path;      ///< UI script (empty: the built-in one).
  int frames = 3;               ///< frames drawn before each capture, >= 1.
  int width = 1280;             ///< window size (pixels).
  int height = 800;
  std::string language;         ///< empty: from the environment (LANGUAGE / LANG), else "en".
  std::string locale_dir;       ///< empty: the build's locale folder.
  bool vsync = true;
  std::string server_url;       ///< the classroom server (empty: the classroom config's, if any).
};

/// True when a display is there to open a window on (DISPLAY or WAYLAND_DISPLAY set).
bool DisplayAvailable();

/// Runs the app until its window closes (or the UI script ends). Returns the process exit code;
/// errors (no display, no GL 3.3, bad database) are printed as one line on stderr.
int RunGui(const GuiOptions& options);

/// `pliant gui [--db F] [--lang L] [--size WxH]` and `pliant --screenshot DIR [--frames N]
/// [--script FILE] [--db F] [--lang L]`: parses the flags (errors name the flag and the rule).
int RunGuiCommand(const std::vector<std::string>& args, bool screenshot_mode);

}  // namespace pliant::app::gui
