#include "pliant/haptics/safety.h"

#include <gtest/gtest.h>

#include <cctype>
#include <cmath>
#include <limits>
#include <set>
#include <string>

#include "allocation_count.h"

namespace pliant::haptics {
namespace {

constexpr double kRate = 1000.0;
constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
// Force values that are products of a few doubles: the scale j / N times a force is one or two
// roundings away from the exact product.
constexpr double kRoundOff = 1e-14;

DeviceSample CentredSample(double time_s) {
  DeviceSample s;
  s.time_s = time_s;
  return s;
}

// Drives one tick: input sample at tick time, client force, no cost check. Returns the force.
struct Driver {
  SafetyGovernor g;
  std::int64_t tick = 0;
  Eigen::Vector3d torque = Eigen::Vector3d::Zero();
  explicit Driver(const SafetyDef& def, const DeviceLimits& limits = PhantomDesktopLimits()) {
    EXPECT_TRUE(SafetyGovernor::Create(limits, kRate, def, &g).ok());
  }
  Eigen::Vector3d Step(const Eigen::Vector3d& request, DeviceSample sample, ServoClientOutput out = {},
                       double cost_s = SafetyGovernor::kCostNotChecked) {
    sample.time_s = static_cast<double>(tick++) / kRate;
    g.CheckInput(sample);
    out.force_n = request;
    Eigen::Vector3d f;
    g.Filter(out, cost_s, 1.0, &f, &torque);
    return f;
  }
  Eigen::Vector3d Step(const Eigen::Vector3d& request) { return Step(request, CentredSample(0)); }
};

SafetyDef NoRamp() {
  SafetyDef d;
  d.ramp_in_s = 0.0;
  return d;
}

TEST(Safety, EventNamesAreSnakeCaseUniqueAndIndexed) {
  std::set<std::string> names;
  for (int i = 0; i < kSafetyEventKinds; ++i) {
    const auto e = static_cast<SafetyEvent>(1u << i);
    const std::string name = SafetyEventName(e);
    EXPECT_NE(name, "unknown") << "bit " << i;
    for (char c : name) EXPECT_TRUE(std::islower(static_cast<unsigned char>(c)) || c == '_') << name;
    names.insert(name);
    EXPECT_EQ(SafetyEventIndex(e), i);
  }
  EXPECT_EQ(names.size(), static_cast<std::size_t>(kSafetyEventKinds));
  EXPECT_STREQ(SafetyEventName(static_cast<SafetyEvent>(kSafetyPeakClamped | kSafetyRampIn)), "unknown");
  EXPECT_STREQ(SafetyEventName(static_cast<SafetyEvent>(1u << kSafetyEventKinds)), "unknown");
  EXPECT_EQ(SafetyEventIndex(kSafetyEventNone), -1);
  EXPECT_STREQ(SafetyEventName(kSafetyContinuousClamped), "continuous_clamped");
}

TEST(Safety, CreateRejectsBadSettingsNamingTheField) {
  SafetyGovernor g;
  SafetyDef d;
  d.ramp_in_s = -1;
  core::Status s = SafetyGovernor::Create(PhantomDesktopLimits(), kRate, d, &g);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("ramp_in_s"), std::string::npos) << s.message();
  d = SafetyDef();
  d.continuous_tau_s = 0;
  s = SafetyGovernor::Create(PhantomDesktopLimits(), kRate, d, &g);
  EXPECT_NE(s.message().find("continuous_tau_s"), std::string::npos) << s.message();
  d = SafetyDef();
  d.deadline_cost_fraction = 1.5;
  s = SafetyGovernor::Create(PhantomDesktopLimits(), kRate, d, &g);
  EXPECT_NE(s.message().find("deadline_cost_fraction"), std::string::npos) << s.message();
  s = SafetyGovernor::Create(PhantomDesktopLimits(), 0.0, SafetyDef(), &g);
  EXPECT_NE(s.message().find("rate_hz"), std::string::npos) << s.message();
  DeviceLimits bad = PhantomDesktopLimits();
  bad.continuous_force_n = 10.0;  // > peak
  s = SafetyGovernor::Create(bad, kRate, SafetyDef(), &g);
  EXPECT_NE(s.message().find("continuous_force"), std::string::npos) << s.message();
}

// At start the force is scale x request with scale = k / N, N = ramp_in_s x rate = 500 ticks.
TEST(Safety, RampInIsLinearFromZeroToOneOverRampInTime) {
  Driver d{SafetyDef()};
  const Eigen::Vector3d request(0.6, -0.8, 0.0);  // 1 N: below the continuous limit, never clamped
  for (int k = 0; k <= 600; ++k) {
    const Eigen::Vector3d f = d.Step(request);
    const double scale = std::min(1.0, k / 500.0);
    EXPECT_NEAR((f - scale * request).norm(), 0.0, kRoundOff) << "tick " << k;
    EXPECT_EQ(d.g.force_scale(), scale) << "tick " << k;
    EXPECT_EQ((d.g.tick_events() & kSafetyRampIn) != 0, k < 500) << "tick " << k;
  }
  const SafetyReport& r = d.g.report();
  EXPECT_EQ(r.TicksOf(kSafetyRampIn), 500);
  EXPECT_EQ(r.EpisodesOf(kSafetyRampIn), 1);
  EXPECT_EQ(r.first_time_s[SafetyEventIndex(kSafetyRampIn)], 0.0);
  EXPECT_DOUBLE_EQ(r.last_time_s[SafetyEventIndex(kSafetyRampIn)], 0.499);
  EXPECT_EQ(r.zero_force_ticks, 1);  // tick 0: scale 0
}

TEST(Safety, SmoothstepRampMatchesFormula) {
  SafetyDef def;
  def.ramp_shape = RampShape::kSmoothstep;
  Driver d{def};
  const Eigen::Vector3d request(1.0, 0, 0);
  for (int k = 0; k <= 500; ++k) {
    const Eigen::Vector3d f = d.Step(request);
    const double s = k / 500.0;
    EXPECT_NEAR(f.x(), s * s * (3 - 2 * s), kRoundOff) << "tick " << k;
  }
}

TEST(Safety, PeakClampIsExactAndKeepsDirection) {
  Driver d{NoRamp()};
  const Eigen::Vector3d dir = Eigen::Vector3d(1, 2, 2) / 3.0;
  const Eigen::Vector3d f = d.Step(20.0 * dir);
  EXPECT_NEAR(f.norm(), 7.9, 7.9 * 1e-15);
  EXPECT_NEAR((f.normalized() - dir).norm(), 0.0, 1e-15);
  EXPECT_TRUE(d.g.tick_events() & kSafetyPeakClamped);
  ASSERT_EQ(d.g.report().log_size, 1);
  EXPECT_EQ(d.g.report().log[0].kind, kSafetyPeakClamped);
  EXPECT_NEAR(d.g.report().log[0].value, 20.0, 1e-12);
  // Just below the peak passes untouched.
  const Eigen::Vector3d g = d.Step(7.89 * dir);
  EXPECT_EQ(g, 7.89 * dir);
  EXPECT_FALSE(d.g.tick_events() & kSafetyPeakClamped);
}

// A sustained 3 N request settles at the 1.75 N continuous limit: the thermal mean of |F|^2 reaches
// Fc^2 at t* = -tau ln(1 - Fc^2 / 9) (closed form of the discrete EWMA, since ln(1 - a) = -T / tau
// exactly) and from then on the output is exactly Fc.
TEST(Safety, ContinuousClampSettlesAtContinuousLimit) {
  SafetyDef def = NoRamp();
  def.continuous_tau_s = 10.0;
  Driver d{def};
  const double fc = 1.75;
  const double t_star = -def.continuous_tau_s * std::log(1.0 - fc * fc / 9.0);
  const int ticks = static_cast<int>(5 * def.continuous_tau_s * kRate);  // 5 tau
  double last_tau_sum_sq = 0.0;
  for (int k = 0; k < ticks; ++k) {
    const Eigen::Vector3d f = d.Step(Eigen::Vector3d(0, 0, 3.0));
    if (k >= ticks - 10000) last_tau_sum_sq += f.squaredNorm();
    EXPECT_LE(d.g.rms_force_n(), fc * (1 + 1e-12)) << "tick " << k;
  }
  const Eigen::Vector3d f = d.Step(Eigen::Vector3d(0, 0, 3.0));
  // Tolerance: the allowed |F|^2 = m + (Fc^2 - m) / a divides a round-off in m by a = 1e-4.
  EXPECT_NEAR(f.norm(), fc, 1e-9);
  EXPECT_NEAR(std::sqrt(last_tau_sum_sq / 10000.0), fc, 1e-9);
  const double first = d.g.report().first_time_s[SafetyEventIndex(kSafetyContinuousClamped)];
  EXPECT_NEAR(first, t_star, 1.5e-3) << "closed form " << t_star << " s (one tick of slack)";
  EXPECT_EQ(d.g.report().EpisodesOf(kSafetyContinuousClamped), 1);
  std::printf("[ thermal  ] clamp from %.4f s (closed form %.4f s), settled %.12f N\n", first, t_star, f.norm());
}

// A 5 N burst from cold passes unchanged until the thermal mean reaches Fc^2, at
// t = -tau ln(1 - Fc^2 / 25) = 0.1307 tau.
TEST(Safety, ShortBurstAboveContinuousPasses) {
  Driver d{NoRamp()};
  const Eigen::Vector3d burst(5.0, 0, 0);
  for (int k = 0; k < 1000; ++k) {  // 1 s = 0.1 tau
    EXPECT_EQ(d.Step(burst), burst) << "tick " << k;
  }
  EXPECT_EQ(d.g.report().TicksOf(kSafetyContinuousClamped), 0);
  const double t_clamp = -10.0 * std::log(1.0 - 1.75 * 1.75 / 25.0);
  for (int k = 1000; k < 2000; ++k) d.Step(burst);
  EXPECT_NEAR(d.g.report().first_time_s[SafetyEventIndex(kSafetyContinuousClamped)], t_clamp, 1.5e-3);
  // Back to zero request: the model cools, nothing is clamped.
  for (int k = 0; k < 100; ++k) d.Step(Eigen::Vector3d::Zero());
  EXPECT_LT(d.g.rms_force_n(), 1.75);
}

// The full fault sequence: zero on the fault tick, zero for fault_hold_s (100 ticks), then the
// force scale j / 250 over ramp_after_fault_s.
void ExpectFaultHoldAndRamp(Driver* d, const Eigen::Vector3d& request, SafetyEvent expected_event) {
  const std::int64_t fault_tick = d->tick - 1;
  EXPECT_TRUE(d->g.tick_events() & expected_event);
  for (int j = 1; j <= 100; ++j) {
    EXPECT_EQ(d->Step(request), Eigen::Vector3d::Zero()) << "hold tick " << j;
    EXPECT_TRUE(d->g.tick_events() & kSafetyFaultHold);
  }
  for (int j = 1; j <= 260; ++j) {
    const Eigen::Vector3d f = d->Step(request);
    const double scale = std::min(1.0, j / 250.0);
    EXPECT_NEAR((f - scale * request).norm(), 0.0, kRoundOff) << "ramp tick " << j;
  }
  EXPECT_EQ(d->g.report().EpisodesOf(kSafetyFaultHold) >= 1, true);
  EXPECT_GE(fault_tick, 0);
}

TEST(Safety, NonFinitePoseZeroesForceOnTheSameTick) {
  Driver d{NoRamp()};
  const Eigen::Vector3d request(1.0, 0, 0);
  for (int k = 0; k < 10; ++k) EXPECT_EQ(d.Step(request), request);
  DeviceSample bad = CentredSample(0);
  bad.pose.position_m.y() = kNan;
  bad.time_s = static_cast<double>(d.tick) / kRate;
  EXPECT_FALSE(d.g.CheckInput(bad));  // the client must not run on it
  ++d.tick;
  ServoClientOutput out;
  out.force_n = request;
  Eigen::Vector3d f, t;
  d.g.Filter(out, SafetyGovernor::kCostNotChecked, 1.0, &f, &t);
  EXPECT_EQ(f, Eigen::Vector3d::Zero());
  EXPECT_EQ(d.g.force_scale(), 0.0);
  ExpectFaultHoldAndRamp(&d, request, kSafetyNonFiniteInput);
  // Velocity and rotation are checked too.
  DeviceSample v = CentredSample(0);
  v.velocity_m_per_s.z() = std::numeric_limits<double>::infinity();
  EXPECT_EQ(d.Step(request, v), Eigen::Vector3d::Zero());
  DeviceSample r = CentredSample(0);
  r.pose.rotation(1, 2) = kNan;
  EXPECT_EQ(d.Step(request, r), Eigen::Vector3d::Zero());
  EXPECT_EQ(d.g.report().EpisodesOf(kSafetyNonFiniteInput), 2);  // the last two ticks are one episode
}

TEST(Safety, NonFiniteClientForceZeroesForceOnTheSameTick) {
  Driver d{NoRamp()};
  const Eigen::Vector3d request(0, 1.0, 0);
  for (int k = 0; k < 10; ++k) d.Step(request);
  EXPECT_EQ(d.Step(Eigen::Vector3d(kNan, 0, 0)), Eigen::Vector3d::Zero());
  ExpectFaultHoldAndRamp(&d, request, kSafetyNonFiniteOutput);
}

TEST(Safety, DeviceErrorZeroesForceOnTheSameTick) {
  Driver d{NoRamp()};
  const Eigen::Vector3d request(0, 0, 1.0);
  for (int k = 0; k < 10; ++k) d.Step(request);
  DeviceSample s = CentredSample(0);
  s.error = kDeviceErrorOverheat | kDeviceErrorInjected;
  EXPECT_EQ(d.Step(request, s), Eigen::Vector3d::Zero());
  const SafetyReport& r = d.g.report();
  ASSERT_EQ(r.log_size, 1);
  EXPECT_EQ(r.log[0].kind, kSafetyDeviceError);
  EXPECT_EQ(r.log[0].value, static_cast<double>(kDeviceErrorOverheat | kDeviceErrorInjected));
  EXPECT_EQ(r.log[0].tick, 10);
  EXPECT_DOUBLE_EQ(r.log[0].time_s, 0.010);
  ExpectFaultHoldAndRamp(&d, request, kSafetyDeviceError);
}

TEST(Safety, ClientFailureZeroesForceAndClientWarningKeepsIt) {
  Driver d{NoRamp()};
  const Eigen::Vector3d request(1.0, 0, 0);
  ServoClientOutput warn;
  warn.flags = 0x4;
  EXPECT_EQ(d.Step(request, CentredSample(0), warn), request);
  EXPECT_TRUE(d.g.tick_events() & kSafetyClientWarning);
  ServoClientOutput failed;
  failed.ok = false;
  EXPECT_EQ(d.Step(request, CentredSample(0), failed), Eigen::Vector3d::Zero());
  ExpectFaultHoldAndRamp(&d, request, kSafetyClientFailed);
}

// deadline_cost_fraction 0.9 of 1 ms: 0.95 ms is a miss (zero on this very write), 0.85 ms is not.
TEST(Safety, TickCostOverDeadlineIsADeadlineMiss) {
  Driver d{NoRamp()};
  const Eigen::Vector3d request(1.0, 0, 0);
  EXPECT_EQ(d.Step(request, CentredSample(0), {}, 0.85e-3), request);
  EXPECT_FALSE(d.g.tick_events() & kSafetyDeadlineMiss);
  EXPECT_EQ(d.Step(request, CentredSample(0), {}, 0.95e-3), Eigen::Vector3d::Zero());
  EXPECT_EQ(d.g.report().log[0].kind, kSafetyDeadlineMiss);
  EXPECT_DOUBLE_EQ(d.g.report().log[0].value, 0.95e-3);
  ExpectFaultHoldAndRamp(&d, request, kSafetyDeadlineMiss);
}

TEST(Safety, ReportedDeadlineMissZeroesThisTick) {
  Driver d{NoRamp()};
  const Eigen::Vector3d request(1.0, 0, 0);
  d.Step(request);
  d.g.CheckInput(CentredSample(0.001));
  d.g.ReportDeadlineMiss(2.5e-3);
  ++d.tick;
  ServoClientOutput out;
  out.force_n = request;
  Eigen::Vector3d f, t;
  d.g.Filter(out, SafetyGovernor::kCostNotChecked, 1.0, &f, &t);
  EXPECT_EQ(f, Eigen::Vector3d::Zero());
  ExpectFaultHoldAndRamp(&d, request, kSafetyDeadlineMiss);
}

TEST(Safety, FaultDuringHoldRestartsTheHold) {
  Driver d{NoRamp()};
  const Eigen::Vector3d request(1.0, 0, 0);
  d.Step(request);
  d.Step(Eigen::Vector3d(kNan, 0, 0));  // fault at tick 1
  for (int k = 0; k < 49; ++k) EXPECT_EQ(d.Step(request), Eigen::Vector3d::Zero());
  d.Step(Eigen::Vector3d(kNan, 0, 0));  // fault again at tick 51
  ExpectFaultHoldAndRamp(&d, request, kSafetyNonFiniteOutput);
  EXPECT_EQ(d.g.report().EpisodesOf(kSafetyNonFiniteOutput), 2);
}

TEST(Safety, WorkspaceExitIsCountedAndIsAFaultOnlyWhenAsked) {
  const Eigen::Vector3d request(1.0, 0, 0);
  DeviceSample out_of_box = CentredSample(0);
  out_of_box.pose.position_m = Eigen::Vector3d(0.080 + 0.005 + 0.003, 0.0, 0.0);  // 3 mm past the margin
  Driver counted{NoRamp()};
  EXPECT_EQ(counted.Step(request, out_of_box), request);
  EXPECT_TRUE(counted.g.tick_events() & kSafetyWorkspaceExit);
  EXPECT_NEAR(counted.g.report().log[0].value, 0.003, 1e-15);
  SafetyDef strict = NoRamp();
  strict.workspace_exit_is_fault = true;
  Driver fault{strict};
  EXPECT_EQ(fault.Step(request, out_of_box), Eigen::Vector3d::Zero());
  // Inside the margin: nothing.
  DeviceSample inside = CentredSample(0);
  inside.pose.position_m = Eigen::Vector3d(0.084, 0.0, 0.0);
  Driver quiet{NoRamp()};
  quiet.Step(request, inside);
  EXPECT_EQ(quiet.g.report().TicksOf(kSafetyWorkspaceExit), 0);
}

TEST(Safety, TorqueIsZeroOn3DofAndClampedOn6Dof) {
  Driver three{NoRamp()};
  ServoClientOutput out;
  out.torque_nm = Eigen::Vector3d(0.1, 0, 0);
  three.Step(Eigen::Vector3d(1, 0, 0), CentredSample(0), out);
  EXPECT_EQ(three.torque, Eigen::Vector3d::Zero());
  DeviceLimits six = PhantomDesktopLimits();
  six.torque_output = true;
  six.peak_torque_n_m = 0.05;
  Driver d{NoRamp(), six};
  d.Step(Eigen::Vector3d(1, 0, 0), CentredSample(0), out);
  EXPECT_NEAR(d.torque.norm(), 0.05, 1e-16);
  EXPECT_TRUE(d.g.tick_events() & kSafetyTorqueClamped);
  out.torque_nm.y() = kNan;
  EXPECT_EQ(d.Step(Eigen::Vector3d(1, 0, 0), CentredSample(0), out), Eigen::Vector3d::Zero());
  EXPECT_EQ(d.torque, Eigen::Vector3d::Zero());
  EXPECT_TRUE(d.g.tick_events() & kSafetyNonFiniteOutput);
}

// Per kind: ticks raised, episodes (rising edges), first/last times; the log keeps the first 64
// episodes and counts the rest.
TEST(Safety, EventsAreCountedTimestampedAndLogged) {
  Driver d{NoRamp()};
  const Eigen::Vector3d big(10.0, 0, 0), small(0.5, 0, 0);
  d.Step(small);                                 // tick 0
  for (int k = 0; k < 3; ++k) d.Step(big);       // ticks 1-3: one episode, three ticks
  d.Step(small);                                 // tick 4
  d.Step(big);                                   // tick 5: second episode
  const SafetyReport& r = d.g.report();
  const int i = SafetyEventIndex(kSafetyPeakClamped);
  EXPECT_EQ(r.TicksOf(kSafetyPeakClamped), 4);
  EXPECT_EQ(r.EpisodesOf(kSafetyPeakClamped), 2);
  EXPECT_DOUBLE_EQ(r.first_time_s[i], 0.001);
  EXPECT_DOUBLE_EQ(r.last_time_s[i], 0.005);
  ASSERT_EQ(r.log_size, 2);
  EXPECT_EQ(r.log[1].tick, 5);
  EXPECT_TRUE(std::isnan(r.first_time_s[SafetyEventIndex(kSafetyDeviceError)]));
  // 70 more episodes: 64 logged in all, the rest counted.
  for (int k = 0; k < 70; ++k) {
    d.Step(small);
    d.Step(big);
  }
  EXPECT_EQ(r.EpisodesOf(kSafetyPeakClamped), 72);
  EXPECT_EQ(r.log_size, kSafetyLogCapacity);
  EXPECT_EQ(r.log_overflow, 72 - kSafetyLogCapacity);
  EXPECT_EQ(r.ticks, 6 + 140);
}

TEST(Safety, SetupEventsAreLoggedAtTickMinusOne) {
  Driver d{SafetyDef()};
  d.g.RecordSetupEvent(kSafetyStiffnessLimited, 5000.0);
  d.g.RecordSetupEvent(kSafetyDampingLimited, 2.0);
  const SafetyReport& r = d.g.report();
  ASSERT_EQ(r.log_size, 2);
  EXPECT_EQ(r.log[0].tick, -1);
  EXPECT_EQ(r.log[0].kind, kSafetyStiffnessLimited);
  EXPECT_EQ(r.log[0].value, 5000.0);
  EXPECT_EQ(r.EpisodesOf(kSafetyDampingLimited), 1);
  // They do not leak into the first tick's bits.
  d.Step(Eigen::Vector3d(1, 0, 0));
  EXPECT_FALSE(d.g.tick_events() & (kSafetyStiffnessLimited | kSafetyDampingLimited));
}

// Hand values for the PHANToM Desktop (K_max 1480 N/m at 1 kHz): b = K_max T / 2 = 0.74 N s/m.
TEST(Safety, PassivityLimitsMatchHandValues) {
  const DeviceLimits l = PhantomDesktopLimits();
  constexpr double kTol = 1e-12;  // a few roundings of numbers of order 1e3
  EXPECT_NEAR(MaxPassiveStiffness(l, 1000, 0.0), 1480.0, kTol);
  EXPECT_NEAR(MaxPassiveStiffness(l, 1000, 0.2), 2 * (0.74 - 0.2) * 1000, 1e-9);  // 1080
  EXPECT_NEAR(MaxPassiveStiffness(l, 1000, -0.2), 1080.0, 1e-9);                  // |B|
  EXPECT_NEAR(MaxPassiveStiffness(l, 500, 0.0), 740.0, kTol);                     // halves with the rate
  EXPECT_NEAR(MaxPassiveStiffness(l, 2000, 0.0), 1480.0, kTol);                   // capped at K_max (raw 2960)
  EXPECT_NEAR(MaxPassiveStiffness(l, 2000, 0.5), 960.0, 1e-9);                    // 2 (0.74 - 0.5) 2000
  EXPECT_EQ(MaxPassiveStiffness(l, 1000, 1.0), 0.0);                              // B > b: nothing passive
  EXPECT_NEAR(MaxPassiveDamping(l, 1000, 1000.0), 0.24, kTol);                    // 0.74 - 1000 / 2000
  EXPECT_NEAR(MaxPassiveDamping(l, 2000, 1000.0), 0.49, kTol);                    // 0.74 - 1000 / 4000
  EXPECT_EQ(MaxPassiveDamping(l, 1000, 2000.0), 0.0);
  DeviceLimits capped = l;
  capped.max_damping_n_s_per_m = 0.3;
  EXPECT_EQ(MaxPassiveDamping(capped, 2000, 1000.0), 0.3);
  // The returned pair sits on the Colgate-Schenkel boundary b = K T / 2 + |B| (uncapped case).
  const double k = MaxPassiveStiffness(l, 1000, 0.3);
  EXPECT_NEAR(k / 2000.0 + 0.3, 0.74, kTol);
  EXPECT_NEAR(MaxPassiveDamping(l, 1000, k), 0.3, kTol);
}

TEST(Safety, LimitToPassiveReportsWhatWasLimited) {
  const DeviceLimits l = PhantomDesktopLimits();
  PassiveMaterial m = LimitToPassive(l, 1000, 1000.0, 0.1);
  EXPECT_EQ(m.stiffness_n_per_m, 1000.0);
  EXPECT_EQ(m.damping_n_s_per_m, 0.1);
  EXPECT_EQ(m.events, kSafetyEventNone);
  m = LimitToPassive(l, 1000, 1000.0, 0.5);
  EXPECT_EQ(m.stiffness_n_per_m, 1000.0);
  EXPECT_NEAR(m.damping_n_s_per_m, 0.24, 1e-12);
  EXPECT_EQ(m.events, kSafetyDampingLimited);
  m = LimitToPassive(l, 1000, 2000.0, 0.5);
  EXPECT_NEAR(m.stiffness_n_per_m, 1480.0, 1e-12);
  EXPECT_EQ(m.damping_n_s_per_m, 0.0);
  EXPECT_EQ(m.events, kSafetyStiffnessLimited | kSafetyDampingLimited);
  m = LimitToPassive(l, 1000, kNan, -1.0);
  EXPECT_EQ(m.stiffness_n_per_m, 0.0);
  EXPECT_EQ(m.damping_n_s_per_m, 0.0);
  EXPECT_EQ(m.events, kSafetyStiffnessLimited | kSafetyDampingLimited);
}

TEST(Safety, TickAllocatesNothing) {
  Driver d{SafetyDef()};
  DeviceSample bad = CentredSample(0);
  bad.error = kDeviceErrorCommunication;
  const long n = test::CountAllocations([&] {
    for (int k = 0; k < 2000; ++k) d.Step(Eigen::Vector3d(9.0, 0, 0), k % 300 == 0 ? bad : CentredSample(0));
  });
  EXPECT_EQ(n, 0);
}

}  // namespace
}  // namespace pliant::haptics
