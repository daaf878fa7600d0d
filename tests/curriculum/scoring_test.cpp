// Scoring: each component against a closed form on synthetic sample streams (a force ramp and
// sine for the band, a pulse train for overshoots, sphere visits for coverage, contact episodes for
// forbidden zones, completion times for the time credit, a minimum-jerk movement for the log
// dimensionless jerk, probing and canal geometry), determinism, events, the period histogram, the
// quality stamp and the JSON. Scenarios are built by hand: the scorer needs the spec, the object
// poses and the labels, not the meshes.

#include "pliant/curriculum/scoring.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <nlohmann/json.hpp>

#include "allocation_count.h"

namespace pliant::curriculum {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kRate = 1000.0;
constexpr double kDt = 1.0 / kRate;

// One object "crown" placed by a non-trivial pose (90 degrees about z, then shifted), with four
// labelled triangles: 0, 1 "outer", 2 "wall", 3 "floor".
LoadedScenario MakeScenario(ExerciseType type) {
  LoadedScenario s;
  s.spec.source = "test.json";
  s.spec.type = type;
  s.spec.scene.servo_rate_hz = kRate;
  haptics::SceneObjectSpec crown;
  crown.name = "crown";
  crown.pose.rotation = Eigen::AngleAxisd(kPi / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  crown.pose.position_m = Eigen::Vector3d(0.01, -0.02, 0.003);
  s.spec.scene.objects = {crown};
  s.triangle_region = {{0, 0, 1, 2}};
  s.region_names = {{"outer", "wall", "floor"}};
  return s;
}

// World point of a point given in the crown's frame.
Eigen::Vector3d World(const LoadedScenario& s, const Eigen::Vector3d& local) {
  const core::Pose& p = s.spec.scene.objects[0].pose;
  return p.rotation * local + p.position_m;
}

haptics::ServoSample Sample(std::int64_t tick, double force_n,
                            const Eigen::Vector3d& tip = Eigen::Vector3d::Zero()) {
  haptics::ServoSample s;
  s.tick = tick;
  s.time_s = static_cast<double>(tick) * kDt;
  s.force_n = Eigen::Vector3d(force_n, 0.0, 0.0);
  s.tip_position_m = tip;
  return s;
}

std::unique_ptr<Scorer> MakeScorer(const LoadedScenario& s) {
  std::unique_ptr<Scorer> scorer;
  const core::Status st = Scorer::Create(s, &scorer);
  EXPECT_TRUE(st.ok()) << st.message();
  return scorer;
}

ZoneSpec Sphere(const std::string& name, const Eigen::Vector3d& c, double r) {
  ZoneSpec z;
  z.name = name;
  z.shape = ZoneShape::kSphere;
  z.probe = ZoneProbe::kTip;
  z.object = "crown";
  z.center_m = c;
  z.radius_m = r;
  return z;
}

// ---- Force band ---------------------------------------------------------------------------------

TEST(ScoringTest, BandTimeFractionOfARampMatchesClosedForm) {
  LoadedScenario s = MakeScenario(ExerciseType::kExploration);
  s.spec.targets = {Sphere("far", Eigen::Vector3d(1, 1, 1), 1e-3)};
  s.spec.force.band_min_n = 0.2;
  s.spec.force.band_max_n = 0.5;
  s.spec.force.limit_n = 2.0;
  s.spec.force.contact_threshold_n = 0.1;
  auto scorer = MakeScorer(s);
  // F = t (N/s) for t in [0, 1): in contact for t >= 0.1, in band for 0.2 <= t <= 0.5.
  const int n = 1000;
  for (int k = 0; k < n; ++k) scorer->Add(Sample(k, k * kDt));
  const ScoreBreakdown b = scorer->Score();
  // Closed form (0.5 - 0.2) / (1 - 0.1) = 1/3; sampling decides each band edge to within one
  // tick, so the fraction is within 2 ticks / 900 ticks in contact.
  EXPECT_NEAR(b.force_band, 1.0 / 3.0, 2.0 / 900.0);
  EXPECT_NEAR(b.time_in_band_s, 0.3, 2 * kDt);
  EXPECT_NEAR(b.time_in_contact_s, 0.9, 2 * kDt);
}

TEST(ScoringTest, BandTimeFractionOfASineMatchesClosedForm) {
  LoadedScenario s = MakeScenario(ExerciseType::kExploration);
  s.spec.targets = {Sphere("far", Eigen::Vector3d(1, 1, 1), 1e-3)};
  s.spec.force.band_min_n = 0.75;
  s.spec.force.band_max_n = 1.0;
  s.spec.force.limit_n = 1.5;
  s.spec.force.contact_threshold_n = 0.0;
  auto scorer = MakeScorer(s);
  // F = 0.5 + 0.5 sin(2 pi t) over 4 periods; F >= 0.75 <=> sin >= 1/2: a third of each period.
  const int n = 4000;
  for (int k = 0; k < n; ++k) scorer->Add(Sample(k, 0.5 + 0.5 * std::sin(2 * kPi * k * kDt)));
  const ScoreBreakdown b = scorer->Score();
  // Two band edges per period, each decided to within one tick: 8 ticks of 4000.
  EXPECT_NEAR(b.force_band, 1.0 / 3.0, 8.0 / n);
  EXPECT_NEAR(b.time_in_band_s, 4.0 / 3.0, 8 * kDt);
}

TEST(ScoringTest, NeverInContactGetsBandCreditOnlyWithNothingToTouch) {
  LoadedScenario tip = MakeScenario(ExerciseType::kNavigation);
  tip.spec.targets = {Sphere("far", Eigen::Vector3d(1, 1, 1), 1e-3)};  // a tip target
  LoadedScenario touch = MakeScenario(ExerciseType::kNavigation);
  touch.spec.targets = {Sphere("far", Eigen::Vector3d(1, 1, 1), 1e-3)};
  touch.spec.targets[0].probe = ZoneProbe::kContact;  // a contact target: something to touch
  auto a = MakeScorer(tip);
  auto b = MakeScorer(touch);
  for (int k = 0; k < 100; ++k) {
    a->Add(Sample(k, 0.0));
    b->Add(Sample(k, 0.0));
  }
  EXPECT_EQ(a->Score().force_band, 1.0);
  EXPECT_EQ(b->Score().force_band, 0.0);
}

// ---- Overshoot ----------------------------------------------------------------------------------

TEST(ScoringTest, OvershootCountAndPeakOfAPulseTrain) {
  LoadedScenario s = MakeScenario(ExerciseType::kExploration);
  s.spec.targets = {Sphere("far", Eigen::Vector3d(1, 1, 1), 1e-3)};
  s.spec.force.limit_n = 1.5;
  auto scorer = MakeScorer(s);
  // Five 100-tick pulses over the limit on a 1 N background, 200 ticks apart.
  const double heights[] = {1.6, 1.8, 2.0, 1.7, 1.9};
  std::int64_t tick = 0;
  for (double h : heights) {
    for (int k = 0; k < 200; ++k) scorer->Add(Sample(tick++, 1.0));
    for (int k = 0; k < 100; ++k) scorer->Add(Sample(tick++, h));
  }
  for (int k = 0; k < 200; ++k) scorer->Add(Sample(tick++, 1.0));
  const ScoreBreakdown b = scorer->Score();
  EXPECT_EQ(b.overshoot_count, 5);
  EXPECT_EQ(b.peak_force_n, 2.0);
  // 1 / (1 + 5) x (1 - (2.0 - 1.5) / 1.5) = 1/9, up to rounding of the arithmetic.
  EXPECT_NEAR(b.overshoot, 1.0 / 9.0, 1e-15);
  int i = 0;
  for (const ScoreEvent& e : scorer->events()) {
    if (e.kind != EventKind::kForceViolation) continue;
    ASSERT_LT(i, 5);
    EXPECT_EQ(e.value, heights[i]);
    EXPECT_NEAR(e.time_s, (200.0 + 300.0 * i) * kDt, 1e-12);
    EXPECT_NEAR(e.duration_s, 100 * kDt, 1e-12);  // 100 ticks: times are exact to rounding
    ++i;
  }
  EXPECT_EQ(i, 5);
}

// ---- Coverage ----------------------------------------------------------------------------------

TEST(ScoringTest, CoverageCountsTheSpheresTheTipVisitedLongEnough) {
  LoadedScenario s = MakeScenario(ExerciseType::kExploration);
  for (int i = 0; i < 5; ++i) {
    s.spec.targets.push_back(
        Sphere("s" + std::to_string(i), Eigen::Vector3d(0.002 * i, 0.001, 0.0), 0.5e-3));
    s.spec.targets.back().dwell_s = 0.05;
  }
  auto scorer = MakeScorer(s);
  std::int64_t tick = 0;
  const Eigen::Vector3d away = World(s, Eigen::Vector3d(0, 0, 0.01));
  auto stay = [&](const Eigen::Vector3d& local_tip, int ticks) {
    for (int k = 0; k < ticks; ++k) scorer->Add(Sample(tick++, 0.0, World(s, local_tip)));
  };
  // 100 ms at spheres 0, 2 and 4 (in the crown's frame: the pose applies), 30 ms at sphere 1
  // (under the 50 ms dwell), sphere 3 never.
  stay(Eigen::Vector3d(0.000, 0.001, 0.0), 100);
  for (int k = 0; k < 10; ++k) scorer->Add(Sample(tick++, 0.0, away));
  stay(Eigen::Vector3d(0.002, 0.0012, 0.0), 30);
  for (int k = 0; k < 10; ++k) scorer->Add(Sample(tick++, 0.0, away));
  stay(Eigen::Vector3d(0.004, 0.001, 0.0002), 100);
  for (int k = 0; k < 10; ++k) scorer->Add(Sample(tick++, 0.0, away));
  stay(Eigen::Vector3d(0.008, 0.001, 0.0), 100);
  const ScoreBreakdown b = scorer->Score();
  EXPECT_EQ(b.targets_total, 5);
  EXPECT_EQ(b.targets_reached, 3);
  EXPECT_EQ(b.coverage, 3.0 / 5.0);
  EXPECT_EQ(b.targets_missed, (std::vector<std::string>{"s1", "s3"}));
  EXPECT_FALSE(b.completed);
  EXPECT_FALSE(scorer->done());
  // Reached after the dwell: the first sphere at tick 50 (50 ms after its first tick).
  ASSERT_FALSE(scorer->events().empty());
  EXPECT_EQ(scorer->events()[0].kind, EventKind::kTargetReached);
  EXPECT_EQ(scorer->events()[0].detail, "s0");
  EXPECT_NEAR(scorer->events()[0].time_s, 0.050, 1e-12);
}

TEST(ScoringTest, SurfaceZoneCountsContactsOnItsRegionInsideItsClip) {
  LoadedScenario s = MakeScenario(ExerciseType::kExploration);
  ZoneSpec floor;
  floor.name = "floor";
  floor.shape = ZoneShape::kSurface;
  floor.object = "crown";
  floor.region = "floor";
  floor.dwell_s = 0.0;
  floor.has_clip = true;
  floor.clip_min_m = Eigen::Vector3d(-1e-3, -1e-3, -1e-3);
  floor.clip_max_m = Eigen::Vector3d(1e-3, 1e-3, 1e-3);
  s.spec.targets = {floor};
  auto scorer = MakeScorer(s);
  auto with_contact = [&](std::int64_t tick, int triangle, const Eigen::Vector3d& local,
                          float force) {
    haptics::ServoSample x = Sample(tick, force);
    x.contacts = 1;
    x.contact[0].object = 0;
    x.contact[0].triangle = triangle;
    x.contact[0].normal_force_n = force;
    x.contact[0].point_m = World(s, local).cast<float>();
    return x;
  };
  // A wall triangle, a floor triangle outside the clip, a floor contact under min_force: none.
  scorer->Add(with_contact(0, 2, Eigen::Vector3d::Zero(), 0.1f));
  scorer->Add(with_contact(1, 3, Eigen::Vector3d(0, 0.002, 0), 0.1f));
  scorer->Add(with_contact(2, 3, Eigen::Vector3d::Zero(), 0.01f));
  EXPECT_EQ(scorer->Score().targets_reached, 0);
  // A floor triangle inside the clip: reached (dwell 0).
  scorer->Add(with_contact(3, 3, Eigen::Vector3d(0.0005, 0, 0), 0.1f));
  const ScoreBreakdown b = scorer->Score();
  EXPECT_EQ(b.targets_reached, 1);
  EXPECT_TRUE(b.completed);
  EXPECT_NEAR(b.completion_time_s, 3 * kDt, 1e-15);
  EXPECT_TRUE(scorer->done());
}

// ---- Forbidden ---------------------------------------------------------------------------------

TEST(ScoringTest, ForbiddenEpisodesAreCountedByRisingEdges) {
  LoadedScenario s = MakeScenario(ExerciseType::kExploration);
  s.spec.targets = {Sphere("far", Eigen::Vector3d(1, 1, 1), 1e-3)};
  ZoneSpec box;
  box.name = "pulp";
  box.shape = ZoneShape::kBox;
  box.object = "crown";
  box.min_m = Eigen::Vector3d(0, 0, 0);
  box.max_m = Eigen::Vector3d(1e-3, 1e-3, 1e-3);
  s.spec.forbidden = {box};
  auto scorer = MakeScorer(s);
  std::int64_t tick = 0;
  auto contact_at = [&](const Eigen::Vector3d& local) {
    haptics::ServoSample x = Sample(tick++, 0.2);
    x.contacts = 1;
    x.contact[0].object = 0;
    x.contact[0].normal_force_n = 0.2f;
    x.contact[0].point_m = World(s, local).cast<float>();
    scorer->Add(x);
  };
  // Three episodes inside (20, 5 and 1 ticks), separated by 100 ms of contacts outside (more than
  // the 50 ms that merges episodes).
  for (int episode_ticks : {20, 5, 1}) {
    for (int k = 0; k < episode_ticks; ++k) contact_at(Eigen::Vector3d(5e-4, 5e-4, 5e-4));
    for (int k = 0; k < 100; ++k) contact_at(Eigen::Vector3d(5e-4, 5e-4, 2e-3));
  }
  const ScoreBreakdown b = scorer->Score();
  EXPECT_EQ(b.forbidden_contacts, 3);
  EXPECT_EQ(b.forbidden, 1.0 / 4.0);
  std::vector<double> durations;
  for (const ScoreEvent& e : scorer->events()) {
    if (e.kind == EventKind::kForbiddenContact) {
      EXPECT_EQ(e.detail, "pulp");
      durations.push_back(e.duration_s);
    }
  }
  ASSERT_EQ(durations.size(), 3u);
  EXPECT_NEAR(durations[0], 20 * kDt, 1e-12);
  EXPECT_NEAR(durations[1], 5 * kDt, 1e-12);
  EXPECT_NEAR(durations[2], 1 * kDt, 1e-12);

  // The same three 10 ms apart are one flickering episode from the first tick in to the last
  // (after 1 s of nothing: the merge must follow the episode's own last tick, not time 0).
  auto merged = MakeScorer(s);
  tick = 0;
  for (int k = 0; k < 1000; ++k) merged->Add(Sample(tick++, 0.0));
  for (int episode_ticks : {20, 5, 1}) {
    for (int k = 0; k < episode_ticks; ++k) {
      haptics::ServoSample x = Sample(tick++, 0.2);
      x.contacts = 1;
      x.contact[0].object = 0;
      x.contact[0].normal_force_n = 0.2f;
      x.contact[0].point_m = World(s, Eigen::Vector3d(5e-4, 5e-4, 5e-4)).cast<float>();
      merged->Add(x);
    }
    for (int k = 0; k < 10; ++k) merged->Add(Sample(tick++, 0.0));
  }
  EXPECT_EQ(merged->Score().forbidden_contacts, 1);
  EXPECT_EQ(merged->Score().forbidden, 1.0 / 2.0);
  ASSERT_EQ(merged->events().size(), 1u);
  EXPECT_NEAR(merged->events()[0].duration_s, (20 + 10 + 5 + 10 + 1) * kDt, 1e-12);
}

// ---- Time --------------------------------------------------------------------------------------

// Time credit of a run that reaches its only target (dwell 0) at `reach_s`.
double TimeCredit(double reach_s) {
  LoadedScenario s = MakeScenario(ExerciseType::kNavigation);
  s.spec.targets = {Sphere("goal", Eigen::Vector3d(0, 0, 0), 1e-3)};
  s.spec.targets[0].dwell_s = 0.0;
  s.spec.time.target_s = 10.0;
  s.spec.time.limit_s = 30.0;
  auto scorer = MakeScorer(s);
  const std::int64_t reach = std::llround(reach_s * kRate);
  const Eigen::Vector3d far = World(s, Eigen::Vector3d(0.01, 0, 0));
  for (std::int64_t k = 0; k < reach; ++k) scorer->Add(Sample(k, 0.0, far));
  scorer->Add(Sample(reach, 0.0, World(s, Eigen::Vector3d::Zero())));
  const ScoreBreakdown b = scorer->Score();
  EXPECT_TRUE(b.completed);
  EXPECT_NEAR(b.completion_time_s, reach_s, 1e-9);
  return b.time;
}

TEST(ScoringTest, TimeCreditIsFullAtTargetNoneAtLimitAndLinearBetween) {
  // The completion time is k x 1e-3 s in floating point: exact to ~1e-15 s, hence 1e-12.
  EXPECT_EQ(TimeCredit(5.0), 1.0);
  EXPECT_NEAR(TimeCredit(10.0), 1.0, 1e-12);
  EXPECT_NEAR(TimeCredit(20.0), 0.5, 1e-12);  // (30 - 20) / (30 - 10)
  EXPECT_NEAR(TimeCredit(25.0), 0.25, 1e-12);
  EXPECT_NEAR(TimeCredit(30.0), 0.0, 1e-12);
}

TEST(ScoringTest, IncompleteRunGetsNoTimeCreditAndTheTimeLimitEndsIt) {
  LoadedScenario s = MakeScenario(ExerciseType::kExploration);
  s.spec.targets = {Sphere("far", Eigen::Vector3d(1, 1, 1), 1e-3)};
  s.spec.time.target_s = 0.1;
  s.spec.time.limit_s = 0.2;
  auto scorer = MakeScorer(s);
  for (int k = 0; k < 199; ++k) scorer->Add(Sample(k, 0.0));
  EXPECT_FALSE(scorer->done());
  scorer->Add(Sample(201, 0.0));
  EXPECT_TRUE(scorer->done());
  const ScoreBreakdown b = scorer->Score();
  EXPECT_EQ(b.time, 0.0);
  EXPECT_FALSE(b.completed);
  EXPECT_NEAR(b.completion_time_s, 0.201, 1e-15);  // the run's length when incomplete
  EXPECT_EQ(scorer->events().back().kind, EventKind::kTimeLimit);
}

// ---- Smoothness --------------------------------------------------------------------------------

// LDLJ of a minimum-jerk movement of amplitude `amplitude_m` and duration T inside `rest_s` of
// rest before and after, sampled at 1 kHz.
double MinimumJerkLdlj(double duration_s, double rest_s, const Eigen::Vector3d& amplitude_m,
                       ScoreBreakdown* out = nullptr) {
  LoadedScenario s = MakeScenario(ExerciseType::kExploration);
  s.spec.targets = {Sphere("far", Eigen::Vector3d(1, 1, 1), 1e-3)};
  auto scorer = MakeScorer(s);
  const std::int64_t n = std::llround((duration_s + 2 * rest_s) * kRate);
  for (std::int64_t k = 0; k <= n; ++k) {
    const double tau = std::clamp((k * kDt - rest_s) / duration_s, 0.0, 1.0);
    const double x = 10 * std::pow(tau, 3) - 15 * std::pow(tau, 4) + 6 * std::pow(tau, 5);
    scorer->Add(Sample(k, 0.0, Eigen::Vector3d(0.01, 0.02, 0.03) + x * amplitude_m));
  }
  const ScoreBreakdown b = scorer->Score();
  if (out != nullptr) *out = b;
  return b.log_dimensionless_jerk;
}

TEST(ScoringTest, LogDimensionlessJerkOfAMinimumJerkMovementMatchesClosedForm) {
  // x = A (10 s^3 - 15 s^4 + 6 s^5), s = t / T: speed v = (A / T) 30 s^2 (1 - s)^2, v_peak =
  // 1.875 A / T and the integral of |x'''|^2 dt = 720 A^2 / T^5. The movement is measured while
  // v >= v_m = 1 mm/s, i.e. for s in [s0, 1 - s0] with 30 s0^2 (1 - s0)^2 = v_m T / A, so
  // D = (1 - 2 s0) T and DLJ = D^3 / v_peak^2 x 720 A^2 / T^5 = 204.8 (1 - 2 s0)^3; the whole
  // jerk integral counts (the 0.25 s of rest around the movement belong to it).
  // Amplitudes from 2 mm to 50 mm: the movement's measured extent (s0) depends on A / T, and the
  // closed form follows it. It holds while the slow start s0 T lasts under the 0.25 s of rest jerk
  // the movement takes in (s0 T = 0.15 s for 2 mm in 1 s; a 2 mm movement over 2 s, s0 T = 0.48 s,
  // is outside it).
  struct Case { Eigen::Vector3d amplitude; double T; };
  for (const Case& c : {Case{Eigen::Vector3d(0.01, -0.005, 0.002), 1.0}, Case{Eigen::Vector3d(0.01, -0.005, 0.002), 2.0},
                        Case{Eigen::Vector3d(0.002, 0, 0), 1.0}, Case{Eigen::Vector3d(0, 0.05, 0), 1.0},
                        Case{Eigen::Vector3d(0, 0.05, 0), 2.0}}) {
    const Eigen::Vector3d& amplitude = c.amplitude;
    const double T = c.T;
    const double A = amplitude.norm(), rest = 0.5;
    // s0 (1 - s0) = sqrt(v_m T / (30 A)): the smaller root.
    const double q = std::sqrt(1e-3 * T / (30.0 * A));
    const double s0 = 0.5 * (1.0 - std::sqrt(1.0 - 4.0 * q));
    const double closed = -std::log(204.8 * std::pow(1.0 - 2.0 * s0, 3));
    ScoreBreakdown b;
    const double ldlj = MinimumJerkLdlj(T, rest, amplitude, &b);
    EXPECT_EQ(b.movements, 1);
    // Tolerance: the 10 ms block means smear the jerk steps (60 A / T^3) at the start and end of
    // the movement over about one block h each, changing the jerk integral by at most
    // 2 h (60 A / T^3)^2 / (720 A^2 / T^5) = 10 h / T = 0.1 at T = 1 s (|dLDLJ| <= 0.105), and the
    // movement's ends are found to a block each, D within 2 h (|dLDLJ| <= 3 x 2 h / D = 0.07 at
    // T = 1 s).
    const double h = 0.01, D = (1.0 - 2.0 * s0) * T;
    EXPECT_NEAR(ldlj, closed, -std::log(1.0 - 10 * h / T) + 3.0 * 2.0 * h / D) << "T = " << T << ", A = " << A;
    // The path length of a straight movement is its amplitude (block means lie on the line).
    EXPECT_NEAR(b.path_length_m, A, 1e-12);
  }
  // Several smooth movements with holds between them are as smooth as one.
  LoadedScenario s = MakeScenario(ExerciseType::kExploration);
  s.spec.targets = {Sphere("far", Eigen::Vector3d(1, 1, 1), 1e-3)};
  auto scorer = MakeScorer(s);
  for (int k = 0; k <= 6500; ++k) {
    const double t = k * kDt;
    double x = 0.0;
    for (int m = 0; m < 3; ++m) {  // three 1 s movements of 10 mm, each after 1 s of rest, 0.5 s at the end
      const double tau = std::clamp((t - 1.0 - 2.0 * m) / 1.0, 0.0, 1.0);
      x += 0.01 * (10 * std::pow(tau, 3) - 15 * std::pow(tau, 4) + 6 * std::pow(tau, 5));
    }
    scorer->Add(Sample(k, 0.0, Eigen::Vector3d(x, 0, 0)));
  }
  const ScoreBreakdown three = scorer->Score();
  EXPECT_EQ(three.movements, 3);
  EXPECT_NEAR(three.log_dimensionless_jerk, MinimumJerkLdlj(1.0, 0.5, Eigen::Vector3d(0.01, 0, 0)), 1e-9);
}

TEST(ScoringTest, HesitantMovementIsLessSmooth) {
  // The same 10 mm in two minimum-jerk sub-movements with a stop between them.
  LoadedScenario s = MakeScenario(ExerciseType::kExploration);
  s.spec.targets = {Sphere("far", Eigen::Vector3d(1, 1, 1), 1e-3)};
  auto scorer = MakeScorer(s);
  for (int k = 0; k <= 1500; ++k) {
    const double t = k * kDt;
    auto mj = [](double tau) {
      tau = std::clamp(tau, 0.0, 1.0);
      return 10 * std::pow(tau, 3) - 15 * std::pow(tau, 4) + 6 * std::pow(tau, 5);
    };
    const double x = 0.005 * mj((t - 0.25) / 0.4) + 0.005 * mj((t - 0.85) / 0.4);
    scorer->Add(Sample(k, 0.0, Eigen::Vector3d(x, 0, 0)));
  }
  const double smooth = MinimumJerkLdlj(1.0, 0.25, Eigen::Vector3d(0.01, 0, 0));
  EXPECT_LT(scorer->Score().log_dimensionless_jerk, smooth - 1.0);
}

// ---- Probing -----------------------------------------------------------------------------------

TEST(ScoringTest, ProbingReportsDepthAndForceAtDepthPerSite) {
  LoadedScenario s = MakeScenario(ExerciseType::kProbing);
  s.spec.force.band_min_n = 0.20;
  s.spec.force.band_max_n = 0.25;
  s.spec.force.limit_n = 0.5;
  const char* names[] = {"MB", "B", "DB"};
  for (int i = 0; i < 3; ++i) {
    ProbingSiteSpec site;
    site.name = names[i];
    site.object = "crown";
    site.entry_m = Eigen::Vector3d(0.003 * i, 0, 0);
    site.direction = Eigen::Vector3d(0, 0, -1);
    site.reference_depth_m = 0.002;
    site.min_depth_m = 0.5e-3;
    site.capture_radius_m = 1e-3;
    s.spec.sites.push_back(site);
  }
  auto scorer = MakeScorer(s);
  std::int64_t tick = 0;
  // Insert along the site's axis (0.3 mm off it) to `depth` with force ramping to `force`.
  auto insert = [&](int site, double depth, double force) {
    for (int k = 0; k <= 100; ++k) {
      const double f = k / 100.0;
      const Eigen::Vector3d local =
          s.spec.sites[static_cast<size_t>(site)].entry_m + Eigen::Vector3d(0.3e-3, 0, -f * depth);
      scorer->Add(Sample(tick++, f * force, World(s, local)));
    }
  };
  insert(0, 2.0e-3, 0.22);  // probed, in band
  insert(1, 0.3e-3, 0.22);  // too shallow
  insert(2, 3.0e-3, 0.80);  // deep, but only with a force over the limit past 0.5 x 3 = 1.5 mm
  const ScoreBreakdown b = scorer->Score();
  ASSERT_EQ(b.sites.size(), 3u);
  EXPECT_TRUE(b.sites[0].probed);
  EXPECT_NEAR(b.sites[0].depth_m, 2.0e-3, 1e-12);
  EXPECT_NEAR(b.sites[0].force_at_depth_n, 0.22, 1e-12);
  EXPECT_TRUE(b.sites[0].force_in_band);
  EXPECT_FALSE(b.sites[1].probed);
  EXPECT_NEAR(b.sites[1].depth_m, 0.3e-3, 1e-12);
  // Site 2 was probed on the way in (0.5 mm reached at 0.8 x 0.5/3 = 0.13 N <= 0.5 N); its depth is
  // the deepest (3 mm, at 0.8 N: out of band).
  EXPECT_TRUE(b.sites[2].probed);
  EXPECT_NEAR(b.sites[2].depth_m, 3.0e-3, 1e-12);
  EXPECT_FALSE(b.sites[2].force_in_band);
  EXPECT_EQ(b.targets_reached, 2);
  EXPECT_EQ(b.coverage, 2.0 / 3.0);
  EXPECT_EQ(b.targets_missed, (std::vector<std::string>{"B"}));
}

// ---- Canal -------------------------------------------------------------------------------------

LoadedScenario CanalScenario() {
  LoadedScenario s = MakeScenario(ExerciseType::kCanal);
  s.spec.has_path = true;
  s.spec.path.object = "crown";
  s.spec.path.points_m = {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0, 0, -0.010),
                          Eigen::Vector3d(0.005, 0, -0.020)};  // 10 mm + sqrt(125) mm
  s.spec.path.deviation_limit_m = 0.5e-3;
  s.spec.path.working_length_m = 0.018;
  // 0.455 mm: the working length counts from 17.545 mm of arc, between two 10 um steps of the
  // test's insertion (no floating-point tie at the threshold).
  s.spec.path.working_length_tolerance_m = 0.455e-3;
  s.spec.force.limit_n = 3.0;
  s.spec.force.apical_limit_n = 1.5;
  return s;
}

TEST(ScoringTest, CanalCoverageDeviationAndApicalForceMatchTheGeometry) {
  const LoadedScenario s = CanalScenario();
  auto scorer = MakeScorer(s);
  const Eigen::Vector3d dir2 = Eigen::Vector3d(0.005, 0, -0.010).normalized();
  const Eigen::Matrix3d R = s.spec.scene.objects[0].pose.rotation;
  // Down the first segment to 9 mm, 0.2 mm off the axis (in y), pushing 1 N into the canal: the
  // hand feels +z (object frame), apical force 1 N.
  std::int64_t tick = 0;
  for (int k = 0; k <= 900; ++k) {
    haptics::ServoSample x =
        Sample(tick++, 0.0, World(s, Eigen::Vector3d(0, 0.2e-3, -k * 1e-5)));
    x.force_n = R * Eigen::Vector3d(0, 0, 1.0);
    scorer->Add(x);
  }
  ScoreBreakdown b = scorer->Score();
  EXPECT_NEAR(b.reached_length_m, 0.009, 1e-12);
  EXPECT_NEAR(b.coverage, 0.5, 1e-10);  // 9 / 18
  EXPECT_FALSE(b.completed);
  EXPECT_NEAR(b.rms_deviation_m, 0.2e-3, 1e-12);
  EXPECT_NEAR(b.path, 1.0 - 0.2 / 0.5, 1e-9);
  EXPECT_NEAR(b.peak_apical_force_n, 1.0, 1e-12);
  EXPECT_EQ(b.overshoot_count, 0);
  // On along the second segment to 18 mm of arc, pushing 2 N along it (over the 1.5 N apical
  // limit: one apical episode).
  for (int k = 0; k <= 800; ++k) {
    const double along = 0.010 + k * 1e-5;
    const Eigen::Vector3d p = Eigen::Vector3d(0, 0, -0.010) + (along - 0.010) * dir2;
    haptics::ServoSample x = Sample(tick++, 0.0, World(s, p + Eigen::Vector3d(0, 0.2e-3, 0)));
    x.force_n = R * (-2.0 * dir2);
    scorer->Add(x);
  }
  b = scorer->Score();
  EXPECT_NEAR(b.reached_length_m, 0.018, 1e-12);
  EXPECT_TRUE(b.completed);
  EXPECT_EQ(b.coverage, 1.0);
  EXPECT_NEAR(b.peak_apical_force_n, 2.0, 1e-12);
  EXPECT_EQ(b.overshoot_count, 1);
  // 1 / (1 + 1) x (1 - (2 - 1.5) / 1.5) = 1/3.
  EXPECT_NEAR(b.overshoot, 1.0 / 3.0, 1e-12);
  int apical = 0, working = 0;
  for (const ScoreEvent& e : scorer->events()) {
    apical += e.kind == EventKind::kApicalViolation;
    if (e.kind == EventKind::kWorkingLength) {
      ++working;
      // Reached at 17.55 mm (the first step past 18 - 0.455 mm); the value follows the deepest
      // reach.
      EXPECT_NEAR(e.value, 0.018, 1e-12);
      EXPECT_NEAR(e.time_s, (901 + 755) * kDt, 1e-9);
    }
  }
  EXPECT_EQ(apical, 1);
  EXPECT_EQ(working, 1);
}

TEST(ScoringTest, TipFarFromThePathDoesNotAdvanceTheReachedLength) {
  const LoadedScenario s = CanalScenario();
  auto scorer = MakeScorer(s);
  // 1.5 mm off the axis (3 deviation limits, beyond the 2 x limit that counts as reaching) down
  // to 15 mm: reached stays 0; the deviation is one episode of 1.5 mm.
  for (int k = 0; k <= 100; ++k) {
    scorer->Add(Sample(k, 0.0, World(s, Eigen::Vector3d(1.5e-3, 0, -k * 1e-4))));
  }
  const ScoreBreakdown b = scorer->Score();
  EXPECT_EQ(b.reached_length_m, 0.0);
  EXPECT_NEAR(b.max_deviation_m, 1.5e-3, 1e-12);
  EXPECT_EQ(b.path, 0.0);
  int deviations = 0;
  for (const ScoreEvent& e : scorer->events()) deviations += e.kind == EventKind::kDeviation;
  EXPECT_EQ(deviations, 1);
}

// ---- Events, histogram, determinism -------------------------------------------------------------

TEST(ScoringTest, SafetyEventsAreEpisodesOfEachBit) {
  LoadedScenario s = MakeScenario(ExerciseType::kExploration);
  s.spec.targets = {Sphere("far", Eigen::Vector3d(1, 1, 1), 1e-3)};
  auto scorer = MakeScorer(s);
  const std::uint32_t ramp = haptics::kSafetyRampIn, miss = haptics::kSafetyDeadlineMiss;
  const std::uint32_t bits[] = {ramp, ramp, ramp | miss, miss, 0, miss, 0, 0};
  for (int k = 0; k < 8; ++k) {
    haptics::ServoSample x = Sample(k, 0.0);
    x.safety_events = bits[k];
    scorer->Add(x);
  }
  std::vector<std::pair<std::string, double>> got;
  for (const ScoreEvent& e : scorer->events()) {
    if (e.kind == EventKind::kSafetyEvent) got.emplace_back(e.detail, e.duration_s);
  }
  ASSERT_EQ(got.size(), 3u);
  EXPECT_EQ(got[0].first, haptics::SafetyEventName(haptics::kSafetyRampIn));
  EXPECT_NEAR(got[0].second, 3 * kDt, 1e-12);
  EXPECT_EQ(got[1].first, haptics::SafetyEventName(haptics::kSafetyDeadlineMiss));
  EXPECT_NEAR(got[1].second, 2 * kDt, 1e-12);
  EXPECT_EQ(got[2].first, "deadline_miss");
  EXPECT_NEAR(got[2].second, 1 * kDt, 1e-12);
}

TEST(ScoringTest, PeriodHistogramBinsOf50Microseconds) {
  LoadedScenario s = MakeScenario(ExerciseType::kExploration);
  s.spec.targets = {Sphere("far", Eigen::Vector3d(1, 1, 1), 1e-3)};
  auto scorer = MakeScorer(s);
  const std::int64_t periods[] = {0, 49999, 50000, 1000000, 1999999, 2000000, 9000000};
  for (int k = 0; k < 7; ++k) {
    haptics::ServoSample x = Sample(k, 0.0);
    x.period_ns = periods[k];
    scorer->Add(x);
  }
  const std::vector<std::int64_t> h = scorer->period_histogram();
  ASSERT_EQ(h.size(), 41u);
  std::vector<std::int64_t> expected(41, 0);
  expected[0] = 2;   // 0 (virtual time) and 49.999 us
  expected[1] = 1;   // 50 us
  expected[20] = 1;  // 1 ms
  expected[39] = 1;  // 1.999999 ms
  expected[40] = 2;  // 2 ms and beyond
  EXPECT_EQ(h, expected);
}

// A stream exercising every component: contacts, forces, a moving tip, safety bits.
void AddMixedStream(const LoadedScenario& s, Scorer* scorer) {
  for (int k = 0; k < 3000; ++k) {
    const double t = k * kDt;
    haptics::ServoSample x = Sample(k, 0.0, World(s, Eigen::Vector3d(0.002 * std::sin(3 * t),
                                                                     0.001 * std::cos(5 * t),
                                                                     -0.004 * t)));
    x.force_n = Eigen::Vector3d(0.3 * std::sin(7 * t), 0.8 * std::cos(2 * t), 0.1);
    x.contacts = k % 3;
    for (int c = 0; c < x.contacts; ++c) {
      x.contact[static_cast<size_t>(c)].object = 0;
      x.contact[static_cast<size_t>(c)].triangle = (k + c) % 4;
      x.contact[static_cast<size_t>(c)].normal_force_n = 0.05f + 0.01f * static_cast<float>(c);
      x.contact[static_cast<size_t>(c)].point_m = x.tip_position_m.cast<float>();
    }
    x.safety_events = (k / 100) % 7 == 0 ? haptics::kSafetyPeakClamped : 0u;
    x.period_ns = 1000000 + (k % 11) * 20000;
    scorer->Add(x);
  }
}

TEST(ScoringTest, SameSamplesGiveTheSameScoreBitForBit) {
  LoadedScenario s = CanalScenario();
  ZoneSpec wall;
  wall.name = "wall";
  wall.shape = ZoneShape::kSurface;
  wall.object = "crown";
  wall.region = "wall";
  s.spec.forbidden = {wall};
  auto a = MakeScorer(s);
  auto b = MakeScorer(s);
  AddMixedStream(s, a.get());
  AddMixedStream(s, b.get());
  const ScoreBreakdown x = a->Score(), y = b->Score();
  EXPECT_EQ(BreakdownToJson(x), BreakdownToJson(y));
  for (auto [p, q] : {std::pair{x.total, y.total}, {x.force_band, y.force_band},
                      {x.path, y.path}, {x.smoothness, y.smoothness},
                      {x.log_dimensionless_jerk, y.log_dimensionless_jerk},
                      {x.rms_deviation_m, y.rms_deviation_m}}) {
    EXPECT_EQ(std::memcmp(&p, &q, sizeof(double)), 0);
  }
  ASSERT_EQ(a->events().size(), b->events().size());
  for (size_t i = 0; i < a->events().size(); ++i) {
    EXPECT_EQ(a->events()[i].kind, b->events()[i].kind);
    EXPECT_EQ(a->events()[i].time_s, b->events()[i].time_s);
    EXPECT_EQ(a->events()[i].duration_s, b->events()[i].duration_s);
    EXPECT_EQ(a->events()[i].value, b->events()[i].value);
  }
  EXPECT_GT(x.forbidden_contacts, 0);  // the stream did reach the labelled wall
  EXPECT_GE(x.total, 0.0);
  EXPECT_LE(x.total, 100.0);
}

TEST(ScoringTest, AddAllocatesOnlyWhenItAppendsAnEvent) {
  LoadedScenario s = CanalScenario();
  auto scorer = MakeScorer(s);
  // Samples on the path's axis at its start, no contact, no force, no safety bits: no event.
  const long allocations = test::CountAllocations([&] {
    for (int k = 0; k < 2000; ++k) scorer->Add(Sample(k, 0.0, World(s, Eigen::Vector3d::Zero())));
  });
  EXPECT_EQ(allocations, 0);
  EXPECT_TRUE(scorer->events().empty());
}

TEST(ScoringTest, TotalIsTheWeightedMeanOfTheComponents) {
  LoadedScenario s = CanalScenario();
  s.spec.weights = ScoringWeights{1, 2, 3, 4, 5, 6, 7};
  auto scorer = MakeScorer(s);
  AddMixedStream(s, scorer.get());
  const ScoreBreakdown b = scorer->Score();
  const double expected = 100.0 *
                          (1 * b.coverage + 2 * b.force_band + 3 * b.overshoot + 4 * b.forbidden +
                           5 * b.time + 6 * b.path + 7 * b.smoothness) /
                          28.0;
  EXPECT_NEAR(b.total, expected, 1e-12);
  // Without a path its weight is ignored.
  s.spec.has_path = false;
  s.spec.type = ExerciseType::kExploration;
  s.spec.targets = {Sphere("far", Eigen::Vector3d(1, 1, 1), 1e-3)};
  auto other = MakeScorer(s);
  AddMixedStream(s, other.get());
  const ScoreBreakdown c = other->Score();
  EXPECT_EQ(c.path, 0.0);
  EXPECT_NEAR(c.total,
              100.0 *
                  (1 * c.coverage + 2 * c.force_band + 3 * c.overshoot + 4 * c.forbidden +
                   5 * c.time + 7 * c.smoothness) /
                  22.0,
              1e-12);
}

// ---- Quality stamp and JSON --------------------------------------------------------------------

TEST(ScoringTest, DeadlineMissesWhileTheForceRampsInAreCountedApartAndDoNotBlameTheTrainee) {
  // Issue 15 item 2: the first interactive attempt was stamped "Not trustworthy: 2 overruns, 2
  // safety faults" for misses of the servo's first ticks, during the force's ramp-in.
  LoadedScenario s = MakeScenario(ExerciseType::kExploration);
  std::unique_ptr<Scorer> scorer = MakeScorer(s);
  scorer->SetStartupWindow(0.5);
  haptics::SafetyReport safety;
  haptics::ServoStats stats;
  const auto miss = static_cast<std::size_t>(haptics::SafetyEventIndex(haptics::kSafetyDeadlineMiss));
  for (std::int64_t k = 0; k < 3000; ++k) {
    haptics::ServoSample x = Sample(k, 0.0);
    // Misses at ticks 3-4 (one episode of two ticks) and 200 in the window, 2000 after it.
    if (k == 3 || k == 4 || k == 200 || k == 2000) {
      x.safety_events = haptics::kSafetyDeadlineMiss;
      ++stats.total.overruns;
    }
    scorer->Add(x);
  }
  safety.episode_count[miss] = 3;
  EXPECT_EQ(scorer->startup().overrun_ticks, 3);
  EXPECT_EQ(scorer->startup().fault_episodes[miss], 2);
  const std::vector<std::int64_t> hist(41, 0);
  QualityStamp q = MakeQualityStamp(s, haptics::DeviceKind::kSimulated, true, 1000.0, stats, safety, hist, "t",
                                    scorer->startup());
  EXPECT_EQ(q.overruns, 4);  // all of them, still
  EXPECT_EQ(q.startup_overruns, 3);
  EXPECT_EQ(q.startup_faults, 2);
  EXPECT_FALSE(q.trustworthy);  // the miss at 2 s is counted
  EXPECT_EQ(q.reasons, (std::vector<std::string>{"1 overruns", "1 safety faults (deadline_miss 1)"}));
  ASSERT_EQ(q.safety_faults.size(), 1u);
  EXPECT_EQ(q.safety_faults[0].second, 1);
  // Only start-up misses: trustworthy.
  stats.total.overruns = 3;
  safety.episode_count[miss] = 2;
  q = MakeQualityStamp(s, haptics::DeviceKind::kSimulated, true, 1000.0, stats, safety, hist, "t", scorer->startup());
  EXPECT_TRUE(q.trustworthy) << q.reasons.size();
  const nlohmann::json j = nlohmann::json::parse(QualityStampToJson(q));
  EXPECT_EQ(j["startup_overruns"].get<int>(), 3);
  EXPECT_EQ(j["startup_faults"].get<int>(), 2);
  // Without a window (the default) every miss counts.
  std::unique_ptr<Scorer> plain = MakeScorer(s);
  haptics::ServoSample x = Sample(0, 0.0);
  x.safety_events = haptics::kSafetyDeadlineMiss;
  plain->Add(x);
  EXPECT_EQ(plain->startup().overrun_ticks, 0);
}

TEST(ScoringTest, QualityStampIsUntrustworthyWithOverrunsDropsOrFaults) {
  LoadedScenario s = MakeScenario(ExerciseType::kExploration);
  s.spec.content_hash = "0123456789abcdef";
  haptics::ServoStats stats;
  stats.ticks = 5000;
  haptics::SafetyReport safety;
  safety.episode_count[static_cast<size_t>(haptics::SafetyEventIndex(haptics::kSafetyRampIn))] = 1;
  const std::vector<std::int64_t> hist(41, 0);
  QualityStamp q = MakeQualityStamp(s, haptics::DeviceKind::kScripted, false, 1000.0, stats,
                                    safety, hist, "0.5.0");
  EXPECT_TRUE(q.trustworthy);
  EXPECT_TRUE(q.reasons.empty());
  EXPECT_EQ(q.safety_events, 1);
  EXPECT_EQ(q.ticks, 5000);
  EXPECT_EQ(q.device, haptics::DeviceKindName(haptics::DeviceKind::kScripted));
  EXPECT_EQ(q.scenario_hash, "0123456789abcdef");
  stats.total.overruns = 12;
  stats.samples_dropped = 3;
  safety.episode_count[static_cast<size_t>(haptics::SafetyEventIndex(haptics::kSafetyDeviceError))] = 2;
  q = MakeQualityStamp(s, haptics::DeviceKind::kScripted, true, 1000.0, stats, safety, hist,
                       "0.5.0");
  EXPECT_FALSE(q.trustworthy);
  EXPECT_EQ(q.reasons, (std::vector<std::string>{"12 overruns", "3 samples dropped",
                                                 "2 safety faults (device_error 2)"}));
  EXPECT_EQ(q.safety_events, 3);
  // JSON round trip.
  const nlohmann::json j = nlohmann::json::parse(QualityStampToJson(q));
  EXPECT_EQ(j["overruns"].get<std::int64_t>(), 12);
  EXPECT_EQ(j["trustworthy"].get<bool>(), false);
  EXPECT_EQ(j["period_histogram"].size(), 41u);
  EXPECT_EQ(j["reasons"][0].get<std::string>(), "12 overruns");
}

TEST(ScoringTest, BreakdownJsonRoundTripsEveryNumberExactly) {
  LoadedScenario s = CanalScenario();
  auto scorer = MakeScorer(s);
  AddMixedStream(s, scorer.get());
  const ScoreBreakdown b = scorer->Score();
  const nlohmann::json j = nlohmann::json::parse(BreakdownToJson(b));
  EXPECT_EQ(j["total"].get<double>(), b.total);
  EXPECT_EQ(j["components"]["smoothness"].get<double>(), b.smoothness);
  EXPECT_EQ(j["log_dimensionless_jerk"].get<double>(), b.log_dimensionless_jerk);
  EXPECT_EQ(j["rms_deviation_m"].get<double>(), b.rms_deviation_m);
  EXPECT_EQ(j["reached_length_m"].get<double>(), b.reached_length_m);
  EXPECT_EQ(j["overshoot_count"].get<int>(), b.overshoot_count);
  EXPECT_EQ(j["completed"].get<bool>(), b.completed);
}

TEST(ScoringTest, EventKindNamesAreSnakeCase) {
  EXPECT_STREQ(EventKindName(EventKind::kTargetReached), "target_reached");
  EXPECT_STREQ(EventKindName(EventKind::kApicalViolation), "apical_violation");
  EXPECT_STREQ(EventKindName(EventKind::kTimeLimit), "time_limit");
}

TEST(ScoringTest, ZoneOnAnUnknownObjectOrRegionIsRejectedAtCreate) {
  LoadedScenario s = MakeScenario(ExerciseType::kExploration);
  ZoneSpec z;
  z.name = "floor";
  z.shape = ZoneShape::kSurface;
  z.object = "crown";
  z.region = "flor";
  s.spec.targets = {z};
  std::unique_ptr<Scorer> scorer;
  core::Status st = Scorer::Create(s, &scorer);
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.message(), "test.json: scoring: targets[0] (\"floor\"): region \"flor\" is not a "
                          "region of object \"crown\"");
  s.spec.targets[0].object = "tooth";
  st = Scorer::Create(s, &scorer);
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.message(), "test.json: scoring: targets[0] (\"floor\"): object \"tooth\" is not a "
                          "scene object");
}

}  // namespace
}  // namespace pliant::curriculum
