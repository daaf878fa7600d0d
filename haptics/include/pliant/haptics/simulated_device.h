#pragma once
/// \file simulated_device.h
/// A simulated PHANToM Desktop held by a virtual hand, so that scripted runs feel the rod's force
/// the way a hand does, including the instabilities a real device shows.
///
/// Model (device frame, per Read interval [t0, t1], integrated with a fixed substep):
///
///     m dv/dt = K_h (x_h(t) - x) + B_h (v_h - v) - b v + F_cmd + F_fric,   dx/dt = v
///
/// - m: apparent tip mass (45 g), a point mass at the stylus origin (3-DOF: no rotational dynamics;
///   the orientation follows the script's target exactly, the device renders no torque).
/// - The virtual hand: a spring K_h and damper B_h toward the script's target x_h (the player runs
///   inside the device at each Read, fed with the last commanded force, which is the force the hand
///   feels from the instrument). x_h is interpolated linearly across the interval, v_h is its slope.
/// - b: the device's physical viscous damping (motor and amplifier back-EMF, gear friction). It
///   fixes the largest passive virtual stiffness: a wall K sampled at period T with a zero-order
///   hold is passive iff b > K T / 2 (Colgate and Schenkel 1997), so by default b = K_max T / 2
///   from the data sheet's stable stiffness (1480 N/m at 1 kHz: b = 0.74 N s/m). The hand damper
///   adds to it while the hand holds still, so a held device tolerates 2 (b + B_h) / T.
/// - F_cmd: the force last written, held constant over the interval (the servo's zero-order hold),
///   its magnitude clipped to the peak force (the amplifier saturates; counted).
/// - F_fric: Coulomb backdrive friction |F_fric| <= F_c, solved implicitly per substep (a
///   velocity-level projection: the velocity sticks at exactly zero when the other forces cannot
///   overcome F_c, otherwise friction opposes the new velocity with magnitude F_c). No smoothing
///   (tanh) is needed to avoid chatter, and so no artificial viscous damping F_c / v_eps is added
///   near rest, which would mask the passivity limit. (Stewart and Trinkle 1996, time-stepping.)
/// - Integration: semi-implicit (symplectic) Euler with damping and friction implicit, substep
///   10 kHz by default. The hand spring gives omega = sqrt(300 / 0.045) = 81.6 rad/s (13 Hz): omega h
///   = 0.008, far inside the stability limit omega h < 2; a virtual wall of 20 000 N/m (rendered at
///   the servo rate, not integrated here) is still omega h = 0.067.
/// - Workspace: an inelastic end-stop: a coordinate outside the box is clamped to it and its outward
///   velocity zeroed (the mechanical stops of the arm). Rejected: a stiff spring end-stop, which
///   needs its own stiffness and damping and a smaller substep.
/// - Encoders: the reported position is quantised to the position resolution (0.023 mm) per axis
///   (the real device quantises joint angles; a Cartesian grid is the first-order picture). The
///   reported velocity is the simulated one (an ideal velocity estimator).
/// Everything is deterministic (fixed substeps, no clocks or random numbers) and Read/Write
/// allocate nothing.

#include <Eigen/Geometry>

#include "pliant/haptics/device.h"
#include "pliant/haptics/live_run.h"
#include "pliant/haptics/stylus_script.h"

namespace pliant::haptics {

/// Parameters of the simulated device and of the hand holding it.
struct SimulatedDeviceDef {
  DeviceLimits limits = PhantomDesktopLimits();  ///< what the device reports and renders.
  double hand_stiffness_n_per_m = 300.0;   ///< virtual hand spring toward the script (N/m), > 0.
  double hand_damping_n_s_per_m = 4.0;     ///< virtual hand damper (N s/m), >= 0.
  double tip_mass_kg = 0.045;              ///< apparent mass at the stylus tip (kg), > 0.
  double backdrive_friction_n = 0.06;      ///< Coulomb backdrive friction (N), >= 0.
  /// Physical viscous damping b (N s/m), >= 0; negative: derived from the limits as
  /// max_stiffness * T_nominal / 2 (0.74 N s/m for the PHANToM Desktop).
  double device_damping_n_s_per_m = -1.0;
  double substep_s = 1e-4;                 ///< integration substep (s), in (0, 1e-3].
  bool quantize_position = true;           ///< quantise the reported position to the resolution.
};

/// Checks the definition (and its limits); the error names the field and the rule.
core::Status ValidateSimulatedDeviceDef(const SimulatedDeviceDef& def);
/// The physical damping b the device uses (N s/m): the field, or K_max T_nominal / 2 when negative.
double SimulatedDeviceDamping(const SimulatedDeviceDef& def);

/// A simulated PHANToM Desktop driven by a virtual hand that follows a stylus script.
class SimulatedDevice final : public HapticDevice {
 public:
  /// The device starts at rest at the script's start pose at t = 0. `def` must be valid
  /// (ValidateSimulatedDeviceDef).
  SimulatedDevice(const SimulatedDeviceDef& def, const StylusScript& script);
  /// A device whose hand follows `live_target` (a GUI's virtual stylus; must outlive the device),
  /// read at every Read. It starts at rest at the target's pose and never finishes.
  ///
  /// Design note (issue 15, item 3). The GUI moves the target once per frame (16-60 ms), so the
  /// newest target is a staircase; followed as is, each step is a hand velocity of step / 1 ms
  /// for one tick (a 1 mm step: 1 m/s, 4 N through the hand damper) and a jerk of the hand
  /// spring: the force chattered in contact and spiked on the approach. The hand instead moves
  /// from where it is to each new target over the interval since the previous one (clamped to
  /// [kLiveMinIntervalS, kLiveMaxIntervalS]), position linearly and rotation by slerp: a
  /// piecewise-linear path through the targets, one frame behind them, at the mouse's speed.
  /// Rejected: a low-pass filter on the target (smooth, but a lag that grows with its time
  /// constant at every speed, and no exact arrival at a target held still).
  SimulatedDevice(const SimulatedDeviceDef& def, const LatestValue<LiveTarget>* live_target);
  /// Bounds of the interval over which the live hand moves to a new target (s).
  static constexpr double kLiveMinIntervalS = 1e-3;
  static constexpr double kLiveMaxIntervalS = 0.1;

  const DeviceLimits& limits() const override { return def_.limits; }
  DeviceKind kind() const override { return DeviceKind::kSimulated; }

  /// Integrates from the previous Read to `time_s` (a smaller or equal time samples without
  /// integrating) and samples the quantised pose. Allocation-free.
  void Read(double time_s, DeviceSample* out) noexcept override;
  /// Commands the device force (N, world), held until the next Write; torque is ignored (3-DOF).
  /// A non-finite force is taken as zero (counted in rejected_forces()).
  void Write(const Eigen::Vector3d& force_n, const Eigen::Vector3d& torque_nm) noexcept override;

  bool finished() const noexcept override { return live_ == nullptr && player_.finished(); }
  double duration_s() const noexcept override;

  const SimulatedDeviceDef& def() const noexcept { return def_; }
  /// Damping b in use (N s/m).
  double device_damping_n_s_per_m() const noexcept { return damping_; }
  /// True (unquantised) position of the tip mass (m) and its velocity (m/s).
  const Eigen::Vector3d& true_position_m() const noexcept { return x_; }
  const Eigen::Vector3d& true_velocity_m_per_s() const noexcept { return v_; }
  /// The hand's target position at the last Read (m).
  const Eigen::Vector3d& hand_target_m() const noexcept { return target_m_; }
  /// Fault of the script segment playing at the last Read.
  ScriptFault active_fault() const noexcept { return fault_; }
  bool deadline_miss_requested() const noexcept override { return fault_ == ScriptFault::kDeadlineMiss; }
  const StylusScriptPlayer& player() const noexcept { return player_; }
  /// Writes whose force exceeded the peak force and were clipped.
  long force_clips() const noexcept { return force_clips_; }
  /// Writes with a non-finite force (taken as zero).
  long rejected_forces() const noexcept { return rejected_forces_; }
  /// Substeps integrated so far.
  long substeps() const noexcept { return substeps_; }

 private:
  SimulatedDeviceDef def_;
  double damping_ = 0.0;
  StylusScriptPlayer player_;
  const LatestValue<LiveTarget>* live_ = nullptr;
  std::uint32_t live_buttons_ = 0;
  // The live hand's current segment (design note above): from -> to (the target as the GUI wrote
  // it, and its quaternion, made once per segment), begun at live_begin_s_, lasting
  // live_interval_s_.
  Eigen::Vector3d live_from_m_ = Eigen::Vector3d::Zero();
  Eigen::Quaterniond live_from_q_ = Eigen::Quaterniond::Identity();
  core::Pose live_to_;
  Eigen::Quaterniond live_to_q_ = Eigen::Quaterniond::Identity();
  double live_begin_s_ = 0.0;
  double live_interval_s_ = kLiveMinIntervalS;
  double live_last_update_s_ = -1.0;
  double t_s_ = 0.0;
  Eigen::Vector3d x_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d v_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d target_m_ = Eigen::Vector3d::Zero();
  Eigen::Matrix3d rotation_ = Eigen::Matrix3d::Identity();
  Eigen::Vector3d angular_velocity_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d force_n_ = Eigen::Vector3d::Zero();
  ScriptFault fault_ = ScriptFault::kNone;
  long force_clips_ = 0;
  long rejected_forces_ = 0;
  long substeps_ = 0;
};

}  // namespace pliant::haptics
