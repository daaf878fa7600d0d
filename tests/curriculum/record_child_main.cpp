// pliant_record_child DB_PATH [SECONDS]: a process that records a synthetic 1 kHz session and is
// killed with SIGKILL by RecorderTest.KillNineLosesAtMostTheLastChunk. It opens (creating) the
// database, adds a trainee and a scenario, begins a session and prints "session ID", then pushes
// one sample per millisecond (absolute deadlines) into a Recorder and prints "pushed N" every 50 ms
// (N = samples pushed so far), flushing stdout each time. After SECONDS (default 60: a guard
// against a test that forgot it) it finishes the session normally.

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <thread>

#include "pliant/curriculum/database.h"

using namespace pliant;

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: pliant_record_child DB_PATH [SECONDS]\n");
    return 2;
  }
  const std::string path = argv[1];
  const double seconds = argc > 2 ? std::atof(argv[2]) : 60.0;
  std::unique_ptr<curriculum::Database> db;
  core::Status s = curriculum::Database::Open(path, true, &db);
  if (!s.ok()) {
    std::fprintf(stderr, "%s\n", s.message().c_str());
    return 1;
  }
  curriculum::TraineeRow trainee;
  curriculum::ScenarioRow scenario;
  scenario.name = "kill-nine";
  scenario.hash = "kill-nine-child";
  scenario.content = "{}";
  curriculum::SessionStart start;
  s = db->FindOrAddTrainee("Child Process", "", &trainee);
  if (s.ok()) s = db->UpsertScenario(scenario, &start.scenario_id);
  start.trainee_id = trainee.id;
  start.device = "simulated";
  start.realtime = true;
  std::int64_t session = 0;
  if (s.ok()) s = db->BeginSession(start, &session);
  std::unique_ptr<curriculum::Recorder> recorder;
  if (s.ok()) s = curriculum::Recorder::Start(path, session, &recorder);
  if (!s.ok()) {
    std::fprintf(stderr, "%s\n", s.message().c_str());
    return 1;
  }
  std::printf("session %lld\n", static_cast<long long>(session));
  std::fflush(stdout);

  // 1 kHz in real time with absolute deadlines (no drift from the loop's own cost).
  const auto t0 = std::chrono::steady_clock::now();
  const std::int64_t total = static_cast<std::int64_t>(seconds * 1000.0);
  std::int64_t pushed = 0;
  for (std::int64_t tick = 0; tick < total; ++tick) {
    std::this_thread::sleep_until(t0 + std::chrono::milliseconds(tick));
    haptics::ServoSample sample;
    sample.tick = tick;
    sample.time_s = static_cast<double>(tick) * 1e-3;
    sample.pose.position_m = Eigen::Vector3d(1e-3 * static_cast<double>(tick % 100), 0.0, 0.0);
    if (recorder->Push(sample)) ++pushed;
    if ((tick + 1) % 50 == 0) {
      std::printf("pushed %lld\n", static_cast<long long>(pushed));
      std::fflush(stdout);
    }
  }
  s = recorder->Finish();
  curriculum::SessionEnd end;
  end.status = curriculum::SessionStatus::kCompleted;
  end.ticks = pushed;
  end.duration_s = seconds;
  if (s.ok()) s = db->FinishSession(session, end);
  if (!s.ok()) {
    std::fprintf(stderr, "%s\n", s.message().c_str());
    return 1;
  }
  return 0;
}
