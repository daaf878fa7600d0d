// The virtual stylus: the target's speed and turn-rate limits, the workspace clamp, SetWanted, and
// the mouse / keyboard mapping through a real ImGui context (no window: input set on ImGuiIO).
#include "gui/virtual_stylus.h"

#include <gtest/gtest.h>
#include <imgui.h>

#include <cmath>

#include <Eigen/Geometry>

#include "gui/view3d.h"

namespace pliant::app::gui {
namespace {

core::Pose At(const Eigen::Vector3d& p) {
  core::Pose pose;
  pose.position_m = p;
  return pose;
}

// A 0.1 m jump takes at least 0.1 / max_speed s of updates, never more than max_speed dt per
// update, along the straight line, and ends exactly on the wanted position.
TEST(VirtualStylusTest, JumpIsRateLimited) {
  VirtualStylusDef def;
  def.max_speed_m_per_s = 0.25;
  VirtualStylus stylus(def);
  const haptics::DeviceLimits limits = haptics::PhantomDesktopLimits();
  const Eigen::Vector3d start(-0.05, 0.0, 0.01), goal(0.05, 0.0, 0.01);
  stylus.Reset(At(start), limits);
  stylus.SetWanted(At(goal));
  EXPECT_EQ(stylus.wanted().position_m, goal);
  const Camera camera;
  const double dt = 1.0 / 120.0;
  double t = 0.0;
  int steps = 0;
  Eigen::Vector3d last = stylus.target().position_m;
  while ((stylus.target().position_m - goal).norm() > 0.0 && steps < 10000) {
    stylus.Update(camera, false, dt);
    const Eigen::Vector3d now = stylus.target().position_m;
    EXPECT_LE((now - last).norm(), def.max_speed_m_per_s * dt * (1.0 + 1e-12)) << steps;
    // On the segment start-goal.
    EXPECT_NEAR((now - start).cross(goal - start).norm(), 0.0, 1e-15);
    last = now;
    t += dt;
    ++steps;
  }
  EXPECT_EQ(stylus.target().position_m, goal);
  EXPECT_GE(t, 0.1 / def.max_speed_m_per_s - 1e-12);
  EXPECT_LE(t, 0.1 / def.max_speed_m_per_s + dt + 1e-12);  // and no slower than the limit
  EXPECT_EQ(steps, 48);  // 0.1 m / (0.25 m/s / 120 Hz) = 48 updates
  // A step within the limit is taken at once.
  stylus.SetWanted(At(goal + Eigen::Vector3d(0.001, 0.0, 0.0)));
  stylus.Update(camera, false, dt);
  EXPECT_EQ(stylus.target().position_m, stylus.wanted().position_m);
  // A huge dt (a stalled frame) is capped at 0.25 s: 62.5 mm at most.
  stylus.SetWanted(At(start));
  const Eigen::Vector3d before = stylus.target().position_m;
  stylus.Update(camera, false, 10.0);
  EXPECT_NEAR((stylus.target().position_m - before).norm(), 0.25 * def.max_speed_m_per_s, 1e-12);
}

TEST(VirtualStylusTest, ClampedToTheWorkspace) {
  VirtualStylus stylus;
  haptics::DeviceLimits limits = haptics::PhantomDesktopLimits();
  limits.workspace_min_m = Eigen::Vector3d(-0.08, -0.06, -0.06);
  limits.workspace_max_m = Eigen::Vector3d(0.08, 0.06, 0.06);
  // Reset outside: clamped.
  stylus.Reset(At(Eigen::Vector3d(0.2, 0.0, -0.1)), limits);
  EXPECT_EQ(stylus.target().position_m, Eigen::Vector3d(0.08, 0.0, -0.06));
  // Wanted outside: clamped, and the target ends on the box.
  stylus.SetWanted(At(Eigen::Vector3d(-1.0, 0.5, 0.03)));
  EXPECT_EQ(stylus.wanted().position_m, Eigen::Vector3d(-0.08, 0.06, 0.03));
  const Camera camera;
  for (int i = 0; i < 1000; ++i) {
    stylus.Update(camera, false, 0.01);
    const Eigen::Vector3d p = stylus.target().position_m;
    EXPECT_TRUE((p.array() >= limits.workspace_min_m.array()).all() &&
                (p.array() <= limits.workspace_max_m.array()).all());
  }
  EXPECT_EQ(stylus.target().position_m, Eigen::Vector3d(-0.08, 0.06, 0.03));
  // Not-a-number goes to the box centre on that axis, never into the target.
  stylus.SetWanted(At(Eigen::Vector3d(std::nan(""), 0.0, 0.0)));
  EXPECT_EQ(stylus.wanted().position_m.x(), 0.0);
}

TEST(VirtualStylusTest, SetWantedRotationTurnsAtTheRateLimit) {
  VirtualStylusDef def;
  def.max_angular_speed_rad_per_s = 2.0;
  VirtualStylus stylus(def);
  stylus.Reset(At(Eigen::Vector3d::Zero()), haptics::PhantomDesktopLimits());
  core::Pose wanted = At(Eigen::Vector3d(0.01, 0.0, 0.0));
  wanted.rotation = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  stylus.SetWanted(wanted);
  EXPECT_TRUE(stylus.wanted().rotation.isApprox(wanted.rotation, 1e-12));
  const Camera camera;
  const double dt = 0.1;
  stylus.Update(camera, false, dt);
  const Eigen::AngleAxisd turned(stylus.target().rotation);
  EXPECT_NEAR(turned.angle(), def.max_angular_speed_rad_per_s * dt, 1e-9);
  EXPECT_NEAR(std::abs(turned.axis().z()), 1.0, 1e-9);
  for (int i = 0; i < 20; ++i) stylus.Update(camera, false, dt);
  EXPECT_TRUE(stylus.target().rotation.isApprox(wanted.rotation, 1e-12));
  EXPECT_EQ(stylus.target().position_m, wanted.position_m);
  // A rotation that is not finite is ignored; its position still applies.
  core::Pose bad = At(Eigen::Vector3d(0.0, 0.01, 0.0));
  bad.rotation(0, 0) = std::nan("");
  stylus.SetWanted(bad);
  EXPECT_TRUE(stylus.wanted().rotation.isApprox(wanted.rotation, 1e-12));
  EXPECT_EQ(stylus.wanted().position_m, bad.position_m);
}

// Mouse and keys through ImGui: a frame per input state, as the app does.
class VirtualStylusInputTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ImGui::CreateContext();
    ImGuiIO& io = ImGui::GetIO();
    io.IniFilename = nullptr;
    io.DisplaySize = ImVec2(800, 600);
    io.DeltaTime = 1.0f / 60.0f;
    unsigned char* pixels = nullptr;
    int w = 0, h = 0;
    io.Fonts->GetTexDataAsRGBA32(&pixels, &w, &h);
    io.KeyMap[ImGuiKey_LeftArrow] = 1;
    io.KeyMap[ImGuiKey_RightArrow] = 2;
    io.KeyMap[ImGuiKey_UpArrow] = 3;
    io.KeyMap[ImGuiKey_DownArrow] = 4;
    io.KeyMap[ImGuiKey_PageUp] = 5;
    io.KeyMap[ImGuiKey_PageDown] = 6;
    camera_.target_m = Eigen::Vector3d(0.0, 0.01, 0.0);
    camera_.distance_m = 0.08;
    camera_.yaw_rad = 0.4;
    camera_.pitch_rad = 0.5;
    VirtualStylusDef def;
    def.max_speed_m_per_s = 100.0;  // the target follows at once: these tests are about the mapping
    def.max_angular_speed_rad_per_s = 1000.0;
    stylus_ = VirtualStylus(def);
    stylus_.Reset(At(Eigen::Vector3d(0.01, 0.02, 0.0)), haptics::PhantomDesktopLimits());
  }
  void TearDown() override { ImGui::DestroyContext(); }
  // One UI frame with the given mouse state; returns the stylus update's effect.
  void Frame(float x, float y, bool left, bool shift = false, float wheel = 0.0f, int key = -1,
             bool ctrl = false) {
    ImGuiIO& io = ImGui::GetIO();
    io.MousePos = ImVec2(x, y);
    io.MouseDown[0] = left;
    io.KeyShift = shift;
    io.KeyCtrl = ctrl;
    io.MouseWheel = wheel;
    for (int k = 1; k <= 6; ++k) io.KeysDown[k] = (k == key);
    ImGui::NewFrame();
    stylus_.Update(camera_, true, 1.0 / 60.0, kViewHeight);
    ImGui::EndFrame();
  }
  static constexpr float kViewHeight = 500.0f;
  Camera camera_;
  VirtualStylus stylus_;
};

TEST_F(VirtualStylusInputTest, LeftDragMovesInTheCameraPlaneUnderTheMouse) {
  Frame(100, 100, false);
  Frame(100, 100, true);  // press
  EXPECT_TRUE(stylus_.dragging());
  const Eigen::Vector3d p0 = stylus_.wanted().position_m;
  Frame(130, 80, true);  // drag 30 px right, 20 px up
  const double depth = (p0 - camera_.Eye()).dot(camera_.Forward());
  const double m_per_px = 2.0 * depth * std::tan(0.5 * camera_.fov_y_rad) / kViewHeight;
  const Eigen::Vector3d want = p0 + (30.0 * camera_.Right() + 20.0 * camera_.Up()) * m_per_px;
  EXPECT_NEAR((stylus_.wanted().position_m - want).norm(), 0.0, 1e-12);
  EXPECT_NEAR((stylus_.wanted().position_m - p0).dot(camera_.Forward()), 0.0, 1e-15);
  EXPECT_EQ(stylus_.target().position_m, stylus_.wanted().position_m);
  Frame(130, 80, false);  // release
  EXPECT_FALSE(stylus_.dragging());
  const Eigen::Vector3d p1 = stylus_.wanted().position_m;
  Frame(200, 200, false);  // moving without the button does nothing
  EXPECT_EQ(stylus_.wanted().position_m, p1);
}

TEST_F(VirtualStylusInputTest, WheelMovesAlongTheViewAndCtrlWheelDoesNot) {
  Frame(100, 100, false);
  const Eigen::Vector3d p0 = stylus_.wanted().position_m;
  Frame(100, 100, false, false, 2.0f);
  EXPECT_NEAR((stylus_.wanted().position_m - (p0 + 0.002 * camera_.Forward())).norm(), 0.0, 1e-15);
  const Eigen::Vector3d p1 = stylus_.wanted().position_m;
  Frame(100, 100, false, false, 1.0f, -1, true);  // Ctrl + wheel is the camera's zoom
  EXPECT_EQ(stylus_.wanted().position_m, p1);
}

TEST_F(VirtualStylusInputTest, ShiftDragRotatesAboutCameraAxes) {
  Frame(100, 100, false);
  Frame(100, 100, true, true);
  const Eigen::Vector3d p0 = stylus_.wanted().position_m;
  Frame(140, 100, true, true);  // 40 px right: 0.2 rad about Up
  const Eigen::AngleAxisd turned(stylus_.wanted().rotation);
  EXPECT_NEAR(turned.angle(), 40 * 0.005, 1e-12);
  EXPECT_NEAR(std::abs(turned.axis().dot(camera_.Up())), 1.0, 1e-12);
  EXPECT_EQ(stylus_.wanted().position_m, p0);  // rotation only
}

TEST_F(VirtualStylusInputTest, KeysStepOneMillimetreOrATenthWithShift) {
  Frame(100, 100, false);
  const Eigen::Vector3d p0 = stylus_.wanted().position_m;
  Frame(100, 100, false, false, 0.0f, 3);  // Up arrow
  EXPECT_NEAR((stylus_.wanted().position_m - (p0 + 0.001 * camera_.Up())).norm(), 0.0, 1e-15);
  Frame(100, 100, false, false, 0.0f, -1);
  const Eigen::Vector3d p1 = stylus_.wanted().position_m;
  Frame(100, 100, false, true, 0.0f, 1);  // Shift + Left arrow
  EXPECT_NEAR((stylus_.wanted().position_m - (p1 - 0.0001 * camera_.Right())).norm(), 0.0, 1e-15);
  Frame(100, 100, false, false, 0.0f, -1);
  const Eigen::Vector3d p2 = stylus_.wanted().position_m;
  Frame(100, 100, false, false, 0.0f, 5);  // Page Up: into the scene
  EXPECT_NEAR((stylus_.wanted().position_m - (p2 + 0.001 * camera_.Forward())).norm(), 0.0, 1e-15);
}

}  // namespace
}  // namespace pliant::app::gui
