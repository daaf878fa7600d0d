#include "pliant/haptics/scripted_device.h"

#include <cmath>
#include <limits>

namespace pliant::haptics {

namespace internal {
Eigen::Vector3d AngularVelocity(const Eigen::Matrix3d& from, const Eigen::Matrix3d& to, double dt_s) noexcept {
  if (!(dt_s > 0)) return Eigen::Vector3d::Zero();
  const Eigen::AngleAxisd aa(Eigen::Matrix3d(to * from.transpose()));
  return aa.axis() * (aa.angle() / dt_s);
}
}  // namespace internal

ScriptedDevice::ScriptedDevice(const StylusScript& script, const DeviceLimits& limits) : limits_(limits) {
  player_.Reset(script);
}

void ScriptedDevice::Read(double time_s, DeviceSample* out) noexcept {
  core::Pose pose;
  player_.Update(time_s, force_n_, &pose, &fault_);
  // Finite differences against the previous sample.
  if (has_previous_ && time_s > previous_time_s_) {
    const double dt = time_s - previous_time_s_;
    velocity_ = (pose.position_m - previous_pose_.position_m) / dt;
    angular_velocity_ = internal::AngularVelocity(previous_pose_.rotation, pose.rotation, dt);
  }
  if (!has_previous_ || time_s > previous_time_s_) {
    previous_time_s_ = time_s;
    previous_pose_ = pose;
    has_previous_ = true;
  }
  out->time_s = time_s;
  out->pose = pose;
  out->velocity_m_per_s = velocity_;
  out->angular_velocity_rad_per_s = angular_velocity_;
  out->buttons = 0;
  out->error = kDeviceErrorNone;
  if (fault_ == ScriptFault::kDeviceError) out->error |= kDeviceErrorInjected;
  if (fault_ == ScriptFault::kNanPose) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    out->pose.position_m.setConstant(nan);
    out->pose.rotation.setConstant(nan);
    out->velocity_m_per_s.setConstant(nan);
  }
}

void ScriptedDevice::Write(const Eigen::Vector3d& force_n, const Eigen::Vector3d& /*torque_nm*/) noexcept {
  force_n_ = force_n.allFinite() ? force_n : Eigen::Vector3d::Zero();
}

}  // namespace pliant::haptics
