#include "run_command.h"

#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>

#include "app_paths.h"
#include "classroom_config.h"
#include "cli_args.h"
#include "exit_codes.h"
#include "json_print.h"
#include "pliant/core/tool_step.h"
#include "pliant/curriculum/database.h"
#include "pliant/curriculum/scenario.h"
#include "pliant/curriculum/session_run.h"
#include "pliant/haptics/replay_device.h"
#include "pliant/haptics/scene.h"
#include "pliant/haptics/scene_run.h"
#include "pliant/haptics/stylus_script.h"

namespace pliant::app {
namespace {

namespace fs = std::filesystem;
using namespace pliant::haptics;

// ---- SIGINT and SIGTERM (issue 14, item 11) -------------------------------------------------------
// A recorded session interrupted from the terminal (Ctrl-C) or by a service manager (SIGTERM) is
// closed at once as aborted with its recorded ticks, instead of staying "recording" until the next
// open marks it interrupted. The handler only stores into a lock-free atomic (async-signal-safe);
// the run polls it (within a tick in virtual time, 2 ms in real time). SA_RESETHAND restores the
// default action, so a second Ctrl-C ends the process at once.
std::atomic<bool> g_interrupt{false};
volatile std::sig_atomic_t g_interrupt_signal = 0;

extern "C" void OnInterrupt(int signal_number) {
  g_interrupt_signal = signal_number;
  g_interrupt.store(true, std::memory_order_release);
}

// Installs the handler for the lifetime of the object, restoring the previous actions after.
class InterruptHandler {
 public:
  InterruptHandler() {
    g_interrupt.store(false);
    g_interrupt_signal = 0;
    struct sigaction sa {};
    sa.sa_handler = OnInterrupt;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = SA_RESETHAND;
    sigaction(SIGINT, &sa, &old_int_);
    sigaction(SIGTERM, &sa, &old_term_);
  }
  ~InterruptHandler() {
    sigaction(SIGINT, &old_int_, nullptr);
    sigaction(SIGTERM, &old_term_, nullptr);
  }
  InterruptHandler(const InterruptHandler&) = delete;
  InterruptHandler& operator=(const InterruptHandler&) = delete;

 private:
  struct sigaction old_int_ {};
  struct sigaction old_term_ {};
};

constexpr const char* kRunUsage =
    "usage: pliant run SCENE|SCENARIO [--stylus SCRIPT] [--trainee NAME [--cohort C] [--db FILE]]\n"
    "                  [--device simulated|scripted|replay|phantom]\n"
    "                  [--replay TRACE.csv] [--rate HZ] [--virtual-time | --realtime]\n"
    "                  [--trace FILE.csv] [--model linear|corotational] [--elements N]\n"
    "                  [--collide-every N] [--refactor-every N] [--newton-iterations N]\n"
    "                  [--margin M] [--collision exact|distance_field] [--field-voxel M]\n"
    "                  [--force-shading | --no-force-shading]\n"
    "                  [--adaptive-budget | --fixed-budget] [--max-ticks N] [--json]\n"
    "\n"
    "Runs a scene headless: the stylus script drives the device, the servo loop steps the\n"
    "instrument against the anatomy and renders the handle force through the safety layer.\n"
    "SCENE is a scene file or the name of a shipped scene (assets/scenes/NAME.json); SCRIPT a\n"
    "script file or the name of a shipped script (assets/scripts/NAME.json). Without --stylus\n"
    "the scene's demo script of the same name is used (or NAME-good.json for a scene made for a\n"
    "scenario).\n"
    "\n"
    "A SCENARIO (a scenario file, or the name of a shipped one in assets/scenarios) is a scene\n"
    "with an exercise: the run is scored (the JSON gains \"score\" with \"total\" 0..100 and its\n"
    "\"breakdown\", and \"quality\"), and with --trainee it is recorded as a session of the\n"
    "trainee database (\"session\" is its id). Without --stylus a scenario runs its good script\n"
    "(assets/scripts/NAME-good.json).\n"
    "\n"
    "options:\n"
    "  --stylus SCRIPT       the stylus script (docs/SCRIPTS.md)\n"
    "  --trainee NAME        record the scored session for this trainee (added when new)\n"
    "  --cohort C            the new trainee's cohort (e.g. \"2027 DDS\")\n"
    "  --db FILE             the trainee database (default: $XDG_DATA_HOME/pliant/pliant.db)\n"
    "  --device D            simulated (default: the PHANToM Desktop model pulled by a virtual\n"
    "                        hand), scripted (the stylus follows the script exactly), replay\n"
    "                        (the poses of --replay), phantom (OpenHaptics; real time only)\n"
    "  --replay TRACE.csv    poses to replay (a trace written by --trace)\n"
    "  --rate HZ             servo rate, 500..10000 (default: the scene's, usually 1000)\n"
    "  --virtual-time        as fast as possible, deterministic (default)\n"
    "  --realtime            on the monotonic clock, SCHED_FIFO when permitted\n"
    "  --trace FILE.csv      per-tick trace: time, pose, force, tip, contacts, safety\n"
    "  --model M, --elements N, --collide-every N, --refactor-every N, --newton-iterations N\n"
    "                        override the scene's simulation settings (speed against accuracy)\n"
    "  --margin M            collision margin (m, 0..0.01): contacts are found M before they\n"
    "                        touch; must cover the approach between collisions (default: the\n"
    "                        scene's, usually 0.0001)\n"
    "  --collision C         exact (capsule-triangle queries) or distance_field (a signed\n"
    "                        distance field baked from each closed mesh at load: cheaper inside\n"
    "                        canals and vessels, an approximation `pliant tune` measures)\n"
    "  --field-voxel M       the field's grid spacing (m, 1e-6..1e-3, default: the scene's or\n"
    "                        0.0001); with --collision distance_field\n"
    "  --force-shading       exact contacts on shaded planes (the vertex normals of smooth\n"
    "                        patches interpolated at the contact point; rod_collision.h, note 9);\n"
    "                        --no-force-shading the exact normals (default: the scene's\n"
    "                        simulation.force_shading; the lumen scenes ship it on)\n"
    "  --adaptive-budget     collide less often when the tick runs over budget (real time:\n"
    "                        on by default); --fixed-budget keeps the scene's interval\n"
    "  --max-ticks N         stop after N ticks\n"
    "  --json                print one JSON object instead of the report\n"
    "  -h, --help            this help\n"
    "\n"
    "exit codes: 0 ok, 2 bad input (command line, scene, script, trace), 3 the run failed,\n"
    "4 the device is not available, 130 or 143 interrupted by SIGINT or SIGTERM (a recorded\n"
    "session is closed as aborted with its recorded ticks; a trace is not left)\n";

int Usage(const std::string& message) {
  std::cerr << "pliant run: " << message << " (see pliant run --help)\n";
  return kExitBadInput;
}


struct RunArgs {
  std::string scene, stylus, device, replay, trace, model, trainee, cohort, db, collision;
  double field_voxel_m = -1.0;  // < 0: the scene's
  double rate_hz = 0.0;
  int realtime = -1;  // -1: default (virtual)
  int budget = -1;    // -1: default (adaptive in real time), 0 fixed, 1 adaptive
  long long elements = -1, collide_every = -1, refactor_every = -1, newton_iterations = -1;
  double margin_m = -1.0;  // < 0: the scene's
  long long max_ticks = -1;
  bool json = false;
  int force_shading = -1;  // -1 the scene's, 0 off, 1 on
};

// A shipped asset by name, or the path as given.
std::string Resolve(const std::string& arg, const char* folder) { return ResolveAsset(arg, folder); }

int ParseArgs(const std::vector<std::string>& args, RunArgs* a) {
  std::vector<std::string> seen;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& arg = args[i];
    if (arg == "-h" || arg == "--help") {
      std::cout << kRunUsage;
      return kExitOk;
    }
    if (arg == "--json") { a->json = true; continue; }
    if (arg == "--force-shading") { a->force_shading = 1; continue; }
    if (arg == "--no-force-shading") { a->force_shading = 0; continue; }
    if (arg == "--virtual-time" || arg == "--realtime") {
      const int want = arg == "--realtime";
      if (a->realtime != -1 && a->realtime != want) return Usage("--virtual-time and --realtime exclude each other");
      a->realtime = want;
      continue;
    }
    if (arg == "--adaptive-budget" || arg == "--fixed-budget") {
      const int want = arg == "--adaptive-budget";
      if (a->budget != -1 && a->budget != want) return Usage("--adaptive-budget and --fixed-budget exclude each other");
      a->budget = want;
      continue;
    }
    if (arg.rfind("-", 0) != 0) {
      if (!a->scene.empty()) return Usage("more than one SCENE (\"" + a->scene + "\" and \"" + arg + "\")");
      a->scene = arg;
      continue;
    }
    std::string name, value;
    if (const std::string error = TakeValuedOption(
            args, &i, {"--stylus", "--trainee", "--cohort", "--db", "--device", "--replay", "--rate", "--trace", "--model",
                       "--elements", "--collide-every", "--refactor-every", "--newton-iterations",
                       "--margin", "--max-ticks", "--collision", "--field-voxel"},
            &seen, &name, &value);
        !error.empty()) {
      return Usage(error);
    }
    auto positive = [&](long long* out, long long max) {
      long long v = 0;
      if (!ParseInteger(value, &v) || v < 1 || v > max) {
        Usage(name + " must be an integer in 1.." + std::to_string(max) + " (got \"" + value + "\")");
        return false;
      }
      *out = v;
      return true;
    };
    if (name == "--stylus") a->stylus = value;
    else if (name == "--trainee") {
      if (value.empty()) return Usage("--trainee needs a NAME");
      a->trainee = value;
    } else if (name == "--cohort") a->cohort = value;
    else if (name == "--db") {
      if (value.empty()) return Usage("--db needs a FILE");
      a->db = value;
    }
    else if (name == "--device") {
      if (value != "simulated" && value != "scripted" && value != "replay" && value != "phantom")
        return Usage("--device must be simulated, scripted, replay or phantom (got \"" + value + "\")");
      a->device = value;
    } else if (name == "--replay") a->replay = value;
    else if (name == "--trace") {
      if (value.empty()) return Usage("--trace needs a FILE");
      a->trace = value;
    } else if (name == "--rate") {
      if (!ParseFiniteDouble(value, &a->rate_hz) || a->rate_hz < 500.0 || a->rate_hz > 10000.0)
        return Usage("--rate must be a number in 500..10000 Hz (got \"" + value + "\")");
    } else if (name == "--model") {
      if (value != "linear" && value != "corotational")
        return Usage("--model must be linear or corotational (got \"" + value + "\")");
      a->model = value;
    } else if (name == "--elements") {
      if (!positive(&a->elements, core::kMaxRodElements)) return kExitBadInput;
    } else if (name == "--collide-every") {
      if (!positive(&a->collide_every, 1000)) return kExitBadInput;
    } else if (name == "--refactor-every") {
      if (!positive(&a->refactor_every, 1000000)) return kExitBadInput;
    } else if (name == "--newton-iterations") {
      if (!positive(&a->newton_iterations, 100)) return kExitBadInput;
    } else if (name == "--margin") {
      // The scene file's range for simulation.margin (haptics/src/scene.cpp).
      if (!ParseFiniteDouble(value, &a->margin_m) || a->margin_m < 0.0 || a->margin_m > 0.01)
        return Usage("--margin must be a number in 0..0.01 m (got \"" + value + "\")");
    } else if (name == "--max-ticks") {
      if (!positive(&a->max_ticks, 1000000000)) return kExitBadInput;
    } else if (name == "--collision") {
      if (value != "exact" && value != "distance_field")
        return Usage("--collision must be exact or distance_field (got \"" + value + "\")");
      a->collision = value;
    } else if (name == "--field-voxel") {
      // The scene file's range for simulation.field_voxel (haptics/src/scene.cpp).
      if (!ParseFiniteDouble(value, &a->field_voxel_m) || a->field_voxel_m < 1e-6 || a->field_voxel_m > 1e-3)
        return Usage("--field-voxel must be a number in 1e-6..1e-3 m (got \"" + value + "\")");
    }
  }

  if (a->scene.empty()) return Usage("missing SCENE");
  if (!a->db.empty() && a->trainee.empty()) return Usage("--db needs --trainee NAME (a session belongs to a trainee)");
  if (!a->cohort.empty() && a->trainee.empty()) return Usage("--cohort needs --trainee NAME");
  if (a->device == "replay" && a->replay.empty()) return Usage("--device replay needs --replay TRACE.csv");
  if (!a->replay.empty() && !a->device.empty() && a->device != "replay")
    return Usage("--replay needs --device replay (or no --device)");
  if (a->device == "phantom" && a->realtime == 0) return Usage("--device phantom runs in real time only");
  return -1;
}

nlohmann::json Percentiles(const DurationPercentiles& p) {
  return {{"p50_ns", p.p50_ns}, {"p99_ns", p.p99_ns}, {"max_ns", p.max_ns}};
}

}  // namespace

int RunRunCommand(const std::vector<std::string>& argv) {
  RunArgs a;
  if (const int code = ParseArgs(argv, &a); code >= 0) return code;

  // 1. Scene or scenario, script, replay poses: every input checked before anything runs or is
  // written.
  std::string scene_path = Resolve(a.scene, "scenarios");
  if (!IsScenarioFile(scene_path)) scene_path = Resolve(a.scene, "scenes");
  const bool is_scenario = IsScenarioFile(scene_path);
  curriculum::ScenarioSpec scenario_spec;
  SceneSpec spec;
  core::Status st;
  if (is_scenario) {
    st = curriculum::ParseScenarioFile(scene_path, &scenario_spec);
    if (st.ok()) spec = scenario_spec.scene;
  } else {
    st = ParseSceneFile(scene_path, &spec);
  }
  if (!st.ok()) {
    std::cerr << "pliant run: " << st.message() << "\n";
    return kExitBadInput;
  }
  if (!is_scenario && !a.trainee.empty())
    return Usage("--trainee records a scored session: give a SCENARIO (assets/scenarios), not a scene");
  if (!a.trainee.empty() && a.device == "replay")
    return Usage("--trainee records a trainee's own session; a replayed trace is not one (see pliant replay)");
  if (!a.replay.empty() && a.device.empty()) a.device = "replay";
  StylusScript script;
  std::string script_path;
  if (a.device != "replay") {
    if (a.stylus.empty()) {
      // A scenario's good script; a scene's demo script, or the good script of the scenario the
      // scene was made for.
      fs::path demo = is_scenario ? GoodScriptPath(scenario_spec.name) : AssetDir() / "scripts" / (spec.name + ".json");
      if (!is_scenario && !fs::exists(demo)) demo = GoodScriptPath(spec.name);
      if (!fs::exists(demo))
        return Usage("missing --stylus SCRIPT (" + std::string(is_scenario ? "scenario" : "scene") +
                     " \"" + (is_scenario ? scenario_spec.name : spec.name) + "\" has no demo script)");
      script_path = demo.string();
    } else {
      script_path = Resolve(a.stylus, "scripts");
    }
    st = ParseStylusScriptFile(script_path, &script);
    if (!st.ok()) {
      std::cerr << "pliant run: " << st.message() << "\n";
      return kExitBadInput;
    }
  }
  SceneRunOptions options = DefaultRunOptions(spec);
  if (!a.replay.empty()) {
    st = ReadPoseTraceCsv(a.replay, &options.replay);
    if (!st.ok()) {
      std::cerr << "pliant run: " << st.message() << "\n";
      return kExitBadInput;
    }
  }
  if (a.device == "simulated") options.device = DeviceKind::kSimulated;
  if (a.device == "scripted") options.device = DeviceKind::kScripted;
  if (a.device == "replay") options.device = DeviceKind::kReplay;
  if (a.device == "phantom") options.device = DeviceKind::kPhantom;
  if (options.device == DeviceKind::kPhantom && a.realtime == 0)
    return Usage("the scene's phantom device runs in real time only");
  options.realtime = a.realtime == 1 || options.device == DeviceKind::kPhantom;
  if (a.rate_hz > 0.0) options.rate_hz = a.rate_hz;
  core::ToolStepDef& sim = options.client.simulation;
  if (a.model == "linear") sim.model = core::ToolModelKind::kLinear;
  if (a.model == "corotational") sim.model = core::ToolModelKind::kCorotational;
  if (a.elements > 0) sim.elements = static_cast<int>(a.elements);
  if (a.collide_every > 0) sim.collide_every = static_cast<int>(a.collide_every);
  if (a.refactor_every > 0) sim.refactor_every = static_cast<int>(a.refactor_every);
  if (a.newton_iterations > 0) sim.newton_iterations = static_cast<int>(a.newton_iterations);
  if (a.margin_m >= 0.0) sim.margin_m = a.margin_m;
  if (a.collision == "exact") sim.collision = core::CollisionMethod::kExact;
  if (a.collision == "distance_field") sim.collision = core::CollisionMethod::kDistanceField;
  if (a.force_shading >= 0) sim.force_shading = a.force_shading == 1;
  if (a.field_voxel_m > 0.0) {
    if (sim.collision != core::CollisionMethod::kDistanceField)
      return Usage("--field-voxel is a setting of the distance field: add --collision distance_field");
    sim.field = core::FieldOptionsForVoxel(a.field_voxel_m);
  }
  options.client.adaptive_budget = a.budget == 1 || (a.budget == -1 && options.realtime);
  if (options.client.adaptive_budget && !options.realtime && a.budget == 1) {
    std::cerr << "pliant run: note: --adaptive-budget in virtual time makes the trace depend on "
                 "this machine's speed\n";
  }
  options.max_ticks = a.max_ticks;
  options.trace_path = a.trace;
  if (!a.trace.empty()) {
    // Checked before the run (issue 14, item 10: a directory as --trace failed only after the
    // whole simulation): the trace is written to a temporary file beside it and renamed over it,
    // so the directory must exist and be writable, and the path must not be a directory.
    std::error_code ec;
    const fs::path parent = fs::absolute(a.trace, ec).parent_path();
    std::string why;
    if (!fs::is_directory(parent, ec)) {
      why = "no directory " + parent.string();
    } else if (fs::is_directory(a.trace, ec)) {
      why = "it is a directory";
    } else if (::access(parent.c_str(), W_OK) != 0) {
      why = "directory " + parent.string() + " is not writable: " + std::strerror(errno);
    }
    if (!why.empty()) {
      std::cerr << "pliant run: " << a.trace << ": cannot write the trace (" << why << ")\n";
      return kExitBadInput;
    }
  }

  // 2. Meshes (and a scenario's zones on them).
  LoadedScene scene;
  curriculum::LoadedScenario loaded_scenario;
  st = is_scenario ? curriculum::LoadScenario(scenario_spec, &loaded_scenario) : LoadScene(spec, &scene);
  if (!st.ok()) {
    std::cerr << "pliant run: " << st.message() << "\n";
    return kExitBadInput;
  }
  std::string db_path;
  if (!a.trainee.empty()) {
    db_path = a.db.empty() ? curriculum::Database::DefaultPath() : a.db;
    if (db_path.empty()) return Usage("no default database (neither XDG_DATA_HOME nor HOME is set): give --db FILE");
  }

  // 3. The run (scored and recorded for a scenario).
  SceneRunResult r;
  curriculum::SessionRunResult session;
  const InterruptHandler interrupt_handler;
  if (options.live.stop == nullptr) options.live.stop = &g_interrupt;
  if (is_scenario) {
    curriculum::SessionRunOptions so;
    so.interrupt = &g_interrupt;
    so.run = options;
    so.db_path = db_path;
    so.trainee = a.trainee;
    so.cohort = a.cohort;
    so.script_path = script_path;
    so.pliant_version = PLIANT_VERSION;
    st = curriculum::RunSession(loaded_scenario, script, so, &session);
    r = session.run;
  } else {
    st = RunScene(scene, script, options, &r);
  }
  if (g_interrupt.load(std::memory_order_acquire)) {
    // Interrupted: the session (if any) is closed as aborted with its ticks (RunSession's
    // message says so); a trace of the interrupted run is removed, so nothing partial is left.
    const int signal_number = static_cast<int>(g_interrupt_signal);
    if (!a.trace.empty()) {
      std::error_code ec;
      fs::remove(a.trace, ec);
    }
    std::cerr << "pliant run: " << (signal_number == SIGTERM ? "SIGTERM" : "SIGINT") << ": "
              << (st.ok() ? "interrupted after " + std::to_string(r.summary.ticks()) + " ticks"
                          : st.message())
              << (session.session_id > 0 ? " in " + db_path : std::string()) << "\n";
    return kExitSignalBase + (signal_number > 0 ? signal_number : SIGINT);
  }
  if (!st.ok()) {
    std::cerr << "pliant run: " << st.message() << "\n";
    if (session.session_id > 0 && st.message().find("closed as aborted") == std::string::npos)
      std::cerr << "pliant run: session " << session.session_id << " recorded as aborted in " << db_path << "\n";
    if (is_scenario && session.failed_before_run) return kExitBadInput;  // database, trainee name
    return options.device == DeviceKind::kPhantom ? kExitDeviceUnavailable : kExitSolveFailed;
  }

  // 4. Report.
  const RunSummary& s = r.summary;
  const double period_ns = 1e9 / r.rate_hz;
  const DurationPercentiles cost = s.tick_cost();
  nlohmann::json safety = nlohmann::json::object();
  std::int64_t total_events = 0;
  for (int i = 0; i < kSafetyEventKinds; ++i) {
    const auto kind = static_cast<SafetyEvent>(1u << i);
    const std::int64_t episodes = r.safety.EpisodesOf(kind);
    if (episodes == 0 && r.safety.TicksOf(kind) == 0) continue;
    total_events += episodes;
    safety[SafetyEventName(kind)] = {{"episodes", episodes},
                                     {"ticks", r.safety.TicksOf(kind)},
                                     {"first_time_s", r.safety.first_time_s[i]}};
  }
  nlohmann::json limits = nlohmann::json::array();
  for (const MaterialLimit& m : r.material_limits) {
    limits.push_back({{"object", m.object},
                      {"stiffness_n_per_m", m.stiffness_n_per_m},
                      {"used_stiffness_n_per_m", m.used_stiffness_n_per_m},
                      {"damping_n_s_per_m", m.damping_n_s_per_m},
                      {"used_damping_n_s_per_m", m.used_damping_n_s_per_m}});
  }
  nlohmann::json timing = {{"tick_cost", Percentiles(cost)},
                           {"p99_fraction_of_period", static_cast<double>(cost.p99_ns) / period_ns},
                           {"rate_hz", r.stats.total.rate_hz},
                           {"overruns", r.stats.total.overruns}};
  if (r.realtime) {
    timing["period_jitter"] = Percentiles(s.period_jitter(r.rate_hz));
    timing["sched_fifo"] = r.stats.fifo;
    // The servo loop's own per-second window (the last complete second of the run).
    const ServoTimingStats& w = r.stats.last_second;
    timing["last_second"] = {{"rate_hz", w.rate_hz},
                             {"period_jitter_p50_ns", std::llround(w.period_jitter_p50_s * 1e9)},
                             {"period_jitter_p99_ns", std::llround(w.period_jitter_p99_s * 1e9)},
                             {"period_jitter_max_ns", std::llround(w.period_jitter_max_s * 1e9)},
                             {"overruns", w.overruns}};
  }
  nlohmann::json out = {
      {"scene", spec.name},
      {"scene_file", scene_path},
      {"script", script_path},
      {"device", DeviceKindName(r.device)},
      {"mode", r.realtime ? "realtime" : "virtual"},
      {"rate_hz", r.rate_hz},
      {"model", core::ToolModelKindName(options.client.simulation.model)},
      {"elements", r.elements},
      {"margin_m", options.client.simulation.margin_m},
      {"collision", core::CollisionMethodName(options.client.simulation.collision)},
      {"force_shading", options.client.simulation.force_shading},
      {"ticks", s.ticks()},
      {"duration_s", static_cast<double>(s.ticks()) / r.rate_hz},
      {"timing", timing},
      {"force", {{"peak_n", s.peak_force_n()}, {"mean_in_contact_n", s.mean_force_in_contact_n()}}},
      {"contacts", {{"ticks_in_contact", s.contact_ticks()}, {"max", s.max_contacts()},
                    {"max_penetration_m", s.max_penetration_m()}}},
      {"safety_events", safety},
      {"safety_event_total", total_events},
      {"zero_force_ticks", r.safety.zero_force_ticks},
      {"material_limits", limits},
      {"budget", {{"collide_every", options.client.simulation.collide_every},
                  {"adaptive", options.client.adaptive_budget},
                  {"max_collide_every_used", r.collide_every_max},
                  {"refactor_every", options.client.simulation.refactor_every},
                  {"max_refactor_every_used", r.refactor_every_max},
                  {"changes", r.budget_changes},
                  {"full_updates", s.full_updates()}}},
      {"trace_hash", HashHex(s.trace_hash())},
      {"trace", a.trace},
      {"warnings", r.warnings}};
  if (is_scenario) {
    out["scenario"] = scenario_spec.name;
    out["scenario_hash"] = scenario_spec.content_hash;
    out["score"] = {{"total", session.score.total},
                    {"breakdown", nlohmann::json::parse(curriculum::BreakdownToJson(session.score))}};
    out["quality"] = nlohmann::json::parse(curriculum::QualityStampToJson(session.quality));
    nlohmann::json events = nlohmann::json::array();
    for (const curriculum::ScoreEvent& e : session.events)
      events.push_back({{"kind", curriculum::EventKindName(e.kind)}, {"time_s", e.time_s},
                        {"duration_s", e.duration_s}, {"value", e.value}, {"detail", e.detail}});
    out["events"] = events;
    if (session.session_id > 0) {
      out["session"] = session.session_id;
      out["db"] = db_path;
      out["trainee"] = a.trainee;
      out["recorder"] = {{"ticks_written", session.recorder.ticks_written},
                         {"chunks_written", session.recorder.chunks_written},
                         {"samples_dropped", session.recorder.samples_dropped},
                         {"thread_cpu_s", session.recorder.thread_cpu_s}};
    } else {
      out["session"] = nullptr;
    }
  }
  // A classroom station pushes the session it just recorded (opt-in by its classroom config;
  // a failure leaves it for `pliant sync`, the session is recorded here either way).
  std::string pushed;
  if (is_scenario && session.session_id > 0) PushAfterSession(db_path, session.session_id, &pushed);
  if (!pushed.empty()) std::cerr << "pliant run: " << pushed << "\n";
  if (a.json) {
    std::cout << JsonText(out, 2) << "\n";
    return kExitOk;
  }
  for (const std::string& w : r.warnings) std::cerr << "pliant run: warning: " << w << "\n";
  std::cout << "scene " << spec.name << " (" << core::ToolModelKindName(options.client.simulation.model)
            << ", " << r.elements << " elements), script " << script_path << ", device " << DeviceKindName(r.device) << ", "
            << (r.realtime ? "real time" : "virtual time") << " at " << r.rate_hz << " Hz\n"
            << "  ticks " << s.ticks() << " (" << static_cast<double>(s.ticks()) / r.rate_hz << " s)\n"
            << "  tick cost p50 " << cost.p50_ns / 1000.0 << " us, p99 " << cost.p99_ns / 1000.0
            << " us (" << 100.0 * static_cast<double>(cost.p99_ns) / period_ns << " % of the period), max "
            << cost.max_ns / 1000.0 << " us\n"
            << "  in contact " << s.contact_ticks() << " ticks, up to " << s.max_contacts()
            << " contacts; force peak " << s.peak_force_n() << " N, mean " << s.mean_force_in_contact_n()
            << " N\n"
            << "  safety events " << total_events << ", zero-force ticks " << r.safety.zero_force_ticks << "\n"
            << "  trace hash " << HashHex(s.trace_hash()) << "\n";
  if (is_scenario) {
    const curriculum::ScoreBreakdown& b = session.score;
    std::cout << "scenario " << scenario_spec.name << " (" << curriculum::ExerciseTypeName(scenario_spec.type)
              << ", hash " << scenario_spec.content_hash << "): score " << b.total << " / 100"
              << (b.completed ? ", completed" : ", not completed") << "\n"
              << "  coverage " << b.coverage << " (" << b.targets_reached << "/" << b.targets_total
              << "), force band " << b.force_band << ", overshoot " << b.overshoot << " ("
              << b.overshoot_count << ", peak " << b.peak_force_n << " N), forbidden " << b.forbidden
              << " (" << b.forbidden_contacts << "), time " << b.time << ", path " << b.path
              << ", smoothness " << b.smoothness << "\n";
    for (const std::string& m : b.targets_missed) std::cout << "  missed: " << m << "\n";
    for (const curriculum::SiteResult& site : b.sites)
      std::cout << "  site " << site.name << ": depth " << site.depth_m * 1e3 << " mm at "
                << site.force_at_depth_n << " N" << (site.force_in_band ? " (in band)" : "") << "\n";
    if (!session.quality.trustworthy) {
      std::cout << "  WARNING: this score comes from a run that cannot be trusted:";
      for (const std::string& why : session.quality.reasons) std::cout << " " << why << ";";
      std::cout << "\n";
    }
    if (session.session_id > 0)
      std::cout << "  recorded as session " << session.session_id << " of trainee " << a.trainee
                << " in " << db_path << "\n";
  }
  for (const MaterialLimit& m : r.material_limits)
    std::cout << "  " << m.object << ": contact stiffness " << m.stiffness_n_per_m << " -> "
              << m.used_stiffness_n_per_m << " N/m, damping " << m.damping_n_s_per_m << " -> "
              << m.used_damping_n_s_per_m << " N s/m (passive at " << r.rate_hz << " Hz)\n";
  return kExitOk;
}

int RunDefaultScene() {
  // The default scene: the one marked "default", else the first by name.
  const fs::path dir = AssetDir() / "scenes";
  std::vector<fs::path> files;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (e.path().extension() == ".json") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  if (files.empty()) {
    std::cerr << "pliant: no scenes in " << dir.string() << "\n";
    return kExitBadInput;
  }
  fs::path chosen = files.front();
  for (const fs::path& f : files) {
    SceneSpec spec;
    if (ParseSceneFile(f.string(), &spec).ok() && spec.is_default) {
      chosen = f;
      break;
    }
  }
  std::cout << "pliant " << PLIANT_VERSION << " - headless run of the default scene with its demo "
            << "stylus script (see pliant --help)\n\n";
  return RunRunCommand({chosen.string()});
}

}  // namespace pliant::app
