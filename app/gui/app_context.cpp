#include "app_context.h"

#include <algorithm>
#include <filesystem>
#include <system_error>

#include "../app_paths.h"
#include "fonts.h"
#include "i18n.h"

namespace pliant::app::gui {
namespace fs = std::filesystem;

namespace {

void ScanFolder(const fs::path& dir, bool shipped, AppContext& ctx) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return;
  std::vector<fs::path> files;
  for (const fs::directory_entry& e : fs::directory_iterator(dir, ec)) {
    if (e.path().extension() == ".json") files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  for (const fs::path& p : files) {
    ScenarioEntry entry;
    entry.name = p.stem().string();
    entry.path = fs::absolute(p).string();
    entry.shipped = shipped;
    if (core::Status s = curriculum::ParseScenarioFile(entry.path, &entry.spec); !s.ok()) {
      ctx.scenario_load_errors += s.message() + "\n";
      continue;
    }
    // A user's scenario may not shadow a shipped one of the same name.
    if (!shipped && ctx.FindScenario(entry.name) != nullptr) {
      ctx.scenario_load_errors += entry.path + ": a shipped scenario is already named \"" + entry.name + "\"\n";
      continue;
    }
    // Every text of the entry that a screen may show, in every language it has.
    RequestGlyphs(entry.spec.title);
    for (const auto& [lang, text] : entry.spec.titles) RequestGlyphs(text);
    RequestGlyphs(entry.spec.description);
    for (const auto& [lang, text] : entry.spec.instructions) RequestGlyphs(text);
    RequestGlyphs(entry.spec.scene.instrument.description);
    ctx.scenarios.push_back(std::move(entry));
  }
}

}  // namespace

core::Status AppContext::SignIn(const std::string& login, const std::string& password) {
  if (classroom_url.empty())
    return core::Status::Error("sign in: no classroom server is configured (pliant gui --server URL, or the classroom config)");
  if (login.empty()) return core::Status::Error("sign in: the login is empty");
  curriculum::ServerAddress a;
  a.url = classroom_url;
  a.user = login;
  a.password = password;
  a.connect_timeout_s = 3;
  std::unique_ptr<curriculum::ClassroomServer> server;
  if (core::Status s = ConnectToServer(a, &server); !s.ok()) return s;
  curriculum::ServerStatus st;
  if (core::Status s = server->Status(&st); !s.ok()) return s;
  if (st.schema_version == 0)
    return core::Status::Error(server->describe() + ": not a Pliant classroom server (pliant server init)");
  classroom = std::move(server);
  classroom_account = a;
  classroom_kind = st.kind;
  return core::Status::Ok();
}

void AppContext::SignOut() {
  classroom.reset();
  classroom_account = curriculum::ServerAddress();
  classroom_kind.clear();
}

void AppContext::Say(const char* msgid, const std::string& suffix) {
  status = suffix;
  status_is_error = false;
  status_msgid = msgid;
  RequestGlyphs(suffix);
}

std::string AppContext::StatusText() const {
  if (status_msgid == nullptr) return status;
  return std::string(Translate(status_msgid)) + (status.empty() ? "" : " " + status);
}

void AppContext::Error(const std::string& message) {
  status_msgid = nullptr;
  status = message;
  status_is_error = true;
  RequestGlyphs(message);
}

void AppContext::Info(const std::string& message) {
  status_msgid = nullptr;
  status = message;
  status_is_error = false;
  RequestGlyphs(message);
}

std::string ScenarioUserDir(const AppContext& ctx) {
  return (fs::path(ctx.db_path).parent_path() / "scenarios").string();
}

void ReloadScenarios(AppContext& ctx) {
  ctx.scenarios.clear();
  ctx.scenario_load_errors.clear();
  ScanFolder(AssetDir() / "scenarios", true, ctx);
  ScanFolder(ScenarioUserDir(ctx), false, ctx);
  RequestGlyphs(ctx.scenario_load_errors);
}

}  // namespace pliant::app::gui
