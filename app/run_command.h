#pragma once
/// \file run_command.h
/// `pliant run SCENE --stylus SCRIPT [...]`: runs a scene headless with a stylus script and prints
/// what the run measured (text, or one JSON object with --json).

#include <string>
#include <vector>

namespace pliant::app {

/// Runs the subcommand with the arguments after "run"; returns the exit code.
int RunRunCommand(const std::vector<std::string>& args);

}  // namespace pliant::app
