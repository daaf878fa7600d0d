#pragma once
/// \file scenario.h
/// A scenario is a scene (haptics/scene.h) plus an exercise: what the trainee must do (targets,
/// sites, a path to a working length), what they must not do (forbidden zones, forces over a
/// limit), the force band they should work in, a time limit, scoring weights and instructions per
/// language. Scenario files are JSON (docs/SCENARIOS.md); shipped ones are in assets/scenarios.
///
/// Design note. Zones are tested against what the servo tick already reports (ServoSample: the rod
/// tip and the strongest pressing contacts with object and triangle), never inside the tick. A
/// surface zone names a region of the anatomy's sidecar (per-triangle labels written next to the
/// STL by make_anatomy), optionally clipped by a box or sphere in the object's frame; the labels
/// are carried onto the loaded (baked) mesh once, at load, by matching each loaded triangle's
/// centroid to the nearest sidecar triangle (the bake may reorder or drop triangles). Volume zones
/// (sphere, box, tube around a polyline) are tested against the contact points or the rod tip.
/// Rejected: labelling contacts by the nearest sidecar triangle every tick (a BVH query per
/// contact per tick on the scorer's thread for what is a fixed map).
///
/// All geometry is in metres in the frame of the named scene object (its pose applies), or in the
/// world frame when `object` is empty.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "pliant/core/status.h"
#include "pliant/haptics/scene.h"

namespace pliant::curriculum {

/// Schema version this build reads and writes ("schema": 1).
constexpr int kScenarioSchemaVersion = 1;

/// The title in `language`, English when the scenario has none in it.
struct ScenarioSpec;
const std::string& ScenarioTitle(const ScenarioSpec& spec, const std::string& language);

/// Languages a scenario may carry instructions for; "en" is required.
constexpr std::array<const char*, 5> kScenarioLanguages = {"en", "de", "es", "fr", "zh_CN"};

/// The four exercise kinds.
enum class ExerciseType {
  kExploration,  ///< touch every target zone, stay under the force limit, avoid forbidden zones.
  kProbing,      ///< insert at each site with a force in the band; report the depth reached.
  kCanal,        ///< follow a path to working length; apical force and deviation penalised.
  kNavigation,   ///< reach a target zone through a lumen without exceeding the wall-force limit.
};
/// "exploration", "probing", "canal", "navigation".
const char* ExerciseTypeName(ExerciseType type);

/// A scenario's name, [a-z0-9_-]{1,64}: it is also its file name (the editor's, a pulled one's).
bool IsScenarioName(const std::string& name);

/// Shape of a zone.
enum class ZoneShape {
  kSurface,  ///< a labelled region of an object's surface (contacts on its triangles), optional clip.
  kSphere,   ///< a ball (centre, radius).
  kBox,      ///< an axis-aligned box in the object's frame (min, max).
  kTube,     ///< the points within `radius` of a polyline.
};
/// "surface", "sphere", "box", "tube".
const char* ZoneShapeName(ZoneShape shape);

/// What of the rod a volume zone is tested against.
enum class ZoneProbe {
  kContact,  ///< a pressing contact point lies in the zone (surface zones always use contacts).
  kTip,      ///< the rod tip lies in the zone (with or without contact).
};

/// A target or forbidden zone.
struct ZoneSpec {
  std::string name;            ///< unique among the scenario's zones ("mesial wall").
  ZoneShape shape = ZoneShape::kSurface;
  ZoneProbe probe = ZoneProbe::kContact;
  std::string object;          ///< scene object whose frame (and, for kSurface, mesh) it uses.
  std::string region;          ///< kSurface: region name of the object's sidecar ("floor").
  bool has_clip = false;       ///< kSurface: clipped by clip_min/clip_max (box) in the object frame.
  Eigen::Vector3d clip_min_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d clip_max_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d center_m = Eigen::Vector3d::Zero();  ///< kSphere centre (m).
  double radius_m = 0.0;       ///< kSphere / kTube radius (m), > 0.
  Eigen::Vector3d min_m = Eigen::Vector3d::Zero();     ///< kBox lower corner (m).
  Eigen::Vector3d max_m = Eigen::Vector3d::Zero();     ///< kBox upper corner (m).
  std::vector<Eigen::Vector3d> path_m;                 ///< kTube polyline, >= 2 points (m).
  double min_force_n = 0.02;   ///< a contact counts when its normal force is at least this (N).
  double dwell_s = 0.05;       ///< target zones: reached after this long inside, continuously (s).
};

/// A probing site (periodontal probing): the sulcus entry, the insertion direction and the
/// reference depth, in the object's frame.
struct ProbingSiteSpec {
  std::string name;            ///< "MB", "B", "DB", "DL", "L", "ML".
  std::string object;          ///< frame (empty: world).
  Eigen::Vector3d entry_m = Eigen::Vector3d::Zero();   ///< where the probe enters the sulcus (m).
  Eigen::Vector3d direction = -Eigen::Vector3d::UnitZ();  ///< unit insertion direction.
  double capture_radius_m = 1e-3;  ///< the tip counts as at this site within this lateral distance (m).
  double reference_depth_m = 0.0;  ///< the anatomy's sulcus depth (m), for the report; > 0.
  double min_depth_m = 0.5e-3;     ///< inserted at least this deep to count as probed (m).
};

/// A path to follow (canal, vessel): a polyline in the object's frame, the allowed deviation of
/// the tip from it and the working length measured along it from its first point.
struct PathSpec {
  std::string object;                        ///< frame (empty: world).
  std::vector<Eigen::Vector3d> points_m;     ///< >= 2 points (m).
  double deviation_limit_m = 0.5e-3;         ///< tip farther than this from the path is a deviation (m).
  double working_length_m = 0.0;             ///< kCanal: required arc length along the path (m), > 0.
  double working_length_tolerance_m = 0.5e-3;  ///< reached within this short of it (m).
};

/// Force rules (magnitude of the commanded handle force, N).
struct ForceSpec {
  double band_min_n = 0.0;     ///< lower edge of the working band (N), >= 0.
  double band_max_n = 1.0;     ///< upper edge (N), > band_min_n.
  double limit_n = 1.5;        ///< overshoot above this (N), >= band_max_n.
  /// kCanal: apical force limit (N) on the component of the handle force along the file's axis
  /// (file separation risk); 0: not used.
  double apical_limit_n = 0.0;
  double contact_threshold_n = 0.02;  ///< "in contact" for band-time accounting (N), >= 0.
};

/// Weights of the score components (>= 0, not all zero); names as in ScoreBreakdown.
struct ScoringWeights {
  double coverage = 40.0;
  double force_band = 20.0;
  double overshoot = 15.0;
  double forbidden = 15.0;
  double time = 5.0;
  double path = 0.0;
  double smoothness = 5.0;
};

/// Time rules.
struct TimeSpec {
  double target_s = 30.0;   ///< full time credit at or under this (s), > 0.
  double limit_s = 120.0;   ///< the exercise ends (aborted as over time) here; no time credit (s).
};

/// A parsed scenario. Plain data.
struct ScenarioSpec {
  std::string source;        ///< the scenario file's path (messages).
  int schema = kScenarioSchemaVersion;
  std::string name;          ///< file stem unless given.
  std::string title;         ///< short title for lists (English).
  /// The title in other languages (kScenarioLanguages but "en"): the file's "title" may be a
  /// string (English only) or an object {"en": ..., "de": ...} like "instructions".
  std::map<std::string, std::string> titles;
  std::string description;
  int difficulty = 1;        ///< 1 (easy) .. 5.
  ExerciseType type = ExerciseType::kExploration;
  std::string scene_path;    ///< resolved path of the scene file.
  haptics::SceneSpec scene;  ///< the parsed scene.
  std::vector<ZoneSpec> targets;
  std::vector<ZoneSpec> forbidden;
  std::vector<ProbingSiteSpec> sites;  ///< kProbing: >= 1.
  bool has_path = false;
  PathSpec path;                       ///< kCanal (required), kNavigation (optional).
  ForceSpec force;
  TimeSpec time;
  ScoringWeights weights;
  /// Reference values of the smoothness measure (log dimensionless jerk per movement, Hogan &
  /// Sternad 2009): full credit at or above `good`, none at or below `poor` (both < 0, good > poor).
  /// A single minimum-jerk reach measures -4.2 to -5.2 (2-50 mm in 1-2 s); the defaults fit exercises of compound
  /// movements (a reach, a press and a slide without a pause are one movement): the shipped
  /// scripts measure -16 to -23.
  double smoothness_good = -10.0;
  double smoothness_poor = -25.0;
  std::map<std::string, std::string> instructions;  ///< language -> text; "en" present.
  /// FNV-1a 64 of the scenario file's bytes followed by the scene file's bytes, 16 hex digits:
  /// changes whenever what the trainee is scored on changes.
  std::string content_hash;
  std::string content;       ///< the scenario file's text (stored in the database).
  std::string scene_content; ///< the scene file's text.
};

/// Parses the scenario file at `path`; its "scene" resolves against the file's directory (or
/// "@scenes/NAME" against the shipped scenes) and is parsed with haptics::ParseSceneFile. Unknown
/// and duplicate keys are errors; every message names the file, the line where known, the field
/// and the rule: `cavity.json:14: targets[2].region "flor" is not a region of object "crown"
/// (regions: outer, wall, floor)`. Zone objects must be scene objects; surface regions are checked
/// against the object's sidecar when the scene is loaded (LoadScenario). `out` is written only on
/// success. Never throws.
core::Status ParseScenarioFile(const std::string& path, ScenarioSpec* out);
/// Parses scenario text already read (with the scene text), for replay from the database: no file
/// is read except meshes later at load. `source` names it in messages.
core::Status ParseScenarioText(const std::string& text, const std::string& source,
                               const std::string& scene_text, const std::string& scene_source,
                               const std::string& base_dir, ScenarioSpec* out);

/// Directories searched for "@scenes/NAME" and "@scenarios/NAME": the shipped asset directories
/// (source tree assets/ as compiled in, or <exe>/../share/pliant), like haptics::SceneSearchPaths.
std::string ResolveScenarioPath(const std::string& reference);

/// A scenario with its scene loaded and its zones resolved on the loaded meshes.
struct LoadedScenario {
  ScenarioSpec spec;
  haptics::LoadedScene scene;
  /// Per scene object, per loaded triangle: the sidecar region index, -1 when unlabelled.
  std::vector<std::vector<int>> triangle_region;
  /// Per scene object: region names of its sidecar (index = label); empty without a sidecar.
  std::vector<std::vector<std::string>> region_names;
};

/// Loads the scene (haptics::LoadScene), reads each object's sidecar (the JSON next to its STL
/// with "region_names" and "regions"), carries the labels to the loaded triangles, and checks
/// every surface zone's object and region. Errors name the scenario, the zone and the rule. `out`
/// is written only on success. Never throws.
core::Status LoadScenario(const ScenarioSpec& spec, LoadedScenario* out);

}  // namespace pliant::curriculum
