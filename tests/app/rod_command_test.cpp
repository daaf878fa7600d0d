// The `pliant` command line, run as a real process: exit codes, one-line errors naming the file
// and the field, JSON output against closed forms, every shipped rod config.

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "cli_test.h"
#include "pliant/core/rod_config.h"

namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

constexpr double kPi = 3.14159265358979323846;

using pliant::test::RunResult;
using pliant::test::ReadAll;

fs::path AssetRods() { return fs::path(PLIANT_ASSET_DIR) / "rods"; }

// The pliant process runs in a fresh directory per test.
class CliTest : public pliant::test::CliTest {
 protected:
  RunResult Run(const std::vector<std::string>& args) { return RunExe(PLIANT_EXE, args); }
};

// A valid config to break one field at a time.
Json Good() {
  return Json::parse(R"({
    "shape": {"type": "straight", "length": 0.03},
    "section": {"radius": 0.0005},
    "material": {"E": 2e11, "nu": 0.3},
    "elements": 10,
    "loads": [{"at": "tip", "force": [0, 0, -1]}]
  })");
}

// Exit 2, exactly one stderr line, starting with the file name and naming `field`.
void ExpectBadInput(const RunResult& r, const std::string& file, const std::string& field) {
  EXPECT_EQ(r.exit_code, 2) << r.err;
  ASSERT_FALSE(r.err.empty());
  EXPECT_EQ(r.err.back(), '\n') << r.err;
  EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << "more than one line: " << r.err;
  EXPECT_EQ(r.err.rfind(file + ": ", 0), 0u) << r.err;
  EXPECT_NE(r.err.find(field), std::string::npos) << "field " << field << " not in: " << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;
}

// ---- Help, version, demo -----------------------------------------------------------------------

TEST_F(CliTest, HelpListsSubcommands) {
  for (const char* flag : {"--help", "-h"}) {
    const RunResult r = Run({flag});
    EXPECT_EQ(r.exit_code, 0);
    EXPECT_NE(r.out.find("rod"), std::string::npos);
    EXPECT_NE(r.out.find("bench"), std::string::npos);
    EXPECT_NE(r.out.find("--config"), std::string::npos);
  }
}

TEST_F(CliTest, VersionPrintsProjectVersion) {
  const RunResult r = Run({"--version"});
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_EQ(r.out, std::string("pliant ") + PLIANT_VERSION + "\n");
}

TEST_F(CliTest, NoArgumentsRunsTheDefaultSceneHeadless) {
  const RunResult r = Run({});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("scene cavity_molar"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("trace hash"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("in contact"), std::string::npos) << r.out;
}

TEST_F(CliTest, UnknownCommandExitsTwo) {
  const RunResult r = Run({"frobnicate"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("frobnicate"), std::string::npos);
}

TEST_F(CliTest, RodHelpMentionsConfig) {
  const RunResult r = Run({"rod", "--help"});
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.out.find("--config"), std::string::npos);
  EXPECT_NE(r.out.find("--json"), std::string::npos);
}

TEST_F(CliTest, BenchHelpExitsZero) {
  const RunResult r = Run({"bench", "--help"});
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.out.find("pliant bench rod"), std::string::npos);
}

TEST_F(CliTest, BenchWithoutBinaryExplainsHowToBuildIt) {
  // A copy of pliant in a directory without pliant_bench beside it.
  const fs::path lonely = dir_ / "lonely";
  fs::create_directories(lonely);
  fs::copy_file(PLIANT_EXE, lonely / "pliant");
  const RunResult r = RunExe((lonely / "pliant").string(), {"bench", "rod", "--json"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.err,
            "pliant bench: benchmarks not built (configure with -DPLIANT_BUILD_BENCHMARKS=ON)\n");
}

TEST_F(CliTest, BenchRodRunsTheSiblingBenchmark) {
  if (!fs::exists(fs::path(PLIANT_EXE).parent_path() / "pliant_bench")) {
    GTEST_SKIP() << "pliant_bench is not built";
  }
  const RunResult r = Run({"bench", "rod", "--help"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("rod"), std::string::npos) << r.out;
}

TEST_F(CliTest, UnknownBenchmarkExitsTwo) {
  const RunResult r = Run({"bench", "everything"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("everything"), std::string::npos);
}

// ---- Command-line errors -----------------------------------------------------------------------

TEST_F(CliTest, RodUnknownFlagExitsTwoWithUsageHint) {
  const RunResult r = Run({"rod", "--config", Write("good.json", Good().dump()), "--fast"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.err, "pliant rod: unknown argument \"--fast\" (see pliant rod --help)\n");
}

TEST_F(CliTest, RodWithoutConfigExitsTwo) {
  const RunResult r = Run({"rod", "--json"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--config"), std::string::npos);
  EXPECT_EQ(r.err.find('\n'), r.err.size() - 1);
}

TEST_F(CliTest, RodConfigWithoutFileExitsTwo) {
  const RunResult r = Run({"rod", "--config"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--config needs a FILE"), std::string::npos);
}

TEST_F(CliTest, MissingFileExitsTwo) {
  const RunResult r = Run({"rod", "--config", "nothing_here.json"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.err, "nothing_here.json: cannot read the rod config (no such file)\n");
}

TEST_F(CliTest, DirectoryAsConfigExitsTwo) {
  const RunResult r = Run({"rod", "--config", "."});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.err, ".: cannot read the rod config (a directory, not a file)\n");
}

// ---- Bad config classes: exit 2, one line naming the file and the field ------------------------

TEST_F(CliTest, MalformedJsonExitsTwoWithLine) {
  const RunResult r = Run({"rod", "--config", Write("bad.json", "{\n  \"shape\": {,\n}")});
  ExpectBadInput(r, "bad.json", "line 2");
}

TEST_F(CliTest, MissingKeyExitsTwo) {
  Json j = Good();
  j.erase("material");
  ExpectBadInput(Run({"rod", "--config", Write("bad.json", j.dump())}), "bad.json",
                 "\"material\" is required");
}

TEST_F(CliTest, UnknownKeyExitsTwo) {
  Json j = Good();
  j["shape"]["lenght"] = 0.03;
  ExpectBadInput(Run({"rod", "--config", Write("bad.json", j.dump())}), "bad.json",
                 "unknown key \"shape.lenght\"");
}

TEST_F(CliTest, NegativeYoungsModulusExitsTwo) {
  Json j = Good();
  j["material"]["E"] = -5;
  ExpectBadInput(Run({"rod", "--config", Write("bad.json", j.dump())}), "bad.json",
                 "\"material.E\" must be a finite number > 0 (got -5)");
}

TEST_F(CliTest, ZeroLengthExitsTwo) {
  Json j = Good();
  j["shape"]["length"] = 0;
  ExpectBadInput(Run({"rod", "--config", Write("bad.json", j.dump())}), "bad.json",
                 "\"shape.length\"");
}

TEST_F(CliTest, NegativeRadiusExitsTwo) {
  Json j = Good();
  j["section"]["radius"] = -1e-4;
  ExpectBadInput(Run({"rod", "--config", Write("bad.json", j.dump())}), "bad.json",
                 "\"section.radius\"");
}

TEST_F(CliTest, OverflowingNumberExitsTwo) {
  const std::string text = R"({"shape": {"type": "straight", "length": 0.03},
    "section": {"radius": 0.0005}, "material": {"E": 1e999, "nu": 0.3}})";
  ExpectBadInput(Run({"rod", "--config", Write("bad.json", text)}), "bad.json",
                 "\"material.E\" must be a finite number");
}

TEST_F(CliTest, ZeroElementsExitsTwo) {
  Json j = Good();
  j["elements"] = 0;
  ExpectBadInput(Run({"rod", "--config", Write("bad.json", j.dump())}), "bad.json",
                 "\"elements\" must be an integer in 1..1000 (got 0)");
}

TEST_F(CliTest, ElementsAboveCapExitsTwo) {
  Json j = Good();
  j["elements"] = 1001;
  ExpectBadInput(Run({"rod", "--config", Write("bad.json", j.dump())}), "bad.json",
                 "\"elements\" must be an integer in 1..1000 (got 1001)");
}

TEST_F(CliTest, PolylineWithRepeatedPointExitsTwo) {
  Json j = Good();
  j["shape"] = Json::parse(R"({"type": "polyline", "points": [[0,0,0], [0.02,0,0], [0.02,0,0]]})");
  ExpectBadInput(Run({"rod", "--config", Write("bad.json", j.dump())}), "bad.json",
                 "\"shape.points[2]\"");
}

TEST_F(CliTest, CoreCompileErrorIsPrefixedWithFileName) {
  // Three polyline segments need at least three elements: CompileRod's rule.
  Json j = Good();
  j["shape"] = Json::parse(
      R"({"type": "polyline", "points": [[0,0,0], [0.02,0,0], [0.022,0,-0.002], [0.023,0,-0.005]]})");
  j["elements"] = 2;
  ExpectBadInput(Run({"rod", "--config", Write("bad.json", j.dump())}), "bad.json",
                 "\"elements\" must be >= the number of polyline segments");
}

TEST_F(CliTest, CoreLoadErrorIsPrefixedWithFileName) {
  // A twist about the axis of a rod whose torsion is switched off: ValidateLoads' rule.
  Json j = Good();
  j["torsion"] = false;
  j["loads"] = Json::parse(R"([{"at": "tip", "moment": [1, 0, 0]}])");
  ExpectBadInput(Run({"rod", "--config", Write("bad.json", j.dump())}), "bad.json", "\"loads[0]\"");
}

TEST_F(CliTest, CurvedRodWithoutTorsionExitsTwo) {
  Json j = Good();
  j["shape"] = Json::parse(R"({"type": "arc", "radius": 0.05, "angle_deg": 30})");
  j["torsion"] = false;
  ExpectBadInput(Run({"rod", "--config", Write("bad.json", j.dump())}), "bad.json", "\"torsion\"");
}

TEST_F(CliTest, SolverFailureExitsThree) {
  // A large co-rotational load with one Newton iteration and no bisection cannot converge.
  Json j = Good();
  j["model"] = "corotational";
  j["load_steps"] = 1;
  j["max_iterations"] = 1;
  j["max_bisections"] = 0;
  j["loads"] = Json::parse(R"([{"at": "tip", "force": [0, 0, -50]}])");
  const RunResult r = Run({"rod", "--config", Write("hard.json", j.dump())});
  EXPECT_EQ(r.exit_code, 3) << r.err;
  EXPECT_EQ(r.err.rfind("hard.json: ", 0), 0u) << r.err;
  EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << r.err;
}

// ---- Good runs ---------------------------------------------------------------------------------

TEST_F(CliTest, CantileverJsonMatchesClosedForm) {
  const fs::path config = AssetRods() / "cantilever_tip_load.json";
  // The closed form uses the asset's own values.
  pliant::core::RodProblem p;
  ASSERT_TRUE(pliant::core::ParseRodConfig(ReadAll(config), "cantilever", &p).ok());
  ASSERT_EQ(p.loads.size(), 1u);
  const double length = p.rod.shape.length_m;
  const double r = p.rod.section.radius_base_m;
  const double e = p.rod.material.youngs_modulus_pa;
  const double i = 0.25 * kPi * r * r * r * r;
  const Eigen::Vector3d load = p.loads[0].force_n;
  const double expected = load.norm() * length * length * length / (3.0 * e * i);

  const RunResult run = Run({"rod", "--config", config.string(), "--json"});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_TRUE(run.err.empty()) << run.err;
  ASSERT_EQ(run.out.find('\n'), run.out.size() - 1) << "one JSON object on one line";
  const Json out = Json::parse(run.out);

  // Tip deflection along the load, P L^3 / (3 E I); nothing else moves at the tip.
  const Json& d = out["tip"]["displacement"];
  const Eigen::Vector3d disp(d[0].get<double>(), d[1].get<double>(), d[2].get<double>());
  EXPECT_NEAR(disp.dot(load.normalized()), expected, 1e-9 * expected);
  EXPECT_NEAR((disp - disp.dot(load.normalized()) * load.normalized()).norm(), 0, 1e-9 * expected);
  // The clamp holds the load: reaction = -load; the hand feels the load.
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(out["reaction"]["force"][k].get<double>(), -load[k], 1e-9 * load.norm());
    EXPECT_NEAR(out["handle_force"][k].get<double>(), load[k], 1e-9 * load.norm());
  }
  // Reaction moment about the clamp: -(L e1 x P).
  const Eigen::Vector3d m = -(length * Eigen::Vector3d::UnitX()).cross(load);
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(out["reaction"]["moment"][k].get<double>(), m[k], 1e-9 * m.norm());
  }
  // Tip rotation P L^2 / (2 E I).
  const double angle = load.norm() * length * length / (2.0 * e * i);
  EXPECT_NEAR(out["tip"]["rotation_angle"].get<double>(), angle, 1e-9 * angle);

  // The rest of the documented keys.
  ASSERT_EQ(out["nodes"].size(), static_cast<size_t>(p.rod.elements + 1));
  for (const Json& node : out["nodes"]) {
    ASSERT_EQ(node["position"].size(), 3u);
    ASSERT_EQ(node["rotation"].size(), 3u);
    Eigen::Matrix3d rot;
    for (int a = 0; a < 3; ++a) {
      for (int b = 0; b < 3; ++b) rot(a, b) = node["rotation"][a][b].get<double>();
    }
    EXPECT_NEAR((rot.transpose() * rot - Eigen::Matrix3d::Identity()).norm(), 0, 1e-12);
  }
  EXPECT_EQ(out["tip"]["position"].size(), 3u);
  EXPECT_EQ(out["iterations"], 1);
  EXPECT_EQ(out["load_steps"], 1);
  EXPECT_EQ(out["factorizations"], 1);
  EXPECT_LE(out["residual"].get<double>(), 1e-12);
  EXPECT_GT(out["condition_estimate"].get<double>(), 1.0);
  EXPECT_EQ(out["model"], "linear");
  EXPECT_EQ(out["solver"], "block_cholesky");
  EXPECT_EQ(out["dof_per_node"], 5);
  const Json& s = out["storage"];
  EXPECT_EQ(s["unknowns"], 5 * p.rod.elements);
  for (const char* key :
       {"half_bandwidth", "dense", "seed_band_lu", "spd_band", "block_tridiagonal"}) {
    EXPECT_TRUE(s.contains(key)) << key;
  }
}

TEST_F(CliTest, EverySolverGivesTheSameCantilever) {
  Json j = Good();
  std::vector<double> tips;
  double cond = 0.0;
  for (const char* solver : {"block_cholesky", "band_lu", "dense_lu"}) {
    j["solver"] = solver;
    const RunResult r = Run({"rod", "--config", Write("c.json", j.dump()), "--json"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const Json out = Json::parse(r.out);
    EXPECT_EQ(out["solver"], solver);
    tips.push_back(out["tip"]["displacement"][2].get<double>());
    cond = out["condition_estimate"].get<double>();
  }
  // Backward-stable solvers agree to their forward error, about cond * eps (the estimate is of the
  // diagonally scaled stiffness, which bounds it); a factor 100 leaves room for the constants.
  const double tol = std::max(1e-13, 100.0 * cond * 2.2e-16);
  EXPECT_NEAR(tips[1], tips[0], tol * std::abs(tips[0]));
  EXPECT_NEAR(tips[2], tips[0], tol * std::abs(tips[0]));
}

TEST_F(CliTest, HandleRotationRotatesTheAnswer) {
  // Handle turned 90 degrees about z: the rod points along y, the load stays in the handle frame.
  Json j = Good();
  const double c = std::sqrt(0.5);
  j["handle"] = {{"position", {0.1, 0.2, 0.3}}, {"rotation", {c, 0, 0, c}}};
  const RunResult r = Run({"rod", "--config", Write("turned.json", j.dump()), "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Json out = Json::parse(r.out);
  EXPECT_NEAR(out["tip"]["position"][0].get<double>(), 0.1, 1e-12);
  EXPECT_NEAR(out["tip"]["position"][1].get<double>(), 0.2 + 0.03, 1e-12);
  EXPECT_NEAR(out["handle_force"][2].get<double>(), -1.0, 1e-9);
}

TEST_F(CliTest, TableShowsMillimetresAndNewtons) {
  const RunResult r = Run({"rod", "--config", (AssetRods() / "cantilever_tip_load.json").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* text :
       {"tip position", "tip displacement", " mm", "tip rotation", " deg", "reaction force", " N",
        "reaction moment", "N mm", "iterations", "load steps", "residual", "condition estimate",
        "DOF/node", "dense", "seed band LU", "SPD band", "block tridiagonal"}) {
    EXPECT_NE(r.out.find(text), std::string::npos) << text << " missing in:\n" << r.out;
  }
}

// ---- Every shipped config solves ---------------------------------------------------------------

std::vector<std::string> ShippedRodConfigs() {
  std::vector<std::string> names;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(AssetRods(), ec)) {
    if (entry.path().extension() == ".json") names.push_back(entry.path().stem().string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

class RodAssetTest : public CliTest, public ::testing::WithParamInterface<std::string> {};

TEST_P(RodAssetTest, SolvesWithExitZero) {
  const fs::path config = AssetRods() / (GetParam() + ".json");
  const RunResult r = Run({"rod", "--config", config.string(), "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Json out = Json::parse(r.out);
  EXPECT_LE(out["residual"].get<double>(), 1e-9);
  EXPECT_FALSE(out["nodes"].empty());
}

INSTANTIATE_TEST_SUITE_P(ShippedRodConfigs, RodAssetTest, ::testing::ValuesIn(ShippedRodConfigs()),
                         [](const ::testing::TestParamInfo<std::string>& info) {
                           return info.param;
                         });

}  // namespace
