#pragma once
/// \file app_context.h
/// What every screen of the training app shares: the database, the scenario catalogue, the chosen
/// trainee, the one 3D view, the language, the servo status for the status bar. Owned by the app
/// (gui_app.cpp); screens get it by reference each frame. UI thread only.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "../classroom_config.h"
#include "pliant/curriculum/database.h"
#include "pliant/curriculum/scenario.h"

namespace pliant::app::gui {

class View3D;
class Screen;

/// A scenario the app offers: shipped (assets/scenarios) or saved by an instructor.
struct ScenarioEntry {
  std::string name;      ///< file stem, the name `pliant run` takes.
  std::string path;      ///< absolute path of the .json.
  bool shipped = true;   ///< false: in the user's scenario folder (ScenarioUserDir()).
  curriculum::ScenarioSpec spec;  ///< parsed (not loaded: meshes are loaded on demand).
};

/// The servo as the status bar shows it (filled by the screen running a session, every frame).
struct ServoStatus {
  bool running = false;          ///< a session's servo loop runs.
  std::string device;            ///< "simulated", "phantom", ... (DeviceKindName: a code, shown in words).
  bool virtual_time = false;     ///< a scripted run in virtual time (the rate is the nominal one).
  double rate_hz = 0.0;          ///< measured over the last second.
  double jitter_p99_s = 0.0;     ///< |period - T| p99 over the last second (s).
  std::int64_t overruns = 0;     ///< deadline misses so far.
  bool fifo = false;             ///< SCHED_FIFO granted.
  std::string safety;            ///< "ok", "ramping" or "fault" (codes, shown in words).
  std::string safety_fault;      ///< with "fault": the SafetyEventName of the fault.
};

struct AppContext {
  std::string db_path;                              ///< the trainee database file.
  std::unique_ptr<curriculum::Database> db;         ///< the UI thread's connection.
  /// Pushes each recorded attempt to the classroom server in the background (only when the
  /// station has a classroom config; docs/DATABASE.md).
  std::unique_ptr<BackgroundPusher> pusher = std::make_unique<BackgroundPusher>();
  /// The classroom server (docs/DATABASE.md): its URL from `pliant gui --server` or the
  /// station's classroom config (empty: none configured); the signed-in account's connection and
  /// address (user and password as typed at sign-in), and its kind ("trainee", "instructor", ...).
  std::string classroom_url;
  std::unique_ptr<curriculum::ClassroomServer> classroom;
  curriculum::ServerAddress classroom_account;
  std::string classroom_kind;
  std::vector<ScenarioEntry> scenarios;             ///< the catalogue, shipped first, by name.
  std::string scenario_load_errors;                 ///< files that failed to parse (shown, not fatal).
  std::int64_t trainee_id = 0;                      ///< 0: none chosen yet.
  std::string trainee;                              ///< name of the chosen trainee.
  std::string cohort;
  View3D* view = nullptr;                           ///< the shared 3D renderer.
  std::string language = "en";                      ///< the UI language (i18n.h codes).
  ServoStatus servo;                                ///< reset to idle by the app every frame.
  std::string status;                               ///< last message for the status bar.
  bool status_is_error = false;
  bool automation = false;                          ///< a UI script drives the app (no blocking dialogs).
  std::int64_t frame = 0;                           ///< frames drawn.
  double time_s = 0.0;                              ///< wall time since start (s).
  std::string pliant_version;
  /// The screen's area between the app's tab bar and its status bar (ImGui pixels: x, y, w, h);
  /// screens lay their windows out inside it.
  float content_x = 0, content_y = 0, content_w = 0, content_h = 0;
  std::string requested_screen;                     ///< a screen asks the app to switch ("review", ...).
  std::int64_t requested_session = 0;               ///< with requested_screen "review": open its replay.

  /// Signs in to the classroom server (classroom_url) as `login`: connects (a refused password is
  /// counted on the server through the station's account), reads the account's kind, and keeps
  /// the connection in `classroom`. Errors name the server and the rule.
  core::Status SignIn(const std::string& login, const std::string& password);
  void SignOut();

  void Error(const std::string& message);
  void Info(const std::string& message);
  /// A message the app words itself: the msgid (N_) is translated when drawn, so the status bar
  /// follows a language switch; `suffix` (a number, a path) is appended as is.
  void Say(const char* msgid, const std::string& suffix = "");
  /// The status bar's text in the current language.
  std::string StatusText() const;
  const char* status_msgid = nullptr;               ///< Say()'s msgid (null after Info / Error).
  /// The catalogue entry named `name`, or null.
  const ScenarioEntry* FindScenario(const std::string& name) const {
    for (const ScenarioEntry& e : scenarios)
      if (e.name == name) return &e;
    return nullptr;
  }
};

/// Reloads ctx.scenarios from the shipped folder and the user's (ScenarioUserDir()).
void ReloadScenarios(AppContext& ctx);
/// Where instructors' scenarios (and their scenes and baked meshes) are saved: the folder
/// `scenarios` beside the database file (so $XDG_DATA_HOME/pliant/scenarios by default).
std::string ScenarioUserDir(const AppContext& ctx);

}  // namespace pliant::app::gui
