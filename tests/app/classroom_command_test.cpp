// `pliant server`, `pliant sync`, and `pliant db|replay --server` as a school uses them, run as real
// processes against the real PostgreSQL of ctest's fixture `classroom_server` (tests/CMakeLists.txt).
// Each test works in a database and with logins of its own.
#include <libpq-fe.h>
#include <stdlib.h>
#include <sys/stat.h>

#include <nlohmann/json.hpp>
#include <random>
#include <set>

#include "cli_test.h"
#include "test_pg.h"

namespace pliant::test {
namespace {

using nlohmann::json;

std::string FirstLine(const fs::path& p) {
  std::ifstream in(p);
  std::string line;
  std::getline(in, line);
  return line;
}

class ClassroomCommands : public CliTest {
 protected:
  void SetUp() override {
    CliTest::SetUp();
    const std::string su = test::FixtureClusterUrl();
    if (su.empty()) GTEST_SKIP() << "no classroom server: run through ctest, whose fixture classroom_server starts one";
    static std::mt19937_64 rng(std::random_device{}());
    tag_ = "c" + std::to_string(rng() % 100000000);
    const std::string error = test::CreateDatabase(su, "school_" + tag_);
    ASSERT_TRUE(error.empty()) << error;
    owner_url_ = test::WithDatabase(su, "school_" + tag_);
    // The same server without the superuser's credentials: what a station's config names.
    const std::string port = FirstLine(fs::path(std::getenv("PLIANT_TEST_PG_DIR")) / "port");
    url_ = "postgresql://127.0.0.1:" + port + "/school_" + tag_ + "?sslmode=require";
    // Each process finds its config and data under the test directory, never the user's.
    setenv("XDG_CONFIG_HOME", (dir_ / "config").c_str(), 1);
    setenv("XDG_DATA_HOME", (dir_ / "data").c_str(), 1);
    unsetenv("PLIANT_CLASSROOM_CONFIG");
    unsetenv("PLIANT_PASSWORD");
    unsetenv("PGPASSWORD");
  }
  RunResult Pliant(const std::vector<std::string>& args) { return RunExe(PLIANT_EXE, args); }
  // An account with its password in a file; returns the login.
  std::string AddUser(const std::string& name, const std::string& kind, const std::vector<std::string>& extra = {}) {
    const std::string login = tag_ + "_" + name;
    Write(name + ".pw", "pw-of-" + name + "\n");
    std::vector<std::string> args = {"server", "add-user", owner_url_, "--login", login, "--kind", kind,
                                     "--new-password-file", name + ".pw"};
    args.insert(args.end(), extra.begin(), extra.end());
    const RunResult r = Pliant(args);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return login;
  }
  // The station's classroom config (in this test's XDG_CONFIG_HOME).
  void WriteConfig(const std::string& body) {
    fs::create_directories(dir_ / "config" / "pliant");
    std::ofstream(dir_ / "config" / "pliant" / "classroom.json") << body;
  }
  void ConfigureStation(const std::string& login, const std::string& name, const std::string& url) {
    WriteConfig(json{{"server", url}, {"user", login}, {"password_file", (dir_ / (name + ".pw")).string()}}.dump());
  }

  std::string tag_, owner_url_, url_;
};

TEST_F(ClassroomCommands, ASchoolSharesOneServer) {
  RunResult r = Pliant({"server", "init", owner_url_});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("schema v0 -> v2"), std::string::npos) << r.out;
  r = Pliant({"server", "init", owner_url_});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("schema v2 is current"), std::string::npos) << r.out;
  const std::string station1 = AddUser("station1", "station");
  const std::string station2 = AddUser("station2", "station");
  const std::string ines = AddUser("ines", "instructor");
  const std::string ada = AddUser("ada", "trainee", {"--trainee", "Ada O'Hara", "--cohort", "2027a"});
  const std::string bob = AddUser("bob", "trainee", {"--trainee", "Bob\"; DROP TABLE sessions; --", "--cohort", "2027b"});
  ASSERT_EQ(Pliant({"server", "assign", owner_url_, "--login", ines, "--cohort", "2027a"}).exit_code, 0);

  // Station 1 has a config: each recorded session is pushed right after it.
  ConfigureStation(station1, "station1", url_);
  r = Pliant({"run", "cavity_exploration", "--trainee", "Ada O'Hara", "--cohort", "2027a", "--db", "s1.db"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("session 1 pushed to " + station1 + "@127.0.0.1"), std::string::npos) << r.err;
  // Station 2 was offline (no config while it recorded), then syncs everything at once.
  fs::remove(dir_ / "config" / "pliant" / "classroom.json");
  for (const char* trainee : {"Ada O'Hara", "Bob\"; DROP TABLE sessions; --"}) {
    r = Pliant({"run", "cavity_exploration", "--trainee", trainee, "--db", "s2.db"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(r.err.find("pushed"), std::string::npos) << r.err;
  }
  r = Pliant({"sync", "--server", url_, "--user", station2, "--password-file", "station2.pw", "--db", "s2.db", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  json sync = json::parse(r.out, nullptr, false);
  ASSERT_TRUE(sync.is_object()) << r.out;
  EXPECT_EQ(sync["sessions_pushed"], 2);
  EXPECT_TRUE(sync["ok"].get<bool>());
  EXPECT_NE(r.err.find("session 2/2"), std::string::npos) << "progress on stderr: " << r.err;
  // Again: nothing to push.
  r = Pliant({"sync", "--server", url_, "--user", station2, "--password-file", "station2.pw", "--db", "s2.db", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(json::parse(r.out)["sessions_pushed"], 0);

  // The instructor sees her cohort's sessions from both stations, not the other cohort's.
  r = Pliant({"db", "--server", url_, "--user", ines, "--password-file", "ines.pw", "sessions", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  json listed = json::parse(r.out, nullptr, false);
  ASSERT_TRUE(listed.is_object()) << r.out;
  ASSERT_EQ(listed["sessions"].size(), 2u) << r.out;
  std::set<std::string> stations;
  for (const json& s : listed["sessions"]) {
    EXPECT_EQ(s["trainee"], "Ada O'Hara");
    stations.insert(s["station"].get<std::string>());
  }
  EXPECT_EQ(stations, (std::set<std::string>{station1, station2}));
  // A trainee sees only her own; the other trainee's name with SQL in it round-trips as text.
  r = Pliant({"db", "--server", url_, "--user", bob, "--password-file", "bob.pw", "sessions", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  listed = json::parse(r.out);
  ASSERT_EQ(listed["sessions"].size(), 1u);
  EXPECT_EQ(listed["sessions"][0]["trainee"], "Bob\"; DROP TABLE sessions; --");
  r = Pliant({"db", "--server", url_, "--user", ada, "--password-file", "ada.pw", "sessions", "--cohort", "2027b", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(json::parse(r.out)["sessions"].empty());

  // A replay fetched from the server re-simulates bit for bit, as the local one does.
  r = Pliant({"db", "--server", url_, "--user", ines, "--password-file", "ines.pw", "sessions", "--json"});
  const std::string uuid = json::parse(r.out)["sessions"][0]["uuid"].get<std::string>();
  r = Pliant({"replay", uuid.substr(0, 8), "--server", url_, "--user", ines, "--password-file", "ines.pw", "--verify",
              "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json replay = json::parse(r.out, nullptr, false);
  ASSERT_TRUE(replay.is_object()) << r.out;
  EXPECT_TRUE(replay["bit_identical"].get<bool>());
  EXPECT_EQ(replay["uuid"], uuid);
  // Bob cannot fetch Ada's session, even by its full UUID.
  r = Pliant({"replay", uuid, "--server", url_, "--user", bob, "--password-file", "bob.pw"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("not one this account may read"), std::string::npos) << r.err;

  // A report of that session from the server: its learning curve spans both stations' attempts.
  r = Pliant({"report", uuid.substr(0, 8), "--server", url_, "--user", ines, "--password-file", "ines.pw", "--out",
              "report", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json report = json::parse(r.out, nullptr, false);
  ASSERT_TRUE(report.is_object()) << r.out;
  EXPECT_EQ(report["session"], uuid);
  EXPECT_EQ(report["attempts"], 2);  // Ada's attempts on station 1 and station 2
  EXPECT_GT(report["recorded_ticks"].get<int>(), 1000);
  EXPECT_TRUE(fs::exists(dir_ / "report" / "report.md"));
  EXPECT_TRUE(fs::exists(dir_ / "report" / "learning_curve.png"));
  EXPECT_NE(ReadAll(dir_ / "report" / "report.md").find("2 scored attempts"), std::string::npos);

  // The cohort's report from the server spans both stations; the station's own file has its one.
  r = Pliant({"report", "--cohort", "2027a", "--server", url_, "--user", ines, "--password-file", "ines.pw", "--out",
              "cohort", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  json cohort = json::parse(r.out, nullptr, false);
  ASSERT_TRUE(cohort.is_object()) << r.out;
  EXPECT_EQ(cohort["sessions"], 2);
  EXPECT_EQ(cohort["trainees"], json::array({"Ada O'Hara"}));
  ASSERT_EQ(cohort["scenarios"].size(), 1u);
  EXPECT_EQ(cohort["scenarios"][0]["trainees"][0]["attempts"], 2);
  EXPECT_TRUE(fs::exists(dir_ / "cohort" / "cohort.md"));
  EXPECT_TRUE(fs::exists(dir_ / "cohort" / "curves_cavity_exploration.png"));
  r = Pliant({"report", "--cohort", "2027a", "--db", "s1.db", "--out", "cohort-local", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(json::parse(r.out)["sessions"], 1);
  // The instructor of 2027a reads nothing of 2027b, even in a cohort report.
  r = Pliant({"report", "--cohort", "2027b", "--server", url_, "--user", ines, "--password-file", "ines.pw", "--out",
              "cohort-b", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(json::parse(r.out)["sessions"], 0);

  // Status as the instructor, over TLS.
  r = Pliant({"server", "status", url_, "--user", ines, "--password-file", "ines.pw", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json status = json::parse(r.out);
  EXPECT_TRUE(status["tls"].get<bool>());
  EXPECT_EQ(status["kind"], "instructor");
  EXPECT_EQ(status["sessions"], 2);
}

TEST_F(ClassroomCommands, BadConfigUnreachableServerAndWrongPasswordsAreClearErrors) {
  ASSERT_EQ(Pliant({"server", "init", owner_url_}).exit_code, 0);
  const std::string station = AddUser("station1", "station");
  const std::string ada = AddUser("ada", "trainee", {"--trainee", "Ada"});
  RunResult r = Pliant({"run", "cavity_exploration", "--trainee", "Ada", "--db", "s1.db"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // No server configured: sync says how to configure one.
  r = Pliant({"sync", "--db", "s1.db"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("no classroom server"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("classroom.json"), std::string::npos) << r.err;
  // A config with a typo names the file and the field.
  WriteConfig("{\"server\": \"" + url_ + "\", \"usr\": \"x\"}");
  r = Pliant({"sync", "--db", "s1.db"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("classroom.json: unknown field \"usr\""), std::string::npos) << r.err;
  // A FIFO where the config should be is refused at once (no read that waits for a writer).
  fs::remove(dir_ / "config" / "pliant" / "classroom.json");
  ASSERT_EQ(mkfifo((dir_ / "config" / "pliant" / "classroom.json").c_str(), 0600), 0);
  r = Pliant({"sync", "--db", "s1.db"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("cannot read the classroom config (a FIFO"), std::string::npos) << r.err;
  fs::remove(dir_ / "config" / "pliant" / "classroom.json");
  WriteConfig("[1, 2]");
  r = Pliant({"sync", "--db", "s1.db"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("must be a JSON object"), std::string::npos) << r.err;
  // The server unreachable (a network cut): exit 3, nothing marked pushed; the run still records.
  ConfigureStation(station, "station1", "postgresql://127.0.0.1:1/school");
  r = Pliant({"run", "cavity_exploration", "--trainee", "Ada", "--db", "s1.db"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("session 2 not pushed"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("pliant sync pushes it later"), std::string::npos) << r.err;
  r = Pliant({"sync", "--db", "s1.db"});
  EXPECT_EQ(r.exit_code, 3) << r.err;
  EXPECT_NE(r.err.find("cannot connect"), std::string::npos) << r.err;
  // Back online: both sessions go.
  ConfigureStation(station, "station1", url_);
  r = Pliant({"sync", "--db", "s1.db", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(json::parse(r.out)["sessions_pushed"], 2);
  // A wrong password is refused (exit 2, the password never printed) and counted on the server.
  Write("wrong.pw", "not-adas-password\n");
  r = Pliant({"db", "--server", url_, "--user", ada, "--password-file", "wrong.pw", "sessions"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("password authentication failed"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("not-adas-password"), std::string::npos);
  r = Pliant({"server", "status", owner_url_, "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(json::parse(r.out)["failed_sign_ins"], 1);
  // Ada changes her password: the new one signs in, the old one no longer does.
  Write("ada-new.pw", "ada-second-password\n");
  r = Pliant({"server", "passwd", url_, "--user", ada, "--password-file", "ada.pw", "--new-password-file", "ada-new.pw"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("password of \"" + ada + "\" set"), std::string::npos) << r.out;
  EXPECT_EQ(Pliant({"db", "--server", url_, "--user", ada, "--password-file", "ada-new.pw", "sessions"}).exit_code, 0);
  EXPECT_EQ(Pliant({"db", "--server", url_, "--user", ada, "--password-file", "ada.pw", "sessions"}).exit_code, 2);
  // Account rules the client checks before the server: short passwords, unknown kinds.
  Write("short.pw", "1234567\n");
  r = Pliant({"server", "add-user", owner_url_, "--login", tag_ + "_x", "--kind", "trainee", "--new-password-file", "short.pw"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("at least 8 characters"), std::string::npos) << r.err;
  r = Pliant({"server", "add-user", owner_url_, "--login", tag_ + "_x", "--kind", "root", "--new-password-file", "short.pw"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--kind must be trainee, instructor, admin or station"), std::string::npos) << r.err;
  // The server's own rule: a trainee may not add accounts.
  Write("new.pw", "long-enough-password\n");
  r = Pliant({"server", "add-user", url_, "--user", ada, "--password-file", "ada-new.pw", "--login", tag_ + "_y", "--kind",
              "admin", "--new-password-file", "new.pw"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("permission denied"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace pliant::test
