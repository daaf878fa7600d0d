// The mouse/keyboard virtual stylus (virtual_stylus.h).
#include "virtual_stylus.h"

#include <imgui.h>

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

#include "view3d.h"

namespace pliant::app::gui {
namespace {

Eigen::Vector3d Clamp(const Eigen::Vector3d& p, const haptics::DeviceLimits& l) {
  Eigen::Vector3d q = p;
  for (int i = 0; i < 3; ++i) {
    const double lo = std::min(l.workspace_min_m[i], l.workspace_max_m[i]);
    const double hi = std::max(l.workspace_min_m[i], l.workspace_max_m[i]);
    q[i] = std::isfinite(q[i]) ? std::clamp(q[i], lo, hi) : 0.5 * (lo + hi);
  }
  return q;
}

// The nearest rotation (orthonormal, det +1) to `r`, through its quaternion.
Eigen::Matrix3d Orthonormal(const Eigen::Matrix3d& r) {
  Eigen::Quaterniond q(r);
  if (!(q.norm() > 0.0) || !q.coeffs().allFinite()) return Eigen::Matrix3d::Identity();
  return q.normalized().toRotationMatrix();
}

bool KeyPressed(ImGuiKey key) {
  const int index = ImGui::GetKeyIndex(key);
  return index >= 0 && ImGui::IsKeyPressed(index, true);
}

}  // namespace

VirtualStylus::VirtualStylus(const VirtualStylusDef& def) : def_(def) {}

void VirtualStylus::Reset(const core::Pose& pose, const haptics::DeviceLimits& limits) {
  limits_ = limits;
  dragging_ = false;
  wanted_.rotation = pose.rotation.allFinite() ? Orthonormal(pose.rotation)
                                               : Eigen::Matrix3d::Identity();
  wanted_.position_m = Clamp(pose.position_m, limits_);
  target_ = wanted_;
}

void VirtualStylus::SetWanted(const core::Pose& pose) {
  wanted_.position_m = Clamp(pose.position_m, limits_);
  if (pose.rotation.allFinite()) wanted_.rotation = Orthonormal(pose.rotation);
}

void VirtualStylus::Update(const Camera& camera, bool hovered, double dt_s, float view_height_px) {
  const Eigen::Vector3d right = camera.Right(), up = camera.Up(), forward = camera.Forward();
  if (hovered || dragging_) {
    const ImGuiIO& io = ImGui::GetIO();
    // A left drag starts on the view and lasts while the button is held.
    if (hovered && ImGui::IsMouseClicked(ImGuiMouseButton_Left)) dragging_ = true;
    if (!io.MouseDown[ImGuiMouseButton_Left]) dragging_ = false;
    const double dx = io.MouseDelta.x, dy = io.MouseDelta.y;
    if (dragging_ && std::isfinite(dx) && std::isfinite(dy) && (dx != 0.0 || dy != 0.0)) {
      if (io.KeyShift) {
        const Eigen::AngleAxisd yaw(dx * def_.rotate_rad_per_px, up);
        const Eigen::AngleAxisd pitch(dy * def_.rotate_rad_per_px, right);
        wanted_.rotation = Orthonormal((yaw * pitch).toRotationMatrix() * wanted_.rotation);
      } else {
        double m_per_px = def_.drag_m_per_px;
        if (view_height_px > 0.0f) {
          const double depth =
              std::max((wanted_.position_m - camera.Eye()).dot(forward), 1e-4);
          m_per_px = 2.0 * depth * std::tan(0.5 * camera.fov_y_rad) / view_height_px;
        }
        wanted_.position_m += (dx * right - dy * up) * m_per_px;
      }
    }
    if (hovered) {
      // The wheel pushes along the view (Ctrl + wheel belongs to the camera's zoom).
      if (!io.KeyCtrl && io.MouseWheel != 0.0f && std::isfinite(io.MouseWheel)) {
        wanted_.position_m += forward * (def_.wheel_step_m * io.MouseWheel);
      }
      // Keys step the wanted position.
      const double step = io.KeyShift ? def_.key_fine_step_m : def_.key_step_m;
      if (KeyPressed(ImGuiKey_LeftArrow)) wanted_.position_m -= step * right;
      if (KeyPressed(ImGuiKey_RightArrow)) wanted_.position_m += step * right;
      if (KeyPressed(ImGuiKey_UpArrow)) wanted_.position_m += step * up;
      if (KeyPressed(ImGuiKey_DownArrow)) wanted_.position_m -= step * up;
      if (KeyPressed(ImGuiKey_PageUp)) wanted_.position_m += step * forward;
      if (KeyPressed(ImGuiKey_PageDown)) wanted_.position_m -= step * forward;
    }
    wanted_.position_m = Clamp(wanted_.position_m, limits_);
  }
  Advance(dt_s);
}

void VirtualStylus::Advance(double dt_s) {
  const double dt = std::isfinite(dt_s) ? std::clamp(dt_s, 0.0, 0.25) : 0.0;
  // Position: straight toward the wanted one, at most max_speed dt.
  const Eigen::Vector3d d = wanted_.position_m - target_.position_m;
  const double max_step = std::max(def_.max_speed_m_per_s, 0.0) * dt;
  const double dist = d.norm();
  // (A relative 1e-12 of slack: the last of n equal steps is not lost to round-off.)
  if (dist <= max_step * (1.0 + 1e-12)) {
    target_.position_m = wanted_.position_m;
  } else if (dist > 0.0) {
    target_.position_m += d * (max_step / dist);
  }
  target_.position_m = Clamp(target_.position_m, limits_);
  // Rotation: along the shortest arc, at most max_angular_speed dt.
  const Eigen::Quaterniond from(target_.rotation), to(wanted_.rotation);
  const double angle = from.angularDistance(to);
  const double max_turn = std::max(def_.max_angular_speed_rad_per_s, 0.0) * dt;
  if (angle <= max_turn) {
    target_.rotation = wanted_.rotation;
  } else if (angle > 0.0) {
    target_.rotation = from.slerp(max_turn / angle, to).normalized().toRotationMatrix();
  }
}

}  // namespace pliant::app::gui
