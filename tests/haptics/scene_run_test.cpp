// A whole scene run (device, scene client, servo loop, safety, trace) on a plate: faults scripted
// in the stylus script reach the safety layer end to end, the run is deterministic in virtual
// time, and a trace that cannot be written fails the run without leaving a file.

#include "pliant/haptics/scene_run.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <unistd.h>
#include <string>
#include <vector>

#include "plate_scene.h"

namespace pliant::haptics {
namespace {

namespace fs = std::filesystem;

// Tip 9.75 mm above the plate, down to touching, press 0.3 N, then a 20 ms fault of `kind` while
// the stylus holds, then 0.6 s more of holding.
StylusScript PressWithFault(const std::string& kind) {
  const std::string text = R"({
    "schema": 1, "units": "mm",
    "start": {"position": [0, 0, 30]},
    "segments": [
      {"type": "move", "to": [0, 0, 20.3], "duration": 0.3},
      {"type": "press", "direction": [0, 0, -1], "force": 0.3, "speed": 5, "hold": 0.3},
      {"type": "fault", "kind": ")" + kind + R"(", "duration": 0.02},
      {"type": "hold", "duration": 0.6}
    ]})";
  StylusScript script;
  EXPECT_TRUE(ParseStylusScriptText(text, "press.json", &script).ok());
  return script;
}

struct Recorded {
  std::vector<ServoSample> samples;
  SceneRunResult result;
};

Recorded RunPlate(const StylusScript& script, DeviceKind device = DeviceKind::kScripted) {
  LoadedScene scene = PlateScene(1000.0, 0.0);
  SceneRunOptions options = DefaultRunOptions(scene.spec);
  options.device = device;
  Recorded r;
  options.consumer = [&](const ServoSample& s) { r.samples.push_back(s); };
  EXPECT_TRUE(RunScene(scene, script, options, &r.result).ok());
  return r;
}

TEST(SceneRun, ScriptedDeviceErrorZeroesTheForceHoldsThenRampsBack) {
  const Recorded r = RunPlate(PressWithFault("device_error"));
  ASSERT_FALSE(r.samples.empty());
  // The fault's ticks: device error bits set; every one of them commands zero force.
  std::vector<size_t> fault;
  for (size_t i = 0; i < r.samples.size(); ++i)
    if (r.samples[i].device_error != 0) fault.push_back(i);
  ASSERT_GE(fault.size(), 19u);  // 20 ms at 1 kHz, +-1 tick at the segment edges
  ASSERT_LE(fault.size(), 21u);
  for (const size_t i : fault) {
    EXPECT_EQ(r.samples[i].force_n.norm(), 0.0) << "tick " << i;
    EXPECT_GT(r.samples[i].client_force_n.norm(), 0.2) << "the simulation still presses";
  }
  EXPECT_EQ(r.result.safety.EpisodesOf(kSafetyDeviceError), 1);
  // After the fault: zero for fault_hold_s = 0.1 s, then a linear ramp over 0.25 s (safety.h).
  const size_t end = fault.back() + 1;
  const SafetyDef def;
  const size_t hold_ticks = static_cast<size_t>(std::lround(def.fault_hold_s * 1000.0));
  for (size_t i = end; i < end + hold_ticks - 1; ++i) EXPECT_EQ(r.samples[i].force_n.norm(), 0.0) << i;
  const size_t ramp_ticks = static_cast<size_t>(std::lround(def.ramp_after_fault_s * 1000.0));
  double previous = 0.0;
  for (size_t i = end + hold_ticks + 1; i < end + hold_ticks + ramp_ticks - 1; ++i) {
    EXPECT_GE(r.samples[i].force_scale, previous) << i;
    previous = r.samples[i].force_scale;
  }
  EXPECT_GT(previous, 0.9);
  const ServoSample& last = r.samples.back();
  EXPECT_EQ(last.force_scale, 1.0);
  EXPECT_NEAR(last.force_n.norm(), last.client_force_n.norm(), 1e-15);
}

TEST(SceneRun, ScriptedNanPoseAndDeadlineMissAreCaught) {
  const Recorded nan = RunPlate(PressWithFault("nan_pose"));
  EXPECT_EQ(nan.result.safety.EpisodesOf(kSafetyNonFiniteInput), 1);
  for (const ServoSample& s : nan.samples) EXPECT_TRUE(s.force_n.allFinite());
  const Recorded late = RunPlate(PressWithFault("deadline_miss"));
  EXPECT_EQ(late.result.safety.EpisodesOf(kSafetyDeadlineMiss), 1);
  EXPECT_GE(late.result.safety.TicksOf(kSafetyDeadlineMiss), 19);
}

TEST(SceneRun, VirtualTimeRunsAreBitIdenticalOnBothDevices) {
  for (const DeviceKind device : {DeviceKind::kScripted, DeviceKind::kSimulated}) {
    const Recorded a = RunPlate(PressWithFault("device_error"), device);
    const Recorded b = RunPlate(PressWithFault("device_error"), device);
    EXPECT_EQ(a.result.summary.trace_hash(), b.result.summary.trace_hash());
    ASSERT_EQ(a.samples.size(), b.samples.size());
    for (size_t i = 0; i < a.samples.size(); ++i) {
      ASSERT_EQ(a.samples[i].force_n, b.samples[i].force_n) << i;
      ASSERT_EQ(a.samples[i].pose.position_m, b.samples[i].pose.position_m) << i;
    }
    EXPECT_GT(a.result.summary.contact_ticks(), 500);
  }
}

TEST(SceneRun, TraceIsWrittenWholeOrNotAtAll) {
  LoadedScene scene = PlateScene(1000.0, 0.0);
  SceneRunOptions options = DefaultRunOptions(scene.spec);
  options.device = DeviceKind::kScripted;
  const fs::path dir = fs::temp_directory_path() / ("pliant_scene_run_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  options.trace_path = (dir / "trace.csv").string();
  SceneRunResult result;
  ASSERT_TRUE(RunScene(scene, PressWithFault("device_error"), options, &result).ok());
  std::ifstream in(options.trace_path);
  std::string line;
  long lines = 0;
  while (std::getline(in, line)) ++lines;
  EXPECT_EQ(lines, result.summary.ticks() + 1);  // header + one row per tick
  EXPECT_FALSE(fs::exists(options.trace_path + ".partial"));
  // Unwritable: the run fails naming the path, and nothing is left behind.
  options.trace_path = (dir / "missing" / "trace.csv").string();
  const core::Status st = RunScene(scene, PressWithFault("device_error"), options, &result);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("missing/trace.csv"), std::string::npos) << st.message();
  EXPECT_FALSE(fs::exists(dir / "missing"));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace pliant::haptics
