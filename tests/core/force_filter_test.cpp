// Handle-force filters against their closed forms: the seed's linear interpolation reaches a held
// step in exactly N ticks (and lags a per-tick ramp by N - 1 ticks), the slew-rate limit changes by
// exactly its limit and follows a slow ramp without delay, the critically damped filter's step
// response is 1 - (1 + w t) e^{-w t} at the ticks and its ramp delay the discrete closed form; then
// lag against jump for several settings (the table quoted in docs/ACCURACY.md), fail-safe on bad
// targets, determinism and zero allocations.

#include "pliant/core/force_filter.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "allocation_count.h"
#include "test_tolerance.h"

namespace pliant::core {
namespace {

using test::RelNear;

constexpr double kPi = 3.14159265358979323846;
// The filters are a few flops per tick; after k ticks round-off is about k eps. 1e-12 covers
// thousands of ticks.
constexpr double kRoundOff = 1e-12;

ForceFilter Make(const ForceFilterDef& def) {
  ForceFilter f;
  const Status st = ForceFilter::Create(def, &f);
  EXPECT_TRUE(st.ok()) << st.message();
  return f;
}

ForceFilterDef Linear(int n) {
  ForceFilterDef d;
  d.kind = ForceFilterKind::kLinearInterpolation;
  d.interpolation_ticks = n;
  return d;
}
ForceFilterDef Slew(double limit) {
  ForceFilterDef d;
  d.kind = ForceFilterKind::kSlewRate;
  d.max_change_per_tick = limit;
  return d;
}
ForceFilterDef Damped(double hz) {
  ForceFilterDef d;
  d.kind = ForceFilterKind::kCriticallyDamped;
  d.natural_frequency_rad_per_s = 2 * kPi * hz;
  return d;
}

TEST(ForceFilter, LinearInterpolationReachesHeldStepInExactlyNTicks) {
  const Eigen::Vector3d step(1.0, 2.0, -3.0);
  for (int n : {1, 2, 5, 10, 20}) {
    SCOPED_TRACE(n);
    ForceFilter f = Make(Linear(n));
    for (int k = 1; k <= n + 5; ++k) {
      const Eigen::Vector3d y = f.Update(step);
      if (k < n) {
        EXPECT_TRUE(test::VecNear(y, (static_cast<double>(k) / n) * step, kRoundOff, step.norm()));
        EXPECT_NE(y, step);
      } else {
        EXPECT_EQ(y, step) << "tick " << k;  // exactly, from tick N on
      }
    }
    const ForceFilterResponse r = MeasureForceFilter(Linear(n), 1.0, 1e-3, 2000);
    EXPECT_TRUE(RelNear(r.step_max_change, 1.0 / n, kRoundOff));
    EXPECT_EQ(r.step_overshoot, 0.0);
  }
}

TEST(ForceFilter, LinearInterpolationFedEveryTickLagsRampByNMinusOneTicks) {
  // A new target every tick restarts the ramp from the output: y_k = y_{k-1} + (u_k - y_{k-1})/N,
  // an exponential average whose steady ramp error is (1 - 1/N) / (1/N) = N - 1 ticks. After 2000
  // ticks the transient (1 - 1/N)^2000 is below 1e-40 for N <= 20.
  for (int n : {1, 2, 5, 10, 20}) {
    const ForceFilterResponse r = MeasureForceFilter(Linear(n), 1.0, 1e-3, 2000);
    EXPECT_TRUE(RelNear(r.ramp_delay_ticks, n - 1.0, 1e-9, 1.0)) << n;
  }
}

TEST(ForceFilter, SlewRateChangesByItsLimitAndFollowsSlowRampWithoutDelay) {
  const double limit = 0.01;
  ForceFilter f = Make(Slew(limit));
  const Eigen::Vector3d step(0.6, 0.0, -0.8);  // |step| = 1: 100 ticks at the limit
  Eigen::Vector3d previous = Eigen::Vector3d::Zero();
  for (int k = 1; k <= 100; ++k) {
    const Eigen::Vector3d y = f.Update(step);
    EXPECT_TRUE(RelNear((y - previous).norm(), limit, kRoundOff)) << k;
    EXPECT_TRUE(test::VecNear(y, (limit * k) * step, kRoundOff, 1.0)) << k;  // direction kept
    previous = y;
  }
  EXPECT_EQ(f.Update(step), step);
  // A ramp slower than the limit is followed exactly; a faster one falls behind linearly.
  EXPECT_EQ(MeasureForceFilter(Slew(limit), 1.0, 0.5 * limit, 2000).ramp_delay_ticks, 0.0);
  const ForceFilterResponse fast = MeasureForceFilter(Slew(limit), 1.0, 2.0 * limit, 1000);
  EXPECT_TRUE(RelNear(fast.ramp_delay_ticks, 1000 * 0.5, kRoundOff));
}

TEST(ForceFilter, CriticallyDampedStepResponseMatchesClosedForm) {
  for (double hz : {5.0, 30.0, 100.0}) {
    SCOPED_TRACE(hz);
    const ForceFilterDef def = Damped(hz);
    const double a = def.natural_frequency_rad_per_s * def.dt_s;
    ForceFilter f = Make(def);
    double previous = 0.0, largest_change = 0.0, expected_largest = 0.0;
    for (int k = 1; k <= 2000; ++k) {
      const double y = f.Update(Eigen::Vector3d(1.0, 0.0, 0.0)).x();
      const double exact = 1.0 - (1.0 + a * k) * std::exp(-a * k);
      const double exact_prev = 1.0 - (1.0 + a * (k - 1)) * std::exp(-a * (k - 1));
      EXPECT_TRUE(RelNear(y, exact, kRoundOff, 1.0)) << k;
      EXPECT_LE(y, 1.0);  // damping ratio 1: no overshoot
      largest_change = std::max(largest_change, y - previous);
      expected_largest = std::max(expected_largest, exact - exact_prev);
      previous = y;
    }
    EXPECT_TRUE(RelNear(largest_change, expected_largest, 1e-10));
    // A tick's change is the slope's integral over it, so at most the peak slope w / e times dt.
    EXPECT_LE(largest_change, a / std::exp(1.0));
    // The first tick's change is second order in a (zero initial slope): 1 - (1 + a) e^{-a}.
    const ForceFilterResponse r = MeasureForceFilter(def, 1.0, 1e-3, 4000);
    EXPECT_EQ(r.step_overshoot, 0.0);
  }
}

TEST(ForceFilter, CriticallyDampedRampDelayMatchesDiscreteClosedForm) {
  for (double hz : {5.0, 10.0, 30.0, 100.0}) {
    SCOPED_TRACE(hz);
    const ForceFilterDef def = Damped(hz);
    const double a = def.natural_frequency_rad_per_s * def.dt_s;
    const double delay = CriticallyDampedRampDelayTicks(a);
    // Series: q/(1-q) = 1/a - 1/2 + a/12 - a^3/720, a q/(1-q)^2 = 1/a - a/12 + a^3/240, so the
    // delay is 2/a - 1/2 + a^3/360 + O(a^5): the continuous 2/(w dt) less half a tick (the hold).
    EXPECT_NEAR(delay, 2.0 / a - 0.5, a * a * a / 300.0);
    // 20 000 ticks: the transient (1 + a k) e^{-a k} is below 1e-100 at 5 Hz.
    const ForceFilterResponse r = MeasureForceFilter(def, 1.0, 1e-3, 20000);
    EXPECT_TRUE(RelNear(r.ramp_delay_ticks, delay, 1e-9)) << r.ramp_delay_ticks;
  }
}

TEST(ForceFilter, AtEqualRampDelayCriticallyDampedJumpsLessThanLinearInterpolation) {
  // The design note's claim, as numbers: for ramp delays of 5, 10 and 20 ticks the critically
  // damped filter's largest change after a step is below 0.8 of the linear interpolator's
  // (about 0.74 (D + 1) / (D + 1/2) from the closed forms).
  for (int d : {5, 10, 20}) {
    const ForceFilterResponse lin = MeasureForceFilter(Linear(d + 1), 1.0, 1e-3, 4000);
    // Solve 2/a - 1/2 + a^3/360 = d by two Newton steps from a = 2 / (d + 1/2).
    double a = 2.0 / (d + 0.5);
    for (int it = 0; it < 3; ++it) {
      const double g = CriticallyDampedRampDelayTicks(a) - d;
      const double h = 1e-7;
      a -= g / ((CriticallyDampedRampDelayTicks(a + h) - CriticallyDampedRampDelayTicks(a - h)) /
                (2 * h));
    }
    ForceFilterDef def;
    def.kind = ForceFilterKind::kCriticallyDamped;
    def.natural_frequency_rad_per_s = a / def.dt_s;
    const ForceFilterResponse crit = MeasureForceFilter(def, 1.0, 1e-3, 20000);
    EXPECT_TRUE(RelNear(lin.ramp_delay_ticks, d, 1e-9));
    EXPECT_TRUE(RelNear(crit.ramp_delay_ticks, d, 1e-6));
    EXPECT_LT(crit.step_max_change, 0.8 * lin.step_max_change) << d;
  }
}

TEST(ForceFilter, LagAgainstJumpTable) {
  // Step of 1 N from rest; ramp of 1 N/s (1e-3 N per tick at 1 kHz). Invariants checked for every
  // row: no filter changes by more than the step, none overshoots, delay >= 0.
  struct Row {
    const char* name;
    ForceFilterDef def;
  };
  ForceFilterDef none;
  none.kind = ForceFilterKind::kNone;
  const Row rows[] = {
      {"none", none},           {"linear N=5", Linear(5)},     {"linear N=10", Linear(10)},
      {"linear N=20", Linear(20)}, {"linear N=50", Linear(50)}, {"slew 0.005 N/tick", Slew(0.005)},
      {"slew 0.01 N/tick", Slew(0.01)}, {"slew 0.05 N/tick", Slew(0.05)},
      {"crit 10 Hz", Damped(10)}, {"crit 30 Hz", Damped(30)},   {"crit 100 Hz", Damped(100)},
  };
  if (test::PrintTables()) {
    std::printf("| filter | ramp delay (ticks) | max change per tick after 1 N step (N) | "
                "settle to 1 %% (ticks) |\n|---|---|---|---|\n");
  }
  for (const Row& row : rows) {
    const ForceFilterResponse r = MeasureForceFilter(row.def, 1.0, 1e-3, 20000);
    EXPECT_LE(r.step_max_change, 1.0 + kRoundOff) << row.name;
    EXPECT_LE(r.step_overshoot, kRoundOff) << row.name;
    EXPECT_GE(r.ramp_delay_ticks, -kRoundOff) << row.name;
    if (test::PrintTables()) {
      std::printf("| %s | %.3f | %.4f | %d |\n", row.name, r.ramp_delay_ticks, r.step_max_change,
                  r.step_settle_ticks);
    }
  }
}

TEST(ForceFilter, BadTargetZeroesOutputAtOnceAndIsCounted) {
  for (const ForceFilterDef& def : {Linear(10), Slew(0.01), Damped(30)}) {
    ForceFilter f = Make(def);
    for (int k = 0; k < 50; ++k) f.Update(Eigen::Vector3d(1, 1, 1));
    const Eigen::Vector3d y = f.Update(Eigen::Vector3d(std::nan(""), 0, 0));
    EXPECT_EQ(y, Eigen::Vector3d::Zero());
    EXPECT_EQ(f.rejected_targets(), 1);
    // It restarts from rest at zero.
    const Eigen::Vector3d next = f.Update(Eigen::Vector3d::Zero());
    EXPECT_EQ(next, Eigen::Vector3d::Zero());
  }
}

TEST(ForceFilter, InvalidDefinitionRejectedNamingTheField) {
  ForceFilter f;
  ForceFilterDef d = Linear(0);
  Status st = ForceFilter::Create(d, &f);
  EXPECT_NE(st.message().find("interpolation_ticks"), std::string::npos) << st.message();
  st = ForceFilter::Create(Slew(-1.0), &f);
  EXPECT_NE(st.message().find("max_change_per_tick"), std::string::npos) << st.message();
  st = ForceFilter::Create(Damped(0.0), &f);
  EXPECT_NE(st.message().find("natural_frequency_rad_per_s"), std::string::npos) << st.message();
  d = Damped(30);
  d.dt_s = 0.0;
  st = ForceFilter::Create(d, &f);
  EXPECT_NE(st.message().find("dt_s"), std::string::npos) << st.message();
}

TEST(ForceFilter, UpdateAllocatesNothingAndRepeatsBitIdentically) {
  for (const ForceFilterDef& def : {Linear(10), Slew(0.01), Damped(30)}) {
    ForceFilter a = Make(def), b = Make(def);
    double trace_a[300], trace_b[300];
    const long n = pliant::test::CountAllocations([&] {
      for (int k = 0; k < 300; ++k) {
        const Eigen::Vector3d u(std::sin(0.05 * k), (k / 40) % 2, 0.1 * k);
        trace_a[k] = a.Update(u).sum();
        trace_b[k] = b.Update(u).sum();
      }
    });
    EXPECT_EQ(n, 0);
    for (int k = 0; k < 300; ++k) EXPECT_EQ(trace_a[k], trace_b[k]);
  }
}

}  // namespace
}  // namespace pliant::core
