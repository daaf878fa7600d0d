// The UI script: parsing with file:line errors, and the runner stepping through the app's hooks
// (screen switches, actions, languages, waits on Busy() and on facts, frames) without a window.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include "gui/app_context.h"
#include "gui/ui_script.h"

namespace pliant::app::gui {
namespace {

std::string ErrorOf(const std::string& text) {
  UiScript s;
  const core::Status st = ParseUiScriptText(text, "t.json", &s);
  return st.ok() ? "" : st.message();
}

TEST(UiScript, NestingDeeperThan64LevelsIsRefusedWithItsLine) {
  const std::string deep = std::string(100000, '[') + std::string(100000, ']');
  EXPECT_EQ(ErrorOf("{\"schema\": 1,\n \"steps\": " + deep + "}"),
            "t.json:2: not valid JSON: the script nests arrays and objects more than 64 levels deep");
}

TEST(UiScript, ParsesEveryStepKind) {
  UiScript s;
  const core::Status st = ParseUiScriptText(R"({"schema": 1, "steps": [
    {"screen": "review"},
    {"action": "open", "args": {"session": "latest"}},
    {"wait": "idle", "timeout_s": 5},
    {"wait": "fact", "key": "force_n", "above": 0.2, "below": 2},
    {"frames": 4},
    {"language": "zh_CN"},
    {"capture": "review-1", "comment": "the replay"},
    {"capture": "early", "frames": 1}
  ]})", "t.json", &s);
  ASSERT_TRUE(st.ok()) << st.message();
  ASSERT_EQ(s.steps.size(), 8u);
  EXPECT_EQ(s.steps[6].count, 0);  // --frames
  EXPECT_EQ(s.steps[7].count, 1);
  EXPECT_EQ(s.steps[0].kind, UiStep::Kind::kScreen);
  EXPECT_EQ(s.steps[0].name, "review");
  EXPECT_EQ(s.steps[0].line, 2);
  EXPECT_EQ(s.steps[1].kind, UiStep::Kind::kAction);
  EXPECT_EQ(s.steps[1].args["session"], "latest");
  EXPECT_EQ(s.steps[2].kind, UiStep::Kind::kWait);
  EXPECT_DOUBLE_EQ(s.steps[2].timeout_s, 5.0);
  EXPECT_EQ(s.steps[3].name, "fact");
  EXPECT_DOUBLE_EQ(s.steps[3].args["above"].get<double>(), 0.2);
  EXPECT_EQ(s.steps[4].count, 4);
  EXPECT_EQ(s.steps[5].name, "zh_CN");
  EXPECT_EQ(s.steps[6].kind, UiStep::Kind::kCapture);
  EXPECT_EQ(s.steps[6].line, 8);
}

TEST(UiScript, ErrorsNameTheFileTheLineAndTheRule) {
  EXPECT_EQ(ErrorOf("{\"schema\": 1,\n \"steps\": [\n {\"screen\": \"nowhere\"}]}"),
            "t.json:3: steps[0].screen must be one of \"trainee\", \"instructor\", \"review\" (got \"nowhere\")");
  EXPECT_EQ(ErrorOf("{\"schema\": 1, \"steps\": [\n{\"frames\": 3},\n{\"frames\": 0}]}"),
            "t.json:3: steps[1].frames must be an integer in [1, 100000] (got 0)");
  EXPECT_EQ(ErrorOf("{\"schema\": 1, \"steps\": [\n{\"capture\": \"a/b\"}]}"),
            "t.json:2: steps[0].capture must be 1-64 letters, digits, '_' or '-' (a file name) (got \"a/b\")");
  EXPECT_EQ(ErrorOf("{\"schema\": 1, \"steps\": [\n{\"language\": \"xx\"}]}"),
            "t.json:2: steps[0].language must be one of \"en\", \"de\", \"es\", \"fr\", \"zh_CN\" (got \"xx\")");
  EXPECT_EQ(ErrorOf("{\"schema\": 1, \"steps\": [\n{\"frames\": 1,\n \"speed\": 2}]}"),
            "t.json:3: unknown key steps[0].speed (expected one of: \"frames\", \"comment\")");
  EXPECT_EQ(ErrorOf("{\"schema\": 1, \"steps\": [\n{\"screen\": \"review\", \"capture\": \"x\"}]}").rfind("t.json:2: steps[0] has more than one", 0), 0u);
  EXPECT_EQ(ErrorOf("{\"schema\": 1, \"steps\": [\n{\"capture\": \"x\",\n \"frames\": 0}]}"),
            "t.json:3: steps[0].frames must be an integer in [1, 100000] (got 0)");
  EXPECT_EQ(ErrorOf("{\"schema\": 1, \"steps\": [\n{}]}").rfind("t.json:2: steps[0] needs one of", 0), 0u);
  EXPECT_EQ(ErrorOf("{\"schema\": 1, \"steps\": [\n{\"wait\": \"fact\", \"key\": \"force_n\"}]}"),
            "t.json:2: steps[0] \"wait\": \"fact\" needs \"above\" or \"below\"");
  EXPECT_EQ(ErrorOf("{\"schema\": 1, \"steps\": [\n{\"wait\": \"idle\",\n \"timeout_s\": -1}]}"),
            "t.json:3: steps[0].timeout_s must be a finite number in (0, 3600] (got -1)");
  EXPECT_EQ(ErrorOf("{\"schema\": 1, \"steps\": [\n{\"action\": \"start\", \"args\": [1]}]}"),
            "t.json:2: steps[0].args must be an object (got [1])");
  EXPECT_EQ(ErrorOf("{\"schema\": 2, \"steps\": [{\"frames\": 1}]}"), "t.json:1: schema must be 1 (got 2)");
  EXPECT_EQ(ErrorOf("{\"schema\": 1}"), "t.json:1: steps is required");
  EXPECT_EQ(ErrorOf("{\"schema\": 1, \"steps\": []}"), "t.json:1: steps must hold at least one step");
  EXPECT_EQ(ErrorOf("{\"schema\": 1,\n \"schema\": 1, \"steps\": [{\"frames\": 1}]}"), "t.json:2: duplicate key schema");
  const std::string syntax = ErrorOf("{\"schema\": 1,\n \"steps\": [\n {\"frames\": 1},,\n]}");
  EXPECT_EQ(syntax.rfind("t.json:3: not valid JSON: ", 0), 0u) << syntax;
  UiScript s;
  const core::Status missing = ParseUiScriptFile("/nonexistent/x.json", &s);
  EXPECT_EQ(missing.message(), "/nonexistent/x.json: cannot read the UI script (no such file)");
}

TEST(UiScript, EveryTestScriptParses) {
  int n = 0;
  for (const auto& e : std::filesystem::directory_iterator(std::string(PLIANT_GUI_TEST_DIR) + "/scripts")) {
    if (e.path().extension() != ".json") continue;
    UiScript s;
    const core::Status st = ParseUiScriptFile(e.path().string(), &s);
    EXPECT_TRUE(st.ok()) << st.message();
    ++n;
  }
  EXPECT_GE(n, 2);
}

TEST(UiScript, DefaultScriptVisitsAndCapturesEveryScreen) {
  const UiScript s = DefaultUiScript();
  std::vector<std::string> captured, screens;
  for (const UiStep& st : s.steps) {
    if (st.kind == UiStep::Kind::kScreen) screens.push_back(st.name);
    if (st.kind == UiStep::Kind::kCapture) captured.push_back(st.name);
  }
  EXPECT_EQ(screens, (std::vector<std::string>{"trainee", "instructor", "review"}));
  EXPECT_EQ(captured, screens);
}

// The app's side of the runner, recording what it was asked.
struct FakeApp {
  std::vector<std::string> log;
  int busy_frames = 0;
  UiScriptRunner::Hooks Hooks() {
    UiScriptRunner::Hooks h;
    h.set_screen = [this](const std::string& id) {
      log.push_back("screen " + id);
      return core::Status::Ok();
    };
    h.act = [this](const std::string& a, const nlohmann::json& args) {
      log.push_back("act " + a + " " + args.dump());
      if (a == "start") busy_frames = 3;
      return a == "explode" ? core::Status::Error("trainee screen: unknown action \"explode\"") : core::Status::Ok();
    };
    h.busy = [this] { return busy_frames > 0; };
    h.set_language = [this](const std::string& c) {
      log.push_back("language " + c);
      return core::Status::Ok();
    };
    return h;
  }
};

// Frames until the runner ends (at most `limit`), with `facts(frame)` as each frame's annotations.
int RunFrames(UiScriptRunner* r, FakeApp* app, int limit,
              const std::function<nlohmann::json(int)>& facts = [](int) { return nlohmann::json::object(); }) {
  AppContext ctx;
  const UiScriptRunner::Hooks hooks = app->Hooks();
  int frame = 0;
  for (; frame < limit; ++frame) {
    const bool running = r->BeginFrame(ctx, hooks);
    app->log.push_back("frame " + std::to_string(frame));
    r->EndFrame(ctx, facts(frame), 0, 0);
    if (app->busy_frames > 0) --app->busy_frames;
    if (!running || r->done() || r->failed()) break;
  }
  return frame;
}

TEST(UiScriptRunner, StepsThroughTheHooksInOrderAndWaitsWhileBusy) {
  UiScript s;
  ASSERT_TRUE(ParseUiScriptText(R"({"schema": 1, "steps": [
    {"screen": "trainee"}, {"action": "start", "args": {"speed": 2}}, {"wait": "idle"},
    {"language": "de"}, {"frames": 2}, {"action": "finish"}]})", "t.json", &s).ok());
  UiScriptRunner r(s, "/nonexistent", 3);
  FakeApp app;
  RunFrames(&r, &app, 100);
  EXPECT_TRUE(r.done());
  EXPECT_FALSE(r.failed());
  EXPECT_EQ(r.exit_code(), 0);
  const std::vector<std::string> want = {"screen trainee", "act start {\"speed\":2}", "frame 0", "frame 1",
                                         "frame 2", "language de", "frame 3", "frame 4", "act finish {}", "frame 5"};
  EXPECT_EQ(app.log, want);
}

TEST(UiScriptRunner, WaitsForAFactToPassItsBound) {
  UiScript s;
  ASSERT_TRUE(ParseUiScriptText(R"({"schema": 1, "steps": [
    {"wait": "fact", "key": "force_n", "above": 0.2}, {"action": "mark"},
    {"wait": "fact", "key": "screen_facts/phase_done", "above": 0.5}, {"action": "end"}]})", "t.json", &s).ok());
  UiScriptRunner r(s, "/nonexistent", 1);
  FakeApp app;
  RunFrames(&r, &app, 100, [](int frame) {
    return nlohmann::json{{"screen_facts", {{"force_n", frame * 0.1}, {"phase_done", frame >= 7}}}};
  });
  EXPECT_TRUE(r.done());
  // force_n = 0.3 > 0.2 first at frame 3; phase_done first at frame 7.
  const auto at = [&](const std::string& what) {
    return std::find(app.log.begin(), app.log.end(), what) - app.log.begin();
  };
  EXPECT_EQ(at("act mark {}"), at("frame 3") + 1);
  EXPECT_EQ(at("act end {}"), at("frame 7") + 1);
}

TEST(UiScriptRunner, AFailedActionEndsTheScriptWithCode3NamingTheStep) {
  UiScript s;
  ASSERT_TRUE(ParseUiScriptText("{\"schema\": 1, \"steps\": [\n{\"frames\": 1},\n{\"action\": \"explode\"},\n"
                                "{\"action\": \"never\"}]}", "t.json", &s).ok());
  UiScriptRunner r(s, "/nonexistent", 1);
  FakeApp app;
  RunFrames(&r, &app, 100);
  EXPECT_TRUE(r.failed());
  EXPECT_FALSE(r.done());
  EXPECT_EQ(r.exit_code(), 3);
  EXPECT_EQ(r.error(), "t.json:3: step 2 (action \"explode\"): trainee screen: unknown action \"explode\"");
  EXPECT_EQ(std::count(app.log.begin(), app.log.end(), "act never {}"), 0);
}

TEST(UiScriptRunner, AWaitTimesOutWithCode3) {
  UiScript s;
  ASSERT_TRUE(ParseUiScriptText(R"({"schema": 1, "steps": [
    {"wait": "fact", "key": "force_n", "above": 1, "timeout_s": 0.05}]})", "t.json", &s).ok());
  UiScriptRunner r(s, "/nonexistent", 1);
  FakeApp app;
  AppContext ctx;
  const auto hooks = app.Hooks();
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (!r.failed() && std::chrono::steady_clock::now() < until) {
    r.BeginFrame(ctx, hooks);
    r.EndFrame(ctx, nlohmann::json{{"screen_facts", {{"force_n", 0.5}}}}, 0, 0);
  }
  ASSERT_TRUE(r.failed());
  EXPECT_EQ(r.exit_code(), 3);
  EXPECT_NE(r.error().find("t.json:2: step 1 (wait \"fact\"): timed out after 0 s waiting for"), std::string::npos)
      << r.error();
}

}  // namespace
}  // namespace pliant::app::gui
