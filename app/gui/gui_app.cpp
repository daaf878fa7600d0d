#include "gui_app.h"

#include <chrono>
#include <thread>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#define GL_GLEXT_PROTOTYPES
#include <GLFW/glfw3.h>
#include <GL/gl.h>
#include <imgui.h>
#include <imgui_internal.h>
#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_opengl3.h>

#include "../app_paths.h"
#include "../cli_args.h"
#include "../exit_codes.h"
#include "app_context.h"
#include "clip_check.h"
#include "fonts.h"
#include "i18n.h"
#include "labels.h"
#include "screen.h"
#include "ui_script.h"
#include "view3d.h"

namespace pliant::app::gui {
namespace {

void GlfwError(int code, const char* what) { std::fprintf(stderr, "pliant: GLFW error %d: %s\n", code, what); }

// The ImGui windows drawn this frame (name and screen rectangle), for the screenshot tests.
nlohmann::json WindowsJson() {
  nlohmann::json list = nlohmann::json::array();
  ImGuiContext& g = *ImGui::GetCurrentContext();
  for (ImGuiWindow* w : g.Windows) {
    if (!w->WasActive || w->Hidden) continue;
    if (w->Flags & ImGuiWindowFlags_ChildWindow) continue;
    list.push_back({{"name", w->Name},
                    {"x", w->Pos.x}, {"y", w->Pos.y}, {"w", w->Size.x}, {"h", w->Size.y},
                    {"background", (w->Flags & ImGuiWindowFlags_NoBackground) == 0}});
  }
  return list;
}

std::string LocaleDir(const GuiOptions& o) {
  if (!o.locale_dir.empty()) return o.locale_dir;
  if (const char* env = std::getenv("PLIANT_LOCALE_DIR"); env != nullptr && *env) return env;
  return (ExecutableDir().parent_path() / "locale").string();  // build/bin -> build/locale
}

std::string LanguageFromEnvironment() {
  for (const char* var : {"LANGUAGE", "LC_ALL", "LC_MESSAGES", "LANG"}) {
    const char* v = std::getenv(var);
    if (v == nullptr || *v == 0) continue;
    std::string s(v);
    s = s.substr(0, s.find_first_of(":.@"));
    for (const Language& l : Languages()) {
      if (s == l.code) return l.code;
    }
    for (const Language& l : Languages()) {
      if (s.substr(0, 2) == std::string(l.code).substr(0, 2)) return l.code;
    }
  }
  return "en";
}

// One frame's time by part (ms): the whole, the screens' drawing, ImGui's GL draw, the swap.
struct FrameParts {
  double total, draw, gl, swap;
};

// p50 / p95 of each part over the frames (nearest rank).
nlohmann::json FrameTimesJson(const std::vector<FrameParts>& frames) {
  nlohmann::json j = nlohmann::json::object();
  if (frames.empty()) return j;
  auto pct = [&](double FrameParts::*field, double p) {
    std::vector<double> v;
    v.reserve(frames.size());
    for (const FrameParts& f : frames) v.push_back(f.*field);
    std::sort(v.begin(), v.end());
    const std::size_t k = std::min(v.size() - 1, static_cast<std::size_t>(p * static_cast<double>(v.size())));
    return v[k];
  };
  j["frames"] = frames.size();
  j["p50"] = pct(&FrameParts::total, 0.5);
  j["p95"] = pct(&FrameParts::total, 0.95);
  j["draw_p50"] = pct(&FrameParts::draw, 0.5);
  j["draw_p95"] = pct(&FrameParts::draw, 0.95);
  j["gl_p50"] = pct(&FrameParts::gl, 0.5);
  j["gl_p95"] = pct(&FrameParts::gl, 0.95);
  j["swap_p50"] = pct(&FrameParts::swap, 0.5);
  j["swap_p95"] = pct(&FrameParts::swap, 0.95);
  return j;
}

class App {
 public:
  int Run(const GuiOptions& options);

 private:
  core::Status SetScreen(const std::string& id);
  void DrawFrame();
  void DrawStatusBar(float height);

  GuiOptions options_;
  AppContext ctx_;
  std::unique_ptr<View3D> view_;
  std::vector<std::unique_ptr<Screen>> screens_;
  Screen* active_ = nullptr;
  Screen* tab_request_ = nullptr;  // a screen switch the tab bar must show on the next frame
};

core::Status App::SetScreen(const std::string& id) {
  for (auto& s : screens_) {
    if (id == s->id()) {
      if (active_ != s.get()) {
        active_ = s.get();
        tab_request_ = active_;
        active_->Enter(ctx_);
      }
      return core::Status::Ok();
    }
  }
  return core::Status::Error("unknown screen \"" + id + "\" (trainee, instructor, review)");
}

void App::DrawStatusBar(float height) {
  const ImGuiViewport* vp = ImGui::GetMainViewport();
  ImGui::SetNextWindowPos(ImVec2(vp->WorkPos.x, vp->WorkPos.y + vp->WorkSize.y - height));
  ImGui::SetNextWindowSize(ImVec2(vp->WorkSize.x, height));
  const ImGuiWindowFlags flags = ImGuiWindowFlags_NoDecoration | ImGuiWindowFlags_NoMove |
                                 ImGuiWindowFlags_NoSavedSettings | ImGuiWindowFlags_NoFocusOnAppearing;
  ImGui::Begin("##status", nullptr, flags);
  const ServoStatus& s = ctx_.servo;
  if (s.running) {
    // Every part in words of the UI language (issue 15, item 14); numbers in its format.
    std::string device = s.device == "simulated" ? _("simulated device") : s.device == "phantom" ? "PHANToM" : s.device;
    if (s.virtual_time) {
      ImGui::Text("%s: %s (%s)", _("Servo"), device.c_str(), _("virtual time"));
    } else {
      // Until the loop's first full second there is no measured rate: "starting", not "0 Hz".
      const std::string rate = s.rate_hz > 0.0 ? LocalNumber(s.rate_hz, 0) + " Hz" : std::string(_("starting"));
      ImGui::Text("%s: %s  %s  %s p99 %s us  %s %lld  %s", _("Servo"), device.c_str(), rate.c_str(), _("jitter"),
                  LocalNumber(s.jitter_p99_s * 1e6, 1).c_str(), _("overruns"), static_cast<long long>(s.overruns),
                  s.fifo ? "SCHED_FIFO" : _("best effort"));
    }
    ImGui::SameLine();
    const bool ok = s.safety == "ok";
    const std::string state = ok ? _("ok") : s.safety == "ramping" ? _("force ramping in")
                                                               : std::string(_("fault")) + ": " + SafetyEventLabel(s.safety_fault);
    ImGui::TextColored(ok ? ImVec4(0.4f, 0.9f, 0.4f, 1) : ImVec4(1.0f, 0.5f, 0.2f, 1), "%s: %s", _("Safety"), state.c_str());
  } else {
    ImGui::TextDisabled("%s", _("Servo idle"));
  }
  ImGui::SameLine();
  ImGui::TextDisabled("|  %s fps", LocalNumber(ImGui::GetIO().Framerate, 0).c_str());
  // The background push of the last attempt to the classroom server (the full message on hover).
  if (ctx_.pusher) {
    bool busy = false, pushed = false;
    const std::string last = ctx_.pusher->last_message(&busy, &pushed);
    if (busy || !last.empty()) {
      ImGui::SameLine();
      if (busy) ImGui::TextDisabled("|  %s", _("Pushing to the classroom server"));
      else if (pushed) ImGui::TextDisabled("|  %s", _("Pushed to the classroom server"));
      else ImGui::TextColored(ImVec4(1.0f, 0.6f, 0.3f, 1), "|  %s", _("Not pushed yet (pliant sync pushes it later)"));
      if (!last.empty() && ImGui::IsItemHovered()) ImGui::SetTooltip("%s", last.c_str());
    }
  }
  if (!ctx_.status.empty() || ctx_.status_msgid != nullptr) {
    ImGui::SameLine();
    ImGui::TextColored(ctx_.status_is_error ? ImVec4(1, 0.35f, 0.3f, 1) : ImVec4(0.8f, 0.8f, 0.8f, 1), "|  %s",
                       ctx_.StatusText().c_str());
  }
  ImGui::End();
}

void App::DrawFrame() {
  const ImGuiViewport* vp = ImGui::GetMainViewport();
  const float status_h = ImGui::GetFrameHeightWithSpacing() + 8.0f;
  ImGui::SetNextWindowPos(vp->WorkPos);
  ImGui::SetNextWindowSize(ImVec2(vp->WorkSize.x, ImGui::GetFrameHeight() * 2.2f));
  const ImGuiWindowFlags flags = ImGuiWindowFlags_NoDecoration | ImGuiWindowFlags_NoMove |
                                 ImGuiWindowFlags_NoSavedSettings | ImGuiWindowFlags_MenuBar |
                                 ImGuiWindowFlags_NoBringToFrontOnFocus;
  ImGui::Begin("Pliant", nullptr, flags);
  if (ImGui::BeginMenuBar()) {
    if (ImGui::BeginMenu(_("Language"))) {
      for (const Language& l : Languages()) {
        if (ImGui::MenuItem(l.native_name, nullptr, ctx_.language == l.code)) {
          ctx_.language = l.code;
          SetLanguage(l.code);
        }
      }
      ImGui::EndMenu();
    }
    ImGui::TextDisabled("%s: %s", _("Trainee"), ctx_.trainee.empty() ? _("none") : ctx_.trainee.c_str());
    ImGui::EndMenuBar();
  }
  if (ImGui::BeginTabBar("screens")) {
    for (auto& s : screens_) {
      const ImGuiTabItemFlags tf = tab_request_ == s.get() ? ImGuiTabItemFlags_SetSelected : 0;
      // The tab label changes with the language; the ### id keeps the tab the same.
      const std::string label = std::string(s->title()) + "###" + s->id();
      if (ImGui::BeginTabItem(label.c_str(), nullptr, tf)) {
        if (tab_request_ == nullptr && active_ != s.get()) {
          active_ = s.get();
          active_->Enter(ctx_);
        }
        ImGui::EndTabItem();
      }
    }
    tab_request_ = nullptr;
    ImGui::EndTabBar();
  }
  const float top = ImGui::GetWindowPos().y + ImGui::GetWindowSize().y;
  ImGui::End();
  ctx_.content_x = vp->WorkPos.x;
  ctx_.content_y = top;
  ctx_.content_w = vp->WorkSize.x;
  ctx_.content_h = vp->WorkPos.y + vp->WorkSize.y - status_h - top;
  // The screen's own windows fill the space between the tab bar and the status bar.
  ctx_.servo = ServoStatus();
  if (active_ != nullptr) active_->Draw(ctx_);
  DrawStatusBar(status_h);
  if (!ctx_.requested_screen.empty()) {
    const std::string id = ctx_.requested_screen;
    ctx_.requested_screen.clear();
    if (core::Status s = SetScreen(id); !s.ok()) ctx_.Error(s.message());
  }
}

int App::Run(const GuiOptions& options) {
  options_ = options;
  // 1. Database and scenarios (before any window: a bad --db is a one-line error).
  ctx_.db_path = options.db_path.empty() ? curriculum::Database::DefaultPath() : options.db_path;
  ctx_.pliant_version = PLIANT_VERSION;
  if (core::Status s = curriculum::Database::Open(ctx_.db_path, true, &ctx_.db); !s.ok()) {
    std::cerr << "pliant: " << s.message() << "\n";
    return kExitBadInput;
  }
  ReloadScenarios(ctx_);
  // The classroom server, when one is configured (opt-in; a bad config is an error to fix, not a
  // reason to refuse a station its training).
  {
    curriculum::ServerAddress address;
    bool configured = false;
    if (core::Status s = ResolveServer(options.server_url, "", "", &address, &configured); !s.ok()) {
      if (!options.server_url.empty()) {
        std::cerr << "pliant: " << s.message() << "\n";
        return kExitBadInput;
      }
      std::cerr << "pliant: warning: " << s.message() << " (no classroom server this time)\n";
    } else if (configured) {
      ctx_.classroom_url = address.url;
    }
  }
  const std::string locale_dir = LocaleDir(options);
  std::string i18n_error;
  if (!InitI18n(locale_dir, &i18n_error)) std::cerr << "pliant: warning: " << i18n_error << "\n";
  ctx_.language = options.language.empty() ? LanguageFromEnvironment() : options.language;
  SetLanguage(ctx_.language);
  ctx_.automation = !options.screenshot_dir.empty();

  // 2. Window, GL 3.3 core, ImGui.
  glfwSetErrorCallback(GlfwError);
  if (!glfwInit()) {
    std::cerr << "pliant: cannot open a window (no display?); run a command instead, see pliant --help\n";
    return kExitDeviceUnavailable;
  }
  glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
  glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
  glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
  GLFWwindow* window = glfwCreateWindow(options.width, options.height, "Pliant", nullptr, nullptr);
  if (window == nullptr) {
    std::cerr << "pliant: cannot create an OpenGL 3.3 core window\n";
    glfwTerminate();
    return kExitDeviceUnavailable;
  }
  glfwMakeContextCurrent(window);
  glfwSwapInterval(options.vsync && !ctx_.automation ? 1 : 0);
  IMGUI_CHECKVERSION();
  ImGui::CreateContext();
  ImGuiIO& io = ImGui::GetIO();
  io.IniFilename = nullptr;  // layouts are the app's, not a file's
  ImGui::StyleColorsDark();
  if (core::Status s = LoadAppFonts(locale_dir, kAppFontSizePx); !s.ok()) std::cerr << "pliant: warning: " << s.message() << "\n";
  ImGui_ImplGlfw_InitForOpenGL(window, true);
  ImGui_ImplOpenGL3_Init("#version 330 core");

  view_ = std::make_unique<View3D>();
  if (core::Status s = view_->Init(); !s.ok()) {
    std::cerr << "pliant: 3D view: " << s.message() << "\n";
    return kExitInternal;
  }
  ctx_.view = view_.get();
  screens_.push_back(MakeTraineeScreen());
  screens_.push_back(MakeInstructorScreen());
  screens_.push_back(MakeReviewScreen());
  SetScreen("trainee");

  // 3. The UI script (screenshot mode).
  std::unique_ptr<UiScriptRunner> runner;
  int exit_code = kExitOk;
  if (ctx_.automation) {
    UiScript script;
    if (options.script_path.empty()) {
      script = DefaultUiScript();
    } else if (core::Status s = ParseUiScriptFile(options.script_path, &script); !s.ok()) {
      std::cerr << "pliant: " << s.message() << "\n";
      exit_code = kExitBadInput;
    }
    if (exit_code == kExitOk) {
      std::error_code ec;
      std::filesystem::create_directories(options.screenshot_dir, ec);
      if (ec) {
        std::cerr << "pliant: --screenshot " << options.screenshot_dir << ": " << ec.message() << "\n";
        exit_code = kExitBadInput;
      }
    }
    if (exit_code == kExitOk) runner = std::make_unique<UiScriptRunner>(script, options.screenshot_dir, options.frames);
  }
  UiScriptRunner::Hooks hooks;
  hooks.set_screen = [this](const std::string& id) { return SetScreen(id); };
  hooks.act = [this](const std::string& action, const nlohmann::json& args) {
    return active_->Act(ctx_, action, args);
  };
  hooks.busy = [this]() { return active_->Busy(ctx_); };
  hooks.set_language = [this](const std::string& code) {
    for (const Language& l : Languages()) {
      if (code == l.code) {
        ctx_.language = code;
        SetLanguage(code);
        return core::Status::Ok();
      }
    }
    return core::Status::Error("unknown language \"" + code + "\" (en, de, es, fr, zh_CN)");
  };

  // 4. The frame loop.
  const auto start = std::chrono::steady_clock::now();
  // Where each frame's time goes (issue 15, item 17): the screens' drawing (ImGui widgets and
  // the 3D view's render), ImGui's GL draw, the swap (a software rasteriser finishes its work
  // there), over the last kFrameWindow frames; in every capture's facts.
  constexpr int kFrameWindow = 240;
  std::vector<FrameParts> frame_ring;
  frame_ring.reserve(kFrameWindow);
  int frame_next = 0;
  using FrameClock = std::chrono::steady_clock;
  auto ms = [](FrameClock::time_point a, FrameClock::time_point b) {
    return std::chrono::duration<double, std::milli>(b - a).count();
  };
  while (exit_code == kExitOk && !glfwWindowShouldClose(window)) {
    const FrameClock::time_point f0 = FrameClock::now();
    glfwPollEvents();
    // Texts met since the last frame whose glyphs the atlas lacks (fonts.h): a new atlas, and
    // the renderer's texture made from it.
    if (ctx_.frame > 0 && RebuildFontsIfNeeded()) {  // (frame 0: NewFrame makes the texture)
      ImGui_ImplOpenGL3_DestroyFontsTexture();
      ImGui_ImplOpenGL3_CreateFontsTexture();
    }
    ImGui_ImplOpenGL3_NewFrame();
    ImGui_ImplGlfw_NewFrame();
    ImGui::NewFrame();
    ctx_.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    bool script_running = true;
    if (runner) script_running = runner->BeginFrame(ctx_, hooks);
    DrawFrame();
    ImGui::Render();
    const FrameClock::time_point f1 = FrameClock::now();
    int fb_w = 0, fb_h = 0;
    glfwGetFramebufferSize(window, &fb_w, &fb_h);
    glViewport(0, 0, fb_w, fb_h);
    glClearColor(0.08f, 0.09f, 0.10f, 1.0f);
    glClear(GL_COLOR_BUFFER_BIT);
    ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
    const FrameClock::time_point f2 = FrameClock::now();
    if (runner) {
      nlohmann::json notes;
      notes["frame_ms"] = FrameTimesJson(frame_ring);
      notes["frame"] = ctx_.frame;
      notes["screen"] = active_->id();
      notes["language"] = ctx_.language;
      notes["framebuffer"] = {fb_w, fb_h};
      notes["windows"] = WindowsJson();
      notes["replacement_glyphs"] = CountReplacementGlyphs(ImGui::GetDrawData());
      notes["status"] = ctx_.StatusText();
      nlohmann::json clipped = nlohmann::json::array();
      for (const ClippedContent& c : FindClippedContent()) clipped.push_back({{"where", c.where}, {"overflow_px", c.overflow_px}});
      notes["clipped"] = clipped;
      nlohmann::json screen_notes = nlohmann::json::object();
      active_->Annotate(ctx_, &screen_notes);
      notes["screen_facts"] = screen_notes;
      runner->EndFrame(ctx_, notes, fb_w, fb_h);
      if (!script_running || runner->done() || runner->failed()) {
        if (runner->failed()) std::cerr << "pliant: " << runner->error() << "\n";
        exit_code = runner->exit_code();
        break;
      }
    }
    glfwSwapBuffers(window);
    // At most kMaxFps frames a second. Where the swap waits for the display (vsync) this never
    // sleeps; without one (Xvfb, a compositor that does not throttle) the loop otherwise spins,
    // and on two cores the software rasteriser's threads then take the CPU the servo thread
    // wakes up to (measured: 5 deadline misses in 4.7 s of an interactive attempt spinning at
    // 65 fps; see docs/GUI.md, "Frame time").
    {
      constexpr double kMaxFps = 60.0;
      const FrameClock::time_point due = f0 + std::chrono::duration_cast<FrameClock::duration>(
                                                  std::chrono::duration<double>(0.98 / kMaxFps));
      if (FrameClock::now() < due) std::this_thread::sleep_until(due);
    }
    const FrameClock::time_point f3 = FrameClock::now();
    const FrameParts parts{ms(f0, f3), ms(f0, f1), ms(f1, f2), ms(f2, f3)};
    if (static_cast<int>(frame_ring.size()) < kFrameWindow) frame_ring.push_back(parts);
    else frame_ring[static_cast<std::size_t>(frame_next)] = parts;
    frame_next = (frame_next + 1) % kFrameWindow;
    ++ctx_.frame;
  }

  // 5. Screens end their runs (a live session stops and records) before the context goes.
  active_ = nullptr;
  screens_.clear();
  view_.reset();
  ImGui_ImplOpenGL3_Shutdown();
  ImGui_ImplGlfw_Shutdown();
  ImGui::DestroyContext();
  glfwDestroyWindow(window);
  glfwTerminate();
  return exit_code;
}

}  // namespace

bool DisplayAvailable() {
  const char* x = std::getenv("DISPLAY");
  const char* w = std::getenv("WAYLAND_DISPLAY");
  return (x != nullptr && *x) || (w != nullptr && *w);
}

int RunGui(const GuiOptions& options) {
  App app;
  return app.Run(options);
}

int RunGuiCommand(const std::vector<std::string>& args, bool screenshot_mode) {
  GuiOptions o;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&](std::string* out) {
      if (i + 1 >= args.size()) {
        std::cerr << "pliant: " << a << " needs a value\n";
        return false;
      }
      *out = args[++i];
      return true;
    };
    std::string v;
    if (a == "--help" || a == "-h") {
      std::cout << "usage: pliant [gui] [--db FILE] [--lang en|de|es|fr|zh_CN] [--size WxH] [--server URL]\n"
                   "       pliant --screenshot DIR [--frames N] [--script FILE] [--db FILE] [--lang L]\n"
                   "Opens the training app. --screenshot runs a UI script (default: every screen),\n"
                   "writes a PNG and a JSON of facts per capture into DIR and exits.\n"
                   "--server URL: the classroom server to sign in to on the Review screen (default:\n"
                   "the classroom config's, $XDG_CONFIG_HOME/pliant/classroom.json; docs/DATABASE.md).\n";
      return kExitOk;
    } else if (a == "--screenshot" && screenshot_mode) {
      if (!value(&o.screenshot_dir)) return kExitBadInput;
    } else if (a == "--script") {
      if (!value(&o.script_path)) return kExitBadInput;
    } else if (a == "--db") {
      if (!value(&o.db_path)) return kExitBadInput;
    } else if (a == "--server") {
      if (!value(&o.server_url)) return kExitBadInput;
      if (o.server_url.empty()) {
        std::cerr << "pliant: --server needs a non-empty URL\n";
        return kExitBadInput;
      }
    } else if (a == "--lang") {
      if (!value(&v)) return kExitBadInput;
      bool known = false;
      for (const Language& l : Languages()) known = known || v == l.code;
      if (!known) {
        std::cerr << "pliant: --lang \"" << v << "\": must be one of en, de, es, fr, zh_CN\n";
        return kExitBadInput;
      }
      o.language = v;
    } else if (a == "--frames") {
      if (!value(&v)) return kExitBadInput;
      char* end = nullptr;
      const long n = std::strtol(v.c_str(), &end, 10);
      if (end == v.c_str() || *end != 0 || n < 1 || n > 10000) {
        std::cerr << "pliant: --frames \"" << v << "\": must be an integer in [1, 10000]\n";
        return kExitBadInput;
      }
      o.frames = static_cast<int>(n);
    } else if (a == "--size") {
      if (!value(&v)) return kExitBadInput;
      int w = 0, h = 0;
      char tail = 0;
      if (std::sscanf(v.c_str(), "%dx%d%c", &w, &h, &tail) != 2 || w < 320 || h < 240 || w > 8192 || h > 8192) {
        std::cerr << "pliant: --size \"" << v << "\": must be WxH with 320 <= W, 240 <= H, both <= 8192\n";
        return kExitBadInput;
      }
      o.width = w;
      o.height = h;
    } else {
      std::cerr << "pliant: unknown option \"" << a << "\" (see pliant gui --help)\n";
      return kExitBadInput;
    }
  }
  if (screenshot_mode && o.screenshot_dir.empty()) {
    std::cerr << "pliant: --screenshot needs a folder\n";
    return kExitBadInput;
  }
  if (!o.script_path.empty() && o.screenshot_dir.empty()) {
    std::cerr << "pliant: --script is for --screenshot runs\n";
    return kExitBadInput;
  }
  return RunGui(o);
}

}  // namespace pliant::app::gui
