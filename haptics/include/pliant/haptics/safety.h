#pragma once
/// \file safety.h
/// The servo loop's safety layer: what stands between the simulation's force and the motors.
///
/// Per tick (SafetyGovernor, called by servo_loop.cpp in this order):
///   CheckInput(device sample) -> [ReportDeadlineMiss()] -> Filter(client output, cost) -> force.
///  - Faults: a device error bit, a non-finite pose or velocity, a non-finite client force or torque,
///    a client that reports !ok, a deadline miss. A fault commands ZERO force on the write of the SAME
///    tick it is seen: device errors and non-finite values are seen in CheckInput()/Filter() before the
///    write; a tick whose own cost exceeds the deadline is seen in Filter() before its write; a period
///    overrun (a tick that starts late) is seen at the start of the late tick, so the late tick's write
///    is zero. The deadline watchdog therefore acts on the next write at the latest.
///  - After a fault clears, the force stays zero for at least fault_hold_s, then ramps from 0 to 1 over
///    ramp_after_fault_s. At start the force ramps in over ramp_in_s. Ramps are linear in the tick
///    index (scale = j / N at the j-th tick of an N-tick ramp) or smoothstep 3s^2 - 2s^3.
///  - Peak clamp: |F| <= limits.peak_force_n, direction kept, applied to the client's request before
///    the ramp scale (so during a ramp the output is exactly scale x clamp(request)).
///  - Continuous clamp: the motors heat as I^2 R and the current is proportional to the force, so the
///    winding temperature rise follows a first-order low-pass of |F|^2. We keep m = the exponentially
///    weighted mean of |F|^2 of the COMMANDED force with time constant tau (m += a (|F|^2 - m),
///    a = 1 - exp(-T / tau)) and scale the output so that m never exceeds continuous_force_n^2: the
///    largest admissible |F|^2 is m + (Fc^2 - m) / a. A sustained request above Fc settles at exactly Fc;
///    a burst passes until m reaches Fc^2 (a 5 N burst on the PHANToM Desktop for about 0.13 tau).
///    tau = 10 s by default: the winding thermal time constant of the small ironless DC motors in
///    desktop haptic devices is of the order of 10-20 s (the housing's is minutes); the shorter, winding
///    constant is the one a burst heats against, and taking the low end is the conservative choice.
///  - Torque (6-DOF devices only; 3-DOF: always zero): non-finite checked, clamped to peak_torque_n_m,
///    ramped; no thermal model (the data sheets state no continuous torque).
///  - Events are counted per tick raised and per episode (a rising edge), time-stamped (first, last)
///    and the first kSafetyLogCapacity episodes logged (time, kind, value). No allocation after Create().
///
/// Passivity (scene setup, not per tick): MaxPassiveStiffness / MaxPassiveDamping / LimitToPassive,
/// from Colgate and Schenkel 1997 (J. Robotic Systems 14(1), "Passivity of a class of sampled-data
/// systems: application to haptic interfaces"): a virtual wall of stiffness K and damping B sampled at
/// period T on a device with physical damping b is passive iff b > K T / 2 + |B|. The device's b is not
/// on its data sheet; its maximum stable stiffness K_max at its nominal rate is, so we take
/// b = K_max T_nominal / 2 (the wall with B = 0 at the passivity boundary). At the servo period T:
///   K_passive(B) = 2 (b - |B|) / T, B_passive(K) = b - K T / 2.
/// K is further capped at K_max itself: above the nominal rate the passivity bound grows as 1/T, but the
/// data sheet's K_max is the stiffest wall the manufacturer validated (structural modes and the position
/// quantisation, whose force steps K x resolution grow with K, are outside the model: Abbott and Okamura
/// 2005), so a faster servo buys room for virtual damping, not a stiffer wall. B is capped at
/// limits.max_damping_n_s_per_m when that is > 0 (0 means the device states none). Both functions return
/// the boundary value (the supremum of the strict inequality), never below 0.
///
/// Rejected alternative: a force-rate (slew) limit as the start/fault ramp. It passes a full step once
/// the slew allows, so a fault in contact would restore the full force in a few ticks; scaling keeps
/// the restored force proportional to time.

#include <Eigen/Core>
#include <array>
#include <cstdint>

#include "pliant/core/status.h"
#include "pliant/haptics/device.h"
#include "pliant/haptics/servo_client.h"

namespace pliant::haptics {

/// Bits of SafetyGovernor::tick_events() and ServoSample::safety_events. Each is one kind of event.
enum SafetyEvent : std::uint32_t {
  kSafetyEventNone = 0,
  kSafetyRampIn = 1u << 0,             ///< force scale < 1: ramping in at start or after a fault.
  kSafetyFaultHold = 1u << 1,          ///< zero force held after a fault cleared (fault_hold_s).
  kSafetyPeakClamped = 1u << 2,        ///< |request| > peak force: scaled to the peak. value: |request| (N).
  kSafetyContinuousClamped = 1u << 3,  ///< thermal model at its limit: scaled. value: |F| before (N).
  kSafetyTorqueClamped = 1u << 4,      ///< |torque| > peak torque (6-DOF). value: |request| (N m).
  kSafetyStiffnessLimited = 1u << 5,   ///< a scene stiffness was lowered to the passive limit. value: K asked (N/m).
  kSafetyDampingLimited = 1u << 6,     ///< a scene damping was lowered to the passive limit. value: B asked (N s/m).
  kSafetyDeadlineMiss = 1u << 7,       ///< tick cost over the deadline or a late tick. value: cost or lateness (s).
  kSafetyDeviceError = 1u << 8,        ///< the device reported an error. value: the DeviceError bits.
  kSafetyNonFiniteInput = 1u << 9,     ///< NaN/Inf in the device pose or velocity.
  kSafetyNonFiniteOutput = 1u << 10,   ///< NaN/Inf in the client's force or torque.
  kSafetyClientFailed = 1u << 11,      ///< the client returned ok = false.
  kSafetyClientWarning = 1u << 12,     ///< the client returned non-zero flags (force kept). value: flags.
  kSafetyWorkspaceExit = 1u << 13,     ///< pose outside the device workspace (+ margin). value: distance (m).
  /// The client's request is physically implausible for the scene: the tool tick's guard fired
  /// (ServoClientOutput::implausible) or |request| exceeds the scene's physical force bound
  /// (ServoClientOutput::force_bound_n). A fault: zero force, hold, ramp back; never clamped to
  /// the device's peak. value: |request| (N).
  kSafetyImplausibleForce = 1u << 14,
};

/// Number of SafetyEvent kinds (bits 0 .. kSafetyEventKinds - 1).
inline constexpr int kSafetyEventKinds = 15;
/// Event kinds that command zero force on the tick they are raised.
inline constexpr std::uint32_t kSafetyFaultMask = kSafetyDeadlineMiss | kSafetyDeviceError |
                                                  kSafetyNonFiniteInput | kSafetyNonFiniteOutput |
                                                  kSafetyClientFailed | kSafetyImplausibleForce;
/// Episodes kept in the event log (the first ones; later episodes are only counted).
inline constexpr int kSafetyLogCapacity = 64;

/// snake_case name of one event kind ("ramp_in", "peak_clamped", ...; used as JSON keys), "unknown"
/// for anything that is not exactly one known bit.
const char* SafetyEventName(SafetyEvent event);
/// Bit index of a one-bit event (0 .. kSafetyEventKinds - 1), -1 otherwise.
int SafetyEventIndex(SafetyEvent event);

/// Shape of the force ramps.
enum class RampShape {
  kLinear,      ///< scale = s.
  kSmoothstep,  ///< scale = 3 s^2 - 2 s^3 (zero slope at both ends).
};

/// Safety settings, with documented defaults.
struct SafetyDef {
  double ramp_in_s = 0.5;            ///< force ramp at start (s), >= 0 (0: no ramp).
  double ramp_after_fault_s = 0.25;  ///< force ramp after a fault's hold (s), >= 0.
  /// Zero force at least this long after a fault clears (s), >= 0. 0.1 s: a fault that flickers
  /// (an error every few ticks) gives silence, not a train of force pulses.
  double fault_hold_s = 0.1;
  RampShape ramp_shape = RampShape::kLinear;
  /// Time constant of the thermal (continuous-force) model (s), > 0. See the file comment.
  double continuous_tau_s = 10.0;
  /// A tick whose measured cost (device read to the force write) exceeds this fraction of the period is
  /// a deadline miss, in (0, 1]. 0.9: the write must land with a margin for the wake-up latency of the
  /// next tick, or the next tick starts late too.
  double deadline_cost_fraction = 0.9;
  /// Real time: a tick that starts more than this many periods after its scheduled time is a deadline
  /// miss, > 0. 1.0: the device held one force for two periods (a whole tick was lost).
  double deadline_late_periods = 1.0;
  /// Slack around the device workspace before kSafetyWorkspaceExit is raised (m), >= 0.
  double workspace_margin_m = 0.005;
  /// True: a workspace exit is a fault (zero force). False (default): it is only counted.
  bool workspace_exit_is_fault = false;
};

/// Checks a SafetyDef; the error names the field and the rule.
core::Status ValidateSafetyDef(const SafetyDef& def);

/// One logged event episode.
struct SafetyEventRecord {
  double time_s = 0.0;          ///< time of the tick it started on (s).
  std::int64_t tick = 0;        ///< tick index (-1: raised at setup, before the first tick).
  SafetyEvent kind = kSafetyEventNone;
  double value = 0.0;           ///< kind-specific value (see SafetyEvent).
};

/// Everything the safety layer counted. Plain data (copyable, no allocation).
struct SafetyReport {
  std::int64_t ticks = 0;              ///< ticks filtered.
  std::int64_t zero_force_ticks = 0;   ///< ticks whose commanded force scale was 0 (fault or hold).
  std::array<std::int64_t, kSafetyEventKinds> tick_count{};     ///< ticks on which each kind was raised.
  std::array<std::int64_t, kSafetyEventKinds> episode_count{};  ///< rising edges of each kind.
  std::array<double, kSafetyEventKinds> first_time_s{};  ///< start of the first episode (s); NaN: never.
  std::array<double, kSafetyEventKinds> last_time_s{};   ///< last tick raised (s); NaN: never.
  std::array<SafetyEventRecord, kSafetyLogCapacity> log{};  ///< the first episodes, in order.
  int log_size = 0;                    ///< valid entries of log.
  std::int64_t log_overflow = 0;       ///< episodes not logged (log full).
  /// Ticks on which `event` was raised.
  std::int64_t TicksOf(SafetyEvent event) const;
  /// Episodes of `event`.
  std::int64_t EpisodesOf(SafetyEvent event) const;
};

/// Largest stiffness (N/m) passive at `rate_hz` with virtual damping `virtual_damping_n_s_per_m`
/// on a device with `limits` (file comment): min(2 (b - |B|) rate, K_max), >= 0, b = K_max / (2 f_nom).
double MaxPassiveStiffness(const DeviceLimits& limits, double rate_hz, double virtual_damping_n_s_per_m);
/// Largest virtual damping (N s/m) passive at `rate_hz` with stiffness `stiffness_n_per_m`:
/// b - K / (2 rate), >= 0, capped at limits.max_damping_n_s_per_m when that is > 0.
double MaxPassiveDamping(const DeviceLimits& limits, double rate_hz, double stiffness_n_per_m);

/// A contact material limited to what the device renders passively.
struct PassiveMaterial {
  double stiffness_n_per_m = 0.0;   ///< kept or lowered stiffness (N/m).
  double damping_n_s_per_m = 0.0;   ///< kept or lowered damping (N s/m).
  /// kSafetyStiffnessLimited and/or kSafetyDampingLimited when lowered, else kSafetyEventNone.
  std::uint32_t events = kSafetyEventNone;
};
/// Limits a rendered stiffness and damping to passivity: stiffness first (it is what the wall feels
/// like), K' = min(K, MaxPassiveStiffness(B = 0)), then B' = min(B, MaxPassiveDamping(K')). Negative or
/// non-finite inputs are treated as 0 and flagged as limited.
PassiveMaterial LimitToPassive(const DeviceLimits& limits, double rate_hz, double stiffness_n_per_m,
                               double damping_n_s_per_m);

/// The per-tick safety state machine. Copyable; no allocation after Create().
class SafetyGovernor {
 public:
  /// Validates `limits` (ValidateDeviceLimits), `rate_hz` (> 0, finite) and `def`.
  static core::Status Create(const DeviceLimits& limits, double rate_hz, const SafetyDef& def,
                             SafetyGovernor* out);

  /// Records an event raised outside the ticks (scene setup: kSafetyStiffnessLimited, ...), tick -1.
  void RecordSetupEvent(SafetyEvent event, double value) noexcept;

  /// Starts a tick with the device sample: checks error bits, finiteness and the workspace. Returns
  /// true when the pose and velocity are finite (the client may Tick on them); false: skip the client.
  bool CheckInput(const DeviceSample& sample) noexcept;
  /// Marks this tick as a deadline miss (a late start measured by the loop, or an injected miss).
  /// Between CheckInput() and Filter(). `value_s`: lateness or cost (s), logged.
  void ReportDeadlineMiss(double value_s) noexcept;
  /// Cost not measured / not checked (virtual time without the watchdog).
  static constexpr double kCostNotChecked = -1.0;
  /// Ends the tick: checks the client output, the tick cost so far (`cost_s` >= 0 is compared with
  /// deadline_cost_fraction x period; kCostNotChecked skips it), applies zero-on-fault, hold, ramp,
  /// `user_scale` ([0, 1], clamped), peak and continuous clamps, and writes the force and torque to
  /// command (world frame, N and N m; torque zero on 3-DOF devices). Always finite.
  void Filter(const ServoClientOutput& client, double cost_s, double user_scale, Eigen::Vector3d* force_n,
              Eigen::Vector3d* torque_nm) noexcept;

  /// SafetyEvent bits raised during the current (last filtered) tick.
  std::uint32_t tick_events() const noexcept { return tick_events_; }
  /// Ramp/hold factor applied on the last tick, [0, 1] (0 on a fault tick).
  double force_scale() const noexcept { return force_scale_; }
  /// Root of the thermal model's mean of |F|^2 (N).
  double rms_force_n() const noexcept;
  /// Counts so far.
  const SafetyReport& report() const noexcept { return report_; }
  /// Servo rate the governor was made for (Hz).
  double rate_hz() const noexcept { return rate_hz_; }

 private:
  void Raise(SafetyEvent event, double value) noexcept;
  double RampScale(std::int64_t tick) const noexcept;

  DeviceLimits limits_;
  SafetyDef def_;
  double rate_hz_ = 1000.0;
  double period_s_ = 1e-3;
  double thermal_alpha_ = 0.0;          // a = 1 - exp(-T / tau)
  std::int64_t hold_ticks_ = 0;         // ceil(fault_hold_s * rate)
  std::int64_t tick_ = -1;              // index of the current tick
  double time_s_ = 0.0;                 // time of the current tick
  std::int64_t ramp_start_tick_ = 0;    // tick at which the current ramp has scale 0
  std::int64_t ramp_ticks_ = 0;         // length of the current ramp (ticks)
  bool in_fault_ = false;               // the previous tick was a fault
  std::int64_t last_fault_tick_ = -1;
  double thermal_mean_sq_ = 0.0;        // EWMA of |F|^2 (N^2)
  std::uint32_t tick_events_ = 0;
  std::uint32_t previous_events_ = 0;
  double force_scale_ = 0.0;
  SafetyReport report_;
};

}  // namespace pliant::haptics
