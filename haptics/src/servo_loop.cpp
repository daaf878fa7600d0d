#include "pliant/haptics/servo_loop.h"

#include <pthread.h>
#include <sched.h>
#include <time.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <sstream>

namespace pliant::haptics {

namespace {

core::Status Bad(const char* field, const char* rule, double got) {
  std::ostringstream os;
  os << "servo loop: \"" << field << "\" " << rule << " (got " << got << ")";
  return core::Status::Error(os.str());
}

// Monotonic time (ns): the clock clock_nanosleep sleeps on.
std::int64_t NowNs() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

// Sleeps until the absolute monotonic time `deadline_ns` (restarted after a signal).
void SleepUntil(std::int64_t deadline_ns) noexcept {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(deadline_ns / 1000000000LL);
  ts.tv_nsec = static_cast<long>(deadline_ns % 1000000000LL);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

}  // namespace

// ---- Statistics ------------------------------------------------------------------------------------

// Histogram of durations: 1 us bins [i, i+1) us for i < kBins, bin kBins the overflow (>= 10 ms).
struct ServoLoop::Histogram {
  static constexpr int kBins = 10000;
  std::vector<std::int64_t> bins = std::vector<std::int64_t>(kBins + 1, 0);
  std::int64_t count = 0;
  std::int64_t max_ns = 0;

  void Reset() noexcept {
    std::fill(bins.begin(), bins.end(), 0);
    count = 0;
    max_ns = 0;
  }
  void Add(std::int64_t ns) noexcept {
    const std::int64_t v = std::max<std::int64_t>(ns, 0);
    const std::int64_t bin = std::min<std::int64_t>(v / 1000, kBins);
    ++bins[static_cast<std::size_t>(bin)];
    ++count;
    max_ns = std::max(max_ns, v);
  }
  // The p-quantile (s): centre of the bin holding the ceil(p n)-th value, at most the maximum.
  double Quantile(double p) const noexcept {
    if (count == 0) return 0.0;
    const auto rank = std::max<std::int64_t>(1, static_cast<std::int64_t>(std::ceil(p * static_cast<double>(count))));
    std::int64_t seen = 0;
    for (int i = 0; i <= kBins; ++i) {
      seen += bins[static_cast<std::size_t>(i)];
      if (seen >= rank) {
        if (i == kBins) break;
        return std::min((i + 0.5) * 1e-6, static_cast<double>(max_ns) * 1e-9);
      }
    }
    return static_cast<double>(max_ns) * 1e-9;
  }
};

// Accumulators of one window (or the whole run).
struct ServoLoop::Window {
  Histogram jitter;  // |period - T| per measured period
  Histogram cost;    // tick cost per tick
  std::int64_t ticks = 0;
  std::int64_t period_sum_ns = 0;  // real time: sum of the measured periods
  std::int64_t overruns = 0;

  void Reset() noexcept {
    jitter.Reset();
    cost.Reset();
    ticks = 0;
    period_sum_ns = 0;
    overruns = 0;
  }
  ServoTimingStats Summarise(bool realtime, double period_s) const noexcept {
    ServoTimingStats s;
    s.ticks = ticks;
    if (realtime) {
      s.duration_s = static_cast<double>(period_sum_ns) * 1e-9;
      s.rate_hz = s.duration_s > 0 ? static_cast<double>(jitter.count) / s.duration_s : 0.0;
    } else {
      s.duration_s = static_cast<double>(ticks) * period_s;
      s.rate_hz = ticks > 0 ? static_cast<double>(ticks) / s.duration_s : 0.0;
    }
    s.period_jitter_p50_s = jitter.Quantile(0.5);
    s.period_jitter_p99_s = jitter.Quantile(0.99);
    s.period_jitter_max_s = static_cast<double>(jitter.max_ns) * 1e-9;
    s.tick_cost_p50_s = cost.Quantile(0.5);
    s.tick_cost_p99_s = cost.Quantile(0.99);
    s.tick_cost_max_s = static_cast<double>(cost.max_ns) * 1e-9;
    s.overruns = overruns;
    return s;
  }
};

// ---- Creation --------------------------------------------------------------------------------------

core::Status ValidateServoLoopDef(const ServoLoopDef& d) {
  if (!(std::isfinite(d.rate_hz) && d.rate_hz >= 500.0 && d.rate_hz <= 10000.0))
    return Bad("rate_hz", "must be in [500, 10000] Hz", d.rate_hz);
  if (d.sample_queue_capacity < 1 || d.sample_queue_capacity > (1 << 24))
    return Bad("sample_queue_capacity", "must be in [1, 16777216]", d.sample_queue_capacity);
  if (d.command_queue_capacity < 1 || d.command_queue_capacity > 65536)
    return Bad("command_queue_capacity", "must be in [1, 65536]", d.command_queue_capacity);
  if (d.fifo_priority < 1 || d.fifo_priority > 99) return Bad("fifo_priority", "must be in [1, 99]", d.fifo_priority);
  return ValidateSafetyDef(d.safety);
}

core::Status ServoLoop::Create(HapticDevice* device, ServoClient* client, const ServoLoopDef& def,
                               std::unique_ptr<ServoLoop>* out) {
  if (device == nullptr) return core::Status::Error("servo loop: \"device\" must not be null");
  if (client == nullptr) return core::Status::Error("servo loop: \"client\" must not be null");
  if (core::Status s = ValidateServoLoopDef(def); !s.ok()) return s;
  std::unique_ptr<ServoLoop> loop(new ServoLoop());
  if (core::Status s = SafetyGovernor::Create(device->limits(), def.rate_hz, def.safety, &loop->governor_); !s.ok())
    return s;
  loop->device_ = device;
  loop->client_ = client;
  loop->def_ = def;
  loop->period_s_ = 1.0 / def.rate_hz;
  loop->period_ns_ = static_cast<std::int64_t>(std::llround(1e9 / def.rate_hz));
  loop->samples_ = std::make_unique<SpscQueue<ServoSample>>(static_cast<std::size_t>(def.sample_queue_capacity));
  loop->latest_ = std::make_unique<LatestValue<ServoSample>>();
  loop->commands_ = std::make_unique<SpscQueue<ServoCommand>>(static_cast<std::size_t>(def.command_queue_capacity));
  loop->stats_slot_ = std::make_unique<LatestValue<ServoStats>>();
  loop->safety_slot_ = std::make_unique<LatestValue<SafetyReport>>(loop->governor_.report());
  loop->window_ = std::make_unique<Window>();
  loop->total_ = std::make_unique<Window>();
  *out = std::move(loop);
  return core::Status::Ok();
}

ServoLoop::~ServoLoop() { Stop(); }

void ServoLoop::RecordSetupEvent(SafetyEvent event, double value) noexcept {
  governor_.RecordSetupEvent(event, value);
  safety_slot_->Store(governor_.report());
}

// ---- The tick --------------------------------------------------------------------------------------

void ServoLoop::ApplyCommand(const ServoCommand& c) noexcept {
  const std::int64_t n = std::max<std::int64_t>(1, c.ticks);
  switch (c.kind) {
    case ServoCommandKind::kStop: stop_requested_ = true; break;
    case ServoCommandKind::kInjectDeviceError: inject_device_error_ticks_ += n; break;
    case ServoCommandKind::kInjectDeadlineMiss: inject_deadline_miss_ = true; break;
    case ServoCommandKind::kInjectNonFinitePose: inject_nan_pose_ticks_ += n; break;
    case ServoCommandKind::kInjectNonFiniteForce: inject_nan_force_ticks_ += n; break;
    case ServoCommandKind::kSetForceScale:
      user_scale_target_ = std::isfinite(c.value) ? std::clamp(c.value, 0.0, 1.0) : 0.0;
      break;
  }
}

void ServoLoop::Tick(double time_s, std::int64_t period_ns, double lateness_s, bool check_cost) noexcept {
  if (def_.tick_hook != nullptr) def_.tick_hook(def_.tick_hook_user, ServoTickPhase::kBegin);
  const std::int64_t t0 = NowNs();

  // Commands from the control thread.
  ServoCommand command;
  while (commands_->TryPop(&command)) ApplyCommand(command);

  // Device sample (+ injected faults), then the input checks.
  DeviceSample sample;
  sample.time_s = time_s;
  device_->Read(time_s, &sample);
  if (inject_device_error_ticks_ > 0) {
    sample.error |= kDeviceErrorInjected;
    --inject_device_error_ticks_;
  }
  if (inject_nan_pose_ticks_ > 0) {
    sample.pose.position_m.x() = kNan;
    --inject_nan_pose_ticks_;
  }
  const bool usable = governor_.CheckInput(sample);
  // A late start (real time) or an injected miss: this tick's write is zero.
  if (realtime_run_ && lateness_s > def_.safety.deadline_late_periods * period_s_)
    governor_.ReportDeadlineMiss(lateness_s);
  if (inject_deadline_miss_ || device_->deadline_miss_requested()) {
    governor_.ReportDeadlineMiss(0.0);
    inject_deadline_miss_ = false;
  }

  // The simulation, only on finite input.
  ServoClientOutput out;
  if (usable) client_->Tick(sample, period_s_, &out);
  if (inject_nan_force_ticks_ > 0) {
    out.force_n.x() = kNan;
    --inject_nan_force_ticks_;
  }

  // User force scale: down at once, up no faster than a fault ramp.
  if (user_scale_target_ <= user_scale_ || def_.safety.ramp_after_fault_s <= 0) {
    user_scale_ = user_scale_target_;
  } else {
    user_scale_ = std::min(user_scale_target_, user_scale_ + period_s_ / def_.safety.ramp_after_fault_s);
  }

  // Safety, then the write.
  const double cost_s = check_cost ? static_cast<double>(NowNs() - t0) * 1e-9 : SafetyGovernor::kCostNotChecked;
  Eigen::Vector3d force;
  Eigen::Vector3d torque;
  governor_.Filter(out, cost_s, user_scale_, &force, &torque);
  device_->Write(force, torque);

  // Publish.
  ServoSample& s = last_sample_;
  s.tick = tick_;
  s.time_s = time_s;
  s.pose = sample.pose;
  s.velocity_m_per_s = sample.velocity_m_per_s;
  s.buttons = sample.buttons;
  s.client_force_n = out.force_n;
  s.force_n = force;
  s.torque_nm = torque;
  s.tip_position_m = out.tip_position_m;
  s.contacts = out.contacts;
  s.max_penetration_m = out.max_penetration_m;
  s.contact = out.contact;
  s.budget_level = out.budget_level;
  s.full_update = out.full_update;
  s.collision_ns = out.collision_ns;
  s.solve_ns = out.solve_ns;
  s.force_scale = governor_.force_scale() * user_scale_;
  s.safety_events = governor_.tick_events();
  s.device_error = sample.error;
  s.period_ns = period_ns;
  s.tick_cost_ns = NowNs() - t0;
  if (consumer_ == nullptr) samples_->TryPush(s);
  latest_->Store(s);

  // Statistics; a window closes after 1 s of monotonic time, or rate_hz ticks in virtual time.
  for (Window* w : {window_.get(), total_.get()}) {
    ++w->ticks;
    w->cost.Add(s.tick_cost_ns);
    if (realtime_run_) {
      if (period_ns > 0) {
        w->jitter.Add(std::abs(period_ns - period_ns_));
        w->period_sum_ns += period_ns;
      }
    } else {
      w->jitter.Add(0);
    }
    if (s.safety_events & kSafetyDeadlineMiss) ++w->overruns;
  }
  const bool window_full = realtime_run_ ? (t0 - window_start_ns_ >= 1000000000LL)
                                         : (window_->ticks >= static_cast<std::int64_t>(std::llround(def_.rate_hz)));
  if (window_full) {
    last_second_stats_.last_second = window_->Summarise(realtime_run_, period_s_);
    ++windows_;
    PublishStats(false);
    window_->Reset();
    window_start_ns_ = t0;
  }
  ++tick_;
  if (def_.tick_hook != nullptr) def_.tick_hook(def_.tick_hook_user, ServoTickPhase::kEnd);
}

void ServoLoop::PublishStats(bool final_numbers) noexcept {
  ServoStats& st = last_second_stats_;
  if (final_numbers && window_->ticks > 0 && windows_ == 0) {
    // A run shorter than a window: its tail is the only "second" there is.
    st.last_second = window_->Summarise(realtime_run_, period_s_);
  }
  st.total = total_->Summarise(realtime_run_, period_s_);
  st.ticks = tick_;
  st.windows = windows_;
  st.samples_dropped = samples_->dropped();
  st.realtime = realtime_run_;
  st.fifo = fifo_;
  st.running = !final_numbers;
  stats_slot_->Store(st);
  safety_slot_->Store(governor_.report());
}

void ServoLoop::EndRun() noexcept {
  // Leave the device without force, then publish the final numbers.
  device_->Write(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  PublishStats(true);
  running_.store(false, std::memory_order_release);
}

// ---- Runs ------------------------------------------------------------------------------------------

core::Status ServoLoop::RunVirtual(std::int64_t max_ticks, const SampleConsumer& consumer, std::int64_t* ticks_run) {
  if (started_) return core::Status::Error("servo loop: RunVirtual: the loop has already run (a loop runs once)");
  if (device_->drives_servo())
    return core::Status::Error(std::string("servo loop: RunVirtual: the ") + DeviceKindName(device_->kind()) +
                               " device's own scheduler drives the servo; use Start()");
  started_ = true;
  running_.store(true, std::memory_order_release);
  realtime_run_ = false;
  consumer_ = consumer ? &consumer : nullptr;
  const bool watchdog = def_.deadline_watchdog_in_virtual_time;
  while ((max_ticks < 0 || tick_ < max_ticks) && !stop_requested_ && !device_->finished() &&
         !stop_flag_.load(std::memory_order_relaxed)) {
    // Tick k at k / rate exactly (a division, not an accumulated sum: no drift, bit-reproducible).
    Tick(static_cast<double>(tick_) / def_.rate_hz, 0, 0.0, watchdog);
    if (consumer_ != nullptr && !(*consumer_)(last_sample_)) break;
  }
  consumer_ = nullptr;
  EndRun();
  if (ticks_run != nullptr) *ticks_run = tick_;
  return core::Status::Ok();
}

void ServoLoop::WaitForGo() noexcept {
  // Sleep, not yield: once Start() made this thread SCHED_FIFO a yield would not let Start() run.
  while (!go_.load(std::memory_order_acquire)) std::this_thread::sleep_for(std::chrono::microseconds(50));
}

void ServoLoop::VirtualThread() noexcept {
  WaitForGo();
  while (!stop_flag_.load(std::memory_order_acquire) && !stop_requested_ && !device_->finished())
    Tick(static_cast<double>(tick_) / def_.rate_hz, 0, 0.0, def_.deadline_watchdog_in_virtual_time);
  EndRun();
}

void ServoLoop::RealtimeThread() noexcept {
  WaitForGo();
  start_ns_ = NowNs();
  window_start_ns_ = start_ns_;
  std::int64_t next_ns = start_ns_;
  while (!stop_flag_.load(std::memory_order_acquire) && !stop_requested_ && !device_->finished()) {
    // Sleep to the absolute deadline, then tick with the measured period and lateness.
    SleepUntil(next_ns);
    const std::int64_t wake_ns = NowNs();
    const std::int64_t period_ns = last_wake_ns_ < 0 ? 0 : wake_ns - last_wake_ns_;
    last_wake_ns_ = wake_ns;
    Tick(static_cast<double>(wake_ns - start_ns_) * 1e-9, period_ns, static_cast<double>(wake_ns - next_ns) * 1e-9,
         true);
    // Next deadline; after a stall of more than a period, re-anchor rather than tick back to back.
    next_ns += period_ns_;
    const std::int64_t now_ns = NowNs();
    if (now_ns - next_ns > period_ns_) next_ns = now_ns;
  }
  EndRun();
}

void ServoLoop::VendorTrampoline(void* user) noexcept { static_cast<ServoLoop*>(user)->VendorTick(); }

void ServoLoop::VendorTick() noexcept {
  if (stop_flag_.load(std::memory_order_acquire)) return;
  const std::int64_t wake_ns = NowNs();
  const std::int64_t period_ns = last_wake_ns_ < 0 ? 0 : wake_ns - last_wake_ns_;
  last_wake_ns_ = wake_ns;
  // The vendor scheduler keeps the deadlines: lateness is how much longer than T the period was.
  const double lateness_s = period_ns > 0 ? static_cast<double>(period_ns - period_ns_) * 1e-9 : 0.0;
  Tick(static_cast<double>(wake_ns - start_ns_) * 1e-9, period_ns, lateness_s, true);
}

core::Status ServoLoop::Start() {
  if (started_) return core::Status::Error("servo loop: Start: the loop has already run or been started");
  started_ = true;
  stop_flag_.store(false);
  running_.store(true, std::memory_order_release);

  // A vendor scheduler drives the tick (OpenHaptics).
  if (device_->drives_servo()) {
    vendor_ = true;
    realtime_run_ = true;
    start_ns_ = NowNs();
    window_start_ns_ = start_ns_;
    core::Status s = device_->StartServo(&ServoLoop::VendorTrampoline, this);
    if (!s.ok()) {
      running_.store(false, std::memory_order_release);
      return s;
    }
    return core::Status::Ok();
  }

  if (!def_.realtime) {
    realtime_run_ = false;
    thread_ = std::thread([this] { VirtualThread(); });
    go_.store(true, std::memory_order_release);
    return core::Status::Ok();
  }

  realtime_run_ = true;
  thread_ = std::thread([this] { RealtimeThread(); });
  if (def_.try_fifo) {
    sched_param param{};
    param.sched_priority = def_.fifo_priority;
    const int rc = pthread_setschedparam(thread_.native_handle(), SCHED_FIFO, &param);
    if (rc == 0) {
      fifo_ = true;
    } else {
      std::ostringstream os;
      os << "servo loop: SCHED_FIFO priority " << def_.fifo_priority << " was refused (" << std::strerror(rc)
         << "); the servo thread runs at normal priority with best-effort absolute-deadline sleeps "
            "(clock_nanosleep), so expect period jitter and deadline misses under load. Grant CAP_SYS_NICE "
            "or an rtprio limit (ulimit -r "
         << def_.fifo_priority << ") for real-time scheduling.";
      warnings_.push_back(os.str());
    }
  } else {
    warnings_.push_back(
        "servo loop: SCHED_FIFO not requested (try_fifo = false); the servo thread runs at normal priority "
        "with best-effort absolute-deadline sleeps (clock_nanosleep).");
  }
  go_.store(true, std::memory_order_release);
  return core::Status::Ok();
}

void ServoLoop::Stop() {
  stop_flag_.store(true, std::memory_order_release);
  if (vendor_) {
    if (running_.load(std::memory_order_acquire)) {
      device_->StopServo();
      EndRun();
    }
    return;
  }
  if (thread_.joinable()) thread_.join();
}

}  // namespace pliant::haptics
