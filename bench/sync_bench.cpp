// `pliant_bench sync` (sync_bench.h): a classroom of stations pushing to one PostgreSQL server.
//  1. A server: a private throw-away cluster (scripts/pg-cluster), or --server URL (a superuser's).
//  2. Per station: a SQLite file with --sessions sessions of --seconds s at 1 kHz. The recording is
//     the shipped cavity_molar scene's demo script run in virtual time, encoded as the recorder
//     does (compact chunks of 100 ticks), repeated to the session's length: real bytes per tick.
//  3. Every station (a thread with its own connection and file) pushes all its sessions at once,
//     after a common start; each session's push is timed.
//  4. Afterwards every session must be on the server once, complete, with the station's checksum.
// Reports sessions/s, MB/s, push latency p50/p99, the server's CPU (the postmaster and its reaped
// backends, from /proc: a local cluster only) and this process's CPU, and the same for a school on
// paper.
#include "sync_bench.h"

#include <libpq-fe.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "pliant/curriculum/classroom.h"
#include "pliant/curriculum/database.h"
#include "pliant/curriculum/recording.h"
#include "pliant/haptics/scene.h"
#include "pliant/haptics/scene_run.h"
#include "pliant/haptics/stylus_script.h"

namespace pliant::bench {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using curriculum::ClassroomServer;
using curriculum::Database;

double Seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t i = std::min(v.size() - 1, static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size())) - 1));
  return v[i];
}

std::string ReadLine(const fs::path& p) {
  std::ifstream in(p);
  std::string line;
  std::getline(in, line);
  return line;
}

// CPU seconds of a process and its reaped children (/proc/PID/stat fields 14-17).
double ProcessTreeCpuSeconds(long pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string line;
  if (!std::getline(in, line)) return -1.0;
  std::istringstream fields(line.substr(line.rfind(')') + 2));
  std::string f;
  double ticks = 0.0;
  for (int i = 3; i <= 17; ++i) {
    if (!(fields >> f)) return -1.0;
    if (i >= 14) ticks += std::atof(f.c_str());
  }
  return ticks / static_cast<double>(sysconf(_SC_CLK_TCK));
}

// The shipped cavity_molar demo, encoded as compact chunks: the bytes a real session records.
core::Status RealChunks(std::vector<std::vector<std::uint8_t>>* chunks, double* bytes_per_tick) {
  const std::string asset = PLIANT_SOURCE_ASSET_DIR;
  haptics::SceneSpec spec;
  haptics::StylusScript script;
  haptics::LoadedScene scene;
  core::Status s = haptics::ParseSceneFile(asset + "/scenes/cavity_molar.json", &spec);
  if (s.ok()) s = haptics::ParseStylusScriptFile(asset + "/scripts/cavity_molar.json", &script);
  if (s.ok()) s = haptics::LoadScene(spec, &scene);
  if (!s.ok()) return s;
  haptics::SceneRunOptions o = haptics::DefaultRunOptions(spec);
  std::vector<haptics::ServoSample> samples;
  o.consumer = [&](const haptics::ServoSample& x) { samples.push_back(x); };
  haptics::SceneRunResult r;
  if (s = haptics::RunScene(scene, script, o, &r); !s.ok()) return s;
  std::size_t bytes = 0;
  for (std::size_t first = 0; first + curriculum::kMaxChunkTicks <= samples.size(); first += curriculum::kMaxChunkTicks) {
    chunks->push_back(curriculum::EncodeChunkCompact(samples.data() + first, curriculum::kMaxChunkTicks));
    bytes += chunks->back().size();
  }
  if (chunks->empty()) return core::Status::Error("the demo script recorded less than one chunk");
  *bytes_per_tick = static_cast<double>(bytes) / static_cast<double>(chunks->size() * curriculum::kMaxChunkTicks);
  return core::Status::Ok();
}

struct Station {
  std::string login, password, db_path;
  std::vector<double> latencies_s;
  std::int64_t bytes = 0, chunks = 0;
  std::string error;
};

}  // namespace

int RunSyncBench(const SyncBenchOptions& options, std::ostream& out) {
  auto fail = [](const std::string& m) {
    std::cerr << "pliant_bench sync: " << m << "\n";
    return 1;
  };
  const int stations_n = options.stations > 0 ? options.stations : (options.quick ? 4 : 40);
  const int sessions_n = options.sessions > 0 ? options.sessions : (options.quick ? 1 : 3);
  const double seconds = options.seconds > 0 ? options.seconds : (options.quick ? 5.0 : 60.0);
  const std::string tag = "pliant_bench_" + std::to_string(getpid());
  const fs::path dir = fs::temp_directory_path() / tag;
  std::error_code ec;
  fs::remove_all(dir, ec);
  fs::create_directories(dir);
  struct Cleanup {
    fs::path dir;
    bool own_cluster = false;
    ~Cleanup() {
      if (own_cluster)
        std::system((std::string(PLIANT_PG_CLUSTER) + " stop " + (dir / "pg").string() + " >/dev/null 2>&1").c_str());
      std::error_code e;
      fs::remove_all(dir, e);
    }
  } cleanup{dir};

  // 1. The server.
  std::string su_url = options.server_url;
  long postmaster = -1;
  if (su_url.empty()) {
    if (std::system((std::string(PLIANT_PG_CLUSTER) + " start " + (dir / "pg").string() + " >/dev/null").c_str()) != 0)
      return fail("could not start a PostgreSQL cluster with " + std::string(PLIANT_PG_CLUSTER) +
                  " (install postgresql-15, or give --server URL)");
    cleanup.own_cluster = true;
    su_url = ReadLine(dir / "pg" / "url");
    postmaster = std::atol(ReadLine(dir / "pg" / "data" / "postmaster.pid").c_str());
  }
  {
    PGconn* c = PQconnectdb(su_url.c_str());
    if (PQstatus(c) != CONNECTION_OK) {
      const std::string m = PQerrorMessage(c);
      PQfinish(c);
      return fail("cannot connect to " + su_url.substr(0, su_url.find('@')) + "...: " + m);
    }
    PGresult* r = PQexec(c, ("CREATE DATABASE " + tag).c_str());
    const bool ok = PQresultStatus(r) == PGRES_COMMAND_OK;
    PQclear(r);
    PQfinish(c);
    if (!ok) return fail("cannot create the database " + tag);
  }
  curriculum::ServerAddress owner;
  owner.url = su_url.substr(0, su_url.rfind('/') + 1) + tag;
  std::unique_ptr<ClassroomServer> admin;
  if (core::Status s = ClassroomServer::Connect(owner, &admin); !s.ok()) return fail(s.message());
  int from = -1, to = 0;
  if (core::Status s = admin->Init(&from, &to); !s.ok()) return fail(s.message());

  // 2. Stations and their recorded sessions.
  std::vector<std::vector<std::uint8_t>> real;
  double real_bytes_per_tick = 0.0;
  if (core::Status s = RealChunks(&real, &real_bytes_per_tick); !s.ok()) return fail(s.message());
  const int chunks_per_session = static_cast<int>(std::ceil(seconds * 1000.0 / curriculum::kMaxChunkTicks));
  std::vector<Station> stations(static_cast<std::size_t>(stations_n));
  const auto prep0 = Clock::now();
  for (int i = 0; i < stations_n; ++i) {
    Station& st = stations[static_cast<std::size_t>(i)];
    st.login = "bench" + std::to_string(getpid()) + "_st" + std::to_string(i);
    st.password = "station-password-" + std::to_string(i);
    if (core::Status s = admin->AddAccount(st.login, curriculum::AccountKind::kStation, st.password, "", ""); !s.ok())
      return fail(s.message());
    st.db_path = (dir / ("station" + std::to_string(i) + ".db")).string();
    std::unique_ptr<Database> db;
    if (core::Status s = Database::Open(st.db_path, true, &db); !s.ok()) return fail(s.message());
    curriculum::TraineeRow t;
    if (core::Status s = db->FindOrAddTrainee("Trainee " + std::to_string(i), "bench", &t); !s.ok()) return fail(s.message());
    curriculum::ScenarioRow row;
    row.name = "cavity_exploration";
    row.hash = "bench0000000000";
    row.content = "{\"scene\": \"@scenes/cavity_molar\"}";
    curriculum::SessionStart start;
    start.trainee_id = t.id;
    if (core::Status s = db->UpsertScenario(row, &start.scenario_id); !s.ok()) return fail(s.message());
    for (int k = 0; k < sessions_n; ++k) {
      std::int64_t id = 0;
      if (core::Status s = db->BeginSession(start, &id); !s.ok()) return fail(s.message());
      for (int c = 0; c < chunks_per_session; ++c) {
        const auto& blob = real[static_cast<std::size_t>((c + i * 7 + k * 13) % static_cast<int>(real.size()))];
        if (core::Status s = db->AppendChunk(id, c, static_cast<std::int64_t>(c) * curriculum::kMaxChunkTicks,
                                             curriculum::kMaxChunkTicks, blob);
            !s.ok())
          return fail(s.message());
      }
      curriculum::SessionEnd end;
      end.ticks = static_cast<std::int64_t>(chunks_per_session) * curriculum::kMaxChunkTicks;
      end.duration_s = seconds;
      end.has_score = true;
      end.total = 80.0;
      end.breakdown_json = end.quality_json = "{}";
      end.events = {{"contact", 1.0, 0.5, 0.3, ""}};
      if (core::Status s = db->FinishSession(id, end); !s.ok()) return fail(s.message());
    }
  }
  const double prep_s = Seconds(Clock::now() - prep0);
  admin.reset();

  // 3. Every station pushes at once.
  const double server_cpu0 = postmaster > 0 ? ProcessTreeCpuSeconds(postmaster) : -1.0;
  rusage ru0{};
  getrusage(RUSAGE_SELF, &ru0);
  std::mutex mutex;
  std::condition_variable go;
  int ready = 0;
  bool started = false;
  std::vector<std::thread> threads;
  Clock::time_point t0;
  for (Station& st : stations) {
    threads.emplace_back([&, sp = &st] {
      std::unique_ptr<Database> db;
      std::unique_ptr<ClassroomServer> server;
      core::Status s = Database::Open(sp->db_path, false, &db);
      curriculum::ServerAddress a = owner;
      a.user = sp->login;
      a.password = sp->password;
      if (s.ok()) s = ClassroomServer::Connect(a, &server);
      std::vector<std::int64_t> ids;
      std::string server_id;
      if (s.ok()) s = server->ServerId(&server_id);
      if (s.ok()) s = db->ListUnpushed(server_id, &ids);
      {
        std::unique_lock<std::mutex> lock(mutex);
        ++ready;
        go.notify_all();
        go.wait(lock, [&] { return started; });
      }
      for (std::size_t k = 0; s.ok() && k < ids.size(); ++k) {
        curriculum::PushResult r;
        const auto p0 = Clock::now();
        s = server->PushSession(*db, ids[k], nullptr, &r);
        sp->latencies_s.push_back(Seconds(Clock::now() - p0));
        sp->bytes += r.bytes_sent;
        sp->chunks += r.chunks_sent;
      }
      if (!s.ok()) sp->error = s.message();
    });
  }
  {
    std::unique_lock<std::mutex> lock(mutex);
    go.wait(lock, [&] { return ready == stations_n; });
    started = true;
    t0 = Clock::now();
  }
  go.notify_all();
  for (std::thread& t : threads) t.join();
  const double wall_s = Seconds(Clock::now() - t0);
  rusage ru1{};
  getrusage(RUSAGE_SELF, &ru1);
  auto tv = [](const timeval& v) { return static_cast<double>(v.tv_sec) + 1e-6 * static_cast<double>(v.tv_usec); };
  const double client_cpu_s = tv(ru1.ru_utime) - tv(ru0.ru_utime) + tv(ru1.ru_stime) - tv(ru0.ru_stime);
  // The backends have exited; give the postmaster a moment to reap them (their CPU joins its cutime).
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const double server_cpu_s = postmaster > 0 ? ProcessTreeCpuSeconds(postmaster) - server_cpu0 : -1.0;

  // 4. Every session once, complete, with the station's checksum.
  std::unique_ptr<ClassroomServer> check;
  if (core::Status s = ClassroomServer::Connect(owner, &check); !s.ok()) return fail(s.message());
  PGresult* r = PQexec(check->handle(), "SELECT count(*), count(*) FILTER (WHERE complete), "
                                        "(SELECT count(*) FROM chunks) FROM sessions");
  const long sessions_on_server = std::atol(PQgetvalue(r, 0, 0));
  const long complete_on_server = std::atol(PQgetvalue(r, 0, 1));
  const long chunks_on_server = std::atol(PQgetvalue(r, 0, 2));
  PQclear(r);
  std::vector<double> latencies;
  std::int64_t bytes = 0, chunks = 0;
  std::vector<std::string> errors;
  for (const Station& st : stations) {
    latencies.insert(latencies.end(), st.latencies_s.begin(), st.latencies_s.end());
    bytes += st.bytes;
    chunks += st.chunks;
    if (!st.error.empty()) errors.push_back(st.login + ": " + st.error);
  }
  const long expected = static_cast<long>(stations_n) * sessions_n;
  const bool all_there = sessions_on_server == expected && complete_on_server == expected &&
                         chunks_on_server == expected * chunks_per_session && errors.empty();
  const double sessions_per_s = static_cast<double>(latencies.size()) / wall_s;
  const double mb_per_s = static_cast<double>(bytes) / 1e6 / wall_s;
  // On paper: a school of 40 stations recording 8 h a day, every tick pushed.
  const double school_stations = 40.0, hours = 8.0;
  const double school_mb_per_s = school_stations * 1000.0 * real_bytes_per_tick / 1e6;
  const double school_gb_per_day = school_mb_per_s * hours * 3600.0 / 1e3;
  const double headroom = mb_per_s / school_mb_per_s;
  const double cores = static_cast<double>(std::thread::hardware_concurrency());

  if (options.json) {
    nlohmann::json j = {
        {"stations", stations_n},
        {"sessions_per_station", sessions_n},
        {"session_s", seconds},
        {"chunks_per_session", chunks_per_session},
        {"bytes_per_tick", real_bytes_per_tick},
        {"prepare_s", prep_s},
        {"wall_s", wall_s},
        {"sessions_pushed", latencies.size()},
        {"sessions_per_s", sessions_per_s},
        {"mb_per_s", mb_per_s},
        {"bytes_sent", bytes},
        {"chunks_sent", chunks},
        {"push_latency_p50_s", Percentile(latencies, 0.5)},
        {"push_latency_p99_s", Percentile(latencies, 0.99)},
        {"push_latency_max_s", Percentile(latencies, 1.0)},
        {"server_cpu_s", server_cpu_s >= 0 ? nlohmann::json(server_cpu_s) : nlohmann::json()},
        {"server_cpu_share_of_machine", server_cpu_s >= 0 ? nlohmann::json(server_cpu_s / (wall_s * cores)) : nlohmann::json()},
        {"client_cpu_s", client_cpu_s},
        {"cores", cores},
        {"all_sessions_once_and_complete", all_there},
        {"errors", errors},
        {"school", {{"stations", school_stations}, {"hours_per_day", hours}, {"mb_per_s", school_mb_per_s},
                    {"gb_per_day", school_gb_per_day}, {"headroom", headroom}}}};
    out << j.dump(2) << "\n";
  } else {
    out << std::fixed << std::setprecision(2)
        << "sync: " << stations_n << " stations x " << sessions_n << " sessions of " << seconds << " s at 1 kHz ("
        << chunks_per_session << " chunks each, " << real_bytes_per_tick << " bytes/tick of the cavity_molar demo)\n"
        << "  prepared the stations' files in " << prep_s << " s\n"
        << "  pushed " << latencies.size() << " sessions in " << wall_s << " s: " << sessions_per_s << " sessions/s, "
        << mb_per_s << " MB/s (" << chunks << " chunks)\n"
        << "  push latency per session p50 " << Percentile(latencies, 0.5) << " s, p99 " << Percentile(latencies, 0.99)
        << " s, max " << Percentile(latencies, 1.0) << " s (all " << stations_n << " stations at once)\n";
    if (server_cpu_s >= 0)
      out << "  server CPU " << server_cpu_s << " s (" << 100.0 * server_cpu_s / (wall_s * cores) << " % of this "
          << cores << "-core machine over the push), this process " << client_cpu_s << " s\n";
    else
      out << "  server CPU: not measured (a remote --server); this process " << client_cpu_s << " s\n";
    out << "  on the server: " << sessions_on_server << " sessions (" << complete_on_server << " complete, expected "
        << expected << "), " << chunks_on_server << " chunks: " << (all_there ? "every session once" : "MISMATCH") << "\n"
        << "  a school of 40 stations x 8 h/day: " << school_mb_per_s << " MB/s while all train, " << school_gb_per_day
        << " GB/day; measured capacity " << headroom << "x that\n";
    for (const std::string& e : errors) out << "  error: " << e << "\n";
  }
  return all_there ? 0 : 1;
}

}  // namespace pliant::bench
