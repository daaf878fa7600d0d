#pragma once
/// \file scripted_device.h
/// The scripted stylus as a device: the pose is the script player's target exactly (no dynamics),
/// for automated scenario tests. The player's force-controlled segments feel the force last
/// commanded with Write(). Fault segments show on the sample: "device_error" sets
/// kDeviceErrorInjected, "nan_pose" reports a NaN pose (for the safety layer to catch) and
/// "deadline_miss" is exposed through active_fault() for the servo loop to act on.

#include "pliant/haptics/device.h"
#include "pliant/haptics/stylus_script.h"

namespace pliant::haptics {

/// A device that plays a StylusScript exactly.
class ScriptedDevice final : public HapticDevice {
 public:
  /// Plays `script` (copied) with the given limits (default: PHANToM Desktop).
  explicit ScriptedDevice(const StylusScript& script, const DeviceLimits& limits = PhantomDesktopLimits());

  const DeviceLimits& limits() const override { return limits_; }
  DeviceKind kind() const override { return DeviceKind::kScripted; }
  /// Replaces the limits (validate them with ValidateDeviceLimits first).
  void set_limits(const DeviceLimits& limits) { limits_ = limits; }

  /// Advances the script to `time_s` with the last written force and samples the target pose.
  /// Velocity and angular velocity by finite difference against the previous Read (zero on the
  /// first one or when the time did not advance: then the previous values are kept).
  void Read(double time_s, DeviceSample* out) noexcept override;
  /// Stores the force the player's press and slide segments feel from the next Read on. A
  /// non-finite force is fed to the player as zero.
  void Write(const Eigen::Vector3d& force_n, const Eigen::Vector3d& torque_nm) noexcept override;

  bool finished() const noexcept override { return player_.finished(); }
  /// Actual end time once finished, otherwise the script's upper bound (s).
  double duration_s() const noexcept override { return player_.end_time_s(); }

  /// Fault of the segment playing at the last Read.
  ScriptFault active_fault() const noexcept { return fault_; }
  bool deadline_miss_requested() const noexcept override { return fault_ == ScriptFault::kDeadlineMiss; }
  const StylusScriptPlayer& player() const noexcept { return player_; }
  /// The force last written (N, world).
  const Eigen::Vector3d& last_force_n() const noexcept { return force_n_; }

 private:
  DeviceLimits limits_;
  StylusScriptPlayer player_;
  Eigen::Vector3d force_n_ = Eigen::Vector3d::Zero();
  ScriptFault fault_ = ScriptFault::kNone;
  bool has_previous_ = false;
  double previous_time_s_ = 0.0;
  core::Pose previous_pose_;
  Eigen::Vector3d velocity_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d angular_velocity_ = Eigen::Vector3d::Zero();
};

namespace internal {
/// Angular velocity (rad/s, world) that turns `from` into `to` in `dt_s`: the rotation vector of
/// to * from^T divided by dt.
Eigen::Vector3d AngularVelocity(const Eigen::Matrix3d& from, const Eigen::Matrix3d& to, double dt_s) noexcept;
}  // namespace internal

}  // namespace pliant::haptics
