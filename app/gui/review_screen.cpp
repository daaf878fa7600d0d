// Placeholder: the review screen (replaced by its implementation).
#include "app_context.h"
#include "i18n.h"
#include "screen.h"

#include <imgui.h>

namespace pliant::app::gui {
namespace {
class ReviewScreen final : public Screen {
 public:
  const char* id() const override { return "review"; }
  const char* title() const override { return _("Review"); }
  void Draw(AppContext&) override {
    ImGui::Begin("Review");
    ImGui::TextUnformatted("review");
    ImGui::End();
  }
  core::Status Act(AppContext&, const std::string& action, const nlohmann::json&) override {
    return core::Status::Error("review screen: unknown action \"" + action + "\"");
  }
};
}  // namespace
std::unique_ptr<Screen> MakeReviewScreen() { return std::make_unique<ReviewScreen>(); }
}  // namespace pliant::app::gui
