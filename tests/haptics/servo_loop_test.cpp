#include "pliant/haptics/servo_loop.h"

#include <gtest/gtest.h>
#include <linux/capability.h>
#include <pthread.h>
#include <sys/syscall.h>
#include <unistd.h>
#include <sched.h>
#include <time.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <thread>
#include <vector>

#include "allocation_count.h"

namespace pliant::haptics {
namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

// A device whose stylus moves on a fixed trajectory (x = 1 mm + 0.5 mm sin(2 pi t): always pressing
// into the wall at x = 0, 0.5 to 1.5 N). Writes are kept (last force, count); finished after `finish_after` reads.
class TestDevice : public HapticDevice {
 public:
  explicit TestDevice(std::int64_t finish_after = -1) : finish_after_(finish_after) {}
  const DeviceLimits& limits() const override { return limits_; }
  DeviceKind kind() const override { return DeviceKind::kScripted; }
  void Read(double time_s, DeviceSample* out) noexcept override {
    out->time_s = time_s;
    out->pose.rotation.setIdentity();
    out->pose.position_m = Eigen::Vector3d(0.001 + 0.0005 * std::sin(2 * M_PI * time_s), 0.001, 0.0);
    out->velocity_m_per_s = Eigen::Vector3d(0.0005 * 2 * M_PI * std::cos(2 * M_PI * time_s), 0, 0);
    out->error = kDeviceErrorNone;
    ++reads_;
  }
  void Write(const Eigen::Vector3d& force_n, const Eigen::Vector3d&) noexcept override {
    last_force_ = force_n;
    writes_.fetch_add(1, std::memory_order_relaxed);
  }
  bool finished() const noexcept override { return finish_after_ >= 0 && reads_ >= finish_after_; }

  DeviceLimits limits_ = PhantomDesktopLimits();
  std::int64_t finish_after_;
  std::int64_t reads_ = 0;
  Eigen::Vector3d last_force_ = Eigen::Vector3d::Constant(-1);
  std::atomic<long> writes_{0};
};

// A spring wall at x = 0 (k = 1000 N/m): F = -k x when x > 0. Optionally busy-waits `busy_s` on
// chosen ticks of its own count (to overrun the period for real).
class WallClient : public ServoClient {
 public:
  void Tick(const DeviceSample& s, double, ServoClientOutput* out) noexcept override {
    const double x = s.pose.position_m.x();
    out->force_n = Eigen::Vector3d(x > 0 ? -1000.0 * x : 0.0, 0, 0);
    out->contacts = x > 0 ? 1 : 0;
    out->max_penetration_m = x > 0 ? x : 0.0;
    out->tip_position_m = s.pose.position_m;
    if (busy_every > 0 && ticks_ > 0 && ticks_ % busy_every == 0) {
      timespec t0{}, t{};
      clock_gettime(CLOCK_MONOTONIC, &t0);
      do {
        clock_gettime(CLOCK_MONOTONIC, &t);
      } while ((t.tv_sec - t0.tv_sec) * 1e9 + (t.tv_nsec - t0.tv_nsec) < busy_s * 1e9);
    }
    ++ticks_;
  }
  std::int64_t busy_every = 0;
  double busy_s = 0.0;
  std::int64_t ticks_ = 0;
};

std::unique_ptr<ServoLoop> MakeLoop(HapticDevice* device, ServoClient* client, const ServoLoopDef& def = {}) {
  std::unique_ptr<ServoLoop> loop;
  const core::Status s = ServoLoop::Create(device, client, def, &loop);
  EXPECT_TRUE(s.ok()) << s.message();
  return loop;
}

std::vector<ServoSample> RunVirtualCollect(ServoLoop* loop, std::int64_t ticks,
                                           const std::function<void(const ServoSample&)>& each = nullptr) {
  std::vector<ServoSample> samples;
  samples.reserve(static_cast<std::size_t>(ticks));
  const core::Status s = loop->RunVirtual(ticks, [&](const ServoSample& sample) {
    samples.push_back(sample);
    if (each) each(sample);
    return true;
  });
  EXPECT_TRUE(s.ok()) << s.message();
  return samples;
}

// True when this process may use SCHED_FIFO (probed on a scratch thread).
bool FifoPermitted() {
  bool ok = false;
  std::thread t([&] {
    sched_param p{};
    p.sched_priority = 1;
    ok = pthread_setschedparam(pthread_self(), SCHED_FIFO, &p) == 0;
  });
  t.join();
  return ok;
}

TEST(ServoLoop, CreateRejectsBadSettingsNamingTheField) {
  TestDevice device;
  WallClient client;
  std::unique_ptr<ServoLoop> loop;
  ServoLoopDef def;
  def.rate_hz = 499;
  core::Status s = ServoLoop::Create(&device, &client, def, &loop);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("rate_hz"), std::string::npos) << s.message();
  def.rate_hz = 10001;
  EXPECT_FALSE(ServoLoop::Create(&device, &client, def, &loop).ok());
  def = ServoLoopDef();
  def.fifo_priority = 0;
  s = ServoLoop::Create(&device, &client, def, &loop);
  EXPECT_NE(s.message().find("fifo_priority"), std::string::npos) << s.message();
  s = ServoLoop::Create(nullptr, &client, ServoLoopDef(), &loop);
  EXPECT_NE(s.message().find("device"), std::string::npos) << s.message();
  def = ServoLoopDef();
  def.safety.fault_hold_s = -1;
  s = ServoLoop::Create(&device, &client, def, &loop);
  EXPECT_NE(s.message().find("fault_hold_s"), std::string::npos) << s.message();
  def = ServoLoopDef();
  def.rate_hz = 500;
  EXPECT_TRUE(ServoLoop::Create(&device, &client, def, &loop).ok());
  def.rate_hz = 10000;
  EXPECT_TRUE(ServoLoop::Create(&device, &client, def, &loop).ok());
}

// Tick k happens at k / rate exactly, forces are the wall's after the ramp, and the device got
// every write (plus the final zero).
TEST(ServoLoop, VirtualTimeIsTickOverRateExactly) {
  TestDevice device;
  WallClient client;
  auto loop = MakeLoop(&device, &client);
  const auto samples = RunVirtualCollect(loop.get(), 1200);
  ASSERT_EQ(samples.size(), 1200u);
  for (std::size_t k = 0; k < samples.size(); ++k) {
    EXPECT_EQ(samples[k].tick, static_cast<std::int64_t>(k));
    EXPECT_EQ(samples[k].time_s, static_cast<double>(k) / 1000.0);
    EXPECT_EQ(samples[k].period_ns, 0);
    const double scale = std::min(1.0, static_cast<double>(k) / 500.0);
    EXPECT_NEAR((samples[k].force_n - scale * samples[k].client_force_n).norm(), 0.0, 1e-15);
  }
  EXPECT_EQ(device.writes_.load(), 1201);
  EXPECT_EQ(device.last_force_, Eigen::Vector3d::Zero());  // left without force
  EXPECT_EQ(loop->latest().Load().tick, 1199);
  EXPECT_FALSE(loop->running());
}

// Bitwise equality (an injected NaN equals itself bit for bit).
template <typename T>
bool SameBits(const T& a, const T& b) {
  return std::memcmp(static_cast<const void*>(&a), static_cast<const void*>(&b), sizeof(T)) == 0;
}

bool SameSample(const ServoSample& a, const ServoSample& b) {
  return a.tick == b.tick && SameBits(a.time_s, b.time_s) && SameBits(a.pose.rotation, b.pose.rotation) &&
         SameBits(a.pose.position_m, b.pose.position_m) && SameBits(a.velocity_m_per_s, b.velocity_m_per_s) &&
         a.buttons == b.buttons && SameBits(a.client_force_n, b.client_force_n) && SameBits(a.force_n, b.force_n) &&
         SameBits(a.torque_nm, b.torque_nm) && SameBits(a.tip_position_m, b.tip_position_m) &&
         a.contacts == b.contacts && SameBits(a.max_penetration_m, b.max_penetration_m) &&
         a.full_update == b.full_update && SameBits(a.force_scale, b.force_scale) &&
         a.safety_events == b.safety_events && a.device_error == b.device_error &&
         a.period_ns == b.period_ns;  // tick_cost_ns is wall time
}

// Two identical virtual runs (with faults injected at the same ticks) give the same samples bit for
// bit; tick_cost_ns is the one measured field and is excluded.
TEST(ServoLoop, VirtualRunIsBitDeterministic) {
  auto run = [] {
    TestDevice device;
    WallClient client;
    auto loop = MakeLoop(&device, &client);
    SpscQueue<ServoCommand>& commands = loop->commands();
    return RunVirtualCollect(loop.get(), 3000, [&](const ServoSample& s) {
      if (s.tick == 700) commands.TryPush({ServoCommandKind::kInjectDeviceError, 3, 0.0});
      if (s.tick == 1500) commands.TryPush({ServoCommandKind::kInjectNonFiniteForce, 1, 0.0});
      if (s.tick == 2200) commands.TryPush({ServoCommandKind::kSetForceScale, 1, 0.5});
    });
  };
  const auto a = run();
  const auto b = run();
  ASSERT_EQ(a.size(), b.size());
  std::size_t differing = 0;
  for (std::size_t k = 0; k < a.size(); ++k) differing += SameSample(a[k], b[k]) ? 0 : 1;
  EXPECT_EQ(differing, 0u);
  EXPECT_TRUE(a[701].safety_events & kSafetyDeviceError);  // the run did take the fault path
}

TEST(ServoLoop, VirtualRunReportsNominalRate) {
  TestDevice device;
  WallClient client;
  auto loop = MakeLoop(&device, &client);
  RunVirtualCollect(loop.get(), 2500);
  const ServoStats st = loop->stats();
  EXPECT_FALSE(st.running);
  EXPECT_FALSE(st.realtime);
  EXPECT_EQ(st.ticks, 2500);
  EXPECT_EQ(st.windows, 2);
  EXPECT_EQ(st.last_second.ticks, 1000);
  // rate = ticks / (ticks x T): one rounding.
  EXPECT_NEAR(st.last_second.rate_hz, 1000.0, 1e-9);
  EXPECT_NEAR(st.total.rate_hz, 1000.0, 1e-9);
  EXPECT_EQ(st.total.ticks, 2500);
  EXPECT_EQ(st.total.period_jitter_max_s, 0.0);
  EXPECT_GT(st.total.tick_cost_max_s, 0.0);
  EXPECT_LE(st.total.tick_cost_p50_s, st.total.tick_cost_p99_s);
  EXPECT_LE(st.total.tick_cost_p99_s, st.total.tick_cost_max_s);
  const SafetyReport r = loop->safety_report();
  EXPECT_EQ(r.ticks, 2500);
  EXPECT_EQ(r.TicksOf(kSafetyRampIn), 500);
  std::printf("[ virtual  ] rate %.3f Hz, tick cost p50 %.2f us p99 %.2f us max %.2f us\n", st.total.rate_hz,
              st.total.tick_cost_p50_s * 1e6, st.total.tick_cost_p99_s * 1e6, st.total.tick_cost_max_s * 1e6);
}

TEST(ServoLoop, VirtualRunEndsWhenTheDeviceFinishesOrOnStop) {
  TestDevice device(700);
  WallClient client;
  auto loop = MakeLoop(&device, &client);
  std::int64_t ticks = 0;
  ASSERT_TRUE(loop->RunVirtual(-1, nullptr, &ticks).ok());
  EXPECT_EQ(ticks, 700);
  EXPECT_FALSE(loop->RunVirtual(10, nullptr).ok());  // a loop runs once

  TestDevice open_ended;
  auto stopped = MakeLoop(&open_ended, &client);
  stopped->commands().TryPush({ServoCommandKind::kStop, 1, 0.0});
  ASSERT_TRUE(stopped->RunVirtual(-1, nullptr, &ticks).ok());
  EXPECT_EQ(ticks, 1);
}

// Each injected fault zeroes the force of the tick it reaches, holds 100 ticks, ramps over 250.
TEST(ServoLoop, InjectedFaultsZeroForceOnTheSameTickThenRampBack) {
  struct Case {
    ServoCommandKind kind;
    SafetyEvent event;
  };
  for (const Case c : {Case{ServoCommandKind::kInjectDeviceError, kSafetyDeviceError},
                       Case{ServoCommandKind::kInjectNonFinitePose, kSafetyNonFiniteInput},
                       Case{ServoCommandKind::kInjectNonFiniteForce, kSafetyNonFiniteOutput},
                       Case{ServoCommandKind::kInjectDeadlineMiss, kSafetyDeadlineMiss}}) {
    TestDevice device;
    WallClient client;
    auto loop = MakeLoop(&device, &client);
    const std::int64_t fault = 1000;  // pushed after tick 999: applied at tick 1000
    const auto samples = RunVirtualCollect(loop.get(), 1500, [&](const ServoSample& s) {
      if (s.tick == fault - 1) loop->commands().TryPush({c.kind, 1, 0.0});
    });
    const char* name = SafetyEventName(c.event);
    const ServoSample& f = samples[fault];
    EXPECT_TRUE(f.safety_events & c.event) << name;
    EXPECT_EQ(f.force_n, Eigen::Vector3d::Zero()) << name;
    EXPECT_FALSE(samples[fault - 1].safety_events & kSafetyFaultMask) << name;
    EXPECT_NE(samples[fault - 1].force_n, Eigen::Vector3d::Zero()) << name;  // in contact before
    for (std::int64_t k = fault + 1; k <= fault + 100; ++k)
      EXPECT_EQ(samples[k].force_n, Eigen::Vector3d::Zero()) << name << " hold tick " << k;
    for (std::int64_t j = 1; j <= 300; ++j) {
      const ServoSample& s = samples[static_cast<std::size_t>(fault + 100 + j)];
      const double scale = std::min(1.0, j / 250.0);
      EXPECT_EQ(s.force_scale, scale) << name << " ramp tick " << j;
      EXPECT_NEAR((s.force_n - scale * s.client_force_n).norm(), 0.0, 1e-15) << name;
    }
    const SafetyReport r = loop->safety_report();
    EXPECT_EQ(r.EpisodesOf(c.event), 1) << name;
    EXPECT_DOUBLE_EQ(r.first_time_s[SafetyEventIndex(c.event)], 1.0) << name;
    if (c.kind == ServoCommandKind::kInjectDeviceError) {
      EXPECT_EQ(f.device_error, kDeviceErrorInjected);
    }
    if (c.kind == ServoCommandKind::kInjectNonFinitePose) {
      EXPECT_TRUE(std::isnan(f.pose.position_m.x()));
    }
  }
}

// Virtual time is deterministic: a tick that takes 3 ms of wall time is no deadline miss unless the
// watchdog is asked for.
TEST(ServoLoop, DeadlineWatchdogIsOffInVirtualTimeUnlessAsked) {
  for (const bool watchdog : {false, true}) {
    TestDevice device;
    WallClient client;
    client.busy_every = 600;
    client.busy_s = 3e-3;
    ServoLoopDef def;
    def.deadline_watchdog_in_virtual_time = watchdog;
    auto loop = MakeLoop(&device, &client, def);
    const auto samples = RunVirtualCollect(loop.get(), 700);
    EXPECT_EQ((samples[600].safety_events & kSafetyDeadlineMiss) != 0, watchdog);
    EXPECT_EQ(samples[600].force_n == Eigen::Vector3d::Zero(), watchdog);
    EXPECT_GE(samples[600].tick_cost_ns, 3000000);
  }
}

TEST(ServoLoop, ForceScaleCommandActsDownAtOnceAndUpAsARamp) {
  TestDevice device;
  WallClient client;
  auto loop = MakeLoop(&device, &client);
  const auto samples = RunVirtualCollect(loop.get(), 1500, [&](const ServoSample& s) {
    if (s.tick == 599) loop->commands().TryPush({ServoCommandKind::kSetForceScale, 1, 0.25});
    if (s.tick == 899) loop->commands().TryPush({ServoCommandKind::kSetForceScale, 1, 1.0});
  });
  EXPECT_EQ(samples[600].force_scale, 0.25);
  EXPECT_NEAR((samples[600].force_n - 0.25 * samples[600].client_force_n).norm(), 0.0, 1e-15);
  // Up by 1 / 250 per tick: 0.25 -> 1 in 187.5 ticks.
  EXPECT_NEAR(samples[900].force_scale, 0.25 + 1.0 / 250.0, 1e-12);
  EXPECT_NEAR(samples[1000].force_scale, 0.25 + 101.0 / 250.0, 1e-12);
  EXPECT_EQ(samples[1100].force_scale, 1.0);
}

TEST(ServoLoop, SampleQueueDropsWhenFullAndCountsDrops) {
  TestDevice device;
  WallClient client;
  ServoLoopDef def;
  def.sample_queue_capacity = 100;
  auto loop = MakeLoop(&device, &client, def);
  ASSERT_TRUE(loop->RunVirtual(300, nullptr).ok());
  EXPECT_EQ(loop->stats().samples_dropped, 200u);
  ServoSample s;
  for (std::int64_t k = 0; k < 100; ++k) {
    ASSERT_TRUE(loop->samples().TryPop(&s));
    EXPECT_EQ(s.tick, k);
  }
  EXPECT_FALSE(loop->samples().TryPop(&s));
}

// Counts, on the servo thread, the allocations between the start and the end of every tick.
struct AllocationHook {
  long at_begin = 0;
  std::atomic<long> allocations{0};
  std::atomic<long> ticks{0};
  static void Hook(void* user, ServoTickPhase phase) noexcept {
    auto* self = static_cast<AllocationHook*>(user);
    if (phase == ServoTickPhase::kBegin) {
      self->at_begin = test::ThreadAllocationCount();
    } else {
      self->allocations.fetch_add(test::ThreadAllocationCount() - self->at_begin, std::memory_order_relaxed);
      self->ticks.fetch_add(1, std::memory_order_relaxed);
    }
  }
};

TEST(ServoLoop, ServoThreadTickAllocatesNothing) {
  TestDevice device;
  WallClient client;
  AllocationHook hook;
  ServoLoopDef def;
  def.tick_hook = &AllocationHook::Hook;
  def.tick_hook_user = &hook;
  auto loop = MakeLoop(&device, &client, def);
  // Inject every fault path while it runs, from this (the single command-producing) thread.
  ASSERT_TRUE(loop->Start().ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  loop->commands().TryPush({ServoCommandKind::kInjectDeviceError, 5, 0.0});
  loop->commands().TryPush({ServoCommandKind::kInjectNonFinitePose, 5, 0.0});
  loop->commands().TryPush({ServoCommandKind::kInjectNonFiniteForce, 5, 0.0});
  loop->commands().TryPush({ServoCommandKind::kInjectDeadlineMiss, 1, 0.0});
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  loop->Stop();
  EXPECT_GT(hook.ticks.load(), 100);  // the hook did run: > 1/3 of 300 nominal ticks
  EXPECT_EQ(hook.allocations.load(), 0);
  std::printf("[ alloc    ] %ld real-time ticks, %ld allocations inside them\n", hook.ticks.load(),
              hook.allocations.load());

  // The same in virtual time (all on this thread, so the count is this thread's).
  TestDevice device2;
  AllocationHook hook2;
  def.tick_hook_user = &hook2;
  auto virtual_loop = MakeLoop(&device2, &client, def);
  RunVirtualCollect(virtual_loop.get(), 2500, [&](const ServoSample& s) {
    if (s.tick == 1200) virtual_loop->commands().TryPush({ServoCommandKind::kInjectNonFiniteForce, 3, 0.0});
  });
  EXPECT_EQ(hook2.ticks.load(), 2500);
  EXPECT_EQ(hook2.allocations.load(), 0);
}

TEST(ServoLoop, RealtimeRunReportsStatisticsAndWarnsWhenFifoIsRefused) {
  TestDevice device;
  WallClient client;
  auto loop = MakeLoop(&device, &client);
  ASSERT_TRUE(loop->Start().ok());
  EXPECT_FALSE(loop->Start().ok());  // started once
  std::this_thread::sleep_for(std::chrono::milliseconds(1300));
  const ServoStats mid = loop->stats();
  loop->Stop();
  const ServoStats st = loop->stats();
  EXPECT_TRUE(mid.running);
  EXPECT_GE(mid.windows, 1);
  EXPECT_FALSE(st.running);
  EXPECT_TRUE(st.realtime);
  // Not a speed assertion: a loaded CI box must pass. Only that the loop kept more than half its rate.
  EXPECT_GT(st.total.rate_hz, 500.0);
  EXPECT_GT(st.last_second.rate_hz, 500.0);
  EXPECT_LE(st.total.period_jitter_p50_s, st.total.period_jitter_p99_s);
  EXPECT_LE(st.total.period_jitter_p99_s, st.total.period_jitter_max_s);
  std::printf(
      "[ realtime ] fifo %d, %lld ticks, rate %.2f Hz (last window %.2f Hz), jitter p50 %.1f us p99 %.1f us max "
      "%.1f us, cost p50 %.2f us p99 %.2f us max %.1f us, overruns %lld\n",
      st.fifo ? 1 : 0, static_cast<long long>(st.ticks), st.total.rate_hz, st.last_second.rate_hz,
      st.total.period_jitter_p50_s * 1e6, st.total.period_jitter_p99_s * 1e6, st.total.period_jitter_max_s * 1e6,
      st.total.tick_cost_p50_s * 1e6, st.total.tick_cost_p99_s * 1e6, st.total.tick_cost_max_s * 1e6,
      static_cast<long long>(st.total.overruns));
  bool warned = false;
  for (const std::string& w : loop->warnings()) {
    std::printf("[ warning  ] %s\n", w.c_str());
    warned = warned || w.find("SCHED_FIFO") != std::string::npos;
  }
  if (FifoPermitted()) {
    EXPECT_TRUE(st.fifo);
    EXPECT_FALSE(warned);
  } else {
    EXPECT_FALSE(st.fifo);
    EXPECT_TRUE(warned) << "SCHED_FIFO is refused here: the loop must say so";
  }
}

// Drops CAP_SYS_NICE from the calling thread's effective set (capabilities are per thread: a raw
// capset changes only this thread and the threads it creates). With the rtprio limit at 0 (the
// default) SCHED_FIFO is then refused, as in an unprivileged container.
bool DropSysNiceForThisThread() {
  __user_cap_header_struct header{_LINUX_CAPABILITY_VERSION_3, 0};
  __user_cap_data_struct data[2] = {};
  if (syscall(SYS_capget, &header, data) != 0) return false;
  data[CAP_SYS_NICE / 32].effective &= ~(1u << (CAP_SYS_NICE % 32));
  return syscall(SYS_capset, &header, data) == 0;
}

// Where SCHED_FIFO is refused the loop still runs, best effort, and warnings() says why.
TEST(ServoLoop, RealtimeWarnsWhenFifoIsRefused) {
  bool dropped = false, permitted = true;
  std::vector<std::string> warnings;
  ServoStats st;
  std::thread unprivileged([&] {
    dropped = DropSysNiceForThisThread();
    sched_param p{};
    p.sched_priority = 1;
    permitted = pthread_setschedparam(pthread_self(), SCHED_FIFO, &p) == 0;
    if (permitted) return;
    TestDevice device;
    WallClient client;
    auto loop = MakeLoop(&device, &client);
    if (!loop->Start().ok()) return;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    loop->Stop();
    warnings = loop->warnings();
    st = loop->stats();
  });
  unprivileged.join();
  if (permitted) GTEST_SKIP() << "SCHED_FIFO is still permitted without CAP_SYS_NICE (rtprio limit > 0?)";
  std::printf("[ no fifo  ] capability dropped: %d\n", dropped ? 1 : 0);
  ASSERT_EQ(warnings.size(), 1u);
  std::printf("[ warning  ] %s\n", warnings[0].c_str());
  EXPECT_NE(warnings[0].find("SCHED_FIFO priority 80 was refused"), std::string::npos) << warnings[0];
  EXPECT_NE(warnings[0].find("best-effort absolute-deadline"), std::string::npos) << warnings[0];
  EXPECT_FALSE(st.fifo);
  EXPECT_GT(st.ticks, 10);  // and it ran
}

// try_fifo = false: the loop says it runs best effort.
TEST(ServoLoop, RealtimeWithoutFifoSaysItRunsBestEffort) {
  TestDevice device;
  WallClient client;
  ServoLoopDef def;
  def.try_fifo = false;
  auto loop = MakeLoop(&device, &client, def);
  ASSERT_TRUE(loop->Start().ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  loop->Stop();
  const ServoStats st = loop->stats();
  EXPECT_GT(st.total.rate_hz, 500.0);  // more than half the nominal rate; not a speed assertion
  std::printf("[ no fifo  ] %lld ticks, rate %.2f Hz, jitter p50 %.1f us p99 %.1f us max %.1f us, overruns %lld\n",
              static_cast<long long>(st.ticks), st.total.rate_hz, st.total.period_jitter_p50_s * 1e6,
              st.total.period_jitter_p99_s * 1e6, st.total.period_jitter_max_s * 1e6,
              static_cast<long long>(st.total.overruns));
  ASSERT_EQ(loop->warnings().size(), 1u);
  EXPECT_NE(loop->warnings()[0].find("SCHED_FIFO not requested"), std::string::npos) << loop->warnings()[0];
  EXPECT_NE(loop->warnings()[0].find("best-effort"), std::string::npos);
  EXPECT_FALSE(st.fifo);
}

// A client that busy-waits 1.5 ms (longer than the 1 ms period) on some ticks: those ticks write
// zero force and count a deadline miss; the force comes back through the hold and the ramp.
TEST(ServoLoop, RealtimeDeadlineMissZeroesForceCountsAndRampsBack) {
  TestDevice device;
  WallClient client;
  client.busy_every = 300;  // ~5 chances in 1.6 s for a ramp that no late tick interrupts
  client.busy_s = 1.5e-3;
  auto loop = MakeLoop(&device, &client);
  ASSERT_TRUE(loop->Start().ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(1600));
  loop->Stop();
  std::vector<ServoSample> samples;
  ServoSample s;
  while (loop->samples().TryPop(&s)) samples.push_back(s);
  ASSERT_GT(samples.size(), 1000u);
  int busy_seen = 0;
  int ramps_checked = 0;
  for (std::size_t k = 1; k < samples.size(); ++k) {
    if (samples[k].tick % 300 != 0) continue;  // the client's count equals the tick index
    ++busy_seen;
    EXPECT_GE(samples[k].tick_cost_ns, 1500000);
    EXPECT_TRUE(samples[k].safety_events & kSafetyDeadlineMiss) << "tick " << samples[k].tick;
    EXPECT_EQ(samples[k].force_n, Eigen::Vector3d::Zero());
    // Hold: zero whatever else happens (another miss only makes it zero too).
    bool hold_interrupted = false;
    for (std::size_t j = k + 1; j <= k + 100 && j < samples.size(); ++j) {
      EXPECT_EQ(samples[j].force_n, Eigen::Vector3d::Zero()) << "hold tick " << samples[j].tick;
      hold_interrupted = hold_interrupted || (samples[j].safety_events & kSafetyFaultMask) != 0;
    }
    if (hold_interrupted) continue;  // a late tick on a loaded box restarted the hold
    // Ramp: exactly j / 250 until another fault (a late tick on a loaded box) interrupts it.
    int uninterrupted = 0;
    for (std::size_t j = k + 101; j <= k + 100 + 250 && j < samples.size(); ++j) {
      if (samples[j].safety_events & kSafetyFaultMask) break;
      EXPECT_EQ(samples[j].force_scale, static_cast<double>(j - k - 100) / 250.0);
      ++uninterrupted;
    }
    if (uninterrupted >= 50) ++ramps_checked;
  }
  EXPECT_GE(busy_seen, 2);
  EXPECT_GE(ramps_checked, 1) << "every ramp after a miss was interrupted by another fault";
  const SafetyReport r = loop->safety_report();
  EXPECT_GE(r.EpisodesOf(kSafetyDeadlineMiss), busy_seen);
  EXPECT_GE(loop->stats().total.overruns, busy_seen);
  std::printf("[ deadline ] %d busy ticks, %lld miss episodes (%lld ticks), %d ramps checked\n", busy_seen,
              static_cast<long long>(r.EpisodesOf(kSafetyDeadlineMiss)),
              static_cast<long long>(r.TicksOf(kSafetyDeadlineMiss)), ramps_checked);
}

// A device whose own scheduler calls the tick (as OpenHaptics does), from its thread every 1 ms.
class VendorDevice : public TestDevice {
 public:
  bool drives_servo() const noexcept override { return true; }
  core::Status StartServo(ServoCallback callback, void* user) override {
    run_ = true;
    thread_ = std::thread([this, callback, user] {
      while (run_.load()) {
        callback(user);
        ++callbacks_;
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
      }
    });
    return core::Status::Ok();
  }
  void StopServo() override {
    run_ = false;
    if (thread_.joinable()) thread_.join();
  }
  std::atomic<bool> run_{false};
  std::atomic<long> callbacks_{0};
  std::thread thread_;
};

TEST(ServoLoop, VendorDrivenDeviceRunsTheTickFromItsScheduler) {
  VendorDevice device;
  WallClient client;
  auto loop = MakeLoop(&device, &client);
  ASSERT_TRUE(loop->Start().ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(150));
  loop->Stop();
  const ServoStats st = loop->stats();
  EXPECT_FALSE(st.running);
  // A callback that arrives while Stop() runs returns without ticking.
  EXPECT_LE(st.ticks, device.callbacks_.load());
  EXPECT_GE(st.ticks, device.callbacks_.load() - 1);
  EXPECT_GT(st.ticks, 10);
  EXPECT_EQ(device.last_force_, Eigen::Vector3d::Zero());
  EXPECT_EQ(loop->latest().Load().tick, st.ticks - 1);
  EXPECT_TRUE(loop->warnings().empty());
  VendorDevice other;
  auto virtual_loop = MakeLoop(&other, &client);
  const core::Status s = virtual_loop->RunVirtual(10, nullptr);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("use Start()"), std::string::npos) << s.message();
}

TEST(ServoLoop, SetupEventsAppearInTheSafetyReport) {
  TestDevice device;
  WallClient client;
  auto loop = MakeLoop(&device, &client);
  const PassiveMaterial m = LimitToPassive(device.limits(), 1000.0, 5000.0, 0.0);
  ASSERT_EQ(m.events, kSafetyStiffnessLimited);
  loop->RecordSetupEvent(kSafetyStiffnessLimited, 5000.0);
  EXPECT_EQ(loop->safety_report().EpisodesOf(kSafetyStiffnessLimited), 1);
  ASSERT_TRUE(loop->RunVirtual(20, nullptr).ok());
  const SafetyReport r = loop->safety_report();
  EXPECT_EQ(r.log[0].kind, kSafetyStiffnessLimited);
  EXPECT_EQ(r.log[0].tick, -1);
  EXPECT_EQ(r.ticks, 20);
}

}  // namespace
}  // namespace pliant::haptics
