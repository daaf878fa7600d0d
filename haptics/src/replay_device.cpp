#include "pliant/haptics/replay_device.h"

#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

#include "pliant/core/user_file.h"
#include "pliant/haptics/scripted_device.h"

namespace pliant::haptics {

core::Status ValidateTimedPoses(const std::vector<TimedPose>& poses, const std::string& source) {
  if (poses.empty()) return core::Status::Error(source + ": the recording has no samples");
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const TimedPose& p = poses[i];
    const std::string where = source + ": sample " + std::to_string(i) + ": ";
    if (!std::isfinite(p.time_s)) return core::Status::Error(where + "time must be finite");
    if (i > 0 && p.time_s < poses[i - 1].time_s) {
      std::ostringstream os;
      os << where << "time must not decrease (" << p.time_s << " after " << poses[i - 1].time_s << ")";
      return core::Status::Error(os.str());
    }
    if (!p.pose.position_m.allFinite()) return core::Status::Error(where + "position must be finite");
    if (!p.pose.rotation.allFinite() ||
        !(p.pose.rotation.transpose() * p.pose.rotation).isApprox(Eigen::Matrix3d::Identity(), 1e-6) ||
        !(p.pose.rotation.determinant() > 0))
      return core::Status::Error(where + "rotation must be a rotation matrix (orthonormal, det +1)");
  }
  return core::Status::Ok();
}

// ---- CSV ---------------------------------------------------------------------------------------------
namespace {

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

void Split(std::string_view line, std::vector<std::string_view>* fields) {
  fields->clear();
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    if (comma == std::string_view::npos) {
      fields->push_back(Trim(line.substr(start)));
      return;
    }
    fields->push_back(Trim(line.substr(start, comma - start)));
    start = comma + 1;
  }
}

}  // namespace

core::Status ParsePoseTraceCsv(const std::string& text, const std::string& source, std::vector<TimedPose>* out) {
  static const char* const kRequired[] = {"t_s", "px_m", "py_m", "pz_m", "qw", "qx", "qy", "qz"};
  std::vector<TimedPose> poses;
  std::vector<std::string_view> fields;
  int column[8];
  int buttons_column = -1;
  std::size_t header_fields = 0;
  bool have_header = false;
  int line_no = 0;
  std::size_t pos = 0;
  while (pos <= text.size()) {
    const std::size_t nl = text.find('\n', pos);
    const std::string_view line(text.data() + pos, (nl == std::string::npos ? text.size() : nl) - pos);
    pos = nl == std::string::npos ? text.size() + 1 : nl + 1;
    ++line_no;
    if (Trim(line).empty()) continue;
    const std::string where = source + ":" + std::to_string(line_no) + ": ";
    Split(line, &fields);
    if (!have_header) {
      // Header: find each required column by name.
      for (int c = 0; c < 8; ++c) {
        column[c] = -1;
        for (std::size_t k = 0; k < fields.size(); ++k)
          if (fields[k] == kRequired[c]) column[c] = static_cast<int>(k);
        if (column[c] < 0)
          return core::Status::Error(where + "header must name the column " + kRequired[c] +
                                     " (needs t_s,px_m,py_m,pz_m,qw,qx,qy,qz)");
      }
      for (std::size_t k = 0; k < fields.size(); ++k)
        if (fields[k] == "buttons") buttons_column = static_cast<int>(k);
      header_fields = fields.size();
      have_header = true;
      continue;
    }
    if (fields.size() != header_fields)
      return core::Status::Error(where + "expected " + std::to_string(header_fields) + " fields as in the header (got " +
                                 std::to_string(fields.size()) + ")");
    double v[8];
    for (int c = 0; c < 8; ++c) {
      const std::string_view f = fields[static_cast<std::size_t>(column[c])];
      const char* end = f.data() + f.size();
      const auto r = std::from_chars(f.data(), end, v[c]);
      if (r.ec == std::errc::result_out_of_range)
        return core::Status::Error(where + "column " + kRequired[c] + ": out of the range of a double (got \"" +
                                   std::string(f) + "\")");
      if (r.ec != std::errc() || r.ptr != end || f.empty())
        return core::Status::Error(where + "column " + kRequired[c] + ": not a number (got \"" + std::string(f) + "\")");
      if (!std::isfinite(v[c]))
        return core::Status::Error(where + "column " + kRequired[c] + ": must be finite (got \"" + std::string(f) + "\")");
    }
    TimedPose p;
    p.time_s = v[0];
    if (!poses.empty() && p.time_s < poses.back().time_s) {
      std::ostringstream os;
      os << where << "column t_s: time must not decrease (" << p.time_s << " after " << poses.back().time_s << ")";
      return core::Status::Error(os.str());
    }
    p.pose.position_m = Eigen::Vector3d(v[1], v[2], v[3]);
    Eigen::Quaterniond q(v[4], v[5], v[6], v[7]);
    const double max_abs = q.coeffs().cwiseAbs().maxCoeff();
    if (!(max_abs > 0)) return core::Status::Error(where + "columns qw,qx,qy,qz: the quaternion must be non-zero");
    q.coeffs() /= max_abs;
    p.pose.rotation = q.normalized().toRotationMatrix();
    if (buttons_column >= 0) {
      const std::string_view f = fields[static_cast<std::size_t>(buttons_column)];
      double b = 0.0;
      const auto r = std::from_chars(f.data(), f.data() + f.size(), b);
      if (r.ec != std::errc() || r.ptr != f.data() + f.size() || f.empty() || !(b >= 0) || b > 4294967295.0 ||
          b != std::floor(b))
        return core::Status::Error(where + "column buttons: must be an integer in [0, 2^32) (got \"" + std::string(f) +
                                   "\")");
      p.buttons = static_cast<std::uint32_t>(b);
    }
    poses.push_back(p);
  }
  if (!have_header) return core::Status::Error(source + ": empty trace (no header line)");
  if (poses.empty()) return core::Status::Error(source + ": the trace has a header but no samples");
  *out = std::move(poses);
  return core::Status::Ok();
}

core::Status ReadPoseTraceCsv(const std::string& path, std::vector<TimedPose>* out) {
  // A pose trace of an hour at 10 kHz is about 400 MB of CSV: 1 GiB bounds it.
  std::string text;
  if (core::Status s = core::ReadUserFile(path, "trace file", std::size_t{1} << 30, &text);
      !s.ok()) {
    return s;
  }
  return ParsePoseTraceCsv(text, path, out);
}

// ---- device ------------------------------------------------------------------------------------------

ReplayDevice::ReplayDevice(std::vector<TimedPose> poses, ReplayInterpolation interpolation, const DeviceLimits& limits)
    : poses_(std::move(poses)), interpolation_(interpolation), limits_(limits) {
  rotations_.reserve(poses_.size());
  for (const TimedPose& p : poses_) rotations_.push_back(Eigen::Quaterniond(p.pose.rotation).normalized());
  finished_ = poses_.empty();
}

double ReplayDevice::duration_s() const noexcept { return poses_.empty() ? 0.0 : poses_.back().time_s; }

void ReplayDevice::Read(double time_s, DeviceSample* out) noexcept {
  out->time_s = time_s;
  out->buttons = 0;
  out->error = kDeviceErrorNone;
  out->angular_velocity_rad_per_s.setZero();
  out->velocity_m_per_s.setZero();
  if (poses_.empty()) {
    out->pose = core::Pose();
    return;
  }
  const double t = std::isnan(time_s) ? poses_[cursor_].time_s : time_s;
  // Move the cursor to the last sample at or before t (back when time went back).
  while (cursor_ > 0 && poses_[cursor_].time_s > t) --cursor_;
  while (cursor_ + 1 < poses_.size() && poses_[cursor_ + 1].time_s <= t) ++cursor_;
  const TimedPose& a = poses_[cursor_];
  out->buttons = a.buttons;
  if (t >= poses_.back().time_s) finished_ = true;
  const bool before = t < a.time_s;  // before the first sample
  const bool last = cursor_ + 1 >= poses_.size();
  if (before || last) {
    out->pose = a.pose;
    return;
  }
  const TimedPose& b = poses_[cursor_ + 1];
  const double span = b.time_s - a.time_s;  // > 0: equal times were skipped by the cursor
  out->velocity_m_per_s = (b.pose.position_m - a.pose.position_m) / span;
  out->angular_velocity_rad_per_s = internal::AngularVelocity(a.pose.rotation, b.pose.rotation, span);
  if (interpolation_ == ReplayInterpolation::kHold) {
    out->pose = a.pose;
    return;
  }
  const double u = (t - a.time_s) / span;
  out->pose.position_m = a.pose.position_m + (b.pose.position_m - a.pose.position_m) * u;
  out->pose.rotation = rotations_[cursor_].slerp(u, rotations_[cursor_ + 1]).toRotationMatrix();
}

void ReplayDevice::Write(const Eigen::Vector3d& /*force_n*/, const Eigen::Vector3d& /*torque_nm*/) noexcept {}

}  // namespace pliant::haptics
