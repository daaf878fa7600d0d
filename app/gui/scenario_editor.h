#pragma once
/// \file scenario_editor.h
/// The editable model behind the instructor's scenario editor: a scenario (curriculum::ScenarioSpec)
/// and the scene it runs in (the scene file as a JSON document), the baked mesh of a newly
/// imported anatomy, and the last validation. No ImGui here: the instructor screen draws it and
/// its tests drive it directly.
///
/// Design note. Validation is the real parser: the scenario is written to text
/// (curriculum::WriteScenarioText), the scene document dumped, and both go through
/// curriculum::ParseScenarioText and curriculum::LoadScenario; their message is the verdict. The
/// editor therefore never checks a value itself: a band with min > max is stored and the parser
/// names `force.band[1]`. The scene stays a JSON document rather than a SceneSpec written back:
/// the editor changes a few keys (instrument preset, simulation model, elements, refactor
/// interval) and everything else (rod, mount, contact, device, filter) keeps the author's text.
///
/// Files. While authoring, a new mesh lives baked in a private staging folder laid out as the
/// saved result will be; Save writes into the user's scenario folder (ScenarioUserDir):
///   DIR/NAME.json                 the scenario ("scene": "scenes/NAME.json")
///   DIR/scenes/NAME.json          its scene, when new or changed (else the original is named)
///   DIR/scenes/MESH.pbk           the baked mesh of an imported anatomy
/// each through a temporary file in the same folder and a rename (a file is complete or absent),
/// meshes first and the scenario last, so a scenario never names a file that is not there.
/// Scenes live in a subfolder because the app lists every .json of DIR as a scenario.
///
/// Threads: one thread at a time (the screen runs Import/Validate/Save on its worker and does not
/// touch the editor meanwhile).

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "pliant/core/baked_mesh.h"
#include "pliant/core/status.h"
#include "pliant/curriculum/scenario.h"
#include "speed_accuracy.h"

namespace pliant::app::gui {

/// Imports `path` (STL/OBJ/PLY/glTF; `units` "m", "mm", "cm", "um", "in", empty: mm, glTF m) and
/// bakes it into one closed-or-open body, as `pliant bake` does (merged bodies, holes filled).
/// `progress` (may be empty) gets (fraction in [0, 1], stage). Errors name the file. Never throws.
/// How an imported scan is turned before it is baked (issue 15, item 9: a scan that lay
/// sideways could not be re-oriented). First `occlusal_up`: the mesh's principal axes (vertex
/// covariance) with the axis of least spread, a molar or premolar crown's height, turned to +z
/// (the editor's up: it places the mesh's top under the device origin), its sign so that the
/// vertices' centroid lies above the box centre (a scan is densest on its occlusal surface);
/// then the rotations about x, y and z of `rotate_deg` (degrees, in that order). Both about the
/// mesh's bounding-box centre.
struct MeshOrientation {
  bool occlusal_up = false;
  Eigen::Vector3d rotate_deg = Eigen::Vector3d::Zero();
};
/// The rotation `orientation` gives `mesh` (identity for the default).
Eigen::Matrix3d OrientationRotation(const core::TriangleMesh& mesh, const MeshOrientation& orientation);

/// What an import would give, shown before the bake: the size after the orientation (m), the
/// triangles, the rotation, and a units warning when the mesh is implausibly small or large for
/// anatomy (largest extent outside 1 mm .. 300 mm in the chosen units).
struct MeshInspection {
  Eigen::Vector3d extent_m = Eigen::Vector3d::Zero();
  int triangles = 0;
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  std::string units_warning;  ///< empty when the size is plausible.
};
core::Status InspectMesh(const std::string& path, const std::string& units, const MeshOrientation& orientation,
                         MeshInspection* out);

core::Status ImportAndBakeMesh(const std::string& path, const std::string& units,
                               const std::function<void(double, const char*)>& progress,
                               core::BakedMesh* out, const MeshOrientation& orientation = MeshOrientation());

/// Metres per unit for the unit names a scene accepts; 0 for an unknown name.
double MeshUnitScale(const std::string& units);

/// A zone placed on the surface: which object and triangle, where (world, m).
struct ZonePlacement {
  int object = -1;                                    ///< scene object index.
  int triangle = -1;                                  ///< triangle of its loaded mesh.
  Eigen::Vector3d point_m = Eigen::Vector3d::Zero();  ///< world (m).
};

class ScenarioEditor {
 public:
  ScenarioEditor();
  ~ScenarioEditor();
  ScenarioEditor(const ScenarioEditor&) = delete;
  ScenarioEditor& operator=(const ScenarioEditor&) = delete;

  /// Starts a new scenario `name` ([a-z0-9_-]{1,64}) around a baked mesh (ImportAndBakeMesh): one
  /// scene object "anatomy" placed so its bounding box's top centre is 5 mm under the device
  /// origin, enamel-like contact (1400 N/m), instrument preset `instrument` (empty:
  /// dental_explorer), exercise `type`, the scenario defaults, English instructions. The mesh is
  /// saved into a private staging folder. Errors name the argument.
  core::Status CreateNew(const std::string& name, const core::BakedMesh& mesh,
                         const std::string& instrument, curriculum::ExerciseType type);
  /// Opens an existing scenario file (parsed by ParseScenarioFile); `read_only`: a shipped one
  /// (Save needs a new name). Does not load it: call Validate.
  core::Status Open(const std::string& path, bool read_only);

  bool has_scenario() const { return has_scenario_; }
  bool read_only() const { return read_only_; }
  const std::string& name() const { return spec_.name; }
  /// The scenario as edited (its scene fields are those of the last successful validation).
  curriculum::ScenarioSpec& spec() { return spec_; }
  const curriculum::ScenarioSpec& spec() const { return spec_; }
  /// The scene document as edited.
  const nlohmann::ordered_json& scene_document() const { return scene_doc_; }

  /// Sets one field (the instructor screen's "set" action): "force.band_n" [lo, hi],
  /// "force.limit_n", "time.target_s", "time.limit_s", "weights.NAME", "title", "description",
  /// "difficulty", "instructions.LANG" (empty text removes it), "instrument" (a preset name),
  /// "model.elements", "model.corotational" (bool), "model.refactor_every". Only the type of the
  /// value is checked here (a number, a string, ...); its rules are the parser's (Validate).
  core::Status Set(const std::string& field, const nlohmann::json& value);
  /// Writes a model option into the scene's "simulation" (model, elements, refactor_every).
  void ApplyModelOption(const ModelOption& option);
  /// The scene's current model option (simulation keys, else the instrument's elements).
  ModelOption CurrentModelOption() const;

  /// Adds a target (`target`) or forbidden zone at a surface point of the last validated scenario:
  /// a sphere of `radius_m` at the point (in the object's frame), or a surface zone of the picked
  /// triangle's region (the whole object when its mesh has no region labels). Needs loaded().
  core::Status AddZone(bool target, curriculum::ZoneShape shape, const ZonePlacement& at,
                       double radius_m);
  /// The surface point of loaded() nearest to `world_m` (by triangle centroid), for zones placed
  /// by coordinates. False without a loaded scenario.
  bool NearestSurface(const Eigen::Vector3d& world_m, ZonePlacement* out) const;
  /// Removes zone `index` of targets followed by forbidden.
  core::Status RemoveZone(int index);
  int zone_count() const {
    return static_cast<int>(spec_.targets.size() + spec_.forbidden.size());
  }
  /// Triangles of loaded() that zone `index` covers (surface zones: its region's; volume zones:
  /// those with a centroid inside a sphere), for the view's highlight; object -1 when none.
  void ZoneTriangles(int index, int* object, std::vector<int>* triangles) const;

  /// A problem of the form, in its own words (issue 15, item 10): `field` is the Set() field it
  /// belongs to ("force.band_n", "time.limit_s", "weights", "zones", "title", "instructions.en"),
  /// `msgid` an English sentence (N_) that the UI translates, `value` the value as entered.
  struct FormProblem {
    std::string field;
    const char* msgid = "";
    std::string value;
  };
  /// Every problem of the thresholds, weights, zones, title and instructions at once (the
  /// parser stops at the first and names a file the instructor never saw). Empty when the form
  /// is complete; what it does not check is left to Validate.
  std::vector<FormProblem> CheckForm() const;
  /// The force band (N) and limit a new scenario starts with for `preset`: the working band of
  /// the shipped exercise with that instrument (a generic 0.1-0.6 N / 1 N for other presets).
  static void TypicalForceBand(const std::string& preset, double* band_min_n, double* band_max_n, double* limit_n);

  /// The scenario text as it would be saved now, and the scene text.
  std::string ScenarioText() const;
  std::string SceneText() const;

  /// Runs the texts through ParseScenarioText and LoadScenario. On success the parsed spec
  /// replaces spec() and the loaded scenario becomes pending (TakeLoaded). Returns the parser's
  /// status (its message is what the screen shows). Seconds for raw meshes (the bake).
  core::Status Validate();
  /// The status of the last Validate (Ok before the first is "not validated": see validated()).
  const core::Status& validation() const { return validation_; }
  bool validated() const { return validated_; }
  /// Hands over the scenario loaded by the last successful Validate (null when none is new); the
  /// editor keeps a reference as loaded().
  std::shared_ptr<const curriculum::LoadedScenario> TakeLoaded();
  const curriculum::LoadedScenario* loaded() const { return loaded_.get(); }

  /// Validates, then saves into `dir` as `name` (empty: the current name) as the file comment
  /// says. A read-only scenario needs a different name. `saved_path` gets the scenario's path.
  core::Status Save(const std::string& dir, const std::string& name, std::string* saved_path);

 private:
  std::string SceneFileRef() const;          // the scenario's "scene" value
  std::string SceneStagingPath() const;      // the scene's path while authoring
  void MarkSceneChanged();

  bool has_scenario_ = false;
  bool read_only_ = false;
  curriculum::ScenarioSpec spec_;
  nlohmann::ordered_json scene_doc_;
  bool scene_changed_ = false;     // the scene must be written (new or edited)
  std::string original_scene_ref_; // the opened scenario's "scene" value
  std::string original_dir_;       // the opened scenario's folder
  std::string staging_dir_;        // private folder (new meshes), removed with the editor
  std::vector<std::string> new_meshes_;  // file names in staging_dir_/scenes to save
  core::Status validation_;
  bool validated_ = false;
  std::shared_ptr<const curriculum::LoadedScenario> loaded_;
  std::shared_ptr<const curriculum::LoadedScenario> pending_;
};

}  // namespace pliant::app::gui
