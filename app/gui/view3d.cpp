// Placeholder: the 3D view (replaced by its implementation).
#include "view3d.h"

#include <imgui.h>

namespace pliant::app::gui {
struct View3D::Impl {
  Camera camera;
};
Eigen::Vector3d Camera::Eye() const { return target_m; }
Eigen::Matrix4f Camera::ViewMatrix() const { return Eigen::Matrix4f::Identity(); }
Eigen::Matrix4f Camera::ProjectionMatrix(double) const { return Eigen::Matrix4f::Identity(); }
Eigen::Vector3d Camera::Right() const { return Eigen::Vector3d::UnitX(); }
Eigen::Vector3d Camera::Up() const { return Eigen::Vector3d::UnitZ(); }
Eigen::Vector3d Camera::Forward() const { return Eigen::Vector3d::UnitY(); }
View3D::View3D() : impl_(std::make_unique<Impl>()) {}
View3D::~View3D() = default;
core::Status View3D::Init() { return core::Status::Ok(); }
void View3D::SetScene(const haptics::LoadedScene&) {}
void View3D::SetScenario(const curriculum::LoadedScenario&) {}
void View3D::Clear() {}
void View3D::SetHighlight(int, const std::vector<int>&) {}
void View3D::Render(const ViewFrame&, int, int) {}
unsigned View3D::texture() const { return 0; }
int View3D::width() const { return 0; }
int View3D::height() const { return 0; }
cv::Mat View3D::ReadPixels() const { return cv::Mat(); }
bool View3D::DrawImGui(float w, float h) {
  ImGui::Dummy(ImVec2(w, h));
  return false;
}
std::array<float, 4> View3D::image_rect() const { return {0, 0, 0, 0}; }
std::optional<Eigen::Vector2d> View3D::Project(const Eigen::Vector3d&) const { return std::nullopt; }
std::optional<SurfaceHit> View3D::Pick(double, double) const { return std::nullopt; }
Camera& View3D::camera() { return impl_->camera; }
const Camera& View3D::camera() const { return impl_->camera; }
void View3D::ResetCamera() {}
}  // namespace pliant::app::gui
