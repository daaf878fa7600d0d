#pragma once
/// \file db_command.h
/// `pliant db trainees|sessions|show SESSION [--db FILE] [--json] [filters]`: reads the trainee
/// database.

#include <string>
#include <vector>

namespace pliant::app {

/// Runs the subcommand with the arguments after "db"; returns the exit code.
int RunDbCommand(const std::vector<std::string>& args);

}  // namespace pliant::app
