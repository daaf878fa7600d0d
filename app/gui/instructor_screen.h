#pragma once
/// \file instructor_screen.h
/// The instructor screen: a scenario editor (import a mesh through the bake with a progress bar,
/// place target and forbidden zones by clicking on the surface, pick the instrument, set the
/// thresholds, weights and instructions per language, validate through the scenario parser,
/// preview with the virtual stylus, save) and the speed/accuracy panel (the measured tick cost of
/// every model option against its force error, speed_accuracy.h; "choose" writes an option into
/// the scene). The model is ScenarioEditor (scenario_editor.h); this file draws it and runs its
/// slow steps (bake, validate, save, measure) on one worker thread: while one runs the screen
/// shows its progress and Busy() is true.
///
/// UI-script actions (Screen::Act; errors name the action, the argument and the rule):
/// - new_scenario {name, mesh: path, units?: "mm"|"m"|"cm"|"um"|"in" (default mm, glTF m),
///                 instrument?: preset name (default dental_explorer),
///                 type?: "exploration"|"probing"|"canal"|"navigation" (default exploration)}
///     imports and bakes the mesh on the worker (progress bar), then loads the scene (Busy).
/// - open_scenario {name}: a catalogue scenario (ctx.scenarios); shipped ones are read-only
///     (save needs save_as). Loads it on the worker (Busy).
/// - add_zone {kind: "target"|"forbidden", shape?: "sphere" (default)|"surface",
///             pick_px?: [x, y] (ImGui px, as view_rect) | at_m?: [x, y, z] (world, m),
///             radius_m?: > 0 (default 0.001)}
///     a zone at the surface under the pixel (View3D::Pick) or at the surface point nearest to
///     at_m; a surface zone takes the picked triangle's region (the whole object without labels).
///     Its triangles are highlighted.
/// - remove_zone {index}: of targets then forbidden zones.
/// - set {field, value}: ScenarioEditor::Set's fields ("force.band_n" [lo, hi], "force.limit_n",
///     "time.target_s", "time.limit_s", "weights.NAME", "instrument", "title", "description",
///     "difficulty", "instructions.LANG", "model.elements", "model.corotational",
///     "model.refactor_every").
/// - validate {}: the scenario parser's verdict on the worker (Busy); annotated as "validation".
/// - save {} / save_as {name}: into ScenarioUserDir(ctx) (Busy), then ReloadScenarios; a shipped
///     name is refused.
/// - preview {} / stop_preview {}: a live run with the virtual stylus (LiveSession without a
///     database: nothing recorded); needs a validated scenario.
/// - stylus {position_m: [x, y, z]}: during a preview, the virtual stylus's wanted position (m).
/// - measure {max_ticks?: >= 100 (default 2000)}: the speed/accuracy table on the worker (Busy),
///     over the scenario's good script (assets/scripts/NAME-good.json) when there is one, else the
///     standard probe; the rows are StandardModelOptions for the instrument plus the scene's
///     current option when it is not among them.
/// - choose {row}: writes the model option of that table row into the scene (then re-validates).
///
/// Annotate keys: mode ("empty"|"editing"|"baking"|"loading"|"validating"|"saving"|"measuring"|
/// "preview"), scenario (name), read_only, zones (count), validation ("ok", the parser's error,
/// or "" before any validation), bake_progress (0..1), busy_progress (0..1), model ({elements,
/// model, refactor_every} of the scene now), table (rows with elements, model, refactor_every,
/// tick_cost_us_p50, fraction_of_tick, force_error_n, max_force_error_n, reference, error),
/// table_probe, table_rect and plot_rect [x, y, w, h] (ImGui px), view_rect, saved_path,
/// highlight_triangles (count), table_error (a failed or contact-free measurement); during a
/// preview also rod_nodes_px, tip_deflection_m, force_n and shape_tick, as the trainee screen.

namespace pliant::app::gui {
// MakeInstructorScreen() is declared in screen.h.
}  // namespace pliant::app::gui
