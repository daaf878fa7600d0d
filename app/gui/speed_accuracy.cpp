// The speed/accuracy measurement (speed_accuracy.h): the standard probe, and `pliant tune`'s
// measurement (app/tune.h) over the panel's options.

#include "speed_accuracy.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "pliant/core/rod_model.h"

namespace pliant::app::gui {

using core::Status;

std::vector<ModelOption> StandardModelOptions(int min_elements, int collide_every, int newton_iterations) {
  std::vector<int> counts;
  if (min_elements > 5) counts.push_back(min_elements);
  for (const int e : {5, 10, 20, 40, 80}) {
    if (e >= min_elements && e != min_elements && counts.size() < 4) counts.push_back(e);
    if (e == min_elements && counts.empty()) counts.push_back(e);
  }
  std::vector<ModelOption> options;
  for (const int e : counts) {
    options.push_back(app::Normalized({e, core::ToolModelKind::kLinear, 1, collide_every, newton_iterations}));
    for (const int k : {1, 5, 20})
      options.push_back({e, core::ToolModelKind::kCorotational, k, collide_every, newton_iterations});
  }
  return options;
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
    // 1. The script: given, or the standard probe.
    haptics::StylusScript probe;
    const haptics::StylusScript* script = options.script;
    std::string what;
    if (script == nullptr) {
      if (Status s = StandardProbeScript(scene, &probe); !s.ok()) return s;
      script = &probe;
      what = "standard probe";
    } else {
      what = "script: " + script->source;
    }
    // 2. The options: given, or the standard ones at the scene's collision and Newton settings.
    app::TuneSettings settings;
    settings.script = script;
    settings.max_ticks = std::max<std::int64_t>(1, options.max_ticks);
    settings.runs = std::max(1, options.runs);
    settings.options = options.options;
    if (settings.options.empty()) {
      const app::TuneOption current = app::SceneOption(scene.spec);
      settings.options = StandardModelOptions(MinimumElements(scene.spec.instrument.rod), current.collide_every,
                                              current.newton_iterations);
    }
    // 3. `pliant tune`'s measurement.
    SpeedAccuracyResult result;
    const Status s = app::MeasureTune(scene, settings, &result, progress, cancel);
    result.script = what;
    *out = std::move(result);
    if (!s.ok()) return Status::Error("speed/accuracy: " + s.message());
    return Status::Ok();
  } catch (const std::exception& e) {
    return Status::Error(std::string("speed/accuracy: ") + e.what());
  }
}

}  // namespace pliant::app::gui
