#pragma once
/// \file run_command.h
/// `pliant run SCENE --stylus SCRIPT [...]`: runs a scene headless with a stylus script and prints
/// what the run measured (text, or one JSON object with --json).

#include <string>
#include <vector>

namespace pliant::app {

/// Runs the subcommand with the arguments after "run"; returns the exit code.
int RunRunCommand(const std::vector<std::string>& args);

/// `pliant` without arguments: runs the default shipped scene (marked "default", else the first
/// by name) with its demo script in virtual time and prints the report.
int RunDefaultScene();

}  // namespace pliant::app
