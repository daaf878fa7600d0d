#pragma once
/// \file session_run.h
/// One scored, recorded attempt at a scenario: the scene run of haptics/scene_run.h with a consumer
/// that scores every sample (Scorer) and hands it to the recorder thread (Recorder), inside a
/// session of the trainee database. `pliant run SCENARIO --trainee NAME`, the scenario tests and the
/// app use it; `ReplaySession` re-simulates a recorded session from its recorded poses.

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "pliant/core/status.h"
#include "pliant/curriculum/database.h"
#include "pliant/curriculum/scenario.h"
#include "pliant/curriculum/scoring.h"
#include "pliant/haptics/scene_run.h"
#include "pliant/haptics/stylus_script.h"

namespace pliant::curriculum {

/// How to run a session.
struct SessionRunOptions {
  haptics::SceneRunOptions run;   ///< device, rate, real time, simulation (DefaultRunOptions of the scene).
  std::string db_path;            ///< empty: score only, record nothing.
  std::string trainee;            ///< required with db_path.
  std::string cohort;             ///< optional, stored with a new trainee.
  std::string script_path;        ///< stored with the session.
  std::string pliant_version;     ///< stored in the quality stamp.
  /// Called on the consumer thread with every sample after the session's scorer took it (and the
  /// recorder was handed it): a live display reads the score so far from the same scorer, rather
  /// than scoring every sample a second time. Optional.
  std::function<void(const haptics::ServoSample&, const Scorer&)> observer;
  /// Set (to true) by whoever must end the session before its script does: the command line's
  /// SIGINT/SIGTERM handler (issue 14, item 11). The run stops within a tick in virtual time,
  /// within 2 ms in real time; the session is closed at once as "aborted" with the ticks recorded,
  /// unscored, and RunSession fails with "interrupted after N ticks". Used as run.live.stop when
  /// that is null. Optional.
  const std::atomic<bool>* interrupt = nullptr;
};

/// What a session produced.
struct SessionRunResult {
  std::int64_t session_id = 0;    ///< 0 when nothing was recorded.
  haptics::SceneRunResult run;
  ScoreBreakdown score;
  QualityStamp quality;
  std::vector<ScoreEvent> events;
  RecorderStats recorder;
  SessionStatus status = SessionStatus::kCompleted;
  /// RunSession failed before the run began (the database, the trainee's name, the scorer): the
  /// caller's input was at fault and nothing was recorded.
  bool failed_before_run = false;
  /// The run was ended by options.interrupt.
  bool interrupted = false;
};

/// Runs `scenario` with `script`, at most until the scenario's time limit. With a database: the trainee and the scenario rows, a session in
/// "recording", every sample recorded, then score, events and status in one transaction. The script
/// is validated before anything is written (a bad input writes no rows). A run that fails after
/// the session began, is interrupted, or whose recording fails (a full disk) ends it as "aborted"
/// with the ticks that were recorded (the stored recording is always a contiguous prefix of the
/// run); when even that last write fails, the session stays "recording" and the next open of the
/// database marks it "interrupted" with the same ticks.
core::Status RunSession(const LoadedScenario& scenario, const haptics::StylusScript& script,
                        const SessionRunOptions& options, SessionRunResult* result);

/// How to replay a session.
struct ReplayOptions {
  std::string instrument_preset;  ///< empty: the recorded instrument; else a core preset name.
  std::string csv_path;           ///< per-tick CSV of the replay (empty: none).
};

/// What a replay produced, compared with the recording.
struct ReplayResult {
  std::int64_t ticks = 0;
  std::int64_t recorded_ticks = 0;
  /// Every force equals the recorded one exactly. Compared: the commanded force (after safety) of
  /// a virtual-time session; the simulation's force before safety of a real-time one (its deadline
  /// faults zeroed the commanded force at moments a virtual-time replay cannot reproduce).
  bool bit_identical = false;
  double max_force_error_n = 0.0;     ///< largest |F_replay - F_recorded| (N).
  double rms_force_error_n = 0.0;
  std::int64_t first_mismatch_tick = -1;
  ScoreBreakdown score;               ///< the replay's score.
  std::string trace_hash;             ///< RunSummary's hash of the replay.
  std::string recorded_trace_hash;    ///< same hash over the recorded forces.
};

/// What a re-simulation of a recorded session runs (PrepareReplay): the session row, the run
/// options of its recorded settings with the replay device (virtual time, recorded poses held,
/// the recorded budget rungs followed, max_ticks = the recorded ticks), and the recorded samples.
struct ReplaySetup {
  SessionRow session;
  haptics::SceneRunOptions run;
  std::vector<haptics::ServoSample> samples;  ///< every recorded tick, in order (non-empty).
};

/// A recorded session as a replay needs it: its row, its scenario row as recorded, every tick. Read
/// from the station's database (ReadRecordedSession) or from the classroom server (classroom.h).
struct RecordedSession {
  SessionRow session;
  ScenarioRow scenario;
  std::vector<haptics::ServoSample> samples;
};
core::Status ReadRecordedSession(Database* db, std::int64_t session_id, RecordedSession* out);

/// PrepareReplay and ReplaySession of a session read from anywhere (a replay of a session fetched
/// from the classroom server runs exactly these, as a local one does).
core::Status PrepareReplay(const RecordedSession& recorded, const std::string& instrument_preset,
                           LoadedScenario* scenario, ReplaySetup* setup);
core::Status ReplaySession(const RecordedSession& recorded, const ReplayOptions& options, ReplayResult* result);

/// Reads session `session_id` of `db` and loads its stored scenario and scene text into
/// `*scenario`; `instrument_preset` (empty: the recorded one) swaps the instrument. ReplaySession
/// and the app's replay view both run from this, so both replay the same ticks.
core::Status PrepareReplay(Database* db, std::int64_t session_id, const std::string& instrument_preset,
                           LoadedScenario* scenario, ReplaySetup* setup);

/// Re-simulates session `session_id` of `db` from its recorded poses (ReplayDevice), with its
/// stored scenario and scene text.
core::Status ReplaySession(Database* db, std::int64_t session_id, const ReplayOptions& options,
                           ReplayResult* result);

}  // namespace pliant::curriculum
