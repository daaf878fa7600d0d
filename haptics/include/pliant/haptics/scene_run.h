#pragma once
/// \file scene_run.h
/// One run of a loaded scene with a stylus script: the device (simulated, scripted, replay or
/// PHANToM), the scene client, the servo loop in virtual or real time, and the samples drained
/// into a summary, an optional CSV trace and an optional extra consumer (the recorder of the
/// curriculum). `pliant run` and `pliant bench tick` both use it.

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "pliant/core/status.h"
#include "pliant/haptics/device.h"
#include "pliant/haptics/live_run.h"
#include "pliant/haptics/replay_device.h"
#include "pliant/haptics/run_trace.h"
#include "pliant/haptics/safety.h"
#include "pliant/haptics/scene.h"
#include "pliant/haptics/scene_client.h"
#include "pliant/haptics/servo_loop.h"
#include "pliant/haptics/stylus_script.h"

namespace pliant::haptics {

/// How to run a scene.
struct SceneRunOptions {
  DeviceKind device = DeviceKind::kSimulated;  ///< usually the scene's device.kind.
  double rate_hz = 1000.0;                     ///< usually the scene's servo rate.
  bool realtime = false;          ///< false: virtual time (deterministic, as fast as possible).
  SceneClientDef client;          ///< simulation settings (usually the scene's), budget governor;
                                  ///< its rate_hz is ignored (rate_hz above is the one used).
  std::int64_t max_ticks = -1;    ///< stop after this many ticks (< 0: when the script ends).
  std::string trace_path;         ///< per-tick CSV trace (empty: none).
  std::vector<TimedPose> replay;  ///< DeviceKind::kReplay: the recorded poses.
  /// DeviceKind::kReplay: how poses between recorded times are sampled. kHold returns a recorded
  /// pose bit for bit when the servo's tick times are the recorded ones (a session replay).
  ReplayInterpolation replay_interpolation = ReplayInterpolation::kLinear;
  /// Extra consumer of every sample (on the consumer thread, after the trace), e.g. a recorder.
  std::function<void(const ServoSample&)> consumer;
  SafetyDef safety;               ///< the safety layer's settings.
  bool try_fifo = true;           ///< real time: ask for SCHED_FIFO.
  /// A live run (a GUI): the virtual hand's target, the stop request and the rod shape slot. With
  /// live.target the script is not used (kSimulated only); live.shape is written every tick.
  LiveRun live;
};

/// Options of a scene with its own device kind, rate and simulation settings.
SceneRunOptions DefaultRunOptions(const SceneSpec& spec);

/// What a run measured.
struct SceneRunResult {
  RunSummary summary;                     ///< ticks, timing, force, contacts, trace hash.
  ServoStats stats;                       ///< the loop's own statistics (rate, jitter, overruns).
  SafetyReport safety;                    ///< every safety event, counted and timestamped.
  std::vector<MaterialLimit> material_limits;  ///< passivity limits applied at setup.
  std::vector<std::string> warnings;      ///< SCHED_FIFO refused, press timeouts, dropped samples.
  DeviceKind device = DeviceKind::kSimulated;
  double rate_hz = 1000.0;
  bool realtime = false;
  int elements = 0;                       ///< rod elements the tool ran with.
  int collide_every_max = 1;              ///< largest collision interval the budget governor used.
  int refactor_every_max = 1;             ///< largest re-factoring interval it used (co-rotational).
  long budget_changes = 0;                ///< how often the governor changed it.
};

/// Runs `scene` driven by `script` (ignored for replay). Errors name what failed (device not
/// available, trace not writable); a failed run leaves no trace file.
core::Status RunScene(const LoadedScene& scene, const StylusScript& script,
                      const SceneRunOptions& options, SceneRunResult* result);

}  // namespace pliant::haptics
