// `pliant_bench record` (record_bench.h): the recording path of the trainee database.
//  1. Sustained insert: a Recorder fed as fast as possible (median of 3 runs), and the raw
//     Database::AppendChunk rate of pre-encoded chunks without the thread, and the codec alone.
//  2. 1 kHz real time: one sample per millisecond (absolute deadlines); the recorder thread's CPU
//     share (CLOCK_THREAD_CPUTIME_ID / wall) and its longest chunk latency.
//  3. Servo jitter of the shipped cavity_molar scene in real time without and with a recorder
//     consuming every sample.
// Each case uses a fresh database in a temporary directory, removed at the end.

#include "record_bench.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "pliant/curriculum/database.h"
#include "pliant/curriculum/recording.h"
#include "pliant/haptics/scene.h"
#include "pliant/haptics/scene_run.h"
#include "pliant/haptics/stylus_script.h"

namespace pliant::bench {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using curriculum::Database;
using curriculum::Recorder;
using curriculum::RecorderStats;

constexpr double kInsertTargetTicksPerS = 100000.0;  // 100x real time at 1 kHz
constexpr double kCpuShareTarget = 0.02;             // 2 % of one core

double Seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

// A synthetic tick: every field varies, as in a real session (the codec's cost does not depend
// on values, SQLite's does not either: blobs are stored as they are).
haptics::ServoSample Synthetic(std::int64_t tick) {
  haptics::ServoSample s;
  const double t = static_cast<double>(tick) * 1e-3;
  s.tick = tick;
  s.time_s = t;
  s.pose.position_m = Eigen::Vector3d(0.01 * std::sin(t), 0.01 * std::cos(t), 0.001 * t);
  s.force_n = Eigen::Vector3d(0.1 * std::sin(3 * t), 0.0, 0.2);
  s.client_force_n = s.force_n;
  s.tip_position_m = s.pose.position_m + Eigen::Vector3d(0.0, 0.0, -0.02);
  s.contacts = static_cast<int>(tick % 3);
  s.contact[0].object = 0;
  s.contact[0].normal_force_n = static_cast<float>(0.2 + 0.01 * std::sin(t));
  s.tick_cost_ns = 20000 + tick % 1000;
  s.period_ns = 1000000;
  return s;
}

// A fresh database with one recording session, in its own directory.
struct BenchDb {
  std::string dir;
  std::string path;
  std::unique_ptr<Database> db;
  std::int64_t session = 0;

  core::Status Create(const std::string& name) {
    dir = (fs::temp_directory_path() / ("pliant_record_bench_" + std::to_string(getpid()) + "_" + name)).string();
    std::error_code ec;
    fs::remove_all(dir, ec);
    path = (fs::path(dir) / "bench.db").string();
    core::Status s = Database::Open(path, true, &db);
    if (!s.ok()) return s;
    return NewSession(&session);
  }
  core::Status NewSession(std::int64_t* id) {
    curriculum::TraineeRow t;
    core::Status s = db->FindOrAddTrainee("Bench", "", &t);
    if (!s.ok()) return s;
    curriculum::ScenarioRow row;
    row.name = "bench";
    row.hash = "bench";
    row.content = "{}";
    curriculum::SessionStart start;
    start.trainee_id = t.id;
    start.device = "simulated";
    s = db->UpsertScenario(row, &start.scenario_id);
    if (!s.ok()) return s;
    return db->BeginSession(start, id);
  }
  ~BenchDb() {
    db.reset();
    std::error_code ec;
    if (!dir.empty()) fs::remove_all(dir, ec);
  }
};

struct InsertRun {
  double ticks_per_s = 0.0;
  std::int64_t ticks = 0;
  double wall_s = 0.0;
  double thread_cpu_s = 0.0;
  std::int64_t chunks = 0;
};

// Pushes as fast as the queue accepts for `seconds`, then finishes; the committed rate counts the
// drain too (from Start to the end of Finish).
core::Status RecorderInsertRun(double seconds, int run, InsertRun* out) {
  BenchDb b;
  core::Status s = b.Create("insert" + std::to_string(run));
  if (!s.ok()) return s;
  std::unique_ptr<Recorder> rec;
  const auto t0 = Clock::now();
  s = Recorder::Start(b.path, b.session, &rec);
  if (!s.ok()) return s;
  std::int64_t tick = 0;
  const auto end = t0 + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
  haptics::ServoSample sample;
  while (Clock::now() < end) {
    for (int i = 0; i < 64; ++i) {
      sample = Synthetic(tick);
      if (rec->Push(sample)) ++tick;
      // Full: step aside (a spinning producer would take the core the recorder needs on a
      // 2-core machine); the rate measured is what the recorder commits.
      else std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
  }
  s = rec->Finish();
  const auto t1 = Clock::now();
  if (!s.ok()) return s;
  const RecorderStats st = rec->stats();
  out->ticks = st.ticks_written;
  out->wall_s = Seconds(t1 - t0);
  out->ticks_per_s = static_cast<double>(st.ticks_written) / out->wall_s;
  out->thread_cpu_s = st.thread_cpu_s;
  out->chunks = st.chunks_written;
  return core::Status::Ok();
}

// Database::AppendChunk of one pre-encoded full chunk, repeated for `seconds` (no thread, no codec).
core::Status RawAppendRun(double seconds, double* ticks_per_s, double* encode_ticks_per_s) {
  BenchDb b;
  core::Status s = b.Create("append");
  if (!s.ok()) return s;
  std::vector<haptics::ServoSample> samples;
  for (int i = 0; i < curriculum::kMaxChunkTicks; ++i) samples.push_back(Synthetic(i));
  // The codec alone.
  {
    const auto t0 = Clock::now();
    std::int64_t encoded = 0;
    std::size_t bytes = 0;
    while (Seconds(Clock::now() - t0) < seconds / 3) {
      bytes += curriculum::EncodeChunkCompact(samples.data(), curriculum::kMaxChunkTicks).size();  // what the recorder writes
      encoded += curriculum::kMaxChunkTicks;
    }
    *encode_ticks_per_s = static_cast<double>(encoded) / Seconds(Clock::now() - t0);
    if (bytes == 0) return core::Status::Error("record bench: empty chunks");
  }
  const std::vector<std::uint8_t> blob = curriculum::EncodeChunkCompact(samples.data(), curriculum::kMaxChunkTicks);
  const auto t0 = Clock::now();
  std::int64_t chunk = 0;
  while (Seconds(Clock::now() - t0) < seconds) {
    s = b.db->AppendChunk(b.session, chunk, chunk * curriculum::kMaxChunkTicks, curriculum::kMaxChunkTicks, blob);
    if (!s.ok()) return s;
    ++chunk;
  }
  *ticks_per_s = static_cast<double>(chunk * curriculum::kMaxChunkTicks) / Seconds(Clock::now() - t0);
  return core::Status::Ok();
}

struct CpuCase {
  double seconds = 0.0;
  double wall_s = 0.0;
  RecorderStats stats;
  double cpu_share = 0.0;
  double max_push_lateness_s = 0.0;  // how late the pushing thread woke (sleep accuracy)
};

// One sample per millisecond in real time (absolute deadlines) from a producer thread.
core::Status RealTimeRun(double seconds, CpuCase* c) {
  BenchDb b;
  core::Status s = b.Create("cpu");
  if (!s.ok()) return s;
  std::unique_ptr<Recorder> rec;
  const auto t0 = Clock::now();
  s = Recorder::Start(b.path, b.session, &rec);
  if (!s.ok()) return s;
  const std::int64_t ticks = static_cast<std::int64_t>(seconds * 1000.0);
  double lateness = 0.0;
  std::thread producer([&] {
    const auto start = Clock::now();
    for (std::int64_t i = 0; i < ticks; ++i) {
      const auto deadline = start + std::chrono::milliseconds(i);
      std::this_thread::sleep_until(deadline);
      lateness = std::max(lateness, Seconds(Clock::now() - deadline));
      rec->Push(Synthetic(i));
    }
  });
  producer.join();
  s = rec->Finish();
  const auto t1 = Clock::now();
  if (!s.ok()) return s;
  c->seconds = seconds;
  c->wall_s = Seconds(t1 - t0);
  c->stats = rec->stats();
  c->cpu_share = c->stats.thread_cpu_s / c->wall_s;
  c->max_push_lateness_s = lateness;
  return core::Status::Ok();
}

struct JitterRun {
  bool recording = false;
  std::int64_t ticks = 0;
  haptics::ServoTimingStats total;
  bool fifo = false;
  RecorderStats recorder;
  std::vector<std::string> warnings;
};

// The shipped cavity_molar scene in real time, with or without a recorder consuming every sample.
core::Status MeasureJitter(const haptics::LoadedScene& scene, const haptics::SceneSpec& spec,
                           const haptics::StylusScript& script, double seconds, bool recording, JitterRun* out) {
  haptics::SceneRunOptions o = haptics::DefaultRunOptions(spec);
  o.device = haptics::DeviceKind::kSimulated;
  o.realtime = true;
  o.max_ticks = static_cast<std::int64_t>(seconds * o.rate_hz);
  BenchDb b;
  std::unique_ptr<Recorder> rec;
  if (recording) {
    core::Status s = b.Create("jitter");
    if (!s.ok()) return s;
    s = Recorder::Start(b.path, b.session, &rec);
    if (!s.ok()) return s;
    Recorder* r = rec.get();
    o.consumer = [r](const haptics::ServoSample& sample) { r->Push(sample); };
  }
  haptics::SceneRunResult result;
  core::Status s = haptics::RunScene(scene, script, o, &result);
  if (rec) {
    const core::Status f = rec->Finish();
    if (s.ok()) s = f;
    out->recorder = rec->stats();
  }
  if (!s.ok()) return s;
  out->recording = recording;
  out->ticks = result.summary.ticks();
  out->total = result.stats.total;
  out->fifo = result.stats.fifo;
  out->warnings = result.warnings;
  return core::Status::Ok();
}

nlohmann::json JitterJson(const JitterRun& r) {
  nlohmann::json j = {{"ticks", r.ticks},
                      {"sched_fifo", r.fifo},
                      {"rate_hz", r.total.rate_hz},
                      {"period_jitter_p50_us", r.total.period_jitter_p50_s * 1e6},
                      {"period_jitter_p99_us", r.total.period_jitter_p99_s * 1e6},
                      {"period_jitter_max_us", r.total.period_jitter_max_s * 1e6},
                      {"tick_cost_p99_us", r.total.tick_cost_p99_s * 1e6},
                      {"overruns", r.total.overruns},
                      {"warnings", r.warnings}};
  if (r.recording) {
    j["recorder"] = {{"ticks_written", r.recorder.ticks_written}, {"samples_dropped", r.recorder.samples_dropped},
                     {"write_errors", r.recorder.write_errors}, {"thread_cpu_s", r.recorder.thread_cpu_s}};
  }
  return j;
}

}  // namespace

int RunRecordBench(bool json, bool quick, std::ostream& out) {
  const double insert_s = quick ? 0.3 : 3.0;
  const double cpu_s = quick ? 1.0 : 5.0;
  const double jitter_s = quick ? 0.5 : 3.0;
  auto fail = [](const core::Status& s) {
    std::cerr << "pliant_bench record: " << s.message() << "\n";
    return 1;
  };

  // 1. Sustained insert.
  std::vector<InsertRun> runs(3);
  std::vector<double> rates;
  for (int i = 0; i < 3; ++i) {
    const core::Status s = RecorderInsertRun(insert_s, i, &runs[static_cast<std::size_t>(i)]);
    if (!s.ok()) return fail(s);
    rates.push_back(runs[static_cast<std::size_t>(i)].ticks_per_s);
  }
  const double recorder_rate = Median(rates);
  double append_rate = 0.0, encode_rate = 0.0;
  if (const core::Status s = RawAppendRun(insert_s, &append_rate, &encode_rate); !s.ok()) return fail(s);

  // 2. 1 kHz real time.
  CpuCase cpu;
  if (const core::Status s = RealTimeRun(cpu_s, &cpu); !s.ok()) return fail(s);

  // 3. Servo jitter without and with recording (the shipped cavity_molar scene and its script).
  const std::string scene_path = std::string(PLIANT_SOURCE_ASSET_DIR) + "/scenes/cavity_molar.json";
  const std::string script_path = std::string(PLIANT_SOURCE_ASSET_DIR) + "/scripts/cavity_molar.json";
  haptics::SceneSpec spec;
  haptics::StylusScript script;
  haptics::LoadedScene scene;
  core::Status s = haptics::ParseSceneFile(scene_path, &spec);
  if (s.ok()) s = haptics::ParseStylusScriptFile(script_path, &script);
  if (s.ok()) s = haptics::LoadScene(spec, &scene);
  if (!s.ok()) return fail(s);
  JitterRun warmup, without, with;
  // A short discarded run first: the first real-time run pays page faults and cache misses.
  if (s = MeasureJitter(scene, spec, script, 0.2, false, &warmup); !s.ok()) return fail(s);
  if (s = MeasureJitter(scene, spec, script, jitter_s, false, &without); !s.ok()) return fail(s);
  if (s = MeasureJitter(scene, spec, script, jitter_s, true, &with); !s.ok()) return fail(s);

  if (json) {
    nlohmann::json runs_json = nlohmann::json::array();
    for (const InsertRun& r : runs)
      runs_json.push_back({{"ticks", r.ticks}, {"wall_s", r.wall_s}, {"ticks_per_s", r.ticks_per_s},
                           {"chunks", r.chunks}, {"thread_cpu_s", r.thread_cpu_s}});
    nlohmann::json j;
    j["insert"] = {{"seconds", insert_s},
                   {"recorder_ticks_per_s", recorder_rate},
                   {"runs", runs_json},
                   {"append_chunk_ticks_per_s", append_rate},
                   {"encode_ticks_per_s", encode_rate},
                   {"target_ticks_per_s", kInsertTargetTicksPerS},
                   {"met", recorder_rate >= kInsertTargetTicksPerS}};
    j["cpu"] = {{"seconds", cpu.seconds},
                {"wall_s", cpu.wall_s},
                {"ticks_written", cpu.stats.ticks_written},
                {"chunks", cpu.stats.chunks_written},
                {"samples_dropped", cpu.stats.samples_dropped},
                {"thread_cpu_s", cpu.stats.thread_cpu_s},
                {"cpu_share", cpu.cpu_share},
                {"max_chunk_latency_s", cpu.stats.max_chunk_latency_s},
                {"max_push_lateness_s", cpu.max_push_lateness_s},
                {"target_share", kCpuShareTarget},
                {"met", cpu.cpu_share <= kCpuShareTarget}};
    j["jitter"] = {{"scene", spec.name}, {"seconds", jitter_s}, {"without", JitterJson(without)},
                   {"with", JitterJson(with)}};
    out << j.dump(2) << "\n";
    return 0;
  }

  out << std::fixed;
  out << "Recording insert (fresh database per run, " << std::setprecision(1) << insert_s << " s each)\n";
  out << "  recorder thread, median of 3   " << std::setw(12) << std::setprecision(0) << recorder_rate
      << " ticks/s  (target >= " << kInsertTargetTicksPerS << ": " << (recorder_rate >= kInsertTargetTicksPerS ? "met" : "MISSED")
      << ")\n";
  out << "  Database::AppendChunk only     " << std::setw(12) << append_rate << " ticks/s\n";
  out << "  EncodeChunkCompact only        " << std::setw(12) << encode_rate << " ticks/s\n";
  out << "\n1 kHz real time for " << std::setprecision(1) << cpu_s << " s\n";
  out << "  recorder thread CPU            " << std::setw(12) << std::setprecision(3) << cpu.stats.thread_cpu_s << " s of "
      << cpu.wall_s << " s = " << std::setprecision(2) << 100.0 * cpu.cpu_share << " % of a core  (target <= "
      << 100.0 * kCpuShareTarget << " %: " << (cpu.cpu_share <= kCpuShareTarget ? "met" : "MISSED") << ")\n";
  out << "  ticks written / dropped        " << std::setw(12) << cpu.stats.ticks_written << " / "
      << cpu.stats.samples_dropped << ", " << cpu.stats.chunks_written << " chunks\n";
  out << "  max chunk latency              " << std::setw(12) << std::setprecision(1)
      << cpu.stats.max_chunk_latency_s * 1e3 << " ms\n";
  out << "\nServo jitter, scene " << spec.name << ", real time " << jitter_s << " s, simulated device\n";
  out << std::left << std::setw(12) << "recording" << std::right << std::setw(8) << "ticks" << std::setw(12)
      << "jit p50 us" << std::setw(12) << "jit p99 us" << std::setw(12) << "jit max us" << std::setw(13) << "cost p99 us"
      << std::setw(10) << "overruns" << std::setw(7) << "fifo" << "\n";
  for (const JitterRun* r : {&without, &with}) {
    out << std::left << std::setw(12) << (r->recording ? "with" : "without") << std::right << std::setw(8) << r->ticks
        << std::setprecision(1) << std::setw(12) << r->total.period_jitter_p50_s * 1e6 << std::setw(12)
        << r->total.period_jitter_p99_s * 1e6 << std::setw(12) << r->total.period_jitter_max_s * 1e6 << std::setw(13)
        << r->total.tick_cost_p99_s * 1e6 << std::setw(10) << r->total.overruns << std::setw(7)
        << (r->fifo ? "yes" : "no") << "\n";
  }
  if (with.recorder.samples_dropped > 0 || with.recorder.write_errors > 0)
    out << "  recorder: " << with.recorder.samples_dropped << " samples dropped, " << with.recorder.write_errors
        << " write errors\n";
  return 0;
}

}  // namespace pliant::bench
