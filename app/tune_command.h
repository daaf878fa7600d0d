#pragma once
/// \file tune_command.h
/// `pliant tune SCENE [--stylus S] [--json] [--plot F.png] [--write]`: the scene's converged
/// reference, every option (model x elements x collide_every x refactor_every x
/// newton_iterations) measured against it (tick cost, force error, the physical bound), the
/// Pareto front, the cheapest option meeting the scene's accuracy target, and with --write that
/// option stored in the scene file (app/tune.h has the method).

#include <string>
#include <vector>

namespace pliant::app {

/// Runs the subcommand with the arguments after "tune"; returns the exit code.
int RunTuneCommand(const std::vector<std::string>& args);

}  // namespace pliant::app
