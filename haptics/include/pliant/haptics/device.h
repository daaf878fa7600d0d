#pragma once
/// \file device.h
/// One interface for every haptic device backend: the simulated PHANToM Desktop, the scripted stylus,
/// the replay of recorded poses and, where its SDK is installed, a PHANToM / Geomagic Touch through
/// the OpenHaptics HD API. The servo loop (servo_loop.h) calls Read() at the start of a tick and
/// Write() at its end; both run inside the tick and so allocate nothing, lock nothing, do no I/O
/// and throw nothing.
///
/// Frames and units. The device frame is the scene's world frame (metres, the anatomy is placed in
/// the workspace by its object poses). A pose is world <- stylus: the stylus frame's origin is the
/// end of the gimbal where the instrument is mounted, its axes those the device reports. Forces
/// and torques are what the device applies to the hand, in the world frame (N, N m).

#include <Eigen/Core>
#include <cstdint>

#include "pliant/core/rod_solution.h"
#include "pliant/core/status.h"

namespace pliant::haptics {

/// What a device can render, from its data sheet (or, for OpenHaptics, from HD_NOMINAL_*).
struct DeviceLimits {
  Eigen::Vector3d workspace_min_m = Eigen::Vector3d::Constant(-0.08);  ///< usable box, device frame (m).
  Eigen::Vector3d workspace_max_m = Eigen::Vector3d::Constant(0.08);   ///< usable box, device frame (m).
  double peak_force_n = 7.9;           ///< largest force at any instant (N), > 0.
  double continuous_force_n = 1.75;    ///< largest force sustained indefinitely (N), (0, peak].
  /// Largest virtual stiffness the device renders stably at nominal_rate_hz (N/m), > 0
  /// (HD_NOMINAL_MAX_STIFFNESS). Through the passivity condition b > K T / 2 + |B| (Colgate and
  /// Schenkel 1997) this fixes the device's physical damping b = K_max T_nominal / 2.
  double max_stiffness_n_per_m = 1480.0;
  /// Largest virtual damping (N s/m), >= 0 (HD_NOMINAL_MAX_DAMPING); 0 means "not stated" (no cap
  /// beyond the passivity condition).
  double max_damping_n_s_per_m = 0.0;
  double nominal_rate_hz = 1000.0;     ///< servo rate the stiffness limit is stated at (Hz), > 0.
  double position_resolution_m = 0.023e-3;  ///< position quantisation (m), >= 0.
  bool torque_output = false;          ///< true for 6-DOF output devices.
  double peak_torque_n_m = 0.0;        ///< largest torque when torque_output (N m), >= 0.
};

/// Geomagic (SensAble) PHANToM Desktop data sheet: workspace 160 x 120 x 120 mm, 7.9 N peak and
/// 1.75 N continuous force, 0.023 mm nominal position resolution, stiffness 1.48 N/mm (z, the
/// weakest axis) at 1 kHz, 3-DOF force output.
DeviceLimits PhantomDesktopLimits();

/// Checks limits: finite, min < max on every axis, 0 < continuous <= peak, stiffness > 0, rate > 0,
/// resolution and damping >= 0. The error names the field and the rule.
core::Status ValidateDeviceLimits(const DeviceLimits& limits);

/// The device kinds the scene file and `pliant run --device` name.
enum class DeviceKind {
  kSimulated,  ///< simulated PHANToM Desktop driven by a virtual hand (simulated_device.h).
  kScripted,   ///< the stylus follows the script exactly (scripted_device.h).
  kReplay,     ///< recorded poses fed back (replay_device.h).
  kPhantom,    ///< OpenHaptics HD (phantom_device.h), only when built with the SDK.
};

/// "simulated", "scripted", "replay", "phantom".
const char* DeviceKindName(DeviceKind kind);

/// Bits of DeviceSample::error.
enum DeviceError : std::uint32_t {
  kDeviceErrorNone = 0,
  kDeviceErrorCommunication = 1u << 0,  ///< the device did not answer (HD_COMM_ERROR, ...).
  kDeviceErrorOverheat = 1u << 1,       ///< motor temperature limit (HD_WARM_MOTORS, ...).
  kDeviceErrorForce = 1u << 2,          ///< the device refused or clipped a force (HD_EXCEEDED_MAX_FORCE).
  kDeviceErrorOther = 1u << 3,          ///< any other device error.
  kDeviceErrorInjected = 1u << 4,       ///< a fault injected by a test or a script.
};

/// One sample of the device at the start of a tick.
struct DeviceSample {
  double time_s = 0.0;   ///< time of the sample (s): virtual or monotonic.
  core::Pose pose;       ///< world <- stylus (rotation, position_m).
  Eigen::Vector3d velocity_m_per_s = Eigen::Vector3d::Zero();          ///< of the stylus origin, world.
  Eigen::Vector3d angular_velocity_rad_per_s = Eigen::Vector3d::Zero();  ///< world.
  std::uint32_t buttons = 0;  ///< bit i: button i pressed.
  std::uint32_t error = kDeviceErrorNone;  ///< DeviceError bits; non-zero: the safety layer zeroes force.
};

/// A haptic device. Read() and Write() are called from the servo tick only.
class HapticDevice {
 public:
  virtual ~HapticDevice() = default;

  /// What the device can render.
  virtual const DeviceLimits& limits() const = 0;
  virtual DeviceKind kind() const = 0;

  /// Advances the device to `time_s` (non-decreasing between calls) and samples it. Allocation-free.
  virtual void Read(double time_s, DeviceSample* out) noexcept = 0;
  /// Commands the force (and, with torque_output, the torque) held until the next Write(), world
  /// frame (N, N m). The servo loop passes only values its safety layer has checked.
  virtual void Write(const Eigen::Vector3d& force_n, const Eigen::Vector3d& torque_nm) noexcept = 0;

  /// True once a scripted or replayed device has nothing more to play: the run ends.
  virtual bool finished() const noexcept { return false; }
  /// Time at which the device's script or recording ends (s); infinity when open-ended.
  virtual double duration_s() const noexcept;

  /// True while a scripted fault asks the servo loop to treat the tick as a deadline miss (a
  /// script's "fault": "deadline_miss"; the device itself cannot be late). Allocation-free.
  virtual bool deadline_miss_requested() const noexcept { return false; }

  /// True when the device's vendor scheduler calls the servo tick (OpenHaptics): the servo loop
  /// then registers its tick with StartServo() instead of running its own thread.
  virtual bool drives_servo() const noexcept { return false; }
  /// Tick callback a vendor scheduler calls once per servo period.
  using ServoCallback = void (*)(void* user) noexcept;
  /// Starts the vendor scheduler calling `callback(user)` every period. Default: an error.
  virtual core::Status StartServo(ServoCallback callback, void* user);
  /// Stops the vendor scheduler (no more callbacks once it returns).
  virtual void StopServo() {}
};

}  // namespace pliant::haptics
