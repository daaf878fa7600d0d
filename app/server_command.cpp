#include "server_command.h"

#include <unistd.h>

#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "app_paths.h"
#include "classroom_config.h"
#include "cli_args.h"
#include "exit_codes.h"
#include "json_print.h"
#include "number_text.h"
#include "pliant/curriculum/classroom.h"
#include "pliant/curriculum/database.h"

namespace pliant::app {
namespace {

using curriculum::ClassroomServer;
using curriculum::ServerAddress;
using nlohmann::json;

constexpr const char* kServerUsage =
    "usage: pliant server init [URL] [--user LOGIN] [--password-file F] [--json]\n"
    "       pliant server status [URL] [--user LOGIN] [--password-file F] [--json]\n"
    "       pliant server add-user [URL] --login LOGIN --kind trainee|instructor|admin|station\n"
    "                              [--trainee NAME] [--cohort COHORT] --new-password-file F\n"
    "       pliant server assign [URL] --login INSTRUCTOR --cohort COHORT\n"
    "       pliant server passwd [URL] [--user LOGIN] [--password-file F] [--login OTHER]\n"
    "                            --new-password-file F\n"
    "\n"
    "The classroom server: one PostgreSQL database that every station pushes its sessions to\n"
    "(docs/DATABASE.md, \"The classroom server\").\n"
    "  init      create or migrate its schema (run once, as the database's owner)\n"
    "  status    version, connectivity, TLS, and the counts this account may see\n"
    "  add-user  an account: a PostgreSQL login role with a SCRAM-SHA-256 password (the password\n"
    "            is hashed here and never sent in clear); a trainee account is tied to the trainee\n"
    "            NAME (default: the login) of COHORT. Owner or admin only.\n"
    "  assign    let instructor LOGIN review the trainees of COHORT. Owner or admin only.\n"
    "  passwd    set the signed-in account's password (hashed here, as add-user does); with\n"
    "            --login OTHER another account's (owner or admin only)\n"
    "\n"
    "URL is a libpq URL (postgresql://host:port/dbname?sslmode=verify-full); without it, the\n"
    "\"server\" of the classroom config ($XDG_CONFIG_HOME/pliant/classroom.json).\n"
    "options:\n"
    "  --user LOGIN           sign in as LOGIN (default: the URL's or the config's)\n"
    "  --password-file F      the password is F's first line (else the config's password_file,\n"
    "                         $PLIANT_PASSWORD, PGPASSWORD or ~/.pgpass)\n"
    "  --new-password-file F  add-user: the new account's password (at least 8 characters)\n"
    "  --json                 one JSON object\n"
    "\n"
    "exit codes: 0 ok, 2 bad input (command line, URL, a refused password, refused by the\n"
    "server's rules), 3 the server is unreachable or the connection was lost\n";

constexpr const char* kSyncUsage =
    "usage: pliant sync [--server URL] [--user LOGIN] [--password-file F] [--db FILE] [--json]\n"
    "\n"
    "Pushes every finished session of the station's database that the classroom server does not\n"
    "have yet (row, score, events and the whole recording; idempotent and resumable: an interrupted\n"
    "push continues where it stopped), every scenario, then pulls the trainees and scenarios the\n"
    "station lacks. The newest version of each pulled scenario is also written beside the database\n"
    "(scenarios/NAME.json, where the app lists a station's own) unless a local edit is there; one\n"
    "whose scene uses meshes of the station that made it is noted, not written. Progress goes to\n"
    "stderr.\n"
    "\n"
    "options:\n"
    "  --server URL       the server (default: the classroom config's)\n"
    "  --user LOGIN       the station's account (default: the config's)\n"
    "  --password-file F  its password (else the config's password_file, $PLIANT_PASSWORD, ...)\n"
    "  --db FILE          the station's database (default: $XDG_DATA_HOME/pliant/pliant.db)\n"
    "  --json             one JSON object\n"
    "\n"
    "exit codes: 0 ok (every session is on the server), 2 bad input, a refused password or a\n"
    "session the server refused, 3 the server is unreachable or the connection was lost (run it\n"
    "again to resume)\n";

int Usage(const char* command, const std::string& message) {
  std::cerr << "pliant " << command << ": " << message << " (see pliant " << command << " --help)\n";
  return kExitBadInput;
}

// A lost connection (exit 3) or a refusal (exit 2): libpq knows which.
int Failed(const char* command, const std::string& message, const ClassroomServer* server) {
  std::cerr << "pliant " << command << ": " << message << "\n";
  return server == nullptr || !server->connected() ? kExitSolveFailed : kExitBadInput;
}

}  // namespace

int RunServerCommand(const std::vector<std::string>& args) {
  std::string command, url, user, password_file, login, kind_text, trainee, cohort, new_password_file;
  bool as_json = false;
  std::vector<std::string> seen;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& arg = args[i];
    if (arg == "-h" || arg == "--help") {
      std::cout << kServerUsage;
      return kExitOk;
    }
    if (arg == "--json") { as_json = true; continue; }
    if (arg.rfind("-", 0) != 0) {
      if (command.empty()) command = arg;
      else if (url.empty()) url = arg;
      else return Usage("server", "unexpected argument \"" + arg + "\"");
      continue;
    }
    std::string name, value;
    if (const std::string error = TakeValuedOption(args, &i, {"--user", "--password-file", "--login", "--kind",
                                                              "--trainee", "--cohort", "--new-password-file"},
                                                   &seen, &name, &value);
        !error.empty())
      return Usage("server", error);
    if (value.empty() && name != "--cohort") return Usage("server", name + " needs a non-empty value");
    if (name == "--user") user = value;
    else if (name == "--password-file") password_file = value;
    else if (name == "--login") login = value;
    else if (name == "--kind") kind_text = value;
    else if (name == "--trainee") trainee = value;
    else if (name == "--cohort") cohort = value;
    else if (name == "--new-password-file") new_password_file = value;
  }
  if (command.empty()) return Usage("server", "missing the subcommand: init, status, add-user, assign or passwd");
  if (command != "init" && command != "status" && command != "add-user" && command != "assign" && command != "passwd")
    return Usage("server", "unknown subcommand \"" + command + "\" (init, status, add-user, assign or passwd)");
  auto only_for = [&](const char* flag, std::initializer_list<const char*> commands) {
    if (std::find(seen.begin(), seen.end(), flag) == seen.end()) return true;
    for (const char* c : commands)
      if (command == c) return true;
    return false;
  };
  if (!only_for("--login", {"add-user", "assign", "passwd"}))
    return Usage("server", "--login applies to add-user, assign and passwd only");
  if (!only_for("--cohort", {"add-user", "assign"})) return Usage("server", "--cohort applies to add-user and assign only");
  for (const char* f : {"--kind", "--trainee"})
    if (!only_for(f, {"add-user"})) return Usage("server", std::string(f) + " applies to add-user only");
  if (!only_for("--new-password-file", {"add-user", "passwd"}))
    return Usage("server", "--new-password-file applies to add-user and passwd only");
  curriculum::AccountKind kind = curriculum::AccountKind::kTrainee;
  std::string new_password;
  if (command == "add-user" || command == "assign") {
    if (login.empty()) return Usage("server", command + " needs --login LOGIN");
  }
  if (command == "assign" && cohort.empty()) return Usage("server", "assign needs --cohort COHORT");
  if (command == "passwd" && new_password_file.empty())
    return Usage("server", "passwd needs --new-password-file F (the new password)");
  if (command == "add-user") {
    if (kind_text.empty()) return Usage("server", "add-user needs --kind trainee|instructor|admin|station");
    if (!curriculum::ParseAccountKind(kind_text, &kind))
      return Usage("server", "--kind must be trainee, instructor, admin or station (got \"" + kind_text + "\")");
    if (new_password_file.empty()) return Usage("server", "add-user needs --new-password-file F (the new account's password)");
    if (kind != curriculum::AccountKind::kTrainee && (!trainee.empty() || !cohort.empty()))
      return Usage("server", "--trainee and --cohort apply to trainee accounts only");
  }
  if (!new_password_file.empty()) {
    if (core::Status s = ReadPasswordFile(new_password_file, "--new-password-file", &new_password); !s.ok())
      return Usage("server", s.message());
  }
  ServerAddress address;
  bool configured = false;
  if (core::Status s = ResolveServer(url, user, password_file, &address, &configured); !s.ok())
    return Usage("server", s.message());
  if (!configured) return Usage("server", "no server: give URL, or set \"server\" in " + ClassroomConfigPath());
  std::unique_ptr<ClassroomServer> server;
  curriculum::ConnectFailure failure = curriculum::ConnectFailure::kNone;
  if (core::Status s = ConnectToServer(address, &server, &failure); !s.ok()) {
    std::cerr << "pliant server: " << s.message() << "\n";
    return ConnectExitCode(failure);
  }

  if (command == "init") {
    int from = -1, to = 0;
    if (core::Status s = server->Init(&from, &to); !s.ok()) return Failed("server", s.message(), server.get());
    std::string id;
    server->ServerId(&id);
    if (as_json) {
      std::cout << JsonText(json{{"server", server->describe()}, {"from_version", from}, {"schema_version", to},
                                 {"server_id", id}}, 2) << "\n";
    } else if (from == to) {
      std::cout << "server " << server->describe() << ": schema v" << to << " is current (server id " << id << ")\n";
    } else {
      std::cout << "server " << server->describe() << ": schema v" << from << " -> v" << to << " (server id " << id
                << ")\n";
    }
    return kExitOk;
  }
  if (command == "status") {
    curriculum::ServerStatus st;
    if (core::Status s = server->Status(&st); !s.ok()) return Failed("server", s.message(), server.get());
    if (as_json) {
      std::cout << JsonText(json{{"server", server->describe()},
                                 {"postgresql", st.server_version},
                                 {"server_id", st.server_id},
                                 {"schema_version", st.schema_version},
                                 {"current_schema_version", curriculum::kServerSchemaVersion},
                                 {"user", st.user},
                                 {"kind", st.kind},
                                 {"tls", st.tls},
                                 {"round_trip_ms", st.round_trip_ms},
                                 {"trainees", st.trainees},
                                 {"accounts", st.accounts},
                                 {"scenarios", st.scenarios},
                                 {"stations", st.stations},
                                 {"sessions", st.sessions},
                                 {"sessions_incomplete", st.sessions_incomplete},
                                 {"chunks", st.chunks},
                                 {"recording_bytes", st.recording_bytes},
                                 {"failed_sign_ins", st.failed_sign_ins}},
                            2)
                << "\n";
      return kExitOk;
    }
    std::cout << "server " << server->describe() << ": PostgreSQL " << st.server_version << ", "
              << (st.tls ? "TLS" : "not encrypted") << ", round trip " << Fixed(st.round_trip_ms, 2) << " ms\n";
    if (st.schema_version == 0) {
      std::cout << "  not a Pliant classroom server yet (pliant server init)\n";
      return kExitOk;
    }
    std::cout << "  schema v" << st.schema_version
              << (st.schema_version < curriculum::kServerSchemaVersion ? " (this build migrates it to v" +
                                                                             std::to_string(curriculum::kServerSchemaVersion) + ")"
                                                                       : "")
              << ", server id " << st.server_id << "\n"
              << "  signed in as " << st.user << " (" << (st.kind.empty() ? "no Pliant account" : st.kind) << ")\n"
              << "  trainees " << st.trainees << ", accounts " << st.accounts << ", scenarios " << st.scenarios
              << ", stations " << st.stations << "\n"
              << "  sessions " << st.sessions << " complete, " << st.sessions_incomplete << " being pushed; "
              << st.chunks << " chunks, " << Fixed(static_cast<double>(st.recording_bytes) / 1e6, 2) << " MB\n";
    if (st.failed_sign_ins > 0) std::cout << "  refused sign-ins " << st.failed_sign_ins << "\n";
    return kExitOk;
  }
  if (command == "add-user") {
    if (core::Status s = server->AddAccount(login, kind, new_password, trainee, cohort); !s.ok())
      return Failed("server", s.message(), server.get());
    if (as_json) std::cout << JsonText(json{{"login", login}, {"kind", kind_text}}, 2) << "\n";
    else std::cout << "added " << kind_text << " account \"" << login << "\"\n";
    return kExitOk;
  }
  if (command == "passwd") {
    // The signed-in account's own, unless --login names another.
    std::string target = login;
    if (target.empty()) {
      curriculum::ServerStatus st;
      if (core::Status s = server->Status(&st); !s.ok()) return Failed("server", s.message(), server.get());
      target = st.user;
    }
    if (core::Status s = server->SetPassword(target, new_password); !s.ok()) return Failed("server", s.message(), server.get());
    if (as_json) std::cout << JsonText(json{{"login", target}, {"password_set", true}}, 2) << "\n";
    else std::cout << "password of \"" << target << "\" set\n";
    return kExitOk;
  }
  if (core::Status s = server->AssignCohort(login, cohort); !s.ok()) return Failed("server", s.message(), server.get());
  if (as_json) std::cout << JsonText(json{{"login", login}, {"cohort", cohort}}, 2) << "\n";
  else std::cout << "instructor \"" << login << "\" reviews cohort \"" << cohort << "\"\n";
  return kExitOk;
}

int RunSyncCommand(const std::vector<std::string>& args) {
  std::string url, user, password_file, db_path;
  bool as_json = false;
  std::vector<std::string> seen;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& arg = args[i];
    if (arg == "-h" || arg == "--help") {
      std::cout << kSyncUsage;
      return kExitOk;
    }
    if (arg == "--json") { as_json = true; continue; }
    std::string name, value;
    if (const std::string error =
            TakeValuedOption(args, &i, {"--server", "--user", "--password-file", "--db"}, &seen, &name, &value);
        !error.empty())
      return Usage("sync", error);
    if (value.empty()) return Usage("sync", name + " needs a non-empty value");
    if (name == "--server") url = value;
    else if (name == "--user") user = value;
    else if (name == "--password-file") password_file = value;
    else if (name == "--db") db_path = value;
  }
  std::unique_ptr<ClassroomServer> server;
  if (const int code = ConnectForCommand("sync", url, user, password_file, &server); code >= 0) return code;
  if (db_path.empty()) db_path = curriculum::Database::DefaultPath();
  std::unique_ptr<curriculum::Database> db;
  if (core::Status s = curriculum::Database::Open(db_path, /*create=*/false, &db); !s.ok())
    return Usage("sync", s.message());
  // Progress on stderr: a line per session, and a running count on a terminal.
  const bool tty = isatty(2) != 0;
  auto progress = [&](const curriculum::PushProgress& p) {
    if (tty || p.chunks_done == p.chunks_total) {
      std::cerr << (tty ? "\r" : "") << "pliant sync: session " << (p.session_index + 1) << "/" << p.sessions_total
                << " (" << p.uuid.substr(0, 8) << "): " << p.chunks_done << "/" << p.chunks_total << " chunks"
                << (tty && p.chunks_done != p.chunks_total ? "" : "\n") << std::flush;
    }
  };
  // Pulled scenarios also go where the app lists a station's own (beside the database), except
  // the shipped names, which a user file may not shadow.
  curriculum::SyncOptions options;
  options.scenario_dir = (std::filesystem::path(db_path).parent_path() / "scenarios").string();
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(AssetDir() / "scenarios", ec))
    if (e.path().extension() == ".json") options.skip_names.push_back(e.path().stem().string());
  curriculum::SyncReport report;
  const core::Status s = server->Sync(*db, progress, &report, options);
  if (as_json) {
    std::cout << JsonText(json{{"server", server->describe()},
                               {"db", db_path},
                               {"ok", s.ok() && report.sessions_failed == 0},
                               {"error", s.ok() ? json() : json(s.message())},
                               {"sessions_pushed", report.sessions_pushed},
                               {"sessions_already_there", report.sessions_already_there},
                               {"sessions_failed", report.sessions_failed},
                               {"chunks_sent", report.chunks_sent},
                               {"bytes_sent", report.bytes_sent},
                               {"scenarios_pushed", report.scenarios_pushed},
                               {"scenarios_pulled", report.scenarios_pulled},
                               {"trainees_pulled", report.trainees_pulled},
                               {"scenario_files_written", report.scenario_files_written},
                               {"scenario_dir", options.scenario_dir},
                               {"notes", report.notes},
                               {"errors", report.errors},
                               {"seconds", report.seconds}},
                          2)
              << "\n";
  } else if (s.ok()) {
    std::cout << "pushed " << report.sessions_pushed << " sessions (" << report.chunks_sent << " chunks, "
              << Fixed(static_cast<double>(report.bytes_sent) / 1e6, 2) << " MB)"
              << (report.sessions_already_there > 0 ? ", " + std::to_string(report.sessions_already_there) + " already there" : "")
              << ", " << report.scenarios_pushed << " scenarios; pulled " << report.trainees_pulled << " trainees, "
              << report.scenarios_pulled << " scenarios (" << report.scenario_files_written << " written to "
              << options.scenario_dir << "); " << Fixed(report.seconds, 2) << " s\n";
  }
  for (const std::string& n : report.notes) std::cerr << "pliant sync: note: " << n << "\n";
  for (const std::string& e : report.errors) std::cerr << "pliant sync: " << e << "\n";
  if (!s.ok()) return Failed("sync", s.message() + " (run pliant sync again to resume)", server.get());
  return report.sessions_failed > 0 ? kExitBadInput : kExitOk;
}

}  // namespace pliant::app
