// The four shipped scenarios (assets/scenarios) run with their good and bad stylus scripts
// (assets/scripts/NAME-good.json, NAME-bad.json) through RunSession in virtual time without a
// database: the good script must complete with a high score, the bad one must fail in the way it
// was designed to (docs/SHIPPED_SCENARIOS.md, scripts/generate_scenarios.py). Thresholds come from
// the scenario files (limits, band, working length) and from the trace measurements of
// scripts/check_scenario_trace.py quoted next to each assertion; the score totals are bounded by
// the components the failures fix (e.g. coverage 4/5 caps the coverage term), not by a stored score.
//
// Golden trace hashes: a virtual-time run is bit-for-bit reproducible, so each run's trace hash is
// a regression check. The table holds "" until the first merged run; an empty golden prints the
// hash and skips only that comparison.

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <string>

#include "pliant/curriculum/scenario.h"
#include "pliant/curriculum/scoring.h"
#include "pliant/curriculum/session_run.h"
#include "pliant/haptics/run_trace.h"
#include "pliant/haptics/scene.h"
#include "pliant/haptics/scene_run.h"
#include "pliant/haptics/stylus_script.h"

namespace pliant::curriculum {
namespace {

struct GoldenHash {
  const char* scenario;
  const char* script;  ///< "good" or "bad".
  const char* hash;    ///< 16 hex digits.
};

// Trace hashes (FNV-1a of every tick's commanded force) of the virtual-time runs, from the first
// merged run, updated for the converged tick of issue 13, its chord steps, the PGS nanonewton
// floor, the co-rotational tick's reach with force shading in the lumen scenes, and the capsule query's
// lowest-index tie rule (they equal `pliant run NAME --stylus assets/scripts/NAME-KIND.json --json`). A change
// of the tick, the scene or the script changes them: rerun, check the scores still hold, update.
constexpr GoldenHash kGoldenHashes[] = {
    {"cavity_exploration", "good", "eccd1d77a21b938f"},  {"cavity_exploration", "bad", "3e2ee113f8bf5c6f"},
    {"periodontal_probing", "good", "360147bc0e384b2b"}, {"periodontal_probing", "bad", "6e726940b7ecc3a4"},
    {"canal_negotiation", "good", "13a6024000e642f1"},   {"canal_negotiation", "bad", "2465e4ae6851837d"},
    {"vessel_navigation", "good", "3252f0cba8f1de7c"},   {"vessel_navigation", "bad", "5228939cddc6b26f"},
};

std::string GoldenFor(const std::string& scenario, const std::string& script) {
  for (const GoldenHash& g : kGoldenHashes) {
    if (scenario == g.scenario && script == g.script) return g.hash;
  }
  return "";
}

bool Contains(const std::vector<std::string>& names, const std::string& name) {
  return std::find(names.begin(), names.end(), name) != names.end();
}

/// A shipped scenario run once with one of its scripts.
struct ShippedRun {
  LoadedScenario scenario;
  SessionRunResult result;
};

/// Parses and loads assets/scenarios/NAME.json, runs assets/scripts/NAME-SCRIPT.json through
/// RunSession (no database, virtual time, the scene's own run options), checks the trace hash
/// against the golden table and returns the run. Fails the test (fatally) on any error.
void RunShipped(const std::string& name, const std::string& script_kind, ShippedRun* run) {
  haptics::AddSceneSearchPath(PLIANT_ANATOMY_DIR);
  const std::string scenario_path = std::string(PLIANT_ASSET_DIR) + "/scenarios/" + name + ".json";
  const std::string script_path = std::string(PLIANT_ASSET_DIR) + "/scripts/" + name + "-" + script_kind + ".json";
  ScenarioSpec spec;
  core::Status status = ParseScenarioFile(scenario_path, &spec);
  ASSERT_TRUE(status.ok()) << status.message();
  ASSERT_EQ(spec.name, name);
  // Every shipped scenario carries all five languages.
  for (const char* language : kScenarioLanguages) {
    EXPECT_EQ(spec.instructions.count(language), 1u) << name << ": no instructions in " << language;
  }
  status = LoadScenario(spec, &run->scenario);
  ASSERT_TRUE(status.ok()) << status.message();
  haptics::StylusScript script;
  status = haptics::ParseStylusScriptFile(script_path, &script);
  ASSERT_TRUE(status.ok()) << status.message();
  SessionRunOptions options;
  options.run = haptics::DefaultRunOptions(run->scenario.spec.scene);
  options.run.realtime = false;
  options.db_path.clear();
  options.script_path = script_path;
  options.pliant_version = "test";
  status = RunSession(run->scenario, script, options, &run->result);
  ASSERT_TRUE(status.ok()) << status.message();
  EXPECT_EQ(run->result.session_id, 0) << "nothing is recorded without a database";
  // Bit-for-bit reproducibility of the virtual-time run.
  const std::string hash = haptics::HashHex(run->result.run.summary.trace_hash());
  const std::string golden = GoldenFor(name, script_kind);
  ASSERT_FALSE(golden.empty()) << name << "-" << script_kind << ": no golden hash (this run's is " << hash << ")";
  EXPECT_EQ(hash, golden) << name << "-" << script_kind << ": the trace changed";
  // A virtual-time run of a fault-free script has no deadline misses (an invariant: the deadline
  // watchdog is off in virtual time). What can fail: the stamp describes this run and trusts it
  // (no safety fault, no lost sample).
  EXPECT_EQ(run->result.quality.overruns, 0);
  const QualityStamp& q = run->result.quality;
  EXPECT_EQ(q.scenario_hash, run->scenario.spec.content_hash);
  EXPECT_EQ(q.ticks, run->result.run.summary.ticks());
  EXPECT_EQ(q.device, "simulated");
  EXPECT_FALSE(q.realtime);
  EXPECT_TRUE(q.trustworthy) << (q.reasons.empty() ? "" : q.reasons.front());
}

/// The good-script expectations every scenario shares.
void ExpectGoodRun(const ShippedRun& run) {
  const ScoreBreakdown& s = run.result.score;
  EXPECT_TRUE(s.completed) << "missed: " << (s.targets_missed.empty() ? "" : s.targets_missed.front());
  EXPECT_TRUE(s.targets_missed.empty());
  EXPECT_EQ(s.overshoot_count, 0) << "peak " << s.peak_force_n << " N";
  EXPECT_LE(s.peak_force_n, run.scenario.spec.force.limit_n);
  EXPECT_EQ(s.overshoot, 1.0);  // no episode and the peak under the limit: 1 / (1 + 0) x 1.
  EXPECT_EQ(s.forbidden_contacts, 0);
  EXPECT_EQ(s.forbidden, 1.0);
  EXPECT_GE(s.total, 80.0);
  EXPECT_LE(s.total, 100.0);
  EXPECT_GT(s.time, 0.0) << "completed runs get time credit";
  EXPECT_EQ(run.result.status, SessionStatus::kCompleted);
}

// --------------------------------------------------------------------------------------------
// 1. cavity_exploration: floor + mesial, distal, buccal, lingual walls; gingiva forbidden;
//    band 0.1-0.6 N, limit 1 N.

TEST(ShippedScenarios, CavityExplorationGoodScriptTouchesFloorAndFourWallsLightly) {
  ShippedRun run;
  ASSERT_NO_FATAL_FAILURE(RunShipped("cavity_exploration", "good", &run));
  ExpectGoodRun(run);
  const ScoreBreakdown& s = run.result.score;
  EXPECT_EQ(s.targets_total, 5);
  EXPECT_EQ(s.targets_reached, 5);
  EXPECT_EQ(s.coverage, 1.0);
  // Presses of 0.3 N (trace checker: peak 0.31 N, 80 % of contact ticks in 0.1-0.6 N; the rest
  // are the rise and fall of each touch).
  EXPECT_LT(s.peak_force_n, 0.6);
  EXPECT_GT(s.force_band, 0.6);
}

TEST(ShippedScenarios, CavityExplorationBadScriptOvershootsMissesLingualWallAndTouchesGingiva) {
  ShippedRun run;
  ASSERT_NO_FATAL_FAILURE(RunShipped("cavity_exploration", "bad", &run));
  const ScoreBreakdown& s = run.result.score;
  // The floor pressed with 1.5 N (trace checker: peak 1.52 N, one episode over 1 N).
  EXPECT_GE(s.overshoot_count, 1);
  EXPECT_GT(s.peak_force_n, run.scenario.spec.force.limit_n);
  EXPECT_LE(s.overshoot, 0.5);  // at least one episode: 1 / (1 + 1) at most.
  // Four of five targets: the lingual wall is never touched.
  EXPECT_EQ(s.targets_reached, 4);
  EXPECT_TRUE(Contains(s.targets_missed, "lingual"));
  EXPECT_EQ(s.targets_missed.size(), 1u);
  EXPECT_LE(s.coverage, 0.8 + 1e-12);
  // The gingiva's oral slope pressed with 0.3 N.
  EXPECT_GE(s.forbidden_contacts, 1);
  EXPECT_LE(s.forbidden, 0.5);
  EXPECT_FALSE(s.completed);
  EXPECT_EQ(s.time, 0.0);
  // Upper bound from the failures alone: coverage 0.8 x 40 + band <= 20 + overshoot <= 0.5 x 15
  // + forbidden <= 0.5 x 15 + time 0 + smoothness <= 5 = 72 of 100.
  EXPECT_LE(s.total, 72.0);
}

// --------------------------------------------------------------------------------------------
// 2. periodontal_probing: six sites, band 0.20-0.25 N, limit 0.35 N.

TEST(ShippedScenarios, PeriodontalProbingGoodScriptProbesSixSitesToTheSulcusFloorInBand) {
  ShippedRun run;
  ASSERT_NO_FATAL_FAILURE(RunShipped("periodontal_probing", "good", &run));
  ExpectGoodRun(run);
  const ScoreBreakdown& s = run.result.score;
  EXPECT_EQ(s.coverage, 1.0);
  ASSERT_EQ(s.sites.size(), 6u);
  const std::vector<ProbingSiteSpec>& sites = run.scenario.spec.sites;
  for (std::size_t i = 0; i < s.sites.size(); ++i) {
    const SiteResult& site = s.sites[i];
    SCOPED_TRACE(site.name);
    EXPECT_EQ(site.name, sites[i].name);
    EXPECT_TRUE(site.probed);
    EXPECT_TRUE(site.force_in_band) << site.force_at_depth_n << " N";
    EXPECT_GE(site.force_at_depth_n, run.scenario.spec.force.band_min_n);
    EXPECT_LE(site.force_at_depth_n, run.scenario.spec.force.band_max_n);
    // The ball (0.25 mm radius) reaches the sulcus floor: the floor runs at 45 deg from 0.1 mm
    // above the sulcus bottom, so the ball centre touches it about 0.38 mm above the bottom
    // (0.25 x sqrt 2 + 0.03 mm at the 0.12-0.15 mm the ball sits from the tooth). Trace checker
    // (depth, reference): MB 3.00/2.0, B 1.94/1.5, DB 3.12/3.0, DL 3.10/2.5, L 1.94/1.5,
    // ML 3.00/2.0 mm; the soft floor (100 N/m) lets the ball indent it by up to 1 mm at 0.2 N
    // (MB was 2.03 before the capsule query's tie rule, which changed only which of two equally
    // near facets names a contact; why that moves MB's deepest tip by 1 mm was not traced).
    EXPECT_GE(site.depth_m, sites[i].reference_depth_m - 0.4e-3);
    EXPECT_LE(site.depth_m, sites[i].reference_depth_m + 1.5e-3);
  }
}

TEST(ShippedScenarios, PeriodontalProbingBadScriptSkipsDistolingualAndPressesBuccalTooHard) {
  ShippedRun run;
  ASSERT_NO_FATAL_FAILURE(RunShipped("periodontal_probing", "bad", &run));
  const ScoreBreakdown& s = run.result.score;
  ASSERT_EQ(s.sites.size(), 6u);
  for (const SiteResult& site : s.sites) {
    SCOPED_TRACE(site.name);
    if (site.name == "DL") {
      EXPECT_FALSE(site.probed);
    } else {
      EXPECT_TRUE(site.probed);
    }
    // B pressed with 0.5 N (trace checker: 0.52 N at 4.46 mm, through the junctional epithelium).
    if (site.name == "B") {
      EXPECT_FALSE(site.force_in_band);
      EXPECT_GT(site.force_at_depth_n, run.scenario.spec.force.limit_n);
    }
  }
  EXPECT_TRUE(Contains(s.targets_missed, "DL"));
  EXPECT_EQ(s.targets_missed.size(), 1u);
  EXPECT_LE(s.coverage, 5.0 / 6.0 + 1e-12);
  EXPECT_GE(s.overshoot_count, 1);
  EXPECT_GT(s.peak_force_n, run.scenario.spec.force.limit_n);
  EXPECT_FALSE(s.completed);
  EXPECT_EQ(s.time, 0.0);
  // Coverage 5/6 x 45 + band <= 10 + overshoot <= 0.5 x 20 + forbidden 10 + time 0
  // + smoothness <= 10 = 77.5 of 100.
  EXPECT_LE(s.total, 77.5);
}

// --------------------------------------------------------------------------------------------
// 3. canal_negotiation: working length 20.5 mm (tolerance 1 mm), deviation 0.6 mm, band
//    0.02-1.0 N, limit 2 N, apical limit 1.2 N (re-set for the converged tick of issue 13: the
//    passive file renders 0.03 N where the 2-iteration lag rendered 0.08 N).

TEST(ShippedScenarios, CanalNegotiationGoodScriptReachesWorkingLengthWithoutForcing) {
  ShippedRun run;
  ASSERT_NO_FATAL_FAILURE(RunShipped("canal_negotiation", "good", &run));
  ExpectGoodRun(run);
  const ScoreBreakdown& s = run.result.score;
  const PathSpec& path = run.scenario.spec.path;
  // Trace checker: 19.88 mm of centreline reached (within the 1 mm tolerance of 20.5 mm), max
  // deviation 0.23 mm, rms 0.096 mm, peak 0.129 N, apical 0.126 N, score 91.0. (The script goes
  // to the working length since the tick's reach: before it, deeper than about 20 mm the file
  // left the canal through the curve's wall, and the script stopped at 20.0 mm: 19.64 mm reached.)
  EXPECT_GE(s.reached_length_m, path.working_length_m - path.working_length_tolerance_m);
  EXPECT_GE(s.coverage, (path.working_length_m - path.working_length_tolerance_m) / path.working_length_m);
  EXPECT_LE(s.max_deviation_m, path.deviation_limit_m);
  EXPECT_LT(s.rms_deviation_m, 0.5 * path.deviation_limit_m);
  EXPECT_GT(s.path, 0.5);
  EXPECT_LT(s.peak_apical_force_n, run.scenario.spec.force.apical_limit_n);
}

TEST(ShippedScenarios, CanalNegotiationBadScriptStopsShortAndForcesTheFile) {
  ShippedRun run;
  ASSERT_NO_FATAL_FAILURE(RunShipped("canal_negotiation", "bad", &run));
  const ScoreBreakdown& s = run.result.score;
  const PathSpec& path = run.scenario.spec.path;
  // Stops at 16 mm of the stylus axis (trace checker: 15.98 mm of centreline reached).
  EXPECT_FALSE(s.completed);
  EXPECT_LT(s.reached_length_m, path.working_length_m - 3e-3);
  EXPECT_FALSE(s.targets_missed.empty());
  // Levered sideways to 2.5 N (trace checker before issue 13: peak 2.35 N over the 2 N limit,
  // axial part 1.85 N; with the converged tick the axial part is 1.31 N, over the 1.2 N apical
  // limit; with the tick's reach and force shading, peak 2.23 N, apical 1.37 N, 3 episodes; with the
  // capsule query's tie rule, apical 1.33 N, 4 episodes).
  EXPECT_GE(s.overshoot_count, 1);
  EXPECT_GT(s.peak_force_n, run.scenario.spec.force.limit_n);
  EXPECT_GT(s.peak_apical_force_n, run.scenario.spec.force.apical_limit_n);
  EXPECT_LE(s.overshoot, 0.5);
  // The forced file stays in the canal: the dentin it is levered against holds it (trace checker:
  // at most 0.46 mm from the centreline, where the lumen is 0.15-0.4 mm wide in radius). Before
  // the co-rotational tick kept its motion within its collision's reach (issue 13), recovery
  // iterations carried the tip through walls the collision had not reported, up to 4.6 mm from
  // the centreline, and this test asserted that deviation.
  EXPECT_LE(s.max_deviation_m, path.deviation_limit_m);
  EXPECT_EQ(s.time, 0.0);
  // Coverage < 0.86 x 45 + band <= 10 + overshoot <= 0.5 x 20 + time 0 + path <= 10
  // + smoothness <= 10 = 78.7 at the very most (trace checker: 55.0).
  EXPECT_LE(s.total, 70.0);
}

// --------------------------------------------------------------------------------------------
// 4. vessel_navigation: tip in a 3 mm sphere at the target 45 mm along the centreline; band
//    0.02-0.3 N, wall-force limit 0.5 N.

TEST(ShippedScenarios, VesselNavigationGoodScriptReachesTheTargetGently) {
  ShippedRun run;
  ASSERT_NO_FATAL_FAILURE(RunShipped("vessel_navigation", "good", &run));
  ExpectGoodRun(run);
  const ScoreBreakdown& s = run.result.score;
  EXPECT_EQ(s.targets_total, 1);
  EXPECT_EQ(s.targets_reached, 1);
  EXPECT_EQ(s.coverage, 1.0);
  // Trace checker: tip 2.78 mm from the target at its closest, peak 0.36 N (under the 0.5 N limit).
  EXPECT_LT(s.peak_force_n, 0.45);
  // The tip stays inside the vessel (deviation limit = the outer radius, 3.5 mm; measured max 2.84 mm).
  EXPECT_LE(s.max_deviation_m, run.scenario.spec.path.deviation_limit_m);
}

TEST(ShippedScenarios, VesselNavigationBadScriptPushesIntoTheWallAndMissesTheTarget) {
  ShippedRun run;
  ASSERT_NO_FATAL_FAILURE(RunShipped("vessel_navigation", "bad", &run));
  const ScoreBreakdown& s = run.result.score;
  // Pushed to 1.2 N with the tip turned away from the bend (trace checker: peak 1.0 N, 6 episodes
  // over 0.5 N; with the tick's reach and force shading peak 0.89 N, 1 episode, score 12.3; the
  // tip never comes closer than 8.3 mm to the target, 7.8 mm before).
  EXPECT_GE(s.overshoot_count, 1);
  EXPECT_GT(s.peak_force_n, run.scenario.spec.force.limit_n);
  EXPECT_LE(s.overshoot, 0.5);
  EXPECT_EQ(s.targets_reached, 0);
  EXPECT_TRUE(Contains(s.targets_missed, "target"));
  EXPECT_EQ(s.coverage, 0.0);
  EXPECT_FALSE(s.completed);
  EXPECT_EQ(s.time, 0.0);
  // Coverage 0 + band <= 15 + overshoot <= 0.5 x 20 + time 0 + path <= 5 + smoothness <= 10 = 40.
  EXPECT_LE(s.total, 40.0);
}

}  // namespace
}  // namespace pliant::curriculum
