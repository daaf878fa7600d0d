// `pliant tune` as a real process on a short slice of cavity_molar (its demo script's first 2 s:
// 1.5 s of approach, then the press): the converged reference reproduces itself exactly, its
// convergence (without friction) ends with a change under 1 %, the reference runs with the
// scene's friction and its friction path change is reported, every error is >= 0, the Pareto front is
// non-dominated, --write stores the cheapest option (by p99) meeting the target in a scene that parses,
// --plot writes a PNG, and bad flags exit 2 naming the flag. The library (app/tune.h) directly:
// the physical bound's formula, the front and the choice on made-up rows, the scene text rewrite.

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "cli_test.h"
#include "pliant/haptics/scene.h"
#include "tune.h"

namespace pliant::test {
namespace {

namespace fs = std::filesystem;

constexpr const char* kSliceTicks = "2000";

class TuneCommand : public CliTest {
 protected:
  RunResult Pliant(const std::vector<std::string>& args) { return RunExe(PLIANT_EXE, args); }
  // A copy of a shipped scene in the test directory (its meshes are "@anatomy/" references).
  std::string CopyScene(const std::string& name) {
    const std::string file = name + ".json";
    fs::copy_file(fs::path(PLIANT_ASSET_DIR) / "scenes" / file, dir_ / file);
    return file;
  }
  // cavity_molar as it shipped before `pliant tune --write` chose its settings: the instrument's
  // 24 elements and the exact query. The reference's doubling starts at the scene's count, and on
  // the short slices here it converges from 24 (24 ... 768) but not from the tuned 16 (16 ... 800:
  // 2.9 % at the cap), a property of the slice, not of the command.
  std::string CopyUntunedMolar() {
    const std::string file = CopyScene("cavity_molar");
    std::string text = ReadAll(dir_ / file);
    for (const std::string& key : {std::string("    \"elements\": 16,\n"),
                                   std::string("    \"collision\": \"distance_field\",\n")}) {
      const std::size_t at = text.find(key);
      EXPECT_NE(at, std::string::npos) << key;
      if (at != std::string::npos) text.erase(at, key.size());
    }
    std::ofstream(dir_ / file, std::ios::binary | std::ios::trunc) << text;
    return file;
  }
};

// Row a dominates row b in (p99 cost, rms error).
bool Dominates(const nlohmann::json& a, const nlohmann::json& b) {
  const auto ca = a["tick_cost"]["p99_ns"].get<std::int64_t>(), cb = b["tick_cost"]["p99_ns"].get<std::int64_t>();
  const double ea = a["rms_force_error"].get<double>(), eb = b["rms_force_error"].get<double>();
  return ca <= cb && ea <= eb && (ca < cb || ea < eb);
}

bool Eligible(const nlohmann::json& row) {
  return !row.contains("error") && row["finite"].get<bool>() && !row["out_of_bound"].get<bool>();
}

TEST_F(TuneCommand, ShortSliceOfCavityMolarMeasuredWrittenAndPlotted) {
  const std::string scene = CopyUntunedMolar();
  const std::string original = ReadAll(dir_ / scene);
  // Target 25 %: no option of the grid (<= 40 elements, h >= 0.68 mm > P) meets 5 % against a
  // reference that must reach h <= P / 2; the write path is what is tested here.
  const RunResult r = Pliant({"tune", scene, "--stylus", "cavity_molar", "--max-ticks", kSliceTicks, "--json",
                              "--plot", "front.png", "--write", "--target", "0.25"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["scene"], "cavity_molar");
  EXPECT_EQ(j["ticks"], 2000);
  const double target = j["target"]["rms_force_error"].get<double>();
  EXPECT_EQ(target, 0.25);

  // The scene's own option (the shipped file: its elements start the doubling).
  haptics::SceneSpec shipped;
  ASSERT_TRUE(haptics::ParseSceneText(original, scene, PLIANT_ASSET_DIR, &shipped).ok());
  const app::TuneOption own = app::SceneOption(shipped);

  // 1. The reference: doubled from the scene's elements until the force without friction changed
  // < 1 %; then the scene with its friction at that count.
  const nlohmann::json& ref = j["reference"];
  ASSERT_TRUE(ref["converged"].get<bool>()) << ref["note"];
  const nlohmann::json& seq = ref["sequence"];
  ASSERT_GE(seq.size(), 2u);
  EXPECT_EQ(seq[0]["elements"], std::max(own.elements, app::MinimumElements(shipped.instrument.rod)));
  EXPECT_TRUE(seq[0]["change"].is_null());
  EXPECT_TRUE(ref["frictionless_sequence"].get<bool>()) << "the crown has friction (mu_s 0.2)";
  EXPECT_EQ(ref["friction_compare_elements"], seq[seq.size() - 2]["elements"]);
  EXPECT_GE(ref["friction_change"].get<double>(), 0.0);
  EXPECT_LE(ref["friction_change"].get<double>(), 0.5 * target) << "--write succeeded: the reference resolves";
  EXPECT_NE(ref["rms_force_n"].get<double>(), seq.back()["rms_force_n"].get<double>())
      << "the reference runs with the scene's friction, the doubling without";
  for (std::size_t i = 1; i < seq.size(); ++i) {
    EXPECT_EQ(seq[i]["elements"].get<int>(),
              std::min(2 * seq[i - 1]["elements"].get<int>(), app::kMaxReferenceElements));
    EXPECT_FALSE(seq[i].contains("error")) << seq[i].dump();
    EXPECT_EQ(seq[i]["change"].get<double>(),
              std::max(seq[i]["rms_change"].get<double>(), seq[i]["peak_change"].get<double>()));
  }
  EXPECT_LT(seq.back()["change"].get<double>(), 0.01);
  // Converged across a doubling, not across a step the cap shortened (768 -> 800 changes a
  // fraction of the error a doubling shows; app/tune.h).
  EXPECT_EQ(seq.back()["elements"].get<int>(), 2 * seq[seq.size() - 2]["elements"].get<int>());
  // Converged only once the elements are shorter than half the 0.5 mm contact patch; every
  // earlier level changed by >= 1 % or was still longer.
  const double rod_length = j["bound"]["rod_length_m"].get<double>();
  EXPECT_LE(rod_length / seq.back()["elements"].get<double>(), 0.25e-3);
  for (std::size_t i = 1; i + 1 < seq.size(); ++i) {
    EXPECT_TRUE(seq[i]["change"].get<double>() >= 0.01 ||
                rod_length / seq[i]["elements"].get<double>() > 0.25e-3)
        << seq[i].dump();
  }
  EXPECT_EQ(ref["elements"], seq.back()["elements"]);
  EXPECT_EQ(ref["model"], "corotational");
  EXPECT_EQ(ref["collide_every"], 1);
  EXPECT_EQ(ref["refactor_every"], 1);
  EXPECT_GT(ref["contact_ticks"].get<int>(), 100) << "the slice must press, or every error is 0";
  EXPECT_GT(ref["rms_force_n"].get<double>(), 0.05);

  // 2. The rows: the reference (the full-update co-rotational option at its elements) has error
  // exactly 0 (its own poses replayed: determinism); every error is finite and >= 0.
  const nlohmann::json& rows = j["options"];
  // {16, 20, 40} + the scene's 24 x (3 linear + 27 co-rotational, + 2 distance field for the
  // standard counts) + the reference
  ASSERT_GE(rows.size(), 60u);
  int references = 0, currents = 0, inexact = 0;
  for (const nlohmann::json& row : rows) {
    SCOPED_TRACE(row.dump());
    ASSERT_FALSE(row.contains("error"));
    ASSERT_TRUE(Eligible(row)) << "cavity_molar's options stay within the physical bound";
    EXPECT_GE(row["rms_force_error"].get<double>(), 0.0);
    EXPECT_GE(row["max_force_error"].get<double>(), row["rms_force_error"].get<double>());
    EXPECT_GT(row["tick_cost"]["p50_ns"].get<std::int64_t>(), 0);
    EXPECT_GE(row["tick_cost"]["p99_ns"].get<std::int64_t>(), row["tick_cost"]["p50_ns"].get<std::int64_t>());
    EXPECT_LT(row["max_bound_ratio"].get<double>(), 1.0);
    if (row["reference"].get<bool>()) {
      ++references;
      EXPECT_EQ(row["elements"], ref["elements"]);
      EXPECT_EQ(row["model"], "corotational");
      EXPECT_EQ(row["collide_every"], 1);
      EXPECT_EQ(row["refactor_every"], 1);
      EXPECT_EQ(row["rms_force_error"].get<double>(), 0.0);
      EXPECT_EQ(row["max_force_error"].get<double>(), 0.0);
      EXPECT_EQ(row["peak_force_error"].get<double>(), 0.0);
    }
    if (row["current"].get<bool>()) {
      ++currents;
      EXPECT_EQ(row["model"], core::ToolModelKindName(own.model));
      EXPECT_EQ(row["elements"], own.elements);
      EXPECT_EQ(row["collide_every"], own.collide_every);
    }
    inexact += row["rms_force_error"].get<double>() > 0.0;
  }
  EXPECT_EQ(references, 1);
  EXPECT_EQ(currents, 1);
  EXPECT_GE(inexact, 10) << "coarser options differ from the reference";

  // 3. The front: exactly the eligible rows nobody dominates, by increasing cost.
  std::vector<int> front = j["pareto"].get<std::vector<int>>();
  ASSERT_FALSE(front.empty());
  for (std::size_t i = 0; i < rows.size(); ++i) {
    bool dominated = false;
    for (std::size_t k = 0; k < rows.size(); ++k) dominated = dominated || (k != i && Dominates(rows[k], rows[i]));
    const bool on = std::find(front.begin(), front.end(), static_cast<int>(i)) != front.end();
    EXPECT_EQ(on, !dominated) << "row " << i;
    EXPECT_EQ(rows[i]["pareto"].get<bool>(), on) << "row " << i;
  }
  for (std::size_t k = 1; k < front.size(); ++k) {
    EXPECT_LE(rows[front[k - 1]]["tick_cost"]["p99_ns"].get<std::int64_t>(),
              rows[front[k]]["tick_cost"]["p99_ns"].get<std::int64_t>());
  }

  // 4. The choice: the cheapest row meeting the target within the servo period, on the front.
  ASSERT_TRUE(j["chosen"].is_number_integer());
  const int chosen = j["chosen"].get<int>();
  const nlohmann::json& c = rows[chosen];
  EXPECT_TRUE(c["chosen"].get<bool>());
  EXPECT_TRUE(c["meets_target"].get<bool>());
  EXPECT_LE(c["rms_force_error"].get<double>(), target);
  EXPECT_LE(c["p99_fraction_of_tick"].get<double>(), 1.0);
  EXPECT_TRUE(c["pareto"].get<bool>());
  for (const nlohmann::json& row : rows) {
    if (row["rms_force_error"].get<double>() <= target && row["p99_fraction_of_tick"].get<double>() <= 1.0) {
      EXPECT_GE(row["tick_cost"]["p99_ns"].get<std::int64_t>(), c["tick_cost"]["p99_ns"].get<std::int64_t>());
    }
  }

  // 5. The written scene parses, holds the chosen option and the measurement, and keeps every
  // other key (and the text before "simulation") as it was.
  EXPECT_EQ(j["written"], scene);
  haptics::SceneSpec spec;
  const core::Status st = haptics::ParseSceneFile((dir_ / scene).string(), &spec);
  ASSERT_TRUE(st.ok()) << st.message();
  EXPECT_EQ(core::ToolModelKindName(spec.simulation.model), c["model"].get<std::string>());
  EXPECT_EQ(spec.simulation.elements, c["elements"].get<int>());
  EXPECT_EQ(spec.simulation.collide_every, c["collide_every"].get<int>());
  EXPECT_EQ(core::CollisionMethodName(spec.simulation.collision), c["collision"].get<std::string>());
  if (c["model"] == "corotational") {
    EXPECT_EQ(spec.simulation.refactor_every, c["refactor_every"].get<int>());
    EXPECT_EQ(spec.simulation.newton_iterations, c["newton_iterations"].get<int>());
  }
  EXPECT_EQ(spec.accuracy.rms_force_error, target);
  EXPECT_LE(spec.accuracy.measured_rms_force_error, spec.accuracy.rms_force_error) << "meets the target, as measured";
  EXPECT_NEAR(spec.accuracy.measured_rms_force_error, c["rms_force_error"].get<double>(),
              1e-3 * c["rms_force_error"].get<double>());
  EXPECT_NEAR(spec.accuracy.measured_tick_p50_us, 1e-3 * c["tick_cost"]["p50_ns"].get<double>(), 0.05);
  EXPECT_NEAR(spec.accuracy.measured_tick_p99_us, 1e-3 * c["tick_cost"]["p99_ns"].get<double>(),
              1e-3 * spec.accuracy.measured_tick_p99_us);
  EXPECT_EQ(spec.accuracy.reference_elements, ref["elements"].get<int>());
  EXPECT_NE(spec.accuracy.tuned.find("pliant tune"), std::string::npos) << spec.accuracy.tuned;
  const std::string written = ReadAll(dir_ / scene);
  const std::size_t at = original.find("\"simulation\"");
  ASSERT_NE(at, std::string::npos);
  EXPECT_EQ(written.substr(0, at), original.substr(0, at)) << "the layout before simulation is kept";
  nlohmann::ordered_json a = nlohmann::ordered_json::parse(original), b = nlohmann::ordered_json::parse(written);
  for (const char* key : {"margin", "max_contacts", "filter", "solver", "scheme", "tangential_stiffness_ratio"})
    EXPECT_EQ(a["simulation"][key], b["simulation"][key]) << key;
  a.erase("simulation");
  b.erase("simulation");
  EXPECT_EQ(a, b);
  for (const std::string& f : Files()) EXPECT_EQ(f.find(".tmp"), std::string::npos) << f;

  // 6. The plot.
  EXPECT_EQ(j["plot"], "front.png");
  const cv::Mat png = cv::imread((dir_ / "front.png").string());
  ASSERT_FALSE(png.empty());
  EXPECT_EQ(png.cols, 1000);
  EXPECT_EQ(png.rows, 560);
}

TEST_F(TuneCommand, TextReportNamesTheReferenceTheFrontAndTheChoice) {
  const std::string scene = CopyUntunedMolar();
  const RunResult r = Pliant({"tune", scene, "--stylus", "cavity_molar", "--max-ticks", "1800", "--target", "0.25"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* want : {"reference:", "(converged)", "physical bound", "Pareto front", "chosen (cheapest",
                           "the scene's current option"}) {
    EXPECT_NE(r.out.find(want), std::string::npos) << want << "\n" << r.out;
  }
}

TEST_F(TuneCommand, BadFlagsExitTwoNamingTheFlag) {
  const std::string scene = CopyUntunedMolar();
  struct Case {
    std::vector<std::string> args;
    std::string want;
  };
  const std::vector<Case> cases = {
      {{"tune"}, "missing SCENE"},
      {{"tune", scene, "--max-ticks", "0"}, "--max-ticks"},
      {{"tune", scene, "--max-ticks", "x"}, "--max-ticks"},
      {{"tune", scene, "--seconds", "-1"}, "--seconds"},
      {{"tune", scene, "--seconds", "1", "--max-ticks", "5"}, "exclude each other"},
      {{"tune", scene, "--runs", "0"}, "--runs"},
      {{"tune", scene, "--target", "0"}, "--target"},
      {{"tune", scene, "--target", "1.5"}, "--target"},
      {{"tune", scene, "--plot", "front.jpg"}, "--plot"},
      {{"tune", scene, "--plot", "no/such/dir/front.png"}, "--plot"},
      {{"tune", scene, "--plot"}, "--plot needs a value"},
      {{"tune", scene, "--frobnicate"}, "--frobnicate"},
      {{"tune", scene, "--stylus", "no_such_script.json"}, "no_such_script.json"},
      {{"tune", "no_such_scene.json"}, "no_such_scene.json"},
      {{"tune", scene, scene}, "more than one SCENE"},
  };
  for (const Case& k : cases) {
    const RunResult r = Pliant(k.args);
    SCOPED_TRACE(k.args.size() > 2 ? k.args[2] : k.args.back());
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_NE(r.err.find(k.want), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << "one line: " << r.err;
    EXPECT_TRUE(r.out.empty()) << r.out;
  }
  // A scenario is not a scene: the message names the scene to tune.
  const RunResult s = Pliant({"tune", (fs::path(PLIANT_ASSET_DIR) / "scenarios" / "cavity_exploration.json").string()});
  EXPECT_EQ(s.exit_code, 2);
  EXPECT_NE(s.err.find("tune its scene"), std::string::npos) << s.err;
  // --help.
  const RunResult h = Pliant({"tune", "--help"});
  EXPECT_EQ(h.exit_code, 0);
  EXPECT_NE(h.out.find("usage: pliant tune SCENE"), std::string::npos);
}

TEST_F(TuneCommand, SceneAccuracyBlockIsValidated) {
  // The shipped scene without an accuracy block (should pliant tune --write have stored one).
  const std::string shipped = ReadAll(fs::path(PLIANT_ASSET_DIR) / "scenes" / "cavity_molar.json");
  nlohmann::ordered_json plain = nlohmann::ordered_json::parse(shipped);
  plain["simulation"].erase("accuracy");
  const std::string original = plain.dump(2);
  const std::string anchor = "\"simulation\": {";
  ASSERT_NE(original.find(anchor), std::string::npos);
  auto with = [&](const std::string& accuracy) {
    std::string text = original;
    text.insert(text.find(anchor) + anchor.size(), "\n    \"accuracy\": " + accuracy + ",");
    return text;
  };
  struct Case {
    std::string accuracy, want;
  };
  for (const Case& k : std::vector<Case>{
           {"{\"rms_force_error\": 0}", "simulation.accuracy.rms_force_error must be a finite number in (0, 1]"},
           {"{\"rms_force_error\": 1.5}", "simulation.accuracy.rms_force_error must be a finite number in (0, 1]"},
           {"{\"rms_force_error\": \"5%\"}", "simulation.accuracy.rms_force_error"},
           {"{\"measured_rms_force_error\": -0.1}", "simulation.accuracy.measured_rms_force_error must be a finite number >= 0"},
           {"{\"measured_tick_p50_us\": -3}", "simulation.accuracy.measured_tick_p50_us"},
           {"{\"measured_tick_p99_us\": -3}", "simulation.accuracy.measured_tick_p99_us"},
           {"{\"reference_elements\": 0}", "simulation.accuracy.reference_elements"},
           {"{\"tuned\": 5}", "simulation.accuracy.tuned must be a string"},
           {"{\"rms_error\": 0.05}", "unknown key simulation.accuracy.rms_error"},
           {"0.05", "simulation.accuracy must be an object"}}) {
    SCOPED_TRACE(k.accuracy);
    haptics::SceneSpec spec;
    const core::Status st = haptics::ParseSceneText(with(k.accuracy), "s.json", PLIANT_ASSET_DIR, &spec);
    ASSERT_FALSE(st.ok());
    EXPECT_NE(st.message().find(k.want), std::string::npos) << st.message();
    EXPECT_EQ(st.message().rfind("s.json:", 0), 0u) << st.message();  // file and line
  }
  // Valid: the target and every measured field; absent: the 5 % default and NaN measurements.
  haptics::SceneSpec spec;
  core::Status st = haptics::ParseSceneText(
      with("{\"rms_force_error\": 0.02, \"measured_rms_force_error\": 0.013, \"measured_tick_p50_us\": 3.5, "
           "\"measured_tick_p99_us\": 17.25, "
           "\"reference_elements\": 48, \"tuned\": \"today\"}"),
      "s.json", PLIANT_ASSET_DIR, &spec);
  ASSERT_TRUE(st.ok()) << st.message();
  EXPECT_EQ(spec.accuracy.rms_force_error, 0.02);
  EXPECT_EQ(spec.accuracy.measured_rms_force_error, 0.013);
  EXPECT_EQ(spec.accuracy.measured_tick_p50_us, 3.5);
  EXPECT_EQ(spec.accuracy.measured_tick_p99_us, 17.25);
  EXPECT_EQ(spec.accuracy.reference_elements, 48);
  EXPECT_EQ(spec.accuracy.tuned, "today");
  st = haptics::ParseSceneText(original, "s.json", PLIANT_ASSET_DIR, &spec);
  ASSERT_TRUE(st.ok()) << st.message();
  EXPECT_EQ(spec.accuracy.rms_force_error, 0.05);
  EXPECT_TRUE(std::isnan(spec.accuracy.measured_rms_force_error));
  EXPECT_EQ(spec.accuracy.reference_elements, 0);
}

// ---- The library ------------------------------------------------------------------------------

app::TuneRow Row(std::int64_t cost_ns, double error, bool eligible = true) {
  app::TuneRow r;
  r.tick_cost_p50_ns = cost_ns;
  r.tick_cost_p99_ns = 3 * cost_ns;
  r.rms_force_error = error;
  r.out_of_bound = !eligible;
  return r;
}

TEST(TuneLibrary, ParetoFrontAndChoiceOnMadeUpRows) {
  // 0 cheap and poor, 1 dominated by 2, 2 mid, 3 dear and exact, 4 cheapest but diverged,
  // 5 a tie with 2 (same cost and error: neither dominates).
  const std::vector<app::TuneRow> rows = {Row(10, 0.08), Row(30, 0.05), Row(20, 0.03),
                                          Row(90, 0.0),  Row(5, 0.001, false), Row(20, 0.03)};
  EXPECT_EQ(app::ParetoFront(rows), (std::vector<int>{0, 2, 5, 3}));
  EXPECT_EQ(app::ChooseRow(rows, 0.05), 2);   // the cheapest within 5 % (not the diverged 4)
  EXPECT_EQ(app::ChooseRow(rows, 0.1), 0);
  EXPECT_EQ(app::ChooseRow(rows, 1e-4), 3);
  EXPECT_EQ(app::ChooseRow({Row(5, 0.5)}, 0.05), -1);
  // An option over the servo period is never chosen, however exact.
  std::vector<app::TuneRow> slow = rows;
  slow[3].p99_fraction_of_tick = 3.0;
  EXPECT_EQ(app::ChooseRow(slow, 1e-4), -1);
  EXPECT_EQ(app::ChooseRow(slow, 0.05), 2);
  slow[3].p99_fraction_of_tick = 1.0;
  EXPECT_EQ(app::ChooseRow(slow, 1e-4), 3);
  // p50 and p99 disagree (the rows above keep p99 = 3 p50, so their order is the same by
  // either): 0 has the lower median, 1 the lower worst case; the servo's choice and the front
  // are by p99. 2 ties 1's p99 with a higher p50 and the same error: 1 is chosen.
  std::vector<app::TuneRow> spiky = {Row(10, 0.03), Row(20, 0.03), Row(25, 0.03)};
  spiky[0].tick_cost_p99_ns = 100;
  spiky[1].tick_cost_p99_ns = 40;
  spiky[2].tick_cost_p99_ns = 40;
  EXPECT_EQ(app::ChooseRow(spiky, 0.05), 1);
  // 0 is dominated by p99; 1 and 2 tie in (p99, error), so neither dominates (as 2 and 5 above).
  EXPECT_EQ(app::ParetoFront(spiky), (std::vector<int>{1, 2}));
}

TEST(TuneLibrary, StandardOptionsAndNormalization) {
  const std::vector<app::TuneOption> o = app::StandardTuneOptions(16);
  // {16, 20, 40} x (linear x 3 collide + co-rotational x 27 + the distance field with each model)
  EXPECT_EQ(o.size(), 3u * (3 + 27 + 2));
  const std::vector<app::TuneOption> straight = app::StandardTuneOptions(1);
  EXPECT_EQ(straight.size(), 4u * 32);  // {1, 10, 20, 40}
  int field = 0;
  for (const app::TuneOption& x : o) field += x.collision == core::CollisionMethod::kDistanceField;
  EXPECT_EQ(field, 6);
  for (const app::TuneOption& x : o) {
    if (x.model == core::ToolModelKind::kLinear) {
      EXPECT_EQ(x, app::Normalized(x));
    }
  }
  app::TuneOption lin{20, core::ToolModelKind::kLinear, 5, 2, 3};
  EXPECT_EQ(app::Normalized(lin).refactor_every, 1);
  EXPECT_EQ(app::Normalized(lin).newton_iterations, 2);
  EXPECT_EQ(app::TuneOptionText({48, core::ToolModelKind::kCorotational, 1, 1, 8}),
            "corotational 48 el, collide 1, refactor 1, newton 8");
  EXPECT_EQ(app::TuneOptionText({16, core::ToolModelKind::kCorotational, 1, 1, 2,
                                 core::CollisionMethod::kDistanceField}),
            "corotational 16 el, collide 1, refactor 1, newton 2, distance field");
}

TEST(TuneLibrary, PhysicalForceBoundOfCavityMolar) {
  haptics::SceneSpec spec;
  ASSERT_TRUE(haptics::ParseSceneFile((fs::path(PLIANT_ASSET_DIR) / "scenes" / "cavity_molar.json").string(), &spec).ok());
  haptics::LoadedScene scene;
  ASSERT_TRUE(haptics::LoadScene(spec, &scene).ok());
  const app::ContactForceBound b = app::ContactBound(scene);
  // The explorer: 1.2 mm shank, 26.96 mm of polyline (docs/SCENES.md); enamel 1400 N/m (passive
  // at 1 kHz: kept), 0.02 N s/m, mu_s 0.2.
  EXPECT_DOUBLE_EQ(b.diameter_m, 1.2e-3);
  EXPECT_NEAR(b.rod_length_m, 26.96e-3, 0.01e-3);
  EXPECT_DOUBLE_EQ(b.depth_m, b.rod_length_m + 0.6e-3);
  EXPECT_EQ(b.object, "crown");
  EXPECT_EQ(b.stiffness_n_per_m, 1400.0);
  EXPECT_EQ(b.damping_n_s_per_m, 0.02);
  const double want = std::sqrt(1.0 + 0.2 * 0.2) * (1400.0 + 0.02 * 1000.0) * b.depth_m;
  EXPECT_NEAR(b.per_contact_n, want, 1e-12);
  EXPECT_NEAR(app::PhysicalForceBound(scene, 3), 3 * want + app::kBoundRoundOffN, 1e-12);
  EXPECT_EQ(app::PhysicalForceBound(scene, 0), app::kBoundRoundOffN);
  // Above the demo's 0.5 N press with one contact; far below a diverged solve's 10^5..10^7 N.
  EXPECT_GT(app::PhysicalForceBound(scene, 1), 0.5);
  EXPECT_LT(app::PhysicalForceBound(scene, 256), 2e4);
}

}  // namespace
}  // namespace pliant::test
