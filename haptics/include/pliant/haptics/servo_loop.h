#pragma once
/// \file servo_loop.h
/// The servo loop: every period it reads the device, checks the input, runs the simulation client,
/// filters its force through the safety layer and writes it to the device, then publishes a
/// ServoSample. It owns timing and statistics; the client (servo_client.h) owns the simulation and the
/// SafetyGovernor (safety.h) every decision about force.
///
/// The tick, in order:
///   commands (SpscQueue<ServoCommand>) -> device.Read -> safety.CheckInput -> [late start: deadline miss]
///   -> client.Tick -> safety.Filter (cost so far) -> device.Write -> publish ServoSample (SpscQueue for
///   the recorder/trace, LatestValue for the renderer) -> statistics.
/// The tick allocates nothing, takes no lock, does no I/O and throws nothing; everything it uses is
/// allocated in Create().
///
/// Three ways to run:
///  - RunVirtual(): on the calling thread as fast as possible, tick k at time k / rate_hz exactly, so a
///    run is bit-for-bit deterministic (every ServoSample field except tick_cost_ns, which is measured
///    wall time). The deadline watchdog is off in virtual time unless deadline_watchdog_in_virtual_time
///    (it would make forces depend on the machine's speed); injected deadline misses always act.
///  - Start()/Stop() with realtime = true: a servo thread asking for SCHED_FIFO (pthread_setschedparam)
///    and sleeping to absolute deadlines with clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME). When the
///    scheduler refuses (no CAP_SYS_NICE / rtprio limit, as in containers) warnings() says so and the
///    loop runs best effort at normal priority. A tick that starts more than deadline_late_periods late
///    is a deadline miss (zero force on that tick's write); after a stall the schedule is re-anchored
///    to now instead of running the missed ticks back to back. Time is monotonic since Start().
///  - Start() on a device whose vendor scheduler drives the servo (device->drives_servo(), OpenHaptics):
///    the tick is registered with device->StartServo(); no thread of ours. Its `finished()` is not
///    consulted (those devices are open-ended); Stop() ends it.
/// Start() with realtime = false runs the virtual-time loop on a thread (samples through the queue).
///
/// Statistics (ServoStats): fixed histograms with 1 us bins up to 10 ms plus an overflow bin for the
/// period jitter |period - T| and the tick cost (from reading the commands to the end of publishing), per window of 1 s
/// (of monotonic time, or rate_hz ticks in virtual time) and for the whole run; percentiles are bin
/// centres (+-0.5 us), maxima exact. Published through a LatestValue at the end of each window and of
/// the run, so stats() is safe from any thread.
///
/// Rejected alternative: a std::condition_variable / timerfd wait. A condition variable takes a lock
/// and a timerfd read is I/O on a file descriptor; clock_nanosleep to an absolute time is one syscall
/// and does not drift (relative sleeps accumulate the wake-up latency every period).

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "pliant/core/status.h"
#include "pliant/haptics/device.h"
#include "pliant/haptics/safety.h"
#include "pliant/haptics/servo_client.h"
#include "pliant/haptics/spsc_queue.h"

namespace pliant::haptics {

/// Where a tick hook is called from (ServoLoopDef::tick_hook).
enum class ServoTickPhase {
  kBegin,  ///< first thing in the tick, before the commands are read.
  kEnd,    ///< last thing in the tick, after the statistics.
};

/// Debug hook called on the servo thread at the start and the end of every tick (tests count
/// allocations between the two). Must itself allocate nothing.
using ServoTickHook = void (*)(void* user, ServoTickPhase phase) noexcept;

/// Servo loop settings, with documented defaults.
struct ServoLoopDef {
  double rate_hz = 1000.0;       ///< servo rate (Hz), in [500, 10000].
  bool realtime = true;          ///< Start(): true real time (monotonic clock), false virtual time on a thread.
  int sample_queue_capacity = 4096;  ///< samples held for the recorder (4 s at 1 kHz), in [1, 2^24].
  int command_queue_capacity = 64;   ///< commands held for the tick, in [1, 65536].
  SafetyDef safety;              ///< the safety layer's settings.
  bool try_fifo = true;          ///< real time: ask for SCHED_FIFO.
  int fifo_priority = 80;        ///< SCHED_FIFO priority, in [1, 99] (below the kernel's 99 watchdogs).
  /// Virtual time: also apply the cost-based deadline watchdog (makes forces machine-dependent).
  bool deadline_watchdog_in_virtual_time = false;
  ServoTickHook tick_hook = nullptr;  ///< optional debug hook (tests).
  void* tick_hook_user = nullptr;     ///< passed to tick_hook.
};

/// Checks a ServoLoopDef; the error names the field and the rule.
core::Status ValidateServoLoopDef(const ServoLoopDef& def);

/// What a command asks of the tick.
enum class ServoCommandKind {
  kStop,                  ///< end the run after this tick.
  kInjectDeviceError,     ///< OR kDeviceErrorInjected into the next `ticks` device samples.
  kInjectDeadlineMiss,    ///< treat the next tick as a deadline miss.
  kInjectNonFinitePose,   ///< make the next `ticks` device positions NaN.
  kInjectNonFiniteForce,  ///< make the next `ticks` client forces NaN.
  kSetForceScale,         ///< user force scale `value` in [0, 1]: down at once, up at most 1 per ramp_after_fault_s.
};

/// A command for the servo tick (through ServoLoop::commands()).
struct ServoCommand {
  ServoCommandKind kind = ServoCommandKind::kStop;
  std::int64_t ticks = 1;  ///< duration of an injection (ticks), >= 1.
  double value = 1.0;      ///< kSetForceScale: the scale.
};

/// Timing over one window or the whole run. Times in seconds.
struct ServoTimingStats {
  double duration_s = 0.0;   ///< sum of the periods in the window (virtual: ticks / rate).
  std::int64_t ticks = 0;    ///< ticks in the window.
  double rate_hz = 0.0;      ///< periods / duration (virtual time: the nominal rate).
  double period_jitter_p50_s = 0.0;  ///< median |period - T| (0 in virtual time).
  double period_jitter_p99_s = 0.0;
  double period_jitter_max_s = 0.0;
  double tick_cost_p50_s = 0.0;      ///< median tick cost (wall time, Read to publish).
  double tick_cost_p99_s = 0.0;
  double tick_cost_max_s = 0.0;
  std::int64_t overruns = 0;         ///< ticks with a deadline miss (late start or cost).
};

/// Everything the loop measured. Plain data.
struct ServoStats {
  ServoTimingStats last_second;  ///< the last complete 1 s window (a run shorter than that: the whole run).
  ServoTimingStats total;        ///< the whole run.
  std::int64_t ticks = 0;        ///< ticks run.
  std::int64_t windows = 0;      ///< windows published.
  std::uint64_t samples_dropped = 0;  ///< samples the recorder queue refused (it was full).
  bool realtime = false;         ///< the run used the monotonic clock.
  bool fifo = false;             ///< the servo thread runs under SCHED_FIFO.
  bool running = false;          ///< false once the run ended (final numbers).
};

/// The servo loop. Not copyable; create with Create().
class ServoLoop {
 public:
  /// Validates `def`, the pointers and the device's limits, and allocates everything the tick uses.
  /// `device` and `client` must outlive the loop.
  static core::Status Create(HapticDevice* device, ServoClient* client, const ServoLoopDef& def,
                             std::unique_ptr<ServoLoop>* out);
  ~ServoLoop();  ///< Stops a running loop.
  ServoLoop(const ServoLoop&) = delete;
  ServoLoop& operator=(const ServoLoop&) = delete;

  /// Called between ticks on the RunVirtual() thread with each sample; return false to stop.
  using SampleConsumer = std::function<bool(const ServoSample&)>;
  /// Runs in virtual time on this thread until `max_ticks` ticks (< 0: no limit), device->finished(),
  /// a kStop command or the consumer's false. With a consumer the samples go to it and not into the
  /// sample queue (nobody may be draining it); without one they go to the queue. `ticks_run`
  /// (optional) receives the number of ticks. A loop runs once: a second run is an error, and so is a
  /// device whose vendor scheduler drives the servo (its Read/Write belong to that scheduler).
  core::Status RunVirtual(std::int64_t max_ticks, const SampleConsumer& consumer,
                          std::int64_t* ticks_run = nullptr);
  /// Starts the servo thread (or the vendor scheduler). Error if already started or run.
  core::Status Start();
  /// Stops the thread or the vendor scheduler and waits for it (safe to call twice, or when not started).
  void Stop();
  /// True while a started loop runs (false once it ended by itself: device finished, kStop).
  bool running() const noexcept { return running_.load(std::memory_order_acquire); }

  /// Recorder side of the per-tick samples (one consumer thread).
  SpscQueue<ServoSample>& samples() noexcept { return *samples_; }
  /// The newest sample (renderer; any thread).
  const LatestValue<ServoSample>& latest() const noexcept { return *latest_; }
  /// Producer side of the command queue: ONE control thread pushes (TryPush).
  SpscQueue<ServoCommand>& commands() noexcept { return *commands_; }
  /// Latest published statistics (any thread; final once the run ended).
  ServoStats stats() const noexcept { return stats_slot_->Load(); }
  /// Latest published safety counts (any thread; final once the run ended).
  SafetyReport safety_report() const noexcept { return safety_slot_->Load(); }
  /// Setup-time safety events (scene material limited: kSafetyStiffnessLimited, ...). Before a run,
  /// from the thread that will start it.
  void RecordSetupEvent(SafetyEvent event, double value) noexcept;
  /// Warnings from Start() (SCHED_FIFO refused, ...), in order. Read after Start() returned.
  const std::vector<std::string>& warnings() const noexcept { return warnings_; }
  /// The settings.
  const ServoLoopDef& def() const noexcept { return def_; }

 private:
  struct Histogram;
  struct Window;
  ServoLoop() = default;

  void Tick(double time_s, std::int64_t period_ns, double lateness_s, bool check_cost) noexcept;
  void ApplyCommand(const ServoCommand& command) noexcept;
  void PublishStats(bool final_numbers) noexcept;
  void RealtimeThread() noexcept;
  void WaitForGo() noexcept;
  void VirtualThread() noexcept;
  void VendorTick() noexcept;
  static void VendorTrampoline(void* user) noexcept;
  void EndRun() noexcept;

  HapticDevice* device_ = nullptr;
  ServoClient* client_ = nullptr;
  ServoLoopDef def_;
  double period_s_ = 1e-3;
  std::int64_t period_ns_ = 1000000;
  SafetyGovernor governor_;
  std::unique_ptr<SpscQueue<ServoSample>> samples_;
  std::unique_ptr<LatestValue<ServoSample>> latest_;
  std::unique_ptr<SpscQueue<ServoCommand>> commands_;
  std::unique_ptr<LatestValue<ServoStats>> stats_slot_;
  std::unique_ptr<LatestValue<SafetyReport>> safety_slot_;
  std::unique_ptr<Window> window_;  // the current 1 s window
  std::unique_ptr<Window> total_;   // the whole run
  std::vector<std::string> warnings_;
  std::thread thread_;
  std::atomic<bool> go_{false};  // the thread waits for Start() to finish setting its priority
  std::atomic<bool> stop_flag_{false};
  std::atomic<bool> running_{false};
  bool started_ = false;
  bool vendor_ = false;
  bool fifo_ = false;
  bool realtime_run_ = false;

  // Tick state (servo thread only).
  const SampleConsumer* consumer_ = nullptr;
  bool stop_requested_ = false;
  std::int64_t tick_ = 0;
  std::int64_t inject_device_error_ticks_ = 0;
  std::int64_t inject_nan_pose_ticks_ = 0;
  std::int64_t inject_nan_force_ticks_ = 0;
  bool inject_deadline_miss_ = false;
  double user_scale_ = 1.0;
  double user_scale_target_ = 1.0;
  std::int64_t start_ns_ = 0;
  std::int64_t last_wake_ns_ = -1;
  std::int64_t window_start_ns_ = 0;
  std::int64_t windows_ = 0;
  ServoStats last_second_stats_;
  ServoSample last_sample_;
};

}  // namespace pliant::haptics
