#include "pliant/haptics/simulated_device.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "pliant/haptics/scripted_device.h"

namespace pliant::haptics {

core::Status ValidateSimulatedDeviceDef(const SimulatedDeviceDef& d) {
  if (auto s = ValidateDeviceLimits(d.limits); !s.ok()) return s;
  auto bad = [](const char* field, const char* rule, double got) {
    std::ostringstream os;
    os << "simulated device: \"" << field << "\" " << rule << " (got " << got << ")";
    return core::Status::Error(os.str());
  };
  auto finite = [](double v) { return std::isfinite(v); };
  if (!(finite(d.hand_stiffness_n_per_m) && d.hand_stiffness_n_per_m > 0))
    return bad("hand_stiffness", "must be > 0", d.hand_stiffness_n_per_m);
  if (!(finite(d.hand_damping_n_s_per_m) && d.hand_damping_n_s_per_m >= 0))
    return bad("hand_damping", "must be >= 0", d.hand_damping_n_s_per_m);
  if (!(finite(d.tip_mass_kg) && d.tip_mass_kg > 0)) return bad("tip_mass", "must be > 0", d.tip_mass_kg);
  if (!(finite(d.backdrive_friction_n) && d.backdrive_friction_n >= 0))
    return bad("backdrive_friction", "must be >= 0", d.backdrive_friction_n);
  if (!finite(d.device_damping_n_s_per_m))
    return bad("device_damping", "must be finite (negative: derived from the limits)", d.device_damping_n_s_per_m);
  if (!(finite(d.substep_s) && d.substep_s > 0 && d.substep_s <= 1e-3))
    return bad("substep", "must be in (0, 0.001] s", d.substep_s);
  return core::Status::Ok();
}

double SimulatedDeviceDamping(const SimulatedDeviceDef& d) {
  if (d.device_damping_n_s_per_m >= 0) return d.device_damping_n_s_per_m;
  return d.limits.max_stiffness_n_per_m / d.limits.nominal_rate_hz / 2.0;
}

SimulatedDevice::SimulatedDevice(const SimulatedDeviceDef& def, const StylusScript& script)
    : def_(def), damping_(SimulatedDeviceDamping(def)) {
  player_.Reset(script);
  core::Pose start;
  player_.Update(0.0, Eigen::Vector3d::Zero(), &start, &fault_);
  x_ = start.position_m;
  target_m_ = start.position_m;
  rotation_ = start.rotation;
}

SimulatedDevice::SimulatedDevice(const SimulatedDeviceDef& def, const LatestValue<LiveTarget>* live_target)
    : def_(def), damping_(SimulatedDeviceDamping(def)), live_(live_target) {
  const LiveTarget start = live_->Load();
  x_ = start.pose.position_m;
  target_m_ = start.pose.position_m;
  rotation_ = start.pose.rotation;
  live_from_m_ = start.pose.position_m;
  live_from_q_ = Eigen::Quaterniond(start.pose.rotation).normalized();
  live_to_ = start.pose;
  live_to_q_ = live_from_q_;
}

double SimulatedDevice::duration_s() const noexcept {
  return live_ != nullptr ? std::numeric_limits<double>::infinity() : player_.end_time_s();
}

void SimulatedDevice::Read(double time_s, DeviceSample* out) noexcept {
  const double t1 = std::isfinite(time_s) ? time_s : t_s_;
  const double dt = t1 > t_s_ ? t1 - t_s_ : 0.0;
  // The hand's target at t1, from the script fed with the force the hand feels.
  core::Pose target;
  if (live_ != nullptr) {
    // A live hand: the newest target, whole (seqlock copy); a torn write is retried, never waited on.
    LiveTarget live;
    if (live_->TryLoad(&live) && live.pose.position_m.allFinite() && live.pose.rotation.allFinite()) {
      live_buttons_ = live.buttons;
      if (live.pose.position_m != live_to_.position_m || live.pose.rotation != live_to_.rotation) {
        // A new target: a new segment from where the hand is now, over the interval since the
        // previous new target (the GUI's frame time).
        const double since = live_last_update_s_ < 0.0 ? kLiveMinIntervalS : t1 - live_last_update_s_;
        live_interval_s_ = std::clamp(since, kLiveMinIntervalS, kLiveMaxIntervalS);
        live_last_update_s_ = t1;
        live_from_m_ = target_m_;
        live_from_q_ = Eigen::Quaterniond(rotation_).normalized();
        live_to_ = live.pose;
        live_to_q_ = Eigen::Quaterniond(live.pose.rotation).normalized();
        live_begin_s_ = t_s_;  // the segment starts at the previous Read: it moves during this one
      }
    }
    const double s = std::clamp((t1 - live_begin_s_) / live_interval_s_, 0.0, 1.0);
    target.position_m = live_from_m_ + s * (live_to_.position_m - live_from_m_);
    target.rotation = s >= 1.0 ? live_to_.rotation : live_from_q_.slerp(s, live_to_q_).toRotationMatrix();
    fault_ = ScriptFault::kNone;
  } else {
    player_.Update(t1, force_n_, &target, &fault_);
  }
  if (dt > 0) {
    // Fixed substeps: n = ceil(dt / h), the 1e-9 absorbs the rounding of dt = t1 - t0.
    constexpr double kMaxSubsteps = 1e6;
    const double n_real = std::min(kMaxSubsteps, std::max(1.0, std::ceil(dt / def_.substep_s - 1e-9)));
    const int n = static_cast<int>(n_real);
    const double h = dt / n;
    const double m = def_.tip_mass_kg;
    const double kh = def_.hand_stiffness_n_per_m;
    const double bh = def_.hand_damping_n_s_per_m;
    const double fc = def_.backdrive_friction_n;
    const Eigen::Vector3d x0h = target_m_;
    const Eigen::Vector3d dxh = target.position_m - target_m_;
    const Eigen::Vector3d vh = dxh / dt;
    // Implicit damping: (m / h + B_h + b) v' = m v / h + F_explicit + F_fric.
    const double mass_h = m / h + bh + damping_;
    const Eigen::Vector3d& lo = def_.limits.workspace_min_m;
    const Eigen::Vector3d& hi = def_.limits.workspace_max_m;
    for (int k = 1; k <= n; ++k) {
      // Hand target at the end of the substep (linear across the Read interval).
      const Eigen::Vector3d xh = x0h + dxh * (static_cast<double>(k) / n);
      const Eigen::Vector3d p = (m / h) * v_ + kh * (xh - x_) + bh * vh + force_n_;
      // Coulomb friction by projection: stick when |p| <= F_c, else remove F_c along p.
      const double pn = p.norm();
      if (pn <= fc) v_.setZero();
      else v_ = p * ((1.0 - fc / pn) / mass_h);
      x_ += h * v_;
      // Inelastic end-stops at the workspace box.
      for (int i = 0; i < 3; ++i) {
        if (x_[i] < lo[i]) { x_[i] = lo[i]; v_[i] = std::max(0.0, v_[i]); }
        if (x_[i] > hi[i]) { x_[i] = hi[i]; v_[i] = std::min(0.0, v_[i]); }
      }
    }
    substeps_ += n;
    angular_velocity_ = internal::AngularVelocity(rotation_, target.rotation, dt);
    t_s_ = t1;
  }
  target_m_ = target.position_m;
  rotation_ = target.rotation;

  // Sample: encoder-quantised position, orientation from the target.
  out->time_s = t1;
  const double q = def_.limits.position_resolution_m;
  if (def_.quantize_position && q > 0) {
    for (int i = 0; i < 3; ++i) out->pose.position_m[i] = q * std::round(x_[i] / q);
  } else {
    out->pose.position_m = x_;
  }
  out->pose.rotation = rotation_;
  out->velocity_m_per_s = v_;
  out->angular_velocity_rad_per_s = angular_velocity_;
  out->buttons = live_buttons_;
  out->error = fault_ == ScriptFault::kDeviceError ? kDeviceErrorInjected : kDeviceErrorNone;
  if (fault_ == ScriptFault::kNanPose) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    out->pose.position_m.setConstant(nan);
    out->pose.rotation.setConstant(nan);
    out->velocity_m_per_s.setConstant(nan);
  }
}

void SimulatedDevice::Write(const Eigen::Vector3d& force_n, const Eigen::Vector3d& /*torque_nm*/) noexcept {
  if (!force_n.allFinite()) {
    ++rejected_forces_;
    force_n_.setZero();
    return;
  }
  const double f = force_n.norm();
  const double peak = def_.limits.peak_force_n;
  if (f > peak) {
    ++force_clips_;
    force_n_ = force_n * (peak / f);
  } else {
    force_n_ = force_n;
  }
}

}  // namespace pliant::haptics
