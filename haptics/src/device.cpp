#include "pliant/haptics/device.h"

#include <cmath>
#include <limits>
#include <sstream>

namespace pliant::haptics {

DeviceLimits PhantomDesktopLimits() {
  DeviceLimits l;
  // Workspace 160 W x 120 H x 120 D mm, centred on the device origin (x right, y up, z toward the user).
  l.workspace_min_m = Eigen::Vector3d(-0.080, -0.060, -0.060);
  l.workspace_max_m = Eigen::Vector3d(0.080, 0.060, 0.060);
  l.peak_force_n = 7.9;
  l.continuous_force_n = 1.75;
  l.max_stiffness_n_per_m = 1480.0;  // z axis, the weakest (x 1.86, y 2.35 N/mm)
  l.max_damping_n_s_per_m = 0.0;
  l.nominal_rate_hz = 1000.0;
  l.position_resolution_m = 0.023e-3;
  l.torque_output = false;
  l.peak_torque_n_m = 0.0;
  return l;
}

core::Status ValidateDeviceLimits(const DeviceLimits& l) {
  auto bad = [](const char* field, const std::string& rule, double got) {
    std::ostringstream os;
    os << "device limits: \"" << field << "\" " << rule << " (got " << got << ")";
    return core::Status::Error(os.str());
  };
  for (int i = 0; i < 3; ++i) {
    if (!std::isfinite(l.workspace_min_m[i])) return bad("workspace_min", "must be finite", l.workspace_min_m[i]);
    if (!std::isfinite(l.workspace_max_m[i])) return bad("workspace_max", "must be finite", l.workspace_max_m[i]);
    if (!(l.workspace_min_m[i] < l.workspace_max_m[i]))
      return bad("workspace_max", "must exceed workspace_min on every axis", l.workspace_max_m[i]);
  }
  if (!(std::isfinite(l.peak_force_n) && l.peak_force_n > 0)) return bad("peak_force", "must be > 0", l.peak_force_n);
  if (!(std::isfinite(l.continuous_force_n) && l.continuous_force_n > 0 &&
        l.continuous_force_n <= l.peak_force_n))
    return bad("continuous_force", "must be in (0, peak_force]", l.continuous_force_n);
  if (!(std::isfinite(l.max_stiffness_n_per_m) && l.max_stiffness_n_per_m > 0))
    return bad("max_stiffness", "must be > 0", l.max_stiffness_n_per_m);
  if (!(std::isfinite(l.max_damping_n_s_per_m) && l.max_damping_n_s_per_m >= 0))
    return bad("max_damping", "must be >= 0", l.max_damping_n_s_per_m);
  if (!(std::isfinite(l.nominal_rate_hz) && l.nominal_rate_hz > 0))
    return bad("nominal_rate_hz", "must be > 0", l.nominal_rate_hz);
  if (!(std::isfinite(l.position_resolution_m) && l.position_resolution_m >= 0))
    return bad("position_resolution", "must be >= 0", l.position_resolution_m);
  if (!(std::isfinite(l.peak_torque_n_m) && l.peak_torque_n_m >= 0))
    return bad("peak_torque", "must be >= 0", l.peak_torque_n_m);
  return core::Status::Ok();
}

const char* DeviceKindName(DeviceKind kind) {
  switch (kind) {
    case DeviceKind::kSimulated: return "simulated";
    case DeviceKind::kScripted: return "scripted";
    case DeviceKind::kReplay: return "replay";
    case DeviceKind::kPhantom: return "phantom";
  }
  return "unknown";
}

double HapticDevice::duration_s() const noexcept { return std::numeric_limits<double>::infinity(); }

core::Status HapticDevice::StartServo(ServoCallback, void*) {
  return core::Status::Error(std::string(DeviceKindName(kind())) +
                             " device: has no vendor servo scheduler (the servo loop runs its own thread)");
}

}  // namespace pliant::haptics
