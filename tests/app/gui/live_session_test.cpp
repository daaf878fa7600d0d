// LiveSession: a scripted run scores exactly as curriculum::RunSession and is recorded; an
// interactive run follows the target, bends the rod in contact, stops on request and is recorded.
#include "gui/live_session.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <thread>

#include "app_paths.h"
#include "gui/app_context.h"
#include "pliant/curriculum/database.h"
#include "pliant/curriculum/scenario.h"
#include "pliant/curriculum/session_run.h"
#include "pliant/haptics/stylus_script.h"

namespace pliant::app::gui {
namespace {
namespace fs = std::filesystem;

const std::string kScenarioPath = std::string(PLIANT_ASSET_DIR) + "/scenarios/cavity_exploration.json";
const std::string kGoodScript = std::string(PLIANT_ASSET_DIR) + "/scripts/cavity_exploration-good.json";

bool SameBits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

std::string TempDb(const std::string& name) {
  const fs::path dir = fs::path(PLIANT_ARTIFACT_DIR) / "live_session_test";
  fs::create_directories(dir);
  const fs::path p = dir / (name + ".db");
  fs::remove(p);
  fs::remove(p.string() + "-wal");
  fs::remove(p.string() + "-shm");
  return p.string();
}

class LiveSessionTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    scenario_ = new curriculum::LoadedScenario();
    curriculum::ScenarioSpec spec;
    const core::Status s = curriculum::ParseScenarioFile(kScenarioPath, &spec);
    ASSERT_TRUE(s.ok()) << s.message();
    const core::Status l = curriculum::LoadScenario(spec, scenario_);
    ASSERT_TRUE(l.ok()) << l.message();
  }
  static void TearDownTestSuite() {
    delete scenario_;
    scenario_ = nullptr;
  }
  // Polls `done` every 5 ms, at most `max_polls` times (a hang guard, not a timing assertion).
  template <typename F>
  static bool WaitFor(F done, int max_polls = 12000) {
    for (int i = 0; i < max_polls; ++i) {
      if (done()) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return done();
  }
  static curriculum::LoadedScenario* scenario_;
};
curriculum::LoadedScenario* LiveSessionTest::scenario_ = nullptr;

TEST_F(LiveSessionTest, ScriptedRunAtInfiniteSpeedScoresAsRunSessionAndIsRecorded) {
  // The reference: RunSession directly, as `pliant run cavity_exploration` does (nothing recorded).
  haptics::StylusScript script;
  ASSERT_TRUE(haptics::ParseStylusScriptFile(kGoodScript, &script).ok());
  curriculum::SessionRunOptions ro;
  ro.run = haptics::DefaultRunOptions(scenario_->spec.scene);
  ro.script_path = kGoodScript;
  curriculum::SessionRunResult direct;
  ASSERT_TRUE(curriculum::RunSession(*scenario_, script, ro, &direct).ok());

  const std::string db_path = TempDb("scripted");
  LiveSessionOptions o;
  o.db_path = db_path;
  o.trainee = "Ada Lovelace";
  o.cohort = "2026";
  o.script_path = "@scripts/cavity_exploration-good.json";
  o.speed = std::numeric_limits<double>::infinity();
  std::unique_ptr<LiveSession> live;
  const core::Status st = LiveSession::Start(*scenario_, o, &live);
  ASSERT_TRUE(st.ok()) << st.message();
  EXPECT_FALSE(live->interactive());
  EXPECT_EQ(live->start_pose().position_m, script.start_position_m);
  ASSERT_TRUE(WaitFor([&] { return live->finished(); }));
  ASSERT_TRUE(live->status().ok()) << live->status().message();
  const curriculum::SessionRunResult& r = live->result();

  // Same samples, same score, bit for bit (virtual time is deterministic whatever the pacing).
  EXPECT_TRUE(SameBits(r.score.total, direct.score.total)) << r.score.total << " vs " << direct.score.total;
  EXPECT_EQ(r.run.summary.trace_hash(), direct.run.summary.trace_hash());
  EXPECT_EQ(r.run.summary.ticks(), direct.run.summary.ticks());
  EXPECT_GT(direct.score.total, 50.0);  // the good script scores well (a sanity floor)

  // Recorded: a completed, scored session of the trainee.
  ASSERT_GT(r.session_id, 0);
  std::unique_ptr<curriculum::Database> db;
  ASSERT_TRUE(curriculum::Database::Open(db_path, false, &db).ok());
  curriculum::SessionRow row;
  ASSERT_TRUE(db->GetSession(r.session_id, &row).ok());
  EXPECT_EQ(row.status, curriculum::SessionStatus::kCompleted);
  EXPECT_EQ(row.trainee, "Ada Lovelace");
  EXPECT_EQ(row.scenario, "cavity_exploration");
  ASSERT_TRUE(row.has_score);
  EXPECT_TRUE(SameBits(row.total, r.score.total));
  EXPECT_EQ(row.recorded_ticks, r.run.summary.ticks());
  EXPECT_FALSE(row.realtime);

  // Progress: the worker's own scorer saw the same samples, so its final counts are the score's.
  const LiveProgress p = live->progress();
  EXPECT_EQ(p.targets_total, r.score.targets_total);
  EXPECT_EQ(p.targets_touched, r.score.targets_reached);
  EXPECT_EQ(p.targets_total, static_cast<int>(scenario_->spec.targets.size()));
  EXPECT_EQ(p.done, r.score.completed);
  EXPECT_EQ(p.overshoots, r.score.overshoot_count);
  EXPECT_NEAR(p.elapsed_s, (r.run.summary.ticks() - 1) / scenario_->spec.scene.servo_rate_hz, 1e-9);

  // Shape slot: written by the last tick. Force history: one point per 5 ms, the largest |F|.
  // (the loop may run one tick past the last one reported: the script's end is seen after it)
  EXPECT_GE(live->shape().tick, r.run.summary.ticks() - 1);
  EXPECT_LE(live->shape().tick, r.run.summary.ticks());
  EXPECT_EQ(live->latest().tick, r.run.summary.ticks() - 1);
  std::vector<ForcePoint> forces;
  live->DrainForces(&forces);
  const double expected_points = r.run.summary.ticks() / 5.0;
  EXPECT_NEAR(static_cast<double>(forces.size()), expected_points, 2.0);
  float peak = 0.0f;
  for (const ForcePoint& f : forces) peak = std::max(peak, f.force_n);
  EXPECT_NEAR(peak, r.run.summary.peak_force_n(), 1e-5 * r.run.summary.peak_force_n() + 1e-6);
  // Virtual time: nominal rate, no jitter.
  ServoStatus status;
  live->FillServoStatus(&status);
  EXPECT_FALSE(status.running);
  EXPECT_DOUBLE_EQ(status.rate_hz, scenario_->spec.scene.servo_rate_hz);
  EXPECT_EQ(status.jitter_p99_s, 0.0);
}

TEST_F(LiveSessionTest, PacedScriptedRunStopsOnRequest) {
  LiveSessionOptions o;
  o.script_path = "cavity_exploration-good";  // a shipped script by name
  o.speed = 1.0;
  std::unique_ptr<LiveSession> live;
  ASSERT_TRUE(LiveSession::Start(*scenario_, o, &live).ok());
  ASSERT_TRUE(WaitFor([&] { return live->shape().tick >= 50; }));
  live->RequestStop();
  ASSERT_TRUE(WaitFor([&] { return live->finished(); }));
  EXPECT_TRUE(live->status().ok()) << live->status().message();
  EXPECT_EQ(live->result().session_id, 0);  // a preview: nothing recorded
  // Paced at 1x, the run cannot have reached the script's end (several seconds) before the stop
  // was seen: stopped early, not played out.
  haptics::StylusScript script;
  ASSERT_TRUE(haptics::ParseStylusScriptFile(kGoodScript, &script).ok());
  haptics::SceneRunOptions full = haptics::DefaultRunOptions(scenario_->spec.scene);
  haptics::SceneRunResult played;
  ASSERT_TRUE(haptics::RunScene(scenario_->scene, script, full, &played).ok());
  EXPECT_LT(live->result().run.summary.ticks(), played.summary.ticks() / 2);
}

TEST_F(LiveSessionTest, BadInputIsRefusedBeforeAnythingRuns) {
  std::unique_ptr<LiveSession> live;
  LiveSessionOptions o;
  o.script_path = "@scripts/cavity_exploration-good.json";
  o.speed = 0.0;
  core::Status s = LiveSession::Start(*scenario_, o, &live);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("speed"), std::string::npos) << s.message();
  o.speed = std::nan("");
  EXPECT_FALSE(LiveSession::Start(*scenario_, o, &live).ok());
  o.speed = 1.0;
  o.script_path = "@scripts/no_such_script.json";
  s = LiveSession::Start(*scenario_, o, &live);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("no_such_script"), std::string::npos) << s.message();
  o.script_path.clear();
  o.db_path = TempDb("bad_name");
  o.trainee = std::string("bad\x01name");
  EXPECT_FALSE(LiveSession::Start(*scenario_, o, &live).ok());
  EXPECT_EQ(live, nullptr);
}

TEST_F(LiveSessionTest, InteractiveRunFollowsTargetStopsAndIsRecorded) {
  const std::string db_path = TempDb("interactive");
  LiveSessionOptions o;
  o.db_path = db_path;
  o.trainee = "Grace";
  std::unique_ptr<LiveSession> live;
  ASSERT_TRUE(LiveSession::Start(*scenario_, o, &live).ok());
  EXPECT_TRUE(live->interactive());
  EXPECT_EQ(live->device(), haptics::DeviceKind::kSimulated);  // no OpenHaptics SDK on this machine
  live->SetTarget(live->start_pose());

  // The tick advances the shape slot; the free rod (in the air at the start pose) is undeflected.
  ASSERT_TRUE(WaitFor([&] { return live->shape().tick >= 200; }));
  const haptics::RodShapeFrame a = live->shape();
  ASSERT_TRUE(WaitFor([&] { return live->shape().tick >= a.tick + 100; }));
  EXPECT_GT(live->shape().num_nodes, 1);
  EXPECT_LT(live->TipDeflection(live->shape()), 1e-9);
  EXPECT_NEAR((live->latest().pose.position_m - live->start_pose().position_m).norm(), 0.0, 1e-4);

  // Status bar: measured from the samples' periods over a 1 s window.
  ASSERT_TRUE(WaitFor([&] { return live->servo_stats().rate_hz > 0.0; }));
  ServoStatus status;
  live->FillServoStatus(&status);
  EXPECT_TRUE(status.running);
  EXPECT_EQ(status.device, "simulated");
  EXPECT_GT(status.rate_hz, 0.5 * scenario_->spec.scene.servo_rate_hz);  // loose: a shared 2-core box
  EXPECT_LT(status.rate_hz, 1.5 * scenario_->spec.scene.servo_rate_hz);

  // Stop: the run ends within a bounded number of ticks after the request is seen.
  const std::int64_t tick_at_stop = live->shape().tick;
  live->RequestStop();
  ASSERT_TRUE(WaitFor([&] { return live->finished(); }));
  ASSERT_TRUE(live->status().ok()) << live->status().message();
  const curriculum::SessionRunResult& r = live->result();
  EXPECT_LE(r.run.summary.ticks(), tick_at_stop + 1 + 2000);
  EXPECT_TRUE(r.run.realtime);
  ASSERT_GT(r.session_id, 0);
  std::unique_ptr<curriculum::Database> db;
  ASSERT_TRUE(curriculum::Database::Open(db_path, false, &db).ok());
  curriculum::SessionRow row;
  ASSERT_TRUE(db->GetSession(r.session_id, &row).ok());
  EXPECT_EQ(row.status, curriculum::SessionStatus::kCompleted);
  EXPECT_TRUE(row.realtime);
  EXPECT_TRUE(row.has_score);
  EXPECT_EQ(row.trainee, "Grace");
}

TEST_F(LiveSessionTest, TargetIntoContactBendsTheRod) {
  // Where the good script presses hardest: its pose, and the direction the surface pushes back.
  haptics::StylusScript script;
  ASSERT_TRUE(haptics::ParseStylusScriptFile(kGoodScript, &script).ok());
  curriculum::SessionRunOptions ro;
  ro.run = haptics::DefaultRunOptions(scenario_->spec.scene);
  haptics::ServoSample press;
  ro.run.consumer = [&](const haptics::ServoSample& s) {
    if (s.contacts > 0 && s.force_n.norm() > press.force_n.norm()) press = s;
  };
  curriculum::SessionRunResult direct;
  ASSERT_TRUE(curriculum::RunSession(*scenario_, script, ro, &direct).ok());
  ASSERT_GT(press.force_n.norm(), 0.1);

  LiveSessionOptions o;  // a preview
  std::unique_ptr<LiveSession> live;
  ASSERT_TRUE(LiveSession::Start(*scenario_, o, &live).ok());
  // The hand's spring (300 N/m) pulls 1 mm past the pressing pose, into the surface: ~0.3 N more.
  core::Pose target = press.pose;
  target.position_m -= 1e-3 * press.force_n.normalized();
  // Approach from above the press point, then go in (the target is a spring, not a teleport).
  core::Pose above = press.pose;
  above.position_m += 3e-3 * press.force_n.normalized();
  live->SetTarget(above);
  ASSERT_TRUE(WaitFor([&] { return live->shape().tick >= 1500; }));
  live->SetTarget(target);
  const std::int64_t t0 = live->shape().tick;
  ASSERT_TRUE(WaitFor([&] { return live->shape().tick >= t0 + 1500; }));
  const haptics::ServoSample s = live->latest();
  const haptics::RodShapeFrame shape = live->shape();
  EXPECT_GT(s.contacts, 0);
  // The simulation's force (before safety: on a loaded machine a late tick's deadline fault zeroes
  // the commanded force for the fault hold, which is the safety layer working, not the physics).
  EXPECT_TRUE(s.client_force_n.allFinite());
  EXPECT_TRUE(s.force_n.allFinite());
  EXPECT_GT(s.client_force_n.norm(), 0.05);
  EXPECT_LT(s.client_force_n.norm(), 2.0 * scenario_->spec.force.limit_n);
  EXPECT_GT(live->TipDeflection(shape), 1e-6);  // bent, not just displaced
  // The gauge and the counters follow (published at 20 Hz).
  ASSERT_TRUE(WaitFor([&] { return live->progress().force_n > 0.05; }));  // commanded, once not faulted
  EXPECT_GT(live->progress().elapsed_s, 1.0);
  live->RequestStop();
  ASSERT_TRUE(WaitFor([&] { return live->finished(); }));
  EXPECT_TRUE(live->status().ok()) << live->status().message();
}

TEST(LiveSessionPaths, StylusScriptReferencesResolveLikePliantRun) {
  const std::string shipped = std::string(PLIANT_ASSET_DIR) + "/scripts/cavity_exploration-good.json";
  EXPECT_TRUE(fs::equivalent(ResolveAsset("@scripts/cavity_exploration-good.json", "scripts"), shipped));
  EXPECT_TRUE(fs::equivalent(ResolveAsset("cavity_exploration-good", "scripts"), shipped));
  EXPECT_TRUE(fs::equivalent(ResolveAsset("cavity_exploration-good.json", "scripts"), shipped));
  EXPECT_EQ(ResolveAsset("/nonexistent/x.json", "scripts"), "/nonexistent/x.json");
}

}  // namespace
}  // namespace pliant::app::gui
