// ScenarioSpec -> scenario JSON text (scenario_writer.h): the inverse of the parser in
// scenario.cpp, key for key in the order docs/SCENARIOS.md lists them.

#include "pliant/curriculum/scenario_writer.h"

#include <cmath>
#include <nlohmann/json.hpp>

namespace pliant::curriculum {
namespace {

using Json = nlohmann::ordered_json;

// A number, or null when it is not finite (the parser then names the field).
Json Number(double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); }

Json Vec3(const Eigen::Vector3d& v) { return Json::array({Number(v.x()), Number(v.y()), Number(v.z())}); }

Json Polyline(const std::vector<Eigen::Vector3d>& points) {
  Json a = Json::array();
  for (const Eigen::Vector3d& p : points) a.push_back(Vec3(p));
  return a;
}

Json Zone(const ZoneSpec& z) {
  Json j;
  j["name"] = z.name;
  j["shape"] = ZoneShapeName(z.shape);
  if (!z.object.empty()) j["object"] = z.object;
  if (z.shape != ZoneShape::kSurface) j["probe"] = z.probe == ZoneProbe::kTip ? "tip" : "contact";
  switch (z.shape) {
    case ZoneShape::kSurface:
      if (!z.region.empty()) j["region"] = z.region;
      if (z.has_clip) j["clip"] = {{"min", Vec3(z.clip_min_m)}, {"max", Vec3(z.clip_max_m)}};
      break;
    case ZoneShape::kSphere:
      j["center"] = Vec3(z.center_m);
      j["radius"] = Number(z.radius_m);
      break;
    case ZoneShape::kBox:
      j["min"] = Vec3(z.min_m);
      j["max"] = Vec3(z.max_m);
      break;
    case ZoneShape::kTube:
      j["path"] = Polyline(z.path_m);
      j["radius"] = Number(z.radius_m);
      break;
  }
  j["min_force"] = Number(z.min_force_n);
  j["dwell"] = Number(z.dwell_s);
  return j;
}

}  // namespace

std::string WriteScenarioText(const ScenarioSpec& spec, const std::string& scene_ref) {
  const bool canal = spec.type == ExerciseType::kCanal;
  Json j;
  j["schema"] = spec.schema;
  j["name"] = spec.name;
  if (spec.titles.empty()) {
    j["title"] = spec.title;
  } else {
    Json titles = Json::object();
    titles["en"] = spec.title;
    for (const char* lang : kScenarioLanguages) {
      if (auto it = spec.titles.find(lang); it != spec.titles.end()) titles[lang] = it->second;
    }
    for (const auto& [lang, text] : spec.titles) {
      if (!titles.contains(lang)) titles[lang] = text;
    }
    j["title"] = titles;
  }
  if (!spec.description.empty()) j["description"] = spec.description;
  j["difficulty"] = spec.difficulty;
  j["type"] = ExerciseTypeName(spec.type);
  j["scene"] = scene_ref.empty() ? spec.scene_path : scene_ref;
  // Instructions in the order of kScenarioLanguages, then any other key the spec holds (the parser
  // names it as unknown).
  Json instructions = Json::object();
  for (const char* lang : kScenarioLanguages) {
    if (auto it = spec.instructions.find(lang); it != spec.instructions.end()) {
      instructions[lang] = it->second;
    }
  }
  for (const auto& [lang, text] : spec.instructions) {
    if (!instructions.contains(lang)) instructions[lang] = text;
  }
  j["instructions"] = instructions;
  // Force, time, weights, smoothness.
  Json force;
  force["band"] = Json::array({Number(spec.force.band_min_n), Number(spec.force.band_max_n)});
  force["limit"] = Number(spec.force.limit_n);
  if (canal) force["apical_limit"] = Number(spec.force.apical_limit_n);
  force["contact_threshold"] = Number(spec.force.contact_threshold_n);
  j["force"] = force;
  j["time"] = {{"target", Number(spec.time.target_s)}, {"limit", Number(spec.time.limit_s)}};
  const ScoringWeights& w = spec.weights;
  j["weights"] = {{"coverage", Number(w.coverage)},     {"force_band", Number(w.force_band)},
                  {"overshoot", Number(w.overshoot)},   {"forbidden", Number(w.forbidden)},
                  {"time", Number(w.time)},             {"path", Number(w.path)},
                  {"smoothness", Number(w.smoothness)}};
  j["smoothness"] = {{"good", Number(spec.smoothness_good)}, {"poor", Number(spec.smoothness_poor)}};
  // Zones, sites, path.
  if (!spec.targets.empty()) {
    Json a = Json::array();
    for (const ZoneSpec& z : spec.targets) a.push_back(Zone(z));
    j["targets"] = a;
  }
  if (!spec.forbidden.empty()) {
    Json a = Json::array();
    for (const ZoneSpec& z : spec.forbidden) a.push_back(Zone(z));
    j["forbidden"] = a;
  }
  if (!spec.sites.empty()) {
    Json a = Json::array();
    for (const ProbingSiteSpec& s : spec.sites) {
      Json site;
      site["name"] = s.name;
      if (!s.object.empty()) site["object"] = s.object;
      site["entry"] = Vec3(s.entry_m);
      site["direction"] = Vec3(s.direction);
      site["capture_radius"] = Number(s.capture_radius_m);
      site["reference_depth"] = Number(s.reference_depth_m);
      site["min_depth"] = Number(s.min_depth_m);
      a.push_back(site);
    }
    j["sites"] = a;
  }
  if (spec.has_path) {
    Json p;
    if (!spec.path.object.empty()) p["object"] = spec.path.object;
    p["points"] = Polyline(spec.path.points_m);
    p["deviation_limit"] = Number(spec.path.deviation_limit_m);
    if (canal) {
      p["working_length"] = Number(spec.path.working_length_m);
      p["working_length_tolerance"] = Number(spec.path.working_length_tolerance_m);
    }
    j["path"] = p;
  }
  // UTF-8 kept as is; invalid UTF-8 replaced rather than thrown.
  return j.dump(2, ' ', /*ensure_ascii=*/false, Json::error_handler_t::replace) + "\n";
}

std::string ScenarioSceneReference(const ScenarioSpec& spec) {
  const Json j = Json::parse(spec.content, nullptr, /*allow_exceptions=*/false);
  if (j.is_object() && j.contains("scene") && j["scene"].is_string()) {
    return j["scene"].get<std::string>();
  }
  return "";
}

}  // namespace pliant::curriculum
