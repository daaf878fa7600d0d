#pragma once
/// \file database.h
/// The trainee database: one SQLite file (default in the user's XDG data directory) holding
/// trainees, instructors, scenarios, sessions, scores, events and the 1 kHz recordings.
///
/// Design note. WAL journal (readers never block the recorder and see only committed chunks),
/// foreign keys on, synchronous=NORMAL (a committed chunk survives kill -9; power loss may lose the
/// last transactions, not integrity), busy_timeout 5 s. Schema migrations run in Open() by
/// `PRAGMA user_version` (0 -> 1 creates everything), each in one transaction. A session row is
/// written at BeginSession with status "recording" and the recording process's pid and start time
/// (/proc/self/stat field 22); Open() marks "interrupted" every recording session whose process is
/// gone (kill(pid, 0) fails or its start time differs), so a reader opening while a session
/// records does not mark it. Every multi-row write (a finished session's score, events and status)
/// is one transaction: a failure writes nothing partial. SQLite connections are not shared between
/// threads: the Recorder opens its own.
///
/// Tables (schema v1): trainees(id, name UNIQUE, cohort, created), instructors(id, name UNIQUE,
/// created), scenarios(id, name, hash UNIQUE, title, type, content, scene_content, source, added),
/// sessions(id, trainee_id -> trainees, scenario_id -> scenarios, instructor_id NULL ->
/// instructors, started, ended, status CHECK IN (recording, completed, aborted, interrupted),
/// device, realtime, rate_hz, script, ticks, duration_s, pid, pid_start, settings, run_json),
/// scores(session_id PRIMARY KEY -> sessions, total, breakdown_json, quality_json, trustworthy),
/// events(id, session_id -> sessions, kind, time_s, duration_s, value, detail),
/// recordings(session_id -> sessions, chunk INTEGER, first_tick, ticks, data BLOB,
/// PRIMARY KEY(session_id, chunk)). Schema v2 adds sessions.uuid (globally unique), station(id) and
/// pushes(session_id, server, pushed, sha256) for the classroom server (classroom.h). Times are UTC
/// ISO 8601 text ("2026-12-14T05:01:02.123Z").

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "pliant/core/status.h"
#include "pliant/haptics/servo_client.h"

struct sqlite3;

namespace pliant::curriculum {

/// Schema version Open() migrates to.
constexpr int kDatabaseSchemaVersion = 2;

/// Status of a session.
enum class SessionStatus { kRecording, kCompleted, kAborted, kInterrupted };
/// "recording", "completed", "aborted", "interrupted".
const char* SessionStatusName(SessionStatus status);
/// Parses a name of SessionStatusName; false when unknown.
bool ParseSessionStatus(const std::string& name, SessionStatus* out);

struct TraineeRow {
  std::int64_t id = 0;
  std::string name;
  std::string cohort;
  std::string created;  ///< UTC ISO 8601.
};

struct ScenarioRow {
  std::int64_t id = 0;
  std::string name;
  std::string hash;           ///< ScenarioSpec::content_hash.
  std::string title;
  std::string type;           ///< ExerciseTypeName.
  std::string content;        ///< scenario file text.
  std::string scene_content;  ///< scene file text.
  std::string source;         ///< path the scenario was read from.
};

/// What BeginSession records about a session that starts.
struct SessionStart {
  std::int64_t trainee_id = 0;
  std::int64_t scenario_id = 0;
  std::string device;         ///< DeviceKindName.
  bool realtime = false;
  double rate_hz = 1000.0;
  std::string script;         ///< stylus script path (empty: a live device).
  /// The simulation settings of the run (model, elements, budget; JSON), so that a replay of an
  /// interrupted session runs the same tick.
  std::string settings_json;
};

/// A scored event as stored (kind = EventKindName of scoring.h).
struct EventRow {
  std::string kind;
  double time_s = 0.0;
  double duration_s = 0.0;
  double value = 0.0;
  std::string detail;
};

/// What FinishSession stores, in one transaction.
struct SessionEnd {
  SessionStatus status = SessionStatus::kCompleted;
  std::int64_t ticks = 0;
  double duration_s = 0.0;
  bool has_score = false;
  double total = 0.0;           ///< 0..100.
  std::string breakdown_json;   ///< BreakdownToJson.
  std::string quality_json;     ///< QualityStampToJson.
  bool trustworthy = true;
  std::string run_json;         ///< RunSession's summary: device, mode, rate, ticks, tick cost, overruns, peak force, trace hash.
  std::vector<EventRow> events;
};

/// A session as listed and shown.
struct SessionRow {
  std::int64_t id = 0;
  std::int64_t trainee_id = 0;
  std::string trainee;
  std::int64_t scenario_id = 0;
  std::string scenario;       ///< scenario name.
  std::string scenario_hash;
  std::string started;
  std::string ended;          ///< empty while recording / when interrupted.
  SessionStatus status = SessionStatus::kRecording;
  std::string device;
  bool realtime = false;
  double rate_hz = 1000.0;
  std::string script;
  std::int64_t ticks = 0;          ///< from FinishSession; for interrupted sessions the recorded ticks.
  double duration_s = 0.0;
  std::int64_t recorded_ticks = 0; ///< ticks in the recordings table.
  std::int64_t chunks = 0;
  bool has_score = false;
  double total = 0.0;
  bool trustworthy = true;
  std::string breakdown_json;
  std::string quality_json;
  std::string run_json;
  std::string settings_json;  ///< SessionStart::settings_json.
  std::string uuid;           ///< globally unique id (schema v2; the classroom server's key).
  std::string station;        ///< the server's rows: the station account that pushed it.
};

/// One stored recording chunk (an EncodeChunk / EncodeChunkCompact blob) as a row.
struct ChunkRow {
  std::int64_t chunk = 0;       ///< 0..n-1
  std::int64_t first_tick = 0;  ///< position of its first record in the recording
  std::int64_t ticks = 0;       ///< records in `data`
  std::vector<std::uint8_t> data;
};

/// Decodes a session's chunks in order, checking that they are 0..n-1 and contiguous and that each
/// holds the records its row says; errors start with `source`.
core::Status DecodeRecording(const std::vector<ChunkRow>& chunks, const std::string& source,
                             std::vector<haptics::ServoSample>* out);

/// Filter of ListSessions (empty / 0: any).
struct SessionFilter {
  std::string trainee;
  std::string scenario;
  std::string since;   ///< started >= this (ISO 8601 prefix, e.g. "2026-12-01").
  std::string until;   ///< started < this.
};

/// One point of a learning curve.
struct LearningPoint {
  std::int64_t session_id = 0;  ///< 0 for a point of the classroom server (see uuid)
  std::string uuid;
  std::string started;
  double total = 0.0;
  bool trustworthy = true;
};

/// Checks a trainee's name (1..100 characters) and cohort (0..100) as FindOrAddTrainee does:
/// valid UTF-8, no control characters. The error names the text and the rule.
core::Status ValidateTraineeName(const std::string& name, const std::string& cohort);

/// One open database connection. Not thread-safe: one per thread.
class Database {
 public:
  /// $XDG_DATA_HOME/pliant/pliant.db, or $HOME/.local/share/pliant/pliant.db (XDG Base Directory).
  static std::string DefaultPath();
  /// Opens (creating the file and its directory when `create`) and migrates the database at
  /// `path`, then marks dead recording sessions interrupted. Errors name the file and the rule
  /// ("not a Pliant database", "schema version 7 is newer than this build's 1", "no database at").
  static core::Status Open(const std::string& path, bool create, std::unique_ptr<Database>* out);
  ~Database();
  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;

  const std::string& path() const;
  int schema_version() const;
  /// Runs PRAGMA integrity_check; `result` is "ok" when the file is sound.
  core::Status IntegrityCheck(std::string* result);
  /// Sessions Open() marked interrupted.
  int interrupted_on_open() const;

  /// The trainee named `name`, added (with `cohort`) when missing; an existing trainee's cohort is
  /// updated when `cohort` is not empty. Names: 1..100 characters, no control characters.
  core::Status FindOrAddTrainee(const std::string& name, const std::string& cohort, TraineeRow* out);
  core::Status FindTrainee(const std::string& name, TraineeRow* out, bool* found);
  core::Status ListTrainees(std::vector<TraineeRow>* out);
  core::Status FindOrAddInstructor(const std::string& name, std::int64_t* id);

  /// The scenario row with `row.hash`, inserted when missing (content is immutable per hash).
  core::Status UpsertScenario(const ScenarioRow& row, std::int64_t* id);
  core::Status GetScenario(std::int64_t id, ScenarioRow* out);

  /// Inserts a session with status recording; `id` receives its id.
  core::Status BeginSession(const SessionStart& start, std::int64_t* id);
  /// Appends one recording chunk (EncodeChunk blob) in its own transaction.
  core::Status AppendChunk(std::int64_t session_id, std::int64_t chunk, std::int64_t first_tick,
                           int ticks, const std::vector<std::uint8_t>& blob);
  /// Ends a session: status, score, events, end time; one transaction. A session not in
  /// "recording" is an error.
  core::Status FinishSession(std::int64_t session_id, const SessionEnd& end);

  core::Status GetSession(std::int64_t id, SessionRow* out);
  core::Status ListSessions(const SessionFilter& filter, std::vector<SessionRow>* out);
  core::Status ListEvents(std::int64_t session_id, std::vector<EventRow>* out);
  /// Every recorded tick of a session, in order (decoded chunks). Chunks must be contiguous.
  core::Status ReadRecording(std::int64_t session_id, std::vector<haptics::ServoSample>* out);
  /// The raw chunks of a session's recording, in order (not decoded).
  core::Status ReadChunks(std::int64_t session_id, std::vector<ChunkRow>* out);

  /// The station's globally unique id (schema v2, made at migration).
  core::Status StationId(std::string* out);
  /// Finished sessions (any status but recording) not yet pushed to the server `server_id`.
  core::Status ListUnpushed(const std::string& server_id, std::vector<std::int64_t>* out);
  /// Remembers that session `session_id` is complete on the server `server_id`.
  core::Status MarkPushed(std::int64_t session_id, const std::string& server_id, const std::string& sha256);
  /// Every scenario row, oldest first.
  core::Status ListScenarios(std::vector<ScenarioRow>* out);

  /// Scored sessions of a trainee on a scenario (by name), oldest first.
  core::Status LearningCurve(std::int64_t trainee_id, const std::string& scenario,
                             std::vector<LearningPoint>* out);

  /// The raw handle (for the recorder's and the tests' own statements).
  sqlite3* handle();

 private:
  Database();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Statistics of a recorder.
struct RecorderStats {
  std::int64_t samples_pushed = 0;
  std::int64_t samples_dropped = 0;   ///< the queue was full.
  std::int64_t ticks_written = 0;
  std::int64_t chunks_written = 0;
  std::int64_t write_errors = 0;
  double thread_cpu_s = 0.0;          ///< CPU time of the recorder thread (CLOCK_THREAD_CPUTIME_ID).
  double max_chunk_latency_s = 0.0;   ///< longest time from a chunk's first sample to its commit.
};

/// Writes a session's samples to the database from its own thread and connection. Push() is called
/// by one producer (the servo's consumer) and is wait-free (an SPSC queue of 16384 samples); the
/// thread commits a chunk whenever kMaxChunkTicks samples are queued or 100 ms have passed since
/// the chunk's first sample arrived, so kill -9 loses at most the last chunk.
class Recorder {
 public:
  /// Opens its own connection to `db_path` and starts the thread.
  static core::Status Start(const std::string& db_path, std::int64_t session_id,
                            std::unique_ptr<Recorder>* out);
  ~Recorder();  ///< Finish()es when not done.
  /// Queues a sample (copy); false when the queue is full (the sample is dropped and counted).
  bool Push(const haptics::ServoSample& sample) noexcept;
  /// Writes what is queued, stops the thread. The first write error, if any.
  core::Status Finish();
  RecorderStats stats() const;

 private:
  Recorder();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pliant::curriculum
