// The instructor screen (instructor_screen.h): the scenario editor and the speed/accuracy panel.
//
// [SECTION] Worker job
// [SECTION] Screen state
// [SECTION] Actions
// [SECTION] Drawing
// [SECTION] Annotations

#include "instructor_screen.h"

#include <imgui.h>

#include <algorithm>
#include <array>
#include <optional>
#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "../app_paths.h"
#include "app_context.h"
#include "fonts.h"
#include "i18n.h"
#include "labels.h"
#include "live_session.h"
#include "pliant/core/instrument_preset.h"
#include "pliant/haptics/stylus_script.h"
#include "scenario_editor.h"
#include "screen.h"
#include "speed_accuracy.h"
#include "view3d.h"
#include "virtual_stylus.h"

namespace pliant::app::gui {
namespace {

// A parser message without its "file.json:LINE: " prefix.
std::string WithoutSource(const std::string& message) {
  const std::size_t json = message.find(".json:");
  if (json == std::string::npos) return message;
  std::size_t k = json + 6;
  while (k < message.size() && message[k] >= '0' && message[k] <= '9') ++k;
  if (k + 1 < message.size() && message[k] == ':' && message[k + 1] == ' ') return message.substr(k + 2);
  return message;
}

// A zone shape in words.
const char* ShapeLabel(curriculum::ZoneShape shape) {
  switch (shape) {
    case curriculum::ZoneShape::kSphere: return _("sphere");
    case curriculum::ZoneShape::kSurface: return _("surface");
    case curriculum::ZoneShape::kBox: return _("box");
    case curriculum::ZoneShape::kTube: return _("tube");
  }
  return "";
}

namespace fs = std::filesystem;
using core::Status;

// ---- [SECTION] Worker job -----------------------------------------------------------------------

// One slow step on a worker thread. The UI thread polls finished() and then runs the step's
// completion (which may touch the AppContext); the work itself touches only what it was given.
class Job {
 public:
  Job(std::string mode, std::function<Status(Job&)> work) : mode_(std::move(mode)) {
    thread_ = std::thread([this, work = std::move(work)]() {
      Status s = Status::Error("job: not run");
      try {
        s = work(*this);
      } catch (const std::exception& e) {
        s = Status::Error(mode_ + ": " + e.what());
      }
      status_ = s;
      finished_.store(true);
    });
  }
  ~Job() {
    cancel_.store(true);
    if (thread_.joinable()) thread_.join();
  }
  bool finished() const { return finished_.load(); }
  const Status& status() const { return status_; }  // after finished()
  const std::string& mode() const { return mode_; }
  void set_progress(double f) { progress_.store(f); }
  double progress() const { return progress_.load(); }
  void set_stage(const std::string& s) {
    std::lock_guard<std::mutex> lock(mutex_);
    stage_ = s;
  }
  std::string stage() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return stage_;
  }
  const std::atomic<bool>* cancel() const { return &cancel_; }

 private:
  std::string mode_;
  std::thread thread_;
  std::atomic<bool> finished_{false};
  std::atomic<bool> cancel_{false};
  std::atomic<double> progress_{0.0};
  mutable std::mutex mutex_;
  std::string stage_;
  Status status_;
};

const char* ModelName(core::ToolModelKind k) {
  return k == core::ToolModelKind::kCorotational ? "corotational" : "linear";
}

nlohmann::json OptionJson(const ModelOption& o) {
  return {{"elements", o.elements}, {"model", ModelName(o.model)}, {"refactor_every", o.refactor_every},
          {"collide_every", o.collide_every}, {"newton_iterations", o.newton_iterations}};
}

// A finite number, or null (JSON has no infinity).
nlohmann::json FiniteJson(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

// ---- [SECTION] Screen state ---------------------------------------------------------------------

class InstructorScreen final : public Screen {
 public:
  const char* id() const override { return "instructor"; }
  const char* title() const override { return _("Instructor"); }
  void Enter(AppContext& ctx) override { ShowScenario(ctx); }
  void Draw(AppContext& ctx) override;
  Status Act(AppContext& ctx, const std::string& action, const nlohmann::json& args) override;
  bool Busy(const AppContext&) const override { return job_ != nullptr && !job_->finished(); }
  void Annotate(const AppContext& ctx, nlohmann::json* out) const override;

 private:
  void Poll(AppContext& ctx);
  Status StartJob(const std::string& mode, std::function<Status(Job&)> work,
                  std::function<void(AppContext&, const Status&)> done);
  Status StartValidate(const std::string& mode);
  void ShowScenario(AppContext& ctx);
  void HighlightZone(AppContext& ctx, int index);
  Status AddZoneAt(AppContext& ctx, bool target, curriculum::ZoneShape shape,
                   const ZonePlacement& at, double radius_m);
  std::optional<ZonePlacement> PickAt(const AppContext& ctx, double x_px, double y_px) const;
  void StopPreview();
  void DrawEditor(AppContext& ctx);
  void DrawEditorBody(AppContext& ctx);
  void DrawView(AppContext& ctx, float w, float h);
  void DrawSpeedAccuracy(AppContext& ctx);
  // The scene's option now: the editor's model, elements and refactor interval, with the
  // collision interval and Newton iterations of the last validated scene (the editor sets neither).
  ModelOption CurrentOption() const {
    ModelOption o = editor_->CurrentModelOption();
    o.collide_every = editor_->spec().scene.simulation.collide_every;
    o.newton_iterations = editor_->spec().scene.simulation.newton_iterations;
    return app::Normalized(o);
  }

  std::unique_ptr<ScenarioEditor> editor_ = std::make_unique<ScenarioEditor>();
  std::unique_ptr<Job> job_;
  std::function<void(AppContext&, const Status&)> job_done_;
  std::shared_ptr<const curriculum::LoadedScenario> shown_;  // what the view shows
  bool shown_dirty_ = false;
  std::string validation_;   // "" | "ok" | the parser's message
  std::string saved_path_;
  double bake_progress_ = 0.0;
  bool has_table_ = false;
  SpeedAccuracyResult table_;
  std::string table_error_;
  std::unique_ptr<LiveSession> preview_;
  std::string preview_force_text_;  // what the preview's force bar says (facts)
  std::string import_error_;        // the last mesh import's failure, shown in its form
  bool form_occlusal_up_ = false;
  float form_rotate_deg_[3] = {0.0f, 0.0f, 0.0f};
  std::unique_ptr<MeshInspection> inspection_;  // the last "Check size and orientation"
  std::string inspection_file_;
  const View3D* view_ = nullptr;  // the view the last frame drew into (annotations project with it)
  VirtualStylus stylus_;
  int highlight_object_ = -1;
  std::vector<int> highlight_;
  // New-scenario form and zone tool.
  char form_name_[65] = "my_scenario";
  char form_mesh_[512] = "";
  int form_units_ = 1;  // mm
  int form_instrument_ = 0;
  bool place_target_ = true;
  bool place_surface_ = false;
  float place_radius_mm_ = 1.0f;
  char save_as_[65] = "";
  std::array<float, 4> view_rect_{0, 0, 0, 0};
  std::array<float, 4> table_rect_{0, 0, 0, 0};
  std::array<float, 4> plot_rect_{0, 0, 0, 0};
};

void InstructorScreen::Poll(AppContext& ctx) {
  if (job_ == nullptr || !job_->finished()) return;
  const Status st = job_->status();
  auto done = std::move(job_done_);
  job_.reset();
  if (done) done(ctx, st);
  if (!st.ok()) ctx.Error(st.message());
}

Status InstructorScreen::StartJob(const std::string& mode, std::function<Status(Job&)> work,
                                  std::function<void(AppContext&, const Status&)> done) {
  if (job_ != nullptr) {
    return Status::Error("instructor: \"" + job_->mode() + "\" is still running (wait for idle)");
  }
  job_done_ = std::move(done);
  job_ = std::make_unique<Job>(mode, std::move(work));
  return Status::Ok();
}

// Validates on the worker; the loaded scenario (also a scene-only one after a failed parse) is
// shown when done.
Status InstructorScreen::StartValidate(const std::string& mode) {
  ScenarioEditor* editor = editor_.get();
  return StartJob(
      mode, [editor](Job&) { editor->Validate(); return Status::Ok(); },
      [this](AppContext& ctx, const Status&) {
        validation_ = editor_->validation().ok() ? (editor_->validated() ? "ok" : "")
                                                 : editor_->validation().message();
        if (auto loaded = editor_->TakeLoaded()) {
          shown_ = std::move(loaded);
          shown_dirty_ = true;
        }
        ShowScenario(ctx);
      });
}

void InstructorScreen::ShowScenario(AppContext& ctx) {
  if (ctx.view == nullptr) return;
  if (shown_ == nullptr) {
    ctx.view->Clear();
    return;
  }
  // The view keeps a reference: shown_ stays alive until the next SetScenario.
  ctx.view->SetScenario(*shown_);
  ctx.view->SetHighlight(highlight_object_, highlight_);
  shown_dirty_ = false;
}

void InstructorScreen::HighlightZone(AppContext& ctx, int index) {
  editor_->ZoneTriangles(index, &highlight_object_, &highlight_);
  if (ctx.view != nullptr) ctx.view->SetHighlight(highlight_object_, highlight_);
}

void InstructorScreen::StopPreview() { preview_.reset(); }

std::optional<ZonePlacement> InstructorScreen::PickAt(const AppContext& ctx, double x_px,
                                                      double y_px) const {
  if (ctx.view == nullptr) return std::nullopt;
  const std::optional<SurfaceHit> hit = ctx.view->Pick(x_px, y_px);
  if (!hit || hit->object < 0) return std::nullopt;
  ZonePlacement at;
  at.object = hit->object;
  at.triangle = hit->triangle;
  at.point_m = hit->point_m;
  return at;
}

Status InstructorScreen::AddZoneAt(AppContext& ctx, bool target, curriculum::ZoneShape shape,
                                   const ZonePlacement& at, double radius_m) {
  if (Status s = editor_->AddZone(target, shape, at, radius_m); !s.ok()) return s;
  validation_.clear();
  // Drawn at once, target green and forbidden red (issue 15, item 7: a zone added was listed but
  // not shown until the scenario was validated again).
  if (ctx.view != nullptr && shown_ != nullptr) ctx.view->ShowZonesOf(editor_->spec());
  HighlightZone(ctx, target ? static_cast<int>(editor_->spec().targets.size()) - 1
                            : editor_->zone_count() - 1);
  return Status::Ok();
}

// ---- [SECTION] Actions --------------------------------------------------------------------------

Status ArgError(const std::string& action, const std::string& arg, const std::string& rule) {
  return Status::Error("instructor: " + action + ": \"" + arg + "\" " + rule);
}

bool ReadPoint(const nlohmann::json& j, int n, double* out) {
  if (!j.is_array() || static_cast<int>(j.size()) != n) return false;
  for (int i = 0; i < n; ++i) {
    if (!j[static_cast<size_t>(i)].is_number()) return false;
    out[i] = j[static_cast<size_t>(i)].get<double>();
    if (!std::isfinite(out[i])) return false;
  }
  return true;
}

Status CheckKeys(const std::string& action, const nlohmann::json& args,
                 std::initializer_list<const char*> allowed) {
  if (args.is_null()) return Status::Ok();
  if (!args.is_object()) return Status::Error("instructor: " + action + ": args must be an object");
  for (auto it = args.begin(); it != args.end(); ++it) {
    bool ok = false;
    for (const char* k : allowed) ok = ok || it.key() == k;
    if (!ok) {
      std::string list;
      for (const char* k : allowed) list += (list.empty() ? "" : ", ") + std::string(k);
      return ArgError(action, it.key(), "is not an argument (arguments: " +
                                            (list.empty() ? std::string("none") : list) + ")");
    }
  }
  return Status::Ok();
}

Status InstructorScreen::Act(AppContext& ctx, const std::string& action, const nlohmann::json& args) {
  Poll(ctx);
  if (job_ != nullptr) {
    return Status::Error("instructor: " + action + ": \"" + job_->mode() +
                         "\" is still running (wait for idle first)");
  }
  const auto str = [&](const char* key, std::string* out, bool required) -> Status {
    if (!args.is_object() || !args.contains(key)) {
      return required ? ArgError(action, key, "is required") : Status::Ok();
    }
    if (!args[key].is_string()) return ArgError(action, key, "must be a string");
    *out = args[key].get<std::string>();
    return Status::Ok();
  };
  // The orientation arguments of new_scenario and inspect_mesh.
  auto orientation_args = [&](MeshOrientation* o) -> Status {
    if (args.contains("occlusal_up")) {
      if (!args["occlusal_up"].is_boolean()) return ArgError(action, "occlusal_up", "must be true or false");
      o->occlusal_up = args["occlusal_up"].get<bool>();
    }
    if (args.contains("rotate_deg")) {
      double r[3];
      if (!ReadPoint(args["rotate_deg"], 3, r)) return ArgError(action, "rotate_deg", "must be [x, y, z] (degrees)");
      o->rotate_deg = Eigen::Vector3d(r[0], r[1], r[2]);
    }
    return Status::Ok();
  };
  if (action == "inspect_mesh") {
    if (Status s = CheckKeys(action, args, {"mesh", "units", "occlusal_up", "rotate_deg"}); !s.ok()) return s;
    std::string mesh, units;
    for (Status s : {str("mesh", &mesh, true), str("units", &units, false)}) {
      if (!s.ok()) return s;
    }
    MeshOrientation o;
    if (Status s = orientation_args(&o); !s.ok()) return s;
    auto result = std::make_shared<MeshInspection>();
    return StartJob(
        "inspecting", [mesh, units, o, result](Job&) { return InspectMesh(mesh, units, o, result.get()); },
        [this, result, mesh](AppContext&, const Status& st) {
          if (!st.ok()) {
            import_error_ = st.message();
            inspection_.reset();
            return;
          }
          import_error_.clear();
          inspection_ = std::make_unique<MeshInspection>(*result);
          inspection_file_ = std::filesystem::path(mesh).filename().string();
        });
  }
  if (action == "new_scenario") {
    if (Status s = CheckKeys(action, args, {"name", "mesh", "units", "instrument", "type", "occlusal_up", "rotate_deg"});
        !s.ok()) {
      return s;
    }
    MeshOrientation orientation;
    if (Status s = orientation_args(&orientation); !s.ok()) return s;
    std::string name, mesh, units, instrument, type = "exploration";
    for (Status s : {str("name", &name, true), str("mesh", &mesh, true), str("units", &units, false),
                     str("instrument", &instrument, false), str("type", &type, false)}) {
      if (!s.ok()) return s;
    }
    const char* types[] = {"exploration", "probing", "canal", "navigation"};
    int t = -1;
    for (int i = 0; i < 4; ++i) if (type == types[i]) t = i;
    if (t < 0) return ArgError(action, "type", "must be exploration, probing, canal or navigation");
    if (!units.empty() && MeshUnitScale(units) <= 0.0) {
      return ArgError(action, "units", "must be m, mm, cm, um or in (got \"" + units + "\")");
    }
    if (ctx.FindScenario(name) != nullptr && ctx.FindScenario(name)->shipped) {
      return ArgError(action, "name", "must not be a shipped scenario's name (\"" + name + "\")");
    }
    StopPreview();
    has_table_ = false;
    saved_path_.clear();
    validation_.clear();
    bake_progress_ = 0.0;
    highlight_.clear();
    highlight_object_ = -1;
    auto fresh = std::make_shared<std::unique_ptr<ScenarioEditor>>(std::make_unique<ScenarioEditor>());
    const auto kind = static_cast<curriculum::ExerciseType>(t);
    return StartJob(
        "baking",
        [fresh, mesh, units, instrument, name, kind, orientation](Job& job) {
          core::BakedMesh baked;
          if (Status s = ImportAndBakeMesh(mesh, units, [&job](double f, const char* stage) {
                job.set_progress(0.9 * f);
                job.set_stage(stage);
              }, &baked, orientation); !s.ok()) {
            return s;
          }
          if (Status s = (*fresh)->CreateNew(name, baked, instrument, kind); !s.ok()) return s;
          job.set_stage("load");
          (*fresh)->Validate();  // loads the scene for the view (no zone yet: not valid)
          job.set_progress(1.0);
          return Status::Ok();
        },
        [this, fresh, mesh](AppContext& c, const Status& st) {
          bake_progress_ = 1.0;
          if (!st.ok()) {
            // In the import form, with the file's name (issue 15, item 11: only the status bar
            // said it, while the editor still invited an import).
            const std::string file = std::filesystem::path(mesh).filename().string();
            import_error_ = st.message().find(file) != std::string::npos ? st.message() : file + ": " + st.message();
            RequestGlyphs(import_error_);
            return;
          }
          import_error_.clear();
          editor_ = std::move(*fresh);
          validation_ = editor_->validation().ok() ? "" : editor_->validation().message();
          shown_ = editor_->TakeLoaded();
          ShowScenario(c);
          c.Say(N_("Mesh imported and baked."));
        });
  }
  if (action == "open_scenario") {
    if (Status s = CheckKeys(action, args, {"name"}); !s.ok()) return s;
    std::string name;
    if (Status s = str("name", &name, true); !s.ok()) return s;
    const ScenarioEntry* e = ctx.FindScenario(name);
    if (e == nullptr) return ArgError(action, "name", "names no scenario of the catalogue (\"" + name + "\")");
    StopPreview();
    auto fresh = std::make_unique<ScenarioEditor>();
    if (Status s = fresh->Open(e->path, e->shipped); !s.ok()) return s;
    editor_ = std::move(fresh);
    has_table_ = false;
    saved_path_.clear();
    validation_.clear();
    highlight_.clear();
    highlight_object_ = -1;
    return StartValidate("loading");
  }
  if (!editor_->has_scenario()) {
    const char* known[] = {"add_zone", "remove_zone", "set", "validate", "save", "save_as", "preview",
                           "stylus", "stop_preview", "measure", "choose"};
    for (const char* k : known) {
      if (action == k) return Status::Error("instructor: " + action + ": no scenario is open (new_scenario or open_scenario first)");
    }
  }
  if (action == "add_zone") {
    if (Status s = CheckKeys(action, args, {"kind", "shape", "pick_px", "at_m", "radius_m"}); !s.ok()) return s;
    std::string kind, shape = "sphere";
    if (Status s = str("kind", &kind, true); !s.ok()) return s;
    if (Status s = str("shape", &shape, false); !s.ok()) return s;
    if (kind != "target" && kind != "forbidden") return ArgError(action, "kind", "must be \"target\" or \"forbidden\"");
    if (shape != "sphere" && shape != "surface") return ArgError(action, "shape", "must be \"sphere\" or \"surface\"");
    double radius = 1e-3;
    if (args.contains("radius_m")) {
      if (!args["radius_m"].is_number() || !(args["radius_m"].get<double>() > 0.0)) {
        return ArgError(action, "radius_m", "must be a number > 0 (m)");
      }
      radius = args["radius_m"].get<double>();
    }
    if (shown_ == nullptr) return Status::Error("instructor: add_zone: the scene is not loaded");
    ZonePlacement at;
    if (args.contains("pick_px")) {
      double p[2];
      if (!ReadPoint(args["pick_px"], 2, p)) return ArgError(action, "pick_px", "must be [x, y] (ImGui px)");
      const auto picked = PickAt(ctx, p[0] - view_rect_[0], p[1] - view_rect_[1]);
      if (!picked) return ArgError(action, "pick_px", "is not on the anatomy's surface");
      at = *picked;
    } else if (args.contains("at_m")) {
      double p[3];
      if (!ReadPoint(args["at_m"], 3, p)) return ArgError(action, "at_m", "must be [x, y, z] (m)");
      if (!editor_->NearestSurface(Eigen::Vector3d(p[0], p[1], p[2]), &at)) {
        return ArgError(action, "at_m", "found no surface (the scene has no triangles)");
      }
      if (shape == "sphere") at.point_m = Eigen::Vector3d(p[0], p[1], p[2]);
    } else {
      return ArgError(action, "pick_px", "or \"at_m\" is required");
    }
    return AddZoneAt(ctx, kind == "target",
                     shape == "surface" ? curriculum::ZoneShape::kSurface : curriculum::ZoneShape::kSphere,
                     at, radius);
  }
  if (action == "remove_zone") {
    if (Status s = CheckKeys(action, args, {"index"}); !s.ok()) return s;
    if (!args.contains("index") || !args["index"].is_number_integer()) {
      return ArgError(action, "index", "must be an integer");
    }
    if (Status s = editor_->RemoveZone(args["index"].get<int>()); !s.ok()) return s;
    validation_.clear();
    highlight_.clear();
    if (ctx.view != nullptr) ctx.view->SetHighlight(-1, {});
    if (ctx.view != nullptr && shown_ != nullptr) ctx.view->ShowZonesOf(editor_->spec());
    return Status::Ok();
  }
  if (action == "set") {
    if (Status s = CheckKeys(action, args, {"field", "value"}); !s.ok()) return s;
    std::string field;
    if (Status s = str("field", &field, true); !s.ok()) return s;
    if (!args.contains("value")) return ArgError(action, "value", "is required");
    if (Status s = editor_->Set(field, args["value"]); !s.ok()) return Status::Error("instructor: " + s.message());
    validation_.clear();
    return Status::Ok();
  }
  if (action == "validate") {
    if (Status s = CheckKeys(action, args, {}); !s.ok()) return s;
    return StartValidate("validating");
  }
  if (action == "save" || action == "save_as") {
    if (Status s = CheckKeys(action, args, action == "save" ? std::initializer_list<const char*>{}
                                                            : std::initializer_list<const char*>{"name"});
        !s.ok()) {
      return s;
    }
    std::string name;
    if (action == "save_as") {
      if (Status s = str("name", &name, true); !s.ok()) return s;
    }
    const std::string target = name.empty() ? editor_->name() : name;
    if (const ScenarioEntry* e = ctx.FindScenario(target); e != nullptr && e->shipped) {
      return ArgError(action, "name", "must not be a shipped scenario's name (\"" + target +
                                          "\"; shipped scenarios are read-only: save_as a new name)");
    }
    const std::string dir = ScenarioUserDir(ctx);
    ScenarioEditor* editor = editor_.get();
    auto path = std::make_shared<std::string>();
    return StartJob(
        "saving", [editor, dir, name, path](Job&) { return editor->Save(dir, name, path.get()); },
        [this, path](AppContext& c, const Status& st) {
          validation_ = editor_->validation().ok() ? (editor_->validated() ? "ok" : "")
                                                   : editor_->validation().message();
          if (auto loaded = editor_->TakeLoaded()) {
            shown_ = std::move(loaded);
            ShowScenario(c);
          }
          if (!st.ok()) return;
          saved_path_ = *path;
          ReloadScenarios(c);
          c.Info(std::string(_("Saved")) + ": " + saved_path_);
        });
  }
  if (action == "preview") {
    if (Status s = CheckKeys(action, args, {}); !s.ok()) return s;
    if (shown_ == nullptr || !editor_->validated()) {
      return Status::Error("instructor: preview: the scenario must validate first (validation: " +
                           (validation_.empty() ? std::string("not run") : validation_) + ")");
    }
    StopPreview();
    LiveSessionOptions o;  // no db_path: a preview, nothing recorded
    o.pliant_version = ctx.pliant_version;
    o.prefer_phantom = false;
    if (Status s = LiveSession::Start(*shown_, o, &preview_); !s.ok()) {
      return Status::Error("instructor: preview: " + s.message());
    }
    stylus_.Reset(preview_->start_pose(), shown_->scene.spec.device.limits);
    return Status::Ok();
  }
  if (action == "stylus") {
    // The virtual stylus's wanted position during a preview (what a mouse drag sets).
    if (Status s = CheckKeys(action, args, {"position_m"}); !s.ok()) return s;
    if (preview_ == nullptr) return Status::Error("instructor: stylus: no preview is running (preview first)");
    const auto p = args.find("position_m");
    bool good = p != args.end() && p->is_array() && p->size() == 3;
    for (std::size_t i = 0; good && i < 3; ++i) good = (*p)[i].is_number() && std::isfinite((*p)[i].get<double>());
    if (!good) return Status::Error("instructor: stylus: \"position_m\" must be [x, y, z] in m (finite numbers)");
    core::Pose pose = stylus_.wanted();
    pose.position_m = Eigen::Vector3d((*p)[0].get<double>(), (*p)[1].get<double>(), (*p)[2].get<double>());
    stylus_.SetWanted(pose);
    return Status::Ok();
  }
  if (action == "stop_preview") {
    if (Status s = CheckKeys(action, args, {}); !s.ok()) return s;
    StopPreview();
    return Status::Ok();
  }
  if (action == "measure") {
    if (Status s = CheckKeys(action, args, {"max_ticks"}); !s.ok()) return s;
    std::int64_t max_ticks = 2000;
    if (args.contains("max_ticks")) {
      if (!args["max_ticks"].is_number_integer() || args["max_ticks"].get<std::int64_t>() < 100) {
        return ArgError(action, "max_ticks", "must be an integer >= 100");
      }
      max_ticks = args["max_ticks"].get<std::int64_t>();
    }
    if (shown_ == nullptr) return Status::Error("instructor: measure: the scene is not loaded");
    StopPreview();
    // The scenario's good script when there is one (the shipped ones), else the standard probe.
    auto script = std::make_shared<haptics::StylusScript>();
    bool has_script = false;
    const fs::path good = GoodScriptPath(editor_->name());
    std::error_code ec;
    if (fs::is_regular_file(good, ec)) {
      has_script = haptics::ParseStylusScriptFile(good.string(), script.get()).ok();
    }
    auto scenario = shown_;
    auto result = std::make_shared<SpeedAccuracyResult>();
    // The standard options for this instrument (at the scene's collision interval and Newton
    // iterations), and the scene's current one when it is not among them; the converged
    // reference is added as the last row.
    const ModelOption current = CurrentOption();
    std::vector<ModelOption> options = StandardModelOptions(MinimumElements(scenario->scene.spec.instrument.rod),
                                                            current.collide_every, current.newton_iterations);
    if (std::find(options.begin(), options.end(), current) == options.end()) options.push_back(current);
    return StartJob(
        "measuring",
        [scenario, script, has_script, result, max_ticks, options](Job& job) {
          SpeedAccuracyOptions o;
          o.options = options;
          o.script = has_script ? script.get() : nullptr;
          o.max_ticks = max_ticks;
          return MeasureSpeedAccuracy(scenario->scene, o, result.get(),
                                      [&job](double f) { job.set_progress(f); }, job.cancel());
        },
        [this, result](AppContext&, const Status& st) {
          table_ = std::move(*result);
          has_table_ = st.ok();
          table_error_ = st.ok() ? "" : st.message();
          // Without contact every option computes the free rod's zero force: all errors are 0 and
          // say nothing about accuracy.
          if (st.ok() && table_.reference_contact_ticks == 0)
            table_error_ = _("The probe made no contact: every error is 0 and says nothing. Measure more ticks.");
        });
  }
  if (action == "choose") {
    if (Status s = CheckKeys(action, args, {"row"}); !s.ok()) return s;
    if (!has_table_) return Status::Error("instructor: choose: measure first (no table)");
    if (!args.contains("row") || !args["row"].is_number_integer() || args["row"].get<int>() < 0 ||
        args["row"].get<int>() >= static_cast<int>(table_.rows.size())) {
      return ArgError(action, "row", "must be an integer in 0.." + std::to_string(table_.rows.size() - 1));
    }
    const ModelOption& chosen = table_.rows[static_cast<size_t>(args["row"].get<int>())].option;
    const ModelOption current = CurrentOption();
    if (chosen.collide_every != current.collide_every ||
        (chosen.model == core::ToolModelKind::kCorotational && chosen.newton_iterations != current.newton_iterations)) {
      return ArgError(action, "row", "names an option with another collision interval or Newton budget than the "
                                     "scene's (the reference); the editor sets elements, model and refactor_every only");
    }
    editor_->ApplyModelOption(chosen);
    return StartValidate("validating");
  }
  return Status::Error("instructor: unknown action \"" + action +
                       "\" (actions: new_scenario, inspect_mesh, open_scenario, add_zone, remove_zone, set, validate, "
                       "save, save_as, preview, stylus, stop_preview, measure, choose)");
}

// ---- [SECTION] Drawing --------------------------------------------------------------------------

void InstructorScreen::Draw(AppContext& ctx) {
  Poll(ctx);
  if (shown_dirty_) ShowScenario(ctx);
  const float left_w = std::max(340.0f, ctx.content_w * 0.32f);
  ImGui::SetNextWindowPos(ImVec2(ctx.content_x, ctx.content_y));
  ImGui::SetNextWindowSize(ImVec2(left_w, ctx.content_h));
  ImGui::Begin(_("Scenario editor"), nullptr,
               ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoResize | ImGuiWindowFlags_NoCollapse);
  if (job_ != nullptr) {
    // The editor belongs to the worker until it is done: only the progress is drawn.
    const std::string mode = job_->mode();
    ImGui::TextUnformatted(mode == "baking"       ? _("Importing and baking the mesh...")
                           : mode == "measuring"  ? _("Measuring every model option...")
                           : mode == "saving"     ? _("Saving...")
                                                  : _("Loading and validating..."));
    const double f = job_->progress();
    if (mode == "baking") bake_progress_ = f;
    ImGui::ProgressBar(static_cast<float>(f), ImVec2(-1, 0));
    const std::string stage = job_->stage();
    if (!stage.empty()) ImGui::TextDisabled("%s", stage.c_str());
  } else {
    DrawEditor(ctx);
  }
  ImGui::End();
  // The 3D view and the speed/accuracy panel on the right.
  const float right_x = ctx.content_x + left_w;
  const float right_w = ctx.content_w - left_w;
  const float panel_h = std::min(300.0f, ctx.content_h * 0.4f);
  ImGui::SetNextWindowPos(ImVec2(right_x, ctx.content_y));
  ImGui::SetNextWindowSize(ImVec2(right_w, ctx.content_h - panel_h));
  ImGui::Begin(_("Scene"), nullptr,
               ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoResize | ImGuiWindowFlags_NoCollapse);
  const ImVec2 avail = ImGui::GetContentRegionAvail();
  DrawView(ctx, std::max(16.0f, avail.x), std::max(16.0f, avail.y));
  ImGui::End();
  ImGui::SetNextWindowPos(ImVec2(right_x, ctx.content_y + ctx.content_h - panel_h));
  ImGui::SetNextWindowSize(ImVec2(right_w, panel_h));
  ImGui::Begin(_("Speed and accuracy"), nullptr,
               ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoResize | ImGuiWindowFlags_NoCollapse);
  DrawSpeedAccuracy(ctx);
  ImGui::End();
}

void InstructorScreen::DrawView(AppContext& ctx, float w, float h) {
  if (ctx.view == nullptr) return;
  ViewFrame frame;
  if (preview_ != nullptr) {
    frame.has_rod = true;
    frame.rod = preview_->shape();
    const haptics::ServoSample s = preview_->latest();
    frame.has_stylus = true;
    frame.stylus = s.pose;
    frame.handle_force_n = s.force_n;
    frame.contacts = std::min<int>(s.contacts, haptics::kMaxSampleContacts);
    frame.contact = s.contact;
    frame.has_target = true;
    frame.target = stylus_.target();
  }
  ctx.view->Render(frame, static_cast<int>(w), static_cast<int>(h));
  view_ = ctx.view;
  const bool hovered = ctx.view->DrawImGui(w, h);
  view_rect_ = ctx.view->image_rect();
  if (preview_ != nullptr) {
    stylus_.Update(ctx.view->camera(), hovered, ImGui::GetIO().DeltaTime, h);
    preview_->SetTarget(stylus_.target());
    preview_->FillServoStatus(&ctx.servo);
    if (preview_->finished()) StopPreview();
    return;
  }
  // Zone placement: a left click on the surface (not a camera drag).
  if (hovered && job_ == nullptr && editor_->has_scenario() && ImGui::IsMouseClicked(ImGuiMouseButton_Left)) {
    const ImVec2 m = ImGui::GetIO().MousePos;
    if (const auto at = PickAt(ctx, m.x - view_rect_[0], m.y - view_rect_[1])) {
      const Status s = AddZoneAt(ctx, place_target_,
                                 place_surface_ ? curriculum::ZoneShape::kSurface : curriculum::ZoneShape::kSphere,
                                 *at, place_radius_mm_ * 1e-3);
      if (!s.ok()) ctx.Error(s.message());
    }
  }
}

void InstructorScreen::DrawEditor(AppContext& ctx) {
  // Fields leave room for their longest label in the UI language (a fixed share of the panel cut
  // "Rango de fuerza (N)" at 1280x800; issue 15, item 15).
  float label_w = 0.0f;
  for (const char* msgid : {N_("Force band (N)"), N_("Force limit (N)"), N_("Time target (s)"), N_("Time limit (s)"),
                            N_("Radius (mm)"), N_("Title"), N_("Instrument"), N_("Name"), N_("Mesh file"), N_("Units")})
    label_w = std::max(label_w, ImGui::CalcTextSize(_(msgid)).x);
  const float indent = 2.0f * ImGui::GetStyle().IndentSpacing;  // fields sit up to two tree levels in
  ImGui::PushItemWidth(-(label_w + indent + ImGui::GetStyle().ItemInnerSpacing.x + 4.0f));
  DrawEditorBody(ctx);
  ImGui::PopItemWidth();
}

void InstructorScreen::DrawEditorBody(AppContext& ctx) {
  // New scenario / open.
  if (ImGui::CollapsingHeader(_("New scenario from a mesh"), editor_->has_scenario() ? 0 : ImGuiTreeNodeFlags_DefaultOpen)) {
    ImGui::InputText(_("Name"), form_name_, sizeof(form_name_));
    ImGui::InputText(_("Mesh file"), form_mesh_, sizeof(form_mesh_));
    RequestGlyphs(std::string(form_name_) + form_mesh_);  // typed text, drawn from the next frame
    const char* units[] = {"m", "mm", "cm", "um", "in"};
    ImGui::Combo(_("Units"), &form_units_, units, 5);
    const std::vector<std::string> presets = core::InstrumentPresetNames();
    if (form_instrument_ >= static_cast<int>(presets.size())) form_instrument_ = 0;
    if (!presets.empty() && ImGui::BeginCombo(_("Instrument"), presets[static_cast<size_t>(form_instrument_)].c_str())) {
      for (size_t i = 0; i < presets.size(); ++i) {
        if (ImGui::Selectable(presets[i].c_str(), static_cast<int>(i) == form_instrument_)) form_instrument_ = static_cast<int>(i);
      }
      ImGui::EndCombo();
    }
    // Orientation, and the size it gives, before the bake (issue 15, item 9).
    ImGui::Checkbox(_("Occlusal up (from the mesh's principal axes)"), &form_occlusal_up_);
    ImGui::InputFloat3(_("Rotate (deg, x y z)"), form_rotate_deg_);
    auto orientation_json = [&](nlohmann::json* a) {
      (*a)["occlusal_up"] = form_occlusal_up_;
      (*a)["rotate_deg"] = {form_rotate_deg_[0], form_rotate_deg_[1], form_rotate_deg_[2]};
    };
    if (ImGui::Button(_("Check size and orientation"))) {
      nlohmann::json a = {{"mesh", form_mesh_}, {"units", units[form_units_]}};
      orientation_json(&a);
      if (Status s = Act(ctx, "inspect_mesh", a); !s.ok()) import_error_ = s.message();
    }
    if (inspection_ != nullptr) {
      const Eigen::Vector3d e = inspection_->extent_m * 1e3;
      ImGui::TextWrapped("%s: %s x %s x %s mm (x y z, z up), %d %s", inspection_file_.c_str(), LocalNumber(e.x(), 1).c_str(),
                         LocalNumber(e.y(), 1).c_str(), LocalNumber(e.z(), 1).c_str(), inspection_->triangles, _("triangles"));
      if (!inspection_->units_warning.empty()) {
        ImGui::PushStyleColor(ImGuiCol_Text, ImVec4(1.0f, 0.65f, 0.3f, 1));
        ImGui::TextWrapped("%s (%s)", _("Check the units"), inspection_->units_warning.c_str());
        ImGui::PopStyleColor();
      }
    }
    if (ImGui::Button(_("Import and bake"))) {
      nlohmann::json a = {{"name", form_name_}, {"mesh", form_mesh_}, {"units", units[form_units_]}};
      orientation_json(&a);
      if (!presets.empty()) a["instrument"] = presets[static_cast<size_t>(form_instrument_)];
      if (Status s = Act(ctx, "new_scenario", a); !s.ok()) {
        import_error_ = s.message();
        ctx.Error(s.message());
      }
      return;
    }
    if (!import_error_.empty()) {
      ImGui::PushStyleColor(ImGuiCol_Text, ImVec4(1.0f, 0.42f, 0.35f, 1));
      ImGui::TextWrapped("%s %s", _("The mesh could not be imported:"), import_error_.c_str());
      ImGui::PopStyleColor();
    }
  }
  if (ImGui::CollapsingHeader(_("Open a scenario"))) {
    for (const ScenarioEntry& e : ctx.scenarios) {
      const std::string label = e.name + (e.shipped ? std::string(" (") + _("shipped") + ")" : std::string());
      if (ImGui::Selectable(label.c_str(), e.name == editor_->name())) {
        if (Status s = Act(ctx, "open_scenario", {{"name", e.name}}); !s.ok()) ctx.Error(s.message());
        return;
      }
    }
  }
  if (!editor_->has_scenario()) {
    if (import_error_.empty()) ImGui::TextWrapped("%s", _("Import a mesh or open a scenario to edit it."));
    return;
  }
  curriculum::ScenarioSpec& spec = editor_->spec();
  ImGui::Separator();
  ImGui::Text("%s: %s%s", _("Scenario"), spec.name.c_str(), editor_->read_only() ? _(" (read-only)") : "");
  const auto set = [&](const char* field, const nlohmann::json& v) {
    if (Status s = editor_->Set(field, v); !s.ok()) ctx.Error(s.message());
    validation_.clear();
  };
  // Title and instructions per language.
  {
    char buf[256];
    std::snprintf(buf, sizeof(buf), "%s", spec.title.c_str());
    if (ImGui::InputText(_("Title"), buf, sizeof(buf))) set("title", std::string(buf));
    RequestGlyphs(buf);
  }
  if (ImGui::TreeNode(_("Title in other languages"))) {
    for (const char* lang : curriculum::kScenarioLanguages) {
      if (std::string(lang) == "en") continue;
      auto it = spec.titles.find(lang);
      char buf[256];
      std::snprintf(buf, sizeof(buf), "%s", it == spec.titles.end() ? "" : it->second.c_str());
      if (ImGui::InputText((std::string(lang) + "##title").c_str(), buf, sizeof(buf)))
        set((std::string("title.") + lang).c_str(), std::string(buf));
      RequestGlyphs(buf);
    }
    ImGui::TreePop();
  }
  if (ImGui::TreeNode(_("Instructions"))) {
    for (const char* lang : curriculum::kScenarioLanguages) {
      auto it = spec.instructions.find(lang);
      char buf[2048];
      std::snprintf(buf, sizeof(buf), "%s", it == spec.instructions.end() ? "" : it->second.c_str());
      if (ImGui::InputTextMultiline(lang, buf, sizeof(buf), ImVec2(-1, 60))) {
        set((std::string("instructions.") + lang).c_str(), std::string(buf));
      }
      RequestGlyphs(buf);
    }
    ImGui::TreePop();
  }
  // Instrument and model.
  {
    const std::vector<std::string> presets = core::InstrumentPresetNames();
    const std::string current = editor_->scene_document().contains("instrument") &&
                                        editor_->scene_document()["instrument"].contains("preset")
                                    ? editor_->scene_document()["instrument"]["preset"].get<std::string>()
                                    : std::string(_("(explicit rod)"));
    if (ImGui::BeginCombo(_("Instrument"), current.c_str())) {
      for (const std::string& p : presets) {
        if (ImGui::Selectable(p.c_str(), p == current)) set("instrument", p);
      }
      ImGui::EndCombo();
    }
    const ModelOption m = editor_->CurrentModelOption();
    ImGui::Text("%s: %d %s, %s%s", _("Model"), m.elements, _("elements"),
                m.model == core::ToolModelKind::kCorotational ? _("co-rotational") : _("linear"),
                m.model == core::ToolModelKind::kCorotational
                    ? (std::string(", ") + _("refactor every") + " " + std::to_string(m.refactor_every)).c_str()
                    : "");
  }
  // Thresholds and weights; every problem of the form next to its field (issue 15, item 10).
  const std::vector<ScenarioEditor::FormProblem> problems = editor_->CheckForm();
  auto field_problems = [&](const char* field) {
    for (const ScenarioEditor::FormProblem& p : problems) {
      if (p.field != field) continue;
      ImGui::PushStyleColor(ImGuiCol_Text, ImVec4(1.0f, 0.45f, 0.35f, 1));
      ImGui::TextWrapped("%s", _(p.msgid));
      ImGui::PopStyleColor();
    }
  };
  if (ImGui::TreeNodeEx(_("Thresholds"), ImGuiTreeNodeFlags_DefaultOpen)) {
    float band[2] = {static_cast<float>(spec.force.band_min_n), static_cast<float>(spec.force.band_max_n)};
    if (ImGui::InputFloat2(_("Force band (N)"), band)) set("force.band_n", {band[0], band[1]});
    field_problems("force.band_n");
    float limit = static_cast<float>(spec.force.limit_n);
    if (ImGui::InputFloat(_("Force limit (N)"), &limit)) set("force.limit_n", limit);
    field_problems("force.limit_n");
    float target = static_cast<float>(spec.time.target_s), tl = static_cast<float>(spec.time.limit_s);
    if (ImGui::InputFloat(_("Time target (s)"), &target)) set("time.target_s", target);
    field_problems("time.target_s");
    if (ImGui::InputFloat(_("Time limit (s)"), &tl)) set("time.limit_s", tl);
    field_problems("time.limit_s");
    ImGui::TreePop();
  }
  if (ImGui::TreeNode(_("Scoring weights"))) {
    curriculum::ScoringWeights& w = spec.weights;
    struct W { const char* label; const char* key; double v; };
    for (const W& k : {W{N_("coverage"), "coverage", w.coverage}, W{N_("force band"), "force_band", w.force_band},
                       W{N_("overshoot"), "overshoot", w.overshoot}, W{N_("forbidden"), "forbidden", w.forbidden},
                       W{N_("time"), "time", w.time}, W{N_("path"), "path", w.path},
                       W{N_("smoothness"), "smoothness", w.smoothness}}) {
      float v = static_cast<float>(k.v);
      if (ImGui::InputFloat(_(k.label), &v)) set((std::string("weights.") + k.key).c_str(), v);
    }
    ImGui::TreePop();
  }
  // Zones.
  if (ImGui::TreeNodeEx(_("Zones"), ImGuiTreeNodeFlags_DefaultOpen)) {
    ImGui::TextWrapped("%s", _("Click on the surface in the 3D view to place a zone."));
    field_problems("zones");
    if (ImGui::RadioButton(_("target"), place_target_)) place_target_ = true;
    ImGui::SameLine();
    if (ImGui::RadioButton(_("forbidden"), !place_target_)) place_target_ = false;
    ImGui::Checkbox(_("surface region (else a sphere)"), &place_surface_);
    ImGui::InputFloat(_("Radius (mm)"), &place_radius_mm_);
    int index = 0;
    int remove = -1;
    for (const auto* list : {&spec.targets, &spec.forbidden}) {
      for (const curriculum::ZoneSpec& z : *list) {
        ImGui::PushID(index);
        // Which kind it is, in its colour and in words (the list did not say).
        const bool is_target = list == &spec.targets;
        ImGui::TextColored(is_target ? ImVec4(0.45f, 0.85f, 0.5f, 1) : ImVec4(1.0f, 0.45f, 0.4f, 1), "%s",
                           is_target ? _("Target") : _("Forbidden"));
        ImGui::SameLine();
        // The name on the row (the shape and the region in its tooltip), the button at the right
        // edge: nothing cut in any language.
        const std::string region = z.region.empty() || z.region == z.name ? "" : ": " + ZoneLabel(z.region);
        const std::string details = std::string(ShapeLabel(z.shape)) + region;
        const float remove_w = ImGui::CalcTextSize(_("remove")).x + 2.0f * ImGui::GetStyle().FramePadding.x;
        const float row_w = std::max(40.0f, ImGui::GetContentRegionAvail().x - remove_w - ImGui::GetStyle().ItemSpacing.x);
        if (ImGui::Selectable(ZoneLabel(z.name).c_str(), false, 0, ImVec2(row_w, 0))) HighlightZone(ctx, index);
        if (ImGui::IsItemHovered()) ImGui::SetTooltip("%s", details.c_str());
        ImGui::SameLine();
        if (ImGui::SmallButton(_("remove"))) remove = index;
        ImGui::PopID();
        ++index;
      }
    }
    if (remove >= 0) {
      if (Status s = Act(ctx, "remove_zone", {{"index", remove}}); !s.ok()) ctx.Error(s.message());
    }
    ImGui::TreePop();
  }
  // Validate, preview, save.
  ImGui::Separator();
  if (ImGui::Button(_("Validate"))) {
    if (Status s = Act(ctx, "validate", nlohmann::json::object()); !s.ok()) ctx.Error(s.message());
    return;
  }
  ImGui::SameLine();
  if (preview_ == nullptr) {
    if (ImGui::Button(_("Preview"))) {
      if (Status s = Act(ctx, "preview", nlohmann::json::object()); !s.ok()) ctx.Error(s.message());
    }
  } else if (ImGui::Button(_("Stop preview"))) {
    StopPreview();
  }
  // The preview's force, as the trainee's gauge shows it (issue 15, item 12: the preview showed
  // no force while the rod was pressed).
  if (preview_ != nullptr && shown_ != nullptr) {
    const double f = preview_->latest().force_n.norm();
    const double limit = editor_->spec().force.limit_n;
    const bool over = f > limit;
    ImGui::PushStyleColor(ImGuiCol_PlotHistogram, over ? ImVec4(0.9f, 0.3f, 0.25f, 1) : ImVec4(0.35f, 0.75f, 0.45f, 1));
    const std::string text = LocalNumber(f, 2) + " N / " + LocalNumber(limit, 2) + " N";
    ImGui::ProgressBar(static_cast<float>(std::clamp(limit > 0 ? f / limit : 0.0, 0.0, 1.0)), ImVec2(-1, 0), text.c_str());
    ImGui::PopStyleColor();
    preview_force_text_ = text;
  } else {
    preview_force_text_.clear();
  }
  if (!editor_->read_only()) {
    ImGui::SameLine();
    if (ImGui::Button(_("Save"))) {
      if (Status s = Act(ctx, "save", nlohmann::json::object()); !s.ok()) ctx.Error(s.message());
      return;
    }
  }
  // The name field takes what the button leaves of the row (a right-hand label and the button
  // did not fit in German: "Speichern unter..." showed as "S").
  ImGui::TextUnformatted(_("Save as"));
  const float button_w = ImGui::CalcTextSize(_("Save as...")).x + 2.0f * ImGui::GetStyle().FramePadding.x;
  ImGui::SetNextItemWidth(std::max(60.0f, ImGui::GetContentRegionAvail().x - button_w - ImGui::GetStyle().ItemSpacing.x));
  ImGui::InputText("##save_as", save_as_, sizeof(save_as_));
  RequestGlyphs(save_as_);
  ImGui::SameLine();
  if (ImGui::Button(_("Save as..."))) {
    if (Status s = Act(ctx, "save_as", {{"name", save_as_}}); !s.ok()) ctx.Error(s.message());
    return;
  }
  if (!problems.empty()) {
    // All of them, in the form's words (the parser stops at the first).
    ImGui::PushStyleColor(ImGuiCol_Text, ImVec4(0.95f, 0.4f, 0.3f, 1));
    for (const ScenarioEditor::FormProblem& p : problems) ImGui::BulletText("%s", _(p.msgid));
    ImGui::PopStyleColor();
  } else if (validation_ == "ok") {
    ImGui::TextColored(ImVec4(0.3f, 0.8f, 0.3f, 1), "%s", _("Valid."));
  } else if (!validation_.empty()) {
    // What the form does not check: the parser's words, without the file the instructor never
    // saw ("name.json:14: ").
    ImGui::PushStyleColor(ImGuiCol_Text, ImVec4(0.95f, 0.4f, 0.3f, 1));
    ImGui::TextWrapped("%s", WithoutSource(validation_).c_str());
    ImGui::PopStyleColor();
  }
  if (!saved_path_.empty()) ImGui::TextWrapped("%s: %s", _("Saved"), saved_path_.c_str());
}

void InstructorScreen::DrawSpeedAccuracy(AppContext& ctx) {
  const bool can = job_ == nullptr && shown_ != nullptr;
  if (!can) ImGui::BeginDisabled();
  if (ImGui::Button(_("Measure"))) {
    if (Status s = Act(ctx, "measure", nlohmann::json::object()); !s.ok()) ctx.Error(s.message());
  }
  if (!can) ImGui::EndDisabled();
  ImGui::SameLine();
  ImGui::TextDisabled("%s", _("Tick cost is wall time measured on this machine."));
  if (!table_error_.empty()) ImGui::TextWrapped("%s", table_error_.c_str());
  if (!has_table_) return;
  ImGui::Text("%s: %s, %lld %s, %s %.0f mN", _("Probe"), table_.script.c_str(),
              static_cast<long long>(table_.ticks), _("ticks"), _("reference peak force"),
              1e3 * table_.reference_peak_force_n);
  // The reference (`pliant tune`'s): its elements and, when it did not converge, why (the
  // library's own message, as the parser's are shown).
  ImGui::Text("%s: %d %s, %s", _("reference"), table_.reference.option.elements, _("elements"), _("co-rotational"));
  if (!table_.reference.converged) {
    ImGui::SameLine();
    ImGui::TextColored(ImVec4(0.95f, 0.6f, 0.3f, 1), "%s", table_.reference.note.c_str());
  }
  const float plot_w = 240.0f;
  const ImVec2 origin = ImGui::GetCursorScreenPos();
  const float avail_w = ImGui::GetContentRegionAvail().x;
  const float avail_h = ImGui::GetContentRegionAvail().y;
  // The table: errors relative to the reference's rms force (%), as `pliant tune` prints them.
  ImGui::BeginChild("table", ImVec2(std::max(100.0f, avail_w - plot_w - 8), avail_h), false);
  table_rect_ = {origin.x, origin.y, std::max(100.0f, avail_w - plot_w - 8), avail_h};
  const std::string error_header = std::string(_("force error")) + " (%)";
  if (ImGui::BeginTable("options", 7, ImGuiTableFlags_Borders | ImGuiTableFlags_RowBg | ImGuiTableFlags_ScrollY | ImGuiTableFlags_SizingFixedFit)) {
    ImGui::TableSetupColumn(_("elements"));
    ImGui::TableSetupColumn(_("model"));
    ImGui::TableSetupColumn(_("refactor"));
    ImGui::TableSetupColumn(_("p99 (us)"));
    ImGui::TableSetupColumn(_("of tick"));
    ImGui::TableSetupColumn(error_header.c_str());
    ImGui::TableSetupColumn("");
    ImGui::TableHeadersRow();
    const ModelOption current = CurrentOption();
    for (size_t i = 0; i < table_.rows.size(); ++i) {
      const SpeedAccuracyRow& r = table_.rows[i];
      ImGui::TableNextRow();
      ImGui::PushID(static_cast<int>(i));
      ImGui::TableNextColumn();
      ImGui::Text("%d", r.option.elements);
      ImGui::TableNextColumn();
      ImGui::TextUnformatted(r.option.model == core::ToolModelKind::kCorotational ? _("co-rotational") : _("linear"));
      ImGui::TableNextColumn();
      if (r.option.model == core::ToolModelKind::kCorotational) ImGui::Text("%d", r.option.refactor_every);
      if (!r.error.empty()) {
        ImGui::TableNextColumn();
        ImGui::TextUnformatted(r.error.c_str());
        ImGui::PopID();
        continue;
      }
      ImGui::TableNextColumn();
      // The servo budgets for the worst case: p99, as `pliant tune` chooses by it.
      ImGui::TextUnformatted(LocalNumber(1e-3 * static_cast<double>(r.tick_cost_p99_ns), 1).c_str());
      ImGui::TableNextColumn();
      ImGui::Text("%s %%", LocalNumber(100.0 * r.p99_fraction_of_tick, 1).c_str());
      ImGui::TableNextColumn();
      // The error; the front in orange, the option meeting the target at the least cost in green,
      // a diverged one (non-finite or over the physical bound) in red.
      const ImVec4 color = !r.eligible() ? ImVec4(0.95f, 0.35f, 0.3f, 1)
                           : r.chosen    ? ImVec4(0.3f, 0.85f, 0.3f, 1)
                           : r.pareto    ? ImVec4(1.0f, 0.6f, 0.2f, 1)
                                         : ImGui::GetStyle().Colors[ImGuiCol_Text];
      if (r.reference) ImGui::TextUnformatted(_("reference"));
      else if (!r.eligible()) ImGui::TextColored(color, "%s", "!");
      else ImGui::TextColored(color, "%.3g", 100.0 * r.rms_force_error);
      ImGui::TableNextColumn();
      const bool is_current = r.option == current;
      const bool applicable = r.option.collide_every == current.collide_every &&
                              (r.option.model == core::ToolModelKind::kLinear ||
                               r.option.newton_iterations == current.newton_iterations);
      if (is_current) {
        ImGui::TextDisabled("%s", _("current"));
      } else if (applicable && job_ == nullptr && ImGui::SmallButton(_("choose"))) {
        if (Status s = Act(ctx, "choose", {{"row", static_cast<int>(i)}}); !s.ok()) ctx.Error(s.message());
      }
      ImGui::PopID();
    }
    ImGui::EndTable();
  }
  ImGui::EndChild();
  ImGui::SameLine();
  // The cost-vs-error plot, log-log as `pliant tune --plot`: x tick cost (us), y rms force error
  // (% of the reference's rms force); the front as a line, the target as a red line, the
  // reference (error 0) on the floor a decade under the smallest error shown.
  const ImVec2 p0 = ImGui::GetCursorScreenPos();
  const ImVec2 size(plot_w, std::max(80.0f, avail_h));
  plot_rect_ = {p0.x, p0.y, size.x, size.y};
  ImDrawList* dl = ImGui::GetWindowDrawList();
  dl->AddRectFilled(p0, ImVec2(p0.x + size.x, p0.y + size.y), IM_COL32(30, 30, 34, 255));
  dl->AddRect(p0, ImVec2(p0.x + size.x, p0.y + size.y), IM_COL32(110, 110, 120, 255));
  const double target_pct = 100.0 * table_.target;
  double cost_lo = 1e9, cost_hi = 0.0, err_lo = target_pct, err_hi = target_pct;
  for (const SpeedAccuracyRow& r : table_.rows) {
    if (!r.eligible()) continue;
    const double c = std::max(1e-3, 1e-3 * static_cast<double>(r.tick_cost_p99_ns));
    cost_lo = std::min(cost_lo, c);
    cost_hi = std::max(cost_hi, c);
    if (r.rms_force_error > 0.0) {
      err_lo = std::min(err_lo, 100.0 * r.rms_force_error);
      err_hi = std::max(err_hi, 100.0 * r.rms_force_error);
    }
  }
  if (cost_hi <= 0.0) cost_lo = cost_hi = 1.0;
  const double floor_pct = err_lo / 10.0;
  const double lx0 = std::log10(cost_lo) - 0.1, lx1 = std::log10(cost_hi) + 0.1;
  const double ly0 = std::log10(floor_pct) - 0.1, ly1 = std::log10(err_hi) + 0.2;
  const float pad = 18.0f;
  auto px = [&](double cost_us) {
    return p0.x + pad + static_cast<float>((std::log10(std::max(1e-3, cost_us)) - lx0) / (lx1 - lx0)) * (size.x - 2 * pad);
  };
  auto py = [&](double err_pct) {
    return p0.y + size.y - pad -
           static_cast<float>((std::log10(std::max(floor_pct, err_pct)) - ly0) / (ly1 - ly0)) * (size.y - 2 * pad);
  };
  const float ty = py(target_pct);
  dl->AddLine(ImVec2(p0.x + 1, ty), ImVec2(p0.x + size.x - 1, ty), IM_COL32(214, 39, 40, 255), 1.0f);
  dl->AddText(ImVec2(p0.x + size.x - 48, ty - 15), IM_COL32(214, 39, 40, 255), _("target"));
  for (size_t k = 1; k < table_.pareto.size(); ++k) {
    const SpeedAccuracyRow& a = table_.rows[static_cast<size_t>(table_.pareto[k - 1])];
    const SpeedAccuracyRow& b = table_.rows[static_cast<size_t>(table_.pareto[k])];
    dl->AddLine(ImVec2(px(1e-3 * a.tick_cost_p99_ns), py(100.0 * a.rms_force_error)),
                ImVec2(px(1e-3 * b.tick_cost_p99_ns), py(100.0 * b.rms_force_error)), IM_COL32(255, 127, 14, 255), 1.5f);
  }
  for (const SpeedAccuracyRow& r : table_.rows) {
    if (!r.eligible()) continue;
    const ImVec2 c(px(1e-3 * r.tick_cost_p99_ns), py(100.0 * r.rms_force_error));
    const ImU32 col = r.reference ? IM_COL32(240, 200, 60, 255)
                      : r.option.model == core::ToolModelKind::kCorotational ? IM_COL32(90, 170, 250, 255)
                                                                              : IM_COL32(120, 220, 120, 255);
    dl->AddCircleFilled(c, r.pareto ? 4.5f : 3.0f, col);
    if (r.chosen) dl->AddCircle(c, 7.0f, IM_COL32(214, 39, 40, 255), 0, 2.0f);
  }
  dl->AddText(ImVec2(p0.x + pad, p0.y + size.y - 16), IM_COL32(160, 160, 160, 255), _("tick cost"));
  dl->AddText(ImVec2(p0.x + 4, p0.y + 16), IM_COL32(160, 160, 160, 255), _("force error"));
  char label[64];
  std::snprintf(label, sizeof(label), "%.0f us", std::pow(10.0, lx1));
  dl->AddText(ImVec2(p0.x + size.x - 60, p0.y + size.y - 16), IM_COL32(200, 200, 200, 255), label);
  std::snprintf(label, sizeof(label), "%.2g %%", std::pow(10.0, ly1));
  dl->AddText(ImVec2(p0.x + 4, p0.y + 2), IM_COL32(200, 200, 200, 255), label);
  ImGui::Dummy(size);
}

// ---- [SECTION] Annotations ----------------------------------------------------------------------

void InstructorScreen::Annotate(const AppContext& ctx, nlohmann::json* out) const {
  nlohmann::json& j = *out;
  std::string mode = editor_->has_scenario() ? "editing" : "empty";
  if (job_ != nullptr) mode = job_->mode();
  else if (preview_ != nullptr) mode = "preview";
  j["mode"] = mode;
  j["scenario"] = editor_->has_scenario() ? editor_->name() : "";
  j["read_only"] = editor_->read_only();
  j["zones"] = editor_->zone_count();
  j["validation"] = validation_;
  j["table_error"] = table_error_;
  j["bake_progress"] = job_ != nullptr && job_->mode() == "baking" ? job_->progress() : bake_progress_;
  j["busy_progress"] = job_ != nullptr ? job_->progress() : 0.0;
  if (editor_->has_scenario()) j["model"] = OptionJson(CurrentOption());
  nlohmann::json rows = nlohmann::json::array();
  if (has_table_) {
    for (const SpeedAccuracyRow& r : table_.rows) {
      nlohmann::json row = OptionJson(r.option);
      row["tick_cost_us_p50"] = 1e-3 * static_cast<double>(r.tick_cost_p50_ns);
      row["tick_cost_us_p99"] = 1e-3 * static_cast<double>(r.tick_cost_p99_ns);
      row["fraction_of_tick"] = r.fraction_of_tick;
      row["force_error_n"] = FiniteJson(r.force_error_n);
      row["max_force_error_n"] = FiniteJson(r.max_force_error_n);
      row["rms_force_error"] = FiniteJson(r.rms_force_error);
      row["max_force_error"] = FiniteJson(r.max_force_error);
      row["peak_force_error"] = FiniteJson(r.peak_force_error);
      row["out_of_bound"] = r.out_of_bound || !r.finite;
      row["reference"] = r.reference;
      row["pareto"] = r.pareto;
      row["chosen"] = r.chosen;
      if (!r.error.empty()) row["error"] = r.error;
      rows.push_back(row);
    }
    j["table_probe"] = table_.script;
    j["table_reference"] = {{"elements", table_.reference.option.elements},
                            {"converged", table_.reference.converged},
                            {"note", table_.reference.note},
                            {"rms_force_n", table_.reference.rms_force_n},
                            {"sequence_elements", [&] {
                               nlohmann::json e = nlohmann::json::array();
                               for (const app::ReferenceLevel& l : table_.reference.sequence) e.push_back(l.elements);
                               return e;
                             }()}};
    j["table_target"] = table_.target;
  }
  j["table"] = rows;
  j["table_rect"] = table_rect_;
  j["plot_rect"] = plot_rect_;
  j["view_rect"] = view_rect_;
  j["saved_path"] = saved_path_;
  j["highlight_triangles"] = highlight_.size();
  if (ctx.view != nullptr) {
    const View3D::ZoneStats zs = ctx.view->zone_stats();
    j["zone_tinted_triangles"] = zs.tinted_triangles;
    j["zone_solid_vertices"] = zs.solid_vertices;
  }
  if (editor_ && editor_->has_scenario()) {
    nlohmann::json zl = nlohmann::json::array();
    for (const curriculum::ZoneSpec& z : editor_->spec().targets) zl.push_back({{"kind", "target"}, {"name", z.name}});
    for (const curriculum::ZoneSpec& z : editor_->spec().forbidden) zl.push_back({{"kind", "forbidden"}, {"name", z.name}});
    j["zone_list"] = zl;
  }
  j["import_error"] = import_error_;
  if (inspection_ != nullptr) {
    const Eigen::Vector3d e = inspection_->extent_m;
    j["inspection"] = {{"extent_m", {e.x(), e.y(), e.z()}}, {"triangles", inspection_->triangles},
                       {"units_warning", inspection_->units_warning}};
  }
  if (editor_ && editor_->has_scenario()) {
    nlohmann::json fp = nlohmann::json::array();
    for (const ScenarioEditor::FormProblem& p : editor_->CheckForm()) fp.push_back({{"field", p.field}, {"text", Translate(p.msgid)}});
    j["form_problems"] = fp;
    j["force_band_n"] = {editor_->spec().force.band_min_n, editor_->spec().force.band_max_n};
    j["force_limit_n"] = editor_->spec().force.limit_n;
  }
  if (preview_ != nullptr) {
    // The preview's rod as drawn (framebuffer px of the projected nodes), as the trainee screen.
    const haptics::RodShapeFrame shape = preview_->shape();
    const haptics::ServoSample s = preview_->latest();
    nlohmann::json nodes = nlohmann::json::array();
    for (int i = 0; i < shape.num_nodes; ++i) {
      if (const auto px = view_ != nullptr ? view_->Project(shape.node_position_m[i]) : std::nullopt)
        nodes.push_back({view_rect_[0] + px->x(), view_rect_[1] + px->y()});
    }
    j["rod_nodes_px"] = nodes;
    j["tip_deflection_m"] = shape.num_nodes > 0 ? preview_->TipDeflection(shape) : 0.0;
    j["force_n"] = s.force_n.norm();
    j["shape_tick"] = shape.tick;
    j["preview_force_text"] = preview_force_text_;
  }
}

}  // namespace

std::unique_ptr<Screen> MakeInstructorScreen() { return std::make_unique<InstructorScreen>(); }

}  // namespace pliant::app::gui
