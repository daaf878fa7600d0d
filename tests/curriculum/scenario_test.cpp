// Scenario files: a valid file parses into the spec it says, with its content and hash; "@scenes/"
// and relative scene references resolve; every field family's rule gives `file:line: field ...`;
// loading carries the sidecar's region labels onto the baked mesh and checks surface zones'
// regions.

#include "pliant/curriculum/scenario.h"
#include "pliant/curriculum/scenario_writer.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "../../curriculum/src/scenario_internal.h"
#include "../core/procedural_meshes.h"

namespace pliant::curriculum {
namespace {

namespace fs = std::filesystem;
using core::Status;

std::string ShippedScene(const std::string& name) {
  return std::string(PLIANT_ASSET_DIR) + "/scenes/" + name + ".json";
}

std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// FNV-1a 64 written out from its definition (Fowler-Noll-Vo: offset basis 14695981039346656037,
// prime 2^40 + 2^8 + 0xb3), as the reference of the content hash.
std::string ReferenceFnv(const std::string& a, const std::string& b) {
  std::uint64_t h = 14695981039346656037ull;
  for (const std::string* s : {&a, &b}) {
    for (unsigned char c : *s) {
      h ^= c;
      h *= (1ull << 40) + (1ull << 8) + 0xb3ull;
    }
  }
  char buf[17];
  std::snprintf(buf, sizeof(buf), "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

class ScenarioTest : public ::testing::Test {
 protected:
  void SetUp() override {
    haptics::AddSceneSearchPath(PLIANT_ANATOMY_DIR);
    dir_ = fs::temp_directory_path() /
           ("pliant_scenario_test_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  std::string Write(const std::string& name, const std::string& text) const {
    const fs::path path = dir_ / name;
    fs::create_directories(path.parent_path());
    std::ofstream(path, std::ios::binary) << text;
    return path.string();
  }
  // An exploration of the cavity molar scene, one line per entry so that tests can replace a
  // line and know its number (index + 1).
  static std::vector<std::string> BaseLines() {
    return {
        "{",                                                                    // 1
        "  \"schema\": 1,",                                                     // 2
        "  \"title\": \"Cavity exploration\",",                                 // 3
        "  \"type\": \"exploration\",",                                         // 4
        "  \"scene\": \"" + ShippedScene("cavity_molar") + "\",",               // 5
        "  \"instructions\": {\"en\": \"Touch the floor.\", \"de\": \"Boden.\"},",  // 6
        "  \"force\": {\"band\": [0.1, 0.5], \"limit\": 1.2},",                 // 7
        "  \"time\": {\"target\": 20, \"limit\": 60},",                         // 8
        "  \"targets\": [",                                                     // 9
        "    {\"name\": \"floor\", \"shape\": \"surface\", \"object\": \"crown\", \"region\": \"floor\"},",  // 10
        "    {\"name\": \"ball\", \"shape\": \"sphere\", \"object\": \"crown\", \"center\": [0, 0, 0.005], \"radius\": 0.001}",  // 11
        "  ],",                                                                 // 12
        "  \"forbidden\": [{\"name\": \"outside\", \"shape\": \"surface\", \"object\": \"crown\", \"region\": \"outer\"}]",  // 13
        "}",                                                                    // 14
    };
  }
  static std::string Join(const std::vector<std::string>& lines) {
    std::string s;
    for (const std::string& l : lines) s += l + "\n";
    return s;
  }
  // Parses `lines` as s.json in the temporary directory.
  Status Parse(const std::vector<std::string>& lines, ScenarioSpec* spec) const {
    return ParseScenarioFile(Write("s.json", Join(lines)), spec);
  }
  // The error of `lines` with line `line` (1-based) replaced by `text`.
  std::string ErrorWith(int line, const std::string& text) const {
    std::vector<std::string> lines = BaseLines();
    lines[static_cast<size_t>(line - 1)] = text;
    ScenarioSpec spec;
    const Status s = Parse(lines, &spec);
    EXPECT_FALSE(s.ok()) << "line " << line << " = " << text << " parsed";
    return s.message();
  }
  std::string Where(int line) const { return (dir_ / "s.json").string() + ":" + std::to_string(line) + ": "; }
  fs::path dir_;
};

// ---- Valid files ---------------------------------------------------------------------------------

TEST_F(ScenarioTest, ValidFileParsesIntoItsSpec) {
  ScenarioSpec spec;
  const Status s = Parse(BaseLines(), &spec);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(spec.name, "s");  // the file stem
  EXPECT_EQ(spec.title, "Cavity exploration");
  EXPECT_EQ(spec.type, ExerciseType::kExploration);
  EXPECT_EQ(spec.scene_path, ShippedScene("cavity_molar"));
  ASSERT_EQ(spec.scene.objects.size(), 1u);
  EXPECT_EQ(spec.scene.objects[0].name, "crown");
  EXPECT_EQ(spec.instructions.at("en"), "Touch the floor.");
  EXPECT_EQ(spec.instructions.at("de"), "Boden.");
  EXPECT_EQ(spec.force.band_min_n, 0.1);
  EXPECT_EQ(spec.force.band_max_n, 0.5);
  EXPECT_EQ(spec.force.limit_n, 1.2);
  EXPECT_EQ(spec.force.contact_threshold_n, 0.02);  // default
  EXPECT_EQ(spec.time.target_s, 20.0);
  EXPECT_EQ(spec.time.limit_s, 60.0);
  ASSERT_EQ(spec.targets.size(), 2u);
  EXPECT_EQ(spec.targets[0].shape, ZoneShape::kSurface);
  EXPECT_EQ(spec.targets[0].region, "floor");
  EXPECT_EQ(spec.targets[1].shape, ZoneShape::kSphere);
  EXPECT_EQ(spec.targets[1].center_m, Eigen::Vector3d(0, 0, 0.005));
  EXPECT_EQ(spec.targets[1].radius_m, 0.001);
  ASSERT_EQ(spec.forbidden.size(), 1u);
  EXPECT_EQ(spec.forbidden[0].region, "outer");
  // Content and hash: FNV-1a 64 over the scenario bytes, then the scene bytes.
  EXPECT_EQ(spec.content, Join(BaseLines()));
  EXPECT_EQ(spec.scene_content, ReadAll(ShippedScene("cavity_molar")));
  EXPECT_EQ(spec.content_hash, ReferenceFnv(spec.content, spec.scene_content));
  EXPECT_EQ(spec.content_hash.size(), 16u);
}

TEST_F(ScenarioTest, ContentHashChangesWithTheScenarioAndNotWithItsLocation) {
  ScenarioSpec a, b, c;
  ASSERT_TRUE(Parse(BaseLines(), &a).ok());
  std::vector<std::string> lines = BaseLines();
  lines[7] = "  \"time\": {\"target\": 21, \"limit\": 60},";
  ASSERT_TRUE(Parse(lines, &b).ok());
  EXPECT_NE(a.content_hash, b.content_hash);
  ASSERT_TRUE(ParseScenarioFile(Write("sub/other.json", Join(BaseLines())), &c).ok());
  EXPECT_EQ(a.content_hash, c.content_hash);
}

TEST_F(ScenarioTest, NestingDeeperThan64LevelsIsRefusedWithItsLine) {
  // Issue 14: a scenario with 100,000 nested arrays as a value crashed `pliant run` (SIGSEGV in
  // nlohmann's recursive dump while the checker printed the value).
  const std::string deep = std::string(100000, '[') + std::string(100000, ']');
  EXPECT_EQ(ErrorWith(2, "  \"schema\": " + deep + ","),
            Where(2) + "invalid JSON: the scenario nests arrays and objects more than 64 levels deep");
}

TEST_F(ScenarioTest, TextParseFromTheDatabaseEqualsTheFileParse) {
  ScenarioSpec file, text;
  ASSERT_TRUE(Parse(BaseLines(), &file).ok());
  const Status s = ParseScenarioText(file.content, "db:7", file.scene_content, file.scene_path,
                                     dir_.string(), &text);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(text.content_hash, file.content_hash);
  EXPECT_EQ(text.scene_path, file.scene_path);
  EXPECT_EQ(text.scene.objects[0].mesh_path, file.scene.objects[0].mesh_path);
  EXPECT_EQ(text.name, "db:7");  // the stem of its source
}

TEST_F(ScenarioTest, ShippedSceneReferenceResolvesInTheAssetDirectories) {
  // The compiled-in source assets when PLIANT_ASSET_DIR is unset.
  ::unsetenv("PLIANT_ASSET_DIR");
  EXPECT_EQ(fs::path(ResolveScenarioPath("@scenes/cavity_molar.json")),
            fs::path(ShippedScene("cavity_molar")).lexically_normal());
  EXPECT_EQ(ResolveScenarioPath("relative/x.json"), "relative/x.json");
  // $PLIANT_ASSET_DIR first.
  Write("assets/scenes/cavity_molar.json", ReadAll(ShippedScene("cavity_molar")));
  Write("assets/scenarios/mine.json", "{}");
  ::setenv("PLIANT_ASSET_DIR", (dir_ / "assets").c_str(), 1);
  EXPECT_EQ(ResolveScenarioPath("@scenes/cavity_molar.json"),
            (dir_ / "assets/scenes/cavity_molar.json").string());
  EXPECT_EQ(ResolveScenarioPath("@scenarios/mine.json"),
            (dir_ / "assets/scenarios/mine.json").string());
  // A scenario naming "@scenes/..." uses it.
  std::vector<std::string> lines = BaseLines();
  lines[4] = "  \"scene\": \"@scenes/cavity_molar.json\",";
  ScenarioSpec spec;
  const Status s = Parse(lines, &spec);
  ::unsetenv("PLIANT_ASSET_DIR");
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(spec.scene_path, (dir_ / "assets/scenes/cavity_molar.json").string());
}

TEST_F(ScenarioTest, RelativeSceneResolvesAgainstTheScenarioDirectory) {
  Write("ex/scenes/molar.json", ReadAll(ShippedScene("cavity_molar")));
  std::vector<std::string> lines = BaseLines();
  lines[4] = "  \"scene\": \"scenes/molar.json\",";
  ScenarioSpec spec;
  const Status s = ParseScenarioFile(Write("ex/s.json", Join(lines)), &spec);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(spec.scene_path, (dir_ / "ex/scenes/molar.json").string());
  lines[4] = "  \"scene\": \"scenes/missing.json\",";
  const Status m = ParseScenarioFile(Write("ex/s.json", Join(lines)), &spec);
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.message().find("s.json:5: scene names a scene file that cannot be read: " +
                             (dir_ / "ex/scenes/missing.json").string()),
            std::string::npos)
      << m.message();
}

// ---- Errors: each names file:line and the field -------------------------------------------------

TEST_F(ScenarioTest, UnknownKeyIsAnErrorNamingLineAndKey) {
  EXPECT_EQ(ErrorWith(8, "  \"tme\": {\"target\": 20, \"limit\": 60},").rfind(
                Where(8) + "unknown key tme (expected one of:", 0),
            0u);
  EXPECT_EQ(ErrorWith(11, "    {\"name\": \"ball\", \"shape\": \"sphere\", \"object\": \"crown\", "
                          "\"center\": [0, 0, 0], \"radius\": 0.001, \"colour\": 1}")
                .rfind(Where(11) + "unknown key targets[1].colour", 0),
            0u);
}

TEST_F(ScenarioTest, DuplicateKeyIsAnErrorNamingLineAndKey) {
  EXPECT_EQ(ErrorWith(8, "  \"type\": \"probing\",  \"time\": {\"target\": 20, \"limit\": 60},"),
            Where(8) + "duplicate key type");
}

TEST_F(ScenarioTest, WrongTypeIsAnErrorNamingLineFieldAndValue) {
  EXPECT_EQ(ErrorWith(3, "  \"title\": 5,"), Where(3) + "title must be a string (got 5)");
  EXPECT_EQ(ErrorWith(7, "  \"force\": {\"band\": 0.2, \"limit\": 1.2},"),
            Where(7) + "force.band must be [min, max] (2 numbers, N) (got 0.2)");
  EXPECT_EQ(ErrorWith(4, "  \"type\": \"drilling\","),
            Where(4) + "type must be one of \"exploration\", \"probing\", \"canal\", "
                       "\"navigation\" (got \"drilling\")");
}

TEST_F(ScenarioTest, OutOfRangeValueIsAnErrorNamingLineFieldAndRule) {
  EXPECT_EQ(ErrorWith(11, "    {\"name\": \"ball\", \"shape\": \"sphere\", \"object\": \"crown\", "
                          "\"center\": [0, 0, 0], \"radius\": -1}"),
            Where(11) + "targets[1].radius must be a finite number > 0 (got -1)");
  EXPECT_EQ(ErrorWith(7, "  \"force\": {\"band\": [0.5, 0.1], \"limit\": 1.2},"),
            Where(7) + "force.band[1] must be a finite number > 0.5 (got 0.1)");
  EXPECT_EQ(ErrorWith(7, "  \"force\": {\"band\": [0.1, 0.5], \"limit\": 0.4},"),
            Where(7) + "force.limit must be a finite number >= 0.5 (got 0.4)");
  EXPECT_EQ(ErrorWith(8, "  \"time\": {\"target\": 20, \"limit\": 10},"),
            Where(8) + "time.limit must be a finite number > 20 (got 10)");
  EXPECT_EQ(ErrorWith(3, "  \"title\": \"\","), Where(3) + "title must be 1..80 characters (got \"\")");
  EXPECT_EQ(ErrorWith(2, "  \"schema\": 1, \"difficulty\": 6,"),
            Where(2) + "difficulty must be an integer in 1..5 (got 6)");
  EXPECT_EQ(ErrorWith(8, "  \"weights\": {\"coverage\": 0, \"force_band\": 0, \"overshoot\": 0, "
                         "\"forbidden\": 0, \"time\": 0, \"smoothness\": 0, \"path\": 5},"),
            Where(8) + "weights must not all be 0 (\"path\" counts only with a \"path\")");
}

TEST_F(ScenarioTest, BadSchemaIsAnError) {
  EXPECT_EQ(ErrorWith(2, "  \"schema\": 2,"), Where(2) + "schema must be 1 (got 2)");
  EXPECT_EQ(ErrorWith(2, "  \"schema\": \"1\","), Where(2) + "schema must be 1 (got \"1\")");
}

TEST_F(ScenarioTest, MissingEnglishInstructionsIsAnError) {
  EXPECT_EQ(ErrorWith(6, "  \"instructions\": {\"de\": \"Boden.\"},"),
            Where(6) + "instructions.en is required (English instructions)");
  EXPECT_EQ(ErrorWith(6, "  \"instructions\": {\"en\": \"x\", \"it\": \"y\"},")
                .rfind(Where(6) + "unknown key instructions.it", 0),
            0u);
}

TEST_F(ScenarioTest, TitleIsAStringOrAnObjectPerLanguageWithEnglishRequired) {
  // A string: English only; every language shows it.
  ScenarioSpec spec;
  ASSERT_TRUE(Parse(BaseLines(), &spec).ok());
  EXPECT_TRUE(spec.titles.empty());
  EXPECT_EQ(ScenarioTitle(spec, "de"), "Cavity exploration");
  // An object: per language, English required, the same keys as the instructions.
  std::vector<std::string> lines = BaseLines();
  lines[2] = "  \"title\": {\"en\": \"Cavity exploration\", \"de\": \"Kavit\u00e4t\", \"zh_CN\": \"\u7a9d\u6d1e\"},";
  ASSERT_TRUE(Parse(lines, &spec).ok());
  EXPECT_EQ(spec.title, "Cavity exploration");
  EXPECT_EQ(ScenarioTitle(spec, "de"), "Kavit\u00e4t");
  EXPECT_EQ(ScenarioTitle(spec, "zh_CN"), "\u7a9d\u6d1e");
  EXPECT_EQ(ScenarioTitle(spec, "fr"), "Cavity exploration");  // none in French: English
  EXPECT_EQ(spec.titles.count("en"), 0u);
  // Written back and read again: the same titles.
  ScenarioSpec again;
  ASSERT_TRUE(ParseScenarioFile(Write("w.json", WriteScenarioText(spec, ShippedScene("cavity_molar"))), &again).ok());
  EXPECT_EQ(again.title, spec.title);
  EXPECT_EQ(again.titles, spec.titles);
  EXPECT_EQ(ErrorWith(3, "  \"title\": {\"de\": \"Kavit\u00e4t\"},"), Where(3) + "title.en is required (English title)");
  EXPECT_EQ(ErrorWith(3, "  \"title\": {\"en\": \"x\", \"it\": \"y\"},").rfind(Where(3) + "unknown key title.it", 0), 0u);
  EXPECT_EQ(ErrorWith(3, "  \"title\": {\"en\": \"x\", \"de\": \"\"},").rfind(Where(3) + "title.de must not be empty", 0), 0u);
}

TEST_F(ScenarioTest, UnknownObjectIsAnErrorListingTheSceneObjects) {
  EXPECT_EQ(ErrorWith(10, "    {\"name\": \"floor\", \"shape\": \"surface\", \"object\": \"crwn\"},"),
            Where(10) + "targets[0].object must name an object of the scene (objects: crown) "
                        "(got \"crwn\")");
}

TEST_F(ScenarioTest, ShapeRulesAreChecked) {
  EXPECT_EQ(ErrorWith(10, "    {\"name\": \"floor\", \"shape\": \"surface\", \"object\": \"crown\", "
                          "\"radius\": 1},"),
            Where(10) + "targets[0].radius applies to \"shape\": \"sphere\" and \"tube\" only "
                        "(this zone is \"surface\")");
  EXPECT_EQ(ErrorWith(10, "    {\"name\": \"floor\", \"shape\": \"surface\", \"object\": \"crown\", "
                          "\"probe\": \"tip\"},"),
            Where(10) + "targets[0].probe must be \"contact\" for a \"surface\" zone (got \"tip\")");
  EXPECT_EQ(ErrorWith(10, "    {\"name\": \"ball\", \"shape\": \"box\", \"min\": [0, 0, 0], "
                          "\"max\": [1, 0, 1]},"),
            Where(10) + "targets[0].max must be > min in every coordinate (got [1,0,1])");
  EXPECT_EQ(ErrorWith(10, "    {\"name\": \"ball\", \"shape\": \"tube\", \"radius\": 1, "
                          "\"path\": [[0, 0, 0]]},"),
            Where(10) + "targets[0].path must be an array of >= 2 points [x, y, z] (got [[0,0,0]])");
  EXPECT_EQ(ErrorWith(10, "    {\"name\": \"ball\", \"shape\": \"sphere\", \"center\": [0, 0, 0], "
                          "\"radius\": 1},"),
            Where(11) + "targets[1].name must be unique among the scenario's zones (\"ball\" is "
                        "used twice)");
}

TEST_F(ScenarioTest, TypeRulesAreChecked) {
  // A probing scenario needs sites; sites belong to probing; a canal needs a path.
  EXPECT_EQ(ErrorWith(4, "  \"type\": \"probing\","),
            (dir_ / "s.json").string() + ":1: sites must hold >= 1 site for \"type\": \"probing\"");
  EXPECT_EQ(ErrorWith(8, "  \"sites\": [],"), Where(8) + "sites applies to \"type\": \"probing\" only");
  EXPECT_EQ(ErrorWith(4, "  \"type\": \"canal\","),
            (dir_ / "s.json").string() + ":1: path is required for \"type\": \"canal\"");
  // A canal's working length lies on its path (here 0.01 m long).
  std::vector<std::string> lines = BaseLines();
  lines[3] = "  \"type\": \"canal\",";
  lines[7] = "  \"path\": {\"object\": \"crown\", \"points\": [[0, 0, 0], [0, 0, -0.01]], "
             "\"working_length\": 0.02},";
  ScenarioSpec spec;
  const Status s = Parse(lines, &spec);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.message(), Where(8) + "path.working_length must be a finite number in (0, 0.010001] "
                                    "(got 0.02)");
  lines[7] = "  \"path\": {\"object\": \"crown\", \"points\": [[0, 0, 0], [0, 0, -0.01]], "
             "\"working_length\": 0.009},";
  const Status ok = Parse(lines, &spec);
  ASSERT_TRUE(ok.ok()) << ok.message();
  EXPECT_TRUE(spec.has_path);
  EXPECT_EQ(spec.path.working_length_m, 0.009);
}

TEST_F(ScenarioTest, SyntaxErrorNamesItsLine) {
  const std::string m = ErrorWith(8, "  \"time\": {\"target\": 20 \"limit\": 60},");
  EXPECT_EQ(m.rfind(Where(8) + "invalid JSON:", 0), 0u) << m;
}

TEST_F(ScenarioTest, SiteRulesAreChecked) {
  std::vector<std::string> lines = BaseLines();
  lines[3] = "  \"type\": \"probing\",";
  lines[8] = "  \"sites\": [{\"name\": \"MB\", \"entry\": [0, 0, 0], \"direction\": [0, 0, 0], "
             "\"reference_depth\": 0.002}],";
  lines[9] = "  \"targets\": [";
  ScenarioSpec spec;
  Status s = Parse(lines, &spec);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.message(), Where(9) + "sites[0].direction must be a non-zero vector (it is "
                                    "normalised) (got [0,0,0])");
  lines[8] = "  \"sites\": [{\"name\": \"MB\", \"object\": \"crown\", \"entry\": [0, 0, 0], "
             "\"direction\": [0, 0, -2], \"reference_depth\": 0.002}],";
  s = Parse(lines, &spec);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(spec.sites.size(), 1u);
  EXPECT_EQ(spec.sites[0].direction, Eigen::Vector3d(0, 0, -1));
}

// ---- Loading: labels on the baked mesh ----------------------------------------------------------

TEST_F(ScenarioTest, ShippedAnatomyLabelsSurviveTheBake) {
  // The molar crown (9544 / 2248 / 864 triangles outer / wall / floor), the canal tooth and the
  // vessel: loaded label counts against the sidecar's region_triangles.
  struct Case {
    const char* scene;
    const char* sidecar;
  };
  for (const Case& c : {Case{"cavity_molar", "molar_crown"}, Case{"canal_niti", "canal_tooth"},
                        Case{"vessel_probe", "vessel"}}) {
    std::vector<std::string> lines = BaseLines();
    lines[4] = "  \"scene\": \"" + ShippedScene(c.scene) + "\",";
    lines[9] = "";
    lines[10] = "    {\"name\": \"ball\", \"shape\": \"sphere\", \"center\": [0, 0, 0], \"radius\": 0.001}";
    lines[12] = "  \"forbidden\": []";
    ScenarioSpec spec;
    Status s = Parse(lines, &spec);
    ASSERT_TRUE(s.ok()) << s.message();
    LoadedScenario loaded;
    s = LoadScenario(spec, &loaded);
    ASSERT_TRUE(s.ok()) << s.message();
    const nlohmann::json sidecar = nlohmann::json::parse(
        ReadAll(std::string(PLIANT_ANATOMY_DIR) + "/" + c.sidecar + ".json"));
    ASSERT_EQ(loaded.region_names.size(), 1u);
    EXPECT_EQ(nlohmann::json(loaded.region_names[0]), sidecar["region_names"]) << c.scene;
    ASSERT_EQ(loaded.triangle_region[0].size(), static_cast<size_t>(loaded.scene.triangles[0]));
    std::vector<int> counts(loaded.region_names[0].size(), 0);
    for (int r : loaded.triangle_region[0]) {
      ASSERT_GE(r, 0);
      ASSERT_LT(r, static_cast<int>(counts.size()));
      ++counts[static_cast<size_t>(r)];
    }
    const int changed =
        std::abs(loaded.scene.triangles[0] - sidecar["mesh"]["triangles"].get<int>());
    for (size_t r = 0; r < counts.size(); ++r) {
      // The generator's meshes are closed and clean, so the bake changes at most the triangles
      // it adds or removes (|loaded - sidecar| triangles: 0 for all three today, so the counts
      // must be equal); each label count moves by at most that.
      EXPECT_LE(std::abs(counts[r] - sidecar["region_triangles"][r].get<int>()), changed)
          << c.scene << " region " << r << ": " << counts[r] << " loaded";
    }
  }
}

TEST(ScenarioLabelsTest, LabelsFollowTheGeometryNotTheTriangleOrder) {
  // A labelled icosphere (label = octant of the triangle's centroid) and a target made of the
  // same surface with every triangle split in three at its centroid, in reverse order: each
  // child's centroid lies inside its parent (distance 0, every other face is farther since no two
  // faces of the icosphere are coplanar), so it must get its parent's label, and each label count
  // triples exactly.
  const core::TriangleMesh sphere = core::test::Icosphere(3, 0.01);
  std::vector<int> labels;
  for (const Eigen::Vector3i& f : sphere.triangles) {
    const Eigen::Vector3d c = sphere.vertices_m[static_cast<size_t>(f[0])] +
                              sphere.vertices_m[static_cast<size_t>(f[1])] +
                              sphere.vertices_m[static_cast<size_t>(f[2])];
    labels.push_back((c.x() > 0 ? 1 : 0) + (c.y() > 0 ? 2 : 0) + (c.z() > 0 ? 4 : 0));
  }
  std::vector<Eigen::Vector3d> v = sphere.vertices_m;
  std::vector<Eigen::Vector3i> f;
  std::vector<int> parent;
  for (int t = sphere.num_triangles() - 1; t >= 0; --t) {
    const Eigen::Vector3i& p = sphere.triangles[static_cast<size_t>(t)];
    const int c = static_cast<int>(v.size());
    v.push_back((v[static_cast<size_t>(p[0])] + v[static_cast<size_t>(p[1])] +
                 v[static_cast<size_t>(p[2])]) / 3.0);
    for (int k = 0; k < 3; ++k) {
      f.emplace_back(p[k], p[(k + 1) % 3], c);
      parent.push_back(t);
    }
  }
  core::TriangleMesh split;
  ASSERT_TRUE(core::MakeTriangleMesh(v, f, &split).ok());
  std::vector<int> carried;
  ASSERT_EQ(internal::CarryTriangleLabels(sphere, labels, split, 1e-4, &carried), -1);
  ASSERT_EQ(carried.size(), f.size());
  std::vector<int> before(8, 0), after(8, 0);
  for (int l : labels) ++before[static_cast<size_t>(l)];
  for (size_t t = 0; t < carried.size(); ++t) {
    EXPECT_EQ(carried[t], labels[static_cast<size_t>(parent[t])]) << "child " << t;
    ++after[static_cast<size_t>(carried[t])];
  }
  for (int l = 0; l < 8; ++l) EXPECT_EQ(after[static_cast<size_t>(l)], 3 * before[static_cast<size_t>(l)]);
  // A target 1 m away matches nothing within the bound: the first triangle is reported.
  std::vector<Eigen::Vector3d> moved = v;
  for (Eigen::Vector3d& p : moved) p.x() += 1.0;
  core::TriangleMesh far;
  ASSERT_TRUE(core::MakeTriangleMesh(moved, f, &far).ok());
  EXPECT_EQ(internal::CarryTriangleLabels(sphere, labels, far, 1e-4, &carried), 0);
}

TEST_F(ScenarioTest, UnknownRegionIsAnErrorListingTheRegions) {
  std::vector<std::string> lines = BaseLines();
  lines[9] = "    {\"name\": \"floor\", \"shape\": \"surface\", \"object\": \"crown\", \"region\": \"flor\"},";
  ScenarioSpec spec;
  ASSERT_TRUE(Parse(lines, &spec).ok());  // regions are the sidecar's: checked at load
  LoadedScenario loaded;
  const Status s = LoadScenario(spec, &loaded);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.message(), Where(10) + "targets[0].region \"flor\" of zone \"floor\" is not a region "
                                     "of object \"crown\" (regions: outer, wall, floor)");
}

TEST_F(ScenarioTest, ObjectWithoutLabelsTakesWholeSurfaceZonesOnly) {
  // The sulcus sidecar has two meshes and no regions.
  std::vector<std::string> lines = BaseLines();
  lines[4] = "  \"scene\": \"" + ShippedScene("sulcus_probe") + "\",";
  lines[9] = "    {\"name\": \"gum\", \"shape\": \"surface\", \"object\": \"gingiva\"},";
  lines[10] = "    {\"name\": \"ball\", \"shape\": \"sphere\", \"center\": [0, 0, 0], \"radius\": 0.001}";
  lines[12] = "  \"forbidden\": [{\"name\": \"root\", \"shape\": \"surface\", \"object\": \"tooth\", "
              "\"region\": \"root\"}]";
  ScenarioSpec spec;
  Status s = Parse(lines, &spec);
  ASSERT_TRUE(s.ok()) << s.message();
  LoadedScenario loaded;
  s = LoadScenario(spec, &loaded);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.message().rfind(Where(13) + "forbidden[0].region \"root\" of zone \"root\" is not a "
                                          "region of object \"tooth\" (it has no region labels",
                              0),
            0u)
      << s.message();
  lines[12] = "  \"forbidden\": []";
  ASSERT_TRUE(Parse(lines, &spec).ok());
  s = LoadScenario(spec, &loaded);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(loaded.region_names.size(), 2u);
  EXPECT_TRUE(loaded.region_names[0].empty());
  EXPECT_TRUE(loaded.region_names[1].empty());
  for (size_t i = 0; i < 2; ++i) {
    ASSERT_EQ(loaded.triangle_region[i].size(), static_cast<size_t>(loaded.scene.triangles[i]));
    for (int r : loaded.triangle_region[i]) ASSERT_EQ(r, -1);
  }
}

}  // namespace
}  // namespace pliant::curriculum
