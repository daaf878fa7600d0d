// The scenario writer (curriculum/scenario_writer.h) and the instructor's scenario editor
// (app/gui/scenario_editor.h): round trips of the shipped scenarios through the real parser, a
// scenario made from a real scanned mesh, saved and run, and the parser's verdict on a bad value.

#include "gui/scenario_editor.h"

#include <imgui.h>

#include <gtest/gtest.h>

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <thread>
#include <filesystem>
#include <set>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "gui/app_context.h"
#include "gui/screen.h"
#include "pliant/curriculum/scenario.h"
#include "pliant/curriculum/scenario_writer.h"
#include "pliant/curriculum/session_run.h"
#include "pliant/haptics/scene.h"
#include "pliant/haptics/stylus_script.h"

namespace pliant::app::gui {
namespace {

namespace fs = std::filesystem;
using curriculum::ScenarioSpec;
using curriculum::ZoneSpec;

const char* const kShipped[] = {"cavity_exploration", "periodontal_probing", "canal_negotiation",
                                "vessel_navigation"};

// Directions are normalised on parse: written and read again they may move by an ulp.
constexpr double kDirectionTolerance = 1e-15;

// A fresh folder under the test's temporary directory.
fs::path TempDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("pliant-editor-test-" + std::to_string(::getpid()) + "-" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

void ExpectSameZones(const std::vector<ZoneSpec>& a, const std::vector<ZoneSpec>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    SCOPED_TRACE(a[i].name);
    EXPECT_EQ(a[i].name, b[i].name);
    EXPECT_EQ(a[i].shape, b[i].shape);
    EXPECT_EQ(a[i].probe, b[i].probe);
    EXPECT_EQ(a[i].object, b[i].object);
    EXPECT_EQ(a[i].region, b[i].region);
    EXPECT_EQ(a[i].has_clip, b[i].has_clip);
    EXPECT_EQ(a[i].clip_min_m, b[i].clip_min_m);
    EXPECT_EQ(a[i].clip_max_m, b[i].clip_max_m);
    EXPECT_EQ(a[i].center_m, b[i].center_m);
    EXPECT_EQ(a[i].radius_m, b[i].radius_m);
    EXPECT_EQ(a[i].min_m, b[i].min_m);
    EXPECT_EQ(a[i].max_m, b[i].max_m);
    EXPECT_EQ(a[i].path_m, b[i].path_m);
    EXPECT_EQ(a[i].min_force_n, b[i].min_force_n);
    EXPECT_EQ(a[i].dwell_s, b[i].dwell_s);
  }
}

// Every field of the spec a file says (not source, content or hash: the text differs).
void ExpectSameSpec(const ScenarioSpec& a, const ScenarioSpec& b) {
  EXPECT_EQ(a.schema, b.schema);
  EXPECT_EQ(a.name, b.name);
  EXPECT_EQ(a.title, b.title);
  EXPECT_EQ(a.description, b.description);
  EXPECT_EQ(a.difficulty, b.difficulty);
  EXPECT_EQ(a.type, b.type);
  EXPECT_EQ(a.scene_path, b.scene_path);
  EXPECT_EQ(a.scene_content, b.scene_content);
  ExpectSameZones(a.targets, b.targets);
  ExpectSameZones(a.forbidden, b.forbidden);
  ASSERT_EQ(a.sites.size(), b.sites.size());
  for (size_t i = 0; i < a.sites.size(); ++i) {
    EXPECT_EQ(a.sites[i].name, b.sites[i].name);
    EXPECT_EQ(a.sites[i].object, b.sites[i].object);
    EXPECT_EQ(a.sites[i].entry_m, b.sites[i].entry_m);
    EXPECT_LE((a.sites[i].direction - b.sites[i].direction).norm(), kDirectionTolerance);
    EXPECT_EQ(a.sites[i].capture_radius_m, b.sites[i].capture_radius_m);
    EXPECT_EQ(a.sites[i].reference_depth_m, b.sites[i].reference_depth_m);
    EXPECT_EQ(a.sites[i].min_depth_m, b.sites[i].min_depth_m);
  }
  EXPECT_EQ(a.has_path, b.has_path);
  EXPECT_EQ(a.path.object, b.path.object);
  EXPECT_EQ(a.path.points_m, b.path.points_m);
  EXPECT_EQ(a.path.deviation_limit_m, b.path.deviation_limit_m);
  EXPECT_EQ(a.path.working_length_m, b.path.working_length_m);
  EXPECT_EQ(a.path.working_length_tolerance_m, b.path.working_length_tolerance_m);
  EXPECT_EQ(a.force.band_min_n, b.force.band_min_n);
  EXPECT_EQ(a.force.band_max_n, b.force.band_max_n);
  EXPECT_EQ(a.force.limit_n, b.force.limit_n);
  EXPECT_EQ(a.force.apical_limit_n, b.force.apical_limit_n);
  EXPECT_EQ(a.force.contact_threshold_n, b.force.contact_threshold_n);
  EXPECT_EQ(a.time.target_s, b.time.target_s);
  EXPECT_EQ(a.time.limit_s, b.time.limit_s);
  EXPECT_EQ(a.weights.coverage, b.weights.coverage);
  EXPECT_EQ(a.weights.force_band, b.weights.force_band);
  EXPECT_EQ(a.weights.overshoot, b.weights.overshoot);
  EXPECT_EQ(a.weights.forbidden, b.weights.forbidden);
  EXPECT_EQ(a.weights.time, b.weights.time);
  EXPECT_EQ(a.weights.path, b.weights.path);
  EXPECT_EQ(a.weights.smoothness, b.weights.smoothness);
  EXPECT_EQ(a.smoothness_good, b.smoothness_good);
  EXPECT_EQ(a.smoothness_poor, b.smoothness_poor);
  EXPECT_EQ(a.instructions, b.instructions);
}

// Every value the original file gives appears in the written file, equal (numbers as doubles,
// except the normalised site directions).
void ExpectContains(const nlohmann::json& original, const nlohmann::json& written, const std::string& where) {
  if (original.is_object()) {
    ASSERT_TRUE(written.is_object()) << where;
    for (auto it = original.begin(); it != original.end(); ++it) {
      ASSERT_TRUE(written.contains(it.key())) << where << "/" << it.key() << " was not written";
      ExpectContains(it.value(), written[it.key()], where + "/" + it.key());
    }
  } else if (original.is_array()) {
    ASSERT_TRUE(written.is_array()) << where;
    ASSERT_EQ(original.size(), written.size()) << where;
    for (size_t i = 0; i < original.size(); ++i) {
      ExpectContains(original[i], written[i], where + "/" + std::to_string(i));
    }
  } else if (original.is_number()) {
    ASSERT_TRUE(written.is_number()) << where;
    if (where.find("/direction/") != std::string::npos) return;  // normalised: ExpectSameSpec
    EXPECT_EQ(original.get<double>(), written.get<double>()) << where;
  } else {
    EXPECT_EQ(original, written) << where;
  }
}

TEST(ScenarioWriterTest, ShippedScenariosRoundTripThroughTheParser) {
  const fs::path dir = TempDir("roundtrip");
  for (const char* name : kShipped) {
    SCOPED_TRACE(name);
    const std::string path = std::string(PLIANT_ASSET_DIR) + "/scenarios/" + name + ".json";
    ScenarioSpec a;
    ASSERT_TRUE(curriculum::ParseScenarioFile(path, &a).ok());
    const std::string ref = curriculum::ScenarioSceneReference(a);
    ASSERT_EQ(ref.rfind("@scenes/", 0), 0u) << ref;
    // Parse -> write -> parse: the same fields.
    const std::string text = curriculum::WriteScenarioText(a, ref);
    const std::string copy = (dir / (std::string(name) + ".json")).string();
    {
      std::ofstream(copy, std::ios::binary) << text;
    }
    ScenarioSpec b;
    const core::Status parsed = curriculum::ParseScenarioFile(copy, &b);
    ASSERT_TRUE(parsed.ok()) << parsed.message();
    ExpectSameSpec(a, b);
    // The same content except formatting (and the defaults the writer states).
    ExpectContains(nlohmann::json::parse(a.content), nlohmann::json::parse(text), "");
    // Writing the re-parsed spec gives the same content (directions to round-off, above).
    const nlohmann::json again = nlohmann::json::parse(curriculum::WriteScenarioText(b, ref));
    ExpectContains(nlohmann::json::parse(text), again, "");
    ExpectContains(again, nlohmann::json::parse(text), "");
    // It loads (meshes, sidecars, surface regions).
    curriculum::LoadedScenario loaded;
    const core::Status load = curriculum::LoadScenario(b, &loaded);
    EXPECT_TRUE(load.ok()) << load.message();
  }
  fs::remove_all(dir);
}

TEST(ScenarioWriterTest, RoundTrippedScenarioScoresTheSameAsTheOriginal) {
  // Same behaviour: the good script scores identically on the original and the rewritten file.
  const std::string name = "cavity_exploration";
  const fs::path dir = TempDir("behaviour");
  ScenarioSpec a;
  ASSERT_TRUE(curriculum::ParseScenarioFile(std::string(PLIANT_ASSET_DIR) + "/scenarios/" + name + ".json", &a).ok());
  const std::string copy = (dir / (name + ".json")).string();
  std::ofstream(copy, std::ios::binary) << curriculum::WriteScenarioText(a, curriculum::ScenarioSceneReference(a));
  ScenarioSpec b;
  ASSERT_TRUE(curriculum::ParseScenarioFile(copy, &b).ok());
  haptics::StylusScript script;
  ASSERT_TRUE(haptics::ParseStylusScriptFile(std::string(PLIANT_ASSET_DIR) + "/scripts/" + name + "-good.json", &script).ok());
  curriculum::SessionRunResult ra, rb;
  for (auto [spec, result] : {std::pair{&a, &ra}, std::pair{&b, &rb}}) {
    curriculum::LoadedScenario loaded;
    const core::Status load = curriculum::LoadScenario(*spec, &loaded);
    ASSERT_TRUE(load.ok()) << load.message();
    curriculum::SessionRunOptions o;
    o.run = haptics::DefaultRunOptions(loaded.scene.spec);
    o.run.device = haptics::DeviceKind::kScripted;
    const core::Status run = curriculum::RunSession(loaded, script, o, result);
    ASSERT_TRUE(run.ok()) << run.message();
  }
  EXPECT_GT(ra.score.targets_reached, 0);
  EXPECT_EQ(ra.run.summary.ticks(), rb.run.summary.ticks());
  EXPECT_EQ(ra.score.total, rb.score.total);
  EXPECT_EQ(ra.score.targets_reached, rb.score.targets_reached);
  EXPECT_EQ(ra.score.forbidden_contacts, rb.score.forbidden_contacts);
  EXPECT_EQ(ra.score.peak_force_n, rb.score.peak_force_n);
  fs::remove_all(dir);
}

// The highest and the lowest vertex of the loaded anatomy (world).
void Extremes(const curriculum::LoadedScenario& s, Eigen::Vector3d* top, Eigen::Vector3d* bottom) {
  bool first = true;
  for (const core::CollisionObject& o : s.scene.objects) {
    for (const Eigen::Vector3d& v : o.body->mesh.vertices_m) {
      const Eigen::Vector3d w = o.pose.rotation * v + o.pose.position_m;
      if (first || w.z() > top->z()) *top = w;
      if (first || w.z() < bottom->z()) *bottom = w;
      first = false;
    }
  }
}

// The editor's import goes through the same sandbox as `pliant bake` (issue 14, items 2-5): a
// file that aborts assimp or makes it loop is an error naming the file, and this process lives on.
TEST(ScenarioEditorTest, AMeshThatCrashesOrHangsTheImporterIsAnErrorNotACrash) {
  const fs::path dir = TempDir("hostile");
  const std::string header =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uchar int vertex_indices\n";
  const struct {
    const char* name;
    std::string bytes;
    const char* rule;
  } cases[] = {
      {"minus_inf.ply", header + "end_header\n0 0 0\n1 0 0\n0 1 0\n-inf 0 1 2\n", "cannot read ("},
      {"no_end.ply", "ply\nformat ascii 1.0\n", "its header has no end_header line"},
      {"billion.ply", header + "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", nullptr},
  };
  for (const auto& c : cases) {
    std::string bytes = c.bytes;
    if (c.rule == nullptr) bytes.replace(bytes.find("vertex 3"), 8, "vertex 1000000000");
    const std::string path = (dir / c.name).string();
    std::ofstream(path, std::ios::binary) << bytes;
    core::BakedMesh baked;
    const core::Status s = ImportAndBakeMesh(path, "mm", nullptr, &baked);
    ASSERT_FALSE(s.ok()) << path;
    EXPECT_EQ(s.message().rfind(path + ": ", 0), 0u) << s.message();
    EXPECT_NE(s.message().find(c.rule != nullptr ? c.rule : "declares 1000000000 entries"),
              std::string::npos)
        << s.message();
    EXPECT_TRUE(baked.bodies.empty());
  }
  fs::remove_all(dir);
}

TEST(ScenarioEditorTest, ScenarioFromARealMeshValidatesSavesAndRuns) {
  // molar_crown_fdi36.obj: MIT, SJTUzhou/3D-Teeth-Reconstruction-from-Five-Intra-oral-Images.
  const std::string mesh_path = std::string(PLIANT_SHARED_MESH_DIR) + "/molar_crown_fdi36.obj";
  if (!fs::exists(mesh_path))
    GTEST_SKIP() << "needs " << mesh_path << " (../shared is not beside this clone)";
  // 1. Import + bake with progress.
  std::vector<double> fractions;
  core::BakedMesh baked;
  const core::Status imported = ImportAndBakeMesh(
      mesh_path, "mm", [&](double f, const char*) { fractions.push_back(f); }, &baked);
  ASSERT_TRUE(imported.ok()) << imported.message();
  ASSERT_GE(fractions.size(), 3u);
  EXPECT_EQ(fractions.front(), 0.0);
  EXPECT_EQ(fractions.back(), 1.0);
  for (size_t i = 1; i < fractions.size(); ++i) EXPECT_GE(fractions[i], fractions[i - 1]);
  ASSERT_EQ(baked.bodies.size(), 1u);
  EXPECT_TRUE(baked.info.closed);  // the README: closed, manifold
  EXPECT_NEAR(baked.info.input_triangles, 5588, 0);

  // 2. A new scenario: without a target the parser refuses it, but the scene loads for picking.
  ScenarioEditor editor;
  ASSERT_TRUE(editor.CreateNew("fdi36_explore", baked, "dental_explorer",
                               curriculum::ExerciseType::kExploration).ok());
  const core::Status first = editor.Validate();
  ASSERT_FALSE(first.ok());
  EXPECT_NE(first.message().find("targets must hold >= 1 zone"), std::string::npos) << first.message();
  ASSERT_NE(editor.TakeLoaded(), nullptr);
  ASSERT_NE(editor.loaded(), nullptr);
  Eigen::Vector3d top, bottom;
  Extremes(*editor.loaded(), &top, &bottom);
  // Placed with the top of its box 5 mm under the device origin, centred in x and y.
  EXPECT_NEAR(top.z(), -5e-3, 1e-12);

  // 3. A target sphere at the top, a forbidden sphere at the bottom (placed by coordinates).
  ZonePlacement at;
  ASSERT_TRUE(editor.NearestSurface(top, &at));
  EXPECT_LT((at.point_m - top).norm(), 1e-3);  // a triangle centroid next to the top vertex
  at.point_m = top;
  ASSERT_TRUE(editor.AddZone(true, curriculum::ZoneShape::kSphere, at, 1.5e-3).ok());
  ASSERT_TRUE(editor.NearestSurface(bottom, &at));
  at.point_m = bottom;
  ASSERT_TRUE(editor.AddZone(false, curriculum::ZoneShape::kSphere, at, 1e-3).ok());
  EXPECT_EQ(editor.zone_count(), 2);
  int object = -1;
  std::vector<int> triangles;
  editor.ZoneTriangles(0, &object, &triangles);
  EXPECT_EQ(object, 0);
  EXPECT_GT(triangles.size(), 0u);
  EXPECT_LT(triangles.size(), static_cast<size_t>(editor.loaded()->scene.triangles[0]));

  // 4. The model option chosen goes into the scene. Too few elements for the explorer's bent
  // rod: the tool's compile step refuses it, naming the rule.
  editor.ApplyModelOption({5, core::ToolModelKind::kLinear, 1});
  const core::Status coarse = editor.Validate();
  ASSERT_FALSE(coarse.ok());
  EXPECT_NE(coarse.message().find("\"elements\" must be >= the number of polyline segments (16, got 5)"),
            std::string::npos) << coarse.message();
  editor.ApplyModelOption({20, core::ToolModelKind::kCorotational, 5});
  const core::Status valid = editor.Validate();
  ASSERT_TRUE(valid.ok()) << valid.message();
  EXPECT_EQ(editor.spec().scene.simulation.model, core::ToolModelKind::kCorotational);
  EXPECT_EQ(editor.spec().scene.simulation.elements, 20);
  EXPECT_EQ(editor.spec().scene.simulation.refactor_every, 5);
  // The zone centre is in the object's frame: back in the world it is the top vertex.
  const core::Pose& pose = editor.spec().scene.objects[0].pose;
  EXPECT_LT((pose.rotation * editor.spec().targets[0].center_m + pose.position_m - top).norm(), 1e-12);

  // 5. Save into an empty folder: the scenario, its scene and the baked mesh; nothing partial.
  const fs::path dir = TempDir("save");
  std::string saved;
  const core::Status s = editor.Save(dir.string(), "", &saved);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(saved, (dir / "fdi36_explore.json").string());
  EXPECT_TRUE(fs::is_regular_file(dir / "scenes" / "fdi36_explore.json"));
  EXPECT_TRUE(fs::is_regular_file(dir / "scenes" / "fdi36_explore.pbk"));
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    EXPECT_EQ(e.path().string().find(".tmp-"), std::string::npos) << e.path();
  }

  // 6. The saved scenario, read as the app reads it, runs a simple script: press the target.
  ScenarioSpec spec;
  const core::Status parsed = curriculum::ParseScenarioFile(saved, &spec);
  ASSERT_TRUE(parsed.ok()) << parsed.message();
  curriculum::LoadedScenario loaded;
  const core::Status load = curriculum::LoadScenario(spec, &loaded);
  ASSERT_TRUE(load.ok()) << load.message();
  haptics::StylusScript script;
  ASSERT_TRUE(StandardProbeScript(loaded.scene, &script).ok());
  curriculum::SessionRunOptions o;
  o.run = haptics::DefaultRunOptions(loaded.scene.spec);
  o.run.device = haptics::DeviceKind::kScripted;
  curriculum::SessionRunResult result;
  const core::Status run = curriculum::RunSession(loaded, script, o, &result);
  ASSERT_TRUE(run.ok()) << run.message();
  EXPECT_GT(result.run.summary.ticks(), 500);
  EXPECT_GT(result.score.peak_force_n, 0.1);  // the probe pressed (to 0.3 N)
  EXPECT_EQ(result.score.targets_total, 1);
  EXPECT_EQ(result.score.targets_reached, 1);  // pressed inside the target sphere
  EXPECT_EQ(result.score.forbidden_contacts, 0);
  fs::remove_all(dir);
}

TEST(ScenarioEditorTest, BandMinAboveMaxGivesTheParsersErrorNamingTheField) {
  ScenarioEditor editor;
  const std::string path = std::string(PLIANT_ASSET_DIR) + "/scenarios/cavity_exploration.json";
  ASSERT_TRUE(editor.Open(path, /*read_only=*/true).ok());
  ASSERT_TRUE(editor.Set("force.band_n", nlohmann::json::array({0.5, 0.2})).ok());
  const core::Status s = editor.Validate();
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("cavity_exploration.json"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("force.band[1]"), std::string::npos) << s.message();
  EXPECT_EQ(editor.validation().message(), s.message());
  // A value of the wrong type is refused by Set, naming the field.
  const core::Status t = editor.Set("time.limit_s", "soon");
  ASSERT_FALSE(t.ok());
  EXPECT_NE(t.message().find("time.limit_s"), std::string::npos) << t.message();
  // A shipped (read-only) scenario is not saved under its own name.
  const fs::path dir = TempDir("readonly");
  const core::Status save = editor.Save(dir.string(), "", nullptr);
  ASSERT_FALSE(save.ok());
  EXPECT_NE(save.message().find("read-only"), std::string::npos) << save.message();
  EXPECT_FALSE(fs::exists(dir / "cavity_exploration.json"));
  fs::remove_all(dir);
}

// The instructor screen driven by its UI-script actions, drawn in a headless ImGui context (no GL:
// the 3D view is absent), as the app does between script steps.
class HeadlessImGui {
 public:
  HeadlessImGui() {
    ImGui::CreateContext();
    ImGuiIO& io = ImGui::GetIO();
    io.DisplaySize = ImVec2(1280, 800);
    io.IniFilename = nullptr;
    unsigned char* pixels = nullptr;
    int w = 0, h = 0;
    io.Fonts->GetTexDataAsRGBA32(&pixels, &w, &h);
  }
  ~HeadlessImGui() { ImGui::DestroyContext(); }
  void Frame(Screen& screen, AppContext& ctx) {
    ImGui::GetIO().DeltaTime = 1.0f / 60.0f;
    ImGui::NewFrame();
    screen.Draw(ctx);
    ImGui::Render();
  }
  // Draws frames until the screen is idle (the script's {"wait": "idle"}), then one more.
  void WaitIdle(Screen& screen, AppContext& ctx) {
    for (int i = 0; i < 100000 && screen.Busy(ctx); ++i) {
      Frame(screen, ctx);
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    Frame(screen, ctx);
  }
};

// The instructor screen in a headless ImGui context over a fresh database in `dir`.
struct HeadlessInstructor {
  explicit HeadlessInstructor(const fs::path& dir) {
    ctx.db_path = (dir / "trainees.sqlite").string();
    ctx.content_w = 1280;
    ctx.content_h = 760;
    ReloadScenarios(ctx);
    screen = MakeInstructorScreen();
    screen->Enter(ctx);
  }
  AppContext ctx;
  HeadlessImGui gui;
  std::unique_ptr<Screen> screen;
};

TEST(InstructorScreenTest, ABrokenMeshIsReportedInTheImportFormWithTheFileAndTheReason) {
  // Issue 15 item 11: the error was only in the status bar, while the editor still said
  // "Import a mesh or open a scenario".
  const fs::path dir = TempDir("broken_import");
  const std::string path = (dir / "no_end.ply").string();
  std::ofstream(path, std::ios::binary) << "ply\nformat ascii 1.0\n";
  HeadlessInstructor instructor(dir);
  AppContext& ctx = instructor.ctx;
  HeadlessImGui& gui = instructor.gui;
  std::unique_ptr<Screen>& screen = instructor.screen;
  ASSERT_TRUE(screen->Act(ctx, "new_scenario", {{"name", "broken"}, {"mesh", path}, {"units", "mm"}}).ok());
  gui.WaitIdle(*screen, ctx);
  nlohmann::json j;
  screen->Annotate(ctx, &j);
  EXPECT_EQ(j["mode"], "empty");
  const std::string error = j["import_error"].get<std::string>();
  EXPECT_NE(error.find("no_end.ply"), std::string::npos) << error;
  EXPECT_NE(error.find("end_header"), std::string::npos) << error;
  // A good import afterwards clears it (the shipped scenarios' mesh is not a file; a bad unit is
  // refused at once and shown the same way).
  EXPECT_FALSE(screen->Act(ctx, "new_scenario", {{"name", "broken"}, {"mesh", path}, {"units", "furlong"}}).ok());
  screen.reset();
  fs::remove_all(dir);
}

TEST(InstructorScreenTest, TheFormListsEveryProblemInItsOwnWordsAndStartsFromTheInstrumentsBand) {
  // Issue 15 item 10: only the parser's first error, as "my_molar.json:14: force.band[1] must
  // be...", and a 0-1 N default band.
  const fs::path dir = TempDir("form");
  const std::string cube = (dir / "cube.obj").string();
  {
    std::ofstream o(cube);
    for (int i = 0; i < 8; ++i) o << "v " << (i & 1) * 10 << " " << ((i >> 1) & 1) * 10 << " " << ((i >> 2) & 1) * 10 << "\n";
    o << "f 1 3 2\nf 2 3 4\nf 5 6 7\nf 6 8 7\nf 1 2 5\nf 2 6 5\nf 3 7 4\nf 4 7 8\nf 1 5 3\nf 3 5 7\nf 2 4 6\nf 4 8 6\n";
  }
  HeadlessInstructor instructor(dir);
  AppContext& ctx = instructor.ctx;
  HeadlessImGui& gui = instructor.gui;
  std::unique_ptr<Screen>& screen = instructor.screen;
  ASSERT_TRUE(screen->Act(ctx, "new_scenario", {{"name", "cube_form"}, {"mesh", cube}, {"units", "mm"},
                                                {"instrument", "periodontal_probe"}}).ok());
  gui.WaitIdle(*screen, ctx);
  auto facts = [&]() {
    nlohmann::json j;
    screen->Annotate(ctx, &j);
    return j;
  };
  nlohmann::json j = facts();
  ASSERT_EQ(j["mode"], "editing") << j.dump();
  // The probe's working band (periodontal_probing's 0.20-0.25 N, limit 0.35 N), not 0-1 N.
  EXPECT_EQ(j["force_band_n"], nlohmann::json({0.2, 0.25}));
  EXPECT_EQ(j["force_limit_n"], 0.35);
  ASSERT_EQ(j["form_problems"].size(), 1u) << j["form_problems"];
  EXPECT_EQ(j["form_problems"][0]["field"], "zones");
  // Three bad values at once: every problem listed, each with its field, none naming a file.
  ASSERT_TRUE(screen->Act(ctx, "set", {{"field", "force.band_n"}, {"value", {0.5, 0.2}}}).ok());
  ASSERT_TRUE(screen->Act(ctx, "set", {{"field", "time.target_s"}, {"value", -1}}).ok());
  ASSERT_TRUE(screen->Act(ctx, "set", {{"field", "weights.coverage"}, {"value", -2}}).ok());
  gui.Frame(*screen, ctx);
  j = facts();
  std::set<std::string> fields;
  for (const nlohmann::json& p : j["form_problems"]) {
    fields.insert(p["field"].get<std::string>());
    EXPECT_EQ(p["text"].get<std::string>().find(".json"), std::string::npos) << p;
  }
  EXPECT_EQ(fields, (std::set<std::string>{"force.band_n", "time.target_s", "weights", "zones"}))
      << j["form_problems"];
  screen.reset();
  fs::remove_all(dir);
}

TEST(InstructorScreenTest, AScanLyingSidewaysIsTurnedOcclusalUpAndItsSizeCheckedBeforeTheBake) {
  // Issue 15 item 9. A crown-like block 12 x 11 x 7 mm lying on its side (its 7 mm height along
  // x), denser on its "occlusal" face (a grid of extra vertices there, as a scan has).
  const fs::path dir = TempDir("orient");
  const std::string path = (dir / "sideways.obj").string();
  {
    std::ofstream o(path);
    // Box: x in [0, 7] (height; occlusal face at x = 7), y in [0, 12], z in [0, 11] (mm).
    const double X[2] = {0, 7}, Y[2] = {0, 12}, Z[2] = {0, 11};
    for (int i = 0; i < 8; ++i) o << "v " << X[i & 1] << " " << Y[(i >> 1) & 1] << " " << Z[(i >> 2) & 1] << "\n";
    // The occlusal face x = 7 (corners 2, 4, 6, 8 in 1-based indices) split as a 4 x 4 grid.
    const int n = 4;
    for (int a = 0; a <= n; ++a)
      for (int b = 0; b <= n; ++b) o << "v 7 " << 12.0 * a / n << " " << 11.0 * b / n << "\n";
    auto g = [&](int a, int b) { return 9 + a * (n + 1) + b; };
    o << "f 1 3 2\nf 1 5 3\nf 3 5 7\nf 1 2 6\nf 1 6 5\nf 3 7 4\nf 4 7 8\nf 5 6 7\nf 6 8 7\nf 1 2 6\n";
    for (int a = 0; a < n; ++a)
      for (int b = 0; b < n; ++b) o << "f " << g(a, b) << " " << g(a + 1, b) << " " << g(a + 1, b + 1) << "\nf " << g(a, b) << " " << g(a + 1, b + 1) << " " << g(a, b + 1) << "\n";
  }
  MeshOrientation up;
  up.occlusal_up = true;
  MeshInspection as_is, turned, metres;
  ASSERT_TRUE(InspectMesh(path, "mm", MeshOrientation(), &as_is).ok());
  ASSERT_TRUE(InspectMesh(path, "mm", up, &turned).ok());
  EXPECT_NEAR(as_is.extent_m.x(), 7e-3, 1e-9);
  // Occlusal up: the 7 mm height along z, the other two as before (in some order).
  EXPECT_NEAR(turned.extent_m.z(), 7e-3, 1e-6) << turned.extent_m.transpose();
  EXPECT_NEAR(turned.extent_m.x() + turned.extent_m.y(), 23e-3, 1e-6);
  // ... pointing the dense face up: the old +x maps to +z.
  EXPECT_GT((turned.rotation * Eigen::Vector3d::UnitX()).z(), 0.99);
  EXPECT_NEAR(turned.rotation.determinant(), 1.0, 1e-12);
  // A turn by hand: 90 degrees about y takes x (the height) to -z, i.e. along z too.
  MeshOrientation by_hand;
  by_hand.rotate_deg = Eigen::Vector3d(0, 90, 0);
  MeshInspection h;
  ASSERT_TRUE(InspectMesh(path, "mm", by_hand, &h).ok());
  EXPECT_NEAR(h.extent_m.z(), 7e-3, 1e-9);
  // The units check: read as metres it is 12 m across.
  ASSERT_TRUE(InspectMesh(path, "m", MeshOrientation(), &metres).ok());
  EXPECT_NE(metres.units_warning.find("check the units"), std::string::npos) << metres.units_warning;
  EXPECT_EQ(as_is.units_warning, "");
  // The instructor screen: inspect (shown before the bake), then import occlusal up.
  HeadlessInstructor instructor(dir);
  AppContext& ctx = instructor.ctx;
  HeadlessImGui& gui = instructor.gui;
  std::unique_ptr<Screen>& screen = instructor.screen;
  ASSERT_TRUE(screen->Act(ctx, "inspect_mesh", {{"mesh", path}, {"units", "mm"}, {"occlusal_up", true}}).ok());
  gui.WaitIdle(*screen, ctx);
  nlohmann::json j;
  screen->Annotate(ctx, &j);
  ASSERT_TRUE(j.contains("inspection")) << j.dump();
  EXPECT_NEAR(j["inspection"]["extent_m"][2].get<double>(), 7e-3, 1e-6);
  EXPECT_FALSE(screen->Act(ctx, "inspect_mesh", {{"mesh", path}, {"rotate_deg", {1, 2}}}).ok());
  screen.reset();
  fs::remove_all(dir);
}

TEST(InstructorScreenTest, ActionsAuthorMeasureChooseAndSave) {
  // A real scan from ../shared/meshes (MIT licence): not in a bare clone, where this test skips.
  if (!std::filesystem::exists(std::string(PLIANT_SHARED_MESH_DIR) + "/molar_crown_fdi36.obj"))
    GTEST_SKIP() << "needs " << PLIANT_SHARED_MESH_DIR << "/molar_crown_fdi36.obj (../shared is not beside this clone)";
  const fs::path dir = TempDir("screen");
  AppContext ctx;
  ctx.db_path = (dir / "trainees.sqlite").string();
  ctx.content_w = 1280;
  ctx.content_h = 760;
  ReloadScenarios(ctx);
  ASSERT_NE(ctx.FindScenario("cavity_exploration"), nullptr);
  HeadlessImGui gui;
  std::unique_ptr<Screen> screen = MakeInstructorScreen();
  screen->Enter(ctx);
  const auto act = [&](const std::string& action, const nlohmann::json& args) {
    const core::Status s = screen->Act(ctx, action, args);
    EXPECT_TRUE(s.ok()) << action << ": " << s.message();
    gui.WaitIdle(*screen, ctx);
  };
  const auto annotate = [&]() {
    nlohmann::json j;
    screen->Annotate(ctx, &j);
    return j;
  };
  // Bad actions and arguments name the action, the argument and the rule.
  core::Status bad = screen->Act(ctx, "fly", nlohmann::json::object());
  EXPECT_NE(bad.message().find("unknown action \"fly\""), std::string::npos) << bad.message();
  bad = screen->Act(ctx, "validate", nlohmann::json::object());
  EXPECT_NE(bad.message().find("no scenario is open"), std::string::npos) << bad.message();
  bad = screen->Act(ctx, "new_scenario", {{"name", "x"}});
  EXPECT_NE(bad.message().find("\"mesh\" is required"), std::string::npos) << bad.message();
  bad = screen->Act(ctx, "new_scenario", {{"name", "cavity_exploration"}, {"mesh", "m.stl"}});
  EXPECT_NE(bad.message().find("shipped"), std::string::npos) << bad.message();

  // Import + bake (Busy), then the scene is shown; no target yet.
  act("new_scenario", {{"name", "screen_molar"},
                       {"mesh", std::string(PLIANT_SHARED_MESH_DIR) + "/molar_crown_fdi36.obj"},
                       {"units", "mm"}});
  nlohmann::json a = annotate();
  EXPECT_EQ(a["mode"], "editing");
  EXPECT_EQ(a["scenario"], "screen_molar");
  EXPECT_EQ(a["bake_progress"], 1.0);
  EXPECT_NE(a["validation"].get<std::string>().find("targets must hold"), std::string::npos) << a["validation"];
  // A target at the top of the crown (5 mm under the origin, the editor's placement).
  act("add_zone", {{"kind", "target"}, {"at_m", {0.0, 0.0, -0.005}}, {"radius_m", 0.002}});
  act("add_zone", {{"kind", "forbidden"}, {"shape", "surface"}, {"at_m", {0.0, 0.0, -0.02}}});
  EXPECT_EQ(annotate()["zones"], 2);
  EXPECT_GT(annotate()["highlight_triangles"].get<int>(), 0);
  act("remove_zone", {{"index", 1}});
  EXPECT_EQ(annotate()["zones"], 1);
  // A bad value: the parser's verdict names the field.
  act("set", {{"field", "force.band_n"}, {"value", {0.5, 0.2}}});
  act("validate", nlohmann::json::object());
  EXPECT_NE(annotate()["validation"].get<std::string>().find("force.band[1]"), std::string::npos)
      << annotate()["validation"];
  act("set", {{"field", "force.band_n"}, {"value", {0.1, 0.5}}});
  act("set", {{"field", "instructions.de"}, {"value", "Berühren Sie das Ziel leicht."}});
  act("validate", nlohmann::json::object());
  EXPECT_EQ(annotate()["validation"], "ok");
  // Measure (Busy), choose a row: the scene's model changes and it still validates.
  act("measure", {{"max_ticks", 400}});
  a = annotate();
  // The 16 standard options for the explorer (16..80 elements), the scene's own (24, linear) and
  // the converged reference (co-rotational, doubled from 24 elements).
  ASSERT_EQ(a["table"].size(), 18u);
  EXPECT_EQ(a["table"][17]["reference"], true);
  EXPECT_EQ(a["table"][17]["model"], "corotational");
  EXPECT_EQ(a["table"][17]["elements"], a["table_reference"]["elements"]);
  EXPECT_EQ(a["table"][16]["elements"], 24);
  EXPECT_EQ(a["table"][16]["model"], "linear");
  EXPECT_EQ(a["table_probe"], "standard probe");
  for (const nlohmann::json& row : a["table"]) {
    EXPECT_GT(row["tick_cost_us_p50"].get<double>(), 0.0);
    EXPECT_GE(row["force_error_n"].get<double>(), 0.0);
  }
  act("choose", {{"row", 5}});
  a = annotate();
  EXPECT_EQ(a["model"]["elements"], a["table"][5]["elements"]);
  EXPECT_EQ(a["model"]["model"], a["table"][5]["model"]);
  EXPECT_EQ(a["model"]["refactor_every"], a["table"][5]["refactor_every"]);
  EXPECT_EQ(a["model"]["model"], "corotational");  // the scene was linear before
  EXPECT_EQ(a["validation"], "ok");
  // Save into the user's folder; the catalogue lists it.
  act("save", nlohmann::json::object());
  a = annotate();
  EXPECT_EQ(a["saved_path"], (dir / "scenarios" / "screen_molar.json").string());
  const ScenarioEntry* saved = ctx.FindScenario("screen_molar");
  ASSERT_NE(saved, nullptr) << ctx.scenario_load_errors;
  EXPECT_FALSE(saved->shipped);
  EXPECT_EQ(saved->spec.instructions.at("de"), "Berühren Sie das Ziel leicht.");
  EXPECT_TRUE(ctx.scenario_load_errors.empty()) << ctx.scenario_load_errors;
  // A shipped scenario opens read-only: save is refused, save_as a new name works.
  act("open_scenario", {{"name", "cavity_exploration"}});
  a = annotate();
  EXPECT_EQ(a["read_only"], true);
  EXPECT_EQ(a["validation"], "ok");
  EXPECT_EQ(a["zones"], 6);
  bad = screen->Act(ctx, "save", nlohmann::json::object());
  EXPECT_NE(bad.message().find("read-only"), std::string::npos) << bad.message();
  act("set", {{"field", "time.limit_s"}, {"value", 100}});
  act("save_as", {{"name", "cavity_long"}});
  ASSERT_NE(ctx.FindScenario("cavity_long"), nullptr) << ctx.scenario_load_errors;
  EXPECT_EQ(ctx.FindScenario("cavity_long")->spec.time.limit_s, 100.0);
  EXPECT_EQ(ctx.FindScenario("cavity_long")->spec.scene_path, ctx.FindScenario("cavity_exploration")->spec.scene_path);
  screen.reset();
  fs::remove_all(dir);
}

}  // namespace
}  // namespace pliant::app::gui
