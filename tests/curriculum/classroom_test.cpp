// The classroom server (classroom.h) against a real PostgreSQL 15: the throw-away cluster that
// ctest's fixture `classroom_server` starts with scripts/pg-cluster (tests/CMakeLists.txt), and,
// for the tests that stop or crash a server, a private cluster of their own. Each test works in a
// database of its own, with logins of its own (roles are cluster-wide).
#include "pliant/curriculum/classroom.h"

#include <gtest/gtest.h>
#include <libpq-fe.h>
#include <sqlite3.h>
#include <signal.h>
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <mutex>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include "pliant/curriculum/database.h"
#include "pliant/curriculum/recording.h"
#include "test_pg.h"

namespace pliant::curriculum {
namespace {

namespace fs = std::filesystem;

std::string ReadLine(const fs::path& p) {
  std::ifstream in(p);
  std::string line;
  std::getline(in, line);
  return line;
}

std::string ReadAll(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

std::string RandomHex(int digits) {
  static std::mt19937_64 rng(std::random_device{}());
  static const char* kHex = "0123456789abcdef";
  std::string s;
  for (int i = 0; i < digits; ++i) s += kHex[rng() % 16];
  return s;
}

// Runs one statement on a libpq connection; the result's first value (or "ERROR: sqlstate message").
std::string Query(PGconn* c, const std::string& sql) {
  PGresult* r = PQexec(c, sql.c_str());
  std::string out;
  const ExecStatusType t = PQresultStatus(r);
  if (t == PGRES_TUPLES_OK) out = PQntuples(r) > 0 ? PQgetvalue(r, 0, 0) : "";
  else if (t == PGRES_COMMAND_OK) out = "OK";
  else {
    const char* state = PQresultErrorField(r, PG_DIAG_SQLSTATE);
    out = std::string("ERROR: ") + (state != nullptr ? state : "?") + " " + PQresultErrorMessage(r);
  }
  PQclear(r);
  return out;
}

// The superuser URL of a cluster made by scripts/pg-cluster, with its database replaced.
haptics::ServoSample Sample(std::int64_t tick) {
  haptics::ServoSample s;
  s.tick = tick;
  s.time_s = static_cast<double>(tick) * 1e-3;
  s.pose.position_m = Eigen::Vector3d(0.01 * std::sin(0.01 * static_cast<double>(tick)), 0.002, -0.001 * static_cast<double>(tick % 50));
  s.force_n = Eigen::Vector3d(0.001 * static_cast<double>(tick), -1.0 / static_cast<double>(tick + 3), 0.5);
  s.contacts = static_cast<int>(tick % 3);
  s.contact[0].object = static_cast<std::int32_t>(tick % 7);
  return s;
}

// A finished session of `ticks` ticks in compact chunks of 100, with a score and two events.
std::int64_t AddSession(Database& db, const std::string& trainee, const std::string& cohort, int ticks,
                        std::vector<haptics::ServoSample>* samples = nullptr) {
  TraineeRow t;
  EXPECT_TRUE(db.FindOrAddTrainee(trainee, cohort, &t).ok());
  ScenarioRow row;
  row.name = "cavity_exploration";
  row.hash = "0123456789abcdef";
  row.content = "{\"scene\": \"@scenes/cavity_molar\"}";
  row.scene_content = "{}";
  SessionStart start;
  start.trainee_id = t.id;
  EXPECT_TRUE(db.UpsertScenario(row, &start.scenario_id).ok());
  start.settings_json = "{\"model\": \"linear\"}";
  std::int64_t id = 0;
  core::Status s = db.BeginSession(start, &id);
  EXPECT_TRUE(s.ok()) << s.message();
  std::vector<haptics::ServoSample> all;
  for (int i = 0; i < ticks; ++i) all.push_back(Sample(i));
  for (int first = 0, chunk = 0; first < ticks; first += kMaxChunkTicks, ++chunk) {
    const int n = std::min(kMaxChunkTicks, ticks - first);
    s = db.AppendChunk(id, chunk, first, n, EncodeChunkCompact(all.data() + first, n));
    EXPECT_TRUE(s.ok()) << s.message();
  }
  SessionEnd end;
  end.ticks = ticks;
  end.duration_s = ticks * 1e-3;
  end.has_score = true;
  end.total = 72.5;
  end.breakdown_json = "{}";
  end.quality_json = "{}";
  end.run_json = "{\"ticks\": " + std::to_string(ticks) + "}";
  end.events = {{"contact", 0.5, 0.1, 1.25, "tooth"}, {"overforce", 1.0, 0.0, 2.5, "it's \"quoted\""}};
  s = db.FinishSession(id, end);
  EXPECT_TRUE(s.ok()) << s.message();
  if (samples != nullptr) *samples = all;
  return id;
}

bool SameSamples(const std::vector<haptics::ServoSample>& a, const std::vector<haptics::ServoSample>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (EncodeChunk(&a[i], 1) != EncodeChunk(&b[i], 1)) return false;  // every recorded field, bit for bit
  }
  return true;
}

// A cluster made by scripts/pg-cluster (the shared fixture's, or a private one).
struct Cluster {
  std::string dir;
  std::string url;  // superuser, database "postgres"
  bool own = false;
  int Run(const std::string& cmd) const {
    return std::system((std::string(PLIANT_PG_CLUSTER) + " " + cmd + " " + dir + " >/dev/null").c_str());
  }
  ~Cluster() {
    if (own) Run("stop");
  }
};

// A TCP relay between the station and the server, whose connections can be cut: the network
// between a station and the server, as a test can break it (every relayed connection is reset).
class Relay {
 public:
  explicit Relay(int server_port) : server_port_(server_port) {
    listen_ = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = 0;
    bind(listen_, reinterpret_cast<sockaddr*>(&a), sizeof(a));
    listen(listen_, 16);
    socklen_t len = sizeof(a);
    getsockname(listen_, reinterpret_cast<sockaddr*>(&a), &len);
    port_ = ntohs(a.sin_port);
    accept_thread_ = std::thread([this] { AcceptLoop(); });
  }
  ~Relay() {
    stop_ = true;
    shutdown(listen_, SHUT_RDWR);
    close(listen_);
    Cut();
    accept_thread_.join();
    for (std::thread& t : pumps_) t.join();
  }
  int port() const { return port_; }
  /// Resets every relayed connection (the relay keeps accepting new ones: the network is back).
  void Cut() {
    std::lock_guard<std::mutex> lock(mutex_);
    for (int fd : fds_) shutdown(fd, SHUT_RDWR);
  }

 private:
  void AcceptLoop() {
    while (!stop_) {
      const int client = accept(listen_, nullptr, nullptr);
      if (client < 0) return;
      const int upstream = socket(AF_INET, SOCK_STREAM, 0);
      sockaddr_in a{};
      a.sin_family = AF_INET;
      a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
      a.sin_port = htons(static_cast<std::uint16_t>(server_port_));
      if (connect(upstream, reinterpret_cast<sockaddr*>(&a), sizeof(a)) != 0) {
        close(client);
        close(upstream);
        continue;
      }
      std::lock_guard<std::mutex> lock(mutex_);
      fds_.push_back(client);
      fds_.push_back(upstream);
      pumps_.emplace_back([client, upstream] {
        char buffer[65536];
        pollfd p[2] = {{client, POLLIN, 0}, {upstream, POLLIN, 0}};
        for (;;) {
          if (poll(p, 2, 200) < 0) break;
          bool done = false;
          for (int k = 0; k < 2 && !done; ++k) {
            if ((p[k].revents & (POLLIN | POLLHUP | POLLERR)) == 0) continue;
            const ssize_t n = read(p[k].fd, buffer, sizeof(buffer));
            if (n <= 0) done = true;
            for (ssize_t off = 0; !done && off < n;) {
              const ssize_t w = write(p[1 - k].fd, buffer + off, static_cast<std::size_t>(n - off));
              if (w <= 0) done = true;
              else off += w;
            }
          }
          if (done) break;
        }
        close(client);
        close(upstream);
      });
    }
  }
  int server_port_ = 0, port_ = 0, listen_ = -1;
  std::atomic<bool> stop_{false};
  std::mutex mutex_;
  std::vector<int> fds_;
  std::vector<std::thread> pumps_;
  std::thread accept_thread_;
};

class ClassroomTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const char* dir = std::getenv("PLIANT_TEST_PG_DIR");
    if (dir == nullptr || !fs::exists(fs::path(dir) / "url"))
      GTEST_SKIP() << "no classroom server: run through ctest, whose fixture classroom_server starts one "
                      "(or set PLIANT_TEST_PG_DIR to a scripts/pg-cluster directory)";
    cluster_.dir = dir;
    cluster_.url = ReadLine(fs::path(dir) / "url");
    Prepare(cluster_);
  }
  // A database and logins of this test's own in `c`.
  void Prepare(const Cluster& c) {
    tag_ = RandomHex(8);
    dbname_ = "pliant_t_" + tag_;
    const std::string error = test::CreateDatabase(c.url, dbname_);
    ASSERT_TRUE(error.empty()) << error;
    owner_.url = test::WithDatabase(c.url, dbname_);
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() / ("pliant_classroom_" + std::to_string(getpid()) + "_" + info->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    if (!dir_.empty()) fs::remove_all(dir_);
  }
  std::unique_ptr<ClassroomServer> Connect(const ServerAddress& a) {
    std::unique_ptr<ClassroomServer> s;
    const core::Status st = ClassroomServer::Connect(a, &s);
    EXPECT_TRUE(st.ok()) << st.message();
    return s;
  }
  std::unique_ptr<ClassroomServer> InitAsOwner() {
    auto s = Connect(owner_);
    if (!s) return s;
    int from = -1, to = 0;
    const core::Status st = s->Init(&from, &to);
    EXPECT_TRUE(st.ok()) << st.message();
    return s;
  }
  // An account of this test (its login prefixed with the test's tag) and its address.
  ServerAddress Account(ClassroomServer& admin, const std::string& name, AccountKind kind,
                        const std::string& trainee = "", const std::string& cohort = "") {
    ServerAddress a = owner_;
    a.user = tag_ + "_" + name;
    a.password = "pw-" + name + "-123";
    const core::Status s = admin.AddAccount(a.user, kind, a.password, trainee, cohort);
    EXPECT_TRUE(s.ok()) << s.message();
    // The URL's own user and password are the superuser's: the account's override them.
    return a;
  }
  std::unique_ptr<Database> Station(const std::string& name) {
    std::unique_ptr<Database> db;
    const core::Status s = Database::Open((dir_ / (name + ".db")).string(), true, &db);
    EXPECT_TRUE(s.ok()) << s.message();
    return db;
  }
  std::string Count(PGconn* c, const std::string& table, const std::string& where = "true") {
    return Query(c, "SELECT count(*) FROM " + table + " WHERE " + where);
  }

  Cluster cluster_;
  std::string tag_, dbname_;
  ServerAddress owner_;
  fs::path dir_;
};

TEST_F(ClassroomTest, InitCreatesTheSchemaOnceAndStatusReportsIt) {
  auto a = Connect(owner_);
  ASSERT_TRUE(a);
  ServerStatus st;
  ASSERT_TRUE(a->Status(&st).ok());
  EXPECT_EQ(st.schema_version, 0);  // a bare database
  EXPECT_EQ(st.kind, "owner");
  // Two inits at once (two stations set up together) migrate once, under the advisory lock.
  auto b = Connect(owner_);
  ASSERT_TRUE(b);
  core::Status sa, sb;
  int from_a = -1, from_b = -1, to_a = 0, to_b = 0;
  std::thread ta([&] { sa = a->Init(&from_a, &to_a); });
  std::thread tb([&] { sb = b->Init(&from_b, &to_b); });
  ta.join();
  tb.join();
  ASSERT_TRUE(sa.ok()) << sa.message();
  ASSERT_TRUE(sb.ok()) << sb.message();
  EXPECT_EQ(to_a, kServerSchemaVersion);
  EXPECT_EQ(to_b, kServerSchemaVersion);
  EXPECT_EQ(std::min(from_a, from_b), 0);
  EXPECT_EQ(std::max(from_a, from_b), kServerSchemaVersion);  // the second found it done
  ASSERT_TRUE(a->Status(&st).ok());
  EXPECT_EQ(st.schema_version, kServerSchemaVersion);
  EXPECT_EQ(st.server_version.rfind("15", 0), 0u) << st.server_version;
  EXPECT_EQ(std::count(st.server_id.begin(), st.server_id.end(), '-'), 4) << st.server_id;
  EXPECT_EQ(st.sessions, 0);
  EXPECT_EQ(Query(a->handle(), "SELECT value FROM pliant_meta WHERE key = 'schema_version'"),
            std::to_string(kServerSchemaVersion));
}

TEST_F(ClassroomTest, TlsIsUsedWhenTheUrlRequiresIt) {
  InitAsOwner();
  ServerAddress tls = owner_;
  tls.url += "?sslmode=require";
  auto s = Connect(tls);
  ASSERT_TRUE(s);
  ServerStatus st;
  ASSERT_TRUE(s->Status(&st).ok());
  EXPECT_TRUE(st.tls);
  ServerAddress plain = owner_;
  plain.url += "?sslmode=disable";
  auto p = Connect(plain);
  ASSERT_TRUE(p);
  ASSERT_TRUE(p->Status(&st).ok());
  EXPECT_FALSE(st.tls);
}

TEST_F(ClassroomTest, APushIsIdempotentAndTheServerCopyIsBitForBit) {
  auto admin = InitAsOwner();
  ASSERT_TRUE(admin);
  const ServerAddress station_account = Account(*admin, "station1", AccountKind::kStation);
  auto db = Station("s1");
  std::vector<haptics::ServoSample> samples;
  const std::int64_t id = AddSession(*db, "Ada", "2027a", 1234, &samples);
  auto station = Connect(station_account);
  ASSERT_TRUE(station);
  SyncReport report;
  std::vector<PushProgress> progress;
  core::Status s = station->Sync(*db, [&](const PushProgress& p) { progress.push_back(p); }, &report);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(report.sessions_pushed, 1);
  EXPECT_EQ(report.chunks_sent, 13);
  EXPECT_EQ(report.scenarios_pushed, 1);
  ASSERT_FALSE(progress.empty());
  EXPECT_EQ(progress.back().chunks_done, 13);
  EXPECT_EQ(progress.back().chunks_total, 13);
  SessionRow local;
  ASSERT_TRUE(db->GetSession(id, &local).ok());
  PGconn* su = admin->handle();
  EXPECT_EQ(Count(su, "sessions", "complete"), "1");
  EXPECT_EQ(Count(su, "chunks"), "13");
  EXPECT_EQ(Count(su, "events"), "2");
  EXPECT_EQ(Query(su, "SELECT uuid FROM sessions"), local.uuid);
  EXPECT_EQ(Query(su, "SELECT sum(ticks) FROM chunks"), "1234");
  // The server's checksum of its copy is the station's.
  std::vector<ChunkRow> chunks;
  ASSERT_TRUE(db->ReadChunks(id, &chunks).ok());
  EXPECT_EQ(Query(su, "SELECT encode(sha256(string_agg(data, ''::bytea ORDER BY chunk)), 'hex') FROM chunks"),
            RecordingSha256(chunks));
  // Again: nothing new (the station remembers), and a forced push of the same session finds it there.
  ASSERT_TRUE(station->Sync(*db, nullptr, &report).ok());
  EXPECT_EQ(report.sessions_pushed + report.sessions_already_there, 0);
  PushResult r;
  ASSERT_TRUE(station->PushSession(*db, id, nullptr, &r).ok());
  EXPECT_TRUE(r.already_there);
  EXPECT_EQ(r.chunks_sent, 0);
  EXPECT_EQ(Count(su, "sessions"), "1");
  EXPECT_EQ(Count(su, "chunks"), "13");
  // What the server returns replays bit for bit: every recorded field of every tick.
  std::vector<haptics::ServoSample> back;
  s = admin->ReadRecording(local.uuid, &back);
  ASSERT_TRUE(s.ok()) << s.message();
  std::vector<haptics::ServoSample> local_samples;
  ASSERT_TRUE(db->ReadRecording(id, &local_samples).ok());
  EXPECT_TRUE(SameSamples(back, local_samples));
  EXPECT_TRUE(SameSamples(back, samples));
  SessionRow remote;
  ScenarioRow scenario;
  ASSERT_TRUE(admin->GetSession(local.uuid.substr(0, 8), &remote, &scenario).ok());
  EXPECT_EQ(remote.trainee, "Ada");
  EXPECT_EQ(remote.started, local.started);
  EXPECT_DOUBLE_EQ(remote.total, 72.5);
  EXPECT_EQ(remote.settings_json, local.settings_json);
  EXPECT_EQ(scenario.content, "{\"scene\": \"@scenes/cavity_molar\"}");
  std::vector<EventRow> events;
  ASSERT_TRUE(admin->ListEvents(local.uuid, &events).ok());
  ASSERT_EQ(events.size(), 2u);
  EXPECT_EQ(events[1].detail, "it's \"quoted\"");
}

TEST_F(ClassroomTest, AStationKilledMidPushResumesWhereItStopped) {
  auto admin = InitAsOwner();
  ASSERT_TRUE(admin);
  const ServerAddress station_account = Account(*admin, "station1", AccountKind::kStation);
  const fs::path path = dir_ / "s1.db";
  std::int64_t id = 0;
  {
    auto db = Station("s1");
    id = AddSession(*db, "Ada", "", 16000);  // 160 chunks: four transactions of 50, 50, 50, 10
  }
  // A child process pushes and is killed with SIGKILL (kill -9) after its second chunk transaction.
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    std::unique_ptr<Database> db;
    if (!Database::Open(path.string(), false, &db).ok()) _exit(3);
    std::unique_ptr<ClassroomServer> server;
    if (!ClassroomServer::Connect(station_account, &server).ok()) _exit(4);
    PushResult r;
    server->PushSession(*db, id, [](const PushProgress& p) { if (p.chunks_done >= 100) raise(SIGKILL); }, &r);
    _exit(5);
  }
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << status;
  PGconn* su = admin->handle();
  EXPECT_EQ(Count(su, "chunks"), "100");
  EXPECT_EQ(Count(su, "sessions", "NOT complete"), "1");  // readers do not see it yet
  auto db = Station("s1");
  std::vector<std::int64_t> unpushed;
  ASSERT_TRUE(db->ListUnpushed(Query(su, "SELECT value FROM pliant_meta WHERE key = 'server_id'"), &unpushed).ok());
  EXPECT_EQ(unpushed, std::vector<std::int64_t>{id});
  auto station = Connect(station_account);
  ASSERT_TRUE(station);
  PushResult r;
  const core::Status s = station->PushSession(*db, id, nullptr, &r);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_FALSE(r.already_there);
  EXPECT_EQ(r.chunks_sent, 60);  // only what the killed push had not committed
  EXPECT_EQ(Count(su, "sessions", "complete"), "1");
  EXPECT_EQ(Count(su, "chunks"), "160");
  std::vector<ChunkRow> chunks;
  ASSERT_TRUE(db->ReadChunks(id, &chunks).ok());
  EXPECT_EQ(Query(su, "SELECT recording_sha256 FROM sessions"), RecordingSha256(chunks));
}

TEST_F(ClassroomTest, TheSameSessionFromTwoStationsAtOnceIsStoredOnce) {
  auto admin = InitAsOwner();
  ASSERT_TRUE(admin);
  const ServerAddress a1 = Account(*admin, "station1", AccountKind::kStation);
  const ServerAddress a2 = Account(*admin, "station2", AccountKind::kStation);
  std::int64_t id = 0;
  {
    auto db = Station("s1");
    id = AddSession(*db, "Ada", "", 8000);
  }
  fs::copy_file(dir_ / "s1.db", dir_ / "s2.db");  // the same file on two stations (a copied disk)
  core::Status r1, r2;
  SyncReport rep1, rep2;
  std::thread t1([&] {
    auto db = Station("s1");
    std::unique_ptr<ClassroomServer> s;
    r1 = ClassroomServer::Connect(a1, &s);
    if (r1.ok()) r1 = s->Sync(*db, nullptr, &rep1);
  });
  std::thread t2([&] {
    auto db = Station("s2");
    std::unique_ptr<ClassroomServer> s;
    r2 = ClassroomServer::Connect(a2, &s);
    if (r2.ok()) r2 = s->Sync(*db, nullptr, &rep2);
  });
  t1.join();
  t2.join();
  ASSERT_TRUE(r1.ok()) << r1.message();
  ASSERT_TRUE(r2.ok()) << r2.message();
  // One of them stored it; the other found it there, or found it being pushed and left it.
  EXPECT_EQ(rep1.sessions_pushed + rep2.sessions_pushed, 1) << rep1.sessions_pushed << " " << rep2.sessions_pushed;
  for (const SyncReport* rep : {&rep1, &rep2})
    for (const std::string& e : rep->errors) EXPECT_NE(e.find("being pushed by"), std::string::npos) << e;
  // A second round: the station that left it now finds it complete with its own checksum.
  for (const auto& [name, address] : {std::pair{"s1", a1}, std::pair{"s2", a2}}) {
    auto db = Station(name);
    auto s = Connect(address);
    SyncReport rep;
    ASSERT_TRUE(s->Sync(*db, nullptr, &rep).ok());
    EXPECT_EQ(rep.sessions_failed, 0);
    std::vector<std::int64_t> unpushed;
    std::string server_id;
    ASSERT_TRUE(s->ServerId(&server_id).ok());
    ASSERT_TRUE(db->ListUnpushed(server_id, &unpushed).ok());
    EXPECT_TRUE(unpushed.empty()) << name;
  }
  PGconn* su = admin->handle();
  EXPECT_EQ(Count(su, "sessions"), "1");
  EXPECT_EQ(Count(su, "sessions", "complete"), "1");
  EXPECT_EQ(Count(su, "chunks"), "80");
  EXPECT_EQ(Count(su, "events"), "2");
  // And it is the station's session, under its own UUID.
  auto db = Station("s1");
  SessionRow local;
  ASSERT_TRUE(db->GetSession(id, &local).ok());
  EXPECT_EQ(Query(su, "SELECT uuid FROM sessions"), local.uuid);
}

TEST_F(ClassroomTest, AServerCrashMidPushLosesNothingAndThePushResumes) {
  // A private cluster: this test SIGKILLs its postmaster mid-push and starts it again.
  Cluster own;
  own.dir = (fs::temp_directory_path() / ("pliant_pg_crash_" + std::to_string(getpid()))).string();
  own.own = true;
  ASSERT_EQ(own.Run("start"), 0);
  own.url = ReadLine(fs::path(own.dir) / "url");
  Prepare(own);
  auto admin = InitAsOwner();
  ASSERT_TRUE(admin);
  const ServerAddress station_account = Account(*admin, "station1", AccountKind::kStation);
  admin.reset();
  auto db = Station("s1");
  const std::int64_t id = AddSession(*db, "Ada", "", 16000);
  AddSession(*db, "Bea", "", 500);
  auto station = Connect(station_account);
  ASSERT_TRUE(station);
  bool crashed = false;
  SyncReport report;
  core::Status s = station->Sync(*db, [&](const PushProgress& p) {
    if (!crashed && p.chunks_done >= 50) {
      crashed = true;
      own.Run("kill");  // the server dies between two chunk transactions
    }
  }, &report);
  EXPECT_FALSE(s.ok());  // the connection is gone: the sync stops with an error, not a hang
  EXPECT_NE(s.message().find("server "), std::string::npos) << s.message();
  ASSERT_EQ(own.Run("restart"), 0);
  // Nothing is marked pushed that is not complete on the server.
  std::vector<std::int64_t> unpushed;
  station = Connect(station_account);
  ASSERT_TRUE(station);
  std::string server_id;
  ASSERT_TRUE(station->ServerId(&server_id).ok());
  ASSERT_TRUE(db->ListUnpushed(server_id, &unpushed).ok());
  EXPECT_EQ(unpushed.size(), 2u);
  s = station->Sync(*db, nullptr, &report);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(report.sessions_pushed, 2);
  EXPECT_EQ(report.chunks_sent, 110 + 5);  // the crash kept the first 50 chunks
  auto check = Connect(owner_);
  ASSERT_TRUE(check);
  EXPECT_EQ(Count(check->handle(), "sessions", "complete"), "2");
  EXPECT_EQ(Count(check->handle(), "chunks"), "165");
  std::vector<ChunkRow> chunks;
  ASSERT_TRUE(db->ReadChunks(id, &chunks).ok());
  SessionRow row;
  ASSERT_TRUE(db->GetSession(id, &row).ok());
  EXPECT_EQ(Query(check->handle(), "SELECT recording_sha256 FROM sessions WHERE uuid = '" + row.uuid + "'"),
            RecordingSha256(chunks));
}

TEST_F(ClassroomTest, ANetworkCutMidPushEndsTheSyncAndTheNextSyncResumes) {
  auto admin = InitAsOwner();
  ASSERT_TRUE(admin);
  ServerAddress station_account = Account(*admin, "station1", AccountKind::kStation);
  // The station reaches the server through a relay that the test cuts mid-push.
  Relay relay(std::stoi(ReadLine(fs::path(cluster_.dir) / "port")));
  station_account.url = "postgresql://127.0.0.1:" + std::to_string(relay.port()) + "/" + dbname_;
  auto db = Station("s1");
  const std::int64_t id = AddSession(*db, "Ada", "", 12000);
  auto station = Connect(station_account);
  ASSERT_TRUE(station);
  bool cut = false;
  SyncReport report;
  const auto t0 = std::chrono::steady_clock::now();
  core::Status s = station->Sync(*db, [&](const PushProgress& p) {
    if (!cut && p.chunks_done >= 50) {
      cut = true;
      relay.Cut();
    }
  }, &report);
  EXPECT_FALSE(s.ok());
  EXPECT_TRUE(cut);
  EXPECT_FALSE(station->connected());
  // Ended by the cut, not by a timeout (a hang guard, not a speed assertion).
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 60.0);
  std::string server_id;
  ASSERT_TRUE(admin->ServerId(&server_id).ok());
  std::vector<std::int64_t> unpushed;
  ASSERT_TRUE(db->ListUnpushed(server_id, &unpushed).ok());
  EXPECT_EQ(unpushed, std::vector<std::int64_t>{id});
  EXPECT_EQ(Count(admin->handle(), "chunks"), "50");
  // The network is back: the next sync sends the other 70 chunks.
  station = Connect(station_account);
  ASSERT_TRUE(station);
  s = station->Sync(*db, nullptr, &report);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(report.sessions_pushed, 1);
  EXPECT_EQ(report.chunks_sent, 70);
  EXPECT_EQ(Count(admin->handle(), "sessions", "complete"), "1");
  EXPECT_EQ(Count(admin->handle(), "chunks"), "120");
}

TEST_F(ClassroomTest, AnUnreachableServerIsAClearErrorAndNothingIsMarkedPushed) {
  ServerAddress nowhere;
  nowhere.url = "postgresql://127.0.0.1:1/pliant";  // nothing listens on port 1
  nowhere.connect_timeout_s = 2;
  std::unique_ptr<ClassroomServer> s;
  ConnectFailure failure = ConnectFailure::kNone;
  const core::Status st = ClassroomServer::Connect(nowhere, &s, &failure);
  EXPECT_FALSE(st.ok());
  EXPECT_EQ(failure, ConnectFailure::kUnreachable) << st.message();
  EXPECT_NE(st.message().find("server 127.0.0.1:1/pliant: cannot connect"), std::string::npos) << st.message();
  ServerAddress bad;
  bad.url = "postgresql://[nonsense";
  EXPECT_FALSE(ClassroomServer::Connect(bad, &s).ok());
}

TEST_F(ClassroomTest, TheServerEnforcesWhoReadsWhat) {
  auto admin = InitAsOwner();
  ASSERT_TRUE(admin);
  const ServerAddress station_account = Account(*admin, "station1", AccountKind::kStation);
  // A name with quotes and SQL in it, and a login with quotes in it, round-trip as text.
  const std::string evil = "Robert'); DROP TABLE sessions; --";
  const ServerAddress ada = Account(*admin, "ada", AccountKind::kTrainee, "Ada", "2027a");
  const ServerAddress bob = Account(*admin, "o'brien\"x", AccountKind::kTrainee, evil, "2027b");
  const ServerAddress ines = Account(*admin, "ines", AccountKind::kInstructor);
  ASSERT_TRUE(admin->AssignCohort(ines.user, "2027a").ok());
  auto db = Station("s1");
  AddSession(*db, "Ada", "2027a", 300);
  AddSession(*db, "Ada", "2027a", 200);
  AddSession(*db, evil, "2027b", 400);
  auto station = Connect(station_account);
  ASSERT_TRUE(station);
  SyncReport report;
  ASSERT_TRUE(station->Sync(*db, nullptr, &report).ok());
  ASSERT_EQ(report.sessions_pushed, 3);
  PGconn* su = admin->handle();
  EXPECT_EQ(Query(su, "SELECT count(*) FROM sessions WHERE trainee = 'Robert''); DROP TABLE sessions; --'"), "1");

  // Hand-written SQL on each account's own connection: the server's rules, not Pliant's client.
  auto raw = [&](const ServerAddress& a) {
    std::unique_ptr<ClassroomServer> c;
    const core::Status s = ClassroomServer::Connect(a, &c);
    EXPECT_TRUE(s.ok()) << s.message();
    return c;
  };
  auto as_ada = raw(ada);
  auto as_bob = raw(bob);
  auto as_ines = raw(ines);
  ASSERT_TRUE(as_ada && as_bob && as_ines);
  EXPECT_EQ(Count(as_ada->handle(), "sessions"), "2");
  EXPECT_EQ(Count(as_ada->handle(), "sessions", "trainee <> 'Ada'"), "0");
  EXPECT_EQ(Count(as_ada->handle(), "chunks"), "5");    // 3 + 2 chunks of her own
  EXPECT_EQ(Count(as_ada->handle(), "events"), "4");
  EXPECT_EQ(Count(as_ada->handle(), "trainees"), "1");
  EXPECT_EQ(Count(as_bob->handle(), "sessions"), "1");
  EXPECT_EQ(Query(as_bob->handle(), "SELECT trainee FROM sessions"), evil);
  EXPECT_EQ(Count(as_bob->handle(), "chunks"), "4");
  // The instructor sees the cohort assigned to her, not the other.
  EXPECT_EQ(Count(as_ines->handle(), "sessions"), "2");
  EXPECT_EQ(Count(as_ines->handle(), "sessions", "trainee = 'Ada'"), "2");
  std::vector<SessionRow> listed;
  ASSERT_TRUE(as_ines->ListSessions({}, "", &listed).ok());
  EXPECT_EQ(listed.size(), 2u);
  ASSERT_TRUE(as_ines->ListSessions({}, "2027b", &listed).ok());
  EXPECT_TRUE(listed.empty());
  // Writes a reader has no grant for are refused by the server.
  for (PGconn* c : {as_ada->handle(), as_ines->handle()}) {
    EXPECT_EQ(Query(c, "DELETE FROM sessions").rfind("ERROR: 42501", 0), 0u);
    EXPECT_EQ(Query(c, "UPDATE sessions SET total = 100").rfind("ERROR: 42501", 0), 0u);
    EXPECT_EQ(Query(c, "SELECT pliant_add_account('x', 'admin', 'SCRAM-SHA-256$x', '', '')").rfind("ERROR: 42501", 0), 0u);
  }
  EXPECT_EQ(Query(as_ada->handle(), "INSERT INTO scenarios(hash, name, content) VALUES ('x', 'x', '{}')").rfind("ERROR: 42501", 0), 0u);
  // An instructor authors scenarios (their name is kept as the author, by the server).
  EXPECT_EQ(Query(as_ines->handle(), "INSERT INTO scenarios(hash, name, content) VALUES ('i1', 'ines_probe', '{}')"), "OK");
  EXPECT_EQ(Query(su, "SELECT author FROM scenarios WHERE hash = 'i1'"), ines.user);
  // An administrator account manages accounts; what it adds follows the same rules.
  const ServerAddress root = Account(*admin, "root", AccountKind::kAdmin);
  auto as_root = raw(root);
  ASSERT_TRUE(as_root);
  ASSERT_TRUE(as_root->AddAccount(tag_ + "_cid", AccountKind::kTrainee, "cid-password", "Cid", "2027a").ok());
  ASSERT_TRUE(as_root->AssignCohort(ines.user, "2027b").ok());
  EXPECT_EQ(Count(as_ines->handle(), "sessions"), "3");  // now both cohorts
  EXPECT_EQ(Count(as_root->handle(), "sessions"), "3");
  // Accounts cannot be made by non-admins even through the client, and never with a clear password.
  EXPECT_FALSE(as_ines->AddAccount(tag_ + "_mallory", AccountKind::kAdmin, "password123", "", "").ok());
  EXPECT_NE(Query(su, "SELECT pliant_add_account('" + tag_ + "_clear', 'trainee', 'plain-password', 'X', '')").find(
                "SCRAM-SHA-256 verifier"),
            std::string::npos);
  EXPECT_EQ(Query(su, "SELECT rolpassword LIKE 'SCRAM-SHA-256$%' FROM pg_authid WHERE rolname = '" + tag_ + "_ada'"), "t");
  // A station sees only what it pushed; another station sees none of it.
  const ServerAddress other = Account(*admin, "station2", AccountKind::kStation);
  auto as_other = raw(other);
  EXPECT_EQ(Count(as_other->handle(), "sessions"), "0");
  EXPECT_EQ(Count(as_other->handle(), "chunks"), "0");
  EXPECT_EQ(Count(station->handle(), "sessions"), "3");
}

TEST_F(ClassroomTest, AWrongPasswordIsRefusedAndCounted) {
  auto admin = InitAsOwner();
  ASSERT_TRUE(admin);
  const ServerAddress station_account = Account(*admin, "station1", AccountKind::kStation);
  ServerAddress ada = Account(*admin, "ada", AccountKind::kTrainee, "Ada", "");
  ada.password = "not-her-password";
  std::unique_ptr<ClassroomServer> s;
  ConnectFailure failure = ConnectFailure::kNone;
  const core::Status st = ClassroomServer::Connect(ada, &s, &failure);
  EXPECT_FALSE(st.ok());
  EXPECT_EQ(failure, ConnectFailure::kBadPassword) << st.message();
  EXPECT_EQ(st.message().find("not-her-password"), std::string::npos) << "the password must not be in the message";
  auto station = Connect(station_account);
  ASSERT_TRUE(station);
  ASSERT_TRUE(station->CountFailedSignIn(ada.user).ok());
  ASSERT_TRUE(station->CountFailedSignIn(ada.user).ok());
  EXPECT_EQ(Query(admin->handle(), "SELECT failed_sign_ins FROM accounts WHERE login = '" + ada.user + "'"), "2");
  ServerStatus status;
  ASSERT_TRUE(admin->Status(&status).ok());
  EXPECT_EQ(status.failed_sign_ins, 2);
  // Short passwords are refused before anything reaches the server.
  EXPECT_FALSE(admin->AddAccount(tag_ + "_short", AccountKind::kTrainee, "1234567", "Short", "").ok());
}

TEST_F(ClassroomTest, AStationWhoseClockIsFarOffIsPlacedByServerTime) {
  auto admin = InitAsOwner();
  ASSERT_TRUE(admin);
  const ServerAddress station_account = Account(*admin, "station1", AccountKind::kStation);
  auto db = Station("s1");
  const std::int64_t id = AddSession(*db, "Ada", "", 100);
  // The station's clock reads three years ahead (a flat CMOS battery, a wrong NTP server): its
  // sessions' start times are in 2029-2030 by its own clock, and so is its clock when it pushes.
  constexpr double kAhead = 3 * 365.25 * 86400.0;
  ASSERT_EQ(sqlite3_exec(db->handle(),
                         "UPDATE sessions SET started = strftime('%Y-%m-%dT%H:%M:%fZ', 'now', '+1095.75 days')",
                         nullptr, nullptr, nullptr),
            SQLITE_OK);
  auto station = Connect(station_account);
  ASSERT_TRUE(station);
  station->set_clock_offset_s(kAhead);
  SyncReport report;
  ASSERT_TRUE(station->Sync(*db, nullptr, &report).ok());
  ASSERT_EQ(report.sessions_pushed, 1);
  PGconn* su = admin->handle();
  SessionRow local;
  ASSERT_TRUE(db->GetSession(id, &local).ok());
  // The station's own text is kept; the server's placement corrects it by the skew it measured.
  EXPECT_EQ(Query(su, "SELECT started FROM sessions"), local.started);
  const double skew = std::stod(Query(su, "SELECT clock_skew_s FROM stations"));
  EXPECT_NEAR(skew, -kAhead, 60.0);
  const double off = std::stod(Query(su, "SELECT abs(extract(epoch FROM started_server - now())) FROM sessions"));
  EXPECT_LT(off, 120.0) << "started_server should be close to the real time of the session";
}


TEST_F(ClassroomTest, AScenarioEditedOnOneStationReachesTheOthersByItsHash) {
  auto admin = InitAsOwner();
  ASSERT_TRUE(admin);
  const ServerAddress a1 = Account(*admin, "station1", AccountKind::kStation);
  const ServerAddress a2 = Account(*admin, "station2", AccountKind::kStation);
  auto s1 = Station("s1");
  auto s2 = Station("s2");
  auto scenario = [](const std::string& name, const std::string& hash, const std::string& content,
                     const std::string& scene = "{}") {
    ScenarioRow r;
    r.name = name;
    r.hash = hash;
    r.content = content;
    r.scene_content = scene;
    return r;
  };
  const std::string v1 = "{\"scene\": \"@scenes/cavity_molar\", \"title\": \"v1\"}";
  const std::string v2 = "{\"scene\": \"@scenes/cavity_molar\", \"title\": \"v2\"}";
  const std::string own_scene = "{\"objects\": [{\"mesh\": \"@anatomy/molar_cavity\"}]}";
  const std::string local_scene = "{\"objects\": [{\"mesh\": \"scenes/scan.pbk\"}]}";
  std::int64_t id = 0;
  auto c1 = Connect(a1);
  auto c2 = Connect(a2);
  ASSERT_TRUE(c1 && c2);
  SyncReport report;
  SyncOptions options;
  options.scenario_dir = (dir_ / "s2_scenarios").string();
  options.skip_names = {"cavity_exploration"};
  // Station 1 authors v1, station 2 syncs and gets the file.
  ASSERT_TRUE(s1->UpsertScenario(scenario("my_probe", "h1", v1), &id).ok());
  ASSERT_TRUE(c1->Sync(*s1, nullptr, &report).ok());
  ASSERT_TRUE(c2->Sync(*s2, nullptr, &report, options).ok());
  EXPECT_EQ(report.scenarios_pulled, 1);
  EXPECT_EQ(report.scenario_files_written, 1);
  const fs::path file = dir_ / "s2_scenarios" / "my_probe.json";
  EXPECT_EQ(ReadAll(file), v1);
  // Station 1 edits it (a new hash), plus a scenario on a scene of its own with procedural meshes,
  // one on a scanned mesh only it has, and a shipped name: station 2 replaces its v1 with v2.
  ASSERT_TRUE(s1->UpsertScenario(scenario("my_probe", "h2", v2), &id).ok());
  ASSERT_TRUE(s1->UpsertScenario(scenario("own_scene", "h3", "{\"scene\": \"scenes/own_scene.json\"}", own_scene), &id).ok());
  ASSERT_TRUE(s1->UpsertScenario(scenario("scanned", "h4", "{\"scene\": \"scenes/scanned.json\"}", local_scene), &id).ok());
  ASSERT_TRUE(s1->UpsertScenario(scenario("cavity_exploration", "h5", v1), &id).ok());
  ASSERT_TRUE(c1->Sync(*s1, nullptr, &report).ok());
  EXPECT_EQ(report.scenarios_pushed, 4);
  ASSERT_TRUE(c2->Sync(*s2, nullptr, &report, options).ok());
  EXPECT_EQ(report.scenarios_pulled, 4);
  EXPECT_EQ(report.scenario_files_written, 2);  // my_probe v2 and own_scene
  EXPECT_EQ(ReadAll(file), v2);
  EXPECT_EQ(ReadAll(dir_ / "s2_scenarios" / "scenes" / "own_scene.json"), own_scene);
  EXPECT_FALSE(fs::exists(dir_ / "s2_scenarios" / "scanned.json"));
  EXPECT_FALSE(fs::exists(dir_ / "s2_scenarios" / "cavity_exploration.json"));
  bool noted = false;
  for (const std::string& n : report.notes) noted = noted || n.find("scanned: not written") != std::string::npos;
  EXPECT_TRUE(noted) << ::testing::PrintToString(report.notes);
  // A local edit on station 2 (text the server has never seen) is kept, and said so.
  std::ofstream(file) << "{\"scene\": \"@scenes/cavity_molar\", \"title\": \"mine\"}";
  ASSERT_TRUE(c2->Sync(*s2, nullptr, &report, options).ok());
  EXPECT_EQ(report.scenario_files_written, 0);
  EXPECT_EQ(ReadAll(file), "{\"scene\": \"@scenes/cavity_molar\", \"title\": \"mine\"}");
  noted = false;
  for (const std::string& n : report.notes) noted = noted || n.find("kept") != std::string::npos;
  EXPECT_TRUE(noted) << ::testing::PrintToString(report.notes);
  // Both versions are in station 2's database by hash (a replay of a v1 session finds its text).
  std::vector<ScenarioRow> rows;
  ASSERT_TRUE(s2->ListScenarios(&rows).ok());
  EXPECT_EQ(rows.size(), 5u);
}


TEST_F(ClassroomTest, AVersion1ServerMigratesAndUsersSetTheirPasswords) {
  auto admin = InitAsOwner();
  ASSERT_TRUE(admin);
  // A server at schema v1 (as the first release made it): v2's function removed, the stamp back.
  ASSERT_EQ(Query(admin->handle(), "DROP FUNCTION pliant_set_password(text, text)"), "OK");
  ASSERT_EQ(Query(admin->handle(), "UPDATE pliant_meta SET value = '1' WHERE key = 'schema_version'"), "OK");
  ServerStatus st;
  ASSERT_TRUE(admin->Status(&st).ok());
  EXPECT_EQ(st.schema_version, 1);
  int from = -1, to = 0;
  ASSERT_TRUE(admin->Init(&from, &to).ok());
  EXPECT_EQ(from, 1);
  EXPECT_EQ(to, 2);
  const ServerAddress ada = Account(*admin, "ada", AccountKind::kTrainee, "Ada", "");
  const ServerAddress bea = Account(*admin, "bea", AccountKind::kTrainee, "Bea", "");
  // Ada sets her own password: the old one is refused afterwards, the new one signs in.
  auto as_ada = Connect(ada);
  ASSERT_TRUE(as_ada);
  ASSERT_TRUE(as_ada->SetPassword(ada.user, "ada-new-password").ok());
  std::unique_ptr<ClassroomServer> c;
  ConnectFailure failure = ConnectFailure::kNone;
  EXPECT_FALSE(ClassroomServer::Connect(ada, &c, &failure).ok());
  EXPECT_EQ(failure, ConnectFailure::kBadPassword);
  ServerAddress ada_new = ada;
  ada_new.password = "ada-new-password";
  EXPECT_TRUE(ClassroomServer::Connect(ada_new, &c).ok());
  EXPECT_EQ(Query(admin->handle(), "SELECT rolpassword LIKE 'SCRAM-SHA-256$%' FROM pg_authid WHERE rolname = '" + ada.user + "'"), "t");
  // Not Bea's: a trainee sets only their own; the owner (or an admin) sets anyone's.
  const core::Status other = as_ada->SetPassword(bea.user, "bea-new-password");
  EXPECT_FALSE(other.ok());
  EXPECT_NE(other.message().find("only an administrator"), std::string::npos) << other.message();
  EXPECT_FALSE(as_ada->SetPassword(ada.user, "short").ok());
  ASSERT_TRUE(admin->SetPassword(bea.user, "bea-reset-password").ok());
  ServerAddress bea_new = bea;
  bea_new.password = "bea-reset-password";
  EXPECT_TRUE(ClassroomServer::Connect(bea_new, &c).ok());
  // Never in clear, even by hand.
  EXPECT_NE(Query(as_ada->handle(), "SELECT pliant_set_password('" + ada.user + "', 'plain-text-pw')").find("SCRAM-SHA-256 verifier"),
            std::string::npos);
}

}  // namespace
}  // namespace pliant::curriculum
