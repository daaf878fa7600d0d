#include "classroom_config.h"

#include "exit_codes.h"
#include "pliant/core/user_file.h"

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>


namespace pliant::app {
namespace {

namespace fs = std::filesystem;

}  // namespace

core::Status ReadPasswordFile(const std::string& path, const std::string& what, std::string* out) {
  std::string text;
  if (core::Status s = core::ReadUserFile(path, "password file (" + what + ")", 4096, &text); !s.ok()) return s;
  std::string line = text.substr(0, text.find('\n'));
  if (!line.empty() && line.back() == '\r') line.pop_back();
  if (line.empty()) return core::Status::Error(path + ": the password file's first line (the password) is empty (" + what + ")");
  *out = line;
  return core::Status::Ok();
}

std::string ClassroomConfigPath() {
  if (const char* p = std::getenv("PLIANT_CLASSROOM_CONFIG"); p != nullptr && *p != '\0') return p;
  const char* xdg = std::getenv("XDG_CONFIG_HOME");
  if (xdg != nullptr && xdg[0] == '/') return (fs::path(xdg) / "pliant" / "classroom.json").string();
  const char* home = std::getenv("HOME");
  return (fs::path(home != nullptr ? home : ".") / ".config" / "pliant" / "classroom.json").string();
}

core::Status LoadClassroomConfig(ClassroomConfig* out, bool* found) {
  *out = ClassroomConfig();
  *found = false;
  const std::string path = ClassroomConfigPath();
  std::error_code ec;
  if (!fs::exists(path, ec)) return core::Status::Ok();
  std::string text;
  if (core::Status s = core::ReadUserFile(path, "classroom config", core::kMaxUserJsonBytes, &text); !s.ok()) return s;
  curriculum::ClassroomConfigFields fields;
  if (core::Status s = curriculum::ParseClassroomConfig(text, path, &fields); !s.ok()) return s;
  out->server = fields.server;
  out->user = fields.user;
  out->password_file = fields.password_file;
  out->path = path;
  *found = true;
  return core::Status::Ok();
}

core::Status ResolveServer(const std::string& server_flag, const std::string& user_flag,
                           const std::string& password_file_flag, curriculum::ServerAddress* out,
                           bool* configured) {
  *out = curriculum::ServerAddress();
  *configured = false;
  ClassroomConfig config;
  bool found = false;
  core::Status s = LoadClassroomConfig(&config, &found);
  if (!s.ok()) return s;
  out->url = !server_flag.empty() ? server_flag : config.server;
  if (out->url.empty()) return core::Status::Ok();
  *configured = true;
  out->user = user_flag;
  if (!password_file_flag.empty()) {
    return ReadPasswordFile(password_file_flag, "--password-file", &out->password);
  }
  // The config's account, unless another user was asked for.
  const bool config_account = found && (user_flag.empty() || user_flag == config.user) &&
                              (server_flag.empty() || server_flag == config.server);
  if (config_account) {
    if (out->user.empty()) out->user = config.user;
    if (!config.password_file.empty())
      return ReadPasswordFile(config.password_file, config.path + ": password_file", &out->password);
  }
  if (const char* p = std::getenv("PLIANT_PASSWORD"); p != nullptr && *p != '\0') out->password = p;
  return core::Status::Ok();
}

int ConnectExitCode(curriculum::ConnectFailure failure) {
  return failure == curriculum::ConnectFailure::kUnreachable ? kExitSolveFailed : kExitBadInput;
}

core::Status ConnectToServer(const curriculum::ServerAddress& address,
                             std::unique_ptr<curriculum::ClassroomServer>* out,
                             curriculum::ConnectFailure* failure_out) {
  curriculum::ConnectFailure failure = curriculum::ConnectFailure::kNone;
  core::Status s = curriculum::ClassroomServer::Connect(address, out, &failure);
  if (failure_out != nullptr) *failure_out = failure;
  if (s.ok() || failure != curriculum::ConnectFailure::kBadPassword || address.user.empty()) return s;
  // Count the refusal through the station's own account, when this station has one.
  curriculum::ServerAddress station;
  bool configured = false;
  if (ResolveServer("", "", "", &station, &configured).ok() && configured && station.url == address.url &&
      station.user != address.user) {
    std::unique_ptr<curriculum::ClassroomServer> counter;
    if (curriculum::ClassroomServer::Connect(station, &counter).ok()) counter->CountFailedSignIn(address.user);
  }
  return s;
}

int ConnectForCommand(const char* command, const std::string& server_flag, const std::string& user_flag,
                      const std::string& password_file_flag, std::unique_ptr<curriculum::ClassroomServer>* out) {
  curriculum::ServerAddress address;
  bool configured = false;
  if (core::Status s = ResolveServer(server_flag, user_flag, password_file_flag, &address, &configured); !s.ok()) {
    std::cerr << "pliant " << command << ": " << s.message() << "\n";
    return kExitBadInput;
  }
  if (!configured) {
    std::cerr << "pliant " << command << ": no classroom server: give --server URL, or set \"server\" in "
              << ClassroomConfigPath() << " (see pliant " << command << " --help)\n";
    return kExitBadInput;
  }
  curriculum::ConnectFailure failure = curriculum::ConnectFailure::kNone;
  if (core::Status s = ConnectToServer(address, out, &failure); !s.ok()) {
    std::cerr << "pliant " << command << ": " << s.message() << "\n";
    return ConnectExitCode(failure);
  }
  return -1;
}

void PushAfterSession(const std::string& db_path, std::int64_t session_id, std::string* message, bool* pushed) {
  message->clear();
  if (pushed != nullptr) *pushed = false;
  curriculum::ServerAddress address;
  bool configured = false;
  core::Status s = ResolveServer("", "", "", &address, &configured);
  if (s.ok() && !configured) return;
  const std::string later = "; pliant sync pushes it later";
  if (!s.ok()) {
    *message = "session " + std::to_string(session_id) + " not pushed: " + s.message() + later;
    return;
  }
  std::unique_ptr<curriculum::Database> db;
  if (s = curriculum::Database::Open(db_path, false, &db); !s.ok()) {
    *message = "session " + std::to_string(session_id) + " not pushed: " + s.message() + later;
    return;
  }
  std::unique_ptr<curriculum::ClassroomServer> server;
  if (s = ConnectToServer(address, &server); !s.ok()) {
    *message = "session " + std::to_string(session_id) + " not pushed: " + s.message() + later;
    return;
  }
  curriculum::PushResult r;
  if (s = server->PushSession(*db, session_id, nullptr, &r); !s.ok()) {
    *message = "session " + std::to_string(session_id) + " not pushed: " + s.message() + later;
    return;
  }
  *message = "session " + std::to_string(session_id) + " pushed to " + server->describe() + " (" +
             std::to_string(r.chunks_sent) + " chunks)";
  if (pushed != nullptr) *pushed = true;
}

BackgroundPusher::~BackgroundPusher() {
  if (thread_.joinable()) thread_.join();
}

void BackgroundPusher::Push(const std::string& db_path, std::int64_t session_id) {
  std::lock_guard<std::mutex> lock(mutex_);
  queue_.emplace_back(db_path, session_id);
  if (running_) return;
  if (thread_.joinable()) thread_.join();
  running_ = true;
  thread_ = std::thread([this] { Run(); });
}

void BackgroundPusher::Run() {
  for (;;) {
    std::pair<std::string, std::int64_t> job;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (queue_.empty()) {
        running_ = false;
        return;
      }
      job = queue_.front();
      queue_.erase(queue_.begin());
    }
    std::string message;
    bool pushed = false;
    PushAfterSession(job.first, job.second, &message, &pushed);
    std::lock_guard<std::mutex> lock(mutex_);
    last_ = message;
    last_ok_ = pushed;
  }
}

std::string BackgroundPusher::last_message(bool* busy, bool* ok) const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (busy != nullptr) *busy = running_;
  if (ok != nullptr) *ok = last_ok_;
  return last_;
}

}  // namespace pliant::app
