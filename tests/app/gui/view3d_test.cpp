// The 3D view with real OpenGL (a hidden GLFW window, 3.3 core; Mesa llvmpipe under Xvfb): the
// camera against the pinhole closed form, picking against analytic ray-box distances, the rod
// drawn where Project says (straight, bent, tapered radius), zone tints on the labelled triangles
// of a shipped scenario, and the GL state the view leaves behind. PNGs go to PLIANT_ARTIFACT_DIR.
#define GL_GLEXT_PROTOTYPES
#include "gui/view3d.h"

#include <GLFW/glfw3.h>
#include <GL/gl.h>
#include <gtest/gtest.h>
#include <imgui.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <memory>
#include <string>

#include <opencv2/imgcodecs.hpp>

#include "pliant/core/instrument_preset.h"
#include "pliant/core/rod_collision.h"
#include "pliant/curriculum/scenario.h"

namespace pliant::app::gui {
namespace {

namespace fs = std::filesystem;

// One hidden window with a current 3.3 core context for the whole suite.
class View3DTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (!glfwInit()) return;
    glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
    glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
    glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
    glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
    glfwWindowHint(GLFW_VISIBLE, GLFW_FALSE);
    window_ = glfwCreateWindow(64, 64, "view3d_test", nullptr, nullptr);
    if (window_ != nullptr) glfwMakeContextCurrent(window_);
  }
  static void TearDownTestSuite() {
    if (window_ != nullptr) glfwDestroyWindow(window_);
    window_ = nullptr;
    glfwTerminate();
  }
  void SetUp() override { ASSERT_NE(window_, nullptr) << "no OpenGL 3.3 core context"; }
  static GLFWwindow* window_;
};
GLFWwindow* View3DTest::window_ = nullptr;

void SaveArtifact(const cv::Mat& image, const std::string& name) {
  fs::create_directories(PLIANT_ARTIFACT_DIR);
  cv::imwrite(std::string(PLIANT_ARTIFACT_DIR) + "/" + name, image);
}

// A scene of one closed axis-aligned box [-h, h]^3 at `center`, with the explorer as instrument.
std::unique_ptr<haptics::LoadedScene> BoxScene(double h, const Eigen::Vector3d& center) {
  auto scene = std::make_unique<haptics::LoadedScene>();
  std::vector<Eigen::Vector3d> v;
  for (int i = 0; i < 8; ++i) {
    v.emplace_back((i & 1) ? h : -h, (i & 2) ? h : -h, (i & 4) ? h : -h);
  }
  // Counter-clockwise from outside (face normals outward).
  const std::vector<Eigen::Vector3i> t = {{0, 6, 2}, {0, 4, 6}, {1, 7, 5}, {1, 3, 7},
                                          {0, 5, 4}, {0, 1, 5}, {2, 7, 3}, {2, 6, 7},
                                          {0, 3, 1}, {0, 2, 3}, {4, 7, 6}, {4, 5, 7}};
  core::TriangleMesh mesh;
  EXPECT_TRUE(core::MakeTriangleMesh(v, t, &mesh).ok());
  auto body = std::make_unique<core::CollisionBody>();
  EXPECT_TRUE(core::MakeCollisionBody(std::move(mesh), true, body.get()).ok());
  haptics::SceneObjectSpec spec;
  spec.name = "crown";
  spec.pose.position_m = center;
  scene->spec.objects.push_back(spec);
  core::InstrumentPreset preset;
  EXPECT_TRUE(core::FindInstrumentPreset("dental_explorer", &preset).ok());
  scene->spec.instrument.rod = preset.rod;
  core::CollisionObject object;
  object.body = body.get();
  object.pose.position_m = center;
  scene->objects.push_back(object);
  scene->triangles.push_back(12);
  scene->bodies.push_back(std::move(body));
  return scene;
}

// Shipped scenes and scenarios, loaded once (each load bakes meshes).
const haptics::LoadedScene& ShippedScene(const std::string& name) {
  static std::map<std::string, std::unique_ptr<haptics::LoadedScene>> cache;
  auto& slot = cache[name];
  if (!slot) {
    haptics::SceneSpec spec;
    const core::Status p =
        haptics::ParseSceneFile(std::string(PLIANT_ASSET_DIR) + "/scenes/" + name + ".json", &spec);
    EXPECT_TRUE(p.ok()) << p.message();
    slot = std::make_unique<haptics::LoadedScene>();
    const core::Status l = haptics::LoadScene(spec, slot.get());
    EXPECT_TRUE(l.ok()) << l.message();
  }
  return *slot;
}
const curriculum::LoadedScenario& ShippedScenario(const std::string& name) {
  static std::map<std::string, std::unique_ptr<curriculum::LoadedScenario>> cache;
  auto& slot = cache[name];
  if (!slot) {
    curriculum::ScenarioSpec spec;
    const core::Status p = curriculum::ParseScenarioFile(
        std::string(PLIANT_ASSET_DIR) + "/scenarios/" + name + ".json", &spec);
    EXPECT_TRUE(p.ok()) << p.message();
    slot = std::make_unique<curriculum::LoadedScenario>();
    const core::Status l = curriculum::LoadScenario(spec, slot.get());
    EXPECT_TRUE(l.ok()) << l.message();
  }
  return *slot;
}

// The pinhole closed form: focal length (h/2) / tan(fov/2) px, principal point at the centre.
Eigen::Vector2d Pinhole(const Camera& c, int w, int h, const Eigen::Vector3d& p) {
  const Eigen::Vector3d e = p - c.Eye();
  const double f = 0.5 * h / std::tan(0.5 * c.fov_y_rad);
  const double z = e.dot(c.Forward());
  return Eigen::Vector2d(0.5 * w + f * e.dot(c.Right()) / z, 0.5 * h - f * e.dot(c.Up()) / z);
}

cv::Vec3b PixelAt(const cv::Mat& img, const Eigen::Vector2d& px) {
  const int x = std::clamp(static_cast<int>(std::floor(px.x())), 0, img.cols - 1);
  const int y = std::clamp(static_cast<int>(std::floor(px.y())), 0, img.rows - 1);
  return img.at<cv::Vec3b>(y, x);
}

// The rod's steel blue (BGR): blue clearly above red, and lit. Anatomy (ivory, pink) has red
// above blue, the background is dark (B - R = 8).
bool IsRodColour(const cv::Vec3b& bgr) { return bgr[0] > bgr[2] + 30 && bgr[0] > 90; }
bool IsBackground(const cv::Vec3b& bgr) {
  return std::abs(bgr[0] - 41) <= 2 && std::abs(bgr[1] - 36) <= 2 && std::abs(bgr[2] - 33) <= 2;
}

// A shape frame through `nodes` with the handle at the first node, handle +z along -direction.
ViewFrame RodFrame(const std::vector<Eigen::Vector3d>& nodes, const Eigen::Matrix3d& handle_rot) {
  ViewFrame f;
  f.has_rod = true;
  f.rod.tick = 0;
  f.rod.num_nodes = static_cast<int>(nodes.size());
  for (std::size_t i = 0; i < nodes.size(); ++i) f.rod.node_position_m[i] = nodes[i];
  f.rod.handle.position_m = nodes.front();
  f.rod.handle.rotation = handle_rot;
  return f;
}

// ---- Camera closed forms -----------------------------------------------------------------------

TEST_F(View3DTest, ProjectOfTargetIsImageCentre) {
  View3D view;
  ASSERT_TRUE(view.Init().ok());
  auto scene = BoxScene(0.005, Eigen::Vector3d::Zero());
  view.SetScene(*scene);
  for (const auto& [w, h] : {std::pair{320, 240}, std::pair{200, 300}}) {
    view.camera().target_m = Eigen::Vector3d(0.001, -0.002, 0.003);
    view.camera().yaw_rad = 0.9;
    view.camera().pitch_rad = -0.3;
    view.Render(ViewFrame(), w, h);
    const auto p = view.Project(view.camera().target_m);
    ASSERT_TRUE(p.has_value());
    EXPECT_NEAR(p->x(), 0.5 * w, 0.5);
    EXPECT_NEAR(p->y(), 0.5 * h, 0.5);
    EXPECT_EQ(view.width(), w);
    EXPECT_EQ(view.height(), h);
  }
}

TEST_F(View3DTest, ProjectMatchesPinholeFormula) {
  View3D view;
  ASSERT_TRUE(view.Init().ok());
  const int w = 400, h = 300;
  for (const Eigen::Vector3d& up : {Eigen::Vector3d(Eigen::Vector3d::UnitY()),
                                    Eigen::Vector3d(Eigen::Vector3d::UnitZ())}) {
    Camera& c = view.camera();
    c.world_up = up;
    c.target_m = Eigen::Vector3d(0.01, 0.02, -0.01);
    c.distance_m = 0.07;
    c.yaw_rad = -0.4;
    c.pitch_rad = 0.7;
    c.fov_y_rad = 0.8;
    view.Render(ViewFrame(), w, h);
    // The camera's axes are orthonormal, right-handed, Forward from the eye to the target.
    EXPECT_NEAR(c.Right().dot(c.Up()), 0.0, 1e-12);
    EXPECT_NEAR(c.Right().cross(c.Up()).dot(-c.Forward()), 1.0, 1e-12);
    EXPECT_NEAR((c.target_m - c.Eye()).normalized().dot(c.Forward()), 1.0, 1e-12);
    EXPECT_NEAR((c.target_m - c.Eye()).norm(), c.distance_m, 1e-12);
    EXPECT_GT(c.Up().dot(up), 0.0);  // pitch > 0: up on screen is up in the world
    // Known offsets in the camera frame: right 10 mm, up 5 mm, 20 mm nearer; and two others.
    const Eigen::Vector3d offsets[] = {{0.01, 0.005, -0.02}, {-0.02, 0.01, 0.03}, {0.0, -0.015, 0.0}};
    for (const Eigen::Vector3d& o : offsets) {
      const Eigen::Vector3d p = c.target_m + o.x() * c.Right() + o.y() * c.Up() - o.z() * c.Forward();
      const auto px = view.Project(p);
      ASSERT_TRUE(px.has_value());
      const Eigen::Vector2d want = Pinhole(c, w, h, p);
      EXPECT_NEAR(px->x(), want.x(), 0.5);
      EXPECT_NEAR(px->y(), want.y(), 0.5);
      // The closed form by hand for the first: f = 150 / tan(0.4).
      if (o.x() == 0.01) {
        const double f = 150.0 / std::tan(0.4), z = 0.07 + 0.02;
        EXPECT_NEAR(px->x(), 200.0 + f * 0.01 / z, 0.5);
        EXPECT_NEAR(px->y(), 150.0 - f * 0.005 / z, 0.5);
      }
    }
    // Behind the eye: no pixel.
    EXPECT_FALSE(view.Project(c.Eye() - 0.01 * c.Forward()).has_value());
  }
}

TEST_F(View3DTest, PickHitsBoxAtAnalyticDistance) {
  View3D view;
  ASSERT_TRUE(view.Init().ok());
  const double half = 0.008;
  const Eigen::Vector3d center(0.002, -0.001, 0.003);
  auto scene = BoxScene(half, center);
  view.SetScene(*scene);
  Camera& c = view.camera();
  c.target_m = center;
  c.distance_m = 0.06;
  c.yaw_rad = 0.5;
  c.pitch_rad = 0.35;
  const int w = 320, h = 240;
  view.Render(ViewFrame(), w, h);
  const cv::Mat img = view.ReadPixels();
  SaveArtifact(img, "view3d_box.png");
  // Ray from the eye through pixel (x, y): enters the box at the largest slab entry.
  auto analytic = [&](double x, double y) {
    const double f = 0.5 * h / std::tan(0.5 * c.fov_y_rad);
    const Eigen::Vector3d d =
        (c.Forward() + (x - 0.5 * w) / f * c.Right() - (y - 0.5 * h) / f * c.Up()).normalized();
    const Eigen::Vector3d o = c.Eye() - center;
    double t0 = -1e300, t1 = 1e300;
    for (int i = 0; i < 3; ++i) {
      double a = (-half - o[i]) / d[i], b = (half - o[i]) / d[i];
      if (a > b) std::swap(a, b);
      t0 = std::max(t0, a);
      t1 = std::min(t1, b);
    }
    return t0 <= t1 ? t0 : -1.0;
  };
  // The centre pixel: the ray along Forward, distance D - half / max |d_i| (d the eye direction).
  const auto hit = view.Pick(0.5 * w, 0.5 * h);
  ASSERT_TRUE(hit.has_value());
  const Eigen::Vector3d dir = -c.Forward();
  const double want = c.distance_m - half / dir.cwiseAbs().maxCoeff();
  EXPECT_NEAR(hit->distance_m, want, 1e-9);
  EXPECT_NEAR(hit->distance_m, analytic(0.5 * w, 0.5 * h), 1e-9);
  EXPECT_EQ(hit->object, 0);
  EXPECT_GE(hit->triangle, 0);
  EXPECT_LT(hit->triangle, 12);
  EXPECT_NEAR((hit->point_m - center).cwiseAbs().maxCoeff(), half, 1e-9);
  EXPECT_NEAR(hit->normal.norm(), 1.0, 1e-12);
  EXPECT_LT(hit->normal.dot(c.Forward()), 0.0);  // the face looks at the eye
  // Off-centre pixels, hits and misses, against the slab closed form; the picture agrees.
  int hits = 0, misses = 0;
  for (int y = 10; y < h; y += 23) {
    for (int x = 7; x < w; x += 29) {
      const double px = x + 0.5, py = y + 0.5;
      const double t = analytic(px, py);
      const auto p = view.Pick(px, py);
      const cv::Vec3b colour = img.at<cv::Vec3b>(y, x);
      if (t > 0.0) {
        ASSERT_TRUE(p.has_value()) << x << "," << y;
        EXPECT_NEAR(p->distance_m, t, 1e-9) << x << "," << y;
        EXPECT_FALSE(IsBackground(colour)) << x << "," << y;
        ++hits;
      } else {
        EXPECT_FALSE(p.has_value()) << x << "," << y;
        // One pixel away from the silhouette the multisampled edge may blend; test the pixel only
        // when its neighbours miss too.
        if (analytic(px + 1, py) < 0 && analytic(px - 1, py) < 0 && analytic(px, py + 1) < 0 &&
            analytic(px, py - 1) < 0) {
          EXPECT_TRUE(IsBackground(colour)) << x << "," << y;
        }
        ++misses;
      }
    }
  }
  EXPECT_GT(hits, 10);
  EXPECT_GT(misses, 10);
}

TEST_F(View3DTest, RenderLeavesFramebufferZeroAndViewport) {
  View3D view;
  ASSERT_TRUE(view.Init().ok());
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  glViewport(3, 5, 50, 40);
  auto scene = BoxScene(0.005, Eigen::Vector3d::Zero());
  view.SetScene(*scene);
  view.Render(ViewFrame(), 123, 77);
  GLint fbo = -1, viewport[4] = {0, 0, 0, 0};
  glGetIntegerv(GL_FRAMEBUFFER_BINDING, &fbo);
  glGetIntegerv(GL_VIEWPORT, viewport);
  EXPECT_EQ(fbo, 0);
  EXPECT_EQ(viewport[0], 3);
  EXPECT_EQ(viewport[1], 5);
  EXPECT_EQ(viewport[2], 50);
  EXPECT_EQ(viewport[3], 40);
  EXPECT_EQ(glGetError(), static_cast<GLenum>(GL_NO_ERROR));
  EXPECT_NE(view.texture(), 0u);
  const cv::Mat img = view.ReadPixels();
  EXPECT_EQ(img.cols, 123);
  EXPECT_EQ(img.rows, 77);
  EXPECT_EQ(img.type(), CV_8UC3);
  // Top row first: with the camera pitched down onto the box, the box is in the middle, the top
  // left corner is background.
  EXPECT_TRUE(IsBackground(img.at<cv::Vec3b>(0, 0)));
  EXPECT_FALSE(IsBackground(img.at<cv::Vec3b>(38, 61)));
}

// ---- The rod on a shipped scene ----------------------------------------------------------------

TEST_F(View3DTest, RodDrawnAtProjectedNodesStraightAndBent) {
  const haptics::LoadedScene& scene = ShippedScene("cavity_exploration");
  ASSERT_EQ(scene.objects.size(), 2u);
  View3D view;
  ASSERT_TRUE(view.Init().ok());
  view.SetScene(scene);
  const int w = 480, h = 360;
  // The whole scene first (ResetCamera frames it): anatomy, not background, at the centre.
  view.Render(ViewFrame(), w, h);
  cv::Mat img = view.ReadPixels();
  SaveArtifact(img, "view3d_cavity_scene.png");
  EXPECT_FALSE(IsBackground(PixelAt(img, Eigen::Vector2d(0.5 * w, 0.5 * h))));
  // A straight rod 16 mm long above the crown along +x, the handle behind the clamp (-x).
  Camera& c = view.camera();
  c.target_m = Eigen::Vector3d(0.0, 0.006, 0.0);
  c.distance_m = 0.05;
  c.yaw_rad = 0.2;
  c.pitch_rad = 0.35;
  const int n = 17;
  std::vector<Eigen::Vector3d> straight, bent;
  for (int i = 0; i < n; ++i) {
    const double s = 0.016 * i / (n - 1);
    straight.emplace_back(-0.008 + s, 0.010, 0.002);
    // Bent: a cantilever-like deflection 5 mm at the tip, along -y (toward the crown) and +z.
    const double q = s / 0.016;
    bent.push_back(straight.back() + Eigen::Vector3d(0.0, -0.005, 0.002) * q * q);
  }
  // Handle frame: +z (the handle's "back") along -x.
  Eigen::Matrix3d rot;
  rot.col(2) = -Eigen::Vector3d::UnitX();
  rot.col(0) = Eigen::Vector3d::UnitY();
  rot.col(1) = rot.col(2).cross(rot.col(0));
  ViewFrame fs = RodFrame(straight, rot);
  view.Render(fs, w, h);
  const cv::Mat straight_img = view.ReadPixels();
  SaveArtifact(straight_img, "view3d_rod_straight.png");
  ViewFrame fb = RodFrame(bent, rot);
  view.Render(fb, w, h);
  const cv::Mat bent_img = view.ReadPixels();
  SaveArtifact(bent_img, "view3d_rod_bent.png");
  int moved_checked = 0;
  for (int i = 1; i < n; ++i) {
    const auto ps = view.Project(straight[static_cast<std::size_t>(i)]);
    const auto pb = view.Project(bent[static_cast<std::size_t>(i)]);
    ASSERT_TRUE(ps && pb);
    EXPECT_TRUE(IsRodColour(PixelAt(straight_img, *ps))) << "straight node " << i;
    EXPECT_TRUE(IsRodColour(PixelAt(bent_img, *pb))) << "bent node " << i;
    // Where the node moved by more than the rod's projected width, its old pixel lost the rod.
    const double r_px = view.RodRadiusM(0.0) * 0.5 * h / std::tan(0.5 * c.fov_y_rad) / c.distance_m;
    if ((*pb - *ps).norm() > 2.0 * r_px + 3.0) {
      EXPECT_FALSE(IsRodColour(PixelAt(bent_img, *ps))) << "bent node " << i << " old pixel";
      ++moved_checked;
    }
  }
  EXPECT_GE(moved_checked, 5);
}

TEST_F(View3DTest, TaperedFileIsThinnerAtTheTip) {
  const haptics::LoadedScene& scene = ShippedScene("canal_niti");
  View3D view;
  ASSERT_TRUE(view.Init().ok());
  view.SetScene(scene);
  // The radius the view uses is the instrument's section: 0.375 mm at the clamp, 0.125 mm at the
  // tip (ISO 25/.02, 25 mm), linear between.
  const core::SectionDef& sec = scene.spec.instrument.rod.section;
  ASSERT_GT(sec.radius_base_m, sec.radius_tip_m);
  const double length = 0.025;
  EXPECT_NEAR(view.RodRadiusM(0.0), sec.radius_base_m, 1e-9);
  EXPECT_NEAR(view.RodRadiusM(length), sec.radius_tip_m, 1e-9);
  EXPECT_NEAR(view.RodRadiusM(0.5 * length), 0.5 * (sec.radius_base_m + sec.radius_tip_m), 1e-9);
  // Drawn across free space 40 mm above the tooth, seen square on: the vertical extent of the rod
  // colour at a node's column is 2 r f / z (+- 1.5 px of edge blending).
  Camera& c = view.camera();
  c.target_m = Eigen::Vector3d(0.0, 0.04, 0.0);
  c.distance_m = 0.03;
  c.yaw_rad = 0.0;
  c.pitch_rad = 0.0;
  std::vector<Eigen::Vector3d> nodes;
  for (int i = 0; i <= 25; ++i) nodes.emplace_back(-0.0125 + 0.001 * i, 0.04, 0.0);
  Eigen::Matrix3d rot;
  rot.col(2) = -Eigen::Vector3d::UnitX();
  rot.col(0) = Eigen::Vector3d::UnitY();
  rot.col(1) = rot.col(2).cross(rot.col(0));
  const int w = 640, h = 480;
  view.Render(RodFrame(nodes, rot), w, h);
  const cv::Mat img = view.ReadPixels();
  SaveArtifact(img, "view3d_niti_taper.png");
  const double f = 0.5 * h / std::tan(0.5 * c.fov_y_rad);
  for (int i : {3, 12, 22, 24}) {
    const auto p = view.Project(nodes[static_cast<std::size_t>(i)]);
    ASSERT_TRUE(p.has_value());
    const int x = static_cast<int>(p->x());
    int count = 0;
    for (int y = 0; y < h; ++y) count += IsRodColour(img.at<cv::Vec3b>(y, x)) ? 1 : 0;
    const double want = 2.0 * view.RodRadiusM(0.001 * i) * f / c.distance_m;
    EXPECT_NEAR(count, want, 1.5) << "node " << i;
  }
}

// ---- Zones on a shipped scenario ---------------------------------------------------------------

TEST_F(View3DTest, ZoneTintsAppearOnLabelledTriangles) {
  const curriculum::LoadedScenario& sc = ShippedScenario("cavity_exploration");
  ASSERT_EQ(sc.scene.objects.size(), 2u);
  const int crown = 0, gingiva = 1;
  ASSERT_EQ(sc.scene.spec.objects[crown].name, "crown");
  ASSERT_EQ(sc.scene.spec.objects[gingiva].name, "gingiva");
  const auto& names = sc.region_names[crown];
  const int floor = static_cast<int>(std::find(names.begin(), names.end(), "floor") - names.begin());
  const int outer = static_cast<int>(std::find(names.begin(), names.end(), "outer") - names.begin());
  ASSERT_LT(floor, static_cast<int>(names.size()));
  ASSERT_LT(outer, static_cast<int>(names.size()));
  View3D view;
  ASSERT_TRUE(view.Init().ok());
  const int w = 480, h = 360;
  auto look = [&](View3D* v) {
    Camera& c = v->camera();
    c.target_m = Eigen::Vector3d(0.0, 0.0, 0.0);
    c.distance_m = 0.035;
    c.yaw_rad = 0.3;
    c.pitch_rad = 1.1;
  };
  // The plain scene, then the scenario: the same pixels, with and without the tints.
  view.SetScene(sc.scene);
  look(&view);
  view.Render(ViewFrame(), w, h);
  const cv::Mat plain = view.ReadPixels();
  view.SetScenario(sc);
  look(&view);
  view.Render(ViewFrame(), w, h);
  const cv::Mat zoned = view.ReadPixels();
  SaveArtifact(plain, "view3d_cavity_plain.png");
  SaveArtifact(zoned, "view3d_cavity_zones.png");
  // Classify pixels by the triangle Pick finds under them (the loaded mesh's index, as
  // triangle_region uses) and test the tint of each class.
  int floor_n = 0, floor_green = 0, floor_plain_green = 0;
  int outer_n = 0, outer_green = 0;
  int gum_n = 0, gum_red = 0, gum_plain_red = 0;
  auto green = [](const cv::Vec3b& p) { return p[1] > p[2] + 25 && p[1] > p[0] + 25; };
  auto red = [](const cv::Vec3b& p) { return p[1] < 0.45 * p[2] && p[0] < 0.45 * p[2]; };
  for (int y = 2; y < h; y += 4) {
    for (int x = 2; x < w; x += 4) {
      const auto hit = view.Pick(x + 0.5, y + 0.5);
      if (!hit) continue;
      const cv::Vec3b z = zoned.at<cv::Vec3b>(y, x), p = plain.at<cv::Vec3b>(y, x);
      if (hit->object == crown) {
        const int label = sc.triangle_region[crown][static_cast<std::size_t>(hit->triangle)];
        if (label == floor) {
          ++floor_n;
          floor_green += green(z);
          floor_plain_green += green(p);
        } else if (label == outer) {
          ++outer_n;
          outer_green += green(z);
        }
      } else if (hit->object == gingiva) {
        ++gum_n;
        gum_red += red(z);
        gum_plain_red += red(p);
      }
    }
  }
  ASSERT_GT(floor_n, 30);
  ASSERT_GT(outer_n, 100);
  ASSERT_GT(gum_n, 100);
  EXPECT_GE(floor_green, 0.9 * floor_n);        // target: green
  EXPECT_LE(floor_plain_green, 0.02 * floor_n);  // not before the scenario's zones
  EXPECT_LE(outer_green, 0.02 * outer_n);        // the crown's outer surface is no zone
  EXPECT_GE(gum_red, 0.9 * gum_n);              // forbidden: red
  EXPECT_LE(gum_plain_red, 0.02 * gum_n);
}

// Canal and navigation scenarios draw their anatomy translucent: a rod inside the canal or the
// vessel, along the exercise path, shows through at its projected nodes.
TEST_F(View3DTest, RodInsideCanalAndVesselShowsThrough) {
  for (const char* name : {"canal_negotiation", "vessel_navigation"}) {
    const curriculum::LoadedScenario& sc = ShippedScenario(name);
    ASSERT_TRUE(sc.spec.has_path) << name;
    View3D view;
    ASSERT_TRUE(view.Init().ok());
    view.SetScenario(sc);
    // The path in the world (its object's pose).
    core::Pose pose;
    for (std::size_t i = 0; i < sc.scene.spec.objects.size(); ++i) {
      if (sc.scene.spec.objects[i].name == sc.spec.path.object) pose = sc.scene.objects[i].pose;
    }
    std::vector<Eigen::Vector3d> nodes;
    const std::size_t n = std::min<std::size_t>(sc.spec.path.points_m.size(), 60);
    for (std::size_t i = 0; i < n; ++i) {
      nodes.push_back(pose.rotation * sc.spec.path.points_m[i] + pose.position_m);
    }
    // The handle behind the first point, against the path's direction.
    const Eigen::Vector3d back = (nodes[0] - nodes[1]).normalized();
    Eigen::Matrix3d rot;
    rot.col(2) = back;
    rot.col(0) = back.unitOrthogonal();
    rot.col(1) = rot.col(2).cross(rot.col(0));
    Camera& c = view.camera();
    c.target_m = 0.5 * (nodes.front() + nodes.back());
    c.distance_m = 2.5 * (nodes.back() - nodes.front()).norm() + 0.01;
    const int w = 480, h = 360;
    view.Render(RodFrame(nodes, rot), w, h);
    const cv::Mat img = view.ReadPixels();
    SaveArtifact(img, std::string("view3d_inside_") + name + ".png");
    int shown = 0, tested = 0;
    for (std::size_t i = 2; i < nodes.size(); ++i) {
      // The handle's near rim (5 mm radius, the camera 23 degrees above) covers the first ~2 mm.
      if ((nodes[i] - nodes[0]).norm() < 0.003) continue;
      const auto p = view.Project(nodes[i]);
      ASSERT_TRUE(p.has_value());
      ++tested;
      shown += IsRodColour(PixelAt(img, *p)) ? 1 : 0;
    }
    EXPECT_GE(shown, 0.9 * tested) << name;
  }
}

// Contacts, arrows and the ghost draw where they should; SetHighlight recolours picked triangles.
TEST_F(View3DTest, ContactsGhostAndHighlight) {
  View3D view;
  ASSERT_TRUE(view.Init().ok());
  const double half = 0.006;
  auto scene = BoxScene(half, Eigen::Vector3d::Zero());
  view.SetScene(*scene);
  Camera& c = view.camera();
  c.target_m = Eigen::Vector3d::Zero();
  c.distance_m = 0.05;
  c.yaw_rad = 0.0;
  c.pitch_rad = 0.0;  // looking along -z at the +z face
  const int w = 320, h = 240;
  view.Render(ViewFrame(), w, h);
  // A pixel on the +z face away from its diagonal (the two triangles' shared edge).
  const int px = w / 2 + 25, py = h / 2 + 6;
  const auto centre = view.Pick(px + 0.5, py + 0.5);
  ASSERT_TRUE(centre.has_value());
  EXPECT_NEAR(centre->normal.z(), 1.0, 1e-12);
  EXPECT_NEAR(centre->point_m.z(), half, 1e-12);
  EXPECT_NEAR(centre->distance_m, c.distance_m - half, 1e-3);
  const cv::Vec3b before = view.ReadPixels().at<cv::Vec3b>(py, px);
  // Highlight the triangle under the centre: it turns yellow (blue channel drops).
  view.SetHighlight(0, {centre->triangle});
  view.Render(ViewFrame(), w, h);
  const cv::Vec3b lit = view.ReadPixels().at<cv::Vec3b>(py, px);
  EXPECT_LT(lit[0] + 60, before[0]);
  view.SetHighlight(0, {});
  view.Render(ViewFrame(), w, h);
  const cv::Vec3b cleared = view.ReadPixels().at<cv::Vec3b>(py, px);
  EXPECT_NEAR(cleared[0], before[0], 2);
  // A contact on the +z face at (2, 1, h) mm with 1 N: a yellow sphere there, an orange arrow
  // along +z (toward the eye, so it covers the sphere's centre: test the sphere beside it).
  ViewFrame f;
  f.contacts = 1;
  f.contact[0].object = 0;
  f.contact[0].triangle = centre->triangle;
  f.contact[0].normal_force_n = 1.0f;
  f.contact[0].point_m = Eigen::Vector3f(0.002f, 0.001f, static_cast<float>(half));
  f.force_arrow_m_per_n = 0.01;
  // The ghost target off the box: a translucent handle brightens the background behind it.
  f.has_target = true;
  f.target.position_m = Eigen::Vector3d(-0.012, 0.002, 0.0);
  f.target.rotation = Eigen::AngleAxisd(-0.5 * M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
  view.Render(f, w, h);
  const cv::Mat img = view.ReadPixels();
  SaveArtifact(img, "view3d_contacts_ghost.png");
  const auto pc = view.Project(Eigen::Vector3d(0.002 + 0.25e-3, 0.001, half));
  ASSERT_TRUE(pc.has_value());
  const cv::Vec3b sphere = PixelAt(img, *pc);
  EXPECT_GT(sphere[2], sphere[0] + 80);  // yellow / orange: red and green well over blue
  EXPECT_GT(sphere[1], sphere[0] + 40);
  // The ghost's handle runs from the target clamp along its +z (the explorer's back), world +y
  // here: 8 mm up it.
  const auto pg = view.Project(f.target.position_m + Eigen::Vector3d(0, 0.008, 0));
  ASSERT_TRUE(pg.has_value());
  const cv::Vec3b ghost = PixelAt(img, *pg);
  EXPECT_FALSE(IsBackground(ghost));
  EXPECT_GT(ghost[0], 41 + 20);  // pale cyan over the dark background
}


// ---- The camera's mouse input in an ImGui window ------------------------------------------------

// Frames of a real ImGui context (input set on ImGuiIO, no platform backend): right drag orbits,
// middle drag pans by the pixel's size at the target, Ctrl + wheel zooms; image_rect is the image.
TEST_F(View3DTest, DrawImGuiOrbitsPansAndZooms) {
  ImGui::CreateContext();
  ImGuiIO& io = ImGui::GetIO();
  io.IniFilename = nullptr;
  io.DisplaySize = ImVec2(800, 600);
  io.DeltaTime = 1.0f / 60.0f;
  unsigned char* pixels = nullptr;
  int fw = 0, fh = 0;
  io.Fonts->GetTexDataAsRGBA32(&pixels, &fw, &fh);
  View3D view;
  ASSERT_TRUE(view.Init().ok());
  view.Render(ViewFrame(), 400, 300);
  bool hovered = false;
  auto frame = [&](float x, float y, int button, bool ctrl = false, float wheel = 0.0f) {
    io.MousePos = ImVec2(x, y);
    for (int b = 0; b < 3; ++b) io.MouseDown[b] = (b == button);
    io.KeyCtrl = ctrl;
    io.MouseWheel = wheel;
    ImGui::NewFrame();
    ImGui::SetNextWindowPos(ImVec2(0, 0));
    ImGui::SetNextWindowSize(ImVec2(600, 500));
    ImGui::Begin("view", nullptr, ImGuiWindowFlags_NoDecoration | ImGuiWindowFlags_NoMove);
    hovered = view.DrawImGui(400, 300);
    ImGui::End();
    ImGui::Render();
  };
  frame(100, 100, -1);
  frame(100, 100, -1);
  EXPECT_TRUE(hovered);
  const auto rect = view.image_rect();
  EXPECT_FLOAT_EQ(rect[2], 400.0f);
  EXPECT_FLOAT_EQ(rect[3], 300.0f);
  EXPECT_GE(rect[0], 0.0f);
  EXPECT_LT(rect[0], 100.0f);
  frame(700, 550, -1);  // outside the image
  EXPECT_FALSE(hovered);
  // Right drag by (20, 10) px: yaw -0.16 rad, pitch +0.08 rad (0.008 rad per pixel).
  Camera& c = view.camera();
  const Camera c0 = c;
  frame(100, 100, -1);
  frame(100, 100, 1);
  frame(120, 110, 1);
  EXPECT_NEAR(c.yaw_rad, c0.yaw_rad - 0.16, 1e-6);
  EXPECT_NEAR(c.pitch_rad, c0.pitch_rad + 0.08, 1e-6);
  EXPECT_EQ(c.target_m, c0.target_m);
  frame(120, 110, -1);
  // Middle drag by (-30, 12) px: the target moves by (30 Right + 12 Up) m_per_px.
  const Camera c1 = c;
  frame(120, 110, 2);
  frame(90, 122, 2);
  const double m_per_px = 2.0 * c1.distance_m * std::tan(0.5 * c1.fov_y_rad) / 300.0;
  EXPECT_NEAR((c.target_m - (c1.target_m + (30.0 * c1.Right() + 12.0 * c1.Up()) * m_per_px)).norm(),
              0.0, 1e-9);
  EXPECT_EQ(c.yaw_rad, c1.yaw_rad);
  frame(90, 122, -1);
  // Ctrl + wheel: one notch in scales the distance by 0.88; the wheel alone leaves it.
  const double d0 = c.distance_m;
  frame(90, 122, -1, true, 1.0f);
  EXPECT_NEAR(c.distance_m, 0.88 * d0, 1e-12);
  frame(90, 122, -1, false, 1.0f);
  EXPECT_NEAR(c.distance_m, 0.88 * d0, 1e-12);
  ImGui::DestroyContext();
}

}  // namespace
}  // namespace pliant::app::gui
