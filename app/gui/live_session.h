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
///
/// Design note. The live servo status (rate, jitter p99 over the last second, overruns,
/// SCHED_FIFO) is the loop's own statistics, which RunScene copies into SceneRunOptions::live.stats
/// from its draining thread; the safety state (recent faults, force scale) comes from the samples.
/// In virtual time the rate is the nominal one and the jitter 0. Progress (LiveProgress) is the
/// session's own score so far (RunSession's observer hands its scorer to the worker), published at
/// most every 50 ms of wall time and once at the end from the final score. Scripted runs are
/// paced by sleeping in the observer: virtual time stays deterministic whatever the pacing (the tick's time is k / rate exactly).
/// Rejected: reading RunSession's result while it runs (not thread-safe), a second servo loop
/// (two loops would fight for the device).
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

struct ServoStatus;

struct LiveSessionOptions {
  std::string db_path;         ///< record here (empty: a preview, nothing recorded).
  std::string trainee;         ///< required when recording.
  std::string cohort;
  std::string pliant_version;
  /// Empty: interactive (virtual stylus, real time). Otherwise a stylus script (path, a shipped
  /// script's name, or "@scripts/NAME.json") played in virtual time, paced at `speed` times real time.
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

/// The servo's status as the status bar shows it (see the design note). Plain data.
struct LiveServoStats {
  bool running = false;           ///< samples are arriving (false before the first, after the end).
  bool realtime = false;
  double rate_hz = 0.0;           ///< the loop's last complete 1 s window (virtual time: nominal).
  double jitter_p99_s = 0.0;      ///< the loop's p99 |period - T| of that window (s); 0 in virtual time.
  std::int64_t overruns = 0;      ///< the loop's deadline misses so far.
  bool fifo = false;              ///< the servo thread runs SCHED_FIFO (the loop's report).
  std::uint32_t recent_faults = 0;  ///< SafetyEvent fault bits raised in the last second.
  double force_scale = 1.0;       ///< the newest sample's force scale, [0, 1].
};


class LiveSession {
 public:
  /// Starts the run of `scenario` (which must outlive the session) on a worker thread. Errors
  /// (bad speed, unreadable script, bad trainee name) are returned here and nothing runs.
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
  /// Moves the force history gathered since the last call into `out` (appends). One point per
  /// 5 ms of run time: the largest |F| in it.
  void DrainForces(std::vector<ForcePoint>* out);
  haptics::DeviceKind device() const;
  bool interactive() const;

  /// The servo status: the loop's own statistics (real time) and the safety state of the samples.
  LiveServoStats servo_stats() const;
  /// Fills the app's status bar entry from servo_stats() (device name, rate, jitter, safety).
  void FillServoStatus(ServoStatus* out) const;
  /// |tip - rest tip| of `shape` (m): the rod's last node against the rest shape's tip carried by
  /// the shape's handle pose. 0 for an empty shape.
  double TipDeflection(const haptics::RodShapeFrame& shape) const;
  const curriculum::LoadedScenario& scenario() const;
  /// The instrument at rest when the stylus is at `stylus` (world, m): the clamp (stylus x the
  /// scene's mount) and the rest tip. For framing the view at the start of an attempt.
  std::vector<Eigen::Vector3d> RestInstrumentPoints(const core::Pose& stylus) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  LiveSession();
};

}  // namespace pliant::app::gui
