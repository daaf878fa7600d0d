#include "db_command.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <regex>
#include <string>
#include <vector>

#include "classroom_config.h"
#include "cli_args.h"
#include "exit_codes.h"
#include "json_print.h"
#include "number_text.h"
#include "pliant/core/json_nesting.h"
#include "pliant/curriculum/classroom.h"
#include "pliant/curriculum/database.h"

namespace pliant::app {
namespace {

namespace fs = std::filesystem;
using curriculum::Database;
using curriculum::EventRow;
using curriculum::SessionRow;
using curriculum::TraineeRow;
using nlohmann::json;

constexpr const char* kDbUsage =
    "usage: pliant db [--db FILE] trainees [--json]\n"
    "       pliant db [--db FILE] sessions [--trainee NAME] [--scenario NAME] [--since DATE]\n"
    "                                      [--until DATE] [--json]\n"
    "       pliant db [--db FILE] show SESSION [--json]\n"
    "       pliant db --server URL [--user LOGIN] trainees|sessions [--cohort C] ...|show UUID\n"
    "\n"
    "Reads the trainee database (opening it only marks sessions whose recording process died\n"
    "as interrupted).\n"
    "  trainees   every trainee: name, cohort, number of sessions, best total\n"
    "  sessions   sessions, oldest first, filtered by trainee name, scenario name and start time\n"
    "  show       one session: its row, score breakdown, quality stamp, events and recording\n"
    "\n"
    "options:\n"
    "  --db FILE        the database (default: $XDG_DATA_HOME/pliant/pliant.db, else\n"
    "                   ~/.local/share/pliant/pliant.db)\n"
    "  --trainee NAME   sessions of this trainee only\n"
    "  --scenario NAME  sessions of this scenario (its name, e.g. cavity_exploration) only\n"
    "  --since DATE     sessions started at or after DATE (UTC, YYYY-MM-DD[THH:MM[:SS]])\n"
    "  --until DATE     sessions started before DATE (exclusive)\n"
    "  --server URL     read the classroom server instead (docs/DATABASE.md): the sessions of\n"
    "                   every station that the signed-in account may read (a trainee their own,\n"
    "                   an instructor the cohorts assigned to them); SESSION is then a UUID or\n"
    "                   its first 8+ hex digits. --user alone uses the classroom config's server.\n"
    "  --user LOGIN     sign in as LOGIN (password: --password-file F, $PLIANT_PASSWORD,\n"
    "                   PGPASSWORD or ~/.pgpass)\n"
    "  --password-file F  the password is F's first line\n"
    "  --cohort C       with --server: sessions of trainees of cohort C only\n"
    "  --json           one JSON object instead of the text\n"
    "  -h, --help       this help\n"
    "\n"
    "exit codes: 0 ok, 2 bad input (command line, no database, no such session)\n";

int Usage(const std::string& message) {
  std::cerr << "pliant db: " << message << " (see pliant db --help)\n";
  return kExitBadInput;
}

int Fail(const std::string& message) {
  std::cerr << "pliant db: " << message << "\n";
  return kExitBadInput;
}

struct DbArgs {
  std::string command;
  std::string session;
  std::string db;
  curriculum::SessionFilter filter;
  bool json = false;
  std::string server, user, password_file, cohort;
  bool remote = false;
};


// "2026-12-14T05:01:02.123Z" -> "2026-12-14 05:01:02".
std::string ShortTime(const std::string& iso) {
  if (iso.size() < 19) return iso.empty() ? "-" : iso;
  std::string s = iso.substr(0, 19);
  s[10] = ' ';
  return s;
}

// A date or date-time prefix as stored (UTC ISO 8601): YYYY-MM-DD[THH:MM[:SS[.fff]]][Z].
bool ValidDate(const std::string& s) {
  static const std::regex re(R"(^(\d{4})-(\d{2})-(\d{2})(T(\d{2}):(\d{2})(:(\d{2})(\.\d{1,9})?)?Z?)?$)");
  std::smatch m;
  if (!std::regex_match(s, m, re)) return false;
  const int month = std::stoi(m[2]), day = std::stoi(m[3]);
  if (month < 1 || month > 12 || day < 1 || day > 31) return false;
  if (m[4].matched && (std::stoi(m[5]) > 23 || std::stoi(m[6]) > 59)) return false;
  if (m[7].matched && std::stoi(m[8]) > 60) return false;
  return true;
}

int ParseArgs(const std::vector<std::string>& args, DbArgs* a) {
  std::vector<std::string> seen;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& arg = args[i];
    if (arg == "-h" || arg == "--help") {
      std::cout << kDbUsage;
      return kExitOk;
    }
    if (arg == "--json") { a->json = true; continue; }
    if (arg.rfind("-", 0) != 0) {
      if (a->command.empty()) {
        a->command = arg;
      } else if (a->command == "show" && a->session.empty()) {
        a->session = arg;
      } else {
        return Usage("unexpected argument \"" + arg + "\"");
      }
      continue;
    }
    std::string name, value;
    if (const std::string error = TakeValuedOption(
            args, &i, {"--db", "--trainee", "--scenario", "--since", "--until", "--server", "--user",
                       "--password-file", "--cohort"}, &seen, &name, &value);
        !error.empty()) {
      return Usage(error);
    }
    if (value.empty()) return Usage(name + " needs a non-empty value");
    if (name == "--db") a->db = value;
    else if (name == "--server") a->server = value;
    else if (name == "--user") a->user = value;
    else if (name == "--password-file") a->password_file = value;
    else if (name == "--cohort") a->cohort = value;
    else if (name == "--trainee") a->filter.trainee = value;
    else if (name == "--scenario") a->filter.scenario = value;
    else if (name == "--since" || name == "--until") {
      if (!ValidDate(value))
        return Usage(name + " must be a UTC date YYYY-MM-DD or date-time YYYY-MM-DDTHH:MM[:SS] (got \"" + value + "\")");
      (name == "--since" ? a->filter.since : a->filter.until) = value;
    }
  }
  if (a->command.empty()) return Usage("missing the subcommand: trainees, sessions or show");
  if (a->command != "trainees" && a->command != "sessions" && a->command != "show")
    return Usage("unknown subcommand \"" + a->command + "\" (trainees, sessions or show)");
  if (a->command == "show" && a->session.empty()) return Usage("show needs a SESSION id");
  auto given = [&](const char* f) { return std::find(seen.begin(), seen.end(), f) != seen.end(); };
  a->remote = given("--server") || given("--user");
  if (a->remote && given("--db")) return Usage("--db and --server name two different databases: give one");
  if (given("--cohort") && !a->remote) return Usage("--cohort applies with --server only (the station's file has no accounts)");
  if (a->command != "sessions") {
    for (const char* f : {"--trainee", "--scenario", "--since", "--until", "--cohort"})
      if (std::find(seen.begin(), seen.end(), f) != seen.end())
        return Usage(std::string(f) + " applies to db sessions only");
  }
  return -1;
}

// Opens an existing database read-only in spirit (create = false); a missing file is named.
int OpenExisting(const std::string& path_arg, std::unique_ptr<Database>* db, std::string* path) {
  *path = path_arg.empty() ? Database::DefaultPath() : path_arg;
  std::error_code ec;
  if (!fs::exists(*path, ec)) return Fail("no database at " + *path + " (give --db FILE, or record a session with pliant run)");
  if (fs::is_directory(*path, ec)) return Fail(*path + " is a directory, not a database file");
  const core::Status st = Database::Open(*path, /*create=*/false, db);
  if (!st.ok()) return Fail(st.message());
  return -1;
}

// Parsed JSON of a stored text (breakdown, quality); null when empty, with `error` when unreadable.
json ParseStored(const std::string& text, const std::string& what, std::string* error) {
  if (text.empty()) return json();
  if (core::JsonNestingExceeded(text) >= 0) {
    *error = what + " is not usable JSON (it " + core::JsonNestingRule() + ")";
    return json();
  }
  try {
    return json::parse(text);
  } catch (const json::exception& e) {
    *error = what + " is not valid JSON (" + e.what() + ")";
    return json();
  }
}

json SessionJson(const SessionRow& s) {
  json j = {{"id", s.id},
            {"trainee_id", s.trainee_id},
            {"trainee", s.trainee},
            {"scenario_id", s.scenario_id},
            {"scenario", s.scenario},
            {"scenario_hash", s.scenario_hash},
            {"started", s.started},
            {"ended", s.ended},
            {"status", curriculum::SessionStatusName(s.status)},
            {"device", s.device},
            {"realtime", s.realtime},
            {"rate_hz", s.rate_hz},
            {"script", s.script},
            {"ticks", s.ticks},
            {"duration_s", s.duration_s},
            {"recorded_ticks", s.recorded_ticks},
            {"chunks", s.chunks},
            {"has_score", s.has_score},
            {"total", s.has_score ? json(s.total) : json()},
            {"trustworthy", s.trustworthy},
            {"uuid", s.uuid},
            {"station", s.station}};
  if (s.id == 0) {  // a row of the server: no station-local ids
    j.erase("id");
    j.erase("trainee_id");
    j.erase("scenario_id");
  }
  return j;
}

json EventJson(const EventRow& e) {
  return {{"kind", e.kind}, {"time_s", e.time_s}, {"duration_s", e.duration_s}, {"value", e.value},
          {"detail", e.detail}};
}

// An event's value with its unit (EventKind of scoring.h): forces in N, lengths in mm.
std::string EventValue(const EventRow& e) {
  if (e.kind == "force_violation" || e.kind == "apical_violation") return "peak " + Fixed(e.value, 3) + " N";
  if (e.kind == "site_probed") return "depth " + Fixed(e.value * 1e3, 2) + " mm";
  if (e.kind == "working_length") return "arc " + Fixed(e.value * 1e3, 2) + " mm";
  if (e.kind == "deviation") return "max " + Fixed(e.value * 1e3, 2) + " mm";
  return e.value != 0.0 ? Fixed(e.value, 4) : "";
}

// A text table: columns padded to their widest cell, two spaces apart.
void PrintTable(const std::vector<std::vector<std::string>>& rows, const std::string& indent) {
  std::vector<size_t> width;
  for (const auto& r : rows)
    for (size_t c = 0; c < r.size(); ++c) {
      if (width.size() <= c) width.push_back(0);
      width[c] = std::max(width[c], r[c].size());
    }
  for (const auto& r : rows) {
    std::string line = indent;
    for (size_t c = 0; c < r.size(); ++c) {
      line += r[c];
      if (c + 1 < r.size()) line += std::string(width[c] - r[c].size() + 2, ' ');
    }
    while (!line.empty() && line.back() == ' ') line.pop_back();
    std::cout << line << "\n";
  }
}

// Breakdown components, in ScoreBreakdown order (the stored JSON's keys).
constexpr const char* kComponents[] = {"coverage", "force_band", "overshoot", "forbidden",
                                       "time",     "path",       "smoothness"};

// A component of the stored breakdown: at the top level or under "components".
const json* Component(const json& b, const char* key) {
  if (b.is_object() && b.contains(key) && b[key].is_number()) return &b[key];
  if (b.is_object() && b.contains("components") && b["components"].is_object() &&
      b["components"].contains(key) && b["components"][key].is_number())
    return &b["components"][key];
  return nullptr;
}

double Number(const json& j, const char* key, double fallback = 0.0) {
  return j.is_object() && j.contains(key) && j[key].is_number() ? j[key].get<double>() : fallback;
}

int RunTrainees(Database* db, const std::string& path, bool as_json) {
  std::vector<TraineeRow> trainees;
  if (core::Status st = db->ListTrainees(&trainees); !st.ok()) return Fail(st.message());
  std::vector<SessionRow> sessions;
  if (core::Status st = db->ListSessions({}, &sessions); !st.ok()) return Fail(st.message());
  // Per trainee: the session count and the best scored total.
  std::map<std::int64_t, int> count;
  std::map<std::int64_t, double> best;
  for (const SessionRow& s : sessions) {
    ++count[s.trainee_id];
    if (s.has_score && (!best.count(s.trainee_id) || s.total > best[s.trainee_id])) best[s.trainee_id] = s.total;
  }
  if (as_json) {
    json list = json::array();
    for (const TraineeRow& t : trainees) {
      list.push_back({{"id", t.id}, {"name", t.name}, {"cohort", t.cohort}, {"created", t.created},
                      {"sessions", count[t.id]},
                      {"best_total", best.count(t.id) ? json(best[t.id]) : json()}});
    }
    std::cout << JsonText(json{{"database", path}, {"trainees", list}}, 2) << "\n";
    return kExitOk;
  }
  if (trainees.empty()) {
    std::cout << "no trainees in " << path << "\n";
    return kExitOk;
  }
  std::vector<std::vector<std::string>> rows = {{"ID", "NAME", "COHORT", "SESSIONS", "BEST"}};
  for (const TraineeRow& t : trainees) {
    rows.push_back({std::to_string(t.id), t.name, t.cohort.empty() ? "-" : t.cohort,
                    std::to_string(count[t.id]), best.count(t.id) ? Fixed(best[t.id], 1) : "-"});
  }
  PrintTable(rows, "");
  return kExitOk;
}

int PrintSessions(const std::vector<SessionRow>& sessions, const std::string& path,
                  const curriculum::SessionFilter& filter, bool as_json);

int RunSessions(Database* db, const std::string& path, const curriculum::SessionFilter& filter, bool as_json) {
  if (!filter.trainee.empty()) {
    TraineeRow t;
    bool found = false;
    if (core::Status st = db->FindTrainee(filter.trainee, &t, &found); !st.ok()) return Fail(st.message());
    if (!found) return Fail("--trainee: no trainee named \"" + filter.trainee + "\" in " + path + " (see pliant db trainees)");
  }
  std::vector<SessionRow> sessions;
  if (core::Status st = db->ListSessions(filter, &sessions); !st.ok()) return Fail(st.message());
  return PrintSessions(sessions, path, filter, as_json);
}

int PrintSessions(const std::vector<SessionRow>& sessions, const std::string& path,
                  const curriculum::SessionFilter& filter, bool as_json) {
  const bool remote = !sessions.empty() && sessions[0].id == 0;
  if (as_json) {
    json list = json::array();
    for (const SessionRow& s : sessions) list.push_back(SessionJson(s));
    std::cout << JsonText(json{{"database", path}, {"sessions", list}}, 2) << "\n";
    return kExitOk;
  }
  if (sessions.empty()) {
    std::cout << "no sessions" << (filter.trainee.empty() && filter.scenario.empty() && filter.since.empty() &&
                                           filter.until.empty() ? "" : " match the filters")
              << " in " << path << "\n";
    return kExitOk;
  }
  std::vector<std::vector<std::string>> rows = {
      {"ID", "STARTED (UTC)", "TRAINEE", "SCENARIO", "STATUS", "DURATION", "TOTAL"}};
  if (remote) rows[0].push_back("STATION");
  bool untrusted = false;
  for (const SessionRow& s : sessions) {
    std::string total = "-";
    if (s.has_score) {
      total = Fixed(s.total, 1);
      if (!s.trustworthy) {
        total += " !";
        untrusted = true;
      }
    }
    rows.push_back({remote ? s.uuid.substr(0, 8) : std::to_string(s.id), ShortTime(s.started), s.trainee, s.scenario,
                    curriculum::SessionStatusName(s.status), Fixed(s.duration_s, 1) + " s", total});
    if (remote) rows.back().push_back(s.station);
  }
  PrintTable(rows, "");
  if (untrusted) std::cout << "! not trustworthy (see pliant db show SESSION)\n";
  if (remote) std::cout << "(IDs are the first 8 digits of each session's UUID: pliant db --server ... show ID)\n";
  return kExitOk;
}

int PrintShow(const SessionRow& s, const std::vector<EventRow>& events, const std::string& path, bool as_json);

int RunShow(Database* db, const std::string& path, const std::string& id_text, bool as_json) {
  std::int64_t id = 0;
  if (!ParseInteger(id_text, &id) || id < 1) return Usage("SESSION must be a session id, an integer >= 1 (got \"" + id_text + "\")");
  SessionRow s;
  if (core::Status st = db->GetSession(id, &s); !st.ok())
    return Fail("session " + std::to_string(id) + ": " + st.message() + " (in " + path + ")");
  std::vector<EventRow> events;
  if (core::Status st = db->ListEvents(id, &events); !st.ok()) return Fail(st.message());
  return PrintShow(s, events, path, as_json);
}

// The session's name in messages and titles: its id on the station, its UUID on the server.
std::string SessionName(const SessionRow& s) { return s.id > 0 ? std::to_string(s.id) : s.uuid; }

int PrintShow(const SessionRow& s, const std::vector<EventRow>& events, const std::string& path, bool as_json) {
  const std::string id = SessionName(s);
  std::vector<std::string> warnings;
  std::string error;
  const json breakdown = ParseStored(s.breakdown_json, "the stored score breakdown", &error);
  if (!error.empty()) warnings.push_back(error);
  error.clear();
  const json quality = ParseStored(s.quality_json, "the stored quality stamp", &error);
  if (!error.empty()) warnings.push_back(error);

  if (as_json) {
    json ev = json::array();
    for (const EventRow& e : events) ev.push_back(EventJson(e));
    const json out = {{"database", path},
                      {"session", SessionJson(s)},
                      {"breakdown", breakdown},
                      {"quality", quality},
                      {"events", ev},
                      {"recording", {{"ticks", s.recorded_ticks}, {"chunks", s.chunks}}},
                      {"warnings", warnings}};
    std::cout << JsonText(out, 2) << "\n";
    return kExitOk;
  }
  for (const std::string& w : warnings) std::cerr << "pliant db: warning: session " << id << ": " << w << "\n";
  // The session row.
  std::cout << "session " << id << ": " << s.scenario << " by " << s.trainee << "\n";
  PrintTable({{"status", curriculum::SessionStatusName(s.status)},
              {"started", ShortTime(s.started) + " UTC"},
              {"ended", s.ended.empty() ? "-" : ShortTime(s.ended) + " UTC"},
              {"device", s.device + ", " + (s.realtime ? "real time" : "virtual time") + ", " +
                             Fixed(s.rate_hz, 0) + " Hz"},
              {"script", s.script.empty() ? "- (live device)" : s.script},
              {"run", std::to_string(s.ticks) + " ticks, " + Fixed(s.duration_s, 3) + " s"},
              {"scenario hash", s.scenario_hash},
              {"uuid", s.uuid.empty() ? "-" : s.uuid},
              {"station", s.station.empty() ? "this one" : s.station}},
             "  ");
  // Score.
  if (!s.has_score) {
    std::cout << "score: none (the session is " << curriculum::SessionStatusName(s.status) << ")\n";
  } else {
    std::cout << "score: " << Fixed(s.total, 1) << " / 100"
              << (s.trustworthy ? " (trustworthy)" : " - NOT TRUSTWORTHY") << "\n";
    std::vector<std::vector<std::string>> rows;
    for (const char* c : kComponents)
      if (const json* v = Component(breakdown, c)) rows.push_back({c, Fixed(v->get<double>(), 3)});
    PrintTable(rows, "  ");
    if (breakdown.is_object()) {
      std::cout << "  targets " << Number(breakdown, "targets_reached") << " / " << Number(breakdown, "targets_total")
                << ", completed " << (breakdown.value("completed", false) ? "yes" : "no") << " at "
                << Fixed(Number(breakdown, "completion_time_s"), 2) << " s\n"
                << "  in band " << Fixed(Number(breakdown, "time_in_band_s"), 2) << " s of "
                << Fixed(Number(breakdown, "time_in_contact_s"), 2) << " s in contact; overshoots "
                << Number(breakdown, "overshoot_count") << ", peak " << Fixed(Number(breakdown, "peak_force_n"), 3)
                << " N; forbidden contacts " << Number(breakdown, "forbidden_contacts") << "\n"
                << "  path " << Fixed(Number(breakdown, "path_length_m") * 1e3, 1) << " mm, rms deviation "
                << Fixed(Number(breakdown, "rms_deviation_m") * 1e3, 2) << " mm, log dimensionless jerk "
                << Fixed(Number(breakdown, "log_dimensionless_jerk"), 2) << "\n";
      if (breakdown.contains("targets_missed") && breakdown["targets_missed"].is_array() &&
          !breakdown["targets_missed"].empty()) {
        std::string missed;
        for (const json& m : breakdown["targets_missed"]) missed += (missed.empty() ? "" : ", ") + m.get<std::string>();
        std::cout << "  missed: " << missed << "\n";
      }
    }
  }
  // Quality stamp.
  if (quality.is_object()) {
    std::cout << "quality: " << (quality.value("trustworthy", true) ? "trustworthy" : "NOT TRUSTWORTHY");
    if (quality.contains("reasons") && quality["reasons"].is_array()) {
      std::string reasons;
      for (const json& r : quality["reasons"]) reasons += (reasons.empty() ? "" : "; ") + r.get<std::string>();
      if (!reasons.empty()) std::cout << " (" << reasons << ")";
    }
    std::cout << "\n";
    PrintTable({{"pliant", quality.value("pliant_version", std::string("-"))},
                {"device", quality.value("device", std::string("-")) + ", " +
                               (quality.value("realtime", false) ? "real time" : "virtual time") + ", " +
                               Fixed(Number(quality, "rate_hz"), 0) + " Hz"},
                {"ticks", Fixed(Number(quality, "ticks"), 0)},
                {"overruns", Fixed(Number(quality, "overruns"), 0)},
                {"safety events", Fixed(Number(quality, "safety_events"), 0)},
                {"samples dropped", Fixed(Number(quality, "samples_dropped"), 0)},
                {"scenario hash", quality.value("scenario_hash", std::string("-"))}},
               "  ");
  }
  // Events.
  std::cout << "events: " << events.size() << "\n";
  if (!events.empty()) {
    std::vector<std::vector<std::string>> rows = {{"TIME", "KIND", "DURATION", "VALUE", "DETAIL"}};
    for (const EventRow& e : events)
      rows.push_back({Fixed(e.time_s, 3) + " s", e.kind, e.duration_s > 0.0 ? Fixed(e.duration_s, 3) + " s" : "-",
                      EventValue(e), e.detail});
    PrintTable(rows, "  ");
  }
  // Recording.
  std::cout << "recording: " << s.recorded_ticks << " ticks in " << s.chunks << " chunks\n";
  return kExitOk;
}

}  // namespace

// The same three commands against the classroom server, for the signed-in account.
int RunRemote(const DbArgs& a) {
  std::unique_ptr<curriculum::ClassroomServer> server;
  if (const int code = ConnectForCommand("db", a.server, a.user, a.password_file, &server); code >= 0) return code;
  const std::string where = "server " + server->describe();
  if (a.command == "trainees") {
    std::vector<TraineeRow> trainees;
    if (core::Status s = server->ListTrainees(&trainees); !s.ok()) return Fail(s.message());
    if (a.json) {
      json list = json::array();
      for (const TraineeRow& t : trainees) list.push_back({{"name", t.name}, {"cohort", t.cohort}, {"created", t.created}});
      std::cout << JsonText(json{{"server", server->describe()}, {"trainees", list}}, 2) << "\n";
      return kExitOk;
    }
    if (trainees.empty()) {
      std::cout << "no trainees this account may see on " << where << "\n";
      return kExitOk;
    }
    std::vector<std::vector<std::string>> rows = {{"NAME", "COHORT"}};
    for (const TraineeRow& t : trainees) rows.push_back({t.name, t.cohort.empty() ? "-" : t.cohort});
    PrintTable(rows, "");
    return kExitOk;
  }
  if (a.command == "sessions") {
    std::vector<SessionRow> sessions;
    if (core::Status s = server->ListSessions(a.filter, a.cohort, &sessions); !s.ok()) return Fail(s.message());
    return PrintSessions(sessions, where, a.filter, a.json);
  }
  SessionRow s;
  if (core::Status st = server->GetSession(a.session, &s, nullptr); !st.ok()) return Fail(st.message());
  std::vector<EventRow> events;
  if (core::Status st = server->ListEvents(s.uuid, &events); !st.ok()) return Fail(st.message());
  return PrintShow(s, events, where, a.json);
}

int RunDbCommand(const std::vector<std::string>& args) {
  DbArgs a;
  if (const int code = ParseArgs(args, &a); code >= 0) return code;
  if (a.remote) return RunRemote(a);
  std::unique_ptr<Database> db;
  std::string path;
  if (const int code = OpenExisting(a.db, &db, &path); code >= 0) return code;
  if (a.command == "trainees") return RunTrainees(db.get(), path, a.json);
  if (a.command == "sessions") return RunSessions(db.get(), path, a.filter, a.json);
  return RunShow(db.get(), path, a.session, a.json);
}

}  // namespace pliant::app
