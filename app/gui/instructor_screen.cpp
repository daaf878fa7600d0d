// Placeholder: the instructor screen (replaced by its implementation).
#include "app_context.h"
#include "i18n.h"
#include "screen.h"

#include <imgui.h>

namespace pliant::app::gui {
namespace {
class InstructorScreen final : public Screen {
 public:
  const char* id() const override { return "instructor"; }
  const char* title() const override { return _("Instructor"); }
  void Draw(AppContext&) override {
    ImGui::Begin("Instructor");
    ImGui::TextUnformatted("instructor");
    ImGui::End();
  }
  core::Status Act(AppContext&, const std::string& action, const nlohmann::json&) override {
    return core::Status::Error("instructor screen: unknown action \"" + action + "\"");
  }
};
}  // namespace
std::unique_ptr<Screen> MakeInstructorScreen() { return std::make_unique<InstructorScreen>(); }
}  // namespace pliant::app::gui
