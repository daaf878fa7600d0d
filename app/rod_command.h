#pragma once
/// \file rod_command.h
/// `pliant rod --config FILE.json [--json]`: solve one static rod problem, and the demo solve that
/// `pliant` without arguments runs until the training app arrives.
///
/// Exit codes (exit_codes.h): 0 solved; 2 bad command line or bad config (one line on stderr naming
/// the file, the field and the rule); 3 a valid problem the solver could not solve (no
/// convergence, singular tangent, result out of range).

#include <string>
#include <vector>

namespace pliant::app {

/// Runs `pliant rod` with the arguments after "rod". Returns the exit code.
int RunRodCommand(const std::vector<std::string>& args);

}  // namespace pliant::app
