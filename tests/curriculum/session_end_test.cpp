// How a recorded session ends when it cannot run to its script's end (issue 14, item 11): an
// interrupt (the command line's SIGINT/SIGTERM) closes it at once as aborted, with exactly the
// ticks recorded, unscored, on a real SQLite file; the command-line side (signals, a full disk)
// is tests/app/session_commands_test.cpp.

#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "pliant/curriculum/database.h"
#include "pliant/curriculum/scenario.h"
#include "pliant/curriculum/session_run.h"
#include "pliant/haptics/scene.h"
#include "pliant/haptics/stylus_script.h"

namespace pliant::curriculum {
namespace {

namespace fs = std::filesystem;

TEST(SessionEnd, AnInterruptClosesTheSessionAsAbortedWithItsRecordedTicks) {
  haptics::AddSceneSearchPath(PLIANT_ANATOMY_DIR);
  const std::string name = "cavity_exploration";
  ScenarioSpec spec;
  ASSERT_TRUE(ParseScenarioFile(std::string(PLIANT_ASSET_DIR) + "/scenarios/" + name + ".json", &spec).ok());
  LoadedScenario scenario;
  ASSERT_TRUE(LoadScenario(spec, &scenario).ok());
  haptics::StylusScript script;
  ASSERT_TRUE(haptics::ParseStylusScriptFile(
                  std::string(PLIANT_ASSET_DIR) + "/scripts/" + name + "-good.json", &script)
                  .ok());
  const fs::path dir = fs::temp_directory_path() / ("pliant_session_end_" + std::to_string(getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);

  // The interrupt arrives at tick 700 (as a signal would, between two ticks).
  constexpr std::int64_t kInterruptTick = 700;
  std::atomic<bool> interrupt{false};
  SessionRunOptions options;
  options.run = haptics::DefaultRunOptions(scenario.spec.scene);
  options.run.realtime = false;
  options.db_path = (dir / "t.db").string();
  options.trainee = "Ada";
  options.interrupt = &interrupt;
  std::vector<Eigen::Vector3d> forces;
  options.observer = [&](const haptics::ServoSample& s, const Scorer&) {
    forces.push_back(s.force_n);
    if (s.tick == kInterruptTick) interrupt.store(true);
  };
  SessionRunResult result;
  const core::Status s = RunSession(scenario, script, options, &result);
  ASSERT_FALSE(s.ok());
  EXPECT_TRUE(result.interrupted);
  EXPECT_EQ(result.status, SessionStatus::kAborted);
  const std::int64_t ticks = result.run.summary.ticks();
  // Virtual time stops within the tick after the request.
  EXPECT_GE(ticks, kInterruptTick + 1);
  EXPECT_LE(ticks, kInterruptTick + 2);
  EXPECT_NE(s.message().find("interrupted after " + std::to_string(ticks) + " ticks; session 1 "
                             "closed as aborted with " + std::to_string(ticks) + " ticks recorded"),
            std::string::npos)
      << s.message();
  EXPECT_EQ(result.session_id, 1);

  // The row says so at once (no later open needed), and the recording is every tick, in order.
  std::unique_ptr<Database> db;
  ASSERT_TRUE(Database::Open(options.db_path, false, &db).ok());
  EXPECT_EQ(db->interrupted_on_open(), 0);
  SessionRow row;
  ASSERT_TRUE(db->GetSession(1, &row).ok());
  EXPECT_EQ(row.status, SessionStatus::kAborted);
  EXPECT_EQ(row.ticks, ticks);
  EXPECT_EQ(row.recorded_ticks, ticks);
  EXPECT_DOUBLE_EQ(row.duration_s, static_cast<double>(ticks) / options.run.rate_hz);
  EXPECT_FALSE(row.has_score);
  std::vector<haptics::ServoSample> recorded;
  ASSERT_TRUE(db->ReadRecording(1, &recorded).ok());
  ASSERT_EQ(static_cast<std::int64_t>(recorded.size()), ticks);
  ASSERT_EQ(forces.size(), recorded.size());
  for (std::size_t k = 0; k < recorded.size(); ++k) {
    ASSERT_EQ(recorded[k].tick, static_cast<std::int64_t>(k));
    ASSERT_EQ(recorded[k].force_n, forces[k]);
  }
  db.reset();
  fs::remove_all(dir);
}

}  // namespace
}  // namespace pliant::curriculum
