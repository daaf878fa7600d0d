// The trainee database (database.h): schema and pragmas, migrations, refusal of foreign files,
// validation, transactions that write nothing partial, foreign keys, recordings and the marking of
// dead recording sessions.

#include "pliant/curriculum/database.h"

#include <gtest/gtest.h>
#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <regex>

#include "pliant/curriculum/recording.h"

namespace pliant::curriculum {
namespace {

namespace fs = std::filesystem;

// A fresh directory per test, removed afterwards.
class DatabaseTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() / ("pliant_db_" + std::to_string(getpid()) + "_" + info->name());
    fs::remove_all(dir_);
    path_ = (dir_ / "sub" / "pliant.db").string();
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::unique_ptr<Database> OpenNew() {
    std::unique_ptr<Database> db;
    const core::Status s = Database::Open(path_, true, &db);
    EXPECT_TRUE(s.ok()) << s.message();
    return db;
  }

  // A trainee, a scenario and a recording session; returns the session id.
  std::int64_t AddSession(Database* db, const std::string& trainee = "Ada", const std::string& scenario = "cavity") {
    TraineeRow t;
    EXPECT_TRUE(db->FindOrAddTrainee(trainee, "2026", &t).ok());
    ScenarioRow row;
    row.name = scenario;
    row.hash = "hash-" + scenario;
    row.content = "{}";
    std::int64_t scenario_id = 0;
    EXPECT_TRUE(db->UpsertScenario(row, &scenario_id).ok());
    SessionStart start;
    start.trainee_id = t.id;
    start.scenario_id = scenario_id;
    start.device = "scripted";
    std::int64_t id = 0;
    const core::Status s = db->BeginSession(start, &id);
    EXPECT_TRUE(s.ok()) << s.message();
    return id;
  }

  fs::path dir_;
  std::string path_;
};

std::int64_t QueryInt(sqlite3* db, const std::string& sql) {
  sqlite3_stmt* st = nullptr;
  EXPECT_EQ(sqlite3_prepare_v2(db, sql.c_str(), -1, &st, nullptr), SQLITE_OK) << sql << ": " << sqlite3_errmsg(db);
  std::int64_t v = -1;
  if (sqlite3_step(st) == SQLITE_ROW) v = sqlite3_column_int64(st, 0);
  sqlite3_finalize(st);
  return v;
}

std::string QueryText(sqlite3* db, const std::string& sql) {
  sqlite3_stmt* st = nullptr;
  EXPECT_EQ(sqlite3_prepare_v2(db, sql.c_str(), -1, &st, nullptr), SQLITE_OK) << sql;
  std::string v;
  if (sqlite3_step(st) == SQLITE_ROW && sqlite3_column_text(st, 0) != nullptr)
    v = reinterpret_cast<const char*>(sqlite3_column_text(st, 0));
  sqlite3_finalize(st);
  return v;
}

std::vector<char> ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::vector<char>(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

std::vector<haptics::ServoSample> Samples(std::int64_t first, int count) {
  std::vector<haptics::ServoSample> v(static_cast<std::size_t>(count));
  for (int i = 0; i < count; ++i) {
    v[static_cast<std::size_t>(i)].tick = first + i;
    v[static_cast<std::size_t>(i)].time_s = static_cast<double>(first + i) * 1e-3;
  }
  return v;
}

TEST(DatabaseStatus, NamesRoundTrip) {
  for (SessionStatus s : {SessionStatus::kRecording, SessionStatus::kCompleted, SessionStatus::kAborted,
                          SessionStatus::kInterrupted}) {
    SessionStatus parsed = SessionStatus::kRecording;
    ASSERT_TRUE(ParseSessionStatus(SessionStatusName(s), &parsed));
    EXPECT_EQ(parsed, s);
  }
  SessionStatus parsed;
  EXPECT_FALSE(ParseSessionStatus("running", &parsed));
}

TEST(DatabasePath, DefaultPathFollowsXdg) {
  const char* old_xdg = std::getenv("XDG_DATA_HOME");
  const std::string saved = old_xdg != nullptr ? old_xdg : "";
  setenv("XDG_DATA_HOME", "/tmp/xdg-data", 1);
  EXPECT_EQ(Database::DefaultPath(), "/tmp/xdg-data/pliant/pliant.db");
  unsetenv("XDG_DATA_HOME");
  const char* home = std::getenv("HOME");
  if (home != nullptr) {
    EXPECT_EQ(Database::DefaultPath(), std::string(home) + "/.local/share/pliant/pliant.db");
  }
  // A relative XDG_DATA_HOME is invalid by the specification and ignored.
  setenv("XDG_DATA_HOME", "relative", 1);
  if (home != nullptr) {
    EXPECT_EQ(Database::DefaultPath(), std::string(home) + "/.local/share/pliant/pliant.db");
  }
  if (old_xdg != nullptr) setenv("XDG_DATA_HOME", saved.c_str(), 1);
  else unsetenv("XDG_DATA_HOME");
}

TEST_F(DatabaseTest, OpenCreatesSchemaAndSetsPragmas) {
  auto db = OpenNew();
  ASSERT_TRUE(db);
  EXPECT_TRUE(fs::exists(path_));  // the parent directory "sub" was created
  sqlite3* h = db->handle();
  EXPECT_EQ(QueryText(h, "PRAGMA journal_mode"), "wal");
  EXPECT_EQ(QueryInt(h, "PRAGMA foreign_keys"), 1);
  EXPECT_EQ(QueryInt(h, "PRAGMA user_version"), kDatabaseSchemaVersion);
  EXPECT_EQ(QueryInt(h, "PRAGMA synchronous"), 1);  // NORMAL
  EXPECT_EQ(QueryInt(h, "PRAGMA busy_timeout"), 5000);
  EXPECT_EQ(QueryInt(h, "PRAGMA application_id"), 0x504C4E54);
  EXPECT_EQ(QueryInt(h, "PRAGMA page_size"), 16384);
  EXPECT_EQ(db->schema_version(), kDatabaseSchemaVersion);
  for (const char* table : {"trainees", "instructors", "scenarios", "sessions", "scores", "events", "recordings"})
    EXPECT_EQ(QueryInt(h, std::string("SELECT count(*) FROM sqlite_master WHERE type='table' AND name='") + table + "'"), 1)
        << table;
  std::string integrity;
  ASSERT_TRUE(db->IntegrityCheck(&integrity).ok());
  EXPECT_EQ(integrity, "ok");
  EXPECT_EQ(db->interrupted_on_open(), 0);
}

TEST_F(DatabaseTest, ReopenIsIdempotent) {
  std::int64_t schema_objects = 0;
  {
    auto db = OpenNew();
    TraineeRow t;
    ASSERT_TRUE(db->FindOrAddTrainee("Ada", "", &t).ok());
    schema_objects = QueryInt(db->handle(), "SELECT count(*) FROM sqlite_master");
  }
  for (bool create : {false, true}) {
    std::unique_ptr<Database> db;
    const core::Status s = Database::Open(path_, create, &db);
    ASSERT_TRUE(s.ok()) << s.message();
    EXPECT_EQ(db->schema_version(), kDatabaseSchemaVersion);
    EXPECT_EQ(QueryInt(db->handle(), "SELECT count(*) FROM sqlite_master"), schema_objects);
    std::vector<TraineeRow> trainees;
    ASSERT_TRUE(db->ListTrainees(&trainees).ok());
    ASSERT_EQ(trainees.size(), 1u);
    EXPECT_EQ(trainees[0].name, "Ada");
  }
}

TEST_F(DatabaseTest, MissingFileWithoutCreateIsAnError) {
  std::unique_ptr<Database> db;
  const core::Status s = Database::Open(path_, false, &db);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("no database at " + path_), std::string::npos) << s.message();
  EXPECT_FALSE(fs::exists(path_));
  EXPECT_FALSE(fs::exists(dir_ / "sub"));  // nothing created
}

TEST_F(DatabaseTest, NewerSchemaVersionIsRejected) {
  {
    auto db = OpenNew();
    ASSERT_EQ(sqlite3_exec(db->handle(), "PRAGMA user_version = 7", nullptr, nullptr, nullptr), SQLITE_OK);
  }
  std::unique_ptr<Database> db;
  const core::Status s = Database::Open(path_, true, &db);
  EXPECT_FALSE(s.ok());
  EXPECT_FALSE(db);
  EXPECT_NE(s.message().find("schema version 7 is newer than this build's " + std::to_string(kDatabaseSchemaVersion)), std::string::npos) << s.message();
}

TEST_F(DatabaseTest, AVersion1FileMigratesAndItsSessionsGetDistinctUuids) {
  // Issue 16: schema v2 gives every session a globally unique id and the station its own. A v1 file
  // (made here by undoing v2 on a new file, then adding sessions as v1 had them) migrates on open.
  std::string station_before;
  {
    auto db = OpenNew();
    sqlite3* h = db->handle();
    ASSERT_EQ(sqlite3_exec(h,
                           "DROP INDEX sessions_uuid; ALTER TABLE sessions DROP COLUMN uuid; DROP TABLE station; "
                           "DROP TABLE pushes; PRAGMA user_version = 1",
                           nullptr, nullptr, nullptr),
              SQLITE_OK);
    ASSERT_EQ(sqlite3_exec(h,
                           "INSERT INTO trainees(name, created) VALUES ('Ada', 'x'); "
                           "INSERT INTO scenarios(name, hash, content, added) VALUES ('s', 'h', '{}', 'x'); "
                           "INSERT INTO sessions(trainee_id, scenario_id, started, status, rate_hz) VALUES "
                           "(1, 1, '2026-01-01', 'completed', 1000), (1, 1, '2026-01-02', 'completed', 1000)",
                           nullptr, nullptr, nullptr),
              SQLITE_OK);
  }
  std::unique_ptr<Database> db;
  const core::Status s = Database::Open(path_, false, &db);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(db->schema_version(), kDatabaseSchemaVersion);
  std::vector<SessionRow> rows;
  ASSERT_TRUE(db->ListSessions({}, &rows).ok());
  ASSERT_EQ(rows.size(), 2u);
  const std::regex uuid4("[0-9a-f]{8}-[0-9a-f]{4}-4[0-9a-f]{3}-[89ab][0-9a-f]{3}-[0-9a-f]{12}");
  for (const SessionRow& r : rows) EXPECT_TRUE(std::regex_match(r.uuid, uuid4)) << r.uuid;
  EXPECT_NE(rows[0].uuid, rows[1].uuid);
  std::string station;
  ASSERT_TRUE(db->StationId(&station).ok());
  EXPECT_TRUE(std::regex_match(station, uuid4)) << station;
  // Both sessions are finished and not pushed anywhere; a push to one server is remembered per server.
  std::vector<std::int64_t> unpushed;
  ASSERT_TRUE(db->ListUnpushed("server-a", &unpushed).ok());
  EXPECT_EQ(unpushed, (std::vector<std::int64_t>{rows[0].id, rows[1].id}));
  ASSERT_TRUE(db->MarkPushed(rows[0].id, "server-a", "00").ok());
  ASSERT_TRUE(db->ListUnpushed("server-a", &unpushed).ok());
  EXPECT_EQ(unpushed, (std::vector<std::int64_t>{rows[1].id}));
  ASSERT_TRUE(db->ListUnpushed("server-b", &unpushed).ok());
  EXPECT_EQ(unpushed.size(), 2u);
}

TEST_F(DatabaseTest, AMissingTableOrColumnIsNamedAtOpen) {
  // Issue 14, item 8: a file whose table another tool dropped failed on its first query, with the
  // raw SQL as the message and no path. Open now compares the file with this build's schema.
  for (const char* change : {"DROP TABLE events", "ALTER TABLE sessions DROP COLUMN settings"}) {
    SCOPED_TRACE(change);
    fs::remove_all(dir_);
    {
      auto db = OpenNew();
      ASSERT_EQ(sqlite3_exec(db->handle(), change, nullptr, nullptr, nullptr), SQLITE_OK)
          << sqlite3_errmsg(db->handle());
    }
    std::unique_ptr<Database> db;
    const core::Status s = Database::Open(path_, false, &db);
    EXPECT_FALSE(s.ok());
    EXPECT_FALSE(db);
    const std::string what = std::string(change).find("DROP TABLE") == 0
                                 ? "table \"events\" is missing"
                                 : "column \"sessions.settings\" is missing";
    EXPECT_EQ(s.message(), path_ + ": not a complete Pliant database: " + what +
                               " (the file is damaged, or another tool changed it)");
  }
}

TEST_F(DatabaseTest, ASessionWhoseTraineeOrScenarioRowIsGoneIsStillListed) {
  // Issue 14, item 8: with its trainee row deleted (foreign keys off, another tool), a session
  // read as "no session 1". It is listed, the missing rows named.
  auto db = OpenNew();
  const std::int64_t id = AddSession(db.get());
  ASSERT_EQ(sqlite3_exec(db->handle(), "PRAGMA foreign_keys = OFF; DELETE FROM trainees; DELETE FROM scenarios",
                         nullptr, nullptr, nullptr),
            SQLITE_OK);
  std::vector<SessionRow> rows;
  ASSERT_TRUE(db->ListSessions(SessionFilter(), &rows).ok());
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0].id, id);
  EXPECT_EQ(rows[0].trainee, "(trainee " + std::to_string(rows[0].trainee_id) + " missing)");
  EXPECT_EQ(rows[0].scenario, "(scenario " + std::to_string(rows[0].scenario_id) + " missing)");
}

TEST_F(DatabaseTest, GarbageFileIsRejectedAndNotModified) {
  fs::create_directories(dir_ / "sub");
  {
    std::mt19937 rng(7);
    std::ofstream out(path_, std::ios::binary);
    for (int i = 0; i < 8192; ++i) out.put(static_cast<char>(rng() & 0xFF));
  }
  const std::vector<char> before = ReadBytes(path_);
  for (bool create : {true, false}) {
    std::unique_ptr<Database> db;
    const core::Status s = Database::Open(path_, create, &db);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message().find(path_ + ": not a Pliant database"), std::string::npos) << s.message();
    EXPECT_NE(s.message().find("file is not a database"), std::string::npos) << s.message();
  }
  EXPECT_EQ(ReadBytes(path_), before);
  EXPECT_FALSE(fs::exists(path_ + "-wal"));
}

TEST_F(DatabaseTest, ForeignSqliteFileIsRejectedAndNotModified) {
  fs::create_directories(dir_ / "sub");
  sqlite3* other = nullptr;
  ASSERT_EQ(sqlite3_open(path_.c_str(), &other), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(other, "CREATE TABLE notes(x); INSERT INTO notes VALUES (1)", nullptr, nullptr, nullptr),
            SQLITE_OK);
  sqlite3_close(other);
  const std::vector<char> before = ReadBytes(path_);
  std::unique_ptr<Database> db;
  const core::Status s = Database::Open(path_, true, &db);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("not a Pliant database (application_id 0x00000000"), std::string::npos) << s.message();
  EXPECT_EQ(ReadBytes(path_), before);
}

TEST_F(DatabaseTest, TraineeNamesAreValidated) {
  auto db = OpenNew();
  TraineeRow t;
  const std::string hundred(100, 'a');
  // Rejected: empty, 101 characters, control characters (C0, DEL, C1 U+0085), invalid UTF-8.
  for (const std::string& bad : {std::string(), hundred + "a", std::string("a\nb"), std::string("a\tb"),
                                 std::string("a\x7f"), std::string("a\xc2\x85"), std::string("a\xff"),
                                 std::string("\xc3"), std::string("\xc0\xaf")}) {
    const core::Status s = db->FindOrAddTrainee(bad, "", &t);
    EXPECT_FALSE(s.ok()) << "accepted \"" << bad << "\"";
    EXPECT_NE(s.message().find("trainee name"), std::string::npos) << s.message();
  }
  EXPECT_EQ(QueryInt(db->handle(), "SELECT count(*) FROM trainees"), 0);
  // Accepted: 100 ASCII characters; 100 two-byte characters (counted as characters, not bytes).
  EXPECT_TRUE(db->FindOrAddTrainee(hundred, "", &t).ok());
  std::string accents;
  for (int i = 0; i < 100; ++i) accents += "\xc3\xab";  // U+00EB
  EXPECT_TRUE(db->FindOrAddTrainee(accents, "", &t).ok());
  EXPECT_TRUE(db->FindOrAddTrainee("Zoë 张", "", &t).ok());
  EXPECT_FALSE(db->FindOrAddTrainee("Bob", "bad\ncohort", &t).ok());
  std::int64_t instructor = 0;
  EXPECT_FALSE(db->FindOrAddInstructor("", &instructor).ok());
  EXPECT_EQ(QueryInt(db->handle(), "SELECT count(*) FROM trainees"), 3);
}

TEST_F(DatabaseTest, FindOrAddTraineeKeepsOneRowAndUpdatesTheCohort) {
  auto db = OpenNew();
  TraineeRow a, b, c;
  ASSERT_TRUE(db->FindOrAddTrainee("Ada", "2026", &a).ok());
  ASSERT_TRUE(db->FindOrAddTrainee("Ada", "", &b).ok());
  EXPECT_EQ(a.id, b.id);
  EXPECT_EQ(b.cohort, "2026");  // an empty cohort keeps the stored one
  ASSERT_TRUE(db->FindOrAddTrainee("Ada", "2027", &c).ok());
  EXPECT_EQ(c.id, a.id);
  EXPECT_EQ(c.cohort, "2027");
  bool found = false;
  TraineeRow f;
  ASSERT_TRUE(db->FindTrainee("Ada", &f, &found).ok());
  EXPECT_TRUE(found);
  EXPECT_EQ(f.cohort, "2027");
  EXPECT_EQ(f.created.size(), 24u);  // "2026-12-14T05:01:02.123Z"
  EXPECT_EQ(f.created.back(), 'Z');
  ASSERT_TRUE(db->FindTrainee("Nobody", &f, &found).ok());
  EXPECT_FALSE(found);
  std::int64_t i1 = 0, i2 = 0;
  ASSERT_TRUE(db->FindOrAddInstructor("Dr. Who", &i1).ok());
  ASSERT_TRUE(db->FindOrAddInstructor("Dr. Who", &i2).ok());
  EXPECT_EQ(i1, i2);
}

TEST_F(DatabaseTest, ScenarioRowsAreImmutablePerHash) {
  auto db = OpenNew();
  ScenarioRow row;
  row.name = "cavity";
  row.hash = "abc";
  row.title = "Cavity";
  row.type = "exploration";
  row.content = "{\"a\": 1}";
  row.scene_content = "{}";
  row.source = "/x.json";
  std::int64_t id1 = 0, id2 = 0, id3 = 0;
  ASSERT_TRUE(db->UpsertScenario(row, &id1).ok());
  ScenarioRow changed = row;
  changed.title = "Other";
  ASSERT_TRUE(db->UpsertScenario(changed, &id2).ok());
  EXPECT_EQ(id1, id2);
  ScenarioRow got;
  ASSERT_TRUE(db->GetScenario(id1, &got).ok());
  EXPECT_EQ(got.title, "Cavity");
  EXPECT_EQ(got.content, row.content);
  EXPECT_EQ(got.source, row.source);
  changed.hash = "def";
  ASSERT_TRUE(db->UpsertScenario(changed, &id3).ok());
  EXPECT_NE(id3, id1);
  EXPECT_FALSE(db->GetScenario(999, &got).ok());
  row.hash.clear();
  EXPECT_FALSE(db->UpsertScenario(row, &id1).ok());
}

TEST_F(DatabaseTest, FinishSessionStoresEverythingOnce) {
  auto db = OpenNew();
  const std::int64_t id = AddSession(db.get());
  SessionEnd end;
  end.ticks = 1234;
  end.duration_s = 1.234;
  end.has_score = true;
  end.total = 87.5;
  end.breakdown_json = "{\"coverage\": 0.9}";
  end.quality_json = "{\"overruns\": 0}";
  end.run_json = "{}";
  end.events = {{"overshoot", 0.5, 0.01, 0.31, "site 2"}, {"forbidden_contact", 0.25, 0.0, 1.0, ""}};
  ASSERT_TRUE(db->FinishSession(id, end).ok());
  SessionRow row;
  ASSERT_TRUE(db->GetSession(id, &row).ok());
  EXPECT_EQ(row.status, SessionStatus::kCompleted);
  EXPECT_EQ(row.ticks, 1234);
  EXPECT_DOUBLE_EQ(row.total, 87.5);
  EXPECT_TRUE(row.has_score);
  EXPECT_EQ(row.breakdown_json, end.breakdown_json);
  EXPECT_EQ(row.trainee, "Ada");
  EXPECT_EQ(row.scenario, "cavity");
  EXPECT_FALSE(row.ended.empty());
  std::vector<EventRow> events;
  ASSERT_TRUE(db->ListEvents(id, &events).ok());
  ASSERT_EQ(events.size(), 2u);
  EXPECT_EQ(events[0].kind, "forbidden_contact");  // ordered by time
  EXPECT_EQ(events[1].detail, "site 2");
}

TEST_F(DatabaseTest, FinishingANonRecordingSessionIsAnErrorAndWritesNothing) {
  auto db = OpenNew();
  const std::int64_t id = AddSession(db.get());
  SessionEnd end;
  end.has_score = true;
  end.total = 50;
  end.events = {{"overshoot", 0.1, 0.0, 0.3, ""}};
  ASSERT_TRUE(db->FinishSession(id, end).ok());
  sqlite3* h = db->handle();
  const std::string counts =
      "SELECT (SELECT count(*) FROM scores) * 1000000 + (SELECT count(*) FROM events) * 1000 + "
      "(SELECT count(*) FROM sessions WHERE status = 'completed')";
  const std::int64_t before = QueryInt(h, counts);
  const std::string ended = QueryText(h, "SELECT ended FROM sessions WHERE id = " + std::to_string(id));
  end.status = SessionStatus::kAborted;
  const core::Status s = db->FinishSession(id, end);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("is completed, not recording"), std::string::npos) << s.message();
  EXPECT_EQ(QueryInt(h, counts), before);
  EXPECT_EQ(QueryText(h, "SELECT ended FROM sessions WHERE id = " + std::to_string(id)), ended);
  EXPECT_FALSE(db->FinishSession(9999, end).ok());
  EXPECT_EQ(QueryInt(h, counts), before);
}

TEST_F(DatabaseTest, FailedFinishRollsBackEveryRow) {
  auto db = OpenNew();
  const std::int64_t id = AddSession(db.get());
  sqlite3* h = db->handle();
  // A temporary trigger makes the second event insert fail inside the transaction, after the
  // session update, the score and the first event were written.
  ASSERT_EQ(sqlite3_exec(h,
                         "CREATE TEMP TRIGGER boom BEFORE INSERT ON main.events WHEN NEW.kind = 'boom' "
                         "BEGIN SELECT RAISE(ABORT, 'injected failure'); END",
                         nullptr, nullptr, nullptr),
            SQLITE_OK);
  SessionEnd end;
  end.has_score = true;
  end.total = 10;
  end.events = {{"overshoot", 0.1, 0.0, 0.3, ""}, {"boom", 0.2, 0.0, 0.0, ""}};
  const core::Status s = db->FinishSession(id, end);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("injected failure"), std::string::npos) << s.message();
  EXPECT_EQ(QueryInt(h, "SELECT count(*) FROM scores"), 0);
  EXPECT_EQ(QueryInt(h, "SELECT count(*) FROM events"), 0);
  EXPECT_EQ(QueryText(h, "SELECT status FROM sessions WHERE id = " + std::to_string(id)), "recording");
  // Bad values are refused before the transaction: a score outside 0..100, a NaN event time.
  end.events.pop_back();
  end.total = 100.5;
  EXPECT_FALSE(db->FinishSession(id, end).ok());
  end.total = 10;
  end.events[0].time_s = std::nan("");
  EXPECT_FALSE(db->FinishSession(id, end).ok());
  EXPECT_EQ(QueryText(h, "SELECT status FROM sessions WHERE id = " + std::to_string(id)), "recording");
}

TEST_F(DatabaseTest, ForeignKeysAreEnforced) {
  auto db = OpenNew();
  sqlite3* h = db->handle();
  EXPECT_NE(sqlite3_exec(h,
                         "INSERT INTO sessions(trainee_id, scenario_id, started, status, rate_hz) "
                         "VALUES (41, 42, 'x', 'recording', 1000)",
                         nullptr, nullptr, nullptr),
            SQLITE_OK);
  EXPECT_NE(std::string(sqlite3_errmsg(h)).find("FOREIGN KEY"), std::string::npos) << sqlite3_errmsg(h);
  SessionStart start;
  start.trainee_id = 41;
  start.scenario_id = 42;
  std::int64_t id = 0;
  const core::Status s = db->BeginSession(start, &id);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("no trainee 41"), std::string::npos) << s.message();
  const std::vector<haptics::ServoSample> samples = Samples(0, 10);
  EXPECT_FALSE(db->AppendChunk(77, 0, 0, 10, EncodeChunk(samples.data(), 10)).ok());
  EXPECT_EQ(QueryInt(h, "SELECT count(*) FROM sessions") + QueryInt(h, "SELECT count(*) FROM recordings"), 0);
  // A trainee with sessions cannot be deleted.
  AddSession(db.get());
  EXPECT_NE(sqlite3_exec(h, "DELETE FROM trainees", nullptr, nullptr, nullptr), SQLITE_OK);
}

TEST_F(DatabaseTest, CompactChunksAreCheckedByTheirShapeAndReadBackLikeV1) {
  auto db = OpenNew();
  const std::int64_t id = AddSession(db.get());
  const std::vector<haptics::ServoSample> a = Samples(0, 100), b = Samples(100, 37);
  ASSERT_TRUE(db->AppendChunk(id, 0, 0, 100, EncodeChunkCompact(a.data(), 100)).ok());
  ASSERT_TRUE(db->AppendChunk(id, 1, 100, 37, EncodeChunk(b.data(), 37)).ok());  // versions mix
  // Refused without a row: a tick count the header does not say, a raw size that disagrees, a
  // blob that is no chunk.
  std::vector<std::uint8_t> c = EncodeChunkCompact(b.data(), 37);
  EXPECT_FALSE(db->AppendChunk(id, 2, 137, 36, c).ok());
  c[12] ^= 1;
  const core::Status bad = db->AppendChunk(id, 2, 137, 37, c);
  EXPECT_FALSE(bad.ok());
  EXPECT_NE(bad.message().find("session " + std::to_string(id) + " chunk 2"), std::string::npos) << bad.message();
  EXPECT_FALSE(db->AppendChunk(id, 2, 137, 37, std::vector<std::uint8_t>(40, 7)).ok());
  EXPECT_EQ(QueryInt(db->handle(), "SELECT count(*) FROM recordings"), 2);
  std::vector<haptics::ServoSample> out;
  ASSERT_TRUE(db->ReadRecording(id, &out).ok());
  ASSERT_EQ(out.size(), 137u);
  for (std::size_t i = 0; i < out.size(); ++i) EXPECT_EQ(out[i].tick, static_cast<std::int64_t>(i));
}

TEST_F(DatabaseTest, RecordingReadsBackInOrderAndBadChunksWriteNothing) {
  auto db = OpenNew();
  const std::int64_t id = AddSession(db.get());
  const std::vector<haptics::ServoSample> a = Samples(0, 100), b = Samples(100, 37);
  ASSERT_TRUE(db->AppendChunk(id, 0, 0, 100, EncodeChunk(a.data(), 100)).ok());
  ASSERT_TRUE(db->AppendChunk(id, 1, 100, 37, EncodeChunk(b.data(), 37)).ok());
  // Refused: tick count not matching the blob, more than kMaxChunkTicks, a duplicate chunk index.
  EXPECT_FALSE(db->AppendChunk(id, 2, 137, 36, EncodeChunk(b.data(), 37)).ok());
  const std::vector<haptics::ServoSample> big = Samples(0, 101);
  EXPECT_FALSE(db->AppendChunk(id, 2, 137, 101, EncodeChunk(big.data(), 101)).ok());
  EXPECT_FALSE(db->AppendChunk(id, 1, 137, 37, EncodeChunk(b.data(), 37)).ok());
  EXPECT_EQ(QueryInt(db->handle(), "SELECT count(*) FROM recordings"), 2);
  std::vector<haptics::ServoSample> out;
  ASSERT_TRUE(db->ReadRecording(id, &out).ok());
  ASSERT_EQ(out.size(), 137u);
  for (std::size_t i = 0; i < out.size(); ++i) EXPECT_EQ(out[i].tick, static_cast<std::int64_t>(i));
  SessionRow row;
  ASSERT_TRUE(db->GetSession(id, &row).ok());
  EXPECT_EQ(row.recorded_ticks, 137);
  EXPECT_EQ(row.chunks, 2);
}

TEST_F(DatabaseTest, ReadRecordingRejectsGapsNamingTheChunk) {
  auto db = OpenNew();
  const std::int64_t id = AddSession(db.get());
  const std::vector<haptics::ServoSample> a = Samples(0, 10);
  ASSERT_TRUE(db->AppendChunk(id, 0, 0, 10, EncodeChunk(a.data(), 10)).ok());
  ASSERT_TRUE(db->AppendChunk(id, 2, 10, 10, EncodeChunk(a.data(), 10)).ok());  // chunk 1 missing
  std::vector<haptics::ServoSample> out;
  core::Status s = db->ReadRecording(id, &out);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("chunk 2: expected chunk 1"), std::string::npos) << s.message();
  const std::int64_t id2 = AddSession(db.get());
  ASSERT_TRUE(db->AppendChunk(id2, 0, 0, 10, EncodeChunk(a.data(), 10)).ok());
  ASSERT_TRUE(db->AppendChunk(id2, 1, 11, 10, EncodeChunk(a.data(), 10)).ok());  // first_tick off by one
  s = db->ReadRecording(id2, &out);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("first_tick 11, expected 10"), std::string::npos) << s.message();
  // A corrupted blob is reported by the codec with the chunk's name.
  const std::int64_t id3 = AddSession(db.get());
  ASSERT_EQ(sqlite3_exec(db->handle(),
                         ("INSERT INTO recordings VALUES (" + std::to_string(id3) + ", 0, 0, 1, x'00112233')").c_str(),
                         nullptr, nullptr, nullptr),
            SQLITE_OK);
  s = db->ReadRecording(id3, &out);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("session " + std::to_string(id3) + " chunk 0"), std::string::npos) << s.message();
}

TEST_F(DatabaseTest, ListsFiltersAndLearningCurve) {
  auto db = OpenNew();
  const std::int64_t s1 = AddSession(db.get(), "Ada", "cavity");
  const std::int64_t s2 = AddSession(db.get(), "Ada", "cavity");
  const std::int64_t s3 = AddSession(db.get(), "Bob", "probe");
  SessionEnd end;
  end.has_score = true;
  end.total = 40;
  ASSERT_TRUE(db->FinishSession(s1, end).ok());
  end.total = 70;
  end.trustworthy = false;
  ASSERT_TRUE(db->FinishSession(s2, end).ok());
  std::vector<SessionRow> rows;
  ASSERT_TRUE(db->ListSessions({}, &rows).ok());
  EXPECT_EQ(rows.size(), 3u);
  SessionFilter f;
  f.trainee = "Ada";
  ASSERT_TRUE(db->ListSessions(f, &rows).ok());
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0].id, s1);
  f = {};
  f.scenario = "probe";
  ASSERT_TRUE(db->ListSessions(f, &rows).ok());
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0].id, s3);
  EXPECT_EQ(rows[0].status, SessionStatus::kRecording);
  f = {};
  f.since = "2999-01-01";
  ASSERT_TRUE(db->ListSessions(f, &rows).ok());
  EXPECT_TRUE(rows.empty());
  f = {};
  f.until = "2999-01-01";
  f.since = "2000";
  ASSERT_TRUE(db->ListSessions(f, &rows).ok());
  EXPECT_EQ(rows.size(), 3u);
  std::vector<LearningPoint> curve;
  ASSERT_TRUE(db->LearningCurve(rows[0].trainee_id, "cavity", &curve).ok());
  ASSERT_EQ(curve.size(), 2u);
  EXPECT_EQ(curve[0].session_id, s1);
  EXPECT_DOUBLE_EQ(curve[1].total, 70);
  EXPECT_FALSE(curve[1].trustworthy);
}

TEST_F(DatabaseTest, LiveRecordingSessionIsNotMarkedInterrupted) {
  auto writer = OpenNew();
  const std::int64_t id = AddSession(writer.get());  // this process, alive
  std::unique_ptr<Database> reader;
  ASSERT_TRUE(Database::Open(path_, false, &reader).ok());
  EXPECT_EQ(reader->interrupted_on_open(), 0);
  SessionRow row;
  ASSERT_TRUE(reader->GetSession(id, &row).ok());
  EXPECT_EQ(row.status, SessionStatus::kRecording);
}

TEST_F(DatabaseTest, DeadOrReusedPidSessionsAreMarkedInterruptedOnce) {
  auto db = OpenNew();
  const std::int64_t dead = AddSession(db.get());
  const std::int64_t reused = AddSession(db.get());
  const std::int64_t live = AddSession(db.get());
  const std::vector<haptics::ServoSample> a = Samples(0, 100);
  ASSERT_TRUE(db->AppendChunk(dead, 0, 0, 100, EncodeChunk(a.data(), 100)).ok());
  ASSERT_TRUE(db->AppendChunk(dead, 1, 100, 50, EncodeChunk(a.data(), 50)).ok());
  // A child that exits at once and is reaped: its pid is gone.
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) _exit(0);
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  sqlite3* h = db->handle();
  ASSERT_EQ(sqlite3_exec(h, ("UPDATE sessions SET pid = " + std::to_string(child) + " WHERE id = " + std::to_string(dead)).c_str(),
                         nullptr, nullptr, nullptr),
            SQLITE_OK);
  // This process's pid with another start time: a pid reused by a new process.
  ASSERT_EQ(sqlite3_exec(h, ("UPDATE sessions SET pid_start = pid_start - 1 WHERE id = " + std::to_string(reused)).c_str(),
                         nullptr, nullptr, nullptr),
            SQLITE_OK);
  std::unique_ptr<Database> second;
  ASSERT_TRUE(Database::Open(path_, false, &second).ok());
  EXPECT_EQ(second->interrupted_on_open(), 2);
  SessionRow row;
  ASSERT_TRUE(second->GetSession(dead, &row).ok());
  EXPECT_EQ(row.status, SessionStatus::kInterrupted);
  EXPECT_EQ(row.ticks, 150);  // the recorded ticks
  EXPECT_DOUBLE_EQ(row.duration_s, 0.15);
  EXPECT_TRUE(row.ended.empty());
  ASSERT_TRUE(second->GetSession(reused, &row).ok());
  EXPECT_EQ(row.status, SessionStatus::kInterrupted);
  ASSERT_TRUE(second->GetSession(live, &row).ok());
  EXPECT_EQ(row.status, SessionStatus::kRecording);
  std::unique_ptr<Database> third;
  ASSERT_TRUE(Database::Open(path_, false, &third).ok());
  EXPECT_EQ(third->interrupted_on_open(), 0);
  // An interrupted session cannot be finished.
  EXPECT_FALSE(third->FinishSession(dead, SessionEnd()).ok());
}

}  // namespace
}  // namespace pliant::curriculum
