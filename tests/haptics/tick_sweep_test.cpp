// The tick at every setting a user may choose (issue 13): every shipped scene, both models, the
// element range, the servo rates and the budget knobs the governor may pick, in virtual time.
//
// Method. Each scene's own script runs once (its device, default settings) and the stylus poses of
// a window around its first contact are kept: from 0.3 s before the first tick with a pressing
// contact to 1.2 s after it, so every cell starts free and goes into contact. Every cell replays
// that window (ReplayDevice, linear interpolation between the recorded poses, so other servo rates
// see the same path). Checked per tick: the force the client asked for is finite and within the
// scene's physical bound (core::PhysicalForceBound with the hand of kHandForceOverPeak x the
// device's peak force), and the guard never fired (no kSafetyImplausibleForce: a fired guard is a
// solve that left the physical state, which the solver fixes of issue 13 are to prevent, so this is
// the assertion that can fail; the bound
// check on the requested force is what the safety layer relies on). PLIANT_SWEEP_LONG=1 adds 100 and 200 elements (minutes: the longer sweep, run by
// hand, docs/ACCURACY.md). PLIANT_PRINT_TABLES=1 prints every cell.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "pliant/core/rod_model.h"
#include "pliant/core/tool_step.h"
#include "pliant/haptics/replay_device.h"
#include "pliant/haptics/safety.h"
#include "pliant/haptics/scene.h"
#include "pliant/haptics/scene_client.h"
#include "pliant/haptics/scene_run.h"
#include "pliant/haptics/stylus_script.h"

namespace pliant::haptics {
namespace {

namespace fs = std::filesystem;

struct Window {
  std::vector<TimedPose> poses;  // time from 0
  double duration_s = 0.0;
};

// The scene's script, run once; the poses from 0.3 s before its first contact to 1.2 s after.
Window ContactWindow(const LoadedScene& scene, const StylusScript& script) {
  SceneRunOptions run = DefaultRunOptions(scene.spec);
  std::vector<TimedPose> all;
  std::int64_t first_contact = -1;
  run.consumer = [&](const ServoSample& s) {
    all.push_back(TimedPose{s.time_s, s.pose, s.buttons});
    if (first_contact < 0 && s.contacts > 0) first_contact = static_cast<std::int64_t>(all.size()) - 1;
  };
  SceneRunResult result;
  const core::Status st = RunScene(scene, script, run, &result);
  EXPECT_TRUE(st.ok()) << st.message();
  Window w;
  if (first_contact < 0 || all.empty()) return w;
  const double t0 = std::max(0.0, all[first_contact].time_s - 0.3);
  const double t1 = all[first_contact].time_s + 1.2;
  for (const TimedPose& p : all) {
    if (p.time_s < t0 || p.time_s > t1) continue;
    TimedPose q = p;
    q.time_s -= t0;
    w.poses.push_back(q);
  }
  w.duration_s = w.poses.empty() ? 0.0 : w.poses.back().time_s;
  return w;
}

struct Cell {
  core::ToolModelKind model = core::ToolModelKind::kLinear;
  int elements = 0;
  double rate_hz = 1000.0;
  int collide_every = 1, refactor_every = 1, newton_iterations = 2;
  core::CollisionMethod collision = core::CollisionMethod::kExact;
};

std::string Name(const Cell& c) {
  char buf[160];
  std::snprintf(buf, sizeof(buf), "%s %d el %.0f Hz c%d r%d n%d %s", core::ToolModelKindName(c.model),
                c.elements, c.rate_hz, c.collide_every, c.refactor_every, c.newton_iterations,
                core::CollisionMethodName(c.collision));
  return buf;
}

int MinimumElements(const core::RodDef& rod) {
  for (int e = 1; e <= core::kMaxRodElements; ++e) {
    core::RodDef d = rod;
    d.elements = e;
    core::RodModel m;
    if (core::CompileRod(d, &m).ok()) return e;
  }
  return 0;
}

TEST(TickSweep, EveryShippedSceneStaysPhysicalAcrossModelsElementsRatesAndKnobs) {
  AddSceneSearchPath(PLIANT_ANATOMY_DIR);
  const bool print = std::getenv("PLIANT_PRINT_TABLES") != nullptr;
  const fs::path scenes = fs::path(PLIANT_ASSET_DIR) / "scenes";
  const fs::path scripts = fs::path(PLIANT_ASSET_DIR) / "scripts";
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(scenes))
    if (e.path().extension() == ".json") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  ASSERT_GE(files.size(), 7u);
  int cells = 0;
  for (const fs::path& f : files) {
    SCOPED_TRACE(f.filename().string());
    SceneSpec spec;
    core::Status st = ParseSceneFile(f.string(), &spec);
    ASSERT_TRUE(st.ok()) << st.message();
    fs::path script_path = scripts / (f.stem().string() + ".json");
    if (!fs::exists(script_path)) script_path = scripts / (f.stem().string() + "-good.json");
    StylusScript script;
    st = ParseStylusScriptFile(script_path.string(), &script);
    ASSERT_TRUE(st.ok()) << st.message();
    LoadedScene scene;
    st = LoadScene(spec, &scene);
    ASSERT_TRUE(st.ok()) << st.message();
    const Window window = ContactWindow(scene, script);
    ASSERT_FALSE(window.poses.empty()) << "the script never touches";

    // The matrix: both models at the rod's minimum, 20 and 50 elements, the scene's rate; at 20
    // elements also 500 and 10000 Hz and the governor's rungs (collide every 4 and 8; the
    // co-rotational tangent every 20 iterations, one Newton iteration). Each cell runs the
    // scene's own collision method; then both models at 20 and 50 elements with the other one
    // (the distance field where the scene is exact, and the exact query where it is on the field),
    // the field baked once per scene.
    const int min_e = std::max(1, MinimumElements(spec.instrument.rod));
    std::vector<Cell> matrix;
    for (const core::ToolModelKind model : {core::ToolModelKind::kLinear, core::ToolModelKind::kCorotational}) {
      const bool corot = model == core::ToolModelKind::kCorotational;
      std::vector<int> counts = {min_e, std::max(min_e, 20), std::max(min_e, 50)};
      if (std::getenv("PLIANT_SWEEP_LONG") != nullptr) {
        counts.push_back(std::max(min_e, 100));
        counts.push_back(std::max(min_e, 200));
      }
      for (const int e : counts) {
        Cell c;
        c.model = model;
        c.elements = e;
        c.rate_hz = spec.servo_rate_hz;
        if (std::find_if(matrix.begin(), matrix.end(), [&](const Cell& o) {
              return o.model == model && o.elements == e;
            }) == matrix.end())
          matrix.push_back(c);
      }
      const int e20 = std::max(min_e, 20);
      for (const double rate : {500.0, 10000.0}) matrix.push_back(Cell{model, e20, rate, 1, 1, 2});
      matrix.push_back(Cell{model, e20, spec.servo_rate_hz, 4, corot ? 20 : 1, corot ? 1 : 2});
      matrix.push_back(Cell{model, e20, spec.servo_rate_hz, 8, corot ? 5 : 1, 2});
    }
    for (Cell& c : matrix) c.collision = spec.simulation.collision;
    const core::CollisionMethod other = spec.simulation.collision == core::CollisionMethod::kExact
                                            ? core::CollisionMethod::kDistanceField
                                            : core::CollisionMethod::kExact;
    for (const core::ToolModelKind model : {core::ToolModelKind::kLinear, core::ToolModelKind::kCorotational})
      for (const int e : {std::max(min_e, 20), std::max(min_e, 50)})
        matrix.push_back(Cell{model, e, spec.servo_rate_hz, 1, 1, 2, other});
    st = PrepareDistanceFields(spec.simulation.field, &scene);
    ASSERT_TRUE(st.ok()) << st.message();

    for (const Cell& c : matrix) {
      SCOPED_TRACE(Name(c));
      SceneRunOptions run = DefaultRunOptions(spec);
      run.device = DeviceKind::kReplay;
      run.replay = window.poses;
      run.replay_interpolation = ReplayInterpolation::kLinear;
      run.rate_hz = c.rate_hz;
      run.realtime = false;
      run.client.adaptive_budget = false;
      run.client.simulation.model = c.model;
      run.client.simulation.elements = c.elements;
      run.client.simulation.collide_every = c.collide_every;
      run.client.simulation.refactor_every = c.refactor_every;
      run.client.simulation.newton_iterations = c.newton_iterations;
      run.client.simulation.collision = c.collision;
      // 10 kHz: the first 0.4 s of contact only (4000 ticks of the window's 15000).
      if (c.rate_hz > 5000.0) run.max_ticks = static_cast<std::int64_t>((0.3 + 0.4) * c.rate_hz);
      core::RodDef rod = spec.instrument.rod;
      rod.elements = c.elements;
      core::RodModel model;
      ASSERT_TRUE(core::CompileRod(rod, &model).ok());
      const double bound = core::PhysicalForceBound(model, kHandForceOverPeak * spec.device.limits.peak_force_n);
      long ticks = 0, non_finite = 0, over_bound = 0, implausible = 0, contact_ticks = 0;
      double peak = 0.0;
      run.consumer = [&](const ServoSample& s) {
        ++ticks;
        if (!s.client_force_n.allFinite()) ++non_finite;
        const double f = s.client_force_n.norm();
        if (f > bound) ++over_bound;
        if ((s.safety_events & kSafetyImplausibleForce) != 0) ++implausible;
        if (s.contacts > 0) ++contact_ticks;
        peak = std::max(peak, std::isfinite(f) ? f : 0.0);
      };
      SceneRunResult result;
      st = RunScene(scene, script, run, &result);
      ASSERT_TRUE(st.ok()) << st.message();
      ++cells;
      EXPECT_GT(ticks, 0);
      EXPECT_GT(contact_ticks, 0) << "the window must reach contact";
      EXPECT_EQ(non_finite, 0);
      EXPECT_EQ(over_bound, 0) << "bound " << bound << " N";
      EXPECT_EQ(implausible, 0) << "the guard fired: a solve left the physical state";
      if (print) {
        std::printf("%-22s %-44s ticks %6ld contact %6ld peak %7.3f N bound %6.1f N implausible %ld\n",
                    spec.name.c_str(), Name(c).c_str(), ticks, contact_ticks, peak, bound, implausible);
      }
    }
  }
  EXPECT_GE(cells, 7 * 14);
}

// The levels at which `pliant tune`'s references failed (docs/ACCURACY.md, "The shipped scenes
// rerun"): its doubling runs the scene's whole script without friction on the scripted device,
// and the guard fired at vessel_navigation 120 elements (a recovery tick carried the wire 1.6 mm
// into walls its collision had not reported: 15 contacts, 10 held ticks, then the fault) and at
// vessel_probe 240 elements (5 119 faulted ticks). With the co-rotational tick's reach
// (corotational_contact_step.cpp, design note "Reach") both run through without a guard fault,
// finite, within the physical bound. Whole scripts: about 6 s of the test's time.
TEST(TickSweep, TheTuneReferenceLevelsThatFaultedRunWithoutFrictionAndWithoutAGuard) {
  AddSceneSearchPath(PLIANT_ANATOMY_DIR);
  const fs::path assets(PLIANT_ASSET_DIR);
  struct Level {
    const char* scene;
    const char* script;
    int elements;
  };
  for (const Level& level : {Level{"vessel_navigation", "vessel_navigation-good", 120},
                             Level{"vessel_probe", "vessel_probe", 240}}) {
    SCOPED_TRACE(std::string(level.scene) + " " + std::to_string(level.elements) + " elements");
    SceneSpec spec;
    core::Status st = ParseSceneFile((assets / "scenes" / (std::string(level.scene) + ".json")).string(), &spec);
    ASSERT_TRUE(st.ok()) << st.message();
    StylusScript script;
    st = ParseStylusScriptFile((assets / "scripts" / (std::string(level.script) + ".json")).string(), &script);
    ASSERT_TRUE(st.ok()) << st.message();
    for (SceneObjectSpec& o : spec.objects) o.material.mu_static = o.material.mu_dynamic = 0.0;
    LoadedScene scene;
    st = LoadScene(spec, &scene);
    ASSERT_TRUE(st.ok()) << st.message();
    SceneRunOptions run = DefaultRunOptions(spec);
    run.device = DeviceKind::kScripted;
    run.realtime = false;
    run.client.adaptive_budget = false;
    run.client.simulation.model = core::ToolModelKind::kCorotational;
    run.client.simulation.elements = level.elements;
    run.client.simulation.max_contacts = std::max(run.client.simulation.max_contacts, 8 * level.elements);  // as tune
    core::RodDef rod = spec.instrument.rod;
    rod.elements = level.elements;
    core::RodModel model;
    ASSERT_TRUE(core::CompileRod(rod, &model).ok());
    const double bound = core::PhysicalForceBound(model, kHandForceOverPeak * spec.device.limits.peak_force_n);
    long ticks = 0, contact_ticks = 0, bad = 0, implausible = 0;
    run.consumer = [&](const ServoSample& s) {
      ++ticks;
      if (!s.client_force_n.allFinite() || s.client_force_n.norm() > bound) ++bad;
      if ((s.safety_events & kSafetyImplausibleForce) != 0) ++implausible;
      if (s.contacts > 0) ++contact_ticks;
    };
    SceneRunResult result;
    st = RunScene(scene, script, run, &result);
    ASSERT_TRUE(st.ok()) << st.message();
    EXPECT_GT(contact_ticks, 1000);
    EXPECT_EQ(bad, 0);
    EXPECT_EQ(implausible, 0) << "the guard fired";
    if (std::getenv("PLIANT_PRINT_TABLES") != nullptr) {
      std::printf("%s frictionless %d elements: %ld ticks, %ld in contact, implausible %ld\n", level.scene,
                  level.elements, ticks, contact_ticks, implausible);
    }
  }
}

}  // namespace
}  // namespace pliant::haptics
