// Stylus scripts: parsing (every validation rule with its file:line: field message) and the player
// (time laws, slerp, the force-controlled press and slide closed on a simulated spring wall,
// timeouts, determinism, no allocation).

#include "pliant/haptics/stylus_script.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "allocation_count.h"

namespace pliant::haptics {
namespace {

StylusScript MustParse(const std::string& text) {
  StylusScript s;
  const core::Status st = ParseStylusScriptText(text, "s.json", &s);
  EXPECT_TRUE(st.ok()) << st.message();
  return s;
}

std::string ParseError(const std::string& text) {
  StylusScript s;
  const core::Status st = ParseStylusScriptText(text, "s.json", &s);
  return st.ok() ? std::string("ok") : st.message();
}

// The example of the shared format spec (/work/script_format.md), one key per line so that every
// field has its own line number.
const char* const kExample = R"({
  "schema": 1,
  "description": "Touch the cavity floor with 0.5 N, slide across it",
  "units": "mm",
  "start": {"position": [0, 0, 30], "rotation": [1, 0, 0, 0]},
  "segments": [
    {"type": "move", "to": [0, 0, 12], "rotation": [1, 0, 0, 0], "duration": 0.5,
     "interpolation": "smooth"},
    {"type": "hold", "duration": 0.2},
    {"type": "press", "direction": [0, 0, -1], "force": 0.5, "speed": 5, "hold": 1.0,
     "timeout": 3.0},
    {"type": "slide", "path": [[0, 0, 10], [2, 0, 10]], "speed": 2, "force": 0.3,
     "direction": [0, 0, -1]},
    {"type": "move", "to": [0, 0, 30], "duration": 0.5},
    {"type": "fault", "kind": "device_error", "duration": 0.01}
  ]
}
)";

std::string Replace(std::string text, const std::string& from, const std::string& to) {
  const std::size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

TEST(StylusScriptParse, SpecExampleParsesToSiUnits) {
  const StylusScript s = MustParse(kExample);
  EXPECT_EQ(s.description, "Touch the cavity floor with 0.5 N, slide across it");
  EXPECT_EQ(s.start_position_m, Eigen::Vector3d(0, 0, 0.030));
  ASSERT_EQ(s.segments.size(), 6u);
  EXPECT_EQ(s.segments[0].type, ScriptSegmentType::kMove);
  EXPECT_EQ(s.segments[0].to_m, Eigen::Vector3d(0, 0, 0.012));
  EXPECT_EQ(s.segments[0].line, 7);
  EXPECT_EQ(s.segments[2].type, ScriptSegmentType::kPress);
  EXPECT_DOUBLE_EQ(s.segments[2].speed_m_per_s, 0.005);  // mm/s -> m/s
  EXPECT_DOUBLE_EQ(s.segments[2].force_n, 0.5);          // forces are never scaled
  EXPECT_EQ(s.segments[3].type, ScriptSegmentType::kSlide);
  ASSERT_EQ(s.segments[3].path_m.size(), 2u);
  EXPECT_EQ(s.segments[3].path_m[1], Eigen::Vector3d(0.002, 0, 0.010));
  EXPECT_EQ(s.segments[4].interpolation, ScriptInterpolation::kSmooth);  // the default
  EXPECT_FALSE(s.segments[4].has_rotation);
  EXPECT_EQ(s.segments[5].fault, ScriptFault::kDeviceError);
  // Upper bound of the duration: 0.5 + 0.2 + (3 + 1) + slide + 0.5 + 0.01, the slide bounded by
  // (|path[0] - (0,0,12 mm)| + 5 mm/s * 4 s + 2 mm) / 2 mm/s = (2 + 20 + 2) / 2 = 12 s.
  EXPECT_NEAR(s.max_duration_s, 17.21, 1e-12);
}

TEST(StylusScriptParse, QuaternionsAndDirectionsAreNormalised) {
  std::string t = Replace(kExample, R"("rotation": [1, 0, 0, 0]},)", R"("rotation": [2, 0, 0, 2]},)");
  t = Replace(t, R"("direction": [0, 0, -1], "force": 0.5)", R"("direction": [0, 0, -1e308], "force": 0.5)");
  const StylusScript s = MustParse(t);
  EXPECT_NEAR(s.start_rotation.norm(), 1.0, 1e-15);
  EXPECT_NEAR(s.start_rotation.w(), std::sqrt(0.5), 1e-15);
  // 1e308 would overflow a plain norm; the direction is scaled first.
  EXPECT_EQ(s.segments[2].direction, Eigen::Vector3d(0, 0, -1));
}

// Every rule, with the exact message: file, line of the offending value, field, rule, value.
TEST(StylusScriptParse, NestingDeeperThan64LevelsIsRefusedWithItsLine) {
  // Issue 14's reproducer shape: 100,000 nested arrays as a value.
  const std::string deep = std::string(100000, '[') + std::string(100000, ']');
  EXPECT_EQ(ParseError(Replace(kExample, R"("force": 0.5)", R"("force": )" + deep)),
            "s.json:10: invalid JSON: the script nests arrays and objects more than 64 levels deep");
}

TEST(StylusScriptParse, EveryValidationRuleNamesFileLineFieldAndRule) {
  struct Case {
    std::string from, to, message;
  };
  const std::vector<Case> cases = {
      {R"("force": 0.5)", R"("force": -1)", "s.json:10: segments[2].force must be > 0 (got -1)"},
      {R"("force": 0.5)", R"("force": 1e400)",
       "s.json:10: invalid JSON: number overflow parsing '1e400' (numbers must be finite)"},
      {R"("force": 0.5)", R"("force": "big")", "s.json:10: segments[2].force must be a number (got \"big\")"},
      {R"("force": 0.5)", R"("force": true)", "s.json:10: segments[2].force must be a number (got true)"},
      {R"("force": 0.5)", R"("forse": 0.5)",
       "s.json:10: segments[2].forse is not a known key (expected one of: type, direction, force, speed, hold, timeout)"},
      {R"("hold": 1.0)", R"("hold": -0.1)", "s.json:10: segments[2].hold must be >= 0 (got -0.1)"},
      {R"("timeout": 3.0)", R"("timeout": 0)", "s.json:11: segments[2].timeout must be > 0 (got 0)"},
      {R"("speed": 5, "hold")", R"("speed": 2e6, "hold")", "s.json:10: segments[2].speed must be <= 1000 m/s (got 2e+06)"},
      {R"("direction": [0, 0, -1], "force": 0.5)", R"("direction": [0, 0, 0], "force": 0.5)",
       "s.json:10: segments[2].direction must be non-zero (got [0,0,0])"},
      {R"("direction": [0, 0, -1], "force": 0.5)", R"("direction": [0, -1], "force": 0.5)",
       "s.json:10: segments[2].direction must be an array of 3 numbers [x, y, z] (got [0,-1])"},
      {R"({"type": "hold", "duration": 0.2})", R"({"type": "hold", "duration": 0})",
       "s.json:9: segments[1].duration must be > 0 (got 0)"},
      {R"({"type": "hold", "duration": 0.2})", R"({"type": "hold", "duration": 4000})",
       "s.json:6: segments total scripted time must be <= 3600 s (got 4017.01 s)"},
      {R"({"type": "hold", "duration": 0.2})", R"({"type": "hold"})",
       "s.json:9: segments[1].duration is required for a hold segment"},
      {R"({"type": "hold", "duration": 0.2})", R"({"type": "wait", "duration": 0.2})",
       "s.json:9: segments[1].type must be one of move, hold, press, slide, fault (got \"wait\")"},
      {R"("to": [0, 0, 12])", R"("to": [0, 0, 1e308])", "s.json:7: segments[0].to[2] must be within +-1000 m (got 1e+308)"},
      {R"("to": [0, 0, 12])", R"("to": [0, 0, "x"])", "s.json:7: segments[0].to[2] must be a number (got \"x\")"},
      {R"("rotation": [1, 0, 0, 0], "duration")", R"("rotation": [0, 0, 0, 0], "duration")",
       "s.json:7: segments[0].rotation must be non-zero (got [0,0,0,0])"},
      {R"("interpolation": "smooth")", R"("interpolation": "cubic")",
       "s.json:8: segments[0].interpolation must be \"linear\" or \"smooth\" (got \"cubic\")"},
      {R"("path": [[0, 0, 10], [2, 0, 10]])", R"("path": [[0, 0, 10]])",
       "s.json:12: segments[3].path must be an array of >= 2 points [[x, y, z], ...] (got [[0,0,10]])"},
      {R"("path": [[0, 0, 10], [2, 0, 10]])", R"("path": [[0, 0, 10], [0, 0, 10]])",
       "s.json:12: segments[3].path must have a non-zero length (all points coincide)"},
      {R"("kind": "device_error")", R"("kind": "meltdown")",
       "s.json:15: segments[5].kind must be \"device_error\", \"nan_pose\" or \"deadline_miss\" (got \"meltdown\")"},
      {R"("schema": 1)", R"("schema": 2)", "s.json:2: schema must be the integer 1 (got 2)"},
      {R"("schema": 1)", R"("schema": 1.5)", "s.json:2: schema must be the integer 1 (got 1.5)"},
      {R"("units": "mm")", R"("units": "cm")", "s.json:4: units must be \"m\" or \"mm\" (got \"cm\")"},
      {R"("units": "mm")", R"("unit": "mm")",
       "s.json:4: unit is not a known key (expected one of: schema, description, units, start, segments)"},
      {R"("start": {"position": [0, 0, 30], )", R"("start": {)", "s.json:5: start.position is required"},
      {R"("start": {"position": [0, 0, 30], )", R"("begin": {"position": [0, 0, 30], )",
       "s.json:5: begin is not a known key (expected one of: schema, description, units, start, segments)"},
      {R"("type": "move", "to": [0, 0, 30])", R"("type": "move", "to": [0, 0, 30], "speed": 1)",
       "s.json:14: segments[4].speed is not a known key (expected one of: type, to, rotation, duration, interpolation)"},
      {R"("duration": 0.01})", R"("duration": 0.01},])", "s.json:15: invalid JSON: parse error at line 15, column 65: syntax error while parsing value - unexpected ']'; expected '[', '{', or a literal"},
  };
  for (const Case& c : cases) EXPECT_EQ(ParseError(Replace(kExample, c.from, c.to)), c.message) << c.to;
  // Segments: required, an array, non-empty.
  EXPECT_EQ(ParseError(R"({"schema": 1, "start": {"position": [0, 0, 0]}, "segments": []})"),
            "s.json:1: segments must not be empty");
  EXPECT_EQ(ParseError(R"({"schema": 1, "start": {"position": [0, 0, 0]}})"),
            "s.json:1: segments is required (a non-empty array)");
  EXPECT_EQ(ParseError(R"({"schema": 1, "start": {"position": [0, 0, 0]}, "segments": {}})"),
            "s.json:1: segments must be an array (got {})");
  EXPECT_EQ(ParseError("[1]"), "s.json:1: script must be a JSON object (got [1])");
  StylusScript s;
  EXPECT_EQ(ParseStylusScriptFile("/nonexistent/x.json", &s).message(), "/nonexistent/x.json: cannot read the script file (no such file)");
}

// ---- player ----------------------------------------------------------------------------------------

StylusScript MoveScript(const char* interpolation) {
  return MustParse(std::string(R"({"schema": 1, "start": {"position": [0.01, 0.02, 0.03]},
    "segments": [{"type": "move", "to": [0.05, -0.02, 0.01], "duration": 2.0,
                  "rotation": [0.7071067811865476, 0, 0, 0.7071067811865476],
                  "interpolation": ")") + interpolation + R"("}]})");
}

TEST(StylusScriptPlayer, SmoothMoveHitsEndpointsWithZeroEndVelocity) {
  StylusScriptPlayer p;
  p.Reset(MoveScript("smooth"));
  const Eigen::Vector3d a(0.01, 0.02, 0.03), b(0.05, -0.02, 0.01);
  const double T = 2.0, dt = 1e-3;
  core::Pose pose;
  p.Update(0.0, Eigen::Vector3d::Zero(), &pose, nullptr);
  EXPECT_EQ(pose.position_m, a);
  Eigen::Vector3d prev = a;
  double max_step = 0.0;
  for (int k = 1; k <= 2000; ++k) {
    p.Update(k * dt, Eigen::Vector3d::Zero(), &pose, nullptr);
    max_step = std::max(max_step, (pose.position_m - prev).norm());
    if (k == 1000) {
      EXPECT_LT((pose.position_m - 0.5 * (a + b)).norm(), 1e-15);  // s(1/2) = 1/2
    }
    if (k == 1) {
      // Start: s(u) = 10 u^3 + O(u^4): the first step moves 10 (dt/T)^3 |b - a|.
      // Tolerance: the next term, 15 (dt/T)^4 |b - a| = 5.6e-14 m.
      EXPECT_NEAR((pose.position_m - a).norm(), 10 * std::pow(dt / T, 3) * (b - a).norm(),
                  15 * std::pow(dt / T, 4) * (b - a).norm() * 1.01);
    }
    if (k == 1999) {
      // End: 1 - s(u) = 10 (1 - u)^3 + O((1 - u)^4), so the last step is 10 (dt/T)^3 |b - a| too:
      // the end velocity is zero to O(dt^2).
      EXPECT_NEAR((b - pose.position_m).norm(), 10 * std::pow(dt / T, 3) * (b - a).norm(),
                  15 * std::pow(dt / T, 4) * (b - a).norm() * 1.01);
    }
    prev = pose.position_m;
  }
  EXPECT_EQ(pose.position_m, b);
  EXPECT_TRUE(p.finished());
  EXPECT_DOUBLE_EQ(p.end_time_s(), T);
  // Continuity: no step exceeds the peak speed of the quintic, 15/8 |b - a| / T, times dt.
  EXPECT_LE(max_step, 15.0 / 8.0 * (b - a).norm() / T * dt * (1 + 1e-9));
  EXPECT_GT(max_step, 15.0 / 8.0 * (b - a).norm() / T * dt * (1 - 1e-6));
}

TEST(StylusScriptPlayer, LinearMoveHasConstantVelocity) {
  StylusScriptPlayer p;
  p.Reset(MoveScript("linear"));
  const Eigen::Vector3d a(0.01, 0.02, 0.03), b(0.05, -0.02, 0.01);
  core::Pose pose;
  Eigen::Vector3d prev = a;
  for (int k = 1; k <= 2000; ++k) {
    p.Update(k * 1e-3, Eigen::Vector3d::Zero(), &pose, nullptr);
    // Each step is (b - a) dt / T up to rounding of positions of order 0.05 m (1e-17 m).
    EXPECT_LT((pose.position_m - prev - (b - a) * (1e-3 / 2.0)).norm(), 1e-15);
    prev = pose.position_m;
  }
}

TEST(StylusScriptPlayer, SlerpKeepsUnitRotationsOnTheSmoothTimeLaw) {
  StylusScriptPlayer p;
  p.Reset(MoveScript("smooth"));
  core::Pose pose;
  for (int k = 0; k <= 2000; k += 7) {
    p.Update(k * 1e-3, Eigen::Vector3d::Zero(), &pose, nullptr);
    // Orthonormal to rounding (slerp of unit quaternions is unit; 1e-12 is 1e4 ulp).
    EXPECT_LT((pose.rotation.transpose() * pose.rotation - Eigen::Matrix3d::Identity()).norm(), 1e-12);
    const double u = std::min(1.0, k * 1e-3 / 2.0);
    const double s = u * u * u * (10 - 15 * u + 6 * u * u);
    // 90 degrees about z, swept with the same quintic law.
    EXPECT_NEAR(Eigen::AngleAxisd(pose.rotation).angle(), s * M_PI / 2, 1e-9);
  }
}

// A spring "wall": the plane z = wall_z pushes back with K per metre of penetration; the handle
// force is what the wall applies to the hand through a rigid instrument.
Eigen::Vector3d WallForce(const Eigen::Vector3d& p, double wall_z, double k, double slope = 0.0) {
  const double surface = wall_z + slope * p.x();
  return Eigen::Vector3d(0, 0, p.z() < surface ? k * (surface - p.z()) : 0.0);
}

const char* const kPressScript = R"({"schema": 1, "units": "mm", "start": {"position": [0, 0, 12]},
  "segments": [
    {"type": "press", "direction": [0, 0, -1], "force": 0.5, "speed": 5, "hold": 1.0, "timeout": 3.0},
    {"type": "slide", "path": [[0, 0, 10], [20, 0, 10]], "speed": 2, "force": 0.5,
     "direction": [0, 0, -1]}]})";

TEST(StylusScriptPlayer, PressApproachesAtSpeedAndSettlesOnTheForceAgainstASpringWall) {
  StylusScriptPlayer p;
  p.Reset(MustParse(kPressScript));
  const double K = 1000.0, wall = 0.010, dt = 1e-3;
  Eigen::Vector3d force = Eigen::Vector3d::Zero();
  core::Pose pose;
  double contact_time = -1, reached_time = -1;
  double prev_z = 0.012;
  int k = 1;
  for (; p.segment_index() == 0 && k < 10000; ++k) {
    p.Update(k * dt, force, &pose, nullptr);
    if (p.segment_index() == 0 && !p.press_holding()) {
      // Approach at exactly `speed` (5 mm/s) per tick.
      EXPECT_NEAR(prev_z - pose.position_m.z(), 5e-3 * dt, 1e-15);
    } else if (reached_time < 0) {
      reached_time = k * dt;
    }
    if (contact_time < 0 && pose.position_m.z() < wall) contact_time = k * dt;
    prev_z = pose.position_m.z();
    if (p.segment_index() == 0) force = WallForce(pose.position_m, wall, K);
  }
  // 2 mm at 5 mm/s: contact after 0.4 s; 0.5 N needs 0.5 mm more: 0.1 s (to one tick).
  EXPECT_NEAR(contact_time, 0.4, dt + 1e-9);
  EXPECT_NEAR(reached_time, 0.5, 2 * dt + 1e-9);
  // After the 1 s hold the regulator has converged: the discrete loop contracts the error by
  // (1 - dt gain K) = 0.99 per tick from an overshoot of at most K speed dt = 5 mN, so after 1000
  // ticks it is below 5e-3 * 0.99^1000 = 2e-7 N.
  const double f_end = -WallForce(pose.position_m, wall, K).dot(Eigen::Vector3d(0, 0, -1));
  EXPECT_NEAR(f_end, 0.5, 1e-6);
  EXPECT_EQ(p.warnings().press_timeouts, 0);
}

TEST(StylusScriptPlayer, SlideKeepsTheForceAndFollowsThePathOnAFlatWall) {
  StylusScriptPlayer p;
  p.Reset(MustParse(kPressScript));
  const double K = 1000.0, wall = 0.010, dt = 1e-3;
  Eigen::Vector3d force = Eigen::Vector3d::Zero();
  core::Pose pose;
  double slide_start = -1;
  double max_err_late = 0.0;
  int k = 1;
  for (; !p.finished() && k < 20000; ++k) {
    p.Update(k * dt, force, &pose, nullptr);
    if (p.segment_index() == 1 && slide_start < 0) slide_start = k * dt;
    force = WallForce(pose.position_m, wall, K);
    if (slide_start > 0 && k * dt > slide_start + 2.0 && !p.finished())
      max_err_late = std::max(max_err_late, std::abs(force.z() - 0.5));
  }
  EXPECT_TRUE(p.finished());
  // Flat wall. During the first leg (the base rises 0.5 mm to path[0] in 0.25 s) the force drops;
  // afterwards the error decays with tau = 1 / (gain K) = F / (speed K) = 0.25 s, so 2 s after the
  // slide began (7 tau after the leg) it is below 0.5 N * exp(-7) = 0.46 mN.
  EXPECT_LT(max_err_late, 0.5 * std::exp(-7.0));
  EXPECT_NEAR(pose.position_m.x(), 0.020, 1e-15);
}

TEST(StylusScriptPlayer, SlideTargetFollowsThePathAtSpeed) {
  StylusScriptPlayer p;
  p.Reset(MustParse(R"({"schema": 1, "start": {"position": [0, 0, 0.01]}, "segments": [
    {"type": "slide", "path": [[0, 0, 0.01], [0.01, 0, 0.01], [0.01, 0.01, 0.01]], "speed": 0.01,
     "force": 0.5, "direction": [0, 0, -1]}]})"));
  // No contact: the offset grows at `speed` along -z, the base follows the polyline at 10 mm/s.
  core::Pose pose;
  for (int k = 1; k <= 2000; ++k) {
    const double t = k * 1e-3;
    p.Update(t, Eigen::Vector3d::Zero(), &pose, nullptr);
    const double sigma = std::min(0.02, 0.01 * t);
    const Eigen::Vector3d base = sigma <= 0.01 ? Eigen::Vector3d(sigma, 0, 0.01)
                                               : Eigen::Vector3d(0.01, sigma - 0.01, 0.01);
    EXPECT_LT((pose.position_m.head<2>() - base.head<2>()).norm(), 1e-15) << t;
    EXPECT_NEAR(pose.position_m.z(), 0.01 - 0.01 * std::min(t, 2.0), 1e-15) << t;
  }
  EXPECT_TRUE(p.finished());
  EXPECT_NEAR(p.end_time_s(), 2.0, 1e-15);
}

TEST(StylusScriptPlayer, SlideOnARampLagsByTheRegulatorsClosedForm) {
  // A flat path over a surface that rises by `slope` per metre of path: at 2 mm/s the surface
  // comes up at r = slope * speed, and the admittance law ds/dt = gain (F - f) follows a ramp only
  // with the steady error f - F = r / gain = slope F (gain = speed / F): 0.05 N for 0.5 N. The
  // discrete loop has the same steady state exactly (s_{k+1} - s_k = -r dt needs f_k constant).
  const double slope = 0.1, K = 1000.0, dt = 1e-3;
  StylusScriptPlayer p;
  p.Reset(MustParse(R"({"schema": 1, "start": {"position": [0, 0, 0.0095]}, "segments": [
    {"type": "slide", "path": [[0, 0, 0.0095], [0.02, 0, 0.0095]], "speed": 0.002, "force": 0.5,
     "direction": [0, 0, -1]}]})"));
  Eigen::Vector3d force = WallForce(Eigen::Vector3d(0, 0, 0.0095), 0.010, K, slope);
  core::Pose pose;
  for (int k = 1; k <= 8000; ++k) {
    p.Update(k * dt, force, &pose, nullptr);
    force = WallForce(pose.position_m, 0.010, K, slope);
  }
  // After 8 s (32 time constants of 1 / (gain K) = 0.25 s) the transient is e^-32 of 0.05 N.
  EXPECT_NEAR(force.z() - 0.5, slope * 0.5, 1e-9);
}

TEST(StylusScriptPlayer, PressTimeoutIsCountedAndEndsTheSegment) {
  StylusScriptPlayer p;
  p.Reset(MustParse(R"({"schema": 1, "start": {"position": [0, 0, 0.01]}, "segments": [
    {"type": "press", "direction": [0, 0, -1], "force": 0.5, "speed": 0.001, "hold": 1, "timeout": 0.5},
    {"type": "hold", "duration": 0.25}]})"));
  core::Pose pose;
  for (int k = 1; k <= 500; ++k) p.Update(k * 1e-3, Eigen::Vector3d::Zero(), &pose, nullptr);
  EXPECT_EQ(p.segment_index(), 1);  // ended at exactly t = timeout; the hold is skipped
  EXPECT_EQ(p.warnings().press_timeouts, 1);
  EXPECT_NEAR(pose.position_m.z(), 0.01 - 0.001 * 0.5, 1e-15);  // travelled speed * timeout
  for (int k = 501; k <= 800; ++k) p.Update(k * 1e-3, Eigen::Vector3d::Zero(), &pose, nullptr);
  EXPECT_TRUE(p.finished());
  EXPECT_NEAR(p.end_time_s(), 0.75, 1e-15);
}

TEST(StylusScriptPlayer, FaultSegmentIsActiveForItsDurationOnly) {
  StylusScriptPlayer p;
  // Binary-exact times so that the window [0.125, 0.1875) has no rounding at its ends.
  p.Reset(MustParse(R"({"schema": 1, "start": {"position": [0, 0, 0]}, "segments": [
    {"type": "hold", "duration": 0.125}, {"type": "fault", "kind": "nan_pose", "duration": 0.0625},
    {"type": "hold", "duration": 0.1}]})"));
  core::Pose pose;
  int active = 0;
  for (int k = 1; k <= 300; ++k) {
    ScriptFault f = ScriptFault::kNone;
    const double t = k / 1024.0;
    p.Update(t, Eigen::Vector3d::Zero(), &pose, &f);
    EXPECT_EQ(f, t >= 0.125 && t < 0.1875 ? ScriptFault::kNanPose : ScriptFault::kNone) << t;
    active += f == ScriptFault::kNanPose;
  }
  EXPECT_EQ(active, 64);  // 0.0625 s at 1024 Hz
}

TEST(StylusScriptPlayer, LargeTimeStepCrossesSeveralSegmentsInOneUpdate) {
  StylusScriptPlayer p;
  p.Reset(MustParse(kExample));
  core::Pose pose;
  p.Update(1000.0, Eigen::Vector3d::Zero(), &pose, nullptr);
  EXPECT_TRUE(p.finished());
  EXPECT_EQ(pose.position_m, Eigen::Vector3d(0, 0, 0.030));
  EXPECT_EQ(p.warnings().press_timeouts, 1);  // no force was ever felt
  // move 0.5 + hold 0.2 + press timeout 3 + slide (first leg from 12 - 15 mm up to 10 mm: 13 mm, then
  // 2 mm; 15 mm at 2 mm/s = 7.5 s) + move 0.5 + fault 0.01 = 11.71 s.
  EXPECT_NEAR(p.end_time_s(), 11.71, 1e-9);
}

TEST(StylusScriptPlayer, RepeatedRunsAreBitIdentical) {
  auto run = [](std::vector<double>* out) {
    StylusScriptPlayer p;
    p.Reset(MustParse(kPressScript));
    Eigen::Vector3d force = Eigen::Vector3d::Zero();
    core::Pose pose;
    for (int k = 1; k <= 6000; ++k) {
      p.Update(k * 1e-3, force, &pose, nullptr);
      force = WallForce(pose.position_m, 0.010, 800.0);
      out->insert(out->end(), pose.position_m.data(), pose.position_m.data() + 3);
    }
  };
  std::vector<double> a, b;
  run(&a);
  run(&b);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(double)), 0);
}

TEST(StylusScriptPlayer, UpdateAllocatesNothing) {
  StylusScriptPlayer p;
  p.Reset(MustParse(kExample));
  core::Pose pose;
  ScriptFault fault;
  Eigen::Vector3d force(0, 0, 0.2);
  const long n = test::CountAllocations([&] {
    for (int k = 1; k <= 20000; ++k) p.Update(k * 1e-3, force, &pose, &fault);
  });
  EXPECT_EQ(n, 0);
  EXPECT_TRUE(p.finished());
}

}  // namespace
}  // namespace pliant::haptics
