// Handle-force smoothing (force_filter.h): the seed's linear interpolation, a slew-rate limit and
// an exactly discretised critically damped second-order filter, with their lag measured.

#include "pliant/core/force_filter.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

namespace pliant::core {

namespace {

constexpr double kTwoPi = 2.0 * 3.14159265358979323846;

std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%g", v);
  return buf;
}

}  // namespace

Status ValidateForceFilterDef(const ForceFilterDef& d) {
  const std::string w = "force filter: ";
  if (!std::isfinite(d.dt_s) || !(d.dt_s > 0.0)) {
    return Status::Error(w + "\"dt_s\" must be finite and > 0 (got " + Num(d.dt_s) + ")");
  }
  switch (d.kind) {
    case ForceFilterKind::kNone: break;
    case ForceFilterKind::kLinearInterpolation:
      if (d.interpolation_ticks < 1) {
        return Status::Error(w + "\"interpolation_ticks\" must be >= 1 (got " +
                             std::to_string(d.interpolation_ticks) + ")");
      }
      break;
    case ForceFilterKind::kSlewRate:
      if (!std::isfinite(d.max_change_per_tick) || !(d.max_change_per_tick > 0.0)) {
        return Status::Error(w + "\"max_change_per_tick\" must be finite and > 0 (got " +
                             Num(d.max_change_per_tick) + ")");
      }
      break;
    case ForceFilterKind::kCriticallyDamped: {
      const double a = d.natural_frequency_rad_per_s * d.dt_s;
      if (!std::isfinite(a) || !(a > 0.0) || a > kTwoPi) {
        return Status::Error(w + "\"natural_frequency_rad_per_s\" must be > 0 and at most 2 pi / "
                                 "dt_s (got " + Num(d.natural_frequency_rad_per_s) + ")");
      }
      break;
    }
  }
  return Status::Ok();
}

Status ForceFilter::Create(const ForceFilterDef& def, ForceFilter* out) {
  if (Status st = ValidateForceFilterDef(def); !st.ok()) return st;
  ForceFilter f;
  f.def_ = def;
  f.decay_ = std::exp(-def.natural_frequency_rad_per_s * def.dt_s);
  *out = f;
  return Status::Ok();
}

void ForceFilter::Reset(const Eigen::Vector3d& value) {
  output_ = start_ = goal_ = value;
  rate_.setZero();
  ticks_ = def_.interpolation_ticks;
}

const Eigen::Vector3d& ForceFilter::Update(const Eigen::Vector3d& target) {
  // Fail safe: a bad target commands zero force now, not after the filter's lag.
  if (!target.allFinite()) {
    ++rejected_;
    Reset(Eigen::Vector3d::Zero());
    return output_;
  }
  switch (def_.kind) {
    case ForceFilterKind::kNone:
      output_ = target;
      break;
    case ForceFilterKind::kLinearInterpolation: {
      // A new target restarts the ramp from the current output; N ticks later it is reached.
      if (target != goal_) {
        start_ = output_;
        goal_ = target;
        ticks_ = 0;
      }
      const int n = def_.interpolation_ticks;
      ticks_ = std::min(ticks_ + 1, n);
      output_ = (ticks_ == n) ? goal_
                              : Eigen::Vector3d(start_ + (static_cast<double>(ticks_) / n) *
                                                             (goal_ - start_));
      break;
    }
    case ForceFilterKind::kSlewRate: {
      // Move toward the target by at most the limit, keeping the direction.
      const Eigen::Vector3d d = target - output_;
      const double len = d.norm();
      const double limit = def_.max_change_per_tick;
      output_ = (len <= limit) ? target : Eigen::Vector3d(output_ + (limit / len) * d);
      break;
    }
    case ForceFilterKind::kCriticallyDamped: {
      // Exact solution over one tick with the target held: e = x - u obeys
      // e'' + 2 w e' + w^2 e = 0, so e(t) = (e0 + (v0 + w e0) t) e^{-w t},
      // v(t) = (v0 - w (v0 + w e0) t) e^{-w t}.
      const double w = def_.natural_frequency_rad_per_s, h = def_.dt_s;
      const Eigen::Vector3d e0 = output_ - target;
      const Eigen::Vector3d b = rate_ + w * e0;
      output_ = target + decay_ * (e0 + h * b);
      rate_ = decay_ * (rate_ - (w * h) * b);
      break;
    }
  }
  return output_;
}

ForceFilterResponse MeasureForceFilter(const ForceFilterDef& def, double step,
                                       double ramp_per_tick, int ticks) {
  ForceFilterResponse r;
  ForceFilter f;
  if (!ForceFilter::Create(def, &f).ok() || ticks < 1) return r;
  // 1. Step from rest: largest change per tick, overshoot, settling within 1 %.
  const Eigen::Vector3d target(step, 0.0, 0.0);
  double previous = 0.0;
  for (int k = 1; k <= ticks; ++k) {
    const double y = f.Update(target).x();
    r.step_max_change = std::max(r.step_max_change, std::abs(y - previous));
    r.step_overshoot = std::max(r.step_overshoot, (y - step) / step);
    if (std::abs(y - step) > 0.01 * std::abs(step)) r.step_settle_ticks = k + 1;
    previous = y;
  }
  // 2. Ramp from rest: delay once steady, (target - output) / slope at the last tick.
  f.Reset();
  double y = 0.0, u = 0.0;
  for (int k = 1; k <= ticks; ++k) {
    u = ramp_per_tick * k;
    y = f.Update(Eigen::Vector3d(u, 0.0, 0.0)).x();
  }
  r.ramp_delay_ticks = (u - y) / ramp_per_tick;
  return r;
}

double CriticallyDampedRampDelayTicks(double a) {
  const double q = std::exp(-a);
  return q / (1.0 - q) + a * q / ((1.0 - q) * (1.0 - q));
}

}  // namespace pliant::core
