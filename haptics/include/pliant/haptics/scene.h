#pragma once
/// \file scene.h
/// The scene file: a human-editable JSON document naming the instrument, its mount in the stylus,
/// the objects, the device and the servo rate; parsed into a SceneSpec (author), then loaded into a
/// LoadedScene (meshes read and baked, bodies built). Only this file's code touches scene text and
/// mesh files; the tick uses the loaded result.
///
/// Format (docs/SCENES.md is the full reference). Every key is checked; unknown keys, wrong types,
/// non-finite and out-of-range values are errors; a message names the file, the line of the value
/// (json_source_map.h), the field and the rule: `molar.json:12: objects[0].contact.stiffness must
/// be a finite number > 0 (got -5)`. Lengths in metres, forces in newtons, everything SI except a
/// raw mesh file's own "units".
///
///   {
///     "schema": 1,                                             // required
///     "name": "cavity_molar", "description": "...", "default": true,
///     "instrument": {"preset": "dental_explorer"}              // exactly one of preset,
///                 | {"rod": {shape, section, material, elements, torsion}}  // rod (keys of
///                 | {"config": "rods/x.json"},                 // `pliant rod`) or config (a
///                   + "description", "elements": N,            // rod config file, only its rod
///                     "mount": {"position": [m], "rotation": [w,x,y,z]}},   // is used)
///     "objects": [{"name": "crown",                            // unique
///                  "mesh": "@anatomy/molar_crown.stl" | "relative/or/absolute/path",
///                  "units": "m"|"mm"|"cm"|"um"|"in",           // raw meshes only
///                  "holes": "fill"|"open", "max_triangles": N, // raw meshes only
///                  "pose": {"position": [m], "rotation": [w,x,y,z]},
///                  "contact": {"stiffness": N/m (required), "damping": N s/m,
///                              "mu_static": ., "mu_dynamic": .}}],   // required, non-empty
///     "device": {"type": "simulated"|"scripted"|"phantom",
///                "limits": {"workspace_min": [m], "workspace_max": [m], "peak_force": N,
///                           "continuous_force": N, "max_stiffness": N/m, "max_damping": N s/m,
///                           "nominal_rate_hz": Hz, "position_resolution": m,
///                           "torque_output": bool, "peak_torque": N m},
///                "hand": {"stiffness": N/m, "damping": N s/m},
///                "tip_mass": kg, "backdrive_friction": N},
///     "servo": {"rate_hz": 500..10000},
///     "simulation": {"model": "linear"|"corotational",
///                    "solver": "block_cholesky"|"band_lu"|"dense_lu", "elements": N,
///                    "collide_every": k, "refactor_every": k, "newton_iterations": n,
///                    "margin": m, "max_contacts": n, "scheme": "implicit"|"staggered",
///                    "tangential_stiffness_ratio": r,
///                    "collision": "exact"|"distance_field",  // default exact
///                    "field_voxel": m,  // distance_field only: grid spacing, default 1e-4
///                    "force_shading": bool,  // exact contacts on smooth walls: interpolated
///                                            // normals (rod_collision.h note 9), default false
///                    "filter": {"type": "none"|"linear"|"slew"|"critically_damped",
///                               "interpolation_ticks": N | "max_change_per_tick": N |
///                               "natural_frequency_hz": Hz},
///                    "accuracy": {"rms_force_error": (0, 1],       // target, default 0.05
///                                 "measured_rms_force_error": x,   // written by `pliant tune`
///                                 "measured_tick_p50_us": us, "measured_tick_p99_us": us,
///                                 "reference_elements": N,
///                                 "tuned": "text"}}
///   }
///
/// Mesh paths are relative to the scene file's directory; "@anatomy/NAME" names the procedural
/// anatomy generated at build time (found through SceneSearchPaths). A mesh file must exist when
/// the scene is parsed; a file that starts with the baked-mesh magic (baked_mesh.h) is a baked
/// file whatever its name, anything else must be .stl, .obj, .ply, .gltf or .glb (default units
/// as `pliant bake`: mm, glTF m). Stiffnesses above the device's max_stiffness are accepted here:
/// the servo loop clamps what it renders and reports it.
///
/// Design note. Parse and load are separate steps (author -> compile, STYLE.md): ParseScene*
/// validates everything that text can get wrong, opens nothing but the mesh's first bytes, and
/// is cheap enough for a file list in the GUI; LoadScene does the seconds of import and bake.
/// The rejected alternative, loading meshes while parsing, would make a scene browser bake every
/// mesh and would mix text errors with mesh errors.

#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "pliant/core/contact_material.h"
#include "pliant/core/force_filter.h"
#include "pliant/core/linear_rod.h"
#include "pliant/core/rod_collision.h"
#include "pliant/core/rod_model.h"
#include "pliant/core/rod_solution.h"
#include "pliant/core/status.h"
#include "pliant/core/tool_step.h"
#include "pliant/haptics/device.h"

namespace pliant::haptics {

/// The instrument: a rod and where it is clamped in the stylus.
struct InstrumentSpec {
  std::string preset;       ///< preset name (instrument_preset.h) or empty for an explicit rod.
  std::string description;  ///< one line for the UI (the preset's or rod config's unless given).
  core::RodDef rod;         ///< the rod, handle frame (m, Pa).
  /// stylus <- handle: the clamp's pose in the stylus frame (m). Identity = clamped at the stylus origin.
  core::Pose mount;
};

/// One object of the scene.
struct SceneObjectSpec {
  std::string name;            ///< unique within the scene.
  std::string mesh_path;       ///< resolved absolute path of the mesh (raw or baked).
  bool baked = false;          ///< true: baked file (by its magic; LoadBakedMesh); false: import + bake.
  double unit_scale_m = 1.0;   ///< metres per file unit (raw meshes; "mm" = 1e-3).
  bool fill_holes = true;      ///< raw meshes: fill holes (closed) or keep them open (one-sided).
  int max_triangles = 0;       ///< raw meshes: simplify to this budget, 0 = keep.
  core::Pose pose;             ///< world <- object (m).
  core::ContactMaterial material;
};

/// Simulated device and the virtual hand driving it.
struct DeviceSpec {
  DeviceKind kind = DeviceKind::kSimulated;
  DeviceLimits limits;                       ///< a parsed scene starts from PhantomDesktopLimits().
  double hand_stiffness_n_per_m = 300.0;     ///< virtual hand spring toward the script (N/m), > 0.
  double hand_damping_n_s_per_m = 4.0;       ///< virtual hand damper (N s/m), >= 0.
  double tip_mass_kg = 0.045;                ///< apparent mass at the stylus tip (kg), > 0.
  double backdrive_friction_n = 0.06;        ///< Coulomb backdrive friction (N), >= 0.
};

/// The scene's accuracy target and what `pliant tune` measured when it chose the simulation
/// settings (app/tune.h; docs/SCENES.md). Errors are relative to the rms handle force of the
/// scene's converged reference (co-rotational, elements doubled until the force changes < 1 %).
struct SceneAccuracySpec {
  /// Target: rms over ticks of |F - F_reference| / rms |F_reference|, in (0, 1]. Default 5 %.
  double rms_force_error = 0.05;
  /// Measured by `pliant tune --write` (NaN / 0 / empty when the file does not say):
  double measured_rms_force_error = std::numeric_limits<double>::quiet_NaN();  ///< same ratio, >= 0.
  double measured_tick_p50_us = std::numeric_limits<double>::quiet_NaN();      ///< tick cost (us), >= 0.
  double measured_tick_p99_us = std::numeric_limits<double>::quiet_NaN();      ///< its p99 (us), >= 0.
  int reference_elements = 0;  ///< elements of the converged reference, 0 = not given.
  std::string tuned;           ///< when and by what the settings were chosen (free text).
};

/// A parsed scene. Plain data.
struct SceneSpec {
  std::string source;        ///< the scene file's path (for messages).
  std::string name;          ///< scene name (file stem unless given).
  std::string description;
  bool is_default = false;   ///< "default": true.
  InstrumentSpec instrument;
  std::vector<SceneObjectSpec> objects;
  DeviceSpec device;
  double servo_rate_hz = 1000.0;   ///< 500..10000 Hz.
  /// Model, solver, filter, budget knobs. Parsed field by field here (ranges in docs/SCENES.md);
  /// filter.dt_s = 1 / servo_rate_hz. ToolStep::Create validates it again.
  core::ToolStepDef simulation;
  /// simulation.accuracy: the target of `pliant tune` and its last measurement.
  SceneAccuracySpec accuracy;
};

/// Directories searched for "@anatomy/NAME" mesh references, in order: those given to
/// AddSceneSearchPath (last added first), then the environment variable PLIANT_ANATOMY_DIR when
/// set, then <directory of /proc/self/exe>/../assets/anatomy (the build tree: build/bin ->
/// build/assets/anatomy). Thread-safe.
std::vector<std::string> SceneSearchPaths();
/// Adds a directory searched first for "@anatomy/" references (tests, the app); adding one twice
/// keeps one entry. Thread-safe.
void AddSceneSearchPath(const std::string& dir);

/// Parses the scene file at `path` (relative meshes resolve against its directory). Errors name
/// the file, the line where known, the field and the rule:
/// `molar.json:12: objects[0].contact.stiffness must be a finite number > 0 (got -5)`.
/// `out` is written only on success. Never throws.
core::Status ParseSceneFile(const std::string& path, SceneSpec* out);
/// Parses scene text; `source` names it in messages and `base_dir` resolves relative mesh paths.
core::Status ParseSceneText(const std::string& text, const std::string& source,
                            const std::string& base_dir, SceneSpec* out);

/// Meshes of a scene, loaded and built for collision.
struct LoadedScene {
  SceneSpec spec;
  std::vector<std::unique_ptr<core::CollisionBody>> bodies;  ///< one per object.
  std::vector<core::CollisionObject> objects;  ///< bodies with pose and material (pointers into bodies).
  std::vector<int> triangles;                  ///< per object, after baking.
  /// Distance fields of the closed bodies (PrepareDistanceFields), one per body or none; objects'
  /// `field` point into them.
  std::vector<std::unique_ptr<core::DistanceField>> fields;
  core::DistanceFieldOptions field_options;  ///< what `fields` were baked with (the band widened).
};

/// Bakes the distance field of every closed body of `scene` with `options`, its band widened to the
/// scene instrument's contact reach (core::FieldOptionsForRod, with the scene's margin), once: a
/// second call with the same options does nothing; other options re-bake. Points the objects at
/// the fields, so that
/// every tool step made from the scene shares one bake. LoadScene calls it when the scene's
/// simulation asks for "collision": "distance_field". Errors name the scene and the object; on
/// error `scene` keeps its former fields. Allocates; about 1.7 s for the canal tooth at 0.1 mm.
core::Status PrepareDistanceFields(const core::DistanceFieldOptions& options, LoadedScene* scene);

/// Loads every object of `spec`: a baked file through LoadBakedMesh (it must hold one body); a raw
/// one through ImportMesh (merged into one mesh, spec units), BakeMesh (holes filled or left open,
/// max_triangles) and MakeCollisionBody (closed as the bake found it). Errors name the scene file,
/// the object and the mesh: `s.json: objects[1] ("gingiva"): mesh /x/g.stl: ...`. `out` is
/// written only when every object loaded (nothing partial). Allocates; seconds for a raw mesh of
/// 10^4 triangles (the bake). Never throws.
core::Status LoadScene(const SceneSpec& spec, LoadedScene* out);

}  // namespace pliant::haptics
