// Placeholder: the trainee screen (replaced by its implementation).
#include "app_context.h"
#include "i18n.h"
#include "screen.h"

#include <imgui.h>

namespace pliant::app::gui {
namespace {
class TraineeScreen final : public Screen {
 public:
  const char* id() const override { return "trainee"; }
  const char* title() const override { return _("Trainee"); }
  void Draw(AppContext&) override {
    ImGui::Begin("Trainee");
    ImGui::TextUnformatted("trainee");
    ImGui::End();
  }
  core::Status Act(AppContext&, const std::string& action, const nlohmann::json&) override {
    return core::Status::Error("trainee screen: unknown action \"" + action + "\"");
  }
};
}  // namespace
std::unique_ptr<Screen> MakeTraineeScreen() { return std::make_unique<TraineeScreen>(); }
}  // namespace pliant::app::gui
