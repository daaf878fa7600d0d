// `pliant run` as a real process: every shipped scene's demo script touches its anatomy, virtual
// time is deterministic (same trace hash run after run), the trace replays to the same forces,
// real time reports jitter, and every bad input exits 2 naming the file and the rule.

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "cli_test.h"

namespace pliant::test {
namespace {

namespace fs = std::filesystem;

class RunCommand : public CliTest {
 protected:
  RunResult Pliant(const std::vector<std::string>& args) { return RunExe(PLIANT_EXE, args); }
  /// `pliant run ARGS --json`, parsed (a failed run is a test failure and gives null).
  nlohmann::json RunJson(std::vector<std::string> args) {
    args.insert(args.begin(), "run");
    args.push_back("--json");
    const RunResult r = Pliant(args);
    if (r.exit_code != 0) {
      ADD_FAILURE() << "pliant run " << args[1] << " exited " << r.exit_code << ": " << r.err;
      return nlohmann::json();
    }
    return nlohmann::json::parse(r.out);
  }
};

/// The default scene (the quick one to run) and every shipped scene.
constexpr const char* kDefaultScene = "cavity_molar";

std::vector<std::string> ShippedScenes() {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(fs::path(PLIANT_ASSET_DIR) / "scenes"))
    if (e.path().extension() == ".json") names.push_back(e.path().stem().string());
  std::sort(names.begin(), names.end());
  return names;
}

TEST_F(RunCommand, EveryShippedSceneDemoScriptTouchesItsAnatomy) {
  const std::vector<std::string> scenes = ShippedScenes();
  ASSERT_GE(scenes.size(), 4u);
  for (const std::string& name : scenes) {
    const nlohmann::json j = RunJson({name});
    if (j.is_null()) continue;
    SCOPED_TRACE(name);
    EXPECT_EQ(j["scene"], name);
    EXPECT_GT(j["ticks"].get<long>(), 500);
    EXPECT_GT(j["contacts"]["ticks_in_contact"].get<long>(), 100);
    EXPECT_GT(j["force"]["peak_n"].get<double>(), 0.05);
    // Within the device: peak force at most the PHANToM Desktop's 7.9 N.
    EXPECT_LE(j["force"]["peak_n"].get<double>(), 7.9);
    EXPECT_EQ(j["trace_hash"].get<std::string>().size(), 16u);
    for (const char* key : {"timing", "safety_events", "budget"}) EXPECT_TRUE(j.contains(key)) << key;
    EXPECT_TRUE(j["timing"]["tick_cost"].contains("p99_ns"));
  }
}

TEST_F(RunCommand, VirtualTimeIsDeterministic) {
  const std::string scene = std::string(kDefaultScene);
  const nlohmann::json a = RunJson({scene});
  const nlohmann::json b = RunJson({scene});
  ASSERT_FALSE(a.is_null());
  ASSERT_FALSE(b.is_null());
  EXPECT_EQ(a["trace_hash"], b["trace_hash"]);
  EXPECT_EQ(a["ticks"], b["ticks"]);
  // Another device model gives another trace.
  const nlohmann::json c = RunJson({scene, "--device", "scripted"});
  ASSERT_FALSE(c.is_null());
  EXPECT_NE(a["trace_hash"], c["trace_hash"]);
}

// Rows of a trace CSV as numbers (header skipped).
std::vector<std::vector<double>> ReadCsv(const std::string& path, std::string* header) {
  std::ifstream in(path);
  std::vector<std::vector<double>> rows;
  std::getline(in, *header);
  std::string line;
  while (std::getline(in, line)) {
    std::vector<double> row;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) row.push_back(std::strtod(cell.c_str(), nullptr));  // subnormals too
    rows.push_back(row);
  }
  return rows;
}

TEST_F(RunCommand, TraceHasOneRowPerTickAndReplaysToTheSameForces) {
  const std::string scene = std::string(kDefaultScene);
  const std::string trace = (dir_ / "trace.csv").string();
  const nlohmann::json j = RunJson({scene, "--device", "scripted", "--trace", trace});
  ASSERT_FALSE(j.is_null());
  std::string header;
  const auto rows = ReadCsv(trace, &header);
  EXPECT_EQ(header.rfind("t_s,px_m,py_m,pz_m,qw,qx,qy,qz,fx_n,fy_n,fz_n", 0), 0u);
  ASSERT_EQ(static_cast<long>(rows.size()), j["ticks"].get<long>());
  // Replaying the recorded poses gives the same forces: the poses read back exactly (shortest
  // round-trip numbers), the rotation through a quaternion to 1e-16, so the forces agree to
  // round-off of the solve (1e-9 N is 1e-8 of a 0.1 N contact force and far above round-off).
  const std::string replay = (dir_ / "replay.csv").string();
  const nlohmann::json r = RunJson({scene, "--replay", trace, "--trace", replay});
  ASSERT_FALSE(r.is_null());
  EXPECT_EQ(r["device"], "replay");
  const auto rows2 = ReadCsv(replay, &header);
  ASSERT_EQ(rows2.size(), rows.size());
  double worst = 0.0;
  for (size_t i = 0; i < rows.size(); ++i)
    for (int c = 8; c < 11; ++c) worst = std::max(worst, std::abs(rows[i][c] - rows2[i][c]));
  EXPECT_LT(worst, 1e-9);
}

TEST_F(RunCommand, StaleTangentDoesNotDivergeInTheVessel) {
  // The demo script's poses replayed with the tangent re-factored every 5 iterations (bent vessel,
  // guidewire against a 300 N/m wall, co-rotational). Before the divergence guard this blew up
  // (the force hit the peak and continuous clamps of the safety layer, 1.75 N rendered against
  // 0.32 N); with it, the peak stays within 5 % of the full update's.
  const std::string trace = (dir_ / "vessel.csv").string();
  const nlohmann::json full = RunJson({"vessel_probe", "--device", "scripted", "--trace", trace});
  const nlohmann::json stale = RunJson({"vessel_probe", "--replay", trace, "--refactor-every", "5"});
  ASSERT_FALSE(full.is_null());
  ASSERT_FALSE(stale.is_null());
  const double peak = full["force"]["peak_n"].get<double>();
  EXPECT_NEAR(stale["force"]["peak_n"].get<double>(), peak, 0.05 * peak);
  EXPECT_FALSE(stale["safety_events"].contains("peak_clamped"));
  EXPECT_FALSE(stale["safety_events"].contains("continuous_clamped"));
}

TEST_F(RunCommand, MarginOverridesTheScenes) {
  // The scene's margin (0.1 mm) unless --margin says otherwise, and the report names the one used.
  // In the canal, where the file nearly fills the lumen, a contact found later (0.05 mm before it
  // touches instead of 0.1 mm) starts its history later, so the same poses give another trace
  // (6 000 ticks: the file enters the canal at 4.7 s).
  const std::string trace = (dir_ / "poses.csv").string();
  const nlohmann::json base = RunJson({"canal_niti", "--model", "linear", "--device", "scripted",
                                       "--max-ticks", "6000", "--trace", trace});
  const nlohmann::json narrow = RunJson({"canal_niti", "--model", "linear", "--replay", trace,
                                         "--margin", "0.00005"});
  ASSERT_FALSE(base.is_null());
  ASSERT_FALSE(narrow.is_null());
  EXPECT_DOUBLE_EQ(base["margin_m"].get<double>(), 1e-4);
  EXPECT_DOUBLE_EQ(narrow["margin_m"].get<double>(), 5e-5);
  EXPECT_EQ(narrow["ticks"], base["ticks"]);
  EXPECT_NE(narrow["trace_hash"], base["trace_hash"]);
}

TEST_F(RunCommand, ForceShadingIsTheScenesSettingAndBothFlagsOverrideIt) {
  // Force shading (rod_collision.h, note 9) is a scene setting: the lumen scenes ship it on
  // (simulation.force_shading), the dental ones off; --no-force-shading and --force-shading
  // override it, the report says which, and in the canal (a curved, finely meshed wall) the same
  // poses give another trace with the exact normals. Given explicitly, the scene's own value gives
  // the scene's trace.
  const std::string trace = (dir_ / "poses.csv").string();
  const nlohmann::json scripted = RunJson({"canal_niti", "--model", "linear", "--device", "scripted",
                                           "--max-ticks", "6000", "--trace", trace});
  const nlohmann::json shipped = RunJson({"canal_niti", "--model", "linear", "--replay", trace});
  const nlohmann::json exact = RunJson({"canal_niti", "--model", "linear", "--replay", trace,
                                        "--no-force-shading"});
  const nlohmann::json shaded = RunJson({"canal_niti", "--model", "linear", "--replay", trace,
                                         "--force-shading"});
  const nlohmann::json molar = RunJson({"cavity_exploration", "--max-ticks", "10"});
  ASSERT_FALSE(scripted.is_null());
  ASSERT_FALSE(shipped.is_null());
  ASSERT_FALSE(exact.is_null());
  ASSERT_FALSE(shaded.is_null());
  ASSERT_FALSE(molar.is_null());
  EXPECT_EQ(scripted["force_shading"], true);
  EXPECT_EQ(shipped["force_shading"], true);
  EXPECT_EQ(exact["force_shading"], false);
  EXPECT_EQ(shaded["force_shading"], true);
  EXPECT_EQ(molar["force_shading"], false);
  EXPECT_EQ(exact["ticks"], shipped["ticks"]);
  EXPECT_NE(exact["trace_hash"], shaded["trace_hash"]);
  EXPECT_EQ(shaded["trace_hash"], shipped["trace_hash"]);
}

TEST_F(RunCommand, CollisionOverridesTheScenes) {
  // --collision distance_field bakes the canal tooth's field and runs it; the report names the
  // method; the same poses give another trace than the exact query's, and a second run the same.
  const std::string trace = (dir_ / "poses.csv").string();
  const nlohmann::json exact = RunJson({"canal_niti", "--model", "corotational", "--device", "scripted",
                                        "--max-ticks", "6000", "--trace", trace});
  const nlohmann::json field = RunJson({"canal_niti", "--model", "corotational", "--replay", trace,
                                        "--collision", "distance_field"});
  const nlohmann::json again = RunJson({"canal_niti", "--model", "corotational", "--replay", trace,
                                        "--collision", "distance_field", "--field-voxel", "0.0001"});
  ASSERT_FALSE(exact.is_null());
  ASSERT_FALSE(field.is_null());
  ASSERT_FALSE(again.is_null());
  EXPECT_EQ(exact["collision"], "exact");
  EXPECT_EQ(field["collision"], "distance_field");
  EXPECT_EQ(field["ticks"], exact["ticks"]);
  EXPECT_NE(field["trace_hash"], exact["trace_hash"]);
  EXPECT_EQ(again["trace_hash"], field["trace_hash"]);  // deterministic; 1e-4 is the default
  EXPECT_GT(field["contacts"]["ticks_in_contact"].get<long>(), 500);
}

TEST_F(RunCommand, RealTimeRunReportsJitter) {
  const nlohmann::json j = RunJson({std::string(kDefaultScene), "--realtime", "--max-ticks", "300"});
  ASSERT_FALSE(j.is_null());
  EXPECT_EQ(j["mode"], "realtime");
  EXPECT_EQ(j["ticks"].get<long>(), 300);
  EXPECT_TRUE(j["timing"].contains("period_jitter"));
  EXPECT_TRUE(j["budget"]["adaptive"].get<bool>());
}

TEST_F(RunCommand, FifoDeviceAndDirectoryInputsAreRefusedAtOnce) {
  // Issue 14, items 6 and 7: a FIFO as --stylus or as the scene blocked forever, /dev/zero was
  // read forever, and a directory as the scene or scenario gave "internal error:
  // basic_filebuf::underflow" with exit 1. Each is now exit 2 with the file and what it is (a
  // hang would fail the test by ctest's timeout).
  const std::string fifo = (dir_ / "pipe.json").string();
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const std::string scene = std::string(kDefaultScene);
  const std::string dir = dir_.string();
  struct Case {
    std::vector<std::string> args;
    std::string message;
  };
  const Case cases[] = {
      {{"run", scene, "--stylus", fifo}, fifo + ": cannot read the script file (a FIFO (named pipe), not a file)"},
      {{"run", scene, "--stylus", "/dev/zero"}, "/dev/zero: cannot read the script file (a device, not a file)"},
      {{"run", scene, "--stylus", dir}, dir + ": cannot read the script file (a directory, not a file)"},
      {{"run", fifo}, fifo + ": cannot read the scene file (a FIFO (named pipe), not a file)"},
      {{"run", dir}, dir + ": cannot read the scene file (a directory, not a file)"},
      {{"run", "/dev/zero"}, "/dev/zero: cannot read the scene file (a device, not a file)"},
      {{"rod", "--config", fifo}, fifo + ": cannot read the rod config (a FIFO (named pipe), not a file)"},
      {{"rod", "--config", "/dev/zero"}, "/dev/zero: cannot read the rod config (a device, not a file)"},
      {{"tune", fifo}, fifo + ": cannot read the scene file (a FIFO (named pipe), not a file)"},
  };
  for (const Case& c : cases) {
    const RunResult r = Pliant(c.args);
    EXPECT_EQ(r.exit_code, 2) << c.args.back() << ": " << r.err;
    EXPECT_NE(r.err.find(c.message), std::string::npos) << r.err;
  }
}

TEST_F(RunCommand, BadInputExitsTwoNamingTheProblem) {
  const std::string scene = std::string(kDefaultScene);
  auto expect_error = [&](std::vector<std::string> args, const std::string& text, int code = 2) {
    args.insert(args.begin(), "run");
    const RunResult r = Pliant(args);
    EXPECT_EQ(r.exit_code, code) << args.back() << ": " << r.err;
    EXPECT_NE(r.err.find(text), std::string::npos) << args.back() << ": " << r.err;
    EXPECT_TRUE(Files().empty()) << "a failed run wrote a file";
  };
  expect_error({}, "missing SCENE");
  expect_error({"no_such_scene.json"}, "no_such_scene.json");
  expect_error({scene, "--rate", "20"}, "--rate must be");
  expect_error({scene, "--device", "mouse"}, "--device must be");
  expect_error({scene, "--elements", "0"}, "--elements must be");
  expect_error({scene, "--margin", "-1e-5"}, "--margin must be");
  expect_error({scene, "--margin", "0.02"}, "--margin must be");
  expect_error({scene, "--margin", "nan"}, "--margin must be");
  expect_error({scene, "--collision", "sdf"}, "--collision must be exact or distance_field");
  expect_error({scene, "--collision", "distance_field", "--field-voxel", "0.01"}, "--field-voxel must be");
  // The voxel of a field the run does not use (the default scene is on the field; canal_niti is not).
  expect_error({scene, "--collision", "exact", "--field-voxel", "0.0001"}, "--field-voxel is a setting of the distance field");
  expect_error({"canal_niti", "--field-voxel", "0.0001"}, "--field-voxel is a setting of the distance field");
  expect_error({scene, "--stylus", "nope.json"}, "nope.json");
  expect_error({scene, "--virtual-time", "--realtime"}, "exclude each other");
  expect_error({scene, "--device", "replay"}, "--replay");
  expect_error({scene, "--trace", "no/such/dir/t.csv"}, "no/such/dir/t.csv");
  // A directory as the trace: refused before the run (it used to fail after it, exit 3).
  expect_error({scene, "--trace", dir_.string()}, dir_.string() + ": cannot write the trace (it is a directory)");
  // A script with a bad value names the file, the line and the field.
  Write("bad.json", "{\n  \"schema\": 1,\n  \"start\": {\"position\": [0, 0, 0.05]},\n"
                    "  \"segments\": [\n    {\"type\": \"hold\", \"duration\": -1}\n  ]\n}\n");
  const std::string bad = (dir_ / "bad.json").string();
  Write("garbage.csv", "not,a,trace\n1,2\n");
  const std::string garbage = (dir_ / "garbage.csv").string();
  auto expect_file_error = [&](std::vector<std::string> args, const std::string& text) {
    args.insert(args.begin(), "run");
    const RunResult r = Pliant(args);
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_NE(r.err.find(text), std::string::npos) << r.err;
    EXPECT_EQ(Files().size(), 2u) << "a failed run wrote a file";
  };
  expect_file_error({scene, "--stylus", bad}, "bad.json:5");
  expect_file_error({scene, "--replay", garbage}, "garbage.csv");
#ifndef PLIANT_HAVE_OPENHAPTICS
  const RunResult r = Pliant({"run", scene, "--device", "phantom"});
  EXPECT_EQ(r.exit_code, 4) << r.err;
  EXPECT_NE(r.err.find("OpenHaptics"), std::string::npos) << r.err;
#endif
}

}  // namespace
}  // namespace pliant::test
