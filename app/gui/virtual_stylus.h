#pragma once
/// \file virtual_stylus.h
/// The mouse/keyboard virtual stylus: the target pose the simulated device's virtual hand
/// follows when no haptic device is present. Left drag moves the target in the plane facing the
/// camera (through the target), the wheel moves it along the view direction, Shift + left drag
/// rotates it about the camera's up and right axes, and the arrow keys / Page Up / Page Down step
/// it (1 mm, Shift: 0.1 mm). The target is kept inside the device workspace and its speed limited
/// (so a mouse jump is not a blow to the hand).
#include "pliant/core/rod_solution.h"
#include "pliant/haptics/device.h"

namespace pliant::app::gui {

struct Camera;

struct VirtualStylusDef {
  double max_speed_m_per_s = 0.25;  ///< target speed limit (m/s).
  double wheel_step_m = 0.001;      ///< depth per wheel notch (m).
  double rotate_rad_per_px = 0.005; ///< Shift + drag rotation rate.
};

class VirtualStylus {
 public:
  explicit VirtualStylus(const VirtualStylusDef& def = VirtualStylusDef());
  /// Starts at `pose` inside `limits`' workspace.
  void Reset(const core::Pose& pose, const haptics::DeviceLimits& limits);
  /// One UI frame: reads ImGui's mouse and keyboard when `hovered` (the 3D view), moves the
  /// wanted pose, and advances the rate-limited target by `dt_s`.
  void Update(const Camera& camera, bool hovered, double dt_s);
  /// Moves the wanted pose directly (UI script, tests): world position and rotation.
  void SetWanted(const core::Pose& pose);
  /// The target to publish this frame (rate-limited towards the wanted pose).
  const core::Pose& target() const { return target_; }
  const core::Pose& wanted() const { return wanted_; }

 private:
  VirtualStylusDef def_;
  haptics::DeviceLimits limits_;
  core::Pose wanted_;
  core::Pose target_;
};

}  // namespace pliant::app::gui
