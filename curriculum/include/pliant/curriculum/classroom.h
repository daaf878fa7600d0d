#pragma once
/// \file classroom.h
/// The classroom server (issue 16): one PostgreSQL database that many stations push their finished
/// sessions to, and that instructors and trainees sign in to. The station keeps recording into its
/// own SQLite file (database.h) at 1 kHz exactly as without a server; the server is opt-in.
///
/// Design note. Accounts are PostgreSQL roles with SCRAM-SHA-256 passwords (the server stores only
/// the verifier; the client computes it with PQencryptPasswordConn, so a clear password never
/// travels or lands in a table), members of the group roles pliant_trainee, pliant_instructor,
/// pliant_admin and pliant_station. What each may read and write is enforced by the server:
/// grants per group and row-level security policies on trainees, sessions, events and chunks
/// (docs/DATABASE.md, "The classroom server"). Every value is a bound parameter; the only SQL
/// built from text is CREATE ROLE inside a server-side function, quoted there by format('%I',
/// '%L'). A push is idempotent: sessions are keyed by their UUID, chunks by (session, chunk), and
/// a session becomes visible to readers only when its last transaction checks the stored
/// recording's SHA-256 (computed by the server) against the station's and marks it complete.
/// Not thread-safe: one ClassroomServer per thread.

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "pliant/core/status.h"
#include "pliant/curriculum/database.h"
#include "pliant/haptics/servo_client.h"

struct pg_conn;

namespace pliant::curriculum {

/// Schema version ClassroomServer::Init migrates the server to.
constexpr int kServerSchemaVersion = 2;

/// What an account may do (its group role pliant_<kind>).
enum class AccountKind { kTrainee, kInstructor, kAdmin, kStation };
/// "trainee", "instructor", "admin", "station".
const char* AccountKindName(AccountKind kind);
bool ParseAccountKind(const std::string& name, AccountKind* out);

/// Where and as whom to connect.
struct ServerAddress {
  /// A libpq connection URL or key=value string, e.g.
  /// "postgresql://lab-server:5432/pliant?sslmode=verify-full".
  std::string url;
  std::string user;       ///< overrides the URL's user when not empty (else the URL's, or PGUSER)
  std::string password;   ///< overrides when not empty (else the URL's, PGPASSWORD or ~/.pgpass)
  int connect_timeout_s = 5;
};

/// Why a connection failed.
enum class ConnectFailure { kNone, kUnreachable, kBadPassword, kOther };

/// `pliant server status`.
struct ServerStatus {
  std::string server_version;   ///< PostgreSQL's
  std::string server_id;        ///< the Pliant database's UUID (made at init)
  int schema_version = 0;       ///< 0: not initialised
  std::string user;             ///< the signed-in role
  std::string kind;             ///< its AccountKindName, "owner" (the database owner or a superuser) or ""
  bool tls = false;             ///< the connection is encrypted
  double round_trip_ms = 0.0;   ///< one "SELECT 1"
  // Rows this user may see (the server's rules apply to the counts too).
  std::int64_t trainees = 0, accounts = 0, scenarios = 0, stations = 0;
  std::int64_t sessions = 0, sessions_incomplete = 0, chunks = 0, recording_bytes = 0;
  std::int64_t failed_sign_ins = 0;  ///< summed over accounts (owner and admin only)
};

/// Progress of a push (called after every batch of chunks).
struct PushProgress {
  int session_index = 0;        ///< 0-based, of sessions_total
  int sessions_total = 0;
  std::int64_t session_id = 0;  ///< local id
  std::string uuid;
  std::int64_t chunks_done = 0, chunks_total = 0;
};
using PushProgressFn = std::function<void(const PushProgress&)>;

/// What one push did.
struct PushResult {
  bool already_there = false;    ///< the server had the session complete, with the same checksum
  std::int64_t chunks_sent = 0;  ///< chunks this push inserted (a resumed push sends only the rest)
  std::int64_t bytes_sent = 0;
  std::string sha256;            ///< the recording's (hex)
};

/// How Sync pulls scenarios into files (besides the database's scenarios table).
struct SyncOptions {
  /// The station's scenario folder (the app lists its *.json; empty: pulled scenarios go to the
  /// database only). The newest version of each scenario name is written there as NAME.json, with
  /// its scene as scenes/NAME.json when it is not a shipped one; a file that holds an older version
  /// is replaced, a file with text the server has never seen (a local edit) is kept.
  std::string scenario_dir;
  /// Scenario names never written (the shipped ones: a user file may not shadow them).
  std::vector<std::string> skip_names;
};

/// What `pliant sync` did.
struct SyncReport {
  int sessions_pushed = 0, sessions_already_there = 0, sessions_failed = 0;
  std::int64_t chunks_sent = 0, bytes_sent = 0;
  int scenarios_pushed = 0, scenarios_pulled = 0, trainees_pulled = 0;
  int scenario_files_written = 0;     ///< into SyncOptions::scenario_dir
  std::vector<std::string> notes;     ///< scenario files kept or not written, and why
  std::vector<std::string> errors;  ///< one line per failed session
  double seconds = 0.0;
};

/// A station's classroom config (app/classroom_config.h reads the file): the server's URL, the
/// station's account and its password file.
struct ClassroomConfigFields {
  std::string server, user, password_file;
};
/// Parses the config's JSON text; errors start with `source` and name the field and the rule
/// (unknown fields, wrong types, a missing "server", nesting beyond core::JsonNestingExceeded's).
core::Status ParseClassroomConfig(const std::string& text, const std::string& source, ClassroomConfigFields* out);

/// Reads a server URL as libpq does (PQconninfoParse) without connecting: `*describe` becomes
/// "user@host:port/dbname" (never the password). Errors say why the URL is not one.
core::Status DescribeServerUrl(const std::string& url, const std::string& user_override, std::string* describe);

/// SHA-256 (hex) of a recording: its chunk blobs concatenated in chunk order. The server computes
/// the same with sha256(string_agg(data ORDER BY chunk)).
std::string RecordingSha256(const std::vector<ChunkRow>& chunks);

/// One connection to the classroom server.
class ClassroomServer {
 public:
  /// Connects (TLS when the URL asks, e.g. sslmode=require). A refused password is
  /// kBadPassword, a server that does not answer kUnreachable.
  static core::Status Connect(const ServerAddress& address, std::unique_ptr<ClassroomServer>* out,
                              ConnectFailure* failure = nullptr);
  ~ClassroomServer();
  ClassroomServer(const ClassroomServer&) = delete;
  ClassroomServer& operator=(const ClassroomServer&) = delete;

  /// "user@host:port/dbname" (never the password).
  const std::string& describe() const;
  /// False once the connection is lost (a server restart, a network cut): connect again.
  bool connected() const;

  // ---- Administration (the database owner, a superuser, or an admin account) ----
  /// Creates or migrates the schema (group roles, tables, policies, functions), each migration in
  /// one transaction under an advisory lock (two stations initialising at once migrate once).
  core::Status Init(int* from_version, int* to_version);
  core::Status Status(ServerStatus* out);
  /// Adds an account: a login role with a SCRAM-SHA-256 password (never sent in clear), in the
  /// group of `kind`. A trainee account is tied to the trainee named `trainee` (made when missing,
  /// with `cohort`). Owner or admin only (the server checks).
  core::Status AddAccount(const std::string& login, AccountKind kind, const std::string& password,
                          const std::string& trainee, const std::string& cohort);
  /// Sets `login`'s password (hashed here to a SCRAM-SHA-256 verifier, never sent in clear): one's
  /// own, or anyone's as the owner or an admin (the server checks). At least 8 characters.
  core::Status SetPassword(const std::string& login, const std::string& password);
  /// Lets instructor `login` read and review the trainees of `cohort`. Owner or admin only.
  core::Status AssignCohort(const std::string& login, const std::string& cohort);
  /// Counts a refused sign-in of `login` on the server (station accounts may).
  core::Status CountFailedSignIn(const std::string& login);

  // ---- Sync (a station account) ----
  /// Pushes one finished session of `db` (row, score, events, every chunk) idempotently and
  /// resumably, then marks it pushed in `db`. `index`/`total` only label the progress.
  core::Status PushSession(Database& db, std::int64_t session_id, const PushProgressFn& progress,
                           PushResult* result, int index = 0, int total = 1);
  /// Pushes every finished session not yet on this server (oldest first) and every local scenario,
  /// then pulls the trainees and scenarios the server has and the station lacks.
  core::Status Sync(Database& db, const PushProgressFn& progress, SyncReport* report,
                    const SyncOptions& options = SyncOptions());

  // ---- Review (what the signed-in account's rules let it read) ----
  /// Trainees (name, cohort), by name.
  core::Status ListTrainees(std::vector<TraineeRow>* out);
  /// Complete sessions, filtered as Database::ListSessions, and by cohort when not empty.
  core::Status ListSessions(const SessionFilter& filter, const std::string& cohort, std::vector<SessionRow>* out);
  /// One session by UUID (or a unique prefix of at least 8 hex digits), with its scenario row.
  core::Status GetSession(const std::string& uuid, SessionRow* out, ScenarioRow* scenario);
  core::Status ListEvents(const std::string& uuid, std::vector<EventRow>* out);
  core::Status ReadRecording(const std::string& uuid, std::vector<haptics::ServoSample>* out);
  /// Scored complete sessions of trainee `trainee` (name) on scenario `scenario` (name) from every
  /// station, oldest first (by the server's placement of their start).
  core::Status LearningCurve(const std::string& trainee, const std::string& scenario, std::vector<LearningPoint>* out);

  /// The id Init made (pliant_meta.server_id); the key a station's `pushes` rows use.
  core::Status ServerId(std::string* out);
  /// What this station's clock is off by (s): a push reads the clock as system time + offset. The
  /// server measures the skew at every push either way; tests set it to act a station whose clock
  /// is far off.
  void set_clock_offset_s(double offset_s);
  /// The libpq handle (tests run their own statements through it).
  pg_conn* handle();

 private:
  ClassroomServer();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pliant::curriculum
