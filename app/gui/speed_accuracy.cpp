// The speed/accuracy measurement (speed_accuracy.h): a reference run on the scripted device, then
// every model option replaying its poses, force compared tick by tick.

#include "speed_accuracy.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>

#include "pliant/core/rod_model.h"
#include "pliant/haptics/replay_device.h"
#include "pliant/haptics/scene_run.h"

namespace pliant::app::gui {
namespace {

using core::Status;

std::int64_t Median(std::vector<std::int64_t> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// The scene's run options with the option's model knobs; everything else as the scene says.
haptics::SceneRunOptions OptionRun(const haptics::LoadedScene& scene, const ModelOption& o) {
  haptics::SceneRunOptions run = haptics::DefaultRunOptions(scene.spec);
  run.realtime = false;
  run.client.adaptive_budget = false;
  run.client.simulation.model = o.model;
  run.client.simulation.elements = o.elements;
  run.client.simulation.refactor_every =
      o.model == core::ToolModelKind::kCorotational ? o.refactor_every : 1;
  return run;
}

}  // namespace

std::vector<ModelOption> StandardModelOptions(int min_elements) {
  std::vector<int> counts;
  if (min_elements > 5) counts.push_back(min_elements);
  for (const int e : {5, 10, 20, 40, 80}) {
    if (e >= min_elements && e != min_elements && counts.size() < 4) counts.push_back(e);
    if (e == min_elements && counts.empty()) counts.push_back(e);
  }
  std::vector<ModelOption> options;
  for (const int e : counts) {
    options.push_back({e, core::ToolModelKind::kLinear, 1});
    for (const int k : {1, 5, 20}) options.push_back({e, core::ToolModelKind::kCorotational, k});
  }
  return options;
}

int MinimumElements(const core::RodDef& rod) {
  for (int e = 1; e <= core::kMaxRodElements; ++e) {
    core::RodDef d = rod;
    d.elements = e;
    core::RodModel model;
    if (core::CompileRod(d, &model).ok()) return e;
  }
  return 0;
}

ModelOption ReferenceOption(const std::vector<ModelOption>& options) {
  ModelOption best{0, core::ToolModelKind::kCorotational, 1};
  bool found = false;
  for (const ModelOption& o : options) {
    if (o.model != core::ToolModelKind::kCorotational) continue;
    if (!found || o.elements > best.elements ||
        (o.elements == best.elements && o.refactor_every < best.refactor_every)) {
      best = o;
      found = true;
    }
  }
  if (!found) {
    // No co-rotational option: the co-rotational model at the most elements asked for.
    for (const ModelOption& o : options) best.elements = std::max(best.elements, o.elements);
    best.refactor_every = 1;
  }
  return best;
}

Status StandardProbeScript(const haptics::LoadedScene& scene, haptics::StylusScript* out) {
  // 1. The highest vertex of the anatomy, in the world.
  bool any = false;
  Eigen::Vector3d top = Eigen::Vector3d::Zero();
  for (const core::CollisionObject& obj : scene.objects) {
    if (obj.body == nullptr) continue;
    for (const Eigen::Vector3d& v : obj.body->mesh.vertices_m) {
      const Eigen::Vector3d w = obj.pose.rotation * v + obj.pose.position_m;
      if (!any || w.z() > top.z()) top = w;
      any = true;
    }
  }
  if (!any) return Status::Error(scene.spec.source + ": standard probe: the scene has no vertices");
  // 2. The instrument's lowest rest node with the stylus upright (stylus <- handle: the mount).
  core::RodDef rod = scene.spec.instrument.rod;
  if (scene.spec.simulation.elements > 0) rod.elements = scene.spec.simulation.elements;
  core::RodModel model;
  if (Status s = core::CompileRod(rod, &model); !s.ok()) {
    return Status::Error(scene.spec.source + ": standard probe: instrument: " + s.message());
  }
  const core::Pose& mount = scene.spec.instrument.mount;
  Eigen::Vector3d low = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < model.rest_position_m.size(); ++i) {
    const Eigen::Vector3d p = mount.rotation * model.rest_position_m[i] + mount.position_m;
    if (i == 0 || p.z() < low.z()) low = p;
  }
  // 3. Start 3 mm above, press down to 0.3 N, hold, lift back (metres, through the script parser).
  const Eigen::Vector3d start = top + Eigen::Vector3d(0, 0, 3e-3) - low;
  const nlohmann::json pos = {start.x(), start.y(), start.z()};
  const nlohmann::json doc = {
      {"schema", 1},
      {"description", "standard probe: press the highest vertex of the anatomy to 0.3 N"},
      {"units", "m"},
      {"start", {{"position", pos}, {"rotation", {1, 0, 0, 0}}}},
      {"segments",
       {{{"type", "press"}, {"direction", {0, 0, -1}}, {"force", 0.3}, {"speed", 0.01},
         {"hold", 0.5}, {"timeout", 1.5}},
        {{"type", "move"}, {"to", pos}, {"duration", 0.3}, {"interpolation", "smooth"}}}}};
  return haptics::ParseStylusScriptText(doc.dump(), "standard probe", out);
}

Status MeasureSpeedAccuracy(const haptics::LoadedScene& scene, const SpeedAccuracyOptions& options,
                            SpeedAccuracyResult* out, const std::function<void(double)>& progress,
                            const std::atomic<bool>* cancel) {
  try {
    SpeedAccuracyResult result;
    result.rate_hz = scene.spec.servo_rate_hz;
    std::vector<ModelOption> list =
        options.options.empty() ? StandardModelOptions(MinimumElements(scene.spec.instrument.rod))
                                : options.options;
    const ModelOption ref = ReferenceOption(list);
    if (std::find(list.begin(), list.end(), ref) == list.end()) list.push_back(ref);
    // 1. The script: given, or the standard probe.
    haptics::StylusScript probe;
    const haptics::StylusScript* script = options.script;
    if (script == nullptr) {
      if (Status s = StandardProbeScript(scene, &probe); !s.ok()) return s;
      script = &probe;
      result.probe = "standard probe";
    } else {
      result.probe = "script: " + script->source;
    }
    // 2. The reference run records poses and forces.
    std::vector<haptics::TimedPose> poses;
    std::vector<Eigen::Vector3d> forces;
    haptics::SceneRunOptions ref_run = OptionRun(scene, ref);
    ref_run.device = haptics::DeviceKind::kScripted;
    ref_run.max_ticks = std::max<std::int64_t>(1, options.max_ticks);
    ref_run.consumer = [&](const haptics::ServoSample& x) {
      haptics::TimedPose p;
      p.time_s = x.time_s;
      p.pose = x.pose;
      poses.push_back(p);
      forces.push_back(x.client_force_n);
      if (x.contacts > 0) ++result.reference_contact_ticks;
    };
    haptics::SceneRunResult ref_result;
    if (Status s = haptics::RunScene(scene, *script, ref_run, &ref_result); !s.ok()) {
      return Status::Error("speed/accuracy: reference run (" + std::to_string(ref.elements) +
                           " elements, co-rotational): " + s.message());
    }
    if (poses.empty()) return Status::Error("speed/accuracy: the reference run produced no ticks");
    for (const Eigen::Vector3d& f : forces) {
      result.reference_peak_force_n = std::max(result.reference_peak_force_n, f.norm());
    }
    result.ticks = static_cast<std::int64_t>(poses.size());
    // 3. Every option replays the poses.
    const double period_ns = 1e9 / result.rate_hz;
    const int runs = std::max(1, options.runs);
    for (size_t k = 0; k < list.size(); ++k) {
      if (cancel != nullptr && cancel->load()) {
        *out = std::move(result);
        return Status::Error("speed/accuracy: cancelled");
      }
      SpeedAccuracyRow row;
      row.option = list[k];
      row.reference = list[k] == ref;
      std::vector<std::int64_t> p50, p99;
      for (int r = 0; r < runs && row.error.empty(); ++r) {
        haptics::SceneRunOptions run = OptionRun(scene, list[k]);
        run.device = haptics::DeviceKind::kReplay;
        run.replay = poses;
        run.replay_interpolation = haptics::ReplayInterpolation::kHold;
        run.max_ticks = result.ticks;
        size_t i = 0;
        double max_e = 0.0, sum_sq = 0.0;
        run.consumer = [&](const haptics::ServoSample& x) {
          if (i < forces.size()) {
            const double e = (x.client_force_n - forces[i]).norm();
            max_e = std::max(max_e, std::isfinite(e) ? e : std::numeric_limits<double>::infinity());
            sum_sq += e * e;
          }
          ++i;
        };
        haptics::SceneRunResult rr;
        if (Status s = haptics::RunScene(scene, *script, run, &rr); !s.ok()) {
          row.error = s.message();
          break;
        }
        const haptics::DurationPercentiles d = rr.summary.tick_cost();
        p50.push_back(d.p50_ns);
        p99.push_back(d.p99_ns);
        row.max_force_error_n = max_e;
        row.force_error_n = i > 0 ? std::sqrt(sum_sq / static_cast<double>(i)) : 0.0;
      }
      row.tick_cost_p50_ns = Median(p50);
      row.tick_cost_p99_ns = Median(p99);
      row.fraction_of_tick = static_cast<double>(row.tick_cost_p50_ns) / period_ns;
      if (row.reference) result.reference_row = static_cast<int>(result.rows.size());
      result.rows.push_back(row);
      if (progress) progress(static_cast<double>(k + 1) / static_cast<double>(list.size()));
    }
    *out = std::move(result);
    return Status::Ok();
  } catch (const std::exception& e) {
    return Status::Error(std::string("speed/accuracy: ") + e.what());
  }
}

}  // namespace pliant::app::gui
