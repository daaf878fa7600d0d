#pragma once
/// \file live_session.h
/// A run the app shows while it happens: the servo loop in real time driven by the virtual stylus
/// (or a PHANToM when its backend is built and a device answers), or a scripted stylus paced at a
/// chosen speed in virtual time (the UI script's runs: deterministic, so a test sees the same
/// frames). It runs curriculum::RunSession on a worker thread, so a trainee's attempt is scored
/// and recorded exactly as `pliant run --trainee` records it; an instructor's preview runs the
/// same way without a trainee (nothing recorded).
///
/// Threads: the servo thread (ticks), the worker (drains samples, scores, records), the UI
/// thread (this object's methods). The UI reads plain copies out of wait-free slots; nothing here
/// blocks the tick.
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "pliant/curriculum/scoring.h"
#include "pliant/curriculum/session_run.h"
#include "pliant/haptics/live_run.h"
#include "pliant/haptics/spsc_queue.h"

namespace pliant::app::gui {

struct LiveSessionOptions {
  std::string db_path;         ///< record here (empty: a preview, nothing recorded).
  std::string trainee;         ///< required when recording.
  std::string cohort;
  std::string pliant_version;
  /// Empty: interactive (virtual stylus, real time). Otherwise a stylus script (path or
  /// "@scripts/NAME.json") played in virtual time, paced at `speed` times real time.
  std::string script_path;
  double speed = 1.0;          ///< scripted runs: pace, > 0 (inf: as fast as possible).
  bool prefer_phantom = true;  ///< interactive: use a PHANToM when one answers.
};

/// What the trainee screen shows each frame (a copy).
struct LiveProgress {
  double elapsed_s = 0.0;            ///< run time (s).
  double time_target_s = 0.0;        ///< the scenario's target and limit (s).
  double time_limit_s = 0.0;
  double force_n = 0.0;              ///< |commanded force| now (N).
  int targets_touched = 0;           ///< target zones / probing sites reached so far.
  int targets_total = 0;
  double depth_reached_m = 0.0;      ///< canal: deepest tip depth along the path (m).
  double working_length_m = 0.0;     ///< canal: the working length (m).
  int forbidden_contacts = 0;
  int overshoots = 0;
  bool done = false;                 ///< everything reached: the trainee may finish.
};

/// One point of the force history (for the gauge's trace).
struct ForcePoint {
  double time_s = 0.0;
  float force_n = 0.0f;
};

class LiveSession {
 public:
  /// Starts the run of `scenario` (which must outlive the session) on a worker thread.
  static core::Status Start(const curriculum::LoadedScenario& scenario, const LiveSessionOptions& options,
                            std::unique_ptr<LiveSession>* out);
  ~LiveSession();  ///< Stops the run (as RequestStop) and joins the worker.

  /// UI thread: the virtual stylus's target (ignored by scripted and PHANToM runs).
  void SetTarget(const core::Pose& target, std::uint32_t buttons = 0);
  /// The stylus pose the run starts at (the scenario's script start, or the scene's rest pose).
  const core::Pose& start_pose() const;
  /// Ends the run (the trainee pressed Finish); the result follows when the worker is done.
  void RequestStop();
  bool finished() const;                       ///< the worker is done; result() is final.
  const curriculum::SessionRunResult& result() const;  ///< after finished().
  const core::Status& status() const;          ///< after finished(): the run's status.

  haptics::RodShapeFrame shape() const;        ///< the rod as the last tick left it.
  haptics::ServoSample latest() const;         ///< the newest sample.
  LiveProgress progress() const;               ///< updated by the worker at 20 Hz.
  /// Moves the force history gathered since the last call into `out` (appends).
  void DrainForces(std::vector<ForcePoint>* out);
  haptics::DeviceKind device() const;
  bool interactive() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  LiveSession();
};

}  // namespace pliant::app::gui
