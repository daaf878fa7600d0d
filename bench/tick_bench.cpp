#include "tick_bench.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "pliant/haptics/replay_device.h"
#include "pliant/haptics/scene.h"
#include "pliant/haptics/scene_run.h"
#include "pliant/haptics/stylus_script.h"

#ifdef PLIANT_HAVE_MUJOCO
#include "mujoco_peer.h"  // MuJoCo peer (issue 13)
#endif

namespace pliant::bench {
namespace {

namespace fs = std::filesystem;
using namespace pliant::haptics;

struct ShippedScene {
  std::string name;
  SceneSpec spec;
  LoadedScene loaded;
  StylusScript script;
};

std::int64_t Median(std::vector<std::int64_t> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

// Every scene in assets/scenes with its demo script (NAME.json, else the good script NAME-good.json
// of the scenario it was made for); the default scene first.
bool LoadShippedScenes(std::vector<ShippedScene>* scenes, std::string* error) {
  const fs::path dir = fs::path(PLIANT_SOURCE_ASSET_DIR) / "scenes";
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".json") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  for (const fs::path& f : files) {
    ShippedScene s;
    core::Status st = ParseSceneFile(f.string(), &s.spec);
    if (!st.ok()) { *error = st.message(); return false; }
    s.name = s.spec.name;
    // Its demo script, or for a scene made for a scenario the scenario's good script.
    const fs::path scripts = fs::path(PLIANT_SOURCE_ASSET_DIR) / "scripts";
    fs::path script = scripts / (f.stem().string() + ".json");
    if (!fs::exists(script)) script = scripts / (f.stem().string() + "-good.json");
    st = ParseStylusScriptFile(script.string(), &s.script);
    if (!st.ok()) { *error = st.message(); return false; }
    scenes->push_back(std::move(s));
  }
  // The default scene (marked "default", else the first by name) leads.
  std::stable_partition(scenes->begin(), scenes->end(), [](const ShippedScene& s) { return s.spec.is_default; });
  for (ShippedScene& s : *scenes) {
    const core::Status st = LoadScene(s.spec, &s.loaded);
    if (!st.ok()) { *error = st.message(); return false; }
  }
  return !scenes->empty() || (*error = "no scenes in " + dir.string(), false);
}

struct TickCase {
  std::string scene;
  int elements = 0;
  double rate_hz = 0.0;
  std::string model;
  bool field = false;  // collision by the scene's distance field (else the exact query)
  bool shipped = false;  // the default scene at its own settings (printed with a "*")
  std::int64_t p50_ns = 0, p99_ns = 0, max_ns = 0;
  // Cost per part (issue 13): the collision on ticks that collide, the rest of the tool tick
  // (prediction, contact set-up, Newton or PGS, filter) on every tick.
  std::int64_t collision_p50_ns = 0, collision_p99_ns = 0, solve_p50_ns = 0, solve_p99_ns = 0;
  std::int64_t ticks = 0, contact_ticks = 0;
  double peak_force_n = 0.0;
  std::string error;
};

std::int64_t Percentile(std::vector<std::int64_t>* v, double q) {
  if (v->empty()) return 0;
  const std::size_t k = std::min(v->size() - 1, static_cast<std::size_t>(q * static_cast<double>(v->size())));
  std::nth_element(v->begin(), v->begin() + static_cast<std::ptrdiff_t>(k), v->end());
  return (*v)[k];
}

// Runs `scene` with its script (scripted device, virtual time) `runs` times; medians of the
// per-run percentiles.
TickCase MeasureTick(const ShippedScene& s, int elements, core::ToolModelKind model, int runs,
                     std::int64_t max_ticks, double rate_hz = 0.0, bool field = false) {
  TickCase c;
  c.scene = s.name;
  c.elements = elements;
  c.model = core::ToolModelKindName(model);
  c.field = field;
  std::vector<std::int64_t> p50, p99, mx, cp50, cp99, sp50, sp99;
  for (int r = 0; r < runs; ++r) {
    SceneRunOptions o = DefaultRunOptions(s.spec);
    // Room for every tick of the run, so that the consumer (called inside the servo loop)
    // never reallocates: the script's duration bound at the run's rate, plus slack.
    const double run_rate = rate_hz > 0.0 ? rate_hz : o.rate_hz;
    const std::int64_t script_ticks = static_cast<std::int64_t>(s.script.max_duration_s * run_rate) + 1000;
    std::vector<std::int64_t> coll, solve;
    coll.reserve(static_cast<std::size_t>(max_ticks > 0 ? std::min(max_ticks, script_ticks) : script_ticks));
    solve.reserve(coll.capacity());
    o.consumer = [&](const ServoSample& x) {
      if (x.full_update) coll.push_back(x.collision_ns);
      solve.push_back(x.solve_ns);
    };
    o.device = DeviceKind::kScripted;
    o.realtime = false;
    o.client.simulation.model = model;
    o.client.simulation.elements = elements;
    o.client.simulation.collision = field ? core::CollisionMethod::kDistanceField : core::CollisionMethod::kExact;
    o.max_ticks = max_ticks;
    if (rate_hz > 0.0) o.rate_hz = rate_hz;
    c.rate_hz = o.rate_hz;
    SceneRunResult result;
    const core::Status st = RunScene(s.loaded, s.script, o, &result);
    if (!st.ok()) { c.error = st.message(); return c; }
    const DurationPercentiles d = result.summary.tick_cost();
    p50.push_back(d.p50_ns);
    p99.push_back(d.p99_ns);
    mx.push_back(d.max_ns);
    cp50.push_back(Percentile(&coll, 0.5));
    cp99.push_back(Percentile(&coll, 0.99));
    sp50.push_back(Percentile(&solve, 0.5));
    sp99.push_back(Percentile(&solve, 0.99));
    c.ticks = result.summary.ticks();
    c.contact_ticks = result.summary.contact_ticks();
    c.peak_force_n = result.summary.peak_force_n();
  }
  c.p50_ns = Median(p50);
  c.p99_ns = Median(p99);
  c.max_ns = Median(mx);
  c.collision_p50_ns = Median(cp50);
  c.collision_p99_ns = Median(cp99);
  c.solve_p50_ns = Median(sp50);
  c.solve_p99_ns = Median(sp99);
  return c;
}

struct BudgetCase {
  std::string scene, model, knob;
  int value = 1;
  double max_error_n = 0.0, rms_error_n = 0.0, peak_force_n = 0.0;
  std::int64_t p50_ns = 0, p99_ns = 0;
  std::string error;
};

// The reference run (full update every tick) records its poses and forces; each approximation
// replays the same poses and is compared tick by tick.
void MeasureBudget(const ShippedScene& s, std::int64_t max_ticks, std::vector<BudgetCase>* out) {
  const core::ToolStepDef base = s.spec.simulation;
  std::vector<TimedPose> poses;
  std::vector<Eigen::Vector3d> forces;
  SceneRunOptions ref = DefaultRunOptions(s.spec);
  ref.device = DeviceKind::kScripted;
  ref.client.simulation.collide_every = 1;
  ref.client.simulation.refactor_every = 1;
  ref.max_ticks = max_ticks;
  ref.consumer = [&](const ServoSample& x) {
    TimedPose p;
    p.time_s = x.time_s;
    p.pose = x.pose;
    poses.push_back(p);
    forces.push_back(x.client_force_n);
  };
  SceneRunResult ref_result;
  core::Status st = RunScene(s.loaded, s.script, ref, &ref_result);
  if (!st.ok()) {
    BudgetCase c;
    c.scene = s.name;
    c.error = st.message();
    out->push_back(c);
    return;
  }
  double peak = 0.0;
  for (const Eigen::Vector3d& f : forces) peak = std::max(peak, f.norm());
  struct Knob { const char* name; int value; };
  std::vector<Knob> knobs = {{"full", 1}, {"collide_every", 2}, {"collide_every", 4}, {"collide_every", 8}};
  if (base.model == core::ToolModelKind::kCorotational) {
    knobs.push_back({"refactor_every", 5});
    knobs.push_back({"refactor_every", 20});
    knobs.push_back({"newton_iterations", 1});
  }
  for (const Knob& k : knobs) {
    BudgetCase c;
    c.scene = s.name;
    c.model = core::ToolModelKindName(base.model);
    c.knob = k.name;
    c.value = k.value;
    c.peak_force_n = peak;
    SceneRunOptions o = DefaultRunOptions(s.spec);
    o.device = DeviceKind::kReplay;
    o.replay = poses;
    o.client.simulation.collide_every = std::string(k.name) == "collide_every" ? k.value : 1;
    o.client.simulation.refactor_every = std::string(k.name) == "refactor_every" ? k.value : 1;
    if (std::string(k.name) == "newton_iterations") o.client.simulation.newton_iterations = k.value;
    size_t i = 0;
    double max_e = 0.0, sum_sq = 0.0;
    o.consumer = [&](const ServoSample& x) {
      if (i < forces.size()) {
        const double e = (x.client_force_n - forces[i]).norm();
        max_e = std::max(max_e, e);
        sum_sq += e * e;
      }
      ++i;
    };
    SceneRunResult r;
    st = RunScene(s.loaded, s.script, o, &r);
    if (!st.ok()) {
      c.error = st.message();
    } else {
      c.max_error_n = max_e;
      c.rms_error_n = i > 0 ? std::sqrt(sum_sq / static_cast<double>(i)) : 0.0;
      const DurationPercentiles d = r.summary.tick_cost();
      c.p50_ns = d.p50_ns;
      c.p99_ns = d.p99_ns;
    }
    out->push_back(c);
  }
}

struct JitterCase {
  std::string load;
  double seconds = 0.0;
  DurationPercentiles jitter, cost;
  std::int64_t overruns = 0, ticks = 0;
  bool fifo = false;
  std::vector<std::string> warnings;
  std::string error;
};

// The default scene on the real-time servo thread for `seconds`, with `busy_threads` threads
// spinning meanwhile (the competing load on the other core).
JitterCase MeasureJitter(const ShippedScene& s, double seconds, int busy_threads) {
  JitterCase c;
  c.load = busy_threads == 0 ? "idle" : std::to_string(busy_threads) + " busy thread(s)";
  c.seconds = seconds;
  std::atomic<bool> stop{false};
  std::vector<std::thread> load;
  for (int i = 0; i < busy_threads; ++i) {
    load.emplace_back([&stop] {
      volatile double x = 1.0;
      while (!stop.load(std::memory_order_relaxed)) x = x * 1.0000001 + 1e-9;
    });
  }
  SceneRunOptions o = DefaultRunOptions(s.spec);
  o.device = DeviceKind::kSimulated;
  o.realtime = true;
  o.max_ticks = static_cast<std::int64_t>(seconds * o.rate_hz);
  SceneRunResult r;
  const core::Status st = RunScene(s.loaded, s.script, o, &r);
  stop = true;
  for (std::thread& t : load) t.join();
  if (!st.ok()) { c.error = st.message(); return c; }
  c.jitter = r.summary.period_jitter(o.rate_hz);
  c.cost = r.summary.tick_cost();
  c.overruns = r.stats.total.overruns;
  c.ticks = r.summary.ticks();
  c.fifo = r.stats.fifo;
  c.warnings = r.warnings;
  return c;
}

// The cost targets of issue 13, evaluated on one run's cases.
struct TickTarget {
  std::string name;
  double value = 0.0, limit = 0.0;  // us, or a ratio when `ratio`
  bool ratio = false;
  bool met = false;
  std::string where;  // the worst case
  std::string error;  // a case of the target's kind that did not run (the target is then missed)
};

bool IsDentalScene(const std::string& name) { return name.rfind("vessel", 0) != 0; }

std::vector<TickTarget> EvaluateTargets(const std::vector<TickCase>& cases, const TickCase* linear_default,
                                        const TickCase* corot_default) {
  std::vector<TickTarget> t;
  // p99 <= limit for every case of one kind; the worst case named.
  bool with_field = false;  // the targets are the scenes' own (exact) ticks; then the field's rows
  auto worst = [&](const std::string& name, double limit, auto pick) {
    TickTarget x;
    x.name = name;
    x.limit = limit;
    bool any = false;
    for (const TickCase& c : cases) {
      if (!pick(c) || c.shipped) continue;
      if (c.field != with_field) continue;
      const std::string name = c.scene + " " + c.model + " " + std::to_string(c.elements) + " el";
      if (!c.error.empty()) {
        if (x.error.empty()) x.error = name + ": " + c.error;
        continue;
      }
      const double v = c.p99_ns / 1e3;
      if (!any || v > x.value) {
        x.value = v;
        x.where = name;
        if (c.rate_hz != 1000.0) x.where += " at " + std::to_string(static_cast<int>(c.rate_hz)) + " Hz";
      }
      any = true;
    }
    if (!any && x.error.empty()) return;
    x.met = any && x.error.empty() && x.value <= limit;
    t.push_back(x);
  };
  worst("p99 <= 100 us, every scene, both models, 20 elements, 1 kHz", 100.0,
        [](const TickCase& c) { return c.elements == 20 && c.rate_hz == 1000.0; });
  worst("p99 <= 250 us, every scene, both models, 50 elements, 1 kHz", 250.0,
        [](const TickCase& c) { return c.elements == 50 && c.rate_hz == 1000.0; });
  worst("p99 <= 50 us, dental scenes, linear, 20 elements, 10 kHz", 50.0, [](const TickCase& c) {
    return c.elements == 20 && c.rate_hz == 10000.0 && c.model == "linear" && IsDentalScene(c.scene);
  });
  // The same two p99 targets for the co-rotational rows with the distance field (an option; the
  // default scene ships on it with the linear model, its own row above).
  with_field = true;
  worst("with the distance field (co-rotational): p99 <= 100 us, every scene, 20 elements, 1 kHz", 100.0,
        [](const TickCase& c) { return c.elements == 20 && c.rate_hz == 1000.0; });
  worst("with the distance field (co-rotational): p99 <= 250 us, every scene, 50 elements, 1 kHz", 250.0,
        [](const TickCase& c) { return c.elements == 50 && c.rate_hz == 1000.0; });
  with_field = false;
  if (linear_default != nullptr && corot_default != nullptr && linear_default->p99_ns > 0) {
    TickTarget x;
    x.name = "default scene: co-rotational p99 <= 2.5 x linear p99";
    x.value = static_cast<double>(corot_default->p99_ns) / static_cast<double>(linear_default->p99_ns);
    x.limit = 2.5;
    x.ratio = true;
    x.met = x.value <= x.limit;
    x.where = corot_default->scene + " " + std::to_string(corot_default->elements) + " el";
    t.push_back(x);
  }
  return t;
}

}  // namespace

int RunTickBench(const TickBenchOptions& options, std::ostream& out) {
  const bool json = options.json, quick = options.quick;
  std::vector<ShippedScene> scenes;
  std::string error;
  if (!LoadShippedScenes(&scenes, &error)) {
    std::cerr << "pliant_bench tick: " << error << "\n";
    return 2;
  }
  // Quick (the CI smoke test): one run of the first 1.5 s of each script at 20 elements (the
  // explorer's hooked rest shape has 16 segments, so it cannot run at 10).
  const int runs = options.runs > 0 ? options.runs : (quick ? 1 : 5);
  const std::int64_t max_ticks = quick ? 1500 : -1;
  const std::vector<int> elements =
      !options.elements.empty() ? options.elements : (quick ? std::vector<int>{20} : std::vector<int>{10, 20, 50});
  std::vector<TickCase> cases;
  for (const ShippedScene& s : scenes)
    for (const core::ToolModelKind m : {core::ToolModelKind::kLinear, core::ToolModelKind::kCorotational})
      for (const int e : elements) cases.push_back(MeasureTick(s, e, m, runs, max_ticks, 1000.0));
  // The distance-field option with the co-rotational model (with the linear one its contact solve
  // grows with the field's several contacts per element: docs/PERFORMANCE.md), one bake per scene
  // shared by its runs.
  struct FieldBake {
    std::string scene;
    double seconds = 0.0, voxel_m = 0.0, band_m = 0.0;
    bool at_load = false;  // the scene asks for the field: LoadScene baked it, not timed here
    long blocks = 0, samples = 0, bytes = 0;
  };
  std::vector<FieldBake> bakes;
  for (ShippedScene& s : scenes) {
    const auto bake_start = std::chrono::steady_clock::now();
    const core::Status st = PrepareDistanceFields(s.spec.simulation.field, &s.loaded);
    if (st.ok()) {
      FieldBake b;
      b.scene = s.name;
      b.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - bake_start).count();
      b.at_load = s.spec.simulation.collision == core::CollisionMethod::kDistanceField;
      b.voxel_m = s.loaded.field_options.voxel_m;
      b.band_m = s.loaded.field_options.band_m;
      for (const auto& f : s.loaded.fields) {
        if (!f) continue;
        b.blocks += f->num_blocks();
        b.samples += f->num_samples();
        b.bytes += f->memory_bytes();
      }
      bakes.push_back(b);
    }
    for (const int e : elements) {
      TickCase c = st.ok() ? MeasureTick(s, e, core::ToolModelKind::kCorotational, runs, max_ticks, 1000.0, true)
                           : TickCase();
      if (!st.ok()) {
        c.scene = s.name;
        c.elements = e;
        c.model = "corotational";
        c.field = true;
        c.error = st.message();
      }
      cases.push_back(c);
    }
  }
  // 10 kHz for the dental scenes (issue 13: linear at 20 elements; the co-rotational row beside it).
  if (std::find(elements.begin(), elements.end(), 20) != elements.end())
    for (const ShippedScene& s : scenes)
      if (IsDentalScene(s.name))
        for (const core::ToolModelKind m : {core::ToolModelKind::kLinear, core::ToolModelKind::kCorotational})
          cases.push_back(MeasureTick(s, 20, m, runs, max_ticks < 0 ? -1 : 10 * max_ticks, 10000.0));
  // The default scene as it ships (its model, elements and collision method, as `pliant tune
  // --write` chose them): the default-scene target's row.
  {
    const ShippedScene& d = scenes[0];
    const int e = d.spec.simulation.elements > 0 ? d.spec.simulation.elements : d.spec.instrument.rod.elements;
    const bool field = d.spec.simulation.collision == core::CollisionMethod::kDistanceField;
    TickCase c = MeasureTick(d, e, d.spec.simulation.model, runs, max_ticks, 1000.0, field);
    c.shipped = true;
    cases.push_back(c);
  }
  std::vector<BudgetCase> budget;
  std::vector<JitterCase> jitter;
  if (!options.ticks_only) {
    for (const ShippedScene& s : scenes) MeasureBudget(s, max_ticks, &budget);
    const double jitter_s = quick ? 0.5 : 5.0;
    jitter = {MeasureJitter(scenes[0], jitter_s, 0), MeasureJitter(scenes[0], jitter_s, 1)};
  }

  const TickCase* shipped_case = nullptr;
  for (const TickCase& c : cases)
    if (c.shipped) shipped_case = &c;
  // The 2.5x target compares the two models on the default scene at 20 elements, exact query.
  const TickCase* default_case = nullptr;
  for (const TickCase& c : cases)
    if (c.scene == scenes[0].name && c.elements == 20 && c.model == "linear" && c.rate_hz == 1000.0 && !c.field &&
        !c.shipped)
      default_case = &c;
  // The default scene's two models at the same element count and rate (the 2.5x target).
  const TickCase *linear_default = nullptr, *corot_default = nullptr;
  if (default_case != nullptr)
    for (const TickCase& c : cases)
      if (c.scene == default_case->scene && c.elements == default_case->elements &&
          c.rate_hz == default_case->rate_hz && !c.field && !c.shipped)
        (c.model == "linear" ? linear_default : corot_default) = &c;
  const std::vector<TickTarget> targets = EvaluateTargets(cases, linear_default, corot_default);

#ifdef PLIANT_HAVE_MUJOCO
  // ---- MuJoCo peer (issue 13, bench/mujoco_peer.h): the tube scenes at 20 elements, printed
  // ---- after the tables and added to the JSON as "mujoco_peer".
  std::vector<MujocoPeerScene> peer_scenes;
  for (const ShippedScene& s : scenes)
    if (IsMujocoPeerScene(s.name) && !options.ticks_only) peer_scenes.push_back({s.name, &s.loaded, &s.script});
  const MujocoPeerReport mujoco_peer = RunMujocoPeer(peer_scenes, quick);
  // ---- end MuJoCo peer
#endif

  if (json) {
    nlohmann::json j;
    j["cases"] = nlohmann::json::array();
    for (const TickCase& c : cases) {
      nlohmann::json e = {{"scene", c.scene}, {"elements", c.elements}, {"model", c.model},
                          {"collision", c.field ? "distance_field" : "exact"}, {"rate_hz", c.rate_hz},
                          {"p50_ns", c.p50_ns}, {"p99_ns", c.p99_ns}, {"max_ns", c.max_ns},
                          {"p99_fraction_of_tick", c.p99_ns / 1e6}, {"ticks", c.ticks},
                          {"collision_p50_ns", c.collision_p50_ns}, {"collision_p99_ns", c.collision_p99_ns},
                          {"solve_p50_ns", c.solve_p50_ns}, {"solve_p99_ns", c.solve_p99_ns},
                          {"contact_ticks", c.contact_ticks}, {"peak_force_n", c.peak_force_n}};
      if (!c.error.empty()) e["error"] = c.error;
      if (c.shipped) e["shipped_default"] = true;
      j["cases"].push_back(e);
    }
    j["budget"] = nlohmann::json::array();
    for (const BudgetCase& b : budget) {
      nlohmann::json e = {{"scene", b.scene}, {"model", b.model}, {"knob", b.knob}, {"value", b.value},
                          {"max_force_error_n", b.max_error_n}, {"rms_force_error_n", b.rms_error_n},
                          {"peak_force_n", b.peak_force_n}, {"p50_ns", b.p50_ns}, {"p99_ns", b.p99_ns}};
      if (!b.error.empty()) e["error"] = b.error;
      j["budget"].push_back(e);
    }
    nlohmann::json jit = nlohmann::json::object();
    for (const JitterCase& c : jitter) {
      nlohmann::json e = {{"seconds", c.seconds}, {"ticks", c.ticks}, {"sched_fifo", c.fifo},
                          {"period_jitter_p50_ns", c.jitter.p50_ns}, {"period_jitter_p99_ns", c.jitter.p99_ns},
                          {"period_jitter_max_ns", c.jitter.max_ns}, {"tick_cost_p99_ns", c.cost.p99_ns},
                          {"overruns", c.overruns}, {"warnings", c.warnings}};
      if (!c.error.empty()) e["error"] = c.error;
      jit[c.load == "idle" ? "idle" : "loaded"] = e;
    }
    j["jitter"] = jit;
    j["field_bakes"] = nlohmann::json::array();
    for (const FieldBake& b : bakes)
      j["field_bakes"].push_back({{"scene", b.scene}, {"seconds", b.at_load ? nlohmann::json(nullptr) : nlohmann::json(b.seconds)},
                                  {"baked_at_load", b.at_load}, {"voxel_m", b.voxel_m},
                                  {"band_m", b.band_m}, {"blocks", b.blocks}, {"samples", b.samples},
                                  {"bytes", b.bytes}});
    j["default_scene"] = scenes[0].name;
    if (shipped_case != nullptr) {
      j["target"] = {{"default_scene_p99_ns", shipped_case->p99_ns}, {"limit_ns", 50000},
                     {"met", shipped_case->p99_ns <= 50000}, {"model", shipped_case->model},
                     {"elements", shipped_case->elements},
                     {"collision", shipped_case->field ? "distance_field" : "exact"}};
    }
    j["issue13_targets"] = nlohmann::json::array();
    for (const TickTarget& t : targets)
      j["issue13_targets"].push_back({{"target", t.name}, {"value", t.value}, {"limit", t.limit},
                                      {"met", t.met}, {"worst_case", t.where}});
    for (std::size_t i = 0; i < targets.size(); ++i)
      if (!targets[i].error.empty()) j["issue13_targets"][i]["error"] = targets[i].error;
#ifdef PLIANT_HAVE_MUJOCO
    if (!options.ticks_only) j["mujoco_peer"] = MujocoPeerJson(mujoco_peer);  // MuJoCo peer (issue 13)
#endif
    out << j.dump(2) << "\n";
    return 0;
  }
  out << "Full tick (scripted stylus, virtual time; medians of " << runs << " runs of each demo script)\n";
  out << std::left << std::setw(21) << "scene" << std::setw(14) << "model" << std::right << std::setw(9)
      << "elements" << std::setw(7) << "Hz" << std::setw(11) << "p50 (us)" << std::setw(11) << "p99 (us)" << std::setw(11)
      << "max (us)" << std::setw(12) << "p99/tick" << std::setw(10) << "contact" << std::setw(16)
      << "collide p50/p99" << std::setw(14) << "solve p50/p99" << "\n";
  for (const TickCase& c : cases) {
    const std::string label = c.field ? (c.model == "corotational" ? std::string("corot") : c.model) + "+field" : c.model;
    out << std::left << std::setw(21) << (c.shipped ? c.scene + "*" : c.scene) << std::setw(14) << label
        << std::right << std::setw(9) << c.elements << std::setw(7) << static_cast<int>(c.rate_hz);
    if (!c.error.empty()) { out << "  error: " << c.error << "\n"; continue; }
    out << std::fixed << std::setprecision(1) << std::setw(11) << c.p50_ns / 1e3 << std::setw(11)
        << c.p99_ns / 1e3 << std::setw(11) << c.max_ns / 1e3 << std::setw(11) << std::setprecision(2)
        << 100.0 * c.p99_ns / 1e6 << "%" << std::setw(10) << c.contact_ticks << std::setprecision(1)
        << std::setw(9) << c.collision_p50_ns / 1e3 << "/" << std::left << std::setw(6)
        << c.collision_p99_ns / 1e3 << std::right << std::setw(7) << c.solve_p50_ns / 1e3 << "/"
        << std::left << std::setw(6) << c.solve_p99_ns / 1e3 << std::right << "\n";
  }
  out << "\nDistance-field bakes (PrepareDistanceFields, every closed body of the scene, one run)\n";
  for (const FieldBake& b : bakes) {
    out << std::left << std::setw(21) << b.scene << std::right << std::fixed << std::setprecision(2);
    if (b.at_load) out << "at load (LoadScene)  voxel ";
    else out << std::setw(7) << b.seconds << " s  voxel ";
    out << std::setprecision(3) << 1e3 * b.voxel_m << " mm  band " << 1e3 * b.band_m << " mm  " << b.blocks
        << " blocks  " << b.samples << " samples  " << std::setprecision(1) << b.bytes / 1e6 << " MB\n";
  }
  out << "\n";
  if (shipped_case != nullptr)
    out << "target: default scene " << scenes[0].name << " as shipped (" << shipped_case->model << ", "
        << shipped_case->elements << " el" << (shipped_case->field ? ", distance field" : "") << ") p99 "
        << shipped_case->p99_ns / 1e3 << " us <= 50 us: " << (shipped_case->p99_ns <= 50000 ? "PASS" : "MISS")
        << "\n";
  for (const TickTarget& t : targets)
    out << "target (issue 13): " << t.name << ": " << std::setprecision(t.ratio ? 2 : 1) << t.value
        << (t.ratio ? "x" : " us") << " (" << t.where << "): " << (t.met ? "PASS" : "MISS")
        << (t.error.empty() ? "" : " (did not run: " + t.error + ")") << "\n";
  if (options.ticks_only) return 0;
  out << "\nBudget approximations against a full update every tick, same poses (replayed)\n";
  out << std::left << std::setw(21) << "scene" << std::setw(20) << "knob" << std::right << std::setw(14)
      << "max |dF| (mN)" << std::setw(14) << "rms |dF| (mN)" << std::setw(12) << "peak (mN)" << std::setw(11)
      << "p50 (us)" << std::setw(11) << "p99 (us)" << "\n";
  for (const BudgetCase& b : budget) {
    out << std::left << std::setw(21) << b.scene << std::setw(20) << (b.knob + " " + std::to_string(b.value));
    if (!b.error.empty()) { out << "  error: " << b.error << "\n"; continue; }
    out << std::right << std::fixed << std::setprecision(3) << std::setw(14) << 1e3 * b.max_error_n
        << std::setw(14) << 1e3 * b.rms_error_n << std::setprecision(1) << std::setw(12) << 1e3 * b.peak_force_n
        << std::setw(11) << b.p50_ns / 1e3 << std::setw(11) << b.p99_ns / 1e3 << "\n";
  }
  out << "\nReal-time servo thread, scene " << scenes[0].name << ", simulated device\n";
  for (const JitterCase& c : jitter) {
    out << "  " << std::left << std::setw(18) << c.load;
    if (!c.error.empty()) { out << "error: " << c.error << "\n"; continue; }
    out << std::right << std::fixed << std::setprecision(1) << c.ticks << " ticks, jitter p50 "
        << c.jitter.p50_ns / 1e3 << " us, p99 " << c.jitter.p99_ns / 1e3 << " us, max " << c.jitter.max_ns / 1e3
        << " us, overruns " << c.overruns << (c.fifo ? ", SCHED_FIFO" : ", no SCHED_FIFO") << "\n";
  }
#ifdef PLIANT_HAVE_MUJOCO
  PrintMujocoPeer(mujoco_peer, out);  // MuJoCo peer (issue 13)
#endif
  return 0;
}

}  // namespace pliant::bench
