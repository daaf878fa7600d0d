// Placeholder: the UI script (replaced by its implementation).
#include "ui_script.h"

namespace pliant::app::gui {
struct UiScriptRunner::Impl {
  std::string error;
  std::vector<std::string> captures;
};
core::Status ParseUiScriptFile(const std::string& path, UiScript*) {
  return core::Status::Error(path + ": UI scripts are not implemented yet");
}
core::Status ParseUiScriptText(const std::string&, const std::string& source, UiScript*) {
  return core::Status::Error(source + ": UI scripts are not implemented yet");
}
UiScript DefaultUiScript() { return UiScript(); }
UiScriptRunner::UiScriptRunner(UiScript, std::string, int) : impl_(std::make_shared<Impl>()) {}
bool UiScriptRunner::BeginFrame(AppContext&, const Hooks&) { return false; }
void UiScriptRunner::EndFrame(AppContext&, const nlohmann::json&, int, int) {}
bool UiScriptRunner::done() const { return true; }
bool UiScriptRunner::failed() const { return false; }
const std::string& UiScriptRunner::error() const { return impl_->error; }
int UiScriptRunner::exit_code() const { return 0; }
const std::vector<std::string>& UiScriptRunner::captures() const { return impl_->captures; }
}  // namespace pliant::app::gui
