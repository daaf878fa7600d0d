// The UI script: parsing with file:line errors (the scene parser's source map and checks), and the
// runner that steps it one frame at a time through the app's hooks and writes the captures.
#include "ui_script.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>

#define GL_GLEXT_PROTOTYPES
#include <GL/gl.h>
#include <GL/glext.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "../exit_codes.h"
#include "i18n.h"
#include "pliant/core/user_file.h"
#include "pliant/core/json_nesting.h"
#include "pliant/haptics/json_fields.h"
#include "pliant/haptics/json_source_map.h"

namespace pliant::app::gui {
namespace {

using haptics::internal::Field;
using haptics::internal::JsonChecker;
using haptics::internal::JsonSourceMap;

constexpr int kMaxFrames = 100000;
constexpr double kMaxTimeoutS = 3600.0;

const char* KindName(UiStep::Kind k) {
  switch (k) {
    case UiStep::Kind::kScreen: return "screen";
    case UiStep::Kind::kAction: return "action";
    case UiStep::Kind::kWait: return "wait";
    case UiStep::Kind::kFrames: return "frames";
    case UiStep::Kind::kLanguage: return "language";
    case UiStep::Kind::kCapture: return "capture";
  }
  return "?";
}

bool ValidCaptureName(const std::string& s) {
  if (s.empty() || s.size() > 64) return false;
  for (char c : s) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
                    c == '-';
    if (!ok) return false;
  }
  return true;
}

// The checks of one step; the first error is kept (SOURCE:LINE: field rule (got value)).
class ScriptChecker : public JsonChecker {
 public:
  using JsonChecker::JsonChecker;

  bool ReadStep(const nlohmann::json& j, const Field& f, UiStep* step) {
    if (!j.is_object()) return Fail(f, "must be an object with one of \"screen\", \"action\", \"wait\", \"frames\", "
                                       "\"language\", \"capture\"", j);
    // Exactly one kind key ("frames" is also a capture's option).
    static const char* kKinds[] = {"screen", "action", "wait", "frames", "language", "capture"};
    int found = 0;
    std::string kind;
    for (const char* k : kKinds) {
      if (j.contains(k) && !(std::string(k) == "frames" && j.contains("capture"))) {
        ++found;
        kind = k;
      }
    }
    if (found != 1) {
      return FailText(f, found == 0 ? "needs one of \"screen\", \"action\", \"wait\", \"frames\", \"language\", "
                                      "\"capture\""
                                    : "has more than one of \"screen\", \"action\", \"wait\", \"frames\", "
                                      "\"language\", \"capture\" (one per step)");
    }
    const Field k = f.Key(kind);
    const nlohmann::json& v = j.at(kind);
    if (kind == "screen") {
      step->kind = UiStep::Kind::kScreen;
      if (!CheckObject(j, f, {"screen", "comment"})) return false;
      int index = 0;
      if (!ReadChoice(v, k, {"trainee", "instructor", "review"}, &index)) return false;
      step->name = v.get<std::string>();
    } else if (kind == "action") {
      step->kind = UiStep::Kind::kAction;
      if (!CheckObject(j, f, {"action", "args", "comment"})) return false;
      if (!ReadString(v, k, &step->name)) return false;
      if (step->name.empty()) return Fail(k, "must be a non-empty action name", v);
      step->args = nlohmann::json::object();
      if (j.contains("args")) {
        if (!j.at("args").is_object()) return Fail(f.Key("args"), "must be an object", j.at("args"));
        step->args = j.at("args");
      }
    } else if (kind == "wait") {
      step->kind = UiStep::Kind::kWait;
      if (!CheckObject(j, f, {"wait", "key", "above", "below", "timeout_s", "comment"})) return false;
      int index = 0;
      if (!ReadChoice(v, k, {"idle", "fact"}, &index)) return false;
      step->name = v.get<std::string>();
      if (j.contains("timeout_s") &&
          !ReadNumber(j.at("timeout_s"), f.Key("timeout_s"), {0.0, kMaxTimeoutS, true, false}, &step->timeout_s))
        return false;
      step->args = nlohmann::json::object();
      if (step->name == "fact") {
        // {"wait": "fact", "key": "force_n", "above": 0.2}: a number in the frame's facts.
        std::string key;
        if (!Require(j, f, "key") || !ReadString(j.at("key"), f.Key("key"), &key)) return false;
        if (key.empty()) return Fail(f.Key("key"), "must name a fact (\"force_n\", \"screen_facts/phase\")", j.at("key"));
        step->args["key"] = key;
        if (!j.contains("above") && !j.contains("below")) return FailText(f, "\"wait\": \"fact\" needs \"above\" or \"below\"");
        for (const char* bound : {"above", "below"}) {
          double b = 0.0;
          if (!j.contains(bound)) continue;
          if (!ReadNumber(j.at(bound), f.Key(bound), haptics::internal::kAnyFinite, &b)) return false;
          step->args[bound] = b;
        }
      } else if (j.contains("key") || j.contains("above") || j.contains("below")) {
        return FailText(f, "\"key\", \"above\" and \"below\" are for \"wait\": \"fact\"");
      }
    } else if (kind == "frames") {
      step->kind = UiStep::Kind::kFrames;
      if (!CheckObject(j, f, {"frames", "comment"})) return false;
      if (!v.is_number_integer() || v.get<long long>() < 1 || v.get<long long>() > kMaxFrames)
        return Fail(k, "must be an integer in [1, " + std::to_string(kMaxFrames) + "]", v);
      step->count = static_cast<int>(v.get<long long>());
    } else if (kind == "language") {
      step->kind = UiStep::Kind::kLanguage;
      if (!CheckObject(j, f, {"language", "comment"})) return false;
      if (!ReadString(v, k, &step->name)) return false;
      bool known = false;
      for (const Language& l : Languages()) known = known || step->name == l.code;
      if (!known) return Fail(k, "must be one of \"en\", \"de\", \"es\", \"fr\", \"zh_CN\"", v);
    } else {
      step->kind = UiStep::Kind::kCapture;
      if (!CheckObject(j, f, {"capture", "frames", "comment"})) return false;
      if (!ReadString(v, k, &step->name)) return false;
      step->count = 0;
      if (j.contains("frames")) {
        const nlohmann::json& n = j.at("frames");
        if (!n.is_number_integer() || n.get<long long>() < 1 || n.get<long long>() > kMaxFrames)
          return Fail(f.Key("frames"), "must be an integer in [1, " + std::to_string(kMaxFrames) + "]", n);
        step->count = static_cast<int>(n.get<long long>());
      }
      if (!ValidCaptureName(step->name)) return Fail(k, "must be 1-64 letters, digits, '_' or '-' (a file name)", v);
    }
    if (j.contains("comment") && !j.at("comment").is_string())
      return Fail(f.Key("comment"), "must be a string", j.at("comment"));
    return true;
  }
};

// The number at `key` of the frame's facts: "force_n" looks in screen_facts first, then at the
// top; a key with '/' is a JSON pointer below the top ("screen_facts/force_n").
bool FactNumber(const nlohmann::json& notes, const std::string& key, double* out) {
  const nlohmann::json* v = nullptr;
  if (key.find('/') != std::string::npos) {
    const nlohmann::json::json_pointer p("/" + key);
    if (notes.contains(p)) v = &notes.at(p);
  } else if (notes.contains("screen_facts") && notes["screen_facts"].is_object() &&
             notes["screen_facts"].contains(key)) {
    v = &notes["screen_facts"][key];
  } else if (notes.contains(key)) {
    v = &notes[key];
  }
  if (v == nullptr) return false;
  if (v->is_number()) {
    *out = v->get<double>();
    return std::isfinite(*out);
  }
  if (v->is_boolean()) {
    *out = v->get<bool>() ? 1.0 : 0.0;
    return true;
  }
  return false;
}

}  // namespace

core::Status ParseUiScriptText(const std::string& text, const std::string& source, UiScript* out) {
  // 1. Syntax (with the line of the error) and duplicate keys.
  nlohmann::json root;
  haptics::internal::DuplicateKeyTracker dup;
  if (const long long at = core::JsonNestingExceeded(text); at >= 0) {
    return core::Status::Error(source + ":" +
                               std::to_string(haptics::internal::LineOfOffset(text, at + 1)) +
                               ": not valid JSON: the script " + core::JsonNestingRule());
  }
  try {
    root = nlohmann::json::parse(text, std::ref(dup));
  } catch (const nlohmann::json::parse_error& e) {
    return core::Status::Error(source + ":" + std::to_string(haptics::internal::LineOfOffset(text, e.byte)) +
                               ": not valid JSON: " + haptics::internal::ParseErrorReason(e.what()));
  }
  const JsonSourceMap map = JsonSourceMap::Build(text);
  ScriptChecker check(source, map);
  if (dup.found()) {
    check.FailAt(dup.duplicate().pointer, "duplicate key " + dup.duplicate().name);
    return core::Status::Error(check.error());
  }
  // 2. The document: {"schema": 1, "steps": [...]}, optional "comment".
  const Field top{"", ""};
  UiScript script;
  script.source = source;
  bool ok = check.CheckObject(root, top, {"schema", "steps", "comment"}) && check.Require(root, top, "schema") &&
            check.Require(root, top, "steps");
  if (ok && !(root["schema"].is_number_integer() && root["schema"].get<long long>() == 1))
    ok = check.Fail(top.Key("schema"), "must be 1", root["schema"]);
  if (ok && !root["steps"].is_array()) ok = check.Fail(top.Key("steps"), "must be an array of steps", root["steps"]);
  if (ok && root["steps"].empty()) ok = check.FailText(top.Key("steps"), "must hold at least one step");
  // 3. Each step.
  for (std::size_t i = 0; ok && i < root["steps"].size(); ++i) {
    const Field f = top.Key("steps").At(i);
    UiStep step;
    step.line = map.Line(f.pointer);
    ok = check.ReadStep(root["steps"][i], f, &step);
    if (ok) script.steps.push_back(std::move(step));
  }
  if (!ok) return core::Status::Error(check.error());
  *out = std::move(script);
  return core::Status::Ok();
}

core::Status ParseUiScriptFile(const std::string& path, UiScript* out) {
  std::string text;
  if (core::Status s = core::ReadUserFile(path, "UI script", core::kMaxUserJsonBytes, &text);
      !s.ok()) {
    return s;
  }
  return ParseUiScriptText(text, path, out);
}

UiScript DefaultUiScript() {
  UiScript s;
  s.source = "(built-in)";
  for (const char* id : {"trainee", "instructor", "review"}) {
    UiStep screen;
    screen.kind = UiStep::Kind::kScreen;
    screen.name = id;
    s.steps.push_back(screen);
    UiStep capture;
    capture.kind = UiStep::Kind::kCapture;
    capture.name = id;
    capture.count = 0;  // --frames
    s.steps.push_back(capture);
  }
  return s;
}

// ---------------------------------------------------------------------------------------------
// The runner.

struct UiScriptRunner::Impl {
  using Clock = std::chrono::steady_clock;
  UiScript script;
  std::string out_dir;
  int frames_per_capture = 3;
  std::size_t step = 0;       // the current step
  bool step_started = false;  // the current step's frame counter / clock is set
  int frames_left = 0;        // kFrames / kCapture: frames still to draw
  Clock::time_point wait_start;
  bool failed = false;
  int exit_code = kExitOk;
  std::string error;
  std::vector<std::string> captures;

  bool done() const { return step >= script.steps.size(); }
  const UiStep& current() const { return script.steps[step]; }

  // "SOURCE:LINE: step N (KIND "NAME"): " for messages.
  std::string Where(std::size_t i) const {
    const UiStep& s = script.steps[i];
    std::string w = script.source;
    if (s.line > 0) w += ":" + std::to_string(s.line);
    w += ": step " + std::to_string(i + 1) + " (" + KindName(s.kind);
    if (!s.name.empty()) w += " \"" + s.name + "\"";
    return w + "): ";
  }
  void Fail(const std::string& message, int code) {
    if (failed) return;
    failed = true;
    exit_code = code;
    error = (done() ? script.source + ": " : Where(step)) + message;
  }
  void Advance() {
    ++step;
    step_started = false;
  }
  bool TimedOut() {
    const double waited = std::chrono::duration<double>(Clock::now() - wait_start).count();
    if (waited <= current().timeout_s) return false;
    char buf[64];
    std::snprintf(buf, sizeof(buf), "%.0f", current().timeout_s);
    Fail(std::string("timed out after ") + buf + " s" +
             (current().name == "fact" ? " waiting for " + current().args.dump() : " waiting for the screen to be idle"),
         kExitSolveFailed);
    return true;
  }
};

UiScriptRunner::UiScriptRunner(UiScript script, std::string out_dir, int frames_per_capture)
    : impl_(std::make_shared<Impl>()) {
  impl_->script = std::move(script);
  impl_->out_dir = std::move(out_dir);
  impl_->frames_per_capture = frames_per_capture < 1 ? 1 : frames_per_capture;
}

bool UiScriptRunner::BeginFrame(AppContext& /*ctx*/, const Hooks& hooks) {
  Impl& m = *impl_;
  // Steps that take no frame run now, one after another; the first one that needs frames (or a
  // condition) stops the loop and lets this frame be drawn.
  while (!m.failed && !m.done()) {
    const UiStep& s = m.current();
    switch (s.kind) {
      case UiStep::Kind::kScreen: {
        const core::Status st = hooks.set_screen ? hooks.set_screen(s.name) : core::Status::Error("no screen hook");
        if (!st.ok()) {
          m.Fail(st.message(), kExitSolveFailed);
          return false;
        }
        m.Advance();
        break;
      }
      case UiStep::Kind::kAction: {
        const core::Status st = hooks.act ? hooks.act(s.name, s.args) : core::Status::Error("no action hook");
        if (!st.ok()) {
          m.Fail(st.message(), kExitSolveFailed);
          return false;
        }
        m.Advance();
        break;
      }
      case UiStep::Kind::kLanguage: {
        const core::Status st =
            hooks.set_language ? hooks.set_language(s.name) : core::Status::Error("no language hook");
        if (!st.ok()) {
          m.Fail(st.message(), kExitSolveFailed);
          return false;
        }
        m.Advance();
        break;
      }
      case UiStep::Kind::kWait: {
        if (!m.step_started) {
          m.step_started = true;
          m.wait_start = Impl::Clock::now();
        }
        if (s.name == "idle") {
          const bool busy = hooks.busy ? hooks.busy() : false;
          if (!busy) {
            m.Advance();
            break;
          }
        }
        // Busy, or a fact (checked on the frame's annotations in EndFrame): draw a frame.
        if (m.TimedOut()) return false;
        return true;
      }
      case UiStep::Kind::kFrames:
      case UiStep::Kind::kCapture:
        if (!m.step_started) {
          m.step_started = true;
          m.frames_left = s.kind == UiStep::Kind::kFrames ? s.count
                          : s.count > 0                   ? s.count
                                                          : m.frames_per_capture;
        }
        return true;
    }
  }
  return !m.failed && !m.done();
}

void UiScriptRunner::EndFrame(AppContext& /*ctx*/, const nlohmann::json& annotations, int fb_width, int fb_height) {
  Impl& m = *impl_;
  if (m.failed || m.done() || !m.step_started) return;
  const UiStep& s = m.current();
  if (s.kind == UiStep::Kind::kWait && s.name == "fact") {
    double v = 0.0;
    if (FactNumber(annotations, s.args.value("key", std::string()), &v)) {
      const bool above_ok = !s.args.contains("above") || v > s.args["above"].get<double>();
      const bool below_ok = !s.args.contains("below") || v < s.args["below"].get<double>();
      if (above_ok && below_ok) {
        m.Advance();
        return;
      }
    }
    m.TimedOut();
    return;
  }
  if (s.kind != UiStep::Kind::kFrames && s.kind != UiStep::Kind::kCapture) return;
  if (--m.frames_left > 0) return;
  if (s.kind == UiStep::Kind::kFrames) {
    m.Advance();
    return;
  }

  // A capture: the default framebuffer's back buffer (this frame, not yet swapped), bottom row
  // first in GL -> flipped to top row first, PNG; its annotations beside it.
  char prefix[16];
  std::snprintf(prefix, sizeof(prefix), "%02d-", static_cast<int>(m.captures.size() / 2 + 1));
  const std::filesystem::path base = std::filesystem::path(m.out_dir) / (prefix + s.name);
  const std::string png = base.string() + ".png";
  const std::string json_path = base.string() + ".json";
  if (fb_width <= 0 || fb_height <= 0) {
    m.Fail("the framebuffer is empty (" + std::to_string(fb_width) + "x" + std::to_string(fb_height) + ")",
           kExitSolveFailed);
    return;
  }
  cv::Mat rgba(fb_height, fb_width, CV_8UC4);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, 0);
  glReadBuffer(GL_BACK);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, fb_width, fb_height, GL_RGBA, GL_UNSIGNED_BYTE, rgba.data);
  if (const GLenum e = glGetError(); e != GL_NO_ERROR) {
    m.Fail("glReadPixels failed (GL error " + std::to_string(e) + ")", kExitSolveFailed);
    return;
  }
  cv::Mat bgr;
  cv::cvtColor(rgba, bgr, cv::COLOR_RGBA2BGR);
  cv::flip(bgr, bgr, 0);
  bool written = false;
  try {
    written = cv::imwrite(png, bgr);
  } catch (const cv::Exception& e) {
    written = false;
  }
  if (!written) {
    m.Fail(png + ": cannot write the PNG", kExitBadInput);
    return;
  }
  nlohmann::json notes = annotations;
  notes["capture"] = {{"name", s.name},
                      {"index", static_cast<int>(m.captures.size() / 2 + 1)},
                      {"step", static_cast<int>(m.step + 1)},
                      {"line", s.line},
                      {"script", m.script.source},
                      {"png", png}};
  std::ofstream out(json_path);
  out << notes.dump(2) << "\n";
  out.close();
  if (!out) {
    m.Fail(json_path + ": cannot write the capture's facts", kExitBadInput);
    return;
  }
  m.captures.push_back(png);
  m.captures.push_back(json_path);
  m.Advance();
}

bool UiScriptRunner::done() const { return !impl_->failed && impl_->done(); }
bool UiScriptRunner::failed() const { return impl_->failed; }
const std::string& UiScriptRunner::error() const { return impl_->error; }
int UiScriptRunner::exit_code() const { return impl_->exit_code; }
const std::vector<std::string>& UiScriptRunner::captures() const { return impl_->captures; }

}  // namespace pliant::app::gui
