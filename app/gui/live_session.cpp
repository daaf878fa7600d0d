#include "live_session.h"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <array>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <system_error>

#include "../app_paths.h"
#include "app_context.h"
#include "pliant/core/rod_model.h"
#include "pliant/haptics/phantom_device.h"
#include "pliant/haptics/stylus_script.h"

namespace pliant::app::gui {
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

// Jitter histogram: 1 us bins up to 10 ms plus an overflow bin (as ServoLoop's).
// Force history: one point per this much run time (the largest |F| in it).
constexpr double kForceBucketS = 0.005;
// Progress: published at most this often (wall time).
constexpr double kProgressPeriodS = 0.05;
// Real time: how much nicer than the servo thread the worker (scoring, recording) runs.
constexpr int kWorkerNiceIncrement = 10;


}  // namespace


struct LiveSession::Impl {
  const curriculum::LoadedScenario* scenario = nullptr;
  LiveSessionOptions options;
  bool interactive = true;
  haptics::DeviceKind device = haptics::DeviceKind::kSimulated;
  haptics::StylusScript script;
  std::string script_path;
  core::Pose start;
  Eigen::Vector3d rest_tip_handle_m = Eigen::Vector3d::Zero();
  double rate_hz = 1000.0;

  // Slots shared with the servo thread and the worker.
  haptics::LatestValue<haptics::LiveTarget> target;
  std::atomic<bool> stop{false};
  haptics::LatestValue<haptics::RodShapeFrame> shape;
  haptics::LatestValue<haptics::ServoSample> latest;
  haptics::LatestValue<LiveProgress> progress;
  haptics::LatestValue<LiveServoStats> servo;
  haptics::LatestValue<haptics::ServoStats> loop_stats;  // real time: the loop's, via RunScene
  haptics::SpscQueue<ForcePoint> forces{8192};

  // Worker-only state.
  bool lowered_priority = false;
  Clock::time_point wall_start;
  Clock::time_point last_progress;
  double bucket_start_s = 0.0;
  float bucket_max_n = 0.0f;
  bool bucket_open = false;
  LiveServoStats servo_now;
  std::array<double, 32> last_fault_s{};  // per SafetyEvent bit: when it was last raised (s)

  // The result, written by the worker before `done` is set.
  curriculum::SessionRunResult result;
  core::Status status;
  std::atomic<bool> done{false};
  std::thread worker;

  void Consume(const haptics::ServoSample& s, const curriculum::Scorer& scorer);
  void PublishProgress(const haptics::ServoSample& s, const curriculum::ScoreBreakdown& b);
  void Run();
};

void LiveSession::Impl::PublishProgress(const haptics::ServoSample& s, const curriculum::ScoreBreakdown& b) {
  LiveProgress p;
  p.elapsed_s = s.time_s;
  p.time_target_s = scenario->spec.time.target_s;
  p.time_limit_s = scenario->spec.time.limit_s;
  p.force_n = s.force_n.norm();
  p.targets_touched = b.targets_reached;
  p.targets_total = b.targets_total;
  p.depth_reached_m = b.reached_length_m;
  p.working_length_m = scenario->spec.has_path ? scenario->spec.path.working_length_m : 0.0;
  p.forbidden_contacts = b.forbidden_contacts;
  p.overshoots = b.overshoot_count;
  p.done = b.completed;
  progress.Store(p);
}

// On the worker (RunSession's observer, after its scorer took the sample): newest sample, force
// history, progress from the session's own score, servo status, pacing of scripted runs.
void LiveSession::Impl::Consume(const haptics::ServoSample& s, const curriculum::Scorer& scorer) {
  latest.Store(s);
  // 0. Real time, first sample: the servo thread runs (it was started from this thread, so it
  // keeps the nice value this thread had then); this thread, which scores and records with a
  // 4 s queue of slack, steps back so that the scheduler prefers the servo thread when SCHED_FIFO
  // was refused (containers, no rtprio limit). An unprivileged thread may raise its own nice.
  if (interactive && !lowered_priority) {
    lowered_priority = true;
    errno = 0;
    const int now = getpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)));
    if (errno == 0) setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), std::min(19, now + kWorkerNiceIncrement));
  }

  // 1. Force history: the largest |F| per bucket of run time.
  const float f = static_cast<float>(s.force_n.norm());
  if (!bucket_open) {
    bucket_open = true;
    bucket_start_s = s.time_s;
    bucket_max_n = f;
  } else if (s.time_s - bucket_start_s >= kForceBucketS - 1e-9) {
    forces.TryPush(ForcePoint{bucket_start_s, bucket_max_n});
    bucket_start_s = s.time_s;
    bucket_max_n = f;
  } else {
    bucket_max_n = std::max(bucket_max_n, f);
  }

  // 2. Servo status: the safety state from the samples (rate, jitter, overruns and SCHED_FIFO are
  // the loop's own statistics, loop_stats, merged in servo_stats()).
  servo_now.running = true;
  servo_now.realtime = interactive;
  servo_now.force_scale = s.force_scale;
  for (int b = 0; b < haptics::kSafetyEventKinds; ++b)
    if ((s.safety_events & (1u << b)) != 0) last_fault_s[static_cast<std::size_t>(b)] = s.time_s;
  std::uint32_t recent = 0;
  for (int b = 0; b < haptics::kSafetyEventKinds; ++b) {
    const std::uint32_t bit = 1u << b;
    if ((bit & haptics::kSafetyFaultMask) != 0 && last_fault_s[static_cast<std::size_t>(b)] > 0.0 &&
        s.time_s - last_fault_s[static_cast<std::size_t>(b)] < 1.0)
      recent |= bit;
  }
  servo_now.recent_faults = recent;
  servo.Store(servo_now);

  // 3. Progress at 20 Hz (wall time).
  const Clock::time_point now = Clock::now();
  if (std::chrono::duration<double>(now - last_progress).count() >= kProgressPeriodS) {
    last_progress = now;
    PublishProgress(s, scorer.Score());
  }

  // 4. Scripted runs: sim time advances at `speed` x wall time (sleep when ahead by > 2 ms).
  if (!interactive && std::isfinite(options.speed)) {
    const double wall_s = std::chrono::duration<double>(now - wall_start).count();
    const double due_s = s.time_s / options.speed;
    // In slices of at most 10 ms, so that a stop request (or the destructor) is seen at any pace.
    double ahead_s = due_s - wall_s;
    while (ahead_s > 0.002 && !stop.load(std::memory_order_acquire)) {
      std::this_thread::sleep_for(std::chrono::duration<double>(std::min(ahead_s, 0.01)));
      ahead_s = due_s - std::chrono::duration<double>(Clock::now() - wall_start).count();
    }
  }
}

void LiveSession::Impl::Run() {
  curriculum::SessionRunOptions so;
  so.run = haptics::DefaultRunOptions(scenario->spec.scene);
  so.db_path = options.db_path;
  so.trainee = options.trainee;
  so.cohort = options.cohort;
  so.pliant_version = options.pliant_version;
  so.script_path = script_path;
  so.run.device = device;
  so.run.realtime = interactive;
  // As `pliant run`: the budget governor in real time only (virtual time stays machine-independent).
  so.run.client.adaptive_budget = interactive;
  so.run.live.stop = &stop;
  so.run.live.shape = &shape;
  so.run.live.stats = &loop_stats;
  if (interactive && device == haptics::DeviceKind::kSimulated) so.run.live.target = &target;
  so.observer = [this](const haptics::ServoSample& s, const curriculum::Scorer& scorer) { Consume(s, scorer); };
  wall_start = Clock::now();
  last_progress = wall_start;
  core::Status st;
  try {
    st = curriculum::RunSession(*scenario, script, so, &result);
  } catch (const std::exception& e) {
    st = core::Status::Error(std::string("live session: ") + e.what());
  }
  // The last partial force bucket and the final progress (from the final score when there is one).
  if (bucket_open) forces.TryPush(ForcePoint{bucket_start_s, bucket_max_n});
  haptics::ServoSample last = latest.Load();
  PublishProgress(last, result.score);  // RunSession's final score
  servo_now.running = false;
  servo.Store(servo_now);
  status = st;
  done.store(true, std::memory_order_release);
}

LiveSession::LiveSession() : impl_(std::make_unique<Impl>()) {}

LiveSession::~LiveSession() {
  if (impl_ && impl_->worker.joinable()) {
    impl_->stop.store(true, std::memory_order_release);
    impl_->worker.join();
  }
}

core::Status LiveSession::Start(const curriculum::LoadedScenario& scenario, const LiveSessionOptions& options,
                                std::unique_ptr<LiveSession>* out) {
  if (out == nullptr) return core::Status::Error("LiveSession::Start: out is null");
  std::unique_ptr<LiveSession> session(new LiveSession());
  Impl& m = *session->impl_;
  m.scenario = &scenario;
  m.options = options;
  m.interactive = options.script_path.empty();
  m.rate_hz = scenario.spec.scene.servo_rate_hz;
  if (!m.interactive && (!(options.speed > 0.0) || std::isnan(options.speed)))
    return core::Status::Error("live session: \"speed\" must be > 0 (inf: as fast as possible), got " +
                               std::to_string(options.speed));
  if (!options.db_path.empty()) {
    if (core::Status s = curriculum::ValidateTraineeName(options.trainee, options.cohort); !s.ok()) return s;
  }

  // 1. The rest tip (handle frame) for the deflection shown and annotated.
  core::RodModel rod;
  if (core::CompileRod(scenario.spec.scene.instrument.rod, &rod).ok() && !rod.rest_position_m.empty())
    m.rest_tip_handle_m = rod.rest_position_m.back();

  // 2. The stylus: a script (virtual time), or the live target starting at the scenario's good
  // script's start pose (else the middle of the device workspace).
  if (!m.interactive) {
    m.script_path = ResolveAsset(options.script_path, "scripts");
    if (core::Status s = haptics::ParseStylusScriptFile(m.script_path, &m.script); !s.ok()) return s;
    // A scene made for a PHANToM still plays a script on the simulated device in virtual time.
    m.device = scenario.spec.scene.device.kind == haptics::DeviceKind::kPhantom ? haptics::DeviceKind::kSimulated
                                                                               : scenario.spec.scene.device.kind;
    m.start.position_m = m.script.start_position_m;
    m.start.rotation = m.script.start_rotation.normalized().toRotationMatrix();
  } else {
    const haptics::DeviceLimits& limits = scenario.spec.scene.device.limits;
    m.start.position_m = 0.5 * (limits.workspace_min_m + limits.workspace_max_m);
    haptics::StylusScript good;
    const fs::path good_path = GoodScriptPath(scenario.spec.name);
    std::error_code ec;
    if (fs::exists(good_path, ec) && haptics::ParseStylusScriptFile(good_path.string(), &good).ok()) {
      m.start.position_m = good.start_position_m;
      m.start.rotation = good.start_rotation.normalized().toRotationMatrix();
    }
    m.device = haptics::DeviceKind::kSimulated;
    if (options.prefer_phantom) {
      // Probe: a device that answers is closed again here and opened by the run.
      core::Status probe;
      if (std::unique_ptr<haptics::HapticDevice> d = haptics::MakePhantomDevice(&probe); d != nullptr)
        m.device = haptics::DeviceKind::kPhantom;
    }
    haptics::LiveTarget t;
    t.pose = m.start;
    m.target.Store(t);
  }
  LiveProgress p;
  p.time_target_s = scenario.spec.time.target_s;
  p.time_limit_s = scenario.spec.time.limit_s;
  p.working_length_m = scenario.spec.has_path ? scenario.spec.path.working_length_m : 0.0;
  m.progress.Store(p);

  // 3. The worker.
  Impl* impl = session->impl_.get();
  impl->worker = std::thread([impl]() { impl->Run(); });
  *out = std::move(session);
  return core::Status::Ok();
}

void LiveSession::SetTarget(const core::Pose& target, std::uint32_t buttons) {
  haptics::LiveTarget t;
  t.pose = target;
  t.buttons = buttons;
  impl_->target.Store(t);
}
const core::Pose& LiveSession::start_pose() const { return impl_->start; }
void LiveSession::RequestStop() { impl_->stop.store(true, std::memory_order_release); }
bool LiveSession::finished() const { return impl_->done.load(std::memory_order_acquire); }
const curriculum::SessionRunResult& LiveSession::result() const { return impl_->result; }
const core::Status& LiveSession::status() const { return impl_->status; }
haptics::RodShapeFrame LiveSession::shape() const { return impl_->shape.Load(); }
haptics::ServoSample LiveSession::latest() const { return impl_->latest.Load(); }
LiveProgress LiveSession::progress() const { return impl_->progress.Load(); }
void LiveSession::DrainForces(std::vector<ForcePoint>* out) {
  ForcePoint p;
  while (impl_->forces.TryPop(&p)) out->push_back(p);
}
haptics::DeviceKind LiveSession::device() const { return impl_->device; }
bool LiveSession::interactive() const { return impl_->interactive; }
LiveServoStats LiveSession::servo_stats() const {
  LiveServoStats s = impl_->servo.Load();
  if (impl_->interactive) {
    const haptics::ServoStats loop = impl_->loop_stats.Load();
    s.rate_hz = loop.last_second.rate_hz;
    s.jitter_p99_s = loop.last_second.period_jitter_p99_s;
    s.overruns = loop.total.overruns;
    s.fifo = loop.fifo;
  } else {
    s.rate_hz = impl_->rate_hz;  // virtual time: the nominal rate, no jitter
  }
  return s;
}
const curriculum::LoadedScenario& LiveSession::scenario() const { return *impl_->scenario; }

std::vector<Eigen::Vector3d> LiveSession::RestInstrumentPoints(const core::Pose& stylus) const {
  const core::Pose& mount = impl_->scenario->spec.scene.instrument.mount;
  const Eigen::Matrix3d r = stylus.rotation * mount.rotation;
  const Eigen::Vector3d clamp = stylus.rotation * mount.position_m + stylus.position_m;
  return {stylus.position_m, clamp, r * impl_->rest_tip_handle_m + clamp};
}

void LiveSession::FillServoStatus(ServoStatus* out) const {
  const LiveServoStats s = servo_stats();
  out->running = !finished();
  out->device = haptics::DeviceKindName(impl_->device);
  out->virtual_time = !impl_->interactive;
  out->rate_hz = s.rate_hz;
  out->jitter_p99_s = s.jitter_p99_s;
  out->overruns = s.overruns;
  out->fifo = s.fifo;
  if (s.recent_faults != 0) {
    for (int b = 0; b < haptics::kSafetyEventKinds; ++b) {
      if ((s.recent_faults & (1u << b)) != 0) {
        out->safety = "fault";
        out->safety_fault = haptics::SafetyEventName(static_cast<haptics::SafetyEvent>(1u << b));
        break;
      }
    }
  } else if (s.force_scale < 1.0) {
    out->safety = "ramping";
  } else {
    out->safety = "ok";
  }
}

double LiveSession::TipDeflection(const haptics::RodShapeFrame& shape) const {
  if (shape.num_nodes < 1) return 0.0;
  const Eigen::Vector3d rest = shape.handle.rotation * impl_->rest_tip_handle_m + shape.handle.position_m;
  return (shape.node_position_m[static_cast<std::size_t>(shape.num_nodes - 1)] - rest).norm();
}

}  // namespace pliant::app::gui
