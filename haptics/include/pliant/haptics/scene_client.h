#pragma once
/// \file scene_client.h
/// The servo client of a loaded scene: the stylus pose from the device, the instrument's mount,
/// the tool tick (core/tool_step.h) and the handle force back. Before the run it limits every
/// object's contact stiffness and damping to what the device renders passively at the servo rate
/// (safety.h, Colgate and Schenkel 1997) and reports each limit it applied.

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "pliant/core/tool_step.h"
#include "pliant/haptics/budget_governor.h"
#include "pliant/haptics/live_run.h"
#include "pliant/haptics/scene.h"
#include "pliant/haptics/servo_client.h"

namespace pliant::haptics {

/// A contact material the passivity limit changed.
struct MaterialLimit {
  std::string object;                       ///< object name.
  double stiffness_n_per_m = 0.0;           ///< as authored (N/m).
  double damping_n_s_per_m = 0.0;           ///< as authored (N s/m).
  double used_stiffness_n_per_m = 0.0;      ///< as rendered (N/m).
  double used_damping_n_s_per_m = 0.0;      ///< as rendered (N s/m).
};

/// Options of a scene client beyond the scene file.
struct SceneClientDef {
  core::ToolStepDef simulation;  ///< usually the scene's; the bench and the budget study vary it.
  double rate_hz = 1000.0;       ///< servo rate (Hz): the tick's dt and the passivity limit.
  bool limit_to_passive = true;  ///< apply the passivity limit to the materials.
  /// The budget governor (real-time runs; budget_governor.h): after every tick it predicts the next
  /// tick's cost from the contact count, its trend and a cost model fitted online per rung, and
  /// when that exceeds budget_fraction of the period it climbs at once to the cheapest rung needed
  /// of a ladder of cheaper settings; it steps down one rung with hysteresis. The ladder starts at
  /// the scene's settings; for the co-rotational model it first re-factors the tangent every 5,
  /// then 20 iterations, then (both models) collides every 2, 4, ... max_collide_every ticks with
  /// the tangent-plane contacts between (their force errors: docs/PERFORMANCE.md). The cost it
  /// learns from is the tool step's wall time or, when smaller, the servo thread's CPU time since
  /// the previous tick ended (CLOCK_THREAD_CPUTIME_ID): a tick the scheduler preempted did not cost
  /// more work, and a cheaper rung would not have helped it. Off by default: a virtual-time run
  /// must not depend on the machine's speed.
  bool adaptive_budget = false;
  /// A replay of a governed run: the ladder rung (0 = the scene's settings) each tick used, as the
  /// recording kept it (ServoSample::budget_level); ticks past its end keep the last rung. Not
  /// empty: the governor is replaced by this schedule (adaptive_budget must be false).
  std::vector<std::uint8_t> budget_schedule;
  /// Optional (not owned): every tick stores the rod's shape here for a renderer (wait-free).
  LatestValue<RodShapeFrame>* shape_out = nullptr;
  double budget_fraction = 0.5;  ///< of the servo period, (0, 1].
  int max_collide_every = 8;     ///< >= 1.
  /// The governor's tuning (priors, forgetting, hysteresis). Create() sets its budget_ns
  /// (budget_fraction x period), its ladder (num_rungs, rungs) and elements (the rod's).
  BudgetGovernorDef governor;
};

/// The largest force a hand pushes through a stylus, as a multiple of the device's peak force: the
/// hand side of the guard's physical bound (core::PhysicalForceBound). 2.5 x 7.9 N = 20 N for a
/// PHANToM Desktop: about the strongest pen-grip push (a firm precision pinch is 10 to 20 N).
inline constexpr double kHandForceOverPeak = 2.5;

/// The scene's tool stepped by the servo loop. Tick() allocates nothing and never throws.
class SceneClient : public ServoClient {
 public:
  /// Builds the tool for `scene` (which must outlive the client). Errors name the scene file.
  static core::Status Create(const LoadedScene& scene, const SceneClientDef& def,
                             std::unique_ptr<SceneClient>* out);

  void Tick(const DeviceSample& sample, double dt_s, ServoClientOutput* out) noexcept override;

  /// Returns the tool to rest (a new run of the same scene).
  void Reset();

  /// Handle pose (world <- handle, the clamp) for a stylus pose: stylus * mount.
  core::Pose HandlePose(const core::Pose& stylus) const;

  const core::ToolStep& tool() const { return tool_; }
  /// The guard's physical force bound (N) the tool runs with.
  double force_bound_n() const { return force_bound_n_; }
  /// The last tick's full output (contacts, rod shape, forces).
  const core::RodContactStepOutput& last() const { return out_; }
  /// Materials the passivity limit changed (empty when none).
  const std::vector<MaterialLimit>& material_limits() const { return limits_; }
  /// Current collision interval (the governor's choice; the scene's without it).
  int collide_every() const { return collide_every_.load(std::memory_order_relaxed); }
  /// Current tangent re-factoring interval (co-rotational) and the largest the governor chose.
  int refactor_every() const { return refactor_every_.load(std::memory_order_relaxed); }
  int max_refactor_every_used() const { return max_refactor_used_.load(std::memory_order_relaxed); }
  /// Largest collision interval the governor chose, and how often it changed it.
  int max_collide_every_used() const { return max_used_.load(std::memory_order_relaxed); }
  long budget_changes() const { return budget_changes_.load(std::memory_order_relaxed); }
  /// The budget governor (its fits and predictions; a one-rung default without adaptive_budget).
  /// Servo thread only while a run is on.
  const BudgetGovernor& governor() const { return governor_; }

 private:
  SceneClient() = default;
  core::ToolStep tool_;
  core::RodContactStepOutput out_;
  RodShapeFrame shape_frame_;  // staging copy for def_.shape_out
  core::Pose mount_;
  bool torque_output_ = false;
  double force_bound_n_ = 0.0;
  std::vector<MaterialLimit> limits_;
  SceneClientDef def_;
  double period_ns_ = 1e6;
  std::size_t scheduled_tick_ = 0;  // next index into def_.budget_schedule
  BudgetGovernor governor_;
  double last_cpu_ns_ = -1.0;  // servo thread CPU time at the end of the last tick (ns); -1: none
  struct Level {
    int collide_every = 1;
    int refactor_every = 1;
  };
  static constexpr int kMaxLevels = 16;
  Level levels_[kMaxLevels];
  int num_levels_ = 1;
  int level_ = 0;
  // Sets the tool to rung `level`; `publish`: also the atomics the report reads (not in replays).
  void ApplyLevel(int level, bool publish);
  std::atomic<int> collide_every_{1};
  std::atomic<int> refactor_every_{1};
  std::atomic<int> max_refactor_used_{1};
  std::atomic<int> max_used_{1};
  std::atomic<long> budget_changes_{0};
};

}  // namespace pliant::haptics
