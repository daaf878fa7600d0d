// The trainee screen (trainee_screen.h): pick, instructions, running, result.
#include "trainee_screen.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <future>
#include <string>
#include <vector>

#include <imgui.h>
#include <nlohmann/json.hpp>

#include "app_context.h"
#include "fonts.h"
#include "i18n.h"
#include "labels.h"
#include "live_session.h"
#include "pliant/curriculum/scoring.h"
#include "screen.h"
#include "view3d.h"
#include "virtual_stylus.h"

namespace pliant::app::gui {
namespace {

using core::Status;

enum class Phase { kPick, kInstructions, kRunning, kResult };

const char* PhaseName(Phase p) {
  switch (p) {
    case Phase::kPick: return "pick";
    case Phase::kInstructions: return "instructions";
    case Phase::kRunning: return "running";
    case Phase::kResult: return "result";
  }
  return "pick";
}

const char* TypeLabel(curriculum::ExerciseType t) {
  switch (t) {
    case curriculum::ExerciseType::kExploration: return _("Exploration");
    case curriculum::ExerciseType::kProbing: return _("Probing");
    case curriculum::ExerciseType::kCanal: return _("Canal");
    case curriculum::ExerciseType::kNavigation: return _("Navigation");
  }
  return "";
}

const char* EventLabel(curriculum::EventKind k) {
  switch (k) {
    case curriculum::EventKind::kTargetReached: return _("Target reached");
    case curriculum::EventKind::kSiteProbed: return _("Site probed");
    case curriculum::EventKind::kWorkingLength: return _("Working length reached");
    case curriculum::EventKind::kForceViolation: return _("Force over the limit");
    case curriculum::EventKind::kApicalViolation: return _("Apical force over the limit");
    case curriculum::EventKind::kForbiddenContact: return _("Forbidden contact");
    case curriculum::EventKind::kDeviation: return _("Left the path");
    case curriculum::EventKind::kSafetyEvent: return _("Safety event");
    case curriculum::EventKind::kTimeLimit: return _("Time limit");
  }
  return "";
}

// The language of the instructions shown: the UI's when the scenario has it, else English.
const std::string& InstructionsLanguage(const curriculum::ScenarioSpec& spec, const std::string& ui) {
  static const std::string kEnglish = "en";
  return spec.instructions.count(ui) != 0 ? ui : kEnglish;
}

// An event's value with its unit ("" for events that carry none), in the UI's number format.
std::string EventValueText(const curriculum::ScoreEvent& e) {
  std::string out;
  switch (e.kind) {
    case curriculum::EventKind::kForceViolation:
    case curriculum::EventKind::kApicalViolation:
      out = LocalNumber(e.value, 2) + " N";
      break;
    case curriculum::EventKind::kSiteProbed:
    case curriculum::EventKind::kWorkingLength:
    case curriculum::EventKind::kDeviation:
      out = LocalNumber(e.value * 1e3, 2) + " mm";
      break;
    default:
      break;
  }
  if (e.duration_s > 0.0) out += (out.empty() ? "" : ", ") + LocalNumber(e.duration_s, 2) + " s";
  return out;
}

// Whether the trainee's event list shows `e` (not the program's own start-up ramp and the like).
bool EventShown(const curriculum::ScoreEvent& e) {
  return e.kind != curriculum::EventKind::kSafetyEvent || SafetyEventIsShown(e.detail);
}

// Arguments of an action: typed reads whose errors name the action, the argument and the rule.
struct Args {
  const std::string& action;
  const nlohmann::json& j;
  Status Object() const {
    if (!j.is_null() && !j.is_object()) return Status::Error(action + ": \"args\" must be an object");
    return Status::Ok();
  }
  bool Has(const char* key) const { return j.is_object() && j.contains(key); }
  Status Only(std::initializer_list<const char*> keys) const {
    if (!j.is_object()) return Status::Ok();
    for (auto it = j.begin(); it != j.end(); ++it) {
      bool known = false;
      for (const char* k : keys) known = known || it.key() == k;
      if (!known) return Status::Error(action + ": unknown argument \"" + it.key() + "\"");
    }
    return Status::Ok();
  }
  Status String(const char* key, bool required, std::string* out) const {
    if (!Has(key)) return required ? Status::Error(action + ": \"" + key + "\" is required (a string)") : Status::Ok();
    if (!j.at(key).is_string()) return Status::Error(action + ": \"" + key + "\" must be a string");
    *out = j.at(key).get<std::string>();
    return Status::Ok();
  }
  Status Numbers(const char* key, std::size_t n, std::vector<double>* out) const {
    const nlohmann::json& a = j.at(key);
    if (!a.is_array() || a.size() != n)
      return Status::Error(action + ": \"" + key + "\" must be an array of " + std::to_string(n) + " numbers");
    out->clear();
    for (const nlohmann::json& v : a) {
      if (!v.is_number() || !std::isfinite(v.get<double>()))
        return Status::Error(action + ": \"" + key + "\" must hold " + std::to_string(n) + " finite numbers");
      out->push_back(v.get<double>());
    }
    return Status::Ok();
  }
};

nlohmann::json Rect(const std::array<float, 4>& r) { return {r[0], r[1], r[2], r[3]}; }

class TraineeScreen final : public Screen {
 public:
  const char* id() const override { return "trainee"; }
  const char* title() const override { return _("Trainee"); }
  void Enter(AppContext& ctx) override { RefreshTrainees(ctx); }
  void Draw(AppContext& ctx) override;
  Status Act(AppContext& ctx, const std::string& action, const nlohmann::json& args) override;
  bool Busy(const AppContext&) const override { return loading_ || session_ != nullptr; }
  void Annotate(const AppContext& ctx, nlohmann::json* out) const override;

 private:
  // Actions (the buttons call the same).
  Status SelectTrainee(AppContext& ctx, const std::string& name, const std::string& cohort);
  Status SignIn(AppContext& ctx, const std::string& login, const std::string& password);
  Status SelectScenario(AppContext& ctx, const std::string& name);
  Status StartRun(AppContext& ctx, const std::string& script, double speed);
  // Completes a finished load or run (every frame and before every action).
  void Poll(AppContext& ctx, bool wait_for_load);
  void RefreshTrainees(AppContext& ctx);

  void DrawPick(AppContext& ctx);
  void DrawInstructions(AppContext& ctx);
  void DrawRunning(AppContext& ctx);
  void DrawResult(AppContext& ctx);
  void DrawView(AppContext& ctx, float w, float h, bool live);
  void DrawGauge(float width, float height);
  void DrawCurve(float width, float height);
  const curriculum::ScenarioSpec* Spec() const { return loaded_ ? &loaded_->spec : nullptr; }

  Phase phase_ = Phase::kPick;
  std::vector<curriculum::TraineeRow> trainees_;
  char new_name_[128] = "";
  char login_[64] = "";      // classroom sign-in
  char password_[128] = "";
  char new_cohort_[128] = "";
  std::string form_error_;

  // The exercise: loaded (meshes, zones) on a worker, then shown.
  std::string scenario_name_;
  std::unique_ptr<curriculum::LoadedScenario> loaded_;
  std::unique_ptr<curriculum::LoadedScenario> pending_;
  std::future<Status> load_;
  bool loading_ = false;
  std::string pending_name_;

  // The attempt.
  std::unique_ptr<LiveSession> session_;
  VirtualStylus stylus_;
  std::vector<ForcePoint> forces_;  // the last seconds of |F|
  haptics::RodShapeFrame shape_;    // what the view drew this frame
  haptics::ServoSample sample_;
  LiveProgress progress_;
  double tip_deflection_m_ = 0.0;
  bool interactive_ = false;
  haptics::DeviceKind device_ = haptics::DeviceKind::kSimulated;
  std::array<float, 4> gauge_rect_{};
  struct GaugeLabel {
    std::string text;
    float y = 0, h = 0;  // screen pixels
  };
  std::vector<GaugeLabel> gauge_labels_;  // drawn this frame
  double gauge_top_n_ = 0.0;              // the scale's top (N)
  std::vector<std::string> panel_lines_;  // the instructions panel's numbers as drawn
  bool empty_hint_shown_ = false;         // the pick screen's "no trainees yet"

  // The last result.
  bool has_result_ = false;
  curriculum::SessionRunResult result_;
  std::vector<curriculum::LearningPoint> curve_;
  std::array<float, 4> curve_rect_{};
  std::vector<std::array<float, 2>> curve_px_;
};

// ---------------------------------------------------------------------------------------------
// Actions

void TraineeScreen::RefreshTrainees(AppContext& ctx) {
  trainees_.clear();
  if (ctx.db) {
    if (Status s = ctx.db->ListTrainees(&trainees_); !s.ok()) ctx.Error(s.message());
  }
  for (const curriculum::TraineeRow& t : trainees_) RequestGlyphs(t.name + t.cohort);
}

Status TraineeScreen::SelectTrainee(AppContext& ctx, const std::string& name, const std::string& cohort) {
  if (phase_ == Phase::kRunning) return Status::Error("select_trainee: an attempt is running (finish it first)");
  if (!ctx.db) return Status::Error("select_trainee: no database is open");
  if (Status s = curriculum::ValidateTraineeName(name, cohort); !s.ok())
    return Status::Error("select_trainee: " + s.message());
  curriculum::TraineeRow row;
  if (Status s = ctx.db->FindOrAddTrainee(name, cohort, &row); !s.ok()) return Status::Error("select_trainee: " + s.message());
  ctx.trainee_id = row.id;
  ctx.trainee = row.name;
  ctx.cohort = row.cohort;
  RefreshTrainees(ctx);
  if (has_result_) {  // another trainee: the last result is not theirs
    has_result_ = false;
    if (phase_ == Phase::kResult) phase_ = Phase::kInstructions;
  }
  return Status::Ok();
}

Status TraineeScreen::SelectScenario(AppContext& ctx, const std::string& name) {
  if (phase_ == Phase::kRunning || session_) return Status::Error("select_scenario: an attempt is running (finish it first)");
  const ScenarioEntry* entry = ctx.FindScenario(name);
  if (entry == nullptr) {
    std::string names;
    for (const ScenarioEntry& e : ctx.scenarios) names += (names.empty() ? "" : ", ") + e.name;
    return Status::Error("select_scenario: \"name\" \"" + name + "\" is not a scenario of the catalogue (" + names + ")");
  }
  if (loading_) Poll(ctx, true);  // one load at a time
  if (loaded_ && scenario_name_ == name) {
    phase_ = Phase::kInstructions;
    return Status::Ok();
  }
  pending_ = std::make_unique<curriculum::LoadedScenario>();
  pending_name_ = name;
  curriculum::LoadedScenario* target = pending_.get();
  const curriculum::ScenarioSpec spec = entry->spec;
  load_ = std::async(std::launch::async, [spec, target]() { return curriculum::LoadScenario(spec, target); });
  loading_ = true;
  has_result_ = false;
  phase_ = Phase::kInstructions;
  return Status::Ok();
}

Status TraineeScreen::StartRun(AppContext& ctx, const std::string& script, double speed) {
  if (session_) return Status::Error("start: an attempt is already running");
  if (ctx.trainee_id == 0 || ctx.trainee.empty()) return Status::Error("start: no trainee chosen (select_trainee first)");
  if (loading_) Poll(ctx, true);
  if (!loaded_) return Status::Error("start: no exercise loaded (select_scenario first)");
  LiveSessionOptions o;
  o.db_path = ctx.db_path;
  o.trainee = ctx.trainee;
  o.cohort = ctx.cohort;
  o.pliant_version = ctx.pliant_version;
  o.script_path = script;
  o.speed = speed;
  std::unique_ptr<LiveSession> session;
  if (Status s = LiveSession::Start(*loaded_, o, &session); !s.ok()) return Status::Error("start: " + s.message());
  session_ = std::move(session);
  interactive_ = session_->interactive();
  device_ = session_->device();
  stylus_.Reset(session_->start_pose(), loaded_->spec.scene.device.limits);
  // The instrument and the anatomy in view from the first frame (issue 15, item 2): the scene's
  // box alone left the handle, centimetres above the tooth, outside the picture.
  if (ctx.view) ctx.view->FrameSceneAnd(session_->RestInstrumentPoints(session_->start_pose()));
  forces_.clear();
  shape_ = haptics::RodShapeFrame();
  sample_ = haptics::ServoSample();
  progress_ = session_->progress();
  tip_deflection_m_ = 0.0;
  has_result_ = false;
  phase_ = Phase::kRunning;
  ctx.Say(interactive_ ? N_("Attempt started: move the stylus with the mouse (left drag), Esc or Finish to end")
                       : N_("Scripted attempt started"));
  return Status::Ok();
}

void TraineeScreen::Poll(AppContext& ctx, bool wait_for_load) {
  // 1. A load that finished: show the exercise.
  if (loading_ && (wait_for_load || load_.wait_for(std::chrono::seconds(0)) == std::future_status::ready)) {
    const Status s = load_.get();
    loading_ = false;
    if (s.ok()) {
      loaded_ = std::move(pending_);
      scenario_name_ = pending_name_;
      if (ctx.view) ctx.view->SetScenario(*loaded_);
    } else {
      pending_.reset();
      ctx.Error(s.message());
      if (!loaded_) phase_ = Phase::kPick;
    }
  }
  // 2. A run that finished: its result, the learning curve.
  if (session_ && session_->finished()) {
    const Status s = session_->status();
    result_ = session_->result();
    progress_ = session_->progress();
    session_.reset();
    if (s.ok()) {
      has_result_ = true;
      curve_.clear();
      if (ctx.db && ctx.trainee_id != 0) {
        if (Status c = ctx.db->LearningCurve(ctx.trainee_id, scenario_name_, &curve_); !c.ok()) ctx.Error(c.message());
      }
      phase_ = Phase::kResult;
      ctx.Say(N_("Attempt recorded as session"), std::to_string(result_.session_id));
      if (result_.session_id > 0 && ctx.pusher) ctx.pusher->Push(ctx.db_path, result_.session_id);
    } else {
      phase_ = Phase::kInstructions;
      ctx.Error(s.message());
    }
  }
}

Status TraineeScreen::SignIn(AppContext& ctx, const std::string& login, const std::string& password) {
  if (Status s = ctx.SignIn(login, password); !s.ok()) return s;
  // A trainee account reads its own trainee row (the server's rules): that is who trains here.
  std::vector<curriculum::TraineeRow> mine;
  if (Status s = ctx.classroom->ListTrainees(&mine); !s.ok()) return s;
  if (ctx.classroom_kind != "trainee" || mine.size() != 1) {
    ctx.Say(N_("Signed in as"), ctx.classroom_account.user);
    return Status::Ok();  // an instructor at a station: they choose the trainee
  }
  return SelectTrainee(ctx, mine[0].name, mine[0].cohort);
}

Status TraineeScreen::Act(AppContext& ctx, const std::string& action, const nlohmann::json& args) {
  Poll(ctx, false);
  const Args a{action, args};
  if (Status s = a.Object(); !s.ok()) return s;
  if (action == "sign_in") {
    if (Status s = a.Only({"login", "password"}); !s.ok()) return s;
    std::string login, password;
    if (Status s = a.String("login", true, &login); !s.ok()) return s;
    if (Status s = a.String("password", true, &password); !s.ok()) return s;
    return SignIn(ctx, login, password);
  }
  if (action == "select_trainee") {
    if (Status s = a.Only({"name", "cohort"}); !s.ok()) return s;
    std::string name, cohort;
    if (Status s = a.String("name", true, &name); !s.ok()) return s;
    if (Status s = a.String("cohort", false, &cohort); !s.ok()) return s;
    return SelectTrainee(ctx, name, cohort);
  }
  if (action == "select_scenario") {
    if (Status s = a.Only({"name"}); !s.ok()) return s;
    std::string name;
    if (Status s = a.String("name", true, &name); !s.ok()) return s;
    return SelectScenario(ctx, name);
  }
  if (action == "start") {
    if (Status s = a.Only({"script", "speed"}); !s.ok()) return s;
    std::string script;
    if (Status s = a.String("script", false, &script); !s.ok()) return s;
    double speed = 1.0;
    if (a.Has("speed")) {
      const nlohmann::json& v = args.at("speed");
      if (!v.is_number() || !(v.get<double>() > 0.0))
        return Status::Error("start: \"speed\" must be a number > 0");
      if (script.empty()) return Status::Error("start: \"speed\" applies to scripted runs only (give \"script\")");
      speed = v.get<double>();
    }
    if (a.Has("script") && script.empty()) return Status::Error("start: \"script\" must not be empty");
    return StartRun(ctx, script, speed);
  }
  if (action == "stylus") {
    if (Status s = a.Only({"position_m", "rotation"}); !s.ok()) return s;
    if (!a.Has("position_m")) return Status::Error("stylus: \"position_m\" is required ([x, y, z] in m)");
    if (!session_ || !interactive_) return Status::Error("stylus: no interactive attempt is running (start without a script)");
    std::vector<double> p;
    if (Status s = a.Numbers("position_m", 3, &p); !s.ok()) return s;
    core::Pose pose = stylus_.wanted();
    pose.position_m = Eigen::Vector3d(p[0], p[1], p[2]);
    if (a.Has("rotation")) {
      std::vector<double> r;
      if (Status s = a.Numbers("rotation", 9, &r); !s.ok()) return s;
      Eigen::Matrix3d m;
      m << r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8];
      const double orth = (m * m.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
      if (!(orth <= 1e-6) || m.determinant() <= 0.0)
        return Status::Error("stylus: \"rotation\" must be a rotation matrix (orthonormal within 1e-6, det +1)");
      pose.rotation = m;
    }
    stylus_.SetWanted(pose);
    return Status::Ok();
  }
  if (action == "finish") {
    if (Status s = a.Only({}); !s.ok()) return s;
    if (!session_) return Status::Error("finish: no attempt is running");
    session_->RequestStop();
    return Status::Ok();
  }
  if (action == "show_result") {
    if (Status s = a.Only({}); !s.ok()) return s;
    if (!has_result_) return Status::Error("show_result: no attempt has finished yet");
    phase_ = Phase::kResult;
    return Status::Ok();
  }
  if (action == "back") {
    if (Status s = a.Only({}); !s.ok()) return s;
    if (phase_ == Phase::kRunning) return Status::Error("back: an attempt is running (finish it first)");
    phase_ = phase_ == Phase::kResult ? Phase::kInstructions : Phase::kPick;
    return Status::Ok();
  }
  return Status::Error("trainee screen: unknown action \"" + action +
                       "\" (select_trainee, select_scenario, start, stylus, finish, show_result, back, sign_in)");
}

// ---------------------------------------------------------------------------------------------
// Drawing

void TraineeScreen::Draw(AppContext& ctx) {
  Poll(ctx, false);
  if (session_) session_->FillServoStatus(&ctx.servo);
  ImGui::SetNextWindowPos(ImVec2(ctx.content_x, ctx.content_y));
  ImGui::SetNextWindowSize(ImVec2(ctx.content_w, ctx.content_h));
  const ImGuiWindowFlags flags = ImGuiWindowFlags_NoDecoration | ImGuiWindowFlags_NoMove |
                                 ImGuiWindowFlags_NoSavedSettings | ImGuiWindowFlags_NoBringToFrontOnFocus;
  ImGui::Begin("##trainee_screen", nullptr, flags);
  switch (phase_) {
    case Phase::kPick: DrawPick(ctx); break;
    case Phase::kInstructions: DrawInstructions(ctx); break;
    case Phase::kRunning: DrawRunning(ctx); break;
    case Phase::kResult: DrawResult(ctx); break;
  }
  ImGui::End();
}

void TraineeScreen::DrawPick(AppContext& ctx) {
  const float left_w = std::max(300.0f, ImGui::GetContentRegionAvail().x * 0.32f);
  // 1. The trainee: existing ones, or a new one.
  ImGui::BeginChild("##trainees", ImVec2(left_w, 0), true);
  ImGui::TextUnformatted(_("Trainee"));
  ImGui::Separator();
  empty_hint_shown_ = trainees_.empty();
  if (trainees_.empty()) {
    ImGui::TextWrapped("%s", _("No trainees yet. Type your name below and press Create."));
  } else if (ImGui::BeginListBox("##trainee_list", ImVec2(-1, ImGui::GetTextLineHeightWithSpacing() * 10))) {
    std::string clicked;  // applied after the loop (selecting refreshes trainees_)
    for (const curriculum::TraineeRow& t : trainees_) {
      std::string label = t.name + (t.cohort.empty() ? "" : "  (" + t.cohort + ")") + "##t" + std::to_string(t.id);
      if (ImGui::Selectable(label.c_str(), t.id == ctx.trainee_id)) clicked = t.name;
    }
    ImGui::EndListBox();
    if (!clicked.empty()) {
      if (Status s = SelectTrainee(ctx, clicked, ""); !s.ok()) ctx.Error(s.message());
    }
  }
  // A trainee signs in to the classroom server: their name and cohort come from it, so their
  // attempts at any station are theirs (docs/DATABASE.md).
  if (!ctx.classroom_url.empty()) {
    ImGui::Spacing();
    ImGui::TextUnformatted(_("Classroom server"));
    if (!ctx.classroom) {
      ImGui::InputText(_("Login"), login_, sizeof login_);
      const bool enter = ImGui::InputText(_("Password"), password_, sizeof password_,
                                          ImGuiInputTextFlags_Password | ImGuiInputTextFlags_EnterReturnsTrue);
      if (ImGui::Button(_("Sign in")) || enter) {
        const Status s = SignIn(ctx, login_, password_);
        std::memset(password_, 0, sizeof password_);
        if (!s.ok()) ctx.Error(s.message());
      }
    } else {
      ImGui::TextWrapped("%s %s", _("Signed in as"), ctx.classroom_account.user.c_str());
      ImGui::SameLine();
      if (ImGui::SmallButton(_("Sign out"))) ctx.SignOut();
    }
  }
  ImGui::Spacing();
  ImGui::TextUnformatted(_("New trainee"));
  ImGui::InputText(_("Name"), new_name_, sizeof new_name_);
  ImGui::InputText(_("Cohort"), new_cohort_, sizeof new_cohort_);
  RequestGlyphs(std::string(new_name_) + new_cohort_);  // typed text, drawn from the next frame
  if (ImGui::Button(_("Create"))) {
    const Status s = SelectTrainee(ctx, new_name_, new_cohort_);
    form_error_ = s.ok() ? "" : s.message();
    if (s.ok()) {
      new_name_[0] = '\0';
      new_cohort_[0] = '\0';
    }
  }
  if (!form_error_.empty()) ImGui::TextColored(ImVec4(1, 0.4f, 0.3f, 1), "%s", form_error_.c_str());
  ImGui::EndChild();
  ImGui::SameLine();

  // 2. The exercises: title, type, difficulty; the description of the one under the mouse.
  ImGui::BeginChild("##exercises", ImVec2(0, 0), true);
  ImGui::TextUnformatted(_("Exercise"));
  ImGui::Separator();
  const ScenarioEntry* hovered = nullptr;
  const ImGuiTableFlags tf = ImGuiTableFlags_RowBg | ImGuiTableFlags_BordersInnerH | ImGuiTableFlags_SizingStretchProp;
  if (ImGui::BeginTable("##scenario_table", 3, tf)) {
    ImGui::TableSetupColumn(_("Title"), ImGuiTableColumnFlags_WidthStretch, 4.0f);
    ImGui::TableSetupColumn(_("Type"), ImGuiTableColumnFlags_WidthStretch, 1.4f);
    ImGui::TableSetupColumn(_("Difficulty"), ImGuiTableColumnFlags_WidthStretch, 1.2f);
    ImGui::TableHeadersRow();
    for (const ScenarioEntry& e : ctx.scenarios) {
      ImGui::TableNextRow();
      ImGui::TableSetColumnIndex(0);
      const std::string& title = curriculum::ScenarioTitle(e.spec, ctx.language);
      const std::string label = (title.empty() ? e.name : title) + "##s" + e.name;
      if (ImGui::Selectable(label.c_str(), e.name == scenario_name_, ImGuiSelectableFlags_SpanAllColumns)) {
        if (Status s = SelectScenario(ctx, e.name); !s.ok()) ctx.Error(s.message());
      }
      if (ImGui::IsItemHovered()) hovered = &e;
      ImGui::TableSetColumnIndex(1);
      ImGui::TextUnformatted(TypeLabel(e.spec.type));
      ImGui::TableSetColumnIndex(2);
      // Difficulty 1..5 as dots.
      const ImVec2 p = ImGui::GetCursorScreenPos();
      const float r = ImGui::GetTextLineHeight() * 0.28f;
      ImDrawList* dl = ImGui::GetWindowDrawList();
      for (int i = 0; i < 5; ++i) {
        const ImVec2 c(p.x + r + i * r * 2.8f, p.y + ImGui::GetTextLineHeight() * 0.5f);
        if (i < e.spec.difficulty) dl->AddCircleFilled(c, r, IM_COL32(240, 190, 60, 255));
        else dl->AddCircle(c, r, IM_COL32(140, 140, 140, 255));
      }
      ImGui::Dummy(ImVec2(r * 14.0f, ImGui::GetTextLineHeight()));
      if (!e.shipped) {
        ImGui::SameLine();
        ImGui::TextDisabled("%s", _("(instructor's)"));
      }
    }
    ImGui::EndTable();
  }
  if (!ctx.scenario_load_errors.empty()) ImGui::TextColored(ImVec4(1, 0.5f, 0.3f, 1), "%s", ctx.scenario_load_errors.c_str());
  if (hovered != nullptr) {
    ImGui::Separator();
    ImGui::TextWrapped("%s", hovered->spec.description.c_str());
  }
  ImGui::EndChild();
}

void TraineeScreen::DrawView(AppContext& ctx, float w, float h, bool live) {
  if (ctx.view == nullptr) {
    ImGui::Dummy(ImVec2(w, h));
    return;
  }
  ViewFrame frame;
  if (live && shape_.tick >= 0) {
    frame.has_rod = true;
    frame.rod = shape_;
  }
  if (live && sample_.tick > 0) {
    frame.has_stylus = true;
    frame.stylus = sample_.pose;
    frame.contacts = std::min(sample_.contacts, static_cast<int>(haptics::kMaxSampleContacts));
    frame.contact = sample_.contact;
    frame.handle_force_n = sample_.force_n;
  }
  if (live && interactive_ && device_ == haptics::DeviceKind::kSimulated) {
    frame.has_target = true;
    frame.target = stylus_.target();
  }
  const int wi = std::max(16, static_cast<int>(w));
  const int hi = std::max(16, static_cast<int>(h));
  ctx.view->Render(frame, wi, hi);
  const bool hovered = ctx.view->DrawImGui(static_cast<float>(wi), static_cast<float>(hi));
  if (live && session_ && interactive_) {
    stylus_.Update(ctx.view->camera(), hovered, ImGui::GetIO().DeltaTime);
    session_->SetTarget(stylus_.target());
  }
}

void TraineeScreen::DrawInstructions(AppContext& ctx) {
  const float panel_w = std::max(340.0f, ImGui::GetContentRegionAvail().x * 0.34f);
  const ImVec2 avail = ImGui::GetContentRegionAvail();
  ImGui::BeginChild("##view", ImVec2(avail.x - panel_w - ImGui::GetStyle().ItemSpacing.x, 0), false,
                    ImGuiWindowFlags_NoScrollbar);
  if (loading_) {
    ImGui::TextUnformatted(_("Loading the exercise (meshes and zones)..."));
  } else {
    const ImVec2 v = ImGui::GetContentRegionAvail();
    DrawView(ctx, v.x, v.y, false);
  }
  ImGui::EndChild();
  ImGui::SameLine();
  ImGui::BeginChild("##instructions", ImVec2(0, 0), true);
  const curriculum::ScenarioSpec* spec = loading_ ? nullptr : Spec();
  if (loading_) {
    ImGui::TextDisabled("%s", _("Loading the exercise..."));
  } else if (spec == nullptr) {
    ImGui::TextDisabled("%s", _("No exercise loaded"));
  } else {
    ImGui::TextWrapped("%s", curriculum::ScenarioTitle(*spec, ctx.language).c_str());
    ImGui::TextDisabled("%s  |  %s %d / 5", TypeLabel(spec->type), _("difficulty"), spec->difficulty);
    ImGui::Separator();
    ImGui::TextUnformatted(_("Instructions"));
    const std::string& lang = InstructionsLanguage(*spec, ctx.language);
    const auto it = spec->instructions.find(lang);
    ImGui::TextWrapped("%s", it != spec->instructions.end() ? it->second.c_str() : "");
    ImGui::Spacing();
    // The numbers the gauge, the scorer and the instructions use, in one format (issue 15, item 6).
    panel_lines_.clear();
    panel_lines_.push_back(std::string(_("Force band")) + ": " + LocalNumber(spec->force.band_min_n, 2) + " - " +
                           LocalNumber(spec->force.band_max_n, 2) + " N  (" + _("limit") + " " +
                           LocalNumber(spec->force.limit_n, 2) + " N)");
    if (spec->force.apical_limit_n > 0.0)
      panel_lines_.push_back(std::string(_("Apical force limit")) + ": " + LocalNumber(spec->force.apical_limit_n, 2) + " N");
    if (spec->type == curriculum::ExerciseType::kCanal && spec->has_path)
      panel_lines_.push_back(std::string(_("Working length")) + ": " + LocalNumber(spec->path.working_length_m * 1e3, 1) +
                             " mm (" + _("reached from") + " " +
                             LocalNumber((spec->path.working_length_m - spec->path.working_length_tolerance_m) * 1e3, 1) + " mm)");
    panel_lines_.push_back(std::string(_("Time target")) + ": " + LocalNumber(spec->time.target_s, 0) + " s  (" + _("limit") +
                           " " + LocalNumber(spec->time.limit_s, 0) + " s)");
    for (const std::string& line : panel_lines_) ImGui::TextWrapped("%s", line.c_str());
    ImGui::TextWrapped("%s: %s", _("Instrument"), InstrumentDescriptionText(spec->scene.instrument.description).c_str());
    ImGui::Spacing();
    ImGui::Separator();
    if (ctx.trainee_id == 0) ImGui::TextColored(ImVec4(1, 0.6f, 0.3f, 1), "%s", _("Choose a trainee first"));
    ImGui::BeginDisabled(ctx.trainee_id == 0);
    if (ImGui::Button(_("Start"), ImVec2(-1, 0))) {
      if (Status s = StartRun(ctx, "", 1.0); !s.ok()) ctx.Error(s.message());
    }
    ImGui::EndDisabled();
    if (has_result_ && ImGui::Button(_("Show the last result"), ImVec2(-1, 0))) phase_ = Phase::kResult;
  }
  if (ImGui::Button(_("Choose another exercise"), ImVec2(-1, 0))) phase_ = Phase::kPick;
  ImGui::EndChild();
}

void TraineeScreen::DrawGauge(float width, float height) {
  const curriculum::ScenarioSpec* spec = Spec();
  ImDrawList* dl = ImGui::GetWindowDrawList();
  const ImVec2 p0 = ImGui::GetCursorScreenPos();
  const float bar_w = std::min(56.0f, width * 0.4f);
  const ImVec2 b0(p0.x + 4.0f, p0.y + 6.0f);
  const ImVec2 b1(b0.x + bar_w, p0.y + height - 6.0f);
  gauge_rect_ = {b0.x, b0.y, b1.x - b0.x, b1.y - b0.y};
  const double f = progress_.force_n;
  const double lo = spec ? spec->force.band_min_n : 0.0;
  const double hi = spec ? spec->force.band_max_n : 1.0;
  const double limit = spec ? spec->force.limit_n : 1.5;
  // A fixed scale (issue 15, item 4): the band and the limit line never move while the trainee
  // works. A force above the scale fills the bar and raises an arrow at its top.
  const double top = std::max({limit * 1.3, hi * 1.5, 0.1});
  gauge_top_n_ = top;
  auto y_of = [&](double v) { return static_cast<float>(b1.y - std::clamp(v / top, 0.0, 1.0) * (b1.y - b0.y)); };
  // Background, band (green), the force bar (coloured by where it is), the limit line (red).
  dl->AddRectFilled(b0, b1, IM_COL32(40, 42, 48, 255));
  dl->AddRectFilled(ImVec2(b0.x, y_of(hi)), ImVec2(b1.x, y_of(lo)), IM_COL32(60, 170, 80, 110));
  const ImU32 bar = f > limit ? IM_COL32(230, 70, 60, 255) : (f >= lo && f <= hi ? IM_COL32(90, 210, 110, 255) : IM_COL32(230, 180, 60, 255));
  dl->AddRectFilled(ImVec2(b0.x + bar_w * 0.25f, y_of(f)), ImVec2(b1.x - bar_w * 0.25f, b1.y), bar);
  if (f > top) {
    const float cx = 0.5f * (b0.x + b1.x);
    dl->AddTriangleFilled(ImVec2(cx, b0.y - 5.0f), ImVec2(cx - bar_w * 0.3f, b0.y + 9.0f), ImVec2(cx + bar_w * 0.3f, b0.y + 9.0f),
                          IM_COL32(255, 90, 70, 255));
  }
  dl->AddLine(ImVec2(b0.x - 3, y_of(limit)), ImVec2(b1.x + 3, y_of(limit)), IM_COL32(240, 60, 50, 255), 2.5f);
  dl->AddRect(b0, b1, IM_COL32(150, 150, 150, 255));
  // Labels, most important first; one that would overlap a placed one is left out, and a band
  // too narrow for two labels gets one ("0,05 - 0,10").
  const float tx = b1.x + 8.0f;
  const float line_h = ImGui::GetTextLineHeight();
  gauge_labels_.clear();
  auto place = [&](float y_mid, ImU32 col, const std::string& text) {
    const float y0 = y_mid - 0.5f * line_h;
    for (const GaugeLabel& g : gauge_labels_) {
      if (y0 < g.y + g.h && g.y < y0 + line_h) return;
    }
    dl->AddText(ImVec2(tx, y0), col, text.c_str());
    gauge_labels_.push_back({text, y0, line_h});
  };
  place(y_of(limit), IM_COL32(240, 90, 80, 255), LocalNumber(limit, 2) + " N");
  const ImU32 green = IM_COL32(120, 210, 130, 255);
  if (y_of(lo) - y_of(hi) >= line_h) {
    place(y_of(hi), green, LocalNumber(hi, 2));
    place(y_of(lo), green, LocalNumber(lo, 2));
  } else {
    place(0.5f * (y_of(hi) + y_of(lo)), green, LocalNumber(lo, 2) + " - " + LocalNumber(hi, 2));
  }
  place(b1.y, IM_COL32(170, 170, 170, 255), "0");
  ImGui::Dummy(ImVec2(width, height));
  ImGui::Text("%s: %s N", _("Force"), LocalNumber(f, 2).c_str());
}

void TraineeScreen::DrawRunning(AppContext& ctx) {
  // 1. Copy what the servo left (wait-free slots) and the force history.
  if (session_) {
    shape_ = session_->shape();
    sample_ = session_->latest();
    progress_ = session_->progress();
    progress_.force_n = sample_.force_n.norm();  // the gauge at frame rate, not 20 Hz
    progress_.elapsed_s = std::max(progress_.elapsed_s, sample_.time_s);
    tip_deflection_m_ = session_->TipDeflection(shape_);
    session_->DrainForces(&forces_);
    const double keep_from = sample_.time_s - 5.0;
    const auto first = std::find_if(forces_.begin(), forces_.end(), [&](const ForcePoint& p) { return p.time_s >= keep_from; });
    forces_.erase(forces_.begin(), first);
    if (!ImGui::GetIO().WantTextInput && ImGui::IsKeyPressed(ImGui::GetKeyIndex(ImGuiKey_Escape), false))
      session_->RequestStop();
  }
  const curriculum::ScenarioSpec* spec = Spec();
  const float panel_w = 300.0f;
  const ImVec2 avail = ImGui::GetContentRegionAvail();
  // 2. The 3D view with the rod, the stylus, the contacts; the virtual stylus feeds the target.
  ImGui::BeginChild("##view", ImVec2(avail.x - panel_w - ImGui::GetStyle().ItemSpacing.x, 0), false,
                    ImGuiWindowFlags_NoScrollbar);
  const ImVec2 v = ImGui::GetContentRegionAvail();
  DrawView(ctx, v.x, v.y, true);
  ImGui::EndChild();
  ImGui::SameLine();
  // 3. Gauge, timer, progress, Finish.
  ImGui::BeginChild("##run_panel", ImVec2(0, 0), true);
  if (spec) ImGui::TextWrapped("%s", curriculum::ScenarioTitle(*spec, ctx.language).c_str());
  ImGui::Separator();
  const float gauge_h = std::clamp(ImGui::GetContentRegionAvail().y * 0.45f, 140.0f, 360.0f);
  DrawGauge(ImGui::GetContentRegionAvail().x, gauge_h);
  if (forces_.size() >= 2) {
    std::vector<float> trace;
    trace.reserve(forces_.size());
    for (const ForcePoint& p : forces_) trace.push_back(p.force_n);
    const float top = spec ? static_cast<float>(spec->force.limit_n * 1.3) : 2.0f;
    ImGui::PlotLines("##force_trace", trace.data(), static_cast<int>(trace.size()), 0, _("last 5 s"), 0.0f, top,
                     ImVec2(ImGui::GetContentRegionAvail().x, 48));  // (1.86: no -1 "fill" for plots)
  }
  ImGui::Separator();
  ImGui::Text("%s: %s s", _("Time"), LocalNumber(progress_.elapsed_s, 1).c_str());
  ImGui::Text("%s %s s  |  %s %s s", _("target"), LocalNumber(progress_.time_target_s, 0).c_str(), _("limit"),
              LocalNumber(progress_.time_limit_s, 0).c_str());
  const float frac = progress_.time_limit_s > 0 ? static_cast<float>(progress_.elapsed_s / progress_.time_limit_s) : 0.0f;
  ImGui::PushStyleColor(ImGuiCol_PlotHistogram, progress_.elapsed_s <= progress_.time_target_s
                                                     ? ImVec4(0.3f, 0.7f, 0.4f, 1) : ImVec4(0.85f, 0.6f, 0.2f, 1));
  ImGui::ProgressBar(std::clamp(frac, 0.0f, 1.0f), ImVec2(-1, 0), "");
  ImGui::PopStyleColor();
  ImGui::Separator();
  if (spec && spec->type == curriculum::ExerciseType::kCanal) {
    ImGui::Text("%s: %s / %s mm", _("Depth reached"), LocalNumber(progress_.depth_reached_m * 1e3, 1).c_str(),
                LocalNumber(progress_.working_length_m * 1e3, 1).c_str());
  } else if (spec && spec->type == curriculum::ExerciseType::kProbing) {
    ImGui::Text("%s: %d / %d", _("Sites probed"), progress_.targets_touched, progress_.targets_total);
  } else if (progress_.targets_total > 0) {
    ImGui::Text("%s: %d / %d", _("Targets touched"), progress_.targets_touched, progress_.targets_total);
  }
  ImGui::Text("%s: %d   %s: %d", _("Forbidden contacts"), progress_.forbidden_contacts, _("Overshoots"), progress_.overshoots);
  if (progress_.done) ImGui::TextColored(ImVec4(0.4f, 0.9f, 0.4f, 1), "%s", _("Everything reached: you may finish"));
  ImGui::Separator();
  if (interactive_) {
    ImGui::TextWrapped("%s", _("Left drag: move the stylus; wheel: depth; Shift + drag: rotate; right drag: orbit"));
  } else {
    ImGui::TextDisabled("%s", _("Scripted run"));
  }
  if (ImGui::Button(_("Finish"), ImVec2(-1, 0)) && session_) session_->RequestStop();
  ImGui::EndChild();
}

void TraineeScreen::DrawCurve(float width, float height) {
  ImDrawList* dl = ImGui::GetWindowDrawList();
  const ImVec2 p0 = ImGui::GetCursorScreenPos();
  const float pad_l = 34.0f, pad_b = 18.0f, pad_t = 8.0f, pad_r = 12.0f;
  const ImVec2 a0(p0.x + pad_l, p0.y + pad_t);
  const ImVec2 a1(p0.x + width - pad_r, p0.y + height - pad_b);
  curve_rect_ = {a0.x, a0.y, a1.x - a0.x, a1.y - a0.y};
  dl->AddRectFilled(a0, a1, IM_COL32(36, 38, 44, 255));
  // Score axis 0..100 with grid lines every 25.
  for (int g = 0; g <= 100; g += 25) {
    const float y = a1.y - (a1.y - a0.y) * g / 100.0f;
    dl->AddLine(ImVec2(a0.x, y), ImVec2(a1.x, y), IM_COL32(70, 72, 80, 255));
    char label[8];
    std::snprintf(label, sizeof label, "%d", g);
    dl->AddText(ImVec2(p0.x + 2, y - ImGui::GetTextLineHeight() * 0.5f), IM_COL32(160, 160, 160, 255), label);
  }
  curve_px_.clear();
  const std::size_t n = curve_.size();
  for (std::size_t i = 0; i < n; ++i) {
    const float x = n == 1 ? 0.5f * (a0.x + a1.x) : a0.x + (a1.x - a0.x) * static_cast<float>(i) / static_cast<float>(n - 1);
    const float y = a1.y - (a1.y - a0.y) * static_cast<float>(std::clamp(curve_[i].total, 0.0, 100.0) / 100.0);
    curve_px_.push_back({x, y});
  }
  for (std::size_t i = 1; i < n; ++i)
    dl->AddLine(ImVec2(curve_px_[i - 1][0], curve_px_[i - 1][1]), ImVec2(curve_px_[i][0], curve_px_[i][1]),
                IM_COL32(110, 170, 240, 255), 2.0f);
  for (std::size_t i = 0; i < n; ++i) {
    const ImVec2 c(curve_px_[i][0], curve_px_[i][1]);
    const bool current = curve_[i].session_id == result_.session_id;
    const ImU32 col = current ? IM_COL32(250, 200, 70, 255) : IM_COL32(110, 170, 240, 255);
    if (curve_[i].trustworthy) dl->AddCircleFilled(c, current ? 5.5f : 4.0f, col);
    else dl->AddCircle(c, current ? 5.5f : 4.0f, col, 0, 1.5f);  // hollow: not trustworthy
  }
  char label[64];
  std::snprintf(label, sizeof label, "%s 1..%zu", _("attempt"), n);
  dl->AddText(ImVec2(a0.x, a1.y + 2), IM_COL32(160, 160, 160, 255), label);
  ImGui::Dummy(ImVec2(width, height));
}

void TraineeScreen::DrawResult(AppContext& ctx) {
  const curriculum::ScenarioSpec* spec = Spec();
  const curriculum::ScoreBreakdown& b = result_.score;
  const float left_w = std::max(380.0f, ImGui::GetContentRegionAvail().x * 0.42f);
  // 1. Score, components, measurements.
  ImGui::BeginChild("##score", ImVec2(left_w, 0), true);
  if (spec) ImGui::TextWrapped("%s", curriculum::ScenarioTitle(*spec, ctx.language).c_str());
  ImGui::SetWindowFontScale(2.0f);
  ImGui::Text("%s / 100", LocalNumber(b.total, 1).c_str());
  ImGui::SetWindowFontScale(1.0f);
  if (!result_.quality.trustworthy) {
    const std::string why = QualityReasonsText(result_.quality);
    ImGui::PushStyleColor(ImGuiCol_Text, ImVec4(1, 0.6f, 0.3f, 1));
    ImGui::TextWrapped("%s: %s", _("Not trustworthy"), why.c_str());
    ImGui::PopStyleColor();
  }
  ImGui::Separator();
  struct Component {
    const char* label;
    double value;
    double weight;
  };
  const curriculum::ScoringWeights w = spec ? spec->weights : curriculum::ScoringWeights();
  const Component comps[] = {{_("Coverage"), b.coverage, w.coverage},     {_("Force in band"), b.force_band, w.force_band},
                             {_("Overshoot"), b.overshoot, w.overshoot},  {_("Forbidden zones"), b.forbidden, w.forbidden},
                             {_("Time"), b.time, w.time},                 {_("Path"), b.path, w.path},
                             {_("Smoothness"), b.smoothness, w.smoothness}};
  if (ImGui::BeginTable("##components", 3, ImGuiTableFlags_SizingStretchProp)) {
    ImGui::TableSetupColumn(_("Component"), ImGuiTableColumnFlags_WidthStretch, 1.6f);
    ImGui::TableSetupColumn(_("Score"), ImGuiTableColumnFlags_WidthStretch, 2.0f);
    ImGui::TableSetupColumn(_("Weight"), ImGuiTableColumnFlags_WidthStretch, 0.7f);
    ImGui::TableHeadersRow();
    for (const Component& c : comps) {
      if (c.weight <= 0.0) continue;  // not part of this exercise's score
      ImGui::TableNextRow();
      ImGui::TableSetColumnIndex(0);
      ImGui::AlignTextToFramePadding();
      ImGui::TextUnformatted(c.label);
      ImGui::TableSetColumnIndex(1);
      char pct[16];
      std::snprintf(pct, sizeof pct, "%.0f%%", c.value * 100.0);
      ImGui::ProgressBar(static_cast<float>(c.value), ImVec2(-1, 0), pct);
      ImGui::TableSetColumnIndex(2);
      ImGui::AlignTextToFramePadding();
      ImGui::Text("%.0f", c.weight);
    }
    ImGui::EndTable();
  }
  ImGui::Separator();
  if (spec && spec->type == curriculum::ExerciseType::kCanal)
    ImGui::Text("%s: %s / %s mm", _("Depth reached"), LocalNumber(b.reached_length_m * 1e3, 1).c_str(),
                LocalNumber(spec->path.working_length_m * 1e3, 1).c_str());
  else
    ImGui::Text("%s: %d / %d", _("Targets reached"), b.targets_reached, b.targets_total);
  if (!b.targets_missed.empty()) {
    std::string missed;
    for (const std::string& m : b.targets_missed) missed += (missed.empty() ? "" : ", ") + ZoneLabel(m);
    ImGui::TextWrapped("%s: %s", _("Missed"), missed.c_str());
  }
  ImGui::Text("%s: %s s / %s s", _("Time in band / in contact"), LocalNumber(b.time_in_band_s, 1).c_str(),
              LocalNumber(b.time_in_contact_s, 1).c_str());
  ImGui::Text("%s: %s N   %s: %d", _("Peak force"), LocalNumber(b.peak_force_n, 2).c_str(), _("Overshoots"), b.overshoot_count);
  ImGui::Text("%s: %d", _("Forbidden contacts"), b.forbidden_contacts);
  ImGui::Text("%s: %s s%s", _("Completion time"), LocalNumber(b.completion_time_s, 1).c_str(), b.completed ? "" : _(" (not completed)"));
  ImGui::Text("%s: %s mm", _("Tip path length"), LocalNumber(b.path_length_m * 1e3, 1).c_str());
  if (spec && spec->has_path)
    ImGui::Text("%s: %s mm (%s %s)", _("RMS deviation"), LocalNumber(b.rms_deviation_m * 1e3, 2).c_str(), _("max"),
                LocalNumber(b.max_deviation_m * 1e3, 2).c_str());
  for (const curriculum::SiteResult& s : b.sites)
    ImGui::Text("%s %s: %s mm, %s N%s", _("Site"), s.name.c_str(), LocalNumber(s.depth_m * 1e3, 1).c_str(),
                LocalNumber(s.force_at_depth_n, 2).c_str(), s.probed ? "" : _(" (not probed)"));
  ImGui::EndChild();
  ImGui::SameLine();

  // 2. Learning curve, events, navigation.
  ImGui::BeginChild("##curve_events", ImVec2(0, 0), true);
  ImGui::Text("%s (%s, %s: %zu)", _("Learning curve"), ctx.trainee.c_str(), _("attempts"), curve_.size());
  DrawCurve(ImGui::GetContentRegionAvail().x, 200.0f);
  ImGui::Separator();
  const std::size_t shown = static_cast<std::size_t>(std::count_if(result_.events.begin(), result_.events.end(), EventShown));
  ImGui::Text("%s (%zu)", _("Events"), shown);
  if (ImGui::BeginTable("##events", 4, ImGuiTableFlags_RowBg | ImGuiTableFlags_ScrollY | ImGuiTableFlags_SizingStretchProp,
                        ImVec2(0, std::max(80.0f, ImGui::GetContentRegionAvail().y - ImGui::GetFrameHeightWithSpacing() * 2.5f)))) {
    ImGui::TableSetupColumn(_("Time (s)"), ImGuiTableColumnFlags_WidthStretch, 0.8f);
    ImGui::TableSetupColumn(_("Event"), ImGuiTableColumnFlags_WidthStretch, 2.0f);
    ImGui::TableSetupColumn(_("Value"), ImGuiTableColumnFlags_WidthStretch, 0.9f);
    ImGui::TableSetupColumn(_("Detail"), ImGuiTableColumnFlags_WidthStretch, 1.5f);
    ImGui::TableHeadersRow();
    for (const curriculum::ScoreEvent& e : result_.events) {
      if (!EventShown(e)) continue;
      ImGui::TableNextRow();
      ImGui::TableSetColumnIndex(0);
      ImGui::TextUnformatted(LocalNumber(e.time_s, 2).c_str());
      ImGui::TableSetColumnIndex(1);
      ImGui::TextWrapped("%s", EventLabel(e.kind));  // wrapped in their columns: never cut
      ImGui::TableSetColumnIndex(2);
      ImGui::TextUnformatted(EventValueText(e).c_str());
      ImGui::TableSetColumnIndex(3);
      ImGui::TextWrapped("%s", EventDetailText(curriculum::EventKindName(e.kind), e.detail).c_str());
    }
    ImGui::EndTable();
  }
  if (ImGui::Button(_("Review this attempt")) && result_.session_id > 0) {
    ctx.requested_screen = "review";
    ctx.requested_session = result_.session_id;
  }
  ImGui::SameLine();
  if (ImGui::Button(_("Try again"))) phase_ = Phase::kInstructions;
  ImGui::SameLine();
  if (ImGui::Button(_("Choose another exercise"))) phase_ = Phase::kPick;
  ImGui::EndChild();
}

// ---------------------------------------------------------------------------------------------
// Facts for the screenshot tests

void TraineeScreen::Annotate(const AppContext& ctx, nlohmann::json* out) const {
  nlohmann::json& j = *out;
  j["phase"] = PhaseName(phase_);
  j["scenario"] = loaded_ ? scenario_name_ : std::string();
  j["trainee"] = ctx.trainee;
  if (loaded_ != nullptr) j["title"] = curriculum::ScenarioTitle(loaded_->spec, ctx.language);
  j["busy"] = Busy(ctx);
  j["empty_hint_shown"] = empty_hint_shown_;
  const curriculum::ScenarioSpec* spec = Spec();
  if (spec) {
    j["band_n"] = {spec->force.band_min_n, spec->force.band_max_n};
    j["limit_n"] = spec->force.limit_n;
    j["time_target_s"] = spec->time.target_s;
    j["time_limit_s"] = spec->time.limit_s;
    j["instructions_language"] = InstructionsLanguage(*spec, ctx.language);
    j["panel_lines"] = panel_lines_;
  }
  if (ctx.view && (phase_ == Phase::kRunning || phase_ == Phase::kInstructions)) {
    const std::array<float, 4> r = ctx.view->image_rect();
    j["view_rect"] = Rect(r);
    if (phase_ == Phase::kRunning) {
      nlohmann::json nodes = nlohmann::json::array();
      for (int i = 0; i < shape_.num_nodes; ++i) {
        if (auto p = ctx.view->Project(shape_.node_position_m[static_cast<std::size_t>(i)]))
          nodes.push_back({r[0] + p->x(), r[1] + p->y()});
      }
      j["rod_nodes_px"] = nodes;
      if (auto p = shape_.tick >= 0 ? ctx.view->Project(shape_.handle.position_m) : std::nullopt)
        j["stylus_px"] = {r[0] + p->x(), r[1] + p->y()};
      else
        j["stylus_px"] = nullptr;
    }
  }
  if (phase_ == Phase::kRunning || phase_ == Phase::kResult) {
    j["tip_deflection_m"] = tip_deflection_m_;
    j["force_n"] = progress_.force_n;
    j["elapsed_s"] = progress_.elapsed_s;
    j["targets_touched"] = progress_.targets_touched;
    j["targets_total"] = progress_.targets_total;
    j["interactive"] = interactive_;
    j["device"] = haptics::DeviceKindName(device_);
    j["shape_tick"] = shape_.tick;
  }
  if (phase_ == Phase::kRunning) {
    j["gauge_rect"] = Rect(gauge_rect_);
    j["gauge_top_n"] = gauge_top_n_;
    nlohmann::json labels = nlohmann::json::array();
    for (const GaugeLabel& g : gauge_labels_) labels.push_back({{"text", g.text}, {"y", g.y}, {"h", g.h}});
    j["gauge_labels"] = labels;
    j["force_trace_points"] = forces_.size();
  }
  if (phase_ == Phase::kResult && has_result_) {
    j["score_total"] = result_.score.total;
    j["breakdown"] = nlohmann::json::parse(curriculum::BreakdownToJson(result_.score));
    j["session_id"] = result_.session_id;
    j["events"] = result_.events.size();
    j["curve_rect"] = Rect(curve_rect_);
    nlohmann::json pts = nlohmann::json::array();
    for (const auto& p : curve_px_) pts.push_back({p[0], p[1]});
    j["curve_points"] = pts;
    nlohmann::json totals = nlohmann::json::array();
    for (const curriculum::LearningPoint& p : curve_) totals.push_back(p.total);
    j["curve_totals"] = totals;
  }
}

}  // namespace

std::unique_ptr<Screen> MakeTraineeScreen() { return std::make_unique<TraineeScreen>(); }

}  // namespace pliant::app::gui
