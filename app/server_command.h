#pragma once
/// \file server_command.h
/// `pliant server init|status|add-user|assign` and `pliant sync`: the classroom server (issue 16).

#include <string>
#include <vector>

namespace pliant::app {

int RunServerCommand(const std::vector<std::string>& args);
int RunSyncCommand(const std::vector<std::string>& args);

}  // namespace pliant::app
