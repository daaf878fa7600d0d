// Scene files: the shipped scenes parse, load and sit in the PHANToM Desktop workspace; their demo
// scripts reach the anatomy; every validation rule gives its file:line: field message; raw meshes
// (a real scan) go through import + bake, baked files load; the rod, config and preset forms of an
// instrument agree.

#include "pliant/haptics/scene.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <unistd.h>

#include "../core/procedural_meshes.h"
#include "pliant/core/baked_mesh.h"
#include "pliant/core/instrument_preset.h"

namespace pliant::haptics {
namespace {

namespace fs = std::filesystem;
using core::Status;

const char* const kShippedScenes[] = {"canal_niti", "cavity_molar", "sulcus_probe",
                                      "vessel_probe"};

bool PrintTables() {
  const char* v = std::getenv("PLIANT_PRINT_TABLES");
  return v != nullptr && v[0] == '1';
}

std::string ScenePath(const std::string& name) {
  return std::string(PLIANT_ASSET_DIR) + "/scenes/" + name + ".json";
}
std::string ScriptPath(const std::string& name) {
  return std::string(PLIANT_ASSET_DIR) + "/scripts/" + name + ".json";
}

class SceneTest : public ::testing::Test {
 protected:
  void SetUp() override {
    AddSceneSearchPath(PLIANT_ANATOMY_DIR);
    dir_ = fs::temp_directory_path() /
           ("pliant_scene_test_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  std::string Write(const std::string& name, const std::string& text) const {
    const std::string path = (dir_ / name).string();
    std::ofstream(path) << text;
    return path;
  }
  // Saves a closed 4 mm ball (an icosphere) with SaveBakedMesh as ball.bin in the temporary
  // directory; `body` gets the body saved.
  void SaveBall(core::CollisionBody* body) const {
    core::BakedMesh baked;
    ASSERT_TRUE(core::MakeCollisionBody(core::test::Icosphere(2, 0.004), true, body).ok());
    baked.info.source_file = "ball.stl";
    baked.info.source_format = "stl-binary";
    baked.info.triangles = body->mesh.num_triangles();
    baked.info.vertices = body->mesh.num_vertices();
    baked.info.input_triangles = baked.info.triangles;
    baked.info.components = 1;
    baked.info.closed = true;
    baked.bodies.push_back(*body);
    ASSERT_TRUE(core::SaveBakedMesh(baked, (dir_ / "ball.bin").string()).ok());
  }
  // Parses `text` as "s.json" in the temporary directory.
  Status Parse(const std::string& text, SceneSpec* spec) const {
    return ParseSceneText(text, "s.json", dir_.string(), spec);
  }
  fs::path dir_;
};

// ---- Shipped scenes ----------------------------------------------------------------------------

// Loaded shipped scenes, shared by the tests below (each load bakes its meshes: seconds).
const LoadedScene& Shipped(const std::string& name) {
  static std::map<std::string, LoadedScene> cache;
  auto it = cache.find(name);
  if (it == cache.end()) {
    AddSceneSearchPath(PLIANT_ANATOMY_DIR);
    SceneSpec spec;
    const Status p = ParseSceneFile(ScenePath(name), &spec);
    EXPECT_TRUE(p.ok()) << p.message();
    LoadedScene loaded;
    if (p.ok()) {
      const Status l = LoadScene(spec, &loaded);
      EXPECT_TRUE(l.ok()) << l.message();
    }
    it = cache.emplace(name, std::move(loaded)).first;
  }
  return it->second;
}

TEST_F(SceneTest, ShippedScenesParseAndLoad) {
  int defaults = 0;
  for (const char* name : kShippedScenes) {
    const LoadedScene& scene = Shipped(name);
    ASSERT_FALSE(scene.objects.empty()) << name;
    EXPECT_EQ(scene.spec.name, name);
    EXPECT_FALSE(scene.spec.description.empty()) << name;
    EXPECT_EQ(scene.bodies.size(), scene.spec.objects.size());
    EXPECT_EQ(scene.triangles.size(), scene.spec.objects.size());
    for (size_t i = 0; i < scene.objects.size(); ++i) {
      EXPECT_GT(scene.triangles[i], 0) << name << " object " << i;
      EXPECT_EQ(scene.objects[i].body, scene.bodies[i].get());
      EXPECT_TRUE(scene.bodies[i]->closed) << name << " object " << i;
    }
    defaults += scene.spec.is_default ? 1 : 0;
  }
  EXPECT_EQ(defaults, 1);
  EXPECT_TRUE(Shipped("cavity_molar").spec.is_default);
  EXPECT_EQ(Shipped("cavity_molar").spec.instrument.preset, "dental_explorer");
  EXPECT_EQ(Shipped("canal_niti").spec.instrument.preset, "niti_file_25_02");
  EXPECT_EQ(Shipped("canal_niti").spec.simulation.model, core::ToolModelKind::kCorotational);
  EXPECT_EQ(Shipped("vessel_probe").spec.simulation.model, core::ToolModelKind::kCorotational);
  EXPECT_EQ(Shipped("sulcus_probe").spec.objects.size(), 2u);
}

TEST_F(SceneTest, ShippedAnatomyLiesInsideThePhantomDesktopWorkspace) {
  const DeviceLimits desk = PhantomDesktopLimits();
  for (const char* name : kShippedScenes) {
    const LoadedScene& scene = Shipped(name);
    for (size_t i = 0; i < scene.objects.size(); ++i) {
      const core::CollisionObject& o = scene.objects[i];
      Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = -lo;
      for (const Eigen::Vector3d& v : o.body->mesh.vertices_m) {
        const Eigen::Vector3d w = o.pose.rotation * v + o.pose.position_m;
        lo = lo.cwiseMin(w);
        hi = hi.cwiseMax(w);
      }
      if (PrintTables()) {
        std::printf("%-13s %-8s %6d triangles, world box [%.1f %.1f %.1f] .. [%.1f %.1f %.1f] mm\n",
                    name, scene.spec.objects[i].name.c_str(), scene.triangles[i], lo.x() * 1e3,
                    lo.y() * 1e3, lo.z() * 1e3, hi.x() * 1e3, hi.y() * 1e3, hi.z() * 1e3);
      }
      EXPECT_TRUE((lo.array() >= desk.workspace_min_m.array()).all() &&
                  (hi.array() <= desk.workspace_max_m.array()).all())
          << name << " " << scene.spec.objects[i].name << ": [" << lo.transpose() << "] .. ["
          << hi.transpose() << "]";
      // Renderable: at or below the device's passive stiffness at its nominal rate.
      EXPECT_LE(o.material.stiffness_n_per_m, scene.spec.device.limits.max_stiffness_n_per_m)
          << name;
    }
  }
}

// ---- Demo scripts reach the anatomy ------------------------------------------------------------

// The script's start pose and its move targets (world <- stylus, m), read minimally: enough to
// place the rest rod, not a player.
struct ScriptPoses {
  core::Pose start;
  std::vector<core::Pose> moves;
};

core::Pose ReadPose(const nlohmann::json& position, const nlohmann::json* rotation, double unit,
                    const core::Pose& previous) {
  core::Pose p = previous;
  p.position_m = Eigen::Vector3d(position[0].get<double>(), position[1].get<double>(),
                                 position[2].get<double>()) * unit;
  if (rotation != nullptr) {
    const nlohmann::json& q = *rotation;
    p.rotation = Eigen::Quaterniond(q[0].get<double>(), q[1].get<double>(), q[2].get<double>(),
                                    q[3].get<double>())
                     .normalized()
                     .toRotationMatrix();
  }
  return p;
}

ScriptPoses ReadScript(const std::string& path) {
  std::ifstream in(path);
  const nlohmann::json j = nlohmann::json::parse(in);
  const double unit = j.value("units", std::string("m")) == "mm" ? 1e-3 : 1.0;
  ScriptPoses s;
  const nlohmann::json& st = j.at("start");
  s.start = ReadPose(st.at("position"), st.contains("rotation") ? &st.at("rotation") : nullptr,
                     unit, core::Pose());
  core::Pose current = s.start;
  for (const nlohmann::json& seg : j.at("segments")) {
    if (seg.at("type") != "move") continue;
    current = ReadPose(seg.at("to"), seg.contains("rotation") ? &seg.at("rotation") : nullptr,
                       unit, current);
    s.moves.push_back(current);
  }
  return s;
}

// Penetrating contacts of the rest rod of `scene` with the stylus at `stylus` (world <-
// stylus), collided once (fresh collider: no history, no swept test) against the scene.
std::vector<core::RodContact> RestRodContacts(const LoadedScene& scene, const core::Pose& stylus) {
  core::RodModel model;
  EXPECT_TRUE(core::CompileRod(scene.spec.instrument.rod, &model).ok());
  core::RodCapsules capsules = core::MakeRodCapsules(model);
  const core::Pose& mount = scene.spec.instrument.mount;
  const Eigen::Matrix3d r = stylus.rotation * mount.rotation;
  const Eigen::Vector3d t = stylus.rotation * mount.position_m + stylus.position_m;
  for (Eigen::Vector3d& p : capsules.node_position_m) p = r * p + t;
  core::RodCollider collider;
  core::RodCollisionOptions options;
  options.max_contacts = 1024;
  EXPECT_TRUE(collider
                  .Reset(model.num_elements, static_cast<int>(scene.objects.size()), options)
                  .ok());
  std::vector<core::RodContact> contacts;
  core::RodCollisionStats stats;
  collider.Collide(scene.objects, capsules, &contacts, &stats);
  EXPECT_FALSE(stats.rejected_input);
  EXPECT_EQ(stats.dropped_contacts, 0);
  std::vector<core::RodContact> touching;
  for (const core::RodContact& c : contacts) {
    if (c.penetration_depth_m <= 0.0) continue;
    touching.push_back(c);
    if (PrintTables()) {
      std::printf("    %-8s element %2d s %6.2f mm depth %.3f mm\n",
                  scene.spec.objects[c.object].name.c_str(), c.element, c.arc_length_m * 1e3,
                  c.penetration_depth_m * 1e3);
    }
  }
  return touching;
}

// Index of the script's move target farthest from its start.
size_t DeepestMove(const ScriptPoses& script) {
  size_t deepest = 0;
  for (size_t k = 0; k < script.moves.size(); ++k) {
    if ((script.moves[k].position_m - script.start.position_m).norm() >
        (script.moves[deepest].position_m - script.start.position_m).norm()) {
      deepest = k;
    }
  }
  return deepest;
}

// Each demo script's deepest move (the target farthest from the start) puts the rest rod into
// the anatomy (penetration > 0 on the target object(s)); its start pose touches nothing. The
// scripts also stay in the workspace.
TEST_F(SceneTest, ShippedScriptsReachTheAnatomy) {
  const DeviceLimits desk = PhantomDesktopLimits();
  for (const char* name : kShippedScenes) {
    const LoadedScene& scene = Shipped(name);
    ASSERT_FALSE(scene.objects.empty()) << name;
    const ScriptPoses script = ReadScript(ScriptPath(name));
    ASSERT_FALSE(script.moves.empty()) << name;
    for (size_t k = 0; k < script.moves.size(); ++k) {
      const core::Pose& m = script.moves[k];
      EXPECT_TRUE((m.position_m.array() >= desk.workspace_min_m.array()).all() &&
                  (m.position_m.array() <= desk.workspace_max_m.array()).all())
          << name << " move " << k << " leaves the workspace: " << m.position_m.transpose();
    }
    if (PrintTables()) std::printf("%s: start\n", name);
    const std::vector<core::RodContact> at_start = RestRodContacts(scene, script.start);
    const size_t deepest = DeepestMove(script);
    if (PrintTables()) std::printf("%s: deepest move %zu\n", name, deepest);
    const std::vector<core::RodContact> at_depth =
        RestRodContacts(scene, script.moves[deepest]);
    EXPECT_TRUE(at_start.empty()) << name;
    EXPECT_FALSE(at_depth.empty()) << name;
  }
}

// What touches is the working end: the explorer's point (the last 3 mm of its 27 mm), the file
// below the canal orifice (7 mm below the occlusal reference, 12.5 mm from its tip at the
// deepest move; 1 mm of slack), the probe's ball in the gingiva, the wire past the entry (20 mm
// of its 60 mm stay outside at the deepest move).
TEST_F(SceneTest, DemoScriptsTouchWithTheWorkingEnd) {
  struct Case {
    const char* scene;
    double min_arc_m;        // contacts lie at arc length >= this (m)
    const char* must_touch;  // object that must be touched
  };
  const Case cases[] = {{"cavity_molar", 24.0e-3, "crown"},
                        {"canal_niti", 11.5e-3, "tooth"},
                        {"sulcus_probe", 18.0e-3, "gingiva"},
                        {"vessel_probe", 20.0e-3, "vessel"}};
  for (const Case& c : cases) {
    const LoadedScene& scene = Shipped(c.scene);
    ASSERT_FALSE(scene.objects.empty());
    const ScriptPoses script = ReadScript(ScriptPath(c.scene));
    bool touched = false;
    for (const core::RodContact& k : RestRodContacts(scene, script.moves[DeepestMove(script)])) {
      EXPECT_GE(k.arc_length_m, c.min_arc_m) << c.scene << " element " << k.element;
      touched = touched || scene.spec.objects[k.object].name == c.must_touch;
    }
    EXPECT_TRUE(touched) << c.scene;
  }
}

// ---- Validation rules --------------------------------------------------------------------------

// A valid scene, one key per line, so each case below knows its line numbers.
const char* const kBase =
    "{\n"                                                   // 1
    "  \"schema\": 1,\n"                                    // 2
    "  \"instrument\": {\"preset\": \"periodontal_probe\"},\n"  // 3
    "  \"objects\": [\n"                                    // 4
    "    {\"name\": \"crown\",\n"                           // 5
    "     \"mesh\": \"@anatomy/molar_crown.stl\",\n"        // 6
    "     \"contact\": {\"stiffness\": 1000}}\n"            // 7
    "  ]\n"                                                 // 8
    "}\n";                                                  // 9

std::string Replace(std::string text, const std::string& from, const std::string& to) {
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

TEST_F(SceneTest, BaseSceneIsValid) {
  SceneSpec spec;
  const Status s = Parse(kBase, &spec);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(spec.name, "s");
  EXPECT_EQ(spec.objects[0].name, "crown");
  EXPECT_FALSE(spec.objects[0].baked);
  EXPECT_DOUBLE_EQ(spec.objects[0].unit_scale_m, 1e-3);  // STL default: mm, as `pliant bake`
  EXPECT_DOUBLE_EQ(spec.servo_rate_hz, 1000.0);
  EXPECT_EQ(spec.device.kind, DeviceKind::kSimulated);
  EXPECT_DOUBLE_EQ(spec.device.limits.max_stiffness_n_per_m, 1480.0);
  EXPECT_DOUBLE_EQ(spec.simulation.filter.dt_s, 1e-3);
}

TEST_F(SceneTest, NestingDeeperThan64LevelsIsRefusedWithItsLine) {
  // Issue 14: 100,000 nested arrays as a value crashed the checker's message (a recursive dump).
  SceneSpec spec;
  const Status s =
      Parse(Replace(kBase, "1000", std::string(100000, '[') + std::string(100000, ']')), &spec);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.message(),
            "s.json:7: invalid JSON: the scene nests arrays and objects more than 64 levels deep");
}

TEST_F(SceneTest, EveryRuleNamesFileLineAndField) {
  struct Case {
    std::string text;
    std::string expected;  // the message must contain this
  };
  const std::string obj = "    {\"name\": \"crown\",\n";
  const std::string contact = "     \"contact\": {\"stiffness\": 1000}}\n";
  const std::string inst = "  \"instrument\": {\"preset\": \"periodontal_probe\"},\n";
  const Case cases[] = {
      {Replace(kBase, "1000", "-5"),
       "s.json:7: objects[0].contact.stiffness must be a finite number > 0 (got -5)"},
      {Replace(kBase, "1000", "\"stiff\""),
       "s.json:7: objects[0].contact.stiffness must be a finite number > 0 (got \"stiff\")"},
      {Replace(kBase, "1000}", "1000, \"damping\": -1}"),
       "s.json:7: objects[0].contact.damping must be a finite number >= 0 (got -1)"},
      {Replace(kBase, "1000}", "1000, \"mu_static\": 0.1, \"mu_dynamic\": 0.3}"),
       "s.json:7: objects[0].contact.mu_dynamic must be <= mu_static (0.1) (got 0.3)"},
      {Replace(kBase, obj, "    {\"name\": \"crown\", \"colour\": 1,\n"),
       "s.json:5: unknown key objects[0].colour (expected one of: \"name\", \"mesh\""},
      {Replace(kBase, "  \"schema\": 1,\n", "  \"schema\": 2,\n"),
       "s.json:2: schema must be an integer in 1..1 (got 2)"},
      {Replace(kBase, "  \"schema\": 1,\n", ""), "s.json:1: schema is required"},
      {Replace(kBase, "{\"stiffness\": 1000}}", "{}}"),
       "s.json:7: objects[0].contact.stiffness is required"},
      {Replace(kBase, "  \"schema\": 1,\n", "  \"schema\": 1, \"colour\": 2,\n"),
       "s.json:2: unknown key colour (expected one of: \"schema\""},
      {Replace(kBase, "periodontal_probe", "curette"),
       "s.json:3: instrument.preset must be a known preset: one of \"dental_explorer\", "
       "\"niti_file_25_02\", \"periodontal_probe\", \"surgical_probe\" (got \"curette\")"},
      {Replace(kBase, "{\"preset\": \"periodontal_probe\"}",
               "{\"preset\": \"periodontal_probe\", \"config\": \"x.json\"}"),
       "s.json:3: instrument must give exactly one of \"preset\", \"rod\" or \"config\" (got 2)"},
      {Replace(kBase, contact, contact + "    ,{\"name\": \"crown\", \"mesh\": "
                                         "\"@anatomy/molar_crown.stl\", \"contact\": "
                                         "{\"stiffness\": 5}}\n"),
       "s.json:8: objects[1].name must be unique in the scene (\"crown\" is used twice)"},
      {Replace(kBase, "@anatomy/molar_crown.stl", "nothere.stl"),
       "s.json:6: objects[0].mesh of object \"crown\": mesh file not found: " +
           (dir_ / "nothere.stl").string()},
      {Replace(kBase, "@anatomy/molar_crown.stl", "@anatomy/nothere.stl"),
       "s.json:6: objects[0].mesh of object \"crown\": \"@anatomy/nothere.stl\" not found in "
       "the anatomy search path ("},
      {Replace(kBase, obj, obj + "     \"pose\": {\"rotation\": [0, 0, 0, 0]},\n"),
       "s.json:6: objects[0].pose.rotation must be a non-zero quaternion"},
      {Replace(kBase, obj, obj + "     \"pose\": {\"position\": [0, 0]},\n"),
       "s.json:6: objects[0].pose.position must be an array of 3 numbers (got [0,0])"},
      {Replace(kBase, obj, obj + "     \"units\": \"ft\",\n"),
       "s.json:6: objects[0].units must be one of \"m\", \"mm\", \"cm\", \"um\", \"in\" (got "
       "\"ft\")"},
      {Replace(kBase, obj, obj + "     \"holes\": \"close\",\n"),
       "s.json:6: objects[0].holes must be one of \"fill\", \"open\" (got \"close\")"},
      {Replace(kBase, obj, obj + "     \"max_triangles\": 3,\n"),
       "s.json:6: objects[0].max_triangles must be 0 (no limit) or >= 4 (got 3)"},
      {Replace(kBase, inst, inst + "  \"servo\": {\"rate_hz\": 100},\n"),
       "s.json:4: servo.rate_hz must be a finite number in [500, 10000] (got 100)"},
      {Replace(kBase, inst, inst + "  \"servo\": {\"rate_hz\": 20000},\n"),
       "s.json:4: servo.rate_hz must be a finite number in [500, 10000] (got 20000)"},
      {Replace(kBase, inst, inst + "  \"device\": {\"type\": \"haptx\"},\n"),
       "s.json:4: device.type must be one of \"simulated\", \"scripted\", \"phantom\" (got "
       "\"haptx\")"},
      {Replace(kBase, inst, inst + "  \"device\": {\"limits\": {\"peak_force\": 1.0}},\n"),
       "s.json:4: device.limits "},  // continuous 1.75 > peak 1.0 (ValidateDeviceLimits)
      {Replace(kBase, inst, inst + "  \"device\": {\"limits\": {\"max_stiffness\": 0}},\n"),
       "s.json:4: device.limits.max_stiffness must be a finite number > 0 (got 0)"},
      {Replace(kBase, inst, inst + "  \"device\": {\"limits\": {\"workspace_min\": [0, 0]}},\n"),
       "s.json:4: device.limits.workspace_min must be an array of 3 numbers"},
      {Replace(kBase, inst, inst + "  \"device\": {\"limits\": {\"peak\": 7}},\n"),
       "s.json:4: unknown key device.limits.peak (expected one of: \"workspace_min\""},
      {Replace(kBase, inst, inst + "  \"device\": {\"hand\": {\"stiffness\": -1}},\n"),
       "s.json:4: device.hand.stiffness must be a finite number > 0 (got -1)"},
      {Replace(kBase, inst, inst + "  \"simulation\": {\"model\": \"nonlinear\"},\n"),
       "s.json:4: simulation.model must be one of \"linear\", \"corotational\" (got "
       "\"nonlinear\")"},
      {Replace(kBase, inst, inst + "  \"simulation\": {\"solver\": \"cg\"},\n"),
       "s.json:4: simulation.solver must be one of \"block_cholesky\""},
      {Replace(kBase, inst, inst + "  \"simulation\": {\"collide_every\": 0},\n"),
       "s.json:4: simulation.collide_every must be an integer in 1..1000 (got 0)"},
      {Replace(kBase, inst, inst + "  \"simulation\": {\"newton_iterations\": 2.5},\n"),
       "s.json:4: simulation.newton_iterations must be an integer in 1..100 (got 2.5)"},
      {Replace(kBase, inst, inst + "  \"simulation\": {\"margin\": -0.001},\n"),
       "s.json:4: simulation.margin must be a finite number in [0, 0.01] (got -0.001)"},
      {Replace(kBase, inst, inst + "  \"simulation\": {\"collision\": \"sdf\"},\n"),
       "s.json:4: simulation.collision must be one of \"exact\", \"distance_field\" (got \"sdf\")"},
      {Replace(kBase, inst, inst + "  \"simulation\": {\"field_voxel\": 1e-4},\n"),
       "s.json:4: simulation.field_voxel is a parameter of \"collision\": \"distance_field\" only"},
      {Replace(kBase, inst,
               inst + "  \"simulation\": {\"collision\": \"distance_field\", \"field_voxel\": 0.01},\n"),
       "s.json:4: simulation.field_voxel must be a finite number in [1e-06, 0.001] (got 0.01)"},
      {Replace(kBase, inst, inst + "  \"simulation\": {\"force_shading\": 1},\n"),
       "s.json:4: simulation.force_shading must be true or false"},
      {Replace(kBase, inst, inst + "  \"simulation\": {\"scheme\": \"explicit\"},\n"),
       "s.json:4: simulation.scheme must be one of \"implicit\", \"staggered\""},
      {Replace(kBase, inst, inst + "  \"simulation\": {\"tangential_stiffness_ratio\": 0},\n"),
       "s.json:4: simulation.tangential_stiffness_ratio must be a finite number in (0, 100]"},
      {Replace(kBase, inst, inst + "  \"simulation\": {\"filter\": {\"type\": \"kalman\"}},\n"),
       "s.json:4: simulation.filter.type must be one of \"none\", \"linear\", \"slew\", "
       "\"critically_damped\" (got \"kalman\")"},
      {Replace(kBase, inst,
               inst + "  \"simulation\": {\"filter\": {\"type\": \"slew\", "
                      "\"interpolation_ticks\": 4}},\n"),
       "s.json:4: simulation.filter.interpolation_ticks is a parameter of \"type\": \"linear\" "
       "only"},
      {Replace(kBase, inst,
               inst + "  \"simulation\": {\"filter\": {\"type\": \"critically_damped\", "
                      "\"natural_frequency_hz\": 5000}},\n"),
       "s.json:4: simulation.filter.natural_frequency_hz must be a finite number in (0, 1000]"},
      {Replace(kBase, "\"schema\": 1,", "\"schema\": 1, \"schema\": 1,"),
       "s.json:2: duplicate key schema"},
      {Replace(kBase, "\"mesh\": \"@anatomy/molar_crown.stl\",", "\"mesh\": \"a\" \"b\","),
       "s.json:6: invalid JSON: "},
      {Replace(kBase, "1000", "1e999"), "s.json: invalid JSON: "},
      {"[1, 2]", "s.json:1: the scene must be a JSON object {...} (got [1,2])"},
      {Replace(kBase, "{\"preset\": \"periodontal_probe\"}",
               "{\"preset\": \"periodontal_probe\", \"mount\": {\"rotation\": [1, 0]}}"),
       "s.json:3: instrument.mount.rotation must be a quaternion [w, x, y, z] (4 numbers)"},
      {Replace(kBase, "{\"preset\": \"periodontal_probe\"}",
               "{\"preset\": \"periodontal_probe\", \"elements\": 0}"),
       "s.json:3: instrument.elements must be an integer in 1..1000 (got 0)"},
      {Replace(kBase, "{\"preset\": \"periodontal_probe\"}", "{\"preset\": \"dental_explorer\", "
                                                             "\"elements\": 8}"),
       "s.json:3: instrument does not compile: \"elements\" must be >= the number of polyline "
       "segments (16, got 8)"},
  };
  for (const Case& c : cases) {
    SceneSpec spec;
    spec.name = "untouched";
    const Status s = Parse(c.text, &spec);
    EXPECT_FALSE(s.ok()) << c.expected;
    EXPECT_NE(s.message().find(c.expected), std::string::npos)
        << "message:  " << s.message() << "\nexpected: " << c.expected;
    EXPECT_EQ(spec.name, "untouched") << "written on error: " << c.expected;
  }
}

TEST_F(SceneTest, RodFormErrorsPointAtTheRodField) {
  const std::string text =
      "{\n"
      "  \"schema\": 1,\n"
      "  \"instrument\": {\"rod\": {\n"
      "    \"shape\": {\"type\": \"straight\",\n"
      "              \"length\": -0.02},\n"
      "    \"section\": {\"radius\": 0.0005},\n"
      "    \"material\": {\"preset\": \"stainless\"}}},\n"
      "  \"objects\": [{\"mesh\": \"@anatomy/molar_crown.stl\", \"contact\": {\"stiffness\": 1}}]\n"
      "}\n";
  SceneSpec spec;
  Status s = Parse(text, &spec);
  EXPECT_NE(s.message().find("s.json:5: instrument.rod: \"shape.length\" must be a finite number > 0 "
                             "(got -0.02)"),
            std::string::npos)
      << s.message();
  // Keys of `pliant rod` that a scene decides elsewhere are not accepted in the rod form.
  s = Parse(Replace(text, "\"material\": {\"preset\": \"stainless\"}}",
                    "\"material\": {\"preset\": \"stainless\"}, \"loads\": []}"),
            &spec);
  EXPECT_NE(s.message().find("unknown key instrument.rod.loads"), std::string::npos)
      << s.message();
  s = Parse(Replace(text, "{\"rod\": {", "{\"config\": \"missing.json\", \"x\": {"), &spec);
  EXPECT_NE(s.message().find("s.json:3: unknown key instrument.x"), std::string::npos)
      << s.message();
}

// A rod written out in the rod form, as a rod config file, and the preset of the same numbers
// compile to the same rod, bit for bit.
TEST_F(SceneTest, RodConfigAndPresetFormsGiveTheSameRod) {
  const std::string rod =
      "{\"shape\": {\"type\": \"straight\", \"length\": 0.02, \"direction\": [0, 0, -1]},"
      " \"section\": {\"radius_base\": 0.0005, \"radius_tip\": 0.00025},"
      " \"material\": {\"preset\": \"stainless\"}, \"elements\": 20}";
  Write("probe_rod.json", rod);
  const std::string rest =
      ", \"mount\": {\"position\": [0, 0, 0.01]}},\n"
      "  \"objects\": [{\"mesh\": \"@anatomy/molar_crown.stl\", \"contact\": {\"stiffness\": 1}}]\n"
      "}\n";
  SceneSpec a, b, c;
  Status s = Parse("{\"schema\": 1, \"instrument\": {\"preset\": \"periodontal_probe\"" + rest, &a);
  ASSERT_TRUE(s.ok()) << s.message();
  s = Parse("{\"schema\": 1, \"instrument\": {\"rod\": " + rod + rest, &b);
  ASSERT_TRUE(s.ok()) << s.message();
  s = Parse("{\"schema\": 1, \"instrument\": {\"config\": \"probe_rod.json\"" + rest, &c);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(a.instrument.preset, "periodontal_probe");
  EXPECT_TRUE(b.instrument.preset.empty());
  for (const SceneSpec* other : {&b, &c}) {
    core::RodModel ma, mo;
    ASSERT_TRUE(core::CompileRod(a.instrument.rod, &ma).ok());
    ASSERT_TRUE(core::CompileRod(other->instrument.rod, &mo).ok());
    ASSERT_EQ(ma.num_nodes, mo.num_nodes);
    EXPECT_EQ(ma.youngs_modulus_pa, mo.youngs_modulus_pa);
    EXPECT_EQ(ma.shear_modulus_pa, mo.shear_modulus_pa);
    EXPECT_EQ(ma.torsion, mo.torsion);
    for (int i = 0; i < ma.num_nodes; ++i) {
      EXPECT_EQ(ma.rest_position_m[i], mo.rest_position_m[i]) << "node " << i;
    }
    for (int e = 0; e < ma.num_elements; ++e) {
      EXPECT_EQ(ma.element_section[e].iy_m4, mo.element_section[e].iy_m4) << "element " << e;
      EXPECT_EQ(ma.element_section[e].radius_m, mo.element_section[e].radius_m);
    }
    EXPECT_EQ(other->instrument.mount.position_m, Eigen::Vector3d(0, 0, 0.01));
  }
}

TEST_F(SceneTest, QuaternionsAreNormalised) {
  SceneSpec spec;
  const Status s = Parse(Replace(kBase, "    {\"name\": \"crown\",\n",
                                 "    {\"name\": \"crown\", \"pose\": {\"rotation\": [2, 0, 0, 2]},\n"),
                         &spec);
  ASSERT_TRUE(s.ok()) << s.message();
  const Eigen::Matrix3d expected =
      Eigen::AngleAxisd(3.14159265358979323846 / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  EXPECT_LT((spec.objects[0].pose.rotation - expected).cwiseAbs().maxCoeff(), 1e-15);
}

TEST_F(SceneTest, ParseSceneFileResolvesMeshesAgainstItsDirectory) {
  // A tetrahedron as ASCII STL in mm next to the scene.
  Write("tet.stl",
        "solid t\n"
        "facet normal 0 0 -1\nouter loop\nvertex 0 0 0\nvertex 0 10 0\nvertex 10 0 0\nendloop\nendfacet\n"
        "facet normal 0 -1 0\nouter loop\nvertex 0 0 0\nvertex 10 0 0\nvertex 0 0 10\nendloop\nendfacet\n"
        "facet normal -1 0 0\nouter loop\nvertex 0 0 0\nvertex 0 0 10\nvertex 0 10 0\nendloop\nendfacet\n"
        "facet normal 1 1 1\nouter loop\nvertex 10 0 0\nvertex 0 10 0\nvertex 0 0 10\nendloop\nendfacet\n"
        "endsolid t\n");
  const std::string path =
      Write("tet_scene.json", Replace(kBase, "@anatomy/molar_crown.stl", "tet.stl"));
  SceneSpec spec;
  Status s = ParseSceneFile(path, &spec);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(spec.name, "tet_scene");
  EXPECT_EQ(spec.objects[0].mesh_path, (dir_ / "tet.stl").string());
  LoadedScene loaded;
  s = LoadScene(spec, &loaded);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(loaded.triangles[0], 4);
  EXPECT_TRUE(loaded.bodies[0]->closed);
  // 10 mm in the file is 0.01 m.
  EXPECT_NEAR(loaded.bodies[0]->mesh.vertices_m[0].cwiseAbs().maxCoeff() +
                  loaded.bodies[0]->mesh.vertices_m[1].cwiseAbs().maxCoeff() +
                  loaded.bodies[0]->mesh.vertices_m[2].cwiseAbs().maxCoeff() +
                  loaded.bodies[0]->mesh.vertices_m[3].cwiseAbs().maxCoeff(),
              0.03, 1e-15);
  // A file that is not a mesh fails at load with the scene, object and mesh named; nothing
  // partial is written.
  Write("bad.stl", "solid x\nfacet oops\n");
  s = ParseSceneText(Replace(kBase, "@anatomy/molar_crown.stl", "bad.stl"), "s.json", dir_.string(),
                     &spec);
  ASSERT_TRUE(s.ok()) << s.message();
  LoadedScene untouched;
  s = LoadScene(spec, &untouched);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.message().rfind("s.json: objects[0] (\"crown\"): mesh " + (dir_ / "bad.stl").string() +
                                  ": ",
                              0),
            0u)
      << s.message();
  EXPECT_TRUE(untouched.objects.empty());
  // Unsupported extension.
  Write("x.txt", "hello");
  s = Parse(Replace(kBase, "@anatomy/molar_crown.stl", "x.txt"), &spec);
  EXPECT_NE(s.message().find("s.json:6: objects[0].mesh of object \"crown\": "), std::string::npos)
      << s.message();
}

// A body written with SaveBakedMesh (under a name without the usual extension: the magic
// decides) loads bit for bit; raw-mesh options on it are errors.
TEST_F(SceneTest, BakedFileLoadsThroughLoadBakedMesh) {
  core::CollisionBody body;
  ASSERT_NO_FATAL_FAILURE(SaveBall(&body));
  SceneSpec spec;
  Status s = Parse(Replace(kBase, "@anatomy/molar_crown.stl", "ball.bin"), &spec);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_TRUE(spec.objects[0].baked);
  LoadedScene loaded;
  s = LoadScene(spec, &loaded);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(loaded.triangles[0], body.mesh.num_triangles());
  EXPECT_EQ(loaded.bodies[0]->mesh.vertices_m, body.mesh.vertices_m);
  EXPECT_EQ(loaded.bodies[0]->sphere.radius_m, body.sphere.radius_m);
  s = Parse(Replace(Replace(kBase, "@anatomy/molar_crown.stl", "ball.bin"),
                    "    {\"name\": \"crown\",\n", "    {\"name\": \"crown\", \"units\": \"mm\",\n"),
            &spec);
  EXPECT_NE(s.message().find("s.json:5: objects[0].units applies to raw meshes only"),
            std::string::npos)
      << s.message();
}

// simulation.force_shading: off unless the scene says so; the shipped lumen scenes say so.
TEST_F(SceneTest, ForceShadingIsASceneSettingTheLumenScenesTurnOn) {
  SceneSpec spec;
  ASSERT_TRUE(Parse(kBase, &spec).ok());
  EXPECT_FALSE(spec.simulation.force_shading);
  const std::string inst = "  \"instrument\": {\"preset\": \"periodontal_probe\"},\n";
  ASSERT_TRUE(Parse(Replace(kBase, inst, inst + "  \"simulation\": {\"force_shading\": true},\n"), &spec).ok());
  EXPECT_TRUE(spec.simulation.force_shading);
  AddSceneSearchPath(PLIANT_ANATOMY_DIR);
  for (const char* name : {"canal_niti", "vessel_probe", "vessel_navigation", "cavity_molar",
                           "cavity_exploration", "periodontal_probing", "sulcus_probe"}) {
    SceneSpec shipped;
    const Status st = ParseSceneFile(std::string(PLIANT_ASSET_DIR) + "/scenes/" + name + ".json", &shipped);
    ASSERT_TRUE(st.ok()) << st.message();
    const bool lumen = std::string(name) == "canal_niti" || std::string(name).rfind("vessel", 0) == 0;
    EXPECT_EQ(shipped.simulation.force_shading, lumen) << name;
  }
}

// "collision": "distance_field" bakes one field per closed body at load and points the objects at
// it; PrepareDistanceFields with the same options keeps that bake, with others replaces it.
TEST_F(SceneTest, ADistanceFieldSceneBakesItsFieldsAtLoad) {
  core::CollisionBody body;
  ASSERT_NO_FATAL_FAILURE(SaveBall(&body));
  const std::string inst = "  \"instrument\": {\"preset\": \"periodontal_probe\"},\n";
  SceneSpec spec;
  Status s = Parse(Replace(Replace(kBase, "@anatomy/molar_crown.stl", "ball.bin"), inst,
                           inst + "  \"simulation\": {\"collision\": \"distance_field\", "
                                  "\"field_voxel\": 0.0002},\n"),
                   &spec);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(spec.simulation.collision, core::CollisionMethod::kDistanceField);
  EXPECT_EQ(spec.simulation.field.voxel_m, 0.0002);
  LoadedScene loaded;
  ASSERT_TRUE(LoadScene(spec, &loaded).ok());
  ASSERT_EQ(loaded.fields.size(), 1u);
  ASSERT_NE(loaded.fields[0], nullptr);
  EXPECT_EQ(loaded.objects[0].field, loaded.fields[0].get());
  EXPECT_EQ(loaded.fields[0]->voxel_m(), 0.0002);
  // On the ball's surface the field reads 0 to within the interpolation (4 mm radius, 0.2 mm
  // voxels of a faceted ball: a few micrometres).
  core::DistanceSample sample;
  ASSERT_TRUE(loaded.fields[0]->Sample(loaded.bodies[0]->mesh.vertices_m[0], &sample));
  EXPECT_LT(std::abs(sample.distance_m), 2e-5);
  const core::DistanceField* first = loaded.fields[0].get();
  ASSERT_TRUE(PrepareDistanceFields(spec.simulation.field, &loaded).ok());
  EXPECT_EQ(loaded.fields[0].get(), first);
  const core::DistanceFieldOptions coarser = core::FieldOptionsForVoxel(0.0004);
  ASSERT_TRUE(PrepareDistanceFields(coarser, &loaded).ok());
  EXPECT_EQ(loaded.fields[0]->voxel_m(), 0.0004);
  EXPECT_EQ(loaded.objects[0].field, loaded.fields[0].get());
  // The exact scene bakes nothing.
  Status e = Parse(Replace(kBase, "@anatomy/molar_crown.stl", "ball.bin"), &spec);
  ASSERT_TRUE(e.ok()) << e.message();
  LoadedScene exact;
  ASSERT_TRUE(LoadScene(spec, &exact).ok());
  EXPECT_TRUE(exact.fields.empty());
  EXPECT_EQ(exact.objects[0].field, nullptr);
}

// A real intraoral-scan crown (shared meshes, mm OBJ) goes through import + bake + body, with
// a triangle budget.
TEST_F(SceneTest, RawSharedMeshLoadsThroughImportAndBake) {
  const fs::path mesh = fs::path(PLIANT_SHARED_MESH_DIR) / "molar_crown_fdi36.obj";
  if (!fs::is_regular_file(mesh)) GTEST_SKIP() << "shared mesh " << mesh << " not found";
  SceneSpec spec;
  Status s = Parse(Replace(Replace(kBase, "@anatomy/molar_crown.stl", mesh.string()),
                           "    {\"name\": \"crown\",\n",
                           "    {\"name\": \"crown\", \"units\": \"mm\", \"max_triangles\": 4000,\n"),
                   &spec);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_FALSE(spec.objects[0].baked);
  LoadedScene loaded;
  s = LoadScene(spec, &loaded);
  ASSERT_TRUE(s.ok()) << s.message();
  // 5,588 triangles simplified to the budget; closed (the scan is closed and manifold).
  EXPECT_LE(loaded.triangles[0], 4000);
  EXPECT_GT(loaded.triangles[0], 3000);
  EXPECT_TRUE(loaded.bodies[0]->closed);
  // 11.8 x 6.9 x 12.1 mm (README): the mm unit reached the mesh. Simplification moves the
  // surface by its Hausdorff error (tens of micrometres at this budget): 0.2 mm.
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1.0), hi = -lo;
  for (const Eigen::Vector3d& v : loaded.bodies[0]->mesh.vertices_m) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  const Eigen::Vector3d extent_mm = (hi - lo) * 1e3;
  EXPECT_NEAR(extent_mm.x(), 11.8, 0.2);
  EXPECT_NEAR(extent_mm.y(), 6.9, 0.2);
  EXPECT_NEAR(extent_mm.z(), 12.1, 0.2);
}

TEST_F(SceneTest, SearchPathsListAddedDirectoriesFirst) {
  AddSceneSearchPath(dir_.string());
  const std::vector<std::string> paths = SceneSearchPaths();
  ASSERT_FALSE(paths.empty());
  EXPECT_EQ(paths.front(), dir_.string());
  // The executable's ../assets/anatomy comes last.
  EXPECT_NE(paths.back().find("assets/anatomy"), std::string::npos);
}

}  // namespace
}  // namespace pliant::haptics
