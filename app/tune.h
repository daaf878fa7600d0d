#pragma once
/// \file tune.h
/// Speed against accuracy, measured against a converged reference: what `pliant tune` prints
/// and writes, and what the instructor's speed/accuracy panel shows (one library, one set of
/// numbers).
///
/// Method.
///  1. The converged reference. The scene's script runs on the scripted device (the stylus
///     follows the script exactly) with the co-rotational rod, full collision every tick, the
///     tangent re-factored every iteration and a Newton budget of kReferenceNewtonIterations per
///     tick (a tick stops early once the force residual meets its tolerance, so this is Newton
///     to convergence). It starts at the scene's element count (at least the fewest the rod
///     compiles with) and doubles it, up to kMaxReferenceElements, until the force changes by less
///     than the tolerance (1 %) between two successive levels. "Changes" is measured on the same
///     input: the finer level's run records its poses and forces, the coarser level's model
///     replays those poses, and the change is the larger of (a) the rms over ticks of the force
///     difference and (b) the difference of the peak |F|, both relative to the finer level's (rms,
///     peak) force. The last level is the reference: its poses are the input of every option and
///     its forces the yardstick. Comparing whole-run scalars of separate script runs instead was
///     rejected: a press segment holds the force at its target whatever the model (the stylus
///     goes deeper into a softer model), so the force would "converge" at any element count.
///     Friction. The doubling runs on the scene with its friction switched off (mu_s = mu_d = 0
///     on every object); the reference is then the scene with its friction at the count where
///     that converged (its poses and forces are the yardstick), and its change against the level
///     before, with friction, on its own poses (the same measure) is reported as the friction's
///     path change. Why: a Coulomb contact's tangential force in stick depends on where and when
///     it latched, which moves with the contact discretisation, so the tick-by-tick change with
///     friction stalls at a floor instead of falling with h (measured, sulcus_probe whole script:
///     1.9 %, 1.6 %, 2.2 % at 160 -> 320 -> 640 -> 800 elements, while the same script without
///     friction fell to 0.81 % at 640 -> 800, first order in h). The discretisation error is what
///     the element count controls, so it is what must converge; the friction's floor is the
///     reference's own uncertainty. `--write` needs it to be at most half the target
///     (ReferenceResolves), so at least half the error budget is left to the option. Rejected:
///     a looser tolerance (it would hide the floor), and the cap alone (the floor does not fall).
///     The cap is kMaxReferenceElements (800): the probing scenes converge first order in h (the
///     collider's contacts sit at the element ends, sampling a 0.3-1.4 mm deep indentation of
///     the gingiva every h): periodontal_probing without friction 14.6 %, 4.8 %, 2.3 %, 0.96 % at
///     80 -> 160 -> 320 -> 640 -> 800, so 200 stopped it short. A step the cap shortens (640 ->
///     800 is x1.25, 768 -> 800 x1.04) never shows convergence: by first order in h its change is
///     a fraction of the finer level's own error (768 -> 800 changes 4 % of it), so only a
///     doubling that changes the force by less than the tolerance does (until 2026-12-25 the
///     last step counted too, and cavity_molar's and cavity_exploration's references "converged"
///     at 768 -> 800 after 3.97 % and 5.31 % at 384 -> 768).
///     The doubling does not stop before the elements are shorter than half the contact patch
///     (h <= P / 2): above P each contact keeps the full spring (K / h per metre of a line
///     contact), so two coarse levels can agree on a plateau the contact law leaves once h < P
///     (cavity_molar: 24 -> 48 elements 0.0025 %, then 96 13.4 %, 192 11.6 %, 768 converged).
///     Runs get a contact capacity of at least 8 per element (the scene's 256 cut the 800-element
///     canal off entirely). A level whose run trips the tool's guard (safety event
///     implausible_force: the solver could not bring the state back, the force is zeroed, held
///     and ramped) is a failed level like a diverged one: its forces are not the model's. Found
///     on vessel_probe: the whole 15 % change of 480 -> 800 elements without friction came from
///     7 ticks where the 800-element run's guard had zeroed the force and the 480-element run's
///     had not yet (both faulted after a release at 5.57 s with raw forces of 3-9 N).
///  2. Every option (model x elements x collide_every x refactor_every x newton_iterations)
///     replays the reference's poses (ReplayDevice, hold interpolation: the recorded pose bit for
///     bit at each tick) and its force before safety (ServoSample::client_force_n) is compared
///     tick by tick. Per option: p50/p99 tick cost (wall time on this machine, median of `runs`
///     replays), the rms and the largest |F - F_ref| relative to the reference's rms |F|, the
///     peak-|F| error relative to the reference's peak, and whether |F| ever left the physical
///     bound (below). The reference option replaying its own poses must give exactly zero error
///     (determinism); it is one of the rows.
///  3. The Pareto front: the options (finite, within the bound) that no other option beats in both
///     p50 cost and rms error. The choice: the cheapest option whose rms error meets the scene's
///     target (simulation.accuracy.rms_force_error, default 5 %) and whose p99 tick cost fits in
///     the servo period; it is on the front.
///
/// The physical bound (PhysicalForceBound). The rod is quasi-static and massless, without
/// gravity, so the handle force is the sum of the contact forces. One contact is a penalty
/// spring-damper with Coulomb friction: |F_c| <= sqrt(1 + mu_s^2) (k d + b v). The depth d is at
/// most d_max = L + D/2 (L the rod's rest arc length, D its largest section diameter): the clamp
/// stays outside the anatomy (every shipped script keeps the handle out of it), every rod point
/// is within L of the clamp along the rod and so within L of the surface, and a capsule reaches D/2
/// beyond its axis. The depth rate v is at most d_max per servo period (the whole depth within one
/// tick). k and b are the materials as rendered, after the passivity limit the scene client
/// applies (SceneClient::material_limits), the largest over the objects. So a tick with at most
/// n contacts so far renders |F| <= n max_objects(sqrt(1 + mu_s^2) (k + b f) d_max) + 1 uN
/// (round-off). The handle-force filter does not break it: its output is a weighted average of
/// past inputs with non-negative weights summing to one (linear interpolation, slew limit,
/// critically damped), so it never exceeds their largest norm. A force above the bound (or
/// non-finite) is a diverged solve, not a stiff contact: the tube scenes' divergence at 100-200
/// elements renders 10^3..10^6 N, against tens of newtons per contact here. The bound is loose by
/// design: it separates physics from divergence; it is not a force estimate.
/// Rejected: d_max = D (a rod pushed a whole diameter into a wall): soft tissue is indented
/// deeper in valid runs (sulcus_probe's gingiva 1.55 mm under a 1.0 mm probe, vessel_probe's wall
/// 1.9 mm under a 0.889 mm wire), so it would flag them; the device's peak force (7.9 N) is a
/// rendering limit, not physics, and a diverged solve can sit under it.
///
/// Not in the tick: allocates, runs the scene many times (seconds to minutes). Never throws.

#include <atomic>
#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "pliant/core/status.h"
#include "pliant/core/tool_step.h"
#include "pliant/haptics/replay_device.h"
#include "pliant/haptics/scene.h"
#include "pliant/haptics/stylus_script.h"

namespace pliant::app {

/// Largest element count the reference doubles to (file comment: why 800).
inline constexpr int kMaxReferenceElements = 800;
/// Newton iterations per tick of the reference (it stops early once converged).
inline constexpr int kReferenceNewtonIterations = 8;
/// The reference has converged when the force changes by less than this between doublings.
inline constexpr double kConvergenceTolerance = 0.01;
/// Round-off allowance of the physical bound (N).
inline constexpr double kBoundRoundOffN = 1e-6;

/// One option: the simulation knobs that trade tick cost against force accuracy.
struct TuneOption {
  int elements = 10;                                  ///< rod elements, >= 1.
  core::ToolModelKind model = core::ToolModelKind::kLinear;
  int refactor_every = 1;     ///< co-rotational tangent re-factored every k iterations (1 for linear).
  int collide_every = 1;      ///< full collision every k ticks, >= 1.
  int newton_iterations = 2;  ///< co-rotational Newton iterations per tick (2, unused, for linear).
  /// Exact queries or the scene's distance field (rod_collision.h); the reference is always exact.
  core::CollisionMethod collision = core::CollisionMethod::kExact;
  bool operator==(const TuneOption& o) const {
    return elements == o.elements && model == o.model && refactor_every == o.refactor_every &&
           collide_every == o.collide_every && newton_iterations == o.newton_iterations &&
           collision == o.collision;
  }
  bool operator!=(const TuneOption& o) const { return !(*this == o); }
};

/// `o` with the knobs the linear model ignores at their defaults (refactor_every 1, newton 2).
TuneOption Normalized(TuneOption o);
/// "corotational 48 el, collide 1, refactor 1, newton 8" / "linear 24 el, collide 2".
std::string TuneOptionText(const TuneOption& o);
/// The scene's own option (its simulation keys; elements: simulation.elements, else the rod's).
TuneOption SceneOption(const haptics::SceneSpec& spec);
/// Writes the option's knobs into `def` (the other fields untouched).
void ApplyOption(const TuneOption& o, core::ToolStepDef* def);

/// The fewest elements `rod` compiles with (core::CompileRod), 1..kMaxRodElements; 0 when none.
int MinimumElements(const core::RodDef& rod);

/// The options `pliant tune` measures for a rod that compiles with `min_elements`: elements
/// {min, 10, 20, 40} (those >= min); linear with collide_every {1, 2, 4}; co-rotational with
/// collide_every {1, 2, 4} x refactor_every {1, 5, 20} x newton_iterations {1, 2, 3}; and with
/// the distance field, linear collide 1 and co-rotational collide 1, refactor 1, newton 2.
std::vector<TuneOption> StandardTuneOptions(int min_elements);

/// The per-contact force bound of `scene` and how it was derived (file comment).
struct ContactForceBound {
  double per_contact_n = 0.0;     ///< sqrt(1 + mu_s^2) (k d_max + b d_max rate), largest over objects (N).
  double depth_m = 0.0;           ///< d_max = L + D/2 (m).
  double rod_length_m = 0.0;      ///< L: the rod's rest arc length (m).
  double diameter_m = 0.0;        ///< D: the rod's largest section diameter (m).
  double speed_m_per_s = 0.0;     ///< d_max x servo rate (m/s).
  std::string object;             ///< the object giving the largest bound.
  double stiffness_n_per_m = 0.0; ///< its contact stiffness as rendered (after passivity).
  double damping_n_s_per_m = 0.0; ///< its damping as rendered.
  double mu_static = 0.0;
};
/// The bound for one contact of `scene` (file comment).
ContactForceBound ContactBound(const haptics::LoadedScene& scene);
/// The largest handle force |F| (N) `scene` can physically produce on a tick when at most
/// `contacts` (>= 0) contacts have existed so far: contacts x ContactBound().per_contact_n +
/// kBoundRoundOffN (file comment).
double PhysicalForceBound(const haptics::LoadedScene& scene, int contacts);

/// One level of the reference's convergence.
struct ReferenceLevel {
  int elements = 0;
  std::int64_t ticks = 0;
  double rms_force_n = 0.0;    ///< rms over ticks of |F| (N).
  double peak_force_n = 0.0;   ///< largest |F| (N).
  std::int64_t contact_ticks = 0;
  /// Against the previous level on this level's poses (NaN for the first): the rms of the force
  /// difference / this level's rms force, the peak difference / this level's peak, the larger.
  double rms_change = std::numeric_limits<double>::quiet_NaN();
  double peak_change = std::numeric_limits<double>::quiet_NaN();
  double change = std::numeric_limits<double>::quiet_NaN();
  std::string error;           ///< the level failed or diverged (then the fields above may be unset).
};

/// The converged reference.
struct Reference {
  TuneOption option;                       ///< co-rotational, collide 1, refactor 1, newton 8.
  std::vector<ReferenceLevel> sequence;    ///< every level run, in order (the last valid one is its count).
  bool converged = false;                  ///< the last change was below the tolerance.
  std::string note;                        ///< why not converged (diverged, cap reached).
  std::vector<haptics::TimedPose> poses;   ///< the reference's stylus poses, one per tick.
  std::vector<Eigen::Vector3d> forces;     ///< its forces before safety (N), one per tick.
  double rms_force_n = 0.0;
  double peak_force_n = 0.0;
  std::int64_t contact_ticks = 0;
  /// The doubling (`sequence`) ran on the scene without friction (the scene has friction); the
  /// reference itself (poses, forces, the fields above) is the scene with its friction.
  bool frictionless_sequence = false;
  /// The reference (with friction) against the level before it with friction, on the reference's
  /// poses, by the same measure as ReferenceLevel::change: the friction's path change (NaN when
  /// only one level ran). Without friction in the scene: the sequence's last change.
  double friction_change = std::numeric_limits<double>::quiet_NaN();
  int friction_compare_elements = 0;       ///< the level before (0: none).
};

/// The reference may stand for a choice at `target`: converged, and its friction path change at
/// most half the target (file comment; NaN counts as none).
bool ReferenceResolves(const Reference& ref, double target);

/// What to measure.
struct TuneSettings {
  const haptics::StylusScript* script = nullptr;  ///< required: the input of the reference.
  std::int64_t max_ticks = -1;   ///< ticks of the reference run (< 0: the whole script).
  /// Options; empty: StandardTuneOptions(MinimumElements(rod)) plus the scene's own. The
  /// reference option is added when absent (last).
  std::vector<TuneOption> options;
  int runs = 1;                  ///< replays per option; the costs are the medians of their p50s and p99s, >= 1.
  double tolerance = kConvergenceTolerance;  ///< of the reference's convergence, > 0.
  double target = -1.0;          ///< rms error target, (0, 1]; <= 0: the scene's accuracy target.
};

/// One option measured.
struct TuneRow {
  TuneOption option;
  bool reference = false;             ///< the reference option.
  bool current = false;               ///< the scene's own option.
  bool pareto = false;                ///< on the Pareto front.
  bool chosen = false;                ///< the option of lowest p99 meeting the target (ChooseRow).
  std::int64_t tick_cost_p50_ns = 0;  ///< median tick cost (wall time, this machine) (ns).
  std::int64_t tick_cost_p99_ns = 0;  ///< (ns).
  double fraction_of_tick = 0.0;      ///< p50 / servo period.
  double p99_fraction_of_tick = 0.0;  ///< p99 / servo period (the choice needs <= 1).
  double rms_force_error = 0.0;       ///< rms |F - F_ref| / rms |F_ref| (dimensionless).
  double max_force_error = 0.0;       ///< max |F - F_ref| / rms |F_ref|.
  double peak_force_error = 0.0;      ///< (peak |F| - peak |F_ref|) / peak |F_ref| (signed).
  double force_error_n = 0.0;         ///< rms |F - F_ref| (N).
  double max_force_error_n = 0.0;     ///< max |F - F_ref| (N).
  double peak_force_n = 0.0;          ///< largest |F| of this option (N).
  bool finite = true;                 ///< every force finite.
  bool out_of_bound = false;          ///< |F| exceeded PhysicalForceBound on some tick.
  double max_bound_ratio = 0.0;       ///< largest |F| / bound over the ticks.
  std::int64_t first_out_of_bound_tick = -1;
  std::string error;                  ///< the replay failed (this message), other fields unset.
  /// No error, finite, within the bound: may be on the front and chosen.
  bool eligible() const { return error.empty() && finite && !out_of_bound; }
};

/// The whole measurement.
struct TuneResult {
  Reference reference;
  std::vector<TuneRow> rows;           ///< in the order of the options (the reference added last if absent).
  int reference_row = -1;
  int current_row = -1;                ///< -1 when the scene's option was not measured.
  int chosen_row = -1;  ///< -1 when no eligible option meets the target or the reference did not converge.
  std::vector<int> pareto;             ///< rows on the front, by increasing cost.
  double target = 0.05;                ///< rms error target used.
  double rate_hz = 1000.0;             ///< servo rate.
  std::int64_t ticks = 0;              ///< ticks compared per option.
  ContactForceBound bound;
  std::string script;                  ///< what drove the reference ("script: SOURCE", ...).
  // The reference's scale, also in `reference` (kept here for the panel).
  double reference_peak_force_n = 0.0;
  double reference_rms_force_n = 0.0;
  std::int64_t reference_contact_ticks = 0;
};

/// Runs the reference's convergence (step 1). Fails when the script is null, the rod has no
/// torsion (the co-rotational model needs it), the first level fails or diverges, or the
/// reference never touches (its rms force is 0: relative errors would be undefined). A later
/// level that fails or diverges is a row of `sequence` with its error; the reference is then the
/// last valid level, not converged. `progress` gets the fraction of this step done.
core::Status ComputeReference(const haptics::LoadedScene& scene, const TuneSettings& settings,
                              Reference* out, const std::function<void(double)>& progress = {},
                              const std::atomic<bool>* cancel = nullptr);

/// The rows on the Pareto front of (p99 cost, rms error), eligible rows only, by increasing cost
/// (ties by error). A row is off the front when another eligible row is no worse in both and
/// better in one.
std::vector<int> ParetoFront(const std::vector<TuneRow>& rows);
/// The cheapest eligible row by p99 cost whose rms error is <= target and whose p99 cost fits in
/// the servo period (p99_fraction_of_tick <= 1: a scene must run its option at its rate, and the
/// servo budgets for its worst case, not its median; periodontal_probing's 800-element reference
/// has p50 487 us but p99 8.7 ms; cavity_molar's co-rotational 16 elements with the field has the
/// lowest p50, 3.8 us, but p99 55 us, where the linear model's 16 has 6.8 and 16.9 us) (ties: the
/// lower p50, then the smaller error); -1 if none.
int ChooseRow(const std::vector<TuneRow>& rows, double target);

/// The whole measurement (file comment). `progress` (may be empty) gets the fraction done;
/// `cancel` (may be null) stops between runs (the result then holds what was done and the status
/// says cancelled). Fails when the reference fails; a failing option fills its row's error.
core::Status MeasureTune(const haptics::LoadedScene& scene, const TuneSettings& settings,
                         TuneResult* out, const std::function<void(double)>& progress = {},
                         const std::atomic<bool>* cancel = nullptr);

/// The scene document `scene_text` (JSON) with its "simulation" keys set to `chosen` (model,
/// elements, collide_every, and for the co-rotational model refactor_every and
/// newton_iterations; the linear model's are removed) and "simulation.accuracy" set to the
/// target and the measurement ({rms_force_error, measured_rms_force_error, measured_tick_p50_us,
/// measured_tick_p99_us,
/// reference_elements, tuned}). Every other key keeps its value and place; objects are written
/// two-space indented, arrays without objects on one line (the shipped files' layout). Errors:
/// the text is not a JSON object, or its "simulation" is not an object.
core::Status TunedSceneText(const std::string& scene_text, const TuneResult& result,
                            const TuneRow& chosen, const std::string& tuned, std::string* out);

/// TunedSceneText on the file at `path`, checked by ParseSceneText, written to a temporary file
/// beside it and renamed over it. Errors name the file.
core::Status WriteTunedScene(const std::string& path, const TuneResult& result,
                             const TuneRow& chosen, const std::string& tuned);

}  // namespace pliant::app
