#pragma once
/// \file virtual_stylus.h
/// The mouse/keyboard virtual stylus: the target pose the simulated device's virtual hand
/// follows when no haptic device is present. Left drag moves the target in the plane facing the
/// camera (through the target), the wheel moves it along the view direction, Shift + left drag
/// rotates it about the camera's up and right axes, and the arrow keys / Page Up / Page Down step
/// it (1 mm, Shift: 0.1 mm). The target is kept inside the device workspace and its speed limited
/// (so a mouse jump is not a blow to the hand).
///
/// Mapping (camera axes from view3d.h Camera: Right, Up, Forward):
///  - left drag (no Shift): the wanted position moves by (dx Right - dy Up) m_per_px, where
///    m_per_px = 2 d tan(fov_y / 2) / view_height_px at the depth d of the wanted position along
///    Forward (the point under the mouse stays under it), or def.drag_m_per_px without a view
///    height;
///  - wheel (no Ctrl: Ctrl + wheel is the camera's zoom): +wheel_step_m along Forward per notch
///    (wheel away from the user pushes the stylus into the scene);
///  - Shift + left drag: the wanted rotation turns by dx rotate_rad_per_px about Up and by
///    dy rotate_rad_per_px about Right (world axes, about the stylus origin);
///  - Left / Right arrow: -/+ Right; Up / Down arrow: +/- Up; Page Up / Page Down: +/- Forward;
///    key_step_m per press (key repeat applies), key_fine_step_m with Shift.
/// The wanted position is clamped to the workspace box (haptics::DeviceLimits, device frame = the
/// world frame); the target moves toward the wanted pose by at most max_speed_m_per_s dt and turns
/// toward its rotation by at most max_angular_speed_rad_per_s dt per Update.
#include "pliant/core/rod_solution.h"
#include "pliant/haptics/device.h"

namespace pliant::app::gui {

struct Camera;

struct VirtualStylusDef {
  double max_speed_m_per_s = 0.25;  ///< target speed limit (m/s), > 0.
  double max_angular_speed_rad_per_s = 6.0;  ///< target turn rate limit (rad/s), > 0.
  double wheel_step_m = 0.001;      ///< depth per wheel notch (m).
  double rotate_rad_per_px = 0.005; ///< Shift + drag rotation rate.
  double key_step_m = 0.001;        ///< arrow / page key step (m).
  double key_fine_step_m = 0.0001;  ///< arrow / page key step with Shift (m).
  double drag_m_per_px = 1e-4;      ///< drag scale when Update gets no view height (m/px).
};

class VirtualStylus {
 public:
  explicit VirtualStylus(const VirtualStylusDef& def = VirtualStylusDef());
  /// Starts at `pose` inside `limits`' workspace (the position clamped into it).
  void Reset(const core::Pose& pose, const haptics::DeviceLimits& limits);
  /// One UI frame: reads ImGui's mouse and keyboard when `hovered` (the 3D view), moves the
  /// wanted pose, and advances the rate-limited target by `dt_s` (s, clamped to [0, 0.25]).
  /// `view_height_px` (the 3D image's height in pixels, 0: unknown) scales the drag so that the
  /// stylus follows the mouse. A drag begun on the view continues while the button is held. Needs
  /// an ImGui context (between NewFrame and Render) only when `hovered` or dragging.
  void Update(const Camera& camera, bool hovered, double dt_s, float view_height_px = 0.0f);
  /// Moves the wanted pose directly (UI script, tests): world position and rotation. The position
  /// is clamped to the workspace; a rotation that is not finite is ignored (the position still
  /// applies); the rotation is re-orthonormalised.
  void SetWanted(const core::Pose& pose);
  /// The target to publish this frame (rate-limited towards the wanted pose).
  const core::Pose& target() const { return target_; }
  const core::Pose& wanted() const { return wanted_; }
  const haptics::DeviceLimits& limits() const { return limits_; }
  /// True while a left drag begun on the view is in progress.
  bool dragging() const { return dragging_; }

 private:
  void Advance(double dt_s);
  VirtualStylusDef def_;
  haptics::DeviceLimits limits_;
  core::Pose wanted_;
  core::Pose target_;
  bool dragging_ = false;
};

}  // namespace pliant::app::gui
