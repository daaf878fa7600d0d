#pragma once
/// \file view3d.h
/// The 3D view: lit anatomy meshes, the deformed rod as a tube, the stylus handle, contact points
/// and force arrows, target and forbidden zones shaded; an orbit / pan / zoom camera. OpenGL 3.3
/// core ("#version 330 core"), rendered into an offscreen framebuffer of any size, so the same
/// picture goes into an ImGui window (ImGui::Image of texture()), a video frame or a PNG.
///
/// UI thread only; needs the GL context current. The view reads what it draws from plain data
/// the caller copies out of the servo's wait-free slots (haptics/live_run.h): it never touches the
/// servo loop.
///
/// What it draws, and in which colours (view3d.cpp, section "Colours", holds the numbers):
///  - Scene objects, lit by a headlight and a key light (above left of the camera), Blinn-Phong,
///    smooth per-vertex normals (the mesh's angle-weighted normals; a corner sharper than 60
///    degrees keeps its face normal). Colour by object name: "gingiva", "gum", "soft" -> gingiva
///    pink; "vessel", "lumen", "artery", "vein" -> vessel red, translucent; "crown", "tooth",
///    "enamel", "molar", "dentin" -> enamel ivory; otherwise by material: contact stiffness below
///    1000 N/m soft tissue (pink), else enamel ivory. A canal or navigation scenario draws every
///    object translucent (the instrument works inside it); translucent anatomy never hides the
///    instrument (it is drawn before the rod, without depth writes).
///  - Zones (SetScenario): a surface zone tints its object's triangles whose loaded-triangle region
///    label is the zone's region (every triangle when the zone names none) and whose centroid lies
///    in the zone's clip box (as the scorer clips contact points): target green, forbidden red.
///    Sphere, box and tube zones are translucent solids of the same colours; the exercise path
///    (canal, vessel) is a thin translucent blue tube.
///  - The rod: a tube through RodShapeFrame::node_position_m with the instrument's section radius
///    at each node's arc length (a tapered file is thinner at the tip), steel blue, a rounded tip.
///    The stylus handle: a grey cylinder of kHandleRadiusM x kHandleLengthM from the clamp
///    backwards (against the rod's rest direction at the clamp). Contacts: yellow spheres; force
///    arrows: per contact along its triangle's face normal (orange, |F| force_arrow_m_per_n long),
///    the handle force at the clamp (magenta). The virtual stylus's target: the rest rod and
///    handle as a translucent ghost.
#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "pliant/core/status.h"
#include "pliant/haptics/live_run.h"
#include "pliant/haptics/scene.h"
#include "pliant/haptics/servo_client.h"

namespace pliant::curriculum {
struct LoadedScenario;
struct ScenarioSpec;
}

namespace pliant::app::gui {

/// Orbit camera about a target point. Angles in radians, distances in metres. The world's up is
/// `world_up` (+y: the OpenHaptics device frame the scenes use, y up, z toward the user). Yaw 0
/// looks from the axis after the up axis (+z for +y up, +x for +z up) toward the target; positive
/// yaw turns the eye toward up x that axis (+x for +y up).
struct Camera {
  Eigen::Vector3d target_m = Eigen::Vector3d::Zero();  ///< orbit centre (world, m).
  double distance_m = 0.06;                           ///< eye to target (m), > 0.
  double yaw_rad = 0.6;                               ///< about world_up.
  double pitch_rad = 0.4;                             ///< above the plane normal to world_up, in (-pi/2, pi/2).
  double fov_y_rad = 0.7;                             ///< vertical field of view.
  Eigen::Vector3d world_up = Eigen::Vector3d::UnitY();  ///< unit, world.
  Eigen::Vector3d Eye() const;                        ///< eye position (world, m).
  /// View (world -> eye) and projection (eye -> clip) for an aspect ratio width / height.
  Eigen::Matrix4f ViewMatrix() const;
  Eigen::Matrix4f ProjectionMatrix(double aspect) const;
  /// Camera axes in the world: right, up and forward (towards the target).
  Eigen::Vector3d Right() const;
  Eigen::Vector3d Up() const;
  Eigen::Vector3d Forward() const;
};

/// What one frame shows besides the static scene (all optional; copied by the caller).
struct ViewFrame {
  bool has_rod = false;
  haptics::RodShapeFrame rod;                 ///< deformed rod (world) and handle pose (the clamp).
  bool has_stylus = false;
  /// world <- stylus; without has_rod drawn as the handle and the rest rod at stylus x mount
  /// (the scene's InstrumentSpec::mount), e.g. before a run starts.
  core::Pose stylus;
  int contacts = 0;                           ///< valid entries of contact (<= kMaxSampleContacts).
  std::array<haptics::SampleContact, haptics::kMaxSampleContacts> contact{};
  Eigen::Vector3d handle_force_n = Eigen::Vector3d::Zero();  ///< drawn as an arrow at the handle.
  bool has_target = false;                    ///< the virtual stylus's target, drawn as a ghost.
  core::Pose target;
  double force_arrow_m_per_n = 0.01;          ///< arrow length per newton (m/N).
};

/// Handle (stylus body) drawn from the clamp backwards: radius and length (m).
inline constexpr double kHandleRadiusM = 0.005;
inline constexpr double kHandleLengthM = 0.08;

/// A surface point under the mouse (View3D::Pick).
struct SurfaceHit {
  int object = -1;                      ///< scene object index.
  int triangle = -1;                    ///< triangle of that object's baked mesh.
  Eigen::Vector3d point_m = Eigen::Vector3d::Zero();   ///< world (m).
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();   ///< unit, world.
  double distance_m = 0.0;              ///< from the eye.
};

class View3D {
 public:
  View3D();
  ~View3D();
  View3D(const View3D&) = delete;
  View3D& operator=(const View3D&) = delete;

  /// Compiles the shaders; needs a current 3.3 core context. Errors carry the GL info log.
  core::Status Init();

  /// Shows `scene` (uploads its meshes; the rod radius per node from its instrument). The scene
  /// must outlive the view or the next SetScene. Resets the camera to frame the scene. Call it
  /// once per scene change, not per frame (it uploads every triangle).
  void SetScene(const haptics::LoadedScene& scene);
  /// Shows a scenario's scene with its zones: surface regions tinted per triangle (target green,
  /// forbidden red), spheres, boxes and tubes drawn translucent. The scenario must outlive the view
  /// or the next SetScene / SetScenario.
  void SetScenario(const curriculum::LoadedScenario& scenario);
  /// Redraws the zones of the scenario shown with the zones of `spec` (the editor's current
  /// ones, before they are validated into a new loaded scenario): the same scene, regions and
  /// camera. No-op without a scenario.
  void ShowZonesOf(const curriculum::ScenarioSpec& spec);
  /// What the last SetScenario / ShowZonesOf drew for zones: triangles tinted as surface zones
  /// and vertices of the translucent solids (spheres, boxes, tubes, path, sites).
  struct ZoneStats {
    int tinted_triangles = 0;
    int solid_vertices = 0;
  };
  ZoneStats zone_stats() const;
  /// Removes the scene (an empty view).
  void Clear();

  /// Highlights `triangles` (loaded-mesh indices) of scene object `object` in yellow (editor picks);
  /// an empty list (or an object out of range) clears the highlight. Indices out of range are ignored.
  void SetHighlight(int object, const std::vector<int>& triangles);

  /// Renders a frame of `width` x `height` pixels into the offscreen target.
  void Render(const ViewFrame& frame, int width, int height);
  /// The colour texture of the last Render (an OpenGL texture name, for ImGui::Image; flip v).
  unsigned texture() const;
  int width() const;
  int height() const;
  /// The last Render's pixels, top row first, 8-bit BGR (OpenCV's order).
  cv::Mat ReadPixels() const;

  /// Draws the last Render into the current ImGui window at the cursor, `size` pixels, and handles
  /// the camera's mouse input when hovered: right drag orbits, middle drag (or Ctrl + right drag)
  /// pans, Ctrl + wheel zooms. Returns true when the image is hovered.
  bool DrawImGui(float width_px, float height_px);
  /// Screen rectangle (ImGui pixels) of the image drawn by the last DrawImGui: x, y, w, h.
  std::array<float, 4> image_rect() const;

  /// World point to pixel of the last Render (x right, y down, origin top left); nullopt behind
  /// the eye.
  std::optional<Eigen::Vector2d> Project(const Eigen::Vector3d& world_m) const;
  /// The surface under pixel (x, y) of the last Render (same pixel convention), nearest first.
  std::optional<SurfaceHit> Pick(double x_px, double y_px) const;

  /// Radius (m) the rod is drawn with at rest arc length `arc_length_m` from the clamp: the
  /// scene instrument's section radius there (linear between the compiled rod's nodes, as
  /// core::MakeRodCapsules); 0.5 mm without a scene or when its rod does not compile.
  double RodRadiusM(double arc_length_m) const;

  /// Multisampling of the offscreen target (samples per pixel, 0 or 1: none); default 4, but
  /// Init() turns it off on a software rasteriser (llvmpipe, softpipe), where 4x costs more than
  /// the frame budget. Falls back to none when the driver refuses. Takes effect at the next Render.
  void SetSamples(int samples);

  Camera& camera();
  const Camera& camera() const;
  /// Frames the scene's bounding box.
  void ResetCamera();
  /// Frames the scene's bounding box together with `points_m` (world, m): at the start of an
  /// attempt, the instrument (handle and rest tip) and the anatomy are both in view.
  void FrameSceneAnd(const std::vector<Eigen::Vector3d>& points_m);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pliant::app::gui
