#pragma once
/// \file scene.h
/// The scene file: a human-editable JSON document naming the instrument, its mount in the stylus,
/// the objects, the device and the servo rate; parsed into a SceneSpec (author), then loaded into a
/// LoadedScene (meshes read and baked, bodies built). Only this file's code touches scene text and
/// mesh files; the tick uses the loaded result.
///
/// Format (see docs/SCENES.md for the full reference; every key is checked, unknown keys are
/// errors, messages name the file, the line where the parser knows it, and the field):
///
///   {
///     "schema": 1,
///     "name": "molar_cavity", "description": "...", "default": true,
///     "instrument": {"preset": "dental_explorer"}            // or
///                   {"rod": { ...rod config keys of `pliant rod`... }}  // or
///                   {"config": "path/to/rod.json"},
///                   + optional "elements": N, "mount": {"position": [..], "rotation": [w,x,y,z]},
///     "objects": [{"name": "crown", "mesh": "anatomy/molar_crown.stl" | "x.pbk",
///                  "units": "mm", "pose": {"position": [..], "rotation": [w,x,y,z]},
///                  "contact": {"stiffness": 2000, "damping": 0.5, "mu_static": 0.3,
///                              "mu_dynamic": 0.2},
///                  "holes": "fill" | "open", "max_triangles": N}],
///     "device": {"type": "simulated" | "scripted" | "phantom",
///                "limits": {...DeviceLimits keys, SI...},
///                "hand": {"stiffness": 300, "damping": 4}},
///     "servo": {"rate_hz": 1000},
///     "simulation": {"model": "linear" | "corotational", "solver": ..., "filter": ...,
///                    "collide_every": 1, "refactor_every": 1, "newton_iterations": 2}
///   }
///
/// Mesh paths are relative to the scene file's directory; "@anatomy/NAME" names the procedural
/// anatomy generated at build time (build/assets/anatomy, found through SceneSearchPaths).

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
  std::string description;  ///< one line for the UI.
  core::RodDef rod;         ///< the rod, handle frame (m, Pa).
  /// stylus <- handle: the clamp's pose in the stylus frame (m). Identity = clamped at the stylus origin.
  core::Pose mount;
};

/// One object of the scene.
struct SceneObjectSpec {
  std::string name;            ///< unique within the scene.
  std::string mesh_path;       ///< resolved absolute path of the mesh (raw or baked).
  bool baked = false;          ///< true: a baked file (LoadBakedMesh); false: import + bake.
  double unit_scale_m = 1.0;   ///< metres per file unit (raw meshes; "mm" = 1e-3).
  bool fill_holes = true;      ///< raw meshes: fill holes (closed) or keep them open (one-sided).
  int max_triangles = 0;       ///< raw meshes: simplify to this budget, 0 = keep.
  core::Pose pose;             ///< world <- object (m).
  core::ContactMaterial material;
};

/// Simulated device and the virtual hand driving it.
struct DeviceSpec {
  DeviceKind kind = DeviceKind::kSimulated;
  DeviceLimits limits;                       ///< defaults: PhantomDesktopLimits().
  double hand_stiffness_n_per_m = 300.0;     ///< virtual hand spring toward the script (N/m), > 0.
  double hand_damping_n_s_per_m = 4.0;       ///< virtual hand damper (N s/m), >= 0.
  double tip_mass_kg = 0.045;                ///< apparent mass at the stylus tip (kg), > 0.
  double backdrive_friction_n = 0.06;        ///< Coulomb backdrive friction (N), >= 0.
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
  core::ToolStepDef simulation;    ///< model, solver, filter, budget knobs.
};

/// Directories searched for "@anatomy/NAME" mesh references, in order (the build tree's
/// assets/anatomy next to the executable, then PLIANT_ANATOMY_DIR when set).
std::vector<std::string> SceneSearchPaths();
/// Adds a directory searched first for "@anatomy/" references (tests, the app).
void AddSceneSearchPath(const std::string& dir);

/// Parses the scene file at `path`. Errors name the file, the line where known, the field and the
/// rule: `molar.json:12: objects[0].contact.stiffness must be > 0 (got -5)`.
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
};

/// Loads and bakes every object of `spec` (errors name the scene file, the object and the mesh).
core::Status LoadScene(const SceneSpec& spec, LoadedScene* out);

}  // namespace pliant::haptics
