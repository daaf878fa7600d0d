#pragma once
/// \file replay_device.h
/// Replay of recorded poses: a device fed with timed poses (a `pliant run --trace` CSV or a
/// recording), sampled at the servo's times by sample-and-hold or by interpolation (positions
/// linearly, rotations by slerp). The velocity reported is the slope of the recorded interval
/// playing. Written forces are ignored (a replay cannot react).

#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

#include "pliant/haptics/device.h"

namespace pliant::haptics {

/// One recorded pose.
struct TimedPose {
  double time_s = 0.0;     ///< time of the sample (s), non-decreasing along a recording.
  core::Pose pose;         ///< world <- stylus.
  std::uint32_t buttons = 0;  ///< bit i: button i pressed.
};

/// How a replay samples between recorded poses.
enum class ReplayInterpolation {
  kHold,    ///< the last recorded pose at or before t (sample-and-hold).
  kLinear,  ///< linear in position, slerp in rotation; buttons held from the earlier sample.
};

/// Checks a recording: non-empty, finite times non-decreasing, finite positions, rotations
/// orthonormal within 1e-6. The error names `source`, the sample index and the rule.
core::Status ValidateTimedPoses(const std::vector<TimedPose>& poses, const std::string& source);

/// Reads the per-tick trace CSV of `pliant run --trace`: a header line naming the columns, which
/// must include t_s, px_m, py_m, pz_m, qw, qx, qy, qz (any order; "buttons" is read when present,
/// other columns are ignored), then one row per tick with as many fields as the header. Numbers by
/// std::from_chars (locale-independent), finite; times non-decreasing; quaternions non-zero
/// (normalised). Blank lines are skipped. Errors name the file, the line and the column:
/// `trace.csv:7: column qw: not a number (got "abc")`.
core::Status ReadPoseTraceCsv(const std::string& path, std::vector<TimedPose>* out);
/// The same from CSV text; `source` names it in messages.
core::Status ParsePoseTraceCsv(const std::string& text, const std::string& source, std::vector<TimedPose>* out);

/// A device that replays recorded poses.
class ReplayDevice final : public HapticDevice {
 public:
  /// `poses` must pass ValidateTimedPoses (an empty recording reports the identity pose at the
  /// origin and is finished at once).
  ReplayDevice(std::vector<TimedPose> poses, ReplayInterpolation interpolation,
               const DeviceLimits& limits = PhantomDesktopLimits());

  const DeviceLimits& limits() const override { return limits_; }
  DeviceKind kind() const override { return DeviceKind::kReplay; }

  /// The recorded pose at `time_s` (before the first sample: the first; after the last: the last).
  /// Times are expected non-decreasing (a cursor moves forward; an earlier time searches back).
  void Read(double time_s, DeviceSample* out) noexcept override;
  /// Ignored.
  void Write(const Eigen::Vector3d& force_n, const Eigen::Vector3d& torque_nm) noexcept override;

  /// True once a Read at or after the last sample's time has happened.
  bool finished() const noexcept override { return finished_; }
  /// Time of the last sample (s).
  double duration_s() const noexcept override;

  const std::vector<TimedPose>& poses() const noexcept { return poses_; }

 private:
  std::vector<TimedPose> poses_;
  std::vector<Eigen::Quaterniond> rotations_;  // poses_ rotations as unit quaternions
  ReplayInterpolation interpolation_;
  DeviceLimits limits_;
  std::size_t cursor_ = 0;  // index of the last sample at or before the last Read's time
  bool finished_ = false;
};

}  // namespace pliant::haptics
