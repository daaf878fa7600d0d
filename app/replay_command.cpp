#include "replay_command.h"

#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>

#include "classroom_config.h"
#include "cli_args.h"
#include "exit_codes.h"
#include "json_print.h"
#include "number_text.h"
#include "pliant/core/instrument_preset.h"
#include "pliant/curriculum/classroom.h"
#include "pliant/curriculum/database.h"
#include "pliant/curriculum/scoring.h"
#include "pliant/curriculum/session_run.h"

namespace pliant::app {
namespace {

namespace fs = std::filesystem;

constexpr const char* kReplayUsage =
    "usage: pliant replay SESSION [--db FILE] [--verify] [--instrument PRESET] [--csv FILE] [--json]\n"
    "       pliant replay UUID --server URL [--user LOGIN] [--password-file F] [--verify] ...\n"
    "\n"
    "Re-simulates a recorded session of the trainee database from its recorded stylus poses, with\n"
    "the scenario and scene exactly as they were recorded (their text is stored with the session),\n"
    "and scores it again.\n"
    "\n"
    "options:\n"
    "  --db FILE            the trainee database (default: $XDG_DATA_HOME/pliant/pliant.db)\n"
    "  --verify             check that the reproduced handle forces equal the recorded ones: the\n"
    "                       commanded forces bit for bit for a virtual-time session; for a\n"
    "                       real-time one the forces before safety (its deadline faults zeroed\n"
    "                       the commanded force) within 1e-9 N (docs/ACCURACY.md); exit 3\n"
    "                       otherwise\n"
    "  --instrument PRESET  replay with another instrument (\"what if this trainee had used\n"
    "                       another file\"); presets: dental_explorer, periodontal_probe,\n"
    "                       niti_file_25_02, surgical_probe\n"
    "  --csv FILE           per-tick CSV of the replay (the `pliant run --trace` columns)\n"
    "  --server URL         fetch the session from the classroom server (its UUID, or its first\n"
    "                       8+ hex digits, as `pliant db --server URL sessions` lists them); the\n"
    "                       recording's checksum is checked, and the replay is the same as a\n"
    "                       local one. --user LOGIN / --password-file F sign in (docs/DATABASE.md)\n"
    "  --json               print one JSON object\n"
    "  -h, --help           this help\n"
    "\n"
    "exit codes: 0 ok, 2 bad input (command line, database, session), 3 --verify failed or the\n"
    "replay could not run\n";

// Real-time sessions: the replay follows the governor's recorded rungs and compares the forces
// before safety. The same build reproduces them bit for bit (docs/ACCURACY.md, "Replay": two
// governed real-time sessions, 12 337 and 12 424 ticks, max error 0); 1e-9 N leaves room for
// the last bits of another build of the same code and for nothing a trainee could feel.
constexpr double kRealtimeRmsToleranceN = 1e-9;
constexpr double kRealtimeMaxToleranceN = 1e-9;

int Usage(const std::string& message) {
  std::cerr << "pliant replay: " << message << " (see pliant replay --help)\n";
  return kExitBadInput;
}

}  // namespace

int RunReplayCommand(const std::vector<std::string>& args) {
  std::string session_arg, db_path, instrument, csv, server_url, user, password_file;
  bool verify = false, json = false;
  std::vector<std::string> seen;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& arg = args[i];
    if (arg == "-h" || arg == "--help") {
      std::cout << kReplayUsage;
      return kExitOk;
    }
    if (arg == "--verify") { verify = true; continue; }
    if (arg == "--json") { json = true; continue; }
    if (arg.rfind("-", 0) != 0) {
      if (!session_arg.empty()) return Usage("more than one SESSION (\"" + session_arg + "\" and \"" + arg + "\")");
      session_arg = arg;
      continue;
    }
    std::string name, value;
    if (const std::string error = TakeValuedOption(args, &i, {"--db", "--instrument", "--csv", "--server", "--user",
                                                               "--password-file"},
                                                        &seen, &name, &value);
        !error.empty()) {
      return Usage(error);
    }
    if (value.empty()) return Usage(name + " needs a value");
    if (name == "--db") db_path = value;
    else if (name == "--instrument") instrument = value;
    else if (name == "--csv") csv = value;
    else if (name == "--server") server_url = value;
    else if (name == "--user") user = value;
    else if (name == "--password-file") password_file = value;
  }
  const bool remote = !server_url.empty() || !user.empty();
  if (remote && !db_path.empty()) return Usage("--db and --server name two different databases: give one");
  if (session_arg.empty()) return Usage("missing SESSION (an id from `pliant db sessions`)");
  long long session_id = 0;
  if (!remote && (!ParseInteger(session_arg, &session_id) || session_id < 1))
    return Usage("SESSION must be a positive integer id (got \"" + session_arg + "\")");
  if (!instrument.empty()) {
    core::InstrumentPreset preset;
    if (core::Status s = core::FindInstrumentPreset(instrument, &preset); !s.ok()) return Usage("--instrument: " + s.message());
  }
  if (!csv.empty()) {
    const fs::path parent = fs::absolute(csv).parent_path();
    if (!fs::is_directory(parent))
      return Usage("--csv " + csv + ": cannot write (no directory " + parent.string() + ")");
  }
  // The recorded session: from the station's file, or from the classroom server.
  curriculum::RecordedSession recorded;
  if (remote) {
    std::unique_ptr<curriculum::ClassroomServer> server;
    if (const int code = ConnectForCommand("replay", server_url, user, password_file, &server); code >= 0) return code;
    db_path = "server " + server->describe();
    if (core::Status s = server->GetSession(session_arg, &recorded.session, &recorded.scenario); !s.ok()) {
      std::cerr << "pliant replay: " << s.message() << "\n";
      return kExitBadInput;
    }
    if (core::Status s = server->ReadRecording(recorded.session.uuid, &recorded.samples); !s.ok()) {
      std::cerr << "pliant replay: " << s.message() << "\n";
      return kExitBadInput;
    }
  } else {
    if (db_path.empty()) db_path = curriculum::Database::DefaultPath();
    std::unique_ptr<curriculum::Database> db;
    if (core::Status s = curriculum::Database::Open(db_path, /*create=*/false, &db); !s.ok()) {
      std::cerr << "pliant replay: " << s.message() << "\n";
      return kExitBadInput;
    }
    if (core::Status s = db->GetSession(session_id, &recorded.session); !s.ok()) {
      std::cerr << "pliant replay: " << db_path << ": " << s.message() << "\n";
      return kExitBadInput;
    }
    if (core::Status s = curriculum::ReadRecordedSession(db.get(), session_id, &recorded); !s.ok()) {
      std::cerr << "pliant replay: " << s.message() << "\n";
      return kExitSolveFailed;
    }
  }
  const curriculum::SessionRow& session = recorded.session;
  const std::string session_name = remote ? session.uuid : std::to_string(session_id);
  curriculum::ReplayOptions options;
  options.instrument_preset = instrument;
  options.csv_path = csv;
  curriculum::ReplayResult r;
  if (core::Status s = curriculum::ReplaySession(recorded, options, &r); !s.ok()) {
    std::cerr << "pliant replay: " << s.message() << "\n";
    return kExitSolveFailed;
  }

  // --verify: the same instrument must give the same forces.
  bool verified = true;
  std::string verdict;
  if (verify) {
    if (!instrument.empty()) {
      verdict = "not checked: --instrument changes the forces by design";
    } else if (!session.realtime) {
      verified = r.bit_identical;
      verdict = verified ? "bit-identical to the recording"
                         : "differs from the recording (first at tick " + std::to_string(r.first_mismatch_tick) + ")";
    } else {
      verified = r.ticks == r.recorded_ticks && r.rms_force_error_n <= kRealtimeRmsToleranceN &&
                 r.max_force_error_n <= kRealtimeMaxToleranceN;
      verdict = r.bit_identical ? std::string("forces before safety bit-identical to the recording")
                                : std::string(verified ? "within" : "outside") +
                                      " the real-time tolerance of 1e-9 N on the forces before safety (max " +
                                      Significant(r.max_force_error_n, 3) + " N)";
    }
  }

  const curriculum::ScoreBreakdown& b = r.score;
  if (json) {
    nlohmann::json out = {
        {"session", remote ? nlohmann::json(session.uuid) : nlohmann::json(session_id)},
        {"uuid", session.uuid},
        {"db", db_path},
        {"trainee", session.trainee},
        {"scenario", session.scenario},
        {"status", curriculum::SessionStatusName(session.status)},
        {"mode", session.realtime ? "realtime" : "virtual"},
        {"instrument", instrument.empty() ? nlohmann::json(nullptr) : nlohmann::json(instrument)},
        {"ticks", r.ticks},
        {"recorded_ticks", r.recorded_ticks},
        {"bit_identical", r.bit_identical},
        {"max_force_error_n", r.max_force_error_n},
        {"rms_force_error_n", r.rms_force_error_n},
        {"first_mismatch_tick", r.first_mismatch_tick},
        {"trace_hash", r.trace_hash},
        {"recorded_trace_hash", r.recorded_trace_hash},
        {"recorded_total", session.has_score ? nlohmann::json(session.total) : nlohmann::json(nullptr)},
        {"score", {{"total", b.total}, {"breakdown", nlohmann::json::parse(curriculum::BreakdownToJson(b))}}},
        {"csv", csv}};
    if (verify) out["verify"] = {{"ok", verified}, {"verdict", verdict}};
    std::cout << JsonText(out, 2) << "\n";
  } else {
    std::cout << "session " << session_name << " (" << session.trainee << ", " << session.scenario << ", "
              << curriculum::SessionStatusName(session.status) << ", "
              << (session.realtime ? "real time" : "virtual time") << ")"
              << (instrument.empty() ? "" : " replayed with " + instrument) << "\n"
              << "  ticks " << r.ticks << " of " << r.recorded_ticks << " recorded\n"
              << "  force against the recording: max " << r.max_force_error_n << " N, rms "
              << r.rms_force_error_n << " N" << (r.bit_identical ? " (bit-identical)" : "") << "\n"
              << "  score " << b.total << " / 100";
    if (session.has_score) std::cout << " (recorded " << session.total << ")";
    std::cout << "\n  trace hash " << r.trace_hash << " (recorded " << r.recorded_trace_hash << ")\n";
    if (verify) std::cout << "  verify: " << verdict << "\n";
  }
  if (verify && !verified) {
    std::cerr << "pliant replay: --verify failed: " << verdict << "\n";
    return kExitSolveFailed;
  }
  return kExitOk;
}

}  // namespace pliant::app
