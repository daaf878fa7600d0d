// Unit tests of ParseRodConfig (core/src/rod_config.cpp): every rule names its field.

#include "pliant/core/rod_config.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

namespace pliant::core {
namespace {

using Json = nlohmann::json;

constexpr double kPi = 3.14159265358979323846;

// A valid config every test starts from.
Json Base() {
  return Json::parse(R"({
    "shape": {"type": "straight", "length": 0.03},
    "section": {"radius": 0.0005},
    "material": {"E": 2e11, "nu": 0.3}
  })");
}

Status ParseText(const std::string& text, RodProblem* p) {
  return ParseRodConfig(text, "bad.json", p);
}

Status Parse(const Json& j, RodProblem* p) { return ParseText(j.dump(), p); }

// The error of `j`, expected to fail.
std::string Error(const Json& j) {
  RodProblem p;
  const Status st = Parse(j, &p);
  EXPECT_FALSE(st.ok()) << j.dump();
  return st.message();
}

std::string ErrorText(const std::string& text) {
  RodProblem p;
  const Status st = ParseText(text, &p);
  EXPECT_FALSE(st.ok()) << text;
  return st.message();
}

RodProblem Ok(const Json& j) {
  RodProblem p;
  const Status st = Parse(j, &p);
  EXPECT_TRUE(st.ok()) << st.message();
  return p;
}

#define EXPECT_HAS(haystack, needle) \
  EXPECT_NE((haystack).find(needle), std::string::npos) << "message: " << (haystack)

// ---- Whole file ------------------------------------------------------------------------------

TEST(RodConfig, MinimalConfigTakesDefaults) {
  const RodProblem p = Ok(Base());
  EXPECT_EQ(p.rod.elements, 10);
  EXPECT_EQ(p.model, RodModelKind::kLinear);
  EXPECT_EQ(p.rod.torsion, TorsionMode::kAuto);
  EXPECT_EQ(p.solver, LinearSolverKind::kBlockCholesky);
  EXPECT_TRUE(p.loads.empty());
  EXPECT_EQ(p.rod.shape.kind, RestShapeDef::Kind::kStraight);
  EXPECT_DOUBLE_EQ(p.rod.shape.length_m, 0.03);
  EXPECT_EQ(p.rod.shape.direction, Eigen::Vector3d::UnitX());
  EXPECT_EQ(p.rod.section.kind, SectionDef::Kind::kCircle);
  EXPECT_DOUBLE_EQ(p.rod.section.radius_base_m, 0.0005);
  EXPECT_DOUBLE_EQ(p.rod.section.radius_tip_m, 0.0005);
  EXPECT_DOUBLE_EQ(p.rod.material.youngs_modulus_pa, 2e11);
  EXPECT_DOUBLE_EQ(p.rod.material.poisson_ratio, 0.3);
  EXPECT_EQ(p.handle.rotation, Eigen::Matrix3d::Identity());
}

TEST(RodConfig, EveryKeyReachesTheProblem) {
  Json j = Base();
  j["description"] = "all keys";
  j["units"] = "consistent";
  j["elements"] = 7;
  j["model"] = "corotational";
  j["torsion"] = true;
  j["solver"] = "band_lu";
  j["load_steps"] = 4;
  j["tangent_reuse"] = 3;
  j["max_iterations"] = 25;
  j["max_bisections"] = 5;
  j["tolerance"] = 1e-10;
  j["handle"] = {{"position", {1, 2, 3}}, {"rotation", {0.5, 0.5, 0.5, 0.5}}};
  j["loads"] = Json::parse(R"([{"at": "tip", "force": [0, 0, -1], "moment": [0, 1, 0]},
                               {"distributed": [0, -10, 0]}])");
  const RodProblem p = Ok(j);
  EXPECT_EQ(p.description, "all keys");
  EXPECT_FALSE(p.si_units);
  EXPECT_EQ(p.rod.elements, 7);
  EXPECT_EQ(p.model, RodModelKind::kCorotational);
  EXPECT_EQ(p.rod.torsion, TorsionMode::kOn);
  EXPECT_EQ(p.solver, LinearSolverKind::kBandLU);
  EXPECT_EQ(p.corotational.load_steps, 4);
  EXPECT_EQ(p.corotational.tangent_reuse, 3);
  EXPECT_EQ(p.corotational.max_iterations, 25);
  EXPECT_EQ(p.corotational.max_bisections, 5);
  EXPECT_DOUBLE_EQ(p.corotational.tolerance, 1e-10);
  EXPECT_EQ(p.handle.position_m, Eigen::Vector3d(1, 2, 3));
  // (0.5, 0.5, 0.5, 0.5) is 120 degrees about (1,1,1): x -> y.
  EXPECT_NEAR((p.handle.rotation * Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitY()).norm(), 0,
              1e-15);
  ASSERT_EQ(p.loads.size(), 2u);
  EXPECT_EQ(p.loads[0].kind, LoadDef::Kind::kNode);
  EXPECT_EQ(p.loads[0].node, 7);
  EXPECT_EQ(p.loads[0].force_n, Eigen::Vector3d(0, 0, -1));
  EXPECT_EQ(p.loads[0].moment_nm, Eigen::Vector3d(0, 1, 0));
  EXPECT_EQ(p.loads[1].kind, LoadDef::Kind::kDistributed);
  EXPECT_EQ(p.loads[1].force_per_length, Eigen::Vector3d(0, -10, 0));
}

TEST(RodConfig, MalformedJsonReportsLineAndColumn) {
  const std::string m = ErrorText("{\n  \"shape\": {\"type\": \"straight\",}\n}");
  EXPECT_EQ(m.rfind("bad.json: invalid JSON at line 2, column ", 0), 0u) << m;
  EXPECT_EQ(m.find('\n'), std::string::npos);
}

TEST(RodConfig, NestingDeeperThan64LevelsIsRefusedNotPrinted) {
  // Issue 14: `{"shape":` 37,500 times, and 100,000 nested arrays as a value, overflowed the stack
  // while the value was printed into the message (SIGSEGV). Now refused by the nesting scan
  // (core/json_nesting.h) at the bracket that opens level 65.
  std::string objects;
  for (int i = 0; i < 37500; ++i) objects += "{\"shape\":";
  objects += "1" + std::string(37500, '}');
  EXPECT_EQ(ErrorText(objects),
            "bad.json: invalid JSON at line 1, column 577: the config nests arrays and objects "
            "more than 64 levels deep");
  const std::string arrays = "{\n  \"shape\": " + std::string(100000, '[') +
                             std::string(100000, ']') + "\n}";
  EXPECT_HAS(ErrorText(arrays), "bad.json: invalid JSON at line 2, column 75: the config nests");
  // 64 levels are still JSON: the field's own rule refuses the value, printed shortened.
  const std::string deep64 = "{\"shape\": " + std::string(63, '[') + std::string(63, ']') +
                             R"(, "section": {"radius": 0.0005}, "material": {"E": 2e11}})";
  const std::string m = ErrorText(deep64);
  EXPECT_HAS(m, "bad.json: \"shape\"");
  EXPECT_EQ(m.find("levels deep"), std::string::npos) << m;
  EXPECT_LT(m.size(), 300u) << m;
}

TEST(RodConfig, EmptyFileRejected) {
  EXPECT_HAS(ErrorText(""), "bad.json: invalid JSON at line 1, column 1");
}

TEST(RodConfig, TopLevelArrayRejected) {
  EXPECT_HAS(ErrorText("[1, 2]"), "bad.json: the config must be a JSON object");
}

TEST(RodConfig, DuplicateKeyRejected) {
  const std::string text = R"({"shape": {"type": "straight", "length": 0.03},
    "section": {"radius": 0.0005}, "material": {"E": 2e11, "nu": 0.3, "E": 1e9}})";
  EXPECT_EQ(ErrorText(text), "bad.json: duplicate key \"material.E\"");
}

TEST(RodConfig, DuplicateKeyInsideArrayNamesItsIndex) {
  const std::string text = R"({"shape": {"type": "straight", "length": 0.03},
    "section": {"radius": 0.0005}, "material": {"E": 2e11, "nu": 0.3},
    "loads": [{"at": "tip", "force": [0, 0, 1]}, {"at": 3, "force": [1, 0, 0], "at": 4}]})";
  EXPECT_EQ(ErrorText(text), "bad.json: duplicate key \"loads[1].at\"");
}

TEST(RodConfig, OverflowingNumberRejectedWithItsField) {
  const std::string text = R"({"shape": {"type": "straight", "length": 0.03},
    "section": {"radius": 1e999}, "material": {"E": 2e11, "nu": 0.3}})";
  EXPECT_EQ(ErrorText(text),
            "bad.json: \"section.radius\" must be a finite number (got 1e999, which overflows a "
            "double)");
}

TEST(RodConfig, OverflowingNumberInArrayNamesItsIndex) {
  const std::string text = R"({"shape": {"type": "straight", "length": 0.03},
    "section": {"radius": 0.0005}, "material": {"E": 2e11, "nu": 0.3},
    "loads": [{"at": "tip", "force": [0, -1e400, 0]}]})";
  EXPECT_HAS(ErrorText(text),
             "bad.json: \"loads[0].force[1]\" must be a finite number (got -1e400");
}

TEST(RodConfig, MissingRequiredKeysRejected) {
  for (const char* key : {"shape", "section", "material"}) {
    Json j = Base();
    j.erase(key);
    EXPECT_EQ(Error(j), std::string("bad.json: \"") + key + "\" is required");
  }
}

TEST(RodConfig, UnknownTopLevelKeyRejected) {
  Json j = Base();
  j["element"] = 10;
  EXPECT_HAS(Error(j), "bad.json: unknown key \"element\"");
}

TEST(RodConfig, UnknownNestedKeyRejected) {
  Json j = Base();
  j["shape"] = {{"type", "straight"}, {"lenght", 0.03}};
  EXPECT_HAS(Error(j), "bad.json: unknown key \"shape.lenght\"");
}

TEST(RodConfig, KeyOfAnotherShapeTypeRejected) {
  Json j = Base();
  j["shape"]["radius"] = 1.0;
  EXPECT_HAS(Error(j), "bad.json: unknown key \"shape.radius\"");
}

TEST(RodConfig, UnknownLoadKeyRejected) {
  Json j = Base();
  j["loads"] = Json::parse(R"([{"at": "tip", "forse": [0, 0, 1]}])");
  EXPECT_HAS(Error(j), "bad.json: unknown key \"loads[0].forse\"");
}

TEST(RodConfig, UnknownHandleKeyRejected) {
  Json j = Base();
  j["handle"] = {{"orientation", {1, 0, 0, 0}}};
  EXPECT_HAS(Error(j), "bad.json: unknown key \"handle.orientation\"");
}

TEST(RodConfig, NonObjectSectionRejected) {
  Json j = Base();
  j["section"] = 0.0005;
  EXPECT_EQ(Error(j), "bad.json: \"section\" must be an object (got 0.0005)");
}

// ---- Shape -------------------------------------------------------------------------------------

TEST(RodConfig, MissingShapeTypeRejected) {
  Json j = Base();
  j["shape"].erase("type");
  EXPECT_HAS(Error(j), "bad.json: \"shape.type\" is required");
}

TEST(RodConfig, UnknownShapeTypeRejected) {
  Json j = Base();
  j["shape"]["type"] = "line";
  EXPECT_EQ(Error(j),
            "bad.json: \"shape.type\" must be one of \"straight\", \"arc\", \"polyline\" (got "
            "\"line\")");
}

TEST(RodConfig, ZeroLengthRejected) {
  Json j = Base();
  j["shape"]["length"] = 0;
  EXPECT_EQ(Error(j), "bad.json: \"shape.length\" must be a finite number > 0 (got 0)");
}

TEST(RodConfig, MissingLengthRejected) {
  Json j = Base();
  j["shape"].erase("length");
  EXPECT_EQ(Error(j), "bad.json: \"shape.length\" is required");
}

TEST(RodConfig, LengthAsStringRejected) {
  Json j = Base();
  j["shape"]["length"] = "0.03";
  EXPECT_EQ(Error(j), "bad.json: \"shape.length\" must be a finite number > 0 (got \"0.03\")");
}

TEST(RodConfig, ZeroDirectionRejected) {
  Json j = Base();
  j["shape"]["direction"] = {0, 0, 0};
  EXPECT_EQ(Error(j), "bad.json: \"shape.direction\" must be a non-zero vector (got [0,0,0])");
}

TEST(RodConfig, DirectionWithTwoComponentsRejected) {
  Json j = Base();
  j["shape"]["direction"] = {1, 0};
  EXPECT_EQ(Error(j), "bad.json: \"shape.direction\" must be an array of 3 numbers (got [1,0])");
}

TEST(RodConfig, DirectionComponentAsBoolRejected) {
  Json j = Base();
  j["shape"]["direction"] = {1, true, 0};
  EXPECT_EQ(Error(j), "bad.json: \"shape.direction[1]\" must be a finite number (got true)");
}

Json Arc() {
  Json j = Base();
  j["shape"] = Json::parse(
      R"({"type": "arc", "radius": 100, "angle_deg": 45, "direction": [1, 0, 0],
          "toward": [0, 1, 0]})");
  return j;
}

TEST(RodConfig, ArcAngleConvertedToRadians) {
  const RodProblem p = Ok(Arc());
  EXPECT_EQ(p.rod.shape.kind, RestShapeDef::Kind::kArc);
  EXPECT_DOUBLE_EQ(p.rod.shape.arc_radius_m, 100.0);
  EXPECT_DOUBLE_EQ(p.rod.shape.arc_angle_rad, kPi / 4);
  EXPECT_EQ(p.rod.shape.toward, Eigen::Vector3d::UnitY());
}

TEST(RodConfig, NegativeArcRadiusRejected) {
  Json j = Arc();
  j["shape"]["radius"] = -1;
  EXPECT_EQ(Error(j), "bad.json: \"shape.radius\" must be a finite number > 0 (got -1)");
}

TEST(RodConfig, FullTurnArcRejected) {
  Json j = Arc();
  j["shape"]["angle_deg"] = 360;
  EXPECT_EQ(Error(j),
            "bad.json: \"shape.angle_deg\" must be a finite number in (0, 360) (got 360)");
}

TEST(RodConfig, MissingArcAngleRejected) {
  Json j = Arc();
  j["shape"].erase("angle_deg");
  EXPECT_EQ(Error(j), "bad.json: \"shape.angle_deg\" is required");
}

TEST(RodConfig, ArcTowardParallelToDirectionRejected) {
  Json j = Arc();
  j["shape"]["toward"] = {-2, 0, 0};
  EXPECT_HAS(Error(j), "bad.json: \"shape.toward\" must not be parallel to \"shape.direction\"");
}

Json Polyline() {
  Json j = Base();
  j["shape"] =
      Json::parse(R"({"type": "polyline", "points": [[0,0,0], [0.01,0,0], [0.012,0,-0.003]]})");
  return j;
}

TEST(RodConfig, PolylinePointsParsed) {
  const RodProblem p = Ok(Polyline());
  ASSERT_EQ(p.rod.shape.points_m.size(), 3u);
  EXPECT_EQ(p.rod.shape.points_m[2], Eigen::Vector3d(0.012, 0, -0.003));
}

TEST(RodConfig, PolylineWithOnePointRejected) {
  Json j = Polyline();
  j["shape"]["points"] = Json::parse("[[0,0,0]]");
  EXPECT_EQ(Error(j),
            "bad.json: \"shape.points\" must be an array of at least 2 points [x, y, z] (got "
            "[[0,0,0]])");
}

TEST(RodConfig, PolylineRepeatedPointRejected) {
  Json j = Polyline();
  j["shape"]["points"] = Json::parse("[[0,0,0], [0.01,0,0], [0.01,0,0]]");
  EXPECT_EQ(Error(j),
            "bad.json: \"shape.points[2]\" must differ from the point before it (got [0.01,0,0])");
}

TEST(RodConfig, PolylinePointWithTwoNumbersRejected) {
  Json j = Polyline();
  j["shape"]["points"][1] = {0.01, 0};
  EXPECT_EQ(Error(j), "bad.json: \"shape.points[1]\" must be an array of 3 numbers (got [0.01,0])");
}

// ---- Section -----------------------------------------------------------------------------------

TEST(RodConfig, NegativeRadiusRejected) {
  Json j = Base();
  j["section"]["radius"] = -0.0005;
  EXPECT_EQ(Error(j), "bad.json: \"section.radius\" must be a finite number > 0 (got -0.0005)");
}

TEST(RodConfig, TaperedSectionParsed) {
  Json j = Base();
  j["section"] = {{"radius_base", 0.000285}, {"radius_tip", 0.000125}};
  const RodProblem p = Ok(j);
  EXPECT_EQ(p.rod.section.kind, SectionDef::Kind::kCircle);
  EXPECT_DOUBLE_EQ(p.rod.section.radius_base_m, 0.000285);
  EXPECT_DOUBLE_EQ(p.rod.section.radius_tip_m, 0.000125);
}

TEST(RodConfig, TaperWithoutTipRadiusRejected) {
  Json j = Base();
  j["section"] = {{"radius_base", 0.000285}};
  EXPECT_HAS(Error(j), "bad.json: \"section.radius_tip\" is required");
}

TEST(RodConfig, ZeroTipRadiusRejected) {
  Json j = Base();
  j["section"] = {{"radius_base", 0.000285}, {"radius_tip", 0}};
  EXPECT_EQ(Error(j), "bad.json: \"section.radius_tip\" must be a finite number > 0 (got 0)");
}

TEST(RodConfig, ExplicitSectionParsed) {
  Json j = Base();
  j["section"] = {{"A", 1}, {"Iy", 0.08}, {"Iz", 0.09}, {"J", 0.16}};
  const RodProblem p = Ok(j);
  EXPECT_EQ(p.rod.section.kind, SectionDef::Kind::kExplicit);
  EXPECT_DOUBLE_EQ(p.rod.section.area_m2, 1);
  EXPECT_DOUBLE_EQ(p.rod.section.iy_m4, 0.08);
  EXPECT_DOUBLE_EQ(p.rod.section.iz_m4, 0.09);
  EXPECT_DOUBLE_EQ(p.rod.section.j_m4, 0.16);
}

TEST(RodConfig, ExplicitSectionWithoutTorsionConstantRejected) {
  Json j = Base();
  j["section"] = {{"A", 1}, {"Iy", 0.08}, {"Iz", 0.09}};
  EXPECT_HAS(Error(j), "bad.json: \"section.J\" is required");
}

TEST(RodConfig, NegativeSecondMomentRejected) {
  Json j = Base();
  j["section"] = {{"A", 1}, {"Iy", -0.08}, {"Iz", 0.09}, {"J", 0.16}};
  EXPECT_EQ(Error(j), "bad.json: \"section.Iy\" must be a finite number > 0 (got -0.08)");
}

TEST(RodConfig, MixedSectionFormsRejected) {
  Json j = Base();
  j["section"] = {{"radius", 0.0005}, {"A", 1}};
  EXPECT_HAS(Error(j), "bad.json: \"section\" must use exactly one form");
  j["section"] = {{"radius", 0.0005}, {"radius_tip", 0.0001}};
  EXPECT_HAS(Error(j), "bad.json: \"section\" must use exactly one form");
}

TEST(RodConfig, EmptySectionRejected) {
  Json j = Base();
  j["section"] = Json::object();
  EXPECT_HAS(Error(j), "bad.json: \"section\" must use exactly one form");
}

// ---- Material ----------------------------------------------------------------------------------

TEST(RodConfig, NegativeYoungsModulusRejected) {
  Json j = Base();
  j["material"]["E"] = -5;
  EXPECT_EQ(Error(j), "bad.json: \"material.E\" must be a finite number > 0 (got -5)");
}

TEST(RodConfig, MissingYoungsModulusRejected) {
  Json j = Base();
  j["material"] = {{"nu", 0.3}};
  EXPECT_HAS(Error(j), "bad.json: \"material.E\" is required");
}

TEST(RodConfig, ShearModulusParsed) {
  Json j = Base();
  j["material"] = {{"E", 1e7}, {"G", 5e6}};
  const RodProblem p = Ok(j);
  EXPECT_DOUBLE_EQ(p.rod.material.shear_modulus_pa, 5e6);
}

TEST(RodConfig, BothShearModulusAndPoissonRatioRejected) {
  Json j = Base();
  j["material"] = {{"E", 1e7}, {"G", 5e6}, {"nu", 0.3}};
  EXPECT_HAS(Error(j), "bad.json: \"material\" must give \"G\" or \"nu\", not both");
}

TEST(RodConfig, NeitherShearModulusNorPoissonRatioRejected) {
  Json j = Base();
  j["material"] = {{"E", 1e7}};
  EXPECT_EQ(Error(j),
            "bad.json: \"material.G\" or \"material.nu\" is required with \"material.E\"");
}

TEST(RodConfig, ZeroShearModulusRejected) {
  Json j = Base();
  j["material"] = {{"E", 1e7}, {"G", 0}};
  EXPECT_EQ(Error(j), "bad.json: \"material.G\" must be a finite number > 0 (got 0)");
}

TEST(RodConfig, PoissonRatioOfHalfRejected) {
  Json j = Base();
  j["material"]["nu"] = 0.5;
  EXPECT_EQ(Error(j), "bad.json: \"material.nu\" must be a finite number in (-1, 0.5) (got 0.5)");
}

TEST(RodConfig, PresetsMatchCoreMaterials) {
  Json j = Base();
  j["material"] = {{"preset", "stainless"}};
  EXPECT_DOUBLE_EQ(Ok(j).rod.material.youngs_modulus_pa,
                   StainlessSteelMaterial().youngs_modulus_pa);
  j["material"] = {{"preset", "niti"}};
  const MaterialDef m = Ok(j).rod.material;
  EXPECT_DOUBLE_EQ(m.youngs_modulus_pa, NiTiMaterial().youngs_modulus_pa);
  EXPECT_DOUBLE_EQ(m.poisson_ratio, NiTiMaterial().poisson_ratio);
}

TEST(RodConfig, UnknownPresetRejected) {
  Json j = Base();
  j["material"] = {{"preset", "titanium"}};
  EXPECT_EQ(Error(j),
            "bad.json: \"material.preset\" must be one of \"stainless\", \"niti\" (got "
            "\"titanium\")");
}

TEST(RodConfig, PresetCombinedWithModulusRejected) {
  Json j = Base();
  j["material"] = {{"preset", "niti"}, {"E", 1e9}};
  EXPECT_HAS(Error(j),
             "bad.json: \"material.preset\" cannot be combined with \"E\", \"G\" or \"nu\"");
}

// ---- Elements, model, torsion, solver ----------------------------------------------------------

TEST(RodConfig, ZeroElementsRejected) {
  Json j = Base();
  j["elements"] = 0;
  EXPECT_EQ(Error(j), "bad.json: \"elements\" must be an integer in 1..1000 (got 0)");
}

TEST(RodConfig, ElementsAboveCapRejected) {
  Json j = Base();
  j["elements"] = kMaxRodElements + 1;
  EXPECT_EQ(Error(j), "bad.json: \"elements\" must be an integer in 1..1000 (got 1001)");
}

TEST(RodConfig, HugeElementCountRejected) {
  Json j = Base();
  j["elements"] = 18446744073709551615ull;
  EXPECT_HAS(Error(j), "bad.json: \"elements\" must be an integer in 1..1000");
}

TEST(RodConfig, FractionalElementsRejected) {
  Json j = Base();
  j["elements"] = 10.5;
  EXPECT_EQ(Error(j), "bad.json: \"elements\" must be an integer in 1..1000 (got 10.5)");
}

TEST(RodConfig, UnknownModelRejected) {
  Json j = Base();
  j["model"] = "nonlinear";
  EXPECT_EQ(Error(j),
            "bad.json: \"model\" must be one of \"linear\", \"corotational\" (got \"nonlinear\")");
}

TEST(RodConfig, TorsionValuesParsed) {
  Json j = Base();
  j["torsion"] = false;
  EXPECT_EQ(Ok(j).rod.torsion, TorsionMode::kOff);
  j["torsion"] = true;
  EXPECT_EQ(Ok(j).rod.torsion, TorsionMode::kOn);
  j["torsion"] = "auto";
  EXPECT_EQ(Ok(j).rod.torsion, TorsionMode::kAuto);
}

TEST(RodConfig, TorsionAsOtherStringRejected) {
  Json j = Base();
  j["torsion"] = "yes";
  EXPECT_EQ(Error(j), "bad.json: \"torsion\" must be true, false or \"auto\" (got \"yes\")");
}

TEST(RodConfig, TorsionOffWithCorotationalRejected) {
  Json j = Base();
  j["torsion"] = false;
  j["model"] = "corotational";
  EXPECT_HAS(Error(j), "bad.json: \"torsion\" must not be false with \"model\": \"corotational\"");
}

TEST(RodConfig, SolverNamesParsed) {
  Json j = Base();
  j["solver"] = "dense_lu";
  EXPECT_EQ(Ok(j).solver, LinearSolverKind::kDenseLU);
  j["solver"] = "block_cholesky";
  EXPECT_EQ(Ok(j).solver, LinearSolverKind::kBlockCholesky);
}

TEST(RodConfig, UnknownSolverRejected) {
  Json j = Base();
  j["solver"] = "cholmod";
  EXPECT_HAS(Error(j), "bad.json: \"solver\" must be one of \"block_cholesky\", \"band_lu\"");
}

// ---- Co-rotational settings --------------------------------------------------------------------

TEST(RodConfig, ZeroLoadStepsRejected) {
  Json j = Base();
  j["load_steps"] = 0;
  EXPECT_HAS(Error(j), "bad.json: \"load_steps\" must be an integer in 1..");
}

TEST(RodConfig, ZeroTangentReuseRejected) {
  Json j = Base();
  j["tangent_reuse"] = 0;
  EXPECT_HAS(Error(j), "bad.json: \"tangent_reuse\" must be an integer in 1..");
}

TEST(RodConfig, ZeroMaxIterationsRejected) {
  Json j = Base();
  j["max_iterations"] = 0;
  EXPECT_HAS(Error(j), "bad.json: \"max_iterations\" must be an integer in 1..");
}

TEST(RodConfig, NegativeMaxBisectionsRejected) {
  Json j = Base();
  j["max_bisections"] = -1;
  EXPECT_HAS(Error(j), "bad.json: \"max_bisections\" must be an integer in 0..");
}

TEST(RodConfig, LooseToleranceRejected) {
  Json j = Base();
  j["tolerance"] = 1e-3;
  EXPECT_EQ(Error(j), "bad.json: \"tolerance\" must be a finite number in (0, 0.001) (got 0.001)");
  j["tolerance"] = 0;
  EXPECT_EQ(Error(j), "bad.json: \"tolerance\" must be a finite number in (0, 0.001) (got 0)");
}

// ---- Handle ------------------------------------------------------------------------------------

TEST(RodConfig, NonUnitQuaternionRejected) {
  Json j = Base();
  j["handle"] = {{"rotation", {1, 0, 0, 1}}};
  EXPECT_HAS(Error(j), "bad.json: \"handle.rotation\" must be a unit quaternion [w, x, y, z]");
}

TEST(RodConfig, QuaternionWithThreeNumbersRejected) {
  Json j = Base();
  j["handle"] = {{"rotation", {1, 0, 0}}};
  EXPECT_HAS(Error(j), "bad.json: \"handle.rotation\" must be a unit quaternion");
}

TEST(RodConfig, NearlyUnitQuaternionNormalised) {
  Json j = Base();
  const double c = std::cos(kPi / 4) * (1 + 5e-7);
  j["handle"] = {{"rotation", {c, 0, c, 0}}};  // 90 degrees pitch about y.
  const Eigen::Matrix3d r = Ok(j).handle.rotation;
  EXPECT_NEAR((r.transpose() * r - Eigen::Matrix3d::Identity()).norm(), 0, 1e-15);
  EXPECT_NEAR((r * Eigen::Vector3d::UnitX() + Eigen::Vector3d::UnitZ()).norm(), 0, 1e-15);
}

TEST(RodConfig, HandlePositionWithStringRejected) {
  Json j = Base();
  j["handle"] = {{"position", {0, "1", 0}}};
  EXPECT_EQ(Error(j), "bad.json: \"handle.position[1]\" must be a finite number (got \"1\")");
}

// ---- Loads -------------------------------------------------------------------------------------

Json WithLoads(const std::string& loads, int elements = 10) {
  Json j = Base();
  j["elements"] = elements;
  j["loads"] = Json::parse(loads);
  return j;
}

TEST(RodConfig, TipResolvesToLastNode) {
  const RodProblem p = Ok(WithLoads(R"([{"at": "tip", "force": [0, 0, 1]}])", 7));
  EXPECT_EQ(p.loads[0].kind, LoadDef::Kind::kNode);
  EXPECT_EQ(p.loads[0].node, 7);
}

TEST(RodConfig, IntegerAtIsNodeIndex) {
  const RodProblem p = Ok(WithLoads(R"([{"at": 1, "force": [0, 0, 1]}])"));
  EXPECT_EQ(p.loads[0].kind, LoadDef::Kind::kNode);
  EXPECT_EQ(p.loads[0].node, 1);
}

TEST(RodConfig, FloatAtIsArcFraction) {
  const RodProblem p =
      Ok(WithLoads(R"([{"at": 1.0, "moment": [0, 1, 0]}, {"at": 0.7, "force": [0, 1, 0]}])"));
  EXPECT_EQ(p.loads[0].kind, LoadDef::Kind::kPoint);
  EXPECT_DOUBLE_EQ(p.loads[0].arc_fraction, 1.0);
  EXPECT_EQ(p.loads[0].moment_nm, Eigen::Vector3d(0, 1, 0));
  EXPECT_EQ(p.loads[1].kind, LoadDef::Kind::kPoint);
  EXPECT_DOUBLE_EQ(p.loads[1].arc_fraction, 0.7);
}

TEST(RodConfig, ClampNodeIndexRejected) {
  EXPECT_EQ(Error(WithLoads(R"([{"at": 0, "force": [0, 0, 1]}])")),
            "bad.json: \"loads[0].at\" must be a node index in 1..10 (an integer; node 0 is the "
            "clamp) (got 0)");
}

TEST(RodConfig, NodeIndexBeyondTipRejected) {
  EXPECT_HAS(Error(WithLoads(R"([{"at": 11, "force": [0, 0, 1]}])")),
             "bad.json: \"loads[0].at\" must be a node index in 1..10");
  EXPECT_HAS(Error(WithLoads(R"([{"at": -2, "force": [0, 0, 1]}])")),
             "bad.json: \"loads[0].at\" must be a node index in 1..10");
}

TEST(RodConfig, FractionAboveOneRejected) {
  EXPECT_EQ(Error(WithLoads(R"([{"at": 1.5, "force": [0, 0, 1]}])")),
            "bad.json: \"loads[0].at\" must be an arc-length fraction in [0, 1] (a number with a "
            "fraction part) (got 1.5)");
}

TEST(RodConfig, AtAsOtherStringRejected) {
  EXPECT_HAS(Error(WithLoads(R"([{"at": "middle", "force": [0, 0, 1]}])")),
             "bad.json: \"loads[0].at\" must be \"tip\", a node index (integer) or an arc-length "
             "fraction");
}

TEST(RodConfig, MissingAtRejected) {
  EXPECT_HAS(Error(WithLoads(R"([{"force": [0, 0, 1]}])")),
             "bad.json: \"loads[0].at\" is required");
}

TEST(RodConfig, LoadWithoutForceOrMomentRejected) {
  EXPECT_EQ(Error(WithLoads(R"([{"at": "tip"}])")),
            "bad.json: \"loads[0]\" needs \"force\" or \"moment\" (got {\"at\":\"tip\"})");
}

TEST(RodConfig, ShortForceRejected) {
  EXPECT_EQ(
      Error(WithLoads(R"([{"at": "tip", "force": [0, 0, 1]}, {"at": 0.5, "force": [1, 2]}])")),
      "bad.json: \"loads[1].force\" must be an array of 3 numbers (got [1,2])");
}

TEST(RodConfig, MomentAsNumberRejected) {
  EXPECT_EQ(Error(WithLoads(R"([{"at": "tip", "moment": 1}])")),
            "bad.json: \"loads[0].moment\" must be an array of 3 numbers (got 1)");
}

TEST(RodConfig, DistributedLoadWithPositionRejected) {
  EXPECT_HAS(Error(WithLoads(R"([{"distributed": [0, 0, -1], "at": "tip"}])")),
             "bad.json: \"loads[0].distributed\" cannot be combined with \"at\"");
}

TEST(RodConfig, LoadsAsObjectRejected) {
  Json j = Base();
  j["loads"] = {{"at", "tip"}};
  EXPECT_HAS(Error(j), "bad.json: \"loads\" must be an array of loads");
}

TEST(RodConfig, LoadAsArrayRejected) {
  EXPECT_EQ(Error(WithLoads("[[0, 0, 1]]")),
            "bad.json: \"loads[0]\" must be an object (got [0,0,1])");
}

// ---- Annotations -------------------------------------------------------------------------------

TEST(RodConfig, UnknownUnitsRejected) {
  Json j = Base();
  j["units"] = "imperial";
  EXPECT_EQ(Error(j),
            "bad.json: \"units\" must be one of \"si\", \"consistent\" (got \"imperial\")");
}

TEST(RodConfig, DescriptionAsNumberRejected) {
  Json j = Base();
  j["description"] = 3;
  EXPECT_EQ(Error(j), "bad.json: \"description\" must be a string (got 3)");
}

TEST(RodConfig, ProblemUntouchedOnError) {
  RodProblem p;
  p.rod.elements = 42;
  Json j = Base();
  j["elements"] = 5;
  j["material"]["E"] = 0;
  EXPECT_FALSE(Parse(j, &p).ok());
  EXPECT_EQ(p.rod.elements, 42);
}

TEST(RodConfig, EveryShippedRodAssetParsesAndCompiles) {
  int count = 0;
  for (const auto& entry :
       std::filesystem::directory_iterator(std::filesystem::path(PLIANT_ASSET_DIR) / "rods")) {
    if (entry.path().extension() != ".json") continue;
    std::ifstream in(entry.path());
    std::stringstream text;
    text << in.rdbuf();
    RodProblem p;
    const Status st = ParseRodConfig(text.str(), entry.path().filename().string(), &p);
    ASSERT_TRUE(st.ok()) << st.message();
    RodModel model;
    const Status compiled = CompileRod(p.rod, &model);
    EXPECT_TRUE(compiled.ok()) << entry.path() << ": " << compiled.message();
    ++count;
  }
  EXPECT_GE(count, 5);
}

}  // namespace
}  // namespace pliant::core
