// The review screen: session list with filters, replay with timeline, speed, 3D view, force plot,
// events, video and PNG export. Actions and annotations: review_screen.h.
#include "review_screen.h"

#include <algorithm>
#include <filesystem>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>

#include <imgui.h>

#include "../classroom_config.h"
#include "app_context.h"
#include "force_plot.h"
#include "fonts.h"
#include "i18n.h"
#include "labels.h"
#include "replay_model.h"
#include "video_export.h"
#include "view3d.h"

namespace pliant::app::gui {
namespace {

using core::Status;
using nlohmann::json;

constexpr double kMinSpeed = 0.25, kMaxSpeed = 4.0;
constexpr const char* kAction = "review screen: ";

// ---------------------------------------------------------------------------------------------
// Dates: "YYYY-MM-DD" checked, and the day after (the database's "until" is exclusive).

bool IsLeap(int y) { return (y % 4 == 0 && y % 100 != 0) || y % 400 == 0; }
int DaysIn(int y, int m) {
  static const int kDays[] = {31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
  return m == 2 && IsLeap(y) ? 29 : kDays[m - 1];
}

bool ParseDay(const std::string& s, int* y, int* m, int* d) {
  if (s.size() != 10 || s[4] != '-' || s[7] != '-') return false;
  for (int i : {0, 1, 2, 3, 5, 6, 8, 9})
    if (s[static_cast<std::size_t>(i)] < '0' || s[static_cast<std::size_t>(i)] > '9') return false;
  *y = std::stoi(s.substr(0, 4));
  *m = std::stoi(s.substr(5, 2));
  *d = std::stoi(s.substr(8, 2));
  return *m >= 1 && *m <= 12 && *d >= 1 && *d <= DaysIn(*y, *m);
}

std::string NextDay(const std::string& day) {
  int y = 0, m = 0, d = 0;
  if (!ParseDay(day, &y, &m, &d)) return day;
  if (++d > DaysIn(y, m)) {
    d = 1;
    if (++m > 12) m = 1, ++y;
  }
  char buf[48];
  std::snprintf(buf, sizeof buf, "%04d-%02d-%02d", y, m, d);
  return buf;
}

// A session as the screen names it: its id on this station, the first 8 digits of its UUID for a
// session of the classroom server.
std::string SessionLabel(const curriculum::SessionRow& session) {
  return session.id > 0 ? std::to_string(session.id) : session.uuid.substr(0, 8);
}

// Where a session's export goes unless the user names a file: exports/ beside the database.
std::string DefaultExportPath(const AppContext& ctx, const curriculum::SessionRow& session) {
  const std::filesystem::path dir = std::filesystem::path(ctx.db_path).parent_path() / "exports";
  return (dir / ("session-" + SessionLabel(session) + ".mp4")).string();
}

// "2026-12-18T15:22:00.123Z" -> "2026-12-18 15:22".
std::string ShortTime(const std::string& iso) {
  std::string s = iso.substr(0, 16);
  if (s.size() > 10 && s[10] == 'T') s[10] = ' ';
  return s;
}

const char* EventLabel(const std::string& kind) {
  if (kind == "target_reached") return _("Target reached");
  if (kind == "site_probed") return _("Site probed");
  if (kind == "working_length") return _("Working length reached");
  if (kind == "force_violation") return _("Force over the limit");
  if (kind == "apical_violation") return _("Apical force over the limit");
  if (kind == "forbidden_contact") return _("Forbidden zone touched");
  if (kind == "deviation") return _("Left the path");
  if (kind == "safety_event") return _("Safety event");
  if (kind == "time_limit") return _("Time limit");
  return kind.c_str();
}

ImU32 EventColor(const std::string& kind) {
  if (kind == "target_reached" || kind == "site_probed" || kind == "working_length") return IM_COL32(90, 210, 110, 255);
  if (kind == "force_violation" || kind == "apical_violation") return IM_COL32(240, 70, 60, 255);
  if (kind == "forbidden_contact") return IM_COL32(255, 150, 40, 255);
  if (kind == "deviation") return IM_COL32(230, 210, 60, 255);
  if (kind == "safety_event") return IM_COL32(190, 110, 240, 255);
  return IM_COL32(160, 160, 160, 255);
}

const char* StatusLabel(curriculum::SessionStatus s) {
  switch (s) {
    case curriculum::SessionStatus::kRecording: return _("recording");
    case curriculum::SessionStatus::kCompleted: return _("completed");
    case curriculum::SessionStatus::kAborted: return _("aborted");
    case curriculum::SessionStatus::kInterrupted: return _("interrupted");
  }
  return "";
}

// Argument readers: an error names the action, the argument and the rule.
Status CheckKeys(const std::string& action, const json& args, std::initializer_list<const char*> allowed) {
  if (args.is_null()) return Status::Ok();
  if (!args.is_object()) return Status::Error(kAction + action + ": \"args\" must be an object");
  for (auto it = args.begin(); it != args.end(); ++it) {
    bool known = false;
    for (const char* k : allowed) known = known || it.key() == k;
    if (!known) {
      std::string list;
      for (const char* k : allowed) list += std::string(list.empty() ? "" : ", ") + k;
      return Status::Error(kAction + action + ": unknown argument \"" + it.key() + "\" (" +
                           (list.empty() ? std::string("takes none") : "known: " + list) + ")");
    }
  }
  return Status::Ok();
}

Status GetString(const std::string& action, const json& args, const char* key, bool required, std::string* out) {
  if (!args.is_object() || !args.contains(key)) {
    return required ? Status::Error(kAction + action + ": \"" + key + "\" is required") : Status::Ok();
  }
  if (!args.at(key).is_string()) return Status::Error(kAction + action + ": \"" + key + "\" must be a string");
  *out = args.at(key).get<std::string>();
  return Status::Ok();
}

Status GetNumber(const std::string& action, const json& args, const char* key, bool required, double* out) {
  if (!args.is_object() || !args.contains(key)) {
    return required ? Status::Error(kAction + action + ": \"" + key + "\" is required") : Status::Ok();
  }
  const json& v = args.at(key);
  if (!v.is_number() || !std::isfinite(v.get<double>()))
    return Status::Error(kAction + action + ": \"" + key + "\" must be a finite number");
  *out = v.get<double>();
  return Status::Ok();
}

Status GetInt(const std::string& action, const json& args, const char* key, int* out) {
  if (!args.is_object() || !args.contains(key)) return Status::Ok();
  const json& v = args.at(key);
  if (!v.is_number_integer()) return Status::Error(kAction + action + ": \"" + key + "\" must be an integer");
  const long long x = v.get<long long>();
  if (x < 1 || x > 100000) return Status::Error(kAction + action + ": \"" + key + "\" out of range (got " + std::to_string(x) + ")");
  *out = static_cast<int>(x);
  return Status::Ok();
}

json Rect(const std::array<float, 4>& r) { return json::array({r[0], r[1], r[2], r[3]}); }

class ReviewScreen final : public Screen {
 public:
  const char* id() const override { return "review"; }
  const char* title() const override { return _("Review"); }

  void Enter(AppContext& ctx) override {
    RefreshLists(ctx);
    // The view is shared: another screen may have shown its own scenario meanwhile.
    if (model_ && ctx.view != nullptr) ctx.view->SetScenario(*model_->scenario);
    if (ctx.requested_session != 0) {
      const std::int64_t id = ctx.requested_session;
      ctx.requested_session = 0;
      if (Status s = Open(ctx, id); !s.ok()) ctx.Error(s.message());
    }
  }

  bool Busy(const AppContext&) const override { return loader_ != nullptr || exporter_ != nullptr; }

  void Draw(AppContext& ctx) override {
    Poll(ctx);
    const float list_w = std::max(360.0f, ctx.content_w * 0.36f);
    const ImGuiWindowFlags flags = ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoResize |
                                   ImGuiWindowFlags_NoCollapse | ImGuiWindowFlags_NoSavedSettings;
    ImGui::SetNextWindowPos(ImVec2(ctx.content_x, ctx.content_y));
    ImGui::SetNextWindowSize(ImVec2(list_w, ctx.content_h));
    if (ImGui::Begin((std::string(_("Sessions")) + "###review_sessions").c_str(), nullptr, flags)) DrawList(ctx);
    ImGui::End();
    ImGui::SetNextWindowPos(ImVec2(ctx.content_x + list_w, ctx.content_y));
    ImGui::SetNextWindowSize(ImVec2(ctx.content_w - list_w, ctx.content_h));
    if (ImGui::Begin((std::string(_("Replay")) + "###review_replay").c_str(), nullptr, flags)) DrawReplay(ctx);
    ImGui::End();
  }

  Status Act(AppContext& ctx, const std::string& action, const json& args) override {
    if (action == "filter") return ActFilter(ctx, args);
    if (action == "open") return ActOpen(ctx, args);
    if (action == "seek") {
      if (Status s = CheckKeys(action, args, {"time_s"}); !s.ok()) return s;
      double t = 0;
      if (Status s = GetNumber(action, args, "time_s", true, &t); !s.ok()) return s;
      if (t < 0) return Status::Error(kAction + std::string("seek: \"time_s\" must be >= 0 (got ") + std::to_string(t) + ")");
      if (Status s = NeedModel(action); !s.ok()) return s;
      time_s_ = std::min(t, model_->duration_s());
      return Status::Ok();
    }
    if (action == "play") {
      if (Status s = CheckKeys(action, args, {"speed"}); !s.ok()) return s;
      double speed = speed_;
      if (Status s = GetNumber(action, args, "speed", false, &speed); !s.ok()) return s;
      if (speed < kMinSpeed || speed > kMaxSpeed)
        return Status::Error(kAction + std::string("play: \"speed\" must be in 0.25..4 (got ") + std::to_string(speed) + ")");
      if (Status s = NeedModel(action); !s.ok()) return s;
      Play(speed);
      return Status::Ok();
    }
    if (action == "pause") {
      if (Status s = CheckKeys(action, args, {}); !s.ok()) return s;
      playing_ = false;
      return Status::Ok();
    }
    if (action == "export_video") return ActExportVideo(ctx, args);
    if (action == "export_png") return ActExportPng(ctx, args);
    if (action == "sign_in") {
      if (Status s = CheckKeys(action, args, {"login", "password"}); !s.ok()) return s;
      std::string login, password;
      if (Status s = GetString(action, args, "login", true, &login); !s.ok()) return s;
      if (Status s = GetString(action, args, "password", true, &password); !s.ok()) return s;
      return SignIn(ctx, login, password);
    }
    if (action == "sign_out") {
      if (Status s = CheckKeys(action, args, {}); !s.ok()) return s;
      SignOut(ctx);
      return Status::Ok();
    }
    if (action == "source") {
      if (Status s = CheckKeys(action, args, {"source"}); !s.ok()) return s;
      std::string source;
      if (Status s = GetString(action, args, "source", true, &source); !s.ok()) return s;
      if (source != "station" && source != "classroom")
        return Status::Error(kAction + std::string("source: \"source\" must be \"station\" or \"classroom\" (got \"") + source + "\")");
      if (source == "classroom" && !ctx.classroom) return Status::Error(kAction + std::string("source: sign in to the classroom server first"));
      classroom_source_ = source == "classroom";
      RefreshLists(ctx);
      return Status::Ok();
    }
    return Status::Error(kAction + std::string("unknown action \"") + action +
                         "\" (filter, open, seek, play, pause, export_video, export_png, sign_in, sign_out, source)");
  }

  void Annotate(const AppContext& ctx, json* out) const override {
    json& o = *out;
    o["sessions"] = sessions_.size();
    o["session_id"] = model_ ? model_->session.id : 0;
    o["session_uuid"] = model_ ? model_->session.uuid : "";
    o["replay_bit_identical"] = model_ ? model_->first_mismatch_tick < 0 : false;
    o["classroom"] = {{"configured", !ctx.classroom_url.empty()}, {"signed_in", ctx.classroom != nullptr},
                      {"user", ctx.classroom ? ctx.classroom_account.user : std::string()}, {"kind", ctx.classroom_kind},
                      {"source", classroom_source_ ? "classroom" : "station"}};
    o["time_s"] = time_s_;
    o["duration_s"] = model_ ? model_->duration_s() : 0.0;
    o["playing"] = playing_;
    o["speed"] = speed_;
    o["view_rect"] = Rect(view_rect_);
    json nodes = json::array();
    for (const auto& p : rod_nodes_px_) nodes.push_back({p[0], p[1]});
    o["rod_nodes_px"] = nodes;
    o["plot_rect"] = Rect(plot_.rect);
    o["plot_area"] = Rect(plot_.area);
    o["plot_points"] = plot_.points;
    o["band_n"] = model_ ? json::array({model_->band.min_n, model_->band.max_n}) : json::array();
    o["limit_n"] = model_ ? model_->band.limit_n : 0.0;
    o["events"] = model_ ? model_->events.size() : 0;
    o["exported"] = exported_;
    o["export_path"] = std::string(path_buf_);
    o["plot_y_max_n"] = plot_.y_max_n;
    o["plot_limit_above"] = plot_.limit_above;
    json xl = json::array();
    for (const auto& r : plot_.x_label_rects) xl.push_back(Rect(r));
    o["plot_x_labels"] = xl;
    o["loading"] = loader_ != nullptr;
    o["load_error"] = load_error_;
    o["export_progress"] = exporter_ ? exporter_->progress() : (exported_.empty() ? 0.0 : 1.0);
    o["export_error"] = export_error_;
    o["ticks"] = model_ ? model_->num_ticks() : 0;
    o["bytes_per_s"] = model_ ? model_->bytes_per_second() : 0.0;
  }

 private:
  // --- state changes shared by the buttons and the actions ------------------------------------

  void RefreshLists(AppContext& ctx) {
    sessions_.clear();
    trainees_.clear();
    curriculum::SessionFilter f = filter_;
    if (!f.until.empty()) f.until = NextDay(f.until);  // inclusive day
    if (!ctx.classroom) classroom_source_ = false;  // signed out on another screen
    if (classroom_source_ && ctx.classroom) {
      // Every station's sessions that the signed-in account may read (the server's rules).
      if (Status s = ctx.classroom->ListSessions(f, cohort_, &sessions_); !s.ok()) ctx.Error(s.message());
      std::reverse(sessions_.begin(), sessions_.end());
      if (Status s = ctx.classroom->ListTrainees(&trainees_); !s.ok()) ctx.Error(s.message());
      for (const curriculum::SessionRow& r : sessions_) RequestGlyphs(r.trainee + r.scenario + r.station);
      for (const curriculum::TraineeRow& t : trainees_) RequestGlyphs(t.name + t.cohort);
      return;
    }
    if (ctx.db == nullptr) return;
    if (Status s = ctx.db->ListSessions(f, &sessions_); !s.ok()) ctx.Error(s.message());
    std::reverse(sessions_.begin(), sessions_.end());  // newest first
    if (Status s = ctx.db->ListTrainees(&trainees_); !s.ok()) ctx.Error(s.message());
    for (const curriculum::SessionRow& r : sessions_) RequestGlyphs(r.trainee + r.scenario);
    for (const curriculum::TraineeRow& t : trainees_) RequestGlyphs(t.name + t.cohort);
  }

  // The default exports folder is made on first use (a folder the user typed must exist: the
  // exporter names it when it does not).
  static void EnsureExportFolder(const AppContext& ctx, const std::string& path) {
    const std::filesystem::path dir = std::filesystem::path(ctx.db_path).parent_path() / "exports";
    if (std::filesystem::path(path).parent_path() != dir) return;
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
  }

  Status Open(AppContext& ctx, std::int64_t id) {
    if (exporter_) return Status::Error(kAction + std::string("open: a video export is running; wait for it to end"));
    if (ctx.db == nullptr) return Status::Error(kAction + std::string("open: no database"));
    curriculum::SessionRow row;
    if (Status s = ctx.db->GetSession(id, &row); !s.ok()) return Status::Error(kAction + std::string("open: ") + s.message());
    // A load that is under way is cancelled (its destructor joins after the current tick).
    loader_ = std::make_unique<ReplayLoader>(ctx.db_path, id);
    load_error_.clear();
    selected_ = id;
    selected_uuid_.clear();
    playing_ = false;
    return Status::Ok();
  }

  Status OpenRemote(AppContext& ctx, const std::string& uuid) {
    if (exporter_) return Status::Error(kAction + std::string("open: a video export is running; wait for it to end"));
    if (!ctx.classroom) return Status::Error(kAction + std::string("open: not signed in to the classroom server"));
    loader_ = std::make_unique<ReplayLoader>(ctx.classroom_account, uuid);
    load_error_.clear();
    selected_ = 0;
    selected_uuid_ = uuid;
    playing_ = false;
    return Status::Ok();
  }

  // Signs in to the classroom server as `login` (a refused password is counted on the server
  // through the station's account); the list then shows the classroom's sessions.
  // Signs in to the classroom server as `login`; the list then shows the classroom's sessions.
  Status SignIn(AppContext& ctx, const std::string& login, const std::string& password) {
    if (Status s = ctx.SignIn(login, password); !s.ok()) return s;
    classroom_source_ = true;
    std::memset(password_buf_, 0, sizeof password_buf_);
    RefreshLists(ctx);
    return Status::Ok();
  }

  void SignOut(AppContext& ctx) {
    ctx.SignOut();
    classroom_source_ = false;
    RefreshLists(ctx);
  }

  void Play(double speed) {
    speed_ = speed;
    if (model_ && time_s_ >= model_->duration_s()) time_s_ = 0.0;
    playing_ = true;
  }

  Status NeedModel(const std::string& action) const {
    if (loader_) return Status::Error(kAction + action + ": the replay is still loading (wait for idle)");
    if (!model_) return Status::Error(kAction + action + ": no replay is open (open a session first)");
    return Status::Ok();
  }

  // The loader's and the exporter's progress, once per frame.
  void Poll(AppContext& ctx) {
    if (loader_ && loader_->done()) {
      if (loader_->status().ok()) {
        // The view moves to the new scene before the old one (which it showed) is freed.
        std::unique_ptr<ReplayModel> next = loader_->Take();
        if (ctx.view != nullptr) ctx.view->SetScenario(*next->scenario);
        model_ = std::move(next);
        time_s_ = 0.0;
        // The export's default: a named file in an exports folder beside the database, shown
        // with its folder (a bare "replay.mp4" went to whatever the working directory was).
        if (!path_edited_) {
          const std::string def = DefaultExportPath(ctx, model_->session);
          std::snprintf(path_buf_, sizeof path_buf_, "%s", def.c_str());
        }
        playing_ = false;
        ctx.Say(N_("Replay loaded: session"), SessionLabel(model_->session));
      } else {
        load_error_ = loader_->status().message();
        ctx.Error(load_error_);
      }
      loader_.reset();
    }
    if (model_ && playing_) {
      time_s_ += static_cast<double>(ImGui::GetIO().DeltaTime) * speed_;
      if (time_s_ >= model_->duration_s()) {
        time_s_ = model_->duration_s();
        playing_ = false;
      }
    }
    if (exporter_) {
      // A few frames per UI frame (about 30 ms of work) keep the UI drawing while it writes.
      const auto start = std::chrono::steady_clock::now();
      Status s;
      do {
        s = exporter_->Step(1);
      } while (s.ok() && !exporter_->done() &&
               std::chrono::steady_clock::now() - start < std::chrono::milliseconds(30));
      if (!s.ok()) {
        export_error_ = s.message();
        ctx.Error(s.message());
        exporter_.reset();
      } else if (exporter_->done()) {
        exported_ = exporter_->options().path;
        ctx.Say(N_("Video written:"), exported_);
        exporter_.reset();
      }
    }
  }

  // --- actions -----------------------------------------------------------------------------------

  Status ActFilter(AppContext& ctx, const json& args) {
    const std::string a = "filter";
    if (Status s = CheckKeys(a, args, {"trainee", "scenario", "since", "until", "cohort"}); !s.ok()) return s;
    std::string cohort;
    if (Status s = GetString(a, args, "cohort", false, &cohort); !s.ok()) return s;
    curriculum::SessionFilter f;
    if (Status s = GetString(a, args, "trainee", false, &f.trainee); !s.ok()) return s;
    if (Status s = GetString(a, args, "scenario", false, &f.scenario); !s.ok()) return s;
    if (Status s = GetString(a, args, "since", false, &f.since); !s.ok()) return s;
    if (Status s = GetString(a, args, "until", false, &f.until); !s.ok()) return s;
    int y, m, d;
    for (const auto& [key, value] : {std::pair<const char*, std::string>{"since", f.since}, {"until", f.until}}) {
      if (!value.empty() && !ParseDay(value, &y, &m, &d))
        return Status::Error(kAction + a + ": \"" + key + "\" must be a date YYYY-MM-DD (got \"" + value + "\")");
    }
    filter_ = f;
    cohort_ = cohort;
    std::snprintf(cohort_buf_, sizeof cohort_buf_, "%s", cohort_.c_str());
    SyncFilterInputs();
    RefreshLists(ctx);
    return Status::Ok();
  }

  Status ActOpen(AppContext& ctx, const json& args) {
    const std::string a = "open";
    if (Status s = CheckKeys(a, args, {"session"}); !s.ok()) return s;
    if (!args.is_object() || !args.contains("session")) return Status::Error(kAction + a + ": \"session\" is required");
    const json& v = args.at("session");
    std::int64_t id = 0;
    if (v.is_string() && v.get<std::string>() == "latest") {
      RefreshLists(ctx);
      if (sessions_.empty()) return Status::Error(kAction + a + ": \"latest\": no session matches the filter");
      if (sessions_.front().id == 0) return OpenRemote(ctx, sessions_.front().uuid);
      id = sessions_.front().id;
    } else if (v.is_string() && classroom_source_) {
      return OpenRemote(ctx, v.get<std::string>());  // a UUID or its first 8+ digits
    } else if (v.is_number_integer() && v.get<long long>() > 0) {
      id = v.get<std::int64_t>();
    } else {
      return Status::Error(kAction + a + ": \"session\" must be a session id (integer > 0) or \"latest\"");
    }
    return Open(ctx, id);
  }

  Status ReadExportArgs(const std::string& a, const json& args, VideoExportOptions* o) {
    if (Status s = GetString(a, args, "path", true, &o->path); !s.ok()) return s;
    if (Status s = GetInt(a, args, "width", &o->width); !s.ok()) return s;
    if (Status s = GetInt(a, args, "height", &o->height); !s.ok()) return s;
    return Status::Ok();
  }

  Status ActExportVideo(AppContext& ctx, const json& args) {
    const std::string a = "export_video";
    if (Status s = CheckKeys(a, args, {"path", "fps", "format", "width", "height", "speed"}); !s.ok()) return s;
    VideoExportOptions o;
    if (Status s = ReadExportArgs(a, args, &o); !s.ok()) return s;
    if (Status s = GetNumber(a, args, "fps", false, &o.fps); !s.ok()) return s;
    if (Status s = GetNumber(a, args, "speed", false, &o.speed); !s.ok()) return s;
    if (Status s = GetString(a, args, "format", false, &o.format); !s.ok()) return s;
    return StartExport(ctx, o);
  }

  Status StartExport(AppContext& ctx, const VideoExportOptions& o) {
    if (Status s = NeedModel("export_video"); !s.ok()) return s;
    if (exporter_) return Status::Error(kAction + std::string("export_video: an export is already running"));
    export_error_.clear();
    EnsureExportFolder(ctx, o.path);
    std::unique_ptr<VideoExporter> e;
    if (Status s = VideoExporter::Start(*model_, ctx.view, o, &e); !s.ok()) {
      export_error_ = s.message();
      return s;
    }
    playing_ = false;
    exporter_ = std::move(e);
    return Status::Ok();
  }

  Status ActExportPng(AppContext& ctx, const json& args) {
    const std::string a = "export_png";
    if (Status s = CheckKeys(a, args, {"path", "width", "height"}); !s.ok()) return s;
    VideoExportOptions o;
    if (Status s = ReadExportArgs(a, args, &o); !s.ok()) return s;
    return SavePng(ctx, o.path, o.width, o.height);
  }

  Status SavePng(AppContext& ctx, const std::string& path, int width, int height) {
    if (Status s = NeedModel("export_png"); !s.ok()) return s;
    export_error_.clear();
    EnsureExportFolder(ctx, path);
    if (Status s = ExportPng(*model_, ctx.view, time_s_, width, height, path); !s.ok()) {
      export_error_ = s.message();
      return s;
    }
    exported_ = path;
    ctx.Say(N_("Screenshot written:"), path);
    return Status::Ok();
  }

  // --- drawing -----------------------------------------------------------------------------------

  void SyncFilterInputs() {
    std::snprintf(since_buf_, sizeof since_buf_, "%s", filter_.since.c_str());
    std::snprintf(until_buf_, sizeof until_buf_, "%s", filter_.until.c_str());
  }

  // The classroom server: sign in, and choose whose sessions the list shows.
  void DrawClassroom(AppContext& ctx, bool* changed) {
    if (ctx.classroom_url.empty()) return;
    if (!ImGui::CollapsingHeader(_("Classroom server"), ImGuiTreeNodeFlags_DefaultOpen)) return;
    if (!ctx.classroom) {
      ImGui::SetNextItemWidth(ImGui::GetContentRegionAvail().x * 0.5f);
      ImGui::InputText(_("Login"), login_buf_, sizeof login_buf_);
      ImGui::SetNextItemWidth(ImGui::GetContentRegionAvail().x * 0.5f);
      const bool enter = ImGui::InputText(_("Password"), password_buf_, sizeof password_buf_,
                                          ImGuiInputTextFlags_Password | ImGuiInputTextFlags_EnterReturnsTrue);
      ImGui::SameLine();
      if (ImGui::Button(_("Sign in")) || enter) {
        if (Status s = SignIn(ctx, login_buf_, password_buf_); !s.ok()) ctx.Error(s.message());
        else ctx.Say(N_("Signed in as"), ctx.classroom_account.user);
      }
      return;
    }
    ImGui::TextWrapped("%s %s (%s)", _("Signed in as"), ctx.classroom_account.user.c_str(), KindLabel(ctx.classroom_kind));
    ImGui::SameLine();
    if (ImGui::SmallButton(_("Sign out"))) SignOut(ctx);
    if (!ctx.classroom) return;
    if (ImGui::RadioButton(_("This station"), !classroom_source_)) classroom_source_ = false, *changed = true;
    ImGui::SameLine();
    if (ImGui::RadioButton(_("Classroom"), classroom_source_)) classroom_source_ = true, *changed = true;
    if (classroom_source_) {
      ImGui::SetNextItemWidth(ImGui::GetContentRegionAvail().x * 0.4f);
      if (ImGui::InputText(_("Cohort"), cohort_buf_, sizeof cohort_buf_)) cohort_ = cohort_buf_, *changed = true;
    }
    ImGui::Separator();
  }

  static const char* KindLabel(const std::string& kind) {
    if (kind == "trainee") return _("trainee");
    if (kind == "instructor") return _("instructor");
    if (kind == "admin") return _("administrator");
    if (kind == "station") return _("station");
    if (kind == "owner") return _("owner");
    return _("no account");
  }

  void DrawList(AppContext& ctx) {
    bool changed = false;
    DrawClassroom(ctx, &changed);
    // Filters: trainee and scenario from what exists, dates typed.
    const std::string any = _("(any)");
    ImGui::SetNextItemWidth(ImGui::GetContentRegionAvail().x * 0.6f);
    if (ImGui::BeginCombo(_("Trainee"), filter_.trainee.empty() ? any.c_str() : filter_.trainee.c_str())) {
      if (ImGui::Selectable(any.c_str(), filter_.trainee.empty())) filter_.trainee.clear(), changed = true;
      for (const curriculum::TraineeRow& t : trainees_)
        if (ImGui::Selectable(t.name.c_str(), filter_.trainee == t.name)) filter_.trainee = t.name, changed = true;
      ImGui::EndCombo();
    }
    ImGui::SetNextItemWidth(ImGui::GetContentRegionAvail().x * 0.6f);
    if (ImGui::BeginCombo(_("Scenario"), filter_.scenario.empty() ? any.c_str() : filter_.scenario.c_str())) {
      if (ImGui::Selectable(any.c_str(), filter_.scenario.empty())) filter_.scenario.clear(), changed = true;
      for (const ScenarioEntry& e : ctx.scenarios)
        if (ImGui::Selectable(e.name.c_str(), filter_.scenario == e.name)) filter_.scenario = e.name, changed = true;
      ImGui::EndCombo();
    }
    int y, m, d;
    ImGui::SetNextItemWidth(ImGui::GetFontSize() * 6.5f);
    if (ImGui::InputTextWithHint(_("From"), "YYYY-MM-DD", since_buf_, sizeof since_buf_)) {
      const std::string v = since_buf_;
      if (v.empty() || ParseDay(v, &y, &m, &d)) filter_.since = v, changed = true;
    }
    ImGui::SameLine();
    ImGui::SetNextItemWidth(ImGui::GetFontSize() * 6.5f);
    if (ImGui::InputTextWithHint(_("To"), "YYYY-MM-DD", until_buf_, sizeof until_buf_)) {
      const std::string v = until_buf_;
      if (v.empty() || ParseDay(v, &y, &m, &d)) filter_.until = v, changed = true;
    }
    const bool bad_since = since_buf_[0] != 0 && !ParseDay(since_buf_, &y, &m, &d);
    const bool bad_until = until_buf_[0] != 0 && !ParseDay(until_buf_, &y, &m, &d);
    if (bad_since || bad_until) ImGui::TextColored(ImVec4(1, 0.4f, 0.3f, 1), "%s", _("Dates are YYYY-MM-DD (UTC)."));
    ImGui::SameLine();
    if (ImGui::SmallButton(_("Refresh"))) changed = true;
    if (changed) RefreshLists(ctx);
    ImGui::Text("%s: %d", _("Sessions"), static_cast<int>(sessions_.size()));
    // The list, newest first; a click opens the replay.
    const ImGuiTableFlags tf = ImGuiTableFlags_RowBg | ImGuiTableFlags_BordersInnerV | ImGuiTableFlags_ScrollY |
                               ImGuiTableFlags_SizingStretchProp;
    const bool remote = classroom_source_ && ctx.classroom;
    if (ImGui::BeginTable("sessions", 5, tf, ImVec2(0, 0))) {
      ImGui::TableSetupScrollFreeze(0, 1);
      // Weights by what the columns hold (a date, names, a number, a status word), so that no
      // column's text is cut in any language at 1280x800 (issue 15, item 15).
      ImGui::TableSetupColumn(_("Date (UTC)"), ImGuiTableColumnFlags_WidthStretch, 1.55f);
      ImGui::TableSetupColumn(_("Trainee"), ImGuiTableColumnFlags_WidthStretch, 1.1f);
      ImGui::TableSetupColumn(_("Scenario"), ImGuiTableColumnFlags_WidthStretch, 1.6f);
      ImGui::TableSetupColumn(_("Score"), ImGuiTableColumnFlags_WidthStretch, 0.7f);
      ImGui::TableSetupColumn(_("Status"), ImGuiTableColumnFlags_WidthStretch, 1.1f);
      ImGui::TableHeadersRow();
      for (const curriculum::SessionRow& r : sessions_) {
        ImGui::TableNextRow();
        ImGui::TableNextColumn();
        if (r.id > 0) ImGui::PushID(static_cast<int>(r.id));
        else ImGui::PushID(r.uuid.c_str());
        const std::string when = ShortTime(r.started);
        const bool selected = r.id > 0 ? selected_ == r.id : (!selected_uuid_.empty() && selected_uuid_ == r.uuid);
        if (ImGui::Selectable(when.c_str(), selected,
                              ImGuiSelectableFlags_SpanAllColumns | ImGuiSelectableFlags_AllowItemOverlap) &&
            !exporter_) {
          if (Status s = r.id > 0 ? Open(ctx, r.id) : OpenRemote(ctx, r.uuid); !s.ok()) ctx.Error(s.message());
        }
        // A classroom session's station, on hover (a sixth column would cut the date at 1280x800).
        if (remote && ImGui::IsItemHovered()) ImGui::SetTooltip("%s: %s", _("Station"), r.station.c_str());
        ImGui::PopID();
        ImGui::TableNextColumn();
        ImGui::TextWrapped("%s", r.trainee.c_str());  // a long name wraps in its column
        ImGui::TableNextColumn();
        ImGui::TextWrapped("%s", r.scenario.c_str());
        ImGui::TableNextColumn();
        if (r.has_score) {
          ImGui::Text("%s%s", LocalNumber(r.total, 1).c_str(), r.trustworthy ? "" : " *");  // as the result shows it
          if (!r.trustworthy && ImGui::IsItemHovered()) ImGui::SetTooltip("%s", _("Not trustworthy: see the quality stamp"));
        } else {
          ImGui::TextDisabled("-");
        }
        ImGui::TableNextColumn();
        ImGui::TextWrapped("%s", StatusLabel(r.status));
      }
      ImGui::EndTable();
    }
  }

  void DrawReplay(AppContext& ctx) {
    if (loader_) {
      ImGui::Text("%s %s ...", _("Loading session"),
                  loader_->session_id() > 0 ? std::to_string(loader_->session_id()).c_str() : loader_->uuid().substr(0, 8).c_str());
      ImGui::ProgressBar(static_cast<float>(loader_->progress()), ImVec2(-1, 0));
    }
    if (!load_error_.empty()) ImGui::TextColored(ImVec4(1, 0.4f, 0.3f, 1), "%s", load_error_.c_str());
    if (!model_) {
      view_rect_ = {0, 0, 0, 0};
      plot_ = ForcePlotResult();
      rod_nodes_px_.clear();
      if (!loader_) ImGui::TextDisabled("%s", _("Choose a session on the left to replay it."));
      return;
    }
    const ReplayModel& m = *model_;
    ImGui::Text("%s %s: %s, %s, %s%s", _("Session"), SessionLabel(m.session).c_str(), m.session.trainee.c_str(),
                m.session.scenario.c_str(), ShortTime(m.session.started).c_str(),
                m.session.station.empty() ? "" : (std::string(" (") + _("Station") + ": " + m.session.station + ")").c_str());
    const float avail_w = ImGui::GetContentRegionAvail().x;
    const float avail_h = ImGui::GetContentRegionAvail().y;
    const float plot_h = std::max(120.0f, avail_h * 0.22f);
    const float lower_h = std::max(150.0f, avail_h * 0.2f);
    const float controls_h = ImGui::GetFrameHeightWithSpacing() * 1.2f;
    const float view_h = std::max(120.0f, avail_h - plot_h - lower_h - controls_h - ImGui::GetStyle().ItemSpacing.y * 6);
    const std::int64_t tick = m.TickAt(time_s_);
    // 1. The 3D view at the playhead, and its rod nodes on screen.
    rod_nodes_px_.clear();
    if (ctx.view != nullptr) {
      const ViewFrame frame = m.FrameAt(tick);
      ctx.view->Render(frame, std::max(1, static_cast<int>(avail_w)), std::max(1, static_cast<int>(view_h)));
      ctx.view->DrawImGui(avail_w, view_h);
      view_rect_ = ctx.view->image_rect();
      const int rw = ctx.view->width(), rh = ctx.view->height();
      if (rw > 0 && rh > 0) {
        for (int n = 0; n < frame.rod.num_nodes && frame.has_rod; ++n) {
          if (auto p = ctx.view->Project(frame.rod.node_position_m[static_cast<std::size_t>(n)])) {
            rod_nodes_px_.push_back({static_cast<float>(view_rect_[0] + p->x() * view_rect_[2] / rw),
                                     static_cast<float>(view_rect_[1] + p->y() * view_rect_[3] / rh)});
          }
        }
      }
    } else {
      ImGui::Dummy(ImVec2(avail_w, view_h));
    }
    // 2. Play / pause, speed, timeline.
    if (ImGui::Button(playing_ ? _("Pause") : _("Play"))) {
      if (playing_) playing_ = false;
      else Play(speed_);
    }
    ImGui::SameLine();
    static const double kSpeeds[] = {0.25, 0.5, 1.0, 2.0, 4.0};
    char speed_label[16];
    std::snprintf(speed_label, sizeof speed_label, "%gx", speed_);
    ImGui::SetNextItemWidth(ImGui::GetFontSize() * 4.5f);
    if (ImGui::BeginCombo("##speed", speed_label)) {
      for (double s : kSpeeds) {
        char l[16];
        std::snprintf(l, sizeof l, "%gx", s);
        if (ImGui::Selectable(l, s == speed_)) speed_ = s;
      }
      ImGui::EndCombo();
    }
    ImGui::SameLine();
    double t = time_s_;
    const double t0 = 0.0, t1 = m.duration_s();
    ImGui::SetNextItemWidth(-ImGui::GetFontSize() * 7.0f);
    if (ImGui::SliderScalar("##timeline", ImGuiDataType_Double, &t, &t0, &t1, "%.3f s")) time_s_ = std::clamp(t, t0, t1);
    ImGui::SameLine();
    ImGui::Text("/ %s s", LocalNumber(t1, 2).c_str());
    // 3. The force plot, synchronized; a click seeks.
    ForcePlotInput in = UniformForceInput(m.force_magnitude_n, m.rate_hz);
    in.band_min_n = m.band.min_n;
    in.band_max_n = m.band.max_n;
    in.limit_n = m.band.limit_n;
    in.playhead_s = m.TimeOf(tick);
    for (const curriculum::EventRow& e : m.events) {
      if (e.kind == "safety_event" && !SafetyEventIsShown(e.detail)) continue;
      ForcePlotMarker mk;
      mk.time_s = e.time_s;
      mk.color = EventColor(e.kind);
      mk.label = std::string(EventLabel(e.kind)) + (e.detail.empty() ? "" : ": " + EventDetailText(e.kind, e.detail));
      in.markers.push_back(std::move(mk));
    }
    plot_ = DrawForcePlot("force", in, avail_w, plot_h);
    if (plot_.clicked) time_s_ = plot_.clicked_time_s;
    // 4. Events (a click seeks) and export.
    if (ImGui::BeginTable("lower", 2, ImGuiTableFlags_SizingStretchProp, ImVec2(0, lower_h))) {
      ImGui::TableSetupColumn("events", ImGuiTableColumnFlags_WidthStretch, 0.55f);
      ImGui::TableSetupColumn("export", ImGuiTableColumnFlags_WidthStretch, 0.45f);
      ImGui::TableNextColumn();
      DrawEvents(m);
      ImGui::TableNextColumn();
      DrawExport(ctx);
      ImGui::EndTable();
    }
  }

  void DrawEvents(const ReplayModel& m) {
    const auto shown = std::count_if(m.events.begin(), m.events.end(), [](const curriculum::EventRow& e) {
      return e.kind != "safety_event" || SafetyEventIsShown(e.detail);
    });
    ImGui::Text("%s: %d", _("Events"), static_cast<int>(shown));
    // Long event texts (a German safety event) scroll sideways rather than being cut.
    if (ImGui::BeginChild("events", ImVec2(0, 0), true, ImGuiWindowFlags_HorizontalScrollbar)) {
      for (std::size_t i = 0; i < m.events.size(); ++i) {
        const curriculum::EventRow& e = m.events[i];
        if (e.kind == "safety_event" && !SafetyEventIsShown(e.detail)) continue;  // the program's own ramps
        ImGui::PushID(static_cast<int>(i));
        char when[32];
        std::snprintf(when, sizeof when, "%8.3f s", e.time_s);
        ImGui::PushStyleColor(ImGuiCol_Text, ImGui::ColorConvertU32ToFloat4(EventColor(e.kind)));
        const std::string label = std::string(when) + "  " + EventLabel(e.kind) + (e.detail.empty() ? "" : "  " + EventDetailText(e.kind, e.detail));
        if (ImGui::Selectable(label.c_str(), std::abs(e.time_s - time_s_) < 0.5 / m.rate_hz)) time_s_ = e.time_s;
        ImGui::PopStyleColor();
        ImGui::PopID();
      }
    }
    ImGui::EndChild();
  }

  void DrawExport(AppContext& ctx) {
    ImGui::TextUnformatted(_("Export"));
    ImGui::SetNextItemWidth(-1);
    if (ImGui::InputTextWithHint("##path", _("file path (.avi, .mp4 or .png)"), path_buf_, sizeof path_buf_)) path_edited_ = true;
    RequestGlyphs(path_buf_);
    {
      const std::string folder = std::filesystem::path(path_buf_).parent_path().string();
      ImGui::PushStyleColor(ImGuiCol_Text, ImGui::GetStyle().Colors[ImGuiCol_TextDisabled]);
      ImGui::TextWrapped("%s: %s", _("Folder"), folder.empty() ? _("(the current folder)") : folder.c_str());  // a long path wraps
      ImGui::PopStyleColor();
    }
    ImGui::SetNextItemWidth(ImGui::GetFontSize() * 5);
    ImGui::InputDouble(_("fps"), &export_fps_, 0, 0, "%.0f");
    ImGui::SameLine();
    ImGui::SetNextItemWidth(ImGui::GetFontSize() * 5);
    ImGui::InputDouble(_("speed"), &export_speed_, 0, 0, "%.2f");
    ImGui::BeginDisabled(exporter_ != nullptr);
    if (ImGui::Button(_("Export video"))) {
      VideoExportOptions o;
      o.path = path_buf_;
      o.fps = export_fps_;
      o.speed = export_speed_;
      if (Status s = StartExport(ctx, o); !s.ok()) ctx.Error(s.message());
    }
    ImGui::SameLine();
    if (ImGui::Button(_("Save PNG"))) {
      if (Status s = SavePng(ctx, path_buf_, 960, 540); !s.ok()) ctx.Error(s.message());
    }
    ImGui::EndDisabled();
    if (exporter_) {
      ImGui::ProgressBar(static_cast<float>(exporter_->progress()), ImVec2(-1, 0));
      if (ImGui::SmallButton(_("Cancel"))) {
        exporter_->Cancel();
        exporter_.reset();
        ctx.Say(N_("Export cancelled"));
      }
    } else if (!export_error_.empty()) {
      ImGui::TextColored(ImVec4(1, 0.4f, 0.3f, 1), "%s", export_error_.c_str());
    } else if (!exported_.empty()) {
      ImGui::PushStyleColor(ImGuiCol_Text, ImGui::GetStyle().Colors[ImGuiCol_TextDisabled]);
      ImGui::TextWrapped("%s %s", _("Written:"), exported_.c_str());
      ImGui::PopStyleColor();
    }
  }

  curriculum::SessionFilter filter_;
  char since_buf_[16] = "";
  char until_buf_[16] = "";
  std::vector<curriculum::SessionRow> sessions_;
  std::vector<curriculum::TraineeRow> trainees_;
  std::int64_t selected_ = 0;
  std::string selected_uuid_;           // a session of the classroom server
  bool classroom_source_ = false;       // the list shows the classroom server's sessions
  std::string cohort_;
  char login_buf_[64] = "";
  char password_buf_[128] = "";
  char cohort_buf_[101] = "";
  std::unique_ptr<ReplayLoader> loader_;
  std::string load_error_;
  std::unique_ptr<ReplayModel> model_;
  double time_s_ = 0.0;
  double speed_ = 1.0;
  bool playing_ = false;
  std::unique_ptr<VideoExporter> exporter_;
  std::string exported_, export_error_;
  char path_buf_[512] = "replay.mp4";
  bool path_edited_ = false;  // the user typed a path: a newly opened replay keeps it
  double export_fps_ = 30.0, export_speed_ = 1.0;
  std::array<float, 4> view_rect_{};
  std::vector<std::array<float, 2>> rod_nodes_px_;
  ForcePlotResult plot_;
};

}  // namespace

std::unique_ptr<Screen> MakeReviewScreen() { return std::make_unique<ReviewScreen>(); }

}  // namespace pliant::app::gui
