#include "pliant/curriculum/database.h"

#include <algorithm>
#include <signal.h>
#include <sqlite3.h>
#include <sys/types.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cmath>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <system_error>

#include "pliant/curriculum/recording.h"
#include "sqlite_util.h"

namespace pliant::curriculum {
namespace {

namespace fs = std::filesystem;
using internal::Exec;
using internal::SqliteError;
using internal::Statement;
using internal::Transaction;

// PRAGMA application_id of a Pliant database: 'PLNT'.
constexpr std::int32_t kApplicationId = 0x504C4E54;
// Longest trainee / instructor name and cohort (characters, i.e. Unicode code points).
constexpr int kMaxNameChars = 100;
// Page size of a new database (bytes; SQLite's default is 4096).
constexpr int kPageBytes = 16384;

// Schema v1 (docs/DATABASE.md). Created by the 0 -> 1 migration in one transaction.
constexpr const char* kSchemaV1 = R"sql(
CREATE TABLE trainees(
  id INTEGER PRIMARY KEY,
  name TEXT NOT NULL UNIQUE,
  cohort TEXT NOT NULL DEFAULT '',
  created TEXT NOT NULL);
CREATE TABLE instructors(
  id INTEGER PRIMARY KEY,
  name TEXT NOT NULL UNIQUE,
  created TEXT NOT NULL);
CREATE TABLE scenarios(
  id INTEGER PRIMARY KEY,
  name TEXT NOT NULL,
  hash TEXT NOT NULL UNIQUE,
  title TEXT NOT NULL DEFAULT '',
  type TEXT NOT NULL DEFAULT '',
  content TEXT NOT NULL,
  scene_content TEXT NOT NULL DEFAULT '',
  source TEXT NOT NULL DEFAULT '',
  added TEXT NOT NULL);
CREATE INDEX scenarios_name ON scenarios(name);
CREATE TABLE sessions(
  id INTEGER PRIMARY KEY,
  trainee_id INTEGER NOT NULL REFERENCES trainees(id),
  scenario_id INTEGER NOT NULL REFERENCES scenarios(id),
  instructor_id INTEGER REFERENCES instructors(id),
  started TEXT NOT NULL,
  ended TEXT,
  status TEXT NOT NULL CHECK(status IN ('recording', 'completed', 'aborted', 'interrupted')),
  device TEXT NOT NULL DEFAULT '',
  realtime INTEGER NOT NULL DEFAULT 0,
  rate_hz REAL NOT NULL CHECK(rate_hz > 0),
  script TEXT NOT NULL DEFAULT '',
  ticks INTEGER NOT NULL DEFAULT 0,
  duration_s REAL NOT NULL DEFAULT 0,
  pid INTEGER,
  pid_start INTEGER,
  settings TEXT NOT NULL DEFAULT '',
  run_json TEXT NOT NULL DEFAULT '');
CREATE INDEX sessions_trainee ON sessions(trainee_id, started);
CREATE INDEX sessions_scenario ON sessions(scenario_id, started);
CREATE INDEX sessions_status ON sessions(status);
CREATE TABLE scores(
  session_id INTEGER PRIMARY KEY REFERENCES sessions(id),
  total REAL NOT NULL CHECK(total >= 0 AND total <= 100),
  breakdown_json TEXT NOT NULL,
  quality_json TEXT NOT NULL,
  trustworthy INTEGER NOT NULL);
CREATE TABLE events(
  id INTEGER PRIMARY KEY,
  session_id INTEGER NOT NULL REFERENCES sessions(id),
  kind TEXT NOT NULL,
  time_s REAL NOT NULL,
  duration_s REAL NOT NULL,
  value REAL NOT NULL,
  detail TEXT NOT NULL DEFAULT '');
CREATE INDEX events_session ON events(session_id, time_s);
CREATE TABLE recordings(
  session_id INTEGER NOT NULL REFERENCES sessions(id),
  chunk INTEGER NOT NULL CHECK(chunk >= 0),
  first_tick INTEGER NOT NULL CHECK(first_tick >= 0),
  ticks INTEGER NOT NULL CHECK(ticks >= 1),
  data BLOB NOT NULL,
  PRIMARY KEY(session_id, chunk));
)sql";

// A random (version 4) UUID in SQLite's own randomness (sqlite3_randomness: the OS's entropy).
#define PLIANT_SQL_UUID4                                                                        \
  "lower(hex(randomblob(4))) || '-' || lower(hex(randomblob(2))) || '-4' || "                  \
  "substr(lower(hex(randomblob(2))), 2) || '-' || substr('89ab', 1 + (abs(random()) % 4), 1) || " \
  "substr(lower(hex(randomblob(2))), 2) || '-' || lower(hex(randomblob(6)))"

// Schema v2 (issue 16, the classroom): every session gets a globally unique id (so a push to the
// classroom server is idempotent), the station its own id, and `pushes` remembers which sessions
// reached which server (by the server's id) with the recording's SHA-256.
constexpr const char* kSchemaV2 =
    "ALTER TABLE sessions ADD COLUMN uuid TEXT;\n"
    "UPDATE sessions SET uuid = " PLIANT_SQL_UUID4 ";\n"
    "CREATE UNIQUE INDEX sessions_uuid ON sessions(uuid);\n"
    "CREATE TABLE station(id TEXT NOT NULL);\n"
    "INSERT INTO station(id) VALUES (" PLIANT_SQL_UUID4 ");\n"
    "CREATE TABLE pushes(\n"
    "  session_id INTEGER NOT NULL REFERENCES sessions(id),\n"
    "  server TEXT NOT NULL,\n"
    "  pushed TEXT NOT NULL,\n"
    "  sha256 TEXT NOT NULL,\n"
    "  PRIMARY KEY(session_id, server));\n";

// The migrations: kMigrations[v] takes schema v to v + 1.
constexpr const char* kMigrations[] = {kSchemaV1, kSchemaV2};
static_assert(sizeof(kMigrations) / sizeof(kMigrations[0]) == kDatabaseSchemaVersion,
              "one migration per schema version");

// UTC now as ISO 8601 with milliseconds: "2026-12-14T05:01:02.123Z".
std::string NowIso8601() {
  const auto now = std::chrono::system_clock::now();
  const std::time_t seconds = std::chrono::system_clock::to_time_t(now);
  const long ms = static_cast<long>(
      std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()).count() % 1000);
  std::tm tm{};
  gmtime_r(&seconds, &tm);
  char buffer[96];
  std::snprintf(buffer, sizeof(buffer), "%04d-%02d-%02dT%02d:%02d:%02d.%03ldZ", tm.tm_year + 1900,
                tm.tm_mon + 1, tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec, ms < 0 ? 0 : ms);
  return buffer;
}

// Checks a name or cohort: valid UTF-8, min..max code points, no control characters (C0, DEL, C1).
core::Status ValidateText(const std::string& what, const std::string& text, int min_chars) {
  int chars = 0;
  for (std::size_t i = 0; i < text.size();) {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    // Decode one UTF-8 sequence (RFC 3629: at most 4 bytes, no overlongs, no surrogates).
    int length = 0;
    std::uint32_t cp = 0;
    if (c < 0x80) { length = 1; cp = c; }
    else if ((c & 0xE0) == 0xC0) { length = 2; cp = c & 0x1F; }
    else if ((c & 0xF0) == 0xE0) { length = 3; cp = c & 0x0F; }
    else if ((c & 0xF8) == 0xF0) { length = 4; cp = c & 0x07; }
    else return core::Status::Error(what + " is not valid UTF-8 (byte " + std::to_string(i) + ")");
    if (i + static_cast<std::size_t>(length) > text.size())
      return core::Status::Error(what + " is not valid UTF-8 (truncated at byte " + std::to_string(i) + ")");
    for (int k = 1; k < length; ++k) {
      const unsigned char cc = static_cast<unsigned char>(text[i + static_cast<std::size_t>(k)]);
      if ((cc & 0xC0) != 0x80)
        return core::Status::Error(what + " is not valid UTF-8 (byte " + std::to_string(i) + ")");
      cp = (cp << 6) | (cc & 0x3F);
    }
    static const std::uint32_t kMinCp[5] = {0, 0, 0x80, 0x800, 0x10000};
    if (cp < kMinCp[length] || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF))
      return core::Status::Error(what + " is not valid UTF-8 (byte " + std::to_string(i) + ")");
    if (cp < 0x20 || cp == 0x7F || (cp >= 0x80 && cp <= 0x9F))
      return core::Status::Error(what + " must not contain control characters (U+" +
                                 [cp] {
                                   char b[8];
                                   std::snprintf(b, sizeof(b), "%04X", static_cast<unsigned>(cp));
                                   return std::string(b);
                                 }() +
                                 " at byte " + std::to_string(i) + ")");
    i += static_cast<std::size_t>(length);
    ++chars;
  }
  if (chars < min_chars || chars > kMaxNameChars)
    return core::Status::Error(what + " must have " + std::to_string(min_chars) + ".." +
                               std::to_string(kMaxNameChars) + " characters (got " + std::to_string(chars) + ")");
  return core::Status::Ok();
}

// Start time of process `pid` (/proc/PID/stat field 22, clock ticks since boot) and whether it is
// a zombie or dead ('Z'/'X', field 3). False when the file cannot be read or parsed.
bool ReadProcessStart(long pid, std::int64_t* start, bool* zombie) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string line;
  if (!in || !std::getline(in, line)) return false;
  // Field 2 (comm) is in parentheses and may contain spaces: parse after the last ')'.
  const std::size_t close = line.rfind(')');
  if (close == std::string::npos) return false;
  std::istringstream fields(line.substr(close + 1));
  std::string state;
  fields >> state;  // field 3
  std::string field;
  for (int f = 4; f <= 22; ++f) {
    if (!(fields >> field)) return false;
  }
  *zombie = state == "Z" || state == "X";
  char* end = nullptr;
  *start = std::strtoll(field.c_str(), &end, 10);
  return end != nullptr && *end == '\0';
}

// True when process `pid` with start time `start` still runs (a recording session is live).
bool ProcessAlive(std::int64_t pid, std::int64_t start) {
  if (pid <= 0) return false;
  if (kill(static_cast<pid_t>(pid), 0) != 0 && errno != EPERM) return false;
  std::int64_t now_start = 0;
  bool zombie = false;
  // The pid exists but /proc cannot tell its start time: keep the session (never mark a live one).
  if (!ReadProcessStart(static_cast<long>(pid), &now_start, &zombie)) return true;
  return !zombie && now_start == start;
}

// Runs a pragma returning one value as text.
core::Status PragmaText(sqlite3* db, const std::string& pragma, std::string* value) {
  Statement st;
  core::Status s = st.Prepare(db, "PRAGMA " + pragma);
  if (!s.ok()) return s;
  const int rc = st.Step();
  if (rc == SQLITE_ROW) *value = st.Text(0);
  else if (rc == SQLITE_DONE) value->clear();
  else return SqliteError(db, "PRAGMA " + pragma);
  return core::Status::Ok();
}

core::Status PragmaInt(sqlite3* db, const std::string& pragma, std::int64_t* value) {
  std::string text;
  core::Status s = PragmaText(db, pragma, &text);
  if (!s.ok()) return s;
  *value = std::strtoll(text.c_str(), nullptr, 10);
  return core::Status::Ok();
}

// A scenario row of "SELECT id, name, hash, title, type, content, scene_content, source".
ScenarioRow ReadScenarioRow(const Statement& st) {
  ScenarioRow r;
  r.id = st.Int64(0);
  r.name = st.Text(1);
  r.hash = st.Text(2);
  r.title = st.Text(3);
  r.type = st.Text(4);
  r.content = st.Text(5);
  r.scene_content = st.Text(6);
  r.source = st.Text(7);
  return r;
}

}  // namespace

const char* SessionStatusName(SessionStatus status) {
  switch (status) {
    case SessionStatus::kRecording: return "recording";
    case SessionStatus::kCompleted: return "completed";
    case SessionStatus::kAborted: return "aborted";
    case SessionStatus::kInterrupted: return "interrupted";
  }
  return "recording";
}

bool ParseSessionStatus(const std::string& name, SessionStatus* out) {
  for (SessionStatus s : {SessionStatus::kRecording, SessionStatus::kCompleted, SessionStatus::kAborted,
                          SessionStatus::kInterrupted}) {
    if (name == SessionStatusName(s)) {
      *out = s;
      return true;
    }
  }
  return false;
}

struct Database::Impl {
  sqlite3* db = nullptr;
  std::string path;
  int schema_version = 0;
  int interrupted_on_open = 0;
  Statement append_chunk;  // cached: the recorder's hot statement

  ~Impl() {
    append_chunk = Statement();
    if (db != nullptr) sqlite3_close_v2(db);
  }
  // "PATH: context" errors.
  core::Status Error(const std::string& message) const { return core::Status::Error(path + ": " + message); }
  core::Status Sql(const std::string& context) const { return SqliteError(db, path + ": " + context); }

  core::Status CheckIdentity(bool create, bool* fresh);
  core::Status CheckSchema();
  core::Status Migrate();
  core::Status MarkInterrupted();
  core::Status ReadSessions(const std::string& where, const std::vector<std::string>& text_args,
                            std::int64_t id_arg, std::vector<SessionRow>* out);
};

Database::Database() : impl_(std::make_unique<Impl>()) {}
Database::~Database() = default;

std::string Database::DefaultPath() {
  // XDG Base Directory Specification: $XDG_DATA_HOME if set and absolute, else $HOME/.local/share.
  const char* xdg = std::getenv("XDG_DATA_HOME");
  if (xdg != nullptr && xdg[0] == '/') return (fs::path(xdg) / "pliant" / "pliant.db").string();
  const char* home = std::getenv("HOME");
  const fs::path base = home != nullptr && home[0] != '\0' ? fs::path(home) : fs::path(".");
  return (base / ".local" / "share" / "pliant" / "pliant.db").string();
}

// Read-only checks before anything writes: the file is SQLite, ours (or empty and new), and not
// from a newer build. A foreign or garbage file is left byte for byte as it was.
core::Status Database::Impl::CheckIdentity(bool create, bool* fresh) {
  std::int64_t app_id = 0, version = 0, objects = 0;
  std::string text;
  if (!PragmaText(db, "application_id", &text).ok()) {
    const int code = sqlite3_errcode(db);
    if (code == SQLITE_NOTADB) return Error(std::string("not a Pliant database: ") + sqlite3_errmsg(db));
    return Sql("reading the header");
  }
  app_id = std::strtoll(text.c_str(), nullptr, 10);
  core::Status s = PragmaInt(db, "user_version", &version);
  if (!s.ok()) return Error(s.message());
  {
    Statement st;
    s = st.Prepare(db, "SELECT count(*) FROM sqlite_master");
    if (!s.ok()) return Error(s.message());
    if (st.Step() != SQLITE_ROW) return Sql("reading the schema");
    objects = st.Int64(0);
  }
  *fresh = app_id == 0 && version == 0 && objects == 0;
  if (*fresh) {
    if (!create) return Error("not a Pliant database (an empty SQLite file; open it with create to initialise)");
    return core::Status::Ok();
  }
  if (static_cast<std::int32_t>(app_id) != kApplicationId) {
    char b[64];
    std::snprintf(b, sizeof(b), "application_id 0x%08X, expected 0x%08X",
                  static_cast<unsigned>(static_cast<std::uint32_t>(app_id)), static_cast<unsigned>(kApplicationId));
    return Error(std::string("not a Pliant database (") + b + ")");
  }
  if (version > kDatabaseSchemaVersion)
    return Error("schema version " + std::to_string(version) + " is newer than this build's " +
                 std::to_string(kDatabaseSchemaVersion) + " (use a newer Pliant)");
  if (version < 0) return Error("schema version " + std::to_string(version) + " is invalid");
  return core::Status::Ok();
}

// Migrations by user_version, each in one transaction (re-reading the version inside it, so two
// processes opening a new file at once migrate it once).
core::Status Database::Impl::Migrate() {
  for (;;) {
    // Read-only first: an up-to-date file takes no write lock (a reader opening while a recorder
    // writes never waits).
    std::int64_t version = 0;
    core::Status s = PragmaInt(db, "user_version", &version);
    if (!s.ok()) return Error(s.message());
    if (version == kDatabaseSchemaVersion) {
      schema_version = static_cast<int>(version);
      return core::Status::Ok();
    }
    Transaction tx(db);
    s = tx.Begin(path + ": migrating");
    if (!s.ok()) return s;
    s = PragmaInt(db, "user_version", &version);
    if (!s.ok()) return Error(s.message());
    if (version > kDatabaseSchemaVersion)
      return Error("schema version " + std::to_string(version) + " is newer than this build's " +
                   std::to_string(kDatabaseSchemaVersion));
    if (version == kDatabaseSchemaVersion) continue;  // another process migrated meanwhile
    if (version < 0 || version >= kDatabaseSchemaVersion)
      return Error("no migration from schema version " + std::to_string(version));
    // v -> v + 1 (0 -> 1 creates everything and stamps the application id).
    const std::string next = std::to_string(version + 1);
    s = Exec(db, kMigrations[version], path + ": migrating to schema v" + next);
    if (!s.ok()) return s;
    s = Exec(db,
             (version == 0 ? "PRAGMA application_id = " + std::to_string(kApplicationId) + "; " : std::string()) +
                 "PRAGMA user_version = " + next,
             path + ": stamping schema v" + next);
    if (!s.ok()) return s;
    s = tx.Commit(path + ": migrating");
    if (!s.ok()) return s;
  }
}

// Every table and column of this build's schema is in the file (issue 14, item 8: a file with a
// table dropped by another tool failed later, on the first query, with the raw SQL text as the
// message and no path). The expected schema is this build's own migrations run on an in-memory
// database, so the check cannot drift from them; extra tables and columns are allowed.
core::Status Database::Impl::CheckSchema() {
  sqlite3* ref = nullptr;
  if (sqlite3_open_v2(":memory:", &ref, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr) !=
      SQLITE_OK) {
    if (ref != nullptr) sqlite3_close(ref);
    return Error("checking the schema: cannot open an in-memory database");
  }
  struct Closer {
    sqlite3* db;
    ~Closer() { sqlite3_close(db); }
  } closer{ref};
  core::Status s;
  for (const char* migration : kMigrations) {
    s = Exec(ref, migration, "checking the schema");
    if (!s.ok()) return Error(s.message());
  }
  auto columns = [](sqlite3* db, const std::string& table, std::vector<std::string>* out) {
    out->clear();
    Statement st;
    core::Status ps = st.Prepare(db, "SELECT name FROM pragma_table_info(?1)");
    if (!ps.ok()) return ps;
    st.Bind(1, table);
    while (st.Step() == SQLITE_ROW) out->push_back(st.Text(0));
    return core::Status::Ok();
  };
  Statement tables;
  s = tables.Prepare(ref, "SELECT name FROM sqlite_master WHERE type = 'table' ORDER BY name");
  if (!s.ok()) return Error(s.message());
  std::vector<std::string> want, have;
  while (tables.Step() == SQLITE_ROW) {
    const std::string table = tables.Text(0);
    s = columns(ref, table, &want);
    if (!s.ok()) return Error(s.message());
    s = columns(db, table, &have);
    if (!s.ok()) return Error(s.message());
    const std::string damaged = " (the file is damaged, or another tool changed it)";
    if (have.empty()) {
      return Error("not a complete Pliant database: table \"" + table + "\" is missing" + damaged);
    }
    for (const std::string& c : want) {
      if (std::find(have.begin(), have.end(), c) == have.end()) {
        return Error("not a complete Pliant database: column \"" + table + "." + c +
                     "\" is missing" + damaged);
      }
    }
  }
  return core::Status::Ok();
}

// Marks "recording" sessions whose process is gone as "interrupted" (ticks = recorded ticks).
core::Status Database::Impl::MarkInterrupted() {
  interrupted_on_open = 0;
  // Read-only scan first: with no dead session nothing takes the write lock.
  std::vector<std::int64_t> dead;
  {
    Statement st;
    core::Status s = st.Prepare(db, "SELECT id, pid, pid_start FROM sessions WHERE status = 'recording'");
    if (!s.ok()) return s;
    int rc;
    while ((rc = st.Step()) == SQLITE_ROW) {
      if (st.IsNull(1) || !ProcessAlive(st.Int64(1), st.Int64(2))) dead.push_back(st.Int64(0));
    }
    if (rc != SQLITE_DONE) return Sql("reading recording sessions");
  }
  if (dead.empty()) return core::Status::Ok();
  // One transaction; "AND status = 'recording'" makes a concurrent Open() marking the same
  // session count it once.
  Transaction tx(db);
  core::Status s = tx.Begin(path + ": marking interrupted sessions");
  if (!s.ok()) return s;
  Statement up;
  s = up.Prepare(db,
                 "UPDATE sessions SET status = 'interrupted', "
                 "ticks = (SELECT coalesce(sum(ticks), 0) FROM recordings WHERE session_id = ?1), "
                 "duration_s = (SELECT coalesce(sum(ticks), 0) FROM recordings WHERE session_id = ?1) / rate_hz "
                 "WHERE id = ?1 AND status = 'recording'");
  if (!s.ok()) return s;
  int marked = 0;
  for (std::int64_t id : dead) {
    up.Reset();
    up.Bind(1, id);
    s = up.Run(path + ": marking session " + std::to_string(id) + " interrupted");
    if (!s.ok()) return s;
    marked += sqlite3_changes(db);
  }
  s = tx.Commit(path + ": marking interrupted sessions");
  if (s.ok()) interrupted_on_open = marked;
  return s;
}

core::Status Database::Open(const std::string& path, bool create, std::unique_ptr<Database>* out) {
  out->reset();
  if (path.empty()) return core::Status::Error("database path is empty");
  std::unique_ptr<Database> d(new Database());
  Impl& m = *d->impl_;
  m.path = path;
  // The file (and, when creating, its directory).
  std::error_code ec;
  const bool exists = fs::exists(path, ec);
  if (!exists) {
    if (!create) return core::Status::Error("no database at " + path);
    const fs::path parent = fs::path(path).parent_path();
    if (!parent.empty()) {
      fs::create_directories(parent, ec);
      if (ec) return core::Status::Error(path + ": cannot create directory " + parent.string() + ": " + ec.message());
    }
  } else if (fs::is_directory(path, ec)) {
    return core::Status::Error(path + ": is a directory, not a database file");
  }
  const int flags = SQLITE_OPEN_READWRITE | SQLITE_OPEN_NOMUTEX | (create ? SQLITE_OPEN_CREATE : 0);
  if (sqlite3_open_v2(path.c_str(), &m.db, flags, nullptr) != SQLITE_OK) {
    core::Status s = m.db != nullptr ? m.Sql("opening") : core::Status::Error(path + ": cannot open (out of memory)");
    return s;
  }
  sqlite3_extended_result_codes(m.db, 1);
  sqlite3_busy_timeout(m.db, 5000);
  // Identity and version first, read-only: a foreign file is never touched.
  bool fresh = false;
  core::Status s = m.CheckIdentity(create, &fresh);
  if (!s.ok()) return s;
  // A new file gets 16 KiB pages before its first write: a 100-tick chunk (37.6 KB) then spans 3
  // overflow pages instead of 10, which measured 1.5x the insert rate (docs/DATABASE.md).
  if (fresh) {
    s = Exec(m.db, "PRAGMA page_size = " + std::to_string(kPageBytes), path + ": setting the page size");
    if (!s.ok()) return s;
  }
  // Connection settings (design note in database.h).
  std::string mode;
  s = PragmaText(m.db, "journal_mode = WAL", &mode);
  if (!s.ok()) return m.Error(s.message());
  if (mode != "wal") return m.Error("cannot use the WAL journal (journal_mode is \"" + mode + "\")");
  s = Exec(m.db, "PRAGMA foreign_keys = ON; PRAGMA synchronous = NORMAL; PRAGMA busy_timeout = 5000",
           path + ": setting pragmas");
  if (!s.ok()) return s;
  s = m.Migrate();
  if (!s.ok()) return s;
  s = m.CheckSchema();
  if (!s.ok()) return s;
  s = m.MarkInterrupted();
  if (!s.ok()) return s;
  *out = std::move(d);
  return core::Status::Ok();
}

const std::string& Database::path() const { return impl_->path; }
int Database::schema_version() const { return impl_->schema_version; }
int Database::interrupted_on_open() const { return impl_->interrupted_on_open; }
sqlite3* Database::handle() { return impl_->db; }

core::Status Database::IntegrityCheck(std::string* result) {
  Statement st;
  core::Status s = st.Prepare(impl_->db, "PRAGMA integrity_check");
  if (!s.ok()) return s;
  result->clear();
  int rc;
  while ((rc = st.Step()) == SQLITE_ROW) {
    if (!result->empty()) *result += "; ";
    *result += st.Text(0);
  }
  if (rc != SQLITE_DONE) return impl_->Sql("integrity_check");
  return core::Status::Ok();
}

// ---- Trainees and instructors -------------------------------------------------------------

core::Status Database::FindTrainee(const std::string& name, TraineeRow* out, bool* found) {
  *found = false;
  Statement st;
  core::Status s = st.Prepare(impl_->db, "SELECT id, name, cohort, created FROM trainees WHERE name = ?1");
  if (!s.ok()) return s;
  st.Bind(1, name);
  const int rc = st.Step();
  if (rc == SQLITE_ROW) {
    out->id = st.Int64(0);
    out->name = st.Text(1);
    out->cohort = st.Text(2);
    out->created = st.Text(3);
    *found = true;
  } else if (rc != SQLITE_DONE) {
    return impl_->Sql("finding trainee \"" + name + "\"");
  }
  return core::Status::Ok();
}

core::Status ValidateTraineeName(const std::string& name, const std::string& cohort) {
  core::Status s = ValidateText("trainee name \"" + name + "\"", name, 1);
  if (!s.ok()) return s;
  return ValidateText("cohort \"" + cohort + "\"", cohort, 0);
}

core::Status Database::FindOrAddTrainee(const std::string& name, const std::string& cohort, TraineeRow* out) {
  core::Status s = ValidateTraineeName(name, cohort);
  if (!s.ok()) return s;
  Transaction tx(impl_->db);
  s = tx.Begin(impl_->path + ": adding trainee");
  if (!s.ok()) return s;
  bool found = false;
  s = FindTrainee(name, out, &found);
  if (!s.ok()) return s;
  if (!found) {
    Statement ins;
    s = ins.Prepare(impl_->db, "INSERT INTO trainees(name, cohort, created) VALUES (?1, ?2, ?3)");
    if (!s.ok()) return s;
    out->name = name;
    out->cohort = cohort;
    out->created = NowIso8601();
    ins.Bind(1, name);
    ins.Bind(2, cohort);
    ins.Bind(3, out->created);
    s = ins.Run(impl_->path + ": adding trainee \"" + name + "\"");
    if (!s.ok()) return s;
    out->id = sqlite3_last_insert_rowid(impl_->db);
  } else if (!cohort.empty() && cohort != out->cohort) {
    Statement up;
    s = up.Prepare(impl_->db, "UPDATE trainees SET cohort = ?1 WHERE id = ?2");
    if (!s.ok()) return s;
    up.Bind(1, cohort);
    up.Bind(2, out->id);
    s = up.Run(impl_->path + ": updating the cohort of \"" + name + "\"");
    if (!s.ok()) return s;
    out->cohort = cohort;
  }
  return tx.Commit(impl_->path + ": adding trainee");
}

core::Status Database::ListTrainees(std::vector<TraineeRow>* out) {
  out->clear();
  Statement st;
  core::Status s = st.Prepare(impl_->db, "SELECT id, name, cohort, created FROM trainees ORDER BY name, id");
  if (!s.ok()) return s;
  int rc;
  while ((rc = st.Step()) == SQLITE_ROW) {
    out->push_back({st.Int64(0), st.Text(1), st.Text(2), st.Text(3)});
  }
  if (rc != SQLITE_DONE) return impl_->Sql("listing trainees");
  return core::Status::Ok();
}

core::Status Database::FindOrAddInstructor(const std::string& name, std::int64_t* id) {
  core::Status s = ValidateText("instructor name \"" + name + "\"", name, 1);
  if (!s.ok()) return s;
  Statement ins;
  s = ins.Prepare(impl_->db, "INSERT INTO instructors(name, created) VALUES (?1, ?2) ON CONFLICT(name) DO NOTHING");
  if (!s.ok()) return s;
  ins.Bind(1, name);
  ins.Bind(2, NowIso8601());
  s = ins.Run(impl_->path + ": adding instructor \"" + name + "\"");
  if (!s.ok()) return s;
  Statement st;
  s = st.Prepare(impl_->db, "SELECT id FROM instructors WHERE name = ?1");
  if (!s.ok()) return s;
  st.Bind(1, name);
  if (st.Step() != SQLITE_ROW) return impl_->Sql("finding instructor \"" + name + "\"");
  *id = st.Int64(0);
  return core::Status::Ok();
}

// ---- Scenarios ---------------------------------------------------------------------------

core::Status Database::UpsertScenario(const ScenarioRow& row, std::int64_t* id) {
  if (row.hash.empty()) return core::Status::Error("scenario \"" + row.name + "\": hash is empty");
  if (row.name.empty()) return core::Status::Error("scenario with hash " + row.hash + ": name is empty");
  // The content is immutable per hash: an existing row is kept as it is.
  Statement ins;
  core::Status s = ins.Prepare(impl_->db,
                               "INSERT INTO scenarios(name, hash, title, type, content, scene_content, source, added) "
                               "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8) ON CONFLICT(hash) DO NOTHING");
  if (!s.ok()) return s;
  ins.Bind(1, row.name);
  ins.Bind(2, row.hash);
  ins.Bind(3, row.title);
  ins.Bind(4, row.type);
  ins.Bind(5, row.content);
  ins.Bind(6, row.scene_content);
  ins.Bind(7, row.source);
  ins.Bind(8, NowIso8601());
  s = ins.Run(impl_->path + ": adding scenario \"" + row.name + "\"");
  if (!s.ok()) return s;
  Statement st;
  s = st.Prepare(impl_->db, "SELECT id FROM scenarios WHERE hash = ?1");
  if (!s.ok()) return s;
  st.Bind(1, row.hash);
  if (st.Step() != SQLITE_ROW) return impl_->Sql("finding scenario " + row.hash);
  *id = st.Int64(0);
  return core::Status::Ok();
}

core::Status Database::GetScenario(std::int64_t id, ScenarioRow* out) {
  Statement st;
  core::Status s = st.Prepare(impl_->db,
                              "SELECT id, name, hash, title, type, content, scene_content, source "
                              "FROM scenarios WHERE id = ?1");
  if (!s.ok()) return s;
  st.Bind(1, id);
  const int rc = st.Step();
  if (rc == SQLITE_DONE) return impl_->Error("no scenario " + std::to_string(id));
  if (rc != SQLITE_ROW) return impl_->Sql("reading scenario " + std::to_string(id));
  *out = ReadScenarioRow(st);
  return core::Status::Ok();
}

// ---- Sessions ----------------------------------------------------------------------------

core::Status Database::BeginSession(const SessionStart& start, std::int64_t* id) {
  if (!(std::isfinite(start.rate_hz) && start.rate_hz > 0.0))
    return core::Status::Error("session: rate_hz must be finite and > 0 (got " + std::to_string(start.rate_hz) + ")");
  std::int64_t pid_start = 0;
  bool zombie = false;
  if (!ReadProcessStart(static_cast<long>(getpid()), &pid_start, &zombie))
    return core::Status::Error("session: cannot read /proc/self/stat (the start time that marks a live recording)");
  Transaction tx(impl_->db);
  core::Status s = tx.Begin(impl_->path + ": beginning a session");
  if (!s.ok()) return s;
  // Clear messages for missing references (the foreign keys would only say "constraint failed").
  struct Ref {
    const char* table;
    const char* what;
    std::int64_t id;
  };
  for (const Ref& ref : {Ref{"trainees", "trainee", start.trainee_id}, Ref{"scenarios", "scenario", start.scenario_id}}) {
    Statement st;
    s = st.Prepare(impl_->db, std::string("SELECT 1 FROM ") + ref.table + " WHERE id = ?1");
    if (!s.ok()) return s;
    st.Bind(1, ref.id);
    if (st.Step() != SQLITE_ROW)
      return impl_->Error(std::string("session: no ") + ref.what + " " + std::to_string(ref.id));
  }
  Statement ins;
  s = ins.Prepare(impl_->db,
                  "INSERT INTO sessions(trainee_id, scenario_id, started, status, device, realtime, rate_hz, script, "
                  "pid, pid_start, settings, uuid) VALUES (?1, ?2, ?3, 'recording', ?4, ?5, ?6, ?7, ?8, ?9, ?10, "
                  PLIANT_SQL_UUID4 ")");
  if (!s.ok()) return s;
  ins.Bind(1, start.trainee_id);
  ins.Bind(2, start.scenario_id);
  ins.Bind(3, NowIso8601());
  ins.Bind(4, start.device);
  ins.Bind(5, start.realtime ? 1 : 0);
  ins.Bind(6, start.rate_hz);
  ins.Bind(7, start.script);
  ins.Bind(8, static_cast<std::int64_t>(getpid()));
  ins.Bind(9, pid_start);
  ins.Bind(10, start.settings_json);
  s = ins.Run(impl_->path + ": beginning a session");
  if (!s.ok()) return s;
  *id = sqlite3_last_insert_rowid(impl_->db);
  return tx.Commit(impl_->path + ": beginning a session");
}

core::Status Database::AppendChunk(std::int64_t session_id, std::int64_t chunk, std::int64_t first_tick, int ticks,
                                   const std::vector<std::uint8_t>& blob) {
  const std::string where = "session " + std::to_string(session_id) + " chunk " + std::to_string(chunk);
  // The blob must be a well-formed chunk of exactly `ticks` records (bad input writes no row).
  if (ticks < 1 || ticks > kMaxChunkTicks)
    return core::Status::Error(where + ": ticks must be in 1.." + std::to_string(kMaxChunkTicks) + " (got " +
                               std::to_string(ticks) + ")");
  if (chunk < 0 || first_tick < 0)
    return core::Status::Error(where + ": chunk and first_tick must be >= 0");
  if (core::Status s = CheckChunkShape(blob.data(), blob.size(), ticks, where); !s.ok()) return s;
  Impl& m = *impl_;
  if (!m.append_chunk.prepared()) {
    core::Status s = m.append_chunk.Prepare(
        m.db, "INSERT INTO recordings(session_id, chunk, first_tick, ticks, data) VALUES (?1, ?2, ?3, ?4, ?5)");
    if (!s.ok()) return s;
  }
  Statement& st = m.append_chunk;
  st.Reset();
  st.Bind(1, session_id);
  st.Bind(2, chunk);
  st.Bind(3, first_tick);
  st.Bind(4, ticks);
  st.BindBlob(5, blob);
  const int rc = st.Step();
  core::Status s = rc == SQLITE_DONE ? core::Status::Ok() : m.Sql("appending " + where);
  st.Reset();  // release the blob binding and end the statement (autocommit transaction)
  return s;
}

core::Status Database::FinishSession(std::int64_t session_id, const SessionEnd& end) {
  const std::string where = "session " + std::to_string(session_id);
  // Validate everything first (clear messages); the transaction guards what the database checks.
  if (end.status == SessionStatus::kRecording)
    return core::Status::Error(where + ": cannot finish with status \"recording\"");
  if (end.ticks < 0) return core::Status::Error(where + ": ticks must be >= 0");
  if (!(std::isfinite(end.duration_s) && end.duration_s >= 0.0))
    return core::Status::Error(where + ": duration_s must be finite and >= 0");
  if (end.has_score && !(std::isfinite(end.total) && end.total >= 0.0 && end.total <= 100.0))
    return core::Status::Error(where + ": score total must be in 0..100 (got " + std::to_string(end.total) + ")");
  for (std::size_t i = 0; i < end.events.size(); ++i) {
    const EventRow& e = end.events[i];
    if (e.kind.empty() || !std::isfinite(e.time_s) || !std::isfinite(e.duration_s) || !std::isfinite(e.value))
      return core::Status::Error(where + ": event " + std::to_string(i) +
                                 " needs a kind and finite time_s, duration_s and value");
  }
  Impl& m = *impl_;
  Transaction tx(m.db);
  core::Status s = tx.Begin(m.path + ": finishing " + where);
  if (!s.ok()) return s;
  {
    Statement st;
    s = st.Prepare(m.db, "SELECT status FROM sessions WHERE id = ?1");
    if (!s.ok()) return s;
    st.Bind(1, session_id);
    const int rc = st.Step();
    if (rc == SQLITE_DONE) return m.Error("no " + where);
    if (rc != SQLITE_ROW) return m.Sql("reading " + where);
    const std::string status = st.Text(0);
    if (status != "recording")
      return m.Error(where + " is " + status + ", not recording: it cannot be finished again");
  }
  {
    Statement up;
    s = up.Prepare(m.db,
                   "UPDATE sessions SET status = ?1, ended = ?2, ticks = ?3, duration_s = ?4, run_json = ?5 "
                   "WHERE id = ?6");
    if (!s.ok()) return s;
    up.Bind(1, std::string(SessionStatusName(end.status)));
    up.Bind(2, NowIso8601());
    up.Bind(3, end.ticks);
    up.Bind(4, end.duration_s);
    up.Bind(5, end.run_json);
    up.Bind(6, session_id);
    s = up.Run(m.path + ": finishing " + where);
    if (!s.ok()) return s;
  }
  if (end.has_score) {
    Statement ins;
    s = ins.Prepare(m.db,
                    "INSERT INTO scores(session_id, total, breakdown_json, quality_json, trustworthy) "
                    "VALUES (?1, ?2, ?3, ?4, ?5)");
    if (!s.ok()) return s;
    ins.Bind(1, session_id);
    ins.Bind(2, end.total);
    ins.Bind(3, end.breakdown_json);
    ins.Bind(4, end.quality_json);
    ins.Bind(5, end.trustworthy ? 1 : 0);
    s = ins.Run(m.path + ": storing the score of " + where);
    if (!s.ok()) return s;
  }
  if (!end.events.empty()) {
    Statement ins;
    s = ins.Prepare(m.db,
                    "INSERT INTO events(session_id, kind, time_s, duration_s, value, detail) "
                    "VALUES (?1, ?2, ?3, ?4, ?5, ?6)");
    if (!s.ok()) return s;
    for (std::size_t i = 0; i < end.events.size(); ++i) {
      const EventRow& e = end.events[i];
      ins.Reset();
      ins.Bind(1, session_id);
      ins.BindStatic(2, e.kind);
      ins.Bind(3, e.time_s);
      ins.Bind(4, e.duration_s);
      ins.Bind(5, e.value);
      ins.BindStatic(6, e.detail);
      s = ins.Run(m.path + ": storing event " + std::to_string(i) + " of " + where);
      if (!s.ok()) return s;
    }
  }
  return tx.Commit(m.path + ": finishing " + where);
}

// Sessions matching `where` (SQL over the aliases below) with text parameters ?1.. and, when
// id_arg >= 0, the id as the next parameter.
core::Status Database::Impl::ReadSessions(const std::string& where, const std::vector<std::string>& text_args,
                                          std::int64_t id_arg, std::vector<SessionRow>* out) {
  const std::string sql =
      // A session whose trainee or scenario row is gone (another tool deleted it) is still listed,
      // with the missing row named (issue 14, item 8: it read as "no session N").
      "SELECT s.id, s.trainee_id, coalesce(t.name, '(trainee ' || s.trainee_id || ' missing)'), "
      "s.scenario_id, coalesce(c.name, '(scenario ' || s.scenario_id || ' missing)'), "
      "coalesce(c.hash, ''), s.started, coalesce(s.ended, ''), "
      "s.status, s.device, s.realtime, s.rate_hz, s.script, s.ticks, s.duration_s, "
      "(SELECT coalesce(sum(r.ticks), 0) FROM recordings r WHERE r.session_id = s.id), "
      "(SELECT count(*) FROM recordings r WHERE r.session_id = s.id), "
      "sc.session_id IS NOT NULL, coalesce(sc.total, 0), coalesce(sc.trustworthy, 1), "
      "coalesce(sc.breakdown_json, ''), coalesce(sc.quality_json, ''), s.run_json, s.settings, "
      "coalesce(s.uuid, '') "
      "FROM sessions s LEFT JOIN trainees t ON t.id = s.trainee_id "
      "LEFT JOIN scenarios c ON c.id = s.scenario_id "
      "LEFT JOIN scores sc ON sc.session_id = s.id " +
      where + " ORDER BY s.started, s.id";
  Statement st;
  core::Status s = st.Prepare(db, sql);
  if (!s.ok()) return s;
  int index = 1;
  for (const std::string& a : text_args) st.Bind(index++, a);
  if (id_arg >= 0) st.Bind(index++, id_arg);
  int rc;
  while ((rc = st.Step()) == SQLITE_ROW) {
    SessionRow r;
    r.id = st.Int64(0);
    r.trainee_id = st.Int64(1);
    r.trainee = st.Text(2);
    r.scenario_id = st.Int64(3);
    r.scenario = st.Text(4);
    r.scenario_hash = st.Text(5);
    r.started = st.Text(6);
    r.ended = st.Text(7);
    if (!ParseSessionStatus(st.Text(8), &r.status)) return Error("session " + std::to_string(r.id) + ": bad status");
    r.device = st.Text(9);
    r.realtime = st.Int64(10) != 0;
    r.rate_hz = st.Double(11);
    r.script = st.Text(12);
    r.ticks = st.Int64(13);
    r.duration_s = st.Double(14);
    r.recorded_ticks = st.Int64(15);
    r.chunks = st.Int64(16);
    r.has_score = st.Int64(17) != 0;
    r.total = st.Double(18);
    r.trustworthy = st.Int64(19) != 0;
    r.breakdown_json = st.Text(20);
    r.quality_json = st.Text(21);
    r.run_json = st.Text(22);
    r.settings_json = st.Text(23);
    r.uuid = st.Text(24);
    out->push_back(std::move(r));
  }
  if (rc != SQLITE_DONE) return Sql("reading sessions");
  return core::Status::Ok();
}

core::Status Database::GetSession(std::int64_t id, SessionRow* out) {
  std::vector<SessionRow> rows;
  core::Status s = impl_->ReadSessions("WHERE s.id = ?1", {}, id, &rows);
  if (!s.ok()) return s;
  if (rows.empty()) return impl_->Error("no session " + std::to_string(id));
  *out = std::move(rows[0]);
  return core::Status::Ok();
}

core::Status Database::ListSessions(const SessionFilter& filter, std::vector<SessionRow>* out) {
  out->clear();
  std::string where;
  std::vector<std::string> args;
  auto add = [&](const std::string& condition, const std::string& value) {
    if (value.empty()) return;
    args.push_back(value);
    where += (where.empty() ? "WHERE " : " AND ") + condition + " ?" + std::to_string(args.size());
  };
  add("t.name =", filter.trainee);
  add("c.name =", filter.scenario);
  add("s.started >=", filter.since);
  add("s.started <", filter.until);
  return impl_->ReadSessions(where, args, -1, out);
}

core::Status Database::ListEvents(std::int64_t session_id, std::vector<EventRow>* out) {
  out->clear();
  Statement st;
  core::Status s = st.Prepare(impl_->db,
                              "SELECT kind, time_s, duration_s, value, detail FROM events WHERE session_id = ?1 "
                              "ORDER BY time_s, id");
  if (!s.ok()) return s;
  st.Bind(1, session_id);
  int rc;
  while ((rc = st.Step()) == SQLITE_ROW) out->push_back({st.Text(0), st.Double(1), st.Double(2), st.Double(3), st.Text(4)});
  if (rc != SQLITE_DONE) return impl_->Sql("reading the events of session " + std::to_string(session_id));
  return core::Status::Ok();
}

core::Status Database::ReadChunks(std::int64_t session_id, std::vector<ChunkRow>* out) {
  out->clear();
  Statement st;
  core::Status s = st.Prepare(impl_->db,
                              "SELECT chunk, first_tick, ticks, data FROM recordings WHERE session_id = ?1 "
                              "ORDER BY chunk");
  if (!s.ok()) return s;
  st.Bind(1, session_id);
  int rc;
  while ((rc = st.Step()) == SQLITE_ROW) {
    ChunkRow c;
    c.chunk = st.Int64(0);
    c.first_tick = st.Int64(1);
    c.ticks = st.Int64(2);
    std::size_t size = 0;
    const std::uint8_t* data = st.Blob(3, &size);
    c.data.assign(data, data + size);
    out->push_back(std::move(c));
  }
  if (rc != SQLITE_DONE) return impl_->Sql("reading the recording of session " + std::to_string(session_id));
  return core::Status::Ok();
}

core::Status DecodeRecording(const std::vector<ChunkRow>& chunks, const std::string& source,
                             std::vector<haptics::ServoSample>* out) {
  out->clear();
  std::int64_t expected_chunk = 0, expected_tick = 0;
  for (const ChunkRow& c : chunks) {
    const std::string where = source + " chunk " + std::to_string(c.chunk);
    // Contiguity: chunks 0..n-1, each starting where the previous one ended.
    if (c.chunk != expected_chunk)
      return core::Status::Error(where + ": expected chunk " + std::to_string(expected_chunk) +
                                 " (chunks must be 0..n-1)");
    if (c.first_tick != expected_tick)
      return core::Status::Error(where + ": first_tick " + std::to_string(c.first_tick) + ", expected " +
                                 std::to_string(expected_tick) + " (chunks must be contiguous)");
    const std::size_t before = out->size();
    core::Status s = DecodeChunk(c.data.data(), c.data.size(), where, out);
    if (!s.ok()) return s;
    if (static_cast<std::int64_t>(out->size() - before) != c.ticks)
      return core::Status::Error(where + ": holds " + std::to_string(out->size() - before) +
                                 " records, its row says " + std::to_string(c.ticks));
    ++expected_chunk;
    expected_tick += c.ticks;
  }
  return core::Status::Ok();
}

core::Status Database::ReadRecording(std::int64_t session_id, std::vector<haptics::ServoSample>* out) {
  std::vector<ChunkRow> chunks;
  core::Status s = ReadChunks(session_id, &chunks);
  if (!s.ok()) return s;
  return DecodeRecording(chunks, impl_->path + ": session " + std::to_string(session_id), out);
}

// ---- The classroom: station id, pushes -------------------------------------------------

core::Status Database::StationId(std::string* out) {
  Statement st;
  core::Status s = st.Prepare(impl_->db, "SELECT id FROM station LIMIT 1");
  if (!s.ok()) return s;
  if (st.Step() != SQLITE_ROW) return impl_->Error("the station table is empty (the file is damaged)");
  *out = st.Text(0);
  return core::Status::Ok();
}

core::Status Database::ListUnpushed(const std::string& server_id, std::vector<std::int64_t>* out) {
  out->clear();
  Statement st;
  core::Status s = st.Prepare(impl_->db,
                              "SELECT s.id FROM sessions s WHERE s.status <> 'recording' AND NOT EXISTS "
                              "(SELECT 1 FROM pushes p WHERE p.session_id = s.id AND p.server = ?1) "
                              "ORDER BY s.started, s.id");
  if (!s.ok()) return s;
  st.Bind(1, server_id);
  int rc;
  while ((rc = st.Step()) == SQLITE_ROW) out->push_back(st.Int64(0));
  if (rc != SQLITE_DONE) return impl_->Sql("listing sessions not pushed");
  return core::Status::Ok();
}

core::Status Database::MarkPushed(std::int64_t session_id, const std::string& server_id,
                                  const std::string& sha256) {
  Statement st;
  core::Status s = st.Prepare(impl_->db,
                              "INSERT INTO pushes(session_id, server, pushed, sha256) VALUES (?1, ?2, ?3, ?4) "
                              "ON CONFLICT(session_id, server) DO UPDATE SET pushed = excluded.pushed, "
                              "sha256 = excluded.sha256");
  if (!s.ok()) return s;
  st.Bind(1, session_id);
  st.Bind(2, server_id);
  st.Bind(3, NowIso8601());
  st.Bind(4, sha256);
  return st.Run(impl_->path + ": marking session " + std::to_string(session_id) + " pushed");
}

core::Status Database::ListScenarios(std::vector<ScenarioRow>* out) {
  out->clear();
  Statement st;
  core::Status s = st.Prepare(impl_->db,
                              "SELECT id, name, hash, title, type, content, scene_content, source FROM scenarios "
                              "ORDER BY id");
  if (!s.ok()) return s;
  int rc;
  while ((rc = st.Step()) == SQLITE_ROW) out->push_back(ReadScenarioRow(st));
  if (rc != SQLITE_DONE) return impl_->Sql("listing scenarios");
  return core::Status::Ok();
}

core::Status Database::LearningCurve(std::int64_t trainee_id, const std::string& scenario,
                                     std::vector<LearningPoint>* out) {
  out->clear();
  Statement st;
  core::Status s = st.Prepare(impl_->db,
                              "SELECT s.id, s.started, sc.total, sc.trustworthy, coalesce(s.uuid, '') FROM sessions s "
                              "JOIN scores sc ON sc.session_id = s.id JOIN scenarios c ON c.id = s.scenario_id "
                              "WHERE s.trainee_id = ?1 AND c.name = ?2 ORDER BY s.started, s.id");
  if (!s.ok()) return s;
  st.Bind(1, trainee_id);
  st.Bind(2, scenario);
  int rc;
  while ((rc = st.Step()) == SQLITE_ROW) out->push_back({st.Int64(0), st.Text(4), st.Text(1), st.Double(2), st.Int64(3) != 0});
  if (rc != SQLITE_DONE) return impl_->Sql("reading the learning curve");
  return core::Status::Ok();
}

}  // namespace pliant::curriculum
