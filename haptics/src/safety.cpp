#include "pliant/haptics/safety.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>

namespace pliant::haptics {

namespace {

core::Status Bad(const char* field, const char* rule, double got) {
  std::ostringstream os;
  os << "safety: \"" << field << "\" " << rule << " (got " << got << ")";
  return core::Status::Error(os.str());
}

bool Finite(const Eigen::Vector3d& v) { return std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z()); }

// Device physical damping inferred from its data-sheet stiffness: b = K_max T_nominal / 2 (N s/m).
double DevicePhysicalDamping(const DeviceLimits& limits) {
  return limits.max_stiffness_n_per_m / (2.0 * limits.nominal_rate_hz);
}

}  // namespace

const char* SafetyEventName(SafetyEvent event) {
  switch (event) {
    case kSafetyRampIn: return "ramp_in";
    case kSafetyFaultHold: return "fault_hold";
    case kSafetyPeakClamped: return "peak_clamped";
    case kSafetyContinuousClamped: return "continuous_clamped";
    case kSafetyTorqueClamped: return "torque_clamped";
    case kSafetyStiffnessLimited: return "stiffness_limited";
    case kSafetyDampingLimited: return "damping_limited";
    case kSafetyDeadlineMiss: return "deadline_miss";
    case kSafetyDeviceError: return "device_error";
    case kSafetyNonFiniteInput: return "non_finite_input";
    case kSafetyNonFiniteOutput: return "non_finite_output";
    case kSafetyClientFailed: return "client_failed";
    case kSafetyClientWarning: return "client_warning";
    case kSafetyWorkspaceExit: return "workspace_exit";
    case kSafetyImplausibleForce: return "implausible_force";
    case kSafetyEventNone: break;
  }
  return "unknown";
}

int SafetyEventIndex(SafetyEvent event) {
  const std::uint32_t bits = static_cast<std::uint32_t>(event);
  if (bits == 0 || (bits & (bits - 1)) != 0) return -1;
  int index = 0;
  while ((bits >> index) != 1u) ++index;
  return index < kSafetyEventKinds ? index : -1;
}

std::int64_t SafetyReport::TicksOf(SafetyEvent event) const {
  const int i = SafetyEventIndex(event);
  return i < 0 ? 0 : tick_count[static_cast<std::size_t>(i)];
}

std::int64_t SafetyReport::EpisodesOf(SafetyEvent event) const {
  const int i = SafetyEventIndex(event);
  return i < 0 ? 0 : episode_count[static_cast<std::size_t>(i)];
}

core::Status ValidateSafetyDef(const SafetyDef& d) {
  if (!(std::isfinite(d.ramp_in_s) && d.ramp_in_s >= 0)) return Bad("ramp_in_s", "must be >= 0", d.ramp_in_s);
  if (!(std::isfinite(d.ramp_after_fault_s) && d.ramp_after_fault_s >= 0))
    return Bad("ramp_after_fault_s", "must be >= 0", d.ramp_after_fault_s);
  if (!(std::isfinite(d.fault_hold_s) && d.fault_hold_s >= 0))
    return Bad("fault_hold_s", "must be >= 0", d.fault_hold_s);
  if (!(std::isfinite(d.continuous_tau_s) && d.continuous_tau_s > 0))
    return Bad("continuous_tau_s", "must be > 0", d.continuous_tau_s);
  if (!(std::isfinite(d.deadline_cost_fraction) && d.deadline_cost_fraction > 0 && d.deadline_cost_fraction <= 1))
    return Bad("deadline_cost_fraction", "must be in (0, 1]", d.deadline_cost_fraction);
  if (!(std::isfinite(d.deadline_late_periods) && d.deadline_late_periods > 0))
    return Bad("deadline_late_periods", "must be > 0", d.deadline_late_periods);
  if (!(std::isfinite(d.workspace_margin_m) && d.workspace_margin_m >= 0))
    return Bad("workspace_margin_m", "must be >= 0", d.workspace_margin_m);
  return core::Status::Ok();
}

// ---- Passivity (Colgate and Schenkel 1997: b > K T / 2 + |B|) -------------------------------------

double MaxPassiveStiffness(const DeviceLimits& limits, double rate_hz, double virtual_damping_n_s_per_m) {
  if (!(rate_hz > 0) || !std::isfinite(rate_hz) || !std::isfinite(virtual_damping_n_s_per_m)) return 0.0;
  const double b = DevicePhysicalDamping(limits);
  // K < 2 (b - |B|) / T, T = 1 / rate; capped at the data-sheet stiffness (see safety.h).
  const double k = 2.0 * (b - std::abs(virtual_damping_n_s_per_m)) * rate_hz;
  return std::clamp(k, 0.0, limits.max_stiffness_n_per_m);
}

double MaxPassiveDamping(const DeviceLimits& limits, double rate_hz, double stiffness_n_per_m) {
  if (!(rate_hz > 0) || !std::isfinite(rate_hz) || !std::isfinite(stiffness_n_per_m)) return 0.0;
  const double b = DevicePhysicalDamping(limits);
  // |B| < b - K T / 2.
  double damping = std::max(0.0, b - std::abs(stiffness_n_per_m) / (2.0 * rate_hz));
  if (limits.max_damping_n_s_per_m > 0) damping = std::min(damping, limits.max_damping_n_s_per_m);
  return damping;
}

PassiveMaterial LimitToPassive(const DeviceLimits& limits, double rate_hz, double stiffness_n_per_m,
                               double damping_n_s_per_m) {
  PassiveMaterial m;
  double k = stiffness_n_per_m;
  double b = damping_n_s_per_m;
  // Bad values cannot be rendered at all: render nothing and say so.
  if (!std::isfinite(k) || k < 0) {
    k = 0.0;
    m.events |= kSafetyStiffnessLimited;
  }
  if (!std::isfinite(b) || b < 0) {
    b = 0.0;
    m.events |= kSafetyDampingLimited;
  }
  // Stiffness first (the wall's feel), then the damping passivity leaves at that stiffness.
  const double k_max = MaxPassiveStiffness(limits, rate_hz, 0.0);
  if (k > k_max) {
    k = k_max;
    m.events |= kSafetyStiffnessLimited;
  }
  const double b_max = MaxPassiveDamping(limits, rate_hz, k);
  if (b > b_max) {
    b = b_max;
    m.events |= kSafetyDampingLimited;
  }
  m.stiffness_n_per_m = k;
  m.damping_n_s_per_m = b;
  return m;
}

// ---- SafetyGovernor --------------------------------------------------------------------------------

core::Status SafetyGovernor::Create(const DeviceLimits& limits, double rate_hz, const SafetyDef& def,
                                    SafetyGovernor* out) {
  if (core::Status s = ValidateDeviceLimits(limits); !s.ok()) return s;
  if (!(std::isfinite(rate_hz) && rate_hz > 0)) return Bad("rate_hz", "must be > 0", rate_hz);
  if (core::Status s = ValidateSafetyDef(def); !s.ok()) return s;
  SafetyGovernor g;
  g.limits_ = limits;
  g.def_ = def;
  g.rate_hz_ = rate_hz;
  g.period_s_ = 1.0 / rate_hz;
  // Exact discretisation of the first-order low-pass tau m' = |F|^2 - m over one tick (ZOH).
  g.thermal_alpha_ = -std::expm1(-g.period_s_ / def.continuous_tau_s);
  // Whole ticks covering the hold (>= fault_hold_s); the 1e-9 absorbs 0.1 * 1000 = 100.00000000000001.
  g.hold_ticks_ = static_cast<std::int64_t>(std::ceil(def.fault_hold_s * rate_hz - 1e-9));
  g.ramp_start_tick_ = 0;
  g.ramp_ticks_ = static_cast<std::int64_t>(std::llround(def.ramp_in_s * rate_hz));
  g.report_.first_time_s.fill(std::numeric_limits<double>::quiet_NaN());
  g.report_.last_time_s.fill(std::numeric_limits<double>::quiet_NaN());
  *out = g;
  return core::Status::Ok();
}

void SafetyGovernor::Raise(SafetyEvent event, double value) noexcept {
  if (tick_events_ & event) return;  // once per tick
  tick_events_ |= event;
  const int i = SafetyEventIndex(event);
  if (i < 0) return;
  const auto k = static_cast<std::size_t>(i);
  ++report_.tick_count[k];
  report_.last_time_s[k] = time_s_;
  // A new episode when the kind was not raised on the previous tick.
  if (previous_events_ & event) return;
  ++report_.episode_count[k];
  if (std::isnan(report_.first_time_s[k])) report_.first_time_s[k] = time_s_;
  if (report_.log_size < kSafetyLogCapacity) {
    report_.log[static_cast<std::size_t>(report_.log_size++)] = SafetyEventRecord{time_s_, tick_, event, value};
  } else {
    ++report_.log_overflow;
  }
}

void SafetyGovernor::RecordSetupEvent(SafetyEvent event, double value) noexcept {
  // Setup events are not tick events: log them as their own episodes at tick -1.
  const std::uint32_t saved_tick_events = tick_events_;
  const std::uint32_t saved_previous = previous_events_;
  const std::int64_t saved_tick = tick_;
  const double saved_time = time_s_;
  tick_events_ = 0;
  previous_events_ = 0;
  tick_ = -1;
  time_s_ = 0.0;
  Raise(event, value);
  tick_events_ = saved_tick_events;
  previous_events_ = saved_previous;
  tick_ = saved_tick;
  time_s_ = saved_time;
}

bool SafetyGovernor::CheckInput(const DeviceSample& sample) noexcept {
  ++tick_;
  time_s_ = sample.time_s;
  previous_events_ = tick_events_;
  tick_events_ = 0;
  // Device error bits: a fault this tick.
  if (sample.error != kDeviceErrorNone) Raise(kSafetyDeviceError, static_cast<double>(sample.error));
  // Every input number finite: a fault this tick, and the client must not see the sample.
  bool finite = Finite(sample.pose.position_m) && Finite(sample.velocity_m_per_s) &&
                Finite(sample.angular_velocity_rad_per_s) && std::isfinite(sample.time_s);
  for (int i = 0; i < 9; ++i) finite = finite && std::isfinite(sample.pose.rotation.data()[i]);
  if (!finite) {
    Raise(kSafetyNonFiniteInput, 0.0);
    return false;
  }
  // Workspace (+ margin): Euclidean distance outside the box.
  const Eigen::Vector3d lo = limits_.workspace_min_m.array() - def_.workspace_margin_m;
  const Eigen::Vector3d hi = limits_.workspace_max_m.array() + def_.workspace_margin_m;
  const Eigen::Vector3d p = sample.pose.position_m;
  const Eigen::Vector3d outside = (lo - p).cwiseMax(p - hi).cwiseMax(0.0);
  const double distance = outside.norm();
  if (distance > 0) Raise(kSafetyWorkspaceExit, distance);
  return true;
}

void SafetyGovernor::ReportDeadlineMiss(double value_s) noexcept { Raise(kSafetyDeadlineMiss, value_s); }

double SafetyGovernor::RampScale(std::int64_t tick) const noexcept {
  if (ramp_ticks_ <= 0) return tick >= ramp_start_tick_ ? 1.0 : 0.0;
  const double s = std::clamp(static_cast<double>(tick - ramp_start_tick_) / static_cast<double>(ramp_ticks_), 0.0, 1.0);
  return def_.ramp_shape == RampShape::kSmoothstep ? s * s * (3.0 - 2.0 * s) : s;
}

double SafetyGovernor::rms_force_n() const noexcept { return std::sqrt(thermal_mean_sq_); }

void SafetyGovernor::Filter(const ServoClientOutput& client, double cost_s, double user_scale,
                            Eigen::Vector3d* force_n, Eigen::Vector3d* torque_nm) noexcept {
  // Client output checks.
  if (!client.ok) Raise(kSafetyClientFailed, 0.0);
  if (client.flags != 0) Raise(kSafetyClientWarning, static_cast<double>(client.flags));
  // A physically impossible request is a fault, not a clamp to the device's peak (a diverged
  // simulation clamped to 7.9 N is 7.9 N in the hand for as long as it lasts).
  if (client.implausible ||
      (client.force_bound_n > 0.0 && Finite(client.force_n) && client.force_n.norm() > client.force_bound_n))
    Raise(kSafetyImplausibleForce, Finite(client.force_n) ? client.force_n.norm() : 0.0);
  if (!Finite(client.force_n) || (limits_.torque_output && !Finite(client.torque_nm)))
    Raise(kSafetyNonFiniteOutput, 0.0);
  // Deadline watchdog on this tick's own cost.
  if (cost_s >= 0 && cost_s > def_.deadline_cost_fraction * period_s_) Raise(kSafetyDeadlineMiss, cost_s);

  bool fault = (tick_events_ & kSafetyFaultMask) != 0;
  if (def_.workspace_exit_is_fault && (tick_events_ & kSafetyWorkspaceExit)) fault = true;

  Eigen::Vector3d force = Eigen::Vector3d::Zero();
  Eigen::Vector3d torque = Eigen::Vector3d::Zero();
  double scale = 0.0;
  if (fault) {
    // Zero now; the hold and the ramp restart from this tick.
    last_fault_tick_ = tick_;
    in_fault_ = true;
  } else {
    if (in_fault_) {
      // First clean tick after a fault: the ramp's zero point is the last hold tick.
      in_fault_ = false;
      ramp_start_tick_ = last_fault_tick_ + hold_ticks_;
      ramp_ticks_ = static_cast<std::int64_t>(std::llround(def_.ramp_after_fault_s * rate_hz_));
    }
    if (last_fault_tick_ >= 0 && tick_ <= last_fault_tick_ + hold_ticks_) {
      Raise(kSafetyFaultHold, static_cast<double>(tick_ - last_fault_tick_) * period_s_);
    } else {
      scale = RampScale(tick_);
      if (scale < 1.0) Raise(kSafetyRampIn, scale);
    }
  }

  if (scale > 0) {
    // Peak clamp on the request, direction kept.
    force = client.force_n;
    const double requested = force.norm();
    if (requested > limits_.peak_force_n) {
      Raise(kSafetyPeakClamped, requested);
      force *= limits_.peak_force_n / requested;
    }
    const double u = std::isfinite(user_scale) ? std::clamp(user_scale, 0.0, 1.0) : 0.0;
    force *= scale * u;
    // Continuous clamp: keep the thermal mean at or below Fc^2.
    const double fc2 = limits_.continuous_force_n * limits_.continuous_force_n;
    const double allowed_sq = std::max(0.0, thermal_mean_sq_ + (fc2 - thermal_mean_sq_) / thermal_alpha_);
    const double f2 = force.squaredNorm();
    if (f2 > allowed_sq) {
      Raise(kSafetyContinuousClamped, std::sqrt(f2));
      force *= std::sqrt(allowed_sq / f2);
    }
    // Torque on 6-DOF devices: peak clamp and the same scale.
    if (limits_.torque_output) {
      torque = client.torque_nm;
      const double t = torque.norm();
      if (t > limits_.peak_torque_n_m) {
        Raise(kSafetyTorqueClamped, t);
        torque = t > 0 ? Eigen::Vector3d(torque * (limits_.peak_torque_n_m / t)) : Eigen::Vector3d::Zero();
      }
      torque *= scale * u;
    }
  }
  // Thermal model update with what is commanded.
  thermal_mean_sq_ += thermal_alpha_ * (force.squaredNorm() - thermal_mean_sq_);

  force_scale_ = scale;
  ++report_.ticks;
  if (scale == 0.0) ++report_.zero_force_ticks;
  *force_n = force;
  *torque_nm = torque;
}

}  // namespace pliant::haptics
