// The trainee screen driven through Act() as the UI script drives it, drawn every frame into an
// ImGui context over a hidden GLFW window (OpenGL 3.3 core, for the 3D view): pick, instructions,
// a scripted attempt scored as RunSession scores it, the result with the learning curve, an
// interactive attempt steered through the "stylus" action and ended by Esc.
#include "gui/trainee_screen.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <map>
#include <thread>

#define GL_GLEXT_PROTOTYPES
#include <GL/gl.h>
#include <GL/glext.h>
#include <GLFW/glfw3.h>
#include <backends/imgui_impl_opengl3.h>
#include <imgui.h>
#include <opencv2/imgcodecs.hpp>

#include <fstream>
#include <libpq-fe.h>

#include "test_classroom.h"
#include "gui/app_context.h"
#include "classroom_config.h"
#include "pliant/curriculum/classroom.h"
#include "pliant/curriculum/recording.h"
#include "gui/i18n.h"
#include "gui/screen.h"
#include "gui/view3d.h"
#include "pliant/curriculum/session_run.h"
#include "pliant/haptics/stylus_script.h"

namespace pliant::app::gui {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;

bool SameBits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

class TraineeScreenTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(glfwInit()) << "no display (run through with_display.sh)";
    glfwWindowHint(GLFW_VISIBLE, GLFW_FALSE);
    glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
    glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
    glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
    glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
    window_ = glfwCreateWindow(1280, 800, "trainee_screen_test", nullptr, nullptr);
    ASSERT_NE(window_, nullptr);
    glfwMakeContextCurrent(window_);
    view_ = std::make_unique<View3D>();
    ASSERT_TRUE(view_->Init().ok());
    ImGui::CreateContext();
    ImGuiIO& io = ImGui::GetIO();
    io.IniFilename = nullptr;
    io.DisplaySize = ImVec2(1280, 800);
    unsigned char* pixels = nullptr;
    int w = 0, h = 0;
    io.Fonts->GetTexDataAsRGBA32(&pixels, &w, &h);  // builds the atlas (no renderer needed)
    io.KeyMap[ImGuiKey_Escape] = 27;
    ASSERT_TRUE(ImGui_ImplOpenGL3_Init("#version 330 core"));
    // An offscreen target for the captures (a hidden window's own framebuffer is undefined).
    glGenFramebuffers(1, &fbo_);
    glGenRenderbuffers(1, &rbo_);
    glBindRenderbuffer(GL_RENDERBUFFER, rbo_);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, 1280, 800);
    glBindFramebuffer(GL_FRAMEBUFFER, fbo_);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, rbo_);
    ASSERT_EQ(glCheckFramebufferStatus(GL_FRAMEBUFFER), static_cast<GLenum>(GL_FRAMEBUFFER_COMPLETE));
    glBindFramebuffer(GL_FRAMEBUFFER, 0);

    const fs::path dir = fs::path(PLIANT_ARTIFACT_DIR) / "trainee_screen_test" /
                         ::testing::UnitTest::GetInstance()->current_test_info()->name();
    fs::remove_all(dir);
    fs::create_directories(dir);
    dir_ = dir.string();
    ctx_.db_path = (dir / "pliant.db").string();
    ASSERT_TRUE(curriculum::Database::Open(ctx_.db_path, true, &ctx_.db).ok());
    ReloadScenarios(ctx_);
    ASSERT_NE(ctx_.FindScenario("cavity_exploration"), nullptr);
    ctx_.view = view_.get();
    ctx_.automation = true;
    ctx_.pliant_version = "test";
    ctx_.content_x = 0;
    ctx_.content_y = 40;
    ctx_.content_w = 1280;
    ctx_.content_h = 730;
    screen_ = MakeTraineeScreen();
    screen_->Enter(ctx_);
  }
  void TearDown() override {
    screen_.reset();  // a running attempt stops and joins here
    if (ImGui::GetCurrentContext() != nullptr) {
      ImGui_ImplOpenGL3_Shutdown();
      ImGui::DestroyContext();
    }
    if (fbo_ != 0) glDeleteFramebuffers(1, &fbo_);
    if (rbo_ != 0) glDeleteRenderbuffers(1, &rbo_);
    view_.reset();
    if (window_ != nullptr) glfwDestroyWindow(window_);
    glfwTerminate();
  }
  // One frame as the app draws it: NewFrame, the screen, Render (the draw data is not drawn).
  // With `capture`: drawn into the offscreen target and written to the test's artifact folder
  // as NAME.png (for a person to look at; nothing is asserted on the pixels).
  void Frame(bool escape = false, const std::string& capture = "") {
    ImGuiIO& io = ImGui::GetIO();
    io.DeltaTime = 1.0f / 60.0f;
    io.KeysDown[27] = escape;
    ImGui_ImplOpenGL3_NewFrame();
    ImGui::NewFrame();
    ctx_.servo = ServoStatus();
    screen_->Draw(ctx_);
    ImGui::Render();
    ++ctx_.frame;
    if (capture.empty()) return;
    glBindFramebuffer(GL_FRAMEBUFFER, fbo_);
    glViewport(0, 0, 1280, 800);
    glClearColor(0.08f, 0.09f, 0.10f, 1.0f);
    glClear(GL_COLOR_BUFFER_BIT);
    ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
    cv::Mat rgba(800, 1280, CV_8UC4);
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    glReadPixels(0, 0, 1280, 800, GL_BGRA, GL_UNSIGNED_BYTE, rgba.data);
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    cv::Mat flipped;
    cv::flip(rgba, flipped, 0);
    cv::imwrite(dir_ + "/" + capture + ".png", flipped);
  }
  // Where the scenario's good script presses hardest (its sample: pose and force), from a direct
  // RunSession in virtual time.
  void HardestPress(const curriculum::ScenarioSpec& spec, haptics::ServoSample* press) {
    curriculum::LoadedScenario loaded;
    ASSERT_TRUE(curriculum::LoadScenario(spec, &loaded).ok());
    haptics::StylusScript script;
    ASSERT_TRUE(haptics::ParseStylusScriptFile(std::string(PLIANT_ASSET_DIR) + "/scripts/" + spec.name + "-good.json", &script).ok());
    curriculum::SessionRunOptions ro;
    ro.run = haptics::DefaultRunOptions(spec.scene);
    *press = haptics::ServoSample();
    ro.run.consumer = [&](const haptics::ServoSample& x) {
      if (x.contacts > 0 && x.force_n.norm() > press->force_n.norm()) *press = x;
    };
    curriculum::SessionRunResult direct;
    ASSERT_TRUE(curriculum::RunSession(loaded, script, ro, &direct).ok());
  }
  json Facts() {
    json j = json::object();
    screen_->Annotate(ctx_, &j);
    return j;
  }
  core::Status Act(const std::string& action, const json& args = json::object()) {
    return screen_->Act(ctx_, action, args);
  }
  // Frames (with a pause each) until the screen is idle; at most `max_frames` (a hang guard).
  bool FramesUntilIdle(int max_frames = 6000, int pause_ms = 5) {
    for (int i = 0; i < max_frames; ++i) {
      Frame();
      if (!screen_->Busy(ctx_)) {
        Frame();
        return true;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(pause_ms));
    }
    return false;
  }
  void Frames(int n, int pause_ms) {
    for (int i = 0; i < n; ++i) {
      Frame();
      std::this_thread::sleep_for(std::chrono::milliseconds(pause_ms));
    }
  }

  GLFWwindow* window_ = nullptr;
  GLuint fbo_ = 0, rbo_ = 0;
  std::string dir_;
  std::unique_ptr<View3D> view_;
  AppContext ctx_;
  std::unique_ptr<Screen> screen_;
};

TEST_F(TraineeScreenTest, BadActionsAreRefusedNamingActionArgumentAndRule) {
  Frame();
  auto expect_error = [&](const std::string& action, const json& args, const std::string& needle) {
    const core::Status s = Act(action, args);
    EXPECT_FALSE(s.ok()) << action << " " << args.dump();
    EXPECT_NE(s.message().find(needle), std::string::npos) << s.message();
  };
  expect_error("fly", json::object(), "unknown action \"fly\"");
  expect_error("select_trainee", json::object(), "\"name\" is required");
  expect_error("select_trainee", {{"name", 3}}, "\"name\" must be a string");
  expect_error("select_trainee", {{"name", ""}}, "select_trainee");
  expect_error("select_trainee", {{"name", std::string("a\x01") + "b"}}, "select_trainee");
  expect_error("select_trainee", {{"name", "Ada"}, {"age", 3}}, "unknown argument \"age\"");
  expect_error("select_scenario", {{"name", "no_such"}}, "cavity_exploration");  // lists the catalogue
  expect_error("start", json::object(), "no trainee");
  expect_error("stylus", {{"position_m", {0, 0, 0}}}, "no interactive attempt");
  expect_error("finish", json::object(), "no attempt is running");
  expect_error("show_result", json::object(), "no attempt has finished");
  ASSERT_TRUE(Act("select_trainee", {{"name", "Ada"}}).ok());
  expect_error("start", json::object(), "no exercise loaded");
  ASSERT_TRUE(Act("select_scenario", {{"name", "cavity_exploration"}}).ok());
  expect_error("start", {{"speed", 2}}, "scripted runs only");
  expect_error("start", {{"script", "@scripts/cavity_exploration-good.json"}, {"speed", -1}}, "\"speed\" must be a number > 0");
  expect_error("start", {{"script", "@scripts/nope.json"}}, "nope.json");
  EXPECT_EQ(Facts()["phase"], "instructions");  // nothing started
  EXPECT_FALSE(screen_->Busy(ctx_));
}

TEST_F(TraineeScreenTest, ScriptedAttemptScoresAsRunSessionAndFillsTheLearningCurve) {
  // Pick: the trainee is created and chosen.
  Frame();
  Frame(false, "1-pick");
  EXPECT_EQ(Facts()["phase"], "pick");
  ASSERT_TRUE(Act("select_trainee", {{"name", "Ada"}, {"cohort", "2026-A"}}).ok());
  EXPECT_EQ(ctx_.trainee, "Ada");
  EXPECT_EQ(ctx_.cohort, "2026-A");
  EXPECT_GT(ctx_.trainee_id, 0);
  // Instructions: loaded on a worker (Busy), then shown with the exercise's band.
  ASSERT_TRUE(Act("select_scenario", {{"name", "cavity_exploration"}}).ok());
  ASSERT_TRUE(FramesUntilIdle());
  Frame(false, "2-instructions");
  json f = Facts();
  EXPECT_EQ(f["phase"], "instructions");
  EXPECT_EQ(f["scenario"], "cavity_exploration");
  EXPECT_EQ(f["trainee"], "Ada");
  const curriculum::ScenarioSpec& spec = ctx_.FindScenario("cavity_exploration")->spec;
  EXPECT_EQ(f["band_n"][0].get<double>(), spec.force.band_min_n);
  EXPECT_EQ(f["band_n"][1].get<double>(), spec.force.band_max_n);
  EXPECT_EQ(f["limit_n"].get<double>(), spec.force.limit_n);
  // Instructions in the UI language, English when the scenario has none in it.
  EXPECT_EQ(f["instructions_language"], "en");
  ctx_.language = "de";
  ASSERT_EQ(spec.instructions.count("de"), 1u);
  EXPECT_EQ(Facts()["instructions_language"], "de");
  ctx_.language = "xx";
  EXPECT_EQ(Facts()["instructions_language"], "en");
  ctx_.language = "en";

  // The reference score: RunSession directly with the same script.
  curriculum::LoadedScenario loaded;
  ASSERT_TRUE(curriculum::LoadScenario(spec, &loaded).ok());
  haptics::StylusScript script;
  ASSERT_TRUE(haptics::ParseStylusScriptFile(std::string(PLIANT_ASSET_DIR) + "/scripts/cavity_exploration-good.json", &script).ok());
  curriculum::SessionRunOptions ro;
  ro.run = haptics::DefaultRunOptions(spec.scene);
  curriculum::SessionRunResult direct;
  ASSERT_TRUE(curriculum::RunSession(loaded, script, ro, &direct).ok());

  // Running: paced at 20x so that frames see it run.
  ASSERT_TRUE(Act("start", {{"script", "@scripts/cavity_exploration-good.json"}, {"speed", 20}}).ok());
  EXPECT_TRUE(screen_->Busy(ctx_));
  Frames(20, 10);
  Frame(false, "3-running-scripted");
  f = Facts();
  if (f["phase"] == "running") {  // (a very slow machine could not finish in 200 ms at 20x: always true here)
    EXPECT_FALSE(f["interactive"].get<bool>());
    EXPECT_TRUE(std::isfinite(f["force_n"].get<double>()));
    EXPECT_GT(f["gauge_rect"][2].get<double>(), 10.0);
    EXPECT_GT(f["gauge_rect"][3].get<double>(), 100.0);
    EXPECT_GT(f["shape_tick"].get<std::int64_t>(), 0);
    EXPECT_EQ(f["targets_total"].get<int>(), static_cast<int>(spec.targets.size()));
    EXPECT_TRUE(ctx_.servo.running);
    EXPECT_NE(ctx_.servo.device.find("simulated"), std::string::npos);
  }
  ASSERT_TRUE(FramesUntilIdle());

  // Result: the same total, bit for bit; recorded; the curve's one point where 0..100 maps it.
  Frame(false, "4-result");
  f = Facts();
  ASSERT_EQ(f["phase"], "result");
  EXPECT_TRUE(SameBits(f["score_total"].get<double>(), direct.score.total))
      << f["score_total"].get<double>() << " vs " << direct.score.total;
  EXPECT_EQ(f["breakdown"]["targets_reached"].get<int>(), direct.score.targets_reached);
  EXPECT_EQ(f["targets_touched"].get<int>(), direct.score.targets_reached);
  EXPECT_EQ(f["events"].get<std::size_t>(), direct.events.size());
  const std::int64_t first_session = f["session_id"].get<std::int64_t>();
  ASSERT_GT(first_session, 0);
  curriculum::SessionRow row;
  ASSERT_TRUE(ctx_.db->GetSession(first_session, &row).ok());
  EXPECT_EQ(row.status, curriculum::SessionStatus::kCompleted);
  EXPECT_EQ(row.trainee, "Ada");
  ASSERT_EQ(f["curve_points"].size(), 1u);
  const json rect = f["curve_rect"];
  const double y_expected = rect[1].get<double>() + rect[3].get<double>() * (1.0 - direct.score.total / 100.0);
  EXPECT_NEAR(f["curve_points"][0][1].get<double>(), y_expected, 0.5);

  // A second attempt (as fast as possible): two points, oldest first, left to right.
  ASSERT_TRUE(Act("start", {{"script", "cavity_exploration-good"}, {"speed", 1e9}}).ok());
  ASSERT_TRUE(FramesUntilIdle());
  f = Facts();
  ASSERT_EQ(f["phase"], "result");
  ASSERT_EQ(f["curve_points"].size(), 2u);
  Frame(false, "5-result-second");
  EXPECT_GT(f["session_id"].get<std::int64_t>(), first_session);
  EXPECT_LT(f["curve_points"][0][0].get<double>(), f["curve_points"][1][0].get<double>());
  EXPECT_NEAR(f["curve_points"][0][1].get<double>(), f["curve_points"][1][1].get<double>(), 1e-3);  // same score
  EXPECT_EQ(f["curve_totals"][1].get<double>(), direct.score.total);

  // Navigation.
  ASSERT_TRUE(Act("back").ok());
  EXPECT_EQ(Facts()["phase"], "instructions");
  ASSERT_TRUE(Act("show_result").ok());
  EXPECT_EQ(Facts()["phase"], "result");
  ASSERT_TRUE(Act("back").ok());
  ASSERT_TRUE(Act("back").ok());
  EXPECT_EQ(Facts()["phase"], "pick");
}

TEST_F(TraineeScreenTest, GaugeKeepsItsScaleAboveTheLimitAndItsLabelsNeverOverlap) {
  // Issue 15 item 4: the gauge's scale followed the force (band and limit lines jumped when the
  // force passed the limit) and its bottom labels overlapped ("0.05", "0.10" and "0").
  ASSERT_TRUE(Act("select_trainee", {{"name", "Gauge"}}).ok());
  auto check_labels = [](const json& f, const std::string& where) {
    const json& labels = f["gauge_labels"];
    ASSERT_GE(labels.size(), 2u) << where << ": " << f.dump();
    for (std::size_t i = 0; i < labels.size(); ++i) {
      for (std::size_t k = i + 1; k < labels.size(); ++k) {
        const double yi = labels[i]["y"].get<double>(), hi = labels[i]["h"].get<double>();
        const double yk = labels[k]["y"].get<double>(), hk = labels[k]["h"].get<double>();
        EXPECT_FALSE(yi < yk + hk && yk < yi + hi)
            << where << ": \"" << labels[i]["text"] << "\" and \"" << labels[k]["text"] << "\" overlap";
      }
    }
    EXPECT_NE(labels[0]["text"].get<std::string>().find(" N"), std::string::npos) << "the limit first: " << labels.dump();
  };
  // Every shipped exercise's band and limit: labels apart (perio's band is 0.20-0.25 N).
  for (const char* name : {"cavity_exploration", "periodontal_probing", "canal_negotiation", "vessel_navigation"}) {
    ASSERT_TRUE(Act("select_scenario", {{"name", name}}).ok());
    ASSERT_TRUE(FramesUntilIdle());
    ASSERT_TRUE(Act("start", {{"script", std::string("@scripts/") + name + "-good.json"}, {"speed", 1}}).ok());
    Frames(3, 5);
    const json f = Facts();
    ASSERT_EQ(f["phase"], "running") << name;
    check_labels(f, name);
    ASSERT_TRUE(Act("finish").ok());
    ASSERT_TRUE(FramesUntilIdle());
  }
  // The bad cavity script presses 1.5 N against a 1.0 N limit: the scale stays put.
  ASSERT_TRUE(Act("select_scenario", {{"name", "cavity_exploration"}}).ok());
  ASSERT_TRUE(FramesUntilIdle());
  const double limit = ctx_.FindScenario("cavity_exploration")->spec.force.limit_n;
  ASSERT_TRUE(Act("start", {{"script", "@scripts/cavity_exploration-bad.json"}, {"speed", 4}}).ok());
  double top = -1.0, peak = 0.0;
  for (int i = 0; i < 4000 && screen_->Busy(ctx_); ++i) {
    Frame();
    const json f = Facts();
    if (f["phase"] != "running") break;
    if (top < 0.0) top = f["gauge_top_n"].get<double>();
    EXPECT_EQ(f["gauge_top_n"].get<double>(), top) << "at force " << f["force_n"];
    peak = std::max(peak, f["force_n"].get<double>());
    if (i % 50 == 0) check_labels(f, "bad run");
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  EXPECT_GT(peak, limit) << "the run never passed the limit, so the scale was not tested there";
  EXPECT_GE(top, 1.3 * limit - 1e-12);
}

TEST_F(TraineeScreenTest, AnInteractiveAttemptStartsWithTheInstrumentAndTheAnatomyInView) {
  // Issue 15 item 2: the first attempt opened with the instrument outside the picture (the
  // camera framed the anatomy alone; the handle is centimetres above it).
  ASSERT_TRUE(Act("select_trainee", {{"name", "Framed"}}).ok());
  for (const char* name : {"cavity_exploration", "periodontal_probing", "canal_negotiation", "vessel_navigation"}) {
    ASSERT_TRUE(Act("select_scenario", {{"name", name}}).ok());
    ASSERT_TRUE(FramesUntilIdle());
    ASSERT_TRUE(Act("start").ok());
    Frames(5, 10);
    const json f = Facts();
    ASSERT_EQ(f["phase"], "running") << name;
    const json r = f["view_rect"];
    const double x0 = r[0].get<double>(), y0 = r[1].get<double>();
    const double x1 = x0 + r[2].get<double>(), y1 = y0 + r[3].get<double>();
    auto inside = [&](const json& p) {
      return p.is_array() && p[0].get<double>() >= x0 && p[0].get<double>() <= x1 && p[1].get<double>() >= y0 &&
             p[1].get<double>() <= y1;
    };
    EXPECT_TRUE(inside(f["stylus_px"])) << name << ": handle at " << f["stylus_px"] << ", view " << r;
    ASSERT_GT(f["rod_nodes_px"].size(), 1u) << name;
    for (const json& p : f["rod_nodes_px"]) EXPECT_TRUE(inside(p)) << name << ": rod node at " << p << ", view " << r;
    // The status bar's servo entry: a code for the device, words drawn from it.
    EXPECT_EQ(ctx_.servo.device, "simulated");
    EXPECT_FALSE(ctx_.servo.virtual_time);
    ASSERT_TRUE(Act("finish").ok());
    ASSERT_TRUE(FramesUntilIdle());
  }
}

// The instructor screen on the same GL view (this fixture has the window): zones shown as they
// are added, picks at the pixels of known triangles.
TEST_F(TraineeScreenTest, InstructorPicksEveryTriangleItDrawsAndShowsZonesAsTheyAreAdded) {
  std::unique_ptr<Screen> instructor = MakeInstructorScreen();
  instructor->Enter(ctx_);
  auto frame = [&]() {
    ImGui::GetIO().DeltaTime = 1.0f / 60.0f;
    ImGui_ImplOpenGL3_NewFrame();
    ImGui::NewFrame();
    instructor->Draw(ctx_);
    ImGui::Render();
  };
  auto idle = [&]() {
    for (int i = 0; i < 20000 && instructor->Busy(ctx_); ++i) {
      frame();
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    for (int i = 0; i < 3; ++i) frame();
  };
  auto facts = [&]() {
    json j = json::object();
    instructor->Annotate(ctx_, &j);
    return j;
  };
  ASSERT_TRUE(instructor->Act(ctx_, "open_scenario", {{"name", "cavity_exploration"}}).ok());
  idle();
  const json f0 = facts();
  ASSERT_EQ(f0["mode"], "editing") << f0.dump();
  const int zones0 = f0["zones"].get<int>();
  const json r = f0["view_rect"];
  ASSERT_GT(r[2].get<double>(), 100.0) << f0.dump();
  // Issue 15 item 8: clicks on pixels visibly on the mesh were refused. Every triangle centroid
  // of the crown that projects inside the view is a pixel on the anatomy (the centroid itself, or
  // a surface in front of it): each pick must be accepted.
  curriculum::LoadedScenario loaded;
  ASSERT_TRUE(curriculum::LoadScenario(ctx_.FindScenario("cavity_exploration")->spec, &loaded).ok());
  const core::CollisionObject& crown = loaded.scene.objects[0];
  const core::TriangleMesh& mesh = crown.body->mesh;
  int tried = 0;
  const int step = std::max(1, mesh.num_triangles() / 40);
  for (int t = 0; t < mesh.num_triangles(); t += step) {
    const Eigen::Vector3i& tri = mesh.triangles[static_cast<std::size_t>(t)];
    const Eigen::Vector3d c = (mesh.vertices_m[tri[0]] + mesh.vertices_m[tri[1]] + mesh.vertices_m[tri[2]]) / 3.0;
    const auto p = ctx_.view->Project(crown.pose.rotation * c + crown.pose.position_m);
    if (!p || p->x() < 1 || p->y() < 1 || p->x() > r[2].get<double>() - 1 || p->y() > r[3].get<double>() - 1) continue;
    const double x = r[0].get<double>() + p->x(), y = r[1].get<double>() + p->y();
    const core::Status s = instructor->Act(ctx_, "add_zone", {{"kind", "target"}, {"shape", "sphere"}, {"pick_px", {x, y}}, {"radius_m", 0.0005}});
    EXPECT_TRUE(s.ok()) << "triangle " << t << " at (" << x << ", " << y << "): " << s.message();
    if (s.ok()) {
      ++tried;
      const json f = facts();
      // Item 7: the zone is drawn at once (not after a validation) and highlighted.
      EXPECT_GT(f["zone_solid_vertices"].get<int>(), 0);
      EXPECT_GT(f["highlight_triangles"].get<int>(), 0) << "triangle " << t;
      ASSERT_TRUE(instructor->Act(ctx_, "remove_zone", {{"index", f["zones"].get<int>() - 1}}).ok());
    }
    frame();
  }
  EXPECT_GE(tried, 10);
  // Item 7: the list says which zone is a target and which is forbidden.
  ASSERT_TRUE(instructor->Act(ctx_, "add_zone", {{"kind", "forbidden"}, {"shape", "sphere"}, {"at_m", {0.0, 0.0, 0.0}}, {"radius_m", 0.001}}).ok());
  const json f = facts();
  ASSERT_EQ(f["zones"].get<int>(), zones0 + 1);
  EXPECT_EQ(f["zone_list"].back()["kind"], "forbidden");
  EXPECT_EQ(f["zone_list"].front()["kind"], "target");
  // The same on an imported scan (../shared/meshes; skipped in a bare clone).
  const std::string scan = std::string(PLIANT_SHARED_MESH_DIR) + "/molar_crown_fdi36.obj";
  if (fs::exists(scan)) {
    ASSERT_TRUE(instructor->Act(ctx_, "new_scenario", {{"name", "pick_scan"}, {"mesh", scan}, {"units", "mm"}}).ok());
    idle();
    const json g = facts();
    ASSERT_EQ(g["mode"], "editing") << g.dump();
    const json rr = g["view_rect"];
    int accepted = 0, refused = 0;
    const cv::Mat img = ctx_.view->ReadPixels();  // BGR, the last render
    ASSERT_FALSE(img.empty());
    const cv::Vec3b background = img.at<cv::Vec3b>(0, 0);
    for (int yi = 0; yi < 24; ++yi) {
      for (int xi = 0; xi < 24; ++xi) {
        const double x = rr[0].get<double>() + (xi + 0.5) * rr[2].get<double>() / 24;
        const double y = rr[1].get<double>() + (yi + 0.5) * rr[3].get<double>() / 24;
        // Only where the view draws the mesh: the pick's own test of what lies under the pixel
        // is what is under test, so the ground truth comes from the drawn image's depth.
        const int px = static_cast<int>(x - rr[0].get<double>()), py = static_cast<int>(y - rr[1].get<double>());
        if (px < 0 || py < 0 || px >= img.cols || py >= img.rows) continue;
        // Mesh pixels where the pixel and its 8 neighbours all differ from the background (an
        // edge pixel is half background).
        bool mesh_here = true;
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const int qx = std::clamp(px + dx, 0, img.cols - 1), qy = std::clamp(py + dy, 0, img.rows - 1);
            const cv::Vec3b q = img.at<cv::Vec3b>(qy, qx);
            mesh_here = mesh_here && cv::norm(cv::Vec3d(q) - cv::Vec3d(background)) > 12.0;
          }
        if (!mesh_here) continue;
        const core::Status st = instructor->Act(ctx_, "add_zone", {{"kind", "target"}, {"shape", "sphere"}, {"pick_px", {x, y}}, {"radius_m", 0.0005}});
        if (st.ok()) {
          ++accepted;
          ASSERT_TRUE(instructor->Act(ctx_, "remove_zone", {{"index", facts()["zones"].get<int>() - 1}}).ok());
        } else {
          ++refused;
          ADD_FAILURE() << "pixel (" << x << ", " << y << ") shows the mesh but the pick refused it: " << st.message();
        }
      }
    }
    EXPECT_GT(accepted, 20);
    EXPECT_EQ(refused, 0);
  }
  instructor.reset();
}

TEST_F(TraineeScreenTest, TheStylusHeldStillInContactRendersASteadyForceAndAHandsApproachDoesNotOvershoot) {
  // Issue 15 item 3: with the mouse stylus held still in contact the force swung between near 0
  // and full scale, and moving onto the tooth gave a 4.0 N spike over the limit. The "stylus"
  // action is what the UI script and the mouse feed the virtual stylus, once per frame.
  ASSERT_TRUE(Act("select_trainee", {{"name", "Steady"}}).ok());
  ASSERT_TRUE(Act("select_scenario", {{"name", "cavity_exploration"}}).ok());
  ASSERT_TRUE(FramesUntilIdle());
  const curriculum::ScenarioSpec& spec = ctx_.FindScenario("cavity_exploration")->spec;
  haptics::ServoSample press;
  ASSERT_NO_FATAL_FAILURE(HardestPress(spec, &press));
  const Eigen::Vector3d n = press.force_n.normalized();
  auto pos = [](const Eigen::Vector3d& p) { return json::array({p.x(), p.y(), p.z()}); };
  auto row_major = [](const Eigen::Matrix3d& m) {
    return json::array({m(0, 0), m(0, 1), m(0, 2), m(1, 0), m(1, 1), m(1, 2), m(2, 0), m(2, 1), m(2, 2)});
  };
  ASSERT_TRUE(Act("start").ok());
  // 3 mm above the press point, held until the start-up ramp is over.
  ASSERT_TRUE(Act("stylus", {{"position_m", pos(press.pose.position_m + 3e-3 * n)},
                             {"rotation", row_major(press.pose.rotation)}}).ok());
  Frames(60, 16);
  // A hand's approach: 0.25 mm a frame at 60 frames a second (15 mm/s) down to 0.6 mm into the
  // surface, then held still for 2 s.
  for (double d = 3e-3; d > -0.6e-3; d -= 0.25e-3) {
    ASSERT_TRUE(Act("stylus", {{"position_m", pos(press.pose.position_m + std::max(d, -0.6e-3) * n)}}).ok());
    Frame();
    std::this_thread::sleep_for(std::chrono::milliseconds(16));
  }
  ASSERT_TRUE(Act("stylus", {{"position_m", pos(press.pose.position_m - 0.6e-3 * n)}}).ok());
  Frames(125, 16);
  ASSERT_TRUE(Act("finish").ok());
  ASSERT_TRUE(FramesUntilIdle());
  const json f = Facts();
  ASSERT_EQ(f["phase"], "result") << f.dump();
  std::vector<haptics::ServoSample> samples;
  ASSERT_TRUE(ctx_.db->ReadRecording(f["session_id"].get<std::int64_t>(), &samples).ok());
  ASSERT_GT(samples.size(), 2000u);
  // Two measures over the last second held still. (a) The simulation's force (before safety):
  // every tick, so a deadline fault on a loaded machine (which zeroes the rendered force by
  // design, the safety layer's rule, tested elsewhere) does not hide chatter from the stylus
  // path. (b) The rendered force over the ticks no safety fault, hold or ramp owned, when there
  // are enough of them (on a machine this test shares with others there may not be).
  constexpr std::uint32_t kNotSteady = haptics::kSafetyFaultMask | haptics::kSafetyFaultHold | haptics::kSafetyRampIn;
  const double t_end = samples.back().time_s;
  auto spread = [&](bool rendered, int* used, double* mean, double* sd) {
    double sum = 0.0, sum2 = 0.0;
    *used = 0;
    for (const haptics::ServoSample& x : samples) {
      if (x.time_s < t_end - 1.0) continue;
      if (rendered && ((x.safety_events & kNotSteady) != 0 || x.force_scale < 1.0)) continue;
      const double fn = (rendered ? x.force_n : x.client_force_n).norm();
      sum += fn;
      sum2 += fn * fn;
      ++*used;
    }
    *mean = *used > 0 ? sum / *used : 0.0;
    *sd = *used > 0 ? std::sqrt(std::max(0.0, sum2 / *used - *mean * *mean)) : 0.0;
  };
  std::map<int, int> levels;
  for (const haptics::ServoSample& x : samples)
    if (x.time_s >= t_end - 1.0) ++levels[x.budget_level];
  std::string level_text;
  for (const auto& [level, ticks] : levels) level_text += " level " + std::to_string(level) + ": " + std::to_string(ticks);
  int used = 0;
  double mean = 0.0, sd = 0.0;
  // A safety fault in the last 2 s zeroed the force for its hold and ramp; the simulated device,
  // no longer pushed back, sinks under the hand's spring and the force swings on its return
  // (measured on this machine with a sanitizer run beside it: sd 50 % of the mean, 68 % of the
  // ticks owned by faults). That is the safety rule at work on a machine too busy for the servo,
  // not the stylus path: the spread is checked on seconds without a fault.
  int faults = 0;
  for (const haptics::ServoSample& x : samples)
    if (x.time_s >= t_end - 2.0 && (x.safety_events & haptics::kSafetyFaultMask) != 0) ++faults;
  if (faults > 0) {
    GTEST_SKIP() << faults << " fault ticks (deadline misses) in the last 2 s: the machine is too busy for this "
                 << "real-time check (the spread is measured only on a fault-free hold)";
  }
  spread(false, &used, &mean, &sd);
  ASSERT_GT(used, 900);
  EXPECT_GT(mean, 0.05) << "in contact";
  EXPECT_LE(sd, 0.05 * mean) << "held still, the simulation's force: mean " << mean << " N, sd " << sd
                             << " N (budget" << level_text << ")";
  spread(true, &used, &mean, &sd);
  if (used >= 500) {
    EXPECT_LE(sd, 0.05 * mean) << "held still, the rendered force: mean " << mean << " N, sd " << sd << " N";
  } else {
    std::cout << "rendered-force spread not checked: " << 1000 - used
              << " of the last second's ticks were owned by safety faults (a loaded machine)\n";
  }
  double peak = 0.0;
  for (const haptics::ServoSample& x : samples) peak = std::max(peak, x.client_force_n.norm());
  EXPECT_LE(peak, spec.force.limit_n) << "the approach overshot the limit";
}

TEST_F(TraineeScreenTest, EmptyStatesAndTheNumbersOfThePanelAgreeWithTheGaugeInTheLanguagesFormat) {
  // Item 16: an empty trainee list said nothing. Item 6: the instructions said one limit and the
  // gauge another, the working length had no tolerance, German text wrote "1,5" and labels "2.00".
  Frame();
  EXPECT_TRUE(Facts()["empty_hint_shown"].get<bool>());
  ASSERT_TRUE(Act("select_trainee", {{"name", "Numbers"}}).ok());
  Frame();
  ASSERT_TRUE(Act("select_scenario", {{"name", "canal_negotiation"}}).ok());
  ASSERT_TRUE(FramesUntilIdle());
  const curriculum::ScenarioSpec& spec = ctx_.FindScenario("canal_negotiation")->spec;
  ASSERT_GT(spec.force.apical_limit_n, 0.0);
  for (const std::string lang : {"en", "de"}) {
    ctx_.language = lang;
    SetLanguage(lang);
    Frame();
    const json lines = Facts()["panel_lines"];
    const std::string all = lines.dump();
    const char* limit = lang == "de" ? "2,00 N" : "2.00 N";
    const char* apical = lang == "de" ? "1,20 N" : "1.20 N";
    const char* wl = lang == "de" ? "20,5 mm" : "20.5 mm";
    const char* from = lang == "de" ? "19,5 mm" : "19.5 mm";
    for (const char* want : {limit, apical, wl, from}) EXPECT_NE(all.find(want), std::string::npos) << lang << ": " << all;
    // The gauge labels the same limit, in the same format.
    ASSERT_TRUE(Act("start", {{"script", "@scripts/canal_negotiation-good.json"}, {"speed", 1}}).ok());
    Frames(3, 5);
    const json f = Facts();
    ASSERT_EQ(f["phase"], "running");
    EXPECT_EQ(f["gauge_labels"][0]["text"], limit) << f["gauge_labels"];
    ASSERT_TRUE(Act("finish").ok());
    ASSERT_TRUE(FramesUntilIdle());
    ASSERT_TRUE(Act("back").ok());
    Frame();
  }
  ctx_.language = "en";
  SetLanguage("en");
}

TEST_F(TraineeScreenTest, InteractiveAttemptFollowsTheStylusActionAndEscStopsIt) {
  ASSERT_TRUE(Act("select_trainee", {{"name", "Grace"}}).ok());
  ASSERT_TRUE(Act("select_scenario", {{"name", "cavity_exploration"}}).ok());
  ASSERT_TRUE(Act("start").ok());  // waits for the load, then starts
  Frames(5, 10);
  json f = Facts();
  ASSERT_EQ(f["phase"], "running");
  EXPECT_TRUE(f["interactive"].get<bool>());
  EXPECT_EQ(f["device"], "simulated");

  // Where the good script presses hardest, and the direction the surface pushes back.
  const curriculum::ScenarioSpec& spec = ctx_.FindScenario("cavity_exploration")->spec;
  haptics::ServoSample press;
  ASSERT_NO_FATAL_FAILURE(HardestPress(spec, &press));
  const Eigen::Vector3d n = press.force_n.normalized();
  auto row_major = [](const Eigen::Matrix3d& m) {
    return json::array({m(0, 0), m(0, 1), m(0, 2), m(1, 0), m(1, 1), m(1, 2), m(2, 0), m(2, 1), m(2, 2)});
  };
  auto pos = [](const Eigen::Vector3d& p) { return json::array({p.x(), p.y(), p.z()}); };

  // A bad rotation is refused; the approach above the press point, then 1 mm into the surface.
  Eigen::Matrix3d bad = press.pose.rotation;
  bad(0, 0) += 0.01;
  const core::Status refused = Act("stylus", {{"position_m", pos(press.pose.position_m)}, {"rotation", row_major(bad)}});
  EXPECT_FALSE(refused.ok());
  EXPECT_NE(refused.message().find("\"rotation\""), std::string::npos) << refused.message();
  EXPECT_FALSE(Act("stylus", {{"position_m", {0.0, 0.0}}}).ok());
  ASSERT_TRUE(Act("stylus", {{"position_m", pos(press.pose.position_m + 3e-3 * n)},
                             {"rotation", row_major(press.pose.rotation)}}).ok());
  Frames(100, 15);
  f = Facts();
  EXPECT_LT(f["tip_deflection_m"].get<double>(), 1e-9);  // in the air: straight
  const std::int64_t tick_before = f["shape_tick"].get<std::int64_t>();
  ASSERT_TRUE(Act("stylus", {{"position_m", pos(press.pose.position_m - 1e-3 * n)}}).ok());
  // The gauge's force: the largest over the frames (a deadline fault on a loaded machine zeroes
  // the commanded force for its hold time; the safety layer, not the physics).
  double max_force_n = 0.0;
  for (int i = 0; i < 100; ++i) {
    Frame();
    max_force_n = std::max(max_force_n, Facts()["force_n"].get<double>());
    std::this_thread::sleep_for(std::chrono::milliseconds(15));
  }
  Frame(false, "running-pressed");
  f = Facts();
  EXPECT_GT(f["shape_tick"].get<std::int64_t>(), tick_before);
  EXPECT_GT(f["tip_deflection_m"].get<double>(), 1e-6) << f.dump();  // pressed: bent
  EXPECT_GT(max_force_n, 0.05);
  // The gauge's trace: one point per 5 ms of the last 5 s (at least the 1.5 s pressed).
  EXPECT_GT(f["force_trace_points"].get<int>(), 200);
  EXPECT_LE(f["force_trace_points"].get<int>(), 1002);
  EXPECT_TRUE(std::isfinite(f["force_n"].get<double>()));
  // The projected rod: one pixel per node inside a drawn view.
  EXPECT_GT(f["view_rect"][2].get<double>(), 0.0);
  EXPECT_GT(f["rod_nodes_px"].size(), 1u);
  EXPECT_FALSE(f["stylus_px"].is_null());

  // Esc ends the attempt; it is recorded as completed.
  Frame(/*escape=*/true);
  Frame(false);
  ASSERT_TRUE(FramesUntilIdle());
  f = Facts();
  ASSERT_EQ(f["phase"], "result") << f.dump();
  const std::int64_t id = f["session_id"].get<std::int64_t>();
  ASSERT_GT(id, 0);
  curriculum::SessionRow row;
  ASSERT_TRUE(ctx_.db->GetSession(id, &row).ok());
  EXPECT_EQ(row.status, curriculum::SessionStatus::kCompleted);
  EXPECT_TRUE(row.realtime);
  EXPECT_EQ(row.trainee, "Grace");
  EXPECT_EQ(f["curve_points"].size(), 1u);
}


// Issue 16, item 4: a trainee signs in to the classroom server at the station; their name and
// cohort come from the server (their account's own trainee row), so the attempt is theirs at any
// station. A wrong password is refused by the server.
TEST_F(TraineeScreenTest, ATraineeSignsInToTheClassroomServerAndIsChosen) {
  bool skip = false;
  test::TestClassroom server = test::MakeTestClassroom("trainee", &skip);
  if (skip) GTEST_SKIP() << server.error;
  ASSERT_TRUE(server.error.empty()) << server.error;
  const std::string& tag = server.tag;
  const curriculum::ServerAddress& owner = server.owner;
  curriculum::ClassroomServer* admin = server.admin.get();
  ASSERT_TRUE(admin->AddAccount(tag + "_anna", curriculum::AccountKind::kTrainee, "anna-password", "Anna Kowalska",
                                "2027a").ok());
  ASSERT_TRUE(admin->AddAccount(tag + "_bea", curriculum::AccountKind::kTrainee, "bea-password", "Bea", "2027b").ok());
  ctx_.classroom_url = owner.url;
  Frame();
  const core::Status wrong = Act("sign_in", {{"login", tag + "_anna"}, {"password", "bea-password"}});
  ASSERT_FALSE(wrong.ok());
  EXPECT_NE(wrong.message().find("password authentication failed"), std::string::npos) << wrong.message();
  EXPECT_EQ(ctx_.trainee_id, 0);
  const core::Status in = Act("sign_in", {{"login", tag + "_anna"}, {"password", "anna-password"}});
  ASSERT_TRUE(in.ok()) << in.message();
  Frame();
  EXPECT_EQ(ctx_.trainee, "Anna Kowalska");  // from the server: her row only, not Bea's
  EXPECT_EQ(ctx_.cohort, "2027a");
  EXPECT_GT(ctx_.trainee_id, 0);
  EXPECT_EQ(ctx_.classroom_kind, "trainee");
  EXPECT_EQ(Facts()["trainee"], "Anna Kowalska");
}


// The training app pushes each recorded attempt in the background (BackgroundPusher, the status
// bar's "Pushed to the classroom server"): once to a server that answers, and "not pushed" (left
// for pliant sync) when the station's config names one that does not.
TEST(BackgroundPusher, PushesARecordedAttemptOrSaysItWillBeLater) {
  bool skip = false;
  test::TestClassroom server = test::MakeTestClassroom("pusher", &skip);
  if (skip) GTEST_SKIP() << server.error;
  ASSERT_TRUE(server.error.empty()) << server.error;
  const std::string& tag = server.tag;
  const curriculum::ServerAddress& owner = server.owner;
  curriculum::ClassroomServer* admin = server.admin.get();
  ASSERT_TRUE(admin->AddAccount(tag + "_station", curriculum::AccountKind::kStation, "station-password", "", "").ok());
  const fs::path dir = fs::temp_directory_path() / ("pliant_pusher_" + tag);
  fs::create_directories(dir);
  const std::string db_path = (dir / "pliant.db").string();
  std::int64_t id = 0;
  {
    std::unique_ptr<curriculum::Database> db;
    ASSERT_TRUE(curriculum::Database::Open(db_path, true, &db).ok());
    curriculum::TraineeRow t;
    ASSERT_TRUE(db->FindOrAddTrainee("Ada", "", &t).ok());
    curriculum::ScenarioRow row;
    row.name = "cavity_exploration";
    row.hash = "h";
    row.content = "{}";
    curriculum::SessionStart start;
    start.trainee_id = t.id;
    ASSERT_TRUE(db->UpsertScenario(row, &start.scenario_id).ok());
    ASSERT_TRUE(db->BeginSession(start, &id).ok());
    haptics::ServoSample sample;
    ASSERT_TRUE(db->AppendChunk(id, 0, 0, 1, curriculum::EncodeChunkCompact(&sample, 1)).ok());
    curriculum::SessionEnd end;
    end.ticks = 1;
    ASSERT_TRUE(db->FinishSession(id, end).ok());
  }
  std::ofstream(dir / "station.pw") << "station-password\n";
  auto config = [&](const std::string& url) {
    std::ofstream(dir / "classroom.json")
        << nlohmann::json{{"server", url}, {"user", tag + "_station"}, {"password_file", (dir / "station.pw").string()}}.dump();
    setenv("PLIANT_CLASSROOM_CONFIG", (dir / "classroom.json").c_str(), 1);
  };
  auto wait = [](BackgroundPusher& p, bool* ok) {
    bool busy = true;
    std::string m;
    for (int i = 0; i < 3000 && busy; ++i) {  // a hang guard (30 s), not a speed assertion
      m = p.last_message(&busy, ok);
      if (busy) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    EXPECT_FALSE(busy);
    return m;
  };
  bool ok = true;
  {
    config("postgresql://127.0.0.1:1/nowhere");
    BackgroundPusher p;
    p.Push(db_path, id);
    const std::string m = wait(p, &ok);
    EXPECT_FALSE(ok);
    EXPECT_NE(m.find("not pushed"), std::string::npos) << m;
  }
  {
    config(owner.url.substr(0, owner.url.find("://") + 3) + owner.url.substr(owner.url.find('@') + 1));
    BackgroundPusher p;
    p.Push(db_path, id);
    const std::string m = wait(p, &ok);
    EXPECT_TRUE(ok) << m;
    EXPECT_NE(m.find("pushed to " + tag + "_station@"), std::string::npos) << m;
  }
  PGconn* check = PQconnectdb(owner.url.c_str());
  PGresult* r = PQexec(check, "SELECT count(*) FROM sessions WHERE complete");
  EXPECT_STREQ(PQgetvalue(r, 0, 0), "1");
  PQclear(r);
  PQfinish(check);
  unsetenv("PLIANT_CLASSROOM_CONFIG");
  fs::remove_all(dir);
}

}  // namespace
}  // namespace pliant::app::gui
