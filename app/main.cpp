// pliant: dispatch to the subcommands. Without arguments it opens the training app, or, where
// there is no display, runs the default scene headless.

#include <exception>
#include <iostream>
#include <string>
#include <vector>

#include "bake_command.h"
#include "bench_command.h"
#include "db_command.h"
#include "exit_codes.h"
#include "gui/gui_app.h"
#include "replay_command.h"
#include "report_command.h"
#include "rod_command.h"
#include "run_command.h"
#include "server_command.h"
#include "tune_command.h"

namespace {

constexpr const char* kUsage =
    "usage: pliant [--help | --version]\n"
    "       pliant <command> [options]\n"
    "\n"
    "Pliant is a haptic training simulator for flexible instruments (a rod of 3D beam elements).\n"
    "Without a command it opens the training app (trainee, instructor and review screens) on the\n"
    "trainee database; where there is no display it runs the default scene headless instead.\n"
    "\n"
    "commands:\n"
    "  gui      the training app: pliant gui [--db F] [--lang en|de|es|fr|zh_CN] [--size WxH]\n"
    "  --screenshot DIR [--frames N] [--script FILE]: run the app under a UI script, save PNGs\n"
    "  rod      solve one static rod problem: pliant rod --config FILE.json [--json]\n"
    "  bake     import, repair and bake a mesh for collision: pliant bake MESH --out FILE\n"
    "           [--units mm|cm|m|in|um] [--json]; check a baked file: pliant bake --verify FILE\n"
    "  run      run a scene headless with a stylus script: pliant run SCENE --stylus SCRIPT\n"
    "           [--device simulated|scripted|replay|phantom] [--realtime] [--trace F] [--json];\n"
    "           a scored exercise: pliant run SCENARIO --stylus SCRIPT [--trainee NAME [--db F]]\n"
    "  replay   re-simulate a recorded session: pliant replay SESSION [--verify] [--instrument P]\n"
    "  db       read the trainee database: pliant db trainees|sessions|show SESSION [--json]\n"
    "           (--server URL --user LOGIN: the classroom server's, what the account may read)\n"
    "  report   a session's report with plots: pliant report SESSION --out DIR; a cohort's:\n"
    "           pliant report --cohort C --out DIR (both also with --server URL)\n"
    "  tune     speed against accuracy against a converged reference: pliant tune SCENE\n"
    "           [--stylus S] [--max-ticks N] [--json] [--plot F.png] [--write]\n"
    "  bench    run benchmarks: pliant bench rod|contact|tick|record|sync [--json]\n"
    "  server   the classroom server (PostgreSQL): pliant server init|status|add-user|assign [URL]\n"
    "  sync     push this station's sessions to the classroom server, pull trainees and scenarios:\n"
    "           pliant sync [--server URL] [--user LOGIN]\n"
    "\n"
    "The trainee database is $XDG_DATA_HOME/pliant/pliant.db (or ~/.local/share/pliant/pliant.db)\n"
    "unless --db FILE names another. A classroom server is opt-in: --server URL, or\n"
    "$XDG_CONFIG_HOME/pliant/classroom.json (docs/DATABASE.md).\n"
    "Every command has --help. Exit codes: 0 ok, 2 bad input, 3 solve, bake or run failed,\n"
    "4 device not available.\n";

int Run(const std::vector<std::string>& args) {
  using namespace pliant::app;
  if (args.empty()) {
    // The training app where there is a display; the default scene's headless run where not.
    if (gui::DisplayAvailable()) return gui::RunGui(gui::GuiOptions());
    std::cerr << "pliant: no display (DISPLAY is not set): running the default scene headless; "
                 "the training app needs a display (or xvfb-run)\n";
    return RunDefaultScene();
  }
  const std::string& command = args[0];
  const std::vector<std::string> rest(args.begin() + 1, args.end());
  if (command == "-h" || command == "--help") {
    std::cout << kUsage;
    return kExitOk;
  }
  if (command == "--version") {
    std::cout << "pliant " << PLIANT_VERSION << "\n";
    return kExitOk;
  }
  if (command == "gui") return gui::RunGuiCommand(rest, false);
  if (command == "--screenshot") return gui::RunGuiCommand(args, true);
  if (command == "rod") return RunRodCommand(rest);
  if (command == "bake") return RunBakeCommand(rest);
  if (command == "run") return RunRunCommand(rest);
  if (command == "bench") return RunBenchCommand(rest);
  if (command == "tune") return RunTuneCommand(rest);
  if (command == "replay") return RunReplayCommand(rest);
  if (command == "db") return RunDbCommand(rest);
  if (command == "report") return RunReportCommand(rest);
  if (command == "server") return RunServerCommand(rest);
  if (command == "sync") return RunSyncCommand(rest);
  std::cerr << "pliant: unknown " << (command.rfind('-', 0) == 0 ? "option" : "command") << " \""
            << command << "\" (see pliant --help)\n";
  return kExitBadInput;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return Run(std::vector<std::string>(argv + 1, argv + argc));
  } catch (const std::exception& e) {
    std::cerr << "pliant: internal error: " << e.what() << "\n";
    return pliant::app::kExitInternal;
  }
}
