#pragma once
/// \file replay_command.h
/// `pliant replay SESSION [--db FILE] [--verify] [--instrument PRESET] [--csv FILE] [--json]`:
/// re-simulates a recorded session from its recorded poses.

#include <string>
#include <vector>

namespace pliant::app {

/// Runs the subcommand with the arguments after "replay"; returns the exit code.
int RunReplayCommand(const std::vector<std::string>& args);

}  // namespace pliant::app
