// `pliant run SCENARIO --trainee`, `pliant replay` and the database they write, run as real
// processes on a real SQLite file in a fresh directory per test.
#include <fcntl.h>
#include <signal.h>
#include <sqlite3.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <nlohmann/json.hpp>
#include <thread>

#include "pliant/curriculum/recording.h"

#include "cli_test.h"

namespace pliant::test {
namespace {

using nlohmann::json;

constexpr const char* kScenario = "cavity_exploration";

class SessionCommands : public CliTest {
 protected:
  RunResult Pliant(const std::vector<std::string>& args) { return RunExe(PLIANT_EXE, args); }

  // One value of a query on the database file (read-only connection of the test's own).
  std::string Query(const std::string& db, const std::string& sql) {
    sqlite3* h = nullptr;
    std::string value;
    if (sqlite3_open_v2((dir_ / db).c_str(), &h, SQLITE_OPEN_READONLY, nullptr) == SQLITE_OK) {
      sqlite3_busy_timeout(h, 5000);
      sqlite3_stmt* st = nullptr;
      if (sqlite3_prepare_v2(h, sql.c_str(), -1, &st, nullptr) == SQLITE_OK && sqlite3_step(st) == SQLITE_ROW) {
        const unsigned char* text = sqlite3_column_text(st, 0);
        if (text != nullptr) value = reinterpret_cast<const char*>(text);
      }
      sqlite3_finalize(st);
    }
    sqlite3_close(h);
    return value;
  }

  json RecordOne(const std::string& db, const std::string& trainee) {
    const RunResult r = Pliant({"run", kScenario, "--trainee", trainee, "--db", db, "--json"});
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return json::parse(r.out, nullptr, false);
  }
};

TEST_F(SessionCommands, RunScenarioWithTraineeRecordsEveryTickAndTheScore) {
  const json run = RecordOne("t.db", "Ada Lovelace");
  ASSERT_TRUE(run.is_object());
  ASSERT_TRUE(run.contains("session"));
  EXPECT_EQ(run["session"], 1);
  const double total = run["score"]["total"].get<double>();
  EXPECT_GE(total, 0.0);
  EXPECT_LE(total, 100.0);
  for (const char* key : {"coverage", "force_band", "overshoot", "forbidden", "time", "path", "smoothness"})
    EXPECT_TRUE(run["score"]["breakdown"]["components"].contains(key)) << key;
  EXPECT_EQ(run["quality"]["scenario_hash"], run["scenario_hash"]);

  // The file: one completed session whose recording holds every tick in chunks of <= 100 ticks.
  EXPECT_EQ(Query("t.db", "PRAGMA integrity_check"), "ok");
  EXPECT_EQ(Query("t.db", "SELECT status FROM sessions WHERE id = 1"), "completed");
  EXPECT_EQ(Query("t.db", "SELECT name FROM trainees"), "Ada Lovelace");
  EXPECT_EQ(Query("t.db", "SELECT SUM(ticks) FROM recordings WHERE session_id = 1"),
            std::to_string(run["ticks"].get<long long>()));
  EXPECT_EQ(Query("t.db", "SELECT MAX(ticks) <= 100 FROM recordings"), "1");
  EXPECT_NEAR(std::stod(Query("t.db", "SELECT total FROM scores WHERE session_id = 1")), total, 1e-9);

  // A second attempt of the same trainee is a second session of the same trainee and scenario.
  const json again = RecordOne("t.db", "Ada Lovelace");
  EXPECT_EQ(again["session"], 2);
  EXPECT_EQ(Query("t.db", "SELECT COUNT(*) FROM trainees"), "1");
  EXPECT_EQ(Query("t.db", "SELECT COUNT(*) FROM scenarios"), "1");
  // Virtual time is deterministic: the same script gives the same forces and score.
  EXPECT_EQ(again["trace_hash"], run["trace_hash"]);
  EXPECT_EQ(again["score"]["total"], run["score"]["total"]);
}

TEST_F(SessionCommands, ReplayVerifyReproducesAVirtualTimeSessionBitForBit) {
  const json run = RecordOne("t.db", "trainee");
  const RunResult r = Pliant({"replay", "1", "--db", "t.db", "--verify", "--json", "--csv", "replay.csv"});
  ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
  const json rep = json::parse(r.out);
  EXPECT_TRUE(rep["bit_identical"].get<bool>());
  EXPECT_EQ(rep["max_force_error_n"].get<double>(), 0.0);
  EXPECT_EQ(rep["ticks"], run["ticks"]);
  EXPECT_EQ(rep["trace_hash"], run["trace_hash"]);
  EXPECT_EQ(rep["recorded_trace_hash"], run["trace_hash"]);
  EXPECT_EQ(rep["score"]["total"], run["score"]["total"]);
  EXPECT_TRUE(rep["verify"]["ok"].get<bool>());
  EXPECT_TRUE(fs::exists(dir_ / "replay.csv"));
}

TEST_F(SessionCommands, ReplayVerifyUsesTheRecordedMargin) {
  // A session run with --margin stores it with its settings, and the replay uses it: bit for bit
  // (the canal, where the margin changes the trace; with the scene's 0.1 mm the replay differs).
  const RunResult run = Pliant({"run", "canal_negotiation", "--margin", "0.00005",
                                "--trainee", "T", "--db", "t.db", "--json"});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const json settings = json::parse(Query("t.db", "SELECT settings FROM sessions WHERE id = 1"));
  EXPECT_DOUBLE_EQ(settings["margin_m"].get<double>(), 5e-5);
  const RunResult r = Pliant({"replay", "1", "--db", "t.db", "--verify", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
  const json rep = json::parse(r.out);
  EXPECT_TRUE(rep["bit_identical"].get<bool>());
  EXPECT_EQ(rep["trace_hash"], json::parse(run.out)["trace_hash"]);
}

TEST_F(SessionCommands, ReplayVerifyUsesTheRecordedCollisionMethod) {
  // A session run with the distance field stores the method and the voxel with its settings; the
  // replay bakes the same field and reproduces the run bit for bit.
  const RunResult run = Pliant({"run", "canal_negotiation", "--collision", "distance_field",
                                "--field-voxel", "0.00012", "--max-ticks", "6000", "--trainee", "T",
                                "--db", "t.db", "--json"});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const json settings = json::parse(Query("t.db", "SELECT settings FROM sessions WHERE id = 1"));
  EXPECT_EQ(settings["collision"], "distance_field");
  EXPECT_DOUBLE_EQ(settings["field_voxel_m"].get<double>(), 1.2e-4);
  const RunResult r = Pliant({"replay", "1", "--db", "t.db", "--verify", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
  const json rep = json::parse(r.out);
  EXPECT_TRUE(rep["bit_identical"].get<bool>());
  EXPECT_EQ(rep["trace_hash"], json::parse(run.out)["trace_hash"]);
}

TEST_F(SessionCommands, ReplayVerifyUsesTheRecordedForceShading) {
  // The canal scene shades its exact contacts (simulation.force_shading); a session run with
  // --no-force-shading stores that with its settings, and the replay uses it, not the scene's:
  // bit for bit (in the canal the normals change the trace).
  const RunResult run = Pliant({"run", "canal_negotiation", "--no-force-shading", "--max-ticks", "6000",
                                "--trainee", "T", "--db", "t.db", "--json"});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const json settings = json::parse(Query("t.db", "SELECT settings FROM sessions WHERE id = 1"));
  EXPECT_EQ(settings["force_shading"], false);
  const RunResult r = Pliant({"replay", "1", "--db", "t.db", "--verify", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
  const json rep = json::parse(r.out);
  EXPECT_TRUE(rep["bit_identical"].get<bool>());
  EXPECT_EQ(rep["trace_hash"], json::parse(run.out)["trace_hash"]);
}

TEST_F(SessionCommands, ReplayVerifyReproducesARealTimeSessionBeforeSafety) {
  // Real time on this loaded machine: deadline misses zero the commanded force and the governor
  // may change the model; the replay follows the recorded rungs and compares the forces before
  // safety, which the same build reproduces exactly.
  const RunResult run = Pliant({"run", kScenario, "--realtime", "--max-ticks", "2500", "--trainee", "T", "--db", "t.db", "--json"});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const RunResult r = Pliant({"replay", "1", "--db", "t.db", "--verify", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
  const json rep = json::parse(r.out);
  EXPECT_EQ(rep["mode"], "realtime");
  EXPECT_EQ(rep["ticks"], json::parse(run.out)["ticks"]);
  EXPECT_TRUE(rep["bit_identical"].get<bool>());
  EXPECT_TRUE(rep["verify"]["ok"].get<bool>());
}

TEST_F(SessionCommands, ReplayVerifyFailsWhenTheRecordedForcesDiffer) {
  RecordOne("t.db", "trainee");
  // Change one recorded force of chunk 3: the first record's force_n.x gets 1 N added.
  sqlite3* h = nullptr;
  ASSERT_EQ(sqlite3_open((dir_ / "t.db").c_str(), &h), SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  ASSERT_EQ(sqlite3_prepare_v2(h, "SELECT data FROM recordings WHERE session_id = 1 AND chunk = 3", -1, &st, nullptr), SQLITE_OK);
  ASSERT_EQ(sqlite3_step(st), SQLITE_ROW);
  std::vector<unsigned char> blob(static_cast<const unsigned char*>(sqlite3_column_blob(st, 0)),
                                  static_cast<const unsigned char*>(sqlite3_column_blob(st, 0)) + sqlite3_column_bytes(st, 0));
  sqlite3_finalize(st);
  // The recorder writes compact chunks (recording.h): decoded, changed, encoded again.
  std::vector<pliant::haptics::ServoSample> samples;
  ASSERT_TRUE(pliant::curriculum::DecodeChunk(blob.data(), blob.size(), "chunk 3", &samples).ok());
  ASSERT_FALSE(samples.empty());
  samples[0].force_n.x() += 1.0;
  blob = pliant::curriculum::EncodeChunkCompact(samples.data(), static_cast<int>(samples.size()));
  ASSERT_EQ(sqlite3_prepare_v2(h, "UPDATE recordings SET data = ? WHERE session_id = 1 AND chunk = 3", -1, &st, nullptr), SQLITE_OK);
  sqlite3_bind_blob(st, 1, blob.data(), static_cast<int>(blob.size()), SQLITE_TRANSIENT);
  ASSERT_EQ(sqlite3_step(st), SQLITE_DONE);
  sqlite3_finalize(st);
  sqlite3_close(h);

  const RunResult r = Pliant({"replay", "1", "--db", "t.db", "--verify", "--json"});
  EXPECT_EQ(r.exit_code, 3) << r.out << r.err;
  const json rep = json::parse(r.out, nullptr, false);
  ASSERT_TRUE(rep.is_object());
  EXPECT_FALSE(rep["bit_identical"].get<bool>());
  EXPECT_EQ(rep["first_mismatch_tick"].get<long long>(),
            std::stoll(Query("t.db", "SELECT first_tick FROM recordings WHERE session_id = 1 AND chunk = 3")));
  EXPECT_NEAR(rep["max_force_error_n"].get<double>(), 1.0, 1e-9);
  EXPECT_NE(r.err.find("--verify failed"), std::string::npos) << r.err;
}

TEST_F(SessionCommands, ReplayWithAnotherInstrumentAnswersWhatIf) {
  const json run = RecordOne("t.db", "trainee");
  const RunResult r = Pliant({"replay", "1", "--db", "t.db", "--instrument", "surgical_probe", "--verify", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json rep = json::parse(r.out);
  EXPECT_EQ(rep["instrument"], "surgical_probe");
  EXPECT_EQ(rep["ticks"], run["ticks"]);  // the same poses, tick for tick
  EXPECT_FALSE(rep["bit_identical"].get<bool>());
  EXPECT_GT(rep["max_force_error_n"].get<double>(), 0.0);
  EXPECT_NE(rep["verify"]["verdict"].get<std::string>().find("not checked"), std::string::npos);

  const RunResult bad = Pliant({"replay", "1", "--db", "t.db", "--instrument", "scalpel"});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("dental_explorer"), std::string::npos) << bad.err;  // lists the presets
}

TEST_F(SessionCommands, ReplayErrorsNameTheDatabaseAndTheSession) {
  RunResult r = Pliant({"replay", "1", "--db", "missing.db"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("missing.db"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir_ / "missing.db"));  // a reader never creates the file
  RecordOne("t.db", "trainee");
  r = Pliant({"replay", "7", "--db", "t.db"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("7"), std::string::npos) << r.err;
  r = Pliant({"replay", "one", "--db", "t.db"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("SESSION must be a positive integer"), std::string::npos) << r.err;
}

TEST_F(SessionCommands, BadInputWritesNoRows) {
  const fs::path scenario = fs::path(PLIANT_ASSET_DIR) / "scenarios" / (std::string(kScenario) + ".json");
  const fs::path script = fs::path(PLIANT_ASSET_DIR) / "scripts" / (std::string(kScenario) + "-good.json");
  json good_scenario = json::parse(ReadAll(scenario));
  const std::string scene_ref = good_scenario["scene"].get<std::string>();
  good_scenario["scene"] = scene_ref.rfind("@scenes/", 0) == 0
                               ? (fs::path(PLIANT_ASSET_DIR) / "scenes" / scene_ref.substr(8)).string()
                               : (scenario.parent_path() / scene_ref).lexically_normal().string();

  // A scenario with an unknown field, one with a missing mesh, a script with NaN, a script whose
  // times go backwards: each exits 2 naming the file, and the database is not even created.
  json unknown = good_scenario;
  unknown["colour"] = "red";
  Write("unknown.json", unknown.dump(2));
  json scene = json::parse(ReadAll(good_scenario["scene"].get<std::string>()));
  scene["objects"][0]["mesh"] = "no_such_mesh.stl";
  Write("scene_missing_mesh.json", scene.dump(2));
  json missing_mesh = good_scenario;
  missing_mesh["scene"] = "scene_missing_mesh.json";
  Write("missing_mesh.json", missing_mesh.dump(2));
  json nan_script = json::parse(ReadAll(script));
  // JSON has no NaN: the parser stops at it and names the file and line.
  Write("nan_script.json", [&] {
    std::string text = nan_script.dump(2);
    const size_t at = text.find("\"duration\": ");
    return at == std::string::npos ? text : text.substr(0, at) + "\"duration\": NaN" + text.substr(text.find_first_of(",}\n", at + 12));
  }());
  json backwards = nan_script;
  backwards["segments"] = json::array({{{"type", "move"}, {"to", {0, 0, 0}}, {"duration", -1}}});
  Write("backwards.json", backwards.dump(2));

  struct Case { std::vector<std::string> args; std::string names; };
  const std::vector<Case> cases = {
      {{"run", "unknown.json", "--stylus", script.string()}, "colour"},
      {{"run", "missing_mesh.json", "--stylus", script.string()}, "no_such_mesh.stl"},
      {{"run", kScenario, "--stylus", "nan_script.json"}, "nan_script.json"},
      {{"run", kScenario, "--stylus", "backwards.json"}, "duration"},
  };
  for (const Case& c : cases) {
    std::vector<std::string> args = c.args;
    for (const char* a : {"--trainee", "T", "--db", "t.db"}) args.push_back(a);
    const RunResult r = Pliant(args);
    EXPECT_EQ(r.exit_code, 2) << args[1] << " " << args[3] << ": " << r.err;
    EXPECT_NE(r.err.find(c.names), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(dir_ / "t.db")) << args[1] << " " << args[3];
  }
  // With a database that exists already, nothing is added to it either.
  RecordOne("t.db", "first");
  for (const Case& c : cases) {
    std::vector<std::string> args = c.args;
    for (const char* a : {"--trainee", "T", "--db", "t.db"}) args.push_back(a);
    EXPECT_EQ(Pliant(args).exit_code, 2);
  }
  EXPECT_EQ(Query("t.db", "SELECT COUNT(*) FROM sessions"), "1");
  EXPECT_EQ(Query("t.db", "SELECT COUNT(*) FROM trainees"), "1");
}

TEST_F(SessionCommands, CommandLineRulesForSessions) {
  RunResult r = Pliant({"run", kScenario, "--db", "t.db"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--db needs --trainee"), std::string::npos) << r.err;
  r = Pliant({"run", "cavity_molar", "--trainee", "T", "--db", "t.db"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("SCENARIO"), std::string::npos) << r.err;
  r = Pliant({"run", kScenario, "--trainee", "", "--db", "t.db"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_FALSE(fs::exists(dir_ / "t.db"));
  // A name with a control character is refused before the database is even created.
  r = Pliant({"run", kScenario, "--trainee", "Ada\x01", "--db", "t.db"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("control characters"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir_ / "t.db"));
  // A database path that cannot be a file names it and exits 2.
  fs::create_directories(dir_ / "adir");
  r = Pliant({"run", kScenario, "--trainee", "Ada", "--db", "adir"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("adir"), std::string::npos) << r.err;
  // A scored run without --trainee records nothing but still scores.
  r = Pliant({"run", kScenario, "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json j = json::parse(r.out);
  EXPECT_TRUE(j["session"].is_null());
  EXPECT_TRUE(j["score"]["total"].is_number());
}

TEST_F(SessionCommands, DefaultDatabaseLivesInTheXdgDataDirectory) {
  const RunResult r = RunExe("env", {"XDG_DATA_HOME=" + (dir_ / "xdg").string(), PLIANT_EXE, "run", kScenario,
                                     "--trainee", "T", "--max-ticks", "300", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::exists(dir_ / "xdg" / "pliant" / "pliant.db"));
  EXPECT_EQ(json::parse(r.out)["db"], (dir_ / "xdg" / "pliant" / "pliant.db").string());
}

TEST_F(SessionCommands, KillNineDuringARealTimeSessionLeavesItInterruptedWholeAndReplayable) {
  // (The bound on what is lost, at most the last chunk, is RecorderTest's kill -9 test.)
  // A real-time session of a real process, killed with SIGKILL once a few chunks are committed.
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    if (chdir(dir_.c_str()) != 0) _exit(127);
    const int null_fd = ::open("/dev/null", 0);
    dup2(null_fd, 1);
    dup2(null_fd, 2);
    execl(PLIANT_EXE, PLIANT_EXE, "run", kScenario, "--realtime", "--trainee", "T", "--db", "t.db",
          static_cast<char*>(nullptr));
    _exit(127);
  }
  // Read while it records (WAL: a reader does not block the recorder) until 5 chunks are there.
  int chunks = 0;
  for (int i = 0; i < 300 && chunks < 5; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    const std::string n = Query("t.db", "SELECT COUNT(*) FROM recordings");
    chunks = n.empty() ? 0 : std::stoi(n);
  }
  EXPECT_GE(chunks, 5);
  ASSERT_EQ(kill(child, SIGKILL), 0);
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFSIGNALED(status));

  EXPECT_EQ(Query("t.db", "SELECT status FROM sessions WHERE id = 1"), "recording");  // nobody has looked yet
  const RunResult show = Pliant({"db", "--db", "t.db", "sessions", "--json"});
  ASSERT_EQ(show.exit_code, 0) << show.err;
  EXPECT_EQ(Query("t.db", "SELECT status FROM sessions WHERE id = 1"), "interrupted");
  EXPECT_EQ(Query("t.db", "PRAGMA integrity_check"), "ok");
  // The chunks are contiguous from tick 0 (what was committed is whole).
  EXPECT_EQ(Query("t.db", "SELECT COUNT(*) = MAX(chunk) + 1 AND MIN(first_tick) = 0 FROM recordings WHERE session_id = 1"), "1");
  // And the interrupted session replays from what was kept.
  const RunResult rep = Pliant({"replay", "1", "--db", "t.db", "--json"});
  ASSERT_EQ(rep.exit_code, 0) << rep.err;
  EXPECT_GE(json::parse(rep.out)["ticks"].get<long long>(), 500);
}

// Starts `pliant ARGS...` in the test directory with stderr to `err_file`, optionally under a
// file-size limit (RLIMIT_FSIZE, bytes; SIGXFSZ ignored so a write past it fails with EFBIG as on
// a full disk). Returns the child's pid.
pid_t SpawnPliant(const fs::path& dir, const std::vector<std::string>& args, const std::string& err_file,
                  rlim_t file_size_limit = RLIM_INFINITY) {
  const pid_t child = fork();
  if (child != 0) return child;
  if (chdir(dir.c_str()) != 0) _exit(127);
  const int null_fd = ::open("/dev/null", O_RDWR);
  const int err_fd = ::open(err_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  dup2(null_fd, 0);
  dup2(null_fd, 1);
  dup2(err_fd, 2);
  if (file_size_limit != RLIM_INFINITY) {
    signal(SIGXFSZ, SIG_IGN);
    const rlimit limit{file_size_limit, file_size_limit};
    setrlimit(RLIMIT_FSIZE, &limit);
  }
  std::vector<char*> argv;
  argv.push_back(const_cast<char*>(PLIANT_EXE));
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  execv(PLIANT_EXE, argv.data());
  _exit(127);
}

// Issue 14, item 11: SIGINT (Ctrl-C) and SIGTERM of a recorded command-line run close its session
// at once as aborted with its ticks, exit 128 + the signal, and leave nothing for the next open.
TEST_F(SessionCommands, SigintAndSigtermCloseTheSessionAsAbortedWithItsTicksAtOnce) {
  int session = 0;
  for (const int sig : {SIGINT, SIGTERM}) {
    ++session;
    const std::string err = (dir_ / ("err" + std::to_string(sig))).string();
    const pid_t child = SpawnPliant(dir_, {"run", kScenario, "--realtime", "--trainee", "T", "--db", "t.db"}, err);
    ASSERT_GT(child, 0);
    int chunks = 0;
    for (int i = 0; i < 300 && chunks < 5; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      const std::string n = Query("t.db", "SELECT COUNT(*) FROM recordings WHERE session_id = " + std::to_string(session));
      chunks = n.empty() ? 0 : std::stoi(n);
    }
    ASSERT_GE(chunks, 5);
    ASSERT_EQ(kill(child, sig), 0);
    int status = 0;
    ASSERT_EQ(waitpid(child, &status, 0), child);
    ASSERT_TRUE(WIFEXITED(status)) << "the run must end itself, not be killed by the signal";
    EXPECT_EQ(WEXITSTATUS(status), 128 + sig);
    const std::string message = ReadAll(err);
    EXPECT_NE(message.find(sig == SIGINT ? "SIGINT: interrupted after " : "SIGTERM: interrupted after "),
              std::string::npos)
        << message;
    EXPECT_NE(message.find("closed as aborted with"), std::string::npos) << message;
    // Closed by the run itself: no other process has opened the database.
    const std::string id = std::to_string(session);
    EXPECT_EQ(Query("t.db", "SELECT status FROM sessions WHERE id = " + id), "aborted");
    EXPECT_EQ(Query("t.db", "SELECT ticks = (SELECT SUM(ticks) FROM recordings WHERE session_id = " + id +
                                ") AND ticks >= 500 FROM sessions WHERE id = " + id),
              "1");
    EXPECT_EQ(Query("t.db", "SELECT ended IS NOT NULL FROM sessions WHERE id = " + id), "1");
  }
  EXPECT_EQ(Query("t.db", "PRAGMA integrity_check"), "ok");
  const RunResult rep = Pliant({"replay", "2", "--db", "t.db", "--json"});
  ASSERT_EQ(rep.exit_code, 0) << rep.err;
  EXPECT_GE(json::parse(rep.out)["ticks"].get<long long>(), 500);
}

// Issue 14, item 11: a run whose database stops taking writes (a full disk: here RLIMIT_FSIZE, so
// a write past 1 MiB fails) was closed as aborted with 0 ticks although chunks were stored. It is
// closed with exactly the ticks stored (or, when even that write fails, marked interrupted with
// them at the next open), and what is stored replays.
TEST_F(SessionCommands, AFullDiskEndsTheSessionWithTheTicksItStored) {
  const std::string err = (dir_ / "err").string();
  const pid_t child = SpawnPliant(dir_, {"run", kScenario, "--trainee", "T", "--db", "t.db"}, err, 1 << 20);
  ASSERT_GT(child, 0);
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 3);
  const std::string message = ReadAll(err);
  EXPECT_NE(message.find("recording failed: "), std::string::npos) << message;
  EXPECT_NE(message.find(" ticks recorded"), std::string::npos) << message;
  // Open it as the next user would (no limit now): aborted by the run, or interrupted by this open.
  const RunResult show = Pliant({"db", "--db", "t.db", "sessions", "--json"});
  ASSERT_EQ(show.exit_code, 0) << show.err;
  const std::string final_status = Query("t.db", "SELECT status FROM sessions WHERE id = 1");
  EXPECT_TRUE(final_status == "aborted" || final_status == "interrupted") << final_status;
  const std::string stored = Query("t.db", "SELECT SUM(ticks) FROM recordings WHERE session_id = 1");
  ASSERT_FALSE(stored.empty());
  EXPECT_GE(std::stoll(stored), 100);
  EXPECT_EQ(Query("t.db", "SELECT ticks FROM sessions WHERE id = 1"), stored);
  EXPECT_NE(message.find(stored + " ticks recorded"), std::string::npos) << message;
  EXPECT_EQ(Query("t.db", "SELECT COUNT(*) = MAX(chunk) + 1 AND MIN(first_tick) = 0 FROM recordings WHERE session_id = 1"), "1");
  const RunResult rep = Pliant({"replay", "1", "--db", "t.db", "--json"});
  ASSERT_EQ(rep.exit_code, 0) << rep.err;
  EXPECT_EQ(std::to_string(json::parse(rep.out)["ticks"].get<long long>()), stored);
}

}  // namespace
}  // namespace pliant::test
