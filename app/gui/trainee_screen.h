#pragma once
/// \file trainee_screen.h
/// The trainee screen: pick (or create) the trainee, pick an exercise from the catalogue (title,
/// type, difficulty, description), read its instructions in the UI language (English when the
/// scenario has none in it), run it with the 3D view, the virtual stylus, a vertical force gauge
/// (the exercise's band shaded, its limit as a line, the current force), a timer (elapsed /
/// target / limit) and progress counters (targets touched, sites probed, depth reached), then see
/// the score with its breakdown, the events and the learning curve over the earlier attempts, and
/// open the attempt in the review screen. Runs go through LiveSession (live_session.h): scored and
/// recorded in the trainee database as `pliant run --trainee` records them.
///
/// Phases: "pick" (no exercise chosen) -> "instructions" (the exercise loaded: its meshes and
/// zones in the view) -> "running" -> "result" -> back to "instructions" (Try again) or "pick".
///
/// UI-script actions (Screen::Act; /work/actions.md "trainee"). Errors name the action, the
/// argument and the rule.
///  - select_trainee {name: string, cohort?: string}: find or add the trainee
///    (Database::FindOrAddTrainee; name 1..100 characters, no control characters) and make it
///    ctx.trainee / ctx.trainee_id / ctx.cohort.
///  - select_scenario {name: string}: a catalogue entry (ctx.scenarios) by name; loads its meshes
///    on a worker thread (Busy() until loaded) and shows its instructions. Not while running.
///  - start {script?: "@scripts/NAME.json" | NAME | path, speed?: number > 0 (default 1)}: with a
///    trainee and an exercise chosen. No script: interactive (virtual stylus, real time); with one:
///    the script in virtual time paced at `speed` x real time (speed is refused without a script).
///    Busy() until the run ended and its result is shown. Waits for a pending load first.
///  - stylus {position_m: [x, y, z], rotation?: 9 numbers, row-major, a rotation within 1e-6}:
///    interactive runs: the virtual stylus's wanted pose (world, m); without rotation the current
///    one is kept. The target follows it rate-limited (VirtualStylus) on the next frames.
///  - finish {}: ends the running attempt (LiveSession::RequestStop); the result follows.
///  - show_result {}: the last attempt's result (when there is one). back {}: result ->
///    instructions, instructions -> pick.
/// Keyboard: Esc stops a running attempt (as Finish).
///
/// Annotate() keys (ImGui px, y down from the top left; ImGui px == framebuffer px here):
///  phase ("pick" | "instructions" | "running" | "result"), scenario (name, "" when none),
///  trainee (name, "" when none), view_rect [x, y, w, h] (the 3D image; running and
///  instructions), rod_nodes_px [[x, y], ...] (the current rod nodes projected, clamp first),
///  stylus_px [x, y] (the clamp / handle projected; null when behind the eye), tip_deflection_m
///  (|tip - rest tip| of the current shape, m), force_n (|commanded force|, N), gauge_rect
///  [x, y, w, h] (the gauge bar), band_n [lo, hi] (N), limit_n, elapsed_s, time_target_s,
///  time_limit_s, targets_touched, targets_total, interactive, device; result phase: score_total
///  (0..100), breakdown (the components in [0, 1] and the measurements, as BreakdownToJson),
///  session_id, events (count), curve_rect [x, y, w, h] and curve_points [[x, y], ...] (the
///  learning curve's points, oldest first; the last is this attempt), curve_totals [..].
///  instructions_language (the language of the instructions shown). Difficulty: ScenarioSpec::difficulty (1..5, the scenario file's "difficulty"), drawn as dots.
#include <memory>

namespace pliant::app::gui {

class Screen;
/// The trainee screen (also declared in screen.h).
std::unique_ptr<Screen> MakeTraineeScreen();

}  // namespace pliant::app::gui
