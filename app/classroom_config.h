#pragma once
/// \file classroom_config.h
/// Where a station's classroom server is and as whom it signs in (issue 16). Opt-in: without a
/// config file and without --server, nothing talks to a server.
///
/// The file is $XDG_CONFIG_HOME/pliant/classroom.json (else ~/.config/pliant/classroom.json;
/// PLIANT_CLASSROOM_CONFIG names another), a JSON object:
///   {"server": "postgresql://lab-server/pliant?sslmode=verify-full",   (required)
///    "user": "station07",                                              (the station's account)
///    "password_file": "/etc/pliant/station07.password"}                (its first line)
/// Unknown fields and wrong types are errors naming the file and the field.
/// A password comes from, in order: --password-file, the config's password_file (for its user),
/// $PLIANT_PASSWORD, and then libpq's own (PGPASSWORD, ~/.pgpass).

#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "pliant/core/status.h"
#include "pliant/curriculum/classroom.h"

namespace pliant::app {

struct ClassroomConfig {
  std::string path;           ///< the file read (empty: none)
  std::string server;
  std::string user;
  std::string password_file;
};

/// The first line of the password file `path` (without its newline); errors start with `what`.
core::Status ReadPasswordFile(const std::string& path, const std::string& what, std::string* out);

/// The config file's path (it may not exist).
std::string ClassroomConfigPath();
/// Reads the config file; `*found` false (and ok) when there is none.
core::Status LoadClassroomConfig(ClassroomConfig* out, bool* found);

/// The address from the flags (empty: not given), else the config file. `*configured` is false
/// (and the status ok) when neither names a server.
core::Status ResolveServer(const std::string& server_flag, const std::string& user_flag,
                           const std::string& password_file_flag, curriculum::ServerAddress* out,
                           bool* configured);

/// Connects; a refused password is counted on the server through the station account of the
/// config file when there is one (the server cannot count it: the sign-in failed before any SQL).
core::Status ConnectToServer(const curriculum::ServerAddress& address,
                             std::unique_ptr<curriculum::ClassroomServer>* out,
                             curriculum::ConnectFailure* failure = nullptr);
/// The exit code of a failed connection: 3 when the server did not answer, else 2 (a refused
/// password, a bad URL).
int ConnectExitCode(curriculum::ConnectFailure failure);

/// A command's connection (`pliant db|replay|report|sync --server ...`): ResolveServer, then
/// ConnectToServer. On failure prints "pliant COMMAND: ..." (no server configured says where to
/// configure one) and returns the exit code (2, or 3 when the server did not answer); -1 when
/// `*out` is connected.
int ConnectForCommand(const char* command, const std::string& server_flag, const std::string& user_flag,
                      const std::string& password_file_flag, std::unique_ptr<curriculum::ClassroomServer>* out);

/// After a session: pushes it to the classroom config's server, when there is one (never
/// required: a failure leaves it for the next `pliant sync`). `*message` says what happened, one
/// line; empty when no server is configured.
void PushAfterSession(const std::string& db_path, std::int64_t session_id, std::string* message,
                      bool* pushed = nullptr);

/// PushAfterSession on a thread of its own (the training app: the next attempt never waits on the
/// network). One push at a time; a push asked for while one runs is queued.
class BackgroundPusher {
 public:
  ~BackgroundPusher();  ///< waits for the running push (bounded by the connection's timeouts)
  void Push(const std::string& db_path, std::int64_t session_id);
  /// The last push's message (empty: none yet); `busy` whether one runs, `ok` whether the last
  /// one reached the server (null: not asked).
  std::string last_message(bool* busy, bool* ok = nullptr) const;

 private:
  void Run();
  mutable std::mutex mutex_;
  std::vector<std::pair<std::string, std::int64_t>> queue_;
  std::string last_;
  bool last_ok_ = false;
  bool running_ = false;
  std::thread thread_;
};

}  // namespace pliant::app
