#pragma once
/// \file stylus_script.h
/// The scripted stylus: a JSON file of timed moves and force-controlled segments (docs/SCRIPTS.md)
/// parsed into a plain StylusScript (SI units), and the StylusScriptPlayer that turns it into a
/// target pose at every tick.
///
/// Design note. The player is a small state machine advanced by Update(t, handle force): moves,
/// holds and faults are pure functions of time; press and slide segments close a loop on the force
/// the hand feels through an admittance law on an offset s along the press direction,
/// ds/dt = gain (F_target - f), |ds/dt| <= speed, gain = speed / F_target (explicit Euler between
/// Update calls; with a contact of stiffness K the loop is stable for dt gain K < 2, i.e. at 1 kHz,
/// 5 mm/s and 0.5 N up to K = 200 000 N/m). Press/slide segments thus have no fixed duration: the
/// player reports the actual end time once it has finished and, before that, an upper bound from
/// the file (max_duration_s). Rejected alternative: a precomputed trajectory of waypoints with
/// force "targets" resolved afterwards; it cannot react to the contact and hides the timeout case.
///
/// Time. The script starts at t = 0 at the start pose; Update() with t <= 0 returns it. Times passed
/// to Update() must not decrease (a smaller time is treated as the last one). Update() allocates
/// nothing and is deterministic: the same calls give bit-identical targets.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

#include "pliant/core/rod_solution.h"
#include "pliant/core/status.h"

namespace pliant::haptics {

/// Kind of a script segment.
enum class ScriptSegmentType { kMove, kHold, kPress, kSlide, kFault };

/// Time law of a move.
enum class ScriptInterpolation {
  kLinear,  ///< constant velocity.
  kSmooth,  ///< quintic ease 10 u^3 - 15 u^4 + 6 u^5: zero velocity and acceleration at both ends.
};

/// Fault injected by a "fault" segment.
enum class ScriptFault {
  kNone,
  kDeviceError,   ///< the device reports kDeviceErrorInjected.
  kNanPose,       ///< the device reports a NaN pose.
  kDeadlineMiss,  ///< the servo loop should treat the tick as over its deadline.
};

/// "none", "device_error", "nan_pose", "deadline_miss".
const char* ScriptFaultName(ScriptFault fault);

/// One segment of a script (SI units; only the fields of its type are meaningful).
struct ScriptSegment {
  ScriptSegmentType type = ScriptSegmentType::kHold;
  int line = 0;  ///< source line of the segment (0 when built in code), for messages.
  // move
  Eigen::Vector3d to_m = Eigen::Vector3d::Zero();  ///< move: end position, device frame (m).
  bool has_rotation = false;                      ///< move: false keeps the current rotation.
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();  ///< move: end rotation (unit).
  ScriptInterpolation interpolation = ScriptInterpolation::kSmooth;  ///< move: time law.
  double duration_s = 0.0;  ///< move, hold, fault: duration (s), > 0.
  // press, slide
  Eigen::Vector3d direction = Eigen::Vector3d::UnitZ();  ///< press/slide: unit pressing direction.
  double force_n = 0.0;         ///< press/slide: target pressing force (N), > 0.
  double speed_m_per_s = 0.0;   ///< press: approach speed; slide: speed along the path (m/s), > 0.
  double hold_s = 0.0;          ///< press: time regulating the force once reached (s), >= 0.
  double timeout_s = 5.0;       ///< press: longest approach (s), > 0.
  std::vector<Eigen::Vector3d> path_m;  ///< slide: polyline (>= 2 points), device frame (m).
  // fault
  ScriptFault fault = ScriptFault::kNone;  ///< fault: what to inject.
};

/// A parsed script. Plain data.
struct StylusScript {
  std::string source;       ///< file path or name, for messages.
  std::string description;  ///< free text.
  Eigen::Vector3d start_position_m = Eigen::Vector3d::Zero();            ///< start pose (m).
  Eigen::Quaterniond start_rotation = Eigen::Quaterniond::Identity();    ///< start rotation (unit).
  std::vector<ScriptSegment> segments;  ///< in order, non-empty.
  /// Upper bound of the script's duration (s): moves, holds and faults, press timeouts plus holds,
  /// slides at their speed along the path (first leg bounded from the nominal start point).
  double max_duration_s = 0.0;
};

/// Longest script accepted (s).
inline constexpr double kMaxScriptDuration_s = 3600.0;
/// Largest length coordinate accepted (m); keeps every derived length and duration finite.
inline constexpr double kMaxScriptLength_m = 1000.0;
/// Largest speed accepted (m/s).
inline constexpr double kMaxScriptSpeed_m_per_s = 1000.0;

/// Reads and parses the script file at `path` (docs/SCRIPTS.md). Errors name the file, the line,
/// the field and the rule: `script.json:14: segments[2].force must be > 0 (got -1)`.
core::Status ParseStylusScriptFile(const std::string& path, StylusScript* out);
/// Parses script text; `source` names it in messages.
core::Status ParseStylusScriptText(const std::string& text, const std::string& source,
                                   StylusScript* out);

/// Counters of recoverable script events.
struct ScriptWarnings {
  int press_timeouts = 0;  ///< presses whose force was never reached before their timeout.
};

/// Plays a StylusScript: target pose at time t from the last handle force felt.
class StylusScriptPlayer {
 public:
  StylusScriptPlayer() = default;
  /// Copies `script` (allocates) and rewinds to t = 0 at its start pose. A script built in code
  /// must satisfy the parser's rules; degenerate values (durations <= 0) end their segment at once.
  void Reset(const StylusScript& script);

  /// Advances to `t_s` and writes the target pose (world <- stylus). `handle_force_n` is the force
  /// the device applies to the hand (N, world), felt since the last call; the pressing force of a
  /// press or slide is f = -handle_force . direction. `fault_active` (may be null) receives the
  /// fault of the segment playing at t_s. Allocation-free, noexcept.
  void Update(double t_s, const Eigen::Vector3d& handle_force_n, core::Pose* target,
              ScriptFault* fault_active) noexcept;

  /// True once every segment has played.
  bool finished() const noexcept { return index_ >= segments(); }
  /// Actual end time once finished (s); before that the script's max_duration_s bound.
  double end_time_s() const noexcept { return finished() ? end_time_s_ : script_.max_duration_s; }
  /// Index of the segment playing (== number of segments once finished).
  int segment_index() const noexcept { return index_; }
  /// Current offset s of a press or slide along its direction (m), 0 otherwise.
  double press_offset_m() const noexcept { return offset_m_; }
  /// True while a press is regulating its force (the approach reached the force).
  bool press_holding() const noexcept { return holding_; }
  const ScriptWarnings& warnings() const noexcept { return warnings_; }
  const StylusScript& script() const noexcept { return script_; }

 private:
  int segments() const noexcept { return static_cast<int>(script_.segments.size()); }
  void BeginSegment(double start_s) noexcept;
  void EndSegment(double end_s) noexcept;
  void SlideBase(const ScriptSegment& seg, double sigma_m, Eigen::Vector3d* base) noexcept;

  StylusScript script_;
  ScriptWarnings warnings_;
  int index_ = 0;                 // segment playing
  double now_s_ = 0.0;            // time integrated so far
  double seg_start_s_ = 0.0;      // start time of the segment playing
  double hold_start_s_ = 0.0;     // press: when the force was reached
  double end_time_s_ = 0.0;       // when the last segment ended
  bool holding_ = false;          // press: regulating
  double offset_m_ = 0.0;         // press/slide offset along the direction
  double slide_first_leg_m_ = 0.0;  // slide: length of the leg from the start target to path[0]
  double slide_length_m_ = 0.0;     // slide: total length
  int slide_leg_ = 0;               // slide: path leg of the last base point (monotonic)
  double slide_leg_start_m_ = 0.0;  // slide: arc length at the start of slide_leg_
  Eigen::Vector3d seg_from_m_ = Eigen::Vector3d::Zero();  // target position at segment start
  Eigen::Quaterniond seg_from_rot_ = Eigen::Quaterniond::Identity();  // target rotation at start
  Eigen::Vector3d pos_m_ = Eigen::Vector3d::Zero();       // current target position
  Eigen::Quaterniond rot_ = Eigen::Quaterniond::Identity();  // current target rotation
};

}  // namespace pliant::haptics
