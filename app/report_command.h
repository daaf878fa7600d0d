#pragma once
/// \file report_command.h
/// `pliant report SESSION [--db FILE] --out DIR [--format md|html]`: a session's report with its
/// score breakdown, quality stamp and events, and PNG plots (force over time with the band shaded
/// and events marked; the trainee's learning curve on that scenario).

#include <string>
#include <vector>

namespace pliant::app {

/// Runs the subcommand with the arguments after "report"; returns the exit code.
int RunReportCommand(const std::vector<std::string>& args);

}  // namespace pliant::app
