#pragma once
/// \file force_filter.h
/// Smoothing of the handle force before it goes to the device: a contact that appears, a normal that
/// turns at a mesh edge or a friction break-away would otherwise step the rendered force within one
/// servo tick, which the hand feels as a click and which excites the device's structure. Every
/// filter trades that jump for lag; MeasureForceFilter() measures both so the trade is a number.
///
/// Design note. Three filters on a 3-vector (use one per force and one per moment):
///  - kLinearInterpolation (the seed's): when a new target arrives the output moves linearly from
///    where it is to the target over N ticks. A held step therefore arrives in exactly N ticks with a
///    constant change |step| / N per tick. Started from the current output (= the previous target
///    once a ramp has finished, which is the seed's case of a target every N ticks); starting from the
///    previous target instead would jump whenever a target arrives mid-ramp. Fed a new target every
///    tick (our physics runs at the servo rate) it degenerates to an exponential average with weight
///    1/N, whose ramp delay is N - 1 ticks.
///  - kSlewRate: the output moves toward the target by at most max_change per tick (Euclidean norm,
///    direction kept). No delay while the target changes slower than the limit; a step takes
///    |step| / limit ticks at exactly the limit.
///  - kCriticallyDamped: the second-order filter x'' = w^2 (u - x) - 2 w x' (damping ratio 1: no
///    overshoot), discretised exactly for a target held over the tick (zero-order hold), so the step
///    response at tick k is 1 - (1 + w k dt) e^{-w k dt} to round-off. The output's slope is
///    continuous (no kink when a contact appears): the largest change per tick after a step is about
///    w dt / e of the step, the ramp delay about 2 / (w dt) ticks (exact discrete value in
///    CriticallyDampedRampDelayTicks()).
/// Rejected alternative: a first-order low-pass y += w1 dt (u - y). Its slope jumps at a step (the
/// largest change is the first tick's, w1 dt of the step); at the same ramp delay 1 / (w1 dt) the
/// critically damped filter (w = 2 w1) changes at most 2 w1 dt / e = 0.74 w1 dt per tick and
/// starts with zero slope. kLinearInterpolation fed every tick is exactly that first-order filter.
///
/// Update() allocates nothing, locks nothing and is deterministic. A non-finite target zeroes the
/// output and the filter state at once (fail safe: command zero force) and is counted.

#include <Eigen/Core>

#include "pliant/core/status.h"

namespace pliant::core {

/// Which smoothing a ForceFilter applies.
enum class ForceFilterKind {
  kNone,                 ///< output = target.
  kLinearInterpolation,  ///< the seed's: linear to each new target over N ticks.
  kSlewRate,             ///< at most max_change_per_tick per tick.
  kCriticallyDamped,     ///< second-order, damping ratio 1.
};

/// Settings of a force filter, with documented defaults.
struct ForceFilterDef {
  ForceFilterKind kind = ForceFilterKind::kCriticallyDamped;
  double dt_s = 1e-3;          ///< servo period (s), > 0 (1 kHz).
  int interpolation_ticks = 10;  ///< kLinearInterpolation: N >= 1 ticks per target.
  /// kSlewRate: largest change of the output per tick, > 0 (N per tick for a force; N m for a
  /// moment). 0.01 N per tick is 10 N/s at 1 kHz.
  double max_change_per_tick = 0.01;
  /// kCriticallyDamped: natural angular frequency w (rad/s), > 0 and w dt <= 2 pi. The default
  /// 2 pi 30 Hz gives a ramp delay of about 10 ticks at 1 kHz.
  double natural_frequency_rad_per_s = 2.0 * 3.14159265358979323846 * 30.0;
};

/// Checks a definition; the error names the field and the rule.
Status ValidateForceFilterDef(const ForceFilterDef& def);

/// A force filter (state: output, rate or ramp). Copyable; no allocation after Create().
class ForceFilter {
 public:
  /// Validates `def` and makes a filter at rest with output zero.
  static Status Create(const ForceFilterDef& def, ForceFilter* out);

  /// Advances one tick toward `target` and returns the output. A non-finite target resets the filter
  /// to zero output and counts a rejected target.
  const Eigen::Vector3d& Update(const Eigen::Vector3d& target);
  /// Puts the filter at rest at `value` (output = target = value, zero rate).
  void Reset(const Eigen::Vector3d& value = Eigen::Vector3d::Zero());

  const Eigen::Vector3d& output() const { return output_; }
  /// Non-finite targets seen since Create().
  long rejected_targets() const { return rejected_; }
  const ForceFilterDef& def() const { return def_; }

 private:
  ForceFilterDef def_;
  Eigen::Vector3d output_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d rate_ = Eigen::Vector3d::Zero();   // kCriticallyDamped: dx/dt
  Eigen::Vector3d start_ = Eigen::Vector3d::Zero();  // kLinearInterpolation: ramp start
  Eigen::Vector3d goal_ = Eigen::Vector3d::Zero();   // kLinearInterpolation: ramp end
  int ticks_ = 0;                                    // kLinearInterpolation: ticks into the ramp
  double decay_ = 0.0;                               // kCriticallyDamped: e^{-w dt}
  long rejected_ = 0;
};

/// Lag and jump of a filter, measured on one component.
struct ForceFilterResponse {
  /// Delay of the output behind a ramp target of slope `ramp_per_tick`, in ticks, once steady.
  double ramp_delay_ticks = 0.0;
  /// Largest change of the output in one tick after a step of `step` from rest.
  double step_max_change = 0.0;
  /// Ticks until the step response stays within 1 % of the step.
  int step_settle_ticks = 0;
  /// Largest overshoot of the step response, as a fraction of the step (>= 0).
  double step_overshoot = 0.0;
};

/// Runs `def` on a step of `step` and on a ramp of `ramp_per_tick` per tick for `ticks` ticks each
/// (enough to settle) and measures ForceFilterResponse. Allocation-free.
ForceFilterResponse MeasureForceFilter(const ForceFilterDef& def, double step,
                                       double ramp_per_tick, int ticks);

/// Exact steady ramp delay (ticks) of the discrete kCriticallyDamped filter with w dt = a:
/// sum over k >= 1 of (1 + a k) e^{-a k} = q / (1 - q) + a q / (1 - q)^2, q = e^{-a}
/// (the area above the step response, sampled once per tick). Tends to 2 / a - 1/2 for small a.
double CriticallyDampedRampDelayTicks(double omega_dt);

}  // namespace pliant::core
